// The benchmarks' shared helpers (benchmarks/common.hpp): the command-line
// reader (known keys with defaults, flags) takes well-formed values and
// refuses the rest with the option's name and the text, and the lattice beds'
// cache name is the one the benchmarks wrote before the rule was shared (the
// files in build/bench-cache, made by bench_step and bench_observers, carry
// these names).
#define BOOST_TEST_MODULE bench_common
#include <boost/test/unit_test.hpp>

#include <string>
#include <vector>

#include <grainflow/error.hpp>
#include <grainflow/shape/shape.hpp>

#include "common.hpp"

namespace {

/// The reader over words, as a program's main would build it.
bench::Args args_of(std::vector<std::string> words) {
    words.insert(words.begin(), "prog");
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(w.data());
    return bench::Args(static_cast<int>(argv.size()), argv.data(),
                       {{"frames", "21"}, {"time", "20"}, {"factors", "1,2"}, {"out", "runs/x"}}, {"quick"}, "usage");
}

/// The message of the error that reading words, then `read` on the reader,
/// throws ("" if none).
template <class Read>
std::string error_of(const std::vector<std::string>& words, Read read) {
    try {
        read(args_of(words));
    } catch (const grainflow::error& e) {
        return e.what();
    }
    return "";
}
std::string error_of(const std::vector<std::string>& words) {
    return error_of(words, [](const bench::Args&) {});
}

}  // namespace

// catches: a value given on the command line lost, put under another key, or
// the default not taken when the key is absent
BOOST_AUTO_TEST_CASE(args_read_values_defaults_and_flags) {
    const bench::Args a = args_of({"--time", "2.5e-1", "--factors", "0.5,4", "--quick"});
    BOOST_TEST(a.num("time") == 0.25);  // exact: 2.5e-1 and 0.25 are the same double
    BOOST_TEST(a.given("time"));
    BOOST_TEST(a.count("frames", 1e6) == 21u);  // the default
    BOOST_TEST(!a.given("frames"));
    BOOST_TEST(a.str("out") == "runs/x");
    BOOST_TEST(a.flag("quick"));
    BOOST_TEST((a.list("factors") == std::vector<double>{0.5, 4.0}));
    BOOST_TEST(a.whole("frames", 100) == 21u);
    bench::Args b = args_of({"--frames", "1e4"});  // exponent notation for a whole number: 10000, not 1
    BOOST_TEST(b.count("frames", 1e6) == 10000u);
    BOOST_TEST(!b.flag("quick"));
    b.set_default("frames", "7");  // given: set_default leaves it
    b.set_default("time", "6");    // not given: the new default
    BOOST_TEST(b.count("frames", 1e6) == 10000u);
    BOOST_TEST(b.num("time") == 6.0);
}

// catches: the std::stod / std::stoll reading these benchmarks had, which took
// "12x" as 12 and "1e4" as 1 (a run silently other than asked), and unknown
// or incomplete options accepted
BOOST_AUTO_TEST_CASE(args_refuse_malformed_input_by_name) {
    auto count = [](const bench::Args& a) { a.count("frames", 1e6); };
    auto number = [](const bench::Args& a) { a.num("time"); };
    BOOST_TEST(error_of({"--frames", "12x"}, count) == "option --frames must be a finite number, got '12x'");
    BOOST_TEST(error_of({"--frames", "2.5"}, count) ==
               "option --frames must be a whole number in [1, 1000000], got 2.5");
    BOOST_TEST(error_of({"--frames", "0"}, count) == "option --frames must be a whole number in [1, 1000000], got 0");
    BOOST_TEST(error_of({"--frames", "3e6"}, count) ==
               "option --frames must be a whole number in [1, 1000000], got 3e6");
    BOOST_TEST(error_of({"--frames", "-1"}, [](const bench::Args& a) { a.whole("frames", 10); }) ==
               "option --frames must be a whole number in [0, 10], got -1");
    BOOST_TEST(error_of({"--time", "nan"}, number) == "option --time must be a finite number, got 'nan'");
    BOOST_TEST(error_of({"--time", "inf"}, number) == "option --time must be a finite number, got 'inf'");
    BOOST_TEST(error_of({"--time", ""}, number) == "option --time must be a finite number, got ''");
    BOOST_TEST(error_of({"--factors", "1,-2"}, [](const bench::Args& a) { a.list("factors"); }) ==
               "option --factors: every value must be > 0, got -2 in '1,-2'");
    BOOST_TEST(error_of({"--time"}) == "option --time needs a value; try --help");
    BOOST_TEST(error_of({"--time", "--frames", "3"}) ==
               "option --time needs a value, got the option '--frames'; try --help");
    BOOST_TEST(error_of({"--bogus", "1"}) == "unknown option --bogus; try --help");
    BOOST_TEST(error_of({"frames", "1"}) == "argument 'frames' is not an option (--key value); try --help");
    BOOST_TEST(error_of({"--time", "1", "--frames", "2"}, count).empty());
}

// catches: a change to the cache-name rule, which would make the benchmarks
// miss the settled beds (bench_skip and sampling_interval stop; bench_observers
// settles a new bed for minutes) or take another bed's file
BOOST_AUTO_TEST_CASE(lattice_bed_names_are_the_cached_ones) {
    namespace gf = grainflow;
    const auto disc = bench::lateral_lattice_bed<gf::shape::Disc>(15000, 0.0, 1, 0.05, 1e-4, 1e-4);
    BOOST_TEST(disc.tag == "lateral_hw50_wh800_disc_N15000_x0_seed1_gap0.05_dt0.0001_ke0.0001");
    const auto mix = bench::lateral_lattice_bed<gf::shape::Mixture>(15000, 0.5, 1, 0.05, 1e-4, 1e-4);
    BOOST_TEST(mix.tag == "lateral_hw50_wh800_mixture_N15000_x0.5_seed1_gap0.05_dt0.0001_ke0.0001");
    BOOST_TEST(disc.half_width == 50.0);
    // the wall: 10 above the fill, at least the silo's default (800 here, the fill being lower)
    BOOST_TEST(disc.wall_height >= disc.fill_height + 10.0);
    BOOST_TEST(disc.fill_height > 0.0);
}
