// The computing frame: the pipeline works in a centred, spacing-scaled copy of the cloud and
// maps its results back (see ComputingFrame in pipeline.h).
#include "computing_frame.h"

#include "mend/geometry/spacing.h"

#include <cmath>
#include <limits>
#include <memory>
#include <random>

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

DetectionResult detectionInFrame(DetectionResult detection, const ComputingFrame& frame) {
    detection.spacing /= frame.scale;
    for (HoleLoop& loop : detection.loops) loopToFrame(loop, frame);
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

namespace {

// The frame's scale is the power of two nearest the mean spacing (in log scale). It is read
// from this many sampled rows when their mean leaves no doubt about that power (farther from
// the rounding boundary than kSpacingDoubt standard errors), else from every row.
constexpr std::size_t kSpacingSamples = 65'536;
constexpr double kSpacingDoubt = 8.0;

/// lround(log2(meanSpacing(tree) * unitScale)), for a tree of at least two points.
long spacingExponent(const KdTree& tree, double unitScale) {
    const std::size_t n = tree.size();
    if (n > kSpacingSamples) {
        // Rows drawn at random (a fixed seed): unbiased whatever the rows' order.
        RowMatrixX3f queries(static_cast<Eigen::Index>(kSpacingSamples), 3);
        std::vector<std::size_t> rows(kSpacingSamples);
        std::mt19937_64 draw(kSpacingSamples);
        for (std::size_t k = 0; k < kSpacingSamples; ++k) {
            rows[k] = static_cast<std::size_t>(draw() % n);
            queries.row(static_cast<Eigen::Index>(k)) = tree.points().row(static_cast<Eigen::Index>(rows[k]));
        }
        const Neighborhoods nearest = tree.knn(queries, 2);
        double sum = 0.0, sum2 = 0.0;
        for (std::size_t k = 0; k < kSpacingSamples; ++k) {
            // The nearest other row: the first result unless that is the row itself.
            const int64_t first = nearest.begin(k);
            const bool self = static_cast<std::size_t>(nearest.indices[static_cast<std::size_t>(first)]) == rows[k];
            const double d = std::sqrt(double(nearest.distances2[static_cast<std::size_t>(first + (self ? 1 : 0))]));
            sum += d, sum2 += d * d;
        }
        const double m = double(kSpacingSamples), mean = sum / m;
        const double deviation = std::sqrt(std::max(0.0, sum2 / m - mean * mean));
        const double spread = deviation / std::sqrt(m) / (mean * std::log(2.0));  // standard error of log2(mean)
        const double exponent = std::log2(mean * unitScale);
        if (mean > 0.0 && std::isfinite(exponent) &&
            std::abs(exponent - (std::floor(exponent) + 0.5)) > kSpacingDoubt * spread)
            return std::lround(exponent);
    }
    const double spacing = meanSpacing(tree) * unitScale;
    return spacing > 0.0 && std::isfinite(spacing) ? std::lround(std::log2(spacing)) : std::numeric_limits<long>::min();
}

/// Whether the tree's points are `positions` in `frame`, bit for bit.
bool pointsInFrame(const KdTree& tree, const RowMatrixX3f& positions, const ComputingFrame& frame) {
    const RowMatrixX3f& points = tree.points();
    for (Eigen::Index i = 0; i < positions.rows(); ++i)
        for (int axis = 0; axis < 3; ++axis)
            if (points(i, axis) != static_cast<float>((double(positions(i, axis)) - frame.centre[axis]) / frame.scale))
                return false;
    return true;
}

}  // namespace

namespace frames {

FramedTree framedTree(const RowMatrixX3f& positions) {
    FramedTree result;
    ComputingFrame& frame = result.frame;
    const auto identity = [&] {
        result.tree = std::make_shared<const KdTree>(positions);
        return result;
    };
    if (positions.rows() < 2 || !positions.allFinite()) return identity();
    const Eigen::RowVector3d low = positions.colwise().minCoeff().cast<double>();
    const Eigen::RowVector3d high = positions.colwise().maxCoeff().cast<double>();
    const double extent = (high - low).maxCoeff();
    if (!(extent > 0.0)) return identity();
    const Eigen::Vector3d middle = (0.5 * (low + high)).transpose();
    if (middle.norm() > extent) frame.centre = middle;
    // First into the unit box by a power of two (exact), where squared distances neither
    // overflow nor underflow in float; the spacing measured there sets the frame's scale.
    ComputingFrame unit = frame;
    unit.scale = std::ldexp(1.0, std::ilogb(extent) + 1);
    KdTree tree = KdTree::owning(unit.toFrame(positions));
    const long exponent = spacingExponent(tree, unit.scale);
    frame.scale =
        exponent == std::numeric_limits<long>::min() ? unit.scale : std::ldexp(1.0, static_cast<int>(exponent));
    // The unit box's tree scaled into the frame (a power of two: the tree built over the
    // frame's positions), unless a coordinate under- or overflows on the way.
    const double factor = unit.scale / frame.scale;
    bool scaled = false;
    if (factor <= double(std::numeric_limits<float>::max()) && factor >= double(std::numeric_limits<float>::min())) {
        tree.scaleBy(static_cast<float>(factor));
        scaled = pointsInFrame(tree, positions, frame);
    }
    result.tree = std::make_shared<const KdTree>(scaled ? std::move(tree) : KdTree::owning(frame.toFrame(positions)));
    return result;
}

}  // namespace frames

ComputingFrame computingFrame(const RowMatrixX3f& positions) { return frames::framedTree(positions).frame; }

DetectionResult detectHolesScaleFree(const PointCloud& cloud, const DetectOptions& options, Interrupter* interrupter) {
    cloud.validate();
    checkDetectionInput(cloud.positions, cloud.normals, options);
    const frames::FramedTree framed = frames::framedTree(cloud.positions);
    DetectionResult detection = detectHoles(*framed.tree, cloud.normals, options, interrupter);
    if (framed.frame.identity()) return detection;
    detection.spacing *= framed.frame.scale;
    for (HoleLoop& loop : detection.loops) frames::loopToScene(loop, framed.frame);
    return detection;
}

}  // namespace mend
