#pragma once
// The run's guard checks, run at every neighbour-list rebuild (the energy at
// the end of that step), and their messages (docs/accuracy.md, "Stability"):
// free functions of what they read (GuardScene, detail/guard.hpp). Each throws
// grainflow::numerical_error that names the body (or the two bodies of a
// contact), the step, the time, the quantity, its value and its limit, and
// what to change.
//
//   state    every body's position, velocity, spin and angle finite, and every
//            circle inside the walls (Boundary::escaped);
//   overlap  the deepest listed contact, as a fraction of the smaller radius,
//            against max(max_overlap, max_initial_overlap);
//   motion   the largest distance a body's point moves in one step, dt (|v| +
//            |w| R_b), against the largest circle radius or the skin, the
//            larger (beyond it a body passes through a neighbour within a step
//            or two);
//   energy   kinetic + gravitational + the law's elastic energy (normal, and
//            tangential for laws that give it), at the end of a step with a
//            rebuild (where positions, velocities and forces are of one
//            instant), against the lowest value seen at such a check plus what
//            reinsertion added since, with a tolerance of energy_tolerance
//            times the kinetic + elastic energy in play (at that lowest point
//            or now, the larger).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

#include "../contact/contact.hpp"
#include "../error.hpp"
#include "../simulation/diagnostics.hpp"
#include "guard.hpp"

namespace grainflow::detail {

/// The fewest steps per contact the guard's advice asks for, whatever
/// min_steps_per_contact: the runs of docs/accuracy.md go unstable at 2 to
/// 2.5 steps per contact, and 5 is the coarsest step the time-step check
/// accepts at its default (hard_steps_fraction of 20).
inline constexpr double guard_min_steps_per_contact = 5.0;
/// The relative step of the finite difference that gives the law's normal
/// stiffness dF/d(delta) at an overlap (the hint's stability limit): small
/// against the overlap, large against round-off.
inline constexpr double stiffness_step = 1e-6;
/// The guard's round-off allowance on the energy balance: this fraction of
/// the largest terms (|gravitational| + kinetic + elastic).
inline constexpr double energy_round_off = 1e-12;
/// The least energy scale the message divides by (a state at rest has none).
inline constexpr double min_energy_scale = 1e-300;

/// What to change when a contact went too deep: dt against the shortest
/// contact and against velocity Verlet's stability limit at the law's
/// stiffness at this overlap, or the stiffness.
template <class Law, int H>
std::string stability_hint(const GuardScene<Law, H>& s, double overlap, double r_eff, double m_eff) {
    // the law's normal stiffness at this overlap, dF/d(delta), at rest (no damping, no history change)
    contact::Kinematics k;
    k.nx = 1;
    k.r_eff = r_eff;
    k.m_eff = m_eff;
    std::array<double, static_cast<std::size_t>(H)> h0{}, h1{};
    k.overlap = overlap;
    const double f0 = s.law.force(k, 0.0, h0).fn;
    const double dd = stiffness_step * overlap;
    k.overlap = overlap + dd;
    const double stiffness = dd > 0 ? (s.law.force(k, 0.0, h1).fn - f0) / dd : 0.0;
    const double dt = s.def.dt;
    const double per_contact = s.contact_time / dt;
    std::string hint = cat("dt = ", dt, " resolves the shortest estimated contact (t_c = ", s.contact_time, ") with ",
                           per_contact, " steps");
    if (stiffness > 0 && std::isfinite(stiffness)) {
        const double limit = 2 * std::sqrt(m_eff / stiffness);
        hint += cat("; at this overlap the contact's stiffness dF/d(delta) = ", stiffness, " (m_eff = ", m_eff,
                    ") sets velocity Verlet's stability limit dt < 2 sqrt(m_eff / k) = ", limit, ", and dt is ",
                    dt / limit, " of it");
    }
    hint += cat(": if dt is too large for k_n, reduce dt below t_c / max(5, min_steps_per_contact) = ",
                s.contact_time / std::max(guard_min_steps_per_contact, s.def.min_steps_per_contact),
                "; if the contacts are too soft for the load (a static overlap), raise k_n");
    return hint;
}

/// Every body's state finite, every circle inside the walls.
template <class Law, int H, class Boundary>
void check_state(const GuardScene<Law, H>& s, const Boundary& boundary) {
    const Bodies& B = s.bodies;
    for (std::size_t b = 0; b < B.size(); ++b) {
        const bool finite = std::isfinite(B.x[b]) && std::isfinite(B.y[b]) && std::isfinite(B.vx[b]) &&
                            std::isfinite(B.vy[b]) && std::isfinite(B.omega[b]) && std::isfinite(B.theta[b]);
        if (!finite)
            throw numerical_error(cat("body ", B.id[b], " has a non-finite state in step ", s.step, " (t = ", s.time,
                                      "): x = ", B.x[b], ", y = ", B.y[b], ", vx = ", B.vx[b], ", vy = ", B.vy[b],
                                      ", omega = ", B.omega[b],
                                      "; the time step is probably too large for the contact stiffness"));
    }
    const CircleView& c = s.circles;
    for (std::size_t i = 0; i < c.n; ++i)
        if (boundary.escaped(c.x[i], c.y[i])) {
            const std::size_t b = s.body_of(i);
            throw numerical_error(cat("body ", B.id[b], " escaped through a wall of ", s.boundary_name, " in step ",
                                      s.step, " (t = ", s.time, "): circle at x = ", c.x[i], ", y = ", c.y[i],
                                      ", body velocity (", B.vx[b], ", ", B.vy[b], ")"));
        }
}

/// The deepest listed contact against max(max_overlap, max_initial_overlap).
template <class Law, int H>
void check_overlaps(const GuardScene<Law, H>& s) {
    const double limit = std::max(s.def.max_overlap, s.def.max_initial_overlap);
    if (!(limit < std::numeric_limits<double>::infinity())) return;
    const CircleView& c = s.circles;
    std::size_t worst_pair = 0, worst_wall = 0;
    const double op = diagnostics::max_pair_overlap(c, s.pairs, worst_pair);
    // the wall list refers to the segments of its build: after open_orifices()
    // or load() it is stale until this rebuild
    const double ow = s.no_forces_yet ? 0.0 : diagnostics::max_wall_overlap(c, s.walls, s.segments, worst_wall);
    if (op <= limit && ow <= limit) return;
    const Bodies& B = s.bodies;
    const std::string where = cat(" in step ", s.step, " (t = ", s.time, ")");
    if (op >= ow) {
        const auto i = static_cast<std::size_t>(s.pairs.a[worst_pair]),
                   j = static_cast<std::size_t>(s.pairs.b[worst_pair]);
        const geometry::PairGap g = geometry::pair_gap(c.x[i], c.y[i], c.radius[i], c.x[j], c.y[j], c.radius[j]);
        const double dist = std::sqrt(g.distance2());
        const double overlap = g.rs - dist;
        const double vn = ((c.vx[i] - c.vx[j]) * g.dx + (c.vy[i] - c.vy[j]) * g.dy) / dist;
        const double r_eff = diagnostics::effective_radius(c.radius[i], c.radius[j]);
        const double m_eff = c.mass[i] * c.mass[j] / (c.mass[i] + c.mass[j]);
        throw numerical_error(
            cat("body ", B.id[s.body_of(i)], " overlaps body ", B.id[s.body_of(j)], " by ", overlap, " d", where, ": ",
                op, " of the smaller circle radius, more than max_overlap = ", limit, " (circles of radius ",
                c.radius[i], " and ", c.radius[j], " at (", c.x[i], ", ", c.y[i], ") and (", c.x[j], ", ", c.y[j],
                "), normal relative velocity ", vn, "); ", stability_hint(s, overlap, r_eff, m_eff)));
    }
    const auto i = static_cast<std::size_t>(s.walls.a[worst_wall]);
    const geometry::Segment& seg = s.segments[static_cast<std::size_t>(s.walls.b[worst_wall])];
    const double overlap = geometry::wall_gap(seg, c.x[i], c.y[i], c.radius[i]).overlap();
    throw numerical_error(cat("body ", B.id[s.body_of(i)], " overlaps wall ", seg.wall_id, " of ", s.boundary_name,
                              " by ", overlap, " d", where, ": ", ow,
                              " of its circle's radius, more than max_overlap = ", limit, " (circle of radius ",
                              c.radius[i], " at (", c.x[i], ", ", c.y[i], "), velocity (", c.vx[i], ", ", c.vy[i],
                              ")); ", stability_hint(s, overlap, c.radius[i], c.mass[i])));
}

/// The largest motion of a body's point in one step against the largest
/// circle radius or the skin, the larger.
template <class Law, int H>
void check_motion(const GuardScene<Law, H>& s) {
    // not at construction, nor at the first rebuild after a load or the
    // opening: the velocities given are the user's (a body thrown at a wall
    // faster than the lists can follow is stopped by the escape check)
    if (s.no_forces_yet) return;
    const Bodies& B = s.bodies;
    const double dt = s.def.dt;
    std::size_t w = 0;
    const double moved = max_step_motion(B.size(), dt, B.vx.data(), B.vy.data(), B.omega.data(), B.radius.data(), w);
    // the lists follow any speed (they are rebuilt before the forces whenever a
    // circle moved skin/2), but a body that moves more than a circle radius in
    // one step runs through contacts within a step or two
    const double limit = std::max(s.def.skin, s.max_circle_radius);
    if (moved <= limit) return;
    const double speed = std::hypot(B.vx[w], B.vy[w]);
    const double fall = std::sqrt(2 * s.def.gravity * s.container_height);
    throw numerical_error(cat("body ", B.id[w], " moves ", moved, " d in one step", " in step ", s.step,
                              " (t = ", s.time, "): dt (|v| + |omega| R_b) with velocity (", B.vx[w], ", ", B.vy[w],
                              "), speed ", speed, ", omega = ", B.omega[w], ", R_b = ", B.radius[w],
                              ", more than the largest circle radius or the Verlet skin, whichever is "
                              "larger (",
                              limit,
                              "): it would pass through a neighbour within a step or two. The free-fall speed from the "
                              "top of the container is ",
                              fall, "; a body this fast was accelerated by an unstable contact: dt = ", dt,
                              " resolves the shortest estimated contact (t_c = ", s.contact_time, ") with ",
                              s.contact_time / dt, " steps; reduce dt below t_c / max(5, min_steps_per_contact) = ",
                              s.contact_time / std::max(guard_min_steps_per_contact, s.def.min_steps_per_contact)));
}

/// The energy balance against the guard's reference `eg` (laws with
/// normal_energy): a new lowest energy becomes the reference; more than the
/// tolerance above it plus what reinsertion added since is an error.
template <class Law, int H>
void check_energy(const GuardScene<Law, H>& s, EnergyGuard& eg) {
    if constexpr (requires(const Law l) { l.normal_energy(1.0, 1.0); }) {
        if (!(s.def.energy_tolerance < std::numeric_limits<double>::infinity())) return;
        const Bodies& B = s.bodies;
        const std::size_t n = B.size();
        double kinetic = 0, potential = 0, potential_abs = 0, k_max = -1;
        std::size_t k_body = 0;
        for (std::size_t b = 0; b < n; ++b) {
            const double e = diagnostics::body_kinetic_energy(B, b);
            kinetic += e;
            if (e > k_max) {
                k_max = e;
                k_body = b;
            }
            const double p = B.mass[b] * s.def.gravity * B.y[b];
            potential += p;
            potential_abs += std::fabs(p);
        }
        // the deepest pair: the hint's stiffness
        const diagnostics::ElasticInPlay el =
            diagnostics::elastic_in_play(s.law, s.circles, s.pairs, s.walls, s.segments);
        const double elastic = el.energy;
        const double total = kinetic + potential + elastic, active = kinetic + elastic;
        // the reference is the lowest energy seen (plus what reinsertion added
        // since): energy cannot grow between any two checks without a source,
        // so the tightest bound is from the lowest point, and the dissipation of
        // a long run does not hide a later blow-up
        if (!eg.valid || total <= eg.reference + eg.gain) {
            eg.valid = true;
            eg.reference = total;
            eg.gain = 0;
            eg.scale = active;
            eg.ref_step = s.step;
            eg.ref_time = s.time;
            return;
        }
        const double excess = total - (eg.reference + eg.gain);
        // Verlet's error scales with the energy in play, then or now; round-off: of the largest terms
        const double scale = std::max(eg.scale, active);
        const double allowed = s.def.energy_tolerance * scale + energy_round_off * (potential_abs + active);
        if (!(excess > allowed)) return;
        const std::size_t b = k_body;
        throw numerical_error(cat(
            "the total energy grew without a source in step ", s.step, " (t = ", s.time, "): ", total, " (kinetic ",
            kinetic, ", elastic ", elastic, ", gravitational ", potential, ") against ", eg.reference, " at step ",
            eg.ref_step, " (t = ", eg.ref_time, ")",
            eg.gain != 0 ? cat(" plus ", eg.gain, " added by reinsertion since") : std::string(), "; the excess ",
            excess, " is ", excess / std::max(scale, min_energy_scale), " of the kinetic + elastic energy in play (",
            scale, "), more than energy_tolerance = ", s.def.energy_tolerance,
            ". The body of the largest kinetic energy is body ", B.id[b], " (kinetic energy ", k_max, ", velocity (",
            B.vx[b], ", ", B.vy[b], "), omega = ", B.omega[b], ", at (", B.x[b], ", ", B.y[b],
            ")). The time step is probably too large for the contact stiffness",
            el.deepest > 0 ? cat(" (the deepest contact overlaps by ", el.deepest,
                                 " d): ", stability_hint(s, el.deepest, el.deepest_r_eff, el.deepest_m_eff))
                           : cat(": ", stability_hint(s, 0.0, 1.0, 1.0))));
    } else {
        (void)s;
        (void)eg;
    }
}

}  // namespace grainflow::detail
