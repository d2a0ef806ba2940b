#include "mend/detect.h"

#include "mend/spacing.h"

#include <numeric>
#include <string>
#include <utility>

namespace mend {
namespace {

void validateInput(const PointCloud& cloud, const DetectOptions& options) {
    const Eigen::Index n = cloud.positions.rows();
    if (n < options.boundary.k + 1)
        throw InputError("hole detection needs at least " + std::to_string(options.boundary.k + 1) +
                         " points (k + 1), got " + std::to_string(n));
    for (Eigen::Index i = 0; i < n; ++i)
        if (!cloud.positions.row(i).allFinite())
            throw InputError("point " + std::to_string(i) + " has a non-finite coordinate");
    if (cloud.normals.rows() != 0 && cloud.normals.rows() != n)
        throw InputError("the cloud has " + std::to_string(cloud.normals.rows()) + " normals for " +
                         std::to_string(n) + " points");
    if (!(options.coincidentFraction >= 0))
        throw InputError("hole detection: coincidentFraction must be non-negative");
}

/// What the detection stages compute on one set of points (all of them, or one per group of
/// coincident points).
struct Measured {
    BoundaryField field;
    std::vector<HoleLoop> loops;
    double spacing = 0.0;
};

Measured measure(const KdTree& tree, const RowMatrixX3f& normals, BoundaryField field, const DetectOptions& options,
                 Interrupter* interrupter) {
    Measured result;
    result.field = std::move(field);
    {
        // The boundary stage measured every point's nearest-neighbour distance already: their
        // mean is meanSpacing(tree) without a second kNN pass over the cloud.
        StageScope stage(interrupter, "spacing");
        const std::vector<float>& nearest = result.field.nearestDistance;
        result.spacing = std::accumulate(nearest.begin(), nearest.end(), 0.0) / static_cast<double>(nearest.size());
    }
    result.loops = extractBoundaryLoops(tree, normals, result.field, result.spacing, options.loops, interrupter);
    {
        StageScope stage(interrupter, "classify loops");
        classifyLoops(result.loops, result.field, tree.points(), options.classify);
    }
    return result;
}

}  // namespace

DetectionResult detectHoles(const PointCloud& cloud, const DetectOptions& options, Interrupter* interrupter) {
    validateInput(cloud, options);
    DetectionResult result;

    const KdTree tree = [&] {
        StageScope stage(interrupter, "kd-tree");
        return KdTree(cloud.positions);
    }();
    // Missing, zero or non-finite normals are estimated; the cloud's own are left untouched.
    RowMatrixX3f normals = normalsForComputation(tree, cloud.normals, options.normals, interrupter,
                                                 &result.normalsEstimated);
    BoundaryField field = computeBoundaryField(tree, normals, options.boundary, interrupter);

    // Coincident points are one sample: a copy at distance 0 would take a neighbour's place in
    // every neighbourhood, halve the spacing estimates and so shrink every length measured in
    // spacings. They are found from the boundary stage's own distances (free when there are
    // none); the stages then run again on one point per group, and the results are handed back
    // to every copy.
    CoincidentPoints groups;
    {
        StageScope stage(interrupter, "coincident points");
        std::vector<float> tolerance(field.neighbourhoodRadius.size());
        for (std::size_t i = 0; i < tolerance.size(); ++i)
            tolerance[i] = static_cast<float>(options.coincidentFraction) * field.neighbourhoodRadius[i];
        groups = findCoincidentPoints(tree, field.nearestDistance, tolerance);
    }
    // Too few distinct points for a neighbourhood (every point on a handful of places): computed
    // as given, where the copies make every neighbourhood degenerate (probability 0, no loops).
    const bool merge = groups.any() && groups.distinct.size() >= static_cast<std::size_t>(options.boundary.k) + 1;

    if (!merge) {
        Measured measured = measure(tree, normals, std::move(field), options, interrupter);
        result.spacing = measured.spacing;
        result.loops = std::move(measured.loops);
        result.holeId = holeIdsPerPoint(result.loops, cloud.size());
        result.probability = std::move(measured.field.probability);
    } else {
        result.coincidentPoints = groups.representative.size() - groups.distinct.size();
        const std::size_t m = groups.distinct.size();
        RowMatrixX3f distinctPositions(static_cast<Eigen::Index>(m), 3), distinctNormals(static_cast<Eigen::Index>(m), 3);
        for (std::size_t d = 0; d < m; ++d) {
            distinctPositions.row(static_cast<Eigen::Index>(d)) = cloud.positions.row(groups.distinct[d]);
            distinctNormals.row(static_cast<Eigen::Index>(d)) = normals.row(groups.distinct[d]);
        }
        const KdTree distinctTree = [&] {
            StageScope stage(interrupter, "kd-tree of distinct points");
            return KdTree(distinctPositions);
        }();
        BoundaryField distinctField = computeBoundaryField(distinctTree, distinctNormals, options.boundary, interrupter);
        Measured measured = measure(distinctTree, distinctNormals, std::move(distinctField), options, interrupter);
        result.spacing = measured.spacing;
        // Loops name the representatives (one point per position, as without the copies); the
        // per-point results go to every copy.
        result.loops = std::move(measured.loops);
        for (HoleLoop& loop : result.loops)
            for (int32_t& p : loop.points) p = groups.distinct[static_cast<std::size_t>(p)];
        result.holeId.assign(cloud.size(), -1);
        result.probability.assign(cloud.size(), 0.0f);
        std::vector<int32_t> loopOf(m, -1);
        for (const HoleLoop& loop : result.loops)
            for (int32_t p : loop.points) loopOf[static_cast<std::size_t>(groups.distinctIndex[p])] = loop.id;
        for (std::size_t i = 0; i < cloud.size(); ++i) {
            const std::size_t d = static_cast<std::size_t>(groups.distinctIndex[i]);
            result.holeId[i] = loopOf[d];
            result.probability[i] = measured.field.probability[d];
        }
    }
    if (result.normalsEstimated) result.estimatedNormals = std::move(normals);
    return result;
}

}  // namespace mend
