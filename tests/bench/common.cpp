// The benchmarks' shared helpers (benchmarks/common.hpp): the command-line
// reader takes well-formed values and refuses the rest with the option's name
// and the text, and the lattice beds' cache name is the one the benchmarks
// wrote before the rule was shared (the files in build/bench-cache, made by
// bench_step and bench_observers, carry these names).
#define BOOST_TEST_MODULE bench_common
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <grainflow/shape/shape.hpp>

#include <boost/test/unit_test.hpp>

#include "common.hpp"

namespace {

/// Runs the reader over words as a program would, collecting what it read.
struct Read {
    int frames = 0;
    std::int64_t steps = 0;
    std::size_t n = 0;
    double time = 0;
    std::string out;
    bool help = false;
};

Read read(std::vector<std::string> words) {
    words.insert(words.begin(), "prog");
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(w.data());
    Read r;
    for (bench::Args args(static_cast<int>(argv.size()), argv.data()); args.next();) {
        if (args.is("--frames")) r.frames = args.integer<int>();
        else if (args.is("--steps")) r.steps = args.integer<std::int64_t>();
        else if (args.is("--n")) r.n = args.integer<std::size_t>();
        else if (args.is("--time")) r.time = args.number();
        else if (args.is("--out")) r.out = args.text();
        else if (args.help()) r.help = true;
        else args.unknown();
    }
    return r;
}

/// The message of the error that reading words throws ("" if none).
std::string error_of(const std::vector<std::string>& words) {
    try {
        read(words);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

}  // namespace

BOOST_AUTO_TEST_CASE(args_read_well_formed_values) {
    const Read r = read({"--frames", "21", "--steps", "-4", "--n", "15000", "--time", "2.5e-1", "--out", "x/y", "-h"});
    BOOST_TEST(r.frames == 21);
    BOOST_TEST(r.steps == -4);  // the program, not the reader, checks the sign
    BOOST_TEST(r.n == 15000u);
    BOOST_TEST(r.time == 0.25);  // exact: 2.5e-1 and 0.25 are the same double
    BOOST_TEST(r.out == "x/y");
    BOOST_TEST(r.help);
}

BOOST_AUTO_TEST_CASE(args_refuse_malformed_values_by_name) {
    BOOST_TEST(error_of({"--frames", "12x"}) == "option --frames: '12x' is not an integer in range");
    BOOST_TEST(error_of({"--frames", "3000000000"}) == "option --frames: '3000000000' is not an integer in range");
    BOOST_TEST(error_of({"--n", "-3"}) == "option --n: '-3' is not an integer in range");
    BOOST_TEST(error_of({"--steps", ""}) == "option --steps: '' is not an integer in range");
    BOOST_TEST(error_of({"--time", "nan"}) == "option --time: 'nan' is not a finite number");
    BOOST_TEST(error_of({"--time", "inf"}) == "option --time: 'inf' is not a finite number");
    BOOST_TEST(error_of({"--time", "1.5s"}) == "option --time: '1.5s' is not a finite number");
    BOOST_TEST(error_of({"--time"}) == "option --time needs a value");
    BOOST_TEST(error_of({"--bogus", "1"}) == "unknown option '--bogus' (--help lists them)");
    BOOST_TEST(error_of({"--time", "1", "--frames", "2"}).empty());
}

BOOST_AUTO_TEST_CASE(lattice_bed_names_are_the_cached_ones) {
    namespace gf = grainflow;
    // the names of the beds bench_step and bench_observers made before the rule
    // was shared (docs/performance.md's tables come from these files)
    const auto disc = bench::lateral_lattice_bed<gf::shape::Disc>(15000, 0.0, 1, 0.05, 1e-4, 1e-4);
    BOOST_TEST(disc.tag == "lateral_hw50_wh800_disc_N15000_x0_seed1_gap0.05_dt0.0001_ke0.0001");
    const auto mix = bench::lateral_lattice_bed<gf::shape::Mixture>(15000, 0.5, 1, 0.05, 1e-4, 1e-4);
    BOOST_TEST(mix.tag == "lateral_hw50_wh800_mixture_N15000_x0.5_seed1_gap0.05_dt0.0001_ke0.0001");
    BOOST_TEST(disc.half_width == 50.0);
    // the wall: 10 above the fill, at least the silo's default (800 here, the fill being lower)
    BOOST_TEST(disc.wall_height >= disc.fill_height + 10.0);
    BOOST_TEST(disc.fill_height > 0.0);
}
