#pragma once
// Files that are whole or absent: every writer in grainflow writes to a
// temporary name beside the target ("<path>.partial") and renames it over the
// target only after the last byte is written and the stream closed. A crash or
// a kill mid-write leaves at most a ".partial" file, never a truncated file
// under the real name (docs/pitfalls.md, "A file that looks whole but is not").
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "../error.hpp"

namespace grainflow::io {

/// Writes `bytes` to `path` atomically (same directory temporary + rename).
/// A file that cannot be written is a grainflow::error naming it; the
/// temporary is removed then.
inline void write_file_atomic(const std::string& path, std::string_view bytes) {
    const std::string tmp = path + ".partial";
    {
        std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
        require(static_cast<bool>(os), "cannot open '", tmp, "' for writing");
        os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        os.close();
        if (!os) {
            std::remove(tmp.c_str());
            throw error(detail::cat("writing '", path, "' failed (disk full?)"));
        }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
        std::remove(tmp.c_str());
        throw error(detail::cat("cannot rename '", tmp, "' to '", path, "': ", ec.message()));
    }
}

}  // namespace grainflow::io
