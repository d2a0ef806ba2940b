#include "mend/detail/low_pass.h"

#include "mend/geometry/local_quadric.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Dense>

namespace mend {
namespace {

constexpr int kMinPoints = 12;

/// Design row of the height quadric at (u, v) (scaled by the window): u^2, uv, v^2, u, v, 1.
Eigen::Matrix<double, 6, 1> designRow(double u, double v) { return {u * u, u * v, v * v, u, v, 1.0}; }

}  // namespace

LowPassOperator::LowPassOperator(const RowMatrixX3f& points, const RowMatrixX3f& normals, const KdTree& pointTree,
                                 const RowMatrixX3f& input, const RowMatrixX3f& inputNormals, const KdTree& inputTree,
                                 float window) {
    const std::size_t count = static_cast<std::size_t>(points.rows());
    const Neighborhoods near = pointTree.radius(points, window);
    const Neighborhoods fixed = inputTree.radius(points, window);
    // Row s holds the weights h with (L d)(s) = sum_j h_j d_j over the new points j of its window:
    // h_j = m_j^T (M^T M)^-1 e_F, M the design rows of every point of the window.
    std::vector<std::vector<std::pair<PointIndex, float>>> rows(count);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 64), [&](const auto& range) {
        std::vector<Eigen::Matrix<double, 6, 1>> design;
        std::vector<PointIndex> moving;
        for (std::size_t s = range.begin(); s != range.end(); ++s) {
            const Eigen::Vector3d origin = points.row(static_cast<Eigen::Index>(s)).transpose().cast<double>();
            const Eigen::Vector3d normal = normals.row(static_cast<Eigen::Index>(s)).transpose().cast<double>();
            if (normal.squaredNorm() < 1e-12) continue;
            const TangentFrame frame = tangentFrame(normal.normalized());
            Eigen::Matrix<double, 6, 6> normalMatrix = Eigen::Matrix<double, 6, 6>::Zero();
            design.clear();
            moving.clear();
            int total = 0;
            auto add = [&](const RowMatrixX3f& cloud, const RowMatrixX3f& cloudNormals, PointIndex j, bool isMoving) {
                if (cloudNormals.row(j).cast<double>().dot(normal) < 0.0) return;
                const Eigen::Vector3d q = frame.local(cloud.row(j).transpose().cast<double>() - origin) / window;
                const Eigen::Matrix<double, 6, 1> m = designRow(q.x(), q.y());
                normalMatrix += m * m.transpose();
                ++total;
                if (isMoving) design.push_back(m), moving.push_back(j);
            };
            for (int64_t e = near.begin(s); e < near.end(s); ++e) add(points, normals, near.indices[e], true);
            for (int64_t e = fixed.begin(s); e < fixed.end(s); ++e) add(input, inputNormals, fixed.indices[e], false);
            if (total < kMinPoints) continue;
            Eigen::Matrix<double, 6, 1> unitF = Eigen::Matrix<double, 6, 1>::Zero();
            unitF(5) = 1.0;
            const double ridge = 1e-9 * normalMatrix.trace();
            const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> solver(normalMatrix +
                                                                  ridge * Eigen::Matrix<double, 6, 6>::Identity());
            if (solver.info() != Eigen::Success) continue;
            const Eigen::Matrix<double, 6, 1> x = solver.solve(unitF);
            if (!x.allFinite()) continue;
            rows[s].reserve(moving.size());
            for (std::size_t k = 0; k < moving.size(); ++k)
                rows[s].emplace_back(moving[k], static_cast<float>(design[k].dot(x)));
        }
    });
    begin_.assign(count + 1, 0);
    for (std::size_t s = 0; s < count; ++s) begin_[s + 1] = begin_[s] + static_cast<int64_t>(rows[s].size());
    column_.resize(static_cast<std::size_t>(begin_[count]));
    weight_.resize(column_.size());
    for (std::size_t s = 0; s < count; ++s)
        for (std::size_t k = 0; k < rows[s].size(); ++k) {
            column_[static_cast<std::size_t>(begin_[s]) + k] = rows[s][k].first;
            weight_[static_cast<std::size_t>(begin_[s]) + k] = rows[s][k].second;
        }
}

std::vector<float> LowPassOperator::apply(const std::vector<float>& displacement) const {
    const std::size_t count = begin_.size() - 1;
    std::vector<float> out(count, 0.0f);
    for (std::size_t s = 0; s < count; ++s) {
        double sum = 0.0;
        for (int64_t e = begin_[s]; e < begin_[s + 1]; ++e)
            sum += double(weight_[static_cast<std::size_t>(e)]) *
                   displacement[static_cast<std::size_t>(column_[static_cast<std::size_t>(e)])];
        out[s] = static_cast<float>(sum);
    }
    return out;
}

std::vector<float> LowPassOperator::applyTransposed(const std::vector<float>& values) const {
    const std::size_t count = begin_.size() - 1;
    std::vector<double> sum(count, 0.0);
    for (std::size_t s = 0; s < count; ++s)
        for (int64_t e = begin_[s]; e < begin_[s + 1]; ++e)
            sum[static_cast<std::size_t>(column_[static_cast<std::size_t>(e)])] +=
                double(weight_[static_cast<std::size_t>(e)]) * values[s];
    return std::vector<float>(sum.begin(), sum.end());
}

void LowPassOperator::removeFrom(std::vector<float>& displacement, double penalty, int maxIterations) const {
    // Conjugate gradients on A x = d, A = I + penalty L^T L (symmetric positive definite).
    const std::size_t n = displacement.size();
    auto multiply = [&](const std::vector<double>& x) {
        const std::vector<float> lx = apply(std::vector<float>(x.begin(), x.end()));
        const std::vector<float> ltlx = applyTransposed(lx);
        std::vector<double> out(n);
        for (std::size_t i = 0; i < n; ++i) out[i] = x[i] + penalty * ltlx[i];
        return out;
    };
    auto dot = [](const std::vector<double>& a, const std::vector<double>& b) {
        double sum = 0.0;
        for (std::size_t i = 0; i < a.size(); ++i) sum += a[i] * b[i];
        return sum;
    };
    std::vector<double> x(displacement.begin(), displacement.end());
    const std::vector<double> b = x;
    std::vector<double> ax = multiply(x), r(n), p;
    for (std::size_t i = 0; i < n; ++i) r[i] = b[i] - ax[i];
    p = r;
    double rr = dot(r, r);
    const double stop = 1e-8 * dot(b, b);
    for (int iteration = 0; iteration < maxIterations && rr > stop; ++iteration) {
        const std::vector<double> ap = multiply(p);
        const double pap = dot(p, ap);
        if (!(pap > 0.0)) break;
        const double alpha = rr / pap;
        for (std::size_t i = 0; i < n; ++i) x[i] += alpha * p[i], r[i] -= alpha * ap[i];
        const double next = dot(r, r);
        for (std::size_t i = 0; i < n; ++i) p[i] = r[i] + (next / rr) * p[i];
        rr = next;
    }
    for (std::size_t i = 0; i < n; ++i) displacement[i] = static_cast<float>(x[i]);
}

}  // namespace mend
