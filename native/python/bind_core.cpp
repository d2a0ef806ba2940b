// mend._native.Progress, version, error types.
#include "bindings.h"

namespace mend::python {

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
        .def_property_readonly("percent", &ProgressInterrupter::percent,
                               "Progress of the current stage, 0-100.")
        .def_property_readonly("stage", &ProgressInterrupter::stage, "Name of the current stage.")
        .def_property_readonly("stages_started", &ProgressInterrupter::stagesStarted,
                               "How many stages have started so far.");
}

}  // namespace mend::python
