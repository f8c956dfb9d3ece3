// The grainflow program end to end (apps/grainflow.cpp), run as a child
// process: a bad scene or command line exits 2 and writes nothing; a tiny
// scene writes every declared output, and its summary agrees with its own
// files; SIGINT during the discharge (and SIGTERM while settling) leaves a
// folder that `grainflow resume` finishes in the same state, bit for bit, as
// an uninterrupted run.
#define BOOST_TEST_MODULE app_run
#include <boost/test/unit_test.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include <grainflow/observe/flow_rate.hpp>

namespace fs = std::filesystem;

namespace {

const std::string program = GRAINFLOW_APP;                       // the built program
const std::string tiny = std::string(GRAINFLOW_TEST_SOURCE) + "/app/tiny.json";
const fs::path work = fs::path(GRAINFLOW_TEST_BINARY) / "app_runs";  // scratch, under build/

std::string slurp(const fs::path& p) {
    std::ifstream is(p, std::ios::binary);
    std::ostringstream ss;
    ss << is.rdbuf();
    return ss.str();
}

/// Starts the program with `args`, its stderr into `log`; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
    const pid_t pid = fork();
    if (pid == 0) {
        const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fd, STDERR_FILENO);
        const int null = ::open("/dev/null", O_WRONLY);
        dup2(null, STDOUT_FILENO);
        std::vector<char*> argv{const_cast<char*>(program.c_str())};
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        execv(program.c_str(), argv.data());
        _exit(127);
    }
    return pid;
}
int wait_for(pid_t pid) {
    int status = 0;
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 1000 + WTERMSIG(status);
}
int run(const std::vector<std::string>& args, const fs::path& log) { return wait_for(spawn(args, log)); }

/// A fresh scratch folder for one case.
fs::path scratch(const std::string& name) {
    const fs::path d = work / name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

/// The uninterrupted run of the tiny scene (once for every case that compares with it).
const fs::path& straight() {
    static const fs::path dir = [] {
        const fs::path d = scratch("straight");
        const int rc = run({"run", tiny, "--out", (d / "run").string()}, d / "log");
        BOOST_REQUIRE_MESSAGE(rc == 0, "the straight run failed (" << rc << "): " << slurp(d / "log"));
        return d / "run";
    }();
    return dir;
}

/// Waits until `p` exists (at most `seconds`).
bool appears(const fs::path& p, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!fs::exists(p)) {
        if (std::chrono::steady_clock::now() > end) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return true;
}

/// Waits until the run folder's summary.json (written whole at every
/// checkpoint, io/atomic_file.hpp) says the discharge has reached `steps`
/// (at most `seconds`): an event of the run, not a clock, so that a faster
/// or slower machine signals the run at the same point of it.
bool summary_reaches(const fs::path& summary, long steps, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    for (;;) {
        if (fs::exists(summary)) {
            const auto j = nlohmann::json::parse(slurp(summary), nullptr, false);
            if (!j.is_discarded() && j.contains("steps") && j["steps"].get<long>() >= steps) return true;
        }
        if (std::chrono::steady_clock::now() > end) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
}

/// Waits until the log holds `text` (at most `seconds`).
bool log_shows(const fs::path& log, const std::string& text, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (slurp(log).find(text) == std::string::npos) {
        if (std::chrono::steady_clock::now() > end) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return true;
}

/// The same end state: the final checkpoints byte for byte, and every result
/// (the summaries but for the wall times, the time series, the fields).
void check_same_as_straight(const fs::path& d) {
    const fs::path a = straight();
    BOOST_TEST((slurp(a / "checkpoint.ckpt") == slurp(d / "checkpoint.ckpt")));
    BOOST_TEST((slurp(a / "timeseries.csv") == slurp(d / "timeseries.csv")));
    BOOST_TEST((slurp(a / "discharge.csv") == slurp(d / "discharge.csv")));
    BOOST_TEST((slurp(a / "fields.csv") == slurp(d / "fields.csv")));
    auto sa = nlohmann::json::parse(slurp(a / "summary.json")), sb = nlohmann::json::parse(slurp(d / "summary.json"));
    BOOST_TEST(sa["flow_rate"]["total"]["Q"].get<double>() == sb["flow_rate"]["total"]["Q"].get<double>());
    BOOST_TEST((sa["flow_rate"] == sb["flow_rate"]));
    BOOST_TEST((sa["observers"] == sb["observers"]));
    BOOST_TEST(sb["complete"].get<bool>());
}

}  // namespace

// catches: a bad scene or command line that starts work or leaves a folder behind
BOOST_AUTO_TEST_CASE(bad_input_exits_2_and_writes_nothing) {
    const fs::path d = scratch("bad");
    std::ofstream(d / "bad.json") << R"({"particles": {"fil": "random"}})";
    BOOST_TEST(run({"run", (d / "bad.json").string(), "--out", (d / "out").string()}, d / "log") == 2);
    BOOST_TEST(!fs::exists(d / "out"));
    BOOST_TEST(slurp(d / "log").find("particles.fil: unknown key (did you mean 'fill'?)") != std::string::npos);
    BOOST_TEST(run({"validate", (d / "bad.json").string()}, d / "log") == 2);
    // malformed JSON (a missing comma): the file's line and column of the end
    // of the token the parser rejects ("threads" ends at line 3, column 11)
    std::ofstream(d / "broken.json") << "{\n  \"dt\": 1e-4\n  \"threads\": 1\n}";
    BOOST_TEST(run({"validate", (d / "broken.json").string()}, d / "log") == 2);
    BOOST_TEST(slurp(d / "log").find("broken.json:3:11: malformed JSON: syntax error while parsing object - unexpected string literal") != std::string::npos);
    // a folder that is not empty is not overwritten
    fs::create_directories(d / "full");
    std::ofstream(d / "full" / "keep.txt") << "x";
    BOOST_TEST(run({"run", tiny, "--out", (d / "full").string()}, d / "log") == 2);
    BOOST_TEST(slurp(d / "log").find("exists and is not an empty folder") != std::string::npos);
    BOOST_TEST(fs::exists(d / "full" / "keep.txt"));
    // the command line: a missing --out, an unknown option, a thread count out of range
    BOOST_TEST(run({"run", tiny}, d / "log") == 2);
    BOOST_TEST(run({"run", tiny, "--out", (d / "o").string(), "--fast"}, d / "log") == 2);
    BOOST_TEST(run({"run", tiny, "--out", (d / "o").string(), "--threads", "0"}, d / "log") == 2);
    BOOST_TEST(run({"resume", (d / "nothing").string()}, d / "log") == 2);
    BOOST_TEST(!fs::exists(d / "o"));
    BOOST_TEST(run({"validate", tiny}, d / "log") == 0);
}

// catches: an output missing or inconsistent with the others (Q in the
// summary not the fit of the events in discharge.csv, a time series of the
// wrong length, observers that sampled during the settling)
BOOST_AUTO_TEST_CASE(tiny_run_writes_every_output) {
    const fs::path& d = straight();
    for (const char* f : {"scene.json", "summary.json", "discharge.csv", "timeseries.csv", "fields.csv", "fields.vti",
                          "checkpoint.ckpt", "checkpoint.state"})
        BOOST_TEST_CONTEXT(f) { BOOST_TEST((fs::exists(d / f) && fs::file_size(d / f) > 0)); }
#if __has_include(<grainflow/io/dump.hpp>)
    for (int t = 0; t <= 6; ++t)  // dump_every 1 time unit = 10000 steps
        BOOST_TEST(fs::exists(d / "dumps" / ("dump." + std::to_string(10000 * t) + ".lammpstrj")));
#endif
    const auto s = nlohmann::json::parse(slurp(d / "summary.json"));
    BOOST_TEST(s["complete"].get<bool>());
    BOOST_TEST(s["grainflow"]["version"].get<std::string>() == "0.1.0");
    BOOST_TEST(!s["grainflow"]["git"].get<std::string>().empty());
    BOOST_TEST(s["time"].get<double>() == 6.0, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(s["steps"].get<long>() == 60000);
    BOOST_TEST(s["simulation"]["shape"].get<std::string>() == "mixture");
    BOOST_TEST(s["simulation"]["coarse_grain"].get<bool>());
    BOOST_TEST((s["scene"] == nlohmann::json::parse(slurp(d / "scene.json"))));
    BOOST_TEST(s["performance"]["body_steps"].get<double>() == 300.0 * 60000);

    // Q is the fit of discharge.csv's events over the window (the CSV holds 17 digits: the same doubles)
    std::ifstream csv(d / "discharge.csv");
    std::string line;
    std::getline(csv, line);
    BOOST_TEST(line == "time,body,kind,mass,orifice,x,y,vx,vy");
    std::vector<std::pair<double, double>> events;
    while (std::getline(csv, line)) {
        std::stringstream ss(line);
        std::vector<std::string> f;
        for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
        events.emplace_back(std::stod(f[0]), std::stod(f[3]));
    }
    const auto& total = s["flow_rate"]["total"];
    BOOST_TEST(events.size() > 10u);  // W = 10 in a silo 24 wide flows (14 bodies in the measured run)
    BOOST_TEST(total["events"].get<std::size_t>() <= events.size());
    const auto fit = grainflow::observe::fit_flow_rate(events, total["t_begin"].get<double>(),
                                                       total["t_end"].get<double>(), 5, 400, 2);
    BOOST_TEST(total["Q"].get<double>() == fit.rate);  // the same computation on the same doubles
    BOOST_TEST(total["block_error"].get<double>() == fit.block_error);
    BOOST_TEST(total["t_begin"].get<double>() == 2.0);  // the transient rule: max(2, 0.2 x 6)
    BOOST_TEST(s["flow_rate"]["orifices"].size() == 1u);
    BOOST_TEST(s["flow_rate"]["kinds"].contains("disc"));
    BOOST_TEST(s["flow_rate"]["kinds"].contains("dumbbell"));

    // the time series: t = 0, 0.1, ..., 6; its last row is the end of the run
    std::ifstream ts(d / "timeseries.csv");
    std::getline(ts, line);
    BOOST_TEST(line == "t,discharged_bodies,discharged_mass,kinetic_energy_per_body,running_Q");
    std::vector<std::string> rows;
    while (std::getline(ts, line)) rows.push_back(line);
    BOOST_TEST(rows.size() == 61u);
    std::stringstream last(rows.back());
    std::vector<std::string> f;
    for (std::string c; std::getline(last, c, ',');) f.push_back(c);
    BOOST_TEST(std::stod(f[0]) == 6.0, boost::test_tools::tolerance(1e-12));
    BOOST_TEST(std::stoul(f[1]) == events.size());
    BOOST_TEST(std::stod(f[4]) == total["Q"].get<double>());
    BOOST_TEST(rows.front().substr(0, 4) == "0,0,");  // nothing discharged at the opening; no Q yet

    // the observers sampled from t = 2 (the fit window's start) to 6 only:
    // region stats every 100 steps from step 20000 to 60000: 401 samples; the
    // coarse-graining every 500 steps: 81 frames
    const auto& o = s["observers"];
    BOOST_TEST(o["region_stats"]["samples"].get<long>() == 401);
    BOOST_TEST(o["order_parameter"]["samples"].get<long>() == 401);
    BOOST_TEST(o["coarse_grain"]["frames"].get<long>() == 81);
}

// catches: observer sums or the time series restarted (or counted twice) on
// resume, a checkpoint written mid-step, a SIGINT that leaves nothing to resume.
// The signal goes on an event of the run, not after a fixed wait (400 ms
// before, by which time this machine, loaded, had reached t = 3.1 of 6: a
// machine twice as fast would have finished first): the checkpoint at t = 4
// (the scene's checkpoint_every is 2: step 40000), seen in summary.json; the
// observers sample from t = 2 (their `from`, the fit window's start). The run
// looks at the signal at the end of every chunk (the time series' rows, every
// 0.1 time units, and the checkpoints), so it stops at t = 4 (a signal that
// lands while the checkpoint at t = 4 is written is seen at that chunk's end)
// or a little after, however fast the machine, with the observers' sums
// under way, the state resume must carry on. (Signalled at the t = 2
// checkpoint, a run that stopped at exactly t = 2 held one region sample:
// too little to show that the sums carry over.)
BOOST_AUTO_TEST_CASE(sigint_during_discharge_then_resume_equals_straight) {
    const fs::path d = scratch("sigint");
    const fs::path out = d / "run";
    const pid_t pid = spawn({"run", tiny, "--out", out.string()}, d / "log");
    BOOST_REQUIRE(appears(out / "checkpoint.state", 120));  // the opening's checkpoint (step 0 of the discharge)
    BOOST_REQUIRE(summary_reaches(out / "summary.json", 40000, 120));
    kill(pid, SIGINT);
    BOOST_TEST(wait_for(pid) == 130);
    const auto s = nlohmann::json::parse(slurp(out / "summary.json"));
    BOOST_TEST_MESSAGE("stopped at step " << s["steps"].get<long>() << " of 60000, "
                                          << s["observers"]["region_stats"]["samples"].get<long>()
                                          << " region samples");
    BOOST_TEST(!s["complete"].get<bool>());
    BOOST_TEST(s["steps"].get<long>() >= 40000);  // at or after the t = 4 checkpoint
    BOOST_TEST(s["steps"].get<long>() < 60000);
    BOOST_TEST(s["observers"]["region_stats"]["samples"].get<long>() >= 201);  // sums to carry over (t = 2 to 4, every 100 steps)
    BOOST_TEST(!fs::exists(out / "checkpoint.ckpt.next"));
    BOOST_TEST(run({"resume", out.string()}, d / "log2") == 0);
    BOOST_TEST(slurp(d / "log2").find("resuming") != std::string::npos);
    check_same_as_straight(out);
    // resuming a finished run changes nothing
    const std::string ckpt = slurp(out / "checkpoint.ckpt");
    BOOST_TEST(run({"resume", out.string()}, d / "log3") == 0);
    BOOST_TEST((slurp(out / "checkpoint.ckpt") == ckpt));
}

// catches: a stop while settling that leaves a folder resume cannot finish
BOOST_AUTO_TEST_CASE(sigterm_while_settling_then_resume_equals_straight) {
    const fs::path d = scratch("sigterm");
    const fs::path out = d / "run";
    const pid_t pid = spawn({"run", tiny, "--out", out.string()}, d / "log");
    BOOST_REQUIRE(appears(out / "scene.json", 60));  // written before the settling starts
    kill(pid, SIGTERM);
    BOOST_TEST(wait_for(pid) == 143);
    BOOST_TEST(!fs::exists(out / "checkpoint.state"));  // settling is not checkpointed: resume starts over
    BOOST_TEST(slurp(d / "log").find("while settling") != std::string::npos);
    BOOST_TEST(run({"resume", out.string()}, d / "log2") == 0);
    check_same_as_straight(out);
}

// ---- hostile input (issue 31) -------------------------------------------------------

namespace {
/// tests/app/tiny.json with `edit` applied to its JSON, written to `path`.
void tiny_with(const fs::path& path, const std::function<void(nlohmann::json&)>& edit) {
    auto j = nlohmann::json::parse(slurp(tiny));
    edit(j);
    std::ofstream(path) << j.dump(2);
}
}  // namespace

// catches: a second process on a run folder (two `resume`: one died with a
// raw "filesystem error: cannot rename"), and an empty --out (a raw
// filesystem error, exit 1)
BOOST_AUTO_TEST_CASE(a_run_folder_in_use_is_refused_naming_its_holder) {
    const fs::path d = scratch("locked");
    const fs::path out = d / "run";
    const pid_t pid = spawn({"run", tiny, "--out", out.string()}, d / "log");
    BOOST_REQUIRE(appears(out / "scene.json", 60));  // the lock is taken before scene.json is written
    BOOST_TEST(run({"resume", out.string()}, d / "log2") == 2);
    const std::string said = slurp(d / "log2");
    BOOST_TEST_INFO(said);
    BOOST_TEST(said.find("is in use by process " + std::to_string(pid) + " on ") != std::string::npos);
    BOOST_TEST(run({"run", tiny, "--out", out.string(), "--continue"}, d / "log3") == 2);
    BOOST_TEST(slurp(d / "log3").find("is in use by process " + std::to_string(pid)) != std::string::npos);
    kill(pid, SIGINT);
    BOOST_TEST(wait_for(pid) == 130);
    BOOST_TEST(!fs::exists(out / "grainflow.lock"));  // released on the way out
    BOOST_TEST(run({"run", tiny, "--out", ""}, d / "log4") == 2);
    BOOST_TEST(slurp(d / "log4").find("--out is \"\": name a folder") != std::string::npos);
}

// catches: a bed cache's .ckpt swapped for another seed's (its .json kept)
// loaded without complaint (or refused, leaving the run to the user); a bed
// saved before sum files no longer loading
BOOST_AUTO_TEST_CASE(a_bed_swapped_for_another_seeds_is_not_used) {
    const fs::path d = scratch("bed_swap");
    const fs::path beds = d / "beds";
    for (int seed : {3, 4})
        tiny_with(d / ("seed" + std::to_string(seed) + ".json"), [&](nlohmann::json& j) {
            j["particles"]["seed"] = seed;
            j["phases"]["settle"]["cache"] = beds.string();
        });
    BOOST_REQUIRE(run({"settle", (d / "seed3.json").string()}, d / "log3") == 0);
    BOOST_REQUIRE(run({"settle", (d / "seed4.json").string()}, d / "log4") == 0);
    fs::path bed3, bed4;
    for (const auto& e : fs::directory_iterator(beds)) {
        const std::string n = e.path().filename().string();
        if (e.path().extension() != ".ckpt") continue;
        (n.find("_seed3_") != std::string::npos ? bed3 : bed4) = e.path();
    }
    BOOST_REQUIRE(!bed3.empty());
    BOOST_REQUIRE(!bed4.empty());
    BOOST_TEST(fs::exists(fs::path(bed3).replace_extension(".sum")));
    // the same bed loads (its sum file checked)
    BOOST_TEST(run({"run", (d / "seed3.json").string(), "--out", (d / "ok").string()}, d / "log_ok") == 0);
    BOOST_TEST(slurp(d / "log_ok").find("loaded the settled bed " + bed3.string() + "\n") != std::string::npos);
    // seed 4's bed copied over seed 3's: never used; validate warns, run says why and settles seed 3's again
    const std::string good3 = slurp(bed3);
    fs::copy_file(bed4, bed3, fs::copy_options::overwrite_existing);
    BOOST_TEST(run({"validate", (d / "seed3.json").string()}, d / "log_v") == 0);
    BOOST_TEST(slurp(d / "log_v").find("warning: phases.settle.cache: the cached bed " + bed3.string() +
                                       " is not used: the bed '" + bed3.string() + "' is not the bed saved with") !=
               std::string::npos);
    BOOST_TEST(run({"run", (d / "seed3.json").string(), "--out", (d / "swapped").string()}, d / "log_s") == 0);
    const std::string said = slurp(d / "log_s");
    BOOST_TEST_INFO(said);
    BOOST_TEST(said.find("the cached bed " + bed3.string() + " is not used: the bed '" + bed3.string() +
                         "' is not the bed saved with") != std::string::npos);
    BOOST_TEST(said.find("; settling it again") != std::string::npos);
    BOOST_TEST(nlohmann::json::parse(slurp(d / "swapped" / "bed.json"))["source"].get<std::string>() == "settled");
    BOOST_TEST((slurp(bed3) == good3));  // seed 3's bed made again in its place, the same bytes
    // a bed saved before sum files (none beside it): loaded, and said to be unchecked
    fs::remove(fs::path(bed4).replace_extension(".sum"));
    BOOST_TEST(run({"run", (d / "seed4.json").string(), "--out", (d / "old").string()}, d / "log_old") == 0);
    BOOST_TEST(slurp(d / "log_old").find("(saved without a sum file: its bytes are not checked)") != std::string::npos);
}

// catches: a loose fill called settled (the threshold above its energy at
// the first check) discharged and saved to the bed cache as settled
BOOST_AUTO_TEST_CASE(a_bed_that_did_not_settle_is_not_cached) {
    const fs::path d = scratch("unsettled");
    // dt = fill_dt = 1e-6: no fall stage; the first check, after 5000 steps
    // (0.005 time units of fall from rest: v = 0.005, kinetic energy 1.25e-5
    // per body), is below the threshold 1e-3 with every body still in the air
    tiny_with(d / "scene.json", [&](nlohmann::json& j) {
        j["dt"] = 1e-6;
        j["phases"]["settle"]["fill_dt"] = 1e-6;
        j["phases"]["settle"]["cache"] = (d / "beds").string();
    });
    BOOST_TEST(run({"run", (d / "scene.json").string(), "--out", (d / "run").string()}, d / "log") == 1);
    const std::string said = slurp(d / "log");
    BOOST_TEST_INFO(said);
    BOOST_TEST(said.find("the bed did not settle: its bodies touch 0 others on average") != std::string::npos);
    BOOST_TEST(said.find("after 5000 steps") != std::string::npos);
    BOOST_TEST(said.find("not saved to the bed cache") != std::string::npos);
    std::size_t beds = 0;
    for (const auto& e : fs::directory_iterator(d / "beds")) beds += e.path().extension() == ".ckpt";
    BOOST_TEST(beds == 0u);
    BOOST_TEST(!fs::exists(d / "run" / "checkpoint.state"));  // nothing discharged
}

// catches: a placement of millions of bodies in silence that ignores SIGINT
// (N = 1e7 in a silo 20 wide: 70 s placing, SIGINT ignored for 56 s)
BOOST_AUTO_TEST_CASE(a_long_placement_shows_progress_and_stops_on_sigint) {
    const fs::path d = scratch("placement");
    // 3e6 discs across 20: about 20 s of placement (1e5 a second or more),
    // under a second of it between two looks at the signal (every 4096 bodies)
    std::ofstream(d / "scene.json") << R"({"geometry": {"half_width": 10, "W": 5}, "particles": {"N": 3000000, "X_db": 0},
        "phases": {"settle": {"cache": ""}}})";
    const pid_t pid = spawn({"run", (d / "scene.json").string(), "--out", (d / "out").string()}, d / "log");
    // on an event, not after a fixed wait (2.5 s before: a machine 8 times
    // faster would have placed them all): the progress line, which the
    // placement writes after 1 s of it
    BOOST_REQUIRE(log_shows(d / "log", " of 3000000 bodies placed", 60));
    const auto t0 = std::chrono::steady_clock::now();
    kill(pid, SIGINT);
    const int rc = wait_for(pid);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string said = slurp(d / "log");
    BOOST_TEST_INFO(said);
    BOOST_TEST(rc == 130);
    BOOST_TEST(took < 1.0);  // the issue's bound: a signal answered within a second
    BOOST_TEST(said.find("fill  t = 0.00") != std::string::npos);  // the progress line (after 1 s of placing)
    BOOST_TEST(said.find(" of 3000000 bodies placed") != std::string::npos);
    BOOST_TEST(said.find("stopped by signal 2 while placing the bodies") != std::string::npos);
    BOOST_TEST(!fs::exists(d / "out"));  // placed before anything is written
}

// catches: SIGHUP (a closed terminal) and SIGQUIT killing the run without a
// word (their default action) instead of stopping it as SIGTERM does
BOOST_AUTO_TEST_CASE(sighup_and_sigquit_stop_like_sigterm) {
    for (int sig : {SIGHUP, SIGQUIT}) {
        const fs::path d = scratch("signal" + std::to_string(sig));
        const fs::path out = d / "run";
        const pid_t pid = spawn({"run", tiny, "--out", out.string()}, d / "log");
        BOOST_REQUIRE(appears(out / "scene.json", 60));
        kill(pid, sig);
        BOOST_TEST(wait_for(pid) == 128 + sig);  // 129, 131
        BOOST_TEST(slurp(d / "log").find("stopped by signal " + std::to_string(sig)) != std::string::npos);
        BOOST_TEST(!fs::exists(out / "grainflow.lock"));
    }
}

// catches: a fit over a window with (almost) no events reported as a flow
// rate like any other (Q = 0 +- 1e-20, "no drift", exit 0)
BOOST_AUTO_TEST_CASE(a_fit_of_too_few_events_is_warned_about) {
    const fs::path d = scratch("few_events");
    // an orifice of 1.1 disc diameters (1.55): it clogs at once (8 blocks want 16 events)
    tiny_with(d / "scene.json", [&](nlohmann::json& j) {
        j["geometry"]["W"] = 1.55;
        j["phases"]["discharge"]["fit_blocks"] = 8;
        j["observers"] = nlohmann::json::object();
    });
    BOOST_TEST(run({"run", (d / "scene.json").string(), "--out", (d / "run").string()}, d / "log") == 0);
    const std::string said = slurp(d / "log");
    BOOST_TEST_INFO(said);
    const auto s = nlohmann::json::parse(slurp(d / "run" / "summary.json"));
    const auto events = s["flow_rate"]["total"]["events"].get<std::size_t>();
    BOOST_TEST(events < 16u);
    BOOST_TEST(said.find("grainflow: warning: only " + std::to_string(events) +
                         " discharge events in the fit window (t = 2 .. 6) for 8 blocks") != std::string::npos);
}
