#pragma once
// contact::Hertz: the normal part of contact::HertzHistory alone, frictionless
// and with no tangential history (history_size = 0), for scenes that do not
// need friction (issue 16, "skip what a scene does not need").
//
//   F_n = sqrt(R_eff delta) (k_n delta - m_eff gamma_n v_n),  F_t = 0
//
// the same normal force as HertzHistory term by term (LAMMPS gran/hertz/history
// with dampflag 1 and xmu = 0, kt = 0, gammat = 0), so the two laws give the
// same normal force on the same kinematics. With history_size = 0 the
// contact lists hold no history columns (`std::array<std::vector<double>, 0>`
// in neighbor::ContactList): nothing is stored, carried over at a rebuild or
// checkpointed per contact. No tangential force means no torque: the spins of
// the bodies never change.
#include <array>
#include <cmath>
#include <string_view>
#include <utility>

#include "../error.hpp"
#include "contact.hpp"

namespace grainflow::contact {

/// Parameters of the frictionless Hertz law (the study's Table 1 values as defaults).
struct HertzParams {
    double k_n = 2.0e6;          ///< normal stiffness [rho g d per sqrt(d)]
    double gamma_n = 1000.0;     ///< normal damping [1/sqrt(d/g)]
    bool limit_damping = false;  ///< clamp the normal force at 0 (LAMMPS limit_damping)

    void validate(std::string_view law) const {
        require_positive(detail::cat(law, " k_n"), k_n);
        require_non_negative(detail::cat(law, " gamma_n"), gamma_n);
    }
    /// The parameters by name: a checkpoint records them and load() checks them.
    std::array<std::pair<std::string_view, double>, 3> named() const {
        return {{{"k_n", k_n}, {"gamma_n", gamma_n}, {"limit_damping", limit_damping ? 1.0 : 0.0}}};
    }
};

/// Frictionless Hertz normal force, no history.
struct Hertz {
    static constexpr std::string_view name = "hertz";
    static constexpr int history_size = 0;
    HertzParams params{};

    void validate() const { params.validate(name); }
    auto parameters() const { return params.named(); }

    /// Normal force only (HertzHistory's normal part, the same expression).
    Force force(const Kinematics& k, double /*dt*/, std::array<double, 0>& /*history*/) const {
        const double h = std::sqrt(k.r_eff * k.overlap);  // LAMMPS polyhertz
        double fn = h * (params.k_n * k.overlap - k.m_eff * params.gamma_n * k.vn);
        if (params.limit_damping) fn = fn < 0.0 ? 0.0 : fn;
        Force f;
        f.fn = fn;
        return f;
    }

    /// Elastic energy of the normal spring at overlap delta: (2/5) K_n sqrt(R) delta^(5/2).
    double normal_energy(double overlap, double r_eff) const {
        return 0.4 * params.k_n * std::sqrt(r_eff) * overlap * overlap * std::sqrt(overlap);
    }

    /// Head-on contact duration with damping neglected:
    /// t_c = 3.218 (m_eff / (K_n sqrt(R_eff)))^(2/5) v^(-1/5) (as HertzHistory).
    double contact_time(double m_eff, double r_eff, double impact_speed) const {
        return 3.21810 * std::pow(m_eff / (params.k_n * std::sqrt(r_eff)), 0.4) * std::pow(impact_speed, -0.2);
    }
};

static_assert(check_contact_law<Hertz>());

}  // namespace grainflow::contact
