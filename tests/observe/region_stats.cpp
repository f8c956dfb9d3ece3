// observe::RegionStats and geometry/clip.hpp against exact answers: clipped
// circle areas (closed forms and a midpoint integration written here), the
// coordination of a triangular lattice, the granular temperature of rigid
// motions and of a hand-computed set, the study's regions at W = 25 and 45
// against docs/physics.md's numbers, the JSON output read back, and bad input.
// The module of test_regions (order_parameter.cpp is its other suite).
#define BOOST_TEST_MODULE regions
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/geometry/clip.hpp>
#include <grainflow/observe/region_stats.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
namespace obs = gf::observe;
using gf::BodyInit;
using gf::BodyKind;
using Law = gf::contact::HertzHistory;
using Box = gf::boundary::Box;

namespace {

constexpr double pi = std::numbers::pi;
constexpr double s2 = std::numbers::sqrt2;
constexpr double r_disc = 0.5 * s2;  // the study's disc: diameter sqrt(2)

/// No gravity, an impact speed for the time-step check (nothing falls).
gf::SimulationDef still_def() {
    gf::SimulationDef def;
    def.gravity = 0;
    def.impact_speed = 2;
    return def;
}

/// Area of the disc (cx, cy, r) inside [x0, x1] x [y0, y1] by the midpoint rule
/// on `n` strips in x over the disc's span, each chord clipped in y exactly.
/// The chord length behaves like sqrt(distance) at the disc's ends, so the
/// error is O((2r/n)^1.5) r: with n = 1e5, about 1e-7 r^2 at worst.
double midpoint_area(double cx, double cy, double r, double x0, double x1, double y0, double y1, int n = 100000) {
    const double a = std::max(x0, cx - r), b = std::min(x1, cx + r);
    if (!(b > a)) return 0.0;
    const double h = (b - a) / n;
    double area = 0;
    for (int i = 0; i < n; ++i) {
        const double x = a + (i + 0.5) * h, s = std::sqrt(std::max(0.0, r * r - (x - cx) * (x - cx)));
        area += std::max(0.0, std::min(y1, cy + s) - std::max(y0, cy - s)) * h;
    }
    return area;
}

/// Circle segment beyond a chord at distance d from the centre: r^2 acos(d/r) - d sqrt(r^2 - d^2).
double segment_area(double r, double d) { return r * r * std::acos(d / r) - d * std::sqrt(r * r - d * d); }

obs::Region region(std::string name, double x0, double x1, double y0, double y1) {
    obs::Region r;
    r.name = std::move(name);
    r.x0 = x0;
    r.x1 = x1;
    r.y0 = y0;
    r.y1 = y1;
    return r;
}

template <class Shape>
using StillSim = gf::Simulation<Shape, Law, Box>;

}  // namespace

BOOST_AUTO_TEST_SUITE(region_stats)

// ---- exact clipping ------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(circle_rect_area_matches_closed_forms_and_integration) {
    namespace geo = gf::geometry;
    const double r = 0.7;
    // inside, apart: exact (no arithmetic but pi r^2): any difference is a wrong branch
    BOOST_TEST(geo::circle_rect_area(0, 0, r, -1, 1, -1, 1) == pi * r * r);
    BOOST_TEST(geo::circle_rect_area(5, 0, r, -1, 1, -1, 1) == 0.0);
    // one edge at distance d: pi r^2 - segment; 1e-13 relative is round-off of
    // asin/acos on O(1) values: a wrong cap sign or factor 2 is O(1)
    for (double d : {-0.69, -0.3, 0.0, 0.2, 0.5, 0.69}) {
        const double expect = d >= 0 ? pi * r * r - segment_area(r, d) : segment_area(r, -d);
        BOOST_TEST(geo::circle_rect_area(0, 0, r, -d, 10, -10, 10) == expect, boost::test_tools::tolerance(1e-13));
        BOOST_TEST(geo::circle_rect_area(0, 0, r, -10, 10, -10, d) == expect, boost::test_tools::tolerance(1e-13));
    }
    // a centred corner: a quarter exactly (the quadrant term alone)
    BOOST_TEST(geo::circle_rect_area(0, 0, r, 0, 5, 0, 5) == 0.25 * pi * r * r, boost::test_tools::tolerance(1e-14));
    // infinite bounds (fill::bed_stats's band): the two edge caps
    const double inf = std::numeric_limits<double>::infinity();
    BOOST_TEST(geo::circle_rect_area(0, 0, r, -inf, inf, -0.2, 0.3) ==
                   pi * r * r - segment_area(r, 0.2) - segment_area(r, 0.3),
               boost::test_tools::tolerance(1e-13));
    // random rectangles and circles (cut by one edge, two, a corner, all four)
    // against the midpoint rule: 1e-6 r^2 is ten times the rule's worst error
    // (see midpoint_area); a wrong corner term is >= 1e-3 r^2 for these sizes
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> u(-1, 1);
    double worst = 0;
    for (int t = 0; t < 60; ++t) {
        const double cx = u(rng), cy = u(rng), rr = 0.3 + 0.7 * std::fabs(u(rng));
        const double x0 = u(rng), x1 = x0 + 1.5 * std::fabs(u(rng)), y0 = u(rng), y1 = y0 + 1.5 * std::fabs(u(rng));
        const double exact = geo::circle_rect_area(cx, cy, rr, x0, x1, y0, y1);
        const double mid = midpoint_area(cx, cy, rr, x0, x1, y0, y1);
        worst = std::max(worst, std::fabs(exact - mid) / (rr * rr));
    }
    BOOST_TEST_MESSAGE("circle_rect_area vs midpoint, worst |diff| / r^2 = " << worst);
    BOOST_TEST(worst < 1e-6);
}

BOOST_AUTO_TEST_CASE(area_fraction_of_hand_placed_bodies) {
    gtest::QuietWarnings quiet;
    // region [0, 10] x [0, 10]; a disc cut by the left edge (centre 0.3 inside),
    // a disc cut by the corner (10, 10) (centre outside by 0.2 and 0.4), a disc
    // fully inside, a disc fully outside, and a dumbbell lying on the top edge
    // (both circles' centres on it: each exactly half inside)
    std::vector<BodyInit> b{{BodyKind::disc, 0.3, 5.0},
                            {BodyKind::disc, 10.2, 10.4},
                            {BodyKind::disc, 5.0, 5.0},
                            {BodyKind::disc, 12.0, 5.0},
                            {BodyKind::dumbbell, 5.0, 10.0, 0.0}};
    StillSim<gf::shape::Mixture> sim(still_def(), {}, Law{}, Box({-20, 20, -20, 20}), b);
    obs::RegionStats stats({.regions = {region("square", 0, 10, 0, 10)}, .sample_every = 1});
    stats.sample(sim);
    const double edge = pi * r_disc * r_disc - segment_area(r_disc, 0.3);
    const double corner = midpoint_area(10.2, 10.4, r_disc, 0, 10, 0, 10);
    const double inside = pi * r_disc * r_disc;
    const double dumbbell = 0.5 * pi * 0.25 * 2;
    const double expect = (edge + corner + inside + dumbbell) / 100;
    const obs::RegionResult res = stats.result("square");
    BOOST_TEST_MESSAGE("area fraction " << res.area_fraction.value << ", expected " << expect);
    // 1e-8 relative: the corner's midpoint integral is good to ~1e-7 r^2 = 5e-8
    // of the total 1.6; a circle left out or counted whole is > 5e-3 relative
    BOOST_TEST(res.area_fraction.value == expect, boost::test_tools::tolerance(1e-8));
    BOOST_TEST(res.area_fraction.error == 0.0);  // one sample: no spread
    // centres in [0, 10) x [0, 10): the edge disc and the inside one (not the
    // dumbbell, centred on y = 10: the region is half-open)
    BOOST_TEST(res.body_samples == 2.0);
}

// ---- coordination ----------------------------------------------------------------------

namespace {
/// A triangular lattice of discs, `cols` x `rows`, spacing a = 2 r (1 + gap)
/// (gap < 0: overlapping), the bottom row at height r (1 + floor_gap) above the base y = 0.
struct Lattice {
    std::vector<BodyInit> bodies;
    double a = 0, row = 0, y0 = 0;
};
Lattice lattice(int cols, int rows, double gap, double floor_gap) {
    Lattice l;
    l.a = 2 * r_disc * (1 + gap);
    l.row = l.a * std::sqrt(3.0) / 2;
    l.y0 = r_disc * (1 + floor_gap);
    for (int j = 0; j < rows; ++j)
        for (int i = 0; i < cols; ++i)
            l.bodies.push_back({BodyKind::disc, 5.0 + i * l.a + ((j % 2) ? 0.5 * l.a : 0.0), l.y0 + j * l.row});
    return l;
}
}  // namespace

BOOST_AUTO_TEST_CASE(coordination_of_a_triangular_lattice_is_six_walls_apart) {
    gtest::QuietWarnings quiet;
    // touching: every neighbour overlaps by 2e-4 r (a slight overlap; the
    // contact test is overlap > 0), the bottom row overlaps the base by 1e-4 r
    const Lattice l = lattice(12, 10, -1e-4, -1e-4);
    StillSim<gf::shape::Disc> sim(still_def(), {}, Law{}, Box({0, 40, 0, 40}), l.bodies);
    // interior: one full ring of the lattice away from its edges; floor: the bottom row, away from its ends
    const double xa = 5.0 + 1.5 * l.a, xb = 5.0 + 9.5 * l.a;
    obs::RegionStats stats({.regions = {region("interior", xa, xb, l.y0 + 1.5 * l.row, l.y0 + 7.5 * l.row),
                                        region("floor", xa, xb, 0.0, l.y0 + 0.5 * l.row)},
                            .sample_every = 1});
    stats.sample(sim);
    const obs::RegionResult in = stats.result("interior"), fl = stats.result("floor");
    BOOST_TEST_MESSAGE("interior: " << in.body_samples << " bodies, z = " << in.coordination.value
                                    << ", walls " << in.wall_coordination.value << "; floor: " << fl.body_samples
                                    << " bodies, z = " << fl.coordination.value << ", walls "
                                    << fl.wall_coordination.value);
    // exact integers averaged: == (a missed or doubled contact changes z by >= 1/48)
    BOOST_TEST(in.body_samples == 48.0);  // 8 columns x 6 rows centred in the region
    BOOST_TEST(in.coordination.value == 6.0);
    BOOST_TEST(in.wall_coordination.value == 0.0);
    // the bottom row: two neighbours beside, two above, and the base (a wall, counted apart)
    BOOST_TEST(fl.body_samples == 8.0);
    BOOST_TEST(fl.coordination.value == 4.0);
    BOOST_TEST(fl.wall_coordination.value == 1.0);

    // the same lattice opened by a gap of 1e-4 r: listed (within the skin) but
    // not touching, so no contacts (catches counting the Verlet candidates)
    const Lattice apart = lattice(12, 10, 1e-4, 1e-4);
    StillSim<gf::shape::Disc> sim2(still_def(), {}, Law{}, Box({0, 40, 0, 40}), apart.bodies);
    BOOST_TEST(sim2.contacts().size() > 0u);  // candidates are listed
    obs::RegionStats stats2({.regions = {region("all", 0, 40, 0, 40)}, .sample_every = 1});
    stats2.sample(sim2);
    BOOST_TEST(stats2.result(0).coordination.value == 0.0);
    BOOST_TEST(stats2.result(0).wall_coordination.value == 0.0);
}

BOOST_AUTO_TEST_CASE(coordination_counts_bodies_and_walls_not_circle_contacts) {
    gtest::QuietWarnings quiet;
    // a flat dumbbell on the base (both circles touch wall 0: one wall), and a
    // flat dumbbell on top of it (two circle contacts with one body: one
    // neighbour). Circle radius 0.5; overlaps 1e-4.
    std::vector<BodyInit> b{{BodyKind::dumbbell, 5.0, 0.5 - 1e-4, 0.0}, {BodyKind::dumbbell, 5.0, 1.5 - 3e-4, 0.0}};
    StillSim<gf::shape::Dumbbell> sim(still_def(), {}, Law{}, Box({0, 10, 0, 10}), b);
    obs::RegionStats stats({.regions = {region("lower", 0, 10, 0, 1), region("upper", 0, 10, 1, 2)},
                            .sample_every = 1});
    stats.sample(sim);
    std::size_t touching = 0;
    for (std::size_t k = 0; k < sim.contacts().size(); ++k) touching += sim.contacts()[k].touching ? 1 : 0;
    BOOST_TEST(touching == 4u);  // 2 circle pairs + 2 circle-wall contacts: the scene is what it should be
    // == : counts of 1 or 2 per body; counting circle contacts would give 2
    BOOST_TEST(stats.result("lower").coordination.value == 1.0);
    BOOST_TEST(stats.result("lower").wall_coordination.value == 1.0);
    BOOST_TEST(stats.result("upper").coordination.value == 1.0);
    BOOST_TEST(stats.result("upper").wall_coordination.value == 0.0);
}

// ---- granular temperature and velocities ---------------------------------------------------

BOOST_AUTO_TEST_CASE(temperature_is_zero_for_a_rigid_translation) {
    gtest::QuietWarnings quiet;
    // a bed of discs and dumbbells, apart (no contacts), all moving at one
    // velocity without spin, no gravity: a rigid translation for the whole run
    std::vector<BodyInit> b;
    for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i)
            b.push_back({(i + j) % 2 ? BodyKind::dumbbell : BodyKind::disc, 10.0 + 2.5 * i, 10.0 + 2.5 * j,
                         0.3 * i, 0.3, -0.7, 0.0});
    obs::RegionStats observer({.regions = {region("bed", 0, 50, 0, 50), region("part", 12, 20, 12, 20)},
                               .sample_every = 10});
    gf::Simulation<gf::shape::Mixture, Law, Box, obs::RegionStats> sim(still_def(), {}, Law{}, Box({0, 50, 0, 50}),
                                                                      b, observer);
    sim.run(50);
    const obs::RegionStats& s = obs::find_observer<obs::RegionStats>(sim);
    BOOST_TEST(s.samples() == 5);  // steps 10, 20, ..., 50: the sample hook ran every sample_every steps
    const obs::RegionResult bed = s.result("bed");
    BOOST_TEST(bed.body_samples == 5.0 * 64);
    // the velocities are stored minus the first sample's mean, so a rigid
    // translation gives zero to the rounding of that mean (~1e-17 squared):
    // 1e-25 catches a missing mean subtraction (0.29 here) and a mean taken
    // over the wrong bodies
    BOOST_TEST_MESSAGE("rigid translation: T_g = " << bed.temperature.value);
    BOOST_TEST(std::fabs(bed.temperature.value) < 1e-25);
    BOOST_TEST(std::fabs(s.result("part").temperature.value) < 1e-25);
    BOOST_TEST(bed.vx.value == 0.3, boost::test_tools::tolerance(1e-14));  // mean velocity: rounding only
    BOOST_TEST(bed.vy.value == -0.7, boost::test_tools::tolerance(1e-14));
    // equal per-sample values have no spread: exactly 0 (a one-pass variance
    // of unshifted values leaves sqrt(rounding) ~ 1e-9 here)
    BOOST_TEST(bed.vx.error == 0.0);
    BOOST_TEST(bed.speed.error == 0.0);
    BOOST_TEST(bed.area_fraction.error == 0.0);  // bodies far inside "bed": the same area every sample
    BOOST_TEST(bed.speed.value == std::hypot(0.3, 0.7), boost::test_tools::tolerance(1e-14));
    BOOST_TEST(bed.max_speed == std::hypot(0.3, 0.7), boost::test_tools::tolerance(1e-14));
    BOOST_TEST(bed.coordination.value == 0.0);
    // the profile: every bin that holds bodies has the same velocity, normalised to 1
    for (const obs::ProfileBin& pb : bed.profile.bins)
        if (pb.count > 0) {
            BOOST_TEST(pb.vx_normalised == 1.0, boost::test_tools::tolerance(1e-14));
            BOOST_TEST(pb.vy_normalised == -1.0, boost::test_tools::tolerance(1e-14));
        }
}

BOOST_AUTO_TEST_CASE(temperature_of_a_hand_computed_set_with_spins) {
    gtest::QuietWarnings quiet;
    // two discs and a dumbbell (M = pi/2 each; I = pi/8 for a disc, 3 pi/16 for
    // the dumbbell), apart:
    //   V = (1, 0), w = 2;  V = (0, 1), w = 0;  V = (-1, -1), w = -2   (dumbbell)
    // <V> = 0, <w> = 0: sum M |V|^2 = pi/2 (1 + 1 + 2) = 2 pi,
    // sum I w^2 = 4 pi/8 + 4 (3 pi/16) = 5 pi/4; T_g = (1/3)(1/3)(13 pi/4) = 13 pi/36
    std::vector<BodyInit> b{{BodyKind::disc, 2, 2, 0, 1, 0, 2},
                            {BodyKind::disc, 5, 2, 0, 0, 1, 0},
                            {BodyKind::dumbbell, 8, 2, 0.4, -1, -1, -2}};
    StillSim<gf::shape::Mixture> sim(still_def(), {}, Law{}, Box({0, 10, 0, 10}), b);
    obs::RegionStats stats({.regions = {region("all", 0, 10, 0, 10)}, .sample_every = 1});
    stats.sample(sim);
    // 1e-14: the sum of three terms and one division; a missing 1/3, a lost
    // rotational term (-> 8 pi/36) or a mass-weighted spin are O(1) off
    BOOST_TEST(stats.result(0).temperature.value == 13 * pi / 36, boost::test_tools::tolerance(1e-14));
    BOOST_TEST(stats.result(0).max_speed == s2, boost::test_tools::tolerance(1e-15));
    BOOST_TEST(stats.result(0).speed.value == (2 + s2) / 3, boost::test_tools::tolerance(1e-15));

    // The spatio-temporal mean pools the samples: one bed moving rigidly at
    // (+1, 0) in one sample and (-1, 0) in the next has <V> = 0 over both and
    // T_g = (1/3) M |V|^2 = pi/6 (a per-sample mean would give 0)
    std::vector<BodyInit> plus, minus;
    for (int i = 0; i < 4; ++i) {
        plus.push_back({BodyKind::disc, 1.5 + 2 * i, 5, 0, 1, 0, 0});
        minus.push_back({BodyKind::disc, 1.5 + 2 * i, 5, 0, -1, 0, 0});
    }
    StillSim<gf::shape::Disc> sp(still_def(), {}, Law{}, Box({0, 10, 0, 10}), plus);
    StillSim<gf::shape::Disc> sm(still_def(), {}, Law{}, Box({0, 10, 0, 10}), minus);
    obs::RegionStats pooled({.regions = {region("all", 0, 10, 0, 10)}, .sample_every = 1});
    pooled.sample(sp);
    pooled.sample(sm);
    const obs::RegionResult p = pooled.result(0);
    BOOST_TEST(p.temperature.value == pi / 6, boost::test_tools::tolerance(1e-14));  // rounding of a few sums
    BOOST_TEST(p.temperature.error < 1e-15);  // both samples contribute pi/6: no spread
    BOOST_TEST(std::fabs(p.vx.value) < 1e-15);
    BOOST_TEST(p.vx.error == 1.0, boost::test_tools::tolerance(1e-14));  // per-sample means +-1: std sqrt(2), / sqrt(2)
}

// ---- the study's regions -----------------------------------------------------------------

BOOST_AUTO_TEST_CASE(study_regions_at_w25_and_w45_are_physics_md_numbers) {
    // docs/physics.md, "The study's regions as functions of the silo":
    // R1 = 50 - 5 sqrt2 < x < 50, 3.5 - sqrt2 < y < 3.5 + W + sqrt2;
    // the study's A, B, C: 35<x<45 & 10<y<W-5; 15<x<25 & W-5<y<W+5; 5<x<15 & 60<y<70.
    // 1e-13 absolute: sums of numbers below 100 (exact but for sqrt2's rounding);
    // a region tied to the wrong edge is off by >= 3.5
    for (double W : {25.0, 45.0}) {
        gf::boundary::LateralOrifice silo({.half_width = 50, .width = W, .bottom = 3.5});
        const std::vector<obs::Region> r = obs::study_regions(silo);
        BOOST_REQUIRE(r.size() == 4u);
        auto check = [&](const obs::Region& g, const char* name, double x0, double x1, double y0, double y1) {
            BOOST_TEST(g.name == name);
            BOOST_TEST(std::fabs(g.x0 - x0) < 1e-13, name << " W " << W << " x0 " << g.x0);
            BOOST_TEST(std::fabs(g.x1 - x1) < 1e-13, name << " W " << W << " x1 " << g.x1);
            BOOST_TEST(std::fabs(g.y0 - y0) < 1e-13, name << " W " << W << " y0 " << g.y0);
            BOOST_TEST(std::fabs(g.y1 - y1) < 1e-13, name << " W " << W << " y1 " << g.y1);
        };
        check(r[0], "R1", 50 - 5 * s2, 50, 3.5 - s2, 3.5 + W + s2);
        check(r[1], "A", 35, 45, 10, W - 5);
        check(r[2], "B", 15, 25, W - 5, W + 5);
        check(r[3], "C", 5, 15, 60, 70);
        BOOST_TEST((r[0].profile.axis == obs::Axis::y));
        BOOST_TEST(r[0].profile.scale == W);  // the study's y/W
        // the orifice in the left wall: the same regions mirrored in x
        gf::boundary::LateralOrifice left({.half_width = 50, .width = W, .bottom = 3.5, .right_wall = false});
        const std::vector<obs::Region> m = obs::study_regions(left);
        for (std::size_t k = 0; k < r.size(); ++k) {
            BOOST_TEST(std::fabs(m[k].x0 + r[k].x1) < 1e-13);
            BOOST_TEST(std::fabs(m[k].x1 + r[k].x0) < 1e-13);
            BOOST_TEST(m[k].y0 == r[k].y0);
            BOOST_TEST(m[k].y1 == r[k].y1);
        }
    }
    // R1 sits on the orifice of the silo code: its right edge on the orifice
    // wall's line, its y span the orifice's, sqrt2 (a disc diameter) beyond each edge
    gf::boundary::LateralOrifice silo({.width = 30});
    silo.open();
    const obs::Region r1 = obs::region_r1(silo);
    for (const gf::geometry::Segment& s : silo.segments())
        if (s.wall_id == gf::boundary::wall_ids::right) {
            BOOST_TEST(s.x0 == r1.x1);
            BOOST_TEST((std::fabs(std::max(s.y0, s.y1) - (r1.y0 + s2)) < 1e-13 ||
                        std::fabs(std::min(s.y0, s.y1) - (r1.y1 - s2)) < 1e-13));
        }
    gtest::expect_error([] { (void)obs::order_parameter_regions(gf::boundary::LateralOrifice({.width = 12})); },
                        {"W > 15", "12"});
    // R2: above the right orifice of two W = 20 orifices L = 10 apart ([5, 25]):
    // width W + 2 sqrt2 centred on it, 0 < y < 5 sqrt2
    const obs::Region r2 = obs::region_r2(gf::boundary::BaseOrifices(gf::boundary::BaseOrifices::two_orifices(20, 10)));
    BOOST_TEST(std::fabs(r2.x0 - (5 - s2)) < 1e-13);
    BOOST_TEST(std::fabs(r2.x1 - (25 + s2)) < 1e-13);
    BOOST_TEST(std::fabs((r2.x1 - r2.x0) - (20 + 2 * s2)) < 1e-13);
    BOOST_TEST(r2.y0 == 0.0);
    BOOST_TEST(std::fabs(r2.y1 - 5 * s2) < 1e-13);
    BOOST_TEST((r2.profile.axis == obs::Axis::x));
}

// ---- JSON ---------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(json_read_back_equals_the_results) {
    gtest::QuietWarnings quiet;
    // a small bed falling in a box: non-trivial values with errors
    const Lattice l = lattice(8, 5, 0.05, 0.5);
    obs::Region prof = region("low", 4, 20, 0, 6);
    prof.profile = {obs::Axis::x, 4, 4.0, 2.0};
    gf::SimulationDef def;
    def.impact_speed = 3;
    gf::Simulation<gf::shape::Disc, Law, Box, obs::RegionStats> sim(
        def, {}, Law{}, Box({0, 30, 0, 30}), l.bodies,
        obs::RegionStats({.regions = {region("bed", 0, 30, 0, 3), prof}, .sample_every = 500}));
    sim.run(20000);  // the bed lands (t = 2): contacts, a changing cut at y = 3
    const obs::RegionStats& s = obs::find_observer<obs::RegionStats>(sim);
    const nlohmann::json j = nlohmann::json::parse(s.json().dump(2));
    BOOST_TEST(j["samples"].get<std::int64_t>() == 40);
    BOOST_REQUIRE(j["regions"].size() == 2u);
    for (std::size_t k = 0; k < 2; ++k) {
        const obs::RegionResult r = s.result(k);
        const nlohmann::json& g = j["regions"][k];
        // == : nlohmann writes doubles in their shortest round-trip form
        BOOST_TEST(g["name"].get<std::string>() == r.name);
        BOOST_TEST(g["rectangle"]["x1"].get<double>() == r.x1);
        BOOST_TEST(g["area_fraction"]["value"].get<double>() == r.area_fraction.value);
        BOOST_TEST(g["area_fraction"]["error"].get<double>() == r.area_fraction.error);
        BOOST_TEST(g["granular_temperature"]["value"].get<double>() == r.temperature.value);
        BOOST_TEST(g["granular_temperature"]["error"].get<double>() == r.temperature.error);
        BOOST_TEST(g["granular_temperature"]["unit"].get<std::string>() == "rho d^3 g");
        BOOST_TEST(g["coordination"]["value"].get<double>() == r.coordination.value);
        BOOST_TEST(g["wall_coordination"]["value"].get<double>() == r.wall_coordination.value);
        BOOST_TEST(g["mean_vy"]["value"].get<double>() == r.vy.value);
        BOOST_TEST(g["mean_speed"]["error"].get<double>() == r.speed.error);
        BOOST_TEST(g["max_speed"]["value"].get<double>() == r.max_speed);
        BOOST_TEST(g["body_samples"].get<double>() == r.body_samples);
        BOOST_REQUIRE(g["profile"]["bins"].size() == r.profile.bins.size());
        BOOST_TEST(g["profile"]["axis"].get<std::string>() == std::string(obs::to_string(r.profile.axis)));
        for (std::size_t b = 0; b < r.profile.bins.size(); ++b) {
            const nlohmann::json& jb = g["profile"]["bins"][b];
            BOOST_TEST(jb["vy"]["value"].get<double>() == r.profile.bins[b].vy.value);
            BOOST_TEST(jb["vy"]["error"].get<double>() == r.profile.bins[b].vy.error);
            BOOST_TEST(jb["vy_normalised"].get<double>() == r.profile.bins[b].vy_normalised);
            BOOST_TEST(jb["normalised"].get<double>() == r.profile.bins[b].normalised);
        }
    }
    // the values are not trivial (the test would pass on zeros otherwise)
    const obs::RegionResult bed = s.result("bed");
    BOOST_TEST_MESSAGE("falling bed: phi " << bed.area_fraction.value << " +- " << bed.area_fraction.error << ", T_g "
                                           << bed.temperature.value << ", z " << bed.coordination.value);
    BOOST_TEST(bed.area_fraction.value > 0.1);
    BOOST_TEST(bed.area_fraction.value < 0.91);  // below the hexagonal packing's pi / sqrt(12)
    BOOST_TEST(bed.temperature.value > 0.0);
    BOOST_TEST(bed.area_fraction.error > 0.0);
    BOOST_TEST(bed.coordination.value > 0.0);
    BOOST_TEST(bed.wall_coordination.value > 0.0);
    BOOST_TEST(s.result("low").profile.bins[1].normalised == 3.0);  // bin [8, 12]: (10 - origin 4) / scale 2
}

// ---- in a discharge ---------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(study_regions_in_a_small_side_wall_discharge) {
    gtest::QuietWarnings quiet;
    // a narrow side-wall silo (half width 25, W = 16: region A exists) with 600
    // discs and dumbbells, fallen for 3 time units, then 3 time units of
    // discharge with reinsertion (the observer sees reinserted bodies' ids
    // again). Not a reference: checks that the regions sit where the flow is.
    using Lat = gf::boundary::LateralOrifice;
    const Lat silo({.half_width = 25, .wall_height = 200, .width = 16, .bottom = 3.5});
    const gf::shape::Mixture shape{};
    const double h = gf::fill::lattice_height(shape, 50, 600, 0.5);
    const gf::fill::FillDef fd{.region = {-25, 25, 0, h}, .count = 600, .dumbbell_fraction = 0.5, .seed = 5,
                               .method = gf::fill::Method::lattice};
    std::vector<obs::Region> regions = obs::study_regions(silo);
    regions.pop_back();  // C (60 < y < 70) is above this bed
    gf::Simulation<gf::shape::Mixture, Law, Lat, obs::RegionStats> sim(
        gf::SimulationDef{}, shape, Law{}, silo, gf::fill::place(shape, fd),
        obs::RegionStats({.regions = regions, .sample_every = 100}));
    sim.run(30000);
    sim.open_orifices();
    obs::find_observer<obs::RegionStats>(sim) = obs::RegionStats({.regions = regions, .sample_every = 100});
    sim.run(30000);
    const obs::RegionResult r1 = obs::find_observer<obs::RegionStats>(sim).result("R1");
    BOOST_TEST_MESSAGE("discharge: " << sim.discharges().size() << " bodies out; R1 phi " << r1.area_fraction.value
                                     << ", T_g " << r1.temperature.value << ", V (" << r1.vx.value << ", "
                                     << r1.vy.value << "), z " << r1.coordination.value);
    BOOST_TEST(sim.discharges().size() > 0u);
    BOOST_TEST(r1.samples == 300);
    BOOST_TEST(r1.mean_bodies > 1.0);
    // beside the orifice the flow goes out through it: +x, several sigma
    BOOST_TEST(r1.vx.value > 3 * r1.vx.error);
    BOOST_TEST(r1.area_fraction.value > 0.1);
    BOOST_TEST(r1.area_fraction.value < 0.91);
    BOOST_TEST(r1.temperature.value > 0.0);
}

// ---- bad input ------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(bad_regions_are_rejected_at_construction) {
    auto make = [](std::vector<obs::Region> r, std::int64_t every = 10) {
        return [r, every] { obs::RegionStats s({.regions = r, .sample_every = every}); };
    };
    gtest::expect_error(make({}), {"RegionStats", "at least one region"});
    gtest::expect_error(make({region("", 0, 1, 0, 1)}), {"empty name"});
    gtest::expect_error(make({region("a", 0, 1, 0, 1), region("a", 2, 3, 0, 1)}), {"duplicate", "'a'"});
    gtest::expect_error(make({region("a", 1, 1, 0, 1)}), {"'a'", "x1 (1)", "x0 (1)"});
    gtest::expect_error(make({region("a", 0, 1, 2, -1)}), {"'a'", "y1 (-1)", "y0 (2)"});
    gtest::expect_error(make({region("a", std::nan(""), 1, 0, 1)}), {"'a' x0", "finite", "nan"});
    gtest::expect_error(make({region("a", 0, std::numeric_limits<double>::infinity(), 0, 1)}), {"x1", "inf"});
    obs::Region bins = region("b", 0, 1, 0, 1);
    bins.profile.bins = 0;
    gtest::expect_error(make({bins}), {"'b' profile bins", "got 0"});
    bins.profile.bins = -3;
    gtest::expect_error(make({bins}), {"got -3"});
    obs::Region scale = region("s", 0, 1, 0, 1);
    scale.profile.scale = 0;
    gtest::expect_error(make({scale}), {"'s' profile scale", "> 0"});
    gtest::expect_error(make({region("a", 0, 1, 0, 1)}, 0), {"sample_every", "got 0"});
    gtest::expect_error(make({region("a", 0, 1, 0, 1)}, -5), {"sample_every", "got -5"});
    obs::RegionStats ok({.regions = {region("a", 0, 1, 0, 1)}});
    gtest::expect_error([&] { (void)ok.result("b"); }, {"no region named 'b'"});
}

BOOST_AUTO_TEST_SUITE_END()
