#pragma once
// Named SIMD primitives over 8 doubles, one implementation per instruction
// set, so that each vector kernel (detail/circle_rows.hpp, the
// coarse-graining's observe/cg_vector.hpp) is written once over them
// (docs/architecture.md, "SIMD: one source per kernel").
//
// V8 is 8 doubles, a circle row or 8 pairs' lanes: one zmm with AVX-512, two
// ymm with AVX2, four q registers with NEON, an array without SIMD. V4 is 4
// doubles, a force row. mask8 holds one bit a lane (bit q: lane q). Every
// operation is lane by lane what its name says (IEEE add, sub, mul, FMA where
// the name says fma), so a kernel gives the same bits on every backend
// wherever it uses only these; the data movers (transposes, compress,
// expand) move bits.
//
// The backend is chosen at compile time from the compiler's target (the
// user's -march): GRAINFLOW_SIMD is
//   3  AVX-512 F, VL and DQ (x86-64-v4, Zen 4/5, Intel server since Skylake-SP)
//   2  AVX2 and FMA (x86-64-v3: Haswell and later, Zen 1 and later)
//   1  NEON on aarch64 (Apple silicon, Graviton, Ampere, ...)
//   0  none: plain loops that the compiler may vectorise
// GRAINFLOW_NO_AVX512 leaves AVX-512 out (AVX2 where the target has it: the
// tests run the AVX2 backend on an AVX-512 machine this way);
// GRAINFLOW_NO_SIMD takes the plain loops (the tests' reference builds).
#include <array>
#include <cstddef>
#include <cstdint>

#if defined(GRAINFLOW_NO_SIMD)
#define GRAINFLOW_SIMD 0
#elif defined(__AVX512F__) && defined(__AVX512VL__) && defined(__AVX512DQ__) && !defined(GRAINFLOW_NO_AVX512)
#define GRAINFLOW_SIMD 3
#elif defined(__AVX2__) && defined(__FMA__)
#define GRAINFLOW_SIMD 2
#elif defined(__aarch64__) && defined(__ARM_NEON)
#define GRAINFLOW_SIMD 1
#else
#define GRAINFLOW_SIMD 0
#endif

#if GRAINFLOW_SIMD >= 2
#include <immintrin.h>
#elif GRAINFLOW_SIMD == 1
#include <arm_neon.h>
#endif

// GRAINFLOW_SIMD_LAMBDA_INLINE: the same for a lambda (after its parameters)
#if defined(__GNUC__)
#define GRAINFLOW_SIMD_INLINE [[gnu::always_inline]] inline
#define GRAINFLOW_SIMD_LAMBDA_INLINE __attribute__((always_inline))
#else
#define GRAINFLOW_SIMD_INLINE inline
#define GRAINFLOW_SIMD_LAMBDA_INLINE
#endif

// GCC 12's AVX-512 unpack, shuffle and masked intrinsics start from
// _mm512_undefined_pd(), which -Wmaybe-uninitialized reports once inlined (a
// known false positive); the pragma is popped at the end of this header and
// pushed again by the kernels' headers that inline these.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

namespace grainflow::detail::simd {

/// The backend's name, as the benchmarks print it.
inline constexpr const char* name = GRAINFLOW_SIMD == 3   ? "avx512"
                                    : GRAINFLOW_SIMD == 2 ? "avx2"
                                    : GRAINFLOW_SIMD == 1 ? "neon"
                                                          : "scalar";

/// Whether a masked load or store costs what a whole one does (AVX-512's mask
/// registers): if not, a loop takes its whole vectors unmasked and masks only
/// its last, partial one (AVX2's vmaskmov stores, NEON's lane-by-lane ones).
inline constexpr bool masked_memory_is_cheap = GRAINFLOW_SIMD == 3;

/// One bit a lane of a V8 (bit q: lane q).
using mask8 = unsigned;

GRAINFLOW_SIMD_INLINE unsigned popcount(mask8 m) { return static_cast<unsigned>(__builtin_popcount(m & 0xffu)); }

/// The first min(k, 8) lanes (none for k <= 0): a loop's last, partial vector.
GRAINFLOW_SIMD_INLINE mask8 lanes_below(std::ptrdiff_t k) {
    if (k >= 8) return 0xffu;
    return k <= 0 ? 0u : (1u << k) - 1u;
}

// ---- the AVX2 backend's permutation tables (4-bit lane indices, packed) ----
namespace tables {
/// The int32 lane pairs (2 i, 2 i + 1) that move 4 doubles between each set
/// lane l of m and its rank k among the set lanes, packed a nibble a lane:
/// compress, slot k takes lane l; expand, lane l takes slot k.
constexpr std::uint32_t rank_moves4(unsigned m, bool expand) {
    std::uint32_t r = 0;
    unsigned k = 0;
    for (unsigned l = 0; l < 4; ++l)
        if ((m >> l) & 1u) {
            const unsigned to = expand ? l : k, from = expand ? k : l;
            r |= (2u * from) << (8u * to) | (2u * from + 1u) << (8u * to + 4u);
            ++k;
        }
    return r;
}
/// compress of 4 doubles: nibbles 2k, 2k + 1 = the int32 lanes of the k-th set lane
constexpr std::uint32_t compress4(unsigned m) { return rank_moves4(m, false); }
/// expand of 4 doubles: lane i (set) takes the double popcount(m below i)
constexpr std::uint32_t expand4(unsigned m) { return rank_moves4(m, true); }
/// compress of 8 lane indices: nibble k = the k-th set lane
constexpr std::uint32_t index8(unsigned m) {
    std::uint32_t r = 0;
    unsigned k = 0;
    for (unsigned l = 0; l < 8; ++l)
        if ((m >> l) & 1u) r |= l << (4u * k++);
    return r;
}
template <std::size_t N, std::uint32_t (*F)(unsigned)>
constexpr std::array<std::uint32_t, N> make() {
    std::array<std::uint32_t, N> t{};
    for (unsigned m = 0; m < N; ++m) t[m] = F(m);
    return t;
}
inline constexpr std::array<std::uint32_t, 16> compress4_table = make<16, compress4>();
inline constexpr std::array<std::uint32_t, 16> expand4_table = make<16, expand4>();
inline constexpr std::array<std::uint32_t, 256> index8_table = make<256, index8>();
/// compress4_table's nibbles unpacked: the 8 int32 lane indices of each mask,
/// one aligned vector that vpermps reads straight from memory (no broadcast
/// and shift on the path from the mask to the store)
struct alignas(32) Lanes8 {
    std::int32_t i[8];
};
constexpr std::array<Lanes8, 16> make_compress4_lanes() {
    std::array<Lanes8, 16> t{};
    for (unsigned m = 0; m < 16; ++m)
        for (unsigned q = 0; q < 8; ++q) t[m].i[q] = static_cast<std::int32_t>((compress4(m) >> (4u * q)) & 0xfu);
    return t;
}
inline constexpr std::array<Lanes8, 16> compress4_lanes = make_compress4_lanes();
}  // namespace tables

#if GRAINFLOW_SIMD == 3
// =========================== AVX-512 ========================================
struct V8 {
    __m512d v;
};
struct V4 {
    __m256d v;
};
GRAINFLOW_SIMD_INLINE V8 load(const double* p) { return {_mm512_load_pd(p)}; }
GRAINFLOW_SIMD_INLINE V8 loadu(const double* p) { return {_mm512_loadu_pd(p)}; }
GRAINFLOW_SIMD_INLINE void store(double* p, V8 a) { _mm512_store_pd(p, a.v); }
GRAINFLOW_SIMD_INLINE void storeu(double* p, V8 a) { _mm512_storeu_pd(p, a.v); }
GRAINFLOW_SIMD_INLINE V8 zero() { return {_mm512_setzero_pd()}; }
GRAINFLOW_SIMD_INLINE V8 set1(double x) { return {_mm512_set1_pd(x)}; }
GRAINFLOW_SIMD_INLINE V8 add(V8 a, V8 b) { return {_mm512_add_pd(a.v, b.v)}; }
GRAINFLOW_SIMD_INLINE V8 sub(V8 a, V8 b) { return {_mm512_sub_pd(a.v, b.v)}; }
GRAINFLOW_SIMD_INLINE V8 mul(V8 a, V8 b) { return {_mm512_mul_pd(a.v, b.v)}; }
/// lanes of M: a + b; the others: src's
template <unsigned M>
GRAINFLOW_SIMD_INLINE V8 add_lanes(V8 src, V8 a, V8 b) {
    return {_mm512_mask_add_pd(src.v, static_cast<__mmask8>(M), a.v, b.v)};
}
GRAINFLOW_SIMD_INLINE mask8 lt(V8 a, V8 b) { return _mm512_cmp_pd_mask(a.v, b.v, _CMP_LT_OQ); }

/// In-place transpose of an 8 x 8 block held as 8 rows.
GRAINFLOW_SIMD_INLINE void transpose8(V8 (&r)[8]) {
    const __m512d t0 = _mm512_unpacklo_pd(r[0].v, r[1].v), t1 = _mm512_unpackhi_pd(r[0].v, r[1].v);
    const __m512d t2 = _mm512_unpacklo_pd(r[2].v, r[3].v), t3 = _mm512_unpackhi_pd(r[2].v, r[3].v);
    const __m512d t4 = _mm512_unpacklo_pd(r[4].v, r[5].v), t5 = _mm512_unpackhi_pd(r[4].v, r[5].v);
    const __m512d t6 = _mm512_unpacklo_pd(r[6].v, r[7].v), t7 = _mm512_unpackhi_pd(r[6].v, r[7].v);
    // 128-bit lanes 0 and 2 (0x88), 1 and 3 (0xDD) of each operand
    const __m512d u0 = _mm512_shuffle_f64x2(t0, t2, 0x88), u1 = _mm512_shuffle_f64x2(t0, t2, 0xDD);
    const __m512d u2 = _mm512_shuffle_f64x2(t1, t3, 0x88), u3 = _mm512_shuffle_f64x2(t1, t3, 0xDD);
    const __m512d u4 = _mm512_shuffle_f64x2(t4, t6, 0x88), u5 = _mm512_shuffle_f64x2(t4, t6, 0xDD);
    const __m512d u6 = _mm512_shuffle_f64x2(t5, t7, 0x88), u7 = _mm512_shuffle_f64x2(t5, t7, 0xDD);
    r[0].v = _mm512_shuffle_f64x2(u0, u4, 0x88);
    r[4].v = _mm512_shuffle_f64x2(u0, u4, 0xDD);
    r[2].v = _mm512_shuffle_f64x2(u1, u5, 0x88);
    r[6].v = _mm512_shuffle_f64x2(u1, u5, 0xDD);
    r[1].v = _mm512_shuffle_f64x2(u2, u6, 0x88);
    r[5].v = _mm512_shuffle_f64x2(u2, u6, 0xDD);
    r[3].v = _mm512_shuffle_f64x2(u3, u7, 0x88);
    r[7].v = _mm512_shuffle_f64x2(u3, u7, 0xDD);
}

/// The lanes of m, in order, to dst[0 .. popcount(m) - 1]; dst[popcount(m)
/// .. 7] are written with unspecified values (the caller leaves 8 of slack).
/// In a register and stored whole: the compressing store to memory is
/// microcoded on Zen 4 and 5.
GRAINFLOW_SIMD_INLINE void compress_store(mask8 m, V8 a, double* dst) {
    _mm512_storeu_pd(dst, _mm512_maskz_compress_pd(static_cast<__mmask8>(m), a.v));
}
/// base + q for the lanes q of m, in order, to dst (8 written, as compress_store)
GRAINFLOW_SIMD_INLINE void compress_index(mask8 m, std::int32_t base, std::int32_t* dst) {
    const __m256i place = _mm256_add_epi32(_mm256_set1_epi32(base), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), _mm256_maskz_compress_epi32(static_cast<__mmask8>(m), place));
}
/// The inverse: lane q of m takes src[popcount(m below q)], the others +0
/// (reads src[0 .. 7]).
GRAINFLOW_SIMD_INLINE V8 expand_load(mask8 m, const double* src) {
    return {_mm512_maskz_expand_pd(static_cast<__mmask8>(m), _mm512_loadu_pd(src))};
}

/// Rows (a_q, b_q, c_q, 0) of the 8 lanes q to rows[q] (32-byte aligned).
GRAINFLOW_SIMD_INLINE void cols_to_rows4(V8 a, V8 b, V8 c, double (*rows)[4]) {
    const __m512d z = _mm512_setzero_pd();
    const __m512d t0 = _mm512_unpacklo_pd(a.v, b.v), t1 = _mm512_unpackhi_pd(a.v, b.v);  // lanes 0 2 4 6, 1 3 5 7
    const __m512d t2 = _mm512_unpacklo_pd(c.v, z), t3 = _mm512_unpackhi_pd(c.v, z);
    const __m512d u0 = _mm512_shuffle_f64x2(t0, t2, 0x44), u1 = _mm512_shuffle_f64x2(t0, t2, 0xEE);
    const __m512d u2 = _mm512_shuffle_f64x2(t1, t3, 0x44), u3 = _mm512_shuffle_f64x2(t1, t3, 0xEE);
    const __m512d r02 = _mm512_shuffle_f64x2(u0, u0, 0xD8), r46 = _mm512_shuffle_f64x2(u1, u1, 0xD8);
    const __m512d r13 = _mm512_shuffle_f64x2(u2, u2, 0xD8), r57 = _mm512_shuffle_f64x2(u3, u3, 0xD8);
    _mm256_store_pd(rows[0], _mm512_castpd512_pd256(r02));
    _mm256_store_pd(rows[1], _mm512_castpd512_pd256(r13));
    _mm256_store_pd(rows[2], _mm512_extractf64x4_pd(r02, 1));
    _mm256_store_pd(rows[3], _mm512_extractf64x4_pd(r13, 1));
    _mm256_store_pd(rows[4], _mm512_castpd512_pd256(r46));
    _mm256_store_pd(rows[5], _mm512_castpd512_pd256(r57));
    _mm256_store_pd(rows[6], _mm512_extractf64x4_pd(r46, 1));
    _mm256_store_pd(rows[7], _mm512_extractf64x4_pd(r57, 1));
}
/// The inverse for 8 consecutive rows of 4 at r (unaligned): a, b, c = lanes
/// 0, 1, 2 of the rows.
GRAINFLOW_SIMD_INLINE void rows4_to_cols(const double* r, V8& a, V8& b, V8& c) {
    const __m512i lo_xy = _mm512_set_epi64(13, 9, 5, 1, 12, 8, 4, 0);  // lane 0 of 4 rows, then lane 1
    const __m512i lo_t = _mm512_set_epi64(15, 11, 7, 3, 14, 10, 6, 2);  // lane 2 of 4 rows, then lane 3
    const __m512d a0 = _mm512_loadu_pd(r), a1 = _mm512_loadu_pd(r + 8);
    const __m512d a2 = _mm512_loadu_pd(r + 16), a3 = _mm512_loadu_pd(r + 24);
    const __m512d p01 = _mm512_permutex2var_pd(a0, lo_xy, a1), p23 = _mm512_permutex2var_pd(a2, lo_xy, a3);
    const __m512d q01 = _mm512_permutex2var_pd(a0, lo_t, a1), q23 = _mm512_permutex2var_pd(a2, lo_t, a3);
    a.v = _mm512_shuffle_f64x2(p01, p23, 0x44);
    b.v = _mm512_shuffle_f64x2(p01, p23, 0xEE);
    c.v = _mm512_shuffle_f64x2(q01, q23, 0x44);
}

GRAINFLOW_SIMD_INLINE V4 load4(const double* p) { return {_mm256_load_pd(p)}; }
GRAINFLOW_SIMD_INLINE void store4(double* p, V4 a) { _mm256_store_pd(p, a.v); }
GRAINFLOW_SIMD_INLINE void storeu4(double* p, V4 a) { _mm256_storeu_pd(p, a.v); }
GRAINFLOW_SIMD_INLINE V4 add4(V4 a, V4 b) { return {_mm256_add_pd(a.v, b.v)}; }


// ---- arithmetic and masks of the coarse-graining's kernels ----
/// A lane mask held as the backend holds compare results.
struct M8 {
    __mmask8 k;
};
GRAINFLOW_SIMD_INLINE V8 fmadd(V8 a, V8 b, V8 c) { return {_mm512_fmadd_pd(a.v, b.v, c.v)}; }   // a b + c, fused
GRAINFLOW_SIMD_INLINE V8 fnmadd(V8 a, V8 b, V8 c) { return {_mm512_fnmadd_pd(a.v, b.v, c.v)}; }  // c - a b, fused
GRAINFLOW_SIMD_INLINE V8 fmsub(V8 a, V8 b, V8 c) { return {_mm512_fmsub_pd(a.v, b.v, c.v)}; }   // a b - c, fused
/// a < b ? a : b, lane by lane (x86's minpd: b where either is NaN or both are zeros)
GRAINFLOW_SIMD_INLINE V8 min(V8 a, V8 b) { return {_mm512_min_pd(a.v, b.v)}; }
/// a > b ? a : b (x86's maxpd)
GRAINFLOW_SIMD_INLINE V8 max(V8 a, V8 b) { return {_mm512_max_pd(a.v, b.v)}; }
GRAINFLOW_SIMD_INLINE V8 sqrt(V8 a) { return {_mm512_sqrt_pd(a.v)}; }
/// to the nearest integer, ties to even
GRAINFLOW_SIMD_INLINE V8 round(V8 a) {
    return {_mm512_roundscale_pd(a.v, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC)};
}
GRAINFLOW_SIMD_INLINE V8 trunc(V8 a) { return {_mm512_roundscale_pd(a.v, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC)}; }
/// p 2^n for integral n, rounded once (scalef)
GRAINFLOW_SIMD_INLINE V8 scale2(V8 p, V8 n) { return {_mm512_scalef_pd(p.v, n.v)}; }
GRAINFLOW_SIMD_INLINE V8 neg(V8 a) { return {_mm512_xor_pd(a.v, _mm512_set1_pd(-0.0))}; }
GRAINFLOW_SIMD_INLINE V8 abs(V8 a) { return {_mm512_andnot_pd(_mm512_set1_pd(-0.0), a.v)}; }
/// |r| with t's sign
GRAINFLOW_SIMD_INLINE V8 copysign(V8 r, V8 t) {
    const __m512d sign = _mm512_set1_pd(-0.0);
    return {_mm512_or_pd(_mm512_andnot_pd(sign, r.v), _mm512_and_pd(sign, t.v))};
}
GRAINFLOW_SIMD_INLINE M8 cmp_lt(V8 a, V8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_LT_OQ)}; }
GRAINFLOW_SIMD_INLINE M8 cmp_gt(V8 a, V8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_GT_OQ)}; }
GRAINFLOW_SIMD_INLINE M8 cmp_ge(V8 a, V8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_GE_OQ)}; }
GRAINFLOW_SIMD_INLINE M8 operator&(M8 a, M8 b) { return {static_cast<__mmask8>(a.k & b.k)}; }
GRAINFLOW_SIMD_INLINE M8 operator|(M8 a, M8 b) { return {static_cast<__mmask8>(a.k | b.k)}; }
/// a and not b
GRAINFLOW_SIMD_INLINE M8 and_not(M8 a, M8 b) { return {static_cast<__mmask8>(a.k & ~b.k)}; }
GRAINFLOW_SIMD_INLINE mask8 bits(M8 m) { return m.k; }
GRAINFLOW_SIMD_INLINE M8 mask_of(mask8 m) { return {static_cast<__mmask8>(m)}; }
GRAINFLOW_SIMD_INLINE bool any(M8 m) { return m.k != 0; }
/// m ? a : b, lane by lane
GRAINFLOW_SIMD_INLINE V8 select(M8 m, V8 a, V8 b) { return {_mm512_mask_blend_pd(m.k, b.v, a.v)}; }
/// m ? a : +0
GRAINFLOW_SIMD_INLINE V8 maskz(M8 m, V8 a) { return {_mm512_maskz_mov_pd(m.k, a.v)}; }
/// the lanes of m from p (the others +0, not read)
GRAINFLOW_SIMD_INLINE V8 loadu(M8 m, const double* p) { return {_mm512_maskz_loadu_pd(m.k, p)}; }
/// the lanes of m to p (the others not written)
GRAINFLOW_SIMD_INLINE void storeu(M8 m, double* p, V8 a) { _mm512_mask_storeu_pd(p, m.k, a.v); }
/// the lanes of m, whole non-negative numbers below 2^51, to p as integers
GRAINFLOW_SIMD_INLINE void store_index(M8 m, std::size_t* p, V8 a) {
    static_assert(sizeof(std::size_t) == 8);
    _mm512_mask_storeu_epi64(p, m.k, _mm512_cvtpd_epi64(a.v));
}
/// all 8 lanes, as store_index
GRAINFLOW_SIMD_INLINE void store_index(std::size_t* p, V8 a) { _mm512_storeu_si512(p, _mm512_cvtpd_epi64(a.v)); }
/// 16 doubles held for lookups, and the lanes' indices into them
struct Table16 {
    __m512d lo, hi;
};
struct Index16 {
    __m512i k;
};
GRAINFLOW_SIMD_INLINE Table16 table16(const double* t) { return {_mm512_loadu_pd(t), _mm512_loadu_pd(t + 8)}; }
/// the indices of whole numbers 0 .. 15
GRAINFLOW_SIMD_INLINE Index16 index16(V8 k) { return {_mm512_cvtepi32_epi64(_mm512_cvttpd_epi32(k.v))}; }
GRAINFLOW_SIMD_INLINE V8 lookup(const Table16& t, Index16 i) { return {_mm512_permutex2var_pd(t.lo, i.k, t.hi)}; }

#elif GRAINFLOW_SIMD == 2
// =========================== AVX2 + FMA =====================================
struct V8 {
    __m256d lo, hi;
};
struct V4 {
    __m256d v;
};
GRAINFLOW_SIMD_INLINE V8 load(const double* p) { return {_mm256_load_pd(p), _mm256_load_pd(p + 4)}; }
GRAINFLOW_SIMD_INLINE V8 loadu(const double* p) { return {_mm256_loadu_pd(p), _mm256_loadu_pd(p + 4)}; }
GRAINFLOW_SIMD_INLINE void store(double* p, V8 a) {
    _mm256_store_pd(p, a.lo);
    _mm256_store_pd(p + 4, a.hi);
}
GRAINFLOW_SIMD_INLINE void storeu(double* p, V8 a) {
    _mm256_storeu_pd(p, a.lo);
    _mm256_storeu_pd(p + 4, a.hi);
}
GRAINFLOW_SIMD_INLINE V8 zero() { return {_mm256_setzero_pd(), _mm256_setzero_pd()}; }
GRAINFLOW_SIMD_INLINE V8 set1(double x) { return {_mm256_set1_pd(x), _mm256_set1_pd(x)}; }
GRAINFLOW_SIMD_INLINE V8 add(V8 a, V8 b) { return {_mm256_add_pd(a.lo, b.lo), _mm256_add_pd(a.hi, b.hi)}; }
GRAINFLOW_SIMD_INLINE V8 sub(V8 a, V8 b) { return {_mm256_sub_pd(a.lo, b.lo), _mm256_sub_pd(a.hi, b.hi)}; }
GRAINFLOW_SIMD_INLINE V8 mul(V8 a, V8 b) { return {_mm256_mul_pd(a.lo, b.lo), _mm256_mul_pd(a.hi, b.hi)}; }
template <unsigned M>
GRAINFLOW_SIMD_INLINE V8 add_lanes(V8 src, V8 a, V8 b) {
    V8 r = src;
    if constexpr ((M & 0xfu) != 0) r.lo = _mm256_blend_pd(src.lo, _mm256_add_pd(a.lo, b.lo), M & 0xfu);
    if constexpr ((M >> 4) != 0) r.hi = _mm256_blend_pd(src.hi, _mm256_add_pd(a.hi, b.hi), (M >> 4) & 0xfu);
    return r;
}
GRAINFLOW_SIMD_INLINE mask8 lt(V8 a, V8 b) {
    const auto lo = static_cast<unsigned>(_mm256_movemask_pd(_mm256_cmp_pd(a.lo, b.lo, _CMP_LT_OQ)));
    const auto hi = static_cast<unsigned>(_mm256_movemask_pd(_mm256_cmp_pd(a.hi, b.hi, _CMP_LT_OQ)));
    return lo | hi << 4;
}

namespace avx2 {
/// 4 x 4 transpose of a, b, c, d in place (rows to columns)
GRAINFLOW_SIMD_INLINE void transpose4(__m256d& a, __m256d& b, __m256d& c, __m256d& d) {
    const __m256d t0 = _mm256_unpacklo_pd(a, b), t1 = _mm256_unpackhi_pd(a, b);  // a0 b0 a2 b2, a1 b1 a3 b3
    const __m256d t2 = _mm256_unpacklo_pd(c, d), t3 = _mm256_unpackhi_pd(c, d);
    a = _mm256_permute2f128_pd(t0, t2, 0x20);
    b = _mm256_permute2f128_pd(t1, t3, 0x20);
    c = _mm256_permute2f128_pd(t0, t2, 0x31);
    d = _mm256_permute2f128_pd(t1, t3, 0x31);
}
/// the int32 lane indices packed in the nibbles of p
GRAINFLOW_SIMD_INLINE __m256i nibbles(std::uint32_t p) {
    return _mm256_srlv_epi32(_mm256_set1_epi32(static_cast<int>(p)), _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28));
}
GRAINFLOW_SIMD_INLINE __m256d permute(__m256d a, std::uint32_t p) {
    // (permutevar8x32 reads the low 3 bits of each index)
    return _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(a), nibbles(p)));
}
}  // namespace avx2

GRAINFLOW_SIMD_INLINE void transpose8(V8 (&r)[8]) {
    // blocks: [rows 0-3 | 4-7] x [lanes 0-3 | 4-7]; block (i, j) -> (j, i) transposed
    avx2::transpose4(r[0].lo, r[1].lo, r[2].lo, r[3].lo);
    avx2::transpose4(r[4].lo, r[5].lo, r[6].lo, r[7].lo);
    avx2::transpose4(r[0].hi, r[1].hi, r[2].hi, r[3].hi);
    avx2::transpose4(r[4].hi, r[5].hi, r[6].hi, r[7].hi);
    for (int q = 0; q < 4; ++q) {
        const __m256d upper_right = r[q].hi;  // lanes 4-7 of rows 0-3, transposed: rows 4-7's lanes 0-3
        r[q].hi = r[q + 4].lo;
        r[q + 4].lo = upper_right;
    }
}
namespace avx2 {
/// the set lanes of a (4 bits of m), first, as compress_store (the lanes past them unspecified)
GRAINFLOW_SIMD_INLINE __m256d compress4(unsigned m, __m256d a) {
    const __m256i lanes = _mm256_load_si256(reinterpret_cast<const __m256i*>(tables::compress4_lanes[m].i));
    return _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(a), lanes));
}
/// the set lanes of a (bits 0-3 of lo: a.lo's, of hi: a.hi's) to dst, in
/// order, 8 doubles written (compress_store); returns how many were set
GRAINFLOW_SIMD_INLINE unsigned compress_halves(unsigned lo, unsigned hi, V8 a, double* dst) {
    const unsigned n_lo = popcount(lo);
    _mm256_storeu_pd(dst, compress4(lo, a.lo));
    _mm256_storeu_pd(dst + n_lo, compress4(hi, a.hi));
    return n_lo + popcount(hi);
}
}  // namespace avx2
GRAINFLOW_SIMD_INLINE void compress_store(mask8 m, V8 a, double* dst) {
    avx2::compress_halves(m & 0xfu, (m >> 4) & 0xfu, a, dst);
}
GRAINFLOW_SIMD_INLINE void compress_index(mask8 m, std::int32_t base, std::int32_t* dst) {
    const __m256i lanes = _mm256_and_si256(avx2::nibbles(tables::index8_table[m & 0xffu]), _mm256_set1_epi32(0xf));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), _mm256_add_epi32(_mm256_set1_epi32(base), lanes));
}
GRAINFLOW_SIMD_INLINE V8 expand_load(mask8 m, const double* src) {
    const unsigned lo = m & 0xfu, hi = (m >> 4) & 0xfu;
    const __m256i bit = _mm256_setr_epi64x(63, 62, 61, 60);  // lane i's bit to its sign
    auto half = [&](unsigned h, const double* s) GRAINFLOW_SIMD_LAMBDA_INLINE {
        const __m256d v = avx2::permute(_mm256_loadu_pd(s), tables::expand4_table[h]);
        const __m256d keep = _mm256_castsi256_pd(_mm256_sllv_epi64(_mm256_set1_epi64x(h), bit));
        return _mm256_blendv_pd(_mm256_setzero_pd(), v, keep);
    };
    return {half(lo, src), half(hi, src + popcount(lo))};
}
GRAINFLOW_SIMD_INLINE void cols_to_rows4(V8 a, V8 b, V8 c, double (*rows)[4]) {
    // each half's three columns and a zero column, transposed into four rows
    const auto half = [](__m256d x, __m256d y, __m256d w, double (*out)[4]) {
        __m256d z = _mm256_setzero_pd();
        avx2::transpose4(x, y, w, z);
        _mm256_store_pd(out[0], x);
        _mm256_store_pd(out[1], y);
        _mm256_store_pd(out[2], w);
        _mm256_store_pd(out[3], z);
    };
    half(a.lo, b.lo, c.lo, rows);
    half(a.hi, b.hi, c.hi, rows + 4);
}
GRAINFLOW_SIMD_INLINE void rows4_to_cols(const double* r, V8& a, V8& b, V8& c) {
    __m256d r0 = _mm256_loadu_pd(r), r1 = _mm256_loadu_pd(r + 4), r2 = _mm256_loadu_pd(r + 8),
            r3 = _mm256_loadu_pd(r + 12);
    avx2::transpose4(r0, r1, r2, r3);
    __m256d s0 = _mm256_loadu_pd(r + 16), s1 = _mm256_loadu_pd(r + 20), s2 = _mm256_loadu_pd(r + 24),
            s3 = _mm256_loadu_pd(r + 28);
    avx2::transpose4(s0, s1, s2, s3);
    a = {r0, s0};
    b = {r1, s1};
    c = {r2, s2};
}

GRAINFLOW_SIMD_INLINE V4 load4(const double* p) { return {_mm256_load_pd(p)}; }
GRAINFLOW_SIMD_INLINE void store4(double* p, V4 a) { _mm256_store_pd(p, a.v); }
GRAINFLOW_SIMD_INLINE void storeu4(double* p, V4 a) { _mm256_storeu_pd(p, a.v); }
GRAINFLOW_SIMD_INLINE V4 add4(V4 a, V4 b) { return {_mm256_add_pd(a.v, b.v)}; }


// ---- arithmetic and masks of the coarse-graining's kernels ----
/// A lane mask: the sign bit of each lane (the bit blendv, movemask and
/// maskload read; the other bits are unspecified).
struct M8 {
    __m256d lo, hi;
};
GRAINFLOW_SIMD_INLINE V8 fmadd(V8 a, V8 b, V8 c) {
    return {_mm256_fmadd_pd(a.lo, b.lo, c.lo), _mm256_fmadd_pd(a.hi, b.hi, c.hi)};
}
GRAINFLOW_SIMD_INLINE V8 fnmadd(V8 a, V8 b, V8 c) {
    return {_mm256_fnmadd_pd(a.lo, b.lo, c.lo), _mm256_fnmadd_pd(a.hi, b.hi, c.hi)};
}
GRAINFLOW_SIMD_INLINE V8 fmsub(V8 a, V8 b, V8 c) {
    return {_mm256_fmsub_pd(a.lo, b.lo, c.lo), _mm256_fmsub_pd(a.hi, b.hi, c.hi)};
}
GRAINFLOW_SIMD_INLINE V8 min(V8 a, V8 b) { return {_mm256_min_pd(a.lo, b.lo), _mm256_min_pd(a.hi, b.hi)}; }
GRAINFLOW_SIMD_INLINE V8 max(V8 a, V8 b) { return {_mm256_max_pd(a.lo, b.lo), _mm256_max_pd(a.hi, b.hi)}; }
GRAINFLOW_SIMD_INLINE V8 sqrt(V8 a) { return {_mm256_sqrt_pd(a.lo), _mm256_sqrt_pd(a.hi)}; }
GRAINFLOW_SIMD_INLINE V8 round(V8 a) {
    constexpr int mode = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
    return {_mm256_round_pd(a.lo, mode), _mm256_round_pd(a.hi, mode)};
}
GRAINFLOW_SIMD_INLINE V8 trunc(V8 a) {
    constexpr int mode = _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC;
    return {_mm256_round_pd(a.lo, mode), _mm256_round_pd(a.hi, mode)};
}
namespace avx2 {
/// 2^n for whole n in [-1022, 1023], from its bits (n + 2^52 + 2^51 holds n in its low bits)
GRAINFLOW_SIMD_INLINE __m256d pow2(__m256d n) {
    const __m256d magic = _mm256_set1_pd(6755399441055744.0);
    const __m256i i = _mm256_sub_epi64(_mm256_castpd_si256(_mm256_add_pd(n, magic)), _mm256_castpd_si256(magic));
    return _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_add_epi64(i, _mm256_set1_epi64x(1023)), 52));
}
/// p 2^n rounded once, as scalef: 2^n1 exact (n1 >= -1000, where p 2^n1 is
/// normal for p in the polynomials' range), then 2^(n - n1) (>= 2^-1022),
/// which rounds a subnormal result once
GRAINFLOW_SIMD_INLINE __m256d scale2(__m256d p, __m256d n) {
    const __m256d n1 = _mm256_min_pd(_mm256_max_pd(n, _mm256_set1_pd(-1000.0)), _mm256_set1_pd(1023.0));
    const __m256d n2 = _mm256_min_pd(_mm256_max_pd(_mm256_sub_pd(n, n1), _mm256_set1_pd(-1022.0)), _mm256_set1_pd(1023.0));
    return _mm256_mul_pd(_mm256_mul_pd(p, pow2(n1)), pow2(n2));
}
GRAINFLOW_SIMD_INLINE __m256d mask_half(unsigned h) {  // bits 0-3 of h to the lanes' sign bits
    return _mm256_castsi256_pd(_mm256_sllv_epi64(_mm256_set1_epi64x(h), _mm256_setr_epi64x(63, 62, 61, 60)));
}
}  // namespace avx2
GRAINFLOW_SIMD_INLINE V8 scale2(V8 p, V8 n) { return {avx2::scale2(p.lo, n.lo), avx2::scale2(p.hi, n.hi)}; }
GRAINFLOW_SIMD_INLINE V8 neg(V8 a) {
    const __m256d sign = _mm256_set1_pd(-0.0);
    return {_mm256_xor_pd(a.lo, sign), _mm256_xor_pd(a.hi, sign)};
}
GRAINFLOW_SIMD_INLINE V8 abs(V8 a) {
    const __m256d sign = _mm256_set1_pd(-0.0);
    return {_mm256_andnot_pd(sign, a.lo), _mm256_andnot_pd(sign, a.hi)};
}
GRAINFLOW_SIMD_INLINE V8 copysign(V8 r, V8 t) {
    const __m256d sign = _mm256_set1_pd(-0.0);
    return {_mm256_or_pd(_mm256_andnot_pd(sign, r.lo), _mm256_and_pd(sign, t.lo)),
            _mm256_or_pd(_mm256_andnot_pd(sign, r.hi), _mm256_and_pd(sign, t.hi))};
}
GRAINFLOW_SIMD_INLINE M8 cmp_lt(V8 a, V8 b) {
    return {_mm256_cmp_pd(a.lo, b.lo, _CMP_LT_OQ), _mm256_cmp_pd(a.hi, b.hi, _CMP_LT_OQ)};
}
GRAINFLOW_SIMD_INLINE M8 cmp_gt(V8 a, V8 b) {
    return {_mm256_cmp_pd(a.lo, b.lo, _CMP_GT_OQ), _mm256_cmp_pd(a.hi, b.hi, _CMP_GT_OQ)};
}
GRAINFLOW_SIMD_INLINE M8 cmp_ge(V8 a, V8 b) {
    return {_mm256_cmp_pd(a.lo, b.lo, _CMP_GE_OQ), _mm256_cmp_pd(a.hi, b.hi, _CMP_GE_OQ)};
}
GRAINFLOW_SIMD_INLINE M8 operator&(M8 a, M8 b) { return {_mm256_and_pd(a.lo, b.lo), _mm256_and_pd(a.hi, b.hi)}; }
GRAINFLOW_SIMD_INLINE M8 operator|(M8 a, M8 b) { return {_mm256_or_pd(a.lo, b.lo), _mm256_or_pd(a.hi, b.hi)}; }
GRAINFLOW_SIMD_INLINE M8 and_not(M8 a, M8 b) { return {_mm256_andnot_pd(b.lo, a.lo), _mm256_andnot_pd(b.hi, a.hi)}; }
GRAINFLOW_SIMD_INLINE mask8 bits(M8 m) {
    return static_cast<mask8>(_mm256_movemask_pd(m.lo)) | static_cast<mask8>(_mm256_movemask_pd(m.hi)) << 4;
}
GRAINFLOW_SIMD_INLINE M8 mask_of(mask8 m) { return {avx2::mask_half(m & 0xfu), avx2::mask_half((m >> 4) & 0xfu)}; }
/// compress_store of the lanes of m, returning how many (each half's bits
/// straight from its compare, not through the 8-bit mask)
GRAINFLOW_SIMD_INLINE unsigned compress_append(M8 m, V8 a, double* dst) {
    return avx2::compress_halves(static_cast<unsigned>(_mm256_movemask_pd(m.lo)),
                                 static_cast<unsigned>(_mm256_movemask_pd(m.hi)), a, dst);
}
GRAINFLOW_SIMD_INLINE bool any(M8 m) { return bits(m) != 0; }
GRAINFLOW_SIMD_INLINE V8 select(M8 m, V8 a, V8 b) {
    return {_mm256_blendv_pd(b.lo, a.lo, m.lo), _mm256_blendv_pd(b.hi, a.hi, m.hi)};
}
GRAINFLOW_SIMD_INLINE V8 maskz(M8 m, V8 a) { return select(m, a, zero()); }
GRAINFLOW_SIMD_INLINE V8 loadu(M8 m, const double* p) {
    return {_mm256_maskload_pd(p, _mm256_castpd_si256(m.lo)), _mm256_maskload_pd(p + 4, _mm256_castpd_si256(m.hi))};
}
GRAINFLOW_SIMD_INLINE void storeu(M8 m, double* p, V8 a) {
    _mm256_maskstore_pd(p, _mm256_castpd_si256(m.lo), a.lo);
    _mm256_maskstore_pd(p + 4, _mm256_castpd_si256(m.hi), a.hi);
}
namespace avx2 {
/// whole numbers v in [0, 2^52) as 64-bit integers (v + 2^52 holds v in its low bits)
GRAINFLOW_SIMD_INLINE __m256i to_index(__m256d v) {
    const __m256d magic = _mm256_set1_pd(4503599627370496.0);
    return _mm256_sub_epi64(_mm256_castpd_si256(_mm256_add_pd(v, magic)), _mm256_castpd_si256(magic));
}
}  // namespace avx2
GRAINFLOW_SIMD_INLINE void store_index(M8 m, std::size_t* p, V8 a) {
    static_assert(sizeof(std::size_t) == 8);
    _mm256_maskstore_epi64(reinterpret_cast<long long*>(p), _mm256_castpd_si256(m.lo), avx2::to_index(a.lo));
    _mm256_maskstore_epi64(reinterpret_cast<long long*>(p + 4), _mm256_castpd_si256(m.hi), avx2::to_index(a.hi));
}
GRAINFLOW_SIMD_INLINE void store_index(std::size_t* p, V8 a) {  // all 8 lanes
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), avx2::to_index(a.lo));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p + 4), avx2::to_index(a.hi));
}
/// (the table stays in memory: a lookup is a gather)
struct Table16 {
    const double* t;
};
struct Index16 {
    __m128i lo, hi;
};
GRAINFLOW_SIMD_INLINE Table16 table16(const double* t) { return {t}; }
GRAINFLOW_SIMD_INLINE Index16 index16(V8 k) { return {_mm256_cvttpd_epi32(k.lo), _mm256_cvttpd_epi32(k.hi)}; }
GRAINFLOW_SIMD_INLINE V8 lookup(const Table16& t, Index16 i) {
    return {_mm256_i32gather_pd(t.t, i.lo, 8), _mm256_i32gather_pd(t.t, i.hi, 8)};
}

#elif GRAINFLOW_SIMD == 1
// =========================== NEON (aarch64) =================================
struct V8 {
    float64x2_t p[4];
};
struct V4 {
    float64x2_t lo, hi;
};
GRAINFLOW_SIMD_INLINE V8 loadu(const double* p) {
    return {{vld1q_f64(p), vld1q_f64(p + 2), vld1q_f64(p + 4), vld1q_f64(p + 6)}};
}
GRAINFLOW_SIMD_INLINE V8 load(const double* p) { return loadu(p); }
GRAINFLOW_SIMD_INLINE void storeu(double* p, V8 a) {
    for (int i = 0; i < 4; ++i) vst1q_f64(p + 2 * i, a.p[i]);
}
GRAINFLOW_SIMD_INLINE void store(double* p, V8 a) { storeu(p, a); }
GRAINFLOW_SIMD_INLINE V8 zero() {
    const float64x2_t z = vdupq_n_f64(0.0);
    return {{z, z, z, z}};
}
GRAINFLOW_SIMD_INLINE V8 set1(double x) {
    const float64x2_t v = vdupq_n_f64(x);
    return {{v, v, v, v}};
}
GRAINFLOW_SIMD_INLINE V8 add(V8 a, V8 b) {
    for (int i = 0; i < 4; ++i) a.p[i] = vaddq_f64(a.p[i], b.p[i]);
    return a;
}
GRAINFLOW_SIMD_INLINE V8 sub(V8 a, V8 b) {
    for (int i = 0; i < 4; ++i) a.p[i] = vsubq_f64(a.p[i], b.p[i]);
    return a;
}
GRAINFLOW_SIMD_INLINE V8 mul(V8 a, V8 b) {
    for (int i = 0; i < 4; ++i) a.p[i] = vmulq_f64(a.p[i], b.p[i]);
    return a;
}
namespace neon {
/// lanes 0, 1 of bits b as whole-lane masks
GRAINFLOW_SIMD_INLINE uint64x2_t lane_mask(unsigned b) {
    const uint64x2_t sel = {1u, 2u};
    return vtstq_u64(vdupq_n_u64(b), sel);
}
}  // namespace neon
template <unsigned M>
GRAINFLOW_SIMD_INLINE V8 add_lanes(V8 src, V8 a, V8 b) {
    for (int i = 0; i < 4; ++i) {
        const unsigned bits = (M >> (2 * i)) & 3u;
        if (bits != 0) src.p[i] = vbslq_f64(neon::lane_mask(bits), vaddq_f64(a.p[i], b.p[i]), src.p[i]);
    }
    return src;
}
GRAINFLOW_SIMD_INLINE mask8 lt(V8 a, V8 b) {
    mask8 m = 0;
    for (int i = 0; i < 4; ++i) {
        const uint64x2_t c = vcltq_f64(a.p[i], b.p[i]);
        m |= static_cast<mask8>((vgetq_lane_u64(c, 0) & 1u) | (vgetq_lane_u64(c, 1) & 2u)) << (2 * i);
    }
    return m;
}
GRAINFLOW_SIMD_INLINE void transpose8(V8 (&r)[8]) {
    V8 o[8];
    for (int c = 0; c < 8; ++c)
        for (int h = 0; h < 4; ++h) {
            const float64x2_t x = r[2 * h].p[c / 2], y = r[2 * h + 1].p[c / 2];
            o[c].p[h] = (c % 2 == 0) ? vzip1q_f64(x, y) : vzip2q_f64(x, y);
        }
    for (int c = 0; c < 8; ++c) r[c] = o[c];
}
GRAINFLOW_SIMD_INLINE void compress_store(mask8 m, V8 a, double* dst) {
    for (int i = 0; i < 4; ++i) {
        const unsigned bits = (m >> (2 * i)) & 3u;
        // lane 0 set: (a0, a1); else (a1, a0): the first set lane first
        const float64x2_t v = vbslq_f64(neon::lane_mask(bits & 1u ? 3u : 0u), a.p[i], vextq_f64(a.p[i], a.p[i], 1));
        vst1q_f64(dst, v);
        dst += popcount(bits);
    }
}
GRAINFLOW_SIMD_INLINE void compress_index(mask8 m, std::int32_t base, std::int32_t* dst) {
    for (m &= 0xffu; m != 0; m &= m - 1) *dst++ = base + __builtin_ctz(m);
}
GRAINFLOW_SIMD_INLINE V8 expand_load(mask8 m, const double* src) {
    V8 r;
    for (int i = 0; i < 4; ++i) {
        const unsigned bits = (m >> (2 * i)) & 3u;
        const float64x2_t x = vld1q_f64(src);
        // lane 1 takes src[1] if lane 0 is set, else src[0]
        const float64x2_t v = vbslq_f64(neon::lane_mask(bits & 1u ? 2u : 0u), x, vdupq_laneq_f64(x, 0));
        r.p[i] = vreinterpretq_f64_u64(vandq_u64(vreinterpretq_u64_f64(v), neon::lane_mask(bits)));
        src += popcount(bits);
    }
    return r;
}
GRAINFLOW_SIMD_INLINE void cols_to_rows4(V8 a, V8 b, V8 c, double (*rows)[4]) {
    const float64x2_t z = vdupq_n_f64(0.0);
    for (int i = 0; i < 4; ++i) {
        vst1q_f64(rows[2 * i], vzip1q_f64(a.p[i], b.p[i]));
        vst1q_f64(rows[2 * i] + 2, vzip1q_f64(c.p[i], z));
        vst1q_f64(rows[2 * i + 1], vzip2q_f64(a.p[i], b.p[i]));
        vst1q_f64(rows[2 * i + 1] + 2, vzip2q_f64(c.p[i], z));
    }
}
GRAINFLOW_SIMD_INLINE void rows4_to_cols(const double* r, V8& a, V8& b, V8& c) {
    for (int i = 0; i < 4; ++i) {
        const float64x2_t x0 = vld1q_f64(r + 8 * i), x1 = vld1q_f64(r + 8 * i + 2);  // row 2i
        const float64x2_t y0 = vld1q_f64(r + 8 * i + 4), y1 = vld1q_f64(r + 8 * i + 6);  // row 2i + 1
        a.p[i] = vzip1q_f64(x0, y0);
        b.p[i] = vzip2q_f64(x0, y0);
        c.p[i] = vzip1q_f64(x1, y1);
    }
}
GRAINFLOW_SIMD_INLINE V4 load4(const double* p) { return {vld1q_f64(p), vld1q_f64(p + 2)}; }
GRAINFLOW_SIMD_INLINE void storeu4(double* p, V4 a) {
    vst1q_f64(p, a.lo);
    vst1q_f64(p + 2, a.hi);
}
GRAINFLOW_SIMD_INLINE void store4(double* p, V4 a) { storeu4(p, a); }
GRAINFLOW_SIMD_INLINE V4 add4(V4 a, V4 b) { return {vaddq_f64(a.lo, b.lo), vaddq_f64(a.hi, b.hi)}; }


// ---- arithmetic and masks of the coarse-graining's kernels ----
/// A lane mask: all ones or all zeros a lane.
struct M8 {
    uint64x2_t p[4];
};
#define GRAINFLOW_SIMD_NEON_MAP(expr)              \
    V8 out_;                                       \
    for (int i = 0; i < 4; ++i) out_.p[i] = expr; \
    return out_
GRAINFLOW_SIMD_INLINE V8 fmadd(V8 a, V8 b, V8 c) { GRAINFLOW_SIMD_NEON_MAP(vfmaq_f64(c.p[i], a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE V8 fnmadd(V8 a, V8 b, V8 c) { GRAINFLOW_SIMD_NEON_MAP(vfmsq_f64(c.p[i], a.p[i], b.p[i])); }
// a b - c = -(c - a b), the negation exact
GRAINFLOW_SIMD_INLINE V8 fmsub(V8 a, V8 b, V8 c) { GRAINFLOW_SIMD_NEON_MAP(vnegq_f64(vfmsq_f64(c.p[i], a.p[i], b.p[i]))); }
// x86's minpd and maxpd, not NEON's fmin/fmax (which differ on zeros and NaN)
GRAINFLOW_SIMD_INLINE V8 min(V8 a, V8 b) { GRAINFLOW_SIMD_NEON_MAP(vbslq_f64(vcltq_f64(a.p[i], b.p[i]), a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE V8 max(V8 a, V8 b) { GRAINFLOW_SIMD_NEON_MAP(vbslq_f64(vcgtq_f64(a.p[i], b.p[i]), a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE V8 sqrt(V8 a) { GRAINFLOW_SIMD_NEON_MAP(vsqrtq_f64(a.p[i])); }
GRAINFLOW_SIMD_INLINE V8 round(V8 a) { GRAINFLOW_SIMD_NEON_MAP(vrndnq_f64(a.p[i])); }
GRAINFLOW_SIMD_INLINE V8 trunc(V8 a) { GRAINFLOW_SIMD_NEON_MAP(vrndq_f64(a.p[i])); }
namespace neon {
GRAINFLOW_SIMD_INLINE float64x2_t pow2(float64x2_t n) {  // whole n in [-1022, 1023]
    return vreinterpretq_f64_s64(vshlq_n_s64(vaddq_s64(vcvtq_s64_f64(n), vdupq_n_s64(1023)), 52));
}
GRAINFLOW_SIMD_INLINE float64x2_t scale2(float64x2_t p, float64x2_t n) {  // as avx2::scale2
    const float64x2_t n1 = vminnmq_f64(vmaxnmq_f64(n, vdupq_n_f64(-1000.0)), vdupq_n_f64(1023.0));
    const float64x2_t n2 = vminnmq_f64(vmaxnmq_f64(vsubq_f64(n, n1), vdupq_n_f64(-1022.0)), vdupq_n_f64(1023.0));
    return vmulq_f64(vmulq_f64(p, pow2(n1)), pow2(n2));
}
}  // namespace neon
GRAINFLOW_SIMD_INLINE V8 scale2(V8 p, V8 n) { GRAINFLOW_SIMD_NEON_MAP(neon::scale2(p.p[i], n.p[i])); }
GRAINFLOW_SIMD_INLINE V8 neg(V8 a) { GRAINFLOW_SIMD_NEON_MAP(vnegq_f64(a.p[i])); }
GRAINFLOW_SIMD_INLINE V8 abs(V8 a) { GRAINFLOW_SIMD_NEON_MAP(vabsq_f64(a.p[i])); }
GRAINFLOW_SIMD_INLINE V8 copysign(V8 r, V8 t) {
    const uint64x2_t sign = vdupq_n_u64(0x8000000000000000ull);
    GRAINFLOW_SIMD_NEON_MAP(vbslq_f64(sign, t.p[i], r.p[i]));
}
#undef GRAINFLOW_SIMD_NEON_MAP
#define GRAINFLOW_SIMD_NEON_MASK(expr)             \
    M8 out_;                                       \
    for (int i = 0; i < 4; ++i) out_.p[i] = expr; \
    return out_
GRAINFLOW_SIMD_INLINE M8 cmp_lt(V8 a, V8 b) { GRAINFLOW_SIMD_NEON_MASK(vcltq_f64(a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE M8 cmp_gt(V8 a, V8 b) { GRAINFLOW_SIMD_NEON_MASK(vcgtq_f64(a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE M8 cmp_ge(V8 a, V8 b) { GRAINFLOW_SIMD_NEON_MASK(vcgeq_f64(a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE M8 operator&(M8 a, M8 b) { GRAINFLOW_SIMD_NEON_MASK(vandq_u64(a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE M8 operator|(M8 a, M8 b) { GRAINFLOW_SIMD_NEON_MASK(vorrq_u64(a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE M8 and_not(M8 a, M8 b) { GRAINFLOW_SIMD_NEON_MASK(vbicq_u64(a.p[i], b.p[i])); }
GRAINFLOW_SIMD_INLINE M8 mask_of(mask8 m) { GRAINFLOW_SIMD_NEON_MASK(neon::lane_mask((m >> (2 * i)) & 3u)); }
#undef GRAINFLOW_SIMD_NEON_MASK
GRAINFLOW_SIMD_INLINE mask8 bits(M8 m) {
    mask8 r = 0;
    for (int i = 0; i < 4; ++i)
        r |= static_cast<mask8>((vgetq_lane_u64(m.p[i], 0) & 1u) | (vgetq_lane_u64(m.p[i], 1) & 2u)) << (2 * i);
    return r;
}
GRAINFLOW_SIMD_INLINE bool any(M8 m) {
    const uint64x2_t o = vorrq_u64(vorrq_u64(m.p[0], m.p[1]), vorrq_u64(m.p[2], m.p[3]));
    return (vgetq_lane_u64(o, 0) | vgetq_lane_u64(o, 1)) != 0;
}
GRAINFLOW_SIMD_INLINE V8 select(M8 m, V8 a, V8 b) {
    for (int i = 0; i < 4; ++i) a.p[i] = vbslq_f64(m.p[i], a.p[i], b.p[i]);
    return a;
}
GRAINFLOW_SIMD_INLINE V8 maskz(M8 m, V8 a) { return select(m, a, zero()); }
GRAINFLOW_SIMD_INLINE V8 loadu(M8 m, const double* p) {
    const mask8 b = bits(m);
    if (b == 0xffu) return loadu(p);
    alignas(16) double t[8];
    for (int q = 0; q < 8; ++q) t[q] = (b >> q) & 1u ? p[q] : 0.0;
    return loadu(t);
}
GRAINFLOW_SIMD_INLINE void storeu(M8 m, double* p, V8 a) {
    const mask8 b = bits(m);
    if (b == 0xffu) return storeu(p, a);
    alignas(16) double t[8];
    storeu(t, a);
    for (int q = 0; q < 8; ++q)
        if ((b >> q) & 1u) p[q] = t[q];
}
GRAINFLOW_SIMD_INLINE void store_index(M8 m, std::size_t* p, V8 a) {
    const mask8 b = bits(m);
    for (int i = 0; i < 4; ++i) {
        const uint64x2_t v = vreinterpretq_u64_s64(vcvtnq_s64_f64(a.p[i]));
        if ((b >> (2 * i)) & 1u) p[2 * i] = static_cast<std::size_t>(vgetq_lane_u64(v, 0));
        if ((b >> (2 * i + 1)) & 1u) p[2 * i + 1] = static_cast<std::size_t>(vgetq_lane_u64(v, 1));
    }
}
GRAINFLOW_SIMD_INLINE void store_index(std::size_t* p, V8 a) {  // all 8 lanes
    static_assert(sizeof(std::size_t) == 8);
    for (int i = 0; i < 4; ++i)
        vst1q_u64(reinterpret_cast<std::uint64_t*>(p + 2 * i), vreinterpretq_u64_s64(vcvtnq_s64_f64(a.p[i])));
}
struct Table16 {
    const double* t;
};
struct Index16 {
    std::int64_t k[8];
};
GRAINFLOW_SIMD_INLINE Table16 table16(const double* t) { return {t}; }
GRAINFLOW_SIMD_INLINE Index16 index16(V8 k) {
    Index16 r;
    for (int i = 0; i < 4; ++i) {
        const int64x2_t v = vcvtq_s64_f64(k.p[i]);
        r.k[2 * i] = vgetq_lane_s64(v, 0);
        r.k[2 * i + 1] = vgetq_lane_s64(v, 1);
    }
    return r;
}
GRAINFLOW_SIMD_INLINE V8 lookup(const Table16& t, const Index16& i) {
    V8 r;
    for (int h = 0; h < 4; ++h) r.p[h] = float64x2_t{t.t[i.k[2 * h]], t.t[i.k[2 * h + 1]]};
    return r;
}

#else
// =========================== plain loops ====================================
struct V8 {
    double v[8];
};
struct V4 {
    double v[4];
};
GRAINFLOW_SIMD_INLINE V8 loadu(const double* p) {
    V8 r;
    for (int i = 0; i < 8; ++i) r.v[i] = p[i];
    return r;
}
GRAINFLOW_SIMD_INLINE V8 load(const double* p) { return loadu(p); }
GRAINFLOW_SIMD_INLINE void storeu(double* p, V8 a) {
    for (int i = 0; i < 8; ++i) p[i] = a.v[i];
}
GRAINFLOW_SIMD_INLINE void store(double* p, V8 a) { storeu(p, a); }
GRAINFLOW_SIMD_INLINE V8 set1(double x) {
    V8 r;
    for (double& e : r.v) e = x;
    return r;
}
GRAINFLOW_SIMD_INLINE V8 zero() { return set1(0.0); }
GRAINFLOW_SIMD_INLINE V8 add(V8 a, V8 b) {
    for (int i = 0; i < 8; ++i) a.v[i] += b.v[i];
    return a;
}
GRAINFLOW_SIMD_INLINE V8 sub(V8 a, V8 b) {
    for (int i = 0; i < 8; ++i) a.v[i] -= b.v[i];
    return a;
}
GRAINFLOW_SIMD_INLINE V8 mul(V8 a, V8 b) {
    for (int i = 0; i < 8; ++i) a.v[i] *= b.v[i];
    return a;
}
template <unsigned M>
GRAINFLOW_SIMD_INLINE V8 add_lanes(V8 src, V8 a, V8 b) {
    for (int i = 0; i < 8; ++i)
        if ((M >> i) & 1u) src.v[i] = a.v[i] + b.v[i];
    return src;
}
GRAINFLOW_SIMD_INLINE mask8 lt(V8 a, V8 b) {
    mask8 m = 0;
    for (int i = 0; i < 8; ++i) m |= (a.v[i] < b.v[i] ? 1u : 0u) << i;
    return m;
}
GRAINFLOW_SIMD_INLINE void transpose8(V8 (&r)[8]) {
    for (int i = 0; i < 8; ++i)
        for (int j = i + 1; j < 8; ++j) {
            const double t = r[i].v[j];
            r[i].v[j] = r[j].v[i];
            r[j].v[i] = t;
        }
}
GRAINFLOW_SIMD_INLINE void compress_store(mask8 m, V8 a, double* dst) {
    for (int i = 0; i < 8; ++i)
        if ((m >> i) & 1u) *dst++ = a.v[i];
}
GRAINFLOW_SIMD_INLINE void compress_index(mask8 m, std::int32_t base, std::int32_t* dst) {
    for (int i = 0; i < 8; ++i)
        if ((m >> i) & 1u) *dst++ = base + i;
}
GRAINFLOW_SIMD_INLINE V8 expand_load(mask8 m, const double* src) {
    V8 r;
    for (int i = 0; i < 8; ++i) r.v[i] = (m >> i) & 1u ? *src++ : 0.0;
    return r;
}
GRAINFLOW_SIMD_INLINE void cols_to_rows4(V8 a, V8 b, V8 c, double (*rows)[4]) {
    for (int q = 0; q < 8; ++q) {
        rows[q][0] = a.v[q];
        rows[q][1] = b.v[q];
        rows[q][2] = c.v[q];
        rows[q][3] = 0.0;
    }
}
GRAINFLOW_SIMD_INLINE void rows4_to_cols(const double* r, V8& a, V8& b, V8& c) {
    for (int q = 0; q < 8; ++q) {
        a.v[q] = r[4 * q];
        b.v[q] = r[4 * q + 1];
        c.v[q] = r[4 * q + 2];
    }
}
GRAINFLOW_SIMD_INLINE V4 load4(const double* p) { return {{p[0], p[1], p[2], p[3]}}; }
GRAINFLOW_SIMD_INLINE void storeu4(double* p, V4 a) {
    for (int i = 0; i < 4; ++i) p[i] = a.v[i];
}
GRAINFLOW_SIMD_INLINE void store4(double* p, V4 a) { storeu4(p, a); }
GRAINFLOW_SIMD_INLINE V4 add4(V4 a, V4 b) {
    for (int i = 0; i < 4; ++i) a.v[i] += b.v[i];
    return a;
}
#endif

/// A pair side's force row from a block row (fx, fy, t, 0) of a pair,
/// Scale: (fx, fy, s t, 0 * 0) (s = -R of the side's circle), else the row as
/// it is (t already -R nxft); Flip (side b): the force's sign flipped,
/// exactly. Lane 3 stays +0.
template <bool Flip, bool Scale>
GRAINFLOW_SIMD_INLINE V4 side_row(V4 row, double s) {
#if GRAINFLOW_SIMD >= 2
    __m256d r = row.v;
    if constexpr (Scale)
        r = _mm256_mul_pd(r, _mm256_blend_pd(_mm256_set_pd(0.0, 0.0, 1.0, 1.0), _mm256_set1_pd(s), 0x4));
    if constexpr (Flip) r = _mm256_xor_pd(r, _mm256_set_pd(0.0, 0.0, -0.0, -0.0));
    return {r};
#elif GRAINFLOW_SIMD == 1
    V4 r = row;
    if constexpr (Scale) r.hi = vmulq_f64(r.hi, vsetq_lane_f64(s, vdupq_n_f64(0.0), 0));
    if constexpr (Flip) r.lo = vnegq_f64(r.lo);
    return r;
#else
    V4 r = row;
    if constexpr (Scale) {
        r.v[2] *= s;
        r.v[3] *= 0.0;
    }
    if constexpr (Flip) {
        r.v[0] = -r.v[0];
        r.v[1] = -r.v[1];
    }
    return r;
#endif
}

#if GRAINFLOW_SIMD == 3 || GRAINFLOW_SIMD == 1
/// compress_store of the lanes of m (a lane mask, as the compares give),
/// returning how many (AVX2 has its own, from each half's compare)
GRAINFLOW_SIMD_INLINE unsigned compress_append(M8 m, V8 a, double* dst) {
    const mask8 b = bits(m);
    compress_store(b, a, dst);
    return popcount(b);
}
#endif

#if GRAINFLOW_SIMD >= 1
/// N coefficients of a table of 16 intervals, all at each lane's interval
/// (a polynomial's coefficients: the coarse-graining's erf). Given the table
/// twice, by coefficient (by_coef[j * 16 + k]) and by interval (by_row[k * 16
/// + j], 16 a row, the entries past N unused), each backend takes the faster:
/// AVX-512 holds the N tables in registers and permutes (N vpermt2pd); AVX2
/// loads each lane's row and transposes it (4 loads and 8 shuffles give 4
/// coefficients of 4 lanes, in place of 4 pairs of vgatherdpd;
/// docs/performance.md has the times); NEON looks each up. The same bits as
/// N lookup()s.
template <int N>
struct Rows16 {
    static_assert(N >= 1 && N <= 16);
#if GRAINFLOW_SIMD == 2
    const double* rows;
#else
    Table16 c[N];
#endif
};
template <int N>
GRAINFLOW_SIMD_INLINE Rows16<N> rows16(const double* by_coef, const double* by_row) {
    Rows16<N> t;
#if GRAINFLOW_SIMD == 2
    (void)by_coef;
    t.rows = by_row;
#else
    (void)by_row;
    for (int j = 0; j < N; ++j) t.c[j] = table16(by_coef + 16 * j);
#endif
    return t;
}
template <int N>
GRAINFLOW_SIMD_INLINE void lookup_rows(const Rows16<N>& t, const Index16& i, V8 (&out)[N]) {
#if GRAINFLOW_SIMD == 2
    // lane[j]: coefficient j of the 4 lanes, j < 16
    auto half = [&](__m128i k, __m256d* lane) GRAINFLOW_SIMD_LAMBDA_INLINE {
        const double* r0 = t.rows + 16 * _mm_extract_epi32(k, 0);
        const double* r1 = t.rows + 16 * _mm_extract_epi32(k, 1);
        const double* r2 = t.rows + 16 * _mm_extract_epi32(k, 2);
        const double* r3 = t.rows + 16 * _mm_extract_epi32(k, 3);
        for (int g = 0; g < (N + 3) / 4; ++g) {
            const __m256d a = _mm256_loadu_pd(r0 + 4 * g), b = _mm256_loadu_pd(r1 + 4 * g);
            const __m256d c = _mm256_loadu_pd(r2 + 4 * g), d = _mm256_loadu_pd(r3 + 4 * g);
            const __m256d ab0 = _mm256_unpacklo_pd(a, b), ab1 = _mm256_unpackhi_pd(a, b);  // a0 b0 a2 b2, a1 b1 a3 b3
            const __m256d cd0 = _mm256_unpacklo_pd(c, d), cd1 = _mm256_unpackhi_pd(c, d);
            lane[4 * g] = _mm256_permute2f128_pd(ab0, cd0, 0x20);
            lane[4 * g + 1] = _mm256_permute2f128_pd(ab1, cd1, 0x20);
            lane[4 * g + 2] = _mm256_permute2f128_pd(ab0, cd0, 0x31);
            lane[4 * g + 3] = _mm256_permute2f128_pd(ab1, cd1, 0x31);
        }
    };
    __m256d lo[16], hi[16];
    half(i.lo, lo);
    half(i.hi, hi);
    for (int j = 0; j < N; ++j) out[j] = {lo[j], hi[j]};
#else
    for (int j = 0; j < N; ++j) out[j] = lookup(t.c[j], i);
#endif
}
#endif

}  // namespace grainflow::detail::simd

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
