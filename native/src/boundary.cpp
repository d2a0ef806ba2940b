#include "mend/boundary.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

namespace mend {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Eigenvalue ratio l1/l2 of the covariance of a uniformly sampled half disc: the variances are
// r^2/4 along the cut and r^2 (1/4 - 16/(9 pi^2)) across it.
constexpr double kHalfDiscRatio = (0.25 - 16.0 / (9.0 * kPi * kPi)) / 0.25;

// Points per kNN batch: bounds the memory of the neighbour lists (k+1 ints and floats per point)
// and sets how often the interrupter is asked.
constexpr Eigen::Index kBatch = 1 << 13;

float clamp01(double value) { return static_cast<float>(std::min(1.0, std::max(0.0, value))); }

/// Any unit vector perpendicular to the unit vector n (with n x u it spans the tangent plane).
Eigen::Vector3d perpendicular(const Eigen::Vector3d& n) {
    const Eigen::Vector3d axis = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    return n.cross(axis).normalized();
}

/// The normal of a PCA plane fit: used when a given normal is zero or not finite.
Eigen::Vector3d planeNormal(const RowMatrixX3f& points, const int32_t* neighbors, int count) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j = 0; j < count; ++j) mean += points.row(neighbors[j]).cast<double>().transpose();
    mean /= std::max(1, count);
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (int j = 0; j < count; ++j) {
        const Eigen::Vector3d d = points.row(neighbors[j]).cast<double>().transpose() - mean;
        covariance += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(covariance);
    return solver.eigenvectors().col(0);
}

struct PointMeasures {
    float probability = 0.0f;
    Eigen::Vector3f inward = Eigen::Vector3f::Zero();
    float sampleSpacing = 0.0f;
};

/// The three criteria of one point from its (self-excluded) neighbours.
PointMeasures measurePoint(const RowMatrixX3f& points, Eigen::Index index, Eigen::Vector3d normal,
                           const int32_t* neighbors, int count, const BoundaryOptions& options,
                           double weightSum) {
    PointMeasures result;
    if (count < 3) return result;
    if (!(normal.squaredNorm() > 1e-12) || !normal.allFinite()) normal = planeNormal(points, neighbors, count);
    normal.normalize();
    const Eigen::Vector3d u = perpendicular(normal);
    const Eigen::Vector3d v = normal.cross(u);
    const Eigen::Vector3d p = points.row(index).cast<double>().transpose();

    std::array<double, 64> angleStorage;
    std::vector<double> angleHeap;
    double* angles = angleStorage.data();
    if (count > static_cast<int>(angleStorage.size())) {
        angleHeap.resize(count);
        angles = angleHeap.data();
    }
    int angleCount = 0;
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    double reach2 = 0.0;
    Eigen::Matrix2d second = Eigen::Matrix2d::Zero();  // sum of outer products, for the shape
    for (int j = 0; j < count; ++j) {
        const Eigen::Vector3d d = points.row(neighbors[j]).cast<double>().transpose() - p;
        const Eigen::Vector2d q(d.dot(u), d.dot(v));
        centroid += q;
        second += q * q.transpose();
        const double q2 = q.squaredNorm();
        reach2 = std::max(reach2, q2);
        // A neighbour on top of p (a duplicate) has no direction.
        if (q2 > 0.0) angles[angleCount++] = std::atan2(q.y(), q.x());
    }
    if (!(reach2 > 0.0)) return result;
    centroid /= count;
    const double reach = std::sqrt(reach2);

    // Angle criterion: the largest gap between angularly consecutive neighbours.
    double gap = 2.0 * kPi;
    if (angleCount >= 2) {
        std::sort(angles, angles + angleCount);
        gap = angles[0] + 2.0 * kPi - angles[angleCount - 1];
        for (int j = 1; j < angleCount; ++j) gap = std::max(gap, angles[j] - angles[j - 1]);
    }
    const double uniformGap = 2.0 * kPi / count;
    // The neighbours cover the disc of radius `reach` but for the empty sector of the gap: a
    // point on a straight border has half the area of an interior one for the same k.
    result.sampleSpacing = static_cast<float>(std::sqrt(0.5 * (2.0 * kPi - std::min(gap, 2.0 * kPi)) * reach2 / count));
    const float angleScore = clamp01((gap - uniformGap) / (kPi - uniformGap));

    // Half-disc criterion: the centroid of a half disc of radius r lies 4r/(3 pi) from its centre.
    const double offset = centroid.norm();
    const float halfDiscScore = clamp01(offset / (4.0 * reach / (3.0 * kPi)));

    // Shape criterion on the tangent-plane covariance (free of the surface's curvature).
    const Eigen::Matrix2d covariance = second / count - centroid * centroid.transpose();
    const double trace = covariance.trace();
    const double det = covariance.determinant();
    const double root = std::sqrt(std::max(0.0, 0.25 * trace * trace - det));
    const double large = 0.5 * trace + root, small = std::max(0.0, 0.5 * trace - root);
    float shapeScore = 0.0f;
    if (large > 0.0) {
        const double ratio = small / large;
        shapeScore = ratio >= kHalfDiscRatio ? clamp01((1.0 - ratio) / (1.0 - kHalfDiscRatio))
                                             : clamp01(ratio / kHalfDiscRatio);
    }

    result.probability = clamp01((options.angleWeight * angleScore + options.halfDiscWeight * halfDiscScore +
                                  options.shapeWeight * shapeScore) /
                                 weightSum);
    if (offset > 0.0) result.inward = ((centroid.x() * u + centroid.y() * v) / offset).cast<float>();
    return result;
}

/// The largest empty ball touching p (see missingSamples): its radius (infinity when no
/// neighbour bounds it) and unit direction from p to its centre, from the neighbours found
/// within some radius of p. Exact when 2 * radius does not exceed that search radius.
struct EmptyBall {
    double radius = std::numeric_limits<double>::infinity();
    /// Towards the ball's centre; for an open ball, the middle of the directions it may take
    /// (zero when unknown).
    Eigen::Vector3d direction = Eigen::Vector3d::Zero();
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< the tangent plane's
};

/// Cross product of 2-D vectors (a x b).
double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

/// The middle of the largest angular gap between the (inverted) neighbours, when it exceeds a
/// half turn: the directions an open ball may take lie around it. Zero otherwise.
Eigen::Vector2d openDirection(const std::vector<Eigen::Vector2d>& inverted, std::vector<double>& angles) {
    angles.clear();
    for (const Eigen::Vector2d& y : inverted) angles.push_back(std::atan2(y.y(), y.x()));
    if (angles.empty()) return Eigen::Vector2d::Zero();
    std::sort(angles.begin(), angles.end());
    double gap = angles.front() + 2.0 * kPi - angles.back(), after = angles.back();
    for (std::size_t j = 1; j < angles.size(); ++j)
        if (angles[j] - angles[j - 1] > gap) gap = angles[j] - angles[j - 1], after = angles[j - 1];
    if (!(gap > kPi)) return Eigen::Vector2d::Zero();
    const double middle = after + 0.5 * gap;
    return Eigen::Vector2d(std::cos(middle), std::sin(middle));
}

/// Scratch space of largestEmptyBall, reused across the points of one thread.
struct BallScratch {
    std::vector<Eigen::Vector2d> inverted, hull;
    std::vector<int32_t> neighbours;
    std::vector<double> angles;
};

EmptyBall largestEmptyBall(const RowMatrixX3f& points, Eigen::Index index, Eigen::Vector3d normal,
                           const Neighborhoods& found, std::size_t query, BallScratch& scratch) {
    std::vector<Eigen::Vector2d>& inverted = scratch.inverted;
    EmptyBall ball;
    const int64_t begin = found.begin(query), end = found.end(query);
    if (!(normal.squaredNorm() > 1e-12) || !normal.allFinite()) {
        scratch.neighbours.assign(found.indices.begin() + begin, found.indices.begin() + end);
        if (scratch.neighbours.size() < 3) return ball;
        normal = planeNormal(points, scratch.neighbours.data(), static_cast<int>(scratch.neighbours.size()));
    }
    normal.normalize();
    ball.normal = normal;
    const Eigen::Vector3d u = perpendicular(normal), v = normal.cross(u);
    const Eigen::Vector3d p = points.row(index).cast<double>().transpose();
    inverted.clear();
    for (int64_t e = begin; e < end; ++e) {
        const Eigen::Vector3d x = points.row(found.indices[e]).cast<double>().transpose() - p;
        const double x2 = x.squaredNorm();
        if (!(x2 > 0.0)) continue;  // p itself (or a copy of it)
        inverted.emplace_back(x.dot(u) / x2, x.dot(v) / x2);
    }
    auto open = [&] {
        const Eigen::Vector2d d = openDirection(inverted, scratch.angles);
        ball.direction = d.x() * u + d.y() * v;
        return ball;
    };
    if (inverted.size() < 3) return open();
    // Convex hull (Andrew's monotone chain), counter-clockwise, collinear points dropped.
    std::sort(inverted.begin(), inverted.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
        return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
    });
    const std::size_t m = inverted.size();
    std::vector<Eigen::Vector2d>& hull = scratch.hull;
    hull.resize(2 * m);
    std::size_t h = 0;
    for (std::size_t i = 0; i < m; ++i) {
        while (h >= 2 && cross2(hull[h - 1] - hull[h - 2], inverted[i] - hull[h - 2]) <= 0.0) --h;
        hull[h++] = inverted[i];
    }
    for (std::size_t i = m - 1, lower = h + 1; i-- > 0;) {
        while (h >= lower && cross2(hull[h - 1] - hull[h - 2], inverted[i] - hull[h - 2]) <= 0.0) --h;
        hull[h++] = inverted[i];
    }
    --h;  // the last point repeats the first
    if (h < 3) return open();
    // Distance of the origin (p) to each edge's line, positive inside: the nearest edge is the
    // largest ball; an edge with the origin on or outside it leaves the ball open.
    double nearest = std::numeric_limits<double>::infinity();
    Eigen::Vector2d outward = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < h; ++i) {
        const Eigen::Vector2d& a = hull[i];
        const Eigen::Vector2d edge = hull[(i + 1) % h] - a;
        const double length = edge.norm();
        if (!(length > 0.0)) continue;
        const double distance = cross2(edge, -a) / length;
        if (!(distance > 0.0)) return open();
        if (distance < nearest) {
            nearest = distance;
            outward = Eigen::Vector2d(edge.y(), -edge.x()) / length;
        }
    }
    if (!std::isfinite(nearest)) return open();
    ball.radius = 0.5 / nearest;
    ball.direction = outward.x() * u + outward.y() * v;
    return ball;
}

}  // namespace

BoundaryField computeBoundaryField(const KdTree& tree, const RowMatrixX3f& normals,
                                   const BoundaryOptions& options, Interrupter* interrupter) {
    const RowMatrixX3f& points = tree.points();
    const Eigen::Index n = points.rows();
    if (options.k < 3) throw InputError("boundary: k must be at least 3");
    if (n < options.k + 1)
        throw InputError("boundary detection needs at least k + 1 = " + std::to_string(options.k + 1) +
                         " points, got " + std::to_string(n));
    if (normals.rows() != n)
        throw InputError("boundary: " + std::to_string(normals.rows()) + " normals for " + std::to_string(n) +
                         " points");
    const double weightSum = options.angleWeight + options.halfDiscWeight + options.shapeWeight;
    if (!(options.angleWeight >= 0 && options.halfDiscWeight >= 0 && options.shapeWeight >= 0 && weightSum > 0))
        throw InputError("boundary: criterion weights must be non-negative and not all zero");

    StageScope stage(interrupter, "boundary probability");
    BoundaryField field;
    field.probability.assign(static_cast<std::size_t>(n), 0.0f);
    field.inward.setZero(n, 3);
    field.nearestDistance.assign(static_cast<std::size_t>(n), 0.0f);
    field.neighbourhoodRadius.assign(static_cast<std::size_t>(n), 0.0f);
    field.sampleSpacing.assign(static_cast<std::size_t>(n), 0.0f);

    const int k = options.k;
    Neighborhoods found;  // reused by every batch
    for (Eigen::Index first = 0; first < n; first += kBatch) {
        throwIfInterrupted(interrupter, static_cast<int>(100 * first / n));
        const Eigen::Index count = std::min(kBatch, n - first);
        // k + 1 so that the point itself can be dropped (the tree's excludeSelf compares with
        // the batch-local index, so it is done here by global index).
        tree.knnInto(points.middleRows(first, count), k + 1, found);
        tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, count, 512), [&](const auto& range) {
            std::array<int32_t, 64> storage;
            std::vector<int32_t> heap;
            int32_t* others = storage.data();
            if (k + 1 > static_cast<int>(storage.size())) {
                heap.resize(k + 1);
                others = heap.data();
            }
            for (Eigen::Index local = range.begin(); local != range.end(); ++local) {
                const Eigen::Index index = first + local;
                const int64_t begin = found.begin(local), end = found.end(local);
                int otherCount = 0;
                float nearest2 = -1.0f, farthest2 = 0.0f;
                bool droppedSelf = false;
                for (int64_t e = begin; e < end; ++e) {
                    if (!droppedSelf && found.indices[e] == index) {
                        droppedSelf = true;
                        continue;
                    }
                    if (otherCount == k) break;
                    if (nearest2 < 0) nearest2 = found.distances2[e];
                    farthest2 = found.distances2[e];
                    others[otherCount++] = found.indices[e];
                }
                field.nearestDistance[index] = nearest2 > 0 ? std::sqrt(nearest2) : 0.0f;
                field.neighbourhoodRadius[index] = std::sqrt(farthest2);
                const PointMeasures measures = measurePoint(points, index, normals.row(index).cast<double>().transpose(),
                                                            others, otherCount, options, weightSum);
                field.probability[index] = measures.probability;
                field.inward.row(index) = measures.inward.transpose();
                field.sampleSpacing[index] = measures.sampleSpacing;
            }
        });
    }
    return field;
}

std::vector<float> missingSamples(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                                  const std::vector<int32_t>& which, const GapOptions& options) {
    const RowMatrixX3f& points = tree.points();
    if (field.neighbourhoodRadius.size() != tree.size() || normals.rows() != points.rows())
        throw InputError("gap evidence: the boundary field or the normals do not match the cloud");
    if (!(options.reach > 0.5 && options.surround > 1.0))
        throw InputError("gap evidence: reach must exceed 0.5 and surround 1");
    for (int32_t index : which)
        if (index < 0 || index >= points.rows()) throw InputError("gap evidence: point index out of range");
    constexpr float kInfinite = std::numeric_limits<float>::infinity();
    // Slightly more than the radii asked for, so that the neighbour at exactly that distance
    // (the k-th, whose distance set the radius) is found despite rounding.
    constexpr float kSearchMargin = 1.0001f;
    std::vector<float> missing(which.size(), 0.0f);

    for (std::size_t first = 0; first < which.size(); first += static_cast<std::size_t>(kBatch)) {
        const std::size_t count = std::min(static_cast<std::size_t>(kBatch), which.size() - first);
        RowMatrixX3f queries(static_cast<Eigen::Index>(count), 3);
        std::vector<float> radii(count), reach(count);
        for (std::size_t j = 0; j < count; ++j) {
            const int32_t index = which[first + j];
            queries.row(static_cast<Eigen::Index>(j)) = points.row(index);
            reach[j] = static_cast<float>(options.reach) * field.neighbourhoodRadius[index];
            radii[j] = kSearchMargin * field.neighbourhoodRadius[index];
        }
        std::vector<EmptyBall> balls(count);
        auto measure = [&](const Neighborhoods& found, const std::vector<std::size_t>& slots) {
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, slots.size(), 64), [&](const auto& range) {
                BallScratch scratch;
                for (std::size_t s = range.begin(); s != range.end(); ++s) {
                    const std::size_t j = slots[s];
                    const int32_t index = which[first + j];
                    balls[j] = largestEmptyBall(points, index, normals.row(index).cast<double>().transpose(), found, s,
                                                scratch);
                }
            });
        };
        // 1. The neighbourhood the boundary stage saw; exact for the small balls of the interior.
        std::vector<std::size_t> all(count);
        std::iota(all.begin(), all.end(), std::size_t(0));
        measure(tree.radius(queries, radii, false), all);
        // 2. Balls that may reach beyond it. Open ones are first probed in their middle
        // direction d: when the ball of radius `reach` touching p along d holds no sample, it is
        // open (a proof; one cheap query, nearly always empty on a scan's border).
        std::vector<uint8_t> proven(count, 0);
        {
            std::vector<std::size_t> probed;
            std::vector<float> probeRadii;
            RowMatrixX3f probes(static_cast<Eigen::Index>(count), 3);
            for (std::size_t j = 0; j < count; ++j) {
                if (!(reach[j] > 0.0f) || std::isfinite(balls[j].radius) || balls[j].direction.isZero()) continue;
                const Eigen::Vector3d centre = queries.row(static_cast<Eigen::Index>(j)).cast<double>().transpose() +
                                               static_cast<double>(reach[j]) * balls[j].direction;
                probes.row(static_cast<Eigen::Index>(probed.size())) = centre.cast<float>().transpose();
                probed.push_back(j);
                probeRadii.push_back(reach[j]);
            }
            probes.conservativeResize(static_cast<Eigen::Index>(probed.size()), 3);
            const Neighborhoods inside = tree.radius(probes, probeRadii, false);
            for (std::size_t q = 0; q < probed.size(); ++q) {
                const std::size_t j = probed[q];
                const int32_t self = which[first + j];
                bool empty = true;
                for (int64_t e = inside.begin(q); e < inside.end(q) && empty; ++e) {
                    const int32_t other = inside.indices[e];
                    // p itself lies on the ball's surface (and its copies, if any).
                    empty = other == self || points.row(other) == points.row(self);
                }
                proven[j] = empty;
            }
        }
        // The rest: everything within twice their radius (at most twice the reach), which holds
        // every sample that could lie in them.
        std::vector<std::size_t> wider;
        std::vector<float> widerRadii;
        for (std::size_t j = 0; j < count; ++j) {
            if (!(reach[j] > 0.0f) || proven[j]) continue;
            if (2.0 * balls[j].radius > radii[j]) {
                wider.push_back(j);
                widerRadii.push_back(kSearchMargin * static_cast<float>(std::min(2.0 * balls[j].radius, 2.0 * reach[j])));
            }
        }
        if (!wider.empty()) {
            RowMatrixX3f widerQueries(static_cast<Eigen::Index>(wider.size()), 3);
            for (std::size_t w = 0; w < wider.size(); ++w)
                widerQueries.row(static_cast<Eigen::Index>(w)) = queries.row(static_cast<Eigen::Index>(wider[w]));
            measure(tree.radius(widerQueries, widerRadii, false), wider);
        }

        // 3. The density around each bounded ball, from the sparser half of its shell.
        std::vector<std::size_t> bounded;
        std::vector<float> shellRadii;
        RowMatrixX3f centres(static_cast<Eigen::Index>(count), 3);
        for (std::size_t j = 0; j < count; ++j) {
            if (!(reach[j] > 0.0f)) continue;  // no neighbourhood (every neighbour a copy): no evidence
            if (balls[j].radius >= reach[j]) {
                missing[first + j] = kInfinite;
                continue;
            }
            const Eigen::Vector3d centre = queries.row(static_cast<Eigen::Index>(j)).cast<double>().transpose() +
                                           balls[j].radius * balls[j].direction;
            centres.row(static_cast<Eigen::Index>(bounded.size())) = centre.cast<float>().transpose();
            bounded.push_back(j);
            shellRadii.push_back(static_cast<float>(options.surround * balls[j].radius));
        }
        if (bounded.empty()) continue;
        centres.conservativeResize(static_cast<Eigen::Index>(bounded.size()), 3);
        const Neighborhoods shells = tree.radius(centres, shellRadii, false);
        // Half the shell's area, in ball areas: the sparser half's count over it is the count the
        // ball would have held.
        const double halfShellArea = 0.5 * (options.surround * options.surround - 1.0);
        tbb::parallel_for(std::size_t(0), bounded.size(), [&](std::size_t b) {
            const std::size_t j = bounded[b];
            const Eigen::Vector3d centre = centres.row(static_cast<Eigen::Index>(b)).cast<double>().transpose();
            const Eigen::Vector3d& normal = balls[j].normal;
            Eigen::Vector3d imbalance = Eigen::Vector3d::Zero();
            for (int64_t e = shells.begin(b); e < shells.end(b); ++e)
                imbalance += points.row(shells.indices[e]).cast<double>().transpose() - centre;
            imbalance -= imbalance.dot(normal) * normal;  // the surface's curvature is not an imbalance
            const Eigen::Vector3d split = imbalance.norm() > 1e-12 * balls[j].radius ? imbalance.normalized()
                                                                                    : balls[j].direction;
            std::size_t ahead = 0, behind = 0;
            for (int64_t e = shells.begin(b); e < shells.end(b); ++e) {
                const Eigen::Vector3d d = points.row(shells.indices[e]).cast<double>().transpose() - centre;
                (d.dot(split) >= 0.0 ? ahead : behind) += 1;
            }
            missing[first + j] = static_cast<float>(static_cast<double>(std::min(ahead, behind)) / halfShellArea);
        });
    }
    return missing;
}

std::vector<float> boundaryProbability(const KdTree& tree, const RowMatrixX3f& normals,
                                       const BoundaryOptions& options, Interrupter* interrupter) {
    return computeBoundaryField(tree, normals, options, interrupter).probability;
}

}  // namespace mend
