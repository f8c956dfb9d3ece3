// custom_law: a contact law of the user's own (examples/linear_dashpot_law.hpp)
// in a simulation of the library, with no other change: 600 discs poured into
// a box settle on the linear spring-dashpot law, and the program prints the
// bed. tests/user_law/linear_dashpot.cpp shows how to unit-test such a law.
//
//   custom_law [--n N] [--seed K]
#include <cstdio>
#include <string>

#include <grainflow_cli/args.hpp>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "linear_dashpot_law.hpp"

namespace gf = grainflow;

int main(int argc, char** argv) try {
    const grainflow_cli::Args a(argc, argv, {{"n", "600"}, {"seed", "1"}},
                                "custom_law: discs settling in a box on a contact law of the user's own");
    const std::size_t n = a.count("n", 1e7);
    const std::uint64_t seed = a.whole("seed", 9007199254740992.0);
    gf::require(n >= 10, "--n must be >= 10, got ", n);
    const gf::shape::Disc shape;
    const double width = 20;
    gf::fill::FillDef fill;
    fill.count = n;
    fill.seed = seed;
    const double h = gf::fill::region_height(shape, width, n, 0.0);
    fill.region = {-0.5 * width, 0.5 * width, 0.5, 0.5 + h};
    using Sim = gf::Simulation<gf::shape::Disc, user::LinearDashpot, gf::boundary::Box>;
    user::LinearDashpot law;
    Sim sim(gf::SimulationDef{}, shape, law, gf::boundary::Box({-0.5 * width, 0.5 * width, 0, h + 2}),
            gf::fill::place(shape, fill));
    const std::int64_t steps = sim.run_until_settled(1e-4, 200.0);
    const gf::fill::BedStats bed = gf::fill::bed_stats(sim);
    std::printf("custom_law: %zu discs on %s (k_n = %g, gamma_n = %g, e = %.4f for two discs) settled after %lld "
                "steps (t = %.2f): bed height %.2f, area fraction %.4f, coordination %.2f\n",
                n, std::string(user::LinearDashpot::name).c_str(), law.k_n, law.gamma_n,
                law.restitution(0.5 * sim.bodies().mass[0]), static_cast<long long>(steps), sim.time(), bed.height,
                bed.area_fraction, bed.coordination);
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "custom_law: %s\n", e.what());
    return 2;
}
