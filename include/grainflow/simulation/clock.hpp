#pragma once
// The simulation's clock: the step count and the time, kept as the time and
// step count at the last change of the time step (or at the opening of the
// orifices) plus the steps since, times dt, so that the time is the same
// after any number of steps whatever their history (no running sum of dt).
#include <cstdint>

namespace grainflow {

struct Clock {
    double time = 0;
    std::int64_t step = 0;
    double time_origin = 0;        ///< time at the last change of dt (or the opening)
    std::int64_t step_origin = 0;  ///< step count then

    /// The time after `step` steps by this clock, at time step dt.
    double time_at(std::int64_t s, double dt) const { return time_origin + static_cast<double>(s - step_origin) * dt; }
    /// One step more.
    void advance(double dt) {
        ++step;
        time = time_at(step, dt);
    }
    /// t = 0, step 0 (the opening of the orifices).
    void restart() { *this = Clock{}; }
    /// A new time step from now on: the origin moves here.
    void set_origin() {
        time_origin = time;
        step_origin = step;
    }
};

}  // namespace grainflow
