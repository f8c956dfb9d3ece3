#pragma once
// observe::Clog: a discharge that stopped. While the orifices are open, no body
// leaving for `time` time units is a clog (an arch spans the orifice): a flag
// in the observer's results, not an error, so that a sweep records it and
// goes on. run_until_clogged() runs a simulation until then or a time limit,
// so that a clogging scene does not run to its full length for nothing.
//
// The check runs every `every` steps (the observer's sample hook), so a clog
// is flagged between `time` and `time + every dt` after the last discharge.
// A discharge after a clog (an arch that broke) clears the flag; clogs()
// counts the episodes.
#include <algorithm>
#include <cstdint>

#include "../error.hpp"
#include "observer.hpp"

namespace grainflow::observe {

struct ClogDef {
    double time = 10.0;         ///< no discharge for this long, orifices open: a clog [sqrt(d/g)]
    std::int64_t every = 1000;  ///< steps between checks

    void validate() const {
        require_positive("clog time", time);
        require(every > 0, "clog check every must be > 0 steps, got ", every);
    }
};

class Clog {
public:
    explicit Clog(ClogDef def = {}) : def_(def) { def_.validate(); }

    void on_discharge(const DischargeEvent& e) {
        last_ = std::max(last_, e.time);
        ++discharged_;
        clogged_ = false;
    }
    std::int64_t sample_every() const { return def_.every; }
    /// The orifices' time starts at their opening (Simulation::open_orifices):
    /// before it, or with the orifices closed, nothing is checked.
    template <class Sim>
    void sample(const Sim& sim) {
        if constexpr (requires { sim.boundary().is_open(); }) {
            if (!sim.boundary().is_open()) return;
        }
        const double t = sim.time();
        if (!clogged_ && t - last_ >= def_.time) {
            clogged_ = true;
            ++clogs_;
            clog_start_ = last_;
            detected_ = t;
        }
    }

    const ClogDef& def() const { return def_; }
    /// No discharge for def().time while open, and none since.
    bool clogged() const { return clogged_; }
    /// Clog episodes so far (a clog that broke up, then another, counts two).
    std::int64_t clogs() const { return clogs_; }
    /// Time of the last discharge before the latest clog (the opening, 0, if none) [sqrt(d/g)].
    double clog_start() const { return clog_start_; }
    /// Time the latest clog was flagged.
    double detected_at() const { return detected_; }
    /// Bodies discharged (events seen).
    std::int64_t discharged() const { return discharged_; }
    /// Time of the last discharge (0: none since the opening).
    double last_discharge() const { return last_; }

private:
    ClogDef def_;
    double last_ = 0, clog_start_ = 0, detected_ = 0;
    std::int64_t discharged_ = 0, clogs_ = 0;
    bool clogged_ = false;
};

/// Runs `sim` (with a Clog observer) until the observer flags a clog or
/// `max_time` passes, in steps of the observer's check interval; returns
/// whether it clogged.
template <class Sim>
bool run_until_clogged(Sim& sim, double max_time) {
    require_positive("run_until_clogged max_time", max_time);
    Clog& c = sim.template observer<Clog>();
    const double end = sim.time() + max_time;
    while (!c.clogged() && sim.time() < end) sim.run(c.sample_every());
    return c.clogged();
}

}  // namespace grainflow::observe
