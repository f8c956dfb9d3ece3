// The coarse-graining grid alone (include/grainflow/observe/cg_grid.hpp,
// cg_def.hpp): how many points a definition gives, which columns and rows a
// circle or leg reaches, the padded rows, the columns' x and the stream's
// point lookup. Every check is exact (integers, or the same arithmetic).
#define BOOST_TEST_MODULE cg_parts
#include <boost/test/unit_test.hpp>
#include <cmath>
#include <cstddef>
#include <random>
#include <set>

#include <grainflow/observe/cg_def.hpp>
#include <grainflow/observe/cg_grid.hpp>

namespace cg = grainflow::observe::cg;
using grainflow::observe::CoarseGrainDef;
using grainflow::observe::Grid;

namespace {

/// The layout of the points x0 + i h, y0 + j h (i < nx, j < ny), kernel (w, c).
cg::GridLayout layout_of(double x0, double y0, double h, int nx, int ny, double w = 1.414, double c = 3.0) {
    return cg::GridLayout(Grid{x0, y0, h, nx, ny}, cg::Kernel{w, c});
}

/// Whether some grid coordinate lo + k h (k < n) lies within 1e-9 of `edge`:
/// there the rounding of (edge - lo) / h may put the point on either side,
/// and the brute-force count below could disagree by rounding alone.
bool near_a_point(double edge, double lo, double h, int n) {
    const double k = std::round((edge - lo) / h);
    return k >= -1 && k <= n && std::fabs(lo + k * h - edge) < 1e-9;
}

}  // namespace

BOOST_AUTO_TEST_CASE(a_definition_gives_its_points_both_ends_included) {
    // the study's lateral grid: 88 x 148 (docs/physics.md, "Coarse-graining")
    {
        const auto [nx, ny] = cg::grid_points(CoarseGrainDef::lateral_study());
        BOOST_TEST(nx == 88.0);
        BOOST_TEST(ny == 148.0);
    }
    BOOST_TEST(cg::grid_points(CoarseGrainDef::two_orifice_study()).first == 138.0);
    // an end a whole number of spacings away, up to rounding, is a point:
    // 0.3 / 0.1 is 2.9999999999999996 in doubles (4 points, not 3), and
    // 0.7 / 0.1 is 6.999999999999999 (8, not 7)
    BOOST_TEST((0.3 - 0.0) / 0.1 < 3.0);
    BOOST_TEST(cg::points_along(0.0, 0.3, 0.1) == 4.0);
    BOOST_TEST(cg::points_along(0.0, 0.7, 0.1) == 8.0);
    // an end between two points is not one
    BOOST_TEST(cg::points_along(0.0, 1.05, 0.5) == 3.0);
    BOOST_TEST(cg::points_along(-1.0, 1.0, 3.0) == 1.0);
}

BOOST_AUTO_TEST_CASE(the_caps_of_a_definition_are_checked) {
    auto refused = [](auto change) {
        CoarseGrainDef d;
        change(d);
        try {
            cg::check(d);
        } catch (const grainflow::error&) {
            return true;
        }
        return false;
    };
    // each cap itself is accepted, the next representable value beyond it refused
    BOOST_TEST(!refused([](auto& d) { d.cut = cg::max_cut; }));
    BOOST_TEST(refused([](auto& d) { d.cut = std::nextafter(cg::max_cut, 7.0); }));
    BOOST_TEST(!refused([](auto& d) { d.phi_min = cg::max_phi_min; }));
    BOOST_TEST(refused([](auto& d) { d.phi_min = std::nextafter(cg::max_phi_min, 1.0); }));
    BOOST_TEST(!refused([](auto& d) { d.i_bins = cg::max_i_bins; }));
    BOOST_TEST(refused([](auto& d) { d.i_bins = cg::max_i_bins + 1; }));
    // 10^4 x 10^4 points is the cap; one more column is too many
    BOOST_TEST(!refused([](auto& d) {
        d.x0 = d.y0 = 0;
        d.x1 = d.y1 = 9999;
    }));
    BOOST_TEST(refused([](auto& d) {
        d.x0 = d.y0 = 0;
        d.x1 = 10000;
        d.y1 = 9999;
    }));
}

BOOST_AUTO_TEST_CASE(padded_rows_hold_whole_blocks_of_8_columns) {
    for (int nx : {1, 7, 8, 9, 88, 138}) {
        const cg::GridLayout g = layout_of(-3.25, 1.5, 0.5, nx, 5);
        const std::size_t stride = g.row_stride();
        BOOST_TEST(stride % 8 == 0u);
        BOOST_TEST(stride >= static_cast<std::size_t>(nx));
        BOOST_TEST(stride < static_cast<std::size_t>(nx) + 8);
        BOOST_TEST(g.plane_points() == stride * 5);
        // the columns' x, padding included, are the grid's x(i) (bit for bit:
        // the circle sums' dx must be the one of a direct sum), and in units
        // of w the same times 1/w
        BOOST_TEST(g.column_x().size() == stride);
        BOOST_TEST(g.column_x_in_w().size() == stride);
        for (std::size_t i = 0; i < stride; ++i) {
            BOOST_TEST(g.column_x()[i] == g.grid().x(static_cast<int>(i)));
            BOOST_TEST(g.column_x_in_w()[i] == g.grid().x(static_cast<int>(i)) * (1.0 / 1.414));
        }
    }
    // blocks_of: the distinct blocks i / 8 of the columns i0 .. i0 + ni - 1
    for (int i0 = 0; i0 < 40; ++i0)
        for (int ni = 1; ni < 40; ++ni) {
            std::set<int> blocks;
            for (int i = i0; i < i0 + ni; ++i) blocks.insert(i / 8);
            BOOST_TEST(cg::GridLayout::blocks_of(i0, ni) == static_cast<int>(blocks.size()));
        }
}

BOOST_AUTO_TEST_CASE(columns_and_rows_in_reach_are_those_within_the_support) {
    // Boxes [xlo, xhi] x [ylo, yhi] in and around a grid of 23 x 17 points:
    // columns_of must give exactly the columns whose x is within the
    // kernel's support c w of [xlo, xhi] (an interval: first and count),
    // rows_of the rows likewise (first and last, last < first when none);
    // a box that reaches_grid says is out of reach must have no column or no
    // row. A column one off at either end (a ceil for a floor, the support
    // left out) fails.
    const cg::GridLayout g = layout_of(-4.0, 2.5, 0.7, 23, 17);
    const double r = g.kernel().support();
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> X(-14.0, 25.0), Y(-9.0, 26.0), Len(0.0, 6.0);
    int checked = 0, in_reach = 0;
    for (int k = 0; k < 20000; ++k) {
        const double xlo = X(rng), xhi = xlo + (k % 3 == 0 ? 0.0 : Len(rng));
        const double ylo = Y(rng), yhi = ylo + (k % 3 == 0 ? 0.0 : Len(rng));
        if (near_a_point(xlo - r, g.grid().x0, g.grid().h, g.grid().nx) ||
            near_a_point(xhi + r, g.grid().x0, g.grid().h, g.grid().nx) ||
            near_a_point(ylo - r, g.grid().y0, g.grid().h, g.grid().ny) ||
            near_a_point(yhi + r, g.grid().y0, g.grid().h, g.grid().ny))
            continue;
        ++checked;
        int first = -1, count = 0;
        for (int i = 0; i < g.grid().nx; ++i)
            if (g.grid().x(i) >= xlo - r && g.grid().x(i) <= xhi + r) {
                if (first < 0) first = i;
                ++count;
            }
        int i0 = -7, ni = -7;
        g.columns_of(xlo, xhi, i0, ni);
        BOOST_TEST(ni == count);
        if (count > 0) BOOST_TEST(i0 == first);
        int j_first = -1, j_last = -2;
        for (int j = 0; j < g.grid().ny; ++j)
            if (g.grid().y(j) >= ylo - r && g.grid().y(j) <= yhi + r) {
                if (j_first < 0) j_first = j;
                j_last = j;
            }
        int j0 = -7, j1 = -7;
        g.rows_of(ylo, yhi, j0, j1);
        if (j_first >= 0) {
            BOOST_TEST(j0 == j_first);
            BOOST_TEST(j1 == j_last);
        } else {
            BOOST_TEST(j1 < j0);
        }
        const bool reached = count > 0 && j_first >= 0;
        in_reach += reached ? 1 : 0;
        if (!g.reaches_grid(xlo, xhi, ylo, yhi)) BOOST_TEST(!reached);
        if (reached) BOOST_TEST(g.reaches_grid(xlo, xhi, ylo, yhi));
        // a disc of radius 0 is its centre's box; one of radius R the box grown by R
        if (k % 3 == 0) {
            const double big = 1e300;
            BOOST_TEST(g.disc_reaches(xlo, ylo, 0.0, -big, big) == g.reaches_grid(xlo, xlo, ylo, ylo));
            BOOST_TEST(g.disc_reaches(xlo, ylo, 0.8, -big, big) ==
                       g.reaches_grid(xlo - 0.8, xlo + 0.8, ylo - 0.8, ylo + 0.8));
            // and within a thread's rows' y range grown by the reach only
            BOOST_TEST(!g.disc_reaches(xlo, ylo, 0.8, ylo + 0.81, big));
            BOOST_TEST(!g.disc_reaches(xlo, ylo, 0.8, -big, ylo - 0.81));
        }
    }
    BOOST_TEST_MESSAGE("columns and rows: " << checked << " boxes, " << in_reach << " in reach");
    BOOST_TEST(checked > 19000);
    BOOST_TEST(in_reach > 3000);
    BOOST_TEST(in_reach < checked - 3000);
}

BOOST_AUTO_TEST_CASE(a_stream_point_is_found_from_its_position) {
    // PointOf: the point first + row stride + col of a position col steps
    // right of x0 and row steps above uy0 (steps of the grid in units of w),
    // whatever the rounding of the positions (they come from sums).
    const double step = 0.5 / 1.414, x0 = -2.375, uy0 = 0.8125;
    const cg::PointOf at{x0, uy0, 1.0 / step, 123, 40};
    for (int row = 0; row < 32; ++row)
        for (int col = 0; col < 64; ++col) {
            const double x = (x0 + col * step) * (1 + 1e-13), uy = uy0 + row * step - 1e-12;
            BOOST_TEST(at(x, uy) == 123u + static_cast<std::size_t>(row) * 40u + static_cast<std::size_t>(col));
        }
}
