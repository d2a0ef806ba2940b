#include "bench_cases.h"

#include "mend/geometry/curvature.h"
#include "mend/geometry/normals.h"
#include "mend/geometry/spacing.h"
#include "mend/holes/detect.h"
#include "mend/pipeline.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

namespace mend::bench {

RowMatrixX3f bumpySphere(long n, unsigned seed, bool whiteNoise) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::vector<Eigen::Vector3d> centers(60);
    for (auto& center : centers) center = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
    RowMatrixX3f points(n, 3);
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (long i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z), phi = golden * i;
        Eigen::Vector3d direction(r * std::cos(phi), r * std::sin(phi), z);
        if (whiteNoise) direction = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
        double radius = 1.0;
        for (const auto& center : centers) radius += 0.02 * std::exp(-(direction - center).squaredNorm() / 0.01);
        points.row(i) = (direction * radius).cast<float>().transpose();
    }
    return points;
}

namespace {

/// The points of a sphere-like cloud whose direction from the origin `removed` rejects, with
/// the unit directions as normals.
template <typename Predicate>
HoledCloud sphereWithout(const RowMatrixX3f& all, Predicate removed) {
    HoledCloud cloud;
    std::vector<Eigen::Index> kept;
    kept.reserve(static_cast<std::size_t>(all.rows()));
    for (Eigen::Index i = 0; i < all.rows(); ++i) {
        if (removed(all.row(i).cast<double>().normalized().transpose())) ++cloud.removed;
        else kept.push_back(i);
    }
    cloud.positions.resize(static_cast<Eigen::Index>(kept.size()), 3);
    cloud.normals.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t k = 0; k < kept.size(); ++k) {
        cloud.positions.row(static_cast<Eigen::Index>(k)) = all.row(kept[k]);
        cloud.normals.row(static_cast<Eigen::Index>(k)) = all.row(kept[k]).normalized();
    }
    return cloud;
}

/// Runs fillHoles, records the pipeline's own stage times and the wall time ("wall").
/// The fill of `holed`'s cloud, whose arrays move into the fill's input (a copy would count
/// against the fill's bytes a point).
FillResult timedFill(HoledCloud& holed, const FillOptions& options, StageTimer& timer) {
    PointCloud cloud;
    cloud.positions = std::move(holed.positions);
    cloud.normals = std::move(holed.normals);
    timer.reset();
    FillResult result = fillHoles(cloud, options);
    timer.stage("wall");
    const double wall = timer.stages.back().second;
    timer.stages.pop_back();
    for (const StageTiming& stage : result.timings) timer.stages.push_back({stage.name, stage.seconds});
    timer.stages.push_back({"wall", wall});
    return result;
}

}  // namespace

HoledCloud holedSphere(long n, int holes, unsigned seed, bool whiteNoise) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::vector<Eigen::Vector3d> centers;
    std::vector<double> radii;
    while (static_cast<int>(centers.size()) < holes) {
        const Eigen::Vector3d candidate = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
        bool apart = true;
        for (const auto& center : centers) apart &= std::acos(std::clamp(candidate.dot(center), -1.0, 1.0)) > 0.3;
        if (!apart) continue;
        centers.push_back(candidate);
        radii.push_back(0.03 + 0.09 * (0.5 + 0.5 * unit(rng)));
    }
    return sphereWithout(bumpySphere(n, seed, whiteNoise), [&](const Eigen::Vector3d& direction) {
        for (std::size_t h = 0; h < centers.size(); ++h)
            if (direction.dot(centers[h]) > std::cos(radii[h])) return true;
        return false;
    });
}

namespace {

std::string runDetect(long n, int holes, StageTimer& timer, bool whiteNoise) {
    HoledCloud holed = holedSphere(n, holes, 1, whiteNoise);
    PointCloud cloud;
    cloud.positions = std::move(holed.positions);
    cloud.normals = std::move(holed.normals);
    timer.reset();
    const DetectionResult result = detectHoles(cloud, DetectOptions{});
    timer.stage("detect");
    int found = 0;
    for (const HoleLoop& loop : result.loops) found += loop.isBorder ? 0 : 1;
    return "\"holes_found\": " + std::to_string(found) + ", \"removed\": " + std::to_string(holed.removed) +
           ", \"regularity\": " + std::to_string(result.samplingRegularity) +
           ", \"subset\": " + std::to_string(result.subsetRows.size());
}

std::string runDetectRegular(long n, int holes, StageTimer& timer) { return runDetect(n, holes, timer, false); }
/// The same on white noise: detection runs on a blue-noise subset (sampling_regularity.h).
std::string runDetectWhiteNoise(long n, int holes, StageTimer& timer) { return runDetect(n, holes, timer, true); }

std::string runFill(long n, int holes, StageTimer& timer) {
    HoledCloud holed = holedSphere(n, holes);
    const FillResult result = timedFill(holed, FillOptions{}, timer);
    const long added = static_cast<long>(result.cloud.size() - result.inputPoints);
    return "\"holes_filled\": " + std::to_string(result.holes.size()) + ", \"added\": " + std::to_string(added) +
           ", \"removed\": " + std::to_string(holed.removed);
}

/// One hole of about `missing` points (the third argument) in a bumpy sphere of n points:
/// smooth completion only, timed per stage, to show that the time follows the hole (its
/// influence region and area), not the cloud.
std::string runHoleSize(long n, int missing, StageTimer& timer) {
    // A cap of area fraction missing/n around +x: 1 - cos(theta) = 2 * missing / n.
    const double cosTheta = 1.0 - 2.0 * double(missing) / double(n);
    HoledCloud holed = sphereWithout(bumpySphere(n, 7), [&](const Eigen::Vector3d& d) { return d.x() > cosTheta; });
    FillOptions options;
    options.detail = false;
    const FillResult result = timedFill(holed, options, timer);
    const long added = static_cast<long>(result.cloud.size() - result.inputPoints);
    return "\"missing\": " + std::to_string(holed.removed) + ", \"added\": " + std::to_string(added) +
           ", \"holes_filled\": " + std::to_string(result.holes.size());
}

/// `holes` small round holes (angular radius 0.02 rad, about 3 spacings at 295k points; centres
/// at least 0.06 rad apart) in a bumpy sphere of n points: the per-hole overhead of each stage.
HoledCloud tinyHoles(long n, int holes) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::vector<Eigen::Vector3d> centers;
    for (int attempt = 0; static_cast<int>(centers.size()) < holes && attempt < 1000 * holes; ++attempt) {
        const Eigen::Vector3d candidate = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
        bool apart = true;
        for (const auto& center : centers) apart &= candidate.dot(center) < std::cos(0.06);
        if (apart) centers.push_back(candidate);
    }
    return sphereWithout(bumpySphere(n, 5), [&](const Eigen::Vector3d& direction) {
        for (const auto& center : centers)
            if (direction.dot(center) > std::cos(0.02)) return true;
        return false;
    });
}

std::string runTinyHoles(long n, int holes, StageTimer& timer, bool detail) {
    HoledCloud holed = tinyHoles(n, holes);
    FillOptions options;
    options.detail = detail;
    const FillResult result = timedFill(holed, options, timer);
    const long added = static_cast<long>(result.cloud.size() - result.inputPoints);
    return "\"holes_filled\": " + std::to_string(result.holes.size()) + ", \"added\": " + std::to_string(added) +
           ", \"removed\": " + std::to_string(holed.removed);
}

std::string runTinyHolesDetail(long n, int holes, StageTimer& timer) { return runTinyHoles(n, holes, timer, true); }
std::string runTinyHolesSmooth(long n, int holes, StageTimer& timer) { return runTinyHoles(n, holes, timer, false); }

std::string runGeometry(long n, int, StageTimer& timer) {
    const RowMatrixX3f points = bumpySphere(n);
    timer.reset();
    const KdTree tree(points);
    timer.stage("kdtree");
    const Neighborhoods knn = tree.knnSelf(16);
    timer.stage("knn16");
    const double spacing = meanSpacing(knn);
    timer.stage("spacing");
    RowMatrixX3f normals = estimateNormals(points, knn);
    timer.stage("normals");
    orientNormals(points, knn, normals, NormalOptions{}.orientK);
    timer.stage("orient");
    const std::vector<float> curvature = meanCurvature(points, normals, knn);
    timer.stage("curvature");
    return "\"spacing\": " + std::to_string(spacing) + ", \"knn_entries\": " + std::to_string(knn.indices.size());
}

}  // namespace

const std::vector<Case>& cases() {
    static const std::vector<Case> all = {
        {"geometry", runGeometry},
        {"detect", runDetectRegular},
        {"detect_white", runDetectWhiteNoise},
        {"fill", runFill},
        {"hole_size", runHoleSize},
        {"tiny_holes", runTinyHolesDetail},
        {"tiny_holes_smooth", runTinyHolesSmooth},
    };
    return all;
}

}  // namespace mend::bench
