#pragma once
// The fill's cell grid (fill.hpp's random placement, fill/bed_stats.hpp).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "../boundary/boundary.hpp"

namespace grainflow::fill::detail {

/// A uniform grid of cells over a rectangle, each cell a linked list of items
/// (head/next indices): insertion O(1), a 3 x 3 neighbourhood query O(items near).
///
/// Not the neighbour lists' grid (neighbor::CellGrid, neighbor/verlet_list.hpp):
/// random sequential placement inserts each body's circles as it is placed
/// and queries between insertions, where that grid is a counting sort of a
/// finished set; and bed_stats visits a cell's items newest first, the order
/// in which it meets a body's neighbours and sums their bond angles, so that
/// psi6 keeps its bits.
class InsertionGrid {
public:
    InsertionGrid(const boundary::Rect& r, double cell) : x0_(r.x_min), y0_(r.y_min), inv_(1.0 / cell) {
        nx_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(r.width() * inv_)));
        ny_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(r.height() * inv_)));
        head_.assign(static_cast<std::size_t>(nx_ * ny_), -1);
    }
    std::int64_t cx(double x) const {
        return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((x - x0_) * inv_)), 0, nx_ - 1);
    }
    std::int64_t cy(double y) const {
        return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((y - y0_) * inv_)), 0, ny_ - 1);
    }
    void insert(double x, double y, std::int64_t item) {
        const auto c = static_cast<std::size_t>(cy(y) * nx_ + cx(x));
        if (static_cast<std::size_t>(item) >= next_.size()) next_.resize(static_cast<std::size_t>(item) + 1, -1);
        next_[static_cast<std::size_t>(item)] = head_[c];
        head_[c] = item;
    }
    /// f(item) for the items of the 3 x 3 cells around (x, y); stops early when f returns false.
    template <class F>
    bool visit(double x, double y, F&& f) const {
        const std::int64_t i = cx(x), j = cy(y);
        for (std::int64_t b = std::max<std::int64_t>(0, j - 1); b <= std::min(ny_ - 1, j + 1); ++b)
            for (std::int64_t a = std::max<std::int64_t>(0, i - 1); a <= std::min(nx_ - 1, i + 1); ++a)
                for (std::int64_t k = head_[static_cast<std::size_t>(b * nx_ + a)]; k >= 0;
                     k = next_[static_cast<std::size_t>(k)])
                    if (!f(k)) return false;
        return true;
    }

private:
    double x0_, y0_, inv_;
    std::int64_t nx_ = 1, ny_ = 1;
    std::vector<std::int64_t> head_, next_;
};

}  // namespace grainflow::fill::detail
