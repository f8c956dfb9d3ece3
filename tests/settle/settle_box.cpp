// 2000 discs poured into a closed box settle under gravity with nothing left
// outside the box (the foundation issue's integration test).
#define BOOST_TEST_MODULE settle
#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;

BOOST_AUTO_TEST_CASE(two_thousand_discs_settle_inside_the_box) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    gf::shape::Disc shape;
    gf::fill::FillDef fill;
    fill.count = 2000;
    fill.gap = 0.3;  // a loose pour: the bed falls about half its height
    fill.seed = 11;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    const double width = 40, h = gf::fill::lattice_height(shape, width, fill.count, 0.0, fill.gap);
    fill.region = {-20, 20, 0, h};
    Sim sim({}, shape, {}, gf::boundary::Box({-20, 20, 0, h + 1}), gf::fill::place(shape, fill));
    const std::int64_t steps = sim.run_until_settled(1e-6, 100.0, 1000);
    const auto bed = gf::fill::bed_stats(sim);
    BOOST_TEST_MESSAGE("settled in " << steps << " steps, bed height " << bed.height << ", area fraction "
                                     << bed.area_fraction);
    // the settling criterion itself (checked when run_until_settled returned)
    BOOST_TEST(sim.kinetic_energy_per_body() < 1e-6);
    // no circle outside the box: a resting circle overlaps a wall by the Hertz
    // balance overlap (below 1e-3 here), nowhere near its radius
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
