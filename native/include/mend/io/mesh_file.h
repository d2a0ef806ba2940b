// Mesh files for the fill: a PLY with a face element or an OBJ read as vertices and
// triangles, and written back with every vertex, face and property as they came and the new
// vertices and faces appended.
#pragma once

#include "mend/io/ply.h"

#include <string>
#include <vector>

namespace mend::io {

/// A mesh read from PLY or OBJ.
struct MeshFile {
    bool obj = false;  ///< OBJ (else PLY)
    /// PLY: the file (its faces stay in metadata.otherElements); OBJ: cloud only (positions,
    /// normals when every vertex has one).
    ply::PlyData ply;
    std::string objText;                ///< OBJ: the file's text, written back unchanged
    std::vector<PointIndex> triangles;  ///< the faces fan-triangulated, 3 vertex rows each
    std::vector<std::size_t> faceOf;    ///< per triangle: its face's row in the file
    std::size_t faceCount() const;      ///< faces in the file (PLY face rows; OBJ triangles)
};

/// The name of a PLY face element's vertex list ("vertex_indices" or "vertex_index"), or
/// nullptr when the data has no face element with one.
const ply::Property* faceList(const ply::Metadata& metadata);

/// The faces of a PLY, fan-triangulated; empty when it has none. A face naming a vertex that
/// is not there throws InputError.
void plyTriangles(const ply::PlyData& data, std::vector<PointIndex>& triangles, std::vector<std::size_t>& faceOf);

/// Reads PLY or OBJ (by the extension, .obj any case). Throws InputError as the readers do.
MeshFile readMeshFile(const std::string& path);

/// Writes the filled mesh in the input's format: the input's vertices and faces first, as they
/// came, then the new vertices (rows inputVertices.. of `filled`) and `newTriangles`. PLY: the
/// vertex element as ply::write does (new vertices get every property), each new face the
/// scalar face properties of the input face `newFaceSource` names (list properties other than
/// the vertex list empty); OBJ: "v x y z" and "f a b c" lines after the file's text.
/// @param[in] format PLY encoding (ignored for OBJ)
void writeMeshFile(const std::string& path, const MeshFile& input, const PointCloud& filled,
                   const std::vector<PointIndex>& newTriangles, const std::vector<std::size_t>& newFaceSource,
                   ply::Format format);

}  // namespace mend::io
