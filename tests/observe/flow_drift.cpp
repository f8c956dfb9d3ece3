// FlowRate's steady-state check: each half of the fit window fitted apart, a
// drift flagged when the half slopes differ beyond drift_sigmas combined block
// errors. Tested on synthetic Poisson discharges whose true rates are known: a
// steady stream must be flagged rarely (the test of the errors' calibration),
// a ramp must be flagged nearly always, and the half slopes must be the true
// mean rates of the halves.
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <vector>

#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/random.hpp>

#include "support.hpp"

namespace gf = grainflow;
namespace {
/// Poisson discharges of unit mass on [0, t_end] with rate q0 + slope t
/// (thinning of a homogeneous stream of rate q_max).
std::vector<std::pair<double, double>> poisson(double q0, double slope, double t_end, std::uint64_t seed) {
    gf::Random rng(seed);
    const double q_max = std::max(q0, q0 + slope * t_end);
    std::vector<std::pair<double, double>> ev;
    for (double t = 0;;) {
        t += -std::log(1 - rng.uniform()) / q_max;
        if (t > t_end) break;
        if (rng.uniform() * q_max < q0 + slope * t) ev.emplace_back(t, 1.0);
    }
    return ev;
}
}  // namespace

BOOST_AUTO_TEST_CASE(a_steady_discharge_is_rarely_flagged_a_ramp_nearly_always) {
    // 400 steady runs at Q = 60 over t = 5..25 (the examples' window), B = 5.
    // With a 2-sigma threshold on the difference of two 5-block estimates the
    // false-flag rate is that of a t statistic with about 8 degrees of
    // freedom, P(|t| > 2) = 0.08; the estimate from 400 runs has a standard
    // deviation of 0.014. Bounds [0.02, 0.16]: a threshold that ignores the
    // errors (flags everything) or errors 3x too large (flags nothing) fail.
    int steady_flags = 0, ramp_flags = 0;
    double worst_half = 0;
    for (std::uint64_t seed = 1; seed <= 400; ++seed) {
        const auto f = gf::observe::fit_flow_rate(poisson(60, 0, 25, seed), 5, 25);
        steady_flags += f.drift;
        BOOST_TEST(f.drift == (std::fabs(f.drift_significance()) > 2));
    }
    // A creep from 40 to 80 over the window: the halves' true mean rates are 50
    // and 70. The slope of a cumulative Poisson count fitted over T has the
    // variance (6/5) Q / T: sigma = 2.4 and 2.9 for the halves, a difference of
    // 20 against a combined 3.8, 5 sigma. (A creep of 10 is 2.6 sigma: flagged
    // 70 % of the time, measured.)
    for (std::uint64_t seed = 1; seed <= 200; ++seed) {
        const auto f = gf::observe::fit_flow_rate(poisson(30, 2.0, 25, 1000 + seed), 5, 25);
        ramp_flags += f.drift;
        // the half slopes are the mean rates of the halves, 30 + 2 * 10 = 50 and 70,
        // to 5 sigma of the larger half error (2.9): 15
        worst_half = std::max({worst_half, std::fabs(f.first_half_rate - 50), std::fabs(f.second_half_rate - 70)});
        BOOST_TEST(f.second_half_rate > f.first_half_rate);
    }
    BOOST_TEST_MESSAGE("steady flagged " << steady_flags << "/400, ramp flagged " << ramp_flags << "/200");
    BOOST_TEST(steady_flags >= 8);
    BOOST_TEST(steady_flags <= 64);
    BOOST_TEST(ramp_flags >= 180);  // >= 90 %
    BOOST_TEST(worst_half < 15.0);
}

BOOST_AUTO_TEST_CASE(the_threshold_is_the_one_asked_for_and_bad_arguments_are_named) {
    const auto ev = poisson(60, 0.6, 25, 7);
    const auto a = gf::observe::fit_flow_rate(ev, 5, 25, 5, 400, 2.0);
    const auto b = gf::observe::fit_flow_rate(ev, 5, 25, 5, 400, 1e-6);
    // the same halves, only the flag's threshold differs
    BOOST_TEST(a.first_half_rate == b.first_half_rate);
    BOOST_TEST(a.second_half_error == b.second_half_error);
    BOOST_TEST(b.drift == (a.second_half_rate != a.first_half_rate));
    BOOST_TEST(b.drift_sigmas == 1e-6);
    gtest::expect_error([&] { gf::observe::fit_flow_rate(ev, 5, 25, 5, 400, 0.0); }, {"drift_sigmas", "0"});
    gtest::expect_error([&] { gf::observe::fit_flow_rate(ev, 5, 25, 5, 30); }, {"samples (30)", ">= 8 x blocks"});
    auto bad = ev;
    bad[3].first = std::nan("");
    gtest::expect_error([&] { gf::observe::fit_flow_rate(bad, 5, 25); }, {"flow-rate event 3 time", "nan"});
    gtest::expect_error([] { gf::observe::FlowRate(gf::observe::FlowRateDef{.drift_sigmas = -1}); },
                        {"drift_sigmas", "-1"});
}
