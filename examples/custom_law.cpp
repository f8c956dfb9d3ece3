// custom_law: a contact law of the user's own (examples/linear_dashpot_law.hpp)
// in a simulation of the library, with no other change: 600 discs poured into
// a box settle on the linear spring-dashpot law, and the program prints the
// bed. tests/user_law/linear_dashpot.cpp shows how to unit-test such a law.
//
//   custom_law [--n N] [--seed K]
#include <cstdio>
#include <cstdlib>
#include <string>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "linear_dashpot_law.hpp"

namespace gf = grainflow;

int main(int argc, char** argv) try {
    std::size_t n = 600;
    std::uint64_t seed = 1;
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        gf::require(k + 1 < argc || a == "--help", "option ", a, " needs a value");
        if (a == "--n") n = std::stoul(argv[++k]);
        else if (a == "--seed") seed = std::stoull(argv[++k]);
        else if (a == "--help") {
            std::printf("usage: custom_law [--n N] [--seed K]\n");
            return 0;
        } else
            throw gf::error("unknown option '" + a + "' (--help lists them)");
    }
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
