#pragma once
// The study's two silos (docs/physics.md, "Silos, opening, reinsertion"; origin at the centre of the base, y up):
//   boundary::LateralOrifice  side walls at x = +-half_width, a base, one orifice of
//                             width W in a side wall with its lower edge at `bottom`;
//   boundary::BaseOrifices    side walls and a base with any number of orifices,
//                             given as intervals of x.
// Orifices start closed (filling: the wall is one whole segment, so no circle
// ever sees a joint) and open at t = 0 of the discharge, when the wall is cut
// into pieces whose ends are the orifice edges (corner contacts). The pieces of
// one wall keep its wall id, so contact histories with the wall survive opening.
#include <algorithm>
#include <string_view>
#include <vector>

#include "boundary.hpp"

namespace grainflow::boundary {

namespace wall_ids {
inline constexpr int base = 0, left = 1, right = 2;
}

/// Side-wall silo. The study: half_width 50, orifice in the right wall from 3.5 to 3.5 + W.
class LateralOrifice : public WalledSilo<LateralOrifice> {
public:
    static constexpr std::string_view name = "lateral_orifice";
    static constexpr bool has_exits = true;

    struct Def {
        double half_width = 50.0;    ///< side walls at x = +-half_width [d]
        double wall_height = 800.0;  ///< top of the side walls [d]; above the loose fill
        double width = 25.0;         ///< orifice width W [d]
        double bottom = 3.5;         ///< height of the orifice's lower edge above the base [d]
        bool right_wall = true;      ///< orifice in the right (x > 0) or the left wall
    };

    LateralOrifice() : LateralOrifice(Def{}) {}
    explicit LateralOrifice(const Def& def) : def_(def) {
        require_positive("silo half_width", def.half_width);
        require_positive("silo wall_height", def.wall_height);
        require_positive("orifice width W", def.width);
        require_finite("orifice bottom", def.bottom);
        require(def.bottom >= 0, "orifice bottom (", def.bottom, ") is below the base (y = 0)");
        require(def.bottom + def.width <= def.wall_height, "orifice top (bottom + W = ", def.bottom + def.width,
                ") is above the wall top (wall_height = ", def.wall_height, ")");
        build();
    }

    const Def& def() const { return def_; }
    void validate(double largest_circle_diameter) const {
        require_one_orifice_fits("orifice width W", def_.width, "silo width", def_.half_width, largest_circle_diameter);
    }
    int orifice_count() const { return 1; }

    bool circle_outside(double x, double, double r) const {
        return def_.right_wall ? x - r >= def_.half_width : x + r <= -def_.half_width;
    }
    int orifice_of(double, double) const { return 0; }
    /// A centre beyond a wall line, except in and below the open orifice (a
    /// body leaving may round the lower edge) or up to escape_slack() above its
    /// upper edge (EscapeSlack), or below the base.
    bool escaped(double x, double y) const {
        const double hw = def_.half_width;
        const double side = def_.right_wall ? x : -x;  // > hw: beyond the orifice wall
        if (y < 0 && std::fabs(x) <= hw) return true;
        if (side < -hw) return true;
        if (side > hw) return !(is_open() && y <= def_.bottom + def_.width + escape_slack());
        return false;
    }

private:
    friend class WalledSilo<LateralOrifice>;
    void build() {
        const double hw = def_.half_width, h = def_.wall_height;
        const double xo = def_.right_wall ? hw : -hw;  // orifice wall
        const double xs = -xo;                         // solid wall
        const int id_o = def_.right_wall ? wall_ids::right : wall_ids::left;
        const int id_s = def_.right_wall ? wall_ids::left : wall_ids::right;
        segments_.clear();
        segments_.push_back({-hw, 0.0, hw, 0.0, wall_ids::base});
        segments_.push_back({xs, 0.0, xs, h, id_s});
        if (!is_open()) {
            segments_.push_back({xo, 0.0, xo, h, id_o});
        } else {
            // no piece of zero length: an orifice may start at the base or reach the wall top
            if (def_.bottom > 0) segments_.push_back({xo, 0.0, xo, def_.bottom, id_o});
            if (def_.bottom + def_.width < h) segments_.push_back({xo, def_.bottom + def_.width, xo, h, id_o});
        }
    }

    Def def_;
};

/// Base orifices, given as intervals [x_lo, x_hi] of the base.
class BaseOrifices : public WalledSilo<BaseOrifices> {
public:
    static constexpr std::string_view name = "base_orifices";
    static constexpr bool has_exits = true;

    struct Interval {
        double lo = 0, hi = 0;  ///< [d]
    };
    struct Def {
        double half_width = 75.0;                                    ///< side walls at x = +-half_width [d]
        double wall_height = 1200.0;                                 ///< top of the side walls [d]
        std::vector<Interval> orifices{{-25.0, -5.0}, {5.0, 25.0}};  ///< W = 20, L = 10
    };

    /// The study's two orifices of width W, inner edges L apart, symmetric about x = 0:
    /// [-L/2 - W, -L/2] and [L/2, L/2 + W]; L = 0 is one orifice of width 2W
    /// (still counted as two halves, left and right of x = 0).
    static Def two_orifices(double W, double L, double half_width = 75.0, double wall_height = 1200.0) {
        require_positive("orifice width W", W);
        require_non_negative("orifice gap L", L);
        Def d;
        d.half_width = half_width;
        d.wall_height = wall_height;
        d.orifices = {{-0.5 * L - W, -0.5 * L}, {0.5 * L, 0.5 * L + W}};
        return d;
    }

    BaseOrifices() : BaseOrifices(Def{}) {}
    explicit BaseOrifices(Def def) : def_(std::move(def)) {
        require_positive("silo half_width", def_.half_width);
        require_positive("silo wall_height", def_.wall_height);
        require(!def_.orifices.empty(), "base_orifices needs at least one orifice");
        for (std::size_t k = 0; k < def_.orifices.size(); ++k) {
            const Interval& o = def_.orifices[k];
            require_finite(detail::cat("orifice ", k, " lo"), o.lo);
            require_finite(detail::cat("orifice ", k, " hi"), o.hi);
            require(o.hi > o.lo, "orifice ", k, " [", o.lo, ", ", o.hi, "] has width ", o.hi - o.lo, " <= 0");
            require(o.lo >= -def_.half_width && o.hi <= def_.half_width, "orifice ", k, " [", o.lo, ", ", o.hi,
                    "] is wider than the base [", -def_.half_width, ", ", def_.half_width, "]");
            if (k > 0) {
                const Interval& p = def_.orifices[k - 1];
                require(o.lo >= p.hi, "orifices ", k - 1, " [", p.lo, ", ", p.hi, "] and ", k, " [", o.lo, ", ", o.hi,
                        "] overlap (give them in increasing x, not overlapping)");
            }
        }
        build();
    }

    const Def& def() const { return def_; }
    void validate(double largest_circle_diameter) const {
        // adjacent intervals (L = 0) form one opening: check the merged widths
        double lo = def_.orifices.front().lo, hi = def_.orifices.front().hi;
        auto check = [&](double a, double b) {
            require(b - a > largest_circle_diameter, "base opening [", a, ", ", b, "] of width ", b - a,
                    " must exceed the largest circle diameter (", largest_circle_diameter, ")");
        };
        for (std::size_t k = 1; k < def_.orifices.size(); ++k) {
            if (def_.orifices[k].lo > hi) {
                check(lo, hi);
                lo = def_.orifices[k].lo;
            }
            hi = def_.orifices[k].hi;
        }
        check(lo, hi);
    }
    int orifice_count() const { return static_cast<int>(def_.orifices.size()); }

    bool circle_outside(double, double y, double r) const { return y + r <= 0.0; }
    /// The orifice whose interval holds x, else the nearest one.
    int orifice_of(double x, double) const {
        int best = 0;
        double best_d = 1e300;
        for (int k = 0; k < orifice_count(); ++k) {
            const Interval& o = def_.orifices[static_cast<std::size_t>(k)];
            const double d = x < o.lo ? o.lo - x : (x > o.hi ? x - o.hi : 0.0);
            if (d < best_d) {
                best_d = d;
                best = k;
            }
        }
        return best;
    }
    /// Beyond a side wall, or below the base more than escape_slack() away
    /// from every open orifice (EscapeSlack: a circle of a body passing through
    /// an orifice may have its centre outside the interval).
    bool escaped(double x, double y) const {
        if (std::fabs(x) > def_.half_width) return true;
        if (y >= 0) return false;
        if (!is_open()) return true;
        for (const Interval& o : def_.orifices)
            if (x >= o.lo - escape_slack() && x <= o.hi + escape_slack()) return false;
        return true;
    }

private:
    friend class WalledSilo<BaseOrifices>;
    void build() {
        const double hw = def_.half_width, h = def_.wall_height;
        segments_.clear();
        segments_.push_back({-hw, 0.0, -hw, h, wall_ids::left});
        segments_.push_back({hw, 0.0, hw, h, wall_ids::right});
        if (!is_open()) {
            segments_.push_back({-hw, 0.0, hw, 0.0, wall_ids::base});
            return;
        }
        double x = -hw;  // base pieces: the complement of the orifices
        for (const Interval& o : def_.orifices) {
            if (o.lo > x) segments_.push_back({x, 0.0, o.lo, 0.0, wall_ids::base});
            x = std::max(x, o.hi);
        }
        if (hw > x) segments_.push_back({x, 0.0, hw, 0.0, wall_ids::base});
    }

    Def def_;
};

static_assert(check_boundary<LateralOrifice>());
static_assert(check_boundary<BaseOrifices>());

}  // namespace grainflow::boundary
