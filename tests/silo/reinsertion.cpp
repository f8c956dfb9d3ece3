// Reinsertion on top: no overlap ever, deterministic for a seed, N constant,
// velocity scaled, histories of the reinserted body cleared.
#include <cmath>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::boundary::BaseOrifices;

namespace {
using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, BaseOrifices>;

/// 600 bodies (half dumbbells) in a silo 20 wide with an opening of 7: filled,
/// briefly settled, opened.
Sim make_open_silo(std::uint64_t seed) {
    gf::shape::Mixture shape;
    gf::fill::FillDef fill;
    fill.count = 600;
    fill.dumbbell_fraction = 0.5;
    fill.seed = 9;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    const double h = gf::fill::lattice_height(shape, 20, fill.count, 0.5);
    fill.region = {-10, 10, 0, h};
    BaseOrifices::Def d;
    d.half_width = 10;
    d.wall_height = h + 5;
    d.orifices = {{-3.5, 3.5}};
    gf::SimulationDef def;
    def.seed = seed;
    Sim sim(def, shape, {}, BaseOrifices{d}, gf::fill::place(shape, fill));
    sim.run(150000);  // 15 time units: the pour has landed
    sim.open_orifices();
    return sim;
}

/// Smallest gap between the circles of body b and every other circle.
double min_gap(const Sim& sim, std::size_t b) {
    const gf::CircleView c = sim.circles();
    const auto& B = sim.bodies();
    double gap = 1e300;
    for (int k = 0; k < B.n_circles[b]; ++k) {
        const auto i = static_cast<std::size_t>(B.first_circle[b] + k);
        for (std::size_t j = 0; j < c.n; ++j) {
            if (j >= static_cast<std::size_t>(B.first_circle[b]) &&
                j < static_cast<std::size_t>(B.first_circle[b] + B.n_circles[b]))
                continue;
            gap = std::min(gap, std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]) - c.radius[i] - c.radius[j]);
        }
    }
    return gap;
}
}  // namespace

BOOST_AUTO_TEST_CASE(reinsertion_never_overlaps_and_is_deterministic) {
    gtest::QuietWarnings quiet;
    Sim a = make_open_silo(77), b = make_open_silo(77), c = make_open_silo(78);
    const std::size_t n = a.size();
    std::size_t checked = 0;
    for (int s = 0; s < 50000; ++s) {  // 5 time units of discharge
        const std::size_t before = a.discharges().size();
        a.step();
        b.step();
        c.step();
        for (std::size_t e = before; e < a.discharges().size(); ++e) {
            const std::size_t idx = a.index_of(a.discharges()[e].body);
            // exact: a reinserted body touches nobody (bounding circles apart)
            BOOST_TEST(min_gap(a, idx) > 0.0);
            // speed factor 0: at rest, forces cleared
            BOOST_TEST(a.bodies().vx[idx] == 0.0);
            BOOST_TEST(a.bodies().vy[idx] == 0.0);
            BOOST_TEST(a.bodies().omega[idx] == 0.0);
            // on top: in the band above the bed's top at opening
            BOOST_TEST(a.bodies().y[idx] > a.reinsertion_band_bottom());
            ++checked;
        }
        BOOST_TEST_REQUIRE(a.size() == n);
    }
    BOOST_TEST_MESSAGE(checked << " reinsertions checked");
    BOOST_TEST(checked > 20u);
    // the same seed gives the same discharge, bit for bit; another seed does not
    BOOST_TEST(a.discharges().size() == b.discharges().size());
    bool same = true;
    for (std::size_t k = 0; k < a.size(); ++k)
        same = same && a.bodies().x[k] == b.bodies().x[k] && a.bodies().y[k] == b.bodies().y[k] &&
               a.bodies().theta[k] == b.bodies().theta[k];
    BOOST_TEST(same);
    const std::size_t first = a.index_of(a.discharges().front().body);
    const std::size_t first_c = c.index_of(a.discharges().front().body);
    BOOST_TEST(
        (a.bodies().x[first] != c.bodies().x[first_c] || a.discharges().front().time != c.discharges().front().time));
}

BOOST_AUTO_TEST_CASE(reinsertion_keeps_a_fraction_of_the_velocity_when_asked) {
    gtest::QuietWarnings quiet;
    Sim sim = make_open_silo(5);
    sim.set_reinsertion({.speed_factor = 0.5});
    std::size_t checked = 0;
    for (int s = 0; s < 30000 && checked < 5; ++s) {
        const std::size_t before = sim.discharges().size();
        sim.step();
        for (std::size_t e = before; e < sim.discharges().size(); ++e) {
            const auto& ev = sim.discharges()[e];
            const std::size_t idx = sim.index_of(ev.body);
            // exact: the exit velocity times 0.5 (a power of two)
            BOOST_TEST(sim.bodies().vx[idx] == 0.5 * ev.vx);
            BOOST_TEST(sim.bodies().vy[idx] == 0.5 * ev.vy);
            ++checked;
        }
    }
    BOOST_TEST(checked >= 5u);
    gtest::expect_error([&] { sim.set_reinsertion({.speed_factor = -1}); }, {"speed_factor", "-1"});
}
