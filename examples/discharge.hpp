#pragma once
// Shared by the discharge examples: argument parsing (unknown keys are
// errors), fill-settle-cache, open, discharge, report Q.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <span>
#include <string>

#include <nlohmann/json.hpp>

#include <grainflow/bed.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/events.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

namespace example {
namespace gf = grainflow;

/// `--key value` pairs against a table of known keys with defaults.
class Args {
public:
    Args(int argc, char** argv, std::map<std::string, std::string> defaults, const char* usage)
        : values_(std::move(defaults)) {
        for (int i = 1; i < argc; ++i) {
            std::string key = argv[i];
            if (key == "-h" || key == "--help") {
                std::printf("%s\noptions (defaults):\n", usage);
                for (const auto& [k, v] : values_) std::printf("  --%s %s\n", k.c_str(), v.c_str());
                std::exit(0);
            }
            gf::require(key.rfind("--", 0) == 0, "argument '", key, "' is not an option (--key value); try --help");
            key = key.substr(2);
            gf::require(values_.count(key) == 1, "unknown option --", key, "; try --help");
            gf::require(i + 1 < argc, "option --", key, " needs a value; try --help");
            const std::string value = argv[++i];
            gf::require(value.rfind("--", 0) != 0, "option --", key, " needs a value, got the option '", value,
                        "'; try --help");
            values_[key] = value;
        }
    }
    /// A finite number (every option's is: inf and nan are errors).
    double num(const std::string& k) const {
        const std::string& v = values_.at(k);
        std::size_t used = 0;
        double x = 0;
        try {
            x = std::stod(v, &used);
        } catch (const std::exception&) {
            used = 0;
        }
        gf::require(used == v.size() && !v.empty() && std::isfinite(x), "option --", k,
                    " must be a finite number, got '", v, "'");
        return x;
    }
    /// A whole number in [1, max]; `why` says where max comes from.
    std::size_t count(const std::string& k, double max = 9007199254740992.0, const char* why = "") const {
        const double x = num(k);
        gf::require(x >= 1 && x <= max && x == std::floor(x), "option --", k, " must be a whole number in [1, ", max,
                    "]", why, ", got ", values_.at(k));
        return static_cast<std::size_t>(x);
    }
    const std::string& str(const std::string& k) const { return values_.at(k); }
    bool has(const std::string& k) const { return values_.count(k) == 1; }

private:
    std::map<std::string, std::string> values_;
};

struct Scene {
    std::size_t n = 0;
    double xdb = 0;
    double half_width = 0;
    double duration = 0;  ///< discharge time [sqrt(d/g)]
    double settle_threshold = 1e-4;
    double fill_dt = 2e-4;  ///< time step of the fall (then the production step relaxes the bed)
    gf::fill::Method fill = gf::fill::Method::random;
    double fill_phi = gf::fill::default_area_fraction;  ///< loose area fraction of the random fill
    double fit_from = -1;  ///< start of the flow-rate fit window; < 0: FlowRate's transient rule
    std::uint64_t seed = 1;
    std::string cache;   ///< directory of settled beds ("" = none)
    std::string events;  ///< CSV file of the discharge events ("" = none)
    /// The bodies by kind for a shape of other kinds (examples/trimer.cpp);
    /// empty: X_db dumbbells and the rest discs.
    std::vector<gf::fill::KindShare> kinds;
};

/// Height of the loose fill across the silo: the region of the random fill at
/// `fill_phi`, or the lattice's exact height.
template <class Shape>
double loose_fill_height(const Shape& shape, const Scene& sc) {
    if (!sc.kinds.empty()) {
        const std::span<const gf::fill::KindShare> k(sc.kinds);
        return sc.fill == gf::fill::Method::random
                   ? gf::fill::region_height(shape, 2 * sc.half_width, sc.n, k, sc.fill_phi)
                   : gf::fill::lattice_height(shape, 2 * sc.half_width, sc.n, k);
    }
    return sc.fill == gf::fill::Method::random
               ? gf::fill::region_height(shape, 2 * sc.half_width, sc.n, sc.xdb, sc.fill_phi)
               : gf::fill::lattice_height(shape, 2 * sc.half_width, sc.n, sc.xdb);
}
/// The same for the study's discs and dumbbells.
inline double loose_fill_height(const Scene& sc) { return loose_fill_height(gf::shape::Mixture{}, sc); }


/// Every discharge event as a CSV row (io/events.hpp).
template <class Shape>
void write_events(const std::string& path, const std::vector<gf::DischargeEvent>& events, const Shape& shape) {
    gf::io::write_events_csv(path, events, shape);
}

/// The options both silo examples share, checked.
inline Scene scene_from(const Args& a) {
    Scene sc;
    // 1e7 bodies take 0.3 s a step (31 ns a body-step, README): far beyond the
    // study's 33750, and below the library's limit of 2^30
    sc.n = a.count("N", 1e7, " (10 million bodies take 0.3 s a step; the study's largest bed is 33750)");
    sc.xdb = a.has("xdb") ? a.num("xdb") : 0.0;  // (programs of other kinds have no --xdb)
    sc.half_width = a.num("half_width");
    sc.duration = a.num("time");
    sc.settle_threshold = a.num("settle");
    sc.fill_dt = a.num("fill_dt");
    sc.events = a.str("events") == "none" ? "" : a.str("events");
    gf::require_positive("--fill_dt", sc.fill_dt);
    sc.seed = a.count("seed");
    sc.cache = a.str("cache") == "none" ? "" : a.str("cache");
    sc.fill = gf::fill::method_from_string(a.str("fill"));
    sc.fill_phi = a.num("fill_phi");
    sc.fit_from = a.num("fit_from");
    gf::require(sc.fit_from < sc.duration, "--fit_from (", sc.fit_from, ") must be before the end of the run (--time ",
                sc.duration, ")");
    gf::require(sc.fill_phi > 0 && sc.fill_phi <= gf::fill::max_area_fraction, "--fill_phi must be in (0, ",
                gf::fill::max_area_fraction, "] (random placement jams beyond), got ", sc.fill_phi);
    gf::require_in_range("X_db", sc.xdb, 0.0, 1.0);
    gf::require(sc.duration >= 5, "--time must be at least 5 (the fit skips the first 2 and needs blocks), got ",
                sc.duration);
    gf::require(sc.duration <= 1e6, "--time must be at most 1e6 time units (1e10 steps), got ", a.str("time"));
    gf::require_positive("--settle", sc.settle_threshold);
    // (the fall ends at 10 x the threshold: above 1e-2, bodies still falling pass for settled; docs/scenes.md)
    gf::require(sc.settle_threshold <= 1e-2, "--settle must be at most 1e-2 M g d (above it the loose fill passes "
                "for settled), got ", a.str("settle"));
    gf::require_positive("--half_width", sc.half_width);
    gf::require(sc.half_width <= 1e5, "--half_width must be at most 1e5 d, got ", a.str("half_width"));
    if (!sc.events.empty()) {
        // the events file is written at the end: its folder must take it now, not after the run
        namespace fs = std::filesystem;
        const fs::path dir = fs::path(sc.events).has_parent_path() ? fs::path(sc.events).parent_path() : fs::path(".");
        const std::string probe = (dir / ".events-probe").string();
        std::error_code ec;
        const bool ok = fs::is_directory(dir, ec) && std::ofstream(probe).good();
        fs::remove(probe, ec);
        gf::require(ok, "--events ", sc.events, ": cannot write a file in '", dir.string(), "'");
    }
    return sc;
}

/// The bottom of the fill region: the base, or for a hopper the top of its
/// inclined walls (fill::place fills a rectangle; below the junction its
/// corners are outside the hopper).
template <class Boundary>
double fill_bottom(const Boundary& b) {
    if constexpr (requires { b.junction_height(); })
        return b.junction_height();
    else
        return b.container().y_min;
}

template <class Shape, class Boundary>
int run(const Scene& sc, Boundary boundary, Shape shape = {}) {
    using Sim = gf::Simulation<Shape, gf::contact::HertzHistory, Boundary, gf::observe::FlowRate>;
    gf::SimulationDef def;
    def.seed = sc.seed;
    gf::fill::FillDef fill;
    fill.count = sc.n;
    fill.dumbbell_fraction = sc.xdb;
    fill.kinds = sc.kinds;
    fill.seed = sc.seed;
    fill.method = sc.fill;
    const double h = loose_fill_height(shape, sc), y0 = fill_bottom(boundary);
    const double wall_height = boundary.container().y_max;
    gf::require(y0 + h < wall_height, "the loose fill (from ", y0, " to ", y0 + h, ") does not fit below the wall top (",
                wall_height, ")");
    fill.region = {-sc.half_width, sc.half_width, y0, y0 + h};
    const gf::contact::HertzHistory law{};
    gf::bed::SettleDef settle;
    settle.threshold = sc.settle_threshold;
    settle.fill_dt = sc.fill_dt;
    const nlohmann::json inputs = gf::bed::inputs(settle, shape, law, boundary, def, fill);
    const std::string bed = sc.cache.empty() ? std::string() : gf::bed::path(sc.cache, inputs);
    const bool cached = gf::bed::cached(bed, inputs);
    if (!cached && !bed.empty() && std::filesystem::exists(bed))
        std::printf("the cached bed %s has no matching inputs file %s: filling anew\n", bed.c_str(),
                    gf::bed::inputs_path(bed).c_str());
    // placed even when the bed is loaded: the checkpoint replaces it (placing takes milliseconds)
    const auto bodies = gf::fill::place(shape, fill);
    gf::observe::FlowRateDef frd;
    frd.t_begin = sc.fit_from;
    Sim sim(def, shape, law, boundary, bodies, gf::observe::FlowRate{frd});

    const auto t0 = std::chrono::steady_clock::now();
    auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    if (cached) {
        sim.load(bed);
        std::printf("loaded the settled bed %s\n", bed.c_str());
    } else {
        std::string mix = gf::detail::cat("X_db = ", sc.xdb);
        if (!sc.kinds.empty()) {
            mix.clear();
            for (const auto& k : sc.kinds)
                mix += gf::detail::cat(mix.empty() ? "" : ", ", k.fraction, ' ', gf::shape::kind_name(shape, k.kind));
        }
        std::printf("filling: %zu bodies (%s), %s placement in a region %.1f high ...\n", sc.n, mix.c_str(),
                    std::string(gf::fill::to_string(sc.fill)).c_str(), h);
        std::fflush(stdout);
        // the fall at the coarser fill step to 10x the threshold, then the bed
        // relaxed at the production step to the threshold (docs/physics.md, "Filling")
        gf::bed::Settler<Sim> settler(sim, settle);
        while (!settler.done()) settler.advance();
        std::printf("settled in %lld steps (t = %.1f, %.0f s wall): kinetic energy per body below %.0e M g d\n",
                    static_cast<long long>(settler.steps()), sim.time(), seconds(), sc.settle_threshold);
        if (!bed.empty()) {
            gf::bed::save(sim, bed, inputs);
            std::printf("saved the settled bed to %s (its inputs in %s)\n", bed.c_str(),
                        gf::bed::inputs_path(bed).c_str());
        }
    }
    const auto stats = gf::fill::bed_stats(sim);
    std::printf("bed: height %.1f; in the bulk (%.0f < y < %.0f): area fraction %.3f, coordination %.2f, "
                "psi6 %.3f local / %.3f global, %zu rattlers of %zu\n",
                stats.height, stats.band_bottom, stats.band_top, stats.area_fraction, stats.coordination,
                stats.psi6_local, stats.psi6_global, stats.rattlers, stats.bodies_in_band);

    sim.open_orifices();
    const auto t1 = std::chrono::steady_clock::now();
    // exactly duration / dt steps, reported every unit of time
    const auto total = static_cast<std::int64_t>(std::llround(sc.duration / def.dt));
    const auto per_unit = static_cast<std::int64_t>(std::llround(1.0 / def.dt));
    for (std::int64_t done = 0; done < total;) {
        const std::int64_t n = std::min(per_unit, total - done);
        sim.run(n);
        done += n;
        std::printf("t = %5.1f  discharged %6zu bodies\n", sim.time(), sim.discharges().size());
        std::fflush(stdout);
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    const auto& fr = sim.template observer<0>();
    const auto q = fr.total(sim.time());
    std::printf("\nmass flow rate Q = %.3f +- %.3f (block error, %d blocks; least-squares error %.3f)\n", q.rate,
                q.block_error, 5, q.standard_error);
    std::printf("  fit window t = %.1f .. %.1f, %zu bodies discharged in it\n", q.t_begin, q.t_end, q.events);
    std::printf("  steady state: first half Q = %.3f +- %.3f, second half %.3f +- %.3f: %.1f sigma apart, %s\n",
                q.first_half_rate, q.first_half_error, q.second_half_rate, q.second_half_error,
                q.drift_significance(), q.drift ? "DRIFT (Q is not steady over the window)" : "no drift");
    if (q.drift)
        std::printf("  the discharge was not steady: start the fit later (--fit_from), or refit the events written "
                    "with --events by fit_events FILE.csv --from T\n");
    for (int k = 0; k < sim.boundary().orifice_count() && sim.boundary().orifice_count() > 1; ++k) {
        const auto qo = fr.orifice(sim.time(), k);
        std::printf("  orifice %d: Q = %.3f +- %.3f\n", k, qo.rate, qo.block_error);
    }
    for (int kind = 0; kind < gf::max_kinds; ++kind) {
        const auto qk = fr.kind(sim.time(), static_cast<std::int8_t>(kind));
        if (qk.events)
            std::printf("  %ss: Q = %.3f +- %.3f\n",
                        gf::shape::kind_name(shape, static_cast<gf::BodyKind>(kind)).c_str(), qk.rate, qk.block_error);
    }
    if (!sc.events.empty()) {
        write_events(sc.events, sim.discharges(), shape);
        std::printf("wrote %zu discharge events to %s\n", sim.discharges().size(), sc.events.c_str());
    }
    std::printf("discharge: %.1f s wall per unit of simulated time, %.3g body-steps/s\n", wall / sc.duration,
                static_cast<double>(sc.n) * static_cast<double>(total) / wall);
    return 0;
}

}  // namespace example
