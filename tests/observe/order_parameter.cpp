// observe::OrderParameter: S = 2 <cos^2 theta> - 1 of dumbbells against the
// flow director and a fixed axis, for aligned, perpendicular and random
// orientations; kinds selected by parameter; bad input.
// Part of test_regions (the module is defined in region_stats.cpp); its own suite.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/observe/order_parameter.hpp>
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

gf::SimulationDef no_gravity() {
    gf::SimulationDef def;
    def.gravity = 0;
    def.impact_speed = 2;
    return def;
}

obs::Region whole(std::string name = "all") {
    obs::Region r;
    r.name = std::move(name);
    r.x0 = 0;
    r.x1 = 60;
    r.y0 = 0;
    r.y1 = 60;
    return r;
}

/// n x n bodies on a square grid of spacing 2.5 (dumbbells: bounding radius 1,
/// so apart), all moving at (vx, vy), body k at angle theta(k) and of kind kind(k).
template <class Theta, class Kind>
std::vector<BodyInit> grid(int n, double vx, double vy, Theta theta, Kind kind) {
    std::vector<BodyInit> b;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const int k = j * n + i;
            b.push_back({kind(k), 5.0 + 2.5 * i, 5.0 + 2.5 * j, theta(k), vx, vy, 0.0});
        }
    return b;
}

template <class Shape>
using Sim = gf::Simulation<Shape, Law, Box>;

}  // namespace

BOOST_AUTO_TEST_SUITE(order_parameter)

BOOST_AUTO_TEST_CASE(aligned_perpendicular_and_nematic) {
    gtest::QuietWarnings quiet;
    const double vx = 0.6, vy = -0.8, flow = std::atan2(vy, vx);
    auto dumbbells = [](int) { return BodyKind::dumbbell; };
    // along the flow, half of them head to tail (theta + pi: the same axis)
    Sim<gf::shape::Dumbbell> along(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}),
                                   grid(6, vx, vy, [&](int k) { return flow + (k % 2) * pi; }, dumbbells));
    // across it (theta + pi/2 and theta - pi/2)
    Sim<gf::shape::Dumbbell> across(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}),
                                    grid(6, vx, vy, [&](int k) { return flow + (k % 2 ? 0.5 : -0.5) * pi; }, dumbbells));
    obs::OrderParameter a({.regions = {whole()}, .sample_every = 1});
    obs::OrderParameter c({.regions = {whole()}, .sample_every = 1});
    a.sample(along);
    c.sample(across);
    // 1e-14: cos^2 of angles known to rounding; a director from the wrong
    // velocity component, or cos theta in place of cos^2, is O(1) off
    BOOST_TEST(a.result(0).order.value == 1.0, boost::test_tools::tolerance(1e-14));
    BOOST_TEST(c.result(0).order.value == -1.0, boost::test_tools::tolerance(1e-14));
    BOOST_TEST(a.result(0).mean_cos2 == 1.0, boost::test_tools::tolerance(1e-14));
    BOOST_TEST(a.result(0).body_samples == 36.0);
    BOOST_TEST(a.result(0).flow_angle == flow, boost::test_tools::tolerance(1e-14));

    // against a fixed axis: the bodies along the flow are at 0 from the flow
    // direction, so against the axis at angle `flow + pi/2` they are across
    obs::OrderParameter f({.regions = {whole()}, .sample_every = 1, .director = obs::Director::fixed,
                           .axis_angle = flow + 0.5 * pi});
    f.sample(along);
    BOOST_TEST(f.result(0).order.value == -1.0, boost::test_tools::tolerance(1e-14));
    // and against the horizontal: 2 cos^2(flow) - 1 = cos(2 flow) = 0.36 - 0.64
    obs::OrderParameter h({.regions = {whole()}, .sample_every = 1, .director = obs::Director::fixed});
    h.sample(along);
    BOOST_TEST(h.result(0).order.value == std::cos(2 * flow), boost::test_tools::tolerance(1e-13));
}

BOOST_AUTO_TEST_CASE(random_orientations_are_isotropic_within_statistical_bounds) {
    gtest::QuietWarnings quiet;
    // N = 400 independent uniform angles: cos 2 theta has mean 0 and standard
    // deviation 1/sqrt(2), so S has standard deviation 1/sqrt(2N) = 0.035; the
    // bound 4/sqrt(2N) = 0.141 fails by chance with probability 6e-5 (and the
    // seed is fixed). A director along a random body, or S without the -1, fails it.
    const int n = 20;
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<double> u(-pi, pi);
    std::vector<double> angles(static_cast<std::size_t>(n * n));
    for (double& a : angles) a = u(rng);
    Sim<gf::shape::Dumbbell> sim(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}),
                                 grid(n, 0.0, -1.0, [&](int k) { return angles[static_cast<std::size_t>(k)]; },
                                      [](int) { return BodyKind::dumbbell; }));
    obs::OrderParameter op({.regions = {whole()}, .sample_every = 1});
    op.sample(sim);
    const double S = op.result(0).order.value, bound = 4 / std::sqrt(2.0 * n * n);
    BOOST_TEST_MESSAGE("random orientations: S = " << S << ", bound " << bound);
    BOOST_TEST(std::fabs(S) < bound);
}

BOOST_AUTO_TEST_CASE(kinds_select_the_bodies_and_the_flow_director_uses_all) {
    gtest::QuietWarnings quiet;
    // a mixture: dumbbells along the flow, discs "across" it (a disc's theta
    // is only its rotation). By default (dumbbells) S = 1; asked for discs, -1.
    const double flow = 0.5 * pi;  // moving up
    Sim<gf::shape::Mixture> sim(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}),
                                grid(
                                    6, 0.0, 1.0, [&](int k) { return k % 2 ? flow : 0.0; },
                                    [](int k) { return k % 2 ? BodyKind::dumbbell : BodyKind::disc; }));
    obs::OrderParameter d({.regions = {whole()}, .sample_every = 1});
    obs::OrderParameter discs({.regions = {whole()}, .sample_every = 1, .kinds = {static_cast<int>(BodyKind::disc)}});
    d.sample(sim);
    discs.sample(sim);
    BOOST_TEST(d.result(0).order.value == 1.0, boost::test_tools::tolerance(1e-14));  // discs left out: else 0
    BOOST_TEST(d.result(0).body_samples == 18.0);
    BOOST_TEST(discs.result(0).order.value == -1.0, boost::test_tools::tolerance(1e-14));
    // kinds beyond 0 and 1 are allowed (none present: no sample used)
    obs::OrderParameter other({.regions = {whole()}, .sample_every = 1, .kinds = {5, 7}});
    other.sample(sim);
    BOOST_TEST(other.result(0).used_samples == 0);
    BOOST_TEST(other.result(0).order.value == 0.0);

    // at rest there is no flow direction: the sample is skipped and counted
    Sim<gf::shape::Mixture> still(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}),
                                  grid(
                                      4, 0.0, 0.0, [](int) { return 0.0; }, [](int) { return BodyKind::dumbbell; }));
    obs::OrderParameter s({.regions = {whole()}, .sample_every = 1});
    s.sample(still);
    BOOST_TEST(s.result(0).skipped_samples == 1);
    BOOST_TEST(s.result(0).used_samples == 0);

    // pooled over samples, with the JSON read back
    obs::OrderParameter two({.regions = {whole("a"), whole("b")}, .sample_every = 1});
    two.sample(sim);
    two.sample(still);
    const nlohmann::json j = nlohmann::json::parse(two.json().dump());
    BOOST_TEST(j["regions"][1]["name"].get<std::string>() == "b");
    BOOST_TEST(j["regions"][0]["order_parameter"]["value"].get<double>() == two.result(0).order.value);
    BOOST_TEST(j["regions"][0]["used_samples"].get<std::int64_t>() == 1);
    BOOST_TEST(j["regions"][0]["skipped_samples"].get<std::int64_t>() == 1);
    BOOST_TEST(j["director"].get<std::string>() == "flow");
}

BOOST_AUTO_TEST_CASE(per_sample_and_time_averaged_directors) {
    gtest::QuietWarnings quiet;
    // dumbbells at 0.3 rad; one sample moving along +x, the next along +y at
    // half the speed. Per-sample director (flow): S = cos 0.6 then
    // cos(0.6 - pi) = -cos 0.6, mean 0, per-sample spread cos 0.6 (error
    // sqrt(2) cos 0.6 / sqrt(2)). Time-averaged (mean_flow): the pooled mean
    // velocity is (1, 0.5)/2, psi = atan(1/2), S = cos 2(0.3 - psi) in both
    // samples (error 0). A sign slip in the sin 2theta term gives cos 2(0.3 + psi).
    auto dumbbells = [](int) { return BodyKind::dumbbell; };
    auto tilted = [](int) { return 0.3; };
    Sim<gf::shape::Dumbbell> sx(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}), grid(5, 1.0, 0.0, tilted, dumbbells));
    Sim<gf::shape::Dumbbell> sy(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}), grid(5, 0.0, 0.5, tilted, dumbbells));
    obs::OrderParameter flow({.regions = {whole()}, .sample_every = 1});
    obs::OrderParameter mean({.regions = {whole()}, .sample_every = 1, .director = obs::Director::mean_flow});
    for (auto* o : {&flow, &mean}) {
        o->sample(sx);
        o->sample(sy);
    }
    const double psi = std::atan(0.5);
    // 1e-14 (absolute for the zero): rounding of 25-term sums of O(1) values
    BOOST_TEST(std::fabs(flow.result(0).order.value) < 1e-14);
    BOOST_TEST(flow.result(0).order.error == std::cos(0.6), boost::test_tools::tolerance(1e-13));
    BOOST_TEST(mean.result(0).order.value == std::cos(2 * (0.3 - psi)), boost::test_tools::tolerance(1e-13));
    BOOST_TEST(mean.result(0).order.error < 1e-7);  // sqrt of a rounding-level variance
    BOOST_TEST(mean.result(0).flow_angle == psi, boost::test_tools::tolerance(1e-14));
    BOOST_TEST(mean.result(0).has_director);
    // a run at rest has no mean flow: no director, S reported as 0
    Sim<gf::shape::Dumbbell> rest(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}), grid(3, 0.0, 0.0, tilted, dumbbells));
    obs::OrderParameter none({.regions = {whole()}, .sample_every = 1, .director = obs::Director::mean_flow});
    none.sample(rest);
    BOOST_TEST(!none.result(0).has_director);
    BOOST_TEST(none.result(0).order.value == 0.0);
}

BOOST_AUTO_TEST_CASE(nematic_director_is_the_order_tensors_axis) {
    gtest::QuietWarnings quiet;
    // at rest (no flow needed): 3/4 of the axes at 0.7 rad (a third of those
    // turned by pi, the same axis), 1/4 across: Q's axis is 0.7, S = 3/4 - 1/4 = 1/2.
    // 1e-13: sums of 36 unit vectors; a director from the flow would be undefined
    // here, and S = <cos^2> (no -1) would give 3/4
    Sim<gf::shape::Dumbbell> sim(no_gravity(), {}, Law{}, Box({0, 60, 0, 60}),
                                 grid(
                                     6, 0.0, 0.0, [](int k) { return 0.7 + (k % 4 == 3 ? 0.5 * pi : (k % 4) * pi); },
                                     [](int) { return BodyKind::dumbbell; }));
    obs::OrderParameter q({.regions = {whole()}, .sample_every = 1, .director = obs::Director::nematic});
    q.sample(sim);
    BOOST_TEST(q.result(0).order.value == 0.5, boost::test_tools::tolerance(1e-13));
    BOOST_TEST(q.result(0).flow_angle == 0.7, boost::test_tools::tolerance(1e-13));
}

BOOST_AUTO_TEST_CASE(bad_input_is_rejected_at_construction) {
    auto make = [](obs::OrderParameterDef def) { return [def] { obs::OrderParameter o(def); }; };
    gtest::expect_error(make({}), {"OrderParameter", "at least one region"});
    gtest::expect_error(make({.regions = {whole(), whole()}}), {"duplicate region name 'all'"});
    gtest::expect_error(make({.regions = {whole()}, .sample_every = 0}), {"OrderParameter sample_every", "got 0"});
    gtest::expect_error(make({.regions = {whole()}, .kinds = {}}), {"kinds", "at least one"});
    gtest::expect_error(make({.regions = {whole()}, .kinds = {1, 300}}), {"kind", "[0, 8)", "300"});
    gtest::expect_error(make({.regions = {whole()}, .kinds = {8}}), {"OrderParameter kind must be in [0, 8), got 8"});
    gtest::expect_error(make({.regions = {whole()}, .axis_angle = std::nan("")}), {"axis_angle", "nan"});
    gtest::expect_error(make({.regions = {whole()}, .min_flow_speed = -1}), {"min_flow_speed", "-1"});
    obs::Region bad = whole("x");
    bad.x1 = -1;
    gtest::expect_error(make({.regions = {bad}}), {"'x'", "x1 (-1)"});
}

BOOST_AUTO_TEST_SUITE_END()
