// k-nearest-neighbour and radius queries over a point set (nanoflann kd-tree, TBB batches).
#pragma once

#include "mend/types.h"

#include <memory>
#include <vector>

namespace mend {

/// A kd-tree over its own copy of the points; reused for many queries (hence a class).
/// Only src/neighbors.cpp sees nanoflann.
class KdTree {
  public:
    /// @param[in] points N x 3 positions; copied, so the caller's array may go away.
    explicit KdTree(PointsRef points);
    /// A tree that takes the points over (no copy): points() returns them.
    static KdTree owning(RowMatrixX3f&& points);
    /// Multiplies the points by `factor`, a power of two, and the tree's split values with them:
    /// the same tree as one built over the scaled points wherever no product under- or
    /// overflows float (the caller checks the points). Throws InputError for another factor.
    void scaleBy(float factor);
    ~KdTree();
    KdTree(KdTree&&) noexcept;
    KdTree& operator=(KdTree&&) noexcept;

    std::size_t size() const;
    const RowMatrixX3f& points() const;

    /// The k nearest points of each query, nearest first. A query that coincides with a tree
    /// point gets that point first (distance 0); pass excludeSelf when the queries are the
    /// tree's own points to drop it. Fewer than k results only when the tree is smaller.
    Neighborhoods knn(PointsRef queries, int k, bool excludeSelf = false) const;
    /// The k nearest neighbours of every tree point, itself excluded.
    Neighborhoods knnSelf(int k) const;
    /// All points within `radius` of each query, nearest first.
    Neighborhoods radius(PointsRef queries, float radius) const;
    /// The tree's points in Z-order (Morton) of their positions: original indices, every one
    /// once. Callers that visit every point in batches go in this order so that a batch's
    /// searches touch nearby memory (a randomly ordered cloud otherwise misses the cache on
    /// almost every step).
    const std::vector<PointIndex>& spatialOrder() const;
    /// Nearest tree point to one query: index and squared distance.
    std::pair<PointIndex, float> nearest(const Eigen::Vector3f& query) const;

  private:
    KdTree() = default;

    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mend
