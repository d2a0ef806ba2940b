// PLY writer: the header from the metadata and the cloud, then the elements in file order.
#include "mend/io/ply.h"

#include "ply_values.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <list>
#include <unordered_map>
#include <unordered_set>

namespace mend::ply {
namespace {

using namespace detail;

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
    explicit Encoder(Format format)
        : format_(format), swap_((format == Format::BinaryBigEndian) == kNativeLittleEndian) {}

    std::vector<uint8_t>& bytes() { return out_; }

    void text(const std::string& line) { out_.insert(out_.end(), line.begin(), line.end()); }

    /// Appends one value of type From converted to the file's type To.
    template <typename To, typename From>
    void put(From value) {
        const To converted = convertValue<To>(value);
        if (format_ == Format::Ascii) {
            char buffer[64];
            std::to_chars_result result;
            if constexpr (sizeof(To) == 1)
                result = std::to_chars(buffer, buffer + sizeof buffer, static_cast<int>(converted));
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

constexpr const char* kCoordinateNames[6] = {"x", "y", "z", "nx", "ny", "nz"};

/// The vertex properties to write, resolved against the cloud (see ply.h for the rules).
/// `storage` owns columns built on the way (coordinates merged from attribute and positions).
class VertexLayout {
  public:
    VertexLayout(const PointCloud& cloud, std::list<std::vector<uint8_t>>& storage) : cloud_(cloud), storage_(storage) {
        for (const Attribute& attribute : cloud.attributes) byName_.emplace(attribute.name, &attribute);
    }

    std::vector<OutputProperty> resolve(const Metadata& metadata);

  private:
    static int coordinateSlot(const std::string& name) {
        for (int i = 0; i < 6; ++i)
            if (name == kCoordinateNames[i]) return i;
        return -1;
    }
    void addCoordinate(int slot, ScalarType layoutType);
    void addAttribute(const Attribute& attribute);
    const Attribute* find(const std::string& name) const {
        const auto found = byName_.find(name);
        return found == byName_.end() ? nullptr : found->second;
    }

    const PointCloud& cloud_;
    std::list<std::vector<uint8_t>>& storage_;
    std::vector<OutputProperty> output_;
    std::unordered_map<std::string, const Attribute*> byName_;  ///< the cloud's attributes (linear lookups)
    std::unordered_set<std::string> usedAttributes_;
    bool written_[6] = {false, false, false, false, false, false};
};

/// A coordinate column: its precise attribute (a PLY's double x, say) where there is one,
/// except rows where the float32 value moved on; else the positions or normals themselves.
void VertexLayout::addCoordinate(int slot, ScalarType layoutType) {
    const std::size_t rows = cloud_.size();
    const RowMatrixX3f& matrix = slot < 3 ? cloud_.positions : cloud_.normals;
    // No rows: data() is null and even "null + 1" is undefined behaviour (UBSan).
    const float* floats = matrix.rows() ? matrix.data() + slot % 3 : nullptr;
    const Attribute* attribute = find(kCoordinateNames[slot]);
    OutputProperty out;
    out.property.name = kCoordinateNames[slot];
    if (attribute && attribute->components == 1) {
        usedAttributes_.insert(attribute->name);
        std::vector<uint8_t>& merged = storage_.emplace_back(attribute->bytes);
        dispatch(attribute->type, [&](auto tag) {
            using T = typename decltype(tag)::type;
            for (std::size_t row = 0; row < rows; ++row) {
                const float current = floats[row * 3];
                const T precise = load<T>(merged.data() + row * sizeof(T));
                const float rounded = static_cast<float>(precise);
                const bool same = std::memcmp(&rounded, &current, sizeof(float)) == 0 || rounded == current ||
                                  (std::isnan(rounded) && std::isnan(current));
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
    written_[slot] = true;
    output_.push_back(std::move(out));
}

/// An attribute's columns: one, or name_0 .. name_{c-1} for c components.
void VertexLayout::addAttribute(const Attribute& attribute) {
    usedAttributes_.insert(attribute.name);
    for (int component = 0; component < attribute.components; ++component) {
        OutputProperty out;
        out.property.name =
            attribute.components == 1 ? attribute.name : attribute.name + "_" + std::to_string(component);
        out.property.type = attribute.type;
        out.base = attribute.bytes.empty()
                       ? nullptr
                       : attribute.bytes.data() + static_cast<std::size_t>(component) * attribute.valueSize();
        out.stride = attribute.rowSize();
        out.sourceType = attribute.type;
        output_.push_back(std::move(out));
    }
}

std::vector<OutputProperty> VertexLayout::resolve(const Metadata& metadata) {
    // A file whose normal triple was incomplete keeps its nx/ny/nz as plain columns; normals the
    // cloud got since (estimated) would clash with them and are not written.
    const bool clash = metadata.partialNormals && (find("nx") || find("ny") || find("nz"));
    const bool normals = cloud_.hasNormals() && !clash;
    const int coordinates = normals ? 6 : 3;
    std::vector<Property> layout = metadata.vertexLayout;
    if (layout.empty())
        for (int i = 0; i < coordinates; ++i)
            layout.push_back({kCoordinateNames[i], ScalarType::Float32, false, ScalarType::UInt8});
    std::unordered_map<std::string, const Column*> lists;
    for (const auto& [name, column] : metadata.vertexLists) lists.emplace(name, &column);
    for (const Property& property : layout) {
        if (property.isList) {
            if (const auto found = lists.find(property.name); found != lists.end()) {
                OutputProperty out;
                out.property = property;
                out.list = found->second;
                output_.push_back(std::move(out));
            }
            continue;
        }
        const int slot = coordinateSlot(property.name);
        if (slot >= 0 && (slot < 3 || normals)) {
            if (!written_[slot]) addCoordinate(slot, property.type);
            continue;
        }
        const Attribute* attribute = find(property.name);
        if (attribute && attribute->components == 1 && !usedAttributes_.count(attribute->name))
            addAttribute(*attribute);
        // else: the column's source is gone; leave it out
    }
    for (int slot = 0; slot < coordinates; ++slot)
        if (!written_[slot]) addCoordinate(slot, ScalarType::Float32);
    for (const Attribute& attribute : cloud_.attributes)
        if (!usedAttributes_.count(attribute.name)) addAttribute(attribute);
    std::unordered_set<std::string> names;
    for (const OutputProperty& out : output_) {
        checkName(out.property.name);
        if (!names.insert(out.property.name).second)
            throw InputError("two vertex properties would be written as " + quoted(out.property.name));
    }
    return std::move(output_);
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
        const bool complete = property.isList
                                  ? column.listOffsets.size() == element.count + 1 &&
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
            else
                encoder.putConverted(element.columns[i].values.data() + row * scalarSize(property.type), property.type,
                                     property.type);
        }
        encoder.endRow();
    }
}

}  // namespace

std::vector<uint8_t> encode(const PointCloud& cloud, const Metadata& metadata, Format format) {
    cloud.validate();
    std::list<std::vector<uint8_t>> storage;
    const std::vector<OutputProperty> layout = VertexLayout(cloud, storage).resolve(metadata);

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
    const std::vector<uint8_t> bytes = encode(cloud, metadata, format);
    io::writeFileAtomically(path, bytes.data(), bytes.size());
}

void write(const std::string& path, const PlyData& data) {
    write(path, data.cloud, data.metadata, data.metadata.format);
}

void write(const std::string& path, const PointCloud& cloud, Format format) { write(path, cloud, Metadata{}, format); }

}  // namespace mend::ply
