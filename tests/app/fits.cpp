// The fits of `grainflow collect` (apps/fits.hpp) against exact answers:
// noise-free data of each law gives back its parameters; the weighted
// least-squares covariance against its closed form for a straight line; the
// trend test's slope and error against the textbook formulas.
#define BOOST_TEST_MODULE fits
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <vector>

#include "fits.hpp"

namespace fits = app::fits;

BOOST_AUTO_TEST_CASE(power_law_recovers_exponent_and_prefactor) {
    // Q = 3 (W/d)^1.7 exactly: the log-linear fit returns it to round-off
    // (1e-12 relative: five logs and a 2 x 2 solve)
    std::vector<double> w{25, 30, 35, 40, 45}, q, s;
    for (double x : w) {
        q.push_back(3 * std::pow(x, 1.7));
        s.push_back(0.02 * q.back());
    }
    const auto f = fits::power_law(w, q, s);
    BOOST_TEST(f.n.value == 1.7, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(f.C.value == 3.0, boost::test_tools::tolerance(1e-11));
    BOOST_TEST(f.chi2 < 1e-20);  // exact data: no residual
    BOOST_TEST(f.dof == 3);
    // equal relative errors e: sigma_n^2 = e^2 / sum (ln W - mean ln W)^2 (the straight line's slope)
    double m = 0, sxx = 0;
    for (double x : w) m += std::log(x) / 5;
    for (double x : w) sxx += (std::log(x) - m) * (std::log(x) - m);
    BOOST_TEST(f.n.error == 0.02 / std::sqrt(sxx), boost::test_tools::tolerance(1e-10));
}

BOOST_AUTO_TEST_CASE(beverloo_recovers_k) {
    // Q = 2 (W - 1.3)^1.5: Q^(2/3) is linear in W with root k = 1.3
    std::vector<double> w{25, 30, 35, 40, 45}, q, s;
    for (double x : w) {
        q.push_back(2 * std::pow(x - 1.3, 1.5));
        s.push_back(1.0);
    }
    const auto f = fits::beverloo(w, q, s);
    BOOST_TEST(f.k.value == 1.3, boost::test_tools::tolerance(1e-9));
    BOOST_TEST(f.C.value == 2.0, boost::test_tools::tolerance(1e-11));
    BOOST_TEST(f.k.error > 0);
}

BOOST_AUTO_TEST_CASE(linear_decay_recovers_slope_and_its_error) {
    // Q = 80 (1 - 0.65 X): a = 0.65 exactly
    std::vector<double> x{0, 0.25, 0.5, 0.75, 1}, q, s;
    for (double v : x) {
        q.push_back(80 * (1 - 0.65 * v));
        s.push_back(2.0);
    }
    const auto f = fits::linear_decay(x, q, s);
    BOOST_TEST(f.a.value == 0.65, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(f.Q0.value == 80.0, boost::test_tools::tolerance(1e-12));
    // equal errors sigma: var(p1) = sigma^2 / Sxx, var(p0) = sigma^2 (1/n + mean^2/Sxx),
    // cov = -sigma^2 mean / Sxx; a = -p1/p0 propagated to first order
    const double sxx = 0.625, mean = 0.5, sig2 = 4.0, p0 = 80, p1 = -52;
    const double v0 = sig2 * (0.2 + mean * mean / sxx), v1 = sig2 / sxx, c01 = -sig2 * mean / sxx;
    const double da0 = p1 / (p0 * p0), da1 = -1 / p0;
    const double err = std::sqrt(da0 * da0 * v0 + da1 * da1 * v1 + 2 * da0 * da1 * c01);
    BOOST_TEST(f.a.error == err, boost::test_tools::tolerance(1e-10));
}

BOOST_AUTO_TEST_CASE(collapse_recovers_b_and_c) {
    // y = exp(-0.12 (1 + X) L^0.15) on the study's grid of L > 0 and X_db:
    // Gauss-Newton from the linearised start returns (0.12, 0.15) to 1e-8
    std::vector<double> x, l, y, s;
    for (double L : {2.5, 5.0, 10.0, 20.0, 40.0})
        for (double X : {0.0, 0.25, 0.5, 0.75, 1.0}) {
            x.push_back(X);
            l.push_back(L);
            y.push_back(fits::collapse_model(0.12, 0.15, X, L));
            s.push_back(0.01);
        }
    const auto f = fits::collapse(x, l, y, s);
    BOOST_TEST(f.b.value == 0.12, boost::test_tools::tolerance(1e-8));
    BOOST_TEST(f.c.value == 0.15, boost::test_tools::tolerance(1e-8));
    BOOST_TEST(f.dof == 23);
    for (double r : f.residual) BOOST_TEST(std::fabs(r) < 1e-6);
    // a point moved by 5 sigma shows as a residual near 5 (the fit absorbs a
    // little of it: 25 points, 2 parameters)
    y[12] += 0.05;
    const auto g = fits::collapse(x, l, y, s);
    BOOST_TEST(g.residual[12] > 4.0);
    BOOST_TEST(g.residual[12] < 5.0);
}

BOOST_AUTO_TEST_CASE(trend_slope_and_error_match_the_textbook) {
    // rates 10 + 0.5 t + e with known e: slope and its standard error by the
    // formulas of a straight-line fit, residual variance over n - 2
    const std::vector<double> t{1, 2, 3, 4, 5, 6}, e{0.3, -0.2, 0.1, -0.4, 0.25, -0.05};
    std::vector<double> r;
    for (std::size_t i = 0; i < t.size(); ++i) r.push_back(10 + 0.5 * t[i] + e[i]);
    const auto tr = fits::trend(t, r);
    double mt = 3.5, sxx = 17.5, sxy = 0, mr = 0;
    for (double v : r) mr += v / 6;
    for (std::size_t i = 0; i < 6; ++i) sxy += (t[i] - mt) * (r[i] - mr);
    const double slope = sxy / sxx;
    double ss = 0;
    for (std::size_t i = 0; i < 6; ++i) ss += std::pow(r[i] - mr - slope * (t[i] - mt), 2);
    BOOST_TEST(tr.slope == slope, boost::test_tools::tolerance(1e-13));
    BOOST_TEST(tr.slope_error == std::sqrt(ss / 4 / sxx), boost::test_tools::tolerance(1e-12));
    BOOST_TEST(tr.t == slope / std::sqrt(ss / 4 / sxx), boost::test_tools::tolerance(1e-12));
}

BOOST_AUTO_TEST_CASE(bad_points_are_refused) {
    // a point without a positive error cannot be weighted: an exception, not a silent fit
    BOOST_CHECK_THROW(fits::power_law({25, 30, 35}, {1, 2, 3}, {0.1, 0.0, 0.1}), std::invalid_argument);
    BOOST_CHECK_THROW(fits::power_law({25, 30, 35}, {1, -2, 3}, {0.1, 0.1, 0.1}), std::invalid_argument);
    BOOST_CHECK_THROW(fits::collapse({0, 0}, {5, 10}, {0.9, 0.8}, {0.1, 0.1}), std::invalid_argument);
}
