// limit_damping of the three shipped laws (contact::Hertz in
// include/grainflow/contact/hertz.hpp, contact::HertzHistory and
// contact::HookeHistory in include/grainflow/contact/hertz_history.hpp): with
// it, the normal force is clamped at 0 where the dashpot would make it
// attractive (the separating end of a collision); without it, it is not
// (docs/physics.md, "Contact law": "The normal force is not clamped").
//
// Each law runs a head-on collision of two of the study's discs in a
// Simulation, with the limit on and off, against an RK4 integration of the
// normal equation written here, m_eff delta'' = -F_n(delta, delta'), with
// F_n = h (K_n delta + m_eff gamma_n delta') (delta' = -v_n; h = sqrt(R_eff
// delta) for Hertz, 1 for Hooke) and, with the limit, F_n = max(F_n, 0): the
// formula written out, not the library's law or kinematics().
// Part of test_contact (the module is defined in hertz_history.cpp); its own suite.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <type_traits>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;

BOOST_AUTO_TEST_SUITE(limit_damping)

namespace {

// the study's disc (docs/physics.md, "Bodies") and the laws' default K_n,
// gamma_n (checked against each law's parameters in the test)
const double disc_mass = std::numbers::pi / 2, disc_radius = std::numbers::sqrt2 / 2;
const double m_eff = disc_mass / 2, r_eff = disc_radius / 2;
constexpr double K_n = 2.0e6, gamma_n = 1000.0;

/// The reference collision: delta(tau) from the touch (tau = 0, delta = 0,
/// delta' = v) to the separation, RK4 of step h; F_n at given times tau (each
/// by an RK4 step of at most h from the grid point before it), the largest and
/// smallest F_n over the grid, the duration (the end by linear interpolation of
/// the last step), the restitution -delta'(end) / v, and when the unclamped
/// force first turns negative (the start of the clamped stretch).
struct Reference {
    double duration = 0, restitution = 0, f_min = 0, f_max = 0, t_attractive = -1;
    std::vector<double> f_at;  ///< F_n at the asked times (0 once apart)
};

double reference_force(bool hertz, bool limit, double d, double dd) {
    const double h = hertz ? std::sqrt(r_eff * std::max(d, 0.0)) : 1.0;
    const double f = h * (K_n * d + m_eff * gamma_n * dd);
    return limit && f < 0 ? 0.0 : f;
}

Reference reference_collision(bool hertz, bool limit, double v, double h, const std::vector<double>& times) {
    // inside the contact the force law is applied as it is (no switch at
    // delta = 0, which would make the step that starts at the touch first
    // order); the contact ends where delta crosses 0
    auto acc = [&](double d, double dd) { return -reference_force(hertz, limit, d, dd) / m_eff; };
    struct State {
        double d, dd;
    };
    auto rk4 = [&](State s, double step) {
        const double k1d = s.dd, k1v = acc(s.d, s.dd);
        const double k2d = s.dd + 0.5 * step * k1v, k2v = acc(s.d + 0.5 * step * k1d, s.dd + 0.5 * step * k1v);
        const double k3d = s.dd + 0.5 * step * k2v, k3v = acc(s.d + 0.5 * step * k2d, s.dd + 0.5 * step * k2v);
        const double k4d = s.dd + step * k3v, k4v = acc(s.d + step * k3d, s.dd + step * k3v);
        return State{s.d + step / 6 * (k1d + 2 * k2d + 2 * k3d + k4d),
                     s.dd + step / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)};
    };
    Reference r;
    r.f_at.assign(times.size(), 0.0);
    r.f_min = 1e300;
    r.f_max = -1e300;
    State s{0.0, v};
    double t = 0;
    std::size_t next = 0;  // the next asked time
    while (next < times.size() && times[next] < 0) ++next;
    for (;;) {
        const State n = rk4(s, h);
        for (; next < times.size() && times[next] <= t + h; ++next) {
            const State at = rk4(s, times[next] - t);
            if (at.d > 0) r.f_at[next] = reference_force(hertz, limit, at.d, at.dd);
        }
        if (n.d <= 0) {
            r.duration = t + s.d / (s.d - n.d) * h;
            r.restitution = -n.dd / v;
            return r;
        }
        s = n;
        t += h;
        const double f = reference_force(hertz, limit, s.d, s.dd);
        r.f_min = std::min(r.f_min, f);
        r.f_max = std::max(r.f_max, f);
        if (r.t_attractive < 0 && reference_force(hertz, false, s.d, s.dd) < 0) r.t_attractive = t;
    }
}

/// What the library's collision gives: per step after the touch, the time
/// since the touch and F_n; the contact's duration (start and end by linear
/// interpolation of the overlap between steps), the restitution, the smallest
/// F_n of a step in contact, and how many steps in contact had F_n == 0.
struct Collision {
    std::vector<double> tau, fn;
    double duration = 0, restitution = 0, f_min = 1e300;
    int zero_steps = 0;
};

template <class Law>
Collision library_collision(const Law& law, double v, double dt, double phase) {
    const double gap = 0.5 * v * dt * (10 + phase);  // each disc closes 0.5 v dt per step: touch at (10 + phase) dt
    std::vector<gf::BodyInit> b(2);
    b[0].x = -disc_radius - gap;
    b[0].vx = 0.5 * v;
    b[1].x = disc_radius + gap;
    b[1].vx = -0.5 * v;
    b[0].y = b[1].y = 5;
    gf::SimulationDef def;
    def.dt = dt;
    def.gravity = 0;
    def.impact_speed = 3;
    gf::Simulation<gf::shape::Disc, Law, gf::boundary::Box> sim(def, {}, law, gf::boundary::Box({-10, 10, 0, 10}), b);
    const double t_touch = (10 + phase) * dt;
    Collision c;
    auto overlap = [&] {
        const auto& B = sim.bodies();
        return 2 * disc_radius - std::hypot(B.x[0] - B.x[1], B.y[0] - B.y[1]);
    };
    double t_in = -1, t_out = -1, prev = overlap();
    for (int s = 0; s < 1000000 && t_out < 0; ++s) {
        sim.step();
        const auto& B = sim.bodies();
        const double now = overlap(), t = sim.time();
        // the force on the right disc is +F_n x (n runs from its partner to it);
        // head-on along x, the tangential force is exactly 0
        const double fn = B.x[0] > B.x[1] ? B.fx[0] : B.fx[1];
        if (prev <= 0 && now > 0) t_in = t - dt * now / (now - prev);
        if (prev > 0 && now <= 0) t_out = t - dt * now / (now - prev);
        if (now > 0) {
            c.tau.push_back(t - t_touch);
            c.fn.push_back(fn);
            c.f_min = std::min(c.f_min, fn);
            if (fn == 0.0) ++c.zero_steps;
        }
        prev = now;
    }
    BOOST_REQUIRE(t_in >= 0 && t_out > t_in);
    sim.run(10);  // apart: the velocities are final
    const auto& B = sim.bodies();
    c.duration = t_out - t_in;
    c.restitution = std::fabs(B.vx[0] - B.vx[1]) / v;
    return c;
}

template <class Law>
Law law_with_limit(bool limit) {
    Law law;
    law.params.limit_damping = limit;
    BOOST_TEST_REQUIRE((law.params.k_n == K_n && law.params.gamma_n == gamma_n));  // what the reference assumes
    return law;
}

/// The worst differences of the library's collisions from the reference over
/// eight phases of the first touch inside a step.
struct Errors {
    double f_hist = 0;   ///< max |F_n - F_n ref| over the contact's steps / F_max ref
    double f_min = 0;    ///< |min F_n - min F_n ref| / |min F_n ref| (limit off)
    double e = 0;        ///< |e - e ref| / e ref
    double tc = 0;       ///< |t_c - t_c ref| / dt
    double clamped = 0;  ///< |zero-force steps dt - clamped stretch ref| / dt (limit on)
    double lib_f_min = 1e300;
    int zero_steps = 0;
};

template <class Law>
Errors check_law(bool limit, double v, double dt, double h) {
    const Law law = law_with_limit<Law>(limit);
    constexpr bool hertz = !std::is_same_v<Law, gf::contact::HookeHistory>;
    Errors err;
    for (int p = 0; p < 8; ++p) {
        const double phase = (2 * p + 1) / 16.0;  // never 0: a touch on a step is Hooke's jump on the step
        const Collision lib = library_collision(law, v, dt, phase);
        const Reference ref = reference_collision(hertz, limit, v, h, lib.tau);
        // F_n compared more than a step from the reference's touch and
        // separation: Hooke's force jumps there (to m_eff gamma_n v at the touch,
        // from -m_eff gamma_n |delta'| at the separation without the limit), and
        // a step that falls on either side of the jump is the contact time's
        // error, checked below, not the force's
        double worst = 0;
        for (std::size_t k = 0; k < lib.tau.size(); ++k)
            if (lib.tau[k] > dt && lib.tau[k] < ref.duration - dt)
                worst = std::max(worst, std::fabs(lib.fn[k] - ref.f_at[k]));
        err.f_hist = std::max(err.f_hist, worst / ref.f_max);
        if (!limit) err.f_min = std::max(err.f_min, gtest::rel(lib.f_min, ref.f_min));
        err.e = std::max(err.e, gtest::rel(lib.restitution, ref.restitution));
        err.tc = std::max(err.tc, std::fabs(lib.duration - ref.duration) / dt);
        if (limit)
            err.clamped =
                std::max(err.clamped, std::fabs(lib.zero_steps * dt - (ref.duration - ref.t_attractive)) / dt);
        err.lib_f_min = std::min(err.lib_f_min, lib.f_min);
        err.zero_steps = std::max(err.zero_steps, lib.zero_steps);
    }
    return err;
}

}  // namespace

// Each law, limit on and off, at impact speeds 0.3 and 3, over eight phases
// of the first touch inside a step, at dt = t_c / 2000 (the reference's t_c:
// the integrator's accuracy, not the production step), asserts:
//
//  * min F_n over the contact's steps: >= 0 with the limit (exact: the clamp
//    returns 0, no rounding), < 0 without it and equal to the reference's
//    minimum (the attraction at the end of the contact);
//  * with the limit, the steps whose F_n is exactly 0 last as long as the
//    reference's clamped stretch (from where the unclamped force turns
//    negative to the separation: 56 to 89 steps for Hertz, 379 for Hooke),
//    within 2 steps (measured at most 0.85: a stretch that starts and ends
//    inside steps); without it, no step in contact has F_n == 0;
//  * F_n of every step in contact (more than a step from either end) against
//    the reference's F_n at the same time since the touch, relative to the
//    largest F_n;
//  * the restitution and the contact duration against the reference's.
// And at the production dt = 1e-4 (Hooke: 20 steps per contact), min F_n >= 0
// with the limit and < 0 without.
//
// The reference's step h is t_c / 2e5 (RK4: halving it moves e and t_c by
// less than 1e-9 relative and min F_n by less than 1e-5; the clamp's kink and
// Hooke's jump of the damping force at the touch leave it accurate far below
// the tolerances).
//
// Tolerances (measured values, this build, in brackets): Hertz's force is
// continuous at the touch, so the library is second order: F_n history 5e-4
// of F_max (1.9e-4), min F_n 1e-3 relative (2.4e-4), e 2e-5 (5.9e-6), t_c
// 0.15 dt (0.090 dt: the contact starting and ending inside a step, as in
// hertz_history.cpp's head-on test). Hooke's damping force jumps to m_eff
// gamma_n v at the touch, which velocity Verlet places to within half a step
// (its impulse F dt is centred on the step): first order, e 2 gamma_n dt =
// 2.1e-3 (7.8e-4), t_c 0.75 dt (0.48 dt), F_n history 2e-3 of F_max (8.2e-4:
// that half-step shift times the force's rate omega F_max), min F_n 5e-3
// (1.3e-3: the last step in contact is within K_n v dt of the minimum
// -m_eff gamma_n |delta'|, 2.5e-3 of it).
//
// Bugs it catches: the clamp missing (limit on: min F_n < 0; e lower by 6e-4
// (Hertz, v = 0.3) to 0.19 (Hooke) of itself, 30 times the tolerance and
// more; F_n off by the attraction, 0.85 to 1.6 % of F_max for Hertz, 27 % for
// Hooke; no zero-force steps); the clamp applied without the flag (limit off:
// min F_n = 0, zero-force steps, e too high by as much); the clamp at the
// wrong place (the dashpot clamped at 0 instead of the force: never
// attractive, but no damping while separating: no zero-force steps, e 5 to 9 %
// high, t_c 27 to 44 dt long, for Hertz); the clamp in one law and not
// another (each law is run on its own).
BOOST_AUTO_TEST_CASE(normal_force_is_clamped_at_zero_with_limit_damping_only) {
    gtest::QuietWarnings quiet;
    auto run = [&]<class Law>(const char* name, Law*) {
        constexpr bool hertz = !std::is_same_v<Law, gf::contact::HookeHistory>;
        struct Tolerances {
            double f_hist, f_min, e, tc;
        };
        for (const double v : {0.3, 3.0}) {
            const Reference probe = reference_collision(hertz, false, v, 1e-8, {});
            const double dt = probe.duration / 2000, h = probe.duration / 2e5;
            const Tolerances tol =
                hertz ? Tolerances{5e-4, 1e-3, 2e-5, 0.15} : Tolerances{2e-3, 5e-3, 2 * gamma_n * dt, 0.75};
            for (const bool limit : {false, true}) {
                const Errors err = check_law<Law>(limit, v, dt, h);
                const Reference ref = reference_collision(hertz, limit, v, h, {});
                BOOST_TEST_MESSAGE(name << " v = " << v << " limit " << limit << ": min F_n " << err.lib_f_min
                                        << " (reference " << ref.f_min << ", max " << ref.f_max << "), F_n history "
                                        << err.f_hist << " of F_max, min F_n " << err.f_min << ", e " << err.e
                                        << " (reference " << ref.restitution << "), t_c " << err.tc << " dt (reference "
                                        << ref.duration << "), zero-force steps " << err.zero_steps
                                        << ", clamped stretch " << err.clamped << " dt (reference "
                                        << (ref.duration - ref.t_attractive) / dt << " dt)");
                BOOST_TEST_CONTEXT(name << " v = " << v << " limit_damping " << limit) {
                    if (limit) {
                        BOOST_TEST(err.lib_f_min >= 0.0);
                        BOOST_TEST(err.clamped < 2.0);
                    } else {
                        BOOST_TEST(err.lib_f_min < 0.0);
                        BOOST_TEST(err.zero_steps == 0);
                        BOOST_TEST(err.f_min < tol.f_min);
                    }
                    BOOST_TEST(err.f_hist < tol.f_hist);
                    BOOST_TEST(err.e < tol.e);
                    BOOST_TEST(err.tc < tol.tc);
                    // the production step: the clamp is exact at any step
                    const Collision coarse = library_collision(law_with_limit<Law>(limit), v, 1e-4, 0.5);
                    if (limit)
                        BOOST_TEST(coarse.f_min >= 0.0);
                    else
                        BOOST_TEST(coarse.f_min < 0.0);
                }
            }
        }
    };
    run("hertz", static_cast<gf::contact::Hertz*>(nullptr));
    run("hertz_history", static_cast<gf::contact::HertzHistory*>(nullptr));
    run("hooke_history", static_cast<gf::contact::HookeHistory*>(nullptr));
}

BOOST_AUTO_TEST_SUITE_END()
