// Nearest texture grids (paper 5.4): k candidates by eq. 4 (sum of squared differences), then
// the best by eq. 5 (values plus x and y derivatives, L1).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace mend {

/// Exact k-nearest-neighbour index over a fixed set of equally sized grids (rows of `dims`
/// floats); built once, queried many times from any thread (const queries). The grids are
/// rotated into their principal axes (distances unchanged) and sorted on the first axis; a
/// query walks outwards from its place and stops when the first-axis gap alone exceeds the
/// k-th best, and partial distances stop early.
class GridIndex {
  public:
    /// @param[in] grids count x dims values, copied
    GridIndex(const float* grids, int64_t count, int dims);
    ~GridIndex();
    GridIndex(GridIndex&&) noexcept;
    GridIndex& operator=(GridIndex&&) noexcept;

    int64_t size() const;
    int dims() const;
    /// The k nearest grids by eq. 4, nearest first.
    /// @param[out] indices, distances2 at least k entries each
    /// @param[in] seeds, seedCount grids likely near the query (e.g. its previous answer; up to
    ///            32 are used): they make the search faster, never different.
    /// Returns how many were found (k, or fewer when the index is smaller).
    int knn(const float* query, int k, int32_t* indices, float* distances2, const int32_t* seeds = nullptr,
            int seedCount = 0) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Exhaustive k-NN by eq. 4 (the reference for recall).
int bruteForceGridKnn(const float* grids, int64_t count, int dims, const float* query, int k, int32_t* indices,
                      float* distances2);

/// Eq. 5: sum over nodes of |value difference| + |x-derivative difference| + |y-derivative
/// difference| between two M x M grids.
float gridMatchCost(const float* a, const float* b, int resolution);

}  // namespace mend
