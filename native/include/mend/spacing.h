// Sampling density: the paper's |E|, the mean distance of a point to its nearest neighbour; and
// coincident samples, which would make it zero.
#pragma once

#include "mend/neighbors.h"

#include <vector>

namespace mend {

/// Mean distance of each point to its nearest other point (|E| in the paper).
/// @param[in] tree kd-tree over the cloud
/// Returns 0 for fewer than two points. Coincident duplicates count with distance 0.
double meanSpacing(const KdTree& tree);

/// The same from precomputed neighbourhoods of every point (itself excluded, nearest first).
double meanSpacing(const Neighborhoods& neighbors);

/// Per-point distance to the nearest other point (the input of meanSpacing).
std::vector<float> nearestDistances(const KdTree& tree);

/// Groups of coincident points: samples on top of each other (the duplicates of overlapping scan
/// passes, or of a merge), which carry no separate information about the surface. All three
/// vectors are empty when no two points coincide (each point is its own group).
struct CoincidentPoints {
    /// Per point, its group's representative: the group's smallest index (itself when alone).
    std::vector<int32_t> representative;
    /// The representatives in increasing order: one point per group, the distinct samples.
    std::vector<int32_t> distinct;
    /// Per point, the position of its group's representative in `distinct`.
    std::vector<int32_t> distinctIndex;

    /// Whether any two points coincide.
    bool any() const { return distinct.size() < representative.size(); }
};

/// Joins each point with every point within tolerance[i] of it (and, transitively, their
/// groups). Only points whose nearest other point is that close are searched, so a cloud without
/// coincident points costs one pass over `nearestDistance`.
/// @param[in] tree kd-tree over the cloud
/// @param[in] nearestDistance distance of each point to its nearest other point
/// @param[in] tolerance per point, the distance up to which another point coincides with it
/// Throws InputError when the sizes do not match the tree.
CoincidentPoints findCoincidentPoints(const KdTree& tree, const std::vector<float>& nearestDistance,
                                      const std::vector<float>& tolerance);

}  // namespace mend
