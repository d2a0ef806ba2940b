// mend._native.fill_holes and fill_detected_holes: the hole-filling pipeline on numpy arrays.
// The cloud's attribute columns go through the library, which extends them to the new points
// by its one rule (mend::extendAttributes).
#include "bindings.h"

#include "mend/pipeline.h"

#include <optional>

namespace mend::python {

namespace {

using Columns = std::vector<std::pair<std::string, py::array>>;

py::dict statsToDict(const FilledHole& hole) {
    py::dict out;
    out["id"] = hole.loop.id;
    out["kind"] = hole.loop.kind();
    out["rim_points"] = hole.loop.points.size();
    out["perimeter"] = hole.loop.perimeter;
    out["diameter"] = hole.loop.diameter;
    out["area"] = hole.loop.area;
    out["added"] = hole.patch.added;
    out["region_points"] = hole.patch.regionPoints;
    out["variance"] = hole.patch.variance;
    out["shape_ratio"] = hole.patch.shapeRatio;
    out["coarse_regularization"] = hole.patch.coarseRegularization;
    out["curvature"] = hole.patch.curvature;
    out["offset"] = hole.patch.offset;
    out["spacing"] = hole.patch.spacing;
    out["rbf_levels"] = hole.patch.rbfLevels;
    out["rbf_centers"] = hole.patch.rbfCenters;
    out["shape"] = hole.patch.shape;
    out["quadric_residual"] = hole.patch.quadricResidual;
    out["shape_reason"] = hole.patch.shapeReason;
    out["voxels"] = hole.patch.voxels;
    out["region_seconds"] = hole.patch.regionSeconds;
    out["rbf_seconds"] = hole.patch.rbfSeconds;
    out["resample_seconds"] = hole.patch.resampleSeconds;
    out["error"] = hole.patch.error;
    out["detail"] = hole.detail.ran;
    out["detail_iterations"] = hole.detail.iterations;
    out["detail_source_grids"] = hole.detail.sourceGrids;
    out["detail_units"] = hole.detail.units;
    out["detail_energy_start"] = hole.detail.energyStart;
    out["detail_energy_end"] = hole.detail.energyEnd;
    out["detail_mean_displacement"] = hole.detail.meanDisplacement;
    out["detail_amplitude_scale"] = hole.detail.amplitudeScale;
    out["detail_relief"] = hole.detail.relief;
    out["detail_low_pass_left"] = hole.detail.lowPassLeft;
    out["detail_amplitude"] = hole.detail.amplitude;
    out["detail_fallback"] = hole.detail.fallback;
    out["detail_seconds"] = hole.detail.timings.total;
    out["detail_error"] = hole.detail.error;
    return out;
}

}  // namespace

/// The options and the hole choice of one call.
FillOptions fillOptions(const py::dict& options, std::vector<int32_t> holes, double minDiameter, double maxDiameter) {
    FillOptions fill = optionsFrom(options, OptionScope::Fill);
    if (!(minDiameter >= 0.0) || !(maxDiameter >= minDiameter))
        throw InputError("min_diameter and max_diameter must satisfy 0 <= min_diameter <= max_diameter");
    fill.select.ids = std::move(holes);
    fill.select.minDiameter = minDiameter;
    fill.select.maxDiameter = maxDiameter;
    return fill;
}

PointCloud cloudWithColumns(PointsRef positions, const std::optional<PointsRef>& normals, const Columns& columns) {
    PointCloud cloud = cloudFrom(positions, normals);
    for (const auto& [name, array] : columns) cloud.attributes.push_back(attributeFromNumpy(name, array, cloud.size()));
    return cloud;
}

/// The result as Python data: the cloud's arrays (moved), per-hole stats and timings.
py::dict resultToDict(FillResult&& result) {
    py::dict out;
    py::list stats;
    for (const FilledHole& hole : result.holes) stats.append(statsToDict(hole));
    py::dict timings;
    for (const StageTiming& timing : result.timings) timings[py::str(timing.name)] = timing.seconds;
    py::list columns;
    for (Attribute& attribute : result.cloud.attributes) {
        std::string name = attribute.name;
        columns.append(py::make_tuple(name, attributeToNumpy(std::move(attribute))));
    }
    out["positions"] = toNumpy(std::move(result.cloud.positions));
    out["normals"] = toNumpy(std::move(result.cloud.normals));
    out["attributes"] = columns;
    out["holes"] = stats;
    out["timings"] = timings;
    out["spacing"] = result.spacing;
    out["loops_detected"] = result.loops.size();
    out["closure"] = result.closure;
    py::list leftOpen;
    for (const auto& [id, why] : result.leftOpen) {
        const HoleLoop& loop = result.loops[static_cast<std::size_t>(id)];
        py::dict item;
        item["id"] = id;
        item["kind"] = loop.kind();
        item["points"] = loop.points.size();
        item["diameter"] = loop.diameter;
        item["reason"] = why;
        leftOpen.append(item);
    }
    out["left_open"] = leftOpen;
    py::list warnings;
    for (const std::string& warning : result.warnings) warnings.append(warning);
    out["warnings"] = warnings;
    out["sampling_regularity"] = result.samplingRegularity;
    out["detection_rows"] = result.subsetPoints > 0 ? result.subsetPoints : result.inputPoints;
    return out;
}

namespace {

// The return value both fill bindings describe (a macro so that it joins their docstrings).
#define MEND_FILL_RESULT_DOC                                                                                           \
    "a dict with positions (N+M, 3), normals (N+M, 3), attributes [(name, column)] (the input's, extended to the new " \
    "rows, then filled uint8, hole_id int32 and detail float32), holes (per-hole dicts), timings (stage -> seconds), " \
    "spacing, loops_detected, closure, left_open (the loops not filled: id, kind, points, diameter, reason), "         \
    "warnings (what the caller should know about the input: re-oriented normals, ...), "                               \
    "sampling_regularity and detection_rows."

}  // namespace

void bind_fill(py::module_& module) {
    module.def(
        "fill_holes",
        [](PointsRef positions, std::optional<PointsRef> normals, const Columns& columns, std::vector<int32_t> holes,
           double minDiameter, double maxDiameter, const py::dict& options, const py::object& progress) {
            Interrupter* interrupter = interrupterFrom(progress);
            const FillOptions fill = fillOptions(options, std::move(holes), minDiameter, maxDiameter);
            FillResult result;
            {
                PointCloud cloud = cloudWithColumns(positions, normals, columns);
                py::gil_scoped_release release;
                result = fillHoles(cloud, fill, interrupter);
            }
            return resultToDict(std::move(result));
        },
        py::arg("positions").noconvert(), py::arg("normals").noconvert() = py::none(),
        py::arg("attributes") = Columns{}, py::arg("holes") = std::vector<int32_t>{}, py::arg("min_diameter") = 0.0,
        py::arg("max_diameter") = std::numeric_limits<double>::infinity(), py::arg("options") = py::dict(),
        py::arg("progress") = py::none(),
        "Hole filling (detection, then the fill) with the options {name: value} of options(): " MEND_FILL_RESULT_DOC);
    module.def(
        "fill_detected_holes",
        [](PointsRef positions, std::optional<PointsRef> normals, const Columns& columns,
           const std::shared_ptr<DetectionResult>& detection, std::vector<int32_t> holes, double minDiameter,
           double maxDiameter, const py::dict& options, const py::object& progress) {
            if (!detection) throw InputError("fill_detected_holes needs the Detection of detect_holes");
            Interrupter* interrupter = interrupterFrom(progress);
            const FillOptions fill = fillOptions(options, std::move(holes), minDiameter, maxDiameter);
            FillResult result;
            {
                PointCloud cloud = cloudWithColumns(positions, normals, columns);
                py::gil_scoped_release release;
                result = fillDetectedHoles(cloud, *detection, fill, interrupter);
            }
            return resultToDict(std::move(result));
        },
        py::arg("positions").noconvert(), py::arg("normals").noconvert() = py::none(),
        py::arg("attributes") = Columns{}, py::arg("detection"), py::arg("holes") = std::vector<int32_t>{},
        py::arg("min_diameter") = 0.0, py::arg("max_diameter") = std::numeric_limits<double>::infinity(),
        py::arg("options") = py::dict(), py::arg("progress") = py::none(),
        "Fills the loops of a Detection of the same cloud (detection already ran: its options are not "
        "used): " MEND_FILL_RESULT_DOC);
}

}  // namespace mend::python
