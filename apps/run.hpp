#pragma once
// The `grainflow` program's run of one scene, for one compiled Simulation
// type (shape x silo x observer set): fill and settle (or load the cached
// bed), open, discharge, the library's sequence (grainflow/pipeline.hpp),
// and the run folder (docs/scenes.md, "The run folder"):
//
//   scene.json       the scene with every default filled in
//   summary.json     Q with its errors and drift flag (total, per orifice, per
//                    kind), every observer's results, run time, threads, version
//   discharge.csv    one row per discharge event (io/events.hpp)
//   timeseries.csv   t, discharged bodies and mass, kinetic energy per body, running Q
//   fields.csv/.vti  coarse-grained fields (with observers.coarse_grain)
//   dumps/           LAMMPS-style snapshots (outputs.dump_every)
//   checkpoint.ckpt  the simulation (Simulation::save), and checkpoint.state:
//                    what the program adds (observer sums, time series,
//                    wall time), tied to the .ckpt by its hash
//
// Every file is written whole or not at all (io::write_file_atomic).
#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <grainflow/bed.hpp>
#include <grainflow/boundary/hopper.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/atomic_file.hpp>
#include <grainflow/io/events.hpp>
#include <grainflow/io/fields.hpp>
#include <grainflow/io/lock_file.hpp>
#include <grainflow/io/state_stream.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/observe/order_parameter.hpp>
#include <grainflow/observe/region_stats.hpp>
#include <grainflow/parallel.hpp>
#include <grainflow/pipeline.hpp>
#include <grainflow/scene.hpp>
#include <grainflow/simulation.hpp>

#if __has_include(<grainflow/io/dump.hpp>)
#include <grainflow/io/dump.hpp>
#define GRAINFLOW_APP_HAS_DUMP 1
#endif

#include "progress.hpp"

#ifndef GRAINFLOW_VERSION
#define GRAINFLOW_VERSION "unknown"
#endif
#ifndef GRAINFLOW_GIT_HASH
#define GRAINFLOW_GIT_HASH "unknown"
#endif

namespace app {
namespace gf = grainflow;
namespace fs = std::filesystem;

/// Exit statuses (docs/scenes.md): 0 done, 1 a failure during the run, 2 a bad
/// scene or command line (nothing written), 128 + signal when stopped by
/// SIGINT (130) or SIGTERM (143) after writing a checkpoint.
inline constexpr int exit_ok = 0, exit_failure = 1, exit_usage = 2;

/// The signal that asked the run to stop (0: none); set by the handler,
/// read between chunks of steps.
inline volatile std::sig_atomic_t stop_signal = 0;

struct Request {
    gf::scene::Scene scene;
    std::string dir;      ///< the run folder
    bool resume = false;  ///< continue DIR/checkpoint.ckpt (or start over if there is none)
    bool settle_only = false;  ///< fill and settle into the bed cache, nothing else (`grainflow settle`)
    bool validate_only = false;  ///< build the run and make its checks, nothing else (`grainflow validate`)
    /// --stop-at: stop the discharge at this time (> 0) as a signal would, then exit 0; 0: run to the end
    double stop_at = 0;
    /// The step falls back to one thread where its threads run slower than
    /// one (Simulation::set_thread_fallback); false: --no-thread-fallback.
    bool thread_fallback = true;
};

/// What stops a run before it writes anything but is not the scene's fault
/// (a run folder in use or not writable, a bed cache that cannot be used): exit 2.
class Refused : public gf::error {
public:
    using gf::error::error;
};

/// Whether a file can be created in `dir` (tried: permissions, a read-only or
/// virtual file system such as /proc; root passes every permission check).
inline bool can_create_in(const fs::path& dir) {
    const std::string probe = (dir / (".grainflow-probe." + std::to_string(::getpid()))).string();
    const int fd = ::open(probe.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
    if (fd < 0) return false;
    ::close(fd);
    ::unlink(probe.c_str());
    return true;
}

/// The run folder's lock file (io/lock_file.hpp): one process per folder.
inline std::string folder_lock(const std::string& dir) { return (fs::path(dir) / "grainflow.lock").string(); }

/// A Refused naming the live process that holds `dir`'s lock, if one does.
inline void check_folder_free(const std::string& dir) {
    const auto h = gf::io::read_lock(folder_lock(dir));
    if (h && h->alive())
        throw Refused("'" + dir + "' is in use by " + h->describe() + " (" + folder_lock(dir) +
                      "): wait for it to finish, or stop it");
}

/// Creates the run folder if needed and takes its lock; a Refused naming the
/// folder and the reason (or the holder) otherwise.
inline gf::io::LockFile lock_folder(const std::string& dir) {
    if (dir.empty()) throw Refused("--out is \"\": name a folder");
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir))
        throw Refused("cannot make the run folder '" + dir + "': " + (ec ? ec.message() : "not a folder"));
    auto [lock, holder] = gf::io::LockFile::try_acquire(folder_lock(dir));
    if (lock.held()) return std::move(lock);
    if (holder->error != 0)
        throw Refused("cannot write in the run folder '" + dir + "': " + std::strerror(holder->error));
    throw Refused("'" + dir + "' is in use by " + holder->describe() + " (" + folder_lock(dir) +
                  "): wait for it to finish, or stop it");
}

/// An observer that samples only once the orifices are open and `from`
/// steps of the discharge have passed (not while the bed settles, not in the
/// transient), or never when it holds none.
template <class O>
class Gated {
public:
    Gated() = default;
    Gated(O o, std::int64_t from) : o_(std::move(o)), from_(from) {}
    std::int64_t sample_every() const { return o_ ? o_->sample_every() : std::numeric_limits<std::int64_t>::max(); }
    template <class Sim>
    void sample(const Sim& sim) {
        if (o_ && sim.boundary().is_open() && sim.step_count() >= from_) o_->sample(sim);
    }
    O* get() { return o_ ? &*o_ : nullptr; }
    const O* get() const { return o_ ? &*o_ : nullptr; }

private:
    std::optional<O> o_;
    std::int64_t from_ = 0;
};

inline nlohmann::json to_json(const gf::observe::FlowFit& f) {
    return {{"Q", f.rate},
            {"block_error", f.block_error},
            {"standard_error", f.standard_error},
            {"t_begin", f.t_begin},
            {"t_end", f.t_end},
            {"events", f.events},
            {"first_half", {{"Q", f.first_half_rate}, {"block_error", f.first_half_error}}},
            {"second_half", {{"Q", f.second_half_rate}, {"block_error", f.second_half_error}}},
            {"drift_significance", f.drift_significance()},
            {"drift_sigmas", f.drift_sigmas},
            {"drift", f.drift},
            // trend_t is null when the block slopes lie exactly on a sloped line (infinite)
            {"trend", {{"slope", f.trend_slope}, {"slope_error", f.trend_error}, {"t", f.trend_t},
                       {"t_critical", f.trend_t_critical}, {"trend", f.trend}}}};
}

inline std::string read_bytes(const std::string& path) {
    std::ifstream is(path, std::ios::binary);
    gf::require(static_cast<bool>(is), "cannot open '", path, "'");
    std::ostringstream ss;
    ss << is.rdbuf();
    return ss.str();
}

template <class Boundary>
Boundary make_boundary(const gf::scene::Scene& sc) {
    if constexpr (std::is_same_v<Boundary, gf::boundary::LateralOrifice>)
        return Boundary(gf::scene::lateral_def(sc.geometry));
    else if constexpr (std::is_same_v<Boundary, gf::boundary::BaseOrifices>)
        return Boundary(gf::scene::base_def(sc.geometry));
    else
        return Boundary(gf::scene::hopper_def(sc.geometry));
}

template <class Shape, class Boundary, bool CoarseGraining>
class Run {
    using Law = gf::contact::HertzHistory;
    using RS = Gated<gf::observe::RegionStats>;
    using OP = Gated<gf::observe::OrderParameter>;
    using CG = Gated<gf::observe::CoarseGrain>;
    template <class... Extra>
    using SimWith = gf::Simulation<Shape, Law, Boundary, gf::observe::FlowRate, RS, OP, Extra...>;
    using Sim = std::conditional_t<CoarseGraining, SimWith<CG>, SimWith<>>;
    using Pipeline = gf::pipeline::Pipeline<Sim>;

public:
    /// Builds the simulation: every check of the library's (placement,
    /// time step, overlaps) happens here, before anything is written.
    explicit Run(const Request& q) : q_(q), sc_(q.scene), dir_(q.dir) {
        gf::pipeline::PipelineDef pd;
        pd.sim.dt = sc_.dt;
        pd.sim.seed = sc_.particles.seed;
        pd.fill = gf::scene::fill_def(sc_);
        pd.settle.threshold = sc_.phases.settle_threshold;
        pd.settle.fill_dt = sc_.phases.fill_dt;
        pd.settle.max_time = sc_.phases.settle_max_time;
        pd.cache = sc_.phases.cache;
        pd.cache_name = "phases.settle.cache";
        pd.threshold_name = "phases.settle.threshold";
        Law law;
        law.params = sc_.law;
        // the placement shows its progress and stops on a signal (N = 1e7 takes a minute)
        const auto t_fill = std::chrono::steady_clock::now();
        pd.fill.progress = [&](std::size_t placed, std::size_t n) {
            const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_fill).count();
            if (wall > 1) {
                Status st;
                st.phase = "fill";
                st.fraction = static_cast<double>(placed) / static_cast<double>(n);
                st.rate = 0;
                st.detail = std::to_string(placed) + " of " + std::to_string(n) + " bodies placed";
                progress_.update(st);
            }
            return stop_signal == 0;
        };
        gf::observe::FlowRateDef frd;
        frd.t_begin = sc_.phases.fit_from;
        frd.blocks = sc_.phases.fit_blocks;
        frd.drift_sigmas = sc_.phases.drift_sigmas;
        const auto& ob = sc_.observers;
        RS rs;
        if (ob.region_stats.enabled)
            rs = RS(gf::observe::RegionStats({ob.region_stats.regions, sc_.steps(ob.region_stats.sample_every)}),
                    sc_.steps(ob.region_stats.from));
        OP op;
        if (ob.order_parameter.enabled) {
            gf::observe::OrderParameterDef d;
            d.regions = ob.order_parameter.regions;
            d.sample_every = sc_.steps(ob.order_parameter.sample_every);
            d.director = ob.director;
            op = OP(gf::observe::OrderParameter(d), sc_.steps(ob.order_parameter.from));
        }
        // the fill (the checkpoint or the bed replaces its bodies)
        if constexpr (CoarseGraining)
            pipeline_.emplace(std::move(pd), gf::scene::shape_of<Shape>(sc_), law, make_boundary<Boundary>(sc_), gf::observe::FlowRate(frd), rs,
                              op, CG(gf::observe::CoarseGrain(ob.cg), sc_.steps(ob.cg_from)));
        else
            pipeline_.emplace(std::move(pd), gf::scene::shape_of<Shape>(sc_), law, make_boundary<Boundary>(sc_), gf::observe::FlowRate(frd), rs,
                              op);
        sim_ = &pipeline_->sim();
        sim_->set_reinsertion(sc_.phases.reinsertion);
        if (!q.thread_fallback) {
            gf::ThreadFallback f;
            f.enabled = false;
            sim_->set_thread_fallback(f);
        }
        total_ = sc_.steps(sc_.phases.discharge_time);
        // the fall's step against the contact time, as the Settler will set it:
        // refused here, not after scene.json is written (at step 0 setting a
        // step and setting dt back changes nothing: the time origin stays 0)
        const double fill_dt = pipeline_->def().settle.fill_dt;
        if (fill_dt != sc_.dt) {
            gf::scene::detail::at_path(gf::detail::cat("phases.settle.fill_dt = ", fill_dt),
                                       [&] { sim_->set_time_step(fill_dt); });
            sim_->set_time_step(sc_.dt);
        }
        // a scene that cannot finish in reasonable time: said before the work
        // (at 1e7 body-steps a second and thread, about the library's speed)
        const double days = static_cast<double>(total_) * static_cast<double>(sc_.particles.N) /
                            (1e7 * std::max(1, sc_.threads)) / 86400;
        if (days > 1 && !q_.validate_only)
            progress_.note(gf::detail::cat("grainflow: warning: the discharge alone is ", static_cast<double>(total_) *
                                           static_cast<double>(sc_.particles.N), " body-steps, about ",
                                           std::round(days * 10) / 10, " days at 1e7 body-steps a second and thread"));
    }

    /// The checks that need the files: the bed cache (writable, its bed the
    /// one saved for these inputs), the run folder to resume. A gf::error
    /// (exit 2) before anything is written; `grainflow validate` makes them too.
    void preflight() {
        const std::string cache = sc_.phases.cache;
        const bool from_fill = !(q_.resume && fs::exists(path("checkpoint.state")));
        if (!cache.empty() && from_fill) {
            // the nearest folder that exists must take the bed: a read-only
            // cache found after the settling loses the settling
            fs::path p = fs::absolute(cache);
            while (!fs::exists(p) && p.has_parent_path() && p != p.parent_path()) p = p.parent_path();
            if (!fs::is_directory(p) || !can_create_in(p))
                throw Refused("phases.settle.cache = \"" + cache + "\": '" + p.string() +
                              "' is not a folder this process can write in (" + std::strerror(errno) + ")");
            const auto inputs = pipeline_->bed_inputs();
            const std::string bed = pipeline_->bed_file(inputs);
            if (const std::string why = gf::bed::damage(bed, inputs); !why.empty()) {
                // a damaged bed is never used: the run settles it again (settle() says why)
                if (q_.validate_only)
                    progress_.note("grainflow: warning: phases.settle.cache: the cached bed " + bed + " is not used: " +
                                   why + "; a run settles it again");
            } else if (!gf::bed::cached(bed, inputs)) {
                // room for the bed: its checkpoint is the run's, about as large as one
                const double need = 2 * static_cast<double>(sim_->size()) * 400;
                std::error_code ec;
                const auto sp = fs::space(p, ec);
                if (!ec && static_cast<double>(sp.available) < need)
                    throw Refused(gf::detail::cat("phases.settle.cache = \"", cache, "\": ", sp.available / 1000000,
                                                  " MB free in '", p.string(), "', the bed needs about ",
                                                  need / 1e6, " MB"));
            }
        }
        if (!q_.resume && !q_.validate_only && !q_.settle_only) check_disk();
        if (q_.resume && !fs::exists(path("checkpoint.state")) && fs::exists(path("checkpoint.ckpt")))
            throw Refused("'" + dir_ + "' has a checkpoint.ckpt but no checkpoint.state (the program's state "
                          "that belongs to it): it cannot be resumed; remove checkpoint.ckpt to run it again from the fill");
    }

    int execute() {
        Sim& sim = *sim_;
        if (q_.settle_only) return settle();
        if (q_.resume && fs::exists(path("checkpoint.state"))) {
            load_checkpoint();
            if (finished_) {
                progress_.note("grainflow: " + dir_ + " is complete (t = " + std::to_string(sim.time()) +
                               "); its outputs are written again");
                write_outputs(true);
                return exit_ok;
            }
            progress_.note(gf::detail::cat("grainflow: resuming ", dir_, " at t = ", sim.time(), " (step ",
                                           sim.step_count(), " of ", total_, ")"));
        } else {
            if (q_.resume)
                progress_.note("grainflow: " + dir_ + " has no checkpoint: starting from the fill");
            fs::create_directories(dir_);
            gf::io::write_file_atomic(path("scene.json"), sc_.echo.dump(2) + "\n");
            if (const int rc = settle(); rc != exit_ok) return rc;
            write_bed_json();
            sim.open_orifices();  // t = 0 of the discharge
            at_step();            // the settled bed: time series row, dump, checkpoint
        }
        return discharge();
    }

private:
    std::string path(const std::string& name) const { return (fs::path(dir_) / name).string(); }

    /// The run folder's files against the free space where it goes: the
    /// dumps (170 bytes a circle each, io/dump.hpp's lines), the checkpoint
    /// pair (300 bytes a body, twice while one replaces the other), the fields
    /// (27 numbers a point, in fields.csv and fields.vti). A Refused naming
    /// the key of the largest part when they cannot fit.
    void check_disk() const {
        if (dir_.empty()) return;  // (lock_folder() refuses it)
        const double circles = static_cast<double>(sc_.particles.N) * (1 + sc_.particles.X_db);
        double dumps = 0;
        if (sc_.outputs.dump_every > 0)
            dumps = std::floor(static_cast<double>(total_) / static_cast<double>(sc_.steps(sc_.outputs.dump_every))) + 1;
        const double dump_bytes = dumps * circles * 170, ckpt = 2 * 2 * 300 * static_cast<double>(sim_->size());
        double fields = 0;
        if (sc_.observers.coarse_grain && sc_.outputs.fields) {
            const auto [nx, ny] = gf::observe::CoarseGrain::grid_points(sc_.observers.cg);
            fields = 2 * nx * ny * 27 * 22;
        }
        fs::path p = fs::absolute(dir_);
        while (!fs::exists(p) && p.has_parent_path() && p != p.parent_path()) p = p.parent_path();
        std::error_code ec;
        const auto sp = fs::space(p, ec);
        const double need = dump_bytes + ckpt + fields;
        // (a virtual file system, /proc: no capacity; lock_folder() says it cannot take a folder)
        if (ec || sp.capacity == 0 || static_cast<double>(sp.available) >= need) return;
        const std::string key = dump_bytes >= fields && dump_bytes >= ckpt ? gf::detail::cat("outputs.dump_every = ", sc_.outputs.dump_every)
                                : fields >= ckpt ? std::string("observers.coarse_grain.spacing")
                                                 : gf::detail::cat("particles.N = ", sc_.particles.N);
        throw Refused(gf::detail::cat(key, ": the run folder would take an estimated ", std::round(need / 1e7) / 100,
                                      " GB (", dumps, " dumps of ", std::round(circles * 170 / 1e4) / 100, " MB, ",
                                      "the checkpoints ", std::round(ckpt / 1e4) / 100, " MB, the fields ",
                                      std::round(fields / 1e4) / 100, " MB), more than the ",
                                      std::round(static_cast<double>(sp.available) / 1e7) / 100, " GB free in '",
                                      p.string(), "'"));
    }

    // ---- fill and settle --------------------------------------------------------------

    /// The settled bed (pipeline.hpp: from the bed cache, or settled and saved
    /// there), its progress on stderr; a signal stops it (128 + signal).
    int settle() {
        Sim& sim = *sim_;
        gf::pipeline::Hooks<Sim> hooks;
        hooks.note = [&](const std::string& m) { progress_.note("grainflow: " + m); };
        hooks.stop = [] { return stop_signal != 0; };
        hooks.chunk = chunk_cap();
        hooks.settling = [&](const gf::bed::Settler<Sim>& settler, double wall) {
            Status s;
            s.phase = settler.stage() == gf::bed::Settler<Sim>::Stage::fall ? "settle (fall)" : "settle (relax)";
            s.time = sim.time();
            s.rate = wall > 0 ? static_cast<double>(settler.steps()) * static_cast<double>(sim.size()) / wall : 0;
            s.detail = "KE/body " + Progress::fmt("%.2e", sim.kinetic_energy_per_body()) + " -> " +
                       Progress::fmt("%.0e", settler.target());
            note_thread_events(phase_settle);
            s.threads = threads_status();
            progress_.update(s);
        };
        const gf::pipeline::BedReport bed = pipeline_->settle(hooks);
        using Stop = gf::pipeline::BedReport::Stop;
        if (bed.stopped == Stop::settling)
            progress_.note(gf::detail::cat("grainflow: stopped by signal ", static_cast<int>(stop_signal),
                                           " while settling (t = ", sim.time(), "); ",
                                           q_.settle_only ? std::string("`grainflow settle` starts again from the fill")
                                                          : "`grainflow resume " + dir_ + "` starts again from the fill"));
        if (bed.stopped != Stop::none) return 128 + stop_signal;
        const bool cached = bed.source == gf::pipeline::BedReport::Source::cache;
        bed_ = {{"source", cached ? "cache" : "settled"},
                {"file", bed.file.empty() ? nlohmann::json(nullptr) : nlohmann::json(bed.file)}};
        if (!cached) {
            bed_["settle_wall_seconds"] = bed.wall_seconds;
            bed_["settle_steps"] = bed.steps;
            bed_["settle_time"] = bed.time;
        }
        return exit_ok;
    }

    /// The settled bed's statistics (fill::bed_stats) and where it came from,
    /// written to DIR/bed.json at the opening and copied into summary.json.
    void write_bed_json() {
        const auto st = gf::fill::bed_stats(*sim_);
        bed_["threads"] = gf::threads();
        bed_["stats"] = {{"height", st.height},
                         {"bulk_height", st.bulk_height},
                         {"band", {st.band_bottom, st.band_top}},
                         {"area_fraction", st.area_fraction},
                         {"coordination", st.coordination},
                         {"wall_coordination", st.wall_coordination},
                         {"psi6_local", st.psi6_local},
                         {"psi6_global", st.psi6_global},
                         {"bodies_in_band", st.bodies_in_band},
                         {"rattlers", st.rattlers}};
        gf::io::write_file_atomic(path("bed.json"), bed_.dump(2) + "\n");
    }

    /// Body-steps between two looks at the signal flag and the progress line: a
    /// fraction of a second at 4e7 to 9e7 body-steps/s (docs/performance.md),
    /// so that SIGINT is answered at once and the progress line moves.
    static constexpr std::int64_t body_steps_per_look = 20'000'000;
    /// Steps between two looks: body_steps_per_look / bodies, at least 1.
    std::int64_t chunk_cap() const {
        return std::max<std::int64_t>(
            1, body_steps_per_look / static_cast<std::int64_t>(std::max<std::size_t>(1, sim_->size())));
    }

    // ---- discharge ------------------------------------------------------------------

    int discharge() {
        Sim& sim = *sim_;
        const std::int64_t ts = sc_.steps(sc_.outputs.timeseries_every);
        const std::int64_t ck = sc_.outputs.checkpoint_every > 0 ? sc_.steps(sc_.outputs.checkpoint_every) : 0;
        const std::int64_t du = sc_.outputs.dump_every > 0 ? sc_.steps(sc_.outputs.dump_every) : 0;
        const std::int64_t cap = chunk_cap();
        // --stop-at: the step the discharge stops at (none if it is the end or beyond)
        const std::int64_t stop = q_.stop_at > 0 && sc_.steps(q_.stop_at) < total_ ? sc_.steps(q_.stop_at) : -1;
        // chunks that end at each output's steps (pipeline.hpp), then the outputs
        const bool ran = pipeline_->discharge(stop >= 0 ? stop : total_, {ts, ck, du}, cap,
                                              [&](std::int64_t steps, double wall) {
                                                  wall_ += wall;
                                                  body_steps_ += static_cast<double>(steps) *
                                                                 static_cast<double>(sim.size());
                                                  if (sim.step_count() < total_) at_step();
                                                  show();
                                                  return stop_signal == 0;
                                              });
        if (!ran) {
            save_checkpoint();
            write_outputs(false);
            progress_.note(gf::detail::cat("grainflow: stopped by signal ", static_cast<int>(stop_signal), " at t = ",
                                           sim.time(), "; checkpoint and outputs written: `grainflow resume ", dir_,
                                           "` continues"));
            return 128 + stop_signal;
        }
        if (stop >= 0) {
            save_checkpoint();
            write_outputs(false);
            progress_.end_line();
            progress_.note(gf::detail::cat("grainflow: stopped at t = ", sim.time(), " (step ", sim.step_count(),
                                           ", --stop-at ", q_.stop_at, "); checkpoint and outputs written: `grainflow resume ",
                                           dir_, "` continues"));
            return exit_ok;
        }
        finished_ = true;
        timeseries_row();
        if (du && total_ % du == 0) dump();
        save_checkpoint();
        write_outputs(true);
        progress_.end_line();
        summary_note();
        return exit_ok;
    }

    /// What happens at a step of the schedule (multiples of each interval,
    /// from step 0 of the discharge): a time series row, a dump, a checkpoint.
    void at_step() {
        const std::int64_t s = sim_->step_count();
        if (s % sc_.steps(sc_.outputs.timeseries_every) == 0) timeseries_row();
        if (sc_.outputs.dump_every > 0 && s % sc_.steps(sc_.outputs.dump_every) == 0) dump();
        if (sc_.outputs.checkpoint_every > 0 && s % sc_.steps(sc_.outputs.checkpoint_every) == 0) {
            save_checkpoint();
            write_outputs(false);
        }
    }

    double discharged_mass() const {
        double m = 0;
        for (const auto& e : sim_->discharges()) m += e.mass;
        return m;
    }

    /// Q fitted over the window at the current time, if the window is open yet.
    std::optional<gf::observe::FlowFit> fit_total() const {
        const auto& fr = gf::observe::find_observer<gf::observe::FlowRate>(*sim_);
        const auto [t0, t1] = fr.window(sim_->time());
        if (!(t1 > t0)) return std::nullopt;
        return fr.total(sim_->time());
    }

    void timeseries_row() {
        const auto q = fit_total();
        series_.push_back({sim_->time(), static_cast<double>(sim_->discharges().size()), discharged_mass(),
                           sim_->kinetic_energy_per_body(), q ? q->rate : std::numeric_limits<double>::quiet_NaN()});
    }

    void dump() {
#ifdef GRAINFLOW_APP_HAS_DUMP
        fs::create_directories(path("dumps"));
        const std::int64_t s = sim_->step_count();
        gf::io::write_lammps_dump(path("dumps/dump." + std::to_string(s) + ".lammpstrj"), *sim_, s);
#else
        // the LAMMPS dump writer (grainflow/io/dump.hpp) is not in this build
        if (!dump_warned_) progress_.note("grainflow: outputs.dump_every is set but this build has no dump writer");
        dump_warned_ = true;
#endif
    }

    void show() {
        note_thread_events(phase_discharge);
        Status s;
        s.phase = "discharge";
        s.threads = threads_status();
        s.time = sim_->time();
        s.fraction = static_cast<double>(sim_->step_count()) / static_cast<double>(total_);
        s.rate = wall_ > 0 ? body_steps_ / wall_ : 0;
        s.discharged = sim_->discharges().size();
        if (!series_.empty()) s.q = series_.back()[4];
        progress_.update(s);
    }

    // ---- threads ----------------------------------------------------------------------

    static constexpr double phase_settle = 0, phase_discharge = 1;

    /// The step's fallbacks and retries since the last look (Simulation::
    /// thread_use), each said on stderr and kept for summary.json (and the
    /// checkpoint, so that a resumed run lists those before it).
    void note_thread_events(double phase) {
        const auto& ev = sim_->thread_use().events;
        const std::string when = phase == phase_settle ? " of the settling" : " of the discharge";
        for (; seen_events_ < ev.size(); ++seen_events_) {
            const gf::ThreadEvent& e = ev[seen_events_];
            thread_events_.push_back({phase, e.time, static_cast<double>(e.step), static_cast<double>(e.from),
                                      static_cast<double>(e.to), e.ratio, e.retry_after});
            if (e.to < e.from)
                progress_.note(gf::detail::cat(
                    "grainflow: ", e.from, " threads ran slower than one would (", Progress::fmt("%.3g", e.ratio),
                    " times one thread's time per body-step: another process on a core?); one thread from t = ",
                    e.time, when,
                    ", with the same results",
                    e.retry_after > 0 ? gf::detail::cat("; ", e.from, " again after ", e.retry_after, " s") : "",
                    " (--no-thread-fallback keeps them)"));
            else
                progress_.note(gf::detail::cat("grainflow: trying ", e.to, " threads again at t = ", e.time, when));
        }
    }

    /// The progress line's thread part: empty while the step has the threads
    /// it asked for, "1 of 2 threads" after a fallback.
    std::string threads_status() const {
        const gf::ThreadUse& u = sim_->thread_use();
        if (!u.fallen_back()) return {};
        return gf::detail::cat(u.used, " of ", u.requested, " threads");
    }

    nlohmann::json thread_events_json() const {
        nlohmann::json a = nlohmann::json::array();
        for (const auto& e : thread_events_)
            a.push_back({{"phase", e[0] == phase_settle ? "settle" : "discharge"},
                         {"t", e[1]},
                         {"step", static_cast<std::int64_t>(e[2])},
                         {"from", static_cast<int>(e[3])},
                         {"to", static_cast<int>(e[4])},
                         {"ratio", e[5]},
                         {"retry_after", e[6]}});
        return a;
    }

    void summary_note() {
        const auto q = fit_total();
        std::string m = gf::detail::cat("grainflow: done, t = ", sim_->time(), ", ", sim_->discharges().size(),
                                        " bodies discharged");
        if (q)
            m += gf::detail::cat("; Q = ", q->rate, " +- ", q->block_error, " (block error), ",
                                 q->drift ? "DRIFT: not steady over the window" : "no drift",
                                 q->trend ? "; TREND over the blocks (t = " + std::to_string(q->trend_t) + ")" : "");
        // a fit of fewer events than two a block is noise, whatever its error says
        if (q && q->events < 2 * static_cast<std::size_t>(sc_.phases.fit_blocks))
            m += gf::detail::cat("\ngrainflow: warning: only ", q->events, " discharge events in the fit window (t = ",
                                 q->t_begin, " .. ", q->t_end, ") for ", sc_.phases.fit_blocks,
                                 " blocks: Q and its error mean little (a wider orifice, a longer discharge, an "
                                 "earlier phases.discharge.fit_from)");
        progress_.note(m + "\ngrainflow: results in " + dir_ + " (summary.json, discharge.csv, timeseries.csv" +
                       (CoarseGraining && sc_.outputs.fields ? ", fields.csv, fields.vti" : "") +
                       (sc_.outputs.dump_every > 0 ? ", dumps/" : "") + "); figures: python3 scripts/plot_run.py " +
                       dir_);
    }

    // ---- outputs ------------------------------------------------------------------

    void write_outputs(bool complete) {
        Sim& sim = *sim_;
        if (sc_.outputs.discharge_csv)
            gf::io::write_events_csv(path("discharge.csv"), sim.discharges(), sim.shape());
        std::string ts = "t,discharged_bodies,discharged_mass,kinetic_energy_per_body,running_Q\n";
        for (const auto& r : series_) {
            for (std::size_t k = 0; k < r.size(); ++k) {
                if (k) ts += ',';
                if (!std::isnan(r[k])) gf::io::detail::put_number(ts, r[k]);
            }
            ts += '\n';
        }
        gf::io::write_file_atomic(path("timeseries.csv"), ts);
        if constexpr (CoarseGraining) {
            const auto* cg = gf::observe::find_observer<CG>(sim).get();
            if (sc_.outputs.fields && cg && cg->frames() > 0) {
                const auto f = cg->fields();
                gf::io::write_fields_csv(path("fields.csv"), f);
                gf::io::write_fields_vti(path("fields.vti"), f);
            }
        }
        gf::io::write_file_atomic(path("summary.json"), summary(complete).dump(2) + "\n");
    }

    nlohmann::json summary(bool complete) const {
        const Sim& sim = *sim_;
        using nlohmann::json;
        json out;
        out["grainflow"] = {{"version", GRAINFLOW_VERSION}, {"git", GRAINFLOW_GIT_HASH}};
        out["complete"] = complete;
        out["simulation"] = {{"shape", Shape::name},
                             {"law", Law::name},
                             {"silo", Boundary::name},
                             {"coarse_grain", CoarseGraining},
                             {"bodies", sim.size()}};
        out["time"] = sim.time();
        out["steps"] = sim.step_count();
        out["discharged"] = {{"bodies", sim.discharges().size()}, {"mass", discharged_mass()}};
        // Q: total, per orifice, per kind (null before the fit window opens)
        const auto& fr = gf::observe::find_observer<gf::observe::FlowRate>(sim);
        json q;
        const auto total = fit_total();
        q["total"] = total ? to_json(*total) : json(nullptr);
        q["orifices"] = json::array();
        q["kinds"] = json::object();
        if (total) {
            for (int k = 0; k < sim.boundary().orifice_count(); ++k)
                q["orifices"].push_back(to_json(fr.orifice(sim.time(), k)));
            for (int k = 0; k < gf::max_kinds; ++k) {
                const auto kind = static_cast<gf::BodyKind>(k);
                if (!sim.shape().accepts(kind)) continue;
                q["kinds"][std::string(gf::shape::kind_name(sim.shape(), kind))] =
                    to_json(fr.kind(sim.time(), static_cast<std::int8_t>(k)));
            }
        }
        out["flow_rate"] = q;
        json obs = json::object();
        if (const auto* rs = gf::observe::find_observer<RS>(sim).get()) obs["region_stats"] = rs->json();
        if (const auto* op = gf::observe::find_observer<OP>(sim).get()) obs["order_parameter"] = op->json();
        if constexpr (CoarseGraining) {
            if (const auto* cg = gf::observe::find_observer<CG>(sim).get()) {
                json mu = json::array();
                if (cg->def().contact_stress && cg->frames() > 0)
                    for (const auto& b : cg->mu_of_i())
                        mu.push_back({{"log10_I_lo", b.log10_i_lo}, {"log10_I_hi", b.log10_i_hi}, {"points", b.points},
                                      {"I_mean", b.i_mean}, {"mu_mean", b.mu_mean}, {"mu_std", b.mu_std}});
                const auto& g = cg->grid();
                obs["coarse_grain"] = {{"observer", "coarse_grain"}, {"frames", cg->frames()},
                                       {"sample_every", cg->sample_every()},
                                       {"grid", {{"x0", g.x0}, {"y0", g.y0}, {"spacing", g.h}, {"nx", g.nx}, {"ny", g.ny}}},
                                       {"mean_diameter", cg->mean_diameter()}, {"mu_of_I", mu},
                                       {"files", sc_.outputs.fields ? json{"fields.csv", "fields.vti"} : json::array()}};
            }
        }
        out["observers"] = obs;
        out["performance"] = {{"discharge_wall_seconds", wall_},
                              {"body_steps", body_steps_},
                              {"body_steps_per_second", wall_ > 0 ? body_steps_ / wall_ : 0.0},
                              {"threads", gf::threads()},
                              // the threads that ran the last step (1 after a fallback),
                              // and every fallback and retry (docs/scenes.md, "The run folder")
                              {"threads_used", sim.thread_use().used},
                              {"thread_events", thread_events_json()}};
        // the silo's walls as they are now (open: with the orifices' gaps), for the figures
        json walls = json::array();
        for (const auto& w : sim.boundary().segments()) walls.push_back({w.x0, w.y0, w.x1, w.y1});
        out["walls"] = walls;
        if (fs::exists(path("bed.json"))) {
            std::ifstream is(path("bed.json"));
            out["bed"] = json::parse(is, nullptr, false);
        }
        out["scene"] = sc_.echo;
        return out;
    }

    // ---- checkpoints ------------------------------------------------------------------
    // checkpoint.ckpt: Simulation::save. checkpoint.state: the program's own
    // state, with the hash of the .ckpt it belongs to. Written as .ckpt.next,
    // then .state, then .next renamed to .ckpt: a stop between the last two
    // leaves a .state whose hash is the .next's, which resume recognises.

    // 002: the thread events after the time series; 001 (without them) is read too
    static constexpr char state_magic[8] = {'G', 'F', 'R', 'U', 'N', '0', '0', '2'};

    std::uint64_t scene_hash() const { return gf::io::fnv1a64(sc_.echo.dump()); }

    void save_checkpoint() {
        const Sim& sim = *sim_;
        const std::string ckpt = path("checkpoint.ckpt"), next = ckpt + ".next";
        sim.save(next);
        gf::io::StateWriter w;
        w.put(scene_hash());
        w.put(gf::io::fnv1a64(read_bytes(next)));
        w.put(sim.step_count());
        w.put(static_cast<std::uint8_t>(finished_));
        w.put(wall_);
        w.put(body_steps_);
        w.put_vec(series_);
        w.put_vec(thread_events_);
        if (const auto* rs = gf::observe::find_observer<RS>(sim).get()) rs->save_state(w);
        if (const auto* op = gf::observe::find_observer<OP>(sim).get()) op->save_state(w);
        if constexpr (CoarseGraining)
            if (const auto* cg = gf::observe::find_observer<CG>(sim).get()) cg->save_state(w);
        std::string file(state_magic, sizeof state_magic);
        gf::io::put(file, static_cast<std::uint64_t>(w.bytes.size()));
        gf::io::put(file, gf::io::fnv1a64(w.bytes));
        file += w.bytes;
        gf::io::write_file_atomic(path("checkpoint.state"), file);
        fs::rename(next, ckpt);
    }

    void load_checkpoint() {
        Sim& sim = *sim_;
        const std::string sp = path("checkpoint.state"), ckpt = path("checkpoint.ckpt"), next = ckpt + ".next";
        const std::string file = read_bytes(sp);
        gf::require(file.size() >= 24 && file.compare(0, 7, state_magic, 7) == 0 && (file[7] == '1' || file[7] == '2'),
                    "'", sp, "' is not a grainflow run state");
        const bool has_thread_events = file[7] == '2';
        std::uint64_t n = 0, sum = 0;
        std::memcpy(&n, file.data() + 8, 8);
        std::memcpy(&sum, file.data() + 16, 8);
        gf::require(n == file.size() - 24 && gf::io::fnv1a64(std::string_view(file).substr(24)) == sum, "'", sp,
                    "' is truncated or corrupt");
        gf::io::Reader r{file.data() + 24, static_cast<std::size_t>(n), sp, 5};
        std::uint64_t scene = 0, hash = 0;
        r.get(scene);
        gf::require(scene == scene_hash(), "'", sp, "' belongs to another scene than ", path("scene.json"));
        r.get(hash);
        // the .ckpt the state belongs to: checkpoint.ckpt, or a .next not yet renamed
        if (fs::exists(next) && gf::io::fnv1a64(read_bytes(next)) == hash) fs::rename(next, ckpt);
        gf::require(fs::exists(ckpt) && gf::io::fnv1a64(read_bytes(ckpt)) == hash, "'", ckpt,
                    "' is missing or not the checkpoint that '", sp, "' belongs to");
        sim.load(ckpt);
        std::int64_t step = 0;
        std::uint8_t finished = 0;
        r.get(step);
        gf::require(step == sim.step_count(), "'", sp, "' is of step ", step, ", the checkpoint of step ",
                    sim.step_count());
        r.get(finished);
        finished_ = finished != 0;
        r.get(wall_);
        r.get(body_steps_);
        r.get_vec(series_);
        thread_events_.clear();
        if (has_thread_events) r.get_vec(thread_events_);
        if (auto* rs = gf::observe::find_observer<RS>(sim).get()) rs->restore_state(r);
        if (auto* op = gf::observe::find_observer<OP>(sim).get()) op->restore_state(r);
        if constexpr (CoarseGraining)
            if (auto* cg = gf::observe::find_observer<CG>(sim).get()) cg->restore_state(r);
        gf::require(r.left == 0, "'", sp, "' has ", r.left, " bytes after the state");
    }

    const Request& q_;
    const gf::scene::Scene& sc_;
    std::string dir_;
    std::optional<Pipeline> pipeline_;  ///< the fill, the settling, the discharge (pipeline.hpp)
    Sim* sim_ = nullptr;                ///< pipeline_'s simulation
    std::int64_t total_ = 0;
    bool finished_ = false;
    double wall_ = 0, body_steps_ = 0;
    std::vector<std::array<double, 5>> series_;
    /// The step's fallbacks and retries: phase (phase_settle, phase_discharge),
    /// t, step, threads from, to, ratio, retry_after (note_thread_events).
    std::vector<std::array<double, 7>> thread_events_;
    std::size_t seen_events_ = 0;  ///< of sim_->thread_use().events, noted
    nlohmann::json bed_ = nlohmann::json::object();  ///< the bed's source and settling (bed.json)
    Progress progress_;
    bool dump_warned_ = false;
};

/// Builds the run (a bad scene the library finds: exit status 2, nothing
/// written), then executes it.
template <class R>
int drive(const Request& q) {
    std::optional<R> r;
    gf::io::LockFile lock;  // the run folder's, held to the end
    try {
        r.emplace(q);
        r->preflight();
        if (q.validate_only) return exit_ok;
        if (!q.settle_only) lock = lock_folder(q.dir);
    } catch (const gf::fill::Stopped& e) {
        std::fprintf(stderr, "\ngrainflow: stopped by signal %d while placing the bodies: %s (nothing written)\n",
                     static_cast<int>(stop_signal), e.what());
        return 128 + stop_signal;
    } catch (const Refused& e) {
        std::fprintf(stderr, "grainflow: %s\n", e.what());
        return exit_usage;
    } catch (const fs::filesystem_error& e) {  // a folder or cache path that cannot be looked at
        std::fprintf(stderr, "grainflow: %s\n", e.what());
        return exit_usage;
    } catch (const gf::error& e) {
        std::fprintf(stderr, "grainflow: invalid scene: %s\n", e.what());
        return exit_usage;
    }
    return r->execute();
}

/// The Simulation type of a scene in this silo: discs only or the mixture,
/// with or without the coarse-graining observer.
template <class Boundary>
int run_silo(const Request& q) {
    const bool discs = gf::scene::discs_only(q.scene), cg = q.scene.observers.coarse_grain;
    if (discs)
        return cg ? drive<Run<gf::shape::Disc, Boundary, true>>(q) : drive<Run<gf::shape::Disc, Boundary, false>>(q);
    return cg ? drive<Run<gf::shape::Mixture, Boundary, true>>(q) : drive<Run<gf::shape::Mixture, Boundary, false>>(q);
}

int run_lateral(const Request& q);
int run_base_orifices(const Request& q);
int run_hopper(const Request& q);

}  // namespace app
