#include "mend/io/mesh_file.h"

#include "mend/io/files.h"
#include "mend/io/obj.h"
#include "ply_values.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace mend::io {
namespace {

const ply::Element* faceElement(const ply::Metadata& metadata, std::size_t* propertyIndex) {
    for (const ply::Element& element : metadata.otherElements) {
        if (element.name != "face") continue;
        for (std::size_t p = 0; p < element.properties.size(); ++p) {
            const ply::Property& property = element.properties[p];
            if (property.isList && (property.name == "vertex_indices" || property.name == "vertex_index")) {
                if (propertyIndex) *propertyIndex = p;
                return &element;
            }
        }
    }
    return nullptr;
}

double valueAt(const uint8_t* bytes, ScalarType type) {
    return ply::detail::dispatch(type, [&](auto tag) {
        using T = typename decltype(tag)::type;
        T value;
        std::memcpy(&value, bytes, sizeof(T));
        return static_cast<double>(value);
    });
}

void storeValue(uint8_t* bytes, ScalarType type, double value) {
    ply::detail::dispatch(type, [&](auto tag) {
        using T = typename decltype(tag)::type;
        const T typed = static_cast<T>(value);
        std::memcpy(bytes, &typed, sizeof(T));
        return 0;
    });
}

bool endsWithObj(const std::string& path) {
    if (path.size() < 4) return false;
    std::string tail = path.substr(path.size() - 4);
    for (char& c : tail) c = char(std::tolower(static_cast<unsigned char>(c)));
    return tail == ".obj";
}

}  // namespace

std::size_t MeshFile::faceCount() const {
    if (obj) return triangles.size() / 3;
    const ply::Element* element = faceElement(ply.metadata, nullptr);
    return element ? element->count : 0;
}

const ply::Property* faceList(const ply::Metadata& metadata) {
    std::size_t p = 0;
    const ply::Element* element = faceElement(metadata, &p);
    return element ? &element->properties[p] : nullptr;
}

void plyTriangles(const ply::PlyData& data, std::vector<PointIndex>& triangles, std::vector<std::size_t>& faceOf) {
    triangles.clear(), faceOf.clear();
    std::size_t p = 0;
    const ply::Element* element = faceElement(data.metadata, &p);
    if (!element) return;
    const ply::Property& property = element->properties[p];
    const ply::Column& column = element->columns[p];
    const std::size_t size = scalarSize(property.type), n = data.cloud.size();
    for (std::size_t row = 0; row < element->count; ++row) {
        const uint64_t first = column.listOffsets[row], count = column.listSize(row);
        auto vertex = [&](uint64_t item) {
            const double value = valueAt(column.values.data() + (first + item) * size, property.type);
            if (!(value >= 0 && value < double(n)))
                throw InputError("face " + std::to_string(row) + " names vertex " + std::to_string(int64_t(value)) +
                                 ", the file has " + std::to_string(n) + " vertices");
            return PointIndex(value);
        };
        for (uint64_t k = 1; k + 1 < count; ++k) {
            triangles.insert(triangles.end(), {vertex(0), vertex(k), vertex(k + 1)});
            faceOf.push_back(row);
        }
    }
}

MeshFile readMeshFile(const std::string& path) {
    MeshFile file;
    if (endsWithObj(path)) {
        file.obj = true;
        std::ifstream in(path, std::ios::binary);
        if (!in) throw InputError("cannot open " + path);
        std::stringstream text;
        text << in.rdbuf();
        file.objText = text.str();
        obj::Mesh mesh = obj::parse(file.objText.data(), file.objText.size());
        file.ply.cloud = std::move(mesh.cloud);
        file.triangles = std::move(mesh.triangles);
        for (std::size_t t = 0; t < file.triangles.size() / 3; ++t) file.faceOf.push_back(t);
        return file;
    }
    file.ply = ply::read(path);
    plyTriangles(file.ply, file.triangles, file.faceOf);
    return file;
}

void writeMeshFile(const std::string& path, const MeshFile& input, const PointCloud& filled,
                   const std::vector<PointIndex>& newTriangles, const std::vector<std::size_t>& newFaceSource,
                   ply::Format format) {
    const std::size_t inputVertices = input.ply.cloud.size();
    if (input.obj) {
        std::string text = input.objText;
        if (!text.empty() && text.back() != '\n') text += '\n';
        char line[160];
        for (std::size_t i = inputVertices; i < filled.size(); ++i) {
            const auto p = filled.positions.row(Eigen::Index(i));
            std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", double(p(0)), double(p(1)), double(p(2)));
            text += line;
        }
        for (std::size_t t = 0; t + 2 < newTriangles.size(); t += 3) {
            std::snprintf(line, sizeof line, "f %d %d %d\n", newTriangles[t] + 1, newTriangles[t + 1] + 1,
                          newTriangles[t + 2] + 1);
            text += line;
        }
        writeFileAtomically(path, reinterpret_cast<const uint8_t*>(text.data()), text.size());
        return;
    }
    ply::Metadata metadata = input.ply.metadata;
    std::size_t listIndex = 0;
    const ply::Element* found = faceElement(metadata, &listIndex);
    if (!found) throw InputError("the PLY has no face element to append faces to");
    ply::Element& element = metadata.otherElements[std::size_t(found - metadata.otherElements.data())];
    const std::size_t added = newTriangles.size() / 3;
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const ply::Property& property = element.properties[p];
        ply::Column& column = element.columns[p];
        const std::size_t size = scalarSize(property.type);
        if (!property.isList) {
            for (std::size_t t = 0; t < added; ++t) {
                const std::size_t source = input.faceOf[newFaceSource[t]];
                column.values.insert(column.values.end(), column.values.begin() + std::ptrdiff_t(source * size),
                                     column.values.begin() + std::ptrdiff_t((source + 1) * size));
            }
            continue;
        }
        for (std::size_t t = 0; t < added; ++t) {
            if (p == listIndex) {
                for (int c = 0; c < 3; ++c) {
                    const std::size_t at = column.values.size();
                    column.values.resize(at + size);
                    storeValue(column.values.data() + at, property.type, double(newTriangles[3 * t + std::size_t(c)]));
                }
            }
            column.listOffsets.push_back(column.values.size() / size);
        }
    }
    element.count += added;
    ply::write(path, filled, metadata, format);
}

}  // namespace mend::io
