#pragma once
// NeighborManager: the step's contact lists and when they are made again.
// It holds the pair and wall lists (neighbor/verlet_list.hpp), the circles'
// positions at the last build (the skin check: a rebuild when some circle has
// moved more than half the skin since), the bodies whose histories the next
// build drops (reinserted bodies), and the build itself: the live histories
// kept by key, the pairs listed from a cell grid, the wall candidates, the
// histories carried over, the per-pair constants R_eff and m_eff.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "../geometry/segment.hpp"
#include "../neighbor/verlet_list.hpp"
#include "../state.hpp"

namespace grainflow {

template <int H>
struct NeighborManager {
    using List = neighbor::ContactList<H>;

    neighbor::CellGrid grid;  ///< the build's cell grid (also the spatial sort's scratch)
    List pairs, walls;
    std::vector<double> ref_x, ref_y;      ///< circle positions at the last build (the skin check)
    std::vector<std::int64_t> erased_ids;  ///< bodies whose histories the next build drops, sorted
    bool needs_rebuild = true;
    std::int64_t rebuilds = 0;

    /// The squared distance a circle may move from its position at the last
    /// build before the lists must be made again: (skin / 2)^2. Two circles
    /// that each moved less than skin/2 cannot have come closer than their
    /// listed cut-off R_a + R_b + skin allows for.
    static double skin_check_limit2(double skin) { return 0.25 * skin * skin; }

    /// The histories that hold something, by key, before the indices change
    /// (a spatial sort or new circles): the input of build()'s carry-over.
    void keep_live_histories() {
        pairs.live_history(old_pair_keys_, old_pair_history_);
        walls.live_history(old_wall_keys_, old_wall_history_);
    }

    /// The lists of the circles `c` as they now are (keep_live_histories
    /// first): the pairs closer than R_a + R_b + skin (never two circles of one
    /// body, `circle_body` null for one circle a body), every circle against
    /// every segment (few segments), each contact given the history its key
    /// had unless one of its bodies was erased; then the per-pair constants
    /// and the reference positions of the skin check.
    void build(const CircleView& c, const index_t* circle_body, const std::int64_t* circle_keys, int key_stride,
               double max_circle_radius, double skin, const std::vector<geometry::Segment>& segments, bool uniform) {
        neighbor::build_pairs(pairs, grid, c.x, c.y, c.radius, circle_body, circle_keys, c.n, max_circle_radius, skin);
        auto body_of_key = [&](std::int64_t circle_key) { return circle_key / key_stride; };
        auto pair_erased = [&](std::uint64_t key) {
            if (erased_ids.empty()) return false;
            const std::int64_t lo = body_of_key(static_cast<std::int64_t>(key >> 32)),
                               hi = body_of_key(static_cast<std::int64_t>(key & 0xffffffffu));
            return std::binary_search(erased_ids.begin(), erased_ids.end(), lo) ||
                   std::binary_search(erased_ids.begin(), erased_ids.end(), hi);
        };
        pairs.carry_over_from(old_pair_keys_, old_pair_history_, pair_erased);
        update_pair_constants(c, uniform);

        walls.clear();
        for (std::size_t i = 0; i < c.n; ++i) {
            const double cut = c.radius[i] + skin;
            for (std::size_t s = 0; s < segments.size(); ++s)
                if (geometry::distance2(segments[s], c.x[i], c.y[i]) < cut * cut)
                    walls.push(static_cast<index_t>(i), static_cast<index_t>(s),
                               geometry::wall_key(circle_keys[i], segments[s].wall_id));
        }
        auto wall_erased = [&](std::uint64_t key) {
            return !erased_ids.empty() && std::binary_search(erased_ids.begin(), erased_ids.end(),
                                                             body_of_key(geometry::wall_key_circle(key)));
        };
        walls.carry_over_from(old_wall_keys_, old_wall_history_, wall_erased);
        erased_ids.clear();

        ref_x.assign(c.x, c.x + c.n);
        ref_y.assign(c.y, c.y + c.n);
        needs_rebuild = false;
        ++rebuilds;
    }

    /// R_eff and m_eff of every listed pair (after a build or a load); none
    /// in a uniform scene (the kernel uses the scene's single values).
    void update_pair_constants(const CircleView& c, bool uniform) {
        if (uniform) {
            pairs.r_eff.clear();
            pairs.m_eff.clear();
            return;
        }
        pairs.r_eff.resize(pairs.size());
        pairs.m_eff.resize(pairs.size());
        for (std::size_t k = 0; k < pairs.size(); ++k) {
            const auto i = static_cast<std::size_t>(pairs.a[k]), j = static_cast<std::size_t>(pairs.b[k]);
            const double ra = c.radius[i], rb = c.radius[j];
            pairs.r_eff[k] = ra * rb / (ra + rb);
            pairs.m_eff[k] = c.mass[i] * c.mass[j] / (c.mass[i] + c.mass[j]);
        }
    }

    /// The history of the listed pair with key `key` (zeros when it is not listed).
    std::array<double, static_cast<std::size_t>(H)> history_of(std::uint64_t key) const {
        std::array<double, static_cast<std::size_t>(H)> h{};
        for (std::size_t k = 0; k < pairs.size(); ++k)
            if (pairs.key[k] == key)
                for (int q = 0; q < H; ++q)
                    h[static_cast<std::size_t>(q)] = pairs.history[static_cast<std::size_t>(q)][k];
        return h;
    }

private:
    // build()'s input from keep_live_histories (kept between builds: no allocation each time)
    std::vector<std::uint64_t> old_pair_keys_, old_wall_keys_;
    std::array<std::vector<double>, H> old_pair_history_, old_wall_history_;
};

}  // namespace grainflow
