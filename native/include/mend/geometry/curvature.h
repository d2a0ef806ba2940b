// Mean curvature per point by a local quadric fit (needed by the trilateral operator).
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/interrupter.h"

namespace mend {

struct CurvatureOptions {
    /// Neighbours in the quadric fit. The fit has 6 unknowns; 16 (plus the point itself)
    /// leaves it well determined under noise while staying local, and matches the normals' k
    /// so that one kNN query serves both.
    int k = 16;
};

/// Mean curvature H at each point from the quadric w = a u^2 + b uv + c v^2 + d u + e v + f
/// fitted in the frame of the point's normal. Sign: positive where the surface bends away from
/// the normal (a sphere with outward normals has H = +1/r everywhere).
/// @param[in] normals unit normals, one per tree point (oriented; the sign of H follows them)
std::vector<float> meanCurvature(const KdTree& tree, const RowMatrixX3f& normals, const CurvatureOptions& options = {},
                                 Interrupter* interrupter = nullptr);

/// The same from precomputed neighbourhoods (KdTree::knnSelf); the point itself is added.
std::vector<float> meanCurvature(const RowMatrixX3f& points, const RowMatrixX3f& normals,
                                 const Neighborhoods& neighbors, Interrupter* interrupter = nullptr);

}  // namespace mend
