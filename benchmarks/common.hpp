// common.hpp: what the benchmark programs share: wall-clock seconds, the
// shortest decimal form of a number for file names, the command-line reader
// (known keys with defaults; a malformed number is an error), and the name rule of the
// settled lattice beds that bench_observers, bench_skip and sampling_interval
// find in one cache (build/bench-cache; bench_step's rule for every silo is
// the general one this follows for the closed side-wall silo).
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/error.hpp>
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

/// `--key value` pairs against a table of the known keys with their defaults,
/// plus value-less flags (the pattern of examples/discharge.hpp's Args):
///
///     const Options d;  // the program's defaults, one place
///     bench::Args a(argc, argv, {{"frames", std::to_string(d.frames)}, {"out", d.out}}, {"quick"}, usage);
///     o.frames = static_cast<int>(a.count("frames", 1e6));
///
/// An unknown key, a key without its value, and a value that is not all
/// number ("12x", "", "nan", "inf"; a fraction or a number out of range where
/// a whole number is read) are errors naming the option and the text; `-h` or
/// `--help` prints the usage and the table with the defaults and exits.
class Args {
public:
    Args(int argc, char** argv, std::map<std::string, std::string> defaults, std::set<std::string> flags,
         const char* usage)
        : values_(std::move(defaults)), flags_(std::move(flags)) {
        for (int i = 1; i < argc; ++i) {
            std::string key = argv[i];
            if (key == "-h" || key == "--help") {
                std::printf("%s\noptions (defaults):\n", usage);
                for (const auto& [k, v] : values_) std::printf("  --%s %s\n", k.c_str(), v.c_str());
                for (const auto& f : flags_) std::printf("  --%s (flag)\n", f.c_str());
                std::exit(0);
            }
            grainflow::require(key.rfind("--", 0) == 0, "argument '", key,
                               "' is not an option (--key value); try --help");
            key = key.substr(2);
            if (flags_.count(key) == 1) {
                set_.insert(key);
                continue;
            }
            grainflow::require(values_.count(key) == 1, "unknown option --", key, "; try --help");
            grainflow::require(i + 1 < argc, "option --", key, " needs a value; try --help");
            const std::string value = argv[++i];
            grainflow::require(value.rfind("--", 0) != 0, "option --", key, " needs a value, got the option '", value,
                               "'; try --help");
            values_[key] = value;
            given_.insert(key);
        }
    }
    static double parse_number(const std::string& k, const std::string& v) {
        std::size_t used = 0;
        double x = 0;
        try {
            x = std::stod(v, &used);
        } catch (const std::exception&) {
            used = 0;
        }
        grainflow::require(used == v.size() && !v.empty() && std::isfinite(x), "option --", k,
                           " must be a finite number, got '", v, "'");
        return x;
    }
    double num(const std::string& k) const { return parse_number(k, values_.at(k)); }
    double positive(const std::string& k) const {
        const double x = num(k);
        grainflow::require(x > 0, "option --", k, " must be > 0, got ", values_.at(k));
        return x;
    }
    /// A whole number in [1, max].
    std::size_t count(const std::string& k, double max) const {
        const double x = num(k);
        grainflow::require(x >= 1 && x <= max && x == std::floor(x), "option --", k,
                           " must be a whole number in [1, ", max, "], got ", values_.at(k));
        return static_cast<std::size_t>(x);
    }
    /// A whole number in [0, max].
    std::uint64_t whole(const std::string& k, double max) const {
        const double x = num(k);
        grainflow::require(x >= 0 && x <= max && x == std::floor(x), "option --", k,
                           " must be a whole number in [0, ", max, "], got ", values_.at(k));
        return static_cast<std::uint64_t>(x);
    }
    /// A comma-separated list of positive numbers.
    std::vector<double> list(const std::string& k) const {
        std::vector<double> out;
        std::stringstream ss(values_.at(k));
        std::string item;
        while (std::getline(ss, item, ',')) {
            const double x = parse_number(k, item);
            grainflow::require(x > 0, "option --", k, ": every value must be > 0, got ", item, " in '",
                               values_.at(k), "'");
            out.push_back(x);
        }
        grainflow::require(!out.empty(), "option --", k, " needs at least one value, got '", values_.at(k), "'");
        return out;
    }
    const std::string& str(const std::string& k) const { return values_.at(k); }
    bool flag(const std::string& k) const { return set_.count(k) == 1; }
    bool given(const std::string& k) const { return given_.count(k) == 1; }
    void set_default(const std::string& k, const std::string& v) {
        if (!given(k)) values_[k] = v;
    }

private:
    std::map<std::string, std::string> values_;
    std::set<std::string> flags_, set_, given_;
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
