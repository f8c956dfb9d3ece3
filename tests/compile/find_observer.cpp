// observe::find_observer<T>(sim): an observer reached by its type. CASE 0
// compiles (each type once, a const simulation too); CASE 1 asks for a type
// the simulation does not observe with, CASE 2 for one it observes with twice:
// each fails with find_observer's own message (include/grainflow/observe/observer.hpp),
// given below, not std::get's (tests/compile/compile_fail.cmake, a test a case:
// find_observer_compile_fail_<n>).
// Bug it catches: a lookup that returns the wrong observer, or fails with the
// compiler's generic message instead of saying what is wrong.
// clang-format off
// CASE 1 fails with: find_observer<T>(sim): the simulation has no observer of type T
// CASE 2 fails with: find_observer<T>(sim): the simulation has more than one observer of type T
// clang-format on
#include <type_traits>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/observe/order_parameter.hpp>
#include <grainflow/observe/region_stats.hpp>
#include <grainflow/simulation.hpp>

namespace gf = grainflow;
using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice,
                           gf::observe::FlowRate, gf::observe::OrderParameter
#if CASE == 2
                           ,
                           gf::observe::FlowRate
#endif
                           >;

double use(Sim& sim, const Sim& still) {
    static_assert(
        std::is_same_v<decltype(gf::observe::find_observer<gf::observe::FlowRate>(sim)), gf::observe::FlowRate&>);
    static_assert(std::is_same_v<decltype(gf::observe::find_observer<gf::observe::FlowRate>(still)),
                                 const gf::observe::FlowRate&>);
#if CASE == 1
    (void)gf::observe::find_observer<gf::observe::RegionStats>(sim);
#endif
    (void)gf::observe::find_observer<gf::observe::OrderParameter>(sim);
    return gf::observe::find_observer<gf::observe::FlowRate>(still).total(0).rate;
}

int main() {}
