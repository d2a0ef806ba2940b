// Procedural clouds with a hole cut out, whose true surface, hole and rim are known, and the
// checks of a smooth patch against them; shared by the smooth completion tests.
#pragma once

#include "procedural.h"

#include "mend/geometry/spacing.h"
#include "mend/smooth/influence_region.h"
#include "mend/smooth/resample.h"
#include "mend/smooth/smooth_completion.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

namespace mend::testing {

/// A cloud with a hole cut out of it, and everything the checks need to know about it.
struct HoledCloud {
    RowMatrixX3f points;           ///< kept points
    RowMatrixX3f normals;          ///< their true normals
    RowMatrixX3f removed;          ///< the cut-out true points
    std::vector<int32_t> loop;     ///< rim: kept points within 1.5 spacings of the cut, by angle
    std::vector<int32_t> outline;  ///< a cleaner rim: one point per spacing of angle
    double spacing = 0;
};

/// Cuts the points for which `depth` > 0 (depth ~ distance inside the cut) and traces the rim
/// as the kept points with depth > -1.5 spacings, ordered by angle around `centre` in the plane
/// with normal `axis`.
inline HoledCloud cut(const RowMatrixX3f& all, const RowMatrixX3f& allNormals,
                      const std::function<double(const Eigen::Vector3d&)>& depth, const Eigen::Vector3d& center,
                      const Eigen::Vector3d& axis) {
    HoledCloud cloud;
    {
        const KdTree tree(all);
        cloud.spacing = meanSpacing(tree);
    }
    std::vector<Eigen::Index> kept, removed;
    for (Eigen::Index i = 0; i < all.rows(); ++i)
        (depth(all.row(i).cast<double>().transpose()) > 0 ? removed : kept).push_back(i);
    cloud.points.resize(static_cast<Eigen::Index>(kept.size()), 3);
    cloud.normals.resize(cloud.points.rows(), 3);
    for (std::size_t i = 0; i < kept.size(); ++i) {
        cloud.points.row(static_cast<Eigen::Index>(i)) = all.row(kept[i]);
        cloud.normals.row(static_cast<Eigen::Index>(i)) = allNormals.row(kept[i]);
    }
    cloud.removed.resize(static_cast<Eigen::Index>(removed.size()), 3);
    for (std::size_t i = 0; i < removed.size(); ++i)
        cloud.removed.row(static_cast<Eigen::Index>(i)) = all.row(removed[i]);
    const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
    std::vector<std::pair<double, int32_t>> rim;
    for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
        const Eigen::Vector3d p = cloud.points.row(i).cast<double>().transpose();
        if (depth(p) > -1.5 * cloud.spacing)
            rim.push_back({std::atan2((p - center).dot(v), (p - center).dot(u)), int32_t(i)});
    }
    std::sort(rim.begin(), rim.end());
    for (const auto& [angle, index] : rim) cloud.loop.push_back(index);
    // The outline: per angular bin about one spacing wide, the rim point nearest the cut.
    double meanRadius = 0;
    for (const auto& [angle, index] : rim) {
        const Eigen::Vector3d d = cloud.points.row(index).cast<double>().transpose() - center;
        meanRadius += (d - d.dot(axis) * axis).norm() / double(rim.size());
    }
    const int bins = std::max(16, int(std::lround(2 * M_PI * meanRadius / cloud.spacing)));
    std::vector<std::pair<double, int32_t>> best(bins, {-1e30, -1});
    for (const auto& [angle, index] : rim) {
        const int bin = std::clamp(int((angle + M_PI) / (2 * M_PI) * bins), 0, bins - 1);
        const double d = depth(cloud.points.row(index).cast<double>().transpose());
        if (d > best[bin].first) best[bin] = {d, index};
    }
    for (const auto& [d, index] : best)
        if (index >= 0) cloud.outline.push_back(index);
    return cloud;
}

/// Sphere of radius 1 (20k points) with the cap z > cos(angle) removed.
inline HoledCloud sphereWithCap(double angle, int n = 20000) {
    const RowMatrixX3f all = fibonacciSphere(n, 1.0f);
    RowMatrixX3f normals = all.rowwise().normalized();
    const double height = std::cos(angle);
    // Depth: the arc distance inside the cut circle (negative outside it).
    auto depth = [angle](const Eigen::Vector3d& p) {
        return angle - std::acos(std::clamp(p.z() / p.norm(), -1.0, 1.0));
    };
    return cut(all, normals, depth, Eigen::Vector3d(0, 0, height), Eigen::Vector3d::UnitZ());
}

/// A height field z = height(x, y) sampled on a jittered 100 x 100 grid of spacing 1, centred at
/// the origin, with true normals.
inline void heightField(const std::function<double(double, double)>& height, RowMatrixX3f& points,
                        RowMatrixX3f& normals) {
    points = jitteredPlane(100, 1.0f, 0.25f, 7);
    points.col(0).array() -= 49.5f;
    points.col(1).array() -= 49.5f;
    normals.resize(points.rows(), 3);
    const double e = 1e-4;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        const double x = points(i, 0), y = points(i, 1);
        points(i, 2) = static_cast<float>(height(x, y));
        const double dx = (height(x + e, y) - height(x - e, y)) / (2 * e);
        const double dy = (height(x, y + e) - height(x, y - e)) / (2 * e);
        normals.row(i) = Eigen::Vector3d(-dx, -dy, 1).normalized().cast<float>().transpose();
    }
}

/// An elliptical hole of semi-axes a, b (in x, y) at the origin of a height field.
inline HoledCloud fieldWithHole(const std::function<double(double, double)>& height, double a, double b) {
    RowMatrixX3f points, normals;
    heightField(height, points, normals);
    // Depth: (1 - elliptical radius) times the smaller axis, roughly a distance in the plane.
    auto depth = [&](const Eigen::Vector3d& p) {
        return (1.0 - std::sqrt(std::pow(p.x() / a, 2) + std::pow(p.y() / b, 2))) * std::min(a, b);
    };
    return cut(points, normals, depth, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
}

struct PatchChecks {
    double coverage = 0;          ///< removed points with an added point within 2 spacings
    double densityRatio = 0;      ///< added / removed
    double minInputDistance = 0;  ///< in spacings
};

/// A flat cloud (z = 0, normals +z) with the points within `radius` of the origin cut out.
inline HoledCloud flatWithRoundHole(const RowMatrixX3f& all, double radius) {
    RowMatrixX3f normals = RowMatrixX3f::Zero(all.rows(), 3);
    normals.col(2).setOnes();
    return cut(
        all, normals, [radius](const Eigen::Vector3d& p) { return radius - std::hypot(p.x(), p.y()); },
        Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
}

inline PatchChecks check(const HoledCloud& cloud, const ResampledPatch& patch) {
    PatchChecks result;
    result.densityRatio = double(patch.points.rows()) / double(cloud.removed.rows());
    if (patch.points.rows() == 0) return result;
    const KdTree added(patch.points);
    const Neighborhoods nearestAdded = added.knn(cloud.removed, 1);
    int covered = 0;
    for (std::size_t i = 0; i < nearestAdded.size(); ++i)
        if (std::sqrt(nearestAdded.distances2[i]) <= 2.0 * cloud.spacing) ++covered;
    result.coverage = double(covered) / double(cloud.removed.rows());
    const KdTree input(cloud.points);
    const Neighborhoods nearestInput = input.knn(patch.points, 1);
    double closest = std::numeric_limits<double>::infinity();
    for (float d2 : nearestInput.distances2) closest = std::min(closest, std::sqrt(double(d2)));
    result.minInputDistance = closest / cloud.spacing;
    return result;
}

inline ResampledPatch fill(const HoledCloud& cloud, HolePatchStats* stats = nullptr,
                           const SmoothCompletionOptions& options = {}) {
    const KdTree tree(cloud.points);
    return completeHole(tree, cloud.normals, {0, cloud.loop, 0.0}, options, stats).patch;
}

/// A thin flattened ellipsoid x^2/9 + y^2/2.25 + z^2/0.09 = 1 (a tongue 6 long, 0.6 thick, like
/// an ear) with its tip x > 1.8 cut off: the rim runs round the thin part, its normals face up
/// on one side and down on the other, and the missing surface is a cap over both sides.
inline HoledCloud tongueWithoutItsTip(int n = 40000) {
    const Eigen::Array3f radii(3.0f, 1.5f, 0.3f);
    RowMatrixX3f all = fibonacciSphere(n, 1.0f);
    RowMatrixX3f normals(all.rows(), 3);
    for (Eigen::Index i = 0; i < all.rows(); ++i) {
        const Eigen::Array3f unit = all.row(i).transpose().array();
        all.row(i) = (unit * radii).matrix().transpose();
        normals.row(i) = (unit / radii).matrix().normalized().transpose();
    }
    return cut(
        all, normals, [](const Eigen::Vector3d& p) { return p.x() - 1.8; }, Eigen::Vector3d(1.8, 0, 0),
        Eigen::Vector3d::UnitX());
}

/// Distance of p from the tongue's surface, to first order (|F| / |grad F|).
inline double tongueDistance(const Eigen::Vector3d& p) {
    const Eigen::Vector3d inverse2(1.0 / 9.0, 1.0 / 2.25, 1.0 / 0.09);
    const double value = p.cwiseProduct(p).dot(inverse2) - 1.0;
    return std::abs(value) / (2.0 * p.cwiseProduct(inverse2)).norm();
}

}  // namespace mend::testing
