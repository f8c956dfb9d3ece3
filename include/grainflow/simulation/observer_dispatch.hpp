#pragma once
// The observers' hooks (observe/observer.hpp) called over a simulation's
// observer tuple by a fold: each hook is detected at compile time, so an
// observer without it costs nothing. `Sim` is the simulation type the sample
// hook is asked about (observe::HasSampleHook<O, Sim>).
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <tuple>

#include "../error.hpp"
#include "../observe/observer.hpp"

namespace grainflow::detail {

/// Every observer that samples says how often, with a positive step count
/// (sample_due takes the step count modulo it).
template <class Sim, class... O>
void check_sample_every(const std::tuple<O...>& observers) {
    std::size_t index = 0;
    auto check = [&](const auto& o) {
        if constexpr (observe::HasSampleHook<std::decay_t<decltype(o)>, Sim>) {
            const auto every = static_cast<std::int64_t>(o.sample_every());
            require(every > 0, "observer ", index, ": sample_every() must be > 0, got ", every);
        }
        ++index;
    };
    std::apply([&](const auto&... obs) { (check(obs), ...); }, observers);
}

/// Whether observer o samples after step s.
template <class Sim, class O>
bool sample_due(const O& o, std::int64_t s) {
    if constexpr (observe::HasSampleHook<O, Sim>)
        return s % o.sample_every() == 0;
    else
        return false;
}

/// Whether some observer samples after step s (its contact records must be stored).
template <class Sim, class... O>
bool sampling_due(const std::tuple<O...>& observers, std::int64_t s) {
    bool due = false;
    std::apply([&](const auto&... obs) { ((due = due || sample_due<Sim>(obs, s)), ...); }, observers);
    return due;
}

/// The observers due after step s sample sim, in the tuple's order.
template <class Sim, class... O>
void sample_observers(std::tuple<O...>& observers, const Sim& sim, std::int64_t s) {
    auto sample = [&](auto& o) {
        if constexpr (observe::HasSampleHook<std::decay_t<decltype(o)>, Sim>) {
            if (s % o.sample_every() == 0) o.sample(sim);
        }
    };
    std::apply([&](auto&... obs) { (sample(obs), ...); }, observers);
}

/// A discharge event given to every observer with the hook, in the tuple's order.
template <class... O>
void notify_discharge(std::tuple<O...>& observers, const DischargeEvent& e) {
    auto notify = [&](auto& o) {
        if constexpr (observe::HasDischargeHook<std::decay_t<decltype(o)>>) o.on_discharge(e);
    };
    std::apply([&](auto&... obs) { (notify(obs), ...); }, observers);
}

}  // namespace grainflow::detail
