#include "mend/detail/detail_texture.h"

#include "mend/geometry/local_quadric.h"

#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace mend {
namespace {

// Neighbours of the small quadric whose mean curvature feeds w_h (the feature scale; the
// normals' k, so that one query serves both).
constexpr int kCurvatureK = 16;

/// Offsets of neighbours in the tangent frame of a point: (u, v, w).
void localCoordinates(const RowMatrixX3f& positions, const Eigen::Vector3d& origin, const TangentFrame& frame,
                      const int32_t* neighbors, int count, std::vector<Eigen::Vector3d>& out) {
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

}  // namespace

DetailTexture computeDetailTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const KdTree& tree,
                                   const std::vector<int32_t>& queryPoints, const DetailTextureOptions& options,
                                   Interrupter* interrupter) {
    StageScope stage(interrupter, "detail texture");
    const Eigen::Index total = positions.rows();
    if (normals.rows() != total || static_cast<Eigen::Index>(tree.size()) != total)
        throw InputError("computeDetailTexture: positions, normals and tree differ in count");
    if (options.k < 3 || options.baseK < 6) throw InputError("computeDetailTexture: k >= 3 and baseK >= 6 are required");
    std::vector<int32_t> queries = queryPoints;
    if (queries.empty()) {
        queries.resize(static_cast<std::size_t>(total));
        for (Eigen::Index i = 0; i < total; ++i) queries[static_cast<std::size_t>(i)] = static_cast<int32_t>(i);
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
    // One kNN query serves all three neighbourhoods (neighbours come nearest first).
    const int widest = std::max({options.k, kCurvatureK, options.baseK});
    // The point itself is one of its k neighbours (distance 0, weight 1), like the centre
    // pixel of a bilateral filter: it damps c by about a seventh. Measured against leaving it
    // out (eq. 2's N(p_i) read literally): the bumpy sphere's detail ratio at r = 0.05 falls
    // from 0.87 to 0.76 without it, and on the rippled plane relief on the patch no longer
    // beats relief on top. (Until session 5 this came from knn's excludeSelf, which drops the
    // neighbour whose index equals the query's row: for the pipeline's subsets, never the
    // point itself, and once in a while another point.)
    const Neighborhoods neighbors = tree.knn(queryPositions, widest);
    throwIfInterrupted(interrupter, 20);

    // Pass 1: the two quadrics per point (feature curvature, smooth base surface).
    std::vector<HeightQuadric> base(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
        std::vector<Eigen::Vector3d> local;
        std::vector<int32_t> sameSheet;
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            const Eigen::Vector3d normal = normals.row(queries[i]).transpose().cast<double>();
            if (normal.squaredNorm() < 1e-12) continue;
            // The far side of a thin part (an ear, within the 160 neighbours of the base fit)
            // faces the other way: a quadric fitted to both sheets lies between them.
            sameSheet.clear();
            for (int64_t j = neighbors.begin(i); j < neighbors.end(i); ++j)
                if (normals.row(neighbors.indices[j]).cast<double>().dot(normal) >= 0.0) sameSheet.push_back(neighbors.indices[j]);
            const int count = static_cast<int>(sameSheet.size());
            localCoordinates(positions, positions.row(queries[i]).transpose().cast<double>(), tangentFrame(normal.normalized()),
                             sameSheet.data(), count, local);
            if (const auto small = fitLocalQuadric(local.data(), std::min(count, kCurvatureK), true))
                result.meanCurvature[i] = static_cast<float>(small->meanCurvature());
            if (const auto wide = fitLocalQuadric(local.data(), std::min(count, options.baseK), false)) {
                base[i] = *wide;
                // The point sits at the origin: its height above the base surface is -F.
                result.relief[i] = static_cast<float>(-wide->F);
            }
        }
    });
    throwIfInterrupted(interrupter, 60);

    std::vector<int32_t> queryOf(static_cast<std::size_t>(total), -1);
    for (std::size_t i = 0; i < n; ++i) queryOf[static_cast<std::size_t>(queries[i])] = static_cast<int32_t>(i);

    // Pass 2: eq. 2 and the same weighted mean taken over the base surface.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const auto& range) {
        std::vector<Eigen::Vector3d> local;
        std::vector<double> offsets, curvatures;
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            const Eigen::Vector3d normal = normals.row(queries[i]).transpose().cast<double>();
            if (normal.squaredNorm() < 1e-12) continue;
            const int count = std::min(static_cast<int>(neighbors.count(i)), options.k);
            if (count < 1) continue;
            const int32_t* ids = &neighbors.indices[neighbors.begin(i)];
            localCoordinates(positions, positions.row(queries[i]).transpose().cast<double>(), tangentFrame(normal.normalized()),
                             ids, count, local);
            offsets.resize(static_cast<std::size_t>(count));
            curvatures.resize(static_cast<std::size_t>(count));
            double enclosing = 0.0;
            for (int j = 0; j < count; ++j) {
                const Eigen::Vector3d& q = local[static_cast<std::size_t>(j)];
                offsets[static_cast<std::size_t>(j)] = q.z();
                enclosing = std::max(enclosing, q.squaredNorm());
                const int32_t other = queryOf[static_cast<std::size_t>(ids[j])];
                curvatures[static_cast<std::size_t>(j)] = other >= 0 ? result.meanCurvature[static_cast<std::size_t>(other)]
                                                                     : result.meanCurvature[i];
            }
            // sigma_c = r / 2 with r the radius of the sphere about p_i enclosing N_k(p_i);
            // sigma_s = spread of the normal offsets; sigma_k = spread of the curvatures.
            const double sigmaC = 0.5 * std::sqrt(enclosing);
            const double sigmaS = standardDeviation(offsets.data(), count);
            const double sigmaK = standardDeviation(curvatures.data(), count);
            const double ownCurvature = result.meanCurvature[i];
            double weightSum = 0.0, offsetSum = 0.0, baseSum = 0.0;
            for (int j = 0; j < count; ++j) {
                const Eigen::Vector3d& q = local[static_cast<std::size_t>(j)];
                double w = 1.0;
                if (options.op == DetailOperator::Trilateral) {
                    const double d2 = q.squaredNorm();
                    w = sigmaC > 0.0 ? std::exp(-d2 / (2.0 * sigmaC * sigmaC)) : 1.0;
                    if (sigmaS > 0.0) w *= std::exp(-q.z() * q.z() / (2.0 * sigmaS * sigmaS));
                    // w_h grows with the curvature difference, from 1 (equal) towards 2 (the
                    // paper's stated intent; its printed formula is garbled).
                    if (sigmaK > 0.0) {
                        const double dk = curvatures[static_cast<std::size_t>(j)] - ownCurvature;
                        w *= 2.0 - std::exp(-dk * dk / (2.0 * sigmaK * sigmaK));
                    }
                }
                weightSum += w;
                offsetSum += w * q.z();
                baseSum += w * (base[i].height(q.x(), q.y()) - base[i].F);
            }
            if (weightSum <= 0.0) continue;
            const double cPaper = offsetSum / weightSum;
            const double cBase = baseSum / weightSum;
            // c_paper is the move that would smooth p_i (negative on a bump): flip it.
            result.detail[i] = static_cast<float>(-(cPaper - cBase));
        }
    });
    throwIfInterrupted(interrupter, 100);
    return result;
}

}  // namespace mend
