// The contact loops that the compiler vectorises, instantiated for
// tests/compile/vectorised.cmake: the law over a staged block
// (detail::staged_block, general and uniform radii) and the wall loop
// (detail::wall_kernel), with the study's law.
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/detail/circle_rows.hpp>
#include <grainflow/detail/step_kernels.hpp>

namespace gd = grainflow::detail;
using Law = grainflow::contact::HertzHistory;

template void gd::staged_block<true, Law, 2>(const Law&, double, double, double, gd::Block<2>&);
template void gd::staged_block<false, Law, 2>(const Law&, double, double, double, gd::Block<2>&);
template void gd::wall_kernel<Law, 2>(const Law&, double, std::size_t, const grainflow::index_t* __restrict,
                                      const grainflow::index_t* __restrict, const grainflow::geometry::Segment* __restrict,
                                      const double* __restrict, const double* __restrict, const double* __restrict,
                                      const double* __restrict, const double* __restrict, const double* __restrict,
                                      const double* __restrict, double* __restrict, double* __restrict,
                                      double* __restrict, std::array<double*, 2>);
