// Energy of a closed box of discs without damping or friction: kinetic +
// Hertz elastic + gravitational is conserved over many collisions to the
// time step's error, and that error falls as dt^2 (velocity Verlet, second
// order for a conservative force; the force law is C^1 at the touch).
#include <boost/test/unit_test.hpp>

#include <cmath>

#include "scenes.hpp"
#include "support.hpp"

using namespace stab;

namespace {

struct EnergyRun {
    double max_error = 0;   ///< max |E - E0| over the run
    double rms_error = 0;   ///< root mean square of E - E0 over the samples
    double ke_max = 0;      ///< the largest kinetic energy seen
    std::int64_t contacts = 0;  ///< sum over samples of touching contacts (a measure of collisions)
};

/// 60 discs dropped into a box 12 wide and 30 high from up to 25, bouncing for
/// `time` units with gamma = 0 and mu = 0; E sampled every 2e-3 time units.
EnergyRun run_box(double dt, double time, int seed = 3) {
    gf::contact::HertzHistory law;
    law.params.gamma_n = law.params.gamma_t = 0;
    law.params.mu = 0;
    DiscBox sim({.dt = dt}, {}, law, gf::boundary::Box(gf::boundary::Rect{-6, 6, 0, 30}), disc_fill(60, 6, 25, static_cast<std::uint64_t>(seed)));
    const double e0 = total_energy(sim);
    EnergyRun r;
    const auto every = static_cast<std::int64_t>(std::lround(2e-3 / dt));
    const auto samples = static_cast<std::int64_t>(std::lround(time / 2e-3));
    for (std::int64_t s = 0; s < samples; ++s) {
        sim.run(every);
        const double err = total_energy(sim) - e0;
        r.max_error = std::max(r.max_error, std::fabs(err));
        r.rms_error += err * err;
        r.ke_max = std::max(r.ke_max, sim.kinetic_energy());
        r.contacts += static_cast<std::int64_t>(sim.contact_counts().first + sim.contact_counts().second);
    }
    r.rms_error = std::sqrt(r.rms_error / static_cast<double>(samples));
    return r;
}

}  // namespace

// Measured (this build): 20 time units of 60 bouncing discs, two fills
// (seeds 3, 4), about 1.8e4 contact-samples per run; max |E - E0| / KE_max,
// seed 3 / seed 4: 1.78e-4 / 1.79e-4 at dt = 2e-4, 5.1e-5 / 3.9e-5 at 1e-4,
// 9.1e-6 / 1.3e-5 at 5e-5, 4.2e-6 / 2.4e-6 at 2.5e-5. The worst single
// collision sets the max, and the runs at two steps are different
// trajectories after the first collisions, so the ratio of two steps scatters
// (3.1 to 5.6 between 1e-4 and 5e-5); the slope of log(sum over the seeds)
// against log dt over the factor 8 is 1.93. Asserted: that slope in [1.7, 2.3]
// (second order: 2; a first-order term gives 1), and at dt = 1e-4 each seed
// below 1e-4 of KE_max (a single collision's error is 6e-5 to 2e-4 of its
// impact energy at this step, docs/accuracy.md; the error of many collisions
// does not accumulate). The bugs: a first-order term in the integrator, a
// secular drift (the 20-unit max would grow with the run and not scale as
// dt^2), an elastic energy that is not the force's potential.
BOOST_AUTO_TEST_CASE(closed_undamped_box_conserves_energy_to_second_order) {
    const double dts[] = {2e-4, 1e-4, 5e-5, 2.5e-5};
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (double dt : dts) {
        double sum = 0;
        for (int seed : {3, 4}) {
            const EnergyRun e = run_box(dt, 20.0, seed);
            const double rel = e.max_error / e.ke_max;
            BOOST_TEST_MESSAGE("undamped box, dt = " << dt << ", seed " << seed << ": max |E - E0| / KE_max = " << rel
                                                     << " (rms " << e.rms_error / e.ke_max << "), KE_max "
                                                     << e.ke_max << ", contact-samples " << e.contacts);
            BOOST_TEST(e.contacts > 10000);  // many collisions, not a free fall
            if (dt == 1e-4) BOOST_TEST(rel < 1e-4);
            sum += rel;
        }
        const double x = std::log(dt), y = std::log(sum);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    const double n = 4, slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    BOOST_TEST_MESSAGE("undamped box: slope of log max energy error against log dt = " << slope);
    BOOST_TEST(slope > 1.7);
    BOOST_TEST(slope < 2.3);
}
