#pragma once
// contact::HertzHistory and contact::HookeHistory: LAMMPS `pair gran/hertz/history`
// and `pair gran/hooke/history` with dampflag 1 (and `fix wall/gran` for walls),
// docs/physics.md, "Contact law".
//
// Modelling note: HertzHistory applies the 3D sphere-sphere Hertz scaling
// F ~ sqrt(R_eff delta) delta to discs ("sphere slice"), as the study and LAMMPS
// do; it is not the 2D cylinder contact law (which has a logarithmic correction).
//
// History: two doubles per contact, the tangential *displacement* xi (the
// "shear history" of LAMMPS, a length, not a force), kept on the current tangent
// line. The force is F_t = -h (K_t xi + m_eff gamma_t v_t), h = sqrt(R_eff delta)
// for Hertz and h = 1 for Hooke.
//
// Kept LAMMPS quirks, on purpose, so that the two codes agree step for step:
//  * the Coulomb test uses |xi| measured after the increment and before the
//    projection onto the tangent line (LAMMPS' shrmag);
//  * the normal force is not clamped at zero unless limit_damping is set, so it
//    can turn slightly attractive as the circles separate;
//  * a contact's tangential damping acts even when the spring is at the Coulomb limit.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>
#include <utility>

#include "../error.hpp"
#include "contact.hpp"

namespace grainflow::contact {

/// Parameters, the study's Table 1 as defaults (reduced units: d, g, rho).
struct HistoryParams {
    double k_n = 2.0e6;          ///< normal stiffness [rho g d] (Hertz: per sqrt(d))
    double k_t = 2.45e6;         ///< tangential stiffness, same units as k_n
    double gamma_n = 1000.0;     ///< normal damping [1/sqrt(d/g)]
    double gamma_t = 1000.0;     ///< tangential damping [1/sqrt(d/g)]
    double mu = 0.5;             ///< Coulomb friction coefficient, particle-particle and particle-wall
    bool limit_damping = false;  ///< clamp the normal force at 0 (LAMMPS limit_damping)

    void validate(std::string_view law) const {
        auto q = [&](const char* what) { return detail::cat(law, ' ', what); };
        require_positive(q("k_n"), k_n);
        require_non_negative(q("k_t"), k_t);
        require_non_negative(q("gamma_n"), gamma_n);
        require_non_negative(q("gamma_t"), gamma_t);
        require_non_negative(q("mu"), mu);
    }

    /// The parameters by name: a checkpoint records them and load() checks them.
    std::array<std::pair<std::string_view, double>, 6> named() const {
        return {{{"k_n", k_n},
                 {"k_t", k_t},
                 {"gamma_n", gamma_n},
                 {"gamma_t", gamma_t},
                 {"mu", mu},
                 {"limit_damping", limit_damping ? 1.0 : 0.0}}};
    }
};

namespace detail {
/// The shared normal + tangential-history computation; `h` is the contact-area
/// factor (sqrt(R_eff delta) for Hertz, 1 for Hooke). Branch-free (selects only)
/// so that the pair loop vectorises.
inline Force history_force(const HistoryParams& p, const Kinematics& k, double h, double dt,
                           std::array<double, 2>& xi) {
    Force f;
    // normal: elastic + viscous (dampflag 1: damping proportional to m_eff)
    double fn = h * (p.k_n * k.overlap - k.m_eff * p.gamma_n * k.vn);
    if (p.limit_damping) fn = fn < 0.0 ? 0.0 : fn;
    f.fn = fn;

    // 1. accumulate the tangential displacement
    double sx = xi[0] + k.vtx * dt;
    double sy = xi[1] + k.vty * dt;
    const double shear_norm2 = sx * sx + sy * sy;  // before the projection (LAMMPS shrmag)
    // 2. rotate onto the current tangent line
    const double sn = sx * k.nx + sy * k.ny;
    sx -= sn * k.nx;
    sy -= sn * k.ny;
    // 3. spring + dashpot
    const double damp_x = k.m_eff * p.gamma_t * k.vtx;
    const double damp_y = k.m_eff * p.gamma_t * k.vty;
    double ftx = -h * (p.k_t * sx + damp_x);
    double fty = -h * (p.k_t * sy + damp_y);
    // 4. Coulomb cap: rescale the force, and the spring so that it gives that force.
    //    Every operation is done for every contact and only the results are
    //    selected (an operation that may trap, done under a select, is one GCC
    //    will not if-convert without -fno-trapping-math, and the loop would not
    //    vectorise for AVX2 or NEON). scale = fc / ft where the contact slides
    //    (ft > fc >= 0: ft itself is the denominator, every positive double
    //    being >= the least one), 1 where it sticks.
    const double ft = std::sqrt(ftx * ftx + fty * fty);
    const double fc = p.mu * std::fabs(fn);
    const bool slide = ft > fc;
    const double scale = select_bits(slide, fc / std::max(ft, std::numeric_limits<double>::denorm_min()), 1.0);
    const bool has_spring = shear_norm2 != 0.0;
    // 1 / k_t, or 0 without a tangential spring (k_t = 0: 0 / the least double)
    const double inv_kt = (p.k_t > 0.0 ? 1.0 : 0.0) / std::max(p.k_t, std::numeric_limits<double>::denorm_min());
    const double slid_x = scale * (sx + damp_x * inv_kt) - damp_x * inv_kt;
    const double slid_y = scale * (sy + damp_y * inv_kt) - damp_y * inv_kt;
    const bool rescale = slide & has_spring;  // (& not &&: no branch)
    sx = select_bits(rescale, slid_x, sx);
    sy = select_bits(rescale, slid_y, sy);
    // sliding with no spring (LAMMPS: shrmag 0) F_t is 0 (a zero of F_t's sign)
    const double fscale = select_bits(slide & !has_spring, 0.0, scale);
    ftx *= fscale;
    fty *= fscale;
    xi[0] = sx;
    xi[1] = sy;
    f.ftx = ftx;
    f.fty = fty;
    return f;
}
}  // namespace detail

/// Hertz normal force with tangential history (LAMMPS gran/hertz/history, dampflag 1).
struct HertzHistory {
    static constexpr std::string_view name = "hertz_history";
    static constexpr int history_size = 2;
    HistoryParams params{};

    void validate() const { params.validate(name); }
    auto parameters() const { return params.named(); }

    Force force(const Kinematics& k, double dt, std::array<double, 2>& xi) const {
        const double h = std::sqrt(k.r_eff * k.overlap);  // LAMMPS polyhertz
        return detail::history_force(params, k, h, dt, xi);
    }

    /// Elastic energy of the normal spring at overlap delta: (2/5) K_n sqrt(R) delta^(5/2).
    double normal_energy(double overlap, double r_eff) const {
        return 0.4 * params.k_n * std::sqrt(r_eff) * overlap * overlap * std::sqrt(overlap);
    }

    /// Energy of the tangential spring at overlap delta: (1/2) K_t h |xi|^2, h =
    /// sqrt(R delta) (the spring's stiffness at this overlap; h changes with
    /// delta, so this is the stored energy of the moment, not a potential).
    double tangential_energy(double overlap, double r_eff, const std::array<double, 2>& xi) const {
        return 0.5 * params.k_t * std::sqrt(r_eff * overlap) * (xi[0] * xi[0] + xi[1] * xi[1]);
    }

    /// Head-on contact duration with damping neglected:
    /// t_c = 3.218 (m_eff / (K_n sqrt(R_eff)))^(2/5) v^(-1/5).
    double contact_time(double m_eff, double r_eff, double impact_speed) const {
        return 3.21810 * std::pow(m_eff / (params.k_n * std::sqrt(r_eff)), 0.4) * std::pow(impact_speed, -0.2);
    }
};

/// Linear (Hookean) normal force with tangential history (LAMMPS gran/hooke/history).
struct HookeHistory {
    static constexpr std::string_view name = "hooke_history";
    static constexpr int history_size = 2;
    HistoryParams params{};

    void validate() const { params.validate(name); }
    auto parameters() const { return params.named(); }

    Force force(const Kinematics& k, double dt, std::array<double, 2>& xi) const {
        return detail::history_force(params, k, 1.0, dt, xi);
    }

    double normal_energy(double overlap, double /*r_eff*/) const { return 0.5 * params.k_n * overlap * overlap; }
    /// Energy of the tangential spring: (1/2) K_t |xi|^2.
    double tangential_energy(double /*overlap*/, double /*r_eff*/, const std::array<double, 2>& xi) const {
        return 0.5 * params.k_t * (xi[0] * xi[0] + xi[1] * xi[1]);
    }

    /// Damped linear oscillator half period, independent of the impact speed:
    /// pi / sqrt(K_n/m_eff - (gamma_n/2)^2) (the undamped one if overdamped).
    double contact_time(double m_eff, double /*r_eff*/, double /*impact_speed*/) const {
        const double w0sq = params.k_n / m_eff;
        const double wsq = w0sq - 0.25 * params.gamma_n * params.gamma_n;
        return std::numbers::pi / std::sqrt(wsq > 0.0 ? wsq : w0sq);
    }
};

static_assert(check_contact_law<HertzHistory>());
static_assert(check_contact_law<HookeHistory>());

}  // namespace grainflow::contact
