#pragma once
// run_keeping_last_good: Simulation::run with a checkpoint of the last good
// state (opt-in). The guard (docs/accuracy.md, "Stability") throws
// numerical_error mid-step, where no consistent state exists to save; this
// runs in chunks of `every` steps and saves the state after each chunk that
// completed (Simulation::save: whole or absent), so that when the guard fires
// the file holds a state at most `every` steps before it, which a program can
// load, inspect or rerun with a smaller step. The error is rethrown with the
// file's name and step appended. Cost: one save per chunk (docs/accuracy.md).
#include <cstdint>
#include <string>

#include "error.hpp"

namespace grainflow {

/// Runs `steps` steps of `sim`, saving it to `path` at the start and after
/// every `every` steps; on numerical_error, rethrows it with "; the last good
/// state (step S, t = T) is in PATH" appended. Returns the steps taken.
template <class Sim>
std::int64_t run_keeping_last_good(Sim& sim, std::int64_t steps, std::int64_t every, const std::string& path) {
    require(steps >= 0, "number of steps must be >= 0, got ", steps);
    require(every > 0, "last-good checkpoint interval must be > 0 steps, got ", every);
    require(!path.empty(), "last-good checkpoint path must not be empty");
    sim.save(path);
    std::int64_t saved_step = sim.step_count(), done = 0;
    double saved_time = sim.time();
    while (done < steps) {
        const std::int64_t n = steps - done < every ? steps - done : every;
        try {
            sim.run(n);
        } catch (const numerical_error& e) {
            throw numerical_error(detail::cat(e.what(), "; the last good state (step ", saved_step, ", t = ",
                                              saved_time, ") is in ", path));
        }
        done += n;
        sim.save(path);
        saved_step = sim.step_count();
        saved_time = sim.time();
    }
    return done;
}

}  // namespace grainflow
