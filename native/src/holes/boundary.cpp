#include "mend/holes/boundary.h"

#include "mend/geometry/local_quadric.h"
#include "mend/geometry/principal_axes.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace mend {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Eigenvalue ratio l1/l2 of the covariance of a uniformly sampled half disc: the variances are
// r^2/4 along the cut and r^2 (1/4 - 16/(9 pi^2)) across it.
constexpr double kHalfDiscRatio = (0.25 - 16.0 / (9.0 * kPi * kPi)) / 0.25;

// Weights of the angle, half-disc and shape criteria (sum 1): the angle criterion is the most
// reliable alone (a gap is a gap whatever the density), the half disc separates the rim from
// the row just inside it, the shape criterion is the noisiest.
constexpr double kAngleWeight = 0.5, kHalfDiscWeight = 0.3, kShapeWeight = 0.2;

// Points at least this probable get the second look with their reverse neighbours: the strong
// candidates only (the bridges too cost more and change nothing; docs/decisions.md).
constexpr double kReverseFrom = 0.45;
// Reverse neighbours are looked for within this many of the point's own k-th neighbour
// distances: across a 10x density step the sparse points that see a dense-side point lie
// within 1-3 of them.
constexpr double kReverseReach = 3.0;
// The second look keeps the new measures only when they narrow the largest angular gap to
// under this fraction of it: across a density step the sparse side fills the dense side's
// half-plane gap, at a rim it can only trim the gap's edges (the hole has no points).
constexpr double kGapNarrowing = 0.75;
// Candidates per batch of the second look (small: a batch's radius is its widest point's).
constexpr std::size_t kReverseBatch = 512;

// A neighbour whose normal is more than 120 degrees from the point's faces away from it: a far
// sheet (the two sides of a thin part face opposite ways, cos -0.9 to -1). The two faces of an
// edge sharper than that already read as a rim without the far-sheet rule; those of a blunter
// one (a cube's, cos 0) are never dropped.
constexpr double kFarSheetCos = -0.5;

// Neighbours searched (in multiples of k) for the k on a point's own sheet where its far
// sheet is dropped (ownSheetNeighbors): a far sheet takes at most about half of them.
constexpr int kSheetSearch = 3;
// ... and within this many times the point's k-th neighbour distance: where a far sheet held
// half of the k, the own sheet's k lie within sqrt(2) of it.
constexpr double kSheetReach = 1.5;

// Points per kNN batch: bounds the memory of the neighbour lists (k+1 ints and floats per point)
// and sets how often the interrupter is asked.
constexpr Eigen::Index kBatch = 1 << 13;

float clamp01(double value) { return static_cast<float>(std::min(1.0, std::max(0.0, value))); }

/// The normal of a PCA plane fit: used when a given normal is zero or not finite.
Eigen::Vector3d planeNormal(const RowMatrixX3f& points, const PointIndex* neighbors, int count) {
    return principalAxes(points, neighbors, static_cast<std::size_t>(std::max(0, count))).axes.col(0);
}

/// The first k neighbours in a kNN(k + 1) list other than the point itself (dropped by
/// index: a coincident point may come first), written to `others`; returns how many. The
/// squared distances of the nearest and of the last one kept go to nearest2 and farthest2
/// (-1 and 0 when there is none).
int othersOf(const Neighborhoods& found, std::size_t query, PointIndex self, int k, PointIndex* others, float& nearest2,
             float& farthest2) {
    int count = 0;
    nearest2 = -1.0f;
    farthest2 = 0.0f;
    bool droppedSelf = false;
    for (int64_t e = found.begin(query); e < found.end(query); ++e) {
        if (!droppedSelf && found.indices[e] == self) {
            droppedSelf = true;
            continue;
        }
        if (count == k) break;
        if (nearest2 < 0) nearest2 = found.distances2[e];
        farthest2 = found.distances2[e];
        others[count++] = found.indices[e];
    }
    return count;
}

struct PointMeasures {
    float probability = 0.0f;
    Eigen::Vector3f inward = Eigen::Vector3f::Zero();
    double gap = 0.0;  ///< width of the largest angular gap between neighbours (radians)
};

/// The three criteria of one point from its (self-excluded) neighbours.
PointMeasures measurePoint(const RowMatrixX3f& points, Eigen::Index index, Eigen::Vector3d normal,
                           const PointIndex* neighbors, int count) {
    PointMeasures result;
    if (count < 3) return result;
    if (!(normal.squaredNorm() > 1e-12) || !normal.allFinite()) normal = planeNormal(points, neighbors, count);
    const TangentFrame frame = tangentFrame(normal.normalized());
    const Eigen::Vector3d& u = frame.u;
    const Eigen::Vector3d& v = frame.v;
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
    result.gap = gap;
    const double uniformGap = 2.0 * kPi / count;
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
        shapeScore =
            ratio >= kHalfDiscRatio ? clamp01((1.0 - ratio) / (1.0 - kHalfDiscRatio)) : clamp01(ratio / kHalfDiscRatio);
    }

    result.probability =
        clamp01(kAngleWeight * angleScore + kHalfDiscWeight * halfDiscScore + kShapeWeight * shapeScore);
    if (offset > 0.0) result.inward = ((centroid.x() * u + centroid.y() * v) / offset).cast<float>();
    return result;
}

/// Whether neighbour j faces away from a point of unit normal n: a far sheet's point.
bool facesAway(const RowMatrixX3f& normals, PointIndex j, const Eigen::Vector3d& n) {
    return normals.row(j).cast<double>().dot(n) < kFarSheetCos;
}

/// Whether a far sheet runs under the point among its neighbours: its own neighbours lie to one
/// side of it (as along a rim) and neighbours facing away lie both on that side and beyond the
/// point (in the tangent plane, at least a quarter of them each way). They are the far side of a
/// thin part (an ear, a blade, the wall across a slot) and would fill a rim's gap; the point is
/// then measured on its own sheet (ownSheetNeighbors). Facing neighbours beyond the point only
/// are the other face of a sharp edge (the surface goes on); on the own side only, the far sheet
/// at a thin part's edge (no gap to fill).
bool hasFarSheet(const RowMatrixX3f& points, const RowMatrixX3f& normals, Eigen::Index index,
                 const Eigen::Vector3d& normal, const PointIndex* neighbors, int count) {
    if (count < 4 || !(normal.squaredNorm() > 1e-12) || !normal.allFinite()) return false;
    const Eigen::Vector3d n = normal.normalized();
    const Eigen::Vector3d p = points.row(index).cast<double>().transpose();
    auto tangential = [&](PointIndex j) {
        const Eigen::Vector3d d = points.row(j).cast<double>().transpose() - p;
        return Eigen::Vector3d(d - d.dot(n) * n);
    };
    Eigen::Vector3d ownCentroid = Eigen::Vector3d::Zero();
    double reach = 0.0;
    int own = 0;
    for (int j = 0; j < count; ++j) {
        if (facesAway(normals, neighbors[j], n)) continue;
        const Eigen::Vector3d t = tangential(neighbors[j]);
        ownCentroid += t, ++own;
        reach = std::max(reach, t.norm());
    }
    if (own == count || own < 3) return false;
    ownCentroid /= own;
    // The own neighbours must lie to one side (a rim's half disc, whose centroid is 4 r / (3 pi)
    // from its centre; at least half that): round a thin rod they lie along it on both sides.
    if (!(ownCentroid.norm() >= 0.5 * 4.0 * reach / (3.0 * kPi))) return false;
    const Eigen::Vector3d side = ownCentroid.normalized();
    int under = 0, beyond = 0;
    for (int j = 0; j < count; ++j)
        if (facesAway(normals, neighbors[j], n)) (tangential(neighbors[j]).dot(side) > 0.0 ? under : beyond) += 1;
    const int least = std::max(1, (under + beyond) / 4);
    return under >= least && beyond >= least;
}

/// The k nearest neighbours of a point on its own sheet (none facing away), into `out`, among
/// its kSheetSearch k nearest and within kSheetReach times the distance of its k-th nearest
/// (`kth2`, squared): for a point with a far sheet (hasFarSheet), so that it is measured on
/// about as many neighbours as any other point, from as near. Returns their count.
int ownSheetNeighbors(const KdTree& tree, const RowMatrixX3f& normals, PointIndex index, const Eigen::Vector3d& normal,
                      int k, float kth2, std::vector<PointIndex>& out) {
    const Eigen::Vector3d n = normal.normalized();
    const Neighborhoods found = tree.knn(tree.points().row(index), kSheetSearch * k + 1);
    const double reach2 = kSheetReach * kSheetReach * double(kth2);
    out.clear();
    for (int64_t e = found.begin(0); e < found.end(0) && static_cast<int>(out.size()) < k; ++e) {
        const PointIndex j = found.indices[e];
        if (double(found.distances2[e]) > reach2) break;
        if (j != index && !facesAway(normals, j, n)) out.push_back(j);
    }
    return static_cast<int>(out.size());
}

/// The first look at rows[r] for every r: its k nearest others (kNN in batches of kBatch, the
/// batch's points measured in parallel) and measurePoint over them, handed to
/// visit(r, measures, nearest2, farthest2, otherCount). computeBoundaryField and
/// inwardDirections both measure through it, so a point measured again is measured alike.
template <class Visit>
void firstLook(const KdTree& tree, const RowMatrixX3f& normals, int k, const std::vector<PointIndex>& rows,
               Interrupter* interrupter, Visit&& visit) {
    const RowMatrixX3f& points = tree.points();
    RowMatrixX3f batch;
    for (std::size_t first = 0; first < rows.size(); first += static_cast<std::size_t>(kBatch)) {
        throwIfInterrupted(interrupter, static_cast<int>(100 * first / rows.size()));
        const std::size_t count = std::min(static_cast<std::size_t>(kBatch), rows.size() - first);
        batch.resize(static_cast<Eigen::Index>(count), 3);
        for (std::size_t local = 0; local < count; ++local)
            batch.row(static_cast<Eigen::Index>(local)) = points.row(rows[first + local]);
        // k + 1 so that the point itself can be dropped (by index: a coincident point may come first).
        const Neighborhoods found = tree.knn(batch, k + 1);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 512), [&](const auto& range) {
            std::array<PointIndex, 64> storage;
            std::vector<PointIndex> heap, sheet;
            PointIndex* others = storage.data();
            if (k + 1 > static_cast<int>(storage.size())) {
                heap.resize(static_cast<std::size_t>(k + 1));
                others = heap.data();
            }
            for (std::size_t local = range.begin(); local != range.end(); ++local) {
                const PointIndex index = rows[first + local];
                float nearest2 = -1.0f, farthest2 = 0.0f;
                const int otherCount = othersOf(found, local, index, k, others, nearest2, farthest2);
                const Eigen::Vector3d normal = normals.row(index).cast<double>().transpose();
                const PointIndex* measured = others;
                int measuredCount = otherCount;
                if (hasFarSheet(points, normals, index, normal, others, otherCount)) {
                    measuredCount = ownSheetNeighbors(tree, normals, index, normal, k, farthest2, sheet);
                    measured = sheet.data();
                }
                const PointMeasures measures = measurePoint(points, index, normal, measured, measuredCount);
                visit(first + local, measures, nearest2, farthest2, otherCount);
            }
        });
    }
}

/// The second look of refineWithReverseNeighbors: each likely boundary point measured again
/// with its reverse neighbours added; it takes the new measures when they narrow its largest
/// angular gap to under kGapNarrowing of it.
void addReverseNeighbors(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryOptions& options,
                         Interrupter* interrupter, BoundaryField& field) {
    const RowMatrixX3f& points = tree.points();
    const int k = options.k;
    const double kthPerSpacing = 1.0 / std::sqrt(kPi / k);  // densitySpacing back to the k-th distance
    std::vector<PointIndex> candidates;
    for (PointIndex row : tree.spatialOrder())
        if (field.probability[row] >= kReverseFrom) candidates.push_back(row);
    // The second look's directions, after those of an earlier call (which they replace).
    std::vector<std::pair<PointIndex, Eigen::Vector3f>> changed;
    SparseDirections& kept = field.remeasuredInward;
    for (std::size_t e = 0; e < kept.size(); ++e)
        changed.emplace_back(kept.points[e], kept.directions.row(static_cast<Eigen::Index>(e)).transpose());
    RowMatrixX3f batch;
    for (std::size_t first = 0; first < candidates.size(); first += kReverseBatch) {
        throwIfInterrupted(interrupter, static_cast<int>(100 * first / candidates.size()));
        const std::size_t count = std::min(kReverseBatch, candidates.size() - first);
        batch.resize(static_cast<Eigen::Index>(count), 3);
        double widest = 0.0;
        for (std::size_t local = 0; local < count; ++local) {
            batch.row(static_cast<Eigen::Index>(local)) = points.row(candidates[first + local]);
            widest = std::max(widest, kReverseReach * kthPerSpacing * field.densitySpacing[candidates[first + local]]);
        }
        // The first pass keeps no neighbour lists (memory): the candidates' are searched again.
        const Neighborhoods own = tree.knn(batch, k + 1);
        const Neighborhoods around = tree.radius(batch, static_cast<float>(widest));
        std::vector<Eigen::Vector3f> remeasured(count);
        std::vector<uint8_t> replaced(count, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 32), [&](const auto& range) {
            std::vector<PointIndex> others;
            for (std::size_t local = range.begin(); local != range.end(); ++local) {
                const uint32_t index = candidates[first + local];
                others.resize(static_cast<std::size_t>(k));
                float nearest2 = 0.0f, farthest2 = 0.0f;
                int ownCount =
                    othersOf(own, local, static_cast<PointIndex>(index), k, others.data(), nearest2, farthest2);
                // The first look's neighbours: on the point's own sheet where it has a far one.
                const Eigen::Vector3d normal = normals.row(index).cast<double>().transpose();
                const bool farSheet = hasFarSheet(points, normals, index, normal, others.data(), ownCount);
                if (farSheet) ownCount = ownSheetNeighbors(tree, normals, index, normal, k, farthest2, others);
                others.resize(static_cast<std::size_t>(ownCount));
                const Eigen::Vector3d unit = normal.normalized();
                const double reach = kReverseReach * kthPerSpacing * field.densitySpacing[index];
                for (int64_t e = around.begin(local); e < around.end(local); ++e) {
                    const PointIndex j = around.indices[e];
                    if (j == static_cast<PointIndex>(index)) continue;
                    const double d2 = around.distances2[e];
                    const double theirs = kthPerSpacing * field.densitySpacing[static_cast<std::size_t>(j)];
                    // j has the point among its k nearest (up to ties at its k-th distance).
                    if (d2 > reach * reach || d2 > theirs * theirs * (1.0 + 1e-6)) continue;
                    if (farSheet && facesAway(normals, j, unit)) continue;
                    if (std::find(others.begin(), others.begin() + ownCount, j) != others.begin() + ownCount) continue;
                    others.push_back(j);
                }
                if (static_cast<int>(others.size()) == ownCount) continue;
                const PointMeasures before = measurePoint(points, index, normal, others.data(), ownCount);
                const PointMeasures after =
                    measurePoint(points, index, normal, others.data(), static_cast<int>(others.size()));
                if (after.gap < kGapNarrowing * before.gap) {
                    field.probability[index] = after.probability;
                    remeasured[local] = after.inward;
                    replaced[local] = 1;
                }
            }
        });
        for (std::size_t local = 0; local < count; ++local)
            if (replaced[local]) changed.emplace_back(candidates[first + local], remeasured[local]);
    }
    // Sorted by point, a later measure replacing an earlier one of the same point.
    std::stable_sort(changed.begin(), changed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    kept.points.clear();
    std::vector<Eigen::Vector3f> directions;
    for (std::size_t e = 0; e < changed.size(); ++e) {
        if (e + 1 < changed.size() && changed[e + 1].first == changed[e].first) continue;
        kept.points.push_back(changed[e].first);
        directions.push_back(changed[e].second);
    }
    kept.directions.resize(static_cast<Eigen::Index>(directions.size()), 3);
    for (std::size_t e = 0; e < directions.size(); ++e)
        kept.directions.row(static_cast<Eigen::Index>(e)) = directions[e].transpose();
}

}  // namespace

BoundaryField computeBoundaryField(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryOptions& options,
                                   Interrupter* interrupter) {
    const RowMatrixX3f& points = tree.points();
    const Eigen::Index n = points.rows();
    if (options.k < 3) throw InputError("boundary: k must be at least 3");
    if (n < options.k + 1)
        throw InputError("boundary detection needs at least k + 1 = " + std::to_string(options.k + 1) +
                         " points, got " + std::to_string(n));
    if (normals.rows() != n)
        throw InputError("boundary: " + std::to_string(normals.rows()) + " normals for " + std::to_string(n) +
                         " points");

    StageScope stage(interrupter, "boundary probability");
    BoundaryField field;
    field.k = options.k;
    field.probability.assign(static_cast<std::size_t>(n), 0.0f);
    field.nearestDistance.assign(static_cast<std::size_t>(n), 0.0f);
    field.densitySpacing.assign(static_cast<std::size_t>(n), 0.0f);

    // In the tree's spatial order, so that a batch's searches share cache lines even when the
    // cloud's own order is random.
    const std::vector<PointIndex>& order = tree.spatialOrder();
    firstLook(tree, normals, options.k, order, interrupter,
              [&](std::size_t r, const PointMeasures& measures, float nearest2, float farthest2, int otherCount) {
                  const std::size_t index = static_cast<std::size_t>(order[r]);
                  field.nearestDistance[index] = nearest2 > 0 ? std::sqrt(nearest2) : 0.0f;
                  field.densitySpacing[index] = densitySpacing(std::sqrt(farthest2), std::max(1, otherCount));
                  field.probability[index] = measures.probability;
              });
    return field;
}

void refineWithReverseNeighbors(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryOptions& options,
                                BoundaryField& field, Interrupter* interrupter) {
    if (field.probability.size() != tree.size() || field.densitySpacing.size() != tree.size() ||
        normals.rows() != static_cast<Eigen::Index>(tree.size()) || field.k != options.k)
        throw InputError("boundary: the field, its k or the normals do not match the cloud");
    StageScope stage(interrupter, "boundary probability, reverse neighbours");
    addReverseNeighbors(tree, normals, options, interrupter, field);
}

RowMatrixX3f inwardDirections(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryField& field,
                              const std::vector<PointIndex>& points) {
    const RowMatrixX3f& cloud = tree.points();
    const int k = field.k;
    if (normals.rows() != cloud.rows() || field.probability.size() != tree.size() || k < 3)
        throw InputError("boundary: the field or the normals do not match the cloud");
    for (const PointIndex index : points)
        if (index < 0 || static_cast<std::size_t>(index) >= tree.size())
            throw InputError("boundary: point index " + std::to_string(index) + " out of range");
    RowMatrixX3f inward = RowMatrixX3f::Zero(static_cast<Eigen::Index>(points.size()), 3);
    firstLook(tree, normals, k, points, nullptr, [&](std::size_t r, const PointMeasures& measures, float, float, int) {
        const Eigen::Index entry = field.remeasuredInward.find(points[r]);
        if (entry >= 0) inward.row(static_cast<Eigen::Index>(r)) = field.remeasuredInward.directions.row(entry);
        else inward.row(static_cast<Eigen::Index>(r)) = measures.inward.transpose();
    });
    return inward;
}

std::vector<float> boundaryProbability(const KdTree& tree, const RowMatrixX3f& normals, const BoundaryOptions& options,
                                       Interrupter* interrupter) {
    BoundaryField field = computeBoundaryField(tree, normals, options, interrupter);
    refineWithReverseNeighbors(tree, normals, options, field, interrupter);
    return field.probability;
}

}  // namespace mend
