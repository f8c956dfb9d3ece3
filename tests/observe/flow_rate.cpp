// observe::FlowRate on synthetic event streams with a known rate.
#define BOOST_TEST_MODULE flow_rate
#include <array>
#include <cmath>
#include <cstdint>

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
    // Poisson events at rate lambda = 40 with masses uniform in [1, 2], fitted
    // over [2, 20] in B = 5 blocks: the block error must cover the true rate as
    // often as a standard error of its kind should, no more and no less.
    //   The expected spread. The least-squares slope of a cumulative curve is
    // int W(s) dM(s) with the weight W(s) = 6 s (T - s) / T^3 over a window T,
    // so var(Q) = lambda E[m^2] int W^2 ds = 1.2 lambda E[m^2] / T (the formula
    // tests/observe/flow_drift.cpp uses), E[m^2] = 7/3 here: var(Q) = 6.22. The
    // mean of B block slopes has the same variance (each block's is B times
    // larger), and the B disjoint blocks' slopes are independent, so the block
    // error squared, var(block slopes) / B, estimates var(Q) without bias, and
    // (Q - Q_true) / block error is close to Student's t with B - 1 = 4 degrees
    // of freedom: P(|t| < 2) = 0.884 (measured 0.888 over 10^5 streams).
    //   Bounds. The coverage over n = 1000 streams has the binomial standard
    // deviation sqrt(0.884 x 0.116 / 1000) = 0.0101: asserted within 4 of them
    // of 0.884, [0.843, 0.925] (a false failure about once in 1.6e4 seeds).
    // Block errors 1.5, 2 or 3 times too large cover 0.963, 0.986 and 0.998
    // (P(|t_4| < 3, 4, 6)): all beyond the upper bound; half as large, 0.63.
    // var(Q) over the streams against 1.2 lambda E[m^2] / T: the sample
    // variance of 1000 has the relative standard deviation sqrt(2/999) = 4.5 %,
    // bound 20 % (4.5 of them); the mean of block error^2 (4 block_error^2 /
    // var(Q) is chi^2 with 4 degrees of freedom, relative spread sqrt(1/2)
    // each, 2.2 % for the mean of 1000) against the same, bound 10 % (4.5 of
    // them). An error twice too large is 4 times that mean.
    gf::Random rng(2026);
    const double lambda = 40, mean_mass = 1.5, mean_mass2 = 7.0 / 3.0, t_begin = 2, t_end = 20;
    const double q_true = lambda * mean_mass;
    const double var_q = 1.2 * lambda * mean_mass2 / (t_end - t_begin);
    int covered = 0;
    double sum_q = 0, sum_q2 = 0, sum_e2 = 0;
    const int trials = 1000;
    for (int trial = 0; trial < trials; ++trial) {
        std::vector<std::pair<double, double>> ev;
        double t = 0;
        for (;;) {
            t += -std::log(1 - rng.uniform()) / lambda;
            if (t > t_end) break;
            ev.emplace_back(t, rng.uniform(1.0, 2.0));
        }
        const auto f = fit_flow_rate(ev, t_begin, t_end, 5);
        if (std::fabs(f.rate - q_true) < 2 * f.block_error) ++covered;
        sum_q += f.rate;
        sum_q2 += f.rate * f.rate;
        sum_e2 += f.block_error * f.block_error;
    }
    const double mean = sum_q / trials, var = (sum_q2 - trials * mean * mean) / (trials - 1);
    const double coverage = static_cast<double>(covered) / trials, mean_e2 = sum_e2 / trials;
    const double p = 0.884, spread = std::sqrt(p * (1 - p) / trials);
    BOOST_TEST_MESSAGE("coverage " << covered << "/" << trials << " (expected " << p << " +- " << spread
                                   << "), mean Q " << mean << ", var(Q) " << var << " and mean block error^2 "
                                   << mean_e2 << " (expected " << var_q << ")");
    BOOST_TEST(coverage > p - 4 * spread);
    BOOST_TEST(coverage < p + 4 * spread);
    BOOST_TEST(var / var_q == 1.0, boost::test_tools::tolerance(0.2));
    BOOST_TEST(mean_e2 / var_q == 1.0, boost::test_tools::tolerance(0.1));
    BOOST_TEST(std::fabs(mean - q_true) < 4 * std::sqrt(var_q / trials));  // 4 standard errors of the mean
}

BOOST_AUTO_TEST_CASE(observer_splits_by_orifice_and_kind_and_skips_the_transient) {
    gf::observe::FlowRate fr;  // default window: skip max(2, 0.2 t_end)
    // Four regular streams, one per (orifice, kind), each with its own rate, so
    // that every filter gives a different answer:
    //   orifice 0, discs      mass 1 every 0.05   Q = 20
    //   orifice 0, dumbbells  mass 2 every 0.125  Q = 16
    //   orifice 1, discs      mass 1 every 0.1    Q = 10
    //   orifice 1, dumbbells  mass 2 every 0.4    Q = 5
    // orifice 0: 36, orifice 1: 15, discs: 30, dumbbells: 21, total 51; no two
    // of these or of the single streams are within 10 % of each other.
    // Bug it catches: a filter on the wrong field (orifice for kind, or the
    // reverse), one index for another, counts instead of masses (orifice 0 would
    // give 20 + 8 = 28), a filter that keeps only one kind of an orifice, the
    // transient burst inside the window.
    struct Stream {
        int orifice;
        std::int8_t kind;
        double mass, period;
    };
    const std::array<Stream, 4> streams{{{0, 0, 1.0, 0.05}, {0, 1, 2.0, 0.125}, {1, 0, 1.0, 0.1}, {1, 1, 2.0, 0.4}}};
    std::int64_t body = 0;
    // a burst of 50 extra discs through orifice 0 at t = 0.5 < 4 (the transient)
    for (int k = 0; k < 50; ++k) fr.on_discharge({0.5, body++, 0, 1.0, 0});
    for (const Stream& s : streams)
        for (double t = 0.5 * s.period; t < 20; t += s.period) fr.on_discharge({t, body++, s.kind, s.mass, s.orifice});
    const auto w = fr.window(20);
    BOOST_TEST(w.first == 4.0);  // 0.2 x 20 > 2
    BOOST_TEST(w.second == 20.0);
    // 2e-3: the staircase discretisation of M(t) (see regular_stream_gives_its_rate;
    // measured here at most 5.1e-4, orifice 1 with its stream of one body every
    // 0.4; a margin of 4). Every swap above moves Q by 10 % or more: 50 times this.
    const auto check = [&](const gf::observe::FlowFit& f, double q, const char* what) {
        BOOST_TEST_MESSAGE(what << ": Q = " << f.rate << " (exact " << q << ", rel. error " << gtest::rel(f.rate, q)
                                << ")");
        BOOST_TEST(gtest::rel(f.rate, q) < 2e-3, what << ": " << f.rate << " instead of " << q);
    };
    check(fr.orifice(20, 0), 36.0, "orifice 0");
    check(fr.orifice(20, 1), 15.0, "orifice 1");
    check(fr.kind(20, 0), 30.0, "discs");
    check(fr.kind(20, 1), 21.0, "dumbbells");
    check(fr.total(20), 51.0, "total");  // the burst is outside the window
    BOOST_TEST(fr.orifice(20, 2).rate == 0.0);  // an orifice nobody used
}

BOOST_AUTO_TEST_CASE(bad_windows_are_rejected) {
    gtest::expect_error([] { fit_flow_rate({}, 5.0, 5.0); }, {"window", "5"});
    gtest::expect_error([] { fit_flow_rate({}, 0.0, 5.0, 1); }, {"blocks", "1"});
    gtest::expect_error([] { fit_flow_rate({}, std::nan(""), 5.0); }, {"t_begin", "nan"});
}
