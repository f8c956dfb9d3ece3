#pragma once
// cg::FrameAccumulator: the coarse-graining's time sums and their checkpoint
// I/O (docs/physics.md, "Coarse-graining"). At the end of each frame, per
// grid point, from the frame's planes (cg_frame.hpp):
//   v = p / phi,  Omega = sum A w W / phi,  Omega_fl = sum A w^2 W / phi - Omega^2,
//   T_g = (sum A |v_a|^2 W / phi - |v|^2) / 2,
//   sigma_k = -(sum A v_a (x) v_a W - phi v (x) v)      (kinetic stress),
//   grad v = (grad p - v (x) grad phi) / phi,  (grad v)_ab = d v_a / d x_b,
//   P = -tr(sigma)/2, |tau| (shear_of), gamma_dot (shear_rate_of),
// added to one column of n_acc sums per point: phi, sigma, P and |tau| every
// frame; the ratios where the frame's phi >= phi_min; mu = |tau|/P and
// I = gamma_dot d / sqrt(P) where also P > 0 (with the contact stress).
#include <Eigen/Core>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "../error.hpp"
#include "../parallel.hpp"
#include "../state.hpp"
#include "cg_def.hpp"
#include "cg_frame.hpp"
#include "cg_grid.hpp"

namespace grainflow::observe::cg {

// time accumulators, one row each (a point's sums are one column, contiguous)
enum Acc : int {
    a_phi, a_sxx, a_sxy, a_syx, a_syy, a_p, a_tau,  // every frame
    a_valid, a_vx, a_vy, a_speed, a_om, a_omfl, a_tg, a_kxx, a_kxy, a_kyy, a_gxx, a_gxy, a_gyx, a_gyy,
    a_shear_frames,
    a_mu_valid, a_mu, a_i,  // frames with phi >= phi_min and P > 0
    n_acc
};

/// |tau| = sqrt(((s_xx - s_yy)/2)^2 + s_xy^2) with s_xy the symmetric part (s_xy + s_yx)/2.
inline double shear_of(const Eigen::Matrix2d& s) {
    const double a = 0.5 * (s(0, 0) - s(1, 1)), b = 0.5 * (s(0, 1) + s(1, 0));
    return std::sqrt(a * a + b * b);
}

/// gamma_dot = 2 sqrt(((D_xx - D_yy)/2)^2 + D_xy^2), D = sym(grad v): twice
/// the largest shear strain rate, = gamma for v_x = gamma y.
inline double shear_rate_of(const Eigen::Matrix2d& grad) {
    const Eigen::Matrix2d D = 0.5 * (grad + grad.transpose());
    const double a = 0.5 * (D(0, 0) - D(1, 1)), b = D(0, 1);
    return 2 * std::sqrt(a * a + b * b);
}

class FrameAccumulator {
public:
    FrameAccumulator() = default;
    /// Zero sums for a grid of `points` points.
    explicit FrameAccumulator(std::size_t points) { sums_.setZero(n_acc, static_cast<Eigen::Index>(points)); }

    /// A frame's circles into the mean diameter's sums; returns the frame's
    /// mean circle diameter.
    double add_diameters(const CircleView& c) {
        double dsum = 0;
        for (std::size_t k = 0; k < c.n; ++k) dsum += 2 * c.radius[k];
        diameter_sum_ += dsum;
        diameter_count_ += static_cast<double>(c.n);
        return c.n > 0 ? dsum / static_cast<double>(c.n) : 0.0;
    }

    /// Ends a frame: every point's ratios, gradients and tensors from the
    /// frame's planes, added to its sums (see the file comment); d: the
    /// frame's mean circle diameter (the d of I).
    void add_frame(const FramePlanes& planes, const GridLayout& layout, const CoarseGrainDef& def, double d) {
        const auto np = static_cast<std::size_t>(sums_.cols());
        const int nx = layout.grid().nx;
        const std::size_t row_stride = layout.row_stride();
        // per point (each point's accumulators written by one thread)
        grainflow::detail::parallel_ranges(np, [&](std::size_t p_lo, std::size_t p_hi) {
        for (auto p = static_cast<Eigen::Index>(p_lo); p < static_cast<Eigen::Index>(p_hi); ++p) {
            // the point's place in the padded planes
            const auto padded = static_cast<Eigen::Index>(static_cast<std::size_t>(p / nx) * row_stride +
                                                          static_cast<std::size_t>(p % nx));
            const auto frame_sum = [&](int q) { return planes.circles(padded, q); };
            const double phi = frame_sum(f_phi);
            Eigen::Matrix2d stress;
            stress << planes.stress(padded, s_xx), planes.stress(padded, s_xy), planes.stress(padded, s_yx),
                planes.stress(padded, s_yy);
            const double pressure = -0.5 * stress.trace(), tau = shear_of(stress);
            auto point_sums = sums_.col(p);  // this point's accumulators, contiguous
            point_sums(a_phi) += phi;
            point_sums(a_sxx) += stress(0, 0);
            point_sums(a_sxy) += stress(0, 1);
            point_sums(a_syx) += stress(1, 0);
            point_sums(a_syy) += stress(1, 1);
            point_sums(a_p) += pressure;
            point_sums(a_tau) += tau;
            if (!(phi >= def.phi_min) || phi <= 0) continue;
            const double inv = 1.0 / phi;
            const Eigen::Vector2d v(frame_sum(f_px) * inv, frame_sum(f_py) * inv);
            const Eigen::Vector2d gphi(frame_sum(f_phi_x), frame_sum(f_phi_y));
            Eigen::Matrix2d gp, svv;
            gp << frame_sum(f_px_x), frame_sum(f_px_y), frame_sum(f_py_x), frame_sum(f_py_y);
            svv << frame_sum(f_vxx), frame_sum(f_vxy), frame_sum(f_vxy), frame_sum(f_vyy);
            const Eigen::Matrix2d grad = (gp - v * gphi.transpose()) * inv;  // (grad v)_ab = d v_a / d x_b
            const Eigen::Matrix2d kin = -(svv - phi * v * v.transpose());
            const double om = frame_sum(f_om) * inv;
            point_sums(a_valid) += 1;
            point_sums(a_vx) += v.x();
            point_sums(a_vy) += v.y();
            point_sums(a_speed) += v.norm();
            point_sums(a_om) += om;
            point_sums(a_omfl) += std::max(0.0, frame_sum(f_om2) * inv - om * om);
            point_sums(a_tg) += std::max(0.0, 0.5 * (svv.trace() * inv - v.squaredNorm()));
            point_sums(a_kxx) += kin(0, 0);
            point_sums(a_kxy) += kin(0, 1);
            point_sums(a_kyy) += kin(1, 1);
            point_sums(a_gxx) += grad(0, 0);
            point_sums(a_gxy) += grad(0, 1);
            point_sums(a_gyx) += grad(1, 0);
            point_sums(a_gyy) += grad(1, 1);
            const double shear = shear_rate_of(grad);
            point_sums(a_shear_frames) += shear;
            if (def.contact_stress && pressure > 0) {
                point_sums(a_mu_valid) += 1;
                point_sums(a_mu) += tau / pressure;
                point_sums(a_i) += shear * d / std::sqrt(pressure);
            }
        }
        });
        ++frames_;
    }

    /// (n_acc, points): the sums over frames, one column per point.
    const Eigen::ArrayXXd& sums() const { return sums_; }
    std::size_t frames() const { return frames_; }
    /// Mean circle diameter over the frames' circles [d] (the d of I).
    double mean_diameter() const { return diameter_count_ > 0 ? diameter_sum_ / diameter_count_ : 0.0; }

    /// The accumulated sums (frames, the time sums of every point, the
    /// diameter sums), for a checkpoint (io/state_stream.hpp): restore_state on
    /// an accumulator of the same grid continues them bit for bit. The per-frame
    /// sums are not saved (a frame starts from zero).
    template <class Writer>
    void save_state(Writer& w) const {
        w.put(static_cast<std::uint64_t>(frames_));
        w.put(diameter_sum_);
        w.put(diameter_count_);
        w.put(static_cast<std::uint64_t>(sums_.rows()));
        w.put(static_cast<std::uint64_t>(sums_.cols()));
        w.put_vec(std::vector<double>(sums_.data(), sums_.data() + sums_.size()));
    }
    template <class Reader>
    void restore_state(Reader& r) {
        std::uint64_t frames = 0, rows = 0, cols = 0;
        r.get(frames);
        r.get(diameter_sum_);
        r.get(diameter_count_);
        r.get(rows);
        r.get(cols);
        require(rows == static_cast<std::uint64_t>(sums_.rows()) && cols == static_cast<std::uint64_t>(sums_.cols()),
                "checkpoint '", r.path, "': CoarseGrain state of ", rows, " x ", cols, " sums, this grid has ",
                sums_.rows(), " x ", sums_.cols());
        std::vector<double> v;
        r.get_vec(v);
        require(v.size() == static_cast<std::size_t>(sums_.size()), "checkpoint '", r.path,
                "': CoarseGrain state is inconsistent");
        std::copy(v.begin(), v.end(), sums_.data());
        frames_ = static_cast<std::size_t>(frames);
    }

    /// Forgets every frame.
    void clear() {
        sums_.setZero();
        frames_ = 0;
        diameter_sum_ = diameter_count_ = 0;
    }

private:
    Eigen::ArrayXXd sums_;  ///< (n_acc, points): sums over frames
    std::size_t frames_ = 0;
    double diameter_sum_ = 0, diameter_count_ = 0;
};

}  // namespace grainflow::observe::cg
