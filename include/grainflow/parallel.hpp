#pragma once
// Threads. grainflow uses OpenMP when the including program is compiled with
// it (-fopenmp; the CMake target grainflow::grainflow adds it when OpenMP is
// found), and runs on one thread otherwise. Every parallel loop in the library
// gives the same bits on any number of threads: work is split only where each
// output element is written by one iteration, and every sum is taken in an
// order that does not depend on the split (docs/architecture.md, "Threads").
#include <algorithm>
#include <cstddef>
#include <utility>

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

/// The number of elements of [0, n) for which count(lo, hi) counts, summed over
/// the ranges (an integer sum: exact, so the same for any number of threads).
template <class F>
long parallel_count(std::size_t n, F&& count) {
    long total = 0;
#if defined(_OPENMP)
    const int T = threads_for(n);
    if (T > 1) {
#pragma omp parallel num_threads(T) reduction(+ : total)
        {
            const int nt = omp_get_num_threads();
            for (int r = omp_get_thread_num(); r < T; r += nt) {
                const auto [lo, hi] = split_range(n, r, T);
                if (lo < hi) total += count(lo, hi);
            }
        }
        return total;
    }
#endif
    if (n > 0) total = count(std::size_t{0}, n);
    return total;
}

}  // namespace detail

}  // namespace grainflow
