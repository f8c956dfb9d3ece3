// fill::place (random sequential placement, the default, and the lattice):
// no overlaps, N and X_db exactly, the area fraction asked for, uniform
// positions and orientations, deterministic for a seed, clear errors when N
// does not fit. fill::bed_stats: exact band area fraction, coordination and
// psi6 on configurations whose answers are known in closed form.
#define BOOST_TEST_MODULE fill
#include <cmath>
#include <numbers>
#include <set>

#include <grainflow/fill.hpp>
#include <grainflow/shape/shape.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::fill::Method;

namespace {
struct C {
    double x, y, r;
    std::size_t body;
};
template <class Shape>
std::vector<C> circles_of(const Shape& s, const std::vector<gf::BodyInit>& bodies) {
    std::vector<C> out;
    for (std::size_t b = 0; b < bodies.size(); ++b) {
        const auto& bi = bodies[b];
        const auto g = s.geometry(bi.kind);
        for (int k = 0; k < g.n_circles; ++k) {
            const auto kk = static_cast<std::size_t>(k);
            out.push_back({bi.x + std::cos(bi.theta) * g.offset_x[kk] - std::sin(bi.theta) * g.offset_y[kk],
                           bi.y + std::sin(bi.theta) * g.offset_x[kk] + std::cos(bi.theta) * g.offset_y[kk],
                           g.radius[kk], b});
        }
    }
    return out;
}

/// Every circle inside the region and no two circles of different bodies
/// overlapping, by brute force over all pairs (independent of the fill's grid).
void check_no_overlap(const std::vector<C>& c, const gf::boundary::Rect& R) {
    std::size_t outside = 0, overlaps = 0;
    for (const C& a : c)
        outside += a.x - a.r < R.x_min || a.x + a.r > R.x_max || a.y - a.r < R.y_min || a.y + a.r > R.y_max;
    for (std::size_t i = 0; i < c.size(); ++i)
        for (std::size_t j = i + 1; j < c.size(); ++j) {
            if (c[i].body == c[j].body) continue;
            const double dx = c[i].x - c[j].x, dy = c[i].y - c[j].y, s = c[i].r + c[j].r;
            overlaps += dx * dx + dy * dy < s * s;
        }
    BOOST_TEST(outside == 0u);
    BOOST_TEST(overlaps == 0u);
}

double number_after(const std::string& msg, const std::string& marker) {
    const auto p = msg.find(marker);
    BOOST_TEST_REQUIRE(p != std::string::npos, "message '" << msg << "' lacks '" << marker << "'");
    return std::stod(msg.substr(p + marker.size()));
}
}  // namespace

BOOST_AUTO_TEST_CASE(random_placement_has_no_overlap_exact_counts_and_the_asked_area_fraction) {
    // Catches: a bounding-circle test (dumbbells would then never come closer
    // than 2 apart; the fill at 0.45 would jam), a grid that misses neighbours
    // in the next cell (overlaps), circles leaving the region, wrong X_db.
    gf::shape::Mixture shape;
    for (double phi : {0.34, 0.45})
        for (double xdb : {0.0, 0.25, 0.5, 0.75, 1.0}) {
            gf::fill::FillDef def;
            def.count = 1201;
            def.dumbbell_fraction = xdb;
            def.seed = 5;
            const double h = gf::fill::region_height(shape, 30, def.count, xdb, phi);
            def.region = {-15, 15, 0, h};
            const auto bodies = gf::fill::place(shape, def);
            BOOST_TEST_REQUIRE(bodies.size() == def.count);
            std::size_t n_db = 0;
            for (const auto& b : bodies) n_db += b.kind == gf::BodyKind::dumbbell;
            BOOST_TEST(n_db == static_cast<std::size_t>(std::llround(xdb * 1201)));
            const auto c = circles_of(shape, bodies);
            check_no_overlap(c, def.region);
            // region_height: the circles' area over the region is phi (every body has area pi/2;
            // the tolerance is the rounding of X_db N, at most half a body's worth of nothing,
            // since both kinds have the same area: round-off only)
            double area = 0;
            for (const C& a : c) area += std::numbers::pi * a.r * a.r;
            BOOST_TEST(area / (30 * h) == phi, boost::test_tools::tolerance(1e-12));
        }
}

BOOST_AUTO_TEST_CASE(lattice_placement_has_no_overlap_and_exact_counts) {
    gf::shape::Mixture shape;
    for (double xdb : {0.0, 0.5, 1.0}) {
        gf::fill::FillDef def;
        def.method = Method::lattice;
        def.count = 1201;  // not a multiple of the columns: a partial top row
        def.dumbbell_fraction = xdb;
        def.seed = 5;
        const double h = gf::fill::lattice_height(shape, 30, def.count, xdb);
        def.region = {-15, 15, 0, h};
        const auto bodies = gf::fill::place(shape, def);
        BOOST_TEST_REQUIRE(bodies.size() == def.count);
        check_no_overlap(circles_of(shape, bodies), def.region);
    }
}

BOOST_AUTO_TEST_CASE(random_positions_fill_the_region_uniformly) {
    // A placement that fills from the bottom up, samples only part of the
    // region, or favours one side fails: with N = 4000 discs at 0.34 each half
    // (left/right, lower/upper) holds N/2 +- sqrt(N)/2 = 32 bodies; the wall
    // layers are symmetric, so the halves are equal in expectation. 4 sigma = 126.
    gf::shape::Disc shape;
    gf::fill::FillDef def;
    def.count = 4000;
    def.seed = 11;
    const double h = gf::fill::region_height(shape, 60, def.count, 0.0);
    def.region = {-30, 30, 10, 10 + h};
    const auto bodies = gf::fill::place(shape, def);
    long left = 0, low = 0;
    for (const auto& b : bodies) {
        left += b.x < 0;
        low += b.y < 10 + h / 2;
    }
    BOOST_TEST(std::labs(left - 2000) < 126);
    BOOST_TEST(std::labs(low - 2000) < 126);
    // and the lattice is not uniform in this sense only when it is partly filled: not tested here
}

BOOST_AUTO_TEST_CASE(orientations_are_uniform) {
    // 2000 dumbbells: the mean of cos 2 theta and sin 2 theta of a uniform
    // angle is 0 with standard deviation 1/sqrt(2 N) = 0.016; 4 sigma = 0.063.
    // Catches orientations drawn from a half range or fixed.
    gf::shape::Mixture shape;
    for (Method m : {Method::random, Method::lattice}) {
        gf::fill::FillDef def;
        def.method = m;
        def.count = 2000;
        def.dumbbell_fraction = 1;
        def.region = {-50, 50, 0, m == Method::random ? gf::fill::region_height(shape, 100, 2000, 1.0) : 200.0};
        const auto bodies = gf::fill::place(shape, def);
        double c2 = 0, s2 = 0;
        for (const auto& b : bodies) {
            c2 += std::cos(2 * b.theta);
            s2 += std::sin(2 * b.theta);
        }
        BOOST_TEST(std::fabs(c2 / 2000) < 0.063);
        BOOST_TEST(std::fabs(s2 / 2000) < 0.063);
    }
}

BOOST_AUTO_TEST_CASE(same_seed_same_state_other_seed_other_state) {
    gf::shape::Mixture shape;
    for (Method m : {Method::random, Method::lattice}) {
        gf::fill::FillDef def;
        def.method = m;
        def.count = 500;
        def.dumbbell_fraction = 0.5;
        def.region = {-15, 15, 0, 200};
        def.seed = 42;
        const auto a = gf::fill::place(shape, def), b = gf::fill::place(shape, def);
        def.seed = 43;
        const auto c = gf::fill::place(shape, def);
        std::size_t same = 0, differ = 0;
        for (std::size_t i = 0; i < a.size(); ++i) {
            same += a[i].x == b[i].x && a[i].y == b[i].y && a[i].theta == b[i].theta && a[i].kind == b[i].kind;
            differ += a[i].x != c[i].x || a[i].theta != c[i].theta;
        }
        BOOST_TEST(same == a.size());  // bitwise equal
        BOOST_TEST(differ == a.size());  // another seed moves every body (equal doubles: probability 2^-53)
    }
}

BOOST_AUTO_TEST_CASE(a_region_random_placement_cannot_fill_is_an_error_saying_how_high) {
    gf::shape::Mixture shape;
    gf::fill::FillDef def;
    def.count = 1000;
    def.dumbbell_fraction = 0.5;
    def.region = {-10, 10, 5, 105};  // 1000 pi/2 over 2000: area fraction 0.785
    const double need = 5 + 1000 * std::numbers::pi / 2 / (20 * 0.34);  // the 0.34 fill's top
    try {
        gf::fill::place(shape, def);
        BOOST_TEST(false, "expected an error");
    } catch (const gf::error& e) {
        const std::string msg = e.what();
        BOOST_TEST(msg.find("area fraction of 0.785") != std::string::npos, msg);
        BOOST_TEST(number_after(msg, "top to about y = ") == need, boost::test_tools::tolerance(1e-5));
    }
    // a region from region_height at the limit itself is accepted (its area
    // fraction is 0.5 to round-off) and fills: 300 discs
    {
        gf::fill::FillDef at;
        at.count = 300;
        at.region = {-10, 10, 0, gf::fill::region_height(gf::shape::Disc{}, 20, 300, 0.0, 0.5)};
        BOOST_TEST(gf::fill::place(gf::shape::Disc{}, at).size() == 300u);
    }
    // below the limit, but with too few trials: jammed, with the body and the same advice
    def.region.y_max = 5 + 1000 * std::numbers::pi / 2 / (20 * 0.48);
    def.max_attempts = 1;
    try {
        gf::fill::place(shape, def);
        BOOST_TEST(false, "expected an error");
    } catch (const gf::error& e) {
        const std::string msg = e.what();
        BOOST_TEST(msg.find("jammed") != std::string::npos, msg);
        BOOST_TEST(msg.find("in 1 trials") != std::string::npos, msg);
        BOOST_TEST(number_after(msg, "top to about y = ") == need, boost::test_tools::tolerance(1e-5));
    }
}

BOOST_AUTO_TEST_CASE(bad_fill_input_is_rejected) {
    gf::shape::Mixture shape;
    gf::fill::FillDef def;
    def.count = 100;
    def.region = {-10, 10, 0, 50};
    def.dumbbell_fraction = 1.5;
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"X_db", "1.5"});
    def.dumbbell_fraction = -0.1;
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"X_db", "-0.1"});
    def.dumbbell_fraction = 0.5;
    def.method = Method::lattice;
    def.count = 5000;  // the region holds 9 columns x 27 rows (spacing 2.1, rows 1.82 apart)
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"N = 5000", "at most 243 fit"});
    def.method = Method::random;
    def.count = 10;
    def.region.y_max = std::nan("");
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"y_max", "nan"});
    def.region.y_max = -1;
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"fill region", "is empty"});
    def.region.y_max = 50;
    def.clearance = -0.5;
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"clearance", "-0.5"});
    def.clearance = 0;
    gf::shape::Disc discs;
    gtest::expect_error([&] { gf::fill::place(discs, def); }, {"dumbbells", "shape::disc"});
    def.count = std::size_t{1} << 31;
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"N = 2147483648", "limit"});
    gtest::expect_error([] { gf::body_kind_from_string("square"); }, {"unknown body kind 'square'"});
    gtest::expect_error([] { gf::fill::method_from_string("hexagonal"); }, {"unknown fill method 'hexagonal'"});
    BOOST_TEST((gf::fill::method_from_string("lattice") == Method::lattice));
    gtest::expect_error([&] { gf::fill::region_height(shape, 30, 100, 0.5, 0.6); }, {"area fraction", "0.6"});
    gtest::expect_error([&] { gf::fill::region_height(shape, 30, 100, 0.5, std::nan("")); }, {"area fraction", "nan"});
    gtest::expect_error([&] { gf::fill::region_height(shape, std::nan(""), 100, 0.5); }, {"width", "nan"});
    gtest::expect_error([&] { gf::fill::region_height(shape, 30, 0, 0.5); }, {"N must be > 0"});
    gtest::expect_error([&] { gf::fill::lattice_height(shape, -3, 100, 0.5); }, {"width", "-3"});
    gtest::expect_error([&] { gf::fill::lattice_height(shape, 30, 100, 2.0); }, {"X_db", "2"});
}

// ---- bed_stats ----------------------------------------------------------------

namespace {
struct Config {
    std::vector<double> x, y, theta;
    std::vector<std::int8_t> kind;
    void add(double px, double py, double th = 0, gf::BodyKind k = gf::BodyKind::disc) {
        x.push_back(px);
        y.push_back(py);
        theta.push_back(th);
        kind.push_back(static_cast<std::int8_t>(k));
    }
    gf::fill::BedStats stats(const gf::shape::Mixture& s, const gf::boundary::Rect& box,
                             std::span<const gf::geometry::Segment> walls = {}) const {
        return gf::fill::bed_stats(s, std::span<const double>(x), std::span<const double>(y),
                                   std::span<const double>(theta), std::span<const std::int8_t>(kind), box, walls);
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(bed_stats_of_a_hexagonal_crystal_and_a_square_lattice) {
    // Discs of diameter sqrt(2) on lattices with a spacing a hair below the
    // diameter (overlap 1e-9: touching). A crystal, rotated by 7 degrees so that
    // no bond is axis-aligned: every interior body has Z = 6 and psi6_j =
    // exp(6 i 7deg), so the mean |psi6| and |<psi6>| are 1 to round-off. On a
    // square lattice Z = 4 and psi6_j = (1 + e^{3 pi i} + e^{6 pi i} + e^{9 pi i})/4 = 0.
    // Catches: bonds counted per circle pair instead of per body, a wrong
    // angle (6 theta), the band taken from the wrong bodies.
    gf::shape::Mixture shape;
    const double d = std::numbers::sqrt2 * (1 - 1e-9), rot = 7 * std::numbers::pi / 180;
    const gf::boundary::Rect box{-200, 200, 0, 400};
    Config hex, sq;
    for (int i = -40; i <= 40; ++i)
        for (int j = -40; j <= 40; ++j) {
            const double u = d * (i + 0.5 * j), v = d * std::numbers::sqrt3 / 2 * j;
            hex.add(std::cos(rot) * u - std::sin(rot) * v, 150 + std::sin(rot) * u + std::cos(rot) * v);
            sq.add(d * i, 150 + d * j);
        }
    const auto h = hex.stats(shape, box), s = sq.stats(shape, box);
    BOOST_TEST_REQUIRE(h.bodies_in_band > 1000u);
    // the band (0.2..0.8 of the bulk height, i.e. y >= 0.2 h_bulk > 30) holds
    // only the lattice's interior rows in y, but it runs across the whole width:
    // the bodies on the lattice's left and right edges have fewer neighbours.
    // Count those independently: interior = every neighbour present.
    std::size_t edge_h = 0, edge_s = 0;
    for (std::size_t b = 0; b < hex.x.size(); ++b) {
        if (hex.y[b] < h.band_bottom || hex.y[b] >= h.band_top) continue;
        int nb = 0;
        for (std::size_t k = 0; k < hex.x.size(); ++k)
            nb += k != b && std::hypot(hex.x[k] - hex.x[b], hex.y[k] - hex.y[b]) < std::numbers::sqrt2;
        edge_h += nb != 6;
    }
    for (std::size_t b = 0; b < sq.x.size(); ++b) {
        if (sq.y[b] < s.band_bottom || sq.y[b] >= s.band_top) continue;
        int nb = 0;
        for (std::size_t k = 0; k < sq.x.size(); ++k)
            nb += k != b && std::hypot(sq.x[k] - sq.x[b], sq.y[k] - sq.y[b]) < std::numbers::sqrt2;
        edge_s += nb != 4;
    }
    BOOST_TEST(edge_h < h.bodies_in_band / 10);
    BOOST_TEST(edge_s < s.bodies_in_band / 10);
    // edge bodies (at least 2 neighbours on either lattice, at a corner) lower Z
    // by at most 4 (hex) or 2 (square) each; the interior ones set it
    BOOST_TEST(h.coordination <= 6.0);
    BOOST_TEST(h.coordination >= 6.0 - 4.0 * static_cast<double>(edge_h) / static_cast<double>(h.bodies_in_band));
    BOOST_TEST(s.coordination <= 4.0);
    BOOST_TEST(s.coordination >= 4.0 - 2.0 * static_cast<double>(edge_s) / static_cast<double>(s.bodies_in_band));
    // |psi6_j| = 1 for every body of a perfect crystal, the edges included
    // (any subset of its bonds has the same phase)
    BOOST_TEST(h.psi6_local == 1.0, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(h.psi6_global == 1.0, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(h.rattlers == 0u);
    // square: exactly 0 for the interior; an edge body with 3 bonds has |psi6| = 1/3
    BOOST_TEST(s.psi6_local <= static_cast<double>(edge_s) / static_cast<double>(s.bodies_in_band) / 3 + 1e-12);
}

BOOST_AUTO_TEST_CASE(bed_stats_counts_bodies_not_circle_pairs_and_wall_contacts_apart) {
    // A column of 40 horizontal dumbbells, each touching the next through two
    // circle pairs, the left circle touching the left wall: an interior body has
    // Z = 2 (two bodies, four circle pairs) and one wall contact; its two bonds
    // point at +-90 degrees, psi6 = (e^{3 pi i} + e^{-3 pi i})/2 = -1, |psi6| = 1.
    gf::shape::Mixture shape;
    Config col;
    const double r = 0.5, x0 = -9 - 1e-9;  // the left circle's centre 1e-9 closer to the wall than r
    for (int k = 0; k < 40; ++k) col.add(x0, r + k * (1 - 1e-9), 0.0, gf::BodyKind::dumbbell);
    const std::vector<gf::geometry::Segment> walls{{-10, 0, -10, 100, 1}, {-10, 0, 10, 0, 2}};
    const auto s = col.stats(shape, {-10, 10, 0, 100}, walls);
    BOOST_TEST_REQUIRE(s.bodies_in_band >= 20u);
    BOOST_TEST(s.coordination == 2.0, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(s.wall_coordination == 1.0, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(s.psi6_local == 1.0, boost::test_tools::tolerance(1e-12));
}

BOOST_AUTO_TEST_CASE(bed_stats_area_fraction_clips_circles_exactly) {
    // A random fill (no contacts: every body a rattler, Z = 0) against the band
    // area fraction computed independently: each circle's chord length
    // 2 sqrt(r^2 - (y - c)^2) integrated over the band by the midpoint rule with
    // 20000 points (error below 1e-7 relative: the chord's square-root ends
    // converge as h^1.5, h = band / 20000).
    gf::shape::Mixture shape;
    gf::fill::FillDef def;
    def.count = 300;
    def.dumbbell_fraction = 0.5;
    def.region = {-10, 10, 0, gf::fill::region_height(shape, 20, 300, 0.5, 0.3)};
    def.clearance = 0.01;
    const auto bodies = gf::fill::place(shape, def);
    Config cfg;
    for (const auto& b : bodies) cfg.add(b.x, b.y, b.theta, b.kind);
    const auto s = cfg.stats(shape, def.region);
    BOOST_TEST(s.coordination == 0.0);
    BOOST_TEST(s.rattlers == s.bodies_in_band);
    const double lo = s.band_bottom, hi = s.band_top;
    const auto c = circles_of(shape, bodies);
    double area = 0;
    const int m = 20000;
    for (int k = 0; k < m; ++k) {
        const double yy = lo + (hi - lo) * (k + 0.5) / m;
        for (const C& a : c)
            if (std::fabs(yy - a.y) < a.r) area += 2 * std::sqrt(a.r * a.r - (yy - a.y) * (yy - a.y));
    }
    area *= (hi - lo) / m;
    BOOST_TEST(s.area_fraction == area / (20 * (hi - lo)), boost::test_tools::tolerance(1e-6));
    // and the figure is the fill's own, 0.3, to the fluctuation of 300 bodies over 60 % of the height
    BOOST_TEST(s.area_fraction == 0.3, boost::test_tools::tolerance(0.15));
}
