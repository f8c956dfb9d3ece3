// 10^6 steps (label `long`, not in the CI presets: `ctest --preset long`): a
// settled bed of discs stays put, its energy never grows; a reduced discharge
// with reinsertion keeps N and the mass, never leaks a body, and its energy
// stays within what reinsertion supplies.
#define BOOST_TEST_MODULE stability_long
#include <boost/test/unit_test.hpp>

#include <cmath>

#include <grainflow/boundary/silos.hpp>

#include "scenes.hpp"
#include "support.hpp"

using namespace stab;

namespace {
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
}  // namespace

// 200 discs settled to 1e-6 M g d per body in a box 20 wide, then 10^6 steps
// (100 time units). Bounds: the centre of mass moves less than 1e-3 d (a bed
// at rest settles further only by creep of its contacts: the residual kinetic
// energy, 1e-6 M g d per body, is a velocity of 1.4e-3 sqrt(g d), and it
// decays); the total energy (kinetic + gravitational + elastic) never exceeds
// its value at the start by more than 1e-9 of the bed's elastic energy
// (damped contacts only lose energy; the allowance is round-off and the
// sampled Verlet error of a bed at rest); kinetic energy per body stays below
// the start's. Bugs: a slow instability (a contact that pumps energy at rest,
// a creeping history spring), a drift of the integrator.
BOOST_AUTO_TEST_CASE(settled_bed_for_a_million_steps) {
    DiscBox sim({}, {}, {}, gf::boundary::Box(gf::boundary::Rect{-10, 10, 0, 60}), disc_fill(200, 10, 40, 9));
    sim.run_until_settled(1e-6, 100.0, 2000, 2.0);
    const auto [x0, y0] = centre_of_mass(sim);
    const double e0 = total_energy(sim), el0 = sim.elastic_energy(), ke0 = sim.kinetic_energy_per_body();
    double growth = -1e300, drift = 0, ke_max = 0;
    for (int k = 0; k < 1000; ++k) {
        sim.run(1000);
        growth = std::max(growth, total_energy(sim) - e0);
        const auto [x, y] = centre_of_mass(sim);
        drift = std::max(drift, std::hypot(x - x0, y - y0));
        ke_max = std::max(ke_max, sim.kinetic_energy_per_body());
    }
    BOOST_TEST_MESSAGE("settled bed, 1e6 steps: centre of mass moved at most " << drift << " d; largest energy growth "
                                                                               << growth << " (elastic energy " << el0
                                                                               << "); KE per body at most " << ke_max
                                                                               << " (start " << ke0 << ")");
    BOOST_TEST(sim.step_count() >= 1000000);
    BOOST_TEST(drift < 1e-3);
    BOOST_TEST(growth < 1e-9 * el0);
    BOOST_TEST(ke_max <= ke0);
}

// 300 discs in a silo 20 wide, W = 8 lateral orifice, settled, opened, then
// 10^6 steps with reinsertion. N and the mass are constant (exactly: bodies are
// moved, never made or lost); every body is inside the container at the end
// and every sample (the guard's escape check runs at every rebuild too); the
// total energy at every sample is at most its value at the opening plus what
// reinsertion added (the guard's bookkeeping, checked here from outside), with
// 1e-6 of the added energy as allowance for Verlet's error; the largest
// kinetic energy per body stays below that of a fall from the band's height
// (the most a body can gain). Bugs: a leak (a body lost through a wall or a
// corner), reinsertion that changes the mass or the count, energy from
// nowhere in a long flow.
BOOST_AUTO_TEST_CASE(discharge_for_a_million_steps) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice>;
    gf::boundary::LateralOrifice::Def ld;
    ld.half_width = 10;
    ld.wall_height = 150;
    ld.width = 8;
    Sim sim({}, {}, {}, gf::boundary::LateralOrifice(ld), disc_fill(300, 9.8, 80, 11));
    sim.run_until_settled(1e-4, 60.0, 2000, 2.0);
    sim.open_orifices();
    sim.step();
    const std::size_t n = sim.size();
    double mass = 0;
    for (double m : sim.bodies().mass) mass += m;
    const double e0 = total_energy(sim), gain0 = sim.energy_guard().total_gain;
    const double band_top = sim.reinsertion_band_bottom() + 4;
    double worst = -1e300, ke_max = 0;
    bool inside = true;
    for (int k = 0; k < 1000; ++k) {
        sim.run(1000);
        const double added = sim.energy_guard().total_gain - gain0;
        worst = std::max(worst, total_energy(sim) - e0 - added - 1e-6 * std::fabs(added));
        ke_max = std::max(ke_max, sim.kinetic_energy_per_body());
        for (std::size_t b = 0; b < n; ++b)
            inside = inside && std::fabs(sim.bodies().x[b]) < ld.half_width + 2 && sim.bodies().y[b] > -1 &&
                     sim.bodies().y[b] < ld.wall_height;
    }
    double mass_end = 0;
    for (double m : sim.bodies().mass) mass_end += m;
    BOOST_TEST_MESSAGE("discharge, 1e6 steps: " << sim.discharges().size() << " discharged and reinserted; energy "
                                                << "above the budget at worst " << worst << "; KE per body at most "
                                                << ke_max << " M g d; band top " << band_top);
    BOOST_TEST(sim.size() == n);
    BOOST_TEST(mass_end == mass);  // one mass for all discs: the sum is the same in any order (the spatial sort)
    BOOST_TEST(inside);
    BOOST_TEST(sim.discharges().size() > 100u);
    BOOST_TEST(worst <= 0.0);
    BOOST_TEST(ke_max < band_top);  // M g h per body for a fall from the band top h: a bound on any body's, so on the mean
}
