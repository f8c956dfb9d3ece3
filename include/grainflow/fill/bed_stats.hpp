#pragma once
// The statistics of a settled bed (fill::bed_stats): its height, the area
// fraction of a band (circles clipped exactly, geometry/clip.hpp), the
// coordination by bodies and by walls, and the bond-orientational order psi6.
// A contact is the simulation's contact test (geometry/contact_gap.hpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "../boundary/boundary.hpp"
#include "../error.hpp"
#include "../geometry/clip.hpp"
#include "../geometry/contact_gap.hpp"
#include "../geometry/segment.hpp"
#include "../shape/shape.hpp"
#include "../state.hpp"
#include "body_circles.hpp"
#include "insertion_grid.hpp"

namespace grainflow::fill {

/// Bed statistics of a settled state.
struct BedStats {
    double height = 0;       ///< top of the highest circle above the base [d]
    double bulk_height = 0;  ///< height below which lie 99% of the body centres [d]
    double band_bottom = 0;  ///< the band the next figures are taken in: 0.2 to 0.8 of bulk_height [d]
    double band_top = 0;
    double area_fraction = 0;      ///< circle area inside the band / band area (circles clipped exactly)
    double coordination = 0;       ///< mean number of other bodies touched, bodies centred in the band
    double wall_coordination = 0;  ///< mean number of wall segments touched, same bodies
    double psi6_local = 0;         ///< mean |psi6_j| over the band's bodies with a contact neighbour
    double psi6_global = 0;        ///< |mean psi6_j| over the same bodies
    std::size_t bodies_in_band = 0;
    std::size_t rattlers = 0;  ///< bodies in the band that touch no other body (left out of psi6)
};

/// Bed statistics from body positions (x, y, theta, kind) in a container whose
/// base is at box.y_min. Contacts are circle pairs of two bodies closer than the
/// sum of their radii (overlap > 0, the simulation's contact test); a body's
/// contact neighbours are the bodies it touches; the bond angle theta_jk is the
/// direction of the line from the centre of body j to that of body k, and
/// psi6_j = (1/n_j) sum_k exp(6 i theta_jk) (docs/physics.md, "Filling"). Bodies whose
/// centre lies in the band 0.2 to 0.8 of the bulk height are counted, away from
/// the base layer and the free surface. Wall contacts: a circle closer to a
/// segment than its radius.
template <class Shape>
BedStats bed_stats(const Shape& shape, std::span<const double> x, std::span<const double> y,
                   std::span<const double> theta, std::span<const std::int8_t> kind, const boundary::Rect& box,
                   std::span<const geometry::Segment> walls = {}, std::span<const double> scale = {}) {
    BedStats s;
    const std::size_t n = x.size();
    require(y.size() == n && theta.size() == n && kind.size() == n, "bed_stats: the position arrays differ in size");
    if (n == 0) return s;
    std::array<BodyGeometry, max_kinds> geo{};
    for (int k = 0; k < max_kinds; ++k)
        if (shape.accepts(static_cast<BodyKind>(k)))
            geo[static_cast<std::size_t>(k)] = shape.geometry(static_cast<BodyKind>(k));
    for (std::size_t b = 0; b < n; ++b)
        require(kind[b] >= 0 && kind[b] < max_kinds && shape.accepts(static_cast<BodyKind>(kind[b])),
                "bed_stats: body ", b, " has kind ", static_cast<int>(kind[b]), ", which shape::", Shape::name,
                " does not hold");
    std::vector<double> cx, cy, cr;
    std::vector<std::size_t> owner;
    double r_max = 0;
    require(scale.empty() || scale.size() == n, "bed_stats: the scale array differs in size");
    for (std::size_t b = 0; b < n; ++b)
        detail::for_each_circle(scale.empty() ? geo[static_cast<std::size_t>(kind[b])]
                                              : detail::scaled(geo[static_cast<std::size_t>(kind[b])], scale[b]),
                                x[b], y[b], theta[b], [&](double px, double py, double r) {
                                    cx.push_back(px);
                                    cy.push_back(py);
                                    cr.push_back(r);
                                    owner.push_back(b);
                                    r_max = std::max(r_max, r);
                                });
    for (std::size_t i = 0; i < cx.size(); ++i) s.height = std::max(s.height, cy[i] + cr[i] - box.y_min);
    std::vector<double> ys(y.begin(), y.end());
    std::sort(ys.begin(), ys.end());
    s.bulk_height = ys[static_cast<std::size_t>(0.99 * static_cast<double>(n - 1))] - box.y_min;
    const double lo = box.y_min + 0.2 * s.bulk_height, hi = box.y_min + 0.8 * s.bulk_height;
    s.band_bottom = lo - box.y_min;
    s.band_top = hi - box.y_min;
    if (!(hi > lo)) return s;

    double area = 0;
    constexpr double inf = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < cx.size(); ++i)
        if (cy[i] + cr[i] > lo && cy[i] - cr[i] < hi)
            area += geometry::circle_rect_area(cx[i], cy[i], cr[i], -inf, inf, lo, hi);  // the band: no x bounds
    s.area_fraction = area / (box.width() * (hi - lo));

    // contact neighbours of the band's bodies, from a cell grid over the circles
    double y_top = box.y_min;
    for (std::size_t i = 0; i < cx.size(); ++i) y_top = std::max(y_top, cy[i] + cr[i]);
    boundary::Rect cells{box.x_min - 2 * r_max, box.x_max + 2 * r_max, box.y_min - 2 * r_max, y_top + 2 * r_max};
    detail::InsertionGrid grid(cells, 2 * r_max);
    for (std::size_t i = 0; i < cx.size(); ++i) grid.insert(cx[i], cy[i], static_cast<std::int64_t>(i));
    std::vector<std::vector<std::size_t>> touched(n);
    std::vector<int> wall_contacts(n, 0);
    for (std::size_t i = 0; i < cx.size(); ++i) {
        const std::size_t bi = owner[i];
        if (y[bi] < lo || y[bi] >= hi) continue;
        grid.visit(cx[i], cy[i], [&](std::int64_t k) {
            const auto kk = static_cast<std::size_t>(k);
            const std::size_t bk = owner[kk];
            if (bk != bi && geometry::pair_gap(cx[i], cy[i], cr[i], cx[kk], cy[kk], cr[kk]).touching() &&
                std::find(touched[bi].begin(), touched[bi].end(), bk) == touched[bi].end())
                touched[bi].push_back(bk);
            return true;
        });
        for (const geometry::Segment& w : walls)
            if (geometry::wall_gap(w, cx[i], cy[i], cr[i]).touching()) ++wall_contacts[bi];
    }
    std::complex<double> psi_sum{0, 0};
    double z = 0, zw = 0, psi_abs = 0;
    std::size_t with_neighbours = 0;
    for (std::size_t b = 0; b < n; ++b) {
        if (y[b] < lo || y[b] >= hi) continue;
        ++s.bodies_in_band;
        z += static_cast<double>(touched[b].size());
        zw += wall_contacts[b];
        if (touched[b].empty()) {
            ++s.rattlers;
            continue;
        }
        std::complex<double> psi{0, 0};
        for (std::size_t k : touched[b]) {
            const double a = 6 * std::atan2(y[k] - y[b], x[k] - x[b]);
            psi += std::complex<double>(std::cos(a), std::sin(a));
        }
        psi /= static_cast<double>(touched[b].size());
        psi_abs += std::abs(psi);
        psi_sum += psi;
        ++with_neighbours;
    }
    if (s.bodies_in_band) {
        s.coordination = z / static_cast<double>(s.bodies_in_band);
        s.wall_coordination = zw / static_cast<double>(s.bodies_in_band);
    }
    if (with_neighbours) {
        s.psi6_local = psi_abs / static_cast<double>(with_neighbours);
        s.psi6_global = std::abs(psi_sum) / static_cast<double>(with_neighbours);
    }
    return s;
}

/// Bed statistics of a simulation's current state (see above), its walls included.
template <class Sim>
BedStats bed_stats(const Sim& sim) {
    const Bodies& B = sim.bodies();
    // each body's scale from its size: radius / its kind's (1 but for polydisperse bodies)
    std::array<double, max_kinds> base{};  // a body's radius at scale 1, per kind
    base.fill(1.0);
    for (int k = 0; k < max_kinds; ++k)
        if (sim.shape().accepts(static_cast<BodyKind>(k))) {
            const BodyGeometry g = sim.shape().geometry(static_cast<BodyKind>(k));
            base[static_cast<std::size_t>(k)] = Sim::one_circle ? g.radius[0] : g.bounding_radius;
        }
    std::vector<double> scale(B.size());
    for (std::size_t b = 0; b < B.size(); ++b) scale[b] = B.radius[b] / base[static_cast<std::size_t>(B.kind[b])];
    return bed_stats(sim.shape(), std::span<const double>(B.x), std::span<const double>(B.y),
                     std::span<const double>(B.theta), std::span<const std::int8_t>(B.kind), sim.boundary().container(),
                     std::span<const geometry::Segment>(sim.boundary().segments()), std::span<const double>(scale));
}

}  // namespace grainflow::fill
