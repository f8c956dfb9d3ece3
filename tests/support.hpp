#pragma once
// Small helpers shared by the tests (not part of the library).
#include <boost/test/unit_test.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <unistd.h>
#include <string>

#include <grainflow/error.hpp>
#include <grainflow/state.hpp>

namespace gtest {

/// A file name in the temporary directory that no other running test process
/// uses (the process id in the name): two builds' test runs at the same time
/// must not read or remove each other's checkpoints.
inline std::string temp_path(const std::string& name) {
    return (std::filesystem::temp_directory_path() / (std::to_string(::getpid()) + "_" + name)).string();
}

/// Relative difference |a - b| / |b|.
inline double rel(double a, double b) { return std::fabs(a - b) / std::fabs(b); }

/// worst = max(worst, e) with a NaN kept: std::max(worst, NaN) returns worst,
/// so a NaN error would pass its bound; a NaN worst fails every `worst < tol`.
inline void keep_worst(double& worst, double e) {
    worst = std::isnan(worst) || std::isnan(e) ? std::numeric_limits<double>::quiet_NaN() : std::max(worst, e);
}

/// Runs f, expects grainflow::error (or a subclass E) whose message contains every fragment.
template <class E = grainflow::error, class F>
void expect_error(F&& f, std::initializer_list<std::string> fragments) {
    try {
        f();
    } catch (const E& e) {
        const std::string msg = e.what();
        for (const auto& frag : fragments)
            BOOST_TEST(msg.find(frag) != std::string::npos, "message '" << msg << "' lacks '" << frag << "'");
        return;
    }
    BOOST_TEST(false, "expected an exception mentioning " << *fragments.begin());
}

/// Silences grainflow::warn for the lifetime of the object, counting warnings.
struct QuietWarnings {
    static int& count() {
        static int n = 0;
        return n;
    }
    grainflow::warning_handler old;
    QuietWarnings() : old(grainflow::set_warning_handler([](const std::string&) { ++count(); })) {}
    ~QuietWarnings() { grainflow::set_warning_handler(old); }
};

/// Smallest gap between the circles of body b and every other circle.
template <class Sim>
double min_gap(const Sim& sim, std::size_t b) {
    const grainflow::CircleView c = sim.circles();
    const auto& B = sim.bodies();
    double gap = 1e300;
    for (int k = 0; k < B.n_circles[b]; ++k) {
        const auto i = static_cast<std::size_t>(B.first_circle[b] + k);
        for (std::size_t j = 0; j < c.n; ++j) {
            if (j >= static_cast<std::size_t>(B.first_circle[b]) &&
                j < static_cast<std::size_t>(B.first_circle[b] + B.n_circles[b]))
                continue;
            gap = std::min(gap, std::hypot(c.x[i] - c.x[j], c.y[i] - c.y[j]) - c.radius[i] - c.radius[j]);
        }
    }
    return gap;
}

}  // namespace gtest
