// The stitched patch of one mesh hole: the hole's new points and the loop's own vertices
// triangulated into a disk that shares the loop's edges, oriented like the mesh around it.
#pragma once

#include "mend/mesh/mesh_checks.h"
#include "mend/types.h"

#include <string>
#include <vector>

namespace mend {

/// New points nearer the rim than this, in lengths of the nearest rim edge, are left out: a
/// triangle between such a point and that edge would be a sliver. 0.5 keeps every point the
/// resampling placed a spacing or more inside the rim.
inline constexpr double kRimClearance = 0.5;

/// Rounds of improvement on the surface, each a pass of edge flips (to the Delaunay criterion
/// on the patch's own angles) and a pass of tangential relaxation of the new vertices.
inline constexpr int kStitchRounds = 8;

struct StitchedPatch {
    /// 3 indices per triangle: below vertexCount a mesh row (a loop vertex); vertexCount + j
    /// row j of `points`. A loop edge (a, b) of the mesh appears once, as (b, a); every other
    /// edge of the patch twice, once each way.
    std::vector<PointIndex> triangles;
    RowMatrixX3f points;   ///< the new vertices (the new points kept, moved in their tangent planes)
    RowMatrixX3f normals;  ///< their unit normals
    /// Per row of `points`: its row among the new points given, or -1 for a vertex the stitch
    /// added (the middle of a chord between two loop vertices that the mesh already joins, a
    /// Steiner point).
    std::vector<PointIndex> source;
    /// Per row of `points`: for a vertex the stitch added, the loop vertex (mesh row) it was
    /// made at or nearest to (whose attributes it can take); -1 for the new points.
    std::vector<PointIndex> beside;
    std::size_t dropped = 0;  ///< new points left out (too near the rim, or cut off from it)
    /// Triangles of the patch left crossing a mesh triangle near the hole, an obstacle or
    /// another triangle of the patch.
    std::size_t crossing = 0;
    AngleStats angles;  ///< of the patch's triangles
    /// Empty, or why the new points could not be used: the loop alone is triangulated then
    /// (a flat patch, still closed).
    std::string error;
};

/// Triangulates one hole of a mesh with its new points.
///
/// Method: Delaunay triangulation in a harmonic parameterization, then improvement on the
/// surface. The loop's vertices are put on the unit circle by arc length and every new point
/// at the weighted mean of its k-nearest-neighbour graph's neighbours (a Tutte embedding of
/// the graph, weights 1 / distance): the map folds nothing onto the outside, whatever the
/// patch's shape in 3D (a cap, a saddle, a loop that does not project onto any plane), and
/// every new point lands inside the circle. As the circle is convex, the fan of the loop
/// with the new points inserted one by one and Lawson flips (never across a loop edge) is
/// the Delaunay triangulation of the disk, bounded by exactly the loop's edges. On the
/// surface the triangles are then improved (kStitchRounds): flips of edges whose two
/// opposite angles sum over 180 degrees, when the flipped pair does not fold and the new edge
/// is not already there, and tangential relaxation of the new vertices. Chords between two
/// loop vertices that the mesh already joins are flipped away (or split at their quad's
/// centre): the patch never repeats an edge of the mesh. Slivers left (smallest angle under
/// about 20 degrees, Ruppert's bound) lose a new vertex by an edge collapse where that widens
/// the smallest angle of the vertex's fan and folds nothing; those still left (a fan from a far
/// loop vertex to short loop edges, which has no new vertex to collapse) get Steiner points
/// (the sliver's circumcentre, or a point on a corner's bisector) where their triangles beat
/// the ones they replace, the loop's edges never split. The patch with collapses and Steiner
/// points is kept when it crosses no more than the one without and its smallest angle is larger.
/// @param[in] vertices mesh positions
/// @param[in] meshTriangles the mesh's triangles (3 indices each)
/// @param[in] loop the hole's loop, directed as the mesh runs along it (meshBoundary)
/// @param[in] newPoints the hole's new points (smooth patch with detail)
/// @param[in] newNormals their unit normals
/// @param[in] obstacles triangles the patch must not cross but may lie over, 3 rows of corners
///            each (the patches of the mesh's other holes): the repairs avoid them as they do
///            the mesh's triangles; unlike those they leave in the new points over them.
StitchedPatch stitchPatch(const RowMatrixX3f& vertices, const std::vector<PointIndex>& meshTriangles,
                          const std::vector<PointIndex>& loop, const RowMatrixX3f& newPoints,
                          const RowMatrixX3f& newNormals, const RowMatrixX3d& obstacles = RowMatrixX3d());

}  // namespace mend
