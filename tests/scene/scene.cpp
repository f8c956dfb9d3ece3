// Scene files (grainflow/scene.hpp): every validation error names the key
// path and the problem, before any work; the defaults are the study's; the
// echo (scene.json of a run) reads back to the same scene.
#define BOOST_TEST_MODULE scene
#include <boost/test/unit_test.hpp>

#include <cstdint>
#include <filesystem>
#include <string>

#include <grainflow/scene.hpp>

namespace sc = grainflow::scene;

namespace {
/// The message of the SceneError that reading `text` throws ("" if none).
std::string error_of(const std::string& text) {
    try {
        sc::read(text, "s.json");
    } catch (const sc::SceneError& e) {
        return e.what();
    }
    return "";
}
/// The same for a file.
std::string error_of_file(const std::string& path) {
    try {
        sc::read_file(path);
    } catch (const sc::SceneError& e) {
        return e.what();
    }
    return "";
}
void check_error(const std::string& text, const std::string& expected) {
    const std::string got = error_of(text);
    BOOST_TEST_INFO("scene: " << text);
    BOOST_TEST_INFO("message: " << got);
    BOOST_TEST((got.find(expected) != std::string::npos));
}
}  // namespace

// catches: a parse error reported without its place, or at nlohmann's byte
// offset instead of the line and column a user's editor shows
BOOST_AUTO_TEST_CASE(malformed_json_has_line_and_column) {
    // line 3 is '  "threads": ,': the value expected at column 14 is a comma
    const std::string text = "{\n  \"dt\": 1e-4,\n  \"threads\": ,\n}";
    const std::string got = error_of(text);
    BOOST_TEST_INFO(got);
    BOOST_TEST((got.rfind("s.json:3:14: malformed JSON: syntax error", 0) == 0));
}

// catches: a misspelt key silently ignored (the run would use the default)
BOOST_AUTO_TEST_CASE(unknown_keys_name_the_nearest) {
    check_error(R"({"particles": {"fil": "lattice"}})", "particles.fil: unknown key (did you mean 'fill'?)");
    check_error(R"({"geometry": {"half_widht": 3}})", "geometry.half_widht: unknown key (did you mean 'half_width'?)");
    check_error(R"({"observers": {"region_stat": {}}})",
                "observers.region_stat: unknown key (did you mean 'region_stats'?)");
    check_error(R"({"outputs": {"dump_evry": 1}})", "outputs.dump_evry: unknown key (did you mean 'dump_every'?)");
    check_error(R"({"phase": {}})", "phase: unknown key (did you mean 'phases'?)");
    check_error(R"({"observers": {"region_stats": {"regions": [{"name": "a", "x0": 0, "x1": 1, "y0": 0, "y1": 1, "bin": 3}]}}})",
                "observers.region_stats.regions[0].bin: unknown key (did you mean 'bins'?)");
}

// catches: a string or a boolean taken for a number (nlohmann would throw type_error without a path)
BOOST_AUTO_TEST_CASE(wrong_types) {
    check_error(R"({"geometry": {"W": "wide"}})", "geometry.W: expected a number, got a string \"wide\"");
    check_error(R"({"particles": {"N": true}})", "particles.N: expected a whole number, got a boolean true");
    check_error(R"({"outputs": {"fields": 1}})", "outputs.fields: expected true or false, got a number");
    check_error(R"({"geometry": 3})", "geometry: expected an object, got a number");
    check_error(R"({"observers": {"region_stats": {"regions": {}}}})",
                "observers.region_stats.regions: expected an array of rectangles, got an object");
    check_error(R"([1, 2])", "s.json: a scene is a JSON object, got an array");
}

// catches: a value outside its range accepted, or reported without the value
BOOST_AUTO_TEST_CASE(values_out_of_range) {
    check_error(R"({"particles": {"X_db": 1.5}})", "particles.X_db = 1.5: must be in [0, 1]");
    check_error(R"({"particles": {"N": 0}})", "particles.N = 0: must be in [1, 10000000]");
    check_error(R"({"particles": {"N": 10.5}})", "particles.N = 10.5: must be a whole number");
    check_error(R"({"dt": -1e-4})", "dt = -0.0001: must be in (0, 0.01]");
    check_error(R"({"geometry": {"W": 0}})", "geometry.W = 0: must be > 0");
    check_error(R"({"geometry": {"silo": "hopper", "half_angle": 90}})",
                "geometry.half_angle = 90: must be in (0, 90)");
    check_error(R"({"phases": {"discharge": {"time": 2}}})", "phases.discharge.time = 2: must be in [5, 1000000]");
    check_error(R"({"geometry": {"silo": "lateal"}})",
                "geometry.silo = \"lateal\": must be one of lateral, base_orifices, hopper (did you mean 'lateral'?)");
    check_error(R"({"phases": {"discharge": {"time": 10, "fit_from": 10}}})",
                "phases.discharge.fit_from = 10: must be before the end of the discharge");
    check_error(R"({"outputs": {"timeseries_every": 1e-5}})",
                "outputs.timeseries_every = 0.00001: shorter than one time step (dt = 0.0001)");
}

// catches: geometry that cannot be built reaching the run (or a library
// message without the scene's key path)
BOOST_AUTO_TEST_CASE(inconsistent_geometry) {
    // orifices wider than the wall
    check_error(R"({"geometry": {"silo": "base_orifices", "W": 50, "L": 60}})",
                "geometry.W = 50 with L = 60: the orifices [-L/2 - W, -L/2] and [L/2, L/2 + W] reach x = +-80, "
                "wider than the base (half_width = 75)");
    check_error(R"({"geometry": {"wall_height": 300, "W": 400}, "particles": {"N": 100}})",
                "geometry.W = 400: the orifice top (bottom + W = 403.5) is above the wall top "
                "(geometry.wall_height = 300)");
    check_error(R"({"geometry": {"silo": "hopper", "half_width": 5, "W": 10}})",
                "geometry.W = 10: the orifice is not narrower than the hopper (2 half_width = 10)");
    // the library's own check (boundary validate()), with the path in front
    check_error(R"({"geometry": {"W": 0.8}, "particles": {"N": 100}})",
                "geometry: orifice width W (0.8) must exceed the largest circle diameter (1)");
    // an N that cannot fit below given walls: 15000 bodies at 0.34 in a width of 100 need about 520
    check_error(R"({"geometry": {"wall_height": 100}})",
                "particles.N = 15000: the loose fill (random at fill_phi 0.34) reaches y = ");
    check_error(R"({"geometry": {"wall_height": 100}})", "above the walls (geometry.wall_height = 100)");
    // the study's regions need a wide orifice: the library's message under the observer's key
    check_error(R"({"geometry": {"W": 10}, "observers": {"order_parameter": {}}})",
                "observers.order_parameter.study_regions: order-parameter region A (b + 6.5 < y < b + W - 8.5) "
                "needs an orifice width W > 15, got W = 10");
    check_error(R"({"particles": {"X_db": 0}, "observers": {"order_parameter": {}}})",
                "observers.order_parameter: the order parameter is of dumbbells; particles.X_db is 0");
    check_error(R"({"observers": {"coarse_grain": {"x0": 5, "x1": 4}}})", "observers.coarse_grain.x1 = 4: must exceed x0 = 5");
    check_error(R"({"particles": {"X_db": 0.5, "sizes": {"distribution": "uniform", "spread": 0.2}}})",
                "particles.sizes.distribution = \"uniform\": polydisperse fills are of discs only");
}

// catches: defaults that are not the study's (docs/physics.md, "Units", "Silos, opening, reinsertion")
BOOST_AUTO_TEST_CASE(defaults_are_the_study_s) {
    const sc::Scene s = sc::read("{}");
    BOOST_TEST(s.geometry.half_width == 50.0);
    BOOST_TEST(s.geometry.W == 25.0);
    BOOST_TEST(s.geometry.bottom == 3.5);
    BOOST_TEST(s.particles.N == 15000u);
    BOOST_TEST(s.law.k_n == 2.0e6);
    BOOST_TEST(s.law.k_t == 2.45e6);
    BOOST_TEST(s.law.mu == 0.5);
    BOOST_TEST(s.dt == 1e-4);
    // the walls 10 above the loose fill (region_height: random placement at 0.34)
    const double h = grainflow::fill::region_height(grainflow::shape::Mixture{}, 100.0, 15000, 0.5, 0.34);
    BOOST_TEST(s.geometry.wall_height == h + 10);  // the same expression: exact
    BOOST_TEST(s.echo["geometry"]["wall_height"].get<double>() == h + 10);
    const sc::Scene b = sc::read(R"({"geometry": {"silo": "base_orifices"}})");
    BOOST_TEST(b.geometry.half_width == 75.0);
    BOOST_TEST(b.geometry.W == 20.0);
    BOOST_TEST(b.geometry.L == 10.0);
    // observers start where the flow-rate fit does: max(2, 0.2 x 20) = 4
    BOOST_TEST(s.phases.observe_from == 4.0);
}

// catches: an echo (the run's scene.json, what resume reads) that is not the
// same scene: a default written differently, the study's regions resolved to
// other rectangles
BOOST_AUTO_TEST_CASE(echo_reads_back_to_the_same_scene) {
    const sc::Scene s = sc::read(R"({"geometry": {"half_width": 25, "W": 16}, "particles": {"N": 3000},
        "observers": {"region_stats": {}, "order_parameter": {}, "coarse_grain": {"spacing": 2}}})");
    BOOST_TEST(s.observers.region_stats.regions.size() == 4u);  // R1, A, B, C
    BOOST_TEST(s.observers.order_parameter.regions.size() == 3u);  // A, B, C
    const sc::Scene again = sc::read(s.echo.dump());
    BOOST_TEST(again.echo == s.echo);
    BOOST_TEST(again.observers.region_stats.regions[1].x0 == s.observers.region_stats.regions[1].x0);
    BOOST_TEST(again.observers.cg.spacing == 2.0);
    BOOST_TEST(again.observers.cg.sample_every == 100);  // 0.01 / 1e-4 steps
}

// catches: a shipped scene that no longer reads (a key renamed in the reader,
// a range tightened), and study scenes whose coarse-graining drifts from the
// study's 2500 frames over the observed part of the discharge, which starts
// at t = 40, after the
// mixtures' transient (docs/reproduction.md, "Transients"); the sweep files
// beside them (*.sweep.json) are checked by tests/sweep/check_sweep.py
BOOST_AUTO_TEST_CASE(shipped_scenes_read_and_the_study_s_take_2500_intervals) {
    namespace fs = std::filesystem;
    const fs::path root = GRAINFLOW_SOURCE_DIR;
    BOOST_TEST(error_of_file((root / "scenes" / "default.json").string()).empty());
    std::size_t study = 0;
    for (const auto& entry : fs::directory_iterator(root / "scenes" / "study")) {
        const std::string name = entry.path().filename().string();
        if (entry.path().extension() != ".json" || name.ends_with(".sweep.json")) continue;
        ++study;
        BOOST_TEST_INFO("scene " << name);
        const sc::Scene s = sc::read_file(entry.path().string());
        const auto& ob = s.observers;
        const bool lateral = s.geometry.silo == sc::Silo::lateral;
        BOOST_TEST(ob.coarse_grain);
        BOOST_TEST(s.threads == 1);  // one run per core (docs/sweeps.md)
        // side wall: 110 units, observed from 40 (70 units, a frame every
        // 0.028); two orifices: 100 units from 40 (60 units, every 0.024)
        BOOST_TEST(s.phases.discharge_time == (lateral ? 110.0 : 100.0));
        BOOST_TEST(ob.cg_from == 40.0);
        BOOST_TEST(s.phases.observe_from == 40.0);
        // the frames the run takes (apps/run.hpp's Gated: the discharge's
        // steps that are multiples of steps(sample_every), from steps(cg_from)
        // to the last, both included): the study's 2500 frames. The schedule
        // counts from the opening and t = 40 is not a multiple of the
        // interval, so the frames run from t = 40.012 to 109.984 (side wall)
        // and from 40.008 to 99.984 (two orifices)
        const std::int64_t every = s.steps(ob.cg_sample_every), first = s.steps(ob.cg_from);
        const std::int64_t last = s.steps(s.phases.discharge_time);
        const std::int64_t frames = last / every - (first + every - 1) / every + 1;
        BOOST_TEST(every == (lateral ? 280 : 240));
        BOOST_TEST(frames == 2500);
        BOOST_TEST(static_cast<double>((first + every - 1) / every * every) * s.dt == (lateral ? 40.012 : 40.008),
                   boost::test_tools::tolerance(1e-12));
    }
    BOOST_TEST(study == 55u);  // 25 side-wall (5 W x 5 X_db) and 30 two-orifice (6 L x 5 X_db) scenes
}
