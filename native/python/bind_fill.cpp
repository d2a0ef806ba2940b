// mend._native.fill_holes: the hole-filling pipeline on numpy arrays. Attributes stay in Python:
// the call returns, for each new point, its nearest input points, and mend.api.fill extends the
// columns from them (so any dtype and width works without marshalling columns through C++).
#include "bindings.h"

#include "mend/pipeline.h"

#include <functional>
#include <map>
#include <optional>

namespace mend::python {

namespace {

/// The stage options mend.fill_holes(**stage_options) takes, by name: each sets one field of
/// FillOptions and reads its default. One table, so the module can publish the names and the
/// defaults (fill_stage_options(), fill_stage_defaults()) and the add-on's panel cannot drift
/// from what the library accepts or starts from.
struct StageOption {
    std::function<void(FillOptions&, const py::handle&)> set;
    std::function<py::object(FillOptions&)> get;
};

const std::map<std::string, StageOption>& stageSetters() {
    auto real = [](auto get) {
        return StageOption{[get](FillOptions& o, const py::handle& v) { get(o) = v.cast<double>(); },
                           [get](FillOptions& o) -> py::object { return py::float_(get(o)); }};
    };
    auto integer = [](auto get) {
        return StageOption{[get](FillOptions& o, const py::handle& v) { get(o) = v.cast<int>(); },
                           [get](FillOptions& o) -> py::object { return py::int_(get(o)); }};
    };
    auto flag = [](auto get) {
        return StageOption{[get](FillOptions& o, const py::handle& v) { get(o) = v.cast<bool>(); },
                           [get](FillOptions& o) -> py::object { return py::bool_(get(o)); }};
    };
    static const std::map<std::string, StageOption> table = {
        // influence region
        {"alpha", real([](FillOptions& o) -> double& { return o.smooth.influence.alpha; })},
        {"beta", real([](FillOptions& o) -> double& { return o.smooth.influence.beta; })},
        {"base_offset", real([](FillOptions& o) -> double& { return o.smooth.influence.baseOffset; })},
        {"roughness_gain", real([](FillOptions& o) -> double& { return o.smooth.influence.roughnessGain; })},
        {"min_offset", real([](FillOptions& o) -> double& { return o.smooth.influence.minOffset; })},
        {"max_offset", real([](FillOptions& o) -> double& { return o.smooth.influence.maxOffset; })},
        {"graph_k", integer([](FillOptions& o) -> int& { return o.smooth.influence.graphK; })},
        {"max_edge", real([](FillOptions& o) -> double& { return o.smooth.influence.maxEdge; })},
        {"min_normal_cos", real([](FillOptions& o) -> double& { return o.smooth.influence.minNormalCos; })},
        {"min_rim_normal_cos", real([](FillOptions& o) -> double& { return o.smooth.influence.minRimNormalCos; })},
        {"one_sided_rim", real([](FillOptions& o) -> double& { return o.smooth.influence.oneSidedRim; })},
        // multi-level RBF
        {"finest_support", real([](FillOptions& o) -> double& { return o.smooth.rbf.finestSupport; })},
        {"coarsest_support", real([](FillOptions& o) -> double& { return o.smooth.rbf.coarsestSupport; })},
        {"cells_per_support", real([](FillOptions& o) -> double& { return o.smooth.rbf.cellsPerSupport; })},
        {"fit_support", real([](FillOptions& o) -> double& { return o.smooth.rbf.fitSupport; })},
        {"min_quadric_points", integer([](FillOptions& o) -> int& { return o.smooth.rbf.minQuadricPoints; })},
        {"sheet_normal_cos", real([](FillOptions& o) -> double& { return o.smooth.rbf.sheetNormalCos; })},
        {"tangent_terms", flag([](FillOptions& o) -> bool& { return o.smooth.rbf.tangentTerms; })},
        {"region_quadric", flag([](FillOptions& o) -> bool& { return o.smooth.rbf.regionQuadric; })},
        {"average_normals", flag([](FillOptions& o) -> bool& { return o.smooth.rbf.averageNormals; })},
        {"regularization", real([](FillOptions& o) -> double& { return o.smooth.rbf.regularization; })},
        {"shape_regularization", real([](FillOptions& o) -> double& { return o.smooth.shapeRegularization; })},
        {"shape_ratio_limit", real([](FillOptions& o) -> double& { return o.smooth.shapeRatioLimit; })},
        {"shape_window", real([](FillOptions& o) -> double& { return o.smooth.shapeWindow; })},
        {"coarse_regularization", real([](FillOptions& o) -> double& { return o.smooth.rbf.coarseRegularization; })},
        {"max_levels", integer([](FillOptions& o) -> int& { return o.smooth.rbf.maxLevels; })},
        // resampling
        {"voxel_size", real([](FillOptions& o) -> double& { return o.smooth.resample.voxelSize; })},
        {"band_voxels", real([](FillOptions& o) -> double& { return o.smooth.resample.bandVoxels; })},
        {"min_input_distance", real([](FillOptions& o) -> double& { return o.smooth.resample.minInputDistance; })},
        {"density_radius", real([](FillOptions& o) -> double& { return o.smooth.resample.densityRadius; })},
        {"hover_cos", real([](FillOptions& o) -> double& { return o.smooth.resample.hoverCos; })},
        {"weak_gradient", real([](FillOptions& o) -> double& { return o.smooth.resample.weakGradient; })},
        {"disk_packing", real([](FillOptions& o) -> double& { return o.smooth.resample.diskPacking; })},
        {"parallel_holes", flag([](FillOptions& o) -> bool& { return o.smooth.parallelHoles; })},
        // detection (when the fill detects its own holes)
        {"threshold", real([](FillOptions& o) -> double& { return o.detect.loops.threshold; })},
        {"k", integer([](FillOptions& o) -> int& { return o.detect.boundary.k; })},
        {"min_points", integer([](FillOptions& o) -> int& { return o.detect.loops.minPoints; })},
        {"min_perimeter", real([](FillOptions& o) -> double& { return o.detect.loops.minPerimeter; })},
        {"link_radius", real([](FillOptions& o) -> double& { return o.detect.loops.linkRadius; })},
        {"angle_weight", real([](FillOptions& o) -> double& { return o.detect.boundary.angleWeight; })},
        {"half_disc_weight", real([](FillOptions& o) -> double& { return o.detect.boundary.halfDiscWeight; })},
        {"shape_weight", real([](FillOptions& o) -> double& { return o.detect.boundary.shapeWeight; })},
        {"gate_radius", real([](FillOptions& o) -> double& { return o.detect.loops.gateRadius; })},
        {"peel_radius", real([](FillOptions& o) -> double& { return o.detect.loops.peelRadius; })},
        {"undecided_score", real([](FillOptions& o) -> double& { return o.detect.classify.undecidedScore; })},
        {"normal_k", integer([](FillOptions& o) -> int& { return o.detect.normals.k; })},
        {"min_regularity", real([](FillOptions& o) -> double& { return o.detect.regularity.minRegularity; })},
        {"exclusion_radius", real([](FillOptions& o) -> double& { return o.detect.regularity.exclusionRadius; })},
        {"reverse_from", real([](FillOptions& o) -> double& { return o.detect.boundary.reverseFrom; })},
        // detail
        {"detail_normals", flag([](FillOptions& o) -> bool& { return o.reestimateDetailNormals; })},
        {"detail_iterations", integer([](FillOptions& o) -> int& { return o.detailStage.synthesis.maxIterations; })},
        {"constraint_weight", real([](FillOptions& o) -> double& { return o.detailStage.synthesis.constraintWeight; })},
        {"detail_k", integer([](FillOptions& o) -> int& { return o.detailStage.texture.k; })},
        {"curvature_k", integer([](FillOptions& o) -> int& { return o.detailStage.texture.curvatureK; })},
        {"base_k", integer([](FillOptions& o) -> int& { return o.detailStage.texture.baseK; })},
        {"compensate_curvature", flag([](FillOptions& o) -> bool& { return o.detailStage.texture.compensateCurvature; })},
        {"cluster_scale", real([](FillOptions& o) -> double& { return o.detailStage.units.clusterScale; })},
        {"overlap_scale", real([](FillOptions& o) -> double& { return o.detailStage.units.overlapScale; })},
        {"coarse_cluster_scale", real([](FillOptions& o) -> double& { return o.detailStage.coarseClusterScale; })},
        {"coarse_iterations", integer([](FillOptions& o) -> int& { return o.detailStage.coarseIterations; })},
        {"coarse_source_grids", integer([](FillOptions& o) -> int& { return o.detailStage.coarseSourceGrids; })},
        {"initial_weight", real([](FillOptions& o) -> double& { return o.detailStage.synthesis.initialWeight; })},
        {"grid_resolution", integer([](FillOptions& o) -> int& { return o.detailStage.grid.resolution; })},
        // k of eq. 3 for the source grids and the target grids alike (the grids are compared
        // node by node, so both must average the same neighbourhoods).
        {"node_neighbors", StageOption{[](FillOptions& o, const py::handle& v) {
             o.detailStage.grid.nodeNeighbors = o.detailStage.synthesis.nodeNeighbors = v.cast<int>();
         }, [](FillOptions& o) -> py::object { return py::int_(o.detailStage.grid.nodeNeighbors); }}},
        {"robust", flag([](FillOptions& o) -> bool& { return o.detailStage.synthesis.robust; })},
        {"robust_exponent", real([](FillOptions& o) -> double& { return o.detailStage.synthesis.robustExponent; })},
        {"candidates", integer([](FillOptions& o) -> int& { return o.detailStage.synthesis.candidates; })},
        {"displacement", StageOption{[](FillOptions& o, const py::handle& v) {
             const std::string name = v.cast<std::string>();
             if (name == "relief") o.detailStage.displacement = DisplacementSource::Relief;
             else if (name == "integrated_detail") o.detailStage.displacement = DisplacementSource::IntegratedDetail;
             else if (name == "detail_texture") o.detailStage.displacement = DisplacementSource::DetailTexture;
             else throw InputError("fill_holes: displacement must be 'relief', 'integrated_detail' or 'detail_texture', got '" +
                                   name + "'");
         }, [](FillOptions& o) -> py::object {
             switch (o.detailStage.displacement) {
                 case DisplacementSource::Relief: return py::str("relief");
                 case DisplacementSource::IntegratedDetail: return py::str("integrated_detail");
                 default: return py::str("detail_texture");
             }
         }}},
        {"max_source_grids", integer([](FillOptions& o) -> int& { return o.detailStage.maxSourceGrids; })},
        {"bound_amplitude", flag([](FillOptions& o) -> bool& { return o.detailStage.boundAmplitude; })},
        {"max_amplitude_gain", real([](FillOptions& o) -> double& { return o.detailStage.maxAmplitudeGain; })},
        {"rotations", integer([](FillOptions& o) -> int& { return o.detailStage.synthesis.rotations; })},
        {"consistent_frames", flag([](FillOptions& o) -> bool& { return o.detailStage.consistentFrames; })},
        {"rim_correction", flag([](FillOptions& o) -> bool& { return o.detailStage.rimCorrection; })},
        {"measure_rim_height", flag([](FillOptions& o) -> bool& { return o.detailStage.measureRimHeight; })},
        {"relief_on_patch", flag([](FillOptions& o) -> bool& { return o.detailStage.reliefOnPatch; })},
        {"rim_taper", real([](FillOptions& o) -> double& { return o.detailStage.rimTaper; })},
        {"match_on_relief", flag([](FillOptions& o) -> bool& { return o.detailStage.matchOnRelief; })},
        {"propagate_initialization", flag([](FillOptions& o) -> bool& { return o.detailStage.synthesis.propagateInitialization; })},
        {"histogram_matching", flag([](FillOptions& o) -> bool& { return o.detailStage.synthesis.histogramMatching; })},
        {"detail_on_every_point", flag([](FillOptions& o) -> bool& { return o.detailOnEveryPoint; })},
        {"histogram_feather", real([](FillOptions& o) -> double& { return o.detailStage.synthesis.histogramFeather; })},
        {"histogram_feather_depth", real([](FillOptions& o) -> double& { return o.detailStage.synthesis.histogramFeatherDepth; })},
    };
    return table;
}

/// Applies the stage options given by name (mend.fill_holes(**stage_options)).
void applyStageOptions(FillOptions& options, const py::dict& stage) {
    const auto& setters = stageSetters();
    for (const auto& [key, value] : stage) {
        const std::string name = py::str(key);
        const auto found = setters.find(name);
        if (found == setters.end()) throw InputError("fill_holes: unknown stage option '" + name + "'");
        found->second.set(options, value);
    }
}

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
    out["rbf_centres"] = hole.patch.rbfCentres;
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
    out["detail_seconds"] = hole.detail.timings.total;
    out["detail_error"] = hole.detail.error;
    return out;
}

}  // namespace

void bind_fill(py::module_& module) {
    module.def(
        "fill_stage_options",
        [] {
            std::vector<std::string> names;
            for (const auto& entry : stageSetters()) names.push_back(entry.first);
            return names;
        },
        "The names mend.fill_holes(**stage_options) accepts (sorted).");
    module.def(
        "fill_stage_defaults",
        [] {
            FillOptions defaults;
            py::dict out;
            for (const auto& [name, option] : stageSetters()) out[py::str(name)] = option.get(defaults);
            return out;
        },
        "The library's default of each stage option, by name.");
    module.def(
        "fill_holes",
        [](PointsRef positions, std::optional<PointsRef> normals, bool detail, const std::string& detailOperator,
           std::vector<int32_t> holes,
           double minDiameter, double maxDiameter, bool includeBorders, uint64_t seed, int attributeK,
           const py::dict& stageOptions, const py::object& progress) {
            Interrupter* interrupter = interrupterFrom(progress);
            FillOptions options;
            options.detail = detail;
            if (detailOperator == "trilateral") options.detailOperator = DetailOperator::Trilateral;
            else if (detailOperator == "laplacian") options.detailOperator = DetailOperator::Laplacian;
            else throw InputError("fill_holes: operator must be 'trilateral' or 'laplacian', got '" + detailOperator + "'");
            options.select.ids = std::move(holes);
            options.select.minDiameter = minDiameter;
            options.select.maxDiameter = maxDiameter;
            options.select.includeBorders = includeBorders;
            options.seed = seed;
            options.attributeK = attributeK;
            applyStageOptions(options, stageOptions);
            FillResult result;
            Neighborhoods nearest;
            {
                py::gil_scoped_release release;
                const PointCloud cloud = cloudFrom(positions, normals);
                result = fillHoles(cloud, options, interrupter);
                const Eigen::Index added = result.cloud.positions.rows() - positions.rows();
                const KdTree tree(cloud.positions);
                nearest = tree.knn(result.cloud.positions.bottomRows(added), std::max(1, attributeK));
            }
            const std::size_t added = result.cloud.size() - result.inputPoints;
            const std::size_t k = added ? nearest.indices.size() / added : 0;
            py::array_t<int32_t> nearestArray({static_cast<py::ssize_t>(added), static_cast<py::ssize_t>(k)});
            std::copy(nearest.indices.begin(), nearest.indices.end(), nearestArray.mutable_data());
            const Attribute* filled = result.cloud.find("filled");
            const Attribute* holeId = result.cloud.find("hole_id");
            const Attribute* detailAttribute = result.cloud.find("detail");
            py::array_t<float> detailArray(static_cast<py::ssize_t>(result.cloud.size()));
            std::copy(detailAttribute->data<float>(), detailAttribute->data<float>() + result.cloud.size(),
                      detailArray.mutable_data());
            py::array_t<uint8_t> filledArray(static_cast<py::ssize_t>(result.cloud.size()));
            py::array_t<int32_t> holeIdArray(static_cast<py::ssize_t>(result.cloud.size()));
            std::copy(filled->data<uint8_t>(), filled->data<uint8_t>() + result.cloud.size(), filledArray.mutable_data());
            std::copy(holeId->data<int32_t>(), holeId->data<int32_t>() + result.cloud.size(), holeIdArray.mutable_data());
            py::list stats;
            for (const FilledHole& hole : result.holes) stats.append(statsToDict(hole));
            py::dict timings;
            for (const StageTiming& timing : result.timings) timings[py::str(timing.name)] = timing.seconds;
            py::dict out;
            out["positions"] = toNumpy(std::move(result.cloud.positions));
            out["normals"] = toNumpy(std::move(result.cloud.normals));
            out["filled"] = filledArray;
            out["hole_id"] = holeIdArray;
            out["detail"] = detailArray;
            out["nearest"] = nearestArray;
            out["holes"] = stats;
            out["timings"] = timings;
            out["spacing"] = result.spacing;
            out["loops_detected"] = result.loops.size();
            out["sampling_regularity"] = result.samplingRegularity;
            out["detection_rows"] = result.subsetPoints > 0 ? result.subsetPoints : result.inputPoints;
            return out;
        },
        py::arg("positions").noconvert(), py::arg("normals").noconvert() = py::none(), py::arg("detail") = true,
        py::arg("operator") = "trilateral",
        py::arg("holes") = std::vector<int32_t>{}, py::arg("min_diameter") = 0.0,
        py::arg("max_diameter") = std::numeric_limits<double>::infinity(), py::arg("include_borders") = false,
        py::arg("seed") = 0, py::arg("attribute_k") = 4, py::arg("stage_options") = py::dict(),
        py::arg("progress") = py::none(),
        "Hole filling: a dict with positions (N+M, 3), normals (N+M, 3), filled (N+M,) uint8, hole_id "
        "(N+M,) int32, detail (N+M,) float32, nearest (M, k) int32 (nearest input points of each new point), holes (per-hole "
        "dicts), timings (stage -> seconds), spacing, loops_detected.");
}

}  // namespace mend::python
