// Bad input is a grainflow::error before any work, whose message names the
// quantity and its value (issue 12, section 4): overlapping initial bodies,
// observers that sample every 0 steps, wall segments of zero length or with
// ids that collide in the wall contact key, FlowRate windows and events; and
// the time a numerical_error gives after set_time_step.
#define BOOST_TEST_MODULE input_checks
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using gf::BodyKind;
using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
using MixSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;

namespace {
constexpr double disc_r = std::numbers::sqrt2 / 2;  // the default disc: diameter sqrt(2)

/// A row of n discs 1.5 apart at y = 2 (gaps of 0.086: no contact).
std::vector<BodyInit> row(std::size_t n) {
    std::vector<BodyInit> b(n);
    for (std::size_t k = 0; k < n; ++k) {
        b[k].x = -0.75 * static_cast<double>(n) + 1.5 * static_cast<double>(k);
        b[k].y = 2;
    }
    return b;
}
}  // namespace

// ---- 1. overlapping initial bodies --------------------------------------------------

BOOST_AUTO_TEST_CASE(overlapping_initial_bodies_are_named_with_the_overlap) {
    const gf::boundary::Box box({-25, 25, 0, 5});
    {
        // body 17 put 0.3 above body 5 (and 1.53 from every other body): the
        // message names the bodies by their index in the initial list (the
        // simulation sorts them by cell, so slots are not ids) and the overlap
        // 2 r - 0.3, printed to 17 digits (the prefix is exact to 13)
        auto b = row(30);
        b[17].x = b[5].x;
        b[17].y = b[5].y + 0.3;
        gtest::expect_error([&] { DiscSim({}, {}, {}, box, b); },
                            {"initial bodies 5 and 17 overlap by 1.114213562373", "d, 1.5757359312880",
                             "of the smaller radius", "max_initial_overlap = 0.1"});
        // exactly coincident: an error whatever the tolerance (1 is the largest allowed)
        b[17].y = b[5].y;
        gf::SimulationDef def;
        def.max_initial_overlap = 1.0;
        gtest::expect_error(
            [&] { DiscSim(def, {}, {}, box, b); },
            {"initial bodies 5 and 17 have coincident circle centres", gf::detail::cat("centre (", b[5].x, ", 2)")});
    }
    {
        // the tolerance: 0.1 of the smaller radius by default. An overlap of
        // 0.09 r passes, 0.11 r does not (a settled bed overlaps by ~0.01 r)
        std::vector<BodyInit> b(2);
        b[0].y = b[1].y = 2;
        b[1].x = 2 * disc_r - 0.09 * disc_r;
        DiscSim ok({}, {}, {}, box, b);
        BOOST_TEST(ok.size() == 2u);
        b[1].x = 2 * disc_r - 0.11 * disc_r;
        gtest::expect_error([&] { DiscSim({}, {}, {}, box, b); },
                            {"initial bodies 0 and 1 overlap by 0.0777817459305", "0.10999999999"});
        // a stricter tolerance rejects the 0.09 r one, naming its value
        gf::SimulationDef def;
        def.max_initial_overlap = 0.05;
        b[1].x = 2 * disc_r - 0.09 * disc_r;
        gtest::expect_error([&] { DiscSim(def, {}, {}, box, b); },
                            {"overlap by 0.0636396103067", "max_initial_overlap = 0.05"});
    }
    {
        // a disc on the centre of circle 1 of a dumbbell (theta = 0: circles at x = -0.5, 0.5)
        std::vector<BodyInit> b(3);
        b[0].kind = BodyKind::dumbbell;
        b[0].y = 2;
        b[1].x = -3;
        b[1].y = 2;
        b[2].x = 0.5;
        b[2].y = 2;
        gtest::expect_error([&] { MixSim({}, {}, {}, box, b); },
                            {"initial bodies 0 and 2 have coincident circle centres", "circle 1 of body 0 (radius 0.5",
                             "circle 0 of body 2"});
    }
    {
        // the study's size: a square lattice of 30000 discs (spacing 1.5)
        // passes, and a copy of body 0 appended as body 30000 is found (the
        // check goes over the pair list, O(N); all pairs, O(N^2), would take
        // 4.5e8 distance evaluations)
        std::vector<BodyInit> b;
        for (int i = 0; i < 300; ++i)
            for (int j = 0; j < 100; ++j) {
                BodyInit s;
                s.x = -225 + 1.5 * i;
                s.y = 1 + 1.5 * j;
                b.push_back(s);
            }
        const gf::boundary::Box big({-226, 226, 0, 160});
        gtest::QuietWarnings quiet;
        DiscSim ok({}, {}, {}, big, b);
        BOOST_TEST(ok.size() == 30000u);
        b.push_back(b[0]);
        gtest::expect_error([&] { DiscSim({}, {}, {}, big, b); },
                            {"initial bodies 0 and 30000 have coincident circle centres"});
    }
    for (double bad : {-0.1, 1.5, std::nan("")}) {
        gf::SimulationDef def;
        def.max_initial_overlap = bad;
        gtest::expect_error([&] { DiscSim(def, {}, {}, box, row(2)); }, {"max_initial_overlap", gf::detail::cat(bad)});
    }
}

// ---- 2. observers ---------------------------------------------------------------------

namespace {
/// Samples every `every` steps and counts the samples.
struct Counter {
    std::int64_t every = 1;
    int samples = 0;
    std::int64_t sample_every() const { return every; }
    template <class Sim>
    void sample(const Sim&) {
        ++samples;
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(observers_must_sample_every_positive_number_of_steps) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box, Counter, Counter>;
    const gf::boundary::Box box({-5, 5, 0, 5});
    // 0 would divide by zero in the step (step % every), -3 would never sample
    gtest::expect_error([&] { Sim({}, {}, {}, box, row(1), Counter{0}, Counter{1}); },
                        {"observer 0: sample_every() must be > 0, got 0"});
    gtest::expect_error([&] { Sim({}, {}, {}, box, row(1), Counter{1}, Counter{-3}); },
                        {"observer 1: sample_every() must be > 0, got -3"});
    Sim ok({}, {}, {}, box, row(1), Counter{1}, Counter{4});
    ok.run(10);
    BOOST_TEST(ok.observer<0>().samples == 10);
    BOOST_TEST(ok.observer<1>().samples == 2);  // steps 4 and 8
}

// ---- 3. wall segments -----------------------------------------------------------------

namespace {
/// A box whose segments are given, and which gets one more when it "opens".
struct Walls {
    static constexpr std::string_view name = "walls";
    static constexpr bool has_exits = false;
    std::vector<gf::geometry::Segment> segs;
    gf::geometry::Segment on_open{};  ///< appended by open() if add_on_open
    bool add_on_open = false;
    Walls() {
        const double c[4][4] = {{-5, 0, 5, 0}, {5, 0, 5, 5}, {5, 5, -5, 5}, {-5, 5, -5, 0}};
        for (int k = 0; k < 4; ++k) {
            gf::geometry::Segment s;
            s.x0 = c[k][0];
            s.y0 = c[k][1];
            s.x1 = c[k][2];
            s.y1 = c[k][3];
            s.wall_id = k;
            segs.push_back(s);
        }
    }
    bool open_ = false;
    const std::vector<gf::geometry::Segment>& segments() const { return segs; }
    gf::boundary::Rect container() const { return {-5, 5, 0, 5}; }
    void validate(double) const {}
    void open() {
        open_ = true;
        if (add_on_open) segs.push_back(on_open);
    }
    bool is_open() const { return open_; }
    int orifice_count() const { return 0; }
    bool circle_outside(double, double, double) const { return false; }
    int orifice_of(double, double) const { return -1; }
    bool escaped(double, double) const { return false; }
};
using WallSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, Walls>;
}  // namespace

BOOST_AUTO_TEST_CASE(wall_ids_beyond_eight_name_their_own_contacts) {
    // Ids only name the walls' contacts: the box with wall ids 0, 16, 8, 2^20 - 1
    // (base, right, top, left) gives the same bits as with 0, 1, 2, 3 (the keys
    // sort alike). Disc 0 sits in the right corner spinning (springs on the base
    // and the right wall), disc 1 slides along the base (a spring on the base,
    // and rebuilds as it moves, which carry the springs over by key). Bug it
    // catches: a key that does not give back its circle and wall id (the former
    // circle key * 8 + wall id fails the read-back below: under it disc 0's
    // contact with the right wall, circle key 0 and id 16, has the key of disc
    // 1's contact with the base, circle key 2 and id 0), a wall id packed into
    // too few bits.
    auto run = [](std::array<int, 4> ids) {
        Walls w;
        for (std::size_t k = 0; k < 4; ++k) w.segs[k].wall_id = ids[k];
        std::vector<BodyInit> b(2);
        b[0].x = 5 - disc_r;
        b[0].y = disc_r;
        b[0].omega = -3;  // clockwise: it rolls into the wall
        b[1].x = -2;
        b[1].y = disc_r;
        b[1].vx = 2;
        WallSim sim({}, {}, {}, w, b);
        sim.run(20000);
        return sim;
    };
    const WallSim a = run({0, 1, 2, 3}), b = run({0, 16, 8, gf::geometry::max_wall_ids - 1});
    BOOST_TEST(a.rebuild_count() > 3);  // the springs were carried over
    std::size_t springs = 0;
    for (std::size_t k = 0; k < a.wall_list().size(); ++k) springs += a.wall_list().history[0][k] != 0.0;
    BOOST_TEST(springs >= 2u);  // disc 0 on two walls at the end, at least
    for (std::size_t i = 0; i < 2; ++i) {
        BOOST_TEST(a.bodies().x[i] == b.bodies().x[i]);
        BOOST_TEST(a.bodies().y[i] == b.bodies().y[i]);
        BOOST_TEST(a.bodies().vx[i] == b.bodies().vx[i]);
        BOOST_TEST(a.bodies().omega[i] == b.bodies().omega[i]);
    }
    BOOST_TEST((a.wall_list().history[0] == b.wall_list().history[0]));
    // the keys name circle and wall, and read back
    for (std::size_t k = 0; k < b.wall_list().size(); ++k) {
        const auto key = b.wall_list().key[k];
        const auto seg = static_cast<std::size_t>(b.wall_list().b[k]);
        BOOST_TEST(gf::geometry::wall_key_wall(key) == b.boundary().segments()[seg].wall_id);
        BOOST_TEST(gf::geometry::wall_key_circle(key) ==
                   2 * b.bodies().id[static_cast<std::size_t>(b.wall_list().a[k])]);
    }
}

BOOST_AUTO_TEST_CASE(wall_segments_of_zero_length_or_with_colliding_ids_are_rejected) {
    {
        Walls w;
        w.segs[2] = {1, 5, 1, 5, 2};
        gtest::expect_error([&] { WallSim({}, {}, {}, w, row(1)); }, {"wall segment 2 has zero length at (1, 5)"});
    }
    {
        // a wall contact's key is (circle key << 20) | wall id: id 2^20 of
        // circle k would be id 0 of circle k + 1, and a negative id wraps
        const int max = gf::geometry::max_wall_ids;
        for (int id : {max, -1, max + 5}) {
            Walls w;
            w.segs[1].wall_id = id;
            gtest::expect_error([&] { WallSim({}, {}, {}, w, row(1)); },
                                {gf::detail::cat("wall segment 1 has wall id ", id, ", outside [0, 1048576)")});
        }
        Walls w;
        w.segs[1].wall_id = max - 1;  // the largest that fits
        WallSim ok({}, {}, {}, w, row(1));
        BOOST_TEST(ok.size() == 1u);
    }
    {
        // a segment that appears only when the orifices open is checked at
        // construction too (before any work, not at the opening)
        Walls w;
        w.add_on_open = true;
        w.on_open = {2, 0, 2, 0, 0};
        gtest::expect_error([&] { WallSim({}, {}, {}, w, row(1)); },
                            {"wall segment 4 (orifices open) has zero length at (2, 0)"});
        w.on_open = {2, 0, 2, std::nan(""), 0};
        gtest::expect_error([&] { WallSim({}, {}, {}, w, row(1)); }, {"wall segment 4 (orifices open) y1", "nan"});
    }
    {
        // a side orifice that reaches the wall top (bottom + W = wall_height)
        // leaves no piece above it, rather than a zero-length one
        gf::boundary::LateralOrifice::Def d;
        d.half_width = 5;
        d.wall_height = 8;
        d.bottom = 2;
        d.width = 6;
        gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice> sim(
            {}, {}, {}, gf::boundary::LateralOrifice(d), row(1));
        sim.open_orifices();
        const auto& s = sim.boundary().segments();
        BOOST_TEST(s.size() == 3u);  // base, solid wall, the piece below the orifice
        for (const auto& seg : s) BOOST_TEST(seg.length() >= 2.0);
    }
}

// ---- 4. FlowRate windows and events -----------------------------------------------------

BOOST_AUTO_TEST_CASE(flow_rate_windows_and_events_are_checked) {
    using gf::observe::FlowRate;
    using gf::observe::FlowRateDef;
    const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
    // a NaN t_begin or t_end used to mean "the default rule" (NaN >= 0 is false)
    gtest::expect_error([&] { FlowRate(FlowRateDef{.t_begin = nan}); }, {"FlowRate t_begin", "nan"});
    gtest::expect_error([&] { FlowRate(FlowRateDef{.t_end = nan}); }, {"FlowRate t_end", "nan"});
    gtest::expect_error([&] { FlowRate(FlowRateDef{.t_end = inf}); }, {"FlowRate t_end", "inf"});
    gtest::expect_error([&] { FlowRate(FlowRateDef{.t_begin = 8, .t_end = 5}); }, {"FlowRate window [8, 5] is empty"});
    gtest::expect_error([&] { FlowRate(FlowRateDef{.blocks = 5, .samples = 19}); },
                        {"FlowRate samples must be in [8 x blocks = 40", "got 19"});
    gtest::expect_error([&] { FlowRate(FlowRateDef{.samples = 2000000000}); }, {"samples", "got 2000000000"});
    gtest::expect_error([&] { FlowRate(FlowRateDef{.blocks = 2000000000}); }, {"blocks", "got 2000000000"});
    FlowRate ok(FlowRateDef{.t_begin = 2, .t_end = 10});
    BOOST_TEST(ok.window(20).second == 10.0);

    // events: 100 unit masses at t = 0.1 k; one NaN time (would make std::sort
    // undefined) or mass names the event
    std::vector<std::pair<double, double>> ev;
    for (int k = 1; k <= 100; ++k) ev.emplace_back(0.1 * k, 1.0);
    const auto q = gf::observe::fit_flow_rate(ev, 2, 8);
    BOOST_TEST(std::fabs(q.rate - 10.0) < 0.2);  // 10 a unit of time; the staircase's slope is within 2 %
    ev[37].first = nan;
    gtest::expect_error([&] { gf::observe::fit_flow_rate(ev, 2, 8); }, {"flow-rate event 37 time", "nan"});
    ev[37] = {3.8, inf};
    gtest::expect_error([&] { gf::observe::fit_flow_rate(ev, 2, 8); }, {"flow-rate event 37 mass", "inf"});
    ev[37] = {3.8, 1.0};
    gtest::expect_error([&] { gf::observe::fit_flow_rate(ev, nan, 8); }, {"t_begin", "nan"});
    gtest::expect_error([&] { gf::observe::fit_flow_rate(ev, 2, inf); }, {"t_end", "inf"});
    gtest::expect_error([&] { gf::observe::fit_flow_rate(ev, 2, 8, 5, 2000000000); }, {"samples", "2000000000"});
    // through the observer: the window's end is the run's time
    FlowRate fr;
    gtest::expect_error([&] { fr.total(nan); }, {"t_end", "nan"});
}

// ---- 5. numerical_error gives the time by the step's clock ---------------------------

BOOST_AUTO_TEST_CASE(numerical_error_time_is_right_after_a_change_of_time_step) {
    // a disc at 1e4 sqrt(g d) along a long box (1 d a step at dt = 1e-4, 2 d at
    // 2e-4; the time-step check knows only the free-fall speed), dt doubled
    // after 1000 steps: it crosses the far wall ~250 steps later and the guard
    // names the step S and t = 0.1 + (S - 1000) 2e-4. Before the fix the guard
    // said S * 2e-4, 0.1 too late
    gtest::QuietWarnings quiet;
    std::vector<BodyInit> b(1);
    b[0].y = 2;
    b[0].vx = 1e4;
    // skin 5: the guard's motion check (at most the larger of a circle radius
    // and the skin per step) lets the 1 and 2 d per step through, so that the
    // escape is what stops it
    DiscSim sim({.skin = 5}, {}, {}, gf::boundary::Box({-10, 1500.5, 0, 5}), b);
    sim.run(1000);
    sim.set_time_step(2e-4);
    std::string msg;
    try {
        sim.run(1000);
    } catch (const gf::numerical_error& e) {
        msg = e.what();
    }
    BOOST_TEST_REQUIRE(msg.find("escaped through a wall") != std::string::npos, msg);
    const auto ps = msg.find("in step "), pt = msg.find("(t = ");
    BOOST_TEST_REQUIRE((ps != std::string::npos && pt != std::string::npos), msg);
    const long step = std::stol(msg.substr(ps + 8));
    const double t = std::stod(msg.substr(pt + 5));
    BOOST_TEST(step > 1200);  // after the change, near the far wall (x = 1000 + 2 (S - 1000))
    BOOST_TEST(step < 1300);
    // the clock of step(): 0.1 + (S - 1000) dt, a few roundings of numbers below 1
    BOOST_TEST(std::fabs(t - (0.1 + static_cast<double>(step - 1000) * 2e-4)) < 1e-12);
    // the time of the step in progress: the last completed step's time + dt
    BOOST_TEST(std::fabs(t - (sim.time() + 2e-4)) < 1e-12);
}
