#include "mend/mesh/mesh_checks.h"

#include "mend/geometry/neighbors.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace mend {
namespace {

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

Eigen::Vector3d corner(const RowMatrixX3d& positions, const std::vector<PointIndex>& triangles, std::size_t t, int c) {
    return positions.row(triangles[3 * t + static_cast<std::size_t>(c)]).transpose();
}

/// The corner of triangle (a, b, c) opposite its shortest edge, as the vertex there and the two
/// edges leaving it: its smallest angle's.
struct SmallestCorner {
    Eigen::Vector3d u, v;  ///< the two edges from the corner
};

SmallestCorner smallestCorner(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const double ab = (b - a).squaredNorm(), bc = (c - b).squaredNorm(), ca = (a - c).squaredNorm();
    if (bc <= ab && bc <= ca) return {b - a, c - a};
    return ca <= ab ? SmallestCorner{c - b, a - b} : SmallestCorner{a - c, b - c};
}

/// Whether segment p-q passes through the inside of triangle (a, b, c): a crossing strictly
/// inside the segment and strictly inside the triangle, relative tolerance eps.
bool segmentCrosses(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& a,
                    const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    constexpr double eps = 1e-9;
    const Eigen::Vector3d d = q - p, e1 = b - a, e2 = c - a;
    const Eigen::Vector3d h = d.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) <= eps * d.norm() * e1.norm() * e2.norm()) return false;  // parallel or coplanar
    const Eigen::Vector3d s = p - a;
    const double u = s.dot(h) / det;
    const Eigen::Vector3d k = s.cross(e1);
    const double v = d.dot(k) / det;
    const double t = e2.dot(k) / det;
    return t > eps && t < 1 - eps && u > eps && v > eps && u + v < 1 - eps;
}

}  // namespace

double smallestAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const SmallestCorner at = smallestCorner(a, b, c);
    return std::atan2(at.u.cross(at.v).norm(), at.u.dot(at.v));
}

double smallestAngleCosine(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const SmallestCorner at = smallestCorner(a, b, c);
    const double lengths = at.u.squaredNorm() * at.v.squaredNorm();
    return lengths > 0 ? at.u.dot(at.v) / std::sqrt(lengths) : 1.0;
}

AngleStats triangleAngles(const RowMatrixX3d& positions, const std::vector<PointIndex>& triangles, std::size_t first,
                          std::size_t last) {
    AngleStats stats;
    std::vector<double> smallest;
    for (std::size_t t = first; t < last; ++t)
        smallest.push_back(smallestAngle(corner(positions, triangles, t, 0), corner(positions, triangles, t, 1),
                                         corner(positions, triangles, t, 2)) *
                           kDegrees);
    stats.triangles = smallest.size();
    if (smallest.empty()) return stats;
    stats.minAngle = *std::min_element(smallest.begin(), smallest.end());
    std::nth_element(smallest.begin(), smallest.begin() + std::ptrdiff_t(smallest.size() / 2), smallest.end());
    stats.medianAngle = smallest[smallest.size() / 2];
    return stats;
}

std::vector<uint8_t> crossingTriangles(const RowMatrixX3d& positions, const std::vector<PointIndex>& triangles,
                                       std::size_t first, std::size_t last) {
    const std::size_t count = triangles.size() / 3;
    std::vector<uint8_t> crossing(last > first ? last - first : 0, 0);
    if (count == 0 || last <= first) return crossing;
    std::vector<Eigen::Vector3d> centre(count);
    std::vector<double> radius(count);
    double smallest = std::numeric_limits<double>::infinity();
    for (std::size_t t = 0; t < count; ++t) {
        const Eigen::Vector3d a = corner(positions, triangles, t, 0), b = corner(positions, triangles, t, 1),
                              c = corner(positions, triangles, t, 2);
        centre[t] = (a + b + c) / 3.0;
        radius[t] = std::max({(a - centre[t]).norm(), (b - centre[t]).norm(), (c - centre[t]).norm()});
        if (radius[t] > 0) smallest = std::min(smallest, radius[t]);
    }
    // Size classes by bounding radius, a factor kClassRatio apart: a query reaches the
    // candidates of one class with its own radius plus that class's largest, so one large
    // triangle does not widen every query (the two bounding spheres must overlap to cross).
    constexpr double kClassRatio = 4.0;
    constexpr int kClasses = 24;
    auto classOf = [&](std::size_t t) {
        if (!(radius[t] > smallest)) return 0;
        return std::min(kClasses - 1, int(std::log(radius[t] / smallest) / std::log(kClassRatio)));
    };
    struct Group {
        std::vector<std::size_t> members;
        double largest = 0.0;
    };
    std::vector<Group> targets(kClasses), queries(kClasses);
    for (std::size_t t = 0; t < count; ++t) {
        Group& g = targets[std::size_t(classOf(t))];
        g.members.push_back(t), g.largest = std::max(g.largest, radius[t]);
    }
    for (std::size_t t = first; t < last; ++t) {
        Group& g = queries[std::size_t(classOf(t))];
        g.members.push_back(t), g.largest = std::max(g.largest, radius[t]);
    }
    // The kd-trees hold float centres about their mean; the reach gets the floats' rounding
    // there (a relative 1e-6 of the farthest centre) on top of a relative slack.
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& c : centre) origin += c / double(count);
    double extent = 0.0;
    for (const Eigen::Vector3d& c : centre) extent = std::max(extent, (c - origin).cwiseAbs().maxCoeff());
    const double rounding = 1e-6 * extent;
    auto at = [&](std::size_t t) { return (centre[t] - origin).cast<float>().transpose(); };
    auto crosses = [&](std::size_t t, std::size_t o) {
        const Eigen::Vector3d a = corner(positions, triangles, t, 0), b = corner(positions, triangles, t, 1),
                              c = corner(positions, triangles, t, 2);
        const Eigen::Vector3d oa = corner(positions, triangles, o, 0), ob = corner(positions, triangles, o, 1),
                              oc = corner(positions, triangles, o, 2);
        return segmentCrosses(a, b, oa, ob, oc) || segmentCrosses(b, c, oa, ob, oc) ||
               segmentCrosses(c, a, oa, ob, oc) || segmentCrosses(oa, ob, a, b, c) || segmentCrosses(ob, oc, a, b, c) ||
               segmentCrosses(oc, oa, a, b, c);
    };
    for (const Group& target : targets) {
        if (target.members.empty()) continue;
        RowMatrixX3f points(static_cast<Eigen::Index>(target.members.size()), 3);
        for (std::size_t i = 0; i < target.members.size(); ++i)
            points.row(static_cast<Eigen::Index>(i)) = at(target.members[i]);
        const KdTree tree(points);
        for (const Group& query : queries) {
            std::vector<std::size_t> open;  // the queries not yet known to cross
            for (std::size_t t : query.members)
                if (!crossing[t - first]) open.push_back(t);
            if (open.empty()) continue;
            RowMatrixX3f from(static_cast<Eigen::Index>(open.size()), 3);
            for (std::size_t i = 0; i < open.size(); ++i) from.row(static_cast<Eigen::Index>(i)) = at(open[i]);
            const Neighborhoods near =
                tree.radius(from, static_cast<float>((query.largest + target.largest) * (1 + 1e-5) + 2 * rounding));
            for (std::size_t i = 0; i < open.size(); ++i) {
                const std::size_t t = open[i];
                for (int64_t j = near.begin(i); j < near.end(i) && !crossing[t - first]; ++j) {
                    const std::size_t o =
                        target.members[static_cast<std::size_t>(near.indices[static_cast<std::size_t>(j)])];
                    if (o != t && (centre[t] - centre[o]).norm() <= (radius[t] + radius[o]) * (1 + 1e-5) + 1e-12 &&
                        crosses(t, o))
                        crossing[t - first] = 1;
                }
            }
        }
    }
    return crossing;
}

}  // namespace mend
