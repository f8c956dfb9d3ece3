#pragma once
// boundary::Hopper: the classic silo with a converging bottom (origin at the
// centre of the orifice, y up):
//
//      |                         |   vertical walls x = +-half_width, from the
//      |                         |   junction height h_j up to wall_height
//      +  (-hw, h_j)   (hw, h_j) +
//       \                       /    inclined walls, half_angle from the vertical,
//        \                     /     h_j = (half_width - W/2) / tan(half_angle)
//         \___________________/
//      (-W/2, 0)  orifice   (W/2, 0)  closed by a base segment until open()
//
// Five walls with their own ids (a circle in a junction corner touches two of
// them at once, so they cannot share an id): base 0, left 1, right 2 (the
// vertical walls, as in the other silos), left incline 3, right incline 4.
// The container (reinsertion, the time-step check, the initial-body check) is
// the rectangle [-half_width, half_width] x [0, wall_height] around it: the
// simulation reinserts bodies across its whole width, which is inside the
// hopper above the junction only, so the bed at the opening must reach the
// vertical part (the reinsertion band starts `gap` above its top); a body
// placed below the junction outside an inclined wall is stopped by the guard
// (escaped) at the next rebuild. Fill above the junction too: fill::place
// takes a rectangle.
#include <cmath>
#include <numbers>
#include <string_view>
#include <vector>

#include "boundary.hpp"
#include "silos.hpp"  // wall_ids

namespace grainflow::boundary {

namespace wall_ids {
inline constexpr int left_incline = 3, right_incline = 4;
}

class Hopper : public WalledSilo<Hopper> {
public:
    static constexpr std::string_view name = "hopper";
    static constexpr bool has_exits = true;

    struct Def {
        double half_width = 20.0;    ///< vertical walls at x = +-half_width [d]
        double wall_height = 100.0;  ///< top of the vertical walls [d]; above the loose fill
        double width = 8.0;          ///< orifice width W, centred on x = 0 at y = 0 [d]
        double half_angle = 30.0;    ///< angle of each inclined wall from the vertical [degrees], in (0, 90)
    };

    Hopper() : Hopper(Def{}) {}
    explicit Hopper(const Def& def) : def_(def) {
        require_positive("hopper half_width", def.half_width);
        require_positive("hopper wall_height", def.wall_height);
        require_positive("hopper orifice width W", def.width);
        require_finite("hopper half_angle", def.half_angle);
        require(def.half_angle > 0 && def.half_angle < 90, "hopper half_angle (", def.half_angle,
                " degrees from the vertical) must lie in (0, 90) degrees, both excluded");
        require(def.width < 2 * def.half_width, "hopper orifice width W (", def.width,
                ") must be less than the hopper's width 2 half_width (", 2 * def.half_width,
                ") for the inclined walls to fit inside it");
        tan_ = std::tan(def.half_angle * (std::numbers::pi / 180.0));
        junction_ = (def.half_width - 0.5 * def.width) / tan_;
        require(junction_ < def.wall_height, "hopper inclined walls (half_angle ", def.half_angle, " degrees, W ",
                def.width, ", half_width ", def.half_width, ") reach y = ", junction_,
                ", not below the wall top (wall_height = ", def.wall_height, ")");
        build();
    }

    const Def& def() const { return def_; }
    /// Height of the junctions of the inclined and vertical walls [d].
    double junction_height() const { return junction_; }
    /// x of the right inclined wall at height y in [0, junction_height()] (the left one is its mirror).
    double incline_x(double y) const { return 0.5 * def_.width + y * tan_; }

    void validate(double largest_circle_diameter) const {
        require_one_orifice_fits("hopper orifice width W", def_.width, "hopper width", def_.half_width,
                                 largest_circle_diameter);
    }
    int orifice_count() const { return 1; }

    /// Entirely below the orifice line y = 0.
    bool circle_outside(double, double y, double r) const { return y + r <= 0.0; }
    int orifice_of(double, double) const { return 0; }

    /// Whether (x, y) is inside the hopper's walls (the top is open).
    bool inside(double x, double y) const {
        if (y < 0 || std::fabs(x) > def_.half_width) return false;
        return y >= junction_ || std::fabs(x) <= incline_x(y);
    }
    /// A centre outside the walls, except within escape_slack() of the open
    /// orifice (EscapeSlack: a circle of a body passing through it, also one
    /// rounding an edge into the space under an inclined wall).
    bool escaped(double x, double y) const {
        if (inside(x, y)) return false;
        if (!is_open()) return true;
        const geometry::Segment orifice{-0.5 * def_.width, 0.0, 0.5 * def_.width, 0.0, wall_ids::base};
        return geometry::distance2(orifice, x, y) > escape_slack() * escape_slack();
    }

private:
    friend class WalledSilo<Hopper>;
    void build() {
        const double hw = def_.half_width, h = def_.wall_height, w = 0.5 * def_.width, hj = junction_;
        segments_.clear();
        segments_.push_back({-hw, hj, -hw, h, wall_ids::left});
        segments_.push_back({hw, hj, hw, h, wall_ids::right});
        segments_.push_back({-w, 0.0, -hw, hj, wall_ids::left_incline});
        segments_.push_back({w, 0.0, hw, hj, wall_ids::right_incline});
        if (!is_open()) segments_.push_back({-w, 0.0, w, 0.0, wall_ids::base});
    }

    Def def_;
    double tan_ = 0, junction_ = 0;
};

static_assert(check_boundary<Hopper>());

}  // namespace grainflow::boundary
