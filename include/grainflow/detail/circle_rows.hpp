#pragma once
// The pair loop from circle rows: what the pair kernel reads of a circle in
// one 64-byte row (x, y, vx, vy, R w, R), and the pairs taken 64 at a time.
//
// Why (profile and measurements: CHANGELOG.md, "The pair kernel from circle
// rows"): on the project's VM (AMD EPYC, Zen 5, AVX-512) the gathering
// kernel (detail::pair_kernel, kept as the reference of the tests) spent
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
// Without AVX-512 (and AVX-512VL), or with GRAINFLOW_NO_AVX512, the staging
// is a scalar loop with the same operations.
#include <array>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#include "../neighbor/verlet_list.hpp"
#include "../state.hpp"
#include "step_kernels.hpp"

// The vector staging: AVX-512F and VL, unless GRAINFLOW_NO_AVX512 asks for
// the scalar loops (as observe::CoarseGrain; test_pair_rows_scalar runs them)
#if defined(__AVX512F__) && defined(__AVX512VL__) && !defined(GRAINFLOW_NO_AVX512)
#define GRAINFLOW_ROWS_AVX512 1
#include <immintrin.h>
#else
#define GRAINFLOW_ROWS_AVX512 0
#endif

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

#if GRAINFLOW_ROWS_AVX512
/// In-place transpose of an 8 x 8 block of doubles held as 8 rows.
[[gnu::always_inline]] inline void transpose8(__m512d (&r)[8]) {
    const __m512d t0 = _mm512_unpacklo_pd(r[0], r[1]), t1 = _mm512_unpackhi_pd(r[0], r[1]);
    const __m512d t2 = _mm512_unpacklo_pd(r[2], r[3]), t3 = _mm512_unpackhi_pd(r[2], r[3]);
    const __m512d t4 = _mm512_unpacklo_pd(r[4], r[5]), t5 = _mm512_unpackhi_pd(r[4], r[5]);
    const __m512d t6 = _mm512_unpacklo_pd(r[6], r[7]), t7 = _mm512_unpackhi_pd(r[6], r[7]);
    // 128-bit lanes 0 and 2 (0x88), 1 and 3 (0xDD) of each operand
    const __m512d u0 = _mm512_shuffle_f64x2(t0, t2, 0x88), u1 = _mm512_shuffle_f64x2(t0, t2, 0xDD);
    const __m512d u2 = _mm512_shuffle_f64x2(t1, t3, 0x88), u3 = _mm512_shuffle_f64x2(t1, t3, 0xDD);
    const __m512d u4 = _mm512_shuffle_f64x2(t4, t6, 0x88), u5 = _mm512_shuffle_f64x2(t4, t6, 0xDD);
    const __m512d u6 = _mm512_shuffle_f64x2(t5, t7, 0x88), u7 = _mm512_shuffle_f64x2(t5, t7, 0xDD);
    r[0] = _mm512_shuffle_f64x2(u0, u4, 0x88);
    r[4] = _mm512_shuffle_f64x2(u0, u4, 0xDD);
    r[2] = _mm512_shuffle_f64x2(u1, u5, 0x88);
    r[6] = _mm512_shuffle_f64x2(u1, u5, 0xDD);
    r[1] = _mm512_shuffle_f64x2(u2, u6, 0x88);
    r[5] = _mm512_shuffle_f64x2(u2, u6, 0xDD);
    r[3] = _mm512_shuffle_f64x2(u3, u7, 0x88);
    r[7] = _mm512_shuffle_f64x2(u3, u7, 0xDD);
}
#endif

/// Rows of circles [0, n) from their columns (rows points at circle 0's row).
[[gnu::noinline]] inline void fill_rows(std::size_t n, const double* __restrict x, const double* __restrict y,
                                        const double* __restrict vx, const double* __restrict vy,
                                        const double* __restrict w, const double* __restrict rad,
                                        double* __restrict rows) {
    std::size_t i = 0;
#if GRAINFLOW_ROWS_AVX512
    for (; i + 8 <= n; i += 8) {
        const __m512d r = _mm512_loadu_pd(rad + i);
        __m512d v[8] = {_mm512_loadu_pd(x + i),
                                 _mm512_loadu_pd(y + i),
                                 _mm512_loadu_pd(vx + i),
                                 _mm512_loadu_pd(vy + i),
                                 _mm512_mul_pd(r, _mm512_loadu_pd(w + i)),
                                 r,
                                 _mm512_setzero_pd(),
                                 _mm512_setzero_pd()};
        transpose8(v);
        for (std::size_t q = 0; q < 8; ++q) _mm512_store_pd(rows + (i + q) * row_width, v[q]);
    }
#endif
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
    std::array<unsigned char, size / 8> mask;  ///< vector staging: which of 8 pairs touch, a bit each
    std::array<index_t, cap> touching;         ///< the touching pairs' places in the block, ascending
    std::size_t k_vec = 0;                     ///< pairs staged 8 at a time (the rest one by one)
    std::size_t m_vec = 0;                     ///< touching pairs among those
    std::size_t m = 0;                         ///< touching pairs staged
};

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
#if GRAINFLOW_ROWS_AVX512
    for (; k + 8 <= n; k += 8) {
        __m512d v[8];
        for (std::size_t q = 0; q < 8; ++q) {
            const __m512d p = _mm512_load_pd(rows + static_cast<std::size_t>(A[k + q]) * row_width);
            const __m512d o = _mm512_load_pd(rows + static_cast<std::size_t>(Bi[k + q]) * row_width);
            v[q] = _mm512_mask_add_pd(_mm512_sub_pd(p, o), 0x30, p, o);  // lanes 4, 5: sums
        }
        transpose8(v);
        const __m512d rsq = _mm512_add_pd(_mm512_mul_pd(v[0], v[0]), _mm512_mul_pd(v[1], v[1]));
        const __mmask8 t = _mm512_cmp_pd_mask(rsq, _mm512_mul_pd(v[5], v[5]), _CMP_LT_OQ);
        auto put = [&](std::size_t c, __m512d x) { _mm512_storeu_pd(b.col[c] + m, _mm512_maskz_compress_pd(t, x)); };
        for (std::size_t c = 0; c < 6; ++c) put(c, v[c]);
        if constexpr (!Uniform) {
            put(C::re, _mm512_loadu_pd(r_eff + k));
            put(C::me, _mm512_loadu_pd(m_eff + k));
        }
        for (std::size_t q = 0; q < H; ++q)
            _mm512_storeu_pd(b.hist[q].data() + m, _mm512_maskz_compress_pd(t, _mm512_loadu_pd(hist[q] + k)));
        const __m256i place = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(k)),
                                               _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(b.touching.data() + m), _mm256_maskz_compress_epi32(t, place));
        b.mask[k / 8] = t;
        m += static_cast<std::size_t>(__builtin_popcount(t));
    }
#endif
    b.k_vec = k;
    b.m_vec = m;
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

/// The law over a block's m staged pairs: contiguous columns in and out.
/// Out of line, so that GCC keeps the restrict qualifiers and vectorises it
/// (step_kernels.hpp).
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
    for (std::size_t k = 0; k < m; ++k) {
        std::array<double, H> h;
        for (std::size_t q = 0; q < H; ++q) h[q] = hist[q][k];
        const ContactOut o = contact_response(law, dt, rx[k], ry[k], rs[k], Uniform ? r_eff_u : re[k],
                                              Uniform ? m_eff_u : me[k], dvx[k], dvy[k], roll[k], h);
        store_response<Law, H>(o, h, k, ofx, ofy, onx, hist);
    }
}

/// The law's outputs of a block's touching pairs back to their places in the
/// list (the others were zeroed by stage_pairs; with AVX-512 the outputs are
/// written here for all, zero where apart), and the history. Null outputs
/// (`ofx`): the history only.
template <std::size_t H>
inline void unstage_pairs(const Block<H>& b, const std::array<double*, H>& hist, double* ofx,
                          double* ofy, double* onxft) {
    using C = Block<H>;
    std::size_t m = 0;
#if GRAINFLOW_ROWS_AVX512
    for (std::size_t k = 0; k < b.k_vec; k += 8) {
        const __mmask8 t = b.mask[k / 8];
        auto get = [&](const double* src) { return _mm512_maskz_expand_pd(t, _mm512_loadu_pd(src + m)); };
        if (ofx != nullptr) {
            _mm512_storeu_pd(ofx + k, get(b.col[C::fx]));
            _mm512_storeu_pd(ofy + k, get(b.col[C::fy]));
            _mm512_storeu_pd(onxft + k, get(b.col[C::nxft]));
        }
        for (std::size_t q = 0; q < H; ++q) _mm512_storeu_pd(hist[q] + k, get(b.hist[q].data()));
        m += static_cast<std::size_t>(__builtin_popcount(t));
    }
#endif
    for (m = b.m_vec; m < b.m; ++m) {
        const auto j = static_cast<std::size_t>(b.touching[m]);
        if (ofx != nullptr) {
            ofx[j] = b.col[C::fx][m];
            ofy[j] = b.col[C::fy][m];
            onxft[j] = b.col[C::nxft][m];
        }
        for (std::size_t q = 0; q < H; ++q) hist[q][j] = b.hist[q][m];
    }
}

/// The pairs of a list whose scatter skips a side: neighbor::ScatterPlan's
/// special pairs of one range (ScatterPlan::specials), ascending list indices
/// and their deferred sides; none on one range.
using SpecialPairs = neighbor::ScatterPlan::Cursor;

/// Adds a pair side's force row (fx, fy, torque; the scratch lane is not
/// read) to circle c's: lane by lane, what the 256-bit add of scatter_block
/// does, and the operations of the list-order scatter (x + (-y) = x - y).
inline void add_row(double* F, std::size_t c, const double* row) {
    double* r = F + force_width * c;
    for (std::size_t q = 0; q < 3; ++q) r[q] += row[q];
}

#if GRAINFLOW_ROWS_AVX512
/// A deferred side's row kept for the add after the barrier (scatter_block).
inline void defer_side(SpecialPairs& sp, std::size_t c, __m256d v) {
    if (sp.out == nullptr) return;
    neighbor::ScatterPlan::DeferredSide s;
    s.circle = static_cast<index_t>(c);
    _mm256_storeu_pd(s.row, v);
    sp.out->push_back(s);
}
#endif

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
/// list index `base`. With AVX-512 the block's columns are first transposed
/// into rows (fx, fy, nxft, 0), 8 pairs at a time, and each side is one
/// multiply by (+-1, +-1, -R, 0), add and store.
template <bool Uniform, std::size_t H>
inline void scatter_block(const Block<H>& b, std::size_t base, const index_t* A, const index_t* Bi,
                          const double* rad, double r_u, double* F, SpecialPairs& sp) {
    using C = Block<H>;
    auto defer = [&](std::size_t kk) -> unsigned char {
        if (sp.at >= sp.end) return 0;
        const std::size_t k = base + kk;
        while (sp.at < sp.end && static_cast<std::size_t>(sp.k[sp.at]) < k) ++sp.at;
        return sp.at < sp.end && static_cast<std::size_t>(sp.k[sp.at]) == k ? sp.defer[sp.at] : 0;
    };
#if GRAINFLOW_ROWS_AVX512
    alignas(64) double rb[C::cap][force_width];
    const __m512d z = _mm512_setzero_pd(), nr = _mm512_set1_pd(-r_u);
    for (std::size_t m = 0; m < b.m; m += 8) {
        // columns of 8 pairs -> their rows (the lanes past b.m are never
        // read); uniform: (fx, fy, -r nxft, 0), else (fx, fy, nxft, 0)
        const __m512d FX = _mm512_load_pd(b.col[C::fx] + m), FY = _mm512_load_pd(b.col[C::fy] + m);
        __m512d NX = _mm512_load_pd(b.col[C::nxft] + m);
        if constexpr (Uniform) NX = _mm512_mul_pd(nr, NX);
        const __m512d t0 = _mm512_unpacklo_pd(FX, FY), t1 = _mm512_unpackhi_pd(FX, FY);  // pairs 0 2 4 6, 1 3 5 7
        const __m512d t2 = _mm512_unpacklo_pd(NX, z), t3 = _mm512_unpackhi_pd(NX, z);
        const __m512d u0 = _mm512_shuffle_f64x2(t0, t2, 0x44), u1 = _mm512_shuffle_f64x2(t0, t2, 0xEE);
        const __m512d u2 = _mm512_shuffle_f64x2(t1, t3, 0x44), u3 = _mm512_shuffle_f64x2(t1, t3, 0xEE);
        const __m512d r02 = _mm512_shuffle_f64x2(u0, u0, 0xD8), r46 = _mm512_shuffle_f64x2(u1, u1, 0xD8);
        const __m512d r13 = _mm512_shuffle_f64x2(u2, u2, 0xD8), r57 = _mm512_shuffle_f64x2(u3, u3, 0xD8);
        _mm256_store_pd(rb[m + 0], _mm512_castpd512_pd256(r02));
        _mm256_store_pd(rb[m + 1], _mm512_castpd512_pd256(r13));
        _mm256_store_pd(rb[m + 2], _mm512_extractf64x4_pd(r02, 1));
        _mm256_store_pd(rb[m + 3], _mm512_extractf64x4_pd(r13, 1));
        _mm256_store_pd(rb[m + 4], _mm512_castpd512_pd256(r46));
        _mm256_store_pd(rb[m + 5], _mm512_castpd512_pd256(r57));
        _mm256_store_pd(rb[m + 6], _mm512_extractf64x4_pd(r46, 1));
        _mm256_store_pd(rb[m + 7], _mm512_extractf64x4_pd(r57, 1));
    }
    // side b: the force's sign flipped (exact), the same torque term
    const __m256d flip = _mm256_set_pd(0.0, 0.0, -0.0, -0.0);
    const __m256d plus = _mm256_set_pd(0.0, 0.0, 1.0, 1.0);
    for (std::size_t m = 0; m < b.m; ++m) {
        const auto kk = static_cast<std::size_t>(b.touching[m]);
        const unsigned char d = defer(kk);
        const auto i = static_cast<std::size_t>(A[kk]), j = static_cast<std::size_t>(Bi[kk]);
        __m256d va = _mm256_load_pd(rb[m]), vb;
        if constexpr (Uniform) {
            vb = _mm256_xor_pd(va, flip);
        } else {  // (fx, fy, nxft, 0) * (1, 1, -R, 0)
            const __m256d row = va;
            va = _mm256_mul_pd(row, _mm256_blend_pd(plus, _mm256_set1_pd(-rad[i]), 0x4));
            vb = _mm256_xor_pd(_mm256_mul_pd(row, _mm256_blend_pd(plus, _mm256_set1_pd(-rad[j]), 0x4)), flip);
        }
        double* Fa = F + force_width * i;
        double* Fb = F + force_width * j;
        if ((d & neighbor::ScatterPlan::defer_a) == 0)
            _mm256_store_pd(Fa, _mm256_add_pd(_mm256_load_pd(Fa), va));
        else
            defer_side(sp, i, va);
        if ((d & neighbor::ScatterPlan::defer_b) == 0)
            _mm256_store_pd(Fb, _mm256_add_pd(_mm256_load_pd(Fb), vb));
        else
            defer_side(sp, j, vb);
    }
#else
    const double* ofx = b.col[C::fx];
    const double* ofy = b.col[C::fy];
    const double* onx = b.col[C::nxft];
    for (std::size_t m = 0; m < b.m; ++m) {
        const auto kk = static_cast<std::size_t>(b.touching[m]);
        const unsigned char d = defer(kk);
        const auto i = static_cast<std::size_t>(A[kk]), j = static_cast<std::size_t>(Bi[kk]);
        // side a: (fx, fy, -R_a nxft); side b: the force's opposite, -R_b nxft
        const double ra = Uniform ? r_u : rad[i], rb = Uniform ? r_u : rad[j];
        const neighbor::ScatterPlan::DeferredSide sa{static_cast<index_t>(i), {ofx[m], ofy[m], -(ra * onx[m]), 0.0}};
        const neighbor::ScatterPlan::DeferredSide sb{static_cast<index_t>(j), {-ofx[m], -ofy[m], -(rb * onx[m]), 0.0}};
        auto put = [&](bool owned, const neighbor::ScatterPlan::DeferredSide& side) {
            if (owned)
                add_row(F, static_cast<std::size_t>(side.circle), side.row);
            else if (sp.out != nullptr)
                sp.out->push_back(side);
        };
        put((d & neighbor::ScatterPlan::defer_a) == 0, sa);
        put((d & neighbor::ScatterPlan::defer_b) == 0, sb);
    }
#endif
}

/// Force rows [0, n) to the circles' columns (fx, fy, torque), and the rows
/// zeroed for the next step.
[[gnu::noinline]] inline void unpack_forces(std::size_t n, double* __restrict F, double* __restrict fx,
                                            double* __restrict fy, double* __restrict tq) {
    std::size_t i = 0;
#if GRAINFLOW_ROWS_AVX512
    // 8 rows = 4 zmm of two rows each -> fx, fy, torque of 8 circles
    const __m512i lo_xy = _mm512_set_epi64(13, 9, 5, 1, 12, 8, 4, 0);  // fx of 4 rows, then fy
    const __m512i lo_t = _mm512_set_epi64(15, 11, 7, 3, 14, 10, 6, 2);  // torque of 4 rows, then scratch
    const __m512d z = _mm512_setzero_pd();
    for (; i + 8 <= n; i += 8) {
        double* r = F + force_width * i;
        // (a range may start at an odd circle: rows are 32-byte aligned only)
        const __m512d a0 = _mm512_loadu_pd(r), a1 = _mm512_loadu_pd(r + 8);
        const __m512d a2 = _mm512_loadu_pd(r + 16), a3 = _mm512_loadu_pd(r + 24);
        const __m512d p01 = _mm512_permutex2var_pd(a0, lo_xy, a1), p23 = _mm512_permutex2var_pd(a2, lo_xy, a3);
        const __m512d q01 = _mm512_permutex2var_pd(a0, lo_t, a1), q23 = _mm512_permutex2var_pd(a2, lo_t, a3);
        _mm512_storeu_pd(fx + i, _mm512_shuffle_f64x2(p01, p23, 0x44));
        _mm512_storeu_pd(fy + i, _mm512_shuffle_f64x2(p01, p23, 0xEE));
        _mm512_storeu_pd(tq + i, _mm512_shuffle_f64x2(q01, q23, 0x44));
        _mm512_storeu_pd(r, z);
        _mm512_storeu_pd(r + 8, z);
        _mm512_storeu_pd(r + 16, z);
        _mm512_storeu_pd(r + 24, z);
    }
#endif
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
