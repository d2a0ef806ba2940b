// Texture grids (paper 5.3, eq. 3): an M x M regular resampling of the detail texture in the
// PCA frame of a neighbourhood, the point-cloud counterpart of an image patch.
#pragma once

#include "mend/geometry/neighbors.h"
#include "mend/geometry/point_map.h"
#include "mend/interrupter.h"

#include <vector>

namespace mend {

struct TextureGridOptions {
    /// M, nodes per side (paper: 5 or 7). 7 resolves relief down to ~1 spacing with the
    /// default R_C = 3 |E| (node step h = 2 R_G / (M - 1) ~ |E|); 5 is coarser and faster.
    int resolution = 7;
    /// In-plane orientation of the frames: zero = the neighbourhood's principal axes (random
    /// for a round neighbourhood); otherwise X = this direction projected onto the tangent
    /// plane, so that the grids of one hole share an orientation (PCA axes where the direction
    /// lies within 60 degrees of the normal).
    Eigen::Vector3f frameReference = Eigen::Vector3f::Zero();
};

/// k of eq. 3: the nearest projected neighbours averaged into one node.
inline constexpr int kNodeNeighbors = 9;
/// sigma_t of eq. 3 as a fraction of R_G: 0.12 (~0.35 node steps at M = 7) keeps relief of ~1
/// spacing, which the paper's R_G / 2 (1.5 node steps) averages away.
inline constexpr float kNodeSigma = 0.12f;

/// Local frame of a grid: Z = smallest principal axis oriented with the point's normal,
/// Y = middle axis, X = Y x Z (or X along a reference direction, Y = Z x X).
/// Node (i, j) sits at origin + (-R + i h) X + (-R + j h) Y.
struct GridFrame {
    Eigen::Vector3f origin = Eigen::Vector3f::Zero();
    Eigen::Vector3f xAxis = Eigen::Vector3f::UnitX();
    Eigen::Vector3f yAxis = Eigen::Vector3f::UnitY();
    Eigen::Vector3f zAxis = Eigen::Vector3f::UnitZ();
    float radius = 0.0f;  ///< R_G, bounding-circle radius of the projections about the origin
    float step = 0.0f;    ///< h = 2 R_G / (M - 1)
};

/// The node weights of eq. 3 for one neighbourhood: node t uses slots[t*perNode + m] (an index
/// into the neighbourhood, -1 = unused) with Gaussian weights (sigma_t = kNodeSigma R_G)
/// summing to 1.
/// Stored once so that grids of changing values are rebuilt cheaply.
struct GridStencil {
    int resolution = 0;
    int perNode = 0;
    std::vector<int32_t> slots;
    std::vector<float> weights;
};

/// Frame of a neighbourhood and the in-plane coordinates of its members.
/// @param[in] positions  points indexed by `members`
/// @param[in] members    the neighbourhood (N_{R_C}(p_i) or a patching unit)
/// @param[in] count      its size
/// @param[in] origin     grid origin (p_i, or the unit point closest to the centroid)
/// @param[in] normal     orients Z
/// @param[in] resolution M
/// @param[out] projected 2 * count floats: x, y of each member in the frame
/// @param[in] reference  in-plane orientation (TextureGridOptions::frameReference; zero = PCA)
/// Returns false when the neighbourhood is degenerate (fewer than 3 points or zero extent).
bool makeGridFrame(const RowMatrixX3f& positions, const int32_t* members, int64_t count, const Eigen::Vector3f& origin,
                   const Eigen::Vector3f& normal, int resolution, GridFrame& frame, float* projected,
                   const Eigen::Vector3f& reference = Eigen::Vector3f::Zero());

/// The eq. 3 stencil of projected points; `usable` (optional, one flag per point) restricts the
/// nodes to points with known values.
GridStencil makeGridStencil(const float* projected, int64_t count, const GridFrame& frame,
                            const TextureGridOptions& options, const uint8_t* usable = nullptr);

/// Grid values (M*M, row j = y index, column i = x index) from per-member values.
void applyGridStencil(const GridStencil& stencil, const float* memberValues, float* grid);

/// x and y finite differences of a grid (central inside, one-sided at the border), per node step.
void gridDerivatives(const float* grid, int resolution, float* dx, float* dy);

/// Bilinear sample at continuous node coordinates (gx, gy), clamped to the grid.
float sampleGrid(const float* grid, int resolution, float gx, float gy);

/// Grids of many neighbourhoods, several channels sharing frames and stencils.
struct TextureGrids {
    int resolution = 0;
    int channels = 0;
    std::vector<PointIndex> centers;  ///< point index of each grid's origin
    std::vector<GridFrame> frames;    ///< one per grid
    /// channels x grids x (M*M): grid g of channel c starts at (c * grids + g) * M * M.
    std::vector<float> values;

    std::size_t size() const { return centers.size(); }
    int nodes() const { return resolution * resolution; }
    const float* grid(int channel, std::size_t g) const {
        return values.data() + (static_cast<std::size_t>(channel) * size() + g) * static_cast<std::size_t>(nodes());
    }
};

/// Texture grids centred at points of a cloud over N_{radius}(p_i) (paper 5.3).
/// @param[in] positions, normals the cloud (the tree's points) and its unit normals
/// @param[in] tree        kd-tree over `positions`
/// @param[in] centers     points receiving a grid; degenerate neighbourhoods are dropped
/// @param[in] radius      R_C
/// @param[in] channelValues per channel, a per-point array over the whole cloud, or with
///                        `entries` one value per entry of it (a point it does not list reads 0)
/// @param[in] options     M and the frames' orientation
TextureGrids buildTextureGrids(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const KdTree& tree,
                               const std::vector<PointIndex>& centers, float radius,
                               const std::vector<const float*>& channelValues, const TextureGridOptions& options = {},
                               Interrupter* interrupter = nullptr, const PointMap* entries = nullptr);

}  // namespace mend
