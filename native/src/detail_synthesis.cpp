#include "mend/detail_synthesis.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace mend {
namespace {

double secondsSince(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// Input points near the hole: source candidates (the maxSources nearest the smooth points'
/// centroid) and the region whose detail is needed (their grid supports plus the constraints).
struct SourceRegion {
    std::vector<int32_t> candidates;
    std::vector<int32_t> detailPoints;
};

SourceRegion selectRegion(const KdTree& tree, const RowMatrixX3f& smoothPoints, const std::vector<int32_t>& influence,
                          int maxSources, float supportRadius) {
    SourceRegion region;
    const Eigen::RowVector3f centroid = smoothPoints.colwise().mean();
    const int take = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(std::max(1, maxSources)), tree.size()));
    const Neighborhoods nearest = tree.knn(centroid, take);
    region.candidates.assign(nearest.indices.begin(), nearest.indices.end());
    const float ballRadius = nearest.distances2.empty() ? 0.0f : std::sqrt(nearest.distances2.back());
    const Neighborhoods detail = tree.radius(centroid, ballRadius + 1.5f * supportRadius);
    std::vector<uint8_t> chosen(tree.size(), 0);
    for (const int32_t i : detail.indices) chosen[static_cast<std::size_t>(i)] = 1;
    for (const int32_t i : influence) chosen[static_cast<std::size_t>(i)] = 1;
    for (std::size_t i = 0; i < chosen.size(); ++i)
        if (chosen[i]) region.detailPoints.push_back(static_cast<int32_t>(i));
    return region;
}

}  // namespace

DetailResult synthesizeDetail(const RowMatrixX3f& inputPositions, const RowMatrixX3f& inputNormals,
                              const KdTree& inputTree, const std::vector<int32_t>& influenceRegion,
                              const RowMatrixX3f& smoothPoints, const RowMatrixX3f& smoothNormals, double spacing,
                              const DetailOptions& options, Interrupter* interrupter) {
    StageScope stage(interrupter, "detail synthesis");
    const auto start = std::chrono::steady_clock::now();
    const std::size_t inputCount = static_cast<std::size_t>(inputPositions.rows());
    const std::size_t smoothCount = static_cast<std::size_t>(smoothPoints.rows());
    if (inputNormals.rows() != inputPositions.rows() || inputTree.size() != inputCount)
        throw InputError("synthesizeDetail: input positions, normals and tree differ in count");
    if (smoothNormals.rows() != smoothPoints.rows()) throw InputError("synthesizeDetail: smooth points and normals differ in count");
    if (!(spacing > 0.0)) throw InputError("synthesizeDetail: spacing must be positive");
    for (const int32_t i : influenceRegion)
        if (i < 0 || static_cast<std::size_t>(i) >= inputCount) throw InputError("synthesizeDetail: influence index out of range");

    DetailResult result;
    result.displacedPositions = smoothPoints;
    result.inputDetail.assign(inputCount, 0.0f);
    result.inputDetailComputed.assign(inputCount, 0);
    result.smoothDetail.assign(smoothCount, 0.0f);
    result.smoothRelief.assign(smoothCount, 0.0f);
    result.displacement.assign(smoothCount, 0.0f);
    if (smoothCount == 0 || inputCount < 16) return result;
    const float supportRadius = static_cast<float>((options.units.clusterScale + options.units.overlapScale) * spacing);

    // 1. Detail texture of the input around the hole.
    auto t = std::chrono::steady_clock::now();
    const SourceRegion region = selectRegion(inputTree, smoothPoints, influenceRegion, options.maxSourceGrids, supportRadius);
    const DetailTexture texture = computeDetailTexture(inputPositions, inputNormals, inputTree, region.detailPoints,
                                                       options.texture, interrupter);
    std::vector<float> relief(inputCount, 0.0f);
    for (std::size_t r = 0; r < region.detailPoints.size(); ++r) {
        const std::size_t i = static_cast<std::size_t>(region.detailPoints[r]);
        result.inputDetail[i] = texture.detail[r];
        result.inputDetailComputed[i] = 1;
        relief[i] = texture.relief[r];
    }
    result.timings.texture = secondsSince(t);

    // 2. Source grids: candidates whose grid support covers no smooth completed point.
    t = std::chrono::steady_clock::now();
    const KdTree smoothTree(smoothPoints);
    std::vector<int32_t> sourceCenters;
    const float clearance2 = 2.0f * supportRadius * supportRadius;  // the grid square's corner
    for (const int32_t i : region.candidates)
        if (smoothTree.nearest(inputPositions.row(i).transpose()).second > clearance2) sourceCenters.push_back(i);
    std::sort(sourceCenters.begin(), sourceCenters.end());
    // Channel 0 is the one matched; the result reads the channels back by name below.
    const int detailChannel = options.matchOnRelief ? 1 : 0, reliefChannel = 1 - detailChannel;
    std::vector<const float*> channelOrder(2);
    channelOrder[static_cast<std::size_t>(detailChannel)] = result.inputDetail.data();
    channelOrder[static_cast<std::size_t>(reliefChannel)] = relief.data();
    const TextureGrids sources = buildTextureGrids(inputPositions, inputNormals, inputTree, sourceCenters, supportRadius,
                                                   channelOrder, options.grid, interrupter);
    result.sourceGridCount = static_cast<int>(sources.size());
    if (sources.size() == 0) throw InputError("synthesizeDetail: no input region far enough from the hole to copy detail from");
    result.timings.grids = secondsSince(t);

    // 3. Patching units over the constrained points followed by the smooth points.
    t = std::chrono::steady_clock::now();
    const std::size_t constrainedCount = influenceRegion.size();
    const std::size_t targetCount = constrainedCount + smoothCount;
    RowMatrixX3f targetPositions(static_cast<Eigen::Index>(targetCount), 3), targetNormals(static_cast<Eigen::Index>(targetCount), 3);
    std::vector<uint8_t> constrained(targetCount, 0);
    std::vector<float> known(2 * targetCount, 0.0f);
    for (std::size_t c = 0; c < constrainedCount; ++c) {
        const int32_t i = influenceRegion[c];
        targetPositions.row(static_cast<Eigen::Index>(c)) = inputPositions.row(i);
        targetNormals.row(static_cast<Eigen::Index>(c)) = inputNormals.row(i);
        constrained[c] = 1;
        known[detailChannel * targetCount + c] = result.inputDetail[static_cast<std::size_t>(i)];
        known[reliefChannel * targetCount + c] = relief[static_cast<std::size_t>(i)];
    }
    targetPositions.bottomRows(static_cast<Eigen::Index>(smoothCount)) = smoothPoints;
    targetNormals.bottomRows(static_cast<Eigen::Index>(smoothCount)) = smoothNormals;
    const PatchingUnits units = buildPatchingUnits(targetPositions, static_cast<int32_t>(constrainedCount), spacing,
                                                   options.units, interrupter);
    result.unitCount = static_cast<int>(units.size());
    result.timings.units = secondsSince(t);

    // 4. Constrained texture optimization.
    t = std::chrono::steady_clock::now();
    const TextureSynthesisResult synthesis = synthesizeTexture(targetPositions, targetNormals, units, constrained, known,
                                                               sources, options.synthesis, interrupter);
    result.iterations = synthesis.iterations;
    result.energy = synthesis.energy;
    result.timings.synthesis = secondsSince(t);

    // 5. Displacement along the normals.
    for (std::size_t s = 0; s < smoothCount; ++s) {
        result.smoothDetail[s] = synthesis.values[detailChannel * targetCount + constrainedCount + s];
        result.smoothRelief[s] = synthesis.values[reliefChannel * targetCount + constrainedCount + s];
        result.displacement[s] = options.displacement == DisplacementSource::Relief ? result.smoothRelief[s] : result.smoothDetail[s];
        result.displacedPositions.row(static_cast<Eigen::Index>(s)) += result.displacement[s] * smoothNormals.row(static_cast<Eigen::Index>(s));
    }
    result.timings.total = secondsSince(start);
    return result;
}

}  // namespace mend
