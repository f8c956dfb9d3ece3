// The pair kernel's staging and unstaging (include/grainflow/detail/circle_rows.hpp,
// stage_pairs and unstage_pairs) written with each SIMD library Debian
// packages, timed on the same pairs (issue 33's prototype; the choice it
// informs: docs/architecture.md, "SIMD: one source per kernel"):
//   grainflow  the library's own, over detail/simd.hpp (row loads, an 8 x 8
//              transpose, compress-store; expand-load back);
//   hwy-store  Highway 1.0.3 (libhwy-dev), static dispatch for the compile
//              flags: the columns by GatherIndex (Highway has no transpose),
//              CompressStore, the expand by TableLookupLanes over a table of
//              each mask's lane indices (1.0.3 has no Expand);
//   hwy-whole  the same with Compress and a whole StoreU in place of
//              CompressStore (the block has 8 doubles of slack);
//   xsimd      xsimd 8.1 (libxsimd-dev): the columns by batch::gather; it has
//              no compress, no expand and no mask-to-bits, so those are lane
//              loops.
// Between staging and unstaging a stand-in law writes outputs from every
// staged column. Each variant's outputs and history after one pass are
// checked against the library's, bit for bit, before anything is timed
// (exit 1 on a difference).
//
// Not built by default: -DGRAINFLOW_BUILD_SIMD_PROTOTYPES=ON (needs
// libhwy-dev and libxsimd-dev; Highway's AVX2 target also needs -maes
// -mpclmul, which CMakeLists.txt adds), then
//   build/release/benchmarks/stage_unstage [--rounds R] [--passes P]
// Prints ns per pair (stage + stand-in law + unstage) for each variant: the
// median over R rounds, the variants in turn within a round, each round P
// passes over every pair; min and max.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <hwy/highway.h>
#include <xsimd/xsimd.hpp>

#include <grainflow/detail/circle_rows.hpp>

namespace gd = grainflow::detail;
namespace hn = hwy::HWY_NAMESPACE;
using grainflow::index_t;

namespace {

constexpr std::size_t H = 2;  // history columns (HertzHistory)
using Block = gd::Block<H>;
using C = Block;

/// What one variant produces for one block of 64 pairs: the staged columns
/// (rx, ry, dvx, dvy, roll, rs), the history, the touching indices, and the
/// unstaged outputs.
struct Pairs {
    std::size_t n_circles = 0;
    gd::AlignedRows rows;
    std::vector<index_t> A, B;
    std::vector<double> h0, h1, fx, fy, nx;  // per pair: history in, outputs out
};

/// Discs of radius 0.5 on a jittered triangular lattice of spacing 0.98 (a
/// settled bed's density), and every pair closer than 1.2 (a neighbour list's
/// skin): 78 % of them touch.
Pairs make_pairs(std::size_t side, unsigned seed) {
    Pairs p;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> jit(-0.03, 0.03), vel(-1.0, 1.0);
    std::vector<double> x, y;
    const double a = 0.98;
    for (std::size_t j = 0; j < side; ++j)
        for (std::size_t i = 0; i < side; ++i) {
            x.push_back(a * (static_cast<double>(i) + 0.5 * static_cast<double>(j % 2)) + jit(rng));
            y.push_back(a * std::sqrt(3.0) / 2 * static_cast<double>(j) + jit(rng));
        }
    p.n_circles = x.size();
    p.rows.assign(p.n_circles * gd::row_width, 0.0);
    for (std::size_t k = 0; k < p.n_circles; ++k) {
        double* r = p.rows.data() + k * gd::row_width;
        r[0] = x[k];
        r[1] = y[k];
        r[2] = vel(rng);
        r[3] = vel(rng);
        r[4] = 0.5 * vel(rng);
        r[5] = 0.5;
    }
    // pairs by rows of the lattice: circle k against the later ones within 3 rows
    for (std::size_t k = 0; k < p.n_circles; ++k)
        for (std::size_t q = k + 1; q < std::min(p.n_circles, k + 3 * side + 2); ++q) {
            const double dx = x[k] - x[q], dy = y[k] - y[q];
            if (dx * dx + dy * dy < 1.2 * 1.2) {
                p.A.push_back(static_cast<index_t>(k));
                p.B.push_back(static_cast<index_t>(q));
            }
        }
    const std::size_t n = p.A.size();
    p.h0.resize(n);
    p.h1.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
        p.h0[k] = 1e-3 * vel(rng);
        p.h1[k] = 1e-3 * vel(rng);
    }
    p.fx.assign(n, 0.0);
    p.fy.assign(n, 0.0);
    p.nx.assign(n, 0.0);
    return p;
}

/// The law's stand-in between staging and unstaging: outputs that depend on
/// every staged column and the history, so that a wrong column shows.
void fake_law(Block& b) {
    for (std::size_t k = 0; k < b.m; ++k) {
        b.col[C::fx][k] = b.col[C::rx][k] * 3 + b.col[C::dvx][k] + b.col[C::roll][k] + b.hist[0][k];
        b.col[C::fy][k] = b.col[C::ry][k] * 3 + b.col[C::dvy][k] + b.col[C::rs][k] + b.hist[1][k];
        b.col[C::nxft][k] = static_cast<double>(b.touching[k]);
        b.hist[0][k] += 1.0;
        b.hist[1][k] -= 1.0;
    }
}

// ---- grainflow: the library's own stage_pairs and unstage_pairs -------------------------

struct Grainflow {
    static constexpr const char* name = "grainflow";
    static void stage(std::size_t n, const index_t* A, const index_t* B, const double* rows,
                      const std::array<double*, H>& hist, double* fx, double* fy, double* nx, Block& b) {
        gd::stage_pairs<true, H>(n, A, B, rows, nullptr, nullptr, hist, fx, fy, nx, b);
    }
    static void unstage(const Block& b, const std::array<double*, H>& hist, double* fx, double* fy, double* nx) {
        gd::unstage_pairs<H>(b, hist, fx, fy, nx);
    }
};

// The pairs left over (fewer than 8 at a block's end) are the library's
// scalar loops in every variant (detail::stage_rest, unstage_rest): only the
// 8-at-a-time part differs.

// ---- Highway -----------------------------------------------------------------------------

/// Whole: Compress and a whole store (the block has 8 doubles of slack);
/// else CompressStore (AVX-512: vcompresspd to memory, microcoded on Zen 4
/// and 5; AVX2: Highway's own Compress and a whole store).
template <bool Whole>
struct Highway {
    static constexpr const char* name = Whole ? "hwy-whole" : "hwy-store";
    using D = hn::ScalableTag<double>;
    using DI = hn::RebindToSigned<D>;
    static size_t lanes() { return hn::Lanes(D()); }
    /// expand: for each mask of a vector's lanes, the source lane of each
    /// lane (the k-th set lane takes element k), 0 where unset
    struct ExpandTable {
        std::vector<std::int64_t> idx;  // (1 << N) x N
        ExpandTable() {
            const size_t N = lanes();
            idx.assign((size_t{1} << N) * N, 0);
            for (size_t m = 0; m < (size_t{1} << N); ++m) {
                std::int64_t k = 0;
                for (size_t l = 0; l < N; ++l)
                    if (m >> l & 1u) idx[m * N + l] = k++;
            }
        }
    };
    static const ExpandTable& table() {
        static const ExpandTable t;
        return t;
    }
    static void stage(std::size_t n, const index_t* A, const index_t* B, const double* rows,
                      const std::array<double*, H>& hist, double* fx, double* fy, double* nx, Block& b) {
        const D d;
        const DI di;
        const size_t N = hn::Lanes(d);
        std::size_t k = 0, m = 0;
        for (; k + 8 <= n; k += 8) {
            unsigned t8 = 0;
            for (size_t h = 0; h < 8; h += N) {
                // the pairs' row offsets, as 64-bit indices (doubles)
                alignas(64) std::int64_t ia[8], ib[8];
                for (size_t l = 0; l < N; ++l) {
                    ia[l] = static_cast<std::int64_t>(A[k + h + l]) * static_cast<std::int64_t>(gd::row_width);
                    ib[l] = static_cast<std::int64_t>(B[k + h + l]) * static_cast<std::int64_t>(gd::row_width);
                }
                const auto va = hn::Load(di, ia), vb = hn::Load(di, ib);
                auto col = [&](int c) { return std::make_pair(hn::GatherIndex(d, rows + c, va), hn::GatherIndex(d, rows + c, vb)); };
                const auto [x0, x1] = col(0);
                const auto [y0, y1] = col(1);
                const auto [u0, u1] = col(2);
                const auto [v0, v1] = col(3);
                const auto [w0, w1] = col(4);
                const auto [r0, r1] = col(5);
                const auto rx = hn::Sub(x0, x1), ry = hn::Sub(y0, y1), rs = hn::Add(r0, r1);
                const auto t = hn::Lt(hn::Add(hn::Mul(rx, rx), hn::Mul(ry, ry)), hn::Mul(rs, rs));
                auto put = [&](auto v, double* dst) {
                    if constexpr (Whole) hn::StoreU(hn::Compress(v, t), d, dst);
                    else hn::CompressStore(v, t, d, dst);
                };
                const size_t c = hn::CountTrue(d, t);
                put(rx, b.col[C::rx] + m);
                put(ry, b.col[C::ry] + m);
                put(hn::Sub(u0, u1), b.col[C::dvx] + m);
                put(hn::Sub(v0, v1), b.col[C::dvy] + m);
                put(hn::Add(w0, w1), b.col[C::roll] + m);
                put(rs, b.col[C::rs] + m);
                for (std::size_t q = 0; q < H; ++q) put(hn::LoadU(d, hist[q] + k + h), b.hist[q].data() + m);
                const auto pos = hn::Iota(di, static_cast<std::int64_t>(k + h));
                alignas(64) std::int64_t pk[8] = {};
                if constexpr (Whole) hn::StoreU(hn::Compress(pos, hn::RebindMask(di, t)), di, pk);
                else hn::CompressStore(pos, hn::RebindMask(di, t), di, pk);
                for (size_t q = 0; q < c; ++q) b.touching[m + q] = static_cast<index_t>(pk[q]);
                alignas(8) std::uint8_t bits[8] = {};
                hn::StoreMaskBits(d, t, bits);
                t8 |= static_cast<unsigned>(bits[0]) << h;
                m += c;
            }
            b.mask[k / 8] = static_cast<unsigned char>(t8);
        }
        b.k_vec = k;
        b.m_vec = m;
        gd::stage_rest<true, H>(k, n, A, B, rows, nullptr, nullptr, hist, fx, fy, nx, b);
    }
    static void unstage(const Block& b, const std::array<double*, H>& hist, double* fx, double* fy, double* nx) {
        const D d;
        const DI di;
        const size_t N = hn::Lanes(d);
        const std::int64_t* idx = table().idx.data();
        std::size_t m = 0;
        for (std::size_t k = 0; k < b.k_vec; k += 8) {
            const unsigned t8 = b.mask[k / 8];
            for (size_t h = 0; h < 8; h += N) {
                const unsigned t = (t8 >> h) & ((1u << N) - 1u);
                const auto ix = hn::SetTableIndices(d, idx + static_cast<size_t>(t) * N);
                alignas(8) std::uint8_t bits[8] = {static_cast<std::uint8_t>(t)};
                const auto keep = hn::LoadMaskBits(d, bits);
                auto expand = [&](const double* src, double* dst) {
                    hn::StoreU(hn::IfThenElseZero(keep, hn::TableLookupLanes(hn::LoadU(d, src), ix)), d, dst);
                };
                expand(b.col[C::fx] + m, fx + k + h);
                expand(b.col[C::fy] + m, fy + k + h);
                expand(b.col[C::nxft] + m, nx + k + h);
                for (std::size_t q = 0; q < H; ++q) expand(b.hist[q].data() + m, hist[q] + k + h);
                m += static_cast<std::size_t>(__builtin_popcount(t));
            }
        }
        (void)di;
        gd::unstage_rest<H>(b, hist, fx, fy, nx);
    }
};

// ---- xsimd -------------------------------------------------------------------------------

struct Xsimd {
    static constexpr const char* name = "xsimd";
    using Bd = xsimd::batch<double>;
    using Bi = xsimd::batch<std::int64_t>;
    static constexpr std::size_t N = Bd::size;
    static void stage(std::size_t n, const index_t* A, const index_t* B, const double* rows,
                      const std::array<double*, H>& hist, double* fx, double* fy, double* nx, Block& b) {
        std::size_t k = 0, m = 0;
        for (; k + 8 <= n; k += 8) {
            unsigned t8 = 0;
            for (std::size_t h = 0; h < 8; h += N) {
                alignas(64) std::int64_t ia[8], ib[8];
                for (std::size_t l = 0; l < N; ++l) {
                    ia[l] = static_cast<std::int64_t>(A[k + h + l]) * static_cast<std::int64_t>(gd::row_width);
                    ib[l] = static_cast<std::int64_t>(B[k + h + l]) * static_cast<std::int64_t>(gd::row_width);
                }
                const Bi va = Bi::load_aligned(ia), vb = Bi::load_aligned(ib);
                auto g = [&](int c, const Bi& v) { return Bd::gather(rows + c, v); };
                const Bd rx = g(0, va) - g(0, vb), ry = g(1, va) - g(1, vb), rs = g(5, va) + g(5, vb);
                const Bd dvx = g(2, va) - g(2, vb), dvy = g(3, va) - g(3, vb), roll = g(4, va) + g(4, vb);
                const auto tm = (rx * rx + ry * ry) < (rs * rs);
                // (8.1 has no mask-to-bits: the lanes as bools)
                alignas(64) bool lane_in[8];
                tm.store_aligned(lane_in);
                unsigned t = 0;
                for (std::size_t l = 0; l < N; ++l) t |= static_cast<unsigned>(lane_in[l]) << l;
                // no compress in xsimd 8.1: each batch stored, the set lanes copied
                alignas(64) double s[8][8];
                rx.store_aligned(s[0]);
                ry.store_aligned(s[1]);
                dvx.store_aligned(s[2]);
                dvy.store_aligned(s[3]);
                roll.store_aligned(s[4]);
                rs.store_aligned(s[5]);
                std::size_t c = m;
                for (unsigned bits = t; bits; bits &= bits - 1) {
                    const unsigned l = static_cast<unsigned>(__builtin_ctz(bits));
                    b.col[C::rx][c] = s[0][l];
                    b.col[C::ry][c] = s[1][l];
                    b.col[C::dvx][c] = s[2][l];
                    b.col[C::dvy][c] = s[3][l];
                    b.col[C::roll][c] = s[4][l];
                    b.col[C::rs][c] = s[5][l];
                    for (std::size_t q = 0; q < H; ++q) b.hist[q][c] = hist[q][k + h + l];
                    b.touching[c] = static_cast<index_t>(k + h + l);
                    ++c;
                }
                t8 |= t << h;
                m = c;
            }
            b.mask[k / 8] = static_cast<unsigned char>(t8);
        }
        b.k_vec = k;
        b.m_vec = m;
        gd::stage_rest<true, H>(k, n, A, B, rows, nullptr, nullptr, hist, fx, fy, nx, b);
    }
    static void unstage(const Block& b, const std::array<double*, H>& hist, double* fx, double* fy, double* nx) {
        std::size_t m = 0;
        for (std::size_t k = 0; k < b.k_vec; k += 8) {
            const unsigned t = b.mask[k / 8];
            // no expand: zeros, then the set lanes
            const Bd z(0.0);
            for (std::size_t h = 0; h < 8; h += N) {
                z.store_unaligned(fx + k + h);
                z.store_unaligned(fy + k + h);
                z.store_unaligned(nx + k + h);
                for (std::size_t q = 0; q < H; ++q) z.store_unaligned(hist[q] + k + h);
            }
            for (unsigned bits = t; bits; bits &= bits - 1) {
                const std::size_t j = k + static_cast<unsigned>(__builtin_ctz(bits));
                fx[j] = b.col[C::fx][m];
                fy[j] = b.col[C::fy][m];
                nx[j] = b.col[C::nxft][m];
                for (std::size_t q = 0; q < H; ++q) hist[q][j] = b.hist[q][m];
                ++m;
            }
        }
        gd::unstage_rest<H>(b, hist, fx, fy, nx);
    }
};

/// One pass over every pair, 64 at a time: stage, the stand-in law, unstage.
/// Returns the touching pairs staged.
template <class V>
std::size_t pass(Pairs& p, Block& b) {
    const std::size_t n = p.A.size();
    std::size_t touching = 0;
    for (std::size_t k0 = 0; k0 < n; k0 += Block::size) {
        const std::size_t nb = std::min(Block::size, n - k0);
        const std::array<double*, H> hist{p.h0.data() + k0, p.h1.data() + k0};
        b.m = b.m_vec = b.k_vec = 0;
        V::stage(nb, p.A.data() + k0, p.B.data() + k0, p.rows.data(), hist, p.fx.data() + k0, p.fy.data() + k0,
                 p.nx.data() + k0, b);
        touching += b.m;
        fake_law(b);
        V::unstage(b, hist, p.fx.data() + k0, p.fy.data() + k0, p.nx.data() + k0);
    }
    return touching;
}

/// The bits of everything one pass gives (outputs and history after it).
std::vector<std::uint64_t> bits_of(const Pairs& p) {
    std::vector<std::uint64_t> v;
    for (const auto* col : {&p.fx, &p.fy, &p.nx, &p.h0, &p.h1})
        for (double x : *col) {
            std::uint64_t u;
            std::memcpy(&u, &x, 8);
            v.push_back(u);
        }
    return v;
}

template <class V>
bool check(const Pairs& base, const std::vector<std::uint64_t>& want, std::size_t want_touching) {
    Pairs p = base;
    Block b{};
    const std::size_t t = pass<V>(p, b);
    const bool ok = t == want_touching && bits_of(p) == want;
    std::printf("  %-10s %s (touching %zu)\n", V::name, ok ? "the same bits as grainflow's" : "DIFFERS", t);
    return ok;
}

/// ns per pair of P passes over every pair (one round), from a fresh copy of the pairs
template <class V>
double time_it(const Pairs& base, int passes) {
    Pairs p = base;
    Block b{};
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t sink = 0;
    for (int q = 0; q < passes; ++q) sink += pass<V>(p, b);
    const auto t1 = std::chrono::steady_clock::now();
    if (sink == 0) std::printf("(no pairs)\n");
    return std::chrono::duration<double, std::nano>(t1 - t0).count() /
           (static_cast<double>(passes) * static_cast<double>(p.A.size()));
}

}  // namespace

int main(int argc, char** argv) {
    int rounds = 7, passes = 20;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--rounds") rounds = std::atoi(argv[i + 1]);
        else if (a == "--passes") passes = std::atoi(argv[i + 1]);
        else {
            std::fprintf(stderr, "stage_unstage: unknown option '%s' (--rounds R, --passes P)\n", argv[i]);
            return 2;
        }
    }
    if (rounds < 1 || passes < 1) {
        std::fprintf(stderr, "stage_unstage: --rounds and --passes must be >= 1, got %d and %d\n", rounds, passes);
        return 2;
    }
    const Pairs base = make_pairs(120, 1);
    std::printf("stage_unstage: %zu circles, %zu pairs; grainflow's backend GRAINFLOW_SIMD = %d, Highway's target %s "
                "(%zu doubles a vector), xsimd's %s (%zu)\n",
                base.n_circles, base.A.size(), GRAINFLOW_SIMD, hwy::TargetName(HWY_TARGET), Highway<true>::lanes(),
                xsimd::default_arch::name(), Xsimd::N);
    Pairs ref = base;
    Block b{};
    const std::size_t touching = pass<Grainflow>(ref, b);
    const auto want = bits_of(ref);
    std::printf("checks (one pass: stage, a stand-in law, unstage):\n");
    bool ok = check<Highway<false>>(base, want, touching);
    ok = check<Highway<true>>(base, want, touching) && ok;
    ok = check<Xsimd>(base, want, touching) && ok;
    if (!ok) return 1;
    std::printf("ns per pair, stage + stand-in law + unstage, median [min, max] of %d rounds of %d passes:\n", rounds,
                passes);
    auto report = [&](const char* name, std::vector<double> v) {
        std::sort(v.begin(), v.end());
        std::printf("  %-10s %.3f [%.3f, %.3f]\n", name, v[v.size() / 2], v.front(), v.back());
    };
    // in turn, so that a slow minute of the machine falls on all three
    std::vector<double> g, hs, hw, x;
    for (int r = 0; r < rounds; ++r) {
        g.push_back(time_it<Grainflow>(base, passes));
        hs.push_back(time_it<Highway<false>>(base, passes));
        hw.push_back(time_it<Highway<true>>(base, passes));
        x.push_back(time_it<Xsimd>(base, passes));
    }
    report(Grainflow::name, g);
    report(Highway<false>::name, hs);
    report(Highway<true>::name, hw);
    report(Xsimd::name, x);
    return 0;
}
