#include "mend/detail/detail_synthesis.h"

#include "mend/geometry/principal_axes.h"
#include "mend/geometry/roughness.h"

#include <Eigen/SparseCore>
#include <Eigen/SparseCholesky>
#include <Eigen/Dense>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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
    std::vector<int32_t> candidates;  ///< nearest the centroid first
    std::vector<float> candidateDistances;
    std::vector<int32_t> detailPoints;  ///< the input points within detailRadius of the centroid, and the influence region
    float detailRadius = 0.0f;
};

SourceRegion selectRegion(const KdTree& tree, const RowMatrixX3f& smoothPoints, const std::vector<int32_t>& influence,
                          int maxSources, float supportRadius) {
    SourceRegion region;
    const Eigen::RowVector3f centroid = smoothPoints.colwise().mean();
    const int take = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(std::max(1, maxSources)), tree.size()));
    const Neighborhoods nearest = tree.knn(centroid, take);
    region.candidates.assign(nearest.indices.begin(), nearest.indices.end());
    for (const float d2 : nearest.distances2) region.candidateDistances.push_back(std::sqrt(d2));
    const float ballRadius = nearest.distances2.empty() ? 0.0f : std::sqrt(nearest.distances2.back());
    region.detailRadius = ballRadius + 1.5f * supportRadius;
    const Neighborhoods detail = tree.radius(centroid, region.detailRadius);
    std::vector<uint8_t> chosen(tree.size(), 0);
    for (const int32_t i : detail.indices) chosen[static_cast<std::size_t>(i)] = 1;
    for (const int32_t i : influence) chosen[static_cast<std::size_t>(i)] = 1;
    for (std::size_t i = 0; i < chosen.size(); ++i)
        if (chosen[i]) region.detailPoints.push_back(static_cast<int32_t>(i));
    return region;
}

/// The operator's linearised action on displacements of the smooth points (rows firstSmooth..
/// of the target cloud): (A d)_i = d_i - sum_j w_ij <n_i, n_j> d_j over the smooth neighbours
/// j (constrained input neighbours do not move: d_j = 0).
Eigen::SparseMatrix<double> operatorMatrix(const RowMatrixX3f& normals, std::size_t firstSmooth, const OperatorStencil& stencil,
                                           std::size_t count) {
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(static_cast<std::size_t>(stencil.offsets[count]) + count);
    for (std::size_t i = 0; i < count; ++i) {
        const Eigen::Index row = static_cast<Eigen::Index>(i);
        entries.emplace_back(row, row, 1.0);
        const Eigen::Vector3f n = normals.row(static_cast<Eigen::Index>(firstSmooth + i)).transpose();
        for (int64_t e = stencil.offsets[i]; e < stencil.offsets[i + 1]; ++e) {
            const int32_t j = stencil.neighbors[static_cast<std::size_t>(e)];
            if (static_cast<std::size_t>(j) < firstSmooth) continue;
            entries.emplace_back(row, static_cast<Eigen::Index>(static_cast<std::size_t>(j) - firstSmooth),
                                 -double(stencil.weights[static_cast<std::size_t>(e)]) * n.dot(normals.row(j).transpose()));
        }
    }
    Eigen::SparseMatrix<double> matrix(static_cast<Eigen::Index>(count), static_cast<Eigen::Index>(count));
    matrix.setFromTriplets(entries.begin(), entries.end());
    return matrix;
}

/// argmin_d ||A d - b||^2 + beta ||d - anchor||^2 (normal equations, LDLT: deterministic).
std::vector<float> solveAnchored(const Eigen::SparseMatrix<double>& a, const Eigen::VectorXd& b, const Eigen::VectorXd& anchor,
                                 double beta) {
    Eigen::SparseMatrix<double> identity(a.rows(), a.cols());
    identity.setIdentity();
    const Eigen::SparseMatrix<double> normal = Eigen::SparseMatrix<double>(a.transpose() * a) + beta * identity;
    const Eigen::VectorXd rhs = a.transpose() * b + beta * anchor;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal);
    if (solver.info() != Eigen::Success) throw InputError("synthesizeDetail: the detail integration system is singular");
    const Eigen::VectorXd d = solver.solve(rhs);
    std::vector<float> out(static_cast<std::size_t>(d.size()));
    for (Eigen::Index i = 0; i < d.size(); ++i) out[static_cast<std::size_t>(i)] = std::isfinite(d[i]) ? static_cast<float>(d[i]) : 0.0f;
    return out;
}

double rootMeanSquare(const float* values, std::size_t count) {
    double sum = 0.0;
    for (std::size_t i = 0; i < count; ++i) sum += double(values[i]) * values[i];
    return count ? std::sqrt(sum / double(count)) : 0.0;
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
    // Coarse-to-fine: a first synthesis with units (and source grids) of coarseClusterScale.
    const bool coarseToFine = options.coarseClusterScale > 0.0;
    const float coarseSupportRadius =
        coarseToFine ? static_cast<float>((options.coarseClusterScale + options.units.overlapScale) * spacing) : 0.0f;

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

    // One in-plane orientation for every grid of the hole.
    TextureGridOptions gridOptions = options.grid;
    TextureSynthesisOptions synthesisOptions = options.synthesis;
    if (options.consistentFrames && influenceRegion.size() >= 3) {
        const Eigen::Vector3f axis =
            principalAxes(inputPositions, influenceRegion.data(), influenceRegion.size()).axes.col(2).cast<float>();
        gridOptions.frameReference = axis;
        synthesisOptions.frameReference = axis;
    }

    // 2. Source grids: candidates whose grid support covers no smooth completed point.
    t = std::chrono::steady_clock::now();
    const KdTree smoothTree(smoothPoints);
    auto clearCenters = [&](float radius) {
        std::vector<int32_t> centers;
        const float clearance2 = 2.0f * radius * radius;  // the grid square's corner
        for (const int32_t i : region.candidates)
            if (smoothTree.nearest(inputPositions.row(i).transpose()).second > clearance2) centers.push_back(i);
        std::sort(centers.begin(), centers.end());
        return centers;
    };
    const std::vector<int32_t> sourceCenters = clearCenters(supportRadius);
    // Channel 0 is the one matched; the result reads the channels back by name below.
    const int detailChannel = options.matchOnRelief ? 1 : 0, reliefChannel = 1 - detailChannel;
    std::vector<const float*> channelOrder(2);
    channelOrder[static_cast<std::size_t>(detailChannel)] = result.inputDetail.data();
    channelOrder[static_cast<std::size_t>(reliefChannel)] = relief.data();
    const TextureGrids sources = buildTextureGrids(inputPositions, inputNormals, inputTree, sourceCenters, supportRadius,
                                                   channelOrder, gridOptions, interrupter);
    result.sourceGridCount = static_cast<int>(sources.size());
    if (sources.size() == 0) throw InputError("synthesizeDetail: no input region far enough from the hole to copy detail from");
    TextureGrids coarseSources;
    if (coarseToFine) {
        // Fewer candidates clear the hole by the larger support; none (a hole too large for the
        // region): the fine pass alone.
        // Centres whose (larger) support lies inside the region whose detail is known (so the
        // detail texture costs nothing more), clear of the hole by that support, then every
        // k-th of them (nearest the hole first) down to coarseSourceGrids: the large grids
        // overlap, and building them dominates the pass's cost.
        std::vector<int32_t> clear;
        const float clearance2 = 2.0f * coarseSupportRadius * coarseSupportRadius;
        const float reach = region.detailRadius - 1.5f * coarseSupportRadius;
        for (std::size_t c = 0; c < region.candidates.size() && region.candidateDistances[c] <= reach; ++c)
            if (smoothTree.nearest(inputPositions.row(region.candidates[c]).transpose()).second > clearance2)
                clear.push_back(region.candidates[c]);
        const std::size_t cap = static_cast<std::size_t>(std::max(1, options.coarseSourceGrids));
        const std::size_t stride = (clear.size() + cap - 1) / cap;
        std::vector<int32_t> coarseCenters;
        for (std::size_t c = 0; c < clear.size(); c += std::max<std::size_t>(1, stride)) coarseCenters.push_back(clear[c]);
        std::sort(coarseCenters.begin(), coarseCenters.end());
        if (!coarseCenters.empty())
            coarseSources = buildTextureGrids(inputPositions, inputNormals, inputTree, coarseCenters, coarseSupportRadius,
                                              channelOrder, gridOptions, interrupter);
    }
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
    result.smoothOwnRelief.assign(smoothCount, 0.0f);
    if (options.reliefOnPatch) {
        // The input around the hole joined with the smooth patch: the constrained points' detail
        // and relief with two-sided neighbourhoods (as the sources'), and the relief the patch
        // already has (it interpolates the rim, so near the rim it carries the rim's relief).
        const std::size_t regionCount = region.detailPoints.size();
        RowMatrixX3f joint(static_cast<Eigen::Index>(regionCount + smoothCount), 3), jointNormals(joint.rows(), 3);
        std::vector<int32_t> jointRow(inputCount, -1);
        for (std::size_t r = 0; r < regionCount; ++r) {
            const int32_t i = region.detailPoints[r];
            joint.row(static_cast<Eigen::Index>(r)) = inputPositions.row(i);
            jointNormals.row(static_cast<Eigen::Index>(r)) = inputNormals.row(i);
            jointRow[static_cast<std::size_t>(i)] = static_cast<int32_t>(r);
        }
        joint.bottomRows(static_cast<Eigen::Index>(smoothCount)) = smoothPoints;
        jointNormals.bottomRows(static_cast<Eigen::Index>(smoothCount)) = smoothNormals;
        std::vector<int32_t> queries(constrainedCount + smoothCount);
        for (std::size_t c = 0; c < constrainedCount; ++c) queries[c] = jointRow[static_cast<std::size_t>(influenceRegion[c])];
        for (std::size_t s = 0; s < smoothCount; ++s) queries[constrainedCount + s] = static_cast<int32_t>(regionCount + s);
        const KdTree jointTree(joint);
        const DetailTexture onPatch = computeDetailTexture(joint, jointNormals, jointTree, queries, options.texture, interrupter);
        for (std::size_t c = 0; c < constrainedCount; ++c) {
            known[detailChannel * targetCount + c] = onPatch.detail[c];
            known[reliefChannel * targetCount + c] = onPatch.relief[c];
        }
        for (std::size_t s = 0; s < smoothCount; ++s) result.smoothOwnRelief[s] = onPatch.relief[constrainedCount + s];
    }
    const PatchingUnits units = buildPatchingUnits(targetPositions, static_cast<int32_t>(constrainedCount), spacing,
                                                   options.units, interrupter);
    result.unitCount = static_cast<int>(units.size());
    result.timings.units = secondsSince(t);

    // 4. Constrained texture optimization.
    t = std::chrono::steady_clock::now();
    TextureSynthesisResult coarse;
    if (coarseSources.size() > 0) {
        // The coarse pass: large units carry the rim's relief farther into the hole in phase;
        // its values start the fine pass (first matches made from them, see
        // TextureSynthesisOptions::initialWeight), which restores the fine units' statistics.
        const auto unitStart = std::chrono::steady_clock::now();
        PatchingUnitOptions coarseUnitOptions = options.units;
        coarseUnitOptions.clusterScale = options.coarseClusterScale;
        const PatchingUnits coarseUnits = buildPatchingUnits(targetPositions, static_cast<int32_t>(constrainedCount), spacing,
                                                             coarseUnitOptions, interrupter);
        result.timings.units += secondsSince(unitStart);
        TextureSynthesisOptions coarseOptions = synthesisOptions;
        if (options.coarseIterations >= 0) coarseOptions.maxIterations = options.coarseIterations;
        coarse = synthesizeTexture(targetPositions, targetNormals, coarseUnits, constrained, known, coarseSources, coarseOptions,
                                   interrupter);
    }
    const TextureSynthesisResult synthesis =
        synthesizeTexture(targetPositions, targetNormals, units, constrained, known, sources, synthesisOptions, interrupter,
                          coarse.values.empty() ? nullptr : &coarse.values);
    result.iterations = synthesis.iterations;
    result.energy = synthesis.energy;
    result.timings.synthesis = secondsSince(t);

    // 5. Displacement along the normals.
    for (std::size_t s = 0; s < smoothCount; ++s) {
        result.smoothDetail[s] = synthesis.values[detailChannel * targetCount + constrainedCount + s];
        result.smoothRelief[s] = synthesis.values[reliefChannel * targetCount + constrainedCount + s];
    }
    switch (options.displacement) {
    case DisplacementSource::Relief:
        for (std::size_t s = 0; s < smoothCount; ++s) result.displacement[s] = result.smoothRelief[s] - result.smoothOwnRelief[s];
        break;
    case DisplacementSource::DetailTexture: result.displacement = result.smoothDetail; break;
    case DisplacementSource::IntegratedDetail: {
        // The detail of the displaced patch should be the synthesized one: A d = c_synth - c_own
        // (linearised about the current patch; c_own is what the patch already has, measured with
        // the same operator and compensation), anchored to the synthesized relief with
        // beta = (the operator's gain on the source)^2 = (rms c / rms relief)^2 over the source
        // region: bands where the operator responds more than on average follow c, the
        // flatter bands (which c does not determine) follow the relief.
        std::vector<float> sourceDetail, sourceRelief;
        for (const int32_t i : region.detailPoints) {
            sourceDetail.push_back(result.inputDetail[static_cast<std::size_t>(i)]);
            sourceRelief.push_back(relief[static_cast<std::size_t>(i)]);
        }
        const double reliefRms = rootMeanSquare(sourceRelief.data(), sourceRelief.size());
        const double gain = reliefRms > 0.0 ? rootMeanSquare(sourceDetail.data(), sourceDetail.size()) / reliefRms : 1.0;
        const double beta = std::max(gain * gain, 1e-12);
        std::vector<int32_t> smoothRows(smoothCount);
        for (std::size_t s = 0; s < smoothCount; ++s) smoothRows[s] = static_cast<int32_t>(constrainedCount + s);
        Eigen::VectorXd anchor(static_cast<Eigen::Index>(smoothCount)), current = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(smoothCount));
        for (std::size_t s = 0; s < smoothCount; ++s) anchor[static_cast<Eigen::Index>(s)] = result.smoothRelief[s];
        RowMatrixX3f displaced = targetPositions;
        for (int pass = 0; pass < std::max(1, options.integrationPasses); ++pass) {
            // The operator on the patch as displaced so far (the trilateral weights depend on
            // the relief) and its rim: its own detail and its weights.
            const KdTree targetTree(displaced);
            OperatorStencil stencil;
            const DetailTexture own = computeDetailTexture(displaced, targetNormals, targetTree, smoothRows, options.texture,
                                                           interrupter, &stencil);
            if (pass == 0) result.smoothOwnDetail = own.detail;
            const Eigen::SparseMatrix<double> a = operatorMatrix(targetNormals, constrainedCount, stencil, smoothCount);
            Eigen::VectorXd b(static_cast<Eigen::Index>(smoothCount));
            for (std::size_t s = 0; s < smoothCount; ++s) b[static_cast<Eigen::Index>(s)] = result.smoothDetail[s] - own.detail[s];
            b += a * current;
            result.displacement = solveAnchored(a, b, anchor, beta);
            for (std::size_t s = 0; s < smoothCount; ++s) {
                current[static_cast<Eigen::Index>(s)] = result.displacement[s];
                displaced.row(static_cast<Eigen::Index>(constrainedCount + s)) =
                    smoothPoints.row(static_cast<Eigen::Index>(s)) + result.displacement[s] * smoothNormals.row(static_cast<Eigen::Index>(s));
            }
        }
        if (options.matchReliefAmplitude) {
            // The solve damps the bands the operator responds little to; the synthesized relief
            // carries the source's amplitude (its values are the source's, histogram-matched):
            // the displacement takes its RMS.
            const double have = rootMeanSquare(result.displacement.data(), smoothCount);
            const double want = rootMeanSquare(result.smoothRelief.data(), smoothCount);
            if (have > 0.0)
                for (float& d : result.displacement) d = static_cast<float>(d * want / have);
            for (std::size_t s = 0; s < smoothCount; ++s)
                displaced.row(static_cast<Eigen::Index>(constrainedCount + s)) =
                    smoothPoints.row(static_cast<Eigen::Index>(s)) + result.displacement[s] * smoothNormals.row(static_cast<Eigen::Index>(s));
        }
        break;
    }
    }
    if (options.rimTaper > 0.0) {
        const Neighborhoods toInput = inputTree.knn(smoothPoints, 1);
        const double length = options.rimTaper * double(supportRadius);
        for (std::size_t s = 0; s < smoothCount; ++s) {
            const double t = std::min(1.0, std::sqrt(double(toInput.distances2[static_cast<std::size_t>(toInput.begin(s))])) / length);
            result.displacement[s] = static_cast<float>(result.displacement[s] * t * t * (3.0 - 2.0 * t));
        }
    }
    if (options.boundAmplitude && !influenceRegion.empty()) {
        // The fill may be no rougher than the surface around the hole: roughness = RMS residual
        // of local quadrics over a window of roughnessWindow spacings (the relief's scale, the
        // measure the detail ratio scores), over the patch's points well inside the hole
        // (fitted to patch points only) against the constrained ring (fitted to input points):
        // the largest s <= 1 with roughness(patch + s d) <= roughness(ring), or the s up to
        // maxAmplitudeGain that reaches it when the fill is calmer than the ring. Sources farther
        // away can be rougher than the hole's surroundings (the histogram matching maps onto all of
        // them), and the smooth patch has roughness of its own (resampling). A local detail
        // texture (Laplacian c, k = 16) was the measure before: it weighs the seams between
        // copied patches, which the relief's scale does not see, and scaled a fill of the right
        // amplitude down to 0.6 of it (benchmark plane r=0.1: the ring's and the true fill's
        // quadric roughness 1.79e-3 / 1.75e-3, the unbounded fill's 1.71e-3, but its c 1.3 times
        // the ring's).
        const float window = static_cast<float>(options.roughnessWindow * spacing);
        // Centres well inside, as the benchmark's: farther than 2 spacings from the input.
        const Neighborhoods toInput = inputTree.knn(smoothPoints, 1);
        std::vector<Eigen::Index> inside;
        for (std::size_t s = 0; s < smoothCount; ++s)
            if (toInput.distances2[static_cast<std::size_t>(toInput.begin(s))] > 4.0 * spacing * spacing) inside.push_back(static_cast<Eigen::Index>(s));
        RowMatrixX3f patchCentres;
        if (inside.size() >= 8) {
            patchCentres.resize(static_cast<Eigen::Index>(inside.size()), 3);
            for (std::size_t r = 0; r < inside.size(); ++r) patchCentres.row(static_cast<Eigen::Index>(r)) = smoothPoints.row(inside[r]);
        } else {
            patchCentres = smoothPoints;
        }
        const RoughnessTerms patch = quadricRoughnessTerms(smoothPoints, smoothTree, patchCentres, window, &result.displacement,
                                                           &smoothNormals);
        // The ring's windows are full discs of the same radius. (Windows of as many points as
        // the patch's hole-cut ones hold were tried: smaller, they see less of the relief and
        // scaled the benchmark's small holes to detail ratio 0.78-0.82 where unbounded fills
        // measure 0.89-1.15.)
        RowMatrixX3f ringCentres(static_cast<Eigen::Index>(constrainedCount), 3);
        for (std::size_t c = 0; c < constrainedCount; ++c) ringCentres.row(static_cast<Eigen::Index>(c)) = inputPositions.row(influenceRegion[c]);
        const RoughnessTerms ring = quadricRoughnessTerms(inputPositions, inputTree, ringCentres, window);
        double scale = 1.0;
        const double ring2 = ring.uu, uu = patch.uu, uv = patch.uv, vv = patch.vv;
        // Largest s in [0, 1] with uu + 2 s uv + s^2 vv <= ring2 (no bound without a measure).
        // The s in [0, maxAmplitudeGain] with uu + 2 s uv + s^2 vv = ring2 (the larger root), or
        // the end of the range it lies beyond; no bound without a measure.
        const double cap = std::max(1.0, options.maxAmplitudeGain);
        if (ring.centres > 0 && patch.centres > 0 && vv > 0.0 && (uu + 2.0 * uv + vv > ring2 || cap > 1.0)) {
            const double disc = uv * uv - vv * (uu - ring2);
            scale = disc > 0.0 ? std::clamp((-uv + std::sqrt(disc)) / vv, 0.0, cap) : 0.0;
        }
        result.amplitudeScale = scale;
        for (float& d : result.displacement) d = static_cast<float>(d * scale);
    }
    if (options.rimCorrection && constrainedCount > 0) {
        // No step at the rim. The known relief of a constrained point is its height above a
        // base quadric fitted to input points only, one-sided at the rim, which does not lie
        // where the smooth patch does (measured on the procedural dents: 0.3 |E| apart at the
        // rim); and the matches are made on c, so the relief they carry to the rim differs from
        // the rim's anyway. So each constrained point's height above the smooth patch itself,
        // h_k, is what the fill must meet there: 0 for the smooth completion's patch, which passes
        // through the ring, else <n_s, q_k - p_s> averaged over its nearest smooth points
        // (measureRimHeight). e_k = h_k - (the displacement the final matches give at q_k), interpolated
        // from the nearest constrained points, is added to the smooth points and faded out over
        // R_C from the rim, so the fill continues the rim's relief and keeps its own inside.
        const int matchedChannel = options.displacement == DisplacementSource::DetailTexture ? detailChannel : reliefChannel;
        const bool ownAtRim = options.reliefOnPatch && options.displacement == DisplacementSource::Relief;
        const std::vector<float>& matched = synthesis.matchedValues.empty() ? synthesis.values : synthesis.matchedValues;
        const RowMatrixX3f rim = targetPositions.topRows(static_cast<Eigen::Index>(constrainedCount));
        const Neighborhoods patchNear = options.measureRimHeight ? smoothTree.knn(rim, 8) : Neighborhoods();
        std::vector<float> rimError(constrainedCount, 0.0f);
        for (std::size_t k = 0; k < constrainedCount; ++k) {
            double rimHeight = 0.0;  // h_k: 0 for a patch through the rim (measureRimHeight)
            if (options.measureRimHeight && patchNear.count(k) > 0) {
                double height = 0.0, weights = 0.0;
                const float nearest2 = patchNear.distances2[static_cast<std::size_t>(patchNear.begin(k))];
                for (int64_t e = patchNear.begin(k); e < patchNear.end(k); ++e) {
                    const Eigen::Index s = patchNear.indices[static_cast<std::size_t>(e)];
                    const double w = std::exp(-(patchNear.distances2[static_cast<std::size_t>(e)] - nearest2) / (2.0 * spacing * spacing));
                    height += w * smoothNormals.row(s).dot(rim.row(static_cast<Eigen::Index>(k)) - smoothPoints.row(s));
                    weights += w;
                }
                rimHeight = height / weights;
            }
            // The displacement the matches give at q_k: their relief minus q_k's own (on the
            // joined cloud, reliefOnPatch), as on the smooth points.
            const double own = ownAtRim ? known[reliefChannel * targetCount + k] : 0.0;
            rimError[k] = static_cast<float>(rimHeight - result.amplitudeScale * (matched[matchedChannel * targetCount + k] - own));
        }
        const KdTree rimTree(rim);
        const Neighborhoods nearest = rimTree.knn(smoothPoints, 8);
        for (std::size_t s = 0; s < smoothCount; ++s) {
            double sum = 0.0, weights = 0.0;
            const float nearest2 = nearest.count(s) ? nearest.distances2[static_cast<std::size_t>(nearest.begin(s))] : 0.0f;
            for (int64_t e = nearest.begin(s); e < nearest.end(s); ++e) {
                const std::size_t k = static_cast<std::size_t>(nearest.indices[static_cast<std::size_t>(e)]);
                const double w = std::exp(-(nearest.distances2[static_cast<std::size_t>(e)] - nearest2) / (2.0 * spacing * spacing));
                sum += w * rimError[k];
                weights += w;
            }
            const double t = std::min(1.0, std::sqrt(double(nearest2)) / double(supportRadius));
            const double fade = 1.0 - t * t * (3.0 - 2.0 * t);
            if (weights > 0.0) result.displacement[s] += static_cast<float>(fade * sum / weights);
        }
    }
    for (std::size_t s = 0; s < smoothCount; ++s)
        result.displacedPositions.row(static_cast<Eigen::Index>(s)) += result.displacement[s] * smoothNormals.row(static_cast<Eigen::Index>(s));
    result.timings.total = secondsSince(start);
    return result;
}

}  // namespace mend
