// The holes of a triangle mesh, exactly: its boundary edges (edges of one face) linked into
// loops, with a report of what is not a clean 2-manifold (non-manifold edges and vertices,
// degenerate and duplicate faces, open chains), none of which stops the analysis.
#pragma once

#include "mend/holes/coincident_points.h"
#include "mend/types.h"

#include <cstddef>
#include <vector>

namespace mend {

/// What the analysis found in a mesh. Counts of faces are of the triangles given; counts of
/// edges and vertices are of the welded mesh (rows at the same position are one vertex).
struct MeshReport {
    std::size_t triangles = 0;            ///< triangles given
    std::size_t degenerateTriangles = 0;  ///< a repeated vertex, or zero area: left out
    std::size_t duplicateTriangles = 0;   ///< the same three vertices as an earlier triangle: left out
    std::size_t edges = 0;                ///< distinct edges of the triangles kept
    std::size_t boundaryEdges = 0;        ///< edges of exactly one kept triangle
    std::size_t nonManifoldEdges = 0;     ///< edges of three or more kept triangles
    /// Interior edges whose two triangles run along it the same way (their orientations disagree).
    std::size_t inconsistentEdges = 0;
    /// Vertices whose triangles do not form one fan (a bowtie, or a vertex on a non-manifold edge).
    std::size_t nonManifoldVertices = 0;
    std::size_t weldedVertices = 0;  ///< rows at the position of an earlier row (taken as that row)
    /// Chains of boundary edges that do not close into a loop (they end at a non-manifold edge)
    /// and no seam of non-manifold edges closes: not holes, left out.
    std::size_t openChains = 0;
    /// Chains closed into a loop along the shortest seam of non-manifold edges between their ends.
    std::size_t chainsClosedAlongSeams = 0;
};

/// A mesh with more of its edges on the boundary than this fraction is not a surface with
/// holes but a soup of triangles (or faces on a few of the points): front ends fill it as the
/// cloud of its vertices. A scan with holes has a few percent; a soup, 1.
inline constexpr double kMaxBoundaryEdgeFraction = 0.5;

/// Whether the analysed mesh is a surface the mesh fill applies to (kMaxBoundaryEdgeFraction).
inline bool isSurfaceMesh(const MeshReport& report) {
    return report.edges > 0 && double(report.boundaryEdges) <= kMaxBoundaryEdgeFraction * double(report.edges);
}

/// The mesh's topology as the fill needs it.
struct MeshBoundary {
    MeshReport report;
    /// Boundary loops, each a cycle of first rows (no closing repeat), directed the way the
    /// mesh's triangles run along them (for most of their edges): a triangle that closes the
    /// loop's edge (a, b) must run along it as (b, a). Every loop is simple (no vertex twice).
    std::vector<std::vector<PointIndex>> loops;
    /// The kept triangles (welded to first rows, neither degenerate nor duplicate), 3 per face.
    std::vector<PointIndex> triangles;
    std::vector<std::size_t> triangleSource;  ///< per kept triangle: its index among the triangles given
    /// Rows at a shared position (empty when every row has its own).
    CoincidentPoints coincident;
};

/// Analyses a triangle mesh and extracts its boundary loops.
///
/// Method: rows at bit-identical positions are welded to the first (a mesh exported with
/// split vertices is still one surface); degenerate and duplicate triangles are left out; an
/// edge of one triangle is a boundary edge. The boundary edges are followed vertex to vertex
/// regardless of direction (so that a mesh with inconsistent orientation still gives its
/// loops); where a walk comes back to a vertex it passed (two loops touching at a vertex),
/// the cycle since is cut off as a loop of its own. A walk that ends (a vertex with one
/// boundary edge, next to a non-manifold edge) is an open chain; where a path of non-manifold
/// edges no longer than the chain joins its ends (the rim passes along a seam where faces meet
/// three ways), the chain is closed along the shortest such path, else it is left out. Each
/// loop is then directed to agree with most of its triangles.
/// @param[in] positions vertex positions (rows)
/// @param[in] triangles 3 row indices per triangle
/// Throws InputError for an index out of range.
MeshBoundary meshBoundary(const RowMatrixX3f& positions, const std::vector<PointIndex>& triangles);

}  // namespace mend
