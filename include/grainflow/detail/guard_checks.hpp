#pragma once
// The guard's checks beyond a finite state and no escape (Simulation::check_state
// in simulation.hpp), run at every neighbour-list rebuild, and their messages
// (docs/accuracy.md, "Stability"). Each throws grainflow::numerical_error that
// names the body (or the two bodies of a contact), the step, the time, the
// quantity, its value and its limit, and what to change. Included at the end
// of simulation.hpp: these are member definitions of its class template.
//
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
#include <cmath>
#include <limits>
#include <string>

#include "../simulation.hpp"  // (included from its end: a no-op then)

namespace grainflow {

template <class Shape, class Law, class Boundary, class... Observers>
std::string Simulation<Shape, Law, Boundary, Observers...>::stability_hint(double overlap, double r_eff,
                                                                            double m_eff) const {
    // the law's normal stiffness at this overlap, dF/d(delta), at rest (no damping, no history change)
    contact::Kinematics k;
    k.nx = 1;
    k.r_eff = r_eff;
    k.m_eff = m_eff;
    std::array<double, history_size> h0{}, h1{};
    k.overlap = overlap;
    const double f0 = law_.force(k, 0.0, h0).fn;
    const double dd = 1e-6 * overlap;
    k.overlap = overlap + dd;
    const double stiffness = dd > 0 ? (law_.force(k, 0.0, h1).fn - f0) / dd : 0.0;
    const double per_contact = contact_time_ / def_.dt;
    std::string s = detail::cat("dt = ", def_.dt, " resolves the shortest estimated contact (t_c = ", contact_time_,
                                ") with ", per_contact, " steps");
    if (stiffness > 0 && std::isfinite(stiffness)) {
        const double limit = 2 * std::sqrt(m_eff / stiffness);
        s += detail::cat("; at this overlap the contact's stiffness dF/d(delta) = ", stiffness,
                         " (m_eff = ", m_eff, ") sets velocity Verlet's stability limit dt < 2 sqrt(m_eff / k) = ",
                         limit, ", and dt is ", def_.dt / limit, " of it");
    }
    // 5 steps per contact: the runs of docs/accuracy.md go unstable at 2 to 2.5
    s += detail::cat(": if dt is too large for k_n, reduce dt below t_c / max(5, min_steps_per_contact) = ",
                     contact_time_ / std::max(5.0, def_.min_steps_per_contact),
                     "; if the contacts are too soft for the load (a static overlap), raise k_n");
    return s;
}

template <class Shape, class Law, class Boundary, class... Observers>
void Simulation<Shape, Law, Boundary, Observers...>::guard_overlaps() const {
    const double lim = std::max(def_.max_overlap, def_.max_initial_overlap);
    if (!(lim < std::numeric_limits<double>::infinity())) return;
    const CircleView c = circles();
    std::size_t wp = 0, ww = 0;
    const double op =
        detail::max_pair_overlap(pairs_.size(), pairs_.a.data(), pairs_.b.data(), c.x, c.y, c.radius, wp);
    // the wall list refers to the segments of its build: after open_orifices()
    // or load() it is stale until this rebuild (records_stale_)
    const double ow = records_stale_ ? 0.0
                                     : detail::max_wall_overlap(walls_.size(), walls_.a.data(), walls_.b.data(),
                                                                boundary_.segments().data(), c.x, c.y, c.radius, ww);
    if (op <= lim && ow <= lim) return;
    auto body_of = [&](std::size_t ci) { return one_circle ? ci : static_cast<std::size_t>(circles_.body[ci]); };
    const Bodies& B = bodies_;
    const std::string where = detail::cat(" in step ", step_ + 1, " (t = ", guard_time(), ")");
    if (op >= ow) {
        const auto i = static_cast<std::size_t>(pairs_.a[wp]), j = static_cast<std::size_t>(pairs_.b[wp]);
        const double dx = c.x[i] - c.x[j], dy = c.y[i] - c.y[j], dist = std::sqrt(dx * dx + dy * dy);
        const double overlap = c.radius[i] + c.radius[j] - dist;
        const double vn = ((c.vx[i] - c.vx[j]) * dx + (c.vy[i] - c.vy[j]) * dy) / dist;
        const double r_eff = c.radius[i] * c.radius[j] / (c.radius[i] + c.radius[j]);
        const double m_eff = c.mass[i] * c.mass[j] / (c.mass[i] + c.mass[j]);
        throw numerical_error(detail::cat(
            "body ", B.id[body_of(i)], " overlaps body ", B.id[body_of(j)], " by ", overlap, " d", where, ": ", op,
            " of the smaller circle radius, more than max_overlap = ", lim, " (circles of radius ", c.radius[i], " and ",
            c.radius[j], " at (", c.x[i], ", ", c.y[i], ") and (", c.x[j], ", ", c.y[j],
            "), normal relative velocity ", vn, "); ", stability_hint(overlap, r_eff, m_eff)));
    }
    const auto i = static_cast<std::size_t>(walls_.a[ww]);
    const auto& seg = boundary_.segments()[static_cast<std::size_t>(walls_.b[ww])];
    const double overlap = c.radius[i] - std::sqrt(geometry::distance2(seg, c.x[i], c.y[i]));
    throw numerical_error(detail::cat("body ", B.id[body_of(i)], " overlaps wall ", seg.wall_id, " of ",
                                      Boundary::name, " by ", overlap, " d", where, ": ", ow,
                                      " of its circle's radius, more than max_overlap = ", lim, " (circle of radius ",
                                      c.radius[i], " at (", c.x[i], ", ", c.y[i], "), velocity (", c.vx[i], ", ",
                                      c.vy[i], ")); ", stability_hint(overlap, c.radius[i], c.mass[i])));
}

template <class Shape, class Law, class Boundary, class... Observers>
void Simulation<Shape, Law, Boundary, Observers...>::guard_motion() const {
    // not at construction, nor at the first rebuild after a load or the
    // opening: the velocities given are the user's (a body thrown at a wall
    // faster than the lists can follow is stopped by the escape check)
    if (records_stale_) return;
    const Bodies& B = bodies_;
    std::size_t w = 0;
    const double s =
        detail::max_step_motion(B.size(), def_.dt, B.vx.data(), B.vy.data(), B.omega.data(), B.radius.data(), w);
    // the lists follow any speed (they are rebuilt before the forces whenever a
    // circle moved skin/2), but a body that moves more than a circle radius in
    // one step runs through contacts within a step or two
    const double lim = std::max(def_.skin, max_circle_radius_);
    if (s <= lim) return;
    const double speed = std::hypot(B.vx[w], B.vy[w]);
    const double fall = std::sqrt(2 * def_.gravity * boundary_.container().height());
    throw numerical_error(detail::cat(
        "body ", B.id[w], " moves ", s, " d in one step", " in step ", step_ + 1, " (t = ", guard_time(),
        "): dt (|v| + |omega| R_b) with velocity (", B.vx[w], ", ", B.vy[w], "), speed ", speed, ", omega = ",
        B.omega[w], ", R_b = ", B.radius[w], ", more than the largest circle radius or the Verlet skin, whichever is "
        "larger (", lim, "): it would pass through a neighbour within a step or two. The free-fall speed from the top "
        "of the container is ",
        fall, "; a body this fast was accelerated by an unstable contact: dt = ", def_.dt,
        " resolves the shortest estimated contact (t_c = ", contact_time_, ") with ", contact_time_ / def_.dt,
        " steps; reduce dt below t_c / max(5, min_steps_per_contact) = ",
        contact_time_ / std::max(5.0, def_.min_steps_per_contact)));
}

template <class Shape, class Law, class Boundary, class... Observers>
double Simulation<Shape, Law, Boundary, Observers...>::body_energy(std::size_t b) const {
    const Bodies& B = bodies_;
    return 0.5 * B.mass[b] * (B.vx[b] * B.vx[b] + B.vy[b] * B.vy[b]) + 0.5 * B.inertia[b] * B.omega[b] * B.omega[b] +
           B.mass[b] * def_.gravity * B.y[b];
}

template <class Shape, class Law, class Boundary, class... Observers>
void Simulation<Shape, Law, Boundary, Observers...>::guard_energy() {
    energy_check_due_ = false;
    if constexpr (requires(const Law l) { l.normal_energy(1.0, 1.0); }) {
        if (!(def_.energy_tolerance < std::numeric_limits<double>::infinity())) return;
        const Bodies& B = bodies_;
        const std::size_t n = B.size();
        double kinetic = 0, potential = 0, potential_abs = 0, k_max = -1;
        std::size_t k_body = 0;
        for (std::size_t b = 0; b < n; ++b) {
            const double e = 0.5 * B.mass[b] * (B.vx[b] * B.vx[b] + B.vy[b] * B.vy[b]) +
                             0.5 * B.inertia[b] * B.omega[b] * B.omega[b];
            kinetic += e;
            if (e > k_max) {
                k_max = e;
                k_body = b;
            }
            const double p = B.mass[b] * def_.gravity * B.y[b];
            potential += p;
            potential_abs += std::fabs(p);
        }
        const CircleView c = circles();
        double elastic = 0, deepest = 0, deepest_r = 0, deepest_m = 0;  // the deepest pair: the hint's stiffness
        auto tangential = [&](const neighbor::ContactList<history_size>& list, std::size_t k, double d, double r) {
            if constexpr (requires(const Law l, const std::array<double, history_size>& xi) {
                              l.tangential_energy(1.0, 1.0, xi);
                          }) {
                std::array<double, history_size> xi{};
                for (int q = 0; q < history_size; ++q)
                    xi[static_cast<std::size_t>(q)] = list.history[static_cast<std::size_t>(q)][k];
                return law_.tangential_energy(d, r, xi);
            } else {
                return 0.0;
            }
        };
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            const auto i = static_cast<std::size_t>(pairs_.a[k]), j = static_cast<std::size_t>(pairs_.b[k]);
            const double d = c.radius[i] + c.radius[j] - std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]);
            if (!(d > 0)) continue;
            const double r = c.radius[i] * c.radius[j] / (c.radius[i] + c.radius[j]);
            elastic += law_.normal_energy(d, r) + tangential(pairs_, k, d, r);
            if (d > deepest) {
                deepest = d;
                deepest_r = r;
                deepest_m = c.mass[i] * c.mass[j] / (c.mass[i] + c.mass[j]);
            }
        }
        const auto& segs = boundary_.segments();
        for (std::size_t k = 0; k < walls_.size(); ++k) {
            const auto i = static_cast<std::size_t>(walls_.a[k]);
            const double d = c.radius[i] - std::sqrt(geometry::distance2(segs[static_cast<std::size_t>(walls_.b[k])],
                                                                         c.x[i], c.y[i]));
            if (!(d > 0)) continue;
            elastic += law_.normal_energy(d, c.radius[i]) + tangential(walls_, k, d, c.radius[i]);
        }
        const double total = kinetic + potential + elastic, active = kinetic + elastic;
        detail::EnergyGuard& eg = energy_guard_;
        // the reference is the lowest energy seen (plus what reinsertion added
        // since): energy cannot grow between any two checks without a source,
        // so the tightest bound is from the lowest point, and the dissipation of
        // a long run does not hide a later blow-up
        if (!eg.valid || total <= eg.reference + eg.gain) {
            eg.valid = true;
            eg.reference = total;
            eg.gain = 0;
            eg.scale = active;
            eg.ref_step = step_;
            eg.ref_time = time_;
            return;
        }
        const double excess = total - (eg.reference + eg.gain);
        // Verlet's error scales with the energy in play, then or now; round-off: 1e-12 of the largest terms
        const double scale = std::max(eg.scale, active);
        const double allowed = def_.energy_tolerance * scale + 1e-12 * (potential_abs + active);
        if (!(excess > allowed)) return;
        const std::size_t b = k_body;
        throw numerical_error(detail::cat(
            "the total energy grew without a source in step ", step_, " (t = ", time_, "): ", total, " (kinetic ",
            kinetic, ", elastic ", elastic, ", gravitational ", potential, ") against ", eg.reference, " at step ",
            eg.ref_step, " (t = ", eg.ref_time, ")",
            eg.gain != 0 ? detail::cat(" plus ", eg.gain, " added by reinsertion since") : std::string(),
            "; the excess ", excess, " is ", excess / std::max(scale, 1e-300),
            " of the kinetic + elastic energy in play (", scale, "), more than energy_tolerance = ",
            def_.energy_tolerance, ". The body of the largest kinetic energy is body ", B.id[b], " (kinetic energy ",
            k_max, ", velocity (", B.vx[b], ", ", B.vy[b], "), omega = ", B.omega[b], ", at (", B.x[b], ", ", B.y[b],
            ")). The time step is probably too large for the contact stiffness",
            deepest > 0 ? detail::cat(" (the deepest contact overlaps by ", deepest, " d): ",
                                      stability_hint(deepest, deepest_r, deepest_m))
                        : detail::cat(": ", stability_hint(0.0, 1.0, 1.0))));
    }
}

}  // namespace grainflow
