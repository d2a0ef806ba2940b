// Detail synthesis (paper section 5): the relief of the scan copied onto the smooth completed
// points of one hole by constrained texture optimization.
#pragma once

#include "mend/detail/detail_texture.h"
#include "mend/detail/patching_units.h"
#include "mend/detail/texture_grid.h"
#include "mend/detail/texture_synthesis.h"

#include <vector>

namespace mend {

/// What moves the smooth points along their normals.
enum class DisplacementSource {
    /// The synthesized relief height (default): the source points' height above their smooth
    /// base quadric, carried by the matches made on the operator's detail texture c, so the
    /// operator (trilateral or Laplacian) decides which relief goes where. Procedural reliefs
    /// (tests, mean of 3 seeds, see detail_synthesis_test): bumps 0.86, dents 0.70, ripples
    /// 0.88, grooves 0.97 detail ratio.
    Relief,
    /// The synthesized c put back through the operator: d minimises
    /// ||A d - (c_synth - c_own)||^2 + beta ||d - relief_synth||^2, with A the operator's
    /// weights linearised over the patch and its rim (input points fixed), c_own the detail the
    /// undisplaced patch already has (same operator and curvature compensation: not counted
    /// twice), beta = (rms c / rms relief)^2 on the source (the operator's measured gain), and
    /// the trilateral weights re-evaluated on the displaced patch each pass. Measured on the
    /// same reliefs with 2 passes: bumps 0.65, dents 0.45, ripples 0.73, grooves 0.79, mean
    /// error within 3% of Relief: flatter, because the trilateral c of the source is a weak,
    /// relief-dependent band-pass (rms c / rms relief ~0.1) that the linearised inverse
    /// recovers only in part. Kept as an option, not the default.
    IntegratedDetail,
    /// The synthesized detail texture itself (the paper's p' = p + c n, sign-corrected): c is
    /// a band-pass of the relief (a point minus its neighbourhood mean), so the relief comes
    /// out several times too flat.
    DetailTexture,
};

struct DetailOptions {
    DetailTextureOptions texture;
    /// Patching units (s = 2). Larger units carry the rim's relief farther into the hole in
    /// phase (benchmark torus r = 0.1, three holes: correlation of the displacement with the true
    /// offset inside the hole -0.1..-0.2 at s = 2, +0.03..+0.12 at s = 4; TR mean error over
    /// smooth's 1.26 -> 1.10) but blend more, so the fill comes out calmer (16 cases, TR / smooth
    /// geometric mean 1.107 -> 1.045 at s = 4, but detail ratio in 0.8-1.25 on 9 of 16 instead of
    /// 13; s = 3 with maxAmplitudeGain 1.25: 1.063, 13 of 16, the sphere r = 0.05 three-hole case
    /// 0.72 -> 0.65 and torus r = 0.1 one hole 1.05 -> 1.15). Not changed for that.
    PatchingUnitOptions units;
    /// Coarse-to-fine synthesis: > 0 runs a first synthesis with patching units (and source
    /// grids) of this cluster scale s, and starts the synthesis with `units` from its result
    /// (its values make every unit's first match; TextureSynthesisOptions::initialWeight can
    /// also keep them as a soft target, measured no different at 1 and 4). The large units
    /// carry the rim's relief farther into the hole in phase, the fine pass keeps the fine
    /// units' statistics. 0 = one pass (the paper). Benchmark, 16 cases, TR / smooth mean
    /// error (geometric mean) and detail ratio in 0.8-1.25, at three seeds (0, 2, 3): one pass
    /// 1.095 / 13, 1.078 / 12, 1.080 / 12; s = 5 (1500 coarse grids) 1.049 / 13, 1.061 / 13,
    /// 1.056 / 11. Other scales at seeds 0 and 2: s = 4 1.049 / 12, 1.071 / 11; s = 6 1.019 / 12,
    /// 1.064 / 12 (s = 3 at seed 0: 1.052 / 12); s = 5 with 750 coarse grids 1.074 / 13,
    /// 1.064 / 13, 1.069 / 13. Procedural reliefs (detail_synthesis_test, 3 seeds) detail ratio
    /// bumps 0.94, dents 0.87, ripples 0.93, grooves 0.97 (one pass: 0.86, 0.70, 0.88, 0.97).
    /// Cost: the stage 11-18% longer at 1M points / 20 holes (the coarse source grids).
    double coarseClusterScale = 5.0;
    /// Iteration cap of the coarse pass (-1 = synthesis.maxIterations).
    int coarseIterations = -1;
    /// The coarse pass's source grids: at most this many, every k-th of the candidates whose
    /// larger support fits in the region around the hole (the detail texture is computed for
    /// the fine pass's region only).
    int coarseSourceGrids = 1500;
    TextureGridOptions grid;
    TextureSynthesisOptions synthesis;
    /// Orient every grid of the hole (sources and units, both passes) along one direction: the
    /// influence region's principal axis, projected onto each tangent plane (the grid and
    /// synthesis frameReference options are set from it). false (before session 6): each grid's
    /// own principal axes, which for a round neighbourhood are arbitrary, so a copy landed at a
    /// random rotation and oriented relief (ripples, grooves) did not continue in phase.
    /// Measured: correlation of the displacement with the true relief over the hole,
    /// procedural reliefs (detail_synthesis_test, 3 seeds), PCA / consistent: ripples
    /// 0.16 / 0.34, grooves 0.06 / 0.33, bumps 0.18 / 0.24, dents 0.26 / 0.32. Benchmark, 16
    /// cases, TR / smooth mean error (geometric mean) at seeds 1, 2, 3: 1.045, 1.057, 1.051 ->
    /// 1.001, 1.026, 1.019, detail ratio in 0.8-1.25 on 13, 13, 11 -> 13, 13, 13 of 16.
    bool consistentFrames = true;
    DisplacementSource displacement = DisplacementSource::Relief;
    /// Match grids (eqs. 4-5) on the relief height (true) or on the operator's detail texture
    /// (false, default, the paper); the other channel follows the same matches.
    bool matchOnRelief = false;
    /// Add to the displacement near the rim the difference between the constrained points'
    /// height above the smooth patch (measured from their 8 nearest smooth points) and the
    /// displacement the final matches give there (interpolated from the 8 nearest constrained
    /// points, faded out over R_C). Their own relief (height above a base quadric of input
    /// points only) is one-sided at the rim and does not sit on the patch, and the matches are
    /// made on c: without it the fill steps at the rim (procedural bumps / dents, mean over 3
    /// seeds: 0.20 / 0.30 |E| without, 0.13 / 0.19 with, the true surface 0.10 / 0.16).
    bool rimCorrection = true;
    /// rimCorrection's h_k: measure each constrained point's height above the patch (true), or
    /// take it as 0 (false, default), because the smooth completion's patch passes through the
    /// ring it was fitted to. Then h_k is the patch's own error next to the input, 0.05-0.08
    /// spacings on the benchmark's plane and sphere, while its estimate from the nearest
    /// patch points' tangent planes scatters by 0.11-0.17 spacings RMS (a local quadric of them
    /// by 0.15-0.16). Benchmark, 48 cases (seeds 1-3): TR / smooth mean error 1.041 -> 1.025
    /// (geometric mean), detail ratio in range on 37 of 48 either way; within one spacing of
    /// the input, the plane's r = 0.1 hole 0.151 -> 0.090 spacings (smooth 0.081). A patch that
    /// does not pass through the rim (the unit tests' flat patches) needs true.
    bool measureRimHeight = false;
    /// Measure the detail and relief of the constrained points and the relief the smooth patch
    /// already has on the same footing: both on the input around the hole joined with the
    /// smooth patch (so a rim point's base quadric is two-sided, as a source's is), and move the
    /// smooth points by the synthesized relief minus their own. The patch interpolates the rim,
    /// so near the rim it carries the rim's relief: adding the copied relief on top of it
    /// counted that relief twice (benchmark plane / torus r = 0.1: displacement and true
    /// offset correlated -0.44 / -0.59 within one spacing of the rim; +0.3 with this). The
    /// patch's own relief far from the rim is its shape's misfit to the base quadric plus any
    /// sag the rim's bumps put in it, so it is subtracted everywhere (fading the subtraction
    /// out over 1-2 R_C measured worse on the plane, sphere and torus, better only on the
    /// bunny r = 0.1, by 2%). Single-hole TR mean error over smooth's, before / after (with
    /// rimTaper): plane 1.19 / 1.08, sphere 1.22 / 0.90, torus 1.11 / 0.98 (r = 0.05).
    bool reliefOnPatch = true;
    /// Fade the displacement in from 0 at the input to full at rimTaper * R_C from it
    /// (smoothstep of the distance to the nearest input point): the smooth patch interpolates
    /// the input, so next to it the true surface is within the patch's own error, while the
    /// copied relief there is at most loosely continued from the rim (benchmark, within one
    /// spacing of the input: true offset 4.9e-4, displacement rms 1.2e-3, uncorrelated, on the
    /// plane r = 0.1). Applied before boundAmplitude and rimCorrection. Lowered TR's mean error
    /// on all 8 single-hole cases by 1-12%. 0 = no fade.
    double rimTaper = 1.0;
    /// IntegratedDetail: linearise-and-solve passes; each pass re-evaluates the operator on the
    /// patch as displaced so far (the trilateral weights depend on the relief).
    int integrationPasses = 2;
    /// IntegratedDetail: scale the solution to the RMS of the synthesized relief (the solve
    /// damps the bands the operator responds little to).
    bool matchReliefAmplitude = true;
    /// Scale the displacements down so that the fill is no rougher than the surface
    /// around the hole: roughness = RMS residual of local quadrics fitted over roughnessWindow
    /// spacings (the relief's scale), over the patch's points well inside the hole against the
    /// constrained ring. Sources farther away can be rougher than a small hole's surroundings
    /// (bunny: detail ratio 2.3-4.2 without the bound), and the smooth patch has roughness of
    /// its own.
    bool boundAmplitude = true;
    /// Window of boundAmplitude's roughness, in spacings: 5, the window of the detail ratio the
    /// tests and the benchmark score (a quadric over ~80 points, wider than the relief's
    /// features, narrower than the hole-scale shape).
    double roughnessWindow = 5.0;
    /// boundAmplitude also raises a fill calmer than the ring, by at most this factor (1, the
    /// default: only ever scaled down). The synthesis blends overlapping copies and comes out
    /// calmer than its sources (benchmark sphere r = 0.05, three holes: fills 0.73-0.86 of their
    /// ring's roughness, the bound inactive, detail ratio 0.72). Raising to the ring costs
    /// accuracy where the copied relief is uncorrelated with the truth, and overshoots where the
    /// truth is calmer than the ring. Measured, TR: 1.5 puts all 12 plane / sphere / torus cases
    /// in 0.8-1.25 (that sphere case 0.93) at TR / smooth 1.055 -> 1.082 (geometric mean) but the
    /// bunny r = 0.05 (ring 2.5x the truth) goes from 1.6x to 2.1x smooth's error, detail 2.0.
    double maxAmplitudeGain = 1.0;
    /// Source grids are taken among this many input points nearest the hole's centroid (all
    /// points when the cloud is smaller): local sources are the relevant ones and the cost of
    /// the stage stays independent of the cloud's size.
    int maxSourceGrids = 6000;
};

struct DetailTimings {
    double texture = 0, units = 0, grids = 0, synthesis = 0, total = 0;  ///< seconds
};

struct DetailResult {
    /// Per smooth point: synthesized detail texture (same convention as inputDetail).
    std::vector<float> smoothDetail;
    /// Per smooth point: synthesized relief height (length units).
    std::vector<float> smoothRelief;
    /// Per smooth point: the detail texture the undisplaced smooth patch has of its own (same
    /// operator and compensation; filled for IntegratedDetail).
    std::vector<float> smoothOwnDetail;
    /// Per smooth point: its own relief height on the joined cloud (reliefOnPatch; else 0).
    std::vector<float> smoothOwnRelief;
    /// Per smooth point: the displacement applied along its normal (see DisplacementSource).
    std::vector<float> displacement;
    /// p' = p + displacement * n, one row per smooth point.
    RowMatrixX3f displacedPositions;
    /// Detail texture of every input point; 0 outside the evaluated region around the hole
    /// (inputDetailComputed tells which were evaluated).
    std::vector<float> inputDetail;
    std::vector<uint8_t> inputDetailComputed;
    /// Factor applied by DetailOptions::boundAmplitude (1 = not bounded).
    double amplitudeScale = 1.0;
    int iterations = 0;
    std::vector<double> energy;  ///< after initialisation, then per iteration
    int sourceGridCount = 0;
    int unitCount = 0;
    DetailTimings timings;
};

/// Synthesizes detail over the smooth completion of one hole.
/// @param[in] inputPositions, inputNormals the scan (unit, oriented normals)
/// @param[in] inputTree        kd-tree over inputPositions
/// @param[in] influenceRegion  input points around the hole: the constrained points
/// @param[in] smoothPoints, smoothNormals smooth completed points and their unit normals
/// @param[in] spacing          |E|, mean nearest-neighbour distance of the input
/// @param[in] options          stage options (defaults scale with spacing)
/// @param[in] interrupter      progress / cancel (may be null)
DetailResult synthesizeDetail(const RowMatrixX3f& inputPositions, const RowMatrixX3f& inputNormals,
                              const KdTree& inputTree, const std::vector<int32_t>& influenceRegion,
                              const RowMatrixX3f& smoothPoints, const RowMatrixX3f& smoothNormals, double spacing,
                              const DetailOptions& options = {}, Interrupter* interrupter = nullptr);

}  // namespace mend
