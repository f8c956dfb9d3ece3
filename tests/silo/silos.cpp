// Silo boundaries: geometry, bad input, bodies thrown at walls and corners,
// flow through orifices, N and mass conservation, Q against W and X_db.
#define BOOST_TEST_MODULE silo
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::boundary::BaseOrifices;
using gf::boundary::LateralOrifice;

BOOST_AUTO_TEST_CASE(lateral_segments_closed_and_open) {
    LateralOrifice::Def d;
    d.width = 25;
    LateralOrifice lat(d);
    BOOST_TEST(lat.segments().size() == 3u);  // base, left, whole right wall
    lat.open();
    const auto& s = lat.segments();
    BOOST_REQUIRE(s.size() == 4u);
    // the right wall is cut at the orifice edges 3.5 and 28.5, both pieces keep its id
    BOOST_TEST(s[2].x0 == 50.0);
    BOOST_TEST(s[2].y0 == 0.0);
    BOOST_TEST(s[2].y1 == 3.5);
    BOOST_TEST(s[3].y0 == 28.5);
    BOOST_TEST(s[2].wall_id == s[3].wall_id);
    BOOST_TEST(lat.escaped(50.5, 10.0) == false);  // in the orifice
    BOOST_TEST(lat.escaped(50.5, 40.0) == true);   // through the wall above it
    BOOST_TEST(lat.escaped(-50.5, 10.0) == true);  // through the left wall
    BOOST_TEST(lat.circle_outside(50.8, 10.0, 0.7) == true);
    BOOST_TEST(lat.circle_outside(50.6, 10.0, 0.7) == false);
}

BOOST_AUTO_TEST_CASE(base_orifices_segments) {
    BaseOrifices two(BaseOrifices::two_orifices(20, 10));
    two.open();
    const auto& s = two.segments();
    BOOST_REQUIRE(s.size() == 5u);  // two side walls + three base pieces
    BOOST_TEST(s[2].x0 == -75.0);
    BOOST_TEST(s[2].x1 == -25.0);
    BOOST_TEST(s[3].x0 == -5.0);
    BOOST_TEST(s[3].x1 == 5.0);
    BOOST_TEST(s[4].x0 == 25.0);
    BOOST_TEST(two.orifice_of(-15, -1) == 0);
    BOOST_TEST(two.orifice_of(12, -1) == 1);
    BaseOrifices one(BaseOrifices::two_orifices(20, 0));  // L = 0: one opening of 2W
    one.open();
    BOOST_REQUIRE(one.segments().size() == 4u);
    BOOST_TEST(one.segments()[2].x1 == -20.0);
    BOOST_TEST(one.segments()[3].x0 == 20.0);
    BOOST_TEST(one.orifice_of(-0.1, -1) == 0);
    BOOST_TEST(one.orifice_of(0.1, -1) == 1);
}

BOOST_AUTO_TEST_CASE(bad_geometry_is_rejected) {
    LateralOrifice::Def d;
    d.width = -3;
    gtest::expect_error([&] { LateralOrifice{d}; }, {"orifice width W", "-3"});
    d.width = 25;
    d.bottom = -1;
    gtest::expect_error([&] { LateralOrifice{d}; }, {"below the base", "-1"});
    d.bottom = 3.5;
    d.wall_height = 20;
    gtest::expect_error([&] { LateralOrifice{d}; }, {"above the wall top", "28.5"});
    gtest::expect_error([] { BaseOrifices::two_orifices(20, -2); }, {"orifice gap L", "-2"});
    gtest::expect_error([] { BaseOrifices::two_orifices(-1, 2); }, {"orifice width W", "-1"});
    gtest::expect_error([] { BaseOrifices{BaseOrifices::two_orifices(80, 10)}; }, {"wider than the base", "-85"});
    BaseOrifices::Def b;
    b.orifices = {{-10, 5}, {0, 20}};
    gtest::expect_error([&] { BaseOrifices{b}; }, {"overlap", "[-10, 5]", "[0, 20]"});
    // an orifice narrower than the bodies cannot discharge anything: the
    // simulation rejects it when it knows the bodies
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, LateralOrifice>;
    d = {};
    d.width = 1.2;
    d.wall_height = 50;
    std::vector<gf::BodyInit> one(1);
    one[0].y = 5;
    gtest::expect_error([&] { Sim({}, {}, {}, LateralOrifice{d}, one); }, {"orifice width W (1.2", "1.414"});
}

namespace {
/// One disc thrown at `speed` from (x, y) in direction angle; runs 3 time
/// units at most and reports the worst centre position relative to the silo.
struct Throw {
    bool left = false;     ///< it was discharged
    double cross_y = 0;    ///< centre height when it crossed the orifice wall line
    double min_y = 1e9;    ///< lowest centre height while inside the silo's x range
    double max_abs_x = 0;  ///< furthest from the axis while above the orifice band
};
template <class Boundary>
Throw throw_disc(Boundary boundary, double x, double y, double angle, double speed, double wall_x) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, Boundary>;
    std::vector<gf::BodyInit> b(1);
    b[0].x = x;
    b[0].y = y;
    b[0].vx = speed * std::cos(angle);
    b[0].vy = speed * std::sin(angle);
    gf::SimulationDef def;
    def.impact_speed = speed;
    Sim sim(def, {}, {}, boundary, b);
    sim.open_orifices();
    Throw t;
    double prev_x = x;
    for (int s = 0; s < 30000 && sim.discharges().empty(); ++s) {
        sim.step();
        const auto& B = sim.bodies();
        if (prev_x < wall_x && B.x[0] >= wall_x) t.cross_y = B.y[0];
        prev_x = B.x[0];
        if (std::fabs(B.x[0]) < wall_x) t.min_y = std::min(t.min_y, B.y[0]);
        t.max_abs_x = std::max(t.max_abs_x, std::fabs(B.x[0]));
    }
    t.left = !sim.discharges().empty();
    return t;
}
}  // namespace

BOOST_AUTO_TEST_CASE(bodies_thrown_at_walls_and_corners_leave_only_through_the_orifice) {
    gtest::QuietWarnings quiet;
    LateralOrifice::Def d;
    d.half_width = 10;
    d.wall_height = 40;
    d.width = 5;  // orifice from 3.5 to 8.5 in the right wall
    const double r = std::numbers::sqrt2 / 2;
    // The largest overlap at speed 40 against a wall is (5 M v^2 / (4 K sqrt R))^(2/5)
    // = 0.08 = 0.11 r; a centre can never come closer to a wall line than r - 0.15.
    const double max_overlap = 0.15;
    for (double speed : {5.0, 20.0, 40.0}) {
        // straight at the left wall, the base and the right wall above the orifice
        const Throw a = throw_disc(LateralOrifice{d}, 0, 20, std::numbers::pi, speed, 10.0);
        BOOST_TEST(!a.left);
        BOOST_TEST(a.max_abs_x < 10.0 - r + max_overlap);
        const Throw b = throw_disc(LateralOrifice{d}, 0, 20, -std::numbers::pi / 2, speed, 10.0);
        BOOST_TEST(!b.left);
        BOOST_TEST(b.min_y > r - max_overlap);
        const Throw c = throw_disc(LateralOrifice{d}, 0, 20, std::atan2(-5.0, 10.0), speed, 10.0);  // hits x=10 at y=15
        BOOST_TEST(!c.left);
        // at the orifice edges (corners), head-on and grazing: it may pass or
        // bounce, but if it leaves, its centre crossed the wall line inside the orifice
        for (double ey : {3.5, 8.5}) {
            for (double dy : {-0.5, 0.0, 0.5}) {
                const Throw e = throw_disc(LateralOrifice{d}, 0, ey + dy, 0.0, speed, 10.0);
                if (e.left) {
                    BOOST_TEST(e.cross_y > 3.5 - max_overlap);
                    BOOST_TEST(e.cross_y < 8.5 + max_overlap);
                }
            }
        }
        // through the middle of the orifice it must leave (from y = 8: at the
        // slowest speed it has dropped 2 by the time it reaches the wall)
        BOOST_TEST(throw_disc(LateralOrifice{d}, 0, 8.0, 0.0, speed, 10.0).left);
    }
    // base orifices: thrown down beside and onto the edges of an orifice [2, 6]
    BaseOrifices::Def bd;
    bd.half_width = 10;
    bd.wall_height = 40;
    bd.orifices = {{2, 6}};
    for (double speed : {5.0, 40.0}) {
        const Throw beside = throw_disc(BaseOrifices{bd}, -5, 5, -std::numbers::pi / 2, speed, 10.0);
        BOOST_TEST(!beside.left);
        BOOST_TEST(beside.min_y > r - max_overlap);
        BOOST_TEST(throw_disc(BaseOrifices{bd}, 4, 5, -std::numbers::pi / 2, speed, 10.0).left);
        for (double ex : {2.0, 6.0}) {
            using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, BaseOrifices>;
            std::vector<gf::BodyInit> b(1);
            b[0].x = ex;
            b[0].y = 5;
            b[0].vy = -speed;
            gf::SimulationDef def;
            def.impact_speed = speed;
            Sim sim(def, {}, {}, BaseOrifices{bd}, b);
            sim.open_orifices();
            sim.run(15000);
            for (const auto& e : sim.discharges()) {
                // it left below the base, with its centre over the orifice (to
                // within the radius: it may roll over the edge)
                BOOST_TEST(e.y + r <= 0.0);
                BOOST_TEST(e.x > 2.0 - r);
                BOOST_TEST(e.x < 6.0 + r);
            }
        }
    }
}

namespace {
using DiscSilo = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, BaseOrifices, gf::observe::FlowRate>;
using MixSilo = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, BaseOrifices, gf::observe::FlowRate>;

constexpr double half_width = 20;
constexpr std::size_t n_bodies = 2000;

BaseOrifices::Def one_opening(double width, double wall_height) {
    BaseOrifices::Def d;
    d.half_width = half_width;
    d.wall_height = wall_height;
    d.orifices = {{-0.5 * width, 0.5 * width}};
    return d;
}

/// A settled bed saved to a checkpoint, made once per kind of body.
template <class Sim, class Shape>
std::string settled_bed(const Shape& shape, double xdb, const std::string& name, double& wall_height) {
    gf::fill::FillDef fill;
    fill.count = n_bodies;
    fill.dumbbell_fraction = xdb;
    fill.seed = 3;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    const double h = gf::fill::lattice_height(shape, 2 * half_width, n_bodies, xdb);
    fill.region = {-half_width, half_width, 0, h};
    wall_height = h + 5;
    const std::string path = gtest::temp_path(name);  // per process: parallel test runs do not collide
    Sim sim({}, shape, {}, BaseOrifices{one_opening(10, wall_height)}, gf::fill::place(shape, fill),
            gf::observe::FlowRate{});
    const auto steps = sim.run_until_settled(1e-4, 80.0, 2000);  // at rest to 1e-4 M g d is enough to open
    BOOST_TEST_MESSAGE(name << ": settled in " << steps << " steps");
    sim.save(path);
    return path;
}

struct Discharge {
    gf::observe::FlowFit q;
    std::size_t events;
};

/// Opens an orifice of `width` below a settled bed and discharges for `duration`.
template <class Sim, class Shape>
Discharge discharge(const Shape& shape, const std::string& bed, double wall_height, double width, double duration,
                    bool check_invariants) {
    std::vector<gf::BodyInit> dummy(1);
    dummy[0].y = 10;
    Sim sim({}, shape, {}, BaseOrifices{one_opening(width, wall_height)}, dummy,
            gf::observe::FlowRate({.t_begin = 2.0}));
    sim.load(bed);
    sim.open_orifices();
    const std::size_t n = sim.size();
    double mass0 = 0;
    for (double m : sim.bodies().mass) mass0 += m;
    const auto steps = static_cast<std::int64_t>(duration / sim.def().dt);
    for (std::int64_t s = 0; s < steps; s += 500) {
        sim.run(500);
        if (!check_invariants) continue;
        const auto& B = sim.bodies();
        BOOST_TEST(B.size() == n);
        double mass = 0;
        for (double m : B.mass) mass += m;
        // the same masses summed in another order (bodies are re-sorted): round-off only
        BOOST_TEST(std::fabs(mass - mass0) < 1e-10 * mass0);
        const gf::CircleView c = sim.circles();
        for (std::size_t i = 0; i < c.n; ++i) {
            // no circle inside a side wall; none below the base except over the opening
            BOOST_TEST(std::fabs(c.x[i]) < half_width - 0.9 * c.radius[i]);
            if (std::fabs(c.x[i]) > 0.5 * width + c.radius[i]) BOOST_TEST(c.y[i] > 0.9 * c.radius[i]);
        }
    }
    for (const auto& e : sim.discharges()) {
        BOOST_TEST(std::fabs(e.x) < 0.5 * width + 1.0);  // left through the opening
        BOOST_TEST(e.y < 0.0);
    }
    return {sim.template observer<0>().total(sim.time()), sim.discharges().size()};
}
}  // namespace

BOOST_AUTO_TEST_CASE(flow_through_base_orifices) {
    gtest::QuietWarnings quiet;
    double wall_disc = 0, wall_db = 0;
    const std::string disc_bed =
        settled_bed<DiscSilo>(gf::shape::Disc{}, 0.0, "grainflow_test_disc_bed.ckpt", wall_disc);

    // a closed orifice: no flow at all
    {
        std::vector<gf::BodyInit> dummy(1);
        dummy[0].y = 10;
        DiscSilo sim({}, {}, {}, BaseOrifices{one_opening(10, wall_disc)}, dummy, gf::observe::FlowRate{});
        sim.load(disc_bed);
        sim.run(20000);
        BOOST_TEST(sim.discharges().empty());
        BOOST_TEST(sim.observer<0>().total(sim.time()).rate == 0.0);
    }

    // Q grows with W: openings of 7, 10, 13 (5 to 9 disc diameters)
    std::vector<Discharge> runs;
    // (the widest runs twice as long: it is also the reference for the dumbbells,
    // whose difference from it is the smallest of the comparisons)
    for (double w : {7.0, 10.0, 13.0}) {
        runs.push_back(
            discharge<DiscSilo>(gf::shape::Disc{}, disc_bed, wall_disc, w, w == 13.0 ? 20.0 : 10.0, w == 10.0));
        BOOST_TEST_MESSAGE("discs, opening " << w << ": Q = " << runs.back().q.rate << " +- "
                                             << runs.back().q.block_error << " (" << runs.back().events << " bodies)");
    }
    for (std::size_t k = 1; k < runs.size(); ++k) {
        // each step up in W raises Q by more than twice the combined block error
        const double err = std::hypot(runs[k].q.block_error, runs[k - 1].q.block_error);
        BOOST_TEST(runs[k].q.rate - runs[k - 1].q.rate > 2 * err);
    }

    // dumbbells (X_db = 1) flow slower than discs through the same opening
    const std::string db_bed = settled_bed<MixSilo>(gf::shape::Mixture{}, 1.0, "grainflow_test_db_bed.ckpt", wall_db);
    const Discharge db = discharge<MixSilo>(gf::shape::Mixture{}, db_bed, wall_db, 13.0, 20.0, true);
    BOOST_TEST_MESSAGE("dumbbells, opening 13: Q = " << db.q.rate << " +- " << db.q.block_error);
    const double err = std::hypot(db.q.block_error, runs[2].q.block_error);
    BOOST_TEST(runs[2].q.rate - db.q.rate > 2 * err);
    std::filesystem::remove(disc_bed);
    std::filesystem::remove(db_bed);
}
