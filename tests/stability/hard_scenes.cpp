// Hard scenes that must stay stable and physical, with the guard on: a bed of
// very high friction (mu = 10) and of none, all dumbbells (X_db = 1), each
// settled and discharged through a lateral orifice; a column 130 diameters
// deep whose base overlaps are Hertz's for the weight it carries; discs
// dropped from high above onto a bed.
#define BOOST_TEST_MODULE stability_scenes
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include <grainflow/boundary/silos.hpp>

#include "scenes.hpp"
#include "support.hpp"

using namespace stab;
using gf::boundary::LateralOrifice;

namespace {

struct DischargeResult {
    std::int64_t settle_steps = 0;
    std::size_t discharged = 0;
    double max_overlap = 0;  ///< deepest contact during the discharge, fraction of the smaller radius
    double energy_gain = 0;  ///< what reinsertion added to the guard's budget
    double ledger_gain = 0;  ///< the same, worked out here from the state (ExitLedger)
    double ledger_scale = 0; ///< sum of the |terms| of ledger_gain (its round-off scale)
    double ke_max = 0;       ///< largest kinetic energy per body during the discharge [M g d]
    double v_max = 0;        ///< largest body speed seen (sampled every 100 steps)
    std::size_t n = 0, dumbbells = 0;
};

/// Samples every step, before the after-step (simulation.hpp): each body's
/// kinetic (translation and spin) and gravitational energy, by id, so that a
/// body's energy when it left is known (on_discharge reads it) and, after
/// the step, the energy it was given back on top.
struct ExitLedger {
    std::int64_t sample_every() const { return 1; }
    std::vector<double> energy;  ///< by body id, at the last sample
    std::vector<std::int64_t> left;
    std::vector<double> left_energy;
    template <class S>
    void sample(const S& sim) {
        const gf::Bodies& b = sim.bodies();
        energy.resize(b.size());
        for (std::size_t i = 0; i < b.size(); ++i)
            energy[static_cast<std::size_t>(b.id[i])] = body_energy(b, i, sim.def().gravity);
    }
    void on_discharge(const gf::DischargeEvent& e) {
        left.push_back(e.body);
        left_energy.push_back(energy[static_cast<std::size_t>(e.body)]);
    }
    static double body_energy(const gf::Bodies& b, std::size_t i, double g) {
        return 0.5 * b.mass[i] * (b.vx[i] * b.vx[i] + b.vy[i] * b.vy[i]) + 0.5 * b.inertia[i] * b.omega[i] * b.omega[i] +
               b.mass[i] * g * b.y[i];
    }
};

/// 400 bodies in a silo 20 wide (LateralOrifice, W = 8 from 3.5 up), random
/// fill, settled to 1e-4 M g d per body, opened, discharged for 10 time units
/// with reinsertion; the deepest overlap and the fastest body sampled every
/// 100 steps; the energy reinsertion gave, from the state: per body that
/// left, its kinetic and gravitational energy after the step (back on top)
/// minus that at the sample before the after-step (ExitLedger).
template <class Shape>
DischargeResult settle_and_discharge(const Shape& shape, double mu, double x_db) {
    using Sim = gf::Simulation<Shape, gf::contact::HertzHistory, LateralOrifice, ExitLedger>;
    gf::fill::FillDef fd;
    fd.region = {-9.8, 9.8, 0.2, 110};
    fd.count = 400;
    fd.dumbbell_fraction = x_db;
    fd.seed = 2;
    gf::contact::HertzHistory law;
    law.params.mu = mu;
    LateralOrifice::Def ld;
    ld.half_width = 10;
    ld.wall_height = 150;
    ld.width = 8;
    Sim sim({}, shape, law, LateralOrifice(ld), gf::fill::place(shape, fd), ExitLedger{});
    DischargeResult r;
    r.settle_steps = sim.run_until_settled(1e-4, 60.0, 2000, 2.0);
    sim.open_orifices();
    for (int k = 0; k < 1000; ++k) {
        for (int s = 0; s < 100; ++s) {
            sim.step();
            ExitLedger& l = const_cast<ExitLedger&>(sim.template observer<ExitLedger>());
            for (std::size_t e = 0; e < l.left.size(); ++e) {
                const double now = ExitLedger::body_energy(sim.bodies(), sim.index_of(l.left[e]), sim.def().gravity);
                r.ledger_gain += now - l.left_energy[e];
                r.ledger_scale += std::fabs(now) + std::fabs(l.left_energy[e]);
            }
            l.left.clear();
            l.left_energy.clear();
        }
        r.max_overlap = std::max(r.max_overlap, max_relative_overlap(sim));
        r.ke_max = std::max(r.ke_max, sim.kinetic_energy_per_body());
        for (std::size_t b = 0; b < sim.size(); ++b)
            r.v_max = std::max(r.v_max, std::hypot(sim.bodies().vx[b], sim.bodies().vy[b]));
    }
    r.discharged = sim.discharges().size();
    r.energy_gain = sim.energy_guard().total_gain;
    r.n = sim.size();
    for (auto k : sim.bodies().kind) r.dumbbells += k == static_cast<std::int8_t>(gf::BodyKind::dumbbell) ? 1 : 0;
    return r;
}

void report(const char* what, const DischargeResult& r) {
    BOOST_TEST_MESSAGE(what << ": settled in " << r.settle_steps << " steps, " << r.discharged
                            << " discharged in 10 time units, deepest overlap " << r.max_overlap
                            << " of a radius, fastest body " << r.v_max << ", largest KE per body " << r.ke_max
                            << " M g d, reinsertion gain " << r.energy_gain << " (from the state "
                            << r.ledger_gain << ")");
}

/// The deepest overlap, as a fraction of the circle radius R, that an impact
/// can reach in these scenes, from Hertz (docs/physics.md, "Contact law"):
/// a head-on collision of effective mass m_eff at relative speed v_rel
/// stores m_eff v_rel^2 / 2 = (2/5) K_n sqrt(R_eff) delta^(5/2) at its
/// deepest; with every body slower than v_max, m_eff v_rel^2 <= 2 M v_max^2
/// (two bodies of mass M head on at 2 v_max, m_eff = M / 2; a wall: M at
/// v_max), R_eff = R / 2 (two circles of radius R). A contact also carries
/// the bed's weight above it, at most the whole bed's N M g, whose Hertz
/// force adds to the impact's: delta^(3/2) <= delta_impact^(3/2) +
/// delta_static^(3/2). (Sampled every 100 steps, the speeds and overlaps are
/// both lower estimates; the falls from the band are the fastest motions.)
double hertz_bound(double v_max, double mass, double radius, std::size_t n) {
    const double k_n = 2e6, r_eff = radius / 2;
    const double impact = std::pow(5 * 2 * mass * v_max * v_max / (4 * k_n * std::sqrt(r_eff)), 0.4);
    const double stat = std::pow(static_cast<double>(n) * mass / (k_n * std::sqrt(r_eff)), 2.0 / 3.0);
    return std::pow(std::pow(impact, 1.5) + std::pow(stat, 1.5), 2.0 / 3.0) / radius;
}

/// The checks shared by the three discharges. The reinsertion gain: the
/// guard's tally against the state's (ExitLedger), to 1e-12 of the sum of
/// the terms' magnitudes (round-off of about 50 differences of energies of
/// about 70; measured 0: the guard sums the same terms in the same order). The deepest overlap: below
/// hertz_bound at the fastest speed seen (0.029 to 0.047 here), and below
/// 0.025 (the deepest over 12 fills of each scene was 0.0177, measured
/// outside the test with the project's flags: seeds 1 to 12 of the fill;
/// the bound before, 0.1, was 6 times that).
void check_discharge(const DischargeResult& r, double mass, double radius) {
    BOOST_TEST(r.n == 400u);
    BOOST_TEST(r.ledger_gain > 0);
    BOOST_TEST(std::fabs(r.energy_gain - r.ledger_gain) <= 1e-12 * r.ledger_scale);
    const double bound = hertz_bound(r.v_max, mass, radius, r.n);
    BOOST_TEST_MESSAGE("  deepest overlap " << r.max_overlap << " of a radius, Hertz's bound at the fastest speed "
                                            << bound << "; gain difference " << r.energy_gain - r.ledger_gain
                                            << " of a scale " << r.ledger_scale);
    BOOST_TEST(r.max_overlap < bound);
    BOOST_TEST(r.max_overlap < 0.025);
}

}  // namespace

// mu = 10 (twenty times the study's) and mu = 0: the bed settles (the
// tangential springs of mu = 10 store far more energy, which the energy guard
// counts, and must not mistake for energy from nowhere when they let go), and
// it discharges. Bounds: check_discharge (the reinsertion gain, the deepest
// overlap: a settled bed of this depth overlaps by about 0.003, the bodies
// falling from the band at up to 5 sqrt(g d) by about 0.015); the discharge
// in 10 units, measured over 12 fills (seeds 1 to 12, outside the test):
// 41 to 63 bodies at mu = 0 (mean 51), 11 to 29 at mu = 10 (mean 23), this
// fill (seed 2) 59 and 16; asserted at least 30 and 5, and more at mu = 0
// than at mu = 10 (by 13 to 43 in every one of the 12: friction slows the
// flow). The bugs: a guard that fires on a legitimate high-friction
// release, an instability of the Coulomb cap at large mu, a discharge that
// never starts or runs through an orifice narrower than asked, friction
// that does not act, a guard whose reinsertion tally is not the state's.
BOOST_AUTO_TEST_CASE(high_and_zero_friction_settle_and_discharge) {
    std::size_t count[2] = {0, 0};
    for (double mu : {10.0, 0.0}) {
        const DischargeResult r = settle_and_discharge(gf::shape::Disc{}, mu, 0.0);
        report(mu == 0 ? "discs, mu = 0" : "discs, mu = 10", r);
        check_discharge(r, std::numbers::pi / 2, std::numbers::sqrt2 / 2);
        BOOST_TEST(r.discharged >= (mu == 0 ? 30u : 5u));
        count[mu == 0 ? 1 : 0] = r.discharged;
    }
    BOOST_TEST(count[1] > count[0]);
}

// X_db = 1: 400 dumbbells (circle diameter 1) settle and discharge through W =
// 8 circle diameters (4 dumbbell lengths). check_discharge's bounds (the
// circles' radius 1/2, the body's mass pi/2), and every body is still a
// dumbbell (reinsertion keeps the kind). The discharge: measured over 12
// fills (seeds 1 to 12, outside the test) 1 to 14 bodies, this fill 10;
// in 3 of the 12 an arch forms after the first body (dumbbells through 4
// lengths clog), so at least one body leaving is what the spread allows
// (the bound before, more than 5, failed 5 of the 12 fills). The bug: the
// multi-circle path (axis rotation, force reduction) going unstable in a
// dense flow; a discharge that never starts.
BOOST_AUTO_TEST_CASE(all_dumbbells_settle_and_discharge) {
    const DischargeResult r = settle_and_discharge(gf::shape::Mixture{}, 0.5, 1.0);
    report("dumbbells, X_db = 1", r);
    check_discharge(r, std::numbers::pi / 2, 0.5);
    BOOST_TEST(r.dumbbells == 400u);
    BOOST_TEST(r.discharged >= 1u);
}

// A frictionless column six discs wide and 130 diameters deep (825 discs d =
// sqrt 2 started on a touching hexagonal lattice in a box 8.6 wide; measured:
// it does not stay a clean lattice, 5 discs end on the base). Frictionless
// side walls carry no weight, so the base's contacts carry all of it: the
// time average of their forces is N m g, to the change of the bed's momentum
// over the window (the column rings: its long compression modes are weakly
// damped by the pair damping, so it is measured over a window, not at rest).
// With n base contacts, the largest carries at least N m g / n at some sample:
// its overlap reaches at least Hertz's delta = (F / (K_n sqrt R))^(2/3) for F =
// N m g / n (the lower bound). No contact carries more than the whole column's
// weight: the deepest overlap anywhere is below a disc-disc contact's (R_eff =
// R/2) under N m g (the upper bound, 0.0106 d here). Measured: deepest base
// overlap 0.0047, deepest pair 0.0075 (in the log). The bugs: a wrong
// overlap at high load (Hertz exponent, R_eff of a wall), weight not carried
// by the base, a guard that fires on a deep static overlap or on the ringing
// column.
BOOST_AUTO_TEST_CASE(deep_column_base_overlap_is_hertz) {
    gf::contact::HertzHistory law;
    law.params.mu = 0;
    const double r = std::numbers::sqrt2 / 2, m = std::numbers::pi / 2;
    const int rows = 150;  // 6 and 5 discs alternately: 825 discs
    std::vector<gf::BodyInit> bodies;
    const double dy = std::sqrt(3.0) * r;
    for (int row = 0; row < rows; ++row) {
        const int n = row % 2 == 0 ? 6 : 5;
        for (int k = 0; k < n; ++k)
            bodies.push_back({.x = -4.3 + r + (row % 2 == 0 ? 0 : r) + 2 * r * k + 0.01, .y = r + row * dy});
    }
    const double top = bodies.back().y + r;
    DiscBox sim({}, {}, law, gf::boundary::Box(gf::boundary::Rect{-4.3, 4.3, 0, top + 10}), bodies);
    sim.keep_contact_records(true);  // contacts() after steps without an observer
    const std::size_t n = sim.size();
    BOOST_TEST_REQUIRE(n == 825u);
    sim.run(50000);  // 5 time units: the first compression wave has crossed the column many times
    double force_sum = 0, deepest_any = 0, deepest_base_max = 0, deepest_base_sum = 0, pair_deepest = 0;
    int samples = 0, base_contacts = 0;
    for (int s = 0; s < 300; ++s) {  // 3 time units, every 100 steps
        sim.run(100);
        const auto view = sim.contacts();
        double base = 0, deepest_base = 0;
        base_contacts = 0;
        for (std::size_t k = 0; k < view.size(); ++k) {
            const gf::ContactRecord c = view[k];
            if (!c.touching) continue;
            deepest_any = std::max(deepest_any, c.overlap);
            if (c.body_b >= 0) pair_deepest = std::max(pair_deepest, c.overlap);
            if (c.body_b < 0 && c.ny > 0.99) {
                base += c.fn;
                ++base_contacts;
                deepest_base = std::max(deepest_base, c.overlap);
            }
        }
        force_sum += base;
        deepest_base_max = std::max(deepest_base_max, deepest_base);
        deepest_base_sum += deepest_base;
        ++samples;
    }
    const double weight = static_cast<double>(n) * m;
    const double mean_force = force_sum / samples;
    const double delta_mean = std::pow(weight / 6 / (law.params.k_n * std::sqrt(r)), 2.0 / 3.0);
    const double base_mean = deepest_base_sum / samples;
    BOOST_TEST_MESSAGE("deep column: " << top / std::numbers::sqrt2 << " d deep, " << base_contacts
                                       << " base contacts carrying " << mean_force / weight
                                       << " of the weight (time mean); deepest base overlap " << deepest_base_max
                                       << " (time mean " << base_mean << "), deepest pair " << pair_deepest
                                       << ", Hertz at N m g / 6: " << delta_mean << ", ratios "
                                       << deepest_base_max / delta_mean << ", " << base_mean / delta_mean
                                       << "; KE per body " << sim.kinetic_energy_per_body());
    BOOST_TEST(base_contacts >= 5);
    BOOST_TEST(base_contacts <= 6);
    // the momentum change over the 3-unit window, bounded by twice the bed's
    // momentum at its KE (about 0.1 sqrt(g d) per body): 2 x 0.1 / 3 = 7 %; measured 4.9 %
    BOOST_TEST(mean_force / weight == 1.0, boost::test_tools::tolerance(0.07));
    const double lower = std::pow(0.93 * weight / base_contacts / (law.params.k_n * std::sqrt(r)), 2.0 / 3.0);
    const double upper = std::pow(weight / (law.params.k_n * std::sqrt(r / 2)), 2.0 / 3.0);
    BOOST_TEST_MESSAGE("deep column: lower bound " << lower << ", upper bound " << upper);
    BOOST_TEST(deepest_base_max >= lower);
    BOOST_TEST(deepest_any <= upper);
}

// 30 discs dropped from about 100 above a bed of 300 (impact at about 14
// sqrt(g d)): the guard stays silent, and the deepest overlap during the
// impacts is below Hertz's for a head-on impact at the fastest speed seen onto
// a disc of infinite mass (the deepest an impact can go; sampled every 100
// steps, so the measured deepest is a lower estimate of the true one). The bug: an
// impact the guard mistakes for an instability (energy converted, not created).
BOOST_AUTO_TEST_CASE(discs_dropped_from_a_height) {
    auto bodies = disc_fill(300, 9.8, 75, 7);
    for (int k = 0; k < 30; ++k) bodies.push_back({.x = -9 + 1.5 * (k % 13), .y = 135.0 + 3 * (k / 13)});  // 100 above the bed top, once it has fallen
    DiscBox sim({}, {}, {}, gf::boundary::Box(gf::boundary::Rect{-10, 10, 0, 150}), bodies);
    double deepest = 0, v_max = 0;
    for (int k = 0; k < 1500; ++k) {  // 15 time units: the fall takes sqrt(2 100) = 14
        sim.run(100);
        deepest = std::max(deepest, max_relative_overlap(sim));
        for (std::size_t b = 0; b < sim.size(); ++b)
            v_max = std::max(v_max, std::hypot(sim.bodies().vx[b], sim.bodies().vy[b]));
    }
    // the deepest a head-on impact can go: a target of infinite mass (m_eff = m,
    // a bed disc held by the bed) and the disc-disc R_eff = R / 2
    const double m_eff = std::numbers::pi / 2, r_eff = std::numbers::sqrt2 / 4;
    const double hertz = std::pow(5 * m_eff * v_max * v_max / (4 * 2e6 * std::sqrt(r_eff)), 0.4) /
                         (std::numbers::sqrt2 / 2);
    BOOST_TEST_MESSAGE("dropped discs: fastest " << v_max << ", deepest overlap " << deepest
                                                 << " of a radius, Hertz head-on at that speed " << hertz);
    BOOST_TEST(v_max > 12.0);  // they did fall from high up
    BOOST_TEST(deepest < 0.1);
    BOOST_TEST(deepest < 1.2 * hertz);  // no impact deeper than a head-on one at the fastest speed (sampled every 100 steps)
}
