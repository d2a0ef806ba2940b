// Neighbourhoods, spacing, normals and curvature.
#include "bindings.h"

#include "mend/geometry/curvature.h"
#include "mend/geometry/normals.h"
#include "mend/geometry/spacing.h"

namespace mend::python {

namespace {

void bindNormals(py::module_& module) {
    module.def(
        "normal_defaults",
        [] {
            py::dict out;
            out["k"] = NormalOptions{}.k;
            out["orient_k"] = NormalOptions{}.orientK;
            out["curvature_k"] = CurvatureOptions{}.k;
            return out;
        },
        "The library's neighbour counts of compute_normals (k, orient_k) and mean_curvature (curvature_k).");
    module.def(
        "compute_normals",
        [](PointsRef positions, int k, int orientK, bool orient, const py::object& progress) {
            Interrupter* interrupter = interrupterFrom(progress);
            RowMatrixX3f normals;
            {
                py::gil_scoped_release release;
                const KdTree tree(positions);
                NormalOptions options;
                options.k = k;
                options.orientK = orientK;
                normals = estimateNormals(tree, options, interrupter);
                if (orient) orientNormals(tree, normals, options, interrupter);
            }
            return toNumpy(std::move(normals));
        },
        py::arg("positions").noconvert(), py::arg("k") = NormalOptions{}.k,
        py::arg("orient_k") = NormalOptions{}.orientK, py::arg("orient") = true, py::arg("progress") = py::none(),
        "PCA normals, oriented consistently (minimum spanning tree, highest point up) when orient is true.");
    module.def(
        "mean_curvature",
        [](PointsRef positions, PointsRef normals, int k, const py::object& progress) {
            if (normals.rows() != positions.rows()) throw InputError("normals and positions differ in count");
            Interrupter* interrupter = interrupterFrom(progress);
            std::vector<float> curvature;
            {
                py::gil_scoped_release release;
                CurvatureOptions options;
                options.k = k;
                curvature = meanCurvature(KdTree(positions), RowMatrixX3f(normals), options, interrupter);
            }
            return toNumpy(std::move(curvature));
        },
        py::arg("positions").noconvert(), py::arg("normals").noconvert(), py::arg("k") = CurvatureOptions{}.k,
        py::arg("progress") = py::none(),
        "Mean curvature per point by local quadric fit; positive where the surface bends away from the normal.");
}

}  // namespace

void bind_geometry(py::module_& module) {
    bindNormals(module);

    module.def(
        "mean_spacing",
        [](PointsRef positions) {
            py::gil_scoped_release release;
            return meanSpacing(KdTree(positions));
        },
        py::arg("positions").noconvert(), "Mean distance of a point to its nearest neighbour (|E|).");

    module.def(
        "nearest_distances",
        [](PointsRef positions) {
            std::vector<float> distances;
            {
                py::gil_scoped_release release;
                distances = nearestDistances(KdTree(positions));
            }
            return toNumpy(std::move(distances));
        },
        py::arg("positions").noconvert(), "Distance of each point to its nearest other point.");

    module.def(
        "knn",
        [](PointsRef positions, PointsRef queries, int k, bool excludeSelf) {
            Neighborhoods found;
            {
                py::gil_scoped_release release;
                found = KdTree(positions).knn(queries, k, excludeSelf);
            }
            const py::ssize_t rows = static_cast<py::ssize_t>(found.size());
            const py::ssize_t width = rows ? static_cast<py::ssize_t>(found.count(0)) : 0;
            py::array_t<int32_t> indices = toNumpy(std::move(found.indices));
            py::array_t<float> distances = toNumpy(std::move(found.distances2));
            return py::make_tuple(indices.reshape({rows, width}), distances.reshape({rows, width}));
        },
        py::arg("positions").noconvert(), py::arg("queries").noconvert(), py::arg("k"), py::arg("exclude_self") = false,
        "k nearest positions of each query: (indices (Q, k) int32, squared distances (Q, k) float32).");
}

}  // namespace mend::python
