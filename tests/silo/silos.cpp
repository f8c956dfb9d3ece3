// Silo boundaries: geometry, bad input, bodies thrown at walls and corners,
// flow through orifices (every body through the opening, reinserted in the band,
// at rest, not overlapping, kinds kept), Q against W and X_db.
#include <algorithm>
#include <array>
#define BOOST_TEST_MODULE silo
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

#include "discharge_audit.hpp"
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
/// units at most (`first_pass`: until it moves left, i.e. bounced off the right
/// wall) and reports the worst centre position relative to the silo.
struct Throw {
    bool left = false;     ///< it was discharged
    double cross_y = 0;    ///< centre height when it crossed the orifice wall line
    double min_y = 1e9;    ///< lowest centre height while inside the silo's x range
    double max_abs_x = 0;  ///< furthest from the axis while above the orifice band
    double base_cross_x = 1e9;  ///< centre x when it crossed the base line y = 0 downwards
};
template <class Boundary>
Throw throw_disc(Boundary boundary, double x, double y, double angle, double speed, double wall_x,
                 bool first_pass = false) {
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
    double prev_x = x, prev_y = y;
    for (int s = 0; s < 30000 && sim.discharges().empty(); ++s) {
        sim.step();
        const auto& B = sim.bodies();
        if (prev_x < wall_x && B.x[0] >= wall_x) t.cross_y = B.y[0];
        if (prev_y > 0 && B.y[0] <= 0) t.base_cross_x = B.x[0];
        prev_x = B.x[0];
        prev_y = B.y[0];
        if (first_pass && B.vx[0] < 0) break;  // thrown to the right: it bounced back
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
        // at the orifice edges (corners), head-on and grazing, centre 0.5 below,
        // at, and 0.5 above each edge; on its first arrival at the right wall.
        // Geometry decides two kinds of throw: where the centre reaches the wall
        // line below the lower edge 3.5 or above the upper edge 8.5 it cannot
        // leave (its centre would have to cross the wall), and where the whole
        // circle arrives more than r inside the orifice it must (at speed 5 it
        // has dropped 1.7 by then: the throws at the upper edge arrive at 6.3 to
        // 7.3). The rest touch a corner with the centre inside the orifice band;
        // measured (this build), at speeds 20 and 40: 0.4 above the lower edge
        // it bounces back, 0.6 below the upper edge it leaves, 0.03 to 0.1 below
        // it bounces. Bug it catches: an orifice placed or cut wrongly (its
        // edges moved by 0.5 flip one of these), corners that let a centre
        // through the wall, a discharge missed or recorded for a body that
        // bounced back.
        int left = 0;
        for (double ey : {3.5, 8.5}) {
            for (double dy : {-0.5, 0.0, 0.5}) {
                const Throw e = throw_disc(LateralOrifice{d}, 0, ey + dy, 0.0, speed, 10.0, true);
                const double drop = 0.5 * std::pow((10.0 - r) / speed, 2);  // free fall to the wall line
                const double arrive = ey + dy - drop;
                const bool cannot = arrive < 3.5 || arrive > 8.5, must = arrive > 3.5 + r && arrive < 8.5 - r;
                const bool measured_leaves = ey == 8.5 && dy == -0.5;  // the corner cases, measured
                BOOST_TEST_MESSAGE("speed " << speed << ", edge " << ey << " + " << dy << ": centre arrives at "
                                            << arrive << ", " << (e.left ? "left" : "bounced"));
                const bool expected = cannot ? false : (must ? true : measured_leaves);
                BOOST_TEST(e.left == expected, "speed " << speed << ", y " << ey + dy << ": "
                                                       << (e.left ? "left" : "bounced"));
                if (e.left) {
                    ++left;
                    // its centre crossed the wall line inside the orifice, to
                    // within the largest overlap of a corner contact
                    BOOST_TEST(e.cross_y > 3.5 - max_overlap);
                    BOOST_TEST(e.cross_y < 8.5 + max_overlap);
                }
            }
        }
        BOOST_TEST(left == (speed == 5.0 ? 3 : 1), "speed " << speed << ": " << left << " of 6 corner throws left");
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
        // dropped with the centre exactly over an edge: the corner contact's
        // normal is vertical, so it bounces straight up and lands on the same
        // corner again, slowing down (measured: neither leaves within 1.5 time
        // units, at either speed). Bug it catches: orifice edges placed off
        // 2 and 6, a corner that lets the centre through.
        for (double ex : {2.0, 6.0}) {
            const Throw e = throw_disc(BaseOrifices{bd}, ex, 5, -std::numbers::pi / 2, speed, 10.0);
            BOOST_TEST_MESSAGE("base orifice edge " << ex << ", speed " << speed << ": "
                                                    << (e.left ? "left" : "stayed") << ", lowest centre " << e.min_y);
            BOOST_TEST(!e.left);
            BOOST_TEST(e.min_y > -max_overlap);  // the centre stays on the corner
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
/// With `check_invariants`, step by step:
///  - every circle that crosses the base line y = 0 downwards does so inside
///    the opening: its centre within W/2 - r (+ the largest corner overlap) of
///    the axis. Geometry, independent of the library's discharge test
///    (circle_outside): a centre on the base line further out would have its
///    circle inside a base segment. And every discharged body was seen crossing.
///  - every reinserted body is in the band (its centre between band_bottom + r
///    and band_bottom + r + 4, the band height, or in one of the next bands up:
///    after 200 failed tries in a band the library tries one band higher;
///    measured: the dumbbell run reaches the second band 44 times of 253, the
///    third never; at most the third is allowed), inside the side walls, at rest
///    (speed factor 0), with no circle overlapping any other circle;
///  - the number of discs and of dumbbells does not change (a reinsertion that
///    re-made a body of the wrong kind would change it);
///  - every 500 steps, no circle inside a side wall and none below the base
///    except over the opening.
/// Bug it catches: discharge through a base segment (a body detected outside
/// where it is not, an orifice cut at the wrong place), reinsertion out of the
/// band, overlapping, moving, or of the wrong kind.
template <class Sim, class Shape>
Discharge discharge(const Shape& shape, const std::string& bed, double wall_height, double width, double duration,
                    bool check_invariants) {
    std::vector<gf::BodyInit> dummy(1);
    dummy[0].y = 10;
    Sim sim({}, shape, {}, BaseOrifices{one_opening(width, wall_height)}, dummy,
            gf::observe::FlowRate({.t_begin = 2.0}));
    sim.load(bed);
    sim.open_orifices();
    const auto steps = static_cast<std::int64_t>(duration / sim.def().dt);
    if (!check_invariants) {
        sim.run(steps);
        return {gf::observe::find_observer<gf::observe::FlowRate>(sim).total(sim.time()), sim.discharges().size()};
    }
    const std::size_t n = sim.size();
    auto kind_counts = [&] {
        std::array<std::size_t, 2> k{};
        for (auto kind : sim.bodies().kind) ++k[static_cast<std::size_t>(kind)];
        return k;
    };
    const auto kinds0 = kind_counts();
    gtest::DischargeAudit audit(half_width, width);
    audit.start(sim);
    for (std::int64_t s = 0; s < steps; ++s) {
        const std::size_t before = sim.discharges().size();
        sim.step();
        audit.after_step(sim, before);
        const gf::Bodies& B = sim.bodies();
        const gf::CircleView c = sim.circles();
        if ((s + 1) % 500 != 0) continue;
        BOOST_TEST_REQUIRE(B.size() == n);
        for (std::size_t i = 0; i < c.n; ++i) {
            // no circle inside a side wall; none below the base except over the opening
            BOOST_TEST(std::fabs(c.x[i]) < half_width - 0.9 * c.radius[i]);
            if (std::fabs(c.x[i]) > 0.5 * width + c.radius[i]) BOOST_TEST(c.y[i] > 0.9 * c.radius[i]);
        }
    }
    BOOST_TEST_MESSAGE("opening " << width << ": " << audit.reinserted << " reinsertions (" << audit.raised
                                  << " above the first band), smallest gap of a reinserted body "
                                  << audit.worst_gap << "; " << audit.crossings
                                  << " circles crossed the base line, largest overlap with an edge then "
                                  << audit.worst_crossing_overlap);
    BOOST_TEST(audit.reinserted > 50u);  // the checks above ran (measured: 97 discs, 253 dumbbells)
    BOOST_TEST(audit.reinserted == sim.discharges().size());
    BOOST_TEST(audit.worst_gap > 0.0);
    // measured: no circle touched an edge as its centre crossed the base line
    // (largest "overlap" -8e-4 for discs, -0.016 for dumbbells). Bound 0.01:
    // a circle sliding past an edge under the weight of 50 bodies would press
    // on it by the Hertz overlap (50 M g / (K_n sqrt R))^(2/3) = 1.3e-3, and an
    // orifice cut 0.01 narrower than W fails it
    BOOST_TEST(audit.worst_crossing_overlap < 0.01);
    BOOST_TEST((kind_counts() == kinds0));
    return {gf::observe::find_observer<gf::observe::FlowRate>(sim).total(sim.time()), sim.discharges().size()};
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
        BOOST_TEST(gf::observe::find_observer<gf::observe::FlowRate>(sim).total(sim.time()).rate == 0.0);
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
