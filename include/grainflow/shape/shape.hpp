#pragma once
// Shape policies: which bodies a scene holds and of which circles they are made.
//
//   shape::Disc      one circle per body; the circle arrays *are* the body arrays
//                    (no circle-to-body map, no force reduction: zero overhead);
//   shape::Dumbbell  every body is two touching circles;
//   shape::Mixture   discs and dumbbells in one scene, the kind stored per body.
//
// PHYSICS.md section 2. Reduced units: length d (the diameter of one circle of a
// dumbbell), areal density rho, so mass = rho * area. All default bodies have the
// area pi/2: a disc of diameter sqrt(2), or a dumbbell of two touching circles of
// diameter 1 with centres at +-1/2 along the body's axis.
#include <array>
#include <cmath>
#include <concepts>
#include <numbers>
#include <string_view>

#include "../error.hpp"

namespace grainflow {

/// The kind of a body, stored per body (an int8 column) in every scene.
enum class BodyKind : std::int8_t { disc = 0, dumbbell = 1 };

inline std::string_view to_string(BodyKind k) { return k == BodyKind::disc ? "disc" : "dumbbell"; }
/// Parses "disc" or "dumbbell"; any other name is an error that lists the known ones.
inline BodyKind body_kind_from_string(std::string_view name) {
    if (name == "disc") return BodyKind::disc;
    if (name == "dumbbell") return BodyKind::dumbbell;
    throw error(detail::cat("unknown body kind '", name, "' (known: disc, dumbbell)"));
}

/// Rigid geometry and mass properties of one kind of body, in its body frame.
struct BodyGeometry {
    static constexpr int max_circles = 2;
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

/// Parameters of a dumbbell body: two touching circles (centre distance = diameter).
struct DumbbellDef {
    double circle_diameter = 1.0;  ///< [d]
    double density = 1.0;          ///< areal density [rho]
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
    // each circle: m r^2/2 about its own centre, plus m r^2 by parallel axes
    g.inertia = 2 * (0.5 * m_circle * r * r + m_circle * r * r);
    g.bounding_radius = 2 * r;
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
    bool accepts(BodyKind) const { return true; }
    BodyGeometry geometry(BodyKind k) const {
        return k == BodyKind::disc ? disc_geometry(disc) : dumbbell_geometry(dumbbell);
    }
};

/// What a shape policy must provide.
template <class S>
concept ShapePolicy = requires(const S s, BodyKind k) {
    { S::name } -> std::convertible_to<std::string_view>;
    { S::one_circle_per_body } -> std::convertible_to<bool>;
    { s.accepts(k) } -> std::same_as<bool>;
    { s.geometry(k) } -> std::same_as<BodyGeometry>;
};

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
