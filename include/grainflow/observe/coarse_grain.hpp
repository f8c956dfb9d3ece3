#pragma once
// observe::CoarseGrain: time-averaged continuum fields on a regular grid,
// accumulated during the run (PHYSICS.md section 6; docs/physics.md,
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
// reaching each row, and of the legs reaching each band of 8 rows (counting
// sort, in circle and leg order). Phase 2, per grid row (circles) and per
// band (legs): the points summed over the list in that order. Each row or
// band is written by one worker only and each point's sum has a fixed order,
// so the fields will not depend on the number of threads that split the rows
// and bands (today one).
#include <Eigen/Core>
#include <Eigen/Dense>
#if defined(__AVX512F__) && !defined(GRAINFLOW_NO_AVX512)
#include <immintrin.h>
#endif
#include <algorithm>
#include <cmath>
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

namespace grainflow::observe {

struct CoarseGrainDef {
    // the grid: points x0, x0 + h, ... up to x1 (and y); the study's lateral grid
    double x0 = -38.5, x1 = 48.5;  ///< [d]
    double y0 = 1.5, y1 = 148.5;   ///< [d]
    double spacing = 1.0;          ///< h [d]
    double width = 1.414;          ///< kernel width w [d] (PHYSICS.md section 6)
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

    /// The study's grids (PHYSICS.md section 6).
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
#if defined(__AVX512F__) && !defined(GRAINFLOW_NO_AVX512)
#define GRAINFLOW_CG_AVX512 1
// GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics
// (the _mm512_undefined_pd() they pass as the masked-off source): a false positive
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
/// CoarseGrain's loop over a leg's points in a band of rows (see add_legs;
/// the point's x and y relative to the leg, in units of w, per lane), 8 at a time: the
/// same operations as the scalar loop, lane by lane and in the same order
/// (no FMA: the project compiles with -ffp-contract=off), so the same bits;
/// erf from the 16-interval table by permutes; the last lanes masked.
/// Returns the columns done (all). Needs |t| <= 3.
inline int leg_row_avx512(int ni, const double* x, const double* uy, const double* gq, double hx, double hy,
                          double len, double c2, double* v, unsigned char* shrt) {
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
    const __m512d shortv = _mm512_set1_pd(cg::short_interval);
    const __m512d hsp = _mm512_set1_pd(0.88622692545275801365);
    const __m512d sign = _mm512_set1_pd(-0.0);
    auto erf8 = [&](__m512d t) {
        const __m512d a = _mm512_andnot_pd(sign, t);
        // (operands of min/max swapped: _mm512_min_pd(b, a) is std::min(a, b), ties and zeros included)
        const __m512d kd = _mm512_min_pd(top, _mm512_roundscale_pd(_mm512_mul_pd(a, inv_w), _MM_FROUND_TO_ZERO));
        const __m512i k = _mm512_cvtepi32_epi64(_mm512_cvttpd_epi32(kd));
        const __m512d z = _mm512_sub_pd(a, _mm512_mul_pd(_mm512_add_pd(kd, half_pt), width));
        auto c = [&](int j) { return _mm512_permutex2var_pd(lo_c[j], k, hi_c[j]); };
        const __m512d z2 = _mm512_mul_pd(z, z), z4 = _mm512_mul_pd(z2, z2), z8 = _mm512_mul_pd(z4, z4);
        const __m512d p01 = _mm512_add_pd(c(0), _mm512_mul_pd(c(1), z));
        const __m512d p23 = _mm512_add_pd(c(2), _mm512_mul_pd(c(3), z));
        const __m512d p45 = _mm512_add_pd(c(4), _mm512_mul_pd(c(5), z));
        const __m512d p67 = _mm512_add_pd(c(6), _mm512_mul_pd(c(7), z));
        const __m512d p89 = _mm512_add_pd(c(8), _mm512_mul_pd(c(9), z));
        const __m512d pab = _mm512_add_pd(c(10), _mm512_mul_pd(c(11), z));
        const __m512d q0 = _mm512_add_pd(p01, _mm512_mul_pd(z2, p23));
        const __m512d q1 = _mm512_add_pd(p45, _mm512_mul_pd(z2, p67));
        const __m512d q2 = _mm512_add_pd(p89, _mm512_mul_pd(z2, pab));
        const __m512d r = _mm512_add_pd(_mm512_add_pd(q0, _mm512_mul_pd(z4, q1)),
                                        _mm512_mul_pd(z8, _mm512_add_pd(q2, _mm512_mul_pd(z4, c(12)))));
        // copysign(r, t)
        return _mm512_or_pd(_mm512_andnot_pd(sign, r), _mm512_and_pd(sign, t));
    };
    int q = 0;
    for (; q < ni; q += 8) {
        // the last columns masked: lanes past the row are neither read nor written
        const __mmask8 lanes = ni - q >= 8 ? static_cast<__mmask8>(0xff) : static_cast<__mmask8>((1u << (ni - q)) - 1u);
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
        const __m512d val =
            _mm512_mul_pd(_mm512_mul_pd(hsp, _mm512_maskz_loadu_pd(lanes, gq + q)), _mm512_sub_pd(erf8(hi), erf8(lo)));
        const __mmask8 inside = _mm512_cmp_pd_mask(d2, vc2, _CMP_LT_OQ);
        const __m512d width_lh = _mm512_sub_pd(hi, lo);
        const __mmask8 wide = _mm512_cmp_pd_mask(width_lh, shortv, _CMP_GE_OQ);
        const __mmask8 nonempty = _mm512_cmp_pd_mask(hi, lo, _CMP_GT_OQ);
        _mm512_mask_storeu_pd(v + q, lanes, _mm512_maskz_mov_pd(static_cast<__mmask8>(inside & wide), val));
        const unsigned m = static_cast<unsigned>(inside & static_cast<__mmask8>(~wide) & nonempty);
        for (int b = 0; b < 8 && q + b < ni; ++b) shrt[q + b] = static_cast<unsigned char>((m >> b) & 1u);
    }
    return ni;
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
        const double nxd = std::floor((def.x1 - def.x0) / def.spacing * (1 + 1e-12)) + 1;
        const double nyd = std::floor((def.y1 - def.y0) / def.spacing * (1 + 1e-12)) + 1;
        require(nxd * nyd <= 1e8, "CoarseGrain grid of ", nxd, " x ", nyd, " points is too large (at most 1e8)");
        grid_ = {def.x0, def.y0, def.spacing, static_cast<int>(nxd), static_cast<int>(nyd)};
        kernel_ = {def.width, def.cut};
        const auto np = static_cast<Eigen::Index>(grid_.size());
        frame_.setZero(n_frame, np);
        stress_.setZero(n_stress, np);
        acc_.setZero(n_acc, np);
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
        legs_.clear();
        if (def_.contact_stress) {
            const auto view = sim.contacts();
            for (std::size_t k = 0; k < view.size(); ++k) append_legs(view[k], Sim::one_circle, legs_);
        }
        sample_frame(sim.circles(), legs_);
    }

    /// One frame from circles and stress legs directly (hand-built scenes).
    void sample_frame(const CircleView& c, std::span<const StressLeg> legs) {
        frame_.setZero();
        stress_.setZero();
        double dsum = 0;
        for (std::size_t k = 0; k < c.n; ++k) dsum += 2 * c.radius[k];
        const double d = c.n > 0 ? dsum / static_cast<double>(c.n) : 0.0;
        diameter_sum_ += dsum;
        diameter_count_ += static_cast<double>(c.n);
        add_circles(c);
        if (def_.contact_stress) add_legs(legs);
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
    // per-frame sums, one column each
    // per-frame sums of a point, interleaved: frame_(q, p), point p's sums contiguous
    enum FrameSum : int {
        f_phi, f_phi_x, f_phi_y,         // phi, grad phi
        f_px, f_py,                      // momentum (area-weighted velocity)
        f_px_x, f_px_y, f_py_x, f_py_y,  // grad p: d p_x / dx, d p_x / dy, ...
        f_om, f_om2,                     // sum A w W, sum A w^2 W
        f_vxx, f_vxy, f_vyy,             // sum A v v W
        n_frame = 16                     // (two unused: 16 doubles, two 512-bit vectors)
    };
    // contact stress, interleaved the same way: stress_(q, p)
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
        int i0, ni;             // first column, columns
        std::size_t ex;         // offset into ex_ (ni values each of ex, gx, qx)
        int j0;                 // first row
        std::size_t ey;         // offset into ey_ (one value per row from j0: exp(-dy^2/w^2))
    };
    struct LegItem {
        double ax, ay;          // start, in units of w
        double lx, ly, hx, hy;  // leg vector, its unit vector (units of w)
        double len;             // |l| / w
        double cxx, cxy, cyx, cyy;  // -f (x) l norm / len (point legs: / 1)
        bool point;
        double rq;              // exp(-2 (h hy / w)^2): the Gaussian recurrence's ratio along a row
        double inv_hy;          // 1 / hy (the strip of columns)
        double row_t, row_v;    // row-to-row ratios of the recurrences: exp(-2 e^2), exp(-2 e dp), e = -h hx / w
        int i0, ni;
        std::size_t ex;         // offset into ex_ (ni values: the columns' x - a_x, units of w)
    };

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

    /// Counting sort of items into the rows they reach: row_start_ (ny + 1), row_items_.
    template <class Range>
    void build_rows(std::size_t n, Range range_of) {
        build_lists(n, grid_.ny, range_of);
    }
    /// The same into `nrows` lists (rows or bands of rows).
    template <class Range>
    void build_lists(std::size_t n, int nrows, Range range_of) {
        row_start_.assign(static_cast<std::size_t>(nrows) + 1, 0);
        for (std::size_t k = 0; k < n; ++k) {
            const auto [j0, j1] = range_of(k);
            for (int j = j0; j <= j1; ++j) ++row_start_[static_cast<std::size_t>(j) + 1];
        }
        for (std::size_t j = 0; j < static_cast<std::size_t>(nrows); ++j) row_start_[j + 1] += row_start_[j];
        row_items_.resize(row_start_.back());
        fill_.assign(row_start_.begin(), row_start_.end() - 1);
        for (std::size_t k = 0; k < n; ++k) {
            const auto [j0, j1] = range_of(k);
            for (int j = j0; j <= j1; ++j) row_items_[fill_[static_cast<std::size_t>(j)]++] = static_cast<std::uint32_t>(k);
        }
    }

    void add_circles(const CircleView& c) {
        const double iw2 = 1.0 / (kernel_.w * kernel_.w), norm = kernel_.norm();
        const double gw = 2 * iw2 * kernel_.gradient_factor();  // grad W = -gw (r_p - c) W
        // phase 1: per circle (independent)
        circles_.clear();
        ex_.clear();
        ey_.clear();
        item_rows_.clear();
        const double step_ratio = std::exp(-2 * grid_.h * grid_.h * iw2);  // of the recurrences
        for (std::size_t k = 0; k < c.n; ++k) {
            CircleItem it{c.x[k], c.y[k], std::numbers::pi * c.radius[k] * c.radius[k] * norm, c.vx[k], c.vy[k],
                          c.omega[k], 0, 0, ex_.size(), 0, ey_.size()};
            columns_of(it.cx, it.cx, it.i0, it.ni);
            int j0, j1;
            rows_of(it.cy, it.cy, j0, j1);
            if (it.ni == 0 || j1 < j0) continue;
            it.j0 = j0;
            // exp(-dx^2/w^2) over the columns and exp(-dy^2/w^2) over the rows
            // by Gaussian recurrences (dx, dy step by h): two exp each
            {
                const double dx0 = grid_.x(it.i0) - it.cx;
                double e = std::exp(-dx0 * dx0 * iw2), r = std::exp(-(2 * dx0 * grid_.h + grid_.h * grid_.h) * iw2);
                for (int q = 0; q < it.ni; ++q, e *= r, r *= step_ratio) {
                    const double dx = grid_.x(it.i0 + q) - it.cx;
                    ex_.push_back(e);
                    ex_.push_back(-gw * dx);
                    ex_.push_back(dx * dx * iw2);
                }
                const double dy0 = grid_.y(j0) - it.cy;
                e = std::exp(-dy0 * dy0 * iw2);
                r = std::exp(-(2 * dy0 * grid_.h + grid_.h * grid_.h) * iw2);
                for (int j = j0; j <= j1; ++j, e *= r, r *= step_ratio) ey_.push_back(e);
            }
            circles_.push_back(it);
            item_rows_.emplace_back(j0, j1);
        }
        build_rows(circles_.size(), [&](std::size_t k) { return item_rows_[k]; });
        // phase 2: per grid row (each row written by one thread, in list order:
        // the same bits on any number of threads)
        const double c2 = kernel_.cut * kernel_.cut;
        double* F = frame_.data();
        grainflow::detail::parallel_ranges(static_cast<std::size_t>(grid_.ny), [&](std::size_t jlo, std::size_t jhi) {
        for (int j = static_cast<int>(jlo); j < static_cast<int>(jhi); ++j) {
            const double yj = grid_.y(j);
            const std::size_t row = static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_.nx);
            for (std::size_t e = row_start_[static_cast<std::size_t>(j)]; e < row_start_[static_cast<std::size_t>(j) + 1];
                 ++e) {
                const CircleItem& it = circles_[row_items_[e]];
                const double dy = yj - it.cy, qy = dy * dy * iw2;
                if (qy >= c2) continue;
                const double ey = ey_[it.ey + static_cast<std::size_t>(j - it.j0)] * it.wa, gy = -gw * dy;
                const double vx = it.vx, vy = it.vy, om = it.om;
                // a point's 16 sums: w * A + (w g_x) * B (g_x the column's gradient factor)
                alignas(64) const double A[n_frame] = {1, 0, gy, vx, vy, 0, vx * gy, 0, vy * gy, om, om * om,
                                                       vx * vx, vx * vy, vy * vy, 0, 0};
                alignas(64) const double B[n_frame] = {0, 1, 0, 0, 0, vx, 0, vy, 0, 0, 0, 0, 0, 0, 0, 0};
                const double* x = ex_.data() + it.ex;
                for (int q = 0; q < it.ni; ++q, x += 3) {
                    if (x[2] + qy >= c2) continue;
                    double* Fp = F + (row + static_cast<std::size_t>(it.i0 + q)) * n_frame;
                    const double w = x[0] * ey, wx = x[1] * w;
                    for (int k = 0; k < n_frame; ++k) Fp[k] += w * A[k] + wx * B[k];
                }
            }
        }
        }, rows_per_thread);
    }

    void add_legs(std::span<const StressLeg> legs) {
        const double iw = 1.0 / kernel_.w, norm = kernel_.norm(), c2 = kernel_.cut * kernel_.cut;
        legs_items_.clear();
        ex_.clear();
        item_rows_.clear();
        for (const StressLeg& g : legs) {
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
                const double dp = grid_.h * iw * it.hy;
                it.rq = std::exp(-2 * dp * dp);
                it.inv_hy = it.hy != 0 ? 1.0 / it.hy : 0.0;
                const double de = -grid_.h * iw * it.hx;
                it.row_t = std::exp(-2 * de * de);
                it.row_v = std::exp(-2 * de * dp);
            }
            const double xa = g.ax + (it.point ? 0.5 * g.lx : 0.0), ya = g.ay + (it.point ? 0.5 * g.ly : 0.0);
            const double xb = xa + (it.point ? 0.0 : g.lx), yb = ya + (it.point ? 0.0 : g.ly);
            columns_of(std::min(xa, xb), std::max(xa, xb), it.i0, it.ni);
            int j0, j1;
            rows_of(std::min(ya, yb), std::max(ya, yb), j0, j1);
            if (it.ni == 0 || j1 < j0) continue;
            it.ex = ex_.size();
            for (int q = 0; q < it.ni; ++q) {
                ex_.push_back(grid_.x(it.i0 + q) * iw - it.ax);
            }
            legs_items_.push_back(it);
            item_rows_.emplace_back(j0, j1);
        }
        // phase 2 by bands of 8 grid rows (each band written by one worker):
        // a leg's points over the band's rows are one stream of lanes
        constexpr int band = 8;
        const int nbands = (grid_.ny + band - 1) / band;
        build_lists(legs_items_.size(), nbands, [&](std::size_t k) {
            return std::pair<int, int>(item_rows_[k].first / band, item_rows_[k].second / band);
        });
        const double dcol = grid_.h * iw;  // a column's step in units of w
        const double inv_dcol = 1.0 / dcol, cut = kernel_.cut;
        constexpr double half_sqrt_pi = 0.88622692545275801365;
        const auto& erf = cg::detail::erf_table();
        std::size_t widest = 0;
        for (const LegItem& it : legs_items_) widest = std::max(widest, static_cast<std::size_t>(it.ni));
        const std::size_t lanes = widest * band;
        // the AVX-512 loop covers arguments |t| <= 3 (cut <= 3): the 16-interval table
        [[maybe_unused]] const bool vector_ok = kernel_.cut <= cg::detail::ErfTable16::x_max;
        double* S = stress_.data();
        // bands split between threads, each with its own lane scratch; a band's
        // points are written by one thread, in list order
        const auto nb = static_cast<std::size_t>(nbands);
        const int T = grainflow::detail::threads_for(nb, 1);
        if (lanes_.size() < static_cast<std::size_t>(T)) lanes_.resize(static_cast<std::size_t>(T));
        grainflow::detail::parallel_for_each_range(T, [&](int part) {
        Lanes& L = lanes_[static_cast<std::size_t>(part)];
        for (auto* b : {&L.v, &L.x, &L.uy, &L.g}) b->resize(lanes);
        L.p.resize(lanes);
        L.shrt.resize(lanes);
        unsigned char* shrt = L.shrt.data();
        const auto [blo, bhi] = grainflow::detail::split_range(nb, part, T);
        for (int bnd = static_cast<int>(blo); bnd < static_cast<int>(bhi); ++bnd) {
            for (std::size_t e = row_start_[static_cast<std::size_t>(bnd)];
                 e < row_start_[static_cast<std::size_t>(bnd) + 1]; ++e) {
                const std::uint32_t k = row_items_[e];
                const LegItem& it = legs_items_[k];
                const int j_lo = std::max(item_rows_[k].first, bnd * band);
                const int j_hi = std::min(item_rows_[k].second, bnd * band + band - 1);
                const double* x = ex_.data() + it.ex;
                if (it.point) {
                    for (int j = j_lo; j <= j_hi; ++j) {
                        const double uy = grid_.y(j) * iw - it.ay;
                        double* Sp = S + (static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_.nx) +
                                          static_cast<std::size_t>(it.i0)) * n_stress;
                        for (int q = 0; q < it.ni; ++q, Sp += n_stress) {
                            const double r2 = x[q] * x[q] + uy * uy;
                            if (r2 < c2) add_stress(Sp, it, std::exp(-r2));
                        }
                    }
                    continue;
                }
                // gather the leg's points in the band: per row, the columns
                // inside the strip |perp| < c around the leg's line (perp =
                // ux hy - uy hx is linear in ux; the rest are 0), with
                // exp(-perp^2) by Gaussian recurrences along the row and from
                // row to row, restarted with exp at the band's (or the leg's)
                // first row: a worker owning whole bands gets the same bits
                // whatever the split
                std::size_t n = 0;
                double G = 0, Sr = 0, R = 0;
                for (int j = j_lo; j <= j_hi; ++j) {
                    const double uy = grid_.y(j) * iw - it.ay;
                    if (j == j_lo) {
                        const double p0 = x[0] * it.hy - uy * it.hx, dp = dcol * it.hy, de = -dcol * it.hx;
                        G = std::exp(-p0 * p0);
                        Sr = std::exp(-(2 * p0 * de + de * de));
                        R = std::exp(-(2 * p0 * dp + dp * dp));
                    } else {
                        G *= Sr;
                        Sr *= it.row_t;
                        R *= it.row_v;
                    }
                    int q0 = 0, ni = it.ni;
                    if (std::fabs(it.hy) > 1e-12) {
                        const double a = (uy * it.hx - cut) * it.inv_hy, b = (uy * it.hx + cut) * it.inv_hy;
                        const double lo = std::min(a, b), hi = std::max(a, b);  // ux range
                        q0 = std::max(0, static_cast<int>(std::floor((lo - x[0]) * inv_dcol)));
                        ni = std::min(it.ni, static_cast<int>(std::ceil((hi - x[0]) * inv_dcol)) + 1);
                        if (ni <= q0) continue;
                    } else if (std::fabs(uy * it.hx) >= cut) {
                        continue;
                    }
                    const std::size_t row = static_cast<std::size_t>(j) * static_cast<std::size_t>(grid_.nx) +
                                            static_cast<std::size_t>(it.i0);
                    double g = G, r = R;
                    const double rq = it.rq;
                    for (int q = 0; q < ni; ++q, g *= r, r *= rq) {
                        if (q < q0) continue;
                        L.x[n] = x[q];
                        L.uy[n] = uy;
                        L.g[n] = g;
                        L.p[n] = row + static_cast<std::size_t>(q);
                        ++n;
                    }
                }
                if (n == 0) continue;
                // the values, branch-free: cg::clip_leg and cg::cut_interval's
                // erf form, written out; 0 outside the cut
                const double hx = it.hx, hy = it.hy, len = it.len;
                const double *lx = L.x.data(), *luy = L.uy.data(), *gq = L.g.data();
                double* v = L.v.data();
                const int nl = static_cast<int>(n);
                int q_done = 0;
#if GRAINFLOW_CG_AVX512
                if (vector_ok) q_done = detail::leg_row_avx512(nl, lx, luy, gq, hx, hy, len, c2, v, shrt);
#endif
                for (int q = q_done; q < nl; ++q) {
                    const double ux = lx[q], uy = luy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const double par = ux * hx + uy * hy;
                    const double half = std::sqrt(std::max(c2 - d2, 0.0));
                    const double lo = std::max(-par, -half), hi = std::min(len - par, half);
                    const double val = half_sqrt_pi * gq[q] * (cg::erf_from(erf, hi) - cg::erf_from(erf, lo));
                    const bool inside = d2 < c2, wide = hi - lo >= cg::short_interval;
                    v[q] = (inside & wide) ? val : 0.0;
                    shrt[q] = static_cast<unsigned char>(inside & !wide & (hi > lo));
                }
                // short intervals (a leg grazing the cut circle): the Gauss rule
                for (int q = 0; q < nl; ++q) {
                    if (!shrt[q]) continue;
                    const double ux = lx[q], uy = luy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const cg::Clipped cl = cg::clip_leg(d2, ux * hx + uy * hy, len, c2);
                    v[q] = cl.len > 0 ? cg::cut_interval(cl.t_lo, cl.len, gq[q]) : 0.0;
                }
                // branch-free: points outside add 0
                const double cxx = it.cxx, cxy = it.cxy, cyx = it.cyx, cyy = it.cyy;
                for (std::size_t q = 0; q < n; ++q) {
                    double* Sp = S + L.p[q] * n_stress;
                    const double val = v[q];
                    Sp[s_xx] += cxx * val;
                    Sp[s_xy] += cxy * val;
                    Sp[s_yx] += cyx * val;
                    Sp[s_yy] += cyy * val;
                }
            }
        }
        });
    }

    static void add_stress(double* Sp, const LegItem& it, double v) {
        Sp[s_xx] += it.cxx * v;
        Sp[s_xy] += it.cxy * v;
        Sp[s_yx] += it.cyx * v;
        Sp[s_yy] += it.cyy * v;
    }

    static double shear_of(const Eigen::Matrix2d& s) {
        const double a = 0.5 * (s(0, 0) - s(1, 1)), b = 0.5 * (s(0, 1) + s(1, 0));
        return std::sqrt(a * a + b * b);
    }

    void end_frame(double d) {
        const auto np = static_cast<std::size_t>(frame_.cols());
        const auto F = [&](int q, Eigen::Index p) { return frame_(q, p); };
        // per point (each point's accumulators written by one thread)
        grainflow::detail::parallel_ranges(np, [&](std::size_t plo, std::size_t phi_) {
        for (auto p = static_cast<Eigen::Index>(plo); p < static_cast<Eigen::Index>(phi_); ++p) {
            const double phi = F(f_phi, p);
            Eigen::Matrix2d s;
            s << stress_(s_xx, p), stress_(s_xy, p), stress_(s_yx, p), stress_(s_yy, p);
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
    cg::Kernel kernel_;
    Eigen::ArrayXXd frame_;   ///< (n_frame, points): this frame's sums over circles
    Eigen::ArrayXXd stress_;  ///< (n_stress, points): this frame's contact stress
    Eigen::ArrayXXd acc_;    ///< (n_acc, points): sums over frames
    std::size_t frames_ = 0;
    double diameter_sum_ = 0, diameter_count_ = 0;
    // per-frame scratch (kept for its capacity)
    std::vector<StressLeg> legs_;
    std::vector<CircleItem> circles_;
    std::vector<LegItem> legs_items_;
    std::vector<double> ex_, ey_;
    std::vector<std::pair<int, int>> item_rows_;
    std::vector<std::size_t> row_start_, fill_;
    std::vector<std::uint32_t> row_items_;
    /// A thread's scratch of add_legs: a leg's points in a band (values, x,
    /// y, kernel factor, grid point) and their short intervals.
    struct Lanes {
        std::vector<double> v, x, uy, g;
        std::vector<std::size_t> p;
        std::vector<unsigned char> shrt;
    };
    std::vector<Lanes> lanes_;  // one per thread
    /// Grid rows a thread gets at least in add_circles (a row holds ~100 points).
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
