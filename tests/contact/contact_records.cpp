// The contact records (Simulation::contacts()): pair and wall contacts in one
// record, written by one kernel. Checked against quantities computed here
// independently (the virial from brute-force contacts and the law written
// here from docs/physics.md, wall
// contacts from the geometry), across a forced rebuild, and the trajectories
// pinned bit for bit by a state hash taken from the code before the records.
// Part of test_contact (the module is defined in hertz_history.cpp); its own suite.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numbers>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
using Law = gf::contact::HertzHistory;
using Box = gf::boundary::Box;
using Base = gf::boundary::BaseOrifices;

BOOST_AUTO_TEST_SUITE(contact_records)

namespace {

// ---- state hash --------------------------------------------------------------------

/// FNV-1a 64 over the bytes of every body column that the next step reads
/// (positions, orientations, velocities, spins, contact forces and torques) in
/// slot order, which is itself part of the trajectory (the spatial sort).
template <class Sim>
std::uint64_t state_hash(const Sim& sim) {
    std::uint64_t h = 14695981039346656037ull;
    auto add = [&](const void* p, std::size_t n) {
        const auto* c = static_cast<const unsigned char*>(p);
        for (std::size_t i = 0; i < n; ++i) {
            h ^= c[i];
            h *= 1099511628211ull;
        }
    };
    const gf::Bodies& b = sim.bodies();
    for (const auto* col : {&b.x, &b.y, &b.theta, &b.vx, &b.vy, &b.omega, &b.fx, &b.fy, &b.torque})
        add(col->data(), col->size() * sizeof(double));
    add(b.id.data(), b.id.size() * sizeof(std::int64_t));
    return h;
}

gf::SimulationDef hash_def() {
    gf::SimulationDef def;
    def.dt = 1e-4;
    def.impact_speed = 5;
    return def;
}

/// 160 bodies poured at random into a closed box 20 wide (every wall touched
/// within the run), 4000 steps.
template <class Shape>
std::uint64_t box_hash(double x_db) {
    const Shape shape{};
    gf::fill::FillDef fd{.region = {-10, 10, 0, 40}, .count = 160, .dumbbell_fraction = x_db, .seed = 7};
    gf::Simulation<Shape, Law, Box> sim(hash_def(), shape, Law{}, Box({-10, 10, 0, 50}), gf::fill::place(shape, fd));
    sim.run(4000);
    return state_hash(sim);
}

/// A small silo with one base orifice (half width 8, orifice [-3.5, 3.5]):
/// 160 bodies on a lattice fall for 6000 steps, the orifice opens, 30000
/// steps of discharge with reinsertion on top.
template <class Shape>
std::pair<std::uint64_t, std::size_t> discharge_hash(double x_db) {
    const Shape shape{};
    const double h = gf::fill::lattice_height(shape, 16, 160, x_db);
    gf::fill::FillDef fd{.region = {-8, 8, 0, h}, .count = 160, .dumbbell_fraction = x_db, .seed = 3,
                         .method = gf::fill::Method::lattice};
    const Base::Def silo = Base::two_orifices(3.5, 0, 8, h + 10);  // L = 0: one orifice [-3.5, 3.5]
    gf::Simulation<Shape, Law, Base> sim(hash_def(), shape, Law{}, Base(silo), gf::fill::place(shape, fd));
    sim.run(6000);
    sim.open_orifices();
    sim.run(30000);
    return {state_hash(sim), sim.discharges().size()};
}

}  // namespace

// The pinned values were printed by this test built from the code before the
// contact records (main at f62d198, GCC 12.2 Release, -march=native on the
// project's AMD EPYC VM); the same build flags must give the same bits.
BOOST_AUTO_TEST_CASE(state_hash_is_pinned_for_discs_dumbbells_and_mixtures) {
    const std::uint64_t disc = box_hash<gf::shape::Disc>(0.0);
    const std::uint64_t dumbbell = box_hash<gf::shape::Dumbbell>(1.0);
    const std::uint64_t mixture = box_hash<gf::shape::Mixture>(0.5);
    const auto [lat_disc, n_disc] = discharge_hash<gf::shape::Disc>(0.0);
    const auto [lat_mix, n_mix] = discharge_hash<gf::shape::Mixture>(0.5);
    BOOST_TEST_MESSAGE("box disc " << disc << ", box dumbbell " << dumbbell << ", box mixture " << mixture
                                   << ", discharge disc " << lat_disc << " (" << n_disc << " discharges), discharge mixture "
                                   << lat_mix << " (" << n_mix << " discharges)");
    BOOST_TEST(disc == 15307131856260964383ull);
    BOOST_TEST(dumbbell == 2339095410872572643ull);
    BOOST_TEST(mixture == 5925624135660729321ull);
    BOOST_TEST(lat_disc == 2409796054299571245ull);
    BOOST_TEST(lat_mix == 2029116097974034230ull);
    BOOST_TEST(n_disc == 12u);  // bodies discharged and reinserted: the after-step is exercised
    BOOST_TEST(n_mix == 9u);
}
// ---- records

namespace {

/// 160 bodies on a lattice in a box 20 wide, fallen and run for 6 time units:
/// a bed with pair and wall contacts and live histories.
template <class Shape>
gf::Simulation<Shape, Law, Box> box_bed(double x_db) {
    const Shape shape{};
    const double h = gf::fill::lattice_height(shape, 20, 160, x_db);
    gf::fill::FillDef fd{.region = {-10, 10, 0, h}, .count = 160, .dumbbell_fraction = x_db, .seed = 11,
                         .method = gf::fill::Method::lattice};
    gf::Simulation<Shape, Law, Box> sim(hash_def(), shape, Law{}, Box({-10, 10, 0, h + 10}), gf::fill::place(shape, fd));
    sim.keep_contact_records(true);  // contacts() after steps without an observer
    sim.run(60000);
    return sim;
}

/// Circles of a simulation as the test sees them: centre, radius, stable key,
/// owning body slot; from the bodies and the shape's geometry, not from the
/// simulation's circle arrays (Disc) or from them (multi-circle shapes, whose
/// circle positions are the force instant's: the step does not move them after).
struct TestCircle {
    double x, y, r;
    std::int64_t key;
    std::size_t body;
};
template <class Sim>
std::vector<TestCircle> test_circles(const Sim& sim) {
    const gf::Bodies& b = sim.bodies();
    const gf::CircleView c = sim.circles();
    std::vector<TestCircle> out;
    for (std::size_t i = 0; i < b.size(); ++i)
        for (int k = 0; k < b.n_circles[i]; ++k) {
            const auto ci = static_cast<std::size_t>(b.first_circle[i] + k);
            out.push_back({c.x[ci], c.y[ci], c.radius[ci], gf::circle_key(b.id[i], k), i});
        }
    return out;
}

using Tensor = std::array<double, 4>;  // xx, xy, yx, yy

void add_outer(Tensor& t, double rx, double ry, double fx, double fy) {
    t[0] += rx * fx;
    t[1] += rx * fy;
    t[2] += ry * fx;
    t[3] += ry * fy;
}

/// The virial sum r_ab (x) F_ab over the records, r_ab = branch_b - branch_a
/// (the centre of mass of a's body relative to b's, or to the wall's closest point).
template <class View>
Tensor record_virial(const View& v, std::size_t& touching) {
    Tensor t{};
    touching = 0;
    for (std::size_t k = 0; k < v.size(); ++k) {
        const gf::ContactRecord r = v[k];
        if (!r.touching) continue;
        ++touching;
        add_outer(t, r.branch_bx - r.branch_ax, r.branch_by - r.branch_ay, r.fx, r.fy);
    }
    return t;
}

/// The force on circle a of one contact, written here from docs/physics.md
/// ("Contact law": LAMMPS gran/hertz/history, dampflag 1), not with the
/// library's kinematics() or law: r = c_a - c_b, n = r / |r|, overlap delta,
/// v_rel = v_a - v_b - (R_a w_i + R_b w_j) perp(n) from the circle centres'
/// velocities, h = sqrt(R_eff delta), F_n = h (K_n delta - m_eff gamma_n
/// v_n); the spring xi += v_t dt, |xi|^2 kept before it is projected onto the
/// tangent line, F_t = -h (K_t xi + m_eff gamma_t v_t), the Coulomb cap with
/// the spring rescaled (xi != 0) or F_t = 0. A wall is a partner at rest of
/// radius 0 (R_eff = R_a, m_eff = M_i). The parameters are physics.md's table.
struct TestForce {
    double fx, fy;
    std::array<double, 2> xi;  ///< the spring after the step
};
TestForce hertz_force(double rx, double ry, double ra, double rb, double r_eff, double m_eff, double dvx, double dvy,
                      double rolling, double dt, std::array<double, 2> xi) {
    const double k_n = 2.0e6, k_t = 2.45e6, gamma_n = 1000, gamma_t = 1000, mu = 0.5;
    const double dist = std::sqrt(rx * rx + ry * ry), nx = rx / dist, ny = ry / dist;
    const double delta = ra + rb - dist;
    // relative velocity of the contact point: the centres' minus the rolling term along perp(n) = (-ny, nx)
    const double vrx = dvx + rolling * ny, vry = dvy - rolling * nx;
    const double vn = vrx * nx + vry * ny;
    const double vtx = vrx - vn * nx, vty = vry - vn * ny;
    const double h = std::sqrt(r_eff * delta);
    const double fn = h * (k_n * delta - m_eff * gamma_n * vn);
    xi[0] += vtx * dt;
    xi[1] += vty * dt;
    const bool has_spring = xi[0] * xi[0] + xi[1] * xi[1] != 0.0;  // before the projection (LAMMPS shrmag)
    const double along = xi[0] * nx + xi[1] * ny;
    xi[0] -= along * nx;
    xi[1] -= along * ny;
    double ftx = -h * (k_t * xi[0] + m_eff * gamma_t * vtx);
    double fty = -h * (k_t * xi[1] + m_eff * gamma_t * vty);
    const double ft = std::hypot(ftx, fty), cap = mu * std::fabs(fn);
    if (ft > cap) {
        const double scale = has_spring ? cap / ft : 0.0;
        ftx *= scale;
        fty *= scale;
        // the spring that gives the capped force: K_t xi + m_eff gamma_t v_t scaled alike
        if (has_spring)
            for (int q = 0; q < 2; ++q) {
                const double damp = m_eff * gamma_t * (q == 0 ? vtx : vty) / k_t;
                xi[static_cast<std::size_t>(q)] = scale * (xi[static_cast<std::size_t>(q)] + damp) - damp;
            }
    }
    return {fn * nx + ftx, fn * ny + fty, xi};
}

/// The closest point of segment (x0, y0)-(x1, y1) to (px, py), written here:
/// the projection onto the line, clamped to the ends.
std::pair<double, double> closest_on_segment(const gf::geometry::Segment& s, double px, double py) {
    const double ex = s.x1 - s.x0, ey = s.y1 - s.y0;
    const double t = std::clamp(((px - s.x0) * ex + (py - s.y0) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
    return {s.x0 + t * ex, s.y0 + t * ey};
}

/// The same virial found independently: the circles placed here from the
/// bodies' centres and angles and the shapes of docs/physics.md ("Bodies": a
/// disc, one circle of diameter sqrt 2 at the centre; a dumbbell, circles of
/// diameter 1 at (+-1/2, 0) in its frame), every touching pair of circles of
/// different bodies found by brute force, every touching circle-wall contact
/// from the segments, each force computed by hertz_force from the force
/// instant's positions and velocities (the first half kick of velocity Verlet
/// from `pre`, the simulation one step earlier) and the history before the
/// step (pre's records), r_ab from the bodies' centres of mass. Also returns
/// each contact's force by key, to compare record by record.
template <class Sim>
Tensor independent_virial(const Sim& pre, const Sim& post, std::size_t& touching,
                          std::map<gf::ContactKey, TestForce>& forces) {
    const double dt = post.def().dt, half = 0.5 * dt, g = post.def().gravity;
    const gf::Bodies& B = post.bodies();
    const gf::Bodies& P = pre.bodies();
    // velocities at the force instant: the first half kick of the step, from pre
    std::vector<double> vx(B.size()), vy(B.size()), w(B.size());
    for (std::size_t i = 0; i < B.size(); ++i) {
        const std::size_t p = pre.index_of(B.id[i]);
        vx[i] = P.vx[p] + half * (P.fx[p] / P.mass[p]);
        vy[i] = P.vy[p] + half * (P.fy[p] / P.mass[p] - g);
        w[i] = P.omega[p] + half * (P.torque[p] / P.inertia[p]);
    }
    // histories before the step, by key
    std::map<gf::ContactKey, std::array<double, 2>> hist;
    const auto pv = pre.contacts();
    for (std::size_t k = 0; k < pv.size(); ++k) hist[pv.key(k)] = pv.history(k);
    auto history_of = [&](const gf::ContactKey& key) {
        const auto it = hist.find(key);
        return it == hist.end() ? std::array<double, 2>{} : it->second;
    };
    // the circles from the bodies: key body id * 2 + circle number (the study's
    // shapes' stride, docs/architecture.md "State")
    std::vector<TestCircle> cs;
    for (std::size_t i = 0; i < B.size(); ++i) {
        if (B.kind[i] == 0) {
            cs.push_back({B.x[i], B.y[i], std::numbers::sqrt2 / 2, 2 * B.id[i], i});
        } else {
            const double c = std::cos(B.theta[i]), s = std::sin(B.theta[i]);
            for (int k = 0; k < 2; ++k) {
                const double ox = k == 0 ? -0.5 : 0.5;  // circle 0 at -1/2 along the axis
                cs.push_back({B.x[i] + c * ox, B.y[i] + s * ox, 0.5, 2 * B.id[i] + k, i});
            }
        }
    }
    auto velocity = [&](const TestCircle& c, double& cvx, double& cvy) {
        const double rx = c.x - B.x[c.body], ry = c.y - B.y[c.body];
        cvx = vx[c.body] - w[c.body] * ry;
        cvy = vy[c.body] + w[c.body] * rx;
    };
    Tensor t{};
    touching = 0;
    forces.clear();
    for (std::size_t p = 0; p < cs.size(); ++p)
        for (std::size_t q = p + 1; q < cs.size(); ++q) {
            if (cs[p].body == cs[q].body) continue;
            const TestCircle& a = cs[p].key < cs[q].key ? cs[p] : cs[q];
            const TestCircle& b = cs[p].key < cs[q].key ? cs[q] : cs[p];
            const double rx = a.x - b.x, ry = a.y - b.y;
            if (std::hypot(rx, ry) >= a.r + b.r) continue;
            ++touching;
            double avx, avy, bvx, bvy;
            velocity(a, avx, avy);
            velocity(b, bvx, bvy);
            const double ma = B.mass[a.body], mb = B.mass[b.body];
            const gf::ContactKey key{a.key, b.key, false};
            const TestForce f = hertz_force(rx, ry, a.r, b.r, a.r * b.r / (a.r + b.r), ma * mb / (ma + mb), avx - bvx,
                                            avy - bvy, a.r * w[a.body] + b.r * w[b.body], dt, history_of(key));
            forces[key] = f;
            add_outer(t, B.x[a.body] - B.x[b.body], B.y[a.body] - B.y[b.body], f.fx, f.fy);
        }
    for (const TestCircle& a : cs)
        for (const gf::geometry::Segment& s : post.boundary().segments()) {
            const auto [qx, qy] = closest_on_segment(s, a.x, a.y);
            const double rx = a.x - qx, ry = a.y - qy;
            if (std::hypot(rx, ry) >= a.r) continue;
            ++touching;
            double avx, avy;
            velocity(a, avx, avy);
            const gf::ContactKey key{a.key, s.wall_id, true};
            const TestForce f =
                hertz_force(rx, ry, a.r, 0.0, a.r, B.mass[a.body], avx, avy, a.r * w[a.body], dt, history_of(key));
            forces[key] = f;
            add_outer(t, B.x[a.body] - qx, B.y[a.body] - qy, f.fx, f.fy);
        }
    return t;
}

template <class Shape>
void check_virial(double x_db) {
    auto sim = box_bed<Shape>(x_db);
    const auto& p = sim.law().params;
    // the parameters hertz_force assumes (docs/physics.md's table)
    BOOST_TEST_REQUIRE((p.k_n == 2.0e6 && p.k_t == 2.45e6 && p.gamma_n == 1000 && p.gamma_t == 1000 && p.mu == 0.5 &&
                        !p.limit_damping));
    const auto pre = sim;
    sim.step();
    std::size_t n_rec = 0, n_ind = 0;
    std::map<gf::ContactKey, TestForce> forces;
    const Tensor rec = record_virial(sim.contacts(), n_rec);
    const Tensor ind = independent_virial(pre, sim, n_ind, forces);
    double scale = 0, worst = 0;
    for (int q = 0; q < 4; ++q) scale = std::max(scale, std::fabs(ind[static_cast<std::size_t>(q)]));
    for (int q = 0; q < 4; ++q)
        worst = std::max(worst, std::fabs(rec[static_cast<std::size_t>(q)] - ind[static_cast<std::size_t>(q)]));
    // record by record: the force on a and the spring after the step against
    // hertz_force's for the same key
    double f_scale = 0, f_worst = 0, xi_scale = 0, xi_worst = 0;
    std::size_t matched = 0, sliding = 0;
    const auto v = sim.contacts();
    for (std::size_t k = 0; k < v.size(); ++k) {
        const gf::ContactRecord r = v[k];
        if (!r.touching) continue;
        const auto it = forces.find(r.key);
        if (it == forces.end()) continue;
        ++matched;
        f_scale = std::max(f_scale, std::hypot(it->second.fx, it->second.fy));
        f_worst = std::max(f_worst, std::hypot(r.fx - it->second.fx, r.fy - it->second.fy));
        const auto h = v.history(k);
        xi_scale = std::max(xi_scale, std::hypot(it->second.xi[0], it->second.xi[1]));
        xi_worst = std::max(xi_worst, std::hypot(h[0] - it->second.xi[0], h[1] - it->second.xi[1]));
        sliding += std::fabs(r.ft) >= 0.5 * std::fabs(r.fn) * (1 - 1e-12);
    }
    BOOST_TEST_MESSAGE("shape::" << Shape::name << ": " << n_rec << " touching records, virial xx " << rec[0]
                                 << " xy " << rec[1] << " yx " << rec[2] << " yy " << rec[3]
                                 << ", largest difference to the independent one " << worst << " (" << worst / scale
                                 << " of the largest component); per record " << f_worst / f_scale
                                 << " of the largest force and " << xi_worst / xi_scale << " of the largest spring, "
                                 << sliding << " at the Coulomb limit");
    BOOST_TEST(n_rec == n_ind);
    BOOST_TEST(matched == n_rec);
    BOOST_TEST(n_rec > 100u);
    // Tolerances, relative to the largest virial component and the largest
    // force. Discs, 1e-14: the same positions and velocities, the law's terms
    // summed in another order (round-off; measured 7e-17 and 8e-17).
    // Dumbbells, 1e-10: the circles are placed here with cos and sin of theta,
    // the step's with an axis rotated by Taylor series since the last rebuild
    // (docs/physics.md, "Time integration"), so their positions differ by a
    // few 1e-16 to 1e-15, which a contact's stiffness (K_n sqrt(R delta),
    // about 5e4 here) turns into about 5e-12 of a force of 10 (measured 1.9e-12
    // and 5.3e-12 per record, 1.2e-13 and 4.6e-13 of the virial, the mixture
    // and the dumbbells). A normal damping without m_eff moves the forces by
    // 1e-2 of the largest (measured), a wrong sign of the rolling term, a cap
    // on the wrong force or a spring not projected by as much or more; a spring
    // not rescaled at the Coulomb limit moves the springs of the sliding
    // contacts (the springs are compared to the same tolerance).
    const double tol = Shape::one_circle_per_body ? 1e-14 : 1e-10;
    BOOST_TEST(worst <= tol * scale);
    BOOST_TEST(f_worst <= tol * f_scale);
    BOOST_TEST(xi_worst <= tol * xi_scale);
    BOOST_TEST(sliding > 10u);  // the cap and the rescaled spring are exercised
}

}  // namespace

BOOST_AUTO_TEST_CASE(virial_of_the_records_equals_the_virial_of_recomputed_forces) {
    check_virial<gf::shape::Disc>(0.0);
    check_virial<gf::shape::Mixture>(0.5);
    check_virial<gf::shape::Dumbbell>(1.0);
}

BOOST_AUTO_TEST_CASE(a_wall_record_for_every_touching_wall_contact) {
    auto check = [](const auto& sim) {
        // from the geometry: every circle against every segment
        std::vector<gf::ContactKey> geo;
        for (const TestCircle& a : test_circles(sim))
            for (const gf::geometry::Segment& s : sim.boundary().segments())
                if (gf::geometry::distance2(s, a.x, a.y) < a.r * a.r) geo.push_back({a.key, s.wall_id, true});
        std::vector<gf::ContactKey> rec;
        const auto v = sim.contacts();
        for (std::size_t k = 0; k < v.size(); ++k) {
            const gf::ContactRecord r = v[k];
            BOOST_TEST(r.key.wall == v.is_wall(k));
            if (!r.key.wall || !r.touching) continue;
            rec.push_back(r.key);
            BOOST_TEST(r.fn != 0);
            BOOST_TEST(r.body_b == -1);
            // the wall side's branch vector runs from the wall's closest point to
            // the contact point, mid-overlap: -overlap/2 along n
            BOOST_TEST(std::fabs(r.branch_bx * r.nx + r.branch_by * r.ny + 0.5 * r.overlap) < 1e-12);
        }
        std::sort(geo.begin(), geo.end());
        std::sort(rec.begin(), rec.end());
        BOOST_TEST_MESSAGE(geo.size() << " touching wall contacts from the geometry, " << rec.size() << " records");
        BOOST_TEST(geo.size() > 10u);
        BOOST_TEST(rec == geo);
    };
    check(box_bed<gf::shape::Disc>(0.0));
    check(box_bed<gf::shape::Mixture>(0.5));
}

BOOST_AUTO_TEST_CASE(records_keep_their_keys_and_forces_across_a_rebuild) {
    // tol: Disc, bit for bit (the same inputs per contact); multi-circle shapes
    // re-synchronise the body axes with theta at a rebuild (cos, sin instead of
    // the incremental rotation), which moves their circles by round-off
    auto check = [](auto sim, double tol) {
        auto rebuilt = sim;
        const std::int64_t r0 = sim.rebuild_count();
        sim.step();
        rebuilt.request_rebuild();
        rebuilt.step();
        BOOST_TEST(sim.rebuild_count() == r0);  // the reference did not rebuild
        BOOST_TEST(rebuilt.rebuild_count() == r0 + 1);
        using Snapshot = std::map<gf::ContactKey, std::array<double, 5>>;  // fx, fy, ft, history
        auto touching = [](const auto& s) {
            Snapshot m;
            const auto v = s.contacts();
            for (std::size_t k = 0; k < v.size(); ++k) {
                const gf::ContactRecord r = v[k];
                const auto h = v.history(k);
                if (r.touching) m[r.key] = {r.fx, r.fy, r.ft, h[0], h[1]};
            }
            return m;
        };
        const Snapshot a = touching(sim), b = touching(rebuilt);
        BOOST_TEST_MESSAGE(a.size() << " touching records before and " << b.size() << " after the rebuild");
        BOOST_TEST(a.size() > 100u);
        BOOST_TEST(a.size() == b.size());
        double fmax = 0, hmax = 0;
        for (const auto& [key, value] : a) {
            fmax = std::max({fmax, std::fabs(value[0]), std::fabs(value[1])});
            hmax = std::max({hmax, std::fabs(value[3]), std::fabs(value[4])});
        }
        std::size_t same = 0;
        for (const auto& [key, value] : a) {
            const auto it = b.find(key);
            if (it == b.end()) continue;
            bool close = true;
            for (std::size_t q = 0; q < 5; ++q)
                close = close && std::fabs(it->second[q] - value[q]) <= tol * (q < 3 ? fmax : hmax);
            same += close ? 1 : 0;
        }
        BOOST_TEST(same == a.size());
    };
    check(box_bed<gf::shape::Disc>(0.0), 0.0);
    check(box_bed<gf::shape::Mixture>(0.5), 1e-9);
}

namespace {
/// Samples every step: the body forces must be the sums of the records' forces
/// (records and bodies of one instant), and the bodies it sees outside the
/// silo are the ones discharged right after (the after-step follows the sample).
struct InstantCheck {
    std::int64_t sample_every() const { return 1; }
    std::vector<std::int64_t> outside;  ///< bodies outside at the last sample
    std::size_t samples = 0, discharged = 0, seen_outside = 0;
    double worst = 0;  ///< largest |body force - sum of its records' forces| / largest force

    template <class Sim>
    void sample(const Sim& sim) {
        ++samples;
        const gf::Bodies& b = sim.bodies();
        std::vector<double> fx(b.size(), 0.0), fy(b.size(), 0.0);
        std::map<std::int64_t, std::size_t> slot;
        for (std::size_t i = 0; i < b.size(); ++i) slot[b.id[i]] = i;
        const auto v = sim.contacts();
        double scale = 0;
        for (std::size_t k = 0; k < v.size(); ++k) {
            const gf::ContactRecord r = v[k];
            fx[slot[r.body_a]] += r.fx;
            fy[slot[r.body_a]] += r.fy;
            if (!r.key.wall) {
                fx[slot[r.body_b]] -= r.fx;
                fy[slot[r.body_b]] -= r.fy;
            }
            scale = std::max(scale, std::hypot(r.fx, r.fy));
        }
        for (std::size_t i = 0; i < b.size(); ++i)
            worst = std::max(worst, std::hypot(fx[i] - b.fx[i], fy[i] - b.fy[i]) / std::max(scale, 1e-300));
        outside.clear();
        const gf::CircleView c = sim.circles();
        for (std::size_t i = 0; i < b.size(); ++i) {
            bool all = true;
            for (int k = 0; k < b.n_circles[i]; ++k) {
                const auto ci = static_cast<std::size_t>(b.first_circle[i] + k);
                all = all && sim.boundary().circle_outside(c.x[ci], c.y[ci], c.radius[ci]);
            }
            if (all) outside.push_back(b.id[i]);
        }
    }
    void on_discharge(const gf::DischargeEvent& e) {
        ++discharged;
        if (std::find(outside.begin(), outside.end(), e.body) != outside.end()) ++seen_outside;
    }
};
}  // namespace

BOOST_AUTO_TEST_CASE(observers_see_records_and_bodies_of_one_instant) {
    auto check = [](auto shape, double x_db) {
        using Shape = decltype(shape);
        const double h = gf::fill::lattice_height(shape, 16, 160, x_db);
        gf::fill::FillDef fd{.region = {-8, 8, 0, h}, .count = 160, .dumbbell_fraction = x_db, .seed = 3,
                             .method = gf::fill::Method::lattice};
        gf::Simulation<Shape, Law, Base, InstantCheck> sim(hash_def(), shape, Law{},
                                                           Base(Base::two_orifices(3.5, 0, 8, h + 10)),
                                                           gf::fill::place(shape, fd), InstantCheck{});
        sim.run(6000);
        sim.open_orifices();
        sim.run(30000);
        const InstantCheck& o = sim.template observer<InstantCheck>();
        BOOST_TEST_MESSAGE("shape::" << Shape::name << ": " << o.samples << " samples, " << o.discharged
                                     << " discharged, all seen outside at the sample before: "
                                     << (o.seen_outside == o.discharged) << "; largest force mismatch " << o.worst);
        BOOST_TEST(o.discharged > 5u);
        BOOST_TEST(o.seen_outside == o.discharged);
        BOOST_TEST(o.worst < 1e-12);
    };
    check(gf::shape::Disc{}, 0.0);
    check(gf::shape::Mixture{}, 0.5);
}

BOOST_AUTO_TEST_CASE(records_are_refused_before_the_first_step_after_an_opening) {
    const double h = gf::fill::lattice_height(gf::shape::Disc{}, 16, 40, 0.0);
    gf::fill::FillDef fd{.region = {-8, 8, 0, h}, .count = 40, .seed = 3, .method = gf::fill::Method::lattice};
    gf::Simulation<gf::shape::Disc, Law, Base> sim(hash_def(), {}, Law{}, Base(Base::two_orifices(3.5, 0, 8, h + 10)),
                                                   gf::fill::place(gf::shape::Disc{}, fd));
    BOOST_TEST(sim.contacts().size() > 0u);  // after construction: the initial forces
    sim.keep_contact_records(true);  // contacts() after steps without an observer
    sim.open_orifices();
    gtest::expect_error([&] { (void)sim.contacts(); }, {"contacts()", "step first"});
    sim.step();
    BOOST_TEST(sim.contacts().size() > 0u);
}

BOOST_AUTO_TEST_CASE(records_are_stored_only_when_read) {
    // A step that no observer samples does not store the per-contact forces
    // (6 to 12 % of a one-thread step): contacts() after it refuses and names the
    // remedy; keep_contact_records(true) stores them in every step. Neither
    // changes the state: the same bits either way (catches a scatter that
    // still read the stored outputs, as the threaded deferred sides did).
    auto keep = box_bed<gf::shape::Mixture>(0.5);  // box_bed keeps them
    auto lean = keep;
    lean.keep_contact_records(false);
    BOOST_TEST(keep.keeps_contact_records());
    BOOST_TEST(!lean.keeps_contact_records());
    keep.run(300);
    lean.run(300);
    BOOST_TEST(state_hash(keep) == state_hash(lean));
    BOOST_TEST(keep.contacts().touching_count() > 0u);
    gtest::expect_error([&] { (void)lean.contacts(); }, {"contacts()", "stored no per-contact forces", "keep_contact_records(true)"});
    lean.keep_contact_records(true);
    lean.step();
    keep.step();
    BOOST_TEST(lean.contacts().touching_count() == keep.contacts().touching_count());
    const auto ra = keep.contacts();
    const auto rb = lean.contacts();
    std::size_t differ = 0;
    for (std::size_t k = 0; k < ra.size(); ++k) differ += ra[k].fx != rb[k].fx || ra[k].fy != rb[k].fy ? 1 : 0;
    BOOST_TEST(differ == 0u);  // the same forces, bit for bit
}

BOOST_AUTO_TEST_SUITE_END()
