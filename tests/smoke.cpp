// The umbrella header compiles, every composition of the shipped policies runs,
// and the policy concepts reject types that lack what they need.
#define BOOST_TEST_MODULE smoke
#include <cmath>
#include <limits>
#include <type_traits>

#include <grainflow/grainflow.hpp>

#include "support.hpp"

namespace gf = grainflow;

namespace {
struct NotAShape {};
struct NotALaw {
    static constexpr int history_size = 0;
};
struct NotABoundary {
    static constexpr bool has_exits = false;
};
static_assert(!gf::shape::ShapePolicy<NotAShape>);
static_assert(!gf::contact::ContactLaw<NotALaw>);
static_assert(!gf::boundary::BoundaryPolicy<NotABoundary>);
static_assert(gf::shape::ShapePolicy<gf::shape::Disc> && gf::shape::ShapePolicy<gf::shape::Dumbbell> &&
              gf::shape::ShapePolicy<gf::shape::Mixture>);

/// A frictionless, history-free law: proves the concept is not tied to one law
/// and that history_size = 0 gives a list without history columns.
struct LinearSpring {
    static constexpr std::string_view name = "linear_spring";
    static constexpr int history_size = 0;
    double k = 2e6;
    void validate() const { gf::require_positive("linear_spring k", k); }
    gf::contact::Force force(const gf::contact::Kinematics& kin, double, std::array<double, 0>&) const {
        return {k * kin.overlap, 0, 0};
    }
    double contact_time(double m_eff, double, double) const { return std::numbers::pi * std::sqrt(m_eff / k); }
};
static_assert(gf::contact::ContactLaw<LinearSpring>);

/// Restitution of a head-on collision under a normal force law f(delta, delta')
/// per unit m_eff: RK4 with step 1e-7 in the test, the contact's end found by
/// linear interpolation (the same reference as tests/contact, for any law).
template <class Accel>
double reference_restitution(double v, Accel acc) {
    const double h = 1e-7;
    double d = 0, dd = v;
    for (bool started = false;; started = true) {
        auto a = [&](double x, double xd) { return x <= 0 ? 0.0 : acc(x, xd); };
        const double k1d = dd, k1v = a(d, dd);
        const double k2d = dd + 0.5 * h * k1v, k2v = a(d + 0.5 * h * k1d, dd + 0.5 * h * k1v);
        const double k3d = dd + 0.5 * h * k2v, k3v = a(d + 0.5 * h * k2d, dd + 0.5 * h * k2v);
        const double k4d = dd + h * k3v, k4v = a(d + h * k3d, dd + h * k3v);
        const double nd = d + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
        const double ndd = dd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
        if (nd <= 0 && started) return -(dd + (ndd - dd) * d / (d - nd)) / v;
        d = nd;
        dd = ndd;
    }
}

/// The normal law of each composition, written out (docs/physics.md, "Contact law"),
/// as delta'' = -F_n(delta, delta') / m_eff for a head-on contact.
template <class Law>
double expected_restitution(double v, double m_eff, double r_eff) {
    constexpr double K = 2.0e6, gamma = 1000.0;
    if constexpr (std::is_same_v<Law, gf::contact::HertzHistory>)
        return reference_restitution(
            v, [&](double d, double dd) { return -std::sqrt(r_eff * d) * (K * d + m_eff * gamma * dd) / m_eff; });
    else if constexpr (std::is_same_v<Law, gf::contact::HookeHistory>) {
        // a damped linear oscillator, not clamped: delta = (v/w) exp(-gamma t/2) sin(w t)
        // returns to 0 at t_c = pi / w, w = sqrt(K/m_eff - gamma^2/4): e = exp(-gamma t_c / 2)
        (void)v;
        return std::exp(-gamma * std::numbers::pi / (2 * std::sqrt(K / m_eff - gamma * gamma / 4)));
    }
    else
        return reference_restitution(v, [&](double d, double) { return -K * d / m_eff; });  // LinearSpring
}

// Two bodies collide head-on (relative speed 2, unequal speeds so that the
// momentum is not zero by symmetry) while falling side by side: the
// collision is one-dimensional (equal fall, no spin, no tangential slip), so
// the restitution is the normal law's alone. Against an RK4 integration of
// each law written out here (Hooke: the damped oscillator's closed form).
// Measured at dt = 1e-5: Hertz within 7.5e-6, LinearSpring 8.2e-6, Hooke 4.4e-3.
// Bounds: Hertz and LinearSpring 5e-5, twice (dt/t_c)^2 = 2.6e-5 for the
// shortest of their contacts (LinearSpring, t_c = 2e-3; the error is second
// order but depends on where inside a step the contact starts: at dt = 2e-5
// it is 7.2e-5, not 4 x 8.2e-6). Hooke gamma_n dt = 1e-2: its damping force
// jumps from 0 to m_eff gamma_n v at the first touch and back at the last,
// somewhere inside a step, an impulse error of up to m_eff gamma_n v dt, first
// order (measured 2.1e-3 and 2.2e-2 at dt = 2e-5 for disc and dumbbell: the
// phase). Bug it catches: a composition that runs the
// wrong law or the wrong parameters (Hooke for Hertz: e 0.35 for 0.80; a
// default-constructed law in place of the given one), circle radii or body
// masses of the wrong kind in R_eff and m_eff (a dumbbell's collision through
// its 0.5 circles has e 0.83, a disc's 0.80), a pair force on one side only
// (momentum).
template <class Shape, class Law, class Boundary>
void run_one(Boundary boundary, gf::BodyKind kind, Law law = {}) {
    std::vector<gf::BodyInit> b(2);
    b[0].kind = b[1].kind = kind;
    b[0].x = -1.1;
    b[1].x = 1.1;
    b[0].y = b[1].y = 3;
    b[0].vx = 1.5;
    b[1].vx = -0.5;
    gf::SimulationDef def;
    def.dt = 1e-5;
    gf::Simulation<Shape, Law, Boundary> sim(def, {}, law, boundary, b);
    sim.run(50000);  // they collide and part; they fall 0.125, far from the base
    const auto& B = sim.bodies();
    const std::size_t i0 = sim.index_of(0), i1 = sim.index_of(1);
    const double m = B.mass[i0];
    // momentum along x: M (1.5 - 0.5), to the round-off of two sums (1e-15)
    BOOST_TEST(std::fabs(B.vx[i0] * B.mass[i0] + B.vx[i1] * B.mass[i1] - m) < 1e-14 * m);
    // the law's restitution, with R_eff and m_eff of the two touching circles
    const gf::CircleView c = sim.circles();
    const double r = c.radius[static_cast<std::size_t>(B.first_circle[i0])];
    const double e = (B.vx[i1] - B.vx[i0]) / 2;
    const double e_ref = expected_restitution<Law>(2.0, m / 2, r / 2);
    BOOST_TEST_MESSAGE(Law::name << ", " << gf::to_string(kind) << ": e = " << e << " (reference " << e_ref
                                 << ", rel. error " << gtest::rel(e, e_ref) << ")");
    const double tol = std::is_same_v<Law, gf::contact::HookeHistory> ? 1000.0 * def.dt : 5e-5;
    BOOST_TEST(gtest::rel(e, e_ref) < tol);
    BOOST_TEST(B.vy[i0] == B.vy[i1]);  // a horizontal collision: the fall is untouched
}
}  // namespace

BOOST_AUTO_TEST_CASE(every_composition_runs) {
    gtest::QuietWarnings quiet;
    const gf::boundary::Box box({-10, 10, 0, 20});
    gf::boundary::LateralOrifice::Def lat;
    lat.half_width = 10;
    lat.wall_height = 20;
    lat.width = 5;
    gf::boundary::BaseOrifices::Def base;
    base.half_width = 10;
    base.wall_height = 20;
    base.orifices = {{-8, -6}};
    run_one<gf::shape::Disc, gf::contact::HertzHistory>(box, gf::BodyKind::disc);
    run_one<gf::shape::Disc, gf::contact::HookeHistory>(gf::boundary::LateralOrifice(lat), gf::BodyKind::disc);
    run_one<gf::shape::Dumbbell, gf::contact::HertzHistory>(gf::boundary::BaseOrifices(base), gf::BodyKind::dumbbell);
    run_one<gf::shape::Mixture, gf::contact::HookeHistory>(box, gf::BodyKind::dumbbell);
    run_one<gf::shape::Mixture, LinearSpring>(box, gf::BodyKind::disc);
    // a hopper whose inclined walls (45 degrees, from x = +-3 at the orifice)
    // are at x = +-6 at the bodies' height 3: they collide in free space
    run_one<gf::shape::Mixture, gf::contact::HertzHistory>(
        gf::boundary::Hopper({.half_width = 10, .wall_height = 20, .width = 6, .half_angle = 45}),
        gf::BodyKind::dumbbell);
}

// The README's example, compiled (not run: it is a 15000-body job) so that the
// documented API cannot drift from the real one.
[[maybe_unused]] static double readme_example() {
    using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::LateralOrifice,
                               gf::observe::FlowRate>;
    gf::shape::Mixture shape;
    gf::fill::FillDef fill{.region = {-50, 50, 0, 700}, .count = 15000, .dumbbell_fraction = 0.5, .seed = 1};
    gf::boundary::LateralOrifice::Def silo{.half_width = 50, .wall_height = 710, .width = 25, .bottom = 3.5};
    Sim sim(gf::SimulationDef{}, shape, gf::contact::HertzHistory{}, gf::boundary::LateralOrifice(silo),
            gf::fill::place(shape, fill), gf::observe::FlowRate{});
    sim.run_until_settled(1e-4, 400.0);
    sim.save("bed.ckpt");
    sim.open_orifices();
    sim.run(200000);
    auto q = sim.observer<gf::observe::FlowRate>().total(sim.time());
    return q.rate;
}

// tests/support.hpp's keep_worst, which the tests' error bounds rely on: a
// NaN error must reach `worst` and stay there (std::max(worst, NaN) is worst,
// which would let a NaN pass `worst < tol`). Exact comparisons: the larger of
// two numbers is one of them, bit for bit.
BOOST_AUTO_TEST_CASE(keep_worst_keeps_a_nan) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    double worst = 0.5;
    gtest::keep_worst(worst, 0.25);
    BOOST_TEST(worst == 0.5);
    gtest::keep_worst(worst, 2.0);
    BOOST_TEST(worst == 2.0);
    gtest::keep_worst(worst, nan);
    BOOST_TEST(std::isnan(worst));
    gtest::keep_worst(worst, 3.0);  // a later, larger error does not clear it
    BOOST_TEST(std::isnan(worst));
    double first_nan = nan;  // a NaN already there (std::max(NaN, e) is NaN, but say so)
    gtest::keep_worst(first_nan, 1.0);
    BOOST_TEST(std::isnan(first_nan));
}
