#include "mend/grid_search.h"

#include "mend/texture_grid.h"
#include "mend/types.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <random>
#include <unordered_map>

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

/// Partial squared distance that gives up (returns > bound) once it exceeds bound.
float boundedDistance(const float* a, const float* b, int dims, float bound) {
    float sum = 0.0f;
    int d = 0;
    for (; d + 8 <= dims; d += 8) {
        for (int t = 0; t < 8; ++t) sum += (a[d + t] - b[d + t]) * (a[d + t] - b[d + t]);
        if (sum > bound) return sum;
    }
    for (; d < dims; ++d) sum += (a[d] - b[d]) * (a[d] - b[d]);
    return sum;
}

}  // namespace

struct GridIndex::Impl {
    int64_t count = 0;
    int dims = 0;
    GridSearchOptions options;
    std::vector<float> original;  // for LSH re-ranking
    // Exact: principal-axis coordinates, sorted on the first axis.
    Eigen::VectorXf mean;
    Eigen::MatrixXf axes;          // dims x dims, columns by decreasing variance
    std::vector<float> rotated;    // count x dims, in sorted order
    std::vector<float> firstAxis;  // sorted
    std::vector<int32_t> order;    // sorted position -> grid index
    // LSH
    std::vector<float> projections;  // tables*hashes x dims
    std::vector<float> offsets;      // tables*hashes
    float width = 1.0f;
    std::vector<std::vector<std::pair<uint64_t, int32_t>>> tables;  // sorted (key, grid)

    uint64_t hashKey(const float* grid, int table) const {
        uint64_t key = 1469598103934665603ull;
        for (int h = 0; h < options.lshHashes; ++h) {
            const std::size_t row = static_cast<std::size_t>(table * options.lshHashes + h);
            float dot = offsets[row];
            const float* a = projections.data() + row * static_cast<std::size_t>(dims);
            for (int d = 0; d < dims; ++d) dot += a[d] * grid[d];
            const int64_t bucket = static_cast<int64_t>(std::floor(dot / width));
            key = (key ^ static_cast<uint64_t>(bucket)) * 1099511628211ull;
        }
        return key;
    }
};

GridIndex::GridIndex(const float* grids, int64_t count, int dims, const GridSearchOptions& options)
    : impl_(std::make_unique<Impl>()) {
    if (count < 0 || dims <= 0) throw InputError("GridIndex: bad size");
    Impl& s = *impl_;
    s.count = count;
    s.dims = dims;
    s.options = options;
    s.original.assign(grids, grids + count * dims);
    if (count == 0) return;
    const Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> data(grids, count, dims);
    s.mean = data.colwise().mean().transpose();
    if (options.method == GridSearchMethod::Exact) {
        const Eigen::MatrixXd centred = (data.rowwise() - s.mean.transpose()).cast<double>();
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(centred.transpose() * centred);
        s.axes = eigen.eigenvectors().rowwise().reverse().cast<float>();
        const Eigen::MatrixXf projected = (data.rowwise() - s.mean.transpose()) * s.axes;
        s.order.resize(static_cast<std::size_t>(count));
        for (int64_t i = 0; i < count; ++i) s.order[static_cast<std::size_t>(i)] = static_cast<int32_t>(i);
        std::sort(s.order.begin(), s.order.end(), [&](int32_t a, int32_t b) {
            return projected(a, 0) < projected(b, 0) || (projected(a, 0) == projected(b, 0) && a < b);
        });
        s.rotated.resize(static_cast<std::size_t>(count * dims));
        s.firstAxis.resize(static_cast<std::size_t>(count));
        for (int64_t p = 0; p < count; ++p) {
            const int32_t g = s.order[static_cast<std::size_t>(p)];
            for (int d = 0; d < dims; ++d) s.rotated[static_cast<std::size_t>(p * dims + d)] = projected(g, d);
            s.firstAxis[static_cast<std::size_t>(p)] = projected(g, 0);
        }
        return;
    }
    // LSH: Gaussian projections (2-stable), width from the spread of projected data.
    const int rows = options.lshTables * options.lshHashes;
    std::mt19937_64 rng(options.seed);
    std::normal_distribution<float> gauss(0.0f, 1.0f);
    s.projections.resize(static_cast<std::size_t>(rows) * dims);
    for (float& a : s.projections) a = gauss(rng);
    double spread = 0.0;
    for (int64_t i = 0; i < count; ++i)
        spread += (data.row(i).transpose() - s.mean).squaredNorm();
    // A unit Gaussian direction projects the data with standard deviation ~ RMS distance to the mean.
    s.width = std::max(1e-20f, options.lshWidthScale * static_cast<float>(std::sqrt(spread / count)));
    std::uniform_real_distribution<float> shift(0.0f, s.width);
    s.offsets.resize(static_cast<std::size_t>(rows));
    for (float& b : s.offsets) b = shift(rng);
    s.tables.resize(static_cast<std::size_t>(options.lshTables));
    for (int t = 0; t < options.lshTables; ++t) {
        auto& table = s.tables[static_cast<std::size_t>(t)];
        table.resize(static_cast<std::size_t>(count));
        for (int64_t i = 0; i < count; ++i) table[static_cast<std::size_t>(i)] = {s.hashKey(grids + i * dims, t), static_cast<int32_t>(i)};
        std::sort(table.begin(), table.end());
    }
}

GridIndex::~GridIndex() = default;
GridIndex::GridIndex(GridIndex&&) noexcept = default;
GridIndex& GridIndex::operator=(GridIndex&&) noexcept = default;
int64_t GridIndex::size() const { return impl_->count; }
int GridIndex::dims() const { return impl_->dims; }

int GridIndex::knn(const float* query, int k, int32_t* indices, float* distances2) const {
    const Impl& s = *impl_;
    if (k <= 0 || s.count == 0) return 0;
    Best best(k);
    const int dims = s.dims;
    if (s.options.method == GridSearchMethod::Exact) {
        const Eigen::Map<const Eigen::VectorXf> q(query, dims);
        const Eigen::VectorXf rq = s.axes.transpose() * (q - s.mean);
        const float key = rq[0];
        int64_t right = std::lower_bound(s.firstAxis.begin(), s.firstAxis.end(), key) - s.firstAxis.begin();
        int64_t left = right - 1;
        // Walk outwards on the first axis; its gap is a lower bound of the full distance.
        while (left >= 0 || right < s.count) {
            const float gapLeft = left >= 0 ? key - s.firstAxis[static_cast<std::size_t>(left)] : INFINITY;
            const float gapRight = right < s.count ? s.firstAxis[static_cast<std::size_t>(right)] - key : INFINITY;
            const bool takeLeft = gapLeft <= gapRight;
            const float gap = takeLeft ? gapLeft : gapRight;
            if (gap * gap >= best.worst()) break;
            const int64_t p = takeLeft ? left-- : right++;
            const float d = boundedDistance(rq.data(), s.rotated.data() + p * dims, dims, best.worst());
            best.offer(d, s.order[static_cast<std::size_t>(p)]);
        }
        return best.write(indices, distances2);
    }
    std::vector<int32_t> candidates;
    for (int t = 0; t < s.options.lshTables; ++t) {
        const auto& table = s.tables[static_cast<std::size_t>(t)];
        const uint64_t key = s.hashKey(query, t);
        auto it = std::lower_bound(table.begin(), table.end(), std::make_pair(key, int32_t(-1)));
        for (; it != table.end() && it->first == key; ++it) candidates.push_back(it->second);
    }
    std::sort(candidates.begin(), candidates.end());
    candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    for (const int32_t g : candidates)
        best.offer(boundedDistance(query, s.original.data() + static_cast<std::size_t>(g) * dims, dims, best.worst()), g);
    return best.write(indices, distances2);
}

int bruteForceGridKnn(const float* grids, int64_t count, int dims, const float* query, int k, int32_t* indices,
                      float* distances2) {
    Best best(k);
    for (int64_t g = 0; g < count; ++g) best.offer(squaredDistance(query, grids + g * dims, dims), static_cast<int32_t>(g));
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
    for (int t = 0; t < nodes; ++t)
        cost += std::abs(a[t] - b[t]) + std::abs(ax[t] - bx[t]) + std::abs(ay[t] - by[t]);
    return cost;
}

}  // namespace mend
