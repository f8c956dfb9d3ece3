#pragma once
// observe::OrderParameter: the orientational order of elongated bodies in
// named regions (PHYSICS.md section 5; the study's section 3.1),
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
// skipped for that region (and counted). Director::fixed: the fixed axis at
// `axis_angle` from +x (0: horizontal, the study's reference for the
// orientation itself).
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

enum class Director { flow, fixed };

inline std::string_view to_string(Director d) { return d == Director::flow ? "flow" : "fixed"; }

struct OrderParameterDef {
    std::vector<Region> regions;
    std::int64_t sample_every = 100;                               ///< steps between samples, > 0
    std::vector<int> kinds{static_cast<int>(BodyKind::dumbbell)};  ///< body kinds counted, each in [0, 127]
    Director director = Director::flow;
    double axis_angle = 0;          ///< Director::fixed: the director's angle from +x [rad]
    double min_flow_speed = 1e-6;   ///< Director::flow: slower mean flow has no direction [sqrt(g d)]
};

struct OrderResult {
    std::string name;
    double x0 = 0, x1 = 0, y0 = 0, y1 = 0;  ///< [d]
    std::int64_t samples = 0;               ///< samples taken
    std::int64_t used_samples = 0;          ///< samples with a director and a counted body in the region
    std::int64_t skipped_samples = 0;       ///< Director::flow: samples with bodies but no flow direction
    double body_samples = 0;                ///< (body, sample) pairs counted in S
    Estimate order;                         ///< S [1]
    double mean_cos2 = 0;                   ///< <cos^2 theta> = (S + 1) / 2
    double flow_angle = 0;                  ///< direction of the summed per-sample mean velocities [rad] (flow director)
};

inline nlohmann::json to_json(const OrderResult& r) {
    return {{"name", r.name},
            {"rectangle", {{"x0", r.x0}, {"x1", r.x1}, {"y0", r.y0}, {"y1", r.y1}, {"unit", "d"}}},
            {"samples", r.samples},
            {"used_samples", r.used_samples},
            {"skipped_samples", r.skipped_samples},
            {"body_samples", r.body_samples},
            {"order_parameter", detail::estimate_json(r.order, "1")},
            {"mean_cos2", r.mean_cos2},
            {"flow_angle", {{"value", r.flow_angle}, {"unit", "rad"}}}};
}

class OrderParameter {
public:
    explicit OrderParameter(OrderParameterDef def) : def_(std::move(def)) {
        validate_regions(def_.regions, "OrderParameter");
        validate_sample_every("OrderParameter", def_.sample_every);
        require(!def_.kinds.empty(), "OrderParameter kinds: give at least one body kind");
        for (int k : def_.kinds) {
            require(k >= 0 && k <= 127, "OrderParameter kind must be in [0, 127], got ", k);
            counted_[static_cast<std::size_t>(k)] = true;
        }
        require_finite("OrderParameter axis_angle", def_.axis_angle);
        require_non_negative("OrderParameter min_flow_speed", def_.min_flow_speed);
        acc_.resize(def_.regions.size());
    }

    std::int64_t sample_every() const { return def_.sample_every; }
    const std::vector<Region>& regions() const { return def_.regions; }
    std::int64_t samples() const { return samples_; }

    template <class Sim>
    void sample(const Sim& sim) {
        const Bodies& B = sim.bodies();
        const std::size_t n = B.size();
        ++samples_;
        for (std::size_t r = 0; r < def_.regions.size(); ++r) {
            const Region& R = def_.regions[r];
            Accumulator& A = acc_[r];
            double ex = std::cos(def_.axis_angle), ey = std::sin(def_.axis_angle);
            if (def_.director == Director::flow) {
                double vx = 0, vy = 0, m = 0;
                for (std::size_t b = 0; b < n; ++b)
                    if (R.contains(B.x[b], B.y[b])) {
                        vx += B.vx[b];
                        vy += B.vy[b];
                        m += 1;
                    }
                if (m == 0) continue;
                vx /= m;
                vy /= m;
                const double v = std::hypot(vx, vy);
                if (!(v > def_.min_flow_speed)) {
                    ++A.skipped;
                    continue;
                }
                ex = vx / v;
                ey = vy / v;
                A.flow_x += vx;
                A.flow_y += vy;
            }
            double sum = 0, count = 0;
            for (std::size_t b = 0; b < n; ++b) {
                if (!counted_[static_cast<std::size_t>(static_cast<std::uint8_t>(B.kind[b]))] ||
                    !R.contains(B.x[b], B.y[b]))
                    continue;
                const double c = std::cos(B.theta[b]) * ex + std::sin(B.theta[b]) * ey;  // cos theta
                sum += 2 * c * c - 1;
                count += 1;
            }
            if (count == 0) continue;
            A.used += 1;
            A.n += count;
            A.sum += sum;
            A.s += sum / count;
            A.s2 += (sum / count) * (sum / count);
        }
    }

    OrderResult result(std::size_t r) const {
        require(r < def_.regions.size(), "OrderParameter: no region ", r, " (there are ", def_.regions.size(), ")");
        const Region& R = def_.regions[r];
        const Accumulator& A = acc_[r];
        OrderResult out;
        out.name = R.name;
        out.x0 = R.x0;
        out.x1 = R.x1;
        out.y0 = R.y0;
        out.y1 = R.y1;
        out.samples = samples_;
        out.used_samples = A.used;
        out.skipped_samples = A.skipped;
        out.body_samples = A.n;
        if (A.n > 0) out.order = {A.sum / A.n, detail::standard_error(static_cast<double>(A.used), A.s, A.s2)};
        out.mean_cos2 = 0.5 * (out.order.value + 1);
        out.flow_angle = def_.director == Director::flow ? std::atan2(A.flow_y, A.flow_x) : def_.axis_angle;
        return out;
    }
    OrderResult result(const std::string& name) const {
        for (std::size_t r = 0; r < def_.regions.size(); ++r)
            if (def_.regions[r].name == name) return result(r);
        throw error(grainflow::detail::cat("OrderParameter: no region named '", name, "'"));
    }
    std::vector<OrderResult> results() const {
        std::vector<OrderResult> out;
        for (std::size_t r = 0; r < def_.regions.size(); ++r) out.push_back(result(r));
        return out;
    }

    nlohmann::json json() const {
        nlohmann::json regions = nlohmann::json::array();
        for (const OrderResult& r : results()) regions.push_back(to_json(r));
        nlohmann::json kinds = def_.kinds;
        return {{"observer", "order_parameter"},
                {"sample_every", def_.sample_every},
                {"samples", samples_},
                {"kinds", kinds},
                {"director", std::string(to_string(def_.director))},
                {"axis_angle", def_.axis_angle},
                {"regions", regions}};
    }

private:
    struct Accumulator {
        std::int64_t used = 0, skipped = 0;
        double n = 0, sum = 0;             // (body, sample) pairs, sum of cos 2 theta
        double s = 0, s2 = 0;              // per-sample S: sum, sum of squares
        double flow_x = 0, flow_y = 0;     // summed per-sample mean velocities
    };

    OrderParameterDef def_;
    std::array<bool, 256> counted_{};
    std::int64_t samples_ = 0;
    std::vector<Accumulator> acc_;
};

}  // namespace grainflow::observe
