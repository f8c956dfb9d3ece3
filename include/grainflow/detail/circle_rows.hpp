#pragma once
// The pair loop from circle rows: what the pair kernel reads of a circle in
// one 64-byte row (x, y, vx, vy, R w, R), and the pairs taken 64 at a time.
//
// Why (profile and measurements: CHANGELOG.md, "The pair kernel from circle
// rows"): on the project's VM (AMD EPYC, Zen 5, AVX-512) the gathering
// kernel (reference::pair_kernel in tests/reference_kernels.hpp, kept as the reference of the tests) spent
// about half its time in its ten gathers, a third of the pairs it computed
// did not touch, and the scatter was a separate pass over all pairs. Here,
// per block of 64 pairs:
//  1. stage_pairs: for 8 pairs, 16 row loads, a subtraction (an addition for
//     the rolling term and the sum of the radii) per pair and an 8 x 8
//     transpose in registers; the touching pairs' columns are compressed;
//  2. staged_block: the contact law over the touching pairs' contiguous
//     columns, vectorised by the compiler as before;
//  3. unstage_pairs: the outputs and history back in list order (zeros for
//     the pairs apart): the contact records read them there;
//  4. scatter_block (the caller's sink): the touching pairs onto their
//     circles, from the block's columns still in L1.
//
// Same bits as the gathering kernel and the list-order scatter: each staged
// value is the operation that kernel did (x_i - x_j, R_i w_i + R_j w_j,
// R_i + R_j) on the same operands, the law sees the same inputs, and the
// pairs left out of the scatter add +0 (tests/contact/pair_kernel_rows.cpp).
// One source for every CPU: the vector code is written over detail/simd.hpp's
// primitives (8 doubles: AVX-512, AVX2, NEON or plain loops, whichever the
// compiler targets), which move bits or do the named IEEE operation lane by
// lane, so every backend gives the same bits; only the last pairs of a list
// (fewer than 8) are staged one by one.
#include <array>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#include "../neighbor/verlet_list.hpp"
#include "../state.hpp"
#include "simd.hpp"
#include "step_kernels.hpp"

// GCC 12's unpack and shuffle intrinsics start from _mm512_undefined_pd(),
// which -Wmaybe-uninitialized reports once inlined (a known false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace grainflow::detail {

/// One row per circle: x, y, vx, vy, R w, R, 0, 0 (doubles, 64-byte aligned).
inline constexpr std::size_t row_width = 8;

/// A std::allocator for 64-byte aligned doubles: the rows are read with
/// aligned 512-bit loads, one cache line each.
template <class T>
struct Aligned64 {
    using value_type = T;
    Aligned64() = default;
    template <class U>
    Aligned64(const Aligned64<U>&) {}
    T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{64})); }
    void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t{64}); }
    template <class U>
    bool operator==(const Aligned64<U>&) const {
        return true;
    }
};
using AlignedRows = std::vector<double, Aligned64<double>>;


/// Rows of circles [0, n) from their columns (rows points at circle 0's row).
[[gnu::noinline]] inline void fill_rows(std::size_t n, const double* __restrict x, const double* __restrict y,
                                        const double* __restrict vx, const double* __restrict vy,
                                        const double* __restrict w, const double* __restrict rad,
                                        double* __restrict rows) {
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        const simd::V8 r = simd::loadu(rad + i);
        simd::V8 v[8] = {simd::loadu(x + i),  simd::loadu(y + i), simd::loadu(vx + i),
                         simd::loadu(vy + i), simd::mul(r, simd::loadu(w + i)),
                         r,                   simd::zero(),       simd::zero()};
        simd::transpose8(v);
        for (std::size_t q = 0; q < 8; ++q) simd::store(rows + (i + q) * row_width, v[q]);
    }
    for (; i < n; ++i) {
        double* p = rows + i * row_width;
        p[0] = x[i];
        p[1] = y[i];
        p[2] = vx[i];
        p[3] = vy[i];
        p[4] = rad[i] * w[i];
        p[5] = rad[i];
        p[6] = p[7] = 0.0;
    }
}

/// One block of pairs on its way through the law: the kernel's inputs of the
/// block's touching pairs as contiguous columns (r = c_a - c_b, the relative
/// centre velocity, the rolling term R_a w_a + R_b w_b, the sum of the radii,
/// R_eff and m_eff, the history), then the law's outputs for them. The pairs
/// that do not touch never reach the law: their outputs and history are
/// zero, what the law's masking gave them before.
template <std::size_t H>
struct Block {
    static constexpr std::size_t size = 64;
    static constexpr std::size_t cap = size + 8;  // a compressed 8-lane store may write 8 past the count
    enum Col : std::size_t { rx, ry, dvx, dvy, roll, rs, re, me, fx, fy, nxft, n_cols };
    alignas(64) double col[n_cols][cap];
    alignas(64) std::array<std::array<double, cap>, H> hist;
    std::array<unsigned char, size / 8> mask;  ///< which of 8 pairs staged together touch, a bit each
    std::array<index_t, cap> touching;         ///< the touching pairs' places in the block, ascending
    std::size_t k_vec = 0;                     ///< pairs staged 8 at a time (the rest, < 8, one by one)
    std::size_t m_vec = 0;                     ///< touching pairs among those
    std::size_t m = 0;                         ///< touching pairs staged
};

/// Stages pairs [k, n) of a block one by one after the b.m_vec staged 8 at a
/// time (stage_pairs' last pairs, fewer than 8): the touching ones' columns
/// appended in list order, b.m set; the others' outputs (if ofx is not null)
/// and history zeroed.
template <bool Uniform, std::size_t H>
inline void stage_rest(std::size_t k, std::size_t n, const index_t* A, const index_t* Bi, const double* rows,
                       const double* r_eff, const double* m_eff, const std::array<double*, H>& hist, double* ofx,
                       double* ofy, double* onxft, Block<H>& b) {
    using C = Block<H>;
    std::size_t m = b.m_vec;
    for (; k < n; ++k) {
        const double* p = rows + static_cast<std::size_t>(A[k]) * row_width;
        const double* o = rows + static_cast<std::size_t>(Bi[k]) * row_width;
        const double rx = p[0] - o[0], ry = p[1] - o[1], rs = p[5] + o[5];
        if (!touches(rx, ry, rs)) {
            if (ofx != nullptr) ofx[k] = ofy[k] = onxft[k] = 0.0;
            for (std::size_t q = 0; q < H; ++q) hist[q][k] = 0.0;
            continue;
        }
        b.touching[m] = static_cast<index_t>(k);
        b.col[C::rx][m] = rx;
        b.col[C::ry][m] = ry;
        b.col[C::dvx][m] = p[2] - o[2];
        b.col[C::dvy][m] = p[3] - o[3];
        b.col[C::roll][m] = p[4] + o[4];
        b.col[C::rs][m] = rs;
        if constexpr (!Uniform) {
            b.col[C::re][m] = r_eff[k];
            b.col[C::me][m] = m_eff[k];
        }
        for (std::size_t q = 0; q < H; ++q) b.hist[q][m] = hist[q][k];
        ++m;
    }
    b.m = m;
}

/// Stages pairs [0, n) of a block (n <= Block::size): the touching ones'
/// columns, compacted in list order. The pairs staged one by one that do not
/// touch get their zero outputs and history here; those staged 8 at a time,
/// in unstage_pairs.
template <bool Uniform, std::size_t H>
inline void stage_pairs(std::size_t n, const index_t* A, const index_t* Bi, const double* rows,
                        const double* r_eff, const double* m_eff, const std::array<double*, H>& hist,
                        double* ofx, double* ofy, double* onxft, Block<H>& b) {
    using C = Block<H>;
    std::size_t k = 0, m = 0;
    for (; k + 8 <= n; k += 8) {
        simd::V8 v[8];
        for (std::size_t q = 0; q < 8; ++q) {
            const simd::V8 p = simd::load(rows + static_cast<std::size_t>(A[k + q]) * row_width);
            const simd::V8 o = simd::load(rows + static_cast<std::size_t>(Bi[k + q]) * row_width);
            v[q] = simd::add_lanes<0x30>(simd::sub(p, o), p, o);  // lanes 4, 5: sums
        }
        simd::transpose8(v);
        const simd::V8 rsq = simd::add(simd::mul(v[0], v[0]), simd::mul(v[1], v[1]));
        const simd::mask8 t = simd::lt(rsq, simd::mul(v[5], v[5]));
        for (std::size_t c = 0; c < 6; ++c) simd::compress_store(t, v[c], b.col[c] + m);
        if constexpr (!Uniform) {
            simd::compress_store(t, simd::loadu(r_eff + k), b.col[C::re] + m);
            simd::compress_store(t, simd::loadu(m_eff + k), b.col[C::me] + m);
        }
        for (std::size_t q = 0; q < H; ++q) simd::compress_store(t, simd::loadu(hist[q] + k), b.hist[q].data() + m);
        static_assert(sizeof(index_t) == sizeof(std::int32_t));
        simd::compress_index(t, static_cast<std::int32_t>(k), reinterpret_cast<std::int32_t*>(b.touching.data() + m));
        b.mask[k / 8] = static_cast<unsigned char>(t);
        m += simd::popcount(t);
    }
    b.k_vec = k;
    b.m_vec = m;
    stage_rest<Uniform, H>(k, n, A, Bi, rows, r_eff, m_eff, hist, ofx, ofy, onxft, b);
}

/// The law over a block's m staged pairs: contiguous columns in and out.
/// Out of line, so that GCC keeps the restrict qualifiers and vectorises it
/// (step_kernels.hpp): with AVX-512, AVX2 and NEON alike, the law and
/// contact_response being branch-free (select_bits.hpp), given -fno-math-errno
/// (docs/architecture.md, "SIMD: one source per kernel").
template <bool Uniform, class Law, std::size_t H>
[[gnu::noinline]] void staged_block(const Law& law, double dt, double r_eff_u, double m_eff_u, Block<H>& b) {
    using C = Block<H>;
    const std::size_t m = b.m;
    const double* __restrict rx = b.col[C::rx];
    const double* __restrict ry = b.col[C::ry];
    const double* __restrict dvx = b.col[C::dvx];
    const double* __restrict dvy = b.col[C::dvy];
    const double* __restrict roll = b.col[C::roll];
    const double* __restrict rs = b.col[C::rs];
    const double* __restrict re = b.col[C::re];
    const double* __restrict me = b.col[C::me];
    double* __restrict ofx = b.col[C::fx];
    double* __restrict ofy = b.col[C::fy];
    double* __restrict onx = b.col[C::nxft];
    std::array<double*, H> hist;
    for (std::size_t q = 0; q < H; ++q) hist[q] = b.hist[q].data();
    // vectorised loop: staged_block (tests/compile/vectorised.cmake checks that it is)
    for (std::size_t k = 0; k < m; ++k) {
        std::array<double, H> h;
        for (std::size_t q = 0; q < H; ++q) h[q] = hist[q][k];
        const ContactOut o = contact_response(law, dt, rx[k], ry[k], rs[k], Uniform ? r_eff_u : re[k],
                                              Uniform ? m_eff_u : me[k], dvx[k], dvy[k], roll[k], h);
        store_response<Law, H>(o, h, k, ofx, ofy, onx, hist);
    }
}

/// unstage_pairs for the pairs staged one by one (stage_rest): their outputs
/// (if ofx is not null) and history back to their places in the list.
template <std::size_t H>
inline void unstage_rest(const Block<H>& b, const std::array<double*, H>& hist, double* ofx, double* ofy,
                         double* onxft) {
    using C = Block<H>;
    for (std::size_t m = b.m_vec; m < b.m; ++m) {
        const auto j = static_cast<std::size_t>(b.touching[m]);
        if (ofx != nullptr) {
            ofx[j] = b.col[C::fx][m];
            ofy[j] = b.col[C::fy][m];
            onxft[j] = b.col[C::nxft][m];
        }
        for (std::size_t q = 0; q < H; ++q) hist[q][j] = b.hist[q][m];
    }
}

/// The law's outputs of a block's touching pairs back to their places in the
/// list (those staged one by one that do not touch were zeroed by
/// stage_pairs; those staged 8 at a time are written here, zero where apart),
/// and the history. Null outputs
/// (`ofx`): the history only.
template <std::size_t H>
inline void unstage_pairs(const Block<H>& b, const std::array<double*, H>& hist, double* ofx,
                          double* ofy, double* onxft) {
    using C = Block<H>;
    std::size_t m = 0;
    for (std::size_t k = 0; k < b.k_vec; k += 8) {
        const simd::mask8 t = b.mask[k / 8];
        if (ofx != nullptr) {
            simd::storeu(ofx + k, simd::expand_load(t, b.col[C::fx] + m));
            simd::storeu(ofy + k, simd::expand_load(t, b.col[C::fy] + m));
            simd::storeu(onxft + k, simd::expand_load(t, b.col[C::nxft] + m));
        }
        for (std::size_t q = 0; q < H; ++q) simd::storeu(hist[q] + k, simd::expand_load(t, b.hist[q].data() + m));
        m += simd::popcount(t);
    }
    unstage_rest<H>(b, hist, ofx, ofy, onxft);
}

/// The pairs of a list whose scatter skips a side: neighbor::ScatterPlan's
/// special pairs of one range (ScatterPlan::specials), ascending list indices
/// and their deferred sides; none on one range.
using SpecialPairs = neighbor::ScatterPlan::Cursor;

/// Adds a pair side's force row (fx, fy, torque; the scratch lane is not
/// read) to circle c's: lane by lane, what the row add of scatter_block
/// does, and the operations of the list-order scatter (x + (-y) = x - y).
inline void add_row(double* F, std::size_t c, const double* row) {
    double* r = F + force_width * c;
    for (std::size_t q = 0; q < 3; ++q) r[q] += row[q];
}

/// A deferred side's row kept for the add after the barrier (scatter_block).
inline void defer_side(SpecialPairs& sp, std::size_t c, simd::V4 v) {
    if (sp.out == nullptr) return;
    neighbor::ScatterPlan::DeferredSide s;
    s.circle = static_cast<index_t>(c);
    simd::storeu4(s.row, v);
    sp.out->push_back(s);
}

/// Adds deferred sides' rows to the force rows, in their order.
inline void add_deferred(const std::vector<neighbor::ScatterPlan::DeferredSide>& sides, double* F) {
    for (const auto& s : sides) add_row(F, static_cast<std::size_t>(s.circle), s.row);
}

/// Phase 2, fused into the pair loop: a block's touching pairs onto their
/// circles' force rows, in list order (Newton's third law; torques -R n x F_t
/// on each), straight from the block's columns. The pairs that do not touch
/// have zero outputs and are skipped: adding +0 to a sum started at +0
/// changes no bit (no sum of such terms is ever -0). A special pair gets its
/// owned sides only; its deferred sides' rows are appended to `sp.out` when
/// it is given (the step adds them after the barrier). `A` and `Bi` start at the block, whose first pair has
/// list index `base`. The block's columns are first transposed into rows
/// (fx, fy, nxft, 0), 8 pairs at a time, and each side is one multiply by
/// (1, 1, -R, 0), a sign flip of fx, fy for side b, an add and a store of a
/// 4-double row (the list-order scatter's operations, lane by lane).
/// Kept out of line: inlined into its one caller (simulation/force_pass.hpp)
/// the step ran 3 to 5 % slower (CHANGELOG.md, 2026-12-25).
template <bool Uniform, std::size_t H>
[[gnu::noinline]] inline void scatter_block(const Block<H>& b, std::size_t base, const index_t* A, const index_t* Bi,
                          const double* rad, double r_u, double* F, SpecialPairs& sp) {
    using C = Block<H>;
    auto defer = [&](std::size_t kk) -> unsigned char {
        if (sp.at >= sp.end) return 0;
        const std::size_t k = base + kk;
        while (sp.at < sp.end && static_cast<std::size_t>(sp.k[sp.at]) < k) ++sp.at;
        return sp.at < sp.end && static_cast<std::size_t>(sp.k[sp.at]) == k ? sp.defer[sp.at] : 0;
    };
    alignas(64) double rb[C::cap][force_width];
    const simd::V8 nr = simd::set1(-r_u);
    for (std::size_t m = 0; m < b.m; m += 8) {
        // columns of 8 pairs -> their rows (the lanes past b.m are never
        // read); uniform: (fx, fy, -r nxft, 0), else (fx, fy, nxft, 0)
        simd::V8 NX = simd::load(b.col[C::nxft] + m);
        if constexpr (Uniform) NX = simd::mul(nr, NX);
        simd::cols_to_rows4(simd::load(b.col[C::fx] + m), simd::load(b.col[C::fy] + m), NX, rb + m);
    }
    for (std::size_t m = 0; m < b.m; ++m) {
        const auto kk = static_cast<std::size_t>(b.touching[m]);
        const unsigned char d = defer(kk);
        const auto i = static_cast<std::size_t>(A[kk]), j = static_cast<std::size_t>(Bi[kk]);
        const simd::V4 row = simd::load4(rb[m]);
        // side b: the force's sign flipped (exact), the same torque term
        const simd::V4 va = simd::side_row<false, !Uniform>(row, Uniform ? 1.0 : -rad[i]);
        const simd::V4 vb = simd::side_row<true, !Uniform>(row, Uniform ? 1.0 : -rad[j]);
        double* Fa = F + force_width * i;
        double* Fb = F + force_width * j;
        if ((d & neighbor::ScatterPlan::defer_a) == 0)
            simd::store4(Fa, simd::add4(simd::load4(Fa), va));
        else
            defer_side(sp, i, va);
        if ((d & neighbor::ScatterPlan::defer_b) == 0)
            simd::store4(Fb, simd::add4(simd::load4(Fb), vb));
        else
            defer_side(sp, j, vb);
    }
}

/// Force rows [0, n) to the circles' columns (fx, fy, torque), and the rows
/// zeroed for the next step.
[[gnu::noinline]] inline void unpack_forces(std::size_t n, double* __restrict F, double* __restrict fx,
                                            double* __restrict fy, double* __restrict tq) {
    std::size_t i = 0;
    // 8 rows -> fx, fy, torque of 8 circles (a range may start at an odd
    // circle: rows are 32-byte aligned only)
    const simd::V8 z = simd::zero();
    for (; i + 8 <= n; i += 8) {
        double* r = F + force_width * i;
        simd::V8 a, b, c;
        simd::rows4_to_cols(r, a, b, c);
        simd::storeu(fx + i, a);
        simd::storeu(fy + i, b);
        simd::storeu(tq + i, c);
        for (std::size_t q = 0; q < 4; ++q) simd::storeu(r + 8 * q, z);
    }
    for (; i < n; ++i) {
        double* r = F + force_width * i;
        fx[i] = r[0];
        fy[i] = r[1];
        tq[i] = r[2];
        r[0] = r[1] = r[2] = r[3] = 0.0;
    }
}

/// Phase 1 of the pair loop from circle rows, a block of pairs at a time:
/// staged (touching pairs only), through the law, back in place; then
/// `sink(block, k0)` (the fused scatter) with the block's first pair k0. With
/// `ofx` null (and `ofy`, `onxft`) the per-contact outputs are not stored:
/// only the history goes back to the list (a step whose records no one reads).
template <bool Uniform, class Law, std::size_t H, class Sink>
[[gnu::noinline]] void pair_kernel_rows(const Law& law_in, double dt, std::size_t np, const index_t* __restrict A,
                                        const index_t* __restrict Bi, const double* __restrict r_eff,
                                        const double* __restrict m_eff, const double* __restrict rows,
                                        double r_eff_u, double m_eff_u, double* __restrict ofx,
                                        double* __restrict ofy, double* __restrict onxft, std::array<double*, H> hist,
                                        Sink&& sink) {
    using C = Block<H>;
    const Law law = law_in;
    C b;
    for (std::size_t k0 = 0; k0 < np; k0 += C::size) {
        const std::size_t n = np - k0 < C::size ? np - k0 : C::size;
        std::array<double*, H> hk;
        for (std::size_t q = 0; q < H; ++q) hk[q] = hist[q] + k0;
        const double* re = Uniform ? nullptr : r_eff + k0;
        const double* me = Uniform ? nullptr : m_eff + k0;
        // null outputs: not stored (no one reads this step's records)
        double* const fx = ofx != nullptr ? ofx + k0 : nullptr;
        double* const fy = ofx != nullptr ? ofy + k0 : nullptr;
        double* const nx = ofx != nullptr ? onxft + k0 : nullptr;
        stage_pairs<Uniform, H>(n, A + k0, Bi + k0, rows, re, me, hk, fx, fy, nx, b);
        staged_block<Uniform, Law, H>(law, dt, r_eff_u, m_eff_u, b);
        unstage_pairs<H>(b, hk, fx, fy, nx);
        sink(static_cast<const C&>(b), k0);
    }
}

}  // namespace grainflow::detail

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
