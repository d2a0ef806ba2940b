// Smooth completion (influence region, multi-level RBF, OpenVDB resampling, pipeline) on
// procedural clouds whose true surface, hole and rim are known.
#include "mend/holes/detect.h"
#include "mend/smooth/influence_region.h"
#include "mend/pipeline.h"
#include "mend/smooth/rbf.h"
#include "mend/smooth/resample.h"
#include "mend/smooth/smooth_completion.h"
#include "mend/geometry/spacing.h"

#include "procedural.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <Eigen/Geometry>

#include <cstring>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <functional>
#include <random>

namespace mend {
namespace {

/// A cloud with a hole cut out of it, and everything the checks need to know about it.
struct HoledCloud {
    RowMatrixX3f points;    ///< kept points
    RowMatrixX3f normals;   ///< their true normals
    RowMatrixX3f removed;   ///< the cut-out true points
    std::vector<int32_t> loop;  ///< rim: kept points within 1.5 spacings of the cut, by angle
    std::vector<int32_t> outline;  ///< a cleaner rim: one point per spacing of angle
    double spacing = 0;
};

/// Cuts the points for which `depth` > 0 (depth ~ distance inside the cut) and traces the rim
/// as the kept points with depth > -1.5 spacings, ordered by angle around `centre` in the plane
/// with normal `axis`.
HoledCloud cut(const RowMatrixX3f& all, const RowMatrixX3f& allNormals, const std::function<double(const Eigen::Vector3d&)>& depth,
               const Eigen::Vector3d& centre, const Eigen::Vector3d& axis) {
    HoledCloud cloud;
    {
        const KdTree tree(all);
        cloud.spacing = meanSpacing(tree);
    }
    std::vector<Eigen::Index> kept, removed;
    for (Eigen::Index i = 0; i < all.rows(); ++i)
        (depth(all.row(i).cast<double>().transpose()) > 0 ? removed : kept).push_back(i);
    cloud.points.resize(static_cast<Eigen::Index>(kept.size()), 3);
    cloud.normals.resize(cloud.points.rows(), 3);
    for (std::size_t i = 0; i < kept.size(); ++i) {
        cloud.points.row(static_cast<Eigen::Index>(i)) = all.row(kept[i]);
        cloud.normals.row(static_cast<Eigen::Index>(i)) = allNormals.row(kept[i]);
    }
    cloud.removed.resize(static_cast<Eigen::Index>(removed.size()), 3);
    for (std::size_t i = 0; i < removed.size(); ++i) cloud.removed.row(static_cast<Eigen::Index>(i)) = all.row(removed[i]);
    const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
    std::vector<std::pair<double, int32_t>> rim;
    for (Eigen::Index i = 0; i < cloud.points.rows(); ++i) {
        const Eigen::Vector3d p = cloud.points.row(i).cast<double>().transpose();
        if (depth(p) > -1.5 * cloud.spacing) rim.push_back({std::atan2((p - centre).dot(v), (p - centre).dot(u)), int32_t(i)});
    }
    std::sort(rim.begin(), rim.end());
    for (const auto& [angle, index] : rim) cloud.loop.push_back(index);
    // The outline: per angular bin about one spacing wide, the rim point nearest the cut.
    double meanRadius = 0;
    for (const auto& [angle, index] : rim) {
        const Eigen::Vector3d d = cloud.points.row(index).cast<double>().transpose() - centre;
        meanRadius += (d - d.dot(axis) * axis).norm() / double(rim.size());
    }
    const int bins = std::max(16, int(std::lround(2 * M_PI * meanRadius / cloud.spacing)));
    std::vector<std::pair<double, int32_t>> best(bins, {-1e30, -1});
    for (const auto& [angle, index] : rim) {
        const int bin = std::clamp(int((angle + M_PI) / (2 * M_PI) * bins), 0, bins - 1);
        const double d = depth(cloud.points.row(index).cast<double>().transpose());
        if (d > best[bin].first) best[bin] = {d, index};
    }
    for (const auto& [d, index] : best)
        if (index >= 0) cloud.outline.push_back(index);
    return cloud;
}

/// Sphere of radius 1 (20k points) with the cap z > cos(angle) removed.
HoledCloud sphereWithCap(double angle, int n = 20000) {
    const RowMatrixX3f all = testing::fibonacciSphere(n, 1.0f);
    RowMatrixX3f normals = all.rowwise().normalized();
    const double height = std::cos(angle);
    // Depth: the arc distance inside the cut circle (negative outside it).
    auto depth = [angle](const Eigen::Vector3d& p) { return angle - std::acos(std::clamp(p.z() / p.norm(), -1.0, 1.0)); };
    return cut(all, normals, depth,
               Eigen::Vector3d(0, 0, height), Eigen::Vector3d::UnitZ());
}

/// A height field z = height(x, y) sampled on a jittered 100 x 100 grid of spacing 1, centred at
/// the origin, with true normals.
void heightField(const std::function<double(double, double)>& height, RowMatrixX3f& points, RowMatrixX3f& normals) {
    points = testing::jitteredPlane(100, 1.0f, 0.25f, 7);
    points.col(0).array() -= 49.5f;
    points.col(1).array() -= 49.5f;
    normals.resize(points.rows(), 3);
    const double e = 1e-4;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        const double x = points(i, 0), y = points(i, 1);
        points(i, 2) = static_cast<float>(height(x, y));
        const double dx = (height(x + e, y) - height(x - e, y)) / (2 * e);
        const double dy = (height(x, y + e) - height(x, y - e)) / (2 * e);
        normals.row(i) = Eigen::Vector3d(-dx, -dy, 1).normalized().cast<float>().transpose();
    }
}

/// An elliptical hole of semi-axes a, b (in x, y) at the origin of a height field.
HoledCloud fieldWithHole(const std::function<double(double, double)>& height, double a, double b) {
    RowMatrixX3f points, normals;
    heightField(height, points, normals);
    // Depth: (1 - elliptical radius) times the smaller axis, roughly a distance in the plane.
    auto depth = [&](const Eigen::Vector3d& p) {
        return (1.0 - std::sqrt(std::pow(p.x() / a, 2) + std::pow(p.y() / b, 2))) * std::min(a, b);
    };
    return cut(points, normals, depth, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
}

struct PatchChecks {
    double coverage = 0;        ///< removed points with an added point within 2 spacings
    double densityRatio = 0;    ///< added / removed
    double minInputDistance = 0;  ///< in spacings
};

PatchChecks check(const HoledCloud& cloud, const ResampledPatch& patch) {
    PatchChecks result;
    result.densityRatio = double(patch.points.rows()) / double(cloud.removed.rows());
    if (patch.points.rows() == 0) return result;
    const KdTree added(patch.points);
    const Neighborhoods nearestAdded = added.knn(cloud.removed, 1);
    int covered = 0;
    for (std::size_t i = 0; i < nearestAdded.size(); ++i)
        if (std::sqrt(nearestAdded.distances2[i]) <= 2.0 * cloud.spacing) ++covered;
    result.coverage = double(covered) / double(cloud.removed.rows());
    const KdTree input(cloud.points);
    const Neighborhoods nearestInput = input.knn(patch.points, 1);
    double closest = std::numeric_limits<double>::infinity();
    for (float d2 : nearestInput.distances2) closest = std::min(closest, std::sqrt(double(d2)));
    result.minInputDistance = closest / cloud.spacing;
    return result;
}

ResampledPatch fill(const HoledCloud& cloud, HolePatchStats* stats = nullptr, const SmoothCompletionOptions& options = {}) {
    const KdTree tree(cloud.points);
    return completeHole(tree, cloud.normals, {0, cloud.loop, 0.0}, options, stats).patch;
}

TEST(SmoothCompletion, SphereCapIsFilledOnTheSphere) {
    const double angle = 0.4;  // cap of ~470 of 20k points
    const HoledCloud cloud = sphereWithCap(angle);
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    ASSERT_GT(patch.points.rows(), 0);
    double worstRadius = 0, worstNormal = 0, worstTrueNormal = 0;
    const KdTree input(cloud.points);
    const Neighborhoods nearest = input.knn(patch.points, 1);
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const Eigen::Vector3d p = patch.points.row(i).cast<double>().transpose();
        worstRadius = std::max(worstRadius, std::abs(p.norm() - 1.0));
        // No added point outside the hole: inside the cap, up to the rim's own raggedness.
        EXPECT_LT(std::acos(std::clamp(p.z() / p.norm(), -1.0, 1.0)), angle + 0.5 * cloud.spacing);
        // Normals: close to the sphere's everywhere, and across the rim (added points within 2
        // spacings of an input point) close to the nearest input normal: no crease at the seam.
        const Eigen::Vector3d n = patch.normals.row(i).cast<double>().transpose();
        worstTrueNormal = std::max(worstTrueNormal, std::acos(std::clamp(n.dot(p.normalized()), -1.0, 1.0)));
        const Eigen::Vector3d rimNormal = cloud.normals.row(nearest.indices[i]).cast<double>().transpose();
        if (std::sqrt(nearest.distances2[i]) <= 2 * cloud.spacing)
            worstNormal = std::max(worstNormal, std::acos(std::clamp(n.dot(rimNormal), -1.0, 1.0)));
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf("sphere cap: removed %ld, added %ld, region %zu, R %.2f spacings, levels %d, "
                "max |r-1| %.2e, max normal angle: to the sphere's %.2f deg, to the nearest rim normal %.2f deg, "
                "coverage %.4f, density %.3f, min dist %.2f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), stats.regionPoints, stats.offset / stats.spacing,
                stats.rbfLevels, worstRadius, worstTrueNormal * 180 / M_PI, worstNormal * 180 / M_PI, checks.coverage,
                checks.densityRatio, checks.minInputDistance);
    EXPECT_LT(worstRadius, 0.002);  // 0.2% of the radius
    EXPECT_LT(worstTrueNormal * 180 / M_PI, 2.0);
    EXPECT_LT(worstNormal * 180 / M_PI, 10.0);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

TEST(SmoothCompletion, PlaneHoleIsFilledFlat) {
    const HoledCloud cloud = fieldWithHole([](double, double) { return 0.0; }, 12, 12);
    const ResampledPatch patch = fill(cloud);
    ASSERT_GT(patch.points.rows(), 0);
    double worstZ = 0, worstNormal = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        worstZ = std::max(worstZ, double(std::abs(patch.points(i, 2))));
        worstNormal = std::max(worstNormal, std::acos(std::clamp(double(patch.normals(i, 2)), -1.0, 1.0)));
        EXPECT_LT(std::hypot(patch.points(i, 0), patch.points(i, 1)), 12.0 + 1.5 * cloud.spacing);  // inside the rim
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf("plane: removed %ld added %ld max |z| %.2e max normal tilt %.3f deg coverage %.4f min dist %.2f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), worstZ, worstNormal * 180 / M_PI, checks.coverage,
                checks.minInputDistance);
    EXPECT_LT(worstZ, 1e-3 * cloud.spacing);
    EXPECT_LT(worstNormal * 180 / M_PI, 0.5);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

TEST(SmoothCompletion, RelievedPlaneGetsApproximatingCoarseLevels) {
    // Ripples of 0.4 spacings over a plane, wavelength 7 spacings, a hole of radius 12: the ring
    // is a quadric plus relief (shape ratio near 1), so the coarser RBF levels approximate and
    // the patch does not carry the rim's ripples into the hole (SmoothCompletionOptions::
    // shapeRegularization). Against interpolating levels: the patch's height above the plane
    // (the relief's mean surface) and its distance to the rippled truth both fall.
    auto ripples = [](double x, double y) { return 0.4 * std::sin(2 * M_PI * x / 7.0) * std::sin(2 * M_PI * y / 7.0); };
    const HoledCloud cloud = fieldWithHole(ripples, 12, 12);
    SmoothCompletionOptions interpolating;
    interpolating.shapeRegularization = 0.0;
    HolePatchStats adaptive, plain;
    const ResampledPatch patch = fill(cloud, &adaptive), reference = fill(cloud, &plain, interpolating);
    ASSERT_GT(patch.points.rows(), 0);
    ASSERT_GT(reference.points.rows(), 0);
    auto measure = [&](const ResampledPatch& p, double& height, double& error) {
        height = error = 0.0;
        for (Eigen::Index i = 0; i < p.points.rows(); ++i) {
            height += std::abs(double(p.points(i, 2)));
            error += std::abs(double(p.points(i, 2)) - ripples(p.points(i, 0), p.points(i, 1)));
        }
        height /= double(p.points.rows()), error /= double(p.points.rows());
    };
    double height, error, plainHeight, plainError;
    measure(patch, height, error);
    measure(reference, plainHeight, plainError);
    std::printf("rippled plane: shape ratio %.2f, coarse regularization %.3f; mean |z| %.3f (interpolating %.3f), "
                "mean error to the ripples %.3f (%.3f) spacings\n",
                adaptive.shapeRatio, adaptive.coarseRegularization, height / cloud.spacing, plainHeight / cloud.spacing,
                error / cloud.spacing, plainError / cloud.spacing);
    EXPECT_LT(adaptive.shapeRatio, 2.0);
    EXPECT_GT(adaptive.coarseRegularization, 0.15);
    EXPECT_EQ(plain.coarseRegularization, 0.0);
    EXPECT_LT(height, 0.8 * plainHeight);
    EXPECT_LT(error, plainError);
    EXPECT_GE(check(cloud, patch).coverage, 0.98);
}

TEST(SmoothCompletion, CurvedCleanShapeKeepsInterpolating) {
    // A clean sphere: the whole ring is no height-field quadric up to a relief it does not
    // have, so the coarse levels keep interpolating and the patch is the same as with the
    // rule off.
    const HoledCloud cloud = sphereWithCap(0.4);
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    SmoothCompletionOptions off;
    off.shapeRegularization = 0.0;
    const ResampledPatch reference = fill(cloud, nullptr, off);
    std::printf("sphere cap: shape ratio %.1f, coarse regularization %.3f\n", stats.shapeRatio, stats.coarseRegularization);
    EXPECT_GT(stats.shapeRatio, 3.0);
    EXPECT_EQ(stats.coarseRegularization, 0.0);
    ASSERT_EQ(patch.points.rows(), reference.points.rows());
    EXPECT_TRUE(patch.points == reference.points);
}

TEST(SmoothCompletion, SaddleHoleWithNonPlanarRimFollowsTheSaddle) {
    const double c = 0.02;  // rim height varies by +-2.9 spacings around a hole of radius 12
    auto saddle = [c](double x, double y) { return c * (x * x - y * y); };
    const HoledCloud cloud = fieldWithHole(saddle, 12, 12);
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    ASSERT_GT(patch.points.rows(), 0);
    double worst = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i)
        worst = std::max(worst, std::abs(patch.points(i, 2) - saddle(patch.points(i, 0), patch.points(i, 1))));
    const PatchChecks checks = check(cloud, patch);
    std::printf("saddle: removed %ld added %ld max |z - saddle| %.3e spacings, R %.2f, coverage %.4f, min dist %.2f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), worst / cloud.spacing, stats.offset / stats.spacing,
                checks.coverage, checks.minInputDistance);
    // The rim's normals tilt by up to 25 degrees; quadrics in those tilted frames do not
    // reproduce a saddle exactly: the patch sits ~0.09 spacings low at the centre (3% of the
    // rim's +-2.9 spacings of height).
    EXPECT_LT(worst, 0.15 * cloud.spacing);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

TEST(SmoothCompletion, ElongatedHoleOnACurvedSheet) {
    auto trough = [](double x, double) { return 0.01 * x * x; };
    const HoledCloud cloud = fieldWithHole(trough, 20, 5);
    const ResampledPatch patch = fill(cloud);
    ASSERT_GT(patch.points.rows(), 0);
    double worst = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const double x = patch.points(i, 0), y = patch.points(i, 1);
        worst = std::max(worst, std::abs(patch.points(i, 2) - trough(x, y)));
        EXPECT_LT(std::pow(x / 21.5, 2) + std::pow(y / 6.5, 2), 1.0)
            << "at " << x << " " << y << " " << patch.points(i, 2) << " trough " << trough(x, y);  // inside the rim's ellipse
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf("elongated: removed %ld added %ld max |z - trough| %.3e spacings coverage %.4f density %.3f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), worst / cloud.spacing, checks.coverage,
                checks.densityRatio);
    EXPECT_LT(worst, 0.02 * cloud.spacing);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

TEST(InfluenceRegion, OffsetIsAFewSpacingsForAFlatRoundHoleAndGrowsWithRoughness) {
    const HoledCloud round = fieldWithHole([](double, double) { return 0.0; }, 12, 12);
    const KdTree roundTree(round.points);
    const InfluenceRegion flat = computeInfluenceRegion(roundTree, round.normals, round.outline, 0.0);
    const double flatR = flat.offset / flat.spacing;
    // baseOffset (8) plus the small roughness of a sampled round rim.
    EXPECT_GE(flatR, 7.0);
    EXPECT_LE(flatR, 10.0);
    EXPECT_LT(std::sqrt(flat.variance), 1e-6);

    // Out-of-plane roughness: the same rim with heights jittered by +-0.6 spacings.
    RowMatrixX3f bumpy = round.points;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> jitter(-0.6f, 0.6f);
    for (int32_t index : round.outline) bumpy(index, 2) += jitter(rng) * float(round.spacing);
    const KdTree bumpyTree(bumpy);
    const InfluenceRegion rough = computeInfluenceRegion(bumpyTree, round.normals, round.outline, 0.0);
    // In-plane roughness: a star-shaped rim.
    const HoledCloud starCloud = [] {
        RowMatrixX3f points, normals;
        heightField([](double, double) { return 0.0; }, points, normals);
        return cut(points, normals,
                   [](const Eigen::Vector3d& p) { return 12.0 + 3.0 * std::sin(10 * std::atan2(p.y(), p.x())) - p.head<2>().norm(); },
                   Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    }();
    const KdTree starTree(starCloud.points);
    const InfluenceRegion star = computeInfluenceRegion(starTree, starCloud.normals, starCloud.outline, 0.0);
    std::printf("R (spacings): flat round %.2f (k' %.3f), z-jittered rim %.2f (E' %.3f), star rim %.2f (k' %.3f)\n", flatR,
                flat.curvature * flat.spacing, rough.offset / rough.spacing, std::sqrt(rough.variance) / rough.spacing,
                star.offset / star.spacing, star.curvature * star.spacing);
    // R = |E| (base + gain * roughness): the rough rims add to the flat one's R.
    EXPECT_GT(rough.offset - flat.offset, 0.5 * flat.spacing);
    EXPECT_GT(star.offset - flat.offset, 0.2 * flat.spacing);

    // The region is the ring around the hole: every point within R of the hull, none farther.
    EXPECT_GT(flat.points.size(), 4 * round.outline.size());
    for (int32_t index : flat.points) {
        const double r = std::hypot(round.points(index, 0), round.points(index, 1));
        EXPECT_LT(r, 12.0 + flat.offset + 2 * round.spacing);
    }
}

TEST(InfluenceRegion, StaysOnTheRimsSheetOfAThinObject) {
    // Two sheets 0.8 spacings apart facing away from each other (a thin plate); the hole is in
    // the top sheet only, so the bottom sheet shows through it.
    RowMatrixX3f top, topNormals;
    heightField([](double, double) { return 0.4; }, top, topNormals);
    RowMatrixX3f bottom = testing::jitteredPlane(100, 1.0f, 0.25f, 11);
    bottom.col(0).array() -= 49.5f;
    bottom.col(1).array() -= 49.5f;
    bottom.col(2).setConstant(-0.4f);
    RowMatrixX3f all(top.rows() + bottom.rows(), 3), normals(top.rows() + bottom.rows(), 3);
    all << top, bottom;
    normals.topRows(top.rows()) = topNormals;
    normals.bottomRows(bottom.rows()).rowwise() = Eigen::RowVector3f(0, 0, -1);
    const HoledCloud cloud = cut(
        all, normals, [](const Eigen::Vector3d& p) { return p.z() > 0 ? 10.0 - p.head<2>().norm() : -100.0; },
        Eigen::Vector3d(0, 0, 0.4), Eigen::Vector3d::UnitZ());
    const KdTree tree(cloud.points);
    const InfluenceRegion region = computeInfluenceRegion(tree, cloud.normals, cloud.loop, 0.0);
    int below = 0;
    for (int32_t index : region.points) below += cloud.points(index, 2) < 0;
    EXPECT_EQ(below, 0);
    EXPECT_GT(region.points.size(), 3 * cloud.loop.size());
}

/// A thin flattened ellipsoid x^2/9 + y^2/2.25 + z^2/0.09 = 1 (a tongue 6 long, 0.6 thick, like
/// an ear) with its tip x > 1.8 cut off: the rim runs round the thin part, its normals face up
/// on one side and down on the other, and the missing surface is a cap over both sides.
HoledCloud tongueWithoutItsTip(int n = 40000) {
    const Eigen::Array3f radii(3.0f, 1.5f, 0.3f);
    RowMatrixX3f all = testing::fibonacciSphere(n, 1.0f);
    RowMatrixX3f normals(all.rows(), 3);
    for (Eigen::Index i = 0; i < all.rows(); ++i) {
        const Eigen::Array3f unit = all.row(i).transpose().array();
        all.row(i) = (unit * radii).matrix().transpose();
        normals.row(i) = (unit / radii).matrix().normalized().transpose();
    }
    return cut(all, normals, [](const Eigen::Vector3d& p) { return p.x() - 1.8; }, Eigen::Vector3d(1.8, 0, 0),
               Eigen::Vector3d::UnitX());
}

/// Distance of p from the tongue's surface, to first order (|F| / |grad F|).
double tongueDistance(const Eigen::Vector3d& p) {
    const Eigen::Vector3d inverse2(1.0 / 9.0, 1.0 / 2.25, 1.0 / 0.09);
    const double value = p.cwiseProduct(p).dot(inverse2) - 1.0;
    return std::abs(value) / (2.0 * p.cwiseProduct(inverse2)).norm();
}

TEST(InfluenceRegion, KeepsBothSidesOfARimThatWrapsRoundAThinPart) {
    const HoledCloud cloud = tongueWithoutItsTip();
    const KdTree tree(cloud.points);
    const InfluenceRegion region = computeInfluenceRegion(tree, cloud.normals, cloud.loop, 0.0);
    int above = 0, below = 0;
    for (int32_t index : region.points) (cloud.points(index, 2) > 0 ? above : below) += 1;
    // Symmetric shape: both sides of the rim's ring, in about equal parts.
    EXPECT_GT(above, 0.4 * region.points.size());
    EXPECT_GT(below, 0.4 * region.points.size());
}

TEST(SmoothCompletion, CapOverACutOffThinTipStaysOnTheSurface) {
    const HoledCloud cloud = tongueWithoutItsTip();
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    ASSERT_GT(patch.points.rows(), 0);
    double worst = 0, mean = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const double d = tongueDistance(patch.points.row(i).cast<double>().transpose()) / cloud.spacing;
        worst = std::max(worst, d);
        mean += d / double(patch.points.rows());
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf("tongue tip: region %zu, added %td (removed %td), coverage %.3f, mean %.2f max %.2f spacings\n",
                stats.regionPoints, patch.points.rows(), cloud.removed.rows(), checks.coverage, mean, worst);
    // Measured: mean 0.48, max 3.3 spacings. Without any one of the three measures for thin
    // parts (per-rim-point facing test, one sheet per quadric, no flat zero set) the mean is
    // 1.2-4.1 and the max 5.3-20 spacings: a phantom sheet or a cap through the middle.
    // Coverage is 0.44: the cap closes short of the true tip (issue #5, left open).
    EXPECT_LT(mean, 1.0);
    EXPECT_LT(worst, 4.0);
    EXPECT_GE(checks.minInputDistance, 0.6);
}

TEST(SmoothCompletion, HoleAcrossACreaseRoundsItWithoutStraySheets) {
    // A convex right-angled edge (the bunny's flat base meeting its body): the floor z = 0
    // (x < 0, facing down) and the wall x = 0 (z > 0, facing +x), with a hole 9 spacings in
    // radius cut across the crease. The patch rounds the corner (a smooth surface cannot
    // hold it): measured 3.3 spacings at most off the L, with or without the hover test,
    // which this clean scene does not need (the bunny's base does: test_completion_quality).
    RowMatrixX3f floor = testing::jitteredPlane(60, 1.0f, 0.25f, 3), wall = testing::jitteredPlane(60, 1.0f, 0.25f, 5);
    std::vector<Eigen::RowVector3f> points, normals;
    for (Eigen::Index i = 0; i < floor.rows(); ++i) {
        const float u = floor(i, 0) - 60.0f, v = floor(i, 1) - 30.0f;  // u in [-60, 0)
        if (u < -0.5f) points.emplace_back(u, v, 0.0f), normals.emplace_back(0.0f, 0.0f, -1.0f);
    }
    for (Eigen::Index i = 0; i < wall.rows(); ++i) {
        const float w = wall(i, 0), v = wall(i, 1) - 30.0f;  // w in [0, 60)
        if (w > 0.5f) points.emplace_back(0.0f, v, w), normals.emplace_back(1.0f, 0.0f, 0.0f);
    }
    RowMatrixX3f all(static_cast<Eigen::Index>(points.size()), 3), allNormals(all.rows(), 3);
    for (std::size_t i = 0; i < points.size(); ++i) all.row(Eigen::Index(i)) = points[i], allNormals.row(Eigen::Index(i)) = normals[i];
    const HoledCloud cloud = cut(all, allNormals, [](const Eigen::Vector3d& p) { return 9.0 - p.norm(); },
                                 Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, -1).normalized());
    auto offSurface = [](const Eigen::Vector3d& p) {
        // Distance to the L: the floor for x < 0, the wall for z > 0, the edge line otherwise.
        if (p.x() <= 0 && p.z() <= 0) return -p.z();
        if (p.x() <= 0) return std::min(p.z(), -p.x());
        if (p.z() >= 0) return p.x();
        return std::hypot(p.x(), p.z());
    };
    double worst = 0;
    const ResampledPatch patch = fill(cloud);
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i)
        worst = std::max(worst, offSurface(patch.points.row(i).cast<double>().transpose()));
    std::printf("crease: added %td, farthest %.2f spacings off, coverage %.3f\n", patch.points.rows(), worst / cloud.spacing,
                check(cloud, patch).coverage);
    // A patch that rounds the crease stays within a few spacings of the corner; the flat
    // parts of the hole are covered (the rounded corner's 2-spacing band is not: 0.79).
    EXPECT_LT(worst, 4.0 * cloud.spacing);
    EXPECT_GE(check(cloud, patch).coverage, 0.7);
}

TEST(MultiLevelRbf, InterpolatesItsCentresAndHasTheNormalsSign) {
    const RowMatrixX3f points = testing::fibonacciSphere(3000, 1.0f);
    const RowMatrixX3f normals = points.rowwise().normalized();
    const KdTree tree(points);
    const double spacing = meanSpacing(tree);
    const MultiLevelRbf rbf = MultiLevelRbf::fit(points, normals, spacing);
    ASSERT_GE(rbf.levels(), 2);
    std::vector<float> values;
    RowMatrixX3f gradients;
    rbf.evaluate(points, values, &gradients);
    double worst = 0;
    for (Eigen::Index i = 0; i < points.rows(); ++i)
        worst = std::max(worst, std::abs(double(values[i])) / gradients.row(i).norm());
    std::printf("rbf: %d levels, finest support %.2f spacings, max |f|/|grad f| at centres %.2e spacings\n", rbf.levels(),
                rbf.support(rbf.levels() - 1) / spacing, worst / spacing);
    EXPECT_LT(worst, 1e-3 * spacing);
    // Outside positive, inside negative, gradient along the normal.
    EXPECT_GT(rbf.value(Eigen::Vector3f(0, 0, 1.05f)), 0);
    EXPECT_LT(rbf.value(Eigen::Vector3f(0, 0, 0.95f)), 0);
    for (Eigen::Index i = 0; i < points.rows(); i += 97)
        EXPECT_GT(gradients.row(i).normalized().dot(normals.row(i)), 0.99f);
    // Levels: s_1 = 0.75 L_B, halving; the finest in (s0/2, s0].
    EXPECT_NEAR(rbf.support(0), 0.75 * 2 * std::sqrt(3.0), 0.01);
    for (int level = 1; level < rbf.levels(); ++level) EXPECT_NEAR(rbf.support(level), rbf.support(level - 1) / 2, 1e-9);
    const double s0 = RbfOptions{}.finestSupport * spacing;
    EXPECT_LE(rbf.support(rbf.levels() - 1), s0 + 1e-9);
    EXPECT_GT(rbf.support(rbf.levels() - 1), s0 / 2);
}

TEST(SmoothCompletion, OverlappingPatchesOfTwoLoopsAreNotStacked) {
    // The same rim given twice (as two loops whose patches cover the same surface): the
    // union is about one patch's worth of points, and no point of the second lies within the
    // Poisson-disk radius of a point of the first (without the check: twice the points).
    const HoledCloud cloud = sphereWithCap(0.4);
    const KdTree tree(cloud.points);
    const std::vector<HoleToFill> once = {{0, cloud.loop, 0.0}};
    const std::vector<HoleToFill> twice = {{0, cloud.loop, 0.0}, {1, cloud.loop, 0.0}};
    const SmoothCompletion single = completeHoles(tree, cloud.normals, once);
    const SmoothCompletion doubled = completeHoles(tree, cloud.normals, twice);
    ASSERT_GT(single.points.rows(), 100);
    EXPECT_EQ(doubled.holes[0].added, single.holes[0].added);
    // The second patch may only fill the first's dart-throw gaps (measured: 21 of 748 points).
    EXPECT_LT(double(doubled.holes[1].added), 0.05 * double(single.holes[0].added));
    const Eigen::Index first = static_cast<Eigen::Index>(doubled.holes[0].added);
    const RowMatrixX3f firstPoints = doubled.points.topRows(first);
    const KdTree firstTree(firstPoints);
    const RowMatrixX3f secondPoints = doubled.points.bottomRows(doubled.points.rows() - first);
    const Neighborhoods nearest = firstTree.knn(secondPoints, 1);
    for (float d2 : nearest.distances2) EXPECT_GT(std::sqrt(d2), 0.5 * cloud.spacing);
}

TEST(SmoothCompletion, SeveralHolesInParallelMatchSerial) {
    RowMatrixX3f points, normals;
    heightField([](double x, double y) { return 0.01 * (x * x + y * y); }, points, normals);
    auto depth = [](const Eigen::Vector3d& p) {
        return std::max(6.0 - (p.head<2>() - Eigen::Vector2d(-20, 0)).norm(), 8.0 - (p.head<2>() - Eigen::Vector2d(20, 5)).norm());
    };
    // Two holes: trace each rim separately.
    const HoledCloud left = cut(points, normals, depth, Eigen::Vector3d(-20, 0, 0), Eigen::Vector3d::UnitZ());
    std::vector<HoleToFill> holes(2);
    for (int32_t index : left.loop) {
        const bool isLeft = left.points(index, 0) < 0;
        holes[isLeft ? 0 : 1].loop.push_back(index);
    }
    holes[0].id = 3, holes[1].id = 5;
    for (HoleToFill& hole : holes) {
        // Re-sort by angle around its own centre.
        const Eigen::Vector2d centre = hole.id == 3 ? Eigen::Vector2d(-20, 0) : Eigen::Vector2d(20, 5);
        std::sort(hole.loop.begin(), hole.loop.end(), [&](int32_t a, int32_t b) {
            return std::atan2(left.points(a, 1) - centre.y(), left.points(a, 0) - centre.x()) <
                   std::atan2(left.points(b, 1) - centre.y(), left.points(b, 0) - centre.x());
        });
    }
    const KdTree tree(left.points);
    const SmoothCompletion parallel = completeHoles(tree, left.normals, holes);
    SmoothCompletion serial;
    {
        const tbb::global_control oneThread(tbb::global_control::max_allowed_parallelism, 1);
        serial = completeHoles(tree, left.normals, holes);
    }
    ASSERT_EQ(parallel.points.rows(), serial.points.rows());
    EXPECT_TRUE(parallel.points == serial.points);
    EXPECT_EQ(parallel.holeIds, serial.holeIds);
    ASSERT_EQ(parallel.holes.size(), 2u);
    EXPECT_GT(parallel.holes[0].added, 50u);
    EXPECT_GT(parallel.holes[1].added, 100u);
    EXPECT_EQ(parallel.holeIds.front(), 3);
    EXPECT_EQ(parallel.holeIds.back(), 5);
}

TEST(SmoothCompletion, TimeFollowsTheRegionNotTheCloud) {
    // A ~1,500-point hole in a ~134k-point sphere.
    const int n = 134000;
    const double angle = 2.0 * std::asin(std::sqrt(1500.0 / n));  // cap area fraction (1 - cos)/2 = 1500/n
    const HoledCloud cloud = sphereWithCap(angle, n);
    const KdTree tree(cloud.points);
    const std::clock_t cpuStart = std::clock();
    const auto wallStart = std::chrono::steady_clock::now();
    HolePatchStats stats;
    const ResampledPatch patch = completeHole(tree, cloud.normals, {0, cloud.loop, 0.0}, {}, &stats).patch;
    const double cpu = double(std::clock() - cpuStart) / CLOCKS_PER_SEC;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
    const PatchChecks checks = check(cloud, patch);
    std::printf("134k sphere: removed %ld, added %ld, region %zu, voxels %zu, region %.3fs rbf %.3fs resample %.3fs, "
                "wall %.3fs, process cpu %.3fs, coverage %.4f density %.3f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), stats.regionPoints, stats.voxels, stats.regionSeconds,
                stats.rbfSeconds, stats.resampleSeconds, wall, cpu, checks.coverage, checks.densityRatio);
    EXPECT_GE(checks.coverage, 0.98);
    // The 1 s target is measured by bench/run.py (fill 134,000); timed asserts flake under load.
}

TEST(Pipeline, KeepsInputRowsAndLabelsNewPoints) {
    HoledCloud holed = fieldWithHole([](double, double) { return 0.0; }, 10, 10);
    PointCloud input;
    input.positions = holed.points;
    input.normals = holed.normals;
    input.addAttribute("intensity", ScalarType::Float32, 1);
    input.addAttribute("label", ScalarType::UInt8, 1);
    // References only after both are added (adding moves the attribute vector).
    Attribute& intensity = *input.find("intensity");
    Attribute& label = *input.find("label");
    for (std::size_t i = 0; i < input.size(); ++i) intensity.set(i, 0, input.positions(Eigen::Index(i), 0));
    for (std::size_t i = 0; i < input.size(); ++i) label.set(i, 0, 7);

    const FillResult result = fillHoles(input);
    ASSERT_GE(result.holes.size(), 1u);
    const PointCloud& out = result.cloud;
    const Eigen::Index n = input.positions.rows();
    ASSERT_GT(out.positions.rows(), n);
    EXPECT_TRUE(out.positions.topRows(n) == input.positions);
    EXPECT_TRUE(out.normals.topRows(n) == input.normals);
    const Attribute* filled = out.find("filled");
    const Attribute* holeId = out.find("hole_id");
    const Attribute* outIntensity = out.find("intensity");
    const Attribute* outLabel = out.find("label");
    ASSERT_TRUE(filled && holeId && outIntensity && outLabel);
    EXPECT_EQ(0, std::memcmp(outIntensity->bytes.data(), intensity.bytes.data(), intensity.bytes.size()));
    int added = 0;
    const KdTree inputTree(input.positions);
    for (std::size_t i = 0; i < out.size(); ++i) {
        const bool isNew = i >= std::size_t(n);
        EXPECT_EQ(filled->get(i), isNew ? 1.0 : 0.0);
        if (!isNew) continue;
        ++added;
        EXPECT_EQ(holeId->get(i), result.holes[0].loop.id);
        EXPECT_EQ(outLabel->get(i), 7.0);
        // A float attribute is the mean over the 4 nearest input points.
        const Neighborhoods nearest = inputTree.knn(out.positions.row(Eigen::Index(i)), 4);
        double mean = 0;
        for (int32_t j : nearest.indices) mean += intensity.get(std::size_t(j)) / 4.0;
        EXPECT_NEAR(outIntensity->get(i), mean, 1e-4);
        EXPECT_LT(std::hypot(out.positions(Eigen::Index(i), 0), out.positions(Eigen::Index(i), 1)), 10.5);
    }
    std::printf("pipeline: %zu loops, added %d for %ld removed\n", result.loops.size(), added, long(holed.removed.rows()));
    EXPECT_GT(added, 0.8 * holed.removed.rows());
    for (const StageTiming& timing : result.timings) std::printf("  %-36s %.3fs\n", timing.name.c_str(), timing.seconds);

    const Attribute* detail = out.find("detail");
    ASSERT_TRUE(detail && detail->type == ScalarType::Float32);
    ASSERT_EQ(result.holes[0].detail.ran, true) << result.holes[0].detail.error;
    FillOptions badId;
    badId.select.ids = {99};
    EXPECT_THROW(fillHoles(input, badId), InputError);
}

TEST(Pipeline, DetailOnEveryPointOnlyFillsTheAttribute) {
    // The scan's detail texture on every input point (for viewing): the geometry is the
    // default's bit for bit, the holes' regions keep the values their synthesis used, and the
    // rest of the scan, 0 by default, gets the operator's value (non-zero on a rippled field).
    const HoledCloud holed = fieldWithHole([](double x, double y) { return 0.3 * std::sin(0.9 * x) * std::sin(0.9 * y); }, 8, 8);
    PointCloud input;
    input.positions = holed.points;
    input.normals = holed.normals;
    FillOptions regionOnly;
    regionOnly.detailStage.maxSourceGrids = 1500;  // a region well short of the whole cloud
    FillOptions everywhere = regionOnly;
    everywhere.detailOnEveryPoint = true;
    const FillResult base = fillHoles(input, regionOnly), full = fillHoles(input, everywhere);
    ASSERT_EQ(base.cloud.positions.rows(), full.cloud.positions.rows());
    EXPECT_TRUE(base.cloud.positions == full.cloud.positions);
    EXPECT_TRUE(base.cloud.normals == full.cloud.normals);
    const Attribute* a = base.cloud.find("detail");
    const Attribute* b = full.cloud.find("detail");
    ASSERT_TRUE(a && b);
    const std::size_t n = input.size();
    std::size_t zeroByDefault = 0, nonZero = 0;
    for (std::size_t i = 0; i < full.cloud.size(); ++i) {
        if (a->get(i) != 0.0) EXPECT_EQ(a->get(i), b->get(i)) << "row " << i;  // around the holes, new points
        if (i >= n) continue;
        zeroByDefault += a->get(i) == 0.0;
        nonZero += b->get(i) != 0.0;
    }
    std::printf("detail everywhere: %zu of %zu input points 0 by default, %zu non-zero with the option\n", zeroByDefault, n, nonZero);
    EXPECT_GT(zeroByDefault, n / 2);
    EXPECT_GT(nonZero, 0.99 * double(n));
    const bool stage = std::any_of(full.timings.begin(), full.timings.end(),
                                   [](const StageTiming& t) { return t.name == "detail texture (every point)"; });
    EXPECT_TRUE(stage);

    // Smooth fills too: the scan's texture without synthesis.
    FillOptions smoothEverywhere = everywhere;
    smoothEverywhere.detail = false;
    const FillResult smooth = fillHoles(input, smoothEverywhere);
    const Attribute* c = smooth.cloud.find("detail");
    ASSERT_TRUE(c);
    std::size_t smoothNonZero = 0;
    for (std::size_t i = 0; i < n; ++i) smoothNonZero += c->get(i) != 0.0;
    EXPECT_GT(smoothNonZero, 0.99 * double(n));
}

}  // namespace
}  // namespace mend
