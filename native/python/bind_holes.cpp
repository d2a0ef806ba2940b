// mend._native.detect_holes: boundary probability, boundary loops, hole or border.
#include "bindings.h"

#include "mend/holes/detect.h"

#include <optional>

namespace mend::python {

namespace {

py::dict loopToDict(HoleLoop&& loop) {
    py::dict out;
    out["id"] = loop.id;
    out["kind"] = loop.kind();
    out["perimeter"] = loop.perimeter;
    out["diameter"] = loop.diameter;
    out["area"] = loop.area;
    out["side_score"] = loop.sideScore;
    out["mean_probability"] = loop.meanProbability;
    out["spacing"] = loop.spacing;
    out["centroid"] = py::make_tuple(loop.centroid.x(), loop.centroid.y(), loop.centroid.z());
    out["normal"] = py::make_tuple(loop.normal.x(), loop.normal.y(), loop.normal.z());
    out["points"] = toNumpy(std::move(loop.points));
    return out;
}

}  // namespace

void bind_holes(py::module_& module) {
    const DetectOptions defaults;
    module.def(
        "detect_holes",
        [](PointsRef positions, std::optional<PointsRef> normals, double threshold, int k, int minPoints,
           double minPerimeter, double linkRadius, double angleWeight, double halfDiscWeight, double shapeWeight,
           double gateRadius, double peelRadius, double undecidedScore, int normalK, double minRegularity,
           double exclusionRadius, double reverseFrom, const py::object& progress) {
            Interrupter* interrupter = interrupterFrom(progress);
            DetectOptions options;
            options.loops.threshold = threshold;
            options.boundary.k = k;
            options.loops.minPoints = minPoints;
            options.loops.minPerimeter = minPerimeter;
            options.loops.linkRadius = linkRadius;
            options.boundary.angleWeight = angleWeight;
            options.boundary.halfDiscWeight = halfDiscWeight;
            options.boundary.shapeWeight = shapeWeight;
            options.loops.gateRadius = gateRadius;
            options.loops.peelRadius = peelRadius;
            options.classify.undecidedScore = undecidedScore;
            options.normals.k = normalK;
            options.regularity.minRegularity = minRegularity;
            options.regularity.exclusionRadius = exclusionRadius;
            options.boundary.reverseFrom = reverseFrom;
            DetectionResult result;
            {
                py::gil_scoped_release release;
                const PointCloud cloud = cloudFrom(positions, normals);
                result = detectHoles(cloud, options, interrupter);
            }
            py::list loops;
            for (HoleLoop& loop : result.loops) loops.append(loopToDict(std::move(loop)));
            py::dict out;
            out["boundary_probability"] = toNumpy(std::move(result.probability));
            out["hole_id"] = toNumpy(std::move(result.holeId));
            out["spacing"] = result.spacing;
            out["normals_estimated"] = result.normalsEstimated;
            out["sampling_regularity"] = result.samplingRegularity;
            out["subset_rows"] = toNumpy(std::move(result.subsetRows));
            out["loops"] = loops;
            return out;
        },
        py::arg("positions").noconvert(), py::arg("normals").noconvert() = py::none(),
        py::arg("threshold") = defaults.loops.threshold, py::arg("k") = defaults.boundary.k,
        py::arg("min_points") = defaults.loops.minPoints, py::arg("min_perimeter") = defaults.loops.minPerimeter,
        py::arg("link_radius") = defaults.loops.linkRadius, py::arg("angle_weight") = defaults.boundary.angleWeight,
        py::arg("half_disc_weight") = defaults.boundary.halfDiscWeight,
        py::arg("shape_weight") = defaults.boundary.shapeWeight, py::arg("gate_radius") = defaults.loops.gateRadius,
        py::arg("peel_radius") = defaults.loops.peelRadius, py::arg("undecided_score") = defaults.classify.undecidedScore,
        py::arg("normal_k") = defaults.normals.k, py::arg("min_regularity") = defaults.regularity.minRegularity,
        py::arg("exclusion_radius") = defaults.regularity.exclusionRadius,
        py::arg("reverse_from") = defaults.boundary.reverseFrom, py::arg("progress") = py::none(),
        "Hole detection: a dict with boundary_probability (N,) float32, hole_id (N,) int32, spacing, "
        "normals_estimated, sampling_regularity, subset_rows (the rows detection ran on when the sampling was "
        "irregular, else empty) and loops (dicts with id, kind, points, perimeter, diameter, area, ...).");
}

}  // namespace mend::python
