// The boundary candidates of the loop extraction and their links (private to native/src/holes):
// built by candidate_graph.cpp, peeled into loops by hole_loops.cpp.
#pragma once

#include "mend/holes/hole_loops.h"

#include <cmath>
#include <cstdint>
#include <vector>

namespace mend::loops {

/// The candidates and their links, in CSR form.
struct CandidateGraph {
    std::vector<PointIndex> point;    ///< candidate -> point index (strong ones first)
    std::size_t strongCount = 0;      ///< candidates [0, strongCount) have P >= threshold
    std::vector<float> probability;   ///< per candidate
    std::vector<float> spacing;       ///< local spacing per candidate
    RowMatrixX3f inward;              ///< inward direction per candidate (inwardDirections)
    std::vector<int64_t> offsets{0};  ///< CSR over candidates
    std::vector<int32_t> targets;     ///< neighbouring candidate
    std::vector<float> length;        ///< Euclidean edge length
    std::vector<float> cost;          ///< path cost of the edge

    std::size_t size() const { return point.size(); }
    bool strong(int32_t c) const { return static_cast<std::size_t>(c) < strongCount; }
};

/// Longest link between candidates of local spacings sa and sb: linkRadius times their geometric
/// mean, so that a rim whose spacing changes along it (scan rows, a decimated mesh's long
/// triangles) stays linked and a sparse region reaches a dense one by less than its own link.
inline double linkLimit(const LoopOptions& options, float sa, float sb) {
    return options.linkRadius * std::sqrt(double(sa) * double(sb));
}

/// The candidates of a field (see extractBoundaryLoops) and their links, with edge costs.
/// @param[in] spacing the cloud's mean spacing (where a local one is 0)
CandidateGraph buildCandidateGraph(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                                   double spacing, const LoopOptions& options);

/// Connected components of the candidate graph, each a sorted list of candidates.
std::vector<std::vector<int32_t>> bands(const CandidateGraph& graph);

}  // namespace mend::loops
