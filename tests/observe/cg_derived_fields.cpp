// observe::CoarseGrain's fields that the other coarse-graining tests leave
// without a numeric check (issue 30): kinetic_stress_yy, speed, shear_stress,
// mu, and the per-frame means mu_frames, shear_rate_frames and
// inertial_number_frames, with the mu(I) table built from the averaged
// fields. Each against values worked out here from the formulas of
// docs/physics.md, "Coarse-graining" (the kernel written out below, not the
// observer's cg::Kernel): a gas of circles with prescribed velocities (direct
// sums over the circles), a dense lattice under simple shear with a known
// velocity spread, and a lattice of hand-built contact legs of a prescribed
// uniform stress, over frames whose averages differ from one another.
// Linked into test_coarse_grain (and its scalar and AVX2 builds) with
// tests/observe/coarse_grain.cpp, which holds the module's main.
#include <boost/test/unit_test.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "cg_test_grid.hpp"
#include <grainflow/observe/coarse_grain.hpp>

#include "support.hpp"

namespace {

namespace gf = grainflow;
using gf::observe::CoarseGrain;
using gf::observe::CoarseGrainDef;
using gf::observe::FieldSet;
using gf::observe::StressLeg;

constexpr double kw = 1.414, kc = 3.0;  // the study's kernel (CoarseGrainDef's defaults)

/// W(r) = exp(-|r|^2/w^2) / (pi w^2 (1 - exp(-c^2))) for |r| < c w, else 0
/// (docs/physics.md, "Coarse-graining"), written here so that a wrong
/// normalisation or cut in the observer's kernel shows.
double kernel_W(double dx, double dy) {
    const double q = (dx * dx + dy * dy) / (kw * kw);
    if (q >= kc * kc) return 0.0;
    return std::exp(-q) / (std::numbers::pi * kw * kw * (1.0 - std::exp(-kc * kc)));
}

/// Circles given by hand (their CircleView: mass = area, density 1).
struct Gas {
    std::vector<double> x, y, vx, vy, om, r, m;
    void add(double cx, double cy, double radius, double u, double v) {
        x.push_back(cx);
        y.push_back(cy);
        vx.push_back(u);
        vy.push_back(v);
        om.push_back(0.0);
        r.push_back(radius);
        m.push_back(std::numbers::pi * radius * radius);
    }
    gf::CircleView view() const {
        return {x.data(), y.data(), vx.data(), vy.data(), om.data(), r.data(), m.data(),
                nullptr,  nullptr,  nullptr,   x.size()};
    }
};

/// Touching circles of radius `radius` on a triangular lattice over
/// [-half, half]^2, at rest; `row` receives each circle's row number.
Gas triangular_lattice(double radius, double half, std::vector<int>& row) {
    Gas g;
    const double a = 2 * radius, dy = a * std::sqrt(3.0) / 2;
    int j = 0;
    for (double y = -half; y <= half; y += dy, ++j)
        for (double x = -half + (j % 2 ? 0.5 * a : 0.0); x <= half; x += a) {
            g.add(x, y, radius, 0.0, 0.0);
            row.push_back(j);
        }
    return g;
}

using cg_test::grid_def;

double max_abs(const Eigen::ArrayXXd& a) {
    double m = 0;
    for (Eigen::Index k = 0; k < a.size(); ++k) gtest::keep_worst(m, std::fabs(a(k)));
    return m;
}

/// One frame's sums at a point by the formulas of docs/physics.md, directly
/// over the circles: phi, v, and the kinetic stress in its two-pass form
/// -sum A (v_a - v) (x) (v_a - v) W (the observer's is one-pass, from
/// sum A v v W - phi v v), and sum A v_y^2 W, the size the one-pass form
/// cancels from.
struct Direct {
    double phi = 0, vx = 0, vy = 0, kxx = 0, kxy = 0, kyy = 0, vyy = 0;
};
Direct direct_sums(const Gas& g, double px, double py) {
    Direct d;
    double mx = 0, my = 0;
    for (std::size_t a = 0; a < g.x.size(); ++a) {
        const double W = kernel_W(px - g.x[a], py - g.y[a]), A = std::numbers::pi * g.r[a] * g.r[a];
        d.phi += A * W;
        mx += A * g.vx[a] * W;
        my += A * g.vy[a] * W;
        d.vyy += A * g.vy[a] * g.vy[a] * W;
    }
    if (d.phi == 0) return d;
    d.vx = mx / d.phi;
    d.vy = my / d.phi;
    for (std::size_t a = 0; a < g.x.size(); ++a) {
        const double W = kernel_W(px - g.x[a], py - g.y[a]), A = std::numbers::pi * g.r[a] * g.r[a];
        const double ux = g.vx[a] - d.vx, uy = g.vy[a] - d.vy;
        d.kxx -= A * ux * ux * W;
        d.kxy -= A * ux * uy * W;
        d.kyy -= A * uy * uy * W;
    }
    return d;
}

// ---- a stress tensor's invariants, as docs/physics.md defines them ----------------------------

struct Stress {
    double xx, xy, yx, yy;
};
double pressure_of(const Stress& s) { return -0.5 * (s.xx + s.yy); }
/// |tau| = sqrt(((s_xx - s_yy)/2)^2 + s_xy^2), s_xy the symmetric part (s_xy + s_yx)/2.
double tau_of(const Stress& s) { return std::hypot(0.5 * (s.xx - s.yy), 0.5 * (s.xy + s.yx)); }

/// Crossed legs of length L at every site of a square lattice of spacing a
/// over [-8, 8]^2 (the kernel's reach, 4.24, of the grid [-1, 1]^2 inside),
/// with forces that give the uniform contact stress s = -(1/a^2) sum f (x) l:
/// an x-leg l = (L, 0) with f = -(s_xx, s_yx) a^2 / L, a y-leg l = (0, L) with
/// f = -(s_xy, s_yy) a^2 / L. ((f (x) l)_ab = f_a l_b: StressLeg.)
std::vector<StressLeg> legs_of_stress(const Stress& s) {
    const double a = 0.25, L = 0.2, k = a * a / L;
    std::vector<StressLeg> legs;
    for (int i = -32; i <= 32; ++i)
        for (int j = -32; j <= 32; ++j) {
            const double x = a * i, y = a * j;
            legs.push_back({x - 0.5 * L, y, L, 0.0, -s.xx * k, -s.yx * k});
            legs.push_back({x, y - 0.5 * L, 0.0, L, -s.xy * k, -s.yy * k});
        }
    return legs;
}

}  // namespace

// ---- the kinetic fields: a gas, by direct sums ------------------------------------------------------

BOOST_AUTO_TEST_CASE(kinetic_stress_yy_and_speed_of_a_gas_against_direct_sums) {
    // Two frames of a gas of circles with prescribed velocities: the first
    // 150 circles over [-8, 8]^2, the second 90 other circles over the left
    // part only, x < -1, so that the points right of x = 3.2 (the kernel's
    // reach, 4.24, beyond) have phi = 0 < phi_min in it. At every grid point,
    // by direct sums over the circles with the kernel written above: each
    // frame's phi, v and kinetic stress -sum A (v_a - v)(v_a - v) W (two-pass),
    // and speed |v|; the observer's kinetic_stress_yy and speed must be their
    // means over the frames where that frame's phi >= phi_min (docs/physics.md:
    // the ratios are averaged over the valid frames), frames_valid their count.
    // Points within 1e-9 of phi_min in a frame are left out (the observer's
    // comparison there can round either way).
    // Tolerances (those of circle_sums_match_a_direct_sum_at_every_point in
    // tests/observe/coarse_grain.cpp): speed 1e-12 of the largest speed (sums
    // of ~30 terms whose exponentials the observer takes by Gaussian
    // recurrences, by blocks of 8 columns on the vector backends: a few ulp;
    // measured 5e-16 relative); kinetic stress 1e-11 of the largest sum
    // A v_y^2 W (the observer's one-pass difference cancels from it; measured
    // 5e-16 of it).
    // Bugs it catches: sigma_k yy taken from another component or sum (the
    // xx one: O(1) off), of the wrong sign, without the mean subtracted; the
    // speed of the mean velocity's one component, or |<v>| of the averaged
    // velocity (frames 1 and 2 move differently: O(1) off); either field
    // averaged over all frames instead of the valid ones (half the value at
    // the points valid in frame 1 only).
    std::mt19937_64 rng(30);
    std::uniform_real_distribution<double> U(0, 1);
    Gas f1, f2;
    for (int k = 0; k < 150; ++k)
        f1.add(-8 + 16 * U(rng), -8 + 16 * U(rng), 0.3 + 0.3 * U(rng), 0.4 + 1.2 * (U(rng) - 0.5),
               -0.7 + 1.6 * (U(rng) - 0.5));
    for (int k = 0; k < 90; ++k)
        f2.add(-8 + 7 * U(rng), -8 + 16 * U(rng), 0.3 + 0.3 * U(rng), -0.9 + 0.8 * (U(rng) - 0.5),
               0.3 + 2.0 * (U(rng) - 0.5));
    const CoarseGrainDef def = grid_def(-6, 6, -6, 6, 0.75);
    CoarseGrain c(def);
    c.sample_frame(f1.view(), {});
    c.sample_frame(f2.view(), {});
    const FieldSet fs = c.fields();
    BOOST_TEST(fs.frames == 2u);
    const auto& grid = c.grid();
    double worst_speed = 0, worst_kyy = 0, worst_kxx = 0, worst_kxy = 0, speed_scale = 0, kin_scale = 0;
    std::size_t compared = 0, in_one = 0, in_both = 0;
    for (int j = 0; j < grid.ny; ++j)
        for (int i = 0; i < grid.nx; ++i) {
            const Direct d[2] = {direct_sums(f1, grid.x(i), grid.y(j)), direct_sums(f2, grid.x(i), grid.y(j))};
            bool near = false;
            double n = 0, speed = 0, kyy = 0, kxx = 0, kxy = 0;
            for (const Direct& f : d) {
                near = near || std::fabs(f.phi - def.phi_min) < 1e-9;
                if (!(f.phi >= def.phi_min)) continue;
                n += 1;
                speed += std::hypot(f.vx, f.vy);
                kyy += f.kyy;
                kxx += f.kxx;
                kxy += f.kxy;
                gtest::keep_worst(speed_scale, std::hypot(f.vx, f.vy));
                gtest::keep_worst(kin_scale, f.vyy);
            }
            if (near) continue;
            ++compared;
            BOOST_TEST(fs("frames_valid")(i, j) == n);
            if (n == 0) {
                BOOST_TEST(fs("speed")(i, j) == 0.0);  // no valid frame: 0
                BOOST_TEST(fs("kinetic_stress_yy")(i, j) == 0.0);
                continue;
            }
            (n == 1 ? in_one : in_both) += 1;
            gtest::keep_worst(worst_speed, std::fabs(fs("speed")(i, j) - speed / n));
            gtest::keep_worst(worst_kyy, std::fabs(fs("kinetic_stress_yy")(i, j) - kyy / n));
            gtest::keep_worst(worst_kxx, std::fabs(fs("kinetic_stress_xx")(i, j) - kxx / n));
            gtest::keep_worst(worst_kxy, std::fabs(fs("kinetic_stress_xy")(i, j) - kxy / n));
        }
    BOOST_TEST_MESSAGE("gas, two frames: " << compared << " points (" << in_both << " valid in both frames, "
                                           << in_one << " in one); largest differences: speed " << worst_speed
                                           << " of " << speed_scale << ", kinetic stress yy " << worst_kyy << ", xx "
                                           << worst_kxx << ", xy " << worst_kxy << " of " << kin_scale);
    BOOST_TEST(in_both > 100u);  // the averages are over two frames here ...
    BOOST_TEST(in_one > 60u);    // ... and over one there
    BOOST_TEST(speed_scale > 0.3);
    BOOST_TEST(kin_scale > 0.1);
    BOOST_TEST(max_abs(fs("kinetic_stress_yy")) > 0.05);  // the gas has a spread in v_y
    BOOST_TEST(worst_speed <= 1e-12 * speed_scale);
    BOOST_TEST(worst_kyy <= 1e-11 * kin_scale);
    BOOST_TEST(worst_kxx <= 1e-11 * kin_scale);
    BOOST_TEST(worst_kxy <= 1e-11 * kin_scale);
}

// ---- the kinetic fields: a sheared lattice with a known velocity spread ------------------------------

BOOST_AUTO_TEST_CASE(kinetic_stress_and_speed_of_a_sheared_lattice_with_a_velocity_spread) {
    // A dense triangular lattice (radius 0.008: 5e5 circles, as the simple
    // shear test of tests/observe/coarse_grain.cpp) moving with v_x = gamma y
    // and v_y = +u on even rows, -u on odd rows. The rows' alternation (period
    // 0.028) is damped by the kernel to nothing, so at every grid point the
    // mean velocity is (gamma y_p, 0) and:
    //   speed = gamma |y_p|;
    //   kinetic_stress_yy = -(sum A v_y^2 W - phi v_y^2) = -u^2 phi exactly
    //     up to phi v_y^2 (every |v_y| is u): -rho <v_y'^2> with rho = phi;
    //   kinetic_stress_xx = -gamma^2 sum A (y_a - y)^2 W = -gamma^2 phi m2 (y
    //     the circles' mean y, = y_p),
    //     m2 = int y^2 W d^2r = (w^2/2) (1 - (1 + c^2) e^-c^2) / (1 - e^-c^2),
    //     the cut kernel's second moment (the shear's spread across the
    //     kernel's width);
    //   kinetic_stress_xy = -gamma u sum A y_a s_a W ~ 0 (s_a the rows' sign).
    // Tolerances (the lattice, grid and kernel are fixed: each figure is the
    // same on every build to round-off): kinetic_stress_yy against -u^2 phi
    // (the observer's phi): 1e-12 relative (what is left is phi v_y^2, v_y
    // the lattice's residue, 2e-7 u, and rounding; measured 5e-14); against
    // -u^2 pi / (2 sqrt 3): 1e-6 (the lattice's phi, to the cut circle's
    // crossings of lattice points: measured 6e-8; a kernel normalisation off
    // by 6e-5 fails). speed against gamma |y_p|: 2e-6 gamma absolute (the
    // lattice's residue in the mean y of the circles, measured 5.1e-7, as
    // grad v's 6.8e-7 in the simple shear test). kinetic_stress_xx against
    // -gamma^2 phi m2: 2e-6 relative (a lattice sum of y^2 W, measured
    // 6.8e-7). kinetic_stress_xy: 2e-6 gamma u absolute (measured 5.1e-7).
    // Bugs it catches: sigma_k yy from the xx sum or of the wrong sign (u^2 =
    // 0.36 against gamma^2 m2 = 0.137), the mean not subtracted (then yy is
    // still -u^2 phi, but xx is -gamma^2 (m2 + y_p^2) phi: caught at y_p !=
    // 0), speed as |v|^2 (0.137 for 0.37 at y_p = +-1). (Speed as |v_x| is
    // not caught here, v_y being 0: the gas test catches it.)
    const double gamma = 0.37, u = 0.6;
    std::vector<int> row;
    Gas cs = triangular_lattice(0.008, 5.4, row);
    for (std::size_t a = 0; a < cs.x.size(); ++a) {
        cs.vx[a] = gamma * cs.y[a];
        cs.vy[a] = row[a] % 2 ? -u : u;
    }
    CoarseGrainDef def = grid_def(-1, 1, -1, 1, 0.5);
    def.contact_stress = false;
    CoarseGrain c(def);
    c.sample_frame(cs.view(), {});
    const FieldSet fs = c.fields();
    const double e = std::exp(-kc * kc);
    const double m2 = 0.5 * kw * kw * (1 - (1 + kc * kc) * e) / (1 - e);
    const double phi_lattice = std::numbers::pi / (2 * std::sqrt(3.0));
    double e_kyy = 0, e_kyy_lattice = 0, e_kxx = 0, e_kxy = 0, e_speed = 0, largest_speed = 0;
    for (int j = 0; j < c.grid().ny; ++j)
        for (int i = 0; i < c.grid().nx; ++i) {
            const double phi = fs("phi")(i, j), yp = c.grid().y(j);
            gtest::keep_worst(e_kyy, gtest::rel(fs("kinetic_stress_yy")(i, j), -u * u * phi));
            gtest::keep_worst(e_kyy_lattice, gtest::rel(fs("kinetic_stress_yy")(i, j), -u * u * phi_lattice));
            gtest::keep_worst(e_kxx, gtest::rel(fs("kinetic_stress_xx")(i, j), -gamma * gamma * phi * m2));
            gtest::keep_worst(e_kxy, std::fabs(fs("kinetic_stress_xy")(i, j)) / (gamma * u));
            gtest::keep_worst(e_speed, std::fabs(fs("speed")(i, j) - gamma * std::fabs(yp)) / gamma);
            gtest::keep_worst(largest_speed, fs("speed")(i, j));
        }
    BOOST_TEST_MESSAGE("sheared lattice (" << cs.x.size() << " circles), m2 = " << m2
                                           << ": kinetic stress yy relative error " << e_kyy << " (against the "
                                           << "lattice's phi: " << e_kyy_lattice << "), xx " << e_kxx << ", |xy| / "
                                           << "(gamma u) " << e_kxy << "; speed error / gamma " << e_speed);
    BOOST_TEST(largest_speed > 0.3);  // gamma |y_p| = 0.37 at y_p = +-1
    BOOST_TEST(e_kyy < 1e-12);
    BOOST_TEST(e_kyy_lattice < 1e-6);
    BOOST_TEST(e_kxx < 2e-6);
    BOOST_TEST(e_kxy < 2e-6);
    BOOST_TEST(e_speed < 2e-6);
}

// ---- contact stress, its invariants and the per-frame means ------------------------------------------------

BOOST_AUTO_TEST_CASE(shear_stress_mu_and_the_per_frame_means_over_four_frames) {
    // Four frames of a prescribed uniform contact stress (crossed legs on a
    // square lattice, legs_of_stress) and of the dense lattice of circles
    // (radius 0.008) under simple shear v_x = gamma_f y:
    //   frame 1: sigma_1 = [[-3, 0.8], [0.4, -1]], gamma 0.37 (not symmetric:
    //            |tau| takes the symmetric part, 0.6);
    //   frame 2: sigma_2 = [[-1, -0.5], [-0.5, -2]], gamma -0.11;
    //   frame 3: sigma_3 = [[0.6, 0.3], [0.1, 0.2]] (tensile: P < 0), gamma 0.2;
    //   frame 4: sigma_4 = [[-2.4, -0.2], [0.3, -2.6]], no circles (phi = 0 < phi_min).
    // From docs/physics.md ("Coarse-graining"), worked out here from these
    // tensors and rates:
    //   pressure = mean of P_f over all 4 frames; shear_stress = mean of
    //   |tau_f| over all 4; mu = |tau(<sigma>)| / <P> (the averaged tensor);
    //   mu_frames = mean of |tau_f| / P_f over frames 1 and 2 (phi >= phi_min
    //   and P > 0); shear_rate = |mean of gamma_f| over frames 1-3 (the valid
    //   ones: <grad v>); shear_rate_frames = mean of |gamma_f| over 1-3;
    //   inertial_number = shear_rate d / sqrt(<P>); inertial_number_frames =
    //   mean of |gamma_f| d / sqrt(P_f) over 1 and 2; d = 0.016 (the circles'
    //   mean diameter); frames_valid = 3. Every one of these differs from the
    //   others' averages (mu 0.072, <|tau|>/<P> 0.40, mu_frames 0.53;
    //   shear_rate 0.153, shear_rate_frames 0.227; I 2.07e-3, I_frames
    //   2.81e-3), so an average over the wrong frames or of the wrong
    //   quantity fails by far more than the tolerances.
    // Tolerances: the legs' stress is the prescribed one times 1 + eps, eps
    // the grid sum of the cut kernel along the legs' lattice less 1 (7.0e-6,
    // as in simple_shear_velocity_gradient_and_inertial_number of
    // tests/observe/coarse_grain.cpp), the same for all four components (the
    // x- and y-legs are rotations of each other about every grid point) and
    // every frame (the same legs): pressure, shear_stress and the stress
    // components 1e-5 relative (measured 7.0e-6; a kernel normalisation off by
    // 6e-5 fails); the ratios mu and mu_frames, where 1 + eps cancels, 1e-12
    // (round-off; measured 5e-15); the rates, to the lattice's grad v (6.8e-7
    // in the simple shear test): 1e-6; the inertial numbers, a rate over
    // sqrt(P): 1e-5 (measured 4.1e-6). mu(I): the one bin holding every point,
    // its mean mu = mu (1e-12) and mean I = inertial_number (1e-5).
    // Bugs it catches: |tau| from s_xy alone (0.8 for 0.6 in frame 1),
    // shear_stress as |tau(<sigma>)|, mu as <|tau|>/<P> or from mu_frames,
    // mu_frames over frames with P <= 0 or phi < phi_min, the frames' rates
    // from the averaged gradient, I without the square root, I_frames from
    // the averaged P, mu(I) binned from mu_frames.
    const Stress sigma[4] = {{-3, 0.8, 0.4, -1}, {-1, -0.5, -0.5, -2}, {0.6, 0.3, 0.1, 0.2}, {-2.4, -0.2, 0.3, -2.6}};
    const double gammas[3] = {0.37, -0.11, 0.2};
    std::vector<int> row;
    Gas cs = triangular_lattice(0.008, 5.4, row);
    CoarseGrainDef def = grid_def(-1, 1, -1, 1, 0.5);
    CoarseGrain c(def);
    for (int f = 0; f < 4; ++f) {
        const std::vector<StressLeg> legs = legs_of_stress(sigma[f]);
        if (f < 3) {
            for (std::size_t a = 0; a < cs.x.size(); ++a) cs.vx[a] = gammas[f] * cs.y[a];
            c.sample_frame(cs.view(), legs);
        } else {
            c.sample_frame(Gas{}.view(), legs);
        }
    }
    const FieldSet fs = c.fields();
    // the expected fields, from the four tensors and three rates
    const double d = 0.016;
    Stress mean{0, 0, 0, 0};
    double p_mean = 0, tau_mean = 0;
    for (const Stress& s : sigma) {
        mean = {mean.xx + s.xx / 4, mean.xy + s.xy / 4, mean.yx + s.yx / 4, mean.yy + s.yy / 4};
        p_mean += pressure_of(s) / 4;
        tau_mean += tau_of(s) / 4;
    }
    const double mu = tau_of(mean) / pressure_of(mean);
    double mu_frames = 0, i_frames = 0, rate_mean = 0, rate_frames = 0;
    for (int f = 0; f < 2; ++f) {
        mu_frames += tau_of(sigma[f]) / pressure_of(sigma[f]) / 2;
        i_frames += std::fabs(gammas[f]) * d / std::sqrt(pressure_of(sigma[f])) / 2;
    }
    for (double g : gammas) {
        rate_mean += g / 3;
        rate_frames += std::fabs(g) / 3;
    }
    const double shear_rate = std::fabs(rate_mean), inertial = shear_rate * d / std::sqrt(p_mean);
    BOOST_TEST_MESSAGE("expected: P " << p_mean << ", |tau| " << tau_mean << ", mu " << mu << " (<|tau|>/<P> "
                                      << tau_mean / p_mean << "), mu_frames " << mu_frames << ", shear_rate "
                                      << shear_rate << ", shear_rate_frames " << rate_frames << ", I " << inertial
                                      << ", I_frames " << i_frames);
    BOOST_TEST(pressure_of(sigma[2]) < 0);  // frame 3 is tensile
    BOOST_TEST(c.frames() == 4u);
    BOOST_TEST(gtest::rel(c.mean_diameter(), d) < 1e-10);  // a sum of 1.5e6 diameters: rounding
    struct Check {
        const char* name;
        double expected, tol;
    };
    const Check checks[] = {{"pressure", p_mean, 1e-5},
                            {"shear_stress", tau_mean, 1e-5},
                            {"mu", mu, 1e-12},
                            {"mu_frames", mu_frames, 1e-12},
                            {"shear_rate", shear_rate, 1e-6},
                            {"shear_rate_frames", rate_frames, 1e-6},
                            {"inertial_number", inertial, 1e-5},
                            {"inertial_number_frames", i_frames, 1e-5},
                            {"stress_xx", mean.xx, 1e-5},
                            {"stress_xy", mean.xy, 1e-5},
                            {"stress_yx", mean.yx, 1e-5},
                            {"stress_yy", mean.yy, 1e-5}};
    for (const Check& k : checks) {
        double worst = 0;
        for (Eigen::Index p = 0; p < fs(k.name).size(); ++p) gtest::keep_worst(worst, gtest::rel(fs(k.name)(p), k.expected));
        BOOST_TEST_MESSAGE("  " << k.name << ": expected " << k.expected << ", at (0, 0) " << fs(k.name)(2, 2)
                                << ", worst relative error " << worst << " (bound " << k.tol << ")");
        BOOST_TEST(worst < k.tol, k.name << ": worst relative error " << worst << " against " << k.expected);
    }
    for (Eigen::Index p = 0; p < fs("frames_valid").size(); ++p) BOOST_TEST(fs("frames_valid")(p) == 3.0);
    // mu(I) from the averaged fields: <phi> = 3/4 of 0.907 >= flow_phi_min,
    // shear_rate > 0 and <P> > 0 at every point, all at one I
    const auto table = c.mu_of_i();
    std::size_t counted = 0;
    for (const auto& bin : table) {
        counted += bin.points;
        if (bin.points == 0) continue;
        BOOST_TEST_MESSAGE("  mu(I) bin [" << bin.log10_i_lo << ", " << bin.log10_i_hi << "): " << bin.points
                                           << " points, I " << bin.i_mean << ", mu " << bin.mu_mean << " +- "
                                           << bin.mu_std);
        BOOST_TEST(bin.log10_i_lo <= std::log10(inertial));
        BOOST_TEST(bin.log10_i_hi > std::log10(inertial));
        BOOST_TEST(gtest::rel(bin.mu_mean, mu) < 1e-12);
        BOOST_TEST(gtest::rel(bin.i_mean, inertial) < 1e-5);
    }
    BOOST_TEST(counted == c.grid().size());
}
