#define BOOST_TEST_MODULE user_law
// How a user unit-tests a contact law of their own (examples/linear_dashpot_law.hpp):
// first the policy alone (its force on given kinematics, its checks), then in
// a Simulation against the law's exact solution. Only public headers.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/simulation.hpp>

#include "../examples/linear_dashpot_law.hpp"
#include "support.hpp"

namespace gf = grainflow;

BOOST_AUTO_TEST_CASE(the_policy_alone_gives_its_formula_and_checks_its_parameters) {
    user::LinearDashpot law{.k_n = 1000, .gamma_n = 10};
    gf::contact::Kinematics k;
    k.nx = 0.6;
    k.ny = 0.8;
    k.overlap = 0.01;
    k.m_eff = 0.5;
    k.vn = -2;  // approaching
    std::array<double, 0> h{};
    const gf::contact::Force f = law.force(k, 1e-4, h);
    // 1000 * 0.01 + 0.5 * 10 * 2 = 20, and nothing tangential: exact in doubles
    BOOST_TEST(f.fn == 20.0);
    BOOST_TEST(f.ftx == 0.0);
    BOOST_TEST(f.fty == 0.0);
    gtest::expect_error([] { user::LinearDashpot{.k_n = -1}.validate(); }, {"linear_dashpot k_n", "-1"});
    gtest::expect_error([] { user::LinearDashpot{.gamma_n = -0.5}.validate(); }, {"linear_dashpot gamma_n", "-0.5"});
    // a Simulation runs validate() before any work
    using Sim = gf::Simulation<gf::shape::Disc, user::LinearDashpot, gf::boundary::Box>;
    std::vector<gf::BodyInit> b(1);
    b[0].y = 5;
    gtest::expect_error([&] { Sim({}, {}, user::LinearDashpot{.k_n = 0}, gf::boundary::Box({-5, 5, 0, 10}), b); },
                        {"linear_dashpot k_n", "0"});
}

namespace {
struct Collision {
    double e = 0, duration = 0, momentum = 0, m_eff = 0;
};

/// Two discs, no gravity, approaching at relative speed 2, stepped at dt until they part.
Collision collide(const user::LinearDashpot& law, double dt) {
    using Sim = gf::Simulation<gf::shape::Disc, user::LinearDashpot, gf::boundary::Box>;
    std::vector<gf::BodyInit> b(2);
    b[0].x = -0.75;  // the study's discs: diameter sqrt(2), so a gap of 0.086
    b[0].vx = 1;
    b[1].x = 0.75;
    b[1].vx = -1;
    b[0].y = b[1].y = 5;
    gf::SimulationDef def;
    def.gravity = 0;
    def.dt = dt;
    def.impact_speed = 2;
    Sim sim(def, {}, law, gf::boundary::Box({-5, 5, 0, 10}), b);
    const double contact = 2 * sim.bodies().radius[0];
    auto touching = [&] { return std::fabs(sim.bodies().x[1] - sim.bodies().x[0]) < contact; };
    auto vx = [&](int id) {
        const auto& B = sim.bodies();
        return B.id[0] == id ? B.vx[0] : B.vx[1];
    };
    double t_in = -1, t_out = -1;
    for (long s = 0; s < 100000 && t_out < 0; ++s) {
        const bool before = touching();
        sim.step();
        if (!before && touching()) t_in = sim.time();
        if (before && !touching()) t_out = sim.time();
    }
    BOOST_REQUIRE(t_in > 0);
    BOOST_REQUIRE(t_out > t_in);
    return {(vx(1) - vx(0)) / 2.0, t_out - t_in, vx(0) + vx(1), 0.5 * sim.bodies().mass[0]};
}
}  // namespace

BOOST_AUTO_TEST_CASE(a_head_on_collision_has_the_exact_restitution_and_duration) {
    // the overlap is a damped oscillator, so the exit speed is e times the
    // entry speed and the contact lasts t_c (examples/linear_dashpot_law.hpp).
    // Velocity Verlet with a velocity-dependent force is first order in dt
    // (the damping sees the half-step velocity), and where in a step the
    // contact starts and ends moves the error about: its scale is
    // gamma_n dt / 2 (5e-4 at dt = 1e-5), measured 2.9e-4 at dt and 1.4e-5 at
    // dt / 2. Tolerance: that scale at each dt. A law with a wrong sign or a
    // factor 2 in its damping misses e by 0.1 or more
    const user::LinearDashpot law{.k_n = 2e5, .gamma_n = 100};
    const double dt = 1e-5;  // t_c / 620
    const Collision c1 = collide(law, dt), c2 = collide(law, dt / 2);
    const double exact = law.restitution(c1.m_eff);
    BOOST_TEST_MESSAGE("e(dt) - exact = " << c1.e - exact << ", e(dt/2) - exact = " << c2.e - exact);
    BOOST_TEST(std::fabs(c1.e - exact) < 0.5 * law.gamma_n * dt, "e = " << c1.e << ", exact " << exact);
    BOOST_TEST(std::fabs(c2.e - exact) < 0.25 * law.gamma_n * dt, "e(dt/2) = " << c2.e << ", exact " << exact);
    // the contact is detected within a step at each end: |error| <= 2 dt
    const double tc = law.contact_time(c1.m_eff, 0.0, 2);
    BOOST_TEST(std::fabs(c1.duration - tc) <= 2 * dt, "t_c = " << c1.duration << ", exact " << tc);
    // momentum is conserved to round-off (a force and its opposite)
    BOOST_TEST(std::fabs(c1.momentum) < 1e-12);
}
