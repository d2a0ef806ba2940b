// Measures of a triangulated patch: the shape of its triangles and whether any of them cuts
// through other triangles of the mesh.
#pragma once

#include "mend/types.h"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace mend {

/// Shape of a set of triangles, in degrees.
struct AngleStats {
    std::size_t triangles = 0;
    double minAngle = 0.0;     ///< the smallest angle of any triangle
    double medianAngle = 0.0;  ///< median over triangles of each triangle's smallest angle
};

/// The smallest angle of triangle (a, b, c), radians: the one opposite its shortest edge (one
/// atan2; 0 for a triangle with a zero edge).
double smallestAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// The cosine of that smallest angle (1 for a triangle with a zero edge): it orders triangles as
/// the angle does, the other way round (the angle is at most 60 degrees), without atan2.
double smallestAngleCosine(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// Angle statistics of triangles [first, last) (in triangles) of a triangle list.
/// @param[in] positions vertex positions
/// @param[in] triangles 3 indices per triangle
AngleStats triangleAngles(const RowMatrixX3d& positions, const std::vector<PointIndex>& triangles, std::size_t first,
                          std::size_t last);

/// Which of triangles [first, last) cross another triangle of the list: an edge of one passes
/// through the inside of the other (touching at shared vertices or edges does not count;
/// coplanar overlaps are not detected). Candidates are the triangles whose bounding spheres meet,
/// found on one kd-tree per size class of the spheres.
/// @param[in] positions vertex positions
/// @param[in] triangles 3 indices per triangle
/// @return per triangle of [first, last): 1 when it crosses another triangle
std::vector<uint8_t> crossingTriangles(const RowMatrixX3d& positions, const std::vector<PointIndex>& triangles,
                                       std::size_t first, std::size_t last);

}  // namespace mend
