#include "mend/principal_axes.h"

#include <Eigen/Eigenvalues>

namespace mend {

PrincipalAxes principalAxes(const RowMatrixX3f& positions, const int32_t* members, std::size_t count) {
    PrincipalAxes result;
    if (count == 0) return result;
    for (std::size_t j = 0; j < count; ++j) result.mean += positions.row(members[j]).transpose().cast<double>();
    result.mean /= static_cast<double>(count);
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < count; ++j) {
        const Eigen::Vector3d d = positions.row(members[j]).transpose().cast<double>() - result.mean;
        scatter += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    result.axes = eigen.eigenvectors();
    result.spreads = eigen.eigenvalues();
    return result;
}

}  // namespace mend
