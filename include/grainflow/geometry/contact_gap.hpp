#pragma once
// The geometry of a contact, worked out in one place: the separation of two
// circles (or of a circle and a wall segment), whether they touch, and by how
// much they overlap, R_a + R_b - |r|. Every diagnostic that asks it (the
// energies, the contact counts, the initial-overlap check, the guard's
// overlaps and energy, fill::bed_stats) is a reduction over these, through
// for_each_pair_gap and for_each_wall_gap over a contact list
// (include/grainflow/simulation/diagnostics.hpp). The step's own contact
// kernel (detail::contact_response, include/grainflow/detail/step_kernels.hpp)
// makes the same test, detail::touches, on the same operations.
#include <cmath>
#include <cstddef>
#include <vector>

#include "../state.hpp"
#include "segment.hpp"

namespace grainflow::geometry {

/// Two circles a and b: the separation r = c_a - c_b and the sum of the radii.
struct PairGap {
    double dx = 0, dy = 0;  ///< c_a - c_b [d]
    double rs = 0;          ///< R_a + R_b [d]

    double distance2() const { return dx * dx + dy * dy; }
    /// |r| < R_a + R_b, on the squared distance (a NaN position does not touch).
    bool touching() const { return distance2() < rs * rs; }
    /// R_a + R_b - |r|, |r| the square root of distance2() (the guard's and
    /// the initial check's form).
    double overlap() const { return rs - std::sqrt(distance2()); }
    /// R_a + R_b - |r|, |r| from std::hypot: the energies' form. hypot rounds
    /// once where sqrt(dx dx + dy dy) rounds three times, so the two differ in
    /// the last bit now and then; each diagnostic keeps the form it always had,
    /// so that its figures keep their bits.
    double overlap_hypot() const { return rs - std::hypot(dx, dy); }
};

inline PairGap pair_gap(double xa, double ya, double ra, double xb, double yb, double rb) {
    return {xa - xb, ya - yb, ra + rb};
}

/// A circle and a wall segment: the squared distance from the centre to the
/// segment's closest point, and the circle's radius.
struct WallGap {
    double d2 = 0;  ///< squared distance to the segment [d^2]
    double r = 0;   ///< the circle's radius [d]

    bool touching() const { return d2 < r * r; }
    double overlap() const { return r - std::sqrt(d2); }
};

inline WallGap wall_gap(const Segment& s, double x, double y, double r) { return {distance2(s, x, y), r}; }

/// f(k, i, j, gap) for every pair k of a contact list (circles i = a[k], j =
/// b[k]), in list order, touching or not.
template <class List, class F>
void for_each_pair_gap(const CircleView& c, const List& pairs, F&& f) {
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const auto i = static_cast<std::size_t>(pairs.a[k]), j = static_cast<std::size_t>(pairs.b[k]);
        f(k, i, j, pair_gap(c.x[i], c.y[i], c.radius[i], c.x[j], c.y[j], c.radius[j]));
    }
}

/// f(k, i, gap) for every circle-wall contact k of a list (circle i = a[k],
/// segment b[k]), in list order, touching or not.
template <class List, class F>
void for_each_wall_gap(const CircleView& c, const List& walls, const std::vector<Segment>& segments, F&& f) {
    for (std::size_t k = 0; k < walls.size(); ++k) {
        const auto i = static_cast<std::size_t>(walls.a[k]);
        f(k, i, wall_gap(segments[static_cast<std::size_t>(walls.b[k])], c.x[i], c.y[i], c.radius[i]));
    }
}

}  // namespace grainflow::geometry
