// The study's two-orifice silo (docs/physics.md, "Silos, opening, reinsertion"; the study's Fig. 1b): walls at
// x = +-75, N = 33750 bodies, two base orifices of width W whose inner edges are
// L apart ([-L/2 - W, -L/2] and [L/2, L/2 + W]; L = 0 is one orifice of 2W).
//
//   two_orifices [--N 33750] [--W 20] [--L 10] [--xdb 0.5] [--time 20] [--seed 1]
//                [--settle 1e-4] [--fill_dt 2e-4] [--fill random|lattice] [--fill_phi 0.34]
//                [--fit_from -1] [--events FILE.csv] [--cache runs/beds]
#include "discharge.hpp"

int main(int argc, char** argv) try {
    namespace gf = grainflow;
    const example::Args a(argc, argv,
                          {{"N", "33750"},
                           {"W", "20"},
                           {"L", "10"},
                           {"xdb", "0.5"},
                           {"time", "20"},
                           {"seed", "1"},
                           {"half_width", "75"},
                           {"settle", "1e-4"},
                           {"fill_dt", "2e-4"},
                           {"fill", "random"},
                           {"fill_phi", "0.34"},
                           {"fit_from", "-1"},
                           {"events", "none"},
                           {"cache", "runs/beds"}},
                          "two_orifices: discharge through two orifices in the base of a silo");
    const example::Options o = example::options_from(a);  // the fill, the settling, the bed cache, the run
    const gf::fill::FillDef& fill = o.def.fill;
    // the walls 10 above the loose fill, whatever W and L: one settled bed serves a sweep
    const double wall = example::loose_fill_height(o) + 10;
    const auto d = gf::boundary::BaseOrifices::two_orifices(a.num("W"), a.num("L"), o.half_width, wall);
    std::printf("two-orifice silo: N = %zu, X_db = %.2f, W = %.1f, L = %.1f, walls x = +-%.0f, %.0f time units\n",
                fill.count, fill.dumbbell_fraction, a.num("W"), a.num("L"), o.half_width, o.duration);
    if (fill.dumbbell_fraction == 0) return example::run<gf::shape::Disc>(o, gf::boundary::BaseOrifices(d));
    return example::run<gf::shape::Mixture>(o, gf::boundary::BaseOrifices(d));
} catch (const std::exception& e) {
    std::fprintf(stderr, "two_orifices: %s\n", e.what());
    return 1;
}
