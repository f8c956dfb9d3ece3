#pragma once
// Named axis-aligned rectangular regions for the region observers
// (observe::RegionStats, observe::OrderParameter), their checks, and the
// study's regions as functions of the silo (docs/physics.md, "The study's regions as functions of the silo").
//
// A body belongs to a region at a sample when its centre of mass lies in the
// half-open rectangle [x0, x1) x [y0, y1) (so adjacent regions or bins never
// count a body twice). Area fractions clip circles to the closed rectangle.
//
// The study's regions and how they follow the silo. The study gives them in
// absolute coordinates (origin at the centre of the base, y up) for its one
// geometry: side walls at x = +-50, the orifice in the right wall from
// y = 3.5 to 3.5 + W, W = 25..45. Here they are written relative to the
// orifice wall (x_o = +half_width; mirrored for an orifice in the left wall)
// and the orifice's edges (bottom b = 3.5, top b + W), which gives the study's
// numbers exactly for its silo and keeps each region where the study put it
// (beside the orifice, at the same place against its edges) for another width,
// height or bottom:
//
//   R1  beside the orifice:  x_o - 5 sqrt2 < x < x_o,    b - sqrt2 < y < b + W + sqrt2
//       (the study: 5 sqrt2 d wide in x and W + 2 sqrt2 d in y, "just beside the orifice")
//   A   beside the orifice:  x_o - 15 < x < x_o - 5,     b + 6.5 < y < b + W - 8.5
//       (the study: 35 < x < 45, 10 < y < W - 5; needs W > 15)
//   B   slightly away:       x_o - 35 < x < x_o - 25,    b + W - 8.5 < y < b + W + 1.5
//       (the study: 15 < x < 25, W - 5 < y < W + 5)
//   C   in the bulk:         x_o - 45 < x < x_o - 35,    60 < y < 70 (above the base)
//       (the study: 5 < x < 15, 60 < y < 70; the bulk, fixed against W)
//   R2  above one base orifice [lo, hi] (the right one by default) of the
//       two-orifice silo: width (hi - lo) + 2 sqrt2 centred on it, 0 < y < 5 sqrt2.
//
// (The study's caption of its Fig. 11 garbles regions B and C; the text of the
// study's section 3.1 gives the three regions above, as does docs/physics.md.)
// Profiles: R1, A, B, C bin along y with y/W (origin the base, scale W: the
// study's y/W); R2 bins along x with x/W (origin x = 0, the silo's centre).
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "../boundary/silos.hpp"
#include "../error.hpp"

namespace grainflow::observe {

enum class Axis { x, y };

inline std::string_view to_string(Axis a) { return a == Axis::x ? "x" : "y"; }

/// A velocity profile across a region: `bins` equal bins along `axis`; a bin's
/// coordinate is also given normalised, (coordinate - origin) / scale.
struct ProfileDef {
    Axis axis = Axis::y;  ///< the coordinate binned
    int bins = 10;        ///< number of bins, in [1, 100000]
    double origin = 0;    ///< [d] subtracted before normalising
    double scale = 1;     ///< [d] the length normalised by (the study: the orifice width W)
};

/// The most bins of a velocity profile (a mistyped count fails instead of allocating).
inline constexpr int max_profile_bins = 100000;

/// A named rectangle [x0, x1) x [y0, y1) [d].
struct Region {
    std::string name;
    double x0 = 0, x1 = 0, y0 = 0, y1 = 0;  ///< [d]
    ProfileDef profile{};

    double area() const { return (x1 - x0) * (y1 - y0); }
    /// The centre (x, y) lies in the region (half-open: x0 <= x < x1, y0 <= y < y1).
    bool contains(double x, double y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
};

/// A region's name and rectangle, as its observers' results report them.
struct RegionLabel {
    std::string name;
    double x0 = 0, x1 = 0, y0 = 0, y1 = 0;  ///< [d]

    static RegionLabel of(const Region& r) { return {r.name, r.x0, r.x1, r.y0, r.y1}; }
};

/// `"rectangle": {x0, x1, y0, y1, unit}` of a result's region.
inline nlohmann::json rectangle_json(const RegionLabel& r) {
    return {{"x0", r.x0}, {"x1", r.x1}, {"y0", r.y0}, {"y1", r.y1}, {"unit", "d"}};
}

/// A region observer's result for region r, its label and sample count filled
/// in; an error naming the observer (`who`) if there is no region r.
template <class Result>
Result labelled_result(const std::vector<Region>& regions, std::size_t r, std::int64_t samples, std::string_view who) {
    require(r < regions.size(), who, ": no region ", r, " (there are ", regions.size(), ")");
    Result out;
    static_cast<RegionLabel&>(out) = RegionLabel::of(regions[r]);
    out.samples = samples;
    return out;
}

/// The index of the region called `name`; an error naming the observer (`who`) if there is none.
inline std::size_t region_index(const std::vector<Region>& regions, std::string_view name, std::string_view who) {
    for (std::size_t r = 0; r < regions.size(); ++r)
        if (regions[r].name == name) return r;
    throw error(grainflow::detail::cat(who, ": no region named '", name, "'"));
}

/// Checks a set of regions, naming the observer (`who`), the region and the
/// value: at least one region, non-empty unique names, finite bounds with
/// x1 > x0 and y1 > y0, and a valid profile.
inline void validate_regions(const std::vector<Region>& regions, std::string_view who) {
    require(!regions.empty(), who, " needs at least one region");
    for (std::size_t k = 0; k < regions.size(); ++k) {
        const Region& r = regions[k];
        require(!r.name.empty(), who, " region ", k, " has an empty name");
        for (std::size_t j = 0; j < k; ++j)
            require(regions[j].name != r.name, who, ": duplicate region name '", r.name, "' (regions ", j, " and ", k,
                    ")");
        const std::string n = grainflow::detail::cat(who, " region '", r.name, "'");
        require_rectangle(n, {"x0", "x1", "y0", "y1"}, r.x0, r.x1, r.y0, r.y1);
        require(r.profile.bins > 0 && r.profile.bins <= max_profile_bins, n, " profile bins must be in [1, ",
                max_profile_bins, "], got ", r.profile.bins);
        require_finite(n + " profile origin", r.profile.origin);
        require_positive(n + " profile scale", r.profile.scale);
    }
}

/// sample_every of a region observer: > 0.
inline void validate_sample_every(std::string_view who, std::int64_t every) {
    require(every > 0, who, " sample_every must be > 0, got ", every);
}

/// What a region observer (RegionStats, OrderParameter) offers beyond its
/// own sums: its definition's sampling interval and regions, the samples taken
/// (samples_, counted by Derived::sample), a region's result by name, every
/// region's result in order, and their JSON array. Derived has def() (with
/// `regions` and `sample_every`), result(std::size_t) and
/// `static constexpr std::string_view who`, and says
/// `using RegionResults<Derived>::result;`.
template <class Derived>
class RegionResults {
public:
    std::int64_t sample_every() const { return self().def().sample_every; }
    const std::vector<Region>& regions() const { return self().def().regions; }
    std::int64_t samples() const { return samples_; }

    /// The result of the region called `name` (an error if there is none).
    auto result(std::string_view name) const { return self().result(region_index(self().regions(), name, Derived::who)); }
    auto results() const {
        std::vector<decltype(self().result(std::size_t{}))> out;
        for (std::size_t r = 0; r < self().regions().size(); ++r) out.push_back(self().result(r));
        return out;
    }

protected:
    std::int64_t samples_ = 0;  ///< samples taken (saved in the observer's checkpoint state)

    /// The checks every region observer's constructor runs first: its regions and sample_every.
    void check_regions_and_sampling() const {
        validate_regions(self().def().regions, Derived::who);
        validate_sample_every(Derived::who, self().def().sample_every);
    }

    /// `to_json` of every region's result: the observer's `"regions"` array.
    nlohmann::json regions_json() const {
        nlohmann::json regions = nlohmann::json::array();
        for (const auto& r : results()) regions.push_back(to_json(r));
        return regions;
    }

private:
    const Derived& self() const { return static_cast<const Derived&>(*this); }
};

// ---- the study's regions (see the file comment for how they follow the silo) ----

namespace detail {
/// x_o - a < x < x_o - b for an orifice in the right wall (x_o = +half_width), mirrored for the left wall.
inline void from_orifice_wall(const boundary::LateralOrifice& silo, double far, double near, Region& r) {
    const double hw = silo.def().half_width;
    if (silo.def().right_wall) {
        r.x0 = hw - far;
        r.x1 = hw - near;
    } else {
        r.x0 = -hw + near;
        r.x1 = -hw + far;
    }
}
}  // namespace detail

/// R1: beside the side-wall orifice, 5 sqrt2 wide, from sqrt2 below the orifice to sqrt2 above it.
inline Region region_r1(const boundary::LateralOrifice& silo) {
    const double W = silo.def().width, b = silo.def().bottom, s2 = std::numbers::sqrt2;
    Region r;
    r.name = "R1";
    detail::from_orifice_wall(silo, 5 * s2, 0.0, r);
    r.y0 = b - s2;
    r.y1 = b + W + s2;
    r.profile = {Axis::y, 10, 0.0, W};
    return r;
}

/// The three order-parameter regions of the side-wall silo: A (beside the
/// orifice), B (slightly away), C (in the bulk); the study's section 3.1.
inline std::vector<Region> order_parameter_regions(const boundary::LateralOrifice& silo) {
    const double W = silo.def().width, b = silo.def().bottom, hw = silo.def().half_width;
    require(W > 15, "order-parameter region A (b + 6.5 < y < b + W - 8.5) needs an orifice width W > 15, got W = ", W);
    require(hw > 22.5, "order-parameter region C (45 to 35 from the orifice wall) needs a silo half_width > 22.5, got ",
            hw);
    const ProfileDef p{Axis::y, 10, 0.0, W};
    Region a{"A", 0, 0, b + 6.5, b + W - 8.5, p};
    Region bb{"B", 0, 0, b + W - 8.5, b + W + 1.5, p};
    Region c{"C", 0, 0, 60.0, 70.0, p};
    detail::from_orifice_wall(silo, 15.0, 5.0, a);
    detail::from_orifice_wall(silo, 35.0, 25.0, bb);
    detail::from_orifice_wall(silo, 45.0, 35.0, c);
    return {a, bb, c};
}

/// Every study region of the side-wall silo: R1, A, B, C.
inline std::vector<Region> study_regions(const boundary::LateralOrifice& silo) {
    std::vector<Region> r{region_r1(silo)};
    for (Region& o : order_parameter_regions(silo)) r.push_back(std::move(o));
    return r;
}

/// R2: above base orifice `orifice` (< 0: the rightmost), width W + 2 sqrt2 centred on it, 0 < y < 5 sqrt2.
inline Region region_r2(const boundary::BaseOrifices& silo, int orifice = -1) {
    const int n = silo.orifice_count();
    const int k = orifice < 0 ? n - 1 : orifice;
    require(k < n, "region R2: orifice ", orifice, " does not exist (the silo has ", n, ")");
    const auto& o = silo.def().orifices[static_cast<std::size_t>(k)];
    const double W = o.hi - o.lo, s2 = std::numbers::sqrt2;
    Region r;
    r.name = "R2";
    r.x0 = o.lo - s2;
    r.x1 = o.hi + s2;
    r.y0 = 0.0;
    r.y1 = 5 * s2;
    r.profile = {Axis::x, 10, 0.0, W};
    return r;
}

/// Every study region of the base-orifice silo: R2 (above the rightmost orifice).
inline std::vector<Region> study_regions(const boundary::BaseOrifices& silo) { return {region_r2(silo)}; }

}  // namespace grainflow::observe
