// The compiled Simulation types of the hopper silo (apps/run.hpp), in a
// translation unit of their own: the three silos build in parallel.
#include "run.hpp"

int app::run_hopper(const Request& q) { return run_silo<grainflow::boundary::Hopper>(q); }
