#pragma once
// The coarse-graining's vector kernels (docs/architecture.md,
// "Coarse-graining observer", phase 3): the circle sums' block of 8 points
// (cg_circle_sums.hpp), the exp of a batch, and the leg integrals' Gauss-rule
// tables, band loop and erf stream (cg_leg_integrals.hpp), each written once
// over detail/simd.hpp's primitives (AVX-512, AVX2 or NEON: whichever the
// compiler targets). Each is the twin of a scalar loop in those headers: the
// same operations lane by lane, the polynomials by FMA (within an ulp or two
// of the scalar loops, not their bits; the same bits on every vector
// backend, and the fields' bits do not depend on the thread count either
// way). GRAINFLOW_CG_VECTOR is 1 where detail/simd.hpp has a vector backend
// (GRAINFLOW_SIMD >= 1), else 0 (GRAINFLOW_NO_SIMD, or a CPU with none of
// them: the scalar loops; then this header defines nothing else).
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "../detail/simd.hpp"
#include "cg_frame.hpp"
#include "cg_grid.hpp"
#include "cg_kernel.hpp"

// GRAINFLOW_PROFILE_KERNELS: the vector kernels below out of line, so that
// perf names each (docs/performance.md, "Profiling the coarse-graining").
#if defined(GRAINFLOW_PROFILE_KERNELS) && defined(__GNUC__)
#define GRAINFLOW_CG_KERNEL __attribute__((noinline))
#else
#define GRAINFLOW_CG_KERNEL
#endif

#if GRAINFLOW_SIMD >= 1
#define GRAINFLOW_CG_VECTOR 1
// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics
// (the _mm512_undefined_pd() they pass as the masked-off source): a false positive
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
namespace grainflow::observe::cg::vec {

namespace simd = grainflow::detail::simd;
using simd::V8;

/// cg::exp_poly's polynomial lane by lane, by FMA in Estrin's order (4 FMA
/// deep instead of Horner's 12 mul-add pairs: the erf loop and the tables wait
/// on it); within an ulp or two of exp_poly, not its bits.
GRAINFLOW_SIMD_INLINE V8 exp8(V8 x) {
    using E = cg::detail::ExpPoly;
    const V8 n = simd::round(simd::mul(x, simd::set1(E::log2e)));
    const V8 r = simd::fnmadd(n, simd::set1(E::ln2_lo), simd::fnmadd(n, simd::set1(E::ln2_hi), x));
    // a_k = 1/k!: a_12 = lead, a_11 .. a_0 = inv_fact[0 .. 11]
    auto a = [](int k) GRAINFLOW_SIMD_LAMBDA_INLINE { return simd::set1(k == 12 ? E::lead : E::inv_fact[11 - k]); };
    const V8 r2 = simd::mul(r, r), r4 = simd::mul(r2, r2), r8 = simd::mul(r4, r4);
    const V8 q0 = simd::fmadd(a(1), r, a(0)), q1 = simd::fmadd(a(3), r, a(2));
    const V8 q2 = simd::fmadd(a(5), r, a(4)), q3 = simd::fmadd(a(7), r, a(6));
    const V8 q4 = simd::fmadd(a(9), r, a(8)), q5 = simd::fmadd(a(11), r, a(10));
    const V8 s0 = simd::fmadd(q1, r2, q0), s1 = simd::fmadd(q3, r2, q2);
    const V8 s2 = simd::fmadd(q5, r2, q4);
    const V8 t0 = simd::fmadd(s1, r4, s0), t1 = simd::fmadd(a(12), r4, s2);
    return simd::scale2(simd::fmadd(t1, r8, t0), n);
}

/// v[0 .. n - 1] = exp8 of them, in place, 8 at a time (the last ones masked;
/// lane by lane, so the same bits whatever the batch): the circle sums' four
/// exp a circle.
inline void exp_in_place(double* v, std::size_t n) {
    for (std::size_t e = 0; e < n; e += 8) {
        const simd::M8 lanes = simd::mask_of(simd::lanes_below(static_cast<std::ptrdiff_t>(n - e)));
        simd::storeu(lanes, v + e, exp8(simd::loadu(lanes, v + e)));
    }
}

/// The circle sums of one grid row over its aligned block b of 8 columns
/// (cg_circle_sums.hpp, circles_of_rows: the scalar twin beside the call):
/// the n_frame sums of the block's 8 points held in registers over the
/// nlist circles of the row's list that reach the block, stored once per
/// plane at block_sums + q plane. circle(i, t, eyw, gy, qy) gives the list's circle i
/// (its item) and its factors over the block: t, its 8 exp(-dx^2/w^2) lanes;
/// eyw, its row's exp(-dy^2/w^2) times its area and the kernel's norm; gy,
/// its gradient factor in y; qy, dy^2/w^2. column_x: the grid columns' x; gw:
/// grad W = -gw (r_p - c) W; iw2 = 1/w^2; c2: the cut squared (units of w).
template <class CircleAt>
GRAINFLOW_CG_KERNEL inline void circle_block(std::size_t nlist, const CircleAt& circle, std::size_t b,
                                             const double* column_x, double gw, double iw2, double c2, double* block_sums,
                                             std::size_t plane) {
    V8 s[n_frame];
    for (auto& v : s) v = simd::zero();
    const V8 xb = simd::loadu(column_x + 8 * b), vgw = simd::set1(-gw);
    const V8 viw2 = simd::set1(iw2);
    for (std::size_t i = 0; i < nlist; ++i) {
        const double* t;
        double eyw, gy, qy;
        const auto& it = circle(i, t, eyw, gy, qy);
        if (static_cast<std::size_t>(it.cb0 + it.nb) <= b) continue;  // ends left of block b
        const V8 dx = simd::sub(xb, simd::set1(it.cx));
        const V8 qx = simd::mul(simd::mul(dx, dx), viw2);
        const simd::M8 in = simd::cmp_lt(qx, simd::set1(c2 - qy));
        const V8 w = simd::maskz(in, simd::mul(simd::loadu(t), simd::set1(eyw)));
        const V8 wx = simd::mul(w, simd::mul(vgw, dx)), wy = simd::mul(w, simd::set1(gy));
        const V8 vx = simd::set1(it.vx), vy = simd::set1(it.vy);
        s[f_phi] = simd::add(s[f_phi], w);
        s[f_phi_x] = simd::add(s[f_phi_x], wx);
        s[f_phi_y] = simd::add(s[f_phi_y], wy);
        s[f_px] = simd::fmadd(w, vx, s[f_px]);
        s[f_py] = simd::fmadd(w, vy, s[f_py]);
        s[f_px_x] = simd::fmadd(wx, vx, s[f_px_x]);
        s[f_px_y] = simd::fmadd(wy, vx, s[f_px_y]);
        s[f_py_x] = simd::fmadd(wx, vy, s[f_py_x]);
        s[f_py_y] = simd::fmadd(wy, vy, s[f_py_y]);
        s[f_om] = simd::fmadd(w, simd::set1(it.om), s[f_om]);
        s[f_om2] = simd::fmadd(w, simd::set1(it.om2), s[f_om2]);
        s[f_vxx] = simd::fmadd(w, simd::set1(it.vxx), s[f_vxx]);
        s[f_vxy] = simd::fmadd(w, simd::set1(it.vxy), s[f_vxy]);
        s[f_vyy] = simd::fmadd(w, simd::set1(it.vyy), s[f_vyy]);
    }
    for (int q = 0; q < n_frame; ++q) simd::storeu(block_sums + static_cast<std::size_t>(q) * plane, s[q]);
}

/// The leg integrals' erf stream (LegIntegrals::legs_of_rows, the scalar loop
/// beside the call), 8 points at a time: the count points x, uy (relative to
/// the leg's start, units of w; the leg's unit vector hx, hy, its length len,
/// the cut c2 squared) get value = the erf form of the cut line integral
/// (0 outside the cut circle and for intervals shorter than
/// cut_short_interval, which are appended to short_list), exp_perp =
/// exp(-perp^2) (the short intervals' rule reuses it) and point = their grid
/// point (point_of). erf from the 16-interval table by simd::lookup_rows (permutes
/// with AVX-512, row loads and transposes with AVX2), exp by exp8; whole
/// vectors, the last one's lanes past count masked. Returns the points done
/// (all). Needs |t| <= 3.
GRAINFLOW_CG_KERNEL inline int leg_row(int count, const double* x, const double* uy, double* exp_perp, double hx,
                                       double hy, double len, double c2, double* value, std::uint32_t* short_list,
                                       int& n_short, const PointOf& point_of, std::size_t* point) {
    using U = cg::detail::ErfTable16;
    const auto& tab = cg::detail::erf_table16();
    const auto coef = simd::rows16<U::degree + 1>(tab.c[0].data(), tab.rows[0].data());
    const V8 vhx = simd::set1(hx), vhy = simd::set1(hy);
    const V8 vlen = simd::set1(len), vc2 = simd::set1(c2), zero = simd::zero();
    const V8 inv_w = simd::set1(U::inv_width), width = simd::set1(U::width);
    const V8 top = simd::set1(U::intervals - 1), half_pt = simd::set1(0.5);
    const V8 shortv = simd::set1(cg::cut_short_interval);
    const V8 hsp = simd::set1(half_sqrt_pi);
    const V8 vx0 = simd::set1(point_of.x0), vuy0 = simd::set1(point_of.uy0), vinv = simd::set1(point_of.inv_step);
    const V8 vnxp = simd::set1(static_cast<double>(point_of.stride)), vfirst = simd::set1(static_cast<double>(point_of.first));
    auto erf8 = [&](V8 t) GRAINFLOW_SIMD_LAMBDA_INLINE {
        const V8 a = simd::abs(t);
        // min(top, k): top where k >= top, as std::min(k, top) (ties and zeros included)
        const V8 kd = simd::min(top, simd::trunc(simd::mul(a, inv_w)));
        V8 cs[U::degree + 1];
        simd::lookup_rows(coef, simd::index16(kd), cs);
        const V8 z = simd::sub(a, simd::mul(simd::add(kd, half_pt), width));
        auto c = [&](int j) GRAINFLOW_SIMD_LAMBDA_INLINE { return cs[j]; };
        const V8 z2 = simd::mul(z, z), z4 = simd::mul(z2, z2), z8 = simd::mul(z4, z4);
        const V8 p01 = simd::fmadd(c(1), z, c(0));
        const V8 p23 = simd::fmadd(c(3), z, c(2));
        const V8 p45 = simd::fmadd(c(5), z, c(4));
        const V8 p67 = simd::fmadd(c(7), z, c(6));
        const V8 p89 = simd::fmadd(c(9), z, c(8));
        const V8 pab = simd::fmadd(c(11), z, c(10));
        const V8 q0 = simd::fmadd(z2, p23, p01);
        const V8 q1 = simd::fmadd(z2, p67, p45);
        const V8 q2 = simd::fmadd(z2, pab, p89);
        const V8 r = simd::fmadd(z8, simd::fmadd(z4, c(12), q2), simd::fmadd(z4, q1, q0));
        return simd::copysign(r, t);
    };
    // 8 points from q; masked: lanes past count neither read nor written (the
    // last, partial vector; every vector where masks cost nothing,
    // simd::masked_memory_is_cheap, which keeps one copy of the loop)
    auto points8 = [&](int q, auto masked_lanes) GRAINFLOW_SIMD_LAMBDA_INLINE {
        constexpr bool masked = decltype(masked_lanes)::value;
        const simd::M8 lanes = simd::mask_of(simd::lanes_below(count - q));
        auto load = [&](const double* p) GRAINFLOW_SIMD_LAMBDA_INLINE {
            if constexpr (masked) return simd::loadu(lanes, p);
            else return simd::loadu(p);
        };
        auto store = [&](double* p, V8 v) GRAINFLOW_SIMD_LAMBDA_INLINE {
            if constexpr (masked) simd::storeu(lanes, p, v);
            else simd::storeu(p, v);
        };
        const V8 ux = load(x + q);
        const V8 vuy = load(uy + q);
        const V8 uyhx = simd::mul(vuy, vhx), uyhy = simd::mul(vuy, vhy);
        const V8 perp = simd::sub(simd::mul(ux, vhy), uyhx);
        const V8 d2 = simd::mul(perp, perp);
        const V8 par = simd::add(simd::mul(ux, vhx), uyhy);
        const V8 half = simd::sqrt(simd::max(zero, simd::sub(vc2, d2)));
        const V8 npar = simd::neg(par), nhalf = simd::neg(half);  // -par, -half
        const V8 lo = simd::max(nhalf, npar);
        const V8 hi = simd::min(half, simd::sub(vlen, par));
        // the point: its column and row from x and uy (whole steps from the
        // table's first), written out (the stream does not carry it)
        {
            const V8 col = simd::round(simd::mul(simd::sub(ux, vx0), vinv));
            const V8 row = simd::round(simd::mul(simd::sub(vuy, vuy0), vinv));
            const V8 pt = simd::fmadd(row, vnxp, simd::add(col, vfirst));
            if constexpr (masked) simd::store_index(lanes, point + q, pt);
            else simd::store_index(point + q, pt);
        }
        // exp(-perp^2), kept in exp_perp for the short intervals' Gauss rule
        const V8 g = exp8(simd::neg(d2));
        store(exp_perp + q, g);
        const V8 val = simd::mul(simd::mul(hsp, g), simd::sub(erf8(hi), erf8(lo)));
        const simd::M8 inside = simd::cmp_lt(d2, vc2);
        const V8 width_lh = simd::sub(hi, lo);
        const simd::M8 wide = simd::cmp_ge(width_lh, shortv);
        const simd::M8 nonempty = simd::cmp_gt(hi, lo);
        store(value + q, simd::maskz(inside & wide, val));
        // the rare short intervals, listed (only the stream's lanes)
        unsigned m = simd::bits(simd::and_not(inside & nonempty & lanes, wide));
        for (; m; m &= m - 1) short_list[n_short++] = static_cast<std::uint32_t>(q + __builtin_ctz(m));
    };
    int q = 0;
    if constexpr (!simd::masked_memory_is_cheap)
        for (; q + 8 <= count; q += 8) points8(q, std::false_type{});
    for (; q < count; q += 8) points8(q, std::true_type{});
    return count;
}
/// The Gauss rule's tables of one leg over one band (LegIntegrals::leg_tables,
/// the scalar loop beside the call): lanes are the 8 nodes; the columns'
/// values are written by blocks of 8 columns, node-major within a block
/// (column_table[64 (q / 8) + 8 k + q % 8], the 8 vectors of a block
/// contiguous) through an 8 x 8 transpose (scratch: transpose), the rows'
/// row-major (row_table[r * 8 + k]). Only the columns b0 .. b0 + nbox - 1
/// (the leg's box) are made; the others of the blocks hold what transpose
/// held (the block loop masks them).
GRAINFLOW_CG_KERNEL inline void gl_tables(const double* x, int ni, int b0, int nbox, double uy0, int nrow, double lx,
                                          double ly, double len, double step, double ratio, double* column_table,
                                          double* row_table, double* transpose) {
    const V8 s = simd::loadu(cg::gl8_s);
    const V8 wk = simd::mul(simd::loadu(cg::gl8_w), simd::set1(len));
    const V8 vstep = simd::set1(step), step2 = simd::set1(step * step);
    const V8 vratio = simd::set1(ratio);
    // (always inlined: GCC kept it out of line with AVX2, its two V8
    // results through memory)
    auto start = [&](double u0, double l, V8& e, V8& r) GRAINFLOW_SIMD_LAMBDA_INLINE {
        const V8 d = simd::sub(simd::set1(u0), simd::mul(s, simd::set1(l)));
        e = exp8(simd::neg(simd::mul(d, d)));
        r = exp8(simd::neg(simd::add(simd::mul(simd::add(d, d), vstep), step2)));
    };
    V8 e, r;
    start(uy0, ly, e, r);
    for (int q = 0; q < nrow; ++q) {
        simd::storeu(row_table + 8 * q, simd::mul(wk, e));
        e = simd::mul(e, r);
        r = simd::mul(r, vratio);
    }
    start(x[b0], lx, e, r);
    for (int q = b0; q < b0 + nbox; ++q) {
        simd::storeu(transpose + 8 * q, e);
        e = simd::mul(e, r);
        r = simd::mul(r, vratio);
    }
    // transpose 8 x 8 blocks: transpose[q][k] -> column_table[k][q] (columns
    // past ni: whatever transpose holds; the strip loop masks them)
    for (int q0 = 0; q0 < ni; q0 += 8) {
        V8 rr[8];
        for (int i = 0; i < 8; ++i) rr[i] = simd::loadu(transpose + 8 * (q0 + i));
        simd::transpose8(rr);
        for (int k = 0; k < 8; ++k) simd::storeu(column_table + 8 * static_cast<std::size_t>(q0 + k), rr[k]);
    }
}

/// The most blocks of 8 columns leg_band takes (its box masks): a leg whose
/// table is wider (a leg much longer than the kernel's support) goes row by
/// row through the scalar strip.
inline constexpr int max_band_blocks = 8;

/// A leg's points over nrow rows of a band (uys: the rows' y relative to the
/// leg's start, units of w), by aligned blocks of 8 grid columns
/// (LegIntegrals::legs_of_rows, the scalar strip beside the call): the leg's
/// table columns c0 .. c0 + 8 nb - 1 (c0 a multiple of 8, nb <=
/// max_band_blocks; x: their x relative to the leg's start, units of w; b0,
/// ni: the leg's box of columns b0 .. b0 + ni - 1 in the table). Interior
/// points (within c of both ends) get the Gauss rule's value sum_k
/// row_table_k(row) column_table_k(column), times coef (the leg's four
/// coefficients), added to the four stress planes stress + c plane (row
/// stride row_stride; first: the point of the table's first column in the
/// band's first row) by masked FMA on whole aligned blocks; the other points
/// of the capsule go to the stream (stream_x, stream_uy; leg_row finds their
/// points) for the erf form. Returns the stream's length.
GRAINFLOW_CG_KERNEL inline std::size_t leg_band(const double* x, int nb, int b0, int ni, const double* uys, int nrow,
                                                bool use_gl, double lx, double ly, double hx, double hy, double len,
                                                double c2, const double* column_table, const double* row_table,
                                                const double* coef, double* stress, std::size_t plane,
                                                std::size_t first, std::size_t row_stride, double* stream_x,
                                                double* stream_uy) {
    // Block by block, and row by row within a block: a block's columns (x,
    // x - l_x) and its 8 Gauss-rule vectors stay in registers over the rows,
    // and a row's terms are broadcast from these small tables (rows first
    // took 1.6 times as many instructions a block). The operations of a point
    // are the same either way, so are its bits; only the stream's order
    // changes, and a stream point's value goes to its own point.
    simd::mask8 box[max_band_blocks];  // block m's lanes in [b0, b0 + ni)
    for (int m = 0; m < nb && m < max_band_blocks; ++m)
        box[m] = simd::lanes_below(b0 + ni - 8 * m) & ~simd::lanes_below(b0 - 8 * m) & 0xffu;
    constexpr int max_rows = band_rows;  // a band
    alignas(64) double uy2[max_rows], uyb2[max_rows], uyhx[max_rows], uyhy[max_rows];
    for (int r = 0; r < nrow; ++r) {
        const double uy = uys[r], uyb = uy - ly;
        uy2[r] = uy * uy;
        uyb2[r] = uyb * uyb;
        uyhx[r] = uy * hx;
        uyhy[r] = uy * hy;
    }
    const V8 vlx = simd::set1(lx), vhx = simd::set1(hx), vhy = simd::set1(hy);
    const V8 vlen = simd::set1(len), vc2 = simd::set1(c2), zero = simd::zero();
    const V8 cxx = simd::set1(coef[0]), cxy = simd::set1(coef[1]), cyx = simd::set1(coef[2]), cyy = simd::set1(coef[3]);
    std::size_t n = 0;
    for (int m = 0; m < nb; ++m) {
        const V8 ux = simd::loadu(x + 8 * m);
        const V8 ub = simd::sub(ux, vlx);
        const simd::M8 bm = simd::mask_of(box[m]);
        V8 g[8];
        for (int k = 0; k < 8; ++k) g[k] = use_gl ? simd::loadu(column_table + 64 * m + 8 * k) : zero;
        std::size_t p = first + 8 * static_cast<std::size_t>(m);  // the block's first point in row r
        for (int r = 0; r < nrow; ++r, p += row_stride) {
            const V8 da = simd::fmadd(ux, ux, simd::set1(uy2[r]));
            const V8 db = simd::fmadd(ub, ub, simd::set1(uyb2[r]));
            const simd::M8 ina = simd::cmp_lt(da, vc2), inb = simd::cmp_lt(db, vc2);
            const simd::M8 interior = use_gl ? ina & inb & bm : simd::mask_of(0u);
            if (simd::any(interior)) {
                const double* row_k = row_table + 8 * r;
                V8 J = simd::mul(simd::set1(row_k[0]), g[0]);
                for (int k = 1; k < 8; ++k) J = simd::fmadd(simd::set1(row_k[k]), g[k], J);
                double* s0 = stress + p;
                double* s1 = s0 + plane;
                double* s2 = s1 + plane;
                double* s3 = s2 + plane;
                auto acc = [&](double* sq, V8 cq) GRAINFLOW_SIMD_LAMBDA_INLINE {
                    const V8 old = simd::loadu(sq);
                    simd::storeu(sq, simd::select(interior, simd::fmadd(cq, J, old), old));
                };
                acc(s0, cxx);
                acc(s1, cxy);
                acc(s2, cyx);
                acc(s3, cyy);
            }
            const V8 perp = simd::fmsub(ux, vhy, simd::set1(uyhx[r]));
            const V8 par = simd::fmadd(ux, vhx, simd::set1(uyhy[r]));
            const simd::M8 beside = simd::cmp_lt(simd::mul(perp, perp), vc2) & simd::cmp_gt(par, zero) &
                                    simd::cmp_lt(par, vlen);
            const simd::M8 rim = simd::and_not(bm & (ina | inb | beside), interior);
            {
                // compressed in registers and stored whole (the stream has 8
                // lanes of slack): the compressing stores to memory are
                // microcoded on Zen 4 and 5 (perf put a large share of this
                // loop on the instructions after them); no branch on an empty
                // rim (it mispredicted)
                simd::storeu(stream_uy + n, simd::set1(uys[r]));  // (the row's uy in every lane: no compress)
                // (the points are not stored: leg_row finds them from x and
                // uy, a compress fewer here for every block and row)
                n += simd::compress_append(rim, ux, stream_x + n);
            }
        }
    }
    return n;
}

}  // namespace grainflow::observe::cg::vec
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#else
#define GRAINFLOW_CG_VECTOR 0
#endif
