#include "mend/spacing.h"

#include <tbb/parallel_reduce.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <string>

namespace mend {

std::vector<float> nearestDistances(const KdTree& tree) {
    const Neighborhoods nearest = tree.knnSelf(1);
    std::vector<float> distances(tree.size(), 0.0f);
    for (std::size_t i = 0; i < nearest.size(); ++i)
        if (nearest.count(i) > 0) distances[i] = std::sqrt(nearest.distances2[nearest.begin(i)]);
    return distances;
}

double meanSpacing(const Neighborhoods& neighbors) {
    double sum = 0.0;
    std::size_t counted = 0;
    for (std::size_t i = 0; i < neighbors.size(); ++i)
        if (neighbors.count(i) > 0) {
            sum += std::sqrt(static_cast<double>(neighbors.distances2[neighbors.begin(i)]));
            ++counted;
        }
    return counted ? sum / static_cast<double>(counted) : 0.0;
}

double meanSpacing(const KdTree& tree) {
    if (tree.size() < 2) return 0.0;
    const std::vector<float> distances = nearestDistances(tree);
    // Summed in double, in order: the same result for any thread count.
    const double sum = std::accumulate(distances.begin(), distances.end(), 0.0);
    return sum / static_cast<double>(distances.size());
}

CoincidentPoints findCoincidentPoints(const KdTree& tree, const std::vector<float>& nearestDistance,
                                      const std::vector<float>& tolerance) {
    const std::size_t n = tree.size();
    if (nearestDistance.size() != n || tolerance.size() != n)
        throw InputError("coincident points: " + std::to_string(nearestDistance.size()) + " distances and " +
                         std::to_string(tolerance.size()) + " tolerances for " + std::to_string(n) + " points");
    std::vector<int32_t> close;
    std::vector<float> radii;
    for (std::size_t i = 0; i < n; ++i)
        if (nearestDistance[i] <= tolerance[i]) {
            close.push_back(static_cast<int32_t>(i));
            radii.push_back(tolerance[i]);
        }
    CoincidentPoints groups;
    if (close.empty()) return groups;  // the common case: nothing to group
    // Union-find over the points; a group's root is its smallest index (unions keep the smaller).
    std::vector<int32_t> parent(n);
    std::iota(parent.begin(), parent.end(), 0);
    auto root = [&](int32_t i) {
        while (parent[i] != i) i = parent[i] = parent[parent[i]];
        return i;
    };
    {
        RowMatrixX3f queries(static_cast<Eigen::Index>(close.size()), 3);
        for (std::size_t q = 0; q < close.size(); ++q) queries.row(static_cast<Eigen::Index>(q)) = tree.points().row(close[q]);
        // The radius search is strict (distance < radius); nudged so that exact copies
        // (distance 0) are found with a tolerance of 0.
        for (float& r : radii) r = std::nextafter(r, std::numeric_limits<float>::infinity());
        const Neighborhoods found = tree.radius(queries, radii, false);
        for (std::size_t q = 0; q < close.size(); ++q)
            for (int64_t e = found.begin(q); e < found.end(q); ++e) {
                const int32_t a = root(close[q]), b = root(found.indices[e]);
                if (a != b) parent[std::max(a, b)] = std::min(a, b);
            }
    }
    groups.representative.resize(n);
    groups.distinctIndex.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        const int32_t r = root(static_cast<int32_t>(i));
        groups.representative[i] = r;
        if (r == static_cast<int32_t>(i)) groups.distinct.push_back(r);
        // A representative precedes its group's other points, so its slot exists already.
        groups.distinctIndex[i] = r == static_cast<int32_t>(i) ? static_cast<int32_t>(groups.distinct.size() - 1)
                                                               : groups.distinctIndex[r];
    }
    return groups;
}

}  // namespace mend
