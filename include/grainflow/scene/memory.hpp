#pragma once
// What a run of a scene allocates at its peak, by the key that decides each
// part (memory_estimate), and its check against the machine's memory or the
// scene's limit (detail::check_memory, said with the largest part's key).
#include <cmath>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "definition.hpp"

namespace grainflow::scene {

// ---- resources ----------------------------------------------------------------------

/// This machine's physical memory [bytes] (sysconf; 0 if it cannot be read).
inline double machine_memory() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
    return pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : 0.0;
}

/// One part of a run's memory: the key that decides it, what it is, its bytes.
struct MemoryItem {
    std::string key;
    std::string what;
    double bytes = 0;
};

/// Bytes per unit of what a run holds at its peak (the checkpoint and the
/// outputs built in memory included), from the allocations counted in
/// tests/scene/scene.cpp ("memory_estimate_covers_what_is_allocated"):
namespace memory {
/// a body's circle: its arrays, the neighbour list and contact records of a
/// settled bed, and the checkpoint's copy (a loose fill holds 300 to 370)
inline constexpr double per_circle = 1000;
/// a velocity-profile bin of a region: its accumulator (80), its two JSON
/// copies in the summary (1750 each) and their text (630)
inline constexpr double per_bin = 4500;
/// a region's sample of RegionStats (15 doubles), kept for the block errors, and the checkpoint's two copies
inline constexpr double per_region_sample = 3 * 120;
/// a coarse-graining point beyond the constructor's arrays: the checkpoint's
/// three copies of its 25 accumulators (save_state), the 27 components of
/// fields() and their text in fields.csv (about 22 characters each)
inline constexpr double per_point_fields = 27 * 8 + 27 * 22;
/// a row of the time series: 5 doubles, its text and the checkpoint's copies
inline constexpr double per_series_row = 200;
}  // namespace memory

/// What a run of `sc` allocates at its peak, by the key that decides each
/// part; `cg` the coarse-graining grid (nullptr: sc's, if it has one).
inline std::vector<MemoryItem> memory_estimate(const Scene& sc, const observe::CoarseGrainDef* cg = nullptr) {
    using grainflow::detail::cat;
    std::vector<MemoryItem> out;
    const auto& p = sc.particles;
    const double circles = static_cast<double>(p.N) * (1 + p.X_db);
    out.push_back({"particles.N", cat(p.N, " bodies"), circles * memory::per_circle});
    const double total = static_cast<double>(sc.steps(sc.phases.discharge_time));
    out.push_back({"outputs.timeseries_every", "the time series",
                   (total / std::max(1.0, static_cast<double>(sc.steps(sc.outputs.timeseries_every))) + 1) *
                       memory::per_series_row});
    const auto regions = [&](const RegionObserver& ro, const char* name, bool series) {
        if (!ro.enabled) return;
        double bins = 0;
        for (const auto& r : ro.regions) bins += r.profile.bins;
        out.push_back({cat("observers.", name, ".regions"), cat(ro.regions.size(), " regions of ", bins, " bins"),
                       bins * memory::per_bin});
        if (series) {
            const double every = std::max(1.0, static_cast<double>(sc.steps(ro.sample_every)));
            const double samples = std::max(0.0, total - static_cast<double>(sc.steps(ro.from))) / every + 1;
            out.push_back({cat("observers.", name, ".sample_every"),
                           cat(samples, " samples of ", ro.regions.size(), " regions"),
                           samples * static_cast<double>(ro.regions.size()) * memory::per_region_sample});
        }
    };
    regions(sc.observers.region_stats, "region_stats", true);
    regions(sc.observers.order_parameter, "order_parameter", false);
    if (!cg && sc.observers.coarse_grain) cg = &sc.observers.cg;
    if (cg) {
        const auto [nx, ny] = observe::CoarseGrain::grid_points(*cg);
        out.push_back({"observers.coarse_grain.spacing", cat("the coarse-graining grid of ", nx, " x ", ny, " points"),
                       observe::CoarseGrain::storage_bytes(*cg) + 3 * observe::CoarseGrain::accumulator_bytes(*cg) +
                           nx * ny * memory::per_point_fields});
    }
    return out;
}

namespace detail {
/// memory_estimate() against sc.memory_limit (or this machine's memory): a
/// SceneError naming the largest part's key, and every part, if it cannot fit.
inline void check_memory(const Scene& sc, const observe::CoarseGrainDef* cg = nullptr) {
    using grainflow::detail::cat;
    const double limit = sc.memory_limit > 0 ? sc.memory_limit : machine_memory();
    if (!(limit > 0)) return;  // unknown: nothing to compare with
    const auto items = memory_estimate(sc, cg);
    double sum = 0;
    const MemoryItem* big = &items.front();
    for (const auto& i : items) {
        sum += i.bytes;
        if (i.bytes > big->bytes) big = &i;
    }
    if (sum <= limit) return;
    const auto gb = [](double b) { return cat(std::round(b / 1e7) / 100, " GB"); };
    std::string parts;
    for (const auto& i : items)
        if (i.bytes >= 0.01 * sum) parts += cat(parts.empty() ? "" : "; ", i.key, ": ", i.what, ", ", gb(i.bytes));
    // the key's value as the echo holds it (none for the regions, an array)
    const auto ptr = nlohmann::json::json_pointer("/" + [&] {
        std::string k = big->key;
        for (auto& c : k)
            if (c == '.') c = '/';
        return k;
    }());
    const std::string value = sc.echo.contains(ptr) && !sc.echo.at(ptr).is_array() ? " = " + sc.echo.at(ptr).dump() : "";
    throw SceneError(cat(big->key, value, ": the run would need an estimated ", gb(sum), " of memory (", parts,
                         "), more than ", sc.memory_limit > 0 ? "the limit's " : "this machine's ", gb(limit)));
}
}  // namespace detail

}  // namespace grainflow::scene
