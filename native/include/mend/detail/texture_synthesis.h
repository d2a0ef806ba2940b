// Constrained texture optimization over patching units (paper 5.4; Kwatra et al. 2005 with
// the paper's constraint term): E(x) = sum_u ||x_u - z_u||^r + lambda sum_k (x(k) - x^c(k))^2.
#pragma once

#include "mend/detail/grid_search.h"
#include "mend/interrupter.h"
#include "mend/detail/patching_units.h"
#include "mend/detail/texture_grid.h"

#include <vector>

namespace mend {

struct TextureSynthesisOptions {
    /// lambda: pull of constrained points (input points with known detail) to their values,
    /// relative to one unit's sample. 4 makes a rim point follow its own value over the ~2-4
    /// overlapping units that also sample it.
    double constraintWeight = 4.0;
    /// Kwatra's robust energy ||.||^r solved by IRLS (weights (r/2)||x_u - z_u||^(r-2)); false
    /// = plain least squares (r = 2).
    bool robust = true;
    double robustExponent = 0.8;
    /// Iteration cap; the loop also stops when no match changes.
    int maxIterations = 30;
    /// In-plane turns of every source grid in the database: 2 (default) = as built and turned
    /// 180 degrees (a PCA frame's in-plane sign is arbitrary), 4 = also the quarter turns, 1 =
    /// as built only. Measured with consistent frames (DetailOptions::consistentFrames), TR /
    /// smooth mean error on the benchmark at seeds 1, 2, 3: 1 turn 1.009 (seed 1), 2 turns
    /// 1.001, 1.026, 1.019, 4 turns 0.988, 1.055, 1.041; procedural grooves (one orientation)
    /// correlate 0.33 with the truth with 2 turns, 0.23 with 4. 4 doubles the search's database
    /// (the 134k-point / 1-hole fill 0.8 -> 0.9 s).
    int rotations = 2;
    /// k of eq. 4: candidates re-ranked by eq. 5.
    int candidates = 8;
    /// Seed of the random source grids given to inner units.
    uint64_t seed = 1;
    /// false (default, the paper): rim units are matched from their known points, inner units
    /// get a random source (seeded). true: units are initialised in order of distance from the
    /// rim (jittered by up to two node steps with the seed), each matched from the values
    /// already set by the units before it. Measured on the procedural reliefs (with the output
    /// blend and histogram matching): propagation drifts to the flat parts of the source
    /// (detail ratio bumps 0.45, dents 0.40, grooves 0.62), random starts keep the relief
    /// (0.97, 0.81, 1.03; ripples 0.81 / 0.89). Session 6, with one grid orientation per hole
    /// and propagation in the coarse pass only (the fine pass starts from the coarse result):
    /// the benchmark's TR / smooth mean error at seeds 1, 2, 3 0.971, 1.003, 1.021 (without:
    /// 1.001, 1.026, 1.019), but bumps 0.92 -> 0.73 and dents 0.85 -> 0.65 detail ratio.
    bool propagateInitialization = false;
    /// k of eq. 3 for the target grids (the sources' M is used).
    int nodeNeighbors = 9;
    float nodeSigma = 0.12f;  ///< sigma_t of eq. 3 / R_G (as TextureGridOptions)
    /// In-plane orientation of the units' frames (as TextureGridOptions::frameReference).
    Eigen::Vector3f frameReference = Eigen::Vector3f::Zero();
    /// Each unit's samples are weighted by exp(-d^2 / (2 (f R_G)^2)) with d the distance to the
    /// unit's origin, in the energy and the E-step: overlaps blend over a narrow band instead of
    /// averaging whole patches (which flattens the relief). 0 = uniform (the paper).
    float centreFalloff = 0.3f;
    /// The values returned for the unconstrained points: blended from the final matches with
    /// falloff exp(-d^2 / (2 (f R_G)^2)) of this f (sharper than centreFalloff: overlapping,
    /// slightly misaligned copies are not averaged into each other, which flattens the
    /// relief), the feather keeping the seams continuous. 0 = the E-step values (x). (0.12 and
    /// 0.25 measure within 0.03 of 0.2 on the procedural reliefs.)
    float outputFalloff = 0.2f;
    /// Histogram matching of the returned unconstrained values, channel by channel, to the
    /// values of the source grids' nodes (Heeger and Bergen 1995; Kopf et al. 2007 use it against the
    /// same wash-out in texture optimization): the optimization drifts to the flat parts of the
    /// source (nearest-neighbour matches of blended grids are flatter than the blends), and the
    /// relief comes out 2-4 times too flat; the rank-preserving map restores the source's value
    /// distribution (amplitude and sign of the skew) and keeps the synthesized layout. Blended
    /// in from 0 at the constrained points to 1 at the feather's length from them (see
    /// histogramFeather), so the rim stays continuous. Applied to the output only (the energy
    /// is that of x). (Matching to the constrained ring's values instead was tried: noisier,
    /// grooves 1.30, bunny r=0.05 detail 2.9.)
    bool histogramMatching = true;
    /// Length of the histogram matching's fade-in, in unit radii R_G (the mean over the units):
    /// min(histogramFeather * R_G, histogramFeatherDepth * the hole's depth). 0 = matched up to
    /// the rim. (0 measured over the 48 benchmark cases of seeds 1-3, session 7: as many in
    /// range, 1% more accurate, but the procedural bumps and dents calmer and the dents' rim
    /// step 0.053 -> 0.07 h.)
    double histogramFeather = 1.0;
    /// The feather is at most this fraction of the hole's depth (the largest distance of an
    /// unconstrained point from the constrained ones), so that a hole only a few unit radii
    /// across still gets the sources' distribution in its middle: with the feather at R_G
    /// alone, most of a small hole's points lie in the ramp and come out calmer than their
    /// surroundings. 0 = no cap (the R_G feather alone; small positive values match nearly
    /// up to the rim). Benchmark, 48 cases of seeds 1-3 (hole radii about 5 and 11 spacings):
    /// detail ratio in range 37 -> 39, TR / smooth mean error 1.025 -> 1.016. The plane's and
    /// the torus's r = 0.1 cases do not change; the sphere's and the bunny's r = 0.1 ones move
    /// by up to 0.06 in detail ratio and 2% in error (the coarse pass's R_G is capped there
    /// too). On the 24 sphere and bunny cases: 15 in range at 0.5, 13 without the cap (0.3 and
    /// 0.7 no better in a sweep).
    double histogramFeatherDepth = 0.5;
    /// With initial values (synthesizeTexture's initialValues): pull of each unconstrained point
    /// to its initial value in the E-step, relative to one unit's sample (as constraintWeight).
    /// 0 = the initial values only choose the first matches.
    double initialWeight = 0.0;
    GridSearchOptions search;
};

struct TextureSynthesisResult {
    int channels = 0;
    /// channels x points: the synthesized value of every target point (constrained points
    /// included: they end near their known values).
    std::vector<float> values;
    /// channels x points: the output blend of the final matches at every point, constrained
    /// points included (what the matches alone say there; = values where outputFalloff is 0).
    std::vector<float> matchedValues;
    /// Per unit: matched source entry = rotations * source grid + turn (see rotations);
    /// -1 for a degenerate unit.
    std::vector<int32_t> matches;
    int iterations = 0;
    /// Energy after initialisation, then after each iteration (non-increasing).
    std::vector<double> energy;
    /// Units whose match changed in each iteration.
    std::vector<int> changedMatches;
};

/// Synthesizes channel values over the target points.
/// @param[in] positions, normals target points (the points the units index)
/// @param[in] units        patching units over them (grid origin = units.origins)
/// @param[in] constrained  one flag per target point: value known (x^c)
/// @param[in] knownValues  channels x points; read where constrained
/// @param[in] sources      source grids, same channels; channel 0 is matched (eqs. 4-5), the
///                         other channels follow the same matches and weights
/// @param[in] options      see TextureSynthesisOptions
/// @param[in] initialValues optional, channels x points: a first estimate of every point's
///                         values (e.g. a coarser synthesis). Given, the unconstrained points
///                         start from it and every unit's first match is made from it (its full
///                         grid) instead of from the known points / at random; with
///                         options.initialWeight > 0 it also stays a soft target.
/// Deterministic for a seed, whatever the thread count (units are matched in parallel into
/// per-unit slots; sums run in a fixed order).
TextureSynthesisResult synthesizeTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals,
                                         const PatchingUnits& units, const std::vector<uint8_t>& constrained,
                                         const std::vector<float>& knownValues, const TextureGrids& sources,
                                         const TextureSynthesisOptions& options = {}, Interrupter* interrupter = nullptr,
                                         const std::vector<float>* initialValues = nullptr);

}  // namespace mend
