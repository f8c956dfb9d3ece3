#pragma once
// Shape policies: which bodies a scene holds and of which circles they are made.
//
//   shape::Disc      one circle per body; the circle arrays *are* the body arrays
//                    (no circle-to-body map, no force reduction: zero overhead);
//   shape::Dumbbell  every body is two touching circles;
//   shape::Mixture   discs and dumbbells in one scene, the kind stored per body.
//
// A shape is data a policy supplies: for each kind it accepts, a BodyGeometry
// (a rigid set of up to 16 circles in the body frame, with the body's mass,
// moment of inertia and bounding radius). A user shape is a struct with the
// four members of ShapePolicy (and an optional kind_name); kinds 0 and 1 are
// the disc and the dumbbell by convention, a user's own kinds are BodyKind{2}
// .. BodyKind{7}. shape::rigid_geometry() makes a geometry from circles, with
// the centre of mass, mass, inertia and bounding radius computed exactly
// (examples/trimer.cpp, tests/shape/user_shape.cpp).
//
// docs/physics.md, "Bodies" and "Units". Reduced units: length d (the diameter of one circle of a
// dumbbell), areal density rho, so mass = rho * area. All default bodies have the
// area pi/2: a disc of diameter sqrt(2), or a dumbbell of two touching circles of
// diameter 1 with centres at +-1/2 along the body's axis.
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <numbers>
#include <span>
#include <string>
#include <string_view>

#include "../body_kind.hpp"
#include "../error.hpp"

namespace grainflow {

/// Rigid geometry and mass properties of one kind of body, in its body frame,
/// whose origin is the centre of mass.
struct BodyGeometry {
    /// Circles a body may have. Circle keys are body id * stride + circle
    /// number, the stride the smallest power of two >= 2 holding the most
    /// circles of a kind the shape accepts (2 for the study's shapes).
    static constexpr int max_circles = 16;
    int n_circles = 1;
    std::array<double, max_circles> offset_x{};  ///< circle centres in the body frame [d]
    std::array<double, max_circles> offset_y{};
    std::array<double, max_circles> radius{};  ///< circle radii [d]
    double mass = 0;                           ///< [rho d^2]
    double inertia = 0;                        ///< about the centre of mass [rho d^4]
    double bounding_radius = 0;                ///< radius of the smallest centred circle holding the body [d]
};

namespace shape {

/// Parameters of a disc body.
struct DiscDef {
    double diameter = std::numbers::sqrt2;  ///< [d]; the study's sqrt(2): area pi/2
    double density = 1.0;                   ///< areal density [rho]
};

/// How a dumbbell's moment of inertia is summed over its two circles.
///   plane:   each circle a uniform disc, m r^2/2 about its centre (the exact
///            2D body: 3 pi/16 = 0.589 for circles of d = 1, density 1);
///   spheres: each circle a solid sphere of the same mass, 2 m r^2/5 about its
///            centre, as LAMMPS' fix rigid/small sums a body of spheres
///            (7 pi/40 = 0.550): to replay a LAMMPS study (docs/physics.md).
enum class DumbbellInertia { plane, spheres };

/// Parameters of a dumbbell body: two touching circles (centre distance = diameter).
struct DumbbellDef {
    double circle_diameter = 1.0;  ///< [d]
    double density = 1.0;          ///< areal density [rho]
    DumbbellInertia inertia = DumbbellInertia::plane;
};

inline BodyGeometry disc_geometry(const DiscDef& def) {
    require_positive("disc diameter", def.diameter);
    require_positive("disc density", def.density);
    BodyGeometry g;
    const double r = 0.5 * def.diameter;
    g.n_circles = 1;
    g.radius[0] = r;
    g.mass = def.density * std::numbers::pi * r * r;
    g.inertia = 0.5 * g.mass * r * r;  // uniform disc
    g.bounding_radius = r;
    return g;
}

inline BodyGeometry dumbbell_geometry(const DumbbellDef& def) {
    require_positive("dumbbell circle diameter", def.circle_diameter);
    require_positive("dumbbell density", def.density);
    BodyGeometry g;
    const double r = 0.5 * def.circle_diameter;
    g.n_circles = 2;
    g.offset_x = {-r, r};  // touching: centres +-d/2 along the axis
    g.radius = {r, r};
    const double m_circle = def.density * std::numbers::pi * r * r;
    g.mass = 2 * m_circle;
    // each circle: m r^2/2 (a disc) or 2 m r^2/5 (a sphere) about its own
    // centre, plus m r^2 by parallel axes
    const double own = def.inertia == DumbbellInertia::plane ? 0.5 : 0.4;
    g.inertia = 2 * (own * m_circle * r * r + m_circle * r * r);
    g.bounding_radius = 2 * r;
    return g;
}

/// A circle of a rigid body, in any frame (rigid_geometry moves it to the centre of mass).
struct Circle {
    double x = 0, y = 0;  ///< centre [d]
    double radius = 0;    ///< [d]
};

/// The geometry of a rigid body of uniform areal density made of `circles`
/// that do not overlap (they may touch): the circles are shifted so that the
/// origin is the centre of mass, the mass is density x the sum of the circle
/// areas and the inertia the sum of m r^2/2 + m |c|^2 (exact for touching or
/// separate circles; overlapping circles would count the lens twice, and are an
/// error). Between 1 and BodyGeometry::max_circles circles; a bounding radius
/// max |c| + r.
inline BodyGeometry rigid_geometry(std::span<const Circle> circles, double density = 1.0) {
    require(!circles.empty() && circles.size() <= static_cast<std::size_t>(BodyGeometry::max_circles),
            "rigid_geometry: a body has 1 to ", BodyGeometry::max_circles, " circles, got ", circles.size());
    require_positive("rigid_geometry density", density);
    double area = 0, cx = 0, cy = 0;
    for (std::size_t i = 0; i < circles.size(); ++i) {
        const Circle& c = circles[i];
        require_finite(detail::cat("rigid_geometry circle ", i, " x"), c.x);
        require_finite(detail::cat("rigid_geometry circle ", i, " y"), c.y);
        require_positive(detail::cat("rigid_geometry circle ", i, " radius"), c.radius);
        const double a = std::numbers::pi * c.radius * c.radius;
        area += a;
        cx += a * c.x;
        cy += a * c.y;
    }
    cx /= area;
    cy /= area;
    for (std::size_t i = 0; i < circles.size(); ++i)
        for (std::size_t j = i + 1; j < circles.size(); ++j) {
            const double d = std::hypot(circles[i].x - circles[j].x, circles[i].y - circles[j].y);
            const double rs = circles[i].radius + circles[j].radius;
            require(d >= rs * (1 - 1e-12), "rigid_geometry: circles ", i, " and ", j, " overlap (centre distance ", d,
                    ", radii sum ", rs, "): the sum of circle areas would count their lens twice");
        }
    BodyGeometry g;
    g.n_circles = static_cast<int>(circles.size());
    for (std::size_t i = 0; i < circles.size(); ++i) {
        const Circle& c = circles[i];
        const double ox = c.x - cx, oy = c.y - cy, m = density * std::numbers::pi * c.radius * c.radius;
        g.offset_x[i] = ox;
        g.offset_y[i] = oy;
        g.radius[i] = c.radius;
        g.mass += m;
        g.inertia += 0.5 * m * c.radius * c.radius + m * (ox * ox + oy * oy);
        g.bounding_radius = std::max(g.bounding_radius, std::hypot(ox, oy) + c.radius);
    }
    return g;
}

/// One circle per body: the simulation aliases the circle view onto the body
/// arrays and skips the circle update and the force reduction altogether.
struct Disc {
    static constexpr std::string_view name = "disc";
    static constexpr bool one_circle_per_body = true;
    DiscDef disc{};
    bool accepts(BodyKind k) const { return k == BodyKind::disc; }
    BodyGeometry geometry(BodyKind) const { return disc_geometry(disc); }
};

/// Every body is a dumbbell.
struct Dumbbell {
    static constexpr std::string_view name = "dumbbell";
    static constexpr bool one_circle_per_body = false;
    DumbbellDef dumbbell{};
    bool accepts(BodyKind k) const { return k == BodyKind::dumbbell; }
    BodyGeometry geometry(BodyKind) const { return dumbbell_geometry(dumbbell); }
};

/// Discs and dumbbells; the kind is stored per body.
struct Mixture {
    static constexpr std::string_view name = "mixture";
    static constexpr bool one_circle_per_body = false;
    DiscDef disc{};
    DumbbellDef dumbbell{};
    bool accepts(BodyKind k) const { return k == BodyKind::disc || k == BodyKind::dumbbell; }
    BodyGeometry geometry(BodyKind k) const {
        return k == BodyKind::disc ? disc_geometry(disc) : dumbbell_geometry(dumbbell);
    }
};

/// What a shape policy must provide. `accepts(k)` says whether the shape holds
/// kind k (the simulation asks for every k in [0, max_kinds)); `geometry(k)`
/// gives a kind's circles and mass properties (asked once, at construction);
/// `one_circle_per_body` promises that every kind is one circle centred on the
/// body (the zero-overhead path: no circle arrays, no reduction).
template <class S>
concept ShapePolicy = requires(const S s, BodyKind k) {
    { S::name } -> std::convertible_to<std::string_view>;
    { S::one_circle_per_body } -> std::convertible_to<bool>;
    { s.accepts(k) } -> std::same_as<bool>;
    { s.geometry(k) } -> std::same_as<BodyGeometry>;
};

/// The name of kind k in messages and outputs: the shape's kind_name(k) if it
/// has one, else to_string(k) ("disc", "dumbbell", "kind N").
template <class S>
std::string kind_name(const S& s, BodyKind k) {
    if constexpr (requires { { s.kind_name(k) } -> std::convertible_to<std::string_view>; })
        return std::string(s.kind_name(k));
    else
        return std::string(to_string(k));
}

/// static_assert helper that says what a candidate shape lacks.
template <class S>
constexpr bool check_shape() {
    static_assert(
        requires { S::name; }, "shape policy: needs `static constexpr std::string_view name`");
    static_assert(
        requires { S::one_circle_per_body; }, "shape policy: needs `static constexpr bool one_circle_per_body`");
    static_assert(
        requires(const S s, BodyKind k) {
            { s.accepts(k) } -> std::same_as<bool>;
        },
        "shape policy: needs `bool accepts(BodyKind) const`");
    static_assert(
        requires(const S s, BodyKind k) {
            { s.geometry(k) } -> std::same_as<BodyGeometry>;
        },
        "shape policy: needs `BodyGeometry geometry(BodyKind) const`");
    return ShapePolicy<S>;
}

}  // namespace shape
}  // namespace grainflow
