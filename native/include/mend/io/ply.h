// PLY point clouds in and out: ascii and both binary byte orders, every scalar type, any
// property order, list properties, faces and other elements kept for a faithful round trip.
//
// Mapping of the vertex element into mend::PointCloud:
//  - x, y, z -> positions (float32); the vertex element must have all three as scalars.
//  - nx, ny, nz -> normals (float32) when all three exist as scalars.
//  - every other scalar property -> an Attribute of its original type, components = 1,
//    named as in the file.
//  - Precision rule: a coordinate (x, y, z, nx, ny, nz) stored as anything but float32 is ALSO
//    kept as an attribute of that name and original type (e.g. a double "x"). The writer
//    writes such an attribute in preference to the float32 column, as long as it still rounds
//    to the float32 value; a row whose position changed (or a new row) is written from the
//    float32 positions, converted to the attribute's type.
//  - Vertex list properties are kept raw in Metadata::vertexLists (written back unchanged for
//    the original rows, as empty lists for appended rows). They are not attributes.
//
// Writing a cloud: the vertex properties follow Metadata::vertexLayout (the file's order);
// properties whose source has gone (an attribute removed, normals dropped) are left out;
// attributes and normals the layout does not know are appended after it. An attribute with
// c > 1 components is written as c properties name_0 .. name_{c-1}.
//
// Round trips: binary data comes back byte for byte (NaN payloads included); type aliases
// (float64, uint8, ...) are written under their canonical names (double, uchar, ...). ascii
// floats are written in the shortest form that reads back to the same value; ascii cannot
// keep NaN payloads.
//
// Tolerances: bytes after the last element are ignored (a warning is recorded in
// PlyData::warnings). ascii data is read as a stream of tokens, so rows need not be one per
// line; nan/inf tokens are accepted, and an integral float token ("255.0") for an integer
// property. Vertex list rows are matched to points by index (the pipeline only appends).
#pragma once

#include "mend/io/files.h"
#include "mend/point_cloud.h"

#include <string>
#include <vector>

namespace mend::ply {

enum class Format { Ascii, BinaryLittleEndian, BinaryBigEndian };

/// The header spelling: "ascii", "binary_little_endian", "binary_big_endian".
const char* formatName(Format format);
/// Parses the header spelling; nullopt for anything else.
std::optional<Format> parseFormat(const std::string& name);

/// Thrown for a malformed file. The message names the element, row, property and the byte
/// offset (binary) or line (ascii) where reading failed.
class ParseError : public InputError {
  public:
    using InputError::InputError;
};

/// Thrown when a file cannot be created or written (writes are atomic: see mend/io/files.h).
using WriteError = io::WriteError;

/// One property of an element: a scalar, or a list of `type` values preceded by a count of
/// `countType` (an integer type).
struct Property {
    std::string name;
    ScalarType type = ScalarType::Float32;
    bool isList = false;
    ScalarType countType = ScalarType::UInt8;
};

/// Values of one property of an element, native byte order. A scalar property has `count`
/// values; a list property has all rows' items back to back with listOffsets (count + 1
/// entries, in items) saying where row i's items start and end.
struct Column {
    std::vector<uint8_t> values;
    std::vector<uint64_t> listOffsets;  ///< empty for scalar properties

    std::size_t listSize(std::size_t row) const { return listOffsets[row + 1] - listOffsets[row]; }
};

/// An element that is not the vertex element (faces, edges, materials, ...), kept as columns.
struct Element {
    std::string name;
    std::size_t count = 0;
    std::vector<Property> properties;
    std::vector<Column> columns;  ///< one per property, same order
};

/// Everything of a PLY file except the point cloud itself: enough to write the file back
/// with the same layout.
struct Metadata {
    Format format = Format::BinaryLittleEndian;
    std::vector<std::string> comments;   ///< text after "comment ", in order
    std::vector<std::string> objInfo;    ///< text after "obj_info ", in order
    std::vector<Property> vertexLayout;  ///< vertex properties in file order (empty: no origin)
    std::size_t vertexCount = 0;         ///< rows of the vertex element in the file
    /// Raw vertex list properties by name (their layout entry says which); vertexCount rows.
    std::vector<std::pair<std::string, Column>> vertexLists;
    std::vector<Element> otherElements;  ///< in file order, the vertex element excluded
    std::size_t vertexElementIndex = 0;  ///< position of the vertex element among all elements
    /// The vertex element had some but not all of nx, ny, nz as scalars: they were read as plain
    /// attributes (not normals) and are written back as such, and normals the cloud got since
    /// are not written over them.
    bool partialNormals = false;
};

struct PlyData {
    PointCloud cloud;
    Metadata metadata;
    std::vector<std::string> warnings;  ///< tolerated oddities (trailing bytes, ...)
};

struct ReadOptions {
    /// Keep faces and other non-vertex elements (for a round trip); false parses past them.
    bool keepOtherElements = true;
};

/// Reads a PLY file.
/// @param[in] path file to read
/// @param[in] options what to keep
/// Throws InputError when the file cannot be opened, ParseError when it is malformed.
PlyData read(const std::string& path, const ReadOptions& options = {});

/// Parses a PLY file held in memory. Only ParseError (an InputError) escapes; a header that
/// declares more data than `size` bytes can hold fails before anything is allocated for it.
/// @param[in] data file contents
/// @param[in] size bytes at data
PlyData parse(const uint8_t* data, std::size_t size, const ReadOptions& options = {});

/// Encodes a cloud as a PLY file in memory (see the layout rules at the top of this file).
/// @param[in] cloud points, normals, attributes (validated first: InputError when invalid)
/// @param[in] metadata layout, comments and other elements of the original file
/// @param[in] format encoding to write (need not be the original one)
std::vector<uint8_t> encode(const PointCloud& cloud, const Metadata& metadata, Format format);

/// Writes `data` with its metadata's format, atomically (io::writeFileAtomically: a failed
/// write leaves `path` as it was and no partial file). Throws WriteError when it cannot.
void write(const std::string& path, const PlyData& data);
/// Writes a cloud with a layout taken from `metadata` in the given format.
void write(const std::string& path, const PointCloud& cloud, const Metadata& metadata, Format format);
/// Writes a cloud of no PLY origin: x y z, nx ny nz when present, then the attributes.
void write(const std::string& path, const PointCloud& cloud, Format format = Format::BinaryLittleEndian);

}  // namespace mend::ply
