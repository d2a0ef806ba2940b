#include "mend/detail/texture_grid.h"

#include "mend/geometry/principal_axes.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace mend {

bool makeGridFrame(const RowMatrixX3f& positions, const int32_t* members, int64_t count, const Eigen::Vector3f& origin,
                   const Eigen::Vector3f& normal, int resolution, GridFrame& frame, float* projected,
                   const Eigen::Vector3f& reference) {
    if (count < 3 || resolution < 2) return false;
    const PrincipalAxes pca = principalAxes(positions, members, static_cast<std::size_t>(count));
    Eigen::Vector3d z = pca.axes.col(0);
    if (z.dot(normal.cast<double>()) < 0.0) z = -z;
    Eigen::Vector3d y = pca.axes.col(1);
    Eigen::Vector3d x = y.cross(z);
    const Eigen::Vector3d along = reference.cast<double>() - reference.cast<double>().dot(z) * z;
    if (along.norm() > 0.5 * reference.cast<double>().norm()) {  // never for a zero reference
        x = along.normalized();
        y = z.cross(x);
    }
    frame.origin = origin;
    frame.xAxis = x.cast<float>();
    frame.yAxis = y.cast<float>();
    frame.zAxis = z.cast<float>();
    float radius2 = 0.0f;
    for (int64_t j = 0; j < count; ++j) {
        const Eigen::Vector3f d = positions.row(members[j]).transpose() - origin;
        const float px = d.dot(frame.xAxis), py = d.dot(frame.yAxis);
        projected[2 * j] = px;
        projected[2 * j + 1] = py;
        radius2 = std::max(radius2, px * px + py * py);
    }
    frame.radius = std::sqrt(radius2);
    frame.step = 2.0f * frame.radius / static_cast<float>(resolution - 1);
    return frame.radius > 0.0f;
}

GridStencil makeGridStencil(const float* projected, int64_t count, const GridFrame& frame,
                            const TextureGridOptions& options, const uint8_t* usable) {
    GridStencil stencil;
    const int m = options.resolution;
    stencil.resolution = m;
    stencil.perNode = kNodeNeighbors;
    const int per = stencil.perNode;
    stencil.slots.assign(static_cast<std::size_t>(m * m * per), -1);
    stencil.weights.assign(static_cast<std::size_t>(m * m * per), 0.0f);
    const float sigma = kNodeSigma * frame.radius;
    const float inv2s2 = sigma > 0.0f ? 1.0f / (2.0f * sigma * sigma) : 0.0f;
    // The usable members bucketed into m x m cells of side h centred on the nodes (CSR, members
    // in increasing order within a cell), so that each node reads the cells around it ring by
    // ring instead of every member.
    const float h = frame.step;
    const auto cellOf = [&](float coordinate) {
        return std::clamp(static_cast<int>(std::floor((coordinate + frame.radius) / h + 0.5f)), 0, m - 1);
    };
    // Per-thread scratch: a texture optimisation builds thousands of stencils.
    struct Buckets {
        std::vector<int32_t> start, cell, fill, member;
        std::vector<float> x, y;
    };
    thread_local Buckets b;
    const std::size_t n = static_cast<std::size_t>(count), cells = static_cast<std::size_t>(m * m);
    b.start.assign(cells + 1, 0);
    b.cell.assign(n, -1);
    for (std::size_t q = 0; q < n; ++q) {
        if (usable && !usable[q]) continue;
        b.cell[q] = cellOf(projected[2 * q + 1]) * m + cellOf(projected[2 * q]);
        ++b.start[static_cast<std::size_t>(b.cell[q]) + 1];
    }
    for (std::size_t c = 0; c < cells; ++c) b.start[c + 1] += b.start[c];
    const std::size_t kept = static_cast<std::size_t>(b.start[cells]);
    b.member.resize(kept), b.x.resize(kept), b.y.resize(kept);
    b.fill.assign(b.start.begin(), b.start.end() - 1);
    for (std::size_t q = 0; q < n; ++q)
        if (b.cell[q] >= 0) {
            const std::size_t k = static_cast<std::size_t>(b.fill[static_cast<std::size_t>(b.cell[q])]++);
            b.member[k] = static_cast<int32_t>(q), b.x[k] = projected[2 * q], b.y[k] = projected[2 * q + 1];
        }
    // The per nearest (distance^2, member) pairs of each node, ascending, kept by insertion
    // into a short sorted list: the per smallest pairs, as if all were sorted. A member in ring
    // r + 1 or beyond is at least (r + 1/2) h from the node (less a margin for the cells'
    // rounding), so the search stops once that exceeds the per-th distance found.
    std::vector<std::pair<float, int32_t>> order(static_cast<std::size_t>(per));
    for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i) {
            const float tx = -frame.radius + i * frame.step, ty = -frame.radius + j * frame.step;
            int take = 0;
            const int lastRing = std::max({i, m - 1 - i, j, m - 1 - j});
            const auto visit = [&](int ci, int cj) {
                const int c = cj * m + ci;
                const std::size_t end = static_cast<std::size_t>(b.start[static_cast<std::size_t>(c + 1)]);
                for (std::size_t k = static_cast<std::size_t>(b.start[static_cast<std::size_t>(c)]); k < end; ++k) {
                    const float dx = b.x[k] - tx, dy = b.y[k] - ty;
                    const std::pair<float, int32_t> candidate(dx * dx + dy * dy, b.member[k]);
                    int slot = take;
                    if (take < per) {
                        ++take;
                    } else if (candidate < order[static_cast<std::size_t>(per - 1)]) {
                        slot = per - 1;
                    } else {
                        continue;
                    }
                    for (; slot > 0 && candidate < order[static_cast<std::size_t>(slot - 1)]; --slot)
                        order[static_cast<std::size_t>(slot)] = order[static_cast<std::size_t>(slot - 1)];
                    order[static_cast<std::size_t>(slot)] = candidate;
                }
            };
            for (int ring = 0; ring <= lastRing; ++ring) {
                // The cells at Chebyshev distance `ring` from the node's: two rows, two columns.
                const int left = std::max(0, i - ring), right = std::min(m - 1, i + ring);
                if (j - ring >= 0)
                    for (int ci = left; ci <= right; ++ci) visit(ci, j - ring);
                if (ring > 0 && j + ring < m)
                    for (int ci = left; ci <= right; ++ci) visit(ci, j + ring);
                for (int cj = std::max(0, j - ring + 1); cj <= std::min(m - 1, j + ring - 1); ++cj) {
                    if (i - ring >= 0) visit(i - ring, cj);
                    if (i + ring < m) visit(i + ring, cj);
                }
                const float reach = (static_cast<float>(ring) + 0.49f) * h;
                if (take == per && reach * reach > order[static_cast<std::size_t>(per - 1)].first) break;
            }
            const std::size_t base = static_cast<std::size_t>((j * m + i) * per);
            float sum = 0.0f;
            for (int t = 0; t < take; ++t) {
                const float w = std::exp(-order[static_cast<std::size_t>(t)].first * inv2s2);
                stencil.slots[base + static_cast<std::size_t>(t)] = order[static_cast<std::size_t>(t)].second;
                stencil.weights[base + static_cast<std::size_t>(t)] = w;
                sum += w;
            }
            for (int t = 0; t < take; ++t)
                stencil.weights[base + static_cast<std::size_t>(t)] /= (sum > 0.0f ? sum : 1.0f);
        }
    return stencil;
}

void applyGridStencil(const GridStencil& stencil, const float* memberValues, float* grid) {
    const int nodes = stencil.resolution * stencil.resolution;
    for (int t = 0; t < nodes; ++t) {
        float value = 0.0f;
        for (int s = 0; s < stencil.perNode; ++s) {
            const std::size_t k = static_cast<std::size_t>(t * stencil.perNode + s);
            if (stencil.slots[k] < 0) break;
            value += stencil.weights[k] * memberValues[stencil.slots[k]];
        }
        grid[t] = value;
    }
}

void gridDerivatives(const float* grid, int m, float* dx, float* dy) {
    for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i) {
            const int il = std::max(i - 1, 0), ir = std::min(i + 1, m - 1);
            const int jl = std::max(j - 1, 0), jr = std::min(j + 1, m - 1);
            dx[j * m + i] = (grid[j * m + ir] - grid[j * m + il]) / static_cast<float>(ir - il);
            dy[j * m + i] = (grid[jr * m + i] - grid[jl * m + i]) / static_cast<float>(jr - jl);
        }
}

float sampleGrid(const float* grid, int m, float gx, float gy) {
    gx = std::clamp(gx, 0.0f, static_cast<float>(m - 1));
    gy = std::clamp(gy, 0.0f, static_cast<float>(m - 1));
    const int i0 = std::min(static_cast<int>(gx), m - 2), j0 = std::min(static_cast<int>(gy), m - 2);
    const float fx = gx - i0, fy = gy - j0;
    const float* row0 = grid + j0 * m;
    const float* row1 = row0 + m;
    return (1 - fy) * ((1 - fx) * row0[i0] + fx * row0[i0 + 1]) + fy * ((1 - fx) * row1[i0] + fx * row1[i0 + 1]);
}

TextureGrids buildTextureGrids(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const KdTree& tree,
                               const std::vector<PointIndex>& centers, float radius,
                               const std::vector<const float*>& channelValues, const TextureGridOptions& options,
                               Interrupter* interrupter, const PointMap* entries) {
    StageScope stage(interrupter, "texture grids");
    if (options.resolution < 2) throw InputError("buildTextureGrids: resolution must be at least 2");
    if (!(radius > 0.0f)) throw InputError("buildTextureGrids: radius must be positive");
    const int m = options.resolution, nodes = m * m;
    const int channels = static_cast<int>(channelValues.size());
    const std::size_t n = centers.size();
    RowMatrixX3f queries(static_cast<Eigen::Index>(n), 3);
    for (std::size_t i = 0; i < n; ++i) queries.row(static_cast<Eigen::Index>(i)) = positions.row(centers[i]);
    const Neighborhoods support = tree.radius(queries, radius);
    throwIfInterrupted(interrupter, 30);

    // Build into per-centre slots, then compact the valid ones in order (deterministic).
    std::vector<float> scratch(static_cast<std::size_t>(channels) * n * static_cast<std::size_t>(nodes), 0.0f);
    std::vector<GridFrame> frames(n);
    std::vector<uint8_t> valid(n, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 64), [&](const auto& range) {
        std::vector<float> projected, values;
        std::vector<int32_t> slots;  // each member's row in the channels
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            const int64_t count = support.count(i);
            const PointIndex* members = &support.indices[static_cast<std::size_t>(support.begin(i))];
            projected.resize(static_cast<std::size_t>(2 * count));
            if (!makeGridFrame(positions, members, count, positions.row(centers[i]).transpose(),
                               normals.row(centers[i]).transpose(), m, frames[i], projected.data(),
                               options.frameReference))
                continue;
            const GridStencil stencil = makeGridStencil(projected.data(), count, frames[i], options);
            values.resize(static_cast<std::size_t>(count));
            slots.resize(static_cast<std::size_t>(count));
            for (int64_t q = 0; q < count; ++q)
                slots[static_cast<std::size_t>(q)] = entries ? entries->find(members[q]) : members[q];
            for (int c = 0; c < channels; ++c) {
                const float* channel = channelValues[static_cast<std::size_t>(c)];
                for (int64_t q = 0; q < count; ++q) {
                    const int32_t slot = slots[static_cast<std::size_t>(q)];
                    values[static_cast<std::size_t>(q)] = slot >= 0 ? channel[slot] : 0.0f;
                }
                applyGridStencil(stencil, values.data(),
                                 scratch.data() + (static_cast<std::size_t>(c) * n + i) * nodes);
            }
            valid[i] = 1;
        }
    });
    throwIfInterrupted(interrupter, 90);

    TextureGrids grids;
    grids.resolution = m;
    grids.channels = channels;
    for (std::size_t i = 0; i < n; ++i)
        if (valid[i]) {
            grids.centers.push_back(centers[i]);
            grids.frames.push_back(frames[i]);
        }
    const std::size_t kept = grids.centers.size();
    grids.values.resize(static_cast<std::size_t>(channels) * kept * nodes);
    for (int c = 0; c < channels; ++c) {
        std::size_t g = 0;
        for (std::size_t i = 0; i < n; ++i)
            if (valid[i]) {
                std::copy_n(scratch.data() + (static_cast<std::size_t>(c) * n + i) * nodes, nodes,
                            grids.values.data() + (static_cast<std::size_t>(c) * kept + g) * nodes);
                ++g;
            }
    }
    return grids;
}

}  // namespace mend
