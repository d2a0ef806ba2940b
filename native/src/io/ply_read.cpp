// PLY reader: the whole file is read into memory; binary elements without lists are decoded
// column by column with a strided copy, everything else row by row.
#include "mend/io/ply.h"

#include "ply_header.h"
#include "ply_values.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>

#include <tbb/parallel_for.h>

namespace mend::ply {
namespace {

using namespace detail;

// ---------------------------------------------------------------------------------------------
// Body decoding

std::string where(const HeaderElement& element, uint64_t row, const Property* property) {
    std::string text = "PLY element " + quoted(element.name) + ", row " + std::to_string(row);
    if (property) text += ", property " + quoted(property->name);
    return text;
}

/// Minimum bytes of one row (lists empty) in binary.
std::size_t minimumRowBytes(const HeaderElement& element) {
    std::size_t bytes = 0;
    for (const Property& property : element.properties)
        bytes += scalarSize(property.isList ? property.countType : property.type);
    return bytes;
}

bool hasLists(const HeaderElement& element) {
    return std::any_of(element.properties.begin(), element.properties.end(),
                       [](const Property& property) { return property.isList; });
}

/// One empty column per property; list columns start with their first offset (0).
std::vector<Column> emptyColumns(const HeaderElement& element) {
    std::vector<Column> columns(element.properties.size());
    for (std::size_t i = 0; i < columns.size(); ++i)
        if (element.properties[i].isList) columns[i].listOffsets.assign(1, 0);
    return columns;
}

template <std::size_t N>
void gatherColumn(const uint8_t* source, std::size_t stride, std::size_t count, uint8_t* target, bool swap) {
    for (std::size_t row = 0; row < count; ++row) copyBytes<N>(source + row * stride, target + row * N, swap);
}

class BinaryDecoder {
  public:
    BinaryDecoder(const uint8_t* data, std::size_t size, std::size_t pos, bool swap)
        : data_(data), size_(size), pos_(pos), swap_(swap) {}

    std::size_t position() const { return pos_; }

    std::vector<Column> decode(const HeaderElement& element, bool keep) {
        const std::size_t minRow = minimumRowBytes(element);
        const std::size_t remaining = size_ - pos_;
        if (minRow == 0 || element.count == 0) return emptyColumns(element);
        if (element.count > remaining / minRow) {
            // The header promises more than the file holds: say where the data runs out.
            if (hasLists(element))
                throw ParseError(where(element, remaining / minRow, nullptr) + ": file truncated at byte " +
                                 std::to_string(size_) + " (" + std::to_string(element.count) + " rows of at least " +
                                 std::to_string(minRow) + " bytes declared from byte " + std::to_string(pos_) + ")");
            const uint64_t row = remaining / minRow;
            std::size_t within = remaining % minRow;
            const Property* property = &element.properties.front();
            for (const Property& candidate : element.properties) {
                property = &candidate;
                if (within < scalarSize(candidate.type)) break;
                within -= scalarSize(candidate.type);
            }
            throw ParseError(where(element, row, property) + ": file truncated at byte " + std::to_string(size_) +
                             " (" + std::to_string(element.count) + " rows of " + std::to_string(minRow) +
                             " bytes declared from byte " + std::to_string(pos_) + ")");
        }
        return hasLists(element) ? decodeRows(element, keep) : decodeFixed(element, keep, minRow);
    }

  private:
    std::vector<Column> decodeFixed(const HeaderElement& element, bool keep, std::size_t rowSize) {
        std::vector<Column> columns(element.properties.size());
        const std::size_t count = element.count;
        if (keep) {
            std::vector<std::size_t> offsets(element.properties.size(), 0);
            for (std::size_t i = 1; i < offsets.size(); ++i)
                offsets[i] = offsets[i - 1] + scalarSize(element.properties[i - 1].type);
            // Columns are independent: gather them in parallel (the copy is memory bound).
            tbb::parallel_for(std::size_t(0), element.properties.size(), [&](std::size_t i) {
                const std::size_t valueSize = scalarSize(element.properties[i].type);
                std::vector<uint8_t>& values = columns[i].values;
                values.resize(count * valueSize);
                const uint8_t* source = data_ + pos_ + offsets[i];
                switch (valueSize) {
                    case 1: gatherColumn<1>(source, rowSize, count, values.data(), false); break;
                    case 2: gatherColumn<2>(source, rowSize, count, values.data(), swap_); break;
                    case 4: gatherColumn<4>(source, rowSize, count, values.data(), swap_); break;
                    default: gatherColumn<8>(source, rowSize, count, values.data(), swap_); break;
                }
            });
        }
        pos_ += count * rowSize;
        return columns;
    }

    [[noreturn]] void truncated(const HeaderElement& element, uint64_t row, const Property& property,
                                std::size_t need) {
        throw ParseError(where(element, row, &property) + ": needs " + std::to_string(need) + " bytes at byte " +
                         std::to_string(pos_) + " but the file ends at byte " + std::to_string(size_));
    }

    std::vector<Column> decodeRows(const HeaderElement& element, bool keep) {
        std::vector<Column> columns = emptyColumns(element);
        const std::size_t count = element.count;  // bounded by the file size (checked by decode)
        if (keep) {
            for (std::size_t i = 0; i < element.properties.size(); ++i) {
                const Property& property = element.properties[i];
                if (property.isList) {
                    columns[i].listOffsets.reserve(count + 1);
                } else {
                    columns[i].values.reserve(count * scalarSize(property.type));
                }
            }
        }
        for (uint64_t row = 0; row < count; ++row) {
            for (std::size_t i = 0; i < element.properties.size(); ++i) {
                const Property& property = element.properties[i];
                Column& column = columns[i];
                if (!property.isList) {
                    const std::size_t valueSize = scalarSize(property.type);
                    if (size_ - pos_ < valueSize) truncated(element, row, property, valueSize);
                    if (keep) appendValue(column.values, valueSize);
                    pos_ += valueSize;
                    continue;
                }
                const std::size_t countSize = scalarSize(property.countType);
                if (size_ - pos_ < countSize) truncated(element, row, property, countSize);
                uint8_t native[8];
                copyBytes(data_ + pos_, native, countSize, swap_);
                const int64_t items = dispatch(property.countType, [&](auto tag) {
                    return static_cast<int64_t>(load<typename decltype(tag)::type>(native));
                });
                if (items < 0)
                    throw ParseError(where(element, row, &property) + ": negative list count " + std::to_string(items) +
                                     " at byte " + std::to_string(pos_));
                pos_ += countSize;
                const std::size_t itemSize = scalarSize(property.type);
                if (static_cast<uint64_t>(items) > (size_ - pos_) / itemSize)
                    truncated(element, row, property, static_cast<std::size_t>(items) * itemSize);
                if (keep) {
                    for (int64_t item = 0; item < items; ++item) {
                        appendValue(column.values, itemSize);
                        pos_ += itemSize;
                    }
                    column.listOffsets.push_back(column.listOffsets.back() + static_cast<uint64_t>(items));
                } else {
                    pos_ += static_cast<std::size_t>(items) * itemSize;
                }
            }
        }
        return columns;
    }

    void appendValue(std::vector<uint8_t>& values, std::size_t valueSize) {
        const std::size_t at = values.size();
        values.resize(at + valueSize);
        copyBytes(data_ + pos_, values.data() + at, valueSize, swap_);
    }

    const uint8_t* data_;
    std::size_t size_;
    std::size_t pos_;
    bool swap_;
};

/// Parses an ascii number into the native bytes of `type`. Integers must be integral and in
/// range (a float token such as "255.0" is accepted when it is).
bool parseAsciiValue(const char* begin, const char* end, ScalarType type, uint8_t* out) {
    if (begin < end && *begin == '+') ++begin;
    return dispatch(type, [&](auto tag) {
        using T = typename decltype(tag)::type;
        T value{};
        if constexpr (std::is_floating_point_v<T>) {
            auto [stop, error] = std::from_chars(begin, end, value);
            if (error == std::errc::result_out_of_range && stop == end) {
                // Below the type's smallest value (1e-50 in a float): rounded to the nearest
                // float, a subnormal or zero, as strtof does. Beyond its largest: refused.
                const double wide = std::strtod(std::string(begin, end).c_str(), nullptr);
                if (!(std::fabs(wide) <= static_cast<double>(std::numeric_limits<T>::max()))) return false;
                value = static_cast<T>(wide);
            } else if (error != std::errc() || stop != end) {
                return false;
            }
        } else {
            int64_t wide = 0;
            auto [stop, error] = std::from_chars(begin, end, wide);
            if (error != std::errc() || stop != end) {
                double real = 0;
                auto [realStop, realError] = std::from_chars(begin, end, real);
                if (realError != std::errc() || realStop != end || !std::isfinite(real) || real != std::floor(real) ||
                    std::fabs(real) > 9.0e15)
                    return false;
                wide = static_cast<int64_t>(real);
            }
            if (wide < static_cast<int64_t>(std::numeric_limits<T>::lowest()) ||
                wide > static_cast<int64_t>(std::numeric_limits<T>::max()))
                return false;
            value = static_cast<T>(wide);
        }
        std::memcpy(out, &value, sizeof(T));
        return true;
    });
}

class AsciiDecoder {
  public:
    AsciiDecoder(const uint8_t* data, std::size_t size, std::size_t pos, std::size_t line)
        : text_(reinterpret_cast<const char*>(data)), size_(size), pos_(pos), line_(line) {}

    std::vector<Column> decode(const HeaderElement& element, bool keep) {
        std::vector<Column> columns = emptyColumns(element);
        const std::size_t tokensPerRow = element.properties.size();
        if (tokensPerRow == 0 || element.count == 0) return columns;
        const std::size_t remaining = size_ - pos_;
        // Every value takes at least one character and a separator; check before reserving.
        if (element.count > (remaining + 1) / (2 * tokensPerRow))
            throw ParseError(where(element, (remaining + 1) / (2 * tokensPerRow), nullptr) +
                             ": file ends too early, at line " + std::to_string(countLinesToEnd()) + " (" +
                             std::to_string(element.count) + " rows declared)");
        const std::size_t count = element.count;
        if (keep)
            for (std::size_t i = 0; i < element.properties.size(); ++i) {
                if (!element.properties[i].isList)
                    columns[i].values.reserve(count * scalarSize(element.properties[i].type));
            }
        uint8_t scratch[8];
        for (uint64_t row = 0; row < count; ++row) {
            for (std::size_t i = 0; i < element.properties.size(); ++i) {
                const Property& property = element.properties[i];
                Column& column = columns[i];
                if (!property.isList) {
                    readValue(element, row, property, property.type,
                              keep ? append(column.values, property.type) : scratch);
                    continue;
                }
                readValue(element, row, property, property.countType, scratch);
                const int64_t items = dispatch(property.countType, [&](auto tag) {
                    return static_cast<int64_t>(load<typename decltype(tag)::type>(scratch));
                });
                if (items < 0)
                    throw ParseError(where(element, row, &property) + ": negative list count " + std::to_string(items) +
                                     " at line " + std::to_string(line_));
                if (static_cast<uint64_t>(items) > size_ - pos_)
                    throw ParseError(where(element, row, &property) + ": list of " + std::to_string(items) +
                                     " items at line " + std::to_string(line_) + " runs past the end of the file");
                for (int64_t item = 0; item < items; ++item)
                    readValue(element, row, property, property.type,
                              keep ? append(column.values, property.type) : scratch);
                if (keep) column.listOffsets.push_back(column.listOffsets.back() + static_cast<uint64_t>(items));
            }
        }
        return columns;
    }

    /// True when only whitespace remains.
    bool atEnd() {
        skipBlanks();
        return pos_ >= size_;
    }

  private:
    static uint8_t* append(std::vector<uint8_t>& values, ScalarType type) {
        const std::size_t at = values.size();
        values.resize(at + scalarSize(type));
        return values.data() + at;
    }

    void skipBlanks() {
        while (pos_ < size_) {
            const char c = text_[pos_];
            if (c == '\n') ++line_;
            else if (c != ' ' && c != '\t' && c != '\r' && c != '\f' && c != '\v') break;
            ++pos_;
        }
    }

    std::size_t countLinesToEnd() const {
        return line_ + static_cast<std::size_t>(std::count(text_ + pos_, text_ + size_, '\n'));
    }

    void readValue(const HeaderElement& element, uint64_t row, const Property& property, ScalarType type,
                   uint8_t* out) {
        skipBlanks();
        if (pos_ >= size_)
            throw ParseError(where(element, row, &property) + ": file ends at line " + std::to_string(line_) +
                             " before this value");
        const std::size_t start = pos_;
        while (pos_ < size_) {
            const char c = text_[pos_];
            if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v') break;
            ++pos_;
        }
        if (!parseAsciiValue(text_ + start, text_ + pos_, type, out)) {
            std::string token(text_ + start, std::min<std::size_t>(pos_ - start, 40));
            double wide = 0;
            const auto [stop, error] = std::from_chars(text_ + start, text_ + pos_, wide);
            const bool number =
                stop == text_ + pos_ && (error == std::errc() || error == std::errc::result_out_of_range);
            throw ParseError(where(element, row, &property) + ", line " + std::to_string(line_) + ": " + quoted(token) +
                             (number ? " is out of the range of " : " is not a valid ") + scalarName(type));
        }
    }

    const char* text_;
    std::size_t size_;
    std::size_t pos_;
    std::size_t line_;
};

// ---------------------------------------------------------------------------------------------
// Columns <-> point cloud

int propertyIndex(const HeaderElement& element, const char* name) {
    for (std::size_t i = 0; i < element.properties.size(); ++i)
        if (element.properties[i].name == name && !element.properties[i].isList) return static_cast<int>(i);
    return -1;
}

void fillMatrixColumn(RowMatrixX3f& matrix, int column, const Column& source, ScalarType type) {
    if (matrix.rows() == 0) return;  // data() is null: even "null + column" is undefined (UBSan)
    dispatch(type, [&](auto tag) {
        using T = typename decltype(tag)::type;
        const uint8_t* values = source.values.data();
        float* target = matrix.data() + column;
        const Eigen::Index rows = matrix.rows();
        for (Eigen::Index row = 0; row < rows; ++row)
            target[row * 3] = static_cast<float>(load<T>(values + static_cast<std::size_t>(row) * sizeof(T)));
    });
}

PlyData assemble(const Header& header, std::vector<std::vector<Column>>&& decoded, const ReadOptions& options) {
    PlyData result;
    Metadata& metadata = result.metadata;
    metadata.format = header.format;
    metadata.comments = header.comments;
    metadata.objInfo = header.objInfo;

    int vertexIndex = -1;
    for (std::size_t i = 0; i < header.elements.size(); ++i)
        if (header.elements[i].name == "vertex") vertexIndex = static_cast<int>(i);
    if (vertexIndex < 0) throw ParseError("PLY file has no 'vertex' element");
    metadata.vertexElementIndex = static_cast<std::size_t>(vertexIndex);

    for (std::size_t i = 0; i < header.elements.size(); ++i) {
        if (static_cast<int>(i) == vertexIndex || !options.keepOtherElements) continue;
        Element element;
        element.name = header.elements[i].name;
        element.count = static_cast<std::size_t>(header.elements[i].count);
        element.properties = header.elements[i].properties;
        element.columns = std::move(decoded[i]);
        metadata.otherElements.push_back(std::move(element));
    }

    const HeaderElement& vertex = header.elements[static_cast<std::size_t>(vertexIndex)];
    std::vector<Column>& columns = decoded[static_cast<std::size_t>(vertexIndex)];
    metadata.vertexLayout = vertex.properties;
    metadata.vertexCount = static_cast<std::size_t>(vertex.count);

    const int coordinates[3] = {propertyIndex(vertex, "x"), propertyIndex(vertex, "y"), propertyIndex(vertex, "z")};
    const int normalColumns[3] = {propertyIndex(vertex, "nx"), propertyIndex(vertex, "ny"),
                                  propertyIndex(vertex, "nz")};
    for (int axis = 0; axis < 3; ++axis)
        if (coordinates[axis] < 0)
            throw ParseError(std::string("PLY element 'vertex' has no scalar property '") + "xyz"[axis] + "'");
    const bool hasNormals = normalColumns[0] >= 0 && normalColumns[1] >= 0 && normalColumns[2] >= 0;
    const int normalNames = (normalColumns[0] >= 0) + (normalColumns[1] >= 0) + (normalColumns[2] >= 0);
    if (normalNames > 0 && !hasNormals) {
        metadata.partialNormals = true;
        std::string present, missing;
        for (int axis = 0; axis < 3; ++axis) {
            std::string& list = normalColumns[axis] >= 0 ? present : missing;
            list += std::string(list.empty() ? "" : ", ") + "n" + "xyz"[axis];
        }
        result.warnings.push_back("the vertex element has " + present + " but no " + missing +
                                  ": these are not used as normals (normals are estimated where needed) and are "
                                  "kept unchanged as plain properties");
    }

    PointCloud& cloud = result.cloud;
    const auto count = static_cast<Eigen::Index>(vertex.count);
    cloud.positions.resize(count, 3);
    for (int axis = 0; axis < 3; ++axis)
        fillMatrixColumn(cloud.positions, axis, columns[coordinates[axis]], vertex.properties[coordinates[axis]].type);
    if (hasNormals) {
        cloud.normals.resize(count, 3);
        for (int axis = 0; axis < 3; ++axis)
            fillMatrixColumn(cloud.normals, axis, columns[normalColumns[axis]],
                             vertex.properties[normalColumns[axis]].type);
    }

    for (std::size_t i = 0; i < vertex.properties.size(); ++i) {
        const Property& property = vertex.properties[i];
        if (property.isList) {
            metadata.vertexLists.emplace_back(property.name, std::move(columns[i]));
            continue;
        }
        const bool isCoordinate =
            std::find(std::begin(coordinates), std::end(coordinates), int(i)) != std::end(coordinates) ||
            (hasNormals &&
             std::find(std::begin(normalColumns), std::end(normalColumns), int(i)) != std::end(normalColumns));
        // A float32 coordinate lives on exactly in positions/normals; anything else is kept too.
        if (isCoordinate && property.type == ScalarType::Float32) continue;
        Attribute attribute;
        attribute.name = property.name;
        attribute.type = property.type;
        attribute.components = 1;
        attribute.bytes = std::move(columns[i].values);
        cloud.attributes.push_back(std::move(attribute));
    }
    return result;
}

}  // namespace

PlyData parse(const uint8_t* data, std::size_t size, const ReadOptions& options) {
    try {
        const Header header = parseHeader(data, size);
        std::vector<std::vector<Column>> decoded;
        decoded.reserve(header.elements.size());
        std::vector<std::string> warnings;
        if (header.format == Format::Ascii) {
            AsciiDecoder decoder(data, size, header.dataOffset, header.lines + 1);
            for (const HeaderElement& element : header.elements)
                decoded.push_back(decoder.decode(element, options.keepOtherElements || element.name == "vertex"));
            if (!decoder.atEnd()) warnings.push_back("text after the last element was ignored");
        } else {
            const bool swap = (header.format == Format::BinaryBigEndian) == kNativeLittleEndian;
            BinaryDecoder decoder(data, size, header.dataOffset, swap);
            for (const HeaderElement& element : header.elements)
                decoded.push_back(decoder.decode(element, options.keepOtherElements || element.name == "vertex"));
            if (decoder.position() < size)
                warnings.push_back(std::to_string(size - decoder.position()) +
                                   " bytes after the last element were ignored");
        }
        PlyData result = assemble(header, std::move(decoded), options);
        result.warnings.insert(result.warnings.end(), warnings.begin(), warnings.end());
        return result;
    } catch (const ParseError&) {
        throw;
    } catch (const std::bad_alloc&) {
        throw ParseError("PLY file too large for memory");
    } catch (const std::length_error&) {
        throw ParseError("PLY file too large for memory");
    }
}

PlyData read(const std::string& path, const ReadOptions& options) {
    const io::FileBytes file = io::readFile(path);
    try {
        return parse(file.data.get(), file.size, options);
    } catch (const ParseError& error) {
        throw ParseError(path + ": " + error.what());
    }
}

}  // namespace mend::ply
