// work_precision: error against cost of the time step (issue 17, the
// work-precision part; benchmarks/README.md, docs/accuracy.md).
//
// For a sweep of time steps dt = f x 1e-4 it measures, for each case, a few
// quantities, their error against a converged reference and the wall-clock
// time of the run:
//
//   collisions  free space (gravity 0): a disc-disc head-on collision
//               (restitution, contact duration), an oblique one (normal
//               restitution, rebound spin) and a dumbbell falling at an angle
//               onto the base of a Box (restitution, rebound spin); reference
//               dt = --ref_dt (1e-7), its convergence shown by --ref_check_dt
//               (2e-7) against it; each dt at --phases phases of the first
//               touch within a step, the mean over them;
//   bed         a settled bed of discs (lattice fill in a Box), settled at each
//               dt from the same initial state: base pressure, bed height;
//               reference: the smallest dt of the sweep;
//   discharge   a reduced lateral discharge (LateralOrifice), one bed settled
//               once at dt = 1e-4 and cached, then discharged at each dt: Q and
//               its block error; reference: the smallest dt of the sweep.
//
// A factor whose dt the library rejects (the constructor or set_time_step
// throws: fewer than min_steps_per_contact / 4 steps per contact) is a row with
// status "rejected"; a run that fails its guard checks (numerical_error) is a
// row with status "unstable". The bed and the discharge add a "twin" run at
// dt = 1e-4 (1 + 1e-6), the chaotic floor of their differences. Output:
// <out>/work_precision.csv (one row per case, quantity and dt),
// <out>/slopes.csv (log-log order of each error) and <out>/run.json.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/error.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

#include "common.hpp"

namespace {
namespace gf = grainflow;
using clk = std::chrono::steady_clock;
constexpr double base_dt = 1e-4;  // the study's step: dt = factor x base_dt

// ---- command line (bench::Args, common.hpp) -------------------------------------

using bench::Args;

struct Options {
    std::vector<double> factors;
    std::set<std::string> cases;
    double ref_dt = 1e-6, ref_check_dt = 5e-7;
    double min_steps = 20;
    double impact_speed = 1;
    int phases = 8;
    int twins = 3;      ///< runs at dt = 1e-4 (1 + j 1e-6) for the bed and the discharge
    int ref_twins = 0;  ///< the same at the smallest dt (the reference)
    bool twin_all = false;  ///< --twin_all: --twins twins at every dt of the sweep
    gf::contact::HertzHistory collision_law{};  ///< the study's parameters, or --gamma_n / --gamma_t
    std::size_t bed_n = 1500;
    double bed_half_width = 20, settle = 1e-6;
    std::size_t discharge_n = 2500;
    double half_width = 20, W = 12, duration = 15;
    std::uint64_t seed = 1;
    std::string out, cache;
    bool quick = false;
};

// ---- results --------------------------------------------------------------------

struct Row {
    std::string scene, quantity;
    double factor = 0, dt = 0;
    std::string status = "ok";  ///< ok, reference, ref_check, rejected, unstable
    double value = NAN, reference = NAN, rel_error = NAN;
    double stat_error = NAN, ref_stat_error = NAN;  ///< Q: block errors
    double worst_rel_error = NAN;  ///< collisions: the largest error of one contact phase
    double wall = NAN, sim_time = NAN, steps_per_contact = NAN;
    std::string note;
};

std::string csv_field(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
}

void write_csv(const std::string& path, const std::vector<Row>& rows) {
    std::ofstream os(path);
    gf::require(static_cast<bool>(os), "cannot open '", path, "' for writing");
    os << "case,quantity,factor,dt,status,value,reference,rel_error,stat_error,ref_stat_error,wall_s,sim_time,"
          "wall_per_time_unit,steps_per_contact,worst_phase_rel_error,note\n";
    os.precision(10);
    auto num = [&](double x) {
        if (std::isnan(x)) return std::string();
        std::ostringstream s;
        s.precision(10);
        s << x;
        return s.str();
    };
    for (const Row& r : rows)
        os << r.scene << ',' << r.quantity << ',' << num(r.factor) << ',' << num(r.dt) << ',' << r.status << ','
           << num(r.value) << ',' << num(r.reference) << ',' << num(r.rel_error) << ',' << num(r.stat_error) << ','
           << num(r.ref_stat_error) << ',' << num(r.wall) << ',' << num(r.sim_time) << ','
           << num(r.sim_time > 0 ? r.wall / r.sim_time : NAN) << ',' << num(r.steps_per_contact) << ','
           << num(r.worst_rel_error) << ',' << csv_field(r.note) << '\n';
    gf::require(static_cast<bool>(os), "writing '", path, "' failed");
}

/// Least-squares slope of log(rel_error) against log(dt) over the rows of one
/// (case, quantity) that ran (status ok) and have an error > 0.
struct Slope {
    std::string scene, quantity;
    double slope = NAN, standard_error = NAN;
    std::size_t points = 0;
    double dt_min = NAN, dt_max = NAN;
};

Slope fit_slope(const std::vector<Row>& rows, const std::string& scene, const std::string& quantity) {
    Slope s{scene, quantity};
    std::vector<double> x, y;
    for (const Row& r : rows)
        if (r.scene == scene && r.quantity == quantity && r.status == "ok" && r.rel_error > 0) {
            x.push_back(std::log(r.dt));
            y.push_back(std::log(r.rel_error));
            s.dt_min = std::isnan(s.dt_min) ? r.dt : std::min(s.dt_min, r.dt);
            s.dt_max = std::isnan(s.dt_max) ? r.dt : std::max(s.dt_max, r.dt);
        }
    s.points = x.size();
    if (x.size() < 2) return s;
    const double n = static_cast<double>(x.size());
    double mx = 0, my = 0;
    for (std::size_t k = 0; k < x.size(); ++k) mx += x[k] / n, my += y[k] / n;
    double sxx = 0, sxy = 0;
    for (std::size_t k = 0; k < x.size(); ++k) sxx += (x[k] - mx) * (x[k] - mx), sxy += (x[k] - mx) * (y[k] - my);
    s.slope = sxy / sxx;
    double ss = 0;
    for (std::size_t k = 0; k < x.size(); ++k) {
        const double r = y[k] - (my + s.slope * (x[k] - mx));
        ss += r * r;
    }
    s.standard_error = x.size() > 2 ? std::sqrt(ss / (n - 2) / sxx) : NAN;
    return s;
}

// warnings of the time-step check (fewer than min_steps_per_contact steps) are
// counted per run and noted in the row, not printed for each construction
int& warnings() {
    static int n = 0;
    return n;
}
void count_warning(const std::string&) { ++warnings(); }

using bench::seconds_since;

gf::SimulationDef free_space(const Options& o, double dt) {
    gf::SimulationDef def;
    def.dt = dt;
    def.gravity = 0;
    def.impact_speed = o.impact_speed;  // no fall: the time-step check needs the collision's speed
    def.min_steps_per_contact = o.min_steps;
    return def;
}

/// The outcome of one run at one dt: the quantities by name, or why it did not run.
struct Run {
    std::string status = "ok";
    std::string note;
    std::map<std::string, double> q;
    std::map<std::string, double> err;  ///< statistical errors (Q)
    std::map<std::string, std::vector<double>> phases;  ///< collisions: the value at each contact phase
    double wall = NAN, sim_time = NAN, tc = NAN;
};

/// Runs `body` with the rejection of a dt (grainflow::error from the time-step
/// check: the constructor or set_time_step) and a failed guard check
/// (numerical_error) turned into a status.
Run guarded(const std::function<Run()>& body) {
    warnings() = 0;
    Run r;
    try {
        r = body();
    } catch (const gf::numerical_error& e) {
        r = Run{};
        r.status = "unstable";
        r.note = e.what();
    } catch (const gf::error& e) {
        r = Run{};
        const std::string msg = e.what();
        r.status = msg.find("time step dt") != std::string::npos ? "rejected" : "failed";
        r.note = msg;
    }
    if (warnings() > 0 && r.status == "ok")
        r.note += (r.note.empty() ? "" : "; ") + std::string("time-step check warned (fewer than min_steps_per_contact steps per contact)");
    return r;
}

// ---- case 1: collisions in free space --------------------------------------------

/// One collision at `phases` contact phases (the first touch `shift` = j /
/// phases of a step after a multiple of dt, j = 0 .. phases - 1): the value of
/// each quantity is the mean over the phases, each phase's kept (the worst-phase
/// error). The outcome of a collision depends on where in a step the contact
/// starts and ends, so one phase alone scatters around the smooth error.
Run over_phases(int phases, const std::function<Run(double)>& one) {
    Run all;
    all.wall = 0;
    all.sim_time = 0;
    for (int j = 0; j < phases; ++j) {
        const Run r = one(static_cast<double>(j) / phases);
        if (j == 0) all.tc = r.tc;
        for (const auto& [k, v] : r.q) all.phases[k].push_back(v);
        all.wall += r.wall;
        all.sim_time += r.sim_time;
    }
    for (const auto& [k, vs] : all.phases) {
        double m = 0;
        for (double v : vs) m += v / static_cast<double>(vs.size());
        all.q[k] = m;
    }
    return all;
}

/// Two discs (diameter sqrt 2) meeting at relative speed v along x, the line of
/// centres at first touch at `angle` to x (0: head-on). Runs until the contact
/// has ended and 0.02 time units have passed without one.
Run disc_collision(const Options& o, double dt, double angle, double shift) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    // touch at t = 0.02 + shift dt: the contact starts at a phase `shift` of a step
    const double R = std::numbers::sqrt2 / 2, v = o.impact_speed, gap = (0.02 + shift * dt) * v;
    std::vector<gf::BodyInit> b(2);
    b[0].x = -(R * std::cos(angle) + gap / 2);
    b[0].y = -R * std::sin(angle);
    b[0].vx = v / 2;
    b[1].x = -b[0].x;
    b[1].y = -b[0].y;
    b[1].vx = -v / 2;
    Sim sim(free_space(o, dt), {}, o.collision_law, gf::boundary::Box({-10, 10, -10, 10}), b);
    Run r;
    r.tc = sim.contact_time_estimate();
    const auto t0 = clk::now();
    std::int64_t first = -1, last = -1;
    double vn_before = 0;
    const auto after_steps = static_cast<std::int64_t>(std::llround(0.02 / dt));
    // (by id at each use: a rebuild's spatial sort may reorder the bodies)
    std::size_t i0 = sim.index_of(0), i1 = sim.index_of(1);
    for (std::int64_t s = 1;; ++s) {
        // relative velocity and normal before the step (for the first touching step)
        const gf::Bodies& B = sim.bodies();
        i0 = sim.index_of(0);
        i1 = sim.index_of(1);
        const double dx = B.x[i1] - B.x[i0], dy = B.y[i1] - B.y[i0], L = std::hypot(dx, dy);
        const double vrx = B.vx[i1] - B.vx[i0], vry = B.vy[i1] - B.vy[i0];
        sim.step();
        const bool touching = sim.contact_counts().first > 0;
        if (touching) {
            if (first < 0) {
                first = s;
                vn_before = (vrx * dx + vry * dy) / L;  // along the line of centres before the first touching step
            }
            last = s;
        }
        if (first >= 0 && s - last >= after_steps) break;
        gf::require(sim.time() < 1.0, "disc collision did not end within 1 time unit");
    }
    r.wall = seconds_since(t0);
    r.sim_time = sim.time();
    const gf::Bodies& B = sim.bodies();
    i0 = sim.index_of(0);
    i1 = sim.index_of(1);
    const double dx = B.x[i1] - B.x[i0], dy = B.y[i1] - B.y[i0], L = std::hypot(dx, dy);
    const double nx = dx / L, ny = dy / L;
    const double vn_after = (B.vx[i1] - B.vx[i0]) * nx + (B.vy[i1] - B.vy[i0]) * ny;
    r.q["restitution"] = -vn_after / vn_before;
    // touching at the steps first..last: the duration to +-dt
    r.q["contact_time"] = static_cast<double>(last - first + 1) * dt;
    if (angle != 0) r.q["spin"] = B.omega[i0];
    return r;
}

/// A dumbbell (two circles of diameter 1) with its axis at 30 degrees to the
/// base, moving toward the base at (0.5, -v) without spin; gravity 0. Runs until
/// no circle has touched the base for 0.1 time units after the first touch:
/// the outcome of the first impact (at v = 1 the spin it gives brings the
/// other circle down to the base about 0.9 time units later by an estimate
/// from the rebound velocity and spin; not simulated).
Run dumbbell_wall(const Options& o, double dt, double shift) {
    using Sim = gf::Simulation<gf::shape::Dumbbell, gf::contact::HertzHistory, gf::boundary::Box>;
    const double theta = std::numbers::pi / 6, v = o.impact_speed, gap = (0.02 + shift * dt) * v;
    std::vector<gf::BodyInit> b(1);
    b[0].kind = gf::BodyKind::dumbbell;
    b[0].theta = theta;
    b[0].x = 0;
    b[0].y = gap + 0.5 + 0.5 * std::sin(theta);  // lower circle's bottom `gap` above the base
    b[0].vx = 0.5 * v;
    b[0].vy = -v;
    Sim sim(free_space(o, dt), {}, o.collision_law, gf::boundary::Box({-10, 10, 0, 10}), b);
    Run r;
    r.tc = sim.contact_time_estimate();
    const auto t0 = clk::now();
    std::int64_t first = -1, last = -1;
    const auto after_steps = static_cast<std::int64_t>(std::llround(0.1 / dt));
    for (std::int64_t s = 1;; ++s) {
        sim.step();
        if (sim.contact_counts().second > 0) {
            if (first < 0) first = s;
            last = s;
        }
        if (first >= 0 && s - last >= after_steps) break;
        gf::require(sim.time() < 2.0, "dumbbell-wall collision did not end within 2 time units");
    }
    r.wall = seconds_since(t0);
    r.sim_time = sim.time();
    const gf::Bodies& B = sim.bodies();
    r.q["restitution"] = B.vy[0] / v;  // vy before: -v
    r.q["spin"] = B.omega[0];
    r.q["contact_time"] = static_cast<double>(last - first + 1) * dt;  // first touch to last touch, +-dt
    return r;
}

// ---- case 2: settled bed ----------------------------------------------------------

Run settled_bed(const Options& o, double dt, const std::vector<gf::BodyInit>& bodies, const gf::boundary::Rect& box) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    gf::SimulationDef def;
    def.dt = dt;
    def.min_steps_per_contact = o.min_steps;  // impact speed: the library's default, free fall from the box top
    Sim sim(def, {}, {}, gf::boundary::Box(box), bodies);
    sim.keep_contact_records(true);  // contacts() after steps without an observer
    Run r;
    r.tc = sim.contact_time_estimate();
    const auto t0 = clk::now();
    // checks every 0.5 time units at every dt (the same physical instants)
    const auto every = static_cast<std::int64_t>(std::llround(0.5 / dt));
    sim.run_until_settled(o.settle, 200.0, every, 2.0);
    r.wall = seconds_since(t0);
    r.sim_time = sim.time();
    const auto contacts = sim.contacts();
    double base = 0;
    for (std::size_t k = contacts.pair_count(); k < contacts.size(); ++k) {
        const gf::ContactRecord c = contacts[k];
        if (c.touching && c.key.wall && c.key.b == 0) base += c.fy;  // Box: wall id 0 is the base
    }
    const double width = box.x_max - box.x_min;
    double weight = 0;
    for (double m : sim.bodies().mass) weight += m * def.gravity;
    const auto stats = gf::fill::bed_stats(sim);
    r.q["base_pressure"] = base / width;
    r.q["weight_fraction_on_base"] = base / weight;  // the rest is carried by the side walls (Janssen)
    r.q["bed_height"] = stats.height;
    r.q["bulk_height_99"] = stats.bulk_height;
    r.q["area_fraction"] = stats.area_fraction;
    r.q["settle_time"] = sim.time();
    return r;
}

// ---- case 3: reduced lateral discharge ---------------------------------------------

using LatSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice,
                              gf::observe::FlowRate>;

struct LateralScene {
    gf::boundary::LateralOrifice::Def silo;
    gf::fill::FillDef fill;
    std::vector<gf::BodyInit> bodies;
    std::string bed;  ///< the settled bed's checkpoint
};

LateralScene lateral_scene(const Options& o) {
    LateralScene s;
    const gf::shape::Disc shape{};
    const double h = gf::fill::region_height(shape, 2 * o.half_width, o.discharge_n, 0.0, gf::fill::default_area_fraction);
    s.fill.region = {-o.half_width, o.half_width, 0, h};
    s.fill.count = o.discharge_n;
    s.fill.seed = o.seed;
    s.fill.method = gf::fill::Method::random;
    s.silo.half_width = o.half_width;
    s.silo.width = o.W;
    s.silo.wall_height = std::ceil(h + 10);
    s.bodies = gf::fill::place(shape, s.fill);
    s.bed = (std::filesystem::path(o.cache) /
             gf::detail::cat("lateral_disc_N", o.discharge_n, "_hw", o.half_width, "_wall", s.silo.wall_height,
                             "_W", o.W, "_seed", o.seed, "_settle1e-4.ckpt"))
                .string();
    return s;
}

gf::SimulationDef lateral_def(const Options& o) {
    gf::SimulationDef def;
    def.dt = base_dt;  // the bed's step (a checkpoint is loaded into a simulation of its own dt)
    def.seed = o.seed;
    def.min_steps_per_contact = o.min_steps;  // impact speed: the library's default, free fall from the wall top
    return def;
}

/// Fills and settles the bed once (fall at dt = 2e-4 to KE/body 1e-3, then
/// relaxed at 1e-4 to 1e-4 M g d, as examples/discharge.hpp), saved as a
/// checkpoint; later runs load it.
void prepare_lateral_bed(const Options& o, const LateralScene& s) {
    if (std::filesystem::exists(s.bed)) {
        std::printf("discharge: using the settled bed %s\n", s.bed.c_str());
        return;
    }
    std::printf("discharge: filling %zu discs (random placement) and settling ...\n", o.discharge_n);
    std::fflush(stdout);
    LatSim sim(lateral_def(o), {}, {}, gf::boundary::LateralOrifice(s.silo), s.bodies, gf::observe::FlowRate{});
    const auto t0 = clk::now();
    sim.set_time_step(2e-4);
    sim.run_until_settled(1e-3, 400.0, 2500);
    sim.set_time_step(base_dt);
    sim.run_until_settled(1e-4, 400.0, 5000, 0.0);
    std::filesystem::create_directories(o.cache);
    sim.save(s.bed);
    const auto st = gf::fill::bed_stats(sim);
    std::printf("  settled at t = %.1f in %.0f s wall: bed height %.1f, bulk area fraction %.3f; saved %s\n",
                sim.time(), seconds_since(t0), st.height, st.area_fraction, s.bed.c_str());
}

Run lateral_discharge(const Options& o, const LateralScene& s, double dt) {
    LatSim sim(lateral_def(o), {}, {}, gf::boundary::LateralOrifice(s.silo), s.bodies, gf::observe::FlowRate{});
    sim.load(s.bed);
    sim.set_time_step(dt);  // throws (rejected) if dt resolves a contact with too few steps
    Run r;
    r.tc = sim.contact_time_estimate();
    sim.open_orifices();
    const auto t0 = clk::now();
    sim.run(static_cast<std::int64_t>(std::llround(o.duration / dt)));
    r.wall = seconds_since(t0);
    r.sim_time = sim.time();
    const auto q = gf::observe::find_observer<gf::observe::FlowRate>(sim).total(sim.time());
    r.q["Q"] = q.rate;
    r.err["Q"] = q.block_error;
    r.q["discharged"] = static_cast<double>(sim.discharges().size());
    r.note = gf::detail::cat("fit t = ", q.t_begin, " .. ", q.t_end, ", ", q.events, " bodies; halves ",
                             q.first_half_rate, " +- ", q.first_half_error, " / ", q.second_half_rate, " +- ",
                             q.second_half_error, q.drift ? " DRIFT" : "");
    return r;
}

// ---- the sweep ---------------------------------------------------------------------

/// Rows of one scene: `runs` in the order of `dts`; the reference run `ref`
/// gives every row's reference value (the rows of the reference itself too).
void add_rows(std::vector<Row>& rows, const std::string& scene, const std::vector<double>& dts,
              const std::vector<Run>& runs, const Run& ref, const std::vector<std::string>& statuses) {
    for (std::size_t k = 0; k < runs.size(); ++k) {
        const Run& r = runs[k];
        std::vector<std::string> names;
        for (const auto& [name, v] : ref.q) names.push_back(name);
        for (const std::string& name : names) {
            Row row;
            row.scene = scene;
            row.quantity = name;
            row.dt = dts[k];
            row.factor = dts[k] / base_dt;
            row.status = r.status == "ok" ? statuses[k] : r.status;
            row.note = r.note;
            row.wall = r.wall;
            row.sim_time = r.sim_time;
            row.steps_per_contact = r.tc / dts[k];
            row.reference = ref.q.at(name);
            if (auto e = ref.err.find(name); e != ref.err.end()) row.ref_stat_error = e->second;
            if (r.status == "ok") {
                row.value = r.q.at(name);
                row.rel_error = std::fabs(row.value - row.reference) / std::fabs(row.reference);
                if (auto e = r.err.find(name); e != r.err.end()) row.stat_error = e->second;
                if (auto p = r.phases.find(name); p != r.phases.end()) {
                    row.worst_rel_error = 0;
                    for (double v : p->second)
                        row.worst_rel_error =
                            std::max(row.worst_rel_error, std::fabs(v - row.reference) / std::fabs(row.reference));
                }
            }
            rows.push_back(row);
        }
    }
}

/// The twins of the dt = 1e-4 run: dt = 1e-4 (1 + j 1e-6), j = 1 .. --twins,
/// whose systematic effect is a millionth of the step's; what differs between
/// them is the growth of a perturbation in a many-body system (chaos), not a
/// time-step error: the floor below which the sweep's differences mean
/// nothing. A twin's rows have the dt = 1e-4 run as reference; a
/// "twin_spread" row per quantity gives the sample standard deviation of the
/// dt = 1e-4 run and its twins (value), their mean (reference) and the ratio
/// (rel_error).
/// (--ref_twins: the same at the reference, the smallest dt.)
double twin_dt(double dt, int j) { return dt * (1 + 1e-6 * j); }
void add_twin_rows(std::vector<Row>& rows, const std::string& scene, const std::vector<Run>& twins, const Run& base,
                   double dt) {
    if (base.status != "ok") return;
    for (std::size_t j = 0; j < twins.size(); ++j)
        add_rows(rows, scene, {twin_dt(dt, static_cast<int>(j) + 1)}, {twins[j]}, base, {"twin"});
    for (const auto& [name, v0] : base.q) {
        std::vector<double> v = {v0};
        for (const Run& t : twins)
            if (t.status == "ok") v.push_back(t.q.at(name));
        if (v.size() < 2) continue;
        double m = 0, var = 0;
        for (double x : v) m += x / static_cast<double>(v.size());
        for (double x : v) var += (x - m) * (x - m) / static_cast<double>(v.size() - 1);
        Row row;
        row.scene = scene;
        row.quantity = name;
        row.factor = dt / base_dt;
        row.dt = dt;
        row.status = "twin_spread";
        row.value = std::sqrt(var);
        row.reference = m;
        row.rel_error = std::sqrt(var) / std::fabs(m);
        row.note = gf::detail::cat("standard deviation of ", v.size(), " runs: dt = ", dt, " and its twins");
        rows.push_back(row);
    }
}

void print_rows(const std::vector<Row>& rows, std::size_t from) {
    std::printf("%-22s %-24s %8s %10s %-9s %14s %14s %10s %9s %8s\n", "case", "quantity", "factor", "dt", "status",
                "value", "reference", "rel_err", "wall_s", "tc/dt");
    for (std::size_t k = from; k < rows.size(); ++k) {
        const Row& r = rows[k];
        std::printf("%-22s %-24s %8.4g %10.3g %-9s %14.8g %14.8g %10.3g %9.3g %8.1f\n", r.scene.c_str(),
                    r.quantity.c_str(), r.factor, r.dt, r.status.c_str(), r.value, r.reference, r.rel_error, r.wall,
                    r.steps_per_contact);
    }
    std::fflush(stdout);
}

std::string cpu_model() {
    std::ifstream is("/proc/cpuinfo");
    std::string line;
    while (std::getline(is, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown CPU";
}

}  // namespace

int main(int argc, char** argv) try {
    const char* usage =
        "work_precision: error against run time for a sweep of time steps dt = factor x 1e-4\n"
        "(collisions in free space, a settled bed, a reduced lateral discharge); CSV in --out.\n"
        "--quick: smaller scenes and a shorter discharge (checks the program, not a measurement).";
    Args a(argc, argv,
           {{"factors", "0.25,0.5,1,2,4,8,16"},
            {"cases", "collisions,bed,discharge"},
            {"ref_dt", "1e-7"},
            {"ref_check_dt", "2e-7"},
            {"min_steps", "20"},
            {"impact_speed", "1"},
            {"phases", "8"},
            {"twins", "3"},
            {"ref_twins", "0"},
            {"gamma_n", "1000"},
            {"gamma_t", "1000"},
            {"bed_n", "1500"},
            {"bed_half_width", "20"},
            {"settle", "1e-6"},
            {"discharge_n", "2500"},
            {"half_width", "20"},
            {"W", "12"},
            {"time", "15"},
            {"seed", "1"},
            {"out", "runs/work_precision"},
            {"cache", "(the --out directory)"}},
           {"quick", "twin_all"}, usage);
    Options o;
    o.quick = a.flag("quick");
    o.twin_all = a.flag("twin_all");
    if (o.quick) {
        a.set_default("factors", "0.5,1,2,4,8,16");
        a.set_default("ref_dt", "1e-6");
        a.set_default("ref_check_dt", "2e-6");
        a.set_default("bed_n", "400");
        a.set_default("bed_half_width", "10");
        a.set_default("settle", "1e-5");
        a.set_default("discharge_n", "800");
        a.set_default("half_width", "12");
        a.set_default("time", "6");
        a.set_default("twins", "1");
    }
    o.factors = a.list("factors");
    std::sort(o.factors.begin(), o.factors.end());
    o.factors.erase(std::unique(o.factors.begin(), o.factors.end()), o.factors.end());
    {
        std::stringstream ss(a.str("cases"));
        std::string c;
        while (std::getline(ss, c, ',')) {
            gf::require(c == "collisions" || c == "bed" || c == "discharge" || c == "all", "option --cases: unknown case '",
                        c, "' (known: collisions, bed, discharge, all)");
            if (c == "all")
                o.cases.insert({"collisions", "bed", "discharge"});
            else
                o.cases.insert(c);
        }
    }
    o.ref_dt = a.positive("ref_dt");
    o.ref_check_dt = a.positive("ref_check_dt");
    gf::require(o.ref_dt < o.factors.front() * base_dt, "option --ref_dt (", o.ref_dt,
                ") must be below the smallest dt of the sweep (", o.factors.front() * base_dt, ")");
    o.min_steps = a.positive("min_steps");
    o.phases = static_cast<int>(a.count("phases", 1000));
    o.twins = static_cast<int>(a.whole("twins", 100));
    o.ref_twins = static_cast<int>(a.whole("ref_twins", 100));
    // the collisions' damping (the diagnostic of the order of the errors:
    // without damping no force depends on the half-step velocity but the
    // tangential spring's increment)
    o.collision_law.params.gamma_n = a.num("gamma_n");
    o.collision_law.params.gamma_t = a.num("gamma_t");
    gf::require(o.collision_law.params.gamma_n >= 0, "option --gamma_n must be >= 0, got ", a.str("gamma_n"));
    gf::require(o.collision_law.params.gamma_t >= 0, "option --gamma_t must be >= 0, got ", a.str("gamma_t"));
    o.impact_speed = a.positive("impact_speed");
    gf::require(o.impact_speed <= 20, "option --impact_speed must be at most 20 sqrt(g d), got ", a.str("impact_speed"));
    o.bed_n = a.count("bed_n", 1e6);
    o.bed_half_width = a.positive("bed_half_width");
    o.settle = a.positive("settle");
    o.discharge_n = a.count("discharge_n", 1e6);
    o.half_width = a.positive("half_width");
    o.W = a.positive("W");
    gf::require(o.W < 2 * o.half_width, "option --W (", o.W, ") must be below the silo width 2 x --half_width (",
                2 * o.half_width, ")");
    o.duration = a.num("time");
    gf::require(o.duration >= 5 && o.duration <= 1000, "option --time must be in [5, 1000] time units, got ",
                a.str("time"));
    o.seed = a.count("seed", 1e15);
    o.out = a.str("out");
    o.cache = a.given("cache") ? a.str("cache") : o.out;
    std::filesystem::create_directories(o.out);
    gf::set_warning_handler(&count_warning);

    std::vector<double> dts;
    for (double f : o.factors) dts.push_back(f * base_dt);
    std::printf("grainflow work_precision: %s, %s%s\n", cpu_model().c_str(), __VERSION__, o.quick ? ", QUICK" : "");
#ifndef NDEBUG
    std::printf("WARNING: assertions on (not a Release build): the times are not representative\n");
#endif
    std::printf("dt = factor x 1e-4, factors %s; min_steps_per_contact %g (rejected below a quarter of it)\n",
                a.str("factors").c_str(), o.min_steps);
    std::fflush(stdout);
    std::vector<Row> rows;
    const auto t_all = clk::now();

    if (o.cases.count("collisions")) {
        struct Coll {
            std::string name;
            std::function<Run(double, double)> run;  // (dt, phase)
        };
        const std::vector<Coll> colls = {
            {"disc_headon", [&](double dt, double sh) { return disc_collision(o, dt, 0.0, sh); }},
            {"disc_oblique30", [&](double dt, double sh) { return disc_collision(o, dt, std::numbers::pi / 6, sh); }},
            {"dumbbell_wall", [&](double dt, double sh) { return dumbbell_wall(o, dt, sh); }},
        };
        std::printf("collisions: impact speed %g, gravity 0, %d contact phases per dt (the reference: one); "
                    "gamma_n %g, gamma_t %g\n",
                    o.impact_speed, o.phases, o.collision_law.params.gamma_n, o.collision_law.params.gamma_t);
        for (const Coll& c : colls) {
            const std::size_t from = rows.size();
            auto at = [&](double dt, int phases) {
                return guarded([&] { return over_phases(phases, [&](double sh) { return c.run(dt, sh); }); });
            };
            const Run ref = at(o.ref_dt, 1);
            gf::require(ref.status == "ok", c.name, ": the reference run at dt = ", o.ref_dt, " failed: ", ref.note);
            std::vector<double> d = {o.ref_dt, o.ref_check_dt};
            std::vector<Run> runs = {ref, at(o.ref_check_dt, 1)};
            std::vector<std::string> st = {"reference", "ref_check"};
            for (double dt : dts) {
                d.push_back(dt);
                runs.push_back(at(dt, o.phases));
                st.push_back("ok");
            }
            add_rows(rows, c.name, d, runs, ref, st);
            print_rows(rows, from);
        }
    }

    if (o.cases.count("bed")) {
        const gf::shape::Disc shape{};
        gf::fill::FillDef fill;
        fill.method = gf::fill::Method::lattice;
        fill.count = o.bed_n;
        fill.seed = o.seed;
        const double h = gf::fill::lattice_height(shape, 2 * o.bed_half_width, o.bed_n, 0.0);
        fill.region = {-o.bed_half_width, o.bed_half_width, 0, h};
        const auto bodies = gf::fill::place(shape, fill);
        const gf::boundary::Rect box{-o.bed_half_width, o.bed_half_width, 0, std::ceil(h + 10)};
        std::printf("bed: %zu discs, lattice fill %.1f high in a box %.0f wide, %.0f high; settled to KE/body < %g M g "
                    "d (checked every 0.5 time units after t = 2)\n",
                    o.bed_n, h, box.x_max - box.x_min, box.y_max, o.settle);
        std::fflush(stdout);
        const std::size_t from = rows.size();
        std::vector<Run> runs;
        for (double dt : dts) {
            runs.push_back(guarded([&] { return settled_bed(o, dt, bodies, box); }));
            std::printf("  dt = %g: %s, %.1f s wall\n", dt, runs.back().status.c_str(), runs.back().wall);
            std::fflush(stdout);
        }
        std::size_t iref = 0;
        while (iref < runs.size() && runs[iref].status != "ok") ++iref;
        gf::require(iref < runs.size(), "bed: no dt of the sweep ran");
        std::vector<std::string> st(runs.size(), "ok");
        st[iref] = "reference";
        add_rows(rows, "bed", dts, runs, runs[iref], st);
        for (std::size_t k = 0; k < dts.size(); ++k)
            if ((dts[k] == base_dt || k == iref || o.twin_all) && runs[k].status == "ok") {
                std::vector<Run> twins;
                for (int j = 1; j <= (k == iref ? o.ref_twins : o.twins); ++j) {
                    twins.push_back(guarded([&] { return settled_bed(o, twin_dt(dts[k], j), bodies, box); }));
                    std::printf("  twin dt = %.7g: %s, %.1f s wall\n", twin_dt(dts[k], j),
                                twins.back().status.c_str(), twins.back().wall);
                    std::fflush(stdout);
                }
                add_twin_rows(rows, "bed", twins, runs[k], dts[k]);
            }
        print_rows(rows, from);
    }

    if (o.cases.count("discharge")) {
        const LateralScene s = lateral_scene(o);
        std::printf("discharge: %zu discs, half width %g, W = %g (lower edge 3.5), wall height %g; %g time units "
                    "at each dt\n",
                    o.discharge_n, o.half_width, o.W, s.silo.wall_height, o.duration);
        prepare_lateral_bed(o, s);
        const std::size_t from = rows.size();
        std::vector<Run> runs;
        for (double dt : dts) {
            runs.push_back(guarded([&] { return lateral_discharge(o, s, dt); }));
            const Run& r = runs.back();
            std::printf("  dt = %g: %s, Q = %.3f +- %.3f, %.1f s wall\n", dt, r.status.c_str(),
                        r.q.count("Q") ? r.q.at("Q") : NAN, r.err.count("Q") ? r.err.at("Q") : NAN, r.wall);
            std::fflush(stdout);
        }
        std::size_t iref = 0;
        while (iref < runs.size() && runs[iref].status != "ok") ++iref;
        gf::require(iref < runs.size(), "discharge: no dt of the sweep ran");
        std::vector<std::string> st(runs.size(), "ok");
        st[iref] = "reference";
        add_rows(rows, "discharge", dts, runs, runs[iref], st);
        for (std::size_t k = 0; k < dts.size(); ++k)
            if ((dts[k] == base_dt || k == iref || o.twin_all) && runs[k].status == "ok") {
                std::vector<Run> twins;
                for (int j = 1; j <= (k == iref ? o.ref_twins : o.twins); ++j) {
                    twins.push_back(guarded([&] { return lateral_discharge(o, s, twin_dt(dts[k], j)); }));
                    const Run& r = twins.back();
                    std::printf("  twin dt = %.7g: %s, Q = %.3f +- %.3f, %.1f s wall\n", twin_dt(dts[k], j),
                                r.status.c_str(),
                                r.q.count("Q") ? r.q.at("Q") : NAN, r.err.count("Q") ? r.err.at("Q") : NAN, r.wall);
                    std::fflush(stdout);
                }
                add_twin_rows(rows, "discharge", twins, runs[k], dts[k]);
            }
        print_rows(rows, from);
        for (const Row& r : rows)
            if (r.scene == "discharge" && r.quantity == "Q" && (r.status == "ok" || r.status == "twin")) {
                const double sigma = std::hypot(r.stat_error, r.ref_stat_error);
                std::printf("  Q at dt = %.7g%s: |Q - Q_ref| = %.3f, %.2f combined block errors (%.3f)\n", r.dt,
                            r.status == "twin" ? " (twin, against its untwinned run)" : "",
                            std::fabs(r.value - r.reference), std::fabs(r.value - r.reference) / sigma, sigma);
            }
    }

    for (const Row& r : rows)
        if (r.status == "twin_spread")
            std::printf("  %-10s %-24s at dt = %-8g mean %.6g, standard deviation %.3g (%.3g relative), %s\n",
                        r.scene.c_str(), r.quantity.c_str(), r.dt, r.reference, r.value, r.rel_error, r.note.c_str());
    const std::string csv = (std::filesystem::path(o.out) / "work_precision.csv").string();
    write_csv(csv, rows);
    // log-log order of each error
    std::vector<Slope> slopes;
    std::set<std::pair<std::string, std::string>> seen;
    for (const Row& r : rows)
        if (seen.insert({r.scene, r.quantity}).second) slopes.push_back(fit_slope(rows, r.scene, r.quantity));
    const std::string sl = (std::filesystem::path(o.out) / "slopes.csv").string();
    {
        std::ofstream os(sl);
        gf::require(static_cast<bool>(os), "cannot open '", sl, "' for writing");
        os << "case,quantity,slope,standard_error,points,dt_min,dt_max\n";
        os.precision(6);
        std::printf("\nlog-log slope of the relative error against dt (rows with status ok):\n");
        for (const Slope& s : slopes) {
            os << s.scene << ',' << s.quantity << ',' << s.slope << ',' << s.standard_error << ',' << s.points << ','
               << s.dt_min << ',' << s.dt_max << '\n';
            std::printf("  %-16s %-24s slope %6.2f +- %5.2f (%zu points, dt %.3g .. %.3g)\n", s.scene.c_str(),
                        s.quantity.c_str(), s.slope, s.standard_error, s.points, s.dt_min, s.dt_max);
        }
        gf::require(static_cast<bool>(os), "writing '", sl, "' failed");
    }
    // the settings of the run beside the tables
    const std::string js = (std::filesystem::path(o.out) / "run.json").string();
    {
        nlohmann::json j;
        j["program"] = "work_precision";
        j["cpu"] = cpu_model();
        j["compiler"] = __VERSION__;
        j["quick"] = o.quick;
        j["factors"] = o.factors;
        j["cases"] = std::vector<std::string>(o.cases.begin(), o.cases.end());
        j["collisions"] = {{"ref_dt", o.ref_dt},
                           {"ref_check_dt", o.ref_check_dt},
                           {"impact_speed", o.impact_speed},
                           {"phases", o.phases},
                           {"gamma_n", o.collision_law.params.gamma_n},
                           {"gamma_t", o.collision_law.params.gamma_t}};
        j["bed"] = {{"N", o.bed_n}, {"half_width", o.bed_half_width}, {"settle", o.settle}};
        j["discharge"] = {{"N", o.discharge_n}, {"half_width", o.half_width}, {"W", o.W}, {"time", o.duration},
                          {"seed", o.seed}};
        j["min_steps_per_contact"] = o.min_steps;
        j["twins"] = o.twins;
        j["ref_twins"] = o.ref_twins;
        j["twin_all"] = o.twin_all;
        j["wall_seconds"] = seconds_since(t_all);
        std::ofstream os(js);
        os << j.dump(1) << '\n';
        gf::require(static_cast<bool>(os), "writing '", js, "' failed");
    }
    std::printf("\nwrote %s, %s and %s (%.0f s in all)\n", csv.c_str(), sl.c_str(), js.c_str(), seconds_since(t_all));
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "work_precision: %s\n", e.what());
    return 1;
}
