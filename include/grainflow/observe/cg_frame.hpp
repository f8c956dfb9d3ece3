#pragma once
// cg::FramePlanes: one frame's sums on the coarse-graining grid, the planes
// that the circle sums (cg_circle_sums.hpp) and the leg integrals
// (cg_leg_integrals.hpp) write and the frame accumulator (cg_accumulator.hpp)
// reads at the end of the frame. One plane per sum, each the grid's points
// with the rows padded to GridLayout::row_stride() points (cg_grid.hpp), so that
// circles and legs write whole aligned blocks of 8 columns.
#include <Eigen/Core>
#include <cstddef>

namespace grainflow::observe::cg {

// per-frame sums over circles: circles(point, q), one plane each
enum FrameSum : int {
    f_phi, f_phi_x, f_phi_y,         // phi, grad phi
    f_px, f_py,                      // momentum (area-weighted velocity)
    f_px_x, f_px_y, f_py_x, f_py_y,  // grad p: d p_x / dx, d p_x / dy, ...
    f_om, f_om2,                     // sum A w W, sum A w^2 W
    f_vxx, f_vxy, f_vyy,             // sum A v v W
    n_frame
};
// contact stress components: stress(point, q), one plane each
enum StressSum : int { s_xx, s_xy, s_yx, s_yy, n_stress };

struct FramePlanes {
    Eigen::ArrayXXd circles;  ///< (plane, n_frame): this frame's sums over circles, rows padded to row_stride()
    /// (plane, n_stress): this frame's contact stress, one plane per component,
    /// its rows padded to row_stride() points (aligned blocks of 8 for the legs)
    Eigen::ArrayXXd stress;

    FramePlanes() = default;
    /// Both zeroed, `plane` points each (GridLayout::plane_points()).
    explicit FramePlanes(std::size_t plane) {
        circles.setZero(static_cast<Eigen::Index>(plane), n_frame);
        stress.setZero(static_cast<Eigen::Index>(plane), n_stress);
    }
};

}  // namespace grainflow::observe::cg
