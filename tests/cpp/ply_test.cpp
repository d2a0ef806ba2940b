// PLY reader/writer: every format and type, bit-exact round trips, speed.
#include "mend/io/ply.h"

#include "ply_files.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace mend::ply {

// Readable test names in ctest: "...RoundTrip.../ascii  # GetParam() = ascii".
void PrintTo(Format format, std::ostream* out) { *out << formatName(format); }

namespace {

using namespace testing;

class PlyFormats : public ::testing::TestWithParam<Format> {};

TEST_P(PlyFormats, ReadsEveryTypeAndMapsCoordinates) {
    const Format format = GetParam();
    const PlyData data = parseBytes(richFile(format));
    const PointCloud& cloud = data.cloud;
    EXPECT_EQ(data.metadata.format, format);
    ASSERT_EQ(cloud.size(), static_cast<std::size_t>(kRichVertices));
    EXPECT_TRUE(cloud.hasNormals());
    EXPECT_EQ(data.metadata.comments, (std::vector<std::string>{"made by the Mend tests", "  indented comment"}));
    EXPECT_EQ(data.metadata.objInfo, std::vector<std::string>{"scanner 7"});
    EXPECT_EQ(data.metadata.vertexElementIndex, 1u);
    ASSERT_EQ(data.metadata.vertexLayout.size(), 14u);
    EXPECT_EQ(data.metadata.vertexLayout[0].name, "red");
    EXPECT_EQ(data.metadata.vertexLayout[1].type, ScalarType::Float64);
    EXPECT_TRUE(data.warnings.empty());

    // double coordinates: float32 positions plus the precise columns; float normals only.
    for (int row = 0; row < kRichVertices; ++row) {
        EXPECT_EQ(cloud.positions(row, 0), static_cast<float>(richX(row)));
        EXPECT_EQ(attributeValue<double>(cloud, "x", row), richX(row));
        EXPECT_EQ(attributeValue<double>(cloud, "z", row), 1e10 + row);
        EXPECT_EQ(cloud.normals(row, 1), row % 2 ? -1.0f : 1.0f);
        EXPECT_EQ(attributeValue<uint8_t>(cloud, "red", row), 250 + row);
        EXPECT_EQ(attributeValue<uint8_t>(cloud, "green", row), row);
        EXPECT_EQ(attributeValue<int32_t>(cloud, "label", row), -2147483647 + row);
        EXPECT_EQ(attributeValue<int16_t>(cloud, "s", row), -32768 + row);
        EXPECT_EQ(attributeValue<uint16_t>(cloud, "us", row), 65535 - row);
        EXPECT_EQ(attributeValue<int8_t>(cloud, "c", row), -128 + row);
        EXPECT_EQ(attributeValue<uint32_t>(cloud, "u", row), 4294967295u - row);
    }
    EXPECT_EQ(cloud.find("nx"), nullptr);
    EXPECT_EQ(cloud.find("quality")->type, ScalarType::Float32);
    if (format != Format::Ascii) {
        uint32_t bits;
        std::memcpy(&bits, &cloud.find("quality")->data<float>()[4], 4);
        EXPECT_EQ(bits, 0x7fc01234u);
        std::memcpy(&bits, &cloud.find("quality")->data<float>()[5], 4);
        EXPECT_EQ(bits, 0xff800001u);
    }
    ASSERT_EQ(data.metadata.otherElements.size(), 3u);
    const Element& face = data.metadata.otherElements[1];
    EXPECT_EQ(face.name, "face");
    EXPECT_EQ(face.columns[0].listOffsets, (std::vector<uint64_t>{0, 3, 7}));
    EXPECT_EQ(reinterpret_cast<const int32_t*>(face.columns[0].values.data())[6], 5);
    EXPECT_EQ(face.columns[1].values, (std::vector<uint8_t>{7, 9}));
    EXPECT_EQ(data.metadata.otherElements[0].name, "camera");
    EXPECT_EQ(reinterpret_cast<const float*>(data.metadata.otherElements[0].columns[1].values.data())[0], 500.25f);
}

TEST_P(PlyFormats, RoundTripKeepsEveryColumnBitForBit) {
    const Format format = GetParam();
    for (bool vertexList : {false, true}) {
        const std::vector<uint8_t> original = richFile(format, vertexList);
        const std::string path = tempPath(std::string("roundtrip_") + formatName(format) + ".ply");
        const PlyData first = parseBytes(original);
        write(path, first);
        const PlyData second = read(path);
        EXPECT_EQ(second.metadata.format, format);
        EXPECT_EQ(vertexColumns(first), vertexColumns(second));
        EXPECT_EQ(first.metadata.comments, second.metadata.comments);
        EXPECT_EQ(first.metadata.objInfo, second.metadata.objInfo);
        EXPECT_EQ(second.metadata.vertexElementIndex, 1u);
        expectSameElements(first.metadata, second.metadata);
        EXPECT_EQ(std::memcmp(first.cloud.positions.data(), second.cloud.positions.data(), first.cloud.size() * 12), 0);
        EXPECT_EQ(std::memcmp(first.cloud.normals.data(), second.cloud.normals.data(), first.cloud.size() * 12), 0);
        // The writer's output is stable: writing what it wrote reproduces the same bytes.
        const std::vector<uint8_t> written = readBytes(path);
        EXPECT_EQ(encode(second.cloud, second.metadata, format), written);
        if (format != Format::Ascii) {
            // The header spells types canonically (float64 -> double); the data is byte for byte.
            const auto dataStart = [](const std::vector<uint8_t>& bytes) {
                const std::string text(bytes.begin(), bytes.end());
                return bytes.begin() + static_cast<std::ptrdiff_t>(text.find("end_header\n") + 11);
            };
            EXPECT_TRUE(std::equal(dataStart(written), written.end(), dataStart(original), original.end()));
        }
        std::filesystem::remove(path);
    }
}

TEST_P(PlyFormats, ConvertsBetweenFormatsLosslessly) {
    const PlyData binary = parseBytes(richFile(Format::BinaryBigEndian, true));
    const std::vector<uint8_t> converted = encode(binary.cloud, binary.metadata, GetParam());
    const PlyData back = parseBytes(converted);
    EXPECT_EQ(back.metadata.format, GetParam());
    if (GetParam() != Format::Ascii) EXPECT_EQ(vertexColumns(binary), vertexColumns(back));
    EXPECT_EQ(attributeValue<double>(back.cloud, "x", 3), richX(3));
    expectSameElements(binary.metadata, back.metadata);
}

INSTANTIATE_TEST_SUITE_P(AllFormats, PlyFormats,
                         ::testing::Values(Format::Ascii, Format::BinaryLittleEndian, Format::BinaryBigEndian),
                         [](const auto& info) { return std::string(formatName(info.param)); });

TEST(PlyWrite, AppendedAndMovedPointsUseTheFloatPositions) {
    PlyData data = parseBytes(richFile(Format::BinaryLittleEndian, true));
    PointCloud& cloud = data.cloud;
    const std::size_t before = cloud.size();
    cloud.positions.conservativeResize(before + 2, 3);
    cloud.positions.row(before) << 1.5f, 2.5f, 3.5f;
    cloud.positions.row(before + 1) << -1.0f, -2.0f, -3.0f;
    cloud.normals.conservativeResize(before + 2, 3);
    cloud.normals.bottomRows(2).setConstant(0.5f);
    for (Attribute& attribute : cloud.attributes) attribute.resize(before + 2);
    cloud.find("red")->data<uint8_t>()[before] = 42;
    cloud.positions(0, 1) = 7.0f;  // moved: its double y no longer applies

    const PlyData back = parseBytes(encode(cloud, data.metadata, Format::BinaryLittleEndian));
    ASSERT_EQ(back.cloud.size(), before + 2);
    EXPECT_EQ(attributeValue<double>(back.cloud, "x", before), 1.5);
    EXPECT_EQ(attributeValue<double>(back.cloud, "z", before + 1), -3.0);
    EXPECT_EQ(attributeValue<double>(back.cloud, "y", 0), 7.0);
    EXPECT_EQ(attributeValue<double>(back.cloud, "x", 1), richX(1));  // untouched rows stay exact
    EXPECT_EQ(attributeValue<uint8_t>(back.cloud, "red", before), 42);
    EXPECT_EQ(back.cloud.normals(before + 1, 2), 0.5f);
    const Column& lists = back.metadata.vertexLists.at(0).second;
    EXPECT_EQ(lists.listSize(before), 0u);
    EXPECT_EQ(lists.listSize(2), 2u);
}

TEST(PlyWrite, CloudWithoutPlyOrigin) {
    PointCloud cloud;
    cloud.positions = RowMatrixX3f::Random(10, 3);
    cloud.normals = RowMatrixX3f::Random(10, 3);
    Attribute& colour = cloud.addAttribute("colour", ScalarType::UInt8, 3);
    for (std::size_t i = 0; i < colour.bytes.size(); ++i) colour.bytes[i] = static_cast<uint8_t>(i);
    Attribute& probability = cloud.addAttribute("boundary_probability", ScalarType::Float32);
    probability.set(3, 0, 0.75);
    for (Format format : {Format::Ascii, Format::BinaryLittleEndian, Format::BinaryBigEndian}) {
        const std::string path = tempPath("no_origin.ply");
        write(path, cloud, format);
        const PlyData back = read(path);
        std::vector<std::string> names;
        for (const Property& property : back.metadata.vertexLayout) names.push_back(property.name);
        EXPECT_EQ(names, (std::vector<std::string>{"x", "y", "z", "nx", "ny", "nz", "colour_0", "colour_1", "colour_2",
                                                   "boundary_probability"}));
        EXPECT_TRUE(back.cloud.positions == cloud.positions);
        EXPECT_TRUE(back.cloud.normals == cloud.normals);
        EXPECT_EQ(attributeValue<uint8_t>(back.cloud, "colour_1", 2), 7);
        EXPECT_EQ(attributeValue<float>(back.cloud, "boundary_probability", 3), 0.75f);
        EXPECT_TRUE(back.cloud.attributes.size() == 4u);
        std::filesystem::remove(path);
    }
}

TEST(PlyWrite, DroppedNormalsAndAttributesLeaveTheLayout) {
    PlyData data = parseBytes(richFile(Format::BinaryLittleEndian));
    data.cloud.normals.resize(0, 3);
    data.cloud.removeAttribute("label");
    data.cloud.addAttribute("hole_id", ScalarType::Int32);
    const PlyData back = parseBytes(encode(data.cloud, data.metadata, Format::BinaryLittleEndian));
    EXPECT_FALSE(back.cloud.hasNormals());
    EXPECT_EQ(back.cloud.find("label"), nullptr);
    ASSERT_NE(back.cloud.find("hole_id"), nullptr);
    EXPECT_EQ(back.metadata.vertexLayout.back().name, "hole_id");
    EXPECT_EQ(back.metadata.vertexLayout.size(), 14u - 3u - 1u + 1u);
}

TEST(PlyRead, SkipsOtherElementsOnRequest) {
    ReadOptions options;
    options.keepOtherElements = false;
    const PlyData data = parseBytes(richFile(Format::BinaryBigEndian, true), options);
    EXPECT_TRUE(data.metadata.otherElements.empty());
    EXPECT_EQ(data.cloud.size(), static_cast<std::size_t>(kRichVertices));
    EXPECT_EQ(attributeValue<uint32_t>(data.cloud, "u", 1), 4294967294u);
    const PlyData ascii = parseBytes(richFile(Format::Ascii), options);
    EXPECT_TRUE(ascii.metadata.otherElements.empty());
}

TEST(PlyRead, FloatCoordinatesAreNotDuplicated) {
    const std::string text =
        "ply\r\nformat ascii 1.0\r\nelement vertex 2\r\nproperty float x\r\nproperty float y\r\n"
        "property float z\r\nproperty float nx\r\nproperty double intensity\r\nend_header\r\n"
        "1 2 3 0.5 1e300\r\n+4 -5 6.25 nan -inf\r\n";
    const PlyData data = parseBytes(std::vector<uint8_t>(text.begin(), text.end()));
    EXPECT_FALSE(data.cloud.hasNormals());
    EXPECT_EQ(data.cloud.positions(1, 2), 6.25f);
    EXPECT_EQ(data.cloud.find("x"), nullptr);
    ASSERT_NE(data.cloud.find("nx"), nullptr);  // nx alone is not a normal: kept as attribute
    EXPECT_TRUE(std::isnan(attributeValue<float>(data.cloud, "nx", 1)));
    EXPECT_EQ(attributeValue<double>(data.cloud, "intensity", 0), 1e300);
    EXPECT_EQ(attributeValue<double>(data.cloud, "intensity", 1), -INFINITY);
}

TEST(PlyRead, TrailingBytesAreIgnoredWithAWarning) {
    std::vector<uint8_t> bytes = richFile(Format::BinaryLittleEndian);
    bytes.push_back(0);
    bytes.push_back(1);
    const PlyData data = parseBytes(bytes);
    ASSERT_EQ(data.warnings.size(), 1u);
    EXPECT_NE(data.warnings[0].find("2 bytes"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Malformed files

TEST(PlySpeed, MillionVerticesTenProperties) {
    const std::size_t count = 1000000;
    PointCloud cloud;
    cloud.positions = RowMatrixX3f::Random(static_cast<Eigen::Index>(count), 3);
    cloud.normals = RowMatrixX3f::Random(static_cast<Eigen::Index>(count), 3);
    for (const char* name : {"red", "green", "blue"}) cloud.addAttribute(name, ScalarType::UInt8);
    cloud.addAttribute("quality", ScalarType::Float64);
    const std::string path = tempPath("speed.ply");

    const auto start = std::chrono::steady_clock::now();
    write(path, cloud, Format::BinaryLittleEndian);
    const auto written = std::chrono::steady_clock::now();
    const PlyData data = read(path);
    const auto done = std::chrono::steady_clock::now();
    const double writeSeconds = std::chrono::duration<double>(written - start).count();
    const double readSeconds = std::chrono::duration<double>(done - written).count();
    std::printf("1M vertices, 10 properties: write %.3f s, read %.3f s\n", writeSeconds, readSeconds);
    EXPECT_EQ(data.cloud.size(), count);
    EXPECT_TRUE(data.cloud.positions == cloud.positions);
    // ~0.2-0.3 s each on an idle machine; printed, not asserted (speed lives in the benchmarks).
    std::filesystem::remove(path);
}

}  // namespace
}  // namespace mend::ply

namespace mend::ply {
namespace {

using namespace testing;

TEST(PlyWrite, EmptyElementsRoundTrip) {
    for (Format format : {Format::Ascii, Format::BinaryLittleEndian}) {
        const std::string text = std::string("ply\nformat ") + formatName(format) +
                                 " 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
                                 "property list uchar int neighbours\nelement face 0\n"
                                 "property list uchar int vertex_indices\nend_header\n";
        const PlyData data = parse(reinterpret_cast<const uint8_t*>(text.data()), text.size());
        EXPECT_EQ(data.cloud.size(), 0u);
        const std::vector<uint8_t> bytes = encode(data.cloud, data.metadata, format);
        const PlyData back = parse(bytes.data(), bytes.size());
        EXPECT_EQ(back.metadata.otherElements.at(0).count, 0u);
        EXPECT_EQ(back.metadata.vertexLayout.size(), 4u);
    }
}

}  // namespace
}  // namespace mend::ply
