// The entries of some points of a cloud: where per-entry arrays hold values for those points
// only, instead of one value per point of the cloud.
#pragma once

#include "mend/types.h"

#include <cstdint>
#include <vector>

namespace mend {

/// Maps the point indices of a list of some points of a cloud to their entry in the list
/// (0 .. size - 1; a point listed twice maps to its last entry). A direct table (4 bytes a
/// point of the cloud, one load a lookup) when the list holds at least kDenseFraction of the
/// cloud, else an open-addressing hash (16 bytes an entry at most): at 10M points the holes'
/// regions are about 2% of the cloud, and a table would cost 38 MB.
class PointMap {
  public:
    /// Fraction of the cloud from which the table is direct.
    static constexpr double kDenseFraction = 1.0 / 16.0;

    PointMap() = default;
    /// @param[in] points     the listed points (indices into the cloud, in [0, cloudSize))
    /// @param[in] cloudSize  points in the cloud
    PointMap(const std::vector<PointIndex>& points, std::size_t cloudSize);

    /// The entry of point p (an index into the cloud), or -1 when it is not listed.
    int32_t find(PointIndex p) const {
        if (!table_.empty()) return table_[static_cast<std::size_t>(p)];
        if (keys_.empty()) return -1;
        for (std::size_t slot = slotOf(p);; slot = (slot + 1) & mask_) {
            if (keys_[slot] == p) return entries_[slot];
            if (keys_[slot] < 0) return -1;
        }
    }
    std::size_t size() const { return count_; }

  private:
    std::size_t slotOf(PointIndex p) const {
        return static_cast<std::size_t>((static_cast<uint64_t>(static_cast<uint32_t>(p)) * 0x9E3779B97F4A7C15ull) >>
                                        shift_);
    }

    std::vector<int32_t> table_;    ///< direct: per point of the cloud
    std::vector<PointIndex> keys_;  ///< hashed: -1 = empty slot
    std::vector<int32_t> entries_;  ///< hashed: the entry of keys_[slot]
    std::size_t mask_ = 0;
    int shift_ = 64;
    std::size_t count_ = 0;
};

}  // namespace mend
