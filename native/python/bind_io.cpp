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

ply::Format formatFrom(const std::string& name) {
    auto format = ply::parseFormat(name);
    if (!format)
        throw InputError("unknown PLY format '" + name + "'; use ascii, binary_little_endian or binary_big_endian");
    return *format;
}

void bindPlyMetadata(py::module_& module) {
    py::class_<PlyMetadata, std::shared_ptr<PlyMetadata>>(
        module, "PlyMetadata",
        "What a PLY file holds besides its points (format, comments, property order, faces and other "
        "elements). Opaque and immutable; write_ply uses it to reproduce the file's layout.")
        .def_property_readonly("format", [](const PlyMetadata& self) { return ply::formatName(self.metadata.format); })
        .def_property_readonly("comments", [](const PlyMetadata& self) { return self.metadata.comments; })
        .def_property_readonly("obj_info", [](const PlyMetadata& self) { return self.metadata.objInfo; })
        .def_property_readonly("warnings", [](const PlyMetadata& self) { return self.warnings; })
        .def_property_readonly(
            "vertex_count", [](const PlyMetadata& self) { return self.metadata.vertexCount; },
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
                        elements.append(
                            py::make_tuple(metadata.otherElements[i].name, metadata.otherElements[i].count));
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
}

}  // namespace

void bind_io(py::module_& module) {
    py::register_exception<ply::WriteError>(module, "WriteError", PyExc_OSError);
    bindPlyMetadata(module);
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
            const ply::Format chosen =
                format ? formatFrom(*format) : (metadata ? layout.format : ply::Format::BinaryLittleEndian);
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
