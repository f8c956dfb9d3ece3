#pragma once
// BodyKind: the kind of a body, stored per body (an int8 column, state.hpp).
// The ground floor of the state: it names kinds and nothing else; what a kind
// is made of (its circles, mass and inertia) is a shape's (shape/shape.hpp).
#include <array>
#include <cstdint>
#include <string_view>

#include "error.hpp"

namespace grainflow {

/// The kind of a body, stored per body (an int8 column) in every scene. The
/// named values are the study's; a user shape uses any value in [0, max_kinds)
/// (BodyKind{2} for a trimer, say) and names it with kind_name().
enum class BodyKind : std::int8_t { disc = 0, dumbbell = 1 };

/// Kinds a scene may hold: BodyKind{0} .. BodyKind{max_kinds - 1}.
inline constexpr int max_kinds = 8;

/// "disc", "dumbbell", or "kind N" for a user's kind N.
inline std::string_view to_string(BodyKind k) {
    static constexpr std::array<std::string_view, max_kinds> names{"disc",   "dumbbell", "kind 2", "kind 3",
                                                                   "kind 4", "kind 5",   "kind 6", "kind 7"};
    const int i = static_cast<int>(k);
    return i >= 0 && i < max_kinds ? names[static_cast<std::size_t>(i)] : std::string_view("(invalid kind)");
}
/// Parses "disc" or "dumbbell"; any other name is an error that lists the known ones.
inline BodyKind body_kind_from_string(std::string_view name) {
    if (name == "disc") return BodyKind::disc;
    if (name == "dumbbell") return BodyKind::dumbbell;
    throw error(detail::cat("unknown body kind '", name, "' (known: disc, dumbbell)"));
}

}  // namespace grainflow
