// Nearest texture grids (paper 5.4): k candidates by eq. 4 (sum of squared differences), then
// the best by eq. 5 (values plus x and y derivatives, L1).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace mend {

enum class GridSearchMethod {
    /// Exact k-NN: grids rotated into their principal axes (distances unchanged), sorted on the
    /// first axis; the scan walks outwards from the query and stops when the first-axis gap
    /// alone exceeds the k-th best; partial distances stop early. Recall 1.
    Exact,
    /// p-stable locality-sensitive hashing (Datar et al. 2004), as the paper; candidates from
    /// all tables re-ranked exactly. Approximate.
    Lsh,
};

struct GridSearchOptions {
    GridSearchMethod method = GridSearchMethod::Exact;
    /// LSH tables (L); more raises recall and cost.
    int lshTables = 24;
    /// Hash functions per table (K); more makes buckets smaller (faster, lower recall).
    int lshHashes = 6;
    /// Bucket width w as a multiple of the database's RMS spread per hash direction (scale-free).
    float lshWidthScale = 1.0f;
    /// Seed of the LSH projections.
    uint64_t seed = 1;
};

/// Index over a fixed set of equally sized grids (rows of `dims` floats); built once, queried
/// many times from any thread (const queries).
class GridIndex {
  public:
    /// @param[in] grids count x dims values, copied
    GridIndex(const float* grids, int64_t count, int dims, const GridSearchOptions& options = {});
    ~GridIndex();
    GridIndex(GridIndex&&) noexcept;
    GridIndex& operator=(GridIndex&&) noexcept;

    int64_t size() const;
    int dims() const;
    /// The k nearest grids by eq. 4, nearest first.
    /// @param[out] indices, distances2 at least k entries each
    /// @param[in] seeds, seedCount grids likely near the query (e.g. its previous answer; up to
    ///            32 are used): Exact only; they make the search faster, never different.
    /// Returns how many were found (k, or fewer when the index is small / LSH finds fewer).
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
