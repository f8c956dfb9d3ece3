// guard_cost: what the run's guard (detail/guard_checks.hpp) costs. The same
// discharge (N discs, lateral orifice, reinsertion) run with the guard's
// overlap and energy checks on (the defaults) and off (max_overlap and
// energy_tolerance = inf; the finite-state, escape and motion checks always
// run), alternating, several repeats; prints the wall time per step of each
// and the rebuilds. Usage: guard_cost [N (3000)] [steps (20000)] [repeats (3)]
#include <chrono>
#include <cstdio>
#include <limits>

#include <grainflow_cli/args.hpp>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

namespace gf = grainflow;
using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice>;

int main(int argc, char** argv) {
    std::size_t n = 3000;
    long steps = 20000;
    int repeats = 3;
    CLI::App cli{"the run's guard on and off: wall time per step of the same discharge", "guard_cost"};
    cli.add_option("N", n, "discs (default 3000)")->check(CLI::Range(std::size_t{10}, std::size_t{1} << 30));
    cli.add_option("steps", steps, "steps per repeat (default 20000)")->check(CLI::Range(1L, 1L << 40));
    cli.add_option("repeats", repeats, "repeats of each (default 3)")->check(CLI::Range(1, 1000000));
    if (const int rc = grainflow_cli::parse(cli, argc, argv, 2); rc >= 0) return rc;
    gf::boundary::LateralOrifice::Def ld;
    ld.half_width = 20;
    ld.wall_height = 400;
    ld.width = 12;
    gf::fill::FillDef fd;
    fd.region = {-19.8, 19.8, 0.2, 0.2 + static_cast<double>(n) * 1.5708 / (39.6 * 0.34)};
    fd.count = n;
    Sim base({}, {}, {}, gf::boundary::LateralOrifice(ld), gf::fill::place(gf::shape::Disc{}, fd));
    base.run_until_settled(1e-4, 200.0, 2000, 2.0);
    base.open_orifices();
    base.run(2000);  // the flow has started
    const std::string bed = "guard_cost_bed.ckpt";
    base.save(bed);
    double t_on = 0, t_off = 0;
    long rebuilds = 0;
    for (int r = 0; r < repeats; ++r)
        for (bool on : {true, false}) {
            gf::SimulationDef def;
            if (!on) def.max_overlap = def.energy_tolerance = std::numeric_limits<double>::infinity();
            Sim sim(def, {}, {}, gf::boundary::LateralOrifice(ld), gf::fill::place(gf::shape::Disc{}, fd));
            sim.open_orifices();
            sim.load(bed);
            const long r0 = sim.rebuild_count();
            const auto t0 = std::chrono::steady_clock::now();
            sim.run(steps);
            const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            (on ? t_on : t_off) += s;
            rebuilds = sim.rebuild_count() - r0;
            std::printf("repeat %d guard %-3s: %.3f s, %.3g us per step, %ld rebuilds\n", r, on ? "on" : "off", s,
                        1e6 * s / static_cast<double>(steps), rebuilds);
        }
    std::remove(bed.c_str());
    std::printf("N = %zu, %ld steps x %d: guard on %.3f s, off %.3f s, cost %+.2f %%, %ld rebuilds per run\n", n, steps,
                repeats, t_on, t_off, 100 * (t_on / t_off - 1), rebuilds);
}
