// 2000 discs poured into a closed box settle under gravity: the walls carry the
// bed's weight, and nothing is left outside the box (the foundation issue's
// integration test).
#define BOOST_TEST_MODULE settle
#include <algorithm>
#include <cmath>
#include <numbers>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;

namespace {
/// Vertical force of the walls on the discs, recomputed here from the state
/// (positions, velocities, the tangential springs of the wall list) with the
/// law of docs/physics.md, "Contact law", written out, not read from the force arrays:
/// normal F_n = sqrt(R delta)(K_n delta - M gamma_n v_n) along n, tangential
/// F_t = -sqrt(R delta)(K_t xi + M gamma_t v_t) capped at mu |F_n|.
struct WallLoad {
    double base = 0;  ///< the base segment (wall id 0): normal + tangential
    double sides = 0; ///< the two side walls (ids 1, 3): their friction holds part of the bed
    double top = 0;   ///< the lid (id 2): nobody should touch it
};
WallLoad wall_load(const Sim& sim) {
    const gf::Bodies& B = sim.bodies();
    const auto& W = sim.wall_list();
    const auto& segs = sim.boundary().segments();
    const auto& p = sim.law().params;
    WallLoad load;
    for (std::size_t k = 0; k < W.size(); ++k) {
        const auto i = static_cast<std::size_t>(W.a[k]);
        const gf::geometry::Segment& s = segs[static_cast<std::size_t>(W.b[k])];
        // closest point of the segment to the centre
        const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
        const double t = std::clamp(((B.x[i] - s.x0) * ex + (B.y[i] - s.y0) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
        const double rx = B.x[i] - (s.x0 + t * ex), ry = B.y[i] - (s.y0 + t * ey);
        const double dist = std::hypot(rx, ry), r = B.radius[i], m = B.mass[i];
        const double delta = r - dist;
        if (delta <= 0) continue;
        const double nx = rx / dist, ny = ry / dist;
        const double vn = B.vx[i] * nx + B.vy[i] * ny;
        // velocity of the contact point c - r n: v + w (perp of -r n) = v + r w (ny, -nx); tangential part
        const double vtx = B.vx[i] - vn * nx + r * B.omega[i] * ny, vty = B.vy[i] - vn * ny - r * B.omega[i] * nx;
        const double h = std::sqrt(r * delta);
        const double fn = h * (p.k_n * delta - m * p.gamma_n * vn);
        double ftx = -h * (p.k_t * W.history[0][k] + m * p.gamma_t * vtx);
        double fty = -h * (p.k_t * W.history[1][k] + m * p.gamma_t * vty);
        const double ft = std::hypot(ftx, fty), cap = p.mu * std::fabs(fn);
        if (ft > cap) {
            ftx *= cap / ft;
            fty *= cap / ft;
        }
        const double fy = fn * ny + fty;
        if (s.wall_id == 0)
            load.base += fy;
        else if (s.wall_id == 2)
            load.top += fy;
        else
            load.sides += fy;
    }
    return load;
}
}  // namespace

BOOST_AUTO_TEST_CASE(two_thousand_discs_settle_inside_the_box) {
    gf::shape::Disc shape;
    gf::fill::FillDef fill;
    fill.count = 2000;
    fill.gap = 0.3;  // a loose pour: the bed falls about half its height
    fill.seed = 11;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    const double width = 40, h = gf::fill::lattice_height(shape, width, fill.count, 0.0, fill.gap);
    fill.region = {-20, 20, 0, h};
    Sim sim({}, shape, {}, gf::boundary::Box({-20, 20, 0, h + 1}), gf::fill::place(shape, fill));
    const double threshold = 1e-6;
    const std::int64_t steps = sim.run_until_settled(threshold, 100.0, 1000);
    const auto bed = gf::fill::bed_stats(sim);
    BOOST_TEST_MESSAGE("settled in " << steps << " steps, bed height " << bed.height << ", area fraction "
                                     << bed.area_fraction);

    // ---- the walls carry the bed's weight ------------------------------------
    // Newton for the whole bed (pair forces cancel): sum of the wall forces
    // - M_tot g = dP_y/dt. Averaged over a window of T time units, every step,
    // mean(wall force) - M_tot g = (P_y(T) - P_y(0)) / T (velocity Verlet's
    // impulse per step is dt times the mean of the forces at its two ends: exact
    // up to the window's two half-steps, ~1e-8 of the weight here). With e the
    // kinetic energy per body in M g d, |P_y| <= sum M |v| <= N M sqrt(2 e g d)
    // (Cauchy-Schwarz), so |mean/(N M g) - 1| <= 2 sqrt(2 e_max / (g d)) / (g T)
    // = 2.8e-3 for e_max = 1e-6 and T = 1: the tolerance follows from the
    // residual kinetic energy, nothing else (measured, this build: 6.1e-4;
    // instantaneous imbalance at the end of the settling 2.0e-3).
    // The weight is N pi/2 g from docs/physics.md, not the masses the library
    // stores. The side walls hold part of the bed by friction (Janssen; the
    // bed is 2.4 widths high): measured 14.6 % on the side walls, 85.5 % on the base.
    // Bug it catches: a wall force that is not the law at the state (a wrong
    // stiffness or R_eff for walls: the bed then rests at another overlap, and the
    // law at that overlap does not carry M g; walls missed by the wall list, whose
    // weight then goes nowhere), a wrong body mass or gravity, a bed not at rest.
    const auto n = static_cast<double>(sim.size());
    const double g = sim.def().gravity, weight = n * std::numbers::pi / 2 * g;
    const double window = 1.0;
    const auto window_steps = static_cast<std::int64_t>(std::llround(window / sim.def().dt));
    auto momentum_y = [&] {
        double p = 0;
        for (std::size_t b = 0; b < sim.size(); ++b) p += sim.bodies().mass[b] * sim.bodies().vy[b];
        return p;
    };
    const WallLoad now = wall_load(sim);
    const double p0 = momentum_y();
    double base = 0, sides = 0, top = 0, e_max = sim.kinetic_energy_per_body();
    WallLoad l = now;
    for (std::int64_t s = 0; s < window_steps; ++s) {
        sim.step();
        l = wall_load(sim);
        base += l.base / static_cast<double>(window_steps);
        sides += l.sides / static_cast<double>(window_steps);
        top = std::max(top, std::fabs(l.top));
        e_max = std::max(e_max, sim.kinetic_energy_per_body());
    }
    const double dp = momentum_y() - p0;
    const double imbalance = (base + sides) / weight - 1;
    const double bound = 2 * std::sqrt(2 * e_max / g) / (g * window);
    BOOST_TEST_MESSAGE("walls over " << window << " time units: base " << base / weight << ", side walls "
                                     << sides / weight << " of the weight; (base + sides)/weight - 1 = " << imbalance
                                     << " (bound " << bound << " from e_max = " << e_max << "; dP_y/T/weight = "
                                     << dp / window / weight << "); at the end of settling "
                                     << (now.base + now.sides) / weight - 1);
    BOOST_REQUIRE(e_max < 2 * threshold);  // at rest; the bound above is only as good as this
    BOOST_TEST(std::fabs(imbalance) < bound);
    BOOST_TEST(top == 0.0);  // nobody reaches the lid
    // both walls and base carry load: the base most of it, the side walls by
    // friction a part, never more than the whole
    BOOST_TEST(base > 0.5 * weight);
    BOOST_TEST(sides > 0.0);
    // the recomputed forces are the forces the library applied: their mean is
    // the momentum change up to the window's two half-step end terms,
    // (F(0) + F(T) - 2 M g) dt / (2 T) at most (measured: 3.7e-8 of the
    // weight, the end terms' bound 2.3e-7). Tolerance: twice those end terms.
    // Catches the test's law drifting from the library's (the balance above
    // would then test the test), e.g. a wall damping with another m_eff.
    const double ends = (std::fabs(now.base + now.sides - weight) + std::fabs(l.base + l.sides - weight)) *
                        sim.def().dt / (2 * window);
    BOOST_TEST_MESSAGE("mean wall force - weight - dP_y/T = " << (base + sides - weight) - dp / window
                                                              << " (end terms " << ends << ")");
    BOOST_TEST(std::fabs((base + sides - weight) - dp / window) < 2 * ends);

    // ---- no circle outside the box -------------------------------------------
    // a resting circle overlaps a wall by the Hertz balance overlap (below 1e-3
    // here), nowhere near its radius
    const auto& B = sim.bodies();
    double worst_overlap = 0;
    for (std::size_t b = 0; b < B.size(); ++b) {
        BOOST_TEST(B.x[b] > -20.0);
        BOOST_TEST(B.x[b] < 20.0);
        BOOST_TEST(B.y[b] > 0.0);
        worst_overlap = std::max(
            {worst_overlap, -20.0 - (B.x[b] - B.radius[b]), (B.x[b] + B.radius[b]) - 20.0, -(B.y[b] - B.radius[b])});
    }
    BOOST_TEST(worst_overlap < 1e-2);
    // a settled bed of equal discs: random close packing in 2D lies near 0.82-0.84,
    // crystallised patches can reach 0.9: 0.75..0.91 excludes both a loose and an
    // overlapping bed
    BOOST_TEST(bed.area_fraction > 0.75);
    BOOST_TEST(bed.area_fraction < 0.91);
    // the bed cannot be higher than the pour, and must hold its own area:
    // 2000 pi/2 / 40 = 78.5 at area fraction 1
    BOOST_TEST(bed.height < h);
    BOOST_TEST(bed.height > 78.5);
}
