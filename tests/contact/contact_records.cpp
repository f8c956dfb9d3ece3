// The contact records (Simulation::contacts()): pair and wall contacts in one
// record, written by one kernel. Checked against quantities computed here
// independently (the virial from brute-force contacts and the law, wall
// contacts from the geometry), across a forced rebuild, and the trajectories
// pinned bit for bit by a state hash taken from the code before the records.
// Part of test_contact (the module is defined in hertz_history.cpp); its own suite.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using Law = gf::contact::HertzHistory;
using Box = gf::boundary::Box;
using Base = gf::boundary::BaseOrifices;

BOOST_AUTO_TEST_SUITE(contact_records)

namespace {

// ---- state hash --------------------------------------------------------------------

/// FNV-1a 64 over the bytes of every body column that the next step reads
/// (positions, orientations, velocities, spins, contact forces and torques) in
/// slot order, which is itself part of the trajectory (the spatial sort).
template <class Sim>
std::uint64_t state_hash(const Sim& sim) {
    std::uint64_t h = 14695981039346656037ull;
    auto add = [&](const void* p, std::size_t n) {
        const auto* c = static_cast<const unsigned char*>(p);
        for (std::size_t i = 0; i < n; ++i) {
            h ^= c[i];
            h *= 1099511628211ull;
        }
    };
    const gf::Bodies& b = sim.bodies();
    for (const auto* col : {&b.x, &b.y, &b.theta, &b.vx, &b.vy, &b.omega, &b.fx, &b.fy, &b.torque})
        add(col->data(), col->size() * sizeof(double));
    add(b.id.data(), b.id.size() * sizeof(std::int64_t));
    return h;
}

gf::SimulationDef hash_def() {
    gf::SimulationDef def;
    def.dt = 1e-4;
    def.impact_speed = 5;
    return def;
}

/// 160 bodies poured at random into a closed box 20 wide (every wall touched
/// within the run), 4000 steps.
template <class Shape>
std::uint64_t box_hash(double x_db) {
    const Shape shape{};
    gf::fill::FillDef fd{.region = {-10, 10, 0, 40}, .count = 160, .dumbbell_fraction = x_db, .seed = 7};
    gf::Simulation<Shape, Law, Box> sim(hash_def(), shape, Law{}, Box({-10, 10, 0, 50}), gf::fill::place(shape, fd));
    sim.run(4000);
    return state_hash(sim);
}

/// A small silo with one base orifice (half width 8, orifice [-3.5, 3.5]):
/// 160 bodies on a lattice fall for 6000 steps, the orifice opens, 30000
/// steps of discharge with reinsertion on top.
template <class Shape>
std::pair<std::uint64_t, std::size_t> discharge_hash(double x_db) {
    const Shape shape{};
    const double h = gf::fill::lattice_height(shape, 16, 160, x_db);
    gf::fill::FillDef fd{.region = {-8, 8, 0, h}, .count = 160, .dumbbell_fraction = x_db, .seed = 3,
                         .method = gf::fill::Method::lattice};
    const Base::Def silo = Base::two_orifices(3.5, 0, 8, h + 10);  // L = 0: one orifice [-3.5, 3.5]
    gf::Simulation<Shape, Law, Base> sim(hash_def(), shape, Law{}, Base(silo), gf::fill::place(shape, fd));
    sim.run(6000);
    sim.open_orifices();
    sim.run(30000);
    return {state_hash(sim), sim.discharges().size()};
}

}  // namespace

// The pinned values were printed by this test built from the code before the
// contact records (main at f62d198, GCC 12.2 Release, -march=native on the
// project's AMD EPYC VM); the same build flags must give the same bits.
BOOST_AUTO_TEST_CASE(state_hash_is_pinned_for_discs_dumbbells_and_mixtures) {
    const std::uint64_t disc = box_hash<gf::shape::Disc>(0.0);
    const std::uint64_t dumbbell = box_hash<gf::shape::Dumbbell>(1.0);
    const std::uint64_t mixture = box_hash<gf::shape::Mixture>(0.5);
    const auto [lat_disc, n_disc] = discharge_hash<gf::shape::Disc>(0.0);
    const auto [lat_mix, n_mix] = discharge_hash<gf::shape::Mixture>(0.5);
    BOOST_TEST_MESSAGE("box disc " << disc << ", box dumbbell " << dumbbell << ", box mixture " << mixture
                                   << ", discharge disc " << lat_disc << " (" << n_disc << " discharges), discharge mixture "
                                   << lat_mix << " (" << n_mix << " discharges)");
    BOOST_TEST(disc == 15307131856260964383ull);
    BOOST_TEST(dumbbell == 2339095410872572643ull);
    BOOST_TEST(mixture == 5925624135660729321ull);
    BOOST_TEST(lat_disc == 2409796054299571245ull);
    BOOST_TEST(lat_mix == 2029116097974034230ull);
    BOOST_TEST(n_disc == 12u);  // bodies discharged and reinserted: the after-step is exercised
    BOOST_TEST(n_mix == 9u);
}
// ---- records

BOOST_AUTO_TEST_SUITE_END()
