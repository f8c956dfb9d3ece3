#pragma once
// Progress of a long run on stderr: one line updated in place (\r) when
// stderr is a terminal, at most 5 times a second; plain lines every 10 s
// otherwise (a log file, CI). Each line: phase, simulated time, % done,
// body-steps/s, the threads when the step fell back from them, discharged
// bodies, running Q, ETA.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

namespace app {

struct Status {
    std::string phase;        ///< "fill", "settle (fall)", "settle (relax)", "discharge"
    double time = 0;          ///< simulated time [sqrt(d/g)]
    double fraction = -1;     ///< done, in [0, 1]; < 0: unknown (settling)
    double rate = 0;          ///< body-steps per wall second
    std::size_t discharged = 0;
    double q = NAN;           ///< running Q (NaN: not yet)
    std::string detail;       ///< e.g. the kinetic energy while settling
    std::string threads;      ///< e.g. "1 of 2 threads" after a fallback; empty: as asked
};

class Progress {
public:
    using clock = std::chrono::steady_clock;
    Progress() : tty_(isatty(STDERR_FILENO) == 1), start_(clock::now()), last_(start_ - std::chrono::hours(1)) {}

    /// Shows `s` if enough wall time passed since the last line (or `force`).
    void update(const Status& s, bool force = false) {
        const auto now = clock::now();
        const double since = std::chrono::duration<double>(now - last_).count();
        if (!force && since < (tty_ ? 0.2 : 10.0)) return;
        last_ = now;
        if (s.phase != phase_) {  // a new phase: its own clock for the ETA
            phase_ = s.phase;
            phase_start_ = now;
            phase_fraction_ = s.fraction;
        }
        std::string line = s.phase + "  t = " + fmt("%.2f", s.time);
        if (s.fraction >= 0) line += "  " + fmt("%5.1f", 100 * s.fraction) + " %";
        if (!s.detail.empty()) line += "  " + s.detail;
        line += "  " + fmt("%.3g", s.rate) + " body-steps/s";
        if (!s.threads.empty()) line += "  " + s.threads;
        if (s.phase == "discharge") {
            line += "  discharged " + std::to_string(s.discharged);
            line += std::isnan(s.q) ? std::string("  Q -") : "  Q " + fmt("%.2f", s.q);
        }
        const double elapsed = std::chrono::duration<double>(now - phase_start_).count();
        const double done = s.fraction - phase_fraction_;
        if (s.fraction >= 0 && done > 0 && elapsed > 1)
            line += "  ETA " + duration(elapsed * (1 - s.fraction) / done);
        if (tty_) {
            if (line.size() < width_) line.append(width_ - line.size(), ' ');  // clear the rest of the last line
            width_ = line.size();
            std::fprintf(stderr, "\r%s", line.c_str());
        } else {
            std::fprintf(stderr, "%s\n", line.c_str());
        }
        std::fflush(stderr);
        open_ = tty_;
    }
    /// Ends the in-place line (before any other message).
    void end_line() {
        if (open_) std::fputc('\n', stderr);
        open_ = false;
        width_ = 0;
    }
    /// A message of its own on stderr.
    void note(const std::string& m) {
        end_line();
        std::fprintf(stderr, "%s\n", m.c_str());
        std::fflush(stderr);
    }

    static std::string fmt(const char* f, double v) {
        char b[64];
        std::snprintf(b, sizeof b, f, v);
        return b;
    }
    static std::string duration(double s) {
        const long t = std::lround(s);
        char b[32];
        if (t >= 3600)
            std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
        else
            std::snprintf(b, sizeof b, "%ld:%02ld", t / 60, t % 60);
        return b;
    }

private:
    bool tty_;
    clock::time_point start_, last_, phase_start_{};
    std::string phase_;
    double phase_fraction_ = 0;
    std::size_t width_ = 0;
    bool open_ = false;
};

}  // namespace app
