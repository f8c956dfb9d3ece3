#pragma once
// Scene files: a silo discharge described in JSON (docs/scenes.md lists every
// key with its unit, default and range), read and checked before any work.
//
//   grainflow::scene::Scene sc = grainflow::scene::read_file("scenes/default.json");
//   sc.echo   // the scene with every default filled in (summary.json, scene.json)
//
// Every error is a scene::SceneError (a grainflow::error) whose message starts
// with the key path of the value at fault, e.g.
//   geometry.W = 120 with bottom = 3.5: the orifice top (bottom + W = 123.5) is above the wall top ...
//   particles.fil: unknown key (did you mean 'fill'?)
//   scenes/x.json:4:12: malformed JSON: ...
// The checks the library makes of its own definitions (the boundaries'
// constructors and validate(), the fill's capacity, the observers' regions and
// grids) are reached from here with the key path in front of their message.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include "boundary/hopper.hpp"
#include "boundary/silos.hpp"
#include "contact/hertz_history.hpp"
#include "error.hpp"
#include "fill.hpp"
#include "observe/coarse_grain.hpp"
#include "observe/order_parameter.hpp"
#include "observe/region.hpp"
#include "reinsertion.hpp"
#include "shape/shape.hpp"

namespace grainflow::scene {

/// A bad scene: the message starts with the key path (or the file, line and column).
class SceneError : public error {
public:
    using error::error;
};

enum class Silo { lateral, base_orifices, hopper };

struct Geometry {
    Silo silo = Silo::lateral;
    double half_width = 50;  ///< side walls at +-half_width [d]
    double wall_height = 0;  ///< [d]; filled in: the loose fill's top + 10 unless given
    bool wall_height_given = false;
    double W = 25;           ///< orifice width [d]
    double bottom = 3.5;     ///< lateral: the orifice's lower edge [d]
    bool right_wall = true;  ///< lateral: the orifice in the right wall
    double L = 10;           ///< base_orifices: gap between the two orifices' inner edges [d]
    double half_angle = 30;  ///< hopper: inclined walls from the vertical [degrees]
};

struct Particles {
    std::size_t N = 15000;
    double X_db = 0.5;  ///< number fraction of dumbbells
    std::uint64_t seed = 1;
    fill::Method fill = fill::Method::random;
    double fill_phi = fill::default_area_fraction;
    fill::SizeDistribution sizes{};  ///< discs only (X_db = 0)
    double loose_height = 0;         ///< filled in: the height of the loose fill's region [d]
};

struct Phases {
    double settle_threshold = 1e-4;  ///< [M g d]
    double fill_dt = 2e-4;           ///< [sqrt(d/g)]
    double settle_max_time = 400;    ///< [sqrt(d/g)]
    std::string cache = "runs/beds";  ///< settled beds ("" : none)
    double discharge_time = 20;      ///< [sqrt(d/g)]
    double fit_from = -1;            ///< < 0: FlowRate's transient rule
    int fit_blocks = 5;
    double drift_sigmas = 2;
    double observe_from = 0;         ///< filled in: where the region and field observers start [sqrt(d/g)]
    ReinsertionDef reinsertion{};
};

struct RegionObserver {
    bool enabled = false;
    std::vector<observe::Region> regions;  ///< the study's (when asked) then the user's
    double sample_every = 0.01;            ///< [sqrt(d/g)]
    double from = 0;                       ///< [sqrt(d/g)] after the opening
};

struct Observers {
    RegionObserver region_stats;
    RegionObserver order_parameter;
    observe::Director director = observe::Director::flow;
    bool coarse_grain = false;
    observe::CoarseGrainDef cg{};
    double cg_sample_every = 0.01;  ///< [sqrt(d/g)]
    double cg_from = 0;
};

struct Outputs {
    bool discharge_csv = true;
    double timeseries_every = 0.1;  ///< [sqrt(d/g)]
    double dump_every = 0;          ///< [sqrt(d/g)]; 0: no dumps
    double checkpoint_every = 10;   ///< [sqrt(d/g)]; 0: only at the end and on a signal
    bool fields = true;             ///< fields.csv and fields.vti (with coarse_grain)
};

struct Scene {
    Geometry geometry;
    Particles particles;
    contact::HistoryParams law{};
    double dt = 1e-4;
    Phases phases;
    Observers observers;
    Outputs outputs;
    int threads = 1;
    nlohmann::json echo;  ///< the scene with every default filled in
    /// The memory a run may take [bytes] (memory_estimate() must stay below
    /// it); 0: this machine's (machine_memory()). Not part of the scene.
    double memory_limit = 0;

    /// A time in steps of dt (every interval of a scene is a whole number of steps).
    std::int64_t steps(double t) const { return static_cast<std::int64_t>(std::llround(t / dt)); }
};

namespace detail {

using grainflow::detail::cat;

inline std::size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
            diag = up;
        }
    }
    return row[b.size()];
}

/// The known name nearest to `key` by edit distance (ties: the first).
inline std::string nearest(std::string_view key, const std::vector<std::string>& known) {
    std::string best;
    std::size_t d = std::numeric_limits<std::size_t>::max();
    for (const auto& k : known) {
        const std::size_t e = edit_distance(key, k);
        if (e < d) {
            d = e;
            best = k;
        }
    }
    return best;
}

inline std::string type_name(const nlohmann::json& j) {
    if (j.is_number()) return "a number " + j.dump();
    if (j.is_string()) return "a string " + j.dump();
    if (j.is_boolean()) return std::string("a boolean ") + (j.get<bool>() ? "true" : "false");
    if (j.is_array()) return "an array";
    if (j.is_object()) return "an object";
    return "null";
}

/// A range of numbers: [lo, hi] with either end open.
struct Range {
    double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
    bool lo_open = false, hi_open = false;
    bool contains(double x) const {
        return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
    }
    std::string text() const {
        const bool lo_inf = std::isinf(lo), hi_inf = std::isinf(hi);
        if (lo_inf && hi_inf) return "finite";
        if (hi_inf) return grainflow::detail::cat(lo_open ? "> " : ">= ", lo);
        if (lo_inf) return grainflow::detail::cat(hi_open ? "< " : "<= ", hi);
        return grainflow::detail::cat("in ", lo_open ? "(" : "[", lo, ", ", hi, hi_open ? ")" : "]");
    }
};
inline Range positive() { return {0, std::numeric_limits<double>::infinity(), true, false}; }
inline Range non_negative() { return {0, std::numeric_limits<double>::infinity(), false, false}; }

/// One JSON object of the scene: its key path, the keys read from it (every
/// other key is an error naming the nearest known one), and its echo.
class Obj {
public:
    Obj(const nlohmann::json* j, std::string path, nlohmann::json& echo) : j_(j), path_(std::move(path)), echo_(echo) {
        if (j_ && !j_->is_object()) fail(path_, "expected an object, got " + type_name(*j_));
        if (!echo_.is_object()) echo_ = nlohmann::json::object();
    }
    const std::string& path() const { return path_; }
    std::string at(std::string_view key) const { return path_.empty() ? std::string(key) : path_ + "." + std::string(key); }

    /// "where: what", or "where = value: ..." when `what` starts with the value.
    [[noreturn]] static void fail(const std::string& where, const std::string& what) {
        throw SceneError(where + (what.rfind("= ", 0) == 0 ? " " : ": ") + what);
    }

    /// The value of `key`, or null when absent (the key becomes known).
    const nlohmann::json* raw(std::string_view key) {
        known_.emplace_back(key);
        if (!j_) return nullptr;
        const auto it = j_->find(std::string(key));
        return it == j_->end() ? nullptr : &*it;
    }
    bool has(std::string_view key) const { return j_ && j_->contains(std::string(key)); }

    double number(std::string_view key, double def, Range r = {}) {
        const nlohmann::json* v = raw(key);
        double x = def;
        if (v) {
            if (!v->is_number()) fail(at(key), "expected a number, got " + type_name(*v));
            x = v->get<double>();
            if (!std::isfinite(x) || !r.contains(x))
                fail(at(key), grainflow::detail::cat("= ", v->dump(), ": must be ", r.text()));
        }
        echo_[std::string(key)] = x;
        return x;
    }
    std::int64_t integer(std::string_view key, std::int64_t def, std::int64_t lo, std::int64_t hi) {
        const nlohmann::json* v = raw(key);
        std::int64_t x = def;
        if (v) {
            if (!v->is_number()) fail(at(key), "expected a whole number, got " + type_name(*v));
            const double d = v->get<double>();
            if (!v->is_number_integer() && d != std::floor(d))
                fail(at(key), grainflow::detail::cat("= ", v->dump(), ": must be a whole number"));
            // whole numbers compared as integers: 2^53 + 1 is 2^53 as a double
            const bool in = v->is_number_unsigned() ? v->get<std::uint64_t>() <= static_cast<std::uint64_t>(hi) &&
                                                          (lo <= 0 || v->get<std::uint64_t>() >= static_cast<std::uint64_t>(lo))
                            : v->is_number_integer() ? v->get<std::int64_t>() >= lo && v->get<std::int64_t>() <= hi
                                                     : d >= static_cast<double>(lo) && d <= static_cast<double>(hi);
            if (!in) fail(at(key), grainflow::detail::cat("= ", v->dump(), ": must be in [", lo, ", ", hi, "]"));
            x = v->is_number_unsigned() ? static_cast<std::int64_t>(v->get<std::uint64_t>())
                                        : (v->is_number_integer() ? v->get<std::int64_t>()
                                                                  : static_cast<std::int64_t>(d));
        }
        echo_[std::string(key)] = x;
        return x;
    }
    bool boolean(std::string_view key, bool def) {
        const nlohmann::json* v = raw(key);
        bool x = def;
        if (v) {
            if (!v->is_boolean()) fail(at(key), "expected true or false, got " + type_name(*v));
            x = v->get<bool>();
        }
        echo_[std::string(key)] = x;
        return x;
    }
    std::string string(std::string_view key, std::string def) {
        const nlohmann::json* v = raw(key);
        std::string x = std::move(def);
        if (v) {
            if (!v->is_string()) fail(at(key), "expected a string, got " + type_name(*v));
            x = v->get<std::string>();
        }
        echo_[std::string(key)] = x;
        return x;
    }
    /// One of `options`; another name is an error listing them (and the nearest).
    std::string choice(std::string_view key, std::string def, const std::vector<std::string>& options) {
        const std::string x = string(key, std::move(def));
        if (std::find(options.begin(), options.end(), x) == options.end()) {
            std::string list;
            for (const auto& o : options) list += (list.empty() ? "" : ", ") + o;
            fail(at(key), "= \"" + x + "\": must be one of " + list + " (did you mean '" + nearest(x, options) + "'?)");
        }
        return x;
    }
    /// A number, or the string "auto" (then `def` is used and "auto" echoed).
    double number_or_auto(std::string_view key, double def, Range r, bool& given) {
        const nlohmann::json* v = raw(key);
        given = false;
        if (v && v->is_string() && v->get<std::string>() == "auto") v = nullptr;
        if (!v) {
            echo_[std::string(key)] = "auto";
            return def;
        }
        given = true;
        return number(key, def, r);
    }
    Obj object(std::string_view key) {
        const nlohmann::json* v = raw(key);
        return Obj(v, at(key), echo_[std::string(key)]);
    }
    nlohmann::json& echo() { return echo_; }

    /// Every key of the object that was not read is unknown: an error naming the nearest known one.
    void finish() const {
        if (!j_) return;
        for (const auto& [k, v] : j_->items()) {
            if (std::find(known_.begin(), known_.end(), k) != known_.end()) continue;
            fail(at(k), "unknown key (did you mean '" + nearest(k, known_) + "'?)");
        }
    }

private:
    const nlohmann::json* j_;
    std::string path_;
    nlohmann::json& echo_;
    std::vector<std::string> known_;
};

/// Runs `f`; a grainflow::error from the library becomes a SceneError with `path` in front.
template <class F>
auto at_path(const std::string& path, F&& f) -> decltype(f()) {
    try {
        return f();
    } catch (const SceneError&) {
        throw;
    } catch (const error& e) {
        throw SceneError(path + ": " + e.what());
    }
}

/// The user's rectangles of a region observer: [{"name", "x0", "x1", "y0", "y1", "bins", "axis"}].
/// `first` regions (the study's) come before them: a name already taken is refused.
inline std::vector<observe::Region> user_regions(Obj& o, const std::vector<observe::Region>& first = {}) {
    std::vector<observe::Region> out;
    const nlohmann::json* v = o.raw("regions");
    nlohmann::json echo = nlohmann::json::array();
    if (v) {
        if (!v->is_array()) Obj::fail(o.at("regions"), "expected an array of rectangles, got " + type_name(*v));
        if (v->size() > 10000)  // (validate_regions compares every pair of names)
            Obj::fail(o.at("regions"), grainflow::detail::cat("= an array of ", v->size(), " rectangles: at most 10000"));
        for (std::size_t k = 0; k < v->size(); ++k) {
            nlohmann::json e;
            Obj r(&(*v)[k], grainflow::detail::cat(o.at("regions"), '[', k, ']'), e);
            observe::Region reg;
            reg.name = r.string("name", grainflow::detail::cat("region", k));
            if (reg.name.empty()) Obj::fail(r.at("name"), "= \"\": a region needs a name (its key in summary.json)");
            reg.x0 = r.number("x0", 0);
            reg.x1 = r.number("x1", 0);
            reg.y0 = r.number("y0", 0);
            reg.y1 = r.number("y1", 0);
            for (const char* c : {"x0", "x1", "y0", "y1"})
                if (!r.has(c)) Obj::fail(r.at(c), "missing (a rectangle needs x0, x1, y0 and y1)");
            if (reg.x1 <= reg.x0) Obj::fail(r.at("x1"), grainflow::detail::cat("= ", reg.x1, ": must exceed x0 = ", reg.x0));
            if (reg.y1 <= reg.y0) Obj::fail(r.at("y1"), grainflow::detail::cat("= ", reg.y1, ": must exceed y0 = ", reg.y0));
            reg.profile.axis = r.choice("axis", "y", {"x", "y"}) == "x" ? observe::Axis::x : observe::Axis::y;
            reg.profile.bins = static_cast<int>(r.integer("bins", 10, 1, 100000));
            reg.profile.origin = r.number("origin", 0);
            reg.profile.scale = r.number("scale", 1, positive());
            r.finish();
            for (std::size_t i = 0; i < first.size(); ++i)
                if (first[i].name == reg.name)
                    Obj::fail(r.at("name"), grainflow::detail::cat("= \"", reg.name, "\": the name of the study's region ",
                                                                   first[i].name, " (set study_regions false, or rename it)"));
            for (std::size_t i = 0; i < out.size(); ++i)
                if (out[i].name == reg.name)
                    Obj::fail(r.at("name"), grainflow::detail::cat("= \"", reg.name, "\": the name of ", o.at("regions"), '[',
                                                                   i, "] (each region's name is its key in summary.json)"));
            out.push_back(reg);
            echo.push_back(e);
        }
    }
    o.echo()["regions"] = echo;
    return out;
}

inline nlohmann::json region_json(const observe::Region& r) {
    return {{"name", r.name}, {"x0", r.x0}, {"x1", r.x1}, {"y0", r.y0}, {"y1", r.y1},
            {"axis", std::string(observe::to_string(r.profile.axis))}, {"bins", r.profile.bins},
            {"origin", r.profile.origin}, {"scale", r.profile.scale}};
}

/// The deepest nesting of objects and arrays a scene may have (its own keys
/// go 5 deep; a "$comment" holds free text): deeper is refused before the
/// document is copied, since copying and printing a JSON value recurse.
inline constexpr std::size_t max_depth = 64;
/// The largest scene file read [bytes] (a scene of 1000 regions is 200 kB):
/// /dev/zero or a binary file is refused, not read until memory runs out.
inline constexpr std::size_t max_file_bytes = std::size_t{16} << 20;

/// A SAX handler that builds the document (as nlohmann's DOM parser does)
/// and refuses what that parser takes silently or fails on: a key given
/// twice in one object (the last would win), nesting deeper than max_depth.
/// Its first error is kept with the key path it was found at.
class SceneSax {
public:
    using json = nlohmann::json;
    json root;
    std::string error;          ///< the first problem ("" if none)
    std::string where;          ///< a key problem: the key path it is at ("" for a parse error)
    std::size_t error_pos = 0;  ///< a parse error: the byte count read

    bool null() { return value(json(nullptr)); }
    bool boolean(bool v) { return value(json(v)); }
    bool number_integer(json::number_integer_t v) { return value(json(v)); }
    bool number_unsigned(json::number_unsigned_t v) { return value(json(v)); }
    bool number_float(json::number_float_t v, const json::string_t&) { return value(json(v)); }
    bool string(json::string_t& v) { return value(json(v)); }
    bool binary(json::binary_t& v) { return value(json(v)); }
    bool start_object(std::size_t) { return open(json::object()); }
    bool start_array(std::size_t) { return open(json::array()); }
    bool end_object() { return close(); }
    bool end_array() { return close(); }
    bool key(json::string_t& k) {
        if (stack_.back()->contains(k)) {
            key_ = k;
            return fail(path_of(k), "duplicate key (the object gives it twice; a scene gives each key once)");
        }
        key_ = k;
        return true;
    }
    bool parse_error(std::size_t pos, const std::string&, const nlohmann::json::exception& e) {
        error_pos = pos;
        error = e.what();
        return false;
    }
    /// The key path of `leaf` inside the open containers ("geometry.W", "regions[2]").
    std::string path_of(const std::string& leaf) const {
        std::string p;
        for (const auto& s : path_) p += s;
        if (!stack_.empty() && stack_.back()->is_object()) p += (p.empty() ? "" : ".") + leaf;
        if (!stack_.empty() && stack_.back()->is_array())
            p += grainflow::detail::cat('[', stack_.back()->size(), ']');
        return p.empty() ? std::string("(the scene)") : p;
    }

private:
    bool fail(std::string at, std::string what) {
        where = std::move(at);
        error = std::move(what);
        return false;
    }
    json* put(json&& v) {
        if (stack_.empty()) {
            root = std::move(v);
            return &root;
        }
        json& top = *stack_.back();
        if (top.is_array()) {
            top.push_back(std::move(v));
            return &top.back();
        }
        json& slot = top[key_];
        slot = std::move(v);
        return &slot;
    }
    bool value(json&& v) {
        put(std::move(v));
        return true;
    }
    bool open(json&& v) {
        if (stack_.size() >= max_depth)
            return fail(path_of(key_), grainflow::detail::cat("nested more than ", max_depth,
                                                              " levels deep (objects and arrays)"));
        const std::string seg = stack_.empty()            ? std::string()
                                : stack_.back()->is_array() ? grainflow::detail::cat('[', stack_.back()->size(), ']')
                                : path_.empty() || path_.back().empty() ? key_
                                                                         : "." + key_;
        stack_.push_back(put(std::move(v)));
        path_.push_back(seg);
        return true;
    }
    bool close() {
        stack_.pop_back();
        path_.pop_back();
        return true;
    }
    std::vector<json*> stack_;
    std::vector<std::string> path_;
    std::string key_;
};

/// Line and column (from 1) of byte `pos` of `text`.
inline std::pair<std::size_t, std::size_t> line_column(const std::string& text, std::size_t pos) {
    pos = std::min(pos, text.size());
    std::size_t line = 1, col = 1;
    for (std::size_t k = 0; k < pos; ++k) {
        if (text[k] == '\n') {
            ++line;
            col = 1;
        } else {
            ++col;
        }
    }
    return {line, col};
}

}  // namespace detail

// ---- the silo and the fill of a scene ---------------------------------------------

inline boundary::LateralOrifice::Def lateral_def(const Geometry& g) {
    boundary::LateralOrifice::Def d;
    d.half_width = g.half_width;
    d.wall_height = g.wall_height;
    d.width = g.W;
    d.bottom = g.bottom;
    d.right_wall = g.right_wall;
    return d;
}
inline boundary::BaseOrifices::Def base_def(const Geometry& g) {
    return boundary::BaseOrifices::two_orifices(g.W, g.L, g.half_width, g.wall_height);
}
inline boundary::Hopper::Def hopper_def(const Geometry& g) {
    boundary::Hopper::Def d;
    d.half_width = g.half_width;
    d.wall_height = g.wall_height;
    d.width = g.W;
    d.half_angle = g.half_angle;
    return d;
}

/// The bottom of the fill region: the base, or the top of a hopper's inclined walls.
inline double fill_bottom(const Scene& sc) {
    if (sc.geometry.silo != Silo::hopper) return 0.0;
    Geometry g = sc.geometry;
    g.wall_height = 1e300;  // only the junction's height is wanted
    return boundary::Hopper(hopper_def(g)).junction_height();
}

/// The fill of a scene (FillDef): N bodies, X_db dumbbells, in the region
/// across the silo from fill_bottom() up by the loose fill's height.
inline fill::FillDef fill_def(const Scene& sc) {
    fill::FillDef f;
    f.count = sc.particles.N;
    f.dumbbell_fraction = sc.particles.X_db;
    f.seed = sc.particles.seed;
    f.method = sc.particles.fill;
    f.sizes = sc.particles.sizes;
    const double y0 = fill_bottom(sc);
    f.region = {-sc.geometry.half_width, sc.geometry.half_width, y0, y0 + sc.particles.loose_height};
    return f;
}

/// Whether the scene runs the disc-only code (shape::Disc): no dumbbells.
inline bool discs_only(const Scene& sc) { return sc.particles.X_db == 0; }

// ---- resources ----------------------------------------------------------------------

/// This machine's physical memory [bytes] (sysconf; 0 if it cannot be read).
inline double machine_memory() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
    return pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : 0.0;
}

/// One part of a run's memory: the key that decides it, what it is, its bytes.
struct MemoryItem {
    std::string key;
    std::string what;
    double bytes = 0;
};

/// Bytes per unit of what a run holds at its peak (the checkpoint and the
/// outputs built in memory included), from the allocations counted in
/// tests/scene/scene.cpp ("memory_estimate_covers_what_is_allocated"):
namespace memory {
/// a body's circle: its arrays, the neighbour list and contact records of a
/// settled bed, and the checkpoint's copy (a loose fill holds 300 to 370)
inline constexpr double per_circle = 1000;
/// a velocity-profile bin of a region: its accumulator (80), its two JSON
/// copies in the summary (1750 each) and their text (630)
inline constexpr double per_bin = 4500;
/// a region's sample of RegionStats (15 doubles), kept for the block errors, and the checkpoint's two copies
inline constexpr double per_region_sample = 3 * 120;
/// a coarse-graining point beyond the constructor's arrays: the checkpoint's
/// three copies of its 25 accumulators (save_state), the 27 components of
/// fields() and their text in fields.csv (about 22 characters each)
inline constexpr double per_point_fields = 27 * 8 + 27 * 22;
/// a row of the time series: 5 doubles, its text and the checkpoint's copies
inline constexpr double per_series_row = 200;
}  // namespace memory

/// What a run of `sc` allocates at its peak, by the key that decides each
/// part; `cg` the coarse-graining grid (nullptr: sc's, if it has one).
inline std::vector<MemoryItem> memory_estimate(const Scene& sc, const observe::CoarseGrainDef* cg = nullptr) {
    using grainflow::detail::cat;
    std::vector<MemoryItem> out;
    const auto& p = sc.particles;
    const double circles = static_cast<double>(p.N) * (1 + p.X_db);
    out.push_back({"particles.N", cat(p.N, " bodies"), circles * memory::per_circle});
    const double total = static_cast<double>(sc.steps(sc.phases.discharge_time));
    out.push_back({"outputs.timeseries_every", "the time series",
                   (total / std::max(1.0, static_cast<double>(sc.steps(sc.outputs.timeseries_every))) + 1) *
                       memory::per_series_row});
    const auto regions = [&](const RegionObserver& ro, const char* name, bool series) {
        if (!ro.enabled) return;
        double bins = 0;
        for (const auto& r : ro.regions) bins += r.profile.bins;
        out.push_back({cat("observers.", name, ".regions"), cat(ro.regions.size(), " regions of ", bins, " bins"),
                       bins * memory::per_bin});
        if (series) {
            const double every = std::max(1.0, static_cast<double>(sc.steps(ro.sample_every)));
            const double samples = std::max(0.0, total - static_cast<double>(sc.steps(ro.from))) / every + 1;
            out.push_back({cat("observers.", name, ".sample_every"),
                           cat(samples, " samples of ", ro.regions.size(), " regions"),
                           samples * static_cast<double>(ro.regions.size()) * memory::per_region_sample});
        }
    };
    regions(sc.observers.region_stats, "region_stats", true);
    regions(sc.observers.order_parameter, "order_parameter", false);
    if (!cg && sc.observers.coarse_grain) cg = &sc.observers.cg;
    if (cg) {
        const auto [nx, ny] = observe::CoarseGrain::grid_points(*cg);
        out.push_back({"observers.coarse_grain.spacing", cat("the coarse-graining grid of ", nx, " x ", ny, " points"),
                       observe::CoarseGrain::storage_bytes(*cg) + 3 * observe::CoarseGrain::accumulator_bytes(*cg) +
                           nx * ny * memory::per_point_fields});
    }
    return out;
}

namespace detail {
/// memory_estimate() against sc.memory_limit (or this machine's memory): a
/// SceneError naming the largest part's key, and every part, if it cannot fit.
inline void check_memory(const Scene& sc, const observe::CoarseGrainDef* cg = nullptr) {
    using grainflow::detail::cat;
    const double limit = sc.memory_limit > 0 ? sc.memory_limit : machine_memory();
    if (!(limit > 0)) return;  // unknown: nothing to compare with
    const auto items = memory_estimate(sc, cg);
    double sum = 0;
    const MemoryItem* big = &items.front();
    for (const auto& i : items) {
        sum += i.bytes;
        if (i.bytes > big->bytes) big = &i;
    }
    if (sum <= limit) return;
    const auto gb = [](double b) { return cat(std::round(b / 1e7) / 100, " GB"); };
    std::string parts;
    for (const auto& i : items)
        if (i.bytes >= 0.01 * sum) parts += cat(parts.empty() ? "" : "; ", i.key, ": ", i.what, ", ", gb(i.bytes));
    // the key's value as the echo holds it (none for the regions, an array)
    const auto ptr = nlohmann::json::json_pointer("/" + [&] {
        std::string k = big->key;
        for (auto& c : k)
            if (c == '.') c = '/';
        return k;
    }());
    const std::string value = sc.echo.contains(ptr) && !sc.echo.at(ptr).is_array() ? " = " + sc.echo.at(ptr).dump() : "";
    throw SceneError(cat(big->key, value, ": the run would need an estimated ", gb(sum), " of memory (", parts,
                         "), more than ", sc.memory_limit > 0 ? "the limit's " : "this machine's ", gb(limit)));
}
}  // namespace detail

// ---- reading ----------------------------------------------------------------------

namespace detail {

/// An interval below dt (a relative 1e-9 below it: the same double written
/// another way): steps() would round [dt/2, dt) up to one step.
inline bool shorter_than_a_step(const Scene& sc, double t) { return t < sc.dt * (1 - 1e-9); }

/// The samples an observer takes every `every` from `from` to the end of the
/// discharge: the multiples of steps(every) in [max(1, steps(from)), steps(time)].
inline std::int64_t samples_in(const Scene& sc, double every, double from) {
    const std::int64_t e = std::max<std::int64_t>(1, sc.steps(every));
    const std::int64_t first = std::max<std::int64_t>(1, sc.steps(from)), last = sc.steps(sc.phases.discharge_time);
    return last < first ? 0 : last / e - (first + e - 1) / e + 1;
}

/// A rectangle of an observer that does not meet the silo's interior
/// [-half_width, half_width] x [0, wall_height] sees no body: an error.
inline void inside_the_silo(const Scene& sc, const std::string& what, double x0, double x1, double y0, double y1) {
    const double hw = sc.geometry.half_width, top = sc.geometry.wall_height;
    if (x1 <= -hw || x0 >= hw || y1 <= 0 || y0 >= top)
        throw error(cat(what, " (x ", x0, " to ", x1, ", y ", y0, " to ", y1, ") lies outside the silo (x ", -hw, " to ",
                        hw, ", y 0 to ", top, "): it sees no body"));
}

inline void read_geometry(Obj o, Scene& sc) {
    Geometry& g = sc.geometry;
    const std::string silo = o.choice("silo", "lateral", {"lateral", "base_orifices", "hopper"});
    g.silo = silo == "lateral" ? Silo::lateral : silo == "base_orifices" ? Silo::base_orifices : Silo::hopper;
    // the study's silos as defaults: lateral W 25 in +-50, two orifices W 20 L 10 in +-75
    const double hw = g.silo == Silo::lateral ? 50 : g.silo == Silo::base_orifices ? 75 : 20;
    const double W = g.silo == Silo::lateral ? 25 : g.silo == Silo::base_orifices ? 20 : 8;
    g.half_width = o.number("half_width", hw, positive());
    g.W = o.number("W", W, positive());
    g.wall_height = o.number_or_auto("wall_height", 0, positive(), g.wall_height_given);
    if (g.silo == Silo::lateral) {
        g.bottom = o.number("bottom", 3.5, non_negative());
        g.right_wall = o.choice("side", "right", {"left", "right"}) == "right";
    }
    if (g.silo == Silo::base_orifices) {
        g.L = o.number("L", 10, non_negative());
        if (0.5 * g.L + g.W > g.half_width)
            Obj::fail(o.at("W"), cat("= ", g.W, " with L = ", g.L, ": the orifices [-L/2 - W, -L/2] and [L/2, L/2 + W] "
                                     "reach x = +-", 0.5 * g.L + g.W, ", wider than the base (half_width = ",
                                     g.half_width, ")"));
    }
    if (g.silo == Silo::hopper) {
        g.half_angle = o.number("half_angle", 30, {0, 90, true, true});
        if (g.W >= 2 * g.half_width)
            Obj::fail(o.at("W"), cat("= ", g.W, ": the orifice is not narrower than the hopper (2 half_width = ",
                                     2 * g.half_width, ")"));
    }
    o.finish();
}

inline void read_particles(Obj o, Scene& sc) {
    Particles& p = sc.particles;
    p.N = static_cast<std::size_t>(o.integer("N", 15000, 1, 10000000));
    p.X_db = o.number("X_db", 0.5, {0, 1});
    p.seed = static_cast<std::uint64_t>(o.integer("seed", 1, 1, std::int64_t{1} << 53));
    p.fill = o.choice("fill", "random", {"random", "lattice"}) == "random" ? fill::Method::random
                                                                           : fill::Method::lattice;
    p.fill_phi = o.number("fill_phi", fill::default_area_fraction, {0, fill::max_area_fraction, true, false});
    Obj s = o.object("sizes");
    const std::string dist = s.choice("distribution", "mono", {"mono", "uniform", "gaussian"});
    p.sizes.kind = dist == "mono"      ? fill::SizeDistribution::Kind::mono
                   : dist == "uniform" ? fill::SizeDistribution::Kind::uniform
                                       : fill::SizeDistribution::Kind::gaussian;
    p.sizes.spread = s.number("spread", 0, non_negative());
    p.sizes.cutoff = s.number("cutoff", 2, {fill::SizeDistribution::min_cutoff, std::numeric_limits<double>::infinity()});
    // a key that the distribution does not use is a mistake, not a default
    if (dist == "mono" && p.sizes.spread != 0)
        Obj::fail(s.at("spread"), cat("= ", p.sizes.spread, ": particles.sizes.distribution is \"mono\" (every body "
                                      "of scale 1): a spread needs \"uniform\" or \"gaussian\""));
    if (dist != "gaussian" && p.sizes.cutoff != 2)  // (the echo holds the default 2 for every distribution)
        Obj::fail(s.at("cutoff"), cat("= ", p.sizes.cutoff, ": only a \"gaussian\" distribution has a cutoff "
                                      "(particles.sizes.distribution is \"", dist, "\")"));
    s.finish();
    // the smallest scale at least 0.1 (SizeDistribution::validate), said with the keys that make it
    if (dist == "uniform" && 1 - p.sizes.spread < 0.1)
        Obj::fail(s.at("spread"), cat("= ", p.sizes.spread, ": the smallest scale 1 - spread = ", 1 - p.sizes.spread,
                                      " is below 0.1"));
    if (dist == "gaussian" && 1 - p.sizes.cutoff * p.sizes.spread < 0.1)
        Obj::fail(s.at("spread"), cat("= ", p.sizes.spread, " with cutoff = ", p.sizes.cutoff,
                                      ": the smallest scale 1 - cutoff spread = ", 1 - p.sizes.cutoff * p.sizes.spread,
                                      " is below 0.1"));
    at_path(s.path(), [&] { p.sizes.validate(); });
    if (!p.sizes.mono() && p.X_db > 0)
        Obj::fail(s.at("distribution"), cat("= \"", dist, "\": polydisperse fills are of discs only (one-circle "
                                            "bodies); particles.X_db is ", p.X_db));
    if (!p.sizes.mono() && p.fill == fill::Method::lattice)
        Obj::fail(s.at("distribution"), cat("= \"", dist, "\": polydisperse fills need particles.fill = \"random\""));
    o.finish();
}

inline void read_contact(Obj o, Scene& sc) {
    o.choice("law", "hertz_history", {"hertz_history"});
    contact::HistoryParams& p = sc.law;
    p.k_n = o.number("k_n", p.k_n, positive());
    p.k_t = o.number("k_t", p.k_t, non_negative());
    p.gamma_n = o.number("gamma_n", p.gamma_n, non_negative());
    p.gamma_t = o.number("gamma_t", p.gamma_t, non_negative());
    p.mu = o.number("mu", p.mu, non_negative());
    p.limit_damping = o.boolean("limit_damping", p.limit_damping);
    o.finish();
}

inline void read_phases(Obj o, Scene& sc) {
    Phases& ph = sc.phases;
    {
        Obj s = o.object("settle");
        // at most 1e-2 M g d: the fall ends at 10 x threshold, and above 0.1 M g d
        // (the energy of a fall of 0.1 d) bodies still falling pass for settled
        ph.settle_threshold = s.number("threshold", 1e-4, {0, 1e-2, true, false});
        ph.fill_dt = s.number("fill_dt", 2e-4, {0, 1e-2, true, false});
        ph.settle_max_time = s.number("max_time", 400, positive());
        ph.cache = s.string("cache", "runs/beds");
        s.finish();
    }
    {
        Obj d = o.object("discharge");
        ph.discharge_time = d.number("time", 20, {5, 1e6});
        bool given = false;
        ph.fit_from = d.number_or_auto("fit_from", -1, non_negative(), given);
        if (given && ph.fit_from >= ph.discharge_time)
            Obj::fail(d.at("fit_from"), cat("= ", ph.fit_from, ": must be before the end of the discharge "
                                            "(phases.discharge.time = ", ph.discharge_time, ")"));
        ph.fit_blocks = static_cast<int>(d.integer("fit_blocks", 5, 2, 50));
        // each block of the fit window at least half a time unit (the time a
        // body takes to fall 1/8 d from rest): a flowing orifice puts events
        // in it; 50 blocks over 0.01 fit noise (Q = -7e-24)
        const double from = given ? ph.fit_from : std::max(2.0, 0.2 * ph.discharge_time);
        if ((ph.discharge_time - from) / ph.fit_blocks < 0.5)
            Obj::fail(d.at(given ? "fit_from" : "fit_blocks"),
                      cat("= ", given ? ph.fit_from : ph.fit_blocks, ": the fit window (from ", from, " to ",
                          ph.discharge_time, ") gives its ", ph.fit_blocks, " blocks ",
                          (ph.discharge_time - from) / ph.fit_blocks,
                          " time units each, fewer than 0.5: too short to hold discharge events (an earlier "
                          "fit_from, fewer fit_blocks or a longer phases.discharge.time)"));
        ph.drift_sigmas = d.number("drift_sigmas", 2, positive());
        Obj r = d.object("reinsertion");
        ph.reinsertion.speed_factor = r.number("speed_factor", 0, non_negative());
        ph.reinsertion.gap = r.number("gap", 2, non_negative());
        ph.reinsertion.band_height = r.number("band_height", 4, positive());
        r.finish();
        d.finish();
    }
    o.finish();
    // the region and field observers start where the flow-rate fit does (the transient skipped)
    ph.observe_from = ph.fit_from >= 0 ? ph.fit_from : std::max(2.0, 0.2 * ph.discharge_time);
}

/// The regions of a region observer: the study's for the silo (when asked) and the user's.
template <class Study>
void read_region_observer(Obj& o, Scene& sc, RegionObserver& ro, bool study_default, Study study) {
    ro.enabled = true;
    const bool use_study = o.boolean("study_regions", study_default);
    ro.regions.clear();
    if (use_study) {
        if (sc.geometry.silo == Silo::hopper)
            Obj::fail(o.at("study_regions"), "= true: the study defines no regions for a hopper (give regions)");
        ro.regions = at_path(o.at("study_regions") + " = true", study);
    }
    const std::size_t n_study = ro.regions.size();
    for (auto& r : user_regions(o, ro.regions)) ro.regions.push_back(r);
    if (ro.regions.empty())
        Obj::fail(o.at("regions"), "= []: no regions (study_regions is false): give regions or set study_regions");
    at_path(o.path(), [&] { observe::validate_regions(ro.regions, "regions"); });
    ro.sample_every = o.number("sample_every", 0.01, positive());
    ro.from = o.number("from", sc.phases.observe_from, non_negative());
    if (ro.from >= sc.phases.discharge_time)
        Obj::fail(o.at("from"), cat("= ", ro.from, ": must be before the end of the discharge (phases.discharge.time = ",
                                    sc.phases.discharge_time, ")"));
    if (shorter_than_a_step(sc, ro.sample_every))
        Obj::fail(o.at("sample_every"), cat("= ", ro.sample_every, ": shorter than one time step (dt = ", sc.dt, ")"));
    if (samples_in(sc, ro.sample_every, ro.from) < 1)
        Obj::fail(o.at("sample_every"), cat("= ", ro.sample_every, ": no sample between from = ", ro.from,
                                            " and the end of the discharge (phases.discharge.time = ",
                                            sc.phases.discharge_time, ")"));
    for (std::size_t k = 0; k < ro.regions.size(); ++k) {
        const auto& r = ro.regions[k];
        at_path(k < n_study ? o.at("study_regions") + " = true" : cat(o.at("regions"), '[', k - n_study, ']'),
                [&] { inside_the_silo(sc, "region '" + r.name + "'", r.x0, r.x1, r.y0, r.y1); });
    }
    // the echo lists every region, the study's resolved: read again, it is the same scene
    nlohmann::json all = nlohmann::json::array();
    for (const auto& r : ro.regions) all.push_back(region_json(r));
    o.echo()["study_regions"] = false;
    o.echo()["regions"] = all;
}

inline void read_observers(Obj o, Scene& sc) {
    Observers& ob = sc.observers;
    const Geometry& g = sc.geometry;
    auto study = [&g](bool order) {
        return [&g, order]() -> std::vector<observe::Region> {
            if (g.silo == Silo::lateral) {
                const boundary::LateralOrifice silo(lateral_def(g));
                return order ? observe::order_parameter_regions(silo) : observe::study_regions(silo);
            }
            if (order) throw error("the study's order-parameter regions (A, B, C) are of the lateral silo");
            return observe::study_regions(boundary::BaseOrifices(base_def(g)));
        };
    };
    if (o.has("region_stats")) {
        Obj rs = o.object("region_stats");
        read_region_observer(rs, sc, ob.region_stats, g.silo != Silo::hopper, study(false));
        rs.finish();
    } else {
        o.raw("region_stats");
    }
    if (o.has("order_parameter")) {
        if (sc.particles.X_db == 0)
            Obj::fail(o.at("order_parameter"), "the order parameter is of dumbbells; particles.X_db is 0");
        Obj op = o.object("order_parameter");
        read_region_observer(op, sc, ob.order_parameter, g.silo == Silo::lateral, study(true));
        const std::string d = op.choice("director", "flow", {"flow", "mean_flow", "fixed", "nematic"});
        ob.director = d == "flow"        ? observe::Director::flow
                      : d == "mean_flow" ? observe::Director::mean_flow
                      : d == "fixed"     ? observe::Director::fixed
                                         : observe::Director::nematic;
        op.finish();
    } else {
        o.raw("order_parameter");
    }
    if (o.has("coarse_grain")) {
        Obj c = o.object("coarse_grain");
        ob.coarse_grain = true;
        observe::CoarseGrainDef d = g.silo == Silo::base_orifices ? observe::CoarseGrainDef::two_orifice_study()
                                                                  : observe::CoarseGrainDef::lateral_study();
        const bool study_silo = (g.silo == Silo::lateral && g.half_width == 50 && g.right_wall) ||
                                (g.silo == Silo::base_orifices && g.half_width == 75);
        if (!study_silo) {  // the grid across the silo, 1.5 from the walls, up to the lower 40 % of the loose fill
            d.x0 = -g.half_width + 1.5;
            d.x1 = g.half_width - 1.5;
            d.y0 = 1.5;
            d.y1 = std::max(d.y0 + 1, std::min(148.5, std::floor(0.4 * sc.particles.loose_height) + 0.5));
        }
        d.x0 = c.number("x0", d.x0);
        d.x1 = c.number("x1", d.x1);
        d.y0 = c.number("y0", d.y0);
        d.y1 = c.number("y1", d.y1);
        d.spacing = c.number("spacing", d.spacing, positive());
        d.width = c.number("width", d.width, positive());
        d.cut = c.number("cut", d.cut, {0, 6, true, false});
        d.phi_min = c.number("phi_min", d.phi_min, {0, 0.999});
        d.contact_stress = c.boolean("contact_stress", d.contact_stress);
        ob.cg_sample_every = c.number("sample_every", 0.01, positive());
        ob.cg_from = c.number("from", sc.phases.observe_from, non_negative());
        if (ob.cg_from >= sc.phases.discharge_time)
            Obj::fail(c.at("from"), cat("= ", ob.cg_from, ": must be before the end of the discharge "
                                        "(phases.discharge.time = ", sc.phases.discharge_time, ")"));
        if (shorter_than_a_step(sc, ob.cg_sample_every))
            Obj::fail(c.at("sample_every"), cat("= ", ob.cg_sample_every, ": shorter than one time step (dt = ", sc.dt, ")"));
        if (samples_in(sc, ob.cg_sample_every, ob.cg_from) < 1)
            Obj::fail(c.at("sample_every"), cat("= ", ob.cg_sample_every, ": no frame between from = ", ob.cg_from,
                                                " and the end of the discharge (phases.discharge.time = ",
                                                sc.phases.discharge_time, "): no fields"));
        d.sample_every = sc.steps(ob.cg_sample_every);
        if (d.x1 <= d.x0) Obj::fail(c.at("x1"), cat("= ", d.x1, ": must exceed x0 = ", d.x0));
        if (d.y1 <= d.y0) Obj::fail(c.at("y1"), cat("= ", d.y1, ": must exceed y0 = ", d.y0));
        at_path(c.path(), [&] { inside_the_silo(sc, "the grid", d.x0, d.x1, d.y0, d.y1); });
        // a kernel narrower than half the spacing sees a body between the grid's
        // points at below exp(-2) of its peak (1e-9: at none); one wider than
        // the silo's half width spreads every body over the whole silo (phi -> 0)
        if (d.width < 0.5 * d.spacing)
            Obj::fail(c.at("width"), cat("= ", d.width, ": narrower than half the grid spacing (spacing = ", d.spacing,
                                         "): bodies between the points are not seen"));
        if (d.width > g.half_width)
            Obj::fail(c.at("width"), cat("= ", d.width, ": wider than the silo's half width (geometry.half_width = ",
                                         g.half_width, "): every field is a blur of the whole silo"));
        // the grid's memory before the probe allocates it (spacing 0.0028: 9.7e7 points, 33 GB)
        check_memory(sc, &d);
        at_path(c.path(), [&] { observe::CoarseGrain probe(observe::CoarseGrainDef{d}); (void)probe; });
        ob.cg = d;
        c.finish();
    } else {
        o.raw("coarse_grain");
    }
    o.finish();
}

inline void read_outputs(Obj o, Scene& sc) {
    Outputs& out = sc.outputs;
    out.discharge_csv = o.boolean("discharge_csv", true);
    out.timeseries_every = o.number("timeseries_every", 0.1, positive());
    out.dump_every = o.number("dump_every", 0, non_negative());
    out.checkpoint_every = o.number("checkpoint_every", 10, non_negative());
    out.fields = o.boolean("fields", true);
    for (const auto& [key, t] : {std::pair<const char*, double>{"timeseries_every", out.timeseries_every},
                                 {"dump_every", out.dump_every}, {"checkpoint_every", out.checkpoint_every}})
        if (t > 0 && shorter_than_a_step(sc, t))
            Obj::fail(o.at(key), cat("= ", t, ": shorter than one time step (dt = ", sc.dt, ")"));
    o.finish();
}

/// The consistency of the whole: the fill fits, the orifice fits the wall,
/// the library's own checks of the silo (with the largest circle).
inline void check_scene(Scene& sc) {
    Geometry& g = sc.geometry;
    Particles& p = sc.particles;
    const double width = 2 * g.half_width;
    // the loose fill's height: the random fill's region at fill_phi, or the lattice's exact height
    p.loose_height = at_path("particles.N", [&] {
        if (discs_only(sc)) {
            const shape::Disc disc;
            return p.fill == fill::Method::random ? fill::region_height(disc, width, p.N, 0.0, p.fill_phi)
                                                  : fill::lattice_height(disc, width, p.N, 0.0);
        }
        const shape::Mixture mix;
        return p.fill == fill::Method::random ? fill::region_height(mix, width, p.N, p.X_db, p.fill_phi)
                                              : fill::lattice_height(mix, width, p.N, p.X_db);
    });
    if (!p.sizes.mono()) p.loose_height *= p.sizes.mean_square() * p.sizes.max_scale();  // room for the larger discs
    {
        // a region lower than one body places none (fill::place's "does not fit in the fill region")
        const double body = 2 * (discs_only(sc) ? std::numbers::sqrt2 / 2 : 1.0) * p.sizes.max_scale();
        if (p.loose_height < body)
            throw SceneError(cat("geometry.half_width = ", g.half_width, ": the loose fill of ", p.N,
                                 " bodies across the silo is ", p.loose_height, " high, lower than one body (", body,
                                 "): a narrower silo or more bodies"));
    }
    const double y0 = fill_bottom(sc);
    if (!g.wall_height_given) {
        // the walls 10 above the loose fill, whatever the orifice: one settled bed serves a sweep over W or L
        g.wall_height = y0 + p.loose_height + 10;
    } else if (y0 + p.loose_height >= g.wall_height) {
        throw SceneError(cat("particles.N = ", p.N, ": the loose fill (", fill::to_string(p.fill),
                             p.fill == fill::Method::random ? cat(" at fill_phi ", p.fill_phi) : std::string(),
                             ") reaches y = ", y0 + p.loose_height, ", above the walls (geometry.wall_height = ",
                             g.wall_height, "); fewer bodies, a wider silo or higher walls"));
    }
    sc.echo["geometry"]["wall_height"] = g.wall_height;
    if (g.silo == Silo::lateral && g.bottom + g.W > g.wall_height)
        throw SceneError(cat("geometry.W = ", g.W, " with bottom = ", g.bottom, ": the orifice top (bottom + W = ",
                             g.bottom + g.W, ") is above the wall top (geometry.wall_height = ", g.wall_height, ")"));
    // the largest circle (shape/shape.hpp): a disc's diameter is sqrt 2, a dumbbell's circles' 1
    const double largest = (p.X_db < 1 ? std::numbers::sqrt2 : 1.0) * (p.sizes.mono() ? 1.0 : p.sizes.max_scale());
    // the library's checks below (validate(largest)) with the keys in front: the
    // opening (base_orifices with L = 0: one of 2W) and the silo wider than a circle
    const bool one_opening = g.silo == Silo::base_orifices && g.L == 0;
    if ((one_opening ? 2 * g.W : g.W) <= largest)
        throw SceneError(cat("geometry.W = ", g.W, one_opening ? cat(" with L = 0 (one opening of 2W = ", 2 * g.W, ")")
                                                               : std::string(),
                             ": the orifice must be wider than the largest circle diameter (", largest,
                             p.X_db < 1 ? ": the discs" : ": the dumbbells' circles", ")"));
    if (width <= largest)
        throw SceneError(cat("geometry.half_width = ", g.half_width, ": the silo (2 half_width = ", width,
                             ") cannot hold the largest circle (diameter ", largest, ")"));
    at_path("geometry", [&] {
        switch (g.silo) {
            case Silo::lateral: boundary::LateralOrifice(lateral_def(g)).validate(largest); break;
            case Silo::base_orifices: boundary::BaseOrifices(base_def(g)).validate(largest); break;
            case Silo::hopper: boundary::Hopper(hopper_def(g)).validate(largest); break;
        }
    });
    if (g.silo == Silo::hopper) {
        // reinsertion spreads bodies over the whole width: the settled bed must fill
        // the cone and reach the vertical walls (at most the densest packing of discs);
        // every body has area pi/2 (a disc sqrt 2 across, a dumbbell's two circles of 1)
        const double cone = (g.W + 2 * g.half_width) / 2 * y0;
        const double area = static_cast<double>(p.N) * (std::numbers::pi / 2) * p.sizes.mean_square();
        if (area / (std::numbers::pi / (2 * std::sqrt(3.0))) <= cone)
            throw SceneError(cat("particles.N = ", p.N, ": too few bodies to fill the hopper's cone (area ", cone,
                                 " below y = ", y0, "); reinsertion needs the bed to reach above it"));
    }
    at_path("phases.discharge.reinsertion", [&] { sc.phases.reinsertion.validate(); });
    {
        // the band starts gap above the settled bed's top, which is at least
        // the bodies' area over the width at the densest packing of discs
        const auto& r = sc.phases.reinsertion;
        // (every body has area pi/2: a disc of diameter sqrt 2, a dumbbell of two circles of diameter 1)
        const double area = static_cast<double>(p.N) * (std::numbers::pi / 2) * p.sizes.mean_square();
        const double lowest_top = std::max(y0, area / (width * std::numbers::pi / (2 * std::sqrt(3.0))));
        if (lowest_top + r.gap + r.band_height > g.wall_height)
            throw SceneError(cat("phases.discharge.reinsertion.gap = ", r.gap, ": the reinsertion band (gap ", r.gap,
                                 " + band_height ", r.band_height, " above the settled bed, whose top is at least ",
                                 lowest_top, ") reaches above the walls (geometry.wall_height = ", g.wall_height, ")"));
    }
}

}  // namespace detail

/// Reads a scene from JSON text; `source` names it in messages (a file name).
inline Scene read(const std::string& text, const std::string& source = "scene", double memory_limit = 0) {
    using namespace detail;
    // a NUL byte ends nlohmann's input: what follows it would be ignored
    if (const auto nul = text.find('\0'); nul != std::string::npos) {
        const auto [line, col] = line_column(text, nul);
        throw SceneError(grainflow::detail::cat(source, ':', line, ':', col,
                                                ": a NUL byte: a scene is JSON text (is this a scene file?)"));
    }
    SceneSax sax;
    if (!nlohmann::json::sax_parse(text, &sax)) {
        if (!sax.where.empty()) throw SceneError(sax.where + ": " + sax.error);
        // nlohmann gives the byte count read when the error was found: the
        // last character of the rejected token (from 1); a number beyond the
        // doubles (1e400) is nlohmann's out_of_range 406, also with its place
        const auto [line, col] = line_column(text, sax.error_pos > 0 ? sax.error_pos - 1 : 0);
        const std::string& what = sax.error;
        const auto cut = what.find("syntax error");
        const auto big = what.find("number overflow");
        throw SceneError(grainflow::detail::cat(
            source, ':', line, ':', col, ": malformed JSON: ",
            cut != std::string::npos ? what.substr(cut)
            : big != std::string::npos ? what.substr(big) + " (beyond the largest double, 1.8e308)"
                                       : what));
    }
    nlohmann::json j = std::move(sax.root);
    if (!j.is_object()) throw SceneError(source + ": a scene is a JSON object, got " + type_name(j));
    Scene sc;
    sc.memory_limit = memory_limit;
    sc.echo = nlohmann::json::object();
    Obj root(&j, "", sc.echo);
    // order: what later checks depend on first (dt before the intervals; the fill before the regions)
    sc.dt = root.number("dt", 1e-4, {0, 1e-2, true, false});
    sc.threads = static_cast<int>(root.integer("threads", 1, 1, 1024));
    read_geometry(root.object("geometry"), sc);
    read_particles(root.object("particles"), sc);
    read_contact(root.object("contact"), sc);
    read_phases(root.object("phases"), sc);
    check_scene(sc);
    read_observers(root.object("observers"), sc);
    read_outputs(root.object("outputs"), sc);
    root.raw("$comment");  // free text, kept in the echo
    if (j.contains("$comment")) sc.echo["$comment"] = j["$comment"];
    root.finish();
    check_memory(sc);
    return sc;
}

/// Reads a scene file; a file that cannot be read is a SceneError naming it.
inline Scene read_file(const std::string& path) {
    std::ifstream is(path, std::ios::binary);
    if (!is) throw SceneError("cannot open the scene file '" + path + "'");
    // at most max_file_bytes + 1 (to know it is larger): /dev/zero is finite here;
    // read in blocks, not into a buffer of that size (16 MiB zeroed for every scene)
    std::string text;
    char block[1 << 16];
    while (is && text.size() <= detail::max_file_bytes) {
        is.read(block, static_cast<std::streamsize>(std::min(sizeof block, detail::max_file_bytes + 1 - text.size())));
        text.append(block, static_cast<std::size_t>(is.gcount()));
    }
    if (text.size() > detail::max_file_bytes)
        throw SceneError(grainflow::detail::cat("the scene file '", path, "' is larger than ",
                                                detail::max_file_bytes >> 20, " MiB: not a scene"));
    return read(text, path);
}

}  // namespace grainflow::scene
