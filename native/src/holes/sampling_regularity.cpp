#include "mend/holes/sampling_regularity.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace mend {
namespace {

// Points per radius-query batch of the greedy subset (bounds the neighbour lists' memory).
constexpr std::size_t kBatch = 1 << 14;

/// Order-preserving unsigned key of a float (negative values below positive ones).
uint32_t orderKey(float value) {
    uint32_t bits = 0;
    std::memcpy(&bits, &value, sizeof bits);
    return (bits & 0x80000000u) ? ~bits : bits | 0x80000000u;
}

/// The element at index size / 2 of the sorted values (what nth_element puts there), found by a
/// radix selection on the keys' two 16-bit halves: two passes, no copy of the values (at 10M
/// points a copy was 38 MB at detection's peak).
double median(const std::vector<float>& values) {
    if (values.empty()) return 0.0;
    std::size_t rank = values.size() / 2;  // of the element sought, among those left
    std::vector<std::size_t> counts(std::size_t(1) << 16);
    for (const float value : values) ++counts[orderKey(value) >> 16];
    uint32_t high = 0;
    while (rank >= counts[high]) rank -= counts[high++];
    std::fill(counts.begin(), counts.end(), 0);
    for (const float value : values)
        if (const uint32_t key = orderKey(value); key >> 16 == high) ++counts[key & 0xFFFFu];
    uint32_t low = 0;
    while (rank >= counts[low]) rank -= counts[low++];
    const uint32_t key = high << 16 | low;
    for (const float value : values)
        if (orderKey(value) == key) return value;
    return 0.0;  // not reached
}

}  // namespace

double samplingRegularity(const std::vector<float>& nearestDistance, const std::vector<float>& densitySpacings) {
    const double density = median(densitySpacings);
    if (nearestDistance.empty() || !(density > 0.0)) return 1.0;
    return median(nearestDistance) / density;
}

std::vector<PointIndex> blueNoiseSubset(const KdTree& tree, const std::vector<float>& densitySpacings,
                                        double exclusionRadius, Interrupter* interrupter) {
    const std::size_t n = tree.size();
    if (densitySpacings.size() != n) throw InputError("blue-noise subset: one density spacing per point is needed");
    if (!(exclusionRadius > 0.0)) throw InputError("blue-noise subset: the exclusion radius must be positive");
    StageScope stage(interrupter, "blue-noise subset");
    const RowMatrixX3f& points = tree.points();
    const std::vector<PointIndex>& order = tree.spatialOrder();
    std::vector<char> excluded(n, 0);
    std::vector<PointIndex> kept;
    RowMatrixX3f batch;
    for (std::size_t first = 0; first < n; first += kBatch) {
        throwIfInterrupted(interrupter, static_cast<int>(100 * first / n));
        const std::size_t count = std::min(kBatch, n - first);
        batch.resize(static_cast<Eigen::Index>(count), 3);
        float widest = 0.0f;
        for (std::size_t local = 0; local < count; ++local) {
            const uint32_t row = order[first + local];
            batch.row(static_cast<Eigen::Index>(local)) = points.row(row);
            widest = std::max(widest, densitySpacings[row]);
        }
        // One radius for the batch (its widest disc); each point then uses only its own.
        const Neighborhoods around = tree.radius(batch, static_cast<float>(exclusionRadius * widest));
        for (std::size_t local = 0; local < count; ++local) {
            const uint32_t row = order[first + local];
            if (excluded[row]) continue;
            kept.push_back(static_cast<PointIndex>(row));
            const double reach = exclusionRadius * densitySpacings[row];
            const float reach2 = static_cast<float>(reach * reach);
            for (int64_t e = around.begin(local); e < around.end(local); ++e)
                if (around.distances2[e] < reach2) excluded[static_cast<std::size_t>(around.indices[e])] = 1;
        }
    }
    std::sort(kept.begin(), kept.end());
    return kept;
}

}  // namespace mend
