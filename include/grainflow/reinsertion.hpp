#pragma once
// Reinsertion on top: the study's periodic boundary in y (docs/physics.md, "Silos, opening, reinsertion").
//
// A body that has left through an orifice is put back at a random free place in
// a band above the bed: x uniform in [x_min + r_b, x_max - r_b] (r_b its
// bounding radius), y uniform in the band [bottom + r_b, bottom + r_b + band
// height), a random orientation, its velocity scaled by `speed_factor`, its
// forces cleared. Free means that its bounding circle overlaps no other body's.
// After `attempts_per_level` failed tries the band moves up by its height. The
// band's bottom is fixed when the orifices open (`gap` above the top of the
// settled bed) and stays there: a band that followed the highest body would
// climb with every reinserted body still falling.
//
// The Reinserter owns its random stream (checkpointed with the simulation, so
// a resumed run reinserts at the same places). The simulation records the
// discharge, calls place(), and erases the body's contact histories at the
// rebuild it forces for the next step.
#include <cmath>
#include <cstdint>
#include <vector>

#include "boundary/boundary.hpp"
#include "error.hpp"
#include "random.hpp"
#include "state.hpp"

namespace grainflow {

/// Reinsertion on top (the study's periodic boundary in y).
struct ReinsertionDef {
    /// Reinserted velocity = speed_factor * exit velocity (the study's "reduced
    /// velocities" without a value; 0: at rest).
    double speed_factor = 0.0;
    /// The band starts `gap` above the top of the highest body at the moment the
    /// orifices open (the settled bed) and stays there [d].
    double gap = 2.0;
    double band_height = 4.0;      ///< height of the band [d]
    int attempts_per_level = 200;  ///< random tries before the band is raised by its height

    void validate() const {
        require_non_negative("reinsertion speed_factor", speed_factor);
        require_non_negative("reinsertion gap", gap);
        require_positive("reinsertion band_height", band_height);
        require(attempts_per_level > 0, "reinsertion attempts_per_level must be > 0, got ", attempts_per_level);
    }
};

class Reinserter {
public:
    explicit Reinserter(std::uint64_t seed) : rng_(seed) {}

    const ReinsertionDef& def() const { return def_; }
    void set_def(const ReinsertionDef& d) {
        d.validate();
        def_ = d;
    }

    /// Fixes the band `gap` above the top of the highest body (at the opening).
    void fix_band(const Bodies& B, const boundary::Rect& box) {
        double top = box.y_min;
        for (std::size_t b = 0; b < B.size(); ++b) top = std::max(top, B.y[b] + B.radius[b]);
        band_bottom_ = top + def_.gap;
    }
    double band_bottom() const { return band_bottom_; }

    /// Puts body b at a random free place in the band (see the file comment),
    /// with its axis (ux, uy) set from the new orientation. `step` names the
    /// step in the error when no place is found up to 1000 bands higher.
    void place(Bodies& B, std::vector<double>& ux, std::vector<double>& uy, std::size_t b, const boundary::Rect& box,
               std::int64_t step) {
        const double rb = B.radius[b];
        const double x_lo = box.x_min + rb, x_hi = box.x_max - rb;
        require(x_hi > x_lo, "container is too narrow to reinsert a body of radius ", rb);
        double y_lo = band_bottom_ + rb;
        const double band = def_.band_height;
        for (int level = 0;; ++level) {
            for (int attempt = 0; attempt < def_.attempts_per_level; ++attempt) {
                const double px = rng_.uniform(x_lo, x_hi);
                const double py = y_lo + rng_.uniform() * band;
                if (is_free(B, b, px, py, rb)) {
                    const double f = def_.speed_factor;
                    B.x[b] = px;
                    B.y[b] = py;
                    B.theta[b] = rng_.angle();
                    ux[b] = std::cos(B.theta[b]);
                    uy[b] = std::sin(B.theta[b]);
                    B.vx[b] *= f;
                    B.vy[b] *= f;
                    B.omega[b] *= f;
                    B.fx[b] = B.fy[b] = B.torque[b] = 0.0;
                    return;
                }
            }
            y_lo += band;  // band full here: try one band higher
            if (level > 1000)
                throw numerical_error(detail::cat("could not reinsert body ", B.id[b], " at step ", step,
                                                  ": no free place found up to y = ", y_lo));
        }
    }

    // checkpoints: the stream and the band
    const Random& rng() const { return rng_; }
    Random& rng() { return rng_; }
    void set_band_bottom(double y) { band_bottom_ = y; }

private:
    static bool is_free(const Bodies& B, std::size_t self, double px, double py, double rb) {
        for (std::size_t o = 0; o < B.size(); ++o) {
            if (o == self) continue;
            const double dx = B.x[o] - px, dy = B.y[o] - py, rr = B.radius[o] + rb;
            if (dx * dx + dy * dy < rr * rr) return false;
        }
        return true;
    }

    ReinsertionDef def_{};
    Random rng_;
    double band_bottom_ = 0;
};

}  // namespace grainflow
