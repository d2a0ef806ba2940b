// Roughness as the residual of local quadrics: the measure the detail stage bounds its relief
// with and the smooth completion weighs a ring's shape against its relief with (and the one
// the benchmark's and the tests' detail ratio compare).
#pragma once

#include "mend/geometry/neighbors.h"

#include <vector>

namespace mend {

/// Mean squared residuals of the least-squares height-field quadric w = a u^2 + b uv + c v^2 +
/// d u + e v + f of a point set in the PCA frame of its positions (u, v divided by `scale`):
/// uu of the heights as given; with `offsets` (per point of `points`, along `directions`)
/// added s times, the mean squared residual is uu + 2 s uv + s^2 vv (the fit is linear in the
/// heights).
struct QuadricResidual {
    double uu = 0.0, uv = 0.0, vv = 0.0;
    bool measured = false;  ///< false below 12 points (twice the quadric's coefficients)
};

/// @param[in] points    positions indexed by `members`
/// @param[in] members   the point set, `count` indices
/// @param[in] scale     divides u and v (conditioning only: the residual does not depend on it)
/// @param[in] offsets   optional, one per point of `points`
/// @param[in] directions required with offsets, one unit direction per point of `points`
QuadricResidual quadricResidual(const RowMatrixX3f& points, const int32_t* members, int64_t count, double scale,
                                const std::vector<float>* offsets = nullptr, const RowMatrixX3f* directions = nullptr);

/// The mean over centres of quadricResidual of the points within `radius` of each (centres
/// with fewer than 12 points left out; `centres` counts the others). With s = 0 the square
/// root of uu is the roughness over that window.
struct RoughnessTerms {
    double uu = 0.0, uv = 0.0, vv = 0.0;
    int centres = 0;
};

/// Parallel over the centres, summed in centre order (deterministic).
RoughnessTerms quadricRoughnessTerms(const RowMatrixX3f& points, const KdTree& tree, const RowMatrixX3f& centres, float radius,
                                     const std::vector<float>* offsets = nullptr, const RowMatrixX3f* directions = nullptr);

}  // namespace mend
