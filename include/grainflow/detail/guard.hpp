#pragma once
// The run's guard (docs/accuracy.md, "Stability"): the reductions it runs at
// every neighbour-list rebuild and the energy bookkeeping between rebuilds.
// The checks themselves, and their messages, are Simulation members
// (detail/guard_checks.hpp, included at the end of simulation.hpp).
//
// Nothing here runs in the step's hot loops: a rebuild happens every ten to a
// few hundred steps, and each reduction is one pass over the bodies or the
// contact list that the rebuild is about to replace (the same order of work
// as the rebuild's own distance computations).
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "../geometry/segment.hpp"
#include "../state.hpp"

namespace grainflow::detail {

/// The energy reference of the guard: the lowest total energy (kinetic +
/// potential + the law's elastic energy) seen at a check, what reinsertion has
/// added since (a body moved to the top gains m g dy and its kinetic energy
/// changes), and the kinetic + elastic energy at that check (the scale of the
/// tolerance). Reset by load() and request_rebuild() (a state edited from
/// outside has no energy history).
struct EnergyGuard {
    bool valid = false;
    double reference = 0;   ///< the lowest total energy at a check, at ref_step
    double gain = 0;        ///< energy added by reinsertion since ref_step
    double total_gain = 0;  ///< energy added by reinsertion since the reset (diagnostics)
    double scale = 0;       ///< kinetic + elastic energy at ref_step
    std::int64_t ref_step = 0;
    double ref_time = 0;
    void reset() { *this = EnergyGuard{}; }
};

/// Largest overlap of the listed circle pairs at the current positions, as a
/// fraction of the smaller radius (0 when none touch). NaN positions give NaN
/// distances, which compare false and are left to the finite-state check.
inline double max_pair_overlap(std::size_t np, const index_t* a, const index_t* b, const double* x, const double* y,
                               const double* r, std::size_t& worst) {
    double m = 0;
    worst = np;
    for (std::size_t k = 0; k < np; ++k) {
        const auto i = static_cast<std::size_t>(a[k]), j = static_cast<std::size_t>(b[k]);
        const double dx = x[i] - x[j], dy = y[i] - y[j], rs = r[i] + r[j];
        const double d2 = dx * dx + dy * dy;
        if (!(d2 < rs * rs)) continue;  // most candidates do not touch
        const double rel = (rs - std::sqrt(d2)) / std::fmin(r[i], r[j]);
        if (rel > m) {
            m = rel;
            worst = k;
        }
    }
    return m;
}

/// Largest overlap of the listed circle-wall contacts, as a fraction of the circle's radius.
inline double max_wall_overlap(std::size_t nw, const index_t* a, const index_t* seg,
                               const geometry::Segment* segments, const double* x, const double* y, const double* r,
                               std::size_t& worst) {
    double m = 0;
    worst = nw;
    for (std::size_t k = 0; k < nw; ++k) {
        const auto i = static_cast<std::size_t>(a[k]);
        const double d2 = geometry::distance2(segments[static_cast<std::size_t>(seg[k])], x[i], y[i]);
        if (!(d2 < r[i] * r[i])) continue;
        const double rel = (r[i] - std::sqrt(d2)) / r[i];
        if (rel > m) {
            m = rel;
            worst = k;
        }
    }
    return m;
}

/// Largest distance a point of a body moves in one step at its current
/// velocity, dt (|v| + |w| R_b), and which body; a reduction over the body
/// arrays (NaN compares false: the finite-state check runs first).
inline double max_step_motion(std::size_t n, double dt, const double* vx, const double* vy, const double* omega,
                              const double* radius, std::size_t& worst) {
    double m = 0;
    worst = n;
    for (std::size_t b = 0; b < n; ++b) {
        const double s = dt * (std::sqrt(vx[b] * vx[b] + vy[b] * vy[b]) + std::fabs(omega[b]) * radius[b]);
        if (s > m) {
            m = s;
            worst = b;
        }
    }
    return m;
}

}  // namespace grainflow::detail
