// The point-cloud type: positions, optional normals, and named per-point attributes that
// travel with the points (every property a scanner wrote, kept bit for bit).
#pragma once

#include "mend/types.h"

#include <cstring>
#include <optional>
#include <string>
#include <vector>

namespace mend {

/// Scalar types of attribute columns; the same set PLY knows.
enum class ScalarType : uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

/// Size of one value in bytes.
std::size_t scalarSize(ScalarType type);
/// PLY's canonical name: char, uchar, short, ushort, int, uint, float, double.
const char* scalarName(ScalarType type);
/// Parses PLY type names, including the sized aliases (int8, uint8, ..., float32, float64).
std::optional<ScalarType> parseScalarType(const std::string& name);

/// One named per-point column: `components` values of `type` per point, stored
/// contiguously point after point (row-major), in native byte order.
struct Attribute {
    std::string name;
    ScalarType type = ScalarType::Float32;
    int components = 1;
    std::vector<uint8_t> bytes;

    Attribute() = default;
    Attribute(std::string name, ScalarType type, int components, std::size_t points);

    std::size_t valueSize() const { return scalarSize(type); }
    std::size_t rowSize() const { return valueSize() * static_cast<std::size_t>(components); }
    std::size_t points() const { return rowSize() ? bytes.size() / rowSize() : 0; }

    /// Value of point `row`, component `component`, converted to double.
    double get(std::size_t row, int component = 0) const;
    /// Stores `value` converted to the column's type (rounded and clamped for integers).
    void set(std::size_t row, int component, double value);
    /// Resizes to `points` rows; new rows are zero.
    void resize(std::size_t points) { bytes.resize(points * rowSize(), 0); }

    template <typename T>
    T* data() {
        return reinterpret_cast<T*>(bytes.data());
    }
    template <typename T>
    const T* data() const {
        return reinterpret_cast<const T*>(bytes.data());
    }
};

/// Points with optional normals and attributes. Invariant: every attribute and the normals
/// (when present) have exactly positions.rows() rows.
struct PointCloud {
    RowMatrixX3f positions;
    RowMatrixX3f normals;  ///< empty (0 rows) when the cloud has no normals
    std::vector<Attribute> attributes;

    std::size_t size() const { return static_cast<std::size_t>(positions.rows()); }
    bool hasNormals() const { return normals.rows() == positions.rows() && normals.rows() > 0; }

    Attribute* find(const std::string& name);
    const Attribute* find(const std::string& name) const;
    /// Adds a zero-filled attribute, or returns the existing one when name and type match.
    /// Throws InputError when an attribute of that name exists with another type or width.
    Attribute& addAttribute(const std::string& name, ScalarType type, int components = 1);
    /// The scalar column `name` of `type`: the existing one when it has that type and one
    /// component (its values kept), else a new zero-filled one (an existing column of another
    /// type or width is removed first, and the new one goes last).
    Attribute& scalarAttribute(const std::string& name, ScalarType type);
    bool removeAttribute(const std::string& name);

    /// Throws InputError when the invariant does not hold.
    void validate() const;
};

}  // namespace mend
