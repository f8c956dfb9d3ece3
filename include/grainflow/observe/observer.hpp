#pragma once
// Observers: zero or more policies appended to Simulation<...>. Every hook is
// optional and detected at compile time; an observer that declares none of them
// costs nothing, and with no observers the step is the bare integrator.
//
//   void on_discharge(const DischargeEvent&)   each body that left through an orifice
//   std::int64_t sample_every() const          steps between samples (> 0, checked at construction)
//   template <class Sim> void sample(const Sim&)  after the step, every sample_every steps,
//                                               before discharge and reinsertion: one instant
//                                               (positions, velocities, sim.contacts())
// Simulation::load() resets each observer to its state at construction (a
// copy) and replays the checkpoint's discharge events into it.
#include <cstdint>

namespace grainflow {

/// One body that left the silo through an orifice (and was reinserted on top).
struct DischargeEvent {
    double time = 0;           ///< simulation time of the exit [sqrt(d/g)]
    std::int64_t body = 0;     ///< stable body id
    std::int8_t kind = 0;      ///< BodyKind
    double mass = 0;           ///< [rho d^2]
    std::int32_t orifice = 0;  ///< index of the orifice it went through
    double x = 0, y = 0;       ///< centre of mass when it was found outside [d]
    double vx = 0, vy = 0;     ///< velocity then [sqrt(g d)]
};

namespace observe {

template <class O>
concept HasDischargeHook = requires(O o, const DischargeEvent& e) {
    o.on_discharge(e);
};

template <class O, class Sim>
concept HasSampleHook = requires(O o, const O co, const Sim& s) {
    { co.sample_every() } -> std::convertible_to<std::int64_t>;
    o.sample(s);
};

}  // namespace observe
}  // namespace grainflow
