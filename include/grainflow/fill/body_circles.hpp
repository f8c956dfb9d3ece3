#pragma once
// A body of the fill as its circles: its area, its geometry at a scale, and
// its circles' centres at a position and orientation (fill.hpp, fill/bed_stats.hpp).
#include <cmath>
#include <cstddef>
#include <numbers>

#include "../shape/shape.hpp"

namespace grainflow::fill::detail {

/// Area of a body: the sum of its circles' areas (its circles do not overlap:
/// exact for the disc and the touching dumbbell).
inline double body_area(const BodyGeometry& g) {
    double a = 0;
    for (int c = 0; c < g.n_circles; ++c)
        a += std::numbers::pi * g.radius[static_cast<std::size_t>(c)] * g.radius[static_cast<std::size_t>(c)];
    return a;
}

/// A kind's geometry at a body's scale s: offsets and radii times s (s = 1: the same bits).
inline BodyGeometry scaled(BodyGeometry g, double s) {
    for (int c = 0; c < g.n_circles; ++c) {
        const auto cc = static_cast<std::size_t>(c);
        g.offset_x[cc] *= s;
        g.offset_y[cc] *= s;
        g.radius[cc] *= s;
    }
    g.bounding_radius *= s;
    g.mass *= s * s;
    g.inertia *= (s * s) * (s * s);
    return g;
}

/// Circle centres of a body placed at (x, y, theta).
template <class F>
void for_each_circle(const BodyGeometry& g, double x, double y, double theta, F&& f) {
    const double c = std::cos(theta), s = std::sin(theta);
    for (int k = 0; k < g.n_circles; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        f(x + c * g.offset_x[kk] - s * g.offset_y[kk], y + s * g.offset_x[kk] + c * g.offset_y[kk], g.radius[kk]);
    }
}

}  // namespace grainflow::fill::detail
