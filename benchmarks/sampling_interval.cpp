// sampling_interval: how often the coarse-grained fields need a frame
// (issue 14; docs/accuracy.md, "How often to sample the fields").
//
//   sampling_interval [--shape disc|mix] [--transient T0] [--time T] [--every S]
//                     [--blocks B] [--stride K] [--threads N] [--cache DIR] [--out DIR]
//
// Defaults: mix, T0 5, T 20, S 100 (0.01 time units at dt = 1e-4), B 10,
// K 2, threads 2, cache build/bench-cache, out runs/sampling_interval.
//
// The bed of bench_observers (15000 bodies in the study's side-wall silo, W =
// 25; discs, or the mixture X_db = 0.5 of the study's field figures), the
// same cached checkpoint; opened, with reinsertion on top (the study's steady
// discharge); T0 time units of transient skipped; then a frame every S steps
// for T time units on the study's lateral grid (spacing 1, w = 1.414, cut
// 3w), each frame by a fresh observer (clear(); sample(); fields()), so that
// the frames' own values are known. At every K-th grid point in x and in y,
// the series of five fields (phi, v_x, v_y, P, |tau|) over the frames.
// Per point and field:
//   - the integrated autocorrelation time tau_int of the frame series
//     (Sokal's window: the sum of the autocorrelation up to the first lag
//     M >= 5 tau_int(M)), in time units;
//   - the time average from every frame (interval S dt) and from every 2nd,
//     4th, 8th and 16th frame (the interval 2, 4, 8, 16 times longer: a
//     quarter of the frames at 4 is the study's 2500 frames in 100 time
//     units), and the standard error of each by B blocks of consecutive
//     frames: se(m) / se(1) is what sampling m times less often costs in
//     statistical error (1 if the frames m apart are as good as
//     independent's neighbours, sqrt(m) if every frame were independent).
// Printed: medians over the points (and the 90th percentile of se(m)/se(1))
// in two sets: "granular" (the run's <phi> >= 0.5) and "flowing" (granular,
// <speed> above a tenth of the grid's largest). DIR/points.csv: one row per
// point, x, y, flowing, then per field tau_int and se(m)/se(1).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/observe/region_stats.hpp>
#include <grainflow/parallel.hpp>
#include <grainflow/simulation.hpp>

#include "common.hpp"

namespace gf = grainflow;
namespace fs = std::filesystem;
using bench::Clock;
using bench::seconds_since;
using Law = gf::contact::HertzHistory;
using Lateral = gf::boundary::LateralOrifice;

namespace {

struct Options {
    std::string shape = "mix";
    double transient = 5, time = 20;
    std::int64_t every = 100;
    int blocks = 10, stride = 2, threads = 2;
    fs::path cache = "build/bench-cache", out = "runs/sampling_interval";
};

constexpr int n_fields = 5;
const char* const field_names[n_fields] = {"phi", "v_x", "v_y", "P", "tau"};
constexpr int n_rates = 5;  // every 1, 2, 4, 8, 16 frames
constexpr int rate_of[n_rates] = {1, 2, 4, 8, 16};

/// Sokal's integrated autocorrelation time of x, in frames: 1/2 + sum_{k=1}^{M}
/// rho(k), M the first lag with M >= 5 tau(M); 0 for a constant series.
double tau_int(const std::vector<double>& x) {
    const std::size_t n = x.size();
    double mean = 0;
    for (double v : x) mean += v;
    mean /= static_cast<double>(n);
    double c0 = 0;
    for (double v : x) c0 += (v - mean) * (v - mean);
    if (!(c0 > 0)) return 0;
    double tau = 0.5;
    for (std::size_t k = 1; k < n / 2; ++k) {
        double ck = 0;
        for (std::size_t i = 0; i + k < n; ++i) ck += (x[i] - mean) * (x[i + k] - mean);
        tau += ck / c0;
        if (static_cast<double>(k) >= 5 * tau) break;
    }
    return tau;
}

/// The standard error of the mean of every m-th value from the first, by
/// `blocks` blocks of consecutive frames (the same blocks for every m): the
/// spread of the block means (RegionStats' standard_error over them).
double block_se(const std::vector<double>& x, int m, int blocks) {
    const std::size_t per = x.size() / static_cast<std::size_t>(blocks);
    double s = 0, s2 = 0;
    for (int b = 0; b < blocks; ++b) {
        double sum = 0;
        std::size_t c = 0;
        for (std::size_t i = static_cast<std::size_t>(b) * per; i < static_cast<std::size_t>(b + 1) * per;
             i += static_cast<std::size_t>(m))
            sum += x[i], ++c;
        const double mean = sum / static_cast<double>(c);
        s += mean;
        s2 += mean * mean;
    }
    return gf::observe::detail::standard_error(blocks, s, s2);
}

double quantile(std::vector<double> v, double q) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(std::floor(q * static_cast<double>(v.size() - 1)))];
}

template <class Shape>
int run(const Options& o, double x_db) {
    using Sim = gf::Simulation<Shape, Law, Lateral>;
    const Shape shape{};
    // bench_observers' bed (its cache name and wall height)
    const std::size_t n = 15000;
    const double dt = 1e-4, gap = 0.05, threshold = 1e-4;
    const auto made = bench::lateral_lattice_bed<Shape>(n, x_db, 1, gap, dt, threshold);
    Lateral::Def ld;
    ld.wall_height = made.wall_height;
    const fs::path bed = o.cache / (made.tag + ".ckpt");
    gf::require(fs::exists(bed), "no settled bed ", bed.string(),
                ": make it with bench_observers --shape ", o.shape, " --cache ", o.cache.string());
    gf::SimulationDef def;
    def.dt = dt;
    std::vector<gf::BodyInit> one(1);
    one[0].y = 10;
    Sim sim(def, shape, Law{}, Lateral(ld), one);
    sim.load(bed.string());
    sim.run(1);
    sim.set_reinsertion(gf::ReinsertionDef{});
    sim.open_orifices();
    const auto t0 = Clock::now();
    sim.run(static_cast<std::int64_t>(std::llround(o.transient / dt)));
    std::printf("bed %s, opened; %g time units of transient: %zu discharged (%.0f s)\n", bed.filename().c_str(),
                o.transient, sim.discharges().size(), seconds_since(t0));
    std::fflush(stdout);

    gf::observe::CoarseGrainDef cd = gf::observe::CoarseGrainDef::lateral_study();
    cd.sample_every = o.every;
    gf::observe::CoarseGrain cg(cd);
    const gf::observe::Grid grid = cg.grid();
    std::vector<std::pair<int, int>> points;
    for (int j = 0; j < grid.ny; j += o.stride)
        for (int i = 0; i < grid.nx; i += o.stride) points.emplace_back(i, j);
    const auto frames = static_cast<std::size_t>(std::llround(o.time / (dt * static_cast<double>(o.every))));
    gf::require(frames >= static_cast<std::size_t>(16 * o.blocks), "too few frames: ", frames);
    // series[field][point][frame]
    std::vector<std::vector<std::vector<double>>> series(
        n_fields, std::vector<std::vector<double>>(points.size(), std::vector<double>(frames)));
    Eigen::ArrayXXd phi_sum = Eigen::ArrayXXd::Zero(grid.nx, grid.ny), speed_sum = phi_sum;
    const auto t1 = Clock::now();
    for (std::size_t f = 0; f < frames; ++f) {
        sim.run(o.every - 1);
        sim.keep_contact_records(true);  // (the observer is not the simulation's: its frame's forces)
        sim.run(1);
        sim.keep_contact_records(false);
        cg.clear();
        cg.sample(sim);
        const gf::observe::FieldSet fsd = cg.fields();
        const Eigen::ArrayXXd* vals[n_fields] = {&fsd("phi"), &fsd("velocity", 0), &fsd("velocity", 1),
                                                 &fsd("pressure"), &fsd("shear_stress")};
        phi_sum += fsd("phi");
        speed_sum += fsd("speed");
        for (int q = 0; q < n_fields; ++q)
            for (std::size_t p = 0; p < points.size(); ++p)
                series[static_cast<std::size_t>(q)][p][f] = (*vals[q])(points[p].first, points[p].second);
        if ((f + 1) % (frames / 10) == 0) {
            std::printf("  %zu frames, t = %.2f, %zu discharged (%.0f s)\n", f + 1, sim.time(),
                        sim.discharges().size(), seconds_since(t1));
            std::fflush(stdout);
        }
    }
    const Eigen::ArrayXXd phi_mean = phi_sum / static_cast<double>(frames);
    const Eigen::ArrayXXd speed_mean = speed_sum / static_cast<double>(frames);
    double vmax = 0;  // (a loop: Eigen's maxCoeff trips GCC 12's -Wmaybe-uninitialized in its AVX-512 code)
    for (Eigen::Index k = 0; k < speed_mean.size(); ++k) vmax = std::max(vmax, speed_mean(k));
    const double frame_dt = dt * static_cast<double>(o.every);

    fs::create_directories(o.out);
    std::ofstream csv(o.out / "points.csv");
    csv << "x,y,flowing";
    for (int q = 0; q < n_fields; ++q) {
        csv << ",tau_" << field_names[q];
        for (int r = 1; r < n_rates; ++r) csv << ",se" << rate_of[r] << "_" << field_names[q];
    }
    csv << "\n";
    // [set][field]: tau_int and se ratios over the points
    std::vector<double> taus[2][n_fields], ratios[2][n_fields][n_rates];
    std::size_t counted[2] = {0, 0};
    for (std::size_t p = 0; p < points.size(); ++p) {
        const auto [i, j] = points[p];
        if (!(phi_mean(i, j) >= 0.5)) continue;
        const bool flowing = speed_mean(i, j) > 0.1 * vmax;
        csv << grid.x(i) << "," << grid.y(j) << "," << (flowing ? 1 : 0);
        ++counted[0];
        if (flowing) ++counted[1];
        for (int q = 0; q < n_fields; ++q) {
            const auto& x = series[static_cast<std::size_t>(q)][p];
            const double tau = tau_int(x) * frame_dt;
            const double base = block_se(x, 1, o.blocks);
            csv << "," << tau;
            taus[0][q].push_back(tau);
            if (flowing) taus[1][q].push_back(tau);
            for (int r = 1; r < n_rates; ++r) {
                const double ratio = base > 0 ? block_se(x, rate_of[r], o.blocks) / base : 1.0;
                csv << "," << ratio;
                ratios[0][q][r].push_back(ratio);
                if (flowing) ratios[1][q][r].push_back(ratio);
            }
        }
        csv << "\n";
    }
    std::printf("\n%zu frames %g apart over %g time units; %zu points (every %d-th), %zu granular, %zu flowing\n",
                frames, frame_dt, o.time, points.size(), o.stride, counted[0], counted[1]);
    const char* set_name[2] = {"granular (<phi> >= 0.5)", "flowing (and <speed> > 0.1 max)"};
    for (int s = 0; s < 2; ++s) {
        std::printf("\n%s: median tau_int [time units]; median (90th percentile) of se(m)/se(1) for a frame every m x %g\n",
                    set_name[s], frame_dt);
        std::printf("  %-5s %9s", "field", "tau_int");
        for (int r = 1; r < n_rates; ++r) std::printf("   m = %-2d (%5.2f)   ", rate_of[r], rate_of[r] * frame_dt);
        std::printf("\n");
        for (int q = 0; q < n_fields; ++q) {
            std::printf("  %-5s %9.3f", field_names[q], quantile(taus[s][q], 0.5));
            for (int r = 1; r < n_rates; ++r)
                std::printf("   %6.3f (%6.3f)     ", quantile(ratios[s][q][r], 0.5), quantile(ratios[s][q][r], 0.9));
            std::printf("\n");
        }
    }
    std::printf("\nwrote %s (%.0f s in all)\n", (o.out / "points.csv").c_str(), seconds_since(t0));
    return 0;
}

}  // namespace

int main(int argc, char** argv) try {
    const Options defaults;
    bench::Args args(argc, argv,
                     {{"shape", defaults.shape},
                      {"transient", bench::num(defaults.transient)},
                      {"time", bench::num(defaults.time)},
                      {"every", std::to_string(defaults.every)},
                      {"blocks", std::to_string(defaults.blocks)},
                      {"stride", std::to_string(defaults.stride)},
                      {"threads", std::to_string(defaults.threads)},
                      {"cache", defaults.cache.string()},
                      {"out", defaults.out.string()}},
                     {}, "sampling_interval: see the comment at the top of benchmarks/sampling_interval.cpp.");
    Options o;
    o.shape = args.str("shape");
    o.transient = args.num("transient");
    o.time = args.num("time");
    o.every = static_cast<std::int64_t>(args.count("every", 1e12));
    o.blocks = static_cast<int>(args.count("blocks", 1e6));
    o.stride = static_cast<int>(args.count("stride", 1e6));
    o.threads = static_cast<int>(args.count("threads", 1024));
    o.cache = args.str("cache");
    o.out = args.str("out");
    gf::require(o.shape == "disc" || o.shape == "mix", "--shape must be disc or mix, got ", o.shape);
    gf::require(o.blocks >= 2, "--blocks must be >= 2, got ", o.blocks);
    gf::require(o.every > 0 && o.time > 0 && o.transient >= 0,
                "--every and --time must be > 0 and --transient >= 0");
    gf::set_threads(o.threads);
    return o.shape == "disc" ? run<gf::shape::Disc>(o, 0.0) : run<gf::shape::Mixture>(o, 0.5);
} catch (const std::exception& e) {
    std::fprintf(stderr, "sampling_interval: %s\n", e.what());
    return 1;
}
