// Mesh holes from boundary edges, the stitched patch, and the filled mesh's checks, on a
// procedural torus and a real mesh of the corpus with holes cut as faces.
#include "procedural.h"

#include "mend/io/obj.h"
#include "mend/mesh_fill.h"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>

namespace mend {
namespace {

struct TestMesh {
    RowMatrixX3f positions;
    std::vector<PointIndex> triangles;
};

/// A torus (radii R = 1, r = 0.4) of u x v quads, each split in two, oriented outwards.
TestMesh torus(int u, int v) {
    TestMesh mesh;
    mesh.positions.resize(u * v, 3);
    for (int i = 0; i < u; ++i)
        for (int j = 0; j < v; ++j) {
            const double a = 2 * M_PI * i / u, b = 2 * M_PI * j / v;
            mesh.positions.row(i * v + j) << float((1 + 0.4 * std::cos(b)) * std::cos(a)),
                float((1 + 0.4 * std::cos(b)) * std::sin(a)), float(0.4 * std::sin(b));
        }
    auto at = [&](int i, int j) { return PointIndex(((i + u) % u) * v + (j + v) % v); };
    for (int i = 0; i < u; ++i)
        for (int j = 0; j < v; ++j) {
            mesh.triangles.insert(mesh.triangles.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1)});
            mesh.triangles.insert(mesh.triangles.end(), {at(i, j), at(i + 1, j + 1), at(i, j + 1)});
        }
    return mesh;
}

/// The mesh without the triangles that have a vertex within `radius` of a centre, and without
/// the vertices no triangle uses any more (a scan has no points in its holes).
TestMesh cutHoles(const TestMesh& mesh, const std::vector<Eigen::Vector3f>& centres, float radius) {
    std::vector<PointIndex> kept;
    for (std::size_t t = 0; t < mesh.triangles.size(); t += 3) {
        bool near = false;
        for (int c = 0; c < 3; ++c)
            for (const Eigen::Vector3f& centre : centres)
                near = near || (mesh.positions.row(mesh.triangles[t + c]).transpose() - centre).norm() < radius;
        if (!near) kept.insert(kept.end(), mesh.triangles.begin() + t, mesh.triangles.begin() + t + 3);
    }
    std::vector<PointIndex> renumber(std::size_t(mesh.positions.rows()), -1);
    TestMesh cut;
    std::vector<PointIndex> used;
    for (PointIndex v : kept)
        if (renumber[std::size_t(v)] < 0) renumber[std::size_t(v)] = 0;
    PointIndex next = 0;
    for (std::size_t v = 0; v < renumber.size(); ++v)
        if (renumber[v] == 0) renumber[v] = next++, used.push_back(PointIndex(v));
    cut.positions.resize(next, 3);
    for (PointIndex i = 0; i < next; ++i) cut.positions.row(i) = mesh.positions.row(used[std::size_t(i)]);
    for (PointIndex v : kept) cut.triangles.push_back(renumber[std::size_t(v)]);
    return cut;
}

TEST(MeshBoundary, ClosedTorusHasNoLoop) {
    const TestMesh mesh = torus(48, 24);
    const MeshBoundary boundary = meshBoundary(mesh.positions, mesh.triangles);
    EXPECT_EQ(boundary.report.boundaryEdges, 0u);
    EXPECT_EQ(boundary.report.nonManifoldEdges, 0u);
    EXPECT_EQ(boundary.report.nonManifoldVertices, 0u);
    EXPECT_EQ(boundary.report.inconsistentEdges, 0u);
    EXPECT_TRUE(boundary.loops.empty());
}

TEST(MeshBoundary, CutHolesGiveOneDirectedLoopEach) {
    const TestMesh mesh = cutHoles(torus(64, 32), {{1.4f, 0, 0}, {-1.4f, 0, 0}}, 0.25f);
    const MeshBoundary boundary = meshBoundary(mesh.positions, mesh.triangles);
    ASSERT_EQ(boundary.loops.size(), 2u);
    std::size_t loopEdges = 0;
    // Directed like the triangles: each loop edge (a, b) is an edge (a, b) of a triangle.
    std::set<std::pair<PointIndex, PointIndex>> halfEdges;
    for (std::size_t t = 0; t < mesh.triangles.size(); t += 3)
        for (int c = 0; c < 3; ++c) halfEdges.insert({mesh.triangles[t + c], mesh.triangles[t + (c + 1) % 3]});
    for (const auto& loop : boundary.loops) {
        loopEdges += loop.size();
        for (std::size_t i = 0; i < loop.size(); ++i)
            EXPECT_TRUE(halfEdges.count({loop[i], loop[(i + 1) % loop.size()]}));
    }
    EXPECT_EQ(loopEdges, boundary.report.boundaryEdges);
}

TEST(MeshBoundary, ReportsDefectsWithoutFailing) {
    TestMesh mesh = cutHoles(torus(48, 24), {{1.4f, 0, 0}}, 0.25f);
    const std::size_t faces = mesh.triangles.size() / 3;
    // A repeated triangle, a degenerate one, a triangle hanging off an edge (non-manifold) and
    // a bowtie: a triangle touching the mesh at one vertex only.
    mesh.triangles.insert(mesh.triangles.end(), {mesh.triangles[0], mesh.triangles[1], mesh.triangles[2]});
    mesh.triangles.insert(mesh.triangles.end(), {mesh.triangles[3], mesh.triangles[3], mesh.triangles[4]});
    const Eigen::Index n = mesh.positions.rows();
    mesh.positions.conservativeResize(n + 3, 3);
    mesh.positions.row(n) << 0, 0, 3;
    mesh.positions.row(n + 1) << 0.1f, 0, 3;
    mesh.positions.row(n + 2) << 0, 0.1f, 3;
    mesh.triangles.insert(mesh.triangles.end(), {mesh.triangles[6], mesh.triangles[7], PointIndex(n)});
    mesh.triangles.insert(mesh.triangles.end(), {mesh.triangles[12], PointIndex(n + 1), PointIndex(n + 2)});
    const MeshBoundary boundary = meshBoundary(mesh.positions, mesh.triangles);
    EXPECT_EQ(boundary.report.triangles, faces + 4);
    EXPECT_EQ(boundary.report.duplicateTriangles, 1u);
    EXPECT_EQ(boundary.report.degenerateTriangles, 1u);
    EXPECT_EQ(boundary.report.nonManifoldEdges, 1u);
    EXPECT_GE(boundary.report.nonManifoldVertices, 1u);
    // The hole's loop is still there, the bowtie's triangle is a loop of its own.
    EXPECT_GE(boundary.loops.size(), 2u);
    std::vector<PointIndex> bad = {0, 1, PointIndex(n + 3)};
    EXPECT_THROW(meshBoundary(mesh.positions, bad), InputError);
}

TEST(MeshBoundary, ARimAlongANonManifoldSeamIsClosedAlongIt) {
    // A closed pocket (a tetrahedron) stands on one edge of a hole's rim: that edge has three
    // faces, the rim's other edges make an open chain from one of its ends to the other, and
    // the hole is closed along the edge (a scanned horse's cut hole passed along such a seam and
    // stayed open). A single fin hanging off the surface's inside is no hole.
    TestMesh mesh = cutHoles(torus(48, 24), {{1.4f, 0, 0}}, 0.25f);
    const MeshBoundary before = meshBoundary(mesh.positions, mesh.triangles);
    ASSERT_EQ(before.loops.size(), 1u);
    const std::vector<PointIndex> rim = before.loops[0];
    const PointIndex a = rim[0], b = rim[1];
    const Eigen::Index n = mesh.positions.rows();
    mesh.positions.conservativeResize(n + 2, 3);
    mesh.positions.row(n) = 0.5f * (mesh.positions.row(a) + mesh.positions.row(b)) + Eigen::RowVector3f(0, 0, 0.05f);
    mesh.positions.row(n + 1) =
        0.5f * (mesh.positions.row(a) + mesh.positions.row(b)) + Eigen::RowVector3f(0, 0, -0.05f);
    const PointIndex p = PointIndex(n), q = PointIndex(n + 1);
    mesh.triangles.insert(mesh.triangles.end(), {b, a, p, a, b, q, a, q, p, b, p, q});
    const MeshBoundary boundary = meshBoundary(mesh.positions, mesh.triangles);
    ASSERT_EQ(boundary.report.nonManifoldEdges, 1u);
    EXPECT_EQ(boundary.report.chainsClosedAlongSeams, 1u);
    EXPECT_EQ(boundary.report.openChains, 0u);
    std::size_t whole = 0;
    for (const auto& loop : boundary.loops)
        whole += loop.size() == rim.size() && std::is_permutation(loop.begin(), loop.end(), rim.begin());
    EXPECT_EQ(whole, 1u) << boundary.loops.size() << " loops";

    // One fin only, hanging from an interior edge: its two free edges are a chain whose ends
    // the fin's own edge joins; closing it would make the fin a hole.
    TestMesh finned = torus(48, 24);
    const PointIndex c = finned.triangles[0], d = finned.triangles[1];
    const Eigen::Index m = finned.positions.rows();
    finned.positions.conservativeResize(m + 1, 3);
    finned.positions.row(m) = 0.5f * (finned.positions.row(c) + finned.positions.row(d)) * 1.2f;
    finned.triangles.insert(finned.triangles.end(), {c, d, PointIndex(m)});
    const MeshBoundary fin = meshBoundary(finned.positions, finned.triangles);
    EXPECT_EQ(fin.report.nonManifoldEdges, 1u);
    EXPECT_EQ(fin.report.chainsClosedAlongSeams, 0u);
    EXPECT_TRUE(fin.loops.empty());
}

TEST(MeshBoundary, WeldsSplitVertices) {
    // Two triangles of a square, each with its own three vertices: one surface once welded.
    RowMatrixX3f positions(6, 3);
    positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 1, 0, 0, 1, 0;
    const MeshBoundary boundary = meshBoundary(positions, {0, 1, 2, 3, 4, 5});
    EXPECT_EQ(boundary.report.weldedVertices, 2u);
    EXPECT_EQ(boundary.report.boundaryEdges, 4u);
    ASSERT_EQ(boundary.loops.size(), 1u);
    EXPECT_EQ(boundary.loops[0].size(), 4u);
}

/// Every edge of the patch: a loop edge (a, b) once as (b, a), any other once each way.
void expectDisk(const StitchedPatch& patch, const std::vector<PointIndex>& loop) {
    std::map<std::pair<PointIndex, PointIndex>, int> uses;
    for (std::size_t t = 0; t < patch.triangles.size(); t += 3)
        for (int c = 0; c < 3; ++c) ++uses[{patch.triangles[t + c], patch.triangles[t + (c + 1) % 3]}];
    std::set<std::pair<PointIndex, PointIndex>> loopEdges;
    for (std::size_t i = 0; i < loop.size(); ++i) loopEdges.insert({loop[i], loop[(i + 1) % loop.size()]});
    for (const auto& [edge, count] : uses) {
        EXPECT_EQ(count, 1) << "directed edge in two triangles";
        const std::pair<PointIndex, PointIndex> back{edge.second, edge.first};
        if (loopEdges.count(back)) continue;
        EXPECT_FALSE(loopEdges.count(edge)) << "a loop edge run the mesh's way";
        EXPECT_TRUE(uses.count(back)) << "an open edge " << edge.first << "-" << edge.second;
    }
    for (const auto& edge : loopEdges) EXPECT_TRUE(uses.count({edge.second, edge.first}));
    // Euler characteristic of a disk.
    std::set<PointIndex> vertices(patch.triangles.begin(), patch.triangles.end());
    std::set<std::pair<PointIndex, PointIndex>> edges;
    for (const auto& [edge, count] : uses)
        edges.insert({std::min(edge.first, edge.second), std::max(edge.first, edge.second)});
    EXPECT_EQ(int(vertices.size()) - int(edges.size()) + int(patch.triangles.size() / 3), 1);
}

TEST(MeshChecks, CrossingTrianglesOfEverySizeAndFarFromTheOrigin) {
    // Two triangles 1e-3 across through each other, a pair beside them that only shares an
    // edge, and one triangle a million times larger away from them (in another size class:
    // it once widened every query), 1e5 from the origin.
    const Eigen::Vector3d o(1e5, -2e5, 3e5);
    const double s = 1e-3;
    const std::vector<Eigen::Vector3d> corners = {o,
                                                  o + s * Eigen::Vector3d(1, 0, 0),
                                                  o + s * Eigen::Vector3d(0, 1, 0),
                                                  o + s * Eigen::Vector3d(0.2, 0.2, -0.5),
                                                  o + s * Eigen::Vector3d(0.3, 0.3, 0.5),
                                                  o + s * Eigen::Vector3d(0.9, -0.5, 0),
                                                  o + s * Eigen::Vector3d(3, 0, 0),
                                                  o + s * Eigen::Vector3d(4, 0, 0),
                                                  o + s * Eigen::Vector3d(3, 1, 0),
                                                  o + s * Eigen::Vector3d(3, 0, 0),
                                                  o + s * Eigen::Vector3d(3, 1, 0),
                                                  o + s * Eigen::Vector3d(3, 0, 1),
                                                  o + Eigen::Vector3d(500, 0, 0),
                                                  o + Eigen::Vector3d(1500, 0, 0),
                                                  o + Eigen::Vector3d(500, 1000, 0)};
    RowMatrixX3d positions(Eigen::Index(corners.size()), 3);
    std::vector<PointIndex> triangles;
    for (std::size_t i = 0; i < corners.size(); ++i) {
        positions.row(Eigen::Index(i)) = corners[i].transpose();
        triangles.push_back(PointIndex(i));
    }
    const std::vector<uint8_t> crossing = crossingTriangles(positions, triangles, 0, corners.size() / 3);
    EXPECT_EQ(crossing, (std::vector<uint8_t>{1, 1, 0, 0, 0}));
}

/// A square grid (z = 0, spacing 1) with the faces within 4 of (10, 10) removed, and new points
/// on a jittered grid inside the hole, normals +z.
struct PlanarHole {
    TestMesh mesh;
    MeshBoundary boundary;
    std::vector<PointIndex> loop;
    RowMatrixX3f points, normals;
};
PlanarHole planarHole() {
    PlanarHole hole;
    TestMesh grid;
    const int side = 21;
    grid.positions.resize(side * side, 3);
    for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x) grid.positions.row(y * side + x) << float(x), float(y), 0.0f;
    for (int y = 0; y + 1 < side; ++y)
        for (int x = 0; x + 1 < side; ++x) {
            const PointIndex a = y * side + x, b = a + 1, c = a + side + 1, d = a + side;
            grid.triangles.insert(grid.triangles.end(), {a, b, c, a, c, d});
        }
    hole.mesh = cutHoles(grid, {{10, 10, 0}}, 4.0f);
    hole.boundary = meshBoundary(hole.mesh.positions, hole.mesh.triangles);
    EXPECT_EQ(hole.boundary.loops.size(), 2u);  // the hole and the grid's border
    const std::vector<std::vector<PointIndex>>& loops = hole.boundary.loops;
    hole.loop = loops[0].size() < loops[1].size() ? loops[0] : loops[1];
    const RowMatrixX3f jittered = testing::jitteredPlane(9, 1.0f, 0.2f, 3);
    std::vector<Eigen::RowVector3f> inside;
    for (Eigen::Index i = 0; i < jittered.rows(); ++i) {
        const Eigen::RowVector3f p = jittered.row(i) + Eigen::RowVector3f(6, 6, 0);
        if ((p - Eigen::RowVector3f(10, 10, 0)).norm() < 4.3f) inside.push_back(p);
    }
    hole.points.resize(Eigen::Index(inside.size()), 3), hole.normals.resize(Eigen::Index(inside.size()), 3);
    for (std::size_t i = 0; i < inside.size(); ++i)
        hole.points.row(Eigen::Index(i)) = inside[i], hole.normals.row(Eigen::Index(i)) << 0, 0, 1;
    return hole;
}

TEST(Stitch, PlanarHoleWithJitteredPoints) {
    const PlanarHole hole = planarHole();
    const TestMesh& mesh = hole.mesh;
    const std::vector<PointIndex>& loop = hole.loop;
    const StitchedPatch patch = stitchPatch(mesh.positions, hole.boundary.triangles, loop, hole.points, hole.normals);
    EXPECT_TRUE(patch.error.empty()) << patch.error;
    EXPECT_GT(patch.points.rows(), 20);
    expectDisk(patch, loop);
    EXPECT_GE(patch.angles.minAngle, 10.0);
    EXPECT_GE(patch.angles.medianAngle, 40.0);
    // The patch stays in the plane and faces the mesh's way (+z).
    EXPECT_LT(patch.points.col(2).cwiseAbs().maxCoeff(), 1e-6f);
    RowMatrixX3f all(mesh.positions.rows() + patch.points.rows(), 3);
    all << mesh.positions, patch.points;
    for (std::size_t t = 0; t < patch.triangles.size(); t += 3) {
        const Eigen::Vector3f a = all.row(patch.triangles[t]), b = all.row(patch.triangles[t + 1]),
                              c = all.row(patch.triangles[t + 2]);
        EXPECT_GT((b - a).cross(c - a).z(), 0.0f);
    }
}

// Another patch's triangle 0.3 over the hole (the patch of a hole beside this one): the new
// points within 0.8 of the centre stand 0.6 over the plane, so triangles from them to the
// points around cross it. Stitched with it as an obstacle, the patch leaves out the points of
// the crossing triangles and lies flat under it; the other points under it stay (a mesh
// triangle there would have cost them all).
TEST(Stitch, AvoidsObstaclesAndKeepsThePointsUnderThem) {
    PlanarHole hole = planarHole();
    for (Eigen::Index i = 0; i < hole.points.rows(); ++i)
        if ((hole.points.row(i) - Eigen::RowVector3f(10, 10, 0)).norm() < 0.8f) hole.points(i, 2) = 0.6f;
    RowMatrixX3d obstacle(3, 3);
    obstacle << 4.5, 6, 0.3, 15.5, 6, 0.3, 10, 16.5, 0.3;
    // Patch triangles (mesh rows, then the patch's points, then the obstacle) that cross it.
    auto crossingObstacle = [&](const StitchedPatch& patch) {
        const Eigen::Index n = hole.mesh.positions.rows(), m = patch.points.rows();
        RowMatrixX3d positions(n + m + 3, 3);
        positions << hole.mesh.positions.cast<double>(), patch.points.cast<double>(), obstacle;
        std::vector<PointIndex> triangles{PointIndex(n + m), PointIndex(n + m + 1), PointIndex(n + m + 2)};
        triangles.insert(triangles.end(), patch.triangles.begin(), patch.triangles.end());
        const std::vector<uint8_t> crossing = crossingTriangles(positions, triangles, 1, triangles.size() / 3);
        return std::size_t(std::count(crossing.begin(), crossing.end(), uint8_t(1)));
    };
    const MeshBoundary& boundary = hole.boundary;
    const StitchedPatch blind =
        stitchPatch(hole.mesh.positions, boundary.triangles, hole.loop, hole.points, hole.normals);
    EXPECT_GT(crossingObstacle(blind), 0u);
    EXPECT_GT(blind.points.col(2).maxCoeff(), 0.5f);
    const StitchedPatch patch =
        stitchPatch(hole.mesh.positions, boundary.triangles, hole.loop, hole.points, hole.normals, obstacle);
    EXPECT_TRUE(patch.error.empty()) << patch.error;
    expectDisk(patch, hole.loop);
    EXPECT_EQ(patch.crossing, 0u);
    EXPECT_EQ(crossingObstacle(patch), 0u);
    EXPECT_LT(patch.points.col(2).cwiseAbs().maxCoeff(), 1e-6f);
    // Of the 28 flat points under the obstacle (within 3 of (10, 9.33), a disk it covers), all
    // but the few in the raised points' triangles are kept.
    int under = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i)
        under += (patch.points.row(i).head<2>() - Eigen::RowVector2f(10, 9.33f)).norm() < 3.0f;
    EXPECT_GE(under, 20);
    EXPECT_THROW(
        stitchPatch(hole.mesh.positions, boundary.triangles, hole.loop, hole.points, hole.normals, obstacle.topRows(2)),
        InputError);
}

TEST(Stitch, SmallLoopWithoutPointsClosesFlat) {
    TestMesh mesh = cutHoles(torus(48, 24), {{1.4f, 0, 0}}, 0.05f);
    const MeshBoundary boundary = meshBoundary(mesh.positions, mesh.triangles);
    ASSERT_EQ(boundary.loops.size(), 1u);
    const StitchedPatch patch =
        stitchPatch(mesh.positions, boundary.triangles, boundary.loops[0], RowMatrixX3f(0, 3), RowMatrixX3f(0, 3));
    expectDisk(patch, boundary.loops[0]);
    EXPECT_EQ(patch.triangles.size() / 3, boundary.loops[0].size() - 2);
}

/// A planar ring of triangles (normals +z) around a hole: a regular 12-gon of circumradius 1
/// whose first edge is cut into `pieces` (a scan's rim where one side was meshed finer), with
/// the ring's outer vertices at twice the radius. Returns the mesh; `loop` is the hole's loop.
TestMesh fineEdgeHole(int pieces, std::vector<PointIndex>& loop) {
    std::vector<Eigen::Vector3f> rim;
    for (int k = 0; k < 12; ++k) {
        const float a = float(2 * M_PI * k / 12), b = float(2 * M_PI * (k + 1) / 12);
        const Eigen::Vector3f p(std::cos(a), std::sin(a), 0), q(std::cos(b), std::sin(b), 0);
        const int steps = k == 0 ? pieces : 1;
        for (int s = 0; s < steps; ++s) rim.push_back(p + (q - p) * (float(s) / float(steps)));
    }
    const int m = int(rim.size());
    TestMesh mesh;
    mesh.positions.resize(2 * m, 3);
    for (int i = 0; i < m; ++i) {
        mesh.positions.row(i) = rim[std::size_t(i)].transpose();
        mesh.positions.row(m + i) = 2.0f * rim[std::size_t(i)].transpose();
    }
    for (int i = 0; i < m; ++i) {
        const PointIndex a = i, b = (i + 1) % m, c = m + (i + 1) % m, d = m + i;
        mesh.triangles.insert(mesh.triangles.end(), {a, d, c, a, c, b});  // +z: the rim runs counter-clockwise
    }
    const MeshBoundary boundary = meshBoundary(mesh.positions, mesh.triangles);
    for (const std::vector<PointIndex>& candidate : boundary.loops)
        if (std::find(candidate.begin(), candidate.end(), 0) != candidate.end()) loop = candidate;
    return mesh;
}

// The new points nearest a rim edge cut into 8 pieces (0.065 long, the new points
// spacing 0.3) leave a triangle of 14.2 degrees that no flip, relaxation or collapse of the
// new points removes: Steiner points graded out from the short edges do.
TEST(Stitch, FineRimEdgeGetsSteinerPoints) {
    std::vector<PointIndex> loop;
    const TestMesh mesh = fineEdgeHole(8, loop);
    ASSERT_EQ(loop.size(), 19u);
    std::vector<Eigen::RowVector3f> inside;
    const RowMatrixX3f jittered = testing::jitteredPlane(9, 0.3f, 0.15f, 5);
    for (Eigen::Index i = 0; i < jittered.rows(); ++i) {
        const Eigen::RowVector3f p = jittered.row(i) - Eigen::RowVector3f(1.2f, 1.2f, 0);
        if (p.norm() < 0.75f) inside.push_back(p);
    }
    RowMatrixX3f points(Eigen::Index(inside.size()), 3), normals(Eigen::Index(inside.size()), 3);
    for (std::size_t i = 0; i < inside.size(); ++i)
        points.row(Eigen::Index(i)) = inside[i], normals.row(Eigen::Index(i)) << 0, 0, 1;
    const MeshBoundary boundary = meshBoundary(mesh.positions, mesh.triangles);
    const StitchedPatch patch = stitchPatch(mesh.positions, boundary.triangles, loop, points, normals);
    EXPECT_TRUE(patch.error.empty()) << patch.error;
    expectDisk(patch, loop);
    EXPECT_GE(patch.angles.minAngle, 20.0);
    EXPECT_GE(patch.angles.medianAngle, 40.0);
    std::size_t made = 0;
    for (std::size_t j = 0; j < patch.source.size(); ++j) {
        if (patch.source[j] >= 0) continue;
        ++made;
        // A made vertex lies in the plane and takes a loop vertex's attributes.
        EXPECT_LT(std::abs(patch.points(Eigen::Index(j), 2)), 1e-6f);
        EXPECT_NEAR(patch.normals(Eigen::Index(j), 2), 1.0f, 1e-5f);
        EXPECT_NE(std::find(loop.begin(), loop.end(), patch.beside[j]), loop.end());
    }
    EXPECT_GT(made, 0u);
    std::printf("%zu new points kept, %zu made; angles min %.1f median %.1f\n", patch.points.rows() - made, made,
                patch.angles.minAngle, patch.angles.medianAngle);
}

/// Fills the mesh and checks every hole closed, manifold, oriented, uncrossed, well shaped.
MeshFillResult expectClosedFill(const TestMesh& mesh, std::size_t holes, bool detail) {
    PointCloud vertices;
    vertices.positions = mesh.positions;
    FillOptions options;
    options.detail = detail;
    const MeshFillResult result = fillMeshHoles(vertices, mesh.triangles, options);
    EXPECT_EQ(result.stitched.size(), holes);
    for (const StitchedHole& hole : result.stitched) {
        EXPECT_EQ(hole.openEdges, 0u) << "hole " << hole.id;
        EXPECT_EQ(hole.crossing, 0u) << "hole " << hole.id;
        EXPECT_GT(hole.vertices, 0u) << "hole " << hole.id;
        EXPECT_GE(hole.angles.minAngle, 10.0) << "hole " << hole.id;
        EXPECT_GE(hole.angles.medianAngle, 40.0) << "hole " << hole.id;
        std::printf(
            "hole %d: %zu vertices, %zu triangles, %zu dropped, angles min %.1f median %.1f, open %zu, crossing %zu\n",
            hole.id, hole.vertices, hole.triangles, hole.dropped, hole.angles.minAngle, hole.angles.medianAngle,
            hole.openEdges, hole.crossing);
    }
    EXPECT_EQ(result.output.nonManifoldEdges, 0u);
    EXPECT_EQ(result.output.inconsistentEdges, 0u);
    EXPECT_EQ(result.output.nonManifoldVertices, 0u);
    std::size_t added = 0;
    for (const StitchedHole& hole : result.stitched) added += hole.vertices;
    EXPECT_EQ(result.fill.cloud.size(), std::size_t(mesh.positions.rows()) + added);
    // The input rows as they came.
    EXPECT_TRUE(result.fill.cloud.positions.topRows(mesh.positions.rows()) == mesh.positions);
    for (PointIndex v : result.triangles) EXPECT_LT(std::size_t(v), result.fill.cloud.size());
    return result;
}

TEST(MeshFill, TorusHolesCloseWatertight) {
    const TestMesh mesh = cutHoles(torus(96, 48), {{1.4f, 0, 0}, {-1.0f, 0, 0.4f}}, 0.3f);
    const MeshFillResult result = expectClosedFill(mesh, 2, false);
    EXPECT_EQ(result.input.boundaryEdges, result.fill.loops[0].points.size() + result.fill.loops[1].points.size());
    EXPECT_EQ(result.output.boundaryEdges, 0u);
    EXPECT_NEAR(std::abs(result.fill.closure), 1.0, 0.3);
    // The new vertices lie on the torus.
    for (Eigen::Index i = mesh.positions.rows(); i < Eigen::Index(result.fill.cloud.size()); ++i) {
        const Eigen::Vector3f p = result.fill.cloud.positions.row(i);
        const float ring = std::hypot(p.x(), p.y()) - 1.0f;
        EXPECT_NEAR(std::hypot(ring, p.z()), 0.4f, 0.02f);
    }
}

/// A corpus model with three holes cut as faces, `radius` of its size, around vertices drawn
/// with `seed` (at least 3 radii apart).
void fillCorpusModel(const std::string& name, float radius, unsigned seed, bool detail, MeshFillResult* out = nullptr) {
    const std::string path = "/work/shared/corpus/" + name + ".obj";
    if (!std::ifstream(path)) GTEST_SKIP() << path << " not found";
    const obj::Mesh model = obj::read(path);
    const TestMesh mesh{model.cloud.positions, model.triangles};
    const float size = (mesh.positions.colwise().maxCoeff() - mesh.positions.colwise().minCoeff()).maxCoeff();
    std::mt19937 rng(seed);
    std::vector<Eigen::Vector3f> centres;
    for (int tries = 0; tries < 10000 && centres.size() < 3; ++tries) {
        const Eigen::Vector3f c = mesh.positions.row(Eigen::Index(rng() % uint32_t(mesh.positions.rows())));
        bool apart = true;
        for (const Eigen::Vector3f& other : centres) apart = apart && (other - c).norm() > 3 * radius * size;
        if (apart) centres.push_back(c);
    }
    const TestMesh cut = cutHoles(mesh, centres, radius * size);
    const MeshBoundary boundary = meshBoundary(cut.positions, cut.triangles);
    const MeshFillResult result = expectClosedFill(cut, boundary.loops.size(), detail);
    EXPECT_EQ(result.input.boundaryEdges, boundary.report.boundaryEdges);
    EXPECT_EQ(result.output.boundaryEdges, 0u);
    if (out) *out = result;
}

TEST(MeshFill, BumpyCubeHolesCloseWatertight) { fillCorpusModel("bumpy-cube", 0.05f, 1, true); }

// Before the stitch left out the points of crossing triangles, 4 of this case's patch triangles
// crossed the mesh and its smallest angle was 4.6 degrees.
TEST(MeshFill, ElephantHolesCloseWatertight) { fillCorpusModel("elephant", 0.1f, 3, true); }

// Three r = 0.1 holes in a scan with fine relief: without the slivers' collapses the second
// hole's patch keeps an 11.3 degree triangle (the others 28.3 and 26.6); with them 20.8.
TEST(MeshFill, ArmadilloHolesCloseWatertightWithoutSlivers) {
    MeshFillResult result;
    fillCorpusModel("armadillo", 0.1f, 1, true, &result);
    for (const StitchedHole& hole : result.stitched) EXPECT_GE(hole.angles.minAngle, 15.0) << "hole " << hole.id;
}

TEST(MeshFill, DecimatedMaxHolesCloseWatertight) { fillCorpusModel("decimated-max", 0.05f, 1, true); }

// Three r = 0.1 holes each in the arm and the camelhead (thin, curved parts): with the last of
// four repair stitches kept, the arm's hole 2 crossed the mesh in 21 triangles and two of the
// camelhead's in 12 and 8; with the least-crossing of up to 16, none.
TEST(MeshFill, ArmHolesCloseWithoutCrossings) { fillCorpusModel("arm", 0.1f, 2, true); }
TEST(MeshFill, CamelheadHolesCloseWithoutCrossings) { fillCorpusModel("camelhead", 0.1f, 1, true); }

}  // namespace
}  // namespace mend
