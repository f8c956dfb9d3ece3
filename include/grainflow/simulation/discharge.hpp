#pragma once
// Discharge and reinsertion (boundaries with exits, once the orifices are
// open): which bodies have left the silo, the discharge events that record
// them, and their reinsertion on top (reinsertion.hpp), with the energy the
// run's guard must count as added (detail::EnergyGuard).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "../detail/guard.hpp"
#include "../observe/observer.hpp"
#include "../reinsertion.hpp"
#include "body_store.hpp"
#include "diagnostics.hpp"

namespace grainflow {

/// Whether body b is outside the silo: every circle of it (a one-circle body: itself).
template <class Boundary, bool OneCircle>
bool body_outside(const Boundary& boundary, const BodyStore<OneCircle>& store, std::size_t b) {
    const Bodies& B = store.bodies;
    if constexpr (OneCircle) {
        return boundary.circle_outside(B.x[b], B.y[b], B.radius[b]);
    } else {
        const Circles& C = store.circles;
        const auto c0 = static_cast<std::size_t>(B.first_circle[b]);
        for (int k = 0; k < B.n_circles[b]; ++k) {
            const std::size_t c = c0 + static_cast<std::size_t>(k);
            if (!boundary.circle_outside(C.x[c], C.y[c], C.radius[c])) return false;
        }
        return true;
    }
}

/// Whether body b has left the silo (its centre outside, then each circle):
/// the test of the step's exit count and of Discharge::discharge_and_reinsert.
template <class Boundary, bool OneCircle>
bool body_left(const Boundary& boundary, const BodyStore<OneCircle>& store, std::size_t b) {
    return boundary.circle_outside(store.bodies.x[b], store.bodies.y[b], 0.0) && body_outside(boundary, store, b);
}

/// The discharge events of a run and the reinsertion of the bodies that left.
struct Discharge {
    std::vector<DischargeEvent> events;  ///< every body that left, in order (checkpointed)

    /// Every body that has left (in body order) recorded as an event, given to
    /// `notify`, reinserted on top and its id added to `erased_ids` (sorted:
    /// the next rebuild drops its histories); the energy reinsertion added is
    /// counted in `guard`. Returns whether some body left (then its circles
    /// must be placed again and the lists rebuilt before anything moves).
    template <class Boundary, bool OneCircle, class Notify>
    bool discharge_and_reinsert(const Boundary& boundary, BodyStore<OneCircle>& store, Reinserter& reinserter,
                                double time, std::int64_t step, double gravity, std::vector<std::int64_t>& erased_ids,
                                detail::EnergyGuard& guard, Notify&& notify) {
        Bodies& B = store.bodies;
        const std::size_t n = B.size();
        exits_.clear();
        for (std::size_t b = 0; b < n; ++b)
            if (body_left(boundary, store, b)) exits_.push_back(b);
        if (exits_.empty()) return false;
        for (std::size_t b : exits_) {
            DischargeEvent e;
            e.time = time;
            e.body = B.id[b];
            e.kind = B.kind[b];
            e.mass = B.mass[b];
            e.orifice = boundary.orifice_of(B.x[b], B.y[b]);
            e.x = B.x[b];
            e.y = B.y[b];
            e.vx = B.vx[b];
            e.vy = B.vy[b];
            events.push_back(e);
            notify(e);
            const double e_exit = diagnostics::body_energy(B, b, gravity);
            reinserter.place(B, store.axis_x, store.axis_y, b, boundary.container(), step);
            const double gain = diagnostics::body_energy(B, b, gravity) - e_exit;  // the energy guard's only source
            guard.gain += gain;
            guard.total_gain += gain;
            erased_ids.push_back(B.id[b]);
        }
        std::sort(erased_ids.begin(), erased_ids.end());
        return true;
    }

private:
    std::vector<std::size_t> exits_;  ///< scratch: the bodies that left in this step
};

}  // namespace grainflow
