// The run's sequence (grainflow/pipeline.hpp): a bed settled through the
// pipeline is the bed Simulation::run_until_settled's rule makes, the cached
// bed loads as the same bits, the discharge's chunks end on the caller's
// steps, a stop hook stops the settling, and the observers are reached by type.
#define BOOST_TEST_MODULE pipeline
#include <boost/test/unit_test.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <grainflow/boundary/silos.hpp>
#include <grainflow/contact/hertz_history.hpp>
#include <grainflow/observe/flow_rate.hpp>
#include <grainflow/pipeline.hpp>

#include "support.hpp"

namespace gf = grainflow;
namespace fs = std::filesystem;
using Sim = gf::Simulation<gf::shape::Disc, gf::contact::HertzHistory, gf::boundary::LateralOrifice,
                           gf::observe::FlowRate>;
using Pipeline = gf::pipeline::Pipeline<Sim>;

namespace {

/// 80 discs in a silo 12 wide; the settling as the program's (a coarser fall, then the bed relaxed).
gf::pipeline::PipelineDef small(const std::string& cache) {
    gf::pipeline::PipelineDef d;
    d.fill.count = 80;
    d.fill.seed = 4;
    const double h = gf::fill::region_height(gf::shape::Disc{}, 12.0, 80, 0.0);
    d.fill.region = {-6, 6, 0, h};
    d.settle.threshold = 1e-3;
    d.cache = cache;
    return d;
}

gf::boundary::LateralOrifice silo() {
    gf::boundary::LateralOrifice::Def s;
    s.half_width = 6;
    s.wall_height = 40;
    s.width = 4;
    s.bottom = 0.5;
    return gf::boundary::LateralOrifice(s);
}

bool same_state(const Sim& a, const Sim& b) {
    const auto &A = a.bodies(), &B = b.bodies();
    return a.step_count() == b.step_count() && a.time() == b.time() && A.x == B.x && A.y == B.y && A.vx == B.vx &&
           A.vy == B.vy && A.omega == B.omega;
}

}  // namespace

// catches: a pipeline whose settling differs from the library's settling rule
// (bed::Settler driven to its end), a cached bed that does not load as the
// bits saved, or a cache that is settled again instead of loaded
BOOST_AUTO_TEST_CASE(settle_is_the_settlers_bed_and_the_cache_loads_it) {
    const std::string cache = gtest::temp_path("grainflow_test_pipeline_beds");
    fs::remove_all(cache);
    Pipeline plain(small(""), {}, {}, silo(), gf::observe::FlowRate{});
    const auto r0 = plain.settle();
    BOOST_TEST((r0.source == gf::pipeline::BedReport::Source::settled));
    BOOST_TEST(r0.file.empty());
    BOOST_TEST(r0.steps > 0);

    Pipeline by_hand(small(""), {}, {}, silo(), gf::observe::FlowRate{});
    gf::bed::Settler<Sim> settler(by_hand.sim(), by_hand.def().settle);
    while (!settler.done()) settler.advance(777);  // other chunks: the same bits
    BOOST_TEST(settler.steps() == r0.steps);
    BOOST_TEST(same_state(plain.sim(), by_hand.sim()));

    std::vector<std::string> said;
    gf::pipeline::Hooks<Sim> hooks;
    hooks.note = [&](const std::string& m) { said.push_back(m); };
    hooks.chunk = 1000;
    Pipeline first(small(cache), {}, {}, silo(), gf::observe::FlowRate{});
    const auto r1 = first.settle(hooks);
    BOOST_TEST((r1.source == gf::pipeline::BedReport::Source::settled));
    BOOST_TEST(fs::exists(r1.file));
    BOOST_TEST(same_state(first.sim(), plain.sim()));
    BOOST_TEST_REQUIRE(!said.empty());
    BOOST_TEST(said.back() == "saved the settled bed to " + r1.file);

    said.clear();
    Pipeline second(small(cache), {}, {}, silo(), gf::observe::FlowRate{});
    const auto r2 = second.settle(hooks);
    BOOST_TEST((r2.source == gf::pipeline::BedReport::Source::cache));
    BOOST_TEST(r2.file == r1.file);
    BOOST_TEST(r2.steps == 0);
    BOOST_TEST(same_state(second.sim(), plain.sim()));
    BOOST_TEST_REQUIRE(said.size() == 1u);
    BOOST_TEST(said[0].rfind("loaded the settled bed " + r1.file, 0) == 0);
    fs::remove_all(cache);
}

// catches: chunks that miss an output's step (a time series row or a
// checkpoint off its step), run past the end, or go on after a stop
BOOST_AUTO_TEST_CASE(discharge_chunks_end_on_every_interval) {
    Pipeline run(small(""), {}, {}, silo(), gf::observe::FlowRate{});
    run.settle();
    run.open();
    std::vector<std::int64_t> ends;
    const bool done = run.discharge(100, {30, 0, 45}, 20, [&](std::int64_t steps, double wall) {
        BOOST_TEST(steps > 0);
        BOOST_TEST(wall >= 0);
        ends.push_back(run.sim().step_count());
        return true;
    });
    BOOST_TEST(done);
    const std::vector<std::int64_t> expected{20, 30, 45, 60, 80, 90, 100};
    BOOST_TEST(ends == expected, boost::test_tools::per_element());
    const bool stopped = !run.discharge(200, {}, 40, [&](std::int64_t, double) { return false; });
    BOOST_TEST(stopped);
    BOOST_TEST(run.sim().step_count() == 140);  // one chunk, then the stop
    // the observers by type: the FlowRate that saw the discharge's events
    const auto& fr = gf::observe::find_observer<gf::observe::FlowRate>(run.sim());
    BOOST_TEST(fr.events().size() == run.sim().discharges().size());
}

// catches: a stop asked while settling that is not seen, or a bed stopped
// half settled that is saved to the cache
BOOST_AUTO_TEST_CASE(a_stop_while_settling_saves_nothing) {
    const std::string cache = gtest::temp_path("grainflow_test_pipeline_stop");
    fs::remove_all(cache);
    gf::pipeline::Hooks<Sim> hooks;
    int chunks = 0;
    hooks.chunk = 500;
    hooks.settling = [&](const gf::bed::Settler<Sim>& s, double) {
        ++chunks;
        BOOST_TEST(s.steps() == 500 * chunks);
    };
    hooks.stop = [&] { return chunks == 3; };
    Pipeline run(small(cache), {}, {}, silo(), gf::observe::FlowRate{});
    const auto r = run.settle(hooks);
    BOOST_TEST((r.stopped == gf::pipeline::BedReport::Stop::settling));
    BOOST_TEST(r.steps == 1500);
    BOOST_TEST(!fs::exists(r.file));
    fs::remove_all(cache);
}
