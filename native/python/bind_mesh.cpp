// mend._native.fill_mesh_holes: the fill of a triangle mesh (holes from its boundary edges,
// patches stitched with new triangles) on numpy arrays.
#include "bindings.h"

#include "mend/mesh_fill.h"

#include <optional>

namespace mend::python {

namespace {

using FacesRef = Eigen::Ref<const Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>>;

py::dict reportToDict(const MeshReport& report) {
    py::dict out;
    out["triangles"] = report.triangles;
    out["degenerate_triangles"] = report.degenerateTriangles;
    out["duplicate_triangles"] = report.duplicateTriangles;
    out["edges"] = report.edges;
    out["boundary_edges"] = report.boundaryEdges;
    out["non_manifold_edges"] = report.nonManifoldEdges;
    out["non_manifold_vertices"] = report.nonManifoldVertices;
    out["inconsistent_edges"] = report.inconsistentEdges;
    out["welded_vertices"] = report.weldedVertices;
    out["open_chains"] = report.openChains;
    out["chains_closed_along_seams"] = report.chainsClosedAlongSeams;
    out["surface"] = isSurfaceMesh(report);
    return out;
}

std::vector<PointIndex> triangleList(const FacesRef& faces) {
    return std::vector<PointIndex>(faces.data(), faces.data() + faces.size());
}

}  // namespace

void bind_mesh(py::module_& module) {
    module.def(
        "detect_mesh_holes",
        [](PointsRef positions, FacesRef faces, std::optional<PointsRef> normals, const py::dict& options,
           const py::object& progress) {
            Interrupter* interrupter = interrupterFrom(progress);
            const DetectOptions detect = optionsFrom(options, OptionScope::Detect).detect;
            auto result = std::make_shared<DetectionResult>();
            MeshReport report;
            {
                const PointCloud cloud = cloudFrom(positions, normals);
                const std::vector<PointIndex> triangles = triangleList(faces);
                py::gil_scoped_release release;
                MeshDetection found = detectMeshHoles(cloud, triangles, detect, interrupter);
                *result = std::move(found.detection);
                report = found.boundary.report;
            }
            py::dict out = detectionToDict(result);
            out["mesh"] = reportToDict(report);
            return out;
        },
        py::arg("positions").noconvert(), py::arg("faces").noconvert(), py::arg("normals").noconvert() = py::none(),
        py::arg("options") = py::dict(), py::arg("progress") = py::none(),
        "The holes of a triangle mesh from its boundary edges: the dict of detect_holes (boundary_probability 1 on "
        "loop vertices) plus mesh (its topology report).");
    module.def(
        "fill_mesh_holes",
        [](PointsRef positions, FacesRef faces, std::optional<PointsRef> normals,
           const std::vector<std::pair<std::string, py::array>>& columns,
           const std::shared_ptr<DetectionResult>& detection, std::vector<int32_t> holes, double minDiameter,
           double maxDiameter, const py::dict& options, const py::object& progress) {
            Interrupter* interrupter = interrupterFrom(progress);
            const FillOptions fill = fillOptions(options, std::move(holes), minDiameter, maxDiameter);
            MeshFillResult result;
            {
                PointCloud cloud = cloudWithColumns(positions, normals, columns);
                const std::vector<PointIndex> triangles = triangleList(faces);
                py::gil_scoped_release release;
                result = fillMeshHoles(cloud, triangles, fill, interrupter, detection.get());
            }
            py::list stitched;
            for (const StitchedHole& hole : result.stitched) {
                py::dict item;
                item["id"] = hole.id;
                item["vertices"] = hole.vertices;
                item["triangles"] = hole.triangles;
                item["dropped"] = hole.dropped;
                item["min_angle"] = hole.angles.minAngle;
                item["median_angle"] = hole.angles.medianAngle;
                item["open_edges"] = hole.openEdges;
                item["crossing"] = hole.crossing;
                item["error"] = hole.error;
                stitched.append(item);
            }
            const py::dict inputMesh = reportToDict(result.input), outputMesh = reportToDict(result.output);
            std::vector<int32_t> sources(result.triangleSource.begin(), result.triangleSource.end());
            const py::ssize_t count = py::ssize_t(result.triangles.size() / 3);
            py::array_t<int32_t> newFaces = toNumpy(std::move(result.triangles));
            py::dict out = resultToDict(std::move(result.fill));
            out["faces"] = newFaces.reshape({count, py::ssize_t(3)});
            out["face_source"] = toNumpy(std::move(sources));
            out["stitched"] = stitched;
            out["input_mesh"] = inputMesh;
            out["output_mesh"] = outputMesh;
            return out;
        },
        py::arg("positions").noconvert(), py::arg("faces").noconvert(), py::arg("normals").noconvert() = py::none(),
        py::arg("attributes") = std::vector<std::pair<std::string, py::array>>{}, py::arg("detection") = nullptr,
        py::arg("holes") = std::vector<int32_t>{}, py::arg("min_diameter") = 0.0,
        py::arg("max_diameter") = std::numeric_limits<double>::infinity(), py::arg("options") = py::dict(),
        py::arg("progress") = py::none(),
        "Fills the holes of a triangle mesh (faces: (F, 3) int32 vertex rows; detection: a Detection of "
        "detect_mesh_holes for them, or None): the dict of fill_holes, its rows the "
        "input's vertices then the patches' new vertices, plus faces (the new triangles, (K, 3) int32), face_source "
        "(per new face an input face beside its hole), stitched (per hole: vertices, triangles, dropped, min_angle, "
        "median_angle, open_edges, crossing, error), input_mesh and output_mesh (topology reports).");
}

}  // namespace mend::python
