#pragma once
// A settled bed's weight against the reaction of its walls, read from the
// contact records (shared by the user-shape and polydisperse tests).
//
// Pair forces cancel in the sum over bodies (each is added to one circle and
// subtracted from the other), so the walls' total vertical force on the bed,
// the sum of fy over the wall records, is M g + M a_cm. At rest a_cm -> 0: the
// base and the side walls' friction carry the weight.
#include <cstddef>
#include <cstdint>
#include <utility>

#include <grainflow/simulation.hpp>

namespace gtest {

struct WeightBalance {
    double weight = 0;       ///< sum of m g [rho d^2 g]
    double wall_fy = 0;      ///< sum of fy over the touching wall records, averaged over the samples
    double body_fy = 0;      ///< sum of the bodies' contact forces fy (the same up to round-off)
    std::size_t wall_records = 0;  ///< touching wall records at the last sample
    double ke_per_body = 0;  ///< at the end [M g d]
    /// weight + dP_y / T: what the mean contact force must be, from the bed's
    /// momentum change over the window T (velocity Verlet changes P by dt/2
    /// times the forces before and after each step: the trapezoidal mean)
    double from_momentum = 0;
    double body_fy_trapezoid = 0;  ///< the bodies' sum averaged by the trapezoidal rule
};

/// Settles `sim` (kinetic energy per body below `threshold`), then averages the
/// two sums over `samples` steps (5000: 0.5 time units at dt = 1e-4, several
/// periods of the settled bed's slowest vertical modes, ~0.06 time units).
template <class Sim>
WeightBalance settle_and_weigh(Sim& sim, double threshold, int samples = 5000) {
    sim.run_until_settled(threshold, 200.0, 2000);
    sim.keep_contact_records(true);  // the samples below read the per-contact forces
    WeightBalance w;
    const auto& B = sim.bodies();
    for (std::size_t b = 0; b < B.size(); ++b) w.weight += B.mass[b] * sim.def().gravity;
    auto sums = [&] {
        double p = 0, f = 0;
        for (std::size_t b = 0; b < B.size(); ++b) {
            p += B.mass[b] * B.vy[b];
            f += B.fy[b];
        }
        return std::pair<double, double>{p, f};
    };
    const auto [p0, f0] = sums();
    double prev = f0;
    for (int s = 0; s < samples; ++s) {
        sim.step();
        const auto view = sim.contacts();
        double walls = 0, bodies = 0;
        std::size_t touching = 0;
        for (std::size_t k = view.pair_count(); k < view.size(); ++k) {
            const auto r = view[k];
            walls += r.fy;
            touching += r.touching ? 1 : 0;
        }
        for (std::size_t b = 0; b < B.size(); ++b) bodies += B.fy[b];
        w.wall_fy += walls / samples;
        w.body_fy += bodies / samples;
        w.body_fy_trapezoid += 0.5 * (prev + bodies) / samples;
        prev = bodies;
        w.wall_records = touching;
    }
    const double p1 = sums().first;
    w.from_momentum = w.weight + (p1 - p0) / (samples * sim.def().dt);
    w.ke_per_body = sim.kinetic_energy_per_body();
    return w;
}

}  // namespace gtest
