#pragma once
// The checkpoint file format and its safe reading (the state a Simulation
// writes into it is io/simulation_payload.hpp's write_payload / read_payload).
//
// A file: 8 bytes of magic ("GRAINFL5"), the payload's size in bytes
// (uint64), its FNV-1a 64 checksum (uint64), the payload. Native endianness,
// the same build. check_file() checks the magic, the size and the checksum
// before anything is read; Reader reads the payload from memory and bounds
// every size by the bytes left before allocating, so a corrupt file is a
// grainflow::error naming what is wrong, never std::bad_alloc or a crash.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <ios>
#include <ostream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "../error.hpp"
#include "../neighbor/verlet_list.hpp"
#include "atomic_file.hpp"

namespace grainflow::io {

/// FNV-1a 64-bit hash (the checkpoint checksum: any changed byte changes it
/// but with probability 2^-64).
inline std::uint64_t fnv1a64(std::string_view bytes) {
    std::uint64_t h = 14695981039346656037ull;
    for (const char c : bytes) {
        h ^= static_cast<unsigned char>(c);
        h *= 1099511628211ull;
    }
    return h;
}

inline constexpr char magic[8] = {'G', 'R', 'A', 'I', 'N', 'F', 'L', '5'};
/// Format 4: the same payload with wall contact keys circle key * 8 + wall id.
inline constexpr char magic_v4[8] = {'G', 'R', 'A', 'I', 'N', 'F', 'L', '4'};
inline constexpr std::size_t header_size = 8 + 8 + 8;  // magic, payload size, checksum

/// The payload of a checkpoint file, after checking its header, size and checksum.
inline std::string_view check_file(const std::string& file, const std::string& path) {
    const bool grainflow_file = file.size() >= 8 && file.compare(0, 7, "GRAINFL") == 0;
    require(grainflow_file, "'", path, "' is not a grainflow checkpoint");
    require(file.compare(0, 8, magic, 8) == 0 || file.compare(0, 8, magic_v4, 8) == 0, "checkpoint '", path,
            "' is of format ", file[7], ", which this version (format ", magic[7],
            ", with a checksum and the scene's parameters) does not read: delete it (a cached settled bed "
            "is then made again)");
    require(file.size() >= header_size, "checkpoint '", path, "' is truncated: ", file.size(),
            " bytes, shorter than its header");
    std::uint64_t n = 0, sum = 0;
    std::memcpy(&n, file.data() + 8, sizeof n);
    std::memcpy(&sum, file.data() + 16, sizeof sum);
    const std::uint64_t have = file.size() - header_size;
    require(n <= have, "checkpoint '", path, "' is truncated: its header announces ", n,
            " bytes of content, the file holds ", have);
    require(n == have, "checkpoint '", path, "' is corrupt: its header announces ", n,
            " bytes of content, the file holds ", have);
    const std::string_view payload(file.data() + header_size, n);
    const std::uint64_t actual = fnv1a64(payload);
    require(actual == sum, "checkpoint '", path, "' is corrupt: the checksum of its content is ", actual,
            ", its header says ", sum);
    return payload;
}

template <class T>
inline void put(std::ostream& os, const T& v) {
    os.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
inline void put(std::string& os, const T& v) {
    os.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <class T>
inline void put_vec(std::string& os, const std::vector<T>& v) {
    put(os, static_cast<std::uint64_t>(v.size()));
    if (!v.empty()) os.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}
inline void put_str(std::string& os, std::string_view s) {
    put(os, static_cast<std::uint64_t>(s.size()));
    os.append(s.data(), s.size());
}

/// Reads the payload from memory; every size is bounded by the bytes left
/// before anything is allocated, so a corrupt size is an error, not bad_alloc.
struct Reader {
    const char* p;
    std::size_t left;
    const std::string& path;
    int format;  ///< 4 or 5

    template <class T>
    void get(T& v) {
        require(left >= sizeof(T), "checkpoint '", path, "' is corrupt: it ends inside a value");
        std::memcpy(&v, p, sizeof(T));
        p += sizeof(T);
        left -= sizeof(T);
    }
    template <class T>
    void get_vec(std::vector<T>& v) {
        std::uint64_t n = 0;
        get(n);
        require(n <= left / sizeof(T), "checkpoint '", path, "' is corrupt: an array of ", n, " entries of ",
                sizeof(T), " bytes, with ", left, " bytes left");
        v.resize(static_cast<std::size_t>(n));
        if (n) std::memcpy(v.data(), p, static_cast<std::size_t>(n) * sizeof(T));
        p += n * sizeof(T);
        left -= static_cast<std::size_t>(n) * sizeof(T);
    }
    std::string get_str() {
        std::uint64_t n = 0;
        get(n);
        require(n <= left && n < 4096, "checkpoint '", path, "' is corrupt: a name of ", n, " bytes, with ", left,
                " bytes left");
        std::string s(p, static_cast<std::size_t>(n));
        p += n;
        left -= static_cast<std::size_t>(n);
        return s;
    }
};

template <int H>
inline void put_list(std::string& os, const neighbor::ContactList<H>& l) {
    put_vec(os, l.a);
    put_vec(os, l.b);
    put_vec(os, l.key);
    for (const auto& col : l.history) put_vec(os, col);
}
template <int H>
inline void get_list(Reader& r, neighbor::ContactList<H>& l) {
    r.get_vec(l.a);
    r.get_vec(l.b);
    r.get_vec(l.key);
    for (auto& col : l.history) r.get_vec(col);
    const std::size_t n = l.a.size();
    require(l.b.size() == n && l.key.size() == n, "checkpoint '", r.path, "' has an inconsistent contact list");
    for (const auto& col : l.history) {
        require(col.size() == n, "checkpoint '", r.path, "' has an inconsistent contact history");
        for (double h : col)
            require(std::isfinite(h), "checkpoint '", r.path, "' has a non-finite contact history");
    }
    l.reset_scratch();
}

/// A checkpoint file of `payload` (format 5: magic, size, checksum, payload),
/// whole or absent: written to a temporary name, then renamed (atomic_file.hpp).
inline void write_checkpoint(const std::string& path, const std::string& payload) {
    std::ostringstream os(std::ios::binary);
    os.write(magic, sizeof magic);
    put(os, static_cast<std::uint64_t>(payload.size()));
    put(os, fnv1a64(payload));
    os.write(payload.data(), static_cast<std::streamsize>(payload.size()));
    write_file_atomic(path, os.str());
}

/// The bytes of a checkpoint file, whole (check_file checks them).
inline std::string read_checkpoint_file(const std::string& path) {
    std::ifstream is(path, std::ios::binary | std::ios::ate);
    require(static_cast<bool>(is), "cannot open checkpoint file '", path, "'");
    const std::streamoff size = is.tellg();
    require(size >= 0, "cannot read checkpoint file '", path, "'");
    std::string file(static_cast<std::size_t>(size), '\0');
    is.seekg(0);
    is.read(file.data(), static_cast<std::streamsize>(file.size()));
    require(static_cast<bool>(is), "reading checkpoint file '", path, "' failed");
    return file;
}

}  // namespace grainflow::io
