#pragma once
// Reading a scene's JSON (scene.hpp): every value by its key path, checked
// against its type and range, an unknown key named with the nearest known
// one (detail::Obj); the library's own errors given the key path in front
// (detail::at_path); the document parsed with a key given twice, nesting
// too deep and a NUL byte refused (detail::SceneSax), and line:column for
// malformed JSON (detail::line_column).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "../error.hpp"
#include "definition.hpp"

namespace grainflow::scene {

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

}  // namespace grainflow::scene
