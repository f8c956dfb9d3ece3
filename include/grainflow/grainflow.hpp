#pragma once
// The one include for users. The project's own tests include the headers they
// use (compile times); only tests/smoke.cpp includes this one.
#include "boundary/boundary.hpp"
#include "boundary/hopper.hpp"
#include "boundary/silos.hpp"
#include "contact/contact.hpp"
#include "contact/hertz_history.hpp"
#include "error.hpp"
#include "fill.hpp"
#include "geometry/segment.hpp"
#include "neighbor/verlet_list.hpp"
#include "observe/flow_rate.hpp"
#include "observe/observer.hpp"
#include "random.hpp"
#include "reinsertion.hpp"
#include "shape/shape.hpp"
#include "simulation.hpp"
#include "state.hpp"
