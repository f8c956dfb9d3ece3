// A shape the library does not know: discs and trimers (three fused circles,
// straight or bent; examples/trimer_shape.hpp, written as a user writes a
// shape) discharging through the side-wall orifice of the study's silo. Fills
// and settles (or loads the cached bed), opens the orifice, discharges with
// reinsertion on top and prints the mass flow rate, in total and per kind.
//
//   trimer [--N 3000] [--W 20] [--xtr 0.5] [--bend 180] [--half_width 20] [--time 20]
//          [--seed 1] [--settle 1e-4] [--fill_dt 2e-4] [--fill random|lattice]
//          [--fill_phi 0.34] [--fit_from -1] [--events FILE.csv] [--cache runs/beds]
//
// --xtr is the number fraction of trimers (the rest are discs); --bend the
// angle at the middle circle between its two bonds, 180 (straight) to 60.
#include "discharge.hpp"
#include "trimer_shape.hpp"

int main(int argc, char** argv) try {
    namespace gf = grainflow;
    const example::Args a(argc, argv,
                          {{"N", "3000"},
                           {"W", "20"},
                           {"xtr", "0.5"},
                           {"bend", "180"},
                           {"time", "20"},
                           {"seed", "1"},
                           {"half_width", "20"},
                           {"bottom", "3.5"},
                           {"settle", "1e-4"},
                           {"fill_dt", "2e-4"},
                           {"fill", "random"},
                           {"fill_phi", "0.34"},
                           {"fit_from", "-1"},
                           {"events", "none"},
                           {"cache", "runs/beds"}},
                          "trimer: discs and trimers (a user-defined shape) through a side-wall orifice");
    example::Options o = example::options_from(a);
    const double xtr = a.num("xtr");
    gf::require_in_range("--xtr", xtr, 0.0, 1.0);
    user::Trimers shape;
    shape.trimer_def.bend = a.num("bend");
    (void)user::trimer_geometry(shape.trimer_def);  // a bend out of range is an error before any work
    o.def.fill.kinds = {{user::Trimers::trimer, xtr}, {gf::BodyKind::disc, 1 - xtr}};
    gf::boundary::LateralOrifice::Def d;
    d.half_width = o.half_width;
    d.width = a.num("W");
    d.bottom = a.num("bottom");
    d.wall_height = example::loose_fill_height(shape, o) + 10;
    std::printf("lateral orifice silo with trimers: N = %zu, trimer fraction %.2f, bend %.0f degrees, W = %.1f, "
                "walls x = +-%.0f, %.0f time units\n",
                o.def.fill.count, xtr, shape.trimer_def.bend, d.width, o.half_width, o.duration);
    return example::run(o, gf::boundary::LateralOrifice(d), shape);
} catch (const std::exception& e) {
    std::fprintf(stderr, "trimer: %s\n", e.what());
    return 1;
}
