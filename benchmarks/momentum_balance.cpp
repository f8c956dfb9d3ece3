// momentum_balance: the steady momentum balance of the coarse-grained fields
// of a lateral discharge (issue 14; docs/accuracy.md, "Momentum balance of the
// coarse-grained fields").
//
//   momentum_balance [--n N] [--half_width HW] [--W W] [--transient T0] [--time T]
//                    [--blocks B] [--every S] [--spacing H] [--check_spacing H2]
//                    [--bulk_phi PHI] [--seed S] [--cache DIR] [--out DIR]
//
// Defaults: N 3000, HW 20, W 13, T0 3, T 20, B 5, S 100, H 1, H2 0 (none),
// PHI 0.7, seed 1, cache build/bench-cache, out runs/momentum_balance.
//
// Discs (shape::Disc, d = sqrt 2, areal density 1, so rho = phi) in a
// LateralOrifice silo (walls x = +-HW, orifice of width W in the right wall
// from y = 3.5), random fill, settled to KE/body 1e-4 (cached in DIR), opened;
// T0 time units of transient skipped; then a CoarseGrain frame every S steps
// for T time units on a grid covering the silo (spacing H, w = 1.414, cut 3w).
// Each frame is taken by a fresh observer (clear(); sample(); fields()), so
// this program forms its own time averages, per block of T / B:
//   <phi>, <p> (p = phi v, the frame's momentum), <M> (M = phi v v - sigma_k
//   = sum A v_a v_a W, the frame's full momentum flux), <phi v v>, <sigma_k>,
//   <sigma> (contact stress), and p at each block's first and last frame.
// The residual of the steady balance, with centred differences of the
// averaged fields on the grid:
//   R_i = d_j <sigma_ij> + <phi> g_i - d_j <M_ij>,   g = (0, -1),
//   <M> = <phi v v> - <sigma_k>  (the mean of the per-frame products),
// and the variant with the flux from the means, phi_bar v_bar v_bar, v_bar =
// <p>/<phi> (R_means, without sigma_k's and the temporal fluctuations'
// parts). Bulk: points farther than 3w from the walls and the base, than W
// from the orifice's centre, than 3w + 2 d below the free surface (the
// highest <phi> >= 0.5 of the column), and <phi> >= --bulk_phi (0.7).
// Statistical error: the residual per block; its block standard error per
// point and of the bulk means (and, for pure noise, the Student's t reference
// of R_i / se_i). Per block, the bulk means of R and of d_t <p> (the block's
// last frame's p minus its first, over the block's time): the balance with
// the acceleration kept. With --check_spacing H2 (H / H2 whole), the same
// frames are also coarse-grained on a grid of spacing H2 that holds every
// point of the first: R(H) - R(H2) at the common points is finite-difference
// error only (the fields there are the same numbers).
// Output: DIR/residual.csv, one row per grid point (x fastest): x, y, bulk,
// phi, v, each term's two components, R, its block s.e., R_means and its
// s.e., R at H2 (0 without --check_spacing); benchmarks/plot_momentum_balance.py
// draws docs/momentum_balance.svg from it.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/simulation.hpp>

#include "common.hpp"

namespace gf = grainflow;
namespace fs = std::filesystem;
using bench::Clock;
using bench::seconds_since;
using Shape = gf::shape::Disc;
using Law = gf::contact::HertzHistory;
using Lateral = gf::boundary::LateralOrifice;
using Sim = gf::Simulation<Shape, Law, Lateral>;
using Arr = Eigen::ArrayXXd;

namespace {

struct Options {
    std::size_t n = 3000;
    double half_width = 20, W = 13, transient = 3, time = 20, spacing = 1, bulk_phi = 0.7;
    double check_spacing = 0;  ///< > 0: also this finer grid, for the finite-difference error
    int blocks = 5;
    std::int64_t every = 100;
    std::uint64_t seed = 1;
    std::string cache = "build/bench-cache", out = "runs/momentum_balance";
};

// the averaged fields of one block
enum Q : int {
    q_phi, q_px, q_py,
    q_sxx, q_sxy, q_syx, q_syy,   // contact stress
    q_kxx, q_kxy, q_kyy,          // kinetic stress
    q_fxx, q_fxy, q_fyy,          // phi v v (per frame)
    n_q
};

struct Block {
    std::vector<Arr> sum;  // n_q fields, summed over frames
    Arr p0x, p0y, p1x, p1y;  // momentum at the first and the last frame
    double t0 = 0, t1 = 0;
    std::size_t frames = 0;
    Arr mean(int q) const { return sum[static_cast<std::size_t>(q)] / static_cast<double>(frames); }
};

// centred differences (interior points; the edges hold 0, never in the bulk)
Arr ddx(const Arr& f, double h) {
    Arr d = Arr::Zero(f.rows(), f.cols());
    for (Eigen::Index i = 1; i + 1 < f.rows(); ++i) d.row(i) = (f.row(i + 1) - f.row(i - 1)) / (2 * h);
    return d;
}
Arr ddy(const Arr& f, double h) {
    Arr d = Arr::Zero(f.rows(), f.cols());
    for (Eigen::Index j = 1; j + 1 < f.cols(); ++j) d.col(j) = (f.col(j + 1) - f.col(j - 1)) / (2 * h);
    return d;
}

// the terms of the balance, x and y components
struct Terms {
    Arr div_s[2], grav[2], div_m[2], div_f[2], div_k[2], div_mm[2], dtp[2], res[2], res_means[2];
};

Terms terms_of(const Block& b, double h) {
    Terms t;
    const Arr phi = b.mean(q_phi), px = b.mean(q_px), py = b.mean(q_py);
    const Arr sxx = b.mean(q_sxx), sxy = b.mean(q_sxy), syx = b.mean(q_syx), syy = b.mean(q_syy);
    const Arr kxx = b.mean(q_kxx), kxy = b.mean(q_kxy), kyy = b.mean(q_kyy);
    const Arr fxx = b.mean(q_fxx), fxy = b.mean(q_fxy), fyy = b.mean(q_fyy);
    // R_x = d_x s_xx + d_y s_xy ...; sigma_ij = -f_i l_j: the force index first
    t.div_s[0] = ddx(sxx, h) + ddy(sxy, h);
    t.div_s[1] = ddx(syx, h) + ddy(syy, h);
    t.grav[0] = Arr::Zero(phi.rows(), phi.cols());
    t.grav[1] = -phi;
    t.div_f[0] = ddx(fxx, h) + ddy(fxy, h);
    t.div_f[1] = ddx(fxy, h) + ddy(fyy, h);
    t.div_k[0] = ddx(kxx, h) + ddy(kxy, h);
    t.div_k[1] = ddx(kxy, h) + ddy(kyy, h);
    for (int c = 0; c < 2; ++c) t.div_m[c] = t.div_f[c] - t.div_k[c];  // M = phi v v - sigma_k
    // the flux from the means
    const Arr inv = phi.unaryExpr([](double f) { return f > 1e-12 ? 1.0 / f : 0.0; });
    const Arr mxx = px * px * inv, mxy = px * py * inv, myy = py * py * inv;
    t.div_mm[0] = ddx(mxx, h) + ddy(mxy, h);
    t.div_mm[1] = ddx(mxy, h) + ddy(myy, h);
    const double dt = std::max(b.t1 - b.t0, 1e-300);
    t.dtp[0] = (b.p1x - b.p0x) / dt;
    t.dtp[1] = (b.p1y - b.p0y) / dt;
    for (int c = 0; c < 2; ++c) {
        t.res[c] = t.div_s[c] + t.grav[c] - t.div_m[c];
        t.res_means[c] = t.div_s[c] + t.grav[c] - t.div_mm[c];
    }
    return t;
}

/// One frame into a block: a fresh average of one frame (clear, sample), its fields.
void add_frame(Block& b, gf::observe::CoarseGrain& cg, const Sim& sim) {
    cg.clear();
    cg.sample(sim);
    const gf::observe::FieldSet fsd = cg.fields();
    const Arr& phi = fsd("phi");
    const Arr vx = fsd("velocity", 0), vy = fsd("velocity", 1);
    const Arr px = phi * vx, py = phi * vy;
    const Arr vals[n_q] = {phi,
                           px,
                           py,
                           fsd("stress_xx"),
                           fsd("stress_xy"),
                           fsd("stress_yx"),
                           fsd("stress_yy"),
                           fsd("kinetic_stress_xx"),
                           fsd("kinetic_stress_xy"),
                           fsd("kinetic_stress_yy"),
                           phi * vx * vx,
                           phi * vx * vy,
                           phi * vy * vy};
    for (int q = 0; q < n_q; ++q) b.sum[static_cast<std::size_t>(q)] += vals[q];
    if (b.frames == 0) {
        b.p0x = px;
        b.p0y = py;
        b.t0 = sim.time();
    }
    b.p1x = px;
    b.p1y = py;
    b.t1 = sim.time();
    ++b.frames;
}

}  // namespace

int main(int argc, char** argv) try {
    const Options defaults;
    bench::Args args(argc, argv,
                     {{"n", std::to_string(defaults.n)},
                      {"half_width", bench::num(defaults.half_width)},
                      {"W", bench::num(defaults.W)},
                      {"transient", bench::num(defaults.transient)},
                      {"time", bench::num(defaults.time)},
                      {"blocks", std::to_string(defaults.blocks)},
                      {"every", std::to_string(defaults.every)},
                      {"spacing", bench::num(defaults.spacing)},
                      {"check_spacing", bench::num(defaults.check_spacing)},
                      {"bulk_phi", bench::num(defaults.bulk_phi)},
                      {"seed", std::to_string(defaults.seed)},
                      {"cache", defaults.cache},
                      {"out", defaults.out}},
                     {}, "momentum_balance: see the comment at the top of benchmarks/momentum_balance.cpp.");
    Options o;
    o.n = args.count("n", 1e8);
    o.half_width = args.num("half_width");
    o.W = args.num("W");
    o.transient = args.num("transient");
    o.time = args.num("time");
    o.blocks = static_cast<int>(args.count("blocks", 1e6));
    o.every = static_cast<std::int64_t>(args.count("every", 1e12));
    o.spacing = args.num("spacing");
    o.check_spacing = args.num("check_spacing");
    o.bulk_phi = args.num("bulk_phi");
    o.seed = args.whole("seed", 1e15);
    o.cache = args.str("cache");
    o.out = args.str("out");
    gf::require(o.blocks >= 2, "--blocks must be >= 2");
    gf::require(o.every > 0 && o.time > 0 && o.transient >= 0, "--every, --time must be > 0, --transient >= 0");
    const auto t_start = Clock::now();
    const Shape shape{};
    gf::SimulationDef def;
    def.seed = o.seed;
    gf::fill::FillDef fill;
    fill.count = o.n;
    fill.seed = o.seed;
    fill.method = gf::fill::Method::random;
    const double h_fill = gf::fill::region_height(shape, 2 * o.half_width, o.n, 0.0);
    Lateral::Def ld;
    ld.half_width = o.half_width;
    ld.width = o.W;
    ld.wall_height = std::ceil(h_fill) + 10;
    fill.region = {-o.half_width, o.half_width, 0.0, h_fill};
    Sim sim(def, shape, Law{}, Lateral(ld), gf::fill::place(shape, fill));
    char tag[256];
    std::snprintf(tag, sizeof tag, "momentum_lateral_hw%g_wh%g_disc_N%zu_random_seed%llu.ckpt", o.half_width,
                  ld.wall_height, o.n, static_cast<unsigned long long>(o.seed));
    const std::string bed = (fs::path(o.cache) / tag).string();
    if (fs::exists(bed)) {
        sim.load(bed);
        std::printf("loaded the settled bed %s\n", bed.c_str());
    } else {
        std::printf("filling %zu discs (random, region %.1f high) and settling ...\n", o.n, h_fill);
        std::fflush(stdout);
        sim.set_time_step(2e-4);
        sim.run_until_settled(1e-3, 400.0, 2500);
        sim.set_time_step(def.dt);
        sim.run_until_settled(1e-4, 400.0, 5000, 0.0);
        fs::create_directories(o.cache);
        sim.save(bed);
        std::printf("settled at t = %.1f (%.0f s wall), saved to %s\n", sim.time(), seconds_since(t_start),
                    bed.c_str());
    }
    sim.run(1);  // contact records after load()
    sim.open_orifices();
    const auto n_transient = static_cast<std::int64_t>(std::llround(o.transient / def.dt));
    sim.run(n_transient);
    const std::size_t discharged0 = sim.discharges().size();
    const double t_open_end = sim.time();
    std::printf("opened; transient %.1f time units: %zu discharged\n", o.transient, discharged0);

    // the grid over the silo: points x = -HW + 1/2, -HW + 1/2 + H, ..., y = 1/2, 1/2 + H, ...
    // (a finer --check_spacing grid holds the same points: the same fields there)
    auto grid_def = [&](double spacing) {
        gf::observe::CoarseGrainDef cd;
        cd.x0 = -o.half_width + 0.5;
        cd.x1 = o.half_width - 0.5;
        cd.y0 = 0.5;
        cd.y1 = std::ceil(h_fill);
        cd.spacing = spacing;
        cd.sample_every = o.every;
        cd.phi_min = 1e-9;  // every frame's point with any grain enters p and M
        return cd;
    };
    const gf::observe::CoarseGrainDef cd = grid_def(o.spacing);
    gf::observe::CoarseGrain cg(cd);
    const gf::observe::Grid grid = cg.grid();
    const Arr zero = Arr::Zero(grid.nx, grid.ny);
    const bool check = o.check_spacing > 0;
    gf::observe::CoarseGrain cg_fine(grid_def(check ? o.check_spacing : o.spacing));
    const gf::observe::Grid grid_fine = cg_fine.grid();
    const auto ratio = check ? static_cast<int>(std::lround(o.spacing / o.check_spacing)) : 1;
    gf::require(!check || std::fabs(ratio * o.check_spacing - o.spacing) < 1e-9 * o.spacing,
                "--check_spacing must divide --spacing");
    Block fine;  // the whole run on the finer grid
    if (check) fine.sum.assign(n_q, Arr::Zero(grid_fine.nx, grid_fine.ny));

    const auto frames_total = static_cast<std::int64_t>(std::llround(o.time / (def.dt * static_cast<double>(o.every))));
    const std::int64_t per_block = frames_total / o.blocks;
    gf::require(per_block >= 2, "too few frames per block");
    std::vector<Block> blocks(static_cast<std::size_t>(o.blocks));
    const auto t_sample = Clock::now();
    for (auto& b : blocks) {
        b.sum.assign(n_q, zero);
        for (std::int64_t f = 0; f < per_block; ++f) {
            sim.run(o.every);
            add_frame(b, cg, sim);
            if (check) add_frame(fine, cg_fine, sim);
        }
        std::printf("  block to t = %.2f: %zu frames, %zu discharged so far (%.0f s wall)\n", sim.time(), b.frames,
                    sim.discharges().size(), seconds_since(t_sample));
        std::fflush(stdout);
    }
    const double t_end = sim.time();
    const double rate = static_cast<double>(sim.discharges().size() - discharged0) / (t_end - t_open_end);

    // the whole run: the blocks' sums together
    Block all;
    all.sum.assign(n_q, zero);
    for (const auto& b : blocks) {
        for (int q = 0; q < n_q; ++q) all.sum[static_cast<std::size_t>(q)] += b.sum[static_cast<std::size_t>(q)];
        all.frames += b.frames;
    }
    all.p0x = blocks.front().p0x;
    all.p0y = blocks.front().p0y;
    all.t0 = blocks.front().t0;
    all.p1x = blocks.back().p1x;
    all.p1y = blocks.back().p1y;
    all.t1 = blocks.back().t1;
    const double h = grid.h;
    const Terms T = terms_of(all, h);
    std::vector<Terms> TB;
    for (const auto& b : blocks) TB.push_back(terms_of(b, h));

    // the bulk
    const double w = cd.width, margin = cd.cut * w;
    const Arr phi = all.mean(q_phi);
    std::vector<double> surface(static_cast<std::size_t>(grid.nx), 0.0);
    for (int i = 0; i < grid.nx; ++i)
        for (int j = 0; j < grid.ny; ++j)
            if (phi(i, j) >= 0.5) surface[static_cast<std::size_t>(i)] = grid.y(j);
    const double xo = o.half_width, yo = ld.bottom + 0.5 * o.W;  // the orifice's centre
    Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> bulk(grid.nx, grid.ny);
    std::size_t nb = 0;
    for (int i = 0; i < grid.nx; ++i)
        for (int j = 0; j < grid.ny; ++j) {
            const double x = grid.x(i), y = grid.y(j);
            const bool in = x > -o.half_width + margin && x < o.half_width - margin && y > margin &&
                            y < surface[static_cast<std::size_t>(i)] - margin - 2 * std::numbers::sqrt2 &&
                            std::hypot(x - xo, y - yo) > o.W && phi(i, j) >= o.bulk_phi && i > 0 && j > 0 &&
                            i + 1 < grid.nx && j + 1 < grid.ny;
            bulk(i, j) = in;
            nb += in ? 1 : 0;
        }
    gf::require(nb > 0, "no bulk points");

    // per point: the block standard error of each residual component
    const double B = static_cast<double>(o.blocks);
    Arr se[2], se_means[2];
    for (int c = 0; c < 2; ++c) {
        Arr m = zero, m2 = zero, mm = zero, mm2 = zero;
        for (const auto& tb : TB) {
            m += tb.res[c];
            m2 += tb.res[c].square();
            mm += tb.res_means[c];
            mm2 += tb.res_means[c].square();
        }
        m /= B;
        mm /= B;
        // (scalar lambdas: GCC 12 warns falsely inside Eigen's AVX-512 sqrt and max)
        const auto se_of = [B](double mean_sq, double sq_mean) {
            return std::sqrt(std::max(0.0, sq_mean - mean_sq) / (B - 1));
        };
        se[c] = m.square().binaryExpr(m2 / B, se_of);
        se_means[c] = mm.square().binaryExpr(mm2 / B, se_of);
    }
    auto bulk_mean = [&](const Arr& f) {
        double s = 0;
        for (int i = 0; i < grid.nx; ++i)
            for (int j = 0; j < grid.ny; ++j)
                if (bulk(i, j)) s += f(i, j);
        return s / static_cast<double>(nb);
    };
    auto hyp = [](const Arr& a, const Arr& b) { return Arr(a.binaryExpr(b, [](double x, double y) { return std::hypot(x, y); })); };
    auto mag = [&](const Arr (&v)[2]) { return hyp(v[0], v[1]); };
    const double g_mean = bulk_mean(phi);
    struct Row {
        const char* name;
        const Arr (*v)[2];
    };
    const Row rows[] = {{"|div sigma| (contact)", &T.div_s},
                        {"rho g = phi", &T.grav},
                        {"|div <M>|, M = phi v v - sigma_k", &T.div_m},
                        {"|div <phi v v>|", &T.div_f},
                        {"|div sigma_k|", &T.div_k},
                        {"|div (phi_bar v_bar v_bar)|", &T.div_mm},
                        {"|d_t <p>| (first to last frame)", &T.dtp},
                        {"|R| = |div(sigma + sigma_k) + rho g - div <phi v v>|", &T.res},
                        {"|R_means| (flux phi_bar v_bar v_bar, no sigma_k)", &T.res_means}};
    std::printf("\nlateral discharge: N = %zu discs, half_width %g, W = %g; frames every %lld steps from t = "
                "%.2f to %.2f (%zu frames, %d blocks); discharge rate %.1f bodies per time unit\n",
                o.n, o.half_width, o.W, static_cast<long long>(o.every), all.t0, all.t1, all.frames, o.blocks, rate);
    std::printf("grid %d x %d, spacing %g, w = %g; bulk: %zu points, mean phi %.3f\n", grid.nx, grid.ny, h, w, nb,
                g_mean);
    std::printf("\n%-55s %12s %10s\n", "term (bulk mean of the magnitude)", "value", "/ rho g");
    for (const Row& r : rows) {
        const double v = bulk_mean(mag(*r.v));
        std::printf("%-55s %12.5f %10.4f\n", r.name, v, v / g_mean);
    }
    const Arr se_mag = hyp(se[0], se[1]);
    const Arr se_mag_means = hyp(se_means[0], se_means[1]);
    std::printf("%-55s %12.5f %10.4f\n", "block standard error of R per point, |(se_x, se_y)|", bulk_mean(se_mag),
                bulk_mean(se_mag) / g_mean);
    std::printf("%-55s %12.5f %10.4f\n", "block standard error of R_means per point", bulk_mean(se_mag_means),
                bulk_mean(se_mag_means) / g_mean);
    // if R is noise only, R_i / se_i is Student's t with nu = B - 1: <t^2> = nu / (nu - 2), and P(|t| < 2)
    const double nu = B - 1;
    const double t_z2 = nu > 2 ? nu / (nu - 2) : INFINITY;
    double t_p2 = 0;
    {
        const double c0 = std::exp(std::lgamma((nu + 1) / 2) - std::lgamma(nu / 2)) / std::sqrt(nu * std::numbers::pi);
        const int steps = 20000;
        for (int k = 0; k < steps; ++k) {  // midpoint rule on [-2, 2]
            const double t = -2 + 4 * (k + 0.5) / steps;
            t_p2 += c0 * std::pow(1 + t * t / nu, -(nu + 1) / 2) * 4.0 / steps;
        }
    }
    // chi^2 per component, and the signed bulk means with their block errors
    for (int variant = 0; variant < 2; ++variant) {
        const Arr(&r)[2] = variant == 0 ? T.res : T.res_means;
        const Arr(&s)[2] = variant == 0 ? se : se_means;
        double chi2 = 0;
        std::size_t within = 0, cnt = 0;
        for (int c = 0; c < 2; ++c)
            for (int i = 0; i < grid.nx; ++i)
                for (int j = 0; j < grid.ny; ++j)
                    if (bulk(i, j) && s[c](i, j) > 0) {
                        const double z = r[c](i, j) / s[c](i, j);
                        chi2 += z * z;
                        within += std::fabs(z) < 2 ? 1 : 0;
                        ++cnt;
                    }
        std::printf("%s: mean (R_i / se_i)^2 = %.2f over %zu components; |R_i| < 2 se_i at %.1f %%  (pure noise: "
                    "R_i / se_i is Student's t with B - 1 = %d degrees of freedom: %.2f and %.1f %%)\n",
                    variant == 0 ? "R" : "R_means", chi2 / static_cast<double>(cnt), cnt,
                    100.0 * static_cast<double>(within) / static_cast<double>(cnt), o.blocks - 1, t_z2, 100 * t_p2);
        for (int c = 0; c < 2; ++c) {
            std::vector<double> bm;
            for (const auto& tb : TB) bm.push_back(bulk_mean(variant == 0 ? tb.res[c] : tb.res_means[c]));
            double m = 0, m2 = 0;
            for (double x : bm) m += x / B;
            for (double x : bm) m2 += (x - m) * (x - m);
            const double e = std::sqrt(m2 / (B - 1) / B);
            std::printf("    bulk mean of %s_%c = %+.5f (whole run %+.5f) +- %.5f (block s.e.) = %+.4f rho g\n",
                        variant == 0 ? "R" : "R_means", c == 0 ? 'x' : 'y', m, bulk_mean(r[c]), e, m / g_mean);
        }
    }

    // per block: the bulk means of R_y, of d_t <p_y> (the block's last frame minus its first, over the
    // block's time) and of v_y: is the bulk mean of R the plug's acceleration?
    {
        std::printf("\nper block, bulk means:        R_x       R_y   d_t p_x   d_t p_y  R_y - d_t p_y   v_y\n");
        std::vector<double> ry, ryd;
        for (std::size_t k = 0; k < TB.size(); ++k) {
            const Block& b = blocks[k];
            const Arr vy = b.mean(q_py).binaryExpr(b.mean(q_phi), [](double q, double f) { return f > 1e-12 ? q / f : 0.0; });
            const double r_y = bulk_mean(TB[k].res[1]), d_y = bulk_mean(TB[k].dtp[1]);
            ry.push_back(r_y);
            ryd.push_back(r_y - d_y);
            std::printf("  block %zu (t %5.2f .. %5.2f)  %+8.4f  %+8.4f  %+8.4f  %+8.4f  %+13.4f  %+7.4f\n", k, b.t0, b.t1,
                        bulk_mean(TB[k].res[0]), r_y, bulk_mean(TB[k].dtp[0]), d_y, r_y - d_y, bulk_mean(vy));
        }
        auto mean_se = [&](const std::vector<double>& v) {
            double m = 0, m2 = 0;
            for (double x : v) m += x / B;
            for (double x : v) m2 += (x - m) * (x - m);
            return std::pair{m, std::sqrt(m2 / (B - 1) / B)};
        };
        const auto [m1, e1] = mean_se(ry);
        const auto [m2, e2] = mean_se(ryd);
        std::printf("  R_y %+.4f +- %.4f (%+.4f rho g); R_y - d_t p_y %+.4f +- %.4f (%+.4f rho g)\n", m1, e1,
                    m1 / g_mean, m2, e2, m2 / g_mean);
    }

    // the finite-difference error: the same frames' fields on the finer grid, at the common points
    Arr rf[2] = {zero, zero}, sf[2] = {zero, zero};
    if (check) {
        const Terms F = terms_of(fine, o.check_spacing);
        for (int c = 0; c < 2; ++c)
            for (int i = 0; i < grid.nx; ++i)
                for (int j = 0; j < grid.ny; ++j) {
                    rf[c](i, j) = F.res[c](ratio * i, ratio * j);
                    sf[c](i, j) = F.div_s[c](ratio * i, ratio * j);
                }
        const Arr dr[2] = {T.res[0] - rf[0], T.res[1] - rf[1]}, ds[2] = {T.div_s[0] - sf[0], T.div_s[1] - sf[1]};
        std::printf("\nfinite differences, the same %zu frames on a grid of spacing %g (at the %zu common bulk points):\n",
                    fine.frames, o.check_spacing, nb);
        std::printf("%-55s %12.5f %10.4f\n", "|R| at the finer spacing", bulk_mean(mag(rf)), bulk_mean(mag(rf)) / g_mean);
        std::printf("%-55s %12.5f %10.4f\n", "|div sigma(h) - div sigma(h_fine)|", bulk_mean(mag(ds)),
                    bulk_mean(mag(ds)) / g_mean);
        std::printf("%-55s %12.5f %10.4f\n", "|R(h) - R(h_fine)| (finite-difference error only)", bulk_mean(mag(dr)),
                    bulk_mean(mag(dr)) / g_mean);
        const double q = static_cast<double>(ratio * ratio);
        std::printf("%-55s %12.5f %10.4f\n", "  Richardson: FD error of R at h ~ q/(q-1) x that", q / (q - 1) * bulk_mean(mag(dr)),
                    q / (q - 1) * bulk_mean(mag(dr)) / g_mean);
        for (int c = 0; c < 2; ++c)
            std::printf("    bulk mean of R_%c at the finer spacing %+.5f (at h %+.5f)\n", c == 0 ? 'x' : 'y',
                        bulk_mean(rf[c]), bulk_mean(T.res[c]));
    }

    // the CSV
    fs::create_directories(o.out);
    const std::string path = (fs::path(o.out) / "residual.csv").string();
    std::ofstream os(path);
    gf::require(static_cast<bool>(os), "cannot open ", path);
    os << "x,y,bulk,phi,vx,vy,div_sigma_x,div_sigma_y,rho_g_y,div_M_x,div_M_y,div_phivv_x,div_phivv_y,div_sigmak_x,"
          "div_sigmak_y,div_means_x,div_means_y,dtp_x,dtp_y,R_x,R_y,se_x,se_y,R_means_x,R_means_y,se_means_x,"
          "se_means_y,R_fine_x,R_fine_y\n";
    os.precision(9);
    const Arr px = all.mean(q_px), py = all.mean(q_py);
    for (int j = 0; j < grid.ny; ++j)
        for (int i = 0; i < grid.nx; ++i) {
            const double ph = phi(i, j);
            os << grid.x(i) << ',' << grid.y(j) << ',' << (bulk(i, j) ? 1 : 0) << ',' << ph << ','
               << (ph > 0 ? px(i, j) / ph : 0.0) << ',' << (ph > 0 ? py(i, j) / ph : 0.0) << ',' << T.div_s[0](i, j)
               << ',' << T.div_s[1](i, j) << ',' << T.grav[1](i, j) << ',' << T.div_m[0](i, j) << ','
               << T.div_m[1](i, j) << ',' << T.div_f[0](i, j) << ',' << T.div_f[1](i, j) << ',' << T.div_k[0](i, j)
               << ',' << T.div_k[1](i, j) << ',' << T.div_mm[0](i, j) << ',' << T.div_mm[1](i, j) << ','
               << T.dtp[0](i, j) << ',' << T.dtp[1](i, j) << ',' << T.res[0](i, j) << ',' << T.res[1](i, j) << ','
               << se[0](i, j) << ',' << se[1](i, j) << ',' << T.res_means[0](i, j) << ',' << T.res_means[1](i, j)
               << ',' << se_means[0](i, j) << ',' << se_means[1](i, j) << ',' << rf[0](i, j) << ','
               << rf[1](i, j) << '\n';
        }
    gf::require(static_cast<bool>(os), "writing ", path, " failed");
    std::printf("\nwrote %s; %.0f s wall in all\n", path.c_str(), seconds_since(t_start));
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "momentum_balance: %s\n", e.what());
    return 1;
}
