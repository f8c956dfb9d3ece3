// The compiled Simulation types of the lateral silo (apps/run.hpp), in a
// translation unit of their own: the three silos build in parallel.
#include "run.hpp"

int app::run_lateral(const Request& q) { return run_silo<grainflow::boundary::LateralOrifice>(q); }
