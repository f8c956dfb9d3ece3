// Checkpoints: save, load and continue gives the same bits as running straight
// through, contact histories included; bad files are rejected clearly.
#define BOOST_TEST_MODULE checkpoint
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string_view>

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
    const auto& flow = gf::observe::find_observer<gf::observe::FlowRate>(resumed);
    BOOST_TEST(flow.events().size() == first.discharges().size());  // replayed into observers
    resumed.run(20000);
    BOOST_TEST(straight.discharges().size() > first.discharges().size());
    BOOST_TEST(bitwise_equal(straight, resumed));
    BOOST_TEST(flow.events().size() == straight.discharges().size());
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
    gtest::expect_error([&] { other_dt.load(path); }, {"dt = 0.0001", "dt = 0.00005"});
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

// ---- bad files: caught before anything changes ------------------------------------

namespace {
std::string read_all(const std::string& path) {
    std::ifstream is(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(is), std::istreambuf_iterator<char>()};
}
void write_all(const std::string& path, const std::string& bytes) {
    std::ofstream os(path, std::ios::binary);
    os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}
/// The checkpoint header (formats 4 and 5): magic, payload size, FNV-1a 64 of the payload.
constexpr std::size_t header = 24;
void rewrite_checksum(std::string& file) {
    const std::uint64_t sum = gf::io::fnv1a64(std::string_view(file).substr(header));
    std::memcpy(file.data() + 16, &sum, sizeof sum);
}

/// Everything a simulation holds that load() replaces, bit for bit.
template <class Sim>
bool same_state(const Sim& a, const Sim& b) {
    return bitwise_equal(a, b) && a.boundary().is_open() == b.boundary().is_open() &&
           a.wall_list().key == b.wall_list().key && a.rebuild_count() == b.rebuild_count() &&
           a.reinsertion_band_bottom() == b.reinsertion_band_bottom();
}
}  // namespace

BOOST_AUTO_TEST_CASE(corrupt_content_is_caught_and_a_failed_load_changes_nothing) {
    // a pour saved mid-way (live histories), then loaded, damaged, into a
    // simulation at another point of the same pour. After each failed load the
    // object must still be bit for bit its twin that never saw a load, and must
    // go on exactly as the twin does: a load that half-replaced the state (a
    // non-transactional read) fails this
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    double h = 0;
    const auto bodies = pour(gf::shape::Disc{}, 400, 0.0, 20, h);
    const gf::boundary::Box box({-10, 10, 0, h + 1});
    Sim saved({}, {}, {}, box, bodies), target({}, {}, {}, box, bodies), twin({}, {}, {}, box, bodies);
    saved.run(9000);
    target.run(3000);
    twin.run(3000);
    const std::string path = temp("grainflow_test_corrupt.ckpt");
    saved.save(path);
    const std::string good = read_all(path);
    BOOST_TEST_REQUIRE(good.size() > 10000u);

    // 1. 64 bytes flipped in the middle of the file (the case: a cached
    //    bed loaded without a word): the checksum differs
    {
        std::string bad = good;
        for (std::size_t k = 0; k < 64; ++k)
            bad[bad.size() / 2 + k] = static_cast<char>(bad[bad.size() / 2 + k] ^ 0xff);
        write_all(path, bad);
        gtest::expect_error([&] { target.load(path); }, {"is corrupt", "checksum"});
        BOOST_TEST(same_state(target, twin));
    }
    // 2. one bit flipped in the last byte
    {
        std::string bad = good;
        bad.back() = static_cast<char>(bad.back() ^ 1);
        write_all(path, bad);
        gtest::expect_error([&] { target.load(path); }, {"is corrupt", "checksum"});
        BOOST_TEST(same_state(target, twin));
    }
    // 3. an array size of 2^61 entries with a checksum that matches (a file
    //    written wrong, not damaged): an error naming the size, never
    //    std::bad_alloc (expect_error lets any other exception fail the test).
    //    The first array is the bodies' x column: its size, then the values
    {
        const auto& x = saved.bodies().x;
        std::string pattern(8 + 8 * x.size(), '\0');
        const std::uint64_t n = x.size();
        std::memcpy(pattern.data(), &n, 8);
        std::memcpy(pattern.data() + 8, x.data(), 8 * x.size());
        const std::size_t at = good.find(pattern);
        BOOST_TEST_REQUIRE(at != std::string::npos);
        std::string bad = good;
        const std::uint64_t huge = std::uint64_t{1} << 61;
        std::memcpy(bad.data() + at, &huge, 8);
        rewrite_checksum(bad);
        write_all(path, bad);
        gtest::expect_error([&] { target.load(path); }, {"is corrupt", "array of 2305843009213693952 entries"});
        BOOST_TEST(same_state(target, twin));
    }
    // 4. a size announced in the header that the file does not hold
    {
        std::string bad = good;
        bad.resize(good.size() - 100);
        write_all(path, bad);
        gtest::expect_error([&] { target.load(path); },
                            {"truncated", gf::detail::cat("announces ", good.size() - header, " bytes"),
                             gf::detail::cat("holds ", good.size() - header - 100)});
        write_all(path, good + "trailing");
        gtest::expect_error([&] { target.load(path); },
                            {"is corrupt", gf::detail::cat("holds ", good.size() - header + 8)});
        BOOST_TEST(same_state(target, twin));
    }
    // 5. a checkpoint of the previous format (no checksum): rejected, saying to delete it
    {
        write_all(path, "GRAINFL3" + good.substr(8));
        gtest::expect_error([&] { target.load(path); }, {"format 3", "does not read", "delete it"});
        BOOST_TEST(same_state(target, twin));
    }
    // the object still works: it continues exactly as its twin
    target.run(2000);
    twin.run(2000);
    BOOST_TEST(same_state(target, twin));
    // and the good file still loads, giving the saved state
    write_all(path, good);
    target.load(path);
    BOOST_TEST(same_state(target, saved));
    fs::remove(path);
}

BOOST_AUTO_TEST_CASE(a_checkpoint_of_another_scene_is_rejected_naming_the_quantity_and_both_values) {
    // one disc in a box, saved; loaded into simulations that differ in one
    // parameter each: the message names it and both values (17 digits), and
    // the failed load leaves the object as it was (its twin is compared)
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    std::vector<gf::BodyInit> b(1);
    b[0].y = 2;
    const gf::boundary::Box box({-5, 5, 0, 5});
    const std::string path = temp("grainflow_test_scene.ckpt");
    {
        Sim s({}, {}, {}, box, b);
        s.run(100);
        s.save(path);
    }
    auto check = [&](Sim& sim, Sim& twin, std::initializer_list<std::string> fragments) {
        sim.run(10);
        twin.run(10);
        gtest::expect_error([&] { sim.load(path); }, fragments);
        BOOST_TEST(same_state(sim, twin));
    };
    {  // a law parameter
        gf::contact::HertzHistory law;
        law.params.k_n = 3e6;
        Sim sim({}, {}, law, box, b), twin({}, {}, law, box, b);
        check(sim, twin,
              {"contact::hertz_history k_n = 2000000", "this simulation has contact::hertz_history k_n = 3000000"});
        law = {};
        law.params.mu = 0.4;
        Sim sim2({}, {}, law, box, b), twin2({}, {}, law, box, b);
        check(sim2, twin2, {"contact::hertz_history mu = 0.5", "mu = 0.4"});
    }
    {  // a shape parameter
        gf::shape::Disc disc;
        disc.disc.diameter = 1.0;
        Sim sim({}, disc, {}, box, b), twin({}, disc, {}, box, b);
        check(sim, twin, {"shape::disc disc mass = 1.570796326794896", "disc mass = 0.7853981633974483"});
    }
    {  // the boundary's geometry
        const gf::boundary::Box wider({-5, 6, 0, 5});
        Sim sim({}, {}, {}, wider, b), twin({}, {}, {}, wider, b);
        check(sim, twin, {"boundary::box container x_max = 5", "boundary::box container x_max = 6"});
    }
    {  // gravity and skin
        gf::SimulationDef def;
        def.gravity = 2;
        Sim sim(def, {}, {}, box, b), twin(def, {}, {}, box, b);
        check(sim, twin, {"written with gravity = 1", "this simulation has gravity = 2"});
        def = {};
        def.skin = 0.2;
        Sim sim2(def, {}, {}, box, b), twin2(def, {}, {}, box, b);
        check(sim2, twin2, {"skin = 0.3", "skin = 0.2"});
    }
    fs::remove(path);
}

BOOST_AUTO_TEST_CASE(silo_checkpoints_are_checked_against_the_walls_they_were_saved_with) {
    // saved closed: the closed walls are checked, so one settled bed serves
    // every orifice width (the examples' cache, tests/silo), but not another
    // silo width. Saved open: the open walls, so another W is rejected, and the
    // failed load leaves this simulation's orifice closed
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice>;
    gtest::QuietWarnings quiet;
    std::vector<gf::BodyInit> b(1);
    b[0].y = 2;
    auto silo = [](double half_width, double w) {
        gf::boundary::LateralOrifice::Def d;
        d.half_width = half_width;
        d.wall_height = 20;
        d.width = w;
        d.bottom = 1;
        return gf::boundary::LateralOrifice(d);
    };
    const std::string closed = temp("grainflow_test_closed.ckpt"), open = temp("grainflow_test_open.ckpt");
    {
        Sim s({}, {}, {}, silo(5, 4), b);
        s.run(100);
        s.save(closed);
        s.open_orifices();
        s.run(100);
        s.save(open);
    }
    {
        Sim other_w({}, {}, {}, silo(5, 3), b);
        other_w.load(closed);  // closed walls identical: accepted
        BOOST_TEST(other_w.step_count() == 100);
        Sim sim({}, {}, {}, silo(5, 3), b), twin({}, {}, {}, silo(5, 3), b);
        // open walls: the piece above the orifice starts at bottom + W = 5, not 4
        gtest::expect_error([&] { sim.load(open); }, {"boundary::lateral_orifice wall segment 3 y0 = 5",
                                                      "this simulation has "
                                                      "boundary::lateral_orifice wall segment 3 y0 = 4"});
        BOOST_TEST(!sim.boundary().is_open());
        BOOST_TEST(same_state(sim, twin));
    }
    {
        Sim sim({}, {}, {}, silo(6, 4), b);
        gtest::expect_error([&] { sim.load(closed); }, {"container x_min = -5", "container x_min = -6"});
    }
    fs::remove(closed);
    fs::remove(open);
}

BOOST_AUTO_TEST_CASE(loading_does_not_count_discharges_twice) {
    // an observer that already holds events (the run went on after the save,
    // or a checkpoint is loaded twice) ends up with exactly the checkpoint's
    // events after a load; appending them (the old behaviour) fails the counts
    using Sim =
        gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::BaseOrifices, gf::observe::FlowRate>;
    gtest::QuietWarnings quiet;
    double h = 0;
    const auto bodies = pour(gf::shape::Disc{}, 300, 0.0, 16, h);
    gf::boundary::BaseOrifices::Def d;
    d.half_width = 8;
    d.wall_height = h + 5;
    d.orifices = {{-3, 3}};
    Sim sim({}, {}, {}, gf::boundary::BaseOrifices{d}, bodies, gf::observe::FlowRate{});
    sim.run(100000);  // the pour lands
    sim.open_orifices();
    sim.run(20000);
    const std::size_t at_save = sim.discharges().size();
    BOOST_TEST_REQUIRE(at_save > 0u);
    const std::string path = temp("grainflow_test_events.ckpt");
    sim.save(path);
    sim.run(20000);
    BOOST_TEST_REQUIRE(gf::observe::find_observer<gf::observe::FlowRate>(sim).events().size() > at_save);
    sim.load(path);
    BOOST_TEST(sim.discharges().size() == at_save);
    BOOST_TEST(gf::observe::find_observer<gf::observe::FlowRate>(sim).events().size() == at_save);
    sim.load(path);
    BOOST_TEST(gf::observe::find_observer<gf::observe::FlowRate>(sim).events().size() == at_save);
    for (std::size_t k = 0; k < at_save; ++k)
        BOOST_TEST(gf::observe::find_observer<gf::observe::FlowRate>(sim).events()[k].body == sim.discharges()[k].body);
    fs::remove(path);
}

BOOST_AUTO_TEST_CASE(a_format_4_checkpoint_loads_with_its_wall_keys_converted) {
    // Format 4 keyed a wall contact circle key * 8 + wall id; format 5 keys it
    // (circle key << 20) | wall id (geometry::wall_key). A format-4 file is made
    // here from a format-5 one by rewriting its wall keys the old way; loaded,
    // it must give the same wall keys and continue bit for bit. Bug it catches:
    // format-4 keys taken as they are (every wall history dropped at the next
    // rebuild: the keys and the continued state differ), a wrong conversion.
    using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::Box>;
    double h = 0;
    const auto bodies = pour(gf::shape::Disc{}, 400, 0.0, 20, h);
    const gf::boundary::Box box({-10, 10, 0, h + 1});
    Sim first({}, {}, {}, box, bodies);
    first.run(17000);  // mid-pour: bodies on the base and the side walls, with wall histories
    const auto& keys = first.wall_list().key;
    std::size_t with_history = 0;
    for (std::size_t k = 0; k < keys.size(); ++k) with_history += first.wall_list().history[0][k] != 0.0;
    BOOST_TEST_REQUIRE(with_history > 10u);  // the conversion is exercised
    const std::string path = temp("grainflow_test_v4.ckpt");
    first.save(path);
    std::string file = read_all(path);
    BOOST_TEST_REQUIRE(file.compare(0, 8, "GRAINFL5") == 0);
    // the wall key column as put_vec writes it: its size, then the keys
    auto column = [&](auto key_of) {
        std::string s(8, '\0');
        const std::uint64_t n = keys.size();
        std::memcpy(s.data(), &n, 8);
        for (std::uint64_t k : keys) {
            const std::uint64_t v = key_of(k);
            s.append(reinterpret_cast<const char*>(&v), 8);
        }
        return s;
    };
    const std::string v5 = column([](std::uint64_t k) { return k; });
    const std::string v4 = column([](std::uint64_t k) {
        return static_cast<std::uint64_t>(gf::geometry::wall_key_circle(k)) * 8 +
               static_cast<std::uint64_t>(gf::geometry::wall_key_wall(k));
    });
    const std::size_t at = file.find(v5);
    BOOST_TEST_REQUIRE(at != std::string::npos);
    BOOST_TEST_REQUIRE(file.find(v5, at + 1) == std::string::npos);
    BOOST_TEST_REQUIRE(v4 != v5);
    file.replace(at, v5.size(), v4);
    file[7] = '4';
    rewrite_checksum(file);
    write_all(path, file);
    Sim resumed({}, {}, {}, box, bodies);
    resumed.load(path);
    BOOST_TEST((resumed.wall_list().key == first.wall_list().key));
    BOOST_TEST(same_state(resumed, first));
    first.run(13000);
    resumed.run(13000);
    BOOST_TEST(same_state(resumed, first));
    fs::remove(path);
}
