// The whole hole-filling pipeline: detect -> select holes -> per hole (influence region ->
// smooth RBF patch -> OpenVDB resampling) -> per hole detail synthesis -> assemble output.
#pragma once

#include "mend/detail/detail_synthesis.h"
#include "mend/holes/detect.h"
#include "mend/point_cloud.h"
#include "mend/smooth/smooth_completion.h"

#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace mend {

/// Which detected loops are filled.
struct HoleSelection {
    /// Loop ids to fill; empty: every loop passing the other rules.
    std::vector<int32_t> ids;
    /// Scan borders are not holes; they are filled only when asked (or listed in ids).
    bool includeBorders = false;
    /// Loop diameter bounds (scene units); 0 / infinity disable them.
    double minDiameter = 0.0;
    double maxDiameter = std::numeric_limits<double>::infinity();
};

struct FillOptions {
    DetectOptions detect;            ///< hole detection (also the normals used when the cloud has none)
    HoleSelection select;            ///< which holes
    SmoothCompletionOptions smooth;  ///< influence region, RBF, resampling
    /// Detail synthesis on the smooth patch (paper section 5): the new points of each hole move
    /// along their smooth normals by the relief synthesized from the scan around the hole, and
    /// their normals are estimated again from the displaced neighbourhood. Input points never
    /// move. false: smooth patches only.
    bool detail = true;
    /// Parameters of the detail stage (operator, units, grids, optimisation); its seed is
    /// derived from `seed` and the hole id.
    DetailOptions detailStage;
    /// The output's `detail` attribute on input points: false (default) only where a hole's
    /// detail stage evaluated it (the region around each filled hole; 0 elsewhere); true on
    /// every input point (the scan's whole detail texture, with the same operator, for viewing
    /// and export; whether or not `detail` is on). Positions and normals do not change. Costs
    /// one operator evaluation per point (stage "detail texture (every point)").
    bool detailOnEveryPoint = false;
    /// Seed of every random choice (thinning order, detail initialisation).
    uint64_t seed = 0;
    /// Attributes of a new point come from its attributeK nearest input points (see
    /// extendAttributes in point_cloud.h).
    int attributeK = 4;
};

/// Per-stage wall time of one call.
struct StageTiming {
    std::string name;
    double seconds = 0.0;
};

/// One filled (selected) hole.
struct FilledHole {
    HoleLoop loop;         ///< the detected loop (id, kind, perimeter, diameter, area, ...)
    HolePatchStats patch;  ///< what the smooth completion did (added points, region, timings)
    /// What the detail stage did (all zero when detail is off or the hole added no point).
    struct Detail {
        bool ran = false;
        int iterations = 0;
        int sourceGrids = 0;
        int units = 0;
        double energyStart = 0, energyEnd = 0;
        double meanDisplacement = 0;  ///< mean |displacement| / |E|
        double amplitudeScale = 1;    ///< factor on the displacements from the roughness bound (1 = as matched)
        double relief = 0;            ///< the rim band's relief measure / |E| (DetailResult::ringRelief)
        double lowPassLeft = 0;       ///< mean low-pass part of the displacement left / |E|
        std::string amplitude;        ///< the amplitude chosen and why (DetailResult::amplitudeReason)
        std::string fallback;         ///< empty, or why the displacement was dropped (smooth patch kept)
        DetailTimings timings;
        std::string error;  ///< empty, or why the patch was left smooth
    } detail;
};

struct FillResult {
    /// Every input point first, in input order, positions/normals/attributes bit-identical,
    /// then the new points. Attributes `filled` (uint8: 1 on new points, 0 on input) and
    /// `hole_id` (int32: on input points the detected loop id on loop points and -1 elsewhere,
    /// on new points the id of the hole they fill) replace any of the same name. `detail`
    /// (float32, replaced likewise): on new points the synthesized detail texture; on input
    /// points the detail texture of eq. 2 (same operator and sign: bumps positive) where the
    /// detail stage evaluated it -- the points around each filled hole (its source region and
    /// influence region) -- and 0 elsewhere (not computed: evaluating every point of a large
    /// scan would cost more than the synthesis). With detail off it is 0 everywhere. When the
    /// input had no normals, the estimated ones are given for its rows.
    PointCloud cloud;
    std::size_t inputPoints = 0;
    std::vector<HoleLoop> loops;    ///< every detected loop (filled or not)
    std::vector<FilledHole> holes;  ///< the selected holes, in increasing id order
    /// Every detected loop that was not filled, in increasing id order, with why (leftOpenReason).
    std::vector<std::pair<int32_t, std::string>> leftOpen;
    double closure = 0.0;  ///< the detection's surface closure (closure.h)
    std::vector<StageTiming> timings;
    /// What the caller should know about the input (inconsistently oriented normals that were
    /// re-oriented for the computation, ...); front ends show them.
    std::vector<std::string> warnings;
    double spacing = 0.0;  ///< |E| of the input
    /// The detection's sampling regularity, and the size of the blue-noise subset it ran on
    /// when that was below RegularityOptions::minRegularity (0: it ran on every point; see
    /// detect.h).
    double samplingRegularity = 1.0;
    std::size_t subsetPoints = 0;
};

/// The values new points get for the existing attributes of a cloud (the one rule every front
/// end uses): rows [inputCount, cloud.size()) are the new points. Float columns take the mean
/// of the k nearest input points (per component, summed in double); other columns (labels,
/// colours) copy the nearest input point's bytes; the scalar columns named x, y, z, nx, ny, nz
/// (a PLY's coordinates stored in double, say) take the new points' own positions and normals.
/// @param[in,out] cloud the input rows followed by the new rows (attributes sized to either)
/// @param[in] tree kd-tree over the input rows' positions
void extendAttributes(PointCloud& cloud, std::size_t inputCount, const KdTree& tree, int k);

/// Why selectLoops leaves a loop out, with the option that would fill it: a border ("border
/// of an open surface; include_borders fills it"), outside the diameter bounds, or not among
/// the listed ids. Empty when the selection takes the loop.
std::string leftOpenReason(const HoleLoop& loop, const HoleSelection& selection);

/// Ids of the detected loops that `selection` picks, increasing.
/// Throws InputError for a requested id that no loop has.
std::vector<int32_t> selectLoops(const std::vector<HoleLoop>& loops, const HoleSelection& selection);

/// The similarity into the frame every stage computes in, so that results do not depend on the
/// scan's units: frame = (scene - centre) / scale. The scale is the power of two nearest the
/// mean point spacing (so the spacing is 0.7-1.4 in the frame and the scaling is exact in
/// floating point); the centre is the bounding box's centre when the cloud lies farther from
/// the origin than its size, else 0 (a cloud around the origin keeps its coordinates' bits).
struct ComputingFrame {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double scale = 1.0;

    bool identity() const { return scale == 1.0 && centre.isZero(); }
    /// Positions into the frame (computed in double).
    RowMatrixX3f toFrame(const RowMatrixX3f& scene) const;
    /// Positions back into scene units.
    RowMatrixX3f toScene(const RowMatrixX3f& framed) const;
};

/// The frame of a cloud (identity for fewer than two distinct points). Finite coordinates up to
/// float's range are handled: the spacing is measured after an exact scaling to the unit box.
ComputingFrame computingFrame(const RowMatrixX3f& positions);

/// detectHoles run in the cloud's computing frame, its lengths (spacing, loop perimeters,
/// diameters, areas, centroids) given back in scene units: works at any scale (spacings of
/// 1e-9 and 1e9 alike) where detectHoles on the raw coordinates underflows or overflows.
DetectionResult detectHolesScaleFree(const PointCloud& cloud, const DetectOptions& options = {},
                                     Interrupter* interrupter = nullptr);

/// Fills the holes of a cloud. Stages: detect, select, smooth completion (per hole: influence
/// region, RBF patch, resampling), detail synthesis (per hole), assemble.
/// @param[in] input positions, optional normals (estimated when missing), attributes
/// @param[in] options every stage's parameters and the hole choice
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
/// Throws InputError for an invalid cloud or a bad hole id. A hole whose detail stage fails
/// (e.g. no source region) keeps its smooth patch, with FilledHole::detail.error set; a hole
/// whose smooth completion fails adds no point and has FilledHole::patch.error set (front ends
/// report it as a failure). Every stage runs in computingFrame(input.positions); the result is
/// in scene units, its input rows bit-identical.
FillResult fillHoles(const PointCloud& input, const FillOptions& options = {}, Interrupter* interrupter = nullptr);

/// The same after a detection the caller already ran (the Blender flow: detect, look, pick).
/// @param[in] detection result of detectHoles (or detectHolesScaleFree) on `input` with the
/// same normals, in scene units
FillResult fillDetectedHoles(const PointCloud& input, const DetectionResult& detection, const FillOptions& options = {},
                             Interrupter* interrupter = nullptr);

}  // namespace mend
