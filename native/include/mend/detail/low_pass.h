// The low-pass part of a displacement field over a hole's new points: what a local quadric of
// the displaced surface's points within a window sees of it. Detail may move relief only, so the
// detail stage takes this part out before it moves any point.
#pragma once

#include "mend/geometry/neighbors.h"

#include <vector>

namespace mend {

/// The linear map d -> L d, (L d)(s) = the value at new point s of the least-squares height
/// quadric, in s's tangent plane, of the displacements of every point within `window` of s that
/// faces s's way: the new points with their displacements, the input points with 0 (they never
/// move). Rows with fewer than 12 such points (twice the quadric's coefficients) are empty.
class LowPassOperator {
  public:
    /// @param[in] points, normals   the new points and their unit normals
    /// @param[in] input, inputNormals, inputTree the input cloud (fixed points, displacement 0)
    /// @param[in] window            radius of the quadric's window (length units)
    LowPassOperator(const RowMatrixX3f& points, const RowMatrixX3f& normals, const KdTree& pointTree,
                    const RowMatrixX3f& input, const RowMatrixX3f& inputNormals, const KdTree& inputTree, float window);

    /// L d, one value per new point.
    std::vector<float> apply(const std::vector<float>& displacement) const;
    /// L^T v.
    std::vector<float> applyTransposed(const std::vector<float>& values) const;
    /// Replaces d by the x nearest it with a small low-pass part: the minimum of
    /// |x - d|^2 + penalty |L x|^2 (conjugate gradients, at most maxIterations), so that L x is
    /// about 1 / penalty of L d where L sees d, and x = d where it does not.
    void removeFrom(std::vector<float>& displacement, double penalty, int maxIterations) const;

  private:
    std::vector<int64_t> begin_;  ///< row s: entries [begin_[s], begin_[s + 1])
    std::vector<PointIndex> column_;
    std::vector<float> weight_;
};

}  // namespace mend
