#pragma once
// Boundary policies: the walls of a scene, its orifices, and what counts as a
// body having left. The simulation asks a boundary for
//   segments()                the current wall segments (they change when orifices open),
//   container()               the silo interior (x range, base, top of the walls),
//   circle_outside(x, y, r)   whether a circle has fully left through an orifice side,
//   orifice_of(x, y)          which orifice a leaving body went through,
//   escaped(x, y)             whether a circle centre is where no body can legally be
//                             (the guard against bodies tunnelling through a wall).
// and, if it has it (optional),
//   set_largest_bounding_radius(R)   the largest bounding radius of the bodies present,
//                             given at construction and after every load, from which
//                             a silo derives the tolerance of escaped() near an
//                             orifice (EscapeSlack below).
// A boundary with `has_exits == false` (a closed box) costs nothing after the step.
#include <concepts>
#include <string_view>
#include <vector>

#include "../geometry/segment.hpp"

namespace grainflow::boundary {

/// An axis-aligned rectangle [d].
struct Rect {
    double x_min = 0, x_max = 0, y_min = 0, y_max = 0;
    double width() const { return x_max - x_min; }
    double height() const { return y_max - y_min; }
};

/// The tolerance of a silo's escaped() beside an open orifice: how far outside
/// the orifice (beyond an edge along the wall line, or away from the opening)
/// a circle centre of a body still passing through it can be. A body not yet
/// outside has a circle A within its radius r_A of the opening; another circle
/// B of the body is at most 2 R_b - r_A - r_B from A (every circle lies within
/// the bounding radius R_b of the body's centre), so B's centre is at most
/// 2 R_b - r_B < 2 R_b outside. The slack is 2 R_b (R_b the largest bounding
/// radius present), which leaves the smallest circle radius as margin for an
/// overlap with the edge and a step's motion: sqrt 2 for the study's discs, 2
/// for dumbbells (the former fixed value). Before a simulation sets it, R_b = 1.
class EscapeSlack {
public:
    void set_largest_bounding_radius(double r) {
        require_positive("largest bounding radius (escape tolerance)", r);
        slack_ = 2 * r;
    }
    /// 2 R_b [d]
    double escape_slack() const { return slack_; }

private:
    double slack_ = 2.0;
};

/// What every silo shares: EscapeSlack; walls as segments that Derived::build()
/// writes (reading is_open()) at construction and again when the orifices open;
/// the container of side walls at x = +-half_width from the base to wall_height
/// (Derived::def()). Derived befriends WalledSilo<Derived> for build().
template <class Derived>
class WalledSilo : public EscapeSlack {
public:
    const std::vector<geometry::Segment>& segments() const { return segments_; }
    Rect container() const {
        const auto& def = static_cast<const Derived&>(*this).def();
        return {-def.half_width, def.half_width, 0.0, def.wall_height};
    }
    void open() {
        open_ = true;
        static_cast<Derived&>(*this).build();
    }
    bool is_open() const { return open_; }

protected:
    std::vector<geometry::Segment> segments_;  ///< written by Derived::build()

private:
    bool open_ = false;
};

/// validate() of a silo with one orifice of width W between side walls at
/// x = +-half_width: both W and the silo's width exceed the largest circle
/// diameter (the messages name `orifice` and `silo`).
inline void require_one_orifice_fits(std::string_view orifice, double width, std::string_view silo,
                                     double half_width, double largest_circle_diameter) {
    require(width > largest_circle_diameter, orifice, " (", width, ") must exceed the largest circle diameter (",
            largest_circle_diameter, ")");
    require(2 * half_width > largest_circle_diameter, silo, " ", 2 * half_width, " cannot hold a circle of diameter ",
            largest_circle_diameter);
}

/// Gives a boundary that derives its escape tolerance from the bodies present
/// (EscapeSlack) the largest bounding radius of those bodies; other boundaries
/// have none to set.
template <class B>
void set_largest_bounding_radius(B& boundary, double r) {
    if constexpr (requires { boundary.set_largest_bounding_radius(r); }) boundary.set_largest_bounding_radius(r);
}

template <class B>
concept BoundaryPolicy = requires(B b, const B cb, double x, double y, double r) {
    { B::name } -> std::convertible_to<std::string_view>;
    { B::has_exits } -> std::convertible_to<bool>;
    { cb.segments() } -> std::same_as<const std::vector<geometry::Segment>&>;
    { cb.container() } -> std::same_as<Rect>;
    {cb.validate(r)};
    {b.open()};
    { cb.is_open() } -> std::same_as<bool>;
    { cb.orifice_count() } -> std::convertible_to<int>;
    { cb.circle_outside(x, y, r) } -> std::same_as<bool>;
    { cb.orifice_of(x, y) } -> std::convertible_to<int>;
    { cb.escaped(x, y) } -> std::same_as<bool>;
};

template <class B>
constexpr bool check_boundary() {
    static_assert(
        requires { B::name; }, "boundary: needs `static constexpr std::string_view name`");
    static_assert(
        requires { B::has_exits; }, "boundary: needs `static constexpr bool has_exits` (false: no after-step work)");
    static_assert(
        requires(const B b) {
            { b.segments() } -> std::same_as<const std::vector<geometry::Segment>&>;
        },
        "boundary: needs `const std::vector<geometry::Segment>& segments() const`");
    static_assert(
        requires(const B b) {
            { b.container() } -> std::same_as<Rect>;
        },
        "boundary: needs `Rect container() const` (the silo interior)");
    static_assert(
        requires(const B b) { b.validate(1.0); },
        "boundary: needs `void validate(double largest_circle_diameter) const`");
    static_assert(
        requires(B b, const B cb) {
            b.open();
            { cb.is_open() } -> std::same_as<bool>;
        },
        "boundary: needs `void open()` and `bool is_open() const`");
    static_assert(
        requires(const B b) {
            { b.orifice_count() } -> std::convertible_to<int>;
            { b.circle_outside(0.0, 0.0, 1.0) } -> std::same_as<bool>;
            { b.orifice_of(0.0, 0.0) } -> std::convertible_to<int>;
            { b.escaped(0.0, 0.0) } -> std::same_as<bool>;
        },
        "boundary: needs orifice_count(), circle_outside(x,y,r), orifice_of(x,y) and escaped(x,y)");
    return BoundaryPolicy<B>;
}

/// A closed rectangular box: four walls, no orifice.
class Box {
public:
    static constexpr std::string_view name = "box";
    static constexpr bool has_exits = false;

    Box() : Box(Rect{-50, 50, 0, 100}) {}
    explicit Box(Rect r) : rect_(r) {
        require_rectangle("box", {"x_min", "x_max", "y_min", "y_max"}, r.x_min, r.x_max, r.y_min, r.y_max);
        segments_ = {{r.x_min, r.y_min, r.x_max, r.y_min, 0},
                     {r.x_max, r.y_min, r.x_max, r.y_max, 1},
                     {r.x_max, r.y_max, r.x_min, r.y_max, 2},
                     {r.x_min, r.y_max, r.x_min, r.y_min, 3}};
    }

    const std::vector<geometry::Segment>& segments() const { return segments_; }
    Rect container() const { return rect_; }
    void validate(double largest_circle_diameter) const {
        require(rect_.width() > largest_circle_diameter && rect_.height() > largest_circle_diameter, "box ",
                rect_.width(), " x ", rect_.height(), " cannot hold a circle of diameter ", largest_circle_diameter);
    }
    void open() {}
    bool is_open() const { return false; }
    int orifice_count() const { return 0; }
    bool circle_outside(double, double, double) const { return false; }
    int orifice_of(double, double) const { return -1; }
    bool escaped(double x, double y) const {
        return x < rect_.x_min || x > rect_.x_max || y < rect_.y_min || y > rect_.y_max;
    }

private:
    Rect rect_;
    std::vector<geometry::Segment> segments_;
};

static_assert(check_boundary<Box>());

}  // namespace grainflow::boundary
