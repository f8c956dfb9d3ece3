#pragma once
// Each section of a scene file read and checked (scene.hpp, docs/scenes.md):
// geometry, particles, contact, phases, observers (the regions of a region
// observer, the study's and the user's), outputs. Every message starts with
// the key path of the value at fault.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "definition.hpp"
#include "json_reader.hpp"
#include "memory.hpp"

namespace grainflow::scene {

namespace detail {

/// The user's rectangles of a region observer: [{"name", "x0", "x1", "y0", "y1", "bins", "axis"}].
/// `first` regions (the study's) come before them: a name already taken is refused.
inline std::vector<observe::Region> user_regions(Obj& o, const std::vector<observe::Region>& first = {}) {
    std::vector<observe::Region> out;
    const nlohmann::json* v = o.raw("regions");
    nlohmann::json echo = nlohmann::json::array();
    if (v) {
        if (!v->is_array()) Obj::fail(o.at("regions"), "expected an array of rectangles, got " + type_name(*v));
        if (v->size() > 10000)  // (validate_regions compares every pair of names)
            Obj::fail(o.at("regions"), grainflow::detail::cat("= an array of ", v->size(), " rectangles: at most 10000"));
        for (std::size_t k = 0; k < v->size(); ++k) {
            nlohmann::json e;
            Obj r(&(*v)[k], grainflow::detail::cat(o.at("regions"), '[', k, ']'), e);
            observe::Region reg;
            reg.name = r.string("name", grainflow::detail::cat("region", k));
            if (reg.name.empty()) Obj::fail(r.at("name"), "= \"\": a region needs a name (its key in summary.json)");
            reg.x0 = r.number("x0", 0);
            reg.x1 = r.number("x1", 0);
            reg.y0 = r.number("y0", 0);
            reg.y1 = r.number("y1", 0);
            for (const char* c : {"x0", "x1", "y0", "y1"})
                if (!r.has(c)) Obj::fail(r.at(c), "missing (a rectangle needs x0, x1, y0 and y1)");
            if (reg.x1 <= reg.x0) Obj::fail(r.at("x1"), grainflow::detail::cat("= ", reg.x1, ": must exceed x0 = ", reg.x0));
            if (reg.y1 <= reg.y0) Obj::fail(r.at("y1"), grainflow::detail::cat("= ", reg.y1, ": must exceed y0 = ", reg.y0));
            reg.profile.axis = r.choice("axis", "y", {"x", "y"}) == "x" ? observe::Axis::x : observe::Axis::y;
            reg.profile.bins = static_cast<int>(r.integer("bins", 10, 1, 100000));
            reg.profile.origin = r.number("origin", 0);
            reg.profile.scale = r.number("scale", 1, positive());
            r.finish();
            for (std::size_t i = 0; i < first.size(); ++i)
                if (first[i].name == reg.name)
                    Obj::fail(r.at("name"), grainflow::detail::cat("= \"", reg.name, "\": the name of the study's region ",
                                                                   first[i].name, " (set study_regions false, or rename it)"));
            for (std::size_t i = 0; i < out.size(); ++i)
                if (out[i].name == reg.name)
                    Obj::fail(r.at("name"), grainflow::detail::cat("= \"", reg.name, "\": the name of ", o.at("regions"), '[',
                                                                   i, "] (each region's name is its key in summary.json)"));
            out.push_back(reg);
            echo.push_back(e);
        }
    }
    o.echo()["regions"] = echo;
    return out;
}

inline nlohmann::json region_json(const observe::Region& r) {
    return {{"name", r.name}, {"x0", r.x0}, {"x1", r.x1}, {"y0", r.y0}, {"y1", r.y1},
            {"axis", std::string(observe::to_string(r.profile.axis))}, {"bins", r.profile.bins},
            {"origin", r.profile.origin}, {"scale", r.profile.scale}};
}


}  // namespace detail

// ---- reading ----------------------------------------------------------------------

namespace detail {

/// An interval below dt (a relative 1e-9 below it: the same double written
/// another way): steps() would round [dt/2, dt) up to one step.
inline bool shorter_than_a_step(const Scene& sc, double t) { return t < sc.dt * (1 - 1e-9); }

/// The samples an observer takes every `every` from `from` to the end of the
/// discharge: the multiples of steps(every) in [max(1, steps(from)), steps(time)].
inline std::int64_t samples_in(const Scene& sc, double every, double from) {
    const std::int64_t e = std::max<std::int64_t>(1, sc.steps(every));
    const std::int64_t first = std::max<std::int64_t>(1, sc.steps(from)), last = sc.steps(sc.phases.discharge_time);
    return last < first ? 0 : last / e - (first + e - 1) / e + 1;
}

/// A rectangle of an observer that does not meet the silo's interior
/// [-half_width, half_width] x [0, wall_height] sees no body: an error.
/// An observer's `from` and `sample_every` (read from o): from before the end of
/// the discharge, sample_every at least one step, and at least one `sample`
/// ("sample", "frame") in between (`missing`: what the run would then lack).
inline void check_sampling(const Scene& sc, const Obj& o, double every, double from, std::string_view sample,
                           std::string_view missing) {
    if (from >= sc.phases.discharge_time)
        Obj::fail(o.at("from"), cat("= ", from, ": must be before the end of the discharge (phases.discharge.time = ",
                                    sc.phases.discharge_time, ")"));
    if (shorter_than_a_step(sc, every))
        Obj::fail(o.at("sample_every"), cat("= ", every, ": shorter than one time step (dt = ", sc.dt, ")"));
    if (samples_in(sc, every, from) < 1)
        Obj::fail(o.at("sample_every"), cat("= ", every, ": no ", sample, " between from = ", from,
                                            " and the end of the discharge (phases.discharge.time = ",
                                            sc.phases.discharge_time, ")", missing));
}

inline void inside_the_silo(const Scene& sc, const std::string& what, double x0, double x1, double y0, double y1) {
    const double hw = sc.geometry.half_width, top = sc.geometry.wall_height;
    if (x1 <= -hw || x0 >= hw || y1 <= 0 || y0 >= top)
        throw error(cat(what, " (x ", x0, " to ", x1, ", y ", y0, " to ", y1, ") lies outside the silo (x ", -hw, " to ",
                        hw, ", y 0 to ", top, "): it sees no body"));
}

inline void read_geometry(Obj o, Scene& sc) {
    Geometry& g = sc.geometry;
    const std::string silo = o.choice("silo", "lateral", {"lateral", "base_orifices", "hopper"});
    g.silo = silo == "lateral" ? Silo::lateral : silo == "base_orifices" ? Silo::base_orifices : Silo::hopper;
    // the study's silos as defaults: lateral W 25 in +-50, two orifices W 20 L 10 in +-75
    const double hw = g.silo == Silo::lateral ? 50 : g.silo == Silo::base_orifices ? 75 : 20;
    const double W = g.silo == Silo::lateral ? 25 : g.silo == Silo::base_orifices ? 20 : 8;
    g.half_width = o.number("half_width", hw, positive());
    g.W = o.number("W", W, positive());
    g.wall_height = o.number_or_auto("wall_height", 0, positive(), g.wall_height_given);
    if (g.silo == Silo::lateral) {
        g.bottom = o.number("bottom", 3.5, non_negative());
        g.right_wall = o.choice("side", "right", {"left", "right"}) == "right";
    }
    if (g.silo == Silo::base_orifices) {
        g.L = o.number("L", 10, non_negative());
        if (0.5 * g.L + g.W > g.half_width)
            Obj::fail(o.at("W"), cat("= ", g.W, " with L = ", g.L, ": the orifices [-L/2 - W, -L/2] and [L/2, L/2 + W] "
                                     "reach x = +-", 0.5 * g.L + g.W, ", wider than the base (half_width = ",
                                     g.half_width, ")"));
    }
    if (g.silo == Silo::hopper) {
        g.half_angle = o.number("half_angle", 30, {0, 90, true, true});
        if (g.W >= 2 * g.half_width)
            Obj::fail(o.at("W"), cat("= ", g.W, ": the orifice is not narrower than the hopper (2 half_width = ",
                                     2 * g.half_width, ")"));
    }
    o.finish();
}

inline void read_particles(Obj o, Scene& sc) {
    Particles& p = sc.particles;
    p.N = static_cast<std::size_t>(o.integer("N", 15000, 1, 10000000));
    p.X_db = o.number("X_db", 0.5, {0, 1});
    p.seed = static_cast<std::uint64_t>(o.integer("seed", 1, 1, std::int64_t{1} << 53));
    p.fill = o.choice("fill", "random", {"random", "lattice"}) == "random" ? fill::Method::random
                                                                           : fill::Method::lattice;
    p.fill_phi = o.number("fill_phi", fill::default_area_fraction, {0, fill::max_area_fraction, true, false});
    Obj s = o.object("sizes");
    const std::string dist = s.choice("distribution", "mono", {"mono", "uniform", "gaussian"});
    p.sizes.kind = dist == "mono"      ? fill::SizeDistribution::Kind::mono
                   : dist == "uniform" ? fill::SizeDistribution::Kind::uniform
                                       : fill::SizeDistribution::Kind::gaussian;
    p.sizes.spread = s.number("spread", 0, non_negative());
    p.sizes.cutoff = s.number("cutoff", 2, {fill::SizeDistribution::min_cutoff, std::numeric_limits<double>::infinity()});
    // a key that the distribution does not use is a mistake, not a default
    if (dist == "mono" && p.sizes.spread != 0)
        Obj::fail(s.at("spread"), cat("= ", p.sizes.spread, ": particles.sizes.distribution is \"mono\" (every body "
                                      "of scale 1): a spread needs \"uniform\" or \"gaussian\""));
    if (dist != "gaussian" && p.sizes.cutoff != 2)  // (the echo holds the default 2 for every distribution)
        Obj::fail(s.at("cutoff"), cat("= ", p.sizes.cutoff, ": only a \"gaussian\" distribution has a cutoff "
                                      "(particles.sizes.distribution is \"", dist, "\")"));
    s.finish();
    // the smallest scale at least 0.1 (SizeDistribution::validate), said with the keys that make it
    if (dist == "uniform" && 1 - p.sizes.spread < 0.1)
        Obj::fail(s.at("spread"), cat("= ", p.sizes.spread, ": the smallest scale 1 - spread = ", 1 - p.sizes.spread,
                                      " is below 0.1"));
    if (dist == "gaussian" && 1 - p.sizes.cutoff * p.sizes.spread < 0.1)
        Obj::fail(s.at("spread"), cat("= ", p.sizes.spread, " with cutoff = ", p.sizes.cutoff,
                                      ": the smallest scale 1 - cutoff spread = ", 1 - p.sizes.cutoff * p.sizes.spread,
                                      " is below 0.1"));
    at_path(s.path(), [&] { p.sizes.validate(); });
    if (!p.sizes.mono() && p.X_db > 0)
        Obj::fail(s.at("distribution"), cat("= \"", dist, "\": polydisperse fills are of discs only (one-circle "
                                            "bodies); particles.X_db is ", p.X_db));
    if (!p.sizes.mono() && p.fill == fill::Method::lattice)
        Obj::fail(s.at("distribution"), cat("= \"", dist, "\": polydisperse fills need particles.fill = \"random\""));
    const std::string inertia = o.choice("dumbbell_inertia", "2d", {"2d", "lammps_spheres"});
    p.dumbbell_inertia = inertia == "2d" ? shape::DumbbellInertia::plane : shape::DumbbellInertia::spheres;
    if (p.X_db == 0 && inertia != "2d")
        Obj::fail(o.at("dumbbell_inertia"), cat("= \"", inertia, "\": the scene has no dumbbells (particles.X_db is 0)"));
    o.finish();
}

inline void read_contact(Obj o, Scene& sc) {
    o.choice("law", "hertz_history", {"hertz_history"});
    contact::HistoryParams& p = sc.law;
    p.k_n = o.number("k_n", p.k_n, positive());
    p.k_t = o.number("k_t", p.k_t, non_negative());
    p.gamma_n = o.number("gamma_n", p.gamma_n, non_negative());
    p.gamma_t = o.number("gamma_t", p.gamma_t, non_negative());
    p.mu = o.number("mu", p.mu, non_negative());
    p.limit_damping = o.boolean("limit_damping", p.limit_damping);
    o.finish();
}

inline void read_phases(Obj o, Scene& sc) {
    Phases& ph = sc.phases;
    {
        Obj s = o.object("settle");
        // at most 1e-2 M g d: the fall ends at 10 x threshold, and above 0.1 M g d
        // (the energy of a fall of 0.1 d) bodies still falling pass for settled
        ph.settle_threshold = s.number("threshold", 1e-4, {0, 1e-2, true, false});
        ph.fill_dt = s.number("fill_dt", 2e-4, {0, 1e-2, true, false});
        ph.settle_max_time = s.number("max_time", 400, positive());
        ph.cache = s.string("cache", "runs/beds");
        s.finish();
    }
    {
        Obj d = o.object("discharge");
        ph.discharge_time = d.number("time", 20, {5, 1e6});
        bool given = false;
        ph.fit_from = d.number_or_auto("fit_from", -1, non_negative(), given);
        if (given && ph.fit_from >= ph.discharge_time)
            Obj::fail(d.at("fit_from"), cat("= ", ph.fit_from, ": must be before the end of the discharge "
                                            "(phases.discharge.time = ", ph.discharge_time, ")"));
        ph.fit_blocks = static_cast<int>(d.integer("fit_blocks", 5, 2, 50));
        // each block of the fit window at least half a time unit (the time a
        // body takes to fall 1/8 d from rest): a flowing orifice puts events
        // in it; 50 blocks over 0.01 fit noise (Q = -7e-24)
        const double from = given ? ph.fit_from : std::max(2.0, 0.2 * ph.discharge_time);
        if ((ph.discharge_time - from) / ph.fit_blocks < 0.5)
            Obj::fail(d.at(given ? "fit_from" : "fit_blocks"),
                      cat("= ", given ? ph.fit_from : ph.fit_blocks, ": the fit window (from ", from, " to ",
                          ph.discharge_time, ") gives its ", ph.fit_blocks, " blocks ",
                          (ph.discharge_time - from) / ph.fit_blocks,
                          " time units each, fewer than 0.5: too short to hold discharge events (an earlier "
                          "fit_from, fewer fit_blocks or a longer phases.discharge.time)"));
        ph.drift_sigmas = d.number("drift_sigmas", 2, positive());
        Obj r = d.object("reinsertion");
        ph.reinsertion.speed_factor = r.number("speed_factor", 0, non_negative());
        ph.reinsertion.gap = r.number("gap", 2, non_negative());
        ph.reinsertion.band_height = r.number("band_height", 4, positive());
        r.finish();
        d.finish();
    }
    o.finish();
    // the region and field observers start where the flow-rate fit does (the transient skipped)
    ph.observe_from = ph.fit_from >= 0 ? ph.fit_from : std::max(2.0, 0.2 * ph.discharge_time);
}

/// The regions of a region observer: the study's for the silo (when asked) and the user's.
template <class Study>
void read_region_observer(Obj& o, Scene& sc, RegionObserver& ro, bool study_default, Study study) {
    ro.enabled = true;
    const bool use_study = o.boolean("study_regions", study_default);
    ro.regions.clear();
    if (use_study) {
        if (sc.geometry.silo == Silo::hopper)
            Obj::fail(o.at("study_regions"), "= true: the study defines no regions for a hopper (give regions)");
        ro.regions = at_path(o.at("study_regions") + " = true", study);
    }
    const std::size_t n_study = ro.regions.size();
    for (auto& r : user_regions(o, ro.regions)) ro.regions.push_back(r);
    if (ro.regions.empty())
        Obj::fail(o.at("regions"), "= []: no regions (study_regions is false): give regions or set study_regions");
    at_path(o.path(), [&] { observe::validate_regions(ro.regions, "regions"); });
    ro.sample_every = o.number("sample_every", 0.01, positive());
    ro.from = o.number("from", sc.phases.observe_from, non_negative());
    check_sampling(sc, o, ro.sample_every, ro.from, "sample", "");
    for (std::size_t k = 0; k < ro.regions.size(); ++k) {
        const auto& r = ro.regions[k];
        at_path(k < n_study ? o.at("study_regions") + " = true" : cat(o.at("regions"), '[', k - n_study, ']'),
                [&] { inside_the_silo(sc, "region '" + r.name + "'", r.x0, r.x1, r.y0, r.y1); });
    }
    // the echo lists every region, the study's resolved: read again, it is the same scene
    nlohmann::json all = nlohmann::json::array();
    for (const auto& r : ro.regions) all.push_back(region_json(r));
    o.echo()["study_regions"] = false;
    o.echo()["regions"] = all;
}

inline void read_observers(Obj o, Scene& sc) {
    Observers& ob = sc.observers;
    const Geometry& g = sc.geometry;
    auto study = [&g](bool order) {
        return [&g, order]() -> std::vector<observe::Region> {
            if (g.silo == Silo::lateral) {
                const boundary::LateralOrifice silo(lateral_def(g));
                return order ? observe::order_parameter_regions(silo) : observe::study_regions(silo);
            }
            if (order) throw error("the study's order-parameter regions (A, B, C) are of the lateral silo");
            return observe::study_regions(boundary::BaseOrifices(base_def(g)));
        };
    };
    if (o.has("region_stats")) {
        Obj rs = o.object("region_stats");
        read_region_observer(rs, sc, ob.region_stats, g.silo != Silo::hopper, study(false));
        rs.finish();
    } else {
        o.raw("region_stats");
    }
    if (o.has("order_parameter")) {
        if (sc.particles.X_db == 0)
            Obj::fail(o.at("order_parameter"), "the order parameter is of dumbbells; particles.X_db is 0");
        Obj op = o.object("order_parameter");
        read_region_observer(op, sc, ob.order_parameter, g.silo == Silo::lateral, study(true));
        const std::string d = op.choice("director", "flow", {"flow", "mean_flow", "fixed", "nematic"});
        ob.director = d == "flow"        ? observe::Director::flow
                      : d == "mean_flow" ? observe::Director::mean_flow
                      : d == "fixed"     ? observe::Director::fixed
                                         : observe::Director::nematic;
        op.finish();
    } else {
        o.raw("order_parameter");
    }
    if (o.has("coarse_grain")) {
        Obj c = o.object("coarse_grain");
        ob.coarse_grain = true;
        observe::CoarseGrainDef d = g.silo == Silo::base_orifices ? observe::CoarseGrainDef::two_orifice_study()
                                                                  : observe::CoarseGrainDef::lateral_study();
        const bool study_silo = (g.silo == Silo::lateral && g.half_width == 50 && g.right_wall) ||
                                (g.silo == Silo::base_orifices && g.half_width == 75);
        if (!study_silo) {  // the grid across the silo, 1.5 from the walls, up to the lower 40 % of the loose fill
            d.x0 = -g.half_width + 1.5;
            d.x1 = g.half_width - 1.5;
            d.y0 = 1.5;
            d.y1 = std::max(d.y0 + 1, std::min(148.5, std::floor(0.4 * sc.particles.loose_height) + 0.5));
        }
        d.x0 = c.number("x0", d.x0);
        d.x1 = c.number("x1", d.x1);
        d.y0 = c.number("y0", d.y0);
        d.y1 = c.number("y1", d.y1);
        d.spacing = c.number("spacing", d.spacing, positive());
        d.width = c.number("width", d.width, positive());
        d.cut = c.number("cut", d.cut, {0, 6, true, false});
        d.phi_min = c.number("phi_min", d.phi_min, {0, 0.999});
        d.contact_stress = c.boolean("contact_stress", d.contact_stress);
        ob.cg_sample_every = c.number("sample_every", 0.01, positive());
        ob.cg_from = c.number("from", sc.phases.observe_from, non_negative());
        check_sampling(sc, c, ob.cg_sample_every, ob.cg_from, "frame", ": no fields");
        d.sample_every = sc.steps(ob.cg_sample_every);
        if (d.x1 <= d.x0) Obj::fail(c.at("x1"), cat("= ", d.x1, ": must exceed x0 = ", d.x0));
        if (d.y1 <= d.y0) Obj::fail(c.at("y1"), cat("= ", d.y1, ": must exceed y0 = ", d.y0));
        at_path(c.path(), [&] { inside_the_silo(sc, "the grid", d.x0, d.x1, d.y0, d.y1); });
        // a kernel narrower than half the spacing sees a body between the grid's
        // points at below exp(-2) of its peak (1e-9: at none); one wider than
        // the silo's half width spreads every body over the whole silo (phi -> 0)
        if (d.width < 0.5 * d.spacing)
            Obj::fail(c.at("width"), cat("= ", d.width, ": narrower than half the grid spacing (spacing = ", d.spacing,
                                         "): bodies between the points are not seen"));
        if (d.width > g.half_width)
            Obj::fail(c.at("width"), cat("= ", d.width, ": wider than the silo's half width (geometry.half_width = ",
                                         g.half_width, "): every field is a blur of the whole silo"));
        // the grid's memory before the probe allocates it (spacing 0.0028: 9.7e7 points, 33 GB)
        check_memory(sc, &d);
        at_path(c.path(), [&] { observe::CoarseGrain probe(observe::CoarseGrainDef{d}); (void)probe; });
        ob.cg = d;
        c.finish();
    } else {
        o.raw("coarse_grain");
    }
    o.finish();
}

inline void read_outputs(Obj o, Scene& sc) {
    Outputs& out = sc.outputs;
    out.discharge_csv = o.boolean("discharge_csv", true);
    out.timeseries_every = o.number("timeseries_every", 0.1, positive());
    out.dump_every = o.number("dump_every", 0, non_negative());
    out.checkpoint_every = o.number("checkpoint_every", 10, non_negative());
    out.fields = o.boolean("fields", true);
    for (const auto& [key, t] : {std::pair<const char*, double>{"timeseries_every", out.timeseries_every},
                                 {"dump_every", out.dump_every}, {"checkpoint_every", out.checkpoint_every}})
        if (t > 0 && shorter_than_a_step(sc, t))
            Obj::fail(o.at(key), cat("= ", t, ": shorter than one time step (dt = ", sc.dt, ")"));
    o.finish();
}


}  // namespace detail

}  // namespace grainflow::scene
