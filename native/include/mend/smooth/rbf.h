// Multi-level compactly supported RBF interpolation (Ohtake, Belyaev, Seidel 2003, "A
// multi-scale approach to 3D scattered data interpolation with compactly supported basis
// functions"): the smooth implicit surface through a hole's influence region.
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/interrupter.h"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace mend {

struct RbfOptions {
    /// s0, the single-level support, in spacings: the finest level's support lies in
    /// (s0/2, s0] (the supports halve from the coarsest, so s0 sets the number of levels). 6
    /// keeps about 30-100 centres under each finest basis function, enough for a well-posed
    /// quadric fit and a well-conditioned system. Larger gives fewer levels, a smoother patch
    /// that follows the rim's relief less.
    double finestSupport = 6.0;
    /// Added to the diagonal of every level's system but the finest (f(p_i) = -r lambda_i): the
    /// coarser levels approximate their centres, the finest still interpolates the rim. Set per
    /// hole by the smooth completion (SmoothCompletionOptions::shapeRegularization); 0 =
    /// interpolate.
    double coarseRegularization = 0.0;
};

/// The fitted implicit f = f_0 + o_1 + ... + o_M: negative below the surface (against the
/// normals), positive above. The coarsest support is s_1 = 0.75 L_B (L_B the diagonal of the
/// points' bounding box, as in Ohtake), s_{k+1} = s_k / 2, at most 12 levels; a level's centres
/// are one point per grid cell of s_k / 3. The local function of a centre is its height above
/// a quadric A u^2 + 2B uv + C v^2 + D u + E v + F in its normal frame, fitted (weighted by phi)
/// to the points within s_k that face its way: Ohtake's form has no linear and constant terms,
/// but on scanned detail a rim point's normal is its bump's, tilted up to 30 degrees, and a
/// quadric forced tangent to it tilts the patch. What carries the shape across the hole, where
/// only the coarse levels reach, depends on the region (more than one level):
/// - a quadric surface (the points within half a spacing RMS of one quadric): f_0 = 0 and the
///   coarsest level's centres share one algebraic quadric of the whole region, which holds
///   spheres, cylinders, ellipsoids and saddles exactly;
/// - any other shape: f_0 is a polyharmonic spline (|x| kernel and a quadratic polynomial) over
///   at most 400 of the points with off-surface conditions one spacing along their normals,
///   the interpolant of least bending, and the levels above the finest carry only lambda (they
///   interpolate what f_0 leaves at the points); the finest keeps its local quadrics, so the
///   patch meets the rim with the rim's relief.
/// A single-level fit (a region within one finest support) has f_0 = 0 and the local quadrics.
/// Built once, evaluated at many points; evaluation is const and thread-safe.
class MultiLevelRbf {
  public:
    /// Fits f to oriented points.
    /// @param[in] points N x 3 positions (the influence region), N >= 1
    /// @param[in] normals N x 3 unit normals, oriented consistently (they give f its sign)
    /// @param[in] spacing |E| of the points (sets s0)
    /// @param[in] options supports and fitting choices
    /// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
    /// Throws InputError for mismatched sizes, no points or a non-positive spacing.
    static MultiLevelRbf fit(const RowMatrixX3f& points, const RowMatrixX3f& normals, double spacing,
                             const RbfOptions& options = {}, Interrupter* interrupter = nullptr);

    MultiLevelRbf();
    ~MultiLevelRbf();
    MultiLevelRbf(MultiLevelRbf&&) noexcept;
    MultiLevelRbf& operator=(MultiLevelRbf&&) noexcept;

    /// f and optionally its gradient at many points (parallel over queries).
    /// @param[in] queries Q x 3 positions
    /// @param[out] values Q values of f
    /// @param[out] gradients Q x 3 gradients of f (may be null: not computed)
    void evaluate(PointsRef queries, std::vector<float>& values, RowMatrixX3f* gradients = nullptr) const;
    /// f at one point (convenience; batch evaluate is much faster for many points).
    double value(const Eigen::Vector3f& query) const;

    int levels() const;                    ///< M
    double support(int level) const;       ///< s_k, level in [0, M)
    std::size_t centers(int level) const;  ///< |P_k|
    /// Largest |f(p_i)| / s_k over level k's own centres after that level (a fit check).
    double residual(int level) const;
    /// Whether f_0 is the polyharmonic spline (false: f_0 = 0, a single level or a quadric region).
    bool hasBase() const;
    /// RMS distance of the points to the quadric closest to them (length units; -1 when not
    /// measured: a single-level fit). The choice between one quadric and the spline.
    double quadricResidual() const { return quadricResidual_; }

  private:
    struct Base;
    struct Level;
    std::unique_ptr<Base> base_;  ///< f_0: null = 0 (a single-level fit)
    double quadricResidual_ = -1;
    std::vector<std::unique_ptr<Level>> levels_;
};

/// Wendland's C2 function phi_s(r) = (1 - r/s)^4_+ (4r/s + 1).
inline double wendland(double r, double support) {
    const double t = r / support;
    if (t >= 1.0) return 0.0;
    const double a = 1.0 - t;
    return a * a * a * a * (4.0 * t + 1.0);
}

}  // namespace mend
