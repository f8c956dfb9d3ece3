#pragma once
// A simulation's state as LAMMPS input, so that LAMMPS can run from the same
// state (benchmarks/lammps/, tests/lammps/). LAMMPS is a reference only: the
// library never runs or links it.
//
//   write_lammps_data(sim, path, def)   a data file for atom_style sphere, 2D:
//       one atom per circle, bodies in id order (a disc bed's atom ids are its
//       body ids + 1), z = 0; every number with 17 digits, so that LAMMPS reads
//       the same doubles. Type 1: circles of one-circle bodies; type 2: circles
//       of multi-circle bodies. With def.molecules a "Molecules" section (for
//       `fix property/atom mol`): 0 for a one-circle body, body id + 1 for the
//       circles of a multi-circle one (a `fix rigid/small molecule` body).
//       Circle velocities are the body's v + omega x offset, circle spins the body's.
//   write_lammps_rigid_bodies(sim, path)   the multi-circle bodies as a
//       `fix rigid/small ... infile` file: mass, centre of mass, inertia tensor,
//       velocity and angular momentum of each body; so LAMMPS integrates the
//       exact 2D inertia of the circles, not the sum of their 3D sphere
//       inertias that it computes without the file (for the study's dumbbell
//       0.550 against the exact 2D 0.589).
//   write_lammps_walls(sim, path, title)   the open silo's walls as LAMMPS
//       commands, and the reinsertion's parameters, for benchmarks/lammps/discharge.in.
//   lammps_state(sim)   the state those files hold, in their order, as
//       BodyInit: a Simulation made from it starts where LAMMPS starts after
//       read_data (no contact history; the body ids are the positions in it).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "../shape/shape.hpp"
#include "../state.hpp"

namespace grainflow::io {

/// The density that gives `mass` in LAMMPS' atom_style sphere, which (the
/// Debian 2022 version, also in 2D) sets mass = density * 4/3 pi r^3 from the
/// data file. The products do not reach every double: for the study's disc
/// LAMMPS' mass is pi/2 rounded, 1 ulp below grainflow's pi r^2.
inline double lammps_density(double mass, double r) {
    const double volume = 4.0 * std::numbers::pi / 3.0 * r * r * r;  // LAMMPS' order of operations
    double rho = mass / volume;
    for (double c : {std::nextafter(rho, 0.0), std::nextafter(rho, 2 * rho)})
        if (std::fabs(c * volume - mass) < std::fabs(rho * volume - mass)) rho = c;
    return rho;
}

/// The box and sections of a data file.
struct LammpsDataDef {
    std::string title;           ///< the file's first line
    double side_margin = 2.0;    ///< the box beyond the container's sides [d]
    double bottom_margin = 2.0;  ///< below the container's base [d]
    double top_room = 10.0;      ///< above the top of the highest circle (rounded up) [d]
    bool molecules = false;      ///< write the Molecules section
};

/// What write_lammps_data wrote.
struct LammpsExport {
    std::size_t atoms = 0;
    std::size_t rigid_bodies = 0;  ///< bodies of more than one circle
};

/// The bodies' storage indices in id order (the order of the exported files).
template <class Sim>
std::vector<std::size_t> lammps_order(const Sim& sim) {
    const Bodies& b = sim.bodies();
    std::vector<std::size_t> order(b.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](std::size_t i, std::size_t j) { return b.id[i] < b.id[j]; });
    return order;
}

namespace lammps_detail {
/// The radius of a body of scale 1 in Bodies::radius (Simulation's base_radius).
template <class Sim>
double lammps_base_radius(const BodyGeometry& g) {
    return Sim::one_circle ? g.radius[0] : g.bounding_radius;
}

/// One circle of an exported body, in the world frame.
struct LammpsAtom {
    long long mol = 0;
    int type = 1;
    double r = 0, mass = 0, x = 0, y = 0, vx = 0, vy = 0, w = 0;
};

/// The circles of body k (storage index), with their share of its mass (the
/// body's areal density uniform over its circles).
template <class Sim>
std::vector<LammpsAtom> lammps_atoms(const Sim& sim, std::size_t k) {
    const Bodies& b = sim.bodies();
    const BodyGeometry g = sim.shape().geometry(static_cast<BodyKind>(b.kind[k]));
    const double sc = b.radius[k] / lammps_base_radius<Sim>(g);  // the body's scale (polydisperse discs)
    double r2 = 0;
    for (int c = 0; c < g.n_circles; ++c)
        r2 += g.radius[static_cast<std::size_t>(c)] * g.radius[static_cast<std::size_t>(c)];
    const double cs = std::cos(b.theta[k]), sn = std::sin(b.theta[k]);
    std::vector<LammpsAtom> out;
    for (int c = 0; c < g.n_circles; ++c) {
        const auto cc = static_cast<std::size_t>(c);
        const double ox = sc * (cs * g.offset_x[cc] - sn * g.offset_y[cc]);
        const double oy = sc * (sn * g.offset_x[cc] + cs * g.offset_y[cc]);
        LammpsAtom a;
        a.mol = g.n_circles > 1 ? static_cast<long long>(b.id[k] + 1) : 0LL;
        a.type = g.n_circles > 1 ? 2 : 1;
        a.r = g.n_circles > 1 ? g.radius[cc] * sc : b.radius[k];
        a.mass = g.n_circles > 1 ? b.mass[k] * g.radius[cc] * g.radius[cc] / r2 : b.mass[k];
        a.x = g.n_circles > 1 ? b.x[k] + ox : b.x[k];
        a.y = g.n_circles > 1 ? b.y[k] + oy : b.y[k];
        a.vx = g.n_circles > 1 ? b.vx[k] - b.omega[k] * oy : b.vx[k];
        a.vy = g.n_circles > 1 ? b.vy[k] + b.omega[k] * ox : b.vy[k];
        a.w = b.omega[k];
        out.push_back(a);
    }
    return out;
}

inline void lammps_close(std::FILE* f, const std::string& path) {
    const bool ok = std::ferror(f) == 0;
    if (std::fclose(f) != 0 || !ok) throw std::runtime_error("writing " + path + " failed");
}
}  // namespace lammps_detail

/// The state the exported files hold, in their order: positions, orientations,
/// velocities and spins (no contact history, no forces).
template <class Sim>
std::vector<BodyInit> lammps_state(const Sim& sim) {
    const Bodies& b = sim.bodies();
    std::vector<BodyInit> init;
    init.reserve(b.size());
    for (const std::size_t k : lammps_order(sim)) {
        BodyInit s;
        s.kind = static_cast<BodyKind>(b.kind[k]);
        s.x = b.x[k];
        s.y = b.y[k];
        s.theta = b.theta[k];
        s.vx = b.vx[k];
        s.vy = b.vy[k];
        s.omega = b.omega[k];
        s.scale = b.radius[k] / lammps_detail::lammps_base_radius<Sim>(sim.shape().geometry(s.kind));
        init.push_back(s);
    }
    return init;
}

/// Writes the state as a LAMMPS data file (see the top of this file).
template <class Sim>
LammpsExport write_lammps_data(const Sim& sim, const std::string& path, const LammpsDataDef& def) {
    const auto box = sim.boundary().container();
    std::vector<lammps_detail::LammpsAtom> atoms;
    LammpsExport e;
    double top = box.y_min;
    for (const std::size_t k : lammps_order(sim)) {
        const auto a = lammps_detail::lammps_atoms(sim, k);
        e.rigid_bodies += a.size() > 1;
        for (const auto& c : a) top = std::max(top, c.y + c.r);
        atoms.insert(atoms.end(), a.begin(), a.end());
    }
    e.atoms = atoms.size();
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + path);
    std::fprintf(f, "%s\n\n", def.title.empty() ? "LAMMPS data file from grainflow" : def.title.c_str());
    std::fprintf(f, "%zu atoms\n%d atom types\n\n", atoms.size(), def.molecules ? 2 : 1);
    std::fprintf(f, "%g %g xlo xhi\n%g %g ylo yhi\n-0.5 0.5 zlo zhi\n\n", box.x_min - def.side_margin,
                 box.x_max + def.side_margin, box.y_min - def.bottom_margin, std::ceil(top) + def.top_room);
    std::fprintf(f, "Atoms # sphere\n\n");  // id type diameter density x y z
    for (std::size_t i = 0; i < atoms.size(); ++i) {
        const auto& a = atoms[i];
        std::fprintf(f, "%zu %d %.17g %.17g %.17g %.17g 0\n", i + 1, a.type, 2 * a.r, lammps_density(a.mass, a.r), a.x,
                     a.y);
    }
    std::fprintf(f, "\nVelocities\n\n");  // id vx vy vz wx wy wz
    for (std::size_t i = 0; i < atoms.size(); ++i)
        std::fprintf(f, "%zu %.17g %.17g 0 0 0 %.17g\n", i + 1, atoms[i].vx, atoms[i].vy, atoms[i].w);
    if (def.molecules) {
        std::fprintf(f, "\nMolecules\n\n");
        for (std::size_t i = 0; i < atoms.size(); ++i) std::fprintf(f, "%zu %lld\n", i + 1, atoms[i].mol);
    } else if (e.rigid_bodies > 0) {
        std::fclose(f);
        throw std::invalid_argument("write_lammps_data: bodies of several circles need the Molecules section");
    }
    lammps_detail::lammps_close(f, path);
    return e;
}

/// Writes the multi-circle bodies as a `fix rigid/small molecule infile` file
/// (one line a body: molecule id, mass, x y z of the centre of mass, the
/// inertia tensor ixx iyy izz ixy ixz iyz about it, v, angular momentum, image
/// flags). izz, the only component a 2D run uses, is the sum over the body's
/// circles, as uniform discs, of m r^2 / 2 + m |c|^2 (c the circle's offset):
/// worked out here from the circles, not taken from the shape, so that a
/// shape's wrong inertia shows as a difference from LAMMPS (tests/lammps). The
/// in-plane components are what LAMMPS computes itself (its circles as 3D
/// spheres), so that the principal axes it finds are the body's. The angular
/// momentum is izz omega. Returns the number of bodies written.
template <class Sim>
std::size_t write_lammps_rigid_bodies(const Sim& sim, const std::string& path) {
    const Bodies& b = sim.bodies();
    std::vector<std::size_t> rigid;
    for (const std::size_t k : lammps_order(sim))
        if (sim.shape().geometry(static_cast<BodyKind>(b.kind[k])).n_circles > 1) rigid.push_back(k);
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + path);
    std::fprintf(f,
                 "# fix rigid/small infile from grainflow (grainflow/io/lammps.hpp): id masstotal xcm ycm zcm "
                 "ixx iyy izz ixy ixz iyz vxcm vycm vzcm lx ly lz ixcm iycm izcm\n");
    std::fprintf(f, "%zu\n", rigid.size());
    for (const std::size_t k : rigid) {
        double ixx = 0, iyy = 0, izz = 0, ixy = 0;
        for (const auto& a : lammps_detail::lammps_atoms(sim, k)) {
            const double dx = a.x - b.x[k], dy = a.y - b.y[k], s = 0.4 * a.mass * a.r * a.r;
            ixx += a.mass * dy * dy + s;
            iyy += a.mass * dx * dx + s;
            izz += 0.5 * a.mass * a.r * a.r + a.mass * (dx * dx + dy * dy);
            ixy -= a.mass * dx * dy;
        }
        std::fprintf(f, "%lld %.17g %.17g %.17g 0 %.17g %.17g %.17g %.17g 0 0 %.17g %.17g 0 0 0 %.17g 0 0 0\n",
                     static_cast<long long>(b.id[k] + 1), b.mass[k], b.x[k], b.y[k], ixx, iyy, izz, ixy, b.vx[k],
                     b.vy[k], izz * b.omega[k]);
    }
    lammps_detail::lammps_close(f, path);
    return rigid.size();
}

/// Writes the LAMMPS commands for the walls of the *open* silo (the state's
/// boundary, opened if it is not) and what benchmarks/lammps/reinsert.py
/// needs (benchmarks/lammps/discharge.in includes the file): a wall segment
/// along a whole side or the whole base is a `fix wall/gran` plane; the others
/// (the pieces of a wall with an orifice) are blocks `thickness` thick on the
/// outer side of their segment, a `fix wall/gran/region` each. The law is
/// `lammps_law` (gran/<law> of the input) with the input's variables kn kt
/// gamman gammat mu. Then the exit rule, the half width, and the reinsertion
/// band's bottom: grainflow's when the state is an open discharge (it was fixed
/// at the opening), else -1 (reinsert.py fixes it at LAMMPS' opening).
template <class Sim>
void write_lammps_walls(const Sim& sim, const std::string& path, const std::string& title, double thickness = 0.01,
                        const std::string& lammps_law = "hertz/history") {
    const auto box = sim.boundary().container();
    auto g17 = [](double v) {
        char b[32];
        std::snprintf(b, sizeof b, "%.17g", v);
        return std::string(b);
    };
    auto open = sim.boundary();
    if (!open.is_open()) open.open();
    std::vector<double> xplanes;  // whole side walls
    bool base_plane = false;
    std::vector<std::string> blocks;
    const double eps = 1e-12;
    for (const auto& sg : open.segments()) {
        char buf[256];
        if (std::fabs(sg.x0 - sg.x1) < eps) {  // vertical
            const double lo = std::min(sg.y0, sg.y1), hi = std::max(sg.y0, sg.y1), x = sg.x0;
            if (lo <= box.y_min + eps && hi >= box.y_max - eps) {
                xplanes.push_back(x);
                continue;
            }
            const double x0 = x > 0 ? x : x - thickness, x1 = x > 0 ? x + thickness : x;
            std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g", x0, x1, lo, hi);
        } else if (std::fabs(sg.y0 - sg.y1) < eps) {  // horizontal: the base
            const double lo = std::min(sg.x0, sg.x1), hi = std::max(sg.x0, sg.x1), y = sg.y0;
            if (lo <= box.x_min + eps && hi >= box.x_max - eps && std::fabs(y - box.y_min) < eps) {
                base_plane = true;
                continue;
            }
            std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g", lo, hi, y - thickness, y);
        } else {
            throw std::runtime_error("export-lammps: a sloped wall segment has no LAMMPS counterpart here");
        }
        blocks.emplace_back(buf);
    }
    std::sort(xplanes.begin(), xplanes.end());
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + path);
    std::fprintf(f, "# %s\n", title.c_str());
    const std::string law = lammps_law + " ${kn} ${kt} ${gamman} ${gammat} ${mu} 1";  // the input's variables
    if (!xplanes.empty())
        std::fprintf(f, "fix wall_x all wall/gran %s xplane %s %s\n", law.c_str(),
                     xplanes.front() < 0 ? g17(xplanes.front()).c_str() : "NULL",
                     xplanes.back() > 0 ? g17(xplanes.back()).c_str() : "NULL");
    if (base_plane)
        std::fprintf(f, "fix wall_y all wall/gran %s yplane %s NULL\n", law.c_str(), g17(box.y_min).c_str());
    // one fix a block: fix wall/gran/region on a union of blocks with `side out` gave NaN
    // forces in the first step with this LAMMPS (2022); each block on its own works
    for (std::size_t k = 0; k < blocks.size(); ++k) {
        std::fprintf(f, "region wall_b%zu block %s -0.5 0.5 side out units box\n", k, blocks[k].c_str());
        std::fprintf(f, "fix wall_r%zu all wall/gran/region %s region wall_b%zu\n", k, law.c_str(), k);
    }
    // what the reinsertion (reinsert.py) needs
    const bool lateral = std::string(std::decay_t<decltype(open)>::name) == "lateral_orifice";
    std::fprintf(f,
                 "variable exit_rule equal %d   # 1: centre and every circle beyond x = half_width; 2: below y = 0\n",
                 lateral ? 1 : 2);
    std::fprintf(f, "variable half_width equal %.17g\n", box.x_max);
    std::fprintf(f, "variable wall_thickness equal %.17g\n", thickness);
    // the band of reinsertion: grainflow's when the state is a flowing discharge (it
    // was fixed at the opening), else < 0: reinsert.py fixes it at LAMMPS' opening
    std::fprintf(f, "variable band_bottom equal %.17g\n",
                 sim.boundary().is_open() ? sim.reinsertion_band_bottom() : -1.0);
    lammps_detail::lammps_close(f, path);
}

}  // namespace grainflow::io
