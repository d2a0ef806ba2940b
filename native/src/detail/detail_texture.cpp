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

/// Pass 1 at query i: the small quadric's mean curvature and the wide base quadric (its height
/// at the point is the relief), both fitted to the neighbours that face the point's way (the far
/// side of a thin part, within the base fit's neighbours, would put the fit between the sheets).
/// `ids`: its `neighborCount` neighbours, nearest first, the point itself among them.
void fitQuadrics(const TextureInputs& in, std::size_t i, const PointIndex* ids, int neighborCount,
                 std::vector<Eigen::Vector3d>& local, std::vector<PointIndex>& sameSheet, DetailTexture& result,
                 HeightQuadric& base) {
    const Eigen::Vector3d normal = in.normal(i);
    if (normal.squaredNorm() < 1e-12) return;
    sameSheet.clear();
    for (int j = 0; j < neighborCount; ++j)
        if (in.normals.row(ids[j]).cast<double>().dot(normal) >= 0.0) sameSheet.push_back(ids[j]);
    const int count = static_cast<int>(sameSheet.size());
    localCoordinates(in.positions, in.position(i), tangentFrame(normal.normalized()), sameSheet.data(), count, local);
    if (const auto small = fitLocalQuadric(local.data(), std::min(count, kCurvatureK), true))
        result.meanCurvature[i] = static_cast<float>(small->meanCurvature());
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
/// paper's stated intent, its printed formula being garbled. Neighbours that are not queries
/// take the point's own curvature. `ids`: its `count` (at most k) nearest neighbours.
float detailAt(const TextureInputs& in, std::size_t i, const PointIndex* ids, int count, const DetailTexture& pass1,
               const HeightQuadric& base, std::vector<Eigen::Vector3d>& local, std::vector<double>& offsets,
               std::vector<double>& curvatures) {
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
        curvatures[static_cast<std::size_t>(j)] =
            other >= 0 ? pass1.meanCurvature[static_cast<std::size_t>(other)] : pass1.meanCurvature[i];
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
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
        std::vector<Eigen::Vector3d> local;
        std::vector<double> offsets, curvatures;
        for (std::size_t i = range.begin(); i != range.end(); ++i)
            result.detail[i] =
                detailAt(in, i, &narrow[i * k], narrowCount[i], result, base[i], local, offsets, curvatures);
    });
    throwIfInterrupted(interrupter, 100);
    return result;
}

}  // namespace mend
