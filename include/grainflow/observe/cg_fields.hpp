#pragma once
// The coarse-graining's averaged fields (docs/physics.md, "Coarse-graining"):
// cg::fields_of, the time averages of a FrameAccumulator's sums as a
// FieldSet (phi, sigma, P and |tau| over all frames; the ratios over the
// frames where the point's phi >= phi_min; mu_frames and I_frames over those
// where also P > 0; from the averaged fields mu = |tau(<sigma>)| / <P>,
// shear_rate from <grad v>, inertial_number from it and <P>; points with no
// valid frame hold 0), and cg::mu_of_i, the mu(I) table binned in log10 I.
#include <Eigen/Core>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "cg_accumulator.hpp"
#include "cg_def.hpp"
#include "field_set.hpp"

namespace grainflow::observe {

/// One bin of the mu(I) table.
struct MuIBin {
    double log10_i_lo = 0, log10_i_hi = 0;
    std::size_t points = 0;  ///< grid points in the bin
    double i_mean = 0;       ///< mean I of those points
    double mu_mean = 0, mu_std = 0;
};

namespace cg {

/// The time-averaged fields of `accumulator`'s sums on `grid` (see the file
/// comment for which average each is); the stress, P, |tau|, mu and I fields
/// only with the contact stress.
inline FieldSet fields_of(const FrameAccumulator& accumulator, const Grid& grid, bool contact_stress) {
    FieldSet fs;
    fs.grid = grid;
    fs.frames = accumulator.frames();
    const int nx = grid.nx, ny = grid.ny;
    const Eigen::ArrayXXd& acc = accumulator.sums();
    const Eigen::Index np = acc.cols();
    auto series = [&](int q) -> Eigen::ArrayXd { return acc.row(q).transpose(); };
    auto grid_of = [&](const Eigen::ArrayXd& col) {
        return Eigen::ArrayXXd(Eigen::Map<const Eigen::ArrayXXd>(col.data(), nx, ny));
    };
    const double nf = accumulator.frames() > 0 ? static_cast<double>(accumulator.frames()) : 1.0;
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
    const double d = accumulator.mean_diameter();
    for (Eigen::Index p = 0; p < np; ++p) {
        Eigen::Matrix2d grad = Eigen::Matrix2d::Zero();
        if (valid(p) > 0) grad << acc(a_gxx, p), acc(a_gxy, p), acc(a_gyx, p), acc(a_gyy, p);
        grad /= std::max(valid(p), 1.0);
        shear(p) = shear_rate_of(grad);
        Eigen::Matrix2d stress;
        stress << acc(a_sxx, p), acc(a_sxy, p), acc(a_syx, p), acc(a_syy, p);
        stress /= nf;
        const double pressure = -0.5 * stress.trace();
        mu(p) = pressure > 0 ? shear_of(stress) / pressure : 0.0;
        inertial(p) = pressure > 0 ? shear(p) * d / std::sqrt(pressure) : 0.0;
    }
    add("shear_rate", "1/sqrt(d/g)", {grid_of(shear)});
    add("shear_rate_frames", "1/sqrt(d/g)", {over(a_shear_frames, valid)});
    if (contact_stress) {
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

/// mu against I from the averaged fields fs (fields_of), binned in log10 I:
/// points with <phi> >= flow_phi_min, shear_rate > flow_shear_min, <P> > 0.
inline std::vector<MuIBin> mu_of_i(const FieldSet& fs, const CoarseGrainDef& def) {
    const Eigen::ArrayXXd &phi = fs("phi"), &shear = fs("shear_rate"), &pressure = fs("pressure"),
                          &mu = fs("mu"), &inertial = fs("inertial_number");
    const int nb = def.i_bins;
    const double lo = def.log10_i_min, width = (def.log10_i_max - def.log10_i_min) / nb;
    std::vector<MuIBin> bins(static_cast<std::size_t>(nb));
    std::vector<double> s_mu(bins.size(), 0.0), s_mu2(bins.size(), 0.0), s_i(bins.size(), 0.0);
    for (std::size_t b = 0; b < bins.size(); ++b) {
        bins[b].log10_i_lo = lo + width * static_cast<double>(b);
        bins[b].log10_i_hi = lo + width * static_cast<double>(b + 1);
    }
    for (Eigen::Index p = 0; p < phi.size(); ++p) {
        if (!(phi(p) >= def.flow_phi_min && shear(p) > def.flow_shear_min && pressure(p) > 0 && inertial(p) > 0))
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

}  // namespace cg
}  // namespace grainflow::observe
