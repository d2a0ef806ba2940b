// PLY files built byte by byte and the comparisons of what was read; shared by the PLY tests.
#pragma once

#include "mend/io/ply.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace mend::ply::testing {

inline std::string tempPath(const std::string& name) {
    return (std::filesystem::temp_directory_path() / ("mend_ply_test_" + name)).string();
}

inline void writeBytes(const std::string& path, const std::vector<uint8_t>& bytes) {
    std::ofstream file(path, std::ios::binary);
    file.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

inline std::vector<uint8_t> readBytes(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(file), {});
}

inline PlyData parseBytes(const std::vector<uint8_t>& bytes, const ReadOptions& options = {}) {
    return parse(bytes.data(), bytes.size(), options);
}

inline float floatFromBits(uint32_t bits) {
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

inline double richX(int row) { return 0.1 * row + 1e-12 * (row + 1); }  // not representable as float

/// A file with double coordinates, float normals, every scalar type (canonical names and
/// aliases), NaN payloads, an element before the vertices and faces after them.
inline std::vector<uint8_t> richFile(Format format, bool vertexList = false) {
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
inline T attributeValue(const PointCloud& cloud, const std::string& name, std::size_t row) {
    const Attribute* attribute = cloud.find(name);
    EXPECT_NE(attribute, nullptr) << name;
    if (!attribute) return T{};
    EXPECT_EQ(attribute->valueSize(), sizeof(T)) << name;
    return attribute->data<T>()[row];
}

/// Every vertex property as raw native bytes, keyed by property name, plus the layout.
inline std::vector<std::pair<std::string, std::vector<uint8_t>>> vertexColumns(const PlyData& data) {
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

inline void expectSameElements(const Metadata& a, const Metadata& b) {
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

}  // namespace mend::ply::testing
