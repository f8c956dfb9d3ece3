// Checkpoints: save, load and continue gives the same bits as running straight
// through, contact histories included; bad files are rejected clearly.
#define BOOST_TEST_MODULE checkpoint
#include <cmath>
#include <filesystem>
#include <fstream>

#include <grainflow/boundary/boundary.hpp>
#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/fill.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/simulation.hpp>

#include "support.hpp"

namespace gf = grainflow;
namespace fs = std::filesystem;

namespace {
std::string temp(const char* name) { return gtest::temp_path(name); }

template <class Sim>
bool bitwise_equal(const Sim& a, const Sim& b) {
    const auto& A = a.bodies();
    const auto& B = b.bodies();
    if (A.size() != B.size() || a.time() != b.time() || a.step_count() != b.step_count()) return false;
    auto& AA = const_cast<gf::Bodies&>(A);
    auto& BB = const_cast<gf::Bodies&>(B);
    const auto ca = AA.doubles(), cb = BB.doubles();
    for (std::size_t k = 0; k < ca.size(); ++k)
        if (*ca[k] != *cb[k]) return false;
    if (A.id != B.id || a.pair_keys() != b.pair_keys()) return false;
    for (int h = 0; h < Sim::history_size; ++h)
        if (a.pair_list().history[static_cast<std::size_t>(h)] != b.pair_list().history[static_cast<std::size_t>(h)])
            return false;
    return a.discharges().size() == b.discharges().size();
}

template <class Shape>
std::vector<gf::BodyInit> pour(const Shape& shape, std::size_t n, double xdb, double width, double& h) {
    gf::fill::FillDef fill;
    fill.count = n;
    fill.dumbbell_fraction = xdb;
    fill.method = gf::fill::Method::lattice;  // compact, quick to settle (tests/fill: the random fill)
    h = gf::fill::lattice_height(shape, width, n, xdb);
    fill.region = {-0.5 * width, 0.5 * width, 0, h};
    return gf::fill::place(shape, fill);
}
}  // namespace

BOOST_AUTO_TEST_CASE(disc_box_save_load_continue_is_bitwise) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    double h = 0;
    const auto bodies = pour(gf::shape::Disc{}, 400, 0.0, 20, h);
    Sim straight({}, {}, {}, gf::boundary::Box({-10, 10, 0, h + 1}), bodies);
    Sim first({}, {}, {}, gf::boundary::Box({-10, 10, 0, h + 1}), bodies);
    straight.run(30000);
    first.run(17000);  // mid-pour: many live contacts with tangential history
    const std::string path = temp("grainflow_test_box.ckpt");
    first.save(path);
    Sim resumed({}, {}, {}, gf::boundary::Box({-10, 10, 0, h + 1}), bodies);
    resumed.load(path);
    BOOST_TEST(resumed.step_count() == 17000);
    resumed.run(13000);
    BOOST_TEST(bitwise_equal(straight, resumed));
    fs::remove(path);
}

BOOST_AUTO_TEST_CASE(mixture_discharge_save_load_continue_is_bitwise) {
    // reinsertion draws random numbers and records events: the generator's
    // state and the event log are part of the checkpoint
    using Sim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::BaseOrifices,
                               gf::observe::FlowRate>;
    gtest::QuietWarnings quiet;
    double h = 0;
    const auto bodies = pour(gf::shape::Mixture{}, 400, 0.5, 16, h);
    gf::boundary::BaseOrifices::Def d;
    d.half_width = 8;
    d.wall_height = h + 5;
    d.orifices = {{-3, 3}};
    auto make = [&] { return Sim({}, {}, {}, gf::boundary::BaseOrifices{d}, bodies, gf::observe::FlowRate{}); };
    Sim straight = make(), first = make();
    for (Sim* s : {&straight, &first}) {
        s->run(100000);
        s->open_orifices();
    }
    straight.run(40000);
    first.run(20000);
    BOOST_TEST(first.discharges().size() > 0u);
    const std::string path = temp("grainflow_test_mix.ckpt");
    first.save(path);
    Sim resumed = make();
    resumed.load(path);
    BOOST_TEST(resumed.observer<0>().events().size() == first.discharges().size());  // replayed into observers
    resumed.run(20000);
    BOOST_TEST(straight.discharges().size() > first.discharges().size());
    BOOST_TEST(bitwise_equal(straight, resumed));
    BOOST_TEST(resumed.observer<0>().events().size() == straight.discharges().size());
    fs::remove(path);
}

BOOST_AUTO_TEST_CASE(bad_checkpoints_are_rejected) {
    using DiscSim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    using HookeSim = gf::Simulation<gf::shape::Disc, gf::contact::HookeHistory, gf::boundary::Box>;
    using MixSim = gf::Simulation<gf::shape::Mixture, gf::contact::HertzHistory, gf::boundary::Box>;
    std::vector<gf::BodyInit> b(1);
    b[0].y = 2;
    DiscSim disc({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    const std::string path = temp("grainflow_test_bad.ckpt");
    disc.save(path);
    MixSim mix({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    gtest::expect_error([&] { mix.load(path); }, {"holds shape 'disc'", "'mixture'"});
    HookeSim hooke({}, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    gtest::expect_error([&] { hooke.load(path); }, {"contact law 'hertz_history'", "'hooke_history'"});
    gf::SimulationDef def;
    def.dt = 5e-5;
    DiscSim other_dt(def, {}, {}, gf::boundary::Box({-5, 5, 0, 5}), b);
    gtest::expect_error([&] { other_dt.load(path); }, {"dt = 0.0001", "dt = 5.0000000000000002e-05"});
    fs::resize_file(path, fs::file_size(path) / 2);
    gtest::expect_error([&] { disc.load(path); }, {"truncated"});
    {
        std::ofstream os(path);
        os << "not a checkpoint";
    }
    gtest::expect_error([&] { disc.load(path); }, {"not a grainflow checkpoint"});
    gtest::expect_error([&] { disc.load(path + ".missing"); }, {"cannot open checkpoint file"});
    fs::remove(path);
}

BOOST_AUTO_TEST_CASE(time_step_change_keeps_the_clock_and_survives_a_checkpoint) {
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    gtest::QuietWarnings quiet;
    // free fall, no contact: velocity Verlet is exact for a constant
    // acceleration up to round-off, whatever the steps, so after 1000 steps of
    // 1e-4 and 1000 of 2.5e-4 the disc is at y0 - g t^2 / 2, t = 0.35
    {
        std::vector<gf::BodyInit> b(1);
        b[0].y = 9;
        b[0].vy = 0.5;
        gf::SimulationDef def;
        def.impact_speed = 3;
        Sim sim(def, {}, {}, gf::boundary::Box({-5, 5, 0, 10}), b);
        sim.run(1000);
        sim.set_time_step(2.5e-4);
        sim.run(1000);
        const double t = 1000 * 1e-4 + 1000 * 2.5e-4;
        // the clock: time at the change plus 1000 steps of the new dt, one rounding each
        BOOST_TEST(std::fabs(sim.time() - t) < 1e-15);
        BOOST_TEST(sim.step_count() == 2000);
        // position: 2000 updates of a quantity of size 9, each rounded: 1e-12 bounds it
        BOOST_TEST(std::fabs(sim.bodies().y[0] - (9 + 0.5 * t - 0.5 * t * t)) < 1e-12);
        BOOST_TEST(std::fabs(sim.bodies().vy[0] - (0.5 - t)) < 1e-13);
        gtest::expect_error([&] { sim.set_time_step(0.0); }, {"time step dt", "0"});
        gtest::expect_error([&] { sim.set_time_step(std::nan("")); }, {"time step dt", "nan"});
        gtest::expect_error([&] { sim.set_time_step(5e-3); }, {"time step dt = 0.005", "steps"});
        BOOST_TEST(sim.def().dt == 2.5e-4);  // a rejected step changes nothing
    }
    // a pour that changes dt mid-way, saved and loaded (into a simulation given
    // the new dt) and continued, gives the bits of the straight run, clock included
    {
        double h = 0;
        const auto bodies = pour(gf::shape::Disc{}, 300, 0.0, 20, h);
        const gf::boundary::Box box({-10, 10, 0, h + 1});
        Sim straight({}, {}, {}, box, bodies), first({}, {}, {}, box, bodies);
        for (Sim* s : {&straight, &first}) {
            s->run(6000);
            s->set_time_step(2e-4);
            s->run(3000);
        }
        const std::string path = temp("grainflow_test_dt.ckpt");
        first.save(path);
        gf::SimulationDef def;
        def.dt = 2e-4;
        Sim resumed(def, {}, {}, box, bodies);
        resumed.load(path);
        straight.run(4000);
        resumed.run(4000);
        BOOST_TEST(bitwise_equal(straight, resumed));
        BOOST_TEST(std::fabs(resumed.time() - (6000 * 1e-4 + 7000 * 2e-4)) < 1e-14);
        fs::remove(path);
    }
}
