#include "mend/smooth/influence_region.h"

#include "mend/geometry/principal_axes.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <deque>

namespace mend {
namespace {

// Weights of the rim's roughness E' and bending k' in the offset R (the paper's alpha and
// beta, alpha + beta = 1), and how many spacings R grows per unit of their mix.
constexpr double kAlpha = 0.5, kBeta = 0.5, kRoughnessGain = 4.0;
// R in spacings is clamped to this range: a rim so rough that R would swallow the model is
// still bounded.
constexpr double kMinOffset = 3.0, kMaxOffset = 30.0;
// The turning angle at knot i is taken between the chords to the knots this many before and
// after it: stride 1 would measure the sampling's zig-zag (a traced rim of a jittered scan
// turns ~30 degrees per knot) rather than the rim's shape.
constexpr int kCurvatureStride = 3;
// Neighbours per point of the graph the region grows along from the rim.
constexpr int kGraphK = 10;
// Graph edges longer than this many spacings are not followed (they jump gaps).
constexpr double kMaxEdge = 3.0;
// Graph edges between points whose normals agree less than this cosine are not followed: the
// two sheets of a thin object face opposite ways, so the region stays on the rim's side.
constexpr double kMinNormalCos = 0.3;
// Points whose normal turns more than 90 degrees from the rim's (mean) normal face away from
// the hole: the far side of a thin part such as an ear, reached around its edge.
constexpr double kMinRimNormalCos = 0.0;
// The rim is one-sided when its mean unit normal is at least this long; below, its normals
// spread over more than a hemisphere (a cut across the tip of an ear) and each point is tested
// against the rim point its growth started from.
constexpr double kOneSidedRim = 0.5;

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

/// Andrew's monotone chain; returns the hull counter-clockwise without repeating the first point.
std::vector<Eigen::Vector2d> convexHull(std::vector<Eigen::Vector2d> points) {
    std::sort(points.begin(), points.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
        return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
    });
    if (points.size() < 3) return points;
    std::vector<Eigen::Vector2d> hull(2 * points.size());
    std::size_t size = 0;
    for (const auto& p : points) {  // lower chain
        while (size >= 2 && cross2(hull[size - 1] - hull[size - 2], p - hull[size - 2]) <= 0) --size;
        hull[size++] = p;
    }
    const std::size_t lower = size + 1;
    for (auto it = points.rbegin() + 1; it != points.rend(); ++it) {  // upper chain
        while (size >= lower && cross2(hull[size - 1] - hull[size - 2], *it - hull[size - 2]) <= 0) --size;
        hull[size++] = *it;
    }
    hull.resize(size - 1);
    return hull;
}

double segmentDistance(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
    const Eigen::Vector2d ab = b - a;
    const double length2 = ab.squaredNorm();
    const double t = length2 > 0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
    return (a + t * ab - p).norm();
}

}  // namespace

double signedDistanceToConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& point) {
    if (hull.empty()) return std::numeric_limits<double>::infinity();
    if (hull.size() == 1) return (hull[0] - point).norm();
    bool inside = hull.size() >= 3;
    double distance = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < hull.size(); ++i) {
        const Eigen::Vector2d& a = hull[i];
        const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
        if (cross2(b - a, point - a) < 0) inside = false;
        distance = std::min(distance, segmentDistance(a, b, point));
    }
    return inside ? -distance : distance;
}

bool insidePolygon(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& point) {
    bool inside = false;
    for (std::size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
        const Eigen::Vector2d& a = polygon[i];
        const Eigen::Vector2d& b = polygon[j];
        if ((a.y() > point.y()) != (b.y() > point.y()) &&
            point.x() < (b.x() - a.x()) * (point.y() - a.y()) / (b.y() - a.y()) + a.x())
            inside = !inside;
    }
    return inside;
}

namespace {

/// The loop's point i (cyclic).
Eigen::Vector3d loopPoint(const RowMatrixX3f& points, const std::vector<PointIndex>& loop, std::size_t i) {
    return points.row(loop[i % loop.size()]).cast<double>().transpose();
}

/// Mean distance of the rim points to their nearest other point.
double rimSpacing(const KdTree& tree, const std::vector<PointIndex>& loop) {
    const std::size_t m = loop.size();
    RowMatrixX3f rim(static_cast<Eigen::Index>(m), 3);
    for (std::size_t i = 0; i < m; ++i) rim.row(static_cast<Eigen::Index>(i)) = tree.points().row(loop[i]);
    const Neighborhoods nearest = tree.knn(rim, 2);
    double sum = 0;
    for (std::size_t i = 0; i < m; ++i) sum += std::sqrt(nearest.distances2[nearest.end(i) - 1]);
    return sum / double(m);
}

/// Step 1: the reference plane by PCA of the loop, facing the way the rim's normals do (so that
/// "up" is the surface's outside). Returns the rim's mean unit normal when the rim is
/// one-sided, else zero.
Eigen::Vector3f referencePlane(const RowMatrixX3f& points, const RowMatrixX3f& normals, bool useNormals,
                               const std::vector<PointIndex>& loop, InfluenceRegion& region) {
    const PrincipalAxes pca = principalAxes(points, loop.data(), loop.size());
    Eigen::Vector3d normal = pca.axes.col(0);
    Eigen::Vector3f rimNormal = Eigen::Vector3f::Zero();
    if (useNormals) {
        Eigen::Vector3d meanNormal = Eigen::Vector3d::Zero();
        for (PointIndex index : loop) meanNormal += normals.row(index).cast<double>().transpose();
        if (meanNormal.dot(normal) < 0) normal = -normal;
        if (meanNormal.norm() >= kOneSidedRim * double(loop.size())) rimNormal = meanNormal.normalized().cast<float>();
    }
    region.origin = pca.mean;
    region.normal = normal;
    region.axisU = pca.axes.col(2);
    region.axisV = normal.cross(region.axisU);
    return rimNormal;
}

/// Step 2: E, the variance of the loop's distances to the plane, and k, the mean turning
/// angle per length of the loop as a curve (chords kCurvatureStride knots long).
void rimShape(const RowMatrixX3f& points, const std::vector<PointIndex>& loop, InfluenceRegion& region) {
    const std::size_t m = loop.size();
    double meanDistance = 0, meanSquare = 0;
    for (std::size_t i = 0; i < m; ++i) {
        const double d = (loopPoint(points, loop, i) - region.origin).dot(region.normal);
        meanDistance += d;
        meanSquare += d * d;
    }
    meanDistance /= double(m);
    region.variance = std::max(0.0, meanSquare / double(m) - meanDistance * meanDistance);
    double curvatureSum = 0;
    const std::size_t stride = std::clamp<std::size_t>(static_cast<std::size_t>(std::max(1, kCurvatureStride)), 1,
                                                       std::max<std::size_t>(1, m / 4));
    for (std::size_t i = 0; i < m; ++i) {
        const Eigen::Vector3d before = loopPoint(points, loop, i + m) - loopPoint(points, loop, i + m - stride);
        const Eigen::Vector3d after = loopPoint(points, loop, i + stride) - loopPoint(points, loop, i);
        const double lengths = 0.5 * (before.norm() + after.norm());
        if (before.norm() == 0 || after.norm() == 0 || lengths == 0) continue;
        const double cosine = std::clamp(before.dot(after) / (before.norm() * after.norm()), -1.0, 1.0);
        curvatureSum += std::acos(cosine) / lengths;
    }
    region.curvature = curvatureSum / double(m);
}

/// Step 3: R, the loop projected onto the plane and its convex hull; the candidates are the
/// points whose projection lies within R of the hull (in a ball that holds the hull's prism up
/// to as far off the plane as it is wide), the loop's own included. Sorted.
std::vector<PointIndex> hullCandidates(const KdTree& tree, const std::vector<PointIndex>& loop,
                                       const InfluenceOptions& options, InfluenceRegion& region) {
    const RowMatrixX3f& points = tree.points();
    const std::size_t m = loop.size();
    const double roughness = std::sqrt(region.variance) / region.spacing;  // E'
    const double bending = region.curvature * region.spacing;              // k'
    const double offsetSpacings = std::clamp(
        options.baseOffset + kRoughnessGain * (kAlpha * roughness + kBeta * bending), kMinOffset, kMaxOffset);
    region.offset = offsetSpacings * region.spacing;
    region.loop2d.resize(m);
    for (std::size_t i = 0; i < m; ++i) region.loop2d[i] = region.project(loopPoint(points, loop, i));
    region.hull2d = convexHull(region.loop2d);
    double hullRadius = 0;
    for (const auto& p : region.hull2d) hullRadius = std::max(hullRadius, p.norm());
    for (std::size_t i = 0; i < m; ++i)
        hullRadius = std::max(hullRadius, (loopPoint(points, loop, i) - region.origin).norm());
    const double ballRadius = (hullRadius + region.offset) * std::sqrt(2.0);
    RowMatrixX3f center(1, 3);
    center.row(0) = region.origin.cast<float>().transpose();
    const Neighborhoods ball = tree.radius(center, static_cast<float>(ballRadius));
    std::vector<PointIndex> candidates;
    candidates.reserve(static_cast<std::size_t>(ball.count(0)));
    for (int64_t j = ball.begin(0); j < ball.end(0); ++j) {
        const PointIndex index = ball.indices[j];
        if (signedDistanceToConvex(region.hull2d, region.project(points.row(index).cast<double>().transpose())) <=
            region.offset)
            candidates.push_back(index);
    }
    std::sort(candidates.begin(), candidates.end());
    for (PointIndex index : loop)
        if (!std::binary_search(candidates.begin(), candidates.end(), index))
            candidates.insert(std::lower_bound(candidates.begin(), candidates.end(), index), index);
    return candidates;
}

/// Step 4: the candidates reached from the loop through their kNN graph (edges shorter than
/// kMaxEdge spacings, between normals that agree, to points that face the rim's way). Each
/// reached point remembers the rim point its growth started from: on a rim that is not
/// one-sided "facing away" is judged against that rim point's normal instead of the mean.
std::vector<PointIndex> growFromRim(const RowMatrixX3f& points, const RowMatrixX3f& normals, bool useNormals,
                                    const std::vector<PointIndex>& loop, const std::vector<PointIndex>& candidates,
                                    const Eigen::Vector3f& rimNormal, double spacing) {
    RowMatrixX3f candidatePoints(static_cast<Eigen::Index>(candidates.size()), 3);
    for (std::size_t i = 0; i < candidates.size(); ++i)
        candidatePoints.row(static_cast<Eigen::Index>(i)) = points.row(candidates[i]);
    const KdTree candidateTree(candidatePoints);
    const Neighborhoods graph = candidateTree.knnSelf(kGraphK);
    const float maxEdge2 = static_cast<float>(std::pow(kMaxEdge * spacing, 2));
    std::vector<uint8_t> reached(candidates.size(), 0);
    std::vector<int32_t> source(candidates.size(), -1);
    std::deque<std::size_t> queue;
    for (PointIndex index : loop) {
        const std::size_t local = static_cast<std::size_t>(
            std::lower_bound(candidates.begin(), candidates.end(), index) - candidates.begin());
        if (!reached[local]) {
            reached[local] = 1;
            source[local] = index;
            queue.push_back(local);
        }
    }
    while (!queue.empty()) {
        const std::size_t current = queue.front();
        queue.pop_front();
        for (int64_t j = graph.begin(current); j < graph.end(current); ++j) {
            const std::size_t next = static_cast<std::size_t>(graph.indices[j]);
            if (reached[next] || graph.distances2[j] > maxEdge2) continue;
            if (useNormals) {
                if (normals.row(candidates[current]).dot(normals.row(candidates[next])) < kMinNormalCos) continue;
                const Eigen::RowVector3f facing = rimNormal.squaredNorm() > 0
                                                      ? Eigen::RowVector3f(rimNormal.transpose())
                                                      : normals.row(source[current]);
                if (normals.row(candidates[next]).dot(facing) < kMinRimNormalCos) continue;
            }
            reached[next] = 1;
            source[next] = source[current];
            queue.push_back(next);
        }
    }
    std::vector<PointIndex> region;
    for (std::size_t i = 0; i < candidates.size(); ++i)
        if (reached[i]) region.push_back(candidates[i]);
    return region;
}

}  // namespace

InfluenceRegion computeInfluenceRegion(const KdTree& tree, const RowMatrixX3f& normals,
                                       const std::vector<PointIndex>& loop, double spacing,
                                       const InfluenceOptions& options) {
    const RowMatrixX3f& points = tree.points();
    if (loop.size() < 3) throw InputError("influence region: a loop needs at least 3 points");
    for (PointIndex index : loop)
        if (index < 0 || index >= points.rows()) throw InputError("influence region: loop index out of range");
    const bool useNormals = normals.rows() == points.rows() && normals.rows() > 0;
    InfluenceRegion region;
    region.loop = loop;
    region.spacing = spacing > 0 ? spacing : rimSpacing(tree, loop);
    const Eigen::Vector3f rimNormal = referencePlane(points, normals, useNormals, loop, region);
    rimShape(points, loop, region);
    const std::vector<PointIndex> candidates = hullCandidates(tree, loop, options, region);
    region.points = growFromRim(points, normals, useNormals, loop, candidates, rimNormal, region.spacing);
    return region;
}

}  // namespace mend
