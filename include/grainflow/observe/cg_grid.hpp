#pragma once
// cg::GridLayout: the coarse-graining grid as observe::CoarseGrain lays out
// its per-frame planes (docs/architecture.md, "Coarse-graining observer"):
// the grid points (field_set.hpp's Grid), the kernel whose reach decides
// which columns and rows a circle or leg touches, the planes' rows padded to
// a multiple of 8 points (aligned blocks of 8 columns), and the columns' x.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "cg_kernel.hpp"
#include "field_set.hpp"

namespace grainflow::observe::cg {

/// The points along one axis from lo to hi at spacing h, both ends included
/// (as a double: before any cap on the grid's size is checked).
inline double points_along(double lo, double hi, double h) { return std::floor((hi - lo) / h * (1 + 1e-12)) + 1; }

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

class GridLayout {
public:
    GridLayout() = default;
    GridLayout(const Grid& grid, const Kernel& kernel) : grid_(grid), kernel_(kernel) {
        const double r = kernel_.support();
        reach_ = {grid_.x0 - r, grid_.x(grid_.nx - 1) + r, grid_.y0 - r, grid_.y(grid_.ny - 1) + r};
        colx_.resize(stride());
        colxw_.resize(stride());
        for (std::size_t i = 0; i < colx_.size(); ++i) {
            colx_[i] = grid_.x(static_cast<int>(i));
            colxw_[i] = grid_.x(static_cast<int>(i)) * (1.0 / kernel_.w);
        }
    }

    const Grid& grid() const { return grid_; }
    const Kernel& kernel() const { return kernel_; }

    /// The stress planes' row stride: nx rounded up to a multiple of 8.
    std::size_t stride() const { return (static_cast<std::size_t>(grid_.nx) + 7) & ~static_cast<std::size_t>(7); }
    /// The aligned blocks of 8 columns that hold columns i0 .. i0 + ni - 1.
    static int blocks_of(int i0, int ni) { return (i0 + ni + 7) / 8 - i0 / 8; }
    std::size_t stress_plane() const { return stride() * static_cast<std::size_t>(grid_.ny); }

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

    void columns_of(double xlo, double xhi, int& i0, int& ni) const {
        const double r = kernel_.support();
        const double a = std::ceil((xlo - r - grid_.x0) / grid_.h), b = std::floor((xhi + r - grid_.x0) / grid_.h);
        const double lo = std::max(a, 0.0), hi = std::min(b, static_cast<double>(grid_.nx - 1));
        i0 = static_cast<int>(lo);
        ni = hi >= lo ? static_cast<int>(hi - lo) + 1 : 0;
    }
    void rows_of(double ylo, double yhi, int& j0, int& j1) const {
        const double r = kernel_.support();
        const double a = std::ceil((ylo - r - grid_.y0) / grid_.h), b = std::floor((yhi + r - grid_.y0) / grid_.h);
        j0 = static_cast<int>(std::max(a, 0.0));
        j1 = static_cast<int>(std::min(b, static_cast<double>(grid_.ny - 1)));
    }

    /// The grid columns' x, padded to stride() (circle sums).
    const std::vector<double>& colx() const { return colx_; }
    /// The same in units of w (leg integrals).
    const std::vector<double>& colxw() const { return colxw_; }

private:
    Grid grid_;
    Kernel kernel_;
    std::array<double, 4> reach_{};  ///< the grid's x0, x1, y0, y1 grown by the kernel's reach
    std::vector<double> colx_;       // the grid columns' x, padded to stride() (add_circles)
    std::vector<double> colxw_;      // the same in units of w (legs_of_rows)
};

}  // namespace grainflow::observe::cg
