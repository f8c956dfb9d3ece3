#pragma once
// Filling a region with bodies (docs/physics.md, "Filling"); the statistics of a
// settled bed are fill/bed_stats.hpp (included here).
//
// Two placements, chosen by FillDef::method:
//
//  * Method::random (the default; the study's "arbitrary locations with random
//    orientations ... no overlaps"): random sequential placement. Each body in
//    turn gets a position uniform in the region and an orientation uniform in
//    [-pi, pi); the trial is kept if every circle of the body lies inside the
//    region and overlaps no circle of a body already placed (a real
//    circle-circle test, not bounding circles, which would waste the space
//    around every dumbbell), else a new trial is drawn. A cell grid over the
//    circles makes one trial O(1) and the fill O(N). Random sequential
//    placement jams (for discs near area fraction 0.547); a region asked to
//    hold more than `max_area_fraction` (0.5) is an error before any work, and
//    a body that finds no place in `max_attempts` trials is an error that says
//    how high the region must be. region_height() gives the region for a
//    target loose area fraction (the study-like 0.34 by default).
//
//  * Method::lattice (benchmarks and tests that want a compact, quick fill): a
//    hexagonal lattice of sites spaced a = 2 r_b (1 + gap) apart, r_b the
//    largest bounding radius of the kinds placed, filled from the bottom row up
//    (the top row partly, at random sites); each body is moved from its site by
//    a random offset of at most (a - 2 r_b)/2 and given a random orientation.
//    Its capacity is exact (lattice_height). Mono-disperse discs placed this way
//    fall as an ordered block and settle nearly crystalline (bulk area fraction
//    0.884 and psi6 near 1 in the study's lateral silo, docs/physics.md), which
//    changes the flow rate: it is not the study's initial state.
//
// Both place exactly round(X_db N) dumbbells (or, for a shape of other kinds,
// FillDef::kinds: round(f_k N) bodies of each listed kind but the last, which
// takes the rest), the kinds shuffled at random, and draw everything from one
// seeded grainflow::Random: the same seed gives the same bodies on every
// platform.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "boundary/boundary.hpp"
#include "error.hpp"
#include "random.hpp"
#include "shape/shape.hpp"
#include "state.hpp"
#include "fill/bed_stats.hpp"
#include "fill/body_circles.hpp"
#include "fill/insertion_grid.hpp"

namespace grainflow::fill {

enum class Method { random, lattice };

inline std::string_view to_string(Method m) { return m == Method::random ? "random" : "lattice"; }
/// Parses "random" or "lattice"; any other name is an error that lists them.
inline Method method_from_string(std::string_view name) {
    if (name == "random") return Method::random;
    if (name == "lattice") return Method::lattice;
    throw error(grainflow::detail::cat("unknown fill method '", name, "' (known: random, lattice)"));
}

/// Random sequential placement jams near 0.547 for discs (and lower for
/// elongated bodies); past 0.5 the last bodies take millions of trials each.
inline constexpr double max_area_fraction = 0.5;
/// The loose area fraction of the study-like fill (N = 15000 in 100 x 700).
inline constexpr double default_area_fraction = 0.34;
/// The most bodies a fill places: the most a simulation holds (32-bit circle
/// indices; Simulation::max_bodies, fewer for bodies of more than 2 circles).
inline constexpr std::size_t max_bodies = std::size_t{1} << 30;

/// A share of the bodies of a fill, by kind: a number fraction in [0, 1].
struct KindShare {
    BodyKind kind = BodyKind::disc;
    double fraction = 1.0;
};

/// Body sizes of a polydisperse fill (one-circle shapes, such as shape::Disc):
/// each body's scale s, its diameter relative to the shape's, is drawn
/// independently (BodyInit::scale). The usual cure for the crystallisation of
/// mono-disperse discs in 2D.
struct SizeDistribution {
    enum class Kind { mono, uniform, gaussian };
    Kind kind = Kind::mono;
    double spread = 0;  ///< uniform: s in [1 - spread, 1 + spread]; gaussian: the standard deviation of s
    double cutoff = 2;  ///< gaussian: s truncated to 1 +- cutoff spread (redrawn beyond)

    bool mono() const { return kind == Kind::mono || spread == 0; }
    double max_scale() const { return mono() ? 1.0 : 1 + (kind == Kind::uniform ? spread : cutoff * spread); }
    /// E[s^2] (the mean body area is the shape's times this).
    double mean_square() const {
        if (mono()) return 1.0;
        if (kind == Kind::uniform) return 1 + spread * spread / 3;
        // truncated normal: variance sigma^2 (1 - 2 c phi(c) / (2 Phi(c) - 1))
        const double c = cutoff, phi = std::exp(-0.5 * c * c) / std::sqrt(2 * std::numbers::pi);
        return 1 + spread * spread * (1 - 2 * c * phi / std::erf(c / std::numbers::sqrt2));
    }
    void validate() const {
        require(std::isfinite(spread) && spread >= 0, "size distribution spread must be >= 0, got ", spread);
        require(std::isfinite(cutoff) && cutoff > 0, "size distribution cutoff must be > 0, got ", cutoff);
        // draw() redraws beyond the cut-off: at cutoff c it keeps P(|z| <= c)
        // of its draws, 8 % at c = 0.1 (about 2 c / sqrt(2 pi) below), so that
        // a smaller c would spend most of a fill redrawing
        require(kind != Kind::gaussian || mono() || cutoff >= min_cutoff,
                "size distribution cutoff must be >= ", min_cutoff, " (a gaussian keeps the fraction erf(cutoff / sqrt 2) "
                "of its draws), got ", cutoff);
        require(mono() || 1 - (kind == Kind::uniform ? spread : cutoff * spread) >= min_body_scale,
                "size distribution: the smallest scale 1 - ", kind == Kind::uniform ? "spread" : "cutoff x spread",
                " = ", 1 - (kind == Kind::uniform ? spread : cutoff * spread), " must be >= ", min_body_scale);
        require(max_scale() <= max_body_scale, "size distribution: the largest scale ", max_scale(), " must be <= ",
                max_body_scale);
    }
    /// One scale from the stream (uniform: one draw; gaussian: Box-Muller, redrawn beyond the cut-off).
    double draw(Random& rng) const {
        if (mono()) return 1.0;
        if (kind == Kind::uniform) return 1 + spread * (2 * rng.uniform() - 1);
        // bounded: at cutoff >= min_cutoff a draw is kept with probability
        // >= 0.079, so max_draws redraws all fail with probability below 1e-35000
        for (int k = 0; k < max_draws; ++k) {
            const double u1 = 1 - rng.uniform(), u2 = rng.uniform();
            const double z = std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
            if (std::fabs(z) <= cutoff) return 1 + spread * z;
        }
        throw error(grainflow::detail::cat("size distribution: ", max_draws, " gaussian draws all beyond the cutoff ", cutoff,
                                " (validate() requires cutoff >= ", min_cutoff, ")"));
    }
    static constexpr double min_cutoff = 0.1;
    static constexpr int max_draws = 1000000;
};

/// Thrown by place() when FillDef::progress asks it to stop (a signal).
class Stopped : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct FillDef {
    boundary::Rect region{};       ///< where the bodies go [d]
    std::size_t count = 0;         ///< N
    double dumbbell_fraction = 0;  ///< X_db, by number, in [0, 1] (when `kinds` is empty)
    /// The bodies by kind, number fractions summing to 1, for shapes of other
    /// kinds than the disc and the dumbbell (a trimer, a user's kinds). Empty:
    /// X_db dumbbells and the rest discs.
    std::vector<KindShare> kinds{};
    std::uint64_t seed = 1;
    Method method = Method::random;
    double gap = 0.05;                 ///< lattice: spacing = 2 r_b (1 + gap); the jitter lives in the gap
    double clearance = 0.0;            ///< random: least surface distance between circles of two bodies [d]
    std::size_t max_attempts = 100000; ///< random: trials for one body before the fill gives up
    SizeDistribution sizes{};          ///< random, one-circle shapes: polydisperse bodies
    /// Called with (bodies placed, N) every 4096 bodies of a random fill; false
    /// stops the fill (place() throws Stopped). Not an input of the bodies:
    /// it draws nothing, the fill is the same with or without it.
    std::function<bool(std::size_t, std::size_t)> progress{};
};

namespace detail {

/// The shares of a fill's kinds, checked: FillDef::kinds, or X_db dumbbells
/// then discs. Kinds distinct and in [0, max_kinds), fractions in [0, 1]
/// summing to 1 (to 1e-9).
inline std::vector<KindShare> shares(std::span<const KindShare> kinds, double dumbbell_fraction) {
    if (kinds.empty()) {
        require_in_range("dumbbell fraction X_db", dumbbell_fraction, 0.0, 1.0);
        return {{BodyKind::dumbbell, dumbbell_fraction}, {BodyKind::disc, 1 - dumbbell_fraction}};
    }
    double sum = 0;
    for (std::size_t i = 0; i < kinds.size(); ++i) {
        const int k = static_cast<int>(kinds[i].kind);
        require(k >= 0 && k < max_kinds, "fill kinds[", i, "] has kind ", k, ", outside [0, ", max_kinds, ")");
        require_in_range(grainflow::detail::cat("fill kinds[", i, "] fraction"), kinds[i].fraction, 0.0, 1.0);
        for (std::size_t j = 0; j < i; ++j)
            require(kinds[j].kind != kinds[i].kind, "fill kinds[", j, "] and kinds[", i, "] are both kind ", k);
        sum += kinds[i].fraction;
    }
    require(std::fabs(sum - 1) <= 1e-9, "fill kinds: the fractions sum to ", sum, ", not 1");
    return {kinds.begin(), kinds.end()};
}

/// Bodies of each kind: round(f N) of each share but the last, which takes the rest.
struct KindCount {
    BodyKind kind;
    std::size_t count;
};

/// The kinds a fill asks for, checked against the shape, in fill order.
template <class Shape>
std::vector<KindCount> kind_counts(const Shape& shape, const FillDef& def) {
    const std::vector<KindShare> sh = shares(def.kinds, def.dumbbell_fraction);
    require(def.count > 0, "fill count N must be > 0");
    require(def.count <= max_bodies, "fill count N = ", def.count, " is above the library's limit of ", max_bodies,
            " bodies");
    std::vector<KindCount> out;
    std::size_t left = def.count;
    for (std::size_t i = 0; i < sh.size(); ++i) {
        std::size_t n = left;
        if (i + 1 < sh.size()) {
            n = static_cast<std::size_t>(std::llround(sh[i].fraction * static_cast<double>(def.count)));
            require(n <= left, "fill kinds: the shares ask for more than N = ", def.count, " bodies");
        }
        left -= n;
        const std::string what = def.kinds.empty()
                                     ? grainflow::detail::cat("X_db = ", def.dumbbell_fraction)
                                     : grainflow::detail::cat("fill kinds[", i, "] (fraction ", sh[i].fraction, ")");
        require(n == 0 || shape.accepts(sh[i].kind), what, " asks for ", n, ' ', shape::kind_name(shape, sh[i].kind),
                def.kinds.empty() ? "s" : " bodies", ", but shape::", Shape::name, " holds none");
        out.push_back({sh[i].kind, n});
    }
    return out;
}

inline void check_region(const boundary::Rect& r) {
    require_finite("fill region x_min", r.x_min);
    require_finite("fill region x_max", r.x_max);
    require_finite("fill region y_min", r.y_min);
    require_finite("fill region y_max", r.y_max);
    require(r.x_max > r.x_min && r.y_max > r.y_min, "fill region [", r.x_min, ", ", r.x_max, "] x [", r.y_min, ", ",
            r.y_max, "] is empty");
}

/// The kinds of N bodies, laid out in fill order and shuffled (Fisher-Yates on
/// the raw stream; for X_db: the dumbbells first, then the discs).
inline std::vector<BodyKind> shuffled_kinds(std::span<const KindCount> counts, Random& rng) {
    std::vector<BodyKind> kinds;
    for (const KindCount& kc : counts) kinds.insert(kinds.end(), kc.count, kc.kind);
    for (std::size_t i = kinds.size(); i > 1; --i) std::swap(kinds[i - 1], kinds[rng.below(i)]);
    return kinds;
}

/// The largest bounding radius of the kinds a fill places.
template <class Shape>
double largest_bounding_radius(const Shape& shape, std::span<const KindCount> counts) {
    double rb = 0;
    for (const KindCount& kc : counts)
        if (kc.count) rb = std::max(rb, shape.geometry(kc.kind).bounding_radius);
    return rb;
}

template <class Shape>
double mean_body_area(const Shape& shape, std::span<const KindShare> shares) {
    double a = 0;
    for (const KindShare& s : shares)
        if (s.fraction > 0) a += s.fraction * body_area(shape.geometry(s.kind));
    return a;
}

}  // namespace detail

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

/// Bodies on a jittered hexagonal lattice (Method::lattice; see the file comment).
template <class Shape>
std::vector<BodyInit> place_lattice(const Shape& shape, const FillDef& def) {
    const std::vector<detail::KindCount> counts = detail::kind_counts(shape, def);
    detail::check_region(def.region);
    require_in_range("fill gap", def.gap, 1e-6, 10.0);
    require(def.sizes.mono(), "the lattice fill places bodies of one size: use Method::random for a size distribution");
    const double rb = detail::largest_bounding_radius(shape, counts);
    const Lattice lat = lattice_for(def.region, rb, def.gap);
    require(def.count <= lat.capacity(), "cannot place N = ", def.count, " bodies on a lattice in the region [",
            def.region.x_min, ", ", def.region.x_max, "] x [", def.region.y_min, ", ", def.region.y_max, "]: at most ",
            lat.capacity(), " fit (", lat.columns, " columns x ", lat.rows, " rows of spacing ", lat.spacing,
            "); raise the region's height to about ",
            def.region.y_min + lat.spacing +
                std::ceil(static_cast<double>(def.count) / std::max(1, lat.columns)) * lat.row_height);

    Random rng(def.seed);
    const std::vector<BodyKind> kinds = detail::shuffled_kinds(counts, rng);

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

/// Height of a region of the given width that holds N bodies at a loose area
/// fraction phi (Method::random): N * mean body area / (width * phi).
/// `kinds`: the fill's kind shares (FillDef::kinds).
template <class Shape>
double region_height(const Shape& shape, double width, std::size_t count, std::span<const KindShare> kinds,
                     double area_fraction = default_area_fraction, const SizeDistribution& sizes = {}) {
    sizes.validate();
    require_positive("fill width", width);
    require(count > 0, "fill count N must be > 0");
    require(!kinds.empty(), "region_height: no kinds given");
    const std::vector<KindShare> sh = detail::shares(kinds, 0.0);
    require(std::isfinite(area_fraction) && area_fraction > 0 && area_fraction <= max_area_fraction,
            "loose fill area fraction must be in (0, ", max_area_fraction,
            "] (random placement jams beyond it), got ", area_fraction);
    return static_cast<double>(count) * detail::mean_body_area(shape, sh) * sizes.mean_square() /
           (width * area_fraction);
}

/// The same for X_db dumbbells and the rest discs.
template <class Shape>
double region_height(const Shape& shape, double width, std::size_t count, double dumbbell_fraction,
                     double area_fraction = default_area_fraction, const SizeDistribution& sizes = {}) {
    const std::vector<KindShare> sh = detail::shares({}, dumbbell_fraction);
    return region_height(shape, width, count, std::span<const KindShare>(sh), area_fraction, sizes);
}

/// Random sequential placement (Method::random; see the file comment).
template <class Shape>
std::vector<BodyInit> place_random(const Shape& shape, const FillDef& def) {
    const std::vector<detail::KindCount> counts = detail::kind_counts(shape, def);
    detail::check_region(def.region);
    require(std::isfinite(def.clearance) && def.clearance >= 0 && def.clearance < 1.0,
            "fill clearance must be in [0, 1) d, got ", def.clearance);
    require(def.max_attempts >= 1, "fill max_attempts must be >= 1, got ", def.max_attempts);
    def.sizes.validate();
    require(def.sizes.mono() || Shape::one_circle_per_body, "a size distribution needs a one-circle shape (such as "
            "shape::Disc); shape::", Shape::name, " has bodies of several circles");
    const boundary::Rect& R = def.region;
    Random rng(def.seed);
    const std::vector<BodyKind> kinds = detail::shuffled_kinds(counts, rng);
    std::vector<double> scale(def.count, 1.0);  // drawn after the kinds (a mono fill draws none)
    if (!def.sizes.mono())
        for (double& sc : scale) sc = def.sizes.draw(rng);
    std::array<BodyGeometry, max_kinds> geo{};
    double r_max = 0;
    std::size_t n_circles = 0;
    for (const detail::KindCount& kc : counts) {
        if (kc.count == 0) continue;
        const auto k = static_cast<std::size_t>(static_cast<int>(kc.kind));
        geo[k] = shape.geometry(kc.kind);
        const BodyGeometry& g = geo[k];
        const std::string name = shape::kind_name(shape, kc.kind);
        require(g.n_circles >= 1 && g.n_circles <= BodyGeometry::max_circles, "a ", name, " has ", g.n_circles,
                " circles");
        for (int c = 0; c < g.n_circles; ++c) {
            require_positive(grainflow::detail::cat(name, " circle radius"), g.radius[static_cast<std::size_t>(c)]);
            r_max = std::max(r_max, g.radius[static_cast<std::size_t>(c)] * def.sizes.max_scale());
        }
        require(2 * g.bounding_radius * def.sizes.max_scale() < std::min(R.width(), R.height()), "a ", name,
                " (bounding radius ", g.bounding_radius * def.sizes.max_scale(), ") does not fit in the fill region");
        n_circles += kc.count * static_cast<std::size_t>(g.n_circles);
    }
    double area = 0;
    for (std::size_t i = 0; i < def.count; ++i)
        area += detail::body_area(geo[static_cast<std::size_t>(kinds[i])]) * (scale[i] * scale[i]);
    const double phi = area / (R.width() * R.height());
    auto needed = [&] { return R.y_min + area / (R.width() * default_area_fraction); };
    // (a region from region_height at the limit itself passes: round-off)
    require(phi <= max_area_fraction * (1 + 1e-9), "cannot place N = ", def.count, " bodies at random in the region [", R.x_min,
            ", ", R.x_max, "] x [", R.y_min, ", ", R.y_max, "]: that is an area fraction of ", phi,
            ", above the ", max_area_fraction, " that random sequential placement can reach (it jams near 0.547 for "
            "discs); raise the region's top to about y = ", needed(), " (area fraction ", default_area_fraction, ")");

    // cells as large as the largest contact distance: a trial circle meets only
    // circles of the 3 x 3 cells around its own
    detail::InsertionGrid grid(R, 2 * r_max + def.clearance);
    std::vector<double> cx, cy, cr;
    cx.reserve(n_circles);
    cy.reserve(n_circles);
    cr.reserve(n_circles);

    std::vector<BodyInit> out;
    out.reserve(def.count);
    double placed_area = 0;
    for (std::size_t i = 0; i < def.count; ++i) {
        if (def.progress && i % 4096 == 0 && !def.progress(i, def.count))
            throw Stopped(grainflow::detail::cat("the fill was stopped after ", i, " of ", def.count, " bodies"));
        const BodyGeometry g = detail::scaled(geo[static_cast<std::size_t>(kinds[i])], scale[i]);
        bool done = false;
        for (std::size_t attempt = 0; attempt < def.max_attempts && !done; ++attempt) {
            const double x = rng.uniform(R.x_min, R.x_max), y = rng.uniform(R.y_min, R.y_max);
            const double theta = rng.angle();
            bool ok = true;
            detail::for_each_circle(g, x, y, theta, [&](double px, double py, double r) {
                if (!ok) return;
                const double m = r + def.clearance;
                if (px - m < R.x_min || px + m > R.x_max || py - m < R.y_min || py + m > R.y_max) {
                    ok = false;
                    return;
                }
                ok = grid.visit(px, py, [&](std::int64_t k) {
                    const auto kk = static_cast<std::size_t>(k);
                    const double dx = px - cx[kk], dy = py - cy[kk], s = r + cr[kk] + def.clearance;
                    return dx * dx + dy * dy >= s * s;
                });
            });
            if (!ok) continue;
            detail::for_each_circle(g, x, y, theta, [&](double px, double py, double r) {
                grid.insert(px, py, static_cast<std::int64_t>(cx.size()));
                cx.push_back(px);
                cy.push_back(py);
                cr.push_back(r);
            });
            BodyInit b;
            b.kind = kinds[i];
            b.x = x;
            b.y = y;
            b.theta = theta;
            b.scale = scale[i];
            out.push_back(b);
            placed_area += detail::body_area(g);
            done = true;
        }
        // (a body with gaps between its circles, a ring, jams below the usual
        // fraction: then the advice is a region 1.25 times the jammed one)
        const double reached = placed_area / (R.width() * R.height());
        const double advise = std::min(default_area_fraction, 0.8 * phi);
        require(done, "random placement jammed: body ", i, " of N = ", def.count, " (a ", shape::kind_name(shape, kinds[i]),
                ") found no place in ", def.max_attempts, " trials, at area fraction ", reached, " in the region [",
                R.x_min, ", ", R.x_max, "] x [", R.y_min, ", ", R.y_max, "]; raise the region's top to about y = ",
                R.y_min + area / (R.width() * advise), " (area fraction ", advise, ")");
    }
    return out;
}

/// N bodies in `def.region` by `def.method` (see the file comment).
template <class Shape>
std::vector<BodyInit> place(const Shape& shape, const FillDef& def) {
    return def.method == Method::lattice ? place_lattice(shape, def) : place_random(shape, def);
}

/// Height of the lattice fill (Method::lattice) for N bodies across a width.
/// `kinds`: the fill's kind shares (FillDef::kinds).
template <class Shape>
double lattice_height(const Shape& shape, double width, std::size_t count, std::span<const KindShare> kinds,
                      double gap = 0.05) {
    require_positive("fill width", width);
    require(count > 0, "fill count N must be > 0");
    require(!kinds.empty(), "lattice_height: no kinds given");
    require_in_range("fill gap", gap, 1e-6, 10.0);
    double rb = 0;
    for (const KindShare& s : detail::shares(kinds, 0.0))
        if (s.fraction > 0) rb = std::max(rb, shape.geometry(s.kind).bounding_radius);
    const Lattice lat = lattice_for({0, width, 0, 1e300}, rb, gap);
    require(lat.columns > 0, "a lattice row of spacing ", lat.spacing, " does not fit in the width ", width);
    const double rows = std::ceil(static_cast<double>(count) / lat.columns);
    return lat.spacing + (rows - 1) * lat.row_height + 1e-9;
}

/// The same for X_db dumbbells and the rest discs.
template <class Shape>
double lattice_height(const Shape& shape, double width, std::size_t count, double dumbbell_fraction,
                      double gap = 0.05) {
    const std::vector<KindShare> sh = detail::shares({}, dumbbell_fraction);
    return lattice_height(shape, width, count, std::span<const KindShare>(sh), gap);
}

}  // namespace grainflow::fill
