#pragma once
// cg::LegIntegrals: the contact stress of a coarse-graining frame
// (docs/physics.md, "Coarse-graining"; docs/architecture.md,
// "Coarse-graining observer"): at every grid point r_p,
//   sigma = -sum_legs f (x) l J(r_p; leg),
// J the exact line integral of the cut kernel (cg_kernel.hpp) along the leg.
// Legs of a pair contact (force f on the body of circle a, branch vectors
// from the records): for bodies of several circles two legs, from b's body
// centre of mass to the contact point and on to a's (l = the leg's vector,
// pointing towards a's body, so that f (x) l > 0 for a repulsive contact);
// for one-circle bodies the two legs are collinear and are one, b's centre
// to a's (the study's formula). A wall contact: one leg from the contact
// point to the body's centre of mass.
//
// Per leg (phase 1): its box of grid columns and rows within reach. Then the
// legs reaching each band of band_rows rows, in leg order (a counting sort).
// Per band (phase 2), for each of its legs: the points whose cut circle holds
// the whole leg (within c w of both ends) take the 8-point Gauss rule from
// separable tables (leg_tables); the others of the capsule (within c w of the
// leg) go to a stream whose values come from the erf form (cut_interval's,
// written out branch-free; a 4-point rule for the rare intervals shorter
// than cut_short_interval). Each point gets one term per leg, in leg order,
// and each band is written by one thread: the stress does not depend on the
// number of threads.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "../contact/records.hpp"
#include "../parallel.hpp"
#include "cg_vector.hpp"
#include "cg_frame.hpp"
#include "cg_grid.hpp"
#include "cg_kernel.hpp"
#include "cg_rows.hpp"

namespace grainflow::observe {

/// One straight leg of a contact's branch path and the contact's force: it
/// adds -f (x) l J(r_p) to the contact stress (J: the kernel's line integral
/// from a to a + l).
struct StressLeg {
    double ax = 0, ay = 0;  ///< start [d]
    double lx = 0, ly = 0;  ///< leg vector [d]
    double fx = 0, fy = 0;  ///< force [rho d^2 g]
};

/// The legs of one contact record (see the file comment); `one_leg`: the two
/// legs of a pair are collinear (one-circle bodies) and are joined.
template <class Out>
void append_legs(const ContactRecord& r, bool one_leg, Out& out) {
    if (!r.touching) return;
    if (r.key.wall) {  // contact point -> a's centre of mass
        out.push_back({r.px, r.py, -r.branch_ax, -r.branch_ay, r.fx, r.fy});
        return;
    }
    const double bx = r.px - r.branch_bx, by = r.py - r.branch_by;  // b's centre of mass
    if (one_leg) {
        out.push_back({bx, by, r.branch_bx - r.branch_ax, r.branch_by - r.branch_ay, r.fx, r.fy});
    } else {
        out.push_back({bx, by, r.branch_bx, r.branch_by, r.fx, r.fy});      // b's centre -> contact point
        out.push_back({r.px, r.py, -r.branch_ax, -r.branch_ay, r.fx, r.fy});  // contact point -> a's centre
    }
}

namespace cg {

/// |hy| at or below which leg_strip_row takes a leg as running along the grid
/// rows: it does not divide by hy, and a row's strip is the leg's whole box or
/// nothing (|uy hx| < c). Across its box (2c + L wide, units of w) such a
/// leg's perp = ux hy - uy hx changes by at most (2c + L) 1e-12: no grid
/// point's test of |perp| < c tells the difference.
inline constexpr double parallel_to_rows = 1e-12;

/// One leg of a thread's rows: what phase 2 reads of it.
struct LegItem {
    double ax, ay;              // start, in units of w
    double lx, ly, hx, hy;      // leg vector, its unit vector (units of w)
    double len;                 // |l| / w
    double cxx, cxy, cyx, cyy;  // -f (x) l norm / len (point legs: / 1)
    bool point;                 // shorter than point_leg: a point at its midpoint
    double inv_hy;              // 1 / hy (the strip of columns)
    int i0, ni;                 // the box of columns within reach
    int c0, nc;                 // the tables' columns (vector loops: whole blocks of 8 around the box)
};

/// A thread's scratch of LegIntegrals::legs_of_rows for one leg in one band:
/// the stream of its rim points (those whose cut circle the leg crosses,
/// computed by the erf form), the band's coordinates, and the Gauss rule's
/// tables (leg_tables).
struct LegStream {
    // the stream, one entry a point: its value, its x and y relative to the
    // leg (units of w), exp(-perp^2) (perp: its distance from the leg's
    // line), its index in the planes
    std::vector<double> value, x, uy, exp_perp;
    std::vector<std::size_t> point;
    std::vector<std::uint32_t> short_list;        // the stream's points whose interval is below cut_short_interval
    std::vector<double> column_table, row_table;  // the Gauss rule's tables (leg_tables)
    std::vector<double> transpose;                // the vector tables' transpose scratch
    std::vector<double> row_uy;                   // the band's rows' y relative to the leg, units of w
    std::vector<double> column_x;                 // the leg's table columns' x relative to the leg, units of w
};
/// One thread's legs (LegIntegrals::legs_of_rows): the items of the legs that
/// reach its rows, their bands' lists and the scratch, kept for their capacity.
struct LegWork {
    std::vector<LegItem> items;
    std::vector<std::pair<int, int>> item_rows;
    std::vector<std::size_t> row_start, fill;
    std::vector<std::uint32_t> row_items;
    std::vector<StressLeg> collected;  // CoarseGrain::sample: the legs of the contacts that can reach its rows
    LegStream stream;
};

/// The contact stress of a frame (see the file comment), each thread's rows
/// from its own LegWork.
class LegIntegrals {
public:
    /// f(jlo, jhi, work) on the library's threads, each taking the grid rows
    /// jlo .. jhi - 1 (contiguous ranges, multiples of 8 rows, moved by the
    /// threads' speeds; at most ny / band_rows threads), with a LegWork of its
    /// own. The legs (as the circles, CircleSums::add): each thread does
    /// everything for its rows from the legs up: the legs that reach its rows,
    /// their items and bands, its rows of the stress planes. A point's sum is over the legs that reach
    /// it in leg order, and a leg's tables do not depend on where a band
    /// starts (the row table's recurrence starts at the leg's first row):
    /// the same bits on any number of threads.
    template <class F>
    void for_row_ranges(const GridLayout& layout, F&& f) {
        const auto ny = static_cast<std::size_t>(layout.grid().ny);
        const int threads = grainflow::detail::threads_for(ny, band_rows);
        if (work_.size() < static_cast<std::size_t>(threads)) work_.resize(static_cast<std::size_t>(threads));
        split_.run(threads, ny, [&](std::size_t jlo, std::size_t jhi, int t) {
            f(static_cast<int>(jlo), static_cast<int>(jhi), work_[static_cast<std::size_t>(t)]);
        });
    }

    /// The legs' part of a frame for the grid rows jlo .. jhi - 1, by bands of
    /// band_rows rows from jlo (legs: all of them, or at least those that
    /// can reach these rows, in a fixed order), into the stress planes at
    /// stress (FramePlanes::stress; these rows zeroed first).
    static void legs_of_rows(std::span<const StressLeg> legs, int jlo, int jhi, const GridLayout& layout,
                             double* stress, LegWork& work) {
        const Grid& grid = layout.grid();
        const Kernel& kernel = layout.kernel();
        const std::vector<double>& column_x_in_w = layout.column_x_in_w();  // the columns' x in units of w
        const double iw = 1.0 / kernel.w, norm = kernel.norm(), c2 = kernel.cut * kernel.cut;
        work.items.clear();
        work.item_rows.clear();
        for (const StressLeg& g : legs) {
            // out of the grid's reach: before the divisions (half a bed's legs)
            if (!layout.reaches_grid(std::min(g.ax, g.ax + g.lx), std::max(g.ax, g.ax + g.lx),
                                     std::min(g.ay, g.ay + g.ly), std::max(g.ay, g.ay + g.ly)))
                continue;
            LegItem it{};
            it.ax = g.ax * iw;
            it.ay = g.ay * iw;
            it.lx = g.lx * iw;
            it.ly = g.ly * iw;
            it.len = std::sqrt(it.lx * it.lx + it.ly * it.ly);
            it.point = it.len < cg::point_leg;
            const double s = -norm / (it.point ? 1.0 : it.len);
            it.cxx = s * g.fx * g.lx;
            it.cxy = s * g.fx * g.ly;
            it.cyx = s * g.fy * g.lx;
            it.cyy = s * g.fy * g.ly;
            if (it.point) {  // a point at the midpoint
                it.ax += 0.5 * it.lx;
                it.ay += 0.5 * it.ly;
                it.lx = it.ly = 0;
            } else {
                it.hx = it.lx / it.len;
                it.hy = it.ly / it.len;
                it.inv_hy = it.hy != 0 ? 1.0 / it.hy : 0.0;
            }
            const double xa = g.ax + (it.point ? 0.5 * g.lx : 0.0), ya = g.ay + (it.point ? 0.5 * g.ly : 0.0);
            const double xb = xa + (it.point ? 0.0 : g.lx), yb = ya + (it.point ? 0.0 : g.ly);
            layout.columns_of(std::min(xa, xb), std::max(xa, xb), it.i0, it.ni);
            int j0, j1;
            layout.rows_of(std::min(ya, yb), std::max(ya, yb), j0, j1);
            if (it.ni == 0 || j1 < j0 || j1 < jlo || j0 >= jhi) continue;
            // the table's columns: whole aligned blocks of 8 for the vector
            // loop (the stress planes' rows are padded to row_stride, a multiple of 8)
#if GRAINFLOW_CG_VECTOR
            it.c0 = it.i0 & ~7;
            it.nc = ((it.i0 + it.ni + 7) & ~7) - it.c0;
#else
            it.c0 = it.i0;
            it.nc = it.ni;
#endif
            work.items.push_back(it);
            work.item_rows.emplace_back(j0, j1);
        }
        // phase 2 by bands of band_rows grid rows from jlo: a leg's Gauss-rule
        // tables are made once per band it reaches, so a band holds most legs
        // whole (a leg reaches ~10 rows at spacing 1; smaller bands remake
        // the tables more often: the timings by band size are in CHANGELOG.md,
        // "the Gauss rule inside the cut circle")
        constexpr int band = band_rows;
        const int nbands = (jhi - jlo + band - 1) / band;
        auto bands_of = [&](std::size_t k) {  // the bands leg k reaches
            return std::pair<int, int>((std::max(work.item_rows[k].first, jlo) - jlo) / band,
                                       (std::min(work.item_rows[k].second, jhi - 1) - jlo) / band);
        };
        cg::build_lists(work.items.size(), static_cast<std::size_t>(nbands), bands_of, work.row_start, work.fill,
                        work.row_items);
        const double dcol = grid.h * iw;  // a column's step in units of w
        const double inv_dcol = 1.0 / dcol, cut = kernel.cut;
        const double gl_ratio = std::exp(-2 * dcol * dcol);  // of leg_tables' recurrences
        const auto& erf = cg::detail::erf_table();
        std::size_t widest = 0;
        int tallest = 1;  // a leg's rows (its row table starts at its first row)
        for (const LegItem& it : work.items) widest = std::max(widest, static_cast<std::size_t>(it.nc));
        for (const auto& r : work.item_rows) tallest = std::max(tallest, r.second - r.first + 1);
        const std::size_t stream_capacity = widest * band;
        // the vector loop covers arguments |t| <= 3 (cut <= 3): the 16-interval table
        [[maybe_unused]] const bool vector_ok = kernel.cut <= cg::detail::ErfTable16::x_max;
        const std::size_t plane = layout.plane_points(), row_stride = layout.row_stride();
        LegStream& stream = work.stream;
        // (8 lanes of slack: vec::leg_band stores whole compressed vectors)
        for (auto* b : {&stream.value, &stream.x, &stream.uy, &stream.exp_perp}) b->resize(stream_capacity + 8);
        const std::size_t widest_pad = (widest + 7) & ~static_cast<std::size_t>(7);
        stream.column_table.resize(8 * widest_pad);
        stream.transpose.resize(8 * widest_pad);
        stream.row_table.resize(8 * static_cast<std::size_t>(tallest));
        stream.row_uy.resize(band);
        stream.column_x.resize(widest_pad);
        stream.point.resize(stream_capacity + 8);
        stream.short_list.resize(stream_capacity);
        std::uint32_t* short_list = stream.short_list.data();
        for (int bnd = 0; bnd < nbands; ++bnd) {
            const int band_lo = jlo + bnd * band, band_hi = std::min(band_lo + band, jhi);  // its rows
            {  // the band's rows of the four planes start at 0
                const std::size_t r0 = static_cast<std::size_t>(band_lo) * row_stride;
                const std::size_t r1 = static_cast<std::size_t>(band_hi) * row_stride;
                for (int q = 0; q < n_stress; ++q) {
                    double* stress_q = stress + static_cast<std::size_t>(q) * plane;
                    std::fill(stress_q + r0, stress_q + r1, 0.0);
                }
            }
            for (std::size_t e = work.row_start[static_cast<std::size_t>(bnd)];
                 e < work.row_start[static_cast<std::size_t>(bnd) + 1]; ++e) {
                const std::uint32_t k = work.row_items[e];
                const LegItem& it = work.items[k];
                const int j_lo = std::max(work.item_rows[k].first, band_lo);
                const int j_hi = std::min(work.item_rows[k].second, band_hi - 1);
                // the table columns' x relative to the leg's start, units of w
                // (per band, in the thread's scratch: a table per leg took
                // 6 MB a frame)
                double* x = stream.column_x.data();
                for (int q = 0; q < it.nc; ++q) x[q] = column_x_in_w[static_cast<std::size_t>(it.c0 + q)] - it.ax;
                const int nrow = j_hi - j_lo + 1;
                double* uys = stream.row_uy.data();
                for (int r = 0; r < nrow; ++r) uys[r] = grid.y(j_lo + r) * iw - it.ay;
                // the point of the leg's first table column in row j_lo
                const std::size_t first =
                    static_cast<std::size_t>(j_lo) * row_stride + static_cast<std::size_t>(it.c0);
                const int b0 = it.i0 - it.c0;  // the box's first column in the table
                if (it.point) {
                    for (int r = 0; r < nrow; ++r) {
                        const double uy = uys[r];
                        const std::size_t row = first + static_cast<std::size_t>(r) * row_stride;
                        for (int q = b0; q < b0 + it.ni; ++q) {
                            const double r2 = x[q] * x[q] + uy * uy;
                            if (r2 < c2)
                                add_stress(stress, plane, row + static_cast<std::size_t>(q), it, cg::exp_poly(-r2));
                        }
                    }
                    continue;
                }
                // A point whose cut circle holds the whole leg (within c of
                // both ends: "interior") takes the 8-point Gauss rule, exact
                // there to 1e-9 (cg::gl8_s) and separable: sum_k A_k(row)
                // G_k(column), tables per leg and band. The other points of
                // the capsule (the leg crosses their cut circle) go to a stream
                // for the erf form. Legs longer than cg::gl_max_len: all stream.
                const bool use_gl = it.len <= cg::gl_max_len;
                // (the row table from the leg's first row on, whatever the
                // band: the band's rows start at band_row_table)
                const int j_first = work.item_rows[k].first;
                if (use_gl) leg_tables(it, x, grid.y(j_first) * iw - it.ay, j_hi - j_first + 1, dcol, gl_ratio, stream);
                const double* band_row_table = stream.row_table.data() + 8 * static_cast<std::size_t>(j_lo - j_first);
                std::size_t n = 0;
#if GRAINFLOW_CG_VECTOR
                {
                    const int nblk = it.nc / 8;
                    if (nblk <= vec::max_band_blocks) {
                        const double coef[4] = {it.cxx, it.cxy, it.cyx, it.cyy};
                        n = vec::leg_band(x, nblk, b0, it.ni, uys, nrow, use_gl, it.lx, it.ly, it.hx, it.hy,
                                                    it.len, c2, stream.column_table.data(), band_row_table, coef,
                                                    stress, plane, first, row_stride, stream.x.data(),
                                                    stream.uy.data());
                    } else {  // wider than 64 columns (a leg much longer than the support): by rows
                        for (int r = 0; r < nrow; ++r)
                            n = leg_strip_row(x, uys[r], use_gl, it, c2, inv_dcol, cut, stream.column_table.data(),
                                              band_row_table + 8 * r,
                                              first + static_cast<std::size_t>(r) * row_stride, stress, plane,
                                              stream, n);
                    }
                }
#else
                for (int r = 0; r < nrow; ++r)
                    n = leg_strip_row(x, uys[r], use_gl, it, c2, inv_dcol, cut, stream.column_table.data(),
                                      band_row_table + 8 * r, first + static_cast<std::size_t>(r) * row_stride, stress,
                                      plane, stream, n);
#endif
                if (n == 0) continue;
                // exp(-perp^2) of the stream's points (the vector loop makes its own)
                // and their points (the vector loops find them from x and uy)
                [[maybe_unused]] const PointOf point_of{x[0], uys[0], inv_dcol, first, row_stride};
#if GRAINFLOW_CG_VECTOR
                if (!vector_ok)
                    for (std::size_t q = 0; q < n; ++q) stream.point[q] = point_of(stream.x[q], stream.uy[q]);
                if (!vector_ok)
#endif
                for (std::size_t q = 0; q < n; ++q) {
                    const double perp = stream.x[q] * it.hy - stream.uy[q] * it.hx;
                    stream.exp_perp[q] = cg::exp_poly(-(perp * perp));
                }
                // the values, branch-free: cg::clip_leg and cg::cut_interval's
                // erf form, written out; 0 outside the cut
                const double hx = it.hx, hy = it.hy, len = it.len;
                const double *stream_x = stream.x.data(), *stream_uy = stream.uy.data();
                double* exp_perp = stream.exp_perp.data();
                double* value = stream.value.data();
                const int count = static_cast<int>(n);
                int q_done = 0, n_short = 0;
#if GRAINFLOW_CG_VECTOR
                if (vector_ok)
                    q_done = vec::leg_row(count, stream_x, stream_uy, exp_perp, hx, hy, len, c2, value,
                                                    short_list, n_short, point_of, stream.point.data());
#endif
                for (int q = q_done; q < count; ++q) {
                    const double ux = stream_x[q], uy = stream_uy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const double par = ux * hx + uy * hy;
                    const double half = std::sqrt(std::max(c2 - d2, 0.0));
                    const double lo = std::max(-par, -half), hi = std::min(len - par, half);
                    const double val = half_sqrt_pi * exp_perp[q] * (cg::erf_from(erf, hi) - cg::erf_from(erf, lo));
                    const bool inside = d2 < c2, wide = hi - lo >= cg::cut_short_interval;
                    value[q] = (inside & wide) ? val : 0.0;
                    if (inside & !wide & (hi > lo)) short_list[n_short++] = static_cast<std::uint32_t>(q);
                }
                // short intervals (a leg grazing the cut circle): the Gauss rule
                for (int i_s = 0; i_s < n_short; ++i_s) {
                    const int q = static_cast<int>(short_list[i_s]);
                    const double ux = stream_x[q], uy = stream_uy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const cg::Clipped cl = cg::clip_leg(d2, ux * hx + uy * hy, len, c2);
                    value[q] = cl.len > 0 ? cg::cut_interval(cl.t_lo, cl.len, exp_perp[q]) : 0.0;
                }
                // branch-free: points outside add 0
                for (std::size_t q = 0; q < n; ++q) add_stress(stress, plane, stream.point[q], it, value[q]);
            }
        }
    }

private:
    /// The Gauss rule's tables of a leg over nrow rows from the row at uy0 (its
    /// y relative to the leg's start, units of w):
    /// stream.column_table[gl_column(q, k, nc)] = exp(-(x_q - s_k l_x)^2) over
    /// the leg's table columns, stream.row_table[r * 8 + k] = W_k L exp(-(y_r -
    /// s_k l_y)^2) over the rows (units of w, relative to the leg's start; s_k,
    /// W_k = cg::gl8_s, gl8_w), each by the
    /// Gaussian recurrence from its first column or row (two exp per node, the
    /// rest products). legs_of_rows starts the rows at the leg's first row,
    /// whatever the band, so a row's values, and the fields' bits, do not
    /// depend on where the threads' rows and bands begin.
    static void leg_tables(const LegItem& it, const double* x, double uy0, int nrow, double step, double ratio,
                           LegStream& stream) {
        // step: a column's (and row's) step in units of w, ratio = exp(-2 step^2): legs_of_rows'
#if GRAINFLOW_CG_VECTOR
        vec::gl_tables(x, it.nc, it.i0 - it.c0, it.ni, uy0, nrow, it.lx, it.ly, it.len, step, ratio,
                                 stream.column_table.data(), stream.row_table.data(), stream.transpose.data());
#else
        for (int k = 0; k < 8; ++k) {
            auto run = [&](double u0, double l, int m, double* out, std::size_t stride, double scale) {
                const double d = u0 - cg::gl8_s[k] * l;
                double e = cg::exp_poly(-(d * d)), r = cg::exp_poly(-((d + d) * step + step * step));
                for (int q = 0; q < m; ++q, e *= r, r *= ratio) out[static_cast<std::size_t>(q) * stride] = scale * e;
            };
            run(uy0, it.ly, nrow, stream.row_table.data() + k, 8, cg::gl8_w[k] * it.len);
            run(x[0], it.lx, it.nc,
                stream.column_table.data() + static_cast<std::size_t>(k) * static_cast<std::size_t>(it.nc), 1, 1.0);
        }
#endif
    }

    /// One grid row of a leg (uy: the row's y relative to the leg's start,
    /// units of w; row: the point of the leg's first table column), the
    /// columns of the strip |perp| < c around the leg's line inside its box
    /// (perp = ux hy - uy hx is linear in ux): interior points (within c of
    /// both ends) get the Gauss rule's value added to their stress sums; the
    /// rest of the capsule (within c of the leg) is appended to the stream
    /// (stream.x, stream.uy, stream.point) for the erf form. Returns the
    /// stream's length. vec::leg_band does the same by blocks of 8
    /// columns. |hy| <= parallel_to_rows: the strip is the whole box, or none.
    static std::size_t leg_strip_row(const double* x, double uy, bool use_gl, const LegItem& it, double c2,
                                     double inv_dcol, double cut, const double* column_table,
                                     const double* row_table_row, std::size_t row, double* stress, std::size_t plane,
                                     LegStream& stream, std::size_t n) {
        const int b0 = it.i0 - it.c0;
        int q0 = b0, q1 = b0 + it.ni;
        if (std::fabs(it.hy) > parallel_to_rows) {
            const double a = (uy * it.hx - cut) * it.inv_hy, b = (uy * it.hx + cut) * it.inv_hy;
            const double lo = std::min(a, b), hi = std::max(a, b);  // ux range
            // the strip's columns clamped to the box before they become ints:
            // for a leg a little off the rows' direction (|hy| ~ 1e-10) its
            // ends are beyond any int, whose conversion lost the row
            const double box_lo = q0, box_hi = q1;
            q0 = static_cast<int>(std::clamp(std::floor((lo - x[0]) * inv_dcol), box_lo, box_hi));
            q1 = static_cast<int>(std::clamp(std::ceil((hi - x[0]) * inv_dcol) + 1, box_lo, box_hi));
        } else if (std::fabs(uy * it.hx) >= cut) {
            return n;
        }
        const double uyb = uy - it.ly;
        for (int q = q0; q < q1; ++q) {
            const double ux = x[q], ub = ux - it.lx;
            const double da = ux * ux + uy * uy, db = ub * ub + uyb * uyb;
            const bool ina = da < c2, inb = db < c2;
            if (use_gl && ina && inb) {
                double J = row_table_row[0] * column_table[gl_column(q, 0, it.nc)];
                for (int k = 1; k < 8; ++k) J = J + row_table_row[k] * column_table[gl_column(q, k, it.nc)];
                add_stress(stress, plane, row + static_cast<std::size_t>(q), it, J);
                continue;
            }
            const double perp = ux * it.hy - uy * it.hx, par = ux * it.hx + uy * it.hy;
            if (ina || inb || (perp * perp < c2 && par > 0 && par < it.len)) {
                stream.x[n] = ux;
                stream.uy[n] = uy;
                stream.point[n] = row + static_cast<std::size_t>(q);
                ++n;
            }
        }
        return n;
    }

    /// Where the Gauss rule's column table (leg_tables) holds node k of table
    /// column q: by blocks of 8 columns for the vector loops, node-major otherwise.
    static std::size_t gl_column(int q, int k, int nc) {
#if GRAINFLOW_CG_VECTOR
        (void)nc;
        return 64 * static_cast<std::size_t>(q / 8) + 8 * static_cast<std::size_t>(k) + static_cast<std::size_t>(q % 8);
#else
        return static_cast<std::size_t>(k) * static_cast<std::size_t>(nc) + static_cast<std::size_t>(q);
#endif
    }

    /// Adds v times the leg's four coefficients to point p's stress sums (the
    /// four stress planes, plane points apart).
    static void add_stress(double* stress, std::size_t plane, std::size_t p, const LegItem& it, double v) {
        stress[p] += it.cxx * v;
        stress[p + plane] += it.cxy * v;
        stress[p + 2 * plane] += it.cyx * v;
        stress[p + 3 * plane] += it.cyy * v;
    }

    std::vector<LegWork> work_;  // one per thread
    RowSplit split_;             // the threads' rows
};

}  // namespace cg
}  // namespace grainflow::observe
