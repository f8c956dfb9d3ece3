#pragma once
// The command line of the examples and the benchmarks, read by CLI11 (as the
// grainflow program's, apps/grainflow.cpp): `--key value` options against a
// table of the known keys with their defaults, and value-less flags.
//
//     const grainflow_cli::Args a(argc, argv, {{"N", "3000"}, {"time", "20"}}, {"quick"}, usage);
//     const std::size_t n = a.count("N", 1e7);   // a whole number in [1, 1e7]
//     const double t = a.num("time");            // a finite number
//
// CLI11 matches the words to the options (`--key value` or `--key=value`;
// the last of a key given twice wins). The values are read when asked for,
// each by what it must be: a value that is not all number ("12x", "", "nan",
// "inf"; a fraction or a number out of range where a whole number is read),
// an unknown key, a key without its value and a word that is no option are
// grainflow::errors naming the option and the text (the programs exit with
// their usage status). `-h` or `--help` prints the usage and the table with
// the defaults, and exits 0.
//
// A program whose options are typed values of its own (bench_step,
// guard_cost, lammps_export) gives them to CLI11 itself and parses with
// grainflow_cli::parse(), which keeps the program's exit status for a bad
// command line.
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

#include <CLI/CLI.hpp>

#include <grainflow/error.hpp>

namespace grainflow_cli {

/// Parses `cli`: -1 when the program goes on, else the status to exit
/// with: 0 after --help (CLI11's help on stdout), `usage_status` after a bad
/// command line (CLI11's message, which names the option and the value, on
/// stderr, after "<program>: ").
inline int parse(CLI::App& cli, int argc, char** argv, int usage_status) {
    try {
        cli.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
        std::printf("%s", cli.help().c_str());
        return 0;
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "%s: %s; try --help\n", cli.get_name().c_str(), e.what());
        return usage_status;
    }
    return -1;
}

class Args {
public:
    Args(int argc, char** argv, std::map<std::string, std::string> defaults, std::set<std::string> flags,
         const char* usage)
        : values_(std::move(defaults)), flags_(std::move(flags)) {
        CLI::App cli{usage};
        cli.allow_extras();  // said below in the project's words, with the word itself
        std::map<std::string, CLI::Option*> options, flag_options;
        for (auto& [key, value] : values_)
            options[key] = cli.add_option("--" + key, value)->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
        for (const auto& f : flags_) flag_options[f] = cli.add_flag("--" + f);
        try {
            cli.parse(argc, argv);
        } catch (const CLI::CallForHelp&) {
            std::printf("%s\noptions (defaults):\n", usage);
            for (const auto& [k, v] : values_) std::printf("  --%s %s\n", k.c_str(), v.c_str());
            for (const auto& f : flags_) std::printf("  --%s (flag)\n", f.c_str());
            std::exit(0);
        } catch (const CLI::ArgumentMismatch&) {
            // (CLI11 takes the word after a key as its value, whatever it is:
            // only a key that ends the line has none)
            std::string last = argc > 1 ? argv[argc - 1] : "";
            if (last.rfind("--", 0) == 0) last = last.substr(2);
            throw grainflow::error("option --" + last + " needs a value; try --help");
        } catch (const CLI::ParseError& e) {
            throw grainflow::error(std::string(e.what()) + "; try --help");
        }
        for (const auto& [key, option] : options) {
            if (option->count() == 0) continue;
            given_.insert(key);
            const std::string& value = values_.at(key);
            grainflow::require(value.rfind("--", 0) != 0, "option --", key, " needs a value, got the option '", value,
                               "'; try --help");
        }
        for (const auto& [f, option] : flag_options)
            if (option->count() > 0) set_.insert(f);
        const std::vector<std::string> extra = cli.remaining();
        if (!extra.empty()) {
            const std::string& word = extra.front();
            grainflow::require(word.rfind("--", 0) != 0, "unknown option ", word, "; try --help");
            throw grainflow::error("argument '" + word + "' is not an option (--key value); try --help");
        }
    }
    Args(int argc, char** argv, std::map<std::string, std::string> defaults, const char* usage)
        : Args(argc, argv, std::move(defaults), {}, usage) {}

    /// The text `v` of option `k` as a finite number (all of it).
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
    /// A finite number.
    double num(const std::string& k) const { return parse_number(k, values_.at(k)); }
    /// A finite number > 0.
    double positive(const std::string& k) const {
        const double x = num(k);
        grainflow::require(x > 0, "option --", k, " must be > 0, got ", values_.at(k));
        return x;
    }
    /// A whole number in [1, max]; `why` says where max comes from.
    std::size_t count(const std::string& k, double max = 9007199254740992.0, const char* why = "") const {
        const double x = num(k);
        grainflow::require(x >= 1 && x <= max && x == std::floor(x), "option --", k, " must be a whole number in [1, ",
                           max, "]", why, ", got ", values_.at(k));
        return static_cast<std::size_t>(x);
    }
    /// A whole number in [0, max].
    std::uint64_t whole(const std::string& k, double max) const {
        const double x = num(k);
        grainflow::require(x >= 0 && x <= max && x == std::floor(x), "option --", k, " must be a whole number in [0, ",
                           max, "], got ", values_.at(k));
        return static_cast<std::uint64_t>(x);
    }
    /// A comma-separated list of positive numbers (with `zero_too`, >= 0).
    std::vector<double> list(const std::string& k, bool zero_too = false) const {
        std::vector<double> out;
        std::stringstream ss(values_.at(k));
        std::string item;
        while (std::getline(ss, item, ',')) {
            const double x = parse_number(k, item);
            grainflow::require(zero_too ? x >= 0 : x > 0, "option --", k, ": every value must be ",
                               zero_too ? ">= 0" : "> 0", ", got ", item, " in '", values_.at(k), "'");
            out.push_back(x);
        }
        grainflow::require(!out.empty(), "option --", k, " needs at least one value, got '", values_.at(k), "'");
        return out;
    }
    const std::string& str(const std::string& k) const { return values_.at(k); }
    /// Whether `k` is an option of the program.
    bool has(const std::string& k) const { return values_.count(k) == 1; }
    /// Whether the flag `k` was given.
    bool flag(const std::string& k) const { return set_.count(k) == 1; }
    /// Whether the option `k` was given (not its default).
    bool given(const std::string& k) const { return given_.count(k) == 1; }
    /// A new default for `k`, if it was not given.
    void set_default(const std::string& k, const std::string& v) {
        if (!given(k)) values_[k] = v;
    }

private:
    std::map<std::string, std::string> values_;
    std::set<std::string> flags_, set_, given_;
};

}  // namespace grainflow_cli
