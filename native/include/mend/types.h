// Shared array conventions: positions are N x 3 row-major float32, neighbour lists are CSR.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace mend {

using RowMatrixX3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using PointsRef = Eigen::Ref<const RowMatrixX3f>;

/// Index of a point (a row of a positions array). 32 bits: clouds stay under 2^31 points, and
/// neighbour lists of 32-bit ids take half the memory of 64-bit ones.
using PointIndex = int32_t;

/// Neighbour lists in compressed sparse row form: the neighbours of query i are
/// indices[offsets[i] .. offsets[i+1]), sorted by increasing distance, with their squared
/// distances alongside.
struct Neighborhoods {
    std::vector<int64_t> offsets{0};  ///< size = queries + 1
    std::vector<PointIndex> indices;  ///< neighbour point indices
    std::vector<float> distances2;    ///< squared Euclidean distances, same order

    std::size_t size() const { return offsets.size() - 1; }
    int64_t begin(std::size_t query) const { return offsets[query]; }
    int64_t end(std::size_t query) const { return offsets[query + 1]; }
    int64_t count(std::size_t query) const { return offsets[query + 1] - offsets[query]; }
};

/// Thrown for input that cannot be processed (bad sizes, NaN coordinates, too few points).
/// The message says what is wrong; callers map it to an exit code or a Python ValueError.
class InputError : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

}  // namespace mend
