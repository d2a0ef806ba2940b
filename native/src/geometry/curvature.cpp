#include "mend/geometry/curvature.h"

#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>

namespace mend {
namespace {

/// Any unit vector orthogonal to n (n unit).
Eigen::Vector3d orthogonal(const Eigen::Vector3d& n) {
    const Eigen::Vector3d axis = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    return n.cross(axis).normalized();
}

float quadricMeanCurvature(const RowMatrixX3f& points, const Eigen::Vector3d& origin, const Eigen::Vector3d& normal,
                           const int32_t* neighbors, int64_t count) {
    // The point itself (at the origin) is one more sample of the fit.
    const Eigen::Vector3d u = orthogonal(normal);
    const Eigen::Vector3d v = normal.cross(u);
    // Normal equations of w = a u^2 + b uv + c v^2 + d u + e v + f; coordinates are scaled by
    // the neighbourhood radius so the system is well conditioned at any model scale.
    double scale = 0.0;
    for (int64_t j = 0; j < count; ++j)
        scale = std::max(scale, (points.row(neighbors[j]).transpose().cast<double>() - origin).norm());
    if (scale <= 0.0) return 0.0f;
    Eigen::Matrix<double, 6, 6> normalMatrix = Eigen::Matrix<double, 6, 6>::Zero();
    normalMatrix(5, 5) = 1.0;
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    for (int64_t j = 0; j < count; ++j) {
        const Eigen::Vector3d d = (points.row(neighbors[j]).transpose().cast<double>() - origin) / scale;
        const double x = d.dot(u), y = d.dot(v), w = d.dot(normal);
        Eigen::Matrix<double, 6, 1> basis;
        basis << x * x, x * y, y * y, x, y, 1.0;
        normalMatrix += basis * basis.transpose();
        rhs += basis * w;
    }
    const Eigen::Matrix<double, 6, 1> coeff = normalMatrix.ldlt().solve(rhs);
    if (!coeff.allFinite()) return 0.0f;
    const double huu = 2.0 * coeff[0], huv = coeff[1], hvv = 2.0 * coeff[2], hu = coeff[3], hv = coeff[4];
    const double g = 1.0 + hu * hu + hv * hv;
    const double meanTowardNormal = ((1.0 + hv * hv) * huu - 2.0 * hu * hv * huv + (1.0 + hu * hu) * hvv) /
                                    (2.0 * std::pow(g, 1.5));
    // Positive when the surface bends away from the normal (convex side outward), in 1/length.
    return static_cast<float>(-meanTowardNormal / scale);
}

}  // namespace

std::vector<float> meanCurvature(const RowMatrixX3f& points, const RowMatrixX3f& normals, const Neighborhoods& neighbors,
                                 Interrupter* interrupter) {
    const std::size_t n = static_cast<std::size_t>(points.rows());
    if (static_cast<std::size_t>(normals.rows()) != n || neighbors.size() != n)
        throw InputError("meanCurvature: points, normals and neighbourhoods differ in count");
    std::vector<float> curvature(n, 0.0f);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& range) {
        if (interrupter && interrupter->wasInterrupted(int(100 * range.begin() / std::max<std::size_t>(n, 1)))) return;
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            const Eigen::Vector3d normal = normals.row(static_cast<Eigen::Index>(i)).transpose().cast<double>();
            if (normal.squaredNorm() < 1e-12 || neighbors.count(i) < 5) continue;
            curvature[i] = quadricMeanCurvature(points, points.row(static_cast<Eigen::Index>(i)).transpose().cast<double>(),
                                                normal.normalized(), &neighbors.indices[neighbors.begin(i)],
                                                neighbors.count(i));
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
