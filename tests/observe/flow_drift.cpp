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

namespace {
/// Unit-mass discharges evenly spaced at rate rates[b] in block b of
/// [t0, t1] (a clockwork stream: no noise, the block slopes are the rates to
/// the staircase's discretisation).
std::vector<std::pair<double, double>> clockwork(const std::vector<double>& rates, double t0, double t1) {
    std::vector<std::pair<double, double>> ev;
    const double h = (t1 - t0) / static_cast<double>(rates.size());
    double t = t0;
    for (std::size_t b = 0; b < rates.size(); ++b)
        while ((t += 1.0 / rates[b]) < t0 + h * static_cast<double>(b + 1)) ev.emplace_back(t, 1.0);
    return ev;
}
}  // namespace

BOOST_AUTO_TEST_CASE(the_trend_test_flags_a_rising_flow_the_halves_miss) {
    // The rise an outside reviewer found unflagged: blocks 42, 44, 46, 45, 50
    // over t = 8..25. By hand: slope 1.7 per block, residuals 0, 0.3, 0.6,
    // -2.1, 1.2, s^2 = 6.3/3, standard error sqrt(2.1/10) = 0.458, t = 3.71,
    // beyond the 5 % point of t with 3 degrees of freedom, 3.182. The clockwork
    // stream's block slopes differ from the rates by the staircase (80 samples
    // of M(t) a block, events 1/42 apart: under 1 %), which moves t by a few
    // per cent: 10 % tolerance
    const auto f = gf::observe::fit_flow_rate(clockwork({42, 44, 46, 45, 50}, 8, 25), 8, 25);
    BOOST_TEST(f.trend);
    BOOST_TEST(f.trend_t_critical == 3.182);
    BOOST_TEST(f.trend_t == 3.71, boost::test_tools::tolerance(0.10));
    BOOST_TEST(f.trend_slope == 1.7 / 3.4, boost::test_tools::tolerance(0.05));  // per time unit: blocks 3.4 long
    // a flat clockwork stream has no trend
    const auto g = gf::observe::fit_flow_rate(clockwork({45, 45, 45, 45, 45}, 8, 25), 8, 25);
    BOOST_TEST(!g.trend);
}

BOOST_AUTO_TEST_CASE(the_trend_test_s_false_flag_rate_is_its_level) {
    // 1000 steady Poisson runs at Q = 60 over t = 5..25, B = 5: the block
    // slopes are independent and near normal (about 240 events each), so
    // the trend's t is Student's with 3 degrees of freedom and its 5 % point
    // flags 5 % of them; from 1000 runs that estimate has a standard
    // deviation of 0.7 %. Bounds [2.5 %, 8 %]: a threshold of the normal's
    // 1.96 (flags 15 %) or of a t with 1 degree of freedom (12.7: flags 0.5 %) fail.
    int flags = 0;
    for (std::uint64_t seed = 1; seed <= 1000; ++seed)
        flags += gf::observe::fit_flow_rate(poisson(60, 0, 25, 5000 + seed), 5, 25).trend;
    BOOST_TEST_MESSAGE("trend false flags " << flags << "/1000");
    BOOST_TEST(flags >= 25);
    BOOST_TEST(flags <= 80);
    // and a creep from 40 to 80 over the window (slope 2 against a block
    // slope error of about sqrt(1.2 x 60 / 4) = 4.2 and 4-unit blocks: t about
    // 6) is flagged in most runs: measured 195 of 200; bound 0.6
    int ramp = 0;
    for (std::uint64_t seed = 1; seed <= 200; ++seed)
        ramp += gf::observe::fit_flow_rate(poisson(30, 2.0, 25, 9000 + seed), 5, 25).trend;
    BOOST_TEST_MESSAGE("ramp flagged by the trend " << ramp << "/200");
    BOOST_TEST(ramp >= 120);
}
