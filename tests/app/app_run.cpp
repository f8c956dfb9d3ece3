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
// resume, a checkpoint written mid-step, a SIGINT that leaves nothing to resume
BOOST_AUTO_TEST_CASE(sigint_during_discharge_then_resume_equals_straight) {
    const fs::path d = scratch("sigint");
    const fs::path out = d / "run";
    const pid_t pid = spawn({"run", tiny, "--out", out.string()}, d / "log");
    // the opening's checkpoint (step 0 of the discharge), then a moment of discharge
    BOOST_REQUIRE(appears(out / "checkpoint.state", 120));
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    kill(pid, SIGINT);
    BOOST_TEST(wait_for(pid) == 130);
    const auto s = nlohmann::json::parse(slurp(out / "summary.json"));
    BOOST_TEST(!s["complete"].get<bool>());
    BOOST_TEST(s["steps"].get<long>() < 60000);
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
