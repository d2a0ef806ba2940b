// PLY files that lie, are truncated or garbled: a ParseError naming where, never a crash.
#include "mend/io/ply.h"

#include "ply_files.h"

#include <gtest/gtest.h>

#include <random>

namespace mend::ply {
namespace {

using namespace testing;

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
    const std::string unknownType =
        parseError("ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n");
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
    const std::string noZ =
        parseError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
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
        "property double y\nproperty double z\nend_header\n" +
        std::string(48, '\0');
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
        "element face 1\nproperty list uint int vertex_indices\nend_header\n" +
        std::string(12, '\0');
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
        "property float z\nelement face 2\nproperty list char int vertex_indices\nend_header\n" +
        std::string(12, '\0');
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
            for (int flip = 0; flip < flips; ++flip) bytes[random() % bytes.size()] = static_cast<uint8_t>(random());
            try {
                parse(bytes.data(), bytes.size());
            } catch (const ParseError&) {}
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

}  // namespace
}  // namespace mend::ply
