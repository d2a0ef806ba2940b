#include "mend/neighbors.h"

#include <nanoflann.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>

namespace mend {
namespace {

/// nanoflann's dataset interface over our own row-major copy of the points.
struct PointsAdaptor {
    const RowMatrixX3f* points;
    std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points->rows()); }
    float kdtree_get_pt(std::size_t index, std::size_t dim) const {
        return (*points)(static_cast<Eigen::Index>(index), static_cast<Eigen::Index>(dim));
    }
    template <class BoundingBox>
    bool kdtree_get_bbox(BoundingBox&) const {
        return false;
    }
};

using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                                  PointsAdaptor, 3, uint32_t>;

// Queries are processed in blocks so that variable-length results (radius queries) can be
// gathered per block and concatenated in order: deterministic whatever the thread count.
constexpr std::size_t kBlock = 2048;

}  // namespace

struct KdTree::Impl {
    RowMatrixX3f points;
    PointsAdaptor adaptor;
    std::unique_ptr<Index> index;

    explicit Impl(PointsRef input) : points(input), adaptor{&points} {
        index = std::make_unique<Index>(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
        if (points.rows() > 0) index->buildIndex();
    }
};

KdTree::KdTree(PointsRef points) : impl_(std::make_unique<Impl>(points)) {}
KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::size_t KdTree::size() const { return static_cast<std::size_t>(impl_->points.rows()); }
const RowMatrixX3f& KdTree::points() const { return impl_->points; }

Neighborhoods KdTree::knn(PointsRef queries, int k, bool excludeSelf) const {
    if (k < 0) throw InputError("knn: k must be non-negative");
    const std::size_t queryCount = static_cast<std::size_t>(queries.rows());
    const std::size_t available = size() - (excludeSelf && size() > 0 ? 1 : 0);
    const std::size_t kept = std::min<std::size_t>(static_cast<std::size_t>(k), available);
    // With excludeSelf, one extra neighbour is searched and the query's own index removed.
    const std::size_t searched = std::min<std::size_t>(kept + (excludeSelf ? 1 : 0), size());

    Neighborhoods result;
    result.offsets.resize(queryCount + 1);
    for (std::size_t i = 0; i <= queryCount; ++i) result.offsets[i] = static_cast<int64_t>(i * kept);
    result.indices.resize(queryCount * kept);
    result.distances2.resize(queryCount * kept);
    if (kept == 0) return result;

    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queryCount, 256), [&](const auto& range) {
        std::vector<uint32_t> indices(searched);
        std::vector<float> distances(searched);
        for (std::size_t q = range.begin(); q != range.end(); ++q) {
            const Eigen::Vector3f query = queries.row(static_cast<Eigen::Index>(q)).transpose();
            const std::size_t found = impl_->index->knnSearch(query.data(), searched, indices.data(),
                                                              distances.data());
            std::size_t written = 0;
            const std::size_t base = q * kept;
            for (std::size_t j = 0; j < found && written < kept; ++j) {
                if (excludeSelf && indices[j] == q) continue;
                result.indices[base + written] = static_cast<int32_t>(indices[j]);
                result.distances2[base + written] = distances[j];
                ++written;
            }
        }
    });
    return result;
}

Neighborhoods KdTree::knnSelf(int k) const { return knn(impl_->points, k, true); }

Neighborhoods KdTree::radius(PointsRef queries, float radius) const {
    if (!(radius >= 0.0f)) throw InputError("radius query: radius must be non-negative");
    const std::size_t queryCount = static_cast<std::size_t>(queries.rows());
    const std::size_t blocks = (queryCount + kBlock - 1) / kBlock;
    struct BlockResult {
        std::vector<int64_t> counts;
        std::vector<int32_t> indices;
        std::vector<float> distances2;
    };
    std::vector<BlockResult> perBlock(blocks);
    const float radius2 = radius * radius;

    tbb::parallel_for(std::size_t(0), blocks, [&](std::size_t block) {
        BlockResult& out = perBlock[block];
        std::vector<std::pair<uint32_t, float>> matches;
        const std::size_t first = block * kBlock, last = std::min(queryCount, first + kBlock);
        out.counts.reserve(last - first);
        for (std::size_t q = first; q < last; ++q) {
            matches.clear();
            const Eigen::Vector3f query = queries.row(static_cast<Eigen::Index>(q)).transpose();
            if (size() > 0)
                impl_->index->radiusSearch(query.data(), radius2, matches, nanoflann::SearchParams(32, 0.0f, true));
            out.counts.push_back(static_cast<int64_t>(matches.size()));
            for (const auto& [index, distance2] : matches) {
                out.indices.push_back(static_cast<int32_t>(index));
                out.distances2.push_back(distance2);
            }
        }
    });

    Neighborhoods result;
    result.offsets.assign(1, 0);
    result.offsets.reserve(queryCount + 1);
    std::size_t total = 0;
    for (const BlockResult& block : perBlock) total += block.indices.size();
    result.indices.reserve(total);
    result.distances2.reserve(total);
    for (const BlockResult& block : perBlock) {
        for (int64_t count : block.counts) result.offsets.push_back(result.offsets.back() + count);
        result.indices.insert(result.indices.end(), block.indices.begin(), block.indices.end());
        result.distances2.insert(result.distances2.end(), block.distances2.begin(), block.distances2.end());
    }
    return result;
}

std::pair<int32_t, float> KdTree::nearest(const Eigen::Vector3f& query) const {
    if (size() == 0) return {-1, std::numeric_limits<float>::infinity()};
    uint32_t index = 0;
    float distance2 = 0;
    impl_->index->knnSearch(query.data(), 1, &index, &distance2);
    return {static_cast<int32_t>(index), distance2};
}

}  // namespace mend
