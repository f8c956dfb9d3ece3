#pragma once
// Scenes shared by the stability tests (tests/stability/).
#include <array>
#include <cmath>
#include <memory>
#include <string>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/shape/shape.hpp>
#include <grainflow/simulation.hpp>

namespace stab {
namespace gf = grainflow;

using DiscBox = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;

/// N discs (d = sqrt 2) filled at random into [-hw, hw] x [0.5, top], in a box of height 60.
inline std::vector<gf::BodyInit> disc_fill(std::size_t n, double hw, double top, std::uint64_t seed = 1) {
    gf::fill::FillDef fd;
    fd.region = {-hw, hw, 0.5, top};
    fd.count = n;
    fd.seed = seed;
    return gf::fill::place(gf::shape::Disc{}, fd);
}

/// A HertzHistory whose force turns NaN in one chosen call of a touching contact (the law is copied
/// into the simulation: the countdown is shared). Everything else is Hertz's.
struct PoisonedHertz {
    static constexpr std::string_view name = "poisoned_hertz";
    static constexpr int history_size = 2;
    struct Shared {
        long calls_left = -1;  ///< < 0: off; 0: this call returns NaN
        bool fired = false;
    };
    gf::contact::HertzHistory inner{};
    std::shared_ptr<Shared> shared = std::make_shared<Shared>();

    void validate() const { inner.validate(); }
    gf::contact::Force force(const gf::contact::Kinematics& k, double dt, std::array<double, 2>& xi) const {
        gf::contact::Force f = inner.force(k, dt, xi);
        // the kernel calls the law for every listed candidate (overlap 0 when
        // apart) and masks those that do not touch: count touching calls only
        if (!(k.overlap > 0)) return f;
        if (shared->calls_left == 0) {
            f.fn = std::numeric_limits<double>::quiet_NaN();
            shared->fired = true;
        }
        if (shared->calls_left >= 0) --shared->calls_left;
        return f;
    }
    double normal_energy(double d, double r) const { return inner.normal_energy(d, r); }
    double contact_time(double m, double r, double v) const { return inner.contact_time(m, r, v); }
};

/// Hertz with its normal damping reversed: each collision gives energy back
/// (a damping of -2 gamma_n: restitution above 1), energy from nowhere.
struct PumpingHertz {
    static constexpr std::string_view name = "pumping_hertz";
    static constexpr int history_size = 2;
    gf::contact::HertzHistory inner{};
    void validate() const { inner.validate(); }
    gf::contact::Force force(const gf::contact::Kinematics& k, double dt, std::array<double, 2>& xi) const {
        gf::contact::Force f = inner.force(k, dt, xi);
        // the law's damping term is -h m_eff gamma_n vn; cancel it and add it twice reversed
        f.fn += 3 * std::sqrt(k.r_eff * k.overlap) * k.m_eff * inner.params.gamma_n * k.vn;
        return f;
    }
    double normal_energy(double d, double r) const { return inner.normal_energy(d, r); }
    double contact_time(double m, double r, double v) const { return inner.contact_time(m, r, v); }
};

/// Whether every body's position and velocity is finite.
template <class Sim>
bool finite_state(const Sim& sim) {
    const auto& B = sim.bodies();
    for (std::size_t b = 0; b < B.size(); ++b)
        if (!std::isfinite(B.x[b]) || !std::isfinite(B.y[b]) || !std::isfinite(B.vx[b]) || !std::isfinite(B.vy[b]) ||
            !std::isfinite(B.omega[b]))
            return false;
    return true;
}

/// Largest overlap of the listed contacts, pairs and walls, as a fraction of
/// the smaller radius, from the circles (written out, not the guard's code).
template <class Sim>
double max_relative_overlap(const Sim& sim) {
    const gf::CircleView c = sim.circles();
    double m = 0;
    const auto& P = sim.pair_list();
    for (std::size_t k = 0; k < P.size(); ++k) {
        const auto i = static_cast<std::size_t>(P.a[k]), j = static_cast<std::size_t>(P.b[k]);
        const double d = c.radius[i] + c.radius[j] - std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]);
        m = std::max(m, d / std::min(c.radius[i], c.radius[j]));
    }
    const auto& W = sim.wall_list();
    const auto& segs = sim.boundary().segments();
    for (std::size_t k = 0; k < W.size(); ++k) {
        const auto i = static_cast<std::size_t>(W.a[k]);
        const double d = c.radius[i] - std::sqrt(gf::geometry::distance2(segs[static_cast<std::size_t>(W.b[k])], c.x[i], c.y[i]));
        m = std::max(m, d / c.radius[i]);
    }
    return m;
}

/// Total energy at a step boundary: kinetic + gravitational + normal elastic (the law's).
template <class Sim>
double total_energy(const Sim& sim) {
    return sim.kinetic_energy() + sim.potential_energy() + sim.elastic_energy();
}

}  // namespace stab
