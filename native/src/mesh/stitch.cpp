#include "mend/mesh/stitch.h"

#include "mend/geometry/neighbors.h"

#include <Eigen/Geometry>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <unordered_set>

namespace mend {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Neighbours per node of the graph the harmonic map is solved on.
constexpr int kMapNeighbors = 8;
// A flipped pair (or a relaxed vertex's triangles) must keep their normals within about 70
// degrees of the normals before: no fold.
constexpr double kFoldCosine = 0.35;
// A triangle whose smallest angle is under this is a sliver that a collapse may remove: Ruppert's
// refinement guarantees about 20.7 degrees, the bound a good triangulation of the points meets.
constexpr double kSliverAngle = 20.0 * 3.14159265358979323846 / 180.0;
// Steps of the walk from a sliver to the triangle that holds a Steiner point, and flips after
// its insertion at most.
constexpr int kRefineWalk = 32;
constexpr int kRefineFlips = 64;
// Stitches after the first without the points of crossing triangles, at most. On the mesh
// benchmark the patches that get free of crossings do so within 12 (their crossing counts go
// up and down on the way: 63 31 6 4 16 3 0).
constexpr int kRepairAttempts = 16;
// Flips that take a patch's crossing triangles off the mesh (untangle): at most this many kept
// and kUntangleTrials tried.
constexpr int kUntangleFlips = 8;
constexpr int kUntangleTrials = 48;

uint64_t directed(int a, int b) { return (uint64_t(uint32_t(a)) << 32) | uint32_t(b); }
uint64_t undirected(int a, int b) { return a < b ? directed(a, b) : directed(b, a); }

/// A triangulation with directed-edge lookup (each directed edge in at most one triangle).
class Triangulation {
  public:
    std::vector<std::array<int, 3>> tris;
    std::vector<uint8_t> alive;
    std::unordered_map<uint64_t, int> edge;  // directed edge -> triangle

    int add(int a, int b, int c) {
        const int t = int(tris.size());
        tris.push_back({a, b, c});
        alive.push_back(1);
        edge[directed(a, b)] = t, edge[directed(b, c)] = t, edge[directed(c, a)] = t;
        return t;
    }
    void remove(int t) {
        alive[t] = 0;
        const auto& v = tris[t];
        for (int i = 0; i < 3; ++i) {
            const auto it = edge.find(directed(v[i], v[(i + 1) % 3]));
            if (it != edge.end() && it->second == t) edge.erase(it);
        }
    }
    void revive(int t) {  // undoes remove(t)
        alive[t] = 1;
        const auto& v = tris[t];
        for (int i = 0; i < 3; ++i) edge[directed(v[i], v[(i + 1) % 3])] = t;
    }
    int across(int a, int b) const {  // the triangle running along (b, a), or -1
        const auto it = edge.find(directed(b, a));
        return it == edge.end() ? -1 : it->second;
    }
    bool hasEdge(int a, int b) const { return edge.count(directed(a, b)) || edge.count(directed(b, a)); }
    static int third(const std::array<int, 3>& v, int a, int b) {
        for (int x : v)
            if (x != a && x != b) return x;
        return -1;
    }
    /// Replaces (a, b, c) and (b, a, d) by (a, d, c) and (d, b, c).
    void flip(int a, int b) {
        const int t1 = edge.at(directed(a, b)), t2 = edge.at(directed(b, a));
        const int c = third(tris[t1], a, b), d = third(tris[t2], a, b);
        remove(t1), remove(t2);
        add(a, d, c), add(d, b, c);
    }
};

double orient2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

/// > 0 when d is inside the circumcircle of the counter-clockwise triangle (a, b, c).
double inCircle(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                const Eigen::Vector2d& d) {
    const double adx = a.x() - d.x(), ady = a.y() - d.y(), bdx = b.x() - d.x(), bdy = b.y() - d.y(),
                 cdx = c.x() - d.x(), cdy = c.y() - d.y();
    const double ad = adx * adx + ady * ady, bd = bdx * bdx + bdy * bdy, cd = cdx * cdx + cdy * cdy;
    return adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) + ad * (bdx * cdy - bdy * cdx);
}

double angleAt(const Eigen::Vector3d& at, const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
    const Eigen::Vector3d u = p - at, v = q - at;
    return std::atan2(u.cross(v).norm(), u.dot(v));
}

Eigen::Vector3d unitNormal(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double length = n.norm();
    return length > 0 ? Eigen::Vector3d(n / length) : Eigen::Vector3d::Zero();
}

double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const Eigen::Vector3d ab = b - a;
    const double length2 = ab.squaredNorm();
    const double t = length2 > 0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
    return (a + t * ab - p).norm();
}

/// Whether p lies over (or under) one of the triangles: its projection onto the triangle's
/// plane falls inside it and it is nearer the plane than the triangle's longest edge. The
/// resampling keeps points a spacing away from every vertex, which a point in the middle of a
/// large triangle beside the rim still is; stitched in, it would make the patch cut through
/// that triangle.
bool overTriangle(const Eigen::Vector3d& p, const std::vector<std::array<Eigen::Vector3d, 3>>& triangles) {
    for (const auto& [a, b, c] : triangles) {
        const Eigen::Vector3d n = (b - a).cross(c - a);
        const double area2 = n.squaredNorm();
        if (area2 == 0) continue;
        const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
        const double height = (p - a).dot(n) / std::sqrt(area2);
        if (std::abs(height) >= longest) continue;
        const double u = (b - p).cross(c - p).dot(n) / area2, v = (c - p).cross(a - p).dot(n) / area2;
        if (u >= 0 && v >= 0 && u + v <= 1) return true;
    }
    return false;
}

/// The patch being built: nodes 0..L-1 are the loop's vertices, the rest new vertices.
struct Patch {
    int loopSize = 0;
    std::vector<Eigen::Vector3d> position;
    std::vector<Eigen::Vector3d> normal;  // new vertices only (loop entries unused)
    std::vector<PointIndex> source;       // per node >= loopSize: row among the new points, or -1
    std::vector<int> beside;  // per node >= loopSize: the loop node a vertex made by the stitch was made at, else -1

    /// A vertex made by the stitch (not one of the new points) at loop node `at`.
    int addMade(const Eigen::Vector3d& p, const Eigen::Vector3d& n, int at) {
        beside.resize(source.size(), -1);
        position.push_back(p), normal.push_back(n), source.push_back(-1), beside.push_back(at);
        return int(position.size()) - 1;
    }
    std::unordered_set<uint64_t> forbidden;  // chords of the mesh between loop vertices
    Triangulation mesh;

    bool isLoopEdge(int a, int b) const {
        if (a >= loopSize || b >= loopSize) return false;
        const int d = std::abs(a - b);
        return d == 1 || d == loopSize - 1;
    }
    Eigen::Vector3d triangleNormal(int t) const {
        const auto& v = mesh.tris[t];
        return unitNormal(position[v[0]], position[v[1]], position[v[2]]);
    }
    /// The smallest angle (radians) of the triangle of nodes f (alive or not).
    double smallestAngleOf(const std::array<int, 3>& f) const {
        return smallestAngle(position[std::size_t(f[0])], position[std::size_t(f[1])], position[std::size_t(f[2])]);
    }
    /// Whether flipping interior edge (a, b) is allowed and does not fold.
    bool canFlip(int a, int b) const {
        if (isLoopEdge(a, b)) return false;
        const int t1 = mesh.across(b, a), t2 = mesh.across(a, b);
        if (t1 < 0 || t2 < 0) return false;
        const int c = Triangulation::third(mesh.tris[t1], a, b), d = Triangulation::third(mesh.tris[t2], a, b);
        if (c == d || mesh.hasEdge(c, d) || forbidden.count(undirected(c, d))) return false;
        const Eigen::Vector3d m1 = triangleNormal(t1), m2 = triangleNormal(t2);
        const Eigen::Vector3d before = (m1 + m2).normalized();
        const Eigen::Vector3d n1 = unitNormal(position[a], position[d], position[c]);
        const Eigen::Vector3d n2 = unitNormal(position[d], position[b], position[c]);
        // No fold: the new pair bends no more than kFoldCosine allows, or than the old pair did
        // (across a crease), and neither new triangle turns away from the pair's normal.
        return n1.dot(before) > 0 && n2.dot(before) > 0 && n1.dot(n2) > std::min(kFoldCosine, m1.dot(m2));
    }
    /// Whether (a, b) is not Delaunay on the surface: its opposite angles sum over 180 degrees.
    bool wantsFlip(int a, int b) const {
        const int t1 = mesh.across(b, a), t2 = mesh.across(a, b);
        if (t1 < 0 || t2 < 0) return false;
        const int c = Triangulation::third(mesh.tris[t1], a, b), d = Triangulation::third(mesh.tris[t2], a, b);
        return angleAt(position[c], position[a], position[b]) + angleAt(position[d], position[a], position[b]) >
               kPi + 1e-9;
    }
};

/// The kNN graph of the nodes, symmetric, weights 1 / distance.
std::vector<std::vector<std::pair<int, double>>> neighbourGraph(const std::vector<Eigen::Vector3d>& nodes) {
    const int n = int(nodes.size());
    RowMatrixX3f points(n, 3);
    for (int i = 0; i < n; ++i) points.row(i) = nodes[std::size_t(i)].cast<float>().transpose();
    const KdTree tree(points);
    const Neighborhoods near = tree.knn(points, std::min(kMapNeighbors, n - 1), true);
    std::vector<std::vector<std::pair<int, double>>> graph(static_cast<std::size_t>(n));
    std::unordered_set<uint64_t> linked;
    for (int i = 0; i < n; ++i)
        for (int64_t j = near.begin(std::size_t(i)); j < near.end(std::size_t(i)); ++j) {
            const int o = near.indices[std::size_t(j)];
            if (o == i || !linked.insert(undirected(i, o)).second) continue;
            const double w = 1.0 / std::max((nodes[std::size_t(i)] - nodes[std::size_t(o)]).norm(), 1e-30);
            graph[std::size_t(i)].push_back({o, w});
            graph[std::size_t(o)].push_back({i, w});
        }
    return graph;
}

/// The nodes reached from the loop through the graph.
std::vector<uint8_t> reachedFromLoop(const std::vector<std::vector<std::pair<int, double>>>& graph, int loopSize) {
    std::vector<uint8_t> reached(graph.size(), 0);
    std::vector<int> stack;
    for (int i = 0; i < loopSize; ++i) reached[std::size_t(i)] = 1, stack.push_back(i);
    while (!stack.empty()) {
        const int v = stack.back();
        stack.pop_back();
        for (const auto& [o, w] : graph[std::size_t(v)])
            if (!reached[std::size_t(o)]) reached[std::size_t(o)] = 1, stack.push_back(o);
    }
    return reached;
}

/// Harmonic (Tutte) map of the nodes: the loop on the unit circle, clockwise by arc length
/// (so that the counter-clockwise triangles of the plane run along the loop backwards, as the
/// patch must); false when the solve fails.
bool harmonicMap(const std::vector<Eigen::Vector3d>& nodes, int loopSize,
                 const std::vector<std::vector<std::pair<int, double>>>& graph, std::vector<Eigen::Vector2d>& uv) {
    const int n = int(nodes.size());
    uv.assign(std::size_t(n), Eigen::Vector2d::Zero());
    double perimeter = 0;
    for (int i = 0; i < loopSize; ++i)
        perimeter += (nodes[std::size_t((i + 1) % loopSize)] - nodes[std::size_t(i)]).norm();
    double along = 0;
    for (int i = 0; i < loopSize; ++i) {
        const double angle = -2 * kPi * (perimeter > 0 ? along / perimeter : double(i) / loopSize);
        uv[std::size_t(i)] = Eigen::Vector2d(std::cos(angle), std::sin(angle));
        along += (nodes[std::size_t((i + 1) % loopSize)] - nodes[std::size_t(i)]).norm();
    }
    const int inner = n - loopSize;
    if (inner == 0) return true;
    std::vector<Eigen::Triplet<double>> entries;
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(inner, 2);
    for (int i = loopSize; i < n; ++i) {
        double sum = 0;
        for (const auto& [o, w] : graph[std::size_t(i)]) {
            sum += w;
            if (o >= loopSize) entries.emplace_back(i - loopSize, o - loopSize, -w);
            else rhs.row(i - loopSize) += w * uv[std::size_t(o)].transpose();
        }
        entries.emplace_back(i - loopSize, i - loopSize, sum);
    }
    Eigen::SparseMatrix<double> laplacian(inner, inner);
    laplacian.setFromTriplets(entries.begin(), entries.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(laplacian);
    if (solver.info() != Eigen::Success) return false;
    const Eigen::MatrixXd x = solver.solve(rhs);
    if (solver.info() != Eigen::Success || !x.allFinite()) return false;
    for (int i = 0; i < inner; ++i) uv[std::size_t(loopSize + i)] = x.row(i).transpose();
    return true;
}

/// Delaunay triangulation of the disk: the loop's fan, then every inner node inserted (a
/// node on an edge of the current triangulation is left out: no triangle uses it).
void triangulateDisk(const std::vector<Eigen::Vector2d>& uv, int loopSize, Triangulation& tri) {
    for (int i = 1; i + 1 < loopSize; ++i) tri.add(0, i + 1, i);
    std::vector<std::pair<int, int>> pending;
    // How far inside triangle t the point p lies: its smallest barycentric coordinate (<= 0
    // outside or on an edge; -1 for a triangle of no area).
    auto inside = [&](int t, int p) {
        const auto& v = tri.tris[std::size_t(t)];
        const double area = orient2d(uv[v[0]], uv[v[1]], uv[v[2]]);
        if (area <= 0) return -1.0;
        return std::min({orient2d(uv[v[0]], uv[v[1]], uv[p]), orient2d(uv[v[1]], uv[v[2]], uv[p]),
                         orient2d(uv[v[2]], uv[v[0]], uv[p])}) /
               area;
    };
    for (int p = loopSize; p < int(uv.size()); ++p) {
        // The triangle holding p: a walk from the last one made, across an edge that p lies
        // beyond, then (if the walk ends on an edge or leaves the disk) every living triangle.
        int best = -1;
        double bestScore = 0;
        for (int t = int(tri.tris.size()) - 1, steps = 0; t >= 0 && steps <= int(tri.tris.size()); ++steps) {
            const auto& v = tri.tris[std::size_t(t)];
            int next = -1;
            for (int e = 0; e < 3 && next < 0; ++e)
                if (orient2d(uv[v[std::size_t(e)]], uv[v[std::size_t((e + 1) % 3)]], uv[p]) < 0)
                    next = tri.across(v[std::size_t(e)], v[std::size_t((e + 1) % 3)]);
            if (next < 0) {
                const double score = inside(t, p);
                if (score >= 1e-9) best = t, bestScore = score;
                break;
            }
            t = next;
        }
        if (best < 0)
            for (int t = 0; t < int(tri.tris.size()); ++t) {
                if (!tri.alive[std::size_t(t)]) continue;
                const double score = inside(t, p);
                if (score > bestScore) bestScore = score, best = t;
            }
        if (best < 0 || bestScore < 1e-9) continue;
        const auto v = tri.tris[std::size_t(best)];
        tri.remove(best);
        tri.add(v[0], v[1], p), tri.add(v[1], v[2], p), tri.add(v[2], v[0], p);
        pending = {{v[0], v[1]}, {v[1], v[2]}, {v[2], v[0]}};
        while (!pending.empty()) {
            const auto [a, b] = pending.back();
            pending.pop_back();
            const int t1 = tri.across(b, a), t2 = tri.across(a, b);
            if (t1 < 0 || t2 < 0) continue;  // a loop edge
            const int c = Triangulation::third(tri.tris[std::size_t(t1)], a, b);
            const int d = Triangulation::third(tri.tris[std::size_t(t2)], a, b);
            if (c == d || tri.hasEdge(c, d)) continue;
            // t1 = (a, b, c) counter-clockwise; flip when d lies in its circumcircle and the
            // quad is convex.
            if (inCircle(uv[a], uv[b], uv[c], uv[d]) <= 0) continue;
            if (orient2d(uv[a], uv[d], uv[c]) <= 0 || orient2d(uv[d], uv[b], uv[c]) <= 0) continue;
            tri.flip(a, b);
            const int q = c == p ? d : c;
            pending.push_back({a, q}), pending.push_back({q, b});
        }
    }
}

/// Interior edges of the triangulation (each once).
std::vector<std::pair<int, int>> interiorEdges(const Triangulation& tri) {
    std::vector<std::pair<int, int>> edges;
    for (std::size_t t = 0; t < tri.tris.size(); ++t) {
        if (!tri.alive[t]) continue;
        const auto& v = tri.tris[t];
        for (int i = 0; i < 3; ++i) {
            const int a = v[i], b = v[(i + 1) % 3];
            if (a < b && tri.across(a, b) >= 0) edges.push_back({a, b});
        }
    }
    return edges;
}

/// Removes the patch's chords that repeat an edge of the mesh: flipped when the flip is free,
/// else split at the centre of their quad.
void removeForbiddenChords(Patch& patch) {
    for (bool changed = true; changed;) {
        changed = false;
        for (const auto& [a, b] : interiorEdges(patch.mesh)) {
            if (!patch.forbidden.count(undirected(a, b))) continue;
            const int t1 = patch.mesh.across(b, a), t2 = patch.mesh.across(a, b);
            const int c = Triangulation::third(patch.mesh.tris[std::size_t(t1)], a, b);
            const int d = Triangulation::third(patch.mesh.tris[std::size_t(t2)], a, b);
            if (!patch.mesh.hasEdge(c, d) && !patch.forbidden.count(undirected(c, d))) {
                patch.mesh.flip(a, b);
            } else {
                const int m =
                    patch.addMade((patch.position[a] + patch.position[b] + patch.position[c] + patch.position[d]) / 4.0,
                                  (patch.triangleNormal(t1) + patch.triangleNormal(t2)).normalized(), a);
                patch.mesh.remove(t1), patch.mesh.remove(t2);
                patch.mesh.add(a, m, c), patch.mesh.add(m, b, c), patch.mesh.add(b, m, d), patch.mesh.add(m, a, d);
            }
            changed = true;
            break;
        }
    }
}

int flipPass(Patch& patch) {
    int flips = 0;
    for (const auto& [a, b] : interiorEdges(patch.mesh)) {
        if (!patch.mesh.hasEdge(a, b) || patch.mesh.across(a, b) < 0 || patch.mesh.across(b, a) < 0) continue;
        if (patch.wantsFlip(a, b) && patch.canFlip(a, b)) patch.mesh.flip(a, b), ++flips;
    }
    return flips;
}

/// Flip passes until none flips (at most 50): the patch Delaunay on the surface where no flip
/// folds.
void flipToDelaunay(Patch& patch) {
    for (int pass = 0; pass < 50 && flipPass(patch) > 0; ++pass) {}
}

/// Per node of the patch, its living triangles.
std::vector<std::vector<int>> trianglesAround(const Patch& patch) {
    std::vector<std::vector<int>> around(patch.position.size());
    for (int t = 0; t < int(patch.mesh.tris.size()); ++t)
        if (patch.mesh.alive[std::size_t(t)])
            for (int v : patch.mesh.tris[std::size_t(t)]) around[std::size_t(v)].push_back(t);
    return around;
}

/// Each new vertex to the best of a few places in its tangent plane, when that widens the
/// smallest angle of its triangles and folds none: towards the mean of its neighbours (a half
/// and a whole step), and a third of the way towards each neighbour (which reaches the apex of
/// a sliver on a short rim edge, where the mean does not).
void relaxPass(Patch& patch) {
    const int n = int(patch.position.size());
    const std::vector<std::vector<int>> around = trianglesAround(patch);
    std::vector<Eigen::Vector3d> before, after, targets;
    for (int v = patch.loopSize; v < n; ++v) {
        const std::vector<int>& faces = around[std::size_t(v)];
        if (faces.empty()) continue;
        const Eigen::Vector3d old = patch.position[std::size_t(v)];
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        int count = 0;
        targets.clear();
        for (int t : faces)
            for (int o : patch.mesh.tris[std::size_t(t)])
                if (o != v) {
                    mean += patch.position[std::size_t(o)], ++count;
                    targets.push_back(old + (patch.position[std::size_t(o)] - old) / 3.0);
                }
        mean /= count;  // each neighbour counted twice in a closed fan: the same mean
        targets.push_back(mean);
        targets.push_back((old + mean) / 2.0);
        const Eigen::Vector3d& normal = patch.normal[std::size_t(v)];
        // The fan's smallest angle, as minus its cosine (larger is wider).
        auto worst = [&](std::vector<Eigen::Vector3d>& normals) {
            double smallest = 1.0;  // above any triangle's (-0.5 at most)
            normals.clear();
            for (int t : faces) {
                const auto& f = patch.mesh.tris[std::size_t(t)];
                const Eigen::Vector3d &a = patch.position[std::size_t(f[0])], &b = patch.position[std::size_t(f[1])],
                                      &c = patch.position[std::size_t(f[2])];
                smallest = std::min(smallest, -smallestAngleCosine(a, b, c));
                normals.push_back(unitNormal(a, b, c));
            }
            return smallest;
        };
        double best = worst(before);
        Eigen::Vector3d chosen = old;
        for (const Eigen::Vector3d& target : targets) {
            Eigen::Vector3d step = target - old;
            step -= step.dot(normal) * normal;
            patch.position[std::size_t(v)] = old + step;
            const double now = worst(after);
            bool folds = false;
            for (std::size_t i = 0; i < before.size(); ++i) folds = folds || after[i].dot(before[i]) <= kFoldCosine;
            if (!folds && now > best) best = now, chosen = old + step;
        }
        patch.position[std::size_t(v)] = chosen;
    }
}

/// Collapses of a new vertex into a neighbour where a triangle is a sliver (smallest angle under
/// kSliverAngle): v -> u removes the two triangles on (u, v) and gives v's other triangles u
/// instead, when u and v share exactly those two neighbours (the patch stays a manifold disk),
/// no new chord repeats an edge of the mesh, nothing folds and the smallest angle of v's fan
/// grows: the slivers the flips (refused where they would fold) and the relaxation's few places
/// leave, on relief and creases. Returns the collapses made.
int collapsePass(Patch& patch) {
    const int n = int(patch.position.size());
    const std::vector<std::vector<int>> around = trianglesAround(patch);
    auto neighbours = [&](int v) {
        std::vector<int> out;
        for (int t : around[std::size_t(v)])
            for (int o : patch.mesh.tris[std::size_t(t)])
                if (o != v) out.push_back(o);
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
        return out;
    };
    std::vector<uint8_t> touched(std::size_t(n), 0);
    // The gain of collapsing v into u (the smallest angle of v's fan after minus before), or
    // -infinity when the collapse is not allowed.
    auto gain = [&](int v, int u) {
        constexpr double kNo = -std::numeric_limits<double>::infinity();
        const int tA = patch.mesh.across(v, u), tB = patch.mesh.across(u, v);
        if (tA < 0 || tB < 0) return kNo;
        const int c = Triangulation::third(patch.mesh.tris[std::size_t(tA)], u, v);
        const int d = Triangulation::third(patch.mesh.tris[std::size_t(tB)], u, v);
        const std::vector<int> nv = neighbours(v), nu = neighbours(u);
        std::vector<int> common;
        std::set_intersection(nv.begin(), nv.end(), nu.begin(), nu.end(), std::back_inserter(common));
        if (common.size() != 2 || !((common[0] == c && common[1] == d) || (common[0] == d && common[1] == c)))
            return kNo;
        if (u < patch.loopSize)
            for (int w : nv)
                if (w != u && w < patch.loopSize &&
                    (patch.forbidden.count(undirected(u, w)) || patch.isLoopEdge(u, w)) && !patch.mesh.hasEdge(u, w))
                    return kNo;
        double before = kPi, after = kPi;
        for (int t : around[std::size_t(v)]) {
            std::array<int, 3> f = patch.mesh.tris[std::size_t(t)];
            before = std::min(before, patch.smallestAngleOf(f));
            if (t == tA || t == tB) continue;
            const Eigen::Vector3d old = patch.triangleNormal(t);
            for (int& x : f)
                if (x == v) x = u;
            const Eigen::Vector3d now = unitNormal(patch.position[std::size_t(f[0])], patch.position[std::size_t(f[1])],
                                                   patch.position[std::size_t(f[2])]);
            if (!(now.dot(old) > kFoldCosine)) return kNo;
            after = std::min(after, patch.smallestAngleOf(f));
        }
        return after - before;
    };
    int collapses = 0;
    for (int t = 0; t < int(patch.mesh.tris.size()); ++t) {
        if (!patch.mesh.alive[std::size_t(t)]) continue;
        const std::array<int, 3> f = patch.mesh.tris[std::size_t(t)];
        if (patch.smallestAngleOf(f) >= kSliverAngle) continue;
        if (touched[std::size_t(f[0])] || touched[std::size_t(f[1])] || touched[std::size_t(f[2])]) continue;
        double bestGain = 0.0;
        int bestV = -1, bestU = -1;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                const int v = f[std::size_t(i)], u = f[std::size_t(j)];
                if (i == j || v < patch.loopSize) continue;
                const double g = gain(v, u);
                if (g > bestGain) bestGain = g, bestV = v, bestU = u;
            }
        if (bestV < 0) continue;
        const int v = bestV, u = bestU;
        const int tA = patch.mesh.across(v, u), tB = patch.mesh.across(u, v);
        std::vector<std::array<int, 3>> moved;
        for (int s : around[std::size_t(v)]) {
            if (!patch.mesh.alive[std::size_t(s)]) continue;
            if (s != tA && s != tB) {
                std::array<int, 3> g = patch.mesh.tris[std::size_t(s)];
                for (int& x : g)
                    if (x == v) x = u;
                moved.push_back(g);
            }
            patch.mesh.remove(s);
        }
        for (const auto& g : moved) patch.mesh.add(g[0], g[1], g[2]);
        for (int w : neighbours(v)) touched[std::size_t(w)] = 1;
        touched[std::size_t(v)] = touched[std::size_t(u)] = 1;
        ++collapses;
    }
    return collapses;
}

/// The triangle of the patch that holds `point` (its projection inside the triangle), walked to
/// from triangle `from` across the edges the point lies beyond: at most kRefineWalk steps, and
/// never across the loop (-1: the point lies outside the patch).
int locate(const Patch& patch, int from, const Eigen::Vector3d& point) {
    int at = from;
    for (int step = 0; step < kRefineWalk; ++step) {
        const auto& v = patch.mesh.tris[std::size_t(at)];
        const Eigen::Vector3d &a = patch.position[std::size_t(v[0])], &b = patch.position[std::size_t(v[1])],
                              &c = patch.position[std::size_t(v[2])];
        const Eigen::Vector3d n = (b - a).cross(c - a);
        const double area2 = n.squaredNorm();
        if (!(area2 > 0)) return -1;
        // Barycentric coordinates of the projection: the sub-areas opposite each corner.
        const std::array<double, 3> w = {(c - b).cross(point - b).dot(n) / area2,
                                         (a - c).cross(point - c).dot(n) / area2,
                                         (b - a).cross(point - a).dot(n) / area2};
        const int i = int(std::min_element(w.begin(), w.end()) - w.begin());
        if (w[std::size_t(i)] >= 0) return at;
        const int p = v[std::size_t((i + 1) % 3)], q = v[std::size_t((i + 2) % 3)];
        if (patch.isLoopEdge(p, q)) return -1;
        at = patch.mesh.across(p, q);
        if (at < 0) return -1;
    }
    return -1;
}

/// Inserts `point` into triangle `at` (split in three), then flips the edges around it to the
/// Delaunay criterion (where they do not fold): the change is kept when the smallest angle of
/// the triangles it made exceeds that of the triangles it removed, which must include
/// `sliver`; else it is undone. Returns the smallest angle of the new triangles (radians), or
/// -1 when undone; `keep` false always undoes (a trial).
double insertPoint(Patch& patch, int at, const Eigen::Vector3d& point, int sliver, bool keep) {
    const std::size_t firstNew = patch.mesh.tris.size();
    std::vector<int> removed;
    auto kill = [&](int t) {
        if (std::size_t(t) < firstNew) removed.push_back(t);
        patch.mesh.remove(t);
    };
    const std::array<int, 3> g = patch.mesh.tris[std::size_t(at)];
    const int m = patch.addMade(point, patch.triangleNormal(at), -1);  // `beside` set once kept
    kill(at);
    patch.mesh.add(g[0], g[1], m), patch.mesh.add(g[1], g[2], m), patch.mesh.add(g[2], g[0], m);
    std::vector<std::pair<int, int>> pending = {{g[0], g[1]}, {g[1], g[2]}, {g[2], g[0]}};
    for (int flips = 0; !pending.empty() && flips < kRefineFlips;) {
        const auto [a, b] = pending.back();
        pending.pop_back();
        if (patch.isLoopEdge(a, b) || patch.mesh.across(a, b) < 0 || patch.mesh.across(b, a) < 0) continue;
        if (!patch.wantsFlip(a, b) || !patch.canFlip(a, b)) continue;
        const int t1 = patch.mesh.across(b, a), t2 = patch.mesh.across(a, b);
        const int d = Triangulation::third(patch.mesh.tris[std::size_t(t1)], a, b) == m
                          ? Triangulation::third(patch.mesh.tris[std::size_t(t2)], a, b)
                          : Triangulation::third(patch.mesh.tris[std::size_t(t1)], a, b);
        if (std::size_t(t1) < firstNew) removed.push_back(t1);
        if (std::size_t(t2) < firstNew) removed.push_back(t2);
        patch.mesh.flip(a, b);
        ++flips;
        pending.push_back({a, d}), pending.push_back({d, b});
    }
    double before = kPi, after = kPi;
    bool sliverGone = false;
    for (int t : removed) {
        before = std::min(before, patch.smallestAngleOf(patch.mesh.tris[std::size_t(t)]));
        sliverGone = sliverGone || t == sliver;
    }
    for (std::size_t t = firstNew; t < patch.mesh.tris.size(); ++t)
        if (patch.mesh.alive[t]) after = std::min(after, patch.smallestAngleOf(patch.mesh.tris[t]));
    if (keep && sliverGone && after > before) {
        double nearest = std::numeric_limits<double>::infinity();
        for (int i = 0; i < patch.loopSize; ++i) {
            const double d = (patch.position[std::size_t(i)] - point).squaredNorm();
            if (d < nearest) nearest = d, patch.beside.back() = i;
        }
        return after;
    }
    for (std::size_t t = firstNew; t < patch.mesh.tris.size(); ++t)
        if (patch.mesh.alive[t]) patch.mesh.remove(int(t));
    patch.mesh.tris.resize(firstNew), patch.mesh.alive.resize(firstNew);
    for (auto it = removed.rbegin(); it != removed.rend(); ++it) patch.mesh.revive(*it);
    patch.position.pop_back(), patch.normal.pop_back(), patch.source.pop_back(), patch.beside.pop_back();
    return sliverGone && after > before ? after : -1.0;
}

/// Steiner points for the slivers (smallest angle under kSliverAngle) that flips, relaxation
/// and collapses leave: a fan from a far loop vertex to short loop edges, a corner of the loop
/// between a short and a long edge. The loop's edges are the mesh's and are never split (as
/// Ruppert's refinement would), so each sliver tries a few places: its circumcentre (Chew's and
/// Ruppert's point, far from a short edge: the points grade out from it), and on each corner's
/// bisector at the geometric mean of the corner's two edges (which splits a corner between a
/// short and a long loop edge into two good triangles). Each place goes into the triangle that
/// holds it (insertPoint); the one whose new triangles have the largest smallest angle is kept,
/// if any beats the triangles it replaces. Returns the points inserted.
int refinePass(Patch& patch) {
    const int triangles = int(patch.mesh.tris.size());
    std::vector<uint8_t> touched(patch.position.size(), 0);
    int inserted = 0;
    for (int t = 0; t < triangles; ++t) {
        if (!patch.mesh.alive[std::size_t(t)]) continue;
        const std::array<int, 3> f = patch.mesh.tris[std::size_t(t)];
        if (patch.smallestAngleOf(f) >= kSliverAngle) continue;
        if (touched[std::size_t(f[0])] || touched[std::size_t(f[1])] || touched[std::size_t(f[2])]) continue;
        const Eigen::Vector3d &a = patch.position[std::size_t(f[0])], &b = patch.position[std::size_t(f[1])],
                              &c = patch.position[std::size_t(f[2])];
        const Eigen::Vector3d ab = b - a, ac = c - a, n = ab.cross(ac);
        if (!(n.squaredNorm() > 0)) continue;
        std::vector<Eigen::Vector3d> places = {a + (n.cross(ab) * ac.squaredNorm() + ac.cross(n) * ab.squaredNorm()) /
                                                       (2.0 * n.squaredNorm())};
        for (int i = 0; i < 3; ++i) {
            const Eigen::Vector3d& o = patch.position[std::size_t(f[std::size_t(i)])];
            const Eigen::Vector3d u = patch.position[std::size_t(f[std::size_t((i + 1) % 3)])] - o;
            const Eigen::Vector3d v = patch.position[std::size_t(f[std::size_t((i + 2) % 3)])] - o;
            const Eigen::Vector3d bisector = u.normalized() + v.normalized();
            if (bisector.norm() > 1e-9) places.push_back(o + std::sqrt(u.norm() * v.norm()) * bisector.normalized());
        }
        double best = -1.0;
        int bestAt = -1;
        Eigen::Vector3d bestPoint;
        for (const Eigen::Vector3d& place : places) {
            const int at = locate(patch, t, place);
            if (at < 0) continue;
            const std::array<int, 3> g = patch.mesh.tris[std::size_t(at)];
            if (touched[std::size_t(g[0])] || touched[std::size_t(g[1])] || touched[std::size_t(g[2])]) continue;
            const Eigen::Vector3d normal = patch.triangleNormal(at);
            const Eigen::Vector3d point = place - (place - patch.position[std::size_t(g[0])]).dot(normal) * normal;
            const double gain = insertPoint(patch, at, point, t, false);
            if (gain > best) best = gain, bestAt = at, bestPoint = point;
        }
        if (bestAt < 0 || insertPoint(patch, bestAt, bestPoint, t, true) < 0) continue;
        touched.resize(patch.position.size(), 0);
        // Nothing near the change is tried again this pass.
        for (const auto& around : {f, patch.mesh.tris[std::size_t(bestAt)]})
            for (int v : around) touched[std::size_t(v)] = 1;
        touched.back() = 1;
        ++inserted;
    }
    return inserted;
}

/// The smallest angle of the patch's triangles (radians).
double smallestAngle(const Patch& patch) {
    double smallest = kPi;
    for (std::size_t t = 0; t < patch.mesh.tris.size(); ++t)
        if (patch.mesh.alive[t]) smallest = std::min(smallest, patch.smallestAngleOf(patch.mesh.tris[t]));
    return smallest;
}

/// Drops the new vertices no triangle uses (collapsed ones) and renumbers; returns how many.
std::size_t dropUnused(Patch& patch) {
    const std::size_t n = patch.position.size(), loopSize = std::size_t(patch.loopSize);
    std::vector<uint8_t> used(n, 0);
    for (std::size_t t = 0; t < patch.mesh.tris.size(); ++t)
        if (patch.mesh.alive[t])
            for (int v : patch.mesh.tris[t]) used[std::size_t(v)] = 1;
    std::vector<int> renumber(n, -1);
    std::size_t to = 0;
    patch.beside.resize(patch.source.size(), -1);
    for (std::size_t i = 0; i < n; ++i) {
        if (i >= loopSize && !used[i]) continue;
        renumber[i] = int(to);
        patch.position[to] = patch.position[i], patch.normal[to] = patch.normal[i];
        if (i >= loopSize) {
            patch.source[to - loopSize] = patch.source[i - loopSize];
            patch.beside[to - loopSize] = patch.beside[i - loopSize];
        }
        ++to;
    }
    const std::size_t gone = n - to;
    if (gone == 0) return 0;
    patch.position.resize(to), patch.normal.resize(to), patch.source.resize(to - loopSize),
        patch.beside.resize(to - loopSize);
    Triangulation renumbered;
    for (std::size_t t = 0; t < patch.mesh.tris.size(); ++t)
        if (patch.mesh.alive[t]) {
            const auto& v = patch.mesh.tris[t];
            renumbered.add(renumber[std::size_t(v[0])], renumber[std::size_t(v[1])], renumber[std::size_t(v[2])]);
        }
    patch.mesh = std::move(renumbered);
    return gone;
}

/// The patch's triangles that cross a mesh triangle near the hole or another triangle of the
/// patch: how many, and their new points (nodes after the loop).
struct Crossings {
    std::size_t triangles = 0;
    std::vector<int> nodes;
    std::vector<int> which;  ///< the crossing triangles (indices into the patch's triangulation)
};
/// The patch's living triangles with `tested` last, and which of `tested` cross a mesh triangle
/// near the hole or another triangle of the patch (empty `tested`: every living triangle).
std::vector<uint8_t> crossingOf(const Patch& patch, const std::vector<std::array<Eigen::Vector3d, 3>>& nearby,
                                std::vector<int>& tested) {
    const std::size_t m = nearby.size();
    RowMatrixX3d positions(Eigen::Index(3 * m + patch.position.size()), 3);
    std::vector<PointIndex> triangles;
    for (std::size_t t = 0; t < m; ++t)
        for (int c = 0; c < 3; ++c) {
            positions.row(Eigen::Index(3 * t + std::size_t(c))) = nearby[t][std::size_t(c)].transpose();
            triangles.push_back(PointIndex(3 * t + std::size_t(c)));
        }
    for (std::size_t i = 0; i < patch.position.size(); ++i)
        positions.row(Eigen::Index(3 * m + i)) = patch.position[i].transpose();
    const bool every = tested.empty();
    for (std::size_t t = 0; t < patch.mesh.tris.size(); ++t)
        if (patch.mesh.alive[t] && (every || std::find(tested.begin(), tested.end(), int(t)) == tested.end())) {
            if (every) tested.push_back(int(t));
            for (int v : patch.mesh.tris[t]) triangles.push_back(PointIndex(3 * m) + v);
        }
    if (!every)
        for (int t : tested)
            for (int v : patch.mesh.tris[std::size_t(t)]) triangles.push_back(PointIndex(3 * m) + v);
    const std::size_t count = triangles.size() / 3;
    return crossingTriangles(positions, triangles, count - tested.size(), count);
}

Crossings crossings(const Patch& patch, const std::vector<std::array<Eigen::Vector3d, 3>>& nearby) {
    std::vector<int> patchTriangles;
    const std::vector<uint8_t> crossing = crossingOf(patch, nearby, patchTriangles);
    Crossings found;
    for (std::size_t k = 0; k < crossing.size(); ++k)
        if (crossing[k]) {
            ++found.triangles;
            found.which.push_back(patchTriangles[k]);
            for (int v : patch.mesh.tris[std::size_t(patchTriangles[k])])
                if (v >= patch.loopSize && patch.source[std::size_t(v - patch.loopSize)] >= 0) found.nodes.push_back(v);
        }
    return found;
}

/// How many of the living triangles `pair` cross the mesh near the hole or the patch.
int crossingCount(const Patch& patch, const std::vector<std::array<Eigen::Vector3d, 3>>& nearby,
                  std::vector<int> pair) {
    const std::vector<uint8_t> crossing = crossingOf(patch, nearby, pair);
    return int(std::count(crossing.begin(), crossing.end(), uint8_t(1)));
}

/// Flips of the crossing triangles' interior edges, each kept when the new pair of triangles
/// crosses less than the old pair did: a chord between two loop vertices beside a reflex corner
/// of the rim runs over the mesh's rim triangles, and the flip to the new vertex across it brings
/// the pair back into the hole. The edge flipped away is forbidden from then on, so that the
/// Delaunay flips do not restore it. Only where the patch has at most kUntangleFlips crossing
/// triangles (a few such chords; a patch crossing in many places is misplaced, which the
/// stitches without its points are for); at most kUntangleFlips flips kept, kUntangleTrials tried.
/// Returns the crossings left.
Crossings untangle(Patch& patch, const std::vector<std::array<Eigen::Vector3d, 3>>& nearby) {
    Crossings found = crossings(patch, nearby);
    if (found.triangles > std::size_t(kUntangleFlips)) return found;
    int trials = 0;
    for (int kept = 0; kept < kUntangleFlips && found.triangles > 0 && trials < kUntangleTrials; ++kept) {
        bool improved = false;
        for (std::size_t k = 0; k < found.which.size() && !improved && trials < kUntangleTrials; ++k) {
            const int t = found.which[k];
            if (!patch.mesh.alive[std::size_t(t)]) continue;
            const std::array<int, 3> v = patch.mesh.tris[std::size_t(t)];
            for (int e = 0; e < 3 && !improved && trials < kUntangleTrials; ++e) {
                const int a = v[std::size_t(e)], b = v[std::size_t((e + 1) % 3)];
                if (!patch.canFlip(a, b)) continue;
                ++trials;
                // The old pair's crossings are known: `found` is of the patch as it stands.
                const int before = int(std::count(found.which.begin(), found.which.end(), patch.mesh.across(b, a)) +
                                       std::count(found.which.begin(), found.which.end(), patch.mesh.across(a, b)));
                Patch trial = patch;
                trial.mesh.flip(a, b);
                const int made = int(trial.mesh.tris.size());  // flip appends the new pair
                if (crossingCount(trial, nearby, {made - 2, made - 1}) >= before) continue;
                trial.forbidden.insert(undirected(a, b));
                patch = std::move(trial), improved = true;
            }
        }
        if (!improved) break;
        found = crossings(patch, nearby);
    }
    return found;
}

/// The patch of the loop and the new points in `patch` (nodes after the loop): those the kNN
/// graph joins to the rim, mapped to the disk, triangulated there, then improved on the surface.
/// Counts the points left out in `dropped`; `error` says why the points could not be used;
/// `crossing` gets the patch's crossings with the mesh triangles `nearby` and itself.
Patch buildPatch(Patch patch, const std::vector<PointIndex>& loop, const std::vector<PointIndex>& meshTriangles,
                 const std::vector<std::array<Eigen::Vector3d, 3>>& nearby, bool collapse, std::size_t& dropped,
                 std::string& error, Crossings& crossing) {
    const int loopSize = patch.loopSize;
    // New points the graph does not join to the rim have no place in the disk.
    if (int(patch.position.size()) > loopSize) {
        const std::vector<uint8_t> reached = reachedFromLoop(neighbourGraph(patch.position), loopSize);
        std::size_t kept = std::size_t(loopSize);
        for (std::size_t i = std::size_t(loopSize); i < patch.position.size(); ++i) {
            if (!reached[i]) {
                ++dropped;
                continue;
            }
            patch.position[kept] = patch.position[i], patch.normal[kept] = patch.normal[i];
            patch.source[kept - std::size_t(loopSize)] = patch.source[i - std::size_t(loopSize)];
            ++kept;
        }
        patch.position.resize(kept), patch.normal.resize(kept), patch.source.resize(kept - std::size_t(loopSize));
    }
    std::vector<Eigen::Vector2d> uv;
    if (!harmonicMap(patch.position, loopSize, neighbourGraph(patch.position), uv)) {
        error = "the harmonic map of the new points failed: the loop was closed flat";
        dropped += patch.position.size() - std::size_t(loopSize);
        patch.position.resize(std::size_t(loopSize)), patch.normal.resize(std::size_t(loopSize)), patch.source.clear();
        uv.resize(std::size_t(loopSize));
    }
    // Nodes the triangulation left out (on an edge of it) are dropped.
    triangulateDisk(uv, loopSize, patch.mesh);
    dropped += dropUnused(patch);
    // Chords of the mesh between two loop vertices (other than the loop's own edges).
    {
        std::unordered_map<PointIndex, int> node;
        for (int i = 0; i < loopSize; ++i) node[loop[std::size_t(i)]] = i;
        for (std::size_t t = 0; t + 2 < meshTriangles.size(); t += 3)
            for (int c = 0; c < 3; ++c) {
                const auto a = node.find(meshTriangles[t + std::size_t(c)]);
                const auto b = node.find(meshTriangles[t + std::size_t((c + 1) % 3)]);
                if (a != node.end() && b != node.end() && !patch.isLoopEdge(a->second, b->second))
                    patch.forbidden.insert(undirected(a->second, b->second));
            }
    }
    removeForbiddenChords(patch);
    for (int round = 0; round < kStitchRounds; ++round) {
        flipToDelaunay(patch);
        relaxPass(patch);
    }
    flipToDelaunay(patch);
    crossing = untangle(patch, nearby);
    if (!collapse) return patch;
    // Rounds of `pass` (collapses or Steiner points) while it changes the patch, each followed
    // by flips and relaxation.
    auto rounds = [](Patch& p, int (*pass)(Patch&)) {
        for (int round = 0; round < kStitchRounds && pass(p) > 0; ++round) {
            flipToDelaunay(p);
            relaxPass(p);
            flipToDelaunay(p);
        }
    };
    // Slivers left: collapses.
    rounds(patch, collapsePass);
    // Slivers still left (a fan from a far loop vertex to short loop edges, which has no new
    // vertex to collapse): Steiner points, kept when the smallest angle grows.
    if (smallestAngle(patch) < kSliverAngle) {
        Patch refined = patch;
        rounds(refined, refinePass);
        if (smallestAngle(refined) > smallestAngle(patch)) patch = std::move(refined);
    }
    dropped += dropUnused(patch);
    crossing = crossings(patch, nearby);
    return patch;
}

}  // namespace

StitchedPatch stitchPatch(const RowMatrixX3f& vertices, const std::vector<PointIndex>& meshTriangles,
                          const std::vector<PointIndex>& loop, const RowMatrixX3f& newPoints,
                          const RowMatrixX3f& newNormals, const RowMatrixX3d& obstacles) {
    StitchedPatch result;
    const int loopSize = int(loop.size());
    if (loopSize < 3) throw InputError("stitch: a loop needs at least 3 vertices");
    Patch patch;
    patch.loopSize = loopSize;
    for (PointIndex v : loop) patch.position.push_back(vertices.row(v).cast<double>().transpose());
    patch.normal.assign(std::size_t(loopSize), Eigen::Vector3d::Zero());
    // The mesh's triangles near the hole: within the loop's bounding ball, grown by its longest
    // edge.
    std::vector<std::array<Eigen::Vector3d, 3>> nearby;
    double reach = 0;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    // Whether a triangle has a corner within `reach` grown by its longest edge.
    auto near = [&](const std::array<Eigen::Vector3d, 3>& corners) {
        double nearest = std::numeric_limits<double>::infinity(), longest = 0;
        for (int c = 0; c < 3; ++c) {
            nearest = std::min(nearest, (corners[std::size_t(c)] - centre).norm());
            longest = std::max(longest, (corners[std::size_t(c)] - corners[std::size_t((c + 1) % 3)]).norm());
        }
        return nearest <= reach + longest;
    };
    {
        for (const Eigen::Vector3d& p : patch.position) centre += p;
        centre /= loopSize;
        for (int i = 0; i < loopSize; ++i)
            reach = std::max(
                reach, (patch.position[std::size_t(i)] - centre).norm() +
                           (patch.position[std::size_t((i + 1) % loopSize)] - patch.position[std::size_t(i)]).norm());
        for (Eigen::Index j = 0; j < newPoints.rows(); ++j)
            reach = std::max(reach, (newPoints.row(j).cast<double>().transpose() - centre).norm());
        for (std::size_t t = 0; t + 2 < meshTriangles.size(); t += 3) {
            std::array<Eigen::Vector3d, 3> corners;
            for (int c = 0; c < 3; ++c)
                corners[std::size_t(c)] = vertices.row(meshTriangles[t + std::size_t(c)]).cast<double>().transpose();
            if (near(corners)) nearby.push_back(corners);
        }
    }
    // New points clear of the rim and not over the mesh.
    for (Eigen::Index j = 0; j < newPoints.rows(); ++j) {
        const Eigen::Vector3d p = newPoints.row(j).cast<double>().transpose();
        bool clear = p.allFinite() && !overTriangle(p, nearby);
        for (int i = 0; i < loopSize && clear; ++i) {
            const Eigen::Vector3d &a = patch.position[std::size_t(i)],
                                  &b = patch.position[std::size_t((i + 1) % loopSize)];
            clear = segmentDistance(p, a, b) >= kRimClearance * (b - a).norm();
        }
        if (!clear) {
            ++result.dropped;
            continue;
        }
        patch.position.push_back(p);
        patch.normal.push_back(newNormals.row(j).cast<double>().transpose().normalized());
        patch.source.push_back(PointIndex(j));
    }
    // The obstacles near the hole join the triangles the repairs avoid.
    if (obstacles.rows() % 3 != 0) throw InputError("stitch: obstacles need 3 corners per triangle");
    for (Eigen::Index t = 0; t + 2 < obstacles.rows(); t += 3) {
        const std::array<Eigen::Vector3d, 3> corners{obstacles.row(t).transpose(), obstacles.row(t + 1).transpose(),
                                                     obstacles.row(t + 2).transpose()};
        if (near(corners)) nearby.push_back(corners);
    }
    // Stitched, then again without the new points of triangles that cross the mesh or the patch
    // (a point just behind the rim's triangles, a fold): at most kRepairAttempts times, keeping
    // the attempt that crosses least. Once so,
    // and once with the slivers' collapses: the collapses are kept when the patch crosses no
    // more and its smallest angle is larger (a collapse can make a crossing, whose repair then
    // shapes another patch).
    struct Stitched {
        Patch patch;
        std::size_t dropped = 0, crossing = 0;  // crossing: triangles
        std::string error;
    };
    const Patch candidates = patch;
    const std::size_t filtered = result.dropped;
    auto stitch = [&](bool collapse) {
        Stitched best;
        std::vector<uint8_t> excluded(std::size_t(newPoints.rows()), 0);
        std::size_t excludedCount = 0;
        for (int attempt = 0;; ++attempt) {
            Patch start = candidates;
            std::size_t kept = std::size_t(loopSize);
            for (std::size_t i = std::size_t(loopSize); i < start.position.size(); ++i) {
                const PointIndex from = start.source[i - std::size_t(loopSize)];
                if (excluded[std::size_t(from)]) continue;
                start.position[kept] = start.position[i], start.normal[kept] = start.normal[i];
                start.source[kept - std::size_t(loopSize)] = from;
                ++kept;
            }
            start.position.resize(kept), start.normal.resize(kept), start.source.resize(kept - std::size_t(loopSize));
            Stitched out;
            std::size_t dropped = 0;
            Crossings crossing;
            out.patch =
                buildPatch(std::move(start), loop, meshTriangles, nearby, collapse, dropped, out.error, crossing);
            out.crossing = crossing.triangles;
            out.dropped = filtered + dropped + excludedCount;
            // The attempt with the fewest crossing triangles is kept (the first of equals: it
            // keeps the most points). The count is not monotone: leaving points out reshapes the
            // patch around them, so the repairs go on to kRepairAttempts.
            const bool better = attempt == 0 || out.crossing < best.crossing;
            // Each crossing triangle's blame goes to its new points in the most crossing
            // triangles: a point behind the rim's triangles crosses with its whole fan, its
            // neighbours with the one or two triangles they share with it.
            std::unordered_map<int, int> fans;  // new node -> crossing triangles it is in
            for (int v : crossing.nodes) ++fans[v];
            for (int t : crossing.which) {
                int most = 0;
                for (int v : out.patch.mesh.tris[std::size_t(t)])
                    if (fans.count(v)) most = std::max(most, fans[v]);
                for (int v : out.patch.mesh.tris[std::size_t(t)]) {
                    if (!fans.count(v) || fans[v] < most) continue;
                    const PointIndex from = out.patch.source[std::size_t(v - loopSize)];
                    if (!excluded[std::size_t(from)]) excluded[std::size_t(from)] = 1, ++excludedCount;
                }
            }
            if (better) best = std::move(out);
            if (best.crossing == 0 || crossing.nodes.empty() || attempt == kRepairAttempts) break;
        }
        return best;
    };
    Stitched chosen = stitch(false);
    const double first = smallestAngle(chosen.patch);
    if (chosen.error.empty() && first < kSliverAngle) {  // else no collapse to make
        Stitched collapsed = stitch(true);
        if (collapsed.crossing <= chosen.crossing && smallestAngle(collapsed.patch) > first)
            chosen = std::move(collapsed);
    }
    patch = std::move(chosen.patch);
    result.error = chosen.error;
    result.dropped = chosen.dropped;
    result.crossing = chosen.crossing;

    // Out: loop nodes are mesh rows, the others rows after the mesh's.
    const PointIndex base = PointIndex(vertices.rows());
    const std::size_t added = patch.position.size() - std::size_t(loopSize);
    result.points.resize(Eigen::Index(added), 3);
    result.normals.resize(Eigen::Index(added), 3);
    for (std::size_t i = 0; i < added; ++i) {
        result.points.row(Eigen::Index(i)) = patch.position[std::size_t(loopSize) + i].cast<float>().transpose();
        result.normals.row(Eigen::Index(i)) = patch.normal[std::size_t(loopSize) + i].cast<float>().transpose();
    }
    result.source = patch.source;
    patch.beside.resize(patch.source.size(), -1);
    for (std::size_t i = 0; i < added; ++i)
        result.beside.push_back(patch.beside[i] >= 0 ? loop[std::size_t(patch.beside[i])] : -1);
    RowMatrixX3d local(Eigen::Index(patch.position.size()), 3);
    for (std::size_t i = 0; i < patch.position.size(); ++i) local.row(Eigen::Index(i)) = patch.position[i].transpose();
    std::vector<PointIndex> localTriangles;
    for (std::size_t t = 0; t < patch.mesh.tris.size(); ++t) {
        if (!patch.mesh.alive[t]) continue;
        for (int v : patch.mesh.tris[t]) {
            localTriangles.push_back(v);
            result.triangles.push_back(v < loopSize ? loop[std::size_t(v)] : base + PointIndex(v - loopSize));
        }
    }
    result.angles = triangleAngles(local, localTriangles, 0, localTriangles.size() / 3);
    return result;
}

}  // namespace mend
