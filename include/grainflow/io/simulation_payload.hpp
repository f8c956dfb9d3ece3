#pragma once
// What a Simulation's checkpoint holds, and how it is read back: the
// payload's layout, field by field, and every check a load makes before it
// commits, as free functions of the parts of the state it holds (the clock,
// the reinsertion stream, the bodies, the contact lists, the discharge
// events). The file around it (magic, size, checksum, the bounded Reader) is
// io/checkpoint.hpp; save() and load() are in simulation.hpp, which includes
// this file (and this file not it).
//
// The payload (format 5) starts with the scene: shape, law and boundary names,
// history size, the orifices' state, and the named scene parameters (dt,
// gravity, skin, the shape's geometry per kind, the law's parameters, the
// container and the wall segments at the time of saving), then the state: the
// clock, the rebuild count, the reinsertion stream and band, whether a rebuild
// is due, the body columns and axes, the pair and wall lists with their
// histories, the reference positions of the skin check, the erased ids and
// the discharge events. Format 4 differs only in the wall contact keys
// (circle key * 8 + wall id) and is read, its keys converted; formats 2 and 3
// are not read.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "../error.hpp"
#include "../observe/observer.hpp"
#include "../reinsertion.hpp"
#include "../shape/shape.hpp"
#include "../simulation/body_store.hpp"
#include "../simulation/clock.hpp"
#include "../simulation/def.hpp"
#include "../simulation/neighbor_manager.hpp"
#include "../simulation/scene_checks.hpp"
#include "checkpoint.hpp"

namespace grainflow::io {

/// Relative tolerance of a checkpoint's body against its kind at its scale
/// (radius, mass, inertia): round-off of a few operations is ~1e-16.
inline constexpr double checkpoint_scale_tolerance = 1e-12;

/// What a checkpoint must agree on with the simulation that loads it, by
/// name: the run parameters the state depends on, the shape's geometry of
/// every kind it accepts, the law's parameters (laws that list them with
/// parameters()), and the boundary's container and wall segments.
template <class Shape, class Law, class Boundary, bool OneCircle>
std::vector<std::pair<std::string, double>> scene_parameters(const SimulationDef& def, const Shape& shape,
                                                             const BodyStore<OneCircle>& store, const Law& law,
                                                             const Boundary& boundary) {
    std::vector<std::pair<std::string, double>> p;
    p.emplace_back("dt", def.dt);
    p.emplace_back("gravity", def.gravity);
    p.emplace_back("skin", def.skin);
    for (int k = 0; k < max_kinds; ++k) {
        const auto kind = static_cast<BodyKind>(k);
        if (!shape.accepts(kind)) continue;
        const BodyGeometry& g = store.geometry[static_cast<std::size_t>(k)];
        const std::string n = grainflow::detail::cat("shape::", Shape::name, ' ', shape::kind_name(shape, kind), ' ');
        p.emplace_back(n + "mass", g.mass);
        p.emplace_back(n + "moment of inertia", g.inertia);
        p.emplace_back(n + "bounding radius", g.bounding_radius);
        p.emplace_back(n + "circles", g.n_circles);
        for (std::size_t c = 0; c < static_cast<std::size_t>(g.n_circles); ++c) {
            p.emplace_back(grainflow::detail::cat(n, "circle ", c, " radius"), g.radius[c]);
            p.emplace_back(grainflow::detail::cat(n, "circle ", c, " offset x"), g.offset_x[c]);
            p.emplace_back(grainflow::detail::cat(n, "circle ", c, " offset y"), g.offset_y[c]);
        }
    }
    if constexpr (requires(const Law l) { l.parameters(); }) {
        for (const auto& [name, value] : law.parameters())
            p.emplace_back(grainflow::detail::cat("contact::", Law::name, ' ', name), static_cast<double>(value));
    }
    const boundary::Rect box = boundary.container();
    const std::string b = grainflow::detail::cat("boundary::", Boundary::name, ' ');
    p.emplace_back(b + "container x_min", box.x_min);
    p.emplace_back(b + "container x_max", box.x_max);
    p.emplace_back(b + "container y_min", box.y_min);
    p.emplace_back(b + "container y_max", box.y_max);
    const auto& segs = boundary.segments();
    p.emplace_back(b + "wall segments", static_cast<double>(segs.size()));
    for (std::size_t s = 0; s < segs.size(); ++s) {
        const std::string w = grainflow::detail::cat(b, "wall segment ", s, ' ');
        p.emplace_back(w + "x0", segs[s].x0);
        p.emplace_back(w + "y0", segs[s].y0);
        p.emplace_back(w + "x1", segs[s].x1);
        p.emplace_back(w + "y1", segs[s].y1);
        p.emplace_back(w + "wall id", segs[s].wall_id);
    }
    return p;
}

/// The payload of a checkpoint: the scene (names, history size, the orifices'
/// state, the scene parameters), then the state.
template <class Shape, class Law, class Boundary, bool OneCircle, int H>
std::string write_payload(const SimulationDef& def, const Shape& shape, const Law& law, const Boundary& boundary,
                          const Clock& clock, const Reinserter& reinserter, const BodyStore<OneCircle>& store,
                          const NeighborManager<H>& lists, const std::vector<DischargeEvent>& events) {
    std::string os;
    io::put_str(os, Shape::name);
    io::put_str(os, Law::name);
    io::put_str(os, Boundary::name);
    io::put(os, H);
    io::put(os, static_cast<std::uint8_t>(boundary.is_open()));
    const auto params = scene_parameters(def, shape, store, law, boundary);
    io::put(os, static_cast<std::uint64_t>(params.size()));
    for (const auto& [name, value] : params) {
        io::put_str(os, name);
        io::put(os, value);
    }
    io::put(os, clock.time);
    io::put(os, clock.step);
    io::put(os, clock.time_origin);
    io::put(os, clock.step_origin);
    io::put(os, lists.rebuilds);
    io::put(os, reinserter.rng().state());
    io::put(os, reinserter.band_bottom());
    io::put(os, static_cast<std::uint8_t>(lists.needs_rebuild));
    Bodies& B = const_cast<Bodies&>(store.bodies);  // doubles() lists the columns of a mutable Bodies
    for (auto* col : B.doubles()) io::put_vec(os, *col);
    io::put_vec(os, B.kind);
    io::put_vec(os, B.id);
    io::put_vec(os, store.axis_x);
    io::put_vec(os, store.axis_y);
    io::put_list(os, lists.pairs);
    io::put_list(os, lists.walls);
    io::put_vec(os, lists.ref_x);
    io::put_vec(os, lists.ref_y);
    io::put_vec(os, lists.erased_ids);
    io::put_vec(os, events);
    return os;
}

/// Reads a payload into the parts of a copy of the simulation being loaded
/// (load() commits it only if everything here passes): the boundary opened if
/// the checkpoint's orifices were, the clock, the reinsertion stream and band,
/// the bodies (their circles laid out and the kinds' sizes set), the contact
/// lists with their histories and per-pair constants, the discharge events.
template <class Shape, class Law, class Boundary, bool OneCircle, int H>
void read_payload(Reader& r, const SimulationDef& def, const Shape& shape, const Law& law, Boundary& boundary,
                  Clock& clock, Reinserter& reinserter, BodyStore<OneCircle>& store, NeighborManager<H>& lists,
                  std::vector<DischargeEvent>& events) {
    constexpr bool one_circle = OneCircle;
    const std::string& path = r.path;
    const std::string s = r.get_str(), l = r.get_str(), bd = r.get_str();
    require(s == Shape::name, "checkpoint '", path, "' holds shape '", s, "', this simulation uses '", Shape::name,
            "'");
    require(l == Law::name, "checkpoint '", path, "' holds contact law '", l, "', this simulation uses '", Law::name,
            "'");
    require(bd == Boundary::name, "checkpoint '", path, "' holds boundary '", bd, "', this simulation uses '",
            Boundary::name, "'");
    int hs = 0;
    r.get(hs);
    require(hs == H, "checkpoint '", path, "' has ", hs, " history values per contact, expected ", H);
    std::uint8_t open = 0, rebuild = 0;
    r.get(open);
    require(!(!open && boundary.is_open()), "checkpoint '", path,
            "' has closed orifices but this simulation's are open");
    if (open && !boundary.is_open()) boundary.open();
    // the scene, by name: every difference is an error naming both values
    const auto mine = scene_parameters(def, shape, store, law, boundary);
    std::uint64_t np = 0;
    r.get(np);
    require(np <= r.left / 16, "checkpoint '", path, "' is corrupt: ", np, " scene parameters");
    for (std::uint64_t k = 0; k < np; ++k) {
        const std::string name = r.get_str();
        double value = 0;
        r.get(value);
        require(k < mine.size() && name == mine[k].first, "checkpoint '", path,
                "' was written for another scene: its parameter ", k, " is '", name, "', this simulation's is '",
                k < mine.size() ? mine[k].first : std::string("(none)"), "'");
        require(value == mine[k].second, "checkpoint '", path, "' was written with ", name, " = ", value,
                ", this simulation has ", name, " = ", mine[k].second);
    }
    require(np == mine.size(), "checkpoint '", path, "' was written for another scene: it has ", np,
            " scene parameters, this simulation ", mine.size(), " (the first missing: '",
            mine[std::min<std::size_t>(np, mine.size() - 1)].first, "')");
    r.get(clock.time);
    r.get(clock.step);
    r.get(clock.time_origin);
    r.get(clock.step_origin);
    r.get(lists.rebuilds);
    require(std::isfinite(clock.time) && std::isfinite(clock.time_origin) && clock.step >= 0 &&
                clock.step_origin >= 0 && clock.step_origin <= clock.step && lists.rebuilds >= 0,
            "checkpoint '", path, "' has an invalid clock: t = ", clock.time, ", step ", clock.step);
    std::array<std::uint64_t, 4> rs{};
    r.get(rs);
    reinserter.rng().set_state(rs);
    double band_bottom = 0;
    r.get(band_bottom);
    require(std::isfinite(band_bottom), "checkpoint '", path, "' has reinsertion band bottom ", band_bottom);
    reinserter.set_band_bottom(band_bottom);
    r.get(rebuild);
    Bodies& B = store.bodies;
    for (auto* col : B.doubles()) r.get_vec(*col);
    r.get_vec(B.kind);
    r.get_vec(B.id);
    r.get_vec(store.axis_x);
    r.get_vec(store.axis_y);
    const std::size_t n = B.x.size();
    require(n > 0 && n <= grainflow::detail::max_bodies, "checkpoint '", path, "' holds ", n, " bodies");
    for (auto* col : B.doubles()) require(col->size() == n, "checkpoint '", path, "' has inconsistent body arrays");
    require(B.kind.size() == n && B.id.size() == n && store.axis_x.size() == n && store.axis_y.size() == n,
            "checkpoint '", path, "' has inconsistent body arrays");
    std::vector<bool> seen(n, false);
    for (std::size_t b = 0; b < n; ++b) {
        require(B.kind[b] >= 0 && B.kind[b] < max_kinds && shape.accepts(static_cast<BodyKind>(B.kind[b])),
                "checkpoint '", path, "' holds a body kind that shape::", Shape::name, " does not hold");
        require(B.id[b] >= 0 && static_cast<std::size_t>(B.id[b]) < n && !seen[static_cast<std::size_t>(B.id[b])],
                "checkpoint '", path, "' has body ids that are not 0..", n - 1, " each once");
        seen[static_cast<std::size_t>(B.id[b])] = true;
        const BodyGeometry& g = store.geometry[static_cast<std::size_t>(B.kind[b])];
        // a body is its kind's geometry at some scale s (1 but for polydisperse
        // one-circle bodies): radius base s, mass M s^2, inertia I s^4
        const double base = BodyStore<OneCircle>::base_radius(g), sc = B.radius[b] / base;
        // (sc is a quotient of two stored doubles and the mass and inertia were
        // computed from the scale given, so they agree to a few roundings:
        // checkpoint_scale_tolerance, far above that and far below any other kind)
        const double tol = checkpoint_scale_tolerance;
        const bool of_kind = std::isfinite(sc) && sc >= min_body_scale * (1 - tol) &&
                             sc <= max_body_scale * (1 + tol) && (one_circle || sc == 1.0) &&
                             std::fabs(B.mass[b] - g.mass * (sc * sc)) <= tol * B.mass[b] &&
                             std::fabs(B.inertia[b] - g.inertia * ((sc * sc) * (sc * sc))) <= tol * B.inertia[b];
        require(of_kind, "checkpoint '", path, "' has body ", B.id[b], " with a mass or size not of its kind");
    }
    for (auto* col : B.doubles())
        for (double v : *col) require(std::isfinite(v), "checkpoint '", path, "' has a non-finite body value");
    B.first_circle.resize(n);
    B.n_circles.resize(n);
    store.layout_circles();
    store.set_kind_sizes();
    io::get_list(r, lists.pairs);
    io::get_list(r, lists.walls);
    if (r.format == 4) {  // wall keys were circle key * 8 + wall id (wall ids below 8)
        for (auto& key : lists.walls.key)
            key = geometry::wall_key(static_cast<std::int64_t>(key / 8), static_cast<int>(key % 8));
    }
    r.get_vec(lists.ref_x);
    r.get_vec(lists.ref_y);
    r.get_vec(lists.erased_ids);
    r.get_vec(events);
    lists.needs_rebuild = rebuild != 0;
    const std::size_t nc = store.circle_count();
    require(lists.ref_x.size() == nc && lists.ref_y.size() == nc, "checkpoint '", path,
            "' has inconsistent reference positions");
    for (std::size_t k = 0; k < lists.pairs.size(); ++k) {
        const auto a = static_cast<std::size_t>(lists.pairs.a[k]), b = static_cast<std::size_t>(lists.pairs.b[k]);
        require(lists.pairs.a[k] >= 0 && lists.pairs.b[k] >= 0 && a < nc && b < nc, "checkpoint '", path,
                "' has a contact with a circle out of range");
        require(store.circle_keys[a] < store.circle_keys[b] &&
                    lists.pairs.key[k] == pair_key(store.circle_keys[a], store.circle_keys[b]),
                "checkpoint '", path, "' has a contact not keyed and oriented by its circles' keys");
    }
    lists.update_pair_constants(store.view(), store.sizes.uniform);
    // (saved between an opening and the next step, a wall list still holds
    // the closed walls' segment indices; the rebuild due carries it by key)
    const auto& segs = boundary.segments();
    for (std::size_t k = 0; k < lists.walls.size(); ++k) {
        const auto a = static_cast<std::size_t>(lists.walls.a[k]), seg = static_cast<std::size_t>(lists.walls.b[k]);
        require(lists.walls.a[k] >= 0 && lists.walls.b[k] >= 0 && a < nc &&
                    (lists.needs_rebuild ||
                     (seg < segs.size() &&
                      lists.walls.key[k] == geometry::wall_key(store.circle_keys[a], segs[seg].wall_id))),
                "checkpoint '", path, "' has a wall contact out of range");
        // the step's threads scatter the wall list by circle ranges (make_split)
        require(k == 0 || lists.walls.a[k - 1] <= lists.walls.a[k], "checkpoint '", path,
                "' has a wall list out of circle order (entry ", k, ")");
    }
    require(std::is_sorted(lists.erased_ids.begin(), lists.erased_ids.end()), "checkpoint '", path,
            "' has unsorted erased ids");
    for (const DischargeEvent& e : events)
        require(std::isfinite(e.time) && std::isfinite(e.mass) && (e.kind >= 0 && e.kind < max_kinds), "checkpoint '",
                path, "' has an invalid discharge event (t = ", e.time, ")");
}

}  // namespace grainflow::io
