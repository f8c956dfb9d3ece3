// observe::Clog: no discharge for a set time while the orifices are open is a
// clog, flagged in the observer (not an exception); run_until_clogged() stops
// a clogging run there. On synthetic events, and on dumbbells at an orifice
// of 3 circle diameters (they arch over it), against a wide orifice that flows.
#include <boost/test/unit_test.hpp>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/observe/clog.hpp>

#include "scenes.hpp"
#include "support.hpp"

using namespace stab;
using gf::observe::Clog;

namespace {
/// What Clog::sample reads of a simulation.
struct FakeSim {
    struct B {
        bool open = true;
        bool is_open() const { return open; }
    } b;
    double t = 0;
    double time() const { return t; }
    const B& boundary() const { return b; }
};
}  // namespace

// The flag's rules: set when def.time has passed since the last discharge (or
// the opening) at a check, cleared by a discharge, each episode counted once;
// nothing while the orifices are closed. The bugs: a clog flagged from the
// settling time before the opening, one counted at every check, a flag that a
// resumed flow does not clear.
BOOST_AUTO_TEST_CASE(clog_flag_on_synthetic_events) {
    Clog c({.time = 5.0, .every = 10});
    FakeSim sim;
    sim.b.open = false;
    sim.t = 100;
    c.sample(sim);
    BOOST_TEST(!c.clogged());  // closed: the settling does not count
    sim.b.open = true;
    sim.t = 4.9;
    c.sample(sim);
    BOOST_TEST(!c.clogged());
    sim.t = 5.0;
    c.sample(sim);
    BOOST_TEST(c.clogged());  // nothing left since the opening at t = 0
    BOOST_TEST(c.clog_start() == 0.0);
    BOOST_TEST(c.detected_at() == 5.0);
    sim.t = 7;
    c.sample(sim);
    BOOST_TEST(c.clogs() == 1);  // one episode, however many checks
    c.on_discharge({.time = 7.5});
    BOOST_TEST(!c.clogged());
    sim.t = 12.4;
    c.sample(sim);
    BOOST_TEST(!c.clogged());
    sim.t = 12.5;
    c.sample(sim);
    BOOST_TEST(c.clogged());
    BOOST_TEST(c.clogs() == 2);
    BOOST_TEST(c.clog_start() == 7.5);
    BOOST_TEST(c.discharged() == 1);
    gtest::expect_error([] { Clog({.time = 0}); }, {"clog time must be > 0", "got 0"});
    gtest::expect_error([] { Clog({.time = 1, .every = 0}); }, {"clog check every must be > 0", "got 0"});
}

namespace {
using DbSilo = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::BaseOrifices, Clog>;

/// 240 dumbbells (circle diameter 1) settled in a silo 16 wide over one base
/// opening [-W/2, W/2], then opened; returns the simulation after
/// run_until_clogged(max_time).
DbSilo dumbbell_silo(double W, double max_time, bool& clogged) {
    gf::fill::FillDef fd;
    fd.region = {-7.8, 7.8, 0.2, 60};
    fd.count = 240;
    fd.dumbbell_fraction = 1.0;
    fd.seed = 5;
    const gf::shape::Mixture shape;
    gf::boundary::BaseOrifices::Def bd;
    bd.half_width = 8;
    bd.wall_height = 120;
    bd.orifices = {{-0.5 * W, 0.5 * W}};
    DbSilo sim({}, shape, {}, gf::boundary::BaseOrifices(bd), gf::fill::place(shape, fd), Clog({.time = 3.0, .every = 500}));
    sim.run_until_settled(1e-3, 60.0, 2000, 2.0);
    sim.open_orifices();
    clogged = gf::observe::run_until_clogged(sim, max_time);
    return sim;
}
}  // namespace

// W = 3 circle diameters (1.5 dumbbell lengths): measured, the dumbbells arch
// over it after 2 leave (the last at t = 3.5), and the run stops at the flag
// (t = 6.55, 3 time units after the last discharge, at the next check)
// instead of running its 60 units. W = 8 flows for 8 units with no gap of 3
// (measured: 26 discharges). Bugs:
// a clog that is not flagged (the run spins on), or a flowing silo flagged.
BOOST_AUTO_TEST_CASE(dumbbells_clog_a_narrow_orifice) {
    bool clogged = false;
    DbSilo narrow = dumbbell_silo(3.0, 60.0, clogged);
    const Clog& c = narrow.observer<Clog>();
    BOOST_TEST_MESSAGE("W = 3: clogged " << clogged << " at t = " << narrow.time() << " after " << c.discharged()
                                         << " discharges, last at " << c.last_discharge());
    BOOST_TEST(clogged);
    BOOST_TEST(narrow.time() < 60.0);  // stopped at the clog, not at the time limit
    BOOST_TEST(narrow.time() - c.last_discharge() >= 3.0);
    BOOST_TEST(narrow.time() - c.last_discharge() < 3.0 + 500 * 1e-4 + 1e-9);  // flagged at the first check after
    BOOST_TEST(c.discharged() == static_cast<std::int64_t>(narrow.discharges().size()));
    // an arch forms after a few exits (measured: 2, the last at t = 3.5)
    BOOST_TEST(c.discharged() < 20);

    DbSilo wide = dumbbell_silo(8.0, 8.0, clogged);
    BOOST_TEST_MESSAGE("W = 8: clogged " << clogged << ", " << wide.observer<Clog>().discharged() << " discharges in "
                                         << wide.time());
    BOOST_TEST(!clogged);
    BOOST_TEST(wide.observer<Clog>().discharged() > 15);  // measured 26: it flows
}
