// Reinsertion on top: no overlap ever, deterministic for a seed, N constant,
// velocity scaled, no contact history of the reinserted body after the rebuild
// that follows.
#include <cmath>
#include <cstdint>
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
/// briefly settled, opened.
template <class S = Sim, class... Observers>
S make_open_silo(std::uint64_t seed, Observers... observers) {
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
