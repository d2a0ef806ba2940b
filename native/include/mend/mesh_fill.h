// The fill of a triangle mesh: holes taken exactly from its boundary edges, filled by the
// cloud pipeline (smooth patch + detail), each patch's points stitched into the loop with
// new triangles.
#pragma once

#include "mend/mesh/boundary_loops.h"
#include "mend/mesh/stitch.h"
#include "mend/pipeline.h"

#include <vector>

namespace mend {

/// The holes of a mesh, as a detection the cloud pipeline takes.
struct MeshDetection {
    /// Loops from the boundary edges (meanProbability 1, fullness 0), told hole or border by the
    /// surface's closure (classifyLoops); probability 1 on loop vertices and 0 elsewhere.
    DetectionResult detection;
    MeshBoundary boundary;  ///< topology report, loops, kept triangles
};

/// Finds the holes of a triangle mesh from its boundary edges (meshBoundary). The vertices'
/// normals, when the cloud has none usable, are the area-weighted normals of their triangles
/// (PCA normals, oriented, when a vertex has no triangle); the closure of the surface
/// (surfaceClosure) tells holes from the outer border of an open scan as for clouds.
/// @param[in] vertices positions, optional normals (attributes are not used)
/// @param[in] triangles 3 vertex rows per triangle
/// @param[in] options the normal and boundary-neighbourhood options (DetectOptions::normals,
/// DetectOptions::boundary.k for the density spacing of the closure)
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
/// Throws InputError for an invalid cloud or a triangle index out of range.
MeshDetection detectMeshHoles(const PointCloud& vertices, const std::vector<PointIndex>& triangles,
                              const DetectOptions& options = {}, Interrupter* interrupter = nullptr);

/// What the stitch did for one filled hole, and the checks of its patch in the filled mesh.
struct StitchedHole {
    int32_t id = -1;
    std::size_t vertices = 0;   ///< new vertices of the patch
    std::size_t triangles = 0;  ///< new triangles
    std::size_t dropped = 0;    ///< new points of the fill the stitch left out (StitchedPatch::dropped)
    AngleStats angles;          ///< of the patch's triangles, degrees
    std::size_t openEdges = 0;  ///< edges of the hole's loop or patch still in one triangle only
    std::size_t crossing = 0;   ///< patch triangles crossing another triangle of the filled mesh
    std::string error;          ///< StitchedPatch::error (the loop closed flat), or empty
};

struct MeshFillResult {
    /// The cloud fill, its cloud cut to the mesh's vertices: every input row first (bit for
    /// bit), then the patches' vertices hole after hole (positions moved in their tangent
    /// planes by the stitch; attributes, filled, hole_id and detail those of the new point
    /// each comes from).
    FillResult fill;
    std::vector<PointIndex> triangles;  ///< the new triangles, 3 rows of fill.cloud each
    /// Per new triangle: an input triangle beside its hole (index among the triangles given),
    /// whose face properties a writer can give it.
    std::vector<std::size_t> triangleSource;
    std::vector<StitchedHole> stitched;  ///< one per filled hole, as fill.holes
    MeshReport input;                    ///< topology of the input mesh
    MeshReport output;                   ///< topology of the filled mesh (input and new triangles)
};

/// Fills the holes of a triangle mesh. Stages: detectMeshHoles (or the detection given),
/// fillDetectedHoles (smooth patch and detail, hole selection as FillOptions::select), then
/// per filled hole stitchPatch, each patch that crosses another patch stitched again with the
/// other patches' triangles as obstacles (kept when it crosses less), and the checks of the
/// filled mesh (meshBoundary, crossing triangles).
/// @param[in] vertices positions, optional normals, attributes
/// @param[in] triangles 3 vertex rows per triangle
/// @param[in] options as fillHoles
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
/// @param[in] detection the detection of a detectMeshHoles of these vertices and triangles
/// (may be null: detected here)
MeshFillResult fillMeshHoles(const PointCloud& vertices, const std::vector<PointIndex>& triangles,
                             const FillOptions& options = {}, Interrupter* interrupter = nullptr,
                             const DetectionResult* detection = nullptr);

}  // namespace mend
