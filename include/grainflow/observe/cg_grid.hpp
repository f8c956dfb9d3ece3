#pragma once
// cg::GridLayout: the coarse-graining grid as observe::CoarseGrain lays out
// its per-frame planes (docs/architecture.md, "Coarse-graining observer"):
// the grid points (field_set.hpp's Grid), the kernel whose reach decides
// which columns and rows a circle or leg touches, the planes' rows padded to
// a multiple of 8 points (aligned blocks of 8 columns), and the columns' x;
// and two helpers of the leg integrals' bands (band_rows, PointOf).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "cg_kernel.hpp"
#include "field_set.hpp"

namespace grainflow::observe::cg {

/// The relative slack of points_along: an end that is a whole number of
/// spacings from the start up to rounding is a point (0.3 / 0.1 is
/// 2.9999999999999996 in doubles, and x = 0, 0.1, 0.2, 0.3 are 4 points); far
/// above the rounding of one division (1.1e-16), far below a spacing's
/// fraction that a scene would mean (a grid of 1e8 points along one axis
/// moves its end by 1e-4 spacings).
inline constexpr double grid_end_slack = 1e-12;

/// The points along one axis from lo to hi at spacing h, both ends included
/// (as a double: before any cap on the grid's size is checked).
inline double points_along(double lo, double hi, double h) {
    return std::floor((hi - lo) / h * (1 + grid_end_slack)) + 1;
}

/// The grid rows of a band of the legs' lists (leg integrals: a band holds
/// most legs whole; larger bands were no faster on the study's grid:
/// CHANGELOG.md).
inline constexpr int band_rows = 32;

/// Where a stream point of a leg in a band is: point first + row stride + col,
/// col = (x - x0) / step and row = (uy - uy0) / step (whole numbers, rounded).
struct PointOf {
    double x0, uy0, inv_step;
    std::size_t first, stride;
    std::size_t operator()(double x, double uy) const {
        return first + static_cast<std::size_t>(std::nearbyint((uy - uy0) * inv_step)) * stride +
               static_cast<std::size_t>(std::nearbyint((x - x0) * inv_step));
    }
};

/// The grid, its kernel, and the planes' layout: point (i, j) of a plane is
/// at j row_stride() + i, a plane has plane_points() points.
class GridLayout {
public:
    GridLayout() = default;
    GridLayout(const Grid& grid, const Kernel& kernel) : grid_(grid), kernel_(kernel) {
        const double r = kernel_.support();
        reach_ = {grid_.x0 - r, grid_.x(grid_.nx - 1) + r, grid_.y0 - r, grid_.y(grid_.ny - 1) + r};
        column_x_.resize(row_stride());
        column_x_in_w_.resize(row_stride());
        for (std::size_t i = 0; i < column_x_.size(); ++i) {
            column_x_[i] = grid_.x(static_cast<int>(i));
            column_x_in_w_[i] = grid_.x(static_cast<int>(i)) * (1.0 / kernel_.w);
        }
    }

    const Grid& grid() const { return grid_; }
    const Kernel& kernel() const { return kernel_; }

    /// The planes' row stride: nx rounded up to a multiple of 8 (whole aligned
    /// blocks of 8 columns).
    std::size_t row_stride() const { return (static_cast<std::size_t>(grid_.nx) + 7) & ~static_cast<std::size_t>(7); }
    /// The aligned blocks of 8 columns that hold columns i0 .. i0 + ni - 1.
    static int blocks_of(int i0, int ni) { return (i0 + ni + 7) / 8 - i0 / 8; }
    /// The points of a plane: row_stride() ny.
    std::size_t plane_points() const { return row_stride() * static_cast<std::size_t>(grid_.ny); }

    /// Whether the box [xlo, xhi] x [ylo, yhi] comes within the kernel's reach
    /// of the grid (reach_: the grid's extent grown by it, set at construction);
    /// a cheap test before columns_of and rows_of.
    bool reaches_grid(double xlo, double xhi, double ylo, double yhi) const {
        return xhi >= reach_[0] && xlo <= reach_[1] && yhi >= reach_[2] && ylo <= reach_[3];
    }
    /// Whether the disc of radius r at (x, y) comes within the kernel's reach
    /// of the grid and of the y range [ylo, yhi] (a thread's rows, grown by
    /// the reach).
    bool disc_reaches(double x, double y, double r, double ylo, double yhi) const {
        return y + r >= ylo && y - r <= yhi && reaches_grid(x - r, x + r, y - r, y + r);
    }

    /// The columns whose x is within the kernel's support c w of [xlo, xhi]:
    /// i0 .. i0 + ni - 1 (ni = 0: none).
    void columns_of(double xlo, double xhi, int& i0, int& ni) const {
        const double r = kernel_.support();
        const double a = std::ceil((xlo - r - grid_.x0) / grid_.h), b = std::floor((xhi + r - grid_.x0) / grid_.h);
        const double lo = std::max(a, 0.0), hi = std::min(b, static_cast<double>(grid_.nx - 1));
        i0 = static_cast<int>(lo);
        ni = hi >= lo ? static_cast<int>(hi - lo) + 1 : 0;
    }
    /// The rows whose y is within the support of [ylo, yhi]: j0 .. j1 (j1 < j0: none).
    void rows_of(double ylo, double yhi, int& j0, int& j1) const {
        const double r = kernel_.support();
        const double a = std::ceil((ylo - r - grid_.y0) / grid_.h), b = std::floor((yhi + r - grid_.y0) / grid_.h);
        j0 = static_cast<int>(std::max(a, 0.0));
        j1 = static_cast<int>(std::min(b, static_cast<double>(grid_.ny - 1)));
    }

    /// The grid columns' x(i), i < row_stride() (the padding's too: the
    /// circle sums read whole blocks of 8).
    const std::vector<double>& column_x() const { return column_x_; }
    /// The same in units of w (the leg integrals').
    const std::vector<double>& column_x_in_w() const { return column_x_in_w_; }

private:
    Grid grid_;
    Kernel kernel_;
    std::array<double, 4> reach_{};       ///< the grid's x0, x1, y0, y1 grown by the kernel's reach
    std::vector<double> column_x_;        ///< column_x()
    std::vector<double> column_x_in_w_;   ///< column_x_in_w()
};

}  // namespace grainflow::observe::cg
