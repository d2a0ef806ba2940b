// PLY reader/writer: every format and type, bit-exact round trips, corrupted files, speed.
#include "mend/io/ply.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace mend::ply {
namespace {

}  // namespace

// Readable test names in ctest: "...RoundTrip.../ascii  # GetParam() = ascii".
void PrintTo(Format format, std::ostream* out) { *out << formatName(format); }

namespace {

std::string tempPath(const std::string& name) {
    return (std::filesystem::temp_directory_path() / ("mend_ply_test_" + name)).string();
}

void writeBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
    std::ofstream file(path, std::ios::binary);
    file.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

std::vector<uint8_t> readBytes(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(file), {});
}

PlyData parseBytes(const std::vector<uint8_t>& bytes, const ReadOptions& options = {}) {
    return parse(bytes.data(), bytes.size(), options);
}

float floatFromBits(uint32_t bits) {
    float value;
    std::memcpy(&value, &bits, 4);
    return value;
}

/// Builds PLY files by hand (independently of the writer under test).
class FileBuilder {
  public:
    explicit FileBuilder(Format format) : format_(format) {}

    void line(const std::string& text) { header_ += text + "\n"; }

    template <typename T>
    void put(T value) {
        if (format_ == Format::Ascii) {
            std::ostringstream text;
            text.precision(17);
            if constexpr (sizeof(T) == 1) text << static_cast<int>(value);
            else text << value;
            const std::string token = text.str() + " ";
            body_.insert(body_.end(), token.begin(), token.end());
            return;
        }
        uint8_t raw[sizeof(T)];
        std::memcpy(raw, &value, sizeof(T));
        if (format_ == Format::BinaryBigEndian) std::reverse(raw, raw + sizeof(T));
        body_.insert(body_.end(), raw, raw + sizeof(T));
    }
    void endRow() {
        if (format_ == Format::Ascii) body_.push_back('\n');
    }

    std::vector<uint8_t> bytes() const {
        std::vector<uint8_t> all(header_.begin(), header_.end());
        static const char* end = "end_header\n";
        all.insert(all.end(), end, end + std::strlen(end));
        all.insert(all.end(), body_.begin(), body_.end());
        return all;
    }

  private:
    Format format_;
    std::string header_;
    std::vector<uint8_t> body_;
};

constexpr int kRichVertices = 6;

double richX(int row) { return 0.1 * row + 1e-12 * (row + 1); }  // not representable as float

/// A file with double coordinates, float normals, every scalar type (canonical names and
/// aliases), NaN payloads, an element before the vertices and faces after them.
std::vector<uint8_t> richFile(Format format, bool vertexList = false) {
    FileBuilder file(format);
    file.line("ply");
    file.line(std::string("format ") + formatName(format) + " 1.0");
    file.line("comment made by the Mend tests");
    file.line("comment   indented comment");
    file.line("obj_info scanner 7");
    file.line("element camera 1");
    file.line("property float view_px");
    file.line("property list uchar float intrinsics");
    file.line("element vertex " + std::to_string(kRichVertices));
    file.line("property uchar red");
    file.line("property float64 x");
    file.line("property double y");
    file.line("property double z");
    file.line("property float nx");
    file.line("property float32 ny");
    file.line("property float nz");
    file.line("property uint8 green");
    file.line("property int label");
    file.line("property float quality");
    file.line("property int16 s");
    file.line("property ushort us");
    file.line("property int8 c");
    file.line("property uint32 u");
    if (vertexList) file.line("property list uchar int neighbours");
    file.line("element face 2");
    file.line("property list uchar int vertex_indices");
    file.line("property uchar flags");
    file.line("element edge 1");
    file.line("property int vertex1");
    file.line("property int vertex2");

    file.put<float>(1.5f);
    file.put<uint8_t>(2);
    file.put<float>(500.25f);
    file.put<float>(-3.0f);
    file.endRow();
    const bool ascii = format == Format::Ascii;
    for (int row = 0; row < kRichVertices; ++row) {
        file.put<uint8_t>(static_cast<uint8_t>(250 + row));
        file.put<double>(richX(row));
        file.put<double>(-1.0 / (row + 3));
        file.put<double>(1e10 + row);
        file.put<float>(0.0f);
        file.put<float>(row % 2 ? -1.0f : 1.0f);
        file.put<float>(0.0f);
        file.put<uint8_t>(static_cast<uint8_t>(row));
        file.put<int32_t>(-2147483647 + row);
        // ascii cannot carry NaN payloads; binary must keep them bit for bit
        file.put<float>(ascii || row < 4 ? 0.25f * row : floatFromBits(row == 4 ? 0x7fc01234u : 0xff800001u));
        file.put<int16_t>(static_cast<int16_t>(-32768 + row));
        file.put<uint16_t>(static_cast<uint16_t>(65535 - row));
        file.put<int8_t>(static_cast<int8_t>(-128 + row));
        file.put<uint32_t>(4294967295u - static_cast<uint32_t>(row));
        if (vertexList) {
            file.put<uint8_t>(static_cast<uint8_t>(row % 3));
            for (int k = 0; k < row % 3; ++k) file.put<int32_t>(row * 10 + k);
        }
        file.endRow();
    }
    file.put<uint8_t>(3);
    for (int index : {0, 1, 2}) file.put<int32_t>(index);
    file.put<uint8_t>(7);
    file.endRow();
    file.put<uint8_t>(4);
    for (int index : {2, 3, 4, 5}) file.put<int32_t>(index);
    file.put<uint8_t>(9);
    file.endRow();
    file.put<int32_t>(0);
    file.put<int32_t>(5);
    file.endRow();
    return file.bytes();
}

template <typename T>
T attributeValue(const PointCloud& cloud, const std::string& name, std::size_t row) {
    const Attribute* attribute = cloud.find(name);
    EXPECT_NE(attribute, nullptr) << name;
    if (!attribute) return T{};
    EXPECT_EQ(attribute->valueSize(), sizeof(T)) << name;
    return attribute->data<T>()[row];
}

/// Every vertex property as raw native bytes, keyed by property name, plus the layout.
std::vector<std::pair<std::string, std::vector<uint8_t>>> vertexColumns(const PlyData& data) {
    std::vector<std::pair<std::string, std::vector<uint8_t>>> columns;
    const PointCloud& cloud = data.cloud;
    for (const Property& property : data.metadata.vertexLayout) {
        std::vector<uint8_t> bytes;
        if (property.isList) {
            for (const auto& [name, column] : data.metadata.vertexLists)
                if (name == property.name) {
                    bytes = column.values;
                    for (uint64_t offset : column.listOffsets)
                        bytes.insert(bytes.end(), reinterpret_cast<const uint8_t*>(&offset),
                                     reinterpret_cast<const uint8_t*>(&offset) + 8);
                }
        } else if (const Attribute* attribute = cloud.find(property.name)) {
            bytes = attribute->bytes;
        } else {
            const std::string& name = property.name;
            const RowMatrixX3f& matrix = name.size() == 1 ? cloud.positions : cloud.normals;
            const int axis = name.back() - 'x';
            for (Eigen::Index row = 0; row < matrix.rows(); ++row) {
                const float value = matrix(row, axis);
                bytes.insert(bytes.end(), reinterpret_cast<const uint8_t*>(&value),
                             reinterpret_cast<const uint8_t*>(&value) + 4);
            }
        }
        columns.emplace_back(property.name + ":" + scalarName(property.type), std::move(bytes));
    }
    return columns;
}

void expectSameElements(const Metadata& a, const Metadata& b) {
    ASSERT_EQ(a.otherElements.size(), b.otherElements.size());
    for (std::size_t e = 0; e < a.otherElements.size(); ++e) {
        const Element& left = a.otherElements[e];
        const Element& right = b.otherElements[e];
        EXPECT_EQ(left.name, right.name);
        EXPECT_EQ(left.count, right.count);
        ASSERT_EQ(left.properties.size(), right.properties.size());
        for (std::size_t p = 0; p < left.properties.size(); ++p) {
            EXPECT_EQ(left.properties[p].name, right.properties[p].name);
            EXPECT_EQ(left.properties[p].type, right.properties[p].type);
            EXPECT_EQ(left.properties[p].isList, right.properties[p].isList);
            EXPECT_EQ(left.properties[p].countType, right.properties[p].countType);
            EXPECT_EQ(left.columns[p].values, right.columns[p].values) << left.name << "." << left.properties[p].name;
            EXPECT_EQ(left.columns[p].listOffsets, right.columns[p].listOffsets);
        }
    }
}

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

std::string parseError(const std::string& text) {
    try {
        parse(reinterpret_cast<const uint8_t*>(text.data()), text.size());
    } catch (const ParseError& error) {
        return error.what();
    }
    ADD_FAILURE() << "no ParseError for:\n" << text;
    return {};
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(PlyErrors, HeaderProblemsNameTheLine) {
    EXPECT_TRUE(contains(parseError("plx\nformat ascii 1.0\nend_header\n"), "not a PLY file"));
    EXPECT_TRUE(contains(parseError(""), "not a PLY file"));
    EXPECT_TRUE(contains(parseError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"), "end_header"));
    const std::string unknownType = parseError("ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n");
    EXPECT_TRUE(contains(unknownType, "line 4")) << unknownType;
    EXPECT_TRUE(contains(unknownType, "flaot")) << unknownType;
    EXPECT_TRUE(contains(parseError("ply\nformat binary_middle_endian 1.0\nend_header\n"), "unknown format"));
    EXPECT_TRUE(contains(parseError("ply\nformat ascii 1.0\nelement vertex -3\nend_header\n"), "negative"));
    EXPECT_TRUE(contains(parseError("ply\nformat ascii 1.0\nelement vertex 99999999999999999999999\nend_header\n"),
                         "too large"));
    EXPECT_TRUE(contains(parseError("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n"),
                         "integer"));
    EXPECT_TRUE(contains(parseError("ply\nformat ascii 1.0\nproperty float x\nend_header\n"), "before any element"));
    EXPECT_TRUE(contains(parseError("ply\nformat ascii 1.0\nelement face 0\nend_header\n"), "no 'vertex' element"));
    const std::string noZ = parseError(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
    EXPECT_TRUE(contains(noZ, "'z'")) << noZ;
}

TEST(PlyErrors, AsciiValueProblemsNameElementRowPropertyAndLine) {
    const std::string header =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    const std::string token = parseError(header + "0 0 0 1\n1 1 abc 2\n2 2 2 3\n3 0 1 2\n");
    EXPECT_TRUE(contains(token, "element 'vertex', row 1, property 'z'")) << token;
    EXPECT_TRUE(contains(token, "line 12")) << token;
    EXPECT_TRUE(contains(token, "abc")) << token;
    const std::string range = parseError(header + "0 0 0 1\n1 1 1 256\n2 2 2 3\n3 0 1 2\n");
    EXPECT_TRUE(contains(range, "property 'red'")) << range;
    const std::string negative = parseError(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list char int vertex_indices\nend_header\n0 0 0\n-1 0\n");
    EXPECT_TRUE(contains(negative, "negative list count")) << negative;
    EXPECT_TRUE(contains(negative, "element 'face', row 0")) << negative;
    const std::string shortFile = parseError(header + "0 0 0 1\n1 1 1 1\n");
    EXPECT_TRUE(contains(shortFile, "element 'vertex'")) << shortFile;
    const std::string fewerFaces = parseError(header + "0 0 0 1\n1 1 1 1\n2 2 2 2\n3 0 1\n");
    EXPECT_TRUE(contains(fewerFaces, "element 'face', row 0, property 'vertex_indices'")) << fewerFaces;
}

TEST(PlyErrors, LyingCountsFailBeforeAllocating) {
    const std::string lie =
        "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000000000000\nproperty double x\n"
        "property double y\nproperty double z\nend_header\n" + std::string(48, '\0');
    const std::string message = parseError(lie);
    EXPECT_TRUE(contains(message, "element 'vertex', row 2")) << message;
    EXPECT_TRUE(contains(message, "truncated")) << message;
    const std::string asciiLie =
        "ply\nformat ascii 1.0\nelement vertex 18446744073709551615\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n1 2 3\n";
    EXPECT_TRUE(contains(parseError(asciiLie), "element 'vertex'"));
    // A list count that promises more items than the file holds.
    std::string faces =
        "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uint int vertex_indices\nend_header\n" + std::string(12, '\0');
    faces += std::string("\xff\xff\xff\xf0", 4) + std::string(8, '\0');
    const std::string listLie = parseError(faces);
    EXPECT_TRUE(contains(listLie, "element 'face', row 0, property 'vertex_indices'")) << listLie;
    // A property-less element with an absurd count takes no time and no memory.
    const std::string empty =
        "ply\nformat binary_little_endian 1.0\nelement nothing 18446744073709551615\nelement vertex 0\n"
        "property float x\nproperty float y\nproperty float z\nend_header\n";
    EXPECT_EQ(parse(reinterpret_cast<const uint8_t*>(empty.data()), empty.size()).cloud.size(), 0u);
}

TEST(PlyErrors, NegativeBinaryListCount) {
    std::string file =
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list char int vertex_indices\nend_header\n" + std::string(12, '\0');
    file += std::string("\x01\x00\x00\x00\x00", 5) + "\xfe";
    const std::string message = parseError(file);
    EXPECT_TRUE(contains(message, "element 'face', row 1")) << message;
    EXPECT_TRUE(contains(message, "negative list count -2")) << message;
    EXPECT_TRUE(contains(message, "byte")) << message;
}

TEST(PlyErrors, EveryTruncationIsAParseErrorNamingTheElement) {
    for (Format format : {Format::BinaryLittleEndian, Format::BinaryBigEndian, Format::Ascii}) {
        const std::vector<uint8_t> bytes = richFile(format, true);
        const std::string text(bytes.begin(), bytes.end());
        const std::size_t dataStart = text.find("end_header\n") + 11;
        for (std::size_t size = 0; size < bytes.size(); ++size) {
            if (format == Format::Ascii && size > dataStart && std::isspace(bytes[size]) == 0 &&
                std::isspace(bytes[size - 1]) == 0)
                continue;  // cut inside a token: it may still be a valid (shorter) number
            try {
                parse(bytes.data(), size);
                const bool onlyBlanksCut = std::all_of(bytes.begin() + static_cast<std::ptrdiff_t>(size), bytes.end(),
                                                       [](uint8_t c) { return std::isspace(c) != 0; });
                if (format == Format::Ascii && onlyBlanksCut) continue;
                ADD_FAILURE() << formatName(format) << ": truncation at " << size << " of " << bytes.size()
                              << " was accepted";
            } catch (const ParseError& error) {
                const std::string message = error.what();
                if (size >= dataStart) {
                    EXPECT_TRUE(contains(message, "element '")) << message;
                    EXPECT_TRUE(contains(message, "row ")) << message;
                    EXPECT_TRUE(contains(message, format == Format::Ascii ? "line" : "byte")) << message;
                }
            }
        }
    }
}

TEST(PlyErrors, GarbledBytesNeverCrash) {
    std::mt19937 random(1234);
    for (Format format : {Format::BinaryLittleEndian, Format::Ascii}) {
        const std::vector<uint8_t> original = richFile(format, true);
        for (int trial = 0; trial < 3000; ++trial) {
            std::vector<uint8_t> bytes = original;
            const int flips = 1 + static_cast<int>(random() % 4);
            for (int flip = 0; flip < flips; ++flip)
                bytes[random() % bytes.size()] = static_cast<uint8_t>(random());
            try {
                parse(bytes.data(), bytes.size());
            } catch (const ParseError&) {
            }
        }
    }
}

TEST(PlyErrors, MissingFileAndUnwritablePath) {
    EXPECT_THROW(read(tempPath("does_not_exist.ply")), InputError);
    PointCloud cloud;
    cloud.positions = RowMatrixX3f::Zero(1, 3);
    EXPECT_THROW(write("/nonexistent_directory/x.ply", cloud), WriteError);
    cloud.addAttribute("bad name", ScalarType::Float32);
    EXPECT_THROW(encode(cloud, Metadata{}, Format::Ascii), InputError);
}

// ---------------------------------------------------------------------------------------------
// Speed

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
