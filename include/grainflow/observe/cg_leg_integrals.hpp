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
#include "cg_avx512.hpp"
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

struct LegItem {
    double ax, ay;          // start, in units of w
    double lx, ly, hx, hy;  // leg vector, its unit vector (units of w)
    double len;             // |l| / w
    double cxx, cxy, cyx, cyy;  // -f (x) l norm / len (point legs: / 1)
    bool point;
    double inv_hy;          // 1 / hy (the strip of columns)
    int i0, ni;             // the box of columns within reach
    int c0, nc;             // the tables' columns (AVX-512: whole blocks of 8 around the box)
};
/// A thread's scratch of LegIntegrals::legs_of_rows: the stream of a leg's rim points in a
/// band (values, x, y, exp(-perp^2), grid point, short intervals) and the
/// Gauss rule's tables (leg_tables; t is the AVX-512 transpose's).
struct Lanes {
    std::vector<double> v, x, uy, g;
    std::vector<double> gx, ay, t, rows, xs;
    std::vector<std::size_t> p;
    std::vector<std::uint32_t> shrt;  // the stream's short intervals
};
/// One thread's legs (LegIntegrals::legs_of_rows): the items of the legs that reach its
/// rows, their bands' lists and the scratch, kept for their capacity.
struct LegWork {
    std::vector<LegItem> items;
    std::vector<std::pair<int, int>> item_rows;
    std::vector<std::size_t> row_start, fill;
    std::vector<std::uint32_t> row_items;
    std::vector<StressLeg> buf;  // sample: the legs collected for its rows
    Lanes L;
};

class LegIntegrals {
public:
    /// f(jlo, jhi, work) on the library's threads, each taking the grid rows
    /// jlo .. jhi - 1 (contiguous ranges, multiples of 8 rows, moved by the
    /// threads' speeds; at most ny / band_rows threads), with a LegWork of its own. The legs (as the
    /// circles, CircleSums::add): each thread does everything for its rows from
    /// the legs up: the legs that reach its rows, their items and bands, its
    /// rows of the stress planes. A point's sum is over the legs that reach
    /// it in leg order, and a leg's tables do not depend on where a band
    /// starts (the row table's recurrence starts at the leg's first row):
    /// the same bits on any number of threads.
    template <class F>
    void for_row_ranges(const GridLayout& layout, F&& f) {
        const auto ny = static_cast<std::size_t>(layout.grid().ny);
        const int T = grainflow::detail::threads_for(ny, band_rows);
        if (work_.size() < static_cast<std::size_t>(T)) work_.resize(static_cast<std::size_t>(T));
        split_.run(T, ny, [&](std::size_t jlo, std::size_t jhi, int t) {
            f(static_cast<int>(jlo), static_cast<int>(jhi), work_[static_cast<std::size_t>(t)]);
        });
    }

    /// The legs' part of a frame for the grid rows jlo .. jhi - 1, by bands of
    /// band_rows rows from jlo (legs: all of them, or at least those that
    /// can reach these rows, in a fixed order), into the stress planes at
    /// stress (FramePlanes::stress; these rows zeroed first).
    static void legs_of_rows(std::span<const StressLeg> legs, int jlo, int jhi, const GridLayout& layout, double* stress,
                             LegWork& W) {
        const Grid& grid = layout.grid();
        const Kernel& kernel = layout.kernel();
        const std::vector<double>& colxw = layout.colxw();  // the columns' x in units of w
        const double iw = 1.0 / kernel.w, norm = kernel.norm(), c2 = kernel.cut * kernel.cut;
        W.items.clear();
        W.item_rows.clear();
        for (const StressLeg& g : legs) {
            // out of the grid's reach: before the divisions (half a bed's legs)
            if (!layout.reaches_grid(std::min(g.ax, g.ax + g.lx), std::max(g.ax, g.ax + g.lx), std::min(g.ay, g.ay + g.ly),
                              std::max(g.ay, g.ay + g.ly)))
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
            // the table's columns: whole aligned blocks of 8 for the AVX-512
            // loop (the stress planes' rows are padded to nxp, a multiple of 8)
#if GRAINFLOW_CG_AVX512
            it.c0 = it.i0 & ~7;
            it.nc = ((it.i0 + it.ni + 7) & ~7) - it.c0;
#else
            it.c0 = it.i0;
            it.nc = it.ni;
#endif
            W.items.push_back(it);
            W.item_rows.emplace_back(j0, j1);
        }
        // phase 2 by bands of band_rows grid rows from jlo: a leg's Gauss-rule
        // tables are made once per band it reaches, so a band holds most legs
        // whole (a leg reaches ~10 rows at spacing 1; smaller bands remake
        // the tables more often: the timings by band size are in CHANGELOG.md,
        // "the Gauss rule inside the cut circle")
        constexpr int band = band_rows;
        const int nbands = (jhi - jlo + band - 1) / band;
        cg::build_lists(W.items.size(), static_cast<std::size_t>(nbands), [&](std::size_t k) {  // the legs of each band
            return std::pair<int, int>((std::max(W.item_rows[k].first, jlo) - jlo) / band,
                                       (std::min(W.item_rows[k].second, jhi - 1) - jlo) / band);
        }, W.row_start, W.fill, W.row_items);
        const double dcol = grid.h * iw;  // a column's step in units of w
        const double inv_dcol = 1.0 / dcol, cut = kernel.cut;
        const double gl_ratio = std::exp(-2 * dcol * dcol);  // of leg_tables' recurrences
        constexpr double half_sqrt_pi = 0.88622692545275801365;
        const auto& erf = cg::detail::erf_table();
        std::size_t widest = 0;
        int tallest = 1;  // a leg's rows (its row table starts at its first row)
        for (const LegItem& it : W.items) widest = std::max(widest, static_cast<std::size_t>(it.nc));
        for (const auto& r : W.item_rows) tallest = std::max(tallest, r.second - r.first + 1);
        const std::size_t lanes = widest * band;
        // the AVX-512 loop covers arguments |t| <= 3 (cut <= 3): the 16-interval table
        [[maybe_unused]] const bool vector_ok = kernel.cut <= cg::detail::ErfTable16::x_max;
        double* S = stress;
        const std::size_t plane = layout.stress_plane(), nxp = layout.stride();
        Lanes& L = W.L;
        // (8 lanes of slack: leg_band_avx512 stores whole compressed vectors)
        for (auto* b : {&L.v, &L.x, &L.uy, &L.g}) b->resize(lanes + 8);
        const std::size_t widest_pad = (widest + 7) & ~static_cast<std::size_t>(7);
        L.gx.resize(8 * widest_pad);
        L.t.resize(8 * widest_pad);
        L.ay.resize(8 * static_cast<std::size_t>(tallest));
        L.rows.resize(band);
        L.xs.resize(widest_pad);
        L.p.resize(lanes + 8);
        L.shrt.resize(lanes);
        std::uint32_t* shrt = L.shrt.data();
        for (int bnd = 0; bnd < nbands; ++bnd) {
            const int band_lo = jlo + bnd * band, band_hi = std::min(band_lo + band, jhi);  // its rows
            {  // the band's rows of the four planes start at 0
                const std::size_t r0 = static_cast<std::size_t>(band_lo) * nxp;
                const std::size_t r1 = static_cast<std::size_t>(band_hi) * nxp;
                for (int q = 0; q < n_stress; ++q) {
                    double* Sq = S + static_cast<std::size_t>(q) * plane;
                    std::fill(Sq + r0, Sq + r1, 0.0);
                }
            }
            for (std::size_t e = W.row_start[static_cast<std::size_t>(bnd)];
                 e < W.row_start[static_cast<std::size_t>(bnd) + 1]; ++e) {
                const std::uint32_t k = W.row_items[e];
                const LegItem& it = W.items[k];
                const int j_lo = std::max(W.item_rows[k].first, band_lo);
                const int j_hi = std::min(W.item_rows[k].second, band_hi - 1);
                // the table columns' x relative to the leg's start, units of w
                // (per band, in the thread's scratch: a table per leg took
                // 6 MB a frame)
                double* x = L.xs.data();
                for (int q = 0; q < it.nc; ++q) x[q] = colxw[static_cast<std::size_t>(it.c0 + q)] - it.ax;
                const int nrow = j_hi - j_lo + 1;
                double* uys = L.rows.data();
                for (int r = 0; r < nrow; ++r) uys[r] = grid.y(j_lo + r) * iw - it.ay;
                // the point of the leg's first table column in row j_lo
                const std::size_t first =
                    static_cast<std::size_t>(j_lo) * nxp + static_cast<std::size_t>(it.c0);
                const int b0 = it.i0 - it.c0;  // the box's first column in the table
                if (it.point) {
                    for (int r = 0; r < nrow; ++r) {
                        const double uy = uys[r];
                        const std::size_t row = first + static_cast<std::size_t>(r) * nxp;
                        for (int q = b0; q < b0 + it.ni; ++q) {
                            const double r2 = x[q] * x[q] + uy * uy;
                            if (r2 < c2) add_stress(S, plane, row + static_cast<std::size_t>(q), it, cg::exp_poly(-r2));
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
                // band: A holds the band's rows from Ab on)
                const int j_first = W.item_rows[k].first;
                if (use_gl) leg_tables(it, x, grid.y(j_first) * iw - it.ay, j_hi - j_first + 1, dcol, gl_ratio, L);
                const double* Ab = L.ay.data() + 8 * static_cast<std::size_t>(j_lo - j_first);
                std::size_t n = 0;
#if GRAINFLOW_CG_AVX512
                {
                    const int nblk = it.nc / 8;
                    if (nblk <= 8) {
                        const double C[4] = {it.cxx, it.cxy, it.cyx, it.cyy};
                        n = avx512::leg_band_avx512(x, nblk, b0, it.ni, uys, nrow, use_gl, it.lx, it.ly, it.hx, it.hy,
                                                    it.len, c2, L.gx.data(), Ab, C, S, plane, first, nxp,
                                                    L.x.data(), L.uy.data());
                    } else {  // wider than 64 columns (a leg much longer than the support): by rows
                        for (int r = 0; r < nrow; ++r)
                            n = leg_strip_row(x, uys[r], use_gl, it, c2, inv_dcol, cut, L.gx.data(),
                                              Ab + 8 * r, first + static_cast<std::size_t>(r) * nxp, S,
                                              plane, L, n);
                    }
                }
#else
                for (int r = 0; r < nrow; ++r)
                    n = leg_strip_row(x, uys[r], use_gl, it, c2, inv_dcol, cut, L.gx.data(), Ab + 8 * r,
                                      first + static_cast<std::size_t>(r) * nxp, S, plane, L, n);
#endif
                if (n == 0) continue;
                // exp(-perp^2) of the stream's points (the AVX-512 loop makes its own)
                // and their points (the AVX-512 loops find them from x and uy)
                [[maybe_unused]] const PointOf point_of{x[0], uys[0], inv_dcol, first, nxp};
#if GRAINFLOW_CG_AVX512
                if (!vector_ok)
                    for (std::size_t q = 0; q < n; ++q) L.p[q] = point_of(L.x[q], L.uy[q]);
                if (!vector_ok)
#endif
                for (std::size_t q = 0; q < n; ++q) {
                    const double perp = L.x[q] * it.hy - L.uy[q] * it.hx;
                    L.g[q] = cg::exp_poly(-(perp * perp));
                }
                // the values, branch-free: cg::clip_leg and cg::cut_interval's
                // erf form, written out; 0 outside the cut
                const double hx = it.hx, hy = it.hy, len = it.len;
                const double *lx = L.x.data(), *luy = L.uy.data();
                double* gq = L.g.data();
                double* v = L.v.data();
                const int nl = static_cast<int>(n);
                int q_done = 0, n_short = 0;
#if GRAINFLOW_CG_AVX512
                if (vector_ok)
                    q_done = avx512::leg_row_avx512(nl, lx, luy, gq, hx, hy, len, c2, v, shrt, n_short, point_of,
                                                    L.p.data());
#endif
                for (int q = q_done; q < nl; ++q) {
                    const double ux = lx[q], uy = luy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const double par = ux * hx + uy * hy;
                    const double half = std::sqrt(std::max(c2 - d2, 0.0));
                    const double lo = std::max(-par, -half), hi = std::min(len - par, half);
                    const double val = half_sqrt_pi * gq[q] * (cg::erf_from(erf, hi) - cg::erf_from(erf, lo));
                    const bool inside = d2 < c2, wide = hi - lo >= cg::cut_short_interval;
                    v[q] = (inside & wide) ? val : 0.0;
                    if (inside & !wide & (hi > lo)) shrt[n_short++] = static_cast<std::uint32_t>(q);
                }
                // short intervals (a leg grazing the cut circle): the Gauss rule
                for (int i_s = 0; i_s < n_short; ++i_s) {
                    const int q = static_cast<int>(shrt[i_s]);
                    const double ux = lx[q], uy = luy[q];
                    const double perp = ux * hy - uy * hx, d2 = perp * perp;
                    const cg::Clipped cl = cg::clip_leg(d2, ux * hx + uy * hy, len, c2);
                    v[q] = cl.len > 0 ? cg::cut_interval(cl.t_lo, cl.len, gq[q]) : 0.0;
                }
                // branch-free: points outside add 0
                for (std::size_t q = 0; q < n; ++q) add_stress(S, plane, L.p[q], it, v[q]);
            }
        }
    }

private:
    /// The Gauss rule's tables of a leg over nrow rows from the row at uy0 (its
    /// y relative to the leg's start, units of w):
    /// L.gx[gl_column(q, k, nc)] = exp(-(x_q - s_k l_x)^2) over the leg's table columns,
    /// L.ay[r * 8 + k] = W_k L exp(-(y_r - s_k l_y)^2) over the rows (units of w,
    /// relative to the leg's start; s_k, W_k = cg::gl8_s, gl8_w), each by the
    /// Gaussian recurrence from its first column or row (two exp per node, the
    /// rest products). legs_of_rows starts the rows at the leg's first row,
    /// whatever the band, so a row's values, and the fields' bits, do not
    /// depend on where the threads' rows and bands begin.
    static void leg_tables(const LegItem& it, const double* x, double uy0, int nrow, double step, double ratio,
                           Lanes& L) {
        // step: a column's (and row's) step in units of w, ratio = exp(-2 step^2): legs_of_rows'
#if GRAINFLOW_CG_AVX512
        avx512::gl_tables_avx512(x, it.nc, it.i0 - it.c0, it.ni, uy0, nrow, it.lx, it.ly, it.len, step, ratio, L.gx.data(),
                                 L.ay.data(), L.t.data());
#else
        for (int k = 0; k < 8; ++k) {
            auto run = [&](double u0, double l, int m, double* out, std::size_t stride, double scale) {
                const double d = u0 - cg::gl8_s[k] * l;
                double e = cg::exp_poly(-(d * d)), r = cg::exp_poly(-((d + d) * step + step * step));
                for (int q = 0; q < m; ++q, e *= r, r *= ratio) out[static_cast<std::size_t>(q) * stride] = scale * e;
            };
            run(uy0, it.ly, nrow, L.ay.data() + k, 8, cg::gl8_w[k] * it.len);
            run(x[0], it.lx, it.nc, L.gx.data() + static_cast<std::size_t>(k) * static_cast<std::size_t>(it.nc), 1,
                1.0);
        }
#endif
    }

    /// One grid row of a leg (uy: the row's y relative to the leg's start,
    /// units of w; row: the point of the leg's first table column), the
    /// columns of the strip |perp| < c around the leg's line inside its box
    /// (perp = ux hy - uy hx is linear in ux): interior points (within c of
    /// both ends) get the Gauss rule's value added to their stress sums; the
    /// rest of the capsule (within c of the leg) is appended to the stream
    /// L.x, L.uy, L.p for the erf form. Returns the stream's length.
    /// avx512::leg_band_avx512 does the same by blocks of 8 columns.
    static std::size_t leg_strip_row(const double* x, double uy, bool use_gl, const LegItem& it, double c2,
                                     double inv_dcol, double cut, const double* G, const double* Arow,
                                     std::size_t row, double* S, std::size_t plane, Lanes& L, std::size_t n) {
        const int b0 = it.i0 - it.c0;
        int q0 = b0, q1 = b0 + it.ni;
        if (std::fabs(it.hy) > 1e-12) {
            const double a = (uy * it.hx - cut) * it.inv_hy, b = (uy * it.hx + cut) * it.inv_hy;
            const double lo = std::min(a, b), hi = std::max(a, b);  // ux range
            q0 = std::max(q0, static_cast<int>(std::floor((lo - x[0]) * inv_dcol)));
            q1 = std::min(q1, static_cast<int>(std::ceil((hi - x[0]) * inv_dcol)) + 1);
        } else if (std::fabs(uy * it.hx) >= cut) {
            return n;
        }
        const double uyb = uy - it.ly;
        for (int q = q0; q < q1; ++q) {
            const double ux = x[q], ub = ux - it.lx;
            const double da = ux * ux + uy * uy, db = ub * ub + uyb * uyb;
            const bool ina = da < c2, inb = db < c2;
            if (use_gl && ina && inb) {
                double J = Arow[0] * G[gl_column(q, 0, it.nc)];
                for (int k = 1; k < 8; ++k) J = J + Arow[k] * G[gl_column(q, k, it.nc)];
                add_stress(S, plane, row + static_cast<std::size_t>(q), it, J);
                continue;
            }
            const double perp = ux * it.hy - uy * it.hx, par = ux * it.hx + uy * it.hy;
            if (ina || inb || (perp * perp < c2 && par > 0 && par < it.len)) {
                L.x[n] = ux;
                L.uy[n] = uy;
                L.p[n] = row + static_cast<std::size_t>(q);
                ++n;
            }
        }
        return n;
    }

    /// Where the Gauss rule's column table (leg_tables) holds node k of table
    /// column q: by blocks of 8 columns for the AVX-512 loop, node-major otherwise.
    static std::size_t gl_column(int q, int k, int nc) {
#if GRAINFLOW_CG_AVX512
        (void)nc;
        return 64 * static_cast<std::size_t>(q / 8) + 8 * static_cast<std::size_t>(k) + static_cast<std::size_t>(q % 8);
#else
        return static_cast<std::size_t>(k) * static_cast<std::size_t>(nc) + static_cast<std::size_t>(q);
#endif
    }

    /// Adds v times the leg's four coefficients to point p's stress sums (the
    /// four stress planes, plane points apart).
    static void add_stress(double* S, std::size_t plane, std::size_t p, const LegItem& it, double v) {
        S[p] += it.cxx * v;
        S[p + plane] += it.cxy * v;
        S[p + 2 * plane] += it.cyx * v;
        S[p + 3 * plane] += it.cyy * v;
    }

    std::vector<LegWork> work_;  // one per thread
    RowSplit split_;             // the threads' rows
};

}  // namespace cg
}  // namespace grainflow::observe
