// Unit tests of a shape policy written outside the library, as a user writes
// them: the trimers of examples/trimer_shape.hpp (discs and three fused
// circles, straight or bent), and shapes defined in this file. Only the
// public headers are used.
//
//  - the trimer's mass, centre of mass and inertia against the area integral;
//  - geometry a simulation refuses (not centred, a bounding radius too small,
//    overlapping circles, too many circles), each a clear error;
//  - a free-space collision of trimers keeps linear momentum and loses energy;
//  - a trimer at rest on the base: each circle carries a third of the weight;
//  - a settled bed of discs and trimers: the walls carry its weight;
//  - a body of five circles (key stride 8, the general reduction) checkpoints
//    and resumes bit for bit.
#define BOOST_TEST_MODULE user_shape
#include <boost/test/unit_test.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <span>
#include <numbers>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "../examples/trimer_shape.hpp"
#include "shape/weight_balance.hpp"
#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using gf::BodyKind;
using TrimerSim = gf::Simulation<user::Trimers, gf::contact::HertzHistory, gf::boundary::Box>;

namespace {
constexpr double pi = std::numbers::pi;

/// Mass, centroid and polar moment about the centroid of the union of the
/// geometry's circles, by the midpoint rule on a square grid of spacing h
/// (independent of rigid_geometry: it sees only which points are covered).
struct AreaIntegral {
    double mass = 0, cx = 0, cy = 0, inertia = 0;
};
AreaIntegral integrate(const gf::BodyGeometry& g, double h) {
    const double R = g.bounding_radius + h;
    AreaIntegral a;
    double sx = 0, sy = 0, sxx = 0;
    const int n = static_cast<int>(std::ceil(2 * R / h));
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const double x = -R + (i + 0.5) * h, y = -R + (j + 0.5) * h;
            bool inside = false;
            for (int c = 0; c < g.n_circles && !inside; ++c) {
                const auto cc = static_cast<std::size_t>(c);
                const double dx = x - g.offset_x[cc], dy = y - g.offset_y[cc];
                inside = dx * dx + dy * dy < g.radius[cc] * g.radius[cc];
            }
            if (!inside) continue;
            a.mass += h * h;
            sx += x * h * h;
            sy += y * h * h;
            sxx += (x * x + y * y) * h * h;
        }
    a.cx = sx / a.mass;
    a.cy = sy / a.mass;
    a.inertia = sxx - a.mass * (a.cx * a.cx + a.cy * a.cy);
    return a;
}

gf::SimulationDef free_space() {
    gf::SimulationDef def;
    def.gravity = 0;
    def.impact_speed = 3;  // no fall: the time-step check needs a speed
    return def;
}
}  // namespace

BOOST_AUTO_TEST_CASE(trimer_mass_centre_and_inertia_are_the_area_integrals) {
    // density 1: mass = area = 3 pi r^2; the midpoint rule's error on a curved
    // boundary is O(h^1.5) in the area (measured 2e-5 relative at h = 1e-3 for
    // the unit disc); 2e-4 is a factor 10 above. The centre: 1e-4 of a diameter.
    // Bug it catches: rigid_geometry not moving the circles to the centre of
    // mass, a parallel-axis term missing or counted about the wrong point, a
    // bend angle applied as the half-angle.
    for (double bend : {180.0, 120.0, 60.0}) {  // straight, bent, the ends touching
        user::TrimerDef def;
        def.bend = bend;
        const gf::BodyGeometry g = user::trimer_geometry(def);
        const AreaIntegral a = integrate(g, 1e-3);
        BOOST_TEST_MESSAGE("bend " << bend << ": mass " << g.mass << " (integral " << a.mass << "), inertia "
                                   << g.inertia << " (" << a.inertia << "), centre (" << a.cx << ", " << a.cy
                                   << "), bounding radius " << g.bounding_radius);
        BOOST_TEST(g.n_circles == 3);
        BOOST_TEST(g.mass == 3 * pi / 4, boost::test_tools::tolerance(1e-14));  // exact: three circles of d = 1
        BOOST_TEST(gtest::rel(a.mass, g.mass) < 2e-4);
        BOOST_TEST(gtest::rel(a.inertia, g.inertia) < 2e-4);
        BOOST_TEST(std::hypot(a.cx, a.cy) < 1e-4);
    }
    // straight: I = 3 (m r^2 / 2) + 2 m d^2 with m = pi/4, r = 1/2, d = 1 (parallel axes)
    const double m = pi / 4;
    BOOST_TEST(user::trimer_geometry({}).inertia == 3 * m * 0.125 + 2 * m, boost::test_tools::tolerance(1e-14));
    BOOST_TEST(user::trimer_geometry({}).bounding_radius == 1.5, boost::test_tools::tolerance(1e-15));
}

BOOST_AUTO_TEST_CASE(trimer_geometry_out_of_range_is_an_error_naming_the_value) {
    user::TrimerDef def;
    def.bend = 50;  // the end circles would overlap
    // Bug it catches: a bend below 60 degrees (end circles overlapping, the
    // mass counted twice in their lens) or overlapping circles accepted silently.
    gtest::expect_error([&] { (void)user::trimer_geometry(def); }, {"trimer bend", "50"});
    const gf::shape::Circle overlapping[2] = {{0, 0, 0.5}, {0.9, 0, 0.5}};
    gtest::expect_error([&] { (void)gf::shape::rigid_geometry(overlapping); },
                        {"circles 0 and 1 overlap", "0.9"});
}

namespace {
/// A shape whose one kind is given as data, to feed the simulation bad geometry.
struct Given {
    static constexpr std::string_view name = "given";
    static constexpr bool one_circle_per_body = false;
    gf::BodyGeometry g{};
    bool accepts(BodyKind k) const { return k == BodyKind{3}; }
    gf::BodyGeometry geometry(BodyKind) const { return g; }
    std::string_view kind_name(BodyKind) const { return "blob"; }
};
using GivenSim = gf::Simulation<Given, gf::contact::HertzHistory, gf::boundary::Box>;

void expect_geometry_error(const gf::BodyGeometry& g, std::initializer_list<std::string> fragments) {
    std::vector<BodyInit> b(1);
    b[0].kind = BodyKind{3};
    b[0].x = 0;
    b[0].y = 5;
    gtest::expect_error([&] { GivenSim(free_space(), Given{g}, {}, gf::boundary::Box({-10, 10, 0, 10}), b); },
                        fragments);
}
}  // namespace

BOOST_AUTO_TEST_CASE(a_simulation_refuses_geometry_that_is_not_rigid_body_data) {
    const gf::shape::Circle c3[3] = {{0, 0, 0.5}, {1, 0, 0.5}, {2, 0, 0.5}};
    gf::BodyGeometry g = gf::shape::rigid_geometry(c3);
    {
        GivenSim ok(free_space(), Given{g}, {}, gf::boundary::Box({-10, 10, 0, 10}),
                    std::vector<BodyInit>{{.kind = BodyKind{3}, .x = 0, .y = 5}});
        BOOST_TEST(ok.circle_key_stride() == 4);  // 3 circles: keys id * 4 + k
    }
    // Bug it catches, each case: the geometry check of set_geometry missing or
    // wrong (an uncentred frame, a bounding radius the cell grid would trust,
    // reading past the 16 circles of BodyGeometry, a zero inertia dividing).
    // the circles as written, not centred: the body would turn about its end circle
    gf::BodyGeometry shifted = g;
    for (int c = 0; c < 3; ++c) shifted.offset_x[static_cast<std::size_t>(c)] = c;
    expect_geometry_error(shifted, {"shape::given blob", "centroid at (1, 0)", "centre of mass"});
    gf::BodyGeometry small = g;
    small.bounding_radius = 1.0;  // the ends reach 1.5
    expect_geometry_error(small, {"shape::given blob has bounding radius 1", "reach 1.5"});
    gf::BodyGeometry many = g;
    many.n_circles = 17;
    expect_geometry_error(many, {"has 17 circles", "1 to 16"});
    gf::BodyGeometry light = g;
    light.inertia = 0;
    expect_geometry_error(light, {"blob moment of inertia"});
}

BOOST_AUTO_TEST_CASE(trimers_collide_in_free_space_keeping_linear_momentum) {
    // a bent trimer spinning into a straight one off-centre, and a disc: pair
    // forces are equal and opposite, so P is kept to the rounding of the kicks
    // (~1e-16 of m|v| per step over ~300 steps in contact: ~1e-15; 1e-13 is a
    // factor 100 above). Dissipative contacts: kinetic energy falls.
    // Bug it catches: a pair force of a 3-circle body added to one side only,
    // the general reduction dropping or doubling a circle's force, or its
    // torque not reaching the body (the spin check).
    user::Trimers shape;
    shape.trimer_def.bend = 100;
    std::vector<BodyInit> b(3);
    b[0] = {.kind = user::Trimers::trimer, .x = -2.2, .y = 0.3, .theta = 0.4, .vx = 2.0, .vy = 0.1, .omega = 3.0};
    b[1] = {.kind = user::Trimers::trimer, .x = 1.5, .y = -0.2, .theta = 1.2, .vx = -1.0, .omega = -1.0};
    b[2] = {.kind = BodyKind::disc, .x = 0.5, .y = 3.0, .vx = 0.0, .vy = -1.5};
    TrimerSim sim(free_space(), shape, {}, gf::boundary::Box({-20, 20, -20, 20}), b);
    sim.keep_contact_records(true);  // contacts() after steps without an observer
    auto momentum = [&] {
        const auto& B = sim.bodies();
        double px = 0, py = 0, scale = 0;
        for (std::size_t i = 0; i < B.size(); ++i) {
            px += B.mass[i] * B.vx[i];
            py += B.mass[i] * B.vy[i];
            scale += B.mass[i] * std::hypot(B.vx[i], B.vy[i]);
        }
        return std::array<double, 3>{px, py, scale};
    };
    const auto p0 = momentum();
    const double ke0 = sim.kinetic_energy();
    double worst = 0;
    int contact_steps = 0, most_pairs = 0;
    for (int s = 0; s < 20000; ++s) {
        sim.step();
        const auto p = momentum();
        worst = std::max(worst, std::hypot(p[0] - p0[0], p[1] - p0[1]) / p0[2]);
        const std::size_t touching = sim.contacts().touching_count();
        contact_steps += touching > 0;
        most_pairs = std::max(most_pairs, static_cast<int>(touching));
    }
    BOOST_TEST_MESSAGE("trimers: " << contact_steps << " steps in contact, up to " << most_pairs
                                   << " touching circle pairs, |dP| / sum m|v| " << worst << ", KE ratio "
                                   << sim.kinetic_energy() / ke0);
    BOOST_TEST_REQUIRE(contact_steps > 100);  // they did collide, over resolved contacts
    BOOST_TEST(worst < 1e-13);
    BOOST_TEST(sim.kinetic_energy() < ke0);
    // and the spins changed: the contacts' torques reached the bodies
    BOOST_TEST(std::fabs(sim.bodies().omega[sim.index_of(0)] - 3.0) > 1e-3);
}

BOOST_AUTO_TEST_CASE(a_straight_trimer_at_rest_on_the_base_each_circle_carries_a_third) {
    // Hertz against the base (R_eff = r = 1/2, the law's K_n = 2e6): each
    // circle's force K_n sqrt(r) delta^1.5 balances M g / 3. Dropped flat from
    // 0.05 and left 20 time units: the bounces and the rocking die out (as for
    // the dumbbell, tests/shape/dumbbell_dynamics.cpp: what is left at t = 20
    // is round-off, 1e-12 relative); 1e-9 as there. Bug it catches: the
    // reduction of three circles (reduce_to_bodies_any) losing the middle or
    // an end circle, or their torques not cancelling (the body would tilt).
    const double M = 3 * pi / 4, r = 0.5, K_n = 2e6;
    const double delta = std::pow(M / 3 / (K_n * std::sqrt(r)), 2.0 / 3.0);
    std::vector<BodyInit> b(1);
    b[0] = {.kind = user::Trimers::trimer, .x = 0.1, .y = r + 0.05};
    TrimerSim sim({}, {}, {}, gf::boundary::Box({-4, 4, 0, 4}), b);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    sim.run(200000);
    const gf::CircleView c = sim.circles();
    for (std::size_t k = 0; k < 3; ++k) {
        const double d = r - c.y[k];
        BOOST_TEST_MESSAGE("circle " << k << ": overlap " << d << " (balance " << delta << "), rel. error "
                                     << gtest::rel(d, delta));
        BOOST_TEST(gtest::rel(d, delta) < 1e-9);
    }
    // the reduction of three circles: the body's force is the weight (round-off of a sum of three)
    BOOST_TEST(gtest::rel(sim.bodies().fy[0], M) < 1e-12);
    BOOST_TEST(std::fabs(std::sin(sim.bodies().theta[0])) < 1e-12);  // and it lies flat
}

BOOST_AUTO_TEST_CASE(a_settled_bed_of_discs_and_trimers_rests_on_its_walls) {
    // 240 bodies, half trimers (bend 120), on a jittered lattice in a box 16 wide
    // and settled to 1e-9 M g d per body. Measured: the wall records' sum and
    // the bodies' sum agree to ~1e-13 of the weight (pair forces cancel up to
    // round-off) and both equal the weight to 1e-5 to 6e-5 (what is left of
    // the settling: the bed's momentum changes by that much over the 0.5 time
    // units averaged; checked to round-off below); 1e-4 bounds it. Bug it
    // catches: a wall record missing a contact or its force for a multi-circle
    // body, FillDef::kinds miscounting the shares, a trimer's mass not the one
    // its contacts see.
    user::Trimers shape;
    shape.trimer_def.bend = 120;
    gf::fill::FillDef f;
    f.count = 240;
    f.kinds = {{user::Trimers::trimer, 0.5}, {BodyKind::disc, 0.5}};
    // (the compact lattice fill: a random loose fill 80 d high takes 10 times
    // longer to fall and settle, for the same check)
    f.method = gf::fill::Method::lattice;
    const double h = gf::fill::lattice_height(shape, 16, f.count, std::span<const gf::fill::KindShare>(f.kinds));
    f.region = {-8, 8, 0, h};
    const auto bodies = gf::fill::place(shape, f);
    std::size_t trimers = 0;
    for (const auto& x : bodies) trimers += x.kind == user::Trimers::trimer;
    BOOST_TEST(trimers == 120u);  // round(0.5 N), the rest discs
    TrimerSim sim({}, shape, {}, gf::boundary::Box({-8, 8, 0, h + 1}), bodies);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    const gtest::WeightBalance w = gtest::settle_and_weigh(sim, 1e-9);
    BOOST_TEST_MESSAGE("trimer bed: weight " << w.weight << ", walls " << w.wall_fy << ", bodies " << w.body_fy
                                             << ", weight + dP/T " << w.from_momentum << " (trapezoid "
                                             << w.body_fy_trapezoid << "), " << w.wall_records
                                             << " wall contacts, KE/body " << w.ke_per_body);
    BOOST_TEST(w.wall_records > 10u);
    BOOST_TEST(std::fabs(w.wall_fy - w.body_fy) < 1e-11 * w.weight);
    // Newton for the whole bed: the mean contact force is the weight plus the
    // bed's momentum change over the window, to round-off (1e-12 of the
    // weight: sums of 240 forces over 5000 steps, measured ~1e-14)
    BOOST_TEST(std::fabs(w.body_fy_trapezoid - w.from_momentum) < 1e-11 * w.weight);
    BOOST_TEST(gtest::rel(w.wall_fy, w.weight) < 1e-4);
}

namespace {
/// Five circles of diameter 0.6 on a ring of radius 0.6: more than the study's
/// shapes hold (key stride 8, the general reduction).
struct Ring5 {
    static constexpr std::string_view name = "ring5";
    static constexpr bool one_circle_per_body = false;
    bool accepts(BodyKind k) const { return k == BodyKind{4}; }
    gf::BodyGeometry geometry(BodyKind) const {
        std::vector<gf::shape::Circle> c;
        for (int i = 0; i < 5; ++i)
            c.push_back({0.6 * std::cos(2 * pi * i / 5), 0.6 * std::sin(2 * pi * i / 5), 0.3});
        return gf::shape::rigid_geometry(c);
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(bodies_of_five_circles_resume_bitwise_from_a_checkpoint) {
    // 150 rings dropped on a lattice into a box: save after 15000 steps and run 15000 more;
    // a fresh simulation loads the file and runs the same 15000: every body bit
    // for bit (the keys id * 8 + k carry every contact history over). Bug it
    // catches: a stride of 2 for 5-circle bodies (keys of two bodies colliding,
    // histories swapped at a rebuild or a load), the stride not the same after
    // load, the general reduction path not deterministic.
    using RingSim = gf::Simulation<Ring5, gf::contact::HertzHistory, gf::boundary::Box>;
    gf::fill::FillDef f;
    f.count = 150;
    f.kinds = {{BodyKind{4}, 1.0}};
    // (compact, so that the bodies are on each other within the run)
    f.method = gf::fill::Method::lattice;
    const double h = gf::fill::lattice_height(Ring5{}, 12, f.count, std::span<const gf::fill::KindShare>(f.kinds));
    f.region = {-6, 6, 0, h};
    const auto bodies = gf::fill::place(Ring5{}, f);
    const gf::boundary::Box box({-6, 6, 0, h + 1});
    RingSim a({}, {}, {}, box, bodies);
    a.keep_contact_records(true);  // contacts() after steps without an observer
    BOOST_TEST(a.circle_key_stride() == 8);
    a.run(15000);
    const std::string path = gtest::temp_path("ring5.ckpt");
    a.save(path);
    a.run(15000);
    RingSim b({}, {}, {}, box, bodies);
    b.keep_contact_records(true);  // the tests read the per-contact forces
    b.load(path);
    b.run(15000);
    std::remove(path.c_str());
    std::size_t same = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        same += a.bodies().x[i] == b.bodies().x[i] && a.bodies().omega[i] == b.bodies().omega[i];
    BOOST_TEST(same == a.size());
    BOOST_TEST(a.contacts().touching_count() > 20u);  // bodies on the base and on each other by then, with contacts carried over
}
