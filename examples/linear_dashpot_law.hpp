#pragma once
// A contact law written outside the library, as a user would: a linear
// spring-dashpot normal force (Cundall and Strack's linear model) with no
// friction and no history.
//
//   F_n = k_n delta - m_eff gamma_n v_n     (v_n < 0 approaching), F_t = 0
//
// A law is a struct with a name, a history size, force(), validate() and
// contact_time() (grainflow/contact/contact.hpp, `check_contact_law` says what
// is missing in plain words). Optional members: parameters() (named values that
// a checkpoint records and load() checks), normal_energy() (the guard's energy
// check counts it). The same force() serves circle pairs and circle-wall
// contacts; it is called for every listed candidate, with overlap 0 when the
// two do not touch, and its result is masked there.
//
// Its exact solution makes it a good first law to test a policy against
// (tests/user_law/linear_dashpot.cpp): the overlap obeys
// m_eff delta'' + m_eff gamma_n delta' + k_n delta = 0, so a head-on collision
// lasts t_c = pi / (omega0 sqrt(1 - zeta^2)) and ends with the normal speed
// scaled by e = exp(-pi zeta / sqrt(1 - zeta^2)), where omega0 = sqrt(k_n / m_eff)
// and zeta = gamma_n / (2 omega0).
#include <array>
#include <cmath>
#include <numbers>
#include <string_view>
#include <utility>

#include <grainflow/contact/contact.hpp>
#include <grainflow/error.hpp>

namespace user {
namespace gf = grainflow;

struct LinearDashpot {
    static constexpr std::string_view name = "user::linear_dashpot";
    static constexpr int history_size = 0;
    double k_n = 2.0e5;      ///< spring [M g / d per d] (a force per unit overlap)
    double gamma_n = 100.0;  ///< damping rate [1/sqrt(d/g)]

    void validate() const {
        gf::require_positive("linear_dashpot k_n", k_n);
        gf::require_non_negative("linear_dashpot gamma_n", gamma_n);
    }
    std::array<std::pair<std::string_view, double>, 2> parameters() const {
        return {{{"k_n", k_n}, {"gamma_n", gamma_n}}};
    }
    gf::contact::Force force(const gf::contact::Kinematics& k, double /*dt*/, std::array<double, 0>& /*h*/) const {
        gf::contact::Force f;
        f.fn = k_n * k.overlap - k.m_eff * gamma_n * k.vn;
        return f;
    }
    /// The spring's energy at overlap delta: k_n delta^2 / 2.
    double normal_energy(double overlap, double /*r_eff*/) const { return 0.5 * k_n * overlap * overlap; }
    /// The exact duration of a head-on contact (independent of the speed).
    double contact_time(double m_eff, double /*r_eff*/, double /*impact_speed*/) const {
        const double w0 = std::sqrt(k_n / m_eff), zeta = gamma_n / (2 * w0);
        return zeta < 1 ? std::numbers::pi / (w0 * std::sqrt(1 - zeta * zeta)) : std::numbers::pi / w0;
    }
    /// The exact coefficient of restitution of a head-on contact of reduced mass m_eff.
    double restitution(double m_eff) const {
        const double w0 = std::sqrt(k_n / m_eff), zeta = gamma_n / (2 * w0);
        return std::exp(-std::numbers::pi * zeta / std::sqrt(1 - zeta * zeta));
    }
};
static_assert(gf::contact::check_contact_law<LinearDashpot>());

}  // namespace user
