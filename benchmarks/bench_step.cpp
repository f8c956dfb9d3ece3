// bench_step: body-steps per second of Simulation::step on the study's scenes.
//
//   bench_step [--case LIST] [--repeats R] [--steps S] [--warmup T] [--quick]
//              [--cache DIR] [--json FILE] [--refill] [--threshold E] [--list]
//              [--export-lammps DIR [--lammps-check K]] [--threads N] [--equal-cuts]
//              [--no-fallback]
//
// Cases (--case takes a comma-separated list of ids or groups; default: all):
//   bed      settled beds of N = 15000 in the lateral silo (LateralOrifice's
//            default Def: walls x = +-50, orifice closed):
//              bed-disc-0   shape::Disc,    X_db = 0
//              bed-mix-0    shape::Mixture, X_db = 0   (the Mixture path's own cost)
//              bed-mix-0.5  shape::Mixture, X_db = 0.5
//              bed-mix-1    shape::Mixture, X_db = 1
//   poly     settled beds from the random fill (area fraction 0.45), lateral silo closed:
//              bed-disc-random  shape::Disc, equal discs (the uniform kernel)
//              bed-poly-0.1     shape::Disc, diameters uniform in 1 +- 0.1 (the general kernel)
//   lateral  steady lateral discharge, N = 15000, W = 25, after a warm-up of T
//            time units from the opening:
//              lateral-disc-0  shape::Disc,    X_db = 0
//              lateral-mix-0.5 shape::Mixture, X_db = 0.5
//   two      two base orifices, BaseOrifices::two_orifices(20, 10), N = 33750:
//              two-mix-0.5     shape::Mixture, X_db = 0.5
// --quick divides every N by 5 (a fast check of the program, not a benchmark).
//
// Each case times R repeats of S steps (after S/10 untimed steps), continuing
// one run, and prints body-steps per second (median, min, max over the repeats),
// the cost per body-step and per circle-step, and for the discharges the
// wall-clock seconds per unit of simulated time (1/dt steps).
//
// Beds: fill::place on the lattice (Method::lattice) into the region of
// fill::lattice_height (gap 0.05),
// the side walls at least 10 above the fill (the Def's wall height when that is
// enough), then Simulation::run_until_settled to a kinetic energy per body
// below `threshold` M g d (default 1e-4, M the mean body mass: a benchmark bed,
// not a production one) with the production dt. Each settled bed, and each
// warmed-up discharge, is saved with Simulation::save into the cache directory
// (default build/bench-cache, never committed) and loaded from there by later
// runs. A checkpoint holds the state only: it is loaded into a simulation built
// with the same shape, law, boundary (the file names say which) and dt, and
// load() replaces the whole state.
//
// --export-lammps DIR (the same-scene comparison with LAMMPS, benchmarks/lammps):
// every selected bed-disc-* case writes its bed, as loaded or settled, to
// DIR/<case>.data, a LAMMPS data file (atom_style sphere, 2D); --lammps-check K
// then also runs K steps from the state that file holds (what LAMMPS runs from
// after read_data: no contact history) and prints the kinetic energy and mean
// height. After the timed steps every case prints its kinetic energy and mean height.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/lammps.hpp>
#include <grainflow/parallel.hpp>
#include <grainflow/simulation.hpp>

#include "common.hpp"

namespace gf = grainflow;
namespace fs = std::filesystem;
using json = nlohmann::json;
using bench::Clock;
using bench::seconds_since;
using bench::num;
using Law = gf::contact::HertzHistory;
using Lateral = gf::boundary::LateralOrifice;
using TwoOrifices = gf::boundary::BaseOrifices;

namespace {

// ---- options -----------------------------------------------------------------------

struct Options {
    std::vector<std::string> cases;
    int repeats = 5;
    std::int64_t steps = 1000;
    double warmup = 5.0;  ///< time units of discharge before timing [sqrt(d/g)]
    fs::path cache = "build/bench-cache";
    std::string json_path;
    bool quick = false;
    bool refill = false;
    double threshold = 1e-4;    ///< settling: kinetic energy per body [M g d]
    double max_settle = 400.0;  ///< settling gives up after this much simulated time
    double dt = 1e-4;
    double skin = 0.3;  ///< Verlet skin of the timed runs (a performance knob: the beds are shared)
    std::uint64_t seed = 1;
    int threads = 0;                ///< --threads: 0 = what OpenMP gives (OMP_NUM_THREADS or the cores)
    bool fallback = true;           ///< --no-fallback: the step keeps its threads (Simulation::set_thread_fallback)
    fs::path export_dir;            ///< --export-lammps: LAMMPS data files of the bed-disc cases
    std::int64_t lammps_check = 0;  ///< --lammps-check: steps of the check run (0: none)
    bool export_warm = false;       ///< --export-warm: discharge cases exported after the warm-up
    bool overlaps = false;          ///< --overlaps: the deepest overlaps by height, settled and after the steps
};

void usage(std::FILE* f) {
    std::fprintf(f,
                 "usage: bench_step [options]\n"
                 "  --case LIST      comma-separated case ids or groups (bed, poly, lateral, two, all); default all\n"
                 "  --list           list the cases and exit\n"
                 "  --repeats R      timed repeats per case (default 5; --quick: 3)\n"
                 "  --steps S        steps per repeat (default 1000; --quick: 300)\n"
                 "  --warmup T       time units of discharge before timing (default 5; --quick: 1)\n"
                 "  --quick          every N divided by 5: a fast check, not a benchmark\n"
                 "  --cache DIR      checkpoint cache (default build/bench-cache)\n"
                 "  --refill         ignore cached checkpoints, fill and settle again (and overwrite them)\n"
                 "  --threshold E    settling threshold, kinetic energy per body in M g d (default 1e-4)\n"
                 "  --skin S         Verlet skin (default 0.3); the cached beds are used whatever the skin\n"
                 "  --max-settle T   give up settling after T time units (default 400)\n"
                 "  --seed K         fill seed (default 1)\n"
                 "  --threads N      threads of the step (default: what OpenMP gives, OMP_NUM_THREADS or the cores)\n"
                 "  --equal-cuts     the step's thread ranges equal, not by the threads' measured speeds\n"
                 "  --no-fallback    the step keeps its threads where they are slower than one (a busy machine;\n"
                 "                   docs/performance.md, \"Threads on a shared machine\")\n"
                 "  --json FILE      also write the results as JSON\n"

                 "  --export-lammps DIR  bed-disc-* cases: write the bed as DIR/<case>.data (LAMMPS data file);\n"
                 "                       discharge cases: the settled closed bed as DIR/<case>.data (one atom a\n"
                 "                       circle, molecules) and the open silo's walls as DIR/<case>.scene\n"
                 "  --overlaps       the deepest overlaps of the bed by height and at the base, against Hertz's\n"
                 "                   for the weight (settled, and after the timed steps)\n"
                 "  --export-warm        with --export-lammps: discharge cases exported after the warm-up (flowing;\n"
                 "                       the scene file then holds grainflow's reinsertion band)\n"
                 "  --lammps-check K     with --export-lammps: K steps from the state of that file (no contact\n"
                 "                       history); print its kinetic energy and mean height (benchmarks/lammps)\n");
}

// ---- silos ---------------------------------------------------------------------------

template <class B>
struct Silo;

template <>
struct Silo<Lateral> {
    static constexpr const char* name = "lateral";
    static Lateral::Def def(double wall_height) {
        Lateral::Def d;  // the study's: walls x = +-50, W = 25 from y = 3.5, right wall
        d.wall_height = wall_height;
        return d;
    }
    static double half_width() { return Lateral::Def{}.half_width; }
    static double default_wall_height() { return Lateral::Def{}.wall_height; }
    /// What the closed geometry depends on (the bed's checkpoint name).
    static std::string closed_tag(double wall_height) {
        return "lateral_hw" + num(half_width()) + "_wh" + num(wall_height);
    }
    /// What the open geometry adds (the warmed-up discharge's checkpoint name).
    static std::string open_tag() {
        const Lateral::Def d;
        return "W" + num(d.width) + "_b" + num(d.bottom) + (d.right_wall ? "_right" : "_left");
    }
    static std::string describe() {
        const Lateral::Def d;
        return "lateral orifice W = " + num(d.width) + " from y = " + num(d.bottom) + ", walls x = +-" +
               num(d.half_width);
    }
};

template <>
struct Silo<TwoOrifices> {
    static constexpr const char* name = "two";
    static constexpr double W = 20, L = 10;
    static TwoOrifices::Def def(double wall_height) {
        return TwoOrifices::two_orifices(W, L, half_width(), wall_height);
    }
    static double half_width() { return TwoOrifices::two_orifices(W, L).half_width; }
    static double default_wall_height() { return TwoOrifices::two_orifices(W, L).wall_height; }
    static std::string closed_tag(double wall_height) {
        return "base_hw" + num(half_width()) + "_wh" + num(wall_height);
    }
    static std::string open_tag() { return "W" + num(W) + "_L" + num(L); }
    static std::string describe() {
        return "two base orifices W = " + num(W) + ", L = " + num(L) + ", walls x = +-" + num(half_width());
    }
};

// ---- settled beds ----------------------------------------------------------------------

struct FillInfo {
    bool from_cache = false;
    std::string checkpoint;
    double fill_height = 0, wall_height = 0;
    double fill_seconds = 0;  ///< place + settle + save, wall clock (of the run that filled)
    std::int64_t settle_steps = 0;
    double ke_per_body = 0;  ///< at the end of settling [M g d]
    double threshold = 0;
    gf::fill::BedStats bed{};  ///< of the bed as loaded or settled

    json to_json() const {
        return {{"from_cache", from_cache},          {"checkpoint", checkpoint},
                {"fill_height", fill_height},        {"wall_height", wall_height},
                {"fill_seconds", fill_seconds},      {"settle_steps", settle_steps},
                {"ke_per_body", ke_per_body},        {"threshold", threshold},
                {"bed_height", bed.height},          {"bulk_height", bed.bulk_height},
                {"area_fraction", bed.area_fraction}};
    }
};

void print_bed(const FillInfo& f) {
    std::printf("  bed: height %.2f, bulk height %.2f, area fraction %.4f (fill height %.2f, walls %.0f high)\n",
                f.bed.height, f.bed.bulk_height, f.bed.area_fraction, f.fill_height, f.wall_height);
    if (f.fill_seconds > 0)
        std::printf("  fill: %.1f s wall clock, %lld steps to KE/body %.2e M g d (threshold %.0e)%s\n", f.fill_seconds,
                    static_cast<long long>(f.settle_steps), f.ke_per_body, f.threshold,
                    f.from_cache ? " [when it was filled]" : "");
}

/// A simulation of the bed's kind with one placeholder body (load() replaces it).
template <class Sim, class Shape, class Boundary>
std::unique_ptr<Sim> placeholder(const gf::SimulationDef& def, const Shape& shape, double wall_height) {
    std::vector<gf::BodyInit> one(1);
    one[0].y = 10;
    return std::make_unique<Sim>(def, shape, Law{}, Boundary(Silo<Boundary>::def(wall_height)), one);
}

template <class Sim>
bool try_load(Sim& sim, const std::string& path) {
    if (!fs::exists(path)) return false;
    try {
        sim.load(path);
        return true;
    } catch (const std::exception& e) {
        std::printf("  cached checkpoint %s cannot be used (%s): making it again\n", path.c_str(), e.what());
        return false;
    }
}

/// Runs until settled, with a progress line every `chunk` time units.
template <class Sim>
void settle(Sim& sim, const Options& o, Clock::time_point t0) {
    const double chunk = 5.0;
    bool first = true;
    for (;;) {
        try {
            // min_time 1: a bed released at rest has no kinetic energy yet
            sim.run_until_settled(o.threshold, chunk, 1000, first ? 1.0 : 0.0);
            return;
        } catch (const gf::numerical_error&) {
            throw;
        } catch (const gf::error&) {  // not settled within this chunk
            if (sim.time() >= o.max_settle)
                throw gf::error("bed did not settle within " + num(o.max_settle) + " time units (KE/body " +
                                num(sim.kinetic_energy_per_body()) + " M g d)");
            std::printf("    t = %6.1f  KE/body %.3e M g d  (%.0f s)\n", sim.time(), sim.kinetic_energy_per_body(),
                        seconds_since(t0));
            std::fflush(stdout);
        }
        first = false;
    }
}

/// The settled bed of N bodies at X_db in the closed silo: from the cache, or
/// filled, settled and cached.
template <class Shape, class Boundary>
std::unique_ptr<gf::Simulation<Shape, Law, Boundary>> settled_bed(std::size_t n, double x_db, const Options& o,
                                                                  FillInfo& info, double random_spread = -1) {
    using Sim = gf::Simulation<Shape, Law, Boundary>;
    using S = Silo<Boundary>;
    const Shape shape{};
    gf::fill::FillDef fd;
    fd.count = n;
    fd.dumbbell_fraction = x_db;
    fd.seed = o.seed;
    fd.method = gf::fill::Method::lattice;  // the benchmark's beds: compact, quick to settle, cached
    const double hw = S::half_width();
    info.fill_height = gf::fill::lattice_height(shape, 2 * hw, n, x_db, fd.gap);
    std::string fill_tag = "_gap" + num(fd.gap);
    if (random_spread >= 0) {  // a random fill at area fraction 0.45, sizes uniform in 1 +- spread
        fd.method = gf::fill::Method::random;
        if (random_spread > 0) fd.sizes = {.kind = gf::fill::SizeDistribution::Kind::uniform, .spread = random_spread};
        info.fill_height = gf::fill::region_height(shape, 2 * hw, n, x_db, 0.45, fd.sizes);
        fill_tag = "_random0.45_spread" + num(random_spread);
    }
    info.wall_height = std::max(S::default_wall_height(), std::ceil(info.fill_height) + 10.0);
    info.threshold = o.threshold;
    fd.region = {-hw, hw, 0.0, info.fill_height};
    gf::SimulationDef def;
    def.dt = o.dt;
    def.seed = o.seed;
    def.skin = o.skin;

    const std::string tag = S::closed_tag(info.wall_height) + "_" + std::string(Shape::name) + "_N" +
                            std::to_string(n) + "_x" + num(x_db) + "_seed" + std::to_string(o.seed) + fill_tag +
                            "_dt" + num(o.dt) + "_ke" + num(o.threshold);
    info.checkpoint = (o.cache / (tag + ".ckpt")).string();
    const std::string meta = (o.cache / (tag + ".json")).string();

    if (!o.refill) {
        auto sim = placeholder<Sim, Shape, Boundary>(def, shape, info.wall_height);
        if (try_load(*sim, info.checkpoint)) {
            info.from_cache = true;
            std::ifstream is(meta);
            if (is) {
                try {
                    const json j = json::parse(is);
                    info.fill_seconds = j.value("fill_seconds", 0.0);
                    info.settle_steps = j.value("settle_steps", std::int64_t{0});
                    info.ke_per_body = j.value("ke_per_body", 0.0);
                } catch (const std::exception&) {
                }
            }
            std::printf("  bed loaded from %s\n", info.checkpoint.c_str());
            info.bed = gf::fill::bed_stats(*sim);
            return sim;
        }
    }

    std::printf("  filling: %zu bodies (X_db = %g, shape::%s) in [%g, %g] x [0, %.2f], walls %.0f high\n", n, x_db,
                std::string(Shape::name).c_str(), -hw, hw, info.fill_height, info.wall_height);
    std::fflush(stdout);
    const auto t0 = Clock::now();
    auto sim = std::make_unique<Sim>(def, shape, Law{}, Boundary(S::def(info.wall_height)), gf::fill::place(shape, fd));
    const std::int64_t s0 = sim->step_count();
    settle(*sim, o, t0);
    info.settle_steps = sim->step_count() - s0;
    info.ke_per_body = sim->kinetic_energy_per_body();
    fs::create_directories(o.cache);
    sim->save(info.checkpoint);
    info.fill_seconds = seconds_since(t0);
    info.bed = gf::fill::bed_stats(*sim);
    std::ofstream(meta) << info.to_json().dump(2) << '\n';
    std::printf("  settled and saved to %s\n", info.checkpoint.c_str());
    return sim;
}

// ---- timing ---------------------------------------------------------------------------

struct Stat {
    double median = 0, min = 0, max = 0;
    json to_json() const { return {{"median", median}, {"min", min}, {"max", max}}; }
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

/// Kinetic energy (translational, rotational) and mean centre height of the bodies.
struct Probe {
    double ke_trans = 0, ke_rot = 0, mean_y = 0;
    std::uint64_t state_hash = 0;  ///< Simulation::state_hash(): the same bits, whatever the threads
    json to_json() const {
        return {{"ke", ke_trans + ke_rot}, {"ke_trans", ke_trans}, {"ke_rot", ke_rot}, {"mean_y", mean_y},
                {"state_hash", state_hash}};
    }
};

template <class Sim>
Probe probe(const Sim& sim) {
    const gf::Bodies& b = sim.bodies();
    Probe p;
    for (std::size_t k = 0; k < b.size(); ++k) {
        p.ke_trans += 0.5 * b.mass[k] * (b.vx[k] * b.vx[k] + b.vy[k] * b.vy[k]);
        p.ke_rot += 0.5 * b.inertia[k] * b.omega[k] * b.omega[k];
        p.mean_y += b.y[k];
    }
    p.mean_y /= static_cast<double>(b.size());
    p.state_hash = sim.state_hash();
    return p;
}

void print_probe(const char* what, const Probe& p) {
    std::printf("  %s: KE %.17g (translational %.17g, rotational %.17g), mean y %.17g, state hash %016llx\n", what,
                p.ke_trans + p.ke_rot, p.ke_trans, p.ke_rot, p.mean_y, static_cast<unsigned long long>(p.state_hash));
}

struct Result {
    std::string id, group, shape, silo;
    bool discharge = false;
    std::size_t bodies = 0, circles = 0;
    double x_db = 0;
    std::size_t pairs_listed = 0, contacts = 0, wall_contacts = 0;
    int repeats = 0;
    std::int64_t steps = 0;
    std::vector<double> seconds;  ///< per repeat
    std::int64_t rebuilds = 0;    ///< during the timed repeats
    std::size_t discharged = 0;   ///< bodies that left during the timed repeats
    std::vector<std::size_t> discharged_per_repeat;  ///< the same, per repeat (flow-rate blocks)
    int threads = 1;
    std::vector<int> threads_per_repeat;  ///< the threads that ran the last step of each repeat (a fallback: 1)
    json thread_events = json::array();   ///< the step's fallbacks and retries (Simulation::thread_use)
    double warmup = 0;
    double dt = 0;
    FillInfo fill;
    Stat body_steps, ns_body_step, ns_circle_step, s_per_time_unit;
    Probe after;  ///< after the timed steps
    json lammps;  ///< --export-lammps: the data file and the check run
    json overlaps;  ///< --overlaps: settled, and after the timed steps

    void derive() {
        std::vector<double> bs, nb, nc, st;
        const double ns = static_cast<double>(steps);
        for (double t : seconds) {
            bs.push_back(static_cast<double>(bodies) * ns / t);
            nb.push_back(1e9 * t / (static_cast<double>(bodies) * ns));
            nc.push_back(1e9 * t / (static_cast<double>(circles) * ns));
            st.push_back(t / ns / dt);
        }
        body_steps = stat_of(bs);
        ns_body_step = stat_of(nb);
        ns_circle_step = stat_of(nc);
        s_per_time_unit = stat_of(st);
    }
    double timed_time() const { return static_cast<double>(steps) * static_cast<double>(repeats) * dt; }

    json to_json() const {
        json j = {{"id", id},
                  {"group", group},
                  {"shape", shape},
                  {"silo", silo},
                  {"discharge", discharge},
                  {"bodies", bodies},
                  {"circles", circles},
                  {"x_db", x_db},
                  {"pairs_listed", pairs_listed},
                  {"contacts", contacts},
                  {"wall_contacts", wall_contacts},
                  {"repeats", repeats},
                  {"steps_per_repeat", steps},
                  {"seconds", seconds},
                  {"body_steps_per_second", body_steps.to_json()},
                  {"ns_per_body_step", ns_body_step.to_json()},
                  {"ns_per_circle_step", ns_circle_step.to_json()},
                  {"rebuilds", rebuilds},
                  {"rebuilds_per_1000_steps",
                   1000.0 * static_cast<double>(rebuilds) / (static_cast<double>(steps) * repeats)},
                  {"threads", threads},
                  {"threads_per_repeat", threads_per_repeat},
                  {"thread_events", thread_events},
                  {"fill", fill.to_json()},
                  {"after_timed_steps", after.to_json()}};
        if (!lammps.is_null()) j["lammps"] = lammps;
        if (!overlaps.is_null()) j["overlaps"] = overlaps;
        if (discharge) {
            j["warmup_time_units"] = warmup;
            j["seconds_per_time_unit"] = s_per_time_unit.to_json();
            j["discharged"] = discharged;
            j["discharged_per_repeat"] = discharged_per_repeat;
            j["discharged_per_time_unit"] = static_cast<double>(discharged) / timed_time();
        }
        return j;
    }
};

template <class Sim>
void time_steps(Sim& sim, const Options& o, Result& r) {
    const auto [np, nw] = sim.contact_counts();
    r.contacts = np;
    r.wall_contacts = nw;
    r.pairs_listed = sim.pair_list().size();
    r.bodies = sim.size();
    r.circles = sim.circles().n;
    r.repeats = o.repeats;
    r.steps = o.steps;
    r.dt = sim.def().dt;
    gf::ThreadFallback fb;
    fb.enabled = o.fallback;
    sim.set_thread_fallback(fb);
    // untimed: a rebuild (the lists as this build of the library makes them,
    // not as the cached checkpoint holds them), then warm caches
    sim.request_rebuild();
    sim.run(std::max<std::int64_t>(1, o.steps / 10));
    const std::int64_t rb0 = sim.rebuild_count();
    const std::size_t d0 = sim.discharges().size();
    r.threads = gf::threads();
    for (int k = 0; k < o.repeats; ++k) {
        const std::size_t dk = sim.discharges().size();
        const auto t0 = Clock::now();
        sim.run(o.steps);
        r.seconds.push_back(seconds_since(t0));
        r.discharged_per_repeat.push_back(sim.discharges().size() - dk);
        r.threads_per_repeat.push_back(sim.thread_use().used);
    }
    r.rebuilds = sim.rebuild_count() - rb0;
    r.discharged = sim.discharges().size() - d0;
    r.after = probe(sim);
    r.derive();
    std::printf("  %zu bodies, %zu circles, %zu pairs listed, %zu touching, %zu wall contacts\n", r.bodies, r.circles,
                r.pairs_listed, r.contacts, r.wall_contacts);
    std::printf(
        "  %d x %lld steps: %.3g body-steps/s median [%.3g, %.3g], %.1f ns/body-step, %.1f ns/circle-step, "
        "%lld rebuilds\n",
        r.repeats, static_cast<long long>(r.steps), r.body_steps.median, r.body_steps.min, r.body_steps.max,
        r.ns_body_step.median, r.ns_circle_step.median, static_cast<long long>(r.rebuilds));
    if (r.discharge)
        std::printf("  %.2f s per time unit median [%.2f, %.2f]; %zu bodies left (%.1f per time unit)\n",
                    r.s_per_time_unit.median, r.s_per_time_unit.min, r.s_per_time_unit.max, r.discharged,
                    static_cast<double>(r.discharged) / r.timed_time());
    print_probe("after the timed steps", r.after);
    if (r.threads > 1) {  // the load balance's cuts (docs/architecture.md, "Threads")
        std::printf("  thread shares after the timed steps:");
        for (const double w : sim.thread_shares()) std::printf(" %.3f", w);
        std::printf("\n");
        // the fallback (docs/performance.md, "Threads on a shared machine")
        const gf::ThreadUse& u = sim.thread_use();
        std::printf("  threads: %d asked, %d ran the last step of each repeat:", u.requested, u.used);
        for (const int t : r.threads_per_repeat) std::printf(" %d", t);
        std::printf("; %lld threaded steps; last watch ratio %.3g%s\n", static_cast<long long>(u.threaded_steps),
                    u.ratio, o.fallback ? "" : " (--no-fallback)");
        for (const auto& e : u.events) {
            std::printf("    step %lld: %d -> %d threads", static_cast<long long>(e.step), e.from, e.to);
            if (e.to < e.from) std::printf(" (ratio %.3g; retry after %g s)", e.ratio, e.retry_after);
            std::printf("\n");
            r.thread_events.push_back(
                {{"step", e.step}, {"from", e.from}, {"to", e.to}, {"ratio", e.ratio}, {"retry_after", e.retry_after}});
        }
    }
    {  // how the pair scatter splits on 2 threads (docs/architecture.md, "Threads")
        const auto& pl = sim.pair_list();
        gf::neighbor::ScatterPlan plan;
        const std::size_t nl = pl.size();
        plan.build(2, sim.circles().n, nl, pl.a.data(), pl.b.data());
        const std::size_t deferred = plan.deferred_sides();
        std::printf("  scatter on 2 threads: %zu of %zu pair sides deferred (%.2f %%)\n", deferred, 2 * nl,
                    nl > 0 ? 100.0 * static_cast<double>(deferred) / static_cast<double>(2 * nl) : 0.0);
    }
    std::fflush(stdout);
}

// ---- LAMMPS export (benchmarks/lammps) ---------------------------------------------------

/// --export-lammps: the data file and, with --lammps-check K, K steps of a new
/// simulation built from what the file holds (positions, velocities, spins), so
/// with no contact history: the state LAMMPS runs from after read_data. Neither
/// LAMMPS' setup nor this constructor advances the histories in its first forces.
template <class Sim>
json export_lammps(const Sim& sim, const std::string& id, const Options& o) {
    fs::create_directories(o.export_dir);
    const std::string path = (o.export_dir / (id + ".data")).string();
    gf::io::LammpsDataDef dd;  // the box: the silo's walls and the bed's top with a margin
    const double hw = sim.boundary().def().half_width;
    dd.title = "LAMMPS data file from grainflow bench_step: " + id + ", " + std::to_string(sim.size()) +
               " discs at t = " + num(sim.time()) + "; walls x = " + num(-hw) + " and " + num(hw) +
               ", base y = 0 (benchmarks/lammps/bed.in)";
    gf::io::write_lammps_data(sim, path, dd);
    std::printf("  LAMMPS data file written to %s\n", path.c_str());
    json j = {{"data", path}};
    if (o.lammps_check > 0) {
        const std::vector<gf::BodyInit> init = gf::io::lammps_state(sim);  // what the file holds
        Sim fresh(sim.def(), sim.shape(), sim.law(), sim.boundary(), init);
        const auto t0 = Clock::now();
        fresh.run(o.lammps_check);
        const Probe p = probe(fresh);
        char what[96];
        std::snprintf(what, sizeof what, "LAMMPS check, %lld steps from the exported state",
                      static_cast<long long>(o.lammps_check));
        print_probe(what, p);
        std::printf("  (%.1f s)\n", seconds_since(t0));
        j["check"] = p.to_json();
        j["check"]["steps"] = o.lammps_check;
    }
    return j;
}

/// --export-lammps for the discharge cases (benchmarks/lammps/discharge.sh): the
/// settled, still closed bed as DIR/<case>.data, one atom per circle (atom_style
/// sphere, z = 0; type 1 discs, type 2 circles of multi-circle bodies; a
/// "Molecules" section for `fix property/atom mol`: 0 for a disc, body id + 1
/// for the circles of a rigid body), and DIR/<case>.scene, the LAMMPS commands
/// for the walls of the *open* silo (benchmarks/lammps/discharge.in includes it):
/// a wall segment along a whole side or the whole base is a `fix wall/gran` plane;
/// the others (the pieces of a wall with an orifice) are blocks `thickness` thick
/// on the outer side of their segment, a `fix wall/gran/region` each.
/// Circle velocities are the body's v + omega x offset, circle spins the body's.
template <class Sim>
json export_lammps_scene(const Sim& sim, const std::string& id, const Options& o, double thickness = 0.01) {
    fs::create_directories(o.export_dir);
    const std::string data = (o.export_dir / (id + ".data")).string();
    const std::string scene = (o.export_dir / (id + ".scene")).string();
    // one atom a circle, with molecules; room for bodies that left (reinsert.py
    // moves them every K steps, not at once); the top is shrink-wrapped in
    // discharge.in (boundary f fm p): the band is above the bed
    gf::io::LammpsDataDef dd;
    dd.title = "LAMMPS data file from grainflow bench_step: " + id + ", " + std::to_string(sim.size()) +
               " bodies at t = " + num(sim.time());
    dd.side_margin = dd.bottom_margin = 5.0;
    dd.top_room = 20.0;
    dd.molecules = true;
    const gf::io::LammpsExport ex = gf::io::write_lammps_data(sim, data, dd);
    gf::io::write_lammps_walls(
        sim, scene, id + ": the walls of the open silo, from grainflow's segments (bench_step --export-lammps)",
        thickness);
    std::printf("  LAMMPS data file %s (%zu atoms), walls %s\n", data.c_str(), ex.atoms, scene.c_str());
    return {{"data", data}, {"scene", scene}, {"atoms", ex.atoms}, {"rigid_bodies", ex.rigid_bodies}};
}

// ---- --overlaps --------------------------------------------------------------------------

/// The deepest overlaps of the listed contacts (pairs and walls, as fractions
/// of the smaller radius) in bands of 50 d of height, and at the base: the
/// contacts with the horizontal wall segments at the container's bottom, their
/// mean and deepest overlap against Hertz's static overlap for the mean force
/// they would carry if the base held the whole weight, (F / (k_n sqrt(r)))^(2/3)
/// (an upper bound for the mean: the side walls carry part of it, Janssen).
/// Issue 17's deep bed: where the overlaps of a 400 d deep silo are largest.
template <class Sim>
json overlap_report(const Sim& sim, const char* when) {
    const gf::CircleView c = sim.circles();
    const auto& P = sim.pair_list();
    const auto& W = sim.wall_list();
    const auto& segs = sim.boundary().segments();
    const auto box = sim.boundary().container();
    double top = 0;
    for (std::size_t i = 0; i < c.n; ++i) top = std::max(top, c.y[i] + c.radius[i]);
    const double band = 50;
    const auto nb = static_cast<std::size_t>(std::max(1.0, std::ceil((top - box.y_min) / band)));
    std::vector<double> pair_max(nb, 0.0), wall_max(nb, 0.0);
    auto band_of = [&](double y) {
        return std::min(nb - 1, static_cast<std::size_t>(std::max(0.0, (y - box.y_min) / band)));
    };
    for (std::size_t k = 0; k < P.size(); ++k) {
        const auto i = static_cast<std::size_t>(P.a[k]), j = static_cast<std::size_t>(P.b[k]);
        const double d = c.radius[i] + c.radius[j] - std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]);
        if (d <= 0) continue;
        auto& m = pair_max[band_of(0.5 * (c.y[i] + c.y[j]))];
        m = std::max(m, d / std::min(c.radius[i], c.radius[j]));
    }
    std::size_t n_base = 0;
    double base_sum = 0, base_max = 0, base_r = 0;
    for (std::size_t k = 0; k < W.size(); ++k) {
        const auto i = static_cast<std::size_t>(W.a[k]);
        const auto& sg = segs[static_cast<std::size_t>(W.b[k])];
        const double d = c.radius[i] - std::sqrt(gf::geometry::distance2(sg, c.x[i], c.y[i]));
        if (d <= 0) continue;
        auto& m = wall_max[band_of(c.y[i])];
        m = std::max(m, d / c.radius[i]);
        if (sg.y0 == sg.y1 && std::fabs(sg.y0 - box.y_min) < 1e-9) {
            ++n_base;
            base_sum += d / c.radius[i];
            base_max = std::max(base_max, d / c.radius[i]);
            base_r += c.radius[i];
        }
    }
    double weight = 0;
    for (double m : sim.bodies().mass) weight += m;  // g = 1
    const double r_mean = n_base ? base_r / static_cast<double>(n_base) : 0.5;
    const double f_mean = n_base ? weight / static_cast<double>(n_base) : 0.0;
    const double hertz = std::pow(f_mean / (sim.law().params.k_n * std::sqrt(r_mean)), 2.0 / 3.0) / r_mean;
    std::printf("  overlaps (%s), bed top %.1f d; deepest per 50 d band, fraction of the smaller radius:\n", when, top);
    for (std::size_t b = 0; b < nb; ++b)
        std::printf("    y %5.0f..%5.0f  pairs %.4f  walls %.4f\n", box.y_min + band * static_cast<double>(b),
                    box.y_min + band * static_cast<double>(b + 1), pair_max[b], wall_max[b]);
    std::printf("    base: %zu contacts, mean %.4f, deepest %.4f; Hertz for the whole weight on them %.4f "
                "(mean force %.1f rho d^2 g)\n",
                n_base, n_base ? base_sum / static_cast<double>(n_base) : 0.0, base_max, hertz, f_mean);
    std::fflush(stdout);
    return {{"bed_top", top},
            {"band", band},
            {"pair_max", pair_max},
            {"wall_max", wall_max},
            {"base_contacts", n_base},
            {"base_mean", n_base ? base_sum / static_cast<double>(n_base) : 0.0},
            {"base_max", base_max},
            {"hertz_for_weight", hertz},
            {"weight", weight}};
}

// ---- cases -----------------------------------------------------------------------------

struct CaseSpec {
    std::string id, group;
    std::function<Result(const CaseSpec&, const Options&)> run;
    std::size_t n = 0;
    double x_db = 0;
    double random_spread = -1;  ///< >= 0: a random fill (of discs with sizes 1 +- spread) instead of the lattice
};

template <class Shape, class Boundary>
Result run_case(const CaseSpec& cs, const Options& o) {
    using Sim = gf::Simulation<Shape, Law, Boundary>;
    Result r;
    r.id = cs.id;
    r.group = cs.group;
    r.shape = Shape::name;
    r.silo = Silo<Boundary>::name;
    r.x_db = cs.x_db;
    r.discharge = cs.group != "bed" && cs.group != "poly";  // the random beds are closed beds too
    std::printf("\n[%s] shape::%s, N = %zu, X_db = %g, %s%s\n", cs.id.c_str(), r.shape.c_str(), cs.n, cs.x_db,
                Silo<Boundary>::describe().c_str(), r.discharge ? " (open)" : " (closed)");
    std::fflush(stdout);
    std::unique_ptr<Sim> sim = settled_bed<Shape, Boundary>(cs.n, cs.x_db, o, r.fill, cs.random_spread);
    print_bed(r.fill);
    if (o.overlaps) r.overlaps["settled"] = overlap_report(*sim, "settled, closed");
    if constexpr (Shape::one_circle_per_body) {
        if (!o.export_dir.empty() && cs.id.rfind("bed-disc-", 0) == 0) r.lammps = export_lammps(*sim, cs.id, o);
    }
    if (!o.export_dir.empty() && r.discharge && !o.export_warm) r.lammps = export_lammps_scene(*sim, cs.id, o);
    if (r.discharge) {
        r.warmup = o.warmup;
        const std::string path = r.fill.checkpoint.substr(0, r.fill.checkpoint.size() - 5) + "_open_" +
                                 Silo<Boundary>::open_tag() + "_warm" + num(o.warmup) + ".ckpt";
        auto warm = placeholder<Sim, Shape, Boundary>(sim->def(), sim->shape(), r.fill.wall_height);
        if (!o.refill && try_load(*warm, path)) {
            sim = std::move(warm);
            std::printf("  discharge warmed up for %g time units loaded from %s\n", o.warmup, path.c_str());
        } else {
            const auto t0 = Clock::now();
            sim->open_orifices();
            sim->run(std::llround(o.warmup / sim->def().dt));
            sim->save(path);
            std::printf("  opened, warmed up for %g time units in %.1f s (%zu bodies left), saved to %s\n", o.warmup,
                        seconds_since(t0), sim->discharges().size(), path.c_str());
        }
    }
    if (!o.export_dir.empty() && r.discharge && o.export_warm) r.lammps = export_lammps_scene(*sim, cs.id, o);
    time_steps(*sim, o, r);
    if (o.overlaps) r.overlaps["after_timed_steps"] = overlap_report(*sim, "after the timed steps");
    return r;
}

std::vector<CaseSpec> all_cases(bool quick) {
    const std::size_t n_lat = quick ? 3000 : 15000, n_two = quick ? 6750 : 33750;
    using gf::shape::Disc;
    using gf::shape::Mixture;
    return {
        {"bed-disc-0", "bed", run_case<Disc, Lateral>, n_lat, 0.0},
        {"bed-mix-0", "bed", run_case<Mixture, Lateral>, n_lat, 0.0},
        {"bed-mix-0.5", "bed", run_case<Mixture, Lateral>, n_lat, 0.5},
        {"bed-mix-1", "bed", run_case<Mixture, Lateral>, n_lat, 1.0},
        // random fills: equal discs, and polydisperse ones (10 % spread, the general kernel)
        {"bed-disc-random", "poly", run_case<Disc, Lateral>, n_lat, 0.0, 0.0},
        {"bed-poly-0.1", "poly", run_case<Disc, Lateral>, n_lat, 0.0, 0.1},
        {"lateral-disc-0", "lateral", run_case<Disc, Lateral>, n_lat, 0.0},
        {"lateral-mix-0.5", "lateral", run_case<Mixture, Lateral>, n_lat, 0.5},
        {"two-mix-0.5", "two", run_case<Mixture, TwoOrifices>, n_two, 0.5},
    };
}

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::string cur;
    for (char ch : s) {
        if (ch == ',') {
            if (!cur.empty()) out.push_back(cur);
            cur.clear();
        } else {
            cur += ch;
        }
    }
    if (!cur.empty()) out.push_back(cur);
    return out;
}

std::vector<CaseSpec> select(const std::vector<CaseSpec>& all, const std::vector<std::string>& names) {
    std::vector<bool> keep(all.size(), names.empty());
    for (const std::string& name : names) {
        bool found = false;
        for (std::size_t k = 0; k < all.size(); ++k)
            if (name == "all" || name == all[k].id || name == all[k].group) keep[k] = found = true;
        if (!found) {
            std::string known = "all, bed, lateral, two";
            for (const auto& c : all) known += ", " + c.id;
            throw std::invalid_argument("unknown case '" + name + "' (known: " + known + ")");
        }
    }
    std::vector<CaseSpec> out;
    for (std::size_t k = 0; k < all.size(); ++k)
        if (keep[k]) out.push_back(all[k]);
    return out;
}

std::string cpu_model() {
    std::ifstream is("/proc/cpuinfo");
    std::string line;
    while (std::getline(is, line))
        if (line.rfind("model name", 0) == 0) {
            const auto p = line.find(':');
            return p == std::string::npos ? line : line.substr(p + 2);
        }
    return "unknown";
}

void print_table(const std::vector<Result>& rs) {
    std::printf("\n%-16s %-8s %6s %5s %7s %7s %8s  %-31s %8s %8s %7s %9s\n", "case", "shape", "N", "X_db", "circles",
                "pairs", "contacts", "body-steps/s median [min, max]", "ns/body", "ns/circ", "rb/1k", "s/t.u.");
    for (const Result& r : rs) {
        char bs[64], st[32];
        std::snprintf(bs, sizeof bs, "%.3e [%.2e, %.2e]", r.body_steps.median, r.body_steps.min, r.body_steps.max);
        if (r.discharge)
            std::snprintf(st, sizeof st, "%.2f", r.s_per_time_unit.median);
        else
            std::snprintf(st, sizeof st, "-");
        std::printf("%-16s %-8s %6zu %5g %7zu %7zu %8zu  %-31s %8.1f %8.1f %7.2f %9s\n", r.id.c_str(), r.shape.c_str(),
                    r.bodies, r.x_db, r.circles, r.pairs_listed, r.contacts, bs, r.ns_body_step.median,
                    r.ns_circle_step.median,
                    1000.0 * static_cast<double>(r.rebuilds) / (static_cast<double>(r.steps) * r.repeats), st);
    }
    auto find = [&](const std::string& id) -> const Result* {
        for (const Result& r : rs)
            if (r.id == id) return &r;
        return nullptr;
    };
    const Result* disc = find("bed-disc-0");
    const Result* mix0 = find("bed-mix-0");
    if (disc && mix0)
        std::printf("Mixture path at X_db = 0: %.2fx the cost of shape::Disc per body-step (%+.0f%%)\n",
                    mix0->ns_body_step.median / disc->ns_body_step.median,
                    100.0 * (mix0->ns_body_step.median / disc->ns_body_step.median - 1.0));
    for (const char* id : {"bed-mix-0.5", "bed-mix-1"})
        if (const Result* m = find(id); m && mix0)
            std::printf("%s: %.2fx the Mixture X_db = 0 cost per body-step, %.2fx per circle-step\n", id,
                        m->ns_body_step.median / mix0->ns_body_step.median,
                        m->ns_circle_step.median / mix0->ns_circle_step.median);
}

}  // namespace

int main(int argc, char** argv) try {
    Options o;
    // the options, read by CLI11 (usage() above says each)
    bool list = false, equal_cuts = false, no_fallback = false, help = false;
    std::vector<std::string> case_args;  // each a comma-separated list; --case given twice: both
    std::string cache = o.cache.string(), export_dir;
    CLI::App cli{"bench_step", "bench_step"};
    cli.set_help_flag();
    cli.add_flag("-h,--help", help);
    cli.add_option("--case,--cases", case_args)->allow_extra_args(false);
    const CLI::Option* repeats = cli.add_option("--repeats", o.repeats);
    const CLI::Option* steps = cli.add_option("--steps", o.steps);
    const CLI::Option* warmup = cli.add_option("--warmup", o.warmup);
    cli.add_option("--cache", cache);
    cli.add_option("--json", o.json_path);
    cli.add_option("--threshold", o.threshold);
    cli.add_option("--skin", o.skin);
    cli.add_option("--max-settle", o.max_settle);
    cli.add_option("--seed", o.seed);
    cli.add_option("--export-lammps", export_dir);
    cli.add_option("--threads", o.threads)->check(CLI::Range(1, 1024));
    cli.add_option("--lammps-check", o.lammps_check);
    cli.add_flag("--equal-cuts", equal_cuts);
    cli.add_flag("--no-fallback", no_fallback);
    cli.add_flag("--export-warm", o.export_warm);
    cli.add_flag("--overlaps", o.overlaps);
    cli.add_flag("--quick", o.quick);
    cli.add_flag("--refill", o.refill);
    cli.add_flag("--list", list);
    try {
        cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        usage(stderr);
        throw std::invalid_argument(e.what());
    }
    if (help) {
        usage(stdout);
        return 0;
    }
    const bool steps_given = steps->count() > 0, repeats_given = repeats->count() > 0,
               warmup_given = warmup->count() > 0;
    if (equal_cuts) gf::detail::balance_threads = false;
    o.fallback = !no_fallback;
    o.cache = cache;
    o.export_dir = export_dir;
    std::string case_arg;
    for (const auto& c : case_args) case_arg += (case_arg.empty() ? "" : ",") + c;
    if (o.quick) {
        if (!steps_given) o.steps = 300;
        if (!repeats_given) o.repeats = 3;
        if (!warmup_given) o.warmup = 1.0;
    }
    if (o.repeats < 1) throw std::invalid_argument("--repeats must be >= 1");
    if (o.steps < 1) throw std::invalid_argument("--steps must be >= 1");
    if (!(o.warmup >= 0)) throw std::invalid_argument("--warmup must be >= 0");
    if (!(o.threshold > 0)) throw std::invalid_argument("--threshold must be > 0");
    if (!(o.skin > 0)) throw std::invalid_argument("--skin must be > 0");
    if (o.lammps_check < 0) throw std::invalid_argument("--lammps-check must be >= 0");
    if (o.lammps_check > 0 && o.export_dir.empty())
        throw std::invalid_argument("--lammps-check needs --export-lammps DIR");
    o.cases = split(case_arg);
    if (o.threads > 0) gf::set_threads(o.threads);

    const std::vector<CaseSpec> all = all_cases(o.quick);
    if (list) {
        for (const auto& c : all)
            std::printf("%-16s group %-8s N = %zu, X_db = %g\n", c.id.c_str(), c.group.c_str(), c.n, c.x_db);
        return 0;
    }
    const std::vector<CaseSpec> chosen = select(all, o.cases);

    std::printf("grainflow bench_step: %s, %s, %d thread%s\n", cpu_model().c_str(), __VERSION__, gf::threads(),
                gf::threads() == 1 ? "" : "s");
#ifndef NDEBUG
    std::printf("WARNING: assertions on (not a Release build): the figures are not representative\n");
#endif
    std::printf("dt = %g, %d repeats x %lld steps per case, discharge warm-up %g time units%s\n", o.dt, o.repeats,
                static_cast<long long>(o.steps), o.warmup, o.quick ? ", QUICK (N / 5)" : "");
    std::printf("beds settled to KE/body < %g M g d; checkpoint cache %s\n", o.threshold, o.cache.string().c_str());

    std::vector<Result> results;
    for (const CaseSpec& c : chosen) results.push_back(c.run(c, o));
    print_table(results);

    if (!o.json_path.empty()) {
        json j;
        j["program"] = "bench_step";
        j["cpu"] = cpu_model();
        j["compiler"] = __VERSION__;
        j["threads"] = gf::threads();
        j["options"] = {{"repeats", o.repeats}, {"steps", o.steps},         {"warmup", o.warmup},
                        {"quick", o.quick},     {"threshold", o.threshold}, {"dt", o.dt},
                        {"seed", o.seed},       {"cache", o.cache.string()}};
        j["cases"] = json::array();
        for (const Result& r : results) j["cases"].push_back(r.to_json());
        std::ofstream os(o.json_path);
        if (!os) throw std::runtime_error("cannot write " + o.json_path);
        os << j.dump(2) << '\n';
        std::printf("results written to %s\n", o.json_path.c_str());
    }
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "bench_step: %s\n", e.what());
    return 1;
}
