// common.hpp: what the benchmark programs share: wall-clock seconds, the
// shortest decimal form of a number for file names, a command-line reader
// that refuses a malformed number, and the name rule of the
// settled lattice beds that bench_observers, bench_skip and sampling_interval
// find in one cache (build/bench-cache; bench_step's rule for every silo is
// the general one this follows for the closed side-wall silo).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/fill.hpp>

namespace bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// v as `ostream <<` writes it (6 significant digits): the form the cache names use.
inline std::string num(double v) {
    std::ostringstream os;
    os << v;
    return os.str();
}

/// A program's options as flags with values, read in order:
///
///     for (bench::Args args(argc, argv); args.next();) {
///         if (args.is("--frames")) o.frames = args.integer<int>();
///         else if (args.is("--out")) o.out = args.text();
///         else if (args.help()) { usage(); return 0; }
///         else args.unknown();
///     }
///
/// A value must be all number ("12x", "", "nan", "inf" and an integer out of
/// the option's type are errors naming the option and the text), as the
/// scene reader insists; `std::stod` alone would take "12x" as 12.
class Args {
public:
    Args(int argc, char** argv) : argc_(argc), argv_(argv) {}

    /// Moves to the next flag; false after the last.
    bool next() {
        if (++k_ >= argc_) return false;
        flag_ = argv_[k_];
        return true;
    }
    bool is(const char* flag) const { return flag_ == flag; }
    bool help() const { return flag_ == "-h" || flag_ == "--help"; }
    const std::string& flag() const { return flag_; }

    /// The flag's value, the next word.
    std::string text() {
        if (k_ + 1 >= argc_) throw std::invalid_argument("option " + flag_ + " needs a value");
        return argv_[++k_];
    }
    double number() {
        const std::string t = text();
        char* end = nullptr;
        const double v = t.empty() ? 0.0 : std::strtod(t.c_str(), &end);
        if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v))
            throw std::invalid_argument("option " + flag_ + ": '" + t + "' is not a finite number");
        return v;
    }
    template <class T = long long>
    T integer() {
        static_assert(std::is_integral_v<T>);
        const std::string t = text();
        char* end = nullptr;
        errno = 0;
        const long long v = t.empty() ? 0 : std::strtoll(t.c_str(), &end, 10);
        const bool fits = errno == 0 && v >= static_cast<long long>(std::numeric_limits<T>::min()) &&
                          (v < 0 || static_cast<unsigned long long>(v) <=
                                        static_cast<unsigned long long>(std::numeric_limits<T>::max()));
        if (t.empty() || end != t.c_str() + t.size() || !fits)
            throw std::invalid_argument("option " + flag_ + ": '" + t + "' is not an integer in range");
        return static_cast<T>(v);
    }
    [[noreturn]] void unknown() const { throw std::invalid_argument("unknown option '" + flag_ + "' (--help lists them)"); }

private:
    int argc_;
    char** argv_;
    int k_ = 0;
    std::string flag_;
};

/// The settled lattice bed of N bodies in the study's side-wall silo, closed
/// (`LateralOrifice::Def`'s half width), filled up to `fill_height` with the
/// gap `gap` and settled at `dt` to KE/body `threshold`: its cache name
/// (without `.ckpt`) and the wall height it was made with (10 above the fill,
/// at least the silo's default).
struct LateralBed {
    std::string tag;
    double half_width = 0, fill_height = 0, wall_height = 0;
};

template <class Shape>
LateralBed lateral_lattice_bed(std::size_t n, double x_db, std::uint64_t seed, double gap, double dt,
                               double threshold) {
    using Lateral = grainflow::boundary::LateralOrifice;
    LateralBed b;
    b.half_width = Lateral::Def{}.half_width;
    b.fill_height = grainflow::fill::lattice_height(Shape{}, 2 * b.half_width, n, x_db, gap);
    b.wall_height = std::max(Lateral::Def{}.wall_height, std::ceil(b.fill_height) + 10.0);
    b.tag = "lateral_hw" + num(b.half_width) + "_wh" + num(b.wall_height) + "_" + std::string(Shape::name) + "_N" +
            std::to_string(n) + "_x" + num(x_db) + "_seed" + std::to_string(seed) + "_gap" + num(gap) + "_dt" +
            num(dt) + "_ke" + num(threshold);
    return b;
}

}  // namespace bench
