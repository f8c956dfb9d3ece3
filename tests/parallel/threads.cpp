#define BOOST_TEST_MODULE threads
// Threads give the same bits as one thread (docs/architecture.md, "Threads").
//
// The library splits a loop only when each thread gets at least
// detail::min_per_thread elements (2048); these scenes are small, so the tests
// lower it to 8 and every loop of the step, the pair scatter included, runs
// split, with cuts inside the pair list that straddle many circles.
#include <atomic>
#include <bit>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <random>
#include <thread>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/parallel.hpp>
#include <grainflow/simulation.hpp>

#include "reference_kernels.hpp"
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
    gf::ThreadUse threads;  ///< how the step used its threads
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
    // the threads asked for, throughout: a fallback (a busy machine) would
    // leave the T-thread paths untested (the fallback's own tests are below)
    sim.set_thread_fallback({.enabled = false});
    sim.open_orifices();
    sim.run(25000);
    return {sim.state_hash(), sim.discharges().size(), sim.rebuild_count(), sim.thread_use(),
            sim.template observer<gf::observe::CoarseGrain>().fields()};
}

/// FNV-1a over the bits of every component of every field, in order.
std::uint64_t fields_hash(const gf::observe::FieldSet& fs) {
    std::uint64_t h = 1469598103934665603ull;
    for (const auto& f : fs.fields)
        for (const auto& c : f.components)
            for (Eigen::Index i = 0; i < c.size(); ++i) {
                std::uint64_t v = std::bit_cast<std::uint64_t>(c.data()[i]);
                for (int b = 0; b < 8; ++b, v >>= 8) h = (h ^ (v & 0xffu)) * 1099511628211ull;
            }
    return h;
}

/// `pinned`: the state hash, the same on every SIMD backend (the step's
/// bits do not depend on it); `pinned_fields`: the fields' hash (fields_hash)
/// with the coarse-graining's vector kernels, which give the same bits on
/// every vector backend (AVX-512, AVX2, NEON: detail/simd.hpp; 0: not
/// pinned). Its scalar loops (GRAINFLOW_NO_SIMD) are a few ulp from those:
/// not pinned here (tests/observe/coarse_grain.cpp holds them to the
/// kernel's integrals). The pinned values were printed by this test with the
/// kernels of c1477ba (GCC 12.2 Release, -march=native, AVX-512, on the
/// project's AMD EPYC VM).
template <class F>
void same_on_1_2_4_threads(F run, std::uint64_t pinned, std::uint64_t pinned_fields, const char* what) {
    SplitSmallLoops split;
    const Outcome one = run(1);
    const std::uint64_t fh = fields_hash(one.fields);
    BOOST_TEST_MESSAGE(what << ": simd backend " << gf::detail::simd::name << ", state hash " << std::hex << one.hash
                            << ", fields hash " << fh);
    if (GRAINFLOW_CG_VECTOR && pinned_fields != 0)
        BOOST_TEST(fh == pinned_fields,
                   what << ": fields hash " << std::hex << fh << " on the " << gf::detail::simd::name << " backend");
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
        // the threads ran: every step's ranges by as many distinct threads as
        // asked (a runtime that gave one thread, or a step that ran its
        // ranges on the calling thread, has the same bits and would pass the
        // hash check alone; issue 30)
        if (gf::has_threads) {
            const int n = t > 0 ? t : -t;
            BOOST_TEST(o.threads.requested == n);
            BOOST_TEST(o.threads.used == n, what << ": " << o.threads.used << " threads ran the ranges of the last step");
            BOOST_TEST(o.threads.threaded_steps == 25000, what << ": " << o.threads.threaded_steps
                                                               << " of 25000 steps ran on more than one thread");
        }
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
                          0x99b2f6506cb4f737ull, 0x65ac261f4f0dd70cull, "mixture X_db = 0.5");
}

BOOST_AUTO_TEST_CASE(a_polydisperse_disc_discharge_has_the_same_bits_on_1_2_and_4_threads) {
    // the general pair kernel (radii per circle, R_eff and m_eff per pair)
    same_on_1_2_4_threads([](int t) { return discharge(gf::shape::Disc{}, 200, 0.0, 0.1, t); },
                          0xfb50cdd2af56c5bcull, 0x950ad996764871d4ull, "polydisperse discs");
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
    gf::reference::scatter_pair_forces<false>(np, a.data(), b.data(), ofx.data(), ofy.data(), onx.data(), rad.data(),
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
            gf::reference::scatter_pair_side<false>(k, s, a.data(), b.data(), ofx.data(), ofy.data(), onx.data(),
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

// ---- the barrier and the fallback on a shared machine ---------------------------------
// (docs/performance.md, "Threads on a shared machine")

namespace {

/// What a thread of the barrier test does before it arrives: mostly nothing
/// (the threads arrive together and pass on the spin), sometimes a busy wait
/// of up to 20 us (shorter than the spin, barrier_spin_seconds = 50 us), and
/// one time in fifty a sleep of 0.1 to 1 ms (longer: the others sleep too).
void random_delay(std::mt19937& rng) {
    const auto u = rng() % 100;
    if (u < 90) return;
    if (u < 98) {
        const double until = gf::detail::seconds_now() + 1e-6 * static_cast<double>(rng() % 20);
        while (gf::detail::seconds_now() < until) {
        }
        return;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(100 + rng() % 900));
}

}  // namespace

// Every thread stamps its slot with the iteration, waits, and reads every
// slot: each must hold this iteration (no thread passed before the last
// arrived, and every write before the barrier is seen after it); a second wait
// keeps a fast thread from stamping the next iteration before the slow ones
// have read this one. On 2 and 3 threads, with the step's spin and with none
// (every waiting thread sleeps in the kernel). The bugs caught: a release one
// arrival early (stale slots), a lost wake-up (a sleeper never woken: the
// timeout fails the test), a reset of the count that races the next
// generation (stale slots or a hang).
BOOST_AUTO_TEST_CASE(the_barrier_holds_every_thread_until_the_last_arrives, *boost::unit_test::timeout(300)) {
    for (const int nt : {2, 3})
        for (const double spin : {gf::detail::barrier_spin_seconds, 0.0}) {
            gf::detail::Barrier barrier(spin);
            constexpr int iterations = 5000;
            std::vector<std::atomic<int>> slot(static_cast<std::size_t>(nt));
            std::atomic<long> stale{0};
            auto body = [&](int t) {
                std::mt19937 rng(static_cast<unsigned>(17 * nt + t));
                for (int it = 1; it <= iterations; ++it) {
                    random_delay(rng);
                    slot[static_cast<std::size_t>(t)].store(it, std::memory_order_relaxed);
                    barrier.wait(nt);
                    for (const auto& s : slot)
                        if (s.load(std::memory_order_relaxed) != it) stale.fetch_add(1, std::memory_order_relaxed);
                    barrier.wait(nt);
                }
            };
            std::vector<std::thread> team;
            for (int t = 1; t < nt; ++t) team.emplace_back(body, t);
            body(0);
            for (auto& th : team) th.join();
            BOOST_TEST(stale.load() == 0, nt << " threads, spin " << spin << " s: " << stale.load()
                                             << " slots read before their thread reached the barrier");
            // the sleeps of up to 1 ms are longer than any spin here, and
            // about 2 % of 5000 iterations have one a thread: the waiting
            // threads slept, so the futex path ran. With no spin a waiter
            // sleeps unless the last thread arrives while it checks: natively
            // nearly every wait (at least the iterations, one waiter each),
            // under qemu-user (the aarch64 preset) 2772 of the 10000 barriers;
            // a barrier that spun would sleep only at the ~2 % delays (about
            // 200): the bound, a tenth of the barriers, lies between
            BOOST_TEST(barrier.sleeps() > 0u, nt << " threads, spin " << spin << " s: nobody slept");
            if (spin == 0.0)
                BOOST_TEST(barrier.sleeps() >= static_cast<std::uint64_t>(iterations / 5),
                           nt << " threads, no spin: " << barrier.sleeps() << " sleeps in " << 2 * iterations
                              << " barriers");
        }
}

// The fallback's criterion on synthetic periods (the team's time for some
// work, one thread's for as much), with 3 periods in a row (the default is
// 2: 3 shows the streak better). An idle machine on 2 threads: ratio about
// 0.55 (a speed-up of 1.8), with one slow period in five and two in a row
// now and then (another program's burst): never falls back. A busy core:
// three periods in a row over 1 fall back, at the third. The bugs caught: a
// streak that is not reset by a good period (the idle machine falls back),
// a decision on one period (the bursts do), a ratio the wrong way up.
BOOST_AUTO_TEST_CASE(the_fallback_needs_consecutive_slow_periods) {
    BOOST_TEST(gf::ThreadFallback{}.periods == 2);
    gf::ThreadFallback f;
    f.periods = 3;
    BOOST_TEST(f.ratio == 1.0);
    gf::detail::SlowStreak idle;
    int fell = 0;
    for (int p = 0; p < 1000; ++p) {
        const bool burst = p % 5 == 0 || p % 50 == 1;  // at p = 50k: two slow periods in a row
        fell += idle.end_period(burst ? 1.5 : 0.55, 1.0, f) ? 1 : 0;
    }
    BOOST_TEST(fell == 0);
    BOOST_TEST(idle.streak() == 0);  // the last period (999) was a good one
    gf::detail::SlowStreak busy;
    BOOST_TEST(!busy.end_period(1.2, 1.0, f));
    BOOST_TEST(!busy.end_period(0.0, 1.0, f));  // nothing measured: the streak stays at 1
    BOOST_TEST(busy.streak() == 1);
    BOOST_TEST(!busy.end_period(2.4, 2.0, f));  // 1.2 again
    BOOST_TEST(busy.end_period(3.0, 1.0, f));   // the third slow period
    BOOST_TEST(busy.ratio() == 3.0);
    BOOST_TEST(!gf::detail::SlowStreak{}.end_period(1.0, 1.0, f));  // equal to one thread: not slower
}

namespace {

using SmallSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::BaseOrifices,
                                gf::observe::FlowRate>;

/// The mixture discharge of `discharge` above (200 bodies, X_db = 0.5, two
/// base orifices open from the start), without the coarse-graining, on
/// `threads` threads, the fallback off until a test sets it.
std::unique_ptr<SmallSim> small_discharge(int threads) {
    gf::set_threads(threads);
    const gf::shape::Mixture shape;
    gf::fill::FillDef fill;
    fill.count = 200;
    fill.dumbbell_fraction = 0.5;
    fill.method = gf::fill::Method::lattice;
    const double width = 14, h = gf::fill::lattice_height(shape, width, 200, 0.5);
    fill.region = {-0.5 * width, 0.5 * width, 0.6, 0.6 + h};
    auto sim = std::make_unique<SmallSim>(
        gf::SimulationDef{}, shape, gf::contact::HertzHistory{},
        gf::boundary::BaseOrifices(gf::boundary::BaseOrifices::two_orifices(4, 2, 0.5 * width, h + 8)),
        gf::fill::place(shape, fill), gf::observe::FlowRate{});
    sim->set_thread_fallback({.enabled = false});
    sim->open_orifices();
    return sim;
}

/// Makes thread 1 late by 1 ms in every force phase while on (the test
/// hook detail::force_phase_hook): as a thread that lost its core would be.
std::atomic<bool> late_thread{false};
void late_thread_1(int thread) {
    if (thread == 1 && late_thread.load(std::memory_order_relaxed)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

/// Sets the hook for the lifetime of the object, and splits small loops.
struct LateThreadHook {
    SplitSmallLoops split;
    LateThreadHook() {
        late_thread = false;
        gf::detail::force_phase_hook = late_thread_1;
    }
    ~LateThreadHook() {
        gf::detail::force_phase_hook = nullptr;
        late_thread = false;
    }
};

/// A fallback's watch in milliseconds (the tests' steps take a few to tens
/// of microseconds, a late one a millisecond): periods of 0.5 ms, three in a
/// row, one thread measured again every 50 ms.
gf::ThreadFallback quick_watch(double retry_seconds) {
    gf::ThreadFallback f;
    f.period_seconds = 0.0005;
    f.periods = 3;
    f.retry_seconds = retry_seconds;
    f.probe_seconds = 0.05;
    return f;
}

constexpr std::int64_t before = 300, after = 700;  ///< steps before the late thread, and with it

}  // namespace

// A run on 2 threads whose thread 1 turns late after 300 steps falls back to
// one thread and ends with the bits of the runs on 1 and on 2 threads
// (the state hash: bodies, circles, contact lists and histories, clock,
// events, generator). The first 300 steps run with the fallback off and on 2
// threads (checked), so the fallback is mid-run whatever this machine's load.
// The bugs caught: a fallback that changes the bits (a rebuild forced to make
// the new split: the bodies re-sorted at another step), one that never comes
// (the watch's ratio or period wrong), one that does not leave the threads.
BOOST_AUTO_TEST_CASE(a_run_that_falls_back_mid_run_keeps_the_bits) {
    if (!gf::has_threads) {
        BOOST_TEST_MESSAGE("compiled without OpenMP: no threads to fall back from");
        return;
    }
    LateThreadHook hook;
    auto one = small_discharge(1);
    one->run(before + after);
    auto two = small_discharge(2);
    two->run(before + after);
    BOOST_TEST(two->thread_use().threaded_steps == before + after);
    BOOST_TEST(two->state_hash() == one->state_hash());

    auto sim = small_discharge(2);
    sim->run(before);
    BOOST_TEST(sim->thread_use().threaded_steps == before);
    sim->set_thread_fallback(quick_watch(0));  // no retry
    late_thread = true;
    sim->run(after);
    const gf::ThreadUse& u = sim->thread_use();
    BOOST_REQUIRE_MESSAGE(u.events.size() == 1u, u.events.size() << " thread events (" << u.probe_steps
                                                                  << " probe steps, ratio " << u.ratio << ")");
    const gf::ThreadEvent& e = u.events[0];
    // the watch: a probe of one thread first (0.5 ms of steps of a few to
    // tens of microseconds, its first step untimed), then the team's first
    // step untimed and three periods, each ending at a step of its own (a
    // step of 1 ms or more, longer than a period): the probe's steps + 4 at
    // the earliest; at most half the steps (the probe's are ten to a few
    // hundred, by the machine's and the build's speed)
    BOOST_TEST(u.probe_steps >= 2);
    BOOST_TEST(e.step >= before + u.probe_steps + 4);
    BOOST_TEST(e.step < before + after / 2, "fell back at step " << e.step << " after " << u.probe_steps
                                                                  << " probe steps");
    BOOST_TEST(e.from == 2);
    BOOST_TEST(e.to == 1);
    // thread 1's force phase takes 1 ms, the whole step's work on thread 0
    // tens of microseconds: the ratio is far above 1
    BOOST_TEST(e.ratio > 2.0);
    BOOST_TEST(e.retry_after == 0.0);
    BOOST_TEST(u.fallen_back());
    BOOST_TEST(u.requested == 2);
    BOOST_TEST(u.used == 1);
    // 2 threads up to the fallback but for the probe, one after it
    BOOST_TEST(u.threaded_steps + u.probe_steps == e.step);
    BOOST_TEST(sim->state_hash() == one->state_hash(), "after the fallback at step " << e.step);
}

// The way back: on one thread for retry_seconds of wall time, the step tries
// its 2 threads again; thread 1 still late, it falls back again, and waits
// twice as long before the next try. Then thread 1 is on time again: the
// next retry finds 2 threads no slower and keeps them. The same bits as one
// thread at the end. The bugs caught: no retry, a retry that does not double
// its wait (a busy machine retried every minute forever), bits that change.
BOOST_AUTO_TEST_CASE(a_fallback_tries_the_threads_again_and_waits_longer_each_time) {
    if (!gf::has_threads) return;
    LateThreadHook hook;
    auto sim = small_discharge(2);
    sim->set_thread_fallback(quick_watch(0.01));
    late_thread = true;
    std::int64_t done = 0;
    // steps until the step has made n changes of its threads (at most `cap` steps in all)
    auto until = [&](std::size_t n, std::int64_t cap) {
        while (done < cap && sim->thread_use().events.size() < n) {
            sim->step();
            ++done;
        }
    };
    until(3, 6000);
    auto events = sim->thread_use().events;
    BOOST_REQUIRE(events.size() == 3u);
    BOOST_TEST(events[0].to == 1);
    BOOST_TEST(events[0].retry_after == 0.01);
    BOOST_TEST(events[1].from == 1);
    BOOST_TEST(events[1].to == 2);
    // the retry after 10 ms on one thread (at the end of a period)
    BOOST_TEST(events[1].step > events[0].step);
    BOOST_TEST(events[1].wall - events[0].wall >= 0.01);
    BOOST_TEST(events[2].to == 1);
    BOOST_TEST(events[2].retry_after == 0.02);
    // thread 1 on time: the retry after 20 ms finds 2 threads (on a machine
    // whose other core is busy they may fall back again: only the retry and
    // the bits are certain); 20000 steps of one thread are far more than 20 ms
    late_thread = false;
    until(4, 20000);
    events = sim->thread_use().events;
    BOOST_REQUIRE(events.size() == 4u);
    BOOST_TEST(events[3].to == 2);
    BOOST_TEST(events[3].wall - events[2].wall >= 0.02);  // twice the first wait
    auto one = small_discharge(1);
    one->run(done);
    BOOST_TEST(sim->state_hash() == one->state_hash(), "after " << done << " steps");
}

BOOST_AUTO_TEST_CASE(the_fallback_settings_are_checked) {
    auto sim = small_discharge(1);
    gf::ThreadFallback f;
    f.periods = 0;
    gtest::expect_error([&] { sim->set_thread_fallback(f); }, {"thread fallback periods must be >= 1, got 0"});
    f = {};
    f.period_seconds = 0;
    gtest::expect_error([&] { sim->set_thread_fallback(f); }, {"period_seconds"});
    f = {};
    f.retry_seconds = -1;
    gtest::expect_error([&] { sim->set_thread_fallback(f); }, {"retry_seconds"});
    f = {};
    f.probe_seconds = 0;
    gtest::expect_error([&] { sim->set_thread_fallback(f); }, {"probe_seconds"});
    BOOST_TEST(!sim->thread_fallback().enabled);  // a rejected setting changes nothing
}
