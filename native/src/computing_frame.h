// The computing frame's conversions (private to native/src: used by pipeline.cpp, defined in
// computing_frame.cpp): detections and options into the frame, results back to scene units.
#pragma once

#include "mend/pipeline.h"

#include <memory>

namespace mend::frames {

/// The computing frame of a cloud and a kd-tree over its positions in that frame, built once:
/// choosing the frame measures the spacing on it, detection and the fill search it.
struct FramedTree {
    ComputingFrame frame;
    std::shared_ptr<const KdTree> tree;  ///< points(): the positions in `frame`
};
/// computingFrame(positions) with the tree (finite positions; any count).
FramedTree framedTree(const RowMatrixX3f& positions);

/// A loop's lengths from the computing frame to scene units, and back.
void loopToScene(HoleLoop& loop, const ComputingFrame& frame);
void loopToFrame(HoleLoop& loop, const ComputingFrame& frame);
/// A detection of the scene's cloud in the frame's units.
DetectionResult detectionInFrame(DetectionResult detection, const ComputingFrame& frame);
/// The options whose values are lengths in scene units (hole diameters) in the frame's units.
FillOptions optionsInFrame(FillOptions options, const ComputingFrame& frame);
/// A fill made in the frame back in scene units: the input's own rows restored bit for bit.
void resultToScene(FillResult& result, const PointCloud& input, const ComputingFrame& frame);

}  // namespace mend::frames
