// common.hpp: what the benchmark programs share: wall-clock seconds, the
// shortest decimal form of a number for file names, the command-line reader
// (grainflow_cli::Args: known keys with defaults; a malformed number is an error), and the name rule of the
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

#include <grainflow_cli/args.hpp>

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

/// The command-line reader (cli/grainflow_cli/args.hpp, CLI11): `--key
/// value` pairs against a table of the known keys with their defaults, plus
/// value-less flags:
///
///     const Options d;  // the program's defaults, one place
///     bench::Args a(argc, argv, {{"frames", std::to_string(d.frames)}, {"out", d.out}}, {"quick"}, usage);
///     o.frames = static_cast<int>(a.count("frames", 1e6));
using Args = grainflow_cli::Args;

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
