#pragma once
// The per-step loops of Simulation::step(), as free functions over raw arrays.
//
// Each takes its arrays as restrict pointer parameters and is marked
// [[gnu::noinline]]: inlined into the (large) step, GCC 12 loses the restrict
// information and leaves some of them scalar (checked with -fopt-info-vec; a
// call per loop per step costs nothing measurable). docs/performance.md says
// how to check that they still vectorise after a change.
#include <array>
#include <cmath>
#include <cstddef>

#include "../contact/contact.hpp"
#include "../geometry/segment.hpp"
#include "../state.hpp"

// Loops kept scalar on purpose (GRAINFLOW_SCALAR_LOOP): where each element
// gathers a few values through an index and does little arithmetic with them,
// AMD's vector gathers cost more than scalar loads: place_circles and
// reduce_to_bodies, scalar, step the X_db = 0.5 discharges faster than
// vectorised, with the same bits, where the pair kernel has the arithmetic to
// pay for its gathers and stays vectorised (the A/B figures: CHANGELOG.md,
// "Scalar place_circles and reduce_to_bodies").
#if defined(__clang__)
#define GRAINFLOW_SCALAR_LOOP
#define GRAINFLOW_SCALAR_LOOP_PRAGMA _Pragma("clang loop vectorize(disable)")
#elif defined(__GNUC__)
#define GRAINFLOW_SCALAR_LOOP gnu::optimize("no-tree-vectorize"),
#define GRAINFLOW_SCALAR_LOOP_PRAGMA
#else
#define GRAINFLOW_SCALAR_LOOP
#define GRAINFLOW_SCALAR_LOOP_PRAGMA
#endif

namespace grainflow {

namespace detail {

/// Rotates each axis (ux, uy) by the drift angle a = dt w with Taylor series
/// of sin and cos; returns whether some |a| > 0.1 (the caller then recomputes
/// the axes from theta with libm).
[[gnu::noinline]] inline bool rotate_axes(std::size_t n, double dt, const double* __restrict w, double* __restrict ux,
                                          double* __restrict uy) {
    // Horner form with the reciprocals as constants: no division, no branch
    constexpr double s3 = 1.0 / 6, s5 = 1.0 / 20, s7 = 1.0 / 42, s9 = 1.0 / 72;
    constexpr double c2 = 1.0 / 2, c4 = 1.0 / 12, c6 = 1.0 / 30, c8 = 1.0 / 56;
    long large = 0;  // an integer sum, not a bool "or": GCC vectorises only this form
    for (std::size_t b = 0; b < n; ++b) {
        const double a = dt * w[b], a2 = a * a;
        large += a2 > 0.01 ? 1 : 0;
        const double s = a * (1.0 - a2 * s3 * (1.0 - a2 * s5 * (1.0 - a2 * s7 * (1.0 - a2 * s9))));
        const double c = 1.0 - a2 * c2 * (1.0 - a2 * c4 * (1.0 - a2 * c6 * (1.0 - a2 * c8)));
        const double nx = c * ux[b] - s * uy[b];
        const double ny = s * ux[b] + c * uy[b];
        ux[b] = nx;
        uy[b] = ny;
    }
    return large != 0;
}

/// Circle centres and velocities from their bodies: c = X + R(theta) o,
/// v_c = V + w perp(c - X). Scalar (see GRAINFLOW_SCALAR_LOOP above).
[[GRAINFLOW_SCALAR_LOOP gnu::noinline]] inline void place_circles(std::size_t nc, const index_t* __restrict body, const double* __restrict ox,
                                            const double* __restrict oy, const double* __restrict ux,
                                            const double* __restrict uy, const double* __restrict bx,
                                            const double* __restrict by, const double* __restrict bvx,
                                            const double* __restrict bvy, const double* __restrict bw,
                                            double* __restrict cx, double* __restrict cy, double* __restrict cvx,
                                            double* __restrict cvy, double* __restrict cw) {
    GRAINFLOW_SCALAR_LOOP_PRAGMA
    for (std::size_t c = 0; c < nc; ++c) {
        const auto b = static_cast<std::size_t>(body[c]);
        const double rx = ux[b] * ox[c] - uy[b] * oy[c];
        const double ry = uy[b] * ox[c] + ux[b] * oy[c];
        cx[c] = bx[b] + rx;
        cy[c] = by[b] + ry;
        const double w = bw[b];
        cvx[c] = bvx[b] - w * ry;
        cvy[c] = bvy[b] + w * rx;
        cw[c] = w;
    }
}

/// Whether some point moved more than sqrt(lim2) from its reference (or is NaN).
[[gnu::noinline]] inline bool any_moved_beyond(std::size_t n, double lim2, const double* __restrict x,
                                               const double* __restrict y, const double* __restrict rx,
                                               const double* __restrict ry) {
    long count = 0;  // an integer sum, not a bool "or": GCC vectorises only this form
    for (std::size_t i = 0; i < n; ++i) {
        const double dx = x[i] - rx[i], dy = y[i] - ry[i];
        count += dx * dx + dy * dy <= lim2 ? 0 : 1;
    }
    return count != 0;
}

/// Body force = sum of its (one or two) circles' forces; body torque = the
/// circles' torques plus (c - X) x F of each. Branch-free: a one-circle body
/// reads its circle twice and masks the second read. Scalar (see
/// GRAINFLOW_SCALAR_LOOP above).
template <class Count>
[[GRAINFLOW_SCALAR_LOOP gnu::noinline]] void reduce_to_bodies(std::size_t nb, const index_t* __restrict first, const Count* __restrict ncirc,
                                        const double* __restrict bx, const double* __restrict by,
                                        const double* __restrict cx, const double* __restrict cy,
                                        const double* __restrict cfx, const double* __restrict cfy,
                                        const double* __restrict ctq, double* __restrict fx, double* __restrict fy,
                                        double* __restrict tq) {
    GRAINFLOW_SCALAR_LOOP_PRAGMA
    for (std::size_t b = 0; b < nb; ++b) {
        const index_t c0 = first[b];
        const index_t extra = static_cast<index_t>(ncirc[b]) - 1;  // 0 or 1
        const index_t c1 = c0 + extra;
        const bool two = extra != 0;
        const double t0 = ctq[c0] + ((cx[c0] - bx[b]) * cfy[c0] - (cy[c0] - by[b]) * cfx[c0]);
        const double t1 = ctq[c1] + ((cx[c1] - bx[b]) * cfy[c1] - (cy[c1] - by[b]) * cfx[c1]);
        fx[b] = (0.0 + cfx[c0]) + (two ? cfx[c1] : 0.0);
        fy[b] = (0.0 + cfy[c0]) + (two ? cfy[c1] : 0.0);
        tq[b] = (0.0 + t0) + (two ? t1 : 0.0);
    }
}

/// The same for bodies of any number of circles (a shape with a kind of three
/// or more): the sums in circle order, ((0 + f_0) + f_1) + ..., so that a body
/// of one or two circles gets the bits of reduce_to_bodies.
template <class Count>
[[gnu::noinline]] void reduce_to_bodies_any(std::size_t nb, const index_t* __restrict first,
                                            const Count* __restrict ncirc, const double* __restrict bx,
                                            const double* __restrict by, const double* __restrict cx,
                                            const double* __restrict cy, const double* __restrict cfx,
                                            const double* __restrict cfy, const double* __restrict ctq,
                                            double* __restrict fx, double* __restrict fy, double* __restrict tq) {
    for (std::size_t b = 0; b < nb; ++b) {
        const auto c0 = static_cast<std::size_t>(first[b]), ce = c0 + static_cast<std::size_t>(ncirc[b]);
        double sx = 0.0, sy = 0.0, st = 0.0;
        for (std::size_t c = c0; c < ce; ++c) {
            sx += cfx[c];
            sy += cfy[c];
            st += ctq[c] + ((cx[c] - bx[b]) * cfy[c] - (cy[c] - by[b]) * cfx[c]);
        }
        fx[b] = sx;
        fy[b] = sy;
        tq[b] = st;
    }
}

/// Velocity Verlet's kick v += a dt/2 (gravity -g along y) over n bodies and,
/// with Drift, then x += v dt in the same pass (one pass over the body arrays
/// instead of two): the step's first half is verlet_half<true>, its second
/// (with the new forces) verlet_half<false>, which leaves x, y, th alone.
template <bool Drift>
[[gnu::noinline]] void verlet_half(std::size_t n, double dt, double g, double* __restrict x, double* __restrict y,
                                   double* __restrict th, double* __restrict vx, double* __restrict vy,
                                   double* __restrict w, const double* __restrict fx, const double* __restrict fy,
                                   const double* __restrict tq, const double* __restrict im,
                                   const double* __restrict ii) {
    const double half = 0.5 * dt;
    for (std::size_t b = 0; b < n; ++b) {
        vx[b] += half * (fx[b] * im[b]);
        vy[b] += half * (fy[b] * im[b] - g);
        w[b] += half * (tq[b] * ii[b]);
        if constexpr (Drift) {
            x[b] += dt * vx[b];
            y[b] += dt * vy[b];
            th[b] += dt * w[b];
        }
    }
}

// The pair kernels come in two forms. General: radii per circle, R_eff and
// m_eff per pair (filled at each rebuild). Uniform (`Uniform = true`): every
// circle of the scene has one radius r and every body one mass (a Disc scene,
// a Mixture of only discs or only dumbbells), and the kernel loads none of
// them. The uniform R_eff and m_eff are computed with the same formulas as the
// per-pair ones, so both forms give the same bits.

/// The one contact kernel: the response of contact k of a list, whatever its
/// partner (a circle, or a wall: a partner at rest, of radius 0 and infinite
/// mass, at the segment's closest point). Given the separation r = c_a -
/// c_partner, the sum of the radii rs, R_eff, m_eff, the relative velocity of
/// the centres and the rolling term R_a w_a + R_b w_b, it tests the overlap,
/// fills the kinematics, calls the law and writes the contact's outputs: the
/// force on `a` (ofx, ofy), n x F_t (onxft; the torques are -R times it) and
/// the new history. A contact that does not touch gets zero force and zero
/// history. Branch-free (selects only), so that the loops around it vectorise;
/// always inlined into them (its own pointers are not restrict: the loop's are).
/// What one contact gives: the force on `a`, n x F_t (the torques are -R
/// times it), and whether it touches (a contact that does not gets zeros).
/// Whether circles at separation (rx, ry) with radii summing to rs touch: the
/// one overlap test of contact_response and of the row kernel's staging
/// (circle_rows.hpp; its AVX-512 lanes repeat these operations).
inline bool touches(double rx, double ry, double rs) { return rx * rx + ry * ry < rs * rs; }

struct ContactOut {
    double fx, fy, nxft;
    bool touching;
};
template <class Law, std::size_t H>
[[gnu::always_inline]] inline ContactOut contact_response(const Law& law, double dt, double rx, double ry, double rs,
                                                          double re, double me, double dvx, double dvy,
                                                          double rolling, std::array<double, H>& h) {
    const double rsq = rx * rx + ry * ry;
    const bool touching = touches(rx, ry, rs);
    // every operation done for every pair and only the results selected
    // (select_bits.hpp: the loops vectorise for AVX2 and NEON too)
    const double root = std::sqrt(rsq);
    const double dist = select_bits(touching, root, rs);
    const contact::Kinematics kin = contact::kinematics(rx, ry, dist, rs - dist, re, me, dvx, dvy, rolling);
    const contact::Force f = law.force(kin, dt, h);
    const double fx = f.fn * kin.nx + f.ftx;
    const double fy = f.fn * kin.ny + f.fty;
    const double nxft = kin.nx * f.fty - kin.ny * f.ftx;  // n x F_t
    return {select_bits(touching, fx, 0.0), select_bits(touching, fy, 0.0),
            select_bits(touching, nxft, 0.0), touching};
}

/// The loads and stores around contact_response, in the loop of each kernel
/// (no restrict of its own: with restrict on an inlined function's parameters
/// GCC 12 gives up vectorising the loop; CHANGELOG.md, "Contact records").
template <class Law, std::size_t H>
[[gnu::always_inline]] inline void store_response(const ContactOut& o, const std::array<double, H>& h, std::size_t k,
                                                  double* ofx, double* ofy, double* onxft,
                                                  const std::array<double*, H>& hist) {
    ofx[k] = o.fx;
    ofy[k] = o.fy;
    onxft[k] = o.nxft;
    for (std::size_t q = 0; q < H; ++q) hist[q][k] = select_bits(o.touching, h[q], 0.0);
}

/// Phase 1 of the wall loop: the same response, the partner of circle A[k]
/// being the closest point of segment S[k] (at rest, radius 0 in the sum of
/// radii and the rolling term, R_eff = R_a, m_eff = M_i: LAMMPS fix wall/gran).
template <class Law, std::size_t H>
[[gnu::noinline]] void wall_kernel(const Law& law_in, double dt, std::size_t nw, const index_t* __restrict A,
                                   const index_t* __restrict S, const geometry::Segment* __restrict segs,
                                   const double* __restrict x, const double* __restrict y,
                                   const double* __restrict vx, const double* __restrict vy,
                                   const double* __restrict w, const double* __restrict rad,
                                   const double* __restrict mass, double* __restrict ofx, double* __restrict ofy,
                                   double* __restrict onxft, std::array<double*, H> hist) {
    const Law law = law_in;
    // vectorised loop: wall_kernel (tests/compile/vectorised.cmake checks that it is)
    for (std::size_t k = 0; k < nw; ++k) {
        const auto i = static_cast<std::size_t>(A[k]);
        const geometry::ClosestPoint q = geometry::closest_point(segs[static_cast<std::size_t>(S[k])], x[i], y[i]);
        const double ra = rad[i];
        std::array<double, H> h;
        for (std::size_t p = 0; p < H; ++p) h[p] = hist[p][k];
        const ContactOut o =
            contact_response(law, dt, x[i] - q.x, y[i] - q.y, ra, ra, mass[i], vx[i], vy[i], ra * w[i], h);
        store_response<Law, H>(o, h, k, ofx, ofy, onxft, hist);
    }
}

/// The step's force accumulators: one row per circle of fx, fy, torque and a
/// scratch lane (doubles; 32-byte aligned in a 64-byte aligned array), so
/// that the pair scatter adds a side with one 256-bit load, add and store
/// instead of three scalar ones (circle_rows.hpp). They are zero between
/// steps: unpack_forces moves them to the circles' columns and zeroes them.
inline constexpr std::size_t force_width = 4;

/// Phase 2 of the wall loop: adds every wall contact's force and torque -R n x F_t
/// to its circle's force row, in list order.
[[gnu::noinline]] inline void scatter_wall_forces(std::size_t nw, const index_t* __restrict A,
                                                  const double* __restrict ofx, const double* __restrict ofy,
                                                  const double* __restrict onxft, const double* __restrict rad,
                                                  double* __restrict F) {
    for (std::size_t k = 0; k < nw; ++k) {
        double* r = F + force_width * static_cast<std::size_t>(A[k]);
        r[0] += ofx[k];
        r[1] += ofy[k];
        r[2] -= rad[A[k]] * onxft[k];
    }
}

}  // namespace detail

}  // namespace grainflow
