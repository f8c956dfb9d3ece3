#pragma once
// What a Simulation writes into a checkpoint, and how it reads one back
// (Simulation::scene_parameters, write_payload, read_payload): the payload's
// layout, field by field, and every check a load makes before it commits.
// The file around it (magic, size, checksum, the bounded Reader) is
// io/checkpoint.hpp; save() and load() are in simulation.hpp. Included at the
// end of simulation.hpp: these are member definitions of its class template.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "checkpoint.hpp"
#include "../simulation.hpp"  // (included from its end: a no-op then)

namespace grainflow {

/// What a checkpoint must agree on with the simulation that loads it, by
/// name: the run parameters the state depends on, the shape's geometry of
/// every kind it accepts, the law's parameters (laws that list them with
/// parameters()), and the boundary's container and wall segments.
template <class Shape, class Law, class Boundary, class... Observers>
std::vector<std::pair<std::string, double>> Simulation<Shape, Law, Boundary, Observers...>::scene_parameters(const Boundary& boundary) const {
    std::vector<std::pair<std::string, double>> p;
    p.emplace_back("dt", def_.dt);
    p.emplace_back("gravity", def_.gravity);
    p.emplace_back("skin", def_.skin);
    for (int k = 0; k < max_kinds; ++k) {
        const auto kind = static_cast<BodyKind>(k);
        if (!shape_.accepts(kind)) continue;
        const BodyGeometry& g = geometry_[static_cast<std::size_t>(k)];
        const std::string n = detail::cat("shape::", Shape::name, ' ', kind_name(kind), ' ');
        p.emplace_back(n + "mass", g.mass);
        p.emplace_back(n + "moment of inertia", g.inertia);
        p.emplace_back(n + "bounding radius", g.bounding_radius);
        p.emplace_back(n + "circles", g.n_circles);
        for (std::size_t c = 0; c < static_cast<std::size_t>(g.n_circles); ++c) {
            p.emplace_back(detail::cat(n, "circle ", c, " radius"), g.radius[c]);
            p.emplace_back(detail::cat(n, "circle ", c, " offset x"), g.offset_x[c]);
            p.emplace_back(detail::cat(n, "circle ", c, " offset y"), g.offset_y[c]);
        }
    }
    if constexpr (requires(const Law l) { l.parameters(); }) {
        for (const auto& [name, value] : law_.parameters())
            p.emplace_back(detail::cat("contact::", Law::name, ' ', name), static_cast<double>(value));
    }
    const boundary::Rect box = boundary.container();
    const std::string b = detail::cat("boundary::", Boundary::name, ' ');
    p.emplace_back(b + "container x_min", box.x_min);
    p.emplace_back(b + "container x_max", box.x_max);
    p.emplace_back(b + "container y_min", box.y_min);
    p.emplace_back(b + "container y_max", box.y_max);
    const auto& segs = boundary.segments();
    p.emplace_back(b + "wall segments", static_cast<double>(segs.size()));
    for (std::size_t s = 0; s < segs.size(); ++s) {
        const std::string w = detail::cat(b, "wall segment ", s, ' ');
        p.emplace_back(w + "x0", segs[s].x0);
        p.emplace_back(w + "y0", segs[s].y0);
        p.emplace_back(w + "x1", segs[s].x1);
        p.emplace_back(w + "y1", segs[s].y1);
        p.emplace_back(w + "wall id", segs[s].wall_id);
    }
    return p;
}

template <class Shape, class Law, class Boundary, class... Observers>
std::string Simulation<Shape, Law, Boundary, Observers...>::write_payload() const {
    std::string os;
    io::put_str(os, Shape::name);
    io::put_str(os, Law::name);
    io::put_str(os, Boundary::name);
    io::put(os, history_size);
    io::put(os, static_cast<std::uint8_t>(boundary_.is_open()));
    const auto params = scene_parameters(boundary_);
    io::put(os, static_cast<std::uint64_t>(params.size()));
    for (const auto& [name, value] : params) {
        io::put_str(os, name);
        io::put(os, value);
    }
    io::put(os, time_);
    io::put(os, step_);
    io::put(os, time_origin_);
    io::put(os, step_origin_);
    io::put(os, rebuilds_);
    io::put(os, reinserter_.rng().state());
    io::put(os, reinserter_.band_bottom());
    io::put(os, static_cast<std::uint8_t>(needs_rebuild_));
    Bodies& B = const_cast<Bodies&>(bodies_);
    for (auto* col : B.doubles()) io::put_vec(os, *col);
    io::put_vec(os, B.kind);
    io::put_vec(os, B.id);
    io::put_vec(os, ux_);
    io::put_vec(os, uy_);
    io::put_list(os, pairs_);
    io::put_list(os, walls_);
    io::put_vec(os, ref_x_);
    io::put_vec(os, ref_y_);
    io::put_vec(os, erased_ids_);
    io::put_vec(os, discharges_);
    return os;
}

/// Reads a payload into this object, a copy of the simulation being
/// loaded (load() commits it only if everything here passes).
template <class Shape, class Law, class Boundary, class... Observers>
void Simulation<Shape, Law, Boundary, Observers...>::read_payload(io::Reader& r) {
    const std::string& path = r.path;
    const std::string s = r.get_str(), l = r.get_str(), bd = r.get_str();
    require(s == Shape::name, "checkpoint '", path, "' holds shape '", s, "', this simulation uses '", Shape::name,
            "'");
    require(l == Law::name, "checkpoint '", path, "' holds contact law '", l, "', this simulation uses '",
            Law::name, "'");
    require(bd == Boundary::name, "checkpoint '", path, "' holds boundary '", bd, "', this simulation uses '",
            Boundary::name, "'");
    int hs = 0;
    r.get(hs);
    require(hs == history_size, "checkpoint '", path, "' has ", hs, " history values per contact, expected ",
            history_size);
    std::uint8_t open = 0, rebuild = 0;
    r.get(open);
    require(!(!open && boundary_.is_open()), "checkpoint '", path,
            "' has closed orifices but this simulation's are open");
    if (open && !boundary_.is_open()) boundary_.open();
    // the scene, by name: every difference is an error naming both values
    const auto mine = scene_parameters(boundary_);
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
    r.get(time_);
    r.get(step_);
    r.get(time_origin_);
    r.get(step_origin_);
    r.get(rebuilds_);
    require(std::isfinite(time_) && std::isfinite(time_origin_) && step_ >= 0 && step_origin_ >= 0 &&
                step_origin_ <= step_ && rebuilds_ >= 0,
            "checkpoint '", path, "' has an invalid clock: t = ", time_, ", step ", step_);
    std::array<std::uint64_t, 4> rs{};
    r.get(rs);
    reinserter_.rng().set_state(rs);
    double band_bottom = 0;
    r.get(band_bottom);
    require(std::isfinite(band_bottom), "checkpoint '", path, "' has reinsertion band bottom ", band_bottom);
    reinserter_.set_band_bottom(band_bottom);
    r.get(rebuild);
    Bodies& B = bodies_;
    for (auto* col : B.doubles()) r.get_vec(*col);
    r.get_vec(B.kind);
    r.get_vec(B.id);
    r.get_vec(ux_);
    r.get_vec(uy_);
    const std::size_t n = B.x.size();
    require(n > 0 && n <= max_bodies, "checkpoint '", path, "' holds ", n, " bodies");
    for (auto* col : B.doubles()) require(col->size() == n, "checkpoint '", path, "' has inconsistent body arrays");
    require(B.kind.size() == n && B.id.size() == n && ux_.size() == n && uy_.size() == n, "checkpoint '", path,
            "' has inconsistent body arrays");
    std::vector<bool> seen(n, false);
    for (std::size_t b = 0; b < n; ++b) {
        require(B.kind[b] >= 0 && B.kind[b] < max_kinds && shape_.accepts(static_cast<BodyKind>(B.kind[b])),
                "checkpoint '", path, "' holds a body kind that shape::", Shape::name, " does not hold");
        require(B.id[b] >= 0 && static_cast<std::size_t>(B.id[b]) < n && !seen[static_cast<std::size_t>(B.id[b])],
                "checkpoint '", path, "' has body ids that are not 0..", n - 1, " each once");
        seen[static_cast<std::size_t>(B.id[b])] = true;
        const BodyGeometry& g = geometry_[static_cast<std::size_t>(B.kind[b])];
        // a body is its kind's geometry at some scale s (1 but for polydisperse
        // one-circle bodies): radius base s, mass M s^2, inertia I s^4
        const double base = base_radius(g), sc = B.radius[b] / base;
        const bool of_kind = std::isfinite(sc) && sc >= 0.1 * (1 - 1e-12) && sc <= 10 * (1 + 1e-12) &&
                             (one_circle || sc == 1.0) &&
                             std::fabs(B.mass[b] - g.mass * (sc * sc)) <= 1e-12 * B.mass[b] &&
                             std::fabs(B.inertia[b] - g.inertia * ((sc * sc) * (sc * sc))) <= 1e-12 * B.inertia[b];
        require(of_kind, "checkpoint '", path, "' has body ", B.id[b], " with a mass or size not of its kind");
    }
    for (auto* col : B.doubles())
        for (double v : *col) require(std::isfinite(v), "checkpoint '", path, "' has a non-finite body value");
    B.first_circle.resize(n);
    B.n_circles.resize(n);
    layout_circles();
    set_kind_sizes();
    io::get_list(r, pairs_);
    io::get_list(r, walls_);
    if (r.format == 4) {  // wall keys were circle key * 8 + wall id (wall ids below 8)
        for (auto& key : walls_.key)
            key = geometry::wall_key(static_cast<std::int64_t>(key / 8), static_cast<int>(key % 8));
    }
    r.get_vec(ref_x_);
    r.get_vec(ref_y_);
    r.get_vec(erased_ids_);
    r.get_vec(discharges_);
    needs_rebuild_ = rebuild != 0;
    const std::size_t nc = circles().n;
    require(ref_x_.size() == nc && ref_y_.size() == nc, "checkpoint '", path,
            "' has inconsistent reference positions");
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        const auto a = static_cast<std::size_t>(pairs_.a[k]), b = static_cast<std::size_t>(pairs_.b[k]);
        require(pairs_.a[k] >= 0 && pairs_.b[k] >= 0 && a < nc && b < nc, "checkpoint '", path,
                "' has a contact with a circle out of range");
        require(ckey_[a] < ckey_[b] && pairs_.key[k] == pair_key(ckey_[a], ckey_[b]), "checkpoint '", path,
                "' has a contact not keyed and oriented by its circles' keys");
    }
    update_pair_constants();
    // (saved between an opening and the next step, a wall list still holds
    // the closed walls' segment indices; the rebuild due carries it by key)
    const auto& segs = boundary_.segments();
    for (std::size_t k = 0; k < walls_.size(); ++k) {
        const auto a = static_cast<std::size_t>(walls_.a[k]), seg = static_cast<std::size_t>(walls_.b[k]);
        require(
            walls_.a[k] >= 0 && walls_.b[k] >= 0 && a < nc &&
                (needs_rebuild_ || (seg < segs.size() && walls_.key[k] == wall_key(ckey_[a], segs[seg].wall_id))),
            "checkpoint '", path, "' has a wall contact out of range");
        // the step's threads scatter the wall list by circle ranges (make_split)
        require(k == 0 || walls_.a[k - 1] <= walls_.a[k], "checkpoint '", path,
                "' has a wall list out of circle order (entry ", k, ")");
    }
    plan_.ranges = 0;  // the scatter's thread split is made for the loaded list at the next forces
    split_.ranges = 0;  // and the step's split, from equal shares
    require(std::is_sorted(erased_ids_.begin(), erased_ids_.end()), "checkpoint '", path,
            "' has unsorted erased ids");
    for (const DischargeEvent& e : discharges_)
        require(std::isfinite(e.time) && std::isfinite(e.mass) && (e.kind >= 0 && e.kind < max_kinds), "checkpoint '",
                path, "' has an invalid discharge event (t = ", e.time, ")");
    check_time_step();
    // observers as constructed, then the checkpoint's events: none counted twice
    observers_ = initial_observers_;
    std::apply(
        [&](auto&... obs) {
            for (const DischargeEvent& e : discharges_) (notify_discharge(obs, e), ...);
        },
        observers_);
}

}  // namespace grainflow
