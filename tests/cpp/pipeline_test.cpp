// The whole fill: input rows kept bit for bit, new points labelled, the detail attribute.
#include "mend/pipeline.h"

#include "smooth_scenes.h"

#include <gtest/gtest.h>

#include <cstring>

namespace mend {
namespace {

using namespace testing;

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
    std::printf("pipeline: %zu loops, added %d for %ld removed\n", result.loops.size(), added,
                long(holed.removed.rows()));
    EXPECT_GT(added, 0.8 * holed.removed.rows());
    for (const StageTiming& timing : result.timings)
        std::printf("  %-36s %.3fs\n", timing.name.c_str(), timing.seconds);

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
    const HoledCloud holed =
        fieldWithHole([](double x, double y) { return 0.3 * std::sin(0.9 * x) * std::sin(0.9 * y); }, 8, 8);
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
    std::printf("detail everywhere: %zu of %zu input points 0 by default, %zu non-zero with the option\n",
                zeroByDefault, n, nonZero);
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

TEST(Pipeline, AFillOfAGivenDetectionIsTheOneFillHolesMakes) {
    // fillHoles runs detection on the kd-tree of its computing frame; fillDetectedHoles builds
    // that tree again from the positions: the same fill, bit for bit.
    HoledCloud holed =
        fieldWithHole([](double x, double y) { return 0.2 * std::sin(0.7 * x) * std::cos(0.5 * y); }, 9, 9);
    PointCloud input;
    input.positions = holed.points;
    input.normals = holed.normals;
    FillOptions options;
    options.detail = false;
    const FillResult given = fillDetectedHoles(input, detectHolesScaleFree(input), options);
    const FillResult whole = fillHoles(input, options);
    ASSERT_GT(whole.cloud.size(), input.size());
    EXPECT_TRUE(given.cloud.positions == whole.cloud.positions);
    EXPECT_TRUE(given.cloud.normals == whole.cloud.normals);
}

}  // namespace
}  // namespace mend
