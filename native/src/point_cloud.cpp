// Scalar types, attribute columns and the point-cloud invariant.
#include "mend/point_cloud.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <unordered_set>

namespace mend {

std::size_t scalarSize(ScalarType type) {
    switch (type) {
        case ScalarType::Int8:
        case ScalarType::UInt8: return 1;
        case ScalarType::Int16:
        case ScalarType::UInt16: return 2;
        case ScalarType::Int32:
        case ScalarType::UInt32:
        case ScalarType::Float32: return 4;
        case ScalarType::Float64: return 8;
    }
    return 0;
}

const char* scalarName(ScalarType type) {
    switch (type) {
        case ScalarType::Int8: return "char";
        case ScalarType::UInt8: return "uchar";
        case ScalarType::Int16: return "short";
        case ScalarType::UInt16: return "ushort";
        case ScalarType::Int32: return "int";
        case ScalarType::UInt32: return "uint";
        case ScalarType::Float32: return "float";
        case ScalarType::Float64: return "double";
    }
    return "unknown";
}

std::optional<ScalarType> parseScalarType(const std::string& name) {
    struct Alias {
        const char* name;
        ScalarType type;
    };
    static const Alias kAliases[] = {
        {"char", ScalarType::Int8},       {"int8", ScalarType::Int8},       {"uchar", ScalarType::UInt8},
        {"uint8", ScalarType::UInt8},     {"short", ScalarType::Int16},     {"int16", ScalarType::Int16},
        {"ushort", ScalarType::UInt16},   {"uint16", ScalarType::UInt16},   {"int", ScalarType::Int32},
        {"int32", ScalarType::Int32},     {"uint", ScalarType::UInt32},     {"uint32", ScalarType::UInt32},
        {"float", ScalarType::Float32},   {"float32", ScalarType::Float32}, {"double", ScalarType::Float64},
        {"float64", ScalarType::Float64},
    };
    for (const Alias& alias : kAliases)
        if (name == alias.name) return alias.type;
    return std::nullopt;
}

Attribute::Attribute(std::string name_, ScalarType type_, int components_, std::size_t points)
    : name(std::move(name_)), type(type_), components(components_) {
    if (components < 1) throw InputError("attribute '" + name + "' needs at least one component");
    bytes.assign(points * rowSize(), 0);
}

namespace {

template <typename T>
T load(const uint8_t* at) {
    T value;
    std::memcpy(&value, at, sizeof(T));
    return value;
}

template <typename T>
void store(uint8_t* at, T value) {
    std::memcpy(at, &value, sizeof(T));
}

/// Rounds to nearest and clamps into T's range; NaN becomes 0 (an integer has no NaN).
template <typename T>
T roundClamp(double value) {
    if (std::isnan(value)) return T(0);
    const double low = static_cast<double>(std::numeric_limits<T>::lowest());
    const double high = static_cast<double>(std::numeric_limits<T>::max());
    return static_cast<T>(std::clamp(std::nearbyint(value), low, high));
}

}  // namespace

double Attribute::get(std::size_t row, int component) const {
    const uint8_t* at = bytes.data() + row * rowSize() + static_cast<std::size_t>(component) * valueSize();
    switch (type) {
        case ScalarType::Int8: return load<int8_t>(at);
        case ScalarType::UInt8: return load<uint8_t>(at);
        case ScalarType::Int16: return load<int16_t>(at);
        case ScalarType::UInt16: return load<uint16_t>(at);
        case ScalarType::Int32: return load<int32_t>(at);
        case ScalarType::UInt32: return load<uint32_t>(at);
        case ScalarType::Float32: return load<float>(at);
        case ScalarType::Float64: return load<double>(at);
    }
    return 0.0;
}

void Attribute::set(std::size_t row, int component, double value) {
    uint8_t* at = bytes.data() + row * rowSize() + static_cast<std::size_t>(component) * valueSize();
    switch (type) {
        case ScalarType::Int8: store(at, roundClamp<int8_t>(value)); break;
        case ScalarType::UInt8: store(at, roundClamp<uint8_t>(value)); break;
        case ScalarType::Int16: store(at, roundClamp<int16_t>(value)); break;
        case ScalarType::UInt16: store(at, roundClamp<uint16_t>(value)); break;
        case ScalarType::Int32: store(at, roundClamp<int32_t>(value)); break;
        case ScalarType::UInt32: store(at, roundClamp<uint32_t>(value)); break;
        case ScalarType::Float32: store(at, static_cast<float>(value)); break;
        case ScalarType::Float64: store(at, value); break;
    }
}

Attribute* PointCloud::find(const std::string& name) {
    for (Attribute& attribute : attributes)
        if (attribute.name == name) return &attribute;
    return nullptr;
}

const Attribute* PointCloud::find(const std::string& name) const {
    for (const Attribute& attribute : attributes)
        if (attribute.name == name) return &attribute;
    return nullptr;
}

Attribute& PointCloud::addAttribute(const std::string& name, ScalarType type, int components) {
    if (Attribute* existing = find(name)) {
        if (existing->type != type || existing->components != components)
            throw InputError("attribute '" + name + "' already exists as " + scalarName(existing->type) + " x" +
                             std::to_string(existing->components) + ", not " + scalarName(type) + " x" +
                             std::to_string(components));
        existing->resize(size());  // keeps the invariant should positions have grown
        return *existing;
    }
    attributes.emplace_back(name, type, components, size());
    return attributes.back();
}

Attribute& PointCloud::scalarAttribute(const std::string& name, ScalarType type) {
    if (const Attribute* existing = find(name); existing && (existing->type != type || existing->components != 1))
        removeAttribute(name);
    return addAttribute(name, type, 1);
}

bool PointCloud::removeAttribute(const std::string& name) {
    auto it = std::find_if(attributes.begin(), attributes.end(),
                           [&](const Attribute& attribute) { return attribute.name == name; });
    if (it == attributes.end()) return false;
    attributes.erase(it);
    return true;
}

void PointCloud::validate() const {
    const std::size_t points = size();
    if (normals.rows() != 0 && static_cast<std::size_t>(normals.rows()) != points)
        throw InputError("normals have " + std::to_string(normals.rows()) + " rows, positions have " +
                         std::to_string(points));
    for (const Attribute& attribute : attributes) {
        if (attribute.name.empty()) throw InputError("an attribute has an empty name");
        if (attribute.components < 1) throw InputError("attribute '" + attribute.name + "' has no components");
        if (attribute.bytes.size() != points * attribute.rowSize())
            throw InputError("attribute '" + attribute.name + "' has " + std::to_string(attribute.bytes.size()) +
                             " bytes, expected " + std::to_string(points * attribute.rowSize()) + " for " +
                             std::to_string(points) + " points");
    }
    std::unordered_set<std::string_view> names;  // linear in the attribute count
    for (const Attribute& attribute : attributes)
        if (!names.insert(attribute.name).second) throw InputError("attribute '" + attribute.name + "' appears twice");
}

}  // namespace mend
