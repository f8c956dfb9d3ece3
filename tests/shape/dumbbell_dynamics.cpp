// Rigid dumbbells in motion (docs/physics.md, "Contact law", "Bodies", "Time integration"): the torque of a force
// applied through one circle, free rotation, momentum and angular momentum in
// collisions, the Hertz static balance of a resting dumbbell, and shape::Disc
// against shape::Mixture with no dumbbells. Linked into test_shape (the module
// is defined in shapes.cpp).
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using gf::BodyKind;

namespace {

using DumbbellSim = gf::Simulation<gf::shape::Dumbbell, gf::contact::HertzHistory, gf::boundary::Box>;
using MixSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;
using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;

// the library's defaults (docs/physics.md, "Units": the study's Table 1), written out for the independent formulas
constexpr double K_n = 2.0e6, K_t = 2.45e6, gamma_n = 1000.0, gamma_t = 1000.0, mu = 0.5;
constexpr double pi = std::numbers::pi;
const double db_mass = pi / 2, db_inertia = 3 * pi / 16, db_r = 0.5;
const double disc_r = std::numbers::sqrt2 / 2;

gf::SimulationDef free_space(double dt = 1e-4) {
    gf::SimulationDef def;
    def.dt = dt;
    def.gravity = 0;
    def.impact_speed = 3;  // the time-step check needs a speed when there is no fall
    return def;
}

double cross(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

/// Circle k (0 or 1) of the body with stable id `id`.
template <class Sim>
std::size_t circle_of(const Sim& sim, std::int64_t id, int k) {
    return static_cast<std::size_t>(sim.bodies().first_circle[sim.index_of(id)] + k);
}

/// Independent Hertz contact of a circle with the base y = 0, docs/physics.md,
/// "Contact law", written out for n = (0, 1), from the circle's centre height,
/// velocity and spin and the tangential history before the step (`xi_prev`,
/// along x; 0 on a contact's first step): returns the force (Fx, Fy) on the circle.
std::array<double, 2> base_force(double cy, double vcx, double vcy, double w, double r, double m, double dt,
                                 double xi_prev = 0) {
    const double delta = r - cy;
    const double h = std::sqrt(r * delta);                   // R_eff = R_a for a wall
    const double vn = vcy;                                   // v_rel . n
    const double vt = vcx + r * w;                           // contact point at c - r n moves with v_c + r w (1, 0)
    const double fn = h * (K_n * delta - m * gamma_n * vn);  // m_eff = M_i for a wall
    const double xi = xi_prev + vt * dt;
    const double ft = -h * (K_t * xi + m * gamma_t * vt);
    BOOST_REQUIRE(std::fabs(ft) < mu * std::fabs(fn));  // the scenes below stick: no Coulomb cap
    return {ft, fn};
}

/// Sum over the body's circles of their own torque plus (c - X) x F_c: what the
/// body torque must be (docs/physics.md, "Bodies"), from the circle arrays.
template <class Sim>
std::array<double, 3> reduce_by_hand(const Sim& sim, std::size_t b) {
    const gf::Bodies& B = sim.bodies();
    const gf::CircleView c = sim.circles();
    double fx = 0, fy = 0, tq = 0;
    for (int k = 0; k < B.n_circles[b]; ++k) {
        const auto i = static_cast<std::size_t>(B.first_circle[b] + k);
        fx += c.fx[i];
        fy += c.fy[i];
        tq += c.torque[i] + cross(c.x[i] - B.x[b], c.y[i] - B.y[b], c.fx[i], c.fy[i]);
    }
    return {fx, fy, tq};
}

}  // namespace

// ---- a. torque of a force applied through one circle --------------------------

BOOST_AUTO_TEST_CASE(wall_force_on_one_circle_gives_the_body_torque_r_cross_f) {
    // A tilted dumbbell whose lower circle (circle 0, at X - (d/2) u) presses
    // into the base by 1e-3 while the body moves and spins: the base force acts
    // at the contact point p = c_0 - r n, off the centre of mass.
    const double theta = 0.5, delta0 = 1e-3, dt = 1e-4;
    std::vector<BodyInit> b(1);
    b[0].kind = BodyKind::dumbbell;
    b[0].theta = theta;
    b[0].x = 0.3;
    b[0].y = db_r - delta0 + 0.5 * std::sin(theta);
    b[0].vx = 0.04;
    b[0].vy = -0.03;
    b[0].omega = 0.2;
    DumbbellSim sim(free_space(dt), {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    const gf::Bodies& B = sim.bodies();

    // the forces at construction (step 0), against the law written out here
    const double ux = std::cos(theta), uy = std::sin(theta);
    const double cx = b[0].x - 0.5 * ux, cy = b[0].y - 0.5 * uy;
    const double vcx = b[0].vx - b[0].omega * (cy - b[0].y), vcy = b[0].vy + b[0].omega * (cx - b[0].x);
    // the setup does not advance the history (as LAMMPS): history dt = 0
    const auto F = base_force(cy, vcx, vcy, b[0].omega, db_r, db_mass, 0.0);
    const double px = cx, py = cy - db_r;  // contact point c - r n, n = (0, 1)
    const double torque = cross(px - b[0].x, py - b[0].y, F[0], F[1]);
    const double fmag = std::hypot(F[0], F[1]);
    BOOST_TEST_MESSAGE("base force on circle 0: (" << F[0] << ", " << F[1] << "), body torque " << torque
                                                   << " (library " << B.torque[0] << ")");
    // the same arithmetic in another order: round-off of a few ulp of |F| ~ 50
    // (and of |F| times a lever arm below 1 for the torque); 1e-12 relative is
    // three orders above that and far below any wrong or missing term (the
    // smallest, the tangential dashpot, is ~1e-2 of |F|; the spring with its
    // history is checked at every step below)
    BOOST_TEST(std::fabs(B.fx[0] - F[0]) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(B.fy[0] - F[1]) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(B.torque[0] - torque) < 1e-12 * fmag);
    // the torque is not just (c - X) x F: the tangential force's lever arm to
    // the contact point adds -r (n x F_t) = r F_x here, ~10% of the torque
    const double centre_only = cross(cx - b[0].x, cy - b[0].y, F[0], F[1]);
    BOOST_TEST(std::fabs(torque - centre_only) > 0.05 * std::fabs(torque));

    // after each step: the force on circle 0 is the law's at the state the step
    // used (the circles hold the half-step velocities the forces were computed
    // with) and the history before the step; the body torque is (p - X) x F;
    // and the body force and torque are exactly the sum over the circles of
    // F_c and tau_c + (c - X) x F_c (a reduction in one order: round-off only)
    const std::size_t low = circle_of(sim, 0, 0);  // one body: the circle indices never change
    for (int s = 0; s < 20; ++s) {
        double xi_prev = 0;
        int listed = 0;
        const auto& walls = sim.wall_list();
        for (std::size_t k = 0; k < walls.size(); ++k)
            if (static_cast<std::size_t>(walls.a[k]) == low && walls.b[k] == 0) {  // segment 0: the base
                xi_prev = walls.history[0][k];
                ++listed;
            }
        BOOST_REQUIRE(listed == 1);
        sim.step();
        const gf::CircleView cv = sim.circles();
        const auto Fs = base_force(cv.y[low], cv.vx[low], cv.vy[low], cv.omega[low], db_r, db_mass, dt, xi_prev);
        const double fs = std::hypot(Fs[0], Fs[1]);
        BOOST_TEST(std::fabs(cv.fx[low] - Fs[0]) < 1e-12 * fs);  // round-off, as at step 0
        BOOST_TEST(std::fabs(cv.fy[low] - Fs[1]) < 1e-12 * fs);
        BOOST_TEST(std::fabs(B.torque[0] - cross(cv.x[low] - B.x[0], cv.y[low] - db_r - B.y[0], Fs[0], Fs[1])) <
                   1e-12 * fs);
        const auto h = reduce_by_hand(sim, 0);
        const double scale = std::hypot(B.fx[0], B.fy[0]);
        BOOST_REQUIRE(scale > 0);  // still in contact
        BOOST_TEST(std::fabs(B.fx[0] - h[0]) <= 1e-14 * scale);
        BOOST_TEST(std::fabs(B.fy[0] - h[1]) <= 1e-14 * scale);
        BOOST_TEST(std::fabs(B.torque[0] - h[2]) <= 1e-14 * scale);
        // the upper circle touches nothing
        const std::size_t up = circle_of(sim, 0, 1);
        BOOST_TEST(sim.circles().fx[up] == 0.0);
        BOOST_TEST(sim.circles().fy[up] == 0.0);
        BOOST_TEST(sim.circles().torque[up] == 0.0);
    }
}

BOOST_AUTO_TEST_CASE(both_circles_on_the_base_torques_add) {
    // a slightly tilted dumbbell lying on the base, both circles pressing in by
    // different amounts, sliding-free motion: the torque is the sum over the
    // two contacts of (p_c - X) x F_c
    const double theta = 0.002, dt = 1e-4;
    std::vector<BodyInit> b(1);
    b[0].kind = BodyKind::dumbbell;
    b[0].theta = theta;
    b[0].x = -0.7;
    b[0].y = db_r - 1.5e-3;  // circle 0 presses 2.5e-3, circle 1 5e-4
    b[0].vx = -0.02;
    b[0].vy = 0.01;
    b[0].omega = -0.1;
    DumbbellSim sim(free_space(dt), {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    const gf::Bodies& B = sim.bodies();
    double fx = 0, fy = 0, tq = 0, fmag = 0;
    for (int k = 0; k < 2; ++k) {
        const double s = k == 0 ? -0.5 : 0.5;
        const double cx = b[0].x + s * std::cos(theta), cy = b[0].y + s * std::sin(theta);
        const double vcx = b[0].vx - b[0].omega * (cy - b[0].y), vcy = b[0].vy + b[0].omega * (cx - b[0].x);
        const auto F = base_force(cy, vcx, vcy, b[0].omega, db_r, db_mass, 0.0);  // setup: history dt = 0
        fx += F[0];
        fy += F[1];
        tq += cross(cx - b[0].x, cy - db_r - b[0].y, F[0], F[1]);
        fmag += std::hypot(F[0], F[1]);
        // each circle got its own contact's force (round-off, as above)
        const std::size_t c = circle_of(sim, 0, k);
        BOOST_TEST(std::fabs(sim.circles().fx[c] - F[0]) < 1e-12 * fmag);
        BOOST_TEST(std::fabs(sim.circles().fy[c] - F[1]) < 1e-12 * fmag);
    }
    BOOST_TEST_MESSAGE("two base contacts: force (" << fx << ", " << fy << "), torque " << tq << " (library "
                                                    << B.torque[0] << ")");
    // round-off of the two contacts' arithmetic (see the test above)
    BOOST_TEST(std::fabs(B.fx[0] - fx) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(B.fy[0] - fy) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(B.torque[0] - tq) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(tq) > 1e-3 * fmag);  // the unequal overlaps give a real net torque
}

BOOST_AUTO_TEST_CASE(pair_force_between_a_dumbbell_circle_and_a_disc) {
    // a disc pressing obliquely on circle 1 of a dumbbell (Mixture scene, at
    // rest but for spins and a slide): the pair force acts on both bodies at
    // their own contact points (docs/physics.md: p_a = c_a - R_a n, p_b = c_b + R_b n)
    const double theta = 0.9, delta0 = 2e-3, dir = 2.0, dt = 1e-4;
    gf::shape::Mixture mix;
    mix.dumbbell.density = 1.7;  // unequal masses: m_eff = M_i M_j / (M_i + M_j) matters
    const double M_db = 1.7 * db_mass, M_d = pi / 2;
    std::vector<BodyInit> b(2);
    b[0].kind = BodyKind::dumbbell;
    b[0].theta = theta;
    b[0].x = 0.2;
    b[0].y = 0.1;
    b[0].omega = 0.3;
    const double c1x = b[0].x + 0.5 * std::cos(theta), c1y = b[0].y + 0.5 * std::sin(theta);
    b[1].kind = BodyKind::disc;
    b[1].x = c1x + (db_r + disc_r - delta0) * std::cos(dir);
    b[1].y = c1y + (db_r + disc_r - delta0) * std::sin(dir);
    b[1].vx = 0.05;
    b[1].vy = -0.02;
    b[1].omega = -0.4;
    MixSim sim(free_space(dt), mix, {}, gf::boundary::Box({-6, 6, -6, 6}), b);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    const gf::Bodies& B = sim.bodies();
    const std::size_t i = sim.index_of(0), j = sim.index_of(1);

    // the law written out: a = circle 1 of the dumbbell, b = the disc
    const double rx = c1x - b[1].x, ry = c1y - b[1].y, dist = std::hypot(rx, ry);
    const double nx = rx / dist, ny = ry / dist, delta = db_r + disc_r - dist;
    const double vax = b[0].vx - b[0].omega * (c1y - b[0].y), vay = b[0].vy + b[0].omega * (c1x - b[0].x);
    const double roll = db_r * b[0].omega + disc_r * b[1].omega;
    const double dvx = vax - b[1].vx - roll * -ny, dvy = vay - b[1].vy - roll * nx;
    const double vn = dvx * nx + dvy * ny, vtx = dvx - vn * nx, vty = dvy - vn * ny;
    const double r_eff = db_r * disc_r / (db_r + disc_r), m_eff = M_db * M_d / (M_db + M_d);
    const double h = std::sqrt(r_eff * delta);
    const double fn = h * (K_n * delta - m_eff * gamma_n * vn);
    // at construction the history is zero and not advanced (LAMMPS setup): dashpot only
    const double ftx = -h * (m_eff * gamma_t * vtx), fty = -h * (m_eff * gamma_t * vty);
    BOOST_REQUIRE(std::hypot(ftx, fty) < mu * fn);  // sticking: no Coulomb cap
    const double Fx = fn * nx + ftx, Fy = fn * ny + fty, fmag = std::hypot(Fx, Fy);
    const double tq_db = cross(c1x - db_r * nx - b[0].x, c1y - db_r * ny - b[0].y, Fx, Fy);
    const double tq_d = cross(disc_r * nx, disc_r * ny, -Fx, -Fy);  // p_b - X_j = R_b n
    BOOST_TEST_MESSAGE("pair force on the dumbbell (" << Fx << ", " << Fy << "), torques " << tq_db << " / " << tq_d
                                                      << " (library " << B.torque[i] << " / " << B.torque[j] << ")");
    // round-off (as in the wall test)
    BOOST_TEST(std::fabs(B.fx[i] - Fx) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(B.fy[i] - Fy) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(B.torque[i] - tq_db) < 1e-12 * fmag);
    BOOST_TEST(std::fabs(B.torque[j] - tq_d) < 1e-12 * fmag);
    // Newton's third law holds bit for bit: the pair's force is added to one
    // circle and subtracted from the other
    BOOST_TEST(B.fx[j] == -B.fx[i]);
    BOOST_TEST(B.fy[j] == -B.fy[i]);
}

BOOST_AUTO_TEST_CASE(contact_history_is_not_advanced_by_the_constructor) {
    // Regression (found by this test): the constructor computes the step-0
    // forces; it must not advance the tangential history by v_t dt. LAMMPS,
    // which HertzHistory follows step for step, does not update the shear
    // history during setup (pair gran/*/history: `if (update->setupflag)
    // shearupdate = 0;`, fix wall/gran: "do not update shear history during
    // setup"). A contact present at construction starts step 1 with xi = 0.
    const double dt = 1e-4;
    std::vector<BodyInit> b(1);
    b[0].kind = BodyKind::dumbbell;
    b[0].y = db_r - 1e-3;  // flat on the base, both circles in contact
    b[0].vx = 0.1;         // sliding-free tangential motion: v_t = 0.1
    DumbbellSim sim(free_space(dt), {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    const auto& walls = sim.wall_list();
    double xi_max = 0;
    for (std::size_t k = 0; k < walls.size(); ++k) xi_max = std::max(xi_max, std::fabs(walls.history[0][k]));
    BOOST_TEST_MESSAGE("tangential history after construction: " << xi_max << " (v_t dt = " << 0.1 * dt << ")");
    BOOST_TEST(xi_max == 0.0);  // LAMMPS: no history update at setup
    // after one step LAMMPS holds xi = v_t(step 1) dt ~ 1e-5 (twice that if the
    // setup had advanced it)
    sim.step();
    xi_max = 0;
    for (std::size_t k = 0; k < walls.size(); ++k) xi_max = std::max(xi_max, std::fabs(walls.history[0][k]));
    BOOST_TEST_MESSAGE("tangential history after one step: " << xi_max);
    // v_t changes by less than 1% in one step (|F_t| dt / M ~ 1e-4): 1.02 v_t dt
    // separates one increment (LAMMPS) from two
    BOOST_TEST(xi_max < 1.02 * 0.1 * dt);
}

// ---- b. free rotation ------------------------------------------------------------

namespace {
struct Spin {
    double worst_length = 0, worst_centre = 0, worst_axis = 0, worst_theta = 0, worst_speed = 0;
    std::int64_t rebuilds = 0;
};
/// A dumbbell alone in a box, no gravity, spinning at w for `steps` steps;
/// checks at every step, returns the worst deviations.
Spin free_spin(double w, double theta0, double skin, int steps) {
    gf::SimulationDef def = free_space();
    def.skin = skin;
    std::vector<BodyInit> b(1);
    b[0].kind = BodyKind::dumbbell;
    b[0].x = 0.25;
    b[0].y = -0.375;
    b[0].theta = theta0;
    b[0].omega = w;
    DumbbellSim sim(def, {}, {}, gf::boundary::Box({-10, 10, -10, 10}), b);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    const gf::Bodies& B = sim.bodies();
    Spin s;
    const double a = def.dt * w;  // the angle added each step
    for (int n = 1; n <= steps; ++n) {
        sim.step();
        const gf::CircleView c = sim.circles();
        const double ex = c.x[1] - c.x[0], ey = c.y[1] - c.y[0], len = std::hypot(ex, ey);
        s.worst_length = std::max(s.worst_length, std::fabs(len - 1.0));
        s.worst_centre =
            std::max(s.worst_centre, std::hypot(0.5 * (c.x[0] + c.x[1]) - B.x[0], 0.5 * (c.y[0] + c.y[1]) - B.y[0]));
        // the axis points along (cos w t, sin w t) from theta0: sine of the angle between them
        const double phi = theta0 + static_cast<double>(n) * a;
        s.worst_axis = std::max(s.worst_axis, std::fabs(std::cos(phi) * ey - std::sin(phi) * ex) / len);
        s.worst_theta = std::max(s.worst_theta, std::fabs(B.theta[0] - phi));
        // circle velocities: rigid rotation about the centre, |v_c| = w d/2, normal to the axis
        for (int k = 0; k < 2; ++k) {
            const double ox = c.x[k] - B.x[0], oy = c.y[k] - B.y[0];
            s.worst_speed = std::max(s.worst_speed, std::hypot(c.vx[k] + w * oy, c.vy[k] - w * ox) / (w * 0.5));
        }
        // no force: the spin and the centre of mass are untouched, bit for bit
        BOOST_TEST_REQUIRE(B.omega[0] == w);
        BOOST_TEST_REQUIRE(B.vx[0] == 0.0);
        BOOST_TEST_REQUIRE(B.vy[0] == 0.0);
        BOOST_TEST_REQUIRE(B.x[0] == 0.25);
        BOOST_TEST_REQUIRE(B.y[0] == -0.375);
    }
    s.rebuilds = sim.rebuild_count();
    return s;
}
}  // namespace

BOOST_AUTO_TEST_CASE(free_rotation_stays_rigid_at_constant_spin) {
    struct Case {
        double w, skin;
        int steps;
        const char* what;
    };
    // w = 50: 5e-3 rad a step, 80 turns in 1e5 steps, the Taylor rotation of
    // the axis, re-synchronised with theta at each of the rebuilds; with a skin
    // of 5 no rebuild happens and the axis is rotated 1e5 times in a row;
    // w = 3000: 0.3 rad a step, beyond the Taylor range (libm fallback).
    const std::array<Case, 3> cases{{{50.0, 0.3, 100000, "w 50, rebuilds"},
                                     {50.0, 5.0, 100000, "w 50, no rebuild"},
                                     {3000.0, 0.3, 20000, "w 3000, libm"}}};
    for (const Case& k : cases) {
        const Spin s = free_spin(k.w, 0.3, k.skin, k.steps);
        const double theta_end = 0.3 + k.steps * 1e-4 * k.w;
        BOOST_TEST_MESSAGE(k.what << ": worst | |c1 - c0| - 1 | " << s.worst_length << ", centre offset "
                                  << s.worst_centre << ", axis angle " << s.worst_axis << ", theta - w t "
                                  << s.worst_theta << ", circle velocity " << s.worst_speed << ", rebuilds "
                                  << s.rebuilds);
        // Rigidity: the circles are X -+ (1/2) u. The Taylor rotation applies the
        // same rounded (c, s) every step, and |(c, s)| = 1 + e with |e| <= 2^-53
        // (c's rounding), so |u| drifts *linearly*, by up to 2^-53 a step, plus
        // the products' rounding; each rebuild resets u = (cos, sin)(theta).
        constexpr double eps = 0x1p-52;  // one ulp of 1: a safe per-step bound
        if (k.skin > 1) {
            BOOST_TEST(s.rebuilds == 1);  // only the constructor's: u rotated 1e5 times in a row
            // n steps without a resync: |len - 1| <= n ulp = 2.2e-11 (measured
            // 2.7e-13: the e of this w happens to be small)
            BOOST_TEST(s.worst_length < k.steps * eps, k.what);
        } else {
            // resynchronised at every rebuild: with w = 50 one every ~61 steps (a
            // circle moves skin/2 = 0.15 at speed 25 dt a step), w = 3000 every
            // ~2 steps and libm every step, so |len - 1| <= ~61 ulp = 1.4e-14;
            // 1e-13 leaves a factor 7 (measured 1.4e-15 and 2.2e-16)
            BOOST_TEST(s.rebuilds > k.steps / 100, k.what);
            BOOST_TEST(s.worst_length < 1e-13, k.what);
        }
        BOOST_TEST(s.worst_centre < 1e-14, k.what);  // (c0 + c1)/2 - X: positions ~1, a few ulp
        // theta = theta0 + sum of n equal increments a: each addition rounds by at
        // most ulp(theta)/2, so |theta - (theta0 + n a)| <= n ulp(theta_end)/2,
        // plus an ulp or two for the test's own theta0 + n a
        const double theta_bound = (k.steps + 2) * 0.5 * (std::nextafter(theta_end, 1e300) - theta_end);
        BOOST_TEST(s.worst_theta <= theta_bound, k.what << " bound " << theta_bound);
        // the circles' direction follows theta0 + w t: it inherits theta's
        // rounding at each resynchronisation (bounded as above) plus the
        // rotation's own ~1e-14: theta_bound + 1e-12
        BOOST_TEST(s.worst_axis < theta_bound + 1e-12, k.what);
        // circle velocities V + w perp(c - X): one product each, relative 1e-15
        BOOST_TEST(s.worst_speed < 1e-14, k.what);
    }
}

// ---- c. collisions in free space ------------------------------------------------------

namespace {
struct Balance {
    double p_rel = 0;          ///< worst |P(t) - P(0)| / sum m |v|
    double l_rel = 0;          ///< worst |L(t) - L(0)| / L_scale
    double l_vs_lever = 0;     ///< worst |L(t) - L(0) - lever-arm prediction| / L_scale
    double rate_vs_lever = 0;  ///< worst |dL/dt from the body arrays - sum -delta n x F| / (|F| R)
    double lever_bound = 0;    ///< sum over steps of dt sum delta |F_t| / L_scale (a bound on the drift)
    double ke_ratio = 0;       ///< final over initial kinetic energy
    int contact_steps = 0, max_pairs = 0;
    double delta_max = 0;  ///< the largest overlap met
};

/// Total linear and angular momentum (about the fixed point (x0, y0), spins
/// included) of a scene in free space, checked every step.
template <class Sim>
Balance collide(Sim& sim, int steps, double x0, double y0) {
    const gf::Bodies& B = sim.bodies();
    const double dt = sim.def().dt;
    auto momentum = [&] {
        std::array<double, 4> p{};  // px, py, L, sum m |v|
        for (std::size_t b = 0; b < B.size(); ++b) {
            p[0] += B.mass[b] * B.vx[b];
            p[1] += B.mass[b] * B.vy[b];
            p[2] += B.inertia[b] * B.omega[b] + B.mass[b] * cross(B.x[b] - x0, B.y[b] - y0, B.vx[b], B.vy[b]);
            p[3] += B.mass[b] * std::hypot(B.vx[b], B.vy[b]);
        }
        return p;
    };
    // total torque about (x0, y0) of the contact forces, from the body arrays
    auto torque_total = [&] {
        double t = 0;
        for (std::size_t b = 0; b < B.size(); ++b) t += B.torque[b] + cross(B.x[b] - x0, B.y[b] - y0, B.fx[b], B.fy[b]);
        return t;
    };
    // what the LAMMPS lever arms predict for it (docs/physics.md): the pair's
    // torques use p_a = c_a - R_a n and p_b = c_b + R_b n, which differ by
    // -delta n, so each touching pair contributes -delta (n x F); also returns
    // sum delta |n x F| (its magnitude) and the largest |F|
    auto lever_prediction = [&] {
        const gf::CircleView c = sim.circles();
        const auto& L = sim.pair_list();
        std::array<double, 5> r{};  // prediction, sum delta |F_t|, max |F|, touching pairs, max delta
        for (std::size_t k = 0; k < L.size(); ++k) {
            const auto i = static_cast<std::size_t>(L.a[k]), j = static_cast<std::size_t>(L.b[k]);
            const double rx = c.x[i] - c.x[j], ry = c.y[i] - c.y[j], dist = std::hypot(rx, ry);
            const double delta = c.radius[i] + c.radius[j] - dist;
            if (delta <= 0) continue;
            const double nxF = cross(rx / dist, ry / dist, L.out_fx[k], L.out_fy[k]);  // = n x F_t
            r[0] += -delta * nxF;
            r[1] += delta * std::fabs(nxF);
            r[2] = std::max(r[2], std::hypot(L.out_fx[k], L.out_fy[k]));
            r[3] += 1;
            r[4] = std::max(r[4], delta);
        }
        return r;
    };
    const std::array<double, 4> p0 = momentum();
    double ke0 = sim.kinetic_energy();
    double l_scale = 0;  // sum of the magnitudes of the terms of L
    for (std::size_t b = 0; b < B.size(); ++b)
        l_scale += std::fabs(B.inertia[b] * B.omega[b]) +
                   B.mass[b] * std::fabs(cross(B.x[b] - x0, B.y[b] - y0, B.vx[b], B.vy[b]));
    Balance out;
    double predicted = 0, prev_rate = lever_prediction()[0], prev_abs = 0, bound = 0;
    BOOST_REQUIRE(torque_total() == 0.0);  // apart at the start
    for (int s = 0; s < steps; ++s) {
        sim.step();
        const std::array<double, 4> p = momentum();
        const std::array<double, 5> lev = lever_prediction();
        out.p_rel = std::max(out.p_rel, std::hypot(p[0] - p0[0], p[1] - p0[1]) / p0[3]);
        out.l_rel = std::max(out.l_rel, std::fabs(p[2] - p0[2]) / l_scale);
        // velocity Verlet: L changes only in the two half kicks (a drift keeps
        // x vy - y vx), by dt/2 times the total torque at the old and the new
        // positions: the trapezoidal sum of the lever-arm rates
        predicted += 0.5 * dt * (prev_rate + lev[0]);
        bound += 0.5 * dt * (prev_abs + lev[1]);
        prev_rate = lev[0];
        prev_abs = lev[1];
        out.l_vs_lever = std::max(out.l_vs_lever, std::fabs(p[2] - p0[2] - predicted) / l_scale);
        if (lev[3] > 0) {
            ++out.contact_steps;
            out.max_pairs = std::max(out.max_pairs, static_cast<int>(lev[3]));
            out.rate_vs_lever =
                std::max(out.rate_vs_lever, std::fabs(torque_total() - lev[0]) / (lev[2] * sim.max_circle_radius()));
            out.delta_max = std::max(out.delta_max, lev[4]);
        }
    }
    out.lever_bound = bound / l_scale;
    out.ke_ratio = sim.kinetic_energy() / ke0;
    return out;
}

void report(const char* what, const Balance& r) {
    BOOST_TEST_MESSAGE(what << ": " << r.contact_steps << " steps in contact (up to " << r.max_pairs
                            << " circle pairs at once), |dP|/sum m|v| " << r.p_rel << ", |dL|/L_scale " << r.l_rel
                            << ", |dL - lever-arm prediction|/L_scale " << r.l_vs_lever << ", torque rate vs lever "
                            << r.rate_vs_lever << ", lever bound " << r.lever_bound << ", max overlap " << r.delta_max
                            << ", KE ratio " << r.ke_ratio);
}

void check_balance(const char* what, const Balance& r) {
    BOOST_TEST_REQUIRE(r.contact_steps > 50, what);  // they did collide, for a resolved contact (~100 steps)
    // Linear momentum: every pair force is added to one circle and subtracted
    // from the other, so sum F = 0 exactly; what remains is the rounding of the
    // velocity updates, ~1e-16 of m|v| per kick, a random walk over the few
    // hundred steps in contact: ~1e-15. 1e-13 leaves a factor 100.
    BOOST_TEST(r.p_rel < 1e-13, what);
    // Angular momentum is not conserved to round-off: the torque rate equals the
    // lever-arm term sum -delta (n x F) (round-off of the reduction and of the
    // independent sum: 1e-12 of |F| R), and L(t) - L(0) equals its trapezoidal
    // sum over the half kicks to round-off (1e-13 of L_scale, as for P)
    BOOST_TEST(r.rate_vs_lever < 1e-12, what);
    BOOST_TEST(r.l_vs_lever < 1e-13, what);
    // ... so the drift is bounded by sum dt delta |F_t|: delta/R ~ 1e-2 at these
    // impact speeds times a tangential impulse below the momentum
    BOOST_TEST(r.l_rel <= r.lever_bound * (1 + 1e-9) + 1e-13, what);
    // the drift itself, measured (see the messages) at 2e-4 .. 1e-3 of
    // L_scale; 3e-3 is the stated tolerance (O(delta_max / R) ~ 1e-2 times the
    // tangential share of the impulse, ~0.2)
    BOOST_TEST(r.l_rel < 3e-3, what);
    BOOST_TEST(r.lever_bound > 0.0, what);  // friction did act
    // damped contacts: no energy is gained
    BOOST_TEST(r.ke_ratio < 1.0, what);
}
}  // namespace

BOOST_AUTO_TEST_CASE(dumbbell_collisions_conserve_momentum_and_angular_momentum_to_the_lever_arm_term) {
    gtest::QuietWarnings quiet;
    {
        // two dumbbells, oblique and off-centre, spinning against each other
        std::vector<BodyInit> b(2);
        b[0].kind = b[1].kind = BodyKind::dumbbell;
        b[0].x = -1.3;
        b[0].y = 0.35;
        b[0].theta = 0.4;
        b[0].vx = 1.5;
        b[0].vy = -0.1;
        b[0].omega = 2.0;
        b[1].x = 1.3;
        b[1].y = -0.3;
        b[1].theta = 2.1;
        b[1].vx = -1.0;
        b[1].vy = 0.4;
        b[1].omega = -3.0;
        DumbbellSim sim(free_space(), {}, {}, gf::boundary::Box({-20, 20, -20, 20}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        const Balance r = collide(sim, 15000, 3.0, -2.0);
        report("dumbbell-dumbbell", r);
        check_balance("dumbbell-dumbbell", r);
    }
    {
        // a heavier dumbbell hitting a spinning disc near one end, and a glancing second disc
        gf::shape::Mixture mix;
        mix.dumbbell.density = 1.7;
        std::vector<BodyInit> b(3);
        b[0].kind = BodyKind::dumbbell;
        b[0].x = -1.5;
        b[0].y = 0.0;
        b[0].theta = -0.7;
        b[0].vx = 2.0;
        b[0].vy = 0.3;
        b[0].omega = 1.0;
        b[1].kind = BodyKind::disc;
        b[1].x = 0.6;
        b[1].y = 0.45;
        b[1].vx = -0.5;
        b[1].omega = 4.0;
        b[2].kind = BodyKind::disc;
        b[2].x = 1.0;
        b[2].y = -1.6;
        b[2].vx = -0.8;
        b[2].vy = 0.9;
        b[2].omega = -2.0;
        MixSim sim(free_space(), mix, {}, gf::boundary::Box({-20, 20, -20, 20}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        const Balance r = collide(sim, 15000, -1.0, 4.0);
        report("dumbbell-disc", r);
        check_balance("dumbbell-disc", r);
    }
    {
        // two nearly parallel dumbbells meeting broadside and sliding past each
        // other: both circle pairs touch at once, each with its own history
        std::vector<BodyInit> b(2);
        b[0].kind = b[1].kind = BodyKind::dumbbell;
        b[0].x = -0.05;
        b[0].y = -0.6;
        b[0].theta = 0.002;
        b[0].vx = 0.3;
        b[0].vy = 1.0;
        b[1].x = 0.1;
        b[1].y = 0.6;
        b[1].theta = 0.0;
        b[1].vx = -0.2;
        b[1].vy = -0.8;
        DumbbellSim sim(free_space(), {}, {}, gf::boundary::Box({-20, 20, -20, 20}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        const Balance r = collide(sim, 10000, 2.0, 1.0);
        report("dumbbell-dumbbell broadside", r);
        check_balance("dumbbell-dumbbell broadside", r);
        BOOST_TEST(r.max_pairs == 2);  // both circle pairs at once
    }
}

// ---- d. a dumbbell at rest on the base --------------------------------------------------

namespace {
/// Drops one dumbbell onto the base of a box under gravity (g = 1) from 0.05
/// above contact and lets it settle for `time` time units.
DumbbellSim drop(double theta, double time) {
    std::vector<BodyInit> b(1);
    b[0].kind = BodyKind::dumbbell;
    b[0].x = 0.125;
    b[0].theta = theta;
    b[0].y = db_r + 0.05 + 0.5 * std::fabs(std::sin(theta));  // lowest circle centre at r + 0.05
    gf::SimulationDef def;                                    // gravity 1, dt 1e-4
    DumbbellSim sim(def, {}, {}, gf::boundary::Box({-3, 3, 0, 4}), b);
    sim.keep_contact_records(true);  // the tests read the per-contact forces
    sim.run(static_cast<std::int64_t>(std::llround(time / def.dt)));
    return sim;
}
}  // namespace

// Settling and tolerance, both resting tests. The bounces of the 0.05 drop end
// after ~3 time units. Then the vertical mode decays at h gamma_n ~ 6 per time
// unit (h = sqrt(R delta) ~ 6e-3; m_eff = M for a wall), and the slowest mode of
// the flat dumbbell, rocking coupled to the tangential springs, by about a
// factor 10 per time unit (measured: 2.5e-9 relative error in the overlap at
// t = 12, 1e-12 at t = 17). At t = 20 what is left is round-off: velocity
// Verlet's fixed point is the exact static balance, and delta = r - y with
// y ~ 0.5 carries ~1e-16 absolute, 2e-12 relative. The brief asked for 1e-6;
// 1e-9 is justified by this and still 1000x above the measured ~1e-12.
constexpr double rest_tol = 1e-9;

BOOST_AUTO_TEST_CASE(dumbbell_at_rest_flat_each_circle_carries_half_the_weight) {
    // Hertz against the base: R_eff = R_a = 1/2 (a wall), m_eff = M (damping
    // only, zero at rest): each circle's force h K_n delta = K_n sqrt(R_a) delta^1.5
    // balances M g / 2
    const double delta = std::pow(0.5 * db_mass * 1.0 / (K_n * std::sqrt(db_r)), 2.0 / 3.0);
    for (double theta : {0.0, 0.01, 0.05}) {  // exactly flat, and tilted (one circle lands first: rocking)
        const DumbbellSim sim = drop(theta, 20.0);
        const gf::CircleView c = sim.circles();
        const gf::Bodies& B = sim.bodies();
        const double d0 = db_r - c.y[0], d1 = db_r - c.y[1];
        BOOST_TEST_MESSAGE("flat (theta0 " << theta << "): overlaps " << d0 << ", " << d1 << " (balance " << delta
                                           << "), rel. errors " << gtest::rel(d0, delta) << ", "
                                           << gtest::rel(d1, delta) << ", theta " << B.theta[0] << ", KE "
                                           << sim.kinetic_energy());
        BOOST_TEST(gtest::rel(d0, delta) < rest_tol);  // see rest_tol
        BOOST_TEST(gtest::rel(d1, delta) < rest_tol);
        // at rest: kinetic energy at the round-off floor (measured 1e-27 .. 2e-26 M g d)
        BOOST_TEST(sim.kinetic_energy() < 1e-20);
        // flat: equal loads mean equal overlaps, so the axis is horizontal
        // (sin theta = d0 - d1, i.e. ~1e-16 absolute with the round-off above)
        BOOST_TEST(std::fabs(std::sin(B.theta[0])) < 1e-12);
        // the base carries the weight: sum of the circles' normal forces = M g
        // (force balance at rest; round-off of a sum of two forces ~0.8)
        BOOST_TEST(gtest::rel(B.fy[0], db_mass) < 1e-12);
    }
}

BOOST_AUTO_TEST_CASE(dumbbell_at_rest_end_on_lower_circle_carries_the_weight) {
    // Standing on end (axis vertical) is an unstable equilibrium, well posed
    // only with no perturbation. The nearest double to pi/2 leaves
    // cos(theta) = 6e-17: the lower circle sits 3e-17 off the vertical through
    // the centre, below the ulp of x = 0.125 (2.8e-17), so the contact torque
    // is zero or ulp-sized. An inverted pendulum pivoting on the contact point
    // (friction holds it) would grow a tilt at sqrt(M g l / I_p) = 0.85 per
    // time unit (l = 1: contact point to centre; I_p = 3pi/16 + M l^2): from
    // 6e-17 to ~1e-9 takes 21 time units, so 20 time units with a 1e-9 bound on
    // the tilt checks that nothing else (a spurious torque) tips it. (The
    // alternative, leaning against a side wall with friction, is statically
    // indeterminate: its heights depend on the contact history.)
    const double delta = std::pow(db_mass * 1.0 / (K_n * std::sqrt(db_r)), 2.0 / 3.0);
    const DumbbellSim sim = drop(pi / 2, 20.0);
    const gf::CircleView c = sim.circles();
    const gf::Bodies& B = sim.bodies();
    const double lower = std::min(c.y[0], c.y[1]), upper = std::max(c.y[0], c.y[1]);
    const double d = db_r - lower;
    const double tilt = std::fabs(c.x[1] - c.x[0]);
    BOOST_TEST_MESSAGE("end-on: overlap " << d << " (balance " << delta << "), rel. error " << gtest::rel(d, delta)
                                          << ", upper - lower - 1 " << upper - lower - 1.0 << ", tilt " << tilt
                                          << ", KE " << sim.kinetic_energy());
    // the lower circle carries M g alone (see rest_tol; one contact, decay h gamma_n / 2 ~ 3.7)
    BOOST_TEST(gtest::rel(d, delta) < rest_tol);
    // rigid: the upper circle is exactly one diameter higher (|u| = 1 and
    // positions ~1.5 to a few ulp)
    BOOST_TEST(std::fabs(upper - lower - 1.0) < 1e-14);
    // it touches nothing: its centre is 1.5 - delta above the base (same round-off)
    BOOST_TEST(std::fabs(upper - (1.5 - delta)) < 1e-14);
    BOOST_TEST(tilt < 1e-9);  // still upright (see above)
    BOOST_TEST(sim.kinetic_energy() < 1e-20);
    BOOST_TEST(gtest::rel(B.fy[0], db_mass) < 1e-12);  // the one contact carries M g
}

// ---- e. shape::Disc against shape::Mixture with no dumbbell ------------------------------

namespace {
/// Worst difference of x, y, vx, vy, theta, omega between two scenes, body by
/// body matched by stable id (the dense order may differ), and the number of
/// those values that are not bit-identical.
template <class SimA, class SimB>
std::pair<double, std::size_t> difference(const SimA& a, const SimB& b) {
    const gf::Bodies& A = a.bodies();
    const gf::Bodies& Bb = b.bodies();
    BOOST_REQUIRE(A.size() == Bb.size());
    std::vector<std::size_t> where(A.size());
    for (std::size_t j = 0; j < Bb.size(); ++j) where[static_cast<std::size_t>(Bb.id[j])] = j;
    double worst = 0;
    std::size_t bits = 0;
    for (std::size_t i = 0; i < A.size(); ++i) {
        const std::size_t j = where[static_cast<std::size_t>(A.id[i])];
        const std::array<double, 6> p{A.x[i], A.y[i], A.vx[i], A.vy[i], A.theta[i], A.omega[i]};
        const std::array<double, 6> q{Bb.x[j], Bb.y[j], Bb.vx[j], Bb.vy[j], Bb.theta[j], Bb.omega[j]};
        for (std::size_t k = 0; k < 6; ++k) {
            worst = std::max(worst, std::fabs(p[k] - q[k]));
            if (std::bit_cast<std::uint64_t>(p[k]) != std::bit_cast<std::uint64_t>(q[k])) ++bits;
        }
    }
    return {worst, bits};
}

/// 200 discs on a loose lattice 14 wide (about 32 high), released at rest.
std::vector<BodyInit> pour_discs(double& h) {
    gf::shape::Disc shape;
    gf::fill::FillDef fill;
    fill.count = 200;
    fill.seed = 3;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    h = gf::fill::lattice_height(shape, 14, fill.count, 0.0, fill.gap);
    fill.region = {-7, 7, 0, h};
    return gf::fill::place(shape, fill);
}

/// Runs a Disc scene and a Mixture scene of the same discs side by side for
/// `steps` steps, comparing them every `every` steps.
struct Twins {
    int first_difference = -1;       ///< first compared step with a differing bit (-1: none)
    double difference_at_first = 0;  ///< the worst difference then
    double final_difference = 0;
    std::size_t final_bits = 0, pairs = 0;
    bool same_order = false;  ///< same dense body order at the end
};
Twins run_twins(const gf::SimulationDef& def, const gf::shape::Mixture& mix, int steps, int every) {
    double h = 0;
    const std::vector<BodyInit> bodies = pour_discs(h);
    DiscSim disc(def, {}, {}, gf::boundary::Box({-7, 7, 0, h + 1}), bodies);
    disc.keep_contact_records(true);  // the tests read the per-contact forces
    MixSim mixed(def, mix, {}, gf::boundary::Box({-7, 7, 0, h + 1}), bodies);
    mixed.keep_contact_records(true);  // the tests read the per-contact forces
    Twins t;
    for (int s = 1; s <= steps; ++s) {
        disc.step();
        mixed.step();
        if (s % every == 0) {
            const auto d = difference(disc, mixed);
            if (t.first_difference < 0 && d.second > 0) {
                t.first_difference = s;
                t.difference_at_first = d.first;
            }
        }
    }
    const auto d = difference(disc, mixed);
    t.final_difference = d.first;
    t.final_bits = d.second;
    t.pairs = disc.contact_counts().first;
    t.same_order = disc.bodies().id == mixed.bodies().id;
    return t;
}
}  // namespace

BOOST_AUTO_TEST_CASE(disc_and_mixture_of_discs_are_bitwise_identical_for_one_collision) {
    gtest::QuietWarnings quiet;  // the Mixture's time-step check includes the dumbbell kind
    // two discs, an oblique frictional collision with spin, checked at every step
    std::vector<BodyInit> b(2);
    b[0].x = -1;
    b[0].y = 0.2;
    b[0].vx = 1;
    b[0].omega = 3;
    b[1].x = 1;
    b[1].y = -0.3;
    b[1].vx = -0.5;
    b[1].vy = 0.2;
    DiscSim disc(free_space(), {}, {}, gf::boundary::Box({-5, 5, -5, 5}), b);
    disc.keep_contact_records(true);  // the tests read the per-contact forces
    MixSim mix(free_space(), {}, {}, gf::boundary::Box({-5, 5, -5, 5}), b);
    mix.keep_contact_records(true);  // the tests read the per-contact forces
    std::size_t worst_bits = 0;
    int contact_steps = 0;
    for (int s = 0; s < 8000; ++s) {
        disc.step();
        mix.step();
        worst_bits = std::max(worst_bits, difference(disc, mix).second);
        if (disc.bodies().fx[0] != 0) ++contact_steps;
    }
    BOOST_TEST_MESSAGE("two discs: " << contact_steps << " steps in contact, differing values " << worst_bits);
    BOOST_TEST(contact_steps > 50);  // a resolved contact happened
    BOOST_TEST(worst_bits == 0u);    // bitwise: the same arithmetic in the same order
}

// 200 discs poured and piling up: 60000 steps (6 time units: the lattice
// falls, lands and piles into ~300 contacts), compared every 1000 steps (a bit
// difference, once there, grows chaotically and cannot vanish again).

BOOST_AUTO_TEST_CASE(disc_and_mixture_of_discs_are_bitwise_identical_without_spatial_sort) {
    gtest::QuietWarnings quiet;
    gf::SimulationDef def;
    def.sort_bodies = false;
    const Twins t = run_twins(def, {}, 60000, 1000);
    BOOST_TEST_MESSAGE("200 discs, no sort: " << t.pairs << " pair contacts at the end, worst difference "
                                              << t.final_difference << ", first differing step " << t.first_difference);
    BOOST_TEST(t.pairs > 200u);            // a pile with many contacts, most circles touching 3 or more
    BOOST_TEST(t.first_difference == -1);  // bitwise, all the way
    BOOST_TEST(t.final_bits == 0u);
}

BOOST_AUTO_TEST_CASE(disc_and_mixture_of_discs_sorted_alike_are_bitwise_identical) {
    gtest::QuietWarnings quiet;
    // With the spatial sort on, the sort's cell is 2 * (largest bounding radius
    // of the kinds the *shape* holds) + skin. A Mixture counts its dumbbell
    // kind even with no dumbbell in the scene, so the default Mixture sorts on
    // a cell of 2.3 where shape::Disc uses 1.71 (next test). A Mixture whose
    // dumbbell definition is smaller than the disc (bounding radius 0.5 < 0.707)
    // sorts alike, and then the runs are bitwise identical.
    gf::shape::Mixture small;
    small.dumbbell.circle_diameter = 0.5;
    const Twins t = run_twins({}, small, 60000, 1000);
    BOOST_TEST_MESSAGE("200 discs, sorted, small dumbbell kind: " << t.pairs << " pair contacts, worst difference "
                                                                  << t.final_difference << ", same dense order "
                                                                  << t.same_order);
    BOOST_TEST(t.pairs > 200u);
    BOOST_TEST(t.same_order);
    BOOST_TEST(t.first_difference == -1);
    BOOST_TEST(t.final_bits == 0u);
}

BOOST_AUTO_TEST_CASE(disc_and_default_mixture_of_discs_with_spatial_sort) {
    gtest::QuietWarnings quiet;
    // Regression (found by this test). CMakeLists.txt builds with
    // -ffp-contract=off so that two code paths of one build give the same bits
    // (Disc vs Mixture). With the default spatial sort a Mixture of discs used
    // to sort on a larger cell: the grid size counted every kind the shape
    // accepts, including the absent dumbbell (bounding radius 1 > sqrt 2 / 2).
    // The bodies got another dense order, the pair list another order, and a
    // circle with three or more contacts summed its forces in another order:
    // the last bit differed, and the pile's chaos amplified it to O(1) within
    // ~1.5 time units. The grid now counts only the kinds present.
    const Twins t = run_twins({}, {}, 30000, 1);
    BOOST_TEST_MESSAGE("200 discs, sorted, default Mixture: first differing step "
                       << t.first_difference << " (worst difference then " << t.difference_at_first
                       << "), at step 30000 " << t.final_difference << ", same dense order " << t.same_order);
    // what the difference is: it starts at the last bit (a summation order, not
    // a different force law): below 1e-15 absolute at the first differing step
    if (t.first_difference > 0) BOOST_TEST(t.difference_at_first < 1e-15);
    BOOST_TEST(t.same_order);
    BOOST_TEST(t.first_difference == -1);  // bitwise
}
