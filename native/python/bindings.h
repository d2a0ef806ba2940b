// Declarations shared by the binding files. Conventions: positions come in as C-ordered
// float32 (N, 3) arrays without a copy (Eigen::Ref + noconvert); long calls release the GIL and
// take an optional mend.Progress (a ProgressInterrupter) for progress and cancellation.
#pragma once

#include "mend/interrupter.h"
#include "mend/point_cloud.h"
#include "mend/types.h"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <vector>

namespace mend::python {

namespace py = pybind11;

void bind_core(py::module_& module);
void bind_io(py::module_& module);
void bind_geometry(py::module_& module);
void bind_holes(py::module_& module);
void bind_fill(py::module_& module);

/// A 1-D numpy array that takes ownership of a std::vector without copying it.
template <typename T>
py::array_t<T> toNumpy(std::vector<T>&& values) {
    auto* owned = new std::vector<T>(std::move(values));
    py::capsule free(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
    return py::array_t<T>({static_cast<py::ssize_t>(owned->size())}, {sizeof(T)}, owned->data(), free);
}

/// An (N, 3) float32 numpy array that takes ownership of a row-major Eigen matrix.
py::array_t<float> toNumpy(RowMatrixX3f&& matrix);

/// The cloud a binding hands to the pipeline: the positions and, when given, the normals.
/// Throws InputError when the normals' row count differs from the positions'.
PointCloud cloudFrom(PointsRef positions, const std::optional<PointsRef>& normals);

/// Returns the ProgressInterrupter inside an optional mend.Progress argument (or nullptr).
Interrupter* interrupterFrom(const py::object& progress);

}  // namespace mend::python
