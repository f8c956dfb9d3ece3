// contact::Hertz (frictionless, no history) against an independent RK4
// integration of the same normal force written here; no tangential force in an
// oblique hit; energy conserved without damping; no history columns stored.
// (Part of the `contact` test module: BOOST_TEST_MODULE is in hertz_history.cpp.)
#include <array>
#include <cmath>
#include <filesystem>
#include <string>
#include <numbers>
#include <tuple>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using FrictionlessSim = gf::Simulation<gf::shape::Disc, gf::contact::Hertz, gf::boundary::Box>;
using FrictionSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;

namespace {

const double mass = std::numbers::pi / 2, radius = std::numbers::sqrt2 / 2;  // the study's disc

gf::SimulationDef no_gravity(double dt) {
    gf::SimulationDef def;
    def.dt = dt;
    def.gravity = 0;
    def.impact_speed = 3;
    return def;
}

/// Independent reference: m_eff delta'' = -sqrt(R_eff delta) (k_n delta + m_eff
/// gamma_n delta'), RK4 of step h from first touch at speed v; the end of the
/// contact by linear interpolation of the last step. Returns {t_c, e}.
std::array<double, 2> rk4_head_on(double v, double k_n, double gamma_n, double m_eff, double r_eff, double h) {
    auto acc = [&](double d, double dd) {
        return d <= 0 ? 0.0 : -std::sqrt(r_eff * d) * (k_n * d + m_eff * gamma_n * dd) / m_eff;
    };
    double d = 0, dd = v, t = 0;
    for (;;) {
        const double k1d = dd, k1v = acc(d, dd);
        const double k2d = dd + 0.5 * h * k1v, k2v = acc(d + 0.5 * h * k1d, dd + 0.5 * h * k1v);
        const double k3d = dd + 0.5 * h * k2v, k3v = acc(d + 0.5 * h * k2d, dd + 0.5 * h * k2v);
        const double k4d = dd + h * k3v, k4v = acc(d + h * k3d, dd + h * k3v);
        const double nd = d + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
        const double ndd = dd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
        if (nd <= 0 && t > 0) return {t + d / (d - nd) * h, -ndd / v};
        d = nd;
        dd = ndd;
        t += h;
    }
}

/// Two discs approaching along x at relative speed v (first touch in step 10 +
/// phase), optionally offset in y by `offset` (an oblique hit) and spinning.
std::vector<BodyInit> pair_of_discs(double v, double dt, double phase, double offset = 0, double spin = 0) {
    const double gap_x = std::sqrt(4 * radius * radius - offset * offset);  // centre distance along x at touch
    const double gap = 0.5 * v * dt * (10 + phase);
    std::vector<BodyInit> b(2);
    b[0].x = -0.5 * gap_x - gap;
    b[1].x = 0.5 * gap_x + gap;
    b[0].y = 5 - 0.5 * offset;
    b[1].y = 5 + 0.5 * offset;
    b[0].vx = 0.5 * v;
    b[1].vx = -0.5 * v;
    b[0].omega = spin;
    b[1].omega = -0.5 * spin;
    return b;
}

/// Runs a collision to its end (+10 steps); returns {t_c, e along x}.
template <class Sim>
std::array<double, 2> collide(Sim& sim, double v) {
    const double dt = sim.def().dt;
    auto overlap = [&] {
        const auto& B = sim.bodies();
        return 2 * radius - std::hypot(B.x[0] - B.x[1], B.y[0] - B.y[1]);
    };
    double t_in = -1, t_out = -1, prev = overlap();
    for (int s = 0; s < 1000000 && t_out < 0; ++s) {
        sim.step();
        const double now = overlap(), t = sim.time();
        if (prev <= 0 && now > 0) t_in = t - dt * now / (now - prev);
        if (prev > 0 && now <= 0) t_out = t - dt * now / (now - prev);
        prev = now;
    }
    BOOST_REQUIRE(t_in >= 0 && t_out > t_in);
    sim.run(10);
    const auto& B = sim.bodies();
    return {t_out - t_in, (B.vx[1] - B.vx[0]) / v};
}

}  // namespace

// No history columns: the law asks for none, and the contact lists hold none.
// Catches a ContactList that keeps (and so stores, carries over at rebuilds
// and checkpoints) history storage for a law with history_size = 0.
BOOST_AUTO_TEST_CASE(frictionless_hertz_lists_hold_no_history) {
    static_assert(gf::contact::Hertz::history_size == 0);
    static_assert(std::tuple_size_v<decltype(FrictionlessSim{no_gravity(1e-5), {}, {}, gf::boundary::Box(),
                                                             pair_of_discs(1, 1e-5, 0)}
                                                 .pair_list()
                                                 .history)> == 0);
    FrictionlessSim sim(no_gravity(1e-5), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), pair_of_discs(1.0, 1e-5, 0));
    sim.run(20);
    BOOST_TEST(sim.pair_list().size() == 1u);  // the pair is listed (within the skin) ...
    BOOST_TEST(sim.pair_list().history.size() == 0u);  // ... with no history column
}

// Head-on collision against the RK4 reference (h = 1e-8; the same reference as
// hertz_history.cpp's, which shows halving h changes t_c and e by < 1e-10), at
// dt = t_c/4000, four phases of the first touch, speeds 0.1 and 1, the study's
// k_n and gamma_n.
// Tolerances: t_c within 0.15 dt (the error is first order, the contact starting
// and ending inside a step: HertzHistory's measured worst is 0.099 dt); e within
// 5e-6 (HertzHistory's measured worst at t_c/4000: 2.8e-6).
// Bug it catches: a wrong normal force (stiffness, the sqrt(R delta) factor on the
// damping, m_eff, a sign) moves e by > 1e-3 and t_c by percents.
BOOST_AUTO_TEST_CASE(frictionless_head_on_matches_rk4) {
    gtest::QuietWarnings quiet;
    const gf::contact::Hertz law;
    for (double v : {0.1, 1.0}) {
        const auto ref = rk4_head_on(v, law.params.k_n, law.params.gamma_n, mass / 2, radius / 2, 1e-8);
        const double dt = ref[0] / 4000;
        for (int k = 0; k < 4; ++k) {
            FrictionlessSim sim(no_gravity(dt), {}, law, gf::boundary::Box({-10, 10, 0, 10}),
                                pair_of_discs(v, dt, k / 4.0));
            const auto lib = collide(sim, v);
            BOOST_TEST_MESSAGE("v " << v << " phase " << k / 4.0 << ": t_c " << lib[0] << " (ref " << ref[0]
                                    << "), e " << lib[1] << " (ref " << ref[1] << ")");
            BOOST_TEST(std::fabs(lib[0] - ref[0]) < 0.15 * dt);
            BOOST_TEST(gtest::rel(lib[1], ref[1]) < 5e-6);
        }
    }
}

// Head-on, the normal force is HertzHistory's term by term (no tangential
// motion, so HertzHistory's tangential part is zero): the two laws give the same
// bits. Catches a normal force that drifts from HertzHistory's (the laws
// document the same expression).
BOOST_AUTO_TEST_CASE(frictionless_head_on_same_bits_as_hertz_history) {
    const double dt = 1e-5;
    FrictionlessSim a(no_gravity(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), pair_of_discs(1.0, dt, 0.3));
    FrictionSim b(no_gravity(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), pair_of_discs(1.0, dt, 0.3));
    a.run(2000);
    b.run(2000);
    for (std::size_t k = 0; k < 2; ++k) {
        BOOST_TEST(a.bodies().x[k] == b.bodies().x[k]);
        BOOST_TEST(a.bodies().vx[k] == b.bodies().vx[k]);
    }
    BOOST_TEST(a.bodies().vx[0] < 0.0);  // they did collide (and bounced)
}

// Oblique hit (offset 0.8 of the diameter, spinning discs): no tangential force,
// so the torque is exactly zero and the spins keep their bits; every step the
// contact force on a disc is along the line of centres (|F x n| / |F| < 1e-12:
// the normal is recomputed from the same positions, rounding only).
// Against it, HertzHistory in the same hit changes the first disc's spin by
// 0.026 (measured; checked > 0.01 below), so the test can tell the laws apart. Bug it catches: a
// tangential term or torque left in the frictionless law or its scatter.
BOOST_AUTO_TEST_CASE(frictionless_oblique_hit_has_no_tangential_force) {
    gtest::QuietWarnings quiet;
    const double dt = 1e-5, v = 1.0, spin = 2.0;
    const auto init = pair_of_discs(v, dt, 0.5, 0.8 * 2 * radius, spin);
    FrictionlessSim sim(no_gravity(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), init);
    double worst = 0;
    int touching_steps = 0;
    for (int s = 0; s < 3000; ++s) {
        sim.step();
        const auto& B = sim.bodies();
        const double fx = B.fx[0], fy = B.fy[0], f = std::hypot(fx, fy);
        if (f == 0) continue;
        ++touching_steps;
        const double nx = B.x[0] - B.x[1], ny = B.y[0] - B.y[1], n = std::hypot(nx, ny);
        worst = std::max(worst, std::fabs(fx * ny - fy * nx) / (f * n));
        BOOST_TEST(B.torque[0] == 0.0);
        BOOST_TEST(B.torque[1] == 0.0);
    }
    BOOST_TEST_MESSAGE("oblique: " << touching_steps << " steps in contact, worst |F x n|/|F| " << worst);
    BOOST_TEST(touching_steps > 10);  // the discs did touch
    BOOST_TEST(worst < 1e-12);
    BOOST_TEST(sim.bodies().omega[0] == spin);
    BOOST_TEST(sim.bodies().omega[1] == -0.5 * spin);

    FrictionSim fr(no_gravity(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), init);
    fr.run(3000);
    BOOST_TEST(std::fabs(fr.bodies().omega[0] - spin) > 0.01);  // friction does change it
}

// No damping (gamma_n = 0): the kinetic energy after an oblique hit equals the
// one before to 1e-7 relative (velocity Verlet, dt = 1e-5, about 1200 steps in
// contact: measured -2.0e-8, the first-order error of a contact starting and
// ending inside a step), and kinetic + elastic energy stays within 5e-6 of it at
// every step (measured at most 5.5e-7; margins of 5 and 9).
// Bug it catches: any dissipation or energy gain in the law or the integration
// (a damping term left on, a force not derived from normal_energy: a wrong
// factor makes the energy during contact wrong by that factor).
BOOST_AUTO_TEST_CASE(frictionless_undamped_conserves_energy) {
    gtest::QuietWarnings quiet;
    gf::contact::Hertz law;
    law.params.gamma_n = 0;
    const double dt = 1e-5, v = 1.0;
    FrictionlessSim sim(no_gravity(dt), {}, law, gf::boundary::Box({-10, 10, 0, 10}),
                        pair_of_discs(v, dt, 0.5, 0.5 * 2 * radius, 1.0));
    const double e0 = sim.kinetic_energy();
    double worst = 0;
    for (int s = 0; s < 3000; ++s) {
        sim.step();
        worst = std::max(worst, gtest::rel(sim.kinetic_energy() + sim.elastic_energy(), e0));
    }
    const double e1 = sim.kinetic_energy();
    BOOST_TEST_MESSAGE("undamped: KE after / before - 1 = " << e1 / e0 - 1 << ", worst during " << worst);
    BOOST_TEST(sim.elastic_energy() == 0.0);  // apart again
    BOOST_TEST(gtest::rel(e1, e0) < 1e-7);
    BOOST_TEST(worst < 5e-6);
    BOOST_TEST(sim.bodies().vx[0] < 0.0);  // they did collide: the left disc bounced back
}

// Bad input: the law names the quantity and its value before any work.
BOOST_AUTO_TEST_CASE(frictionless_bad_parameters_are_named) {
    gf::contact::Hertz law;
    law.params.k_n = -1;
    gtest::expect_error([&] { law.validate(); }, {"hertz k_n", "-1"});
    law.params.k_n = 1;
    law.params.gamma_n = -2;
    gtest::expect_error([&] { law.validate(); }, {"hertz gamma_n", "-2"});
}

// A checkpoint of a law with no history: save, load into a new simulation and
// continue gives the same bits as running straight on (a collision in progress
// at the save), and a HertzHistory simulation refuses it, naming the law.
// Bug it catches: a payload that assumes history columns (history_size 0 writes
// and reads none) or loses the law's parameters.
BOOST_AUTO_TEST_CASE(frictionless_checkpoint_round_trip) {
    const double dt = 1e-5;
    const auto init = pair_of_discs(1.0, dt, 0.5, 0.3, 1.0);
    FrictionlessSim straight(no_gravity(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), init);
    straight.run(300);  // in contact: first touch near step 10, about 1100 steps of contact
    BOOST_REQUIRE(straight.contact_counts().first == 1u);
    const std::string path = gtest::temp_path("hertz_frictionless.ckpt");
    straight.save(path);
    FrictionlessSim resumed(no_gravity(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), init);
    resumed.load(path);
    straight.run(500);
    resumed.run(500);
    for (std::size_t k = 0; k < 2; ++k) {
        BOOST_TEST(resumed.bodies().x[k] == straight.bodies().x[k]);
        BOOST_TEST(resumed.bodies().vy[k] == straight.bodies().vy[k]);
    }
    FrictionSim other(no_gravity(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), init);
    gtest::expect_error([&] { other.load(path); }, {"hertz"});
    std::filesystem::remove(path);
}
