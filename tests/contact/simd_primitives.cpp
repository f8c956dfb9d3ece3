// detail/simd.hpp's primitives against their definitions, on whichever
// backend this build takes (AVX-512, AVX2, NEON or plain loops: the test
// prints it): every one of the 256 masks of compress_store, compress_append,
// compress_index and expand_load, the transposes, and the lane-by-lane arithmetic, bit for
// bit. What it catches: a wrong table entry or lane order in a backend's
// permutations (the pair kernel's and the coarse-graining's tests see only
// the masks their scenes happen to make), and the 16-entry lookup.
// (Part of the `contact` test module and of the pair_rows_* modules.)
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>

#include <boost/test/unit_test.hpp>

#include <grainflow/detail/simd.hpp>

namespace simd = grainflow::detail::simd;

namespace {

std::array<double, 8> lanes(simd::V8 v) {
    std::array<double, 8> a;
    simd::storeu(a.data(), v);
    return a;
}

bool same(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

std::array<double, 8> random_lanes(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(-10, 10);
    std::array<double, 8> a;
    for (double& x : a) x = u(rng);
    return a;
}

}  // namespace

BOOST_AUTO_TEST_CASE(simd_compress_and_expand_every_mask) {
    BOOST_TEST_MESSAGE("simd backend: " << simd::name << " (GRAINFLOW_SIMD " << GRAINFLOW_SIMD << ")");
    std::mt19937_64 rng(7);
    const auto src = random_lanes(rng);
    const simd::V8 v = simd::loadu(src.data());
    std::size_t wrong = 0;
    for (unsigned m = 0; m < 256; ++m) {
        const unsigned n = simd::popcount(m);
        BOOST_TEST(n == static_cast<unsigned>(std::popcount(m)));
        // compress: the set lanes in order; the 8 slots of slack past them may be written
        std::array<double, 16> out;
        out.fill(-1.0);
        simd::compress_store(m, v, out.data());
        std::array<std::int32_t, 16> idx;
        idx.fill(-1);
        simd::compress_index(m, 1000, idx.data());
        unsigned k = 0;
        for (unsigned q = 0; q < 8; ++q)
            if ((m >> q) & 1u) {
                wrong += same(out[k], src[q]) ? 0 : 1;
                wrong += idx[k] == static_cast<std::int32_t>(1000 + q) ? 0 : 1;
                ++k;
            }
        for (std::size_t s = 8; s < 16; ++s) wrong += out[s] == -1.0 && idx[s] == -1 ? 0 : 1;  // no write past 8
#if GRAINFLOW_SIMD >= 1
        // compress_append: the same from a lane mask, and the count
        std::array<double, 16> app;
        app.fill(-1.0);
        const unsigned n_app = simd::compress_append(simd::mask_of(m), v, app.data());
        wrong += n_app == n ? 0 : 1;
        k = 0;
        for (unsigned q = 0; q < 8; ++q)
            if ((m >> q) & 1u) wrong += same(app[k++], src[q]) ? 0 : 1;
        for (std::size_t s = 8; s < 16; ++s) wrong += app[s] == -1.0 ? 0 : 1;
#endif
        // expand: lane q of m takes the next packed value, the others +0
        std::array<double, 16> packed;
        for (std::size_t s = 0; s < 16; ++s) packed[s] = 100.0 + static_cast<double>(s);
        const auto e = lanes(simd::expand_load(m, packed.data()));
        k = 0;
        for (unsigned q = 0; q < 8; ++q) {
            const double want = (m >> q) & 1u ? packed[k++] : 0.0;
            wrong += same(e[q], want) ? 0 : 1;
        }
        // and expand undoes compress on the set lanes
        const auto back = lanes(simd::expand_load(m, out.data()));
        for (unsigned q = 0; q < 8; ++q) wrong += same(back[q], (m >> q) & 1u ? src[q] : 0.0) ? 0 : 1;
    }
    BOOST_TEST(wrong == 0u);
}

// lookup: every index 0 .. 15 in every lane (16 shifts of a lane pattern
// that puts 8 different indices in the 8 lanes), and 1000 random index
// vectors, against the table's own entry, by the bits (the entries include
// -0, a NaN with a payload, a subnormal and infinities, which a lookup must
// move unchanged). Catches: a quarter or a half picked by the wrong index bit
// (AVX2's permutes and blends), a lane's pair index off by one, the two
// halves of the lanes swapped. (The plain-loop backend has no lookup: its
// coarse-graining runs the scalar twins.)
#if GRAINFLOW_SIMD >= 1
BOOST_AUTO_TEST_CASE(simd_lookup_every_index_in_every_lane) {
    std::array<double, 16> t;
    for (std::size_t k = 0; k < 16; ++k) t[k] = 1.0 + 0.125 * static_cast<double>(k) * static_cast<double>(k);
    t[3] = -0.0;
    t[7] = std::bit_cast<double>(std::uint64_t{0x7ff8000000001234});
    t[9] = 4.9e-324;
    t[12] = -INFINITY;
    t[15] = INFINITY;
    const simd::Table16 tab = simd::table16(t.data());
    std::size_t wrong = 0, checked = 0;
    auto check = [&](const std::array<double, 8>& idx) {
        const auto got = lanes(simd::lookup(tab, simd::index16(simd::loadu(idx.data()))));
        for (std::size_t q = 0; q < 8; ++q) {
            wrong += same(got[q], t[static_cast<std::size_t>(idx[q])]) ? 0 : 1;
            ++checked;
        }
    };
    for (unsigned shift = 0; shift < 16; ++shift) {
        std::array<double, 8> idx;
        for (unsigned q = 0; q < 8; ++q) idx[q] = static_cast<double>((5 * q + shift) % 16);
        check(idx);
        for (unsigned q = 0; q < 8; ++q) idx[q] = static_cast<double>(shift);  // every lane the same
        check(idx);
    }
    std::mt19937_64 rng(11);
    std::uniform_int_distribution<int> u(0, 15);
    for (int r = 0; r < 1000; ++r) {
        std::array<double, 8> idx;
        for (double& x : idx) x = static_cast<double>(u(rng));
        check(idx);
    }
    BOOST_TEST(checked == 8u * (32u + 1000u));
    BOOST_TEST(wrong == 0u);
}

// lookup_rows: 13 coefficients of a 16-interval table at each lane's
// interval (the coarse-graining's erf), given by coefficient and by interval,
// against the entries by the bits, for the same index vectors as above.
// Catches: AVX2's transpose giving a lane the wrong row or a coefficient the
// wrong column, the last group (coefficient 12) read from the padding.
BOOST_AUTO_TEST_CASE(simd_lookup_rows_every_index_in_every_lane) {
    constexpr int n = 13;
    std::array<double, 16 * 16> by_coef{}, by_row{};
    for (std::size_t j = 0; j < static_cast<std::size_t>(n); ++j)
        for (std::size_t k = 0; k < 16; ++k) {
            const double v = std::ldexp(1.0 + static_cast<double>(k), static_cast<int>(j)) + 0.001 * static_cast<double>(j);
            by_coef[16 * j + k] = by_row[16 * k + j] = v;
        }
    by_row[16 * 5 + 13] = by_row[16 * 5 + 14] = by_row[16 * 5 + 15] = 1e300;  // padding: never an output
    const auto tab = simd::rows16<n>(by_coef.data(), by_row.data());
    std::size_t wrong = 0, checked = 0;
    auto check = [&](const std::array<double, 8>& idx) {
        simd::V8 out[n];
        simd::lookup_rows(tab, simd::index16(simd::loadu(idx.data())), out);
        for (std::size_t j = 0; j < static_cast<std::size_t>(n); ++j) {
            const auto got = lanes(out[j]);
            for (std::size_t q = 0; q < 8; ++q) {
                wrong += same(got[q], by_coef[16 * j + static_cast<std::size_t>(idx[q])]) ? 0 : 1;
                ++checked;
            }
        }
    };
    for (unsigned shift = 0; shift < 16; ++shift) {
        std::array<double, 8> idx;
        for (unsigned q = 0; q < 8; ++q) idx[q] = static_cast<double>((5 * q + shift) % 16);
        check(idx);
    }
    std::mt19937_64 rng(12);
    std::uniform_int_distribution<int> u(0, 15);
    for (int r = 0; r < 200; ++r) {
        std::array<double, 8> idx;
        for (double& x : idx) x = static_cast<double>(u(rng));
        check(idx);
    }
    BOOST_TEST(checked == 8u * 13u * (16u + 200u));
    BOOST_TEST(wrong == 0u);
}
#endif

BOOST_AUTO_TEST_CASE(simd_transposes) {
    std::mt19937_64 rng(8);
    std::array<std::array<double, 8>, 8> a;
    simd::V8 r[8];
    for (std::size_t i = 0; i < 8; ++i) {
        a[i] = random_lanes(rng);
        r[i] = simd::loadu(a[i].data());
    }
    simd::transpose8(r);
    std::size_t wrong = 0;
    for (std::size_t i = 0; i < 8; ++i) {
        const auto c = lanes(r[i]);
        for (std::size_t j = 0; j < 8; ++j) wrong += same(c[j], a[j][i]) ? 0 : 1;
    }
    // 3 columns of 8 lanes -> 8 rows (x, y, z, 0) and back
    alignas(64) double rows[8][4];
    for (auto& row : rows)
        for (double& x : row) x = -1.0;
    simd::cols_to_rows4(simd::loadu(a[0].data()), simd::loadu(a[1].data()), simd::loadu(a[2].data()), rows);
    for (std::size_t q = 0; q < 8; ++q) {
        wrong += same(rows[q][0], a[0][q]) && same(rows[q][1], a[1][q]) && same(rows[q][2], a[2][q]) ? 0 : 1;
        wrong += same(rows[q][3], 0.0) ? 0 : 1;
    }
    simd::V8 x, y, z;
    simd::rows4_to_cols(&rows[0][0], x, y, z);
    const auto cx = lanes(x), cy = lanes(y), cz = lanes(z);
    for (std::size_t q = 0; q < 8; ++q)
        wrong += same(cx[q], a[0][q]) && same(cy[q], a[1][q]) && same(cz[q], a[2][q]) ? 0 : 1;
    BOOST_TEST(wrong == 0u);
}

BOOST_AUTO_TEST_CASE(simd_arithmetic_lane_by_lane) {
    std::mt19937_64 rng(9);
    std::size_t wrong = 0;
    for (int round = 0; round < 20; ++round) {
        const auto a = random_lanes(rng), b = random_lanes(rng), c = random_lanes(rng);
        const simd::V8 va = simd::loadu(a.data()), vb = simd::loadu(b.data()), vc = simd::loadu(c.data());
        const auto s = lanes(simd::add(va, vb)), d = lanes(simd::sub(va, vb)), p = lanes(simd::mul(va, vb));
        const auto al = lanes(simd::add_lanes<0x30>(vc, va, vb));
        const simd::mask8 lt = simd::lt(va, vb);
        for (unsigned q = 0; q < 8; ++q) {
            wrong += same(s[q], a[q] + b[q]) && same(d[q], a[q] - b[q]) && same(p[q], a[q] * b[q]) ? 0 : 1;
            wrong += same(al[q], (0x30u >> q) & 1u ? a[q] + b[q] : c[q]) ? 0 : 1;
            wrong += ((lt >> q) & 1u) == (a[q] < b[q] ? 1u : 0u) ? 0 : 1;
        }
        BOOST_TEST((lt & ~0xffu) == 0u);
        // a force row's sides: (fx, fy, s t, 0) and (-fx, -fy, s t, 0), or the row as it is
        alignas(32) double row[4] = {a[0], a[1], a[2], 0.0};
        alignas(32) double out[4][4];
        const simd::V4 r = simd::load4(row);
        simd::store4(out[0], simd::side_row<false, true>(r, b[0]));
        simd::store4(out[1], simd::side_row<true, true>(r, b[0]));
        simd::store4(out[2], simd::side_row<false, false>(r, 1.0));
        simd::store4(out[3], simd::add4(simd::side_row<true, false>(r, 1.0), r));
        wrong += same(out[0][0], a[0]) && same(out[0][1], a[1]) && same(out[0][2], a[2] * b[0]) ? 0 : 1;
        wrong += same(out[1][0], -a[0]) && same(out[1][1], -a[1]) && same(out[1][2], a[2] * b[0]) ? 0 : 1;
        wrong += same(out[2][0], a[0]) && same(out[2][1], a[1]) && same(out[2][2], a[2]) ? 0 : 1;
        wrong += same(out[3][0], -a[0] + a[0]) && same(out[3][2], a[2] + a[2]) ? 0 : 1;
        for (const auto& o : out) wrong += same(o[3], 0.0) ? 0 : 1;
    }
    BOOST_TEST(wrong == 0u);
    BOOST_TEST(simd::lanes_below(3) == 7u);
    BOOST_TEST(simd::lanes_below(0) == 0u);
    BOOST_TEST(simd::lanes_below(-2) == 0u);
    BOOST_TEST(simd::lanes_below(9) == 0xffu);
}
