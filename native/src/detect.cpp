#include "mend/detect.h"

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
    {
        // The boundary stage measured every point's nearest-neighbour distance already: their
        // mean is meanSpacing(tree) without a second kNN pass over the cloud.
        StageScope stage(interrupter, "spacing");
        result.spacing = std::accumulate(field.nearestDistance.begin(), field.nearestDistance.end(), 0.0) /
                         static_cast<double>(field.nearestDistance.size());
    }
    result.loops = extractBoundaryLoops(tree, normals, field, result.spacing, options.loops, interrupter);
    {
        StageScope stage(interrupter, "classify loops");
        classifyLoops(result.loops, field, tree.points(), options.classify);
    }
    result.holeId = holeIdsPerPoint(result.loops, cloud.size());
    result.probability = std::move(field.probability);
    if (result.normalsEstimated) result.estimatedNormals = std::move(normals);
    return result;
}

}  // namespace mend
