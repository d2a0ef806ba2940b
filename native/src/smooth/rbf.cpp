#include "mend/smooth/rbf.h"

#include "mend/geometry/local_quadric.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Dense>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <tuple>

namespace mend {
namespace {

/// Per-centre record: position, frame, local quadric, lambda.
struct Center {
    Eigen::Vector3d position;
    TangentFrame frame;
    HeightQuadric q;  ///< zero: the tangent plane
    double lambda = 0;

    /// g(x) = w - q(u, v) in this centre's frame, and optionally its gradient.
    double local(const Eigen::Vector3d& x, Eigen::Vector3d* gradient) const {
        const Eigen::Vector3d d = x - position;
        const double u = d.dot(frame.u), v = d.dot(frame.v), w = d.dot(frame.n);
        if (gradient)
            *gradient =
                frame.n - (2 * q.A * u + 2 * q.B * v + q.D) * frame.u - (2 * q.B * u + 2 * q.C * v + q.E) * frame.v;
        return w - (q.A * u * u + 2 * q.B * u * v + q.C * v * v + q.D * u + q.E * v + q.F);
    }
};

// Queries per block of MultiLevelRbf::evaluate: bounds the memory of the radius queries.
constexpr std::size_t kQueryBlock = 8192;
// s_1 = kCoarsestSupport * L_B (L_B the diagonal of the points' bounding box), as in Ohtake.
constexpr double kCoarsestSupport = 0.75;
// Grid cell of a level above the finest, as a fraction of its support: about this many centres
// across one support radius, so each level has a similar number per basis function.
constexpr double kCellsPerSupport = 3.0;
// Upper bound on the number of levels (the formula gives about log2(L_B / s0) + 1).
constexpr int kMaxLevels = 12;
// Fewer points than this within a centre's support: its local function is its tangent plane.
constexpr int kMinQuadricPoints = 10;
// Points whose normal turns more than 90 degrees from the centre's are another sheet (the far
// side of a thin part, within a coarse level's support) and stay out of its quadric.
constexpr double kSheetNormalCos = 0.0;
// On the diagonal of every level's system: only guards against coincident points (the finest
// level interpolates).
constexpr double kRegularization = 1e-9;
// Ridge of a centre's quadric fit (times the mean diagonal): keeps a flat or sparse support
// solvable without visibly biasing the fit.
constexpr double kQuadricRidge = 1e-6;
// Iteration cap of the conjugate-gradient fallback for a near-singular level.
constexpr int kMaxConjugateGradientIterations = 1000;
// The base's centres: one per grid cell, the cell the smallest that keeps them at most
// kBaseCenters (a dense system of 3 kBaseCenters + 10 unknowns) and at least kBaseCell
// spacings, so that a small hole's base stays cheap.
constexpr std::size_t kBaseCenters = 400;
constexpr double kBaseCell = 2.0;
// Offset of the base's off-surface conditions along the normals, in spacings.
constexpr double kBaseOffset = 1.0;
// A region whose points lie within this RMS distance (in spacings) of the quadric closest to
// them (RegionQuadric::fitZeroSet) is a quadric surface under relief of half a spacing at most:
// it is continued with one quadric (RegionQuadric::fit, the coarsest level's shared local
// function), which holds it exactly across any hole; farther, with the polyharmonic base.
constexpr double kQuadricRingResidual = 0.5;

/// One algebraic quadric for the whole region, f(x) = c + b.y + y^T A y with y = (x - origin) /
/// scale, fitted by least squares to f(p_i) = 0 and grad f(p_i) = n_i (the normal rows fix f's
/// scale, so f is about a signed distance near the points). A general quadric holds planes,
/// spheres, cylinders and saddles exactly, so a round cap or a crease over a large hole is
/// continued with its own curvature, and one fit over the whole ring averages the rim's detail.
struct RegionQuadric {
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    double scale = 1;
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::UnitZ();
    double c = 0;

    double value(const Eigen::Vector3d& x, Eigen::Vector3d* gradient) const {
        const Eigen::Vector3d y = (x - origin) / scale;
        const Eigen::Vector3d Ay = A * y;
        if (gradient) *gradient = b + 2.0 * Ay;
        return scale * (c + b.dot(y) + y.dot(Ay));
    }

    /// RMS over the points of their first-order distance to the quadric, |f| / |grad f|.
    double rmsDistance(const RowMatrixX3f& points) const {
        double sum = 0;
        for (Eigen::Index i = 0; i < points.rows(); ++i) {
            Eigen::Vector3d gradient;
            const double f = value(points.row(i).cast<double>().transpose(), &gradient);
            const double d = f / std::max(gradient.norm(), 1e-12);
            sum += d * d;
        }
        return std::sqrt(sum / double(std::max<Eigen::Index>(points.rows(), 1)));
    }

    /// Origin (centroid) and scale (largest distance from it) of the points' coordinates.
    static RegionQuadric framed(const RowMatrixX3f& points) {
        RegionQuadric q;
        q.origin = points.cast<double>().colwise().mean().transpose();
        q.scale = std::max(1e-30, (points.cast<double>().rowwise() - q.origin.transpose()).rowwise().norm().maxCoeff());
        return q;
    }

    /// The ten monomials of f at scaled coordinates y (unknowns: c, b, A's xx yy zz xy xz yz).
    static Eigen::Matrix<double, 10, 1> terms(const Eigen::Vector3d& y) {
        Eigen::Matrix<double, 10, 1> row;
        row << 1, y.x(), y.y(), y.z(), y.x() * y.x(), y.y() * y.y(), y.z() * y.z(), 2 * y.x() * y.y(),
            2 * y.x() * y.z(), 2 * y.y() * y.z();
        return row;
    }

    /// grad f / scale at scaled coordinates y, one row per axis (grad f = b + 2 A y), in the
    /// coefficients of terms().
    static Eigen::Matrix<double, 3, 10> gradientTerms(const Eigen::Vector3d& y) {
        return (Eigen::Matrix<double, 3, 10>() << 0, 1, 0, 0, 2 * y.x(), 0, 0, 2 * y.y(), 2 * y.z(), 0, 0, 0, 1, 0, 0,
                2 * y.y(), 0, 2 * y.x(), 0, 2 * y.z(), 0, 0, 0, 1, 0, 0, 2 * y.z(), 0, 2 * y.x(), 2 * y.y())
            .finished();
    }

    void setCoefficients(const Eigen::Matrix<double, 10, 1>& x) {
        c = x[0];
        b = x.segment<3>(1);
        A << x[4], x[7], x[8], x[7], x[5], x[9], x[8], x[9], x[6];
    }

    /// The quadric whose zero set passes closest to the points: least squares of f(p_i) = 0 under
    /// the single normalisation mean_i (grad f(p_i) . n_i) = 1, so that an exact quadric surface is
    /// fitted exactly whatever its gradient's variation (the fit above trades f = 0 against
    /// grad f = n). Used to measure how well one quadric explains the region.
    static std::optional<RegionQuadric> fitZeroSet(const RowMatrixX3f& points, const RowMatrixX3f& normals) {
        const Eigen::Index n = points.rows();
        if (n < 10) return std::nullopt;
        RegionQuadric q = framed(points);
        Eigen::Matrix<double, 10, 10> normalMatrix = Eigen::Matrix<double, 10, 10>::Zero();
        Eigen::Matrix<double, 10, 1> along = Eigen::Matrix<double, 10, 1>::Zero();
        for (Eigen::Index i = 0; i < n; ++i) {
            const Eigen::Vector3d y = (points.row(i).cast<double>().transpose() - q.origin) / q.scale;
            const Eigen::Vector3d m = normals.row(i).cast<double>().transpose();
            const Eigen::Matrix<double, 10, 1> row = terms(y);
            const Eigen::Matrix<double, 10, 1> derivative = gradientTerms(y).transpose() * m;  // grad f . m
            normalMatrix += row * row.transpose();
            along += derivative / double(n);
        }
        normalMatrix.diagonal().array() += 1e-12 * std::max(1e-30, normalMatrix.trace() / 10);
        const Eigen::LDLT<Eigen::Matrix<double, 10, 10>> solver(normalMatrix);
        Eigen::Matrix<double, 10, 1> x = solver.solve(along);
        const double norm = along.dot(x);
        if (solver.info() != Eigen::Success || !x.allFinite() || !(std::abs(norm) > 0)) return std::nullopt;
        q.setCoefficients(x / norm);
        return q;
    }

    static std::optional<RegionQuadric> fit(const RowMatrixX3f& points, const RowMatrixX3f& normals) {
        const Eigen::Index n = points.rows();
        if (n < 10) return std::nullopt;
        RegionQuadric q = framed(points);
        Eigen::Matrix<double, 10, 10> normalMatrix = Eigen::Matrix<double, 10, 10>::Zero();
        Eigen::Matrix<double, 10, 1> rhs = Eigen::Matrix<double, 10, 1>::Zero();
        for (Eigen::Index i = 0; i < n; ++i) {
            const Eigen::Vector3d y = (points.row(i).cast<double>().transpose() - q.origin) / q.scale;
            const Eigen::Vector3d normal = normals.row(i).cast<double>().transpose();
            const Eigen::Matrix<double, 10, 1> row = terms(y);
            normalMatrix += row * row.transpose();
            const Eigen::Matrix<double, 3, 10> gradientRows = gradientTerms(y);
            normalMatrix += gradientRows.transpose() * gradientRows;
            rhs += gradientRows.transpose() * normal;
        }
        normalMatrix.diagonal().array() += 1e-9 * std::max(1e-30, normalMatrix.trace() / 10);
        const Eigen::LDLT<Eigen::Matrix<double, 10, 10>> solver(normalMatrix);
        const Eigen::Matrix<double, 10, 1> x = solver.solve(rhs);
        if (solver.info() != Eigen::Success || !x.allFinite()) return std::nullopt;
        q.setCoefficients(x);
        return q;
    }
};

}  // namespace

/// The base f_0 of a fit with more than one level: a polyharmonic spline over the region,
/// f_0(x) = sum_i w_i |x - c_i| + p(x) with p a quadratic polynomial, that is 0 at a subsample
/// of the points and +-d at those points moved by +-d along their normals (d = kBaseOffset
/// spacings; Carr et al. 2001, "Reconstruction and representation of 3D objects with radial
/// basis functions"). |x| is the biharmonic kernel in 3D: the spline is the interpolant of least
/// bending energy, so across a hole it continues the ring with the least curvature change
/// instead of extrapolating one shape; the quadratic part holds planes, spheres and cylinders.
/// In scaled coordinates y = (x - origin) / scale (the polynomial's own frame); f_0 is in length
/// units, about a signed distance near the points.
struct MultiLevelRbf::Base {
    RegionQuadric polynomial;              ///< p, and the frame of the centres
    std::vector<Eigen::Vector3d> centers;  ///< scaled coordinates
    Eigen::VectorXd weights;

    double value(const Eigen::Vector3d& x, Eigen::Vector3d* gradient) const {
        const Eigen::Vector3d y = (x - polynomial.origin) / polynomial.scale;
        double f = 0;
        Eigen::Vector3d g = Eigen::Vector3d::Zero();
        for (std::size_t i = 0; i < centers.size(); ++i) {
            const Eigen::Vector3d d = y - centers[i];
            const double r = d.norm();
            const double w = weights[static_cast<Eigen::Index>(i)];
            f += w * r;
            if (gradient && r > 0) g += (w / r) * d;
        }
        Eigen::Vector3d polynomialGradient;
        const double p = polynomial.value(x, gradient ? &polynomialGradient : nullptr);
        if (gradient) *gradient = g + polynomialGradient;  // d(scale f(y)) / dx = df / dy
        return polynomial.scale * f + p;
    }

    /// Fitted to `chosen` points; null when they are too few or the system is singular.
    static std::unique_ptr<Base> fit(const RowMatrixX3f& points, const RowMatrixX3f& normals,
                                     const std::vector<PointIndex>& chosen, double offset) {
        if (chosen.size() < 10) return nullptr;
        auto b = std::make_unique<Base>();
        Eigen::Vector3d lower = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
        Eigen::Vector3d upper = -lower;
        for (PointIndex i : chosen) {
            lower = lower.cwiseMin(points.row(i).cast<double>().transpose());
            upper = upper.cwiseMax(points.row(i).cast<double>().transpose());
        }
        RegionQuadric& frame = b->polynomial;
        frame.origin = 0.5 * (lower + upper);
        frame.scale = std::max(1e-30, 0.5 * (upper - lower).norm());
        const double d = offset / frame.scale;
        std::vector<double> targets;
        for (PointIndex i : chosen) {
            const Eigen::Vector3d y = (points.row(i).cast<double>().transpose() - frame.origin) / frame.scale;
            Eigen::Vector3d n = normals.row(i).cast<double>().transpose();
            if (!(n.norm() > 0)) continue;
            n.normalize();
            for (double t : {0.0, d, -d}) b->centers.push_back(y + t * n), targets.push_back(t);
        }
        const Eigen::Index c = static_cast<Eigen::Index>(b->centers.size());
        if (c < 30) return nullptr;
        Eigen::MatrixXd system = Eigen::MatrixXd::Zero(c + 10, c + 10);
        Eigen::VectorXd rhs = Eigen::VectorXd::Zero(c + 10);
        for (Eigen::Index i = 0; i < c; ++i) {
            const Eigen::Vector3d& yi = b->centers[static_cast<std::size_t>(i)];
            for (Eigen::Index j = 0; j < i; ++j)
                system(i, j) = system(j, i) = (yi - b->centers[static_cast<std::size_t>(j)]).norm();
            system.block<1, 10>(i, c) = RegionQuadric::terms(yi).transpose();
            system.block<10, 1>(c, i) = RegionQuadric::terms(yi);
            rhs[i] = targets[static_cast<std::size_t>(i)];
        }
        // Decomposed in place: the system is the largest block of a hole's fit (up to 11 MB).
        const Eigen::PartialPivLU<Eigen::Ref<Eigen::MatrixXd>> lu(system);
        const Eigen::VectorXd x = lu.solve(rhs);
        if (!x.allFinite()) return nullptr;
        b->weights = x.head(c);
        frame.setCoefficients(x.tail<10>());
        // A near-singular system (centres that almost coincide) gives huge weights: no base then.
        // The residual is recomputed from the centres (the system holds its LU factors now).
        double residual2 = 0;
        Eigen::Matrix<double, 10, 1> moments = Eigen::Matrix<double, 10, 1>::Zero();
        for (Eigen::Index i = 0; i < c; ++i) {
            const Eigen::Vector3d& yi = b->centers[static_cast<std::size_t>(i)];
            const double f = b->value(frame.origin + frame.scale * yi, nullptr) / frame.scale;
            residual2 += (f - rhs[i]) * (f - rhs[i]);
            moments += b->weights[i] * RegionQuadric::terms(yi);
        }
        if (!(std::sqrt(residual2 + moments.squaredNorm()) <= 1e-6 * (1.0 + rhs.norm()))) return nullptr;
        return b;
    }
};

struct MultiLevelRbf::Level {
    double support = 0;
    std::vector<Center> centers;
    /// When set, every centre's local function is this one (the coarsest level of a fit on
    /// one region quadric); the centres then carry only their lambda.
    std::optional<RegionQuadric> shared;
    /// The levels above the finest of a fit on a base: no local functions, the centres carry
    /// only their lambda (they interpolate the residual of the base and the coarser levels).
    bool plain = false;

    double local(const Center& c, const Eigen::Vector3d& x, Eigen::Vector3d* gradient) const {
        if (shared) return shared->value(x, gradient);
        if (!plain) return c.local(x, gradient);
        if (gradient) gradient->setZero();
        return 0.0;
    }
    std::unique_ptr<KdTree> tree;
    double residual = 0;

    /// lambda: sum_j lambda_j phi_ij = -f_{k-1}(p_i) - sum_j g_j(p_i) phi_ij, with
    /// `regularization` on the diagonal (`previous`: f_{k-1} at the centres).
    Eigen::VectorXd solveLambda(const std::vector<float>& previous, double regularization) const;

    /// Adds this level's o_k (and its gradient) at the queries; `neighbors` from tree->radius.
    void accumulate(PointsRef queries, const Neighborhoods& neighbors, float* values, float* gradients,
                    std::size_t first) const {
        const double s = support, inverseS2 = 1.0 / (support * support);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, neighbors.size(), 128), [&](const auto& range) {
            for (std::size_t q = range.begin(); q != range.end(); ++q) {
                const Eigen::Vector3d x = queries.row(static_cast<Eigen::Index>(q)).cast<double>().transpose();
                double value = 0;
                Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
                for (int64_t j = neighbors.begin(q); j < neighbors.end(q); ++j) {
                    const Center& c = centers[static_cast<std::size_t>(neighbors.indices[j])];
                    const Eigen::Vector3d d = x - c.position;
                    const double t = d.norm() / s;
                    if (t >= 1.0) continue;
                    const double a = 1.0 - t, a3 = a * a * a;
                    const double phi = a3 * a * (4.0 * t + 1.0);
                    if (gradients) {
                        Eigen::Vector3d localGradient;
                        const double g = local(c, x, &localGradient) + c.lambda;
                        value += g * phi;
                        // d phi / dx = -20 (1 - t)^3 / s^2 (x - p): no division by r.
                        gradient += phi * localGradient - g * 20.0 * a3 * inverseS2 * d;
                    } else {
                        value += (local(c, x, nullptr) + c.lambda) * phi;
                    }
                }
                values[first + q] += static_cast<float>(value);
                if (gradients)
                    for (int axis = 0; axis < 3; ++axis)
                        gradients[3 * (first + q) + axis] += static_cast<float>(gradient[axis]);
            }
        });
    }
};

MultiLevelRbf::MultiLevelRbf() = default;
MultiLevelRbf::~MultiLevelRbf() = default;
MultiLevelRbf::MultiLevelRbf(MultiLevelRbf&&) noexcept = default;
MultiLevelRbf& MultiLevelRbf::operator=(MultiLevelRbf&&) noexcept = default;

int MultiLevelRbf::levels() const { return static_cast<int>(levels_.size()); }
double MultiLevelRbf::support(int level) const { return levels_.at(static_cast<std::size_t>(level))->support; }
std::size_t MultiLevelRbf::centers(int level) const {
    return levels_.at(static_cast<std::size_t>(level))->centers.size();
}
double MultiLevelRbf::residual(int level) const { return levels_.at(static_cast<std::size_t>(level))->residual; }
bool MultiLevelRbf::hasBase() const { return base_ != nullptr; }

void MultiLevelRbf::evaluate(PointsRef queries, std::vector<float>& values, RowMatrixX3f* gradients) const {
    const std::size_t count = static_cast<std::size_t>(queries.rows());
    values.assign(count, 0.0f);
    if (gradients) gradients->setZero(static_cast<Eigen::Index>(count), 3);
    // Blocks bound the memory of the radius queries' results.
    for (std::size_t first = 0; first < count; first += kQueryBlock) {
        const std::size_t rows = std::min(kQueryBlock, count - first);
        const auto block = queries.middleRows(static_cast<Eigen::Index>(first), static_cast<Eigen::Index>(rows));
        if (base_)
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rows, 64), [&](const auto& range) {
                for (std::size_t q = range.begin(); q != range.end(); ++q) {
                    const Eigen::Index row = static_cast<Eigen::Index>(first + q);
                    Eigen::Vector3d gradient;
                    values[first + q] = static_cast<float>(
                        base_->value(block.row(static_cast<Eigen::Index>(q)).cast<double>().transpose(),
                                     gradients ? &gradient : nullptr));
                    if (gradients) gradients->row(row) = gradient.cast<float>().transpose();
                }
            });
        for (const auto& level : levels_) {
            const Neighborhoods neighbors = level->tree->radius(block, static_cast<float>(level->support));
            level->accumulate(block, neighbors, values.data(), gradients ? gradients->data() : nullptr, first);
        }
    }
}

double MultiLevelRbf::value(const Eigen::Vector3f& query) const {
    RowMatrixX3f one(1, 3);
    one.row(0) = query.transpose();
    std::vector<float> values;
    evaluate(one, values);
    return values[0];
}

namespace {

/// Which points are level k's centres: all of them at the finest level; above it one per grid
/// cell of s / kCellsPerSupport (the point nearest the cell's mean, so that the interpolation
/// conditions stay on real points), increasing.
std::vector<PointIndex> chooseCenters(const RowMatrixX3f& points, const Eigen::Vector3f& lower, double support,
                                      bool finest) {
    const Eigen::Index n = points.rows();
    std::vector<PointIndex> chosen;
    if (finest) {
        chosen.resize(static_cast<std::size_t>(n));
        for (Eigen::Index i = 0; i < n; ++i) chosen[static_cast<std::size_t>(i)] = static_cast<PointIndex>(i);
        return chosen;
    }
    const double cell = support / kCellsPerSupport;
    std::map<std::array<int64_t, 3>, std::vector<int32_t>> cells;  // ordered: deterministic
    for (Eigen::Index i = 0; i < n; ++i) {
        std::array<int64_t, 3> key;
        for (int axis = 0; axis < 3; ++axis)
            key[axis] = static_cast<int64_t>(std::floor((points(i, axis) - lower[axis]) / cell));
        cells[key].push_back(static_cast<PointIndex>(i));
    }
    for (const auto& [key, members] : cells) {
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (PointIndex i : members) mean += points.row(i).cast<double>().transpose();
        mean /= double(members.size());
        PointIndex best = members.front();
        double bestDistance = std::numeric_limits<double>::infinity();
        for (PointIndex i : members) {
            const double d = (points.row(i).cast<double>().transpose() - mean).squaredNorm();
            if (d < bestDistance) bestDistance = d, best = i;
        }
        chosen.push_back(best);
    }
    std::sort(chosen.begin(), chosen.end());
    return chosen;
}

/// The base's centres: chooseCenters' cells, the smallest cell (shrinking by 1.25 from a quarter
/// of the diagonal, not below kBaseCell spacings) that keeps at most kBaseCenters.
std::vector<PointIndex> chooseBaseCenters(const RowMatrixX3f& points, const Eigen::Vector3f& lower, double diagonal,
                                          double spacing) {
    double cell = std::max(0.25 * diagonal, kBaseCell * spacing);
    std::vector<PointIndex> chosen = chooseCenters(points, lower, cell * kCellsPerSupport, false);
    while (cell / 1.25 >= kBaseCell * spacing) {
        cell /= 1.25;
        std::vector<PointIndex> finer = chooseCenters(points, lower, cell * kCellsPerSupport, false);
        if (finer.size() > kBaseCenters) break;
        chosen = std::move(finer);
    }
    return chosen;
}

/// Centre c's frame and local quadric, fitted (weighted by phi_s) to the points of `support`
/// (those within s of it) that face its way. Coordinates are scaled by s so that the normal
/// equations stay well conditioned at every level.
void fitCenterQuadric(Center& c, const Eigen::Vector3d& centerNormal, const RowMatrixX3f& points,
                      const RowMatrixX3f& normals, const Neighborhoods& support, std::size_t i, double s) {
    Eigen::Vector3d normal = centerNormal;
    if (normal.norm() < 1e-12) normal = Eigen::Vector3d::UnitZ();
    c.frame = tangentFrame(normal.normalized());
    if (support.count(i) < kMinQuadricPoints) return;
    QuadricFit fit;
    int sameSheet = 0;
    for (int64_t j = support.begin(i); j < support.end(i); ++j) {
        const Eigen::Vector3d d = points.row(support.indices[j]).cast<double>().transpose() - c.position;
        const double weight = wendland(d.norm(), s);
        if (weight <= 0) continue;
        if (normals.row(support.indices[j]).cast<double>().dot(c.frame.n) <
            kSheetNormalCos * normals.row(support.indices[j]).norm())
            continue;
        ++sameSheet;
        const Eigen::Vector3d local = c.frame.local(d) / s;
        fit.add(local.x(), local.y(), local.z(), weight);
    }
    if (sameSheet < kMinQuadricPoints) return;
    std::optional<HeightQuadric> q = fit.solve(6, kQuadricRidge);
    // The linear and constant terms absorb a tilted normal; a fit that tilts the frame by more
    // than 45 degrees or lifts it by more than a quarter of its radius is a badly posed
    // neighbourhood (a strip, a thin part), not a tilt: Ohtake's form (3 terms) then.
    if (q && (std::hypot(q->D, q->E) > 1.0 || std::abs(q->F) > 0.25)) q = fit.solve(3, kQuadricRidge);
    if (!q) return;
    c.q = *q;
    c.q.A /= s, c.q.B /= s, c.q.C /= s, c.q.F *= s;  // back from coordinates scaled by s
}

}  // namespace

/// Direct (LDLT) solve; a near-singular system (coincident points) falls back to conjugate
/// gradients, which still give a usable fit.
Eigen::VectorXd MultiLevelRbf::Level::solveLambda(const std::vector<float>& previous, double regularization) const {
    const std::size_t m = centers.size();
    const double s = support;
    const Neighborhoods pairs = tree->radius(tree->points(), static_cast<float>(s));
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(pairs.indices.size());
    Eigen::VectorXd b(static_cast<Eigen::Index>(m));
    for (std::size_t i = 0; i < m; ++i) {
        double right = -static_cast<double>(previous[i]);
        const Center& ci = centers[i];
        for (int64_t j = pairs.begin(i); j < pairs.end(i); ++j) {
            const std::size_t other = static_cast<std::size_t>(pairs.indices[j]);
            const double phi = wendland(std::sqrt(double(pairs.distances2[j])), s);
            if (phi <= 0 && other != i) continue;
            right -= local(centers[other], ci.position, nullptr) * phi;
            triplets.emplace_back(static_cast<int>(i), static_cast<int>(other),
                                  other == i ? phi + regularization : phi);
        }
        b[static_cast<Eigen::Index>(i)] = right;
    }
    Eigen::SparseMatrix<double> matrix(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
    matrix.setFromTriplets(triplets.begin(), triplets.end());
    Eigen::VectorXd lambda;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> direct(matrix);
    if (direct.info() == Eigen::Success) lambda = direct.solve(b);
    if (direct.info() != Eigen::Success || !lambda.allFinite()) {
        Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper> iterative(matrix);
        iterative.setMaxIterations(kMaxConjugateGradientIterations);
        lambda = iterative.solve(b);
        if (!lambda.allFinite()) lambda.setZero(static_cast<Eigen::Index>(m));
    }
    return lambda;
}

MultiLevelRbf MultiLevelRbf::fit(const RowMatrixX3f& points, const RowMatrixX3f& normals, double spacing,
                                 const RbfOptions& options, Interrupter* interrupter) {
    const Eigen::Index n = points.rows();
    if (n < 1) throw InputError("rbf: no points to fit");
    if (normals.rows() != n) throw InputError("rbf: normals and points differ in count");
    if (!(spacing > 0)) throw InputError("rbf: spacing must be positive");

    const Eigen::Vector3f lower = points.colwise().minCoeff().transpose();
    const Eigen::Vector3f upper = points.colwise().maxCoeff().transpose();
    const double diagonal = (upper - lower).cast<double>().norm();
    const double finest = options.finestSupport * spacing;
    double coarsest = kCoarsestSupport * diagonal;
    // Ohtake: M = ceil(-log2(s0 / (2 s1))), so that the finest support s_M lies in (s0/2, s0].
    int levelCount = coarsest > 0.5 * finest ? static_cast<int>(std::ceil(std::log2(2.0 * coarsest / finest))) : 1;
    levelCount = std::clamp(levelCount, 1, kMaxLevels);
    if (levelCount == 1) coarsest = std::max(coarsest, finest);

    const KdTree allPoints(points);
    MultiLevelRbf rbf;
    // One quadric where it explains the region, else the spline (see kQuadricRingResidual); one
    // quadric too where the spline's system is singular.
    std::optional<RegionQuadric> regionQuadric;
    if (levelCount > 1) {
        const std::optional<RegionQuadric> zeroSet = RegionQuadric::fitZeroSet(points, normals);
        if (zeroSet) rbf.quadricResidual_ = zeroSet->rmsDistance(points);
        if (zeroSet && rbf.quadricResidual_ <= kQuadricRingResidual * spacing)
            regionQuadric = RegionQuadric::fit(points, normals);
        if (!regionQuadric)
            rbf.base_ =
                Base::fit(points, normals, chooseBaseCenters(points, lower, diagonal, spacing), kBaseOffset * spacing);
        if (!regionQuadric && !rbf.base_) regionQuadric = RegionQuadric::fit(points, normals);
    }
    for (int k = 0; k < levelCount; ++k) {
        throwIfInterrupted(interrupter, 100 * k / levelCount);
        auto level = std::make_unique<Level>();
        const double s = coarsest / std::pow(2.0, k);
        level->support = s;
        const std::vector<PointIndex> chosen = chooseCenters(points, lower, s, k == levelCount - 1);
        const std::size_t m = chosen.size();
        RowMatrixX3f centerPoints(static_cast<Eigen::Index>(m), 3);
        for (std::size_t i = 0; i < m; ++i) centerPoints.row(static_cast<Eigen::Index>(i)) = points.row(chosen[i]);

        level->centers.resize(m);
        level->plain = rbf.base_ && k < levelCount - 1;
        if (k == 0 && !rbf.base_) level->shared = regionQuadric;
        const Neighborhoods support =
            level->plain ? Neighborhoods{} : allPoints.radius(centerPoints, static_cast<float>(s));
        tbb::parallel_for(std::size_t(0), m, [&](std::size_t i) {
            Center& c = level->centers[i];
            c.position = centerPoints.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
            if (!level->plain)
                fitCenterQuadric(c, normals.row(chosen[i]).cast<double>().transpose(), points, normals, support, i, s);
        });
        level->tree = std::make_unique<KdTree>(centerPoints);

        const double regularization = kRegularization + (k < levelCount - 1 ? options.coarseRegularization : 0.0);
        std::vector<float> previous;
        rbf.evaluate(centerPoints, previous);
        const Eigen::VectorXd lambda = level->solveLambda(previous, regularization);
        for (std::size_t i = 0; i < m; ++i) level->centers[i].lambda = lambda[static_cast<Eigen::Index>(i)];
        rbf.levels_.push_back(std::move(level));

        std::vector<float> after;
        rbf.evaluate(centerPoints, after);
        double worst = 0;
        for (float value : after) worst = std::max(worst, std::abs(double(value)));
        rbf.levels_.back()->residual = worst / s;
    }
    return rbf;
}

}  // namespace mend
