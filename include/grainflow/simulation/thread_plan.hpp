#pragma once
// ThreadPlan: how the step splits its work between threads (docs/architecture.md,
// "Threads"). The step runs its phases on R ranges, one a thread; a range is a
// contiguous stretch of the bodies, of their circles, of the pair list and of
// the wall list. The plan holds the cuts, the ranges' shares (moved towards
// the threads' measured speeds: the load balance), the pair scatter's split
// by circle ownership (neighbor::ScatterPlan) and the sides it defers to after
// the ranges, what each range's thread found and measured in a step (one
// cache line each), and the fallback to one thread where the threads run
// slower than one would (ThreadFallback, parallel.hpp). The phases loop over
// their ranges with for_each_range or timed_ranges, the only place a thread
// number appears. No cut changes the bits.
#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "../detail/circle_rows.hpp"
#include "../error.hpp"
#include "../neighbor/verlet_list.hpp"
#include "../parallel.hpp"
#include "../state.hpp"

namespace grainflow {

/// What a range's thread found and measured in a step (one cache line each).
struct alignas(64) RangeTally {
    double time = 0, work = 0;  ///< force phase since the last cut: seconds, pairs + wall contacts
    int ran_on = 0;                         ///< the team thread that ran the range in the last step
    bool moved = false;                     ///< a circle moved beyond half the skin (or is NaN)
    bool large = false;                     ///< a drift angle above 0.1 (the axes from theta)
    long exits = 0;                         ///< bodies that left the silo
};

class ThreadPlan {
public:
    /// The load balance re-cuts only once every range has done at least this
    /// many pairs and wall contacts, per pair of the list and range, since the
    /// last cut (1 + pairs / R per unit): a few steps' work, so that one
    /// step's timer noise does not move the cuts.
    static constexpr double min_timed_work_per_unit = 20.0;
    int ranges() const { return split_.ranges; }

    /// Range r's bodies, circles, pairs and wall contacts, [lo, hi) of n (the
    /// whole of it on one range).
    std::pair<std::size_t, std::size_t> bodies(int r, std::size_t n) const { return part(split_.body, n, r); }
    std::pair<std::size_t, std::size_t> circles(int r, std::size_t n) const { return part(split_.circle, n, r); }
    std::pair<std::size_t, std::size_t> pairs(int r, std::size_t n) const { return part(split_.pair, n, r); }
    std::pair<std::size_t, std::size_t> walls(int r, std::size_t n) const { return part(split_.wall, n, r); }

    RangeTally& tally(int r) { return tallies_[static_cast<std::size_t>(r)]; }
    bool any_moved() const {
        bool moved = false;
        for (const RangeTally& t : tallies_) moved = moved || t.moved;
        return moved;
    }
    bool any_large() const {
        bool large = false;
        for (const RangeTally& t : tallies_) large = large || t.large;
        return large;
    }
    long exits() const {
        long left = 0;
        for (const RangeTally& t : tallies_) left += t.exits;
        return left;
    }

    /// f(r) for each range r of the team's thread (all of them on one thread).
    template <class F>
    void for_each_range(const detail::Team& team, F&& f) const {
        for (int r = team.t; r < split_.ranges; r += team.nt) f(r);
    }

    /// The force phase's range loop: f(r) for each range of the team's thread,
    /// returning the range's work (pairs + wall contacts); on R > 1 ranges each
    /// range's time and work are added to its tally (the load balance's).
    template <class F>
    void timed_ranges(const detail::Team& team, F&& f) {
        const int R = split_.ranges;
        double tc = R > 1 ? detail::seconds_now() : 0.0;
        for (int r = team.t; r < R; r += team.nt) {
            if (detail::force_phase_hook != nullptr) detail::force_phase_hook(team.t);
            const double w = f(r);
            if (R > 1) {
                RangeTally& tl = tallies_[static_cast<std::size_t>(r)];
                const double t1 = detail::seconds_now();
                tl.time += t1 - tc;
                tl.work += w;
                tc = t1;
            }
        }
    }

    /// A new split for T ranges, equal shares (when T changes or after a load).
    void reset(int T, const Bodies& bodies, std::size_t circle_count) {
        split_.ranges = T;
        split_.weight.assign(static_cast<std::size_t>(T), 1.0);
        tallies_.assign(static_cast<std::size_t>(T), RangeTally{});
        cut_bodies(bodies, circle_count);
        scatter_.ranges = 0;  // the pair and wall cuts follow in the step's serial section
    }
    /// No split: the next step makes one from equal shares (after a load).
    void clear() { split_.ranges = 0; }
    /// The scatter's split is of a list: made again for a new one at the next forces.
    void invalidate_scatter() { scatter_.ranges = 0; }
    /// Whether the scatter's split is not of the current pair list (R > 1).
    bool scatter_stale(std::size_t pair_count) const {
        const int R = split_.ranges;
        return R > 1 && (scatter_.ranges != R || scatter_.pairs != pair_count);
    }

    /// The cuts of the pair list (with its ScatterPlan), the wall list, the
    /// bodies and the circles, by the ranges' shares. The shares follow the
    /// speeds the ranges' threads showed in the force phase since the last
    /// cut: a range's share is moved halfway to its speed's share, within
    /// [1/2, 3/2] of an equal share. The cores of a machine need not be
    /// equally fast (the project's VM's two vCPUs are not: docs/performance.md,
    /// "The machine"); the cuts do not change the bits.
    template <int H>
    void make_split(const Bodies& bodies, std::size_t circle_count, const neighbor::ContactList<H>& pair_list,
                    const neighbor::ContactList<H>& wall_list) {
        const int R = split_.ranges;
        const auto Rs = static_cast<std::size_t>(R);
        bool timed = true;
        for (const RangeTally& t : tallies_)
            timed = timed && t.time > 0 &&
                    t.work >= min_timed_work_per_unit * (1 + static_cast<double>(pair_list.size()) / R);
        if (timed && detail::balance_threads)
            detail::move_weights(split_.weight, [&](std::size_t r) { return tallies_[r].work / tallies_[r].time; });
        if (!detail::balance_threads) split_.weight.assign(Rs, 1.0);
        if (timed)  // else the timings go on accumulating (rebuilds every few steps: reinsertion)
            for (RangeTally& t : tallies_) t.time = t.work = 0;
        cut_bodies(bodies, circle_count);
        // the wall list by the ranges' circles (the list is in circle order, as
        // the rebuild builds it and a checkpoint's is checked to be): range r's
        // thread evaluates the wall contacts of the circles of its bodies
        // (phase C) and adds them to those circles (phase D). Cut by equal
        // shares, a thread read the other's circles near the walls, and the
        // other then waited for those cache lines in its own phases (the kick and drift
        // of range 0 ran slower than range 1's: CHANGELOG.md, "Force rows").
        split_.wall.resize(Rs + 1);
        for (std::size_t r = 0; r <= Rs; ++r)
            split_.wall[r] = static_cast<std::size_t>(
                std::lower_bound(wall_list.a.begin(), wall_list.a.end(), static_cast<index_t>(split_.circle[r])) -
                wall_list.a.begin());
        std::vector<std::size_t>& pair_cuts = split_.pair;
        detail::weighted_cuts(pair_list.size(), split_.weight, pair_cuts);
        scatter_.build(pair_cuts, circle_count, pair_list.a.data(), pair_list.b.data());
        deferred_.resize(Rs);
        for (auto& d : deferred_) d.reserve(2 * scatter_.special_k.size());  // no allocation in the force phase
    }

    /// Range r's special pairs for the fused scatter, its deferred sides
    /// collected afresh (none on one range).
    detail::SpecialPairs specials(int r) {
        detail::SpecialPairs specials{};
        if (split_.ranges > 1) {
            specials = scatter_.specials(r);
            auto& d = deferred_[static_cast<std::size_t>(r)];
            d.clear();
            specials.out = &d;
        }
        return specials;
    }
    /// The deferred sides of the split scatter onto the force rows F: the rows
    /// the ranges' fused scatters kept, range after range: list order.
    void scatter_deferred(double* F) const {
        for (const auto& d : deferred_) detail::add_deferred(d, F);
    }

    /// The shares of the ranges (summing to 1).
    std::vector<double> shares() const {
        std::vector<double> w = split_.weight;
        double sum = 0;
        for (const double x : split_.weight) sum += x;
        for (double& x : w) x /= sum;
        return w;
    }

    /// The next step runs on one thread: a fallback in force, or a probe of one thread's speed.
    bool capped() const { return fallback_.enabled && (watch_.mode == Mode::probe || watch_.mode == Mode::fallen); }
    const ThreadFallback& fallback() const { return fallback_; }
    /// A new fallback setting, checked: lifts a fallback in force, starts the watch afresh.
    void set_fallback(const ThreadFallback& f) {
        require_positive("thread fallback period_seconds", f.period_seconds);
        require(f.periods >= 1, "thread fallback periods must be >= 1, got ", f.periods);
        require_positive("thread fallback ratio", f.ratio);
        require_non_negative("thread fallback retry_seconds", f.retry_seconds);
        require_positive("thread fallback probe_seconds", f.probe_seconds);
        fallback_ = f;
        watch_ = ThreadWatch{};
    }
    const ThreadUse& use() const { return use_; }

    /// After a step on T threads (`asked` without the fallback) of `bodies`
    /// bodies, the step count and time after it: what ran it, and the
    /// fallback's watch (ThreadFallback). The watch measures the whole step's
    /// speed, body-steps per wall second, over periods of at least
    /// fallback.period_seconds, and compares the team's with one thread's,
    /// measured in a probe period on one thread (the first period, and again
    /// after probe_seconds). `periods` team periods in a row slower than one
    /// thread by more than `ratio` make the step fall back; on one thread it
    /// keeps measuring one thread's speed, and after retry_seconds (doubled at
    /// each fallback after the first) tries the team for one period, kept if
    /// it is no slower. The first step of a period is not timed (a new thread
    /// count re-cuts the ranges in it). Per step: a clock read.
    void watch(int asked, int T, std::int64_t step, double time, std::size_t bodies) {
        use_.requested = asked;
        std::uint64_t ran = 0;
        for (const RangeTally& t : tallies_) ran |= std::uint64_t{1} << (t.ran_on & 63);
        const bool probing = fallback_.enabled && watch_.mode == Mode::probe;
        if (!probing) use_.used = std::popcount(ran);  // (a probe's one thread is not the run's)
        if (std::popcount(ran) > 1) ++use_.threaded_steps;
        if (probing) ++use_.probe_steps;
        if (!fallback_.enabled || asked <= 1) return;
        const double now = detail::watch_clock != nullptr ? detail::watch_clock() : detail::seconds_now();
        if (watch_.start < 0) {  // the period's first step: its end starts the clock
            watch_.start = now;
            watch_.body_steps = 0;
            return;
        }
        watch_.body_steps += static_cast<double>(bodies);
        if (now - watch_.start < fallback_.period_seconds) return;
        const double rate = watch_.body_steps / (now - watch_.start);  // body-steps per second over the period
        watch_.start = now;  // the next period, on the same threads, starts now
        watch_.body_steps = 0;
        const auto switch_to = [&](Mode m) {
            watch_.mode = m;
            watch_.start = -1;  // a new thread count: its first step is not timed
        };
        const auto fall_back = [&](double ratio) {
            watch_.fell_at = now;
            watch_.retry_wait = fallback_.retry_seconds <= 0 ? 0.0
                                : watch_.retry_wait > 0      ? 2 * watch_.retry_wait
                                                             : fallback_.retry_seconds;
            use_.events.push_back({step, time, T, 1, ratio, watch_.retry_wait, now});
            watch_.streak.reset();
            switch_to(Mode::fallen);
        };
        switch (watch_.mode) {
            case Mode::team:
                if (watch_.one_rate > 0) {  // team against one thread: times per body-step
                    const bool slow = watch_.streak.end_period(1 / rate, 1 / watch_.one_rate, fallback_);
                    use_.ratio = watch_.streak.ratio();
                    if (slow) return fall_back(use_.ratio);
                }
                if (!(watch_.one_rate > 0) || now - watch_.one_at >= fallback_.probe_seconds) switch_to(Mode::probe);
                return;
            case Mode::probe:
                watch_.one_rate = rate;
                watch_.one_at = now;
                return switch_to(Mode::team);
            case Mode::fallen:
                watch_.one_rate = rate;
                watch_.one_at = now;
                if (watch_.retry_wait > 0 && now - watch_.fell_at >= watch_.retry_wait) {
                    use_.events.push_back({step, time, 1, asked, 0.0, 0.0, now});
                    switch_to(Mode::trial);
                }
                return;
            case Mode::trial:  // one period decides: the team's time per body-step over one thread's
                use_.ratio = watch_.one_rate / rate;
                if (use_.ratio > fallback_.ratio) return fall_back(use_.ratio);
                watch_.mode = Mode::team;  // the same threads: the period just started goes on
                return;
        }
    }

private:
    /// Range r of R of [0, n) by the cuts `cut` (the whole of it when R = 1).
    std::pair<std::size_t, std::size_t> part(const std::vector<std::size_t>& cut, std::size_t n, int r) const {
        if (split_.ranges == 1) return {0, n};
        return {cut[static_cast<std::size_t>(r)], cut[static_cast<std::size_t>(r) + 1]};
    }

    /// The body cuts by the ranges' shares, and the circle cuts at their
    /// bodies' first circles: a range's thread places, kicks and reduces the
    /// same circles and bodies in every phase.
    void cut_bodies(const Bodies& bodies, std::size_t circle_count) {
        detail::weighted_cuts(bodies.size(), split_.weight, split_.body);
        split_.circle.resize(split_.body.size());
        for (std::size_t r = 0; r < split_.body.size(); ++r) {
            const std::size_t b = split_.body[r];
            // (one circle a body: first_circle[b] = b, and circle_count = the body count)
            split_.circle[r] = b < bodies.size() ? static_cast<std::size_t>(bodies.first_circle[b]) : circle_count;
        }
    }

    /// The ranges, their shares and the cuts of the body, circle, pair and
    /// wall arrays (make_split; the pair cuts are also the scatter's).
    struct Split {
        int ranges = 0;
        std::vector<double> weight;
        std::vector<std::size_t> body, circle, pair;
        std::vector<std::size_t> wall;  ///< cuts of the wall list at the ranges' first circles
    } split_;
    std::vector<RangeTally> tallies_;
    neighbor::ScatterPlan scatter_;  ///< the thread split of the pair scatter (made again after a rebuild or load)
    /// Each range's deferred scatter sides of the step in progress (specials).
    std::vector<std::vector<neighbor::ScatterPlan::DeferredSide>> deferred_;
    ThreadFallback fallback_;  ///< not in checkpoints: a property of the machine
    /// The fallback's watch (watch()): on the team (team), measuring one
    /// thread (probe), fallen back to one thread (fallen), trying the team
    /// again (trial).
    enum class Mode { team, probe, fallen, trial };
    /// The watch's state: its mode, the period's start (-1: at the end of the
    /// next step) and body-steps, one thread's last measured speed and when,
    /// the streak of slow team periods, and a fallback's time and retry wait.
    struct ThreadWatch {
        Mode mode = Mode::probe;  ///< the first period measures one thread
        double start = -1, body_steps = 0;
        double one_rate = 0, one_at = 0;  ///< body-steps/s on one thread (0: not measured yet)
        detail::SlowStreak streak;
        double fell_at = 0, retry_wait = 0;
    } watch_;
    ThreadUse use_;
};

}  // namespace grainflow
