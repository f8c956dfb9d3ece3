#pragma once
// Wall segments (zero thickness) and the circle-segment closest point.
// docs/physics.md, "Walls": a circle touches a segment when the distance from its
// centre to the segment's closest point is below its radius; when that point is
// an end point the contact is a corner contact and n runs from the end point to
// the centre (orifice edges are segment ends).
#include <cmath>
#include <cstdint>
#include <string_view>

#include "../error.hpp"
#include "../select_bits.hpp"

namespace grainflow::geometry {

/// The stable key of a circle-wall contact is one 64-bit word,
///   (circle key << wall_id_bits) | wall id,
/// so wall ids lie in [0, max_wall_ids) = [0, 2^20) (checked with the segments:
/// a larger or negative id would give the key of another circle's contact) and
/// circle keys below 2^44 (a simulation holds at most 2^30 bodies, whose circle
/// keys are below 2^31; checked where the keys are made). Keys sort by circle,
/// then wall: the order of the former circle key * 8 + wall id, so histories
/// are carried over in the same order as before (checkpoint format 5).
inline constexpr int wall_id_bits = 20;
inline constexpr int max_wall_ids = 1 << wall_id_bits;
inline constexpr std::uint64_t max_wall_circle_key = std::uint64_t{1} << (64 - wall_id_bits);

/// Key of the contact between the circle with stable key `circle_key` (in
/// [0, max_wall_circle_key)) and the wall with id `wall_id` (in [0, max_wall_ids)).
constexpr std::uint64_t wall_key(std::int64_t circle_key, int wall_id) {
    return (static_cast<std::uint64_t>(circle_key) << wall_id_bits) | static_cast<std::uint64_t>(wall_id);
}
/// The circle key and the wall id of a wall contact key.
constexpr std::int64_t wall_key_circle(std::uint64_t key) { return static_cast<std::int64_t>(key >> wall_id_bits); }
constexpr int wall_key_wall(std::uint64_t key) {
    return static_cast<int>(key & static_cast<std::uint64_t>(max_wall_ids - 1));
}

struct Segment {
    double x0 = 0, y0 = 0;  ///< first end [d]
    double x1 = 0, y1 = 0;  ///< second end [d]
    /// Stable wall id for contact-history keys. The pieces of one wall line (a
    /// side wall cut by an orifice) share an id, so a circle touching the wall
    /// above an orifice keeps its history when the orifice opens. Two pieces of
    /// one line are never touched by one circle at once, because an orifice is
    /// wider than the largest circle (checked by the boundaries).
    int wall_id = 0;

    double length() const { return std::hypot(x1 - x0, y1 - y0); }
    /// `state` is added to the segment's name in messages (e.g. "(orifices open)").
    void validate(int index, std::string_view state = "") const {
        const std::string what = detail::cat("wall segment ", index, state.empty() ? "" : " ", state);
        require_finite(detail::cat(what, " x0"), x0);
        require_finite(detail::cat(what, " y0"), y0);
        require_finite(detail::cat(what, " x1"), x1);
        require_finite(detail::cat(what, " y1"), y1);
        require(length() > 0, what, " has zero length at (", x0, ", ", y0, ")");
        require(wall_id >= 0 && wall_id < max_wall_ids, what, " has wall id ", wall_id, ", outside [0, ", max_wall_ids,
                ") (the id fills the low ", wall_id_bits, " bits of the wall contact key)");
    }
};

/// Closest point of segment s to (px, py); `corner` tells whether it is an end point.
struct ClosestPoint {
    double x, y;
    bool corner;
};

/// Branch-free (select_bits.hpp), so that the wall loop vectorises without masked operations.
inline ClosestPoint closest_point(const Segment& s, double px, double py) {
    const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
    const double t = ((px - s.x0) * ex + (py - s.y0) * ey) / (ex * ex + ey * ey);
    const bool before = t <= 0.0, after = t >= 1.0;
    const double ix = s.x0 + t * ex, iy = s.y0 + t * ey;
    return {select_bits(before, s.x0, select_bits(after, s.x1, ix)), select_bits(before, s.y0, select_bits(after, s.y1, iy)),
            static_cast<bool>(before | after)};
}

/// Squared distance from (px, py) to the segment.
inline double distance2(const Segment& s, double px, double py) {
    const ClosestPoint q = closest_point(s, px, py);
    return (px - q.x) * (px - q.x) + (py - q.y) * (py - q.y);
}

}  // namespace grainflow::geometry
