// The grainflow program's report of a fallback to one thread (apps/run.hpp;
// docs/performance.md, "Threads on a shared machine"): the run is driven in
// this process, not spawned, so that the library's test hook
// (detail::force_phase_hook) can make thread 1 late and the step fall back.
// What it must do: say so on stderr, list the fallback in summary.json, keep
// it there over a resume (the run's state file, format GFRUN002), still read
// a state file of format 001 (the runs made before it), and end with the
// bits of a run on one thread.
#define BOOST_TEST_MODULE app_threads
#include <boost/test/unit_test.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "run.hpp"

namespace fs = std::filesystem;
namespace gf = grainflow;

namespace {

const std::string tiny = std::string(GRAINFLOW_TEST_SOURCE) + "/app/tiny.json";
const fs::path work = fs::path(GRAINFLOW_TEST_BINARY) / "app_threads";  // scratch, under build/

/// tests/app/tiny.json: 300 discs and dumbbells with the coarse-graining.
using TinyRun = app::Run<gf::shape::Mixture, gf::boundary::LateralOrifice, true>;

std::string slurp(const fs::path& p) {
    std::ifstream is(p, std::ios::binary);
    std::ostringstream ss;
    ss << is.rdbuf();
    return ss.str();
}

/// Thread 1 sleeps 1 ms in each force phase while `late` is on: the step's
/// force phase then takes 1 ms on 2 threads, against tens of microseconds of
/// work for one thread alone.
std::atomic<bool> late{false};
void late_thread_1(int thread) {
    if (thread == 1 && late.load(std::memory_order_relaxed)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

/// Drives a run in this process on `threads` threads, its stderr into `log`;
/// the exit status. Small loops split (8 circles a thread: the 300 bodies
/// run on 2 threads), thread 1 late when `late_thread`.
int drive(const fs::path& dir, bool resume, int threads, bool late_thread, const fs::path& log) {
    app::Request q;
    q.scene = gf::scene::read_file(resume ? (dir / "scene.json").string() : tiny);
    q.scene.threads = threads;
    q.dir = dir.string();
    q.resume = resume;
    gf::set_threads(threads);
    const std::size_t old_min = gf::detail::min_per_thread;
    gf::detail::min_per_thread = 8;
    gf::detail::force_phase_hook = late_thread_1;
    late = late_thread;
    std::fflush(stderr);
    const int saved = ::dup(STDERR_FILENO);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, STDERR_FILENO);
    ::close(fd);
    int rc = -1;
    try {
        rc = app::drive<TinyRun>(q);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "test: the run threw: %s\n", e.what());
    }
    std::fflush(stderr);
    ::dup2(saved, STDERR_FILENO);
    ::close(saved);
    late = false;
    gf::detail::force_phase_hook = nullptr;
    gf::detail::min_per_thread = old_min;
    gf::set_threads(1);
    return rc;
}

fs::path scratch(const std::string& name) {
    const fs::path d = work / name;
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

/// checkpoint.state rewritten in format 001, the thread events taken out:
/// what a run made before them left (apps/run.hpp, save_checkpoint: the
/// header of magic, size and sum, then the scene and checkpoint hashes, the
/// step, the finished flag, the wall time, the body-steps, the time series
/// of 5 doubles a row, the thread events of 7, the observers' states).
void make_state_001(const fs::path& p) {
    std::string f = slurp(p);
    BOOST_REQUIRE(f.compare(0, 8, "GFRUN002") == 0);
    std::string body = f.substr(24);
    std::size_t at = 8 + 8 + 8 + 1 + 8 + 8;
    std::uint64_t rows = 0, events = 0;
    std::memcpy(&rows, body.data() + at, 8);
    at += 8 + rows * 5 * 8;
    std::memcpy(&events, body.data() + at, 8);
    body.erase(at, 8 + events * 7 * 8);
    std::string out = "GFRUN001";
    gf::io::put(out, static_cast<std::uint64_t>(body.size()));
    gf::io::put(out, gf::io::fnv1a64(body));
    out += body;
    std::ofstream(p, std::ios::binary | std::ios::trunc) << out;
}

}  // namespace

// catches: a fallback that the program does not report (stderr, summary.json),
// one that changes the results, a resume that forgets the fallbacks before
// it, and a run state of format 001 (the study's runs so far) that no longer
// resumes
BOOST_AUTO_TEST_CASE(a_fallback_is_reported_kept_over_a_resume_and_changes_no_bit) {
    if (!gf::has_threads) return;
    const fs::path d = scratch("fallback");
    BOOST_REQUIRE(drive(d / "one", false, 1, false, d / "one.log") == 0);
    const int rc = drive(d / "two", false, 2, true, d / "two.log");
    const std::string log = slurp(d / "two.log");
    BOOST_REQUIRE_MESSAGE(rc == 0, "the run on 2 threads failed (" << rc << "): " << log);
    BOOST_TEST(log.find("grainflow: 2 threads ran slower than one would") != std::string::npos, log);
    BOOST_TEST(log.find("; one thread from t = ") != std::string::npos, log);
    BOOST_TEST(log.find("2 again after 60 s") != std::string::npos, log);

    auto s = nlohmann::json::parse(slurp(d / "two" / "summary.json"));
    const nlohmann::json perf = s["performance"];  // a copy: s is read again below
    BOOST_TEST(perf["threads"].get<int>() == 2);
    BOOST_TEST(perf["threads_used"].get<int>() == 1);
    // one fallback, no retry: the whole run takes seconds, the retry comes
    // after 60 s (ThreadFallback's default)
    BOOST_REQUIRE(perf["thread_events"].size() == 1u);
    const auto& e = perf["thread_events"][0];
    BOOST_TEST(e["from"].get<int>() == 2);
    BOOST_TEST(e["to"].get<int>() == 1);
    BOOST_TEST(e["ratio"].get<double>() > 1.0);  // slower than one thread, by definition of a fallback
    BOOST_TEST(e["retry_after"].get<double>() == 60.0);
    const std::string phase = e["phase"].get<std::string>();
    BOOST_TEST((phase == "settle" || phase == "discharge"), phase);
    BOOST_TEST(e["step"].get<long>() > 0);
    // the same bits as the run on one thread: the final checkpoints byte for byte
    BOOST_TEST((slurp(d / "two" / "checkpoint.ckpt") == slurp(d / "one" / "checkpoint.ckpt")));
    BOOST_TEST((s["flow_rate"] == nlohmann::json::parse(slurp(d / "one" / "summary.json"))["flow_rate"]));
    const auto one = nlohmann::json::parse(slurp(d / "one" / "summary.json"));
    BOOST_TEST(one["performance"]["threads_used"].get<int>() == 1);
    BOOST_TEST(one["performance"]["thread_events"].empty());

    // resuming the complete run rewrites its outputs: the fallback stays listed
    BOOST_REQUIRE(drive(d / "two", true, 2, false, d / "resume.log") == 0);
    s = nlohmann::json::parse(slurp(d / "two" / "summary.json"));
    BOOST_TEST((s["performance"]["thread_events"] == perf["thread_events"]));
    // a state of format 001 resumes, with no thread events to list
    make_state_001(d / "two" / "checkpoint.state");
    BOOST_REQUIRE(drive(d / "two", true, 1, false, d / "resume001.log") == 0);
    s = nlohmann::json::parse(slurp(d / "two" / "summary.json"));
    BOOST_TEST(s["performance"]["thread_events"].empty());
    BOOST_TEST((s["flow_rate"] == one["flow_rate"]));
}
