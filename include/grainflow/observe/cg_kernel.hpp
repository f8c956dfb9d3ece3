#pragma once
// The coarse-graining kernel and the exact line integral of it along a
// straight leg (docs/physics.md, "Coarse-graining").
//
// Kernel: W(r) = exp(-|r|^2 / w^2) / (pi w^2 (1 - exp(-c^2))) for |r| < c w,
// 0 beyond; c = 3 (the study's cut at 3w), the factor 1 / (1 - exp(-c^2))
// makes it integrate to 1 exactly over the plane.
//
// Line integral of the *cut* kernel along a leg from a to a + l, without the
// normalisation (times norm() to get the kernel's):
//   J(u, l) = int_0^1 e(u - s l) ds,  e(r) = exp(-|r|^2/w^2) if |r| < c w, else 0,
// u = r_p - a. In units of w, with t the coordinate along the leg measured from
// the foot of the perpendicular from r_p (distance d from the line):
//   J = (w / L) int_{t_lo}^{t_hi} exp(-(d^2 + t^2)) dt,
// t_lo = -u_par, t_hi = L - u_par (u_par = u . l/L), each clipped to
// +-sqrt(c^2 - d^2), where the leg leaves the kernel's disc. The study's
// closed form (docs/physics.md, "Coarse-graining") is the same integral before the clipping:
//   exp(-d^2) (sqrt(pi)/2) [erf(t_hi) - erf(t_lo)].
// How it is evaluated, so that it is accurate to 1e-14 or so relative (1e-8 is
// the requirement) at every length and place:
//   - erf(t_hi) - erf(t_lo) cancels when both are near 1 or near -1, so the
//     difference is written with the scaled complementary error function
//     erfcx(x) = exp(x^2) erfc(x), and exp(-(d^2 + t^2)) = the (unnormalised)
//     kernel at the interval's ends, E_lo and E_hi:
//       both t >= 0:  (sqrt(pi)/2) [E_lo erfcx(t_lo) - E_hi erfcx(t_hi)]
//       both t <= 0:  (sqrt(pi)/2) [E_hi erfcx(-t_hi) - E_lo erfcx(-t_lo)]
//       t_lo < 0 < t_hi: (sqrt(pi)/2) [2 exp(-d^2) - E_lo erfcx(-t_lo) - E_hi erfcx(t_hi)]
//     The cancellation left is a factor of about 1 / (Lambda max(1, |t|)),
//     Lambda = t_hi - t_lo: at most ~10 where this form is used;
//   - where Lambda max(1, |t|) < 0.1 (short legs, legs that graze the cut
//     circle) a 4-point Gauss-Legendre rule on [t_lo, t_hi] replaces it: its
//     error is below 1e-11 relative there, and it has no cancellation at all;
//   - a leg shorter than 1e-8 w is a point at its midpoint (error ~ (L/w)^2).
// The ends' exponentials E_lo, E_hi are the kernel at the leg's end points (or
// exp(-c^2) at a clipped end): the observer takes them from per-leg separable
// tables (exp(-dx^2/w^2) exp(-dy^2/w^2)), so an evaluation costs two erfcx
// (a table of Taylor polynomials, below) and, for a point beside the leg, one
// exp. The observer and the tests call the same `leg_interval` below.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace grainflow::observe::cg {

// ---- erfcx -------------------------------------------------------------------------

namespace detail {
/// The Taylor coefficients y^(n)(xc) / n!, n = 0 .. Degree, of y = erfcx about
/// xc, from the recurrence y' = 2 x y - 2/sqrt(pi), y^(n+1) = 2 x y^(n) +
/// 2 n y^(n-1), started from std::erfc(xc) exp(xc^2).
template <int Degree>
std::array<double, Degree + 1> erfcx_taylor(double xc) {
    std::array<double, Degree + 1> y{}, c{};
    y[0] = std::erfc(xc) * std::exp(xc * xc);
    y[1] = 2 * xc * y[0] - 2 / std::sqrt(std::numbers::pi);
    for (int n = 1; n < Degree; ++n) y[n + 1] = 2 * xc * y[n] + 2 * n * y[n - 1];
    double fact = 1;
    for (int n = 0; n <= Degree; ++n) {
        if (n > 0) fact *= n;
        c[n] = y[n] / fact;
    }
    return c;
}

/// The Taylor coefficients erf^(n)(xc) / n!, n = 0 .. Degree, from
/// erf^(n+1)(x) = (2/sqrt(pi)) (-1)^n H_n(x) exp(-x^2), H_n the Hermite
/// polynomials (H_{n+1} = 2x H_n - 2n H_{n-1}).
template <int Degree>
std::array<double, Degree + 1> erf_taylor(double xc) {
    const double g = 2 / std::sqrt(std::numbers::pi) * std::exp(-xc * xc);
    std::array<double, Degree + 1> h{}, c{};  // H_0 .. H_Degree at xc
    h[0] = 1;
    h[1] = 2 * xc;
    for (int n = 1; n < Degree; ++n) h[n + 1] = 2 * xc * h[n] - 2 * n * h[n - 1];
    c[0] = std::erf(xc);
    double fact = 1;
    for (int n = 1; n <= Degree; ++n) {
        fact *= n;
        c[n] = ((n - 1) % 2 ? -1.0 : 1.0) * h[n - 1] * g / fact;
    }
    return c;
}

/// Taylor polynomials of degree Degree about the centres (k + 1/2) / InvWidth
/// of Intervals intervals of width 1 / InvWidth covering [0, x_max): c[k] from
/// Taylor(centre), interval-major.
template <int Intervals, int Degree, int InvWidth, std::array<double, Degree + 1> (*Taylor)(double)>
struct TaylorTable {
    static constexpr int intervals = Intervals;
    static constexpr int degree = Degree;
    static constexpr double inv_width = InvWidth;
    static constexpr double x_max = intervals / inv_width;
    std::array<std::array<double, degree + 1>, intervals> c{};
    TaylorTable() {
        for (int k = 0; k < intervals; ++k) c[static_cast<std::size_t>(k)] = Taylor((k + 0.5) / inv_width);
    }
};

/// erfcx on [0, 8): 128 intervals of width 1/16, degree 8, remainder below
/// (1/32)^9 / 9! max|erfcx^(9)| ~ 1e-17 (the centres' squares are exact:
/// multiples of 1/32).
using ErfcxTable = TaylorTable<128, 8, 16, &erfcx_taylor<8>>;
inline const ErfcxTable& erfcx_table() {
    static const ErfcxTable t;
    return t;
}
}  // namespace detail

/// erfcx(x) = exp(x^2) erfc(x) for x >= 0, to about 1e-15 relative: the table
/// below 8, Laplace's continued fraction (60 terms, evaluated backwards) above.
inline double erfcx(double x) {
    using T = detail::ErfcxTable;
    if (x < T::x_max) {
        const auto& tab = detail::erfcx_table();
        const int k = static_cast<int>(x * T::inv_width);
        const double z = x - (k + 0.5) / T::inv_width;
        const auto& c = tab.c[static_cast<std::size_t>(k)];
        double r = c[T::degree];
        for (int n = T::degree - 1; n >= 0; --n) r = r * z + c[static_cast<std::size_t>(n)];
        return r;
    }
    // erfc(x) = exp(-x^2)/sqrt(pi) * 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + ...))))
    double f = x;
    for (int k = 60; k >= 1; --k) f = x + 0.5 * k / f;
    return 1.0 / (std::sqrt(std::numbers::pi) * f);
}

// ---- erf on [-6, 6] -------------------------------------------------------------------

namespace detail {
/// erf on [0, 6): 192 intervals of width 1/32, degree 7, remainder below
/// (1/64)^8 / 8! max|erf^(8)| ~ 1e-16 (absolute).
using ErfTable = TaylorTable<192, 7, 32, &erf_taylor<7>>;
inline const ErfTable& erf_table() {
    static const ErfTable t;
    return t;
}
}  // namespace detail

namespace detail {
/// erf on [0, 3] in 16 intervals of width 3/16, degree-12 Taylor polynomials
/// about their centres (remainder below 1.128 max|H_12 e^-x^2| (3/32)^13 / 13!
/// ~ 1e-17), stored coefficient-major: c[j][k], coefficient j of interval k,
/// so that a vector of 16 doubles holds one coefficient of every interval
/// (the observer's vector loop looks them up with a permute on AVX-512).
struct ErfTable16 {
    static constexpr int intervals = 16;
    static constexpr int degree = 12;
    static constexpr double width = 3.0 / 16;
    static constexpr double inv_width = 16.0 / 3;
    static constexpr double x_max = 3.0;
    alignas(64) std::array<std::array<double, intervals>, degree + 1> c{};  ///< c[n][k]
    alignas(64) std::array<std::array<double, 16>, intervals> rows{};      ///< rows[k][n] = c[n][k] (n > degree: 0)
    ErfTable16() {
        for (int k = 0; k < intervals; ++k) {
            const auto taylor = erf_taylor<degree>((static_cast<double>(k) + 0.5) * width);
            for (int n = 0; n <= degree; ++n) {
                c[static_cast<std::size_t>(n)][static_cast<std::size_t>(k)] = taylor[static_cast<std::size_t>(n)];
                rows[static_cast<std::size_t>(k)][static_cast<std::size_t>(n)] = taylor[static_cast<std::size_t>(n)];
            }
        }
    }
};
inline const ErfTable16& erf_table16() {
    static const ErfTable16 t;
    return t;
}
/// The degree-12 polynomial in Estrin's order; the vector loop repeats these
/// operations lane by lane, so both give the same bits.
template <class C>
inline double erf16_poly(const C& c, std::size_t k, double z) {
    const double z2 = z * z, z4 = z2 * z2, z8 = z4 * z4;
    const double p01 = c[0][k] + c[1][k] * z, p23 = c[2][k] + c[3][k] * z, p45 = c[4][k] + c[5][k] * z;
    const double p67 = c[6][k] + c[7][k] * z, p89 = c[8][k] + c[9][k] * z, pab = c[10][k] + c[11][k] * z;
    const double q0 = p01 + z2 * p23, q1 = p45 + z2 * p67, q2 = p89 + z2 * pab;
    return (q0 + z4 * q1) + z8 * (q2 + z4 * c[12][k]);
}
}  // namespace detail

/// erf(x), to about 2e-16 absolute, branch-light: the 16-interval table for
/// |x| <= 3 (every argument inside the study's cut circle), the 192-interval
/// degree-7 table (Estrin) for 3 < |x| < 6, +-1 beyond (erfc(6) = 2e-17).
inline double erf_from(const detail::ErfTable& t, double x) {
    const double a = std::fabs(x);
    if (a <= detail::ErfTable16::x_max) {
        using U = detail::ErfTable16;
        const auto& u = detail::erf_table16();
        const double kd = std::min(std::trunc(a * U::inv_width), static_cast<double>(U::intervals - 1));
        const double z = a - (kd + 0.5) * U::width;
        return std::copysign(detail::erf16_poly(u.c, static_cast<std::size_t>(kd), z), x);
    }
    using T = detail::ErfTable;
    const double b = std::min(a, T::x_max);
    const int k = std::min(static_cast<int>(b * T::inv_width), T::intervals - 1);
    const double z = b - (k + 0.5) / T::inv_width, z2 = z * z, z4 = z2 * z2;
    const double* c = t.c[0].data() + static_cast<std::size_t>(k) * (T::degree + 1);
    const double r = ((c[0] + c[1] * z) + z2 * (c[2] + c[3] * z)) + z4 * ((c[4] + c[5] * z) + z2 * (c[6] + c[7] * z));
    return std::copysign(b < T::x_max ? r : 1.0, x);
}
inline double erf_fast(double x) { return erf_from(detail::erf_table(), x); }

// ---- exp and the 8-point Gauss-Legendre rule (the observer's interior points) ----------

/// exp(x) for |x| <= 700, to about 2 ulp: x = n ln2 + r (Cody and Waite's split
/// of ln2, |r| <= ln2/2), Taylor to degree 12 in Horner's order (remainder
/// (ln2/2)^13 / 13! = 2e-16 relative), times 2^n. The vector loop of the
/// observer does the same operations lane by lane (scalef for ldexp), so the
/// two give the same bits; no FMA (the project compiles with -ffp-contract=off).
namespace detail {
/// exp_poly's constants, shared with the observer's vector twin (cg::vec::exp8).
struct ExpPoly {
    static constexpr double log2e = 1.4426950408889634074, ln2_hi = 6.93147180369123816490e-01,
                            ln2_lo = 1.90821492927058770002e-10;
    static constexpr double lead = 1.0 / 479001600.0;  // 1/12!, Horner's start
    static constexpr double inv_fact[12] = {1.0 / 39916800.0, 1.0 / 3628800.0, 1.0 / 362880.0, 1.0 / 40320.0,
                                            1.0 / 5040.0,     1.0 / 720.0,     1.0 / 120.0,    1.0 / 24.0,
                                            1.0 / 6.0,        0.5,             1.0,            1.0};
};
}  // namespace detail
inline double exp_poly(double x) {
    using E = detail::ExpPoly;
    const double n = std::nearbyint(x * E::log2e);
    const double r = (x - n * E::ln2_hi) - n * E::ln2_lo;
    double p = E::lead;
    for (double c : E::inv_fact) p = p * r + c;
    const int k = static_cast<int>(n);
    // 2^k from its bits where it is a normal number (std::ldexp is a call to
    // libm's scalbn, a visible share of a coarse-graining frame); p in [0.7, 1.5]
    if (k >= -1021 && k <= 1022) return p * std::bit_cast<double>(static_cast<std::uint64_t>(k + 1023) << 52);
    return std::ldexp(p, k);
}

/// The 8-point Gauss-Legendre rule on [0, 1]: int_0^1 f ds ~ sum_k gl8_w[k]
/// f(gl8_s[k]). For f = exp(-|u - s l|^2/w^2), a Gaussian along a leg of
/// length L (units of w), its relative error is below 2e-12 for L <= 1.25 and
/// 7e-10 at L = 2 (measured against a 30-digit erf: docs/physics.md), so the
/// observer uses it for legs up to `gl_max_len`, at the points where the whole
/// leg lies inside the kernel's cut circle (there the cut integral is the
/// uncut one, and the rule's nodes make it separable: a sum over the 8 nodes
/// of exp(-dx_k^2) exp(-dy_k^2), from tables per leg).
inline constexpr double gl8_s[8] = {0.0198550717512318841582, 0.101666761293186630204,  0.237233795041835507091,
                                    0.40828267875217509753,   0.59171732124782490247,   0.762766204958164492909,
                                    0.898333238706813369796,  0.980144928248768115842};
inline constexpr double gl8_w[8] = {0.0506142681451881295763, 0.111190517226687235272, 0.156853322938943643669,
                                    0.181341891689180991483,  0.181341891689180991483, 0.156853322938943643669,
                                    0.111190517226687235272,  0.0506142681451881295763};
/// Legs up to this length (units of w) take the Gauss rule inside the cut
/// circle; longer ones the erf form everywhere.
inline constexpr double gl_max_len = 2.0;

/// The rule's value of int_0^1 exp(-|u - s l|^2) ds (u, l in units of w): the
/// reference of the observer's tables, for the tests.
inline double segment_integral_gl8(double ux, double uy, double lx, double ly) {
    double J = 0;
    for (int k = 0; k < 8; ++k) {
        const double dx = ux - gl8_s[k] * lx, dy = uy - gl8_s[k] * ly;
        J += gl8_w[k] * std::exp(-(dx * dx + dy * dy));
    }
    return J;
}

// ---- the kernel ------------------------------------------------------------------------

/// The Gaussian kernel of docs/physics.md, "Coarse-graining": width w, cut at c w.
struct Kernel {
    double w = 1.414;  ///< width [d]
    double cut = 3.0;  ///< cut-off radius in units of w
    /// 1 / (pi w^2 (1 - exp(-c^2))): the cut kernel integrates to 1 [1/d^2].
    double norm() const { return 1.0 / (std::numbers::pi * w * w * (1.0 - std::exp(-cut * cut))); }
    double support() const { return cut * w; }  ///< [d]
    /// The gradient the observer uses: the kernel's analytic gradient inside
    /// the cut, -2 r/w^2 W(r), divided by 1 - eps, eps = c^2 exp(-c^2) / (1 -
    /// exp(-c^2)) (1.1e-3 at c = 3). The cut kernel's true gradient also has a
    /// ring of strength W(c w) on the cut circle, which no sum over points can
    /// hold; without it the second moment of -r (x) grad W is (1 - eps) times
    /// the identity, not the identity, so a linear velocity field v = G r would
    /// come out as (1 - eps) G. With the factor the estimate is exact for every
    /// linear field of a continuum (tested on simple shear).
    double gradient_factor() const {
        const double e = std::exp(-cut * cut);
        return 1.0 / (1.0 - cut * cut * e / (1.0 - e));
    }
    /// W(r) at r = (dx, dy).
    double operator()(double dx, double dy) const {
        const double q = (dx * dx + dy * dy) / (w * w);
        return q < cut * cut ? norm() * std::exp(-q) : 0.0;
    }
};

/// sqrt(pi)/2 = int_0^inf exp(-t^2) dt: int_a^b exp(-t^2) dt = (sqrt(pi)/2)
/// (erf(b) - erf(a)), the factor of every erf and erfcx form here and in the
/// leg integrals. A literal (std::sqrt is not constexpr in C++20), the double
/// nearest sqrt(pi)/2 (tests/observe/cg_leg_integrals.cpp checks it).
inline constexpr double half_sqrt_pi = 0.88622692545275801365;

/// The 4-point Gauss-Legendre rule on [-1, 1] (nodes +-gl4_x[k], weights
/// gl4_w[k]): the short intervals' rule of leg_interval and cut_interval,
/// exact for polynomials of degree 7.
inline constexpr double gl4_x[2] = {0.33998104358485626480, 0.86113631159405257522};
inline constexpr double gl4_w[2] = {0.65214515486254614263, 0.34785484513745385737};

/// Legs shorter than this (in units of w) are points at their midpoint.
inline constexpr double point_leg = 1e-8;
/// Interval lengths (in units of w) below which the Gauss rule replaces the erfcx form.
inline constexpr double short_interval = 0.1;
/// Inside the cut circle (cut_interval), interval lengths below which the
/// Gauss rule replaces the erf difference: at c = 3 the difference keeps a
/// relative error below 1e-15 / (1.13 e^-9 0.01) = 6e-10 down to this length,
/// so the rule, with its four exp, is left to the few rim points that need it
/// (it was 0.1: CHANGELOG.md, "Aligned blocks and stress planes").
inline constexpr double cut_short_interval = 0.01;

/// int_{t_lo}^{t_lo + len} exp(-(d2 + t^2)) dt for len >= 0, given the ends'
/// exponentials e_lo = exp(-(d2 + t_lo^2)), e_hi = exp(-(d2 + t_hi^2)) (the
/// caller's, from tables or computed). The length is passed, not t_hi: for a
/// short leg far from the point, t_hi - t_lo would lose the length's digits
/// (|t| ~ 3 against len ~ 1e-8 leaves 8 of them). See the file comment.
inline double leg_interval(double d2, double t_lo, double len, double e_lo, double e_hi) {
    const double t_hi = t_lo + len;
    // the integrand varies across the interval by about len * max(1, |t|) in
    // its exponent: the measure of both the Gauss rule's error and the erfcx
    // form's cancellation
    if (len * std::max(1.0, std::fabs(t_lo + 0.5 * len)) < short_interval) {
        // 4-point Gauss-Legendre on [t_lo, t_hi]
        constexpr double x1 = gl4_x[0], x2 = gl4_x[1], w1 = gl4_w[0], w2 = gl4_w[1];
        const double m = 0.5 * (t_lo + t_hi), h = 0.5 * len;
        const double a = m - h * x2, b = m - h * x1, c = m + h * x1, e = m + h * x2;
        return h * (w2 * (std::exp(-(d2 + a * a)) + std::exp(-(d2 + e * e))) +
                    w1 * (std::exp(-(d2 + b * b)) + std::exp(-(d2 + c * c))));
    }
    if (t_lo >= 0) return half_sqrt_pi * (e_lo * erfcx(t_lo) - e_hi * erfcx(t_hi));
    if (t_hi <= 0) return half_sqrt_pi * (e_hi * erfcx(-t_hi) - e_lo * erfcx(-t_lo));
    return half_sqrt_pi * (2.0 * std::exp(-d2) - e_lo * erfcx(-t_lo) - e_hi * erfcx(t_hi));
}

/// int_0^1 exp(-|u - s l|^2 / w^2) ds: the closed form of docs/physics.md (no cut-off).
/// u = r_p - a, l = b - a [d].
inline double segment_integral(double ux, double uy, double lx, double ly, double w) {
    const double iw = 1.0 / w;
    ux *= iw, uy *= iw, lx *= iw, ly *= iw;  // units of w
    const double len = std::sqrt(lx * lx + ly * ly);
    if (len < point_leg) {
        const double mx = ux - 0.5 * lx, my = uy - 0.5 * ly;
        return std::exp(-(mx * mx + my * my));
    }
    const double hx = lx / len, hy = ly / len;
    const double par = ux * hx + uy * hy, perp = ux * hy - uy * hx;
    const double d2 = perp * perp;
    const double vx = ux - lx, vy = uy - ly;
    const double e_lo = std::exp(-(ux * ux + uy * uy)), e_hi = std::exp(-(vx * vx + vy * vy));
    return leg_interval(d2, -par, len, e_lo, e_hi) / len;
}

/// int_{t_lo}^{t_lo + len} exp(-(d2 + t^2)) dt inside the cut circle (|t| <=
/// c <= 6, d2 < c^2), given e_d2 = exp(-d2): the plain erf difference, whose
/// cancellation costs at most a factor 1/(1.4e-4 len) there (|t| <= 3 keeps
/// erf(t) - erf(t') from being smaller): with erf_fast's 2e-16 (the AVX-512
/// table's 1e-15), a relative error below 1.4e-10 (7e-10) for len >=
/// cut_short_interval; shorter intervals take the Gauss rule.
/// The observer's inner loop and segment_integral_cut both use it.
inline double cut_interval(double t_lo, double len, double e_d2) {
    if (len < cut_short_interval) {  // 4-point Gauss-Legendre on [t_lo, t_lo + len]
        constexpr double x1 = gl4_x[0], x2 = gl4_x[1], w1 = gl4_w[0], w2 = gl4_w[1];
        const double h = 0.5 * len, m = t_lo + h;
        const double a = m - h * x2, b = m - h * x1, c = m + h * x1, e = m + h * x2;
        return h * e_d2 * (w2 * (exp_poly(-a * a) + exp_poly(-e * e)) + w1 * (exp_poly(-b * b) + exp_poly(-c * c)));
    }
    return half_sqrt_pi * e_d2 * (erf_fast(t_lo + len) - erf_fast(t_lo));
}

/// The part of a leg inside the cut circle, in the units of w: the leg runs
/// over t in [-par, len - par] (t along the leg from the foot of the
/// perpendicular), the circle over |t| < half = sqrt(c2 - d2). Returns the
/// clipped interval's start and length (length <= 0: nothing inside).
struct Clipped {
    double t_lo, len;
};
inline Clipped clip_leg(double d2, double par, double len, double c2) {
    const double half = std::sqrt(c2 - d2);
    const double lo = -par, hi = len - par;
    if (lo >= -half && hi <= half) return {lo, len};  // inside: keep the exact length
    const double a = std::max(lo, -half), b = std::min(hi, half);
    return {a, b - a};
}

/// int_0^1 e(u - s l) ds with the kernel cut at |r| < cut w (the unnormalised
/// cut kernel; times Kernel::norm() for the kernel's line integral).
inline double segment_integral_cut(double ux, double uy, double lx, double ly, double w, double cut) {
    const double iw = 1.0 / w, c2 = cut * cut;
    ux *= iw, uy *= iw, lx *= iw, ly *= iw;
    const double len = std::sqrt(lx * lx + ly * ly);
    if (len < point_leg) {
        const double mx = ux - 0.5 * lx, my = uy - 0.5 * ly, q = mx * mx + my * my;
        return q < c2 ? std::exp(-q) : 0.0;
    }
    const double hx = lx / len, hy = ly / len;
    const double par = ux * hx + uy * hy, perp = ux * hy - uy * hx;
    const double d2 = perp * perp;
    if (d2 >= c2) return 0.0;
    const Clipped c = clip_leg(d2, par, len, c2);
    return c.len > 0 ? cut_interval(c.t_lo, c.len, std::exp(-d2)) / len : 0.0;
}

}  // namespace grainflow::observe::cg
