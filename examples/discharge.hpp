#pragma once
// What the silo examples share (lateral_orifice, two_orifices, hopper,
// trimer): their options, read by grainflow_cli::Args (CLI11), and the run.
// The run is the library's pipeline (grainflow/pipeline.hpp), the grainflow
// program's sequence: fill, settle (or load the cached bed), open,
// discharge; this file prints what happens and the mass flow rate.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>

#include <grainflow_cli/args.hpp>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/events.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/pipeline.hpp>
#include <grainflow/simulation.hpp>

namespace example {
namespace gf = grainflow;

/// `--key value` options against a table of known keys with defaults (cli/grainflow_cli/args.hpp).
using Args = grainflow_cli::Args;

/// What the options of a silo example ask for.
struct Options {
    /// The fill (its region is set from the silo by run()), the settling and the bed cache.
    gf::pipeline::PipelineDef def;
    double half_width = 0;                              ///< the silo's walls at x = +-half_width [d]
    double duration = 0;                                ///< discharge time [sqrt(d/g)]
    double fill_phi = gf::fill::default_area_fraction;  ///< loose area fraction of the random fill
    double fit_from = -1;  ///< start of the flow-rate fit window; < 0: FlowRate's transient rule
    std::string events;    ///< CSV file of the discharge events ("" = none)
};

/// Height of the loose fill across the silo: the region of the random fill at
/// `fill_phi`, or the lattice's exact height.
template <class Shape>
double loose_fill_height(const Shape& shape, const Options& o) {
    const gf::fill::FillDef& f = o.def.fill;
    const double width = 2 * o.half_width;
    if (!f.kinds.empty()) {
        const std::span<const gf::fill::KindShare> k(f.kinds);
        return f.method == gf::fill::Method::random ? gf::fill::region_height(shape, width, f.count, k, o.fill_phi)
                                                    : gf::fill::lattice_height(shape, width, f.count, k);
    }
    return f.method == gf::fill::Method::random
               ? gf::fill::region_height(shape, width, f.count, f.dumbbell_fraction, o.fill_phi)
               : gf::fill::lattice_height(shape, width, f.count, f.dumbbell_fraction);
}
/// The same for the study's discs and dumbbells.
inline double loose_fill_height(const Options& o) { return loose_fill_height(gf::shape::Mixture{}, o); }

/// The options every silo example has, checked before any work.
inline Options options_from(const Args& a) {
    Options o;
    gf::fill::FillDef& fill = o.def.fill;
    // 1e7 bodies take 0.3 s a step (31 ns a body-step, README): far beyond the
    // study's 33750, and below the library's limit of 2^30
    fill.count = a.count("N", 1e7, " (10 million bodies take 0.3 s a step; the study's largest bed is 33750)");
    fill.dumbbell_fraction = a.has("xdb") ? a.num("xdb") : 0.0;  // (programs of other kinds have no --xdb)
    o.half_width = a.num("half_width");
    o.duration = a.num("time");
    o.def.settle.threshold = a.num("settle");
    o.def.settle.fill_dt = a.num("fill_dt");
    o.events = a.str("events") == "none" ? "" : a.str("events");
    gf::require_positive("--fill_dt", o.def.settle.fill_dt);
    fill.seed = a.count("seed");
    o.def.sim.seed = fill.seed;
    o.def.cache = a.str("cache") == "none" ? "" : a.str("cache");
    o.def.cache_name = "--cache";
    o.def.threshold_name = "--settle";
    fill.method = gf::fill::method_from_string(a.str("fill"));
    o.fill_phi = a.num("fill_phi");
    o.fit_from = a.num("fit_from");
    gf::require(o.fit_from < o.duration, "--fit_from (", o.fit_from, ") must be before the end of the run (--time ",
                o.duration, ")");
    gf::require(o.fill_phi > 0 && o.fill_phi <= gf::fill::max_area_fraction, "--fill_phi must be in (0, ",
                gf::fill::max_area_fraction, "] (random placement jams beyond), got ", o.fill_phi);
    gf::require_in_range("X_db", fill.dumbbell_fraction, 0.0, 1.0);
    gf::require(o.duration >= 5, "--time must be at least 5 (the fit skips the first 2 and needs blocks), got ",
                o.duration);
    gf::require(o.duration <= 1e6, "--time must be at most 1e6 time units (1e10 steps), got ", a.str("time"));
    gf::require_positive("--settle", o.def.settle.threshold);
    // (the fall ends at 10 x the threshold: above 1e-2, bodies still falling pass for settled; docs/scenes.md)
    gf::require(o.def.settle.threshold <= 1e-2,
                "--settle must be at most 1e-2 M g d (above it the loose fill passes "
                "for settled), got ",
                a.str("settle"));
    gf::require_positive("--half_width", o.half_width);
    gf::require(o.half_width <= 1e5, "--half_width must be at most 1e5 d, got ", a.str("half_width"));
    if (!o.events.empty()) {
        // the events file is written at the end: its folder must take it now, not after the run
        namespace fs = std::filesystem;
        const fs::path dir = fs::path(o.events).has_parent_path() ? fs::path(o.events).parent_path() : fs::path(".");
        const std::string probe = (dir / ".events-probe").string();
        std::error_code ec;
        const bool ok = fs::is_directory(dir, ec) && std::ofstream(probe).good();
        fs::remove(probe, ec);
        gf::require(ok, "--events ", o.events, ": cannot write a file in '", dir.string(), "'");
    }
    return o;
}

/// Q in total, per orifice and per kind, with its errors and the drift check.
template <class Sim>
void print_flow_rate(const Sim& sim) {
    const auto& fr = gf::observe::find_observer<gf::observe::FlowRate>(sim);
    const auto q = fr.total(sim.time());
    std::printf("\nmass flow rate Q = %.3f +- %.3f (block error, %d blocks; least-squares error %.3f)\n", q.rate,
                q.block_error, 5, q.standard_error);
    std::printf("  fit window t = %.1f .. %.1f, %zu bodies discharged in it\n", q.t_begin, q.t_end, q.events);
    std::printf("  steady state: first half Q = %.3f +- %.3f, second half %.3f +- %.3f: %.1f sigma apart, %s\n",
                q.first_half_rate, q.first_half_error, q.second_half_rate, q.second_half_error, q.drift_significance(),
                q.drift ? "DRIFT (Q is not steady over the window)" : "no drift");
    if (q.drift)
        std::printf(
            "  the discharge was not steady: start the fit later (--fit_from), or refit the events written "
            "with --events by fit_events FILE.csv --from T\n");
    for (int k = 0; k < sim.boundary().orifice_count() && sim.boundary().orifice_count() > 1; ++k) {
        const auto qo = fr.orifice(sim.time(), k);
        std::printf("  orifice %d: Q = %.3f +- %.3f\n", k, qo.rate, qo.block_error);
    }
    for (int kind = 0; kind < gf::max_kinds; ++kind) {
        const auto qk = fr.kind(sim.time(), static_cast<std::int8_t>(kind));
        if (qk.events)
            std::printf("  %ss: Q = %.3f +- %.3f\n",
                        gf::shape::kind_name(sim.shape(), static_cast<gf::BodyKind>(kind)).c_str(), qk.rate,
                        qk.block_error);
    }
}

/// The run of a silo example: the loose fill across the silo, settled (or
/// the cached bed loaded), the orifices opened, `o.duration` of discharge
/// reported every unit of time, then Q.
template <class Shape, class Boundary>
int run(Options o, Boundary boundary, Shape shape = {}) {
    using Sim = gf::Simulation<Shape, gf::contact::HertzHistory, Boundary, gf::observe::FlowRate>;
    // the fill: across the silo from its base (a hopper: its inclined walls' top), loose
    const double h = loose_fill_height(shape, o), y0 = gf::pipeline::fill_bottom(boundary);
    const double wall_height = boundary.container().y_max;
    gf::require(y0 + h < wall_height, "the loose fill (from ", y0, " to ", y0 + h,
                ") does not fit below the wall top (", wall_height, ")");
    o.def.fill.region = {-o.half_width, o.half_width, y0, y0 + h};
    gf::observe::FlowRateDef frd;
    frd.t_begin = o.fit_from;
    gf::pipeline::Pipeline<Sim> run(o.def, shape, gf::contact::HertzHistory{}, boundary, gf::observe::FlowRate(frd));
    const Sim& sim = run.sim();

    gf::pipeline::Hooks<Sim> say;  // the pipeline's messages on stdout
    say.note = [](const std::string& m) {
        std::printf("%s\n", m.c_str());
        std::fflush(stdout);
    };
    run.settle(say);  // the cached bed, or the fill settled (and saved to the cache)
    const auto stats = gf::fill::bed_stats(sim);
    std::printf(
        "bed: height %.1f; in the bulk (%.0f < y < %.0f): area fraction %.3f, coordination %.2f, "
        "psi6 %.3f local / %.3f global, %zu rattlers of %zu\n",
        stats.height, stats.band_bottom, stats.band_top, stats.area_fraction, stats.coordination, stats.psi6_local,
        stats.psi6_global, stats.rattlers, stats.bodies_in_band);

    run.open();  // t = 0 of the discharge
    // exactly duration / dt steps, reported every unit of time
    const double dt = sim.def().dt;
    const auto total = static_cast<std::int64_t>(std::llround(o.duration / dt));
    const auto per_unit = static_cast<std::int64_t>(std::llround(1.0 / dt));
    double wall = 0;
    run.discharge(total, {per_unit}, total, [&](std::int64_t, double seconds) {
        wall += seconds;
        std::printf("t = %5.1f  discharged %6zu bodies\n", sim.time(), sim.discharges().size());
        std::fflush(stdout);
        return true;
    });
    print_flow_rate(sim);
    if (!o.events.empty()) {
        gf::io::write_events_csv(o.events, sim.discharges(), sim.shape());
        std::printf("wrote %zu discharge events to %s\n", sim.discharges().size(), o.events.c_str());
    }
    std::printf("discharge: %.1f s wall per unit of simulated time, %.3g body-steps/s\n", wall / o.duration,
                static_cast<double>(sim.size()) * static_cast<double>(total) / wall);
    return 0;
}

}  // namespace example
