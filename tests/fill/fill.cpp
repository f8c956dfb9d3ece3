// fill::place: no overlaps, N and X_db exactly, deterministic for a seed,
// clear errors when N does not fit.
#define BOOST_TEST_MODULE fill
#include <cmath>
#include <set>

#include <grainflow/fill.hpp>
#include <grainflow/shape/shape.hpp>

#include "support.hpp"

namespace gf = grainflow;

namespace {
struct C {
    double x, y, r;
};
std::vector<C> circles_of(const gf::shape::Mixture& s, const std::vector<gf::BodyInit>& bodies) {
    std::vector<C> out;
    for (const auto& b : bodies) {
        const auto g = s.geometry(b.kind);
        for (int k = 0; k < g.n_circles; ++k) {
            const auto kk = static_cast<std::size_t>(k);
            out.push_back({b.x + std::cos(b.theta) * g.offset_x[kk] - std::sin(b.theta) * g.offset_y[kk],
                           b.y + std::sin(b.theta) * g.offset_x[kk] + std::cos(b.theta) * g.offset_y[kk],
                           g.radius[kk]});
        }
    }
    return out;
}
}  // namespace

BOOST_AUTO_TEST_CASE(placement_has_no_overlap_and_exact_counts) {
    gf::shape::Mixture shape;
    for (double xdb : {0.0, 0.25, 0.5, 0.75, 1.0}) {
        gf::fill::FillDef def;
        def.count = 1201;  // not a multiple of the columns: a partial top row
        def.dumbbell_fraction = xdb;
        def.seed = 5;
        const double h = gf::fill::fill_height(shape, 30, def.count, xdb);
        def.region = {-15, 15, 0, h};
        const auto bodies = gf::fill::place(shape, def);
        BOOST_TEST(bodies.size() == def.count);
        std::size_t n_db = 0;
        for (const auto& b : bodies) n_db += b.kind == gf::BodyKind::dumbbell;
        BOOST_TEST(n_db == static_cast<std::size_t>(std::llround(xdb * 1201)));
        const auto c = circles_of(shape, bodies);
        // exact: circles of different bodies never overlap, and all lie in the region
        for (std::size_t i = 0; i < c.size(); ++i) {
            BOOST_TEST(c[i].x - c[i].r >= -15.0);
            BOOST_TEST(c[i].x + c[i].r <= 15.0);
            BOOST_TEST(c[i].y - c[i].r >= 0.0);
            BOOST_TEST(c[i].y + c[i].r <= h);
        }
        std::size_t overlaps = 0;
        for (std::size_t i = 0; i < c.size(); ++i)
            for (std::size_t j = i + 1; j < c.size(); ++j) {
                const double d = std::hypot(c[i].x - c[j].x, c[i].y - c[j].y);
                // circles of one dumbbell touch (d = r_i + r_j): allow equality to round-off
                if (d < c[i].r + c[j].r - 1e-12) ++overlaps;
            }
        BOOST_TEST(overlaps == 0u);
    }
}

BOOST_AUTO_TEST_CASE(same_seed_same_state_other_seed_other_state) {
    gf::shape::Mixture shape;
    gf::fill::FillDef def;
    def.count = 500;
    def.dumbbell_fraction = 0.5;
    def.region = {-15, 15, 0, 200};
    def.seed = 42;
    const auto a = gf::fill::place(shape, def), b = gf::fill::place(shape, def);
    def.seed = 43;
    const auto c = gf::fill::place(shape, def);
    bool same = true, differ = false;
    for (std::size_t i = 0; i < a.size(); ++i) {
        same = same && a[i].x == b[i].x && a[i].y == b[i].y && a[i].theta == b[i].theta && a[i].kind == b[i].kind;
        differ = differ || a[i].x != c[i].x || a[i].theta != c[i].theta;
    }
    BOOST_TEST(same);    // bitwise equal
    BOOST_TEST(differ);  // another seed moves the bodies
}

BOOST_AUTO_TEST_CASE(orientations_are_uniform) {
    // 2000 dumbbells: the mean of cos 2 theta and sin 2 theta of a uniform
    // angle is 0 with standard deviation 1/sqrt(2 N) = 0.016; 4 sigma = 0.063
    gf::shape::Mixture shape;
    gf::fill::FillDef def;
    def.count = 2000;
    def.dumbbell_fraction = 1;
    def.region = {-50, 50, 0, 200};
    const auto bodies = gf::fill::place(shape, def);
    double c2 = 0, s2 = 0;
    for (const auto& b : bodies) {
        c2 += std::cos(2 * b.theta);
        s2 += std::sin(2 * b.theta);
    }
    BOOST_TEST(std::fabs(c2 / 2000) < 0.063);
    BOOST_TEST(std::fabs(s2 / 2000) < 0.063);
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
    def.count = 5000;  // the region holds 9 columns x 27 rows (spacing 2.1, rows 1.82 apart)
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"N = 5000", "at most 243 fit"});
    def.count = 10;
    def.region.y_max = std::nan("");
    gtest::expect_error([&] { gf::fill::place(shape, def); }, {"y_max", "nan"});
    gf::shape::Disc discs;
    def.region.y_max = 50;
    gtest::expect_error([&] { gf::fill::place(discs, def); }, {"dumbbells", "shape::disc"});
    gtest::expect_error([] { gf::body_kind_from_string("square"); }, {"unknown body kind 'square'"});
}
