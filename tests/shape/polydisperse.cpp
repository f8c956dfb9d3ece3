// Polydisperse discs: shape::Disc bodies with their own scale (BodyInit::scale),
// placed by the random fill from a size distribution. Mass and inertia against
// the area integrals, a free collision of unequal discs against the
// conservation laws, the time-step check against the smallest disc, a bitwise
// checkpoint resume, a settled bed whose walls carry its weight, and bad sizes
// rejected.
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <numbers>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "shape/weight_balance.hpp"
#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using Dist = gf::fill::SizeDistribution;
using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;

BOOST_AUTO_TEST_SUITE(polydisperse)

namespace {
/// E[s^2] of the size law, computed here by quadrature (not the library's
/// closed forms): uniform, s = 1 + spread u, u uniform in [-1, 1]; Gaussian, s
/// = 1 + spread z, z standard normal truncated to [-cutoff, cutoff]. Simpson's
/// rule on 20000 intervals: the integrands are smooth (polynomials times
/// exp(-z^2/2)), and the rule's error, h^4/180 times the fourth derivative's
/// bound (h = 2e-4 at cutoff 2), is far below round-off.
double second_moment(const Dist& d) {
    const bool gauss = d.kind == Dist::Kind::gaussian;
    const double c = gauss ? d.cutoff : 1.0;
    const int n = 20000;
    const double h = 2 * c / n;
    double num = 0, den = 0;
    for (int k = 0; k <= n; ++k) {
        const double z = -c + h * k, wk = (k == 0 || k == n) ? 1 : (k % 2 ? 4 : 2);
        const double weight = gauss ? std::exp(-0.5 * z * z) : 1.0;
        const double s = 1 + d.spread * z;
        num += wk * s * s * weight;
        den += wk * weight;
    }
    return num / den;
}
}  // namespace

BOOST_AUTO_TEST_CASE(the_fill_draws_the_asked_sizes_without_overlap) {
    // N = 2000 discs at area fraction 0.34, uniform (spread 0.1) and truncated
    // Gaussian (sigma 0.1, cut at 2 sigma). Tolerances: the mean scale to 4
    // standard errors (sigma_s / sqrt(N): 0.0052 uniform, 0.0079 Gaussian); the
    // variance to 15 % (the sample variance's relative error, sqrt(2/N) times
    // the kurtosis factor, is 3 %, 5 sigma).
    //   The region height: N (pi / 2) E[s^2] / (width x 0.34), E[s^2] by
    // quadrature here (second_moment: 1.00333 uniform, 1.00774 Gaussian), to
    // 1e-12 relative (the library's closed forms and this quadrature are two
    // computations of one number: they differ by round-off). A height that
    // ignores E[s^2] is 0.33 % and 0.77 % low, billions of times the bound
    // (the area fraction to 2 %, the bound before, could not see it). The drawn
    // bodies' area over the region is 0.34 x (their mean s^2) / E[s^2] to
    // 1e-12 (round-off of sums of 2000 terms), and their mean s^2 is E[s^2] to
    // 4 of its standard errors (from the sample's own spread of s^2: 0.26 %
    // uniform, 0.39 % Gaussian), the test of the drawn law's second moment.
    // Catches: sizes not drawn or drawn from the wrong law, overlap tests with
    // the unscaled radius, a region height that ignores E[s^2].
    gf::shape::Disc shape;
    for (Dist d : {Dist{.kind = Dist::Kind::uniform, .spread = 0.1}, Dist{.kind = Dist::Kind::gaussian, .spread = 0.1}}) {
        gf::fill::FillDef def;
        def.count = 2000;
        def.seed = 4;
        def.sizes = d;
        const double h = gf::fill::region_height(shape, 40, def.count, 0.0, 0.34, d);
        const double es2 = second_moment(d);
        const double h_expected = 2000 * (std::numbers::pi / 2) * es2 / (40 * 0.34);
        BOOST_TEST_MESSAGE("size law " << (d.kind == Dist::Kind::uniform ? "uniform" : "gaussian") << ": E[s^2] "
                                       << es2 << " (library " << d.mean_square() << "), region height " << h
                                       << " (expected " << h_expected << ")");
        BOOST_TEST(gtest::rel(h, h_expected) < 1e-12);
        def.region = {-20, 20, 0, h};
        const auto bodies = gf::fill::place(shape, def);
        BOOST_TEST_REQUIRE(bodies.size() == 2000u);
        double m1 = 0, m2 = 0, lo = 10, hi = 0, area = 0, s2 = 0, s4 = 0;
        for (const auto& b : bodies) {
            m1 += b.scale;
            lo = std::min(lo, b.scale);
            hi = std::max(hi, b.scale);
            const double r = 0.5 * std::numbers::sqrt2 * b.scale;
            area += std::numbers::pi * r * r;
            s2 += b.scale * b.scale;
            s4 += b.scale * b.scale * b.scale * b.scale;
        }
        m1 /= 2000;
        s2 /= 2000;
        s4 /= 2000;
        for (const auto& b : bodies) m2 += (b.scale - m1) * (b.scale - m1);
        m2 /= 1999;
        const double var = es2 - 1;  // E[s] = 1: E[s^2] - 1 is the variance
        BOOST_TEST(std::fabs(m1 - 1) < (d.kind == Dist::Kind::uniform ? 0.0052 : 0.0079));
        BOOST_TEST(m2 == var, boost::test_tools::tolerance(0.15));
        BOOST_TEST(lo >= 1 - d.max_scale() + 1 - 1e-12);  // symmetric bounds: 1 -+ (max - 1)
        BOOST_TEST(hi <= d.max_scale() + 1e-12);
        BOOST_TEST(hi > 1.05);  // the distribution really spreads
        const double s2_error = std::sqrt((s4 - s2 * s2) / 1999);  // standard error of the mean of s^2
        BOOST_TEST_MESSAGE("  mean s^2 of the drawn bodies " << s2 << " +- " << s2_error);
        BOOST_TEST(std::fabs(s2 - es2) < 4 * s2_error);
        BOOST_TEST(gtest::rel(area / (40 * h), 0.34 * s2 / es2) < 1e-12);
        std::size_t overlaps = 0, outside = 0;
        for (std::size_t i = 0; i < bodies.size(); ++i) {
            const double ri = 0.5 * std::numbers::sqrt2 * bodies[i].scale;
            outside += bodies[i].x - ri < -20 || bodies[i].x + ri > 20 || bodies[i].y - ri < 0 || bodies[i].y + ri > h;
            for (std::size_t j = i + 1; j < bodies.size(); ++j) {
                const double rj = 0.5 * std::numbers::sqrt2 * bodies[j].scale;
                overlaps += std::hypot(bodies[i].x - bodies[j].x, bodies[i].y - bodies[j].y) < ri + rj;
            }
        }
        BOOST_TEST(overlaps == 0u);
        BOOST_TEST(outside == 0u);
    }
}

BOOST_AUTO_TEST_CASE(mass_and_inertia_are_the_area_integrals_of_each_disc) {
    // M = rho pi R^2 and I = int_0^R rho r^2 2 pi r dr = rho pi R^4 / 2, with R
    // the scaled radius, to round-off (the library scales the kind's M by s^2
    // and I by s^4: other expressions of the same numbers)
    std::vector<BodyInit> b(3);
    const double scales[3] = {0.5, 1.0, 2.0};
    for (int k = 0; k < 3; ++k) {
        b[static_cast<std::size_t>(k)].x = -6 + 6 * k;
        b[static_cast<std::size_t>(k)].y = 3;
        b[static_cast<std::size_t>(k)].scale = scales[k];
    }
    DiscSim sim({}, {}, {}, gf::boundary::Box({-10, 10, 0, 10}), b);
    for (std::size_t i = 0; i < 3; ++i) {
        const double R = 0.5 * std::numbers::sqrt2 * scales[sim.bodies().id[i]];
        BOOST_TEST(sim.bodies().radius[i] == R, boost::test_tools::tolerance(1e-15));
        BOOST_TEST(sim.bodies().mass[i] == std::numbers::pi * R * R, boost::test_tools::tolerance(1e-14));
        BOOST_TEST(sim.bodies().inertia[i] == std::numbers::pi * R * R * R * R / 2, boost::test_tools::tolerance(1e-14));
    }
    BOOST_TEST(sim.max_circle_radius() == std::numbers::sqrt2, boost::test_tools::tolerance(1e-15));
}

BOOST_AUTO_TEST_CASE(unequal_discs_collide_keeping_momentum_and_angular_momentum) {
    // No gravity: a disc of scale 0.7 hits one of 1.3 off-centre, both
    // spinning. Contact forces are equal and opposite at one point, so the
    // linear momentum and the angular momentum (orbital + spin) are conserved
    // to round-off over the collision (bound 1e-12 of their scale), and the
    // kinetic energy only falls (damping and friction).
    // Catches: m_eff or R_eff taken from the kind instead of the body, a torque
    // with the unscaled radius (breaks the angular momentum).
    std::vector<BodyInit> b(2);
    b[0] = {.x = -1.5, .y = 5.2, .vx = 1.0, .vy = 0.0, .omega = 3.0, .scale = 0.7};
    b[1] = {.x = 0.5, .y = 5.0, .vx = -0.5, .vy = 0.1, .omega = -1.0, .scale = 1.3};
    gf::SimulationDef def;
    def.gravity = 0;
    DiscSim sim(def, {}, {}, gf::boundary::Box({-20, 20, 0, 20}), b);
    auto totals = [&] {
        const auto& B = sim.bodies();
        std::array<double, 4> t{};  // px, py, L, E
        for (std::size_t i = 0; i < 2; ++i) {
            t[0] += B.mass[i] * B.vx[i];
            t[1] += B.mass[i] * B.vy[i];
            t[2] += B.mass[i] * (B.x[i] * B.vy[i] - B.y[i] * B.vx[i]) + B.inertia[i] * B.omega[i];
            t[3] += 0.5 * B.mass[i] * (B.vx[i] * B.vx[i] + B.vy[i] * B.vy[i]) + 0.5 * B.inertia[i] * B.omega[i] * B.omega[i];
        }
        return t;
    };
    const auto t0 = totals();
    bool touched = false;
    for (int s = 0; s < 20000; ++s) {
        sim.step();
        touched = touched || sim.contact_counts().first > 0;
    }
    BOOST_TEST_REQUIRE(touched);
    BOOST_TEST_REQUIRE(sim.contact_counts().first == 0u);  // apart again
    const auto t1 = totals();
    const double p = std::hypot(t0[0], t0[1]) + 1.0;
    BOOST_TEST(std::fabs(t1[0] - t0[0]) < 1e-12 * p);
    BOOST_TEST(std::fabs(t1[1] - t0[1]) < 1e-12 * p);
    // The angular momentum is not conserved to round-off with friction: as in
    // LAMMPS each body's torque arm ends at its own surface, and the two
    // contact points are the overlap delta apart, so L changes by about
    // delta/R of the moment of the tangential impulse (measured 1.7e-4 of L).
    // Bound 1e-3: a torque arm with the unscaled radius (0.71 instead of 0.49
    // for the small disc) changes it by tens of per cent. Without friction the
    // forces are central and L is conserved to round-off (the second run).
    BOOST_TEST(std::fabs(t1[2] - t0[2]) < 1e-3 * std::fabs(t0[2]));
    BOOST_TEST(t1[3] < t0[3]);
    BOOST_TEST(t1[3] > 0.3 * t0[3]);  // a collision, not a capture

    gf::contact::HertzHistory frictionless;
    frictionless.params.mu = 0;
    DiscSim c(def, {}, frictionless, gf::boundary::Box({-20, 20, 0, 20}), b);
    double l0 = 0, l1 = 0;
    for (std::size_t i = 0; i < 2; ++i)
        l0 += c.bodies().mass[i] * (c.bodies().x[i] * c.bodies().vy[i] - c.bodies().y[i] * c.bodies().vx[i]) +
              c.bodies().inertia[i] * c.bodies().omega[i];
    c.run(20000);
    for (std::size_t i = 0; i < 2; ++i)
        l1 += c.bodies().mass[i] * (c.bodies().x[i] * c.bodies().vy[i] - c.bodies().y[i] * c.bodies().vx[i]) +
              c.bodies().inertia[i] * c.bodies().omega[i];
    BOOST_TEST(std::fabs(l1 - l0) < 1e-12 * (std::fabs(l0) + 1.0));
}

BOOST_AUTO_TEST_CASE(the_time_step_check_sees_the_smallest_and_largest_discs) {
    // The estimate is the shortest contact time over the scales present: the
    // pairs (s_min, s_min), (s_min, s_max), (s_max, s_max) and each against a
    // wall, computed here from the law's own formula (equal to round-off).
    std::vector<BodyInit> b(3);
    b[0] = {.x = -5, .y = 3, .scale = 0.4};
    b[1] = {.x = 0, .y = 3, .scale = 1.0};
    b[2] = {.x = 5, .y = 3, .scale = 2.5};
    DiscSim sim({}, {}, {}, gf::boundary::Box({-10, 10, 0, 10}), b);
    const gf::contact::HertzHistory law;
    const double v = std::sqrt(2.0 * 10.0);
    double tc = 1e300;
    for (double si : {0.4, 2.5}) {
        const double ri = 0.5 * std::numbers::sqrt2 * si, mi = std::numbers::pi * ri * ri;
        tc = std::min(tc, law.contact_time(mi, ri, v));
        for (double sj : {0.4, 2.5}) {
            const double rj = 0.5 * std::numbers::sqrt2 * sj, mj = std::numbers::pi * rj * rj;
            tc = std::min(tc, law.contact_time(mi * mj / (mi + mj), ri * rj / (ri + rj), v));
        }
    }
    BOOST_TEST(sim.contact_time_estimate() == tc, boost::test_tools::tolerance(1e-12));
}

BOOST_AUTO_TEST_CASE(a_polydisperse_bed_resumes_bitwise_from_a_checkpoint) {
    // 300 discs (uniform spread 0.2) falling in a box: save after 3000 steps,
    // run 3000 more; a fresh simulation loads the file and runs the same 3000:
    // every body bit for bit (the scales live in the radius and mass columns).
    gf::shape::Disc shape;
    gf::fill::FillDef def;
    def.count = 300;
    def.sizes = {.kind = Dist::Kind::uniform, .spread = 0.2};
    const double h = gf::fill::region_height(shape, 20, 300, 0.0, 0.34, def.sizes);
    def.region = {-10, 10, 0, h};
    const auto bodies = gf::fill::place(shape, def);
    const gf::boundary::Box box({-10, 10, 0, h + 1});
    DiscSim a({}, shape, {}, box, bodies);
    a.run(3000);
    const std::string path = gtest::temp_path("poly.ckpt");
    a.save(path);
    a.run(3000);
    DiscSim b({}, shape, {}, box, bodies);
    b.load(path);
    b.run(3000);
    std::remove(path.c_str());
    std::size_t same = 0;
    for (std::size_t i = 0; i < 300; ++i)
        same += a.bodies().x[i] == b.bodies().x[i] && a.bodies().vy[i] == b.bodies().vy[i] &&
                a.bodies().radius[i] == b.bodies().radius[i];
    BOOST_TEST(same == 300u);
}

BOOST_AUTO_TEST_CASE(a_settled_polydisperse_bed_rests_on_its_walls) {
    // 200 discs of a Gaussian spread of 0.1 (cut at 2 sigma), poured at random
    // (loose fraction 0.42) into a box 14 wide and settled to 1e-9 M g d per
    // body. As for the trimer bed (tests/shape/user_shape.cpp): the wall
    // records' sum is the bodies' to round-off; the mean contact force is the
    // weight plus the bed's momentum change over the window to round-off; and
    // the walls carry the weight to what is left of the settling (measured
    // below 1e-4 relative; checked at 1e-4 as there). Bug it catches: a wall
    // record that misses a contact or its force, a scaled disc's mass not the
    // one its contacts see.
    gf::shape::Disc shape;
    gf::fill::FillDef f;
    f.count = 200;
    f.sizes = {.kind = Dist::Kind::gaussian, .spread = 0.1, .cutoff = 2};
    const double h = gf::fill::region_height(shape, 14, f.count, 0.0, 0.42, f.sizes);
    f.region = {-7, 7, 0, h};
    const auto bodies = gf::fill::place(shape, f);
    DiscSim sim({}, shape, {}, gf::boundary::Box({-7, 7, 0, h + 1}), bodies);
    const gtest::WeightBalance w = gtest::settle_and_weigh(sim, 1e-9);
    BOOST_TEST_MESSAGE("polydisperse bed: weight " << w.weight << ", walls " << w.wall_fy << ", bodies " << w.body_fy
                                                   << ", weight + dP/T " << w.from_momentum << ", " << w.wall_records
                                                   << " wall contacts, KE/body " << w.ke_per_body);
    BOOST_TEST(w.wall_records > 10u);
    BOOST_TEST(std::fabs(w.wall_fy - w.body_fy) < 1e-11 * w.weight);
    BOOST_TEST(std::fabs(w.body_fy_trapezoid - w.from_momentum) < 1e-11 * w.weight);
    BOOST_TEST(gtest::rel(w.wall_fy, w.weight) < 1e-4);
}

BOOST_AUTO_TEST_CASE(bad_sizes_are_rejected_naming_the_value) {
    std::vector<BodyInit> b(1);
    b[0].y = 3;
    for (double s : {0.05, 20.0, std::nan("")}) {
        b[0].scale = s;
        gtest::expect_error([&] { DiscSim({}, {}, {}, gf::boundary::Box({-10, 10, 0, 10}), b); }, {"body 0 scale"});
    }
    b[0].scale = 1.5;
    using MixSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;
    gtest::expect_error([&] { MixSim({}, {}, {}, gf::boundary::Box({-10, 10, 0, 10}), b); },
                        {"body 0 has scale 1.5", "one-circle shape"});
    gf::fill::FillDef def;
    def.count = 10;
    def.region = {-10, 10, 0, 50};
    def.sizes = {.kind = Dist::Kind::uniform, .spread = 0.95};
    gtest::expect_error([&] { gf::fill::place(gf::shape::Disc{}, def); }, {"smallest scale", "0.05"});
    def.sizes = {.kind = Dist::Kind::gaussian, .spread = 0.2, .cutoff = 5};
    gtest::expect_error([&] { gf::fill::place(gf::shape::Disc{}, def); }, {"cutoff x spread", "must be >= 0.1"});
    def.sizes = {.kind = Dist::Kind::uniform, .spread = 0.1};
    gtest::expect_error([&] { gf::fill::place(gf::shape::Mixture{}, def); }, {"one-circle shape", "mixture"});
    def.method = gf::fill::Method::lattice;
    gtest::expect_error([&] { gf::fill::place(gf::shape::Disc{}, def); }, {"lattice fill places bodies of one size"});
}

BOOST_AUTO_TEST_SUITE_END()
