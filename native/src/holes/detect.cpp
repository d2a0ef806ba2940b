#include "mend/holes/detect.h"

#include "mend/holes/closure.h"
#include "mend/holes/coincident_points.h"
#include "mend/options.h"

#include <algorithm>
#include <functional>
#include <numeric>
#include <optional>
#include <string>
#include <utility>

namespace mend {

void checkDetectionInput(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const DetectOptions& options) {
    validateOptions(options);
    const Eigen::Index n = positions.rows();
    if (n < options.boundary.k + 1)
        throw InputError("hole detection needs at least " + std::to_string(options.boundary.k + 1) +
                         " points (k + 1), got " + std::to_string(n));
    for (Eigen::Index i = 0; i < n; ++i)
        if (!positions.row(i).allFinite())
            throw InputError("point " + std::to_string(i) + " has a non-finite coordinate");
    if (normals.rows() != 0 && normals.rows() != n)
        throw InputError("the cloud has " + std::to_string(normals.rows()) + " normals for " + std::to_string(n) +
                         " points");
}

namespace {

/// Detection on one row per position (the first), its results given to every row.
DetectionResult detectOnDistinctRows(const RowMatrixX3f& positions, const RowMatrixX3f& normals,
                                     CoincidentPoints coincident, const DetectOptions& options,
                                     Interrupter* interrupter) {
    PointCloud distinct;
    {
        PointCloud geometry;  // attributes play no part in detection
        geometry.positions = positions;
        geometry.normals = normals;
        distinct = distinctRows(geometry, coincident);
    }
    DetectionResult found = detectHoles(distinct, options, interrupter);
    DetectionResult result;
    const std::size_t n = static_cast<std::size_t>(positions.rows());
    result.probability.resize(n);
    result.holeId.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        const auto at = static_cast<std::size_t>(coincident.distinctOf[i]);
        result.probability[i] = found.probability[at];
        result.holeId[i] = found.holeId[at];
    }
    result.loops = std::move(found.loops);
    for (HoleLoop& loop : result.loops)
        for (PointIndex& point : loop.points) point = coincident.firstRow[static_cast<std::size_t>(point)];
    result.spacing = found.spacing;
    result.closure = found.closure;
    result.normalsEstimated = found.normalsEstimated;
    if (found.normalsEstimated) {
        result.estimatedNormals.resize(static_cast<Eigen::Index>(n), 3);
        for (std::size_t i = 0; i < n; ++i)
            result.estimatedNormals.row(static_cast<Eigen::Index>(i)) =
                found.estimatedNormals.row(coincident.distinctOf[i]);
    }
    result.coincident = std::move(coincident);
    result.samplingRegularity = found.samplingRegularity;
    for (PointIndex row : found.subsetRows)
        result.subsetRows.push_back(result.coincident.firstRow[static_cast<std::size_t>(row)]);
    return result;
}

/// Detection on the blue-noise subset `rows` of an irregularly sampled cloud, its results given
/// back to every row. `normals` are the ones the full cloud's detection computes with.
DetectionResult detectOnSubset(const KdTree& tree, const RowMatrixX3f& normals, std::vector<PointIndex> rows,
                               const DetectOptions& options, Interrupter* interrupter) {
    PointCloud subset;
    subset.positions.resize(static_cast<Eigen::Index>(rows.size()), 3);
    subset.normals.resize(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        subset.positions.row(static_cast<Eigen::Index>(i)) = tree.points().row(rows[i]);
        subset.normals.row(static_cast<Eigen::Index>(i)) = normals.row(rows[i]);
    }
    DetectOptions once = options;
    once.regularity.minRegularity = 0.0;  // the subset is regular by construction
    DetectionResult found = detectHoles(subset, once, interrupter);

    DetectionResult result;
    const std::size_t n = tree.size();
    // A row outside the subset was excluded by a subset point within a density spacing: it
    // takes the probability of its nearest subset row.
    result.probability.resize(n);
    {
        StageScope stage(interrupter, "probability of the rows outside the subset");
        const KdTree subsetTree(subset.positions);
        const Neighborhoods nearest = subsetTree.knn(tree.points(), 1);
        for (std::size_t i = 0; i < n; ++i)
            result.probability[i] = found.probability[static_cast<std::size_t>(nearest.indices[nearest.begin(i)])];
    }
    result.closure = found.closure;
    result.loops = std::move(found.loops);
    for (HoleLoop& loop : result.loops)
        for (PointIndex& point : loop.points) point = rows[static_cast<std::size_t>(point)];
    result.holeId = holeIdsPerPoint(result.loops, n);
    result.subsetRows = std::move(rows);
    return result;
}

}  // namespace

DetectionResult detectHoles(const PointCloud& cloud, const DetectOptions& options, Interrupter* interrupter) {
    checkDetectionInput(cloud.positions, cloud.normals, options);
    std::optional<KdTree> tree;
    {
        StageScope stage(interrupter, "kd-tree");
        tree.emplace(cloud.positions);
    }
    return detectHoles(*tree, cloud.normals, options, interrupter);
}

DetectionResult detectHoles(const KdTree& tree, const RowMatrixX3f& givenNormals, const DetectOptions& options,
                            Interrupter* interrupter) {
    const RowMatrixX3f& positions = tree.points();
    checkDetectionInput(positions, givenNormals, options);
    DetectionResult result;
    // Missing, zero or non-finite normals are estimated; the cloud's own are left untouched.
    ComputationNormals computation =
        normalsForComputation(tree, givenNormals, options.normals, interrupter, &result.normalsEstimated);
    const RowMatrixX3f& normals = computation.get();

    BoundaryField field = computeBoundaryField(tree, normals, options.boundary, interrupter);
    // A zero nearest-neighbour distance is a coincident point: start again on one row per
    // position, unless so few positions are left that there is no surface to look at.
    if (std::find(field.nearestDistance.begin(), field.nearestDistance.end(), 0.0f) != field.nearestDistance.end()) {
        CoincidentPoints coincident = findCoincidentPoints(positions);
        if (coincident.any() && coincident.distinctCount() >= static_cast<std::size_t>(options.boundary.k + 1))
            return detectOnDistinctRows(positions, givenNormals, std::move(coincident), options, interrupter);
    }
    {
        // The boundary stage measured every point's nearest-neighbour distance already: their
        // mean is meanSpacing(tree) without a second kNN pass over the cloud.
        StageScope stage(interrupter, "spacing");
        result.spacing = std::accumulate(field.nearestDistance.begin(), field.nearestDistance.end(), 0.0) /
                         static_cast<double>(field.nearestDistance.size());
    }
    result.samplingRegularity = samplingRegularity(field.nearestDistance, field.densitySpacing);
    if (result.samplingRegularity < options.regularity.minRegularity) {
        std::vector<PointIndex> rows = blueNoiseSubset(tree, field.densitySpacing, kSubsetExclusionRadius, interrupter);
        if (rows.size() >= static_cast<std::size_t>(options.boundary.k + 1) && rows.size() < tree.size()) {
            DetectionResult subset = detectOnSubset(tree, normals, std::move(rows), options, interrupter);
            subset.spacing = result.spacing;
            subset.samplingRegularity = result.samplingRegularity;
            subset.normalsEstimated = result.normalsEstimated;
            if (result.normalsEstimated) subset.estimatedNormals = std::move(computation).take();
            return subset;
        }
    }
    refineWithReverseNeighbors(tree, normals, options.boundary, field, interrupter);
    result.closure = surfaceClosure(tree, normals, field.densitySpacing, interrupter);
    // On a closed surface every loop is a hole, and a loop the cloud covers is none: the peeling
    // passes over it and goes on looking for the rim in its band. (On an open one the outer
    // border, which the sheet covers, is told apart only once every loop is known.)
    std::function<bool(HoleLoop&)> covered;
    if (std::abs(result.closure) >= kClosedSurface)
        covered = [&](HoleLoop& loop) {
            loop.fullness = loopFullness(loop, tree, normals, field.densitySpacing);
            return loop.fullness > kFullLoop;
        };
    result.loops = extractBoundaryLoops(tree, normals, field, result.spacing, options.loops, interrupter, covered);
    // The loops were the last to read the nearest distances: their memory goes before the hole ids'.
    std::vector<float>().swap(field.nearestDistance);
    if (!covered)  // on a closed surface the peeling measured every loop's fullness
        for (HoleLoop& loop : result.loops) loop.fullness = loopFullness(loop, tree, normals, field.densitySpacing);
    classifyLoops(result.loops, result.closure);
    result.holeId = holeIdsPerPoint(result.loops, tree.size());
    result.probability = std::move(field.probability);
    if (result.normalsEstimated) result.estimatedNormals = std::move(computation).take();
    return result;
}

}  // namespace mend
