// Refits the mass flow rate from a discharge-events CSV written by the silo
// examples (--events FILE.csv), over any window, without running again: Q, its
// errors and the steady-state check, in total, per orifice and per kind.
//
//   fit_events FILE.csv [--from 8] [--to 25] [--blocks 5] [--drift_sigmas 2]
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "discharge.hpp"

namespace {
struct Row {
    double time, mass;
    std::string kind;
    int orifice;
};

std::vector<Row> read_events(const std::string& path) {
    std::ifstream is(path);
    grainflow::require(static_cast<bool>(is), "cannot open the events file '", path, "'");
    std::string line;
    std::getline(is, line);
    grainflow::require(line == "time,body,kind,mass,orifice,x,y,vx,vy", "'", path,
                       "' is not a discharge-events file (its header is '", line, "')");
    std::vector<Row> rows;
    // every value checked as io/events.hpp writes it: a time in [0, 1e9] in
    // order, a mass in (0, 1e6] (the largest body of the library, scale 10,
    // has 100 times a disc's), a body and an orifice that are whole numbers
    // >= 0, a kind's name; a body leaves once at a time (a repeated row would
    // count its mass twice)
    std::set<std::pair<double, long long>> seen;
    double last = 0;
    for (std::size_t n = 2; std::getline(is, line); ++n) {
        std::stringstream ss(line);
        std::vector<std::string> f;
        for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
        grainflow::require(f.size() == 9, "'", path, "' line ", n, " has ", f.size(), " fields, expected 9");
        const auto where = [&](const char* field) { return grainflow::detail::cat("'", path, "' line ", n, " ", field); };
        const auto number = [&](std::size_t k, const char* field) {
            double v = 0;
            const auto [end, ec] = std::from_chars(f[k].data(), f[k].data() + f[k].size(), v);
            grainflow::require(ec == std::errc() && end == f[k].data() + f[k].size() && std::isfinite(v), where(field),
                               " = '", f[k], "': not a finite number");
            return v;
        };
        const auto whole = [&](std::size_t k, const char* field) {
            long long v = 0;
            const auto [end, ec] = std::from_chars(f[k].data(), f[k].data() + f[k].size(), v);
            grainflow::require(ec == std::errc() && end == f[k].data() + f[k].size() && v >= 0, where(field), " = '",
                               f[k], "': must be a whole number >= 0");
            return v;
        };
        Row r{number(0, "time"), number(3, "mass"), f[2], static_cast<int>(std::min(whole(4, "orifice"), 1000000LL))};
        const long long body = whole(1, "body");
        for (std::size_t k : {5u, 6u, 7u, 8u}) number(k, "x, y, vx or vy");
        grainflow::require(r.time >= 0 && r.time <= 1e9, where("time"), " = ", r.time, ": must be in [0, 1e9]");
        grainflow::require(r.time >= last, where("time"), " = ", r.time, ": before the line above's ", last,
                           " (the events are in time order)");
        grainflow::require(r.mass > 0 && r.mass <= 1e6, where("mass"), " = ", r.mass, ": must be in (0, 1e6]");
        grainflow::require(!r.kind.empty() && std::all_of(r.kind.begin(), r.kind.end(), [](char c) {
                               return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
                           }),
                           where("kind"), " = '", r.kind, "': not a kind's name (disc, dumbbell, ...)");
        grainflow::require(seen.emplace(r.time, body).second, where(""), "repeats body ", body, " at t = ", r.time,
                           " (a row given twice)");
        last = r.time;
        rows.push_back(r);
    }
    return rows;
}

void print_fit(const char* what, const grainflow::observe::FlowFit& q) {
    std::printf("%-14s Q = %8.3f +- %6.3f (%5zu events)  halves %8.3f +- %6.3f | %8.3f +- %6.3f  %+5.1f sigma%s\n",
                what, q.rate, q.block_error, q.events, q.first_half_rate, q.first_half_error, q.second_half_rate,
                q.second_half_error, q.drift_significance(), q.drift ? "  DRIFT" : "");
}
}  // namespace

int main(int argc, char** argv) try {
    namespace gf = grainflow;
    if (argc < 2 || std::string(argv[1]).rfind("--", 0) == 0 || std::string(argv[1]) == "-h") {
        std::printf("usage: fit_events FILE.csv [--from T0] [--to T1] [--blocks B] [--drift_sigmas S]\n"
                    "  refits Q from the events a silo example wrote with --events\n");
        return argc < 2 ? 1 : 0;
    }
    const example::Args a(argc - 1, argv + 1, {{"from", "8"}, {"to", "-1"}, {"blocks", "5"}, {"drift_sigmas", "2"}},
                          "fit_events FILE.csv: refit Q over a window");
    const auto rows = read_events(argv[1]);
    gf::require(!rows.empty(), "'", argv[1], "' holds no events");
    double t_end = a.num("to");
    if (t_end < 0)
        for (const Row& r : rows) t_end = std::max(t_end, r.time);
    const double t0 = a.num("from");
    const int blocks = static_cast<int>(a.count("blocks", 1000));
    const double sig = a.num("drift_sigmas");
    auto fit = [&](auto keep) {
        std::vector<std::pair<double, double>> ev;
        for (const Row& r : rows)
            if (keep(r)) ev.emplace_back(r.time, r.mass);
        return gf::observe::fit_flow_rate(ev, t0, t_end, blocks, std::max(400, 80 * blocks), sig);
    };
    std::printf("%s: %zu events, window t = %.2f .. %.2f, %d blocks (and %d per half), drift beyond %.1f sigma\n",
                argv[1], rows.size(), t0, t_end, blocks, blocks, sig);
    print_fit("total", fit([](const Row&) { return true; }));
    std::map<std::string, int> kinds;
    std::map<int, int> orifices;
    for (const Row& r : rows) {
        ++kinds[r.kind];
        ++orifices[r.orifice];
    }
    if (orifices.size() > 1)
        for (const auto& [o, n] : orifices)
            print_fit(gf::detail::cat("orifice ", o).c_str(), fit([o = o](const Row& r) { return r.orifice == o; }));
    if (kinds.size() > 1)
        for (const auto& [k, n] : kinds)
            print_fit((k + "s").c_str(), fit([k = k](const Row& r) { return r.kind == k; }));
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "fit_events: %s\n", e.what());
    return 1;
}
