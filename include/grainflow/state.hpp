#pragma once
// Body and circle state as structure of arrays (one std::vector<double> per
// quantity; dense indices are internal and change at every spatial sort, the
// stable handle of a body is its `id`).
//
// Units: positions [d], velocities [sqrt(g d)], angles [rad], spins
// [1/sqrt(d/g)], forces [rho d^2 g], torques [rho d^3 g], masses [rho d^2].
#include <cstdint>
#include <vector>

#include "body_kind.hpp"

namespace grainflow {

using index_t = std::int32_t;

/// One body to put into a scene (the initial condition).
/// The range of a body's scale (BodyInit::scale): a ratio of 100 in size
/// between the smallest and largest disc. The cell grid is sized by the largest
/// circle and the time step by the smallest, so a wider spread would put
/// thousands of small circles in a cell and take thousands of steps per contact
/// of the large ones; the checks and tests cover this range.
inline constexpr double min_body_scale = 0.1, max_body_scale = 10.0;

struct BodyInit {
    BodyKind kind = BodyKind::disc;
    double x = 0, y = 0;    ///< centre of mass [d]
    double theta = 0;       ///< orientation [rad]; a dumbbell's axis is (cos, sin)
    double vx = 0, vy = 0;  ///< [sqrt(g d)]
    double omega = 0;       ///< [1/sqrt(d/g)]
    /// Linear size relative to the kind's geometry (polydisperse discs): radius
    /// x scale, mass x scale^2, inertia x scale^4. One-circle shapes only; 1 for
    /// every other shape. In [min_body_scale, max_body_scale].
    double scale = 1.0;
};

struct Bodies {
    std::vector<double> x, y, vx, vy, theta, omega;
    std::vector<double> fx, fy, torque;  ///< contact forces only (gravity enters the kick)
    std::vector<double> mass, inv_mass, inertia, inv_inertia;
    std::vector<double> radius;         ///< circle radius (Disc scenes) or bounding radius
    std::vector<std::int8_t> kind;      ///< BodyKind
    std::vector<std::int64_t> id;       ///< stable id, 0..N-1, never reused
    std::vector<index_t> first_circle;  ///< first circle of the body (multi-circle shapes)
    std::vector<std::int8_t> n_circles;

    std::size_t size() const { return x.size(); }

    void resize(std::size_t n) {
        for (auto* v : doubles()) v->resize(n);
        kind.resize(n);
        id.resize(n);
        first_circle.resize(n);
        n_circles.resize(n);
    }

    /// Every double column, in a fixed order (checkpoints, permutations).
    std::vector<std::vector<double>*> doubles() {
        return {&x, &y, &vx, &vy, &theta, &omega, &fx, &fy, &torque, &mass, &inv_mass, &inertia, &inv_inertia, &radius};
    }
};

/// Circles of multi-circle bodies (unused, and empty, in shape::Disc scenes).
/// Velocities are the circle centres' own (v + omega x offset), spins the
/// body's, refreshed after each drift, so that the pair loop reads one
/// contiguous record per circle.
struct Circles {
    std::vector<double> x, y, vx, vy, omega, radius, mass;  ///< mass: the body's (for m_eff)
    std::vector<double> off_x, off_y;                       ///< centre in the body frame
    std::vector<double> fx, fy, torque;                     ///< torque about the circle centre
    std::vector<index_t> body;
    std::vector<std::int64_t> key;  ///< stable: body id * stride + circle number (circle_key)

    std::size_t size() const { return x.size(); }
    void resize(std::size_t n) {
        for (auto* v : {&x, &y, &vx, &vy, &omega, &radius, &mass, &off_x, &off_y, &fx, &fy, &torque}) v->resize(n);
        body.resize(n);
        key.resize(n);
    }
};

/// Raw-pointer view of the circles, the only thing the force loops see. For
/// shape::Disc it points into the body arrays themselves.
struct CircleView {
    const double* x;
    const double* y;
    const double* vx;
    const double* vy;
    const double* omega;
    const double* radius;
    const double* mass;
    double* fx;
    double* fy;
    double* torque;
    std::size_t n;
};

/// Stable key of a circle: body id * stride + circle number. The stride is a
/// power of two >= the most circles a body of the scene has (2 for the study's
/// shapes: Simulation::circle_key_stride()); keys sort by body, then circle.
inline std::int64_t circle_key(std::int64_t body_id, int k, int stride = 2) { return body_id * stride + k; }

/// The key stride for bodies of at most `max_circles` circles: the smallest
/// power of two that is >= 2 and >= max_circles.
constexpr int circle_key_stride_for(int max_circles) {
    int s = 2;
    while (s < max_circles) s *= 2;
    return s;
}

/// Stable key of a circle pair (order-independent).
inline std::uint64_t pair_key(std::int64_t a, std::int64_t b) {
    const auto lo = static_cast<std::uint64_t>(a < b ? a : b);
    const auto hi = static_cast<std::uint64_t>(a < b ? b : a);
    return (lo << 32) | hi;
}

}  // namespace grainflow
