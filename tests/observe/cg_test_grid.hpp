#pragma once
// The coarse-graining tests' grid: a CoarseGrainDef of the rectangle
// [x0, x1] x [y0, y1] with spacing h, every other setting its default
// (tests/observe/coarse_grain.cpp, tests/observe/cg_derived_fields.cpp).
#include <grainflow/observe/coarse_grain.hpp>

namespace cg_test {
inline grainflow::observe::CoarseGrainDef grid_def(double x0, double x1, double y0, double y1, double h) {
    grainflow::observe::CoarseGrainDef d;
    d.x0 = x0;
    d.x1 = x1;
    d.y0 = y0;
    d.y1 = y1;
    d.spacing = h;
    return d;
}
}  // namespace cg_test
