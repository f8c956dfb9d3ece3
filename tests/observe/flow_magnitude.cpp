// The flow rate's magnitude in a real discharge, against numbers worked out
// here (part of test_flow_rate, whose module flow_rate.cpp defines):
//  - the discharged mass: the events file's mass column (io/events.hpp,
//    written and read back) summed, against the mass of the bodies that the
//    state shows leaving: an observer sampling every step (before the
//    after-step, simulation.hpp) lists the bodies wholly beyond the orifice
//    wall, and after the step each of them must be back on top;
//  - Q: FlowRate's fitted slope against a least-squares slope computed here
//    from the raw event times and masses of the file, by the definition of
//    docs/physics.md ("Mass flow rate": the cumulative discharged mass on a
//    regular grid of 400 times over the window [max(2, 0.2 t_end), t_end],
//    block error std(block slopes) / sqrt(5) over 5 blocks of the grid).
// Polydisperse discs (uniform spread 0.25), so that every body has its own
// mass and a mass sum is not a count times one mass.
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/events.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;

namespace {

/// Samples every step, before the after-step: the bodies whose every point is
/// beyond the right wall's line x = half_width (x - R >= half_width), with
/// their mass, as the state shows them.
struct LeavingWatch {
    double half_width = 0;
    std::int64_t sample_every() const { return 1; }
    struct Leaving {
        std::int64_t id;
        double mass;
    };
    std::vector<Leaving> now;  ///< at the last sample
    template <class S>
    void sample(const S& sim) {
        now.clear();
        const gf::Bodies& b = sim.bodies();
        for (std::size_t i = 0; i < b.size(); ++i)
            if (b.x[i] - b.radius[i] >= half_width) now.push_back({b.id[i], b.mass[i]});
    }
};

using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice, gf::observe::FlowRate,
                           LeavingWatch>;

/// One row of the events file.
struct Row {
    double time;
    std::int64_t body;
    double mass;
};

std::vector<Row> read_events(const std::string& path) {
    std::ifstream is(path);
    std::string line;
    std::getline(is, line);
    BOOST_TEST_REQUIRE(line == std::string(gf::io::events_header));
    std::vector<Row> rows;
    while (std::getline(is, line)) {
        std::stringstream ss(line);
        std::string f[9];
        for (auto& x : f) std::getline(ss, x, ',');
        rows.push_back({std::stod(f[0]), std::stoll(f[1]), std::stod(f[3])});
    }
    return rows;
}

/// Least-squares slope of m against t_k = t0 + k h, k = 0 .. n - 1, written
/// with the closed forms of a regular grid: sum (k - (n-1)/2)^2 = n (n^2 - 1)
/// / 12, so slope = sum (k - (n-1)/2) m_k / (h n (n^2 - 1) / 12).
double grid_slope(const std::vector<double>& m, std::size_t lo, std::size_t hi, double h) {
    const double n = static_cast<double>(hi - lo), c = 0.5 * (n - 1);
    double s = 0;
    for (std::size_t k = lo; k < hi; ++k) s += (static_cast<double>(k - lo) - c) * m[k];
    return s / (h * n * (n * n - 1) / 12);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(flow_magnitude)

BOOST_AUTO_TEST_CASE(discharged_mass_and_q_against_the_state_and_the_raw_events) {
    gtest::QuietWarnings quiet;
    // 400 discs (scales uniform in [0.75, 1.25], masses 0.88 to 2.45) poured
    // into a silo 20 wide, orifice W = 10 in the right wall from y = 0.5;
    // 3 time units of fall, opened, 12 time units of discharge with reinsertion
    gf::shape::Disc shape;
    gf::fill::FillDef fill;
    fill.count = 400;
    fill.seed = 5;
    fill.sizes = {.kind = gf::fill::SizeDistribution::Kind::uniform, .spread = 0.25};
    const double h = gf::fill::region_height(shape, 19.6, fill.count, 0.0, 0.4, fill.sizes);
    fill.region = {-9.8, 9.8, 0.2, 0.2 + h};
    gf::boundary::LateralOrifice::Def ld;
    ld.half_width = 10;
    ld.wall_height = h + 10;
    ld.width = 10;
    ld.bottom = 0.5;
    Sim sim({}, shape, {}, gf::boundary::LateralOrifice(ld), gf::fill::place(shape, fill), gf::observe::FlowRate{},
            LeavingWatch{.half_width = ld.half_width, .now = {}});
    sim.run(30000);
    sim.open_orifices();
    // the state's ledger of bodies that left: (time, id, mass), sorted below
    std::vector<std::tuple<double, std::int64_t, double>> left;
    std::size_t not_back = 0;
    for (int s = 0; s < 120000; ++s) {
        sim.step();
        for (const LeavingWatch::Leaving& l : sim.observer<LeavingWatch>().now) {
            left.emplace_back(sim.time(), l.id, l.mass);
            // after the step it is back on top, in the band, inside the walls
            const std::size_t i = sim.index_of(l.id);
            const bool back = sim.bodies().y[i] > sim.reinsertion_band_bottom() &&
                              std::fabs(sim.bodies().x[i]) + sim.bodies().radius[i] <= ld.half_width;
            not_back += back ? 0 : 1;
        }
    }
    const std::string path = gtest::temp_path("flow_magnitude_events.csv");
    gf::io::write_events_csv(path, sim.discharges(), shape);
    std::vector<Row> rows = read_events(path);
    std::remove(path.c_str());

    // (a) the discharged mass. Both lists sorted by (time, body) and summed in
    // that order: the same doubles in the same order, so the sums are equal
    // exactly (the file's 17 digits read back to the same doubles,
    // io/events.hpp). Bugs it catches: an event's mass that is not the
    // body's (the kind's unscaled mass: every disc here has its own), a body
    // that leaves without an event or an event without a body leaving, two
    // exits in one step counted once, a file that loses rows or digits.
    std::sort(left.begin(), left.end());
    std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return std::tie(a.time, a.body) < std::tie(b.time, b.body); });
    double m_state = 0, m_file = 0, m_min = 1e300, m_max = 0;
    std::size_t same = 0;
    for (const auto& [t, id, m] : left) {
        m_state += m;
        m_min = std::min(m_min, m);
        m_max = std::max(m_max, m);
    }
    for (const Row& r : rows) m_file += r.mass;
    for (std::size_t k = 0; k < std::min(rows.size(), left.size()); ++k)
        same += rows[k].time == std::get<0>(left[k]) && rows[k].body == std::get<1>(left[k]) &&
                rows[k].mass == std::get<2>(left[k]);
    BOOST_TEST_MESSAGE("discharge of 12 time units: " << rows.size() << " events, mass " << m_file << " (the state: "
                                                     << left.size() << " bodies, mass " << m_state << ", from "
                                                     << m_min << " to " << m_max << ")");
    BOOST_TEST(rows.size() > 60u);  // a discharge, not a trickle (measured 91)
    BOOST_TEST(m_max > 1.2 * m_min);  // bodies of different masses left
    BOOST_TEST(rows.size() == left.size());
    BOOST_TEST(same == rows.size());
    BOOST_TEST(m_file == m_state);
    BOOST_TEST(not_back == 0u);

    // (b) Q. The window by the documented rule, the grid of 400 times over it,
    // the cumulative mass of the file's events at each (every event at or
    // before the time), and its slope by grid_slope (not the library's
    // fit_line: another formula of the same least squares); the block error
    // from the 5 blocks of 80 points each. Tolerances: Q to 1e-12 relative,
    // the round-off of sums of 400 terms (400 x 1.1e-16, times a cancellation
    // of about 3 between the weights k - (n-1)/2 and a cumulative mass that
    // grows with k: 1.3e-13; measured 1.2e-16); the block error to 1e-11, the
    // same for blocks of 80 terms (3e-14) amplified by the ratio of a block
    // slope to the spread of the slopes (about 5 here): 1.5e-13 (measured 9e-15).
    // Bugs it catches: a grid or window other than the documented one, a
    // slope per step or per sample instead of per time unit, masses or
    // events lost between the simulation and the fit.
    const double t_end = sim.time(), t0 = std::max(2.0, 0.2 * t_end);
    const int n = 400;
    std::vector<double> m(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
        const double tk = t0 + (t_end - t0) * k / (n - 1);
        double sum = 0;
        for (const Row& r : rows)
            if (r.time <= tk) sum += r.mass;
        m[static_cast<std::size_t>(k)] = sum;
    }
    const double grid = (t_end - t0) / (n - 1);
    const double q = grid_slope(m, 0, m.size(), grid);
    std::vector<double> block;
    for (std::size_t b = 0; b < 5; ++b) block.push_back(grid_slope(m, 80 * b, 80 * b + 80, grid));
    double mean = 0, var = 0;
    for (double x : block) mean += x / 5;
    for (double x : block) var += (x - mean) * (x - mean) / 4;
    const double block_error = std::sqrt(var / 5);
    const gf::observe::FlowFit fit = sim.observer<gf::observe::FlowRate>().total(t_end);
    BOOST_TEST_MESSAGE("Q = " << fit.rate << " +- " << fit.block_error << " over [" << fit.t_begin << ", " << fit.t_end
                              << "]; here " << q << " +- " << block_error << " (relative differences "
                              << gtest::rel(fit.rate, q) << ", " << gtest::rel(fit.block_error, block_error) << ")");
    BOOST_TEST(fit.t_begin == t0);
    BOOST_TEST(fit.t_end == t_end);
    BOOST_TEST(q > 5.0);  // measured 14.5 mass per time unit through W = 10: a flow, not a trickle
    BOOST_TEST(gtest::rel(fit.rate, q) < 1e-12);
    BOOST_TEST(gtest::rel(fit.block_error, block_error) < 1e-11);
}

BOOST_AUTO_TEST_SUITE_END()
