// The run's guard (detail/guard_checks.hpp): runs driven on purpose into a
// time step too large for the contacts, a NaN in a velocity and in a force, an
// overlap too deep, a body too fast, and energy from nowhere; each must stop
// with grainflow::numerical_error that names the body, the step and the cause,
// and a run that does not throw must not hold NaN. And the guard must not
// fire on a stable run close to the limit.
#define BOOST_TEST_MODULE stability
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <grainflow/guarded_run.hpp>

#include "scenes.hpp"
#include "support.hpp"

using namespace stab;

namespace {

/// 150 discs falling into a box 16 wide, then run at dt = f t_c (t_c the
/// time-step check's estimate, free fall from the box top, 11 sqrt(g d)) in
/// chunks of half a time unit for up to 30 time units. Returns the guard's
/// message ("" if it did not fire) and checks after every chunk that returned
/// that the state is finite: a run either stops or holds no NaN.
std::string run_at_step_factor(double f, double k_n, double& ke_end, double& t_end) {
    gtest::QuietWarnings quiet;  // steps below min_steps_per_contact warn
    gf::contact::HertzHistory law;
    law.params.k_n = k_n;
    law.params.k_t = 1.225 * k_n;
    gf::SimulationDef def;
    def.min_steps_per_contact = 0.01;  // let the check accept any of these steps
    def.dt = 1e-5;
    DiscBox sim(def, {}, law, gf::boundary::Box(gf::boundary::Rect{-8, 8, 0, 60}), disc_fill(150, 8, 40));
    sim.set_time_step(f * sim.contact_time_estimate());
    const auto chunk = static_cast<std::int64_t>(0.5 / sim.def().dt);
    std::string msg;
    try {
        while (sim.time() < 30) {
            sim.run(chunk);
            BOOST_TEST_REQUIRE(finite_state(sim), "a run at f = " << f << " returned a non-finite state");
        }
    } catch (const gf::numerical_error& e) {
        msg = e.what();
    }
    ke_end = sim.kinetic_energy_per_body();
    t_end = sim.time();
    return msg;
}

}  // namespace

// Measured when this test was written (CHANGELOG.md): at the study's k_n = 2e6 and at 100 times
// it, the run is stable up to dt = 0.4 t_c and goes unstable from 0.5 t_c
// (the guard stops it at t = 3.7 and 3.2); velocity Verlet on a linear
// spring is stable below dt = (2 / pi) t_c = 0.64 t_c, and the Hertz spring
// is stiffer at the deepest overlap than its mean, so a somewhat smaller
// fraction is expected. The bug this catches: a guard that lets a blown-up
// run go on (NaN or bodies flying about), or one that fires on a stable run.
BOOST_AUTO_TEST_CASE(too_large_a_step_stops_with_the_cause) {
    for (double k_n : {2e6, 2e8}) {
        double ke = 0, t = 0;
        // stable, just below the measured limit: no error, and the bed settles
        // (1e-4 M g d per body: the 150 discs are at rest to the eye after 30 units)
        BOOST_TEST(run_at_step_factor(0.4, k_n, ke, t).empty());
        BOOST_TEST(ke < 1e-3);
        // 0.6 t_c (1.3 times the onset) and 2 t_c (4.4 times it): stopped
        for (double f : {0.6, 2.0}) {
            const std::string msg = run_at_step_factor(f, k_n, ke, t);
            BOOST_TEST_MESSAGE("k_n = " << k_n << ", dt = " << f << " t_c: stopped at t = " << t << ": "
                                        << msg.substr(0, 160));
            BOOST_TEST_REQUIRE(!msg.empty(), "k_n = " << k_n << ", f = " << f << ": the unstable run did not stop");
            BOOST_TEST(t < 10.0);  // caught while it blows up (at 2.3 and 1.4 time units, measured), not at the end
            for (const char* frag : {" in step ", " (t = ", "dt = ", "reduce dt below t_c / max(5, min_steps_per_contact) = "})
                BOOST_TEST(msg.find(frag) != std::string::npos, "'" << msg << "' lacks '" << frag << "'");
            // it names a body or two
            BOOST_TEST((msg.find("body ") != std::string::npos || msg.find("bodies ") != std::string::npos), msg);
        }
    }
}

// A NaN written into one body's velocity is caught at the next step's guard
// (the drift makes its position NaN, which forces a rebuild), with that body's
// id. The bug: a NaN that spreads silently, or a message naming another body.
BOOST_AUTO_TEST_CASE(nan_velocity_names_the_body) {
    DiscBox sim({}, {}, {}, gf::boundary::Box(gf::boundary::Rect{-8, 8, 0, 60}), disc_fill(100, 8, 30));
    sim.run(2000);
    const std::size_t b = 37;
    const std::int64_t id = sim.bodies().id[b];
    const_cast<gf::Bodies&>(sim.bodies()).vx[b] = std::numeric_limits<double>::quiet_NaN();  // no edit API: a test's hack
    const std::int64_t step = sim.step_count();
    gtest::expect_error<gf::numerical_error>(
        [&] { sim.step(); },
        {"body " + std::to_string(id) + " has a non-finite state in step " + std::to_string(step + 1), "vx = nan"});
}

// A law whose force is NaN in one call: the two bodies of that contact get NaN
// forces, then NaN velocities, then NaN positions in the next step, which the
// guard catches there, naming one of the two (and they are the only NaN bodies).
BOOST_AUTO_TEST_CASE(nan_force_is_caught_at_the_next_step) {
    using Sim = gf::Simulation<gf::shape::Disc, PoisonedHertz, gf::boundary::Box>;
    PoisonedHertz law;
    Sim sim({}, {}, law, gf::boundary::Box(gf::boundary::Rect{-8, 8, 0, 60}), disc_fill(100, 8, 30));
    sim.run(60000);  // the bed has formed: contacts everywhere
    BOOST_TEST_REQUIRE(sim.contact_counts().first > 20u);  // 31: the 57th touching call comes within a few steps
    law.shared->calls_left = 57;
    std::int64_t fired_in = -1;
    std::string msg;
    try {
        for (int s = 0; s < 10; ++s) {
            sim.step();
            if (law.shared->fired && fired_in < 0) fired_in = sim.step_count();
        }
    } catch (const gf::numerical_error& e) {
        msg = e.what();
    }
    BOOST_TEST_REQUIRE(fired_in > 0);
    BOOST_TEST_REQUIRE(!msg.empty());
    BOOST_TEST(msg.find("in step " + std::to_string(fired_in + 1) + " ") != std::string::npos, msg);
    std::vector<std::int64_t> nan_ids;
    const auto& B = sim.bodies();
    for (std::size_t b = 0; b < B.size(); ++b)
        if (!std::isfinite(B.x[b])) nan_ids.push_back(B.id[b]);
    BOOST_TEST_REQUIRE(nan_ids.size() == 2u);  // the two bodies of the poisoned contact, no more yet
    BOOST_TEST((msg.find("body " + std::to_string(nan_ids[0]) + " ") == 0 ||
                msg.find("body " + std::to_string(nan_ids[1]) + " ") == 0),
               msg);
}

// A disc dropped at 10 sqrt(g d) onto the base with k_n = 2e3 (a thousand
// times softer than the study's) would overlap it by (5 m v^2 / (4 K sqrt R))^(2/5)
// = 0.344 d, 0.49 of its radius: more than max_overlap = 0.25, the run stops
// naming the wall contact. With max_overlap = 1 the same impact runs, and its
// deepest overlap is Hertz's within 2 % (the undamped formula; the damping,
// gamma_n = 1000 at this stiffness, takes a few % of the energy before the
// deepest point). Bugs: an overlap guard that does not fire, or one that
// measures the overlap wrongly (it would not match Hertz).
BOOST_AUTO_TEST_CASE(too_deep_an_overlap_stops) {
    gf::contact::HertzHistory soft;
    soft.params.k_n = 2e3;
    soft.params.k_t = 2.45e3;
    soft.params.gamma_n = soft.params.gamma_t = 0;
    const std::vector<gf::BodyInit> one{{.x = 0, .y = 1.0, .vy = -10}};
    const double r = std::numbers::sqrt2 / 2, m = std::numbers::pi / 2;
    const double expected = std::pow(5 * m * 100 / (4 * soft.params.k_n * std::sqrt(r)), 0.4);
    {
        DiscBox sim({.gravity = 0}, {}, soft, gf::boundary::Box(gf::boundary::Rect{-8, 8, 0, 60}), one);
        gtest::expect_error<gf::numerical_error>([&] { sim.run(20000); },
                                                 {"body 0 overlaps wall ", "of box by ", "of its circle's radius, more than max_overlap = 0.25",
                                                  "sets velocity Verlet's stability limit", "raise k_n"});
    }
    DiscBox sim({.gravity = 0, .max_overlap = 1.0}, {}, soft, gf::boundary::Box(gf::boundary::Rect{-8, 8, 0, 60}), one);
    double deepest = 0;
    for (int s = 0; s < 20000; ++s) {
        sim.step();
        deepest = std::max(deepest, max_relative_overlap(sim) * r);
    }
    BOOST_TEST_MESSAGE("soft impact: deepest overlap " << deepest << ", Hertz " << expected);
    BOOST_TEST(deepest / r > 0.25);  // the scene does what the first half claims
    BOOST_TEST(gtest::rel(deepest, expected) < 0.02);  // undamped: the energy balance, to the step's resolution
}

// A body given 10000 sqrt(g d) (1 d per step at dt = 1e-4, more than the
// disc's radius, 0.707, the larger of it and the skin) stops the run at the
// next step, named, with the free-fall speed for comparison; 5000 (0.5 d per
// step) runs. The bug: a body that runs through its neighbours unnoticed.
BOOST_AUTO_TEST_CASE(too_fast_a_body_stops) {
    DiscBox sim({.gravity = 0}, {}, {}, gf::boundary::Box(gf::boundary::Rect{-100, 100, 0, 100}),
                std::vector<gf::BodyInit>{{.x = 0, .y = 50}, {.x = 10, .y = 50}});
    sim.run(10);
    const_cast<gf::Bodies&>(sim.bodies()).vx[sim.index_of(1)] = 10000;
    gtest::expect_error<gf::numerical_error>(
        [&] { sim.step(); }, {"body 1 moves 1 d in one step in step 11 ",
                              "more than the largest circle radius or the Verlet skin, whichever is larger (0.7071",
                              "free-fall speed from the top of the container is 0"});
    // 5000 (0.5 d per step) is legal: no error over steps with rebuilds (every step)
    DiscBox ok({.gravity = 0}, {}, {}, gf::boundary::Box(gf::boundary::Rect{-100, 100, 0, 100}),
               std::vector<gf::BodyInit>{{.x = 0, .y = 50, .vx = 5000}});
    ok.run(5);
    BOOST_TEST(ok.bodies().x[0] == 2.5, boost::test_tools::tolerance(1e-12));
}

// A law that returns energy in each collision (its damping reversed): a disc
// bouncing between two walls without gravity gains about 30 % of its kinetic
// energy per impact; the energy guard (tolerance 0.25 of the largest kinetic +
// elastic energy) stops it at the first rebuild after the first impact.
// The same scene with the study's (dissipative) law runs 20 time units,
// about 8 impacts, without a word. The bug: an energy guard that misses energy
// from nowhere, or one that fires on dissipation.
BOOST_AUTO_TEST_CASE(energy_from_nowhere_stops) {
    const std::vector<gf::BodyInit> one{{.x = 0, .y = 5, .vx = 3}};
    const gf::boundary::Box box(gf::boundary::Rect{-5, 5, 0, 10});
    using Pump = gf::Simulation<gf::shape::Disc, PumpingHertz, gf::boundary::Box>;
    Pump pump({.gravity = 0}, {}, {}, box, one);
    std::string msg;
    try {
        pump.run(200000);
    } catch (const gf::numerical_error& e) {
        msg = e.what();
    }
    BOOST_TEST_REQUIRE(!msg.empty());
    BOOST_TEST_MESSAGE(msg.substr(0, 300));
    BOOST_TEST(msg.find("the total energy grew without a source in step ") == 0, msg);
    BOOST_TEST(msg.find("more than energy_tolerance = 0.25") != std::string::npos, msg);
    BOOST_TEST(msg.find("body 0") != std::string::npos, msg);
    // stopped after the first impact (the disc reaches the wall at t = (5 - r) / 3 = 1.43) and before the third (4.5)
    BOOST_TEST(pump.time() > 1.4);
    BOOST_TEST(pump.time() < 4.5);

    DiscBox damped({.gravity = 0}, {}, {}, box, one);
    damped.run(200000);
    BOOST_TEST(damped.kinetic_energy() < 0.5 * 0.5 * std::numbers::pi / 2 * 9);  // it lost energy at the walls
}

// The guard's settings are checked like any input.
BOOST_AUTO_TEST_CASE(guard_settings_are_checked) {
    const std::vector<gf::BodyInit> one{{.x = 0, .y = 5}};
    const gf::boundary::Box box(gf::boundary::Rect{-5, 5, 0, 10});
    gtest::expect_error([&] { DiscBox({.max_overlap = 0}, {}, {}, box, one); }, {"max_overlap must be > 0", "got 0"});
    gtest::expect_error([&] { DiscBox({.energy_tolerance = -1}, {}, {}, box, one); },
                        {"energy_tolerance must be > 0", "got -1"});
    gtest::expect_error([&] { DiscBox({.energy_tolerance = std::nan("")}, {}, {}, box, one); },
                        {"energy_tolerance must be > 0", "nan"});
    // inf turns a guard off: the pumping disc then runs on
    using Pump = gf::Simulation<gf::shape::Disc, PumpingHertz, gf::boundary::Box>;
    Pump pump({.gravity = 0, .energy_tolerance = std::numeric_limits<double>::infinity()}, {}, {}, box,
              std::vector<gf::BodyInit>{{.x = 0, .y = 5, .vx = 3}});
    pump.run(25000);  // 2.5 time units, one impact (at 1.43)
    BOOST_TEST(pump.kinetic_energy() > 0.5 * std::numbers::pi / 2 * 9 * 1.2);  // it did gain energy
}

// Opt-in: run_keeping_last_good saves the state after every chunk; when the
// guard fires, the message says where the last good state is, and that file
// loads and runs on at a stable step (the use: rerun from before the blow-up
// with a smaller dt). The bug: a file that holds the failed state, or none.
BOOST_AUTO_TEST_CASE(last_good_state_is_kept_on_request) {
    gtest::QuietWarnings quiet;
    gf::SimulationDef def;
    def.min_steps_per_contact = 0.01;
    def.dt = 1e-5;
    const auto bodies = disc_fill(150, 8, 40);
    const gf::boundary::Box box(gf::boundary::Rect{-8, 8, 0, 60});
    DiscBox sim(def, {}, {}, box, bodies);
    const double tc = sim.contact_time_estimate();
    sim.set_time_step(0.6 * tc);  // unstable (too_large_a_step_stops_with_the_cause)
    const std::string path = gtest::temp_path("grainflow_last_good.ckpt");
    std::string msg;
    try {
        gf::run_keeping_last_good(sim, 100000, 100, path);
    } catch (const gf::numerical_error& e) {
        msg = e.what();
    }
    BOOST_TEST_REQUIRE(!msg.empty());
    BOOST_TEST(msg.find("; the last good state (step ") != std::string::npos, msg);
    BOOST_TEST(msg.find(path) != std::string::npos, msg);
    const std::int64_t failed = sim.step_count();
    DiscBox again(def, {}, {}, box, bodies);
    again.set_time_step(0.6 * tc);  // the checkpoint's scene: its dt
    again.load(path);
    BOOST_TEST(finite_state(again));
    BOOST_TEST(again.step_count() <= failed);
    BOOST_TEST(again.step_count() > failed - 200);  // within two chunks of the failure
    BOOST_TEST(msg.find("(step " + std::to_string(again.step_count()) + ",") != std::string::npos, msg);
    again.set_time_step(0.1 * tc);  // a stable step: it runs on from there
    again.run(20000);
    BOOST_TEST(finite_state(again));
    std::filesystem::remove(path);
    gtest::expect_error([&] { gf::run_keeping_last_good(again, 10, 0, path); },
                        {"last-good checkpoint interval must be > 0 steps", "got 0"});
}
