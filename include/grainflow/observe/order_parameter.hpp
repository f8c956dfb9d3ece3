#pragma once
// observe::OrderParameter: the orientational order of elongated bodies in
// named regions (docs/physics.md, "Orientational order"; the study's section 3.1),
//   S = 2 <cos^2 theta> - 1 = <cos 2 theta>,
// theta the angle between a body's axis and the director. S = 1: every axis
// along the director; -1: every axis across it; 0: isotropic.
//
// The axis of a body is its body frame's x axis, (cos theta_b, sin theta_b)
// with theta_b = bodies().theta: for a dumbbell the line through its two
// circles. It is a nematic axis (theta_b and theta_b + pi are the same body):
// cos^2 theta = (axis . director)^2 does not see the sign of either.
// The bodies counted are those of the kinds in `kinds` (default: dumbbells,
// BodyKind::dumbbell; any kind numbers, any circle count) with the centre of
// mass in the region.
//
// The director (Director::flow, the default, the study's "the director vector
// indicates the flow direction"): at each sample, the direction of the mean
// velocity of every body (of any kind) centred in the region at that sample; an
// instantaneous director, so that a flow that turns is followed. A sample
// whose mean speed there is below `min_flow_speed` has no direction: it is
// skipped for that region (and counted). Director::mean_flow: one director
// for the run, the direction of the time-averaged velocity (the mean over
// every (body, sample) pair centred in the region, in the samples with a
// counted body); exact without storing the
// samples, since cos 2(phi - psi) = cos 2phi cos 2psi + sin 2phi sin 2psi: the
// sums of cos 2phi and sin 2phi (and of their per-sample means' products, for
// the error) are kept and psi applied at the end. Director::fixed: the fixed
// axis at `axis_angle` from +x (0: horizontal, the study's reference for the
// orientation itself). Director::nematic: not the flow but the bodies' own
// mean axis, the principal axis of the 2D order tensor Q = <2 a a^T - 1> of
// the sample; then S = |<exp(2 i phi)>| (Q's larger eigenvalue), which does
// not need a flow, and is >= 0 by construction: for N random axes its mean is
// about sqrt(pi / (4 N)), not 0 (the usual nematic order parameter, for
// comparison with other work; the study's is the flow one).
//
// Averages: S is the mean of cos 2 theta over every (body, sample) pair used;
// its error the standard error of the per-sample S over the samples used (as
// in RegionStats: samples taken as independent). For N independent random
// axes the sample S has standard deviation 1/sqrt(2N) (cos 2 theta has
// variance 1/2).
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "../error.hpp"
#include "../shape/shape.hpp"
#include "../state.hpp"
#include "observer.hpp"
#include "region.hpp"
#include "region_stats.hpp"

namespace grainflow::observe {

enum class Director { flow, mean_flow, fixed, nematic };

inline std::string_view to_string(Director d) {
    switch (d) {
        case Director::flow: return "flow";
        case Director::mean_flow: return "mean_flow";
        case Director::fixed: return "fixed";
        case Director::nematic: return "nematic";
    }
    return "?";
}

struct OrderParameterDef {
    std::vector<Region> regions;
    std::int64_t sample_every = 100;                               ///< steps between samples, > 0
    std::vector<int> kinds{static_cast<int>(BodyKind::dumbbell)};  ///< body kinds counted, each in [0, max_kinds)
    Director director = Director::flow;
    double axis_angle = 0;          ///< Director::fixed: the director's angle from +x [rad]
    double min_flow_speed = 1e-6;   ///< flow, mean_flow: a slower mean flow has no direction [sqrt(g d)]
};

struct OrderResult : RegionLabel {
    std::int64_t samples = 0;               ///< samples taken
    std::int64_t used_samples = 0;          ///< samples with a director and a counted body in the region
    std::int64_t skipped_samples = 0;       ///< Director::flow: samples with bodies but no flow direction
    double body_samples = 0;                ///< (body, sample) pairs counted in S
    bool has_director = false;              ///< false: no sample used, or (mean_flow) no mean flow; S is then 0
    Estimate order;                         ///< S [1]
    double mean_cos2 = 0;                   ///< <cos^2 theta> = (S + 1) / 2
    double flow_angle = 0;                  ///< the director's angle [rad]: fixed, the run's mean flow (mean_flow),
                                            ///< or the direction of the mean velocity over the samples used (flow)
};

inline nlohmann::json to_json(const OrderResult& r) {
    return {{"name", r.name},
            {"rectangle", rectangle_json(r)},
            {"samples", r.samples},
            {"used_samples", r.used_samples},
            {"skipped_samples", r.skipped_samples},
            {"body_samples", r.body_samples},
            {"has_director", r.has_director},
            {"order_parameter", detail::estimate_json(r.order, "1")},
            {"mean_cos2", r.mean_cos2},
            {"flow_angle", {{"value", r.flow_angle}, {"unit", "rad"}}}};
}

class OrderParameter : public RegionResults<OrderParameter> {
public:
    static constexpr std::string_view who = "OrderParameter";
    using RegionResults<OrderParameter>::result;

    explicit OrderParameter(OrderParameterDef def) : def_(std::move(def)) {
        check_regions_and_sampling();
        require(!def_.kinds.empty(), "OrderParameter kinds: give at least one body kind");
        for (int k : def_.kinds) {
            require(k >= 0 && k < max_kinds, "OrderParameter kind must be in [0, ", max_kinds, "), got ", k);
            counted_[static_cast<std::size_t>(k)] = true;
        }
        require_finite("OrderParameter axis_angle", def_.axis_angle);
        require_non_negative("OrderParameter min_flow_speed", def_.min_flow_speed);
        acc_.resize(def_.regions.size());
    }

    const OrderParameterDef& def() const { return def_; }

    template <class Sim>
    void sample(const Sim& sim) {
        const Bodies& B = sim.bodies();
        const std::size_t n = B.size();
        ++samples_;
        for (std::size_t r = 0; r < def_.regions.size(); ++r) {
            const Region& R = def_.regions[r];
            Accumulator& A = acc_[r];
            double vx = 0, vy = 0, m = 0;  // velocity sum of every body centred in the region
            for (std::size_t b = 0; b < n; ++b)
                if (R.contains(B.x[b], B.y[b])) {
                    vx += B.vx[b];
                    vy += B.vy[b];
                    m += 1;
                }
            if (m == 0) continue;
            // the director of this sample: fixed, this sample's flow, or the
            // run's mean flow (applied at the end: the axis angles are kept as
            // sums of cos 2phi and sin 2phi, measured from +x)
            double ex = 1, ey = 0;
            if (def_.director == Director::fixed) {
                ex = std::cos(def_.axis_angle);
                ey = std::sin(def_.axis_angle);
            } else if (def_.director == Director::flow) {
                const double v = std::hypot(vx, vy) / m;
                if (!(v > def_.min_flow_speed)) {
                    ++A.skipped;
                    continue;
                }
                ex = vx / m / v;
                ey = vy / m / v;
            }
            double c2 = 0, s2 = 0, count = 0;  // sums of cos 2(phi - psi), sin 2(phi - psi)
            for (std::size_t b = 0; b < n; ++b) {
                if (!counted_[static_cast<std::size_t>(static_cast<std::uint8_t>(B.kind[b]))] ||
                    !R.contains(B.x[b], B.y[b]))
                    continue;
                const double ax = std::cos(B.theta[b]), ay = std::sin(B.theta[b]);
                const double c = ax * ex + ay * ey, s = ay * ex - ax * ey;  // cos, sin of (axis angle - director angle)
                c2 += c * c - s * s;
                s2 += 2 * c * s;
                count += 1;
            }
            if (count == 0) continue;
            A.used += 1;
            A.n += count;
            A.m += m;
            A.vx += vx;
            A.vy += vy;
            A.c2 += c2;
            A.s2 += s2;
            const double a = c2 / count, bb = s2 / count;  // this sample's means
            const double q = std::hypot(a, bb);             // this sample's nematic S (Director::nematic)
            A.q_sum += count * q;
            A.q += q;
            A.qq += q * q;
            A.a += a;
            A.b += bb;
            A.aa += a * a;
            A.bb += bb * bb;
            A.ab += a * bb;
        }
    }

    OrderResult result(std::size_t r) const {
        OrderResult out = labelled_result<OrderResult>(def_.regions, r, samples_, who);
        const Accumulator& A = acc_[r];
        out.used_samples = A.used;
        out.skipped_samples = A.skipped;
        out.body_samples = A.n;
        // the director applied now: angle psi from the one the sums were taken
        // against (+x for mean_flow; the director itself otherwise: psi = 0),
        // cos 2(theta - psi) = cos 2theta cos 2psi + sin 2theta sin 2psi
        double cp = 1, sp = 0;
        out.has_director = A.n > 0;
        if (def_.director == Director::fixed) out.flow_angle = def_.axis_angle;
        if (def_.director == Director::flow) out.flow_angle = std::atan2(A.vy, A.vx);
        if (def_.director == Director::mean_flow && A.n > 0) {
            // the mean velocity over the (body, sample) pairs of the samples used
            out.flow_angle = std::atan2(A.vy, A.vx);
            out.has_director = std::hypot(A.vx, A.vy) / A.m > def_.min_flow_speed;
            cp = std::cos(2 * out.flow_angle);
            sp = std::sin(2 * out.flow_angle);
        }
        if (def_.director == Director::nematic) {
            // each sample against its own principal axis; the angle reported: the pooled Q's
            out.flow_angle = 0.5 * std::atan2(A.s2, A.c2);
            if (A.n > 0)
                out.order = {A.q_sum / A.n, detail::standard_error(static_cast<double>(A.used), A.q, A.qq)};
        } else if (out.has_director) {
            const double k = static_cast<double>(A.used);
            const double sum = cp * A.a + sp * A.b, sum2 = cp * cp * A.aa + 2 * cp * sp * A.ab + sp * sp * A.bb;
            out.order = {(cp * A.c2 + sp * A.s2) / A.n, detail::standard_error(k, sum, sum2)};
        }
        out.mean_cos2 = 0.5 * (out.order.value + 1);
        return out;
    }
    nlohmann::json json() const {
        nlohmann::json kinds = def_.kinds;
        return {{"observer", "order_parameter"},
                {"sample_every", def_.sample_every},
                {"samples", samples_},
                {"kinds", kinds},
                {"director", std::string(to_string(def_.director))},
                {"axis_angle", def_.axis_angle},
                {"regions", regions_json()}};
    }

    /// The accumulated sums, for a checkpoint (io/state_stream.hpp); see RegionStats::save_state.
    template <class Writer>
    void save_state(Writer& w) const {
        w.put(samples_);
        w.put_vec(acc_);
    }
    template <class Reader>
    void restore_state(Reader& r) {
        const std::size_t n = acc_.size();
        r.get(samples_);
        r.get_vec(acc_);
        require(acc_.size() == n, "checkpoint '", r.path, "': OrderParameter state of ", acc_.size(),
                " regions, this run has ", n);
    }

private:
    struct Accumulator {
        std::int64_t used = 0, skipped = 0;
        double n = 0;                        // (body, sample) pairs counted
        double m = 0, vx = 0, vy = 0;        // all bodies centred in the region in the samples used: count, velocity sums
        double c2 = 0, s2 = 0;               // sums of cos 2 theta, sin 2 theta (theta against the sample's director)
        double a = 0, b = 0, aa = 0, bb = 0, ab = 0;  // per-sample means of those: sums and products
        double q_sum = 0, q = 0, qq = 0;  // per-sample nematic S: weighted by the bodies, sum, sum of squares
    };

    OrderParameterDef def_;
    std::array<bool, 256> counted_{};
    std::vector<Accumulator> acc_;
};

}  // namespace grainflow::observe
