// The row-staged pair kernel (detail/circle_rows.hpp) against the gathering
// kernel it replaced (reference::pair_kernel, kept as the reference in
// tests/reference_kernels.hpp) and the list-order scatter (reference::scatter_pair_forces): the same outputs, history
// and forces, bit for bit, on random pairs of which about half touch.
//
// What it catches: a wrong lane in the 8 x 8 transpose (the rows' fields go to
// the wrong column), a compaction that loses or reorders pairs (pairs apart
// mixed with touching ones in every group of 8), the blocks' tails (the
// scalar staging: np is not a multiple of 8 or of 64), a scatter that skips
// or doubles a side of a special pair, and rows that do not see a circle's
// radius (the general form: radii per circle).
// (Part of the `contact` test module: BOOST_TEST_MODULE is in hertz_history.cpp.
// Built alone as test_pair_rows_avx2 with GRAINFLOW_NO_AVX512 and as
// test_pair_rows_scalar with GRAINFLOW_NO_SIMD: the same checks on the other
// backends of detail/simd.hpp, the code an AVX2 CPU and a CPU without SIMD run.
// Every backend must give the gathering kernel's bits: no tolerance on any.)
#ifdef GRAINFLOW_PAIR_ROWS_MODULE
#define BOOST_TEST_MODULE pair_rows
#endif
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <boost/test/unit_test.hpp>

#include <grainflow/contact/hertz.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/detail/circle_rows.hpp>
#include <grainflow/detail/step_kernels.hpp>

#include "reference_kernels.hpp"

namespace gf = grainflow;

namespace {

struct Scene {
    std::size_t n = 0, np = 0;
    std::vector<double> x, y, vx, vy, w, rad;
    std::vector<gf::index_t> a, b;
    std::vector<double> r_eff, m_eff;
};

/// n circles on a jittered line, pairs of near neighbours at separations
/// either side of contact; `uniform`: one radius for all.
Scene make_scene(std::size_t n, std::size_t np, bool uniform, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::uniform_int_distribution<std::size_t> pick(0, n - 2);
    Scene s;
    s.n = n;
    s.np = np;
    for (std::size_t i = 0; i < n; ++i) {
        s.rad.push_back(uniform ? 0.5 : 0.5 + 0.2 * u(rng));
        s.x.push_back(static_cast<double>(i) * 0.3);
        s.y.push_back(0.0);
        s.vx.push_back(u(rng));
        s.vy.push_back(u(rng));
        s.w.push_back(3 * u(rng));
    }
    for (std::size_t k = 0; k < np; ++k) {
        const std::size_t i = pick(rng), j = i + 1;
        // put j at a distance of (0.9 .. 1.1) x the sum of radii from i: about half touch
        const double rs = s.rad[i] + s.rad[j], ang = 3.14159 * u(rng), dist = rs * (1.0 + 0.1 * u(rng));
        s.x[j] = s.x[i] + dist * std::cos(ang);
        s.y[j] = s.y[i] + dist * std::sin(ang);
        s.a.push_back(static_cast<gf::index_t>(i));
        s.b.push_back(static_cast<gf::index_t>(j));
        s.r_eff.push_back(s.rad[i] * s.rad[j] / rs);
        s.m_eff.push_back(0.5 + 0.25 * u(rng));
    }
    return s;
}

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

template <class Law, bool Uniform>
void check_same_bits(const Law& law, const Scene& s, std::size_t& touching) {
    constexpr std::size_t H = static_cast<std::size_t>(Law::history_size);
    const double dt = 1e-4, r_u = s.rad[0];
    const double r_eff_u = r_u * r_u / (r_u + r_u), m_eff_u = 0.6;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-1e-3, 1e-3);
    std::array<std::vector<double>, H> h0;
    for (auto& h : h0) {
        h.resize(s.np);
        for (double& v : h) v = u(rng);
    }
    // the reference: gathering kernel, then the list-order scatter
    std::vector<double> ofx(s.np), ofy(s.np), onx(s.np);
    auto h_ref = h0;
    std::array<double*, H> hp{};
    for (std::size_t q = 0; q < H; ++q) hp[q] = h_ref[q].data();
    gf::reference::pair_kernel<Uniform>(law, dt, s.np, s.a.data(), s.b.data(), s.r_eff.data(), s.m_eff.data(),
                                     s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), s.w.data(), s.rad.data(), r_u,
                                     r_eff_u, m_eff_u, ofx.data(), ofy.data(), onx.data(), hp);
    std::vector<double> fx(s.n, 0.0), fy(s.n, 0.0), tq(s.n, 0.0);
    gf::reference::scatter_pair_forces<Uniform>(s.np, s.a.data(), s.b.data(), ofx.data(), ofy.data(), onx.data(),
                                             s.rad.data(), r_u, fx.data(), fy.data(), tq.data());

    // the rows, the staged kernel and its fused scatter
    gf::detail::AlignedRows rows(s.n * gf::detail::row_width);
    gf::detail::fill_rows(s.n, s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), s.w.data(), s.rad.data(),
                          rows.data());
    std::vector<double> gfx(s.np, 7.0), gfy(s.np, 7.0), gnx(s.np, 7.0);  // 7: every output must be written
    auto h_new = h0;
    for (std::size_t q = 0; q < H; ++q) hp[q] = h_new[q].data();
    gf::detail::AlignedRows F(s.n * gf::detail::force_width, 0.0);  // the force rows, zero as between steps
    gf::detail::SpecialPairs none;
    auto sink = [&](const auto& blk, std::size_t k0) {
        gf::detail::scatter_block<Uniform>(blk, k0, s.a.data() + k0, s.b.data() + k0, s.rad.data(), r_u, F.data(),
                                           none);
    };
    gf::detail::pair_kernel_rows<Uniform>(law, dt, s.np, s.a.data(), s.b.data(), s.r_eff.data(), s.m_eff.data(),
                                          rows.data(), r_eff_u, m_eff_u, gfx.data(), gfy.data(), gnx.data(), hp,
                                          sink);
    std::vector<double> sx(s.n, 7.0), sy(s.n, 7.0), st(s.n, 7.0);  // 7: unpack_forces must write every circle
    gf::detail::unpack_forces(s.n, F.data(), sx.data(), sy.data(), st.data());
    std::size_t left = 0;  // the rows are zero again for the next step
    for (const double v : F) left += v != 0.0 ? 1 : 0;
    BOOST_TEST(left == 0u);
    std::size_t out_diff = 0, force_diff = 0;
    for (std::size_t k = 0; k < s.np; ++k) {
        out_diff += bits(ofx[k]) != bits(gfx[k]) || bits(ofy[k]) != bits(gfy[k]) || bits(onx[k]) != bits(gnx[k]);
        for (std::size_t q = 0; q < H; ++q) out_diff += bits(h_ref[q][k]) != bits(h_new[q][k]);
        touching += ofx[k] != 0.0 ? 1 : 0;
    }
    for (std::size_t i = 0; i < s.n; ++i)
        force_diff += bits(fx[i]) != bits(sx[i]) || bits(fy[i]) != bits(sy[i]) || bits(tq[i]) != bits(st[i]);
    BOOST_TEST(out_diff == 0u);  // the same operations on the same operands: no tolerance
    BOOST_TEST(force_diff == 0u);
}

}  // namespace

BOOST_AUTO_TEST_CASE(the_row_kernel_gives_the_gathering_kernels_bits) {
    gf::contact::HertzHistory friction;
    gf::contact::Hertz frictionless;
    // 64 x 3 + 13 pairs: full blocks, a tail block, a scalar tail of 5
    for (const std::size_t np : {std::size_t{205}, std::size_t{64}, std::size_t{7}}) {
        const Scene general = make_scene(120, np, false, 11 + np);
        const Scene uniform = make_scene(120, np, true, 12 + np);
        std::size_t touching = 0;
        check_same_bits<gf::contact::HertzHistory, false>(friction, general, touching);
        check_same_bits<gf::contact::HertzHistory, true>(friction, uniform, touching);
        check_same_bits<gf::contact::Hertz, false>(frictionless, general, touching);
        check_same_bits<gf::contact::Hertz, true>(frictionless, uniform, touching);
        // both kinds of pair are there (4 runs): the compaction is exercised
        BOOST_TEST(touching > np);
        BOOST_TEST(touching < 3 * np);
    }
}

BOOST_AUTO_TEST_CASE(the_fused_scatter_skips_exactly_the_deferred_sides) {
    // special pairs with a deferred side: the fused scatter must add every
    // other side, in list order; the deferred sides added afterwards (as the
    // step's serial section does) must then give the serial bits
    const Scene s = make_scene(90, 300, false, 5);
    gf::contact::HertzHistory law;
    const double dt = 1e-4;
    std::array<std::vector<double>, 2> h{std::vector<double>(s.np, 0.0), std::vector<double>(s.np, 0.0)};
    std::array<double*, 2> hp{h[0].data(), h[1].data()};
    std::vector<double> ofx(s.np), ofy(s.np), onx(s.np);
    gf::detail::AlignedRows F(s.n * gf::detail::force_width, 0.0);
    gf::detail::AlignedRows rows(s.n * gf::detail::row_width);
    gf::detail::fill_rows(s.n, s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), s.w.data(), s.rad.data(),
                          rows.data());
    // every 7th pair special, its deferred sides cycling a, b, both
    std::vector<gf::index_t> special;
    std::vector<unsigned char> defer;
    for (std::size_t k = 3; k < s.np; k += 7) {
        special.push_back(static_cast<gf::index_t>(k));
        defer.push_back(static_cast<unsigned char>(1 + (k / 7) % 3));
    }
    std::vector<gf::neighbor::ScatterPlan::DeferredSide> kept;  // the deferred sides' rows, as the step keeps them
    gf::detail::SpecialPairs sp{special.data(), defer.data(), 0, special.size(), &kept};
    auto sink = [&](const auto& blk, std::size_t k0) {
        gf::detail::scatter_block<false>(blk, k0, s.a.data() + k0, s.b.data() + k0, s.rad.data(), 0.0, F.data(),
                                         sp);
    };
    gf::detail::pair_kernel_rows<false>(law, dt, s.np, s.a.data(), s.b.data(), s.r_eff.data(), s.m_eff.data(),
                                        rows.data(), 0.0, 0.0, ofx.data(), ofy.data(), onx.data(), hp, sink);
    // the serial reference from the same outputs
    std::vector<double> rx(s.n, 0.0), ry(s.n, 0.0), rt(s.n, 0.0);
    gf::reference::scatter_pair_forces<false>(s.np, s.a.data(), s.b.data(), ofx.data(), ofy.data(), onx.data(),
                                           s.rad.data(), 0.0, rx.data(), ry.data(), rt.data());
    // before the deferred sides: the circles of a deferred side lack that term
    std::size_t lacking = 0;
    for (std::size_t i = 0; i < s.n; ++i) lacking += bits(F[gf::detail::force_width * i]) != bits(rx[i]) ? 1 : 0;
    BOOST_TEST(lacking > 0u);
    gf::detail::AlignedRows G = F;  // the owned sides only, for the kept rows below
    // the deferred sides in list order: now every circle has the serial bits
    // (each circle's terms in list order, as long as a circle's deferred terms
    // come after all its owned ones; here the same circle may have both, so
    // compare with a tolerance of a few ulps of the largest term instead)
    for (std::size_t s_ = 0; s_ < special.size(); ++s_) {
        const auto k = static_cast<std::size_t>(special[s_]);
        if (defer[s_] & gf::neighbor::ScatterPlan::defer_a)
            gf::reference::scatter_pair_side<false>(k, 0, s.a.data(), s.b.data(), ofx.data(), ofy.data(), onx.data(),
                                                 s.rad.data(), 0.0, F.data());
        if (defer[s_] & gf::neighbor::ScatterPlan::defer_b)
            gf::reference::scatter_pair_side<false>(k, 1, s.a.data(), s.b.data(), ofx.data(), ofy.data(), onx.data(),
                                                 s.rad.data(), 0.0, F.data());
    }
    std::vector<double> fx(s.n), fy(s.n), tq(s.n);
    gf::detail::unpack_forces(s.n, F.data(), fx.data(), fy.data(), tq.data());
    // the rows the fused scatter kept for the deferred sides (what the step
    // adds after its barrier) give the bits of those sides added from the
    // stored outputs: catches a kept row with a wrong sign, radius or circle,
    // or a deferred side neither added nor kept
    gf::detail::add_deferred(kept, G.data());
    std::vector<double> kx(s.n), ky(s.n), kt(s.n);
    gf::detail::unpack_forces(s.n, G.data(), kx.data(), ky.data(), kt.data());
    BOOST_TEST(!kept.empty());
    BOOST_TEST(kx == fx);
    BOOST_TEST(ky == fy);
    BOOST_TEST(kt == tq);
    double worst = 0, scale = 0;
    for (std::size_t i = 0; i < s.n; ++i) {
        worst = std::max({worst, std::abs(fx[i] - rx[i]), std::abs(fy[i] - ry[i]), std::abs(tq[i] - rt[i])});
        scale = std::max({scale, std::abs(rx[i]), std::abs(ry[i]), std::abs(rt[i])});
    }
    BOOST_TEST(scale > 0.0);
    BOOST_TEST(worst <= 1e-13 * scale);  // a reordering of a few terms: rounding only, and no side lost or doubled
}
