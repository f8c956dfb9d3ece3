#pragma once
// ForcePass: the forces of one state over a contact law, on a range of the
// pair and wall lists, the one code path of the setup (all of it on one
// range, histories not advanced) and of the step (each thread its ranges).
//
//   contacts  phase 1 and 2 of the pairs in blocks of 64 from the circle rows
//             (detail::pair_kernel_rows, detail/circle_rows.hpp: stage, the law
//             over the touching pairs, the owned sides into the force rows),
//             then phase 1 of the walls (detail::wall_kernel), the same contact
//             kernel detail::contact_response;
//   collect   the walls' scatter onto their circles' force rows in list order
//             (after every pair term: the serial order), the force rows to the
//             circles' fx, fy, torque columns (the rows zeroed), and for
//             multi-circle shapes the circles' forces reduced onto the bodies.
//
// The scatter of a pair side whose circle an earlier range owns is deferred
// (neighbor::ScatterPlan; ThreadPlan::scatter_deferred adds them after the
// ranges, in list order): each circle then receives its terms in the serial
// order, the same bits on any number of threads. Memory per pair: 2 indices +
// 2 history in, 3 outputs + 2 history out, and 2 circle rows of 64 bytes.
#include <array>
#include <cstddef>
#include <type_traits>
#include <vector>

#include "../detail/circle_rows.hpp"
#include "../detail/step_kernels.hpp"
#include "../geometry/segment.hpp"
#include "../neighbor/verlet_list.hpp"
#include "../state.hpp"
#include "body_store.hpp"

namespace grainflow {

struct ForcePass {
    detail::AlignedRows rows;  ///< the pair kernel's circle rows, filled each step (detail/circle_rows.hpp)
    /// The force rows the scatters add to (detail::force_width per circle),
    /// zero between passes (collect moves them to the circles).
    detail::AlignedRows forces;
    /// The pass stores the per-contact outputs (out_fx, out_fy, out_nxft) of
    /// the pairs: in a step whose contact records are read, and at setup.
    bool store_outputs = true;

    /// The buffers sized for n circles: the rows, and the force rows, zero
    /// (their state between passes) when resized.
    void size_for(std::size_t n) {
        rows.resize(n * detail::row_width);
        if (forces.size() != n * detail::force_width) forces.assign(n * detail::force_width, 0.0);
    }

    /// The circle rows of circles [lo, hi).
    void fill_rows(const CircleView& c, std::size_t lo, std::size_t hi) {
        detail::fill_rows(hi - lo, c.x + lo, c.y + lo, c.vx + lo, c.vy + lo, c.omega + lo, c.radius + lo,
                          rows.data() + lo * detail::row_width);
    }

    /// Phases 1 and 2 on pairs [plo, phi), then phase 1 on the wall contacts
    /// [wlo, whi) (the wall a partner at rest with R_eff = R_a and m_eff =
    /// M_i: LAMMPS fix wall/gran). Each contact writes only its own outputs and
    /// history; the pair scatter skips the sides `specials` defers.
    template <class Law, int H>
    void contacts(const Law& law, double dt, const CircleView& c, const KindSizes& sizes,
                  neighbor::ContactList<H>& pairs, neighbor::ContactList<H>& walls,
                  const std::vector<geometry::Segment>& segments, std::size_t plo, std::size_t phi, std::size_t wlo,
                  std::size_t whi, detail::SpecialPairs& specials) {
        pair_forces(law, dt, c, sizes, pairs, plo, phi, specials);
        wall_forces(law, dt, c, walls, segments, wlo, whi);
    }

    /// The walls' scatter [wlo, whi), the force rows of circles [clo, chi) to
    /// their columns, and bodies [blo, bhi) reduced from their circles.
    template <int H, bool OneCircle>
    void collect(BodyStore<OneCircle>& store, const neighbor::ContactList<H>& walls, std::size_t wlo, std::size_t whi,
                 std::size_t clo, std::size_t chi, std::size_t blo, std::size_t bhi) {
        const CircleView c = store.view();
        scatter_walls(c, walls, wlo, whi);
        unpack(c, clo, chi);
        if constexpr (!OneCircle) store.reduce_to_bodies(blo, bhi);
    }

private:
    template <class Law, int H>
    void pair_forces(const Law& law, double dt, const CircleView& c, const KindSizes& sizes,
                     neighbor::ContactList<H>& pairs, std::size_t lo, std::size_t hi, detail::SpecialPairs& specials) {
        if (lo >= hi) return;
        std::array<double*, H> hist{};
        for (int q = 0; q < H; ++q)
            hist[static_cast<std::size_t>(q)] = pairs.history[static_cast<std::size_t>(q)].data() + lo;
        const index_t* A = pairs.a.data() + lo;
        const index_t* Bi = pairs.b.data() + lo;
        // the per-contact outputs only for a pass whose records are read
        double* out_fx = store_outputs ? pairs.out_fx.data() + lo : nullptr;
        double* out_fy = store_outputs ? pairs.out_fy.data() + lo : nullptr;
        double* out_nxft = store_outputs ? pairs.out_nxft.data() + lo : nullptr;
        // the uniform form reads no radii and no per-pair constants
        auto run = [&](auto uniform) {
            constexpr bool U = decltype(uniform)::value;
            auto sink = [&](const auto& b, std::size_t k0) {
                detail::scatter_block<U>(b, lo + k0, A + k0, Bi + k0, U ? nullptr : c.radius, sizes.uniform_r,
                                         forces.data(), specials);
            };
            detail::pair_kernel_rows<U>(law, dt, hi - lo, A, Bi, U ? nullptr : pairs.r_eff.data() + lo,
                                        U ? nullptr : pairs.m_eff.data() + lo, rows.data(), sizes.uniform_r_eff,
                                        sizes.uniform_m_eff, out_fx, out_fy, out_nxft, hist, sink);
        };
        if (sizes.uniform)
            run(std::true_type{});
        else
            run(std::false_type{});
    }

    template <class Law, int H>
    void wall_forces(const Law& law, double dt, const CircleView& c, neighbor::ContactList<H>& walls,
                     const std::vector<geometry::Segment>& segments, std::size_t lo, std::size_t hi) {
        if (lo >= hi) return;
        std::array<double*, H> hist{};
        for (int q = 0; q < H; ++q)
            hist[static_cast<std::size_t>(q)] = walls.history[static_cast<std::size_t>(q)].data() + lo;
        detail::wall_kernel(law, dt, hi - lo, walls.a.data() + lo, walls.b.data() + lo, segments.data(), c.x, c.y, c.vx,
                            c.vy, c.omega, c.radius, c.mass, walls.out_fx.data() + lo, walls.out_fy.data() + lo,
                            walls.out_nxft.data() + lo, hist);
    }

    /// Every wall contact of [lo, hi) added to its circle's force row, in list order.
    template <int H>
    void scatter_walls(const CircleView& c, const neighbor::ContactList<H>& walls, std::size_t lo, std::size_t hi) {
        if (lo >= hi) return;
        detail::scatter_wall_forces(hi - lo, walls.a.data() + lo, walls.out_fx.data() + lo, walls.out_fy.data() + lo,
                                    walls.out_nxft.data() + lo, c.radius, forces.data());
    }

    /// The force rows of circles [lo, hi) to their columns (zeroing the rows).
    void unpack(const CircleView& c, std::size_t lo, std::size_t hi) {
        detail::unpack_forces(hi - lo, forces.data() + lo * detail::force_width, c.fx + lo, c.fy + lo, c.torque + lo);
    }
};

}  // namespace grainflow
