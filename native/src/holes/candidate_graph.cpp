#include "candidate_graph.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace mend::loops {
namespace {

// Neighbours averaged for a candidate's local spacing: enough to smooth out one odd gap.
constexpr int kSpacingNeighbors = 8;
// Candidates per radius-query batch (sorted by local spacing so a batch's radius fits all).
constexpr std::size_t kLinkBatch = 4096;
// Points with kBridgeThreshold <= P < threshold within one link of a strong candidate join the
// graph as bridges: they close the band where the rim dips below the threshold (the sharp tip
// of an elongated hole, a rim in fine relief) and never seed a loop.
constexpr double kBridgeThreshold = 0.3;
// Cost factor of an edge to a bridge (squared between two bridges): a loop crosses one only
// where the strong band is open.
constexpr double kBridgeCost = 4.0;
// Added to 2 - P(p) - P(q) in the edge cost so that two certain points (P = 1) are not linked
// for free: among equally likely paths the shorter wins.
constexpr double kCostEpsilon = 0.05;

/// The strong candidates (P >= threshold) and, as bridges after them, the weak points
/// (kBridgeThreshold <= P < threshold) within one link of a strong candidate: hysteresis that
/// closes the band where the rim dips below the threshold (a sharp tip, a thin stretch of rim).
void collectCandidates(const KdTree& tree, const BoundaryField& field, double spacing, const LoopOptions& options,
                       CandidateGraph& graph) {
    const RowMatrixX3f& points = tree.points();
    std::vector<PointIndex> weak;
    for (std::size_t i = 0; i < field.probability.size(); ++i) {
        if (field.probability[i] >= options.threshold) {
            graph.point.push_back(static_cast<PointIndex>(i));
            graph.probability.push_back(field.probability[i]);
        } else if (field.probability[i] >= kBridgeThreshold) {
            weak.push_back(static_cast<PointIndex>(i));
        }
    }
    graph.strongCount = graph.size();
    if (graph.strongCount == 0 || weak.empty()) return;
    RowMatrixX3f strongPoints(static_cast<Eigen::Index>(graph.strongCount), 3);
    for (std::size_t c = 0; c < graph.strongCount; ++c)
        strongPoints.row(static_cast<Eigen::Index>(c)) = points.row(graph.point[c]);
    const KdTree strongTree(strongPoints);
    RowMatrixX3f weakPoints(static_cast<Eigen::Index>(weak.size()), 3);
    for (std::size_t w = 0; w < weak.size(); ++w) weakPoints.row(static_cast<Eigen::Index>(w)) = points.row(weak[w]);
    const Neighborhoods nearest = strongTree.knn(weakPoints, 1);
    for (std::size_t w = 0; w < weak.size(); ++w) {
        if (nearest.end(w) == nearest.begin(w)) continue;
        // The link test proper (local spacings) is made later; this is a generous prefilter.
        const double reach = options.linkRadius * std::max<double>(spacing, 2.0 * field.nearestDistance[weak[w]]);
        if (nearest.distances2[nearest.begin(w)] <= reach * reach) {
            graph.point.push_back(weak[w]);
            graph.probability.push_back(field.probability[weak[w]]);
        }
    }
}

/// Local spacing of each candidate: the mean nearest-neighbour distance around it (in the whole
/// cloud), `spacing` where that is 0.
void localSpacings(const KdTree& tree, const BoundaryField& field, const RowMatrixX3f& candidatePoints, double spacing,
                   CandidateGraph& graph) {
    graph.spacing.assign(graph.size(), static_cast<float>(spacing));
    const Neighborhoods around = tree.knn(candidatePoints, kSpacingNeighbors);
    for (std::size_t c = 0; c < graph.size(); ++c) {
        double sum = 0.0;
        int count = 0;
        for (int64_t e = around.begin(c); e < around.end(c); ++e, ++count)
            sum += field.nearestDistance[around.indices[e]];
        if (count > 0 && sum > 0.0) graph.spacing[c] = static_cast<float>(sum / count);
    }
}

/// Links: pairs closer than linkLimit (symmetric). Per candidate: (neighbour, length), unsorted.
std::vector<std::vector<std::pair<int32_t, float>>> findLinks(const RowMatrixX3f& candidatePoints,
                                                              const LoopOptions& options, const CandidateGraph& graph) {
    const std::size_t m = graph.size();
    const KdTree candidateTree(candidatePoints);
    std::vector<int32_t> bySpacing(m);
    std::iota(bySpacing.begin(), bySpacing.end(), 0);
    std::stable_sort(bySpacing.begin(), bySpacing.end(),
                     [&](int32_t a, int32_t b) { return graph.spacing[a] < graph.spacing[b]; });
    std::vector<std::vector<std::pair<int32_t, float>>> adjacency(m);
    for (std::size_t first = 0; first < m; first += kLinkBatch) {
        const std::size_t last = std::min(m, first + kLinkBatch);
        RowMatrixX3f queries(static_cast<Eigen::Index>(last - first), 3);
        for (std::size_t q = first; q < last; ++q)
            queries.row(static_cast<Eigen::Index>(q - first)) = candidatePoints.row(bySpacing[q]);
        const float radius = static_cast<float>(options.linkRadius * graph.spacing[bySpacing[last - 1]]);
        const Neighborhoods found = candidateTree.radius(queries, radius);
        for (std::size_t q = first; q < last; ++q) {
            const int32_t a = bySpacing[q];
            for (int64_t e = found.begin(q - first); e < found.end(q - first); ++e) {
                const int32_t b = found.indices[e];
                // Each pair once, from its coarser end, whose query reaches the pair's limit.
                if (graph.spacing[b] > graph.spacing[a] || (graph.spacing[b] == graph.spacing[a] && b >= a)) continue;
                const float length = std::sqrt(found.distances2[e]);
                if (length <= linkLimit(options, graph.spacing[a], graph.spacing[b])) {
                    adjacency[a].push_back({b, length});
                    adjacency[b].push_back({a, length});
                }
            }
        }
    }
    return adjacency;
}

}  // namespace

CandidateGraph buildCandidateGraph(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                                   double spacing, const LoopOptions& options) {
    CandidateGraph graph;
    collectCandidates(tree, field, spacing, options, graph);
    if (graph.strongCount == 0) return graph;
    const std::size_t m = graph.size();
    graph.inward = inwardDirections(tree, normals, field, graph.point);
    RowMatrixX3f candidatePoints(static_cast<Eigen::Index>(m), 3);
    for (std::size_t c = 0; c < m; ++c)
        candidatePoints.row(static_cast<Eigen::Index>(c)) = tree.points().row(graph.point[c]);
    localSpacings(tree, field, candidatePoints, spacing, graph);
    std::vector<std::vector<std::pair<int32_t, float>>> adjacency = findLinks(candidatePoints, options, graph);
    for (std::size_t a = 0; a < m; ++a) {
        auto& list = adjacency[a];
        std::sort(list.begin(), list.end());
        for (const auto& [b, length] : list) {
            const double unit = 0.5 * (graph.spacing[a] + graph.spacing[b]);
            const double certainty = 2.0 - graph.probability[a] - graph.probability[b] + kCostEpsilon;
            const double stretch = unit > 0 ? std::max(1.0, length / unit) : 1.0;
            graph.targets.push_back(b);
            graph.length.push_back(length);
            // Squared: the path hugs the most probable (outermost) row of the band. A bridge
            // (weak candidate) is for closing a gap, not for a shortcut past the rim.
            const int weakEnds = !graph.strong(static_cast<int32_t>(a)) + !graph.strong(b);
            const double bridge = weakEnds == 0 ? 1.0 : weakEnds == 1 ? kBridgeCost : kBridgeCost * kBridgeCost;
            graph.cost.push_back(static_cast<float>(length * certainty * certainty * stretch * bridge));
        }
        graph.offsets.push_back(static_cast<int64_t>(graph.targets.size()));
        std::vector<std::pair<int32_t, float>>().swap(list);
    }
    return graph;
}

std::vector<std::vector<int32_t>> bands(const CandidateGraph& graph) {
    std::vector<int32_t> component(graph.size(), -1);
    std::vector<std::vector<int32_t>> result;
    std::vector<int32_t> stack;
    for (std::size_t start = 0; start < graph.size(); ++start) {
        if (component[start] >= 0) continue;
        const int32_t id = static_cast<int32_t>(result.size());
        result.emplace_back();
        component[start] = id;
        stack.assign(1, static_cast<int32_t>(start));
        while (!stack.empty()) {
            const int32_t a = stack.back();
            stack.pop_back();
            result.back().push_back(a);
            for (int64_t e = graph.offsets[a]; e < graph.offsets[a + 1]; ++e) {
                const int32_t b = graph.targets[e];
                if (component[b] < 0) {
                    component[b] = id;
                    stack.push_back(b);
                }
            }
        }
        std::sort(result.back().begin(), result.back().end());
    }
    return result;
}

}  // namespace mend::loops
