#include "mend/geometry/principal_axes.h"

#include <Eigen/Eigenvalues>

namespace mend {
namespace {

/// pointAt(j) gives the j-th point as an Eigen::Vector3d.
template <class PointAt>
PrincipalAxes axesOf(std::size_t count, const PointAt& pointAt) {
    PrincipalAxes result;
    if (count == 0) return result;
    for (std::size_t j = 0; j < count; ++j) result.mean += pointAt(j);
    result.mean /= static_cast<double>(count);
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < count; ++j) {
        const Eigen::Vector3d d = pointAt(j) - result.mean;
        scatter += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    result.axes = eigen.eigenvectors();
    result.spreads = eigen.eigenvalues();
    return result;
}

}  // namespace

PrincipalAxes principalAxes(const RowMatrixX3f& positions, const PointIndex* members, std::size_t count) {
    return axesOf(
        count, [&](std::size_t j) -> Eigen::Vector3d { return positions.row(members[j]).transpose().cast<double>(); });
}

PrincipalAxes principalAxes(const Eigen::Vector3d* points, std::size_t count) {
    return axesOf(count, [&](std::size_t j) -> Eigen::Vector3d { return points[j]; });
}

}  // namespace mend
