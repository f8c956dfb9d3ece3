// The study's side-wall silo (docs/physics.md, "Silos, opening, reinsertion"; the study's Fig. 1a): walls at x = +-50,
// N = 15000 bodies, an orifice of width W in the right wall from y = 3.5 to
// 3.5 + W. Fills and settles (or loads the cached bed), opens the orifice,
// discharges with reinsertion on top and prints the mass flow rate.
//
//   lateral_orifice [--N 15000] [--W 25] [--xdb 0.5] [--time 20] [--seed 1]
//                   [--settle 1e-4] [--fill_dt 2e-4] [--fill random|lattice] [--fill_phi 0.34]
//                   [--fit_from -1] [--events FILE.csv] [--cache runs/beds]
#include "discharge.hpp"

int main(int argc, char** argv) try {
    namespace gf = grainflow;
    const example::Args a(argc, argv,
                          {{"N", "15000"},
                           {"W", "25"},
                           {"xdb", "0.5"},
                           {"time", "20"},
                           {"seed", "1"},
                           {"half_width", "50"},
                           {"bottom", "3.5"},
                           {"settle", "1e-4"},
                           {"fill_dt", "2e-4"},
                           {"fill", "random"},
                           {"fill_phi", "0.34"},
                           {"fit_from", "-1"},
                           {"events", "none"},
                           {"cache", "runs/beds"}},
                          "lateral_orifice: discharge through an orifice in the right wall of a silo");
    const example::Options o = example::options_from(a);  // the fill, the settling, the bed cache, the run
    const gf::fill::FillDef& fill = o.def.fill;
    gf::boundary::LateralOrifice::Def d;
    d.half_width = o.half_width;
    d.width = a.num("W");
    d.bottom = a.num("bottom");
    // the walls 10 above the loose fill, whatever W: the closed silo, and so the
    // settled bed, is the same for every W of a sweep
    d.wall_height = example::loose_fill_height(o) + 10;
    std::printf("lateral orifice silo: N = %zu, X_db = %.2f, W = %.1f, walls x = +-%.0f, %.0f time units\n", fill.count,
                fill.dumbbell_fraction, d.width, o.half_width, o.duration);
    if (fill.dumbbell_fraction == 0)  // discs only: the zero-overhead disc path
        return example::run<gf::shape::Disc>(o, gf::boundary::LateralOrifice(d));
    return example::run<gf::shape::Mixture>(o, gf::boundary::LateralOrifice(d));
} catch (const std::exception& e) {
    std::fprintf(stderr, "lateral_orifice: %s\n", e.what());
    return 1;
}
