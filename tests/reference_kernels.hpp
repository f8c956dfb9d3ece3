#pragma once
// The reference kernels the tests hold the step's kernels to, bit for bit
// (tests/contact/pair_kernel_rows.cpp, tests/parallel/threads.cpp): the
// gathering pair kernel the row kernel (include/grainflow/detail/circle_rows.hpp)
// replaced, the list-order scatter of the pair forces, and one side of a pair's
// scatter. Test code only: the library's step uses none of them.
#include <array>
#include <cstddef>

#include <grainflow/detail/step_kernels.hpp>

namespace grainflow::reference {

using detail::contact_response;
using detail::ContactOut;
using detail::force_width;
using detail::store_response;

/// Phase 1 of the pair loop over all listed pairs, with gathers of the circle
/// columns (AVX2/AVX-512): the step's kernel until the row kernel
/// (circle_rows.hpp) replaced it, now the reference that
/// tests/contact/pair_kernel_rows.cpp holds that one to, bit for bit. Every
/// argument a separate restrict pointer, so that the compiler sees no
/// aliasing and vectorises it. The partner is circle Bi[k]; the response is
/// contact_response.
template <bool Uniform, class Law, std::size_t H>
[[gnu::noinline]] void pair_kernel(const Law& law_in, double dt, std::size_t np, const index_t* __restrict A,
                                   const index_t* __restrict Bi, const double* __restrict r_eff,
                                   const double* __restrict m_eff, const double* __restrict x,
                                   const double* __restrict y, const double* __restrict vx, const double* __restrict vy,
                                   const double* __restrict w, const double* __restrict rad, double r_u, double r_eff_u,
                                   double m_eff_u, double* __restrict ofx, double* __restrict ofy,
                                   double* __restrict onxft, std::array<double*, H> hist) {
    const Law law = law_in;
    for (std::size_t k = 0; k < np; ++k) {
        const auto i = static_cast<std::size_t>(A[k]), j = static_cast<std::size_t>(Bi[k]);
        const double rx = x[i] - x[j], ry = y[i] - y[j];
        double ra, rb, re, me;
        if constexpr (Uniform) {
            ra = rb = r_u;
            re = r_eff_u;
            me = m_eff_u;
        } else {
            ra = rad[i];
            rb = rad[j];
            re = r_eff[k];
            me = m_eff[k];
        }
        std::array<double, H> h;
        for (std::size_t q = 0; q < H; ++q) h[q] = hist[q][k];
        const ContactOut o =
            contact_response(law, dt, rx, ry, ra + rb, re, me, vx[i] - vx[j], vy[i] - vy[j], ra * w[i] + rb * w[j], h);
        store_response<Law, H>(o, h, k, ofx, ofy, onxft, hist);
    }
}

/// Phase 2 of the pair loop: adds every pair's force to its two circles
/// (Newton's third law) in list order; torques -R n x F_t on each.
template <bool Uniform>
[[gnu::noinline]] void scatter_pair_forces(std::size_t np, const index_t* __restrict A, const index_t* __restrict Bi,
                                           const double* __restrict ofx, const double* __restrict ofy,
                                           const double* __restrict onxft, const double* __restrict rad, double r_u,
                                           double* __restrict fx, double* __restrict fy, double* __restrict tq) {
    for (std::size_t k = 0; k < np; ++k) {
        const auto i = static_cast<std::size_t>(A[k]), j = static_cast<std::size_t>(Bi[k]);
        fx[i] += ofx[k];
        fy[i] += ofy[k];
        fx[j] -= ofx[k];
        fy[j] -= ofy[k];
        if constexpr (Uniform) {
            tq[i] -= r_u * onxft[k];
            tq[j] -= r_u * onxft[k];
        } else {
            tq[i] -= rad[i] * onxft[k];
            tq[j] -= rad[j] * onxft[k];
        }
    }
}

/// One side of pair k's scatter onto the circle's force row (circle_rows.hpp:
/// fx, fy, torque, scratch): the force on `a` (side 0) or its opposite on `b`
/// (side 1), and the torque -R n x F_t; the same operations as
/// scatter_pair_forces does for that circle. The tests' reference for a split
/// scatter (the step's deferred sides are rows the fused scatter kept).
template <bool Uniform>
inline void scatter_pair_side(std::size_t k, int side, const index_t* A, const index_t* Bi, const double* ofx,
                              const double* ofy, const double* onxft, const double* rad, double r_u, double* F) {
    const auto i = static_cast<std::size_t>(side == 0 ? A[k] : Bi[k]);
    double* r = F + force_width * i;
    if (side == 0) {
        r[0] += ofx[k];
        r[1] += ofy[k];
    } else {
        r[0] -= ofx[k];
        r[1] -= ofy[k];
    }
    r[2] -= (Uniform ? r_u : rad[i]) * onxft[k];
}

}  // namespace grainflow::reference
