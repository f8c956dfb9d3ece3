#pragma once
// Contact records: one record per listed contact, circle pairs and circle-wall
// contacts alike, read through a read-only view (Simulation::contacts()).
//
// What is stored and what is derived. The force loops (one kernel for pairs
// and walls, detail::contact_response) write, per listed contact, only what the
// next step needs anyway or costs nothing more: the force on `a` and n x F_t,
// in the contact list's columns (out_fx, out_fy, out_nxft), and the history.
// Everything else of a record (normal, overlap, contact point, branch vectors,
// normal and tangential force) is computed here, when an observer asks, from
// those columns and the positions of the same instant: a run without observers
// pays nothing. The normal is recomputed with the kernel's own expressions
// (r / sqrt(r . r)), so it is the kernel's to the bit; F_t . t is the stored
// n x F_t exactly; the normal force F . n equals the law's to rounding.
//
// A record's key is its two stable ids, never a packed integer: the stable
// keys of circle a and circle b (a is the one with the smaller key), or of
// circle a and the wall id of the segment. It does not depend on slots, which
// every rebuild reorders.
#include <array>
#include <cmath>
#include <compare>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "../geometry/segment.hpp"
#include "../neighbor/verlet_list.hpp"
#include "../state.hpp"

namespace grainflow {

/// Stable key of a contact: circle key a, and circle key b or the wall id.
struct ContactKey {
    std::int64_t a = 0;  ///< stable key of circle a (of a pair: the smaller key)
    std::int64_t b = 0;  ///< stable key of circle b, or the wall id (wall == true)
    bool wall = false;
    friend bool operator==(const ContactKey&, const ContactKey&) = default;
    friend auto operator<=>(const ContactKey&, const ContactKey&) = default;
};

/// One contact at the instant of the last force evaluation. Vectors are in the
/// world frame; `n` points from the partner to circle a; the force is the one
/// on a's body (the partner gets -F). Units as in state.hpp.
struct ContactRecord {
    ContactKey key;
    std::int64_t body_a = 0;  ///< stable id of a's body
    std::int64_t body_b = -1; ///< stable id of b's body; -1 for a wall
    bool touching = false;    ///< overlap > 0 (a listed candidate that does not touch has zero force)
    double nx = 0, ny = 0;    ///< unit normal, partner -> a
    double overlap = 0;       ///< R_a + R_b - |r| (wall: R_a - |r|) [d]; < 0: the gap
    double px = 0, py = 0;    ///< contact point: on the line of centres, mid-overlap [d]
    double branch_ax = 0, branch_ay = 0;  ///< contact point - centre of mass of a's body [d]
    double branch_bx = 0, branch_by = 0;  ///< contact point - centre of mass of b's body (wall: - its closest point) [d]
    double fn = 0;            ///< normal force on a, F . n (> 0 repulsive)
    double ft = 0;            ///< tangential force on a, F . t with t = (-ny, nx)
    double fx = 0, fy = 0;    ///< force on a = fn n + ft t
};

/// Read-only view of the contact records of a simulation: the listed pair
/// contacts first (indices [0, pair_count())), then the listed wall contacts.
/// Valid until the simulation next changes (a step, a load); it holds pointers
/// into it, not copies.
template <int H>
class ContactView {
public:
    /// What the view reads (the simulation fills it; `circle_body` is null when
    /// circles are bodies, shape::Disc).
    struct Source {
        const neighbor::ContactList<H>* pairs;
        const neighbor::ContactList<H>* walls;
        CircleView circles;
        const index_t* circle_body;
        const Bodies* bodies;
        const std::int64_t* circle_key;
        const std::vector<geometry::Segment>* segments;
    };

    explicit ContactView(const Source& s) : s_(s) {}

    std::size_t size() const { return pair_count() + wall_count(); }
    std::size_t pair_count() const { return s_.pairs->size(); }
    std::size_t wall_count() const { return s_.walls->size(); }
    bool is_wall(std::size_t k) const { return k >= pair_count(); }

    ContactKey key(std::size_t k) const {
        if (!is_wall(k))
            return {s_.circle_key[s_.pairs->a[k]], s_.circle_key[s_.pairs->b[k]], false};
        const std::size_t w = k - pair_count();
        return {s_.circle_key[s_.walls->a[w]], (*s_.segments)[static_cast<std::size_t>(s_.walls->b[w])].wall_id, true};
    }

    /// The contact's history (the law's memory, e.g. the tangential displacement).
    std::array<double, static_cast<std::size_t>(H)> history(std::size_t k) const {
        std::array<double, static_cast<std::size_t>(H)> h{};
        const auto& l = list_of(k);
        const std::size_t slot = slot_of(k);
        for (std::size_t q = 0; q < h.size(); ++q) h[q] = l.history[q][slot];
        return h;
    }

    /// The full record of contact k, computed now from the stored outputs.
    ContactRecord operator[](std::size_t k) const {
        const bool wall = is_wall(k);
        const auto& l = list_of(k);
        const std::size_t slot = slot_of(k);
        const CircleView& c = s_.circles;
        const auto i = static_cast<std::size_t>(l.a[slot]);
        ContactRecord r;
        r.key = key(k);
        const std::size_t bi = body_of(i);
        r.body_a = s_.bodies->id[bi];
        double xb, yb, rs, cbx, cby;  // partner centre, sum of radii, partner's centre of mass
        if (!wall) {
            const auto j = static_cast<std::size_t>(l.b[slot]);
            const std::size_t bj = body_of(j);
            r.body_b = s_.bodies->id[bj];
            xb = c.x[j];
            yb = c.y[j];
            rs = c.radius[i] + c.radius[j];
            cbx = s_.bodies->x[bj];
            cby = s_.bodies->y[bj];
        } else {
            const geometry::ClosestPoint q =
                geometry::closest_point((*s_.segments)[static_cast<std::size_t>(l.b[slot])], c.x[i], c.y[i]);
            xb = cbx = q.x;
            yb = cby = q.y;
            rs = c.radius[i];
        }
        // the kernel's expressions: the same normal, bit for bit
        const double rx = c.x[i] - xb, ry = c.y[i] - yb;
        const double rsq = rx * rx + ry * ry;
        r.touching = rsq < rs * rs;
        const double dist = std::sqrt(rsq);
        const double inv = 1.0 / dist;
        r.nx = rx * inv;
        r.ny = ry * inv;
        r.overlap = rs - dist;
        // mid-overlap on the line of centres: R_a - overlap/2 from a's centre
        const double from_a = c.radius[i] - 0.5 * r.overlap;
        r.px = c.x[i] - from_a * r.nx;
        r.py = c.y[i] - from_a * r.ny;
        r.branch_ax = r.px - s_.bodies->x[bi];
        r.branch_ay = r.py - s_.bodies->y[bi];
        r.branch_bx = r.px - cbx;
        r.branch_by = r.py - cby;
        // (the kernel stored zero for a contact that does not touch; the mask
        // matters only for a body moved since, by reinsertion: apart from its
        // old neighbours at its new place, its records read as not touching)
        r.fx = r.touching ? l.out_fx[slot] : 0.0;
        r.fy = r.touching ? l.out_fy[slot] : 0.0;
        r.fn = r.fx * r.nx + r.fy * r.ny;
        r.ft = r.touching ? l.out_nxft[slot] : 0.0;  // n x F = n x F_t = F_t . t
        return r;
    }

    /// Whether contact k's bodies are each one circle (a wall contact: its
    /// body), whose branch path is then the line of centres: the two legs of
    /// observe::append_legs are collinear and join into one.
    bool one_circle_bodies(std::size_t k) const {
        if (!s_.circle_body) return true;
        const auto one = [&](index_t circle) {
            return s_.bodies->n_circles[body_of(static_cast<std::size_t>(circle))] == 1;
        };
        const auto& l = list_of(k);
        const std::size_t slot = slot_of(k);
        return one(l.a[slot]) && (is_wall(k) || one(l.b[slot]));
    }

    /// The bounding discs of contact k's bodies, {x, y, radius} each (a wall
    /// contact: its body's, twice). Every point of the contact's branch path
    /// (observe::append_legs) lies in their union: the contact point is in
    /// both (the bodies touch there, so the discs meet), each leg joins a body's
    /// centre of mass to it or to the other centre. A cheap test before the
    /// record, for an observer that looks at part of the silo.
    std::array<double, 6> body_discs(std::size_t k) const {
        const auto& l = list_of(k);
        const std::size_t slot = slot_of(k);
        const std::size_t ba = body_of(static_cast<std::size_t>(l.a[slot]));
        const std::size_t bb = is_wall(k) ? ba : body_of(static_cast<std::size_t>(l.b[slot]));
        const Bodies& b = *s_.bodies;
        return {b.x[ba], b.y[ba], b.radius[ba], b.x[bb], b.y[bb], b.radius[bb]};
    }

    /// Contacts that touch (overlap > 0).
    std::size_t touching_count() const {
        std::size_t n = 0;
        for (std::size_t k = 0; k < size(); ++k) n += (*this)[k].touching ? 1 : 0;
        return n;
    }

private:
    /// The list that holds contact k (pairs, then walls) and its place there.
    const neighbor::ContactList<H>& list_of(std::size_t k) const { return is_wall(k) ? *s_.walls : *s_.pairs; }
    std::size_t slot_of(std::size_t k) const { return is_wall(k) ? k - pair_count() : k; }
    std::size_t body_of(std::size_t circle) const {
        return s_.circle_body ? static_cast<std::size_t>(s_.circle_body[circle]) : circle;
    }
    Source s_;
};

}  // namespace grainflow
