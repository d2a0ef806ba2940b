// Point-cloud files: PLY read/write and OBJ read, numpy arrays in and out.
#include "bindings.h"

#include "mend/io/obj.h"
#include "mend/io/ply.h"

#include <memory>

namespace mend::python {

namespace {

/// What a PLY file holds besides the cloud, handed to Python as an opaque, immutable object
/// so write_ply can reproduce the layout (property order, comments, faces, ...).
struct PlyMetadata {
    ply::Metadata metadata;
    std::vector<std::string> warnings;
};

py::dtype dtypeOf(ScalarType type) {
    switch (type) {
        case ScalarType::Int8: return py::dtype::of<int8_t>();
        case ScalarType::UInt8: return py::dtype::of<uint8_t>();
        case ScalarType::Int16: return py::dtype::of<int16_t>();
        case ScalarType::UInt16: return py::dtype::of<uint16_t>();
        case ScalarType::Int32: return py::dtype::of<int32_t>();
        case ScalarType::UInt32: return py::dtype::of<uint32_t>();
        case ScalarType::Float32: return py::dtype::of<float>();
        case ScalarType::Float64: break;
    }
    return py::dtype::of<double>();
}

std::optional<ScalarType> scalarTypeOf(const py::dtype& dtype) {
    for (ScalarType type : {ScalarType::Int8, ScalarType::UInt8, ScalarType::Int16, ScalarType::UInt16,
                            ScalarType::Int32, ScalarType::UInt32, ScalarType::Float32, ScalarType::Float64})
        if (dtype.is(dtypeOf(type)) || dtype.equal(dtypeOf(type))) return type;
    return std::nullopt;
}

/// A numpy array owning an attribute's bytes (moved, not copied): (N,) or (N, components).
py::array attributeToNumpy(Attribute&& attribute) {
    auto* owned = new std::vector<uint8_t>(std::move(attribute.bytes));
    py::capsule free(owned, [](void* p) { delete static_cast<std::vector<uint8_t>*>(p); });
    const auto rows = static_cast<py::ssize_t>(owned->size() / attribute.rowSize());
    const auto valueSize = static_cast<py::ssize_t>(attribute.valueSize());
    if (attribute.components == 1) return py::array(dtypeOf(attribute.type), {rows}, {valueSize}, owned->data(), free);
    return py::array(dtypeOf(attribute.type), {rows, py::ssize_t(attribute.components)},
                     {valueSize * attribute.components, valueSize}, owned->data(), free);
}

py::object normalsOrNone(PointCloud& cloud) {
    if (!cloud.hasNormals()) return py::none();
    return toNumpy(std::move(cloud.normals));
}

RowMatrixX3f toMatrix(const py::object& object, const char* name) {
    auto array = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(object);
    if (!array || array.ndim() != 2 || array.shape(1) != 3)
        throw InputError(std::string(name) + " must be a float32 array of shape (N, 3)");
    return Eigen::Map<const RowMatrixX3f>(array.data(), array.shape(0), 3);
}

Attribute attributeFromNumpy(const std::string& name, const py::array& array, std::size_t points) {
    const auto type = scalarTypeOf(array.dtype());
    if (!type)
        throw InputError("attribute '" + name + "' has dtype " + std::string(py::str(array.dtype())) +
                         "; PLY columns are int8, uint8, int16, uint16, int32, uint32, float32 or float64");
    if (array.ndim() != 1 && array.ndim() != 2)
        throw InputError("attribute '" + name + "' must have shape (N,) or (N, c)");
    if (static_cast<std::size_t>(array.shape(0)) != points)
        throw InputError("attribute '" + name + "' has " + std::to_string(array.shape(0)) + " rows, positions have " +
                         std::to_string(points));
    const int components = array.ndim() == 2 ? static_cast<int>(array.shape(1)) : 1;
    if (components < 1) throw InputError("attribute '" + name + "' has no columns");
    if (!(array.flags() & py::array::c_style)) throw InputError("attribute '" + name + "' must be C-contiguous");
    Attribute attribute;
    attribute.name = name;
    attribute.type = *type;
    attribute.components = components;
    const auto* begin = static_cast<const uint8_t*>(array.data());
    attribute.bytes.assign(begin, begin + points * attribute.rowSize());
    return attribute;
}

ply::Format formatFrom(const std::string& name) {
    auto format = ply::parseFormat(name);
    if (!format)
        throw InputError("unknown PLY format '" + name + "'; use ascii, binary_little_endian or binary_big_endian");
    return *format;
}

}  // namespace

void bind_io(py::module_& module) {
    py::register_exception<ply::WriteError>(module, "WriteError", PyExc_OSError);

    py::class_<PlyMetadata, std::shared_ptr<PlyMetadata>>(
        module, "PlyMetadata",
        "What a PLY file holds besides its points (format, comments, property order, faces and other "
        "elements). Opaque and immutable; write_ply uses it to reproduce the file's layout.")
        .def_property_readonly("format", [](const PlyMetadata& self) { return ply::formatName(self.metadata.format); })
        .def_property_readonly("comments", [](const PlyMetadata& self) { return self.metadata.comments; })
        .def_property_readonly("obj_info", [](const PlyMetadata& self) { return self.metadata.objInfo; })
        .def_property_readonly("warnings", [](const PlyMetadata& self) { return self.warnings; })
        .def_property_readonly("vertex_count", [](const PlyMetadata& self) { return self.metadata.vertexCount; },
                               "Rows of the vertex element in the file.")
        .def_property_readonly(
            "vertex_properties",
            [](const PlyMetadata& self) {
                py::list properties;
                for (const ply::Property& property : self.metadata.vertexLayout)
                    properties.append(py::make_tuple(
                        property.name, property.isList ? std::string("list ") + scalarName(property.countType) + " " +
                                                             scalarName(property.type)
                                                       : std::string(scalarName(property.type))));
                return properties;
            },
            "[(name, PLY type)] of the vertex element in file order; lists read 'list uchar int'.")
        .def_property_readonly(
            "elements",
            [](const PlyMetadata& self) {
                py::list elements;
                const ply::Metadata& metadata = self.metadata;
                for (std::size_t i = 0; i <= metadata.otherElements.size(); ++i) {
                    if (i == std::min(metadata.vertexElementIndex, metadata.otherElements.size()))
                        elements.append(py::make_tuple("vertex", metadata.vertexCount));
                    if (i < metadata.otherElements.size())
                        elements.append(py::make_tuple(metadata.otherElements[i].name, metadata.otherElements[i].count));
                }
                return elements;
            },
            "[(element name, count)] in file order, the vertex element included.")
        .def("__copy__", [](const std::shared_ptr<PlyMetadata>& self) { return self; })
        .def("__deepcopy__", [](const std::shared_ptr<PlyMetadata>& self, py::object) { return self; })
        .def("__repr__", [](const PlyMetadata& self) {
            return "<PlyMetadata " + std::string(ply::formatName(self.metadata.format)) + ", " +
                   std::to_string(self.metadata.vertexLayout.size()) + " vertex properties, " +
                   std::to_string(self.metadata.otherElements.size()) + " other elements>";
        });

    module.def(
        "read_ply",
        [](const std::string& path, bool keepOtherElements) {
            ply::PlyData data;
            {
                py::gil_scoped_release release;
                ply::ReadOptions options;
                options.keepOtherElements = keepOtherElements;
                data = ply::read(path, options);
            }
            py::list attributes;
            for (Attribute& attribute : data.cloud.attributes) {
                std::string name = attribute.name;
                attributes.append(py::make_tuple(name, attributeToNumpy(std::move(attribute))));
            }
            auto metadata = std::make_shared<PlyMetadata>();
            metadata->metadata = std::move(data.metadata);
            metadata->warnings = std::move(data.warnings);
            py::object normals = normalsOrNone(data.cloud);
            return py::make_tuple(toNumpy(std::move(data.cloud.positions)), normals, attributes, metadata);
        },
        py::arg("path"), py::arg("keep_other_elements") = true,
        "Reads a PLY file: (positions (N, 3) float32, normals (N, 3) float32 or None, [(name, column)], "
        "PlyMetadata). Raises InputError for unreadable or malformed files.");

    module.def(
        "write_ply",
        [](const std::string& path, const py::object& positions, const py::object& normals,
           const std::vector<std::pair<std::string, py::array>>& attributes,
           const std::shared_ptr<PlyMetadata>& metadata, const std::optional<std::string>& format) {
            PointCloud cloud;
            cloud.positions = toMatrix(positions, "positions");
            if (!normals.is_none()) cloud.normals = toMatrix(normals, "normals");
            for (const auto& [name, array] : attributes)
                cloud.attributes.push_back(attributeFromNumpy(name, array, cloud.size()));
            const ply::Metadata empty;
            const ply::Metadata& layout = metadata ? metadata->metadata : empty;
            const ply::Format chosen = format ? formatFrom(*format)
                                              : (metadata ? layout.format : ply::Format::BinaryLittleEndian);
            py::gil_scoped_release release;
            ply::write(path, cloud, layout, chosen);
        },
        py::arg("path"), py::arg("positions"), py::arg("normals"), py::arg("attributes"), py::arg("metadata"),
        py::arg("format"),
        "Writes a PLY file. positions/normals: C-ordered float32 (N, 3) (normals may be None); attributes: "
        "[(name, C-ordered (N,) or (N, c) array)]; metadata: PlyMetadata of the original file or None; "
        "format: None (the original format, else binary_little_endian) or a PLY format name.");

    module.def(
        "read_obj",
        [](const std::string& path) {
            obj::Mesh mesh;
            {
                py::gil_scoped_release release;
                mesh = obj::read(path);
            }
            const auto triangles = static_cast<py::ssize_t>(mesh.triangleCount());
            py::array_t<int32_t> indices = toNumpy(std::move(mesh.triangles));
            py::object normals = normalsOrNone(mesh.cloud);
            return py::make_tuple(toNumpy(std::move(mesh.cloud.positions)), normals,
                                  indices.reshape({triangles, py::ssize_t(3)}));
        },
        py::arg("path"),
        "Reads a Wavefront OBJ file: (positions (N, 3) float32, normals or None, triangles (T, 3) int32).");
}

}  // namespace mend::python
