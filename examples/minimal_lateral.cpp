// minimal_lateral: the library used directly, no helpers: fill a small
// side-wall silo with discs and dumbbells, settle it, open the orifice,
// discharge with reinsertion on top and print the mass flow rate.
// Everything here is public API (include <grainflow/grainflow.hpp>); the
// study-sized programs (lateral_orifice, the grainflow program) run the same
// calls through grainflow/pipeline.hpp, which adds the cache of settled beds,
// and add options and outputs around them.
//
//   minimal_lateral        (35 s on one core of the project's VM, busy, at W = 8)
#include <cstdio>

#include <grainflow/grainflow.hpp>

namespace gf = grainflow;

int main() try {
    using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::LateralOrifice,
                               gf::observe::FlowRate>;
    const gf::shape::Mixture shape;       // discs (diameter sqrt 2) and dumbbells (two circles of d = 1)
    const double half_width = 15, W = 10;  // walls at x = +-15; orifice W high in the right wall
    const std::size_t n = 1500;
    const double x_db = 0.5;

    gf::fill::FillDef fill;  // random sequential placement, seeded
    fill.count = n;
    fill.dumbbell_fraction = x_db;
    fill.seed = 1;
    const double h = gf::fill::region_height(shape, 2 * half_width, n, x_db);  // loose: area fraction 0.34
    fill.region = {-half_width, half_width, 0.5, 0.5 + h};

    gf::boundary::LateralOrifice::Def silo;
    silo.half_width = half_width;
    silo.wall_height = h + 5;
    silo.width = W;
    silo.bottom = 1.0;

    Sim sim(gf::SimulationDef{}, shape, gf::contact::HertzHistory{}, gf::boundary::LateralOrifice(silo),
            gf::fill::place(shape, fill), gf::observe::FlowRate{});
    sim.run_until_settled(1e-3, 200.0);  // kinetic energy per body below 1e-3 M g d
    sim.open_orifices();                 // t = 0 of the discharge
    sim.run(100000);                     // 10 time units sqrt(d/g)
    const gf::observe::FlowFit q = gf::observe::find_observer<gf::observe::FlowRate>(sim).total(sim.time());
    std::printf("minimal_lateral: %zu bodies, W = %g: %zu discharged in t = %g; Q = %.3f +- %.3f (block error) "
                "over t = %g .. %g%s\n",
                n, W, sim.discharges().size(), sim.time(), q.rate, q.block_error, q.t_begin, q.t_end,
                q.drift ? ", DRIFTING" : "");
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "minimal_lateral: %s\n", e.what());
    return 1;
}
