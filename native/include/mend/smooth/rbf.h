// Multi-level compactly supported RBF interpolation (Ohtake, Belyaev, Seidel 2003, "A
// multi-scale approach to 3D scattered data interpolation with compactly supported basis
// functions"): the smooth implicit surface through a hole's influence region.
#pragma once

#include "mend/interrupter.h"
#include "mend/geometry/neighbors.h"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace mend {

struct RbfOptions {
    /// s0, the single-level support, in spacings. The finest level's support lies in
    /// (s0/2, s0]; 6 spacings keeps about 30-100 centres under each finest basis function,
    /// enough for a well-posed quadric fit and a well-conditioned system.
    double finestSupport = 6.0;
    /// s_1 = coarsestSupport * L_B (L_B the diagonal of the points' bounding box), as in Ohtake.
    double coarsestSupport = 0.75;
    /// Grid cell of level k (k < M) is s_k / cellsPerSupport: about this many centres across
    /// one support radius, so each level has a similar number of centres per basis function.
    double cellsPerSupport = 3.0;
    /// The quadric of a centre is fitted to the points within fitSupport * s_k, weighted by
    /// phi of that radius (1 is METHOD's "points within s_k"). Measured on the completion
    /// benchmark (bumpy sphere, rippled plane, bunny; 12 cases) together with tangentTerms and
    /// regionQuadric: 1 gives a geometric-mean error of 1.28x Poisson's, 0.5 gives 1.42x (the
    /// smaller fit follows the rim's bumps and extrapolates their curvature into the hole).
    double fitSupport = 1.0;
    /// The frame normal of a centre's quadric is the phi-weighted mean of the normals within
    /// its fit radius (true) instead of the centre's own normal (false). Off by default: with
    /// tangentTerms the fit finds the frame's tilt itself, and on the smooth sphere the mean
    /// normal biases the patch (8.8e-4 vs 3e-5 mean error).
    bool averageNormals = false;
    /// Fewer points than this within a centre's support: g_i is its tangent plane alone.
    int minQuadricPoints = 10;
    /// Points whose normal makes more than acos(sheetNormalCos) with the centre's normal are
    /// another sheet (the far side of a thin part, within the support of a coarse level) and do
    /// not enter the centre's quadric: fitted to both sheets, it would lie between them.
    double sheetNormalCos = 0.0;
    /// The local function g_i is the height above a quadric in the centre's normal frame.
    /// Ohtake's form is w - (A u^2 + 2B uv + C v^2): through the centre and tangent to its
    /// normal. With tangentTerms the quadric also gets linear and constant terms
    /// (w - (A u^2 + 2B uv + C v^2 + D u + E v + F)). On real detail a rim point's normal is
    /// the normal of its bump, tilted up to 30 degrees from the surface's course, and a quadric
    /// forced tangent to it tilts the patch: on the bumpy sphere with a 0.1 hole the patch sagged
    /// by 4.7e-3 (mean error 4.9e-3, Poisson 1.1e-3); with the linear terms 1.8e-3. On a smooth
    /// sphere both forms are within 3e-5.
    bool tangentTerms = true;
    /// The coarsest level's centres all use one quadric: the least-squares height field of the
    /// whole region over its PCA plane. The coarsest level alone spans the hole's interior, and
    /// one quadric over the whole ring averages the rim's detail out, where each centre's own
    /// quadric (fitted to a crescent of the ring) bends with it. Bunny with a 0.1 hole: mean
    /// error 3.3e-3 against 5.6e-3 (Poisson 3.2e-3), coverage 0.97 against 0.85.
    bool regionQuadric = true;
    /// Added to the diagonal (times phi(0) = 1) of each level's system: 0 interpolates exactly,
    /// more lets each level approximate its points (f(p_i) = -regularization * lambda_i). The
    /// tiny default only guards against coincident points. Measured (completion benchmark, 16
    /// cases, geometric mean over Poisson's error; lowest coverage): 1e-9 smooth 1.214 / TR
    /// 1.355 / 0.985; 0.01 1.174 / 1.339; 0.03 1.145 / 1.278 / 0.994; 0.1 1.135 / - / 0.968.
    /// Not the default yet: the smoother patch leaves the detail stage calmer (detail ratio in
    /// 0.8-1.25 on 11 cases instead of 13; bumpy sphere r = 0.05: 0.91 -> 0.73), which the
    /// detail tests catch. A lever for when the detail amplitude no longer leans on the patch.
    /// Session 6, smooth mean error over the default's (16 cases): regularizing every level but
    /// the finest by 0.3 gives 0.70-0.89 on all 12 procedural cases but 1.29-1.86 on the bunny
    /// (coverage 0.91-0.93 at r = 0.1); by 0.03, 0.82-1.0 and 0.95-1.07; the finest level
    /// alone (0.3) 1.0-1.08 everywhere. The ring's relief in spacings does not tell the two
    /// apart (quadric roughness over 5 spacings: bunny 0.16-0.20, bumpy sphere and torus
    /// 0.16-0.18): what does is the relief against the hole-scale shape. The RMS residual of one
    /// height-field quadric over the ring within 8 spacings of a hole, over the ring's 5-spacing
    /// roughness, is 1.2-1.8 on the plane, the sphere and the torus at r = 0.05 (a quadric plus
    /// relief) and 3.7-22 on the bunny (torus r = 0.1 4.4, asteroid 1.8-7.3, cat and horse
    /// 1.0-13): a per-hole rule on that ratio is the next thing to measure.
    double regularization = 1e-9;
    /// Added to `regularization` on every level but the finest: the coarser levels approximate
    /// their centres, the finest still interpolates the rim. Set per hole by the smooth
    /// completion (SmoothCompletionOptions::shapeRegularization); 0 = interpolate.
    double coarseRegularization = 0.0;
    /// Upper bound on the number of levels M (the formula gives about log2(L_B / s0) + 1).
    int maxLevels = 12;
};

/// The fitted implicit f = f_0 + o_1 + ... + o_M (f_0 = 0): negative below the surface
/// (against the normals), positive above. Built once, evaluated at many points; evaluation is
/// const and thread-safe.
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

    int levels() const;                       ///< M
    double support(int level) const;          ///< s_k, level in [0, M)
    std::size_t centres(int level) const;     ///< |P_k|
    /// Largest |f(p_i)| / s_k over level k's own centres after that level (a fit check).
    double residual(int level) const;

  private:
    struct Level;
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
