// Patching units (paper 5.2): overlapping clusters by region growing (Pauly, Gross, Kobbelt
// 2002); a grown cluster holding a smooth completed point is a unit of the target texture.
#pragma once

#include "mend/interrupter.h"
#include "mend/types.h"

#include <vector>

namespace mend {

struct PatchingUnitOptions {
    /// s: a cluster stops growing when its bounding-sphere radius R_c (about its centroid)
    /// would exceed s * |E|. Paper range [1.7, 4]; 2 gives ~15 points per cluster. Larger
    /// units copy larger pieces of relief (and blend more where they overlap).
    double clusterScale = 2.0;
};

/// delta: the grown radius is R_C = (s + delta) * |E|, so neighbouring units overlap by about
/// delta * |E| on each side; 1 keeps every point in ~2-4 units.
inline constexpr double kUnitOverlap = 1.0;

/// Flat CSR output: unit u holds members[offsets[u] .. offsets[u+1]) (indices into the
/// clustered points, nearest the centroid first).
struct PatchingUnits {
    std::vector<int64_t> offsets{0};
    std::vector<PointIndex> members;
    /// Per unit: the member closest to the unit's centroid (the origin of its texture grid).
    std::vector<PointIndex> origins;
    /// Per unit: the disjoint cluster it was grown from.
    std::vector<int32_t> clusterOfUnit;
    /// Per clustered point: its disjoint cluster (every point has one).
    std::vector<int32_t> clusterOfPoint;
    int32_t clusterCount = 0;
    /// R_C in length units.
    double grownRadius = 0.0;

    std::size_t size() const { return offsets.size() - 1; }
    int64_t count(std::size_t unit) const { return offsets[unit + 1] - offsets[unit]; }
};

/// Clusters `points` and keeps the grown clusters that contain a smooth completed point.
/// @param[in] points       points to cluster: constrained input points first, then the smooth
///                         completed points from index `firstSmoothPoint` on
/// @param[in] firstSmoothPoint index of the first smooth completed point in `points`
/// @param[in] spacing      |E|, the mean nearest-neighbour distance of the input
/// @param[in] options      s
/// @param[in] interrupter  progress / cancel (may be null)
/// Deterministic: seeds start at point 0 and follow the growth front.
PatchingUnits buildPatchingUnits(const RowMatrixX3f& points, PointIndex firstSmoothPoint, double spacing,
                                 const PatchingUnitOptions& options = {}, Interrupter* interrupter = nullptr);

}  // namespace mend
