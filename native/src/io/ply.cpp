// PLY reader and writer. The whole file is read into memory; binary elements without lists are
// decoded column by column with a strided copy, everything else row by row.
#include "mend/io/ply.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <list>
#include <memory>
#include <set>
#include <type_traits>

#include <tbb/parallel_for.h>

namespace mend::ply {

const char* formatName(Format format) {
    switch (format) {
        case Format::Ascii: return "ascii";
        case Format::BinaryLittleEndian: return "binary_little_endian";
        case Format::BinaryBigEndian: return "binary_big_endian";
    }
    return "unknown";
}

std::optional<Format> parseFormat(const std::string& name) {
    if (name == "ascii") return Format::Ascii;
    if (name == "binary_little_endian") return Format::BinaryLittleEndian;
    if (name == "binary_big_endian") return Format::BinaryBigEndian;
    return std::nullopt;
}

namespace {

// ---------------------------------------------------------------------------------------------
// Scalar helpers

template <typename T>
struct Tag {
    using type = T;
};

/// Calls f(Tag<T>{}) with the C++ type of a ScalarType, so loops are compiled per type.
template <typename F>
decltype(auto) dispatch(ScalarType type, F&& f) {
    switch (type) {
        case ScalarType::Int8: return f(Tag<int8_t>{});
        case ScalarType::UInt8: return f(Tag<uint8_t>{});
        case ScalarType::Int16: return f(Tag<int16_t>{});
        case ScalarType::UInt16: return f(Tag<uint16_t>{});
        case ScalarType::Int32: return f(Tag<int32_t>{});
        case ScalarType::UInt32: return f(Tag<uint32_t>{});
        case ScalarType::Float32: return f(Tag<float>{});
        case ScalarType::Float64: break;
    }
    return f(Tag<double>{});
}

bool isInteger(ScalarType type) { return type != ScalarType::Float32 && type != ScalarType::Float64; }

constexpr bool kNativeLittleEndian =
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    false;
#else
    true;
#endif

template <typename T>
T load(const uint8_t* at) {
    T value;
    std::memcpy(&value, at, sizeof(T));
    return value;
}

template <std::size_t N>
inline void copyBytes(const uint8_t* from, uint8_t* to, bool swap) {
    if (!swap) {
        std::memcpy(to, from, N);
        return;
    }
    for (std::size_t i = 0; i < N; ++i) to[i] = from[N - 1 - i];
}

inline void copyBytes(const uint8_t* from, uint8_t* to, std::size_t size, bool swap) {
    switch (size) {
        case 1: *to = *from; break;
        case 2: copyBytes<2>(from, to, swap); break;
        case 4: copyBytes<4>(from, to, swap); break;
        default: copyBytes<8>(from, to, swap); break;
    }
}

/// Converts between column types: integers are rounded and clamped, NaN becomes 0.
template <typename To, typename From>
To convertValue(From value) {
    if constexpr (std::is_same_v<To, From>) {
        return value;
    } else if constexpr (std::is_floating_point_v<To>) {
        return static_cast<To>(value);
    } else {
        const double v = static_cast<double>(value);
        if (std::isnan(v)) return To(0);
        const double low = static_cast<double>(std::numeric_limits<To>::lowest());
        const double high = static_cast<double>(std::numeric_limits<To>::max());
        return static_cast<To>(std::clamp(std::nearbyint(v), low, high));
    }
}

std::string quoted(const std::string& text) { return "'" + text + "'"; }

// ---------------------------------------------------------------------------------------------
// Header

struct HeaderElement {
    std::string name;
    uint64_t count = 0;
    std::vector<Property> properties;
};

struct Header {
    Format format = Format::Ascii;
    std::vector<std::string> comments;
    std::vector<std::string> objInfo;
    std::vector<HeaderElement> elements;
    std::size_t dataOffset = 0;  ///< first byte after end_header's newline
    std::size_t lines = 0;       ///< header lines (ascii data starts on line lines + 1)
};

[[noreturn]] void headerError(std::size_t line, const std::string& what) {
    throw ParseError("PLY header, line " + std::to_string(line) + ": " + what);
}

std::vector<std::string> splitWords(const std::string& line) {
    std::vector<std::string> words;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        std::size_t start = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
}

/// The text after a keyword and its separating blank ("comment  two spaces" keeps one).
std::string restAfterKeyword(const std::string& line, std::size_t keywordLength) {
    std::size_t start = line.find_first_not_of(" \t");
    start = (start == std::string::npos ? line.size() : start) + keywordLength;
    if (start < line.size() && (line[start] == ' ' || line[start] == '\t')) ++start;
    return start < line.size() ? line.substr(start) : std::string();
}

ScalarType headerType(const std::string& word, std::size_t line) {
    auto type = parseScalarType(word);
    if (!type) headerError(line, "unknown property type " + quoted(word));
    return *type;
}

Header parseHeader(const uint8_t* data, std::size_t size) {
    Header header;
    std::size_t pos = 0;
    std::size_t lineNumber = 0;
    bool sawFormat = false;
    auto nextLine = [&](std::string& line) {
        if (pos >= size) return false;
        const void* newline = std::memchr(data + pos, '\n', size - pos);
        std::size_t end = newline ? static_cast<const uint8_t*>(newline) - data : size;
        line.assign(reinterpret_cast<const char*>(data + pos), end - pos);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        pos = newline ? end + 1 : size;
        ++lineNumber;
        return true;
    };

    std::string line;
    if (!nextLine(line) || line != "ply")
        throw ParseError("not a PLY file: the first line must be 'ply'");
    while (true) {
        if (!nextLine(line)) headerError(lineNumber, "the header has no end_header line");
        const std::vector<std::string> words = splitWords(line);
        if (words.empty()) continue;
        const std::string& keyword = words[0];
        if (keyword == "end_header") {
            if (!sawFormat) headerError(lineNumber, "no format line before end_header");
            break;
        } else if (keyword == "format") {
            if (words.size() != 3) headerError(lineNumber, "expected 'format <encoding> 1.0'");
            auto format = parseFormat(words[1]);
            if (!format) headerError(lineNumber, "unknown format " + quoted(words[1]));
            header.format = *format;
            sawFormat = true;
        } else if (keyword == "comment") {
            header.comments.push_back(restAfterKeyword(line, 7));
        } else if (keyword == "obj_info") {
            header.objInfo.push_back(restAfterKeyword(line, 8));
        } else if (keyword == "element") {
            if (words.size() != 3) headerError(lineNumber, "expected 'element <name> <count>'");
            HeaderElement element;
            element.name = words[1];
            const std::string& count = words[2];
            if (!count.empty() && count[0] == '-')
                headerError(lineNumber, "element " + quoted(element.name) + " has a negative count");
            auto [end, error] = std::from_chars(count.data(), count.data() + count.size(), element.count);
            if (error == std::errc::result_out_of_range)
                headerError(lineNumber, "element " + quoted(element.name) + " count " + count + " is too large");
            if (error != std::errc() || end != count.data() + count.size())
                headerError(lineNumber, "element " + quoted(element.name) + " count " + quoted(count) +
                                            " is not a number");
            for (const HeaderElement& other : header.elements)
                if (other.name == element.name)
                    headerError(lineNumber, "element " + quoted(element.name) + " is declared twice");
            header.elements.push_back(std::move(element));
        } else if (keyword == "property") {
            if (header.elements.empty()) headerError(lineNumber, "property before any element");
            Property property;
            if (words.size() >= 2 && words[1] == "list") {
                if (words.size() != 5)
                    headerError(lineNumber, "expected 'property list <count type> <item type> <name>'");
                property.isList = true;
                property.countType = headerType(words[2], lineNumber);
                if (!isInteger(property.countType))
                    headerError(lineNumber, "list count type must be an integer type, not " + words[2]);
                property.type = headerType(words[3], lineNumber);
                property.name = words[4];
            } else {
                if (words.size() != 3) headerError(lineNumber, "expected 'property <type> <name>'");
                property.type = headerType(words[1], lineNumber);
                property.name = words[2];
            }
            HeaderElement& element = header.elements.back();
            for (const Property& other : element.properties)
                if (other.name == property.name)
                    headerError(lineNumber, "property " + quoted(property.name) + " appears twice in element " +
                                                quoted(element.name));
            element.properties.push_back(std::move(property));
        } else {
            headerError(lineNumber, "unknown keyword " + quoted(keyword));
        }
    }
    header.dataOffset = pos;
    header.lines = lineNumber;
    return header;
}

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
                                 std::to_string(size_) + " (" + std::to_string(element.count) +
                                 " rows of at least " + std::to_string(minRow) + " bytes declared from byte " +
                                 std::to_string(pos_) + ")");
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
                    throw ParseError(where(element, row, &property) + ": negative list count " +
                                     std::to_string(items) + " at byte " + std::to_string(pos_));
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
            if (error != std::errc() || stop != end) return false;
        } else {
            int64_t wide = 0;
            auto [stop, error] = std::from_chars(begin, end, wide);
            if (error != std::errc() || stop != end) {
                double real = 0;
                auto [realStop, realError] = std::from_chars(begin, end, real);
                if (realError != std::errc() || realStop != end || !std::isfinite(real) ||
                    real != std::floor(real) || std::fabs(real) > 9.0e15)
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
                if (!element.properties[i].isList) columns[i].values.reserve(count * scalarSize(element.properties[i].type));
            }
        uint8_t scratch[8];
        for (uint64_t row = 0; row < count; ++row) {
            for (std::size_t i = 0; i < element.properties.size(); ++i) {
                const Property& property = element.properties[i];
                Column& column = columns[i];
                if (!property.isList) {
                    readValue(element, row, property, property.type, keep ? append(column.values, property.type) : scratch);
                    continue;
                }
                readValue(element, row, property, property.countType, scratch);
                const int64_t items = dispatch(property.countType, [&](auto tag) {
                    return static_cast<int64_t>(load<typename decltype(tag)::type>(scratch));
                });
                if (items < 0)
                    throw ParseError(where(element, row, &property) + ": negative list count " +
                                     std::to_string(items) + " at line " + std::to_string(line_));
                if (static_cast<uint64_t>(items) > size_ - pos_)
                    throw ParseError(where(element, row, &property) + ": list of " + std::to_string(items) +
                                     " items at line " + std::to_string(line_) + " runs past the end of the file");
                for (int64_t item = 0; item < items; ++item)
                    readValue(element, row, property, property.type, keep ? append(column.values, property.type) : scratch);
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
            throw ParseError(where(element, row, &property) + ", line " + std::to_string(line_) + ": " +
                             quoted(token) + " is not a valid " + scalarName(type));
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
    const int normalColumns[3] = {propertyIndex(vertex, "nx"), propertyIndex(vertex, "ny"), propertyIndex(vertex, "nz")};
    for (int axis = 0; axis < 3; ++axis)
        if (coordinates[axis] < 0)
            throw ParseError(std::string("PLY element 'vertex' has no scalar property '") + "xyz"[axis] + "'");
    const bool hasNormals = normalColumns[0] >= 0 && normalColumns[1] >= 0 && normalColumns[2] >= 0;

    PointCloud& cloud = result.cloud;
    const auto count = static_cast<Eigen::Index>(vertex.count);
    cloud.positions.resize(count, 3);
    for (int axis = 0; axis < 3; ++axis)
        fillMatrixColumn(cloud.positions, axis, columns[coordinates[axis]], vertex.properties[coordinates[axis]].type);
    if (hasNormals) {
        cloud.normals.resize(count, 3);
        for (int axis = 0; axis < 3; ++axis)
            fillMatrixColumn(cloud.normals, axis, columns[normalColumns[axis]], vertex.properties[normalColumns[axis]].type);
    }

    for (std::size_t i = 0; i < vertex.properties.size(); ++i) {
        const Property& property = vertex.properties[i];
        if (property.isList) {
            metadata.vertexLists.emplace_back(property.name, std::move(columns[i]));
            continue;
        }
        const bool isCoordinate = std::find(std::begin(coordinates), std::end(coordinates), int(i)) != std::end(coordinates) ||
                                  (hasNormals && std::find(std::begin(normalColumns), std::end(normalColumns), int(i)) !=
                                                     std::end(normalColumns));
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

// ---------------------------------------------------------------------------------------------
// Writing

/// One vertex property as written: where its values come from and the type in the file.
struct OutputProperty {
    Property property;
    const uint8_t* base = nullptr;  ///< scalar source: value of row r at base + r * stride
    std::size_t stride = 0;
    ScalarType sourceType = ScalarType::Float32;
    const Column* list = nullptr;  ///< list source (rows beyond it are empty lists)
};

class Encoder {
  public:
    explicit Encoder(Format format) : format_(format), swap_((format == Format::BinaryBigEndian) == kNativeLittleEndian) {}

    std::vector<uint8_t>& bytes() { return out_; }

    void text(const std::string& line) { out_.insert(out_.end(), line.begin(), line.end()); }

    /// Appends one value of type From converted to the file's type To.
    template <typename To, typename From>
    void put(From value) {
        const To converted = convertValue<To>(value);
        if (format_ == Format::Ascii) {
            char buffer[64];
            std::to_chars_result result;
            if constexpr (sizeof(To) == 1) result = std::to_chars(buffer, buffer + sizeof buffer, static_cast<int>(converted));
            else result = std::to_chars(buffer, buffer + sizeof buffer, converted);
            out_.insert(out_.end(), buffer, result.ptr);
            out_.push_back(' ');
        } else {
            uint8_t raw[sizeof(To)];
            std::memcpy(raw, &converted, sizeof(To));
            const std::size_t at = out_.size();
            out_.resize(at + sizeof(To));
            copyBytes<sizeof(To)>(raw, out_.data() + at, swap_);
        }
    }

    /// Appends the value at `at` (of type `from`) converted to `to`.
    void putConverted(const uint8_t* at, ScalarType from, ScalarType to) {
        dispatch(from, [&](auto fromTag) {
            using From = typename decltype(fromTag)::type;
            const From value = load<From>(at);
            dispatch(to, [&](auto toTag) { put<typename decltype(toTag)::type>(value); });
        });
    }

    void endRow() {
        if (format_ == Format::Ascii && !out_.empty() && out_.back() == ' ') out_.back() = '\n';
    }

    bool swap() const { return swap_; }

  private:
    Format format_;
    bool swap_;
    std::vector<uint8_t> out_;
};

std::string propertyLine(const Property& property) {
    if (property.isList)
        return std::string("property list ") + scalarName(property.countType) + " " + scalarName(property.type) + " " +
               property.name + "\n";
    return std::string("property ") + scalarName(property.type) + " " + property.name + "\n";
}

std::string oneLine(std::string text) {
    std::replace(text.begin(), text.end(), '\n', ' ');
    std::replace(text.begin(), text.end(), '\r', ' ');
    return text;
}

void checkName(const std::string& name) {
    if (name.empty() || name.find_first_of(" \t\r\n") != std::string::npos)
        throw InputError("PLY names cannot be empty or contain whitespace: " + quoted(name));
}

/// The vertex properties to write, resolved against the cloud (see ply.h for the rules).
/// `storage` owns columns built on the way (coordinates merged from attribute and positions).
std::vector<OutputProperty> resolveVertexLayout(const PointCloud& cloud, const Metadata& metadata,
                                                std::list<std::vector<uint8_t>>& storage) {
    static const char* const kCoordinateNames[6] = {"x", "y", "z", "nx", "ny", "nz"};
    std::vector<Property> layout = metadata.vertexLayout;
    if (layout.empty())
        for (int i = 0; i < (cloud.hasNormals() ? 6 : 3); ++i) layout.push_back({kCoordinateNames[i], ScalarType::Float32, false, ScalarType::UInt8});

    const std::size_t rows = cloud.size();
    std::vector<OutputProperty> output;
    std::set<std::string> usedAttributes;
    bool written[6] = {false, false, false, false, false, false};

    auto coordinateSlot = [](const std::string& name) {
        for (int i = 0; i < 6; ++i)
            if (name == kCoordinateNames[i]) return i;
        return -1;
    };
    auto addCoordinate = [&](int slot, ScalarType layoutType) {
        const RowMatrixX3f& matrix = slot < 3 ? cloud.positions : cloud.normals;
        // No rows: data() is null and even "null + 1" is undefined behaviour (UBSan).
        const float* floats = matrix.rows() ? matrix.data() + slot % 3 : nullptr;
        const Attribute* attribute = cloud.find(kCoordinateNames[slot]);
        OutputProperty out;
        out.property.name = kCoordinateNames[slot];
        if (attribute && attribute->components == 1) {
            // Prefer the precise column, except rows where the float32 value moved on.
            usedAttributes.insert(attribute->name);
            std::vector<uint8_t>& merged = storage.emplace_back(attribute->bytes);
            dispatch(attribute->type, [&](auto tag) {
                using T = typename decltype(tag)::type;
                for (std::size_t row = 0; row < rows; ++row) {
                    const float current = floats[row * 3];
                    const T precise = load<T>(merged.data() + row * sizeof(T));
                    const float rounded = static_cast<float>(precise);
                    const bool same = std::memcmp(&rounded, &current, sizeof(float)) == 0 ||
                                      rounded == current || (std::isnan(rounded) && std::isnan(current));
                    if (!same) {
                        const T replacement = convertValue<T>(current);
                        std::memcpy(merged.data() + row * sizeof(T), &replacement, sizeof(T));
                    }
                }
            });
            out.property.type = attribute->type;
            out.base = merged.data();
            out.stride = attribute->valueSize();
            out.sourceType = attribute->type;
        } else {
            out.property.type = layoutType;
            out.base = reinterpret_cast<const uint8_t*>(floats);
            out.stride = 3 * sizeof(float);
            out.sourceType = ScalarType::Float32;
        }
        written[slot] = true;
        output.push_back(std::move(out));
    };
    auto addAttribute = [&](const Attribute& attribute) {
        usedAttributes.insert(attribute.name);
        for (int component = 0; component < attribute.components; ++component) {
            OutputProperty out;
            out.property.name = attribute.components == 1 ? attribute.name
                                                          : attribute.name + "_" + std::to_string(component);
            out.property.type = attribute.type;
            out.base = attribute.bytes.empty() ? nullptr
                                               : attribute.bytes.data() +
                                                     static_cast<std::size_t>(component) * attribute.valueSize();
            out.stride = attribute.rowSize();
            out.sourceType = attribute.type;
            output.push_back(std::move(out));
        }
    };

    for (const Property& property : layout) {
        if (property.isList) {
            for (const auto& [name, column] : metadata.vertexLists)
                if (name == property.name) {
                    OutputProperty out;
                    out.property = property;
                    out.list = &column;
                    output.push_back(std::move(out));
                }
            continue;
        }
        const int slot = coordinateSlot(property.name);
        if (slot >= 0 && (slot < 3 || cloud.hasNormals())) {
            if (!written[slot]) addCoordinate(slot, property.type);
            continue;
        }
        const Attribute* attribute = cloud.find(property.name);
        if (attribute && attribute->components == 1 && !usedAttributes.count(attribute->name)) addAttribute(*attribute);
        // else: the column's source is gone; leave it out
    }
    for (int slot = 0; slot < (cloud.hasNormals() ? 6 : 3); ++slot)
        if (!written[slot]) addCoordinate(slot, ScalarType::Float32);
    for (const Attribute& attribute : cloud.attributes)
        if (!usedAttributes.count(attribute.name)) addAttribute(attribute);

    std::set<std::string> names;
    for (const OutputProperty& out : output) {
        checkName(out.property.name);
        if (!names.insert(out.property.name).second)
            throw InputError("two vertex properties would be written as " + quoted(out.property.name));
    }
    return output;
}

template <std::size_t N>
void scatterRaw(const uint8_t* source, std::size_t stride, std::size_t count, uint8_t* target, std::size_t rowSize,
                bool swap) {
    for (std::size_t row = 0; row < count; ++row) copyBytes<N>(source + row * stride, target + row * rowSize, swap);
}

/// Writes one scalar column into a fixed-row binary buffer (conversion only when types differ).
void scatterColumn(const OutputProperty& out, std::size_t count, uint8_t* target, std::size_t rowSize, bool swap) {
    if (out.sourceType == out.property.type) {
        switch (scalarSize(out.sourceType)) {
            case 1: scatterRaw<1>(out.base, out.stride, count, target, rowSize, false); break;
            case 2: scatterRaw<2>(out.base, out.stride, count, target, rowSize, swap); break;
            case 4: scatterRaw<4>(out.base, out.stride, count, target, rowSize, swap); break;
            default: scatterRaw<8>(out.base, out.stride, count, target, rowSize, swap); break;
        }
        return;
    }
    dispatch(out.sourceType, [&](auto fromTag) {
        using From = typename decltype(fromTag)::type;
        dispatch(out.property.type, [&](auto toTag) {
            using To = typename decltype(toTag)::type;
            for (std::size_t row = 0; row < count; ++row) {
                const To value = convertValue<To>(load<From>(out.base + row * out.stride));
                uint8_t raw[sizeof(To)];
                std::memcpy(raw, &value, sizeof(To));
                copyBytes<sizeof(To)>(raw, target + row * rowSize, swap);
            }
        });
    });
}

void putList(Encoder& encoder, const Property& property, const Column* column, std::size_t row) {
    const bool present = column && row + 1 < column->listOffsets.size();
    const uint64_t items = present ? column->listSize(row) : 0;
    const double countMax = dispatch(property.countType, [](auto tag) {
        return static_cast<double>(std::numeric_limits<typename decltype(tag)::type>::max());
    });
    if (static_cast<double>(items) > countMax)
        throw InputError("list property " + quoted(property.name) + " has " + std::to_string(items) +
                         " items, more than its count type " + scalarName(property.countType) + " holds");
    dispatch(property.countType, [&](auto tag) { encoder.put<typename decltype(tag)::type>(items); });
    if (!present) return;
    const std::size_t itemSize = scalarSize(property.type);
    const uint8_t* at = column->values.data() + column->listOffsets[row] * itemSize;
    for (uint64_t item = 0; item < items; ++item, at += itemSize)
        encoder.putConverted(at, property.type, property.type);
}

void encodeVertices(Encoder& encoder, Format format, const std::vector<OutputProperty>& layout, std::size_t rows) {
    const bool fixed = std::none_of(layout.begin(), layout.end(), [](const OutputProperty& out) { return out.list; });
    if (fixed && format != Format::Ascii) {
        std::size_t rowSize = 0;
        for (const OutputProperty& out : layout) rowSize += scalarSize(out.property.type);
        std::vector<uint8_t>& bytes = encoder.bytes();
        const std::size_t start = bytes.size();
        bytes.resize(start + rows * rowSize);
        std::size_t offset = 0;
        for (const OutputProperty& out : layout) {
            scatterColumn(out, rows, bytes.data() + start + offset, rowSize, encoder.swap());
            offset += scalarSize(out.property.type);
        }
        return;
    }
    for (std::size_t row = 0; row < rows; ++row) {
        for (const OutputProperty& out : layout) {
            if (out.list) putList(encoder, out.property, out.list, row);
            else encoder.putConverted(out.base + row * out.stride, out.sourceType, out.property.type);
        }
        encoder.endRow();
    }
}

void encodeElement(Encoder& encoder, const Element& element) {
    if (element.columns.size() != element.properties.size())
        throw InputError("element " + quoted(element.name) + " has " + std::to_string(element.columns.size()) +
                         " columns for " + std::to_string(element.properties.size()) + " properties");
    for (std::size_t i = 0; i < element.properties.size(); ++i) {
        const Property& property = element.properties[i];
        const Column& column = element.columns[i];
        const bool complete = property.isList ? column.listOffsets.size() == element.count + 1 &&
                                                    column.listOffsets.back() * scalarSize(property.type) == column.values.size()
                                              : column.values.size() == element.count * scalarSize(property.type);
        if (!complete)
            throw InputError("element " + quoted(element.name) + " property " + quoted(property.name) +
                             " does not hold " + std::to_string(element.count) + " rows");
    }
    if (element.properties.empty()) return;  // rows of nothing: a huge count costs no time
    for (std::size_t row = 0; row < element.count; ++row) {
        for (std::size_t i = 0; i < element.properties.size(); ++i) {
            const Property& property = element.properties[i];
            if (property.isList) putList(encoder, property, &element.columns[i], row);
            else encoder.putConverted(element.columns[i].values.data() + row * scalarSize(property.type), property.type,
                                      property.type);
        }
        encoder.endRow();
    }
}

void writeFile(const std::string& path, const std::vector<uint8_t>& bytes) {
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (!file) throw WriteError("cannot create " + path + ": " + std::strerror(errno));
    const std::size_t written = std::fwrite(bytes.data(), 1, bytes.size(), file);
    const bool closed = std::fclose(file) == 0;
    if (written != bytes.size() || !closed) throw WriteError("cannot write " + path + ": " + std::strerror(errno));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Public entry points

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
        result.warnings = std::move(warnings);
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
    std::ifstream file(path, std::ios::binary | std::ios::ate);
    if (!file) throw InputError("cannot open " + path);
    const std::streamoff size = file.tellg();
    if (size < 0) throw InputError("cannot read " + path);
    // Uninitialised buffer: zero-filling tens of megabytes only to overwrite them costs time.
    std::unique_ptr<uint8_t[]> bytes(new uint8_t[static_cast<std::size_t>(size) + 1]);
    file.seekg(0);
    if (size > 0 && !file.read(reinterpret_cast<char*>(bytes.get()), size)) throw InputError("cannot read " + path);
    try {
        return parse(bytes.get(), static_cast<std::size_t>(size), options);
    } catch (const ParseError& error) {
        throw ParseError(path + ": " + error.what());
    }
}

std::vector<uint8_t> encode(const PointCloud& cloud, const Metadata& metadata, Format format) {
    cloud.validate();
    std::list<std::vector<uint8_t>> storage;
    const std::vector<OutputProperty> layout = resolveVertexLayout(cloud, metadata, storage);

    Encoder encoder(format);
    std::string header = std::string("ply\nformat ") + formatName(format) + " 1.0\n";
    for (const std::string& comment : metadata.comments) header += "comment " + oneLine(comment) + "\n";
    for (const std::string& info : metadata.objInfo) header += "obj_info " + oneLine(info) + "\n";
    const std::size_t vertexAt = std::min(metadata.vertexElementIndex, metadata.otherElements.size());
    auto vertexHeader = [&] {
        header += "element vertex " + std::to_string(cloud.size()) + "\n";
        for (const OutputProperty& out : layout) header += propertyLine(out.property);
    };
    for (std::size_t i = 0; i < metadata.otherElements.size(); ++i) {
        if (i == vertexAt) vertexHeader();
        const Element& element = metadata.otherElements[i];
        checkName(element.name);
        if (element.name == "vertex") throw InputError("a second 'vertex' element cannot be written");
        header += "element " + element.name + " " + std::to_string(element.count) + "\n";
        for (const Property& property : element.properties) {
            checkName(property.name);
            header += propertyLine(property);
        }
    }
    if (vertexAt == metadata.otherElements.size()) vertexHeader();
    header += "end_header\n";
    encoder.text(header);

    for (std::size_t i = 0; i <= metadata.otherElements.size(); ++i) {
        if (i == vertexAt) encodeVertices(encoder, format, layout, cloud.size());
        if (i < metadata.otherElements.size()) encodeElement(encoder, metadata.otherElements[i]);
    }
    return std::move(encoder.bytes());
}

void write(const std::string& path, const PointCloud& cloud, const Metadata& metadata, Format format) {
    writeFile(path, encode(cloud, metadata, format));
}

void write(const std::string& path, const PlyData& data) {
    write(path, data.cloud, data.metadata, data.metadata.format);
}

void write(const std::string& path, const PointCloud& cloud, Format format) {
    write(path, cloud, Metadata{}, format);
}

}  // namespace mend::ply
