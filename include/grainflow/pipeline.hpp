#pragma once
// The run of a silo discharge, one sequence for the grainflow program
// (apps/run.hpp) and the examples (examples/discharge.hpp):
//
//   Pipeline<Sim> run(def, shape, law, silo, observers...);   fill: place the bodies, build the Simulation
//   run.settle(hooks);     the settled bed from the bed cache (bed.hpp), or the fill settled in
//                          chunks (bed::Settler) and saved there
//   run.open();            the orifices opened: t = 0 of the discharge
//   run.discharge(end, {every...}, most, after);   steps to `end` in chunks, after() between them
//
// Each stage is a call of its own, so that a program puts its outputs
// between them (the program writes bed.json after settle(), loads a
// checkpoint instead of settling). The hooks say what happens and stop the
// run between chunks; none changes a bit of the state: a bed settled in
// chunks of any size is the bed Simulation::run_until_settled makes (bed.hpp).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "bed.hpp"
#include "error.hpp"
#include "fill.hpp"
#include "io/lock_file.hpp"
#include "simulation.hpp"

namespace grainflow::pipeline {

/// Everything a run's bed depends on and where it is cached.
struct PipelineDef {
    SimulationDef sim;      ///< the run's parameters (dt, the reinsertion seed, ...)
    fill::FillDef fill;     ///< the bodies and where they are placed; fill.progress is called while placing only
    bed::SettleDef settle;  ///< the settling rule
    std::string cache;      ///< the folder of settled beds ("": none, every run settles its fill)
    /// How messages name the cache's and the threshold's settings (a program's
    /// option or key, so that a message points to what to change).
    std::string cache_name = "bed cache", threshold_name = "settle threshold";
};

/// Where the bed came from, and its settling.
struct BedReport {
    enum class Source { settled, cache };
    /// A stop asked by Hooks::stop: while another process was making the bed
    /// (nothing done), or while settling (the state is partly settled).
    enum class Stop { none, waiting, settling };
    Source source = Source::settled;
    Stop stopped = Stop::none;
    std::string file;         ///< the cached bed's file ("" without a cache)
    std::int64_t steps = 0;   ///< steps of the settling (0: loaded)
    double time = 0;          ///< the simulation's time at the end of the settling
    double wall_seconds = 0;  ///< wall time of the settling
};

/// The hooks of settle(), each optional.
template <class Sim>
struct Hooks {
    /// A line to say (a bed loaded, being made by another process, settled, saved).
    std::function<void(const std::string&)> note{};
    /// Asked between chunks and while waiting for another process's bed: true stops.
    std::function<bool()> stop{};
    /// After each chunk of the settling: the settler and the wall seconds since it began.
    std::function<void(const bed::Settler<Sim>&, double)> settling{};
    /// Most steps in a chunk (between two calls of `settling` and `stop`).
    std::int64_t chunk = std::numeric_limits<std::int64_t>::max();
};

/// The step count after `s` that is a multiple of `every` (every > 0).
inline std::int64_t next_multiple(std::int64_t s, std::int64_t every) { return (s / every + 1) * every; }

/// The bottom of a silo's fill region: its base, or a hopper's top of the
/// inclined walls (fill::place fills a rectangle; below the junction its
/// corners are outside the hopper).
template <class Boundary>
double fill_bottom(const Boundary& b) {
    if constexpr (requires { b.junction_height(); })
        return b.junction_height();
    else
        return b.container().y_min;
}

template <class Sim>
class Pipeline {
public:
    using Shape = typename Sim::shape_type;
    using Law = typename Sim::law_type;
    using Boundary = typename Sim::boundary_type;

    /// The fill: places def.fill's bodies (fill::place; def.fill.progress is
    /// called meanwhile, and not after) and builds the simulation around them.
    /// Every check of the library's (placement, time step, overlaps) happens here.
    template <class... Observers>
    Pipeline(PipelineDef def, Shape shape, Law law, Boundary boundary, Observers... observers)
        : def_(std::move(def)),
          sim_(def_.sim, shape, std::move(law), std::move(boundary), place(shape), std::move(observers)...) {}

    Sim& sim() { return sim_; }
    const Sim& sim() const { return sim_; }
    const PipelineDef& def() const { return def_; }

    /// Every input the settled bed depends on (bed::inputs), of the closed silo.
    nlohmann::json bed_inputs() const {
        return bed::inputs(def_.settle, sim_.shape(), sim_.law(), sim_.boundary(), def_.sim, def_.fill);
    }
    /// The cached bed's file for `inputs` ("" without a cache).
    std::string bed_file(const nlohmann::json& inputs) const {
        return def_.cache.empty() ? std::string() : bed::path(def_.cache, inputs);
    }

    /// The settled bed: loaded from the cache if it holds a whole bed of these
    /// inputs, else settled from the fill (bed::Settler) and saved there. One
    /// process makes a bed; another that finds it being made (its lock file,
    /// io/lock_file.hpp) waits for it, then loads it; a damaged bed is never
    /// used (bed::damage), but settled again. A bed whose bodies touch almost
    /// nothing did not settle: a grainflow::error, and not saved.
    BedReport settle(const Hooks<Sim>& hooks = {}) {
        namespace fs = std::filesystem;
        const auto say = [&](const std::string& m) {
            if (hooks.note) hooks.note(m);
        };
        const auto stop = [&] { return hooks.stop && hooks.stop(); };
        const nlohmann::json inputs = bed_inputs();
        BedReport report;
        report.file = bed_file(inputs);
        const std::string& file = report.file;
        io::LockFile lock;  // the bed's, held while it is made and saved
        if (!file.empty()) {
            fs::create_directories(fs::path(file).parent_path());
            bool told = false;
            std::string damaged;  // why the bed there was not used (said once)
            // the cached bed loaded, if it is whole and the one saved for these
            // inputs (load() changes nothing when it fails)
            const auto load_cached = [&] {
                std::string why = bed::damage(file, inputs);
                if (why.empty() && bed::cached(file, inputs)) {
                    try {
                        const bool checked = bed::verify(file, inputs);
                        sim_.load(file);
                        report.source = BedReport::Source::cache;
                        say("loaded the settled bed " + file +
                            (checked ? std::string() : " (saved without a sum file: its bytes are not checked)"));
                        return true;
                    } catch (const error& e) {  // (changed since damage() looked)
                        why = e.what();
                    }
                }
                if (!why.empty() && why != damaged)
                    say("the cached bed " + file + " is not used: " + why + "; settling it again");
                damaged = why;
                return false;
            };
            for (;;) {
                if (load_cached()) return report;
                auto [held, holder] = io::LockFile::try_acquire(file + ".lock");
                if (holder && holder->error != 0)
                    throw error(def_.cache_name + " = \"" + def_.cache +
                                "\": cannot create the bed's lock file: " + holder->host);
                if (held.held()) {
                    lock = std::move(held);
                    if (load_cached()) return report;  // made just before we took the lock
                    break;                             // ours to make (or to make again)
                }
                if (!told)
                    say("the bed " + file + " is being made by " + holder->describe() + " (" + file +
                        ".lock); waiting for it");
                told = true;
                for (int k = 0; k < 10 && !stop(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
                if (stop()) {
                    report.stopped = BedReport::Stop::waiting;
                    return report;
                }
            }
        }
        const auto& region = def_.fill.region;
        say(detail::cat(def_.fill.count, " bodies placed (", fill::to_string(def_.fill.method), ", region ",
                        region.y_max - region.y_min, " high); settling"));
        bed::Settler<Sim> settler(sim_, def_.settle);
        const auto t0 = std::chrono::steady_clock::now();
        const auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
        while (!settler.done()) {
            settler.advance(hooks.chunk);
            if (hooks.settling) hooks.settling(settler, wall());
            if (stop()) {
                report.stopped = BedReport::Stop::settling;
                report.steps = settler.steps();
                report.time = sim_.time();
                return report;
            }
        }
        report.wall_seconds = wall();
        report.steps = settler.steps();
        report.time = sim_.time();
        const auto st = fill::bed_stats(sim_);
        say(detail::cat("settled in ", settler.steps(), " steps (t = ", sim_.time(), ", ",
                        static_cast<long>(report.wall_seconds), " s): bed ", st.height, " high, bulk area fraction ",
                        st.area_fraction));
        // a bed whose bodies touch almost nothing did not settle (a threshold
        // the loose fill is already below: dt = fill_dt = 1e-6 checks it after
        // 0.005 time units of fall); never cached, never discharged
        if (st.bodies_in_band > 0 && st.coordination < 1)
            throw error(detail::cat("the bed did not settle: its bodies touch ", st.coordination,
                                    " others on average (a settled bed: about 3 or 4) when its kinetic energy per "
                                    "body fell below ",
                                    def_.threshold_name, " = ", def_.settle.threshold, " after ", settler.steps(),
                                    " steps (t = ", sim_.time(), "); not saved to the bed cache"));
        if (!file.empty()) {
            bed::save(sim_, file, inputs);
            say("saved the settled bed to " + file);
        }
        return report;
    }

    /// Opens the orifices: t = 0 of the discharge (Simulation::open_orifices).
    void open() { sim_.open_orifices(); }

    /// Steps on to step `end` in chunks of at most `most` steps that also end
    /// at every multiple of each interval in `every` (0: none), counted from
    /// step 0 (the opening): a program's outputs fall on their steps whatever
    /// the step a resumed run starts at. After each chunk, `after(steps,
    /// wall_seconds)` with the chunk's steps and their wall time; false stops.
    /// Returns true at `end`, false when after() stopped the run.
    template <class After>
    bool discharge(std::int64_t end, std::initializer_list<std::int64_t> every, std::int64_t most, After&& after) {
        require(most > 0, "Pipeline::discharge: chunks of at most ", most, " steps: must be > 0");
        while (sim_.step_count() < end) {
            const std::int64_t s = sim_.step_count();
            std::int64_t next = std::min(end, s + most);
            for (const std::int64_t e : every)
                if (e > 0) next = std::min(next, next_multiple(s, e));
            const auto t0 = std::chrono::steady_clock::now();
            sim_.run(next - s);
            const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            if (!after(next - s, wall)) return false;
        }
        return true;
    }

private:
    /// The bodies of the fill; fill.progress then dropped (it may refer to
    /// the caller's locals of the constructor's call).
    std::vector<BodyInit> place(const Shape& shape) {
        auto bodies = fill::place(shape, def_.fill);
        def_.fill.progress = nullptr;
        return bodies;
    }

    PipelineDef def_;
    Sim sim_;
};

}  // namespace grainflow::pipeline
