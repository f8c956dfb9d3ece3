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

/// The grid's columns and rows for `def` (as doubles: before the 1e8 cap is checked).
inline std::pair<double, double> grid_points(const CoarseGrainDef& def) {
    return {points_along(def.x0, def.x1, def.spacing), points_along(def.y0, def.y1, def.spacing)};
}

/// Every check of `def`, each message naming the quantity and its value
/// (grainflow::error); CoarseGrain's constructor runs them before any work.
inline void check(const CoarseGrainDef& def) {
    require_finite("CoarseGrain x0", def.x0);
    require_finite("CoarseGrain x1", def.x1);
    require_finite("CoarseGrain y0", def.y0);
    require_finite("CoarseGrain y1", def.y1);
    require_positive("CoarseGrain grid spacing", def.spacing);
    require(def.x1 > def.x0, "CoarseGrain x1 (", def.x1, ") must be > x0 (", def.x0, ")");
    require(def.y1 > def.y0, "CoarseGrain y1 (", def.y1, ") must be > y0 (", def.y0, ")");
    require_positive("CoarseGrain kernel width w", def.width);
    require_positive("CoarseGrain kernel cut-off (in units of w)", def.cut);
    require(def.cut <= 6, "CoarseGrain kernel cut-off must be <= 6 w (the kernel is exp(-36) there), got ",
            def.cut);
    require(def.sample_every > 0, "CoarseGrain sample_every must be > 0, got ", def.sample_every);
    require_in_range("CoarseGrain phi_min", def.phi_min, 0.0, 0.999);
    require_in_range("CoarseGrain flow_phi_min", def.flow_phi_min, 0.0, 1.0);
    require_non_negative("CoarseGrain flow_shear_min", def.flow_shear_min);
    require_finite("CoarseGrain log10_i_min", def.log10_i_min);
    require_finite("CoarseGrain log10_i_max", def.log10_i_max);
    require(def.log10_i_max > def.log10_i_min, "CoarseGrain log10_i_max (", def.log10_i_max,
            ") must be > log10_i_min (", def.log10_i_min, ")");
    require(def.i_bins > 0 && def.i_bins <= 10000, "CoarseGrain i_bins must be in [1, 10000], got ", def.i_bins);
    const auto [nxd, nyd] = grid_points(def);
    require(nxd * nyd <= 1e8, "CoarseGrain grid of ", nxd, " x ", nyd, " points is too large (at most 1e8)");
}

}  // namespace cg
}  // namespace grainflow::observe
