#pragma once
// `grainflow sweep SWEEP.json --out DIR` (docs/sweeps.md): a base scene and a
// grid of values for key paths, expanded into one scene per grid point. Every
// point is checked before anything is written; then DIR holds
//
//   scenes/<point>.json  the points' scenes
//   sweep.json           the sweep, its points (grid values, bed), the manifest's layout
//   manifest.txt         one shell command a line: one `grainflow settle` per
//                        distinct bed (but a bed whose runs are all complete in
//                        DIR), then one `grainflow run --continue` per point
//   slurm.sh             the same lines as two Slurm job arrays, the runs after the beds
//
// It schedules nothing: on one machine
// `parallel -j 2 --termseq INT,120000,KILL,25 < DIR/manifest.txt` (docs/sweeps.md
// says why the --termseq), on a cluster `bash DIR/slurm.sh`.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <grainflow/bed.hpp>
#include <grainflow/io/atomic_file.hpp>
#include <grainflow/scene.hpp>

#include "run.hpp"

namespace app {

/// One axis of a sweep's grid.
struct SweepAxis {
    std::string key;                    ///< a key path in the scene, e.g. "geometry.W"
    std::vector<nlohmann::json> values; ///< numbers, strings or booleans
    std::string label;                  ///< the point name's piece before the value ("W")
    std::string format;                 ///< printf format of a number ("%.2f"); "" : shortest
};

/// A rule applied to the points whose values match `when`.
struct SweepRule {
    std::map<std::string, nlohmann::json> when;  ///< key path -> value
    std::vector<std::string> remove;             ///< key paths removed
    std::map<std::string, nlohmann::json> set;   ///< key path -> value
};

struct SweepDef {
    std::string name;
    nlohmann::json scene;
    std::vector<SweepAxis> grid;
    std::vector<SweepRule> where;
    nlohmann::json source;  ///< the sweep file as read
};

/// One point of the grid.
struct SweepPoint {
    std::string name;
    nlohmann::json grid = nlohmann::json::object();  ///< key path -> value
    nlohmann::json scene;                            ///< the point's scene file
    std::string bed;                                 ///< its bed in the cache ("" : no cache)
};

namespace sweep_detail {
namespace gf = grainflow;
using gf::scene::SceneError;
using nlohmann::json;

inline std::vector<std::string> split_path(const std::string& path) {
    std::vector<std::string> out;
    std::string cur;
    for (char c : path) {
        if (c == '.') {
            out.push_back(cur);
            cur.clear();
        } else {
            cur += c;
        }
    }
    out.push_back(cur);
    for (const auto& p : out)
        if (p.empty()) throw SceneError("sweep: the key path '" + path + "' has an empty part");
    return out;
}

inline void set_path(json& j, const std::string& path, const json& v) {
    json* cur = &j;
    const auto parts = split_path(path);
    for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
        if (!cur->contains(parts[k])) (*cur)[parts[k]] = json::object();
        cur = &(*cur)[parts[k]];
        if (!cur->is_object())
            throw SceneError("sweep: the key path '" + path + "' goes through '" + parts[k] + "', which is not an object");
    }
    (*cur)[parts.back()] = v;
}

inline const json* get_path(const json& j, const std::string& path) {
    const json* cur = &j;
    for (const auto& p : split_path(path)) {
        if (!cur->is_object() || !cur->contains(p)) return nullptr;
        cur = &(*cur)[p];
    }
    return cur;
}

inline void remove_path(json& j, const std::string& path) {
    json* cur = &j;
    const auto parts = split_path(path);
    for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
        if (!cur->is_object() || !cur->contains(parts[k])) return;
        cur = &(*cur)[parts[k]];
    }
    if (cur->is_object()) cur->erase(parts.back());
}

/// The value as it appears in a point's name: the axis' format for a number,
/// else the shortest form that reads back the same number, strings as they are.
inline std::string value_text(const json& v, const std::string& format) {
    if (v.is_string()) return v.get<std::string>();
    if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
    const double x = v.get<double>();
    char buf[64];
    if (!format.empty()) {
        std::snprintf(buf, sizeof buf, format.c_str(), x);
        return buf;
    }
    if (x == std::floor(x) && std::fabs(x) < 1e15) {  // a whole number: its digits (30, not 3e+01)
        std::snprintf(buf, sizeof buf, "%.0f", x);
        return buf;
    }
    for (int prec = 1; prec <= 17; ++prec) {  // the fewest digits that read back the same number
        std::snprintf(buf, sizeof buf, "%.*g", prec, x);
        if (std::strtod(buf, nullptr) == x) break;
    }
    return buf;
}

inline void only_keys(const json& o, const std::string& where, std::initializer_list<const char*> known) {
    for (auto it = o.begin(); it != o.end(); ++it) {
        bool ok = false;
        for (const char* k : known) ok = ok || it.key() == k;
        if (!ok) {
            std::string list;
            for (const char* k : known) list += std::string(list.empty() ? "" : ", ") + k;
            throw SceneError("sweep: " + where + ": unknown key '" + it.key() + "' (known: " + list + ")");
        }
    }
}

inline std::map<std::string, json> path_map(const json& o, const std::string& where) {
    if (!o.is_object()) throw SceneError("sweep: " + where + " must be an object of key paths");
    std::map<std::string, json> out;
    for (auto it = o.begin(); it != o.end(); ++it) {
        split_path(it.key());
        out[it.key()] = it.value();
    }
    return out;
}

/// Points of the grid, the first axis varying slowest.
inline void expand(const SweepDef& d, std::size_t axis, json scene, json grid, std::string name,
                   std::vector<SweepPoint>& out) {
    if (axis == d.grid.size()) {
        for (const SweepRule& r : d.where) {
            bool match = true;
            for (const auto& [k, v] : r.when) match = match && grid.contains(k) && grid[k] == v;
            if (!match) continue;
            for (const auto& k : r.remove) remove_path(scene, k);
            for (const auto& [k, v] : r.set) set_path(scene, k, v);
        }
        std::string desc;
        for (auto it = grid.begin(); it != grid.end(); ++it)
            desc += (desc.empty() ? "" : ", ") + it.key() + " = " + it.value().dump();
        scene["$comment"] = "Point " + name + " of the sweep '" + d.name + "': " + desc + ". Made by grainflow sweep.";
        out.push_back({name, grid, scene, {}});
        return;
    }
    const SweepAxis& a = d.grid[axis];
    for (const json& v : a.values) {
        json s = scene, g = grid;
        set_path(s, a.key, v);
        g[a.key] = v;
        expand(d, axis + 1, s, g, name + "_" + a.label + value_text(v, a.format), out);
    }
}

/// The bed a scene's run uses: the cache path of the same inputs Run::settle hashes.
template <class Shape, class Boundary>
std::string bed_of(const gf::scene::Scene& sc) {
    if (sc.phases.cache.empty()) return {};
    gf::SimulationDef def;
    def.dt = sc.dt;
    def.seed = sc.particles.seed;
    gf::contact::HertzHistory law;
    law.params = sc.law;
    gf::bed::SettleDef st;
    st.threshold = sc.phases.settle_threshold;
    st.fill_dt = sc.phases.fill_dt;
    st.max_time = sc.phases.settle_max_time;
    const auto inputs = gf::bed::inputs(st, gf::scene::shape_of<Shape>(sc), law, make_boundary<Boundary>(sc), def, gf::scene::fill_def(sc));
    return gf::bed::path(sc.phases.cache, inputs);
}

template <class Boundary>
std::string bed_in(const gf::scene::Scene& sc) {
    return gf::scene::discs_only(sc) ? bed_of<gf::shape::Disc, Boundary>(sc) : bed_of<gf::shape::Mixture, Boundary>(sc);
}

inline std::string bed_path(const gf::scene::Scene& sc) {
    switch (sc.geometry.silo) {
        case gf::scene::Silo::lateral: return bed_in<gf::boundary::LateralOrifice>(sc);
        case gf::scene::Silo::base_orifices: return bed_in<gf::boundary::BaseOrifices>(sc);
        case gf::scene::Silo::hopper: return bed_in<gf::boundary::Hopper>(sc);
    }
    return {};
}

/// A word for a POSIX shell: as it is when it holds only safe characters,
/// else in single quotes.
inline std::string shell_word(const std::string& s) {
    static const std::regex safe("[A-Za-z0-9_./:=+,@%-]+");
    if (std::regex_match(s, safe)) return s;
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

}  // namespace sweep_detail

/// Reads and checks a sweep file's structure (not yet its points' scenes).
inline SweepDef read_sweep(const std::string& text, const std::string& source) {
    using namespace sweep_detail;
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw SceneError(source + ": not a JSON object");
    only_keys(j, source, {"$comment", "name", "scene", "grid", "where"});
    SweepDef d;
    d.source = j;
    static const std::regex word("[A-Za-z0-9_-]+"), label("[A-Za-z0-9_.-]*"),
        format("%[-+ 0#]?[0-9]{0,2}(\\.[0-9]{1,2})?[fgeE]");
    if (!j.contains("name") || !j["name"].is_string() || !std::regex_match(j["name"].get<std::string>(), word))
        throw SceneError(source + ": name must be a word of letters, digits, '_' and '-'");
    d.name = j["name"];
    if (!j.contains("scene") || !j["scene"].is_object()) throw SceneError(source + ": scene must be an object (the base scene)");
    d.scene = j["scene"];
    if (!j.contains("grid") || !j["grid"].is_array() || j["grid"].empty())
        throw SceneError(source + ": grid must be a non-empty array of axes {key, values, label, format}");
    std::size_t points = 1;
    for (std::size_t k = 0; k < j["grid"].size(); ++k) {
        const json& a = j["grid"][k];
        const std::string where = source + ": grid[" + std::to_string(k) + "]";
        if (!a.is_object()) throw SceneError(where + " must be an object");
        only_keys(a, where, {"key", "values", "label", "format"});
        SweepAxis ax;
        if (!a.contains("key") || !a["key"].is_string()) throw SceneError(where + ": key must be a key path string");
        ax.key = a["key"];
        split_path(ax.key);
        if (!a.contains("values") || !a["values"].is_array() || a["values"].empty())
            throw SceneError(where + " (" + ax.key + "): values must be a non-empty array");
        for (const json& v : a["values"]) {
            if (!(v.is_number() || v.is_string() || v.is_boolean()))
                throw SceneError(where + " (" + ax.key + "): the value " + v.dump() + " is not a number, string or boolean");
            ax.values.push_back(v);
        }
        ax.label = a.value("label", std::string());
        if (!std::regex_match(ax.label, label))
            throw SceneError(where + " (" + ax.key + "): label '" + ax.label + "' must be letters, digits, '_', '.', '-'");
        ax.format = a.value("format", std::string());
        if (!ax.format.empty() && !std::regex_match(ax.format, format))
            throw SceneError(where + " (" + ax.key + "): format '" + ax.format + "' must be one printf conversion of a number, e.g. \"%.2f\"");
        for (const auto& other : d.grid)
            if (other.key == ax.key) throw SceneError(where + ": the key " + ax.key + " is already an axis");
        points *= ax.values.size();
        if (points > 100000) throw SceneError(source + ": the grid has more than 100000 points");
        d.grid.push_back(std::move(ax));
    }
    if (j.contains("where")) {
        if (!j["where"].is_array()) throw SceneError(source + ": where must be an array of {if, remove, set}");
        for (std::size_t k = 0; k < j["where"].size(); ++k) {
            const json& r = j["where"][k];
            const std::string where = source + ": where[" + std::to_string(k) + "]";
            if (!r.is_object()) throw SceneError(where + " must be an object");
            only_keys(r, where, {"if", "remove", "set"});
            SweepRule rule;
            rule.when = path_map(r.value("if", json::object()), where + ".if");
            for (const auto& [key, v] : rule.when) {
                bool axis = false;
                for (const auto& a : d.grid) axis = axis || a.key == key;
                if (!axis) throw SceneError(where + ".if: " + key + " is not an axis of the grid");
            }
            if (r.contains("remove")) {
                if (!r["remove"].is_array()) throw SceneError(where + ".remove must be an array of key paths");
                for (const json& p : r["remove"]) {
                    if (!p.is_string()) throw SceneError(where + ".remove: " + p.dump() + " is not a key path");
                    split_path(p.get<std::string>());
                    rule.remove.push_back(p);
                }
            }
            if (r.contains("set")) rule.set = path_map(r["set"], where + ".set");
            d.where.push_back(std::move(rule));
        }
    }
    return d;
}

/// The points of a sweep with their scenes checked (grainflow::scene::read,
/// what `validate` does): a bad point throws naming it and its grid values.
inline std::vector<SweepPoint> expand_sweep(const SweepDef& d) {
    using namespace sweep_detail;
    std::vector<SweepPoint> points;
    expand(d, 0, d.scene, json::object(), d.name, points);
    std::map<std::string, std::string> seen;
    static const std::regex safe("[A-Za-z0-9_.+-]+");
    for (SweepPoint& p : points) {
        if (!std::regex_match(p.name, safe))
            throw SceneError("sweep point " + p.name + ": the name has characters other than letters, digits and _.+- "
                             "(set the axes' label and format)");
        if (!seen.emplace(p.name, p.grid.dump()).second)
            throw SceneError("sweep point " + p.name + ": two points have this name (" + seen[p.name] + " and " +
                             p.grid.dump() + "): give the axes formats that tell their values apart");
        try {
            const auto sc = gf::scene::read(p.scene.dump(), "sweep point " + p.name);
            p.bed = bed_path(sc);
        } catch (const gf::error& e) {
            throw SceneError("sweep point " + p.name + " (" + p.grid.dump() + "): " + e.what());
        }
    }
    return points;
}

struct SweepOptions {
    std::string out;          ///< DIR
    std::string grainflow;    ///< the program the manifest calls
    int threads = 1;          ///< --threads of every step
    int slurm_limit = 0;      ///< Slurm: at most this many runs at once (0: no limit)
    std::string slurm_time = "24:00:00";
};

/// The manifest's lines: one settle per distinct bed, then one run per point.
inline std::vector<std::string> manifest_lines(const std::vector<SweepPoint>& points, const SweepOptions& o,
                                               std::size_t& beds) {
    using sweep_detail::shell_word;
    namespace fs = std::filesystem;
    const std::string bin = shell_word(o.grainflow), dir = o.out, th = std::to_string(o.threads);
    auto step = [&](const std::string& log, const std::string& cmd) {
        const std::string l = shell_word((fs::path(dir) / "logs" / log).string());
        return cmd + " >> " + l + ".log 2>&1; rc=$?; echo $rc > " + l + ".status; exit $rc";
    };
    // a bed whose every run is already complete in DIR (restored from the
    // repository, say) is not made again
    auto complete = [&](const SweepPoint& p) {
        std::ifstream is(fs::path(dir) / "runs" / p.name / "summary.json");
        if (!is) return false;
        const auto j = nlohmann::json::parse(is, nullptr, false);
        return j.is_object() && j.value("complete", false);
    };
    std::map<std::string, bool> needed;
    for (const SweepPoint& p : points)
        if (!p.bed.empty()) needed[p.bed] = needed[p.bed] || !complete(p);
    std::vector<std::string> lines;
    std::map<std::string, bool> made;
    for (const SweepPoint& p : points) {
        if (p.bed.empty() || made[p.bed] || !needed[p.bed]) continue;
        made[p.bed] = true;
        lines.push_back(step("settle_" + p.name,
                             bin + " settle " + shell_word((fs::path(dir) / "scenes" / (p.name + ".json")).string()) +
                                 " --threads " + th));
    }
    beds = lines.size();
    for (const SweepPoint& p : points)
        lines.push_back(step(p.name, bin + " run " +
                                         shell_word((fs::path(dir) / "scenes" / (p.name + ".json")).string()) +
                                         " --out " + shell_word((fs::path(dir) / "runs" / p.name).string()) +
                                         " --continue --threads " + th));
    return lines;
}

/// Writes DIR: scenes, sweep.json, manifest.txt, slurm.sh. A DIR that holds
/// another sweep's scene of the same name is refused before anything is written.
inline void write_sweep(const SweepDef& d, const std::vector<SweepPoint>& points, const SweepOptions& o) {
    namespace fs = std::filesystem;
    using nlohmann::json;
    using sweep_detail::shell_word;
    for (const SweepPoint& p : points) {
        const fs::path f = fs::path(o.out) / "scenes" / (p.name + ".json");
        if (!fs::exists(f)) continue;
        std::ifstream is(f);
        const json there = json::parse(is, nullptr, false);
        if (there != p.scene)
            throw grainflow::scene::SceneError("sweep: " + f.string() + " exists and holds another scene than point " +
                                               p.name + " of this sweep: choose another --out");
    }
    std::size_t beds = 0;
    const auto lines = manifest_lines(points, o, beds);
    fs::create_directories(fs::path(o.out) / "scenes");
    fs::create_directories(fs::path(o.out) / "logs");
    fs::create_directories(fs::path(o.out) / "runs");
    json pts = json::array();
    for (const SweepPoint& p : points) {
        grainflow::io::write_file_atomic((fs::path(o.out) / "scenes" / (p.name + ".json")).string(), p.scene.dump(2) + "\n");
        pts.push_back({{"name", p.name}, {"grid", p.grid}, {"bed", p.bed}});
    }
    std::string manifest;
    for (const auto& l : lines) manifest += l + "\n";
    grainflow::io::write_file_atomic((fs::path(o.out) / "manifest.txt").string(), manifest);
    const std::size_t runs = points.size();
    const std::string m = shell_word((fs::path(o.out) / "manifest.txt").string());
    const std::string limit = o.slurm_limit > 0 ? "%" + std::to_string(o.slurm_limit) : "";
    const std::string cpus = std::to_string(o.threads);
    std::string slurm =
        "#!/usr/bin/env bash\n"
        "# The sweep '" + d.name + "' on Slurm: its " + std::to_string(beds) + " beds as one job array, then its " +
        std::to_string(runs) + " runs as another that starts when every bed is made (afterok).\n"
        "# Submit from the folder `grainflow sweep` ran in: bash " + shell_word((fs::path(o.out) / "slurm.sh").string()) + "\n"
        "# Each task runs one line of " + m + "; a run stopped by the time limit continues when resubmitted.\n"
        "set -euo pipefail\n"
        "if [ -z \"${SLURM_ARRAY_TASK_ID:-}\" ]; then\n";
    if (beds > 0)
        slurm += "  beds=$(sbatch --parsable --job-name=" + d.name + "-beds --array=1-" + std::to_string(beds) +
                 " --cpus-per-task=" + cpus + " --time=" + o.slurm_time + " --export=ALL,GRAINFLOW_SWEEP_OFFSET=0 \"$0\")\n"
                 "  sbatch --job-name=" + d.name + "-runs --array=1-" + std::to_string(runs) + limit +
                 " --dependency=afterok:\"$beds\" --cpus-per-task=" + cpus + " --time=" + o.slurm_time +
                 " --export=ALL,GRAINFLOW_SWEEP_OFFSET=" + std::to_string(beds) + " \"$0\"\n";
    else
        slurm += "  sbatch --job-name=" + d.name + "-runs --array=1-" + std::to_string(runs) + limit +
                 " --cpus-per-task=" + cpus + " --time=" + o.slurm_time + " --export=ALL,GRAINFLOW_SWEEP_OFFSET=0 \"$0\"\n";
    slurm += "  exit 0\n"
             "fi\n"
             "line=$((GRAINFLOW_SWEEP_OFFSET + SLURM_ARRAY_TASK_ID))\n"
             "exec bash -c \"$(sed -n \"${line}p\" " + m + ")\"\n";
    grainflow::io::write_file_atomic((fs::path(o.out) / "slurm.sh").string(), slurm);
    fs::permissions(fs::path(o.out) / "slurm.sh", fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                    fs::perm_options::add);
    const json record = {{"sweep", d.source},
                         {"grainflow", {{"version", GRAINFLOW_VERSION}, {"git", GRAINFLOW_GIT_HASH}}},
                         {"manifest", {{"beds", beds}, {"runs", runs}, {"threads", o.threads}, {"grainflow", o.grainflow}}},
                         {"points", pts}};
    grainflow::io::write_file_atomic((fs::path(o.out) / "sweep.json").string(), record.dump(2) + "\n");
}

}  // namespace app
