#pragma once
// observe::CoarseGrain: time-averaged continuum fields on a regular grid,
// accumulated during the run (docs/physics.md,
// "Coarse-graining"; docs/architecture.md, "Coarse-graining observer").
//
// Per frame, at every grid point r_p, with W the cut Gaussian (cg_kernel.hpp),
// A_a = pi R_a^2 the area of circle a, v_a its centre's own velocity, w_a its
// body's spin:
//   phi = sum A_a W,  p = sum A_a v_a W,  v = p / phi,
//   Omega = sum A_a w_a W / phi,  Omega_fl = sum A_a (w_a - Omega)^2 W / phi,
//   T_g = sum A_a |v_a - v|^2 W / (2 phi),
//   sigma_k = -sum A_a (v_a - v) (x) (v_a - v) W      (kinetic stress),
//   sigma   = -sum_legs f (x) l J(r_p; leg)            (contact stress),
// J the exact line integral of W along the leg. Legs of a pair contact (force
// f on the body of circle a, branch vectors from the records): for bodies of
// several circles two legs, from b's body centre of mass to the contact point
// and on to a's (l = the leg's vector, pointing towards a's body, so that
// f (x) l > 0 for a repulsive contact); for one-circle bodies the two legs are
// collinear and are one, b's centre to a's (the study's formula). A wall
// contact: one leg from the contact point to the body's centre of mass.
// Gradients from the analytic gradient of the kernel: grad W(r_p - c) =
// -2 (r_p - c)/w^2 W (times Kernel::gradient_factor(), 1 + 1.1e-3, which
// makes it exact for linear fields: cg_kernel.hpp), so grad phi and grad p are
// sums like phi's, and
//   grad v = (grad p - v (x) grad phi) / phi,  (grad v)_ab = d v_a / d x_b.
// Derived: P = -tr(sigma)/2, |tau| = sqrt(((s_xx - s_yy)/2)^2 + s_xy^2) with
// s_xy the symmetric part (s_xy + s_yx)/2; D = sym(grad v); shear rate
// gamma_dot = 2 sqrt(((D_xx - D_yy)/2)^2 + D_xy^2) (= gamma for v_x = gamma y);
// inertial number I = gamma_dot d / sqrt(P / rho), d the mean circle diameter,
// rho = 1.
//
// Averages: phi, sigma, P and |tau| over all frames; the ratios (v, speed,
// Omega, Omega_fl, T_g, sigma_k, grad v) over the frames where the point's phi
// >= phi_min; mu_frames = |tau|/P and I_frames over the frames where also
// P > 0. From the averaged fields: mu = |tau(<sigma>)| / <P>, shear_rate from
// <grad v>, inertial_number from it and <P>. Points with no valid frame hold 0
// (frames_valid says how many frames each point has).
//
// The observer is a composition of one header per part (docs/architecture.md,
// "Coarse-graining observer"), none of which includes this one:
//   cg_def.hpp            CoarseGrainDef, its checks and the grid's size
//   cg_kernel.hpp         the kernel, erf and exp, the line integral along a leg
//   cg_grid.hpp           GridLayout: the grid, its padded rows, the kernel's reach
//   cg_rows.hpp           RowSplit (the threads' rows, balanced), build_lists
//   cg_frame.hpp          FramePlanes: one frame's sums on the padded grid
//   cg_circle_sums.hpp    CircleSums: the circles' sums of a frame
//   cg_leg_integrals.hpp  StressLeg, append_legs, LegIntegrals: the contact stress of a frame
//   cg_vector.hpp         the vector kernels of the two above (detail/simd.hpp)
//   cg_accumulator.hpp    FrameAccumulator: the time sums per point, and their checkpoint I/O
//   cg_fields.hpp         the averaged fields (FieldSet) and the mu(I) table
// Each row of the grid is written by one thread and each point's sum has a
// fixed order, so the fields do not depend on the number of threads.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "../error.hpp"
#include "../state.hpp"
#include "cg_accumulator.hpp"
#include "cg_circle_sums.hpp"
#include "cg_def.hpp"
#include "cg_fields.hpp"
#include "cg_frame.hpp"
#include "cg_grid.hpp"
#include "cg_kernel.hpp"
#include "cg_leg_integrals.hpp"
#include "field_set.hpp"

namespace grainflow::observe {

class CoarseGrain {
public:
    explicit CoarseGrain(const CoarseGrainDef& def = {}) : def_(def) {
        cg::check(def);
        const auto [nxd, nyd] = grid_points(def);
        layout_ = cg::GridLayout(Grid{def.x0, def.y0, def.spacing, static_cast<int>(nxd), static_cast<int>(nyd)},
                                 cg::Kernel{def.width, def.cut});
        planes_ = cg::FramePlanes(layout_.plane_points());
        accumulator_ = cg::FrameAccumulator(layout_.grid().size());
    }

    /// The grid's columns and rows for `def` (as doubles: before the cg::max_grid_points cap is checked).
    static std::pair<double, double> grid_points(const CoarseGrainDef& def) { return cg::grid_points(def); }
    /// What the constructor allocates for `def`'s grid [bytes]: the frame and
    /// stress planes (rows padded to a multiple of 8 points) and the
    /// accumulators; before any allocation (a memory estimate, scene.hpp).
    static double storage_bytes(const CoarseGrainDef& def) {
        const auto [nx, ny] = grid_points(def);
        const double row_stride = std::ceil(nx / 8) * 8;  // GridLayout::row_stride()
        const double planes = static_cast<int>(cg::n_frame) + static_cast<int>(cg::n_stress),
                     acc = static_cast<int>(cg::n_acc);
        return static_cast<double>(sizeof(double)) * (planes * row_stride * ny + acc * nx * ny);
    }
    /// The accumulators' share of storage_bytes() (what save_state copies).
    static double accumulator_bytes(const CoarseGrainDef& def) {
        const auto [nx, ny] = grid_points(def);
        return static_cast<double>(sizeof(double)) * static_cast<int>(cg::n_acc) * nx * ny;
    }

    std::int64_t sample_every() const { return def_.sample_every; }
    const CoarseGrainDef& def() const { return def_; }
    const Grid& grid() const { return layout_.grid(); }
    const cg::Kernel& kernel() const { return layout_.kernel(); }
    std::size_t frames() const { return accumulator_.frames(); }
    /// Mean circle diameter over the frames' circles [d] (the d of I).
    double mean_diameter() const { return accumulator_.mean_diameter(); }

    /// One frame of a simulation: its circles, and its contact records' legs.
    template <class Sim>
    void sample(const Sim& sim) {
        const double diameter = begin_frame(sim.circles());
        if (def_.contact_stress) {
            const auto view = sim.contacts();
            // each thread collects the legs of the contacts that can reach its
            // rows, in contact order (the same legs, in the same order, as
            // sample_frame with all of them): no serial pass over the
            // records. A contact of two one-circle bodies (the discs of a
            // mixture) has collinear legs, joined: its line of centres is one
            // leg. Contacts whose bodies are out of reach are left out before
            // their records (about half of a bed's).
            const double r = kernel().support();
            legs_.for_row_ranges(layout_, [&](int jlo, int jhi, cg::LegWork& work) {
                const double ylo = grid().y(jlo) - r, yhi = grid().y(jhi - 1) + r;
                work.collected.clear();
                for (std::size_t k = 0; k < view.size(); ++k) {
                    const auto d = view.body_discs(k);
                    if (!layout_.disc_reaches(d[0], d[1], d[2], ylo, yhi) &&
                        !layout_.disc_reaches(d[3], d[4], d[5], ylo, yhi))
                        continue;
                    append_legs(view[k], Sim::one_circle || view.one_circle_bodies(k), work.collected);
                }
                cg::LegIntegrals::legs_of_rows(work.collected, jlo, jhi, layout_, planes_.stress.data(), work);
            });
        }
        accumulator_.add_frame(planes_, layout_, def_, diameter);
    }

    /// One frame from circles and stress legs directly (hand-built scenes).
    void sample_frame(const CircleView& c, std::span<const StressLeg> legs) {
        const double d = begin_frame(c);
        if (def_.contact_stress)
            legs_.for_row_ranges(layout_, [&](int jlo, int jhi, cg::LegWork& work) {
                cg::LegIntegrals::legs_of_rows(legs, jlo, jhi, layout_, planes_.stress.data(), work);
            });
        accumulator_.add_frame(planes_, layout_, def_, d);
    }

    /// The time-averaged fields (see the file comment for which average each is).
    FieldSet fields() const { return cg::fields_of(accumulator_, layout_.grid(), def_.contact_stress); }

    /// mu against I from the averaged fields, binned in log10 I: points with
    /// <phi> >= flow_phi_min, shear_rate > flow_shear_min, <P> > 0.
    std::vector<MuIBin> mu_of_i() const {
        require(def_.contact_stress, "CoarseGrain::mu_of_i needs the contact stress (contact_stress = false)");
        return cg::mu_of_i(fields(), def_);
    }

    /// The accumulated sums (frames, the time sums of every point, the
    /// diameter sums), for a checkpoint (io/state_stream.hpp): restore_state on
    /// an observer of the same grid continues them bit for bit. The per-frame
    /// sums are not saved (a frame starts from zero).
    template <class Writer>
    void save_state(Writer& w) const {
        accumulator_.save_state(w);
    }
    template <class Reader>
    void restore_state(Reader& r) {
        accumulator_.restore_state(r);
    }

    /// Forgets every frame.
    void clear() { accumulator_.clear(); }

    /// gamma_dot = 2 sqrt(((D_xx - D_yy)/2)^2 + D_xy^2), D = sym(grad v): twice
    /// the largest shear strain rate, = gamma for v_x = gamma y.
    static double shear_rate_of(const Eigen::Matrix2d& grad) { return cg::shear_rate_of(grad); }

private:
    /// A frame's circles: the diameter sums and the circle sums; returns the
    /// frame's mean circle diameter. (planes_.circles is written whole, block
    /// by block, by the circle sums; planes_.stress is zeroed band by band by
    /// the threads that fill it in the leg integrals; without the contact
    /// stress it stays zero from the constructor.)
    double begin_frame(const CircleView& c) {
        const double d = accumulator_.add_diameters(c);
        circles_.add(c, layout_, planes_);
        return d;
    }

    CoarseGrainDef def_;
    cg::GridLayout layout_;
    cg::FramePlanes planes_;
    cg::CircleSums circles_;
    cg::LegIntegrals legs_;
    cg::FrameAccumulator accumulator_;
};

}  // namespace grainflow::observe
