#pragma once
// A shape written outside the library, as a user writes one: trimers (three
// fused circles in a row, straight or bent) mixed with the study's discs.
// Nothing in include/grainflow knows about it; it is a struct with the four
// members of grainflow::shape::ShapePolicy and a kind_name. Used by
// examples/trimer.cpp and unit-tested in tests/shape/user_shape.cpp.
//
// Geometry: three circles of diameter d, each touching the next (centre
// distance d, as the dumbbell's two circles); the bend is the angle at the
// middle circle between the two bonds, 180 degrees for a straight trimer and
// at least 60 (where the end circles touch). shape::rigid_geometry puts the
// origin at the centre of mass and computes the mass and the moment of
// inertia of the three circles exactly.
#include <cmath>
#include <numbers>
#include <string_view>

#include <grainflow/shape/shape.hpp>

namespace user {

namespace gf = grainflow;

struct TrimerDef {
    double circle_diameter = 1.0;  ///< [d]
    double bend = 180.0;           ///< angle at the middle circle between the bonds [degrees], in [60, 180]
    double density = 1.0;          ///< areal density [rho]
};

/// The trimer's geometry in its body frame (the axis of a straight trimer along x).
inline gf::BodyGeometry trimer_geometry(const TrimerDef& def) {
    gf::require_positive("trimer circle diameter", def.circle_diameter);
    gf::require_in_range("trimer bend [degrees]", def.bend, 60.0, 180.0);
    const double d = def.circle_diameter, r = d / 2;
    const double half = 0.5 * def.bend * std::numbers::pi / 180;  // each bond at half the bend from the -y axis
    const gf::shape::Circle circles[3] = {{-d * std::sin(half), -d * std::cos(half), r},
                                          {0.0, 0.0, r},
                                          {d * std::sin(half), -d * std::cos(half), r}};
    return gf::shape::rigid_geometry(circles, def.density);
}

/// Discs (BodyKind::disc) and trimers (BodyKind{2}) in one scene.
struct Trimers {
    static constexpr std::string_view name = "trimers";
    static constexpr bool one_circle_per_body = false;
    static constexpr gf::BodyKind trimer{2};

    gf::shape::DiscDef disc{};
    TrimerDef trimer_def{};

    bool accepts(gf::BodyKind k) const { return k == gf::BodyKind::disc || k == trimer; }
    gf::BodyGeometry geometry(gf::BodyKind k) const {
        return k == trimer ? trimer_geometry(trimer_def) : gf::shape::disc_geometry(disc);
    }
    std::string_view kind_name(gf::BodyKind k) const { return k == trimer ? "trimer" : "disc"; }
};

}  // namespace user
