// Boundary probability per point (Bendels, Schnabel, Klein 2006, "Detecting holes in point set
// surfaces"): how likely a point lies on the rim of a hole or on the border of an open scan.
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/holes/sampling_regularity.h"
#include "mend/interrupter.h"

#include <algorithm>
#include <vector>

namespace mend {

struct BoundaryOptions {
    /// Neighbours per point, projected onto the point's tangent plane. 16 sees a gap of one
    /// missing row of points while staying local (Bendels et al. use 12-20).
    int k = 16;
};

/// Unit tangent-plane directions of some of a cloud's points, sorted by point.
struct SparseDirections {
    std::vector<PointIndex> points;  ///< increasing
    RowMatrixX3f directions;         ///< one row per entry of `points`

    /// The entry of point p, or -1 when it has none.
    Eigen::Index find(PointIndex p) const {
        const auto it = std::lower_bound(points.begin(), points.end(), p);
        return it != points.end() && *it == p ? static_cast<Eigen::Index>(it - points.begin()) : -1;
    }
    std::size_t size() const { return points.size(); }
};

/// Everything the boundary stage measures per point; the loop stage reuses it.
///
/// A point's inward direction is the unit tangent-plane direction from it towards the centroid
/// of its projected neighbours: it points INTO the surface, away from a hole (zero when
/// undefined). The field does not hold one per point (12 bytes a point, read on the loop
/// stage's few candidates only): inwardDirections measures them again, as the first look did,
/// except where the second look replaced them (`remeasuredInward`).
struct BoundaryField {
    /// Neighbours per point the field was measured with (BoundaryOptions::k).
    int k = BoundaryOptions{}.k;
    /// Combined probability in [0, 1].
    std::vector<float> probability;
    /// The inward directions of the points whose measures the second look replaced.
    SparseDirections remeasuredInward;
    /// Distance of each point to its nearest other point (for local spacing).
    std::vector<float> nearestDistance;
    /// Density spacing of each point from its k-th neighbour's distance (sampling_regularity.h):
    /// with nearestDistance it tells how regular the sampling is.
    std::vector<float> densitySpacing;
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
///  - P = w_a P_angle + w_h P_halfdisc + w_s P_shape (weights 0.5, 0.3, 0.2: the angle
///    criterion is the most reliable alone, the shape criterion the noisiest).
/// @param[in] tree kd-tree over the cloud
/// @param[in] normals unit normals, one per tree point (orientation does not matter)
/// @param[in] options neighbourhood size
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
/// Throws InputError when the cloud has fewer than k + 1 points or the normals do not match.
BoundaryField computeBoundaryField(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryOptions& options = {},
                                   Interrupter* interrupter = nullptr);

/// The second look at likely boundary points (probability at least 0.45): each is measured
/// again with its reverse neighbours (the points within their own k-th neighbour distance of
/// it, up to 3 of its own k-th distances away) added to its k nearest, and takes the new
/// probability and inward direction when that narrows its largest angular gap by a quarter or
/// more. At a density step (two scans of different resolution side by side) the dense side's k
/// nearest all lie on the dense side, so it looks like a border; the sparse points across the
/// step do have it among their neighbours. A rim's gap is the hole: nothing there has the rim
/// point as a neighbour.
/// @param[in] tree, normals, options as for computeBoundaryField
/// @param[in,out] field the measures of computeBoundaryField (its densitySpacing is used)
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
void refineWithReverseNeighbors(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryOptions& options,
                                BoundaryField& field, Interrupter* interrupter = nullptr);

/// The inward directions of `points`: the second look's where it replaced a point's measures,
/// else measured on the point's k nearest others as computeBoundaryField does (bit for bit).
/// @param[in] tree, normals as for computeBoundaryField; @param[in] field its result
RowMatrixX3f inwardDirections(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                              const std::vector<PointIndex>& points);

/// Only the combined probability of computeBoundaryField followed by
/// refineWithReverseNeighbors (same parameters).
std::vector<float> boundaryProbability(const KdTree& tree, const RowMatrixX3f& normals,
                                       const BoundaryOptions& options = {}, Interrupter* interrupter = nullptr);

}  // namespace mend
