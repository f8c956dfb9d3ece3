// LAMMPS as a test oracle (label `lammps`, tests/CMakeLists.txt): grainflow and
// LAMMPS run from the same state, exported by grainflow/io/lammps.hpp, with the
// LAMMPS input of the benchmarks (benchmarks/lammps/bed.in), and their results
// are compared body by body.
//
//   beds/disc, beds/disc_hooke, beds/dumbbell   the fixtures: settled beds of
//       3000 discs (HertzHistory; HookeHistory) and of 2000 dumbbells in the
//       study's closed lateral silo (walls x = +-50), saved as checkpoints in
//       the work directory;
//   hertz_discs, hooke_discs   1000 steps of the disc bed with HertzHistory
//       (gran/hertz/history) and HookeHistory (gran/hooke/history);
//   dumbbells_short            1000 steps of the dumbbell bed (fix rigid/small);
//   dumbbells_averages         30000 steps of it, time averages;
//   discharge_run -- SEED      the disc bed opened (the study's lateral orifice,
//       W = 25) and run 6 time units by both codes with the same reinsertion
//       rule, from a seeded perturbation of the bed; discharge_compare -- SEEDS
//       compares the discharged counts of the seeds' runs.
//
// Each code starts from the file's state (no contact history): LAMMPS reads the
// data file, grainflow builds a Simulation from io::lammps_state, the same
// doubles (17 digits). Where a tolerance is round-off, the reason sits next to
// it; docs/accuracy.md ("Against LAMMPS in the test suite") has the measured
// differences.
#define BOOST_TEST_MODULE lammps_oracle
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <grainflow/bed.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/lammps.hpp>
#include <grainflow/random.hpp>
#include <grainflow/simulation.hpp>

namespace gf = grainflow;
namespace fs = std::filesystem;

namespace {

const std::string lmp = GRAINFLOW_LMP;                                 // Debian's lammps: lmp
const fs::path bed_in = fs::path(GRAINFLOW_LAMMPS_INPUTS) / "bed.in";  // benchmarks/lammps
const fs::path work = GRAINFLOW_LAMMPS_WORK;                           // scratch, under build/

using Silo = gf::boundary::LateralOrifice;  // closed: the study's silo, walls x = +-50
template <class Shape, class Law = gf::contact::HertzHistory>
using Sim = gf::Simulation<Shape, Law, Silo>;

constexpr std::size_t n_discs = 3000, n_dumbbells = 2000;

/// The steps of a comparison: `steps`, or GRAINFLOW_LAMMPS_STEPS when set (to
/// measure how the differences grow; the tolerances hold for the defaults).
std::int64_t steps_or_env(std::int64_t steps) {
    const char* e = std::getenv("GRAINFLOW_LAMMPS_STEPS");
    return e ? std::stoll(e) : steps;
}

gf::SimulationDef sim_def() {
    gf::SimulationDef d;  // dt = 1e-4, skin 0.3: bed.in's
    d.dt = 1e-4;
    return d;
}

fs::path bed_path(const char* kind) { return work / (std::string(kind) + "_bed.ckpt"); }

/// The settled bed: the lattice fill (gap 0.05) of the bodies, settled to a
/// kinetic energy per body below 1e-4 M g d (grainflow::bed::Settler; each
/// stage fails after 60 time units, where these beds settle in 12 to 19).
template <class Shape, class Law = gf::contact::HertzHistory>
void make_bed(std::size_t n, double x_db, const char* kind) {
    const Shape shape{};
    const double hw = Silo::Def{}.half_width;
    gf::fill::FillDef fd;
    fd.count = n;
    fd.dumbbell_fraction = x_db;
    fd.method = gf::fill::Method::lattice;
    fd.region = {-hw, hw, 0.0, gf::fill::lattice_height(shape, 2 * hw, n, x_db, fd.gap)};
    Sim<Shape, Law> sim(sim_def(), shape, Law{}, Silo{}, gf::fill::place(shape, fd));
    gf::bed::SettleDef sd;
    sd.max_time = 60;
    gf::bed::Settler settler(sim, sd);
    while (!settler.done()) settler.advance();
    BOOST_TEST(sim.kinetic_energy_per_body() < sd.threshold);
    fs::create_directories(work);
    sim.save(bed_path(kind).string());
    BOOST_TEST_MESSAGE(kind << " bed: " << n << " bodies settled in " << sim.time() << " time units, KE/body "
                            << sim.kinetic_energy_per_body() << " M g d");
}

/// The bed of the fixture, loaded.
template <class Shape, class Law = gf::contact::HertzHistory>
std::unique_ptr<Sim<Shape, Law>> load_bed(const char* kind) {
    std::vector<gf::BodyInit> one(1);
    one[0].y = 10;
    one[0].kind = Shape{}.accepts(gf::BodyKind::disc) ? gf::BodyKind::disc : gf::BodyKind::dumbbell;
    auto sim = std::make_unique<Sim<Shape, Law>>(sim_def(), Shape{}, Law{}, Silo{}, one);
    BOOST_TEST_REQUIRE(fs::exists(bed_path(kind)),
                       "no bed " << bed_path(kind) << ": the fixture test lammps_bed_" << kind << " makes it");
    sim->load(bed_path(kind).string());
    return sim;
}

// ---- what each code reports ----------------------------------------------------------

/// A state at one instant: every circle's centre (the data file's atom order),
/// every body's velocity, the kinetic energy of the bodies and the mean height
/// of the circles (of the bodies, for discs or dumbbells only).
struct Snapshot {
    std::vector<double> x, y;    ///< per circle
    std::vector<double> vx, vy;  ///< per body (its centre of mass)
    double ke = 0, mean_y = 0;
};

/// grainflow's snapshot, circles in the data file's order (bodies by id, then
/// their circles; the bodies' ids are the file's order, io::lammps_state).
template <class S>
Snapshot snapshot(const S& sim) {
    const gf::Bodies& b = sim.bodies();
    const gf::CircleView c = sim.circles();
    Snapshot s;
    std::vector<std::size_t> at(b.size());
    for (std::size_t k = 0; k < b.size(); ++k) at[static_cast<std::size_t>(b.id[k])] = k;
    for (const std::size_t k : at) {
        s.ke +=
            0.5 * b.mass[k] * (b.vx[k] * b.vx[k] + b.vy[k] * b.vy[k]) + 0.5 * b.inertia[k] * b.omega[k] * b.omega[k];
        s.vx.push_back(b.vx[k]);  // the circles' own velocities are the mid-step ones (simulation.hpp)
        s.vy.push_back(b.vy[k]);
        if constexpr (S::one_circle) {
            s.x.push_back(b.x[k]);
            s.y.push_back(b.y[k]);
        } else {
            for (int j = 0; j < b.n_circles[k]; ++j) {
                const auto i = static_cast<std::size_t>(b.first_circle[k] + j);
                s.x.push_back(c.x[i]);
                s.y.push_back(c.y[i]);
            }
        }
    }
    for (const double y : s.y) s.mean_y += y;
    s.mean_y /= static_cast<double>(s.y.size());
    return s;
}

/// A thermo line of bed.in: step, atoms, translational and rotational kinetic
/// energy of the bodies, mean height of the atoms.
struct Thermo {
    long step = 0;
    double ke = 0, mean_y = 0;
};

std::vector<Thermo> thermo_lines(const fs::path& log) {
    std::ifstream is(log);
    std::string line;
    std::vector<Thermo> out;
    bool on = false;
    while (std::getline(is, line)) {
        std::istringstream ls(line);
        std::string first;
        ls >> first;
        if (first == "Step") {
            on = true;
            continue;
        }
        if (first == "Loop") on = false;
        if (!on || first.empty() || first.find_first_not_of("0123456789") != std::string::npos) continue;
        Thermo t;
        double atoms = 0, kt = 0, kr = 0;
        t.step = std::stol(first);
        ls >> atoms >> kt >> kr >> t.mean_y;
        t.ke = kt + kr;
        if (out.empty() || out.back().step != t.step) out.push_back(t);  // a second run repeats its first line
    }
    return out;
}

/// Runs bed.in on the data file with `vars` (-var NAME VALUE ...) and returns
/// the dump it writes after the run (bodies of `circles` atoms each: their
/// velocity the mean of their atoms', which for equal circles is the centre of
/// mass's), the last thermo line's energy and height, and every thermo line in `lines`.
Snapshot run_lammps(const std::string& tag, const std::vector<std::string>& vars, int circles,
                    std::vector<Thermo>* lines = nullptr) {
    BOOST_TEST_REQUIRE(!lmp.empty(), "no lmp: install Debian's lammps package");
    const fs::path log = work / (tag + ".log"), dump = work / (tag + ".dump");
    fs::remove(dump);
    std::string cmd = "cd '" + work.string() + "' && OMP_NUM_THREADS=1 '" + lmp + "' -in '" + bed_in.string() +
                      "' -log '" + log.string() + "' -screen none -nocite -var dump '" + dump.string() + "'";
    for (std::size_t k = 0; k + 1 < vars.size(); k += 2) cmd += " -var " + vars[k] + " '" + vars[k + 1] + "'";
    const int status = std::system(cmd.c_str());
    BOOST_TEST_REQUIRE(status == 0, "LAMMPS failed (" << status << "): " << cmd << "; see " << log);
    const auto th = thermo_lines(log);
    BOOST_TEST_REQUIRE(!th.empty(), "no thermo lines in " << log);
    if (lines) *lines = th;
    Snapshot s;
    s.ke = th.back().ke;
    s.mean_y = th.back().mean_y;
    std::ifstream is(dump);
    std::string line;
    while (std::getline(is, line) && line.rfind("ITEM: ATOMS", 0) != 0) {
    }
    long id = 0;
    double x, y, vx, vy, w;
    while (is >> id >> x >> y >> vx >> vy >> w) {
        BOOST_TEST_REQUIRE(id == static_cast<long>(s.x.size() + 1), "dump not sorted by id at " << id);
        s.x.push_back(x);
        s.y.push_back(y);
        if (s.x.size() % static_cast<std::size_t>(circles) == 1 || circles == 1) {
            s.vx.push_back(0);
            s.vy.push_back(0);
        }
        s.vx.back() += vx / circles;
        s.vy.back() += vy / circles;
    }
    return s;
}

/// The largest differences between two snapshots of the same circles.
struct Diff {
    double ke = 0, mean_y = 0;  ///< relative
    double pos = 0, vel = 0;    ///< the largest |dx|, |dy| [d]; |dvx|, |dvy| [sqrt(g d)]
    std::size_t worst = 0;      ///< the circle of the largest position difference
};

Diff compare(const Snapshot& g, const Snapshot& l) {
    BOOST_TEST_REQUIRE(g.x.size() == l.x.size());
    BOOST_TEST_REQUIRE(g.vx.size() == l.vx.size());
    Diff d;
    d.ke = std::fabs(g.ke - l.ke) / std::fabs(l.ke);
    d.mean_y = std::fabs(g.mean_y - l.mean_y) / std::fabs(l.mean_y);
    for (std::size_t i = 0; i < g.x.size(); ++i) {
        const double p = std::max(std::fabs(g.x[i] - l.x[i]), std::fabs(g.y[i] - l.y[i]));
        if (p > d.pos) d.worst = i;
        d.pos = std::max(d.pos, p);
    }
    for (std::size_t i = 0; i < g.vx.size(); ++i)
        d.vel = std::max({d.vel, std::fabs(g.vx[i] - l.vx[i]), std::fabs(g.vy[i] - l.vy[i])});
    BOOST_TEST_MESSAGE("  KE: grainflow " << g.ke << ", LAMMPS " << l.ke << ", rel. diff " << d.ke);
    BOOST_TEST_MESSAGE("  mean y: grainflow " << g.mean_y << ", LAMMPS " << l.mean_y << ", rel. diff " << d.mean_y);
    BOOST_TEST_MESSAGE("  largest position difference " << d.pos << " d (circle " << d.worst + 1 << "), body velocity "
                                                        << d.vel << " sqrt(g d)");
    return d;
}

/// Writes the data file (and the rigid bodies' file) of a bed; returns the
/// bed.in variables that read them.
template <class S>
std::vector<std::string> export_bed(const S& bed, const std::string& tag) {
    fs::create_directories(work);
    gf::io::LammpsDataDef dd;
    dd.title = "grainflow tests/lammps/oracle.cpp: " + tag;
    dd.molecules = !S::one_circle;
    const fs::path data = work / (tag + ".data");
    gf::io::write_lammps_data(bed, data.string(), dd);
    std::vector<std::string> vars{"data", data.string()};
    if constexpr (!S::one_circle) {
        const fs::path rigid = work / (tag + ".rigid");
        gf::io::write_lammps_rigid_bodies(bed, rigid.string());
        vars.insert(vars.end(), {"rigid", rigid.string()});
    }
    return vars;
}

/// K steps of the disc bed with law L in both codes.
template <class L>
Diff disc_bed_run(const std::string& lammps_law, std::int64_t steps) {
    const auto bed = load_bed<gf::shape::Disc, L>(std::string(L::name) == "hooke_history" ? "disc_hooke" : "disc");
    auto vars = export_bed(*bed, "discs_" + std::string(L::name));
    Sim<gf::shape::Disc, L> g(bed->def(), bed->shape(), L{}, bed->boundary(), gf::io::lammps_state(*bed));
    g.run(steps);
    vars.insert(vars.end(), {"law", lammps_law, "steps", std::to_string(steps)});
    return compare(snapshot(g), run_lammps("discs_" + std::string(L::name), vars, 1));
}

/// What a dumbbell run of both codes gives.
struct DumbbellRun {
    Diff end;                  ///< at the end
    double drift = 0;          ///< the bound on the Richardson rotation's drift [d]
    double w_max = 0;          ///< the largest spin during the run
    std::vector<Thermo> g, l;  ///< KE and mean height every `every` steps: grainflow, LAMMPS
};

/// K steps of the dumbbell bed in both codes (LAMMPS: fix rigid/small with the
/// bodies' file), the thermo every `every` steps.
///
/// The integrators differ in the rotation. grainflow (simulation.hpp, phase A;
/// docs/physics.md, "Time integration") is velocity Verlet in (x, y, theta, omega): the spin
/// kicked by the torque, theta += omega dt and the body axes turned by exactly
/// that angle. LAMMPS' rigid/small kicks the angular momentum, omega = L / I,
/// and advances the quaternion with MathExtra::richardson: q + dt/2 omega x q,
/// normalised, once with the full step and twice with half steps, extrapolated
/// as 2 q_half - q_full and normalised. For a rotation about the fixed normal
/// of the plane that turns the body by omega dt (1 + (omega dt)^2 / 24)
/// (worked out in docs/accuracy.md), so each step a circle at distance r from
/// the centre moves r (omega dt)^3 / 24 farther than grainflow's. `drift` sums
/// that over the steps with the largest spin of each step: no circle can have
/// drifted more, before the contacts spread it.
DumbbellRun dumbbell_run(const std::string& tag, std::int64_t steps, std::int64_t every) {
    const auto bed = load_bed<gf::shape::Dumbbell>("dumbbell");
    auto vars = export_bed(*bed, tag);
    Sim<gf::shape::Dumbbell> g(bed->def(), bed->shape(), {}, bed->boundary(), gf::io::lammps_state(*bed));
    const double r = bed->shape().dumbbell.circle_diameter / 2,
                 dt = g.def().dt;  // the circles' distance from the centre
    DumbbellRun out;
    auto sample = [&] {
        const Snapshot s = snapshot(g);
        out.g.push_back({static_cast<long>(g.step_count()), s.ke, s.mean_y});
    };
    sample();
    for (std::int64_t k = 1; k <= steps; ++k) {
        g.run(1);
        double w = 0;
        for (const double o : g.bodies().omega) w = std::max(w, std::fabs(o));
        out.w_max = std::max(out.w_max, w);
        out.drift += r * std::pow(w * dt, 3) / 24;
        if (k % every == 0) sample();
    }
    vars.insert(vars.end(), {"steps", std::to_string(steps), "every", std::to_string(every)});
    out.end = compare(snapshot(g), run_lammps(tag, vars, 2, &out.l));
    BOOST_TEST_MESSAGE("  largest spin " << out.w_max << ", Richardson drift bound " << out.drift << " d");
    BOOST_TEST_REQUIRE(out.l.size() == out.g.size());
    return out;
}

/// The mean over the samples after the first.
double time_average(const std::vector<Thermo>& t, double Thermo::*field) {
    double s = 0;
    for (std::size_t k = 1; k < t.size(); ++k) s += t[k].*field;
    return s / static_cast<double>(t.size() - 1);
}

}  // namespace

BOOST_AUTO_TEST_SUITE(beds)
BOOST_AUTO_TEST_CASE(disc) { make_bed<gf::shape::Disc>(n_discs, 0.0, "disc"); }
BOOST_AUTO_TEST_CASE(dumbbell) { make_bed<gf::shape::Dumbbell>(n_dumbbells, 1.0, "dumbbell"); }
BOOST_AUTO_TEST_CASE(disc_hooke) { make_bed<gf::shape::Disc, gf::contact::HookeHistory>(n_discs, 0.0, "disc_hooke"); }
BOOST_AUTO_TEST_SUITE_END()

// Round-off is the only difference: after one step the positions are equal and
// the velocities within 1e-16 (the two codes sum a body's contact forces in
// different orders); the bed then amplifies those last digits (measured, Hertz:
// KE 6e-16 after 10 steps, 1.6e-13 after 1000, 5.9e-13 after 3000). The
// tolerances are 5 to 10 times the differences measured after 1000 steps
// (docs/accuracy.md), so that another compiler's or LAMMPS build's round-off
// passes (grainflow's bits do not depend on its SIMD backend: AVX-512, AVX2 and
// plain loops give the same state hashes, tests/parallel/threads.cpp and
// test_pair_rows_avx2 / _scalar); a force changed by a relative 1e-9 or more
// does not (the Hertz factor sqrt(R delta) times 1 + 1e-6: KE differs by
// 1.4e-6, positions by 5.8e-9 d; docs/accuracy.md lists the mutations).
BOOST_AUTO_TEST_CASE(hertz_discs) {
    const Diff d = disc_bed_run<gf::contact::HertzHistory>("hertz/history", steps_or_env(1000));
    BOOST_TEST(d.ke < 1e-12);      // measured 1.6e-13
    BOOST_TEST(d.mean_y < 2e-15);  // measured 2.6e-16: 2 ulp of 27 d
    BOOST_TEST(d.pos < 1e-13);     // measured 1.4e-14 d: 2 ulp of a coordinate in [32, 64)
}

// Hooke's contacts are stiffer at the settled bed's overlaps (k_n against
// Hertz's 3/2 k_n sqrt(R delta)), shorter and more of them per time unit, and the
// bed amplifies the last digits faster (KE 2e-14 after 100 steps, 3e-13 after
// 300, 1.4e-11 after 1000): the same rule, 5 to 10 times the measured.
BOOST_AUTO_TEST_CASE(hooke_discs) {
    const Diff d = disc_bed_run<gf::contact::HookeHistory>("hooke/history", steps_or_env(1000));
    BOOST_TEST(d.ke < 1e-10);      // measured 1.4e-11
    BOOST_TEST(d.mean_y < 2e-15);  // measured 3.9e-16
    BOOST_TEST(d.pos < 3e-12);     // measured 2.9e-13 d
}

BOOST_AUTO_TEST_CASE(dumbbells_short) {
    const DumbbellRun run = dumbbell_run("dumbbells_short", steps_or_env(1000), 100);
    // every circle within 3 times the Richardson drift bound (the integrators'
    // difference: the contacts pass a drifted circle's error to its neighbours
    // and back; measured up to 1.23 times the bound after 100 to 1000 steps)
    // plus the disc bed's round-off allowance (hertz_discs)
    BOOST_TEST(run.end.pos < 3 * run.drift + 1e-13);
    // the bodies' KE and mean height, with 4 to 10 times the measured
    // differences (docs/accuracy.md): the KE follows the velocities, which the
    // drift of the fastest-spinning bodies perturbs (KE 9.6e-13 after 1000
    // steps, where the disc bed's round-off alone gives 1.6e-13); the mean
    // height is equal but for the last digits (5.3e-16; 1 ulp is 1.8e-16
    // relative at 20 d)
    BOOST_TEST(run.end.ke < 1e-11);
    BOOST_TEST(run.end.mean_y < 2e-15);
}

BOOST_AUTO_TEST_CASE(dumbbells_averages) {
    const DumbbellRun run = dumbbell_run("dumbbells_averages", steps_or_env(30000), 500);
    const double ke_g = time_average(run.g, &Thermo::ke), ke_l = time_average(run.l, &Thermo::ke);
    const double y_g = time_average(run.g, &Thermo::mean_y), y_l = time_average(run.l, &Thermo::mean_y);
    const double dke = std::fabs(ke_g - ke_l) / ke_l, dy = std::fabs(y_g - y_l) / y_l;
    BOOST_TEST_MESSAGE("  time averages over " << run.g.size() - 1 << " samples: KE " << ke_g << " and " << ke_l
                                               << " (rel. diff " << dke << "), mean y " << y_g << " and " << y_l
                                               << " (rel. diff " << dy << ")");
    double worst = 0;  // the largest KE difference of a sample, relative to the mean KE
    for (std::size_t k = 0; k < run.g.size(); ++k) worst = std::max(worst, std::fabs(run.g[k].ke - run.l[k].ke) / ke_l);
    BOOST_TEST_MESSAGE("  largest KE difference of a sample " << worst << " of the mean KE");
    // 3 time units (six periods of the bed's breathing after the release of
    // the contact histories, KE between 0.006 and 0.24): the settled bed does
    // not decorrelate in that time. The differences start as the integrators'
    // drift (dumbbells_short) and grow with the bed's sensitivity to a
    // perturbation (the largest circle difference 5.4e-13 d after 1000 steps,
    // 2.3e-11 d after 30000, beyond the drift bound: the growth, not the drift,
    // sets them here), so the tolerances are 5 to 10 times the differences
    // measured at this horizon (docs/accuracy.md): the time-averaged KE 9.5e-12,
    // the mean height 3.9e-15, a sample's KE 3.8e-10 of the mean. A physics
    // difference between the codes gives 1e-6 and more (tests/lammps/oracle.cpp's
    // mutations, docs/accuracy.md); decorrelated runs would need a percent.
    BOOST_TEST(dke < 1e-10);
    BOOST_TEST(dy < 4e-14);
    BOOST_TEST(worst < 2e-9);
}

// ---- lateral discharge ------------------------------------------------------------------

namespace {

/// The seed of a discharge run: the first argument after `--` (tests/CMakeLists.txt).
int seed_argument() {
    const auto& m = boost::unit_test::framework::master_test_suite();
    BOOST_TEST_REQUIRE(m.argc >= 2, "discharge_run needs the seed: test_lammps --run_test=discharge_run -- SEED");
    return std::stoi(m.argv[m.argc - 1]);
}

fs::path discharge_result(int seed) { return work / ("discharge_" + std::to_string(seed) + ".txt"); }

/// The total of the last line of reinsert.py's log: step time exits total wall.
double lammps_discharged(const fs::path& rlog) {
    std::ifstream is(rlog);
    std::string line;
    double total = -1;
    while (std::getline(is, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ls(line);
        double step, t, exits;
        ls >> step >> t >> exits >> total;
    }
    return total;
}

constexpr std::int64_t discharge_steps = 60000;  ///< 6 time units from the opening
constexpr std::int64_t discharge_chunk = 500;    ///< LAMMPS: steps between reinsertions
/// The upper 99 % confidence bound of the standard deviation of grainflow's
/// count over seeds (discharge_run with GRAINFLOW_LAMMPS_GRAINFLOW_ONLY set,
/// seeds 1 to 20, docs/accuracy.md): s = 1.94 (mean 78.2), and s sqrt(19 /
/// chi2_{0.01, 19}) = s sqrt(19 / 7.633) = 3.05.
constexpr double discharge_sigma = 3.05;

}  // namespace

// One realisation: the disc bed with its velocities perturbed by a seeded
// 1e-6 sqrt(g d) (so that the seeds give independent runs: the reinsertion's
// seed alone does not reach the orifice in 6 time units), opened, run 6 time
// units by both codes from that same state with the same reinsertion rule
// (grainflow's ReinsertionDef defaults; LAMMPS: benchmarks/lammps/discharge.in
// and reinsert.py, every 500 steps, numpy's stream with the same seed). Writes
// the bodies each code discharged for discharge_compare.
BOOST_AUTO_TEST_CASE(discharge_run) {
    const int seed = seed_argument();
    const auto bed = load_bed<gf::shape::Disc>("disc");
    auto init = gf::io::lammps_state(*bed);
    gf::Random rng(static_cast<std::uint64_t>(seed));
    for (auto& b : init) {
        b.vx += 1e-6 * (2 * rng.uniform() - 1);
        b.vy += 1e-6 * (2 * rng.uniform() - 1);
    }
    gf::SimulationDef def = bed->def();
    def.seed = static_cast<std::uint64_t>(seed);
    Sim<gf::shape::Disc> g(def, bed->shape(), {}, bed->boundary(), init);
    const std::string tag = "discharge_" + std::to_string(seed);
    gf::io::LammpsDataDef dd;
    dd.title = "grainflow tests/lammps/oracle.cpp: " + tag;
    dd.side_margin = dd.bottom_margin = 5.0;  // room for the bodies that left, until reinsert.py moves them
    dd.top_room = 20.0;
    dd.molecules = true;  // discharge.in reads them
    const fs::path data = work / (tag + ".data"), scene = work / (tag + ".scene"), log = work / (tag + ".log"),
                   rlog = work / (tag + ".rlog");
    gf::io::write_lammps_data(g, data.string(), dd);
    gf::io::write_lammps_walls(g, scene.string(), tag + ": the open silo's walls");
    g.open_orifices();
    g.run(discharge_steps);
    const double ng = static_cast<double>(g.discharges().size());
    if (std::getenv("GRAINFLOW_LAMMPS_GRAINFLOW_ONLY")) {  // to measure grainflow's scatter (discharge_sigma)
        BOOST_TEST_MESSAGE("  seed " << seed << ": discharged in 6 time units: grainflow " << ng);
        return;
    }
    const std::string cmd = "cd '" + work.string() + "' && OMP_NUM_THREADS=1 '" + lmp + "' -in '" +
                            (fs::path(GRAINFLOW_LAMMPS_INPUTS) / "discharge.in").string() + "' -log '" + log.string() +
                            "' -screen none -nocite -var data '" + data.string() + "' -var scene '" + scene.string() +
                            "' -var here '" + GRAINFLOW_LAMMPS_INPUTS + "' -var chunk " +
                            std::to_string(discharge_chunk) + " -var warm_chunks 1 -var blocks 1 -var block_chunks " +
                            std::to_string(discharge_steps / discharge_chunk - 1) + " -var seed " +
                            std::to_string(seed) + " -var rlog '" + rlog.string() + "' > /dev/null";
    const int status = std::system(cmd.c_str());
    BOOST_TEST_REQUIRE(status == 0, "LAMMPS failed (" << status << "): " << cmd << "; see " << log);
    const double nl = lammps_discharged(rlog);
    BOOST_TEST_REQUIRE(nl >= 0, "no reinsertion log " << rlog);
    BOOST_TEST_MESSAGE("  seed " << seed << ": discharged in 6 time units: grainflow " << ng << ", LAMMPS " << nl);
    std::ofstream(discharge_result(seed)) << ng << ' ' << nl << '\n';
}

// The discharged counts of the seeds' runs (discharge_run) compared (the
// discharged mass is the count times the discs' one mass, pi/2). Under the
// hypothesis that both codes compute the same discharge, each code's counts are
// independent draws of one distribution (the two codes' runs of one seed start
// from the same state, which if anything correlates them and makes the
// difference smaller), of standard deviation sigma per run. The statistic is
// the difference of the means over its combined error, sigma sqrt(2 / n), and
// the test fails beyond 3.29: for normal counts a false failure once in 1000
// runs when sigma is right. sigma is the larger of the pooled standard
// deviation of this test's 2 n runs and discharge_sigma, the upper 99 %
// confidence bound of grainflow's, measured once over 20 seeds
// (docs/accuracy.md): the false-failure rate is below 1e-3 as long as the true
// sigma is below that bound, and a code whose counts scatter more widens its
// own threshold rather than failing at random.
BOOST_AUTO_TEST_CASE(discharge_compare) {
    const auto& m = boost::unit_test::framework::master_test_suite();
    BOOST_TEST_REQUIRE(m.argc >= 2, "discharge_compare needs the seeds: -- 1,2,3,4");
    std::vector<double> g, l;
    std::stringstream list(m.argv[m.argc - 1]);
    for (std::string s; std::getline(list, s, ',');) {
        std::ifstream is(discharge_result(std::stoi(s)));
        double a = -1, b = -1;
        is >> a >> b;
        BOOST_TEST_REQUIRE(a >= 0, "no result of seed " << s << " (" << discharge_result(std::stoi(s)) << ")");
        g.push_back(a);
        l.push_back(b);
    }
    const double n = static_cast<double>(g.size());
    auto mean = [](const std::vector<double>& v) {
        double s = 0;
        for (const double x : v) s += x;
        return s / static_cast<double>(v.size());
    };
    const double mg = mean(g), ml = mean(l);
    double ss = 0;
    for (std::size_t k = 0; k < g.size(); ++k) ss += (g[k] - mg) * (g[k] - mg) + (l[k] - ml) * (l[k] - ml);
    const double pooled = std::sqrt(ss / (2 * n - 2));
    const double sigma = std::max(discharge_sigma, pooled);
    const double z = std::fabs(mg - ml) / (sigma * std::sqrt(2 / n));
    BOOST_TEST_MESSAGE("  discharged in 6 time units, mean of " << n << " seeds: grainflow " << mg << ", LAMMPS " << ml
                                                                << "; pooled sigma " << pooled << ", used " << sigma
                                                                << "; z = " << z);
    BOOST_TEST(z < 3.29);  // two-sided normal tail 1e-3
}
