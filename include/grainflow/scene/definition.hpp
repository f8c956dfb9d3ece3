#pragma once
// A scene's definition (scene.hpp reads it from JSON, docs/scenes.md): the
// Scene and its sections with the study's defaults, SceneError, and the
// library's definitions a scene makes (its silo, its fill).
#include <cstdint>
#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../boundary/hopper.hpp"
#include "../boundary/silos.hpp"
#include "../contact/hertz_history.hpp"
#include "../error.hpp"
#include "../fill.hpp"
#include "../observe/coarse_grain.hpp"
#include "../observe/order_parameter.hpp"
#include "../observe/region.hpp"
#include "../reinsertion.hpp"
#include "../shape/shape.hpp"

namespace grainflow::scene {

/// A bad scene: the message starts with the key path (or the file, line and column).
class SceneError : public error {
public:
    using error::error;
};

enum class Silo { lateral, base_orifices, hopper };

struct Geometry {
    Silo silo = Silo::lateral;
    double half_width = 50;  ///< side walls at +-half_width [d]
    double wall_height = 0;  ///< [d]; filled in: the loose fill's top + 10 unless given
    bool wall_height_given = false;
    double W = 25;           ///< orifice width [d]
    double bottom = 3.5;     ///< lateral: the orifice's lower edge [d]
    bool right_wall = true;  ///< lateral: the orifice in the right wall
    double L = 10;           ///< base_orifices: gap between the two orifices' inner edges [d]
    double half_angle = 30;  ///< hopper: inclined walls from the vertical [degrees]
};

struct Particles {
    std::size_t N = 15000;
    double X_db = 0.5;  ///< number fraction of dumbbells
    std::uint64_t seed = 1;
    fill::Method fill = fill::Method::random;
    double fill_phi = fill::default_area_fraction;
    fill::SizeDistribution sizes{};  ///< discs only (X_db = 0)
    shape::DumbbellInertia dumbbell_inertia = shape::DumbbellInertia::plane;
    double loose_height = 0;         ///< filled in: the height of the loose fill's region [d]
};

struct Phases {
    double settle_threshold = 1e-4;  ///< [M g d]
    double fill_dt = 2e-4;           ///< [sqrt(d/g)]
    double settle_max_time = 400;    ///< [sqrt(d/g)]
    std::string cache = "runs/beds";  ///< settled beds ("" : none)
    double discharge_time = 20;      ///< [sqrt(d/g)]
    double fit_from = -1;            ///< < 0: FlowRate's transient rule
    int fit_blocks = 5;
    double drift_sigmas = 2;
    double observe_from = 0;         ///< filled in: where the region and field observers start [sqrt(d/g)]
    ReinsertionDef reinsertion{};
};

struct RegionObserver {
    bool enabled = false;
    std::vector<observe::Region> regions;  ///< the study's (when asked) then the user's
    double sample_every = 0.01;            ///< [sqrt(d/g)]
    double from = 0;                       ///< [sqrt(d/g)] after the opening
};

struct Observers {
    RegionObserver region_stats;
    RegionObserver order_parameter;
    observe::Director director = observe::Director::flow;
    bool coarse_grain = false;
    observe::CoarseGrainDef cg{};
    double cg_sample_every = 0.01;  ///< [sqrt(d/g)]
    double cg_from = 0;
};

struct Outputs {
    bool discharge_csv = true;
    double timeseries_every = 0.1;  ///< [sqrt(d/g)]
    double dump_every = 0;          ///< [sqrt(d/g)]; 0: no dumps
    double checkpoint_every = 10;   ///< [sqrt(d/g)]; 0: only at the end and on a signal
    bool fields = true;             ///< fields.csv and fields.vti (with coarse_grain)
};

struct Scene {
    Geometry geometry;
    Particles particles;
    contact::HistoryParams law{};
    double dt = 1e-4;
    Phases phases;
    Observers observers;
    Outputs outputs;
    int threads = 1;
    nlohmann::json echo;  ///< the scene with every default filled in
    /// The memory a run may take [bytes] (memory_estimate() must stay below
    /// it); 0: this machine's (machine_memory()). Not part of the scene.
    double memory_limit = 0;

    /// A time in steps of dt (every interval of a scene is a whole number of steps).
    std::int64_t steps(double t) const { return static_cast<std::int64_t>(std::llround(t / dt)); }
};


// ---- the silo and the fill of a scene ---------------------------------------------

inline boundary::LateralOrifice::Def lateral_def(const Geometry& g) {
    return {.half_width = g.half_width, .wall_height = g.wall_height, .width = g.W, .bottom = g.bottom,
            .right_wall = g.right_wall};
}
inline boundary::BaseOrifices::Def base_def(const Geometry& g) {
    return boundary::BaseOrifices::two_orifices(g.W, g.L, g.half_width, g.wall_height);
}
inline boundary::Hopper::Def hopper_def(const Geometry& g) {
    return {.half_width = g.half_width, .wall_height = g.wall_height, .width = g.W, .half_angle = g.half_angle};
}

/// The bottom of the fill region: the base, or the top of a hopper's inclined walls.
inline double fill_bottom(const Scene& sc) {
    if (sc.geometry.silo != Silo::hopper) return 0.0;
    Geometry g = sc.geometry;
    g.wall_height = 1e300;  // only the junction's height is wanted
    return boundary::Hopper(hopper_def(g)).junction_height();
}

/// The fill of a scene (FillDef): N bodies, X_db dumbbells, in the region
/// across the silo from fill_bottom() up by the loose fill's height.
inline fill::FillDef fill_def(const Scene& sc) {
    fill::FillDef f;
    f.count = sc.particles.N;
    f.dumbbell_fraction = sc.particles.X_db;
    f.seed = sc.particles.seed;
    f.method = sc.particles.fill;
    f.sizes = sc.particles.sizes;
    const double y0 = fill_bottom(sc);
    f.region = {-sc.geometry.half_width, sc.geometry.half_width, y0, y0 + sc.particles.loose_height};
    return f;
}

/// Whether the scene runs the disc-only code (shape::Disc): no dumbbells.
inline bool discs_only(const Scene& sc) { return sc.particles.X_db == 0; }

/// The shape policy of a scene's bodies: shape::Disc or shape::Mixture, the
/// dumbbells' inertia as particles.dumbbell_inertia says.
template <class Shape>
Shape shape_of(const Scene& sc) {
    Shape s{};
    if constexpr (requires { s.dumbbell; }) s.dumbbell.inertia = sc.particles.dumbbell_inertia;
    return s;
}

}  // namespace grainflow::scene
