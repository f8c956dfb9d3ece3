// grainflow: silo discharges from a JSON scene (docs/scenes.md).
//
//   grainflow run SCENE.json --out DIR [--threads N]   fill, settle, discharge; outputs in DIR
//   grainflow resume DIR [--threads N]                 continue DIR from its checkpoint
//       (run, resume, settle: --no-thread-fallback keeps N threads where they
//       run slower than one, docs/performance.md "Threads on a shared machine")
//   grainflow run SCENE.json --out DIR --continue      the same, or skip DIR if it holds this scene's
//                                                      complete run, or resume it if it holds a partial one
//   grainflow run|resume ... --stop-at T               stop the discharge at t = T as a signal would (exit 0)
//   grainflow settle SCENE.json [--threads N]          fill and settle the scene's bed into its cache
//   grainflow validate SCENE.json                      check a scene, print it with its defaults
//   grainflow sweep SWEEP.json --out DIR               a sweep's scenes, manifest and Slurm script (sweep.hpp)
//   grainflow collect DIR... --out RESULTS             a sweep's results table, fits and report (collect.hpp)
//
// Exit status: 0 done; 1 a failure during the run; 2 a bad scene or command
// line, or a run folder or bed cache that cannot be used (nothing is
// written); 129, 130, 131 or 143 stopped by SIGHUP, SIGINT, SIGQUIT or SIGTERM
// after writing a checkpoint and every output so far (`grainflow resume DIR`).
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <CLI/CLI.hpp>

#include "collect.hpp"
#include "run.hpp"
#include "sweep.hpp"

namespace {

extern "C" void on_signal(int signo) { app::stop_signal = signo; }

/// The silo's compiled Simulation types (run_lateral.cpp, run_base_orifices.cpp, run_hopper.cpp).
int dispatch(const app::Request& q) {
    switch (q.scene.geometry.silo) {
        case grainflow::scene::Silo::lateral: return app::run_lateral(q);
        case grainflow::scene::Silo::base_orifices: return app::run_base_orifices(q);
        case grainflow::scene::Silo::hopper: return app::run_hopper(q);
    }
    return app::exit_failure;
}

}  // namespace

int main(int argc, char** argv) {
    namespace fs = std::filesystem;
    CLI::App cli{"grainflow: silo discharges of discs and dumbbells from a JSON scene (docs/scenes.md)"};
    cli.require_subcommand(1);
    std::string scene_path, out, dir;
    int threads = 0;
    double stop_at = 0;
    bool keep_going = false, no_fallback = false;
    const char* no_fallback_help =
        "keep the threads where they run slower than one would (another process on a core): by default the "
        "step falls back to one thread, with the same results";
    auto* run = cli.add_subcommand("run", "fill, settle and discharge a scene; write its outputs into --out");
    run->add_option("scene", scene_path, "the scene file (JSON)")->required();
    run->add_option("--out", out, "the run folder (new or empty)")->required();
    run->add_option("--threads", threads, "threads (overrides the scene's threads)")->check(CLI::Range(1, 1024));
    run->add_flag("--no-thread-fallback", no_fallback, no_fallback_help);
    run->add_flag("--continue", keep_going,
                  "if --out holds a run of this scene: skip it when complete, resume it otherwise (a sweep's step)");
    const char* stop_help = "stop the discharge at this time after the opening (sqrt(d/g), rounded to a step) as a "
                            "signal would: checkpoint and outputs written, exit 0; `grainflow resume DIR` continues";
    run->add_option("--stop-at", stop_at, stop_help)->check(CLI::PositiveNumber);
    auto* settle = cli.add_subcommand("settle", "fill and settle a scene's bed into its bed cache (phases.settle.cache)");
    settle->add_option("scene", scene_path, "the scene file (JSON)")->required();
    settle->add_option("--threads", threads, "threads (overrides the scene's threads)")->check(CLI::Range(1, 1024));
    settle->add_flag("--no-thread-fallback", no_fallback, no_fallback_help);
    auto* resume = cli.add_subcommand("resume", "continue a run folder from its checkpoint");
    resume->add_option("dir", dir, "the run folder")->required();
    resume->add_option("--threads", threads, "threads (overrides the scene's threads)")->check(CLI::Range(1, 1024));
    resume->add_flag("--no-thread-fallback", no_fallback, no_fallback_help);
    resume->add_option("--stop-at", stop_at, stop_help)->check(CLI::PositiveNumber);
    auto* validate = cli.add_subcommand("validate", "check a scene; print it with every default filled in");
    validate->add_option("scene", scene_path, "the scene file (JSON)")->required();
    app::SweepOptions so;
    std::string sweep_path;
    auto* sweep = cli.add_subcommand("sweep", "expand a sweep file into DIR: scenes, manifest.txt, slurm.sh (docs/sweeps.md)");
    sweep->add_option("sweep", sweep_path, "the sweep file (JSON)")->required();
    sweep->add_option("--out", so.out, "the sweep folder")->required();
    sweep->add_option("--threads", so.threads, "threads of each step in the manifest")->check(CLI::Range(1, 1024));
    sweep->add_option("--grainflow", so.grainflow, "the program the manifest calls (default: this one)");
    sweep->add_option("--slurm-limit", so.slurm_limit, "Slurm: at most this many runs at once (0: no limit)")
        ->check(CLI::Range(0, 100000));
    sweep->add_option("--slurm-time", so.slurm_time, "Slurm: each task's time limit")->check([](const std::string& t) {
        return std::regex_match(t, std::regex("([0-9]+-)?[0-9]{1,3}(:[0-9]{2}){0,2}")) ? std::string()
                                                                                        : "a Slurm time such as 24:00:00";
    });
    app::CollectOptions co;
    auto* collect = cli.add_subcommand("collect", "gather sweep folders' runs into a results table with the study's fits");
    collect->add_option("dirs", co.dirs, "the sweep folders")->required();
    collect->add_option("--out", co.out, "the results folder")->required();
    collect->add_option("--git", co.git, "the grainflow git hash the runs must have (default: the most common one)");
    collect->add_option("--fields-where", co.fields_where,
                        "KEY=VALUE: complete runs at these grid values keep their panel fields (e.g. particles.X_db=0.5)");
    try {
        cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = cli.exit(e);  // prints the help or the error
        return rc == 0 ? app::exit_ok : app::exit_usage;
    }

    if (*sweep) {
        try {
            const auto def = app::read_sweep(app::read_bytes(sweep_path), sweep_path);
            const auto points = app::expand_sweep(def);
            if (so.grainflow.empty()) {
                std::error_code ec;
                const auto self = fs::canonical("/proc/self/exe", ec);
                so.grainflow = ec ? fs::absolute(argv[0]).string() : self.string();
            }
            app::write_sweep(def, points, so);
            std::fprintf(stderr, "grainflow: %zu points of the sweep '%s' in %s (scenes/, manifest.txt, slurm.sh, sweep.json)\n",
                         points.size(), def.name.c_str(), so.out.c_str());
            return app::exit_ok;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "grainflow: %s\n", e.what());
            return app::exit_usage;
        }
    }
    if (*collect) {
        try {
            return app::collect(co);
        } catch (const grainflow::error& e) {
            std::fprintf(stderr, "grainflow: %s\n", e.what());
            return app::exit_usage;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "grainflow: collect: %s\n", e.what());
            return app::exit_failure;
        }
    }

    app::Request q;
    try {
        if (*resume) {
            q.dir = dir;
            q.resume = true;
            scene_path = (fs::path(dir) / "scene.json").string();
            if (!fs::is_directory(dir))
                throw grainflow::scene::SceneError("resume: '" + dir + "' is not a run folder");
        }
        q.scene = grainflow::scene::read_file(scene_path);
        q.validate_only = validate->parsed();
        q.stop_at = stop_at;  // the run is built and checked (run.hpp, drive), then printed
        if (*settle) {
            q.settle_only = true;
            if (q.scene.phases.cache.empty())
                throw grainflow::scene::SceneError("settle: " + scene_path +
                                                   " has no bed cache (phases.settle.cache is \"\"): nothing to keep");
        }
        if (*run && keep_going && fs::is_directory(out) && fs::exists(fs::path(out) / "scene.json")) {
            // a sweep's step run again: the folder must hold this very scene
            q.dir = out;
            const auto there = grainflow::scene::read_file((fs::path(out) / "scene.json").string());
            auto a = there.echo, b = q.scene.echo;  // a comment's wording is not the scene
            a.erase("$comment");
            b.erase("$comment");
            const auto patch = nlohmann::json::diff(a, b);
            if (!patch.empty())
                throw grainflow::scene::SceneError("--continue: " + out + " holds a run of another scene (" +
                                                   patch.at(0).at("path").get<std::string>() + " differs from " +
                                                   scene_path + ")");
            std::ifstream is(fs::path(out) / "summary.json");
            const auto summary = is ? nlohmann::json::parse(is, nullptr, false) : nlohmann::json();
            if (summary.is_object() && summary.value("complete", false)) {
                std::fprintf(stderr, "grainflow: %s is complete: skipped\n", out.c_str());
                return app::exit_ok;
            }
            q.resume = true;
        } else if (*run) {
            q.dir = out;
            if (fs::is_directory(out)) app::check_folder_free(out);
            if (fs::exists(out) && !fs::is_directory(out))
                throw grainflow::scene::SceneError("--out '" + out + "' is a file, not a folder: choose another --out");
            if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)))
                throw grainflow::scene::SceneError("--out '" + out + "' exists and is not an empty folder: " +
                                                   "continue it with `grainflow resume " + out +
                                                   "`, or choose another --out");
        }
        if (threads > 0) q.scene.threads = threads;
        grainflow::set_threads(q.scene.threads);
        q.thread_fallback = !no_fallback;
    } catch (const grainflow::error& e) {
        std::fprintf(stderr, "grainflow: %s\n", e.what());
        return app::exit_usage;
    } catch (const fs::filesystem_error& e) {  // --out or DIR under /proc, unreadable, ...
        std::fprintf(stderr, "grainflow: %s\n", e.what());
        return app::exit_usage;
    }

    for (int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT}) std::signal(s, on_signal);
    try {
        const int rc = dispatch(q);
        if (q.validate_only && rc == app::exit_ok) {
            // a full disk or a closed pipe: not a valid scene printed half
            std::printf("%s\n", q.scene.echo.dump(2).c_str());
            if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
                std::fprintf(stderr, "grainflow: cannot write the scene to the standard output: %s\n",
                             std::strerror(errno));
                return app::exit_failure;
            }
            std::fprintf(stderr, "grainflow: %s is a valid scene\n", scene_path.c_str());
        }
        return rc;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "\ngrainflow: %s\n", e.what());
        return app::exit_failure;
    }
}
