#include "mend/geometry/point_map.h"

#include <string>

namespace mend {

PointMap::PointMap(const std::vector<PointIndex>& points, std::size_t cloudSize) : count_(points.size()) {
    for (const PointIndex p : points)
        if (p < 0 || static_cast<std::size_t>(p) >= cloudSize)
            throw InputError("PointMap: point " + std::to_string(p) + " outside a cloud of " +
                             std::to_string(cloudSize) + " points");
    if (points.empty()) return;
    if (static_cast<double>(points.size()) >= kDenseFraction * static_cast<double>(cloudSize)) {
        table_.assign(cloudSize, -1);
        for (std::size_t e = 0; e < points.size(); ++e) table_[static_cast<std::size_t>(points[e])] = int32_t(e);
        return;
    }
    // A power of two at least twice the entries: probes stay short.
    int bits = 1;
    while ((std::size_t(1) << bits) < 2 * points.size()) ++bits;
    keys_.assign(std::size_t(1) << bits, -1);
    entries_.assign(keys_.size(), -1);
    mask_ = keys_.size() - 1;
    shift_ = 64 - bits;
    for (std::size_t e = 0; e < points.size(); ++e)
        for (std::size_t slot = slotOf(points[e]);; slot = (slot + 1) & mask_) {
            if (keys_[slot] < 0 || keys_[slot] == points[e]) {
                keys_[slot] = points[e];
                entries_[slot] = static_cast<int32_t>(e);
                break;
            }
        }
}

}  // namespace mend
