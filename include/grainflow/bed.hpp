#pragma once
// Settled beds: settling a fill in chunks (so that a program can show
// progress and stop between chunks), and the cache of settled beds named by a
// hash of every input they depend on (pipeline.hpp uses both).
//
// Settling (docs/physics.md, "Filling"): the fall at the coarser fill step until the
// kinetic energy per body is below 10 x threshold (checked every 2500 steps,
// after at least one time unit), then the bed relaxed at the production step
// to the threshold (checked every 5000 steps). Each stage fails after
// max_time. Driving a Settler to its end gives the same bits as
// Simulation::run_until_settled with those arguments.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "error.hpp"
#include "fill.hpp"
#include "io/checkpoint.hpp"
#include "shape/shape.hpp"
#include "simulation.hpp"

namespace grainflow::bed {

struct SettleDef {
    double threshold = 1e-4;  ///< kinetic energy per body at the end [M g d]
    double fill_dt = 2e-4;    ///< time step of the fall; then the production step relaxes the bed
    double max_time = 400;    ///< each stage fails after this long [sqrt(d/g)]
    std::int64_t fall_check_every = 2500;
    std::int64_t check_every = 5000;

    void validate() const {
        require_positive("settle threshold", threshold);
        require_positive("settle fill_dt", fill_dt);
        require_positive("settle max_time", max_time);
        require(fall_check_every > 0 && check_every > 0, "settle check intervals must be > 0");
    }
};

/// Settles a simulation with closed orifices in chunks of one check interval.
template <class Sim>
class Settler {
public:
    enum class Stage { fall, relax, done };

    Settler(Sim& sim, const SettleDef& def) : sim_(sim), def_(def), production_dt_(sim.def().dt) {
        def_.validate();
        if (def_.fill_dt != production_dt_) {
            sim_.set_time_step(def_.fill_dt);
            begin(Stage::fall, 1.0);
        } else {
            begin(Stage::relax, 0.0);
        }
    }

    Stage stage() const { return stage_; }
    bool done() const { return stage_ == Stage::done; }
    /// Steps the next advance() takes.
    std::int64_t chunk() const { return stage_ == Stage::fall ? def_.fall_check_every : def_.check_every; }
    /// The energy the current stage settles to [M g d].
    double target() const { return stage_ == Stage::fall ? 10 * def_.threshold : def_.threshold; }
    std::int64_t steps() const { return steps_; }

    /// Up to `most` steps of the current check interval; at the interval's end
    /// the check. grainflow::error if the stage ran out of time. Any split of
    /// an interval gives the same bits (the check sees only whole intervals).
    void advance(std::int64_t most = std::numeric_limits<std::int64_t>::max()) {
        require(stage_ != Stage::done, "the bed is already settled");
        require(most > 0, "Settler::advance: steps must be > 0, got ", most);
        if (pending_ == 0) {
            if (sim_.time() >= t_end_)
                throw error(detail::cat("bed did not settle within max_time = ", def_.max_time,
                                        ": kinetic energy per body is ", sim_.kinetic_energy_per_body(),
                                        " M g d, threshold ", target()));
            pending_ = chunk();
        }
        const std::int64_t n = std::min(pending_, most);
        sim_.run(n);
        steps_ += n;
        pending_ -= n;
        if (pending_ > 0) return;
        if (sim_.time() < t_min_ || sim_.kinetic_energy_per_body() >= target()) return;
        if (stage_ == Stage::fall) {
            sim_.set_time_step(production_dt_);
            begin(Stage::relax, 0.0);
        } else {
            stage_ = Stage::done;
        }
    }

private:
    void begin(Stage s, double min_time) {
        stage_ = s;
        t_min_ = sim_.time() + min_time;
        t_end_ = sim_.time() + def_.max_time;
    }

    Sim& sim_;
    SettleDef def_;
    double production_dt_;
    Stage stage_ = Stage::fall;
    double t_min_ = 0, t_end_ = 0;
    std::int64_t steps_ = 0;
    std::int64_t pending_ = 0;  ///< steps left in the current check interval
};

/// Every input a settled bed depends on: the shape's bodies (every kind's
/// circles, mass and inertia), the law and its parameters, the closed silo
/// (its name, container and wall segments, which do not depend on the orifice
/// widths: one bed serves a sweep over W or L), the fill, the settling rule
/// and the run parameters. Two beds with equal inputs are the same bits.
template <class Shape, class Law, class Boundary>
nlohmann::json inputs(const SettleDef& settle, const Shape& shape, const Law& law, const Boundary& closed,
                      const SimulationDef& def, const fill::FillDef& fill) {
    using nlohmann::json;
    json kinds = json::array();
    for (int k = 0; k < max_kinds; ++k) {
        const auto kind = static_cast<BodyKind>(k);
        if (!shape.accepts(kind)) continue;
        const BodyGeometry g = shape.geometry(kind);
        json circles = json::array();
        for (int c = 0; c < g.n_circles; ++c) {
            const auto cc = static_cast<std::size_t>(c);
            circles.push_back({g.offset_x[cc], g.offset_y[cc], g.radius[cc]});
        }
        kinds.push_back(
            {{"kind", shape::kind_name(shape, kind)}, {"circles", circles}, {"mass", g.mass}, {"inertia", g.inertia}});
    }
    const auto& p = law.params;
    json walls = json::array();
    for (const auto& w : closed.segments()) walls.push_back({w.x0, w.y0, w.x1, w.y1, w.wall_id});
    const auto box = closed.container();
    json result = {
        {"bed_format", 1},
        {"checkpoint_format", std::string(1, io::magic[7])},  // a new format: a new bed, not an error
        {"shape", {{"name", Shape::name}, {"kinds", kinds}}},
        {"law",
         {{"name", Law::name},
          {"k_n", p.k_n},
          {"k_t", p.k_t},
          {"gamma_n", p.gamma_n},
          {"gamma_t", p.gamma_t},
          {"mu", p.mu},
          {"limit_damping", p.limit_damping}}},
        {"silo", {{"name", Boundary::name}, {"container", {box.x_min, box.x_max, box.y_min, box.y_max}}, {"walls", walls}}},
        {"fill",
         {{"method", fill::to_string(fill.method)},
          {"region", {fill.region.x_min, fill.region.x_max, fill.region.y_min, fill.region.y_max}},
          {"N", fill.count},
          {"X_db", fill.dumbbell_fraction},
          {"seed", fill.seed},
          {"gap", fill.method == fill::Method::lattice ? fill.gap : 0.0},
          {"clearance", fill.method == fill::Method::random ? fill.clearance : 0.0}}},
        {"settle", {{"threshold", settle.threshold}, {"fill_dt", settle.fill_dt}}},
        {"run", {{"dt", def.dt}, {"gravity", def.gravity}, {"skin", def.skin}, {"sort_bodies", def.sort_bodies}}}};
    // (only when given: the study's beds keep the names they had)
    if (!fill.kinds.empty()) {
        json shares = json::array();
        for (const auto& k : fill.kinds) shares.push_back({shape::kind_name(shape, k.kind), k.fraction});
        result["fill"]["kinds"] = shares;
    }
    if (!fill.sizes.mono()) {
        const char* names[] = {"mono", "uniform", "gaussian"};
        result["fill"]["sizes"] = {{"distribution", names[static_cast<int>(fill.sizes.kind)]},
                                   {"spread", fill.sizes.spread},
                                   {"cutoff", fill.sizes.cutoff}};
    }
    if (settle.fall_check_every != 2500 || settle.check_every != 5000)
        result["settle"]["check_every"] = {settle.fall_check_every, settle.check_every};
    return result;
}

/// The cached bed for these inputs: `<dir>/<silo>_N<N>_xdb<X>_<fill>_seed<s>_<hash>.ckpt`,
/// with the inputs beside it in a .json of the same name.
inline std::string path(const std::string& dir, const nlohmann::json& inputs) {
    char hash[17];
    std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(io::fnv1a64(inputs.dump())));
    const auto& f = inputs.at("fill");
    return (std::filesystem::path(dir) /
            detail::cat(inputs.at("silo").at("name").get<std::string>(), "_N", f.at("N").get<std::size_t>(), "_xdb",
                        f.at("X_db").get<double>(), '_', f.at("method").get<std::string>(), "_seed",
                        f.at("seed").get<std::uint64_t>(), '_', hash, ".ckpt"))
        .string();
}

/// The inputs file beside a bed: the same name with .json.
inline std::string inputs_path(const std::string& bed) { return bed.substr(0, bed.size() - 5) + ".json"; }

/// Whether `bed` exists with the inputs file beside it holding exactly
/// `inputs` (the name is a hash: the inputs are checked in full).
inline bool cached(const std::string& bed, const nlohmann::json& inputs) {
    if (bed.empty() || !std::filesystem::exists(bed)) return false;
    std::ifstream js(inputs_path(bed));
    nlohmann::json saved;
    if (js) saved = nlohmann::json::parse(js, nullptr, false);
    return saved == inputs;
}

/// The sum file beside a bed: the same name with .sum. It ties the .ckpt to
/// its inputs, as a run folder's checkpoint.state ties its .ckpt: the hash of
/// the inputs and the hash of the .ckpt's bytes, "grainflow-bed 1 <inputs>
/// <ckpt>" (hexadecimal fnv1a64). Beds saved before sum files have none.
inline std::string sum_path(const std::string& bed) { return bed.substr(0, bed.size() - 5) + ".sum"; }

/// A hash as 16 hexadecimal digits (the sum file's).
inline std::string hex64(std::uint64_t h) {
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
    return b;
}
/// The bytes of a file (a grainflow::error if it cannot be read).
inline std::string file_bytes(const std::string& path) {
    std::ifstream is(path, std::ios::binary);
    require(static_cast<bool>(is), "cannot read '", path, "'");
    std::ostringstream ss;
    ss << is.rdbuf();
    return ss.str();
}

/// Checks a cached bed (cached() true) against its sum file: a grainflow::error
/// naming the files when the .ckpt is not the one saved for these inputs (a
/// truncated or damaged file, said as io::check_file says it; a bed of another
/// seed copied over it). Returns false for a bed without a sum file (saved
/// before them: its .ckpt cannot be checked beyond its own checksum, which
/// Simulation::load checks).
inline bool verify(const std::string& bed, const nlohmann::json& inputs) {
    std::ifstream is(sum_path(bed));
    if (!is) return false;
    std::string magic, in, ck;
    int version = 0;
    is >> magic >> version >> in >> ck;
    require(magic == "grainflow-bed" && version == 1 && in.size() == 16 && ck.size() == 16, "'", sum_path(bed),
            "' is not a bed's sum file");
    require(in == hex64(io::fnv1a64(inputs.dump())), "the bed '", bed, "' was saved for other inputs than '",
            inputs_path(bed), "' holds (its sum file '", sum_path(bed), "' says so)");
    const std::string bytes = file_bytes(bed);
    io::check_file(bytes, bed);  // truncated, or damaged inside: its own header and checksum say so
    const std::string got = hex64(io::fnv1a64(bytes));
    require(ck == got, "the bed '", bed, "' is not the bed saved with '", inputs_path(bed), "' (its bytes hash to ",
            got, ", its sum file '", sum_path(bed), "' holds ", ck, ": another bed copied over it, or damaged)");
    return true;
}

/// Why the cached bed `bed` cannot be used for `inputs` ("" if it is whole, or
/// absent): an inputs file that does not hold these inputs, a sum file that
/// does not match (verify), or a bed without a sum file whose own header and
/// checksum fail (io::check_file).
inline std::string damage(const std::string& bed, const nlohmann::json& inputs) {
    if (!cached(bed, inputs))
        return std::filesystem::exists(bed) && std::filesystem::exists(inputs_path(bed))
                   ? "its inputs file '" + inputs_path(bed) + "' does not hold these inputs (damaged, or cut short)"
                   : std::string();
    try {
        if (!verify(bed, inputs)) io::check_file(file_bytes(bed), bed);
    } catch (const error& e) {
        return e.what();
    }
    return {};
}

/// Saves a settled bed and its inputs into the cache (each file written whole
/// or not at all): the sum file first, the inputs file last (cached() looks
/// for it), so that a stop between them leaves no bed that seems whole.
template <class Sim>
void save(const Sim& sim, const std::string& bed, const nlohmann::json& inputs) {
    std::filesystem::create_directories(std::filesystem::path(bed).parent_path());
    std::filesystem::remove(inputs_path(bed));  // (a bed of these inputs being replaced: not whole meanwhile)
    const std::string tmp = bed + ".next";
    sim.save(tmp);
    io::write_file_atomic(sum_path(bed), "grainflow-bed 1 " + hex64(io::fnv1a64(inputs.dump())) + " " +
                                             hex64(io::fnv1a64(file_bytes(tmp))) + "\n");
    std::filesystem::rename(tmp, bed);
    io::write_file_atomic(inputs_path(bed), inputs.dump(1) + "\n");
}

}  // namespace grainflow::bed
