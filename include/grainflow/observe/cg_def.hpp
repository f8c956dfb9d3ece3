#pragma once
// observe::CoarseGrainDef: the coarse-graining observer's settings (the grid,
// the kernel, the frames, the ratio fields' threshold, the mu(I) table;
// docs/physics.md, "Coarse-graining"; docs/scenes.md, observers.coarse_grain),
// the grid's size they give, and their checks.
#include <cstdint>
#include <utility>

#include "../error.hpp"
#include "cg_grid.hpp"

namespace grainflow::observe {

struct CoarseGrainDef {
    // the grid: points x0, x0 + h, ... up to x1 (and y); the study's lateral grid
    double x0 = -38.5, x1 = 48.5;  ///< [d]
    double y0 = 1.5, y1 = 148.5;   ///< [d]
    double spacing = 1.0;          ///< h [d]
    double width = 1.414;          ///< kernel width w [d] (docs/physics.md, "Coarse-graining")
    double cut = 3.0;              ///< kernel cut-off radius in units of w
    std::int64_t sample_every = 100;  ///< steps between frames (100 x dt 1e-4 = the study's 0.01)
    /// A frame's point enters the ratio fields only where its phi >= phi_min
    /// (a point reached only by the kernel's tail of one grain has no flow
    /// to speak of). In [0, 1).
    double phi_min = 0.05;
    bool contact_stress = true;  ///< false: no contact stress (and no P, tau, mu, I): the cheaper fields only
    // the mu(I) table (mu_of_i): points of the averaged fields with
    double flow_phi_min = 0.5;    ///< <phi> >= this ...
    double flow_shear_min = 0.0;  ///< ... and shear_rate > this [1/sqrt(d/g)], <P> > 0
    double log10_i_min = -4, log10_i_max = 0;  ///< bins in log10 I
    int i_bins = 16;

    /// The study's grids (docs/physics.md, "Coarse-graining").
    static CoarseGrainDef lateral_study() { return {}; }
    static CoarseGrainDef two_orifice_study() {
        CoarseGrainDef d;
        d.x0 = -68.5;
        d.x1 = 68.5;
        return d;
    }
};

namespace cg {

/// The largest kernel cut-off (units of w): the kernel is exp(-36) = 2.3e-16
/// of its peak there, below what a double adds to it, and erf_from's tables
/// end at 6 (cg_kernel.hpp: every |t| <= c inside the cut circle).
inline constexpr double max_cut = 6;
static_assert(max_cut <= detail::ErfTable::x_max);
/// The largest phi_min: below 1 (CoarseGrainDef: [0, 1)), as the closed bound
/// that require_in_range takes. Discs cover at most pi/(2 sqrt 3) = 0.907 of
/// the plane, so a threshold near 1 leaves few valid frames, and 1 none.
inline constexpr double max_phi_min = 0.999;
/// The most mu(I) bins: 1e4 bins over the default 4 decades of I are 4e-4
/// wide in log10 I, finer than the grid's points fill (the study's grid has
/// 1.3e4 points); a larger count is a mistake in the scene.
inline constexpr int max_i_bins = 10000;
/// The most grid points: the observer holds 43 doubles a point
/// (CoarseGrain::storage_bytes: 18 planes and 25 sums), 34 GB at 1e8 points,
/// and the grid's nx and ny are ints (scene.hpp's memory estimate refuses
/// smaller grids that the machine cannot hold).
inline constexpr double max_grid_points = 1e8;

/// The grid's columns and rows for `def` (as doubles: before the
/// max_grid_points cap is checked).
inline std::pair<double, double> grid_points(const CoarseGrainDef& def) {
    return {points_along(def.x0, def.x1, def.spacing), points_along(def.y0, def.y1, def.spacing)};
}

/// Every check of `def`, each message naming the quantity and its value
/// (grainflow::error); CoarseGrain's constructor runs them before any work.
inline void check(const CoarseGrainDef& def) {
    require_rectangle("CoarseGrain", {"x0", "x1", "y0", "y1"}, def.x0, def.x1, def.y0, def.y1);
    require_positive("CoarseGrain grid spacing", def.spacing);
    require_positive("CoarseGrain kernel width w", def.width);
    require_positive("CoarseGrain kernel cut-off (in units of w)", def.cut);
    require(def.cut <= max_cut, "CoarseGrain kernel cut-off must be <= ", max_cut,
            " w (the kernel is exp(-36) there), got ", def.cut);
    require(def.sample_every > 0, "CoarseGrain sample_every must be > 0, got ", def.sample_every);
    require_in_range("CoarseGrain phi_min", def.phi_min, 0.0, max_phi_min);
    require_in_range("CoarseGrain flow_phi_min", def.flow_phi_min, 0.0, 1.0);
    require_non_negative("CoarseGrain flow_shear_min", def.flow_shear_min);
    require_finite("CoarseGrain log10_i_min", def.log10_i_min);
    require_finite("CoarseGrain log10_i_max", def.log10_i_max);
    require(def.log10_i_max > def.log10_i_min, "CoarseGrain log10_i_max (", def.log10_i_max,
            ") must be > log10_i_min (", def.log10_i_min, ")");
    require(def.i_bins > 0 && def.i_bins <= max_i_bins, "CoarseGrain i_bins must be in [1, ", max_i_bins, "], got ",
            def.i_bins);
    const auto [nx, ny] = grid_points(def);
    require(nx * ny <= max_grid_points, "CoarseGrain grid of ", nx, " x ", ny, " points is too large (at most 1e8)");
}

}  // namespace cg
}  // namespace grainflow::observe
