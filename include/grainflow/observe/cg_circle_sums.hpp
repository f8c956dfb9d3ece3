#pragma once
// cg::CircleSums: the circles' part of a coarse-graining frame (docs/physics.md,
// "Coarse-graining"; docs/architecture.md, "Coarse-graining observer"): at
// every grid point r_p, with W the cut Gaussian (cg_kernel.hpp), A_a the
// area of circle a, v_a its centre's velocity and w_a its body's spin, the
// n_frame sums of cg_frame.hpp:
//   phi = sum A_a W,  grad phi,  p = sum A_a v_a W,  grad p,
//   sum A_a w_a W,  sum A_a w_a^2 W,  sum A_a v_a (x) v_a W,
// the gradients from the analytic gradient of the kernel, grad W(r_p - c) =
// -2 (r_p - c)/w^2 W times Kernel::gradient_factor().
//
// A gather by grid rows. Phase 1, per circle: the grid columns and rows
// within reach, and the separable factors exp(-dx^2/w^2) per column (by the
// aligned blocks of 8 columns around the circle's box) and exp(-dy^2/w^2)
// per row, by Gaussian recurrences from four exp a circle. Then the circles
// ordered by first block of 8 columns, then first row, then circle, and a
// list of those reaching each row (counting sorts). Phase 2, per grid row and
// block of 8 columns: the block's sums over its stretch of the row's list,
// in that order. Each row is written by one thread and each point's sum has
// a fixed order, so the sums do not depend on the number of threads.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

#include "../parallel.hpp"
#include "../state.hpp"
#include "cg_vector.hpp"
#include "cg_frame.hpp"
#include "cg_grid.hpp"
#include "cg_kernel.hpp"
#include "cg_rows.hpp"

namespace grainflow::observe::cg {

/// One circle of a thread's rows: what phase 2 reads of it.
struct CircleItem {
    double cx, cy, weight;      // centre; area x kernel norm
    double vx, vy, om;          // its centre's velocity, its body's spin
    double om2, vxx, vxy, vyy;  // om^2, vx^2, vx vy, vy^2
    int i0, ni;                 // first column, columns (within reach)
    int cb0, nb;                // first block of 8 columns, blocks (around those columns)
    std::size_t ex_at;          // offset into CircleWork::exp_x (per block: 8 exp(-dx^2/w^2))
    int j0;                     // first row
    std::size_t ey_at;          // offset into CircleWork::exp_y (one value per row from j0: exp(-dy^2/w^2))
};

/// One thread's circles (CircleSums::add): the items of the circles that
/// reach its rows, their tables and lists, kept for their capacity.
struct CircleWork {
    std::vector<CircleItem> found, items;  // in circle order; sorted (circles_of_rows)
    std::vector<std::pair<int, int>> found_rows, item_rows;
    std::vector<double> exp_vals, exp_x, exp_y;  // the four exp a circle; the columns' and rows' tables
    std::vector<std::size_t> block_start, fill, row_start;
    std::vector<std::uint32_t> order, row_items;
};

/// The circles' sums of a frame (see the file comment), each thread's rows
/// from its own CircleWork.
class CircleSums {
public:
    /// This frame's sums over the circles c into planes.circles (every
    /// point of every row written; planes sized for layout: FramePlanes).
    void add(const CircleView& c, const GridLayout& layout, FramePlanes& planes) {
        // Each thread takes a range of grid rows and does everything for it
        // from the circles up: picks the circles that reach its rows, makes
        // their items, tables and lists, and sums its rows (a circle that
        // reaches both ranges is made twice). Nothing one thread writes is
        // read by the other, and no phase is serial: with phases split by
        // circles and then by rows, half the items crossed cores, and the
        // two threads gained nothing on one. A point's sum is over the
        // circles that reach its row, in the same order and from the same
        // items whatever the split: the same bits on any number of threads.
        const auto ny = static_cast<std::size_t>(layout.grid().ny);
        const int threads = grainflow::detail::threads_for(ny, rows_per_thread);
        if (work_.size() < static_cast<std::size_t>(threads)) work_.resize(static_cast<std::size_t>(threads));
        double* frame = planes.circles.data();
        split_.run(threads, ny, [&](std::size_t jlo, std::size_t jhi, int t) {
            circles_of_rows(c, static_cast<int>(jlo), static_cast<int>(jhi), layout, frame,
                            work_[static_cast<std::size_t>(t)]);
        });
    }

    /// add() for the grid rows jlo .. jhi - 1 of the planes at frame
    /// (FramePlanes::circles), with a CircleWork of its own: these rows'
    /// points of every plane written, nothing else.
    static void circles_of_rows(const CircleView& c, int jlo, int jhi, const GridLayout& layout, double* frame,
                                CircleWork& work) {
        const Grid& grid = layout.grid();
        const Kernel& kernel = layout.kernel();
        const double* column_x = layout.column_x().data();  // the columns' x, padded to row_stride()
        const double iw2 = 1.0 / (kernel.w * kernel.w), norm = kernel.norm();
        const double gw = 2 * iw2 * kernel.gradient_factor();  // grad W = -gw (r_p - c) W
        const double step_ratio = std::exp(-2 * grid.h * grid.h * iw2);  // of the recurrences
        // phase 1: the circles within reach of these rows (cheap rejection
        // first: about half of a bed is out of the study's grid), in circle
        // order
        const double ylo = grid.y(jlo) - kernel.support(), yhi = grid.y(jhi - 1) + kernel.support();
        work.found.clear();
        work.found_rows.clear();
        const std::size_t row_stride = layout.row_stride(), row_blocks = row_stride / 8, plane = layout.plane_points();
        for (std::size_t k = 0; k < c.n; ++k) {
            if (!layout.disc_reaches(c.x[k], c.y[k], 0.0, ylo, yhi)) continue;
            int i0, ni, j0, j1;
            layout.columns_of(c.x[k], c.x[k], i0, ni);
            layout.rows_of(c.y[k], c.y[k], j0, j1);
            if (ni == 0 || j1 < j0 || j1 < jlo || j0 >= jhi) continue;
            const double vx = c.vx[k], vy = c.vy[k], om = c.omega[k];
            work.found.push_back({c.x[k], c.y[k], std::numbers::pi * c.radius[k] * c.radius[k] * norm, vx, vy, om,
                                  om * om, vx * vx, vx * vy, vy * vy, i0, ni, i0 / 8, GridLayout::blocks_of(i0, ni), 0,
                                  j0, 0});
            work.found_rows.emplace_back(j0, j1);  // (all the circle's rows: its recurrence starts at j0)
        }
        // ... ordered by first block of 8 columns, then first row, then circle
        // (two stable counting sorts): a block's circles are then one stretch
        // of its row's list (those starting up to max_nb - 1 blocks to its
        // left), and the circles of consecutive rows are near in memory.
        // The order depends on the circles alone, not on the rows' split.
        const std::size_t nf = work.found.size();
        const auto ny = static_cast<std::size_t>(grid.ny);
        work.fill.assign(std::max(ny, row_blocks) + 1, 0);
        for (const auto& r : work.found_rows) ++work.fill[static_cast<std::size_t>(r.first) + 1];
        for (std::size_t q = 0; q < ny; ++q) work.fill[q + 1] += work.fill[q];
        work.order.resize(nf);
        for (std::size_t k = 0; k < nf; ++k)
            work.order[work.fill[static_cast<std::size_t>(work.found_rows[k].first)]++] = static_cast<std::uint32_t>(k);
        work.block_start.assign(row_blocks + 1, 0);
        int max_nb = 1;
        for (const CircleItem& it : work.found) {
            ++work.block_start[static_cast<std::size_t>(it.cb0) + 1];
            max_nb = std::max(max_nb, it.nb);
        }
        for (std::size_t bb = 0; bb < row_blocks; ++bb) work.block_start[bb + 1] += work.block_start[bb];
        work.fill.assign(work.block_start.begin(), work.block_start.end() - 1);
        work.items.resize(nf);
        work.item_rows.resize(nf);
        for (const std::uint32_t k : work.order) {
            const std::size_t q = work.fill[static_cast<std::size_t>(work.found[k].cb0)]++;
            work.items[q] = work.found[k];
            work.item_rows[q] = work.found_rows[k];
        }
        // the tables' places, in that order, and the arguments of their four
        // exp (the first column's and row's exp(-d^2/w^2) and the
        // recurrences' first ratios)
        work.exp_vals.resize(4 * nf);
        std::size_t n_ex = 0, n_ey = 0;
        for (std::size_t k = 0; k < nf; ++k) {
            CircleItem& it = work.items[k];
            it.ex_at = n_ex;
            it.ey_at = n_ey;
            n_ex += 8 * static_cast<std::size_t>(it.nb);
            n_ey += static_cast<std::size_t>(work.item_rows[k].second - it.j0 + 1);
            const double dx0 = grid.x(it.i0) - it.cx, dy0 = grid.y(it.j0) - it.cy;
            double* e = work.exp_vals.data() + 4 * k;
            e[0] = -dx0 * dx0 * iw2;
            e[1] = -(2 * dx0 * grid.h + grid.h * grid.h) * iw2;
            e[2] = -dy0 * dy0 * iw2;
            e[3] = -(2 * dy0 * grid.h + grid.h * grid.h) * iw2;
        }
        // the exp, in place, 8 at a time (the last ones masked; lane by lane,
        // so the same bits whatever the batch)
        double* ev = work.exp_vals.data();
        const std::size_t ne = work.exp_vals.size();
#if GRAINFLOW_CG_VECTOR
        vec::exp_in_place(ev, ne);
#else
        for (std::size_t e = 0; e < ne; ++e) ev[e] = exp_poly(ev[e]);
#endif
        // exp(-dx^2/w^2) over the columns and exp(-dy^2/w^2) over the rows
        // by Gaussian recurrences (dx, dy step by h) from those
        work.exp_x.resize(n_ex);
        work.exp_y.resize(n_ey);
        for (std::size_t k = 0; k < nf; ++k) {
            const CircleItem& it = work.items[k];
            const double* v = ev + 4 * k;
            double e = v[0], ratio = v[1];
            // exp(-dx^2/w^2) by blocks of 8 columns, 0 in the lanes outside
            // the columns within reach (phase 2 finds dx from the columns'
            // x: a table of the gradient factors and dx^2 as well took three
            // times the memory, and phase 2 was bound by it)
            double* x = work.exp_x.data() + it.ex_at;
            std::fill(x, x + 8 * it.nb, 0.0);
            for (int col = 0; col < it.ni; ++col, e *= ratio, ratio *= step_ratio) {
                const int cc = it.i0 + col;
                x[8 * (cc / 8 - it.cb0) + cc % 8] = e;
            }
            e = v[2];
            ratio = v[3];
            double* y = work.exp_y.data() + it.ey_at;
            for (int j = it.j0; j <= work.item_rows[k].second; ++j, e *= ratio, ratio *= step_ratio) *y++ = e;
        }
        // the rows' lists (CSR over rows jlo .. jhi - 1), in that order
        cg::build_lists(nf, static_cast<std::size_t>(jhi - jlo), [&](std::size_t q) {
            const auto& r = work.item_rows[q];
            return std::pair<int, int>(std::max(r.first, jlo) - jlo, std::min(r.second, jhi - 1) - jlo);
        }, work.row_start, work.fill, work.row_items);
        // phase 2: per grid row and aligned block of 8 columns: the row's
        // circles that reach the block, their 14 sums over the block's 8
        // points held in registers and stored once. Summing point by point
        // into the sums in memory took 3 to 4 times as long: every circle's
        // sums waited on the last one's stores to the same points; sorting
        // each row's list into blocks, a third of the phase.
        const double c2 = kernel.cut * kernel.cut;
        for (int j = jlo; j < jhi; ++j) {
            const double yj = grid.y(j);
            const auto jr = static_cast<std::size_t>(j - jlo);
            const std::uint32_t* row_lo = work.row_items.data() + work.row_start[jr];
            const std::uint32_t* row_hi = work.row_items.data() + work.row_start[jr + 1];
            for (std::size_t b = 0; b < row_blocks; ++b) {
                double* block_sums = frame + static_cast<std::size_t>(j) * row_stride + 8 * b;  // plane q: + q plane
                // the row's circles whose first block is b - max_nb + 1 .. b
                const auto widest = static_cast<std::size_t>(max_nb);
                const std::size_t g_lo = b + 1 >= widest ? b + 1 - widest : 0;
                const std::uint32_t* list =
                    std::lower_bound(row_lo, row_hi, static_cast<std::uint32_t>(work.block_start[g_lo]));
                const std::uint32_t* list_end =
                    std::lower_bound(list, row_hi, static_cast<std::uint32_t>(work.block_start[b + 1]));
                const auto nlist = static_cast<std::size_t>(list_end - list);
                // a circle's weights w over the block's points (0 outside its
                // cut circle), wx = w g_x, wy = w g_y, and the sums:
                // phi += w, grad phi += (wx, wy), p += w v, grad p += v (x) (wx, wy),
                // om += w om, om2 += w om^2, vv += w v v
                auto circle = [&](std::size_t i, const double*& t, double& eyw, double& gy,
                                  double& qy) -> const CircleItem& {
                    const CircleItem& it = work.items[list[i]];
                    t = work.exp_x.data() + it.ex_at + 8 * (b - static_cast<std::size_t>(it.cb0));
                    const double dy = yj - it.cy;
                    qy = dy * dy * iw2;
                    eyw = work.exp_y[it.ey_at + static_cast<std::size_t>(j - it.j0)] * it.weight;
                    gy = -gw * dy;
                    return it;
                };
#if GRAINFLOW_CG_VECTOR
                vec::circle_block(nlist, circle, b, column_x, gw, iw2, c2, block_sums, plane);
#else
                double s[n_frame][8] = {};
                for (std::size_t i = 0; i < nlist; ++i) {
                    const double* t;
                    double eyw, gy, qy;
                    const CircleItem& it = circle(i, t, eyw, gy, qy);
                    if (static_cast<std::size_t>(it.cb0 + it.nb) <= b) continue;  // ends left of block b
                    const double cq = c2 - qy;
                    for (int l = 0; l < 8; ++l) {
                        const double dx = column_x[8 * b + static_cast<std::size_t>(l)] - it.cx, qx = dx * dx * iw2;
                        const double w = qx < cq ? t[l] * eyw : 0.0, wx = w * (-gw * dx), wy = w * gy;
                        s[f_phi][l] += w;
                        s[f_phi_x][l] += wx;
                        s[f_phi_y][l] += wy;
                        s[f_px][l] += w * it.vx;
                        s[f_py][l] += w * it.vy;
                        s[f_px_x][l] += wx * it.vx;
                        s[f_px_y][l] += wy * it.vx;
                        s[f_py_x][l] += wx * it.vy;
                        s[f_py_y][l] += wy * it.vy;
                        s[f_om][l] += w * it.om;
                        s[f_om2][l] += w * it.om2;
                        s[f_vxx][l] += w * it.vxx;
                        s[f_vxy][l] += w * it.vxy;
                        s[f_vyy][l] += w * it.vyy;
                    }
                }
                for (int q = 0; q < n_frame; ++q)
                    std::copy(s[q], s[q] + 8, block_sums + static_cast<std::size_t>(q) * plane);
#endif
            }
        }
    }

private:
    std::vector<CircleWork> work_;  // one per thread
    RowSplit split_;                // the threads' rows
    /// add()'s grain: at most ny / rows_per_thread threads (a row holds ~100 points).
    static constexpr std::size_t rows_per_thread = 8;
};

}  // namespace grainflow::observe::cg
