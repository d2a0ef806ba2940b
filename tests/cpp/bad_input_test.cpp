// Bad input through the library (and build/bin/mend where it exists): the corpus of
// docs/robustness.md in C++, so that it also runs under ASan/UBSan (MEND_SANITIZE) and catches
// memory errors the Python and Blender runs cannot see. Every case either throws InputError with
// its documented message or succeeds with the input rows first, in order, bit for bit.
#include "procedural.h"

#include "mend/holes/detect.h"
#include "mend/io/ply.h"
#include "mend/pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace mend {
namespace {

using ply::PlyData;
using testing::fibonacciSphere;

PointCloud cloudOf(const RowMatrixX3f& positions, bool radialNormals) {
    PointCloud cloud;
    cloud.positions = positions;
    if (radialNormals) cloud.normals = positions.rowwise().normalized();
    Attribute& intensity = cloud.addAttribute("intensity", ScalarType::UInt8);
    for (std::size_t i = 0; i < cloud.size(); ++i) intensity.data<uint8_t>()[i] = static_cast<uint8_t>(i % 251);
    return cloud;
}

RowMatrixX3f keepRows(const RowMatrixX3f& points, bool (*keep)(const Eigen::RowVector3f&)) {
    RowMatrixX3f kept(points.rows(), 3);
    Eigen::Index n = 0;
    for (Eigen::Index i = 0; i < points.rows(); ++i)
        if (keep(points.row(i))) kept.row(n++) = points.row(i);
    kept.conservativeResize(n, 3);
    return kept;
}

PointCloud sphereWithHole(bool normals = true) {
    return cloudOf(keepRows(fibonacciSphere(2000, 1.0f), [](const Eigen::RowVector3f& p) { return p.z() < 0.8f; }),
                   normals);
}

std::string inputErrorOf(const std::function<void()>& call) {
    try {
        call();
    } catch (const InputError& error) {
        return error.what();
    }
    return "<no InputError>";
}

/// The first input.size() rows of `out` are the input's, bit for bit, attributes included.
void expectInputRowsKept(const PointCloud& input, const PointCloud& out) {
    const std::size_t n = input.size();
    ASSERT_GE(out.size(), n);
    EXPECT_EQ(0, std::memcmp(out.positions.data(), input.positions.data(), n * 3 * sizeof(float)));
    if (input.hasNormals()) EXPECT_EQ(0, std::memcmp(out.normals.data(), input.normals.data(), n * 3 * sizeof(float)));
    const Attribute* intensity = out.find("intensity");
    ASSERT_NE(intensity, nullptr);
    EXPECT_EQ(0, std::memcmp(intensity->bytes.data(), input.find("intensity")->bytes.data(), n));
    const Attribute* filled = out.find("filled");
    ASSERT_NE(filled, nullptr);
    for (std::size_t i = 0; i < out.size(); ++i) ASSERT_EQ(filled->data<uint8_t>()[i], i < n ? 0 : 1) << i;
    EXPECT_TRUE(out.positions.allFinite());
}

// ------------------------------------------------------------------------------------ refusals

TEST(BadInput, EmptyCloudIsAnInputError) {
    PointCloud empty;
    EXPECT_NE(inputErrorOf([&] { detectHoles(empty); }).find("got 0"), std::string::npos);
    EXPECT_NE(inputErrorOf([&] { fillHoles(empty, FillOptions{}); }).find("got 0"), std::string::npos);
}

TEST(BadInput, OneToTenPointsAreAnInputError) {
    for (int n = 1; n <= 10; ++n) {
        PointCloud cloud = cloudOf(fibonacciSphere(n, 1.0f), n % 2 == 0);
        EXPECT_NE(inputErrorOf([&] { detectHoles(cloud); }).find("at least 17 points"), std::string::npos) << n;
        EXPECT_NE(inputErrorOf([&] { fillHoles(cloud, FillOptions{}); }).find("at least 17 points"), std::string::npos)
            << n;
    }
}

TEST(BadInput, NonFiniteCoordinateNamesTheRow) {
    for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                      -std::numeric_limits<float>::infinity()}) {
        PointCloud cloud = sphereWithHole();
        cloud.positions(17, 1) = bad;
        EXPECT_EQ(inputErrorOf([&] { detectHoles(cloud); }), "point 17 has a non-finite coordinate");
        EXPECT_EQ(inputErrorOf([&] { fillHoles(cloud, FillOptions{}); }), "point 17 has a non-finite coordinate");
    }
}

TEST(BadInput, MismatchedNormalsAreAnInputError) {
    PointCloud cloud = sphereWithHole();
    cloud.normals.conservativeResize(cloud.normals.rows() - 1, 3);
    EXPECT_NE(inputErrorOf([&] { detectHoles(cloud); }).find("normals"), std::string::npos);
    EXPECT_NE(inputErrorOf([&] { fillHoles(cloud, FillOptions{}); }).find("normals"), std::string::npos);
}

// ------------------------------------------------------------------------------------ degenerate but valid

TEST(BadInput, CollinearPointsGiveNoLoopsAndKeepEveryRow) {
    RowMatrixX3f line(200, 3);
    for (int i = 0; i < 200; ++i) line.row(i) << 0.01f * i, 0.005f * i, -0.01f * i;
    const PointCloud cloud = cloudOf(line, false);
    const DetectionResult detection = detectHoles(cloud);
    EXPECT_TRUE(detection.loops.empty());
    for (float p : detection.probability) EXPECT_TRUE(p >= 0.0f && p <= 1.0f);
    const FillResult result = fillHoles(cloud, FillOptions{});
    expectInputRowsKept(cloud, result.cloud);
    EXPECT_EQ(result.cloud.size(), cloud.size());
}

TEST(BadInput, AllPointsCoincidentKeepEveryRow) {
    RowMatrixX3f same(50, 3);
    same.rowwise() = Eigen::RowVector3f(1.0f, 2.0f, 3.0f);
    const PointCloud cloud = cloudOf(same, false);
    const DetectionResult detection = detectHoles(cloud);
    EXPECT_TRUE(detection.loops.empty());
    for (float p : detection.probability) EXPECT_TRUE(std::isfinite(p));
    const FillResult result = fillHoles(cloud, FillOptions{});
    expectInputRowsKept(cloud, result.cloud);
}

TEST(BadInput, FlatSheetHasOneBorderAndNothingIsFilled) {
    RowMatrixX3f grid(40 * 40, 3);
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) grid.row(i * 40 + j) << 0.05f * i, 0.05f * j, 0.0f;
    const PointCloud cloud = cloudOf(grid, false);
    const FillResult result = fillHoles(cloud, FillOptions{});
    expectInputRowsKept(cloud, result.cloud);
    EXPECT_EQ(result.cloud.size(), cloud.size());
    ASSERT_EQ(result.loops.size(), 1u);
    EXPECT_TRUE(result.loops[0].isBorder);
}

TEST(BadInput, ClosedSphereHasNoHoleAndNothingIsAdded) {
    const PointCloud cloud = cloudOf(fibonacciSphere(2000, 1.0f), true);
    const FillResult result = fillHoles(cloud, FillOptions{});
    EXPECT_TRUE(result.loops.empty());
    expectInputRowsKept(cloud, result.cloud);
    EXPECT_EQ(result.cloud.size(), cloud.size());
}

TEST(BadInput, ZeroNormalsKeepEveryRowAndGiveFinitePoints) {
    PointCloud cloud = sphereWithHole();
    cloud.normals.setZero();
    const FillResult result = fillHoles(cloud, FillOptions{});
    expectInputRowsKept(cloud, result.cloud);
}

TEST(BadInput, DuplicatePointsAreKept) {
    const PointCloud base = sphereWithHole();
    RowMatrixX3f doubled(base.positions.rows() * 2, 3);
    for (Eigen::Index i = 0; i < base.positions.rows(); ++i)
        doubled.row(2 * i) = doubled.row(2 * i + 1) = base.positions.row(i);
    const PointCloud cloud = cloudOf(doubled, true);
    const FillResult result = fillHoles(cloud, FillOptions{});
    expectInputRowsKept(cloud, result.cloud);
}

TEST(BadInput, DuplicatePointsGiveTheLoopsAndFillOfTheCloudWithoutThem) {
    const PointCloud base = sphereWithHole();
    RowMatrixX3f more(base.positions.rows() + base.positions.rows() / 5 + 1, 3);
    std::vector<int32_t> baseRow;  // per row of `more`: its row in `base`
    Eigen::Index n = 0;
    for (Eigen::Index i = 0; i < base.positions.rows(); ++i) {
        for (int copy = 0; copy < (i % 5 == 0 ? 2 : 1); ++copy) {
            more.row(n++) = base.positions.row(i);
            baseRow.push_back(static_cast<int32_t>(i));
        }
    }
    more.conservativeResize(n, 3);
    PointCloud cloud = cloudOf(more, true);
    // The copies may differ in their own attributes; each keeps its own.
    for (std::size_t i = 0; i < cloud.size(); ++i)
        cloud.find("intensity")->data<uint8_t>()[i] = static_cast<uint8_t>(i % 7);

    const DetectionResult alone = detectHoles(base), doubled = detectHoles(cloud);
    ASSERT_EQ(alone.loops.size(), 1u);
    ASSERT_EQ(doubled.loops.size(), 1u);
    EXPECT_DOUBLE_EQ(doubled.spacing, alone.spacing);
    ASSERT_EQ(doubled.loops[0].points.size(), alone.loops[0].points.size());
    for (std::size_t j = 0; j < alone.loops[0].points.size(); ++j)
        EXPECT_EQ(baseRow[static_cast<std::size_t>(doubled.loops[0].points[j])], alone.loops[0].points[j]);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        // Both copies of a position carry its probability and hole id.
        EXPECT_EQ(doubled.probability[i], alone.probability[static_cast<std::size_t>(baseRow[i])]);
        EXPECT_EQ(doubled.holeId[i], alone.holeId[static_cast<std::size_t>(baseRow[i])]);
    }

    const FillResult fillAlone = fillHoles(base, FillOptions{}), fillDoubled = fillHoles(cloud, FillOptions{});
    expectInputRowsKept(cloud, fillDoubled.cloud);
    const Eigen::Index added = static_cast<Eigen::Index>(fillAlone.cloud.size() - base.size());
    ASSERT_GT(added, 0);
    ASSERT_EQ(static_cast<Eigen::Index>(fillDoubled.cloud.size() - cloud.size()), added);
    EXPECT_EQ(fillDoubled.cloud.positions.bottomRows(added), fillAlone.cloud.positions.bottomRows(added));
    const float* detailAlone = fillAlone.cloud.find("detail")->data<float>();
    const float* detailDoubled = fillDoubled.cloud.find("detail")->data<float>();
    for (std::size_t i = 0; i < cloud.size(); ++i) EXPECT_EQ(detailDoubled[i], detailAlone[baseRow[i]]);
    EXPECT_EQ(fillDoubled.holes.size(), 1u);
    EXPECT_EQ(fillDoubled.holes[0].loop.points, doubled.loops[0].points);
}

TEST(BadInput, OffsetBy1e6KeepsEveryRowBitForBit) {
    PointCloud cloud = sphereWithHole();
    cloud.positions = (cloud.positions * 100.0f).array() + 1.0e6f;
    const FillResult result = fillHoles(cloud, FillOptions{});
    expectInputRowsKept(cloud, result.cloud);
    ASSERT_EQ(result.holes.size(), 1u);
    EXPECT_GT(result.holes[0].patch.added, 0u);
    for (Eigen::Index i = static_cast<Eigen::Index>(cloud.size()); i < result.cloud.positions.rows(); ++i) {
        const double r = (result.cloud.positions.row(i).cast<double>() - Eigen::RowVector3d::Constant(1.0e6)).norm();
        EXPECT_NEAR(r, 100.0, 10.0) << i;
    }
}

// ------------------------------------------------------------------------------------ files

PlyData parseText(const std::string& text) {
    return ply::parse(reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

std::string parseErrorOf(const std::string& text) {
    try {
        parseText(text);
    } catch (const ply::ParseError& error) {
        return error.what();
    }
    return "<no ParseError>";
}

TEST(BadInputPly, MalformedHeadersAreParseErrors) {
    const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
    EXPECT_NE(parseErrorOf("").find("not a PLY file"), std::string::npos);
    EXPECT_NE(parseErrorOf("ply\nformat ascii 1.0\nelement vertex 3\n" + xyz).find("no end_header"), std::string::npos);
    EXPECT_NE(parseErrorOf("ply\nformat binary_middle_endian 1.0\nelement vertex 1\n" + xyz + "end_header\n")
                  .find("unknown format"),
              std::string::npos);
    EXPECT_NE(parseErrorOf("ply\nformat ascii 1.0\nelement vertex -5\n" + xyz + "end_header\n").find("negative"),
              std::string::npos);
    EXPECT_NE(parseErrorOf("ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n")
                  .find("no scalar property 'x'"),
              std::string::npos);
    std::string garbled;
    for (int i = 0; i < 1024; ++i) garbled.push_back(static_cast<char>(i & 255));
    EXPECT_NE(parseErrorOf(garbled).find("not a PLY file"), std::string::npos);
    std::string nul = "ply\nformat ascii 1.0\nelement vertex 1\n" + xyz + "end_header\n";
    nul[5] = '\0';
    EXPECT_NE(parseErrorOf(nul), "<no ParseError>");
}

TEST(BadInputPly, LyingCountsFailBeforeAllocating) {
    const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex ";
    const std::string xyz = "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    const std::string body(20 * 12, '\0');
    EXPECT_NE(parseErrorOf(header + "1000" + xyz + body).find("row 20"), std::string::npos);
    EXPECT_NE(parseErrorOf(header + "4000000000000" + xyz + body).find("truncated"), std::string::npos);
    EXPECT_NE(parseErrorOf(header + "99999999999999999999999" + xyz + body).find("too large"), std::string::npos);
    const std::string lists = "ply\nformat binary_little_endian 1.0\nelement vertex 1" +
                              xyz.substr(0, xyz.size() - 11) +
                              "element face 1\nproperty list uint int vertex_indices\nend_header\n" +
                              std::string(12, '\0') + std::string("\xff\xff\xff\x7f", 4);
    EXPECT_NE(parseErrorOf(lists).find("face"), std::string::npos);
    const std::string ascii = "ply\nformat ascii 1.0\nelement vertex 100000000" + xyz + "0 0 0\n";
    EXPECT_NE(parseErrorOf(ascii).find("ends too early"), std::string::npos);
}

TEST(BadInputPly, NonFiniteRowsAreReadAndWrittenBackUnchanged) {
    const std::string text =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
        "nan 0 0\n0 inf 0\n1 2 -inf\n";
    const PlyData data = parseText(text);
    ASSERT_EQ(data.cloud.size(), 3u);
    EXPECT_TRUE(std::isnan(data.cloud.positions(0, 0)));
    EXPECT_TRUE(std::isinf(data.cloud.positions(1, 1)));
    for (ply::Format format : {ply::Format::BinaryLittleEndian, ply::Format::BinaryBigEndian, ply::Format::Ascii}) {
        const std::vector<uint8_t> bytes = ply::encode(data.cloud, data.metadata, format);
        const PlyData back = ply::parse(bytes.data(), bytes.size());
        ASSERT_EQ(back.cloud.size(), 3u);
        EXPECT_TRUE(std::isnan(back.cloud.positions(0, 0)));
        EXPECT_EQ(back.cloud.positions(1, 1), std::numeric_limits<float>::infinity());
        EXPECT_EQ(back.cloud.positions(2, 2), -std::numeric_limits<float>::infinity());
    }
}

TEST(BadInputPly, EmptyVertexElementIsACloudOfNoPoints) {
    const PlyData data = parseText(
        "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n");
    EXPECT_EQ(data.cloud.size(), 0u);
    EXPECT_NE(inputErrorOf([&] { detectHoles(data.cloud); }).find("got 0"), std::string::npos);
}

}  // namespace
}  // namespace mend
