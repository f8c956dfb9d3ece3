// observe::CoarseGrain (docs/physics.md, "Coarse-graining"): the kernel's line integral
// against brute-force quadrature, the fields of scenes whose answers are known
// (a lattice's area fraction, a rigid translation's temperature, a simple
// shear's velocity gradient), the exact identities of the coarse-grained
// stress (its area integral is the virial; in a static bed it carries the
// weight above), and the writers read back.
#define BOOST_TEST_MODULE coarse_grain
#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cg_test_grid.hpp"
#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/fields.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
namespace cg = grainflow::observe::cg;
using gf::observe::CoarseGrain;
using gf::observe::CoarseGrainDef;
using gf::observe::StressLeg;

namespace {

// Plain loops, not Eigen's reductions: GCC 12 reports a false
// -Wmaybe-uninitialized inside Eigen's AVX-512 reduction kernels (sum,
// maxCoeff) with -march=native, and warnings are errors here.
double sum_of(const Eigen::ArrayXXd& a) {
    double s = 0;
    for (Eigen::Index k = 0; k < a.size(); ++k) s += a(k);
    return s;
}
double sum_of_row(const Eigen::ArrayXXd& a, Eigen::Index j) {
    double s = 0;
    for (Eigen::Index i = 0; i < a.rows(); ++i) s += a(i, j);
    return s;
}
/// max |a - value|
double max_dev(const Eigen::ArrayXXd& a, double value = 0) {
    double m = 0;
    for (Eigen::Index k = 0; k < a.size(); ++k) gtest::keep_worst(m, std::fabs(a(k) - value));
    return m;
}
double max_diff(const Eigen::ArrayXXd& a, const Eigen::ArrayXXd& b) {
    double m = 0;
    for (Eigen::Index k = 0; k < a.size(); ++k) gtest::keep_worst(m, std::fabs(a(k) - b(k)));
    return m;
}
double mean_of(const Eigen::ArrayXXd& a) { return sum_of(a) / static_cast<double>(a.size()); }

// ---- hand-built circles ----------------------------------------------------------

struct TestCircles {
    std::vector<double> x, y, vx, vy, om, r, m;
    void add(double cx, double cy, double radius, double u = 0, double v = 0, double w = 0) {
        x.push_back(cx);
        y.push_back(cy);
        vx.push_back(u);
        vy.push_back(v);
        om.push_back(w);
        r.push_back(radius);
        m.push_back(std::numbers::pi * radius * radius);
    }
    gf::CircleView view() const {
        return {x.data(), y.data(), vx.data(), vy.data(), om.data(), r.data(), m.data(),
                nullptr,  nullptr,  nullptr,   x.size()};
    }
    double area() const {
        double a = 0;
        for (double ri : r) a += std::numbers::pi * ri * ri;
        return a;
    }
};

/// Triangular lattice of touching circles of radius `radius` covering [x0, x1] x [y0, y1].
TestCircles triangular_lattice(double radius, double x0, double x1, double y0, double y1) {
    TestCircles c;
    const double a = 2 * radius, dy = a * std::sqrt(3.0) / 2;
    int row = 0;
    for (double y = y0; y <= y1; y += dy, ++row)
        for (double x = x0 + (row % 2 ? 0.5 * a : 0.0); x <= x1; x += a) c.add(x, y, radius);
    return c;
}

using cg_test::grid_def;

// ---- brute-force quadrature ----------------------------------------------------------

/// n-point Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n).
struct GaussLegendre {
    std::vector<double> x, w;
    explicit GaussLegendre(int n) {
        for (int i = 1; i <= n; ++i) {
            double z = std::cos(std::numbers::pi * (i - 0.25) / (n + 0.5)), dp = 0;
            for (int it = 0; it < 100; ++it) {
                double p0 = 1, p1 = z;
                for (int k = 2; k <= n; ++k) {
                    const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n * (z * p1 - p0) / (z * z - 1);
                const double dz = p1 / dp;
                z -= dz;
                if (std::fabs(dz) < 1e-16) break;
            }
            x.push_back(z);
            w.push_back(2 / ((1 - z * z) * dp * dp));
        }
    }
};

/// int_{s0}^{s1} exp(-|u - s l|^2 / w^2) ds by 100 panels of 20-point Gauss-Legendre (2000 points).
double brute_segment(double ux, double uy, double lx, double ly, double w, double s0, double s1) {
    static const GaussLegendre gl(20);
    const int panels = 100;
    double sum = 0;
    for (int p = 0; p < panels; ++p) {
        const double lo = s0 + (s1 - s0) * p / panels, hi = s0 + (s1 - s0) * (p + 1) / panels;
        for (std::size_t k = 0; k < gl.x.size(); ++k) {
            const double s = 0.5 * (lo + hi) + 0.5 * (hi - lo) * gl.x[k];
            const double dx = ux - s * lx, dy = uy - s * ly;
            sum += 0.5 * (hi - lo) * gl.w[k] * std::exp(-(dx * dx + dy * dy) / (w * w));
        }
    }
    return sum;
}

/// The same with the kernel cut at |r| < c w: the quadrature over the part of
/// [0, 1] inside the cut circle, whose ends solve |u - s l|^2 = c^2 w^2.
double brute_segment_cut(double ux, double uy, double lx, double ly, double w, double c) {
    const double A = lx * lx + ly * ly, B = -2 * (ux * lx + uy * ly), C = ux * ux + uy * uy - c * c * w * w;
    if (A == 0) return C < 0 ? std::exp(-(ux * ux + uy * uy) / (w * w)) : 0.0;
    const double D = B * B - 4 * A * C;
    if (D <= 0) return 0.0;
    const double s1 = (-B - std::sqrt(D)) / (2 * A), s2 = (-B + std::sqrt(D)) / (2 * A);
    const double lo = std::max(0.0, s1), hi = std::min(1.0, s2);
    return hi > lo ? brute_segment(ux, uy, lx, ly, w, lo, hi) : 0.0;
}

// ---- reading the writers' files back ---------------------------------------------------------

struct Table {
    std::vector<std::string> header;
    std::vector<std::vector<double>> rows;
};
Table read_csv(const std::string& path) {
    std::ifstream is(path);
    BOOST_TEST_REQUIRE(static_cast<bool>(is));
    Table t;
    std::string line;
    std::getline(is, line);
    std::stringstream hs(line);
    for (std::string cell; std::getline(hs, cell, ',');) t.header.push_back(cell);
    while (std::getline(is, line)) {
        std::vector<double> row;
        std::stringstream ls(line);
        for (std::string cell; std::getline(ls, cell, ',');) row.push_back(std::stod(cell));
        t.rows.push_back(row);
    }
    return t;
}

/// The attribute `name` of the first element `tag` in `xml`.
std::string attribute(const std::string& xml, const std::string& tag, const std::string& name) {
    const auto at = xml.find("<" + tag);
    BOOST_TEST_REQUIRE(at != std::string::npos);
    const auto a = xml.find(name + "=\"", at);
    BOOST_TEST_REQUIRE(a != std::string::npos);
    const auto b = xml.find('"', a + name.size() + 2);
    return xml.substr(a + name.size() + 2, b - a - name.size() - 2);
}

/// The numbers of the DataArray called `name`, and its component count.
std::vector<double> vti_array(const std::string& xml, const std::string& name, int& components) {
    const auto at = xml.find("Name=\"" + name + "\"");
    BOOST_TEST_REQUIRE(at != std::string::npos);
    const auto open_end = xml.find('>', at);
    const std::string open = xml.substr(at, open_end - at);
    components = open.find("NumberOfComponents=\"3\"") != std::string::npos ? 3 : 1;
    const auto close = xml.find("</DataArray>", open_end);
    std::stringstream ss(xml.substr(open_end + 1, close - open_end - 1));
    std::vector<double> v;
    for (std::string tok; ss >> tok;) v.push_back(std::stod(tok));
    return v;
}

}  // namespace

// ---- input --------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(bad_input_is_refused_at_construction) {
    auto with = [](auto change) {
        CoarseGrainDef d;
        change(d);
        return d;
    };
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.spacing = 0; })); }, {"grid spacing", "0"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.spacing = -0.5; })); }, {"grid spacing", "-0.5"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.x1 = d.x0; })); }, {"x1", "-38.5", "x0"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.y1 = 0; })); }, {"y1 (0)", "y0 (1.5)"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.x0 = std::nan(""); })); }, {"x0", "nan"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.width = 0; })); }, {"kernel width", "0"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.width = -1.4; })); }, {"kernel width", "-1.4"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.sample_every = 0; })); }, {"sample_every", "0"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.sample_every = -5; })); }, {"sample_every", "-5"});
    gtest::expect_error([&] { CoarseGrain(with([](auto& d) { d.phi_min = 1.5; })); }, {"phi_min", "1.5"});
    // the study's grid: -38.5..48.5 x 1.5..148.5 at spacing 1, both ends included
    const CoarseGrain study;
    BOOST_TEST(study.grid().nx == 88);
    BOOST_TEST(study.grid().ny == 148);
}

// ---- the kernel and its line integral ----------------------------------------------------------------

BOOST_AUTO_TEST_CASE(erfcx_and_erf_match_the_library) {
    // tol 1e-13: the reference erfc(x) exp(x^2) itself carries ~x^2 ulp from
    // rounding x^2 (1e-14 at x = 10); a wrong Taylor coefficient or interval
    // index would be off by far more (the table's step is 1/16)
    double worst = 0;
    for (double x = 0; x < 10; x += 1.0 / 1024 + 1e-7) {
        const double ref = std::erfc(x) * std::exp(x * x);
        gtest::keep_worst(worst, gtest::rel(cg::erfcx(x), ref));
    }
    BOOST_TEST_MESSAGE("erfcx: worst relative error on [0, 10) " << worst);
    BOOST_TEST(worst < 1e-13);
    // erf_fast, the cut kernel's: tol 1e-15 absolute (its tables' remainders
    // are ~1e-17, std::erf's rounding 1e-16): a wrong Hermite coefficient or
    // interval index is off by 1e-6 or more
    double worst_erf = 0;
    for (double x = -7; x < 7; x += 1.0 / 1024 + 1e-7)
        gtest::keep_worst(worst_erf, std::fabs(cg::erf_fast(x) - std::erf(x)));
    BOOST_TEST_MESSAGE("erf_fast: worst absolute error on [-7, 7) " << worst_erf);
    BOOST_TEST(worst_erf < 1e-15);
}

BOOST_AUTO_TEST_CASE(line_integral_matches_brute_force_quadrature) {
    // Legs in every direction, of lengths 0, 1e-12 w .. 6 w, from points up to
    // 4.5 w away, against 2000-point Gauss-Legendre (the reference is good to
    // ~1e-15 for these smooth integrands). tol 1e-8 relative (the
    // requirement): catches the erf difference's cancellation for short legs
    // or far points (1e-3 and worse without the Gauss switch and the erfcx
    // form), a wrong clip of the cut interval, a wrong erfcx.
    const double w = 1.414, c = 3;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(-1, 1);
    double worst = 0, worst_cut = 0;
    int n = 0, n_cut = 0, n_short = 0;
    for (int k = 0; k < 6000; ++k) {
        const double len = k % 50 == 0 ? 0.0 : w * std::pow(10.0, -12 + 12.8 * (U(rng) + 1) / 2);
        const double th = std::numbers::pi * U(rng);
        const double lx = len * std::cos(th), ly = len * std::sin(th);
        const double ux = 4.5 * w * U(rng), uy = 4.5 * w * U(rng);
        const double ref = brute_segment(ux, uy, lx, ly, w, 0, 1);
        const double got = cg::segment_integral(ux, uy, lx, ly, w);
        gtest::keep_worst(worst, gtest::rel(got, ref));
        ++n;
        n_short += len < 0.1 * w ? 1 : 0;
        const double ref_cut = brute_segment_cut(ux, uy, lx, ly, w, c);
        const double got_cut = cg::segment_integral_cut(ux, uy, lx, ly, w, c);
        if (ref_cut > 0) {
            gtest::keep_worst(worst_cut, gtest::rel(got_cut, ref_cut));
            ++n_cut;
        } else {
            BOOST_TEST(got_cut == 0.0);
        }
    }
    // L = 0 exactly: the kernel at the point
    BOOST_TEST(gtest::rel(cg::segment_integral(1.0, 2.0, 0.0, 0.0, w), std::exp(-5.0 / (w * w))) < 1e-15);
    // a leg along x through the point's foot: the closed form by hand,
    // (w sqrt(pi) / 2L) [erf((L - u_x)/w) + erf(u_x/w)] exp(-u_y^2/w^2)
    {
        const double L = 2.5, ux = 0.7, uy = 0.4;
        const double hand = w * std::sqrt(std::numbers::pi) / (2 * L) *
                            (std::erf((L - ux) / w) + std::erf(ux / w)) * std::exp(-uy * uy / (w * w));
        BOOST_TEST(gtest::rel(cg::segment_integral(ux, uy, L, 0.0, w), hand) < 1e-14);
    }
    BOOST_TEST_MESSAGE("line integral: " << n << " legs (" << n_short << " shorter than 0.1 w), worst relative error "
                                          << worst << "; cut kernel " << n_cut << " legs, worst " << worst_cut);
    BOOST_TEST(worst < 1e-8);
    BOOST_TEST(worst_cut < 1e-8);
}

BOOST_AUTO_TEST_CASE(exp_poly_matches_the_library) {
    // cg::exp_poly (and its AVX-512 twin, lane by lane the same operations)
    // feeds the Gauss rule's tables and the stream's exp(-perp^2). tol 5e-16
    // relative (about 2 ulp: Taylor remainder 2e-16, Horner's rounding): a
    // wrong coefficient or a wrong ln 2 split is off by 1e-12 or more
    double worst = 0;
    for (double x = -60; x < 20; x += 1.0 / 512 + 1e-7) gtest::keep_worst(worst, gtest::rel(cg::exp_poly(x), std::exp(x)));
    BOOST_TEST_MESSAGE("exp_poly: worst relative error on [-60, 20) " << worst);
    BOOST_TEST(worst < 5e-16);
}

BOOST_AUTO_TEST_CASE(gauss_rule_is_exact_where_the_leg_is_inside_the_cut) {
    // The observer replaces the erf form by the 8-point Gauss rule at points
    // within c w of both ends of a leg no longer than gl_max_len w. There,
    // against 2000-point Gauss-Legendre: tol 2e-9 relative (the rule's error,
    // 7e-10 at L = 2 w, 2e-12 at L = 1.25 w; docs/physics.md asks 1e-8). A wrong
    // node or weight, or the rule on a longer leg (4e-8 at 2.5 w), fails.
    const double w = 1.414, c = 3;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> U(-1, 1);
    double worst = 0, worst_short = 0;
    int n = 0;
    for (int k = 0; k < 4000; ++k) {
        const double L = cg::gl_max_len * (U(rng) + 1) / 2;  // units of w
        const double th = std::numbers::pi * U(rng);
        const double lx = L * std::cos(th), ly = L * std::sin(th);
        const double ux = c * U(rng), uy = c * U(rng);  // units of w
        if (ux * ux + uy * uy >= c * c || (ux - lx) * (ux - lx) + (uy - ly) * (uy - ly) >= c * c) continue;
        const double ref = brute_segment(ux * w, uy * w, lx * w, ly * w, w, 0, 1);
        const double e = gtest::rel(cg::segment_integral_gl8(ux, uy, lx, ly), ref);
        gtest::keep_worst(worst, e);
        if (L <= 1.25) gtest::keep_worst(worst_short, e);
        ++n;
    }
    BOOST_TEST_MESSAGE("Gauss rule: " << n << " interior points, worst relative error " << worst
                                      << " (legs up to 1.25 w: " << worst_short << ")");
    BOOST_TEST(n > 1000);
    BOOST_TEST(worst < 2e-9);
    BOOST_TEST(worst_short < 1e-11);
}

BOOST_AUTO_TEST_CASE(observer_stress_is_accurate_at_every_point_and_leg_length) {
    // Each grid point's stress against -f (x) l norm J(r_p), J from
    // segment_integral_cut (the erf form, checked against quadrature above),
    // for legs from 0.05 w to 3 w in 12 directions: the observer takes the
    // Gauss rule inside (legs up to 2 w), the erf form on the rest of the
    // capsule, from its tables. tol 1e-8 relative per point (the requirement;
    // the rule's error is below 1e-9): catches a point given the rule whose
    // cut circle does not hold the leg (the cut then matters: 1e-4 and more),
    // a point left out at the capsule's edge, tables off by a row or column.
    const CoarseGrainDef def = grid_def(-9, 9, -9, 9, 1.0);
    const double w = 1.414;
    double worst = 0;
    int points = 0;
    for (double L : {0.05, 0.3, 0.7071, 1.0, 1.6, 1.99, 2.01, 3.0})
        for (int d = 0; d < 12; ++d) {
            const double th = 2 * std::numbers::pi * d / 12 + 0.1;
            const StressLeg g{0.37 - 0.5 * L * w * std::cos(th), -0.21 - 0.5 * L * w * std::sin(th),
                              L * w * std::cos(th), L * w * std::sin(th), 1.3, -0.4};
            CoarseGrain cgr(def);
            cgr.sample_frame(TestCircles{}.view(), std::span<const StressLeg>(&g, 1));
            const auto fs = cgr.fields();
            const double norm = cgr.kernel().norm();
            for (int j = 0; j < cgr.grid().ny; ++j)
                for (int i = 0; i < cgr.grid().nx; ++i) {
                    const double J =
                        norm * cg::segment_integral_cut(cgr.grid().x(i) - g.ax, cgr.grid().y(j) - g.ay, g.lx, g.ly, w, 3);
                    const double ref = -g.fx * g.lx * J, got = fs("stress_xx")(i, j);
                    if (J == 0) {
                        BOOST_TEST(got == 0.0);
                        continue;
                    }
                    ++points;
                    gtest::keep_worst(worst, gtest::rel(got, ref));
                    BOOST_TEST(gtest::rel(fs("stress_yy")(i, j), -g.fy * g.ly * J) < 1e-8);
                }
        }
    BOOST_TEST_MESSAGE("observer stress: " << points << " points in reach, worst relative error " << worst);
    BOOST_TEST(worst < 1e-8);
}

namespace {
/// The stress fields of one frame of one leg against -f (x) l norm J(r_p)
/// from segment_integral_cut at every grid point: the largest difference of
/// the four components, the largest reference value, and the points the
/// reference reaches (J > 0).
struct LegAgainstReference {
    double worst = 0, scale = 0;
    int reached = 0;
};
LegAgainstReference one_leg_against_reference(const CoarseGrainDef& def, const StressLeg& g) {
    CoarseGrain cgr(def);
    cgr.sample_frame(TestCircles{}.view(), std::span<const StressLeg>(&g, 1));
    const auto fs = cgr.fields();
    const double norm = cgr.kernel().norm();
    LegAgainstReference d;
    for (int j = 0; j < cgr.grid().ny; ++j)
        for (int i = 0; i < cgr.grid().nx; ++i) {
            const double J =
                norm * cg::segment_integral_cut(cgr.grid().x(i) - g.ax, cgr.grid().y(j) - g.ay, g.lx, g.ly, 1.414, 3);
            d.reached += J > 0 ? 1 : 0;
            const double ref[4] = {-g.fx * g.lx * J, -g.fx * g.ly * J, -g.fy * g.lx * J, -g.fy * g.ly * J};
            const char* names[4] = {"stress_xx", "stress_xy", "stress_yx", "stress_yy"};
            for (int q = 0; q < 4; ++q) {
                gtest::keep_worst(d.scale, std::fabs(ref[q]));
                gtest::keep_worst(d.worst, std::fabs(fs(names[q])(i, j) - ref[q]));
            }
        }
    return d;
}
}  // namespace

BOOST_AUTO_TEST_CASE(observer_stress_is_the_line_integral_at_every_point) {
    // The observer evaluates the same leg_interval with its ends' exponentials
    // from separable tables: each grid point's stress must equal -f (x) l
    // norm J(r_p) from segment_integral_cut. tol 1e-12 of the largest value:
    // the tables' products differ from exp of the sum by a few ulp; catches a
    // wrong clip, a wrong column/row range (points left out at the support's
    // edge), a transposed tensor.
    const CoarseGrainDef def = grid_def(-8, 8, -7, 9, 0.5);
    const std::vector<StressLeg> legs = {{0.3, 0.2, 1.1, 0.6, 2.0, -0.7},      // a leg, off-grid
                                         {-1.0, 1.0, 0.0, 4.0e-10, 1.0, 1.0},  // a point leg
                                         {-6.0, -5.0, 9.0, 11.0, 0.4, 0.9}};   // longer than the support
    for (const StressLeg& g : legs) {
        const LegAgainstReference d = one_leg_against_reference(def, g);
        const double worst = d.worst, scale = d.scale;
        BOOST_TEST_MESSAGE("leg (" << g.lx << ", " << g.ly << "): largest difference " << worst << " of " << scale);
        BOOST_TEST(scale > 0);
        BOOST_TEST(worst <= 1e-12 * scale);
    }
}

BOOST_AUTO_TEST_CASE(a_leg_wider_than_64_columns_is_taken_row_by_row) {
    // The AVX-512 loop takes a leg by blocks of 8 columns, up to 8 blocks; a
    // leg whose box is wider (here 20.9 d at spacing 0.25: 118 columns) goes
    // row by row through the scalar strip. Each grid point's stress against
    // -f (x) l norm J(r_p) from segment_integral_cut: tol 1e-12 of the largest
    // value (the erf form on both sides: the leg is longer than gl_max_len):
    // catches that path's columns off by its table's offset, or points left out.
    const StressLeg g{-10.0, -3.0, 20.0, 6.0, 0.7, -1.1};
    const LegAgainstReference d = one_leg_against_reference(grid_def(-12, 12, -8, 8, 0.25), g);
    const double worst = d.worst, scale = d.scale;
    const int reached = d.reached;
    BOOST_TEST_MESSAGE("long leg: " << reached << " points reached, largest difference " << worst << " of " << scale);
    BOOST_TEST(reached > 3000);
    BOOST_TEST(worst <= 1e-12 * scale);
}

// ---- area fraction ------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(area_fraction_of_a_triangular_lattice) {
    // Touching discs of the study's size (diameter sqrt 2) on a triangular
    // lattice: phi = pi / (2 sqrt 3) = 0.9069. The kernel damps the lattice's
    // first harmonic by exp(-|G|^2 w^2 / 4) = 2e-6; the cut circle, whose
    // kernel value W(3w) = 2e-5 jumps to 0, crosses lattice points unevenly
    // as r_p moves, which leaves 8.9e-5 at the worst point (docs/physics.md;
    // the lattice, the grid and the kernel are fixed, so the figure is the
    // same on every build to round-off: the scalar loops give it too), and
    // averages out over the 961 points: their mean is phi to 1.7e-6. Bounds:
    // the worst point 1.2e-4, the mean 1e-5. A normalisation off by 6e-5
    // (half the cut's 1/(1 - e^-9)) moves the mean by 6.0e-5 and the worst
    // point to 1.45e-4: both fail, where the bound before (1e-3) let a
    // normalisation error of 1e-3 pass; so do a missing 1/(1 - e^-9) (1.2e-4),
    // a wrong pi w^2 factor, a radius for a diameter.
    const double r = std::numbers::sqrt2 / 2;
    const TestCircles lat = triangular_lattice(r, -30, 30, -30, 30);
    CoarseGrainDef def = grid_def(-15, 15, -15, 15, 1.0);
    def.contact_stress = false;
    CoarseGrain c(def);
    c.sample_frame(lat.view(), {});
    const auto fs = c.fields();
    const Eigen::ArrayXXd& phi = fs("phi");
    const double expected = std::numbers::pi / (2 * std::sqrt(3.0));
    const double worst = max_dev(phi, expected);
    const double mean_error = gtest::rel(mean_of(phi), expected);
    BOOST_TEST_MESSAGE("lattice phi: mean " << mean_of(phi) << ", expected " << expected << " (relative "
                                            << mean_error << "), largest deviation " << worst);
    BOOST_TEST(worst < 1.2e-4);
    BOOST_TEST(mean_error < 1e-5);
}

BOOST_AUTO_TEST_CASE(area_integral_of_phi_is_the_circle_area) {
    // 300 random circles (radii 0.3..0.9) in [-10, 10]^2, grid [-16, 16]^2 at
    // spacing 1 (the study's): every kernel's support inside. The grid sum of
    // a Gaussian of width 1.414 at spacing 1 is exact to exp(-pi^2 w^2) ~
    // 1e-9; the cut adds a jump of 2e-5 per point along the cut circle, which
    // averages out over 300 circles: measured 1.27e-6 (docs/physics.md; fixed
    // circles and grid, the same on every build to round-off). Bound 2e-6:
    // catches a normalisation off by 6e-5 (measured 6.3e-5; the bound before,
    // 1e-4, let it pass), a missing renormalisation (1.2e-4), and points or
    // circles dropped at the support's edge.
    TestCircles cs;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> U(0, 1);
    for (int k = 0; k < 300; ++k) cs.add(-10 + 20 * U(rng), -10 + 20 * U(rng), 0.3 + 0.6 * U(rng));
    CoarseGrainDef def = grid_def(-16, 16, -16, 16, 1.0);
    def.contact_stress = false;
    CoarseGrain c(def);
    c.sample_frame(cs.view(), {});
    const double integral = sum_of(c.fields()("phi")) * 1.0 * 1.0;
    BOOST_TEST_MESSAGE("integral of phi " << integral << ", circle area " << cs.area() << ", relative difference "
                                          << gtest::rel(integral, cs.area()));
    BOOST_TEST(gtest::rel(integral, cs.area()) < 2e-6);
}

// ---- contact stress: the virial -------------------------------------------------------------------------

namespace {
using Tensor = std::array<double, 4>;  // xx, xy, yx, yy
Tensor grid_integral_of_stress(const gf::observe::FieldSet& fs) {
    const double a = fs.grid.h * fs.grid.h;
    return {sum_of(fs("stress_xx")) * a, sum_of(fs("stress_xy")) * a, sum_of(fs("stress_yx")) * a,
            sum_of(fs("stress_yy")) * a};
}
double tensor_difference(const Tensor& a, const Tensor& b, double& scale) {
    double worst = 0;
    scale = 0;
    for (std::size_t q = 0; q < 4; ++q) {
        gtest::keep_worst(scale, std::fabs(b[q]));
        gtest::keep_worst(worst, std::fabs(a[q] - b[q]));
    }
    return worst;
}
}  // namespace

BOOST_AUTO_TEST_CASE(area_integral_of_contact_stress_is_the_virial_hand_built) {
    // 400 legs of random direction, length 0..3 and force, in [-8, 8]^2; grid
    // [-16, 16]^2 at spacing 0.5. int J(r) d^2r = 1 for every leg, so the grid
    // sum of sigma is -sum f (x) l, to the grid sum of the cut kernel along
    // each leg: measured 2.5e-6 of the largest component (docs/physics.md;
    // fixed legs and grid: the same on every build to round-off). Bound 5e-6:
    // catches a normalisation off by 6e-5 (measured 6.4e-5; the bound before,
    // 1e-4, let it pass), a lost 1/L, a wrong norm, legs clipped at the edge
    // of their reach.
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> U(-1, 1);
    std::vector<StressLeg> legs;
    Tensor virial{};
    for (int k = 0; k < 400; ++k) {
        const double len = 1.5 * (U(rng) + 1), th = std::numbers::pi * U(rng);
        StressLeg g{8 * U(rng), 8 * U(rng), len * std::cos(th), len * std::sin(th), 10 * U(rng), 10 * U(rng)};
        legs.push_back(g);
        virial[0] -= g.fx * g.lx;
        virial[1] -= g.fx * g.ly;
        virial[2] -= g.fy * g.lx;
        virial[3] -= g.fy * g.ly;
    }
    CoarseGrain c(grid_def(-16, 16, -16, 16, 0.5));
    c.sample_frame(TestCircles{}.view(), legs);
    double scale = 0;
    const double worst = tensor_difference(grid_integral_of_stress(c.fields()), virial, scale);
    BOOST_TEST_MESSAGE("hand-built legs: virial xx " << virial[0] << " xy " << virial[1] << " yx " << virial[2]
                                                     << " yy " << virial[3] << "; largest difference " << worst << " ("
                                                     << worst / scale << " of the largest component)");
    BOOST_TEST(worst <= 5e-6 * scale);
}

namespace {
using Law = gf::contact::HertzHistory;
using Box = gf::boundary::Box;

gf::SimulationDef bed_def() {
    gf::SimulationDef def;
    def.impact_speed = 5;
    return def;
}

/// `count` bodies on a lattice in a box `width` wide, fallen and settled for
/// `time` time units, with friction coefficient mu (particles and walls).
/// With settle > 0, then on until the kinetic energy per body is below it (M g d).
template <class Shape>
gf::Simulation<Shape, Law, Box> box_bed(double x_db, std::size_t count, double width, double time, double mu,
                                        double settle = 0) {
    const Shape shape{};
    const double h = gf::fill::lattice_height(shape, width, count, x_db);
    gf::fill::FillDef fd{.region = {-width / 2, width / 2, 0, h}, .count = count, .dumbbell_fraction = x_db,
                         .seed = 11, .method = gf::fill::Method::lattice};
    Law law;
    law.params.mu = mu;
    gf::Simulation<Shape, Law, Box> sim(bed_def(), shape, law, Box({-width / 2, width / 2, 0, h + 10}),
                                        gf::fill::place(shape, fd));
    sim.keep_contact_records(true);  // contacts() after steps without an observer
    sim.run(static_cast<std::int64_t>(time / sim.def().dt));
    if (settle > 0) sim.run_until_settled(settle, 100.0, 1000, 0.0);
    return sim;
}

/// -sum f (x) (X_a - X_b) over the touching records (X_b: the wall's contact point).
template <class Sim>
Tensor record_virial(const Sim& sim) {
    Tensor t{};
    const auto v = sim.contacts();
    for (std::size_t k = 0; k < v.size(); ++k) {
        const gf::ContactRecord r = v[k];
        if (!r.touching) continue;
        const double lx = r.key.wall ? -r.branch_ax : r.branch_bx - r.branch_ax;
        const double ly = r.key.wall ? -r.branch_ay : r.branch_by - r.branch_ay;
        t[0] -= r.fx * lx;
        t[1] -= r.fx * ly;
        t[2] -= r.fy * lx;
        t[3] -= r.fy * ly;
    }
    return t;
}
}  // namespace

BOOST_AUTO_TEST_CASE(area_integral_of_contact_stress_is_the_virial_of_a_bed) {
    // 160 bodies settled in a box 20 wide (discs; and a mixture, X_db = 0.5,
    // whose dumbbells' paths have two legs), grid over the box and 5 beyond
    // at spacing 0.5: the grid sum of sigma is the records' virial, to the
    // grid sum of the cut kernel: measured 9.7e-7 (discs) and 2.4e-6 (the
    // mixture) of the largest component (docs/physics.md). Bound 5e-6 (twice
    // the larger: a bed from another build's trajectory has other contacts,
    // whose grid error is of the same size): catches a normalisation off by
    // 6e-5 (measured 6.3e-5 and 6.1e-5; the bound before, 1e-4, let it pass),
    // a leg of the wrong sign or end (two legs of a dumbbell that do not add
    // up to X_a - X_b), a wall leg from the wrong point.
    auto check = [](auto sim) {
        CoarseGrain c(grid_def(-15, 15, -5, 25, 0.5));
        c.sample(sim);
        double scale = 0;
        const Tensor virial = record_virial(sim);
        const double worst = tensor_difference(grid_integral_of_stress(c.fields()), virial, scale);
        BOOST_TEST_MESSAGE("shape::" << decltype(sim)::shape_type::name << " bed: virial xx " << virial[0] << " xy "
                                     << virial[1] << " yx " << virial[2] << " yy " << virial[3]
                                     << "; largest difference " << worst << " (" << worst / scale << ")");
        BOOST_TEST(scale > 100);
        BOOST_TEST(worst <= 5e-6 * scale);
    };
    check(box_bed<gf::shape::Disc>(0.0, 160, 20, 3.0, 0.5));
    check(box_bed<gf::shape::Mixture>(0.5, 160, 20, 3.0, 0.5));
}

namespace {
/// The largest difference of the four contact stress components of two
/// frames' fields, and the largest |component| of the second.
std::pair<double, double> stress_difference(const gf::observe::FieldSet& a, const gf::observe::FieldSet& b) {
    double worst = 0, scale = 0;
    for (const char* name : {"stress_xx", "stress_xy", "stress_yx", "stress_yy"})
        for (Eigen::Index k = 0; k < b(name).size(); ++k) {
            gtest::keep_worst(scale, std::fabs(b(name)(k)));
            gtest::keep_worst(worst, std::fabs(a(name)(k) - b(name)(k)));
        }
    return {worst, scale};
}
}  // namespace

BOOST_AUTO_TEST_CASE(joined_legs_of_one_circle_bodies_give_the_same_stress) {
    // In a mixture, a contact of two one-circle bodies (two discs) or of a
    // disc and a wall has a branch path along the line of centres: sample()
    // joins its two collinear legs into one (ContactView::one_circle_bodies).
    // Against the fields of every contact's two legs, unjoined: the line
    // integral is additive along a straight path, so they agree to rounding.
    // tol 1e-11 of the largest component (the two-leg path's end at the
    // contact point rounds differently; the fields' sums are of ~50 terms):
    // catches a joined leg of the wrong direction or start, a dumbbell's
    // contact taken for two discs' (its legs are not collinear: 1e-2 off), or
    // a one-circle test that answers for the wrong body.
    auto sim = box_bed<gf::shape::Mixture>(0.5, 160, 20, 3.0, 0.5, 1e-2);  // settled: a contact network
    const CoarseGrainDef def = grid_def(-15, 15, -5, 25, 0.5);
    CoarseGrain joined(def), split(def);
    joined.sample(sim);
    std::vector<StressLeg> legs;
    const auto view = sim.contacts();
    std::size_t one = 0, two = 0;
    for (std::size_t k = 0; k < view.size(); ++k) {
        if (!view[k].touching) continue;
        (view.one_circle_bodies(k) ? one : two) += 1;
        append_legs(view[k], false, legs);
    }
    split.sample_frame(sim.circles(), legs);
    BOOST_TEST_MESSAGE("mixture bed: " << one << " touching contacts of one-circle bodies, " << two
                                       << " with a dumbbell");
    BOOST_TEST(one > 20u);
    BOOST_TEST(two > 20u);
    const auto [worst, scale] = stress_difference(joined.fields(), split.fields());
    BOOST_TEST_MESSAGE("joined against split legs: largest difference " << worst << " of " << scale);
    BOOST_TEST(scale > 1.0);
    BOOST_TEST(worst <= 1e-11 * scale);
}

BOOST_AUTO_TEST_CASE(contacts_out_of_reach_are_left_out_without_changing_the_stress) {
    // sample() skips a contact before its record when both its bodies'
    // bounding discs are out of the grid's reach (ContactView::body_discs).
    // Against every touching contact's legs handed over whole (the legs out
    // of reach are then dropped one by one in add_legs): the same legs in
    // the same order, so the same bits. The grid's reach covers the bed's
    // middle half, so many contacts are out of reach and many legs cross the
    // reach's edge. Catches discs of the wrong bodies (circle indices taken
    // for body indices in a mixture: 11.5 of 17.9 off). (Discs too small,
    // of radius 0, are not caught on this bed: a leg whose both bodies' centres
    // are out of reach hardly ever comes within it.)
    auto sim = box_bed<gf::shape::Mixture>(0.5, 160, 20, 3.0, 0.5, 1e-2);
    const CoarseGrainDef def = grid_def(-1, 1, -5, 25, 0.5);  // reach |x| < 5.24 of a bed |x| < 10
    CoarseGrain skipped(def), whole(def);
    skipped.sample(sim);
    std::vector<StressLeg> legs;
    const auto view = sim.contacts();
    for (std::size_t k = 0; k < view.size(); ++k) append_legs(view[k], view.one_circle_bodies(k), legs);
    whole.sample_frame(sim.circles(), legs);
    const auto [worst, scale] = stress_difference(skipped.fields(), whole.fields());
    BOOST_TEST_MESSAGE("contacts skipped before their records against all legs: largest difference " << worst
                                                                                                   << " of " << scale);
    BOOST_TEST(scale > 1.0);
    BOOST_TEST(worst == 0.0);  // the same sums in the same order
}

namespace {
/// K(z) = int_{-inf}^{z} k(t) dt, k the marginal in y of the cut kernel:
/// k(t) = norm w sqrt(pi) exp(-t^2/w^2) erf(sqrt(R^2 - t^2)/w), |t| < R = 3w
/// (400-point Gauss-Legendre: the integrand is smooth but at +-R, where it is 1e-4 x 0).
/// norm = 1 / (pi w^2 (1 - exp(-c^2))), written here (docs/physics.md,
/// "Coarse-graining"), not the observer's Kernel::norm(): the identity below
/// must see a wrong normalisation.
double kernel_cdf(double z, const cg::Kernel& k) {
    static const GaussLegendre gl(20);
    const double R = k.support(), w = k.w, hi = std::min(z, R);
    if (hi <= -R) return 0.0;
    double s = 0;
    const int panels = 20;
    for (int p = 0; p < panels; ++p) {
        const double lo_p = -R + (hi + R) * p / panels, hi_p = -R + (hi + R) * (p + 1) / panels;
        for (std::size_t q = 0; q < gl.x.size(); ++q) {
            const double t = 0.5 * (lo_p + hi_p) + 0.5 * (hi_p - lo_p) * gl.x[q];
            s += 0.5 * (hi_p - lo_p) * gl.w[q] * std::exp(-t * t / (w * w)) *
                 std::erf(std::sqrt(std::max(0.0, R * R - t * t)) / w);
        }
    }
    const double norm = 1.0 / (std::numbers::pi * w * w * (1.0 - std::exp(-k.cut * k.cut)));
    return norm * w * std::sqrt(std::numbers::pi) * s;
}
}  // namespace

BOOST_AUTO_TEST_CASE(static_bed_carries_its_weight) {
    // A frictionless bed (mu = 0: the side walls carry no weight) of 400
    // bodies in a box 20 wide, settled. Integrating the momentum balance of
    // the CG fields across the box (grid beyond the walls) and down from the
    // top: -int sigma_yy dx (y) = sum_i F_i,y K(Y_i - y), F_i the contact
    // force on body i, Y_i its centre of mass, K the cumulative marginal of
    // the kernel, exactly at every instant (legs end at the centres of mass).
    // (1) That identity at one instant, to the grid sum of the cut kernel:
    // measured 5.5e-7 (discs) and 1.8e-6 (the mixture) of the weight
    // (docs/physics.md); bound 4e-6 (twice the larger, as for the bed's
    // virial above). Catches a missing or misplaced leg (a dumbbell's second
    // leg), a wrong wall path, a wrong norm (off by 6e-5: the bound before,
    // 1e-4, let it pass).
    // (2) Static: F_i,y = m_i g on average, so the time average over 1 time
    // unit (100 frames) of -int sigma_yy dx is the weight above y, smoothed:
    // sum m_i g K(Y_i - y). The bed rings (stiff contacts: one frame's
    // stress differs by up to 9 % from the weight); the average, measured
    // 1.56 % for the disc crystal (which rings longest: its frames' error is
    // the ringing's, 8.7 %, averaged over 100 frames of one time unit) and
    // 0.14 % for the mixture (3.9 % a frame). Bounds: 2 % and 0.2 % (the
    // measured figures and 30 to 40 % for a bed whose trajectory differs on
    // another build); catches a stress off by a factor beyond 1.005 in the
    // mixture (the bound before, 3 % for both, let a factor 1.03 pass), or of
    // the wrong sign.
    // Checked between 3w above the base and 3w below the top.
    auto check = [](auto sim) {
        const CoarseGrainDef def = grid_def(-15, 15, -5, 30, 0.5);
        CoarseGrain avg(def);
        for (int k = 0; k < 100; ++k) {
            sim.run(100);
            avg.sample(sim);
        }
        CoarseGrain now(def);
        now.sample(sim);
        const auto fs = now.fields(), fa = avg.fields();
        const gf::Bodies& b = sim.bodies();
        const cg::Kernel& kern = now.kernel();
        double top = 0, total = 0;
        for (std::size_t i = 0; i < b.size(); ++i) top = std::max(top, b.y[i]), total += b.mass[i] * sim.def().gravity;
        double worst_now = 0, worst_avg = 0, worst_frame = 0;
        int checked = 0;
        for (int j = 0; j < fs.grid.ny; ++j) {
            const double y = fs.grid.y(j);
            if (y < kern.support() || y > top - kern.support()) continue;
            const double carried = -sum_of_row(fs("stress_yy"), j) * fs.grid.h;
            const double carried_avg = -sum_of_row(fa("stress_yy"), j) * fs.grid.h;
            double forces = 0, weight = 0;
            for (std::size_t i = 0; i < b.size(); ++i) {
                const double K = kernel_cdf(b.y[i] - y, kern);
                forces += b.fy[i] * K;
                weight += b.mass[i] * sim.def().gravity * K;
            }
            gtest::keep_worst(worst_now, std::fabs(carried - forces) / total);
            gtest::keep_worst(worst_avg, gtest::rel(carried_avg, weight));
            gtest::keep_worst(worst_frame, gtest::rel(carried, weight));
            ++checked;
            if (j % 8 == 0)
                BOOST_TEST_MESSAGE("  y " << y << ": -int sigma_yy dx " << carried << " (sum F_y K " << forces
                                          << "), averaged " << carried_avg << ", weight above " << weight);
        }
        BOOST_TEST_MESSAGE("shape::" << decltype(sim)::shape_type::name << " static bed (top " << top << ", KE/body "
                                     << sim.kinetic_energy_per_body() << "): " << checked
                                     << " heights; instant identity worst " << worst_now
                                     << " of the weight; time average vs weight worst " << worst_avg
                                     << " (one frame: " << worst_frame << ")");
        BOOST_TEST(checked > 10);
        BOOST_TEST(worst_now < 4e-6);
        BOOST_TEST(worst_avg < (decltype(sim)::one_circle ? 2e-2 : 2e-3));
    };
    check(box_bed<gf::shape::Disc>(0.0, 400, 20, 2.0, 0.0, 1e-5));
    check(box_bed<gf::shape::Mixture>(0.5, 400, 20, 2.0, 0.0, 1e-5));
}

// ---- kinematic fields -------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(granular_temperature_of_a_rigid_translation_is_zero) {
    // Every circle moves with (0.3, -0.2): v = that, T_g = 0, sigma_k = 0,
    // grad v = 0, Omega_fl = 0. tol: 1e-14 of |v|^2 (the one-pass form
    // (sum A |v|^2 W - phi |v|^2) / 2 phi cancels to rounding); a mean taken
    // with the wrong weights (or phi from the other sum) leaves O(|v|^2).
    TestCircles cs;
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> U(0, 1);
    for (int k = 0; k < 200; ++k) cs.add(-8 + 16 * U(rng), -8 + 16 * U(rng), 0.4 + 0.4 * U(rng), 0.3, -0.2, 1.5);
    CoarseGrain c(grid_def(-6, 6, -6, 6, 1.0));
    c.sample_frame(cs.view(), {});
    const auto fs = c.fields();
    BOOST_TEST(max_dev(fs("velocity", 0), 0.3) < 1e-14);
    BOOST_TEST(max_dev(fs("velocity", 1), -0.2) < 1e-14);
    BOOST_TEST(max_dev(fs("granular_temperature")) < 1e-14 * 0.13);
    BOOST_TEST(max_dev(fs("kinetic_stress_xx")) < 1e-14);
    BOOST_TEST(max_dev(fs("omega_fluct")) < 1e-13);
    BOOST_TEST(max_dev(fs("omega"), 1.5) < 1e-14);
    BOOST_TEST(max_dev(fs("grad_v_xy")) < 1e-12);
}

BOOST_AUTO_TEST_CASE(granular_temperature_of_three_circles_by_hand) {
    // Three circles near the point (0, 0), by hand: W_a from the kernel,
    // phi = sum A W, v = sum A v W / phi, T_g = sum A |v_a - v|^2 W / (2 phi),
    // sigma_k = -sum A (v_a - v)(v_a - v) W, Omega, Omega_fl. tol 1e-12
    // relative (rounding of a few sums): catches the factor 2 of T_g, the
    // sign of the kinetic stress, the spin's weights.
    TestCircles cs;
    cs.add(0.5, 0.2, 0.7, 1.0, 0.5, 2.0);
    cs.add(-0.8, 0.9, 0.5, -0.5, 0.2, -1.0);
    cs.add(0.3, -1.4, 0.6, 0.1, -0.9, 0.5);
    CoarseGrain c(grid_def(-2, 2, -2, 2, 1.0));
    c.sample_frame(cs.view(), {});
    const auto fs = c.fields();
    const cg::Kernel k{1.414, 3.0};
    double phi = 0, px = 0, py = 0, om = 0;
    std::vector<double> W(3), A(3);
    for (std::size_t a = 0; a < 3; ++a) {
        W[a] = k(0 - cs.x[a], 0 - cs.y[a]);
        A[a] = std::numbers::pi * cs.r[a] * cs.r[a];
        phi += A[a] * W[a];
        px += A[a] * cs.vx[a] * W[a];
        py += A[a] * cs.vy[a] * W[a];
        om += A[a] * cs.om[a] * W[a];
    }
    const double vx = px / phi, vy = py / phi, Om = om / phi;
    double tg = 0, kxy = 0, omfl = 0;
    for (std::size_t a = 0; a < 3; ++a) {
        const double dx = cs.vx[a] - vx, dy = cs.vy[a] - vy;
        tg += A[a] * (dx * dx + dy * dy) * W[a] / (2 * phi);
        kxy -= A[a] * dx * dy * W[a];
        omfl += A[a] * (cs.om[a] - Om) * (cs.om[a] - Om) * W[a] / phi;
    }
    const int i = 2, j = 2;  // the point (0, 0)
    BOOST_TEST_MESSAGE("by hand at (0, 0): phi " << phi << ", v (" << vx << ", " << vy << "), T_g " << tg
                                                 << ", sigma_k xy " << kxy << "; observer T_g "
                                                 << fs("granular_temperature")(i, j));
    BOOST_TEST(gtest::rel(fs("phi")(i, j), phi) < 1e-12);
    BOOST_TEST(gtest::rel(fs("velocity", 0)(i, j), vx) < 1e-12);
    BOOST_TEST(gtest::rel(fs("velocity", 1)(i, j), vy) < 1e-12);
    BOOST_TEST(gtest::rel(fs("granular_temperature")(i, j), tg) < 1e-12);
    BOOST_TEST(gtest::rel(fs("kinetic_stress_xy")(i, j), kxy) < 1e-12);
    BOOST_TEST(gtest::rel(fs("omega")(i, j), Om) < 1e-12);
    BOOST_TEST(gtest::rel(fs("omega_fluct")(i, j), omfl) < 1e-12);
}

BOOST_AUTO_TEST_CASE(circle_sums_match_a_direct_sum_at_every_point) {
    // Every field of the circles at every grid point, against the direct sums
    // over all circles of the file comment's formulas (std::exp, no
    // recurrences, no blocks). The grid (21 x 15 points at spacing 0.7) is no
    // multiple of 8 wide, and its circles' boxes of 13 columns span 2 or 3
    // aligned blocks of 8; many circles are out of reach or straddle the
    // grid's edges. tol: 1e-12 of each field's largest value (phi, v, Omega,
    // grad v: sums of ~50 terms, exp by Gaussian recurrences, ~1e-14); T_g,
    // Omega_fl and the kinetic stress, one-pass differences of sums, 1e-11 of
    // the largest |v|^2 or Omega^2 they cancel from. Points within 1e-9 of
    // phi_min are left out (the observer's test there can round either way).
    // Catches a block of a circle's box left out (the third block, or a
    // circle whose first block is two to the left of the block summed), a
    // table lane off by one, and the padding columns' weights.
    TestCircles cs;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> U(0, 1);
    for (int k = 0; k < 160; ++k)
        cs.add(-11 + 26 * U(rng), -9 + 20 * U(rng), 0.3 + 0.3 * U(rng), 2 * U(rng) - 1, 2 * U(rng) - 1,
               4 * U(rng) - 2);
    const CoarseGrainDef def = grid_def(-5.3, 8.7, -4, 5.8, 0.7);
    CoarseGrain c(def);
    c.sample_frame(cs.view(), {});
    const auto fs = c.fields();
    const auto& g = c.grid();
    BOOST_TEST(g.nx == 21);
    BOOST_TEST(g.ny == 15);
    const cg::Kernel k{def.width, def.cut};
    const double w2 = def.width * def.width, gf_ = k.gradient_factor();
    double worst[6] = {}, scale[6] = {};  // phi, v, Omega, grad v; T_g, Omega_fl + sigma_k (by their inputs)
    std::size_t compared = 0;
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            const double px_ = g.x(i), py_ = g.y(j);
            double phi = 0, gphx = 0, gphy = 0, mx = 0, my = 0, gmxx = 0, gmxy = 0, gmyx = 0, gmyy = 0, om = 0,
                   om2 = 0, sxx = 0, sxy = 0, syy = 0;
            for (std::size_t a = 0; a < cs.x.size(); ++a) {
                const double dx = px_ - cs.x[a], dy = py_ - cs.y[a];
                if ((dx * dx + dy * dy) / w2 >= def.cut * def.cut) continue;
                const double W = k.norm() * std::exp(-(dx * dx + dy * dy) / w2);
                const double A = std::numbers::pi * cs.r[a] * cs.r[a], gx = -2 * dx / w2 * W * gf_,
                             gy = -2 * dy / w2 * W * gf_;
                phi += A * W;
                gphx += A * gx;
                gphy += A * gy;
                mx += A * cs.vx[a] * W;
                my += A * cs.vy[a] * W;
                gmxx += A * cs.vx[a] * gx;
                gmxy += A * cs.vx[a] * gy;
                gmyx += A * cs.vy[a] * gx;
                gmyy += A * cs.vy[a] * gy;
                om += A * cs.om[a] * W;
                om2 += A * cs.om[a] * cs.om[a] * W;
                sxx += A * cs.vx[a] * cs.vx[a] * W;
                sxy += A * cs.vx[a] * cs.vy[a] * W;
                syy += A * cs.vy[a] * cs.vy[a] * W;
            }
            auto note = [&](int q, double got, double want, double sc) {
                gtest::keep_worst(worst[q], std::fabs(got - want));
                gtest::keep_worst(scale[q], sc);
            };
            note(0, fs("phi")(i, j), phi, std::fabs(phi));
            if (std::fabs(phi - def.phi_min) < 1e-9 || phi < def.phi_min) continue;
            ++compared;
            const double vx = mx / phi, vy = my / phi, Om = om / phi;
            note(1, fs("velocity", 0)(i, j), vx, std::fabs(vx));
            note(1, fs("velocity", 1)(i, j), vy, std::fabs(vy));
            note(2, fs("omega")(i, j), Om, std::fabs(Om));
            note(3, fs("grad_v_xx")(i, j), (gmxx - vx * gphx) / phi, std::fabs((gmxx - vx * gphx) / phi));
            note(3, fs("grad_v_xy")(i, j), (gmxy - vx * gphy) / phi, std::fabs((gmxy - vx * gphy) / phi));
            note(3, fs("grad_v_yx")(i, j), (gmyx - vy * gphx) / phi, std::fabs((gmyx - vy * gphx) / phi));
            note(3, fs("grad_v_yy")(i, j), (gmyy - vy * gphy) / phi, std::fabs((gmyy - vy * gphy) / phi));
            const double v2 = (sxx + syy) / phi;  // what T_g cancels from
            note(4, fs("granular_temperature")(i, j), std::max(0.0, 0.5 * (v2 - vx * vx - vy * vy)), v2);
            note(5, fs("omega_fluct")(i, j), std::max(0.0, om2 / phi - Om * Om), om2 / phi);
            note(5, fs("kinetic_stress_xy")(i, j), -(sxy - phi * vx * vy), std::fabs(sxy));
            note(5, fs("kinetic_stress_xx")(i, j), -(sxx - phi * vx * vx), std::fabs(sxx));
        }
    BOOST_TEST_MESSAGE("circle sums against direct sums, " << compared << " points with phi >= phi_min: phi "
                                                            << worst[0] << " of " << scale[0] << ", v " << worst[1]
                                                            << ", Omega " << worst[2] << ", grad v " << worst[3]
                                                            << ", T_g " << worst[4] << ", Omega_fl / sigma_k "
                                                            << worst[5]);
    BOOST_TEST(compared > 150u);
    BOOST_TEST(scale[0] > 0.3);
    for (int q = 0; q < 4; ++q) BOOST_TEST(worst[q] <= 1e-12 * scale[q]);
    for (int q = 4; q < 6; ++q) BOOST_TEST(worst[q] <= 1e-11 * scale[q]);
}

BOOST_AUTO_TEST_CASE(simple_shear_velocity_gradient_and_inertial_number) {
    // v_x = gamma y, v_y = 0 on a dense triangular lattice (radius 0.008, 5e5
    // circles: the lattice harmonics are damped to nothing, and the circles
    // crossing the cut circle as r_p moves, whose count fluctuates like a
    // lattice-point count, leave 5e-6 at radius 0.025 and 1e-6 or less here): grad v = [[0, gamma], [0, 0]], shear rate gamma.
    // tol 1e-6 (the requirement): catches the 1.1e-3 bias of the cut kernel's
    // gradient without gradient_factor(), a transposed gradient, v grad phi
    // left out (it is O(1) where phi varies... here phi is flat, so that term
    // is checked by the rigid translation with circles at random places).
    const double gamma = 0.37;
    TestCircles cs = triangular_lattice(0.008, -5.4, 5.4, -5.4, 5.4);
    for (std::size_t a = 0; a < cs.x.size(); ++a) cs.vx[a] = gamma * cs.y[a];
    CoarseGrainDef def = grid_def(-1, 1, -1, 1, 0.5);
    def.contact_stress = false;
    CoarseGrain c(def);
    c.sample_frame(cs.view(), {});
    const auto fs = c.fields();
    const double e_xy = max_dev(fs("grad_v_xy"), gamma) / gamma;
    double e_other = 0;  // (a NaN kept: gtest::keep_worst)
    for (const char* name : {"grad_v_xx", "grad_v_yx", "grad_v_yy"}) gtest::keep_worst(e_other, max_dev(fs(name)) / gamma);
    const double e_rate = max_dev(fs("shear_rate"), gamma) / gamma;
    BOOST_TEST_MESSAGE("simple shear on " << cs.x.size() << " circles: grad_v_xy relative error " << e_xy
                                          << ", other components " << e_other << ", shear rate " << e_rate);
    BOOST_TEST(e_xy < 1e-6);
    BOOST_TEST(e_other < 1e-6);
    BOOST_TEST(e_rate < 1e-6);
    // I = gamma_dot d / sqrt(P / rho): with a hand-built isotropic pressure
    // P0 (one leg per point would not be uniform; a pair of crossed legs at
    // every lattice site of a coarse lattice is): checked against the formula
    // from the observer's own P and gamma_dot, and their d (the mean diameter 0.016).
    CoarseGrainDef d2 = grid_def(-1, 1, -1, 1, 0.5);
    CoarseGrain c2(d2);
    std::vector<StressLeg> legs;
    for (double x = -8; x <= 8; x += 0.25)
        for (double y = -8; y <= 8; y += 0.25) {
            legs.push_back({x - 0.1, y, 0.2, 0.0, 1.0, 0.0});  // compressive: f along l (repulsive)
            legs.push_back({x, y - 0.1, 0.0, 0.2, 0.0, 1.0});
        }
    c2.sample_frame(cs.view(), legs);
    const auto f2 = c2.fields();
    const double P = f2("pressure")(2, 2), rate = f2("shear_rate")(2, 2);
    BOOST_TEST_MESSAGE("pressure " << P << " (expected 0.2 / 0.0625 = 3.2, relative error " << gtest::rel(P, 3.2)
                                   << "), shear rate " << rate << ", d " << c2.mean_diameter() << ", I "
                                   << f2("inertial_number")(2, 2) << " (relative error "
                                   << gtest::rel(f2("inertial_number")(2, 2), gamma * 0.016 / std::sqrt(3.2)) << ")");
    // f l per cell area, to the grid sum of the cut kernel along the legs:
    // measured 7.0e-6; bound 1e-5 (the hand-built legs' 2.5e-6 of the largest
    // component above, here on a lattice of legs; fixed, so the same on every
    // build). A normalisation off by 6e-5 fails (measured 6.9e-5).
    BOOST_TEST(gtest::rel(P, 0.2 / 0.0625) < 1e-5);
    BOOST_TEST(gtest::rel(c2.mean_diameter(), 0.016) < 1e-10);  // a sum of 5e5 diameters: rounding
    BOOST_TEST(gtest::rel(f2("inertial_number")(2, 2), rate * c2.mean_diameter() / std::sqrt(P)) < 1e-14);
    // I against gamma d / sqrt(3.2): P's error halved by the square root, and grad v's 6.8e-7
    BOOST_TEST(gtest::rel(f2("inertial_number")(2, 2), gamma * 0.016 / std::sqrt(3.2)) < 1e-5);
    // The mu(I) table: legs along x only give sigma = diag(-3.2, 0), so P =
    // 1.6, |tau| = 1.6, mu = 1, and I = gamma d / sqrt(P) = 4.68e-3 at every
    // point: all 25 points (phi = 0.907 > 0.5, shear rate > 0) in the bin of
    // log10 I = -2.33, [-2.5, -2.25). Tolerances: mu = |tau| / P, a ratio of
    // sums over the same legs, whose grid error is common to both: 1e-12
    // (round-off); I to 1e-5 as above (P's grid error halved, and the shear
    // rate's). Catches a wrong bin, mu taken from the wrong stress, points not
    // counted.
    CoarseGrain c3(d2);
    std::vector<StressLeg> xlegs;
    for (double x = -8; x <= 8; x += 0.25)
        for (double y = -8; y <= 8; y += 0.25) xlegs.push_back({x - 0.1, y, 0.2, 0.0, 1.0, 0.0});
    c3.sample_frame(cs.view(), xlegs);
    const auto table = c3.mu_of_i();
    const double i_expected = gamma * 0.016 / std::sqrt(1.6);
    std::size_t counted = 0;
    for (const auto& bin : table) {
        counted += bin.points;
        if (bin.points == 0) continue;
        BOOST_TEST_MESSAGE("mu(I) bin [" << bin.log10_i_lo << ", " << bin.log10_i_hi << "): " << bin.points
                                         << " points, I " << bin.i_mean << ", mu " << bin.mu_mean << " +- " << bin.mu_std);
        BOOST_TEST(bin.log10_i_lo <= std::log10(i_expected));
        BOOST_TEST(bin.log10_i_hi > std::log10(i_expected));
        BOOST_TEST_MESSAGE("  relative errors: mu " << gtest::rel(bin.mu_mean, 1.0) << ", I "
                                                   << gtest::rel(bin.i_mean, i_expected));
        BOOST_TEST(gtest::rel(bin.mu_mean, 1.0) < 1e-12);
        BOOST_TEST(gtest::rel(bin.i_mean, i_expected) < 1e-5);
    }
    BOOST_TEST(table.size() == 16u);
    BOOST_TEST(counted == c3.grid().size());
}

// ---- writers -------------------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(csv_and_vti_read_back) {
    // The fields of a small bed written and parsed back: the same numbers
    // bit for bit (shortest round-trip format), the same grid, one column or
    // DataArray per field (vectors with 3 components, z = 0).
    auto sim = box_bed<gf::shape::Mixture>(0.5, 60, 12, 1.0, 0.5);
    CoarseGrain c(grid_def(-7, 7, -1, 9, 1.0));
    c.sample(sim);
    const auto fs = c.fields();
    const std::string csv = gtest::temp_path("cg_fields.csv"), vti = gtest::temp_path("cg_fields.vti");
    gf::io::write_fields_csv(csv, fs);
    gf::io::write_fields_vti(vti, fs);
    const Table t = read_csv(csv);
    BOOST_TEST(t.header.at(0) == "x [d]");
    BOOST_TEST(t.header.at(1) == "y [d]");
    BOOST_TEST(t.rows.size() == fs.grid.size());
    std::size_t col = 2, mismatches = 0;
    for (const auto& f : fs.fields) {
        for (std::size_t k = 0; k < f.components.size(); ++k, ++col) {
            const std::string name = f.components.size() == 1 ? f.name : f.name + (k == 0 ? "_x" : "_y");
            BOOST_TEST(t.header.at(col) == name + " [" + f.unit + "]");
            for (std::size_t r = 0; r < t.rows.size(); ++r) {
                const int i = static_cast<int>(r % static_cast<std::size_t>(fs.grid.nx));
                const int j = static_cast<int>(r / static_cast<std::size_t>(fs.grid.nx));
                mismatches += t.rows[r].at(col) == f.components[k](i, j) ? 0 : 1;
                if (col == 2) mismatches += (t.rows[r][0] == fs.grid.x(i) && t.rows[r][1] == fs.grid.y(j)) ? 0 : 1;
            }
        }
    }
    BOOST_TEST(t.header.size() == col);
    BOOST_TEST(mismatches == 0u);
    std::ifstream is(vti);
    const std::string xml((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
    BOOST_TEST(xml.find("<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">") !=
               std::string::npos);
    BOOST_TEST(attribute(xml, "ImageData", "WholeExtent") == "0 14 0 10 0 0");
    BOOST_TEST(attribute(xml, "ImageData", "Origin") == "-7 -1 0");
    BOOST_TEST(attribute(xml, "ImageData", "Spacing") == "1 1 1");
    std::size_t vti_mismatches = 0;
    for (const auto& f : fs.fields) {
        int comps = 0;
        const std::vector<double> v = vti_array(xml, f.name, comps);
        BOOST_TEST(comps == (f.components.size() > 1 ? 3 : 1));
        BOOST_TEST(v.size() == fs.grid.size() * static_cast<std::size_t>(comps));
        for (std::size_t p = 0; p < fs.grid.size(); ++p) {
            const int i = static_cast<int>(p % static_cast<std::size_t>(fs.grid.nx));
            const int j = static_cast<int>(p / static_cast<std::size_t>(fs.grid.nx));
            for (int q = 0; q < comps; ++q) {
                const double expect = static_cast<std::size_t>(q) < f.components.size()
                                          ? f.components[static_cast<std::size_t>(q)](i, j)
                                          : 0.0;
                vti_mismatches += v.at(p * static_cast<std::size_t>(comps) + static_cast<std::size_t>(q)) == expect ? 0 : 1;
            }
        }
    }
    BOOST_TEST(vti_mismatches == 0u);
    std::remove(csv.c_str());
    std::remove(vti.c_str());
    gtest::expect_error([&] { gf::io::write_fields_csv("/nonexistent-dir/x.csv", fs); }, {"/nonexistent-dir/x.csv"});
}

// ---- in a simulation ------------------------------------------------------------------------------------------

BOOST_AUTO_TEST_CASE(frames_are_taken_every_sample_every_steps) {
    // In a simulation sampling every 100 steps, 2000 steps give 20 frames,
    // and the same fields, bit for bit, as an observer sampled by hand after
    // every 100th step: the frames are the force instants of those steps.
    auto bed = box_bed<gf::shape::Mixture>(0.5, 60, 12, 1.0, 0.5);
    CoarseGrainDef def = grid_def(-7, 7, -1, 9, 1.0);
    def.sample_every = 100;
    using Sim = gf::Simulation<gf::shape::Mixture, Law, Box, CoarseGrain>;
    std::vector<gf::BodyInit> init;
    const gf::Bodies& b = bed.bodies();
    for (std::size_t i = 0; i < b.size(); ++i)
        init.push_back({static_cast<gf::BodyKind>(b.kind[i]), b.x[i], b.y[i], b.theta[i], b.vx[i], b.vy[i], b.omega[i]});
    Sim sim(bed_def(), {}, bed.law(), bed.boundary(), init, CoarseGrain(def));
    CoarseGrain by_hand(def);
    for (int k = 0; k < 20; ++k) {
        sim.run(100);
        by_hand.sample(sim);
    }
    const CoarseGrain& o = sim.observer<CoarseGrain>();
    BOOST_TEST(o.frames() == 20u);
    const auto a = o.fields(), h = by_hand.fields();
    double diff = 0;
    for (std::size_t f = 0; f < a.fields.size(); ++f)
        for (std::size_t k = 0; k < a.fields[f].components.size(); ++k)
            gtest::keep_worst(diff, max_diff(a.fields[f].components[k], h.fields[f].components[k]));
    BOOST_TEST(diff == 0.0);
    BOOST_TEST(max_dev(a("phi")) > 0.3);  // the bed is on the grid
}
