// Whether the scanned surface closes around its loops: the generalized winding number of the
// oriented cloud (Barill et al. 2018, "Fast winding numbers for soups and clouds") just either
// side of the surface, and the hole-or-border decision it makes for every loop.
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/holes/hole_loops.h"
#include "mend/interrupter.h"

#include <vector>

namespace mend {

/// Closure of the surface, about 1 for a closed one (also with holes in it), about 0 for an open
/// sheet (a single range view), in between for a bowl.
///
/// Method: the winding number of the cloud at q is w(q) = sum_i a_i n_i . (p_i - q) /
/// (4 pi |p_i - q|^3), with a_i the area a point stands for (its density spacing squared). At
/// a probe q = p -/+ h n a small distance h (two local density spacings) either side of a
/// surface point p, the surface near p contributes +1/2 and -1/2 and the rest of it the same
/// amount w_far to both, so w(p - hn) + w(p + hn) = 2 w_far: 1 when the rest of the surface
/// encloses p (w_far = 1/2 inside a closed surface), 0 on a plane. The closure is the median of
/// that sum over up to kClosureProbes points spread over the cloud; flipping every normal flips
/// its sign, so callers compare its magnitude.
/// @param[in] tree kd-tree over the cloud
/// @param[in] normals consistently oriented unit normals, one per tree point
/// @param[in] densitySpacing local density spacing per point (sampling_regularity.h)
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
double surfaceClosure(const KdTree& tree, const RowMatrixX3f& normals, const std::vector<float>& densitySpacing,
                      Interrupter* interrupter = nullptr);

/// Fraction of a loop's inside that the cloud already covers, in [0, 1]: 0 for a hole (nothing
/// inside its rim), near 1 for a loop traced around surface that is there (a groove of fine
/// relief whose rim looks like a hole's, a sparse patch of the sampling).
///
/// Method: the loop is projected onto its own plane (its vector area's); the cells of a grid of
/// one loop spacing (coarser for large loops, at most kFullnessCells cells) inside the polygon
/// and at least a spacing from its edges are its inside. A cloud point covers the cells within
/// 0.75 of its own density spacing of its projection (a sparse region covers what its sparse
/// sampling does) when it faces the same way as the rim (its normal on the
/// rim's side of the plane: the far side of a thin part does not count) and lies within
/// kCoverDepth spacings (at most half the loop's diameter) of the plane: a groove's floor and
/// walls, not the surface a hole's patch will arch over. Fewer than 4 inside cells (a loop a few spacings wide) give
/// 0: too small to tell.
/// @param[in] loop a loop of extractBoundaryLoops
/// @param[in] tree kd-tree over the cloud
/// @param[in] normals consistently oriented unit normals, one per tree point
/// @param[in] densitySpacing local density spacing per point (sampling_regularity.h)
double loopFullness(const HoleLoop& loop, const KdTree& tree, const RowMatrixX3f& normals,
                    const std::vector<float>& densitySpacing);

/// A loop classified as a hole whose inside is covered beyond this (loopFullness) is not a hole:
/// detection drops it. On the benchmark's tuning half the loops of cut holes are at most 0.03
/// but for a few fragments beside them, the models' openings at most 0.16, and the loops found
/// elsewhere (around relief and sparse patches) mostly 0.5-1.
inline constexpr double kFullLoop = 0.5;

/// |closure| at or above this: the surface closes around its loops, and every loop is a hole.
/// Halfway between an open sheet (0) and a closed surface (1).
inline constexpr double kClosedSurface = 0.5;

/// Sets isBorder and reason of every loop from the surface's closure: on a closed surface every
/// loop is a hole (the missing surface is wherever the loop is); on an open one the loop with
/// the longest perimeter is its outer border and the others are holes in it. Then drops the
/// holes whose fullness (set by the caller) is above kFullLoop and numbers the rest 0, 1, ...
/// in their order.
/// @param[in,out] loops loops of extractBoundaryLoops
/// @param[in] closure surfaceClosure of the cloud
void classifyLoops(std::vector<HoleLoop>& loops, double closure);

}  // namespace mend
