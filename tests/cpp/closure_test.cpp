// The surface's closure (winding number either side of the surface), loop fullness, and the
// hole-or-border classification they give.
#include "hole_scenes.h"

#include "mend/holes/closure.h"

#include <gtest/gtest.h>

namespace mend {
namespace {

using namespace testing;

struct Measured {
    double closure;
    DetectionResult detection;
};

Measured measure(const PointCloud& cloud) {
    const KdTree tree(cloud.positions);
    const BoundaryField field = computeBoundaryField(tree, cloud.normals);
    return {surfaceClosure(tree, cloud.normals, field.densitySpacing), detectHoles(cloud)};
}

TEST(SurfaceClosure, ClosedSurfacesNearOneSheetsNearZero) {
    const std::vector<HoleCut> none;
    const PointCloud sphere = cutCloud(testing::sphere(6000, 1.0, 3), none, 0.0, 4);
    const PointCloud holed =
        cutCloud(testing::sphere(6000, 1.0, 3), {makeCut({0, 0, 1}, {0, 0, 1}, round(0.4), 0.4)}, 0.0, 4);
    const PointCloud sheet = cutCloud(plane(60, 60, 1.0, 1.0, 5), none, 0.0, 6);
    const Measured closed = measure(sphere), withHole = measure(holed), flat = measure(sheet);
    std::printf("closure: sphere %.3f, sphere with a hole %.3f, plane %.3f\n", closed.closure, withHole.closure,
                flat.closure);
    // Exactly 1 and 0 for a continuous surface; the sampled sums are within a few hundredths.
    EXPECT_NEAR(closed.closure, 1.0, 0.05);
    EXPECT_NEAR(withHole.closure, 1.0, 0.1) << "a hole of radius 0.4 leaves the sphere closed around it";
    EXPECT_NEAR(flat.closure, 0.0, 0.05);
    EXPECT_NEAR(withHole.detection.closure, withHole.closure, 1e-6) << "detection reports the same value";

    // Flipped normals flip the sign; the classification reads the magnitude.
    PointCloud inward = holed;
    inward.normals = -inward.normals;
    const Measured flipped = measure(inward);
    EXPECT_NEAR(flipped.closure, -withHole.closure, 0.02);
    ASSERT_FALSE(flipped.detection.loops.empty());
    for (const HoleLoop& loop : flipped.detection.loops) EXPECT_FALSE(loop.isBorder) << loop.reason;
}

TEST(SurfaceClosure, ClosedSurfaceHasOnlyHolesOpenSheetOneBorder) {
    const PointCloud holed = cutCloud(
        testing::sphere(8000, 1.0, 7),
        {makeCut({0, 0, 1}, {0, 0, 1}, round(0.35), 0.35), makeCut({1, 0, 0}, {1, 0, 0}, round(0.3), 0.3)}, 0.0, 8);
    const DetectionResult closed = detectHoles(holed);
    printLoops("sphere, 2 holes", closed);
    ASSERT_EQ(closed.loops.size(), 2u);
    for (const HoleLoop& loop : closed.loops) {
        EXPECT_FALSE(loop.isBorder);
        EXPECT_NE(loop.reason.find("closes around it"), std::string::npos) << loop.reason;
    }

    const PointCloud sheet = cutCloud(
        plane(60, 60, 1.0, 1.0, 9),
        {makeCut({20, 30, 0}, {0, 0, 1}, round(6.0), 6.0), makeCut({42, 30, 0}, {0, 0, 1}, round(5.0), 5.0)}, 0.0, 10);
    const DetectionResult open = detectHoles(sheet);
    printLoops("sheet, 2 holes", open);
    ASSERT_EQ(open.loops.size(), 3u);
    EXPECT_TRUE(open.loops[0].isBorder) << "the longest loop of an open surface is its border";
    EXPECT_NE(open.loops[0].reason.find("longest loop"), std::string::npos) << open.loops[0].reason;
    EXPECT_FALSE(open.loops[1].isBorder);
    EXPECT_FALSE(open.loops[2].isBorder);
}

TEST(LoopFullness, EmptyInsideIsZeroCoveredInsideIsOne) {
    // A plane with a round hole: the hole's loop is empty inside. The same loop laid over the
    // complete plane (as a loop traced around relief would be) is covered.
    const Surface surface = plane(40, 40, 1.0, 1.0, 11);
    const PointCloud holed = cutCloud(surface, {makeCut({20, 20, 0}, {0, 0, 1}, round(7.0), 7.0)}, 0.0, 12);
    const DetectionResult found = detectHoles(holed);
    const auto hole =
        std::find_if(found.loops.begin(), found.loops.end(), [](const HoleLoop& l) { return !l.isBorder; });
    ASSERT_NE(hole, found.loops.end());
    const KdTree holedTree(holed.positions);
    const BoundaryField holedField = computeBoundaryField(holedTree, holed.normals);
    EXPECT_LT(loopFullness(*hole, holedTree, holed.normals, holedField.densitySpacing), 0.05);
    EXPECT_LT(hole->fullness, 0.05) << "detection sets the loop's fullness";

    const PointCloud complete = cutCloud(surface, {}, 0.0, 12);
    const KdTree tree(complete.positions);
    const BoundaryField field = computeBoundaryField(tree, complete.normals);
    HoleLoop over = *hole;  // its positions, indices into the complete cloud's nearest points
    for (PointIndex& p : over.points) p = tree.nearest(holed.positions.row(p).transpose()).first;
    EXPECT_GT(loopFullness(over, tree, complete.normals, field.densitySpacing), 0.9);

    // Points facing away from the rim (the far side of a thin part) do not cover the inside: with
    // the normals flipped inside the cut's radius only the ring between it and the loop (half a
    // spacing wide) covers anything.
    RowMatrixX3f away = complete.normals;
    for (Eigen::Index i = 0; i < away.rows(); ++i)
        if ((complete.positions.row(i) - Eigen::RowVector3f(20, 20, 0)).norm() < 7.0f) away(i, 2) = -1.0f;
    EXPECT_LT(loopFullness(over, tree, away, field.densitySpacing), 0.15);
}

}  // namespace
}  // namespace mend
