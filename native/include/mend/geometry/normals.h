// Normals: PCA estimation and consistent orientation (Hoppe et al. 1992).
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/interrupter.h"

#include <utility>

namespace mend {

struct NormalOptions {
    /// Neighbours used for the PCA plane fit. 16 balances noise (more is smoother) against
    /// thin features (fewer keeps them).
    int k = 16;
    /// Neighbours in the Riemannian graph used to propagate orientation.
    int orientK = 10;
};

/// Unit normals by PCA of each point's k nearest neighbours; orientation arbitrary.
/// Degenerate neighbourhoods (all neighbours coincident) get (0, 0, 1).
RowMatrixX3f estimateNormals(const KdTree& tree, const NormalOptions& options = {}, Interrupter* interrupter = nullptr);

/// The same from precomputed neighbourhoods of every point (itself excluded, as
/// KdTree::knnSelf gives them); the point itself is added to each plane fit.
RowMatrixX3f estimateNormals(const RowMatrixX3f& points, const Neighborhoods& neighbors,
                             Interrupter* interrupter = nullptr);

/// Flips normals in place so neighbours agree: minimum spanning tree over the kNN graph with
/// edge cost 1 - |n_i . n_j|, propagated from the highest point of each connected component,
/// whose normal is made to point up (+z): outward on a closed surface.
void orientNormals(const KdTree& tree, RowMatrixX3f& normals, const NormalOptions& options = {},
                   Interrupter* interrupter = nullptr);

/// The same over a precomputed neighbour graph (KdTree::knnSelf); only the first
/// `maxNeighbors` neighbours of each point are used as graph edges.
void orientNormals(const RowMatrixX3f& points, const Neighborhoods& neighbors, RowMatrixX3f& normals, int maxNeighbors,
                   Interrupter* interrupter = nullptr);

/// Whether given normals can be computed with: one row per point, every row finite and
/// non-zero (a scanner that wrote zeros or NaN for unknown normals fails this).
bool normalsUsable(const RowMatrixX3f& normals, std::size_t points);

/// Fraction of points whose normal faces away from (negative dot product) more of their
/// neighbours than it faces along: 0 for consistently oriented normals of a smooth surface,
/// about the flipped fraction when a few are flipped at random (0.37 for random signs).
double contradictedFraction(const RowMatrixX3f& normals, const Neighborhoods& neighbors);

/// The orientation check samples at most about this many points (every n / kOrientationSample-th
/// row): the fraction is then known to within about 0.1% (binomial standard error at 2%), far
/// inside the margin of kMaxContradictedNormals, at a cost independent of the cloud's size.
inline constexpr std::size_t kOrientationSample = 65536;

/// contradictedFraction over the sample of rows above, with each sampled point's k nearest
/// other points of the tree (normals: one per tree point).
double sampledContradictedFraction(const KdTree& tree, const RowMatrixX3f& normals, int k);

/// Above this contradicted fraction (of the orientK nearest neighbours) given normals are not
/// trusted as oriented. Consistent normals give 0 on smooth surfaces; creases sharper than 90
/// degrees and parts thinner than a spacing give some (up to 0.9% on the real models of the
/// benchmark corpus, docs/robustness.md), random signs 37%. Twice the
/// largest consistent figure: re-orienting by propagation when it is not needed flips correct
/// normals on thin parts, so the bar stays clear of consistent scans.
inline constexpr double kMaxContradictedNormals = 0.02;

/// What normalsForComputation found in usable given normals.
struct NormalsCheck {
    double contradicted = 0.0;  ///< contradictedFraction of the given normals
    bool reoriented = false;    ///< above kMaxContradictedNormals: re-oriented for the computation
};

/// Normals a computation uses: the caller's own array when it serves as it is (no copy: at
/// 10M points a copy is 120 MB), else an array of their own.
class ComputationNormals {
  public:
    ComputationNormals() = default;
    /// Normals of their own.
    explicit ComputationNormals(RowMatrixX3f owned) : owned_(std::move(owned)) {}
    /// The caller's array, which must outlive this object.
    static ComputationNormals borrowed(const RowMatrixX3f& given) {
        ComputationNormals normals;
        normals.given_ = &given;
        return normals;
    }
    const RowMatrixX3f& get() const { return given_ ? *given_ : owned_; }
    /// The normals as an array of their own (a copy of a borrowed one).
    RowMatrixX3f take() && { return given_ ? RowMatrixX3f(*given_) : std::move(owned_); }

  private:
    RowMatrixX3f owned_;
    const RowMatrixX3f* given_ = nullptr;
};

/// The normals the pipeline computes with: the given ones made unit length when they are
/// usable and consistently oriented (the given array itself when every row is unit length
/// already); usable but inconsistent ones (contradictedFraction above
/// kMaxContradictedNormals) oriented by propagation (orientNormals), with the sign most given
/// normals agree with; else estimated and oriented (computeOrientedNormals). The caller's
/// normals are never changed, so they are written back bit-identical.
/// @param[out] estimated set to whether the normals were estimated
/// @param[out] check what the orientation check found (may be null)
ComputationNormals normalsForComputation(const KdTree& tree, const RowMatrixX3f& given, const NormalOptions& options,
                                         Interrupter* interrupter, bool* estimated = nullptr,
                                         NormalsCheck* check = nullptr);

/// estimateNormals followed by orientNormals.
RowMatrixX3f computeOrientedNormals(const KdTree& tree, const NormalOptions& options = {},
                                    Interrupter* interrupter = nullptr);

}  // namespace mend
