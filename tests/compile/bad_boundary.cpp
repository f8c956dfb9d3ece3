// Boundaries that lack something or have it with the wrong signature,
// compiled by compile_fail.cmake one CASE at a time (a test each:
// boundary_compile_fail_<n>, tests/CMakeLists.txt): each must fail to compile
// with the message of boundary::check_boundary
// (include/grainflow/boundary/boundary.hpp) that names what is missing, given
// below (open()/is_open() share a message, and so do the four orifice
// queries: each member is left out on its own). CASE 0 is a complete boundary
// and must compile in a Simulation (so that the failures are the boundary's
// and not the harness's).
//
// CASE 0 and CASE 1 compile a Simulation of the boundary, the user's path:
// what fails must be Simulation's static_asserts, not a constraint on its
// parameters (docs/architecture.md, "Policies"). The other cases call
// check_boundary, the function those static_asserts call, with boundary.hpp
// alone: a Simulation costs a case about 1.5 s of compiling.
// clang-format off
// CASE 1 fails with: boundary: needs `static constexpr std::string_view name`
// CASE 2 fails with: boundary: needs `static constexpr bool has_exits` (false: no after-step work)
// CASE 3 fails with: boundary: needs `const std::vector<geometry::Segment>& segments() const`
// CASE 4 fails with: boundary: needs `const std::vector<geometry::Segment>& segments() const`
// CASE 5 fails with: boundary: needs `Rect container() const` (the silo interior)
// CASE 6 fails with: boundary: needs `Rect container() const` (the silo interior)
// CASE 7 fails with: boundary: needs `void validate(double largest_circle_diameter) const`
// CASE 8 fails with: boundary: needs `void open()` and `bool is_open() const`
// CASE 9 fails with: boundary: needs `void open()` and `bool is_open() const`
// CASE 10 fails with: boundary: needs orifice_count(), circle_outside(x,y,r), orifice_of(x,y) and escaped(x,y)
// CASE 11 fails with: boundary: needs orifice_count(), circle_outside(x,y,r), orifice_of(x,y) and escaped(x,y)
// CASE 12 fails with: boundary: needs orifice_count(), circle_outside(x,y,r), orifice_of(x,y) and escaped(x,y)
// CASE 13 fails with: boundary: needs orifice_count(), circle_outside(x,y,r), orifice_of(x,y) and escaped(x,y)
// clang-format on
#include <string_view>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#if CASE <= 1
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/simulation.hpp>
#endif

namespace gf = grainflow;

/// A closed square box, complete in CASE 0.
struct Walls {
#if CASE != 1
    static constexpr std::string_view name = "walls";
#endif
#if CASE != 2
    static constexpr bool has_exits = false;
#endif
    std::vector<gf::geometry::Segment> segs{{-5, 0, 5, 0, 0}, {5, 0, 5, 10, 1}, {5, 10, -5, 10, 2}, {-5, 10, -5, 0, 3}};
#if CASE == 4  // a copy, not a reference to segments that stay put
    std::vector<gf::geometry::Segment> segments() const { return segs; }
#elif CASE != 3
    const std::vector<gf::geometry::Segment>& segments() const { return segs; }
#endif
#if CASE == 6  // not const
    gf::boundary::Rect container() { return {-5, 5, 0, 10}; }
#elif CASE != 5
    gf::boundary::Rect container() const { return {-5, 5, 0, 10}; }
#endif
#if CASE != 7
    void validate(double) const {}
#endif
#if CASE != 8
    void open() {}
#endif
#if CASE != 9
    bool is_open() const { return false; }
#endif
#if CASE != 10
    int orifice_count() const { return 0; }
#endif
#if CASE != 11
    bool circle_outside(double, double, double) const { return false; }
#endif
#if CASE != 12
    int orifice_of(double, double) const { return -1; }
#endif
#if CASE != 13
    bool escaped(double x, double y) const { return x < -5 || x > 5 || y < 0 || y > 10; }
#endif
};

#if CASE <= 1
int main() {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, Walls>;
    return sizeof(Sim) > 0 ? 0 : 1;
}
#else
static_assert(gf::boundary::check_boundary<Walls>());
int main() {}
#endif
