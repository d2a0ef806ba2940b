// Influence region of a hole (paper, section 4, steps 1-3): the input points around a hole's
// rim that the smooth patch is fitted to.
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/interrupter.h"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace mend {

struct InfluenceOptions {
    /// R of a flat round hole, in spacings: the ring is all the RBF sees of the surface, and
    /// its coarse levels need enough of it to find the surface's course (wider for a hole
    /// across a bend, narrower to keep unrelated surface out of the fit).
    double baseOffset = 8.0;
};

/// A hole's influence region and the reference frame it was measured in.
struct InfluenceRegion {
    std::vector<PointIndex> points;                    ///< input point indices, sorted (the loop points included)
    std::vector<PointIndex> loop;                      ///< the loop as given (rim point indices in order)
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< centroid of the loop points
    Eigen::Vector3d axisU = Eigen::Vector3d::UnitX();  ///< reference plane (PCA of the loop)
    Eigen::Vector3d axisV = Eigen::Vector3d::UnitY();
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< plane normal (smallest eigenvector)
    std::vector<Eigen::Vector2d> loop2d;                ///< loop projected onto the plane, loop order
    std::vector<Eigen::Vector2d> hull2d;                ///< convex hull of loop2d, counter-clockwise
    double variance = 0.0;   ///< E: variance of the loop points' signed distances to the plane
    double curvature = 0.0;  ///< k: mean curvature of the loop as a curve (1 / length)
    double offset = 0.0;     ///< R: offset of the hull (scene units)
    double spacing = 0.0;    ///< |E| used (mean nearest-neighbour distance along the loop)

    /// Coordinates of x in the reference plane (axisU, axisV about origin).
    Eigen::Vector2d project(const Eigen::Vector3d& x) const {
        const Eigen::Vector3d d = x - origin;
        return Eigen::Vector2d(d.dot(axisU), d.dot(axisV));
    }
};

/// Which points lie in the offset hull's projection, in plane coordinates: the signed
/// distance of a 2D point to a convex counter-clockwise polygon (negative inside).
double signedDistanceToConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& point);

/// Whether a 2D point lies inside a closed polygon (even-odd rule; self-intersections allowed).
bool insidePolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& point);

/// The influence region of one hole.
///
/// Steps: (1) reference plane by PCA of the loop points B; (2) E = variance of the distances
/// of B to the plane, k = mean |turning angle| / (mean of the two adjacent chord lengths) over
/// the loop's knots (chords 3 knots long, so that the sampling's zig-zag is not measured);
/// (3) the loop is projected onto the plane and its convex hull offset by R. The paper's
/// R = alpha E + beta k mixes a squared length and an inverse length; Mend uses E' = sqrt(E) /
/// |E| (the rim's spread about its plane, in spacings) and k' = k |E| (turning per spacing),
/// R = |E| clamp(baseOffset + 4 (E' + k') / 2, 3, 30): a flat round hole gets baseOffset
/// spacings, a rough rim more. Candidates are the input points within a ball around the hull
/// whose projection lies within R of the hull. The region is the candidates reached from the
/// loop through the 10-nearest-neighbour graph over candidates (edges shorter than 3 spacings,
/// normals agreeing by a cosine of 0.3 when given): this keeps the surface on the rim's side and
/// drops points of the far side of a sphere or of a thin sheet, whose projection may fall
/// inside the hull. Points facing away from the rim's mean normal (the far side of a thin part
/// reached round its edge) are left out too; on a rim whose normals spread over more than a
/// hemisphere (mean normal shorter than 0.5, a cut across the tip of an ear) each point is
/// tested against the rim point its growth started from.
/// Points just inside a loosely traced rim are kept (they are surface too), so "between the
/// loop and the hull" is decided by connectivity, not by a point-in-loop test.
/// Cost: a ball query and a kNN over the candidates, so it follows the region, not the cloud.
/// @param[in] tree kd-tree over the input cloud
/// @param[in] normals unit oriented normals of the input (may be empty: no normal test)
/// @param[in] loop ordered rim point indices (at least 3)
/// @param[in] spacing |E| near the hole (<= 0: measured from the loop's nearest neighbours)
/// @param[in] options offset and graph parameters
/// Throws InputError for a loop of fewer than 3 points or an index out of range.
InfluenceRegion computeInfluenceRegion(const KdTree& tree, const RowMatrixX3f& normals,
                                       const std::vector<PointIndex>& loop, double spacing,
                                       const InfluenceOptions& options = {});

}  // namespace mend
