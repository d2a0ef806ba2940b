// Constrained texture optimization over patching units (paper 5.4; Kwatra et al. 2005 with
// the paper's constraint term): E(x) = sum_u ||x_u - z_u||^r + lambda sum_k (x(k) - x^c(k))^2.
#pragma once

#include "mend/detail/grid_search.h"
#include "mend/detail/patching_units.h"
#include "mend/detail/texture_grid.h"
#include "mend/interrupter.h"

#include <memory>
#include <vector>

namespace mend {

struct TextureSynthesisOptions {
    /// lambda: pull of constrained points (input points with known detail) to their values,
    /// relative to one unit's sample. 4 makes a rim point follow its own value over the ~2-4
    /// overlapping units that also sample it; larger ties the fill closer to the rim's own
    /// texture, smaller lets the copies override it.
    double constraintWeight = 4.0;
    /// Iteration cap; the loop also stops when no match changes.
    int maxIterations = 30;
    /// Seed of the random source grids given to units with no known point.
    uint64_t seed = 1;
    /// In-plane orientation of the units' frames (as TextureGridOptions::frameReference).
    Eigen::Vector3f frameReference = Eigen::Vector3f::Zero();
};

struct TextureSynthesisResult {
    int channels = 0;
    /// channels x points: the synthesized value of every target point (constrained points
    /// included: they end near their known values).
    std::vector<float> values;
    /// channels x points: the output blend of the final matches at every point, constrained
    /// points included (what the matches alone say there).
    std::vector<float> matchedValues;
    /// Per unit: matched source entry = 2 * source grid + turn (as built, or turned 180
    /// degrees); -1 for a degenerate unit.
    std::vector<int32_t> matches;
    int iterations = 0;
    /// Energy after initialisation, then after each iteration (non-increasing).
    std::vector<double> energy;
    /// Units whose match changed in each iteration.
    std::vector<int> changedMatches;
};

/// The optimization's steps, for a caller that drives them (and for tests); synthesizeTexture
/// runs them in the order the paper gives. Kwatra's robust energy ||.||^0.8 is minimized by
/// iteratively reweighted least squares: the M step picks each unit's nearest source grid for
/// the current values, the reweighting sets each unit's weight (r/2) ||x_u - z_u||^(r-2), and
/// the E step is the weighted least-squares solve for the values with the matches fixed.
/// Each unit's samples are also weighted by a Gaussian falloff about its origin (sigma 0.3 R_G),
/// so that overlaps blend over a narrow band instead of averaging whole patches, which flattens
/// the relief.
class TextureOptimizer {
  public:
    /// @param[in] positions, normals target points (the points the units index)
    /// @param[in] units        patching units over them (grid origin = units.origins)
    /// @param[in] constrained  one flag per target point: value known (x^c)
    /// @param[in] knownValues  channels x points; read where constrained
    /// @param[in] sources      source grids, same channels; channel 0 is matched (eqs. 4-5), the
    ///                         other channels follow the same matches and weights
    /// The arrays are referenced, not copied: they must outlive the optimizer.
    /// Throws InputError for mismatched sizes or no source grids.
    TextureOptimizer(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const PatchingUnits& units,
                     const std::vector<uint8_t>& constrained, const std::vector<float>& knownValues,
                     const TextureGrids& sources, const TextureSynthesisOptions& options = {});
    ~TextureOptimizer();
    TextureOptimizer(TextureOptimizer&&) noexcept;
    TextureOptimizer& operator=(TextureOptimizer&&) noexcept;

    /// First values and matches: constrained points take their known values. Without initial
    /// values, a unit with known points is matched from a grid of those points only (eq. 3
    /// over them), a unit without any gets a random source (seeded; drawn in unit order). With
    /// initial values (channels x points, e.g. a coarser synthesis) the unconstrained points
    /// start from them and every unit is matched from its full grid of them. Then one
    /// reweighting and one E step.
    void initialise(const std::vector<float>* initialValues = nullptr);
    /// Each unit's nearest source for the current values (eq. 4 candidates, the best by eq. 5),
    /// kept only when it lowers the unit's term, so the energy cannot rise. Returns how many
    /// matches changed.
    int mStep();
    /// IRLS weights of the units from their current distances: (r/2) ||x_u - z_u||^(r-2),
    /// floored at a millionth of the sources' mean square per point.
    void reweight();
    /// Every point the weighted mean of the samples of the matched units covering it and, if
    /// constrained, its known value with weight lambda (the least-squares minimizer for fixed
    /// matches and weights). Each point's sums run in unit order: deterministic.
    void eStep();
    /// E(x) for the current values and matches.
    double energy() const;

    /// channels x points: the current values.
    const std::vector<float>& values() const;
    /// Per unit: the current match (see TextureSynthesisResult::matches).
    const std::vector<int32_t>& matches() const;
    /// The result of the steps so far: the unconstrained values replaced by a sharper blend of
    /// the final matches (falloff sigma 0.2 R_G: overlapping, slightly misaligned copies are not
    /// averaged into each other), then histogram-matched channel by channel to the sources'
    /// node values (Heeger and Bergen 1995): nearest-neighbour matches of blended grids are
    /// flatter than the blends, and the rank-preserving map restores the sources' amplitude
    /// and skew. The matching fades in from the constrained points over min(R_G, half the
    /// hole's depth) so that the rim stays continuous. Energies and iterations are the
    /// caller's to fill in.
    TextureSynthesisResult output() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Synthesizes channel values over the target points: initialise, then up to
/// options.maxIterations rounds of M step, reweighting and E step until no match changes.
/// Arguments as for TextureOptimizer; initialValues as for TextureOptimizer::initialise.
/// Deterministic for a seed, whatever the thread count (units are matched in parallel into
/// per-unit slots; sums run in a fixed order).
TextureSynthesisResult synthesizeTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals,
                                         const PatchingUnits& units, const std::vector<uint8_t>& constrained,
                                         const std::vector<float>& knownValues, const TextureGrids& sources,
                                         const TextureSynthesisOptions& options = {},
                                         Interrupter* interrupter = nullptr,
                                         const std::vector<float>* initialValues = nullptr);

}  // namespace mend
