#include "mend/smooth/smooth_completion.h"

#include "mend/geometry/local_quadric.h"
#include "mend/numeric.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>

namespace mend {
namespace {

// The shape ratio at which the coarse levels' regularization has faded to 0: a region no
// quadric holds (a quadric plus relief measures 1.2-1.8) keeps interpolating.
constexpr double kShapeRatioLimit = 3.0;
// Window of the local quadrics that measure the relief, in spacings (the detail stage's and
// the benchmark's roughness window).
constexpr double kShapeWindow = 5.0;
// Windows of the shape ratio's relief term are centred at up to this many region points.
constexpr std::size_t kShapeCenters = 1000;

double secondsSince(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The region's residual to one quadric over its residual to local quadrics (see
/// SmoothCompletionOptions::shapeRegularization); 0 when either cannot be measured.
double shapeRatio(const KdTree& tree, const std::vector<PointIndex>& region, double window, double spacing) {
    const RowMatrixX3f& points = tree.points();
    const QuadricResidual whole =
        quadricResidual(points, region.data(), static_cast<int64_t>(region.size()), window * spacing);
    const std::size_t stride = std::max<std::size_t>(1, region.size() / kShapeCenters);
    RowMatrixX3f centers(static_cast<Eigen::Index>((region.size() + stride - 1) / stride), 3);
    for (std::size_t i = 0, r = 0; i < region.size(); i += stride, ++r)
        centers.row(static_cast<Eigen::Index>(r)) = points.row(region[i]);
    const RoughnessTerms local = quadricRoughnessTerms(points, tree, centers, static_cast<float>(window * spacing));
    if (!whole.measured || local.centers == 0 || !(local.uu > 0.0)) return 0.0;
    return std::sqrt(whole.uu / local.uu);
}

}  // namespace

HoleCompletion completeHole(const KdTree& tree, const RowMatrixX3f& normals, const HoleToFill& hole,
                            const SmoothCompletionOptions& options, HolePatchStats* stats, Interrupter* interrupter) {
    HolePatchStats local;
    HolePatchStats& out = stats ? *stats : local;
    out.id = hole.id;
    out.loopPoints = hole.loop.size();

    auto start = std::chrono::steady_clock::now();
    HoleCompletion completion;
    completion.region = computeInfluenceRegion(tree, normals, hole.loop, hole.spacing, options.influence);
    const InfluenceRegion& region = completion.region;
    out.regionSeconds = secondsSince(start);
    out.regionPoints = region.points.size();
    out.variance = region.variance, out.curvature = region.curvature;
    out.offset = region.offset, out.spacing = region.spacing;
    throwIfInterrupted(interrupter);

    start = std::chrono::steady_clock::now();
    const RowMatrixX3f& points = tree.points();
    RowMatrixX3f regionPoints(static_cast<Eigen::Index>(region.points.size()), 3);
    RowMatrixX3f regionNormals(regionPoints.rows(), 3);
    for (std::size_t i = 0; i < region.points.size(); ++i) {
        regionPoints.row(static_cast<Eigen::Index>(i)) = points.row(region.points[i]);
        regionNormals.row(static_cast<Eigen::Index>(i)) = normals.row(region.points[i]);
    }
    RbfOptions rbf = options.rbf;
    if (options.shapeRegularization > 0.0) {
        out.shapeRatio = shapeRatio(tree, region.points, kShapeWindow, region.spacing);
        if (out.shapeRatio > 0.0) {
            const double t = std::clamp((kShapeRatioLimit - out.shapeRatio) / (kShapeRatioLimit - 1.0), 0.0, 1.0);
            rbf.coarseRegularization += options.shapeRegularization * t;
        }
    }
    out.coarseRegularization = rbf.coarseRegularization;
    const MultiLevelRbf surface = MultiLevelRbf::fit(regionPoints, regionNormals, region.spacing, rbf, interrupter);
    out.rbfSeconds = secondsSince(start);
    out.rbfLevels = surface.levels();
    out.rbfCenters = 0;
    for (int level = 0; level < surface.levels(); ++level) out.rbfCenters += surface.centers(level);
    out.shape = surface.hasBase() ? "spline" : surface.levels() > 1 ? "quadric" : "local";
    out.quadricResidual = surface.quadricResidual() >= 0 ? surface.quadricResidual() / region.spacing : -1.0;
    if (out.shape == "local") {
        out.shapeReason = "local quadrics (the region lies within one finest support)";
    } else {
        char text[160];
        std::snprintf(text, sizeof text, "%s (the region lies %.2f spacings RMS from one quadric)",
                      out.shape == "spline" ? "polyharmonic spline" : "one quadric", out.quadricResidual);
        out.shapeReason = text;
    }

    start = std::chrono::steady_clock::now();
    ResampleOptions resample = options.resample;
    resample.seed = deriveSeed(options.resample.seed, SeedStream::Thinning, hole.id);
    completion.patch = resampleHole(surface, region, tree, normals, resample, interrupter);
    out.resampleSeconds = secondsSince(start);
    out.voxels = completion.patch.voxels;
    out.added = static_cast<std::size_t>(completion.patch.points.rows());
    return completion;
}

namespace {

/// Two loops next to each other (a cut hole beside a scan's own gap) can grow patches over the
/// same surface: one crosses the strip between them. Patches are taken smallest first (the
/// one that spilled over is the larger); each drops its points closer than its Poisson-disk
/// radius to a point the earlier ones kept, so the union has the input's density and no
/// second sheet (smallest first: the spilled points are the less accurate ones).
void dropOverlapsBetweenPatches(std::vector<ResampledPatch>& patches, std::vector<HolePatchStats>& stats) {
    struct Box {
        Eigen::Array3f lower, upper;
    };
    auto boxOf = [](const RowMatrixX3f& points) {
        return Box{points.colwise().minCoeff().transpose().array(), points.colwise().maxCoeff().transpose().array()};
    };
    std::vector<Box> boxes(patches.size());
    std::vector<std::unique_ptr<KdTree>> trees(patches.size());
    std::vector<std::size_t> order(patches.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return patches[a].points.rows() < patches[b].points.rows(); });
    for (std::size_t rank = 0; rank < order.size(); ++rank) {
        const std::size_t i = order[rank];
        ResampledPatch& patch = patches[i];
        if (patch.points.rows() == 0) continue;
        boxes[i] = boxOf(patch.points);
        const float radius = static_cast<float>(patch.diskRadius);
        std::vector<uint8_t> keep(static_cast<std::size_t>(patch.points.rows()), 1);
        bool dropped = false;
        for (std::size_t earlier = 0; earlier < rank; ++earlier) {
            const std::size_t j = order[earlier];
            if (!trees[j]) continue;
            if (((boxes[j].lower - radius) > boxes[i].upper).any() ||
                ((boxes[j].upper + radius) < boxes[i].lower).any())
                continue;
            const Neighborhoods nearest = trees[j]->knn(patch.points, 1);
            for (std::size_t k = 0; k < keep.size(); ++k)
                if (nearest.count(k) > 0 && nearest.distances2[nearest.begin(k)] < radius * radius)
                    keep[k] = 0, dropped = true;
        }
        if (dropped) {
            Eigen::Index kept = 0;
            for (std::size_t k = 0; k < keep.size(); ++k) {
                if (!keep[k]) continue;
                patch.points.row(kept) = patch.points.row(static_cast<Eigen::Index>(k));
                patch.normals.row(kept) = patch.normals.row(static_cast<Eigen::Index>(k));
                ++kept;
            }
            patch.points.conservativeResize(kept, 3);
            patch.normals.conservativeResize(kept, 3);
            stats[i].added = static_cast<std::size_t>(kept);
            if (kept == 0) continue;
            boxes[i] = boxOf(patch.points);
        }
        trees[i] = std::make_unique<KdTree>(patch.points);
    }
}

}  // namespace

SmoothCompletion completeHoles(const KdTree& tree, const RowMatrixX3f& normals, const std::vector<HoleToFill>& holes,
                               const SmoothCompletionOptions& options, Interrupter* interrupter) {
    if (normals.rows() != tree.points().rows())
        throw InputError("smooth completion: normals and points differ in count");
    std::vector<ResampledPatch> patches(holes.size());
    std::vector<InfluenceRegion> regions(holes.size());
    std::vector<HolePatchStats> stats(holes.size());
    std::atomic<bool> cancelled{false};
    std::atomic<int> finished{0};
    auto fillOne = [&](std::size_t i) {
        if (cancelled.load()) return;
        try {
            HoleCompletion completion = completeHole(tree, normals, holes[i], options, &stats[i], interrupter);
            patches[i] = std::move(completion.patch);
            regions[i] = std::move(completion.region);
        } catch (const Cancelled&) {
            cancelled.store(true);
        } catch (const std::exception& error) {
            // One hole that cannot be fitted does not stop the others.
            stats[i].id = holes[i].id;
            stats[i].error = error.what();
            patches[i] = ResampledPatch{};
            regions[i] = InfluenceRegion{};
        }
        const int done = ++finished;
        if (interrupter && interrupter->wasInterrupted(100 * done / int(holes.size()))) cancelled.store(true);
    };
    tbb::parallel_for(std::size_t(0), holes.size(), fillOne);
    if (cancelled.load()) throw Cancelled();

    dropOverlapsBetweenPatches(patches, stats);

    SmoothCompletion result;
    std::size_t total = 0;
    for (const ResampledPatch& patch : patches) total += static_cast<std::size_t>(patch.points.rows());
    result.points.resize(static_cast<Eigen::Index>(total), 3);
    result.normals.resize(static_cast<Eigen::Index>(total), 3);
    result.holeIds.reserve(total);
    Eigen::Index row = 0;
    for (std::size_t i = 0; i < holes.size(); ++i) {
        const ResampledPatch& patch = patches[i];
        if (patch.points.rows() == 0) continue;
        result.points.middleRows(row, patch.points.rows()) = patch.points;
        result.normals.middleRows(row, patch.points.rows()) = patch.normals;
        result.holeIds.insert(result.holeIds.end(), static_cast<std::size_t>(patch.points.rows()), holes[i].id);
        row += patch.points.rows();
    }
    result.holes = std::move(stats);
    result.regions = std::move(regions);
    return result;
}

}  // namespace mend
