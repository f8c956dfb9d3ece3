#pragma once
// observe::RegionStats: time-averaged statistics of named rectangular regions
// (docs/physics.md, "Region statistics"), sampled every `sample_every` steps at the force
// instant (observer.hpp).
//
// Per region, over the samples s = 1..S:
//  * area fraction phi: the area of every circle clipped exactly to the
//    rectangle (geometry::circle_rect_area; a circle counts for the part of it
//    inside, whoever owns it), over the rectangle's area; the mean over samples.
//  * granular temperature, the study's
//      T_g = (1/3) < M |V - <V>|^2 + I (w - <w>)^2 >,
//    <.> the spatio-temporal mean: over every (body, sample) pair with the
//    body's centre of mass in the region, all samples pooled, each pair weighing
//    the same (a number mean, not mass-weighted; the study's bodies all have
//    the same mass). So <V> is one velocity for the whole run, not one per
//    sample: a steady mean flow is subtracted, and what remains includes the
//    fluctuations of the per-sample means. Computed exactly in two passes: each
//    sample stores its first and second moments (sum of M V, M |V|^2, I w,
//    I w^2, ...) and the result subtracts the pooled means from them, shifted
//    by the mean of the first sample (velocities are stored minus that shift,
//    so that a rigid translation gives exactly zero and no large mean cancels).
//  * coordination number: per body with its centre in the region, the number
//    of other bodies it touches (distinct bodies: two circle contacts with one
//    dumbbell count once), from the touching records of sim.contacts(); the
//    walls apart, as the number of distinct walls (wall ids) it touches.
//  * mean velocity <V>, mean speed <|V|>, and the largest speed of any body in
//    the region at any sample.
//  * a velocity profile: the region cut into `bins` along x or y; per bin the
//    mean V_x and V_y over (body, sample) pairs with the centre in the bin, and
//    the study's normalisation V_x / V_x,max, V_y / V_y,max against
//    (coordinate - origin) / scale (y/W), V_max the largest |mean| over the bins.
//
// Errors: the standard error over samples of the per-sample values (the
// per-sample phi, mean, coordination, temperature contribution with the pooled
// means, bin mean), std / sqrt(S'), S' the samples with a body in the region (or
// the bin). It treats samples as independent: samples closer than the flow's
// correlation time give too small an error (sample less often, or compare
// halves of a run). 0 with fewer than two such samples.
//
// Memory: 15 doubles per region per sample (the exact two-pass temperature),
// plus 7 per profile bin.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "../error.hpp"
#include "../contact/records.hpp"
#include "../geometry/clip.hpp"
#include "../state.hpp"
#include "observer.hpp"
#include "region.hpp"

namespace grainflow::observe {

struct RegionStatsDef {
    std::vector<Region> regions;
    std::int64_t sample_every = 100;  ///< steps between samples, > 0
};

/// A time average and its standard error over samples.
struct Estimate {
    double value = 0;
    double error = 0;
};

struct ProfileBin {
    double lo = 0, hi = 0;       ///< bin edges along the profile's axis [d]
    double centre = 0;           ///< [d]
    double normalised = 0;       ///< (centre - origin) / scale
    double count = 0;            ///< (body, sample) pairs in the bin
    Estimate vx, vy;             ///< mean velocity [sqrt(g d)]
    double vx_normalised = 0;    ///< vx / vx_max (0 if vx_max == 0)
    double vy_normalised = 0;    ///< vy / vy_max
};

struct Profile {
    Axis axis = Axis::y;
    double origin = 0, scale = 1;   ///< [d]
    double vx_max = 0, vy_max = 0;  ///< largest |mean V_x|, |mean V_y| over the bins [sqrt(g d)]
    std::vector<ProfileBin> bins;
};

struct RegionResult : RegionLabel {
    std::int64_t samples = 0;               ///< S
    double body_samples = 0;                ///< (body, sample) pairs with the centre in the region
    double mean_bodies = 0;                 ///< body_samples / S
    Estimate area_fraction;                 ///< [1]
    Estimate temperature;                   ///< T_g [rho d^3 g] (energy: M g d)
    Estimate coordination;                  ///< other bodies touched per body
    Estimate wall_coordination;             ///< walls touched per body
    Estimate vx, vy;                        ///< mean velocity [sqrt(g d)]
    Estimate speed;                         ///< mean speed [sqrt(g d)]
    double max_speed = 0;                   ///< largest speed seen [sqrt(g d)]
    Profile profile;
};

namespace detail {
/// Standard error of the mean of k values with sum s and sum of squares s2
/// (the values may be shifted by any constant first: the spread does not change).
inline double standard_error(double k, double s, double s2) {
    if (k < 2) return 0.0;
    const double m = s / k;
    return std::sqrt(std::max(0.0, (s2 - k * m * m) / (k - 1)) / k);
}
inline nlohmann::json estimate_json(const Estimate& e, const char* unit) {
    return {{"value", e.value}, {"error", e.error}, {"unit", unit}};
}
}  // namespace detail

inline nlohmann::json to_json(const RegionResult& r) {
    using nlohmann::json;
    json bins = json::array();
    for (const ProfileBin& b : r.profile.bins)
        bins.push_back({{"lo", b.lo},
                        {"hi", b.hi},
                        {"centre", b.centre},
                        {"normalised", b.normalised},
                        {"count", b.count},
                        {"vx", detail::estimate_json(b.vx, "sqrt(g d)")},
                        {"vy", detail::estimate_json(b.vy, "sqrt(g d)")},
                        {"vx_normalised", b.vx_normalised},
                        {"vy_normalised", b.vy_normalised}});
    return {{"name", r.name},
            {"rectangle", rectangle_json(r)},
            {"samples", r.samples},
            {"body_samples", r.body_samples},
            {"mean_bodies", r.mean_bodies},
            {"area_fraction", detail::estimate_json(r.area_fraction, "1")},
            {"granular_temperature", detail::estimate_json(r.temperature, "rho d^3 g")},
            {"coordination", detail::estimate_json(r.coordination, "other bodies touched per body")},
            {"wall_coordination", detail::estimate_json(r.wall_coordination, "walls touched per body")},
            {"mean_vx", detail::estimate_json(r.vx, "sqrt(g d)")},
            {"mean_vy", detail::estimate_json(r.vy, "sqrt(g d)")},
            {"mean_speed", detail::estimate_json(r.speed, "sqrt(g d)")},
            {"max_speed", {{"value", r.max_speed}, {"unit", "sqrt(g d)"}}},
            {"profile",
             {{"axis", std::string(to_string(r.profile.axis))},
              {"origin", r.profile.origin},
              {"scale", r.profile.scale},
              {"vx_max", r.profile.vx_max},
              {"vy_max", r.profile.vy_max},
              {"unit", "coordinates d, velocities sqrt(g d), normalised 1"},
              {"bins", bins}}}};
}

class RegionStats : public RegionResults<RegionStats> {
public:
    static constexpr std::string_view who = "RegionStats";
    using RegionResults<RegionStats>::result;

    explicit RegionStats(RegionStatsDef def) : def_(std::move(def)) {
        check_regions_and_sampling();
        acc_.resize(def_.regions.size());
        for (std::size_t r = 0; r < acc_.size(); ++r) acc_[r].bins.resize(static_cast<std::size_t>(def_.regions[r].profile.bins));
    }

    const RegionStatsDef& def() const { return def_; }

    /// One instant: positions, velocities and contacts of the force evaluation.
    template <class Sim>
    void sample(const Sim& sim) {
        const Bodies& B = sim.bodies();
        const std::size_t n = B.size();
        ++samples_;
        // contacts per body: distinct touching body pairs and (body, wall) pairs
        std::int64_t max_id = -1;
        for (std::size_t b = 0; b < n; ++b) max_id = std::max(max_id, B.id[b]);
        dense_.assign(static_cast<std::size_t>(max_id + 1), -1);
        for (std::size_t b = 0; b < n; ++b) dense_[static_cast<std::size_t>(B.id[b])] = static_cast<std::int64_t>(b);
        pairs_.clear();
        walls_.clear();
        const auto view = sim.contacts();
        for (std::size_t k = 0; k < view.size(); ++k) {
            const ContactRecord c = view[k];
            if (!c.touching) continue;
            if (c.key.wall)
                walls_.emplace_back(c.body_a, c.key.b);
            else if (c.body_a != c.body_b)
                pairs_.emplace_back(std::min(c.body_a, c.body_b), std::max(c.body_a, c.body_b));
        }
        std::sort(pairs_.begin(), pairs_.end());
        pairs_.erase(std::unique(pairs_.begin(), pairs_.end()), pairs_.end());
        std::sort(walls_.begin(), walls_.end());
        walls_.erase(std::unique(walls_.begin(), walls_.end()), walls_.end());
        touched_.assign(n, 0);
        walled_.assign(n, 0);
        for (const auto& [a, b] : pairs_) {
            ++touched_[static_cast<std::size_t>(dense_[static_cast<std::size_t>(a)])];
            ++touched_[static_cast<std::size_t>(dense_[static_cast<std::size_t>(b)])];
        }
        for (const auto& w : walls_) ++walled_[static_cast<std::size_t>(dense_[static_cast<std::size_t>(w.first)])];

        const CircleView c = sim.circles();
        for (std::size_t r = 0; r < def_.regions.size(); ++r) {
            const Region& R = def_.regions[r];
            Accumulator& A = acc_[r];
            members_.clear();
            for (std::size_t b = 0; b < n; ++b)
                if (R.contains(B.x[b], B.y[b])) members_.push_back(b);
            if (!A.shifted && !members_.empty()) {  // the shift: this first sample's means
                for (std::size_t b : members_) {
                    A.kx += B.vx[b];
                    A.ky += B.vy[b];
                    A.kw += B.omega[b];
                }
                const double m = static_cast<double>(members_.size());
                A.kx /= m;
                A.ky /= m;
                A.kw /= m;
                A.shifted = true;
            }
            Moments s;
            const ProfileDef& P = R.profile;
            const double lo = P.axis == Axis::x ? R.x0 : R.y0, hi = P.axis == Axis::x ? R.x1 : R.y1;
            const auto nb = static_cast<std::size_t>(P.bins);
            bin_n_.assign(nb, 0.0);
            bin_vx_.assign(nb, 0.0);
            bin_vy_.assign(nb, 0.0);
            for (std::size_t b : members_) {
                const double ux = B.vx[b] - A.kx, uy = B.vy[b] - A.ky, uw = B.omega[b] - A.kw;
                const double M = B.mass[b], I = B.inertia[b];
                s.bodies += 1;
                s.mass += M;
                s.inertia += I;
                s.ux += ux;
                s.uy += uy;
                s.uw += uw;
                s.mux += M * ux;
                s.muy += M * uy;
                s.iuw += I * uw;
                s.mu2 += M * (ux * ux + uy * uy);
                s.iuw2 += I * uw * uw;
                const double v = std::hypot(B.vx[b], B.vy[b]);
                s.speed += v;
                A.max_speed = std::max(A.max_speed, v);
                s.contacts += touched_[b];
                s.wall_contacts += walled_[b];
                const double q = P.axis == Axis::x ? B.x[b] : B.y[b];
                const auto k = std::min(nb - 1, static_cast<std::size_t>(std::max(0.0, (q - lo) / (hi - lo) * static_cast<double>(nb))));
                bin_n_[k] += 1;
                bin_vx_[k] += B.vx[b];
                bin_vy_[k] += B.vy[b];
            }
            for (std::size_t i = 0; i < c.n; ++i)
                s.area += geometry::circle_rect_area(c.x[i], c.y[i], c.radius[i], R.x0, R.x1, R.y0, R.y1);
            A.samples.push_back(s);
            for (std::size_t k = 0; k < nb; ++k) {
                if (bin_n_[k] == 0) continue;
                Bin& bin = A.bins[k];
                if (bin.samples == 0) {  // the shift of the per-sample means (see Series in result())
                    bin.kx = bin_vx_[k] / bin_n_[k];
                    bin.ky = bin_vy_[k] / bin_n_[k];
                }
                const double mx = bin_vx_[k] / bin_n_[k] - bin.kx, my = bin_vy_[k] / bin_n_[k] - bin.ky;
                bin.n += bin_n_[k];
                bin.vx += bin_vx_[k];
                bin.vy += bin_vy_[k];
                bin.samples += 1;
                bin.mx += mx;
                bin.mx2 += mx * mx;
                bin.my += my;
                bin.my2 += my * my;
            }
        }
    }

    /// The results of region r so far.
    RegionResult result(std::size_t r) const {
        RegionResult out = labelled_result<RegionResult>(def_.regions, r, samples_, who);
        const Region& R = def_.regions[r];
        const Accumulator& A = acc_[r];
        out.max_speed = A.max_speed;
        // first pass: pooled sums
        Moments t;
        for (const Moments& s : A.samples) t += s;
        out.body_samples = t.bodies;
        out.mean_bodies = samples_ ? t.bodies / static_cast<double>(samples_) : 0.0;
        // per-sample values: k samples, their sum and sum of squares
        // (shifted by the first value: equal values give an error of exactly 0,
        // and a large mean does not cancel in s2 - k m^2)
        struct Series {
            double k = 0, s = 0, s2 = 0, shift = 0;
            void add(double v) {
                if (k == 0) shift = v;
                k += 1;
                s += v - shift;
                s2 += (v - shift) * (v - shift);
            }
        } phi, temp, z, zw, vx, vy, sp;
        const double area = R.area();
        for (const Moments& s : A.samples) phi.add(s.area / area);
        out.area_fraction = {samples_ ? t.area / area / static_cast<double>(samples_) : 0.0,
                             detail::standard_error(phi.k, phi.s, phi.s2)};
        if (t.bodies > 0) {
            // second pass: the pooled means (shifted) subtracted from each sample's moments
            const double mx = t.ux / t.bodies, my = t.uy / t.bodies, mw = t.uw / t.bodies;
            auto fluct = [&](const Moments& s) {  // sum of M |V - <V>|^2 + I (w - <w>)^2 over the sample's bodies
                return s.mu2 - 2 * (mx * s.mux + my * s.muy) + (mx * mx + my * my) * s.mass + s.iuw2 -
                       2 * mw * s.iuw + mw * mw * s.inertia;
            };
            double total = 0;
            for (const Moments& s : A.samples) {
                if (s.bodies == 0) continue;
                const double f = std::max(0.0, fluct(s));
                total += f;
                temp.add(f / (3 * s.bodies));
                z.add(s.contacts / s.bodies);
                zw.add(s.wall_contacts / s.bodies);
                vx.add(A.kx + s.ux / s.bodies);
                vy.add(A.ky + s.uy / s.bodies);
                sp.add(s.speed / s.bodies);
            }
            out.temperature = {total / (3 * t.bodies), detail::standard_error(temp.k, temp.s, temp.s2)};
            out.coordination = {t.contacts / t.bodies, detail::standard_error(z.k, z.s, z.s2)};
            out.wall_coordination = {t.wall_contacts / t.bodies, detail::standard_error(zw.k, zw.s, zw.s2)};
            out.vx = {A.kx + mx, detail::standard_error(vx.k, vx.s, vx.s2)};
            out.vy = {A.ky + my, detail::standard_error(vy.k, vy.s, vy.s2)};
            out.speed = {t.speed / t.bodies, detail::standard_error(sp.k, sp.s, sp.s2)};
        }
        // the profile
        const ProfileDef& P = R.profile;
        out.profile.axis = P.axis;
        out.profile.origin = P.origin;
        out.profile.scale = P.scale;
        const double lo = P.axis == Axis::x ? R.x0 : R.y0, hi = P.axis == Axis::x ? R.x1 : R.y1;
        const double w = (hi - lo) / P.bins;
        for (std::size_t k = 0; k < A.bins.size(); ++k) {
            const Bin& b = A.bins[k];
            ProfileBin pb;
            pb.lo = lo + w * static_cast<double>(k);
            pb.hi = k + 1 == A.bins.size() ? hi : lo + w * static_cast<double>(k + 1);
            pb.centre = 0.5 * (pb.lo + pb.hi);
            pb.normalised = (pb.centre - P.origin) / P.scale;
            pb.count = b.n;
            if (b.n > 0) {
                pb.vx = {b.vx / b.n, detail::standard_error(b.samples, b.mx, b.mx2)};
                pb.vy = {b.vy / b.n, detail::standard_error(b.samples, b.my, b.my2)};
            }
            out.profile.vx_max = std::max(out.profile.vx_max, std::fabs(pb.vx.value));
            out.profile.vy_max = std::max(out.profile.vy_max, std::fabs(pb.vy.value));
            out.profile.bins.push_back(pb);
        }
        for (ProfileBin& pb : out.profile.bins) {
            pb.vx_normalised = out.profile.vx_max > 0 ? pb.vx.value / out.profile.vx_max : 0.0;
            pb.vy_normalised = out.profile.vy_max > 0 ? pb.vy.value / out.profile.vy_max : 0.0;
        }
        return out;
    }

    /// {"observer": "region_stats", "sample_every": ..., "samples": ..., "regions": [to_json(result), ...]}
    nlohmann::json json() const {
        return {{"observer", "region_stats"},
                {"sample_every", def_.sample_every},
                {"samples", samples_},
                {"regions", regions_json()}};
    }

    /// The accumulated sums (not the definition), for a checkpoint
    /// (io/state_stream.hpp): restore_state on an observer of the same
    /// definition continues them bit for bit. Scratch is not saved.
    template <class Writer>
    void save_state(Writer& w) const {
        w.put(samples_);
        w.put(static_cast<std::uint64_t>(acc_.size()));
        for (const Accumulator& a : acc_) Accumulator::for_each_field(a, [&](const auto& v) { put_field(w, v); });
    }
    template <class Reader>
    void restore_state(Reader& r) {
        r.get(samples_);
        std::uint64_t n = 0;
        r.get(n);
        require(n == acc_.size(), "checkpoint '", r.path, "': RegionStats state of ", n, " regions, this run has ",
                acc_.size());
        for (Accumulator& a : acc_) {
            const std::size_t bins = a.bins.size();
            Accumulator::for_each_field(a, [&](auto& v) { get_field(r, v); });
            require(a.bins.size() == bins, "checkpoint '", r.path, "': RegionStats profile of ", a.bins.size(),
                    " bins, this run has ", bins);
        }
    }

private:
    /// One sample's sums over the bodies centred in a region; velocities u are
    /// minus the region's shift (the first sample's mean).
    struct Moments {
        double bodies = 0, mass = 0, inertia = 0;
        double ux = 0, uy = 0, uw = 0;     // sum u
        double mux = 0, muy = 0, iuw = 0;  // sum M u, I u_w
        double mu2 = 0, iuw2 = 0;          // sum M |u|^2, I u_w^2
        double speed = 0;                  // sum |V|
        double contacts = 0, wall_contacts = 0;
        double area = 0;  // circle area clipped to the region
        Moments& operator+=(const Moments& o) {
            bodies += o.bodies;
            mass += o.mass;
            inertia += o.inertia;
            ux += o.ux;
            uy += o.uy;
            uw += o.uw;
            mux += o.mux;
            muy += o.muy;
            iuw += o.iuw;
            mu2 += o.mu2;
            iuw2 += o.iuw2;
            speed += o.speed;
            contacts += o.contacts;
            wall_contacts += o.wall_contacts;
            area += o.area;
            return *this;
        }
    };
    struct Bin {
        double n = 0, vx = 0, vy = 0;                         // (body, sample) pairs, their velocity sums
        double samples = 0, mx = 0, mx2 = 0, my = 0, my2 = 0;  // per-sample bin means, minus the first (kx, ky)
        double kx = 0, ky = 0;
    };
    struct Accumulator {
        bool shifted = false;
        double kx = 0, ky = 0, kw = 0;
        double max_speed = 0;
        std::vector<Moments> samples;
        std::vector<Bin> bins;

        /// f(member) for each member of `a` (an Accumulator, const or not), in the checkpoint's order.
        template <class Self, class F>
        static void for_each_field(Self& a, F&& f) {
            f(a.shifted), f(a.kx), f(a.ky), f(a.kw), f(a.max_speed), f(a.samples), f(a.bins);
        }
    };
    template <class Writer, class T>
    static void put_field(Writer& w, const T& v) {
        if constexpr (requires { v.data(); }) w.put_vec(v);
        else w.put(v);
    }
    template <class Reader, class T>
    static void get_field(Reader& r, T& v) {
        if constexpr (requires { v.data(); }) r.get_vec(v);
        else r.get(v);
    }

    RegionStatsDef def_;
    std::vector<Accumulator> acc_;
    // per-sample scratch
    std::vector<std::int64_t> dense_;
    std::vector<std::pair<std::int64_t, std::int64_t>> pairs_, walls_;
    std::vector<int> touched_, walled_;
    std::vector<std::size_t> members_;
    std::vector<double> bin_n_, bin_vx_, bin_vy_;
};

}  // namespace grainflow::observe
