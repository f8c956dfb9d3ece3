// observe::FlowRate on synthetic event streams with a known rate.
#define BOOST_TEST_MODULE flow_rate
#include <cmath>

#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/random.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::observe::fit_flow_rate;

BOOST_AUTO_TEST_CASE(regular_stream_gives_its_rate) {
    // one body of mass pi/2 every 0.01: Q = 157.08; the staircase sampled on
    // 400 points deviates from the line by at most one mass step, which moves
    // the slope by less than 0.2% over a window of 500 steps
    std::vector<std::pair<double, double>> ev;
    const double m = std::numbers::pi / 2;
    for (int k = 1; k <= 1000; ++k) ev.emplace_back(0.01 * k - 0.005, m);
    const auto f = fit_flow_rate(ev, 2.0, 9.0);
    BOOST_TEST(gtest::rel(f.rate, m / 0.01) < 2e-3);
    BOOST_TEST(f.events == 700u);
    BOOST_TEST(f.block_error < 0.01 * f.rate);
}

BOOST_AUTO_TEST_CASE(poisson_stream_error_bar_covers_the_rate) {
    // Poisson events at rate lambda with random masses: the block error must
    // cover the true rate about as often as a standard error should. Over 400
    // streams, |Q - Q_true| < 2 sigma_block should hold in ~90%+ (B = 5 blocks
    // give a t-distribution with 4 dof: P(|t| < 2) = 0.88); require 80%, and
    // the mean of Q within 3 standard errors of the mean of the truth.
    gf::Random rng(2026);
    const double lambda = 40, mean_mass = 1.5, t_end = 20;
    const double q_true = lambda * mean_mass;
    int covered = 0;
    double sum_q = 0, sum_q2 = 0;
    const int trials = 400;
    for (int trial = 0; trial < trials; ++trial) {
        std::vector<std::pair<double, double>> ev;
        double t = 0;
        for (;;) {
            t += -std::log(1 - rng.uniform()) / lambda;
            if (t > t_end) break;
            ev.emplace_back(t, rng.uniform(1.0, 2.0));
        }
        const auto f = fit_flow_rate(ev, 2.0, t_end, 5);
        if (std::fabs(f.rate - q_true) < 2 * f.block_error) ++covered;
        sum_q += f.rate;
        sum_q2 += f.rate * f.rate;
    }
    const double mean = sum_q / trials, sd = std::sqrt(sum_q2 / trials - mean * mean);
    BOOST_TEST_MESSAGE("coverage " << covered << "/" << trials << ", mean Q " << mean << " sd " << sd);
    BOOST_TEST(covered > 0.8 * trials);
    BOOST_TEST(std::fabs(mean - q_true) < 3 * sd / std::sqrt(trials));
}

BOOST_AUTO_TEST_CASE(observer_splits_by_orifice_and_kind_and_skips_the_transient) {
    gf::observe::FlowRate fr;  // default window: skip max(2, 0.2 t_end)
    // orifice 0: discs every 0.1 (Q = 10 x 1.0); orifice 1: dumbbells every 0.2 (Q = 5 x 2.0)
    // both start at t = 0 with a burst of 50 extra bodies at t < 1 (the transient)
    for (int k = 0; k < 50; ++k) fr.on_discharge({0.5, k, 0, 1.0, 0});
    for (int k = 1; k <= 200; ++k) fr.on_discharge({0.1 * k - 0.05, 100 + k, 0, 1.0, 0});
    for (int k = 1; k <= 100; ++k) fr.on_discharge({0.2 * k - 0.1, 400 + k, 1, 2.0, 1});
    const auto w = fr.window(20);
    BOOST_TEST(w.first == 4.0);  // 0.2 x 20 > 2
    BOOST_TEST(w.second == 20.0);
    // 0.5%: the staircase discretisation (see regular_stream_gives_its_rate)
    BOOST_TEST(gtest::rel(fr.orifice(20, 0).rate, 10.0) < 5e-3);
    BOOST_TEST(gtest::rel(fr.orifice(20, 1).rate, 10.0) < 5e-3);
    BOOST_TEST(gtest::rel(fr.kind(20, 0).rate, 10.0) < 5e-3);
    BOOST_TEST(gtest::rel(fr.kind(20, 1).rate, 10.0) < 5e-3);
    BOOST_TEST(gtest::rel(fr.total(20).rate, 20.0) < 5e-3);  // the burst is outside the window
    BOOST_TEST(fr.orifice(20, 2).rate == 0.0);               // an orifice nobody used
}

BOOST_AUTO_TEST_CASE(bad_windows_are_rejected) {
    gtest::expect_error([] { fit_flow_rate({}, 5.0, 5.0); }, {"window", "5"});
    gtest::expect_error([] { fit_flow_rate({}, 0.0, 5.0, 1); }, {"blocks", "1"});
    gtest::expect_error([] { fit_flow_rate({}, std::nan(""), 5.0); }, {"t_begin", "nan"});
}
