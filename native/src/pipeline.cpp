#include "mend/pipeline.h"

#include "computing_frame.h"
#include "timed_stage.h"

#include "mend/detail/detail_texture.h"
#include "mend/geometry/normals.h"
#include "mend/geometry/principal_axes.h"
#include "mend/geometry/spacing.h"
#include "mend/holes/coincident_points.h"
#include "mend/numeric.h"
#include "mend/options.h"
#include "mend/smooth/influence_region.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#if defined(__GLIBC__)
#include <malloc.h>  // malloc_trim
#endif

namespace mend {
namespace {

// Neighbours (new and input points together) of the plane fit that gives a displaced new
// point its normal.
constexpr int kDisplacedNormalK = 12;

bool isFloat(ScalarType type) { return type == ScalarType::Float32 || type == ScalarType::Float64; }

}  // namespace

void extendAttributes(PointCloud& cloud, std::size_t inputCount, const KdTree& tree, int k) {
    const Eigen::Index added = static_cast<Eigen::Index>(cloud.size() - inputCount);
    if (added == 0 || cloud.attributes.empty()) return;
    const RowMatrixX3f newPoints = cloud.positions.bottomRows(added);
    const Neighborhoods nearest = tree.knn(newPoints, std::max(1, k));
    for (Attribute& attribute : cloud.attributes) {
        attribute.resize(cloud.size());
        // The PLY precision columns of coordinates follow the new positions and normals.
        static const char* coordinates[] = {"x", "y", "z", "nx", "ny", "nz"};
        const auto coordinate = std::find_if(std::begin(coordinates), std::end(coordinates),
                                             [&](const char* name) { return attribute.name == name; });
        if (coordinate != std::end(coordinates) && attribute.components == 1) {
            const int which = static_cast<int>(coordinate - std::begin(coordinates));
            const RowMatrixX3f& source = which < 3 ? cloud.positions : cloud.normals;
            if (source.rows() == static_cast<Eigen::Index>(cloud.size()))
                for (Eigen::Index i = 0; i < added; ++i)
                    attribute.set(inputCount + static_cast<std::size_t>(i), 0,
                                  source(static_cast<Eigen::Index>(inputCount) + i, which % 3));
            continue;
        }
        const std::size_t rowSize = attribute.rowSize();
        for (Eigen::Index i = 0; i < added; ++i) {
            const std::size_t row = inputCount + static_cast<std::size_t>(i);
            if (nearest.count(static_cast<std::size_t>(i)) == 0) continue;
            const int64_t first = nearest.begin(static_cast<std::size_t>(i));
            if (isFloat(attribute.type)) {
                const int64_t last = nearest.end(static_cast<std::size_t>(i));
                for (int component = 0; component < attribute.components; ++component) {
                    double sum = 0;
                    for (int64_t j = first; j < last; ++j)
                        sum += attribute.get(static_cast<std::size_t>(nearest.indices[j]), component);
                    attribute.set(row, component, sum / double(last - first));
                }
            } else {
                // Labels and colours: a copy of the nearest point's bytes (means make no sense).
                std::memcpy(attribute.bytes.data() + row * rowSize,
                            attribute.bytes.data() + static_cast<std::size_t>(nearest.indices[first]) * rowSize,
                            rowSize);
            }
        }
    }
}

namespace {

/// Unit normals of the displaced new points [first, last) of `points`: PCA over their k nearest
/// among the displaced new points and the input, oriented like the smooth normals.
void reestimateNormals(const RowMatrixX3f& input, const KdTree& inputTree, const RowMatrixX3f& points,
                       std::size_t first, std::size_t last, RowMatrixX3f& normals) {
    constexpr int k = kDisplacedNormalK;
    const Eigen::Index count = static_cast<Eigen::Index>(last - first);
    if (count == 0) return;
    const RowMatrixX3f patch = points.middleRows(static_cast<Eigen::Index>(first), count);
    const KdTree patchTree(patch);
    const Neighborhoods nearPatch = patchTree.knn(patch, k);
    const Neighborhoods nearInput = inputTree.knn(patch, k);
    for (Eigen::Index i = 0; i < count; ++i) {
        // The k nearest of the union: merge the two sorted lists.
        std::vector<std::pair<float, Eigen::RowVector3f>> candidates;
        for (int64_t j = nearPatch.begin(std::size_t(i)); j < nearPatch.end(std::size_t(i)); ++j)
            candidates.push_back({nearPatch.distances2[std::size_t(j)], patch.row(nearPatch.indices[std::size_t(j)])});
        for (int64_t j = nearInput.begin(std::size_t(i)); j < nearInput.end(std::size_t(i)); ++j)
            candidates.push_back({nearInput.distances2[std::size_t(j)], input.row(nearInput.indices[std::size_t(j)])});
        std::sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
        candidates.resize(std::min<std::size_t>(candidates.size(), k));
        if (candidates.size() < 3) continue;
        Eigen::Vector3d nearest[k];
        for (std::size_t c = 0; c < candidates.size(); ++c)
            nearest[c] = candidates[c].second.transpose().cast<double>();
        Eigen::Vector3f normal = principalAxes(nearest, candidates.size()).axes.col(0).cast<float>();
        const Eigen::Index row = static_cast<Eigen::Index>(first) + i;
        if (!normal.allFinite() || normal.norm() < 0.5f) continue;
        if (normal.dot(normals.row(row).transpose()) < 0.0f) normal = -normal;
        normals.row(row) = normal.normalized().transpose();
    }
}

/// The detection of a cloud with coincident points, restricted to the first row at each
/// position (the rows its loops already name).
DetectionResult restrictToDistinctRows(const DetectionResult& detection) {
    const CoincidentPoints& coincident = detection.coincident;
    DetectionResult distinct;
    distinct.probability.reserve(coincident.distinctCount());
    distinct.holeId.reserve(coincident.distinctCount());
    for (PointIndex row : coincident.firstRow) {
        distinct.probability.push_back(detection.probability[static_cast<std::size_t>(row)]);
        distinct.holeId.push_back(detection.holeId[static_cast<std::size_t>(row)]);
    }
    distinct.loops = detection.loops;
    for (HoleLoop& loop : distinct.loops)
        for (PointIndex& point : loop.points) point = coincident.distinctOf[static_cast<std::size_t>(point)];
    distinct.spacing = detection.spacing;
    distinct.closure = detection.closure;
    distinct.samplingRegularity = detection.samplingRegularity;
    for (PointIndex row : detection.subsetRows)
        distinct.subsetRows.push_back(coincident.distinctOf[static_cast<std::size_t>(row)]);
    distinct.normalsEstimated = detection.normalsEstimated;
    if (detection.normalsEstimated) {
        distinct.estimatedNormals.resize(static_cast<Eigen::Index>(coincident.distinctCount()), 3);
        for (std::size_t i = 0; i < coincident.distinctCount(); ++i)
            distinct.estimatedNormals.row(static_cast<Eigen::Index>(i)) =
                detection.estimatedNormals.row(coincident.firstRow[i]);
    }
    return distinct;
}

/// The fill of the distinct rows given back to the whole input: every input row as it came
/// (copies included), the results of the fill's own attributes taken from its position's row,
/// then the new points.
FillResult expandToInput(FillResult distinct, const PointCloud& input, const DetectionResult& detection) {
    const CoincidentPoints& coincident = detection.coincident;
    const std::size_t n = input.size(), m = coincident.distinctCount();
    const Eigen::Index added = static_cast<Eigen::Index>(distinct.cloud.size() - m);
    FillResult result;
    result.inputPoints = n;
    result.loops = detection.loops;
    result.holes = std::move(distinct.holes);
    for (FilledHole& hole : result.holes) hole.loop = detection.loops[static_cast<std::size_t>(hole.loop.id)];
    result.timings = std::move(distinct.timings);
    result.warnings = std::move(distinct.warnings);
    result.spacing = distinct.spacing;
    result.closure = distinct.closure;
    result.leftOpen = std::move(distinct.leftOpen);
    result.samplingRegularity = distinct.samplingRegularity;
    result.subsetPoints = distinct.subsetPoints;

    PointCloud& cloud = result.cloud;
    const PointCloud& from = distinct.cloud;
    cloud.positions.resize(static_cast<Eigen::Index>(n) + added, 3);
    cloud.positions.topRows(static_cast<Eigen::Index>(n)) = input.positions;
    cloud.positions.bottomRows(added) = from.positions.bottomRows(added);
    cloud.normals.resize(cloud.positions.rows(), 3);
    if (input.hasNormals()) {
        cloud.normals.topRows(static_cast<Eigen::Index>(n)) = input.normals;
    } else {
        for (std::size_t i = 0; i < n; ++i)
            cloud.normals.row(static_cast<Eigen::Index>(i)) = from.normals.row(coincident.distinctOf[i]);
    }
    cloud.normals.bottomRows(added) = from.normals.bottomRows(added);
    for (const Attribute& column : from.attributes) {
        Attribute& out = cloud.attributes.emplace_back(column.name, column.type, column.components, cloud.size());
        const std::size_t rowSize = column.rowSize();
        const bool produced = column.name == "filled" || column.name == "hole_id" || column.name == "detail";
        const Attribute* own = produced ? nullptr : input.find(column.name);
        for (std::size_t i = 0; i < n; ++i) {
            const uint8_t* source =
                own ? own->bytes.data() + i * rowSize
                    : column.bytes.data() + static_cast<std::size_t>(coincident.distinctOf[i]) * rowSize;
            std::memcpy(out.bytes.data() + i * rowSize, source, rowSize);
        }
        std::memcpy(out.bytes.data() + n * rowSize, column.bytes.data() + m * rowSize,
                    static_cast<std::size_t>(added) * rowSize);
    }
    return result;
}

}  // namespace

std::vector<int32_t> selectLoops(const std::vector<HoleLoop>& loops, const HoleSelection& selection) {
    std::vector<int32_t> chosen;
    if (!selection.ids.empty()) {
        for (int32_t id : selection.ids) {
            const bool known =
                std::any_of(loops.begin(), loops.end(), [&](const HoleLoop& loop) { return loop.id == id; });
            if (!known) throw InputError("no detected hole has id " + std::to_string(id));
        }
    }
    // The loops the selection does not leave open (an explicit id overrides kind and size rules).
    for (const HoleLoop& loop : loops)
        if (leftOpenReason(loop, selection).empty()) chosen.push_back(loop.id);
    std::sort(chosen.begin(), chosen.end());
    chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
    return chosen;
}

std::string leftOpenReason(const HoleLoop& loop, const HoleSelection& selection) {
    if (!selection.ids.empty()) {
        if (std::find(selection.ids.begin(), selection.ids.end(), loop.id) != selection.ids.end()) return "";
        return "not among the ids asked for (holes, --holes)";
    }
    if (loop.isBorder && !selection.includeBorders)
        return "border, " + loop.reason + "; include_borders (--include-borders) fills it";
    if (loop.diameter < selection.minDiameter) return "narrower than min_diameter (--min-diameter)";
    if (loop.diameter > selection.maxDiameter) return "wider than max_diameter (--max-diameter)";
    return "";
}

namespace {
FillResult fillInFrame(std::shared_ptr<const KdTree> tree, const PointCloud& input, DetectionResult detection,
                       const FillOptions& options, Interrupter* interrupter);
}  // namespace

FillResult fillHoles(const PointCloud& input, const FillOptions& options, Interrupter* interrupter) {
    input.validate();
    validateOptions(options);
    checkDetectionInput(input.positions, input.normals, options.detect);
    std::vector<StageTiming> timings;
    frames::FramedTree framed;  // the tree holds the positions in the frame; normals and attributes stay the input's
    {
        TimedStage stage(timings, interrupter, "computing frame");
        framed = frames::framedTree(input.positions);
    }
    const ComputingFrame frame = framed.frame;
    std::shared_ptr<const KdTree> tree = std::move(framed.tree);
    DetectionResult detection;
    {
        TimedStage stage(timings, interrupter, "detect");
        detection = detectHoles(*tree, input.normals, options.detect, interrupter);
    }
    FillResult result = fillInFrame(std::move(tree), input, std::move(detection),
                                    frame.identity() ? options : frames::optionsInFrame(options, frame), interrupter);
    if (!frame.identity()) frames::resultToScene(result, input, frame);
    result.timings.insert(result.timings.begin(), timings.begin(), timings.end());
    return result;
}

namespace {

/// Hands the heap's free pages back to the system between stages (glibc keeps them otherwise:
/// a stage's freed arrays stayed in the process's resident size through the next stages).
void releaseFreedMemory() {
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

/// The fill's detail column, per input row and per new row: the input rows' texture the detail
/// stage evaluated around the holes (0 on the other rows), or with detailOnEveryPoint every
/// input row's.
struct FillColumns {
    InputTexture regionTexture;      ///< the detail stage's, of the rows around the holes
    std::vector<float> inputDetail;  ///< per input row (detailOnEveryPoint), else empty
    std::vector<float> newDetail;    ///< per new row
};

/// The detail stage's texture written into a per-input-row column (its rows only).
void writeRegionDetail(const InputTexture& region, float* column) {
    for (std::size_t e = 0; e < region.points.size(); ++e)
        column[static_cast<std::size_t>(region.points[e])] = region.detail[e];
}

/// The normals the stages compute with: the input's own when usable (they are output as they
/// are), else the ones detection estimated, else estimated now.
void prepareNormals(const KdTree& tree, const PointCloud& input, const DetectionResult& detection,
                    const FillOptions& options, ComputationNormals& normals, FillResult& result,
                    Interrupter* interrupter) {
    TimedStage stage(result.timings, interrupter, "normals check");
    if (detection.normalsEstimated && detection.estimatedNormals.rows() == tree.points().rows()) {
        normals = ComputationNormals::borrowed(detection.estimatedNormals);  // detection estimated them already
        return;
    }
    NormalsCheck check;
    normals = normalsForComputation(tree, input.normals, options.detect.normals, interrupter, nullptr, &check);
    if (check.reoriented) {
        char text[200];
        std::snprintf(text, sizeof text,
                      "the input's normals are not consistently oriented (%.1f%% point against most of their "
                      "neighbours): they were re-oriented for the computation; the output keeps the input's values",
                      100.0 * check.contradicted);
        result.warnings.push_back(text);
    }
}

SmoothCompletion smoothStage(const KdTree& tree, const RowMatrixX3f& normals, const DetectionResult& detection,
                             const std::vector<int32_t>& chosen, const FillOptions& options,
                             std::vector<StageTiming>& timings, Interrupter* interrupter) {
    TimedStage stage(timings, interrupter, "smooth completion");
    std::vector<HoleToFill> holes;
    for (int32_t id : chosen) {
        const HoleLoop& loop = detection.loops[static_cast<std::size_t>(id)];
        holes.push_back({loop.id, loop.points, loop.spacing > 0 ? loop.spacing : detection.spacing});
    }
    SmoothCompletionOptions smooth = options.smooth;
    smooth.resample.seed = options.seed;
    SmoothCompletion completion = completeHoles(tree, normals, holes, smooth, interrupter);
    double region = 0, rbf = 0, resample = 0;
    for (const HolePatchStats& hole : completion.holes)
        region += hole.regionSeconds, rbf += hole.rbfSeconds, resample += hole.resampleSeconds;
    // Summed over holes (they may run in parallel, so these can exceed the stage's wall time).
    timings.push_back({"influence region (sum over holes)", region});
    timings.push_back({"rbf patch (sum over holes)", rbf});
    timings.push_back({"resample (sum over holes)", resample});
    return completion;
}

/// One hole's detail synthesis: its new points [first, first + added) of the completion move
/// (and get normals of the displaced neighbourhood); the detail values go to `columns`.
void detailForHole(const RowMatrixX3f& positions, const KdTree& tree, const RowMatrixX3f& normals,
                   const InfluenceRegion& region, std::size_t first, const FillOptions& options,
                   const InputTexture& texture, FilledHole& hole, SmoothCompletion& completion, FillColumns& columns,
                   Interrupter* interrupter) {
    const Eigen::Index rows = static_cast<Eigen::Index>(hole.patch.added);
    DetailOptions detailOptions = options.detailStage;
    detailOptions.synthesis.seed = deriveSeed(options.seed, SeedStream::Detail, hole.loop.id);
    const RowMatrixX3f smoothPoints = completion.points.middleRows(static_cast<Eigen::Index>(first), rows);
    const RowMatrixX3f smoothNormals = completion.normals.middleRows(static_cast<Eigen::Index>(first), rows);
    const DetailResult detail = synthesizeDetail(positions, normals, tree, region.points, smoothPoints, smoothNormals,
                                                 region.spacing, detailOptions, interrupter, &texture);
    completion.points.middleRows(static_cast<Eigen::Index>(first), rows) = detail.displacedPositions;
    double displacement = 0.0;
    for (Eigen::Index i = 0; i < rows; ++i) {
        columns.newDetail[first + static_cast<std::size_t>(i)] = detail.smoothDetail[static_cast<std::size_t>(i)];
        displacement += std::abs(detail.displacement[static_cast<std::size_t>(i)]);
    }
    reestimateNormals(positions, tree, completion.points, first, first + hole.patch.added, completion.normals);
    FilledHole::Detail& stats = hole.detail;
    stats.ran = true;
    stats.iterations = detail.iterations;
    stats.sourceGrids = detail.sourceGridCount;
    stats.units = detail.unitCount;
    stats.energyStart = detail.energy.empty() ? 0.0 : detail.energy.front();
    stats.energyEnd = detail.energy.empty() ? 0.0 : detail.energy.back();
    stats.meanDisplacement = displacement / (double(rows) * std::max(region.spacing, 1e-30));
    stats.timings = detail.timings;
    stats.amplitudeScale = detail.amplitudeScale;
    stats.relief = detail.ringRelief;
    stats.lowPassLeft = detail.lowPassLeft;
    stats.amplitude = detail.amplitudeReason;
    stats.fallback = detail.fallback;
}

/// The input's detail texture over every region the holes' synthesis reads (detailRegion),
/// computed in one call: the regions of nearby holes overlap.
InputTexture sharedTexture(const RowMatrixX3f& positions, const KdTree& tree, const RowMatrixX3f& normals,
                           const FillOptions& options, const std::vector<FilledHole>& holes,
                           const SmoothCompletion& completion, std::vector<StageTiming>& timings,
                           Interrupter* interrupter) {
    TimedStage stage(timings, interrupter, "detail texture");
    std::vector<uint8_t> needed(static_cast<std::size_t>(positions.rows()), 0);
    std::size_t first = 0;
    for (std::size_t h = 0; h < holes.size(); ++h) {
        const FilledHole& hole = holes[h];
        const Eigen::Index rows = static_cast<Eigen::Index>(hole.patch.added);
        if (hole.patch.added > 0 && hole.patch.error.empty()) {
            const RowMatrixX3f smoothPoints = completion.points.middleRows(static_cast<Eigen::Index>(first), rows);
            const InfluenceRegion& region = completion.regions[h];
            for (const PointIndex i :
                 detailRegion(tree, region.points, smoothPoints, region.spacing, options.detailStage))
                needed[static_cast<std::size_t>(i)] = 1;
        }
        first += hole.patch.added;
    }
    std::vector<PointIndex> points;
    for (std::size_t i = 0; i < needed.size(); ++i)
        if (needed[i]) points.push_back(static_cast<PointIndex>(i));
    return computeInputTexture(positions, normals, tree, points, options.detailStage.texture, interrupter);
}

/// Detail synthesis (paper section 5), hole by hole: the new points of a hole move along their
/// smooth normals by the synthesized relief; input points never move. A hole whose detail
/// stage fails keeps its smooth patch, with the reason in its stats.
void detailStage(const RowMatrixX3f& positions, const KdTree& tree, const RowMatrixX3f& normals,
                 const FillOptions& options, std::vector<FilledHole>& holes, SmoothCompletion& completion,
                 FillColumns& columns, std::vector<StageTiming>& timings, Interrupter* interrupter) {
    TimedStage stage(timings, interrupter, "detail synthesis");
    InputTexture texture = sharedTexture(positions, tree, normals, options, holes, completion, timings, interrupter);
    DetailTimings sum;
    std::size_t first = 0;
    for (std::size_t h = 0; h < holes.size(); ++h) {
        FilledHole& hole = holes[h];
        const std::size_t last = first + hole.patch.added;
        if (hole.patch.added > 0 && hole.patch.error.empty()) {
            try {
                detailForHole(positions, tree, normals, completion.regions[h], first, options, texture, hole,
                              completion, columns, interrupter);
                const DetailTimings& t = hole.detail.timings;
                sum.grids += t.grids, sum.units += t.units, sum.synthesis += t.synthesis;
            } catch (const InputError& error) {
                hole.detail.error = error.what();  // the hole keeps its smooth patch
            }
        }
        first = last;
    }
    // The input rows' detail column is the shared texture's (0 where it was not evaluated).
    columns.regionTexture = std::move(texture);
    timings.push_back({"detail source grids (sum over holes)", sum.grids});
    timings.push_back({"detail patching units (sum over holes)", sum.units});
    timings.push_back({"detail optimisation (sum over holes)", sum.synthesis});
}

/// The rest of the scan's detail texture; the holes' regions keep the values their synthesis
/// copied from.
void detailEverywhere(const RowMatrixX3f& positions, const KdTree& tree, const RowMatrixX3f& normals,
                      const FillOptions& options, FillColumns& columns, std::vector<StageTiming>& timings,
                      Interrupter* interrupter) {
    TimedStage stage(timings, interrupter, "detail texture (every point)");
    const std::size_t n = static_cast<std::size_t>(positions.rows());
    const InputTexture& region = columns.regionTexture;
    columns.inputDetail.assign(n, 0.0f);
    writeRegionDetail(region, columns.inputDetail.data());
    std::vector<PointIndex> remaining;
    for (std::size_t i = 0; i < n; ++i)
        if (region.entries.find(static_cast<PointIndex>(i)) < 0) remaining.push_back(static_cast<PointIndex>(i));
    if (remaining.empty()) return;
    const DetailTexture texture =
        computeDetailTexture(positions, normals, tree, remaining, options.detailStage.texture, interrupter);
    for (std::size_t r = 0; r < remaining.size(); ++r)
        columns.inputDetail[static_cast<std::size_t>(remaining[r])] = texture.detail[r];
}

/// Every input row first (positions, normals and attributes as they came), then the new rows;
/// the existing attributes extended to them (`tree`: over the input rows; may be null when the
/// input has no attributes), then filled, hole_id (`rimIds`: the detection's ids of its loops' rows, -1
/// elsewhere) and detail.
PointCloud assemble(const PointCloud& input, const RowMatrixX3f& normals, const KdTree* tree,
                    const std::vector<std::pair<PointIndex, int32_t>>& rimIds, const SmoothCompletion& completion,
                    const FillColumns& columns, int attributeK) {
    const std::size_t n = input.size();
    const Eigen::Index added = completion.points.rows();
    PointCloud cloud;
    cloud.positions.resize(static_cast<Eigen::Index>(n) + added, 3);
    cloud.positions.topRows(static_cast<Eigen::Index>(n)) = input.positions;
    cloud.positions.bottomRows(added) = completion.points;
    cloud.normals.resize(cloud.positions.rows(), 3);
    cloud.normals.topRows(static_cast<Eigen::Index>(n)) = input.hasNormals() ? input.normals : normals;
    cloud.normals.bottomRows(added) = completion.normals;
    cloud.attributes = input.attributes;
    cloud.removeAttribute("filled");
    cloud.removeAttribute("hole_id");
    cloud.removeAttribute("detail");
    if (!cloud.attributes.empty()) {
        if (!tree) throw std::logic_error("assemble: attributes to extend and no tree");
        extendAttributes(cloud, n, *tree, attributeK);
    }
    // All three added before any is referenced: adding one may move the others.
    cloud.scalarAttribute("filled", ScalarType::UInt8);
    cloud.scalarAttribute("hole_id", ScalarType::Int32);
    cloud.scalarAttribute("detail", ScalarType::Float32);
    float* detailValues = cloud.find("detail")->data<float>();
    if (!columns.inputDetail.empty()) {
        std::copy(columns.inputDetail.begin(), columns.inputDetail.end(), detailValues);
    } else {
        writeRegionDetail(columns.regionTexture, detailValues);
    }
    std::copy(columns.newDetail.begin(), columns.newDetail.end(), detailValues + n);
    uint8_t* filledValues = cloud.find("filled")->data<uint8_t>();
    int32_t* holeIds = cloud.find("hole_id")->data<int32_t>();
    std::fill(filledValues, filledValues + n, uint8_t(0));
    std::fill(holeIds, holeIds + n, -1);
    for (const auto& [row, id] : rimIds) holeIds[static_cast<std::size_t>(row)] = id;
    for (Eigen::Index i = 0; i < added; ++i) {
        filledValues[n + static_cast<std::size_t>(i)] = 1;
        holeIds[n + static_cast<std::size_t>(i)] = completion.holeIds[static_cast<std::size_t>(i)];
    }
    return cloud;
}

}  // namespace

namespace {

/// fillDetectedHoles on `input` with a detection in the computing frame; `tree` is over the
/// input's rows in that frame (its points() are the positions the fill computes with; the
/// input's normals and attributes are used as they are).
FillResult fillInFrame(std::shared_ptr<const KdTree> tree, const PointCloud& input, DetectionResult detection,
                       const FillOptions& options, Interrupter* interrupter) {
    if (tree->size() != input.size()) throw std::logic_error("fillInFrame: the tree is over another cloud");
    if (detection.coincident.any()) {
        if (detection.coincident.distinctOf.size() != input.size())
            throw InputError("the detection was run on another cloud (" +
                             std::to_string(detection.coincident.distinctOf.size()) + " points, this one has " +
                             std::to_string(input.size()) + ")");
        // Coincident points: the fill works on one row per position, like detection did.
        PointCloud framed;
        framed.positions = tree->points();
        framed.normals = input.normals;
        framed.attributes = input.attributes;
        tree.reset();
        PointCloud distinct = distinctRows(framed, detection.coincident);
        auto distinctTree = std::make_shared<const KdTree>(distinct.positions);
        return expandToInput(
            fillInFrame(std::move(distinctTree), distinct, restrictToDistinctRows(detection), options, interrupter),
            input, detection);
    }
    const RowMatrixX3f& positions = tree->points();  // valid while `tree` is held
    if (detection.holeId.size() != input.size())
        throw InputError("the detection was run on another cloud (" + std::to_string(detection.holeId.size()) +
                         " points, this one has " + std::to_string(input.size()) + ")");
    FillResult result;
    result.inputPoints = input.size();
    result.loops = detection.loops;
    result.spacing = detection.spacing;
    result.closure = detection.closure;
    result.samplingRegularity = detection.samplingRegularity;
    result.subsetPoints = detection.subsetRows.size();
    for (const HoleLoop& loop : detection.loops) {
        std::string why = leftOpenReason(loop, options.select);
        if (!why.empty()) result.leftOpen.emplace_back(loop.id, std::move(why));
    }
    std::vector<StageTiming>& timings = result.timings;

    std::vector<float>().swap(detection.probability);  // not used by the fill: its memory freed
    // The detection's hole id per row is -1 but on the loops' rows: kept as (row, id) pairs
    // through the fill (4 bytes a point freed), written out at assembly.
    std::vector<std::pair<PointIndex, int32_t>> rimIds;
    for (std::size_t i = 0; i < detection.holeId.size(); ++i)
        if (detection.holeId[i] != -1) rimIds.emplace_back(static_cast<PointIndex>(i), detection.holeId[i]);
    std::vector<int32_t>().swap(detection.holeId);
    releaseFreedMemory();
    ComputationNormals computation;
    prepareNormals(*tree, input, detection, options, computation, result, interrupter);
    const RowMatrixX3f& normals = computation.get();  // what the stages compute with
    std::vector<int32_t> chosen;
    {
        TimedStage stage(timings, interrupter, "select holes");
        chosen = selectLoops(detection.loops, options.select);
    }
    SmoothCompletion completion = smoothStage(*tree, normals, detection, chosen, options, timings, interrupter);
    for (std::size_t i = 0; i < chosen.size(); ++i)
        result.holes.push_back({detection.loops[static_cast<std::size_t>(chosen[i])], completion.holes[i], {}});

    releaseFreedMemory();
    FillColumns columns{{}, {}, std::vector<float>(static_cast<std::size_t>(completion.points.rows()), 0.0f)};
    if (options.detail && completion.points.rows() > 0)
        detailStage(positions, *tree, normals, options, result.holes, completion, columns, timings, interrupter);
    if (options.detailOnEveryPoint) detailEverywhere(positions, *tree, normals, options, columns, timings, interrupter);
    {
        TimedStage stage(timings, interrupter, "assemble");
        // The input rows are the scene's own; the tree (and the frame's positions it holds) is
        // only needed to extend attributes: without any, its memory goes to the output.
        if (input.attributes.empty()) tree.reset();
        result.cloud = assemble(input, normals, tree.get(), rimIds, completion, columns, options.attributeK);
    }
    return result;
}

}  // namespace

FillResult fillDetectedHoles(const PointCloud& input, const DetectionResult& detection, const FillOptions& options,
                             Interrupter* interrupter) {
    input.validate();
    validateOptions(options);
    std::vector<StageTiming> timings;
    frames::FramedTree framed;
    {
        TimedStage stage(timings, interrupter, "computing frame");
        framed = frames::framedTree(input.positions);
    }
    const ComputingFrame frame = framed.frame;
    std::shared_ptr<const KdTree> tree = std::move(framed.tree);
    FillResult result;
    if (frame.identity()) {
        result = fillInFrame(std::move(tree), input, detection, options, interrupter);
    } else {
        result = fillInFrame(std::move(tree), input, frames::detectionInFrame(detection, frame),
                             frames::optionsInFrame(options, frame), interrupter);
        frames::resultToScene(result, input, frame);
        result.loops = detection.loops;  // the caller's own, bit for bit
        for (FilledHole& hole : result.holes) hole.loop = detection.loops[static_cast<std::size_t>(hole.loop.id)];
    }
    result.timings.insert(result.timings.begin(), timings.begin(), timings.end());
    return result;
}

}  // namespace mend
