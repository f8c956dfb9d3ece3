// Simulation's parts alone (include/grainflow/simulation/*.hpp,
// include/grainflow/geometry/contact_gap.hpp): the contact geometry and the
// diagnostics' reductions over it, the clock, the body store, the neighbour
// manager's carry-over, the thread plan's ranges, the scene checks. Each part
// is built here from plain data, without a Simulation.
#define BOOST_TEST_MODULE sim_parts
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <boost/test/unit_test.hpp>

#include <grainflow/geometry/contact_gap.hpp>
#include <grainflow/shape/shape.hpp>
#include <grainflow/simulation/body_store.hpp>
#include <grainflow/simulation/clock.hpp>
#include <grainflow/simulation/diagnostics.hpp>
#include <grainflow/simulation/neighbor_manager.hpp>
#include <grainflow/simulation/scene_checks.hpp>
#include <grainflow/simulation/thread_plan.hpp>

namespace gf = grainflow;
using gf::index_t;

namespace {

/// Three unit-radius circles on the x axis at 0, 1.5 and 4 (the first two
/// overlap by 0.5, the third is apart), listed as pairs (0, 1) and (1, 2), and
/// a wall along y = -0.75 listed for circle 0 (overlap 0.25).
struct Row {
    std::vector<double> x{0.0, 1.5, 4.0}, y{0.0, 0.0, 0.0}, v{0.0, 0.0, 0.0}, r{1.0, 1.0, 1.0}, m{2.0, 2.0, 2.0};
    std::vector<double> f{0.0, 0.0, 0.0}, g{0.0, 0.0, 0.0}, t{0.0, 0.0, 0.0};
    gf::neighbor::ContactList<2> pairs, walls;
    std::vector<gf::geometry::Segment> segments{{-10.0, -0.75, 10.0, -0.75, 0}};
    Row() {
        pairs.push(0, 1, gf::pair_key(0, 1));
        pairs.push(1, 2, gf::pair_key(1, 2));
        walls.push(0, 0, gf::geometry::wall_key(0, 0));
        for (auto* l : {&pairs, &walls})
            for (auto& h : l->history) h.assign(l->size(), 0.0);
    }
    gf::CircleView view() {
        return {x.data(), y.data(), v.data(), v.data(), v.data(), r.data(), m.data(), f.data(), g.data(), t.data(), 3};
    }
};

/// A law with only what the diagnostics ask: normal energy d^2 R.
struct SpringLaw {
    double normal_energy(double d, double r) const { return d * d * r; }
};

}  // namespace

BOOST_AUTO_TEST_CASE(contact_gap_overlap_and_touching) {
    const gf::geometry::PairGap g = gf::geometry::pair_gap(0.0, 0.0, 1.0, 1.5, 0.0, 1.0);
    BOOST_TEST(g.touching());
    BOOST_TEST(g.overlap() == 0.5);
    BOOST_TEST(g.overlap_hypot() == 0.5);
    BOOST_TEST(!gf::geometry::pair_gap(0.0, 0.0, 1.0, 2.0, 0.0, 1.0).touching());  // just touching is apart
    const gf::geometry::Segment s{-1.0, -0.75, 1.0, -0.75, 0};
    const gf::geometry::WallGap w = gf::geometry::wall_gap(s, 0.0, 0.0, 1.0);
    BOOST_TEST(w.touching());
    BOOST_TEST(w.overlap() == 0.25);
    // a NaN position touches nothing (the guard's finite check reports it)
    BOOST_TEST(!gf::geometry::pair_gap(std::nan(""), 0.0, 1.0, 0.0, 0.0, 1.0).touching());
}

BOOST_AUTO_TEST_CASE(diagnostics_are_reductions_over_the_contact_geometry) {
    Row row;
    const gf::CircleView c = row.view();
    const auto [np, nw] = gf::diagnostics::contact_counts(c, row.pairs, row.walls, row.segments);
    BOOST_TEST(np == 1u);
    BOOST_TEST(nw == 1u);
    std::size_t worst = 99;
    BOOST_TEST(gf::diagnostics::max_pair_overlap(c, row.pairs, worst) == 0.5);
    BOOST_TEST(worst == 0u);
    BOOST_TEST(gf::diagnostics::max_wall_overlap(c, row.walls, row.segments, worst) == 0.25);
    BOOST_TEST(worst == 0u);
    // normal energy d^2 R: the pair (R_eff 1/2) and the wall (R = 1)
    const double e = gf::diagnostics::elastic_energy(SpringLaw{}, c, row.pairs, row.walls, row.segments);
    BOOST_TEST(e == 0.25 * 0.5 + 0.0625 * 1.0);
    const gf::diagnostics::ElasticInPlay in_play =
        gf::diagnostics::elastic_in_play(SpringLaw{}, c, row.pairs, row.walls, row.segments);
    BOOST_TEST(in_play.energy == e);  // no tangential energy in this law
    BOOST_TEST(in_play.deepest == 0.5);
    BOOST_TEST(in_play.deepest_r_eff == 0.5);
    BOOST_TEST(in_play.deepest_m_eff == 1.0);
    // nothing touches: no worst contact
    row.x[1] = -3.0;
    BOOST_TEST(gf::diagnostics::max_pair_overlap(row.view(), row.pairs, worst) == 0.0);
    BOOST_TEST(worst == row.pairs.size());
}

BOOST_AUTO_TEST_CASE(clock_counts_from_its_origin) {
    gf::Clock clock;
    for (int s = 0; s < 10; ++s) clock.advance(0.1);
    BOOST_TEST(clock.step == 10);
    BOOST_TEST(clock.time == 10 * 0.1);
    clock.set_origin();
    clock.advance(0.5);
    BOOST_TEST(clock.time == 10 * 0.1 + 0.5);
    BOOST_TEST(clock.time_at(13, 0.5) == 10 * 0.1 + 3 * 0.5);
    clock.restart();
    BOOST_TEST(clock.step == 0);
    BOOST_TEST(clock.time == 0.0);
}

BOOST_AUTO_TEST_CASE(body_store_lays_out_and_sorts_circles) {
    gf::shape::Mixture shape;
    gf::BodyStore<false> store;
    gf::detail::set_checked_geometry(shape, store);
    BOOST_TEST(store.key_stride == 2);
    std::vector<gf::BodyInit> init(3);
    init[0] = {gf::BodyKind::dumbbell, 10.0, 0.0};
    init[1] = {gf::BodyKind::disc, 0.0, 0.0};
    init[2] = {gf::BodyKind::dumbbell, 5.0, 0.0, 0.5};
    store.set_bodies(init);
    BOOST_TEST(store.circle_count() == 5u);
    BOOST_TEST(store.bodies.first_circle[2] == 3);
    BOOST_TEST(store.body_of_circle(4) == 2u);
    BOOST_TEST(store.circle_keys[4] == gf::circle_key(2, 1));
    BOOST_TEST(!store.sizes.uniform);  // a disc and a dumbbell's circles differ in radius
    BOOST_TEST(store.sizes.max_circles_present == 2);
    // the dumbbell at theta = 0.5: its circles at its centre +- (cos, sin) / 2
    BOOST_TEST(std::fabs(std::fabs(store.circles.x[3] - 5.0) - 0.5 * std::cos(0.5)) < 1e-15);
    BOOST_TEST(std::fabs(store.circles.x[3] + store.circles.x[4] - 10.0) < 1e-15);
    // sorted along x (one cell row): the disc, the dumbbell at 5, then at 10; ids and keys follow their bodies
    gf::neighbor::CellGrid grid;
    store.spatial_sort(grid, 3.0);
    BOOST_TEST(store.bodies.id[0] == 1);
    BOOST_TEST(store.bodies.id[1] == 2);
    BOOST_TEST(store.bodies.id[2] == 0);
    BOOST_TEST(store.circle_keys[0] == gf::circle_key(1, 0));
    BOOST_TEST(store.circle_keys[1] == gf::circle_key(2, 0));
}

BOOST_AUTO_TEST_CASE(neighbor_manager_carries_histories_by_key) {
    Row row;
    gf::NeighborManager<2> lists;
    const std::vector<std::int64_t> keys{0, 1, 2};
    const std::vector<index_t> body{0, 1, 2};
    auto build = [&] {
        lists.keep_live_histories();
        lists.build(row.view(), body.data(), keys.data(), 1, 1.0, 0.3, row.segments, true);
    };
    build();
    BOOST_TEST(lists.pairs.size() == 1u);  // (0, 1); (1, 2) is beyond R_a + R_b + skin
    BOOST_TEST(lists.walls.size() == 3u);  // every circle within R + skin of the wall
    BOOST_TEST(lists.rebuilds == 1);
    BOOST_TEST(!lists.needs_rebuild);
    lists.pairs.history[0][0] = 0.125;
    build();
    BOOST_TEST(lists.pairs.history[0][0] == 0.125);
    BOOST_TEST(lists.history_of(gf::pair_key(0, 1))[0] == 0.125);
    lists.erased_ids = {1};  // body 1 reinserted: its histories go
    build();
    BOOST_TEST(lists.pairs.history[0][0] == 0.0);
    BOOST_TEST(lists.erased_ids.empty());
    // the skin check's limit: (skin / 2)^2
    BOOST_TEST(gf::NeighborManager<2>::skin_check_limit2(0.3) == 0.25 * 0.3 * 0.3);
}

BOOST_AUTO_TEST_CASE(thread_plan_ranges_cover_the_arrays) {
    gf::Bodies bodies;
    bodies.resize(10);
    for (std::size_t b = 0; b < 10; ++b) bodies.first_circle[b] = static_cast<index_t>(2 * b);
    gf::ThreadPlan plan;
    plan.reset(2, bodies, 20);
    BOOST_TEST(plan.ranges() == 2);
    const auto [lo0, hi0] = plan.bodies(0, 10);
    const auto [lo1, hi1] = plan.bodies(1, 10);
    BOOST_TEST(lo0 == 0u);
    BOOST_TEST(hi0 == lo1);
    BOOST_TEST(hi1 == 10u);
    // a range's circles are its bodies' circles
    BOOST_TEST(plan.circles(1, 20).first == 2 * lo1);
    BOOST_TEST(plan.circles(1, 20).second == 20u);
    // one thread runs every range, in order
    std::vector<int> seen;
    plan.for_each_range(gf::detail::Team{}, [&](int r) { seen.push_back(r); });
    BOOST_TEST((seen == std::vector<int>{0, 1}));
    double sum = 0;
    for (const double s : plan.shares()) sum += s;
    BOOST_TEST(sum == 1.0);
    // one range: the whole of every array
    plan.reset(1, bodies, 20);
    BOOST_TEST(plan.walls(0, 7).second == 7u);
}

namespace {

/// The fallback watch's clock in this test (detail::watch_clock): seconds
/// that the driver below advances by each step's cost on the machine it
/// emulates.
double fake_now = 0;
double fake_clock() { return fake_now; }

/// Steps of n bodies, 2 threads asked for, through ThreadPlan as
/// Simulation::step uses it: one thread when capped(), else the team; each
/// step costs n / (body-steps per second of one thread or of the team).
struct WatchDriver {
    static constexpr std::size_t n = 1000;
    gf::Bodies bodies;
    gf::ThreadPlan plan;
    std::int64_t step = 0, on_one = 0;
    double one_rate = 1e7, team_rate = 1.8e7;  ///< body-steps/s: an idle 2-core machine
    WatchDriver() {
        bodies.resize(n);
        for (std::size_t b = 0; b < n; ++b) bodies.first_circle[b] = static_cast<index_t>(b);
        fake_now = 1000;
        gf::detail::watch_clock = fake_clock;
        plan.set_fallback({});  // the defaults: periods of 0.25 s, 2 in a row, ratio 1, retry 60 s, probe 60 s
    }
    ~WatchDriver() { gf::detail::watch_clock = nullptr; }
    void run_for(double seconds) {
        const double end = fake_now + seconds;
        while (fake_now < end) {
            const int T = plan.capped() ? 1 : 2;
            if (plan.ranges() != T) plan.reset(T, bodies, n);
            for (int r = 0; r < T; ++r) plan.tally(r).ran_on = r;
            fake_now += static_cast<double>(n) / (T == 1 ? one_rate : team_rate);
            on_one += T == 1 ? 1 : 0;
            ++step;
            plan.watch(2, T, step, 1e-3 * static_cast<double>(step), n);
        }
    }
};

}  // namespace

// The fallback's watch (ThreadPlan::watch) on an emulated machine: the
// team's speed against one thread's, measured in probe periods. Idle (the
// team 1.8 times one thread): only the probes run on one thread, no
// fallback. Busy (the team at a quarter of one thread, the figure of
// docs/performance.md's busy core): the probe, two slow team periods, then
// one thread, at the ratio 4 exactly; the retry after 60 s finds it still
// busy and waits 120 s; once idle the next retry keeps the team. The bugs
// caught: a ratio the wrong way up (idle falls back), no probe (never falls
// back), a retry that does not double its wait or never returns to the team.
BOOST_AUTO_TEST_CASE(the_fallback_compares_the_team_with_a_one_thread_probe) {
    WatchDriver idle;
    BOOST_TEST(idle.plan.capped());  // the first period measures one thread
    idle.run_for(150);
    const gf::ThreadUse& u = idle.plan.use();
    BOOST_TEST(u.events.empty());
    // probes at the start, after 60 s and after 120 s: 3 periods of 0.25 s on one thread,
    // each of 2500 steps of 1e-4 s plus its untimed first step (and the last team step's)
    BOOST_TEST(u.probe_steps == idle.on_one);
    BOOST_TEST(idle.on_one >= 3 * 2500);
    BOOST_TEST(idle.on_one <= 3 * 2503);
    BOOST_TEST(u.ratio == 1e7 / 1.8e7, boost::test_tools::tolerance(1e-9));  // team time over one thread's, per body-step
    BOOST_TEST(u.used == 2);

    WatchDriver busy;
    busy.team_rate = 0.25e7;
    busy.run_for(1.0);
    BOOST_REQUIRE(busy.plan.use().events.size() == 1u);
    const gf::ThreadEvent first = busy.plan.use().events[0];
    BOOST_TEST(first.from == 2);
    BOOST_TEST(first.to == 1);
    BOOST_TEST(first.ratio == 4.0, boost::test_tools::tolerance(1e-9));
    BOOST_TEST(first.retry_after == 60.0);
    // the probe (2501 steps of 1e-4 s) and two team periods (626 steps of 4e-4 s each, and one untimed)
    BOOST_TEST(first.step >= 2500 + 2 * 625);
    BOOST_TEST(first.step <= 2503 + 2 * 627 + 1);
    BOOST_TEST(busy.plan.capped());
    busy.run_for(61);  // the retry: one team period, still busy
    auto ev = busy.plan.use().events;
    BOOST_REQUIRE(ev.size() == 3u);
    BOOST_TEST(ev[1].to == 2);
    BOOST_TEST(ev[1].wall - first.wall >= 60.0);
    BOOST_TEST(ev[1].wall - first.wall <= 60.25 + 1e-3);
    BOOST_TEST(ev[2].to == 1);
    BOOST_TEST(ev[2].retry_after == 120.0);
    busy.team_rate = 1.8e7;  // the other process ends
    busy.run_for(121);
    ev = busy.plan.use().events;
    BOOST_REQUIRE(ev.size() == 4u);
    BOOST_TEST(ev[3].to == 2);
    BOOST_TEST(ev[3].wall - ev[2].wall >= 120.0);
    BOOST_TEST(!busy.plan.capped());
    BOOST_TEST(busy.plan.use().ratio == 1e7 / 1.8e7, boost::test_tools::tolerance(1e-9));
    // back on the team for good: its probes of one thread resume (60 s after the last measurement)
    const std::int64_t probes = busy.plan.use().probe_steps;
    busy.run_for(61);
    BOOST_TEST(busy.plan.use().probe_steps - probes >= 2500);
    BOOST_TEST(busy.plan.use().events.size() == 4u);

    // the fallback off: the team throughout, however slow, and no probe
    WatchDriver off;
    off.plan.set_fallback({.enabled = false});
    off.team_rate = 0.25e7;
    off.run_for(2);
    BOOST_TEST(off.on_one == 0);
    BOOST_TEST(off.plan.use().probe_steps == 0);
    BOOST_TEST(off.plan.use().used == 2);
    BOOST_TEST(off.plan.use().events.empty());

    // a busy process that arrives mid-run: two team periods after it, one thread
    WatchDriver later;
    later.run_for(10);
    const std::int64_t arrived = later.step;
    later.team_rate = 0.25e7;
    later.run_for(2);
    BOOST_REQUIRE(later.plan.use().events.size() == 1u);
    BOOST_TEST(later.plan.use().events[0].step - arrived <= 3 * 627);  // the period under way and two slow ones
}

BOOST_AUTO_TEST_CASE(scene_checks_name_the_quantity) {
    gf::SimulationDef def;
    def.dt = 0;
    BOOST_CHECK_EXCEPTION(gf::detail::check_def(def), gf::error, [](const gf::error& e) {
        return std::string(e.what()).find("time step dt") != std::string::npos;
    });
    std::vector<gf::BodyInit> init(1);
    init[0].vx = std::numeric_limits<double>::quiet_NaN();
    BOOST_CHECK_EXCEPTION(
        gf::detail::check_body_inits(gf::shape::Disc{}, std::span<const gf::BodyInit>(init)), gf::error,
        [](const gf::error& e) { return std::string(e.what()).find("body 0 vx") != std::string::npos; });
}
