#include "mend/geometry/normals.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <queue>

namespace mend {
namespace {

/// Normal of the best-fit plane through a point and its neighbours (PCA: smallest eigenvector).
Eigen::Vector3f planeNormal(const RowMatrixX3f& points, std::size_t self, const int32_t* neighbors, int64_t count) {
    const Eigen::Vector3d origin = points.row(static_cast<Eigen::Index>(self)).transpose().cast<double>();
    // Moments about the point itself (shifted data keeps float input well conditioned).
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    for (int64_t j = 0; j < count; ++j) {
        const Eigen::Vector3d d = points.row(neighbors[j]).transpose().cast<double>() - origin;
        sum += d;
        outer += d * d.transpose();
    }
    const double total = static_cast<double>(count + 1);
    const Eigen::Matrix3d covariance = outer - sum * sum.transpose() / total;
    if (!(covariance.trace() > 0.0)) return Eigen::Vector3f::UnitZ();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
    solver.computeDirect(covariance);
    return solver.eigenvectors().col(0).normalized().cast<float>();
}

/// Symmetrised neighbour graph in CSR form (an edge i-j if either lists the other).
struct Graph {
    std::vector<int64_t> offsets;
    std::vector<PointIndex> targets;
};

Graph symmetricGraph(const Neighborhoods& neighbors, int maxNeighbors) {
    const std::size_t n = neighbors.size();
    auto edgeEnd = [&](std::size_t i) { return std::min(neighbors.end(i), neighbors.begin(i) + maxNeighbors); };
    std::vector<int64_t> degree(n, 0);
    for (std::size_t i = 0; i < n; ++i)
        for (int64_t e = neighbors.begin(i); e < edgeEnd(i); ++e) {
            ++degree[i];
            ++degree[static_cast<std::size_t>(neighbors.indices[e])];
        }
    Graph graph;
    graph.offsets.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) graph.offsets[i + 1] = graph.offsets[i] + degree[i];
    graph.targets.resize(static_cast<std::size_t>(graph.offsets[n]));
    std::vector<int64_t> cursor(graph.offsets.begin(), graph.offsets.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
        for (int64_t e = neighbors.begin(i); e < edgeEnd(i); ++e) {
            const PointIndex j = neighbors.indices[e];
            graph.targets[cursor[i]++] = j;
            graph.targets[cursor[j]++] = static_cast<PointIndex>(i);
        }
    return graph;
}

/// Heap key: the cost's float bits (non-negative floats order like their bit patterns) above
/// the node index, so one 64-bit comparison orders by cost then index (deterministic ties).
uint64_t heapKey(float cost, int32_t node) {
    uint32_t bits;
    std::memcpy(&bits, &cost, sizeof bits);
    return (uint64_t(bits) << 32) | uint32_t(node);
}

}  // namespace

RowMatrixX3f estimateNormals(const RowMatrixX3f& points, const Neighborhoods& neighbors, Interrupter* interrupter) {
    const std::size_t n = static_cast<std::size_t>(points.rows());
    if (neighbors.size() != n) throw InputError("estimateNormals: one neighbourhood per point expected");
    RowMatrixX3f normals(static_cast<Eigen::Index>(n), 3);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
        if (interrupter && interrupter->wasInterrupted(int(100 * range.begin() / std::max<std::size_t>(n, 1)))) return;
        for (std::size_t i = range.begin(); i != range.end(); ++i)
            normals.row(static_cast<Eigen::Index>(i)) =
                planeNormal(points, i, &neighbors.indices[neighbors.begin(i)], neighbors.count(i)).transpose();
    });
    throwIfInterrupted(interrupter, 100);
    return normals;
}

RowMatrixX3f estimateNormals(const KdTree& tree, const NormalOptions& options, Interrupter* interrupter) {
    StageScope stage(interrupter, "normals");
    const std::size_t n = tree.size();
    if (n == 0) return RowMatrixX3f(0, 3);
    if (n < 3) throw InputError("normals need at least 3 points, got " + std::to_string(n));
    return estimateNormals(tree.points(), tree.knnSelf(std::max(2, options.k - 1)), interrupter);
}

void orientNormals(const RowMatrixX3f& points, const Neighborhoods& neighbors, RowMatrixX3f& normals, int maxNeighbors,
                   Interrupter* interrupter) {
    const std::size_t n = static_cast<std::size_t>(points.rows());
    if (static_cast<std::size_t>(normals.rows()) != n || neighbors.size() != n)
        throw InputError("orientNormals: points, normals and neighbourhoods differ in count");
    if (n < 2) return;
    const Graph graph = symmetricGraph(neighbors, std::max(1, maxNeighbors));
    throwIfInterrupted(interrupter, 20);

    // Seeds in order of decreasing height: the first point reached in each connected component
    // is its highest, whose normal is made to point up (Hoppe et al.: outward when closed).
    std::vector<PointIndex> seeds(n);
    std::iota(seeds.begin(), seeds.end(), 0);
    std::stable_sort(seeds.begin(), seeds.end(),
                     [&](PointIndex a, PointIndex b) { return points(a, 2) > points(b, 2); });

    // Prim's minimum spanning tree with cost 1 - |n_i . n_j|: each node takes the orientation
    // of the tree node that reached it, so flips follow the smoothest path. A node is pushed
    // only when its best cost improves (decrease-key without an indexed heap).
    std::vector<uint8_t> done(n, 0);
    std::vector<float> best(n, std::numeric_limits<float>::infinity());
    std::vector<PointIndex> parent(n, -1);
    std::priority_queue<uint64_t, std::vector<uint64_t>, std::greater<uint64_t>> frontier;
    std::size_t visited = 0;
    for (PointIndex seed : seeds) {
        if (done[seed]) continue;
        if (normals(seed, 2) < 0) normals.row(seed) *= -1.0f;
        best[seed] = 0.0f;
        frontier.push(heapKey(0.0f, seed));
        while (!frontier.empty()) {
            const PointIndex node = static_cast<PointIndex>(frontier.top() & 0xFFFFFFFFu);
            frontier.pop();
            if (done[node]) continue;
            done[node] = 1;
            if (parent[node] >= 0 && normals.row(node).dot(normals.row(parent[node])) < 0) normals.row(node) *= -1.0f;
            if ((++visited & 0xFFFF) == 0) throwIfInterrupted(interrupter, 20 + int(80 * visited / n));
            for (int64_t e = graph.offsets[node]; e < graph.offsets[node + 1]; ++e) {
                const PointIndex next = graph.targets[e];
                if (done[next]) continue;
                const float cost = std::max(0.0f, 1.0f - std::abs(normals.row(node).dot(normals.row(next))));
                if (cost < best[next]) {
                    best[next] = cost;
                    parent[next] = node;
                    frontier.push(heapKey(cost, next));
                }
            }
        }
    }
}

void orientNormals(const KdTree& tree, RowMatrixX3f& normals, const NormalOptions& options, Interrupter* interrupter) {
    StageScope stage(interrupter, "orient normals");
    if (static_cast<std::size_t>(normals.rows()) != tree.size())
        throw InputError("orientNormals: normals and points differ in count");
    if (tree.size() < 2) return;
    orientNormals(tree.points(), tree.knnSelf(std::max(1, options.orientK)), normals, options.orientK, interrupter);
}

bool normalsUsable(const RowMatrixX3f& normals, std::size_t points) {
    if (static_cast<std::size_t>(normals.rows()) != points || points == 0) return false;
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
        const float length2 = normals.row(i).squaredNorm();
        if (!std::isfinite(length2) || length2 < 1e-12f) return false;
    }
    return true;
}

namespace {

/// Whether `normal` faces away from more of the neighbours [begin, end) of `neighbors` (rows
/// of `normals`) than it faces along, the entry `skip` left out.
bool facesAgainstMost(const Eigen::RowVector3f& normal, const RowMatrixX3f& normals, const Neighborhoods& neighbors,
                      int64_t begin, int64_t end, int64_t skip = -1) {
    int against = 0, along = 0;
    for (int64_t e = begin; e < end; ++e) {
        if (e == skip) continue;
        const float dot = normal.dot(normals.row(neighbors.indices[static_cast<std::size_t>(e)]));
        against += dot < 0.0f;
        along += dot > 0.0f;
    }
    return against > along;
}

}  // namespace

double contradictedFraction(const RowMatrixX3f& normals, const Neighborhoods& neighbors) {
    const std::size_t n = static_cast<std::size_t>(normals.rows());
    if (n == 0) return 0.0;
    std::size_t contradicted = 0;
    for (std::size_t i = 0; i < n; ++i)
        contradicted += facesAgainstMost(normals.row(static_cast<Eigen::Index>(i)), normals, neighbors,
                                         neighbors.begin(i), neighbors.end(i));
    return double(contradicted) / double(n);
}

double sampledContradictedFraction(const KdTree& tree, const RowMatrixX3f& normals, int k) {
    const std::size_t n = tree.size();
    if (n < 2 || static_cast<std::size_t>(normals.rows()) != n) return 0.0;
    const std::size_t stride = std::max<std::size_t>(1, n / kOrientationSample);
    const std::size_t count = (n + stride - 1) / stride;
    RowMatrixX3f queries(static_cast<Eigen::Index>(count), 3);
    for (std::size_t s = 0; s < count; ++s)
        queries.row(static_cast<Eigen::Index>(s)) = tree.points().row(static_cast<Eigen::Index>(s * stride));
    // Each sampled point's k nearest others: its k + 1 nearest without itself (the last of them
    // when it is not among them, a coincident point having taken its place).
    const Neighborhoods withSelf = tree.knn(queries, k + 1);
    std::size_t contradicted = 0;
    for (std::size_t s = 0; s < count; ++s) {
        const Eigen::Index self = static_cast<Eigen::Index>(s * stride);
        const int64_t begin = withSelf.begin(s), end = withSelf.end(s);
        int64_t skip = end - 1;
        for (int64_t e = begin; e < end; ++e)
            if (withSelf.indices[static_cast<std::size_t>(e)] == self) skip = e;
        contradicted += facesAgainstMost(normals.row(self), normals, withSelf, begin, end, skip);
    }
    return double(contradicted) / double(count);
}

ComputationNormals normalsForComputation(const KdTree& tree, const RowMatrixX3f& given, const NormalOptions& options,
                                         Interrupter* interrupter, bool* estimated, NormalsCheck* check) {
    const bool usable = normalsUsable(given, tree.size());
    if (estimated) *estimated = !usable;
    if (!usable) return ComputationNormals(computeOrientedNormals(tree, options, interrupter));
    // Unit rows already (normalising changes no bit): the given array serves as it is.
    bool unit = true;
    for (Eigen::Index i = 0; i < given.rows() && unit; ++i)
        unit = (given.row(i).normalized().array() == given.row(i).array()).all();
    ComputationNormals normals =
        unit ? ComputationNormals::borrowed(given) : ComputationNormals(RowMatrixX3f(given.rowwise().normalized()));
    if (tree.size() < 2) return normals;
    const double contradicted = sampledContradictedFraction(tree, normals.get(), std::max(1, options.orientK));
    if (check) check->contradicted = contradicted;
    if (!(contradicted > kMaxContradictedNormals)) return normals;
    // Inconsistent: orient them by propagation, then give the whole cloud the sign most of the
    // given normals agree with (propagation alone points the highest point up).
    RowMatrixX3f oriented = std::move(normals).take();
    orientNormals(tree.points(), tree.knnSelf(std::max(1, options.orientK)), oriented, options.orientK, interrupter);
    double agreement = 0.0;
    for (Eigen::Index i = 0; i < oriented.rows(); ++i) agreement += oriented.row(i).dot(given.row(i)) > 0.0f ? 1 : -1;
    if (agreement < 0.0) oriented = -oriented;
    if (check) check->reoriented = true;
    return ComputationNormals(std::move(oriented));
}

RowMatrixX3f computeOrientedNormals(const KdTree& tree, const NormalOptions& options, Interrupter* interrupter) {
    StageScope stage(interrupter, "normals");
    const std::size_t n = tree.size();
    if (n == 0) return RowMatrixX3f(0, 3);
    if (n < 3) throw InputError("normals need at least 3 points, got " + std::to_string(n));
    // One neighbour query serves both the plane fits and the orientation graph.
    const Neighborhoods neighbors = tree.knnSelf(std::max({2, options.k - 1, options.orientK}));
    RowMatrixX3f normals = estimateNormals(tree.points(), neighbors, interrupter);
    orientNormals(tree.points(), neighbors, normals, options.orientK, interrupter);
    return normals;
}

}  // namespace mend
