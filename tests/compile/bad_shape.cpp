// Shapes that lack something, compiled by compile_fail.cmake, one CASE at a
// time (a test each: shape_compile_fail_<n>, tests/CMakeLists.txt): each must
// fail to compile with the message of shape::check_shape
// (include/grainflow/shape/shape.hpp) that names what is missing, given below.
// CASE 0 is a complete shape and must compile (so that the failures are the
// shapes' and not the harness's).
// clang-format off
// CASE 1 fails with: shape policy: needs `static constexpr std::string_view name`
// CASE 2 fails with: shape policy: needs `static constexpr bool one_circle_per_body`
// CASE 3 fails with: shape policy: needs `bool accepts(BodyKind) const`
// CASE 4 fails with: shape policy: needs `BodyGeometry geometry(BodyKind) const`
// clang-format on
#include <string_view>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/simulation.hpp>

namespace gf = grainflow;

struct Shape {
#if CASE != 1
    static constexpr std::string_view name = "user";
#endif
#if CASE != 2
    static constexpr bool one_circle_per_body = true;
#endif
#if CASE == 3
    int accepts(gf::BodyKind) const { return 1; }  // not bool
#else
    bool accepts(gf::BodyKind k) const { return k == gf::BodyKind::disc; }
#endif
#if CASE != 4
    gf::BodyGeometry geometry(gf::BodyKind) const { return gf::shape::disc_geometry({}); }
#endif
};

int main() {
    using Sim = gf::Simulation<Shape, gf::contact::HertzHistory, gf::boundary::Box>;
    return sizeof(Sim) > 0 ? 0 : 1;
}
