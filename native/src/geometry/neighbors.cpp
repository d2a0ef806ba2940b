#include "mend/geometry/neighbors.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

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

using Index =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>, PointsAdaptor, 3, uint32_t>;

// Queries are processed in blocks so that variable-length results (radius queries) can be
// gathered per block and concatenated in order: deterministic whatever the thread count.
constexpr std::size_t kBlock = 2048;

/// Spreads the low 21 bits of v so that two zero bits follow each (for 3-D Morton codes).
uint64_t spreadBits(uint64_t v) {
    v &= 0x1FFFFF;
    v = (v | v << 32) & 0x1F00000000FFFFull;
    v = (v | v << 16) & 0x1F0000FF0000FFull;
    v = (v | v << 8) & 0x100F00F00F00F00Full;
    v = (v | v << 4) & 0x10C30C30C30C30C3ull;
    v = (v | v << 2) & 0x1249249249249249ull;
    return v;
}

/// Point indices in Z-order (Morton) of their positions: nearby points end up nearby in
/// memory, so tree searches and the queries' own order touch far fewer cache lines.
std::vector<PointIndex> mortonOrder(const RowMatrixX3f& points) {
    const std::size_t n = static_cast<std::size_t>(points.rows());
    std::vector<PointIndex> order(n);
    if (n == 0) return order;
    const Eigen::RowVector3f lo = points.colwise().minCoeff(), hi = points.colwise().maxCoeff();
    const float extent = std::max((hi - lo).maxCoeff(), 1e-30f);
    std::vector<std::pair<uint64_t, PointIndex>> keyed(n);
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
        uint64_t code = 0;
        for (int axis = 0; axis < 3; ++axis) {
            const float unit = (points(static_cast<Eigen::Index>(i), axis) - lo[axis]) / extent;
            const uint64_t cell = static_cast<uint64_t>(std::clamp(unit, 0.0f, 1.0f) * 2097151.0f);
            code |= spreadBits(cell) << axis;
        }
        keyed[i] = {code, static_cast<PointIndex>(i)};
    });
    tbb::parallel_sort(keyed.begin(), keyed.end());
    for (std::size_t i = 0; i < n; ++i) order[i] = keyed[i].second;
    return order;
}

// From this many neighbours on, a k-nearest query gathers a ball and sorts it instead of
// nanoflann's sorted insertion (which shifts up to k entries per accepted point).
constexpr std::size_t kBallKnn = 512;
// The ball's first radius: for a query at height d over a surface of density rho, the j-th
// neighbour lies at r_j^2 = d^2 + j / (pi rho), so r_k^2 follows from the 1st and the 16th
// (the query off the surface: a hole's centroid lies below a curved rim); times this margin,
// and grown by kBallGrowth until the ball holds k.
constexpr std::size_t kBallProbe = 16;
constexpr float kBallMargin = 1.25f, kBallGrowth = 1.5f;

/// The tree's point ids are PointIndex: a larger cloud is refused before any copy is made.
PointsRef checkedSize(PointsRef points) {
    if (points.rows() > std::numeric_limits<PointIndex>::max())
        throw InputError("KdTree: more than 2^31 - 1 points cannot be indexed");
    return points;
}

}  // namespace

struct KdTree::Impl {
    RowMatrixX3f points;            ///< the caller's order (what points() returns)
    std::vector<PointIndex> order;  ///< tree slot -> original index (Morton order)
    RowMatrixX3f sortedPoints;      ///< points in Morton order: what the tree searches
    PointsAdaptor adaptor;
    std::unique_ptr<Index> index;

    explicit Impl(PointsRef input) : Impl(RowMatrixX3f(input)) {}
    explicit Impl(RowMatrixX3f&& input) : points(std::move(input)), order(mortonOrder(points)), adaptor{&sortedPoints} {
        sortedPoints.resize(points.rows(), 3);
        for (std::size_t slot = 0; slot < order.size(); ++slot)
            sortedPoints.row(static_cast<Eigen::Index>(slot)) = points.row(order[slot]);
        index = std::make_unique<Index>(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
        if (points.rows() > 0) index->buildIndex();
    }

    /// knnSearch's result for a large k (same points, order and distances: the ball's points
    /// stably sorted by distance keep the search's visiting order among equal distances, as
    /// nanoflann's insertion does), from a ball search that holds at least k points.
    std::size_t ballKnn(const float* query, std::size_t k, uint32_t* indices, float* distances2) const {
        const std::size_t n = static_cast<std::size_t>(sortedPoints.rows());
        if (k >= n) return index->knnSearch(query, k, indices, distances2);
        uint32_t probe[kBallProbe];
        float probe2[kBallProbe];
        const std::size_t probed = index->knnSearch(query, kBallProbe, probe, probe2);
        const float perPoint = (probe2[probed - 1] - probe2[0]) / float(probed - 1);
        float radius2 = (probe2[0] + perPoint * float(k - 1)) * kBallMargin * kBallMargin;
        if (!(radius2 > 0.0f)) radius2 = std::numeric_limits<float>::min();
        std::vector<std::pair<uint32_t, float>> ball;
        for (;;) {
            ball.clear();
            index->radiusSearch(query, radius2, ball, nanoflann::SearchParams(32, 0.0f, false));
            if (ball.size() >= k || !std::isfinite(radius2)) break;
            radius2 *= kBallGrowth * kBallGrowth;
        }
        std::stable_sort(ball.begin(), ball.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
        const std::size_t found = std::min(k, ball.size());
        for (std::size_t j = 0; j < found; ++j) indices[j] = ball[j].first, distances2[j] = ball[j].second;
        return found;
    }
};

KdTree::KdTree(PointsRef points) : impl_(std::make_unique<Impl>(checkedSize(points))) {}
KdTree KdTree::owning(RowMatrixX3f&& points) {
    checkedSize(points);
    KdTree tree;
    tree.impl_ = std::make_unique<Impl>(std::move(points));
    return tree;
}
KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

void KdTree::scaleBy(float factor) {
    int exponent = 0;
    if (!(factor > 0.0f) || !std::isfinite(factor) || std::frexp(factor, &exponent) != 0.5f)
        throw InputError("KdTree::scaleBy: the factor must be a power of two");
    if (factor == 1.0f) return;
    impl_->points *= factor;
    impl_->sortedPoints *= factor;
    Index& index = *impl_->index;
    for (auto& interval : index.root_bbox) interval.low *= factor, interval.high *= factor;
    // Every split node's bounds; leaves hold point ranges only.
    std::vector<Index::NodePtr> pending;
    if (index.root_node) pending.push_back(index.root_node);
    while (!pending.empty()) {
        Index::NodePtr node = pending.back();
        pending.pop_back();
        if (!node->child1 && !node->child2) continue;
        node->node_type.sub.divlow *= factor;
        node->node_type.sub.divhigh *= factor;
        if (node->child1) pending.push_back(node->child1);
        if (node->child2) pending.push_back(node->child2);
    }
}

std::size_t KdTree::size() const { return static_cast<std::size_t>(impl_->points.rows()); }
const RowMatrixX3f& KdTree::points() const { return impl_->points; }
const std::vector<PointIndex>& KdTree::spatialOrder() const { return impl_->order; }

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

    // Queries that are the tree's own points run in the tree's Morton order (cache friendly);
    // results still land in the caller's row order.
    const bool selfQueries = queries.data() == impl_->points.data() && queryCount == size();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, queryCount, 256), [&](const auto& range) {
        std::vector<uint32_t> indices(searched);
        std::vector<float> distances(searched);
        for (std::size_t visit = range.begin(); visit != range.end(); ++visit) {
            const std::size_t q = selfQueries ? static_cast<std::size_t>(impl_->order[visit]) : visit;
            const Eigen::Vector3f query = queries.row(static_cast<Eigen::Index>(q)).transpose();
            const std::size_t found =
                searched >= kBallKnn
                    ? impl_->ballKnn(query.data(), searched, indices.data(), distances.data())
                    : impl_->index->knnSearch(query.data(), searched, indices.data(), distances.data());
            std::size_t written = 0;
            const std::size_t base = q * kept;
            for (std::size_t j = 0; j < found && written < kept; ++j) {
                const PointIndex original = impl_->order[indices[j]];
                if (excludeSelf && static_cast<std::size_t>(original) == q) continue;
                result.indices[base + written] = original;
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
        std::vector<PointIndex> indices;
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
            for (const auto& [slot, distance2] : matches) {
                out.indices.push_back(impl_->order[slot]);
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

std::pair<PointIndex, float> KdTree::nearest(const Eigen::Vector3f& query) const {
    if (size() == 0) return {-1, std::numeric_limits<float>::infinity()};
    uint32_t index = 0;
    float distance2 = 0;
    impl_->index->knnSearch(query.data(), 1, &index, &distance2);
    return {impl_->order[index], distance2};
}

}  // namespace mend
