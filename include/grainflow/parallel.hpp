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
#include <exception>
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

namespace detail {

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

/// A barrier for the threads of one OpenMP region, spinning (with the CPU's
/// pause hint, and yielding after a few thousand rounds so that a descheduled
/// partner gets its core back). It costs a fraction of OpenMP's own barrier
/// (benchmarks/barrier_cost.cpp; docs/performance.md, "Threads"), and the
/// step has five of them. The arrival's acq_rel and the release of the new
/// generation make every write before the barrier visible after it.
class SpinBarrier {
public:
    void wait(int nt) {
        if (nt <= 1) return;
        const unsigned g = generation_.load(std::memory_order_acquire);
        if (arrived_.fetch_add(1, std::memory_order_acq_rel) == nt - 1) {
            arrived_.store(0, std::memory_order_relaxed);
            generation_.store(g + 1, std::memory_order_release);
            return;
        }
        for (int spins = 0; generation_.load(std::memory_order_acquire) == g;) {
            if (++spins < 4096) {
#if defined(__x86_64__) || defined(__i386__)
                __builtin_ia32_pause();
#endif
            } else {
                std::this_thread::yield();
            }
        }
    }

private:
    alignas(64) std::atomic<int> arrived_{0};
    alignas(64) std::atomic<unsigned> generation_{0};
};

/// One thread's view of a team working through the phases of a step in one
/// parallel region (run_team): its number t of nt, the team's barrier, and the
/// slot for an error of a serial section.
struct Team {
    int t = 0, nt = 1;
    SpinBarrier* barrier = nullptr;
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
    SpinBarrier barrier;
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

/// Seconds on a steady clock (the load balance's per-range timings).
inline double seconds_now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace detail

}  // namespace grainflow
