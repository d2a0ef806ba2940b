// mend._native.Progress, version, error types.
#include "bindings.h"

namespace mend::python {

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

py::array attributeToNumpy(Attribute&& attribute) {
    auto* owned = new std::vector<uint8_t>(std::move(attribute.bytes));
    py::capsule free(owned, [](void* p) { delete static_cast<std::vector<uint8_t>*>(p); });
    const auto rows = static_cast<py::ssize_t>(owned->size() / attribute.rowSize());
    const auto valueSize = static_cast<py::ssize_t>(attribute.valueSize());
    if (attribute.components == 1) return py::array(dtypeOf(attribute.type), {rows}, {valueSize}, owned->data(), free);
    return py::array(dtypeOf(attribute.type), {rows, py::ssize_t(attribute.components)},
                     {valueSize * attribute.components, valueSize}, owned->data(), free);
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

py::array_t<float> toNumpy(RowMatrixX3f&& matrix) {
    auto* owned = new RowMatrixX3f(std::move(matrix));
    py::capsule free(owned, [](void* p) { delete static_cast<RowMatrixX3f*>(p); });
    return py::array_t<float>({static_cast<py::ssize_t>(owned->rows()), py::ssize_t(3)},
                              {sizeof(float) * 3, sizeof(float)}, owned->data(), free);
}

PointCloud cloudFrom(PointsRef positions, const std::optional<PointsRef>& normals) {
    PointCloud cloud;
    cloud.positions = positions;
    if (normals) {
        if (normals->rows() != positions.rows()) throw InputError("normals and positions differ in count");
        cloud.normals = *normals;
    }
    return cloud;
}

Interrupter* interrupterFrom(const py::object& progress) {
    if (progress.is_none()) return nullptr;
    return progress.cast<ProgressInterrupter*>();
}

void bind_core(py::module_& module) {
    module.attr("__version__") = "0.1.0";

    py::register_exception<InputError>(module, "InputError", PyExc_ValueError);
    py::register_exception<Cancelled>(module, "Cancelled", PyExc_RuntimeError);

    py::class_<ProgressInterrupter>(module, "Progress",
                                    "Progress and cancellation of a long call. Pass it as "
                                    "progress=...; poll percent and stage from another thread, "
                                    "call cancel() to stop the call (it raises mend.Cancelled).")
        .def(py::init<>())
        .def("cancel", &ProgressInterrupter::cancel, "Ask the running call to stop.")
        .def_property_readonly("cancelled", &ProgressInterrupter::cancelled)
        .def_property_readonly("percent", &ProgressInterrupter::percent, "Progress of the current stage, 0-100.")
        .def_property_readonly("stage", &ProgressInterrupter::stage, "Name of the current stage.")
        .def_property_readonly("stages_started", &ProgressInterrupter::stagesStarted,
                               "How many stages have started so far.");
}

}  // namespace mend::python
