// Issue #23 for the file layer: reads that name the reason, atomic writes, partial normal
// triples kept, out-of-range ascii values, a header parser linear in its length.
#include "mend/io/files.h"
#include "mend/io/obj.h"
#include "mend/io/ply.h"

#include "ply_files.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

namespace mend::ply::testing {
namespace {

namespace fs = std::filesystem;

std::string message(const std::function<void()>& action) {
    try {
        action();
    } catch (const std::exception& error) {
        return error.what();
    }
    return "";
}

PointCloud smallCloud(std::size_t n = 10) {
    PointCloud cloud;
    cloud.positions.resize(static_cast<Eigen::Index>(n), 3);
    for (Eigen::Index i = 0; i < cloud.positions.rows(); ++i) cloud.positions.row(i) << float(i), 2.0f * i, 0.5f;
    return cloud;
}

/// A fresh, empty directory for one test.
fs::path freshDirectory(const std::string& name) {
    const fs::path directory = fs::temp_directory_path() / ("mend_robustness_" + name + std::to_string(getpid()));
    fs::remove_all(directory);
    fs::create_directories(directory);
    return directory;
}

TEST(PlyRobustness, ReadingADirectoryOrAnUnreadableFileSaysWhy) {
    const fs::path directory = freshDirectory("dir");
    EXPECT_NE(message([&] { read(directory.string()); }).find("is a directory"), std::string::npos);
    EXPECT_NE(message([&] { read((directory / "missing.ply").string()); }).find("No such file"), std::string::npos);
    EXPECT_NE(message([&] { obj::read(directory.string()); }).find("is a directory"), std::string::npos);
    if (geteuid() != 0) {  // root reads anything
        const fs::path locked = directory / "locked.ply";
        write(locked.string(), smallCloud());
        ::chmod(locked.c_str(), 0);
        EXPECT_NE(message([&] { read(locked.string()); }).find("Permission denied"), std::string::npos);
    }
    fs::remove_all(directory);
}

TEST(PlyRobustness, ReadsAPipe) {
    const fs::path directory = freshDirectory("fifo");
    const fs::path file = directory / "cloud.ply", fifo = directory / "pipe";
    write(file.string(), smallCloud(5000));
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const std::string command = "cat '" + file.string() + "' > '" + fifo.string() + "' &";
    ASSERT_EQ(std::system(command.c_str()), 0);
    const PlyData data = read(fifo.string());
    EXPECT_EQ(data.cloud.size(), 5000u);
    fs::remove_all(directory);
}

TEST(PlyRobustness, AnObjNamedFileHoldingPlyBytesIsNamedAsSuch) {
    const fs::path directory = freshDirectory("objply");
    const fs::path file = directory / "scan.obj";
    write(file.string(), smallCloud());
    EXPECT_NE(message([&] { obj::read(file.string()); }).find("holds a PLY file"), std::string::npos);
    fs::remove_all(directory);
}

TEST(PlyRobustness, AFailedWriteLeavesTheTargetAndNoTemporaryFile) {
    const fs::path directory = freshDirectory("atomic");
    const fs::path target = directory / "out.ply";
    writeBytes(target.string(), {'o', 'l', 'd'});
    // A cloud that cannot be encoded fails before anything is written.
    PointCloud bad = smallCloud();
    bad.attributes.push_back(Attribute("with space", ScalarType::Float32, 1, bad.size()));
    EXPECT_THROW(write(target.string(), bad), InputError);
    EXPECT_EQ(readBytes(target.string()), (std::vector<uint8_t>{'o', 'l', 'd'}));
    // A successful write replaces it whole and leaves only the target.
    write(target.string(), smallCloud());
    EXPECT_EQ(read(target.string()).cloud.size(), 10u);
    std::size_t entries = 0;
    for (const auto& entry : fs::directory_iterator(directory)) entries += entry.path() == target ? 1 : 100;
    EXPECT_EQ(entries, 1u);
    fs::remove_all(directory);
}

TEST(PlyRobustness, WritesKeepTheModeAndFollowLinks) {
    const fs::path directory = freshDirectory("mode");
    const fs::path target = directory / "out.ply", link = directory / "link.ply";
    write(target.string(), smallCloud());
    ::chmod(target.c_str(), 0640);
    fs::create_symlink(target, link);
    write(link.string(), smallCloud(20));
    EXPECT_TRUE(fs::is_symlink(link));
    EXPECT_EQ(read(target.string()).cloud.size(), 20u);
    struct stat status;
    ASSERT_EQ(::stat(target.c_str(), &status), 0);
    EXPECT_EQ(status.st_mode & 0777, 0640u);
    if (geteuid() != 0) {  // root may write anything
        ::chmod(target.c_str(), 0444);
        EXPECT_THROW(write(target.string(), smallCloud()), WriteError);
        EXPECT_EQ(read(target.string()).cloud.size(), 20u);
    }
    fs::remove_all(directory);
}

TEST(PlyRobustness, CheckWritableBeforeWork) {
    const fs::path directory = freshDirectory("check");
    EXPECT_NO_THROW(io::checkWritable((directory / "new.ply").string()));
    EXPECT_THROW(io::checkWritable((directory / "missing" / "new.ply").string()), io::WriteError);
    EXPECT_NE(message([&] { io::checkWritable(directory.string()); }).find("is a directory"), std::string::npos);
    EXPECT_NO_THROW(io::checkWritable("/dev/null"));
    std::size_t entries = 0;
    for (const auto& entry : fs::directory_iterator(directory)) entries += entry.is_regular_file();
    EXPECT_EQ(entries, 0u);  // the probe is gone
    // /dev/null is written in place, never replaced by a regular file.
    write("/dev/null", smallCloud());
    EXPECT_TRUE(fs::is_character_file("/dev/null"));
    fs::remove_all(directory);
}

TEST(PlyRobustness, PartialNormalTriplesAreKeptAsTheyAre) {
    const std::string text =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nend_header\n0 0 0 0.25 0.5\n1 0 0 0.125 -1\n0 1 0 3 4\n";
    PlyData data = parseBytes(std::vector<uint8_t>(text.begin(), text.end()));
    EXPECT_FALSE(data.cloud.hasNormals());
    EXPECT_TRUE(data.metadata.partialNormals);
    ASSERT_FALSE(data.warnings.empty());
    EXPECT_NE(data.warnings.front().find("no nz"), std::string::npos);
    // The fill gives the cloud estimated normals; the file's nx, ny stay what they were.
    data.cloud.normals = RowMatrixX3f::Constant(3, 3, 0.577f);
    const std::vector<uint8_t> bytes = encode(data.cloud, data.metadata, Format::Ascii);
    const std::string written(bytes.begin(), bytes.end());
    EXPECT_EQ(written.find("property float nz"), std::string::npos);
    EXPECT_NE(written.find("0 0 0 0.25 0.5\n1 0 0 0.125 -1\n0 1 0 3 4\n"), std::string::npos) << written;
}

TEST(PlyRobustness, AsciiValuesBeyondATypeAreRoundedOrNamed) {
    const std::string tiny =
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty double z\n"
        "end_header\n1e-50 -1e-46 1e-400\n";
    const PlyData data = parseBytes(std::vector<uint8_t>(tiny.begin(), tiny.end()));
    EXPECT_EQ(data.cloud.positions(0, 0), 0.0f);
    EXPECT_LE(std::abs(data.cloud.positions(0, 1)), 1e-45f);
    const std::string huge =
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
        "end_header\n1e50 0 0\n";
    EXPECT_NE(message([&] {
                  parseBytes(std::vector<uint8_t>(huge.begin(), huge.end()));
              }).find("'1e50' is out of the range of float"),
              std::string::npos);
}

/// A header of `properties` vertex properties and as many empty elements.
std::vector<uint8_t> wideHeader(std::size_t properties) {
    std::string text = "ply\nformat binary_little_endian 1.0\nelement vertex 0\n";
    text += "property float x\nproperty float y\nproperty float z\n";
    for (std::size_t i = 0; i < properties; ++i) text += "property uchar p" + std::to_string(i) + "\n";
    for (std::size_t i = 0; i < properties; ++i) text += "element e" + std::to_string(i) + " 0\n";
    text += "end_header\n";
    return std::vector<uint8_t>(text.begin(), text.end());
}

double secondsToParse(std::size_t properties) {
    const std::vector<uint8_t> bytes = wideHeader(properties);
    const auto start = std::chrono::steady_clock::now();
    const PlyData data = parseBytes(bytes);
    EXPECT_EQ(data.metadata.vertexLayout.size(), properties + 3);
    const std::vector<uint8_t> written = encode(data.cloud, data.metadata, Format::BinaryLittleEndian);
    EXPECT_GT(written.size(), bytes.size() / 2);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

TEST(PlyRobustness, HeaderWorkIsLinearInItsLength) {
    // 8x the lines: a linear parser takes ~8x the time, a quadratic one ~64x. Each size's time
    // is the best of five runs, the two sizes taking turns (the first pair also warms up
    // allocations), so that a busy machine's pauses fall on both alike or on neither's best; a
    // generous 24x leaves room for the rest.
    double small = std::numeric_limits<double>::infinity(), large = small;
    for (int run = 0; run < 5; ++run) {
        small = std::min(small, secondsToParse(5000));
        large = std::min(large, secondsToParse(40000));
    }
    small = std::max(small, 1e-3);
    EXPECT_LT(large, 24.0 * small) << "5000 properties: " << small << " s, 40000: " << large << " s";
}

}  // namespace
}  // namespace mend::ply::testing
