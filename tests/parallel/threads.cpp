#define BOOST_TEST_MODULE threads
// Threads give the same bits as one thread (docs/architecture.md, "Threads").
//
// The library splits a loop only when each thread gets at least
// detail::min_per_thread elements (2048); these scenes are small, so the tests
// lower it to 8 and every loop of the step, the pair scatter included, runs
// split, with cuts inside the pair list that straddle many circles.
#include <cstdint>
#include <limits>
#include <string>
#include <random>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/parallel.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;

namespace {

/// Splits small loops for the lifetime of the object.
struct SplitSmallLoops {
    std::size_t old = gf::detail::min_per_thread;
    SplitSmallLoops() { gf::detail::min_per_thread = 8; }
    ~SplitSmallLoops() {
        gf::detail::min_per_thread = old;
        gf::set_threads(1);
    }
};

struct Outcome {
    std::uint64_t hash = 0;
    std::size_t discharged = 0;
    std::int64_t rebuilds = 0;
    gf::observe::FieldSet fields;  ///< coarse-grained over the last steps
};

/// A fine grid (spacing 0.25, 160 x 60 points) over the silo, so that grid
/// rows (8 a thread at least) and the stress bands of 32 rows (two, taken by
/// the threads in turn) split on 2 and 4 threads.
gf::observe::CoarseGrainDef fine_grid(double half_width, double height) {
    gf::observe::CoarseGrainDef d;
    d.x0 = -half_width;
    d.x1 = half_width;
    d.y0 = 0;
    d.y1 = height;
    d.spacing = 0.25;
    d.sample_every = 500;
    return d;
}

/// A discharge of `n` bodies through two base orifices (W = 4, L = 2), open
/// from the start: the fill falls onto the base and out, the bodies that leave
/// are reinserted on top, and the lists are rebuilt as they go; on `threads`
/// threads.
template <class Shape>
Outcome discharge(const Shape& shape, std::size_t n, double x_db, double spread, int threads) {
    gf::set_threads(threads);
    using Sim = gf::Simulation<Shape, gf::contact::HertzHistory, gf::boundary::BaseOrifices, gf::observe::FlowRate,
                               gf::observe::CoarseGrain>;
    gf::fill::FillDef fill;
    fill.count = n;
    fill.dumbbell_fraction = x_db;
    const double width = 14;
    double h = 0;
    if (spread > 0) {  // sizes need the random fill
        fill.method = gf::fill::Method::random;
        fill.sizes.kind = gf::fill::SizeDistribution::Kind::uniform;
        fill.sizes.spread = spread;
        h = gf::fill::region_height(shape, width, n, x_db, 0.4, fill.sizes);
    } else {
        fill.method = gf::fill::Method::lattice;
        h = gf::fill::lattice_height(shape, width, n, x_db);
    }
    fill.region = {-0.5 * width, 0.5 * width, 0.6, 0.6 + h};
    Sim sim({}, shape, {}, gf::boundary::BaseOrifices(gf::boundary::BaseOrifices::two_orifices(4, 2, 0.5 * width, h + 8)),
            gf::fill::place(shape, fill), gf::observe::FlowRate{},
            gf::observe::CoarseGrain(fine_grid(0.5 * width, 40)));
    sim.open_orifices();
    sim.run(25000);
    return {sim.state_hash(), sim.discharges().size(), sim.rebuild_count(),
            sim.template observer<gf::observe::CoarseGrain>().fields()};
}

template <class F>
void same_on_1_2_4_threads(F run, std::uint64_t pinned, const char* what) {
    SplitSmallLoops split;
    const Outcome one = run(1);
    // the scene must exercise what it claims: bodies left and were reinserted
    // (3 is what 2.5 time units give: the first fall through the base takes
    // 1.5), and the lists were rebuilt (ScatterPlan made again) many times
    BOOST_TEST(one.discharged >= 3u, what << ": " << one.discharged << " discharged");
    BOOST_TEST(one.rebuilds > 10, what << ": " << one.rebuilds << " rebuilds");
    for (int t : {2, 4, -2}) {
        // -2: two threads with the cuts left equal (the load balance off); on
        // 2 and 4 the cuts follow the threads' measured speeds, so they differ
        // from run to run: the bits must not
        gf::detail::balance_threads = t > 0;
        const Outcome o = run(t > 0 ? t : -t);
        gf::detail::balance_threads = true;
        BOOST_TEST(o.hash == one.hash, what << ": state hash on " << t << " threads " << std::hex << o.hash
                                            << " != " << one.hash << " on 1");
        BOOST_TEST(o.discharged == one.discharged);
        // the coarse-grained fields (circles by rows, stress legs by bands,
        // the per-point frame sums) bit for bit
        BOOST_REQUIRE(o.fields.fields.size() == one.fields.fields.size());
        for (std::size_t f = 0; f < one.fields.fields.size(); ++f)
            for (std::size_t q = 0; q < one.fields.fields[f].components.size(); ++q) {
                const auto& a = one.fields.fields[f].components[q];
                const auto& b = o.fields.fields[f].components[q];
                // NaN marks points with no frame: compare them as equal
                BOOST_TEST(((a == b) || (a.isNaN() && b.isNaN())).all(),
                           what << ": field " << one.fields.fields[f].name << " differs on " << t << " threads");
            }
    }
    BOOST_TEST(one.fields.frames == 50u);  // 25000 steps / 500
    // Pinned like Box2D's determinism test: any change of the bits of the step
    // (summation order, a kernel, the fill, the checkpoint payload) changes the
    // hash. A deliberate change updates the value here and says why in its commit.
    BOOST_TEST(one.hash == pinned, what << ": state hash " << std::hex << one.hash << ", pinned " << pinned);
}

}  // namespace

BOOST_AUTO_TEST_CASE(a_mixture_discharge_has_the_same_bits_on_1_2_and_4_threads) {
    // the Mixture path: axes, circle placement, force reduction to bodies
    if (!gf::has_threads) BOOST_TEST_MESSAGE("compiled without OpenMP: only one thread is checked");
    same_on_1_2_4_threads([](int t) { return discharge(gf::shape::Mixture{}, 200, 0.5, 0.0, t); },
                          0x99b2f6506cb4f737ull, "mixture X_db = 0.5");
}

BOOST_AUTO_TEST_CASE(a_polydisperse_disc_discharge_has_the_same_bits_on_1_2_and_4_threads) {
    // the general pair kernel (radii per circle, R_eff and m_eff per pair)
    same_on_1_2_4_threads([](int t) { return discharge(gf::shape::Disc{}, 200, 0.0, 0.1, t); },
                          0xfb50cdd2af56c5bcull,
                          "polydisperse discs");
}

BOOST_AUTO_TEST_CASE(the_split_scatter_adds_the_terms_of_each_circle_in_list_order) {
    // ScatterPlan alone, on a random list with long-range pairs (every range
    // touches every part of the circle array, unlike a spatially sorted list):
    // owned sides inside the ranges plus deferred sides after them must give
    // the serial scatter's bits for any number of ranges
    std::mt19937_64 rng(7);
    const std::size_t n = 300, np = 2000;
    std::vector<gf::index_t> a(np), b(np);
    std::vector<double> ofx(np), ofy(np), onx(np), rad(n);
    std::uniform_int_distribution<int> circle(0, static_cast<int>(n) - 1);
    std::uniform_real_distribution<double> u(-1, 1);
    for (std::size_t k = 0; k < np; ++k) {
        a[k] = circle(rng);
        do b[k] = circle(rng);
        while (b[k] == a[k]);
        ofx[k] = u(rng) * 1e3;  // magnitudes far apart: a changed order changes the rounding
        ofy[k] = u(rng) * 1e-3;
        onx[k] = u(rng);
    }
    for (double& r : rad) r = 0.5 + 0.1 * u(rng);
    std::vector<double> fx(n, 0.0), fy(n, 0.0), tq(n, 0.0);
    gf::detail::scatter_pair_forces<false>(np, a.data(), b.data(), ofx.data(), ofy.data(), onx.data(), rad.data(),
                                           0.0, fx.data(), fy.data(), tq.data());
    // equal ranges (2, 3, 7 of them), then uneven cuts as the load balance
    // makes them, with empty ranges and a range of one pair
    std::vector<std::vector<std::size_t>> cut_sets;
    for (int T : {2, 3, 7}) {
        std::vector<std::size_t> c;
        for (int r = 0; r < T; ++r) c.push_back(gf::detail::split_range(np, r, T).first);
        c.push_back(np);
        cut_sets.push_back(c);
    }
    cut_sets.push_back({0, 88, 1904, np});
    cut_sets.push_back({0, 0, 1000, 1000, np});
    cut_sets.push_back({0, 1999, np});
    for (const auto& cuts : cut_sets) {
        const int T = static_cast<int>(cuts.size()) - 1;
        gf::neighbor::ScatterPlan plan;
        plan.build(cuts, n, a.data(), b.data());
        BOOST_TEST(plan.deferred_sides() > 0u);  // long-range pairs: many deferred sides
        gf::detail::AlignedRows F(n * gf::detail::force_width, 0.0);  // the step's force rows
        auto side = [&](std::size_t k, int s) {
            gf::detail::scatter_pair_side<false>(k, s, a.data(), b.data(), ofx.data(), ofy.data(), onx.data(),
                                                 rad.data(), 0.0, F.data());
        };
        // ranges in reverse order: the owned sides do not depend on which range runs first
        for (int r = T - 1; r >= 0; --r) {
            const auto ru = static_cast<std::size_t>(r);
            std::size_t s = plan.special_start[ru];
            for (std::size_t k = plan.bound[ru]; k < plan.bound[ru + 1]; ++k) {
                unsigned char d = 0;
                if (s < plan.special_start[ru + 1] && static_cast<std::size_t>(plan.special_k[s]) == k)
                    d = plan.special_defer[s++];
                if ((d & gf::neighbor::ScatterPlan::defer_a) == 0) side(k, 0);
                if ((d & gf::neighbor::ScatterPlan::defer_b) == 0) side(k, 1);
            }
        }
        for (std::size_t s = 0; s < plan.special_k.size(); ++s) {
            const auto k = static_cast<std::size_t>(plan.special_k[s]);
            if ((plan.special_defer[s] & gf::neighbor::ScatterPlan::defer_a) != 0) side(k, 0);
            if ((plan.special_defer[s] & gf::neighbor::ScatterPlan::defer_b) != 0) side(k, 1);
        }
        std::vector<double> gx(n), gy(n), gt(n);
        gf::detail::unpack_forces(n, F.data(), gx.data(), gy.data(), gt.data());
        BOOST_TEST(gx == fx, T << " ranges: fx differs from the serial scatter");
        BOOST_TEST(gy == fy, T << " ranges: fy differs");
        BOOST_TEST(gt == tq, T << " ranges: torque differs");
    }
}

BOOST_AUTO_TEST_CASE(weighted_cuts_give_each_range_its_share_on_whole_cache_lines) {
    // 1000 elements, shares 1 : 3: the cut at 250 rounded to a multiple of 8
    // (8 * round(31.25) = 248); a zero share gives an empty range; the bug
    // caught: cuts off the line grid (two threads writing one cache line), or
    // not ascending
    std::vector<std::size_t> cut;
    gf::detail::weighted_cuts(1000, {1.0, 3.0}, cut);
    BOOST_TEST(cut == (std::vector<std::size_t>{0, 248, 1000}), boost::test_tools::per_element());
    gf::detail::weighted_cuts(1000, {0.5, 0.0, 0.5}, cut);  // 500 / 8 = 62.5 lines: rounded up, to 504
    BOOST_TEST(cut == (std::vector<std::size_t>{0, 504, 504, 1000}), boost::test_tools::per_element());
    gf::detail::weighted_cuts(5, {1.0, 1.0}, cut);  // fewer elements than a line: one range takes them
    BOOST_TEST(cut == (std::vector<std::size_t>{0, 0, 5}), boost::test_tools::per_element());
}

// An error thrown in a serial section of the threaded step (the guard, at a
// rebuild, on thread 0) must come out of step() as on one thread, naming the
// body, with no thread left waiting at a barrier (the test would hang). The
// bug: an exception leaving an OpenMP region (std::terminate), or a deadlock.
BOOST_AUTO_TEST_CASE(the_guard_stops_a_threaded_step_with_its_message) {
    SplitSmallLoops split;
    gf::set_threads(2);
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    gf::fill::FillDef fill;
    fill.count = 100;
    fill.method = gf::fill::Method::lattice;
    fill.region = {-8, 8, 0.6, 0.6 + gf::fill::lattice_height(gf::shape::Disc{}, 16, 100, 0.0)};
    Sim sim({}, {}, {}, gf::boundary::Box(gf::boundary::Rect{-8, 8, 0, 60}), gf::fill::place(gf::shape::Disc{}, fill));
    sim.run(2000);
    const std::size_t b = 37;
    const std::int64_t id = sim.bodies().id[b];
    const_cast<gf::Bodies&>(sim.bodies()).vx[b] = std::numeric_limits<double>::quiet_NaN();  // no edit API: a test's hack
    gtest::expect_error<gf::numerical_error>([&] { sim.step(); },
                                             {"body " + std::to_string(id) + " has a non-finite state", "vx = nan"});
    // and run_team itself: the error of thread 0's serial section, on every thread's way out
    int after = 0;
    gtest::expect_error([&] {
        gf::detail::run_team(2, [&](const gf::detail::Team& team) {
            if (!team.serial([] { throw gf::error("serial section failed"); })) return;
            ++after;  // not reached by any thread
        });
    }, {"serial section failed"});
    BOOST_TEST(after == 0);
}

BOOST_AUTO_TEST_CASE(asking_for_threads_is_checked) {
    gtest::expect_error([] { gf::set_threads(0); }, {"threads must be >= 1, got 0"});
    gf::set_threads(1);
    BOOST_TEST(gf::threads() == 1);
}
