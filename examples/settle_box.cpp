// The small default job: pour discs into a closed box, let them settle, and
// report what happened.
//
//   settle_box [N=2000] [width=40] [seed=1]     (settle_box --help)
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <string_view>
#include <system_error>

#include <CLI/CLI.hpp>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

namespace gf = grainflow;

namespace {
const char* const usage =
    "usage: settle_box [N] [width] [seed]\n"
    "pours N discs (diameter sqrt 2) into a closed box, settles them and reports the bed\n"
    "  N      number of discs, a whole number in [1, 10000000] (default 2000)\n"
    "  width  box width [d], in [2, 100000] (default 40)\n"
    "  seed   seed of the fill, a whole number in [0, 18446744073709551615] (default 1)\n";

/// A whole number in [lo, hi], written in digits only (no sign: "-1" must not wrap).
std::uint64_t whole(const char* what, std::string_view text, std::uint64_t lo, std::uint64_t hi, const char* why) {
    gf::require(!text.empty() && text.find_first_not_of("0123456789") == std::string_view::npos, what,
                " must be a whole number (digits only), got '", text, "'; try --help");
    std::uint64_t v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    gf::require(ec == std::errc() && end == text.data() + text.size() && v >= lo && v <= hi, what, " must be in [", lo,
                ", ", hi, "]", why, ", got ", text);
    return v;
}

/// A finite number in [lo, hi], the whole argument.
double number(const char* what, std::string_view text, double lo, double hi, const char* why) {
    double v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    gf::require(!text.empty() && ec == std::errc() && end == text.data() + text.size() && std::isfinite(v), what,
                " must be a finite number, got '", text, "'; try --help");
    gf::require(v >= lo && v <= hi, what, " must be in [", lo, ", ", hi, "]", why, ", got ", text);
    return v;
}
}  // namespace

int main(int argc, char** argv) try {
    // the arguments by position, read by CLI11 (the texts checked below, by name)
    std::string n_text = "2000", width_text = "40", seed_text = "1";
    CLI::App cli{usage};
    cli.add_option("N", n_text);
    cli.add_option("width", width_text);
    cli.add_option("seed", seed_text);
    cli.allow_extras();  // a fourth argument: said below
    try {
        cli.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
        std::printf("%s", usage);
        return 0;
    } catch (const CLI::ParseError& e) {
        throw gf::error(std::string(e.what()) + "; try --help");
    }
    if (const auto extra = cli.remaining(); !extra.empty()) {
        gf::require(extra.front().rfind("-", 0) != 0, "unknown option '", extra.front(), "'; try --help");
        throw gf::error(gf::detail::cat("at most three arguments (N, width, seed), got ", argc - 1, "; try --help"));
    }
    // bounds: 1e7 discs take 0.3 s a step (31 ns a body-step, README); the
    // fill lays a lattice across the whole width
    const std::size_t n = whole("N", n_text, 1, 10000000, " (10 million discs take 0.3 s a step)");
    const double width = number("width", width_text, 2.0, 1e5, " (more than a disc diameter)");
    const std::uint64_t seed = whole("seed", seed_text, 0, UINT64_MAX, "");
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;

    gf::shape::Disc shape;
    gf::fill::FillDef fill;
    fill.count = n;
    fill.seed = seed;
    // random sequential placement (the default) at the study-like loose area fraction 0.34
    const double h = gf::fill::region_height(shape, width, n, 0.0);
    // a width so large for N that the fill is lower than a disc places none: said by the arguments' names
    gf::require(h > 2 * shape.geometry(gf::BodyKind::disc).bounding_radius, "width ", width, " is too wide for N = ", n,
                ": the loose fill across it is ", h, " high, lower than a disc (", std::numbers::sqrt2,
                "); a narrower box or more discs");
    fill.region = {-0.5 * width, 0.5 * width, 0.0, h};
    const auto bodies = gf::fill::place(shape, fill);

    gf::SimulationDef def;  // the study's parameters: dt 1e-4, Hertz K_n 2e6 ...
    Sim sim(def, shape, {}, gf::boundary::Box({-0.5 * width, 0.5 * width, 0.0, h + 1.0}), bodies);
    std::printf("grainflow settle_box: %zu discs (diameter sqrt 2) poured from a height of %.1f into a box %.1f wide\n",
                n, h, width);
    const auto t0 = std::chrono::steady_clock::now();
    const double threshold = 1e-6;
    const std::int64_t steps = sim.run_until_settled(threshold, 200.0, 1000);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto bed = gf::fill::bed_stats(sim);
    const auto [pairs, walls] = sim.contact_counts();
    std::printf("settled after %lld steps (t = %.2f): kinetic energy per body %.2e M g d (threshold %.0e)\n",
                static_cast<long long>(steps), sim.time(), sim.kinetic_energy_per_body(), threshold);
    std::printf("bed height %.2f, contacts %zu disc-disc + %zu disc-wall (z = %.2f over all bodies)\n", bed.height,
                pairs, walls, 2.0 * static_cast<double>(pairs) / static_cast<double>(n));
    std::printf("bulk (%.1f < y < %.1f): area fraction %.4f, coordination %.2f, psi6 %.3f local, %.3f global\n",
                bed.band_bottom, bed.band_top, bed.area_fraction, bed.coordination, bed.psi6_local, bed.psi6_global);
    std::printf("neighbour-list rebuilds %lld; wall time %.2f s, %.3g body-steps/s\n",
                static_cast<long long>(sim.rebuild_count()), secs,
                static_cast<double>(n) * static_cast<double>(steps) / secs);
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "settle_box: %s\n", e.what());
    return 1;
}
