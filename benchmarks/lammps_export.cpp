// lammps_export: a scene's settled bed (grainflow's bed cache), or its fill
// before the settling, as LAMMPS input, for benchmarks/lammps/study_q.sh
// (benchmarks/README.md, "study_q.sh").
//
//   lammps_export SCENE.json --out PREFIX [--fill]
//   lammps_export SCENE.json --bed-path      print the path of the scene's cached bed
//
// The scene (docs/scenes.md) names the bed: its inputs (shape, law, closed silo,
// fill, settling rule, dt) are hashed as `grainflow run` and `grainflow settle`
// hash them (grainflow/bed.hpp), in the scene's phases.settle.cache. Without
// --fill that bed must be there (`grainflow settle SCENE` makes it; it is read,
// never written) and is checked against its inputs; with --fill the bodies as
// fill::place puts them for the scene's seed, before any step (the start of
// grainflow's own settling), so that LAMMPS settles the same fill itself
// (benchmarks/lammps/settle.in). It writes, with grainflow/io/lammps.hpp:
//
//   PREFIX.data    one atom per circle (atom_style sphere, z = 0, 17 digits),
//                  type 1 discs, type 2 the circles of dumbbells, a Molecules
//                  section (0 for a disc, body id + 1 for a dumbbell's circles)
//   PREFIX.scene   the walls of the open silo as LAMMPS commands and the
//                  reinsertion's parameters (benchmarks/lammps/discharge.in);
//                  without --fill the reinsertion band's bottom is grainflow's
//                  (fixed as grainflow fixes it at the opening of this bed),
//                  with --fill -1 (reinsert.py fixes it at LAMMPS' opening)
//   PREFIX.rigid   (dumbbells only) a `fix rigid/small infile` file with the
//                  exact 2D inertia of each dumbbell
//   PREFIX.json    what was exported: the scene, the bed file, the bodies, the
//                  bed's settling time, its height and kinetic energy, the band
//
// Exit status: 0 done, 2 a bad scene or command line or no cached bed, 1 a
// failure while writing. Only the lateral and base-orifice silos (a hopper's
// inclined walls have no `fix wall/gran` counterpart here).
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include <grainflow_cli/args.hpp>

#include <grainflow/bed.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/atomic_file.hpp>
#include <grainflow/io/lammps.hpp>
#include <grainflow/scene.hpp>
#include <grainflow/simulation.hpp>

namespace gf = grainflow;
namespace fs = std::filesystem;

namespace {

struct Options {
    std::string scene, prefix;
    bool fill = false;
    bool bed_path = false;  ///< print where the scene's bed is (or would be), nothing else
};

/// No cached bed, or a bad scene: exit status 2.
struct Usage : std::runtime_error {
    using std::runtime_error::runtime_error;
};

template <class Boundary>
Boundary make_boundary(const gf::scene::Scene& sc) {
    if constexpr (std::is_same_v<Boundary, gf::boundary::LateralOrifice>)
        return Boundary(gf::scene::lateral_def(sc.geometry));
    else
        return Boundary(gf::scene::base_def(sc.geometry));
}

template <class Shape, class Boundary>
int export_scene(const gf::scene::Scene& sc, const Options& o) {
    using Law = gf::contact::HertzHistory;
    using Sim = gf::Simulation<Shape, Law, Boundary>;
    // the run's construction, as apps/run.hpp's Run: the bed's inputs are the same
    gf::SimulationDef def;
    def.dt = sc.dt;
    def.seed = sc.particles.seed;
    const gf::fill::FillDef fill = gf::scene::fill_def(sc);
    Law law;
    law.params = sc.law;
    Sim sim(def, Shape{}, law, make_boundary<Boundary>(sc), gf::fill::place(Shape{}, fill));
    sim.set_reinsertion(sc.phases.reinsertion);
    gf::bed::SettleDef settle;
    settle.threshold = sc.phases.settle_threshold;
    settle.fill_dt = sc.phases.fill_dt;
    settle.max_time = sc.phases.settle_max_time;
    const nlohmann::json inputs = gf::bed::inputs(settle, Shape{}, sim.law(), sim.boundary(), def, fill);
    std::string bed;
    bool checked = false;
    if (o.bed_path) {
        if (sc.phases.cache.empty()) throw Usage(o.scene + " has no bed cache (phases.settle.cache is \"\")");
        std::printf("%s\n", gf::bed::path(sc.phases.cache, inputs).c_str());
        return 0;
    }
    if (!o.fill) {
        if (sc.phases.cache.empty()) throw Usage(o.scene + " has no bed cache (phases.settle.cache is \"\")");
        bed = gf::bed::path(sc.phases.cache, inputs);
        if (!gf::bed::cached(bed, inputs))
            throw Usage("no settled bed " + bed + " for " + o.scene + ": `grainflow settle " + o.scene +
                        "` makes it");
        checked = gf::bed::verify(bed, inputs);
        sim.load(bed);
    }
    const double bed_time = sim.time();
    const auto stats = gf::fill::bed_stats(sim);
    // the band grainflow would fix at the opening of this state (a copy opened)
    Sim opened = sim;
    opened.open_orifices();

    const fs::path prefix(o.prefix);
    if (prefix.has_parent_path()) fs::create_directories(prefix.parent_path());
    const std::string data = o.prefix + ".data", scene = o.prefix + ".scene", rigid = o.prefix + ".rigid";
    gf::io::LammpsDataDef dd;
    dd.title = gf::detail::cat("grainflow lammps_export: ", o.scene, o.fill ? " (fill, before settling)" : " (settled bed)",
                               ", ", sim.size(), " bodies, seed ", sc.particles.seed);
    // room for the bodies that left (reinsert.py moves them every K steps, not at
    // once); the top is shrink-wrapped (boundary f fm p), the band is above the bed
    dd.side_margin = dd.bottom_margin = 5.0;
    dd.top_room = 20.0;
    dd.molecules = true;  // discharge.in and settle.in read them
    const gf::io::LammpsExport ex = gf::io::write_lammps_data(sim, data, dd);
    // the open silo's walls; the band: grainflow's for a bed, LAMMPS' own (-1) for a fill
    if (o.fill)
        gf::io::write_lammps_walls(sim, scene, o.scene + ": the walls of the open silo (lammps_export --fill)");
    else
        gf::io::write_lammps_walls(opened, scene, o.scene + ": the walls of the open silo (lammps_export)");
    std::size_t rigid_bodies = 0;
    if (ex.rigid_bodies > 0) rigid_bodies = gf::io::write_lammps_rigid_bodies(sim, rigid);
    const auto box = sim.boundary().container();
    nlohmann::json out = {
        {"scene", o.scene},
        {"what", o.fill ? "fill" : "bed"},
        {"bed", o.fill ? nlohmann::json(nullptr) : nlohmann::json(bed)},
        {"bed_checked_against_sum", checked},
        {"seed", sc.particles.seed},
        {"bodies", sim.size()},
        {"rigid_bodies", ex.rigid_bodies},
        {"atoms", ex.atoms},
        {"shape", Shape::name},
        {"silo", Boundary::name},
        {"half_width", box.x_max},
        {"base", box.y_min},
        {"wall_height", box.y_max},
        {"dt", sc.dt},
        {"fill_dt", sc.phases.fill_dt},
        {"settle_threshold", sc.phases.settle_threshold},
        {"settle_max_time", sc.phases.settle_max_time},
        {"bed_time", bed_time},
        {"kinetic_energy_per_body", sim.kinetic_energy_per_body()},
        {"height", stats.height},
        {"area_fraction", stats.area_fraction},
        {"grainflow_band_bottom", opened.reinsertion_band_bottom()},
        {"files", {{"data", data}, {"scene", scene}, {"rigid", rigid_bodies ? nlohmann::json(rigid) : nlohmann::json(nullptr)}}}};
    gf::io::write_file_atomic(o.prefix + ".json", out.dump(1) + "\n");
    std::printf("lammps_export: %s: %zu bodies (%zu dumbbells), %zu atoms -> %s.{data,scene%s,json}\n",
                o.fill ? "fill" : bed.c_str(), sim.size(), ex.rigid_bodies, ex.atoms, o.prefix.c_str(),
                rigid_bodies ? ",rigid" : "");
    return 0;
}

template <class Boundary>
int by_shape(const gf::scene::Scene& sc, const Options& o) {
    return gf::scene::discs_only(sc) ? export_scene<gf::shape::Disc, Boundary>(sc, o)
                                     : export_scene<gf::shape::Mixture, Boundary>(sc, o);
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    CLI::App cli{"the scene's settled bed (from its bed cache; --fill: its fill before the settling) as "
                 "PREFIX.data, PREFIX.scene, PREFIX.rigid (dumbbells) and PREFIX.json",
                 "lammps_export"};
    cli.add_option("scene", o.scene, "the scene file (JSON)");
    cli.add_option("--out", o.prefix, "the prefix of the files written");
    cli.add_flag("--fill", o.fill, "the fill before the settling, not the settled bed");
    cli.add_flag("--bed-path", o.bed_path, "print the path of the scene's cached bed, nothing else");
    if (const int rc = grainflow_cli::parse(cli, argc, argv, 2); rc >= 0) return rc;
    if (o.scene.empty() || (o.prefix.empty() && !o.bed_path)) {
        std::fprintf(stderr, "lammps_export: usage: lammps_export SCENE.json --out PREFIX [--fill]\n");
        return 2;
    }
    try {
        const gf::scene::Scene sc = gf::scene::read_file(o.scene);
        switch (sc.geometry.silo) {
            case gf::scene::Silo::lateral: return by_shape<gf::boundary::LateralOrifice>(sc, o);
            case gf::scene::Silo::base_orifices: return by_shape<gf::boundary::BaseOrifices>(sc, o);
            case gf::scene::Silo::hopper: throw Usage("a hopper's inclined walls have no LAMMPS counterpart here");
        }
    } catch (const Usage& e) {
        std::fprintf(stderr, "lammps_export: %s\n", e.what());
        return 2;
    } catch (const gf::error& e) {
        std::fprintf(stderr, "lammps_export: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "lammps_export: %s\n", e.what());
        return 1;
    }
    return 1;
}
