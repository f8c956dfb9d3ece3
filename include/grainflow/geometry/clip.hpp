#pragma once
// Exact areas of a disc clipped by half-planes and axis-aligned rectangles
// (area fractions of regions: observe::RegionStats, fill::bed_stats).
//
// Everything is built from one primitive, P(x) = integral_0^x sqrt(r^2 - t^2) dt
// = (x sqrt(r^2 - x^2) + r^2 asin(x/r)) / 2, the area under a quarter circle.
// The disc centred at the origin, cut to the quadrant {x <= u, y <= v}, has
//   u, v >= 0:  pi r^2 - cap(u) - cap(v) + corner(u, v)   (inclusion-exclusion),
//               cap(a) = pi r^2 / 2 - 2 P(a)     (the part beyond the line x = a),
//               corner(a, b) = P(x_b) - P(a) - b (x_b - a), x_b = sqrt(r^2 - b^2),
//                              the part with x > a and y > b (0 if a^2 + b^2 >= r^2);
//   u < 0:      half_plane(v) - quadrant(-u, v)   (mirror x -> -x);
//   v < 0:      half_plane(u) - quadrant(u, -v).
// A rectangle is four quadrants by inclusion-exclusion. Every term is O(r^2),
// so the round-off is O(eps r^2) whatever the rectangle's size; infinite
// bounds are allowed (a band, a half-plane). No sampling, no polygonisation:
// the area of a circle cut by an edge or a corner is exact to rounding.
#include <algorithm>
#include <cmath>
#include <numbers>

namespace grainflow::geometry {

namespace detail {
/// integral_0^x sqrt(r^2 - t^2) dt, x clamped to [-r, r].
inline double quarter_primitive(double x, double r) {
    const double u = std::clamp(x / r, -1.0, 1.0);
    return 0.5 * r * r * (u * std::sqrt(std::max(0.0, 1 - u * u)) + std::asin(u));
}
}  // namespace detail

/// Area of the disc of radius r centred at the origin with x <= u (the same
/// for y <= v by symmetry). u may be infinite.
inline double disc_area_left_of(double u, double r) {
    if (u <= -r) return 0.0;
    if (u >= r) return std::numbers::pi * r * r;
    return 0.5 * std::numbers::pi * r * r + 2 * detail::quarter_primitive(u, r);
}

/// Area of the disc (centre height y, radius r) below the line y = h.
inline double disc_area_below(double y, double r, double h) { return disc_area_left_of(h - y, r); }

/// Area of the disc of radius r centred at the origin with x <= u and y <= v.
inline double disc_quadrant_area(double u, double v, double r) {
    if (u <= -r || v <= -r) return 0.0;
    if (u < 0) return disc_area_left_of(v, r) - disc_quadrant_area(-u, v, r);
    if (v < 0) return disc_area_left_of(u, r) - disc_quadrant_area(u, -v, r);
    const double cap_u = disc_area_left_of(-u, r), cap_v = disc_area_left_of(-v, r);  // parts beyond x = u, y = v
    double corner = 0;
    if (u * u + v * v < r * r) {
        const double xb = std::sqrt(r * r - v * v);
        corner = detail::quarter_primitive(xb, r) - detail::quarter_primitive(u, r) - v * (xb - u);
    }
    return std::max(0.0, std::numbers::pi * r * r - cap_u - cap_v + corner);
}

/// Area of the disc (centre (cx, cy), radius r) inside the rectangle
/// [x0, x1] x [y0, y1] (bounds may be infinite; an empty rectangle gives 0).
inline double circle_rect_area(double cx, double cy, double r, double x0, double x1, double y0, double y1) {
    if (!(x1 > x0) || !(y1 > y0) || !(r > 0)) return 0.0;
    if (cx + r <= x0 || cx - r >= x1 || cy + r <= y0 || cy - r >= y1) return 0.0;   // apart
    if (cx - r >= x0 && cx + r <= x1 && cy - r >= y0 && cy + r <= y1) return std::numbers::pi * r * r;  // inside
    const double a0 = x0 - cx, a1 = x1 - cx, b0 = y0 - cy, b1 = y1 - cy;
    const double area = disc_quadrant_area(a1, b1, r) - disc_quadrant_area(a0, b1, r) - disc_quadrant_area(a1, b0, r) +
                        disc_quadrant_area(a0, b0, r);
    return std::clamp(area, 0.0, std::numbers::pi * r * r);
}

}  // namespace grainflow::geometry
