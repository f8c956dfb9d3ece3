#pragma once
// The scene checks a Simulation makes before any work, each a free function
// of what it checks: the run parameters, the wall segments, the shape's
// geometry of every kind, the initial bodies (kinds, values, sizes, inside the
// container), the time step against the shortest contact, and the initial
// overlaps. Each throws grainflow::error naming the quantity and its value
// (the time-step check warns first); none changes a simulation.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "../boundary/boundary.hpp"
#include "../error.hpp"
#include "../geometry/contact_gap.hpp"
#include "../shape/shape.hpp"
#include "../state.hpp"
#include "body_store.hpp"
#include "def.hpp"

namespace grainflow::detail {

/// Most bodies a scene holds: 2^30, so that the circles have int32 indices;
/// and bodies x circle key stride at most 2^32, so that circle keys fit the
/// 32-bit halves of a pair key (2^28 bodies of 9 to 16 circles).
inline constexpr std::size_t max_bodies = std::size_t{1} << 30;
inline constexpr std::size_t max_circle_keys = std::size_t{1} << 32;

/// The initial bodies' circles must lie inside the container within this
/// fraction of their radius: a settled body overlaps a wall slightly (by at
/// most about 0.01 of a radius, SimulationDef::max_initial_overlap), and a
/// checkpoint's or a cached bed's bodies are settled ones.
inline constexpr double inside_radius_fraction = 0.9;
/// A shape's circles' centroid may sit this far from its body origin, as a
/// fraction of its bounding radius (round-off of shape::rigid_geometry's centring).
inline constexpr double centroid_tolerance = 1e-9;
/// A bounding radius may fall short of the circles' reach by this fraction (round-off).
inline constexpr double reach_tolerance = 1e-12;
/// Fewer steps per contact than this fraction of min_steps_per_contact is an
/// error (SimulationDef::min_steps_per_contact: fewer warns).
inline constexpr double hard_steps_fraction = 0.25;
/// The impact speed of the time-step check is at least this [sqrt(g d)]: a
/// scene without gravity, released at rest, still gets a finite contact time.
inline constexpr double min_impact_speed = 1e-3;

inline void check_def(const SimulationDef& def) {
    require_positive("time step dt", def.dt);
    require_non_negative("gravity", def.gravity);
    require_positive("skin", def.skin);
    require_non_negative("impact_speed", def.impact_speed);
    require_positive("min_steps_per_contact", def.min_steps_per_contact);
    require_in_range("max_initial_overlap", def.max_initial_overlap, 0.0, 1.0);
    require(def.max_overlap > 0, "max_overlap must be > 0 (inf: no overlap guard), got ", def.max_overlap);
    require(def.energy_tolerance > 0, "energy_tolerance must be > 0 (inf: no energy guard), got ",
            def.energy_tolerance);
}

/// Every wall segment, before and after the orifices open: finite ends,
/// non-zero length, a wall id that fits the wall contact key.
template <class Boundary>
void check_segments(const Boundary& boundary) {
    auto check = [](const std::vector<geometry::Segment>& segs, std::string_view state) {
        for (std::size_t s = 0; s < segs.size(); ++s) segs[s].validate(static_cast<int>(s), state);
    };
    check(boundary.segments(), boundary.is_open() ? "(orifices open)" : "");
    if constexpr (std::is_copy_constructible_v<Boundary>) {
        if (!boundary.is_open()) {
            Boundary opened = boundary;
            opened.open();
            check(opened.segments(), "(orifices open)");
        }
    }
}

/// What the initial bodies are before the shape's geometry is asked: kinds the
/// shape holds, finite values, scales in [min_body_scale, max_body_scale] (1 for shapes of several
/// circles), and not more than max_bodies.
template <class Shape>
void check_body_inits(const Shape& shape, std::span<const BodyInit> init) {
    constexpr bool one_circle = Shape::one_circle_per_body;
    require(!init.empty(), "a simulation needs at least one body");
    const std::size_t n = init.size();
    // circle indices are int32 (checked again with the circles' count: check_capacity)
    require(n <= max_bodies, "a simulation holds at most ", max_bodies, " bodies (32-bit circle indices), got ", n);
    for (std::size_t b = 0; b < n; ++b) {
        const BodyInit& s = init[b];
        auto q = [&](const char* what) { return cat("body ", b, ' ', what); };
        require(static_cast<int>(s.kind) >= 0 && static_cast<int>(s.kind) < max_kinds, "body ", b, " has kind ",
                static_cast<int>(s.kind), ", outside [0, ", max_kinds, ")");
        require(shape.accepts(s.kind), "body ", b, " is a ", shape::kind_name(shape, s.kind),
                ", which shape::", Shape::name, " does not hold");
        require_finite(q("x"), s.x);
        require_finite(q("y"), s.y);
        require_finite(q("theta"), s.theta);
        require_finite(q("vx"), s.vx);
        require_finite(q("vy"), s.vy);
        require_finite(q("omega"), s.omega);
        require_in_range(q("scale"), s.scale, min_body_scale, max_body_scale);
        require(one_circle || s.scale == 1.0, "body ", b, " has scale ", s.scale, ", but shape::", Shape::name,
                " has bodies of several circles: scales other than 1 (polydisperse bodies) need a one-circle "
                "shape such as shape::Disc");
    }
}

/// The geometry of every kind the shape accepts, asked once, checked and
/// stored: 1 to BodyGeometry::max_circles circles of positive radius, positive
/// mass and inertia, the origin at the circles' centroid (the centre of mass of
/// a uniform body: a shape whose body frame is not centred would turn about
/// the wrong point), and a bounding radius that holds every circle (the
/// neighbour grid and the escape checks rely on it). Sets the key stride.
template <class Shape, bool OneCircle>
void set_checked_geometry(const Shape& shape, BodyStore<OneCircle>& store) {
    int most = 1;
    bool any = false;
    for (int k = 0; k < max_kinds; ++k) {
        const auto kind = static_cast<BodyKind>(k);
        store.accepted[static_cast<std::size_t>(k)] = shape.accepts(kind);
        if (!shape.accepts(kind)) continue;
        any = true;
        store.geometry[static_cast<std::size_t>(k)] = shape.geometry(kind);
        const BodyGeometry& g = store.geometry[static_cast<std::size_t>(k)];
        const std::string n = cat("shape::", Shape::name, ' ', shape::kind_name(shape, kind));
        require(g.n_circles >= 1 && g.n_circles <= BodyGeometry::max_circles, n, " has ", g.n_circles,
                " circles; a body has 1 to ", BodyGeometry::max_circles);
        require_positive(cat(n, " mass"), g.mass);
        require_positive(cat(n, " moment of inertia"), g.inertia);
        require_positive(cat(n, " bounding radius"), g.bounding_radius);
        double area = 0, cx = 0, cy = 0, reach = 0;
        for (int c = 0; c < g.n_circles; ++c) {
            const auto cc = static_cast<std::size_t>(c);
            require_positive(cat(n, " circle ", c, " radius"), g.radius[cc]);
            require_finite(cat(n, " circle ", c, " offset x"), g.offset_x[cc]);
            require_finite(cat(n, " circle ", c, " offset y"), g.offset_y[cc]);
            const double a = g.radius[cc] * g.radius[cc];
            area += a;
            cx += a * g.offset_x[cc];
            cy += a * g.offset_y[cc];
            reach = std::max(reach, std::hypot(g.offset_x[cc], g.offset_y[cc]) + g.radius[cc]);
        }
        require(std::hypot(cx, cy) / area <= centroid_tolerance * g.bounding_radius, n,
                " has its circles' centroid at (", cx / area, ", ", cy / area,
                ") in its body frame, not at the origin: the origin must be the centre of mass "
                "(shape::rigid_geometry centres the circles)");
        require(g.bounding_radius >= reach * (1 - reach_tolerance), n, " has bounding radius ", g.bounding_radius,
                ", but its circles reach ", reach, " from its centre");
        most = std::max(most, g.n_circles);
    }
    require(any, "shape::", Shape::name, " accepts no kind in [0, ", max_kinds, ")");
    if constexpr (OneCircle) {
        for (int k = 0; k < max_kinds; ++k) {
            if (!shape.accepts(static_cast<BodyKind>(k))) continue;
            const BodyGeometry& g = store.geometry[static_cast<std::size_t>(k)];
            require(g.n_circles == 1 && g.offset_x[0] == 0 && g.offset_y[0] == 0, "shape::", Shape::name,
                    " claims one_circle_per_body but its ", shape::kind_name(shape, static_cast<BodyKind>(k)),
                    " is not one centred circle");
        }
    }
    store.key_stride = circle_key_stride_for(most);
}

/// The circles of the initial bodies fit 32-bit indices and their keys the
/// 32-bit halves of a pair key.
template <class Shape, bool OneCircle>
void check_capacity(const BodyStore<OneCircle>& store, std::span<const BodyInit> init) {
    const std::size_t n = init.size();
    std::size_t nc = 0;
    for (const BodyInit& s : init)
        nc += static_cast<std::size_t>(store.geometry[BodyStore<OneCircle>::kind_index(s.kind)].n_circles);
    require(nc <= static_cast<std::size_t>(std::numeric_limits<index_t>::max()) &&
                n * static_cast<std::size_t>(store.key_stride) <= max_circle_keys,
            "a simulation holds at most 2^31 circles and 2^32 / ", store.key_stride, " bodies of shape::", Shape::name,
            " (32-bit circle indices and keys); got ", n, " bodies of ", nc, " circles");
}

/// Every circle of every initial body inside the container (overlapping a wall
/// by less than 1 - inside_radius_fraction of its radius, as a settled body
/// does), and inside the walls of a boundary whose walls are not the
/// container's sides (the hopper's inclined walls: Boundary::inside).
template <class Shape, class Boundary, bool OneCircle>
void check_bodies_inside(const Shape& shape, const Boundary& boundary, const BodyStore<OneCircle>& store,
                         std::span<const BodyInit> init) {
    const boundary::Rect box = boundary.container();
    for (std::size_t b = 0; b < init.size(); ++b) {
        const BodyInit& s = init[b];
        const BodyGeometry& g = store.geometry[BodyStore<OneCircle>::kind_index(s.kind)];
        for (int c = 0; c < g.n_circles; ++c) {
            const double ct = std::cos(s.theta), st = std::sin(s.theta);
            const auto cc = static_cast<std::size_t>(c);
            const double cx = s.x + ct * g.offset_x[cc] - st * g.offset_y[cc];
            const double cy = s.y + st * g.offset_x[cc] + ct * g.offset_y[cc];
            const double r = inside_radius_fraction * g.radius[cc] * s.scale;
            require(cx - r >= box.x_min && cx + r <= box.x_max && cy - r >= box.y_min && cy + r <= box.y_max, "body ",
                    b, " (", shape::kind_name(shape, s.kind), " at x = ", s.x, ", y = ", s.y,
                    ") is outside the container [", box.x_min, ", ", box.x_max, "] x [", box.y_min, ", ", box.y_max,
                    "]");
            if constexpr (requires(const Boundary bd) { bd.inside(0.0, 0.0); })
                require(boundary.inside(cx, cy), "body ", b, " (", shape::kind_name(shape, s.kind), " at x = ", s.x,
                        ", y = ", s.y, ") has a circle centred at (", cx, ", ", cy, ") outside the walls of ",
                        Boundary::name);
        }
    }
}

/// The shortest contact time of the scene: over the kinds present, every pair
/// of their circles and every circle against a wall, at the smallest and
/// largest body scale of each kind (polydisperse discs), at the check's impact
/// speed; returns the time and sets `speed` to that speed.
template <class Law, bool OneCircle>
double shortest_contact_time(const Law& law, const SimulationDef& def, const BodyStore<OneCircle>& store,
                             const boundary::Rect& box, double& speed) {
    const KindSizes& z = store.sizes;
    // (a gravity of 0 gives a free-fall speed of 0: then min_impact_speed)
    const double v = def.impact_speed > 0 ? def.impact_speed : std::sqrt(2.0 * def.gravity * box.height());
    speed = std::max(v, min_impact_speed);
    double tc = std::numeric_limits<double>::infinity();
    for (int ki = 0; ki < max_kinds; ++ki) {
        const auto kiu = static_cast<std::size_t>(ki);
        if (!z.present[kiu]) continue;
        const BodyGeometry& gi = store.geometry[kiu];
        for (int kj = 0; kj < max_kinds; ++kj) {
            const auto kju = static_cast<std::size_t>(kj);
            if (!z.present[kju]) continue;
            const BodyGeometry& gj = store.geometry[kju];
            for (double si : {z.scale_min[kiu], z.scale_max[kiu]})
                for (double sj : {z.scale_min[kju], z.scale_max[kju]}) {
                    const double mi = gi.mass * (si * si), mj = gj.mass * (sj * sj), m = mi * mj / (mi + mj);
                    for (int ci = 0; ci < gi.n_circles; ++ci)
                        for (int cj = 0; cj < gj.n_circles; ++cj) {
                            const double ra = gi.radius[static_cast<std::size_t>(ci)] * si;
                            const double rb = gj.radius[static_cast<std::size_t>(cj)] * sj;
                            tc = std::min(tc, law.contact_time(m, ra * rb / (ra + rb), speed));
                        }
                }
        }
        for (double si : {z.scale_min[kiu], z.scale_max[kiu]})
            for (int ci = 0; ci < gi.n_circles; ++ci)
                tc = std::min(
                    tc, law.contact_time(gi.mass * (si * si), gi.radius[static_cast<std::size_t>(ci)] * si, speed));
    }
    return tc;
}

/// dt resolves the shortest contact with at least min_steps_per_contact steps
/// (fewer warns; fewer than hard_steps_fraction of it is an error). Returns
/// the shortest contact time.
template <class Law, bool OneCircle>
double check_time_step(const Law& law, const SimulationDef& def, const BodyStore<OneCircle>& store,
                       const boundary::Rect& box) {
    double speed = 0;
    const double tc = shortest_contact_time(law, def, store, box, speed);
    const double steps = tc / def.dt;
    require(steps >= hard_steps_fraction * def.min_steps_per_contact, "time step dt = ", def.dt,
            " resolves the shortest contact (t_c = ", tc, " at impact speed ", speed, ") with only ", steps,
            " steps; use dt <= ", tc / def.min_steps_per_contact);
    if (steps < def.min_steps_per_contact)
        warn(cat("time step dt = ", def.dt, " resolves the shortest contact (t_c = ", tc, " at impact speed ", speed,
                 ") with ", steps, " steps, fewer than ", def.min_steps_per_contact));
    return tc;
}

/// O(N) over the pair list just built (it holds every pair closer than
/// R_a + R_b + skin): no two circles of different bodies overlap by more than
/// max_initial_overlap of the smaller radius, none are coincident (which
/// would divide by zero in the first force evaluation).
template <class List, bool OneCircle>
void check_initial_overlaps(const SimulationDef& def, const BodyStore<OneCircle>& store, const List& pairs) {
    const CircleView c = store.view();
    const double tol = def.max_initial_overlap;
    std::size_t bad = 0, first = 0;  // first: the worst (coincident, else the largest relative overlap)
    double worst = 0;
    geometry::for_each_pair_gap(c, pairs, [&](std::size_t k, std::size_t i, std::size_t j, const geometry::PairGap& g) {
        if (!g.touching()) return;
        const double rel = g.distance2() == 0 ? std::numeric_limits<double>::infinity()
                                              : g.overlap() / std::min(c.radius[i], c.radius[j]);
        if (rel > tol) {
            if (bad == 0 || rel > worst) {
                first = k;
                worst = rel;
            }
            ++bad;
        }
    });
    if (bad == 0) return;
    const auto i = static_cast<std::size_t>(pairs.a[first]), j = static_cast<std::size_t>(pairs.b[first]);
    auto body_of = [&](std::size_t ci) { return store.bodies.id[store.body_of_circle(ci)]; };
    auto circle = [&](std::size_t ci) {
        return cat("circle ", store.circle_keys[ci] - store.key_stride * body_of(ci), " of body ", body_of(ci),
                   " (radius ", c.radius[ci], ", centre (", c.x[ci], ", ", c.y[ci], "))");
    };
    const geometry::PairGap g = geometry::pair_gap(c.x[i], c.y[i], c.radius[i], c.x[j], c.y[j], c.radius[j]);
    const double overlap = g.overlap();
    const std::string more = bad > 1 ? cat("; ", bad, " pairs of circles in all") : std::string();
    if (g.dx == 0 && g.dy == 0)
        throw error(cat("initial bodies ", body_of(i), " and ", body_of(j),
                        " have coincident circle centres: ", circle(i), " and ", circle(j), more));
    throw error(cat("initial bodies ", body_of(i), " and ", body_of(j), " overlap by ", overlap, " d, ",
                    overlap / std::min(c.radius[i], c.radius[j]), " of the smaller radius (max_initial_overlap = ", tol,
                    "): ", circle(i), " and ", circle(j), more));
}

}  // namespace grainflow::detail
