// Refits the mass flow rate from a discharge-events CSV written by the silo
// examples (--events FILE.csv), over any window, without running again: Q, its
// errors and the steady-state check, in total, per orifice and per kind.
//
//   fit_events FILE.csv [--from 8] [--to 25] [--blocks 5] [--drift_sigmas 2]
#include <cstdio>
#include <fstream>
#include <map>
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
    for (std::size_t n = 2; std::getline(is, line); ++n) {
        std::stringstream ss(line);
        std::vector<std::string> f;
        for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
        grainflow::require(f.size() == 9, "'", path, "' line ", n, " has ", f.size(), " fields, expected 9");
        try {
            rows.push_back({std::stod(f[0]), std::stod(f[3]), f[2], std::stoi(f[4])});
        } catch (const std::exception&) {
            throw grainflow::error(grainflow::detail::cat("'", path, "' line ", n, " is not numbers: '", line, "'"));
        }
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
