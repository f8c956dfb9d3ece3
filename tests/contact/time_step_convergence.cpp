// Convergence of a collision's outcome with the time step (issue 17; the
// sweep itself is benchmarks/work_precision.cpp, docs/accuracy.md). Two discs
// (diameter sqrt 2, the study's law) meet in free space at relative speed 1;
// the restitution coefficient and the rebound spin are compared with a run
// at dt = 1e-6. What is checked, from the measured behaviour:
//  * the dt = 1e-6 reference is converged far below the errors tested;
//  * with the study's damping the restitution error at dt = 1e-4 is small,
//    and it is of first order in dt (halving dt halves it): the viscous force
//    is evaluated with the half-step velocity (velocity Verlet as LAMMPS), an
//    O(dt) error in a force;
//  * without damping the error is of second order (halving dt quarters it).
// The outcome of one collision depends on where in a step the contact begins
// and ends; each dt is run at 8 phases of the first touch (shifted by j/8 of a
// step) and the order is read from the mean over the phases.
// Linked into test_contact (the module is defined in hertz_history.cpp).
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;

namespace {

using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;

struct Outcome {
    double restitution = 0;  ///< -(v_rel . n after) / (v_rel . n before), n the line of centres
    double spin = 0;         ///< spin of disc 0 after the collision
};

/// Two discs meeting at relative speed 1 along x, the line of centres at the
/// first touch at `angle` to x, the touch at t = 0.02 + shift dt; run until
/// the contact has ended and 0.02 more time units have passed.
Outcome collide(double dt, double angle, double shift, double gamma) {
    gf::SimulationDef def;
    def.dt = dt;
    def.gravity = 0;
    def.impact_speed = 1;
    gf::contact::HertzHistory law;
    law.params.gamma_n = gamma;
    law.params.gamma_t = gamma;
    const double R = std::numbers::sqrt2 / 2, gap = 0.02 + shift * dt;
    std::vector<gf::BodyInit> b(2);
    b[0].x = -(R * std::cos(angle) + gap / 2);
    b[0].y = -R * std::sin(angle);
    b[0].vx = 0.5;
    b[1].x = -b[0].x;
    b[1].y = -b[0].y;
    b[1].vx = -0.5;
    DiscSim sim(def, {}, law, gf::boundary::Box({-10, 10, -10, 10}), b);
    // the discs move 0.03 in all, less than half the skin: no rebuild, so no
    // spatial sort reorders them after construction
    const std::size_t i0 = sim.index_of(0), i1 = sim.index_of(1);
    const auto after = static_cast<std::int64_t>(std::llround(0.02 / dt));
    std::int64_t last = -1;
    double vn_before = 0;
    for (std::int64_t s = 1;; ++s) {
        const gf::Bodies& B = sim.bodies();
        const double dx = B.x[i1] - B.x[i0], dy = B.y[i1] - B.y[i0], L = std::hypot(dx, dy);
        const double vn = ((B.vx[i1] - B.vx[i0]) * dx + (B.vy[i1] - B.vy[i0]) * dy) / L;
        sim.step();
        if (sim.contact_counts().first > 0) {
            if (last < 0) vn_before = vn;
            last = s;
        }
        if (last >= 0 && s - last >= after) break;
        BOOST_REQUIRE(sim.time() < 1.0);  // the contact lasts about 0.011
    }
    BOOST_REQUIRE(sim.rebuild_count() == 1);  // the construction's build only (see above)
    const gf::Bodies& B = sim.bodies();
    const double dx = B.x[i1] - B.x[i0], dy = B.y[i1] - B.y[i0], L = std::hypot(dx, dy);
    const double vn_after = ((B.vx[i1] - B.vx[i0]) * dx + (B.vy[i1] - B.vy[i0]) * dy) / L;
    return {-vn_after / vn_before, B.omega[i0]};
}

constexpr int phases = 8;

/// Mean over the contact phases of |quantity - reference| / |reference| (of
/// the mean quantity), and the largest single-phase error.
struct PhaseErrors {
    double mean_error = 0, worst = 0;
};
template <class Get>
PhaseErrors errors(double dt, double angle, double gamma, double reference, Get get) {
    PhaseErrors e;
    double mean = 0;
    for (int j = 0; j < phases; ++j) {
        const double v = get(collide(dt, angle, static_cast<double>(j) / phases, gamma));
        mean += v / phases;
        e.worst = std::max(e.worst, gtest::rel(v, reference));
    }
    e.mean_error = gtest::rel(mean, reference);
    return e;
}

const double study_gamma = 1000;

}  // namespace

BOOST_AUTO_TEST_SUITE(time_step_convergence)

BOOST_AUTO_TEST_CASE(restitution_converges_at_first_order_with_the_study_damping) {
    const auto restitution = [](const Outcome& o) { return o.restitution; };
    const double ref = collide(1e-6, 0, 0, study_gamma).restitution;
    const double ref_half = collide(5e-7, 0, 0, study_gamma).restitution;
    BOOST_TEST_MESSAGE("restitution at dt = 1e-6: " << ref << ", at 5e-7: " << ref_half);
    // a sane coefficient for the study's law at v = 1 (measured 0.8757)
    BOOST_TEST(ref > 0.8);
    BOOST_TEST(ref < 0.95);
    // the reference is converged: first order, its own error is about the
    // difference to dt = 5e-7 (measured 1.5e-7); 1e-6 leaves a factor 6 and
    // is 40 times below the dt = 1e-4 error checked next
    BOOST_TEST(gtest::rel(ref_half, ref) < 1e-6);

    const PhaseErrors e1 = errors(1e-4, 0, study_gamma, ref, restitution);
    const PhaseErrors e2 = errors(5e-5, 0, study_gamma, ref, restitution);
    BOOST_TEST_MESSAGE("restitution error, mean over phases / worst phase: dt = 1e-4 "
                       << e1.mean_error << " / " << e1.worst << ", dt = 5e-5 " << e2.mean_error << " / " << e2.worst);
    // dt = 1e-4 (the study's step, 108 steps per contact): every phase within
    // 4e-4 (measured worst 1.85e-4, mean 4.0e-5, and 1.9e-4 over 16 phases in
    // hertz_history.cpp); a factor 2 over the measured worst, so that another
    // grid of phases or a reordered force sum cannot fail it, while a change
    // that makes the integrator's error more than twice as large does
    BOOST_TEST(e1.worst < 4e-4);
    // first order: halving dt halves the mean error (measured ratio 1.65;
    // 2.0 from 5e-5 to 2.5e-5); [1.3, 2.8] holds a first-order error and
    // excludes a second-order one (4)
    const double ratio = e1.mean_error / e2.mean_error;
    BOOST_TEST_MESSAGE("ratio of the mean errors, dt = 1e-4 / 5e-5: " << ratio);
    BOOST_TEST(ratio > 1.3);
    BOOST_TEST(ratio < 2.8);
}

BOOST_AUTO_TEST_CASE(rebound_spin_converges_at_second_order_without_damping) {
    // oblique (line of centres at 30 degrees at the first touch), gamma_n =
    // gamma_t = 0: no force depends on the half-step velocity but through the
    // tangential spring's increment v_t dt, and velocity Verlet is of second order
    const double angle = std::numbers::pi / 6;
    const auto spin = [](const Outcome& o) { return o.spin; };
    const double ref = collide(1e-6, angle, 0, 0).spin;
    const double ref_half = collide(5e-7, angle, 0, 0).spin;
    BOOST_TEST_MESSAGE("undamped rebound spin at dt = 1e-6: " << ref << ", at 5e-7: " << ref_half);
    // second order: the reference's own error is about a third of its
    // difference to 5e-7 (measured 2.8e-9 between 1e-7 and 2e-7, so near
    // 1e-7 here); 1e-6 is 50 times below the dt = 5e-5 error used next
    BOOST_TEST(gtest::rel(ref_half, ref) < 1e-6);
    const PhaseErrors e1 = errors(1e-4, angle, 0, ref, spin);
    const PhaseErrors e2 = errors(5e-5, angle, 0, ref, spin);
    const double ratio = e1.mean_error / e2.mean_error;
    BOOST_TEST_MESSAGE("undamped spin error (mean over phases): dt = 1e-4 " << e1.mean_error << ", dt = 5e-5 "
                                                                             << e2.mean_error << ", ratio " << ratio);
    // second order: halving dt quarters the error (measured 4.10, and 4.04
    // from 5e-5 to 2.5e-5); [3, 5.5] holds a second-order error and excludes
    // a first-order one (2)
    BOOST_TEST(ratio > 3.0);
    BOOST_TEST(ratio < 5.5);
    // and it is small at the study's step (measured 2.4e-4): below 1e-3
    BOOST_TEST(e1.mean_error < 1e-3);
}

BOOST_AUTO_TEST_SUITE_END()
