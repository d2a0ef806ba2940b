#include "mend/holes/coincident_points.h"

#include <tbb/parallel_sort.h>

#include <array>
#include <cstring>
#include <numeric>

namespace mend {
namespace {

/// The coordinates' bit patterns, -0 folded onto +0: a total order in which equal keys are
/// exactly the coincident positions (it also stays a valid order should a NaN get this far).
std::array<uint32_t, 3> positionKey(const RowMatrixX3f& positions, Eigen::Index row) {
    std::array<uint32_t, 3> key;
    for (int axis = 0; axis < 3; ++axis) {
        const float value = positions(row, axis) == 0.0f ? 0.0f : positions(row, axis);
        std::memcpy(&key[axis], &value, sizeof(float));
    }
    return key;
}

}  // namespace

CoincidentPoints findCoincidentPoints(const RowMatrixX3f& positions) {
    const Eigen::Index n = positions.rows();
    std::vector<PointIndex> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    // Ties by row, so that a position's first row comes first within its run.
    tbb::parallel_sort(order.begin(), order.end(), [&](PointIndex a, PointIndex b) {
        const auto keyA = positionKey(positions, a), keyB = positionKey(positions, b);
        return keyA != keyB ? keyA < keyB : a < b;
    });

    std::vector<PointIndex> firstOf(static_cast<std::size_t>(n));  // per row: the first row at its position
    bool any = false;
    for (std::size_t i = 0; i < order.size(); ++i) {
        const bool repeats = i > 0 && positionKey(positions, order[i]) == positionKey(positions, order[i - 1]);
        firstOf[static_cast<std::size_t>(order[i])] =
            repeats ? firstOf[static_cast<std::size_t>(order[i - 1])] : order[i];
        any = any || repeats;
    }
    CoincidentPoints result;
    if (!any) return result;
    result.distinctOf.resize(static_cast<std::size_t>(n));
    for (PointIndex row = 0; row < n; ++row) {
        const PointIndex first = firstOf[static_cast<std::size_t>(row)];
        if (first == row) {
            result.distinctOf[static_cast<std::size_t>(row)] = static_cast<PointIndex>(result.firstRow.size());
            result.firstRow.push_back(row);
        } else {
            result.distinctOf[static_cast<std::size_t>(row)] = result.distinctOf[static_cast<std::size_t>(first)];
        }
    }
    return result;
}

PointCloud distinctRows(const PointCloud& cloud, const CoincidentPoints& coincident) {
    if (!coincident.any()) return cloud;
    const Eigen::Index m = static_cast<Eigen::Index>(coincident.distinctCount());
    PointCloud distinct;
    distinct.positions.resize(m, 3);
    if (cloud.hasNormals()) distinct.normals.resize(m, 3);
    for (Eigen::Index i = 0; i < m; ++i) {
        const Eigen::Index row = coincident.firstRow[static_cast<std::size_t>(i)];
        distinct.positions.row(i) = cloud.positions.row(row);
        if (cloud.hasNormals()) distinct.normals.row(i) = cloud.normals.row(row);
    }
    for (const Attribute& attribute : cloud.attributes) {
        Attribute& column = distinct.attributes.emplace_back(attribute.name, attribute.type, attribute.components,
                                                             static_cast<std::size_t>(m));
        const std::size_t rowSize = attribute.rowSize();
        for (std::size_t i = 0; i < static_cast<std::size_t>(m); ++i)
            std::memcpy(column.bytes.data() + i * rowSize,
                        attribute.bytes.data() + static_cast<std::size_t>(coincident.firstRow[i]) * rowSize, rowSize);
    }
    return distinct;
}

}  // namespace mend
