#include "mend/detail/texture_synthesis.h"

#include "mend/geometry/neighbors.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>

namespace mend {
namespace {

/// A patching unit's fixed geometry: frame, eq. 3 stencil, members' node coordinates.
struct UnitGeometry {
    bool valid = false;
    GridFrame frame;
    GridStencil stencil;
    std::vector<float> gridX, gridY;  // per member, continuous node coordinates
    std::vector<float> falloff;       // per member, weight of this unit's sample
};

/// Sampling of matched source entries: entry = rotations * grid + turn, the grid turned by
/// turn * (4 / rotations) quarter turns in its plane.
struct SourceSampler {
    const TextureGrids& grids;
    int rotations = 2;
    float sample(int32_t entry, int channel, float gx, float gy) const {
        const int m = grids.resolution;
        const float* g = grids.grid(channel, static_cast<std::size_t>(entry / rotations));
        const float last = static_cast<float>(m - 1);
        // A quarter turn maps node coordinates (x, y) to (y, M-1-x); two map (x, y) to (M-1-x, M-1-y).
        for (int turn = (entry % rotations) * (4 / rotations); turn > 0; --turn) {
            const float x = gx;
            gx = gy;
            gy = last - x;
        }
        return sampleGrid(g, m, gx, gy);
    }
};

/// Ascending sort of the values by three 11-bit radix passes over an order-preserving key of
/// their bits: several times faster than std::sort on the ~300k source node values, and the
/// same sequence, since values that compare equal are the same bits except -0 and +0 (with
/// both present, or any NaN, it is std::sort as before, so the sequence stays the same).
void sortValues(std::vector<float>& values) {
    const std::size_t n = values.size();
    std::vector<uint32_t> keys(n), scratch(n);
    bool negativeZero = false, positiveZero = false, notANumber = false;
    for (std::size_t i = 0; i < n; ++i) {
        uint32_t bits;
        std::memcpy(&bits, &values[i], sizeof bits);
        negativeZero |= bits == 0x80000000u;
        positiveZero |= bits == 0u;
        notANumber |= std::isnan(values[i]);
        keys[i] = (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);  // negatives reversed, below positives
    }
    if ((negativeZero && positiveZero) || notANumber) {
        std::sort(values.begin(), values.end());
        return;
    }
    for (int shift = 0; shift < 32; shift += 11) {
        std::vector<std::size_t> start(2049, 0);
        for (const uint32_t key : keys) ++start[((key >> shift) & 2047u) + 1];
        for (std::size_t b = 1; b < start.size(); ++b) start[b] += start[b - 1];
        for (const uint32_t key : keys) scratch[start[(key >> shift) & 2047u]++] = key;
        keys.swap(scratch);
    }
    for (std::size_t i = 0; i < n; ++i) {
        const uint32_t bits = (keys[i] & 0x80000000u) ? (keys[i] & 0x7FFFFFFFu) : ~keys[i];
        std::memcpy(&values[i], &bits, sizeof bits);
    }
}

/// Rank-preserving map of the unconstrained values of every channel onto the distribution of
/// the source grids' node values, feathered in from the constrained points.
void matchHistograms(const RowMatrixX3f& positions, const std::vector<uint8_t>& constrained, const TextureGrids& sources,
                     const std::vector<UnitGeometry>& geometry, double feather, double featherDepth, std::vector<float>& x) {
    const std::size_t pointCount = constrained.size();
    std::vector<int32_t> free, fixed;
    for (std::size_t p = 0; p < pointCount; ++p) (constrained[p] ? fixed : free).push_back(static_cast<int32_t>(p));
    if (free.size() < 2) return;
    double radius = 0.0;
    int valid = 0;
    for (const UnitGeometry& g : geometry)
        if (g.valid) radius += g.frame.radius, ++valid;
    const double length = feather * (valid ? radius / valid : 0.0);
    std::vector<float> blend(free.size(), 1.0f);
    if (!fixed.empty() && length > 0.0) {
        RowMatrixX3f rim(static_cast<Eigen::Index>(fixed.size()), 3);
        for (std::size_t i = 0; i < fixed.size(); ++i) rim.row(static_cast<Eigen::Index>(i)) = positions.row(fixed[i]);
        const KdTree rimTree(rim);
        std::vector<double> depth(free.size());
        for (std::size_t i = 0; i < free.size(); ++i)
            depth[i] = std::sqrt(rimTree.nearest(positions.row(free[i]).transpose()).second);
        const double holeDepth = *std::max_element(depth.begin(), depth.end());
        const double ramp = featherDepth > 0.0 ? std::min(length, featherDepth * holeDepth) : length;
        for (std::size_t i = 0; i < free.size(); ++i) {
            const double t = ramp > 0.0 ? std::min(1.0, depth[i] / ramp) : 1.0;
            blend[i] = static_cast<float>(t * t * (3.0 - 2.0 * t));  // smoothstep
        }
    }
    const std::size_t nodeCount = sources.size() * static_cast<std::size_t>(sources.nodes());
    std::vector<float> reference(nodeCount);
    std::vector<int32_t> order(free.size());
    for (int c = 0; c < sources.channels; ++c) {
        std::copy_n(sources.values.data() + static_cast<std::size_t>(c) * nodeCount, nodeCount, reference.begin());
        sortValues(reference);
        float* values = x.data() + static_cast<std::size_t>(c) * pointCount;
        std::iota(order.begin(), order.end(), 0);
        std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
            const float va = values[free[static_cast<std::size_t>(a)]], vb = values[free[static_cast<std::size_t>(b)]];
            return va < vb || (va == vb && a < b);
        });
        const double last = static_cast<double>(free.size() - 1);
        for (std::size_t r = 0; r < order.size(); ++r) {
            // The quantile (r + 0.5) / n of the sources, so the extremes are not the sources' own.
            const double at = (static_cast<double>(r) + 0.5) / (last + 1.0) * static_cast<double>(nodeCount - 1);
            const std::size_t lo = static_cast<std::size_t>(at);
            const std::size_t hi = std::min(lo + 1, nodeCount - 1);
            const float target = static_cast<float>(reference[lo] + (at - double(lo)) * (reference[hi] - reference[lo]));
            const std::size_t i = static_cast<std::size_t>(order[r]);
            float& v = values[free[i]];
            v += blend[i] * (target - v);
        }
    }
}

}  // namespace

TextureSynthesisResult synthesizeTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals,
                                         const PatchingUnits& units, const std::vector<uint8_t>& constrained,
                                         const std::vector<float>& knownValues, const TextureGrids& sources,
                                         const TextureSynthesisOptions& options, Interrupter* interrupter,
                                         const std::vector<float>* initialValues) {
    StageScope stage(interrupter, "texture synthesis");
    const std::size_t pointCount = static_cast<std::size_t>(positions.rows());
    const int channels = sources.channels;
    if (normals.rows() != positions.rows() || constrained.size() != pointCount ||
        knownValues.size() != pointCount * static_cast<std::size_t>(channels))
        throw InputError("synthesizeTexture: positions, normals, constraints and known values differ in count");
    if (sources.size() == 0 || channels < 1) throw InputError("synthesizeTexture: no source grids");
    if (initialValues && initialValues->size() != pointCount * static_cast<std::size_t>(channels))
        throw InputError("synthesizeTexture: initial values differ in count from channels x points");
    if (options.candidates < 1 || options.maxIterations < 0)
        throw InputError("synthesizeTexture: candidates >= 1 and maxIterations >= 0 are required");
    if (!(options.histogramFeather >= 0.0) || !(options.histogramFeatherDepth >= 0.0))
        throw InputError("synthesizeTexture: histogramFeather and histogramFeatherDepth must be >= 0");
    const int m = sources.resolution, nodes = m * m;
    const std::size_t unitCount = units.size();
    const double lambda = options.constraintWeight;
    const double mu = initialValues ? std::max(0.0, options.initialWeight) : 0.0;  // pull to the initial values
    const double exponent = options.robust ? options.robustExponent : 2.0;
    const TextureGridOptions gridOptions{m, options.nodeNeighbors, options.nodeSigma, options.frameReference};

    TextureSynthesisResult result;
    result.channels = channels;
    result.matches.assign(unitCount, -1);

    // Unit frames and stencils, built once: the geometry does not change, only the values.
    std::vector<UnitGeometry> geometry(unitCount);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, unitCount, 8), [&](const auto& range) {
        std::vector<float> projected;
        for (std::size_t u = range.begin(); u != range.end(); ++u) {
            const int64_t count = units.count(u);
            const int32_t* members = &units.members[static_cast<std::size_t>(units.offsets[u])];
            projected.resize(static_cast<std::size_t>(2 * count));
            UnitGeometry& g = geometry[u];
            const int32_t origin = units.origins[u];
            g.valid = makeGridFrame(positions, members, count, positions.row(origin).transpose(),
                                    normals.row(origin).transpose(), m, g.frame, projected.data(), options.frameReference);
            if (!g.valid) continue;
            g.stencil = makeGridStencil(projected.data(), count, g.frame, gridOptions);
            g.gridX.resize(static_cast<std::size_t>(count));
            g.gridY.resize(static_cast<std::size_t>(count));
            g.falloff.assign(static_cast<std::size_t>(count), 1.0f);
            const float spread = options.centreFalloff * g.frame.radius;
            for (int64_t q = 0; q < count; ++q) {
                g.gridX[static_cast<std::size_t>(q)] = (projected[static_cast<std::size_t>(2 * q)] + g.frame.radius) / g.frame.step;
                g.gridY[static_cast<std::size_t>(q)] = (projected[static_cast<std::size_t>(2 * q + 1)] + g.frame.radius) / g.frame.step;
                const float px = projected[static_cast<std::size_t>(2 * q)], py = projected[static_cast<std::size_t>(2 * q + 1)];
                if (spread > 0.0f) g.falloff[static_cast<std::size_t>(q)] = std::exp(-(px * px + py * py) / (2.0f * spread * spread));
            }
        }
    });

    // The database: every source grid in `rotations` in-plane turns (the in-plane sign of a
    // PCA frame is arbitrary), matched on channel 0.
    if (options.rotations != 1 && options.rotations != 2 && options.rotations != 4)
        throw InputError("synthesizeTexture: rotations must be 1, 2 or 4");
    const SourceSampler sampler{sources, options.rotations};
    const std::size_t entryCount = static_cast<std::size_t>(options.rotations) * sources.size();
    std::vector<float> entries(entryCount * static_cast<std::size_t>(nodes));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, entryCount, 256), [&](const auto& range) {
        for (std::size_t e = range.begin(); e != range.end(); ++e)
            for (int j = 0; j < m; ++j)
                for (int i = 0; i < m; ++i)
                    entries[e * nodes + static_cast<std::size_t>(j * m + i)] =
                        sampler.sample(static_cast<int32_t>(e), 0, static_cast<float>(i), static_cast<float>(j));
    });
    const GridIndex index(entries.data(), static_cast<int64_t>(entryCount), nodes, options.search);
    double sourceSquare = 0.0;
    for (std::size_t t = 0; t < sources.size() * static_cast<std::size_t>(nodes); ++t) sourceSquare += double(sources.values[t]) * sources.values[t];
    sourceSquare /= static_cast<double>(sources.size() * nodes);
    throwIfInterrupted(interrupter, 5);

    // x: channels x points, starting from the known values.
    std::vector<float>& x = result.values;
    x.assign(pointCount * static_cast<std::size_t>(channels), 0.0f);
    for (std::size_t p = 0; p < pointCount; ++p)
        for (int c = 0; c < channels; ++c) {
            const std::size_t k = c * pointCount + p;
            if (constrained[p]) x[k] = knownValues[k];
            else if (initialValues) x[k] = (*initialValues)[k];
        }

    auto memberValues = [&](std::size_t u, std::vector<float>& out) {
        const int64_t begin = units.offsets[u], count = units.count(u);
        out.resize(static_cast<std::size_t>(count));
        for (int64_t q = 0; q < count; ++q) out[static_cast<std::size_t>(q)] = x[static_cast<std::size_t>(units.members[static_cast<std::size_t>(begin + q)])];
    };
    // ||x_u - z_u||^2 over the unit's points (channel 0): the quantity the energy sums.
    auto sampleDistance = [&](std::size_t u, int32_t entry) {
        const int64_t begin = units.offsets[u], count = units.count(u);
        const UnitGeometry& g = geometry[u];
        double sum = 0.0;
        for (int64_t q = 0; q < count; ++q) {
            const float z = sampler.sample(entry, 0, g.gridX[static_cast<std::size_t>(q)], g.gridY[static_cast<std::size_t>(q)]);
            const double d = x[static_cast<std::size_t>(units.members[static_cast<std::size_t>(begin + q)])] - z;
            sum += g.falloff[static_cast<std::size_t>(q)] * d * d;
        }
        return sum;
    };
    // Eq. 4 candidates, the best of them by eq. 5. Each unit's last candidates and its match
    // seed its next search (its values move little between iterations): a faster search, the
    // same candidates.
    const std::size_t candidateCount = static_cast<std::size_t>(options.candidates);
    std::vector<int32_t> lastCandidates(unitCount * (candidateCount + 1), -1);
    auto bestMatch = [&](std::size_t u, const float* targetGrid) {
        std::vector<int32_t> ids(candidateCount);
        std::vector<float> d2(candidateCount);
        int32_t* seeds = lastCandidates.data() + u * (candidateCount + 1);
        seeds[candidateCount] = result.matches[u];
        const int found = index.knn(targetGrid, options.candidates, ids.data(), d2.data(), seeds,
                                    static_cast<int>(candidateCount + 1));
        std::fill_n(seeds, candidateCount, -1);
        std::copy_n(ids.data(), found, seeds);
        int32_t best = -1;
        float bestCost = INFINITY;
        for (int t = 0; t < found; ++t) {
            const float cost = gridMatchCost(targetGrid, entries.data() + static_cast<std::size_t>(ids[t]) * nodes, m);
            if (cost < bestCost || (cost == bestCost && ids[t] < best)) {
                bestCost = cost;
                best = ids[t];
            }
        }
        return best;
    };

    // Initialisation from the rim inwards.
    std::mt19937_64 rng(options.seed);
    std::uniform_int_distribution<int32_t> anyEntry(0, static_cast<int32_t>(entryCount - 1));
    std::vector<int32_t> randomEntry(unitCount);
    for (std::size_t u = 0; u < unitCount; ++u) randomEntry[u] = anyEntry(rng);  // drawn in unit order
    if (initialValues) {
        // From the given estimate: every unit matched from its full grid of the initial values
        // (independent per unit, so in parallel into per-unit slots).
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, unitCount, 4), [&](const auto& range) {
            std::vector<float> values, grid(static_cast<std::size_t>(nodes));
            for (std::size_t u = range.begin(); u != range.end(); ++u) {
                if (!geometry[u].valid) continue;
                memberValues(u, values);
                applyGridStencil(geometry[u].stencil, values.data(), grid.data());
                const int32_t found = bestMatch(u, grid.data());
                result.matches[u] = found >= 0 ? found : randomEntry[u];
            }
        });
    } else {
        std::vector<uint8_t> known(constrained);
        std::vector<std::size_t> order(unitCount);
        std::iota(order.begin(), order.end(), std::size_t(0));
        if (options.propagateInitialization) {
            // Distance of each unit's origin to the nearest constrained point.
            std::vector<int32_t> constrainedIds;
            for (std::size_t p = 0; p < pointCount; ++p)
                if (constrained[p]) constrainedIds.push_back(static_cast<int32_t>(p));
            std::vector<float> rimDistance(unitCount, 0.0f);
            if (!constrainedIds.empty()) {
                RowMatrixX3f rim(static_cast<Eigen::Index>(constrainedIds.size()), 3);
                for (std::size_t i = 0; i < constrainedIds.size(); ++i) rim.row(static_cast<Eigen::Index>(i)) = positions.row(constrainedIds[i]);
                const KdTree rimTree(rim);
                for (std::size_t u = 0; u < unitCount; ++u)
                    rimDistance[u] = std::sqrt(rimTree.nearest(positions.row(units.origins[u]).transpose()).second);
            }
            // Seeded jitter of the order within rings two node steps wide.
            std::uniform_real_distribution<float> jitter(0.0f, 2.0f);
            for (std::size_t u = 0; u < unitCount; ++u) rimDistance[u] += jitter(rng) * geometry[u].frame.step;
            std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return rimDistance[a] < rimDistance[b]; });
        }
        // One unit's start: matched from its known points, or its random entry. Without
        // propagation the units do not depend on each other and run in parallel.
        struct Scratch {
            std::vector<float> values, grid;
            std::vector<uint8_t> usable;
            std::vector<float> projected;
        };
        auto initialiseUnit = [&](std::size_t u, Scratch& scratch) {
            std::vector<float>& values = scratch.values;
            std::vector<float>& grid = scratch.grid;
            std::vector<uint8_t>& usable = scratch.usable;
            std::vector<float>& projected = scratch.projected;
            grid.resize(static_cast<std::size_t>(nodes));
            if (!geometry[u].valid) return;
            const int64_t begin = units.offsets[u], count = units.count(u);
            usable.resize(static_cast<std::size_t>(count));
            int usableCount = 0;
            for (int64_t q = 0; q < count; ++q) {
                usable[static_cast<std::size_t>(q)] = known[static_cast<std::size_t>(units.members[static_cast<std::size_t>(begin + q)])];
                usableCount += usable[static_cast<std::size_t>(q)];
            }
            int32_t entry = randomEntry[u];
            if (usableCount > 0) {
                // A grid of the known points only (eq. 3 over them).
                projected.resize(static_cast<std::size_t>(2 * count));
                const UnitGeometry& g = geometry[u];
                for (int64_t q = 0; q < count; ++q) {
                    projected[static_cast<std::size_t>(2 * q)] = g.gridX[static_cast<std::size_t>(q)] * g.frame.step - g.frame.radius;
                    projected[static_cast<std::size_t>(2 * q + 1)] = g.gridY[static_cast<std::size_t>(q)] * g.frame.step - g.frame.radius;
                }
                const GridStencil partial = makeGridStencil(projected.data(), count, g.frame, gridOptions, usable.data());
                memberValues(u, values);
                applyGridStencil(partial, values.data(), grid.data());
                const int32_t found = bestMatch(u, grid.data());
                if (found >= 0) entry = found;
            }
            result.matches[u] = entry;
            if (options.propagateInitialization)
                for (int64_t q = 0; q < count; ++q) {
                    const std::size_t p = static_cast<std::size_t>(units.members[static_cast<std::size_t>(begin + q)]);
                    if (known[p]) continue;
                    for (int c = 0; c < channels; ++c)
                        x[c * pointCount + p] = sampler.sample(entry, c, geometry[u].gridX[static_cast<std::size_t>(q)], geometry[u].gridY[static_cast<std::size_t>(q)]);
                    known[p] = 1;
                }
        };
        if (options.propagateInitialization) {
            Scratch scratch;
            for (const std::size_t u : order) initialiseUnit(u, scratch);
        } else {
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, unitCount, 4), [&](const auto& range) {
                Scratch scratch;
                for (std::size_t u = range.begin(); u != range.end(); ++u) initialiseUnit(u, scratch);
            });
        }
    }

    std::vector<double> unitWeight(unitCount, 1.0);
    std::vector<double> distance(unitCount, 0.0);
    auto computeDistances = [&] {
        tbb::parallel_for(std::size_t(0), unitCount, [&](std::size_t u) {
            distance[u] = result.matches[u] >= 0 ? sampleDistance(u, result.matches[u]) : 0.0;
        });
    };
    auto energy = [&] {
        double e = 0.0;
        for (std::size_t u = 0; u < unitCount; ++u)
            if (result.matches[u] >= 0) e += std::pow(distance[u], 0.5 * exponent);
        for (std::size_t p = 0; p < pointCount; ++p)
            if (constrained[p]) {
                const double d = x[p] - knownValues[p];
                e += lambda * d * d;
            } else if (mu > 0.0) {
                const double d = x[p] - (*initialValues)[p];
                e += mu * d * d;
            }
        return e;
    };
    // The units covering each point, as (unit, member slot) pairs in unit order: the sums over
    // a point's samples below run over them in the order a unit-by-unit loop adds them, so
    // the points can be summed in parallel with the same result.
    std::vector<int64_t> coverOffsets(pointCount + 1, 0);
    for (const int32_t p : units.members) ++coverOffsets[static_cast<std::size_t>(p) + 1];
    for (std::size_t p = 0; p < pointCount; ++p) coverOffsets[p + 1] += coverOffsets[p];
    std::vector<int32_t> coverUnit(units.members.size()), coverSlot(units.members.size());
    {
        std::vector<int64_t> next(coverOffsets.begin(), coverOffsets.end() - 1);
        for (std::size_t u = 0; u < unitCount; ++u)
            for (int64_t q = 0; q < units.count(u); ++q) {
                const std::size_t p = static_cast<std::size_t>(units.members[static_cast<std::size_t>(units.offsets[u] + q)]);
                const std::size_t slot = static_cast<std::size_t>(next[p]++);
                coverUnit[slot] = static_cast<int32_t>(u);
                coverSlot[slot] = static_cast<int32_t>(q);
            }
    }
    // E-step: the least-squares minimiser for fixed matches and weights: every point is the
    // weighted mean of the samples of the units covering it and, if constrained, its known
    // value with weight lambda. Each point's sums run in unit order (deterministic).
    // Sums over the matched units covering point p, in unit order, of weight(u, q) times their
    // samples (into numerator, one per channel); returns the sum of the weights.
    auto gatherSamples = [&](std::size_t p, const auto& weight, std::vector<double>& numerator) {
        double denominator = 0.0;
        std::fill(numerator.begin(), numerator.end(), 0.0);
        for (int64_t e = coverOffsets[p]; e < coverOffsets[p + 1]; ++e) {
            const std::size_t u = static_cast<std::size_t>(coverUnit[static_cast<std::size_t>(e)]);
            if (result.matches[u] < 0) continue;
            const std::size_t q = static_cast<std::size_t>(coverSlot[static_cast<std::size_t>(e)]);
            const UnitGeometry& g = geometry[u];
            const double w = weight(u, q);
            denominator += w;
            for (int c = 0; c < channels; ++c)
                numerator[static_cast<std::size_t>(c)] += w * sampler.sample(result.matches[u], c, g.gridX[q], g.gridY[q]);
        }
        return denominator;
    };
    auto eStep = [&] {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pointCount, 256), [&](const auto& range) {
            std::vector<double> numerator(static_cast<std::size_t>(channels));
            for (std::size_t p = range.begin(); p != range.end(); ++p) {
                const double denominator = gatherSamples(
                    p, [&](std::size_t u, std::size_t q) { return unitWeight[u] * geometry[u].falloff[q]; }, numerator);
                // Constrained points are pulled to their known values, the others (weight mu)
                // to the initial values when they are given as a soft target.
                const double pull = constrained[p] ? lambda : mu;
                if (denominator + pull <= 0.0) continue;
                const std::vector<float>& target = constrained[p] ? knownValues : (mu > 0.0 ? *initialValues : knownValues);
                for (int c = 0; c < channels; ++c) {
                    const std::size_t k = c * pointCount + p;
                    x[k] = static_cast<float>((numerator[static_cast<std::size_t>(c)] + pull * target[k]) / (denominator + pull));
                }
            }
        });
    };
    auto updateWeights = [&] {
        if (!options.robust) return;
        tbb::parallel_for(std::size_t(0), unitCount, [&](std::size_t u) {
            // Majorizer of ||e||^r at the current residual (IRLS): (r/2) ||e||^(r-2).
            const double floor = 1e-6 * sourceSquare * static_cast<double>(units.count(u)) + 1e-30;
            unitWeight[u] = 0.5 * exponent * std::pow(std::max(distance[u], floor), 0.5 * (exponent - 2.0));
        });
    };

    computeDistances();
    updateWeights();
    eStep();
    computeDistances();
    result.energy.push_back(energy());

    std::vector<int32_t> proposal(unitCount);
    for (int iteration = 1; iteration <= options.maxIterations; ++iteration) {
        throwIfInterrupted(interrupter, 5 + 95 * iteration / std::max(1, options.maxIterations));
        // M-step: each unit's nearest source for the current values; kept only if it lowers the
        // unit's term, so the energy cannot rise.
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, unitCount, 4), [&](const auto& range) {
            std::vector<float> values, grid(static_cast<std::size_t>(nodes));
            for (std::size_t u = range.begin(); u != range.end(); ++u) {
                proposal[u] = result.matches[u];
                if (!geometry[u].valid) continue;
                memberValues(u, values);
                applyGridStencil(geometry[u].stencil, values.data(), grid.data());
                const int32_t found = bestMatch(u, grid.data());
                if (found >= 0 && found != result.matches[u] && sampleDistance(u, found) < distance[u]) proposal[u] = found;
            }
        });
        int changed = 0;
        for (std::size_t u = 0; u < unitCount; ++u) changed += proposal[u] != result.matches[u];
        result.matches.swap(proposal);
        computeDistances();
        updateWeights();
        eStep();
        computeDistances();
        result.energy.push_back(energy());
        result.changedMatches.push_back(changed);
        result.iterations = iteration;
        if (changed == 0) break;
    }
    if (options.outputFalloff > 0.0f) {
        // Output blend: the final matches' samples at each unconstrained point, weighted by a
        // sharp falloff about each unit's origin (no IRLS weights: a unit's relief is taken whole).
        // Point by point over the covering units in unit order, as the E-step.
        result.matchedValues = x;
        // Floored so that a point far from every origin still gets its nearest units.
        auto falloff = [&](std::size_t u, std::size_t q) {
            const UnitGeometry& g = geometry[u];
            const float spread = options.outputFalloff * g.frame.radius;
            const float px = g.gridX[q] * g.frame.step - g.frame.radius;
            const float py = g.gridY[q] * g.frame.step - g.frame.radius;
            return std::max(std::exp(-double(px * px + py * py) / (2.0 * spread * spread)), 1e-300);
        };
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pointCount, 256), [&](const auto& range) {
            std::vector<double> numerator(static_cast<std::size_t>(channels));
            for (std::size_t p = range.begin(); p != range.end(); ++p) {
                const double denominator = gatherSamples(p, falloff, numerator);
                if (denominator <= 0.0) continue;
                for (int c = 0; c < channels; ++c) {
                    const float blended = static_cast<float>(numerator[static_cast<std::size_t>(c)] / denominator);
                    result.matchedValues[c * pointCount + p] = blended;
                    if (!constrained[p]) x[c * pointCount + p] = blended;
                }
            }
        });
    }
    if (options.histogramMatching) matchHistograms(positions, constrained, sources, geometry, options.histogramFeather,
                                                   options.histogramFeatherDepth, x);
    return result;
}

}  // namespace mend
