#pragma once
// Shared by the two discharge examples: argument parsing (unknown keys are
// errors), fill-settle-cache, open, discharge, report Q.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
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
    std::uint64_t seed = 1;
    std::string cache;   ///< directory of settled beds ("" = none)
    std::string tag;     ///< names the cached bed
    std::string events;  ///< CSV file of the discharge events ("" = none)
};

/// Every discharge event as a CSV row (Python: pandas.read_csv; ParaView opens it too).
inline void write_events(const std::string& path, const std::vector<gf::DischargeEvent>& events) {
    std::ofstream os(path);
    gf::require(static_cast<bool>(os), "cannot open the events file '", path, "' for writing");
    os << "time,body,kind,mass,orifice,x,y,vx,vy\n";
    os.precision(17);
    for (const auto& e : events)
        os << e.time << ',' << e.body << ',' << gf::to_string(static_cast<gf::BodyKind>(e.kind)) << ',' << e.mass << ','
           << e.orifice << ',' << e.x << ',' << e.y << ',' << e.vx << ',' << e.vy << '\n';
    gf::require(static_cast<bool>(os), "writing the events file '", path, "' failed");
}

/// The options both silo examples share, checked.
inline Scene scene_from(const Args& a) {
    Scene sc;
    // 1e7 bodies take 0.3 s a step (31 ns a body-step, README): far beyond the
    // study's 33750, and below the library's limit of 2^30
    sc.n = a.count("N", 1e7, " (10 million bodies take 0.3 s a step; the study's largest bed is 33750)");
    sc.xdb = a.num("xdb");
    sc.half_width = a.num("half_width");
    sc.duration = a.num("time");
    sc.settle_threshold = a.num("settle");
    sc.fill_dt = a.num("fill_dt");
    sc.events = a.str("events") == "none" ? "" : a.str("events");
    gf::require_positive("--fill_dt", sc.fill_dt);
    sc.seed = a.count("seed");
    sc.cache = a.str("cache") == "none" ? "" : a.str("cache");
    gf::require_in_range("X_db", sc.xdb, 0.0, 1.0);
    gf::require(sc.duration >= 5, "--time must be at least 5 (the fit skips the first 2 and needs blocks), got ",
                sc.duration);
    gf::require(sc.duration == std::floor(sc.duration) && sc.duration <= 1e6,
                "--time must be a whole number of time units, at most 1e6 (the discharge runs and reports unit by "
                "unit), got ",
                a.str("time"));
    gf::require_positive("--settle", sc.settle_threshold);
    gf::require_positive("--half_width", sc.half_width);
    return sc;
}

template <class Shape, class Boundary>
int run(const Scene& sc, Boundary boundary, double wall_height) {
    using Sim = gf::Simulation<Shape, gf::contact::HertzHistory, Boundary, gf::observe::FlowRate>;
    Shape shape;
    gf::SimulationDef def;
    def.seed = sc.seed;
    gf::fill::FillDef fill;
    fill.count = sc.n;
    fill.dumbbell_fraction = sc.xdb;
    fill.seed = sc.seed;
    const double h = gf::fill::fill_height(shape, 2 * sc.half_width, sc.n, sc.xdb);
    gf::require(h < wall_height, "the loose fill (height ", h, ") does not fit below the wall top (", wall_height, ")");
    fill.region = {-sc.half_width, sc.half_width, 0, h};
    const auto bodies = gf::fill::place(shape, fill);
    Sim sim(def, shape, {}, boundary, bodies, gf::observe::FlowRate{});

    const std::string bed =
        sc.cache.empty() ? std::string() : (std::filesystem::path(sc.cache) / (sc.tag + ".ckpt")).string();
    const auto t0 = std::chrono::steady_clock::now();
    auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
    if (!bed.empty() && std::filesystem::exists(bed)) {
        sim.load(bed);
        std::printf("loaded the settled bed %s\n", bed.c_str());
    } else {
        std::printf("filling: %zu bodies (X_db = %.2f) from a loose fill %.1f high ...\n", sc.n, sc.xdb, h);
        std::fflush(stdout);
        // the fall at the coarser fill step to 10x the threshold, then the bed
        // relaxed at the production step to the threshold (PHYSICS.md section 4)
        std::int64_t steps = 0;
        if (sc.fill_dt != def.dt) {
            sim.set_time_step(sc.fill_dt);
            steps += sim.run_until_settled(10 * sc.settle_threshold, 400.0, 2500);
            std::printf("  fall at dt = %.1e: t = %.1f, %.0f s wall\n", sc.fill_dt, sim.time(), seconds());
            sim.set_time_step(def.dt);
        }
        steps += sim.run_until_settled(sc.settle_threshold, 400.0, 5000, 0.0);
        std::printf("settled in %lld steps (t = %.1f, %.0f s wall): kinetic energy per body below %.0e M g d\n",
                    static_cast<long long>(steps), sim.time(), seconds(), sc.settle_threshold);
        if (!bed.empty()) {
            std::filesystem::create_directories(sc.cache);
            sim.save(bed);
            std::printf("saved the settled bed to %s\n", bed.c_str());
        }
    }
    const auto stats = gf::fill::bed_stats(sim);
    std::printf("bed: height %.1f, bulk area fraction %.3f\n", stats.height, stats.area_fraction);

    sim.open_orifices();
    const auto t1 = std::chrono::steady_clock::now();
    const auto per_unit = static_cast<std::int64_t>(std::llround(1.0 / def.dt));
    for (int unit = 1; unit <= static_cast<int>(sc.duration); ++unit) {
        sim.run(per_unit);
        std::printf("t = %5.1f  discharged %6zu bodies\n", sim.time(), sim.discharges().size());
        std::fflush(stdout);
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    const auto& fr = sim.template observer<0>();
    const auto q = fr.total(sim.time());
    std::printf("\nmass flow rate Q = %.3f +- %.3f (block error, %d blocks; least-squares error %.3f)\n", q.rate,
                q.block_error, 5, q.standard_error);
    std::printf("  fit window t = %.1f .. %.1f, %zu bodies discharged in it\n", q.t_begin, q.t_end, q.events);
    for (int k = 0; k < sim.boundary().orifice_count() && sim.boundary().orifice_count() > 1; ++k) {
        const auto qo = fr.orifice(sim.time(), k);
        std::printf("  orifice %d: Q = %.3f +- %.3f\n", k, qo.rate, qo.block_error);
    }
    for (int kind = 0; kind < 2; ++kind) {
        const auto qk = fr.kind(sim.time(), static_cast<std::int8_t>(kind));
        if (qk.events) std::printf("  %ss: Q = %.3f +- %.3f\n", kind ? "dumbbell" : "disc", qk.rate, qk.block_error);
    }
    if (!sc.events.empty()) {
        write_events(sc.events, sim.discharges());
        std::printf("wrote %zu discharge events to %s\n", sim.discharges().size(), sc.events.c_str());
    }
    std::printf("discharge: %.1f s wall per unit of simulated time, %.3g body-steps/s\n", wall / sc.duration,
                static_cast<double>(sc.n) * sc.duration * static_cast<double>(per_unit) / wall);
    return 0;
}

}  // namespace example
