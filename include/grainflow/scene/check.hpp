#pragma once
// The checks of a scene as a whole, made once its sections are read
// (scene.hpp): the fill fits the silo, the orifice the wall, the reinsertion
// band the walls, and the library's own checks of the silo, each said with
// the key to change.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "definition.hpp"
#include "json_reader.hpp"

namespace grainflow::scene {

namespace detail {

/// The consistency of the whole: the fill fits, the orifice fits the wall,
/// the library's own checks of the silo (with the largest circle).
inline void check_scene(Scene& sc) {
    Geometry& g = sc.geometry;
    Particles& p = sc.particles;
    const double width = 2 * g.half_width;
    // the loose fill's height: the random fill's region at fill_phi, or the lattice's exact height
    p.loose_height = at_path("particles.N", [&] {
        if (discs_only(sc)) {
            const shape::Disc disc;
            return p.fill == fill::Method::random ? fill::region_height(disc, width, p.N, 0.0, p.fill_phi)
                                                  : fill::lattice_height(disc, width, p.N, 0.0);
        }
        const shape::Mixture mix;
        return p.fill == fill::Method::random ? fill::region_height(mix, width, p.N, p.X_db, p.fill_phi)
                                              : fill::lattice_height(mix, width, p.N, p.X_db);
    });
    if (!p.sizes.mono()) p.loose_height *= p.sizes.mean_square() * p.sizes.max_scale();  // room for the larger discs
    {
        // a region lower than one body places none (fill::place's "does not fit in the fill region")
        const double body = 2 * (discs_only(sc) ? std::numbers::sqrt2 / 2 : 1.0) * p.sizes.max_scale();
        if (p.loose_height < body)
            throw SceneError(cat("geometry.half_width = ", g.half_width, ": the loose fill of ", p.N,
                                 " bodies across the silo is ", p.loose_height, " high, lower than one body (", body,
                                 "): a narrower silo or more bodies"));
    }
    const double y0 = fill_bottom(sc);
    if (!g.wall_height_given) {
        // the walls 10 above the loose fill, whatever the orifice: one settled bed serves a sweep over W or L
        g.wall_height = y0 + p.loose_height + 10;
    } else if (y0 + p.loose_height >= g.wall_height) {
        throw SceneError(cat("particles.N = ", p.N, ": the loose fill (", fill::to_string(p.fill),
                             p.fill == fill::Method::random ? cat(" at fill_phi ", p.fill_phi) : std::string(),
                             ") reaches y = ", y0 + p.loose_height, ", above the walls (geometry.wall_height = ",
                             g.wall_height, "); fewer bodies, a wider silo or higher walls"));
    }
    sc.echo["geometry"]["wall_height"] = g.wall_height;
    if (g.silo == Silo::lateral && g.bottom + g.W > g.wall_height)
        throw SceneError(cat("geometry.W = ", g.W, " with bottom = ", g.bottom, ": the orifice top (bottom + W = ",
                             g.bottom + g.W, ") is above the wall top (geometry.wall_height = ", g.wall_height, ")"));
    // the largest circle (shape/shape.hpp): a disc's diameter is sqrt 2, a dumbbell's circles' 1
    const double largest = (p.X_db < 1 ? std::numbers::sqrt2 : 1.0) * (p.sizes.mono() ? 1.0 : p.sizes.max_scale());
    // the library's checks below (validate(largest)) with the keys in front: the
    // opening (base_orifices with L = 0: one of 2W) and the silo wider than a circle
    const bool one_opening = g.silo == Silo::base_orifices && g.L == 0;
    if ((one_opening ? 2 * g.W : g.W) <= largest)
        throw SceneError(cat("geometry.W = ", g.W, one_opening ? cat(" with L = 0 (one opening of 2W = ", 2 * g.W, ")")
                                                               : std::string(),
                             ": the orifice must be wider than the largest circle diameter (", largest,
                             p.X_db < 1 ? ": the discs" : ": the dumbbells' circles", ")"));
    if (width <= largest)
        throw SceneError(cat("geometry.half_width = ", g.half_width, ": the silo (2 half_width = ", width,
                             ") cannot hold the largest circle (diameter ", largest, ")"));
    at_path("geometry", [&] {
        switch (g.silo) {
            case Silo::lateral: boundary::LateralOrifice(lateral_def(g)).validate(largest); break;
            case Silo::base_orifices: boundary::BaseOrifices(base_def(g)).validate(largest); break;
            case Silo::hopper: boundary::Hopper(hopper_def(g)).validate(largest); break;
        }
    });
    if (g.silo == Silo::hopper) {
        // reinsertion spreads bodies over the whole width: the settled bed must fill
        // the cone and reach the vertical walls (at most the densest packing of discs);
        // every body has area pi/2 (a disc sqrt 2 across, a dumbbell's two circles of 1)
        const double cone = (g.W + 2 * g.half_width) / 2 * y0;
        const double area = static_cast<double>(p.N) * (std::numbers::pi / 2) * p.sizes.mean_square();
        if (area / (std::numbers::pi / (2 * std::sqrt(3.0))) <= cone)
            throw SceneError(cat("particles.N = ", p.N, ": too few bodies to fill the hopper's cone (area ", cone,
                                 " below y = ", y0, "); reinsertion needs the bed to reach above it"));
    }
    at_path("phases.discharge.reinsertion", [&] { sc.phases.reinsertion.validate(); });
    {
        // the band starts gap above the settled bed's top, which is at least
        // the bodies' area over the width at the densest packing of discs
        const auto& r = sc.phases.reinsertion;
        // (every body has area pi/2: a disc of diameter sqrt 2, a dumbbell of two circles of diameter 1)
        const double area = static_cast<double>(p.N) * (std::numbers::pi / 2) * p.sizes.mean_square();
        const double lowest_top = std::max(y0, area / (width * std::numbers::pi / (2 * std::sqrt(3.0))));
        if (lowest_top + r.gap + r.band_height > g.wall_height)
            throw SceneError(cat("phases.discharge.reinsertion.gap = ", r.gap, ": the reinsertion band (gap ", r.gap,
                                 " + band_height ", r.band_height, " above the settled bed, whose top is at least ",
                                 lowest_top, ") reaches above the walls (geometry.wall_height = ", g.wall_height, ")"));
    }
}

}  // namespace detail

}  // namespace grainflow::scene
