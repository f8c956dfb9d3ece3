// Long runs, with the energy measured here from the state, not from the
// guard's bookkeeping: a settled bed of discs stays put and its energy never
// grows; a discharge with reinsertion keeps N and the mass, never lets a
// circle through a wall, and its energy stays below what it started with
// plus what reinsertion added; and a frictionless, undamped discharge
// conserves its energy between reinsertions to velocity Verlet's error.
// In the default test set (CTest `stability_run`: 2 x 10^5 steps of each
// scene); `stability_long` (label `long`, `ctest --preset long`) runs the
// same with 10^6 steps (the first argument after `--`).
#define BOOST_TEST_MODULE stability_run
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include <grainflow/boundary/silos.hpp>

#include "scenes.hpp"
#include "support.hpp"

using namespace stab;

namespace {

/// Steps of each run: the first argument after `--`, else 2 x 10^5.
std::int64_t steps_asked() {
    const auto& m = boost::unit_test::framework::master_test_suite();
    return m.argc > 1 ? std::stoll(m.argv[1]) : 200000;
}

template <class Sim>
std::pair<double, double> centre_of_mass(const Sim& sim) {
    double m = 0, x = 0, y = 0;
    for (std::size_t b = 0; b < sim.size(); ++b) {
        m += sim.bodies().mass[b];
        x += sim.bodies().mass[b] * sim.bodies().x[b];
        y += sim.bodies().mass[b] * sim.bodies().y[b];
    }
    return {x / m, y / m};
}

/// The total energy of a scene of discs, written here from docs/physics.md:
/// kinetic (translation and spin) + gravitational (M g y) + the Hertz normal
/// springs' (2/5) K_n sqrt(R_eff) delta^(5/2) over every touching pair
/// (brute force over the discs) and every touching disc-wall contact (the
/// segments; R_eff = R); the tangential springs are left out (the
/// frictionless scene has none; the others are bounded one-sidedly).
struct Energy {
    double kinetic = 0, potential = 0, elastic = 0;
    double total() const { return kinetic + potential + elastic; }
};
template <class Sim>
Energy energy_of(const Sim& sim, double k_n) {
    const gf::Bodies& b = sim.bodies();
    const double g = sim.def().gravity;
    Energy e;
    for (std::size_t i = 0; i < b.size(); ++i) {
        e.kinetic += 0.5 * b.mass[i] * (b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i]) + 0.5 * b.inertia[i] * b.omega[i] * b.omega[i];
        e.potential += b.mass[i] * g * b.y[i];
    }
    auto spring = [&](double delta, double r_eff) { return 0.4 * k_n * std::sqrt(r_eff) * std::pow(delta, 2.5); };
    for (std::size_t i = 0; i < b.size(); ++i) {
        for (std::size_t j = i + 1; j < b.size(); ++j) {
            const double dx = b.x[i] - b.x[j], dy = b.y[i] - b.y[j], rs = b.radius[i] + b.radius[j];
            if (dx * dx + dy * dy >= rs * rs) continue;
            e.elastic += spring(rs - std::sqrt(dx * dx + dy * dy), b.radius[i] * b.radius[j] / rs);
        }
        for (const gf::geometry::Segment& s : sim.boundary().segments()) {
            const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
            const double t = std::clamp(((b.x[i] - s.x0) * ex + (b.y[i] - s.y0) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
            const double dist = std::hypot(b.x[i] - (s.x0 + t * ex), b.y[i] - (s.y0 + t * ey));
            if (dist < b.radius[i]) e.elastic += spring(b.radius[i] - dist, b.radius[i]);
        }
    }
    return e;
}

/// Samples every step, before the after-step (simulation.hpp): whether a
/// disc is wholly beyond the orifice wall (x - R >= half_width: it leaves in
/// this step's after-step), and if so the energy of the state then, so that
/// the test, after the step, has the energy reinsertion added as the
/// difference of the states' energies on either side of the after-step.
///   With `frictionless` (no damping, no friction: a contact's force is
/// Hertz's normal spring alone) it also works out the energy of the stale
/// half kick: the step's forces are kept for the first half kick of the
/// next step (velocity Verlet), and the after-step moves a leaving disc
/// without taking its contact forces off the discs it touched, so a disc
/// still inside that touched a leaving one gets, in the next step, half a
/// kick F dt / 2 from a partner that is no longer there (measured: 4 such
/// contacts in 166 exits of the undamped discharge, -0.08 to -1.2 each, the
/// whole of the energy budget's residual beyond Verlet's error). Its
/// energy: the kinetic energy of that disc's half kick with its stored
/// force, minus that with the stored force less the leaving partner's
/// Hertz force (written here), both from the state at the sample.
struct ReinsertionLedger {
    double half_width = 0, k_n = 0;
    bool frictionless = false;
    std::int64_t sample_every() const { return 1; }
    bool leaving = false;
    Energy before{};    ///< the state's energy at the sample, when a disc is leaving
    double stale = 0;   ///< the stale half kicks' energy so far (frictionless only)
    int stale_contacts = 0;
    template <class S>
    void sample(const S& sim) {
        leaving = false;
        const gf::Bodies& b = sim.bodies();
        auto out = [&](std::size_t i) { return b.x[i] - b.radius[i] >= half_width; };
        for (std::size_t i = 0; i < b.size() && !leaving; ++i) leaving = out(i);
        if (!leaving) return;
        before = energy_of(sim, k_n);
        if (!frictionless) return;
        const double half = 0.5 * sim.def().dt;
        for (std::size_t j = 0; j < b.size(); ++j) {
            if (out(j)) continue;
            double gx = 0, gy = 0;  // the force on j of the leaving discs it touches
            for (std::size_t i = 0; i < b.size(); ++i) {
                if (!out(i)) continue;
                const double dx = b.x[j] - b.x[i], dy = b.y[j] - b.y[i], rs = b.radius[i] + b.radius[j];
                const double d = std::hypot(dx, dy);
                if (d >= rs) continue;
                const double delta = rs - d, f = k_n * std::sqrt(b.radius[i] * b.radius[j] / rs * delta) * delta;
                gx += f * dx / d;
                gy += f * dy / d;
                ++stale_contacts;
            }
            if (gx == 0 && gy == 0) continue;
            const double m = b.mass[j];
            const double ax = b.vx[j] + half * b.fx[j] / m, ay = b.vy[j] + half * b.fy[j] / m;
            const double cx = ax - half * gx / m, cy = ay - half * gy / m;
            stale += 0.5 * m * (ax * ax + ay * ay) - 0.5 * m * (cx * cx + cy * cy);
        }
    }
};

using Silo = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice, ReinsertionLedger>;

/// What a discharge run measured.
struct DischargeRun {
    std::size_t discharged = 0;
    double added = 0;             ///< the energy reinsertion added, from the ledger
    double added_kp = 0;          ///< of which kinetic and gravitational (what the guard counts)
    double guard_added = 0;       ///< the guard's own tally, for comparison
    double stale = 0;             ///< the stale half kicks' energy (frictionless: ReinsertionLedger)
    int stale_contacts = 0;
    double worst_excess = -1e300; ///< max of E(t) - E(0) - added(t) over the samples
    double worst_abs = 0;         ///< max of |E(t) - E(0) - added(t)|
    double ke_max = 0;            ///< largest kinetic energy seen
    double deepest_wall = 0;      ///< deepest overlap of a disc with a wall segment, / R
    bool inside = true, mass_kept = true, count_kept = true;
};

/// 300 discs poured into a silo 20 wide (LateralOrifice, W = 8 from 3.5 up)
/// with the law `law`, settled (damped) or fallen (undamped), opened, then
/// `steps` steps with reinsertion, sampled every 1000 steps; the budget's
/// residual is E(t) - E(0) - added(t) - stale(t). At every
/// sample, every disc is inside: its centre within the container, or beyond
/// the orifice wall's line only between the orifice's edges (a disc rounds
/// an edge there, so to within its radius of them); and no disc overlaps a
/// wall segment by more than 0.1 of its radius (from either side: a disc
/// through a wall would first overlap it by its radius).
DischargeRun discharge(const gf::contact::HertzHistory& law, bool settle, std::int64_t steps) {
    gf::boundary::LateralOrifice::Def ld;
    ld.half_width = 10;
    ld.wall_height = 150;
    ld.width = 8;
    Silo sim({}, {}, law, gf::boundary::LateralOrifice(ld), disc_fill(300, 9.8, 80, 11),
             ReinsertionLedger{.half_width = ld.half_width, .k_n = law.params.k_n,
                               .frictionless = law.params.mu == 0 && law.params.gamma_n == 0 && law.params.gamma_t == 0,
                               .leaving = false, .before = {}, .stale = 0, .stale_contacts = 0});
    if (settle)
        sim.run_until_settled(1e-4, 60.0, 2000, 2.0);
    else
        sim.run(60000);  // 6 time units: the pour has landed, and bounces
    sim.open_orifices();
    DischargeRun r;
    const std::size_t n = sim.size();
    double mass = 0;
    for (double m : sim.bodies().mass) mass += m;
    const double e0 = energy_of(sim, law.params.k_n).total(), guard0 = sim.energy_guard().total_gain;
    for (std::int64_t s = 0; s < steps; ++s) {
        const std::size_t before = sim.discharges().size();
        sim.step();
        if (sim.discharges().size() != before) {
            const ReinsertionLedger& l = sim.observer<ReinsertionLedger>();
            BOOST_TEST_REQUIRE(l.leaving);  // the state showed it leaving
            const Energy after = energy_of(sim, law.params.k_n);
            r.added += after.total() - l.before.total();
            r.added_kp += after.kinetic + after.potential - l.before.kinetic - l.before.potential;
        } else {
            BOOST_TEST_REQUIRE(!sim.observer<ReinsertionLedger>().leaving);  // and only then
        }
        if ((s + 1) % 1000 != 0) continue;
        const Energy e = energy_of(sim, law.params.k_n);
        const double residual = e.total() - e0 - r.added - sim.observer<ReinsertionLedger>().stale;
        r.worst_excess = std::max(r.worst_excess, residual);
        r.worst_abs = std::max(r.worst_abs, std::fabs(residual));
        r.ke_max = std::max(r.ke_max, e.kinetic);
        const gf::Bodies& b = sim.bodies();
        const double top = ld.bottom + ld.width;
        double m = 0;
        for (std::size_t i = 0; i < b.size(); ++i) {
            const double x = b.x[i], y = b.y[i], R = b.radius[i];
            const bool in_box = std::fabs(x) <= ld.half_width && y >= 0 && y <= ld.wall_height;
            const bool in_orifice = x > ld.half_width && y >= ld.bottom - R && y <= top + R;
            r.inside = r.inside && (in_box || in_orifice);
            for (const gf::geometry::Segment& sg : sim.boundary().segments()) {
                const double ex = sg.x1 - sg.x0, ey = sg.y1 - sg.y0;
                const double t = std::clamp(((x - sg.x0) * ex + (y - sg.y0) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
                r.deepest_wall = std::max(r.deepest_wall, 1 - std::hypot(x - (sg.x0 + t * ex), y - (sg.y0 + t * ey)) / R);
            }
            m += b.mass[i];
        }
        r.count_kept = r.count_kept && sim.size() == n;
        r.mass_kept = r.mass_kept && m == mass;  // one mass for all discs: any order of the sum gives the same
    }
    r.discharged = sim.discharges().size();
    r.guard_added = sim.energy_guard().total_gain - guard0;
    r.stale = sim.observer<ReinsertionLedger>().stale;
    r.stale_contacts = sim.observer<ReinsertionLedger>().stale_contacts;
    return r;
}

}  // namespace

// 200 discs settled to 1e-6 M g d per body in a box 20 wide, then 2 x 10^5
// steps (20 time units; 10^6 with `stability_long`). Bounds: the centre of
// mass moves less than 1e-3 d (a bed at rest settles further only by creep
// of its contacts: the residual kinetic energy, 1e-6 M g d per body, is a
// velocity of 1.4e-3 sqrt(g d), and it decays); the total energy (kinetic +
// gravitational + elastic, energy_of) never exceeds its value at the start
// by more than 1e-9 of the bed's elastic energy (damped contacts only lose
// energy; the allowance is round-off and the sampled Verlet error of a bed
// at rest); kinetic energy per body stays below the start's. Bugs: a slow
// instability (a contact that pumps energy at rest, a creeping history
// spring), a drift of the integrator.
BOOST_AUTO_TEST_CASE(settled_bed_stays_put) {
    const std::int64_t steps = steps_asked();
    const gf::contact::HertzHistory law;
    DiscBox sim({}, {}, law, gf::boundary::Box(gf::boundary::Rect{-10, 10, 0, 60}), disc_fill(200, 10, 40, 9));
    sim.run_until_settled(1e-6, 100.0, 2000, 2.0);
    const auto [x0, y0] = centre_of_mass(sim);
    const Energy start = energy_of(sim, law.params.k_n);
    const double ke0 = sim.kinetic_energy_per_body();
    double growth = -1e300, drift = 0, ke_max = 0;
    for (std::int64_t k = 0; k < steps / 1000; ++k) {
        sim.run(1000);
        growth = std::max(growth, energy_of(sim, law.params.k_n).total() - start.total());
        const auto [x, y] = centre_of_mass(sim);
        drift = std::max(drift, std::hypot(x - x0, y - y0));
        ke_max = std::max(ke_max, sim.kinetic_energy_per_body());
    }
    BOOST_TEST_MESSAGE("settled bed, " << sim.step_count() << " steps in all: centre of mass moved at most " << drift
                                       << " d; largest energy growth " << growth << " (elastic energy "
                                       << start.elastic << "); KE per body at most " << ke_max << " (start " << ke0
                                       << ")");
    BOOST_TEST(sim.step_count() >= steps);
    BOOST_TEST(drift < 1e-3);
    BOOST_TEST(growth < 1e-9 * start.elastic);
    BOOST_TEST(ke_max <= ke0);
}

// 300 discs with the study's law in a silo 20 wide, W = 8 lateral orifice,
// settled, opened, then 2 x 10^5 steps with reinsertion (10^6 with
// `stability_long`). N and the mass are constant (exactly: bodies are moved,
// never made or lost); every disc is inside at every sample, to the geometry
// (discharge()'s comment; the bound before allowed 2 d past the walls); no
// disc overlaps a wall by 0.1 of its radius (measured 0.006 in the log: the
// static bed overlaps by 0.003, impacts from the band by 0.015,
// tests/stability/hard_scenes.cpp). The energy, from the state (energy_of),
// is at every sample at most its value at the opening plus what reinsertion
// added (the ledger: the energy of the states on either side of each
// after-step that moved a body), with 1e-6 of the added energy as allowance
// for Verlet's error (measured: the energy stays below the budget by the
// dissipation, 0.3 and more). The guard's own tally counts each moved
// body's kinetic and gravitational energy: it equals the ledger's kinetic
// and gravitational part to 1e-9 (round-off of differences of sums of 300
// energies of about 60 each, 1e-12 relative; a leaving disc's elastic
// energy, which vanishes with it, is in the ledger and not in the tally:
// the guard's budget is then the larger by it, on the safe side).
// Bugs: a leak (a body through a wall or a corner), reinsertion that changes
// the mass or the count, energy from nowhere in a long flow, a guard whose
// tally is not what reinsertion moved.
BOOST_AUTO_TEST_CASE(discharge_keeps_its_bodies_and_its_energy_budget) {
    const DischargeRun r = discharge(gf::contact::HertzHistory{}, true, steps_asked());
    BOOST_TEST_MESSAGE("discharge: " << r.discharged << " discharged and reinserted; reinsertion added " << r.added
                                     << " (kinetic and gravitational " << r.added_kp << ", the guard's tally "
                                     << r.guard_added << "); energy above the budget at worst " << r.worst_excess
                                     << "; deepest wall overlap " << r.deepest_wall << " of a radius; largest KE "
                                     << r.ke_max);
    BOOST_TEST(r.count_kept);
    BOOST_TEST(r.mass_kept);
    BOOST_TEST(r.inside);
    BOOST_TEST(r.deepest_wall < 0.1);
    BOOST_TEST(r.discharged > 20u);
    BOOST_TEST(r.worst_excess <= 1e-6 * r.added);
    BOOST_TEST(r.guard_added == r.added_kp, boost::test_tools::tolerance(1e-9));
}

// The same silo and fill, frictionless and undamped (mu = 0, gamma_n =
// gamma_t = 0): the forces are Hertz's normal springs alone, so between
// reinsertions E = kinetic + gravitational + elastic is conserved, to
// velocity Verlet's error, and at every sample E(t) = E(0) + what
// reinsertion added (the ledger) + the stale half kicks' energy
// (ReinsertionLedger's comment): a conservation law over the whole run,
// measured from the state. The bound: 1e-4 of the largest kinetic energy (a
// single collision's error is 6e-5 to 2e-4 of its impact energy at dt =
// 1e-4, and those of many collisions do not accumulate:
// tests/stability/energy.cpp, docs/accuracy.md; measured in the log). The
// guard's tally against the ledger's kinetic and gravitational part as
// above. Bugs: energy from nowhere or lost in a flow (a wrong wall force at
// the orifice's edges, a reinsertion that leaves a spring or a velocity
// behind), a ledger or a tally that misses an exit.
BOOST_AUTO_TEST_CASE(frictionless_undamped_discharge_conserves_energy) {
    gf::contact::HertzHistory law;
    law.params.mu = 0;
    law.params.gamma_n = law.params.gamma_t = 0;
    const DischargeRun r = discharge(law, false, steps_asked());
    BOOST_TEST_MESSAGE("undamped discharge: " << r.discharged << " discharged and reinserted; reinsertion added "
                                              << r.added << " (kinetic and gravitational " << r.added_kp
                                              << ", the guard's tally " << r.guard_added << "); stale half kicks "
                                              << r.stale << " (" << r.stale_contacts << " contacts); |E - E0 - added - stale| at most "
                                              << r.worst_abs << " (" << r.worst_abs / r.ke_max
                                              << " of the largest kinetic energy " << r.ke_max
                                              << "); deepest wall overlap " << r.deepest_wall);
    BOOST_TEST(r.count_kept);
    BOOST_TEST(r.mass_kept);
    BOOST_TEST(r.inside);
    BOOST_TEST(r.deepest_wall < 0.1);
    BOOST_TEST(r.discharged > 20u);
    BOOST_TEST(r.worst_abs <= 1e-4 * r.ke_max);
    BOOST_TEST(r.guard_added == r.added_kp, boost::test_tools::tolerance(1e-9));
}
