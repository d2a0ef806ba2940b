#include "mend/detail/detail_texture.h"

#include "mend/geometry/local_quadric.h"
#include "mend/geometry/point_map.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace mend {
namespace {

// Neighbours of the small quadric whose mean curvature feeds w_h (the feature scale; the
// normals' k, so that one query serves both).
constexpr int kCurvatureK = 16;

/// Offsets of neighbours in the tangent frame of a point: (u, v, w).
void localCoordinates(const RowMatrixX3f& positions, const Eigen::Vector3d& origin, const TangentFrame& frame,
                      const PointIndex* neighbors, int count, std::vector<Eigen::Vector3d>& out) {
    out.resize(static_cast<std::size_t>(count));
    for (int j = 0; j < count; ++j)
        out[static_cast<std::size_t>(j)] = frame.local(positions.row(neighbors[j]).transpose().cast<double>() - origin);
}

double standardDeviation(const double* values, int count) {
    if (count < 2) return 0.0;
    double mean = 0.0;
    for (int j = 0; j < count; ++j) mean += values[j];
    mean /= count;
    double var = 0.0;
    for (int j = 0; j < count; ++j) var += (values[j] - mean) * (values[j] - mean);
    return std::sqrt(var / count);
}

// Queries are processed in blocks of this many, so that the wide neighbourhoods (baseK per
// query) are held for one block only; the narrow ones (k) are kept for the second pass.
constexpr std::size_t kQueryBlock = 16384;

/// What both passes of computeDetailTexture read: the cloud, the query points (query i is point
/// queries[i]) and their options.
struct TextureInputs {
    const RowMatrixX3f& positions;
    const RowMatrixX3f& normals;
    const std::vector<PointIndex>& queries;
    const DetailTextureOptions& options;
    PointMap queryOf;  ///< per point of the cloud: its query, or -1

    Eigen::Vector3d normal(std::size_t i) const { return normals.row(queries[i]).transpose().cast<double>(); }
    Eigen::Vector3d position(std::size_t i) const { return positions.row(queries[i]).transpose().cast<double>(); }
};

/// The k-neighbours of the queries that are not queries themselves, with their curvature (the
/// same small quadric as a query's), so that a query's value never depends on which other
/// points are queried with it.
struct QueryRing {
    std::vector<PointIndex> points;
    PointMap of;  ///< per point of the cloud: its entry in points, or -1
    std::vector<float> curvature;
};

/// The neighbours among `ids` (nearest first) that face the way of `point`'s normal, in its
/// tangent frame, into `local` (the far side of a thin part, within the base fit's neighbours,
/// would put a fit between the sheets). Returns how many; 0 where the point has no normal.
int sameSheetNeighbours(const RowMatrixX3f& positions, const RowMatrixX3f& normals, PointIndex point,
                        const PointIndex* ids, int neighborCount, std::vector<Eigen::Vector3d>& local,
                        std::vector<PointIndex>& sameSheet) {
    const Eigen::Vector3d normal = normals.row(point).transpose().cast<double>();
    if (normal.squaredNorm() < 1e-12) return 0;
    sameSheet.clear();
    for (int j = 0; j < neighborCount; ++j)
        if (normals.row(ids[j]).cast<double>().dot(normal) >= 0.0) sameSheet.push_back(ids[j]);
    const int count = static_cast<int>(sameSheet.size());
    localCoordinates(positions, positions.row(point).transpose().cast<double>(), tangentFrame(normal.normalized()),
                     sameSheet.data(), count, local);
    return count;
}

/// Mean curvature of the small quadric over the first kCurvatureK of `count` same-sheet
/// neighbours (0 where it cannot be fitted): what w_h compares.
float smallCurvature(const std::vector<Eigen::Vector3d>& local, int count) {
    const auto small = fitLocalQuadric(local.data(), std::min(count, kCurvatureK), true);
    return small ? static_cast<float>(small->meanCurvature()) : 0.0f;
}

/// Pass 1 at query i: the small quadric's mean curvature and the wide base quadric (its height
/// at the point is the relief), both fitted to the neighbours that face the point's way.
/// `ids`: its `neighborCount` neighbours, nearest first, the point itself among them.
void fitQuadrics(const TextureInputs& in, std::size_t i, const PointIndex* ids, int neighborCount,
                 std::vector<Eigen::Vector3d>& local, std::vector<PointIndex>& sameSheet, DetailTexture& result,
                 HeightQuadric& base) {
    const int count =
        sameSheetNeighbours(in.positions, in.normals, in.queries[i], ids, neighborCount, local, sameSheet);
    if (count == 0) return;
    result.meanCurvature[i] = smallCurvature(local, count);
    if (const auto wide = fitLocalQuadric(local.data(), std::min(count, in.options.baseK), false)) {
        base = *wide;
        result.relief[i] = static_cast<float>(-wide->F);  // the point sits at the origin
    }
}

/// Pass 2 at query i: eq. 2 and the same weighted mean taken over the base surface; the detail
/// is their difference with the sign flipped (c_paper is the move that would smooth p_i,
/// negative on a bump). Trilateral weights: w_c of the distance (sigma_c = r / 2, r the radius
/// of the sphere enclosing the neighbours), w_s of the normal offset (sigma_s their spread),
/// w_h of the curvature difference (sigma_k their spread), growing from 1 towards 2: the
/// paper's stated intent, its printed formula being garbled. `ids`: its `count` (at most k)
/// nearest neighbours, each a query or in the ring.
float detailAt(const TextureInputs& in, const QueryRing& ring, std::size_t i, const PointIndex* ids, int count,
               const DetailTexture& pass1, const HeightQuadric& base, std::vector<Eigen::Vector3d>& local,
               std::vector<double>& offsets, std::vector<double>& curvatures) {
    const Eigen::Vector3d normal = in.normal(i);
    if (normal.squaredNorm() < 1e-12) return 0.0f;
    if (count < 1) return 0.0f;
    localCoordinates(in.positions, in.position(i), tangentFrame(normal.normalized()), ids, count, local);
    offsets.resize(static_cast<std::size_t>(count));
    curvatures.resize(static_cast<std::size_t>(count));
    double enclosing = 0.0;
    for (int j = 0; j < count; ++j) {
        const Eigen::Vector3d& q = local[static_cast<std::size_t>(j)];
        offsets[static_cast<std::size_t>(j)] = q.z();
        enclosing = std::max(enclosing, q.squaredNorm());
        const int32_t other = in.queryOf.find(ids[j]);
        curvatures[static_cast<std::size_t>(j)] = other >= 0
                                                      ? pass1.meanCurvature[static_cast<std::size_t>(other)]
                                                      : ring.curvature[static_cast<std::size_t>(ring.of.find(ids[j]))];
    }
    const double sigmaC = 0.5 * std::sqrt(enclosing);
    const double sigmaS = standardDeviation(offsets.data(), count);
    const double sigmaK = standardDeviation(curvatures.data(), count);
    const double ownCurvature = pass1.meanCurvature[i];
    double weightSum = 0.0, offsetSum = 0.0, baseSum = 0.0;
    for (int j = 0; j < count; ++j) {
        const Eigen::Vector3d& q = local[static_cast<std::size_t>(j)];
        double w = 1.0;
        if (in.options.op == DetailOperator::Trilateral) {
            w = sigmaC > 0.0 ? std::exp(-q.squaredNorm() / (2.0 * sigmaC * sigmaC)) : 1.0;
            if (sigmaS > 0.0) w *= std::exp(-q.z() * q.z() / (2.0 * sigmaS * sigmaS));
            if (sigmaK > 0.0) {
                const double dk = curvatures[static_cast<std::size_t>(j)] - ownCurvature;
                w *= 2.0 - std::exp(-dk * dk / (2.0 * sigmaK * sigmaK));
            }
        }
        weightSum += w;
        offsetSum += w * q.z();
        baseSum += w * (base.height(q.x(), q.y()) - base.F);
    }
    if (weightSum <= 0.0) return 0.0f;
    return static_cast<float>(-(offsetSum / weightSum - baseSum / weightSum));
}

/// The ring of the queries (their k-neighbours that are not queries) and its curvatures, each
/// from the same `wide` nearest neighbours a query's pass 1 reads.
QueryRing queryRing(const TextureInputs& in, const KdTree& tree, int wide, const std::vector<PointIndex>& narrow,
                    const std::vector<int>& narrowCount) {
    QueryRing ring;
    const std::size_t n = in.queries.size(), k = static_cast<std::size_t>(in.options.k);
    for (std::size_t i = 0; i < n; ++i)
        for (int j = 0; j < narrowCount[i]; ++j) {
            const PointIndex p = narrow[i * k + static_cast<std::size_t>(j)];
            if (in.queryOf.find(p) < 0) ring.points.push_back(p);
        }
    std::sort(ring.points.begin(), ring.points.end());
    ring.points.erase(std::unique(ring.points.begin(), ring.points.end()), ring.points.end());
    ring.of = PointMap(ring.points, static_cast<std::size_t>(in.positions.rows()));
    ring.curvature.assign(ring.points.size(), 0.0f);
    for (std::size_t first = 0; first < ring.points.size(); first += kQueryBlock) {
        const std::size_t blockSize = std::min(kQueryBlock, ring.points.size() - first);
        RowMatrixX3f at(static_cast<Eigen::Index>(blockSize), 3);
        for (std::size_t b = 0; b < blockSize; ++b)
            at.row(static_cast<Eigen::Index>(b)) = in.positions.row(ring.points[first + b]);
        const Neighborhoods neighbors = tree.knn(at, wide);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blockSize, 256), [&](const auto& range) {
            std::vector<Eigen::Vector3d> local;
            std::vector<PointIndex> sameSheet;
            for (std::size_t b = range.begin(); b != range.end(); ++b) {
                const PointIndex* ids = &neighbors.indices[static_cast<std::size_t>(neighbors.begin(b))];
                const int count = sameSheetNeighbours(in.positions, in.normals, ring.points[first + b], ids,
                                                      static_cast<int>(neighbors.count(b)), local, sameSheet);
                if (count > 0) ring.curvature[first + b] = smallCurvature(local, count);
            }
        });
    }
    return ring;
}

}  // namespace

DetailTexture computeDetailTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const KdTree& tree,
                                   const std::vector<PointIndex>& queryPoints, const DetailTextureOptions& options,
                                   Interrupter* interrupter) {
    StageScope stage(interrupter, "detail texture");
    const Eigen::Index total = positions.rows();
    if (normals.rows() != total || static_cast<Eigen::Index>(tree.size()) != total)
        throw InputError("computeDetailTexture: positions, normals and tree differ in count");
    if (options.k < 3 || options.baseK < 6)
        throw InputError("computeDetailTexture: k >= 3 and baseK >= 6 are required");
    std::vector<PointIndex> queries = queryPoints;
    if (queries.empty()) {
        queries.resize(static_cast<std::size_t>(total));
        for (Eigen::Index i = 0; i < total; ++i) queries[static_cast<std::size_t>(i)] = static_cast<PointIndex>(i);
    }
    const std::size_t n = queries.size();
    DetailTexture result;
    result.detail.assign(n, 0.0f);
    result.relief.assign(n, 0.0f);
    result.meanCurvature.assign(n, 0.0f);
    if (n == 0 || total < 7) return result;

    RowMatrixX3f queryPositions(static_cast<Eigen::Index>(n), 3);
    for (std::size_t i = 0; i < n; ++i) {
        if (queries[i] < 0 || queries[i] >= total) throw InputError("computeDetailTexture: query index out of range");
        queryPositions.row(static_cast<Eigen::Index>(i)) = positions.row(queries[i]);
    }
    // One kNN query serves all three neighbourhoods (neighbours come nearest first). The point
    // itself is one of its k neighbours (distance 0, weight 1), like the centre pixel of a
    // bilateral filter: it damps c by about a seventh.
    TextureInputs in{positions, normals, queries, options, PointMap(queries, static_cast<std::size_t>(total))};
    const int wide = std::max({options.k, kCurvatureK, options.baseK});
    const std::size_t k = static_cast<std::size_t>(options.k);
    std::vector<PointIndex> narrow(n * k);  // per query its k nearest (pass 2)
    std::vector<int> narrowCount(n, 0);
    std::vector<HeightQuadric> base(n);
    for (std::size_t first = 0; first < n; first += kQueryBlock) {
        const std::size_t blockSize = std::min(kQueryBlock, n - first);
        const Neighborhoods neighbors = tree.knn(
            queryPositions.middleRows(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(blockSize)), wide);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blockSize, 256), [&](const auto& range) {
            std::vector<Eigen::Vector3d> local;
            std::vector<PointIndex> sameSheet;
            for (std::size_t b = range.begin(); b != range.end(); ++b) {
                const std::size_t i = first + b;
                const PointIndex* ids = &neighbors.indices[static_cast<std::size_t>(neighbors.begin(b))];
                const int count = static_cast<int>(neighbors.count(b));
                fitQuadrics(in, i, ids, count, local, sameSheet, result, base[i]);
                narrowCount[i] = std::min(count, options.k);
                std::copy(ids, ids + narrowCount[i], narrow.begin() + static_cast<std::ptrdiff_t>(i * k));
            }
        });
        throwIfInterrupted(interrupter, static_cast<int>(10 + 50 * (first + blockSize) / n));
    }
    const QueryRing ring = queryRing(in, tree, wide, narrow, narrowCount);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
        std::vector<Eigen::Vector3d> local;
        std::vector<double> offsets, curvatures;
        for (std::size_t i = range.begin(); i != range.end(); ++i)
            result.detail[i] =
                detailAt(in, ring, i, &narrow[i * k], narrowCount[i], result, base[i], local, offsets, curvatures);
    });
    throwIfInterrupted(interrupter, 100);
    return result;
}

}  // namespace mend
