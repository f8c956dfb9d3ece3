// bench_skip: what skipping what a scene does not need is worth (issue 16).
//
//   bench_skip [--cache DIR] [--rounds R] [--steps S] [--threads N] [--cases LIST]
//              [--no-memory] [--json FILE]
//
// On the settled bed of N = 15000 bodies in the closed lateral silo (bench_step's
// cached beds: bed-disc-0 and bed-mix-0; run `bench_step --case bed` once to make
// them; the cache is only read), the step of:
//   disc           shape::Disc, HertzHistory, no observer (the checkpoint)
//   mix0           shape::Mixture at X_db = 0 (bed-mix-0's checkpoint): the Mixture path
//   disc-fresh     shape::Disc, HertzHistory, from the disc bed's positions and
//                  velocities with no contact history (the state Hertz starts from)
//   disc-hertz     shape::Disc, contact::Hertz (frictionless, no history columns),
//                  from the same state as disc-fresh
//   disc-flow      disc + observe::FlowRate (closed bed: it sees no exits; its cost
//                  per step is the observer hook)
//   disc-cg        disc + observe::CoarseGrain (CoarseGrainDef::lateral_study(), every
//                  100 steps = 0.01 time units, the study's) + observe::RegionStats
//                  (study_regions of the silo, every 100 steps)
// All cases live in one process and are timed in turn, R rounds (default 5) of S
// steps (default 1000) each, after S/10 untimed steps: median [min, max] of
// body-steps/s over the rounds, and each case's ratio to `disc` per round
// (median [min, max]): the alternation makes the ratios robust to a busy machine.
// Memory: each case is also run alone in a child process (this program with
// --memory-of ID: build, S/10 + S steps), and its peak resident bytes per body
// are printed (VmHWM of /proc/self/status): of the whole process, loading the
// checkpoint included, and while stepping (VmHWM reset after the build with
// /proc/self/clear_refs); a child that builds nothing (--memory-of none) gives
// the process's own floor. --no-memory skips that.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <malloc.h>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/observe/region.hpp>
#include <grainflow/observe/region_stats.hpp>
#include <grainflow/parallel.hpp>
#include <grainflow/simulation.hpp>

#include "common.hpp"

namespace gf = grainflow;
namespace fs = std::filesystem;
using bench::Clock;
using bench::num;
using Lateral = gf::boundary::LateralOrifice;
using gf::contact::Hertz;
using gf::contact::HertzHistory;
using gf::observe::CoarseGrain;
using gf::observe::FlowRate;
using gf::observe::RegionStats;

namespace {

struct Options {
    fs::path cache = "build/bench-cache";
    int rounds = 5;
    std::int64_t steps = 1000;
    int threads = 0;
    std::string cases;
    std::string memory_of;
    bool memory = true;
    std::string json_path;
    std::size_t n = 15000;
    double dt = 1e-4, threshold = 1e-4;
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

/// bench_step's checkpoint of the settled lattice bed (its name rule) and the wall height.
template <class Shape>
std::pair<std::string, double> bed_checkpoint(const Options& o, double x_db) {
    const auto bed = bench::lateral_lattice_bed<Shape>(o.n, x_db, 1, 0.05, o.dt, o.threshold);
    const std::string path = (o.cache / (bed.tag + ".ckpt")).string();
    if (!fs::exists(path))
        throw std::runtime_error("no cached bed " + path + " (make it with `bench_step --case bed` and --cache " +
                                 o.cache.string() + ")");
    return {path, bed.wall_height};
}

gf::SimulationDef sim_def(const Options& o) {
    gf::SimulationDef def;
    def.dt = o.dt;
    return def;
}

/// One case: a simulation behind a type-erased step.
struct Case {
    std::string id, what;
    std::function<void(std::int64_t)> run;
    std::function<std::size_t()> bodies, pairs, touching;
    std::shared_ptr<void> keep;
};

template <class Sim>
Case make_case(std::string id, std::string what, std::shared_ptr<Sim> sim) {
    Case c;
    c.id = std::move(id);
    c.what = std::move(what);
    c.run = [sim](std::int64_t s) { sim->run(s); };
    c.bodies = [sim] { return sim->size(); };
    c.pairs = [sim] { return sim->pair_list().size(); };
    c.touching = [sim] { return sim->contact_counts().first; };
    c.keep = sim;
    return c;
}

/// A simulation of type Sim loaded from the checkpoint (observers given).
template <class Sim, class Shape, class Law, class... Obs>
std::shared_ptr<Sim> loaded(const Options& o, const std::string& path, double wall_height, Obs... obs) {
    Lateral::Def ld;
    ld.wall_height = wall_height;
    std::vector<gf::BodyInit> one(1);
    one[0].y = 10;
    auto sim = std::make_shared<Sim>(sim_def(o), Shape{}, Law{}, Lateral(ld), one, obs...);
    sim->load(path);
    return sim;
}

/// A new simulation of type Sim from the positions, velocities and spins of `from`
/// (no contact history: what a law with another history starts from).
template <class Sim, class From>
std::shared_ptr<Sim> fresh(const Options& o, const From& from, double wall_height) {
    const gf::Bodies& b = from.bodies();
    std::vector<gf::BodyInit> init(b.size());
    for (std::size_t k = 0; k < b.size(); ++k) {
        init[k].kind = static_cast<gf::BodyKind>(b.kind[k]);
        init[k].x = b.x[k];
        init[k].y = b.y[k];
        init[k].theta = b.theta[k];
        init[k].vx = b.vx[k];
        init[k].vy = b.vy[k];
        init[k].omega = b.omega[k];
    }
    Lateral::Def ld;
    ld.wall_height = wall_height;
    return std::make_shared<Sim>(sim_def(o), typename Sim::shape_type{}, typename Sim::law_type{}, Lateral(ld), init);
}

const std::vector<std::string> all_ids = {"disc", "mix0", "disc-fresh", "disc-hertz", "disc-flow", "disc-cg"};

/// Builds the cases named in `ids` (in that order).
std::vector<Case> build(const Options& o, const std::vector<std::string>& ids) {
    using gf::shape::Disc;
    using gf::shape::Mixture;
    using DiscSim = gf::Simulation<Disc, HertzHistory, Lateral>;
    const auto [disc_path, disc_wh] = bed_checkpoint<Disc>(o, 0.0);
    std::vector<Case> out;
    std::shared_ptr<DiscSim> disc_bed;  // the state of the fresh cases
    auto bed = [&] {
        if (!disc_bed) disc_bed = loaded<DiscSim, Disc, HertzHistory>(o, disc_path, disc_wh);
        return disc_bed;
    };
    for (const std::string& id : ids) {
        if (id == "disc") {
            out.push_back(make_case(id, "shape::Disc, HertzHistory (checkpoint)", bed()));
            disc_bed.reset();  // the case owns it; a later fresh case loads its own copy
        } else if (id == "mix0") {
            const auto [p, wh] = bed_checkpoint<Mixture>(o, 0.0);
            out.push_back(make_case(id, "shape::Mixture X_db = 0, HertzHistory (checkpoint)",
                                    loaded<gf::Simulation<Mixture, HertzHistory, Lateral>, Mixture, HertzHistory>(
                                        o, p, wh)));
        } else if (id == "disc-fresh") {
            out.push_back(make_case(id, "shape::Disc, HertzHistory, from the bed with no history",
                                    fresh<DiscSim>(o, *bed(), disc_wh)));
        } else if (id == "disc-hertz") {
            out.push_back(make_case(id, "shape::Disc, Hertz (frictionless, no history), same state",
                                    fresh<gf::Simulation<Disc, Hertz, Lateral>>(o, *bed(), disc_wh)));
        } else if (id == "disc-flow") {
            out.push_back(make_case(id, "disc + FlowRate",
                                    loaded<gf::Simulation<Disc, HertzHistory, Lateral, FlowRate>, Disc, HertzHistory>(
                                        o, disc_path, disc_wh, FlowRate())));
        } else if (id == "disc-cg") {
            gf::observe::CoarseGrainDef cg = gf::observe::CoarseGrainDef::lateral_study();
            cg.sample_every = 100;
            Lateral::Def ld;
            ld.wall_height = disc_wh;
            gf::observe::RegionStatsDef rs{gf::observe::study_regions(Lateral(ld)), 100};
            out.push_back(make_case(
                id, "disc + CoarseGrain (lateral_study, every 100) + RegionStats (study regions, every 100)",
                loaded<gf::Simulation<Disc, HertzHistory, Lateral, CoarseGrain, RegionStats>, Disc, HertzHistory>(
                    o, disc_path, disc_wh, CoarseGrain(cg), RegionStats(rs))));
        } else if (id != "none") {
            std::string known;
            for (const auto& k : all_ids) known += " " + k;
            throw std::invalid_argument("unknown case '" + id + "' (known:" + known + ")");
        }
    }
    return out;
}

long vm_hwm_bytes() {
    std::ifstream is("/proc/self/status");
    std::string line;
    while (std::getline(is, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6)) * 1024;  // kB
    return -1;
}

std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string item;
    while (std::getline(ss, item, ','))
        if (!item.empty()) out.push_back(item);
    return out;
}

/// Peak resident bytes of a child running `--memory-of id`: the whole run's, and
/// the peak while stepping (-1 where the kernel could not reset the peak).
std::pair<long, long> child_peak(const std::string& self, const Options& o, const std::string& id) {
    const std::string cmd = "'" + self + "' --memory-of " + id + " --cache '" + o.cache.string() + "' --steps " +
                            std::to_string(o.steps) + (o.threads > 0 ? " --threads " + std::to_string(o.threads) : "");
    std::FILE* p = popen(cmd.c_str(), "r");
    if (!p) throw std::runtime_error("cannot run " + cmd);
    long bytes = -1, stepping = -1;
    char buf[256];
    while (std::fgets(buf, sizeof buf, p))
        if (std::sscanf(buf, "peak_resident_bytes %ld %ld", &bytes, &stepping) == 2) break;
    const int rc = pclose(p);
    if (rc != 0 || bytes < 0) throw std::runtime_error("memory child failed: " + cmd);
    return {bytes, stepping};
}

}  // namespace

int main(int argc, char** argv) try {
    const Options defaults;
    bench::Args args(
        argc, argv,
        {{"cache", defaults.cache.string()},
         {"rounds", std::to_string(defaults.rounds)},
         {"steps", std::to_string(defaults.steps)},
         {"threads", std::to_string(defaults.threads)},
         {"cases", defaults.cases},
         {"memory-of", defaults.memory_of},
         {"json", defaults.json_path}},
        {"no-memory"},
        "bench_skip: what a scene does not need (the comment at the top of benchmarks/bench_skip.cpp).\n"
        "--cases LIST of disc, mix0, disc-fresh, disc-hertz, disc-flow, disc-cg (default: all);\n"
        "--threads 0: the library's default; --memory-of ID: internal (the child measuring a case's memory).");
    Options o;
    o.cache = args.str("cache");
    o.rounds = static_cast<int>(args.count("rounds", 1e6));
    o.steps = static_cast<std::int64_t>(args.count("steps", 1e12));
    o.threads = static_cast<int>(args.whole("threads", 1024));
    o.cases = args.str("cases");
    o.memory_of = args.str("memory-of");
    o.memory = !args.flag("no-memory");
    o.json_path = args.str("json");
    if (o.threads > 0) gf::set_threads(o.threads);
    const std::int64_t warm = std::max<std::int64_t>(1, o.steps / 10);

    if (!o.memory_of.empty()) {  // child: one case alone, its peak memory
        std::vector<Case> cs = build(o, {o.memory_of});  // the bed a fresh case was made from is freed
        const long load_peak = vm_hwm_bytes();
        malloc_trim(0);  // give what was freed (that bed, the loading's buffers) back to the system
        // reset the peak (Linux >= 4.0: "5" to clear_refs), so that the second figure is
        // the peak while stepping: the case's own memory, without the loading's transients
        bool reset = false;
        {
            std::ofstream cr("/proc/self/clear_refs");
            reset = static_cast<bool>(cr << "5" << std::flush);
        }
        for (Case& c : cs) c.run(warm + o.steps);
        std::printf("peak_resident_bytes %ld %ld\n", load_peak, reset ? vm_hwm_bytes() : -1L);
        return 0;
    }

    const std::vector<std::string> ids = o.cases.empty() ? all_ids : split(o.cases);
    std::printf("bench_skip: %d thread(s), %d rounds x %lld steps (after %lld untimed), cache %s\n", gf::threads(),
                o.rounds, static_cast<long long>(o.steps), static_cast<long long>(warm), o.cache.string().c_str());
    std::vector<Case> cs = build(o, ids);
    for (Case& c : cs) c.run(warm);
    std::vector<std::vector<double>> rate(cs.size());
    for (int r = 0; r < o.rounds; ++r)
        for (std::size_t k = 0; k < cs.size(); ++k) {
            const auto t0 = Clock::now();
            cs[k].run(o.steps);
            const double t = std::chrono::duration<double>(Clock::now() - t0).count();
            rate[k].push_back(static_cast<double>(cs[k].bodies()) * static_cast<double>(o.steps) / t);
        }
    std::vector<std::pair<long, long>> peak(cs.size(), {-1, -1});
    std::pair<long, long> base{-1, -1};
    if (o.memory) {
        const std::string self = fs::read_symlink("/proc/self/exe").string();
        base = child_peak(self, o, "none");
        for (std::size_t k = 0; k < cs.size(); ++k) peak[k] = child_peak(self, o, cs[k].id);
    }
    const std::size_t ref = 0;  // ratios to the first case (disc by default)
    std::printf("\n%-11s %6s %6s %6s  %-30s %-24s %9s %9s  %s\n", "case", "N", "pairs", "touch",
                "body-steps/s median [min,max]", ("per round / " + cs[ref].id).c_str(), "B/body", "stepping",
                "what");
    std::ofstream js;
    if (!o.json_path.empty()) {
        js.open(o.json_path);
        js << "{\"threads\": " << gf::threads() << ", \"rounds\": " << o.rounds << ", \"steps\": " << o.steps
           << ", \"base_peak_bytes\": " << base.first << ", \"base_stepping_peak_bytes\": " << base.second
           << ", \"cases\": [\n";
    }
    for (std::size_t k = 0; k < cs.size(); ++k) {
        const Stat s = stat_of(rate[k]);
        std::vector<double> ratio;
        for (int r = 0; r < o.rounds; ++r)
            ratio.push_back(rate[k][static_cast<std::size_t>(r)] / rate[ref][static_cast<std::size_t>(r)]);
        const Stat q = stat_of(ratio);
        const double n = static_cast<double>(cs[k].bodies());
        char a[64], b[64], c[32], d[32];
        std::snprintf(a, sizeof a, "%.3e [%.2e, %.2e]", s.median, s.min, s.max);
        std::snprintf(b, sizeof b, "%.3f [%.3f, %.3f]", q.median, q.min, q.max);
        std::snprintf(c, sizeof c, "-");
        std::snprintf(d, sizeof d, "-");
        if (peak[k].first >= 0) std::snprintf(c, sizeof c, "%.0f", static_cast<double>(peak[k].first) / n);
        if (peak[k].second >= 0) std::snprintf(d, sizeof d, "%.0f", static_cast<double>(peak[k].second) / n);
        std::printf("%-11s %6zu %6zu %6zu  %-30s %-24s %9s %9s  %s\n", cs[k].id.c_str(), cs[k].bodies(),
                    cs[k].pairs(), cs[k].touching(), a, b, c, d, cs[k].what.c_str());
        if (js)
            js << "  {\"id\": \"" << cs[k].id << "\", \"bodies\": " << cs[k].bodies() << ", \"pairs\": " << cs[k].pairs()
               << ", \"median\": " << s.median << ", \"min\": " << s.min << ", \"max\": " << s.max
               << ", \"ratio_median\": " << q.median << ", \"ratio_min\": " << q.min << ", \"ratio_max\": " << q.max
               << ", \"peak_bytes\": " << peak[k].first << ", \"stepping_peak_bytes\": " << peak[k].second
               << "}" << (k + 1 < cs.size() ? "," : "") << "\n";
    }
    if (js) js << "]}\n";
    std::printf("(ratios: each round's rate over %s's in the same round. B/body: peak resident bytes (VmHWM) of a\n"
                " child running the case alone, whole process, loading included; stepping: its peak while stepping\n"
                " (after resetting VmHWM). A child that builds nothing: %.1f MB, %.1f MB stepping)\n",
                cs[ref].id.c_str(), static_cast<double>(base.first) / 1e6, static_cast<double>(base.second) / 1e6);
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "bench_skip: %s\n", e.what());
    return 1;
}
