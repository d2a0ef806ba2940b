// Influence region of a hole (paper, section 4, steps 1-3): the input points around a hole's
// rim that the smooth patch is fitted to.
#pragma once

#include "mend/interrupter.h"
#include "mend/geometry/neighbors.h"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace mend {

struct InfluenceOptions {
    /// Weights of roughness and curvature in R (the paper's alpha + beta = 1).
    double alpha = 0.5;
    double beta = 0.5;
    /// Units of R. The paper's R = alpha*E + beta*k mixes a squared length (E) and an inverse
    /// length (k). We use dimensionless forms: E' = sqrt(E) / |E| (the loop's distance spread
    /// about its plane, in spacings) and k' = k * |E| (turning per spacing of loop: ~0 for a
    /// smooth rim, ~1 for a zig-zag), and R = |E| * (baseOffset + roughnessGain *
    /// (alpha*E' + beta*k')). So a flat round hole gets R ~ baseOffset spacings and R grows
    /// with the roughness of the rim, both out of and within its plane.
    /// baseOffset 8 rather than "a few": the ring is all the RBF sees of the surface, and on the
    /// completion benchmark 8 spacings gave a geometric-mean error of 1.28x Poisson's against
    /// 1.61x with 4 (the coarse levels need enough of the surface to find its course).
    double baseOffset = 8.0;
    double roughnessGain = 4.0;
    /// R is clamped to [minOffset, maxOffset] spacings (a rim so rough that R would swallow
    /// the model is still bounded).
    double minOffset = 3.0;
    double maxOffset = 30.0;
    /// k is measured at the scale of a few spacings: the turning angle at knot i is taken
    /// between the chords to the knots curvatureStride before and after it, over their mean
    /// length. Stride 1 would measure the sampling's zig-zag (any traced rim of a jittered
    /// scan turns ~30 degrees per knot) rather than the shape of the rim.
    int curvatureStride = 3;
    /// Neighbours per point in the graph along which the region grows from the rim.
    int graphK = 10;
    /// Graph edges longer than this many spacings are not followed (they jump gaps).
    double maxEdge = 3.0;
    /// Graph edges between points whose normals agree less than this cosine are not followed:
    /// the two sheets of a thin object face opposite ways, so the region stays on the rim's side.
    double minNormalCos = 0.3;
    /// Points whose normal makes more than acos(minRimNormalCos) with the rim's mean normal are
    /// not part of the region: they face away from the hole (the far side of a thin part such as
    /// an ear, reached around its edge), and a patch fitted to them bends towards that side.
    double minRimNormalCos = 0.0;
    /// The rim is one-sided when its mean normal is at least this long (unit normals): the test
    /// above then uses that mean. Below it the rim's normals spread over more than a hemisphere
    /// (a cut across the tip of an ear: 0.16 on the demo's, 0.6-1.0 on every other hole of the
    /// benchmark and demo) and each point is tested against the rim point its growth started from.
    double oneSidedRim = 0.5;
};

/// A hole's influence region and the reference frame it was measured in.
struct InfluenceRegion {
    std::vector<int32_t> points;  ///< input point indices, sorted (the loop points included)
    std::vector<int32_t> loop;    ///< the loop as given (rim point indices in order)
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< centroid of the loop points
    Eigen::Vector3d axisU = Eigen::Vector3d::UnitX();  ///< reference plane (PCA of the loop)
    Eigen::Vector3d axisV = Eigen::Vector3d::UnitY();
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< plane normal (smallest eigenvector)
    std::vector<Eigen::Vector2d> loop2d;  ///< loop projected onto the plane, loop order
    std::vector<Eigen::Vector2d> hull2d;  ///< convex hull of loop2d, counter-clockwise
    double variance = 0.0;   ///< E: variance of the loop points' signed distances to the plane
    double curvature = 0.0;  ///< k: mean curvature of the loop as a curve (1 / length)
    double offset = 0.0;     ///< R: offset of the hull (scene units)
    double spacing = 0.0;    ///< |E| used (mean nearest-neighbour distance along the loop)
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
/// the loop's knots (chords curvatureStride knots long); (3) the loop is projected onto the plane, its convex hull offset by R
/// (see InfluenceOptions for the units). Candidates are the input points within a ball around
/// the hull whose projection lies within R of the hull. The region is the candidates reached
/// from the loop through the kNN graph over candidates (edges shorter than maxEdge spacings,
/// normals agreeing when given): this keeps the surface on the rim's side and drops points
/// of the far side of a sphere or of a thin sheet, whose projection may fall inside the hull.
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
                                       const std::vector<int32_t>& loop, double spacing,
                                       const InfluenceOptions& options = {});

}  // namespace mend
