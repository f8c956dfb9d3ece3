// boundary::Hopper: geometry, bad input, bodies thrown at every wall and corner
// (inclined walls, junctions, orifice edges) never escape, Q grows with W,
// N and mass constant under reinsertion, every body out through the orifice.
// The geometry the tests check against is computed here from the Def, not
// read from the hopper, so a wall placed or tilted wrongly fails them.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include <boost/test/unit_test.hpp>

#include <grainflow/boundary/hopper.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

#include "discharge_audit.hpp"
#include "support.hpp"

namespace gf = grainflow;
using gf::boundary::Hopper;

namespace {
constexpr double pi = std::numbers::pi;

/// The hopper's walls as this test reads the Def: vertical walls at +-hw from
/// the junction height hj = (hw - W/2) / tan(alpha) up, inclined walls from
/// (+-W/2, 0) to (+-hw, hj), the base between the orifice edges.
struct Outline {
    double hw, W, hj, tan_a, top;
    explicit Outline(const Hopper::Def& d)
        : hw(d.half_width),
          W(d.width),
          hj((d.half_width - d.width / 2) / std::tan(d.half_angle * pi / 180)),
          tan_a(std::tan(d.half_angle * pi / 180)),
          top(d.wall_height) {}
    std::vector<gf::geometry::Segment> walls(bool with_base) const {
        std::vector<gf::geometry::Segment> s{
            {-hw, hj, -hw, top}, {hw, hj, hw, top}, {-W / 2, 0, -hw, hj}, {W / 2, 0, hw, hj}};
        if (with_base) s.push_back({-W / 2, 0, W / 2, 0});
        return s;
    }
    bool inside(double x, double y) const {
        return y >= 0 && std::fabs(x) <= hw && (y >= hj || std::fabs(x) <= W / 2 + y * tan_a);
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(hopper_segments_closed_and_open) {
    const Hopper::Def d{.half_width = 10, .wall_height = 40, .width = 4, .half_angle = 30};
    Hopper h(d);
    const Outline o(d);
    // tan 30 = 1/sqrt 3: the inclined walls rise (10 - 2) sqrt 3 = 13.86 (to round-off)
    BOOST_TEST(std::fabs(h.junction_height() - 8 * std::sqrt(3.0)) < 1e-12);
    const auto& closed = h.segments();
    BOOST_REQUIRE(closed.size() == 5u);  // two vertical, two inclined, the base closing the orifice
    const auto want = o.walls(true);
    for (std::size_t s = 0; s < 5; ++s) {
        // the same ends, to round-off of the junction height (1e-12)
        BOOST_TEST(std::fabs(closed[s].x0 - want[s].x0) < 1e-12);
        BOOST_TEST(std::fabs(closed[s].y0 - want[s].y0) < 1e-12);
        BOOST_TEST(std::fabs(closed[s].x1 - want[s].x1) < 1e-12);
        BOOST_TEST(std::fabs(closed[s].y1 - want[s].y1) < 1e-12);
    }
    // five walls, five ids: a circle in a junction corner touches two walls at once
    std::vector<int> ids;
    for (const auto& s : closed) ids.push_back(s.wall_id);
    std::sort(ids.begin(), ids.end());
    BOOST_TEST((std::adjacent_find(ids.begin(), ids.end()) == ids.end()));
    BOOST_TEST(h.container().x_min == -10.0);
    BOOST_TEST(h.container().x_max == 10.0);
    BOOST_TEST(h.container().y_min == 0.0);
    BOOST_TEST(h.container().y_max == 40.0);

    // the guard, closed: inside the walls is legal, just beyond an inclined wall
    // or below the base is not
    const double y = 5, xw = 2 + 5 / std::sqrt(3.0);  // the right inclined wall at y = 5
    BOOST_TEST(!h.escaped(xw - 0.01, y));
    BOOST_TEST(h.escaped(xw + 0.01, y));
    BOOST_TEST(h.escaped(-xw - 0.01, y));
    BOOST_TEST(!h.escaped(9.99, 20));
    BOOST_TEST(h.escaped(10.01, 20));
    BOOST_TEST(h.escaped(0, -0.01));
    h.open();
    BOOST_REQUIRE(h.segments().size() == 4u);
    BOOST_TEST(h.segments()[2].wall_id == closed[2].wall_id);
    // open: below the orifice and round its edges, within the escape slack
    // (2 R_b, 2 until the simulation gives the bodies' size), not beyond
    BOOST_TEST(!h.escaped(0, -1.5));
    BOOST_TEST(!h.escaped(3.9, -0.1));   // 1.9 from the edge (2, 0)
    BOOST_TEST(h.escaped(4.1, -0.1));    // 2.1 from it
    BOOST_TEST(!h.escaped(3.5, 0.5));    // under the inclined wall, 1.6 from the edge
    BOOST_TEST(h.escaped(xw + 0.01, y));  // beyond the wall far from the orifice
    h.set_largest_bounding_radius(0.5);   // slack 1
    BOOST_TEST(!h.escaped(2.9, -0.1));
    BOOST_TEST(h.escaped(3.1, -0.1));
    BOOST_TEST(h.circle_outside(0, -0.71, 0.7));
    BOOST_TEST(!h.circle_outside(0, -0.69, 0.7));
}

BOOST_AUTO_TEST_CASE(hopper_bad_geometry_is_rejected) {
    Hopper::Def d{.half_width = 10, .wall_height = 40, .width = 4, .half_angle = 30};
    for (double a : {0.0, 90.0, -5.0, 120.0}) {
        d.half_angle = a;
        gtest::expect_error([&] { Hopper{d}; },
                            {"hopper half_angle", gf::detail::cat("(", a, " degrees"), "(0, 90)"});
    }
    d.half_angle = std::nan("");
    gtest::expect_error([&] { Hopper{d}; }, {"hopper half_angle"});
    d.half_angle = 30;
    d.width = 20;
    gtest::expect_error([&] { Hopper{d}; }, {"orifice width W (20", "2 half_width (20"});
    d.width = -1;
    gtest::expect_error([&] { Hopper{d}; }, {"hopper orifice width W", "-1"});
    d.width = 4;
    d.half_width = 0;
    gtest::expect_error([&] { Hopper{d}; }, {"hopper half_width", "0"});
    d.half_width = 10;
    d.wall_height = 13;  // the inclined walls reach 13.86
    gtest::expect_error([&] { Hopper{d}; }, {"reach y = 13.8564", "wall_height = 13"});
    d.wall_height = 40;
    d.half_angle = 5;  // steep: (10 - 2) / tan 5 = 91.4
    gtest::expect_error([&] { Hopper{d}; }, {"reach y = 91.4", "wall_height = 40"});
    // an orifice narrower than a disc (diameter sqrt 2): known once the bodies are
    d.half_angle = 30;
    d.width = 1.3;
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, Hopper>;
    std::vector<gf::BodyInit> one(1);
    one[0].y = 20;
    gtest::expect_error([&] { Sim({}, {}, {}, Hopper{d}, one); }, {"hopper orifice width W (1.3", "1.414"});
    // a body under an inclined wall (inside the container rectangle, outside the
    // walls) is an input error at construction, not an "escaped" guard later:
    // W = 4, half-angle 30: the right wall passes x = 2 + y tan 30 = 3.15 at y = 2
    d.width = 4;
    one[0].x = 8;
    one[0].y = 2;
    gtest::expect_error([&] { Sim({}, {}, {}, Hopper{d}, one); },
                        {"body 0 (disc at x = 8, y = 2)", "outside the walls of hopper"});
    one[0].x = 2;  // inside: x = 2 < 3.15 (the circle overlaps the wall, as a resting body may not; the
    one[0].y = 3;  // centre test is the check, x = 2 < 2 + 3 tan 30 = 3.73)
    BOOST_CHECK_NO_THROW(Sim({}, {}, {}, Hopper{d}, one));
}

namespace {
/// One disc thrown from (x, y) at `speed` in direction `angle` into the hopper
/// of `def`; runs 3 time units at most, or until discharged. Records, against
/// the test's own outline: the least clearance between the centre and any
/// wall (distance - r; negative is an overlap), whether the centre ever was
/// outside the walls other than below the orifice line, and where it crossed
/// the orifice line y = 0.
struct Throw {
    bool left = false;
    double clearance = 1e300;
    bool outside = false;       ///< centre outside the walls, not below the orifice
    double cross_x = 0;         ///< centre x when it crossed y = 0 downwards
    int crossings = 0;
    std::size_t events = 0;
};
Throw throw_disc(const Hopper::Def& def, bool open, double x, double y, double angle, double speed) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, Hopper>;
    std::vector<gf::BodyInit> b(1);
    b[0].x = x;
    b[0].y = y;
    b[0].vx = speed * std::cos(angle);
    b[0].vy = speed * std::sin(angle);
    gf::SimulationDef sd;
    sd.impact_speed = speed;
    Sim sim(sd, {}, {}, Hopper{def}, b);
    if (open) sim.open_orifices();
    const Outline o(def);
    const auto walls = o.walls(!open);
    const double r = sim.bodies().radius[0];
    Throw t;
    double prev_y = y;
    for (int s = 0; s < 30000 && sim.discharges().empty(); ++s) {
        sim.step();
        const double cx = sim.bodies().x[0], cy = sim.bodies().y[0];
        if (prev_y > 0 && cy <= 0) {
            t.cross_x = cx;
            ++t.crossings;
        }
        prev_y = cy;
        for (const auto& w : walls) t.clearance = std::min(t.clearance, std::sqrt(gf::geometry::distance2(w, cx, cy)) - r);
        if (!o.inside(cx, cy) && !(open && cy < 0)) t.outside = true;
    }
    t.left = !sim.discharges().empty();
    t.events = sim.discharges().size();
    return t;
}
}  // namespace

BOOST_AUTO_TEST_CASE(bodies_thrown_at_hopper_walls_and_corners_never_escape) {
    gtest::QuietWarnings quiet;
    // walls 200 high: a disc bouncing up at 40 rises at most 120 in the 3 time
    // units of a throw (the top is open; a body above the walls that moves
    // beyond their line has escaped, as in the other silos)
    const Hopper::Def d{.half_width = 10, .wall_height = 200, .width = 4, .half_angle = 30};
    const Outline o(d);
    const double r = std::numbers::sqrt2 / 2;
    // The largest overlap at speed 40 against a wall is (5 M v^2 / (4 K sqrt R))^(2/5)
    // = 0.08 = 0.11 r (tests/silo/silos.cpp); a centre never comes closer to a
    // wall than r - 0.15, whichever wall or corner it hits.
    const double max_overlap = 0.15;
    const double ca = std::cos(pi / 6), sa = std::sin(pi / 6);
    struct Target {
        const char* what;
        double px, py;  ///< the point aimed at (on a wall or a corner)
        double angle;   ///< direction of the throw
        bool open;
        bool leaves = false;  ///< expected to leave within the throw's 3 time units
    };
    std::vector<Target> targets;
    for (double side : {1.0, -1.0}) {
        auto dir = [&](double ax, double ay) { return std::atan2(ay, side * ax); };  // mirrored for the left
        const double ym = o.hj / 2, xm = o.W / 2 + ym * o.tan_a;                   // middle of an inclined wall
        // vertical wall, head-on and grazing downwards
        targets.push_back({"vertical wall", side * o.hw, 25, dir(1, 0), false});
        targets.push_back({"vertical wall, grazing", side * o.hw, 20, dir(1, -1), false});
        // inclined wall: along its inward normal (-cos a, sin a), and falling vertically onto it
        targets.push_back({"inclined wall, head-on", side * xm, ym, dir(ca, -sa), false});
        targets.push_back({"inclined wall, falling", side * xm, ym, dir(0, -1), false});
        targets.push_back({"inclined wall, head-on, open", side * xm, ym, dir(ca, -sa), true});
        // junction of inclined and vertical wall: along the bisector of the two
        // inward normals (-1, 0) and (-cos a, sin a), horizontally, and falling along the wall
        targets.push_back({"junction, bisector", side * o.hw, o.hj, dir(1 + ca, -sa), false});
        targets.push_back({"junction, horizontal", side * o.hw, o.hj, dir(1, 0), false});
        targets.push_back({"junction, falling along the wall", side * (o.hw - r), o.hj + 3, dir(0, -1), false});
        // closed orifice edge (base meets inclined wall): along the bisector of (0, 1) and (-cos a, sin a)
        targets.push_back({"closed orifice edge", side * o.W / 2, 0, dir(ca, -(1 + sa)), false});
        // open orifice edge: from above, aimed at the edge, from inside the
        // cone. Falling straight over the edge it meets the inclined wall first
        // (the centre (W/2, y) is 0.5 y from it: at y < 2r, above the edge),
        // which deflects it to the axis: it leaves (a base orifice's edge
        // would bounce it straight up, tests/silo/silos.cpp)
        targets.push_back({"open orifice edge, falling", side * o.W / 2, 0, dir(0, -1), true, true});
        targets.push_back({"open orifice edge, bisector", side * o.W / 2, 0, dir(ca, -(1 + sa)), true});
        // sliding down an inclined wall into the open orifice
        // (the centre aimed at r from the wall, 0.6 up it from the edge)
        targets.push_back({"down the inclined wall, open", side * (o.W / 2 + 0.6 * sa - r * ca), 0.6 * ca + r * sa,
                           dir(-sa, -ca), true, true});
    }
    targets.push_back({"base, closed", 0, 0, -pi / 2, false});
    targets.push_back({"orifice centre, open", 0, 0, -pi / 2, true, true});
    int left = 0, throws = 0;
    for (double speed : {5.0, 20.0, 40.0}) {
        for (const Target& tg : targets) {
            // start 4 back along the throw (the centre aims at the point; at the
            // lowest speed gravity bends the path by at most 0.5 d)
            const double sx = tg.px - 4 * std::cos(tg.angle), sy = tg.py - 4 * std::sin(tg.angle);
            BOOST_REQUIRE_MESSAGE(o.inside(sx, sy), tg.what << ": start (" << sx << ", " << sy << ") inside");
            const Throw t = throw_disc(d, tg.open, sx, sy, tg.angle, speed);
            ++throws;
            BOOST_TEST_MESSAGE("speed " << speed << ", " << tg.what << " at (" << tg.px << ", " << tg.py << "): "
                                        << (t.left ? "left" : "stayed") << ", least clearance " << t.clearance);
            BOOST_TEST(t.clearance > -max_overlap, "speed " << speed << ", " << tg.what << ": clearance " << t.clearance);
            BOOST_TEST(!t.outside, "speed " << speed << ", " << tg.what << ": centre outside the walls");
            // closed: none can leave. Open: the three aimed into the orifice
            // leave; the rest, aimed at walls and at an edge from inside (which
            // bounce them back up into the hopper), stay for the 3 time units
            // (measured at every speed; geometry alone does not decide it)
            BOOST_TEST(t.left == tg.leaves, "speed " << speed << ", " << tg.what << ": "
                                                    << (t.left ? "left" : "stayed"));
            if (t.left) {
                ++left;
                // one crossing of the orifice line, inside the orifice: a centre
                // crossing y = 0 further than W/2 - r + max_overlap from the axis
                // would have its circle inside an edge
                BOOST_TEST(t.crossings == 1);
                BOOST_TEST(std::fabs(t.cross_x) < o.W / 2 - r + max_overlap,
                           "speed " << speed << ", " << tg.what << ": crossed at x = " << t.cross_x);
                BOOST_TEST(t.events == 1u);
            }
        }
    }
    BOOST_TEST_MESSAGE(left << " of " << throws << " throws left through the orifice");
    BOOST_TEST(left == 15);  // 5 a speed (the three open targets aimed at the orifice, both sides for two)
}

namespace {
using DiscHopper = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, Hopper, gf::observe::FlowRate>;
using MixHopper = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, Hopper, gf::observe::FlowRate>;

constexpr double hopper_half_width = 10;
constexpr std::size_t hopper_bodies = 400;

struct HopperRun {
    gf::observe::FlowFit q;
    std::size_t events = 0, reinserted = 0, raised = 0, crossings = 0;
    double worst_crossing_overlap = -1e300, worst_gap = 1e300;
};

/// Fills a hopper of orifice width W (half-angle 30 degrees, 20 wide) with
/// `hopper_bodies` bodies on a lattice above the junction, settles it closed,
/// opens it and discharges for `duration`, checking step by step:
///  - every circle that crosses the orifice line y = 0 downwards does so inside
///    the orifice: its centre within W/2 - r (+ a bound on its overlap with an
///    edge) of the axis; every discharged body was seen crossing with all its
///    circles (geometry, independent of the library's circle_outside);
///  - every reinserted body is in the band (centre between band_bottom + r and
///    that + 4, the band height, or in the next two bands up), inside the
///    vertical part of the hopper (the band starts above the junction), at rest
///    (speed factor 0), no circle overlapping any other;
///  - N and the number of bodies of each kind, hence the mass, do not change.
/// Bug it catches: a discharge through a wall (a body detected outside where it
/// is not, an orifice cut at the wrong place), reinsertion out of the band or
/// overlapping, moving, or of the wrong kind, a guard (escaped) that stops a
/// legal flow.
template <class Sim, class Shape>
HopperRun hopper_discharge(const Shape& shape, double W, double xdb, double duration) {
    const double hw = hopper_half_width;
    Hopper::Def def{.half_width = hw, .wall_height = 100, .width = W, .half_angle = 30};
    const Outline o(def);
    gf::fill::FillDef fill;
    fill.count = hopper_bodies;
    fill.dumbbell_fraction = xdb;
    fill.seed = 5;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle
    const double h = gf::fill::lattice_height(shape, 2 * hw, hopper_bodies, xdb);
    fill.region = {-hw, hw, o.hj, o.hj + h};  // above the junction: fill::place takes a rectangle
    def.wall_height = o.hj + h + 5;
    Sim sim({}, shape, {}, Hopper{def}, gf::fill::place(shape, fill), gf::observe::FlowRate({.t_begin = 2.0}));
    const auto settle = sim.run_until_settled(1e-4, 80.0, 2000);
    sim.open_orifices();
    const double bottom = sim.reinsertion_band_bottom();
    BOOST_TEST_MESSAGE("hopper W " << W << ", X_db " << xdb << ": settled in " << settle << " steps, band at "
                                   << bottom << ", junction " << o.hj);
    // the documented condition for reinsertion across the container's width
    BOOST_TEST_REQUIRE(bottom > o.hj);

    const std::size_t n = sim.size();
    auto kind_counts = [&] {
        std::array<std::size_t, 2> k{};
        for (auto kind : sim.bodies().kind) ++k[static_cast<std::size_t>(kind)];
        return k;
    };
    const auto kinds0 = kind_counts();
    double mass0 = 0;
    for (double m : sim.bodies().mass) mass0 += m;
    HopperRun run;
    // reinserted bodies in the vertical part of the hopper: inside the walls
    gtest::DischargeAudit audit(hw, W, o.hj);
    audit.start(sim);
    const auto steps = static_cast<std::int64_t>(duration / sim.def().dt);
    for (std::int64_t s = 0; s < steps; ++s) {
        const std::size_t before = sim.discharges().size();
        sim.step();
        audit.after_step(sim, before);
        const gf::Bodies& B = sim.bodies();
        if ((s + 1) % 1000 == 0) BOOST_TEST_REQUIRE(B.size() == n);
    }
    BOOST_TEST((kind_counts() == kinds0));
    double mass = 0;
    for (double m : sim.bodies().mass) mass += m;
    BOOST_TEST(std::fabs(mass - mass0) <= 1e-12 * mass0);  // the same masses summed in another order
    run.reinserted = audit.reinserted;
    run.raised = audit.raised;
    run.crossings = audit.crossings;
    run.worst_gap = audit.worst_gap;
    run.worst_crossing_overlap = audit.worst_crossing_overlap;
    run.q = gf::observe::find_observer<gf::observe::FlowRate>(sim).total(sim.time());
    run.events = sim.discharges().size();
    BOOST_TEST(run.reinserted == run.events);
    BOOST_TEST_MESSAGE("hopper W " << W << ", X_db " << xdb << ": Q = " << run.q.rate << " +- " << run.q.block_error
                                   << " (" << run.events << " bodies, " << run.raised
                                   << " reinserted above the first band), smallest gap of a reinserted body "
                                   << run.worst_gap << ", largest overlap with an edge at a crossing "
                                   << run.worst_crossing_overlap);
    return run;
}
}  // namespace

BOOST_AUTO_TEST_CASE(hopper_flow_grows_with_W_and_keeps_N) {
    gtest::QuietWarnings quiet;
    // Measured (this build): Q = 8.9 +- 0.4, 14.8 +- 1.0, 22.4 +- 1.1 for
    // W = 6, 8, 10 (4.2 to 7.1 disc diameters; 49 to 126 bodies in 10 time
    // units), 17.9 +- 1.0 for the X_db = 0.5 mixture at W = 10
    std::vector<HopperRun> runs;
    for (double W : {6.0, 8.0, 10.0}) runs.push_back(hopper_discharge<DiscHopper>(gf::shape::Disc{}, W, 0.0, 10.0));
    for (std::size_t k = 0; k < runs.size(); ++k) {
        BOOST_TEST(runs[k].reinserted > 30u);  // the checks ran (measured: 49, 85, 126)
        BOOST_TEST(runs[k].worst_gap > 0.0);   // exact: bounding circles apart
        // measured: no circle touched an edge as its centre crossed the orifice
        // line (largest "overlap" -0.002 to -0.02). Bound 0.01, as for base
        // orifices (tests/silo/silos.cpp): a circle pressed on an edge by the
        // weight of 50 bodies overlaps it by 1.3e-3, and an orifice 0.01
        // narrower than W fails it
        BOOST_TEST(runs[k].worst_crossing_overlap < 0.01);
        if (k == 0) continue;
        // each step up in W raises Q by more than twice the combined block error
        const double err = std::hypot(runs[k].q.block_error, runs[k - 1].q.block_error);
        BOOST_TEST(runs[k].q.rate - runs[k - 1].q.rate > 2 * err);
    }
    // a mixture: two kinds (kinds kept), two circles a body (each crossing inside)
    const HopperRun mix = hopper_discharge<MixHopper>(gf::shape::Mixture{}, 10.0, 0.5, 10.0);
    BOOST_TEST(mix.reinserted > 30u);
    BOOST_TEST(mix.worst_gap > 0.0);
    BOOST_TEST(mix.worst_crossing_overlap < 0.01);
}
