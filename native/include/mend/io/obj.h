// Minimal Wavefront OBJ reader: vertices, vertex normals and faces (fan-triangulated).
#pragma once

#include "mend/point_cloud.h"

#include <string>
#include <vector>

namespace mend::obj {

/// A triangle mesh read from OBJ. cloud.normals is filled when every vertex gets a normal:
/// from the normals its face corners reference (averaged and normalised), or, when faces
/// reference none, from the i-th "vn" for the i-th "v" if both counts match.
struct Mesh {
    PointCloud cloud;
    std::vector<PointIndex> triangles;  ///< 3 vertex indices (0-based) per triangle

    std::size_t triangleCount() const { return triangles.size() / 3; }
};

/// Thrown for malformed OBJ text; the message gives the line number.
class ParseError : public InputError {
  public:
    using InputError::InputError;
};

/// Reads an OBJ file. Understands "v x y z [w]" (extra values such as colours ignored),
/// "vn x y z", and "f" with v, v/t, v//n, v/t/n corners and negative (relative) indices;
/// polygons are fan-triangulated. Other statements (vt, o, g, s, usemtl, l, ...) are ignored.
/// @param[in] path file to read
/// Throws InputError when the file cannot be opened, ParseError when it is malformed.
Mesh read(const std::string& path);

/// Parses OBJ text held in memory; only ParseError escapes.
/// @param[in] text file contents
/// @param[in] size bytes at text
Mesh parse(const char* text, std::size_t size);

}  // namespace mend::obj
