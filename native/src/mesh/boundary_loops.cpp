#include "mend/mesh/boundary_loops.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <numeric>
#include <optional>
#include <queue>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace mend {
namespace {

uint64_t edgeKey(PointIndex a, PointIndex b) {
    if (a > b) std::swap(a, b);
    return (uint64_t(uint32_t(a)) << 32) | uint32_t(b);
}

/// Per undirected edge: how many kept triangles have it, and how many run along it as (low, high).
struct EdgeUse {
    int faces = 0;
    int forward = 0;
    int firstFace = -1;
};

int findRoot(std::vector<int>& parent, int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
}

/// Vertices whose kept triangles form more than one fan (joined across the edges at the vertex).
std::size_t countNonManifoldVertices(std::size_t vertexCount, const std::vector<PointIndex>& triangles) {
    const std::size_t faces = triangles.size() / 3;
    std::vector<int64_t> offsets(vertexCount + 1, 0);
    for (PointIndex v : triangles) ++offsets[static_cast<std::size_t>(v) + 1];
    for (std::size_t v = 0; v < vertexCount; ++v) offsets[v + 1] += offsets[v];
    std::vector<int> incident(triangles.size());
    std::vector<int64_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::size_t f = 0; f < faces; ++f)
        for (int c = 0; c < 3; ++c) incident[static_cast<std::size_t>(fill[triangles[3 * f + c]]++)] = int(f);
    std::size_t count = 0;
    std::vector<int> parent;
    std::unordered_map<PointIndex, int> firstAt;  // other end of an edge at v -> local face slot
    for (std::size_t v = 0; v < vertexCount; ++v) {
        const int64_t begin = offsets[v], end = offsets[v + 1];
        if (end - begin < 2) continue;
        parent.resize(static_cast<std::size_t>(end - begin));
        std::iota(parent.begin(), parent.end(), 0);
        firstAt.clear();
        for (int64_t i = begin; i < end; ++i) {
            const std::size_t f = static_cast<std::size_t>(incident[static_cast<std::size_t>(i)]);
            for (int c = 0; c < 3; ++c) {
                const PointIndex other = triangles[3 * f + c];
                if (other == PointIndex(v)) continue;
                const auto [at, inserted] = firstAt.emplace(other, int(i - begin));
                if (!inserted) parent[findRoot(parent, at->second)] = findRoot(parent, int(i - begin));
            }
        }
        int roots = 0;
        for (int i = 0; i < int(parent.size()); ++i) roots += findRoot(parent, i) == i;
        count += roots > 1;
    }
    return count;
}

/// The interior vertices, from the chain's last vertex towards its first, of the shortest path
/// of non-manifold edges between the two that passes through no other vertex of the chain and
/// is at most half as long as the chain (a short seam across a hole's rim, not the edge that a
/// dangling fin of faces hangs from, which is about as long as the fin's free edges); none
/// when there is no such path.
std::optional<std::vector<PointIndex>> seamBetween(
    const std::vector<PointIndex>& chain, const std::unordered_map<PointIndex, std::vector<PointIndex>>& nonManifold,
    const RowMatrixX3f& positions) {
    if (chain.size() < 3 || nonManifold.empty()) return std::nullopt;
    const PointIndex from = chain.back(), to = chain.front();
    if (from == to || !nonManifold.count(from) || !nonManifold.count(to)) return std::nullopt;
    auto length = [&](PointIndex a, PointIndex b) { return double((positions.row(a) - positions.row(b)).norm()); };
    double chainLength = 0;
    for (std::size_t i = 0; i + 1 < chain.size(); ++i) chainLength += length(chain[i], chain[i + 1]);
    const double longest = 0.5 * chainLength;
    const std::unordered_set<PointIndex> onChain(chain.begin(), chain.end());
    std::unordered_map<PointIndex, double> distance{{from, 0.0}};
    std::unordered_map<PointIndex, PointIndex> previous;
    using Entry = std::pair<double, PointIndex>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
    queue.push({0.0, from});
    while (!queue.empty()) {
        const auto [d, v] = queue.top();
        queue.pop();
        if (d > distance[v] || d > longest) continue;
        if (v == to) break;
        const auto around = nonManifold.find(v);
        if (around == nonManifold.end()) continue;
        for (PointIndex w : around->second) {
            if (w != to && onChain.count(w)) continue;
            const double next = d + length(v, w);
            const auto known = distance.find(w);
            if (known != distance.end() && known->second <= next) continue;
            distance[w] = next;
            previous[w] = v;
            queue.push({next, w});
        }
    }
    const auto reached = distance.find(to);
    if (reached == distance.end() || !(reached->second < longest)) return std::nullopt;
    std::vector<PointIndex> seam;
    for (PointIndex v = previous[to]; v != from; v = previous[v]) seam.push_back(v);
    std::reverse(seam.begin(), seam.end());  // from the chain's last vertex towards its first
    return seam;
}

}  // namespace

MeshBoundary meshBoundary(const RowMatrixX3f& positions, const std::vector<PointIndex>& triangles) {
    const std::size_t n = static_cast<std::size_t>(positions.rows());
    if (triangles.size() % 3 != 0) throw InputError("mesh: the triangle list is not a multiple of 3 indices");
    for (std::size_t i = 0; i < triangles.size(); ++i)
        if (triangles[i] < 0 || static_cast<std::size_t>(triangles[i]) >= n)
            throw InputError("mesh: triangle " + std::to_string(i / 3) + " has vertex index " +
                             std::to_string(triangles[i]) + ", the mesh has " + std::to_string(n) + " vertices");
    MeshBoundary result;
    MeshReport& report = result.report;
    report.triangles = triangles.size() / 3;
    result.coincident = findCoincidentPoints(positions);
    const CoincidentPoints& coincident = result.coincident;
    if (coincident.any()) report.weldedVertices = n - coincident.distinctCount();
    auto weld = [&](PointIndex v) {
        return coincident.any() ? coincident.firstRow[static_cast<std::size_t>(coincident.distinctOf[v])] : v;
    };

    // Kept triangles: welded, not degenerate, not a repeat of an earlier one.
    std::unordered_map<uint64_t, std::vector<std::array<PointIndex, 3>>> seen;  // by two smallest ids
    for (std::size_t f = 0; f < report.triangles; ++f) {
        const std::array<PointIndex, 3> t = {weld(triangles[3 * f]), weld(triangles[3 * f + 1]),
                                             weld(triangles[3 * f + 2])};
        const Eigen::Vector3d a = positions.row(t[0]).cast<double>().transpose();
        const Eigen::Vector3d b = positions.row(t[1]).cast<double>().transpose();
        const Eigen::Vector3d c = positions.row(t[2]).cast<double>().transpose();
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || (b - a).cross(c - a).squaredNorm() == 0.0) {
            ++report.degenerateTriangles;
            continue;
        }
        std::array<PointIndex, 3> sorted = t;
        std::sort(sorted.begin(), sorted.end());
        auto& bucket = seen[edgeKey(sorted[0], sorted[1])];
        if (std::find(bucket.begin(), bucket.end(), sorted) != bucket.end()) {
            ++report.duplicateTriangles;
            continue;
        }
        bucket.push_back(sorted);
        result.triangles.insert(result.triangles.end(), t.begin(), t.end());
        result.triangleSource.push_back(f);
    }

    // Edge use.
    std::unordered_map<uint64_t, EdgeUse> edges;
    const std::size_t faces = result.triangles.size() / 3;
    edges.reserve(faces * 2);
    for (std::size_t f = 0; f < faces; ++f)
        for (int c = 0; c < 3; ++c) {
            const PointIndex a = result.triangles[3 * f + c], b = result.triangles[3 * f + (c + 1) % 3];
            EdgeUse& use = edges[edgeKey(a, b)];
            ++use.faces;
            use.forward += a < b;
            if (use.firstFace < 0) use.firstFace = int(f);
        }
    report.edges = edges.size();
    // Boundary adjacency: per vertex, its boundary edges' other ends.
    std::unordered_map<PointIndex, std::vector<PointIndex>> around;
    std::unordered_map<uint64_t, bool> boundaryForward;  // the triangle runs along it as (low, high)
    for (const auto& [key, use] : edges) {
        if (use.faces >= 3) ++report.nonManifoldEdges;
        if (use.faces == 2 && (use.forward == 2 || use.forward == 0)) ++report.inconsistentEdges;
        if (use.faces != 1) continue;
        ++report.boundaryEdges;
        const PointIndex a = PointIndex(key >> 32), b = PointIndex(key & 0xffffffffu);
        around[a].push_back(b);
        around[b].push_back(a);
        boundaryForward[key] = use.forward == 1;
    }
    report.nonManifoldVertices = countNonManifoldVertices(n, result.triangles);

    // Walk the boundary edges into simple cycles (deterministic: start vertices increasing).
    std::vector<PointIndex> starts;
    for (auto& [v, others] : around) {
        std::sort(others.begin(), others.end());
        starts.push_back(v);
    }
    // Vertices of an odd number of boundary edges first (the ends of open chains), so that a
    // chain is walked from one end to the other rather than in two pieces from its middle.
    std::sort(starts.begin(), starts.end(), [&](PointIndex a, PointIndex b) {
        const bool oddA = around[a].size() % 2 == 1, oddB = around[b].size() % 2 == 1;
        return oddA != oddB ? oddA : a < b;
    });
    std::unordered_set<uint64_t> used;
    std::unordered_map<PointIndex, std::size_t> onPath;
    std::vector<std::vector<PointIndex>> chains;
    std::unordered_map<PointIndex, std::vector<PointIndex>>
        nonManifold;  // per vertex, its non-manifold edges' other ends
    for (const auto& [key, use] : edges) {
        if (use.faces < 3) continue;
        const PointIndex a = PointIndex(key >> 32), b = PointIndex(key & 0xffffffffu);
        nonManifold[a].push_back(b);
        nonManifold[b].push_back(a);
    }
    for (auto& [v, others] : nonManifold) std::sort(others.begin(), others.end());
    for (PointIndex start : starts) {
        for (PointIndex first : around[start]) {
            if (used.count(edgeKey(start, first))) continue;
            std::vector<PointIndex> path{start};
            onPath.clear();
            onPath[start] = 0;
            used.insert(edgeKey(start, first));
            PointIndex current = first;
            bool closed = false;
            while (true) {
                const auto again = onPath.find(current);
                if (again != onPath.end()) {
                    // Back at a vertex of the path: the cycle since is a loop.
                    std::vector<PointIndex> cycle(path.begin() + std::ptrdiff_t(again->second), path.end());
                    for (PointIndex v : cycle) onPath.erase(v);
                    path.resize(again->second);
                    if (cycle.size() >= 3) result.loops.push_back(std::move(cycle));
                    if (path.empty()) {
                        closed = true;
                        break;
                    }
                }
                onPath[current] = path.size();
                path.push_back(current);
                PointIndex next = -1;
                for (PointIndex other : around[current])
                    if (!used.count(edgeKey(current, other))) {
                        next = other;
                        break;
                    }
                if (next < 0) break;
                used.insert(edgeKey(current, next));
                current = next;
            }
            if (!closed && path.size() > 1) chains.push_back(std::move(path));
        }
    }
    // An open chain whose ends are joined by a short seam of non-manifold edges (faces that
    // share an edge three ways where the rim passes) is closed along the seam: the rim runs
    // along it.
    for (std::vector<PointIndex>& chain : chains) {
        const std::optional<std::vector<PointIndex>> seam = seamBetween(chain, nonManifold, positions);
        // A dangling fin's free edges and the edges it hangs from close around the fin itself:
        // the faces along its chain all have their third corners on the loop too. A hole's rim
        // faces lie outside it.
        auto finLike = [&] {
            std::unordered_set<PointIndex> loop(chain.begin(), chain.end());
            loop.insert(seam->begin(), seam->end());
            std::size_t inside = 0;
            for (std::size_t i = 0; i + 1 < chain.size(); ++i) {
                const std::size_t f = std::size_t(edges.at(edgeKey(chain[i], chain[i + 1])).firstFace);
                for (int c = 0; c < 3; ++c) {
                    const PointIndex corner = result.triangles[3 * f + c];
                    if (corner != chain[i] && corner != chain[i + 1]) inside += loop.count(corner);
                }
            }
            return inside == chain.size() - 1;
        };
        if (!seam || finLike()) {
            ++report.openChains;
            continue;
        }
        chain.insert(chain.end(), seam->begin(), seam->end());
        ++report.chainsClosedAlongSeams;
        result.loops.push_back(std::move(chain));
    }
    // Direct each loop like its triangles: they run along edge (a, b) of the loop as (a, b).
    for (std::vector<PointIndex>& loop : result.loops) {
        int agree = 0;
        for (std::size_t i = 0; i < loop.size(); ++i) {
            const PointIndex a = loop[i], b = loop[(i + 1) % loop.size()];
            const auto it = boundaryForward.find(edgeKey(a, b));
            if (it == boundaryForward.end()) continue;
            agree += (it->second == (a < b)) ? 1 : -1;
        }
        if (agree < 0) std::reverse(loop.begin(), loop.end());
    }
    return result;
}

}  // namespace mend
