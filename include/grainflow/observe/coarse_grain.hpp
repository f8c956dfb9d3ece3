#pragma once
// observe::CoarseGrain: time-averaged continuum fields on a regular grid,
// accumulated during the run (docs/physics.md,
// "Coarse-graining"; docs/architecture.md, "Coarse-graining observer").
//
// Per frame, at every grid point r_p, with W the cut Gaussian (cg_kernel.hpp),
// A_a = pi R_a^2 the area of circle a, v_a its centre's own velocity, w_a its
// body's spin:
//   phi = sum A_a W,  p = sum A_a v_a W,  v = p / phi,
//   Omega = sum A_a w_a W / phi,  Omega_fl = sum A_a (w_a - Omega)^2 W / phi,
//   T_g = sum A_a |v_a - v|^2 W / (2 phi),
//   sigma_k = -sum A_a (v_a - v) (x) (v_a - v) W      (kinetic stress),
//   sigma   = -sum_legs f (x) l J(r_p; leg)            (contact stress),
// J the exact line integral of W along the leg. Legs of a pair contact (force
// f on the body of circle a, branch vectors from the records): for bodies of
// several circles two legs, from b's body centre of mass to the contact point
// and on to a's (l = the leg's vector, pointing towards a's body, so that
// f (x) l > 0 for a repulsive contact); for one-circle bodies the two legs are
// collinear and are one, b's centre to a's (the study's formula). A wall
// contact: one leg from the contact point to the body's centre of mass.
// Gradients from the analytic gradient of the kernel: grad W(r_p - c) =
// -2 (r_p - c)/w^2 W (times Kernel::gradient_factor(), 1 + 1.1e-3, which
// makes it exact for linear fields: cg_kernel.hpp), so grad phi and grad p are
// sums like phi's, and
//   grad v = (grad p - v (x) grad phi) / phi,  (grad v)_ab = d v_a / d x_b.
// Derived: P = -tr(sigma)/2, |tau| = sqrt(((s_xx - s_yy)/2)^2 + s_xy^2) with
// s_xy the symmetric part (s_xy + s_yx)/2; D = sym(grad v); shear rate
// gamma_dot = 2 sqrt(((D_xx - D_yy)/2)^2 + D_xy^2) (= gamma for v_x = gamma y);
// inertial number I = gamma_dot d / sqrt(P / rho), d the mean circle diameter,
// rho = 1.
//
// Averages: phi, sigma, P and |tau| over all frames; the ratios (v, speed,
// Omega, Omega_fl, T_g, sigma_k, grad v) over the frames where the point's phi
// >= phi_min; mu_frames = |tau|/P and I_frames over the frames where also
// P > 0. From the averaged fields: mu = |tau(<sigma>)| / <P>, shear_rate from
// <grad v>, inertial_number from it and <P>. Points with no valid frame hold 0
// (frames_valid says how many frames each point has).
//
// Layout (docs/architecture.md): a gather by grid rows. Phase 1, per circle
// and per leg (independent): the grid rows and columns within reach, and the
// separable exponentials of the columns and rows. Then a list of the circles
// reaching each row (ordered by first block of 8 columns, then circle), and
// of the legs reaching each band of 32 rows (in leg order; counting sorts).
// Phase 2, per grid row and block of 8 columns (circles) and per band
// (legs): the points summed over the list in that order. Each row or
// band is written by one worker only and each point's sum has a fixed order,
// so the fields do not depend on the number of threads that split the rows
// and bands.
#include <Eigen/Core>
#include <Eigen/Dense>
#if defined(__AVX512F__) && !defined(GRAINFLOW_NO_AVX512)
#include <immintrin.h>
#endif
#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <cstdint>
#include <numbers>
#include <span>
#include <utility>
#include <string>
#include <vector>

#include "../contact/records.hpp"
#include "../error.hpp"
#include "../parallel.hpp"
#include "../state.hpp"
#include "cg_kernel.hpp"
#include "field_set.hpp"

// GRAINFLOW_PROFILE_KERNELS: the AVX-512 kernels below out of line, so that
// perf names each (docs/performance.md, "Profiling the coarse-graining").
#if defined(GRAINFLOW_PROFILE_KERNELS) && defined(__GNUC__)
#define GRAINFLOW_CG_KERNEL __attribute__((noinline))
#else
#define GRAINFLOW_CG_KERNEL
#endif
namespace grainflow::observe {

struct CoarseGrainDef {
    // the grid: points x0, x0 + h, ... up to x1 (and y); the study's lateral grid
    double x0 = -38.5, x1 = 48.5;  ///< [d]
    double y0 = 1.5, y1 = 148.5;   ///< [d]
    double spacing = 1.0;          ///< h [d]
    double width = 1.414;          ///< kernel width w [d] (docs/physics.md, "Coarse-graining")
    double cut = 3.0;              ///< kernel cut-off radius in units of w
    std::int64_t sample_every = 100;  ///< steps between frames (100 x dt 1e-4 = the study's 0.01)
    /// A frame's point enters the ratio fields only where its phi >= phi_min
    /// (a point reached only by the kernel's tail of one grain has no flow
    /// to speak of). In [0, 1).
    double phi_min = 0.05;
    bool contact_stress = true;  ///< false: no contact stress (and no P, tau, mu, I): the cheaper fields only
    // the mu(I) table (mu_of_i): points of the averaged fields with
    double flow_phi_min = 0.5;    ///< <phi> >= this ...
    double flow_shear_min = 0.0;  ///< ... and shear_rate > this [1/sqrt(d/g)], <P> > 0
    double log10_i_min = -4, log10_i_max = 0;  ///< bins in log10 I
    int i_bins = 16;

    /// The study's grids (docs/physics.md, "Coarse-graining").
    static CoarseGrainDef lateral_study() { return {}; }
    static CoarseGrainDef two_orifice_study() {
        CoarseGrainDef d;
        d.x0 = -68.5;
        d.x1 = 68.5;
        return d;
    }
};

/// One bin of the mu(I) table.
struct MuIBin {
    double log10_i_lo = 0, log10_i_hi = 0;
    std::size_t points = 0;  ///< grid points in the bin
    double i_mean = 0;       ///< mean I of those points
    double mu_mean = 0, mu_std = 0;
};

/// One straight leg of a contact's branch path and the contact's force: it
/// adds -f (x) l J(r_p) to the contact stress (J: the kernel's line integral
/// from a to a + l).
struct StressLeg {
    double ax = 0, ay = 0;  ///< start [d]
    double lx = 0, ly = 0;  ///< leg vector [d]
    double fx = 0, fy = 0;  ///< force [rho d^2 g]
};

/// The legs of one contact record (see the file comment); `one_leg`: the two
/// legs of a pair are collinear (one-circle bodies) and are joined.
template <class Out>
void append_legs(const ContactRecord& r, bool one_leg, Out& out) {
    if (!r.touching) return;
    if (r.key.wall) {  // contact point -> a's centre of mass
        out.push_back({r.px, r.py, -r.branch_ax, -r.branch_ay, r.fx, r.fy});
        return;
    }
    const double bx = r.px - r.branch_bx, by = r.py - r.branch_by;  // b's centre of mass
    if (one_leg) {
        out.push_back({bx, by, r.branch_bx - r.branch_ax, r.branch_by - r.branch_ay, r.fx, r.fy});
    } else {
        out.push_back({bx, by, r.branch_bx, r.branch_by, r.fx, r.fy});      // b's centre -> contact point
        out.push_back({r.px, r.py, -r.branch_ax, -r.branch_ay, r.fx, r.fy});  // contact point -> a's centre
    }
}

namespace detail {
/// The grid rows of a band of CoarseGrain::legs_of_rows (a band holds most
/// legs whole; larger bands were no faster on the study's grid: CHANGELOG.md).
inline constexpr int band_rows = 32;

/// Where a stream point of a leg in a band is: point first + row stride + col,
/// col = (x - x0) / step and row = (uy - uy0) / step (whole numbers, rounded).
struct PointOf {
    double x0, uy0, inv_step;
    std::size_t first, stride;
    std::size_t operator()(double x, double uy) const {
        return first + static_cast<std::size_t>(std::nearbyint((uy - uy0) * inv_step)) * stride +
               static_cast<std::size_t>(std::nearbyint((x - x0) * inv_step));
    }
};

#if defined(__AVX512F__) && defined(__AVX512DQ__) && !defined(GRAINFLOW_NO_AVX512)
#define GRAINFLOW_CG_AVX512 1
// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics
// (the _mm512_undefined_pd() they pass as the masked-off source): a false positive
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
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

/// CoarseGrain's loop over a leg's points in a band of rows (see legs_of_rows;
/// the point's x and y relative to the leg, in units of w, per lane), 8 at a time: the
/// scalar loop's operations lane by lane, its polynomials by FMA (so within an
/// ulp or two of the scalar loop, not its bits; the fields' bits do not depend
/// on the thread count either way);
/// erf from the 16-interval table by permutes, exp(-perp^2) by exp8 (written
/// to gq), each point's grid point (at: from x and uy, written to sp); the
/// last lanes masked. Returns the columns done (all). Needs |t| <= 3.
GRAINFLOW_CG_KERNEL inline int leg_row_avx512(int ni, const double* x, const double* uy, double* gq, double hx, double hy,
                          double len, double c2, double* v, std::uint32_t* shrt, int& n_short, const PointOf& at,
                          std::size_t* sp) {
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
    const __m512d hsp = _mm512_set1_pd(0.88622692545275801365);
    const __m512d sign = _mm512_set1_pd(-0.0);
    const __m512d vx0 = _mm512_set1_pd(at.x0), vuy0 = _mm512_set1_pd(at.uy0), vinv = _mm512_set1_pd(at.inv_step);
    const __m512d vnxp = _mm512_set1_pd(static_cast<double>(at.stride)), vfirst = _mm512_set1_pd(static_cast<double>(at.first));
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
    for (; q < ni; q += 8) {
        // the last columns masked: lanes past the row are neither read nor written
        const __mmask8 lanes = lanes_below(ni - q);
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
            _mm512_mask_storeu_epi64(sp + q, lanes, _mm512_cvtpd_epi64(pt));
        }
        // exp(-perp^2), kept in gq for the short intervals' Gauss rule
        const __m512d g = exp8(_mm512_xor_pd(d2, sign));
        _mm512_mask_storeu_pd(gq + q, lanes, g);
        const __m512d val = _mm512_mul_pd(_mm512_mul_pd(hsp, g), _mm512_sub_pd(erf8(hi), erf8(lo)));
        const __mmask8 inside = _mm512_cmp_pd_mask(d2, vc2, _CMP_LT_OQ);
        const __m512d width_lh = _mm512_sub_pd(hi, lo);
        const __mmask8 wide = _mm512_cmp_pd_mask(width_lh, shortv, _CMP_GE_OQ);
        const __mmask8 nonempty = _mm512_cmp_pd_mask(hi, lo, _CMP_GT_OQ);
        _mm512_mask_storeu_pd(v + q, lanes, _mm512_maskz_mov_pd(static_cast<__mmask8>(inside & wide), val));
        // the rare short intervals, listed (only the stream's lanes)
        unsigned m = static_cast<unsigned>(inside & static_cast<__mmask8>(~wide) & nonempty & lanes);
        for (; m; m &= m - 1) shrt[n_short++] = static_cast<std::uint32_t>(q + __builtin_ctz(m));
    }
    return ni;
}
/// The Gauss rule's tables of one leg over one band (see CoarseGrain::leg_tables):
/// lanes are the 8 nodes; the columns' values are written by blocks of 8
/// columns, node-major within a block (G[64 (q / 8) + 8 k + q % 8], the 8
/// vectors of a block contiguous) through an 8 x 8 transpose, the rows'
/// row-major (A[r * 8 + k]).
/// Only the columns b0 .. b0 + nbox - 1 (the leg's box) are made; the others
/// of the blocks hold what T held (the block loop masks them).
GRAINFLOW_CG_KERNEL inline void gl_tables_avx512(const double* x, int ni, int b0, int nbox, double uy0, int nrow, double lx, double ly,
                             double len, double step, double ratio, double* G, double* A, double* T) {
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
        _mm512_storeu_pd(A + 8 * q, _mm512_mul_pd(wk, e));
        e = _mm512_mul_pd(e, r);
        r = _mm512_mul_pd(r, vratio);
    }
    start(x[b0], lx, e, r);
    for (int q = b0; q < b0 + nbox; ++q) {
        _mm512_storeu_pd(T + 8 * q, e);
        e = _mm512_mul_pd(e, r);
        r = _mm512_mul_pd(r, vratio);
    }
    // transpose 8 x 8 blocks: T[q][k] -> G[k][q] (columns past ni: whatever T
    // holds; the strip loop masks them)
    const __m512i lo2 = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi2 = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
    const __m512i lo4 = _mm512_setr_epi64(0, 1, 2, 3, 8, 9, 10, 11), hi4 = _mm512_setr_epi64(4, 5, 6, 7, 12, 13, 14, 15);
    for (int q0 = 0; q0 < ni; q0 += 8) {
        __m512d rr[8], t[8], u[8];
        for (int i = 0; i < 8; ++i) rr[i] = _mm512_loadu_pd(T + 8 * (q0 + i));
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
            double* g0 = G + 8 * static_cast<std::size_t>(q0 + kof[i][0]);
            double* g1 = G + 8 * static_cast<std::size_t>(q0 + kof[i][1]);
            _mm512_storeu_pd(g0, _mm512_permutex2var_pd(u[i], lo4, u[4 + i]));
            _mm512_storeu_pd(g1, _mm512_permutex2var_pd(u[i], hi4, u[4 + i]));
        }
    }
}

/// A leg's points over nrow rows of a band (uys: the rows' y relative to the
/// leg's start, units of w), by aligned
/// blocks of 8 grid columns (see CoarseGrain::legs_of_rows): the leg's table
/// columns c0 .. c0 + 8 nb - 1 (c0 a multiple of 8; x: their x relative to the
/// leg's start, units of w; box[m]: block m's lanes inside the leg's box of
/// columns). Interior points (within c of both ends) get the Gauss rule's value
/// sum_k A_k(row) G_k(column) added to the four stress planes S + c plane (row
/// stride nxp) by masked FMA on whole aligned blocks; the other points of the
/// capsule go to the stream (x, uy; leg_row_avx512 finds their points) for the erf form. Returns the
/// stream's length.
GRAINFLOW_CG_KERNEL inline std::size_t leg_band_avx512(const double* x, int nb, const __mmask8* box, const double* uys, int nrow,
                                   bool use_gl, double lx, double ly, double hx, double hy, double len, double c2,
                                   const double* G, const double* A, const double* C, double* S, std::size_t plane,
                                   std::size_t first, std::size_t nxp, double* sx, double* suy) {
    // Block by block, and row by row within a block: a block's columns (x,
    // x - l_x) and its 8 Gauss-rule vectors stay in registers over the rows,
    // and a row's terms are broadcast from these small tables (rows first
    // took 1.6 times as many instructions a block). The operations of a point
    // are the same either way, so are its bits; only the stream's order
    // changes, and a stream point's value goes to its own point.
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
    const __m512d cxx = _mm512_set1_pd(C[0]), cxy = _mm512_set1_pd(C[1]), cyx = _mm512_set1_pd(C[2]),
                  cyy = _mm512_set1_pd(C[3]);
    std::size_t n = 0;
    for (int m = 0; m < nb; ++m) {
        const __m512d ux = _mm512_loadu_pd(x + 8 * m);
        const __m512d ub = _mm512_sub_pd(ux, vlx);
        const __mmask8 bm = box[m];
        __m512d g[8];
        for (int k = 0; k < 8; ++k) g[k] = use_gl ? _mm512_loadu_pd(G + 64 * m + 8 * k) : zero;
        std::size_t p = first + 8 * static_cast<std::size_t>(m);  // the block's first point in row r
        for (int r = 0; r < nrow; ++r, p += nxp) {
            const __m512d da = _mm512_fmadd_pd(ux, ux, _mm512_set1_pd(uy2[r]));
            const __m512d db = _mm512_fmadd_pd(ub, ub, _mm512_set1_pd(uyb2[r]));
            const __mmask8 ina = _mm512_cmp_pd_mask(da, vc2, _CMP_LT_OQ), inb = _mm512_cmp_pd_mask(db, vc2, _CMP_LT_OQ);
            const __mmask8 interior = use_gl ? static_cast<__mmask8>(ina & inb & bm) : static_cast<__mmask8>(0);
            if (interior) {
                const double* Ar = A + 8 * r;
                __m512d J = _mm512_mul_pd(_mm512_set1_pd(Ar[0]), g[0]);
                for (int k = 1; k < 8; ++k) J = _mm512_fmadd_pd(_mm512_set1_pd(Ar[k]), g[k], J);
                double* s0 = S + p;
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
                _mm512_storeu_pd(sx + n, _mm512_maskz_compress_pd(rim, ux));
                _mm512_storeu_pd(suy + n, _mm512_set1_pd(uys[r]));  // (the row's uy in every lane: no compress)
                // (the points are not stored: leg_row_avx512 finds them from
                // x and uy, a compress fewer here for every block and row)
                n += static_cast<std::size_t>(__builtin_popcount(rim));
            }
        }
    }
    return n;
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#else
#define GRAINFLOW_CG_AVX512 0
#endif
}  // namespace detail

class CoarseGrain {
public:
    explicit CoarseGrain(const CoarseGrainDef& def = {}) : def_(def) {
        require_finite("CoarseGrain x0", def.x0);
        require_finite("CoarseGrain x1", def.x1);
        require_finite("CoarseGrain y0", def.y0);
        require_finite("CoarseGrain y1", def.y1);
        require_positive("CoarseGrain grid spacing", def.spacing);
        require(def.x1 > def.x0, "CoarseGrain x1 (", def.x1, ") must be > x0 (", def.x0, ")");
        require(def.y1 > def.y0, "CoarseGrain y1 (", def.y1, ") must be > y0 (", def.y0, ")");
        require_positive("CoarseGrain kernel width w", def.width);
        require_positive("CoarseGrain kernel cut-off (in units of w)", def.cut);
        require(def.cut <= 6, "CoarseGrain kernel cut-off must be <= 6 w (the kernel is exp(-36) there), got ",
                def.cut);
        require(def.sample_every > 0, "CoarseGrain sample_every must be > 0, got ", def.sample_every);
        require_in_range("CoarseGrain phi_min", def.phi_min, 0.0, 0.999);
        require_in_range("CoarseGrain flow_phi_min", def.flow_phi_min, 0.0, 1.0);
        require_non_negative("CoarseGrain flow_shear_min", def.flow_shear_min);
        require_finite("CoarseGrain log10_i_min", def.log10_i_min);
        require_finite("CoarseGrain log10_i_max", def.log10_i_max);
        require(def.log10_i_max > def.log10_i_min, "CoarseGrain log10_i_max (", def.log10_i_max,
                ") must be > log10_i_min (", def.log10_i_min, ")");
        require(def.i_bins > 0 && def.i_bins <= 10000, "CoarseGrain i_bins must be in [1, 10000], got ", def.i_bins);
        const auto [nxd, nyd] = grid_points(def);
        require(nxd * nyd <= 1e8, "CoarseGrain grid of ", nxd, " x ", nyd, " points is too large (at most 1e8)");
        grid_ = {def.x0, def.y0, def.spacing, static_cast<int>(nxd), static_cast<int>(nyd)};
        kernel_ = {def.width, def.cut};
        const double r = kernel_.support();
        reach_ = {grid_.x0 - r, grid_.x(grid_.nx - 1) + r, grid_.y0 - r, grid_.y(grid_.ny - 1) + r};
        const auto np = static_cast<Eigen::Index>(grid_.size());
        frame_.setZero(static_cast<Eigen::Index>(stress_plane()), n_frame);
        colx_.resize(stride());
        colxw_.resize(stride());
        for (std::size_t i = 0; i < colx_.size(); ++i) {
            colx_[i] = grid_.x(static_cast<int>(i));
            colxw_[i] = grid_.x(static_cast<int>(i)) * (1.0 / kernel_.w);
        }
        stress_.setZero(static_cast<Eigen::Index>(stress_plane()), n_stress);
        acc_.setZero(n_acc, np);
    }

    /// The grid's columns and rows for `def` (as doubles: before the 1e8 cap is checked).
    static std::pair<double, double> grid_points(const CoarseGrainDef& def) {
        return {std::floor((def.x1 - def.x0) / def.spacing * (1 + 1e-12)) + 1,
                std::floor((def.y1 - def.y0) / def.spacing * (1 + 1e-12)) + 1};
    }
    /// What the constructor allocates for `def`'s grid [bytes]: the frame and
    /// stress planes (rows padded to a multiple of 8 points) and the
    /// accumulators; before any allocation (a memory estimate, scene.hpp).
    static double storage_bytes(const CoarseGrainDef& def) {
        const auto [nx, ny] = grid_points(def);
        const double stride = std::ceil(nx / 8) * 8;
        const double planes = static_cast<int>(n_frame) + static_cast<int>(n_stress), acc = static_cast<int>(n_acc);
        return 8 * (planes * stride * ny + acc * nx * ny);
    }
    /// The accumulators' share of storage_bytes() (what save_state copies).
    static double accumulator_bytes(const CoarseGrainDef& def) {
        const auto [nx, ny] = grid_points(def);
        return 8.0 * static_cast<int>(n_acc) * nx * ny;
    }

    std::int64_t sample_every() const { return def_.sample_every; }
    const CoarseGrainDef& def() const { return def_; }
    const Grid& grid() const { return grid_; }
    const cg::Kernel& kernel() const { return kernel_; }
    std::size_t frames() const { return frames_; }
    /// Mean circle diameter over the frames' circles [d] (the d of I).
    double mean_diameter() const { return diameter_count_ > 0 ? diameter_sum_ / diameter_count_ : 0.0; }

    /// One frame of a simulation: its circles, and its contact records' legs.
    template <class Sim>
    void sample(const Sim& sim) {
        const double diameter = begin_frame(sim.circles());
        if (def_.contact_stress) {
            const auto view = sim.contacts();
            // each thread collects the legs of the contacts that can reach its
            // rows, in contact order (the same legs, in the same order, as
            // sample_frame with all of them): no serial pass over the
            // records. A contact of two one-circle bodies (the discs of a
            // mixture) has collinear legs, joined: its line of centres is one
            // leg. Contacts whose bodies are out of reach are left out before
            // their records (about half of a bed's).
            const double r = kernel_.support();
            for_row_ranges(detail::band_rows, [&](int jlo, int jhi, int t) {
                LegWork& W = leg_work_[static_cast<std::size_t>(t)];
                const double ylo = grid_.y(jlo) - r, yhi = grid_.y(jhi - 1) + r;
                W.buf.clear();
                for (std::size_t k = 0; k < view.size(); ++k) {
                    const auto d = view.body_discs(k);
                    if (!disc_reaches(d[0], d[1], d[2], ylo, yhi) && !disc_reaches(d[3], d[4], d[5], ylo, yhi))
                        continue;
                    append_legs(view[k], Sim::one_circle || view.one_circle_bodies(k), W.buf);
                }
                legs_of_rows(W.buf, jlo, jhi, W);
            });
        }
        end_frame(diameter);
    }

    /// One frame from circles and stress legs directly (hand-built scenes).
    void sample_frame(const CircleView& c, std::span<const StressLeg> legs) {
        const double d = begin_frame(c);
        if (def_.contact_stress)
            for_row_ranges(detail::band_rows, [&](int jlo, int jhi, int t) {
                legs_of_rows(legs, jlo, jhi, leg_work_[static_cast<std::size_t>(t)]);
            });
        end_frame(d);
    }

    /// The time-averaged fields (see the file comment for which average each is).
    FieldSet fields() const;

    /// mu against I from the averaged fields, binned in log10 I: points with
    /// <phi> >= flow_phi_min, shear_rate > flow_shear_min, <P> > 0.
    std::vector<MuIBin> mu_of_i() const;

    /// The accumulated sums (frames, the time sums of every point, the
    /// diameter sums), for a checkpoint (io/state_stream.hpp): restore_state on
    /// an observer of the same grid continues them bit for bit. The per-frame
    /// sums are not saved (a frame starts from zero).
    template <class Writer>
    void save_state(Writer& w) const {
        w.put(static_cast<std::uint64_t>(frames_));
        w.put(diameter_sum_);
        w.put(diameter_count_);
        w.put(static_cast<std::uint64_t>(acc_.rows()));
        w.put(static_cast<std::uint64_t>(acc_.cols()));
        w.put_vec(std::vector<double>(acc_.data(), acc_.data() + acc_.size()));
    }
    template <class Reader>
    void restore_state(Reader& r) {
        std::uint64_t frames = 0, rows = 0, cols = 0;
        r.get(frames);
        r.get(diameter_sum_);
        r.get(diameter_count_);
        r.get(rows);
        r.get(cols);
        require(rows == static_cast<std::uint64_t>(acc_.rows()) && cols == static_cast<std::uint64_t>(acc_.cols()),
                "checkpoint '", r.path, "': CoarseGrain state of ", rows, " x ", cols, " sums, this grid has ",
                acc_.rows(), " x ", acc_.cols());
        std::vector<double> v;
        r.get_vec(v);
        require(v.size() == static_cast<std::size_t>(acc_.size()), "checkpoint '", r.path,
                "': CoarseGrain state is inconsistent");
        std::copy(v.begin(), v.end(), acc_.data());
        frames_ = static_cast<std::size_t>(frames);
    }

    /// Forgets every frame.
    void clear() {
        acc_.setZero();
        frames_ = 0;
        diameter_sum_ = diameter_count_ = 0;
    }

private:
    // per-frame sums over circles: frame_(point, q), one plane each, rows
    // padded to stride() points like the stress planes (add_circles writes
    // them by aligned blocks of 8 columns)
    enum FrameSum : int {
        f_phi, f_phi_x, f_phi_y,         // phi, grad phi
        f_px, f_py,                      // momentum (area-weighted velocity)
        f_px_x, f_px_y, f_py_x, f_py_y,  // grad p: d p_x / dx, d p_x / dy, ...
        f_om, f_om2,                     // sum A w W, sum A w^2 W
        f_vxx, f_vxy, f_vyy,             // sum A v v W
        n_frame
    };
    // contact stress components: stress_(point, q), one plane each (stride())
    enum StressSum : int { s_xx, s_xy, s_yx, s_yy, n_stress };
    // time accumulators, one column each
    enum Acc : int {
        a_phi, a_sxx, a_sxy, a_syx, a_syy, a_p, a_tau,  // every frame
        a_valid, a_vx, a_vy, a_speed, a_om, a_omfl, a_tg, a_kxx, a_kxy, a_kyy, a_gxx, a_gxy, a_gyx, a_gyy,
        a_shear_frames,
        a_mu_valid, a_mu, a_i,  // frames with phi >= phi_min and P > 0
        n_acc
    };

    struct CircleItem {
        double cx, cy, wa;      // centre; area x kernel norm
        double vx, vy, om;
        double om2, vxx, vxy, vyy;  // om^2, vx^2, vx vy, vy^2
        int i0, ni;             // first column, columns (within reach)
        int cb0, nb;            // first block of 8 columns, blocks (around those columns)
        std::size_t ex;         // offset into CircleWork::ex (per block: 8 exp(-dx^2/w^2); see add_circles)
        int j0;                 // first row
        std::size_t ey;         // offset into CircleWork::ey (one value per row from j0: exp(-dy^2/w^2))
    };
    struct LegItem {
        double ax, ay;          // start, in units of w
        double lx, ly, hx, hy;  // leg vector, its unit vector (units of w)
        double len;             // |l| / w
        double cxx, cxy, cyx, cyy;  // -f (x) l norm / len (point legs: / 1)
        bool point;
        double inv_hy;          // 1 / hy (the strip of columns)
        int i0, ni;             // the box of columns within reach
        int c0, nc;             // the tables' columns (AVX-512: whole blocks of 8 around the box)
    };
    /// A thread's scratch of legs_of_rows: the stream of a leg's rim points in a
    /// band (values, x, y, exp(-perp^2), grid point, short intervals) and the
    /// Gauss rule's tables (leg_tables; t is the AVX-512 transpose's).
    struct Lanes {
        std::vector<double> v, x, uy, g;
        std::vector<double> gx, ay, t, rows, xs;
        std::vector<std::size_t> p;
        std::vector<std::uint32_t> shrt;  // the stream's short intervals
    };

    /// A frame's circles: the diameter sums and add_circles; returns the
    /// frame's mean circle diameter. (frame_ is written whole, block by block,
    /// in add_circles; stress_ is zeroed band by band by the threads that fill
    /// it in legs_of_rows; without the contact stress, stress_ stays zero from
    /// the constructor.)
    double begin_frame(const CircleView& c) {
        double dsum = 0;
        for (std::size_t k = 0; k < c.n; ++k) dsum += 2 * c.radius[k];
        diameter_sum_ += dsum;
        diameter_count_ += static_cast<double>(c.n);
        add_circles(c);
        return c.n > 0 ? dsum / static_cast<double>(c.n) : 0.0;
    }

    /// The stress planes' row stride: nx rounded up to a multiple of 8.
    std::size_t stride() const { return (static_cast<std::size_t>(grid_.nx) + 7) & ~static_cast<std::size_t>(7); }
    /// The aligned blocks of 8 columns that hold columns i0 .. i0 + ni - 1.
    static int blocks_of(int i0, int ni) { return (i0 + ni + 7) / 8 - i0 / 8; }
    std::size_t stress_plane() const { return stride() * static_cast<std::size_t>(grid_.ny); }

    /// Whether the box [xlo, xhi] x [ylo, yhi] comes within the kernel's reach
    /// of the grid (reach_: the grid's extent grown by it, set at construction);
    /// a cheap test before columns_of and rows_of.
    bool reaches_grid(double xlo, double xhi, double ylo, double yhi) const {
        return xhi >= reach_[0] && xlo <= reach_[1] && yhi >= reach_[2] && ylo <= reach_[3];
    }
    /// Whether the disc of radius r at (x, y) comes within the kernel's reach
    /// of the grid and of the y range [ylo, yhi] (a thread's rows, grown by
    /// the reach).
    bool disc_reaches(double x, double y, double r, double ylo, double yhi) const {
        return y + r >= ylo && y - r <= yhi && reaches_grid(x - r, x + r, y - r, y + r);
    }

    void columns_of(double xlo, double xhi, int& i0, int& ni) const {
        const double r = kernel_.support();
        const double a = std::ceil((xlo - r - grid_.x0) / grid_.h), b = std::floor((xhi + r - grid_.x0) / grid_.h);
        const double lo = std::max(a, 0.0), hi = std::min(b, static_cast<double>(grid_.nx - 1));
        i0 = static_cast<int>(lo);
        ni = hi >= lo ? static_cast<int>(hi - lo) + 1 : 0;
    }
    void rows_of(double ylo, double yhi, int& j0, int& j1) const {
        const double r = kernel_.support();
        const double a = std::ceil((ylo - r - grid_.y0) / grid_.h), b = std::floor((yhi + r - grid_.y0) / grid_.h);
        j0 = static_cast<int>(std::max(a, 0.0));
        j1 = static_cast<int>(std::min(b, static_cast<double>(grid_.ny - 1)));
    }

    /// Counting sort of items 0 .. n - 1 into nlists lists, item k into lists
    /// range_of(k) = [a, b] (CSR: list q is items[start[q] .. start[q + 1]),
    /// each in item order).
    template <class Range>
    static void build_lists(std::size_t n, std::size_t nlists, Range range_of, std::vector<std::size_t>& start,
                            std::vector<std::size_t>& fill, std::vector<std::uint32_t>& items) {
        start.assign(nlists + 1, 0);
        for (std::size_t k = 0; k < n; ++k) {
            const auto [a, b] = range_of(k);
            for (int q = a; q <= b; ++q) ++start[static_cast<std::size_t>(q) + 1];
        }
        for (std::size_t q = 0; q < nlists; ++q) start[q + 1] += start[q];
        items.resize(start.back());
        fill.assign(start.begin(), start.end() - 1);
        for (std::size_t k = 0; k < n; ++k) {
            const auto [a, b] = range_of(k);
            for (int q = a; q <= b; ++q) items[fill[static_cast<std::size_t>(q)]++] = static_cast<std::uint32_t>(k);
        }
    }

    /// The threads' ranges of grid rows, moved from frame to frame by their
    /// measured speeds (as the step's, detail::balance_threads): a bed fills
    /// only part of the study's grid, so equal ranges leave one thread more
    /// circles and legs. Any cuts give the same bits.
    struct RowSplit {
        std::vector<double> weight, time;
        std::vector<std::size_t> cut;
        template <class F>
        void run(int T, std::size_t ny, F&& f) {
            const auto Ts = static_cast<std::size_t>(T);
            if (weight.size() != Ts) weight.assign(Ts, 1.0);
            if (!grainflow::detail::balance_threads) weight.assign(Ts, 1.0);
            grainflow::detail::weighted_cuts(ny, weight, cut);
            time.assign(Ts, 0.0);
            grainflow::detail::parallel_for_each_range(T, [&](int t) {
                const auto t0 = std::chrono::steady_clock::now();
                const std::size_t lo = cut[static_cast<std::size_t>(t)], hi = cut[static_cast<std::size_t>(t) + 1];
                if (lo < hi) f(lo, hi, t);
                time[static_cast<std::size_t>(t)] =
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            });
            // the weights half-way to the ranges' rows per second
            bool timed = Ts > 1;
            for (std::size_t t = 0; t < Ts; ++t) timed = timed && time[t] > 0 && cut[t + 1] > cut[t];
            if (timed)
                grainflow::detail::move_weights(
                    weight, [&](std::size_t t) { return static_cast<double>(cut[t + 1] - cut[t]) / time[t]; });
        }
    };

    /// One thread's circles (add_circles): the items of the circles that
    /// reach its rows, their tables and lists, kept for their capacity.
    struct CircleWork {
        std::vector<CircleItem> found, items;  // in circle order; sorted (circles_of_rows)
        std::vector<std::pair<int, int>> found_rows, item_rows;
        std::vector<double> exp_vals, ex, ey;
        std::vector<std::size_t> block_start, fill, row_start;
        std::vector<std::uint32_t> order, row_items;
    };

    void add_circles(const CircleView& c) {
        // Each thread takes a range of grid rows and does everything for it
        // from the circles up: picks the circles that reach its rows, makes
        // their items, tables and lists, and sums its rows (a circle that
        // reaches both ranges is made twice). Nothing one thread writes is
        // read by the other, and no phase is serial: with phases split by
        // circles and then by rows, half the items crossed cores, and the
        // two threads gained nothing on one. A point's sum is over the
        // circles that reach its row, in the same order and from the same
        // items whatever the split: the same bits on any number of threads.
        const int T = grainflow::detail::threads_for(static_cast<std::size_t>(grid_.ny), rows_per_thread);
        if (circle_work_.size() < static_cast<std::size_t>(T)) circle_work_.resize(static_cast<std::size_t>(T));
        circle_split_.run(T, static_cast<std::size_t>(grid_.ny), [&](std::size_t jlo, std::size_t jhi, int t) {
            circles_of_rows(c, static_cast<int>(jlo), static_cast<int>(jhi), circle_work_[static_cast<std::size_t>(t)]);
        });
    }

    /// add_circles for the grid rows jlo .. jhi - 1.
    void circles_of_rows(const CircleView& c, int jlo, int jhi, CircleWork& X) {
        const double iw2 = 1.0 / (kernel_.w * kernel_.w), norm = kernel_.norm();
        const double gw = 2 * iw2 * kernel_.gradient_factor();  // grad W = -gw (r_p - c) W
        const double step_ratio = std::exp(-2 * grid_.h * grid_.h * iw2);  // of the recurrences
        // phase 1: the circles within reach of these rows (cheap rejection
        // first: about half of a bed is out of the study's grid), in circle
        // order
        const double ylo = grid_.y(jlo) - kernel_.support(), yhi = grid_.y(jhi - 1) + kernel_.support();
        X.found.clear();
        X.found_rows.clear();
        const std::size_t nxp = stride(), nbx = nxp / 8, plane = stress_plane();
        for (std::size_t k = 0; k < c.n; ++k) {
            if (!disc_reaches(c.x[k], c.y[k], 0.0, ylo, yhi)) continue;
            int i0, ni, j0, j1;
            columns_of(c.x[k], c.x[k], i0, ni);
            rows_of(c.y[k], c.y[k], j0, j1);
            if (ni == 0 || j1 < j0 || j1 < jlo || j0 >= jhi) continue;
            const double vx = c.vx[k], vy = c.vy[k], om = c.omega[k];
            X.found.push_back({c.x[k], c.y[k], std::numbers::pi * c.radius[k] * c.radius[k] * norm, vx, vy, om,
                               om * om, vx * vx, vx * vy, vy * vy, i0, ni, i0 / 8, blocks_of(i0, ni), 0, j0, 0});
            X.found_rows.emplace_back(j0, j1);  // (all the circle's rows: its recurrence starts at j0)
        }
        // ... ordered by first block of 8 columns, then first row, then circle
        // (two stable counting sorts): a block's circles are then one stretch
        // of its row's list (those starting up to max_nb - 1 blocks to its
        // left), and the circles of consecutive rows are near in memory.
        // The order depends on the circles alone, not on the rows' split.
        const std::size_t nf = X.found.size();
        const auto ny = static_cast<std::size_t>(grid_.ny);
        X.fill.assign(std::max(ny, nbx) + 1, 0);
        for (const auto& r : X.found_rows) ++X.fill[static_cast<std::size_t>(r.first) + 1];
        for (std::size_t q = 0; q < ny; ++q) X.fill[q + 1] += X.fill[q];
        X.order.resize(nf);
        for (std::size_t k = 0; k < nf; ++k)
            X.order[X.fill[static_cast<std::size_t>(X.found_rows[k].first)]++] = static_cast<std::uint32_t>(k);
        X.block_start.assign(nbx + 1, 0);
        int max_nb = 1;
        for (const CircleItem& it : X.found) {
            ++X.block_start[static_cast<std::size_t>(it.cb0) + 1];
            max_nb = std::max(max_nb, it.nb);
        }
        for (std::size_t bb = 0; bb < nbx; ++bb) X.block_start[bb + 1] += X.block_start[bb];
        X.fill.assign(X.block_start.begin(), X.block_start.end() - 1);
        X.items.resize(nf);
        X.item_rows.resize(nf);
        for (const std::uint32_t k : X.order) {
            const std::size_t q = X.fill[static_cast<std::size_t>(X.found[k].cb0)]++;
            X.items[q] = X.found[k];
            X.item_rows[q] = X.found_rows[k];
        }
        // the tables' places, in that order, and the arguments of their four
        // exp (the first column's and row's exp(-d^2/w^2) and the
        // recurrences' first ratios)
        X.exp_vals.resize(4 * nf);
        std::size_t n_ex = 0, n_ey = 0;
        for (std::size_t k = 0; k < nf; ++k) {
            CircleItem& it = X.items[k];
            it.ex = n_ex;
            it.ey = n_ey;
            n_ex += 8 * static_cast<std::size_t>(it.nb);
            n_ey += static_cast<std::size_t>(X.item_rows[k].second - it.j0 + 1);
            const double dx0 = grid_.x(it.i0) - it.cx, dy0 = grid_.y(it.j0) - it.cy;
            double* e = X.exp_vals.data() + 4 * k;
            e[0] = -dx0 * dx0 * iw2;
            e[1] = -(2 * dx0 * grid_.h + grid_.h * grid_.h) * iw2;
            e[2] = -dy0 * dy0 * iw2;
            e[3] = -(2 * dy0 * grid_.h + grid_.h * grid_.h) * iw2;
        }
        // the exp, in place, 8 at a time (the last ones masked; lane by lane,
        // so the same bits whatever the batch)
        double* ev = X.exp_vals.data();
        const std::size_t ne = X.exp_vals.size();
#if GRAINFLOW_CG_AVX512
        for (std::size_t e = 0; e < ne; e += 8) {
            const __mmask8 lanes = detail::lanes_below(static_cast<std::ptrdiff_t>(ne - e));
            _mm512_mask_storeu_pd(ev + e, lanes, detail::exp8(_mm512_maskz_loadu_pd(lanes, ev + e)));
        }
#else
        for (std::size_t e = 0; e < ne; ++e) ev[e] = cg::exp_poly(ev[e]);
#endif
        // exp(-dx^2/w^2) over the columns and exp(-dy^2/w^2) over the rows
        // by Gaussian recurrences (dx, dy step by h) from those
        X.ex.resize(n_ex);
        X.ey.resize(n_ey);
        for (std::size_t k = 0; k < nf; ++k) {
            const CircleItem& it = X.items[k];
            const double* v = ev + 4 * k;
            double e = v[0], ratio = v[1];
            // exp(-dx^2/w^2) by blocks of 8 columns, 0 in the lanes outside
            // the columns within reach (phase 2 finds dx from the columns'
            // x: a table of the gradient factors and dx^2 as well took three
            // times the memory, and phase 2 was bound by it)
            double* x = X.ex.data() + it.ex;
            std::fill(x, x + 8 * it.nb, 0.0);
            for (int col = 0; col < it.ni; ++col, e *= ratio, ratio *= step_ratio) {
                const int cc = it.i0 + col;
                x[8 * (cc / 8 - it.cb0) + cc % 8] = e;
            }
            e = v[2];
            ratio = v[3];
            double* y = X.ey.data() + it.ey;
            for (int j = it.j0; j <= X.item_rows[k].second; ++j, e *= ratio, ratio *= step_ratio) *y++ = e;
        }
        // the rows' lists (CSR over rows jlo .. jhi - 1), in that order
        build_lists(nf, static_cast<std::size_t>(jhi - jlo), [&](std::size_t q) {
            const auto& r = X.item_rows[q];
            return std::pair<int, int>(std::max(r.first, jlo) - jlo, std::min(r.second, jhi - 1) - jlo);
        }, X.row_start, X.fill, X.row_items);
        // phase 2: per grid row and aligned block of 8 columns: the row's
        // circles that reach the block, their 14 sums over the block's 8
        // points held in registers and stored once. Summing point by point
        // into the sums in memory took 3 to 4 times as long: every circle's
        // sums waited on the last one's stores to the same points; sorting
        // each row's list into blocks, a third of the phase.
        const double c2 = kernel_.cut * kernel_.cut;
        double* F = frame_.data();  // (this thread's rows only)
        for (int j = jlo; j < jhi; ++j) {
            const double yj = grid_.y(j);
            const auto jr = static_cast<std::size_t>(j - jlo);
            const std::uint32_t* row_lo = X.row_items.data() + X.row_start[jr];
            const std::uint32_t* row_hi = X.row_items.data() + X.row_start[jr + 1];
            for (std::size_t b = 0; b < nbx; ++b) {
                double* Fb = F + static_cast<std::size_t>(j) * nxp + 8 * b;  // plane q: Fb + q plane
                // the row's circles whose first block is b - max_nb + 1 .. b
                const std::size_t g_lo = b + 1 >= static_cast<std::size_t>(max_nb) ? b + 1 - static_cast<std::size_t>(max_nb) : 0;
                const std::uint32_t* list = std::lower_bound(row_lo, row_hi, static_cast<std::uint32_t>(X.block_start[g_lo]));
                const std::uint32_t* list_end =
                    std::lower_bound(list, row_hi, static_cast<std::uint32_t>(X.block_start[b + 1]));
                const auto nlist = static_cast<std::size_t>(list_end - list);
                // a circle's weights w over the block's points (0 outside its
                // cut circle), wx = w g_x, wy = w g_y, and the sums:
                // phi += w, grad phi += (wx, wy), p += w v, grad p += v (x) (wx, wy),
                // om += w om, om2 += w om^2, vv += w v v
                auto circle = [&](std::size_t i, const double*& t, double& eyw, double& gy, double& qy) -> const CircleItem& {
                    const CircleItem& it = X.items[list[i]];
                    t = X.ex.data() + it.ex + 8 * (b - static_cast<std::size_t>(it.cb0));
                    const double dy = yj - it.cy;
                    qy = dy * dy * iw2;
                    eyw = X.ey[it.ey + static_cast<std::size_t>(j - it.j0)] * it.wa;
                    gy = -gw * dy;
                    return it;
                };
#if GRAINFLOW_CG_AVX512
                __m512d s[n_frame];
                for (auto& v : s) v = _mm512_setzero_pd();
                const __m512d xb = _mm512_loadu_pd(colx_.data() + 8 * b), vgw = _mm512_set1_pd(-gw);
                const __m512d viw2 = _mm512_set1_pd(iw2);
                for (std::size_t i = 0; i < nlist; ++i) {
                    const double* t;
                    double eyw, gy, qy;
                    const CircleItem& it = circle(i, t, eyw, gy, qy);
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
                for (int q = 0; q < n_frame; ++q) _mm512_storeu_pd(Fb + static_cast<std::size_t>(q) * plane, s[q]);
#else
                double s[n_frame][8] = {};
                for (std::size_t i = 0; i < nlist; ++i) {
                    const double* t;
                    double eyw, gy, qy;
                    const CircleItem& it = circle(i, t, eyw, gy, qy);
                    if (static_cast<std::size_t>(it.cb0 + it.nb) <= b) continue;  // ends left of block b
                    const double cq = c2 - qy;
                    for (int l = 0; l < 8; ++l) {
                        const double dx = colx_[8 * b + static_cast<std::size_t>(l)] - it.cx, qx = dx * dx * iw2;
                        const double w = qx < cq ? t[l] * eyw : 0.0, wx = w * (-gw * dx), wy = w * gy;
                        s[f_phi][l] += w;
                        s[f_phi_x][l] += wx;
                        s[f_phi_y][l] += wy;
                        s[f_px][l] += w * it.vx;
                        s[f_py][l] += w * it.vy;
                        s[f_px_x][l] += wx * it.vx;
                        s[f_px_y][l] += wy * it.vx;
                        s[f_py_x][l] += wx * it.vy;
                        s[f_py_y][l] += wy * it.vy;
                        s[f_om][l] += w * it.om;
                        s[f_om2][l] += w * it.om2;
                        s[f_vxx][l] += w * it.vxx;
                        s[f_vxy][l] += w * it.vxy;
                        s[f_vyy][l] += w * it.vyy;
                    }
                }
                for (int q = 0; q < n_frame; ++q)
                    std::copy(s[q], s[q] + 8, Fb + static_cast<std::size_t>(q) * plane);
#endif
            }
        }
    }

    /// One thread's legs (legs_of_rows): the items of the legs that reach its
    /// rows, their bands' lists and the scratch, kept for their capacity.
    struct LegWork {
        std::vector<LegItem> items;
        std::vector<std::pair<int, int>> item_rows;
        std::vector<std::size_t> row_start, fill;
        std::vector<std::uint32_t> row_items;
        std::vector<StressLeg> buf;  // sample: the legs collected for its rows
        Lanes L;
    };

    /// f(jlo, jhi, t) on the library's threads, thread t taking the grid rows
    /// jlo .. jhi - 1 (contiguous ranges, multiples of 8 rows, moved by the
    /// threads' speeds; at most ny / grain threads), with a LegWork of its own. The legs (as the
    /// circles, add_circles): each thread does everything for its rows from
    /// the legs up: the legs that reach its rows, their items and bands, its
    /// rows of the stress planes. A point's sum is over the legs that reach
    /// it in leg order, and a leg's tables do not depend on where a band
    /// starts (the row table's recurrence starts at the leg's first row):
    /// the same bits on any number of threads.
    template <class F>
    void for_row_ranges(std::size_t grain, F&& f) {
        const int T = grainflow::detail::threads_for(static_cast<std::size_t>(grid_.ny), grain);
        if (leg_work_.size() < static_cast<std::size_t>(T)) leg_work_.resize(static_cast<std::size_t>(T));
        leg_split_.run(T, static_cast<std::size_t>(grid_.ny), [&](std::size_t jlo, std::size_t jhi, int t) {
            f(static_cast<int>(jlo), static_cast<int>(jhi), t);
        });
    }

    /// The legs' part of a frame for the grid rows jlo .. jhi - 1, by bands of
    /// band_rows rows from jlo (legs: all of them, or at least those that
    /// can reach these rows, in a fixed order).
    void legs_of_rows(std::span<const StressLeg> legs, int jlo, int jhi, LegWork& W) {
        const double iw = 1.0 / kernel_.w, norm = kernel_.norm(), c2 = kernel_.cut * kernel_.cut;
        W.items.clear();
        W.item_rows.clear();
        for (const StressLeg& g : legs) {
            // out of the grid's reach: before the divisions (half a bed's legs)
            if (!reaches_grid(std::min(g.ax, g.ax + g.lx), std::max(g.ax, g.ax + g.lx), std::min(g.ay, g.ay + g.ly),
                              std::max(g.ay, g.ay + g.ly)))
                continue;
            LegItem it{};
            it.ax = g.ax * iw;
            it.ay = g.ay * iw;
            it.lx = g.lx * iw;
            it.ly = g.ly * iw;
            it.len = std::sqrt(it.lx * it.lx + it.ly * it.ly);
            it.point = it.len < cg::point_leg;
            const double s = -norm / (it.point ? 1.0 : it.len);
            it.cxx = s * g.fx * g.lx;
            it.cxy = s * g.fx * g.ly;
            it.cyx = s * g.fy * g.lx;
            it.cyy = s * g.fy * g.ly;
            if (it.point) {  // a point at the midpoint
                it.ax += 0.5 * it.lx;
                it.ay += 0.5 * it.ly;
                it.lx = it.ly = 0;
            } else {
                it.hx = it.lx / it.len;
                it.hy = it.ly / it.len;
                it.inv_hy = it.hy != 0 ? 1.0 / it.hy : 0.0;
            }
            const double xa = g.ax + (it.point ? 0.5 * g.lx : 0.0), ya = g.ay + (it.point ? 0.5 * g.ly : 0.0);
            const double xb = xa + (it.point ? 0.0 : g.lx), yb = ya + (it.point ? 0.0 : g.ly);
            columns_of(std::min(xa, xb), std::max(xa, xb), it.i0, it.ni);
            int j0, j1;
            rows_of(std::min(ya, yb), std::max(ya, yb), j0, j1);
            if (it.ni == 0 || j1 < j0 || j1 < jlo || j0 >= jhi) continue;
            // the table's columns: whole aligned blocks of 8 for the AVX-512
            // loop (the stress planes' rows are padded to nxp, a multiple of 8)
#if GRAINFLOW_CG_AVX512
            it.c0 = it.i0 & ~7;
            it.nc = ((it.i0 + it.ni + 7) & ~7) - it.c0;
#else
            it.c0 = it.i0;
            it.nc = it.ni;
#endif
            W.items.push_back(it);
            W.item_rows.emplace_back(j0, j1);
        }
        // phase 2 by bands of band_rows grid rows from jlo: a leg's Gauss-rule
        // tables are made once per band it reaches, so a band holds most legs
        // whole (a leg reaches ~10 rows at spacing 1; smaller bands remake
        // the tables more often: the timings by band size are in CHANGELOG.md,
        // "the Gauss rule inside the cut circle")
        constexpr int band = detail::band_rows;
        const int nbands = (jhi - jlo + band - 1) / band;
        build_lists(W.items.size(), static_cast<std::size_t>(nbands), [&](std::size_t k) {  // the legs of each band
            return std::pair<int, int>((std::max(W.item_rows[k].first, jlo) - jlo) / band,
                                       (std::min(W.item_rows[k].second, jhi - 1) - jlo) / band);
        }, W.row_start, W.fill, W.row_items);
        const double dcol = grid_.h * iw;  // a column's step in units of w
        const double inv_dcol = 1.0 / dcol, cut = kernel_.cut;
        const double gl_ratio = std::exp(-2 * dcol * dcol);  // of leg_tables' recurrences
        constexpr double half_sqrt_pi = 0.88622692545275801365;
        const auto& erf = cg::detail::erf_table();
        std::size_t widest = 0;
        int tallest = 1;  // a leg's rows (its row table starts at its first row)
        for (const LegItem& it : W.items) widest = std::max(widest, static_cast<std::size_t>(it.nc));
        for (const auto& r : W.item_rows) tallest = std::max(tallest, r.second - r.first + 1);
        const std::size_t lanes = widest * band;
        // the AVX-512 loop covers arguments |t| <= 3 (cut <= 3): the 16-interval table
        [[maybe_unused]] const bool vector_ok = kernel_.cut <= cg::detail::ErfTable16::x_max;
        double* S = stress_.data();
        const std::size_t plane = stress_plane(), nxp = stride();
        Lanes& L = W.L;
        // (8 lanes of slack: leg_band_avx512 stores whole compressed vectors)
        for (auto* b : {&L.v, &L.x, &L.uy, &L.g}) b->resize(lanes + 8);
        const std::size_t widest_pad = (widest + 7) & ~static_cast<std::size_t>(7);
        L.gx.resize(8 * widest_pad);
        L.t.resize(8 * widest_pad);
        L.ay.resize(8 * static_cast<std::size_t>(tallest));
        L.rows.resize(band);
        L.xs.resize(widest_pad);
        L.p.resize(lanes + 8);
        L.shrt.resize(lanes);
        std::uint32_t* shrt = L.shrt.data();
        for (int bnd = 0; bnd < nbands; ++bnd) {
            const int band_lo = jlo + bnd * band, band_hi = std::min(band_lo + band, jhi);  // its rows
            {  // the band's rows of the four planes start at 0
                const std::size_t r0 = static_cast<std::size_t>(band_lo) * nxp;
                const std::size_t r1 = static_cast<std::size_t>(band_hi) * nxp;
                for (int q = 0; q < n_stress; ++q) {
                    double* Sq = S + static_cast<std::size_t>(q) * plane;
                    std::fill(Sq + r0, Sq + r1, 0.0);
                }
            }
            for (std::size_t e = W.row_start[static_cast<std::size_t>(bnd)];
                 e < W.row_start[static_cast<std::size_t>(bnd) + 1]; ++e) {
                const std::uint32_t k = W.row_items[e];
                const LegItem& it = W.items[k];
                const int j_lo = std::max(W.item_rows[k].first, band_lo);
                const int j_hi = std::min(W.item_rows[k].second, band_hi - 1);
                // the table columns' x relative to the leg's start, units of w
                // (per band, in the thread's scratch: a table per leg took
                // 6 MB a frame)
                double* x = L.xs.data();
                for (int q = 0; q < it.nc; ++q) x[q] = colxw_[static_cast<std::size_t>(it.c0 + q)] - it.ax;
                const int nrow = j_hi - j_lo + 1;
                double* uys = L.rows.data();
                for (int r = 0; r < nrow; ++r) uys[r] = grid_.y(j_lo + r) * iw - it.ay;
                // the point of the leg's first table column in row j_lo
                const std::size_t first =
                    static_cast<std::size_t>(j_lo) * nxp + static_cast<std::size_t>(it.c0);
                const int b0 = it.i0 - it.c0;  // the box's first column in the table
                if (it.point) {
                    for (int r = 0; r < nrow; ++r) {
                        const double uy = uys[r];
                        const std::size_t row = first + static_cast<std::size_t>(r) * nxp;
                        for (int q = b0; q < b0 + it.ni; ++q) {
                            const double r2 = x[q] * x[q] + uy * uy;
                            if (r2 < c2) add_stress(S, plane, row + static_cast<std::size_t>(q), it, cg::exp_poly(-r2));
                        }
                    }
                    continue;
                }
                // A point whose cut circle holds the whole leg (within c of
                // both ends: "interior") takes the 8-point Gauss rule, exact
                // there to 1e-9 (cg::gl8_s) and separable: sum_k A_k(row)
                // G_k(column), tables per leg and band. The other points of
                // the capsule (the leg crosses their cut circle) go to a stream
                // for the erf form. Legs longer than cg::gl_max_len: all stream.
                const bool use_gl = it.len <= cg::gl_max_len;
                // (the row table from the leg's first row on, whatever the
                // band: A holds the band's rows from Ab on)
                const int j_first = W.item_rows[k].first;
                if (use_gl) leg_tables(it, x, grid_.y(j_first) * iw - it.ay, j_hi - j_first + 1, dcol, gl_ratio, L);
                const double* Ab = L.ay.data() + 8 * static_cast<std::size_t>(j_lo - j_first);
                std::size_t n = 0;
#if GRAINFLOW_CG_AVX512
                {
                    const int nblk = it.nc / 8;
                    __mmask8 box[8];  // block m's lanes in [b0, b0 + ni)
                    for (int m = 0; m < nblk && m < 8; ++m)
                        box[m] = static_cast<__mmask8>(detail::lanes_below(b0 + it.ni - 8 * m) &
                                                       ~detail::lanes_below(b0 - 8 * m));
                    if (nblk <= 8) {
                        const double C[4] = {it.cxx, it.cxy, it.cyx, it.cyy};
                        n = detail::leg_band_avx512(x, nblk, box, uys, nrow, use_gl, it.lx, it.ly, it.hx, it.hy,
                                                    it.len, c2, L.gx.data(), Ab, C, S, plane, first, nxp,
                                                    L.x.data(), L.uy.data());
                    } else {  // wider than 64 columns (a leg much longer than the support): by rows
                        for (int r = 0; r < nrow; ++r)
                            n = leg_strip_row(x, uys[r], use_gl, it, c2, inv_dcol, cut, L.gx.data(),
                                              Ab + 8 * r, first + static_cast<std::size_t>(r) * nxp, S,
                                              plane, L, n);
                    }
                }
#else
                for (int r = 0; r < nrow; ++r)
                    n = leg_strip_row(x, uys[r], use_gl, it, c2, inv_dcol, cut, L.gx.data(), Ab + 8 * r,
                                      first + static_cast<std::size_t>(r) * nxp, S, plane, L, n);
#endif
                if (n == 0) continue;
                // exp(-perp^2) of the stream's points (the AVX-512 loop makes its own)
                // and their points (the AVX-512 loops find them from x and uy)
                [[maybe_unused]] const detail::PointOf point_of{x[0], uys[0], inv_dcol, first, nxp};
#if GRAINFLOW_CG_AVX512
                if (!vector_ok)
                    for (std::size_t q = 0; q < n; ++q) L.p[q] = point_of(L.x[q], L.uy[q]);
                if (!vector_ok)
#endif
                for (std::size_t q = 0; q < n; ++q) {
                    const double perp = L.x[q] * it.hy - L.uy[q] * it.hx;
                    L.g[q] = cg::exp_poly(-(perp * perp));
                }
                // the values, branch-free: cg::clip_leg and cg::cut_interval's
                // erf form, written out; 0 outside the cut
                const double hx = it.hx, hy = it.hy, len = it.len;
                const double *lx = L.x.data(), *luy = L.uy.data();
                double* gq = L.g.data();
                double* v = L.v.data();
                const int nl = static_cast<int>(n);
                int q_done = 0, n_short = 0;
#if GRAINFLOW_CG_AVX512
                if (vector_ok)
                    q_done = detail::leg_row_avx512(nl, lx, luy, gq, hx, hy, len, c2, v, shrt, n_short, point_of,
                                                    L.p.data());
#endif
                for (int q = q_done; q < nl; ++q) {
                    const double ux = lx[q], uy = luy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const double par = ux * hx + uy * hy;
                    const double half = std::sqrt(std::max(c2 - d2, 0.0));
                    const double lo = std::max(-par, -half), hi = std::min(len - par, half);
                    const double val = half_sqrt_pi * gq[q] * (cg::erf_from(erf, hi) - cg::erf_from(erf, lo));
                    const bool inside = d2 < c2, wide = hi - lo >= cg::cut_short_interval;
                    v[q] = (inside & wide) ? val : 0.0;
                    if (inside & !wide & (hi > lo)) shrt[n_short++] = static_cast<std::uint32_t>(q);
                }
                // short intervals (a leg grazing the cut circle): the Gauss rule
                for (int i_s = 0; i_s < n_short; ++i_s) {
                    const int q = static_cast<int>(shrt[i_s]);
                    const double ux = lx[q], uy = luy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const cg::Clipped cl = cg::clip_leg(d2, ux * hx + uy * hy, len, c2);
                    v[q] = cl.len > 0 ? cg::cut_interval(cl.t_lo, cl.len, gq[q]) : 0.0;
                }
                // branch-free: points outside add 0
                for (std::size_t q = 0; q < n; ++q) add_stress(S, plane, L.p[q], it, v[q]);
            }
        }
    }

    /// The Gauss rule's tables of a leg over nrow rows from the row at uy0 (its
    /// y relative to the leg's start, units of w):
    /// L.gx[gl_column(q, k, nc)] = exp(-(x_q - s_k l_x)^2) over the leg's table columns,
    /// L.ay[r * 8 + k] = W_k L exp(-(y_r - s_k l_y)^2) over the rows (units of w,
    /// relative to the leg's start; s_k, W_k = cg::gl8_s, gl8_w), each by the
    /// Gaussian recurrence from its first column or row (two exp per node, the
    /// rest products). legs_of_rows starts the rows at the leg's first row,
    /// whatever the band, so a row's values, and the fields' bits, do not
    /// depend on where the threads' rows and bands begin.
    void leg_tables(const LegItem& it, const double* x, double uy0, int nrow, double step, double ratio,
                    Lanes& L) const {
        // step: a column's (and row's) step in units of w, ratio = exp(-2 step^2): legs_of_rows'
#if GRAINFLOW_CG_AVX512
        detail::gl_tables_avx512(x, it.nc, it.i0 - it.c0, it.ni, uy0, nrow, it.lx, it.ly, it.len, step, ratio, L.gx.data(),
                                 L.ay.data(), L.t.data());
#else
        for (int k = 0; k < 8; ++k) {
            auto run = [&](double u0, double l, int m, double* out, std::size_t stride, double scale) {
                const double d = u0 - cg::gl8_s[k] * l;
                double e = cg::exp_poly(-(d * d)), r = cg::exp_poly(-((d + d) * step + step * step));
                for (int q = 0; q < m; ++q, e *= r, r *= ratio) out[static_cast<std::size_t>(q) * stride] = scale * e;
            };
            run(uy0, it.ly, nrow, L.ay.data() + k, 8, cg::gl8_w[k] * it.len);
            run(x[0], it.lx, it.nc, L.gx.data() + static_cast<std::size_t>(k) * static_cast<std::size_t>(it.nc), 1,
                1.0);
        }
#endif
    }

    /// One grid row of a leg (uy: the row's y relative to the leg's start,
    /// units of w; row: the point of the leg's first table column), the
    /// columns of the strip |perp| < c around the leg's line inside its box
    /// (perp = ux hy - uy hx is linear in ux): interior points (within c of
    /// both ends) get the Gauss rule's value added to their stress sums; the
    /// rest of the capsule (within c of the leg) is appended to the stream
    /// L.x, L.uy, L.p for the erf form. Returns the stream's length.
    /// detail::leg_band_avx512 does the same by blocks of 8 columns.
    static std::size_t leg_strip_row(const double* x, double uy, bool use_gl, const LegItem& it, double c2,
                                     double inv_dcol, double cut, const double* G, const double* Arow,
                                     std::size_t row, double* S, std::size_t plane, Lanes& L, std::size_t n) {
        const int b0 = it.i0 - it.c0;
        int q0 = b0, q1 = b0 + it.ni;
        if (std::fabs(it.hy) > 1e-12) {
            const double a = (uy * it.hx - cut) * it.inv_hy, b = (uy * it.hx + cut) * it.inv_hy;
            const double lo = std::min(a, b), hi = std::max(a, b);  // ux range
            q0 = std::max(q0, static_cast<int>(std::floor((lo - x[0]) * inv_dcol)));
            q1 = std::min(q1, static_cast<int>(std::ceil((hi - x[0]) * inv_dcol)) + 1);
        } else if (std::fabs(uy * it.hx) >= cut) {
            return n;
        }
        const double uyb = uy - it.ly;
        for (int q = q0; q < q1; ++q) {
            const double ux = x[q], ub = ux - it.lx;
            const double da = ux * ux + uy * uy, db = ub * ub + uyb * uyb;
            const bool ina = da < c2, inb = db < c2;
            if (use_gl && ina && inb) {
                double J = Arow[0] * G[gl_column(q, 0, it.nc)];
                for (int k = 1; k < 8; ++k) J = J + Arow[k] * G[gl_column(q, k, it.nc)];
                add_stress(S, plane, row + static_cast<std::size_t>(q), it, J);
                continue;
            }
            const double perp = ux * it.hy - uy * it.hx, par = ux * it.hx + uy * it.hy;
            if (ina || inb || (perp * perp < c2 && par > 0 && par < it.len)) {
                L.x[n] = ux;
                L.uy[n] = uy;
                L.p[n] = row + static_cast<std::size_t>(q);
                ++n;
            }
        }
        return n;
    }

    /// Where the Gauss rule's column table (leg_tables) holds node k of table
    /// column q: by blocks of 8 columns for the AVX-512 loop, node-major otherwise.
    static std::size_t gl_column(int q, int k, int nc) {
#if GRAINFLOW_CG_AVX512
        (void)nc;
        return 64 * static_cast<std::size_t>(q / 8) + 8 * static_cast<std::size_t>(k) + static_cast<std::size_t>(q % 8);
#else
        return static_cast<std::size_t>(k) * static_cast<std::size_t>(nc) + static_cast<std::size_t>(q);
#endif
    }

    /// Adds v times the leg's four coefficients to point p's stress sums (the
    /// four planes of stress_, plane points apart).
    static void add_stress(double* S, std::size_t plane, std::size_t p, const LegItem& it, double v) {
        S[p] += it.cxx * v;
        S[p + plane] += it.cxy * v;
        S[p + 2 * plane] += it.cyx * v;
        S[p + 3 * plane] += it.cyy * v;
    }

    static double shear_of(const Eigen::Matrix2d& s) {
        const double a = 0.5 * (s(0, 0) - s(1, 1)), b = 0.5 * (s(0, 1) + s(1, 0));
        return std::sqrt(a * a + b * b);
    }

    void end_frame(double d) {
        const auto np = static_cast<std::size_t>(acc_.cols());
        // per point (each point's accumulators written by one thread)
        grainflow::detail::parallel_ranges(np, [&](std::size_t plo, std::size_t phi_) {
        for (auto p = static_cast<Eigen::Index>(plo); p < static_cast<Eigen::Index>(phi_); ++p) {
            // the point's place in the padded planes of frame_ and stress_
            const auto sp = static_cast<Eigen::Index>(static_cast<std::size_t>(p / grid_.nx) * stride() +
                                                      static_cast<std::size_t>(p % grid_.nx));
            const auto F = [&](int q, Eigen::Index) { return frame_(sp, q); };
            const double phi = F(f_phi, p);
            Eigen::Matrix2d s;
            s << stress_(sp, s_xx), stress_(sp, s_xy), stress_(sp, s_yx), stress_(sp, s_yy);
            const double pressure = -0.5 * s.trace(), tau = shear_of(s);
            auto a = acc_.col(p);  // this point's accumulators, contiguous
            a(a_phi) += phi;
            a(a_sxx) += s(0, 0);
            a(a_sxy) += s(0, 1);
            a(a_syx) += s(1, 0);
            a(a_syy) += s(1, 1);
            a(a_p) += pressure;
            a(a_tau) += tau;
            if (!(phi >= def_.phi_min) || phi <= 0) continue;
            const double inv = 1.0 / phi;
            const Eigen::Vector2d v(F(f_px, p) * inv, F(f_py, p) * inv);
            const Eigen::Vector2d gphi(F(f_phi_x, p), F(f_phi_y, p));
            Eigen::Matrix2d gp, svv;
            gp << F(f_px_x, p), F(f_px_y, p), F(f_py_x, p), F(f_py_y, p);
            svv << F(f_vxx, p), F(f_vxy, p), F(f_vxy, p), F(f_vyy, p);
            const Eigen::Matrix2d grad = (gp - v * gphi.transpose()) * inv;  // (grad v)_ab = d v_a / d x_b
            const Eigen::Matrix2d kin = -(svv - phi * v * v.transpose());
            const double om = F(f_om, p) * inv;
            a(a_valid) += 1;
            a(a_vx) += v.x();
            a(a_vy) += v.y();
            a(a_speed) += v.norm();
            a(a_om) += om;
            a(a_omfl) += std::max(0.0, F(f_om2, p) * inv - om * om);
            a(a_tg) += std::max(0.0, 0.5 * (svv.trace() * inv - v.squaredNorm()));
            a(a_kxx) += kin(0, 0);
            a(a_kxy) += kin(0, 1);
            a(a_kyy) += kin(1, 1);
            a(a_gxx) += grad(0, 0);
            a(a_gxy) += grad(0, 1);
            a(a_gyx) += grad(1, 0);
            a(a_gyy) += grad(1, 1);
            const double shear = shear_rate_of(grad);
            a(a_shear_frames) += shear;
            if (def_.contact_stress && pressure > 0) {
                a(a_mu_valid) += 1;
                a(a_mu) += tau / pressure;
                a(a_i) += shear * d / std::sqrt(pressure);
            }
        }
        });
        ++frames_;
    }

public:
    /// gamma_dot = 2 sqrt(((D_xx - D_yy)/2)^2 + D_xy^2), D = sym(grad v): twice
    /// the largest shear strain rate, = gamma for v_x = gamma y.
    static double shear_rate_of(const Eigen::Matrix2d& grad) {
        const Eigen::Matrix2d D = 0.5 * (grad + grad.transpose());
        const double a = 0.5 * (D(0, 0) - D(1, 1)), b = D(0, 1);
        return 2 * std::sqrt(a * a + b * b);
    }

private:
    CoarseGrainDef def_;
    Grid grid_;
    std::array<double, 4> reach_{};  ///< the grid's x0, x1, y0, y1 grown by the kernel's reach
    cg::Kernel kernel_;
    Eigen::ArrayXXd frame_;   ///< (plane, n_frame): this frame's sums over circles, rows padded to stride()
    /// (plane, n_stress): this frame's contact stress, one plane per component,
    /// its rows padded to stride() points (aligned blocks of 8 for legs_of_rows)
    Eigen::ArrayXXd stress_;
    Eigen::ArrayXXd acc_;    ///< (n_acc, points): sums over frames
    std::size_t frames_ = 0;
    double diameter_sum_ = 0, diameter_count_ = 0;
    // per-frame scratch (kept for its capacity)
    std::vector<double> colx_;              // the grid columns' x, padded to stride() (add_circles)
    std::vector<double> colxw_;             // the same in units of w (legs_of_rows)
    std::vector<CircleWork> circle_work_;  // add_circles: one per thread
    std::vector<LegWork> leg_work_;  // legs_of_rows: one per thread
    RowSplit circle_split_, leg_split_;  // the threads' rows
    /// add_circles' grain: at most ny / rows_per_thread threads (a row holds ~100 points).
    static constexpr std::size_t rows_per_thread = 8;
};

inline FieldSet CoarseGrain::fields() const {
    FieldSet fs;
    fs.grid = grid_;
    fs.frames = frames_;
    const int nx = grid_.nx, ny = grid_.ny;
    const Eigen::Index np = acc_.cols();
    auto series = [&](int q) -> Eigen::ArrayXd { return acc_.row(q).transpose(); };
    auto grid_of = [&](const Eigen::ArrayXd& col) {
        return Eigen::ArrayXXd(Eigen::Map<const Eigen::ArrayXXd>(col.data(), nx, ny));
    };
    const double nf = frames_ > 0 ? static_cast<double>(frames_) : 1.0;
    const Eigen::ArrayXd valid = series(a_valid), mu_valid = series(a_mu_valid);
    auto all = [&](int q) { return grid_of(series(q) / nf); };
    auto over = [&](int q, const Eigen::ArrayXd& n) {
        return grid_of((n > 0).select(series(q) / n.max(1.0), 0.0));
    };
    auto add = [&](std::string name, std::string unit, std::vector<Eigen::ArrayXXd> c) {
        fs.fields.push_back({std::move(name), std::move(unit), std::move(c)});
    };
    add("phi", "1", {all(a_phi)});
    add("velocity", "sqrt(g d)", {over(a_vx, valid), over(a_vy, valid)});
    add("speed", "sqrt(g d)", {over(a_speed, valid)});
    add("omega", "1/sqrt(d/g)", {over(a_om, valid)});
    add("omega_fluct", "g/d", {over(a_omfl, valid)});
    add("granular_temperature", "g d", {over(a_tg, valid)});
    add("kinetic_stress_xx", "rho g d", {over(a_kxx, valid)});
    add("kinetic_stress_xy", "rho g d", {over(a_kxy, valid)});
    add("kinetic_stress_yy", "rho g d", {over(a_kyy, valid)});
    add("grad_v_xx", "1/sqrt(d/g)", {over(a_gxx, valid)});
    add("grad_v_xy", "1/sqrt(d/g)", {over(a_gxy, valid)});
    add("grad_v_yx", "1/sqrt(d/g)", {over(a_gyx, valid)});
    add("grad_v_yy", "1/sqrt(d/g)", {over(a_gyy, valid)});
    // shear rate of the averaged gradient, and the frames' mean shear rate
    Eigen::ArrayXd shear(np), inertial(np), mu(np);
    const double d = mean_diameter();
    for (Eigen::Index p = 0; p < np; ++p) {
        Eigen::Matrix2d g = Eigen::Matrix2d::Zero();
        if (valid(p) > 0) g << acc_(a_gxx, p), acc_(a_gxy, p), acc_(a_gyx, p), acc_(a_gyy, p);
        g /= std::max(valid(p), 1.0);
        shear(p) = shear_rate_of(g);
        Eigen::Matrix2d s;
        s << acc_(a_sxx, p), acc_(a_sxy, p), acc_(a_syx, p), acc_(a_syy, p);
        s /= nf;
        const double pressure = -0.5 * s.trace();
        mu(p) = pressure > 0 ? shear_of(s) / pressure : 0.0;
        inertial(p) = pressure > 0 ? shear(p) * d / std::sqrt(pressure) : 0.0;
    }
    add("shear_rate", "1/sqrt(d/g)", {grid_of(shear)});
    add("shear_rate_frames", "1/sqrt(d/g)", {over(a_shear_frames, valid)});
    if (def_.contact_stress) {
        add("stress_xx", "rho g d", {all(a_sxx)});
        add("stress_xy", "rho g d", {all(a_sxy)});
        add("stress_yx", "rho g d", {all(a_syx)});
        add("stress_yy", "rho g d", {all(a_syy)});
        add("pressure", "rho g d", {all(a_p)});
        add("shear_stress", "rho g d", {all(a_tau)});
        add("mu", "1", {grid_of(mu)});
        add("mu_frames", "1", {over(a_mu, mu_valid)});
        add("inertial_number", "1", {grid_of(inertial)});
        add("inertial_number_frames", "1", {over(a_i, mu_valid)});
    }
    add("frames_valid", "frames", {grid_of(valid)});
    return fs;
}

inline std::vector<MuIBin> CoarseGrain::mu_of_i() const {
    require(def_.contact_stress, "CoarseGrain::mu_of_i needs the contact stress (contact_stress = false)");
    const FieldSet fs = fields();
    const Eigen::ArrayXXd &phi = fs("phi"), &shear = fs("shear_rate"), &pressure = fs("pressure"),
                          &mu = fs("mu"), &inertial = fs("inertial_number");
    const int nb = def_.i_bins;
    const double lo = def_.log10_i_min, width = (def_.log10_i_max - def_.log10_i_min) / nb;
    std::vector<MuIBin> bins(static_cast<std::size_t>(nb));
    std::vector<double> s_mu(bins.size(), 0.0), s_mu2(bins.size(), 0.0), s_i(bins.size(), 0.0);
    for (std::size_t b = 0; b < bins.size(); ++b) {
        bins[b].log10_i_lo = lo + width * static_cast<double>(b);
        bins[b].log10_i_hi = lo + width * static_cast<double>(b + 1);
    }
    for (Eigen::Index p = 0; p < phi.size(); ++p) {
        if (!(phi(p) >= def_.flow_phi_min && shear(p) > def_.flow_shear_min && pressure(p) > 0 && inertial(p) > 0))
            continue;
        const double k = std::floor((std::log10(inertial(p)) - lo) / width);
        if (!(k >= 0 && k < nb)) continue;
        const auto b = static_cast<std::size_t>(k);
        ++bins[b].points;
        s_mu[b] += mu(p);
        s_mu2[b] += mu(p) * mu(p);
        s_i[b] += inertial(p);
    }
    for (std::size_t b = 0; b < bins.size(); ++b) {
        const double n = static_cast<double>(bins[b].points);
        if (n == 0) continue;
        bins[b].mu_mean = s_mu[b] / n;
        bins[b].i_mean = s_i[b] / n;
        bins[b].mu_std = n > 1 ? std::sqrt(std::max(0.0, (s_mu2[b] - n * bins[b].mu_mean * bins[b].mu_mean) / (n - 1)))
                               : 0.0;
    }
    return bins;
}

}  // namespace grainflow::observe
