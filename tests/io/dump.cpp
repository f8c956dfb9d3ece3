// io/dump.hpp: the LAMMPS text dump that OVITO opens. The test parses the file
// back the way a dump reader does (the ITEM lines, the box, the ATOMS column
// names, then one whitespace-separated row per atom) and checks every number
// against the simulation it was written from, exactly: the writer uses the
// shortest round-trip form, so any loss of digits is a failure.
#define BOOST_TEST_MODULE dump
#include <boost/test/unit_test.hpp>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/dump.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;

namespace {

using MixSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;
using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
using SiloSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::LateralOrifice>;

/// A parsed dump frame.
struct Frame {
    std::vector<std::string> lines;  ///< every line, for the header checks
    std::int64_t timestep = -1;
    std::size_t atoms = 0;
    std::string bounds_kind;  ///< what follows "ITEM: BOX BOUNDS"
    double box[3][2] = {};
    std::vector<std::string> columns;
    std::vector<std::vector<std::string>> rows;
};

double to_double(const std::string& s) {
    double v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    BOOST_TEST_REQUIRE((r.ec == std::errc() && r.ptr == s.data() + s.size()), "not a number: '" << s << "'");
    return v;
}
std::int64_t to_int(const std::string& s) {
    std::int64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    BOOST_TEST_REQUIRE((r.ec == std::errc() && r.ptr == s.data() + s.size()), "not an integer: '" << s << "'");
    return v;
}
std::vector<std::string> words(const std::string& line) {
    std::istringstream is(line);
    std::vector<std::string> w;
    for (std::string t; is >> t;) w.push_back(t);
    return w;
}

/// Parses a dump as a reader that requires the exact LAMMPS item order does.
Frame parse(const std::string& text) {
    Frame f;
    std::istringstream is(text);
    for (std::string line; std::getline(is, line);) f.lines.push_back(line);
    BOOST_TEST_REQUIRE(f.lines.size() >= 9u);
    BOOST_TEST(f.lines[0] == "ITEM: TIMESTEP");
    f.timestep = to_int(f.lines[1]);
    BOOST_TEST(f.lines[2] == "ITEM: NUMBER OF ATOMS");
    f.atoms = static_cast<std::size_t>(to_int(f.lines[3]));
    const std::string bb = "ITEM: BOX BOUNDS";
    BOOST_TEST_REQUIRE(f.lines[4].rfind(bb, 0) == 0u);
    f.bounds_kind = f.lines[4].substr(bb.size());
    for (int d = 0; d < 3; ++d) {
        const auto w = words(f.lines[static_cast<std::size_t>(5 + d)]);
        BOOST_TEST_REQUIRE(w.size() == 2u, "box line " << d << ": '" << f.lines[static_cast<std::size_t>(5 + d)] << "'");
        f.box[d][0] = to_double(w[0]);
        f.box[d][1] = to_double(w[1]);
    }
    const std::string at = "ITEM: ATOMS ";
    BOOST_TEST_REQUIRE(f.lines[8].rfind(at, 0) == 0u);
    f.columns = words(f.lines[8].substr(at.size()));
    for (std::size_t k = 9; k < f.lines.size(); ++k) {
        f.rows.push_back(words(f.lines[k]));
        BOOST_TEST_REQUIRE(f.rows.back().size() == f.columns.size(), "atom line " << k << ": '" << f.lines[k] << "'");
    }
    return f;
}

std::size_t column(const Frame& f, const std::string& name) {
    for (std::size_t k = 0; k < f.columns.size(); ++k)
        if (f.columns[k] == name) return k;
    BOOST_TEST_REQUIRE(false, "no column '" << name << "'");
    return 0;
}

/// Every check of a frame against the simulation it was written from.
template <class Sim>
void check_frame(const Sim& sim, const Frame& f, std::int64_t timestep) {
    const gf::CircleView c = sim.circles();
    const auto& B = sim.bodies();
    BOOST_TEST(f.timestep == timestep);
    // the count is the circles', not the bodies' (bug: a body count would make
    // OVITO read too few lines and drop the second circle of each dumbbell)
    BOOST_TEST(f.atoms == c.n);
    BOOST_TEST(f.rows.size() == c.n);
    // "ff ff pp": walls in x and y, a periodic slab in z (2D)
    BOOST_TEST(f.bounds_kind == " ff ff pp");
    const gf::boundary::Rect box = sim.boundary().container();
    BOOST_TEST(f.box[0][0] == box.x_min);
    BOOST_TEST(f.box[0][1] == box.x_max);
    BOOST_TEST(f.box[1][0] == box.y_min);
    BOOST_TEST(f.box[1][1] == box.y_max);
    BOOST_TEST(f.box[2][0] == -0.5);
    BOOST_TEST(f.box[2][1] == 0.5);
    // the column names OVITO maps to its standard properties (Particle
    // Identifier, Molecule Identifier, Particle Type, Position, Radius,
    // Velocity, Angular Velocity.Z), in this order, then ours
    const std::vector<std::string> expected = {"id", "mol",    "type",  "x",     "y",    "z",
                                               "radius", "vx", "vy", "omegaz", "theta", "speed"};
    BOOST_TEST(f.columns == expected, boost::test_tools::per_element());

    const std::size_t cid = column(f, "id"), cmol = column(f, "mol"), ctype = column(f, "type"), cx = column(f, "x"),
                      cy = column(f, "y"), cz = column(f, "z"), cr = column(f, "radius"), cvx = column(f, "vx"),
                      cvy = column(f, "vy"), cw = column(f, "omegaz"), cth = column(f, "theta"),
                      csp = column(f, "speed");
    std::set<std::int64_t> ids;
    std::map<std::int64_t, int> per_mol;
    for (std::size_t i = 0; i < f.rows.size() && i < c.n; ++i) {
        const auto& r = f.rows[i];
        const std::size_t b = sim.body_of_circle(i);
        // exact equality: shortest round-trip numbers (bug: a fixed precision
        // such as %g's 6 digits, or iostream's default, loses the last digits)
        BOOST_TEST(to_double(r[cx]) == c.x[i]);
        BOOST_TEST(to_double(r[cy]) == c.y[i]);
        BOOST_TEST(to_double(r[cz]) == 0.0);
        BOOST_TEST(to_double(r[cr]) == c.radius[i]);
        // the circle centre's velocity from the body's end-of-step state, the
        // same expression (bug: the body's v for every circle, ignoring the spin)
        const double rx = c.x[i] - B.x[b], ry = c.y[i] - B.y[b];
        const double vx = to_double(r[cvx]), vy = to_double(r[cvy]);
        BOOST_TEST(vx == B.vx[b] - B.omega[b] * ry);
        BOOST_TEST(vy == B.vy[b] + B.omega[b] * rx);
        BOOST_TEST(to_double(r[cw]) == B.omega[b]);
        if constexpr (!Sim::one_circle) {
            // and it is the circle velocity that the step's forces saw,
            // advanced by the second half kick of velocity Verlet, dt/2 (F/m -
            // g y, tau/I): undoing the kick gives the stored circle value to
            // rounding (1e-12 for velocities of order 1, a few roundings of
            // 1e-16 each; bug: circles mixed up, the spin's sign flipped, the
            // offset from the wrong centre, all of order |w| |r| ~ 0.01 or more)
            const double half = 0.5 * sim.def().dt;
            const double vxh = B.vx[b] - half * B.fx[b] * B.inv_mass[b];
            const double vyh = B.vy[b] - half * (B.fy[b] * B.inv_mass[b] - sim.def().gravity);
            const double wh = B.omega[b] - half * B.torque[b] * B.inv_inertia[b];
            BOOST_TEST(std::fabs(vxh - wh * ry - c.vx[i]) < 1e-12);
            BOOST_TEST(std::fabs(vyh + wh * rx - c.vy[i]) < 1e-12);
        } else {  // a disc scene's circles are its bodies: exactly them
            BOOST_TEST(vx == c.vx[i]);
            BOOST_TEST(vy == c.vy[i]);
        }
        BOOST_TEST(to_double(r[cth]) == B.theta[b]);
        BOOST_TEST(to_double(r[csp]) == std::hypot(B.vx[b], B.vy[b]));
        // mol and type are the body's id and kind + 1 (bug: the dense index,
        // which changes with every spatial sort, instead of the stable id)
        const std::int64_t mol = to_int(r[cmol]);
        BOOST_TEST(mol == B.id[b] + 1);
        BOOST_TEST(to_int(r[ctype]) == B.kind[b] + 1);
        ++per_mol[mol];
        // ids: unique and positive, the circle key + 1 (stable: body id x stride + k)
        const std::int64_t id = to_int(r[cid]);
        BOOST_TEST(id >= 1);
        BOOST_TEST(ids.insert(id).second, "atom id " << id << " twice");
        BOOST_TEST((id - 1) / sim.circle_key_stride() == B.id[b]);
    }
    // every body's circles share one mol, and only they do (bug: a circle
    // given its neighbour's body, or the dumbbell written as one atom)
    BOOST_TEST(per_mol.size() == B.size());
    for (std::size_t b = 0; b < B.size(); ++b) BOOST_TEST(per_mol[B.id[b] + 1] == B.n_circles[b]);
}

/// Discs and dumbbells fallen for a while in a box: moving, spinning, some in
/// contact, and spatially sorted at the rebuilds (dense index != id).
template <class Sim, class Shape>
Sim fallen(const Shape& shape, double xdb) {
    const gf::fill::FillDef fd{.region = {-8, 8, 1, 14}, .count = 40, .dumbbell_fraction = xdb, .seed = 3};
    Sim sim(gf::SimulationDef{}, shape, gf::contact::HertzHistory{}, gf::boundary::Box({-8, 8, 0, 20}),
            gf::fill::place(shape, fd));
    sim.run(3000);
    return sim;
}

}  // namespace

BOOST_AUTO_TEST_CASE(discs_and_dumbbells_round_trip) {
    const MixSim sim = fallen<MixSim>(gf::shape::Mixture{}, 0.5);
    const auto& B = sim.bodies();
    int dumbbells = 0;
    bool moving = false, permuted = false;
    for (std::size_t b = 0; b < B.size(); ++b) {
        dumbbells += B.kind[b] == 1;
        moving = moving || B.vy[b] != 0.0;
        permuted = permuted || B.id[b] != static_cast<std::int64_t>(b);
    }
    // the scene exercises what the checks are about: two-circle bodies, nonzero
    // velocities, and ids that differ from dense indices
    BOOST_TEST_REQUIRE(dumbbells > 5);
    BOOST_TEST_REQUIRE(moving);
    BOOST_TEST_REQUIRE(permuted);
    const Frame f = parse(gf::io::lammps_dump(sim, sim.step_count()));
    check_frame(sim, f, 3000);
    BOOST_TEST(f.atoms == B.size() + static_cast<std::size_t>(dumbbells));
}

BOOST_AUTO_TEST_CASE(discs_only_scene_uses_the_bodies_as_circles) {
    // shape::Disc's circle view points into the body arrays (one_circle path)
    const DiscSim sim = fallen<DiscSim>(gf::shape::Disc{}, 0.0);
    const Frame f = parse(gf::io::lammps_dump(sim, 42));
    check_frame(sim, f, 42);
    BOOST_TEST(f.atoms == 40u);
}

BOOST_AUTO_TEST_CASE(silo_box_is_the_container) {
    // an open lateral-orifice silo: the box is the container (the segments lie
    // on it), not the bed's extent
    gf::boundary::LateralOrifice silo({.half_width = 10, .wall_height = 30, .width = 5, .bottom = 1});
    const gf::shape::Mixture shape{};
    const gf::fill::FillDef fd{.region = {-10, 10, 0, 8}, .count = 30, .dumbbell_fraction = 0.5, .seed = 2};
    SiloSim sim(gf::SimulationDef{}, shape, gf::contact::HertzHistory{}, silo, gf::fill::place(shape, fd));
    sim.open_orifices();
    sim.run(500);
    const Frame f = parse(gf::io::lammps_dump(sim, sim.step_count()));
    check_frame(sim, f, 500);
    BOOST_TEST(f.box[0][0] == -10.0);
    BOOST_TEST(f.box[0][1] == 10.0);
    BOOST_TEST(f.box[1][1] == 30.0);
}

BOOST_AUTO_TEST_CASE(file_is_written_whole_and_errors_name_the_path) {
    const MixSim sim = fallen<MixSim>(gf::shape::Mixture{}, 0.5);
    const std::string path = gtest::temp_path("dump.0.lammpstrj");
    gf::io::write_lammps_dump(path, sim, 7);
    std::ifstream is(path, std::ios::binary);
    std::stringstream ss;
    ss << is.rdbuf();
    // the file is the string variant's bytes, and no temporary is left beside it
    BOOST_TEST(ss.str() == gf::io::lammps_dump(sim, 7));
    BOOST_TEST(!std::filesystem::exists(path + ".partial"));
    std::filesystem::remove(path);
    const std::string bad = gtest::temp_path("no_such_dir/dump.lammpstrj");
    gtest::expect_error([&] { gf::io::write_lammps_dump(bad, sim, 7); }, {"no_such_dir/dump.lammpstrj"});
}
