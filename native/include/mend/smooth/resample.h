// Resampling of the smooth patch with OpenVDB (replaces the paper's marching cubes): the zero
// set of the fitted implicit over the hole, thinned to the input's density.
#pragma once

#include "mend/smooth/influence_region.h"
#include "mend/smooth/rbf.h"

#include <cstdint>

namespace mend {

struct ResampleOptions {
    /// Voxel edge in spacings. 0.5 puts several edge crossings per input spacing, so the
    /// thinning has candidates to choose from, and keeps linear interpolation error ~h^2 k.
    double voxelSize = 0.5;
    /// Narrow band half width in voxels, measured as |f| / |grad f| (f is not a distance).
    double bandVoxels = 2.0;
    /// Samples closer than this (in spacings) to an input point are dropped: not in the hole.
    double minInputDistance = 0.7;
    /// Radius (in spacings) of the discs over which the input density near the rim is counted.
    double densityRadius = 4.0;
    /// Poisson-disk radius r = sqrt(diskPacking / density). A random-order dart throw over
    /// continuous candidates saturates at about 0.70 / r^2 points per area; over our finite
    /// candidate set (about 4 per input spacing squared) it reaches about 0.78 of that, so 0.55
    /// reproduces the input's point count per area (measured added/removed: 0.98 on a Fibonacci
    /// sphere, 1.04 on a jittered grid).
    double diskPacking = 0.55;
    /// The band grows at most this many hole radii (plus the rim's own height spread) off the
    /// reference plane: a smooth patch over a hole is a cap no higher than the hole is wide.
    double capHeight = 1.0;
    /// The band grows within a ball around the loop's centroid of this many times the loop's
    /// largest distance from it (plus a rim strip): room for a patch that bulges beyond the rim.
    double growthReach = 1.25;
    /// The band stops spreading from a voxel within stopNearInput spacings of an input point
    /// and farther than rimStrip spacings from every loop point: it lies on the input surface
    /// around the hole, whose crossings are dropped anyway (about a third of the work before).
    double stopNearInput = 1.0;
    double rimStrip = 3.0;
    /// Crossings where |grad f| is below weakGradient times its median at the loop points are
    /// not surface: the interpolant is flat there, passing through zero far from its data. On
    /// the demo's cut-off ear tip a phantom sheet beside the ear had 0.02-0.05 of the rim's
    /// |grad f|; what is left of it no longer reaches the rim and is dropped with it (the
    /// hole's mean error 9.4e-3 -> 2.6e-3). Real patches go lower than one might think: the
    /// middle of the unit tests' sphere cap has 0.18 of the rim's (5th percentile), so 0.25
    /// cut into it; 0.05 leaves every unit test and benchmark case as it was.
    double weakGradient = 0.05;
    /// A crossing whose offset from its nearest input point makes less than acos(hoverCos)
    /// with that point's normal hovers over surface that exists (a sheet the implicit carries on
    /// past a crease, a second layer over the rim), not over the hole, whose surface continues
    /// the rim sideways. Bunny with three r = 0.1 holes, the loop round a cut hole and the
    /// base's own gap across the base's crease: 1125 points, mean error 2.2 spacings, max 12
    /// -> 533 points, 0.57 and 2.2 (hoverCos 0.9, 26 degrees; 0.8 and 0.7 gain little more).
    /// The 16 benchmark cases and the unit tests do not change. Above 1: off.
    double hoverCos = 0.9;
    /// Zero crossings closer than this (in voxels) are one connected piece of the patch.
    double linkVoxels = 1.8;
    /// A piece belongs to the hole when one of its crossings is this close (in spacings) to a
    /// loop point.
    double rimTouch = 1.5;
    /// Crossings outside the loop's projection are kept only this far (in spacings) from every
    /// input point: gaps of a sparse sampling next to the rim are not the hole.
    double islandClearance = 1.2;
    /// A crossing nearer the input than islandClearance is also dropped when the input points
    /// within enclosureRadius spacings of it leave no angular gap wider than enclosureGap
    /// radians around it: it lies in a gap of a jittered sampling (0.9 spacings from its
    /// nearest input point is common at 25% jitter), not in the hole, whose rim leaves about
    /// half a turn open. 135 degrees sits between the two; a slit narrower than about 3
    /// spacings is not filled.
    double enclosureRadius = 1.5;
    double enclosureGap = 0.75 * 3.14159265358979323846;
    /// Seed of the random candidate order of the thinning (the result is deterministic).
    uint64_t seed = 0;
    /// The narrow band stops growing beyond this many voxels (a safety bound, not a tuning knob).
    std::size_t maxVoxels = 20'000'000;
};

struct ResampledPatch {
    RowMatrixX3f points;   ///< new samples inside the hole
    RowMatrixX3f normals;  ///< unit normals (grad f, oriented like the rim's normals)
    std::size_t voxels = 0;      ///< voxels evaluated
    std::size_t crossings = 0;   ///< zero crossings inside the hole before thinning
    double diskRadius = 0;       ///< Poisson-disk radius used
    double density = 0;          ///< input points per unit area near the rim
};

/// Samples the zero set of `surface` inside the hole.
///
/// Method: f is evaluated on a sparse openvdb::FloatGrid (voxel size voxelSize*|E|) grown
/// from the rim's voxels along the zero set: a voxel joins the narrow band when |f| <=
/// bandVoxels*h*|grad f|; the band's 6-neighbours are evaluated next when they lie within a
/// ball around the loop (growthReach) and no farther from the reference plane than the rim's
/// height spread plus capHeight hole radii. Zero crossings are taken on the edges between band
/// voxels (linear interpolation) and kept when they are farther than minInputDistance*|E| from
/// every input point and belong to a connected piece of the zero set that reaches the rim (so
/// a strongly curved hole whose surface projects outside its loop is still filled whole),
/// then thinned by a seeded Poisson-disk dart throw in which the input points count as
/// already placed (so the patch joins the rim without a seam or a gap). Kept samples are
/// moved onto f = 0 by one Newton step; normals are grad f, flipped if the patch disagrees
/// with the nearest input normals on average.
/// @param[in] surface fitted implicit of the hole
/// @param[in] region the hole's influence region (frame, loop, hull, spacing)
/// @param[in] input kd-tree over all input points
/// @param[in] inputNormals normals of the input (may be empty: no orientation check)
/// @param[in] options voxel size, band, thinning
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
ResampledPatch resampleHole(const MultiLevelRbf& surface, const InfluenceRegion& region, const KdTree& input,
                            const RowMatrixX3f& inputNormals, const ResampleOptions& options = {},
                            Interrupter* interrupter = nullptr);

}  // namespace mend
