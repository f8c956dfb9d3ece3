#pragma once
// BodyStore: the bodies and their circles as the step holds them. The body
// arrays (state.hpp), the body axes (cos theta, sin theta), the circles laid
// out from their bodies' kinds (none for one-circle shapes: the circle view
// aliases the body arrays), their stable keys, the geometry of every kind the
// shape accepts, the sizes of the kinds present (which set the neighbour grid,
// the time-step check and the uniform pair kernel), the spatial sort, and the
// reduction of the circles' forces onto their bodies. What it is given is
// checked before (include/grainflow/simulation/scene_checks.hpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

#include "../detail/step_kernels.hpp"
#include "../neighbor/verlet_list.hpp"
#include "../parallel.hpp"
#include "../shape/shape.hpp"
#include "../state.hpp"

namespace grainflow {

/// The sizes of the kinds a scene holds (BodyStore::set_kind_sizes).
struct KindSizes {
    std::array<bool, max_kinds> present{};  ///< kinds the scene holds (all accepted kinds in an empty scene)
    std::array<double, max_kinds> scale_min{}, scale_max{};  ///< body scales present, per kind
    bool scaled = false;  ///< some body is not of its kind's size (polydisperse): no uniform kernel
    double max_circle_radius = 0, max_bounding_radius = 0;
    int max_circles_present = 1;  ///< most circles of a body present
    /// One circle radius and one body mass in the scene: the uniform pair
    /// kernel, with these constants (the per-pair formulas: the same bits).
    bool uniform = false;
    double uniform_r = 0, uniform_r_eff = 0, uniform_m_eff = 0;
};

template <bool OneCircle>
struct BodyStore {
    static constexpr bool one_circle = OneCircle;

    std::array<BodyGeometry, max_kinds> geometry{};  ///< per kind the shape accepts
    std::array<bool, max_kinds> accepted{};          ///< the kinds the shape accepts
    int key_stride = 2;                              ///< circle key = body id * stride + circle
    KindSizes sizes;

    Bodies bodies;
    std::vector<double> axis_x, axis_y;     ///< body axes (cos theta, sin theta)
    Circles circles;                        ///< empty for one-circle shapes
    std::vector<std::int64_t> circle_keys;  ///< stable circle keys

    /// The radius column of a body of this kind at scale 1: its circle
    /// (one-circle shapes) or its bounding radius. A body of scale s has s times it.
    static double base_radius(const BodyGeometry& g) { return one_circle ? g.radius[0] : g.bounding_radius; }
    static std::size_t kind_index(BodyKind k) { return static_cast<std::size_t>(static_cast<int>(k)); }

    /// The circles the step splits over threads (the bodies for one-circle shapes).
    std::size_t circle_count() const {
        if constexpr (one_circle)
            return bodies.size();
        else
            return circles.size();
    }
    /// Dense index of the body circle c belongs to (c itself for one-circle shapes).
    std::size_t body_of_circle(std::size_t c) const {
        if constexpr (one_circle)
            return c;
        else
            return static_cast<std::size_t>(circles.body[c]);
    }
    /// The circle-to-body map the neighbour lists skip pairs of one body by (null: one circle a body).
    const index_t* circle_body() const {
        if constexpr (one_circle)
            return nullptr;
        else
            return circles.body.data();
    }

    /// The circles the force loops see (for one-circle shapes: the bodies themselves).
    CircleView view() {
        if constexpr (one_circle) {
            Bodies& B = bodies;
            return {B.x.data(),    B.y.data(),  B.vx.data(), B.vy.data(),     B.omega.data(), B.radius.data(),
                    B.mass.data(), B.fx.data(), B.fy.data(), B.torque.data(), B.size()};
        } else {
            Circles& C = circles;
            return {C.x.data(),    C.y.data(),  C.vx.data(), C.vy.data(),     C.omega.data(), C.radius.data(),
                    C.mass.data(), C.fx.data(), C.fy.data(), C.torque.data(), C.size()};
        }
    }
    CircleView view() const { return const_cast<BodyStore*>(this)->view(); }

    /// The bodies of `init` (checked by detail::check_body_inits), with ids
    /// 0..N-1, their circles and the kinds' sizes.
    void set_bodies(std::span<const BodyInit> init) {
        const std::size_t n = init.size();
        bodies.resize(n);
        axis_x.resize(n);
        axis_y.resize(n);
        for (std::size_t b = 0; b < n; ++b) {
            const BodyInit& s = init[b];
            const BodyGeometry& g = geometry[kind_index(s.kind)];
            bodies.x[b] = s.x;
            bodies.y[b] = s.y;
            bodies.theta[b] = s.theta;
            bodies.vx[b] = s.vx;
            bodies.vy[b] = s.vy;
            bodies.omega[b] = s.omega;
            // scale 1 multiplies by 1: the bits of an unscaled body are its kind's
            const double sc = s.scale, mass = g.mass * (sc * sc), inertia = g.inertia * ((sc * sc) * (sc * sc));
            bodies.mass[b] = mass;
            bodies.inv_mass[b] = 1.0 / mass;
            bodies.inertia[b] = inertia;
            bodies.inv_inertia[b] = 1.0 / inertia;
            bodies.radius[b] = base_radius(g) * sc;
            bodies.kind[b] = static_cast<std::int8_t>(s.kind);
            bodies.id[b] = static_cast<std::int64_t>(b);
        }
        sync_axes();
        layout_circles();
        set_kind_sizes();
    }

    /// Circle arrays from the body arrays' kinds (after adding or permuting bodies).
    void layout_circles() {
        Bodies& B = bodies;
        const std::size_t n = B.size();
        std::size_t nc = 0;
        for (std::size_t b = 0; b < n; ++b) {
            B.first_circle[b] = static_cast<index_t>(nc);
            const int k = geometry[static_cast<std::size_t>(B.kind[b])].n_circles;
            B.n_circles[b] = static_cast<std::int8_t>(k);
            nc += static_cast<std::size_t>(k);
        }
        if constexpr (one_circle) {
            circle_keys.resize(n);
            for (std::size_t b = 0; b < n; ++b) circle_keys[b] = circle_key(B.id[b], 0, key_stride);
        } else {
            circles.resize(nc);
            circle_keys.resize(nc);
            for (std::size_t b = 0; b < n; ++b) {
                const BodyGeometry& g = geometry[static_cast<std::size_t>(B.kind[b])];
                for (int k = 0; k < g.n_circles; ++k) {
                    const auto c = static_cast<std::size_t>(B.first_circle[b] + k);
                    const auto kk = static_cast<std::size_t>(k);
                    circles.off_x[c] = g.offset_x[kk];
                    circles.off_y[c] = g.offset_y[kk];
                    circles.radius[c] = g.radius[kk];
                    circles.mass[c] = B.mass[b];
                    circles.body[c] = static_cast<index_t>(b);
                    circles.key[c] = circle_key(B.id[b], k, key_stride);
                    circle_keys[c] = circles.key[c];
                }
            }
            update_circles();
        }
    }

    /// The sizes that set the grid (largest circle and body) and the time-step
    /// check count only the kinds present (all accepted kinds in an empty
    /// scene): a Mixture holding only discs then sorts and lists exactly as
    /// shape::Disc does, bit for bit. Called after the bodies are set or loaded;
    /// reinsertion keeps the kinds.
    void set_kind_sizes() {
        KindSizes& z = sizes;
        const std::size_t n = bodies.size();
        for (int k = 0; k < max_kinds; ++k) z.present[static_cast<std::size_t>(k)] = n == 0;
        for (std::size_t b = 0; b < n; ++b) z.present[static_cast<std::size_t>(bodies.kind[b])] = true;
        // the range of body scales per kind (polydisperse discs; 1 and 1 otherwise)
        // and whether every body has exactly its kind's size and mass
        z.scaled = false;
        for (int k = 0; k < max_kinds; ++k)
            z.scale_min[static_cast<std::size_t>(k)] = z.scale_max[static_cast<std::size_t>(k)] = 1.0;
        std::array<bool, max_kinds> seen{};
        for (std::size_t b = 0; b < n; ++b) {
            const auto k = static_cast<std::size_t>(bodies.kind[b]);
            const BodyGeometry& g = geometry[k];
            const double base = base_radius(g);
            z.scaled = z.scaled || bodies.radius[b] != base || bodies.mass[b] != g.mass;
            const double sc = bodies.radius[b] / base;
            z.scale_min[k] = seen[k] ? std::min(z.scale_min[k], sc) : sc;
            z.scale_max[k] = seen[k] ? std::max(z.scale_max[k], sc) : sc;
            seen[k] = true;
        }
        z.max_circle_radius = z.max_bounding_radius = 0;
        z.max_circles_present = 1;
        for (int k = 0; k < max_kinds; ++k) {
            auto& p = z.present[static_cast<std::size_t>(k)];
            p = p && accepted[static_cast<std::size_t>(k)];
            if (!p) continue;
            const BodyGeometry& g = geometry[static_cast<std::size_t>(k)];
            const double smax = z.scale_max[static_cast<std::size_t>(k)];
            z.max_circles_present = std::max(z.max_circles_present, g.n_circles);
            for (int c = 0; c < g.n_circles; ++c)
                z.max_circle_radius = std::max(z.max_circle_radius, g.radius[static_cast<std::size_t>(c)] * smax);
            z.max_bounding_radius = std::max(z.max_bounding_radius, g.bounding_radius * smax);
        }
        // one circle radius and one body mass over all kinds present: the
        // uniform pair kernel (same formulas, so the same bits as per pair)
        z.uniform = !z.scaled;  // bodies of their own sizes: R_eff and m_eff per pair
        double r = -1, m = -1;
        for (int k = 0; k < max_kinds; ++k) {
            if (!z.present[static_cast<std::size_t>(k)]) continue;
            const BodyGeometry& g = geometry[static_cast<std::size_t>(k)];
            for (int c = 0; c < g.n_circles; ++c) {
                const double rc = g.radius[static_cast<std::size_t>(c)];
                z.uniform = z.uniform && (r < 0 || rc == r);
                r = rc;
            }
            z.uniform = z.uniform && (m < 0 || g.mass == m);
            m = g.mass;
        }
        z.uniform_r = r;
        z.uniform_r_eff = r * r / (r + r);
        z.uniform_m_eff = m * m / (m + m);
    }

    /// Body axes (cos theta, sin theta) recomputed from theta (setup, rebuilds).
    void sync_axes() {
        for (std::size_t b = 0; b < bodies.size(); ++b) {
            axis_x[b] = std::cos(bodies.theta[b]);
            axis_y[b] = std::sin(bodies.theta[b]);
        }
    }

    /// Circles [lo, hi) placed from their bodies (multi-circle shapes).
    void place_circles(std::size_t lo, std::size_t hi) {
        const Bodies& B = bodies;
        Circles& C = circles;
        detail::place_circles(hi - lo, C.body.data() + lo, C.off_x.data() + lo, C.off_y.data() + lo, axis_x.data(),
                              axis_y.data(), B.x.data(), B.y.data(), B.vx.data(), B.vy.data(), B.omega.data(),
                              C.x.data() + lo, C.y.data() + lo, C.vx.data() + lo, C.vy.data() + lo,
                              C.omega.data() + lo);
    }

    /// Every circle placed from its body, on the threads (multi-circle shapes).
    void update_circles() {
        if constexpr (!one_circle)
            detail::parallel_ranges(circles.size(), [&](std::size_t lo, std::size_t hi) { place_circles(lo, hi); });
    }

    /// The bodies re-ordered along a cell grid of cell size `cell` (row-major),
    /// so that bodies that touch are near each other in memory; the circles
    /// laid out again. `grid` is scratch (the neighbour lists' grid, built
    /// again over the circles right after).
    void spatial_sort(neighbor::CellGrid& grid, double cell) {
        Bodies& B = bodies;
        const std::size_t n = B.size();
        grid.build(B.x.data(), B.y.data(), n, cell);
        const std::vector<index_t>& perm = grid.order;  // new position -> old index
        bool identity = true;
        for (std::size_t k = 0; k < n && identity; ++k) identity = perm[k] == static_cast<index_t>(k);
        if (identity) return;
        auto permute = [&](auto& v) {
            using V = std::decay_t<decltype(v)>;
            V permuted(v.size());
            for (std::size_t k = 0; k < n; ++k) permuted[k] = v[static_cast<std::size_t>(perm[k])];
            v.swap(permuted);
        };
        for (auto* col : B.doubles()) permute(*col);
        permute(B.kind);
        permute(B.id);
        permute(axis_x);
        permute(axis_y);
        layout_circles();
    }

    /// Bodies [lo, hi): force = sum of its circles' forces; torque = sum of the
    /// circles' own torques plus (c - X) x F of each circle (multi-circle shapes).
    void reduce_to_bodies(std::size_t lo, std::size_t hi) {
        if constexpr (!one_circle) {
            Bodies& B = bodies;
            const Circles& C = circles;
            if (sizes.max_circles_present <= 2)  // the study's shapes: the branch-free kernel
                detail::reduce_to_bodies(hi - lo, B.first_circle.data() + lo, B.n_circles.data() + lo, B.x.data() + lo,
                                         B.y.data() + lo, C.x.data(), C.y.data(), C.fx.data(), C.fy.data(),
                                         C.torque.data(), B.fx.data() + lo, B.fy.data() + lo, B.torque.data() + lo);
            else
                detail::reduce_to_bodies_any(hi - lo, B.first_circle.data() + lo, B.n_circles.data() + lo,
                                             B.x.data() + lo, B.y.data() + lo, C.x.data(), C.y.data(), C.fx.data(),
                                             C.fy.data(), C.torque.data(), B.fx.data() + lo, B.fy.data() + lo,
                                             B.torque.data() + lo);
        }
    }
};

}  // namespace grainflow
