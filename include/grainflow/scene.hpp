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
//
// The parts (include/grainflow/scene/): definition.hpp (the Scene, its
// defaults, the silo and fill it makes), json_reader.hpp (values by key path,
// the parser's refusals), sections.hpp (each section read and checked),
// check.hpp (the whole), memory.hpp (the estimate of a run's memory).
#include <algorithm>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "error.hpp"
#include "scene/check.hpp"
#include "scene/definition.hpp"
#include "scene/json_reader.hpp"
#include "scene/memory.hpp"
#include "scene/sections.hpp"

namespace grainflow::scene {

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
