#include "mend/detail/texture_synthesis.h"

#include "mend/geometry/neighbors.h"
#include "mend/numeric.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>

namespace mend {
namespace {

// Kwatra's robust exponent r of ||x_u - z_u||^r: less than 2, so that a unit whose best match
// is poor weighs less in the E step.
constexpr double kRobustExponent = 0.8;
// In-plane turns of every source grid in the database: as built and turned 180 degrees (a PCA
// frame's in-plane sign is arbitrary; quarter turns measured no better, docs/decisions.md).
constexpr int kRotations = 2;
// k of eq. 4: candidates re-ranked by eq. 5.
constexpr int kCandidates = 8;
// Each unit's samples are weighted by exp(-d^2 / (2 (f R_G)^2)), d the distance to the unit's
// origin, with this f in the energy and the E step: overlaps blend over a narrow band instead
// of averaging whole patches (which flattens the relief).
constexpr float kCenterFalloff = 0.3f;
// The same falloff for the returned values, sharper: overlapping, slightly misaligned copies
// are not averaged into each other; the feather keeps the seams continuous.
constexpr float kOutputFalloff = 0.2f;
// The histogram matching fades in from the constrained points over kHistogramFeather unit radii
// R_G, at most kHistogramFeatherDepth of the hole's depth (so that a hole only a few unit
// radii across still gets the sources' distribution in its middle).
constexpr double kHistogramFeather = 1.0;
constexpr double kHistogramFeatherDepth = 0.5;
// The IRLS weight's distance floor, per unit point, as a fraction of the sources' mean square.
constexpr double kWeightFloor = 1e-6;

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
    int rotations = kRotations;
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
/// both present, or any NaN, it falls back to std::sort, which gives that sequence).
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

/// The histogram matching's blend per unconstrained point (`free`): smoothstep from 0 at the
/// constrained points to 1 at the feather's length from them.
std::vector<float> histogramBlend(const RowMatrixX3f& positions, const std::vector<PointIndex>& free,
                                  const std::vector<PointIndex>& fixed, const std::vector<UnitGeometry>& geometry) {
    double radius = 0.0;
    int valid = 0;
    for (const UnitGeometry& g : geometry)
        if (g.valid) radius += g.frame.radius, ++valid;
    const double length = kHistogramFeather * (valid ? radius / valid : 0.0);
    std::vector<float> blend(free.size(), 1.0f);
    if (fixed.empty() || !(length > 0.0)) return blend;
    RowMatrixX3f rim(static_cast<Eigen::Index>(fixed.size()), 3);
    for (std::size_t i = 0; i < fixed.size(); ++i) rim.row(static_cast<Eigen::Index>(i)) = positions.row(fixed[i]);
    const KdTree rimTree(rim);
    std::vector<double> depth(free.size());
    for (std::size_t i = 0; i < free.size(); ++i)
        depth[i] = std::sqrt(rimTree.nearest(positions.row(free[i]).transpose()).second);
    const double holeDepth = *std::max_element(depth.begin(), depth.end());
    const double ramp = std::min(length, kHistogramFeatherDepth * holeDepth);
    for (std::size_t i = 0; i < free.size(); ++i) {
        const double t = ramp > 0.0 ? std::min(1.0, depth[i] / ramp) : 1.0;
        blend[i] = static_cast<float>(smoothstep(t));
    }
    return blend;
}

/// Rank-preserving map of the unconstrained values of every channel onto the distribution of
/// the source grids' node values, feathered in from the constrained points.
void matchHistograms(const RowMatrixX3f& positions, const std::vector<uint8_t>& constrained,
                     const TextureGrids& sources, const std::vector<UnitGeometry>& geometry, std::vector<float>& x) {
    const std::size_t pointCount = constrained.size();
    std::vector<PointIndex> free, fixed;
    for (std::size_t p = 0; p < pointCount; ++p) (constrained[p] ? fixed : free).push_back(static_cast<PointIndex>(p));
    if (free.size() < 2) return;
    const std::vector<float> blend = histogramBlend(positions, free, fixed, geometry);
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
            const float target =
                static_cast<float>(reference[lo] + (at - double(lo)) * (reference[hi] - reference[lo]));
            const std::size_t i = static_cast<std::size_t>(order[r]);
            float& v = values[free[i]];
            v += blend[i] * (target - v);
        }
    }
}

}  // namespace

struct TextureOptimizer::Impl {
    Impl(const RowMatrixX3f& positions, const RowMatrixX3f& normals, const PatchingUnits& units,
         const std::vector<uint8_t>& constrained, const std::vector<float>& knownValues, const TextureGrids& sources,
         const TextureSynthesisOptions& options);

    const RowMatrixX3f& positions;
    const PatchingUnits& units;
    const std::vector<uint8_t>& constrained;
    const std::vector<float>& knownValues;
    const TextureGrids& sources;
    const TextureSynthesisOptions options;
    const std::size_t pointCount, unitCount;
    const int channels, m, nodes;
    const SourceSampler sampler;
    std::vector<UnitGeometry> geometry;  ///< per unit: frame, stencil, members' node coordinates
    std::vector<float> entries;          ///< the database: every source grid in kRotations turns
    std::unique_ptr<GridIndex> index;
    double sourceSquare = 0.0;  ///< mean square of the sources' node values
    std::vector<float> x;       ///< channels x points
    std::vector<int32_t> matches;
    std::vector<double> unitWeight, distance;
    std::vector<int32_t> lastCandidates;  ///< per unit: its last candidates and match, seeds of its next search
    /// The units covering each point, as (unit, member slot) pairs in unit order.
    std::vector<int64_t> coverOffsets;
    std::vector<int32_t> coverUnit, coverSlot;

    void buildGeometry(const RowMatrixX3f& normals);
    void buildDatabase();
    void buildCovers();
    void memberValues(std::size_t u, std::vector<float>& out) const;
    double sampleDistance(std::size_t u, int32_t entry) const;
    int32_t bestMatch(std::size_t u, const float* targetGrid);
    int32_t matchKnownPoints(std::size_t u, const std::vector<uint8_t>& known, std::vector<float>& values,
                             std::vector<float>& grid, std::vector<uint8_t>& usable, std::vector<float>& projected);
    void computeDistances();
    template <class Weight>
    double gatherSamples(std::size_t p, const Weight& weight, std::vector<double>& numerator) const;
};

TextureOptimizer::Impl::Impl(const RowMatrixX3f& positions_, const RowMatrixX3f& normals, const PatchingUnits& units_,
                             const std::vector<uint8_t>& constrained_, const std::vector<float>& knownValues_,
                             const TextureGrids& sources_, const TextureSynthesisOptions& options_)
    : positions(positions_),
      units(units_),
      constrained(constrained_),
      knownValues(knownValues_),
      sources(sources_),
      options(options_),
      pointCount(static_cast<std::size_t>(positions_.rows())),
      unitCount(units_.size()),
      channels(sources_.channels),
      m(sources_.resolution),
      nodes(sources_.resolution * sources_.resolution),
      sampler{sources_, kRotations} {
    if (normals.rows() != positions.rows() || constrained.size() != pointCount ||
        knownValues.size() != pointCount * static_cast<std::size_t>(channels))
        throw InputError("synthesizeTexture: positions, normals, constraints and known values differ in count");
    if (sources.size() == 0 || channels < 1) throw InputError("synthesizeTexture: no source grids");
    if (options.maxIterations < 0) throw InputError("synthesizeTexture: maxIterations >= 0 is required");
    matches.assign(unitCount, -1);
    unitWeight.assign(unitCount, 1.0);
    distance.assign(unitCount, 0.0);
    lastCandidates.assign(unitCount * (kCandidates + 1), -1);
    x.assign(pointCount * static_cast<std::size_t>(channels), 0.0f);
    buildGeometry(normals);
    buildDatabase();
    buildCovers();
}

/// Unit frames and stencils, built once: the geometry does not change, only the values.
void TextureOptimizer::Impl::buildGeometry(const RowMatrixX3f& normals) {
    geometry.resize(unitCount);
    const TextureGridOptions gridOptions{m, options.frameReference};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, unitCount, 8), [&](const auto& range) {
        std::vector<float> projected;
        for (std::size_t u = range.begin(); u != range.end(); ++u) {
            const int64_t count = units.count(u);
            const PointIndex* members = &units.members[static_cast<std::size_t>(units.offsets[u])];
            projected.resize(static_cast<std::size_t>(2 * count));
            UnitGeometry& g = geometry[u];
            const PointIndex origin = units.origins[u];
            g.valid =
                makeGridFrame(positions, members, count, positions.row(origin).transpose(),
                              normals.row(origin).transpose(), m, g.frame, projected.data(), options.frameReference);
            if (!g.valid) continue;
            g.stencil = makeGridStencil(projected.data(), count, g.frame, gridOptions);
            g.gridX.resize(static_cast<std::size_t>(count));
            g.gridY.resize(static_cast<std::size_t>(count));
            g.falloff.assign(static_cast<std::size_t>(count), 1.0f);
            const float spread = kCenterFalloff * g.frame.radius;
            for (int64_t q = 0; q < count; ++q) {
                const float px = projected[static_cast<std::size_t>(2 * q)],
                            py = projected[static_cast<std::size_t>(2 * q + 1)];
                g.gridX[static_cast<std::size_t>(q)] = (px + g.frame.radius) / g.frame.step;
                g.gridY[static_cast<std::size_t>(q)] = (py + g.frame.radius) / g.frame.step;
                if (spread > 0.0f)
                    g.falloff[static_cast<std::size_t>(q)] = std::exp(-(px * px + py * py) / (2.0f * spread * spread));
            }
        }
    });
}

/// The database: every source grid in kRotations in-plane turns, matched on channel 0.
void TextureOptimizer::Impl::buildDatabase() {
    const std::size_t entryCount = static_cast<std::size_t>(kRotations) * sources.size();
    entries.resize(entryCount * static_cast<std::size_t>(nodes));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, entryCount, 256), [&](const auto& range) {
        for (std::size_t e = range.begin(); e != range.end(); ++e)
            for (int j = 0; j < m; ++j)
                for (int i = 0; i < m; ++i)
                    entries[e * nodes + static_cast<std::size_t>(j * m + i)] =
                        sampler.sample(static_cast<int32_t>(e), 0, static_cast<float>(i), static_cast<float>(j));
    });
    index = std::make_unique<GridIndex>(entries.data(), static_cast<int64_t>(entryCount), nodes);
    for (std::size_t t = 0; t < sources.size() * static_cast<std::size_t>(nodes); ++t)
        sourceSquare += double(sources.values[t]) * sources.values[t];
    sourceSquare /= static_cast<double>(sources.size() * nodes);
}

/// The units covering each point in unit order: the sums over a point's samples run over them
/// in the order a unit-by-unit loop adds them, so the points can be summed in parallel with the
/// same result.
void TextureOptimizer::Impl::buildCovers() {
    coverOffsets.assign(pointCount + 1, 0);
    for (const PointIndex p : units.members) ++coverOffsets[static_cast<std::size_t>(p) + 1];
    for (std::size_t p = 0; p < pointCount; ++p) coverOffsets[p + 1] += coverOffsets[p];
    coverUnit.resize(units.members.size());
    coverSlot.resize(units.members.size());
    std::vector<int64_t> next(coverOffsets.begin(), coverOffsets.end() - 1);
    for (std::size_t u = 0; u < unitCount; ++u)
        for (int64_t q = 0; q < units.count(u); ++q) {
            const std::size_t p =
                static_cast<std::size_t>(units.members[static_cast<std::size_t>(units.offsets[u] + q)]);
            const std::size_t slot = static_cast<std::size_t>(next[p]++);
            coverUnit[slot] = static_cast<int32_t>(u);
            coverSlot[slot] = static_cast<int32_t>(q);
        }
}

void TextureOptimizer::Impl::memberValues(std::size_t u, std::vector<float>& out) const {
    const int64_t begin = units.offsets[u], count = units.count(u);
    out.resize(static_cast<std::size_t>(count));
    for (int64_t q = 0; q < count; ++q)
        out[static_cast<std::size_t>(q)] =
            x[static_cast<std::size_t>(units.members[static_cast<std::size_t>(begin + q)])];
}

/// ||x_u - z_u||^2 over the unit's points (channel 0, falloff-weighted): the quantity the
/// energy sums.
double TextureOptimizer::Impl::sampleDistance(std::size_t u, int32_t entry) const {
    const int64_t begin = units.offsets[u], count = units.count(u);
    const UnitGeometry& g = geometry[u];
    double sum = 0.0;
    for (int64_t q = 0; q < count; ++q) {
        const float z =
            sampler.sample(entry, 0, g.gridX[static_cast<std::size_t>(q)], g.gridY[static_cast<std::size_t>(q)]);
        const double d = x[static_cast<std::size_t>(units.members[static_cast<std::size_t>(begin + q)])] - z;
        sum += g.falloff[static_cast<std::size_t>(q)] * d * d;
    }
    return sum;
}

/// Eq. 4 candidates, the best of them by eq. 5. Each unit's last candidates and its match seed
/// its next search (its values move little between iterations): a faster search, the same
/// candidates.
int32_t TextureOptimizer::Impl::bestMatch(std::size_t u, const float* targetGrid) {
    int32_t ids[kCandidates];
    float d2[kCandidates];
    int32_t* seeds = lastCandidates.data() + u * (kCandidates + 1);
    seeds[kCandidates] = matches[u];
    const int found = index->knn(targetGrid, kCandidates, ids, d2, seeds, kCandidates + 1);
    std::fill_n(seeds, kCandidates, -1);
    std::copy_n(ids, found, seeds);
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
}

/// A unit's first match from a grid of its known points only (eq. 3 over them); -1 when it has
/// none or the search finds nothing.
int32_t TextureOptimizer::Impl::matchKnownPoints(std::size_t u, const std::vector<uint8_t>& known,
                                                 std::vector<float>& values, std::vector<float>& grid,
                                                 std::vector<uint8_t>& usable, std::vector<float>& projected) {
    const int64_t begin = units.offsets[u], count = units.count(u);
    usable.resize(static_cast<std::size_t>(count));
    int usableCount = 0;
    for (int64_t q = 0; q < count; ++q) {
        usable[static_cast<std::size_t>(q)] =
            known[static_cast<std::size_t>(units.members[static_cast<std::size_t>(begin + q)])];
        usableCount += usable[static_cast<std::size_t>(q)];
    }
    if (usableCount == 0) return -1;
    const UnitGeometry& g = geometry[u];
    projected.resize(static_cast<std::size_t>(2 * count));
    for (int64_t q = 0; q < count; ++q) {
        projected[static_cast<std::size_t>(2 * q)] =
            g.gridX[static_cast<std::size_t>(q)] * g.frame.step - g.frame.radius;
        projected[static_cast<std::size_t>(2 * q + 1)] =
            g.gridY[static_cast<std::size_t>(q)] * g.frame.step - g.frame.radius;
    }
    const GridStencil partial =
        makeGridStencil(projected.data(), count, g.frame, TextureGridOptions{m, options.frameReference}, usable.data());
    memberValues(u, values);
    grid.resize(static_cast<std::size_t>(nodes));
    applyGridStencil(partial, values.data(), grid.data());
    return bestMatch(u, grid.data());
}

void TextureOptimizer::Impl::computeDistances() {
    tbb::parallel_for(std::size_t(0), unitCount,
                      [&](std::size_t u) { distance[u] = matches[u] >= 0 ? sampleDistance(u, matches[u]) : 0.0; });
}

/// Sums over the matched units covering point p, in unit order, of weight(u, q) times their
/// samples (into numerator, one per channel); returns the sum of the weights.
template <class Weight>
double TextureOptimizer::Impl::gatherSamples(std::size_t p, const Weight& weight,
                                             std::vector<double>& numerator) const {
    double denominator = 0.0;
    std::fill(numerator.begin(), numerator.end(), 0.0);
    for (int64_t e = coverOffsets[p]; e < coverOffsets[p + 1]; ++e) {
        const std::size_t u = static_cast<std::size_t>(coverUnit[static_cast<std::size_t>(e)]);
        if (matches[u] < 0) continue;
        const std::size_t q = static_cast<std::size_t>(coverSlot[static_cast<std::size_t>(e)]);
        const UnitGeometry& g = geometry[u];
        const double w = weight(u, q);
        denominator += w;
        for (int c = 0; c < channels; ++c)
            numerator[static_cast<std::size_t>(c)] += w * sampler.sample(matches[u], c, g.gridX[q], g.gridY[q]);
    }
    return denominator;
}

TextureOptimizer::TextureOptimizer(const RowMatrixX3f& positions, const RowMatrixX3f& normals,
                                   const PatchingUnits& units, const std::vector<uint8_t>& constrained,
                                   const std::vector<float>& knownValues, const TextureGrids& sources,
                                   const TextureSynthesisOptions& options)
    : impl_(std::make_unique<Impl>(positions, normals, units, constrained, knownValues, sources, options)) {}
TextureOptimizer::~TextureOptimizer() = default;
TextureOptimizer::TextureOptimizer(TextureOptimizer&&) noexcept = default;
TextureOptimizer& TextureOptimizer::operator=(TextureOptimizer&&) noexcept = default;

const std::vector<float>& TextureOptimizer::values() const { return impl_->x; }
const std::vector<int32_t>& TextureOptimizer::matches() const { return impl_->matches; }

void TextureOptimizer::initialise(const std::vector<float>* initialValues) {
    Impl& s = *impl_;
    if (initialValues && initialValues->size() != s.pointCount * static_cast<std::size_t>(s.channels))
        throw InputError("synthesizeTexture: initial values differ in count from channels x points");
    for (std::size_t p = 0; p < s.pointCount; ++p)
        for (int c = 0; c < s.channels; ++c) {
            const std::size_t k = c * s.pointCount + p;
            if (s.constrained[p]) s.x[k] = s.knownValues[k];
            else if (initialValues) s.x[k] = (*initialValues)[k];
        }
    std::mt19937_64 rng(s.options.seed);
    const std::size_t entryCount = static_cast<std::size_t>(kRotations) * s.sources.size();
    std::uniform_int_distribution<int32_t> anyEntry(0, static_cast<int32_t>(entryCount - 1));
    std::vector<int32_t> randomEntry(s.unitCount);
    for (std::size_t u = 0; u < s.unitCount; ++u) randomEntry[u] = anyEntry(rng);  // drawn in unit order
    // Units are independent here: matched in parallel into per-unit slots.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.unitCount, 4), [&](const auto& range) {
        std::vector<float> values, grid(static_cast<std::size_t>(s.nodes)), projected;
        std::vector<uint8_t> usable;
        for (std::size_t u = range.begin(); u != range.end(); ++u) {
            if (!s.geometry[u].valid) continue;
            int32_t found = -1;
            if (initialValues) {
                s.memberValues(u, values);
                applyGridStencil(s.geometry[u].stencil, values.data(), grid.data());
                found = s.bestMatch(u, grid.data());
            } else {
                found = s.matchKnownPoints(u, s.constrained, values, grid, usable, projected);
            }
            s.matches[u] = found >= 0 ? found : randomEntry[u];
        }
    });
    reweight();
    eStep();
}

int TextureOptimizer::mStep() {
    Impl& s = *impl_;
    std::vector<int32_t> proposal(s.unitCount);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.unitCount, 4), [&](const auto& range) {
        std::vector<float> values, grid(static_cast<std::size_t>(s.nodes));
        for (std::size_t u = range.begin(); u != range.end(); ++u) {
            proposal[u] = s.matches[u];
            if (!s.geometry[u].valid) continue;
            s.memberValues(u, values);
            applyGridStencil(s.geometry[u].stencil, values.data(), grid.data());
            const int32_t found = s.bestMatch(u, grid.data());
            if (found >= 0 && found != s.matches[u] && s.sampleDistance(u, found) < s.distance[u]) proposal[u] = found;
        }
    });
    int changed = 0;
    for (std::size_t u = 0; u < s.unitCount; ++u) changed += proposal[u] != s.matches[u];
    s.matches.swap(proposal);
    return changed;
}

void TextureOptimizer::reweight() {
    Impl& s = *impl_;
    s.computeDistances();
    tbb::parallel_for(std::size_t(0), s.unitCount, [&](std::size_t u) {
        // Majorizer of ||e||^r at the current residual (IRLS): (r/2) ||e||^(r-2).
        const double floor = kWeightFloor * s.sourceSquare * static_cast<double>(s.units.count(u)) + 1e-30;
        s.unitWeight[u] =
            0.5 * kRobustExponent * std::pow(std::max(s.distance[u], floor), 0.5 * (kRobustExponent - 2.0));
    });
}

void TextureOptimizer::eStep() {
    Impl& s = *impl_;
    const double lambda = s.options.constraintWeight;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.pointCount, 256), [&](const auto& range) {
        std::vector<double> numerator(static_cast<std::size_t>(s.channels));
        for (std::size_t p = range.begin(); p != range.end(); ++p) {
            const double denominator = s.gatherSamples(
                p, [&](std::size_t u, std::size_t q) { return s.unitWeight[u] * s.geometry[u].falloff[q]; }, numerator);
            const double pull = s.constrained[p] ? lambda : 0.0;
            if (denominator + pull <= 0.0) continue;
            for (int c = 0; c < s.channels; ++c) {
                const std::size_t k = c * s.pointCount + p;
                const double known = s.constrained[p] ? pull * s.knownValues[k] : 0.0;
                s.x[k] = static_cast<float>((numerator[static_cast<std::size_t>(c)] + known) / (denominator + pull));
            }
        }
    });
    s.computeDistances();
}

double TextureOptimizer::energy() const {
    const Impl& s = *impl_;
    double e = 0.0;
    for (std::size_t u = 0; u < s.unitCount; ++u)
        if (s.matches[u] >= 0) e += std::pow(s.distance[u], 0.5 * kRobustExponent);
    for (std::size_t p = 0; p < s.pointCount; ++p)
        if (s.constrained[p]) {
            const double d = s.x[p] - s.knownValues[p];
            e += s.options.constraintWeight * d * d;
        }
    return e;
}

TextureSynthesisResult TextureOptimizer::output() const {
    const Impl& s = *impl_;
    TextureSynthesisResult result;
    result.channels = s.channels;
    result.matches = s.matches;
    result.values = s.x;
    result.matchedValues = s.x;
    // The final matches' samples at each point, weighted by the sharp output falloff about
    // each unit's origin (no IRLS weights: a unit's relief is taken whole), floored so that a
    // point far from every origin still gets its nearest units.
    auto falloff = [&](std::size_t u, std::size_t q) {
        const UnitGeometry& g = s.geometry[u];
        const float spread = kOutputFalloff * g.frame.radius;
        const float px = g.gridX[q] * g.frame.step - g.frame.radius;
        const float py = g.gridY[q] * g.frame.step - g.frame.radius;
        return std::max(std::exp(-double(px * px + py * py) / (2.0 * spread * spread)), 1e-300);
    };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.pointCount, 256), [&](const auto& range) {
        std::vector<double> numerator(static_cast<std::size_t>(s.channels));
        for (std::size_t p = range.begin(); p != range.end(); ++p) {
            const double denominator = s.gatherSamples(p, falloff, numerator);
            if (denominator <= 0.0) continue;
            for (int c = 0; c < s.channels; ++c) {
                const float blended = static_cast<float>(numerator[static_cast<std::size_t>(c)] / denominator);
                result.matchedValues[c * s.pointCount + p] = blended;
                if (!s.constrained[p]) result.values[c * s.pointCount + p] = blended;
            }
        }
    });
    matchHistograms(s.positions, s.constrained, s.sources, s.geometry, result.values);
    return result;
}

TextureSynthesisResult synthesizeTexture(const RowMatrixX3f& positions, const RowMatrixX3f& normals,
                                         const PatchingUnits& units, const std::vector<uint8_t>& constrained,
                                         const std::vector<float>& knownValues, const TextureGrids& sources,
                                         const TextureSynthesisOptions& options, Interrupter* interrupter,
                                         const std::vector<float>* initialValues) {
    StageScope stage(interrupter, "texture synthesis");
    TextureOptimizer optimizer(positions, normals, units, constrained, knownValues, sources, options);
    throwIfInterrupted(interrupter, 5);
    optimizer.initialise(initialValues);
    std::vector<double> energies{optimizer.energy()};
    std::vector<int> changes;
    int iterations = 0;
    for (int iteration = 1; iteration <= options.maxIterations; ++iteration) {
        throwIfInterrupted(interrupter, 5 + 95 * iteration / std::max(1, options.maxIterations));
        const int changed = optimizer.mStep();
        optimizer.reweight();
        optimizer.eStep();
        energies.push_back(optimizer.energy());
        changes.push_back(changed);
        iterations = iteration;
        if (changed == 0) break;
    }
    TextureSynthesisResult result = optimizer.output();
    result.energy = std::move(energies);
    result.changedMatches = std::move(changes);
    result.iterations = iterations;
    return result;
}

}  // namespace mend
