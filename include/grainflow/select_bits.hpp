#pragma once
// select_bits(c, a, b): c ? a : b for doubles, by the bits, with no branch.
#include <bit>
#include <cstdint>

namespace grainflow {

/// c ? a : b by the bits: integer masks, no branch. A `?:` of doubles becomes a
/// branch in GCC's code, into which it sinks the operations whose result only
/// that branch uses; the vectoriser must then if-convert them, which it will
/// not do for an operation that may trap (a division, a square root, any
/// arithmetic under the default -ftrapping-math) unless the CPU has masked
/// operations (AVX-512). Selecting the bits keeps every operation unconditional,
/// so that the pair loops vectorise for AVX2 and NEON with the compiler's
/// default flags (docs/architecture.md, "SIMD: one source per kernel"); the
/// result is the selected operand's bits, as `?:` gives.
inline double select_bits(bool c, double a, double b) {
    const std::uint64_t m = std::uint64_t{0} - static_cast<std::uint64_t>(c);
    return std::bit_cast<double>((std::bit_cast<std::uint64_t>(a) & m) | (std::bit_cast<std::uint64_t>(b) & ~m));
}

}  // namespace grainflow
