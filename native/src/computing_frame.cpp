// The computing frame: the pipeline works in a centred, spacing-scaled copy of the cloud and
// maps its results back (see ComputingFrame in pipeline.h).
#include "computing_frame.h"

#include "mend/geometry/spacing.h"

#include <cmath>

namespace mend {
namespace frames {

/// A loop's lengths from the computing frame to scene units.
void loopToScene(HoleLoop& loop, const ComputingFrame& frame) {
    const double s = frame.scale;
    loop.perimeter *= s, loop.diameter *= s, loop.area *= s * s, loop.spacing *= s;
    loop.centroid = loop.centroid * s + frame.centre;
}

/// A loop's lengths from scene units into the computing frame.
void loopToFrame(HoleLoop& loop, const ComputingFrame& frame) {
    const double s = frame.scale;
    loop.perimeter /= s, loop.diameter /= s, loop.area /= s * s, loop.spacing /= s;
    loop.centroid = (loop.centroid - frame.centre) / s;
}

/// The cloud with its positions in the frame (normals and attributes as they are).
PointCloud framedCloud(const PointCloud& input, const ComputingFrame& frame) {
    PointCloud framed;
    framed.positions = frame.toFrame(input.positions);
    framed.normals = input.normals;
    framed.attributes = input.attributes;
    return framed;
}

DetectionResult detectionInFrame(DetectionResult detection, const ComputingFrame& frame) {
    detection.spacing /= frame.scale;
    for (HoleLoop& loop : detection.loops) loopToFrame(loop, frame);
    detection.tree.reset();  // built over the scene's positions
    return detection;
}

/// The options with their scene-unit lengths (the hole choice's diameters) in the frame.
FillOptions optionsInFrame(FillOptions options, const ComputingFrame& frame) {
    options.select.minDiameter /= frame.scale;
    options.select.maxDiameter /= frame.scale;
    return options;
}

/// A fill computed in the frame, back in scene units: the input rows are `input`'s own (bit
/// for bit), the new rows and every length mapped back.
void resultToScene(FillResult& result, const PointCloud& input, const ComputingFrame& frame) {
    const double s = frame.scale;
    const Eigen::Index n = static_cast<Eigen::Index>(input.size());
    PointCloud& cloud = result.cloud;
    const Eigen::Index added = cloud.positions.rows() - n;
    cloud.positions.topRows(n) = input.positions;
    cloud.positions.bottomRows(added) = frame.toScene(cloud.positions.bottomRows(added));
    // Precision columns of the coordinates (a PLY's double x) follow the new rows' positions.
    static const char* coordinates[] = {"x", "y", "z"};
    for (int axis = 0; axis < 3; ++axis) {
        Attribute* column = cloud.find(coordinates[axis]);
        if (!column || column->components != 1) continue;
        for (Eigen::Index i = n; i < cloud.positions.rows(); ++i)
            column->set(static_cast<std::size_t>(i), 0, cloud.positions(i, axis));
    }
    if (Attribute* detail = cloud.find("detail"); detail && detail->type == ScalarType::Float32)
        for (std::size_t i = 0; i < cloud.size(); ++i) detail->data<float>()[i] *= static_cast<float>(s);
    result.spacing *= s;
    for (HoleLoop& loop : result.loops) loopToScene(loop, frame);
    for (FilledHole& hole : result.holes) {
        loopToScene(hole.loop, frame);
        HolePatchStats& patch = hole.patch;
        patch.variance *= s * s, patch.curvature /= s, patch.offset *= s, patch.spacing *= s;
        hole.detail.energyStart *= s * s, hole.detail.energyEnd *= s * s;
    }
}

}  // namespace frames

RowMatrixX3f ComputingFrame::toFrame(const RowMatrixX3f& scene) const {
    RowMatrixX3f framed(scene.rows(), 3);
    for (Eigen::Index i = 0; i < scene.rows(); ++i)
        for (int axis = 0; axis < 3; ++axis)
            framed(i, axis) = static_cast<float>((double(scene(i, axis)) - centre[axis]) / scale);
    return framed;
}

RowMatrixX3f ComputingFrame::toScene(const RowMatrixX3f& framed) const {
    RowMatrixX3f scene(framed.rows(), 3);
    for (Eigen::Index i = 0; i < framed.rows(); ++i)
        for (int axis = 0; axis < 3; ++axis)
            scene(i, axis) = static_cast<float>(double(framed(i, axis)) * scale + centre[axis]);
    return scene;
}

ComputingFrame computingFrame(const RowMatrixX3f& positions) {
    ComputingFrame frame;
    if (positions.rows() < 2 || !positions.allFinite()) return frame;
    const Eigen::RowVector3d low = positions.colwise().minCoeff().cast<double>();
    const Eigen::RowVector3d high = positions.colwise().maxCoeff().cast<double>();
    const double extent = (high - low).maxCoeff();
    if (!(extent > 0.0)) return frame;
    const Eigen::Vector3d middle = (0.5 * (low + high)).transpose();
    if (middle.norm() > extent) frame.centre = middle;
    // First into the unit box by a power of two (exact), where squared distances neither
    // overflow nor underflow in float; the spacing measured there sets the frame's scale.
    ComputingFrame unit = frame;
    unit.scale = std::ldexp(1.0, std::ilogb(extent) + 1);
    const double spacing = meanSpacing(KdTree(unit.toFrame(positions))) * unit.scale;
    if (!(spacing > 0.0) || !std::isfinite(spacing)) return unit;
    frame.scale = std::ldexp(1.0, static_cast<int>(std::lround(std::log2(spacing))));
    return frame;
}

DetectionResult detectHolesScaleFree(const PointCloud& cloud, const DetectOptions& options, Interrupter* interrupter) {
    cloud.validate();
    const ComputingFrame frame = computingFrame(cloud.positions);
    if (frame.identity()) return detectHoles(cloud, options, interrupter);
    PointCloud framed;
    framed.positions = frame.toFrame(cloud.positions);
    framed.normals = cloud.normals;
    DetectionResult detection = detectHoles(framed, options, interrupter);
    detection.spacing *= frame.scale;
    for (HoleLoop& loop : detection.loops) frames::loopToScene(loop, frame);
    detection.tree.reset();  // built over the framed positions
    return detection;
}

}  // namespace mend
