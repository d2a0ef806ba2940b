// Sampling density: the paper's |E|, the mean distance of a point to its nearest neighbour.
#pragma once

#include "mend/geometry/neighbors.h"

namespace mend {

/// Mean distance of each point to its nearest other point (|E| in the paper).
/// @param[in] tree kd-tree over the cloud
/// Returns 0 for fewer than two points. Coincident duplicates count with distance 0.
double meanSpacing(const KdTree& tree);

/// The same from precomputed neighbourhoods of every point (itself excluded, nearest first).
double meanSpacing(const Neighborhoods& neighbors);

/// Per-point distance to the nearest other point (the input of meanSpacing).
std::vector<float> nearestDistances(const KdTree& tree);

}  // namespace mend
