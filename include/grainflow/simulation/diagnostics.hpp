#pragma once
// Diagnostics of a state: energies, contact counts and the deepest overlaps,
// each a reduction over the bodies or over one contact-geometry iterator
// (geometry::for_each_pair_gap / for_each_wall_gap, include/grainflow/geometry/contact_gap.hpp),
// so that R_a + R_b - |r| is worked out in one place. Simulation's accessors
// (kinetic_energy, elastic_energy, contact_counts), its initial-overlap check
// (include/grainflow/simulation/scene_checks.hpp) and the run's guard
// (include/grainflow/detail/guard_checks.hpp) call these. None runs in the step's hot loops.
#include <array>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "../geometry/contact_gap.hpp"
#include "../geometry/segment.hpp"
#include "../state.hpp"

namespace grainflow::diagnostics {

/// Kinetic energy of body b, translation and rotation.
inline double body_kinetic_energy(const Bodies& B, std::size_t b) {
    return 0.5 * B.mass[b] * (B.vx[b] * B.vx[b] + B.vy[b] * B.vy[b]) + 0.5 * B.inertia[b] * B.omega[b] * B.omega[b];
}
/// Kinetic + gravitational energy of body b (gravity g along -y, zero at y = 0).
inline double body_energy(const Bodies& B, std::size_t b, double g) {
    return body_kinetic_energy(B, b) + B.mass[b] * g * B.y[b];
}
inline double kinetic_energy(const Bodies& B) {
    double e = 0;
    for (std::size_t b = 0; b < B.size(); ++b) e += body_kinetic_energy(B, b);
    return e;
}
inline double potential_energy(const Bodies& B, double g) {
    double e = 0;
    for (std::size_t b = 0; b < B.size(); ++b) e += B.mass[b] * g * B.y[b];
    return e;
}

/// R_eff of two circles of radii ra and rb (the per-pair constant's formula).
inline double effective_radius(double ra, double rb) { return ra * rb / (ra + rb); }

/// Elastic energy of the normal springs of the listed contacts that touch
/// (laws that provide normal_energy); the tangential spring is not included.
template <class Law, class List>
double elastic_energy(const Law& law, const CircleView& c, const List& pairs, const List& walls,
                      const std::vector<geometry::Segment>& segments) {
    double e = 0;
    geometry::for_each_pair_gap(c, pairs, [&](std::size_t, std::size_t i, std::size_t j, const geometry::PairGap& g) {
        const double d = g.overlap_hypot();
        if (d > 0) e += law.normal_energy(d, effective_radius(c.radius[i], c.radius[j]));
    });
    geometry::for_each_wall_gap(c, walls, segments, [&](std::size_t, std::size_t i, const geometry::WallGap& g) {
        const double d = g.overlap();
        if (d > 0) e += law.normal_energy(d, c.radius[i]);
    });
    return e;
}

/// Number of touching circle pairs and circle-wall contacts of the lists.
template <class List>
std::pair<std::size_t, std::size_t> contact_counts(const CircleView& c, const List& pairs, const List& walls,
                                                   const std::vector<geometry::Segment>& segments) {
    std::size_t np = 0, nw = 0;
    geometry::for_each_pair_gap(c, pairs, [&](std::size_t, std::size_t, std::size_t, const geometry::PairGap& g) {
        if (g.touching()) ++np;
    });
    geometry::for_each_wall_gap(c, walls, segments, [&](std::size_t, std::size_t, const geometry::WallGap& g) {
        if (g.touching()) ++nw;
    });
    return {np, nw};
}

/// Largest overlap of the listed circle pairs, as a fraction of the smaller
/// radius (0 when none touch), and which pair (`worst`; the list's size when
/// none). NaN positions give NaN distances, which compare false and are left
/// to the guard's finite-state check.
template <class List>
double max_pair_overlap(const CircleView& c, const List& pairs, std::size_t& worst) {
    double m = 0;
    worst = pairs.size();
    geometry::for_each_pair_gap(c, pairs, [&](std::size_t k, std::size_t i, std::size_t j, const geometry::PairGap& g) {
        if (!g.touching()) return;  // most candidates do not touch
        const double rel = g.overlap() / std::fmin(c.radius[i], c.radius[j]);
        if (rel > m) {
            m = rel;
            worst = k;
        }
    });
    return m;
}

/// Largest overlap of the listed circle-wall contacts, as a fraction of the circle's radius.
template <class List>
double max_wall_overlap(const CircleView& c, const List& walls, const std::vector<geometry::Segment>& segments,
                        std::size_t& worst) {
    double m = 0;
    worst = walls.size();
    geometry::for_each_wall_gap(c, walls, segments, [&](std::size_t k, std::size_t i, const geometry::WallGap& g) {
        if (!g.touching()) return;
        const double rel = g.overlap() / c.radius[i];
        if (rel > m) {
            m = rel;
            worst = k;
        }
    });
    return m;
}

/// The elastic energy in play (normal, and tangential for laws that give it,
/// tangential_energy) and the deepest touching pair's overlap, R_eff and m_eff
/// (the guard's energy check and its hint).
struct ElasticInPlay {
    double energy = 0;
    double deepest = 0, deepest_r_eff = 0, deepest_m_eff = 0;
};

template <class Law, class List>
ElasticInPlay elastic_in_play(const Law& law, const CircleView& c, const List& pairs, const List& walls,
                              const std::vector<geometry::Segment>& segments) {
    constexpr std::size_t H = std::tuple_size_v<decltype(List::history)>;
    auto tangential = [&](const List& list, std::size_t k, double d, double r) {
        if constexpr (requires(const Law l, const std::array<double, H>& xi) { l.tangential_energy(1.0, 1.0, xi); }) {
            std::array<double, H> xi{};
            for (std::size_t q = 0; q < H; ++q) xi[q] = list.history[q][k];
            return law.tangential_energy(d, r, xi);
        } else {
            return 0.0;
        }
    };
    ElasticInPlay e;
    geometry::for_each_pair_gap(c, pairs, [&](std::size_t k, std::size_t i, std::size_t j, const geometry::PairGap& g) {
        const double d = g.overlap_hypot();
        if (!(d > 0)) return;
        const double r = effective_radius(c.radius[i], c.radius[j]);
        e.energy += law.normal_energy(d, r) + tangential(pairs, k, d, r);
        if (d > e.deepest) {
            e.deepest = d;
            e.deepest_r_eff = r;
            e.deepest_m_eff = c.mass[i] * c.mass[j] / (c.mass[i] + c.mass[j]);
        }
    });
    geometry::for_each_wall_gap(c, walls, segments, [&](std::size_t k, std::size_t i, const geometry::WallGap& g) {
        const double d = g.overlap();
        if (!(d > 0)) return;
        e.energy += law.normal_energy(d, c.radius[i]) + tangential(walls, k, d, c.radius[i]);
    });
    return e;
}

}  // namespace grainflow::diagnostics
