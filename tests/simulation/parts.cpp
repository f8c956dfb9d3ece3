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
