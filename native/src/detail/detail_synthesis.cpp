#include "mend/detail/detail_synthesis.h"

#include "mend/detail/low_pass.h"

#include "mend/geometry/local_quadric.h"
#include "mend/geometry/principal_axes.h"
#include "mend/numeric.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>

namespace mend {
namespace {

// The detail texture is evaluated over the source candidates' ball plus this many grid
// supports, so that every source grid's neighbourhood has its values.
constexpr float kDetailMargin = 1.5f;
// The coarse pass's source grids: at most this many, every k-th of the candidates whose larger
// support fits in the region around the hole (building them dominates the pass's cost).
constexpr int kCoarseSourceGrids = 1500;
// The displacement fades in from 0 at the input to full at this many unit radii R_C from it
// (smoothstep): next to the input the true surface is within the patch's own error, while the
// copied relief there is at most loosely continued from the rim.
constexpr double kRimTaper = 1.0;
// Window of the amplitude bound's roughness, in spacings: the window of the detail ratio the
// tests and the benchmark score (a quadric over ~80 points, wider than the relief's features,
// narrower than the hole-scale shape).
constexpr double kRoughnessWindow = 5.0;
// The patch's inside: its points farther than this many spacings from the input. A patch with
// fewer than kMinInsideCenters of them gets no detail: all of it is pinned to the rim within
// the smooth patch's own error. The amplitude bound measures the patch there (well inside the
// hole, as the benchmark scores).
constexpr double kInsideDistance = 2.0;
constexpr std::size_t kMinInsideCenters = 8;
// The ring's side of the bound: the windows centred on the influence region's points within
// this many spacings of the patch (the rim band, the surface right beside the hole), when there
// are at least kMinInsideCenters of them. Relief is local: the outer ring can hold a crease or
// rougher relief that the surface the hole took does not share.
constexpr double kRimBand = 2.0;
// The displacement's low-pass part is taken out over this many spacings (the window of the
// benchmark's low-pass error and relief: detail moves what is shorter than it), the spacing
// being the larger of the hole's and the ring's median nearest-neighbour distance. The penalty
// divides the part the quadric sees fully by about 1 + kLowPassPenalty and leaves relief the
// quadric barely sees (singular value s of L: factor 1 / (1 + penalty s^2)) nearly whole.
constexpr double kLowPassWindow = 5.0;
constexpr double kLowPassPenalty = 20.0;
constexpr int kLowPassIterations = 200;
// The low-pass part left (mean |L d|, in spacings) may be at most this: a few percent of the
// smooth patch's own low-pass error on the benchmark's models (0.08-1.3 spacings); otherwise
// the hole keeps its smooth patch.
constexpr double kLowPassTolerance = 0.02;
// The rim correction interpolates each smooth point's correction from this many nearest
// constrained points (Gaussian weights of one spacing).
constexpr int kRimNeighbors = 8;
// Channels of the synthesis: the operator's detail texture c is matched (channel 0, eqs. 4-5),
// the relief height follows the same matches.
constexpr int kDetailChannel = 0, kReliefChannel = 1, kChannels = 2;

double secondsSince(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// Input points near the hole: source candidates (the maxSources nearest the smooth points'
/// centroid) and the region whose detail is needed (their grid supports plus the constraints).
struct SourceRegion {
    std::vector<PointIndex> candidates;  ///< nearest the centroid first
    std::vector<float> candidateDistances;
    std::vector<PointIndex>
        detailPoints;  ///< the input points within detailRadius of the centroid, and the influence region
    float detailRadius = 0.0f;
};

SourceRegion selectRegion(const KdTree& tree, const RowMatrixX3f& smoothPoints,
                          const std::vector<PointIndex>& influence, int maxSources, float supportRadius) {
    SourceRegion region;
    const Eigen::RowVector3f centroid = smoothPoints.colwise().mean();
    const int take =
        static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(std::max(1, maxSources)), tree.size()));
    const Neighborhoods nearest = tree.knn(centroid, take);
    region.candidates.assign(nearest.indices.begin(), nearest.indices.end());
    for (const float d2 : nearest.distances2) region.candidateDistances.push_back(std::sqrt(d2));
    const float ballRadius = nearest.distances2.empty() ? 0.0f : std::sqrt(nearest.distances2.back());
    region.detailRadius = ballRadius + kDetailMargin * supportRadius;
    const Neighborhoods detail = tree.radius(centroid, region.detailRadius);
    region.detailPoints.assign(detail.indices.begin(), detail.indices.end());
    region.detailPoints.insert(region.detailPoints.end(), influence.begin(), influence.end());
    std::sort(region.detailPoints.begin(), region.detailPoints.end());
    region.detailPoints.erase(std::unique(region.detailPoints.begin(), region.detailPoints.end()),
                              region.detailPoints.end());
    return region;
}

float unitRadius(const DetailOptions& options, double spacing) {
    return static_cast<float>((options.units.clusterScale + kUnitOverlap) * spacing);
}

/// The constrained input points followed by the smooth points, with their known values
/// (channels x points; the smooth points' are 0).
struct TargetCloud {
    RowMatrixX3f positions, normals;
    std::vector<uint8_t> constrained;
    std::vector<float> known;
    std::size_t constrainedCount = 0, count = 0;
};

/// The input around the hole followed by the smooth points: the surface the fill makes, on
/// which the patch's relief and roughness are measured as the input's are (full neighbourhoods
/// across the rim).
struct JointCloud {
    KdTree tree;           ///< owns the positions: the region's input points, then the smooth points
    RowMatrixX3f normals;  ///< one per row of tree.points()
    std::size_t regionCount = 0;
};

JointCloud joinWithPatch(const RowMatrixX3f& inputPositions, const RowMatrixX3f& inputNormals,
                         const std::vector<PointIndex>& region, const RowMatrixX3f& smoothPoints,
                         const RowMatrixX3f& smoothNormals) {
    const Eigen::Index regionCount = static_cast<Eigen::Index>(region.size()), rows = regionCount + smoothPoints.rows();
    RowMatrixX3f positions(rows, 3), normals(rows, 3);
    for (Eigen::Index r = 0; r < regionCount; ++r) {
        positions.row(r) = inputPositions.row(region[static_cast<std::size_t>(r)]);
        normals.row(r) = inputNormals.row(region[static_cast<std::size_t>(r)]);
    }
    positions.bottomRows(smoothPoints.rows()) = smoothPoints;
    normals.bottomRows(smoothPoints.rows()) = smoothNormals;
    return JointCloud{KdTree::owning(std::move(positions)), std::move(normals), region.size()};
}

/// Per smooth point, the distance to the nearest input point (length units; 0 without input).
std::vector<float> distancesToInput(const KdTree& inputTree, const RowMatrixX3f& smoothPoints) {
    std::vector<float> distances(static_cast<std::size_t>(smoothPoints.rows()), 0.0f);
    if (inputTree.size() == 0) return distances;
    const Neighborhoods nearest = inputTree.knn(smoothPoints, 1);
    for (std::size_t s = 0; s < distances.size(); ++s)
        if (nearest.count(s)) distances[s] = std::sqrt(nearest.distances2[static_cast<std::size_t>(nearest.begin(s))]);
    return distances;
}

/// The smooth points farther than kInsideDistance spacings from every input point: the hole's
/// inside, where the patch is not pinned to the rim.
std::vector<Eigen::Index> insidePoints(const std::vector<float>& toInput, double spacing) {
    std::vector<Eigen::Index> inside;
    for (std::size_t s = 0; s < toInput.size(); ++s)
        if (double(toInput[s]) > kInsideDistance * spacing) inside.push_back(static_cast<Eigen::Index>(s));
    return inside;
}

/// The steps of synthesizeDetail over one hole.
class DetailSynthesizer {
  public:
    DetailSynthesizer(const RowMatrixX3f& inputPositions, const RowMatrixX3f& inputNormals, const KdTree& inputTree,
                      const std::vector<PointIndex>& influence, const RowMatrixX3f& smoothPoints,
                      const RowMatrixX3f& smoothNormals, double spacing, const DetailOptions& options)
        : inputPositions_(inputPositions),
          inputNormals_(inputNormals),
          inputTree_(inputTree),
          influence_(influence),
          smoothPoints_(smoothPoints),
          smoothNormals_(smoothNormals),
          spacing_(spacing),
          options_(options),
          smoothTree_(smoothPoints),
          supportRadius_(unitRadius(options, spacing)),
          coarseSupportRadius_(options.coarseClusterScale > 0.0
                                   ? static_cast<float>((options.coarseClusterScale + kUnitOverlap) * spacing)
                                   : 0.0f),
          toInput_(distancesToInput(inputTree, smoothPoints)),
          inside_(insidePoints(toInput_, spacing)) {}

    /// Whether the patch has an inside (kMinInsideCenters points farther than kInsideDistance
    /// from the input); else reason says why not.
    bool hasInside(std::string& reason) const;

    /// Step 1: the detail texture and relief of the input around the hole: `shared`'s where
    /// given (it must cover detailRegion), else computed here.
    void measureInput(const InputTexture* shared, DetailResult& result, Interrupter* interrupter);
    /// Step 2: the source grids, fine and (coarse-to-fine) coarse, all oriented along the
    /// influence region's principal axis.
    void buildSources(DetailResult& result, Interrupter* interrupter);
    /// Step 3: the target cloud and its patching units.
    void buildTargets(DetailResult& result, Interrupter* interrupter);
    /// Step 4: the constrained texture optimization, coarse then fine.
    TextureSynthesisResult synthesize(DetailResult& result, Interrupter* interrupter);
    /// Step 5: the displacement along the normals.
    void displace(const TextureSynthesisResult& synthesis, DetailResult& result) const;

  private:
    std::vector<PointIndex> clearCenters(float radius) const;
    void measureOnPatch(Interrupter* interrupter, DetailResult& result);
    void taperAtRim(DetailResult& result) const;
    void boundAmplitude(DetailResult& result) const;
    void correctRim(const TextureSynthesisResult& synthesis, DetailResult& result) const;
    void removeLowPass(DetailResult& result) const;
    double windowSpacing() const;
    /// Squared distance from input point i to the nearest smooth point.
    float distanceToPatch2(PointIndex i) const {
        return smoothTree_.nearest(inputPositions_.row(i).transpose()).second;
    }

    const RowMatrixX3f& inputPositions_;
    const RowMatrixX3f& inputNormals_;
    const KdTree& inputTree_;
    const std::vector<PointIndex>& influence_;
    const RowMatrixX3f& smoothPoints_;
    const RowMatrixX3f& smoothNormals_;
    const double spacing_;
    const DetailOptions& options_;
    const KdTree smoothTree_;
    const float supportRadius_, coarseSupportRadius_;  ///< R_C of the fine and the coarse units
    const std::vector<float> toInput_;        ///< per smooth point, the distance to the input (distancesToInput)
    const std::vector<Eigen::Index> inside_;  ///< the smooth points of the patch's inside (insidePoints)
    SourceRegion region_;
    std::optional<JointCloud> joint_;        ///< the region joined with the patch (measureOnPatch)
    InputTexture ownTexture_;                ///< computed here when no shared texture is given
    const InputTexture* texture_ = nullptr;  ///< the input's detail and relief in use
    TextureGridOptions gridOptions_;
    TextureSynthesisOptions synthesisOptions_;
    TextureGrids sources_, coarseSources_;
    TargetCloud target_;
    PatchingUnits units_;
};

bool DetailSynthesizer::hasInside(std::string& reason) const {
    if (inside_.size() >= kMinInsideCenters) return true;
    char text[160];
    std::snprintf(text, sizeof text,
                  "none: the patch has no inside (%zu of its points farther than %.0f spacings from the input, %zu "
                  "needed)",
                  inside_.size(), kInsideDistance, kMinInsideCenters);
    reason = text;
    return false;
}

void DetailSynthesizer::measureInput(const InputTexture* shared, DetailResult& result, Interrupter* interrupter) {
    const auto start = std::chrono::steady_clock::now();
    region_ = selectRegion(inputTree_, smoothPoints_, influence_, options_.maxSourceGrids, supportRadius_);
    if (shared) {
        if (shared->cloudSize != static_cast<std::size_t>(inputPositions_.rows()))
            throw InputError("synthesizeDetail: the shared input texture is of another cloud than the input");
        for (const PointIndex i : region_.detailPoints)
            if (shared->entries.find(i) < 0)
                throw InputError("synthesizeDetail: the shared input texture does not cover the hole's region");
        texture_ = shared;
    } else {
        ownTexture_ = computeInputTexture(inputPositions_, inputNormals_, inputTree_, region_.detailPoints,
                                          options_.texture, interrupter);
        texture_ = &ownTexture_;
    }
    result.timings.texture = secondsSince(start);
}

/// Source candidates whose grid square (its corner, sqrt 2 R from the centre) covers no
/// smooth completed point, increasing.
std::vector<PointIndex> DetailSynthesizer::clearCenters(float radius) const {
    std::vector<PointIndex> centers;
    const float clearance2 = 2.0f * radius * radius;
    for (const PointIndex i : region_.candidates)
        if (distanceToPatch2(i) > clearance2) centers.push_back(i);
    std::sort(centers.begin(), centers.end());
    return centers;
}

void DetailSynthesizer::buildSources(DetailResult& result, Interrupter* interrupter) {
    const auto start = std::chrono::steady_clock::now();
    gridOptions_ = options_.grid;
    synthesisOptions_ = options_.synthesis;
    if (influence_.size() >= 3) {
        const Eigen::Vector3f axis =
            principalAxes(inputPositions_, influence_.data(), influence_.size()).axes.col(2).cast<float>();
        gridOptions_.frameReference = axis;
        synthesisOptions_.frameReference = axis;
    }
    const std::vector<const float*> channels{texture_->detail.data(),
                                             texture_->relief.data()};  // kDetailChannel, kReliefChannel
    sources_ = buildTextureGrids(inputPositions_, inputNormals_, inputTree_, clearCenters(supportRadius_),
                                 supportRadius_, channels, gridOptions_, interrupter, &texture_->entries);
    result.sourceGridCount = static_cast<int>(sources_.size());
    if (sources_.size() == 0)
        throw InputError("synthesizeDetail: no input region far enough from the hole to copy detail from");
    if (coarseSupportRadius_ > 0.0f) {
        // Centres whose larger support lies inside the region whose detail is known (so the
        // texture costs nothing more), clear of the hole by that support, then every k-th of
        // them (nearest the hole first) down to kCoarseSourceGrids: the large grids overlap.
        // None (a hole too large for the region): the fine pass alone.
        std::vector<PointIndex> clear;
        const float clearance2 = 2.0f * coarseSupportRadius_ * coarseSupportRadius_;
        const float reach = region_.detailRadius - kDetailMargin * coarseSupportRadius_;
        for (std::size_t c = 0; c < region_.candidates.size() && region_.candidateDistances[c] <= reach; ++c)
            if (distanceToPatch2(region_.candidates[c]) > clearance2) clear.push_back(region_.candidates[c]);
        const std::size_t cap = static_cast<std::size_t>(kCoarseSourceGrids);
        const std::size_t stride = std::max<std::size_t>(1, (clear.size() + cap - 1) / cap);
        std::vector<PointIndex> coarseCenters;
        for (std::size_t c = 0; c < clear.size(); c += stride) coarseCenters.push_back(clear[c]);
        std::sort(coarseCenters.begin(), coarseCenters.end());
        if (!coarseCenters.empty())
            coarseSources_ =
                buildTextureGrids(inputPositions_, inputNormals_, inputTree_, coarseCenters, coarseSupportRadius_,
                                  channels, gridOptions_, interrupter, &texture_->entries);
    }
    result.timings.grids = secondsSince(start);
}

/// The constrained points' detail and relief measured with two-sided neighbourhoods (as the
/// sources') on the input around the hole joined with the smooth patch, and the relief the
/// patch already has (it interpolates the rim, so near the rim it carries the rim's relief).
void DetailSynthesizer::measureOnPatch(Interrupter* interrupter, DetailResult& result) {
    const std::size_t constrainedCount = target_.constrainedCount,
                      smoothCount = static_cast<std::size_t>(smoothPoints_.rows());
    const std::size_t regionCount = region_.detailPoints.size();
    joint_.emplace(joinWithPatch(inputPositions_, inputNormals_, region_.detailPoints, smoothPoints_, smoothNormals_));
    std::vector<PointIndex> jointRow(static_cast<std::size_t>(inputPositions_.rows()), -1);
    for (std::size_t r = 0; r < regionCount; ++r)
        jointRow[static_cast<std::size_t>(region_.detailPoints[r])] = static_cast<PointIndex>(r);
    std::vector<PointIndex> queries(constrainedCount + smoothCount);
    for (std::size_t c = 0; c < constrainedCount; ++c) queries[c] = jointRow[static_cast<std::size_t>(influence_[c])];
    for (std::size_t s = 0; s < smoothCount; ++s)
        queries[constrainedCount + s] = static_cast<PointIndex>(regionCount + s);
    const DetailTexture onPatch = computeDetailTexture(joint_->tree.points(), joint_->normals, joint_->tree, queries,
                                                       options_.texture, interrupter);
    for (std::size_t c = 0; c < constrainedCount; ++c) {
        target_.known[kDetailChannel * target_.count + c] = onPatch.detail[c];
        target_.known[kReliefChannel * target_.count + c] = onPatch.relief[c];
    }
    for (std::size_t s = 0; s < smoothCount; ++s) result.smoothOwnRelief[s] = onPatch.relief[constrainedCount + s];
}

void DetailSynthesizer::buildTargets(DetailResult& result, Interrupter* interrupter) {
    const auto start = std::chrono::steady_clock::now();
    const std::size_t smoothCount = static_cast<std::size_t>(smoothPoints_.rows());
    target_.constrainedCount = influence_.size();
    target_.count = target_.constrainedCount + smoothCount;
    target_.positions.resize(static_cast<Eigen::Index>(target_.count), 3);
    target_.normals.resize(static_cast<Eigen::Index>(target_.count), 3);
    target_.constrained.assign(target_.count, 0);
    target_.known.assign(kChannels * target_.count, 0.0f);
    for (std::size_t c = 0; c < target_.constrainedCount; ++c) {
        const PointIndex i = influence_[c];
        target_.positions.row(static_cast<Eigen::Index>(c)) = inputPositions_.row(i);
        target_.normals.row(static_cast<Eigen::Index>(c)) = inputNormals_.row(i);
        target_.constrained[c] = 1;
    }
    target_.positions.bottomRows(static_cast<Eigen::Index>(smoothCount)) = smoothPoints_;
    target_.normals.bottomRows(static_cast<Eigen::Index>(smoothCount)) = smoothNormals_;
    result.smoothOwnRelief.assign(smoothCount, 0.0f);
    measureOnPatch(interrupter, result);
    units_ = buildPatchingUnits(target_.positions, static_cast<PointIndex>(target_.constrainedCount), spacing_,
                                options_.units, interrupter);
    result.unitCount = static_cast<int>(units_.size());
    result.timings.units = secondsSince(start);
}

TextureSynthesisResult DetailSynthesizer::synthesize(DetailResult& result, Interrupter* interrupter) {
    const auto start = std::chrono::steady_clock::now();
    TextureSynthesisResult coarse;
    if (coarseSources_.size() > 0) {
        const auto unitStart = std::chrono::steady_clock::now();
        PatchingUnitOptions coarseUnitOptions = options_.units;
        coarseUnitOptions.clusterScale = options_.coarseClusterScale;
        const PatchingUnits coarseUnits =
            buildPatchingUnits(target_.positions, static_cast<PointIndex>(target_.constrainedCount), spacing_,
                               coarseUnitOptions, interrupter);
        result.timings.units += secondsSince(unitStart);
        coarse = synthesizeTexture(target_.positions, target_.normals, coarseUnits, target_.constrained, target_.known,
                                   coarseSources_, synthesisOptions_, interrupter);
    }
    TextureSynthesisResult synthesis =
        synthesizeTexture(target_.positions, target_.normals, units_, target_.constrained, target_.known, sources_,
                          synthesisOptions_, interrupter, coarse.values.empty() ? nullptr : &coarse.values);
    result.iterations = synthesis.iterations;
    result.energy = synthesis.energy;
    result.timings.synthesis = secondsSince(start);
    return synthesis;
}

/// Fade the displacement in from the input over kRimTaper unit radii (smoothstep of the
/// distance to the nearest input point).
void DetailSynthesizer::taperAtRim(DetailResult& result) const {
    const double length = kRimTaper * double(supportRadius_);
    for (std::size_t s = 0; s < result.displacement.size(); ++s) {
        const double t = std::min(1.0, double(toInput_[s]) / length);
        result.displacement[s] = static_cast<float>(result.displacement[s] * smoothstep(t));
    }
}

/// The fill may be no rougher than the surface beside the hole: roughness = RMS residual of
/// local quadrics over kRoughnessWindow spacings, full windows both: the patch's inside on the
/// input joined with the patch (plus s d) against the rim band (kRimBand) on the input. Like is
/// compared with like: a window of the patch's points alone is a part of a disc on a hole
/// narrower than it, and sees less of the surface's shape than the band's whole discs, which
/// then read shape as relief the fill lacks. The factor is the largest s <= 1 with
/// roughness(patch + s d) <= roughness(band), or the s up to maxAmplitudeGain that reaches it
/// when the fill is calmer than the band. Sources farther away can be rougher than the hole's
/// surroundings, and the smooth patch has roughness of its own (resampling).
void DetailSynthesizer::boundAmplitude(DetailResult& result) const {
    const double unit = windowSpacing();
    const float window = static_cast<float>(kRoughnessWindow * unit);
    RowMatrixX3f patchCenters(static_cast<Eigen::Index>(inside_.size()), 3);
    for (std::size_t r = 0; r < inside_.size(); ++r)
        patchCenters.row(static_cast<Eigen::Index>(r)) = smoothPoints_.row(inside_[r]);
    std::vector<float> jointOffsets(joint_->regionCount, 0.0f);
    jointOffsets.insert(jointOffsets.end(), result.displacement.begin(), result.displacement.end());
    const RoughnessTerms patch = quadricRoughnessTerms(joint_->tree.points(), joint_->tree, patchCenters, window,
                                                       &jointOffsets, &joint_->normals);
    // The band's windows: input points, centred on the rim band.
    std::vector<PointIndex> band;
    const float band2 = static_cast<float>(kRimBand * kRimBand * spacing_ * spacing_);
    for (const PointIndex i : influence_)
        if (distanceToPatch2(i) <= band2) band.push_back(i);
    const std::vector<PointIndex>& centers = band.size() >= kMinInsideCenters ? band : influence_;
    RowMatrixX3f ringCenters(static_cast<Eigen::Index>(centers.size()), 3);
    for (std::size_t c = 0; c < centers.size(); ++c)
        ringCenters.row(static_cast<Eigen::Index>(c)) = inputPositions_.row(centers[c]);
    const RoughnessTerms ring = quadricRoughnessTerms(inputPositions_, inputTree_, ringCenters, window);
    double scale = 1.0;
    const double ring2 = ring.uu, uu = patch.uu, uv = patch.uv, vv = patch.vv;
    // The s in [0, cap] with uu + 2 s uv + s^2 vv = ring2 (the larger root), or the end of the
    // range it lies beyond; no bound without a measure.
    const double cap = std::max(1.0, options_.maxAmplitudeGain);
    if (ring.centers > 0 && patch.centers > 0 && vv > 0.0 && (uu + 2.0 * uv + vv > ring2 || cap > 1.0)) {
        const double disc = uv * uv - vv * (uu - ring2);
        scale = disc > 0.0 ? std::clamp((-uv + std::sqrt(disc)) / vv, 0.0, cap) : 0.0;
    }
    result.amplitudeScale = scale;
    result.ringRelief = ring.centers > 0 ? std::sqrt(ring2) / unit : 0.0;
    char text[160];
    if (scale <= 0.0)
        std::snprintf(text, sizeof text, "none: the smooth patch (%.3f spacings) is as rough as the rim band (%.3f)",
                      std::sqrt(uu) / unit, result.ringRelief);
    else
        std::snprintf(text, sizeof text,
                      "relief measured: rim band %.3f spacings, patch %.3f, displacement scaled by %.2f",
                      result.ringRelief, std::sqrt(uu) / unit, scale);
    result.amplitudeReason = text;
    for (float& d : result.displacement) d = static_cast<float>(d * scale);
}

/// No step at the rim. The matches are made on c, so the relief they carry to the rim differs
/// from the rim's own; the ring's height above the smooth patch is 0 (the patch passes through
/// the ring it was fitted to), so at constrained point k the fill misses the rim by e_k = 0 -
/// (the displacement the final matches give at q_k: their relief minus q_k's own, as on the
/// smooth points). e_k, interpolated from the nearest constrained points, is added to the
/// smooth points and faded out over R_C from the rim, so the fill continues the rim's relief
/// and keeps its own inside.
void DetailSynthesizer::correctRim(const TextureSynthesisResult& synthesis, DetailResult& result) const {
    const std::size_t constrainedCount = target_.constrainedCount, count = target_.count;
    const std::vector<float>& matched = synthesis.matchedValues.empty() ? synthesis.values : synthesis.matchedValues;
    const RowMatrixX3f rim = target_.positions.topRows(static_cast<Eigen::Index>(constrainedCount));
    std::vector<float> rimError(constrainedCount, 0.0f);
    for (std::size_t k = 0; k < constrainedCount; ++k) {
        const double rimHeight = 0.0, own = target_.known[kReliefChannel * count + k];
        rimError[k] =
            static_cast<float>(rimHeight - result.amplitudeScale * (matched[kReliefChannel * count + k] - own));
    }
    const KdTree rimTree(rim);
    const Neighborhoods nearest = rimTree.knn(smoothPoints_, kRimNeighbors);
    for (std::size_t s = 0; s < result.displacement.size(); ++s) {
        double sum = 0.0, weights = 0.0;
        const float nearest2 = nearest.count(s) ? nearest.distances2[static_cast<std::size_t>(nearest.begin(s))] : 0.0f;
        for (int64_t e = nearest.begin(s); e < nearest.end(s); ++e) {
            const std::size_t k = static_cast<std::size_t>(nearest.indices[static_cast<std::size_t>(e)]);
            const double w =
                std::exp(-(nearest.distances2[static_cast<std::size_t>(e)] - nearest2) / (2.0 * spacing_ * spacing_));
            sum += w * rimError[k];
            weights += w;
        }
        const double t = std::min(1.0, std::sqrt(double(nearest2)) / double(supportRadius_));
        const double fade = 1.0 - smoothstep(t);
        if (weights > 0.0) result.displacement[s] += static_cast<float>(fade * sum / weights);
    }
}

/// The spacing of the windows that judge relief: the larger of the hole's |E| and the median
/// nearest-neighbour distance over the ring (a mesh's vertices can be much denser at the rim than
/// around it).
double DetailSynthesizer::windowSpacing() const {
    if (influence_.size() < 2) return spacing_;
    RowMatrixX3f ring(static_cast<Eigen::Index>(influence_.size()), 3);
    for (std::size_t c = 0; c < influence_.size(); ++c)
        ring.row(static_cast<Eigen::Index>(c)) = inputPositions_.row(influence_[c]);
    const Neighborhoods nearest = inputTree_.knn(ring, 2);  // the point itself, then its nearest
    std::vector<float> d2;
    for (std::size_t c = 0; c < nearest.size(); ++c)
        if (nearest.count(c) == 2) d2.push_back(nearest.distances2[static_cast<std::size_t>(nearest.begin(c)) + 1]);
    if (d2.empty()) return spacing_;
    std::nth_element(d2.begin(), d2.begin() + d2.size() / 2, d2.end());
    return std::max(spacing_, std::sqrt(double(d2[d2.size() / 2])));
}

/// Detail moves relief only: the displacement's part that a quadric over kLowPassWindow
/// spacings sees (input points fixed at 0) is taken out; what is left is the check. A hole
/// whose displacement keeps more than kLowPassTolerance is left smooth (result.fallback says why).
void DetailSynthesizer::removeLowPass(DetailResult& result) const {
    const LowPassOperator lowPass(smoothPoints_, smoothNormals_, smoothTree_, inputPositions_, inputNormals_,
                                  inputTree_, static_cast<float>(kLowPassWindow * windowSpacing()));
    lowPass.removeFrom(result.displacement, kLowPassPenalty, kLowPassIterations);
    const std::vector<float> left = lowPass.apply(result.displacement);
    double sumLeft = 0.0;
    for (const float value : left) sumLeft += std::abs(value);
    result.lowPassLeft = sumLeft / double(std::max<std::size_t>(1, left.size())) / spacing_;
    if (result.lowPassLeft > kLowPassTolerance) {
        result.fallback = "the displacement kept low-pass content (mean " + std::to_string(result.lowPassLeft) +
                          " spacings over 5 spacings); smooth patch kept";
        std::fill(result.displacement.begin(), result.displacement.end(), 0.0f);
    }
}

void DetailSynthesizer::displace(const TextureSynthesisResult& synthesis, DetailResult& result) const {
    const std::size_t smoothCount = static_cast<std::size_t>(smoothPoints_.rows());
    const std::size_t offset = target_.constrainedCount;
    for (std::size_t s = 0; s < smoothCount; ++s) {
        result.smoothDetail[s] = synthesis.values[kDetailChannel * target_.count + offset + s];
        result.smoothRelief[s] = synthesis.values[kReliefChannel * target_.count + offset + s];
        result.displacement[s] = result.smoothRelief[s] - result.smoothOwnRelief[s];
    }
    taperAtRim(result);
    if (target_.constrainedCount > 0) correctRim(synthesis, result);
    removeLowPass(result);
    if (!result.fallback.empty()) {
        result.amplitudeScale = 0.0;
        result.amplitudeReason = "none: " + result.fallback;
    } else if (!influence_.empty()) {
        boundAmplitude(result);
    }
    // A degenerate hole (a few collinear points, say) can leave the synthesis or the amplitude
    // bound without a finite value: the hole then keeps its smooth patch, never a NaN point.
    if (!std::all_of(result.displacement.begin(), result.displacement.end(),
                     [](float d) { return std::isfinite(d); })) {
        result.fallback = "the displacement was not finite (a degenerate hole); smooth patch kept";
        result.amplitudeScale = 0.0;
        result.amplitudeReason = "none: " + result.fallback;
        std::fill(result.displacement.begin(), result.displacement.end(), 0.0f);
    }
    for (std::size_t s = 0; s < smoothCount; ++s)
        result.displacedPositions.row(static_cast<Eigen::Index>(s)) +=
            result.displacement[s] * smoothNormals_.row(static_cast<Eigen::Index>(s));
}

}  // namespace

InputTexture computeInputTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const KdTree& tree,
                                 const std::vector<PointIndex>& points, const DetailTextureOptions& options,
                                 Interrupter* interrupter) {
    InputTexture texture;
    texture.cloudSize = static_cast<std::size_t>(positions.rows());
    texture.points = points;
    std::sort(texture.points.begin(), texture.points.end());
    texture.points.erase(std::unique(texture.points.begin(), texture.points.end()), texture.points.end());
    texture.entries = PointMap(texture.points, texture.cloudSize);
    if (texture.points.empty()) return texture;
    DetailTexture values = computeDetailTexture(positions, normals, tree, texture.points, options, interrupter);
    texture.detail = std::move(values.detail);
    texture.relief = std::move(values.relief);
    return texture;
}

std::vector<PointIndex> detailRegion(const KdTree& inputTree, const std::vector<PointIndex>& influenceRegion,
                                     const RowMatrixX3f& smoothPoints, double spacing, const DetailOptions& options) {
    if (smoothPoints.rows() == 0 || inputTree.size() < 16) return {};
    return selectRegion(inputTree, smoothPoints, influenceRegion, options.maxSourceGrids, unitRadius(options, spacing))
        .detailPoints;
}

DetailResult synthesizeDetail(const RowMatrixX3f& inputPositions, const RowMatrixX3f& inputNormals,
                              const KdTree& inputTree, const std::vector<PointIndex>& influenceRegion,
                              const RowMatrixX3f& smoothPoints, const RowMatrixX3f& smoothNormals, double spacing,
                              const DetailOptions& options, Interrupter* interrupter, const InputTexture* texture) {
    StageScope stage(interrupter, "detail synthesis");
    const auto start = std::chrono::steady_clock::now();
    const std::size_t inputCount = static_cast<std::size_t>(inputPositions.rows());
    const std::size_t smoothCount = static_cast<std::size_t>(smoothPoints.rows());
    if (inputNormals.rows() != inputPositions.rows() || inputTree.size() != inputCount)
        throw InputError("synthesizeDetail: input positions, normals and tree differ in count");
    if (smoothNormals.rows() != smoothPoints.rows())
        throw InputError("synthesizeDetail: smooth points and normals differ in count");
    if (!(spacing > 0.0)) throw InputError("synthesizeDetail: spacing must be positive");
    for (const PointIndex i : influenceRegion)
        if (i < 0 || static_cast<std::size_t>(i) >= inputCount)
            throw InputError("synthesizeDetail: influence index out of range");

    DetailResult result;
    result.displacedPositions = smoothPoints;
    result.smoothDetail.assign(smoothCount, 0.0f);
    result.smoothRelief.assign(smoothCount, 0.0f);
    result.displacement.assign(smoothCount, 0.0f);
    if (smoothCount == 0 || inputCount < 16) return result;
    DetailSynthesizer synthesizer(inputPositions, inputNormals, inputTree, influenceRegion, smoothPoints, smoothNormals,
                                  spacing, options);
    if (!synthesizer.hasInside(result.amplitudeReason)) {
        result.amplitudeScale = 0.0;
        result.timings.total = secondsSince(start);
        return result;
    }
    synthesizer.measureInput(texture, result, interrupter);
    synthesizer.buildSources(result, interrupter);
    synthesizer.buildTargets(result, interrupter);
    const TextureSynthesisResult synthesis = synthesizer.synthesize(result, interrupter);
    synthesizer.displace(synthesis, result);
    result.timings.total = secondsSince(start);
    return result;
}

}  // namespace mend
