// mend._native.detect_holes: boundary probability, boundary loops, hole or border.
#include "bindings.h"

#include "mend/holes/detect.h"
#include "mend/pipeline.h"

#include <memory>
#include <optional>

namespace mend::python {

namespace {

py::dict loopToDict(const HoleLoop& loop) {
    py::dict out;
    out["id"] = loop.id;
    out["kind"] = loop.kind();
    out["perimeter"] = loop.perimeter;
    out["diameter"] = loop.diameter;
    out["area"] = loop.area;
    out["reason"] = loop.reason;
    out["fullness"] = loop.fullness;
    out["mean_probability"] = loop.meanProbability;
    out["spacing"] = loop.spacing;
    out["centroid"] = py::make_tuple(loop.centroid.x(), loop.centroid.y(), loop.centroid.z());
    out["normal"] = py::make_tuple(loop.normal.x(), loop.normal.y(), loop.normal.z());
    out["points"] = toNumpy(std::vector<PointIndex>(loop.points));
    return out;
}

}  // namespace

py::dict detectionToDict(const std::shared_ptr<DetectionResult>& result) {
    py::list loops;
    for (const HoleLoop& loop : result->loops) loops.append(loopToDict(loop));
    py::dict out;
    out["boundary_probability"] = toNumpy(std::vector<float>(result->probability));
    out["hole_id"] = toNumpy(std::vector<int32_t>(result->holeId));
    out["spacing"] = result->spacing;
    out["closure"] = result->closure;
    out["normals_estimated"] = result->normalsEstimated;
    out["sampling_regularity"] = result->samplingRegularity;
    out["subset_rows"] = toNumpy(std::vector<PointIndex>(result->subsetRows));
    out["loops"] = loops;
    out["result"] = result;
    return out;
}

void bind_holes(py::module_& module) {
    py::class_<DetectionResult, std::shared_ptr<DetectionResult>>(
        module, "Detection",
        "The whole result of detect_holes as the library keeps it (opaque): fill_detected_holes fills its loops "
        "without detecting again.")
        .def_property_readonly(
            "points", [](const DetectionResult& self) { return self.holeId.size(); },
            "Rows of the cloud it was detected on.")
        .def("__repr__", [](const DetectionResult& self) {
            return "<Detection of " + std::to_string(self.holeId.size()) + " points, " +
                   std::to_string(self.loops.size()) + " loops>";
        });
    module.def(
        "detect_holes",
        [](PointsRef positions, std::optional<PointsRef> normals, const py::dict& options, const py::object& progress) {
            Interrupter* interrupter = interrupterFrom(progress);
            const DetectOptions detect = optionsFrom(options, OptionScope::Detect).detect;
            auto result = std::make_shared<DetectionResult>();
            {
                py::gil_scoped_release release;
                const PointCloud cloud = cloudFrom(positions, normals);
                *result = detectHolesScaleFree(cloud, detect, interrupter);
            }
            return detectionToDict(result);
        },
        py::arg("positions").noconvert(), py::arg("normals").noconvert() = py::none(), py::arg("options") = py::dict(),
        py::arg("progress") = py::none(),
        "Hole detection with the detection options {name: value} of options(): a dict with boundary_probability (N,) "
        "float32, hole_id (N,) int32, spacing, closure (about 1 for a closed surface, 0 for an open sheet), "
        "normals_estimated, sampling_regularity, subset_rows (the rows detection "
        "ran on when the sampling was irregular, else empty), loops (dicts with id, kind, reason, points, perimeter, "
        "diameter, area, ...) and result (the Detection, for fill_detected_holes).");
}

}  // namespace mend::python
