// Sampling regularity: how evenly a cloud's points are spread, and a blue-noise subset of it
// for hole detection when they are not. The boundary criteria were designed on regular
// samplings (a scanner's grid, blue noise): uniformly random (white-noise) points, as a random
// subsampling of a scan leaves them, have random gaps everywhere, the interior's boundary
// probability rises, and the loops found are those gaps. On a blue-noise subset of the same
// points the criteria see what they were designed for again.
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/interrupter.h"

#include <cmath>
#include <cstdint>
#include <vector>

namespace mend {

struct RegularityOptions {
    /// Detection runs on a blue-noise subset when the regularity (see samplingRegularity) is
    /// below this: between white noise (about 0.5) and regular samplings (0.74 for a jittered
    /// grid and up); 0 turns that off.
    double minRegularity = 0.7;
};

/// Radius of the blue-noise subset's exclusion discs that detection uses, in local density
/// spacings: it brings white noise to a regularity of about 0.72, near the floor of the clouds
/// the boundary criteria were designed on, and keeps 40% of its points.
inline constexpr double kSubsetExclusionRadius = 1.0;

/// Local density spacing of each point from the distance r_k to its k-th nearest neighbour:
/// r_k sqrt(pi / k), the spacing 1/sqrt(rho) of a uniform density rho with k points in the disc
/// of radius r_k. Unlike the nearest-neighbour distance it does not depend on how regular the
/// sampling is (white noise: nearest distance 0.5 / sqrt(rho)).
inline float densitySpacing(float kthDistance, int k) {
    return kthDistance * static_cast<float>(std::sqrt(3.14159265358979323846 / k));
}

/// Clark-Evans-like regularity: median nearest-neighbour distance over median density spacing
/// (about 0.5 for white noise, 1 for a square grid, 1.07 for a hexagonal one). Zero-length
/// lists or a zero median density spacing give 1 (nothing to judge).
double samplingRegularity(const std::vector<float>& nearestDistance, const std::vector<float>& densitySpacing);

/// Rows of a blue-noise subset (greedy Poisson-disc): the points are visited in the tree's
/// spatial order (deterministic), and each one not yet excluded is kept and excludes every
/// point within exclusionRadius times its own density spacing. Returns increasing row indices.
/// @param[in] tree kd-tree over the cloud
/// @param[in] densitySpacing per tree point (see densitySpacing)
/// @param[in] exclusionRadius in density spacings, > 0
/// @param[in] interrupter progress and cancellation (may be null); throws Cancelled
std::vector<PointIndex> blueNoiseSubset(const KdTree& tree, const std::vector<float>& densitySpacing,
                                        double exclusionRadius, Interrupter* interrupter = nullptr);

}  // namespace mend
