// Detail synthesis (paper section 5): the relief of the scan copied onto the smooth completed
// points of one hole by constrained texture optimization.
#pragma once

#include "mend/detail/detail_texture.h"
#include "mend/detail/patching_units.h"
#include "mend/detail/texture_grid.h"
#include "mend/detail/texture_synthesis.h"
#include "mend/geometry/point_map.h"

#include <string>
#include <vector>

namespace mend {

/// Parameters of the detail stage. The new points move along their normals by the relief
/// height copied with the matches (the source points' height above their smooth base quadric),
/// the matches being made on the operator's detail texture c, so the operator decides which
/// relief goes where. The relief of the constrained points and the relief the smooth patch
/// already has are measured on the input around the hole joined with the patch (the patch
/// interpolates the rim, so near the rim it carries the rim's relief), and each new point moves
/// by the copied relief minus its own. The displacement fades in from the input over one unit
/// radius, is scaled so that the fill is no rougher than the surface right beside the hole (local
/// quadric residuals over 5 spacings: the patch's inside measured joined with the input, against
/// the input centred within 2 spacings of the patch), and is corrected near the rim so that the
/// fill meets the rim without a step. A patch without an inside (fewer than 8 points farther than
/// 2 spacings from the input) gets none. Every grid of a hole is oriented along the influence
/// region's principal axis, so that oriented relief (ripples, grooves) continues across the rim
/// in phase.
struct DetailOptions {
    DetailTextureOptions texture;
    /// Patching units of the (fine) synthesis: s = 2, as the paper.
    PatchingUnitOptions units;
    /// Coarse-to-fine synthesis: > 0 runs a first synthesis with patching units (and source
    /// grids) of this cluster scale s, and starts the fine synthesis from its result (its
    /// values make every unit's first match): the large units carry the rim's relief farther
    /// into the hole in phase, the fine pass keeps the fine units' statistics. 0 = one pass (the
    /// paper; the detail stage then takes about 15% less time).
    double coarseClusterScale = 5.0;
    TextureGridOptions grid;
    TextureSynthesisOptions synthesis;
    /// The amplitude bound also raises a fill calmer than the rim band around the hole, by at most
    /// this factor (1: only ever scaled down). The synthesis blends overlapping copies and can
    /// come out calmer than its sources; raising it costs accuracy where the copied relief does
    /// not match the truth's phase.
    double maxAmplitudeGain = 1.0;
    /// Source grids are taken among this many input points nearest the hole's centroid (all
    /// points when the cloud is smaller): local sources are the relevant ones, and the stage's
    /// cost stays independent of the cloud's size. More gives the synthesis more to choose
    /// from at a linear cost.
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
    /// Per smooth point: its own relief height, measured on the input joined with the patch.
    std::vector<float> smoothOwnRelief;
    /// Per smooth point: the displacement applied along its normal.
    std::vector<float> displacement;
    /// p' = p + displacement * n, one row per smooth point.
    RowMatrixX3f displacedPositions;
    /// Factor of the amplitude bound (1 = not bounded).
    double amplitudeScale = 1.0;
    /// Mean |L d| / spacing of the final displacement: its low-pass part over 5 spacings
    /// (LowPassOperator) left after the removal.
    double lowPassLeft = 0.0;
    /// The rim band's relief measure in spacings (see synthesizeDetail) and the amplitude chosen
    /// from it, in words ("relief measured ..." or "none: ...").
    double ringRelief = 0.0;
    std::string amplitudeReason;
    /// Empty, or why the displacement was dropped and the smooth patch kept.
    std::string fallback;
    int iterations = 0;
    std::vector<double> energy;  ///< after initialisation, then per iteration
    int sourceGridCount = 0;
    int unitCount = 0;
    DetailTimings timings;
};

/// The detail texture and relief height of some input points (what the detail stage reads
/// around the holes, computed once for many holes), one entry per point.
struct InputTexture {
    std::vector<PointIndex> points;  ///< the evaluated input points, increasing
    std::vector<float> detail;       ///< per entry: detail texture c (DetailTexture::detail)
    std::vector<float> relief;       ///< per entry: relief height (DetailTexture::relief), length units
    PointMap entries;                ///< input point -> its entry
    std::size_t cloudSize = 0;       ///< points of the input cloud
};

/// The texture of `points` (input indices, in any order, repeats allowed) of the cloud,
/// evaluated in one call.
InputTexture computeInputTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const KdTree& tree,
                                 const std::vector<PointIndex>& points, const DetailTextureOptions& options = {},
                                 Interrupter* interrupter = nullptr);

/// The input points (sorted) whose texture synthesizeDetail reads for one hole: its source
/// candidates' ball with their grids' support, and the influence region. Arguments as for
/// synthesizeDetail.
std::vector<PointIndex> detailRegion(const KdTree& inputTree, const std::vector<PointIndex>& influenceRegion,
                                     const RowMatrixX3f& smoothPoints, double spacing,
                                     const DetailOptions& options = {});

/// Synthesizes detail over the smooth completion of one hole. A patch without an inside (fewer
/// than 8 points farther than 2 spacings from the input: a hole a few spacings across) keeps its
/// smooth shape, amplitudeScale 0 and amplitudeReason saying so.
/// @param[in] inputPositions, inputNormals the scan (unit, oriented normals)
/// @param[in] inputTree        kd-tree over inputPositions
/// @param[in] influenceRegion  input points around the hole: the constrained points
/// @param[in] smoothPoints, smoothNormals smooth completed points and their unit normals
/// @param[in] spacing          |E|, mean nearest-neighbour distance of the input
/// @param[in] options          stage options (defaults scale with spacing)
/// @param[in] interrupter      progress / cancel (may be null)
/// @param[in] texture          the input's texture covering detailRegion (shared by the holes of
///                             one fill), or null: computed here over detailRegion
DetailResult synthesizeDetail(const RowMatrixX3f& inputPositions, const RowMatrixX3f& inputNormals,
                              const KdTree& inputTree, const std::vector<PointIndex>& influenceRegion,
                              const RowMatrixX3f& smoothPoints, const RowMatrixX3f& smoothNormals, double spacing,
                              const DetailOptions& options = {}, Interrupter* interrupter = nullptr,
                              const InputTexture* texture = nullptr);

}  // namespace mend
