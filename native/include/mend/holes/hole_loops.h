// Boundary loops: the boundary candidates linked into closed, ordered loops, one per hole or
// border, then classified (hole or outer border of an open scan) and filtered.
#pragma once

#include "mend/holes/boundary.h"

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace mend {

/// One closed boundary: a hole's rim or the outer border of an open scan.
struct HoleLoop {
    int32_t id = -1;                 ///< index in the detection's loop list
    std::vector<PointIndex> points;  ///< point indices in loop order (the closing edge is implied)
    double perimeter = 0.0;          ///< length of the closed polygon
    double diameter = 0.0;           ///< largest distance between two loop points
    /// Area of the polygon |1/2 sum p_i x p_(i+1)| (the vector area: the polygon's area in the
    /// plane it spans best). For a hole it estimates the missing area; for a border, the scan's.
    double area = 0.0;
    bool isBorder = false;         ///< outer border of an open scan rather than a hole
    std::string reason;            ///< why the loop is a hole or a border (see classifyLoops in closure.h)
    double fullness = 0.0;         ///< fraction of its inside the cloud covers (loopFullness in closure.h)
    double meanProbability = 0.0;  ///< mean boundary probability of the points
    double spacing = 0.0;          ///< mean local point spacing along the loop
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< mean of the loop points
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();    ///< unit vector area (right-handed with the order)

    const char* kind() const { return isBorder ? "border" : "hole"; }
};

/// Loop extraction parameters. Lengths are in units of the local spacing (the mean distance
/// to the nearest neighbour around the candidate), so they follow the sampling density.
struct LoopOptions {
    /// Points with boundary probability >= threshold are boundary candidates. On blue-noise
    /// samples a point on the rim scores 0.85-1, one a spacing inside 0.55-0.75, interior
    /// points 0.1-0.3, so the band is about two rows wide.
    double threshold = 0.45;
    /// Candidates closer than this are linked: a cut through blue-noise samples leaves gaps of
    /// up to ~3 spacings between the rim's candidates (the tips of a star-shaped hole).
    double linkRadius = 3.5;
    /// Loops with fewer points, or a shorter perimeter (in the coarsest local spacing on the
    /// loop, since a gap of the sampling grows with its sparsest side), are noise and dropped. The
    /// perimeter is the noise gate (8 spacings: a gap about 2.5 spacings across); the point count
    /// only has to admit the rim of a hole in a coarse cloud, which can be 4 points around.
    int minPoints = 4;
    double minPerimeter = 8.0;
};

/// Boundary candidates linked into closed loops, unclassified (isBorder false, no reason).
///
/// Method: the candidates are the points with P >= threshold (strong) and, as bridges, the
/// points with P >= 0.3 within one link of a strong one (weak; an edge with one weak end costs
/// 4 times more, with two 16 times, and they never seed: they close the band where the rim
/// dips below the threshold, at the sharp tip of an elongated hole or along a stretch of rim
/// in fine relief, where two weak points in a row are needed). Candidates
/// are linked to the candidates within linkRadius (times the geometric mean of the two local
/// spacings: a rim whose spacing changes along it stays linked, and a sparse region reaches a
/// dense one by less than its own link), with the edge cost
/// ||p - q|| (2 - P(p) - P(q) + 0.05)^2 max(1, ||p - q|| / spacing). That is the paper's
/// ||p - q|| (2 - P(p) - P(q)) with two changes: the certainty term is squared, so the path
/// keeps to the outermost (most probable) row of the band instead of cutting through the row
/// inside, and the last factor makes a chain of short hops cheaper than one long jump over the
/// same distance, so loops keep the rim's points. Each connected band is then peeled loop by
/// loop: the seed is the band's most probable point (ties: smallest position, so the result
/// does not depend on the point order); the gate is the plane through the seed that contains
/// the seed's normal and inward direction (it crosses the band there); edges across that plane
/// within 6 spacings (along the band) of the seed are removed, and Dijkstra from the seed,
/// leaving on one side of the gate, finds the cheapest way back to it from the other side:
/// that path around is the loop (once more with half the gate, for a narrow hole that the wide
/// gate cuts twice, when there is no path or, from a seed on a rim's outer row (P >= 0.85),
/// when the path fails the checks below). The loop is then moved onto the band's outermost
/// row: a loop point is replaced by a band point linked to it and its two loop neighbours that
/// lies more than a quarter spacing farther towards the missing surface (against the inward
/// directions), and a point more than 0.4 spacings behind the chord of its two neighbours (at
/// most 3.2 spacings apart) is dropped (a dent of the sampling, not a feature of the rim). A band
/// that does not go around (an open chain) has no such path. Loops with too few points, too short, mostly running
/// beside a loop already found, or (when `covered` is given) covered by the cloud are dropped; the candidates within 2
/// spacings of each loop (and of each failed seed) leave the band before the next seed, but for those whose inward
/// direction points against the loop point's (the rim of another hole across a strip of surface under 2 spacings wide:
/// it stays, and running beside it does not count). Loops are returned in a deterministic order (by perimeter, largest
/// first), ids 0, 1, ...
/// @param[in] tree kd-tree over the cloud
/// @param[in] normals unit normals, one per tree point (they orient the gate)
/// @param[in] field the boundary stage's measures of every tree point
/// @param[in] spacing mean spacing of the cloud (fallback where the local spacing is 0)
/// @param[in] options thresholds and radii
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
/// @param[in] covered optional test of a traced loop (centroid, normal, spacing, area and diameter
///     set), which may set its fullness: true when the cloud covers its inside, so that it is no
///     hole. Such a loop fails like one that does not close: it claims only its seed's
///     surroundings, and the rim candidates it ran through stay for the next seeds (on a closed
///     surface, where every loop is a hole).
std::vector<HoleLoop> extractBoundaryLoops(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                                           double spacing, const LoopOptions& options = {},
                                           Interrupter* interrupter = nullptr,
                                           const std::function<bool(HoleLoop&)>& covered = {});

/// Which loops to keep. Lengths are absolute (scene units; multiply by DetectionResult::spacing
/// to give them in spacings); zero / infinity disable a bound.
struct HoleFilter {
    bool holes = true;     ///< keep loops classified as holes
    bool borders = false;  ///< keep loops classified as borders
    double minDiameter = 0.0;
    double maxDiameter = std::numeric_limits<double>::infinity();
    int minPoints = 0;
    int maxPoints = std::numeric_limits<int>::max();
    /// When not empty, only loops that pass within touchRadius of one of these points are kept
    /// (a user's selection of points on or near the rims to fill).
    std::vector<PointIndex> touching;
    double touchRadius = 0.0;
};

/// Ids of the loops passing the filter, in increasing order.
/// @param[in] loops classified loops
/// @param[in] points positions of the cloud (for `touching`)
/// @param[in] filter kinds, size bounds and selection
/// Throws InputError for a touching index out of range.
std::vector<int32_t> selectHoles(const std::vector<HoleLoop>& loops, const RowMatrixX3f& points,
                                 const HoleFilter& filter);

/// hole_id per point: the loop id on the loop's points, -1 elsewhere.
std::vector<int32_t> holeIdsPerPoint(const std::vector<HoleLoop>& loops, std::size_t pointCount);

}  // namespace mend
