#include "mend/detail/patching_units.h"

#include "mend/geometry/neighbors.h"

#include <algorithm>
#include <deque>

namespace mend {
namespace {

// A cluster's candidates are its seed's neighbours within this many bound radii: more than a
// cluster can take, so that growth stops at the bound, not at the query.
constexpr double kCandidateReach = 2.5;

}  // namespace

namespace {

/// Region growing (Pauly et al.): each cluster takes its seed's neighbours nearest first and
/// stops before its bounding sphere (about the centroid) exceeds boundRadius; the next seed is
/// the neighbour that stopped it, else the oldest unassigned neighbour of an earlier cluster,
/// else the first unassigned point. Fills units.clusterOfPoint; returns the clusters' centroids.
std::vector<Eigen::Vector3d> growClusters(const RowMatrixX3f& points, const KdTree& tree, double boundRadius,
                                          PatchingUnits& units, Interrupter* interrupter) {
    const PointIndex n = static_cast<PointIndex>(points.rows());
    std::vector<Eigen::Vector3d> centroids;
    std::deque<PointIndex> front;  // unassigned neighbours of earlier clusters: later seeds
    PointIndex scan = 0;
    PointIndex seed = 0;
    std::vector<PointIndex> cluster;
    while (true) {
        if (seed < 0) {
            while (!front.empty() && units.clusterOfPoint[static_cast<std::size_t>(front.front())] >= 0)
                front.pop_front();
            if (!front.empty()) {
                seed = front.front();
                front.pop_front();
            } else {
                while (scan < n && units.clusterOfPoint[static_cast<std::size_t>(scan)] >= 0) ++scan;
                if (scan == n) break;
                seed = scan;
            }
        }
        const int32_t id = static_cast<int32_t>(centroids.size());
        const Neighborhoods candidates =
            tree.radius(points.row(seed), static_cast<float>(kCandidateReach * boundRadius));
        cluster.assign(1, seed);
        units.clusterOfPoint[static_cast<std::size_t>(seed)] = id;
        Eigen::Vector3d sum = points.row(seed).transpose().cast<double>();
        PointIndex next = -1;
        for (int64_t c = candidates.begin(0); c < candidates.end(0); ++c) {
            const PointIndex q = candidates.indices[static_cast<std::size_t>(c)];
            if (units.clusterOfPoint[static_cast<std::size_t>(q)] >= 0) continue;
            if (next >= 0) {  // growth has stopped: the rest are the front
                front.push_back(q);
                continue;
            }
            const Eigen::Vector3d p = points.row(q).transpose().cast<double>();
            const Eigen::Vector3d centroid = (sum + p) / static_cast<double>(cluster.size() + 1);
            double radius2 = (p - centroid).squaredNorm();
            for (const PointIndex m : cluster)
                radius2 = std::max(radius2, (points.row(m).transpose().cast<double>() - centroid).squaredNorm());
            if (radius2 > boundRadius * boundRadius) {
                next = q;  // the next seed is this neighbour of the cluster
                continue;
            }
            cluster.push_back(q);
            units.clusterOfPoint[static_cast<std::size_t>(q)] = id;
            sum += p;
        }
        centroids.push_back(sum / static_cast<double>(cluster.size()));
        seed = next;
        if ((centroids.size() & 63) == 0) throwIfInterrupted(interrupter);
    }
    return centroids;
}

}  // namespace

PatchingUnits buildPatchingUnits(const RowMatrixX3f& points, PointIndex firstSmoothPoint, double spacing,
                                 const PatchingUnitOptions& options, Interrupter* interrupter) {
    StageScope stage(interrupter, "patching units");
    const PointIndex n = static_cast<PointIndex>(points.rows());
    if (!(spacing > 0.0)) throw InputError("buildPatchingUnits: spacing must be positive");
    if (firstSmoothPoint < 0 || firstSmoothPoint > n)
        throw InputError("buildPatchingUnits: firstSmoothPoint out of range");
    if (!(options.clusterScale > 0.0)) throw InputError("buildPatchingUnits: clusterScale must be positive");
    PatchingUnits units;
    units.clusterOfPoint.assign(static_cast<std::size_t>(n), -1);
    if (n == 0) return units;
    const KdTree tree(points);
    const double grownRadius = (options.clusterScale + kUnitOverlap) * spacing;
    units.grownRadius = grownRadius;
    const std::vector<Eigen::Vector3d> centroids =
        growClusters(points, tree, options.clusterScale * spacing, units, interrupter);
    units.clusterCount = static_cast<int32_t>(centroids.size());

    // Growth to R_C about each centroid (the overlap); keep clusters touching smooth points.
    RowMatrixX3f centers(static_cast<Eigen::Index>(centroids.size()), 3);
    for (std::size_t c = 0; c < centroids.size(); ++c)
        centers.row(static_cast<Eigen::Index>(c)) = centroids[c].transpose().cast<float>();
    const Neighborhoods grown = tree.radius(centers, static_cast<float>(grownRadius));
    for (std::size_t c = 0; c < centroids.size(); ++c) {
        bool hasSmooth = false;
        for (int64_t m = grown.begin(c); m < grown.end(c) && !hasSmooth; ++m)
            hasSmooth = grown.indices[static_cast<std::size_t>(m)] >= firstSmoothPoint;
        if (!hasSmooth) continue;
        units.members.insert(units.members.end(), grown.indices.begin() + grown.begin(c),
                             grown.indices.begin() + grown.end(c));
        units.offsets.push_back(static_cast<int64_t>(units.members.size()));
        units.origins.push_back(grown.indices[static_cast<std::size_t>(grown.begin(c))]);
        units.clusterOfUnit.push_back(static_cast<int32_t>(c));
    }
    throwIfInterrupted(interrupter, 100);
    return units;
}

}  // namespace mend
