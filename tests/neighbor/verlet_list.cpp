// neighbor::build_pairs against an O(N^2) brute force, the Verlet guarantee of
// the skin criterion, contact histories across rebuilds, and when the list is
// rebuilt (docs/physics.md, "Neighbour search").
#define BOOST_TEST_MODULE neighbor
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/neighbor/verlet_list.hpp>
#include <grainflow/random.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::BodyInit;
using gf::BodyKind;
using gf::index_t;
using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
using DumbbellSim = gf::Simulation<gf::shape::Dumbbell, gf::contact::HertzHistory, gf::boundary::Box>;
using MixtureSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;

namespace {

const double disc_radius = std::numbers::sqrt2 / 2;

/// A set of circles as build_pairs sees them.
struct Cloud {
    std::vector<double> x, y, r;
    std::vector<index_t> body;      ///< owning body of each circle
    std::vector<std::int64_t> key;  ///< stable circle key
    void add(double px, double py, double pr, index_t b, std::int64_t k) {
        x.push_back(px);
        y.push_back(py);
        r.push_back(pr);
        body.push_back(b);
        key.push_back(k);
    }
    /// one circle per body, key = 2 * index (as shape::Disc does)
    void add_disc(double px, double py, double pr) {
        const auto i = static_cast<index_t>(x.size());
        add(px, py, pr, i, 2 * static_cast<std::int64_t>(i));
    }
    std::size_t size() const { return x.size(); }
    double max_radius() const { return r.empty() ? 0.0 : *std::max_element(r.begin(), r.end()); }
};

/// The reference: every pair i < j of different bodies with dist < r_i + r_j + skin,
/// as sorted stable keys. Written with hypot, independently of the library's
/// squared comparison; no configuration below puts a pair within round-off of
/// the cut except on purpose at an exactly representable tie (see the boundary test).
std::vector<std::uint64_t> brute_force(const Cloud& c, double skin, bool use_body) {
    std::vector<std::uint64_t> keys;
    for (std::size_t i = 0; i < c.size(); ++i)
        for (std::size_t j = i + 1; j < c.size(); ++j) {
            if (use_body && c.body[i] == c.body[j]) continue;
            if (std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]) < c.r[i] + c.r[j] + skin)
                keys.push_back(gf::pair_key(c.key[i], c.key[j]));
        }
    std::sort(keys.begin(), keys.end());
    return keys;
}

/// Runs build_pairs and checks it against the brute force: the same key set,
/// every pair once, each entry's key that of its two circles, no same-body pair.
/// Returns the number of pairs.
std::size_t check_against_brute_force(const Cloud& c, double skin, bool use_body, const char* what) {
    gf::neighbor::ContactList<2> list;
    gf::neighbor::CellGrid grid;
    gf::neighbor::build_pairs(list, grid, c.x.data(), c.y.data(), c.r.data(), use_body ? c.body.data() : nullptr,
                              c.key.data(), c.size(), c.max_radius(), skin);
    BOOST_TEST(grid.cell == 2 * c.max_radius() + skin);  // the cell holds the longest cut-off
    std::vector<std::uint64_t> got = list.key;
    std::sort(got.begin(), got.end());
    BOOST_TEST((std::adjacent_find(got.begin(), got.end()) == got.end()), what << ": a pair is listed twice");
    for (std::size_t k = 0; k < list.size(); ++k) {
        const auto a = static_cast<std::size_t>(list.a[k]), b = static_cast<std::size_t>(list.b[k]);
        BOOST_TEST(a != b);
        BOOST_TEST(list.key[k] == gf::pair_key(c.key[a], c.key[b]));
        if (use_body) BOOST_TEST(c.body[a] != c.body[b]);
    }
    const std::vector<std::uint64_t> want = brute_force(c, skin, use_body);
    BOOST_TEST((got == want),
               what << ": build_pairs found " << got.size() << " pairs, the brute force " << want.size());
    return want.size();
}

/// Circle arrays of a simulation with each circle's stable key and body id,
/// recovered from the body arrays (first_circle, n_circles, id) independently
/// of the simulation's internal key table.
template <class Sim>
Cloud cloud_of(const Sim& sim) {
    const gf::CircleView v = sim.circles();
    const gf::Bodies& B = sim.bodies();
    Cloud c;
    c.x.assign(v.x, v.x + v.n);
    c.y.assign(v.y, v.y + v.n);
    c.r.assign(v.radius, v.radius + v.n);
    c.body.assign(v.n, -1);
    c.key.assign(v.n, -1);
    for (std::size_t b = 0; b < B.size(); ++b)
        for (int k = 0; k < B.n_circles[b]; ++k) {
            const auto i = static_cast<std::size_t>(B.first_circle[b] + k);
            c.body[i] = static_cast<index_t>(B.id[b]);
            c.key[i] = gf::circle_key(B.id[b], k);
        }
    return c;
}

/// The simulation's list (built at its last rebuild) against the brute force
/// over the circles at that moment: call right after a step that rebuilt.
template <class Sim>
void check_simulation_list(const Sim& sim, const char* what) {
    const Cloud c = cloud_of(sim);
    for (std::size_t i = 0; i < c.size(); ++i) BOOST_REQUIRE(c.key[i] >= 0);  // every circle has a body
    const auto& list = sim.pair_list();
    std::vector<std::uint64_t> got = sim.pair_keys();
    BOOST_TEST(got.size() == list.size());
    for (std::size_t k = 0; k < list.size(); ++k) {
        const auto a = static_cast<std::size_t>(list.a[k]), b = static_cast<std::size_t>(list.b[k]);
        BOOST_TEST(list.key[k] == gf::pair_key(c.key[a], c.key[b]));
        // no pair of circles of one body, by index and by key (key / 2 = body id)
        BOOST_TEST(c.body[a] != c.body[b]);
        BOOST_TEST((list.key[k] >> 32) / 2 != (list.key[k] & 0xffffffffu) / 2);
    }
    std::sort(got.begin(), got.end());
    BOOST_TEST((std::adjacent_find(got.begin(), got.end()) == got.end()), what << ": a pair is listed twice");
    const std::vector<std::uint64_t> want = brute_force(c, sim.def().skin, true);
    BOOST_TEST(!want.empty());
    BOOST_TEST((got == want), what << ": listed " << got.size() << " pairs, brute force " << want.size());
}

/// Every pair of circles that touches now (brute force) is in the current list:
/// the guarantee the skin criterion exists for. Returns the number touching.
template <class Sim>
std::size_t check_touching_are_listed(const Sim& sim) {
    const Cloud c = cloud_of(sim);
    std::vector<std::uint64_t> listed = sim.pair_keys();
    std::sort(listed.begin(), listed.end());
    std::size_t touching = 0, missing = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
        for (std::size_t j = i + 1; j < c.size(); ++j) {
            if (c.body[i] == c.body[j]) continue;
            if (std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]) < c.r[i] + c.r[j]) {
                ++touching;
                if (!std::binary_search(listed.begin(), listed.end(), gf::pair_key(c.key[i], c.key[j]))) ++missing;
            }
        }
    BOOST_TEST(missing == 0u);
    return touching;
}

template <class Shape>
std::vector<BodyInit> pour(const Shape& shape, std::size_t n, double width, double x_db, std::uint64_t seed,
                           double& height, double gap = 0.2) {
    gf::fill::FillDef fill;
    fill.count = n;
    fill.dumbbell_fraction = x_db;
    fill.seed = seed;
    fill.gap = gap;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    height = gf::fill::lattice_height(shape, width, n, x_db, fill.gap);
    fill.region = {-width / 2, width / 2, 0, height};
    return gf::fill::place(shape, fill);
}

/// 60 discs poured into a box 10 wide and settled (kinetic energy per body
/// below 1e-6 M g d, as tests/settle; a caged rattler may keep spinning),
/// shared by the tests that need a pile at rest.
const DiscSim& settled_pile() {
    static const DiscSim pile = [] {
        gf::shape::Disc shape;
        double h = 0;
        std::vector<BodyInit> b = pour(shape, 60, 10, 0.0, 5, h);
        DiscSim sim({}, shape, {}, gf::boundary::Box({-5, 5, 0, h + 1}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        sim.run_until_settled(1e-6, 60.0, 1000, 2.0);
        return sim;
    }();
    return pile;
}

/// Bitwise equality of every body column, body by body (matched by stable id:
/// the dense order depends on when each twin last sorted).
bool same_state(const gf::Bodies& p, const gf::Bodies& q) {
    if (p.size() != q.size()) return false;
    gf::Bodies& a = const_cast<gf::Bodies&>(p);
    gf::Bodies& b = const_cast<gf::Bodies&>(q);
    const auto ca = a.doubles(), cb = b.doubles();
    for (std::size_t i = 0; i < a.size(); ++i) {
        std::size_t j = 0;
        while (j < b.size() && b.id[j] != a.id[i]) ++j;
        if (j == b.size()) return false;
        for (std::size_t k = 0; k < ca.size(); ++k)
            if (std::bit_cast<std::uint64_t>((*ca[k])[i]) != std::bit_cast<std::uint64_t>((*cb[k])[j])) return false;
    }
    return true;
}

}  // namespace

// ---- build_pairs against the brute force ------------------------------------------

BOOST_AUTO_TEST_CASE(build_pairs_matches_brute_force_on_random_sparse_mixed_radii) {
    for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
        gf::Random rng(seed);
        Cloud discs, bodies;
        for (int i = 0; i < 400; ++i) {
            const double x = rng.uniform(-40, 40), y = rng.uniform(-25, 25), r = rng.uniform(0.25, 1.0);
            discs.add_disc(x, y, r);
        }
        // two-circle bodies (touching circles of random size and orientation):
        // the same-body pair is within the cut-off and must be skipped
        for (index_t b = 0; b < 200; ++b) {
            const double x = rng.uniform(-40, 40), y = rng.uniform(-25, 25), r = rng.uniform(0.25, 1.0);
            const double t = rng.angle();
            bodies.add(x - r * std::cos(t), y - r * std::sin(t), r, b, gf::circle_key(b, 0));
            bodies.add(x + r * std::cos(t), y + r * std::sin(t), r, b, gf::circle_key(b, 1));
        }
        const std::size_t n1 = check_against_brute_force(discs, 0.3, false, "sparse discs");
        const std::size_t n2 = check_against_brute_force(bodies, 0.3, true, "sparse two-circle bodies");
        // a zero skin and a skin larger than any radius change the cell size
        const std::size_t n3 = check_against_brute_force(discs, 0.0, false, "sparse discs, skin 0");
        const std::size_t n4 = check_against_brute_force(discs, 2.5, false, "sparse discs, skin 2.5");
        BOOST_TEST_MESSAGE("seed " << seed << ": " << n1 << " / " << n2 << " / " << n3 << " / " << n4 << " pairs");
        // non-vacuous: about 150 pairs expected at this density for skin 0.3
        BOOST_TEST(n1 > 50u);
        BOOST_TEST(n2 > 20u);
        BOOST_TEST(n4 > n1);
    }
}

BOOST_AUTO_TEST_CASE(build_pairs_matches_brute_force_on_dense_hexagonal_packing) {
    // touching discs of diameter sqrt(2) on a hexagonal lattice: every disc has
    // its 6 neighbours at 2r < cut = 2r + 0.3, the next shell is at 2r sqrt(3) > cut
    const int rows = 40, cols = 40;
    const double a = 2 * disc_radius;
    Cloud c;
    for (int i = 0; i < rows; ++i)
        for (int j = 0; j < cols; ++j)
            c.add_disc((j + 0.5 * (i % 2)) * a, i * a * std::numbers::sqrt3 / 2, disc_radius);
    const std::size_t n = check_against_brute_force(c, 0.3, false, "hexagonal packing");
    // bonds: (cols - 1) per row, (2 cols - 1) between consecutive rows
    BOOST_TEST(n == static_cast<std::size_t>(rows * (cols - 1) + (rows - 1) * (2 * cols - 1)));
}

BOOST_AUTO_TEST_CASE(build_pairs_handles_circles_exactly_on_cell_boundaries) {
    {
        // r = 0.5, skin = 1: cell = 2 exactly, the grid origin at 0 (the lowest
        // circle); a square lattice of spacing 1 puts every other row and column
        // exactly on a cell boundary. Pairs: spacing 1 and sqrt 2 (< 2); the
        // distance-2 neighbours tie with the cut-off exactly and are excluded
        // (strict <) by both.
        const int L = 13;
        Cloud c;
        for (int i = 0; i < L; ++i)
            for (int j = 0; j < L; ++j) c.add_disc(j, i, 0.5);
        const std::size_t n = check_against_brute_force(c, 1.0, false, "unit lattice on cell boundaries");
        BOOST_TEST(n == static_cast<std::size_t>(2 * L * (L - 1) + 2 * (L - 1) * (L - 1)));
    }
    {
        // the production cell 2 r + skin (sqrt 2 + 0.3, not representable):
        // circles at x0 + k * cell computed in floating point and one ulp on
        // either side, so some land in each of the two cells of a boundary
        const double cell = 2 * disc_radius + 0.3;
        Cloud c;
        c.add_disc(0, 0, disc_radius);  // fixes the grid origin at (0, 0)
        for (int k = 1; k < 12; ++k)
            for (int m = 0; m < 12; m += 3) {
                const double xb = k * cell, yb = m * cell;
                c.add_disc(xb, yb + 0.35, disc_radius);
                c.add_disc(std::nextafter(xb, 0.0), yb + 1.2, disc_radius);
                c.add_disc(std::nextafter(xb, 1e9), yb - 0.6, disc_radius);
                c.add_disc(xb - 0.8, std::nextafter(yb, 1e9) + 0.0, disc_radius);
                c.add_disc(xb + 0.8, std::nextafter(yb, -1e9), disc_radius);
            }
        const std::size_t n = check_against_brute_force(c, 0.3, false, "circles at production cell boundaries");
        BOOST_TEST(n > 100u);
    }
}

BOOST_AUTO_TEST_CASE(build_pairs_single_cell_and_degenerate_sizes) {
    // all circles inside one cell (a square of side 1 < cell 1.714): every
    // pair is within the cut (distance < sqrt 2 < 2 r + skin)
    gf::Random rng(3);
    Cloud c;
    for (int i = 0; i < 30; ++i) c.add_disc(rng.uniform(0, 1), rng.uniform(0, 1), disc_radius);
    gf::neighbor::ContactList<2> list;
    gf::neighbor::CellGrid grid;
    gf::neighbor::build_pairs(list, grid, c.x.data(), c.y.data(), c.r.data(), nullptr, c.key.data(), c.size(),
                              disc_radius, 0.3);
    BOOST_TEST(grid.nx == 1);
    BOOST_TEST(grid.ny == 1);
    BOOST_TEST(check_against_brute_force(c, 0.3, false, "single cell") == 30u * 29u / 2u);
    // one circle and none: no pairs, no crash
    Cloud one;
    one.add_disc(3, 4, 0.5);
    BOOST_TEST(check_against_brute_force(one, 0.3, false, "one circle") == 0u);
    gf::neighbor::build_pairs(list, grid, nullptr, nullptr, nullptr, nullptr, nullptr, 0, 0.5, 0.3);
    BOOST_TEST(list.size() == 0u);
}

BOOST_AUTO_TEST_CASE(simulation_lists_match_brute_force_after_running) {
    gtest::QuietWarnings quiet;
    {
        // a settled pile of discs
        DiscSim sim = settled_pile();
        sim.request_rebuild();
        sim.step();  // the rebuild happens after the drift: positions now are those it used
        check_simulation_list(sim, "settled disc pile");
    }
    {
        // 80 dumbbells falling and colliding: check the rebuilt list several times,
        // and the Verlet guarantee (every touching pair listed) at every 10th step
        gf::shape::Dumbbell shape;
        double h = 0;
        std::vector<BodyInit> b = pour(shape, 80, 30, 1.0, 9, h, 0.05);
        DumbbellSim sim({}, shape, {}, gf::boundary::Box({-15, 15, 0, h + 1}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        std::size_t touching = 0;
        for (int round = 0; round < 5; ++round) {
            for (int s = 0; s < 6000; ++s) {
                sim.step();
                if (s % 10 == 0) touching += check_touching_are_listed(sim);
            }
            sim.request_rebuild();
            sim.step();
            check_simulation_list(sim, "dumbbells");
        }
        BOOST_TEST_MESSAGE("dumbbells: " << sim.rebuild_count() << " rebuilds, " << touching
                                         << " touching pairs summed over the checks");
        BOOST_TEST(touching > 1000u);          // the guarantee was exercised on real contacts
        BOOST_TEST(sim.rebuild_count() > 20);  // and across rebuilds triggered by the skin
    }
    {
        // a mixture (half dumbbells): one-circle and two-circle bodies together
        gf::shape::Mixture shape;
        double h = 0;
        std::vector<BodyInit> b = pour(shape, 80, 30, 0.5, 4, h, 0.05);
        MixtureSim sim({}, shape, {}, gf::boundary::Box({-15, 15, 0, h + 1}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        std::size_t touching = 0;
        for (int s = 0; s < 30000; ++s) {
            sim.step();
            if (s % 10 == 0) touching += check_touching_are_listed(sim);
        }
        sim.request_rebuild();
        sim.step();
        check_simulation_list(sim, "mixture");
        BOOST_TEST_MESSAGE("mixture: " << touching << " touching pairs summed over the checks");
        BOOST_TEST(touching > 1000u);
    }
}

// ---- histories across rebuilds -----------------------------------------------------

namespace {
/// Where a pair is in the list and whether its first circle is body `id`.
struct PairInfo {
    bool listed = false;
    bool a_is = false;
    std::size_t k = 0;
};
template <class Sim>
PairInfo pair_info(const Sim& sim, std::uint64_t key, std::int64_t id) {
    PairInfo p;
    const auto& l = sim.pair_list();
    for (std::size_t k = 0; k < l.size(); ++k)
        if (l.key[k] == key) {
            p.listed = true;
            p.k = k;
            p.a_is = sim.bodies().id[static_cast<std::size_t>(l.a[k])] == id;
        }
    return p;
}

/// Follows the tangential history of the contact between discs `ia` and `ib`
/// (body ids) in a fixed sense, ia relative to ib, whatever the list's
/// orientation, and checks it step by step against the law's update written
/// out here: while the contact sticks (|F_t| < mu |F_n|),
///   xi_new = P_n(xi_old + v_t dt),
/// v_t the tangential velocity of ia's contact point relative to ib's at the
/// half step (reconstructed from the end-of-step velocities and forces), P_n
/// the projection onto the current tangent line. A history carried over a
/// rebuild with the wrong sense is off by 2 |xi|.
struct HistoryTracker {
    std::int64_t ia, ib;
    double xi_x = 0, xi_y = 0;
    bool live = false;
    int sticking_steps = 0;
    double worst = 0;  ///< largest |xi_new - prediction| / |xi_new|

    void after_step(const DiscSim& sim) {
        const std::uint64_t key = gf::pair_key(gf::circle_key(ia, 0), gf::circle_key(ib, 0));
        const PairInfo p = pair_info(sim, key, ia);
        const auto& l = sim.pair_list();
        const double sgn = p.a_is ? 1.0 : -1.0;
        const double hx = p.listed ? sgn * l.history[0][p.k] : 0.0, hy = p.listed ? sgn * l.history[1][p.k] : 0.0;
        const bool now_live = hx != 0 || hy != 0;
        if (now_live && live) {
            const gf::Bodies& B = sim.bodies();
            const std::size_t i = sim.index_of(ia), j = sim.index_of(ib);
            const double dt = sim.def().dt, half = 0.5 * dt, g = sim.def().gravity;
            const double rx = B.x[i] - B.x[j], ry = B.y[i] - B.y[j], d = std::hypot(rx, ry);
            const double nx = rx / d, ny = ry / d;
            // half-step velocities: undo the second half kick
            const double vxi = B.vx[i] - half * B.fx[i] * B.inv_mass[i];
            const double vyi = B.vy[i] - half * (B.fy[i] * B.inv_mass[i] - g);
            const double wi = B.omega[i] - half * B.torque[i] * B.inv_inertia[i];
            const double vxj = B.vx[j] - half * B.fx[j] * B.inv_mass[j];
            const double vyj = B.vy[j] - half * (B.fy[j] * B.inv_mass[j] - g);
            const double wj = B.omega[j] - half * B.torque[j] * B.inv_inertia[j];
            const double roll = B.radius[i] * wi + B.radius[j] * wj;
            const double vrx = vxi - vxj + roll * ny, vry = vyi - vyj - roll * nx;  // - roll perp(n)
            const double vn = vrx * nx + vry * ny;
            double px = xi_x + (vrx - vn * nx) * dt, py = xi_y + (vry - vn * ny) * dt;
            const double pn = px * nx + py * ny;
            px -= pn * nx;
            py -= pn * ny;
            // sticking? force on a: F_n = F . n_a, |F_t| = |torque on a| / R_a
            const double fn = sgn * (l.out_fx[p.k] * nx + l.out_fy[p.k] * ny);
            const double ft = std::fabs(l.out_nxft[p.k]);
            if (ft < 0.5 * std::fabs(fn) * (1 - 1e-9)) {
                ++sticking_steps;
                worst = std::max(worst, std::hypot(hx - px, hy - py) / std::hypot(hx, hy));
            }
        }
        xi_x = hx;
        xi_y = hy;
        live = now_live;
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(one_sliding_contact_is_bitwise_unchanged_by_forced_rebuilds) {
    // Disc A on the base, disc B leaning on it against the left wall: B slides
    // down the wall and pushes A away along the base; the A-B contact lasts
    // about 3.2 time units, sticking first and then at the Coulomb limit.
    // One twin rebuilds before every step, the other only when the skin asks.
    //
    // Why bitwise: there is one pair, so each disc's force is the same terms
    // summed in the same order in both runs (the pair first, then its walls in
    // segment order); a rebuild of a Disc scene changes no state (no axes to
    // re-synchronise; the sort only permutes); the history is copied by key.
    // The pair's orientation (which disc is `a`) must stay the same (checked);
    // the next test moves a disc across a cell boundary in contact.
    const double s = 1.0;  // horizontal separation of the centres
    std::vector<BodyInit> b(2);
    b[0].x = -5 + disc_radius + s;
    b[0].y = disc_radius;
    b[1].x = -5 + disc_radius;
    b[1].y = disc_radius + std::sqrt(2 * disc_radius * 2 * disc_radius - s * s);
    DiscSim normal({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    normal.keep_contact_records(true);  // the tests read the per-contact forces
    DiscSim forced = normal;
    const std::uint64_t key = gf::pair_key(gf::circle_key(0, 0), gf::circle_key(1, 0));
    HistoryTracker track_forced{0, 1}, track_normal{0, 1};
    int contact_steps = 0, sliding_steps = 0, first_mismatch = -1;
    std::int64_t rebuilds_in_contact = 0;
    bool orientation_fixed = true;
    const bool a_is_0 = pair_info(normal, key, 0).a_is;
    for (int step = 0; step < 40000; ++step) {
        forced.request_rebuild();
        forced.step();
        const std::int64_t before = normal.rebuild_count();
        normal.step();
        track_forced.after_step(forced);
        track_normal.after_step(normal);
        const auto hn = normal.pair_history(0, 2), hf = forced.pair_history(0, 2);
        const bool equal = same_state(normal.bodies(), forced.bodies()) &&
                           std::bit_cast<std::uint64_t>(hn[0]) == std::bit_cast<std::uint64_t>(hf[0]) &&
                           std::bit_cast<std::uint64_t>(hn[1]) == std::bit_cast<std::uint64_t>(hf[1]);
        if (!equal && first_mismatch < 0) first_mismatch = step;
        orientation_fixed =
            orientation_fixed && pair_info(normal, key, 0).a_is == a_is_0 && pair_info(forced, key, 0).a_is == a_is_0;
        if (hn[0] != 0 || hn[1] != 0) {
            ++contact_steps;
            rebuilds_in_contact += normal.rebuild_count() - before;
            if (track_normal.live) {
                const PairInfo p = pair_info(normal, key, 0);
                const auto& l = normal.pair_list();
                const auto& B = normal.bodies();
                const auto i = static_cast<std::size_t>(l.a[p.k]), j = static_cast<std::size_t>(l.b[p.k]);
                const double rx = B.x[i] - B.x[j], ry = B.y[i] - B.y[j], d = std::hypot(rx, ry);
                const double fn = (l.out_fx[p.k] * rx + l.out_fy[p.k] * ry) / d;
                if (std::fabs(l.out_nxft[p.k]) > 0.5 * std::fabs(fn) * (1 - 1e-9)) ++sliding_steps;
            }
        }
    }
    BOOST_TEST_MESSAGE("contact for " << contact_steps << " steps (" << sliding_steps << " at the Coulomb limit), "
                                      << rebuilds_in_contact << " skin rebuilds in contact; forced "
                                      << forced.rebuild_count() << " rebuilds; history update residual "
                                      << track_forced.worst << " over " << track_forced.sticking_steps
                                      << " sticking steps");
    BOOST_TEST(orientation_fixed);
    BOOST_TEST(first_mismatch == -1, "twins differ from step " << first_mismatch);
    // 1e-9: the update recomputed here differs from the law's by round-off
    // (reconstructed half-step velocities, other operation order), ~1e-12 of xi;
    // a history lost or mis-signed at a rebuild is off by 1 or 2
    BOOST_TEST(track_forced.worst < 1e-9);
    BOOST_TEST(track_normal.worst < 1e-9);
    // the scene does what it is meant to: a long contact, sliding part of the
    // time, crossed by skin rebuilds of the normal twin as well
    BOOST_TEST(contact_steps > 20000);
    BOOST_TEST(track_forced.sticking_steps > 10000);
    BOOST_TEST(sliding_steps > 1000);
    BOOST_TEST(rebuilds_in_contact >= 2);
}

BOOST_AUTO_TEST_CASE(history_keeps_its_sense_when_the_pair_orientation_flips) {
    // Regression (found by this test): the tangential history xi is the
    // displacement of circle `a` relative to circle `b`, and a rebuild copies
    // it by the order-independent key. If the list oriented a pair by cell or
    // index order, the orientation could flip at a rebuild while xi kept its
    // sign: the spring would suddenly pull the wrong way. build_pairs now
    // orients every pair by the circles' stable keys.
    //
    // Scene: disc C in the lower left corner fixes the grid origin, so the
    // cells are fixed in space; disc B on the base, disc A on top of B, left of
    // its apex, rolls off to the left, out of B's grid cell while in contact
    // (the case where cell order would flip the pair).
    const double cell = 2 * disc_radius + 0.3;
    std::vector<BodyInit> b(3);
    b[0].x = -10 + disc_radius;  // C
    b[0].y = disc_radius;
    b[1].x = b[0].x + 3.45 * cell;  // B, 0.45 cell right of a cell boundary
    b[1].y = disc_radius;
    const double off = 0.5;
    b[2].x = b[1].x - off;  // A
    b[2].y = disc_radius + std::sqrt(2.0 - off * off) - 1e-4;
    DiscSim normal({}, {}, {}, gf::boundary::Box({-10, 10, 0, 10}), b);
    normal.keep_contact_records(true);  // the tests read the per-contact forces
    DiscSim forced = normal;
    const std::uint64_t key = gf::pair_key(gf::circle_key(1, 0), gf::circle_key(2, 0));
    HistoryTracker track_forced{2, 1}, track_normal{2, 1};
    // the premise, independent of how the list orders a pair: A leaves B's
    // grid column while they touch (the grid's origin is C's centre, the
    // leftmost circle)
    auto column = [&](const DiscSim& sim, std::int64_t id) {
        const auto& B = sim.bodies();
        return std::floor((B.x[sim.index_of(id)] - B.x[sim.index_of(0)]) / cell);
    };
    bool left_the_column_in_contact = false, flipped_in_contact = false;
    const bool a_was = pair_info(forced, key, 2).a_is;
    int first_mismatch = -1;
    for (int step = 0; step < 25000; ++step) {
        forced.request_rebuild();
        forced.step();
        normal.step();
        track_forced.after_step(forced);
        track_normal.after_step(normal);
        if (first_mismatch < 0 && !same_state(normal.bodies(), forced.bodies())) first_mismatch = step;
        if (track_forced.live) {
            left_the_column_in_contact = left_the_column_in_contact || column(forced, 2) != column(forced, 1);
            flipped_in_contact = flipped_in_contact || pair_info(forced, key, 2).a_is != a_was;
        }
    }
    BOOST_TEST_MESSAGE("A left B's column in contact: "
                       << left_the_column_in_contact << "; the list's orientation flipped in contact: "
                       << flipped_in_contact << "; history update residual: forced " << track_forced.worst
                       << ", normal " << track_normal.worst << " (" << track_forced.sticking_steps
                       << " sticking steps); twins differ from step " << first_mismatch);
    BOOST_TEST(left_the_column_in_contact);
    BOOST_TEST(track_forced.sticking_steps > 10000);
    // 1e-9: round-off of the recomputed update (previous test); a history
    // carried over with the wrong sense is off by 2
    BOOST_TEST(track_forced.worst < 1e-9);
    BOOST_TEST(track_normal.worst < 1e-9);
    // with histories independent of the pair's orientation, one pair gives
    // bitwise equal twins (previous test)
    BOOST_TEST(first_mismatch == -1);
}

BOOST_AUTO_TEST_CASE(many_body_forced_rebuilds_agree_with_normal_run) {
    // part 1: the settled pile. Forced rebuilds every step vs none at all (the
    // pile does not move enough to need one): the pair list is rebuilt from the
    // same cells, so it comes out in the same order and every sum is the same:
    // bitwise equal. A history lost or changed at a rebuild would let the pile
    // creep (its friction is held by the springs).
    {
        const DiscSim& pile = settled_pile();
        DiscSim normal = pile, forced = pile;
        for (int s = 0; s < 5000; ++s) {
            forced.request_rebuild();
            forced.step();
            normal.step();
        }
        BOOST_TEST(normal.rebuild_count() == pile.rebuild_count());
        BOOST_TEST(same_state(normal.bodies(), forced.bodies()));
    }
    // part 2: 60 discs poured into a box, 3.6 time units of falling, impacts and
    // settling (about 40 skin rebuilds). Here circles change cells, the forced
    // twin's list comes out in another order, and a circle's contact forces
    // are summed in another order: the last bit changes, and the collisions
    // amplify it. With orientation-consistent histories the twins stay
    // bitwise equal for 3.2 time units and then differ by 1e-15 growing to
    // about 2e-11 at 3.6 (measured).
    // Tolerance 1e-8 d: 500 times that, for round-off entering elsewhere on
    // another platform; a mis-signed history gives 1e-3 to 1e-1.
    {
        gf::shape::Disc shape;
        double h = 0;
        std::vector<BodyInit> b = pour(shape, 60, 10, 0.0, 5, h);
        DiscSim normal({}, shape, {}, gf::boundary::Box({-5, 5, 0, h + 1}), b);
        normal.keep_contact_records(true);  // the tests read the per-contact forces
        DiscSim forced = normal;
        for (int s = 0; s < 36000; ++s) {
            forced.request_rebuild();
            forced.step();
            normal.step();
        }
        double worst = 0;
        for (std::size_t i = 0; i < normal.size(); ++i) {
            const std::size_t j = forced.index_of(normal.bodies().id[i]);
            worst = std::max({worst, std::fabs(normal.bodies().x[i] - forced.bodies().x[j]),
                              std::fabs(normal.bodies().y[i] - forced.bodies().y[j])});
        }
        BOOST_TEST_MESSAGE("pour, 36000 steps: normal " << normal.rebuild_count() << " rebuilds; largest position "
                                                        << "difference from the forced twin " << worst);
        BOOST_TEST(normal.rebuild_count() >= 20);
        BOOST_TEST(worst < 1e-8);
    }
}

// ---- when the list is rebuilt ----------------------------------------------------------

BOOST_AUTO_TEST_CASE(no_rebuild_while_the_bodies_are_at_rest) {
    {
        // eight discs resting on the base near their Hertz balance, 2 apart:
        // nothing moves beyond the decaying bounce, so the constructor's build
        // is the only one in 10 time units
        std::vector<BodyInit> b(8);
        const double delta = std::pow((std::numbers::pi / 2) / (2.0e6 * std::sqrt(disc_radius)), 2.0 / 3.0);
        for (std::size_t k = 0; k < b.size(); ++k) {
            b[k].x = -7 + 2.0 * static_cast<double>(k);
            b[k].y = disc_radius - 0.5 * delta;
        }
        DiscSim sim({}, {}, {}, gf::boundary::Box({-9, 9, 0, 5}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        sim.run(100000);
        double moved = 0;
        for (std::size_t i = 0; i < sim.size(); ++i) {
            const std::size_t k = static_cast<std::size_t>(sim.bodies().id[i]);
            moved = std::max(moved, std::hypot(sim.bodies().x[i] - b[k].x, sim.bodies().y[i] - b[k].y));
        }
        BOOST_TEST_MESSAGE("discs at rest on the base: moved at most " << moved << ", " << sim.rebuild_count()
                                                                       << " rebuild(s)");
        BOOST_TEST(moved < 1e-4);  // half the Hertz overlap (3e-4): the settling from 0.5 delta to delta
        BOOST_TEST(sim.rebuild_count() == 1);
    }
    {
        // the settled pile creeps a little (kinetic energy per body < 1e-6 M g d)
        // but no circle gets near skin/2 in 2 time units: no rebuild either
        DiscSim sim = settled_pile();
        const std::int64_t before = sim.rebuild_count();
        std::vector<double> x0 = sim.bodies().x, y0 = sim.bodies().y;
        sim.run(20000);
        double moved = 0;
        for (std::size_t i = 0; i < sim.size(); ++i)
            moved = std::max(moved, std::hypot(sim.bodies().x[i] - x0[i], sim.bodies().y[i] - y0[i]));
        BOOST_TEST_MESSAGE("settled pile: moved at most " << moved << " in 20000 steps");
        BOOST_TEST_REQUIRE(moved < 0.5 * sim.def().skin);  // the premise: nobody moved beyond skin/2
        BOOST_TEST(sim.rebuild_count() == before);
    }
}

namespace {
/// Steps `sim`, mirroring the skin criterion with the circles' positions: at
/// each step the count must increase exactly when some circle has moved more
/// than skin/2 since the last rebuild (displacements checked in the same
/// squared form, so the decision is the same to the last bit).
template <class Sim>
int check_rebuild_criterion(Sim& sim, int steps) {
    const double lim = 0.25 * sim.def().skin * sim.def().skin;
    auto positions = [&] {
        const gf::CircleView c = sim.circles();
        return std::pair{std::vector<double>(c.x, c.x + c.n), std::vector<double>(c.y, c.y + c.n)};
    };
    auto [rx, ry] = positions();
    int rebuilds = 0;
    for (int s = 0; s < steps; ++s) {
        const std::int64_t before = sim.rebuild_count();
        sim.step();
        const gf::CircleView c = sim.circles();
        double worst = 0;
        for (std::size_t i = 0; i < c.n; ++i) {
            const double dx = c.x[i] - rx[i], dy = c.y[i] - ry[i];
            worst = std::max(worst, dx * dx + dy * dy);
        }
        const bool rebuilt = sim.rebuild_count() != before;
        BOOST_TEST(rebuilt == (worst > lim), "step " << s << ": moved " << std::sqrt(worst) << ", rebuilt " << rebuilt);
        if (rebuilt) {
            ++rebuilds;
            std::tie(rx, ry) = positions();
        }
    }
    return rebuilds;
}
}  // namespace

BOOST_AUTO_TEST_CASE(rebuild_exactly_when_a_circle_moved_more_than_half_the_skin) {
    {
        // one disc falling freely: y = y0 - t^2/2, first rebuild when the drop
        // exceeds 0.15, at t = sqrt(0.3) = 0.548 (step 5478)
        std::vector<BodyInit> b(1);
        b[0].y = 8;
        DiscSim sim({}, {}, {}, gf::boundary::Box({-5, 5, 0, 10}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        int first = -1;
        for (int s = 0; s < 6000 && first < 0; ++s) {
            sim.step();
            if (sim.rebuild_count() > 1) first = s + 1;
        }
        BOOST_TEST_MESSAGE("free fall: first rebuild at step " << first);
        BOOST_TEST(std::abs(first - 5478) <= 1);  // +-1 step: where exactly 0.15 falls within a step
        DiscSim again({}, {}, {}, gf::boundary::Box({-5, 5, 0, 10}), b);
        again.keep_contact_records(true);  // the tests read the per-contact forces
        BOOST_TEST(check_rebuild_criterion(again, 10000) >= 3);
    }
    {
        // a dumbbell spinning in place: its circles move by rotation only; a
        // rebuild when the chord 2 (1/2) sin(dtheta/2) exceeds 0.15, i.e. every
        // dtheta = 2 asin(0.15) = 0.3011 rad: 1506 steps at omega = 2
        gf::SimulationDef def;
        def.gravity = 0;
        std::vector<BodyInit> b(1);
        b[0].kind = BodyKind::dumbbell;
        b[0].y = 5;
        b[0].omega = 2;
        DumbbellSim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 10}), b);
        sim.keep_contact_records(true);  // the tests read the per-contact forces
        const int n = check_rebuild_criterion(sim, 20000);
        BOOST_TEST_MESSAGE("spinning dumbbell: " << n << " rebuilds in 20000 steps");
        BOOST_TEST(n == 20000 / 1506);  // 13: rotation counts as displacement
    }
}

// ContactList::carry_over_from gives each new contact the history its key had
// in the old list, zero for a new key or an erased one, on both of its paths:
// dense keys (the index by the key's high half) and sparse keys (beyond the
// index's reach: the binary search). Reference: a linear search of the old
// keys. The bug it catches: a key matched to its neighbour in the index (an
// off-by-one in the offsets), a key of another circle a with the same low
// half, or an erased key carried over.
BOOST_AUTO_TEST_CASE(carry_over_finds_each_key_on_both_paths) {
    std::mt19937_64 rng(11);
    for (const std::uint64_t a_range : {std::uint64_t{3000}, std::uint64_t{1} << 31}) {  // dense, sparse
        std::uniform_int_distribution<std::uint64_t> ka(0, a_range - 1), kb(0, 40);
        std::vector<std::uint64_t> old_keys;
        for (int q = 0; q < 4000; ++q) old_keys.push_back((ka(rng) << 32) | kb(rng));
        std::sort(old_keys.begin(), old_keys.end());
        old_keys.erase(std::unique(old_keys.begin(), old_keys.end()), old_keys.end());
        std::array<std::vector<double>, 2> old_hist;
        for (std::size_t q = 0; q < old_keys.size(); ++q) {
            old_hist[0].push_back(1.0 + static_cast<double>(q));
            old_hist[1].push_back(-0.5 - static_cast<double>(q));
        }
        gf::neighbor::ContactList<2> list;
        // half the new keys are old ones (in a shuffled order), half are new
        std::vector<std::uint64_t> fresh = old_keys;
        std::shuffle(fresh.begin(), fresh.end(), rng);
        fresh.resize(fresh.size() / 2);
        for (int q = 0; q < 2000; ++q) fresh.push_back((ka(rng) << 32) | (41 + kb(rng)));  // low halves the old never had
        fresh.push_back(old_keys.back() + 1);  // beyond the last old key
        for (std::size_t q = 0; q < fresh.size(); ++q) list.push(0, 0, fresh[q]);
        auto erased = [](std::uint64_t k) { return (k & 7) == 3; };
        list.carry_over_from(old_keys, old_hist, erased);
        std::size_t carried = 0;
        for (std::size_t q = 0; q < fresh.size(); ++q) {
            const auto it = std::find(old_keys.begin(), old_keys.end(), fresh[q]);
            const bool found = it != old_keys.end() && !erased(fresh[q]);
            const auto slot = static_cast<std::size_t>(it - old_keys.begin());
            const double e0 = found ? old_hist[0][slot] : 0.0, e1 = found ? old_hist[1][slot] : 0.0;
            BOOST_TEST(list.history[0][q] == e0, "key " << fresh[q] << " (keys up to " << a_range << ")");
            BOOST_TEST(list.history[1][q] == e1);
            carried += found ? 1 : 0;
        }
        BOOST_TEST(carried > old_keys.size() / 3);  // the test holds carried keys, not only zeros
    }
}
