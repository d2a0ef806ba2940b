// Boundary probability per point (Bendels, Schnabel, Klein 2006, "Detecting holes in point set
// surfaces"): how likely a point lies on the rim of a hole or on the border of an open scan.
#pragma once

#include "mend/interrupter.h"
#include "mend/neighbors.h"

#include <vector>

namespace mend {

struct BoundaryOptions {
    /// Neighbours per point, projected onto the point's tangent plane. 16 sees a gap of one
    /// missing row of points while staying local (Bendels et al. use 12-20).
    int k = 16;
    /// Weights of the three criteria; they are normalised to sum 1. The angle criterion is the
    /// most reliable alone (a gap is a gap whatever the density), the half-disc criterion
    /// separates the rim from the row just inside it, and the shape criterion is the noisiest.
    double angleWeight = 0.5;
    double halfDiscWeight = 0.3;
    double shapeWeight = 0.2;
};

/// Everything the boundary stage measures per point; the loop stage reuses it.
struct BoundaryField {
    /// Combined probability in [0, 1].
    std::vector<float> probability;
    /// Unit tangent-plane direction from the point towards the centroid of its projected
    /// neighbours: it points INTO the surface, away from a hole (zero when undefined).
    RowMatrixX3f inward;
    /// Distance of each point to its nearest other point (for local spacing).
    std::vector<float> nearestDistance;
    /// Distance of each point to its k-th nearest other point: the reach of the neighbourhood
    /// the criteria saw (about 2.3 spacings at k = 16, whatever the sampling's regularity).
    std::vector<float> neighbourhoodRadius;
    /// Square root of the area per sample around each point: the tangent-plane disc the k
    /// neighbours reach, less the sector of their largest angular gap, over k. Unlike the
    /// nearest-neighbour distance it does not depend on how regular the sampling is (white noise
    /// has half the nearest-neighbour distance of a blue-noise sampling of the same density),
    /// and a point on a border, whose neighbours fill half a disc, gets the interior's value.
    std::vector<float> sampleSpacing;
};

/// The three criteria and the combined boundary probability of every point.
/// Per point p with normal n and its k nearest neighbours q_j projected onto the plane of n:
///  - angle: g = largest angular gap between consecutive q_j around p;
///    P_angle = clamp((g - 2pi/k) / (pi - 2pi/k)).
///  - half disc: mu = centroid of the projected q_j, r = largest projected distance;
///    P_halfdisc = clamp(|mu - p| / (4r / 3pi)), 1 for a point on a straight border.
///  - shape: ratio t = l1/l2 of the eigenvalues of the projected neighbours' 2x2 covariance.
///    The ideal shapes are a line (t = 0), a half disc (t_b = 0.2795, the boundary) and a disc
///    (t = 1, the interior); P_shape is the half disc's barycentric coordinate on that segment.
///  - P = w_a P_angle + w_h P_halfdisc + w_s P_shape.
/// @param[in] tree kd-tree over the cloud
/// @param[in] normals unit normals, one per tree point (orientation does not matter)
/// @param[in] options neighbourhood size and weights
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
/// Throws InputError when the cloud has fewer than k + 1 points or the normals do not match.
BoundaryField computeBoundaryField(const KdTree& tree, const RowMatrixX3f& normals,
                                   const BoundaryOptions& options = {},
                                   Interrupter* interrupter = nullptr);

/// Gap evidence: how strongly the sampling around a point says that surface is missing there.
struct GapOptions {
    /// Radius of the largest empty ball searched, in neighbourhood radii (see
    /// BoundaryField::neighbourhoodRadius; about 2.3 sample spacings), so about 6 spacings. A
    /// ball that reaches it is open, as beyond the border of an open scan: it counts as missing
    /// surface without a density to compare with. This bounds the density steps that are told
    /// from a border: the empty balls the sparse side of a step leaves against the dense side
    /// are at most about 1.5 sparse spacings wide (white noise; less for regular samplings), so
    /// they stay below the reach for steps up to about ((2.5 * 2.3) / 1.5)^2 = 14 : 1 in density.
    /// The search costs (2 reach)^2 neighbourhoods per open point.
    double reach = 2.5;
    /// Outer radius, in ball radii, of the shell around the empty ball whose samples give the
    /// density the ball would have been sampled at. 3 makes each half of the shell 4 times the
    /// ball's area (a count of a few tens for a hole that matters, so little counting noise) and
    /// reaches past the arms of a star-shaped hole to the surface around them (a thinner shell
    /// around a star's central ball lies half in its arms and undercounts).
    double surround = 3.0;
};

/// For each point of `which`, the expected number of samples missing from the largest empty
/// ball touching it: +infinity when the ball is open (reaches GapOptions::reach), 0 when the
/// point has no usable neighbourhood.
///
/// The ball is centred in the point's tangent plane, touches the point and holds no other
/// sample (3-D distances, so samples across a thin part do not close it). The largest one is
/// found exactly: the inversion about p, y = x_tangent / |x|^2, maps these balls to half-planes,
/// and the ball of radius t in direction d is empty iff every y . d <= 1 / (2t); so the largest
/// ball is given by the edge of the convex hull of the inverted neighbours nearest to the
/// origin, and it is open when p lies outside that hull (a point on the convex border of its
/// neighbourhood). It is one of the Delaunay circles through p.
/// The density the ball would have been sampled at comes from the samples in the shell around
/// it (out to `surround` ball radii), counted on either side of the plane through the ball's
/// centre that splits the shell across its imbalance (the direction of its centroid, in the
/// tangent plane); the sparser side counts. Next to a density step that is the sparse side,
/// whose own spacing explains the ball; around a hole, both sides are the surface around it.
/// Expected samples = (the sparser side's count) * 2 / (surround^2 - 1).
/// An open ball is first probed in the middle of the directions it may take: a ball of the
/// reach's radius there that holds no sample proves it open without the wide search.
/// @param[in] tree kd-tree over the cloud
/// @param[in] normals unit normals, one per tree point (a zero normal: the neighbours' plane)
/// @param[in] field the boundary stage's measures (neighbourhood radii)
/// @param[in] which the points to measure
/// @param[in] options search reach and shell size
std::vector<float> missingSamples(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                                  const std::vector<int32_t>& which, const GapOptions& options = {});

/// Only the combined probability of computeBoundaryField (same parameters).
std::vector<float> boundaryProbability(const KdTree& tree, const RowMatrixX3f& normals,
                                       const BoundaryOptions& options = {},
                                       Interrupter* interrupter = nullptr);

}  // namespace mend
