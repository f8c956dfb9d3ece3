// contact::HertzHistory and HookeHistory against independent integrations of
// the same contact model written here (RK4 and a fine explicit scheme), the
// Hertz static balance, the Coulomb bound and energy conservation.
#define BOOST_TEST_MODULE contact
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using gf::BodyKind;
using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
using HookeSim = gf::Simulation<gf::shape::Disc, gf::contact::HookeHistory, gf::boundary::Box>;

namespace {

constexpr double K_n = 2.0e6, gamma_n = 1000.0;
const double disc_mass = std::numbers::pi / 2, disc_radius = std::numbers::sqrt2 / 2;

/// Reference: head-on Hertz contact of relative coordinate delta,
/// m_eff delta'' = -sqrt(R_eff delta) (K_n delta + m_eff gamma_n delta'),
/// RK4 with step h, the end found by linear interpolation of the last step.
struct HeadOn {
    double duration, restitution;
};
HeadOn reference_head_on(double v, double m_eff, double r_eff, double h) {
    auto acc = [&](double d, double dd) {
        if (d <= 0) return 0.0;
        return -std::sqrt(r_eff * d) * (K_n * d + m_eff * gamma_n * dd) / m_eff;
    };
    double d = 0, dd = v, t = 0;
    for (;;) {
        const double k1d = dd, k1v = acc(d, dd);
        const double k2d = dd + 0.5 * h * k1v, k2v = acc(d + 0.5 * h * k1d, dd + 0.5 * h * k1v);
        const double k3d = dd + 0.5 * h * k2v, k3v = acc(d + 0.5 * h * k2d, dd + 0.5 * h * k2v);
        const double k4d = dd + h * k3v, k4v = acc(d + h * k3d, dd + h * k3v);
        const double nd = d + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
        const double ndd = dd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
        if (nd <= 0 && t > 0) return {t + d / (d - nd) * h, -ndd / v};
        d = nd;
        dd = ndd;
        t += h;
    }
}

gf::SimulationDef free_space(double dt) {
    gf::SimulationDef def;
    def.dt = dt;
    def.gravity = 0;
    def.impact_speed = 3;
    return def;
}

}  // namespace

namespace {
/// One head-on collision of two discs in free space at relative speed v and
/// step dt; `phase` in [0, 1) places the first touch at that fraction of a
/// step, so that a scan over phases finds the worst case of a step size.
/// Returns the contact time (start and end by linear interpolation of the
/// overlap between steps) and the restitution coefficient.
HeadOn library_head_on(double v, double dt, double phase) {
    const double gap = 0.5 * v * dt * (10 + phase);  // each disc closes 0.5 v dt per step: touch in step 10 + phase
    std::vector<BodyInit> b(2);
    b[0].x = -disc_radius - gap;
    b[0].vx = 0.5 * v;
    b[1].x = disc_radius + gap;
    b[1].vx = -0.5 * v;
    b[0].y = b[1].y = 5;
    DiscSim sim(free_space(dt), {}, {}, gf::boundary::Box({-10, 10, 0, 10}), b);
    auto overlap = [&] {
        const auto& B = sim.bodies();
        return 2 * disc_radius - std::hypot(B.x[0] - B.x[1], B.y[0] - B.y[1]);
    };
    double t_in = -1, t_out = -1, prev = overlap();
    for (int s = 0; s < 100000 && t_out < 0; ++s) {
        sim.step();
        const double now = overlap();
        const double t = sim.time();
        if (prev <= 0 && now > 0) t_in = t - dt * now / (now - prev);
        if (prev > 0 && now <= 0) t_out = t - dt * now / (now - prev);
        prev = now;
    }
    BOOST_REQUIRE(t_in >= 0 && t_out > t_in);
    sim.run(10);  // the bodies are apart: velocities are final
    const auto& B = sim.bodies();
    // momentum is conserved exactly: equal and opposite pair forces on equal
    // masses give equal and opposite velocity changes, bit for bit (measured: 0).
    // Catches a pair force applied to one side only or with a different factor.
    BOOST_TEST(B.vx[0] + B.vx[1] == 0.0);
    return {t_out - t_in, (B.vx[1] - B.vx[0]) / v};
}

/// Worst errors of the library's head-on collision against the reference over
/// 16 phases of the first touch inside a step.
struct HeadOnErrors {
    double tc_min = 1e300, tc_max = -1e300;  ///< (t_c - t_c ref) / dt
    double e_rel = 0;                        ///< max |e - e ref| / e ref
};
HeadOnErrors scan_head_on(double v, double dt, const HeadOn& ref) {
    HeadOnErrors err;
    for (int k = 0; k < 16; ++k) {
        const HeadOn lib = library_head_on(v, dt, k / 16.0);
        const double dtc = (lib.duration - ref.duration) / dt;
        err.tc_min = std::min(err.tc_min, dtc);
        err.tc_max = std::max(err.tc_max, dtc);
        err.e_rel = std::max(err.e_rel, gtest::rel(lib.restitution, ref.restitution));
    }
    return err;
}
}  // namespace

// Head-on disc-disc collision (damped Hertz, the study's k_n and gamma_n)
// against the RK4 reference (step 1e-8: halving it changes t_c and e by < 1e-10),
// at four impact speeds, each over 16 phases of the first touch inside a step,
// at two step sizes: t_c/4000 (the integrator's accuracy) and the production
// dt = 1e-4 (89 to 274 steps per contact: what the study's runs really get).
//
// What the errors are (measured, this build): the contact time is short by
// 0.03 dt (v = 0.01) to 0.099 dt (v = 3), the same fraction of dt at both step
// sizes: a first-order error from the contact starting and ending inside a
// step. The restitution error is phase-dependent and falls faster than dt:
// at most 2.8e-6 at t_c/4000 and 2.8e-4 at dt = 1e-4 (v = 3).
//
// Bug it catches: any change of the normal force (stiffness, R_eff or m_eff
// wrong, e.g. m_eff = M instead of M/2, the damping term's sign or its
// sqrt(R delta) factor) moves e by far more than 1e-3 and t_c by percents; a
// clamp at zero moves them less (e by 1.2e-4 relative at v = 0.01 to 2e-3 at
// v = 3, t_c by 2e-5 at most: tests/contact/limit_damping.cpp tests it), still
// 24 times the bound on e at t_c/4000 and more; an integrator of first order
// (a kick with the old force) moves e by ~dt/t_c ~ 1e-2 at dt = 1e-4.
BOOST_AUTO_TEST_CASE(head_on_disc_disc_matches_reference_integration) {
    gtest::QuietWarnings quiet;
    const double m_eff = disc_mass / 2, r_eff = disc_radius / 2;
    for (double v : {0.01, 0.1, 1.0, 3.0}) {
        const HeadOn ref = reference_head_on(v, m_eff, r_eff, 1e-8);
        for (const double dt : {ref.duration / 4000, 1e-4}) {
            const HeadOnErrors err = scan_head_on(v, dt, ref);
            BOOST_TEST_MESSAGE("v = " << v << ", dt = " << dt << " (t_c/dt = " << ref.duration / dt
                                      << "): t_c - ref in [" << err.tc_min << ", " << err.tc_max << "] dt (relative "
                                      << std::max(-err.tc_min, err.tc_max) * dt / ref.duration << "), |e - ref|/ref <= "
                                      << err.e_rel << " (ref t_c " << ref.duration << ", e " << ref.restitution << ")");
            // t_c: within 0.15 dt (measured at most 0.099 dt, a margin of 1.5 over
            // the worst speed and phase; the same bound holds at both step sizes
            // because the error is first order). At dt = 1e-4 this is 1.7e-3 of
            // t_c at v = 3 (measured 1.1e-3: the 1e-3 is not met there).
            BOOST_TEST(err.tc_min > -0.15);  // in units of dt
            BOOST_TEST(err.tc_max < 0.15);
            // e: measured at most 2.8e-6 (t_c/4000) and 2.8e-4 (dt = 1e-4) over the
            // speeds and phases; bounds 5e-6 and 5e-4 (a margin of 1.8).
            const bool production = dt == 1e-4;
            BOOST_TEST(err.e_rel < (production ? 5e-4 : 5e-6));
        }
    }
}

BOOST_AUTO_TEST_CASE(contact_time_estimate_matches_undamped_reference) {
    // t_c = 3.218 (m/(K sqrt R))^(2/5) v^(-1/5) is the *undamped* Hertz time:
    // compare with the RK4 reference at gamma_n = 0 through the law's formula.
    gf::contact::HertzHistory law;
    const double m_eff = disc_mass / 2, r_eff = disc_radius / 2, v = 1.0;
    // undamped RK4: integrate delta'' = -K sqrt(R) delta^1.5 / m
    double d = 0, dd = v, t = 0;
    const double h = 1e-8;
    auto acc = [&](double x) { return x <= 0 ? 0.0 : -K_n * std::sqrt(r_eff) * x * std::sqrt(x) / m_eff; };
    for (;;) {
        const double k1d = dd, k1v = acc(d);
        const double k2d = dd + 0.5 * h * k1v, k2v = acc(d + 0.5 * h * k1d);
        const double k3d = dd + 0.5 * h * k2v, k3v = acc(d + 0.5 * h * k2d);
        const double k4d = dd + h * k3v, k4v = acc(d + h * k3d);
        const double nd = d + h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d);
        dd += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
        if (nd <= 0 && t > 0) {
            t += d / (d - nd) * h;
            break;
        }
        d = nd;
        t += h;
    }
    // 1e-4: the constant 3.2181 is given to five digits
    BOOST_TEST(gtest::rel(law.contact_time(m_eff, r_eff, v), t) < 1e-4);
}

BOOST_AUTO_TEST_CASE(disc_resting_on_base_hertz_and_hooke_static_overlap) {
    gf::SimulationDef def;
    def.gravity = 1;
    const double delta_hertz = std::pow(disc_mass * 1.0 / (K_n * std::sqrt(disc_radius)), 2.0 / 3.0);
    const double delta_hooke = disc_mass * 1.0 / K_n;
    std::vector<BodyInit> b(1);
    b[0].y = disc_radius - 0.9 * delta_hertz;  // near the balance, at rest
    DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    sim.run(100000);  // 10 time units: the damping rate sqrt(R delta) gamma_n / 2 ~ 4 decays 1e-17
    const double delta = disc_radius - sim.bodies().y[0];
    BOOST_TEST_MESSAGE("Hertz static overlap " << delta << " (balance " << delta_hertz << ")");
    // 1e-6 relative: the bound; the residual oscillation has decayed far below it
    BOOST_TEST(gtest::rel(delta, delta_hertz) < 1e-6);

    b[0].y = disc_radius - 0.9 * delta_hooke;
    HookeSim hooke(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    hooke.run(20000);  // damping rate gamma_n / 2 = 500: fully decayed
    BOOST_TEST(gtest::rel(disc_radius - hooke.bodies().y[0], delta_hooke) < 1e-6);
}

namespace {
/// Reference for a disc hitting the base y = 0: the continuous model (spring
/// xi' = v_t, capped at Coulomb) integrated with a fine explicit scheme,
/// written independently of the library. Returns (vx, vy, omega) after rebound
/// and the fraction of the contact's steps at the Coulomb limit.
std::array<double, 4> reference_oblique(double vx0, double vy0, double w0, double h) {
    const double M = disc_mass, I = disc_mass * disc_radius * disc_radius / 2, R = disc_radius;
    const double Kt = 2.45e6, gt = 1000.0, mu = 0.5;
    double y = R, vy = vy0, vx = vx0, w = w0, xi = 0;
    bool touched = false;
    long steps = 0, capped = 0;
    for (;;) {
        const double d = R - y;
        double fn = 0, ft = 0;
        if (d > 0) {
            touched = true;
            ++steps;
            const double hz = std::sqrt(R * d);
            fn = hz * (K_n * d - M * gamma_n * vy);
            const double vt = vx + R * w;
            xi += vt * h;
            ft = -hz * (Kt * xi + M * gt * vt);
            if (std::fabs(ft) > mu * std::fabs(fn)) {
                ++capped;
                ft = std::copysign(mu * std::fabs(fn), ft);
                xi = (-ft / hz - M * gt * vt) / Kt;
            }
        } else if (touched) {
            return {vx, vy, w, static_cast<double>(capped) / static_cast<double>(steps)};
        } else {
            xi = 0;
        }
        // symplectic Euler
        vy += h * fn / M;
        vx += h * ft / M;
        w += h * R * ft / I;
        y += h * vy;
    }
}
}  // namespace

BOOST_AUTO_TEST_CASE(oblique_impact_on_wall_coulomb_bound_and_rebound) {
    gtest::QuietWarnings quiet;
    // sliding (vt >> vn), mixed and sticking-then-rolling impacts, with and without spin
    const std::array<std::array<double, 3>, 4> cases{
        {{1.0, -1.0, 0.0}, {0.2, -1.0, 0.0}, {0.05, -1.0, 0.0}, {0.3, -0.5, -2.0}}};
    double worst_diff = 0;
    for (const auto& c : cases) {
        const double dt = 2e-6;  // ~5000 steps per contact
        std::vector<BodyInit> b(1);
        b[0].y = disc_radius + 1e-4;
        b[0].vx = c[0];
        b[0].vy = c[1];
        b[0].omega = c[2];
        gf::SimulationDef def = free_space(dt);
        DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        // largest |F_t| / (mu |F_n|) over the contact's steps
        double worst = 0;
        bool touched = false;
        double contact_steps = 0, capped_steps = 0;
        for (int s = 0; s < 200000; ++s) {
            sim.step();
            const auto& B = sim.bodies();
            const double fn = B.fy[0], ft = B.fx[0];  // the base is the only contact
            if (fn != 0) {
                touched = true;
                const double ratio = std::fabs(ft) / (0.5 * std::fabs(fn));
                worst = std::max(worst, ratio);
                ++contact_steps;
                if (ratio >= 1 - 1e-12) ++capped_steps;
            }
            if (touched && B.y[0] > disc_radius + 1e-3) break;
        }
        BOOST_REQUIRE(touched);
        const auto ref = reference_oblique(c[0], c[1], c[2], dt / 50);
        const double capped = static_cast<double>(capped_steps) / contact_steps;
        // the Coulomb bound holds at every step, to the rounding of the
        // rescaling F_t *= mu |F_n| / |F_t| (a few ulp; 1e-12 leaves margin): a law
        // without the cap, or capping at a larger mu, fails it
        BOOST_TEST(worst <= 1 + 1e-12);
        // and the contact is at the limit for as long as in the reference
        // (measured: 48 %, 5.3 %, 1.1 % and 77 % of the contact for the four
        // impacts, equal to the reference's to 3.2e-4, i.e. 1.6 steps of t_c/5000):
        // a law that caps at a smaller mu, never slides, or slides too early
        // fails this. Bound 1e-3 (5 steps, a margin of 3: the limit is entered
        // and left a step or two apart in the two schemes, first order in dt)
        BOOST_TEST(std::fabs(capped - ref[3]) < 1e-3);
        const auto& B = sim.bodies();
        const double scale = std::hypot(c[0], c[1]);
        const double diff = std::max({std::fabs(B.vx[0] - ref[0]), std::fabs(B.vy[0] - ref[1]),
                                      std::fabs(B.omega[0] - ref[2]) * disc_radius}) /
                            scale;
        worst_diff = std::max(worst_diff, diff);
        BOOST_TEST_MESSAGE("impact (" << c[0] << ", " << c[1] << ", " << c[2] << "): vx " << B.vx[0] << " ref "
                                      << ref[0] << ", vy " << B.vy[0] << " ref " << ref[1] << ", w " << B.omega[0]
                                      << " ref " << ref[2] << "; largest difference " << diff
                                      << " of the impact speed; max |F_t|/(mu |F_n|) " << worst << ", at the cap "
                                      << capped << " of the contact (reference " << ref[3] << ")");
        // The history update is first order in dt (xi += v_t dt with the
        // half-step velocity), so library (dt = t_c/5000) and reference (dt/50)
        // differ by O(dt/t_c): measured at most 3.3e-5 of the impact speed (the
        // sliding case (1, -1, 0), in the spin). Bound 6e-5, a margin of 1.8. A
        // wrong tangential law (K_t, gamma_t, the rolling term R w with the
        // wrong sign, the torque arm) changes the rebound spin by percents.
        BOOST_TEST(diff < 6e-5);
    }
    BOOST_TEST_MESSAGE("oblique impacts: largest difference from the reference " << worst_diff << " of the impact speed");
}

namespace {
/// Hertz without damping, friction or tangential spring: a conservative law,
/// whose energy E = kinetic + gravitational + elastic (normal springs) is
/// conserved by the continuous dynamics.
gf::contact::HertzHistory elastic_law() {
    gf::contact::HertzHistory law;
    law.params.gamma_n = law.params.gamma_t = 0;
    law.params.mu = 0;
    law.params.k_t = 0;
    return law;
}

/// Largest |E(t) - E(0)| during one elastic collision, over every step, divided
/// by the kinetic energy of the impact (so it does not depend on where y = 0
/// is). `wall`: a disc thrown down onto the base, at y = `base`, under
/// gravity; otherwise two discs head-on in free space. `phase` in [0, 1)
/// places the first touch at that fraction of a step.
double collision_energy_error(bool wall, double v, double dt, double phase, double base) {
    gf::SimulationDef def;
    def.dt = dt;
    def.impact_speed = 4;
    def.gravity = wall ? 1.0 : 0.0;
    std::vector<BodyInit> b;
    if (wall) {
        b.resize(1);
        b[0].y = base + disc_radius + v * dt * (3 + phase);  // touch in step 3 + phase (gravity: 1e-7 of it)
        b[0].vy = -v;
    } else {
        b.resize(2);
        const double gap = 0.5 * v * dt * (3 + phase);
        b[0].x = -disc_radius - gap;
        b[1].x = disc_radius + gap;
        b[0].y = b[1].y = base + 5;
        b[0].vx = 0.5 * v;
        b[1].vx = -0.5 * v;
    }
    DiscSim sim(def, {}, elastic_law(), gf::boundary::Box({-4, 4, base, base + 10}), b);
    auto energy = [&] { return sim.kinetic_energy() + sim.potential_energy() + sim.elastic_energy(); };
    const double e0 = energy(), k0 = sim.kinetic_energy();
    double worst = 0;
    bool touched = false;
    for (int s = 0; s < 100000; ++s) {
        sim.step();
        const bool touching = sim.elastic_energy() > 0;
        if (touched && !touching) break;
        touched = touched || touching;
        worst = std::max(worst, std::fabs(energy() - e0));
    }
    BOOST_REQUIRE(touched);
    return worst / k0;
}
}  // namespace

// Velocity Verlet on a conservative law: the energy error during a contact is
// second order in dt. Fitted exponent of the largest error of a collision
// (worst over 16 phases of the first touch inside a step) over dt = 1e-4 ...
// 1.25e-5, for a disc on the base under gravity and a disc-disc pair, at
// impact speeds 0.3, 1 and 3, with the base at y = 0 and at y = 1000 (the
// error is divided by the impact's kinetic energy: no dependence on the origin).
// Measured: exponents 2.015 to 2.019 (all twelve); error at dt = 1e-4: 6.3e-5
// to 2.1e-4 of the impact kinetic energy, the same to 4 digits at both origins.
// Bug it catches: a first-order integrator (forces of the old positions in
// the second kick, a drift with the old velocity) gives exponent 1; an
// elastic energy that is not the law's potential (a wrong factor in
// normal_energy, F not K_n sqrt(R) delta^1.5) gives an O(1) error that does
// not fall with dt (exponent 0); potential energy not m g y (with the base at
// 1000) likewise. Bounds: exponent in [1.9, 2.1] (the 12 fits measured lie
// within 0.02 of 2; the worst over phases removes the phase noise that a
// single run shows, +-0.3, and the wrong schemes are at 1 or 0); amplitude at dt = 1e-4 below 3e-4 of the impact
// kinetic energy (measured at most 2.1e-4, a margin of 1.4).
BOOST_AUTO_TEST_CASE(energy_error_of_a_collision_is_second_order_in_dt) {
    gtest::QuietWarnings quiet;
    const std::array<double, 4> dts{1e-4, 5e-5, 2.5e-5, 1.25e-5};
    for (const double base : {0.0, 1000.0})
        for (const bool wall : {true, false})
            for (const double v : {0.3, 1.0, 3.0}) {
                std::array<double, 4> err{};
                for (std::size_t i = 0; i < dts.size(); ++i)
                    for (int k = 0; k < 16; ++k)
                        err[i] = std::max(err[i], collision_energy_error(wall, v, dts[i], k / 16.0, base));
                // least-squares slope of log(err) against log(dt)
                double mx = 0, my = 0;
                for (std::size_t i = 0; i < dts.size(); ++i) {
                    mx += std::log(dts[i]) / dts.size();
                    my += std::log(err[i]) / dts.size();
                }
                double sxy = 0, sxx = 0;
                for (std::size_t i = 0; i < dts.size(); ++i) {
                    sxy += (std::log(dts[i]) - mx) * (std::log(err[i]) - my);
                    sxx += (std::log(dts[i]) - mx) * (std::log(dts[i]) - mx);
                }
                const double exponent = sxy / sxx;
                BOOST_TEST_MESSAGE((wall ? "disc on the base" : "disc-disc") << ", v = " << v << ", base y = " << base
                                                                             << ": energy error " << err[0] << " ... "
                                                                             << err[3] << " of the impact energy, exponent "
                                                                             << exponent);
                BOOST_TEST(exponent > 1.9);
                BOOST_TEST(exponent < 2.1);
                BOOST_TEST(err[0] < 3e-4);
            }
}

// 64 discs with random velocities in a box under gravity for 1e5 steps at
// dt = 1e-4 (263 rebuilds, hundreds of collisions, a bed forming at the
// bottom): no secular drift. The error is divided by the largest kinetic
// energy of the run (about 300 here), which does not depend on where y = 0
// is (E itself does: it holds m g y). Measured over 8 seeds and two origins
// (y = 0 and 1000), max over the run (sampled every 10 steps) of |E - E0| /
// K_max: 2.3e-5 to 5.6e-5, the single-collision error above summed over the
// simultaneous contacts; bound 1e-4 (a margin of 1.8 over the worst seed:
// the system is chaotic, so the value of one seed moves with any change of
// round-off). Bug it catches: energy pumped in or lost at contact starts and
// ends, at rebuilds (a contact missed by the neighbour list), or by the walls:
// any of these accumulates over the 1e5 steps.
BOOST_AUTO_TEST_CASE(energy_is_conserved_without_damping_and_friction) {
    gf::SimulationDef def;
    def.dt = 1e-4;
    def.impact_speed = 2;
    std::vector<BodyInit> b;
    gf::Random rng(7);
    for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 8; ++j) {
            BodyInit s;
            s.x = -7 + 2.0 * i;
            s.y = 1 + 2.0 * j;
            s.vx = rng.uniform(-1, 1);
            s.vy = rng.uniform(-1, 1);
            s.omega = rng.uniform(-1, 1);
            b.push_back(s);
        }
    DiscSim sim(def, {}, elastic_law(), gf::boundary::Box({-8.5, 8.5, 0, 20}), b);
    auto energy = [&] { return sim.kinetic_energy() + sim.potential_energy() + sim.elastic_energy(); };
    const double e0 = energy();
    double worst = 0, k_max = 0;
    for (int s = 0; s < 10000; ++s) {
        sim.run(10);
        worst = std::max(worst, std::fabs(energy() - e0));
        k_max = std::max(k_max, sim.kinetic_energy());
    }
    const auto [pairs, walls] = sim.contact_counts();
    BOOST_TEST_MESSAGE("64 discs, 1e5 steps: max |E - E0| = " << worst << " = " << worst / k_max
                                                               << " of K_max = " << k_max << ", rebuilds "
                                                               << sim.rebuild_count() << ", contacts at the end "
                                                               << pairs << "+" << walls);
    BOOST_TEST(worst / k_max < 1e-4);
}

BOOST_AUTO_TEST_CASE(bad_parameters_are_rejected_with_their_value) {
    std::vector<BodyInit> b(1);
    b[0].y = 2;
    gf::SimulationDef def;
    def.dt = 0;
    gtest::expect_error([&] { DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"time step dt", "0"});
    def.dt = -1e-4;
    gtest::expect_error([&] { DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"dt", "-0.0001"});
    def = {};
    gf::shape::Disc bad;
    bad.disc.diameter = -1;
    gtest::expect_error([&] { DiscSim(def, bad, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"disc diameter", "-1"});
    bad.disc.diameter = 1;
    bad.disc.density = 0;
    gtest::expect_error([&] { DiscSim(def, bad, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"disc density", "0"});
    gf::contact::HertzHistory law;
    law.params.k_n = std::nan("");
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, law, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"hertz_history k_n", "nan"});
    law = {};
    law.params.mu = -0.1;
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, law, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"hertz_history mu", "-0.1"});
    b[0].x = 7;
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"body 0", "outside the container", "x = 7"});
    b[0].x = 0;
    b[0].vy = std::numeric_limits<double>::quiet_NaN();
    gtest::expect_error([&] { DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b); }, {"body 0 vy", "nan"});
    b[0].vy = 0;
    def.dt = 5e-3;  // t_c ~ 7e-3 at the free-fall speed: 1.4 steps per contact
    gtest::expect_error(
        [&] {
            DiscSim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"time step dt = 0.005", "steps"});
    gtest::expect_error([&] { gf::boundary::Box({5, -5, 0, 5}); }, {"box x_max", "-5"});
}

BOOST_AUTO_TEST_CASE(time_step_close_to_contact_time_warns) {
    gtest::QuietWarnings quiet;
    const int before = gtest::QuietWarnings::count();
    std::vector<BodyInit> b(1);
    b[0].y = 2;
    gf::SimulationDef def;
    def.dt = 5e-4;  // ~14 steps per contact at the free-fall speed from 5: warns, does not fail
    DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    BOOST_TEST(gtest::QuietWarnings::count() == before + 1);
    BOOST_TEST(sim.contact_time_estimate() > 0.0);
}

BOOST_AUTO_TEST_CASE(a_run_that_goes_wrong_stops_and_says_where) {
    gtest::QuietWarnings quiet;
    // 1. a disc thrown at a side wall so fast that it crosses the wall within one
    // step (1 d per step; the time-step check only knows the free-fall speed):
    // the guard at the next rebuild names the body, the step and the position
    {
        std::vector<BodyInit> b(1);
        b[0].x = 4.2;
        b[0].y = 2;
        b[0].vx = 1.0e4;
        DiscSim sim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        gtest::expect_error<gf::numerical_error>([&] { sim.run(10); },
                                                 {"body 0", "escaped through a wall", "in step 1 ", "x = 5.2"});
    }
    // 2. a time step far too large for the stiffness (the check lowered on
    // purpose to 0.1 steps per contact): two discs pressed together blow up;
    // the run stops with a numerical_error at the first rebuild after it,
    // within the first steps, never silently
    {
        std::vector<BodyInit> b(2);
        b[0].x = -0.6;
        b[1].x = 0.6;
        b[0].y = b[1].y = 2;
        gf::SimulationDef def;
        def.dt = 0.02;
        def.min_steps_per_contact = 0.1;
        def.max_initial_overlap = 0.5;  // the discs start pressed together (0.3 of a radius) on purpose
        DiscSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        std::int64_t steps = 0;
        try {
            for (; steps < 100; ++steps) sim.step();
        } catch (const gf::numerical_error& e) {
            const std::string msg = e.what();
            BOOST_TEST_MESSAGE("stopped after " << steps << " steps: " << msg);
            BOOST_TEST(msg.find("body ") != std::string::npos);
            BOOST_TEST(msg.find("in step") != std::string::npos);
        }
        BOOST_TEST(steps < 100);  // it stopped
    }
}
