#pragma once
// Work by grid rows for the coarse-graining (docs/architecture.md,
// "Coarse-graining observer"): cg::RowSplit, the threads' contiguous ranges
// of grid rows and their load balance, and cg::build_lists, the counting sort
// of items (circles, legs) into per-row (or per-band) lists.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "../parallel.hpp"

namespace grainflow::observe::cg {

/// Counting sort of items 0 .. n - 1 into nlists lists, item k into lists
/// range_of(k) = [a, b] (CSR: list q is items[start[q] .. start[q + 1]),
/// each in item order).
template <class Range>
inline void build_lists(std::size_t n, std::size_t nlists, Range range_of, std::vector<std::size_t>& start,
                        std::vector<std::size_t>& fill, std::vector<std::uint32_t>& items) {
    start.assign(nlists + 1, 0);
    for (std::size_t k = 0; k < n; ++k) {
        const auto [a, b] = range_of(k);
        for (int q = a; q <= b; ++q) ++start[static_cast<std::size_t>(q) + 1];
    }
    for (std::size_t q = 0; q < nlists; ++q) start[q + 1] += start[q];
    items.resize(start.back());
    fill.assign(start.begin(), start.end() - 1);
    for (std::size_t k = 0; k < n; ++k) {
        const auto [a, b] = range_of(k);
        for (int q = a; q <= b; ++q) items[fill[static_cast<std::size_t>(q)]++] = static_cast<std::uint32_t>(k);
    }
}

/// The threads' ranges of grid rows, moved from frame to frame by their
/// measured speeds (as the step's, detail::balance_threads): a bed fills
/// only part of the study's grid, so equal ranges leave one thread more
/// circles and legs. Any cuts give the same bits.
struct RowSplit {
    std::vector<double> weight, time;  // each thread's weight (its share of rows) and time of the last run
    std::vector<std::size_t> cut;      // thread t's rows: cut[t] .. cut[t + 1] - 1
    /// f(jlo, jhi, t) on `threads` threads, thread t taking the rows jlo ..
    /// jhi - 1 of 0 .. ny - 1 (none when its range is empty); then the
    /// weights moved by the threads' measured speeds.
    template <class F>
    void run(int threads, std::size_t ny, F&& f) {
        const auto thread_count = static_cast<std::size_t>(threads);
        if (weight.size() != thread_count) weight.assign(thread_count, 1.0);
        if (!grainflow::detail::balance_threads) weight.assign(thread_count, 1.0);
        grainflow::detail::weighted_cuts(ny, weight, cut);
        time.assign(thread_count, 0.0);
        grainflow::detail::parallel_for_each_range(threads, [&](int t) {
            const auto t0 = std::chrono::steady_clock::now();
            const std::size_t lo = cut[static_cast<std::size_t>(t)], hi = cut[static_cast<std::size_t>(t) + 1];
            if (lo < hi) f(lo, hi, t);
            time[static_cast<std::size_t>(t)] =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        });
        // the weights half-way to the ranges' rows per second
        bool timed = thread_count > 1;
        for (std::size_t t = 0; t < thread_count; ++t) timed = timed && time[t] > 0 && cut[t + 1] > cut[t];
        if (timed)
            grainflow::detail::move_weights(
                weight, [&](std::size_t t) { return static_cast<double>(cut[t + 1] - cut[t]) / time[t]; });
    }
};

}  // namespace grainflow::observe::cg
