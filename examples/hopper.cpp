// A hopper (boundary::Hopper): vertical walls at x = +-half_width above two
// walls inclined at half_angle from the vertical, converging on a base orifice
// of width W. Fills above the inclined walls and settles (or loads the cached
// bed), opens the orifice, discharges with reinsertion on top and prints the
// mass flow rate.
//
//   hopper [--N 3000] [--W 10] [--half_angle 30] [--half_width 25] [--xdb 0]
//          [--time 20] [--seed 1] [--settle 1e-4] [--fill_dt 2e-4]
//          [--fill random|lattice] [--fill_phi 0.34] [--fit_from -1]
//          [--events FILE.csv] [--cache runs/beds]
#include <cmath>
#include <numbers>

#include <grainflow/boundary/hopper.hpp>

#include "discharge.hpp"

int main(int argc, char** argv) try {
    namespace gf = grainflow;
    const example::Args a(argc, argv,
                          {{"N", "3000"},
                           {"W", "10"},
                           {"half_angle", "30"},
                           {"xdb", "0"},
                           {"time", "20"},
                           {"seed", "1"},
                           {"half_width", "25"},
                           {"settle", "1e-4"},
                           {"fill_dt", "2e-4"},
                           {"fill", "random"},
                           {"fill_phi", "0.34"},
                           {"fit_from", "-1"},
                           {"events", "none"},
                           {"cache", "runs/beds"}},
                          "hopper: discharge through the orifice at the bottom of a hopper with inclined walls");
    const example::Options o = example::options_from(a);  // the fill, the settling, the bed cache, the run
    const gf::fill::FillDef& fill = o.def.fill;
    gf::boundary::Hopper::Def d;
    d.half_width = o.half_width;
    d.width = a.num("W");
    d.half_angle = a.num("half_angle");
    d.wall_height = 1e300;  // first the inclined walls' height, then the walls 10 above the loose fill
    const double junction = gf::boundary::Hopper(d).junction_height();
    d.wall_height = junction + example::loose_fill_height(o) + 10;
    // reinsertion spreads bodies over the whole width: the settled bed must
    // fill the cone and reach the vertical walls. Even at the densest packing
    // of discs (pi / (2 sqrt 3) = 0.907) N bodies of area pi/2 cover at most
    // N (pi/2) / 0.907 of it
    const double cone = (d.width + 2 * d.half_width) / 2 * junction;
    const double most =
        static_cast<double>(fill.count) * (std::numbers::pi / 2) / (std::numbers::pi / (2 * std::sqrt(3.0)));
    gf::require(most > cone, "--N ", fill.count, " bodies cannot fill the hopper's cone (area ", cone,
                " below the inclined walls' top at y = ", junction, "); reinsertion needs the bed to reach above it");
    std::printf("hopper: N = %zu, X_db = %.2f, W = %.1f, half-angle %.1f degrees, walls x = +-%.0f from y = %.1f, "
                "%.0f time units\n",
                fill.count, fill.dumbbell_fraction, d.width, d.half_angle, o.half_width, junction, o.duration);
    if (fill.dumbbell_fraction == 0) return example::run<gf::shape::Disc>(o, gf::boundary::Hopper(d));
    return example::run<gf::shape::Mixture>(o, gf::boundary::Hopper(d));
} catch (const std::exception& e) {
    std::fprintf(stderr, "hopper: %s\n", e.what());
    return 1;
}
