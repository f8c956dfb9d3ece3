// Reinsertion on top: no overlap ever, deterministic for a seed, N constant,
// velocity scaled, no contact history of the reinserted body after the rebuild
// that follows; and each ReinsertionDef key's effect (speed_factor, gap,
// band_height, attempts_per_level) and its checks, on the Reinserter alone
// and through the Simulation.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using gf::boundary::BaseOrifices;

namespace {
using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, BaseOrifices>;

/// 600 bodies (half dumbbells) in a silo 20 wide with an opening of 7: filled,
/// briefly settled (make_silo), then opened (make_open_silo).
template <class S = Sim, class... Observers>
S make_silo(std::uint64_t seed, Observers... observers) {
    gf::shape::Mixture shape;
    gf::fill::FillDef fill;
    fill.count = 600;
    fill.dumbbell_fraction = 0.5;
    fill.seed = 9;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    const double h = gf::fill::lattice_height(shape, 20, fill.count, 0.5);
    fill.region = {-10, 10, 0, h};
    BaseOrifices::Def d;
    d.half_width = 10;
    d.wall_height = h + 5;
    d.orifices = {{-3.5, 3.5}};
    gf::SimulationDef def;
    def.seed = seed;
    S sim(def, shape, {}, BaseOrifices{d}, gf::fill::place(shape, fill), observers...);
    sim.run(150000);  // 15 time units: the pour has landed
    return sim;
}
template <class S = Sim, class... Observers>
S make_open_silo(std::uint64_t seed, Observers... observers) {
    S sim = make_silo<S>(seed, observers...);
    sim.open_orifices();
    return sim;
}

/// Contacts of the body with stable id `id` in the pair and wall lists: how
/// many are listed, how many hold a non-zero history, and how many touch.
struct BodyContacts {
    std::size_t listed = 0, with_history = 0, touching = 0;
};
BodyContacts contacts_of(const Sim& sim, std::int64_t id) {
    BodyContacts r;
    const gf::CircleView c = sim.circles();
    const auto& P = sim.pair_list();
    for (std::size_t k = 0; k < P.size(); ++k) {
        const auto lo = static_cast<std::int64_t>(P.key[k] >> 32) / 2, hi = static_cast<std::int64_t>(P.key[k] & 0xffffffffu) / 2;
        if (lo != id && hi != id) continue;
        ++r.listed;
        if (P.history[0][k] != 0.0 || P.history[1][k] != 0.0) ++r.with_history;
        const auto i = static_cast<std::size_t>(P.a[k]), j = static_cast<std::size_t>(P.b[k]);
        if (std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]) < c.radius[i] + c.radius[j]) ++r.touching;
    }
    const auto& W = sim.wall_list();
    const auto& segs = sim.boundary().segments();
    for (std::size_t k = 0; k < W.size(); ++k) {
        if (gf::geometry::wall_key_circle(W.key[k]) / 2 != id) continue;
        ++r.listed;
        if (W.history[0][k] != 0.0 || W.history[1][k] != 0.0) ++r.with_history;
        const auto i = static_cast<std::size_t>(W.a[k]);
        const auto& sg = segs[static_cast<std::size_t>(W.b[k])];
        if (gf::geometry::distance2(sg, c.x[i], c.y[i]) < c.radius[i] * c.radius[i]) ++r.touching;
    }
    return r;
}

}  // namespace

BOOST_AUTO_TEST_CASE(reinsertion_never_overlaps_and_is_deterministic) {
    gtest::QuietWarnings quiet;
    Sim a = make_open_silo(77), b = make_open_silo(77), c = make_open_silo(78);
    const std::size_t n = a.size();
    std::size_t checked = 0, had_history = 0, pending_checked = 0;
    // bodies reinserted in the previous step: their histories are erased at the
    // rebuild that the reinsertion requests, i.e. in the next step
    std::vector<std::int64_t> pending;
    for (int s = 0; s < 50000; ++s) {  // 5 time units of discharge
        const std::size_t before = a.discharges().size();
        a.step();
        b.step();
        c.step();
        // Histories of a reinserted body: after the rebuild that follows its
        // reinsertion, none of its listed pair or wall contacts holds a history
        // and none touches (it was put where it touches nobody, at rest).
        // Measured: 1 of the 21 reinserted bodies still held a tangential spring
        // from its exit (most leave in free fall), so for that one the check is
        // not vacuous. Bug it catches: springs carried over to the new place
        // (the erased-id filter of the rebuild lost, together with a force loop
        // that keeps the history of a listed pair that does not touch: the
        // library's zeroes it, which alone would hide the first), a
        // reinsertion that lands on a neighbour (it would touch and load a
        // spring). Not caught here: a rebuild not requested after a
        // reinsertion (the body's stale contacts do not touch either).
        for (const std::int64_t id : pending) {
            const BodyContacts now = contacts_of(a, id);
            BOOST_TEST(now.with_history == 0u, "reinserted body " << id << " carries " << now.with_history
                                                                  << " histories");
            BOOST_TEST(now.touching == 0u);
            ++pending_checked;
        }
        pending.clear();
        for (std::size_t e = before; e < a.discharges().size(); ++e) {
            const std::size_t idx = a.index_of(a.discharges()[e].body);
            // its contacts from the exit place, still listed until the next rebuild
            if (contacts_of(a, a.discharges()[e].body).with_history > 0) ++had_history;
            pending.push_back(a.discharges()[e].body);
            // exact: a reinserted body touches nobody (bounding circles apart)
            BOOST_TEST(gtest::min_gap(a, idx) > 0.0);
            // speed factor 0: at rest, forces cleared
            BOOST_TEST(a.bodies().vx[idx] == 0.0);
            BOOST_TEST(a.bodies().vy[idx] == 0.0);
            BOOST_TEST(a.bodies().omega[idx] == 0.0);
            // on top: in the band above the bed's top at opening
            BOOST_TEST(a.bodies().y[idx] > a.reinsertion_band_bottom());
            ++checked;
        }
        BOOST_TEST_REQUIRE(a.size() == n);
    }
    BOOST_TEST_MESSAGE(checked << " reinsertions checked, " << had_history
                               << " of them with a contact history left from the exit, " << pending_checked
                               << " checked after the next rebuild");
    BOOST_TEST(checked > 20u);
    BOOST_TEST(pending_checked + pending.size() == checked);
    // the same seed gives the same discharge, bit for bit; another seed does not
    BOOST_TEST(a.discharges().size() == b.discharges().size());
    bool same = true;
    for (std::size_t k = 0; k < a.size(); ++k)
        same = same && a.bodies().x[k] == b.bodies().x[k] && a.bodies().y[k] == b.bodies().y[k] &&
               a.bodies().theta[k] == b.bodies().theta[k];
    BOOST_TEST(same);
    const std::size_t first = a.index_of(a.discharges().front().body);
    const std::size_t first_c = c.index_of(a.discharges().front().body);
    BOOST_TEST(
        (a.bodies().x[first] != c.bodies().x[first_c] || a.discharges().front().time != c.discharges().front().time));
}

namespace {
/// Samples every step, at the end of the step and before its after-step (the
/// discharge and reinsertion, simulation.hpp): every body's velocity and spin
/// by id, so that a discharge event's exit velocity can be compared with the
/// body's own at the instant it left, read here, not from the event.
struct ExitWatch {
    std::int64_t sample_every() const { return 1; }
    std::vector<double> vx, vy, omega;  ///< by body id, at the last sample
    struct Exit {
        gf::DischargeEvent event;
        double vx, vy, omega;  ///< the body's at the sample of the step it left in
    };
    std::vector<Exit> exits;
    template <class S>
    void sample(const S& sim) {
        const gf::Bodies& b = sim.bodies();
        vx.assign(b.size(), 0.0);
        vy.assign(b.size(), 0.0);
        omega.assign(b.size(), 0.0);
        for (std::size_t i = 0; i < b.size(); ++i) {
            const auto id = static_cast<std::size_t>(b.id[i]);
            vx[id] = b.vx[i];
            vy[id] = b.vy[i];
            omega[id] = b.omega[i];
        }
    }
    void on_discharge(const gf::DischargeEvent& e) {
        const auto id = static_cast<std::size_t>(e.body);
        exits.push_back({e, vx[id], vy[id], omega[id]});
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(reinsertion_keeps_a_fraction_of_the_velocity_when_asked) {
    // speed_factor 0.5: the reinserted body's velocity and spin are half its
    // exit velocity and spin, exactly (a power of two), and the event's
    // velocity is the exit velocity, exactly; the exit velocity is the body's
    // own at the end of the step it left in, recorded by an observer (ExitWatch)
    // that samples every step before the after-step. Non-vacuous: the bodies
    // leave through the base moving down (vy < -0.1: they fall through the
    // orifice, measured about -2 to -4 sqrt(g d)) and spinning.
    // Bugs it catches: a reinsertion that zeroes the body's velocity before the
    // event is written (both the body's and the event's velocity 0, which the
    // comparison of the two alone passes), an event written after the
    // reinsertion, the spin not scaled.
    gtest::QuietWarnings quiet;
    using WatchSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, BaseOrifices, ExitWatch>;
    WatchSim sim = make_open_silo<WatchSim>(5, ExitWatch{});
    sim.set_reinsertion({.speed_factor = 0.5});
    std::size_t checked = 0, spinning = 0;
    for (int s = 0; s < 30000 && checked < 5; ++s) {
        const std::size_t before = sim.template observer<ExitWatch>().exits.size();
        sim.step();
        const auto& exits = sim.template observer<ExitWatch>().exits;
        for (std::size_t e = before; e < exits.size(); ++e) {
            const ExitWatch::Exit& x = exits[e];
            const std::size_t idx = sim.index_of(x.event.body);
            BOOST_TEST(x.event.vx == x.vx);
            BOOST_TEST(x.event.vy == x.vy);
            BOOST_TEST(x.vy < -0.1);
            BOOST_TEST(sim.bodies().vx[idx] == 0.5 * x.vx);
            BOOST_TEST(sim.bodies().vy[idx] == 0.5 * x.vy);
            BOOST_TEST(sim.bodies().omega[idx] == 0.5 * x.omega);
            spinning += x.omega != 0.0;
            ++checked;
        }
    }
    BOOST_TEST(checked >= 5u);
    BOOST_TEST(spinning > 0u);
    BOOST_TEST(sim.discharges().size() == sim.template observer<ExitWatch>().exits.size());
    gtest::expect_error([&] { sim.set_reinsertion({.speed_factor = -1}); }, {"speed_factor", "-1"});
}

// ---- each ReinsertionDef key alone: the Reinserter on hand-made bodies -----------------------------

namespace {
/// Bodies at (x, y) of bounding radius r, at rest, for the Reinserter alone
/// (its place() reads x, y, radius and writes x, y, theta, the velocities and
/// the forces); body k has id k.
gf::Bodies hand_bodies(const std::vector<std::array<double, 3>>& xyr) {
    gf::Bodies B;
    B.resize(xyr.size());
    for (std::size_t k = 0; k < xyr.size(); ++k) {
        B.x[k] = xyr[k][0];
        B.y[k] = xyr[k][1];
        B.radius[k] = xyr[k][2];
        B.mass[k] = B.inv_mass[k] = B.inertia[k] = B.inv_inertia[k] = 1;
        B.id[k] = static_cast<std::int64_t>(k);
        B.n_circles[k] = 1;
        B.first_circle[k] = static_cast<gf::index_t>(k);
    }
    return B;
}

/// Whether body `self`, of bounding radius rb, at (px, py) overlaps no other
/// body's bounding circle (the file comment of include/grainflow/reinsertion.hpp:
/// "free"), written here.
bool free_place(const gf::Bodies& B, std::size_t self, double px, double py, double rb) {
    for (std::size_t o = 0; o < B.size(); ++o) {
        if (o == self) continue;
        const double dx = B.x[o] - px, dy = B.y[o] - py, rr = B.radius[o] + rb;
        if (dx * dx + dy * dy < rr * rr) return false;
    }
    return true;
}
}  // namespace

BOOST_AUTO_TEST_CASE(reinserted_velocity_is_speed_factor_times_the_exit_velocity) {
    // The Reinserter alone, one body in an empty box with velocity (1.3, -2.7),
    // spin 0.9 and forces: after place() its velocity and spin are
    // speed_factor times those, exactly (one product of doubles, the same
    // here), for factors 0, 0.3 (no power of two), 1 and 2.5, and its forces
    // are zero. Bugs it catches: a factor not applied to one of vx, vy, omega,
    // a fixed factor (the default 0, or the 0.5 of the test above) in place of
    // the def's, the forces left.
    const gf::boundary::Rect box{-5, 5, 0, 50};
    for (const double f : {0.0, 0.3, 1.0, 2.5}) {
        gf::Bodies B = hand_bodies({{0.0, 1.0, 0.5}});
        B.vx[0] = 1.3;
        B.vy[0] = -2.7;
        B.omega[0] = 0.9;
        B.fx[0] = 4;
        B.fy[0] = -3;
        B.torque[0] = 2;
        std::vector<double> ux(1, 1.0), uy(1, 0.0);
        gf::Reinserter r(3);
        r.set_def({.speed_factor = f});
        r.fix_band(B, box);
        r.place(B, ux, uy, 0, box, 0);
        BOOST_TEST(B.vx[0] == 1.3 * f);
        BOOST_TEST(B.vy[0] == -2.7 * f);
        BOOST_TEST(B.omega[0] == 0.9 * f);
        BOOST_TEST(B.fx[0] == 0.0);
        BOOST_TEST(B.fy[0] == 0.0);
        BOOST_TEST(B.torque[0] == 0.0);
        // the axis follows the new orientation
        BOOST_TEST(ux[0] == std::cos(B.theta[0]));
        BOOST_TEST(uy[0] == std::sin(B.theta[0]));
    }
}

BOOST_AUTO_TEST_CASE(the_band_starts_gap_above_the_bed_top) {
    // fix_band (at the opening): the band's bottom is the highest body top,
    // max(y + r), plus gap, exactly (one sum, the same here); the highest top
    // here is not the highest centre (radii 0.5 and 1.2), and with no body
    // above the box's floor the floor is the top. gap 0, 2 (the default) and
    // 3.75. Bugs it catches: the gap not added or a fixed one (the default 2),
    // the top of the centres (y without r), the top of the last body rather
    // than the highest.
    const gf::boundary::Rect box{-5, 5, 0, 50};
    const gf::Bodies bed = hand_bodies({{-2.0, 7.5, 0.5}, {1.0, 7.0, 1.2}, {3.0, 2.0, 0.7}});
    const double top = std::max({7.5 + 0.5, 7.0 + 1.2, 2.0 + 0.7});
    for (const double gap : {0.0, 2.0, 3.75}) {
        gf::Reinserter r(1);
        r.set_def({.gap = gap});
        r.fix_band(bed, box);
        BOOST_TEST(r.band_bottom() == top + gap, "gap " << gap << ": band bottom " << r.band_bottom());
        r.fix_band(hand_bodies({{0.0, -3.0, 0.5}}), box);  // a body below the floor (one that has left)
        BOOST_TEST(r.band_bottom() == box.y_min + gap);
    }
}

BOOST_AUTO_TEST_CASE(reinserted_bodies_fill_a_band_of_band_height) {
    // The Reinserter alone, one body of radius 0.5 placed 2000 times in a box
    // [-5, 5] whose bed (two bodies) tops out at 8.2, gap 2: every place is in
    // x [-4.5, 4.5), y [bottom + r, bottom + r + band_height), bottom = 10.2
    // (nothing blocks that band: it is never raised), and the places fill the
    // band: some within 1 % of its height of its bottom and of its top, and of
    // either side. For band_height 1.5 and 6. The bounds on the extremes: 2000
    // uniform draws miss a strip of 1 % with probability 0.99^2000 = 2e-9 (and
    // the stream is seeded: the same draws every run). Bugs it catches: a
    // fixed band height (the default 4: places above 11.7 for 1.5, none above
    // 14.7 for 6), the band from the bed's top without the gap or from the
    // bottom without r, the band's height counted from its middle.
    const gf::boundary::Rect box{-5, 5, 0, 200};
    for (const double height : {1.5, 6.0}) {
        gf::Bodies B = hand_bodies({{0.0, 1.0, 0.5}, {-2.0, 7.0, 1.2}, {2.0, 3.0, 0.7}});
        std::vector<double> ux(3, 1.0), uy(3, 0.0);
        gf::Reinserter r(17);
        r.set_def({.gap = 2.0, .band_height = height});
        r.fix_band(B, box);
        const double bottom = 7.0 + 1.2 + 2.0, rb = 0.5;
        BOOST_TEST(r.band_bottom() == bottom);
        double y_min = 1e300, y_max = -1e300, x_min = 1e300, x_max = -1e300;
        std::size_t outside = 0;
        for (int k = 0; k < 2000; ++k) {
            r.place(B, ux, uy, 0, box, k);
            const double x = B.x[0], y = B.y[0];
            outside += (y >= bottom + rb && y < bottom + rb + height && x >= box.x_min + rb && x < box.x_max - rb) ? 0 : 1;
            y_min = std::min(y_min, y);
            y_max = std::max(y_max, y);
            x_min = std::min(x_min, x);
            x_max = std::max(x_max, x);
        }
        BOOST_TEST_MESSAGE("band_height " << height << ": 2000 places in y [" << y_min << ", " << y_max << "], x ["
                                          << x_min << ", " << x_max << "]; the band y [" << bottom + rb << ", "
                                          << bottom + rb + height << ")");
        BOOST_TEST(outside == 0u);
        BOOST_TEST(y_min < bottom + rb + 0.01 * height);
        BOOST_TEST(y_max > bottom + rb + 0.99 * height);
        BOOST_TEST(x_min < box.x_min + rb + 0.09);
        BOOST_TEST(x_max > box.x_max - rb - 0.09);
    }
}

BOOST_AUTO_TEST_CASE(the_band_is_raised_by_its_height_after_attempts_per_level_failures) {
    // The Reinserter alone. Box x [0, 10], a bed whose top is at 8 and gap 2:
    // the band's bottom is 10; band_height 1 and a body of radius 0.5: level
    // 0 is y [10.5, 11.5), level 1 [11.5, 12.5), and so on. After the band is
    // fixed, a row of 17 discs of radius 0.5 at y = 11, x = 0 .. 8 (bodies
    // come to rest in the band) blocks level 0 but for x > 8.87 (about 6 % of
    // a try's places) and the lower half of level 1. Each place is predicted
    // here from the procedure of include/grainflow/reinsertion.hpp's file
    // comment, on a Random of the same seed, drawn in the Reinserter's order
    // (x, then y, for every try; the angle on success): attempts_per_level
    // tries in a level, then the band up by band_height; "free" written here.
    // The prediction must be the place, exactly (x, y, theta), for 300 places
    // each with attempts_per_level 1, 2, 5 and 40. Non-vacuous: with one try
    // a level about 6 % stay in level 0, with 40 about 93 % (1 - 0.94^40),
    // and the counts show it. Bugs it catches: a fixed number of tries (the
    // default 200), one try more or fewer than asked (an off-by-one in the
    // loop), the band raised by something else than band_height (the gap), or
    // not raised at all.
    const gf::boundary::Rect box{0, 10, 0, 100};
    const std::vector<std::array<double, 3>> bed = {{5.0, 1.0, 0.5}, {5.0, 7.5, 0.5}};  // the body; a bed top at 8
    std::vector<std::array<double, 3>> with_row = bed;
    for (int k = 0; k <= 16; ++k) with_row.push_back({0.5 * k, 11.0, 0.5});
    const double rb = 0.5, height = 1.0;
    std::size_t level_counts[4][3] = {};  // per attempts_per_level: level 0, 1, >= 2
    const int attempts[4] = {1, 2, 5, 40};
    for (int t = 0; t < 4; ++t) {
        const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(t);
        gf::Reinserter r(seed);
        r.set_def({.gap = 2.0, .band_height = height, .attempts_per_level = attempts[t]});
        r.fix_band(hand_bodies(bed), box);
        BOOST_TEST(r.band_bottom() == 10.0);
        gf::Bodies B = hand_bodies(with_row);
        std::vector<double> ux(B.size(), 1.0), uy(B.size(), 0.0);
        gf::Random ref(seed);
        std::size_t mismatches = 0;
        for (int k = 0; k < 300; ++k) {
            // the prediction: level by level, attempts_per_level tries each
            double px = 0, py = 0;
            int level = -1;
            for (bool found = false; !found;) {
                ++level;
                const double y_lo = 10.0 + rb + level * height;
                for (int a = 0; a < attempts[t] && !found; ++a) {
                    px = ref.uniform(box.x_min + rb, box.x_max - rb);
                    py = y_lo + ref.uniform() * height;
                    found = free_place(B, 0, px, py, rb);
                }
            }
            const double theta = ref.angle();
            r.place(B, ux, uy, 0, box, k);
            mismatches += (B.x[0] == px && B.y[0] == py && B.theta[0] == theta) ? 0 : 1;
            ++level_counts[t][std::min(level, 2)];
        }
        BOOST_TEST_MESSAGE("attempts_per_level " << attempts[t] << ": 300 places, " << level_counts[t][0]
                                                 << " in level 0, " << level_counts[t][1] << " in level 1, "
                                                 << level_counts[t][2] << " higher; " << mismatches
                                                 << " differ from the prediction");
        BOOST_TEST(mismatches == 0u);
    }
    BOOST_TEST(level_counts[0][0] < 60u);                         // one try: about 6 % in level 0 ...
    BOOST_TEST(level_counts[0][1] + level_counts[0][2] > 240u);  // ... the rest raised
    BOOST_TEST(level_counts[0][2] > 30u);                         // ... some twice
    BOOST_TEST(level_counts[3][0] > 240u);                        // 40 tries: about 93 % in level 0
}

BOOST_AUTO_TEST_CASE(reinsertion_band_of_a_silo_is_gap_above_its_bed_and_band_height_high) {
    // Through the Simulation: set_reinsertion before open_orifices, gap 3.5
    // and band_height 1.5. At the opening the band's bottom is the settled
    // bed's top, max(y + bounding radius), plus 3.5, exactly; every body
    // reinserted in the first 5 time units of the discharge is in y [bottom +
    // r_b, bottom + r_b + 1.5) (the band is never full here: a few bodies in a
    // band 20 wide) and in x [-10 + r_b, 10 - r_b). Bugs it catches: the
    // Simulation's band fixed from the default def (gap 2) or before the
    // def is set, the band's height not the def's (the default 4: most
    // places above the band).
    gtest::QuietWarnings quiet;
    Sim sim = make_silo(21);
    sim.set_reinsertion({.gap = 3.5, .band_height = 1.5});
    double top = 0;
    for (std::size_t b = 0; b < sim.size(); ++b) top = std::max(top, sim.bodies().y[b] + sim.bodies().radius[b]);
    sim.open_orifices();
    const double bottom = sim.reinsertion_band_bottom();
    BOOST_TEST(bottom == top + 3.5);
    std::size_t checked = 0;
    for (int s = 0; s < 50000; ++s) {
        const std::size_t before = sim.discharges().size();
        sim.step();
        for (std::size_t e = before; e < sim.discharges().size(); ++e) {
            const std::size_t idx = sim.index_of(sim.discharges()[e].body);
            const double y = sim.bodies().y[idx], x = sim.bodies().x[idx], rb = sim.bodies().radius[idx];
            BOOST_TEST((y >= bottom + rb && y < bottom + rb + 1.5), "reinserted at y = " << y << ", band bottom "
                                                                                       << bottom << ", r_b " << rb);
            BOOST_TEST((x >= -10 + rb && x < 10 - rb));
            ++checked;
        }
    }
    BOOST_TEST_MESSAGE(checked << " reinsertions in the band of a silo, bottom " << bottom << " (bed top " << top
                               << ")");
    BOOST_TEST(checked > 10u);
}

BOOST_AUTO_TEST_CASE(validate_names_each_bad_key_and_its_value) {
    // ReinsertionDef::validate (and Reinserter::set_def, which runs it and
    // keeps the def it had) refuses each key out of its range with a message
    // naming the key and the value: speed_factor and gap < 0 or not finite,
    // band_height <= 0 or not finite, attempts_per_level < 1. The edges
    // (speed_factor 0, gap 0, attempts_per_level 1) pass. Bugs it catches: a
    // check left out, a check of the wrong key (the message names the key), a
    // bound off by its edge.
    using gf::ReinsertionDef;
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    auto refused = [](const ReinsertionDef& d, std::initializer_list<std::string> fragments) {
        gtest::expect_error([&] { d.validate(); }, fragments);
    };
    refused({.speed_factor = -1}, {"speed_factor", "got -1"});
    refused({.speed_factor = nan}, {"speed_factor", "nan"});
    refused({.speed_factor = inf}, {"speed_factor", "inf"});
    refused({.gap = -0.5}, {"reinsertion gap", "got -0.5"});
    refused({.gap = nan}, {"reinsertion gap", "nan"});
    refused({.band_height = 0}, {"band_height", "> 0", "got 0"});
    refused({.band_height = -2}, {"band_height", "got -2"});
    refused({.band_height = inf}, {"band_height", "inf"});
    refused({.attempts_per_level = 0}, {"attempts_per_level", "got 0"});
    refused({.attempts_per_level = -3}, {"attempts_per_level", "got -3"});
    // the edges and the defaults pass
    ReinsertionDef{}.validate();
    ReinsertionDef{.speed_factor = 0, .gap = 0, .band_height = 1e-3, .attempts_per_level = 1}.validate();
    // set_def: refused, the Reinserter keeps its def
    gf::Reinserter r(1);
    r.set_def({.gap = 3.0, .attempts_per_level = 7});
    gtest::expect_error([&] { r.set_def({.attempts_per_level = 0}); }, {"attempts_per_level", "got 0"});
    BOOST_TEST(r.def().gap == 3.0);
    BOOST_TEST(r.def().attempts_per_level == 7);
}
