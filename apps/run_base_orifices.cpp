// The compiled Simulation types of the base_orifices silo (apps/run.hpp), in a
// translation unit of their own: the three silos build in parallel.
#include "run.hpp"

int app::run_base_orifices(const Request& q) { return run_silo<grainflow::boundary::BaseOrifices>(q); }
