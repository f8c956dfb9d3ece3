#pragma once
// Threads. grainflow uses OpenMP when the including program is compiled with
// it (-fopenmp; the CMake target grainflow::grainflow adds it when OpenMP is
// found), and runs on one thread otherwise. Every parallel loop in the library
// gives the same bits on any number of threads: work is split only where each
// output element is written by one iteration, and every sum is taken in an
// order that does not depend on the split (docs/architecture.md, "Threads").
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <thread>
#include <utility>
#include <vector>

#include "error.hpp"

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace grainflow {

/// True when the library was compiled with OpenMP.
inline constexpr bool has_threads =
#if defined(_OPENMP)
    true;
#else
    false;
#endif

/// The number of threads the library's parallel loops use (OpenMP's
/// omp_get_max_threads(): OMP_NUM_THREADS, or the cores); 1 without OpenMP.
inline int threads() {
#if defined(_OPENMP)
    return omp_get_max_threads();
#else
    return 1;
#endif
}

/// Sets the number of threads for the library's parallel loops. n must be >= 1;
/// without OpenMP only n = 1 is accepted, and asking for more is an error that
/// says so, never a silent single-threaded run.
inline void set_threads(int n) {
    require(n >= 1, "threads must be >= 1, got ", n);
#if defined(_OPENMP)
    omp_set_num_threads(n);
#else
    require(n == 1, "threads = ", n, " asked for, but grainflow was compiled without OpenMP (one thread only)");
#endif
}

/// When a step on several threads gives them up for one, and when it tries
/// them again (Simulation::set_thread_fallback; docs/performance.md, "Threads
/// on a shared machine"). The step measures its own speed, body-steps per
/// wall second over periods, on its threads and, in a probe period now and
/// then, on one thread. Where another process holds one of the cores, the
/// thread that shares it arrives late at every barrier and the team runs
/// slower than one thread would; on cores of their own, two threads run
/// about 1.8 times one. The bits are the same on any number of threads, so
/// the switch changes nothing but the speed.
struct ThreadFallback {
    bool enabled = true;  ///< false: the step keeps its threads, whatever it measures
    /// A period: this much wall time at least (the scheduler's time slices are
    /// milliseconds: a period sees many of them). > 0.
    double period_seconds = 0.25;
    /// Consecutive team periods slower than `ratio` times one thread that
    /// make the step fall back: one slow period (another program's burst) is
    /// not enough. >= 1.
    int periods = 2;
    /// A team period is slow when its time per body-step exceeds `ratio` times
    /// one thread's (1: fall back only when the threads are slower than one
    /// would be). > 0.
    double ratio = 1.0;
    /// After a fallback the step tries its threads again (one period) after
    /// this much wall time on one thread, doubled at every fallback after the
    /// first (so a machine that stays busy costs a slow period now and then,
    /// fewer and fewer); 0: never. >= 0.
    double retry_seconds = 60;
    /// One thread's speed is measured in the first period and again in a
    /// probe period once this much wall time has passed since the last
    /// measurement (a probe costs an idle machine the second thread for one
    /// period: 0.25 s in 60, 0.2 % of the run). > 0.
    double probe_seconds = 60;
};

/// A change of the step's threads (Simulation::thread_use).
struct ThreadEvent {
    std::int64_t step = 0;  ///< the step count after which it happened (step_count())
    double time = 0;        ///< the simulated time then (time())
    int from = 1, to = 1;   ///< threads before and after
    /// A fallback: the ratio of its last period (the team's time per body-step
    /// over one thread's); a retry: 0.
    double ratio = 0;
    /// A fallback: the wall seconds on one thread before the retry (0: none).
    double retry_after = 0;
    double wall = 0;  ///< when, on the steady clock (detail::seconds_now)
};

/// How the step used its threads (Simulation::thread_use).
struct ThreadUse {
    int requested = 1;  ///< threads the last step would use without a fallback (detail::threads_for)
    int used = 1;       ///< distinct threads that ran the last step's ranges (a probe's step not counted)
    std::int64_t threaded_steps = 0;  ///< steps in which more than one thread ran ranges
    std::int64_t probe_steps = 0;     ///< steps run on one thread to measure its speed (ThreadFallback)
    /// The last team period's ratio (its time per body-step over one
    /// thread's); NaN before one ended.
    double ratio = std::numeric_limits<double>::quiet_NaN();
    std::vector<ThreadEvent> events;  ///< fallbacks and retries, in order
    bool fallen_back() const { return used < requested && !events.empty() && events.back().to == 1; }
};

namespace detail {

/// The fallback's decision over the watch periods (ThreadFallback): a streak
/// of slow periods. Kept apart from the step so that the tests can feed it
/// the periods of an idle and of a busy machine.
class SlowStreak {
public:
    /// A team period ended: `wall` seconds on the team for some work, `alone`
    /// the seconds one thread took for as much. True when the step should
    /// fall back. A period with nothing measured (a zero) leaves the streak as it is.
    bool end_period(double wall, double alone, const ThreadFallback& f) {
        if (!(wall > 0) || !(alone > 0)) return false;
        ratio_ = wall / alone;
        streak_ = ratio_ > f.ratio ? streak_ + 1 : 0;
        return streak_ >= f.periods;
    }
    void reset() { streak_ = 0; }
    double ratio() const { return ratio_; }
    int streak() const { return streak_; }

private:
    int streak_ = 0;
    double ratio_ = std::numeric_limits<double>::quiet_NaN();
};

/// A test's hook into the threaded step: when set, each thread calls it with
/// its thread number at the start of each of its ranges' force phase (the
/// tests make a thread late with it and watch the step fall back). Null in
/// any program.
inline void (*force_phase_hook)(int thread) = nullptr;

/// A test's clock for the fallback's watch (ThreadPlan::watch): when set,
/// the watch reads its time from it instead of the steady clock, so that a
/// test can feed it the speeds of an idle and of a busy machine. Null in any
/// program.
inline double (*watch_clock)() = nullptr;

/// Elements a thread gets at least before a loop is split (below it the fork
/// and join, about a microsecond, would cost more than the loop). A variable,
/// not a constant, so that the tests can split small scenes (set it to 8) and
/// check the parallel paths' bits against one thread.
inline std::size_t min_per_thread = 2048;

/// Whether the step moves its cuts by the threads' measured speeds (on by
/// default; the tests switch it off and on to show that the cuts do not change
/// the bits).
inline bool balance_threads = true;

/// The t-th of T contiguous ranges of [0, n), boundaries on multiples of 8
/// elements (a 64-byte line of doubles), so that no two threads write one line.
inline std::pair<std::size_t, std::size_t> split_range(std::size_t n, int t, int T) {
    const std::size_t blocks = (n + 7) / 8, T_ = static_cast<std::size_t>(T), t_ = static_cast<std::size_t>(t);
    const std::size_t lo = std::min(n, 8 * (blocks * t_ / T_)), hi = std::min(n, 8 * (blocks * (t_ + 1) / T_));
    return {lo, hi};
}

/// The threads a loop of n elements is split over: OpenMP's maximum, but at
/// least `grain` elements each (1 without OpenMP, or inside a parallel region).
/// Loops over heavy elements (grid rows of the coarse-graining) pass a small grain.
inline int threads_for(std::size_t n, std::size_t grain = min_per_thread) {
#if defined(_OPENMP)
    if (omp_in_parallel()) return 1;
    return static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(omp_get_max_threads()),
                                                   std::max<std::size_t>(1, n / std::max<std::size_t>(grain, 1))));
#else
    (void)n;
    (void)grain;
    return 1;
#endif
}

/// Calls f(r) for r = 0 .. T-1, the calls shared between up to T threads (one
/// each, unless the runtime gives fewer: then a thread takes several). f(r)
/// must write only what range r owns.
template <class F>
void parallel_for_each_range(int T, F&& f) {
#if defined(_OPENMP)
    if (T > 1) {
#pragma omp parallel num_threads(T)
        {
            const int nt = omp_get_num_threads();
            for (int r = omp_get_thread_num(); r < T; r += nt) f(r);
        }
        return;
    }
#endif
    for (int r = 0; r < T; ++r) f(r);
}

/// Calls f(lo, hi) on contiguous ranges that cover [0, n) once, on the
/// library's threads. f must write only elements of its range (or state of its
/// own): then the result is the same bits for any number of threads, because
/// each element is computed by the same instructions whatever the split.
template <class F>
void parallel_ranges(std::size_t n, F&& f, std::size_t grain = min_per_thread) {
    const int T = threads_for(n, grain);
    parallel_for_each_range(T, [&](int r) {
        const auto [lo, hi] = split_range(n, r, T);
        if (lo < hi) f(lo, hi);
    });
}

/// Cuts of [0, n) into w.size() contiguous ranges, range r getting about the
/// share w[r] / sum(w) (the weights need not be normalised), the cuts on
/// multiples of 8 elements like split_range's. Equal weights give equal ranges.
inline void weighted_cuts(std::size_t n, const std::vector<double>& w, std::vector<std::size_t>& cut) {
    const std::size_t R = w.size();
    cut.assign(R + 1, 0);
    double total = 0;
    for (const double x : w) total += x;
    double acc = 0;
    for (std::size_t r = 0; r + 1 < R; ++r) {
        acc += w[r];
        const double at = static_cast<double>(n) * acc / total;
        const auto c = static_cast<std::size_t>(8 * std::llround(at / 8));
        cut[r + 1] = std::clamp(c, cut[r], n);
    }
    cut[R] = n;
}

/// Moves the weights of R ranges (summing to anything) half-way to their
/// shares of the measured speed (speed(r): range r's work per second, all
/// > 0), each kept within 0.5 / R .. 1.5 / R, and normalises them: how the
/// step and the coarse-graining move their cuts by the threads' speeds.
template <class Speed>
void move_weights(std::vector<double>& weight, Speed speed) {
    const std::size_t R = weight.size();
    double speed_sum = 0, old_sum = 0, w_sum = 0;
    for (std::size_t r = 0; r < R; ++r) speed_sum += speed(r);
    for (const double w : weight) old_sum += w;
    for (std::size_t r = 0; r < R; ++r) {
        const double share = speed(r) / speed_sum;
        weight[r] = std::clamp(0.5 * weight[r] / old_sum + 0.5 * share, 0.5 / static_cast<double>(R),
                               1.5 / static_cast<double>(R));
        w_sum += weight[r];
    }
    for (double& w : weight) w /= w_sum;
}

/// Seconds on a steady clock (the load balance's per-range timings, the
/// barrier's spin).
inline double seconds_now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// How long a thread that reaches a Barrier before its partners spins before
/// it sleeps in the kernel. The rule of competitive spinning: spin about as
/// long as a sleep and a wake-up cost, and a wait never costs more than twice
/// the better of spinning through it and sleeping through it. A sleep costs
/// the waker a futex call and the sleeper its wake-up latency, tens of
/// microseconds on a virtual machine (benchmarks/barrier_cost.cpp measures
/// it: "partner late by"); the threads of the step reach its barriers within
/// a few microseconds of each other when each has a core, so on an idle
/// machine they never sleep and the barrier costs what a spin costs. And it is
/// short against a scheduler's time slice (milliseconds): when the partner
/// has lost its core to another process, the waiting thread gives its own
/// core back after this long, and the kernel can run the partner there
/// (docs/performance.md, "Threads on a shared machine"). Timed, not counted in
/// pause rounds: the length of a pause differs by an order of magnitude
/// between CPUs (barrier_cost prints this one's).
inline constexpr double barrier_spin_seconds = 50e-6;

/// A barrier for the threads of one OpenMP region: it spins (the CPU's pause
/// hint) for barrier_spin_seconds, then sleeps on the generation
/// (std::atomic::wait: a futex on Linux) until the last thread to arrive
/// wakes it. The last arrival calls notify only when a thread sleeps, so a
/// barrier that nobody slept at makes no system call. A counter and a
/// generation on separate cache lines; it costs a fraction of OpenMP's own
/// barrier (benchmarks/barrier_cost.cpp; docs/performance.md, "Threads"), and
/// the step has several. The arrival's acq_rel and the release of the new
/// generation make every write before the barrier visible after it.
class Barrier {
public:
    explicit Barrier(double spin_seconds = barrier_spin_seconds) : spin_(spin_seconds) {}

    void wait(int nt) {
        if (nt <= 1) return;
        const unsigned g = generation_.load(std::memory_order_acquire);
        if (arrived_.fetch_add(1, std::memory_order_acq_rel) == nt - 1) {
            arrived_.store(0, std::memory_order_relaxed);
            // seq_cst with the sleeper's count and load (the store-buffering
            // pattern): a thread that counted itself before this store is
            // seen here and woken; one that counts itself after sees g + 1
            generation_.store(g + 1, std::memory_order_seq_cst);
            if (sleepers_.load(std::memory_order_seq_cst) != 0) generation_.notify_all();
            return;
        }
        if (spin(g)) return;
        sleepers_.fetch_add(1, std::memory_order_seq_cst);
        sleeps_.fetch_add(1, std::memory_order_relaxed);
        while (generation_.load(std::memory_order_seq_cst) == g) generation_.wait(g, std::memory_order_acquire);
        sleepers_.fetch_sub(1, std::memory_order_relaxed);
    }

    /// How many times a thread slept at this barrier (the tests, barrier_cost).
    std::uint64_t sleeps() const { return sleeps_.load(std::memory_order_relaxed); }

private:
    /// Spins until the generation moves on (true) or the spin time is up
    /// (false). The clock is read every 16 rounds, from the 16th on, so that
    /// a barrier reached at once by every thread never reads it.
    bool spin(unsigned g) const {
        double deadline = -1;
        for (unsigned k = 1;; ++k) {
            if (generation_.load(std::memory_order_acquire) != g) return true;
#if defined(__x86_64__) || defined(__i386__)
            __builtin_ia32_pause();
#elif defined(__aarch64__)
            asm volatile("yield");
#endif
            if ((k & 15) == 0) {
                const double now = seconds_now();
                if (deadline < 0)
                    deadline = now + spin_;
                else if (now >= deadline)
                    return false;
            }
        }
    }

    alignas(64) std::atomic<int> arrived_{0};
    alignas(64) std::atomic<unsigned> generation_{0};
    alignas(64) std::atomic<int> sleepers_{0};
    std::atomic<std::uint64_t> sleeps_{0};
    double spin_;
};

/// One thread's view of a team working through the phases of a step in one
/// parallel region (run_team): its number t of nt, the team's barrier, and the
/// slot for an error of a serial section.
struct Team {
    int t = 0, nt = 1;
    Barrier* barrier = nullptr;
    std::exception_ptr* error = nullptr;
    std::atomic<bool>* failed = nullptr;

    bool master() const { return t == 0; }
    /// Waits until every thread of the team has arrived here.
    void sync() const {
        if (nt > 1) barrier->wait(nt);
    }
    /// Runs g on thread 0 while the others wait, then syncs (it does not sync
    /// before: g may follow a sync, or work of thread 0's own). An exception from g
    /// (the guard's errors are thrown in serial sections) is kept, run_team
    /// rethrows it after the region, and serial() returns false on every
    /// thread: the phases then return without doing more.
    template <class G>
    bool serial(G&& g) const {
        if (master()) {
            try {
                g();
            } catch (...) {
                *error = std::current_exception();
                failed->store(true, std::memory_order_relaxed);
            }
        }
        sync();
        return !failed->load(std::memory_order_relaxed);
    }
};

/// Calls f(team) on T threads in one OpenMP region (on the calling thread
/// alone when T == 1 or without OpenMP), then rethrows what a serial section
/// threw. Between serial sections f must not throw: an exception that leaves
/// a thread of the region would end the program.
template <class F>
void run_team(int T, F&& f) {
    Barrier barrier;
    std::exception_ptr error;
    std::atomic<bool> failed{false};
#if defined(_OPENMP)
    if (T > 1) {
#pragma omp parallel num_threads(T)
        {
            const Team team{omp_get_thread_num(), omp_get_num_threads(), &barrier, &error, &failed};
            f(team);
        }
    } else
#endif
    {
        (void)T;
        const Team team{0, 1, &barrier, &error, &failed};
        f(team);
    }
    if (error) std::rethrow_exception(error);
}

}  // namespace detail

}  // namespace grainflow
