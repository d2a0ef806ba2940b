// Issue #23: the pipeline computes in a scale-free frame, and a hole that cannot be filled is
// reported in its FilledHole, never as a silent fill.
#include "mend/pipeline.h"

#include "smooth_scenes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mend {
namespace {

using namespace testing;

TEST(ComputingFrame, PowerOfTwoNearTheSpacingAndCentredOnlyFarFromTheOrigin) {
    HoledCloud holed = fieldWithHole([](double, double) { return 0.0; }, 10, 10);
    const RowMatrixX3f& points = holed.points;
    const ComputingFrame near = computingFrame(points);
    EXPECT_TRUE(near.centre.isZero());  // the field surrounds the origin
    const double exponent = std::log2(near.scale);
    EXPECT_EQ(exponent, std::round(exponent));
    const double spacing = meanSpacing(KdTree(points));
    EXPECT_LT(std::abs(std::log2(spacing / near.scale)), 0.5 + 1e-9);

    RowMatrixX3f moved = points;
    moved.col(0).array() += 1e6f;
    moved.col(2).array() -= 3e5f;
    const ComputingFrame far = computingFrame(moved);
    EXPECT_NEAR(far.centre.x(), 1e6, 20.0);
    EXPECT_NEAR(far.centre.z(), -3e5, 20.0);
    const RowMatrixX3f framed = far.toFrame(moved);
    for (int axis = 0; axis < 3; ++axis)  // centred
        EXPECT_LE(std::abs(framed.col(axis).mean()), 0.1f * framed.col(axis).cwiseAbs().maxCoeff() + 1e-3f);
    EXPECT_TRUE(far.toScene(framed).isApprox(moved, 1e-6f));
}

TEST(ComputingFrame, ExtremeCoordinatesGetAFiniteFrame) {
    HoledCloud holed = fieldWithHole([](double, double) { return 0.0; }, 10, 10);
    for (float factor : {1e-30f, 1e30f}) {
        const RowMatrixX3f scaled = holed.points * factor;
        const ComputingFrame frame = computingFrame(scaled);
        EXPECT_TRUE(std::isfinite(frame.scale) && frame.scale > 0) << factor;
        const double spacing = meanSpacing(KdTree(frame.toFrame(scaled)));
        EXPECT_GT(spacing, 0.7);
        EXPECT_LT(spacing, 1.42);
    }
}

TEST(ComputingFrame, AHoleThatCannotBeFilledIsReportedAndTheOthersAreFilled) {
    HoledCloud holed = fieldWithHole([](double, double) { return 0.0; }, 10, 10);
    PointCloud input;
    input.positions = holed.points;
    input.normals = holed.normals;
    DetectionResult detection = detectHoles(input);
    ASSERT_GE(detection.loops.size(), 1u);
    // A second "loop" of two points: no influence region can be built around it.
    HoleLoop broken = detection.loops.front();
    broken.id = static_cast<int32_t>(detection.loops.size());
    broken.points.resize(2);
    broken.isBorder = false;
    detection.loops.push_back(broken);
    FillOptions options;
    options.detail = false;
    options.select.ids = {detection.loops.front().id, broken.id};
    const FillResult result = fillDetectedHoles(input, detection, options);
    ASSERT_EQ(result.holes.size(), 2u);
    EXPECT_TRUE(result.holes[0].patch.error.empty());
    EXPECT_GT(result.holes[0].patch.added, 0u);
    EXPECT_FALSE(result.holes[1].patch.error.empty());
    EXPECT_EQ(result.holes[1].patch.added, 0u);
}

}  // namespace
}  // namespace mend
