#pragma once
// Weighted least squares for `grainflow collect` (docs/reproduction.md, "The
// fits"): the study's three laws fitted to flow rates with errors.
//
//   linear_wls     y = X beta (two parameters) with weights 1/sigma^2: beta, its covariance
//                  (X^T W X)^-1, chi^2 and its degrees of freedom
//   power_law      Q = C x^n: ln Q = ln C + n ln x, sigma_lnQ = sigma_Q / Q
//   beverloo       Q = C (x - k)^(3/2): Q^(2/3) = a x + b, k = -b/a, C = a^(3/2)
//   linear_decay   Q = Q0 (1 - a X): Q = p0 + p1 X, a = -p1/p0
//   collapse       y = exp(-b (1 + X) L^c), Gauss-Newton with step halving on
//                  (b, c) from the linearised fit ln(-ln y) - ln(1 + X) = ln b + c ln L
// Errors of derived parameters by first-order propagation through the
// covariance. Every fit reports chi^2/dof; the errors are the covariance's
// (not scaled by chi^2/dof, which is reported beside them).
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace app::fits {

struct Linear {
    Eigen::Vector2d beta;
    Eigen::Matrix2d cov;
    double chi2 = 0;
    int dof = 0;
    double chi2_per_dof() const { return dof > 0 ? chi2 / dof : std::numeric_limits<double>::quiet_NaN(); }
};

/// Weighted least squares of y = X beta with two parameters (rows of X: the
/// two regressors of a point); sigma > 0 for every row. The normal equations
/// are summed point by point (2 x 2: no general matrix product).
inline Linear linear_wls(const Eigen::MatrixX2d& design, const Eigen::VectorXd& y, const Eigen::VectorXd& sigma) {
    if (design.rows() != y.size() || y.size() != sigma.size()) throw std::invalid_argument("linear_wls: sizes differ");
    if (design.rows() < 2) throw std::invalid_argument("linear_wls: fewer points than parameters");
    Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
    Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
    for (Eigen::Index i = 0; i < design.rows(); ++i) {
        if (!(sigma[i] > 0) || !std::isfinite(sigma[i]) || !std::isfinite(y[i]))
            throw std::invalid_argument("linear_wls: a point without a positive finite error");
        const double w = 1.0 / (sigma[i] * sigma[i]);
        const Eigen::Vector2d x = design.row(i).transpose();
        A += w * x * x.transpose();
        rhs += w * y[i] * x;
    }
    Linear f;
    f.cov = A.inverse();
    f.beta = f.cov * rhs;
    for (Eigen::Index i = 0; i < design.rows(); ++i) {
        const double r = (y[i] - design.row(i).dot(f.beta)) / sigma[i];
        f.chi2 += r * r;
    }
    f.dof = static_cast<int>(design.rows() - 2);
    return f;
}

/// A fitted parameter.
struct Param {
    double value = std::numeric_limits<double>::quiet_NaN();
    double error = std::numeric_limits<double>::quiet_NaN();
};

/// Q = C x^n.
struct PowerLaw {
    Param C, n;
    double chi2 = 0;
    int dof = 0;
    int points = 0;
};

inline PowerLaw power_law(const std::vector<double>& x, const std::vector<double>& q, const std::vector<double>& sq) {
    const auto m = static_cast<Eigen::Index>(x.size());
    Eigen::MatrixX2d design(m, 2);
    Eigen::VectorXd y(m), s(m);
    for (Eigen::Index i = 0; i < m; ++i) {
        if (!(x[i] > 0) || !(q[i] > 0)) throw std::invalid_argument("power_law: x and Q must be positive");
        design(i, 0) = 1;
        design(i, 1) = std::log(x[i]);
        y[i] = std::log(q[i]);
        s[i] = sq[i] / q[i];
    }
    const Linear f = linear_wls(design, y, s);
    PowerLaw p;
    p.C = {std::exp(f.beta[0]), std::exp(f.beta[0]) * std::sqrt(f.cov(0, 0))};
    p.n = {f.beta[1], std::sqrt(f.cov(1, 1))};
    p.chi2 = f.chi2;
    p.dof = f.dof;
    p.points = static_cast<int>(m);
    return p;
}

/// Q = C (x - k)^(3/2).
struct Beverloo {
    Param C, k;
    double chi2 = 0;
    int dof = 0;
    int points = 0;
};

inline Beverloo beverloo(const std::vector<double>& x, const std::vector<double>& q, const std::vector<double>& sq) {
    const auto m = static_cast<Eigen::Index>(x.size());
    Eigen::MatrixX2d design(m, 2);
    Eigen::VectorXd y(m), s(m);
    for (Eigen::Index i = 0; i < m; ++i) {
        if (!(q[i] > 0)) throw std::invalid_argument("beverloo: Q must be positive");
        design(i, 0) = x[i];
        design(i, 1) = 1;
        y[i] = std::pow(q[i], 2.0 / 3.0);
        s[i] = (2.0 / 3.0) * std::pow(q[i], -1.0 / 3.0) * sq[i];
    }
    const Linear f = linear_wls(design, y, s);
    const double a = f.beta[0], b = f.beta[1];
    Beverloo r;
    // k = -b/a: dk/da = b/a^2, dk/db = -1/a
    const Eigen::Vector2d jk(b / (a * a), -1.0 / a);
    r.k = {-b / a, std::sqrt(jk.dot(f.cov * jk))};
    // C = a^(3/2): dC/da = 1.5 a^(1/2)
    r.C = {std::pow(a, 1.5), 1.5 * std::sqrt(a) * std::sqrt(f.cov(0, 0))};
    r.chi2 = f.chi2;
    r.dof = f.dof;
    r.points = static_cast<int>(m);
    return r;
}

/// Q = Q0 (1 - a X).
struct LinearDecay {
    Param Q0, a;
    double chi2 = 0;
    int dof = 0;
    int points = 0;
};

inline LinearDecay linear_decay(const std::vector<double>& xdb, const std::vector<double>& q, const std::vector<double>& sq) {
    const auto m = static_cast<Eigen::Index>(xdb.size());
    Eigen::MatrixX2d design(m, 2);
    Eigen::VectorXd y(m), s(m);
    for (Eigen::Index i = 0; i < m; ++i) {
        design(i, 0) = 1;
        design(i, 1) = xdb[i];
        y[i] = q[i];
        s[i] = sq[i];
    }
    const Linear f = linear_wls(design, y, s);
    const double p0 = f.beta[0], p1 = f.beta[1];
    LinearDecay r;
    r.Q0 = {p0, std::sqrt(f.cov(0, 0))};
    // a = -p1/p0: da/dp0 = p1/p0^2, da/dp1 = -1/p0
    const Eigen::Vector2d ja(p1 / (p0 * p0), -1.0 / p0);
    r.a = {-p1 / p0, std::sqrt(ja.dot(f.cov * ja))};
    r.chi2 = f.chi2;
    r.dof = f.dof;
    r.points = static_cast<int>(m);
    return r;
}

/// y = exp(-b (1 + X) L^c) over points with L > 0.
struct Collapse {
    Param b, c;
    double chi2 = 0;
    int dof = 0;
    int points = 0;
    int iterations = 0;
    std::vector<double> model;     ///< the fitted y at each point
    std::vector<double> residual;  ///< (y - model) / sigma at each point
};

inline double collapse_model(double b, double c, double xdb, double l) { return std::exp(-b * (1 + xdb) * std::pow(l, c)); }

inline Collapse collapse(const std::vector<double>& xdb, const std::vector<double>& l, const std::vector<double>& y,
                         const std::vector<double>& sy) {
    const std::size_t m = y.size();
    if (m < 3) throw std::invalid_argument("collapse: fewer than 3 points with L > 0");
    for (std::size_t i = 0; i < m; ++i)
        if (!(l[i] > 0) || !(sy[i] > 0)) throw std::invalid_argument("collapse: L and the errors must be positive");
    // start: the linearised fit over the points with 0 < y < 1, else the study's (0.1, 0.1)
    double b = 0.1, c = 0.1;
    {
        std::vector<Eigen::Index> use;
        for (std::size_t i = 0; i < m; ++i)
            if (y[i] > 0 && y[i] < 1) use.push_back(static_cast<Eigen::Index>(i));
        if (use.size() >= 3) {
            const auto n = static_cast<Eigen::Index>(use.size());
            Eigen::MatrixX2d design(n, 2);
            Eigen::VectorXd z(n), s(n);
            for (Eigen::Index k = 0; k < n; ++k) {
                const auto i = static_cast<std::size_t>(use[static_cast<std::size_t>(k)]);
                design(k, 0) = 1;
                design(k, 1) = std::log(l[i]);
                z[k] = std::log(-std::log(y[i])) - std::log(1 + xdb[i]);
                s[k] = sy[i] / (y[i] * std::fabs(std::log(y[i])));  // d ln(-ln y) / dy = 1 / (y ln y)
            }
            const Linear f = linear_wls(design, z, s);
            if (std::isfinite(f.beta[0]) && std::isfinite(f.beta[1])) {
                b = std::exp(f.beta[0]);
                c = f.beta[1];
            }
        }
    }
    auto chi2_of = [&](double bb, double cc) {
        double s = 0;
        for (std::size_t i = 0; i < m; ++i) {
            const double r = (y[i] - collapse_model(bb, cc, xdb[i], l[i])) / sy[i];
            s += r * r;
        }
        return s;
    };
    Collapse out;
    Eigen::Matrix2d JtJ = Eigen::Matrix2d::Zero();
    double chi2 = chi2_of(b, c);
    for (int it = 0; it < 200; ++it) {
        JtJ.setZero();
        Eigen::Vector2d Jtr = Eigen::Vector2d::Zero();
        for (std::size_t i = 0; i < m; ++i) {
            const double g = std::pow(l[i], c), f = collapse_model(b, c, xdb[i], l[i]);
            // df/db = -(1+X) L^c f; df/dc = -b (1+X) L^c ln L f
            const Eigen::Vector2d J(-(1 + xdb[i]) * g * f / sy[i], -b * (1 + xdb[i]) * g * std::log(l[i]) * f / sy[i]);
            JtJ += J * J.transpose();
            Jtr += J * ((y[i] - f) / sy[i]);
        }
        const Eigen::Vector2d step = JtJ.ldlt().solve(Jtr);
        double t = 1;
        double next = chi2_of(b + step[0], c + step[1]);
        while (!(next <= chi2) && t > 1e-6) {
            t *= 0.5;
            next = chi2_of(b + t * step[0], c + t * step[1]);
        }
        out.iterations = it + 1;
        if (!(next <= chi2)) break;
        const double rel = (chi2 - next) / std::max(chi2, 1e-300);
        b += t * step[0];
        c += t * step[1];
        chi2 = next;
        if (rel < 1e-12 && t == 1) break;
    }
    const Eigen::Matrix2d cov = JtJ.inverse();
    out.b = {b, std::sqrt(cov(0, 0))};
    out.c = {c, std::sqrt(cov(1, 1))};
    out.chi2 = chi2;
    out.points = static_cast<int>(m);
    out.dof = static_cast<int>(m) - 2;
    for (std::size_t i = 0; i < m; ++i) {
        out.model.push_back(collapse_model(b, c, xdb[i], l[i]));
        out.residual.push_back((y[i] - out.model.back()) / sy[i]);
    }
    return out;
}

/// A trend test of block rates: the least-squares slope of the rates against
/// the blocks' mid-times, in units of its standard error from the rates'
/// scatter about the line (a t statistic with blocks - 2 degrees of freedom).
struct Trend {
    double slope = 0;        ///< [Q per time unit]
    double slope_error = 0;
    double t = 0;            ///< slope / slope_error
    std::vector<double> rates;
};

inline Trend trend(const std::vector<double>& mid, const std::vector<double>& rate) {
    const std::size_t n = rate.size();
    Trend tr;
    tr.rates = rate;
    if (n < 3) return tr;
    double mt = 0, mr = 0;
    for (std::size_t i = 0; i < n; ++i) {
        mt += mid[i];
        mr += rate[i];
    }
    mt /= static_cast<double>(n);
    mr /= static_cast<double>(n);
    double stt = 0, str = 0;
    for (std::size_t i = 0; i < n; ++i) {
        stt += (mid[i] - mt) * (mid[i] - mt);
        str += (mid[i] - mt) * (rate[i] - mr);
    }
    tr.slope = str / stt;
    double ss = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const double r = rate[i] - mr - tr.slope * (mid[i] - mt);
        ss += r * r;
    }
    tr.slope_error = std::sqrt(ss / static_cast<double>(n - 2) / stt);
    tr.t = tr.slope_error > 0 ? tr.slope / tr.slope_error : 0;
    return tr;
}

}  // namespace app::fits
