// Coincident points: rows of a cloud at exactly the same position, as a scanner's overlapping
// passes or a merge of two scans leave them. Every stage measures neighbourhoods, and a
// neighbour at distance 0 has no direction, takes one of the k neighbour slots and pulls the
// mean spacing down (too short a link for a rim). So detection and the fill run on one row
// per position and give every copy the result of its position; the copies themselves are
// kept, bit for bit, in the output.
#pragma once

#include "mend/point_cloud.h"

#include <cstdint>
#include <vector>

namespace mend {

/// Which rows share a position. Empty (both lists empty) when every row has its own position.
struct CoincidentPoints {
    std::vector<PointIndex> distinctOf;  ///< per input row: index of its position among the distinct ones
    std::vector<PointIndex> firstRow;    ///< per distinct position: the first input row at it

    bool any() const { return !distinctOf.empty(); }
    std::size_t distinctCount() const { return firstRow.size(); }
};

/// Finds rows with bit-identical coordinates (-0 and +0 count as the same). The cost is a
/// sort of the rows, so callers look only when they have seen a zero neighbour distance.
/// Returns an empty CoincidentPoints when there are none.
CoincidentPoints findCoincidentPoints(const RowMatrixX3f& positions);

/// The cloud of the first row at each position: positions, normals and attributes of those
/// rows, in input order.
PointCloud distinctRows(const PointCloud& cloud, const CoincidentPoints& coincident);

}  // namespace mend
