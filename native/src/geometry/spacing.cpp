#include "mend/geometry/spacing.h"

#include <tbb/parallel_reduce.h>

#include <cmath>
#include <numeric>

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

}  // namespace mend
