// Smooth completion of holes (paper, section 4): per hole, influence region -> multi-level
// RBF -> OpenVDB resampling. The new points are the paper's "smooth completed points".
#pragma once

#include "mend/smooth/influence_region.h"
#include "mend/smooth/rbf.h"
#include "mend/smooth/resample.h"

#include <cstdint>
#include <string>
#include <vector>

namespace mend {

struct SmoothCompletionOptions {
    InfluenceOptions influence;
    RbfOptions rbf;
    ResampleOptions resample;
    /// Where the influence region is a quadric plus relief, the coarser RBF levels approximate
    /// instead of interpolating (RbfOptions::coarseRegularization), so that the patch does not
    /// carry the rim's bumps into the hole. Shape ratio = RMS residual of one height-field
    /// quadric over the region / RMS residual of local quadrics over 5 spacings (the relief
    /// alone); at ratio 1 the coarse levels get shapeRegularization, falling linearly to 0 at
    /// ratio 3 (a region whose shape no quadric holds keeps interpolating). 0 = always
    /// interpolate; larger smooths more over rough rims.
    double shapeRegularization = 0.3;
};

/// One hole to fill: its rim and its id (reported on the new points).
struct HoleToFill {
    int32_t id = -1;
    std::vector<PointIndex> loop;  ///< rim point indices in loop order
    double spacing = 0.0;          ///< |E| around the hole (<= 0: measured from the rim)
};

/// What happened to one hole.
struct HolePatchStats {
    int32_t id = -1;
    std::size_t loopPoints = 0;
    std::size_t regionPoints = 0;                                 ///< influence region size
    std::size_t added = 0;                                        ///< new points
    double variance = 0, curvature = 0, offset = 0, spacing = 0;  ///< E, k, R, |E|
    double shapeRatio = 0;            ///< see SmoothCompletionOptions::shapeRegularization (0: not measured)
    double coarseRegularization = 0;  ///< what the coarser RBF levels got
    int rbfLevels = 0;
    std::size_t rbfCenters = 0;  ///< sum over levels
    /// How the patch's shape is carried across the hole (MultiLevelRbf): "quadric" (the region
    /// lies within half a spacing of one quadric) or "spline" (the polyharmonic base); "local"
    /// for a single-level fit. quadricResidual: the region's RMS distance to that quadric, in
    /// spacings (-1: not measured); shapeReason says both in words.
    std::string shape, shapeReason;
    double quadricResidual = -1;
    std::size_t voxels = 0;                                         ///< narrow-band voxels evaluated
    double regionSeconds = 0, rbfSeconds = 0, resampleSeconds = 0;  ///< wall time per stage
    std::string error;                                              ///< empty, or why the hole was left unfilled
};

struct SmoothCompletion {
    RowMatrixX3f points;                ///< new points of all holes, hole after hole (input order of holes)
    RowMatrixX3f normals;               ///< their unit normals
    std::vector<int32_t> holeIds;       ///< hole id of each new point
    std::vector<HolePatchStats> holes;  ///< one per hole, same order as the input
    /// The influence region of each hole, same order (empty for a hole whose fit failed): the
    /// detail stage's constrained points.
    std::vector<InfluenceRegion> regions;
};

/// One hole's smooth completion: the influence region it was fitted to and the new points.
struct HoleCompletion {
    InfluenceRegion region;
    ResampledPatch patch;
};

/// Smooth completion of one hole.
/// @param[in] tree kd-tree over the input cloud
/// @param[in] normals unit oriented normals of the input
/// @param[in] hole rim and id
/// @param[in] options parameters of the three stages
/// @param[out] stats what happened (may be null)
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
HoleCompletion completeHole(const KdTree& tree, const RowMatrixX3f& normals, const HoleToFill& hole,
                            const SmoothCompletionOptions& options = {}, HolePatchStats* stats = nullptr,
                            Interrupter* interrupter = nullptr);

/// Smooth completion of several holes, in parallel (the output does not depend on the thread
/// count). A hole whose fit fails is left unfilled with stats.error set; only
/// Cancelled escapes.
/// @param[in] tree kd-tree over the input cloud
/// @param[in] normals unit oriented normals of the input
/// @param[in] holes the holes to fill
/// @param[in] options parameters of the three stages
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
SmoothCompletion completeHoles(const KdTree& tree, const RowMatrixX3f& normals, const std::vector<HoleToFill>& holes,
                               const SmoothCompletionOptions& options = {}, Interrupter* interrupter = nullptr);

}  // namespace mend
