// Detail synthesis (paper section 5): the relief of the scan copied onto the smooth completed
// points of one hole by constrained texture optimization.
#pragma once

#include "mend/detail_texture.h"
#include "mend/patching_units.h"
#include "mend/texture_grid.h"
#include "mend/texture_synthesis.h"

#include <vector>

namespace mend {

/// What moves the smooth points along their normals.
enum class DisplacementSource {
    /// The synthesized relief height (the source points' height above their smooth base
    /// quadric, carried by the same matches as the detail texture). Reproduces the source's
    /// relief amplitude.
    Relief,
    /// The synthesized detail texture itself (the paper's p' = p + c n, sign-corrected). The
    /// detail is a band-pass of the relief (a point minus its neighbourhood mean), so the
    /// relief comes out several times too flat (random bumps: detail ratio 0.04 vs 0.17).
    DetailTexture,
};

struct DetailOptions {
    DetailTextureOptions texture;
    PatchingUnitOptions units;
    TextureGridOptions grid;
    TextureSynthesisOptions synthesis;
    DisplacementSource displacement = DisplacementSource::Relief;
    /// Match grids (eqs. 4-5) on the relief height (true) or on the detail texture (false, the
    /// paper); the other channel follows the same matches. Measured on random dents: matching
    /// the detail texture gives a detail ratio ~0.17 with the relief's sign lost; see report.
    bool matchOnRelief = true;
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
    /// Per smooth point: the displacement applied along its normal (see DisplacementSource).
    std::vector<float> displacement;
    /// p' = p + displacement * n, one row per smooth point.
    RowMatrixX3f displacedPositions;
    /// Detail texture of every input point; 0 outside the evaluated region around the hole
    /// (inputDetailComputed tells which were evaluated).
    std::vector<float> inputDetail;
    std::vector<uint8_t> inputDetailComputed;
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
