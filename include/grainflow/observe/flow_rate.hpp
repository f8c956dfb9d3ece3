#pragma once
// observe::FlowRate: the mass flow rate Q from the discharge events
// (docs/physics.md, "Mass flow rate").
//
// Q is the least-squares slope of the cumulative discharged mass M(t) against
// time, M sampled on a regular grid of `samples` points over the fit window
// [t_begin, t_end]. The window skips the initial transient: by default it
// starts at t_skip = max(min_skip, skip_fraction * t_end) (2 time units or 20%
// of the run, whichever is longer; a user may give t_begin instead).
// Errors: the slope's ordinary standard error (which treats the residuals of
// a cumulative curve as independent and so understates the error), and a block
// error: the window cut into B blocks, the slope fitted in each, error =
// std(block slopes) / sqrt(B). The block error is the one to quote.
// Results come in total, per orifice and per body kind.
//
// Steady state (docs/physics.md, "Mass flow rate"): the two halves of the window are fitted
// apart, each with its own block error (B blocks per half), and the fit is
// flagged as drifting when the half slopes differ by more than `drift_sigmas`
// (default 2) times their combined error sqrt(e1^2 + e2^2). At 1 sigma a steady
// discharge would be flagged about one time in three; at 2, one time in twenty.
// Beside the halves, a trend test over the B blocks: the block slopes fitted
// by a straight line against the blocks' mid-times; the line's slope over its
// standard error (from the block slopes' scatter about the line) is a Student
// t with B - 2 degrees of freedom, flagged beyond its two-sided 5 % point. It
// sees a steady rise that the halves, each averaging over half the rise, can
// miss (tests/observe/flow_drift.cpp).
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

#include "../error.hpp"
#include "observer.hpp"

namespace grainflow::observe {

struct FlowFit {
    double rate = 0;            ///< Q [rho d^2 / sqrt(d/g)], mass per time
    double standard_error = 0;  ///< of the least-squares slope
    double block_error = 0;     ///< std of B block slopes / sqrt(B)
    double t_begin = 0, t_end = 0;
    std::size_t events = 0;  ///< discharges inside the window
    // steady state: the slopes of the two halves of the window, each with its block error
    double first_half_rate = 0, first_half_error = 0;
    double second_half_rate = 0, second_half_error = 0;
    double drift_sigmas = 2;  ///< the threshold the flag was set with
    bool drift = false;       ///< |second - first| > drift_sigmas * sqrt(e1^2 + e2^2)
    // the trend over the blocks: block slopes against the blocks' mid-times
    double trend_slope = 0;       ///< [Q per time unit]
    double trend_error = 0;       ///< its standard error from the scatter about the line
    double trend_t = 0;           ///< trend_slope / trend_error (+-infinity when the blocks lie on a sloped line)
    double trend_t_critical = 0;  ///< the two-sided 5 % point of Student's t with B - 2 degrees of freedom
    bool trend = false;           ///< |trend_t| > trend_t_critical
    /// (second - first) / combined error: how many sigmas the halves differ by.
    double drift_significance() const {
        const double e = std::hypot(first_half_error, second_half_error);
        return e > 0 ? (second_half_rate - first_half_rate) / e : 0.0;
    }
};

/// Caps of a flow-rate fit, so that a mistyped value fails at once instead of
/// allocating: blocks (each at least 8 samples) and samples of M(t) (two arrays
/// of doubles of that length: 160 MB at the cap).
inline constexpr int max_flow_blocks = 100000;
inline constexpr int max_flow_samples = 10000000;

struct FlowRateDef {
    double t_begin = -1;         ///< fit window start; < 0: the transient rule
    double t_end = -1;           ///< fit window end; < 0: the last time observed
    double min_skip = 2.0;       ///< transient rule: skip at least this long [sqrt(d/g)]
    double skip_fraction = 0.2;  ///< ... or this fraction of the run, whichever is longer
    int blocks = 5;              ///< B
    int samples = 400;           ///< points of M(t) in the window
    double drift_sigmas = 2;     ///< halves differing by more than this many combined errors: a drift
};

namespace detail {
struct Line {
    double slope = 0, intercept = 0, standard_error = 0;
};
inline Line fit_line(const std::vector<double>& t, const std::vector<double>& m, std::size_t lo, std::size_t hi) {
    const double n = static_cast<double>(hi - lo);
    double st = 0, sm = 0;
    for (std::size_t k = lo; k < hi; ++k) {
        st += t[k];
        sm += m[k];
    }
    const double tb = st / n, mb = sm / n;
    double stt = 0, stm = 0;
    for (std::size_t k = lo; k < hi; ++k) {
        stt += (t[k] - tb) * (t[k] - tb);
        stm += (t[k] - tb) * (m[k] - mb);
    }
    Line l;
    l.slope = stt > 0 ? stm / stt : 0.0;
    l.intercept = mb - l.slope * tb;
    double ss = 0;
    for (std::size_t k = lo; k < hi; ++k) {
        const double r = m[k] - (l.intercept + l.slope * t[k]);
        ss += r * r;
    }
    l.standard_error = (n > 2 && stt > 0) ? std::sqrt(ss / (n - 2) / stt) : 0.0;
    return l;
}
}  // namespace detail

namespace detail {
/// The two-sided 5 % point of Student's t with `dof` degrees of freedom: a
/// table to 30, then the Cornish-Fisher expansion about the normal's 1.96
/// (accurate to 1e-3 there); infinity for dof < 1.
inline double student_t_5pc(int dof) {
    static constexpr double table[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                                       2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                                       2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
    if (dof < 1) return std::numeric_limits<double>::infinity();
    if (dof <= 30) return table[dof - 1];
    const double z = 1.959964, v = dof;
    return z + (z * z * z + z) / (4 * v) + (5 * std::pow(z, 5) + 16 * z * z * z + 3 * z) / (96 * v * v);
}

/// One window: the slope over [t_begin, t_end] of the cumulative mass of the
/// sorted events, its standard error and its block error.
inline FlowFit fit_window(const std::vector<std::pair<double, double>>& events, double t_begin, double t_end,
                          int blocks, int samples) {
    FlowFit f;
    f.t_begin = t_begin;
    f.t_end = t_end;
    std::vector<double> t(static_cast<std::size_t>(samples)), m(static_cast<std::size_t>(samples));
    std::size_t e = 0;
    double cumulative = 0;
    for (int k = 0; k < samples; ++k) {
        const double tk = t_begin + (t_end - t_begin) * k / (samples - 1);
        while (e < events.size() && events[e].first <= tk) {
            cumulative += events[e].second;
            if (events[e].first > t_begin) ++f.events;
            ++e;
        }
        t[static_cast<std::size_t>(k)] = tk;
        m[static_cast<std::size_t>(k)] = cumulative;
    }
    const detail::Line all = detail::fit_line(t, m, 0, t.size());
    f.rate = all.slope;
    f.standard_error = all.standard_error;
    std::vector<double> slopes;
    const std::size_t per = t.size() / static_cast<std::size_t>(blocks);
    for (int b = 0; b < blocks; ++b) {
        const std::size_t lo = static_cast<std::size_t>(b) * per;
        const std::size_t hi = (b == blocks - 1) ? t.size() : lo + per;
        slopes.push_back(detail::fit_line(t, m, lo, hi).slope);
    }
    double mean = 0;
    for (double s : slopes) mean += s;
    mean /= static_cast<double>(slopes.size());
    double var = 0;
    for (double s : slopes) var += (s - mean) * (s - mean);
    var /= static_cast<double>(slopes.size() - 1);
    f.block_error = std::sqrt(var / static_cast<double>(slopes.size()));
    // the trend: the block slopes against the blocks' mid-times
    std::vector<double> mid;
    for (int b = 0; b < blocks; ++b) {
        const std::size_t lo = static_cast<std::size_t>(b) * per;
        const std::size_t hi = (b == blocks - 1) ? t.size() : lo + per;
        mid.push_back(0.5 * (t[lo] + t[hi - 1]));
    }
    if (blocks >= 3) {
        const Line tr = fit_line(mid, slopes, 0, slopes.size());
        f.trend_slope = tr.slope;
        f.trend_error = tr.standard_error;
        // block slopes exactly on a line (a clockwork stream): any slope is a trend
        f.trend_t = tr.standard_error > 0 ? tr.slope / tr.standard_error
                    : tr.slope != 0     ? std::copysign(std::numeric_limits<double>::infinity(), tr.slope)
                                        : 0.0;
        f.trend_t_critical = student_t_5pc(blocks - 2);
        f.trend = std::fabs(f.trend_t) > f.trend_t_critical;
    }
    return f;
}
}  // namespace detail

/// Fits Q to events (time, mass) over [t_begin, t_end] (both given), and each
/// half of that window apart for the drift flag.
inline FlowFit fit_flow_rate(std::vector<std::pair<double, double>> events, double t_begin, double t_end,
                             int blocks = 5, int samples = 400, double drift_sigmas = 2) {
    require_finite("flow-rate window t_begin", t_begin);
    require_finite("flow-rate window t_end", t_end);
    require(t_end > t_begin, "flow-rate window [", t_begin, ", ", t_end, "] is empty");
    require(blocks >= 2, "flow-rate blocks must be >= 2, got ", blocks);
    require(samples >= 8 * blocks, "flow-rate samples (", samples, ") must be >= 8 x blocks (", 8 * blocks,
            "): each half of the window is fitted in blocks too");
    require(std::isfinite(drift_sigmas) && drift_sigmas > 0, "flow-rate drift_sigmas must be > 0, got ",
            drift_sigmas);
    for (std::size_t k = 0; k < events.size(); ++k) {
        require_finite(grainflow::detail::cat("flow-rate event ", k, " time"), events[k].first);
        require_finite(grainflow::detail::cat("flow-rate event ", k, " mass"), events[k].second);
    }
    require(blocks <= max_flow_blocks, "flow-rate blocks must be <= ", max_flow_blocks, ", got ", blocks);
    require(samples <= max_flow_samples, "flow-rate samples must be <= ", max_flow_samples,
            " (M(t) is held in two arrays of that size), got ", samples);
    std::sort(events.begin(), events.end());
    FlowFit f = detail::fit_window(events, t_begin, t_end, blocks, samples);
    const double t_mid = 0.5 * (t_begin + t_end);
    const FlowFit a = detail::fit_window(events, t_begin, t_mid, blocks, samples / 2);
    const FlowFit b = detail::fit_window(events, t_mid, t_end, blocks, samples / 2);
    f.first_half_rate = a.rate;
    f.first_half_error = a.block_error;
    f.second_half_rate = b.rate;
    f.second_half_error = b.block_error;
    f.drift_sigmas = drift_sigmas;
    f.drift = std::fabs(b.rate - a.rate) > drift_sigmas * std::hypot(a.block_error, b.block_error);
    return f;
}

/// Observer: records every discharge; fits Q on demand.
class FlowRate {
public:
    explicit FlowRate(FlowRateDef def = {}) : def_(def) {
        require(def.blocks >= 2, "FlowRate blocks must be >= 2, got ", def.blocks);
        require_finite("FlowRate t_begin (< 0: the transient rule)", def.t_begin);
        require_finite("FlowRate t_end (< 0: the last time observed)", def.t_end);
        require(def.t_begin < 0 || def.t_end < 0 || def.t_end > def.t_begin, "FlowRate window [", def.t_begin, ", ",
                def.t_end, "] is empty");
        require(def.blocks <= max_flow_blocks, "FlowRate blocks must be <= ", max_flow_blocks, ", got ", def.blocks);
        require(def.samples >= 8 * def.blocks && def.samples <= max_flow_samples,
                "FlowRate samples must be in [8 x blocks = ", 8 * def.blocks, ", ", max_flow_samples, "], got ",
                def.samples);
        require_non_negative("FlowRate min_skip", def.min_skip);
        require_in_range("FlowRate skip_fraction", def.skip_fraction, 0.0, 0.9);
        require(std::isfinite(def.drift_sigmas) && def.drift_sigmas > 0, "FlowRate drift_sigmas must be > 0, got ",
                def.drift_sigmas);
    }

    void on_discharge(const DischargeEvent& e) { events_.push_back(e); }
    const std::vector<DischargeEvent>& events() const { return events_; }
    void clear() { events_.clear(); }

    /// The fit window for a run that has reached time t_now.
    std::pair<double, double> window(double t_now) const {
        const double t1 = def_.t_end >= 0 ? def_.t_end : t_now;
        const double t0 = def_.t_begin >= 0 ? def_.t_begin : std::max(def_.min_skip, def_.skip_fraction * t1);
        return {t0, t1};
    }

    /// Q of the events selected by `keep` (default: all).
    template <class Keep>
    FlowFit fit(double t_now, Keep keep) const {
        const auto [t0, t1] = window(t_now);
        std::vector<std::pair<double, double>> ev;
        for (const DischargeEvent& e : events_)
            if (keep(e)) ev.emplace_back(e.time, e.mass);
        return fit_flow_rate(std::move(ev), t0, t1, def_.blocks, def_.samples, def_.drift_sigmas);
    }
    FlowFit total(double t_now) const {
        return fit(t_now, [](const DischargeEvent&) { return true; });
    }
    FlowFit orifice(double t_now, int k) const {
        return fit(t_now, [k](const DischargeEvent& e) { return e.orifice == k; });
    }
    FlowFit kind(double t_now, std::int8_t kind) const {
        return fit(t_now, [kind](const DischargeEvent& e) { return e.kind == kind; });
    }

private:
    FlowRateDef def_;
    std::vector<DischargeEvent> events_;
};

}  // namespace grainflow::observe
