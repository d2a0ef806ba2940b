// Detail texture of input points (paper eq. 2): the relief of each point over its smooth
// neighbourhood, by the trilateral filtering operator or the uniform Laplacian.
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/interrupter.h"

#include <vector>

namespace mend {

/// Weights of the neighbourhood mean in eq. 2.
enum class DetailOperator {
    Trilateral,  ///< w = w_c(distance) * w_s(normal offset) * w_h(curvature difference)
    Laplacian,   ///< w = 1 (uniform Laplacian coordinates over the k nearest neighbours)
};

struct DetailTextureOptions {
    DetailOperator op = DetailOperator::Trilateral;
    /// Neighbours of eq. 2 (N_k(p_i)). 16 is about 2.3 spacings: the scale of the relief the
    /// texture describes (counts, not lengths, so it follows the density).
    int k = 16;
    /// Neighbours of the wide quadric standing for the smooth base surface (radius about 7
    /// spacings): its curvature term is subtracted from c (so that a sphere or any smooth
    /// surface has detail ~0), and the point's height above it is the relief height. Must
    /// exceed k; wider keeps larger relief, narrower follows the shape.
    int baseK = 160;
};

/// Per-point results, in the order of the query points.
struct DetailTexture {
    /// The detail texture: detail = -(c_paper - c_base). Positive on a bump (a point above its
    /// smooth neighbourhood along its normal), negative in a groove.
    std::vector<float> detail;
    /// Height of the point above the wide base quadric fitted to its baseK neighbours (the
    /// point itself left out), along its normal: the relief in length units.
    std::vector<float> relief;
    /// Mean curvature from the small (16-neighbour) quadric (positive where the surface bends
    /// away from the normal, as mend::meanCurvature).
    std::vector<float> meanCurvature;
};

/// Detail texture of selected points of a cloud.
/// @param[in] positions   all points of the cloud (the tree's points)
/// @param[in] normals     unit normals, oriented, one per point
/// @param[in] tree        kd-tree over `positions`
/// @param[in] queryPoints indices of the points to evaluate; empty = every point
/// @param[in] options     operator and neighbourhood sizes
/// @param[in] interrupter progress / cancel (may be null)
/// Neighbours outside `queryPoints` take part in the means; their curvature (for w_h) is taken
/// equal to the query point's, which is exact on the interior of a query region. The feature
/// curvature of w_h comes from a quadric over the 16 nearest neighbours; both quadrics leave out
/// neighbours facing the other way (the far side of a thin part).
DetailTexture computeDetailTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const KdTree& tree,
                                   const std::vector<PointIndex>& queryPoints, const DetailTextureOptions& options = {},
                                   Interrupter* interrupter = nullptr);

}  // namespace mend
