// contact::HookeHistory's tangential force (include/grainflow/contact/hertz_history.hpp:
// the spring xi, F_t = -(K_t xi + m_eff gamma_t v_t), the Coulomb cap at
// mu |F_n| with the spring rescaled) against an integration written here.
//
// A disc rests on a flat incline (a one-segment boundary of the test) at the
// static overlap of the normal load, at rest: gravity gives a constant normal
// load M g cos(theta) and a constant tangential drive M g sin(theta). The
// contact point starts at rest, so the spring loads from zero; it overshoots
// (an underdamped tangential oscillation, gamma_t = 200) towards the rolling
// value F_t = -M g sin(theta) / 3 (a uniform disc, I = M R^2 / 2), and slips
// where it reaches mu F_n. Three slopes: tan(theta) = 0.6 sticks throughout,
// 1.0 sticks, slips at mu F_n, sticks again and rolls, 2.0 (beyond 3 mu: no
// rolling is possible) sticks, then slides for good.
//
// The reference integrates the disc's motion along the slope (u, spin w) and
// the spring xi (along the slope) with its own explicit scheme, the law
// written out from docs/physics.md ("Contact law"), not the library's
// kinematics() or force(). Part of test_contact (the module is defined in
// hertz_history.cpp); its own suite.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string_view>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/geometry/segment.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;

BOOST_AUTO_TEST_SUITE(hooke_tangential)

namespace {

// the study's disc (docs/physics.md, "Bodies"): mass pi/2, inertia pi/8 = M R^2 / 2
const double M = std::numbers::pi / 2, R = std::numbers::sqrt2 / 2, I = std::numbers::pi / 8;
// the law's parameters: the study's K_n, K_t, gamma_n, mu; gamma_t lowered
// from 1000 to 200 so that the spring's oscillation overshoots enough to slip
// (at 1000 the stick oscillation, damping ratio 0.69, overshoots by 5 %)
constexpr double K_n = 2.0e6, K_t = 2.45e6, gamma_n = 1000, gamma_t = 200, mu = 0.5;

gf::contact::HookeHistory law() {
    gf::contact::HookeHistory l;
    l.params.k_n = K_n;
    l.params.k_t = K_t;
    l.params.gamma_n = gamma_n;
    l.params.gamma_t = gamma_t;
    l.params.mu = mu;
    return l;
}

/// One wall: a segment through the origin, descending to the right at angle
/// theta; its direction down the slope s = (cos, -sin), its normal to the
/// upper side n = (sin, cos).
struct Incline {
    static constexpr std::string_view name = "incline";
    static constexpr bool has_exits = false;
    std::vector<gf::geometry::Segment> segs;
    explicit Incline(double theta) {
        gf::geometry::Segment s;
        s.x0 = -10 * std::cos(theta);
        s.y0 = 10 * std::sin(theta);
        s.x1 = 10 * std::cos(theta);
        s.y1 = -10 * std::sin(theta);
        segs.push_back(s);
    }
    const std::vector<gf::geometry::Segment>& segments() const { return segs; }
    gf::boundary::Rect container() const { return {-20, 20, -20, 20}; }
    void validate(double) const {}
    void open() {}
    bool is_open() const { return false; }
    int orifice_count() const { return 0; }
    bool circle_outside(double, double, double) const { return false; }
    int orifice_of(double, double) const { return -1; }
    bool escaped(double, double) const { return false; }
};

/// A run's history, one entry per step (at t = dt, 2 dt, ...): the
/// tangential force along s, the spring along s, and whether the step was at
/// the Coulomb limit; the final velocity along s and spin.
struct History {
    std::vector<double> ft, xi;
    std::vector<bool> slip;
    double u = 0, w = 0;
    double fn_err = 0;        ///< library only: max |F_n - M g cos| / (M g cos)
    double coulomb = 0;       ///< library only: max |F_t| / (mu |F_n|)
    int not_one_contact = 0;  ///< library only: steps whose disc did not touch the incline alone
};

/// The reference: along the slope, M u' = M g sin + F_t, I w' = R F_t (the
/// contact point at -R n: torque (-R n) x (F_t s) = R F_t), the contact
/// point's velocity v_t = u + R w, xi' = v_t while |K_t xi + M gamma_t v_t|
/// < mu F_n; at the limit F_t = -mu F_n sign and xi is the spring that gives
/// it, (-F_t - M gamma_t v_t) / K_t (m_eff = M for a wall). F_n = M g cos:
/// the disc starts at the static overlap at rest and moves along a flat wall,
/// so its overlap does not change. Symplectic Euler of step dt / sub (the
/// spring first, then the velocities with the new force), sampled every sub
/// steps; first order, its error sub times below the library's.
History reference(double theta, double dt, int steps, int sub) {
    const double g = 1, fn = M * g * std::cos(theta), cap = mu * fn, h = dt / sub;
    History r;
    double u = 0, w = 0, xi = 0;
    for (int n = 0; n < steps; ++n) {
        double ft = 0;
        bool slip = false;
        for (int k = 0; k < sub; ++k) {
            const double vt = u + R * w;
            xi += vt * h;
            ft = -(K_t * xi + M * gamma_t * vt);
            slip = std::fabs(ft) > cap;
            if (slip) {
                ft = std::copysign(cap, ft);
                xi = (-ft - M * gamma_t * vt) / K_t;
            }
            u += h * (g * std::sin(theta) + ft / M);
            w += h * R * ft / I;
        }
        r.ft.push_back(ft);
        r.xi.push_back(xi);
        r.slip.push_back(slip);
    }
    r.u = u;
    r.w = w;
    return r;
}

/// The library: the disc at rest on the incline at the static overlap
/// M g cos / K_n, its contact point at the origin; F from the body's contact
/// force (the incline is its only contact), xi from the contact record.
History library(double theta, double dt, int steps) {
    const double s[2] = {std::cos(theta), -std::sin(theta)}, nrm[2] = {std::sin(theta), std::cos(theta)};
    const double fn0 = M * std::cos(theta), delta = fn0 / K_n;
    std::vector<gf::BodyInit> b(1);
    b[0].x = (R - delta) * nrm[0];
    b[0].y = (R - delta) * nrm[1];
    gf::SimulationDef def;
    def.dt = dt;
    def.impact_speed = 1;
    gf::Simulation<gf::shape::Disc, gf::contact::HookeHistory, Incline> sim(def, {}, law(), Incline(theta), b);
    sim.keep_contact_records(true);
    History r;
    for (int n = 0; n < steps; ++n) {
        sim.step();
        const auto& B = sim.bodies();
        const double ft = B.fx[0] * s[0] + B.fy[0] * s[1], fn = B.fx[0] * nrm[0] + B.fy[0] * nrm[1];
        const auto view = sim.contacts();
        if (view.touching_count() != 1) ++r.not_one_contact;
        double xi = 0;
        for (std::size_t k = 0; k < view.size(); ++k)
            if (view[k].touching) {
                const auto hist = view.history(k);
                xi = hist[0] * s[0] + hist[1] * s[1];
            }
        r.ft.push_back(ft);
        r.xi.push_back(xi);
        r.slip.push_back(std::fabs(ft) >= mu * std::fabs(fn) * (1 - 1e-12));
        r.fn_err = std::max(r.fn_err, gtest::rel(fn, fn0));
        r.coulomb = std::max(r.coulomb, std::fabs(ft) / (mu * std::fabs(fn)));  // |F_t| / (mu |F_n|), the Coulomb ratio
    }
    const auto& B = sim.bodies();
    r.u = B.vx[0] * s[0] + B.vy[0] * s[1];
    r.w = B.omega[0];
    return r;
}

/// First step at the limit, or -1.
int first_slip(const History& h) {
    const auto it = std::find(h.slip.begin(), h.slip.end(), true);
    return it == h.slip.end() ? -1 : static_cast<int>(it - h.slip.begin());
}
int slip_count(const History& h) { return static_cast<int>(std::count(h.slip.begin(), h.slip.end(), true)); }

}  // namespace

// dt = 1e-6: 2900 steps per period of the tangential oscillation (2 pi
// sqrt(m* / K_t), m* = M / 3 the contact point's inertia for a rolling disc),
// 50000 steps (0.05 time units: 15 e-folds of its decay at rate 3 gamma_t / 2,
// so the rolling value is reached to about 3e-7). The reference's step is
// dt / 100.
//
// What it asserts, per slope; the tolerances with the values measured (this
// build) in brackets:
//  * F_n stays at M g cos(theta) (the normal part is decoupled on a flat
//    wall, which the reference assumes): 1e-7 relative (9.5e-9: the overlap,
//    6e-7, is the difference of positions of order 1 and of the closest point
//    on a segment 20 long, whose rounding, 1e-15, is 1e-9 to 1e-8 of it);
//  * the Coulomb bound |F_t| <= mu |F_n| at every step, to the rounding of
//    the rescaling F_t *= mu |F_n| / |F_t| (1 + 1e-12; reached: 1 for the
//    slopes that slip, 0.67 for tan = 0.6);
//  * the slip: the first step at the limit within 3 steps of the
//    reference's (equal: steps 1011 and 530) and the number of steps at it
//    within 5 (443 against 442, 49470 against 49470; none for tan = 0.6):
//    the limit is entered and left inside a step, first order in dt;
//  * F_t and xi of every step against the reference's at the same time, as
//    fractions of the Coulomb force mu F_n and of the spring at it mu F_n /
//    K_t: 1e-3 (3.9e-4 and 1.8e-4: the increment xi += v_t dt uses the
//    half-step velocity, first order, dt over the oscillation's period is
//    3.4e-4);
//  * the end: rolling (tan 0.6 and 1.0) at F_t = -M g sin / 3 and xi =
//    M g sin / (3 K_t), closed forms, no integrator: 3e-6 relative (3.0e-7,
//    the oscillation's residual after 15 e-folds); sliding (tan 2.0) at F_t =
//    -mu F_n: 1e-7 (7.6e-11, F_n's own rounding); the final velocity along
//    the slope and R w against the reference's, as fractions of g sin T:
//    5e-6 (4.4e-7 and 8.7e-7 sliding, 3e-11 rolling).
//
// Bugs it catches: no Coulomb cap or a cap at another mu (the bound, the slip
// steps); the spring not rescaled at the limit (xi keeps growing while
// sliding: F_t after the slip, the time back to stick), or rescaled without
// the damping part; K_t, gamma_t or m_eff wrong in F_t (the oscillation's
// frequency and decay: the force history; K_t also the rolling xi); the
// rolling term R w with the wrong sign or the torque's arm (v_t, the rolling
// value F_t = -M g sin / 3 needs I = M R^2 / 2 and the arm R).
BOOST_AUTO_TEST_CASE(spring_stick_slip_on_an_incline_matches_reference) {
    const double dt = 1e-6;
    const int steps = 50000, sub = 100;
    for (const double slope : {0.6, 1.0, 2.0}) {
        const double theta = std::atan(slope);
        const History lib = library(theta, dt, steps);
        const History ref = reference(theta, dt, steps, sub);
        const double fn = M * std::cos(theta), cap = mu * fn, xi_cap = cap / K_t;
        double ft_err = 0, xi_err = 0;
        for (std::size_t n = 0; n < lib.ft.size(); ++n) {
            ft_err = std::max(ft_err, std::fabs(lib.ft[n] - ref.ft[n]) / cap);
            xi_err = std::max(xi_err, std::fabs(lib.xi[n] - ref.xi[n]) / xi_cap);
        }
        const double roll = M * std::sin(theta) / 3;          // |F_t| of rolling
        const double v_scale = std::sin(theta) * steps * dt;  // g sin T, the velocity's scale
        const double u_err = std::fabs(lib.u - ref.u) / v_scale, w_err = std::fabs(lib.w - ref.w) * R / v_scale;
        BOOST_TEST_MESSAGE("tan(theta) = " << slope << ": F_n error " << lib.fn_err << ", max |F_t|/(mu F_n) "
                                           << lib.coulomb << "; first slip step " << first_slip(lib) << " (reference "
                                           << first_slip(ref) << "), steps at the limit " << slip_count(lib)
                                           << " (reference " << slip_count(ref) << "); F_t error " << ft_err
                                           << " of mu F_n, xi error " << xi_err << " of mu F_n / K_t; end F_t "
                                           << lib.ft.back() << " (rolling " << -roll << ", limit " << -cap << "), xi "
                                           << lib.xi.back() << ", u " << lib.u << " (reference " << ref.u << ", error "
                                           << u_err << "), R w error " << w_err);
        if (slope < 1.5)
            BOOST_TEST_MESSAGE("  rolling at the end: F_t " << gtest::rel(-lib.ft.back(), roll) << ", xi "
                                                            << gtest::rel(lib.xi.back(), roll / K_t)
                                                            << " from the closed forms");
        else
            BOOST_TEST_MESSAGE("  sliding at the end: F_t " << gtest::rel(-lib.ft.back(), cap) << " from mu F_n");
        BOOST_TEST_CONTEXT("tan(theta) = " << slope) {
            BOOST_TEST(lib.not_one_contact == 0);  // the incline is the disc's only contact, at every step
            BOOST_TEST(lib.fn_err < 1e-7);
            BOOST_TEST(lib.coulomb <= 1 + 1e-12);
            BOOST_TEST(std::abs(first_slip(lib) - first_slip(ref)) <= 3);
            BOOST_TEST(std::abs(slip_count(lib) - slip_count(ref)) <= 5);
            BOOST_TEST(ft_err < 1e-3);
            BOOST_TEST(xi_err < 1e-3);
            BOOST_TEST(u_err < 5e-6);
            BOOST_TEST(w_err < 5e-6);
            if (slope < 1.5) {
                BOOST_TEST(gtest::rel(-lib.ft.back(), roll) < 3e-6);
                BOOST_TEST(gtest::rel(lib.xi.back(), roll / K_t) < 3e-6);
            } else {
                BOOST_TEST(gtest::rel(-lib.ft.back(), cap) < 1e-7);
            }
        }
    }
}

BOOST_AUTO_TEST_SUITE_END()
