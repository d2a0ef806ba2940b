// Declarations shared by the binding files. Conventions: positions come in as C-ordered
// float32 (N, 3) arrays without a copy (Eigen::Ref + noconvert); long calls release the GIL and
// take an optional mend.Progress (a ProgressInterrupter) for progress and cancellation.
#pragma once

#include "mend/interrupter.h"
#include "mend/options.h"
#include "mend/pipeline.h"
#include "mend/point_cloud.h"
#include "mend/types.h"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <vector>

namespace mend::python {

namespace py = pybind11;

void bind_core(py::module_& module);
void bind_io(py::module_& module);
void bind_geometry(py::module_& module);
void bind_holes(py::module_& module);
void bind_fill(py::module_& module);
void bind_mesh(py::module_& module);
void bind_options(py::module_& module);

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

/// numpy's dtype of a column type, and back (nullopt for a dtype PLY has no type for).
py::dtype dtypeOf(ScalarType type);
std::optional<ScalarType> scalarTypeOf(const py::dtype& dtype);

/// A numpy array owning an attribute's bytes (moved, not copied): (N,) or (N, components).
py::array attributeToNumpy(Attribute&& attribute);

/// A column from a C-contiguous (points,) or (points, c) numpy array of a PLY type (copied).
/// Throws InputError naming the column for another dtype, shape or row count.
Attribute attributeFromNumpy(const std::string& name, const py::array& array, std::size_t points);

/// FillOptions from {name: value} by the option registry (mend/options.h): numbers for real
/// and integer options, bool for flags, the name for a choice. With scope Detect only the
/// detection options are taken. Throws InputError naming the option for an unknown name, a
/// value of the wrong type or out of range.
FillOptions optionsFrom(const py::dict& values, OptionScope scope);

/// The options of a fill call and its hole choice (bind_fill.cpp).
FillOptions fillOptions(const py::dict& options, std::vector<int32_t> holes, double minDiameter, double maxDiameter);
/// A cloud of the positions, optional normals and the (name, column) attributes (bind_fill.cpp).
PointCloud cloudWithColumns(PointsRef positions, const std::optional<PointsRef>& normals,
                            const std::vector<std::pair<std::string, py::array>>& columns);
/// A detection as the dict detect_holes returns, the Detection itself under "result" (bind_holes.cpp).
py::dict detectionToDict(const std::shared_ptr<DetectionResult>& result);
/// A fill's result as the dict the fill bindings return, its arrays moved (bind_fill.cpp).
py::dict resultToDict(FillResult&& result);

}  // namespace mend::python
