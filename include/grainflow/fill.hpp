#pragma once
// Filling a region with bodies (PHYSICS.md section 4).
//
// Placement: a hexagonal lattice of sites spaced a = 2 r_b (1 + gap) apart,
// r_b the largest bounding radius of the kinds placed, filled from the bottom
// row up (the top row partly, at random sites); each body is moved from its site
// by a random offset of at most (a - 2 r_b)/2 and given a random orientation, so
// bodies never overlap, whatever their orientation. Exactly round(X_db N)
// bodies are dumbbells, the kinds shuffled at random. Everything comes from one
// seeded grainflow::Random, so the same seed gives the same bodies.
//
// The lattice makes the capacity of a region exact, so "N does not fit" is an
// error that says how many do. For dumbbells (r_b = 1) and gap 0.05 the fill's
// area fraction is about 0.41; for discs alone about 0.82.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "boundary/boundary.hpp"
#include "error.hpp"
#include "random.hpp"
#include "shape/shape.hpp"
#include "state.hpp"

namespace grainflow::fill {

struct FillDef {
    boundary::Rect region{};       ///< where the bodies go [d]
    std::size_t count = 0;         ///< N
    double dumbbell_fraction = 0;  ///< X_db, by number, in [0, 1]
    std::uint64_t seed = 1;
    double gap = 0.05;  ///< lattice spacing = 2 r_b (1 + gap); the jitter lives in the gap
};

/// Sites of the lattice that fit in the region.
struct Lattice {
    double spacing = 0, row_height = 0, x0 = 0, y0 = 0;
    int columns = 0, rows = 0;
    std::size_t capacity() const { return static_cast<std::size_t>(columns) * static_cast<std::size_t>(rows); }
};

inline Lattice lattice_for(const boundary::Rect& region, double bounding_radius, double gap) {
    // A body stays within a/2 of its site (bounding radius + jitter), so sites
    // start a/2 inside the region and odd rows, shifted by a/2, end a/2 inside.
    Lattice l;
    l.spacing = 2 * bounding_radius * (1 + gap);
    l.row_height = l.spacing * std::numbers::sqrt3 / 2;
    const double w = region.width() - 1.5 * l.spacing;
    const double h = region.height() - l.spacing;
    l.columns = w >= 0 ? static_cast<int>(std::floor(w / l.spacing)) + 1 : 0;
    l.rows = h >= 0 ? static_cast<int>(std::floor(h / l.row_height)) + 1 : 0;
    l.x0 = region.x_min + 0.5 * l.spacing;
    l.y0 = region.y_min + 0.5 * l.spacing;
    return l;
}

/// Random non-overlapping bodies in `def.region` (see the file comment).
template <class Shape>
std::vector<BodyInit> place(const Shape& shape, const FillDef& def) {
    require_in_range("dumbbell fraction X_db", def.dumbbell_fraction, 0.0, 1.0);
    require(def.count > 0, "fill count N must be > 0");
    require_in_range("fill gap", def.gap, 1e-6, 10.0);
    require_finite("fill region x_min", def.region.x_min);
    require_finite("fill region x_max", def.region.x_max);
    require_finite("fill region y_min", def.region.y_min);
    require_finite("fill region y_max", def.region.y_max);
    const auto n_db = static_cast<std::size_t>(std::llround(def.dumbbell_fraction * static_cast<double>(def.count)));
    const std::size_t n_disc = def.count - n_db;
    require(n_db == 0 || shape.accepts(BodyKind::dumbbell), "X_db = ", def.dumbbell_fraction, " asks for ", n_db,
            " dumbbells, but shape::", Shape::name, " holds none");
    require(n_disc == 0 || shape.accepts(BodyKind::disc), "X_db = ", def.dumbbell_fraction, " asks for ", n_disc,
            " discs, but shape::", Shape::name, " holds none");
    double rb = 0;
    if (n_db) rb = std::max(rb, shape.geometry(BodyKind::dumbbell).bounding_radius);
    if (n_disc) rb = std::max(rb, shape.geometry(BodyKind::disc).bounding_radius);
    const Lattice lat = lattice_for(def.region, rb, def.gap);
    require(def.count <= lat.capacity(), "cannot place N = ", def.count, " bodies in the region [", def.region.x_min,
            ", ", def.region.x_max, "] x [", def.region.y_min, ", ", def.region.y_max, "]: at most ", lat.capacity(),
            " fit (", lat.columns, " columns x ", lat.rows, " rows of spacing ", lat.spacing,
            "); raise the region's height to about ",
            def.region.y_min + lat.spacing +
                std::ceil(static_cast<double>(def.count) / std::max(1, lat.columns)) * lat.row_height);

    Random rng(def.seed);
    // kinds: n_db dumbbells, shuffled (Fisher-Yates on the raw stream)
    std::vector<BodyKind> kinds(def.count, BodyKind::disc);
    std::fill(kinds.begin(), kinds.begin() + static_cast<std::ptrdiff_t>(n_db), BodyKind::dumbbell);
    for (std::size_t i = def.count; i > 1; --i) std::swap(kinds[i - 1], kinds[rng.below(i)]);

    // sites: full rows from the bottom, the last row at random sites
    const auto cols = static_cast<std::size_t>(lat.columns);
    const std::size_t full_rows = def.count / cols, rest = def.count % cols;
    std::vector<std::size_t> last(cols);
    for (std::size_t c = 0; c < cols; ++c) last[c] = c;
    for (std::size_t i = cols; i > 1; --i) std::swap(last[i - 1], last[rng.below(i)]);
    std::sort(last.begin(), last.begin() + static_cast<std::ptrdiff_t>(rest));

    const double jitter = 0.5 * (lat.spacing - 2 * rb);
    std::vector<BodyInit> out;
    out.reserve(def.count);
    auto put = [&](std::size_t row, std::size_t col) {
        BodyInit b;
        b.kind = kinds[out.size()];
        const double shift = (row % 2) ? 0.5 * lat.spacing : 0.0;
        // offset uniform in the disc of radius `jitter` (rejection from the square)
        double ox, oy;
        do {
            ox = rng.uniform(-1.0, 1.0);
            oy = rng.uniform(-1.0, 1.0);
        } while (ox * ox + oy * oy > 1.0);
        b.x = lat.x0 + shift + static_cast<double>(col) * lat.spacing + jitter * ox;
        b.y = lat.y0 + static_cast<double>(row) * lat.row_height + jitter * oy;
        b.theta = rng.angle();
        out.push_back(b);
    };
    for (std::size_t r = 0; r < full_rows; ++r)
        for (std::size_t c = 0; c < cols; ++c) put(r, c);
    for (std::size_t k = 0; k < rest; ++k) put(full_rows, last[k]);
    return out;
}

/// Height of the loose fill for N bodies across a width (the region to ask for).
template <class Shape>
double fill_height(const Shape& shape, double width, std::size_t count, double dumbbell_fraction, double gap = 0.05) {
    double rb = 0;
    if (dumbbell_fraction > 0) rb = std::max(rb, shape.geometry(BodyKind::dumbbell).bounding_radius);
    if (dumbbell_fraction < 1) rb = std::max(rb, shape.geometry(BodyKind::disc).bounding_radius);
    const Lattice lat = lattice_for({0, width, 0, 1e300}, rb, gap);
    const double rows = std::ceil(static_cast<double>(count) / std::max(1, lat.columns));
    return lat.spacing + (rows - 1) * lat.row_height + 1e-9;
}

/// Bed statistics of a settled state.
struct BedStats {
    double height = 0;         ///< top of the highest circle above the base [d]
    double bulk_height = 0;    ///< height below which lie 99% of the body centres [d]
    double area_fraction = 0;  ///< circle area / band area, in the band 0.2 to 0.8 of bulk_height
};

/// Bed height and bulk area fraction. The area fraction counts each circle
/// whose centre lies in the band (an estimate good to about a circle diameter
/// over the band height, 1% for the study's beds).
template <class Sim>
BedStats bed_stats(const Sim& sim) {
    const CircleView c = sim.circles();
    const boundary::Rect box = sim.boundary().container();
    BedStats s;
    if (c.n == 0) return s;
    std::vector<double> ys(sim.bodies().y.begin(), sim.bodies().y.end());
    for (std::size_t i = 0; i < c.n; ++i) s.height = std::max(s.height, c.y[i] + c.radius[i] - box.y_min);
    std::sort(ys.begin(), ys.end());
    const auto k = static_cast<std::size_t>(0.99 * static_cast<double>(ys.size() - 1));
    s.bulk_height = ys[k] - box.y_min;
    const double lo = box.y_min + 0.2 * s.bulk_height, hi = box.y_min + 0.8 * s.bulk_height;
    double area = 0;
    for (std::size_t i = 0; i < c.n; ++i)
        if (c.y[i] >= lo && c.y[i] < hi) area += std::numbers::pi * c.radius[i] * c.radius[i];
    s.area_fraction = hi > lo ? area / (box.width() * (hi - lo)) : 0.0;
    return s;
}

}  // namespace grainflow::fill
