// Checkpoints: save, load and continue gives the same bits as running straight
// through, contact histories included; bad files are rejected clearly.
#define BOOST_TEST_MODULE checkpoint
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
std::string temp(const char* name) { return (fs::temp_directory_path() / name).string(); }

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
    h = gf::fill::fill_height(shape, width, n, xdb);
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
