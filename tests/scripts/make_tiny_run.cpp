// The fixture of the figures script's test (tests/scripts/plot_run.cmake): a
// tiny run folder in the layout of `grainflow run` (docs/outputs.md), made
// with the library directly so that the script's test does not depend on the
// program. 200 discs and dumbbells (X_db 0.5) placed at random in a side-wall silo
// 20 d wide, fallen for 8 time units, then 6 time units of discharge through
// an orifice of W = 14 (from y = 0.5) in the right wall, with reinsertion on top. Writes
//   scene.json, summary.json (flow_rate.total.Q and "walls" as the program writes them), discharge.csv,
//   timeseries.csv, fields.csv and fields.vti (observe::CoarseGrain over the
//   discharge), dumps/dump.<step>.lammpstrj (at the opening, mid-way, the end).
//
//   make_tiny_run OUT_DIR
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/io/atomic_file.hpp>
#include <grainflow/io/dump.hpp>
#include <grainflow/io/fields.hpp>
#include <grainflow/observe/coarse_grain.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

namespace gf = grainflow;
namespace fs = std::filesystem;

int main(int argc, char** argv) try {
    gf::require(argc == 2, "usage: make_tiny_run OUT_DIR");
    const fs::path out = argv[1];
    using Silo = gf::boundary::LateralOrifice;
    using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, Silo, gf::observe::FlowRate,
                               gf::observe::CoarseGrain>;
    const gf::shape::Mixture shape{};
    const std::size_t n = 200;
    const double half_width = 10, xdb = 0.5;
    const double h = gf::fill::region_height(shape, 2 * half_width, n, xdb, gf::fill::default_area_fraction);
    const Silo silo({.half_width = half_width, .wall_height = h + 10, .width = 14, .bottom = 0.5});
    const gf::fill::FillDef fd{.region = {-half_width, half_width, 0, h}, .count = n, .dumbbell_fraction = xdb,
                               .seed = 11};
    gf::observe::CoarseGrainDef cd;
    cd.x0 = -half_width + 0.5;
    cd.x1 = half_width - 0.5;
    cd.y0 = 0.5;
    cd.y1 = std::floor(h) + 0.5;
    cd.sample_every = 100;
    Sim sim(gf::SimulationDef{}, shape, gf::contact::HertzHistory{}, silo, gf::fill::place(shape, fd),
            gf::observe::FlowRate{}, gf::observe::CoarseGrain(cd));
    sim.run(80000);  // the fall (from up to h ~ 30: 8 time units)
    sim.open_orifices();
    // fields of the discharge only
    gf::observe::find_observer<gf::observe::CoarseGrain>(sim) = gf::observe::CoarseGrain(cd);

    fs::create_directories(out / "dumps");
    auto dump = [&] {
        gf::io::write_lammps_dump((out / "dumps" / ("dump." + std::to_string(sim.step_count()) + ".lammpstrj")).string(),
                                  sim, sim.step_count());
    };
    dump();
    // the grainflow program's columns (apps/run.hpp); the running Q is empty
    // before the fit window opens, as the program writes it
    std::string ts = "t,discharged_bodies,discharged_mass,kinetic_energy_per_body,running_Q\n";
    auto num = [&ts](double v) { gf::io::detail::put_number(ts, v); };
    double mass = 0;
    std::size_t counted = 0;
    const int rows = 60;  // one every 0.1 time units
    for (int k = 1; k <= rows; ++k) {
        sim.run(1000);
        if (k == rows / 2) dump();
        for (; counted < sim.discharges().size(); ++counted) mass += sim.discharges()[counted].mass;
        num(sim.time());
        ts += ',' + std::to_string(counted) + ',';
        num(mass);
        ts += ',';
        num(sim.kinetic_energy());
        ts += ',';
        if (sim.time() >= 2.0) num(mass / sim.time());  // the mean rate since the opening, from t = 2
        ts += '\n';
    }
    dump();
    gf::require(sim.discharges().size() >= 10, "the tiny run discharged only ", sim.discharges().size(), " bodies");

    // discharge.csv: the columns of examples/discharge.hpp's write_events
    std::string ev = "time,body,kind,mass,orifice,x,y,vx,vy\n";
    for (const auto& e : sim.discharges()) {
        gf::io::detail::put_number(ev, e.time);
        ev += ',' + std::to_string(e.body) + ',' + gf::shape::kind_name(shape, static_cast<gf::BodyKind>(e.kind)) +
              ',';
        gf::io::detail::put_number(ev, e.mass);
        ev += ',' + std::to_string(e.orifice);
        for (double v : {e.x, e.y, e.vx, e.vy}) {
            ev += ',';
            gf::io::detail::put_number(ev, v);
        }
        ev += '\n';
    }
    gf::io::write_file_atomic((out / "discharge.csv").string(), ev);
    gf::io::write_file_atomic((out / "timeseries.csv").string(), ts);
    const gf::observe::FieldSet fields = gf::observe::find_observer<gf::observe::CoarseGrain>(sim).fields();
    gf::io::write_fields_csv((out / "fields.csv").string(), fields);
    gf::io::write_fields_vti((out / "fields.vti").string(), fields);

    const auto q = gf::observe::find_observer<gf::observe::FlowRate>(sim).total(sim.time());
    nlohmann::json walls = nlohmann::json::array();
    // as apps/run.hpp writes them: one [x0, y0, x1, y1] per segment of the open silo
    for (const auto& w : sim.boundary().segments()) walls.push_back({w.x0, w.y0, w.x1, w.y1});
    const auto box = sim.boundary().container();
    // the grainflow program's layout (apps/run.hpp): flow_rate.total.Q
    const nlohmann::json summary = {
        {"flow_rate",
         {{"total",
         {{"Q", q.rate},
          {"block_error", q.block_error},
          {"standard_error", q.standard_error},
          {"drift", q.drift},
          {"t_begin", q.t_begin},
          {"t_end", q.t_end},
          {"events", q.events}}}}},
        {"silo", {{"name", Silo::name}, {"container", {box.x_min, box.x_max, box.y_min, box.y_max}}}},
        {"walls", walls},
        {"N", n},
        {"X_db", xdb},
        {"discharged", sim.discharges().size()},
        {"steps", sim.step_count()}};
    gf::io::write_file_atomic((out / "summary.json").string(), summary.dump(1) + "\n");
    const nlohmann::json scene = {{"fixture", "make_tiny_run"}, {"N", n}, {"X_db", xdb}, {"W", 14},
                                  {"half_width", half_width}, {"discharge_time", 6}};
    gf::io::write_file_atomic((out / "scene.json").string(), scene.dump(1) + "\n");
    std::printf("make_tiny_run: %zu bodies discharged in t = %.1f, Q = %.3f +- %.3f; wrote %s\n",
                sim.discharges().size(), sim.time(), q.rate, q.block_error, out.string().c_str());
    return 0;
} catch (const std::exception& e) {
    std::fprintf(stderr, "make_tiny_run: %s\n", e.what());
    return 1;
}
