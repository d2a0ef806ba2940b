// Issue #23: the pipeline computes in a scale-free frame, and a hole that cannot be filled is
// reported in its FilledHole, never as a silent fill.
#include "mend/pipeline.h"

#include "smooth_scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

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

// Above 65,536 points the frame reads the spacing from a sample of rows: it must give the
// power of two the mean over every row gives, on regular, irregular and clustered samplings.
TEST(ComputingFrame, SampledSpacingGivesThePowerOfTwoOfEveryRowsMean) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    const auto expectedScale = [](const RowMatrixX3f& points) {
        const Eigen::RowVector3d low = points.colwise().minCoeff().cast<double>(),
                                 high = points.colwise().maxCoeff().cast<double>();
        const double extent = (high - low).maxCoeff();
        ComputingFrame unitBox;
        const Eigen::Vector3d middle = (0.5 * (low + high)).transpose();
        if (middle.norm() > extent) unitBox.centre = middle;
        unitBox.scale = std::ldexp(1.0, std::ilogb(extent) + 1);
        const double spacing = meanSpacing(KdTree(unitBox.toFrame(points))) * unitBox.scale;
        return std::ldexp(1.0, static_cast<int>(std::lround(std::log2(spacing))));
    };
    const int n = 90'000;
    for (int variant = 0; variant < 4; ++variant) {
        RowMatrixX3f points(n, 3);
        for (int i = 0; i < n; ++i) {
            float x = unit(rng), y = unit(rng);
            if (variant == 1) x = x * x * x;                               // density rising 100-fold towards x = 0
            if (variant == 2 && i % 3 == 0) x = 0.01f * x, y = 0.01f * y;  // a third in a tiny corner
            points.row(i) << x, y, 0.05f * std::sin(7.0f * x);
        }
        points *= 1.0f + 0.3f * float(variant);  // mean spacings anywhere between two powers of two
        const ComputingFrame frame = computingFrame(points);
        EXPECT_EQ(frame.scale, expectedScale(points)) << "variant " << variant;
    }
    // Mean spacings just either side of a rounding boundary (2^-5.5, between 2^-6 and 2^-5),
    // closer to it than the sample's own error (about 1e-3 here): every row's mean decides.
    RowMatrixX3f grid(300 * 300, 3);
    std::uniform_real_distribution<float> jitter(-0.45f, 0.45f);
    for (int i = 0; i < 300; ++i)
        for (int j = 0; j < 300; ++j) grid.row(i * 300 + j) << float(i) + jitter(rng), float(j) + jitter(rng), 0.0f;
    const double boundary = std::ldexp(1.0, -5) / std::sqrt(2.0), spacing = meanSpacing(KdTree(grid));
    for (const double offset : {-1e-3, -3e-4, -1e-4, -3e-5, 3e-5, 1e-4, 3e-4, 1e-3}) {
        const RowMatrixX3f near = grid * static_cast<float>(boundary * (1.0 + offset) / spacing);
        EXPECT_EQ(expectedScale(near), std::ldexp(1.0, offset > 0 ? -5 : -6)) << offset;
        EXPECT_EQ(computingFrame(near).scale, expectedScale(near)) << offset;
    }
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
