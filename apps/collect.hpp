#pragma once
// `grainflow collect DIR... --out RESULTS` (docs/sweeps.md, docs/reproduction.md):
// every point of the sweep folders DIR (written by `grainflow sweep`) as one
// row of RESULTS/results.csv, whatever its state, and the study's laws fitted
// to the complete runs, in RESULTS/fits.json and RESULTS/collect.txt.
//
// A point's state: complete; incomplete (started, not finished, or stopped by
// a signal); failed (its step's exit status, in DIR/logs/<point>.status, says
// so); missing (no run folder); foreign (its folder holds another scene than
// DIR/scenes/<point>.json, or a run by another grainflow git hash than the
// others': --git sets the one expected). Only complete runs enter the fits;
// the others are listed with their state, never left out silently.
//
// Per run it also keeps, in RESULTS/<sweep>/<point>/: summary.json,
// scene.json, timeseries.csv and derived.json (what collect computed from the
// run's files: the trend test, where the flow is steady from, mu_bar in the
// study regions from fields.csv), so that RESULTS alone can be collected
// again, and a run folder restored from it (`scripts/restore_runs.sh`) is
// complete to `grainflow run --continue`.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <grainflow/error.hpp>
#include <grainflow/io/atomic_file.hpp>
#include <grainflow/scene.hpp>

#include "fits.hpp"

namespace app {

struct CollectOptions {
    std::vector<std::string> dirs;
    std::string out;
    std::string git;  ///< the git hash every run must carry ("" : the most common among the complete runs)
    /// KEY=VALUE grid conditions (e.g. particles.X_db=0.5): the complete runs
    /// that meet all of them keep their fields for the panels (fields_panel.csv)
    std::vector<std::string> fields_where;
};

namespace collect_detail {
namespace fs = std::filesystem;
using nlohmann::json;
using grainflow::scene::SceneError;

inline std::optional<json> read_json(const fs::path& p) {
    std::ifstream is(p);
    if (!is) return std::nullopt;
    json j = json::parse(is, nullptr, false);
    if (j.is_discarded()) return std::nullopt;
    return j;
}

inline std::string slurp(const fs::path& p) {
    std::ifstream is(p, std::ios::binary);
    std::ostringstream ss;
    ss << is.rdbuf();
    return ss.str();
}

/// A CSV file with one header row: its column names (up to " [unit]") and rows.
struct Table {
    std::vector<std::string> names;
    std::vector<std::vector<double>> rows;
    int column(const std::string& name) const {
        for (std::size_t k = 0; k < names.size(); ++k)
            if (names[k] == name) return static_cast<int>(k);
        return -1;
    }
};

inline std::optional<Table> read_csv(const fs::path& p) {
    std::ifstream is(p);
    if (!is) return std::nullopt;
    Table t;
    std::string line;
    if (!std::getline(is, line)) return std::nullopt;
    {
        std::stringstream ss(line);
        std::string cell;
        while (std::getline(ss, cell, ',')) t.names.push_back(cell.substr(0, cell.find(" [")));
    }
    while (std::getline(is, line)) {
        std::vector<double> row;
        std::stringstream ss(line);
        std::string cell;
        while (std::getline(ss, cell, ','))
            row.push_back(cell.empty() ? std::numeric_limits<double>::quiet_NaN() : std::strtod(cell.c_str(), nullptr));
        if (row.size() < t.names.size()) row.resize(t.names.size(), std::numeric_limits<double>::quiet_NaN());
        t.rows.push_back(std::move(row));
    }
    return t;
}

/// Blocks of the flow-rate trend test (fits::trend) over a window.
inline constexpr int trend_blocks = 10;
/// |t| above which the blocks' slope is a trend: the two-sided 1 % point of
/// Student's t with trend_blocks - 2 = 8 degrees of freedom.
inline constexpr double trend_t_critical = 3.355;
/// Candidate starts of the steady flow, every this many time units.
inline constexpr double steady_scan_step = 2.0;

/// The block rates of discharged mass over [t0, t1] from timeseries.csv's
/// cumulative mass (rows every timeseries_every, from t = 0).
inline std::optional<fits::Trend> block_trend(const Table& ts, double t0, double t1) {
    const int ct = ts.column("t"), cm = ts.column("discharged_mass");
    if (ct < 0 || cm < 0 || ts.rows.size() < 2) return std::nullopt;
    auto mass_at = [&](double t) {
        // linear between rows (rows fall on the block edges when they are multiples of the row interval)
        const auto it = std::lower_bound(ts.rows.begin(), ts.rows.end(), t,
                                         [&](const std::vector<double>& r, double v) { return r[ct] < v; });
        if (it == ts.rows.begin()) return (*it)[cm];
        if (it == ts.rows.end()) return ts.rows.back()[cm];
        const auto& b = *it;
        const auto& a = *(it - 1);
        const double f = b[ct] > a[ct] ? (t - a[ct]) / (b[ct] - a[ct]) : 1.0;
        return a[cm] + f * (b[cm] - a[cm]);
    };
    if (!(t1 > t0) || t1 > ts.rows.back()[ct] + 1e-9) return std::nullopt;
    std::vector<double> mid, rate;
    const double h = (t1 - t0) / trend_blocks;
    for (int k = 0; k < trend_blocks; ++k) {
        const double a = t0 + h * k, b = t0 + h * (k + 1);
        mid.push_back(0.5 * (a + b));
        rate.push_back((mass_at(b) - mass_at(a)) / h);
    }
    return fits::trend(mid, rate);
}

/// The mean of a field over the grid points inside a rectangle (fields.csv).
inline double field_mean(const Table& f, const std::string& name, const json& rect) {
    const int cx = f.column("x"), cy = f.column("y"), c = f.column(name);
    if (cx < 0 || cy < 0 || c < 0) return std::numeric_limits<double>::quiet_NaN();
    const double x0 = rect.at("x0"), x1 = rect.at("x1"), y0 = rect.at("y0"), y1 = rect.at("y1");
    double s = 0;
    int n = 0;
    for (const auto& r : f.rows)
        if (r[cx] > x0 && r[cx] < x1 && r[cy] > y0 && r[cy] < y1 && std::isfinite(r[c])) {
            s += r[c];
            ++n;
        }
    return n > 0 ? s / n : std::numeric_limits<double>::quiet_NaN();
}

/// What collect derives from a run folder's files; kept as derived.json so a
/// restored folder (without fields.csv) gives the same row.
inline json derive(const fs::path& run, const json& summary) {
    json d = json::object();
    const auto ts = read_csv(run / "timeseries.csv");
    const json& tot = summary["flow_rate"]["total"];
    if (ts && tot.is_object()) {
        const double t0 = tot["t_begin"], t1 = tot["t_end"];
        if (const auto tr = block_trend(*ts, t0, t1))
            d["trend"] = {{"t_begin", t0}, {"t_end", t1}, {"blocks", trend_blocks}, {"slope", tr->slope},
                          {"slope_error", tr->slope_error}, {"t", tr->t}, {"t_critical", trend_t_critical},
                          {"trend", std::fabs(tr->t) > trend_t_critical}, {"block_rates", tr->rates}};
        // the earliest start, on a grid of steady_scan_step, from which the
        // rest of the run shows no trend; null if none does
        json steady = nullptr;
        json scan = json::array();
        for (double s = 0; s + 10 * steady_scan_step <= t1 + 1e-9; s += steady_scan_step) {
            const auto tr = block_trend(*ts, s, t1);
            if (!tr) break;
            scan.push_back({s, tr->t});
            if (steady.is_null() && std::fabs(tr->t) <= trend_t_critical) steady = s;
        }
        d["steady_from"] = steady;
        d["steady_scan"] = scan;  // [start, t] pairs
    }
    if (const auto f = read_csv(run / "fields.csv")) {
        json mu = json::object();
        const json& rs = summary["observers"]["region_stats"];
        if (rs.is_object())
            for (const auto& r : rs["regions"]) {
                const double tau = field_mean(*f, "shear_stress", r["rectangle"]);
                const double p = field_mean(*f, "pressure", r["rectangle"]);
                mu[r["name"].get<std::string>()] = {{"shear_stress", tau}, {"pressure", p},
                                                    {"mu_bar", p > 0 ? tau / p : std::numeric_limits<double>::quiet_NaN()}};
            }
        d["fields_in_regions"] = mu;
    }
    return d;
}

/// The fields the study's panels show, from a run's fields.csv: x, y and
/// phi, Omega, Omega_fl, |V|, V_x, V_y, T_g, P, |tau| to 5 digits.
inline std::string panel_fields(const Table& f) {
    static const char* cols[] = {"x", "y", "phi", "omega", "omega_fluct", "speed", "velocity_x", "velocity_y",
                                 "granular_temperature", "pressure", "shear_stress"};
    std::vector<int> idx;
    std::string out;
    for (const char* c : cols) {
        idx.push_back(f.column(c));
        out += std::string(out.empty() ? "" : ",") + c;
    }
    out += "\n";
    char b[32];
    for (const auto& r : f.rows) {
        for (std::size_t k = 0; k < idx.size(); ++k) {
            if (k) out += ',';
            if (idx[k] >= 0 && std::isfinite(r[static_cast<std::size_t>(idx[k])])) {
                std::snprintf(b, sizeof b, "%.5g", r[static_cast<std::size_t>(idx[k])]);
                out += b;
            }
        }
        out += '\n';
    }
    return out;
}

/// One point's row.
struct Row {
    std::string sweep, name, state, note;
    std::filesystem::path run;  ///< DIR/runs/<point>
    json grid, scene, summary, derived;
};

inline double num(const json& j, std::initializer_list<const char*> path) {
    const json* cur = &j;
    for (const char* p : path) {
        if (!cur->is_object() || !cur->contains(p)) return std::numeric_limits<double>::quiet_NaN();
        cur = &(*cur)[p];
    }
    return cur->is_number() ? cur->get<double>() : std::numeric_limits<double>::quiet_NaN();
}

inline const json* region(const json& summary, const char* observer, const std::string& name) {
    const json* o = summary.is_object() && summary.contains("observers") ? &summary["observers"] : nullptr;
    if (!o || !o->contains(observer)) return nullptr;
    for (const auto& r : (*o)[observer]["regions"])
        if (r["name"] == name) return &r;
    return nullptr;
}

inline std::string fmt(double v) {
    if (!std::isfinite(v)) return "";
    char b[32];
    std::snprintf(b, sizeof b, "%.10g", v);
    return b;
}

inline std::string csv_cell(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}

}  // namespace collect_detail

/// The results table's columns and one row's cells.
inline std::vector<std::pair<std::string, std::string>> result_cells(const collect_detail::Row& r) {
    using namespace collect_detail;
    std::vector<std::pair<std::string, std::string>> c;
    const json& sc = r.scene;
    const json& s = r.summary;
    auto put = [&](const std::string& k, double v) { c.emplace_back(k, fmt(v)); };
    c.emplace_back("sweep", r.sweep);
    c.emplace_back("name", r.name);
    c.emplace_back("state", r.state);
    c.emplace_back("note", r.note);
    c.emplace_back("silo", sc.is_object() ? sc["geometry"].value("silo", "") : "");
    put("W", num(sc, {"geometry", "W"}));
    put("L", sc.is_object() && sc["geometry"].value("silo", "") == "base_orifices" ? num(sc, {"geometry", "L"})
                                                                                  : std::numeric_limits<double>::quiet_NaN());
    put("X_db", num(sc, {"particles", "X_db"}));
    put("seed", num(sc, {"particles", "seed"}));
    put("N", num(sc, {"particles", "N"}));
    put("t_end", num(s, {"time"}));
    const json& tot = s.is_object() ? s["flow_rate"]["total"] : json();
    put("fit_from", num(tot, {"t_begin"}));
    put("Q", num(tot, {"Q"}));
    put("Q_err", num(tot, {"block_error"}));
    put("Q_se", num(tot, {"standard_error"}));
    c.emplace_back("drift", tot.is_object() ? (tot.value("drift", false) ? "1" : "0") : "");
    put("drift_sig", num(tot, {"drift_significance"}));
    put("trend_slope", num(r.derived, {"trend", "slope"}));
    put("trend_slope_err", num(r.derived, {"trend", "slope_error"}));
    put("trend_t", num(r.derived, {"trend", "t"}));
    c.emplace_back("trend", r.derived.contains("trend") ? (r.derived["trend"].value("trend", false) ? "1" : "0") : "");
    put("steady_from", num(r.derived, {"steady_from"}));
    for (int k = 0; k < 2; ++k) {
        const json o = s.is_object() && s["flow_rate"]["orifices"].is_array() && s["flow_rate"]["orifices"].size() > static_cast<std::size_t>(k)
                           ? s["flow_rate"]["orifices"][static_cast<std::size_t>(k)]
                           : json();
        put("Q_orifice" + std::to_string(k), num(o, {"Q"}));
        put("Q_orifice" + std::to_string(k) + "_err", num(o, {"block_error"}));
    }
    for (const char* kind : {"disc", "dumbbell"}) {
        const json o = s.is_object() && s["flow_rate"]["kinds"].contains(kind) ? s["flow_rate"]["kinds"][kind] : json();
        put(std::string("Q_") + kind, num(o, {"Q"}));
        put(std::string("Q_") + kind + "_err", num(o, {"block_error"}));
    }
    for (const char* reg : {"R1", "R2", "A", "B", "C"}) {
        const json* g = region(s, "region_stats", reg);
        const json e;
        const json& R = g ? *g : e;
        const std::string p = reg;
        put(p + "_phi", num(R, {"area_fraction", "value"}));
        put(p + "_phi_err", num(R, {"area_fraction", "error"}));
        put(p + "_Tg", num(R, {"granular_temperature", "value"}));
        put(p + "_Tg_err", num(R, {"granular_temperature", "error"}));
        put(p + "_z", num(R, {"coordination", "value"}));
        put(p + "_z_err", num(R, {"coordination", "error"}));
        put(p + "_Vx_max", num(R, {"profile", "vx_max"}));
        put(p + "_Vy_max", num(R, {"profile", "vy_max"}));
        put(p + "_speed", num(R, {"mean_speed", "value"}));
        put(p + "_mu_bar", num(r.derived, {"fields_in_regions", reg, "mu_bar"}));
        const json* o = region(s, "order_parameter", reg);
        put(p + "_S", o ? num(*o, {"order_parameter", "value"}) : std::numeric_limits<double>::quiet_NaN());
        put(p + "_S_err", o ? num(*o, {"order_parameter", "error"}) : std::numeric_limits<double>::quiet_NaN());
    }
    put("bed_height", num(s, {"bed", "stats", "height"}));
    put("bed_bulk_height", num(s, {"bed", "stats", "bulk_height"}));
    put("bulk_phi", num(s, {"bed", "stats", "area_fraction"}));
    put("bed_coordination", num(s, {"bed", "stats", "coordination"}));
    put("psi6_local", num(s, {"bed", "stats", "psi6_local"}));
    put("psi6_global", num(s, {"bed", "stats", "psi6_global"}));
    put("settle_wall_s", num(s, {"bed", "settle_wall_seconds"}));
    put("discharge_wall_s", num(s, {"performance", "discharge_wall_seconds"}));
    put("body_steps_per_s", num(s, {"performance", "body_steps_per_second"}));
    put("threads", num(s, {"performance", "threads"}));
    put("cg_frames", num(s, {"observers", "coarse_grain", "frames"}));
    c.emplace_back("git", s.is_object() ? s["grainflow"].value("git", "") : "");
    return c;
}

/// Gathers the sweep folders into opt.out; returns the exit status (0 even
/// when runs are missing: they are listed).
inline int collect(const CollectOptions& opt) {
    using namespace collect_detail;
    std::vector<Row> rows;
    for (const auto& d : opt.dirs) {
        const auto sw = read_json(fs::path(d) / "sweep.json");
        if (!sw) throw SceneError("collect: " + d + " has no readable sweep.json (a folder written by grainflow sweep)");
        const std::string sweep = (*sw)["sweep"].value("name", "");
        for (const auto& p : (*sw)["points"]) {
            Row r;
            r.sweep = sweep;
            r.name = p["name"];
            r.grid = p["grid"];
            const fs::path run = fs::path(d) / "runs" / r.name;
            r.run = run;
            const auto expected = read_json(fs::path(d) / "scenes" / (r.name + ".json"));
            r.scene = expected ? *expected : json();
            if (!fs::exists(run)) {
                r.state = "missing";
                rows.push_back(std::move(r));
                continue;
            }
            const auto there = read_json(run / "scene.json");
            const auto summary = read_json(run / "summary.json");
            if (summary) r.summary = *summary;
            if (there && expected) {
                // the run's scene.json has every default filled in: compare it with the expected scene read the same way
                try {
                    auto a = grainflow::scene::read(there->dump(), "run").echo;
                    auto b = grainflow::scene::read(expected->dump(), "scene").echo;
                    a.erase("$comment");
                    b.erase("$comment");
                    const auto patch = json::diff(b, a);
                    if (!patch.empty()) {
                        r.state = "foreign";
                        r.note = "its scene differs at " + patch.at(0).at("path").get<std::string>();
                    }
                    r.scene = *there;
                } catch (const std::exception& e) {
                    r.state = "foreign";
                    r.note = std::string("its scene.json does not read: ") + e.what();
                }
            }
            if (r.state.empty()) {
                const auto st = slurp(fs::path(d) / "logs" / (r.name + ".status"));
                const int status = st.empty() ? -1 : std::atoi(st.c_str());
                if (summary && summary->value("complete", false)) {
                    r.state = "complete";
                } else if (status > 0 && status != 130 && status != 143) {
                    r.state = "failed";
                    r.note = "exit status " + std::to_string(status) + " (" + (fs::path(d) / "logs" / (r.name + ".log")).string() + ")";
                } else {
                    r.state = "incomplete";
                    r.note = summary ? "last written at t = " + fmt(num(*summary, {"time"})) : "no summary yet";
                }
            }
            if (r.summary.is_object()) {
                const auto kept = read_json(run / "derived.json");
                r.derived = fs::exists(run / "timeseries.csv") ? derive(run, r.summary) : json::object();
                // a restored folder has no fields.csv: its fields' numbers come from the derived.json kept with it
                if (kept && !r.derived.contains("fields_in_regions") && kept->contains("fields_in_regions"))
                    r.derived["fields_in_regions"] = (*kept)["fields_in_regions"];
                if (kept && !r.derived.contains("trend")) r.derived = *kept;
            }
            rows.push_back(std::move(r));
        }
    }
    // the git hash: the one asked for, else the most common among the complete runs
    std::string git = opt.git;
    if (git.empty()) {
        std::map<std::string, int> count;
        for (const auto& r : rows)
            if (r.state == "complete") ++count[r.summary["grainflow"].value("git", "")];
        int best = 0;
        for (const auto& [g, n] : count)
            if (n > best) best = n, git = g;
    }
    for (auto& r : rows)
        if (r.state == "complete" && r.summary["grainflow"].value("git", "") != git) {
            r.state = "foreign";
            r.note = "run by grainflow " + r.summary["grainflow"].value("git", "") + ", the others by " + git;
        }

    fs::create_directories(opt.out);
    // results.csv
    std::string csv;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const auto cells = result_cells(rows[i]);
        if (i == 0) {
            for (std::size_t k = 0; k < cells.size(); ++k) csv += (k ? "," : "") + cells[k].first;
            csv += "\n";
        }
        for (std::size_t k = 0; k < cells.size(); ++k) csv += (k ? "," : "") + csv_cell(cells[k].second);
        csv += "\n";
    }
    grainflow::io::write_file_atomic((fs::path(opt.out) / "results.csv").string(), csv);
    // each run's small files
    for (const auto& r : rows) {
        if (!r.summary.is_object()) continue;
        const fs::path keep = fs::path(opt.out) / r.sweep / r.name;
        fs::create_directories(keep);
        for (const char* f : {"summary.json", "scene.json", "timeseries.csv"}) {
            const fs::path from = r.run / f;
            if (fs::exists(from) && !fs::equivalent(from.parent_path(), keep))
                grainflow::io::write_file_atomic((keep / f).string(), slurp(from));
        }
        grainflow::io::write_file_atomic((keep / "derived.json").string(), r.derived.dump(2) + "\n");
        bool panel = r.state == "complete" && !opt.fields_where.empty();
        for (const auto& cond : opt.fields_where) {
            const auto eq = cond.find('=');
            if (eq == std::string::npos) throw SceneError("collect: --fields-where '" + cond + "' is not KEY=VALUE");
            const json want = json::parse(cond.substr(eq + 1), nullptr, false);
            const std::string key = cond.substr(0, eq);
            panel = panel && r.grid.contains(key) && !want.is_discarded() && r.grid[key] == want;
        }
        if (panel) {
            if (const auto f = read_csv(r.run / "fields.csv"))
                grainflow::io::write_file_atomic((keep / "fields_panel.csv").string(), panel_fields(*f));
        }
    }

    // the fits over the complete runs
    json fits_out = json::object();
    std::string report;
    auto line = [&](const std::string& s) { report += s + "\n"; };
    std::map<std::string, int> states;
    for (const auto& r : rows) ++states[r.state];
    line("grainflow collect: " + std::to_string(rows.size()) + " points");
    for (const auto& [s, n] : states) line("  " + s + ": " + std::to_string(n));
    for (const auto& r : rows)
        if (r.state != "complete") line("  " + r.sweep + "/" + r.name + ": " + r.state + (r.note.empty() ? "" : " (" + r.note + ")"));
    for (const auto& r : rows)
        if (r.state == "complete" && r.derived.contains("trend") && r.derived["trend"].value("trend", false))
            line("  " + r.sweep + "/" + r.name + ": a trend over the fit window, t = " + fmt(num(r.derived, {"trend", "t"})));

    struct Pt {
        double W, L, X, Q, sQ;
        std::string name;
    };
    std::vector<Pt> lateral, base;
    for (const auto& r : rows) {
        if (r.state != "complete") continue;
        const double Q = num(r.summary, {"flow_rate", "total", "Q"}), sQ = num(r.summary, {"flow_rate", "total", "block_error"});
        if (!(Q > 0) || !(sQ > 0)) continue;
        const std::string silo = r.scene["geometry"].value("silo", "");
        const Pt p{num(r.scene, {"geometry", "W"}), num(r.scene, {"geometry", "L"}), num(r.scene, {"particles", "X_db"}), Q, sQ, r.name};
        (silo == "lateral" ? lateral : base).push_back(p);
    }
    auto group = [](const std::vector<Pt>& v, auto key) {
        std::map<double, std::vector<Pt>> g;
        for (const auto& p : v) g[key(p)].push_back(p);
        return g;
    };
    auto param = [](const fits::Param& p) { return json{{"value", p.value}, {"error", p.error}}; };
    // 1. Q = C (W/d)^n for each X_db; Beverloo for X_db = 0
    json law1 = json::array();
    for (const auto& [X, pts] : group(lateral, [](const Pt& p) { return p.X; })) {
        if (pts.size() < 3) continue;
        std::vector<double> w, q, s;
        for (const auto& p : pts) w.push_back(p.W), q.push_back(p.Q), s.push_back(p.sQ);
        const auto f = fits::power_law(w, q, s);
        const double study = 1.5 + X / 2;
        law1.push_back({{"X_db", X}, {"points", f.points}, {"C", param(f.C)}, {"n", param(f.n)}, {"n_study", study},
                        {"n_minus_study_sigmas", (f.n.value - study) / f.n.error},
                        {"chi2", f.chi2}, {"dof", f.dof}, {"chi2_per_dof", f.dof > 0 ? f.chi2 / f.dof : NAN}});
        line("Q = C (W/d)^n, X_db = " + fmt(X) + ": n = " + fmt(f.n.value) + " +- " + fmt(f.n.error) + " (study " + fmt(study) +
             "), chi2/dof = " + fmt(f.dof > 0 ? f.chi2 / f.dof : NAN) + ", " + std::to_string(f.points) + " points");
        if (X == 0) {
            const auto b = fits::beverloo(w, q, s);
            fits_out["beverloo_discs"] = {{"points", b.points}, {"C", param(b.C)}, {"k", param(b.k)}, {"k_study", 1.0},
                                          {"chi2", b.chi2}, {"dof", b.dof}, {"chi2_per_dof", b.dof > 0 ? b.chi2 / b.dof : NAN}};
            line("Beverloo Q = C (W/d - k)^(3/2), discs: k = " + fmt(b.k.value) + " +- " + fmt(b.k.error) +
                 " (study 1), chi2/dof = " + fmt(b.dof > 0 ? b.chi2 / b.dof : NAN));
        }
    }
    fits_out["power_law_in_W"] = law1;
    // 2. Q = Q0 (1 - a X_db) for each W
    json law2 = json::array();
    for (const auto& [W, pts] : group(lateral, [](const Pt& p) { return p.W; })) {
        if (pts.size() < 3) continue;
        std::vector<double> x, q, s;
        for (const auto& p : pts) x.push_back(p.X), q.push_back(p.Q), s.push_back(p.sQ);
        const auto f = fits::linear_decay(x, q, s);
        law2.push_back({{"W", W}, {"points", f.points}, {"Q0", param(f.Q0)}, {"a", param(f.a)}, {"a_study", 0.65},
                        {"a_minus_study_sigmas", (f.a.value - 0.65) / f.a.error},
                        {"chi2", f.chi2}, {"dof", f.dof}, {"chi2_per_dof", f.dof > 0 ? f.chi2 / f.dof : NAN}});
        line("Q = Q0 (1 - a X_db), W = " + fmt(W) + ": a = " + fmt(f.a.value) + " +- " + fmt(f.a.error) +
             " (study 0.65), chi2/dof = " + fmt(f.dof > 0 ? f.chi2 / f.dof : NAN));
    }
    fits_out["linear_in_X_db"] = law2;
    // 3. Q/Q0 = exp(-b (1 + X_db) (L/d)^c), Q0 the same X_db's L = 0
    {
        std::map<double, Pt> q0;
        for (const auto& p : base)
            if (p.L == 0) q0[p.X] = p;
        std::vector<double> x, l, y, sy;
        json points = json::array();
        for (const auto& p : base) {
            if (!(p.L > 0) || !q0.count(p.X)) continue;
            const Pt& z = q0[p.X];
            const double r = p.Q / z.Q;
            x.push_back(p.X), l.push_back(p.L), y.push_back(r);
            sy.push_back(r * std::hypot(p.sQ / p.Q, z.sQ / z.Q));
            points.push_back({{"name", p.name}, {"X_db", p.X}, {"L", p.L}, {"Q_over_Q0", r}, {"error", sy.back()}});
        }
        if (y.size() >= 3) {
            const auto f = fits::collapse(x, l, y, sy);
            for (std::size_t i = 0; i < points.size(); ++i) {
                points[i]["model"] = f.model[i];
                points[i]["residual_sigmas"] = f.residual[i];
            }
            fits_out["two_orifice_collapse"] = {{"points", points}, {"b", param(f.b)}, {"c", param(f.c)}, {"b_study", 0.1},
                                                {"c_study", 0.1}, {"chi2", f.chi2}, {"dof", f.dof},
                                                {"chi2_per_dof", f.dof > 0 ? f.chi2 / f.dof : NAN}, {"iterations", f.iterations}};
            line("Q/Q0 = exp(-b (1 + X_db) (L/d)^c): b = " + fmt(f.b.value) + " +- " + fmt(f.b.error) + ", c = " +
                 fmt(f.c.value) + " +- " + fmt(f.c.error) + " (study 0.1, 0.1), chi2/dof = " + fmt(f.dof > 0 ? f.chi2 / f.dof : NAN));
        }
    }
    json states_json = json::object();
    for (const auto& [s, n] : states) states_json[s] = n;
    fits_out["runs"] = states_json;
    fits_out["git"] = git;
    grainflow::io::write_file_atomic((fs::path(opt.out) / "fits.json").string(), fits_out.dump(2) + "\n");
    grainflow::io::write_file_atomic((fs::path(opt.out) / "collect.txt").string(), report);
    std::fputs(report.c_str(), stdout);
    return 0;
}

}  // namespace app
