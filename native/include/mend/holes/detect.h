// Hole detection, the whole stage: boundary probability, boundary loops, hole or border.
#pragma once

#include "mend/geometry/normals.h"
#include "mend/holes/boundary.h"
#include "mend/holes/coincident_points.h"
#include "mend/holes/hole_loops.h"
#include "mend/holes/sampling_regularity.h"
#include "mend/point_cloud.h"

#include <vector>

namespace mend {

struct DetectOptions {
    BoundaryOptions boundary;      ///< per-point criteria
    LoopOptions loops;             ///< candidates, links, noise filter
    NormalOptions normals;         ///< used only when the cloud has no normals
    RegularityOptions regularity;  ///< irregular (white-noise) sampling: detect on a blue-noise subset
};

struct DetectionResult {
    std::vector<float> probability;  ///< boundary probability per point, [0, 1]
    std::vector<int32_t> holeId;     ///< loop id on loop points, -1 elsewhere
    std::vector<HoleLoop> loops;     ///< holes and borders, largest first; loops[i].id == i
    double spacing = 0.0;            ///< mean nearest-neighbour distance |E|
    /// Closure of the surface (closure.h: about 1 closed, 0 an open sheet); it decides which
    /// loops are holes and which the outer border.
    double closure = 0.0;
    bool normalsEstimated = false;  ///< the cloud had no usable normals (missing, zero, NaN): computed
    /// The oriented unit normals detection computed (one per point) when normalsEstimated,
    /// else empty (the cloud's own normals were used). Later stages (the fill) can take these
    /// instead of estimating them a second time.
    RowMatrixX3f estimatedNormals;
    /// Set when the cloud has coincident points: detection ran on the first row at each
    /// position and gave its results to every copy (loops list first rows only). The fill
    /// takes the same rows. Empty otherwise.
    CoincidentPoints coincident;
    /// Regularity of the sampling (samplingRegularity: about 0.5 for white noise, 0.75-1.1
    /// for regular samplings).
    double samplingRegularity = 1.0;
    /// Set when the regularity was below RegularityOptions::minRegularity: the rows (increasing)
    /// of the blue-noise subset detection ran on. Loops list only these rows; every other row
    /// takes the boundary probability of its nearest subset row. Empty otherwise.
    std::vector<PointIndex> subsetRows;
};

/// Finds the holes (and the outer border, for an open scan) of a point cloud. The stages:
/// kd-tree, oriented normals when the cloud has none, boundary probability, mean spacing (from
/// the boundary stage's nearest-neighbour distances), boundary loops, the surface's closure and
/// from it the hole/border classification.
/// Coincident points (a zero neighbour distance) send it round once more on one row per
/// position (see coincident_points.h), and so does an irregular sampling, on a blue-noise
/// subset of the rows (see sampling_regularity.h).
/// @param[in] cloud positions and optional normals (attributes are not used)
/// @param[in] options parameters of every stage
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
/// Throws InputError for fewer than k + 1 points, non-finite coordinates or mismatched normals.
DetectionResult detectHoles(const PointCloud& cloud, const DetectOptions& options = {},
                            Interrupter* interrupter = nullptr);
/// Throws InputError where detectHoles would refuse the input: fewer than k + 1 points,
/// non-finite coordinates, normals of another count, options out of range.
void checkDetectionInput(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const DetectOptions& options);

/// detectHoles on a kd-tree already built over the cloud's positions (tree->points()) and the
/// cloud's normals (N x 3, or 0 rows for none): what the fill runs in
/// its computing frame, without a copy of the positions or the normals.
DetectionResult detectHoles(const KdTree& tree, const RowMatrixX3f& normals, const DetectOptions& options = {},
                            Interrupter* interrupter = nullptr);

}  // namespace mend
