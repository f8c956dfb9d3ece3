// Shape policies: mass, centre of mass and moment of inertia of shape::Disc,
// shape::Dumbbell and shape::Mixture's two kinds against an independent
// numerical area integral of the union of their circles (docs/physics.md, "Bodies"),
// what a Simulation stores per body, and the rejection of bad input.
#define BOOST_TEST_MODULE shape
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/shape/shape.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::BodyGeometry;
using gf::BodyInit;
using gf::BodyKind;

namespace {

constexpr double pi = std::numbers::pi;

/// Mass, centre of mass and inertia about the centre of mass of a uniform
/// lamina of areal density rho covering the union of the geometry's circles,
/// computed without any disc formula or parallel-axis theorem: midpoint rule on
/// `columns` strips in x; in each strip the union of the circles' chords
/// [y_c - s, y_c + s], s = sqrt(r^2 - (x - x_c)^2), is merged and integrated
/// exactly in y (length, y, y^2).
///
/// Accuracy: the integrands are smooth inside and behave like sqrt(distance)
/// at the strip ends, so the midpoint rule's error is O(h^1.5) relative
/// (h = strip width / diameter). With 2e5 strips across a body that is
/// (2e5)^-1.5 ~ 1e-8; the tests allow 1e-7 (measured: see the messages).
struct Lamina {
    double mass = 0, com_x = 0, com_y = 0, inertia = 0;
};
Lamina integrate_union(const BodyGeometry& g, double rho, int columns) {
    double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;
    for (int c = 0; c < g.n_circles; ++c) {
        const auto k = static_cast<std::size_t>(c);
        x_lo = std::min(x_lo, g.offset_x[k] - g.radius[k]);
        x_hi = std::max(x_hi, g.offset_x[k] + g.radius[k]);
    }
    const double h = (x_hi - x_lo) / columns;
    double area = 0, sx = 0, sy = 0, sr2 = 0;
    std::vector<std::pair<double, double>> chords;
    for (int i = 0; i < columns; ++i) {
        const double x = x_lo + (i + 0.5) * h;
        chords.clear();
        for (int c = 0; c < g.n_circles; ++c) {
            const auto k = static_cast<std::size_t>(c);
            const double dx = x - g.offset_x[k], r = g.radius[k];
            if (std::fabs(dx) >= r) continue;
            const double s = std::sqrt(r * r - dx * dx);
            chords.emplace_back(g.offset_y[k] - s, g.offset_y[k] + s);
        }
        std::sort(chords.begin(), chords.end());
        // merge overlapping chords, then integrate 1, y, x^2 + y^2 over each piece
        for (std::size_t p = 0; p < chords.size();) {
            double a = chords[p].first, b = chords[p].second;
            std::size_t q = p + 1;
            for (; q < chords.size() && chords[q].first <= b; ++q) b = std::max(b, chords[q].second);
            const double len = b - a;
            area += h * len;
            sx += h * x * len;
            sy += h * 0.5 * (b * b - a * a);
            sr2 += h * (x * x * len + (b * b * b - a * a * a) / 3.0);
            p = q;
        }
    }
    Lamina l;
    l.mass = rho * area;
    l.com_x = sx / area;
    l.com_y = sy / area;
    // inertia about the centre of mass: integral of |r|^2 minus area |com|^2
    l.inertia = rho * (sr2 - area * (l.com_x * l.com_x + l.com_y * l.com_y));
    return l;
}

constexpr int strips = 200000;
// The numerical integral's relative accuracy, O(strips^-1.5) ~ 1e-8 (above),
// with a factor 10 of margin.
constexpr double integral_tol = 1e-7;

/// Every check of one geometry against the lamina integral and the exact
/// circle bookkeeping; `what` names it in the messages.
void check_geometry(const BodyGeometry& g, double rho, const char* what) {
    const Lamina l = integrate_union(g, rho, strips);
    BOOST_TEST_MESSAGE(what << ": mass " << g.mass << " (integral " << l.mass << ", rel. diff "
                            << gtest::rel(g.mass, l.mass) << "), inertia " << g.inertia << " (integral " << l.inertia
                            << ", rel. diff " << gtest::rel(g.inertia, l.inertia) << ")");
    BOOST_TEST(gtest::rel(g.mass, l.mass) < integral_tol, what << " mass");
    BOOST_TEST(gtest::rel(g.inertia, l.inertia) < integral_tol, what << " inertia");
    // the integral's centre of mass: by the strips' symmetry about x = 0 and
    // y = 0 it vanishes up to the summation's round-off (1e-12 of the size)
    const double size = g.bounding_radius;
    BOOST_TEST(std::fabs(l.com_x) < 1e-12 * size, what << " com_x of the lamina " << l.com_x);
    BOOST_TEST(std::fabs(l.com_y) < 1e-12 * size, what << " com_y of the lamina " << l.com_y);
    // the body-frame origin is the centre of mass: sum over circles of
    // (circle mass = rho pi r^2) x offset is zero; the offsets are +-r exactly,
    // so the sum is exactly 0 (no round-off tolerance needed)
    double mx = 0, my = 0, bound = 0;
    for (int c = 0; c < g.n_circles; ++c) {
        const auto k = static_cast<std::size_t>(c);
        const double m = rho * pi * g.radius[k] * g.radius[k];
        mx += m * g.offset_x[k];
        my += m * g.offset_y[k];
        bound = std::max(bound, std::hypot(g.offset_x[k], g.offset_y[k]) + g.radius[k]);
    }
    BOOST_TEST(mx == 0.0, what << " sum m_c x_c = " << mx);
    BOOST_TEST(my == 0.0, what << " sum m_c y_c = " << my);
    // bounding radius: the smallest centred circle holding every circle (exact:
    // |offset| + r of values that are exact in binary or one rounding apart)
    BOOST_TEST(gtest::rel(g.bounding_radius, bound) < 1e-15, what << " bounding radius");
}

}  // namespace

BOOST_AUTO_TEST_CASE(default_disc_mass_pi_over_2_inertia_pi_over_8) {
    const BodyGeometry g = gf::shape::Disc{}.geometry(BodyKind::disc);
    BOOST_TEST(g.n_circles == 1);
    BOOST_TEST(g.offset_x[0] == 0.0);
    BOOST_TEST(g.offset_y[0] == 0.0);
    // radius sqrt(2)/2: one multiplication by 0.5 of the double sqrt(2), exact
    BOOST_TEST(g.radius[0] == std::numbers::sqrt2 / 2);
    // docs/physics.md's table: pi/2 and pi/8, up to a few roundings of r^2 = (sqrt 2/2)^2
    // (the double sqrt(2) squared is 2 to 2 ulp): 4 ulp relative
    BOOST_TEST(gtest::rel(g.mass, pi / 2) < 1e-15);
    BOOST_TEST(gtest::rel(g.inertia, pi / 8) < 1e-15);
    check_geometry(g, 1.0, "default disc");
}

BOOST_AUTO_TEST_CASE(default_dumbbell_mass_pi_over_2_inertia_3pi_over_16) {
    const BodyGeometry g = gf::shape::Dumbbell{}.geometry(BodyKind::dumbbell);
    BOOST_TEST(g.n_circles == 2);
    // circles of diameter 1 at +-1/2 along the body's x axis: exact in binary
    BOOST_TEST(g.offset_x[0] == -0.5);
    BOOST_TEST(g.offset_x[1] == 0.5);
    BOOST_TEST(g.offset_y[0] == 0.0);
    BOOST_TEST(g.offset_y[1] == 0.0);
    BOOST_TEST(g.radius[0] == 0.5);
    BOOST_TEST(g.radius[1] == 0.5);
    BOOST_TEST(g.bounding_radius == 1.0);
    // the circles touch: centre distance = diameter, exactly
    BOOST_TEST(g.offset_x[1] - g.offset_x[0] == g.radius[0] + g.radius[1]);
    // pi/2 and 3 pi/16: the powers of 2 make every product exact but the last
    // rounding of pi times them: 1 ulp relative, 2e-16; 1e-15 leaves margin
    BOOST_TEST(gtest::rel(g.mass, pi / 2) < 1e-15);
    BOOST_TEST(gtest::rel(g.inertia, 3 * pi / 16) < 1e-15);
    check_geometry(g, 1.0, "default dumbbell");
}

// The LAMMPS convention (DumbbellInertia::spheres): fix rigid/small sums a
// body of spheres, 2 m r^2/5 each about its centre. Against the closed form
// written here, 2 (2 m r^2/5 + m r^2) = 2.8 m r^2 = 7 pi/40 for the default
// (m = pi/4, r = 1/2); LAMMPS' own log of the same body printed 0.549779
// (runs/lammps_q, benchmarks/lammps/study_q.sh's check). Only the inertia
// changes: the mass, circles and bounding radius are the plane body's. Bug it
// catches: the option ignored (3 pi/16), the sphere's 2/5 applied to the
// parallel-axis term too (0.4 x 2 x 2 x m r^2 ... = 0.2 pi), a mass changed.
BOOST_AUTO_TEST_CASE(lammps_spheres_inertia_is_7pi_over_40_the_rest_unchanged) {
    gf::shape::DumbbellDef def;
    def.inertia = gf::shape::DumbbellInertia::spheres;
    const BodyGeometry s = gf::shape::dumbbell_geometry(def);
    const BodyGeometry p = gf::shape::dumbbell_geometry({});
    BOOST_TEST(gtest::rel(s.inertia, 7 * pi / 40) < 1e-15);  // a few roundings of pi r^2 (above)
    BOOST_TEST(std::fabs(s.inertia - 0.549779) < 5e-7);      // LAMMPS' printed digits
    BOOST_TEST(s.mass == p.mass);
    BOOST_TEST(s.n_circles == p.n_circles);
    BOOST_TEST(s.offset_x == p.offset_x);
    BOOST_TEST(s.radius == p.radius);
    BOOST_TEST(s.bounding_radius == p.bounding_radius);
    // at another size and density: 1.4 M r^2 (against the plane body's 1.5)
    gf::shape::DumbbellDef big;
    big.circle_diameter = 3.3;
    big.density = 0.4;
    big.inertia = gf::shape::DumbbellInertia::spheres;
    const BodyGeometry b = gf::shape::dumbbell_geometry(big);
    BOOST_TEST(gtest::rel(b.inertia, 1.4 * b.mass * 1.65 * 1.65) < 1e-15);
}

BOOST_AUTO_TEST_CASE(equal_areas_of_the_default_disc_and_dumbbell) {
    // the study's premise: a disc and a dumbbell have the same area (mass at rho = 1)
    const BodyGeometry d = gf::shape::Disc{}.geometry(BodyKind::disc);
    const BodyGeometry b = gf::shape::Dumbbell{}.geometry(BodyKind::dumbbell);
    BOOST_TEST(gtest::rel(d.mass, b.mass) < 1e-15);  // both pi/2 to an ulp or two (above)
}

BOOST_AUTO_TEST_CASE(non_default_definitions) {
    // a small dense disc and a large light dumbbell, and the reverse
    const std::vector<std::pair<double, double>> defs{{0.8, 2.5}, {3.3, 0.4}, {1.0, 1.0}};
    for (const auto& [diameter, rho] : defs) {
        gf::shape::DiscDef dd;
        dd.diameter = diameter;
        dd.density = rho;
        const BodyGeometry g = gf::shape::disc_geometry(dd);
        const double r = diameter / 2;
        // closed forms written here: M = rho pi r^2, I = M r^2 / 2 (a few roundings: 1e-15)
        BOOST_TEST(gtest::rel(g.mass, rho * pi * r * r) < 1e-15);
        BOOST_TEST(gtest::rel(g.inertia, rho * pi * r * r * r * r / 2) < 1e-15);
        BOOST_TEST(g.radius[0] == r);
        check_geometry(g, rho, "disc");

        gf::shape::DumbbellDef bd;
        bd.circle_diameter = diameter;
        bd.density = rho;
        const BodyGeometry h = gf::shape::dumbbell_geometry(bd);
        // two circles of radius r at +-r: M = 2 rho pi r^2 and
        // I = 2 (m r^2/2 + m r^2) = 3 m r^2 = (3/2) M r^2
        BOOST_TEST(gtest::rel(h.mass, 2 * rho * pi * r * r) < 1e-15);
        BOOST_TEST(gtest::rel(h.inertia, 1.5 * h.mass * r * r) < 1e-15);
        BOOST_TEST(h.offset_x[0] == -r);
        BOOST_TEST(h.offset_x[1] == r);
        BOOST_TEST(h.radius[0] == r);
        BOOST_TEST(h.radius[1] == r);
        check_geometry(h, rho, "dumbbell");
    }
}

BOOST_AUTO_TEST_CASE(mixture_kinds_are_the_disc_and_dumbbell_geometries) {
    gf::shape::Mixture mix;
    BOOST_TEST(mix.accepts(BodyKind::disc));
    BOOST_TEST(mix.accepts(BodyKind::dumbbell));
    gf::shape::Disc disc;
    gf::shape::Dumbbell dumbbell;
    BOOST_TEST(disc.accepts(BodyKind::disc));
    BOOST_TEST(!disc.accepts(BodyKind::dumbbell));
    BOOST_TEST(dumbbell.accepts(BodyKind::dumbbell));
    BOOST_TEST(!dumbbell.accepts(BodyKind::disc));
    // the study's shapes hold no user kind (2..7): a Mixture that accepted them
    // would take a kind-2 body for a dumbbell, and list six more kinds' geometry
    // in its checkpoints (no cached bed of it would load)
    for (int k = 2; k < gf::max_kinds; ++k) {
        BOOST_TEST(!mix.accepts(BodyKind{static_cast<std::int8_t>(k)}), "kind " << k);
        BOOST_TEST(!disc.accepts(BodyKind{static_cast<std::int8_t>(k)}), "kind " << k);
        BOOST_TEST(!dumbbell.accepts(BodyKind{static_cast<std::int8_t>(k)}), "kind " << k);
    }
    // The mixture's kinds against the values of docs/physics.md, "Bodies", written
    // out here (not against shape::Disc and shape::Dumbbell, which call the same
    // functions and would agree with a wrong mixture as well): a disc of
    // diameter sqrt 2 at the origin, M = pi/2, I = pi/8; a dumbbell of two
    // circles of diameter 1 at (+-1/2, 0), M = pi/2, I = 3 pi/16. Tolerances as
    // in the default tests above (a few roundings of pi r^2). Bug it catches:
    // the mixture returning one kind's geometry for the other, or its own
    // defaults differing from the study's.
    const BodyGeometry md = mix.geometry(BodyKind::disc), mb = mix.geometry(BodyKind::dumbbell);
    BOOST_TEST(md.n_circles == 1);
    BOOST_TEST(md.offset_x[0] == 0.0);
    BOOST_TEST(md.offset_y[0] == 0.0);
    BOOST_TEST(md.radius[0] == std::numbers::sqrt2 / 2);
    BOOST_TEST(gtest::rel(md.mass, pi / 2) < 1e-15);
    BOOST_TEST(gtest::rel(md.inertia, pi / 8) < 1e-15);
    BOOST_TEST(md.bounding_radius == std::numbers::sqrt2 / 2);
    BOOST_TEST(mb.n_circles == 2);
    BOOST_TEST(mb.offset_x[0] == -0.5);
    BOOST_TEST(mb.offset_x[1] == 0.5);
    BOOST_TEST(mb.offset_y[0] == 0.0);
    BOOST_TEST(mb.offset_y[1] == 0.0);
    BOOST_TEST(mb.radius[0] == 0.5);
    BOOST_TEST(mb.radius[1] == 0.5);
    BOOST_TEST(gtest::rel(mb.mass, pi / 2) < 1e-15);
    BOOST_TEST(gtest::rel(mb.inertia, 3 * pi / 16) < 1e-15);
    BOOST_TEST(mb.bounding_radius == 1.0);
    check_geometry(mix.geometry(BodyKind::disc), 1.0, "mixture disc");
    check_geometry(mix.geometry(BodyKind::dumbbell), 1.0, "mixture dumbbell");

    // non-default kinds in one mixture: each kind keeps its own definition
    mix.disc.diameter = 1.2;
    mix.disc.density = 3.0;
    mix.dumbbell.circle_diameter = 0.7;
    mix.dumbbell.density = 0.5;
    const BodyGeometry gd = mix.geometry(BodyKind::disc), gb = mix.geometry(BodyKind::dumbbell);
    BOOST_TEST(gtest::rel(gd.mass, 3.0 * pi * 0.36) < 1e-15);  // r = 0.6; closed form, roundings only
    BOOST_TEST(gtest::rel(gb.mass, 2 * 0.5 * pi * 0.35 * 0.35) < 1e-15);
    check_geometry(gd, 3.0, "mixture disc (d 1.2, rho 3)");
    check_geometry(gb, 0.5, "mixture dumbbell (d 0.7, rho 0.5)");
}

BOOST_AUTO_TEST_CASE(simulation_stores_each_kinds_mass_and_inertia) {
    using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;
    gf::shape::Mixture mix;
    mix.dumbbell.density = 2.0;  // kinds of different mass, so a mix-up shows
    std::vector<BodyInit> b(2);
    b[0].kind = BodyKind::disc;
    b[0].x = -2;
    b[1].kind = BodyKind::dumbbell;
    b[1].x = 2;
    b[1].theta = 0.3;
    b[0].y = b[1].y = 3;
    Sim sim({}, mix, {}, gf::boundary::Box({-5, 5, 0, 6}), b);
    const auto& B = sim.bodies();
    const std::size_t d = sim.index_of(0), db = sim.index_of(1);
    // against the closed forms written here, not against mix.geometry() (which
    // the simulation copies: comparing the two would pass whatever it returns):
    // the default disc M = pi/2, I = pi/8; the dumbbell at density 2 M = pi,
    // I = 2 x 3 pi/16 = 3 pi/8 (a few roundings of pi r^2: 1e-15; the inverses
    // one division more). Bug it catches: a kind's mass or inertia taken from
    // the other kind, the density ignored, the inverses not updated.
    BOOST_TEST(gtest::rel(B.mass[d], pi / 2) < 1e-15);
    BOOST_TEST(gtest::rel(B.inertia[d], pi / 8) < 1e-15);
    BOOST_TEST(gtest::rel(B.mass[db], pi) < 1e-15);
    BOOST_TEST(gtest::rel(B.inertia[db], 3 * pi / 8) < 1e-15);
    BOOST_TEST(gtest::rel(B.inv_mass[d], 2 / pi) < 1e-15);
    BOOST_TEST(gtest::rel(B.inv_inertia[d], 8 / pi) < 1e-15);
    BOOST_TEST(gtest::rel(B.inv_mass[db], 1 / pi) < 1e-15);
    BOOST_TEST(gtest::rel(B.inv_inertia[db], 8 / (3 * pi)) < 1e-15);
    BOOST_TEST(B.radius[d] == std::numbers::sqrt2 / 2);
    BOOST_TEST(B.radius[db] == 1.0);
    BOOST_TEST(B.n_circles[d] == 1);
    BOOST_TEST(B.n_circles[db] == 2);
    // the circle masses are the body's (the m_eff of a contact uses body masses)
    const gf::CircleView c = sim.circles();
    BOOST_TEST(c.n == 3u);
    const auto c0 = static_cast<std::size_t>(B.first_circle[db]);
    BOOST_TEST(c.mass[c0] == B.mass[db]);
    BOOST_TEST(c.mass[c0 + 1] == B.mass[db]);
    BOOST_TEST(c.radius[c0] == 0.5);
    BOOST_TEST(c.radius[c0 + 1] == 0.5);
    // the dumbbell's circles sit at X +- (d/2)(cos theta, sin theta); cos/sin and
    // one product and sum each: 1e-15 absolute at |X| ~ 3
    BOOST_TEST(std::fabs(c.x[c0] - (2 - 0.5 * std::cos(0.3))) < 1e-15);
    BOOST_TEST(std::fabs(c.y[c0] - (3 - 0.5 * std::sin(0.3))) < 1e-15);
    BOOST_TEST(std::fabs(c.x[c0 + 1] - (2 + 0.5 * std::cos(0.3))) < 1e-15);
    BOOST_TEST(std::fabs(c.y[c0 + 1] - (3 + 0.5 * std::sin(0.3))) < 1e-15);
}

BOOST_AUTO_TEST_CASE(non_positive_diameter_or_density_is_rejected_with_its_value) {
    gf::shape::DiscDef d;
    d.diameter = 0;
    gtest::expect_error([&] { gf::shape::disc_geometry(d); }, {"disc diameter", "must be > 0", "got 0"});
    d.diameter = -1.5;
    gtest::expect_error([&] { gf::shape::disc_geometry(d); }, {"disc diameter", "got -1.5"});
    d.diameter = std::numeric_limits<double>::quiet_NaN();
    gtest::expect_error([&] { gf::shape::disc_geometry(d); }, {"disc diameter", "must be finite", "nan"});
    d.diameter = 1;
    d.density = 0;
    gtest::expect_error([&] { gf::shape::disc_geometry(d); }, {"disc density", "got 0"});
    d.density = -2;
    gtest::expect_error([&] { gf::shape::disc_geometry(d); }, {"disc density", "got -2"});

    gf::shape::DumbbellDef b;
    b.circle_diameter = 0;
    gtest::expect_error([&] { gf::shape::dumbbell_geometry(b); }, {"dumbbell circle diameter", "got 0"});
    b.circle_diameter = -0.25;
    gtest::expect_error([&] { gf::shape::dumbbell_geometry(b); }, {"dumbbell circle diameter", "got -0.25"});
    b.circle_diameter = std::numeric_limits<double>::infinity();
    gtest::expect_error([&] { gf::shape::dumbbell_geometry(b); },
                        {"dumbbell circle diameter", "must be finite", "inf"});
    b.circle_diameter = 1;
    b.density = -0.5;
    gtest::expect_error([&] { gf::shape::dumbbell_geometry(b); }, {"dumbbell density", "got -0.5"});
    b.density = 0;
    gtest::expect_error([&] { gf::shape::dumbbell_geometry(b); }, {"dumbbell density", "got 0"});

    // through a Simulation: the shape's definition is validated at construction,
    // for every kind the shape holds (a Mixture of discs only still checks its
    // dumbbell definition)
    using DumbbellSim = gf::Simulation<gf::shape::Dumbbell, gf::contact::HertzHistory, gf::boundary::Box>;
    using MixSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;
    std::vector<BodyInit> bodies(1);
    bodies[0].kind = BodyKind::dumbbell;
    bodies[0].y = 2;
    gf::shape::Dumbbell bad_db;
    bad_db.dumbbell.circle_diameter = -3;
    gtest::expect_error(
        [&] {
            DumbbellSim({}, bad_db, {}, gf::boundary::Box({-5, 5, 0, 5}), bodies);
        },
        {"dumbbell circle diameter", "-3"});
    bodies[0].kind = BodyKind::disc;
    gf::shape::Mixture bad_mix;
    bad_mix.dumbbell.density = -1;
    gtest::expect_error(
        [&] {
            MixSim({}, bad_mix, {}, gf::boundary::Box({-5, 5, 0, 5}), bodies);
        },
        {"dumbbell density", "-1"});
    bad_mix = {};
    bad_mix.disc.density = 0;
    gtest::expect_error(
        [&] {
            MixSim({}, bad_mix, {}, gf::boundary::Box({-5, 5, 0, 5}), bodies);
        },
        {"disc density", "got 0"});
}

BOOST_AUTO_TEST_CASE(body_kind_names) {
    BOOST_TEST((gf::body_kind_from_string("disc") == BodyKind::disc));
    BOOST_TEST((gf::body_kind_from_string("dumbbell") == BodyKind::dumbbell));
    BOOST_TEST(gf::to_string(BodyKind::disc) == "disc");
    BOOST_TEST(gf::to_string(BodyKind::dumbbell) == "dumbbell");
    BOOST_TEST(gf::to_string(gf::body_kind_from_string("dumbbell")) == "dumbbell");
    gtest::expect_error([] { gf::body_kind_from_string("cube"); }, {"unknown body kind 'cube'", "disc", "dumbbell"});
    // names are exact: no case folding, no trimming
    gtest::expect_error([] { gf::body_kind_from_string("Disc"); }, {"'Disc'", "known: disc, dumbbell"});
    gtest::expect_error([] { gf::body_kind_from_string(""); }, {"''", "known: disc, dumbbell"});
}

BOOST_AUTO_TEST_CASE(a_shape_rejects_bodies_of_a_kind_it_does_not_hold) {
    using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    using DumbbellSim = gf::Simulation<gf::shape::Dumbbell, gf::contact::HertzHistory, gf::boundary::Box>;
    std::vector<BodyInit> b(2);
    b[0].x = -2;
    b[1].x = 2;
    b[0].y = b[1].y = 2;
    b[1].kind = BodyKind::dumbbell;
    gtest::expect_error(
        [&] {
            DiscSim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"body 1 is a dumbbell", "shape::disc does not hold"});
    b[0].kind = BodyKind::dumbbell;
    b[1].kind = BodyKind::disc;
    gtest::expect_error(
        [&] {
            DumbbellSim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"body 1 is a disc", "shape::dumbbell does not hold"});
    b[1].kind = static_cast<BodyKind>(7);  // a user's kind, which this shape does not hold
    gtest::expect_error(
        [&] {
            DumbbellSim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"body 1 is a kind 7", "shape::dumbbell does not hold"});
    b[1].kind = static_cast<BodyKind>(8);  // not a kind at all (kinds are 0 .. max_kinds - 1)
    gtest::expect_error(
        [&] {
            DumbbellSim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"body 1 has kind 8, outside [0, 8)"});
    b[1].kind = static_cast<BodyKind>(-1);
    gtest::expect_error(
        [&] {
            DumbbellSim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
        },
        {"body 1 has kind -1, outside [0, 8)"});
}

namespace {
/// A user's shape: an asymmetric dumbbell, a circle of radius 0.1 and one of
/// 0.5 fused at distance 0.6. Hertz contacts are stiffer on larger circles
/// (t_c ~ (m / sqrt(R))^(2/5)): the second, large circle sets the shortest one.
struct Lopsided {
    static constexpr std::string_view name = "lopsided";
    static constexpr bool one_circle_per_body = false;
    bool accepts(BodyKind k) const { return k == BodyKind::dumbbell; }
    BodyGeometry geometry(BodyKind) const {
        BodyGeometry g;
        g.n_circles = 2;
        const double m0 = std::numbers::pi * 0.01, m1 = std::numbers::pi * 0.25;
        // centre of mass at the origin: offsets -0.6 m1/(m0+m1) and 0.6 m0/(m0+m1)
        g.offset_x = {-0.6 * m1 / (m0 + m1), 0.6 * m0 / (m0 + m1)};
        g.radius = {0.1, 0.5};
        g.mass = m0 + m1;
        g.inertia = 0.5 * m0 * 0.01 + 0.5 * m1 * 0.25 + m0 * g.offset_x[0] * g.offset_x[0] +
                    m1 * g.offset_x[1] * g.offset_x[1];
        g.bounding_radius = std::max(0.1 - g.offset_x[0], 0.5 + g.offset_x[1]);
        return g;
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(the_time_step_check_sees_every_circle_of_a_kind) {
    // The estimate must be the shortest over every circle pair and circle-wall
    // contact: here the large circles' pair (R_eff = 0.25, m_eff = M/2), which a
    // check reading only the first circle (0.1) misses. Computed independently
    // from the law's own formula; equal to round-off (the same expression).
    using Sim = gf::Simulation<Lopsided, gf::contact::HertzHistory, gf::boundary::Box>;
    std::vector<BodyInit> b(1);
    b[0].kind = BodyKind::dumbbell;
    b[0].y = 2;
    Sim sim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    const gf::contact::HertzHistory law;
    const double v = std::sqrt(2.0 * 5.0), m = Lopsided{}.geometry(BodyKind::dumbbell).mass;
    const double first_only = std::min(law.contact_time(m / 2, 0.05, v), law.contact_time(m, 0.1, v));
    const double shortest = std::min({first_only, law.contact_time(m / 2, 0.5 * 0.1 / 0.6, v),
                                      law.contact_time(m / 2, 0.25, v), law.contact_time(m, 0.5, v)});
    BOOST_TEST(shortest == law.contact_time(m / 2, 0.25, v));
    BOOST_TEST(sim.contact_time_estimate() == shortest, boost::test_tools::tolerance(1e-14));
    BOOST_TEST(sim.contact_time_estimate() < 0.9 * first_only);  // not the first circles' alone
}
