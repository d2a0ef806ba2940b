#include "mend/geometry/local_quadric.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Dense>
#include <cmath>

namespace mend {
namespace {

/// The monomials of HeightQuadric at (u, v): u^2, 2uv, v^2, u, v, 1.
Eigen::Matrix<double, 6, 1> quadricBasis(double u, double v) {
    Eigen::Matrix<double, 6, 1> basis;
    basis << u * u, 2 * u * v, v * v, u, v, 1.0;
    return basis;
}

}  // namespace

TangentFrame tangentFrame(const Eigen::Vector3d& normal) {
    const Eigen::Vector3d axis = std::abs(normal.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    TangentFrame frame;
    frame.n = normal;
    frame.u = normal.cross(axis).normalized();
    frame.v = normal.cross(frame.u);
    return frame;
}

double HeightQuadric::meanCurvature() const {
    const double g = 1.0 + D * D + E * E;
    const double towardNormal =
        ((1.0 + E * E) * 2.0 * A - 2.0 * D * E * 2.0 * B + (1.0 + D * D) * 2.0 * C) / (2.0 * std::pow(g, 1.5));
    return -towardNormal;
}

void QuadricFit::add(double u, double v, double w, double weight) {
    const Eigen::Matrix<double, 6, 1> basis = quadricBasis(u, v);
    normal_ += weight * basis * basis.transpose();
    rhs_ += weight * w * basis;
}

std::optional<HeightQuadric> QuadricFit::solve(int terms, double ridge) const {
    Eigen::MatrixXd system = normal_.topLeftCorner(terms, terms);
    system.diagonal().array() += ridge * std::max(1e-30, system.trace() / terms);
    const Eigen::LDLT<Eigen::MatrixXd> solver(system);
    if (solver.info() != Eigen::Success || !solver.isPositive()) return std::nullopt;
    const Eigen::VectorXd x = solver.solve(rhs_.head(terms));
    if (!x.allFinite()) return std::nullopt;
    HeightQuadric quadric;
    quadric.A = x[0], quadric.B = x[1], quadric.C = x[2];
    if (terms == 6) quadric.D = x[3], quadric.E = x[4], quadric.F = x[5];
    return quadric;
}

std::optional<HeightQuadric> fitLocalQuadric(const Eigen::Vector3d* local, int count, bool pinOrigin) {
    double scale = 0.0;
    for (int j = 0; j < count; ++j) scale = std::max(scale, std::hypot(local[j].x(), local[j].y()));
    if (!(scale > 0.0) || count + (pinOrigin ? 1 : 0) < 6) return std::nullopt;
    QuadricFit fit;
    if (pinOrigin) fit.pinOrigin();
    for (int j = 0; j < count; ++j) fit.add(local[j].x() / scale, local[j].y() / scale, local[j].z() / scale);
    std::optional<HeightQuadric> q = fit.solve();
    if (!q) return std::nullopt;
    q->A /= scale, q->B /= scale, q->C /= scale, q->F *= scale;  // back from the scaled coordinates
    return q;
}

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
    const Eigen::Vector3d w = eigen.eigenvectors().col(0), v = eigen.eigenvectors().col(1),
                          u = eigen.eigenvectors().col(2);
    Eigen::MatrixXd a(n, 6);
    Eigen::VectorXd own(n), moved = Eigen::VectorXd::Zero(n);
    for (Eigen::Index j = 0; j < n; ++j) {
        a.row(j) = quadricBasis(local.row(j).dot(u) / scale, local.row(j).dot(v) / scale).transpose();
        own[j] = local.row(j).dot(w);
        if (offsets) {
            const PointIndex i = members[j];
            moved[j] = double((*offsets)[static_cast<std::size_t>(i)]) * directions->row(i).cast<double>().dot(w);
        }
    }
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    const Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(n, 6);
    const Eigen::VectorXd ru = own - q * (q.transpose() * own), rv = moved - q * (q.transpose() * moved);
    result.uu = ru.squaredNorm() / double(n), result.uv = ru.dot(rv) / double(n),
    result.vv = rv.squaredNorm() / double(n);
    result.measured = true;
    return result;
}

RoughnessTerms quadricRoughnessTerms(const RowMatrixX3f& points, const KdTree& tree, const RowMatrixX3f& centers,
                                     float radius, const std::vector<float>* offsets, const RowMatrixX3f* directions) {
    RoughnessTerms terms;
    if (centers.rows() == 0) return terms;
    const Neighborhoods near = tree.radius(centers, radius);
    // Each centre's terms in parallel into its own slot, then summed in centre order (the
    // same sums as one loop).
    std::vector<QuadricResidual> each(near.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, near.size(), 16), [&](const auto& range) {
        for (std::size_t c = range.begin(); c != range.end(); ++c)
            each[c] = quadricResidual(points, &near.indices[static_cast<std::size_t>(near.begin(c))], near.count(c),
                                      radius, offsets, directions);
    });
    for (const QuadricResidual& r : each) {
        if (!r.measured) continue;
        terms.uu += r.uu, terms.uv += r.uv, terms.vv += r.vv;
        ++terms.centers;
    }
    if (terms.centers) terms.uu /= terms.centers, terms.uv /= terms.centers, terms.vv /= terms.centers;
    return terms;
}

}  // namespace mend
