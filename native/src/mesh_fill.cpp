#include "mend/mesh_fill.h"

#include "timed_stage.h"

#include "mend/geometry/neighbors.h"
#include "mend/geometry/normals.h"
#include "mend/holes/closure.h"
#include "mend/holes/sampling_regularity.h"
#include "mend/mesh/mesh_checks.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

namespace mend {
namespace {

uint64_t edgeKey(PointIndex a, PointIndex b) {
    if (a > b) std::swap(a, b);
    return (uint64_t(uint32_t(a)) << 32) | uint32_t(b);
}

/// Area-weighted vertex normals of the triangles (zero on a vertex of none).
RowMatrixX3f faceNormals(Eigen::Index rows, const RowMatrixX3f& positions, const std::vector<PointIndex>& triangles,
                         const std::vector<PointIndex>& rowOf) {
    RowMatrixX3d sum = RowMatrixX3d::Zero(rows, 3);
    for (std::size_t t = 0; t + 2 < triangles.size(); t += 3) {
        const Eigen::Vector3d a = positions.row(triangles[t]).cast<double>().transpose();
        const Eigen::Vector3d b = positions.row(triangles[t + 1]).cast<double>().transpose();
        const Eigen::Vector3d c = positions.row(triangles[t + 2]).cast<double>().transpose();
        const Eigen::Vector3d n = (b - a).cross(c - a);  // twice the area, along the normal
        for (int k = 0; k < 3; ++k) sum.row(rowOf[triangles[t + std::size_t(k)]]) += n.transpose();
    }
    RowMatrixX3f normals = RowMatrixX3f::Zero(rows, 3);
    for (Eigen::Index i = 0; i < rows; ++i) {
        const double length = sum.row(i).norm();
        if (length > 0) normals.row(i) = (sum.row(i) / length).cast<float>();
    }
    return normals;
}

HoleLoop describeMeshLoop(const std::vector<PointIndex>& points, const RowMatrixX3f& positions,
                          const std::vector<float>& nearest, const std::vector<PointIndex>& rowOf) {
    HoleLoop loop;
    loop.points = points;
    loop.meanProbability = 1.0;
    const double count = double(points.size());
    for (PointIndex p : points) {
        loop.centroid += positions.row(p).cast<double>().transpose();
        loop.spacing += nearest[std::size_t(rowOf[p])];
    }
    loop.centroid /= count;
    loop.spacing /= count;
    Eigen::Vector3d vectorArea = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < points.size(); ++i) {
        const Eigen::Vector3d a = positions.row(points[i]).cast<double>().transpose() - loop.centroid;
        const Eigen::Vector3d b =
            positions.row(points[(i + 1) % points.size()]).cast<double>().transpose() - loop.centroid;
        loop.perimeter += (b - a).norm();
        vectorArea += 0.5 * a.cross(b);
        for (PointIndex q : points)
            loop.diameter =
                std::max(loop.diameter, (positions.row(points[i]) - positions.row(q)).cast<double>().norm());
    }
    loop.area = vectorArea.norm();
    if (loop.area > 0) loop.normal = vectorArea / loop.area;
    return loop;
}

}  // namespace

MeshDetection detectMeshHoles(const PointCloud& vertices, const std::vector<PointIndex>& triangles,
                              const DetectOptions& options, Interrupter* interrupter) {
    vertices.validate();
    const std::size_t n = vertices.size();
    for (std::size_t i = 0; i < n; ++i)
        if (!vertices.positions.row(Eigen::Index(i)).allFinite())
            throw InputError("vertex " + std::to_string(i) + " has a non-finite coordinate");
    if (n < std::size_t(options.boundary.k + 1))
        throw InputError("mesh hole detection needs at least " + std::to_string(options.boundary.k + 1) +
                         " vertices, got " + std::to_string(n));
    MeshDetection result;
    {
        StageScope stage(interrupter, "mesh boundary");
        result.boundary = meshBoundary(vertices.positions, triangles);
    }
    const MeshBoundary& boundary = result.boundary;
    DetectionResult& detection = result.detection;
    detection.coincident = boundary.coincident;
    const CoincidentPoints& coincident = detection.coincident;
    // The stages measure one row per position: the first rows, numbered rowOf.
    std::vector<PointIndex> rowOf(n), firstRows;
    if (coincident.any()) {
        for (std::size_t i = 0; i < n; ++i) rowOf[i] = coincident.distinctOf[i];
        firstRows = coincident.firstRow;
    } else {
        std::iota(rowOf.begin(), rowOf.end(), 0);
        firstRows = rowOf;
    }
    const Eigen::Index m = Eigen::Index(firstRows.size());
    RowMatrixX3f distinct(m, 3), given(0, 3);
    for (Eigen::Index i = 0; i < m; ++i) distinct.row(i) = vertices.positions.row(firstRows[std::size_t(i)]);
    const bool ownNormals = normalsUsable(vertices.normals, n);
    if (ownNormals) {
        given.resize(m, 3);
        for (Eigen::Index i = 0; i < m; ++i) given.row(i) = vertices.normals.row(firstRows[std::size_t(i)]);
    } else {
        given = faceNormals(m, vertices.positions, boundary.triangles, rowOf);
    }
    const KdTree tree(distinct);
    const ComputationNormals computation = normalsForComputation(tree, given, options.normals, interrupter);
    const RowMatrixX3f& normals = computation.get();
    if (!ownNormals) {
        detection.normalsEstimated = true;
        detection.estimatedNormals.resize(Eigen::Index(n), 3);
        for (std::size_t i = 0; i < n; ++i) detection.estimatedNormals.row(Eigen::Index(i)) = normals.row(rowOf[i]);
    }
    const int k = std::min<int>(options.boundary.k, int(m) - 1);
    const Neighborhoods near = tree.knnSelf(k);
    std::vector<float> nearest(static_cast<std::size_t>(m)), density(static_cast<std::size_t>(m));
    for (std::size_t i = 0; i < std::size_t(m); ++i) {
        nearest[i] = std::sqrt(near.distances2[std::size_t(near.begin(i))]);
        density[i] = densitySpacing(std::sqrt(near.distances2[std::size_t(near.end(i) - 1)]), k);
    }
    detection.spacing = std::accumulate(nearest.begin(), nearest.end(), 0.0) / double(m);
    detection.closure = surfaceClosure(tree, normals, density, interrupter);
    for (const std::vector<PointIndex>& points : boundary.loops)
        detection.loops.push_back(describeMeshLoop(points, vertices.positions, nearest, rowOf));
    // Largest first, as detection numbers them; ties by centroid.
    std::sort(detection.loops.begin(), detection.loops.end(), [](const HoleLoop& a, const HoleLoop& b) {
        if (a.perimeter != b.perimeter) return a.perimeter > b.perimeter;
        return std::lexicographical_compare(a.centroid.data(), a.centroid.data() + 3, b.centroid.data(),
                                            b.centroid.data() + 3);
    });
    for (std::size_t i = 0; i < detection.loops.size(); ++i) detection.loops[i].id = int32_t(i);
    classifyLoops(detection.loops, detection.closure);
    detection.holeId = holeIdsPerPoint(detection.loops, n);
    if (coincident.any())
        for (std::size_t i = 0; i < n; ++i) detection.holeId[i] = detection.holeId[std::size_t(firstRows[rowOf[i]])];
    detection.probability.assign(n, 0.0f);
    for (std::size_t i = 0; i < n; ++i)
        if (detection.holeId[i] >= 0) detection.probability[i] = 1.0f;
    return result;
}

namespace {

/// Which triangles of the patches, patch after patch (as the filled mesh lists them), cross a
/// triangle of the mesh or of any patch (their own included): one flag per patch triangle. The
/// patches' new vertices follow the mesh's rows, patch after patch.
std::vector<uint8_t> patchTriangleCrossings(const RowMatrixX3f& vertices, const std::vector<PointIndex>& meshTriangles,
                                            const std::vector<StitchedPatch>& patches) {
    const PointIndex n = PointIndex(vertices.rows());
    Eigen::Index total = vertices.rows();
    for (const StitchedPatch& patch : patches) total += patch.points.rows();
    RowMatrixX3d positions(total, 3);
    positions.topRows(vertices.rows()) = vertices.cast<double>();
    std::vector<PointIndex> all = meshTriangles;
    Eigen::Index at = vertices.rows();
    for (const StitchedPatch& patch : patches) {
        positions.middleRows(at, patch.points.rows()) = patch.points.cast<double>();
        for (PointIndex v : patch.triangles) all.push_back(v >= n ? v + PointIndex(at) - n : v);
        at += patch.points.rows();
    }
    return crossingTriangles(positions, all, meshTriangles.size() / 3, all.size() / 3);
}

/// Per patch, how many of its triangles the flags of patchTriangleCrossings mark.
std::vector<std::size_t> crossingsPerPatch(const std::vector<uint8_t>& flags,
                                           const std::vector<StitchedPatch>& patches) {
    std::vector<std::size_t> count(patches.size(), 0);
    std::size_t t = 0;
    for (std::size_t h = 0; h < patches.size(); ++h)
        for (const std::size_t last = t + patches[h].triangles.size() / 3; t < last; ++t) count[h] += flags[t];
    return count;
}

/// The triangles of every patch but `skip`, 3 rows of corners each (stitchPatch's obstacles).
RowMatrixX3d otherPatchCorners(const RowMatrixX3f& vertices, const std::vector<StitchedPatch>& patches,
                               std::size_t skip) {
    const PointIndex n = PointIndex(vertices.rows());
    std::size_t count = 0;
    for (std::size_t h = 0; h < patches.size(); ++h)
        if (h != skip) count += patches[h].triangles.size();
    RowMatrixX3d corners(Eigen::Index(count), 3);
    Eigen::Index at = 0;
    for (std::size_t h = 0; h < patches.size(); ++h) {
        if (h == skip) continue;
        for (PointIndex v : patches[h].triangles)
            corners.row(at++) = (v >= n ? patches[h].points.row(v - n) : vertices.row(v)).cast<double>();
    }
    return corners;
}

}  // namespace

MeshFillResult fillMeshHoles(const PointCloud& vertices, const std::vector<PointIndex>& triangles,
                             const FillOptions& options, Interrupter* interrupter, const DetectionResult* given) {
    MeshDetection found;
    if (given) {
        if (given->holeId.size() != vertices.size())
            throw InputError("the detection was run on another mesh (" + std::to_string(given->holeId.size()) +
                             " vertices, this one has " + std::to_string(vertices.size()) + ")");
        found.boundary = meshBoundary(vertices.positions, triangles);
        found.detection = *given;
    } else {
        found = detectMeshHoles(vertices, triangles, options.detect, interrupter);
    }
    MeshFillResult result;
    result.input = found.boundary.report;
    FillResult fill = fillDetectedHoles(vertices, found.detection, options, interrupter);

    const std::size_t n = fill.inputPoints;
    const PointCloud& cloud = fill.cloud;
    const Attribute* filledColumn = cloud.find("filled");
    const int32_t* holeIds = cloud.find("hole_id")->data<int32_t>();
    // Per hole: the stitch, and which fill rows its vertices come from (-1: made by the stitch).
    std::vector<PointIndex> rows;
    std::vector<int32_t> rowHole;
    RowMatrixX3f positions, normals;
    std::vector<std::pair<std::size_t, std::size_t>> holeTriangles;
    std::vector<StageTiming> meshTimings;
    // Per patch triangle of the final patches, whether it crosses the filled mesh elsewhere (empty:
    // not measured by the stitch stage; the checks measure it).
    std::vector<uint8_t> crossingFlags;
    {
        TimedStage stage(meshTimings, interrupter, "stitch");
        const RowMatrixX3f inputPositions = cloud.positions.topRows(Eigen::Index(n));
        // Per hole: its new points (fill rows) and their stitch.
        std::vector<std::vector<PointIndex>> own(fill.holes.size());
        std::vector<RowMatrixX3f> holePoints(fill.holes.size()), holeNormals(fill.holes.size());
        std::vector<StitchedPatch> patches(fill.holes.size());
        auto stitchHole = [&](std::size_t h, const RowMatrixX3d& obstacles) {
            const HoleLoop& loop = found.detection.loops[std::size_t(fill.holes[h].loop.id)];
            return stitchPatch(inputPositions, found.boundary.triangles, loop.points, holePoints[h], holeNormals[h],
                               obstacles);
        };
        for (std::size_t h = 0; h < fill.holes.size(); ++h) {
            throwIfInterrupted(interrupter);
            for (std::size_t r = n; r < cloud.size(); ++r)
                if (holeIds[r] == fill.holes[h].loop.id && (!filledColumn || filledColumn->get(r) != 0))
                    own[h].push_back(PointIndex(r));
            holePoints[h].resize(Eigen::Index(own[h].size()), 3), holeNormals[h].resize(Eigen::Index(own[h].size()), 3);
            for (std::size_t j = 0; j < own[h].size(); ++j) {
                holePoints[h].row(Eigen::Index(j)) = cloud.positions.row(own[h][j]);
                holeNormals[h].row(Eigen::Index(j)) = cloud.normals.row(own[h][j]);
            }
            patches[h] = stitchHole(h, RowMatrixX3d());
        }
        // Patches crossing one another (two holes side by side, whose patches each avoid only
        // the mesh): each patch that crosses another is stitched again with the other patches'
        // triangles as obstacles, and the new stitch kept when it crosses less.
        if (patches.size() > 1) {
            crossingFlags = patchTriangleCrossings(inputPositions, found.boundary.triangles, patches);
            std::vector<std::size_t> crossing = crossingsPerPatch(crossingFlags, patches);
            for (std::size_t h = 0; h < patches.size(); ++h) {
                throwIfInterrupted(interrupter);
                if (crossing[h] <= patches[h].crossing) continue;  // none, or with the mesh only
                StitchedPatch again = stitchHole(h, otherPatchCorners(inputPositions, patches, h));
                if (again.crossing >= crossing[h]) continue;
                patches[h] = std::move(again);
                crossingFlags = patchTriangleCrossings(inputPositions, found.boundary.triangles, patches);
                crossing = crossingsPerPatch(crossingFlags, patches);
            }
        }
        for (std::size_t h = 0; h < patches.size(); ++h) {
            const FilledHole& hole = fill.holes[h];
            StitchedPatch& patch = patches[h];
            StitchedHole stats;
            stats.id = hole.loop.id;
            stats.vertices = std::size_t(patch.points.rows());
            stats.triangles = patch.triangles.size() / 3;
            stats.dropped = patch.dropped;
            stats.angles = patch.angles;
            stats.error = patch.error;
            result.stitched.push_back(stats);
            // Rows after the input: this hole's vertices follow the earlier holes'.
            const PointIndex shift = PointIndex(rows.size());
            const std::size_t firstTriangle = result.triangles.size() / 3;
            for (PointIndex v : patch.triangles) result.triangles.push_back(v >= PointIndex(n) ? v + shift : v);
            holeTriangles.push_back({firstTriangle, result.triangles.size() / 3});
            // Face properties for the new triangles: the input triangle on the loop's first edge.
            const HoleLoop& loop = found.detection.loops[std::size_t(hole.loop.id)];
            std::size_t beside = 0;
            for (std::size_t t = 0; t < found.boundary.triangles.size() / 3; ++t) {
                const PointIndex* f = &found.boundary.triangles[3 * t];
                if (std::count(f, f + 3, loop.points[0]) && std::count(f, f + 3, loop.points[1])) {
                    beside = found.boundary.triangleSource[t];
                    break;
                }
            }
            result.triangleSource.insert(result.triangleSource.end(), patch.triangles.size() / 3, beside);
            for (std::size_t j = 0; j < patch.source.size(); ++j) {
                rows.push_back(patch.source[j] >= 0 ? own[h][std::size_t(patch.source[j])] : patch.beside[j]);
                rowHole.push_back(hole.loop.id);
            }
        }
        positions.resize(Eigen::Index(rows.size()), 3);
        normals.resize(Eigen::Index(rows.size()), 3);
        Eigen::Index at = 0;
        for (const StitchedPatch& patch : patches) {
            positions.middleRows(at, patch.points.rows()) = patch.points;
            normals.middleRows(at, patch.points.rows()) = patch.normals;
            at += patch.points.rows();
        }
    }

    // The cloud cut to the input rows and the patches' vertices.
    PointCloud out;
    const Eigen::Index total = Eigen::Index(n + rows.size());
    out.positions.resize(total, 3);
    out.positions.topRows(Eigen::Index(n)) = cloud.positions.topRows(Eigen::Index(n));
    out.positions.bottomRows(Eigen::Index(rows.size())) = positions;
    out.normals.resize(total, 3);
    out.normals.topRows(Eigen::Index(n)) = cloud.normals.topRows(Eigen::Index(n));
    out.normals.bottomRows(Eigen::Index(rows.size())) = normals;
    for (const Attribute& column : cloud.attributes) {
        Attribute& to = out.attributes.emplace_back(column.name, column.type, column.components, std::size_t(total));
        const std::size_t size = column.rowSize();
        std::memcpy(to.bytes.data(), column.bytes.data(), n * size);
        for (std::size_t j = 0; j < rows.size(); ++j)
            std::memcpy(to.bytes.data() + (n + j) * size, column.bytes.data() + std::size_t(rows[j]) * size, size);
        static const char* coordinates[] = {"x", "y", "z", "nx", "ny", "nz"};
        for (int c = 0; c < 6; ++c)
            if (column.name == coordinates[c] && column.components == 1)
                for (std::size_t j = 0; j < rows.size(); ++j)
                    to.set(n + j, 0, (c < 3 ? positions : normals)(Eigen::Index(j), c % 3));
    }
    // A vertex the stitch made copies the attributes of the loop vertex it was made at; it is a
    // new one of its hole (detail 0: no synthesis placed it).
    if (Attribute* filled = out.find("filled"))
        for (std::size_t j = 0; j < rows.size(); ++j) filled->set(n + j, 0, 1);
    if (Attribute* holeId = out.find("hole_id"))
        for (std::size_t j = 0; j < rows.size(); ++j) holeId->set(n + j, 0, rowHole[j]);
    if (Attribute* detail = out.find("detail"))
        for (std::size_t j = 0; j < rows.size(); ++j)
            if (std::size_t(rows[j]) < n) detail->set(n + j, 0, 0.0);
    fill.cloud = std::move(out);
    result.fill = std::move(fill);

    // Checks of the filled mesh.
    {
        TimedStage stage(meshTimings, interrupter, "mesh checks");
        std::vector<PointIndex> all = found.boundary.triangles;
        const std::size_t firstNew = all.size() / 3;
        all.insert(all.end(), result.triangles.begin(), result.triangles.end());
        const MeshBoundary filled = meshBoundary(result.fill.cloud.positions, all);
        result.output = filled.report;
        std::unordered_map<uint64_t, int> uses;  // faces per edge of the filled mesh
        for (std::size_t t = 0; t < filled.triangles.size(); t += 3)
            for (int c = 0; c < 3; ++c)
                ++uses[edgeKey(filled.triangles[t + std::size_t(c)], filled.triangles[t + std::size_t((c + 1) % 3)])];
        // The stitch stage's flags are of the same positions and triangles when it measured them.
        const std::vector<uint8_t> crossing =
            crossingFlags.empty()
                ? crossingTriangles(result.fill.cloud.positions.cast<double>(), all, firstNew, all.size() / 3)
                : std::move(crossingFlags);
        for (std::size_t h = 0; h < result.stitched.size(); ++h) {
            StitchedHole& stats = result.stitched[h];
            const auto [first, last] = holeTriangles[h];
            for (std::size_t t = first; t < last; ++t) stats.crossing += crossing[t];
            // Open edges: loop edges and patch edges still in one triangle of the filled mesh.
            std::unordered_set<uint64_t> own;
            const std::vector<PointIndex>& loop = result.fill.loops[std::size_t(stats.id)].points;
            for (std::size_t i = 0; i < loop.size(); ++i) own.insert(edgeKey(loop[i], loop[(i + 1) % loop.size()]));
            for (std::size_t t = first; t < last; ++t)
                for (int c = 0; c < 3; ++c)
                    own.insert(edgeKey(result.triangles[3 * t + std::size_t(c)],
                                       result.triangles[3 * t + std::size_t((c + 1) % 3)]));
            for (uint64_t edge : own) {
                const auto it = uses.find(edge);
                stats.openEdges += it == uses.end() || it->second == 1;
            }
        }
    }
    result.fill.timings.insert(result.fill.timings.end(), meshTimings.begin(), meshTimings.end());
    return result;
}

}  // namespace mend
