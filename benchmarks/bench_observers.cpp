// bench_observers: the cost of observe::CoarseGrain against the step's.
//
//   bench_observers [--shape disc|mix|all] [--frames F] [--rounds R] [--steps S]
//                   [--n N] [--cache DIR] [--threshold E] [--discharge T] [--every E]
//
// The bed: N = 15000 bodies (shape::Disc, X_db = 0; or shape::Mixture, X_db =
// 0.5) in the lateral silo (LateralOrifice's default Def: walls x = +-50),
// filled on the lattice and settled as bench_step does (the same cache file
// names, so the two share beds: build/bench-cache), threshold E (default 1e-4
// M g d). With --discharge T > 0 the orifice is opened and T time units are
// run before timing (a flowing bed; not cached).
//
// 1. One frame: CoarseGrain with the study's lateral grid (-38.5..48.5 x
//    1.5..148.5, spacing 1, w = 1.414) samples the same state F times (default
//    21): median, min, max in ms; the same without the contact stress.
// 2. The step with and without observers, measured in the same run: R rounds
//    (default 5), each timing S steps (default 2000) of three copies of the
//    bed, in turn: no observer; CoarseGrain that never samples
//    (sample_every = 2^62); CoarseGrain sampling every E steps (--every E,
//    default 100: 0.01 time units at dt = 1e-4; 320 is the study scenes'
//    0.032, 2500 frames over their 80 time units of fields; S a multiple of
//    E takes the same frames every round). Medians per body-step, and the
//    cost of the coarse-graining per simulated time unit relative to the step's.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/parallel.hpp>
#include <grainflow/simulation.hpp>

#include "common.hpp"

namespace gf = grainflow;
namespace fs = std::filesystem;
using bench::Clock;
using bench::num;
using bench::seconds_since;
using Law = gf::contact::HertzHistory;
using Lateral = gf::boundary::LateralOrifice;
using gf::observe::CoarseGrain;

namespace {

/// CPU time of this thread [s]: the machine is shared (2 cores, other jobs),
/// so on one thread the figures are CPU time, which a busy neighbour inflates
/// far less than wall time; both are printed for the frames. On more threads
/// (--threads N > 1) the main thread's CPU time misses the others' work: the
/// figures are wall time then.
bool wall_clock_figures = false;
double cpu_seconds() {
    if (wall_clock_figures)
        return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Options {
    std::string shape = "all";
    int frames = 21, rounds = 5;
    std::int64_t steps = 2000;
    std::size_t n = 15000;
    fs::path cache = "build/bench-cache";
    double threshold = 1e-4;
    double discharge = 0;
    double dt = 1e-4;
    std::uint64_t seed = 1;
    int threads = 1;
    std::int64_t every = 100;  ///< steps between the busy observer's frames
};

struct Stat {
    double median = 0, min = 0, max = 0;
};
Stat stat_of(std::vector<double> v) {
    Stat s;
    if (v.empty()) return s;
    std::sort(v.begin(), v.end());
    const std::size_t m = v.size() / 2;
    s.median = v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
    s.min = v.front();
    s.max = v.back();
    return s;
}

gf::SimulationDef sim_def(const Options& o) {
    gf::SimulationDef def;
    def.dt = o.dt;
    def.seed = o.seed;
    return def;
}

/// The settled bed's checkpoint (bench_step's name for the same bed), made if
/// missing, and the wall height of its scene.
template <class Shape>
std::pair<std::string, double> settled_bed(double x_db, const Options& o) {
    using Sim = gf::Simulation<Shape, Law, Lateral>;
    const Shape shape{};
    gf::fill::FillDef fd;
    fd.count = o.n;
    fd.dumbbell_fraction = x_db;
    fd.seed = o.seed;
    fd.method = gf::fill::Method::lattice;
    const auto bed = bench::lateral_lattice_bed<Shape>(o.n, x_db, o.seed, fd.gap, o.dt, o.threshold);
    fd.region = {-bed.half_width, bed.half_width, 0.0, bed.fill_height};
    const std::string path = (o.cache / (bed.tag + ".ckpt")).string();
    if (fs::exists(path)) return {path, bed.wall_height};
    std::printf("  filling and settling %zu bodies (shape::%s, X_db = %g) to KE/body %g M g d ...\n", o.n,
                std::string(Shape::name).c_str(), x_db, o.threshold);
    std::fflush(stdout);
    const auto t0 = Clock::now();
    Lateral::Def ld;
    ld.wall_height = bed.wall_height;
    Sim sim(sim_def(o), shape, Law{}, Lateral(ld), gf::fill::place(shape, fd));
    for (;;) {
        try {
            sim.run_until_settled(o.threshold, 5.0, 1000, sim.time() < 1 ? 1.0 : 0.0);
            break;
        } catch (const gf::numerical_error&) {
            throw;
        } catch (const gf::error&) {
            std::printf("    t = %.0f, KE/body %.3e (%.0f s)\n", sim.time(), sim.kinetic_energy_per_body(),
                        seconds_since(t0));
            std::fflush(stdout);
            if (sim.time() > 400) throw;
        }
    }
    fs::create_directories(o.cache);
    sim.save(path);
    std::printf("  settled in %.0f s (t = %.1f), saved to %s\n", seconds_since(t0), sim.time(), path.c_str());
    return {path, bed.wall_height};
}

template <class Shape>
void run_case(const char* id, double x_db, const Options& o) {
    std::printf("\n== %s: %zu bodies, shape::%s, X_db = %g\n", id, o.n, std::string(Shape::name).c_str(), x_db);
    const auto [path, wall_height] = settled_bed<Shape>(x_db, o);
    using Bare = gf::Simulation<Shape, Law, Lateral>;
    using WithCg = gf::Simulation<Shape, Law, Lateral, CoarseGrain>;
    const Shape shape{};
    Lateral::Def ld;
    ld.wall_height = wall_height;  // part of the checkpoint's scene
    std::vector<gf::BodyInit> one(1);
    one[0].y = 10;
    gf::observe::CoarseGrainDef every_def = gf::observe::CoarseGrainDef::lateral_study();
    every_def.sample_every = o.every;
    gf::observe::CoarseGrainDef never_def = every_def;
    never_def.sample_every = std::int64_t{1} << 62;
    auto bare = std::make_unique<Bare>(sim_def(o), shape, Law{}, Lateral(ld), one);
    auto idle = std::make_unique<WithCg>(sim_def(o), shape, Law{}, Lateral(ld), one, CoarseGrain(never_def));
    auto busy = std::make_unique<WithCg>(sim_def(o), shape, Law{}, Lateral(ld), one, CoarseGrain(every_def));
    bare->load(path);
    idle->load(path);
    busy->load(path);
    bare->run(1);  // the contact records need a force evaluation after load()
    idle->run(1);
    busy->run(1);
    if (o.discharge > 0) {
        std::printf("  opening the orifice and running %g time units of discharge (x3 copies)\n", o.discharge);
        std::fflush(stdout);
        const auto steps = static_cast<std::int64_t>(o.discharge / o.dt);
        bare->open_orifices();
        bare->run(steps);
        idle->open_orifices();
        idle->run(steps);
        busy->open_orifices();
        busy->run(steps);
    }
    const auto [np, nw] = bare->contact_counts();
    std::size_t in_grid = 0;
    const gf::CircleView cv = bare->circles();
    for (std::size_t k = 0; k < cv.n; ++k)
        in_grid += (cv.x[k] > -38.5 - 4.242 && cv.x[k] < 48.5 + 4.242 && cv.y[k] > 1.5 - 4.242 &&
                    cv.y[k] < 148.5 + 4.242)
                       ? 1
                       : 0;
    std::printf("  %zu circles (%zu within the kernel's reach of the grid), %zu touching pairs, %zu wall contacts\n",
                cv.n, in_grid, np, nw);

    // 1. one frame (of the state after one more step of `bare` that stores the
    // per-contact forces: a step stores them only when an observer samples
    // after it, or with keep_contact_records(true); switched off again for
    // the step timings)
    bare->keep_contact_records(true);
    bare->run(1);
    for (bool stress : {true, false}) {
        gf::observe::CoarseGrainDef d = gf::observe::CoarseGrainDef::lateral_study();
        d.contact_stress = stress;
        CoarseGrain c(d);
        c.sample(*bare);  // warm the scratch buffers
        std::vector<double> ms, wall;
        for (int k = 0; k < o.frames; ++k) {
            const auto t0 = Clock::now();
            const double c0 = cpu_seconds();
            c.sample(*bare);
            ms.push_back(1e3 * (cpu_seconds() - c0));
            wall.push_back(1e3 * seconds_since(t0));
        }
        const Stat s = stat_of(ms), sw = stat_of(wall);
        std::printf("  one frame, grid %d x %d%s: %.2f ms CPU median [%.2f, %.2f] over %d frames (wall %.2f [%.2f, %.2f])\n",
                    c.grid().nx, c.grid().ny, stress ? ", all fields" : ", no contact stress", s.median, s.min, s.max,
                    o.frames, sw.median, sw.min, sw.max);
    }

    bare->keep_contact_records(false);

    // 2. steps: bare, idle observer, observer every 100 steps; in turn
    std::vector<double> t_bare, t_idle, t_busy;
    bare->run(100);
    idle->run(100);
    busy->run(100);
    for (int r = 0; r < o.rounds; ++r) {
        auto time = [&](auto& sim, std::vector<double>& out) {
            const double c0 = cpu_seconds();
            sim->run(o.steps);
            out.push_back(1e9 * (cpu_seconds() - c0) / (static_cast<double>(o.steps) * static_cast<double>(o.n)));
        };
        time(bare, t_bare);
        time(idle, t_idle);
        time(busy, t_busy);
    }
    const Stat b = stat_of(t_bare), i = stat_of(t_idle), s = stat_of(t_busy);
    std::printf("  %d rounds x %lld steps, CPU ns per body-step, median [min, max]:\n", o.rounds,
                static_cast<long long>(o.steps));
    std::printf("    no observer                    %.2f [%.2f, %.2f]\n", b.median, b.min, b.max);
    std::printf("    CoarseGrain, never sampling    %.2f [%.2f, %.2f]  (%+.1f %%)\n", i.median, i.min, i.max,
                100 * (i.median / b.median - 1));
    std::printf("    CoarseGrain, every %lld steps   %.2f [%.2f, %.2f]  (%+.1f %%)\n", static_cast<long long>(o.every),
                s.median, s.min, s.max, 100 * (s.median / b.median - 1));
    const double step_per_unit = b.median * 1e-9 * static_cast<double>(o.n) / o.dt;       // s per time unit
    const double cg_per_unit = (s.median - b.median) * 1e-9 * static_cast<double>(o.n) / o.dt;
    const double frames_per_unit = 1.0 / (o.dt * static_cast<double>(o.every));
    std::printf("  per simulated time unit: the step %.2f s, the coarse-graining (%g frames) %.3f s = %.1f %% of "
                "the step (%.2f ms per frame); frames taken %zu\n",
                step_per_unit, frames_per_unit, cg_per_unit, 100 * cg_per_unit / step_per_unit,
                1e3 * cg_per_unit / frames_per_unit,
                busy->template observer<CoarseGrain>().frames());
    std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) try {
    const Options defaults;
    bench::Args args(
        argc, argv,
        {{"shape", defaults.shape},
         {"frames", std::to_string(defaults.frames)},
         {"rounds", std::to_string(defaults.rounds)},
         {"steps", std::to_string(defaults.steps)},
         {"n", std::to_string(defaults.n)},
         {"cache", defaults.cache.string()},
         {"threshold", num(defaults.threshold)},
         {"discharge", num(defaults.discharge)},
         {"threads", std::to_string(defaults.threads)},
         {"every", std::to_string(defaults.every)}},
        {},
        "bench_observers: the cost of observe::CoarseGrain against the step's (the comment at the top of\n"
        "benchmarks/bench_observers.cpp). --shape disc|mix|all; --threads N: threads of the step and the\n"
        "coarse-graining (N > 1: wall-clock figures); --every E: steps between the busy observer's frames.");
    Options o;
    o.shape = args.str("shape");
    o.frames = static_cast<int>(args.count("frames", 1e6));
    o.rounds = static_cast<int>(args.count("rounds", 1e6));
    o.steps = static_cast<std::int64_t>(args.count("steps", 1e12));
    o.n = args.count("n", 1e8);
    o.cache = args.str("cache");
    o.threshold = args.positive("threshold");
    o.discharge = args.num("discharge");
    o.threads = static_cast<int>(args.count("threads", 1024));
    o.every = static_cast<std::int64_t>(args.count("every", 1e12));
    gf::require(o.shape == "disc" || o.shape == "mix" || o.shape == "all", "--shape must be disc, mix or all, got '",
                o.shape, "'");
    gf::set_threads(o.threads);
    wall_clock_figures = o.threads > 1;
    std::printf("threads %d (%s figures)\n", gf::threads(), wall_clock_figures ? "wall-clock" : "CPU-time");
    if (o.shape != "mix") run_case<gf::shape::Disc>("bed-disc-0", 0.0, o);
    if (o.shape != "disc") run_case<gf::shape::Mixture>("bed-mix-0.5", 0.5, o);
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "bench_observers: %s\n", e.what());
    return 1;
}
