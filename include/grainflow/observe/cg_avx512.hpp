#pragma once
// The coarse-graining's AVX-512 kernels (docs/architecture.md,
// "Coarse-graining observer", phase 3), the only intrinsics of observe/: the
// circle sums' block of 8 points (cg_circle_sums.hpp), the exp of a batch,
// and the leg integrals' Gauss-rule tables, band loop and erf stream
// (cg_leg_integrals.hpp). Each is the twin of a scalar loop in those headers:
// the same operations lane by lane, the polynomials by FMA (within an ulp or
// two of the scalar loops, not their bits; the fields' bits do not depend on
// the thread count either way). GRAINFLOW_CG_AVX512 is 1 where the compiler
// targets AVX-512 F and DQ and GRAINFLOW_NO_AVX512 is not defined, else 0
// (then this header defines nothing else).
#include <cstddef>
#include <cstdint>
#if defined(__AVX512F__) && !defined(GRAINFLOW_NO_AVX512)
#include <immintrin.h>
#endif

#include "cg_frame.hpp"
#include "cg_grid.hpp"
#include "cg_kernel.hpp"

// GRAINFLOW_PROFILE_KERNELS: the AVX-512 kernels below out of line, so that
// perf names each (docs/performance.md, "Profiling the coarse-graining").
#if defined(GRAINFLOW_PROFILE_KERNELS) && defined(__GNUC__)
#define GRAINFLOW_CG_KERNEL __attribute__((noinline))
#else
#define GRAINFLOW_CG_KERNEL
#endif

#if defined(__AVX512F__) && defined(__AVX512DQ__) && !defined(GRAINFLOW_NO_AVX512)
#define GRAINFLOW_CG_AVX512 1
// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics
// (the _mm512_undefined_pd() they pass as the masked-off source): a false positive
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
namespace grainflow::observe::cg::avx512 {

/// The first min(k, 8) lanes (none for k <= 0): a loop's last, partial vector.
inline __mmask8 lanes_below(std::ptrdiff_t k) {
    if (k >= 8) return static_cast<__mmask8>(0xff);
    return k <= 0 ? static_cast<__mmask8>(0) : static_cast<__mmask8>((1u << k) - 1u);
}

/// cg::exp_poly's polynomial lane by lane, by FMA in Estrin's order (4 FMA
/// deep instead of Horner's 12 mul-add pairs: the erf loop and the tables wait
/// on it); within an ulp or two of exp_poly, not its bits.
inline __m512d exp8(__m512d x) {
    using E = cg::detail::ExpPoly;
    const __m512d n = _mm512_roundscale_pd(_mm512_mul_pd(x, _mm512_set1_pd(E::log2e)),
                                           _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    const __m512d r = _mm512_fnmadd_pd(n, _mm512_set1_pd(E::ln2_lo), _mm512_fnmadd_pd(n, _mm512_set1_pd(E::ln2_hi), x));
    // a_k = 1/k!: a_12 = lead, a_11 .. a_0 = inv_fact[0 .. 11]
    auto a = [](int k) { return _mm512_set1_pd(k == 12 ? E::lead : E::inv_fact[11 - k]); };
    const __m512d r2 = _mm512_mul_pd(r, r), r4 = _mm512_mul_pd(r2, r2), r8 = _mm512_mul_pd(r4, r4);
    const __m512d q0 = _mm512_fmadd_pd(a(1), r, a(0)), q1 = _mm512_fmadd_pd(a(3), r, a(2));
    const __m512d q2 = _mm512_fmadd_pd(a(5), r, a(4)), q3 = _mm512_fmadd_pd(a(7), r, a(6));
    const __m512d q4 = _mm512_fmadd_pd(a(9), r, a(8)), q5 = _mm512_fmadd_pd(a(11), r, a(10));
    const __m512d s0 = _mm512_fmadd_pd(q1, r2, q0), s1 = _mm512_fmadd_pd(q3, r2, q2);
    const __m512d s2 = _mm512_fmadd_pd(q5, r2, q4);
    const __m512d t0 = _mm512_fmadd_pd(s1, r4, s0), t1 = _mm512_fmadd_pd(a(12), r4, s2);
    return _mm512_scalef_pd(_mm512_fmadd_pd(t1, r8, t0), n);
}

/// v[0 .. n - 1] = exp8 of them, in place, 8 at a time (the last ones masked;
/// lane by lane, so the same bits whatever the batch): the circle sums' four
/// exp a circle.
inline void exp_in_place(double* v, std::size_t n) {
    for (std::size_t e = 0; e < n; e += 8) {
        const __mmask8 lanes = lanes_below(static_cast<std::ptrdiff_t>(n - e));
        _mm512_mask_storeu_pd(v + e, lanes, exp8(_mm512_maskz_loadu_pd(lanes, v + e)));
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
    __m512d s[n_frame];
    for (auto& v : s) v = _mm512_setzero_pd();
    const __m512d xb = _mm512_loadu_pd(column_x + 8 * b), vgw = _mm512_set1_pd(-gw);
    const __m512d viw2 = _mm512_set1_pd(iw2);
    for (std::size_t i = 0; i < nlist; ++i) {
        const double* t;
        double eyw, gy, qy;
        const auto& it = circle(i, t, eyw, gy, qy);
        if (static_cast<std::size_t>(it.cb0 + it.nb) <= b) continue;  // ends left of block b
        const __m512d dx = _mm512_sub_pd(xb, _mm512_set1_pd(it.cx));
        const __m512d qx = _mm512_mul_pd(_mm512_mul_pd(dx, dx), viw2);
        const __mmask8 in = _mm512_cmp_pd_mask(qx, _mm512_set1_pd(c2 - qy), _CMP_LT_OQ);
        const __m512d w = _mm512_maskz_mul_pd(in, _mm512_loadu_pd(t), _mm512_set1_pd(eyw));
        const __m512d wx = _mm512_mul_pd(w, _mm512_mul_pd(vgw, dx)), wy = _mm512_mul_pd(w, _mm512_set1_pd(gy));
        const __m512d vx = _mm512_set1_pd(it.vx), vy = _mm512_set1_pd(it.vy);
        s[f_phi] = _mm512_add_pd(s[f_phi], w);
        s[f_phi_x] = _mm512_add_pd(s[f_phi_x], wx);
        s[f_phi_y] = _mm512_add_pd(s[f_phi_y], wy);
        s[f_px] = _mm512_fmadd_pd(w, vx, s[f_px]);
        s[f_py] = _mm512_fmadd_pd(w, vy, s[f_py]);
        s[f_px_x] = _mm512_fmadd_pd(wx, vx, s[f_px_x]);
        s[f_px_y] = _mm512_fmadd_pd(wy, vx, s[f_px_y]);
        s[f_py_x] = _mm512_fmadd_pd(wx, vy, s[f_py_x]);
        s[f_py_y] = _mm512_fmadd_pd(wy, vy, s[f_py_y]);
        s[f_om] = _mm512_fmadd_pd(w, _mm512_set1_pd(it.om), s[f_om]);
        s[f_om2] = _mm512_fmadd_pd(w, _mm512_set1_pd(it.om2), s[f_om2]);
        s[f_vxx] = _mm512_fmadd_pd(w, _mm512_set1_pd(it.vxx), s[f_vxx]);
        s[f_vxy] = _mm512_fmadd_pd(w, _mm512_set1_pd(it.vxy), s[f_vxy]);
        s[f_vyy] = _mm512_fmadd_pd(w, _mm512_set1_pd(it.vyy), s[f_vyy]);
    }
    for (int q = 0; q < n_frame; ++q) _mm512_storeu_pd(block_sums + static_cast<std::size_t>(q) * plane, s[q]);
}

/// The leg integrals' erf stream (LegIntegrals::legs_of_rows, the scalar loop
/// beside the call), 8 points at a time: the count points x, uy (relative to
/// the leg's start, units of w; the leg's unit vector hx, hy, its length len,
/// the cut c2 squared) get value = the erf form of the cut line integral
/// (0 outside the cut circle and for intervals shorter than
/// cut_short_interval, which are appended to short_list), exp_perp =
/// exp(-perp^2) (the short intervals' rule reuses it) and point = their grid
/// point (point_of). erf from the 16-interval table by permutes, exp by exp8;
/// the last lanes masked. Returns the points done (all). Needs |t| <= 3.
GRAINFLOW_CG_KERNEL inline int leg_row_avx512(int count, const double* x, const double* uy, double* exp_perp, double hx,
                                              double hy, double len, double c2, double* value, std::uint32_t* short_list,
                                              int& n_short, const PointOf& point_of, std::size_t* point) {
    using U = cg::detail::ErfTable16;
    const auto& tab = cg::detail::erf_table16();
    __m512d lo_c[U::degree + 1], hi_c[U::degree + 1];
    for (int j = 0; j <= U::degree; ++j) {
        lo_c[j] = _mm512_load_pd(tab.c[static_cast<std::size_t>(j)].data());
        hi_c[j] = _mm512_load_pd(tab.c[static_cast<std::size_t>(j)].data() + 8);
    }
    const __m512d vhx = _mm512_set1_pd(hx), vhy = _mm512_set1_pd(hy);
    const __m512d vlen = _mm512_set1_pd(len), vc2 = _mm512_set1_pd(c2), zero = _mm512_setzero_pd();
    const __m512d inv_w = _mm512_set1_pd(U::inv_width), width = _mm512_set1_pd(U::width);
    const __m512d top = _mm512_set1_pd(U::intervals - 1), half_pt = _mm512_set1_pd(0.5);
    const __m512d shortv = _mm512_set1_pd(cg::cut_short_interval);
    const __m512d hsp = _mm512_set1_pd(half_sqrt_pi);
    const __m512d sign = _mm512_set1_pd(-0.0);
    const __m512d vx0 = _mm512_set1_pd(point_of.x0), vuy0 = _mm512_set1_pd(point_of.uy0), vinv = _mm512_set1_pd(point_of.inv_step);
    const __m512d vnxp = _mm512_set1_pd(static_cast<double>(point_of.stride)), vfirst = _mm512_set1_pd(static_cast<double>(point_of.first));
    auto erf8 = [&](__m512d t) {
        const __m512d a = _mm512_andnot_pd(sign, t);
        // (operands of min/max swapped: _mm512_min_pd(b, a) is std::min(a, b), ties and zeros included)
        const __m512d kd = _mm512_min_pd(top, _mm512_roundscale_pd(_mm512_mul_pd(a, inv_w), _MM_FROUND_TO_ZERO));
        const __m512i k = _mm512_cvtepi32_epi64(_mm512_cvttpd_epi32(kd));
        const __m512d z = _mm512_sub_pd(a, _mm512_mul_pd(_mm512_add_pd(kd, half_pt), width));
        auto c = [&](int j) { return _mm512_permutex2var_pd(lo_c[j], k, hi_c[j]); };
        const __m512d z2 = _mm512_mul_pd(z, z), z4 = _mm512_mul_pd(z2, z2), z8 = _mm512_mul_pd(z4, z4);
        const __m512d p01 = _mm512_fmadd_pd(c(1), z, c(0));
        const __m512d p23 = _mm512_fmadd_pd(c(3), z, c(2));
        const __m512d p45 = _mm512_fmadd_pd(c(5), z, c(4));
        const __m512d p67 = _mm512_fmadd_pd(c(7), z, c(6));
        const __m512d p89 = _mm512_fmadd_pd(c(9), z, c(8));
        const __m512d pab = _mm512_fmadd_pd(c(11), z, c(10));
        const __m512d q0 = _mm512_fmadd_pd(z2, p23, p01);
        const __m512d q1 = _mm512_fmadd_pd(z2, p67, p45);
        const __m512d q2 = _mm512_fmadd_pd(z2, pab, p89);
        const __m512d r = _mm512_fmadd_pd(z8, _mm512_fmadd_pd(z4, c(12), q2), _mm512_fmadd_pd(z4, q1, q0));
        // copysign(r, t)
        return _mm512_or_pd(_mm512_andnot_pd(sign, r), _mm512_and_pd(sign, t));
    };
    int q = 0;
    for (; q < count; q += 8) {
        // the last columns masked: lanes past the row are neither read nor written
        const __mmask8 lanes = lanes_below(count - q);
        const __m512d ux = _mm512_maskz_loadu_pd(lanes, x + q);
        const __m512d vuy = _mm512_maskz_loadu_pd(lanes, uy + q);
        const __m512d uyhx = _mm512_mul_pd(vuy, vhx), uyhy = _mm512_mul_pd(vuy, vhy);
        const __m512d perp = _mm512_sub_pd(_mm512_mul_pd(ux, vhy), uyhx);
        const __m512d d2 = _mm512_mul_pd(perp, perp);
        const __m512d par = _mm512_add_pd(_mm512_mul_pd(ux, vhx), uyhy);
        const __m512d half = _mm512_sqrt_pd(_mm512_max_pd(zero, _mm512_sub_pd(vc2, d2)));
        const __m512d npar = _mm512_xor_pd(par, sign), nhalf = _mm512_xor_pd(half, sign);  // -par, -half
        const __m512d lo = _mm512_max_pd(nhalf, npar);
        const __m512d hi = _mm512_min_pd(half, _mm512_sub_pd(vlen, par));
        // the point: its column and row from x and uy (whole steps from the
        // table's first), written out (the stream does not carry it)
        {
            const __m512d col = _mm512_roundscale_pd(_mm512_mul_pd(_mm512_sub_pd(ux, vx0), vinv), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
            const __m512d row = _mm512_roundscale_pd(_mm512_mul_pd(_mm512_sub_pd(vuy, vuy0), vinv), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
            const __m512d pt = _mm512_fmadd_pd(row, vnxp, _mm512_add_pd(col, vfirst));
            _mm512_mask_storeu_epi64(point + q, lanes, _mm512_cvtpd_epi64(pt));
        }
        // exp(-perp^2), kept in exp_perp for the short intervals' Gauss rule
        const __m512d g = exp8(_mm512_xor_pd(d2, sign));
        _mm512_mask_storeu_pd(exp_perp + q, lanes, g);
        const __m512d val = _mm512_mul_pd(_mm512_mul_pd(hsp, g), _mm512_sub_pd(erf8(hi), erf8(lo)));
        const __mmask8 inside = _mm512_cmp_pd_mask(d2, vc2, _CMP_LT_OQ);
        const __m512d width_lh = _mm512_sub_pd(hi, lo);
        const __mmask8 wide = _mm512_cmp_pd_mask(width_lh, shortv, _CMP_GE_OQ);
        const __mmask8 nonempty = _mm512_cmp_pd_mask(hi, lo, _CMP_GT_OQ);
        _mm512_mask_storeu_pd(value + q, lanes, _mm512_maskz_mov_pd(static_cast<__mmask8>(inside & wide), val));
        // the rare short intervals, listed (only the stream's lanes)
        unsigned m = static_cast<unsigned>(inside & static_cast<__mmask8>(~wide) & nonempty & lanes);
        for (; m; m &= m - 1) short_list[n_short++] = static_cast<std::uint32_t>(q + __builtin_ctz(m));
    }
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
GRAINFLOW_CG_KERNEL inline void gl_tables_avx512(const double* x, int ni, int b0, int nbox, double uy0, int nrow,
                                                 double lx, double ly, double len, double step, double ratio,
                                                 double* column_table, double* row_table, double* transpose) {
    const __m512d s = _mm512_loadu_pd(cg::gl8_s);
    const __m512d wk = _mm512_mul_pd(_mm512_loadu_pd(cg::gl8_w), _mm512_set1_pd(len));
    const __m512d vstep = _mm512_set1_pd(step), step2 = _mm512_set1_pd(step * step);
    const __m512d vratio = _mm512_set1_pd(ratio), sign = _mm512_set1_pd(-0.0);
    auto start = [&](double u0, double l, __m512d& e, __m512d& r) {
        const __m512d d = _mm512_sub_pd(_mm512_set1_pd(u0), _mm512_mul_pd(s, _mm512_set1_pd(l)));
        e = exp8(_mm512_xor_pd(_mm512_mul_pd(d, d), sign));
        r = exp8(_mm512_xor_pd(_mm512_add_pd(_mm512_mul_pd(_mm512_add_pd(d, d), vstep), step2), sign));
    };
    __m512d e, r;
    start(uy0, ly, e, r);
    for (int q = 0; q < nrow; ++q) {
        _mm512_storeu_pd(row_table + 8 * q, _mm512_mul_pd(wk, e));
        e = _mm512_mul_pd(e, r);
        r = _mm512_mul_pd(r, vratio);
    }
    start(x[b0], lx, e, r);
    for (int q = b0; q < b0 + nbox; ++q) {
        _mm512_storeu_pd(transpose + 8 * q, e);
        e = _mm512_mul_pd(e, r);
        r = _mm512_mul_pd(r, vratio);
    }
    // transpose 8 x 8 blocks: transpose[q][k] -> column_table[k][q] (columns
    // past ni: whatever transpose holds; the strip loop masks them)
    const __m512i lo2 = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi2 = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
    const __m512i lo4 = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11), hi4 = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
    for (int q0 = 0; q0 < ni; q0 += 8) {
        __m512d rr[8], t[8], u[8];
        for (int i = 0; i < 8; ++i) rr[i] = _mm512_loadu_pd(transpose + 8 * (q0 + i));
        for (int i = 0; i < 4; ++i) {
            t[2 * i] = _mm512_unpacklo_pd(rr[2 * i], rr[2 * i + 1]);      // k = 0 2 4 6 of rows 2i, 2i+1
            t[2 * i + 1] = _mm512_unpackhi_pd(rr[2 * i], rr[2 * i + 1]);  // k = 1 3 5 7
        }
        for (int h = 0; h < 2; ++h) {  // rows 0-3, then 4-7
            u[4 * h + 0] = _mm512_permutex2var_pd(t[4 * h + 0], lo2, t[4 * h + 2]);  // k = 0 | 4
            u[4 * h + 1] = _mm512_permutex2var_pd(t[4 * h + 0], hi2, t[4 * h + 2]);  // k = 2 | 6
            u[4 * h + 2] = _mm512_permutex2var_pd(t[4 * h + 1], lo2, t[4 * h + 3]);  // k = 1 | 5
            u[4 * h + 3] = _mm512_permutex2var_pd(t[4 * h + 1], hi2, t[4 * h + 3]);  // k = 3 | 7
        }
        const int kof[4][2] = {{0, 4}, {2, 6}, {1, 5}, {3, 7}};
        for (int i = 0; i < 4; ++i) {
            double* g0 = column_table + 8 * static_cast<std::size_t>(q0 + kof[i][0]);
            double* g1 = column_table + 8 * static_cast<std::size_t>(q0 + kof[i][1]);
            _mm512_storeu_pd(g0, _mm512_permutex2var_pd(u[i], lo4, u[4 + i]));
            _mm512_storeu_pd(g1, _mm512_permutex2var_pd(u[i], hi4, u[4 + i]));
        }
    }
}

/// The most blocks of 8 columns leg_band_avx512 takes (its box masks): a leg
/// whose table is wider (a leg much longer than the kernel's support) goes
/// row by row through the scalar strip.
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
/// of the capsule go to the stream (stream_x, stream_uy; leg_row_avx512 finds
/// their points) for the erf form. Returns the stream's length.
GRAINFLOW_CG_KERNEL inline std::size_t leg_band_avx512(const double* x, int nb, int b0, int ni, const double* uys,
                                                       int nrow, bool use_gl, double lx, double ly, double hx, double hy,
                                                       double len, double c2, const double* column_table,
                                                       const double* row_table, const double* coef, double* stress,
                                                       std::size_t plane, std::size_t first, std::size_t row_stride,
                                                       double* stream_x, double* stream_uy) {
    // Block by block, and row by row within a block: a block's columns (x,
    // x - l_x) and its 8 Gauss-rule vectors stay in registers over the rows,
    // and a row's terms are broadcast from these small tables (rows first
    // took 1.6 times as many instructions a block). The operations of a point
    // are the same either way, so are its bits; only the stream's order
    // changes, and a stream point's value goes to its own point.
    __mmask8 box[max_band_blocks];  // block m's lanes in [b0, b0 + ni)
    for (int m = 0; m < nb && m < max_band_blocks; ++m)
        box[m] = static_cast<__mmask8>(lanes_below(b0 + ni - 8 * m) & ~lanes_below(b0 - 8 * m));
    constexpr int max_rows = band_rows;  // a band
    alignas(64) double uy2[max_rows], uyb2[max_rows], uyhx[max_rows], uyhy[max_rows];
    for (int r = 0; r < nrow; ++r) {
        const double uy = uys[r], uyb = uy - ly;
        uy2[r] = uy * uy;
        uyb2[r] = uyb * uyb;
        uyhx[r] = uy * hx;
        uyhy[r] = uy * hy;
    }
    const __m512d vlx = _mm512_set1_pd(lx), vhx = _mm512_set1_pd(hx), vhy = _mm512_set1_pd(hy);
    const __m512d vlen = _mm512_set1_pd(len), vc2 = _mm512_set1_pd(c2), zero = _mm512_setzero_pd();
    const __m512d cxx = _mm512_set1_pd(coef[0]), cxy = _mm512_set1_pd(coef[1]), cyx = _mm512_set1_pd(coef[2]),
                  cyy = _mm512_set1_pd(coef[3]);
    std::size_t n = 0;
    for (int m = 0; m < nb; ++m) {
        const __m512d ux = _mm512_loadu_pd(x + 8 * m);
        const __m512d ub = _mm512_sub_pd(ux, vlx);
        const __mmask8 bm = box[m];
        __m512d g[8];
        for (int k = 0; k < 8; ++k) g[k] = use_gl ? _mm512_loadu_pd(column_table + 64 * m + 8 * k) : zero;
        std::size_t p = first + 8 * static_cast<std::size_t>(m);  // the block's first point in row r
        for (int r = 0; r < nrow; ++r, p += row_stride) {
            const __m512d da = _mm512_fmadd_pd(ux, ux, _mm512_set1_pd(uy2[r]));
            const __m512d db = _mm512_fmadd_pd(ub, ub, _mm512_set1_pd(uyb2[r]));
            const __mmask8 ina = _mm512_cmp_pd_mask(da, vc2, _CMP_LT_OQ), inb = _mm512_cmp_pd_mask(db, vc2, _CMP_LT_OQ);
            const __mmask8 interior = use_gl ? static_cast<__mmask8>(ina & inb & bm) : static_cast<__mmask8>(0);
            if (interior) {
                const double* row_k = row_table + 8 * r;
                __m512d J = _mm512_mul_pd(_mm512_set1_pd(row_k[0]), g[0]);
                for (int k = 1; k < 8; ++k) J = _mm512_fmadd_pd(_mm512_set1_pd(row_k[k]), g[k], J);
                double* s0 = stress + p;
                double* s1 = s0 + plane;
                double* s2 = s1 + plane;
                double* s3 = s2 + plane;
                _mm512_storeu_pd(s0, _mm512_mask3_fmadd_pd(cxx, J, _mm512_loadu_pd(s0), interior));
                _mm512_storeu_pd(s1, _mm512_mask3_fmadd_pd(cxy, J, _mm512_loadu_pd(s1), interior));
                _mm512_storeu_pd(s2, _mm512_mask3_fmadd_pd(cyx, J, _mm512_loadu_pd(s2), interior));
                _mm512_storeu_pd(s3, _mm512_mask3_fmadd_pd(cyy, J, _mm512_loadu_pd(s3), interior));
            }
            const __m512d perp = _mm512_fmsub_pd(ux, vhy, _mm512_set1_pd(uyhx[r]));
            const __m512d par = _mm512_fmadd_pd(ux, vhx, _mm512_set1_pd(uyhy[r]));
            const __mmask8 beside = static_cast<__mmask8>(
                _mm512_cmp_pd_mask(_mm512_mul_pd(perp, perp), vc2, _CMP_LT_OQ) &
                _mm512_cmp_pd_mask(par, zero, _CMP_GT_OQ) & _mm512_cmp_pd_mask(par, vlen, _CMP_LT_OQ));
            const __mmask8 rim = static_cast<__mmask8>(bm & ~interior & (ina | inb | beside));
            {
                // compressed in registers and stored whole (the stream has 8
                // lanes of slack): the compressing stores to memory are
                // microcoded on Zen 4 and 5 (perf put a large share of this
                // loop on the instructions after them); no branch on an empty
                // rim (it mispredicted)
                _mm512_storeu_pd(stream_x + n, _mm512_maskz_compress_pd(rim, ux));
                _mm512_storeu_pd(stream_uy + n, _mm512_set1_pd(uys[r]));  // (the row's uy in every lane: no compress)
                // (the points are not stored: leg_row_avx512 finds them from
                // x and uy, a compress fewer here for every block and row)
                n += static_cast<std::size_t>(__builtin_popcount(rim));
            }
        }
    }
    return n;
}

}  // namespace grainflow::observe::cg::avx512
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#else
#define GRAINFLOW_CG_AVX512 0
#endif
