// Resampling of the smooth patch with OpenVDB (replaces the paper's marching cubes): the zero
// set of the fitted implicit over the hole, thinned to the input's density.
#pragma once

#include "mend/smooth/influence_region.h"
#include "mend/smooth/rbf.h"

#include <cstdint>

namespace mend {

struct ResampleOptions {
    /// Voxel edge in spacings. 0.5 puts several edge crossings per input spacing, so the
    /// thinning has candidates to choose from, and keeps the linear interpolation error ~h^2 k.
    /// Smaller follows a strongly curved patch more closely at a cubic cost in voxels.
    double voxelSize = 0.5;
    /// Poisson-disk radius r = sqrt(diskPacking / density), density the input's points per area
    /// near the rim. A random-order dart throw over our candidates (about 4 per input spacing
    /// squared) reaches about 0.55 / r^2 points per area, so 0.55 reproduces the input's
    /// density; larger gives a sparser patch, smaller a denser one.
    double diskPacking = 0.55;
    /// Seed of the random candidate order of the thinning (the result is deterministic).
    uint64_t seed = 0;
};

struct ResampledPatch {
    RowMatrixX3f points;        ///< new samples inside the hole
    RowMatrixX3f normals;       ///< unit normals (grad f, oriented like the rim's normals)
    std::size_t voxels = 0;     ///< voxels evaluated
    std::size_t crossings = 0;  ///< zero crossings inside the hole before thinning
    double diskRadius = 0;      ///< Poisson-disk radius used
    double density = 0;         ///< input points per unit area near the rim
};

/// Samples the zero set of `surface` inside the hole.
///
/// Method: f is evaluated on a sparse openvdb::FloatGrid (voxel size voxelSize*|E|) grown
/// from the rim's voxels along the zero set: a voxel joins the narrow band when |f| <=
/// 2 h |grad f|; the band's 6-neighbours are evaluated next when they lie within a ball around
/// the loop and no farther from the reference plane than the rim's height spread plus one hole
/// radius. Zero crossings are taken on the edges between band voxels (linear interpolation),
/// jittered within their voxel and moved back onto f = 0 (a lattice-aligned candidate set
/// packs unevenly), and kept when they are farther than 0.7 |E| from every input point, do not
/// hover over an input point along its normal, are not a second layer over the input (their
/// foot on the nearest input point's tangent plane surrounded by input points, grad f facing the
/// way that point's normal does), and belong to a connected piece of the zero set
/// that reaches the rim (so a strongly curved hole whose surface projects outside its loop is
/// still filled whole; which crossings belong to the hole is decided by connectivity, not by
/// the loop's projection). They are then thinned by a seeded Poisson-disk dart throw in which
/// the input points count as already placed (so the patch joins the rim without a seam or a
/// gap). Kept samples are moved onto f = 0 by one Newton step; normals are grad f, flipped if
/// the patch disagrees with the nearest input normals on average.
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
