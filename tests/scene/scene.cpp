// Scene files (grainflow/scene.hpp): every validation error names the key
// path and the problem, before any work; the defaults are the study's; the
// echo (scene.json of a run) reads back to the same scene.
#define BOOST_TEST_MODULE scene
#include <boost/test/unit_test.hpp>

#include <malloc.h>
#include <sys/resource.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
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
                "geometry.W = 400 with bottom = 3.5: the orifice top (bottom + W = 403.5) is above the wall top "
                "(geometry.wall_height = 300)");
    check_error(R"({"geometry": {"silo": "hopper", "half_width": 5, "W": 10}})",
                "geometry.W = 10: the orifice is not narrower than the hopper (2 half_width = 10)");
    // the library's own check (boundary validate()), made first with the key and the value
    check_error(R"({"geometry": {"W": 0.8}, "particles": {"N": 100}})",
                "geometry.W = 0.8: the orifice must be wider than the largest circle diameter (1.4142135623730951: the discs)");
    // the mixture's discs are sqrt 2 across too: W = 1.2 passed the reader
    // (it took diameter 1) and failed when the run was built; all dumbbells
    // (circles of diameter 1) pass
    check_error(R"({"geometry": {"W": 1.2}, "particles": {"N": 100, "X_db": 0.5}})",
                "geometry.W = 1.2: the orifice must be wider than the largest circle diameter (1.4142135623730951");
    BOOST_TEST(error_of(R"({"geometry": {"W": 1.2}, "particles": {"N": 100, "X_db": 1}})").empty());
    // an N that cannot fit below given walls: 15000 bodies at 0.34 in a width of 100 need about 520
    check_error(R"({"geometry": {"wall_height": 100}})",
                "particles.N = 15000: the loose fill (random at fill_phi 0.34) reaches y = ");
    check_error(R"({"geometry": {"wall_height": 100}})", "above the walls (geometry.wall_height = 100)");
    // the study's regions need a wide orifice: the library's message under the observer's key
    check_error(R"({"geometry": {"W": 10}, "observers": {"order_parameter": {}}})",
                "observers.order_parameter.study_regions = true: order-parameter region A (b + 6.5 < y < b + W - 8.5) "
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

// particles.dumbbell_inertia: the scene's choice reaches the shape the
// program builds (scene::shape_of, which apps/run.hpp and the bed cache's
// inputs use), the echo holds it, and it is refused where it means nothing.
// Bug it catches: the key read but not passed on (every run at 3 pi/16), a
// disc-only scene accepting it silently, a value outside the two.
BOOST_AUTO_TEST_CASE(dumbbell_inertia_reaches_the_shape) {
    constexpr double pi = std::numbers::pi;
    using grainflow::BodyKind;
    const sc::Scene plane = sc::read("{}");
    const sc::Scene spheres = sc::read(R"({"particles": {"dumbbell_inertia": "lammps_spheres"}})");
    // closed forms 3 pi/16 and 7 pi/40 (tests/shape/shapes.cpp): 1e-15 for the roundings of pi r^2
    const double i_plane = sc::shape_of<grainflow::shape::Mixture>(plane).geometry(BodyKind::dumbbell).inertia;
    const double i_spheres = sc::shape_of<grainflow::shape::Mixture>(spheres).geometry(BodyKind::dumbbell).inertia;
    BOOST_TEST(std::fabs(i_plane / (3 * pi / 16) - 1) < 1e-15);
    BOOST_TEST(std::fabs(i_spheres / (7 * pi / 40) - 1) < 1e-15);
    BOOST_TEST(plane.echo["particles"]["dumbbell_inertia"].get<std::string>() == "2d");
    BOOST_TEST(spheres.echo["particles"]["dumbbell_inertia"].get<std::string>() == "lammps_spheres");
    // the discs are the same either way
    BOOST_TEST(sc::shape_of<grainflow::shape::Mixture>(spheres).geometry(BodyKind::disc).inertia ==
               sc::shape_of<grainflow::shape::Mixture>(plane).geometry(BodyKind::disc).inertia);
    check_error(R"({"particles": {"X_db": 0, "dumbbell_inertia": "lammps_spheres"}})",
                "particles.dumbbell_inertia = \"lammps_spheres\": the scene has no dumbbells");
    check_error(R"({"particles": {"dumbbell_inertia": "3d"}})", "particles.dumbbell_inertia");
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

// ---- hostile input (issue 31) -------------------------------------------------------

// catches: a number beyond the doubles aborting the program with nlohmann's
// uncaught out_of_range (exit 134), not a scene error with its place
BOOST_AUTO_TEST_CASE(a_number_beyond_the_doubles_is_a_scene_error) {
    // line 2 is '  "dt": 1e400': the token ends at column 13
    check_error("{\n  \"dt\": 1e400\n}", "s.json:2:13: malformed JSON: number overflow parsing '1e400'");
    check_error(R"({"particles": {"N": -1e999}})", "number overflow parsing '-1e999'");
}

// catches: "$comment" nested 1e5 deep crashing the copy into the echo (a
// recursion per level), and deep nesting anywhere else taking the stack
BOOST_AUTO_TEST_CASE(deep_nesting_is_refused_with_its_key_path) {
    const std::string deep = std::string(100000, '[') + std::string(100000, ']');
    check_error("{\"$comment\": " + deep + "}", "$comment[0][0]");
    check_error("{\"$comment\": " + deep + "}", "nested more than 64 levels deep");
    check_error("{\"geometry\": {\"W\": " + deep + "}}", "geometry.W[0]");
    // 64 levels (the root and 63 below it) are read: a comment may hold structured notes
    const std::string ok = std::string(63, '[') + std::string(63, ']');
    BOOST_TEST(error_of("{\"$comment\": " + ok + "}").empty());
    BOOST_TEST(!error_of("{\"$comment\": [" + ok + "]}").empty());
}

// catches: a key given twice (nlohmann keeps the last: the first silently
// lost) and garbage after a NUL byte (nlohmann stops reading at a NUL)
BOOST_AUTO_TEST_CASE(duplicate_keys_and_nul_bytes_are_refused) {
    check_error(R"({"dt": 1e-4, "dt": 2e-4})", "dt: duplicate key");
    check_error(R"({"geometry": {"W": 10, "half_width": 20, "W": 12}})", "geometry.W: duplicate key");
    check_error(R"({"observers": {"region_stats": {"regions": [{"name": "a", "name": "b"}]}}})",
                "observers.region_stats.regions[0].name: duplicate key");
    // the same key in two objects is not a duplicate
    BOOST_TEST(error_of(R"({"observers": {"region_stats": {"from": 5}, "coarse_grain": {"from": 5}}})").empty());
    // a NUL at line 2, column 2, then garbage
    check_error(std::string("{}\n \0 garbage", 14), "s.json:2:2: a NUL byte: a scene is JSON text");
}

// catches: /dev/zero read until memory runs out (std::bad_alloc, an abort)
BOOST_AUTO_TEST_CASE(an_endless_file_is_refused_after_16_MiB) {
    const std::string got = error_of_file("/dev/zero");
    BOOST_TEST_INFO(got);
    BOOST_TEST((got == "the scene file '/dev/zero' is larger than 16 MiB: not a scene"));
    BOOST_TEST(error_of_file("/dev/urandom").find("is larger than 16 MiB") != std::string::npos);
}

// catches: 2^53 + 1 taken for 2^53 (a whole number compared as a double)
BOOST_AUTO_TEST_CASE(whole_numbers_are_compared_exactly) {
    check_error(R"({"particles": {"seed": 9007199254740993}})",
                "particles.seed = 9007199254740993: must be in [1, 9007199254740992]");
    check_error(R"({"particles": {"seed": 18446744073709551615}})", "must be in [1, 9007199254740992]");
    check_error(R"({"particles": {"seed": -5}})", "particles.seed = -5: must be in [1, 9007199254740992]");
    const sc::Scene s = sc::read(R"({"particles": {"seed": 9007199254740992}})");
    BOOST_TEST(s.particles.seed == std::uint64_t{1} << 53);
}

// catches: a gaussian cutoff so small that the fill redraws forever (1e-9
// keeps 8e-10 of its draws), and a spread that mono ignores
BOOST_AUTO_TEST_CASE(size_distribution_keys_that_cannot_work) {
    check_error(R"({"particles": {"X_db": 0, "sizes": {"distribution": "gaussian", "spread": 0.1, "cutoff": 1e-9}}})",
                "particles.sizes.cutoff = 1e-09: must be >= 0.1");
    check_error(R"({"particles": {"X_db": 0, "sizes": {"spread": 0.3}}})",
                "particles.sizes.spread = 0.3: particles.sizes.distribution is \"mono\"");
    check_error(R"({"particles": {"X_db": 0, "sizes": {"distribution": "uniform", "spread": 0.1, "cutoff": 3}}})",
                "particles.sizes.cutoff = 3: only a \"gaussian\" distribution has a cutoff");
    // the library refuses it too, and its draw is bounded (a Box-Muller z
    // beyond 0.1 a million times in a row: never, with the check bypassed)
    grainflow::fill::SizeDistribution d{grainflow::fill::SizeDistribution::Kind::gaussian, 0.1, 1e-9};
    BOOST_CHECK_THROW(d.validate(), grainflow::error);
    grainflow::Random rng(1);
    BOOST_CHECK_THROW(d.draw(rng), grainflow::error);
    d.cutoff = 0.1;
    const double s = d.draw(rng);
    BOOST_TEST(std::fabs(s - 1) <= 0.01);  // within cutoff x spread = 0.01 of 1 by construction
}

namespace {
/// The message of the SceneError that reading `text` under a memory limit throws ("" if none).
std::string error_of_limit(const std::string& text, double limit) {
    try {
        sc::read(text, "s.json", limit);
    } catch (const sc::SceneError& e) {
        return e.what();
    }
    return "";
}
/// The process's peak resident memory so far [bytes] (getrusage).
double peak_resident() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return 1024.0 * static_cast<double>(u.ru_maxrss);
}
/// Bytes in use by malloc (small blocks and mmapped ones).
double heap_in_use() {
    const auto m = mallinfo2();
    return static_cast<double>(m.uordblks + m.hblkhd);
}
}  // namespace

// catches: a coarse-graining grid (or region bins) that the reader itself, or
// the run, allocates beyond the machine's memory: validate killed by the
// kernel at 24 GB (spacing 0.0028), bad_alloc after 41 s (1000 x 1e5 bins)
BOOST_AUTO_TEST_CASE(a_scene_that_cannot_fit_in_memory_is_refused_before_allocating) {
    // refused before the grid is allocated: with a limit of 100 MB, a grid of
    // 1000 x 1001 points (the observer's 344 MB, written whole by its
    // constructor) leaves the process's peak resident memory where it was
    // (100 MB of slack: the peak of the cases before is below it)
    const double peak = peak_resident();
    const std::string small = R"({"observers": {"coarse_grain": {"x0": -40, "x1": -20.02, "y0": 1, "y1": 21, "spacing": 0.02, "width": 0.02}}})";
    BOOST_TEST(error_of_limit(small, 1e8).find("observers.coarse_grain.spacing = 0.02: the run would need") == 0u);
    // (required: without the check before the grid, the grid below would take 33 GB, beyond this machine)
    BOOST_REQUIRE(peak_resident() - std::max(peak, 1e8) < 1e8);

    // the default grid's x (-38.5..48.5) and y from 1.5 to 10.25 at 0.0028:
    // 31072 x 3126 points, 9.7e7 (under the library's 1e8 cap), 43 doubles
    // each in the constructor alone (33 GB)
    const std::string fine = R"({"observers": {"coarse_grain": {"spacing": 0.0028, "y1": 10.25}}})";
    const double points = 31072.0 * 3126.0;
    std::string got;
    try {
        sc::read(fine, "s.json", 24e9);
    } catch (const sc::SceneError& e) {
        got = e.what();
    }
    BOOST_TEST_INFO(got);
    // the run's estimate: 1754 bytes a point (344 in the observer, 600 in its
    // checkpoint's copies, 810 in its fields and their text), 170 GB
    BOOST_TEST(got.rfind("observers.coarse_grain.spacing = 0.0028: the run would need an estimated 170.", 0) == 0);
    BOOST_TEST(got.find("the coarse-graining grid of 31072 x 3126 points, 170.") != std::string::npos);
    BOOST_TEST(got.find("more than the limit's 24 GB") != std::string::npos);
    const sc::Scene ok = sc::read(R"({"observers": {"coarse_grain": {"spacing": 1}}})");
    auto cg = ok.observers.cg;
    cg.spacing = 0.0028;
    cg.y1 = 10.25;
    const auto items = sc::memory_estimate(ok, &cg);
    BOOST_TEST(items.back().key == "observers.coarse_grain.spacing");
    // the constructor's 18 planes padded to 31072 columns (a multiple of 8) and 25 accumulators
    BOOST_TEST(grainflow::observe::CoarseGrain::storage_bytes(cg) == 8 * 43 * points);
    BOOST_TEST(items.back().bytes == 8 * 43 * points + 3 * 8 * 25 * points + points * (27 * 8 + 27 * 22));
    // 1000 regions of 1e5 bins: 1e8 bins, 450 GB of summary
    std::string regions = R"({"observers": {"region_stats": {"study_regions": false, "regions": [)";
    for (int k = 0; k < 1000; ++k)
        regions += grainflow::detail::cat(k ? "," : "", R"({"name": "r)", k, R"(", "x0": -10, "x1": 10, "y0": 0, "y1": 10, "bins": 100000})");
    regions += "]}}}";
    check_error(regions, "observers.region_stats.regions: the run would need an estimated ");
    check_error(regions, "1000 regions of 100000000 bins, 450 GB");
}

// catches: an estimate below what is really allocated (a scene that passes
// the check and still runs out), or so far above it that it refuses what fits
BOOST_AUTO_TEST_CASE(memory_estimate_covers_what_is_allocated) {
    namespace ob = grainflow::observe;
#if defined(__SANITIZE_ADDRESS__)
    // AddressSanitizer's allocator keeps its own books: mallinfo2() reports
    // nothing of it, so the heap is measured only in the builds without it
    BOOST_TEST_MESSAGE("AddressSanitizer build: mallinfo2() does not see the heap; not measured");
    return;
#endif
    // the coarse-graining constructor: storage_bytes exactly, but the column
    // tables (2 x 456 doubles) and malloc's headers, well under 0.1 %
    auto def = ob::CoarseGrainDef::lateral_study();
    def.spacing = 0.25;  // 349 x 589 points, 70 MB
    const double before = heap_in_use();
    {
        const ob::CoarseGrain cg(def);
        const double used = heap_in_use() - before;
        BOOST_TEST(used == ob::CoarseGrain::storage_bytes(def), boost::test_tools::tolerance(1e-3));
        // its fields: 27 doubles a point (the estimate's per_point_fields counts them)
        const double f0 = heap_in_use();
        const auto f = cg.fields();
        BOOST_TEST(heap_in_use() - f0 <= 27 * 8 * double(cg.grid().size()) * 1.01);
        BOOST_TEST(heap_in_use() - f0 >= 26 * 8 * double(cg.grid().size()));
    }
    // region bins: the accumulator and the summary's JSON of 2 x 1e5 bins (the
    // run holds that JSON twice, summary() copies the observers into it, and its text)
    ob::Region r{"a", -10, 10, 0, 10, {}};
    r.profile.bins = 100000;
    auto r2 = r;
    r2.name = "b";
    const double b0 = heap_in_use();
    const ob::RegionStats rs({{r, r2}, 1});
    const double acc = heap_in_use() - b0;
    const auto j = rs.json();
    const double js = heap_in_use() - b0 - acc;
    const std::string text = j.dump(2);
    const double held = acc + 2 * js + double(text.size());
    BOOST_TEST_INFO("bytes per bin: " << held / 2e5);
    BOOST_TEST(held <= 2e5 * sc::memory::per_bin);
    BOOST_TEST(held >= 0.7 * 2e5 * sc::memory::per_bin);  // not an estimate far above the truth
}

// catches: a settle threshold so high (1e308) that the loose fill is called
// settled at its first check, and a reinsertion band far above the walls
// (gap 1e6: bodies put back at y = 1e6, exit 0)
BOOST_AUTO_TEST_CASE(settling_and_reinsertion_values_that_cannot_work) {
    check_error(R"({"phases": {"settle": {"threshold": 1e308}}})",
                "phases.settle.threshold = 1e+308: must be in (0, 0.01]");
    BOOST_TEST(error_of(R"({"phases": {"settle": {"threshold": 1e-2}}})").empty());
    check_error(R"({"phases": {"discharge": {"reinsertion": {"gap": 1e6}}}})",
                "phases.discharge.reinsertion.gap = 1000000: the reinsertion band (gap 1000000 + band_height 4 above "
                "the settled bed, whose top is at least ");
    check_error(R"({"phases": {"discharge": {"reinsertion": {"gap": 1e6}}}})", "reaches above the walls (geometry.wall_height = ");
    // the bound is the densest packing: 300 discs (diameter sqrt 2) in a width of 24 (tests/app/tiny.json's
    // silo) are at least 300 pi/2 / (24 x 0.9069) = 21.65 high; walls at 60 leave 60 - 21.65 - 4 = 34.35 for the gap
    const std::string walls = R"({"geometry": {"half_width": 12, "W": 5, "bottom": 0.5, "wall_height": 60},
        "particles": {"N": 300, "X_db": 0}, "phases": {"discharge": {"reinsertion": {"gap": )";
    BOOST_TEST(error_of(walls + "34.34}}}}").empty());
    check_error(walls + "34.36}}}}", "whose top is at least 21.650");
}

// catches: intervals in [dt/2, dt) rounded up to one step although the
// documented range is >= dt (dump_every 5e-5 wrote a dump every step:
// 50001 dumps, 5.8 GB in 34 s)
BOOST_AUTO_TEST_CASE(intervals_below_one_step_are_refused) {
    check_error(R"({"outputs": {"dump_every": 5e-5}})", "outputs.dump_every = 0.00005: shorter than one time step (dt = 0.0001)");
    check_error(R"({"outputs": {"checkpoint_every": 9.9e-5}})", "outputs.checkpoint_every = 0.000099: shorter than one time step");
    check_error(R"({"observers": {"region_stats": {"sample_every": 6e-5}}})",
                "observers.region_stats.sample_every = 0.00006: shorter than one time step");
    check_error(R"({"observers": {"coarse_grain": {"sample_every": 5e-5}}})",
                "observers.coarse_grain.sample_every = 0.00005: shorter than one time step");
    // one step is allowed, however it is written
    BOOST_TEST(error_of(R"({"outputs": {"dump_every": 0.0001}, "dt": 1e-4})").empty());
    BOOST_TEST(error_of(R"({"outputs": {"dump_every": 3e-3}, "dt": 3e-3})").empty());
}

// catches: values inside the ranges that give meaningless results with
// exit 0 (phi 0 everywhere, zeros with error 0, no frames, Q = 0 +- 1e-20)
BOOST_AUTO_TEST_CASE(values_in_range_that_make_no_sense_are_refused) {
    // a kernel that sees no body, or blurs the whole silo
    check_error(R"({"observers": {"coarse_grain": {"width": 1e-9}}})",
                "observers.coarse_grain.width = 1e-09: narrower than half the grid spacing (spacing = 1)");
    check_error(R"({"observers": {"coarse_grain": {"width": 1e6}}})",
                "observers.coarse_grain.width = 1000000: wider than the silo's half width (geometry.half_width = 50)");
    // a grid or a region outside the silo (x -50 to 50, y 0 to the walls)
    check_error(R"({"observers": {"coarse_grain": {"x0": 60, "x1": 90}}})",
                "observers.coarse_grain: the grid (x 60 to 90, y 1.5 to 148.5) lies outside the silo (x -50 to 50");
    check_error(R"({"observers": {"region_stats": {"study_regions": false, "regions": [{"name": "sky", "x0": -5, "x1": 5, "y0": 1e4, "y1": 2e4}]}}})",
                "observers.region_stats.regions[0]: region 'sky' (x -5 to 5, y 10000 to 20000) lies outside the silo");
    // an observer that takes no sample (every 1e9: no frame, no fields file)
    check_error(R"({"observers": {"coarse_grain": {"sample_every": 1e9}}})",
                "observers.coarse_grain.sample_every = 1000000000: no frame between from = 4 and the end of the "
                "discharge (phases.discharge.time = 20)");
    check_error(R"({"observers": {"region_stats": {"sample_every": 21}}})",
                "observers.region_stats.sample_every = 21: no sample between from = 4 and the end");
    // every 16 from t = 4 to 20: one sample, at t = 16
    BOOST_TEST(error_of(R"({"observers": {"region_stats": {"sample_every": 16}}})").empty());
    // a fit window too short for its blocks
    check_error(R"({"phases": {"discharge": {"time": 5, "fit_from": 4.9999}}})",
                "phases.discharge.fit_from = 4.9999: the fit window (from 4.9999 to 5) gives its 5 blocks");
    check_error(R"({"phases": {"discharge": {"time": 5, "fit_blocks": 50}}})",
                "phases.discharge.fit_blocks = 50: the fit window (from 2 to 5) gives its 50 blocks 0.06 time units each");
    BOOST_TEST(error_of(R"({"phases": {"discharge": {"time": 5, "fit_blocks": 6}}})").empty());  // 0.5 each
}
