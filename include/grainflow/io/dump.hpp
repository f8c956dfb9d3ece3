#pragma once
// Particle snapshots as LAMMPS text dump files ("dump custom" layout), which
// OVITO, VMD and Python readers (ovito.io, MDAnalysis, pizza.py) open:
//
//   ITEM: TIMESTEP
//   <timestep>
//   ITEM: NUMBER OF ATOMS
//   <number of circles>
//   ITEM: BOX BOUNDS ff ff pp
//   <x_min> <x_max>
//   <y_min> <y_max>
//   -0.5 0.5
//   ITEM: ATOMS id mol type x y z radius vx vy omegaz theta speed
//   <one line per circle>
//
// One atom per circle, so that a body of several circles (a dumbbell) shows
// as its circles at their true radii. Columns (docs/outputs.md):
//   id      circle key + 1 (body id * circle_key_stride() + circle number + 1):
//           stable over a run, so OVITO follows a circle from frame to frame
//   mol     body id + 1 (LAMMPS ids are >= 1): the circles of one body share it
//   type    body kind + 1 (1 disc, 2 dumbbell, 3.. a user's kinds)
//   x y z   circle centre [d], z = 0
//   radius  circle radius [d]
//   vx vy   the circle centre's own velocity [sqrt(g d)], v + omega x (centre -
//           body centre of mass), from the body's end-of-step v and omega
//   omegaz  the body's spin [1/sqrt(d/g)]
//   theta   the body's orientation angle [rad] (as integrated, not wrapped)
//   speed   the body's centre-of-mass speed |v| [sqrt(g d)] (one colour per body)
// The box is the silo's container joined with the bounding box of its wall
// segments ("ff": not periodic, so atoms beyond it, bodies passing through an
// orifice, are legal); z is a slab -0.5..0.5 ("pp") for a 2D scene.
// The velocities are the bodies' at the end of the step, for every shape: the
// circle arrays of multi-circle shapes (circles()) hold the velocities of the
// force evaluation, half a kick (dt F / 2m) behind, while a disc-only scene's
// circles are its bodies; the dump gives the same state either way.
// Numbers are in their shortest form that reads back to the same double.
// The file is written to "<path>.partial" and renamed (atomic_file.hpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "../boundary/boundary.hpp"
#include "../error.hpp"
#include "../state.hpp"
#include "atomic_file.hpp"
#include "fields.hpp"

namespace grainflow::io {

/// The column names of the ATOMS section, in order.
inline constexpr const char* lammps_dump_columns = "id mol type x y z radius vx vy omegaz theta speed";

/// The dump's box: the container joined with the wall segments' bounding box [d].
template <class Boundary>
boundary::Rect dump_box(const Boundary& b) {
    boundary::Rect r = b.container();
    for (const auto& s : b.segments()) {
        r.x_min = std::min({r.x_min, s.x0, s.x1});
        r.x_max = std::max({r.x_max, s.x0, s.x1});
        r.y_min = std::min({r.y_min, s.y0, s.y1});
        r.y_max = std::max({r.y_max, s.y0, s.y1});
    }
    return r;
}

/// One LAMMPS dump frame of the simulation's circles (layout above).
/// `timestep` is written as given (usually sim.step_count()).
template <class Sim>
std::string lammps_dump(const Sim& sim, std::int64_t timestep) {
    const CircleView c = sim.circles();
    const auto& B = sim.bodies();
    const boundary::Rect box = dump_box(sim.boundary());
    const std::int64_t stride = sim.circle_key_stride();
    std::string s;
    s.reserve(160 + c.n * 200);
    auto num = [&s](double v) { detail::put_number(s, v); };
    s += "ITEM: TIMESTEP\n" + std::to_string(timestep) + "\nITEM: NUMBER OF ATOMS\n" + std::to_string(c.n) +
         "\nITEM: BOX BOUNDS ff ff pp\n";
    num(box.x_min);
    s += ' ';
    num(box.x_max);
    s += '\n';
    num(box.y_min);
    s += ' ';
    num(box.y_max);
    s += "\n-0.5 0.5\nITEM: ATOMS ";
    s += lammps_dump_columns;
    s += '\n';
    for (std::size_t i = 0; i < c.n; ++i) {
        const std::size_t b = sim.body_of_circle(i);
        const std::int64_t k = static_cast<std::int64_t>(i) - static_cast<std::int64_t>(B.first_circle[b]);
        require(k >= 0 && k < B.n_circles[b], "lammps_dump: circle ", i, " is not one of body ", b, "'s circles");
        s += std::to_string(B.id[b] * stride + k + 1);
        s += ' ';
        s += std::to_string(B.id[b] + 1);
        s += ' ';
        s += std::to_string(static_cast<int>(B.kind[b]) + 1);
        s += ' ';
        num(c.x[i]);
        s += ' ';
        num(c.y[i]);
        s += " 0 ";
        num(c.radius[i]);
        s += ' ';
        const double rx = c.x[i] - B.x[b], ry = c.y[i] - B.y[b];  // 0 for a one-circle body
        num(B.vx[b] - B.omega[b] * ry);
        s += ' ';
        num(B.vy[b] + B.omega[b] * rx);
        s += ' ';
        num(B.omega[b]);
        s += ' ';
        num(B.theta[b]);
        s += ' ';
        num(std::hypot(B.vx[b], B.vy[b]));
        s += '\n';
    }
    return s;
}

/// Writes lammps_dump(sim, timestep) to `path`, whole or not at all. A file
/// that cannot be written is a grainflow::error naming it.
template <class Sim>
void write_lammps_dump(const std::string& path, const Sim& sim, std::int64_t timestep) {
    write_file_atomic(path, lammps_dump(sim, timestep));
}

}  // namespace grainflow::io
