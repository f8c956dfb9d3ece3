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
//
// An observer is reached by its type, find_observer<FlowRate>(sim), not by
// its place in the Simulation's parameter list: a type the simulation does not
// observe with, or observes with twice, is a compile error that says so.
#include <cstddef>
#include <cstdint>
#include <type_traits>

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

namespace detail {

/// The observer types of a Simulation<Shape, Law, Boundary, Observers...>:
/// the class template's parameters after the first three.
template <class Sim>
struct observer_types;
template <template <class, class, class, class...> class S, class Shape, class Law, class Boundary, class... Obs>
struct observer_types<S<Shape, Law, Boundary, Obs...>> {
    /// How many of the observers are of type T.
    template <class T>
    static constexpr std::size_t count = (std::size_t{0} + ... + std::size_t{std::is_same_v<T, Obs>});
    /// The position of the first observer of type T (the observer count if none).
    template <class T>
    static constexpr std::size_t index = [] {
        constexpr bool same[] = {std::is_same_v<T, Obs>..., true};
        std::size_t i = 0;
        while (!same[i]) ++i;
        return i;
    }();
};

}  // namespace detail

namespace observe {

/// The observer of type T of `sim` (a Simulation, const or not): a reference
/// to it, through Simulation's observer<I>(). A compile error when `sim` has
/// no observer of type T, or more than one (then reach each by its index).
template <class T, class Sim>
auto find_observer(Sim& sim) -> std::conditional_t<std::is_const_v<Sim>, const T&, T&> {
    using Types = grainflow::detail::observer_types<std::remove_const_t<Sim>>;
    constexpr std::size_t n = Types::template count<T>;
    static_assert(n != 0, "find_observer<T>(sim): the simulation has no observer of type T (its observers are "
                          "the Simulation's template parameters after the boundary)");
    static_assert(n < 2, "find_observer<T>(sim): the simulation has more than one observer of type T; reach "
                         "each by its position, sim.observer<I>()");
    if constexpr (n == 1)
        return sim.template observer<Types::template index<T>>();
    else
        __builtin_unreachable();
}

}  // namespace observe
}  // namespace grainflow
