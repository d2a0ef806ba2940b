// Local quadrics: the height field w = A u^2 + 2B uv + C v^2 + D u + E v + F over a tangent
// plane that several stages fit to a neighbourhood (the RBF's local functions, the detail
// texture's curvature and base surface, mend::meanCurvature), its mean curvature, and the
// residual of such a fit, the roughness measure the detail stage bounds its relief with and
// the smooth completion weighs a ring's shape against its relief with.
#pragma once

#include "mend/geometry/neighbors.h"

#include <Eigen/Core>

#include <optional>
#include <vector>

namespace mend {

/// The tangent plane of a unit normal n: unit u and v with (u, v, n) right-handed. u is n x X,
/// or n x Y when n is within 26 degrees of X (|n_x| >= 0.9), so it is never degenerate.
struct TangentFrame {
    Eigen::Vector3d u, v, n;

    /// Coordinates of an offset d in the frame: (d.u, d.v, d.n).
    Eigen::Vector3d local(const Eigen::Vector3d& d) const { return {d.dot(u), d.dot(v), d.dot(n)}; }
};

TangentFrame tangentFrame(const Eigen::Vector3d& normal);

/// w = A u^2 + 2B uv + C v^2 + D u + E v + F (the symmetric form of the second fundamental form).
struct HeightQuadric {
    double A = 0, B = 0, C = 0, D = 0, E = 0, F = 0;

    double height(double u, double v) const { return A * u * u + 2 * B * u * v + C * v * v + D * u + E * v + F; }
    /// Mean curvature at (0, 0) in 1 / length units, positive where the surface bends away from
    /// +w (a sphere seen with outward normals: +1/r).
    double meanCurvature() const;
};

/// Normal equations of a weighted least-squares HeightQuadric fit, accumulated point by point.
/// Callers scale their coordinates (by the neighbourhood's radius, say) so that the system
/// stays well conditioned at any model scale, and scale the solution back.
class QuadricFit {
  public:
    /// One sample: height w at (u, v), with weight `weight`.
    void add(double u, double v, double w, double weight = 1.0);
    /// Adds the condition F = 0 with weight 1: the quadric passes through the origin (the
    /// point the frame is centred at).
    void pinOrigin() { normal_(5, 5) += 1.0; }
    /// The least-squares quadric with its first `terms` coefficients (6: all; 3: A, B, C, the
    /// form through the origin and tangent to the frame), `ridge` times the mean diagonal
    /// added to the diagonal. Nullopt when the system is not positive definite or the solution
    /// not finite.
    std::optional<HeightQuadric> solve(int terms = 6, double ridge = 0.0) const;

  private:
    Eigen::Matrix<double, 6, 6> normal_ = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> rhs_ = Eigen::Matrix<double, 6, 1>::Zero();
};

/// The quadric of a point's neighbourhood: `local` holds the neighbours' offsets (u, v, w) in
/// the point's tangent frame. Fitted with the coordinates scaled by the largest in-plane
/// distance, through the origin (the point itself as one more sample) when pinOrigin. Nullopt
/// for fewer than 6 conditions, a neighbourhood of zero extent or a singular fit.
std::optional<HeightQuadric> fitLocalQuadric(const Eigen::Vector3d* local, int count, bool pinOrigin);

/// Mean squared residuals of the least-squares height-field quadric of a point set in the PCA
/// frame of its positions (u, v divided by `scale`): uu of the heights as given; with `offsets`
/// (per point of `points`, along `directions`) added s times, the mean squared residual is
/// uu + 2 s uv + s^2 vv (the fit is linear in the heights).
struct QuadricResidual {
    double uu = 0.0, uv = 0.0, vv = 0.0;
    bool measured = false;  ///< false below 12 points (twice the quadric's coefficients)
};

/// @param[in] points    positions indexed by `members`
/// @param[in] members   the point set, `count` indices
/// @param[in] scale     divides u and v (conditioning only: the residual does not depend on it)
/// @param[in] offsets   optional, one per point of `points`
/// @param[in] directions required with offsets, one unit direction per point of `points`
QuadricResidual quadricResidual(const RowMatrixX3f& points, const int32_t* members, int64_t count, double scale,
                                const std::vector<float>* offsets = nullptr, const RowMatrixX3f* directions = nullptr);

/// The mean over centres of quadricResidual of the points within `radius` of each (centres
/// with fewer than 12 points left out; `centres` counts the others). With s = 0 the square
/// root of uu is the roughness over that window.
struct RoughnessTerms {
    double uu = 0.0, uv = 0.0, vv = 0.0;
    int centers = 0;
};

/// Parallel over the centres, summed in centre order (deterministic).
RoughnessTerms quadricRoughnessTerms(const RowMatrixX3f& points, const KdTree& tree, const RowMatrixX3f& centers,
                                     float radius, const std::vector<float>* offsets = nullptr,
                                     const RowMatrixX3f* directions = nullptr);

}  // namespace mend
