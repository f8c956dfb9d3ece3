#pragma once
// Cell grid and Verlet contact lists with history columns.
//
// A ContactList holds candidate contacts (circle pairs, or circle-wall pairs)
// within the cut-off plus the skin, each with a stable 64-bit key and
// `history_size` history columns parallel to it, so the force loop reads them
// sequentially. A rebuild carries histories over by key with a sorted lookup,
// never a hash map, so the iteration order is fixed and results do not depend
// on anything but the state (docs/pitfalls.md, "Contact history lost on a neighbour-list rebuild").
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "../parallel.hpp"
#include "../state.hpp"

namespace grainflow::neighbor {

/// Uniform grid of square cells over a bounding box; `order` lists the items
/// sorted by cell (row-major, y slowest), `start[c]..start[c+1]` those in cell c.
struct CellGrid {
    double x0 = 0, y0 = 0, cell = 1, inv_cell = 1;
    int nx = 1, ny = 1;
    std::vector<index_t> start, order, cell_of;

    int cell_x(double x) const { return std::clamp(static_cast<int>((x - x0) * inv_cell), 0, nx - 1); }
    int cell_y(double y) const { return std::clamp(static_cast<int>((y - y0) * inv_cell), 0, ny - 1); }

    /// Counting sort of n points by cell; stable, so ties keep their index order.
    void build(const double* x, const double* y, std::size_t n, double cell_size) {
        double xmin = 0, xmax = 0, ymin = 0, ymax = 0;
        if (n > 0) {
            xmin = xmax = x[0];
            ymin = ymax = y[0];
            for (std::size_t i = 1; i < n; ++i) {
                xmin = std::min(xmin, x[i]);
                xmax = std::max(xmax, x[i]);
                ymin = std::min(ymin, y[i]);
                ymax = std::max(ymax, y[i]);
            }
        }
        cell = cell_size;
        inv_cell = 1.0 / cell_size;
        x0 = xmin;
        y0 = ymin;
        nx = std::max(1, static_cast<int>((xmax - xmin) * inv_cell) + 1);
        ny = std::max(1, static_cast<int>((ymax - ymin) * inv_cell) + 1);
        const std::size_t nc = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
        start.assign(nc + 1, 0);
        cell_of.resize(n);
        for (std::size_t i = 0; i < n; ++i) {
            const index_t c = cell_y(y[i]) * nx + cell_x(x[i]);
            cell_of[i] = c;
            ++start[static_cast<std::size_t>(c) + 1];
        }
        for (std::size_t c = 0; c < nc; ++c) start[c + 1] += start[c];
        order.resize(n);
        std::vector<index_t> fill(start.begin(), start.end() - 1);
        for (std::size_t i = 0; i < n; ++i)
            order[static_cast<std::size_t>(fill[static_cast<std::size_t>(cell_of[i])]++)] = static_cast<index_t>(i);
    }
};

/// Candidate contacts with their history columns and the per-contact force
/// outputs of the two-phase force loop (compute all, then scatter).
template <int H>
struct ContactList {
    std::vector<index_t> a, b;       ///< circle indices (wall list: b = segment index)
    std::vector<std::uint64_t> key;  ///< stable key of the contact
    std::array<std::vector<double>, H> history;
    /// Per-contact constants of the pair list, set by the simulation after every
    /// build or load: R_eff = R_a R_b / (R_a + R_b) and m_eff of the two bodies
    /// (computed once per rebuild instead of twice a division per step). Empty
    /// in a scene of one radius and one mass (the kernels' uniform form reads
    /// none) and in the wall list: 16 bytes a listed pair not held.
    std::vector<double> r_eff, m_eff;
    /// Scratch of the two-phase force loop: the force on `a` and n x F_t (the
    /// torques are -R_a and -R_b times it).
    std::vector<double> out_fx, out_fy, out_nxft;

    /// carry_over_from's index: where each high half of the old keys starts
    /// (scratch, kept between rebuilds so that it is not allocated each time).
    std::vector<std::uint32_t> old_start_;

    std::size_t size() const { return a.size(); }

    void clear() {
        a.clear();
        b.clear();
        key.clear();
    }
    void push(index_t i, index_t j, std::uint64_t k) {
        a.push_back(i);
        b.push_back(j);
        key.push_back(k);
    }

    /// Sizes the per-contact scratch to the list (zeros); the constants are
    /// left empty for the simulation to fill (NeighborManager::update_pair_constants).
    void reset_scratch() {
        const std::size_t n = size();
        r_eff.clear();
        m_eff.clear();
        out_fx.assign(n, 0.0);
        out_fy.assign(n, 0.0);
        out_nxft.assign(n, 0.0);
    }

    /// After a.b.key were refilled: give each contact the history its key had
    /// in `old` (zero if none, or if `erased(key)` says so).
    template <class Erased>
    void carry_over_from(const std::vector<std::uint64_t>& old_keys, const std::array<std::vector<double>, H>& old_hist,
                         Erased erased) {
        const std::size_t n = size();
        for (auto& col : history) col.assign(n, 0.0);
        reset_scratch();
        if constexpr (H > 0) {
            if (old_keys.empty()) return;
            // The old keys are sorted, so those of one high half (a pair's
            // circle a; a wall contact's circle, in blocks of 4096 keys) are
            // consecutive. With dense keys (the usual case: body ids 0 .. N-1)
            // an array by the high half finds a key's few candidates at once,
            // instead of a binary search over all old keys for each contact
            // (which was the rebuild's own hottest loop; CHANGELOG.md, "The
            // history carry-over"). The same slots, so the same histories.
            const std::uint64_t top = old_keys.back() >> 32;
            const bool indexed = top < 8 * (n + old_keys.size()) + 1024 && old_keys.size() < (std::uint64_t{1} << 32);
            if (indexed) {
                old_start_.assign(static_cast<std::size_t>(top) + 2, 0);
                for (const std::uint64_t k : old_keys) ++old_start_[static_cast<std::size_t>(k >> 32) + 1];
                for (std::size_t q = 1; q < old_start_.size(); ++q) old_start_[q] += old_start_[q - 1];
            }
            for (std::size_t k = 0; k < n; ++k) {
                std::size_t slot = old_keys.size();
                if (indexed) {
                    const std::uint64_t hi = key[k] >> 32;
                    if (hi > top) continue;
                    for (std::size_t q = old_start_[static_cast<std::size_t>(hi)];
                         q < old_start_[static_cast<std::size_t>(hi) + 1]; ++q)
                        if (old_keys[q] == key[k]) {
                            slot = q;
                            break;
                        }
                } else {
                    const auto it = std::lower_bound(old_keys.begin(), old_keys.end(), key[k]);
                    if (it != old_keys.end() && *it == key[k]) slot = static_cast<std::size_t>(it - old_keys.begin());
                }
                if (slot == old_keys.size() || erased(key[k])) continue;
                for (int h = 0; h < H; ++h) history[h][k] = old_hist[h][slot];
            }
        }
    }

    /// Contact indices `idx` sorted by key (the keys are distinct). With dense
    /// high halves (a pair's circle a; the usual case, body ids 0 .. N-1): a
    /// counting sort by the high half, then an insertion sort, which only
    /// has to order each circle's few entries. It was std::sort, the largest
    /// part of a rebuild (CHANGELOG.md, "Force rows").
    void sort_by_key(std::vector<std::size_t>& idx) const {
        std::uint64_t top = 0;
        for (const std::size_t k : idx) top = std::max(top, key[k] >> 32);
        if (idx.empty() || top >= 8 * idx.size() + 1024 || idx.size() >= (std::uint64_t{1} << 32)) {
            std::sort(idx.begin(), idx.end(), [&](std::size_t p, std::size_t q) { return key[p] < key[q]; });
            return;
        }
        std::vector<std::uint32_t> start(static_cast<std::size_t>(top) + 2, 0);
        for (const std::size_t k : idx) ++start[static_cast<std::size_t>(key[k] >> 32) + 1];
        for (std::size_t q = 1; q < start.size(); ++q) start[q] += start[q - 1];
        std::vector<std::size_t> out(idx.size());
        for (const std::size_t k : idx) out[start[static_cast<std::size_t>(key[k] >> 32)]++] = k;
        for (std::size_t i = 1; i < out.size(); ++i) {
            const std::size_t k = out[i];
            std::size_t j = i;
            for (; j > 0 && key[out[j - 1]] > key[k]; --j) out[j] = out[j - 1];
            out[j] = k;
        }
        idx.swap(out);
    }

    /// The contacts that hold a non-zero history, sorted by key (input of carry_over_from).
    void live_history(std::vector<std::uint64_t>& keys, std::array<std::vector<double>, H>& hist) const {
        keys.clear();
        for (auto& col : hist) col.clear();
        if constexpr (H > 0) {
            std::vector<std::size_t> idx;
            for (std::size_t k = 0; k < size(); ++k) {
                bool live = false;
                for (int h = 0; h < H; ++h) live = live || history[h][k] != 0.0;
                if (live) idx.push_back(k);
            }
            sort_by_key(idx);
            for (std::size_t k : idx) {
                keys.push_back(key[k]);
                for (int h = 0; h < H; ++h) hist[h].push_back(history[h][k]);
            }
        }
    }
};

/// How the pair list is split between threads for the force scatter, so that
/// no circle is written by two threads and every circle still receives its
/// pair forces in ascending list order, the order of a serial scatter (the
/// bits are then those of one thread, for any number of threads).
///
/// The list is cut into `ranges` contiguous ranges; the owner of a circle is
/// the first range that touches it. A thread scatters its range's pairs onto
/// the circles its range owns; a side of a pair whose circle belongs to an
/// earlier range is "deferred", and all deferred sides are added after the
/// threads join, range after range, in list order: after every earlier
/// range's contributions, before no later one. Pairs come in cell order over
/// spatially sorted circles, so only circles near a cut are deferred: 0.31 %
/// of the pair sides of the settled 15000-disc bed on 2 ranges (bench_step).
struct ScatterPlan {
    int ranges = 0;          ///< the split this plan was made for (0: none yet)
    std::size_t pairs = 0;   ///< the list length it was made for
    std::vector<std::size_t> bound;          ///< ranges + 1 cuts of [0, pairs)
    std::vector<std::size_t> special_start;  ///< ranges + 1 offsets into special_k
    std::vector<index_t> special_k;          ///< pairs with a deferred side, ascending
    std::vector<unsigned char> special_defer;  ///< bit 0: a deferred, bit 1: b deferred

    std::vector<int> owner_;  ///< build()'s scratch: the range owning each circle

    /// Bits of special_defer.
    static constexpr unsigned char defer_a = 1, defer_b = 2;

    /// A deferred pair side as the fused scatter found it: the circle and the
    /// force row it would have added (fx, fy, torque, scratch; the step's
    /// force rows, detail/step_kernels.hpp). Added after the barrier, range
    /// after range, in the order found: list order, side a before side b.
    struct DeferredSide {
        index_t circle = 0;
        double row[4] = {0, 0, 0, 0};
    };

    /// Range r's special pairs as a cursor that the fused scatter
    /// (detail::scatter_block) moves along as it goes through the range;
    /// with `out`, the scatter appends the deferred sides' rows to it.
    struct Cursor {
        const index_t* k = nullptr;
        const unsigned char* defer = nullptr;
        std::size_t at = 0, end = 0;
        std::vector<DeferredSide>* out = nullptr;
    };
    Cursor specials(int r) const {
        const auto ru = static_cast<std::size_t>(r);
        return {special_k.data(), special_defer.data(), special_start[ru], special_start[ru + 1]};
    }

    /// A plan for `T` ranges of the list of `np` pairs over `n` circles, cut
    /// where detail::parallel_ranges cuts (detail::split_range).
    void build(int T, std::size_t n, std::size_t np, const index_t* a, const index_t* b) {
        std::vector<std::size_t> cuts(static_cast<std::size_t>(T) + 1);
        for (int r = 0; r < T; ++r) cuts[static_cast<std::size_t>(r)] = grainflow::detail::split_range(np, r, T).first;
        cuts[static_cast<std::size_t>(T)] = np;
        build(cuts, n, a, b);
    }

    /// A plan for the ranges [cuts[r], cuts[r + 1]) of the pair list (cuts
    /// ascending, cuts.front() = 0, cuts.back() = the list's length). Any cuts
    /// give the serial scatter's bits; the step chooses them by the threads'
    /// measured speeds (docs/architecture.md, "Threads").
    void build(const std::vector<std::size_t>& cuts, std::size_t n, const index_t* a, const index_t* b) {
        const std::size_t nr = cuts.size() - 1;
        ranges = static_cast<int>(nr);
        pairs = cuts.back();
        bound = cuts;
        owner_.assign(n, -1);
        std::vector<int>& owner = owner_;
        special_start.assign(nr + 1, 0);
        special_k.clear();
        special_defer.clear();
        for (std::size_t r = 0; r < nr; ++r) {
            const int rr = static_cast<int>(r);
            special_start[r] = special_k.size();
            for (std::size_t k = bound[r]; k < bound[r + 1]; ++k) {
                int& oa = owner[static_cast<std::size_t>(a[k])];
                int& ob = owner[static_cast<std::size_t>(b[k])];
                if (oa < 0) oa = rr;
                if (ob < 0) ob = rr;
                const unsigned char d =
                    static_cast<unsigned char>((oa != rr ? defer_a : 0) | (ob != rr ? defer_b : 0));
                if (d != 0) {
                    special_k.push_back(static_cast<index_t>(k));
                    special_defer.push_back(d);
                }
            }
        }
        special_start[nr] = special_k.size();
    }

    /// Pair sides added after the join (a pair may have both deferred).
    std::size_t deferred_sides() const {
        std::size_t k = 0;
        for (const unsigned char d : special_defer) k += ((d & defer_a) != 0) + ((d & defer_b) != 0);
        return k;
    }
};

/// Builds the half list of circle pairs closer than r_a + r_b + skin, skipping
/// circles of one body. `body` may be null (one circle per body). Pairs come
/// out ordered by the cell of the circle found first, then by index; within a
/// pair, `a` is the circle with the smaller stable key `ckey`.
template <int H>
void build_pairs(ContactList<H>& list, CellGrid& grid, const double* x, const double* y, const double* r,
                 const index_t* body, const std::int64_t* ckey, std::size_t n, double max_radius, double skin) {
    list.clear();
    grid.build(x, y, n, 2 * max_radius + skin);
    // half stencil: this cell (later items only), E, NW, N, NE
    constexpr int sx[4] = {1, -1, 0, 1};
    constexpr int sy[4] = {0, 1, 1, 1};
    for (int cy = 0; cy < grid.ny; ++cy) {
        for (int cx = 0; cx < grid.nx; ++cx) {
            const index_t c = cy * grid.nx + cx;
            for (index_t p = grid.start[static_cast<std::size_t>(c)]; p < grid.start[static_cast<std::size_t>(c) + 1];
                 ++p) {
                const auto i = static_cast<std::size_t>(grid.order[static_cast<std::size_t>(p)]);
                auto test = [&](std::size_t j) {
                    if (body && body[i] == body[j]) return;
                    const double dx = x[i] - x[j], dy = y[i] - y[j];
                    const double cut = r[i] + r[j] + skin;
                    if (dx * dx + dy * dy >= cut * cut) return;
                    // orient every pair by its circles' stable keys, never by
                    // cell or index order: the history xi is the displacement
                    // of `a` relative to `b`, so a pair that came out the other
                    // way round after a rebuild would carry xi with the wrong sign
                    if (ckey[i] < ckey[j])
                        list.push(static_cast<index_t>(i), static_cast<index_t>(j), pair_key(ckey[i], ckey[j]));
                    else
                        list.push(static_cast<index_t>(j), static_cast<index_t>(i), pair_key(ckey[i], ckey[j]));
                };
                for (index_t q = p + 1; q < grid.start[static_cast<std::size_t>(c) + 1]; ++q)
                    test(static_cast<std::size_t>(grid.order[static_cast<std::size_t>(q)]));
                for (int s = 0; s < 4; ++s) {
                    const int ux = cx + sx[s], uy = cy + sy[s];
                    if (ux < 0 || ux >= grid.nx || uy >= grid.ny) continue;
                    const index_t u = uy * grid.nx + ux;
                    for (index_t q = grid.start[static_cast<std::size_t>(u)];
                         q < grid.start[static_cast<std::size_t>(u) + 1]; ++q)
                        test(static_cast<std::size_t>(grid.order[static_cast<std::size_t>(q)]));
                }
            }
        }
    }
}

}  // namespace grainflow::neighbor
