#include "mend/geometry/curvature.h"

#include "mend/geometry/local_quadric.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Dense>

#include <cmath>
#include <optional>
#include <vector>

namespace mend {
namespace {

/// Mean curvature of the local quadric of a point's neighbours, fitted in its normal's frame
/// through the point itself.
float quadricMeanCurvature(const RowMatrixX3f& points, const Eigen::Vector3d& origin, const Eigen::Vector3d& normal,
                           const int32_t* neighbors, int64_t count) {
    const TangentFrame frame = tangentFrame(normal);
    std::vector<Eigen::Vector3d> local(static_cast<std::size_t>(count));
    for (int64_t j = 0; j < count; ++j)
        local[static_cast<std::size_t>(j)] = frame.local(points.row(neighbors[j]).transpose().cast<double>() - origin);
    const std::optional<HeightQuadric> quadric = fitLocalQuadric(local.data(), static_cast<int>(count), true);
    return quadric ? static_cast<float>(quadric->meanCurvature()) : 0.0f;
}

}  // namespace

std::vector<float> meanCurvature(const RowMatrixX3f& points, const RowMatrixX3f& normals,
                                 const Neighborhoods& neighbors, Interrupter* interrupter) {
    const std::size_t n = static_cast<std::size_t>(points.rows());
    if (static_cast<std::size_t>(normals.rows()) != n || neighbors.size() != n)
        throw InputError("meanCurvature: points, normals and neighbourhoods differ in count");
    std::vector<float> curvature(n, 0.0f);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
        if (interrupter && interrupter->wasInterrupted(int(100 * range.begin() / std::max<std::size_t>(n, 1)))) return;
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            const Eigen::Vector3d normal = normals.row(static_cast<Eigen::Index>(i)).transpose().cast<double>();
            if (normal.squaredNorm() < 1e-12 || neighbors.count(i) < 5) continue;
            curvature[i] =
                quadricMeanCurvature(points, points.row(static_cast<Eigen::Index>(i)).transpose().cast<double>(),
                                     normal.normalized(), &neighbors.indices[neighbors.begin(i)], neighbors.count(i));
        }
    });
    throwIfInterrupted(interrupter, 100);
    return curvature;
}

std::vector<float> meanCurvature(const KdTree& tree, const RowMatrixX3f& normals, const CurvatureOptions& options,
                                 Interrupter* interrupter) {
    StageScope stage(interrupter, "curvature");
    if (static_cast<std::size_t>(normals.rows()) != tree.size())
        throw InputError("meanCurvature: normals and points differ in count");
    if (tree.size() < 6) return std::vector<float>(tree.size(), 0.0f);
    return meanCurvature(tree.points(), normals, tree.knnSelf(std::max(5, options.k)), interrupter);
}

}  // namespace mend
