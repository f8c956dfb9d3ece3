// contact::HertzHistory and HookeHistory against independent integrations of
// the same contact model written here (RK4 and a fine explicit scheme), the
// Hertz static balance, the Coulomb bound and energy conservation.
#define BOOST_TEST_MODULE contact
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using gf::BodyKind;
using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
using HookeSim = gf::Simulation<gf::shape::Disc, gf::contact::HookeHistory, gf::boundary::Box>;

namespace {

constexpr double K_n = 2.0e6, gamma_n = 1000.0;
const double disc_mass = std::numbers::pi / 2, disc_radius = std::numbers::sqrt2 / 2;

/// Reference: head-on Hertz contact of relative coordinate delta,
/// m_eff delta'' = -sqrt(R_eff delta) (K_n delta + m_eff gamma_n delta'),
/// RK4 with step h, the end found by linear interpolation of the last step.
struct HeadOn {
    double duration, restitution;
};
HeadOn reference_head_on(double v, double m_eff, double r_eff, double h) {
    auto acc = [&](double d, double dd) {
        if (d <= 0) return 0.0;
        return -std::sqrt(r_eff * d) * (K_n * d + m_eff * gamma_n * dd) / m_eff;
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

gf::SimulationDef free_space(double dt) {
    gf::SimulationDef def;
    def.dt = dt;
    def.gravity = 0;
    def.impact_speed = 3;
    return def;
}

}  // namespace

BOOST_AUTO_TEST_CASE(head_on_disc_disc_matches_reference_integration) {
    gtest::QuietWarnings quiet;
    const double m_eff = disc_mass / 2, r_eff = disc_radius / 2;
    for (double v : {0.01, 0.1, 1.0, 3.0}) {
        const HeadOn ref = reference_head_on(v, m_eff, r_eff, 1e-8);
        // DEM at about 4000 steps per contact: velocity Verlet's O(dt^2) error
        // and the linear interpolation of the contact ends stay below 1e-4.
        const double dt = ref.duration / 4000;
        const double gap = 0.01 * v * ref.duration;  // start just apart
        std::vector<BodyInit> b(2);
        b[0].x = -disc_radius - gap;
        b[0].vx = 0.5 * v;
        b[1].x = disc_radius + gap;
        b[1].vx = -0.5 * v;
        b[0].y = b[1].y = 5;
        DiscSim sim(free_space(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), b);
        auto overlap = [&] {
            const auto& B = sim.bodies();
            return 2 * disc_radius - std::hypot(B.x[0] - B.x[1], B.y[0] - B.y[1]);
        };
        double t_in = -1, t_out = -1, prev = overlap();
        for (int s = 0; s < 100000 && t_out < 0; ++s) {
            sim.step();
            const double now = overlap();
            const double t = sim.time();
            if (prev <= 0 && now > 0) t_in = t - dt * now / (now - prev);
            if (prev > 0 && now <= 0) t_out = t - dt * now / (now - prev);
            prev = now;
        }
        BOOST_REQUIRE(t_in >= 0 && t_out > t_in);
        sim.run(10);  // the bodies are apart: velocities are final
        const auto& B = sim.bodies();
        const double e = (B.vx[1] - B.vx[0]) / v;
        BOOST_TEST_MESSAGE("v = " << v << ": t_c " << t_out - t_in << " (ref " << ref.duration << "), e " << e
                                  << " (ref " << ref.restitution << ")");
        // 1e-3 relative: the bound; the discretisation error is ~1e-5.
        BOOST_TEST(gtest::rel(t_out - t_in, ref.duration) < 1e-3);
        BOOST_TEST(gtest::rel(e, ref.restitution) < 1e-3);
        // momentum is conserved to round-off (equal and opposite pair forces)
        BOOST_TEST(std::fabs(B.vx[0] + B.vx[1]) < 1e-14);
    }
}

BOOST_AUTO_TEST_CASE(contact_time_estimate_matches_undamped_reference) {
    // t_c = 3.218 (m/(K sqrt R))^(2/5) v^(-1/5) is the *undamped* Hertz time:
    // compare with the RK4 reference at gamma_n = 0 through the law's formula.
    gf::contact::HertzHistory law;
    const double m_eff = disc_mass / 2, r_eff = disc_radius / 2, v = 1.0;
    // undamped RK4: integrate delta'' = -K sqrt(R) delta^1.5 / m
    double d = 0, dd = v, t = 0;
    const double h = 1e-8;
    auto acc = [&](double x) { return x <= 0 ? 0.0 : -K_n * std::sqrt(r_eff) * x * std::sqrt(x) / m_eff; };
    for (;;) {
        const double k1d = dd, k1v = acc(d);
        const double k2d = dd + 0.5 * h * k1v, k2v = acc(d + 0.5 * h * k1d);
        const double k3d = dd + 0.5 * h * k2v, k3v = acc(d + 0.5 * h * k2d);
        const double k4d = dd + h * k3v, k4v = acc(d + h * k3d);
        const double nd = d + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
        dd += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
        if (nd <= 0 && t > 0) {
            t += d / (d - nd) * h;
            break;
        }
        d = nd;
        t += h;
    }
    // 1e-4: the constant 3.2181 is given to five digits
    BOOST_TEST(gtest::rel(law.contact_time(m_eff, r_eff, v), t) < 1e-4);
}

BOOST_AUTO_TEST_CASE(disc_resting_on_base_hertz_and_hooke_static_overlap) {
    gf::SimulationDef def;
    def.gravity = 1;
    const double delta_hertz = std::pow(disc_mass * 1.0 / (K_n * std::sqrt(disc_radius)), 2.0 / 3.0);
    const double delta_hooke = disc_mass * 1.0 / K_n;
    std::vector<BodyInit> b(1);
    b[0].y = disc_radius - 0.9 * delta_hertz;  // near the balance, at rest
    DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    sim.run(100000);  // 10 time units: the damping rate sqrt(R delta) gamma_n / 2 ~ 4 decays 1e-17
    const double delta = disc_radius - sim.bodies().y[0];
    BOOST_TEST_MESSAGE("Hertz static overlap " << delta << " (balance " << delta_hertz << ")");
    // 1e-6 relative: the bound; the residual oscillation has decayed far below it
    BOOST_TEST(gtest::rel(delta, delta_hertz) < 1e-6);

    b[0].y = disc_radius - 0.9 * delta_hooke;
    HookeSim hooke(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    hooke.run(20000);  // damping rate gamma_n / 2 = 500: fully decayed
    BOOST_TEST(gtest::rel(disc_radius - hooke.bodies().y[0], delta_hooke) < 1e-6);
}

namespace {
/// Reference for a disc hitting the base y = 0: the continuous model (spring
/// xi' = v_t, capped at Coulomb) integrated with a fine explicit scheme,
/// written independently of the library. Returns (vx, vy, omega) after rebound.
std::array<double, 3> reference_oblique(double vx0, double vy0, double w0, double h) {
    const double M = disc_mass, I = disc_mass * disc_radius * disc_radius / 2, R = disc_radius;
    const double Kt = 2.45e6, gt = 1000.0, mu = 0.5;
    double y = R, vy = vy0, vx = vx0, w = w0, xi = 0;
    bool touched = false;
    for (;;) {
        const double d = R - y;
        double fn = 0, ft = 0;
        if (d > 0) {
            touched = true;
            const double hz = std::sqrt(R * d);
            fn = hz * (K_n * d - M * gamma_n * vy);
            const double vt = vx + R * w;
            xi += vt * h;
            ft = -hz * (Kt * xi + M * gt * vt);
            if (std::fabs(ft) > mu * std::fabs(fn)) {
                ft = std::copysign(mu * std::fabs(fn), ft);
                xi = (-ft / hz - M * gt * vt) / Kt;
            }
        } else if (touched) {
            return {vx, vy, w};
        } else {
            xi = 0;
        }
        // symplectic Euler
        vy += h * fn / M;
        vx += h * ft / M;
        w += h * R * ft / I;
        y += h * vy;
    }
}
}  // namespace

BOOST_AUTO_TEST_CASE(oblique_impact_on_wall_coulomb_bound_and_rebound) {
    gtest::QuietWarnings quiet;
    // sliding (vt >> vn), mixed and sticking-then-rolling impacts, with and without spin
    const std::array<std::array<double, 3>, 4> cases{
        {{1.0, -1.0, 0.0}, {0.2, -1.0, 0.0}, {0.05, -1.0, 0.0}, {0.3, -0.5, -2.0}}};
    for (const auto& c : cases) {
        const double dt = 2e-6;  // ~5000 steps per contact
        std::vector<BodyInit> b(1);
        b[0].y = disc_radius + 1e-4;
        b[0].vx = c[0];
        b[0].vy = c[1];
        b[0].omega = c[2];
        gf::SimulationDef def = free_space(dt);
        DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        double worst = 0;
        bool touched = false;
        for (int s = 0; s < 200000; ++s) {
            sim.step();
            const auto& B = sim.bodies();
            const double fn = B.fy[0], ft = B.fx[0];  // the base is the only contact
            if (fn != 0) {
                touched = true;
                worst = std::max(worst, std::fabs(ft) - 0.5 * std::fabs(fn));
                BOOST_TEST(std::fabs(ft) <= 0.5 * std::fabs(fn) * (1 + 1e-12));
            }
            if (touched && B.y[0] > disc_radius + 1e-3) break;
        }
        const auto ref = reference_oblique(c[0], c[1], c[2], dt / 50);
        const auto& B = sim.bodies();
        BOOST_TEST_MESSAGE("impact (" << c[0] << ", " << c[1] << ", " << c[2] << "): vx " << B.vx[0] << " ref "
                                      << ref[0] << ", vy " << B.vy[0] << " ref " << ref[1] << ", w " << B.omega[0]
                                      << " ref " << ref[2]);
        // tolerance: the history update is first order in dt (xi += v_t dt at the
        // half-step velocity); at dt = t_c/5000 both schemes agree to ~1e-4 of
        // the impact speed, so 2e-3 of it bounds the difference with margin.
        const double scale = std::hypot(c[0], c[1]);
        BOOST_TEST(std::fabs(B.vx[0] - ref[0]) < 2e-3 * scale);
        BOOST_TEST(std::fabs(B.vy[0] - ref[1]) < 2e-3 * scale);
        BOOST_TEST(std::fabs(B.omega[0] - ref[2]) * disc_radius < 2e-3 * scale);
    }
}

BOOST_AUTO_TEST_CASE(energy_is_conserved_without_damping_and_friction) {
    // 64 discs with random velocities in a box under gravity, Hertz without
    // damping or friction: E = kinetic + gravitational + elastic (normal springs).
    gf::SimulationDef def;
    def.dt = 1e-4;
    def.impact_speed = 2;
    gf::contact::HertzHistory law;
    law.params.gamma_n = law.params.gamma_t = 0;
    law.params.mu = 0;
    law.params.k_t = 0;
    std::vector<BodyInit> b;
    gf::Random rng(7);
    for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 8; ++j) {
            BodyInit s;
            s.x = -7 + 2.0 * i;
            s.y = 1 + 2.0 * j;
            s.vx = rng.uniform(-1, 1);
            s.vy = rng.uniform(-1, 1);
            s.omega = rng.uniform(-1, 1);
            b.push_back(s);
        }
    DiscSim sim(def, {}, law, gf::boundary::Box({-8.5, 8.5, 0, 20}), b);
    auto energy = [&] { return sim.kinetic_energy() + sim.potential_energy() + sim.elastic_energy(); };
    const double e0 = energy();
    double worst = 0;
    for (int s = 0; s < 100; ++s) {
        sim.run(1000);
        worst = std::max(worst, std::fabs(energy() - e0) / e0);
    }
    const auto [pairs, walls] = sim.contact_counts();
    BOOST_TEST_MESSAGE("energy drift over 1e5 steps: " << worst << " (E0 = " << e0 << "), rebuilds "
                                                       << sim.rebuild_count() << ", contacts " << pairs << "+"
                                                       << walls);
    // Velocity Verlet is symplectic: no secular drift, only an O((dt/t_c)^2)
    // error while contacts are open (t_c/dt ~ 100 here); 1e-4 of E bounds it.
    BOOST_TEST(worst < 1e-4);
}

BOOST_AUTO_TEST_CASE(bad_parameters_are_rejected_with_their_value) {
    std::vector<BodyInit> b(1);
    b[0].y = 2;
    gf::SimulationDef def;
    def.dt = 0;
    gtest::expect_error([&] { DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"time step dt", "0"});
    def.dt = -1e-4;
    gtest::expect_error([&] { DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"dt", "-0.0001"});
    def = {};
    gf::shape::Disc bad;
    bad.disc.diameter = -1;
    gtest::expect_error([&] { DiscSim(def, bad, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"disc diameter", "-1"});
    bad.disc.diameter = 1;
    bad.disc.density = 0;
    gtest::expect_error([&] { DiscSim(def, bad, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"disc density", "0"});
    gf::contact::HertzHistory law;
    law.params.k_n = std::nan("");
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, law, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"hertz_history k_n", "nan"});
    law = {};
    law.params.mu = -0.1;
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, law, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"hertz_history mu", "-0.1"});
    b[0].x = 7;
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"body 0", "outside the container", "x = 7"});
    b[0].x = 0;
    b[0].vy = std::numeric_limits<double>::quiet_NaN();
    gtest::expect_error([&] { DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"body 0 vy", "nan"});
    b[0].vy = 0;
    def.dt = 5e-3;  // t_c ~ 7e-3 at the free-fall speed: 1.4 steps per contact
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"time step dt = 0.005", "steps"});
    gtest::expect_error([&] { gf::boundary::Box({5, -5, 0, 5}); }, {"box x_max", "-5"});
}

BOOST_AUTO_TEST_CASE(time_step_close_to_contact_time_warns) {
    gtest::QuietWarnings quiet;
    const int before = gtest::QuietWarnings::count();
    std::vector<BodyInit> b(1);
    b[0].y = 2;
    gf::SimulationDef def;
    def.dt = 5e-4;  // ~14 steps per contact at the free-fall speed from 5: warns, does not fail
    DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    BOOST_TEST(gtest::QuietWarnings::count() == before + 1);
    BOOST_TEST(sim.contact_time_estimate() > 0.0);
}

BOOST_AUTO_TEST_CASE(a_run_that_goes_wrong_stops_and_says_where) {
    gtest::QuietWarnings quiet;
    // 1. a disc thrown at a side wall so fast that it crosses the wall within one
    // step (1 d per step; the time-step check only knows the free-fall speed):
    // the guard at the next rebuild names the body, the step and the position
    {
        std::vector<BodyInit> b(1);
        b[0].x = 4.2;
        b[0].y = 2;
        b[0].vx = 1.0e4;
        DiscSim sim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        gtest::expect_error<gf::numerical_error>([&] { sim.run(10); },
                                                 {"body 0", "escaped through a wall", "in step 1 ", "x = 5.2"});
    }
    // 2. a time step far too large for the stiffness (the check lowered on
    // purpose to 0.1 steps per contact): two discs pressed together blow up;
    // the run stops with a numerical_error at the first rebuild after it,
    // within the first steps, never silently
    {
        std::vector<BodyInit> b(2);
        b[0].x = -0.6;
        b[1].x = 0.6;
        b[0].y = b[1].y = 2;
        gf::SimulationDef def;
        def.dt = 0.02;
        def.min_steps_per_contact = 0.1;
        DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        std::int64_t steps = 0;
        try {
            for (; steps < 100; ++steps) sim.step();
        } catch (const gf::numerical_error& e) {
            const std::string msg = e.what();
            BOOST_TEST_MESSAGE("stopped after " << steps << " steps: " << msg);
            BOOST_TEST(msg.find("body ") != std::string::npos);
            BOOST_TEST(msg.find("in step") != std::string::npos);
        }
        BOOST_TEST(steps < 100);  // it stopped
    }
}
