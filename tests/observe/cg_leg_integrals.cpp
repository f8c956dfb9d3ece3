// The leg integrals alone (include/grainflow/observe/cg_leg_integrals.hpp)
// against the kernel's line integral (cg_kernel.hpp): one frame's contact
// stress planes, written by LegIntegrals::legs_of_rows for given rows, with
// no observer, accumulator or time average around them.
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <random>
#include <span>
#include <utility>
#include <vector>

#include <grainflow/observe/cg_kernel.hpp>
#include <grainflow/observe/cg_leg_integrals.hpp>

#include "support.hpp"

namespace cg = grainflow::observe::cg;
using grainflow::observe::Grid;
using grainflow::observe::StressLeg;

namespace {

constexpr double w = 1.414, cut = 3.0;  // the study's kernel

cg::GridLayout layout_of(double x0, double y0, double h, int nx, int ny) {
    return cg::GridLayout(Grid{x0, y0, h, nx, ny}, cg::Kernel{w, cut});
}

/// The four stress planes (xx, xy, yx, yy, plane_points() apart) after
/// legs_of_rows of `legs` for each row range in turn, with one LegWork as a
/// thread keeps its own; every value starts as `start` (rows no range
/// covers keep it).
std::vector<double> stress_of(const cg::GridLayout& g, std::span<const StressLeg> legs,
                              const std::vector<std::pair<int, int>>& ranges,
                              double start = std::numeric_limits<double>::quiet_NaN()) {
    std::vector<double> stress(4 * g.plane_points(), start);
    cg::LegWork work;
    for (const auto& [jlo, jhi] : ranges) cg::LegIntegrals::legs_of_rows(legs, jlo, jhi, g, stress.data(), work);
    return stress;
}

/// Point (i, j) of component q (0 xx, 1 xy, 2 yx, 3 yy).
double at(const cg::GridLayout& g, const std::vector<double>& stress, int q, int i, int j) {
    return stress[static_cast<std::size_t>(q) * g.plane_points() + static_cast<std::size_t>(j) * g.row_stride() +
                  static_cast<std::size_t>(i)];
}

struct Against {
    double worst = 0;  ///< the largest relative difference over the points the leg reaches
    int reached = 0;   ///< points with J > 0
    int wrong_zero = 0;  ///< points with J = 0 and a stress that is not exactly 0
};

/// Each grid point's four components against -f_a l_b norm J(r_p), J =
/// segment_integral_cut (cg_kernel.hpp) of the leg from the point.
Against against_the_line_integral(const cg::GridLayout& g, const StressLeg& leg) {
    const std::vector<double> stress = stress_of(g, std::span<const StressLeg>(&leg, 1), {{0, g.grid().ny}});
    const double norm = g.kernel().norm();
    Against a;
    for (int j = 0; j < g.grid().ny; ++j)
        for (int i = 0; i < g.grid().nx; ++i) {
            const double J = norm * cg::segment_integral_cut(g.grid().x(i) - leg.ax, g.grid().y(j) - leg.ay, leg.lx,
                                                             leg.ly, w, cut);
            const double ref[4] = {-leg.fx * leg.lx * J, -leg.fx * leg.ly * J, -leg.fy * leg.lx * J,
                                   -leg.fy * leg.ly * J};
            a.reached += J > 0 ? 1 : 0;
            for (int q = 0; q < 4; ++q) {
                const double got = at(g, stress, q, i, j);
                if (ref[q] == 0) {
                    a.wrong_zero += got == 0.0 ? 0 : 1;
                    continue;
                }
                gtest::keep_worst(a.worst, std::fabs(got - ref[q]) / std::fabs(ref[q]));
            }
        }
    return a;
}

/// A leg of length len (units of w) along the angle th, centred at (cx, cy) [d].
StressLeg leg_at(double len, double th, double cx = 0.37, double cy = -0.21) {
    double lx = len * w * std::cos(th), ly = len * w * std::sin(th);
    // the axes exactly: the strips of legs along the rows (hy = 0) and along the columns (hx = 0)
    if (std::fabs(std::sin(th)) < 1e-15) ly = 0;
    if (std::fabs(std::cos(th)) < 1e-15) lx = 0;
    return {cx - 0.5 * lx, cy - 0.5 * ly, lx, ly, 1.3, -0.4};
}

}  // namespace

BOOST_AUTO_TEST_CASE(half_sqrt_pi_is_the_double_nearest_sqrt_pi_over_2) {
    // the erf forms' factor: a literal, so checked against sqrt(pi)/2 in long
    // double (64-bit significand) rounded to double: exact equality (a digit
    // off in the literal is a different double, or the same one)
    BOOST_TEST(cg::half_sqrt_pi == static_cast<double>(std::sqrt(std::numbers::pi_v<long double>) / 2));
}

BOOST_AUTO_TEST_CASE(each_point_is_the_cut_line_integral_of_its_leg) {
    // Legs of 0 to 5 w in 16 directions (the axes among them: legs along the
    // rows and along the columns), off the grid's points. Inside, the leg
    // integrals take the 8-point Gauss rule (legs up to gl_max_len = 2 w) and
    // elsewhere in the capsule the erf form from their own tables; the
    // reference is the erf form of segment_integral_cut. tol 2e-9 relative
    // at every point the leg reaches: the Gauss rule's error is below 7e-10
    // up to 2 w (cg_kernel.hpp, gl8_s; gauss_rule_is_exact_where_the_leg_is_inside_the_cut
    // measures 4.6e-10), the erf difference's below 7e-10 (cut_interval);
    // a point given the rule whose cut circle the leg crosses is off by 1e-4
    // or more, a table off by a row or a column by 1e-2. Points the leg does
    // not reach must hold exactly 0 (never written).
    const cg::GridLayout g = layout_of(-9, -9, 0.5, 37, 37);
    double worst = 0;
    int legs = 0, reached = 0, wrong_zero = 0;
    for (double len : {0.0, 5e-9, 2e-8, 1e-3, 0.05, 0.3, 0.7071, 1.0, 1.6, 1.99, 2.0, 2.01, 3.0, 5.0})
        for (int d = 0; d < 17; ++d) {
            // 12 directions, the 4 axes, and one 1e-10 off the rows' direction
            const double th = d < 12 ? 2 * std::numbers::pi * d / 12 + 0.1 : d < 16 ? std::numbers::pi / 2 * (d - 12) : 1e-10;
            const Against a = against_the_line_integral(g, leg_at(len, th));
            gtest::keep_worst(worst, a.worst);
            reached += a.reached;
            wrong_zero += a.wrong_zero;
            ++legs;
        }
    BOOST_TEST_MESSAGE("leg integrals: " << legs << " legs, " << reached << " points reached, worst relative error "
                                         << worst);
    BOOST_TEST(reached > 50000);
    BOOST_TEST(wrong_zero == 0);
    BOOST_TEST(worst < 2e-9);
}

BOOST_AUTO_TEST_CASE(a_leg_wider_than_the_band_kernel_is_the_line_integral_too) {
    // A leg whose table is wider than 64 columns (20.9 d at spacing 0.25: 118
    // columns) goes row by row through the scalar strip, also in the AVX-512
    // build; so does one along the rows. Longer than gl_max_len: the erf form
    // at every point, against the same erf form (cg_kernel.hpp): tol 2e-9
    // relative, as above (the two round t and the erf tables' polynomials
    // differently, the AVX-512 ones by FMA: 2e-16 absolute, which the erf
    // difference over an interval of at least cut_short_interval magnifies to
    // below 7e-10: cut_interval). A strip too narrow, a column off by one or
    // the strip's ends (the line's crossings of |perp| = c) wrong leave points
    // out: a relative error of 1.
    const cg::GridLayout g = layout_of(-12, -8, 0.25, 97, 65);
    const StressLeg wide{-10.0, -3.0, 20.0, 6.0, 0.7, -1.1}, along_rows{-10.0, 0.3, 20.0, 0.0, 0.7, -1.1};
    const StressLeg nearly_along_rows{-10.0, 0.3, 20.0, 2e-9, 0.7, -1.1};  // hy = 1e-10
    for (const StressLeg& leg : {wide, along_rows, nearly_along_rows}) {
        const Against a = against_the_line_integral(g, leg);
        BOOST_TEST_MESSAGE("leg (" << leg.lx << ", " << leg.ly << "): " << a.reached << " points reached, worst "
                                   << a.worst);
        BOOST_TEST(a.reached > 3000);
        BOOST_TEST(a.wrong_zero == 0);
        BOOST_TEST(a.worst < 2e-9);
    }
}

BOOST_AUTO_TEST_CASE(any_split_of_the_rows_gives_the_same_bits) {
    // The threads' ranges of rows start anywhere (RowSplit moves them by the
    // threads' speeds) and bands start at a range's first row; a leg's tables
    // start at its own first row, so every point must get the same bits from
    // any split: exact equality. A range writes its own rows and no others
    // (the others keep the NaN they started with). A row table started at
    // the band's row instead of the leg's changes the rounding of the
    // recurrence and fails.
    const cg::GridLayout g = layout_of(-9, -9, 0.5, 37, 37);
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> U(0, 1);
    std::vector<StressLeg> legs;
    for (int k = 0; k < 400; ++k) {
        const double len = k % 40 == 0 ? 0.0 : (k % 7 == 0 ? 4.0 : 2.2) * U(rng);
        legs.push_back(leg_at(len, 2 * std::numbers::pi * U(rng), -11 + 22 * U(rng), -11 + 22 * U(rng)));
        legs.back().fx = U(rng) - 0.5;
        legs.back().fy = U(rng) - 0.5;
    }
    const int ny = g.grid().ny;
    const std::vector<double> whole = stress_of(g, legs, {{0, ny}});
    std::vector<std::pair<int, int>> each_row;
    for (int j = 0; j < ny; ++j) each_row.emplace_back(j, j + 1);
    const std::vector<std::vector<std::pair<int, int>>> splits = {
        {{0, 8}, {8, ny}}, {{0, 5}, {5, 6}, {6, 30}, {30, ny}}, {{0, 32}, {32, ny}}, {{20, ny}, {0, 20}}, each_row};
    for (const auto& split : splits) {
        const std::vector<double> parts = stress_of(g, legs, split);
        std::size_t differ = 0;
        for (std::size_t p = 0; p < whole.size(); ++p) differ += parts[p] == whole[p] ? 0 : 1;
        BOOST_TEST(differ == 0u, differ << " values differ with a split into " << split.size() << " ranges");
    }
    // rows 5 .. 29 only: exactly those rows written
    const std::vector<double> some = stress_of(g, legs, {{5, 30}});
    int nan_inside = 0, written_outside = 0;
    for (int q = 0; q < 4; ++q)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < g.grid().nx; ++i) {
                const bool nan = std::isnan(at(g, some, q, i, j));
                if (j >= 5 && j < 30) nan_inside += nan ? 1 : 0;
                else written_outside += nan ? 0 : 1;
            }
    BOOST_TEST(nan_inside == 0);
    BOOST_TEST(written_outside == 0);
    double largest = 0;
    for (double v : whole) gtest::keep_worst(largest, std::fabs(v));
    BOOST_TEST(largest > 0.1);  // the legs do reach the grid
}

BOOST_AUTO_TEST_CASE(the_legs_of_a_contact_run_from_b_to_a) {
    // append_legs: the branch path from b's body's centre of mass through the
    // contact point to a's (each leg pointing towards a's body), one leg from
    // b's centre to a's for one-circle bodies, one from the contact point to
    // a's centre for a wall; none for a record that does not touch. Exact:
    // the legs are the records' own differences.
    grainflow::ContactRecord r;
    r.touching = true;
    r.px = 1.25;
    r.py = -0.5;
    r.branch_ax = 0.375;  // p - X_a: X_a = (0.875, -1.0)
    r.branch_ay = 0.5;
    r.branch_bx = -0.25;  // p - X_b: X_b = (1.5, -0.75)
    r.branch_by = 0.25;
    r.fx = 0.7;
    r.fy = -0.2;
    std::vector<StressLeg> legs;
    grainflow::observe::append_legs(r, false, legs);
    BOOST_TEST_REQUIRE(legs.size() == 2u);
    BOOST_TEST(legs[0].ax == 1.5);  // X_b
    BOOST_TEST(legs[0].ay == -0.75);
    BOOST_TEST(legs[0].ax + legs[0].lx == r.px);  // to the contact point
    BOOST_TEST(legs[0].ay + legs[0].ly == r.py);
    BOOST_TEST(legs[1].ax == r.px);
    BOOST_TEST(legs[1].ay == r.py);
    BOOST_TEST(legs[1].ax + legs[1].lx == 0.875);  // to X_a
    BOOST_TEST(legs[1].ay + legs[1].ly == -1.0);
    BOOST_TEST(legs[0].fx == 0.7);
    BOOST_TEST(legs[1].fy == -0.2);
    legs.clear();
    grainflow::observe::append_legs(r, true, legs);
    BOOST_TEST_REQUIRE(legs.size() == 1u);
    BOOST_TEST(legs[0].ax == 1.5);
    BOOST_TEST(legs[0].ax + legs[0].lx == 0.875);
    BOOST_TEST(legs[0].ay + legs[0].ly == -1.0);
    legs.clear();
    r.key.wall = true;
    grainflow::observe::append_legs(r, false, legs);
    BOOST_TEST_REQUIRE(legs.size() == 1u);
    BOOST_TEST(legs[0].ax == r.px);
    BOOST_TEST(legs[0].ax + legs[0].lx == 0.875);
    legs.clear();
    r.touching = false;
    grainflow::observe::append_legs(r, false, legs);
    BOOST_TEST(legs.empty());
}
