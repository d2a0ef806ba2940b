#include "mend/detail/grid_search.h"

#include "mend/detail/texture_grid.h"
#include "mend/types.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace mend {
namespace {

/// Bounded max-heap of the k best (distance, index) pairs.
struct Best {
    int k;
    std::vector<std::pair<float, int32_t>> heap;
    explicit Best(int k_) : k(k_) { heap.reserve(static_cast<std::size_t>(k_)); }
    float worst() const { return static_cast<int>(heap.size()) < k ? INFINITY : heap.front().first; }
    void offer(float d, int32_t i) {
        if (static_cast<int>(heap.size()) < k) {
            heap.emplace_back(d, i);
            std::push_heap(heap.begin(), heap.end());
        } else if (d < heap.front().first) {
            std::pop_heap(heap.begin(), heap.end());
            heap.back() = {d, i};
            std::push_heap(heap.begin(), heap.end());
        }
    }
    int write(int32_t* indices, float* distances2) {
        std::sort_heap(heap.begin(), heap.end());
        for (std::size_t t = 0; t < heap.size(); ++t) {
            indices[t] = heap[t].second;
            distances2[t] = heap[t].first;
        }
        return static_cast<int>(heap.size());
    }
};

float squaredDistance(const float* a, const float* b, int dims) {
    float sum = 0.0f;
    for (int d = 0; d < dims; ++d) sum += (a[d] - b[d]) * (a[d] - b[d]);
    return sum;
}

/// Dimensions summed between two checks of the bound.
constexpr int kChunk = 8;

/// boundedDistance from dimension `from` (a multiple of kChunk, or dims) on, given the sum
/// of the dimensions before it.
float continueBoundedDistance(const float* a, const float* b, int from, int dims, float sum, float bound) {
    int d = from;
    if (d == kChunk && sum > bound) return sum;  // the check after the first chunk
    for (; d + kChunk <= dims; d += kChunk) {
        for (int t = 0; t < kChunk; ++t) sum += (a[d + t] - b[d + t]) * (a[d + t] - b[d + t]);
        if (sum > bound) return sum;
    }
    for (; d < dims; ++d) sum += (a[d] - b[d]) * (a[d] - b[d]);
    return sum;
}

/// Partial squared distance that gives up (returns > bound) once it exceeds bound.
float boundedDistance(const float* a, const float* b, int dims, float bound) {
    return continueBoundedDistance(a, b, 0, dims, 0.0f, bound);
}

}  // namespace

struct GridIndex::Impl {
    int64_t count = 0;
    int dims = 0;
    // Exact: principal-axis coordinates, sorted on the first axis.
    Eigen::VectorXf mean;
    Eigen::MatrixXf axes;             // dims x dims, columns by decreasing variance
    std::vector<float> rotated;       // count x dims, in sorted order
    std::vector<float> firstAxis;     // sorted
    std::vector<int32_t> order;       // sorted position -> grid index
    std::vector<int64_t> positionOf;  // grid index -> sorted position
    std::vector<float> leadColumns;   // first leadDims() coordinates, coordinate-major, sorted order

    /// The coordinates summed side by side: the first two chunks (most candidates are
    /// rejected after one or two).
    int leadDims() const { return std::min(dims, 2 * kChunk); }

    /// Sums of the squared coordinate differences to rq of sorted positions [first, first + n)
    /// over the first chunk (into first) and the first two (into second, = first when dims
    /// <= kChunk): boundedDistance's sums at its first two checks (each lane adds the same
    /// terms in the same order), computed side by side over contiguous memory (vectorized).
    void leadSums(const float* rq, int64_t first, int n, float* firstChunk, float* secondChunk) const {
        const int lead = leadDims();
        for (int t = 0; t < n; ++t) firstChunk[t] = 0.0f;
        for (int d = 0; d < lead; ++d) {
            if (d == kChunk)
                for (int t = 0; t < n; ++t) secondChunk[t] = firstChunk[t];
            float* out = d < kChunk ? firstChunk : secondChunk;
            const float r = rq[d];
            const float* column =
                leadColumns.data() + static_cast<std::size_t>(d) * static_cast<std::size_t>(count) + first;
            for (int t = 0; t < n; ++t) out[t] += (r - column[t]) * (r - column[t]);
        }
        if (lead <= kChunk)
            for (int t = 0; t < n; ++t) secondChunk[t] = firstChunk[t];
    }

    /// The exact search's walk from the query's rotated
    /// coordinates rq into best; the grids at the sorted positions in skip are not offered
    /// (they already were). Each side of the walk is read kBlock positions at a time: their
    /// first two chunks' sums side by side (leadSums), and only the grids those sums do not
    /// already reject (the bound only falls) are queued. The queued grids of both sides are
    /// offered in walk order (by gap, the left first on equal gaps) with the bound of the
    /// moment: the grids a grid-at-a-time walk takes, in its order, with the same sums.
    void walk(const float* rq, Best& best, const int64_t* skip, int skipCount) const {
        const float key = rq[0];
        const int64_t start = std::lower_bound(firstAxis.begin(), firstAxis.end(), key) - firstAxis.begin();
        const int lead = leadDims();
        constexpr int kBlock = 32;
        struct Side {
            // A constructor rather than aggregate initialisation: the buffers below are filled
            // before they are read and need no zeroing.
            Side(int64_t start, bool walksLeft) : next(start), left(walksLeft) {}
            int64_t next;  // next position to read
            bool left;     // walks down from start - 1, else up from start
            bool done = false;
            int head = 0, size = 0;
            int64_t position[kBlock];
            float gap[kBlock], sum[kBlock], sum2[kBlock];
        };
        auto refill = [&](Side& side, float worst) {
            float sums[kBlock], sums2[kBlock];
            while (side.head == side.size && !side.done) {
                side.head = side.size = 0;
                if (side.next < 0 || side.next >= count) {
                    side.done = true;
                    break;
                }
                const int64_t first = side.left ? std::max<int64_t>(0, side.next - kBlock + 1) : side.next;
                const int64_t end = side.left ? side.next + 1 : std::min<int64_t>(count, side.next + kBlock);
                leadSums(rq, first, static_cast<int>(end - first), sums, sums2);
                for (int64_t t = 0; t < end - first; ++t) {
                    const int64_t p = side.left ? end - 1 - t : first + t;
                    const float gap = side.left ? key - firstAxis[static_cast<std::size_t>(p)]
                                                : firstAxis[static_cast<std::size_t>(p)] - key;
                    if (gap * gap >= worst) {  // this side's walk ends here
                        side.done = true;
                        break;
                    }
                    const float s1 = sums[p - first], s2 = sums2[p - first];
                    if (s1 > worst || s2 > worst) continue;  // rejected at a chunk's check
                    side.position[side.size] = p;
                    side.gap[side.size] = gap;
                    side.sum[side.size] = s1;
                    side.sum2[side.size++] = s2;
                }
                side.next = side.left ? first - 1 : end;
            }
        };
        Side left(start - 1, true), right(start, false);
        while (true) {
            const float worst = best.worst();
            refill(left, worst);
            refill(right, worst);
            const bool haveLeft = left.head < left.size, haveRight = right.head < right.size;
            if (!haveLeft && !haveRight) return;
            Side& side = haveLeft && (!haveRight || left.gap[left.head] <= right.gap[right.head]) ? left : right;
            const int at = side.head++;
            const int64_t p = side.position[at];
            if (side.gap[at] * side.gap[at] >= worst) {  // the walk on this side ends here
                side.done = true;
                side.head = side.size;
                continue;
            }
            if (side.sum[at] > worst || side.sum2[at] > worst) continue;
            if (skipCount > 0 && std::find(skip, skip + skipCount, p) != skip + skipCount) continue;
            const float* row = rotated.data() + p * dims;
            const float d =
                lead <= kChunk ? side.sum[at] : continueBoundedDistance(rq, row, lead, dims, side.sum2[at], worst);
            best.offer(d, order[static_cast<std::size_t>(p)]);
        }
    }

    /// The search with seeds (grids near the answer) offered first, so that the walk starts
    /// with a tight bound and stops early. k + 1 are kept: when the k-th and (k + 1)-th
    /// distances differ, the k nearest are one set whatever the order grids were seen in, the
    /// set the walk alone finds; the count is returned. On a tie there it returns -1 and the
    /// walk alone decides.
    int seededSearch(const float* rq, int k, const int32_t* seeds, int seedCount, int32_t* indices,
                     float* distances2) const {
        Best seeded(k + 1);
        constexpr int kMaxSeeds = 32;
        int64_t seedPositions[kMaxSeeds];
        int seededCount = 0;
        for (int t = 0; t < seedCount && seededCount < kMaxSeeds; ++t) {
            const int32_t g = seeds[t];
            if (g < 0 || g >= count) continue;
            const int64_t position = positionOf[static_cast<std::size_t>(g)];
            if (std::find(seedPositions, seedPositions + seededCount, position) != seedPositions + seededCount)
                continue;
            seedPositions[seededCount++] = position;
            seeded.offer(boundedDistance(rq, rotated.data() + position * dims, dims, INFINITY), g);
        }
        walk(rq, seeded, seedPositions, seededCount);
        int32_t ids[kMaxSeeds + 1];
        float d2[kMaxSeeds + 1];
        std::vector<int32_t> wideIds;
        std::vector<float> wideD2;
        int32_t* outIds = ids;
        float* outD2 = d2;
        if (k + 1 > kMaxSeeds + 1) {  // no stack arrays for a large k
            wideIds.resize(static_cast<std::size_t>(k + 1));
            wideD2.resize(static_cast<std::size_t>(k + 1));
            outIds = wideIds.data();
            outD2 = wideD2.data();
        }
        const int found = seeded.write(outIds, outD2);
        if (found > k && !(outD2[k - 1] < outD2[k])) return -1;
        const int kept = std::min(found, k);
        std::copy_n(outIds, kept, indices);
        std::copy_n(outD2, kept, distances2);
        return kept;
    }
};

GridIndex::GridIndex(const float* grids, int64_t count, int dims) : impl_(std::make_unique<Impl>()) {
    if (count < 0 || dims <= 0) throw InputError("GridIndex: bad size");
    Impl& s = *impl_;
    s.count = count;
    s.dims = dims;
    if (count == 0) return;
    const Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> data(grids, count,
                                                                                                       dims);
    s.mean = data.colwise().mean().transpose();
    const Eigen::MatrixXd centerd = (data.rowwise() - s.mean.transpose()).cast<double>();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(centerd.transpose() * centerd);
    s.axes = eigen.eigenvectors().rowwise().reverse().cast<float>();
    const Eigen::MatrixXf projected = (data.rowwise() - s.mean.transpose()) * s.axes;
    s.order.resize(static_cast<std::size_t>(count));
    for (int64_t i = 0; i < count; ++i) s.order[static_cast<std::size_t>(i)] = static_cast<int32_t>(i);
    std::sort(s.order.begin(), s.order.end(), [&](int32_t a, int32_t b) {
        return projected(a, 0) < projected(b, 0) || (projected(a, 0) == projected(b, 0) && a < b);
    });
    s.positionOf.resize(static_cast<std::size_t>(count));
    for (int64_t p = 0; p < count; ++p)
        s.positionOf[static_cast<std::size_t>(s.order[static_cast<std::size_t>(p)])] = p;
    s.rotated.resize(static_cast<std::size_t>(count * dims));
    s.firstAxis.resize(static_cast<std::size_t>(count));
    const int lead = s.leadDims();
    s.leadColumns.resize(static_cast<std::size_t>(lead * count));
    for (int64_t p = 0; p < count; ++p) {
        const int32_t g = s.order[static_cast<std::size_t>(p)];
        for (int d = 0; d < dims; ++d) s.rotated[static_cast<std::size_t>(p * dims + d)] = projected(g, d);
        for (int d = 0; d < lead; ++d) s.leadColumns[static_cast<std::size_t>(d * count + p)] = projected(g, d);
        s.firstAxis[static_cast<std::size_t>(p)] = projected(g, 0);
    }
}

GridIndex::~GridIndex() = default;
GridIndex::GridIndex(GridIndex&&) noexcept = default;
GridIndex& GridIndex::operator=(GridIndex&&) noexcept = default;
int64_t GridIndex::size() const { return impl_->count; }
int GridIndex::dims() const { return impl_->dims; }

int GridIndex::knn(const float* query, int k, int32_t* indices, float* distances2, const int32_t* seeds,
                   int seedCount) const {
    const Impl& s = *impl_;
    if (k <= 0 || s.count == 0) return 0;
    const Eigen::Map<const Eigen::VectorXf> q(query, s.dims);
    const Eigen::VectorXf rq = s.axes.transpose() * (q - s.mean);
    if (seedCount > 0) {
        const int found = s.seededSearch(rq.data(), k, seeds, seedCount, indices, distances2);
        if (found >= 0) return found;
    }
    Best best(k);
    s.walk(rq.data(), best, nullptr, 0);
    return best.write(indices, distances2);
}

int bruteForceGridKnn(const float* grids, int64_t count, int dims, const float* query, int k, int32_t* indices,
                      float* distances2) {
    Best best(k);
    for (int64_t g = 0; g < count; ++g)
        best.offer(squaredDistance(query, grids + g * dims, dims), static_cast<int32_t>(g));
    return best.write(indices, distances2);
}

float gridMatchCost(const float* a, const float* b, int m) {
    const int nodes = m * m;
    float adx[64], ady[64], bdx[64], bdy[64];
    std::vector<float> big;
    float* ax = adx;
    float* ay = ady;
    float* bx = bdx;
    float* by = bdy;
    if (nodes > 64) {
        big.resize(static_cast<std::size_t>(4 * nodes));
        ax = big.data();
        ay = ax + nodes;
        bx = ay + nodes;
        by = bx + nodes;
    }
    gridDerivatives(a, m, ax, ay);
    gridDerivatives(b, m, bx, by);
    float cost = 0.0f;
    for (int t = 0; t < nodes; ++t) cost += std::abs(a[t] - b[t]) + std::abs(ax[t] - bx[t]) + std::abs(ay[t] - by[t]);
    return cost;
}

}  // namespace mend
