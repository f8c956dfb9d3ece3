#pragma once
// The contact-law concept, the kinematics every law receives, and the contact
// time estimates used by the time-step check.
//
// One kernel for everything: circle-circle pairs, circle-wall contacts and any
// diagnostic call go through the same `law.force(kinematics, dt, history)`, so
// no second copy of a force can drift from the first (docs/pitfalls.md: LAMMPS PR #5007).
#include <array>
#include <cmath>
#include <concepts>
#include <string_view>

#include "../select_bits.hpp"

namespace grainflow::contact {

/// What a law sees of one contact. `n` points from the partner to this circle;
/// velocities are this circle's contact point relative to the partner's
/// (docs/physics.md, "Contact law"): v_rel = v_a - v_b - (R_a w_i + R_b w_j) perp(n).
struct Kinematics {
    double nx = 0, ny = 0;    ///< unit normal, partner -> this circle
    double overlap = 0;       ///< delta = R_a + R_b - |r| > 0 in contact [d]
    double r_eff = 0;         ///< R_a R_b / (R_a + R_b); a wall: R_a [d]
    double m_eff = 0;         ///< M_i M_j / (M_i + M_j) of the bodies; a wall: M_i
    double vn = 0;            ///< v_rel . n (< 0 approaching) [sqrt(g d)]
    double vtx = 0, vty = 0;  ///< v_rel - vn n
};

/// Force on this circle: F = fn n + (ftx, fty); the partner gets -F.
struct Force {
    double fn = 0;
    double ftx = 0, fty = 0;
};

/// Fills the kinematics of a contact between circle a and a partner b from the
/// separation vector r = c_a - c_b (|r| = dist > 0), the centre velocities and
/// the spins of the bodies (a wall: v_b = 0, w_b = 0, R_b = 0 for the rolling
/// term). Shared by the pair loop and the wall loop.
inline Kinematics kinematics(double rx, double ry, double dist, double overlap, double r_eff, double m_eff, double dvx,
                             double dvy, double rolling) {
    // rolling = R_a w_i + R_b w_j
    Kinematics k;
    const double inv = 1.0 / dist;
    k.nx = rx * inv;
    k.ny = ry * inv;
    k.overlap = overlap;
    k.r_eff = r_eff;
    k.m_eff = m_eff;
    k.vn = dvx * k.nx + dvy * k.ny;
    // v_t = (dv - vn n) - rolling * perp(n), perp(n) = (-ny, nx)
    k.vtx = dvx - k.vn * k.nx + rolling * k.ny;
    k.vty = dvy - k.vn * k.ny - rolling * k.nx;
    return k;
}

/// What a contact law must provide. `history_size` doubles per contact are kept
/// in columns parallel to the contact list (0: no columns at all); `force` may
/// read and update them. It is called for every listed candidate, touching or
/// not (overlap 0 when apart: the loop has no branch, so that it vectorises),
/// and its result and history are masked to zero for a contact that does not
/// touch; a law must therefore return finite values at overlap 0.
template <class L>
concept ContactLaw = requires(const L law, const Kinematics& k, double dt, std::array<double, L::history_size>& h) {
    { L::name } -> std::convertible_to<std::string_view>;
    { L::history_size } -> std::convertible_to<int>;
    { law.force(k, dt, h) } -> std::same_as<Force>;
    {law.validate()};
    { law.contact_time(1.0, 1.0, 1.0) } -> std::convertible_to<double>;
};

template <class L>
constexpr bool check_contact_law() {
    static_assert(
        requires { L::name; }, "contact law: needs `static constexpr std::string_view name`");
    static_assert(
        requires { L::history_size; },
        "contact law: needs `static constexpr int history_size` (doubles of memory per contact, 0 for none)");
    static_assert(
        requires(const L law, const Kinematics& k, std::array<double, L::history_size>& h) {
            { law.force(k, 1.0, h) } -> std::same_as<Force>;
        },
        "contact law: needs `Force force(const Kinematics&, double dt, std::array<double, history_size>&) const`");
    static_assert(
        requires(const L law) { law.validate(); },
        "contact law: needs `void validate() const` that throws grainflow::error on bad parameters");
    static_assert(
        requires(const L law) {
            { law.contact_time(1.0, 1.0, 1.0) } -> std::convertible_to<double>;
        },
        "contact law: needs `double contact_time(double m_eff, double r_eff, double impact_speed) const`");
    return ContactLaw<L>;
}

}  // namespace grainflow::contact
