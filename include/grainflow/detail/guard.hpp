#pragma once
// The run's guard (docs/accuracy.md, "Stability"): what its checks see of a
// simulation (GuardScene), the energy bookkeeping between rebuilds
// (EnergyGuard) and the motion reduction it runs at every neighbour-list
// rebuild. The checks themselves, and their messages, are
// include/grainflow/detail/guard_checks.hpp; the overlaps and energies are reductions of
// include/grainflow/simulation/diagnostics.hpp.
//
// Nothing here runs in the step's hot loops: a rebuild happens every ten to a
// few hundred steps, and each reduction is one pass over the bodies or the
// contact list that the rebuild is about to replace (the same order of work
// as the rebuild's own distance computations).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "../geometry/segment.hpp"
#include "../neighbor/verlet_list.hpp"
#include "../simulation/def.hpp"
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

/// What the guard's checks read of a simulation: its parameters, law, bodies,
/// circles and contact lists, and the step and time its messages name.
template <class Law, int H>
struct GuardScene {
    const SimulationDef& def;
    const Law& law;
    const Bodies& bodies;
    CircleView circles;
    const index_t* circle_body;  ///< the body of each circle (null: one circle a body, the same index)
    const neighbor::ContactList<H>& pairs;
    const neighbor::ContactList<H>& walls;
    const std::vector<geometry::Segment>& segments;
    std::string_view boundary_name;
    double container_height;
    double contact_time;       ///< the shortest estimated contact time (the time-step check's)
    double max_circle_radius;  ///< of the kinds present
    std::int64_t step;         ///< the step the messages name
    double time;               ///< and its time
    /// No force evaluation since load() or open_orifices(): the wall list may
    /// hold the closed walls' segments, the velocities are the user's.
    bool no_forces_yet;

    std::size_t body_of(std::size_t c) const {
        return circle_body == nullptr ? c : static_cast<std::size_t>(circle_body[c]);
    }
};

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
