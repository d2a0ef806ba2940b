// The influence region of a hole: its offset, and the sheet it stays on.
#include "mend/smooth/influence_region.h"

#include "smooth_scenes.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace mend {
namespace {

using namespace testing;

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
        return cut(
            points, normals,
            [](const Eigen::Vector3d& p) {
                return 12.0 + 3.0 * std::sin(10 * std::atan2(p.y(), p.x())) - p.head<2>().norm();
            },
            Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    }();
    const KdTree starTree(starCloud.points);
    const InfluenceRegion star = computeInfluenceRegion(starTree, starCloud.normals, starCloud.outline, 0.0);
    std::printf("R (spacings): flat round %.2f (k' %.3f), z-jittered rim %.2f (E' %.3f), star rim %.2f (k' %.3f)\n",
                flatR, flat.curvature * flat.spacing, rough.offset / rough.spacing,
                std::sqrt(rough.variance) / rough.spacing, star.offset / star.spacing, star.curvature * star.spacing);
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

}  // namespace
}  // namespace mend
