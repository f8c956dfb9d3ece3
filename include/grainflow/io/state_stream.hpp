#pragma once
// Observer state as bytes: observers that accumulate (RegionStats,
// OrderParameter, CoarseGrain) write their sums with save_state(StateWriter&)
// and read them back with restore_state(io::Reader&) (io/checkpoint.hpp), so
// that a run checkpointed and resumed continues them bit for bit.
// Simulation::load() resets observers to their construction state; a program
// that resumes restores them after the load (apps/grainflow.cpp).
// Native endianness, the same build, like the checkpoint.
#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "checkpoint.hpp"

namespace grainflow::io {

struct StateWriter {
    std::string bytes;
    template <class T>
    void put(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        io::put(bytes, v);
    }
    template <class T>
    void put_vec(const std::vector<T>& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        io::put_vec(bytes, v);
    }
};

/// Reads a count written by StateWriter::put(std::uint64_t) and checks it
/// against the count the reader expects (the observer's definition).
template <class Reader>
void expect_count(Reader& r, std::uint64_t expected, const char* what) {
    std::uint64_t n = 0;
    r.get(n);
    require(n == expected, "checkpoint '", r.path, "': the saved ", what, " has ", n, " entries, this run has ",
            expected);
}

}  // namespace grainflow::io
