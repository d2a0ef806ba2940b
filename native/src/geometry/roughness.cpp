#include "mend/geometry/roughness.h"

#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace mend {

QuadricResidual quadricResidual(const RowMatrixX3f& points, const int32_t* members, int64_t count, double scale,
                                const std::vector<float>* offsets, const RowMatrixX3f* directions) {
    QuadricResidual result;
    constexpr int64_t minPoints = 12;  // twice the quadric's 6 coefficients
    if (count < minPoints || !(scale > 0.0)) return result;
    const Eigen::Index n = static_cast<Eigen::Index>(count);
    Eigen::MatrixXd local(n, 3);
    for (Eigen::Index j = 0; j < n; ++j) local.row(j) = points.row(members[j]).cast<double>();
    const Eigen::RowVector3d centroid = local.colwise().mean();
    local.rowwise() -= centroid;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(local.transpose() * local);
    const Eigen::Vector3d w = eigen.eigenvectors().col(0), v = eigen.eigenvectors().col(1), u = eigen.eigenvectors().col(2);
    Eigen::MatrixXd a(n, 6);
    Eigen::VectorXd own(n), moved = Eigen::VectorXd::Zero(n);
    for (Eigen::Index j = 0; j < n; ++j) {
        const double x = local.row(j).dot(u) / scale, y = local.row(j).dot(v) / scale;
        a.row(j) << x * x, x * y, y * y, x, y, 1.0;
        own[j] = local.row(j).dot(w);
        if (offsets) {
            const int32_t i = members[j];
            moved[j] = double((*offsets)[static_cast<std::size_t>(i)]) * directions->row(i).cast<double>().dot(w);
        }
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, 6);
    const Eigen::VectorXd ru = own - q * (q.transpose() * own), rv = moved - q * (q.transpose() * moved);
    result.uu = ru.squaredNorm() / double(n), result.uv = ru.dot(rv) / double(n), result.vv = rv.squaredNorm() / double(n);
    result.measured = true;
    return result;
}

RoughnessTerms quadricRoughnessTerms(const RowMatrixX3f& points, const KdTree& tree, const RowMatrixX3f& centres, float radius,
                                     const std::vector<float>* offsets, const RowMatrixX3f* directions) {
    RoughnessTerms terms;
    if (centres.rows() == 0) return terms;
    const Neighborhoods near = tree.radius(centres, radius);
    // Each centre's terms in parallel into its own slot, then summed in centre order (the
    // same sums as one loop).
    std::vector<QuadricResidual> each(near.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, near.size(), 16), [&](const auto& range) {
        for (std::size_t c = range.begin(); c != range.end(); ++c)
            each[c] = quadricResidual(points, &near.indices[static_cast<std::size_t>(near.begin(c))], near.count(c), radius,
                                      offsets, directions);
    });
    for (const QuadricResidual& r : each) {
        if (!r.measured) continue;
        terms.uu += r.uu, terms.uv += r.uv, terms.vv += r.vv;
        ++terms.centres;
    }
    if (terms.centres) terms.uu /= terms.centres, terms.uv /= terms.centres, terms.vv /= terms.centres;
    return terms;
}

}  // namespace mend
