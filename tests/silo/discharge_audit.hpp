#pragma once
// Step-by-step checks of a discharge through one centred base opening
// [-W/2, W/2] at y = 0 (shared by the silo and hopper tests):
//  - every circle crossing y = 0 downwards does so inside the opening (the
//    largest overlap its circle would have with the nearer edge is kept);
//  - a body leaves only after each of its circles crossed;
//  - every reinserted body is in the band (centre between band bottom + r and
//    that + band height, or in the next two bands up), at least `min_y` above
//    the base with its bounding circle, inside the side walls, at rest, its
//    circles overlapping no other circle.
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <boost/test/unit_test.hpp>

#include <grainflow/state.hpp>

#include "support.hpp"

namespace gtest {

class DischargeAudit {
public:
    /// Side walls at +-half_width, the opening W centred on x = 0; a reinserted
    /// body's lowest point must be above min_y.
    DischargeAudit(double side, double w, double lowest = -1e300) : half_width(side), opening(w), min_y(lowest) {}
    double half_width, opening, min_y;
    double band_height = 4.0;  ///< ReinsertionDef's default
    std::size_t crossings = 0, reinserted = 0, raised = 0;
    double worst_crossing_overlap = -1e300, worst_gap = 1e300;

    template <class Sim>
    void start(const Sim& sim) {
        std::int64_t max_id = 0;
        for (auto id : sim.bodies().id) max_id = std::max(max_id, id);
        prev_y_.assign(static_cast<std::size_t>(max_id + 1), {1e300, 1e300});
        crossed_.assign(static_cast<std::size_t>(max_id + 1), 0);
    }

    /// After one sim.step(); `before` is the number of discharges before it.
    template <class Sim>
    void after_step(const Sim& sim, std::size_t before) {
        const grainflow::Bodies& B = sim.bodies();
        const grainflow::CircleView c = sim.circles();
        const double bottom = sim.reinsertion_band_bottom();
        // reinserted bodies first (their circles jumped from below the base to the top)
        for (std::size_t e = before; e < sim.discharges().size(); ++e) {
            const auto& ev = sim.discharges()[e];
            const std::size_t b = sim.index_of(ev.body);
            const auto id = static_cast<std::size_t>(ev.body);
            BOOST_TEST(crossed_[id] == B.n_circles[b], "body " << ev.body << " left without crossing the base line");
            crossed_[id] = 0;
            const double r = B.radius[b];
            BOOST_TEST(B.y[b] >= bottom + r);
            const auto level = static_cast<int>(std::floor((B.y[b] - bottom - r) / band_height));
            BOOST_TEST(level <= 2, "body " << ev.body << " reinserted at y = " << B.y[b] << ", band " << level);
            raised += level > 0;
            BOOST_TEST(std::fabs(B.x[b]) <= half_width - r);
            BOOST_TEST(B.y[b] - r > min_y);
            BOOST_TEST(B.vx[b] == 0.0);
            BOOST_TEST(B.vy[b] == 0.0);
            BOOST_TEST(B.omega[b] == 0.0);
            worst_gap = std::min(worst_gap, min_gap(sim, b));
            ++reinserted;
        }
        for (std::size_t b = 0; b < B.size(); ++b) {
            const auto id = static_cast<std::size_t>(B.id[b]);
            for (int k = 0; k < B.n_circles[b]; ++k) {
                const auto i = static_cast<std::size_t>(B.first_circle[b] + k);
                double& py = prev_y_[id][static_cast<std::size_t>(k)];
                if (py > 0 && c.y[i] <= 0) {
                    // the overlap its circle would have with the nearer edge of the opening
                    worst_crossing_overlap = std::max(worst_crossing_overlap, c.radius[i] - (0.5 * opening - std::fabs(c.x[i])));
                    ++crossed_[id];
                    ++crossings;
                }
                py = c.y[i];
            }
        }
    }

private:
    std::vector<std::array<double, 2>> prev_y_;  ///< by body id, circle number
    std::vector<int> crossed_;
};

}  // namespace gtest
