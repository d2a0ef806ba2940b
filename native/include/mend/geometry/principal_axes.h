// Principal axes of a point set: the PCA frame that several stages take a plane, a normal or a
// direction of spread from.
#pragma once

#include "mend/types.h"

#include <Eigen/Core>

namespace mend {

struct PrincipalAxes {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    /// Unit eigenvectors of the scatter matrix about the mean, as columns in ascending order of
    /// spread: col(0) is the normal of the least-squares plane, col(2) the direction the points
    /// spread along most.
    Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
    /// The eigenvalues, ascending: sums of squared offsets along each axis (not divided by the count).
    Eigen::Vector3d spreads = Eigen::Vector3d::Zero();
};

/// PCA of positions[members[0]], ..., positions[members[count - 1]], in double precision.
/// With no members: the defaults (mean 0, the identity's axes).
PrincipalAxes principalAxes(const RowMatrixX3f& positions, const PointIndex* members, std::size_t count);
/// PCA of points already in double precision (offsets from a query point, say).
PrincipalAxes principalAxes(const Eigen::Vector3d* points, std::size_t count);

}  // namespace mend
