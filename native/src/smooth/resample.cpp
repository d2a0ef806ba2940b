#include "mend/smooth/resample.h"

#include "mend/geometry/principal_axes.h"
#include "mend/numeric.h"

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numeric>
#include <random>
#include <unordered_map>

namespace mend {
namespace {

// Narrow band half width in voxels, measured as |f| / |grad f| (f is not a distance).
constexpr double kBandVoxels = 2.0;
// Near the input, lengths are in local units: the hole's spacing times how much coarser the input
// is around a crossing than around the rim (at least 1). "Coarse around x": the largest, over the
// kLocalSpacingReach input points nearest x on x's own sheet (normals facing the same way), of a
// point's mean distance to its kLocalSpacingNeighbors nearest others; around the rim: its mean
// over the loop's points. Beside a dense rim the input can turn sparse (a decimated mesh's large
// triangles): between its points the zero set runs on over surface that is there, clear of the
// input by the hole's spacing but not by the input's own.
constexpr int kLocalSpacingNeighbors = 4;
constexpr int kLocalSpacingReach = 8;
// Crossings closer than this (in local units) to an input point are not in the hole.
constexpr double kMinInputDistance = 0.7;
// Radius (in spacings) of the discs over which the input density near the rim is counted.
constexpr double kDensityRadius = 4.0;
// The band grows at most this many hole radii (plus the rim's own height spread) off the
// reference plane: a smooth patch over a hole is a cap no higher than the hole is wide.
constexpr double kCapHeight = 1.0;
// The band grows within a ball around the loop's centroid of this many times the loop's largest
// distance from it (plus a rim strip): room for a patch that bulges beyond the rim.
constexpr double kGrowthReach = 1.25;
// The band stops spreading from a voxel within kStopNearInput spacings of an input point and
// farther than kRimStrip spacings from every loop point: that is the input surface around the
// hole, whose crossings are dropped anyway.
constexpr double kStopNearInput = 1.0;
constexpr double kRimStrip = 3.0;
// Crossings where |grad f| is below this fraction of its median at the loop points are not
// surface: the interpolant is flat there, passing through zero far from its data (a phantom
// sheet beside a thin part has 0.02-0.05; the middle of a real cap goes down to 0.18).
constexpr double kWeakGradient = 0.05;
// A crossing whose offset from its nearest input point lies within acos(kHoverCos), 26
// degrees, of that point's normal hovers over surface that exists (a sheet carried on past a
// crease, a second layer over the rim); a hole's surface continues the rim sideways.
constexpr double kHoverCos = 0.9;
// A crossing whose foot on its nearest input point's tangent plane is enclosed by input points
// (no angular gap wider than kEnclosureGap) within kLayerRadius local units, or within its
// distance to the loop where that is less (a disc that does not reach back over the hole), and
// whose grad f faces the way that point's normal does, is a second layer over surface that
// exists (the implicit run on along the model past the rim a few spacings off the input, where
// the hover cone misses it because the nearest input point lies to the side), not the hole: the
// hole's feet lie in the gap, and a patch over a thin part's far side or across a fold faces the
// other surface.
constexpr double kLayerRadius = 3.0;
// Zero crossings closer than this (in voxels) are one connected piece of the patch.
constexpr double kLinkVoxels = 1.8;
// A piece belongs to the hole when one of its crossings is this close (in spacings) to a loop
// point.
constexpr double kRimTouch = 1.5;
// Crossings outside the loop's projection are kept only this far (in local units) from every
// input point: gaps of a sparse sampling next to the rim are not the hole.
constexpr double kIslandClearance = 1.2;
// A crossing nearer the input than kIslandClearance is also dropped when the input points
// within kEnclosureRadius local units leave no angular gap wider than kEnclosureGap (135
// degrees) around it: it sits in a gap of a jittered sampling, not in the hole, whose rim
// leaves about half a turn open. A slit narrower than about 3 spacings is not filled.
constexpr double kEnclosureRadius = 1.5;
constexpr double kEnclosureGap = 0.75 * M_PI;
// The narrow band stops growing beyond this many voxels: a safety bound on memory and time.
constexpr std::size_t kMaxVoxels = 20'000'000;

void initializeOpenVdb() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

double distanceToPolyline(const std::vector<Eigen::Vector2d>& loop, const Eigen::Vector2d& p) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < loop.size(); ++i) {
        const Eigen::Vector2d& a = loop[i];
        const Eigen::Vector2d& b = loop[(i + 1) % loop.size()];
        const Eigen::Vector2d ab = b - a;
        const double length2 = ab.squaredNorm();
        const double t = length2 > 0 ? std::clamp((p - a).dot(ab) / length2, 0.0, 1.0) : 0.0;
        best = std::min(best, (a + t * ab - p).squaredNorm());
    }
    return std::sqrt(best);
}

/// Points of a hash grid with cells of the disk radius: is anything within r of a point?
class DiskGrid {
  public:
    explicit DiskGrid(double radius) : radius_(radius), radius2_(radius * radius) {}
    bool free(const Eigen::Vector3d& p) const {
        const auto [x, y, z] = cell(p);
        for (int64_t dx = -1; dx <= 1; ++dx)
            for (int64_t dy = -1; dy <= 1; ++dy)
                for (int64_t dz = -1; dz <= 1; ++dz) {
                    const auto found = cells_.find(key(x + dx, y + dy, z + dz));
                    if (found == cells_.end()) continue;
                    for (const Eigen::Vector3d& q : found->second)
                        if ((q - p).squaredNorm() < radius2_) return false;
                }
        return true;
    }
    void insert(const Eigen::Vector3d& p) {
        const auto [x, y, z] = cell(p);
        cells_[key(x, y, z)].push_back(p);
    }

  private:
    std::array<int64_t, 3> cell(const Eigen::Vector3d& p) const {
        return {static_cast<int64_t>(std::floor(p.x() / radius_)), static_cast<int64_t>(std::floor(p.y() / radius_)),
                static_cast<int64_t>(std::floor(p.z() / radius_))};
    }
    static uint64_t key(int64_t x, int64_t y, int64_t z) {
        return (uint64_t(x & 0x1FFFFF) << 42) | (uint64_t(y & 0x1FFFFF) << 21) | uint64_t(z & 0x1FFFFF);
    }
    double radius_, radius2_;
    std::unordered_map<uint64_t, std::vector<Eigen::Vector3d>> cells_;
};

/// Whether the input points around x enclose it (largest angular gap of its neighbours within
/// `radius`, projected onto their PCA plane, below maxGap): x sits in a gap of a jittered
/// sampling, not in the hole, whose rim leaves a gap of about half a turn.
bool enclosedByInput(const Eigen::Vector3d& x, const RowMatrixX3f& inputPoints, const Neighborhoods& near,
                     std::size_t query, double radius, double maxGap) {
    Eigen::Vector3d offsets[16];
    int count = 0;
    for (int64_t j = near.begin(query); j < near.end(query) && count < 16; ++j)
        if (near.distances2[j] <= radius * radius)
            offsets[count++] = inputPoints.row(near.indices[j]).cast<double>().transpose() - x;
    if (count < 4) return false;
    const PrincipalAxes pca = principalAxes(offsets, static_cast<std::size_t>(count));
    const Eigen::Vector3d u = pca.axes.col(2), v = pca.axes.col(1);
    double angles[16];
    for (int i = 0; i < count; ++i) angles[i] = std::atan2(offsets[i].dot(v), offsets[i].dot(u));
    std::sort(angles, angles + count);
    double gap = angles[0] + 2 * M_PI - angles[count - 1];
    for (int i = 1; i < count; ++i) gap = std::max(gap, angles[i] - angles[i - 1]);
    return gap < maxGap;
}

/// The crossings at `indices`, as rows (the kd-tree and batch queries take row matrices).
RowMatrixX3f rowsOf(const std::vector<Eigen::Vector3d>& crossings, const std::vector<std::size_t>& indices) {
    RowMatrixX3f rows(static_cast<Eigen::Index>(indices.size()), 3);
    for (std::size_t i = 0; i < indices.size(); ++i)
        rows.row(static_cast<Eigen::Index>(i)) = crossings[indices[i]].cast<float>().transpose();
    return rows;
}

/// grad f at each of the points.
RowMatrixX3f gradientsAt(const MultiLevelRbf& surface, const RowMatrixX3f& points) {
    std::vector<float> values;
    RowMatrixX3f gradients;
    surface.evaluate(points, values, &gradients);
    return gradients;
}

/// Median length of the rows (0 for none).
double medianNorm(const RowMatrixX3f& rows) {
    if (rows.rows() == 0) return 0.0;
    std::vector<double> lengths(static_cast<std::size_t>(rows.rows()));
    for (Eigen::Index i = 0; i < rows.rows(); ++i) lengths[static_cast<std::size_t>(i)] = rows.row(i).norm();
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    return lengths[lengths.size() / 2];
}

/// The crossings that fill the hole: of the crossings far from the input (`far`), the
/// connected pieces of the zero set (links shorter than kLinkVoxels voxels) that reach the rim.
/// Near the input the zero set runs through the input surface, whose crossings are not far,
/// so the rim ring separates the hole's piece from everything outside it. Small islands in the
/// gaps of a sparse input sampling near the rim are connected too; they are kept only when they
/// lie over the loop's projection or are clearly apart from the input (kIslandClearance).
/// `unit` holds every crossing's local unit (see kLocalSpacingReach).
std::vector<std::size_t> holeComponent(const std::vector<Eigen::Vector3d>& crossings,
                                       const std::vector<std::size_t>& far, const Neighborhoods& nearestInput,
                                       const InfluenceRegion& region, const RowMatrixX3f& loopPoints,
                                       const KdTree& input, double h, double spacing, const std::vector<double>& unit) {
    const RowMatrixX3f& inputPoints = input.points();
    if (far.empty()) return {};
    const RowMatrixX3f farPoints = rowsOf(crossings, far);
    const KdTree farTree(farPoints);
    const Neighborhoods links = farTree.radius(farPoints, static_cast<float>(kLinkVoxels * h));
    std::vector<PointIndex> parent(far.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto findRoot = [&](PointIndex a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    };
    for (std::size_t i = 0; i < far.size(); ++i)
        for (int64_t e = links.begin(i); e < links.end(i); ++e) {
            const PointIndex a = findRoot(static_cast<PointIndex>(i)), b = findRoot(links.indices[e]);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);  // smaller root wins: deterministic
        }
    // Pieces that reach the rim: a crossing within kRimTouch of a loop point.
    const Neighborhoods touching = farTree.radius(loopPoints, static_cast<float>(kRimTouch * spacing));
    std::vector<uint8_t> reachesRim(far.size(), 0);
    for (PointIndex index : touching.indices) reachesRim[findRoot(index)] = 1;
    // Clear of the input: kept. Nearer: kept over the loop's projection unless the input
    // encloses it (tested in one batched query).
    std::vector<uint8_t> keep(far.size(), 0);
    std::vector<std::size_t> toTest;
    for (std::size_t i = 0; i < far.size(); ++i) {
        if (!reachesRim[findRoot(static_cast<PointIndex>(i))]) continue;
        const std::size_t c = far[i];
        const double clearance2 = std::pow(kIslandClearance * unit[c], 2);
        const bool clear = nearestInput.count(c) == 0 || nearestInput.distances2[nearestInput.begin(c)] > clearance2;
        if (clear) keep[i] = 1;
        else if (insidePolygon(region.loop2d, region.project(crossings[c]))) toTest.push_back(i);
    }
    RowMatrixX3f tested(static_cast<Eigen::Index>(toTest.size()), 3);
    for (std::size_t t = 0; t < toTest.size(); ++t)
        tested.row(static_cast<Eigen::Index>(t)) = crossings[far[toTest[t]]].cast<float>().transpose();
    const Neighborhoods around = input.knn(tested, 10);
    tbb::parallel_for(std::size_t(0), toTest.size(), [&](std::size_t t) {
        keep[toTest[t]] = !enclosedByInput(crossings[far[toTest[t]]], inputPoints, around, t,
                                           kEnclosureRadius * unit[far[toTest[t]]], kEnclosureGap);
    });
    std::vector<std::size_t> kept;
    for (std::size_t i = 0; i < far.size(); ++i)
        if (keep[i]) kept.push_back(far[i]);
    return kept;
}

/// The stages of resampleHole over one hole, sharing its geometry: h is the voxel edge.
class HoleResampler {
  public:
    HoleResampler(const MultiLevelRbf& surface, const InfluenceRegion& region, const KdTree& input,
                  const RowMatrixX3f& inputNormals, const ResampleOptions& options)
        : surface_(surface),
          region_(region),
          input_(input),
          inputPoints_(input.points()),
          inputNormals_(inputNormals),
          options_(options),
          spacing_(region.spacing),
          h_(options.voxelSize * region.spacing),
          loopPoints_(input.points()(region.loop, Eigen::all)),
          loopGradients_(gradientsAt(surface, loopPoints_)),
          loopTree_(loopPoints_) {}

    /// f on a sparse grid, grown front by front from the rim's voxels along the zero set: a
    /// voxel joins the band when |f| <= kBandVoxels h |grad f|. Returns the band; counts the
    /// voxels evaluated.
    openvdb::FloatGrid::Ptr growBand(std::size_t& voxels, Interrupter* interrupter) const;
    /// Zero crossings on the edges between band voxels (linear interpolation).
    std::vector<Eigen::Vector3d> zeroCrossings(const openvdb::FloatGrid& band) const;
    /// Each crossing jittered within its voxel and moved back onto f = 0 by one Newton step;
    /// crossings where f is flat (kWeakGradient) are dropped.
    std::vector<Eigen::Vector3d> jitterOntoSurface(const std::vector<Eigen::Vector3d>& crossings) const;
    /// Per input point: its mean distance to its kLocalSpacingNeighbors nearest others.
    std::vector<double> meanDistanceToOthers(const std::vector<PointIndex>& points) const;
    /// Per query of `nearby` (its kLocalSpacingReach nearest input points, nearest first): the
    /// largest meanDistanceToOthers among them whose normals face the way the sheet's does (the
    /// sheet: sheetOf[query], or the nearest input point when sheetOf is empty).
    std::vector<double> coarsestAround(const Neighborhoods& nearby, const std::vector<PointIndex>& sheetOf) const;
    /// Every crossing's local unit (see kLocalSpacingReach), from its kLocalSpacingReach nearest
    /// input points.
    std::vector<double> localUnits(const Neighborhoods& nearby) const;
    /// Indices of the crossings far enough from the input and not hovering over it;
    /// `nearestInput` gets every crossing's kLocalSpacingReach nearest input points (nearest
    /// first), `unit` its local unit.
    std::vector<std::size_t> farFromInput(const std::vector<Eigen::Vector3d>& crossings, Neighborhoods& nearestInput,
                                          std::vector<double>& unit) const;
    /// Of the `far` crossings, those that are not a second layer over the input (see
    /// kLayerRadius).
    std::vector<std::size_t> offTheInput(const std::vector<Eigen::Vector3d>& crossings,
                                         const std::vector<std::size_t>& far, const Neighborhoods& nearestInput,
                                         const std::vector<double>& unit) const;
    /// Input points per area near the rim, in discs that stay clear of the hole.
    double inputDensity() const;
    /// Poisson-disk thinning of the candidates in a seeded random order, with the input points
    /// near them already placed (so the patch joins the rim without a seam or a gap).
    std::vector<Eigen::Vector3d> thin(const std::vector<Eigen::Vector3d>& crossings,
                                      std::vector<std::size_t> candidates, double radius) const;
    /// The kept samples moved onto f = 0 by one Newton step, with unit normals from grad f,
    /// flipped when they disagree with the nearest input normals on average.
    void project(const std::vector<Eigen::Vector3d>& kept, ResampledPatch& patch) const;

    const RowMatrixX3f& loopPoints() const { return loopPoints_; }
    double voxelEdge() const { return h_; }

  private:
    Eigen::Vector3d world(const openvdb::Coord& c) const { return Eigen::Vector3d(c.x() * h_, c.y() * h_, c.z() * h_); }
    /// The band's first front: the voxels around every rim point (marked visited).
    std::vector<openvdb::Coord> rimVoxels(openvdb::MaskGrid::Accessor& visited) const;

    const MultiLevelRbf& surface_;
    const InfluenceRegion& region_;
    const KdTree& input_;
    const RowMatrixX3f& inputPoints_;
    const RowMatrixX3f& inputNormals_;
    const ResampleOptions& options_;
    const double spacing_, h_;
    const RowMatrixX3f loopPoints_;
    const RowMatrixX3f loopGradients_;  ///< grad f at loopPoints_: the rim's gradient scale and orientation
    const KdTree loopTree_;             ///< over loopPoints_: the band's growth and the layer test ask it
};

std::vector<openvdb::Coord> HoleResampler::rimVoxels(openvdb::MaskGrid::Accessor& visited) const {
    std::vector<openvdb::Coord> front;
    for (PointIndex index : region_.loop) {
        const Eigen::Vector3f p = inputPoints_.row(index).transpose();
        const openvdb::Coord base(static_cast<int>(std::lround(p.x() / h_)), static_cast<int>(std::lround(p.y() / h_)),
                                  static_cast<int>(std::lround(p.z() / h_)));
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    const openvdb::Coord c = base.offsetBy(dx, dy, dz);
                    if (visited.isValueOn(c)) continue;
                    visited.setValueOn(c);
                    front.push_back(c);
                }
    }
    return front;
}

openvdb::FloatGrid::Ptr HoleResampler::growBand(std::size_t& voxels, Interrupter* interrupter) const {
    // The band grows over the hole and a rim strip a few voxels wide (enough to reach in from
    // the rim's voxels); farther out the zero set is not needed. The patch spans the hole like
    // a cap at most as high as the hole is wide: the band does not follow other sheets of f = 0
    // (the far side of the object seen through the hole, the zero set wandering where the RBF
    // has no data). Growth is bounded by a ball around the loop, not by the loop's projection:
    // on a strongly curved hole (a cut over an ear or a crease) much of the missing surface
    // projects outside the loop's polygon; connectivity decides afterwards (holeComponent).
    const double strip = 3.0 * h_ + kBandVoxels * h_;
    double loopHeight = 0, holeRadius = 0, loopReach = 0;
    for (std::size_t i = 0; i < region_.loop.size(); ++i) {
        const Eigen::Vector3d d = inputPoints_.row(region_.loop[i]).cast<double>().transpose() - region_.origin;
        loopHeight = std::max(loopHeight, std::abs(d.dot(region_.normal)));
        holeRadius = std::max(holeRadius, region_.loop2d[i].norm());
    }
    for (PointIndex index : region_.loop)
        loopReach = std::max(loopReach, (inputPoints_.row(index).cast<double>().transpose() - region_.origin).norm());
    const double heightLimit = loopHeight + kCapHeight * holeRadius + strip;
    const double ballRadius2 = std::pow(kGrowthReach * loopReach + strip, 2);
    auto mayGrow = [&](const Eigen::Vector3d& x) {
        if (std::abs((x - region_.origin).dot(region_.normal)) > heightLimit) return false;
        return (x - region_.origin).squaredNorm() <= ballRadius2;
    };
    openvdb::FloatGrid::Ptr band = openvdb::FloatGrid::create(0.0f);
    band->setTransform(openvdb::math::Transform::createLinearTransform(h_));
    openvdb::MaskGrid visited;
    auto bandAccessor = band->getAccessor();
    auto visitedAccessor = visited.getAccessor();
    std::vector<openvdb::Coord> front = rimVoxels(visitedAccessor);
    const openvdb::Coord steps[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    std::vector<float> frontValues;
    RowMatrixX3f frontGradients;
    const float onInput2 = static_cast<float>(std::pow(kStopNearInput * spacing_, 2));
    const float nearRim2 = static_cast<float>(std::pow(kRimStrip * spacing_, 2));
    while (!front.empty() && voxels < kMaxVoxels) {
        throwIfInterrupted(interrupter);
        RowMatrixX3f positions(static_cast<Eigen::Index>(front.size()), 3);
        for (std::size_t i = 0; i < front.size(); ++i)
            positions.row(static_cast<Eigen::Index>(i)) = world(front[i]).cast<float>().transpose();
        surface_.evaluate(positions, frontValues, &frontGradients);
        const Neighborhoods nearestToFront = input_.knn(positions, 1);
        const Neighborhoods nearestLoop = loopTree_.knn(positions, 1);
        voxels += front.size();
        std::vector<openvdb::Coord> next;
        for (std::size_t i = 0; i < front.size(); ++i) {
            const double f = frontValues[i];
            const double gradient = frontGradients.row(static_cast<Eigen::Index>(i)).norm();
            if (!(std::abs(f) <= kBandVoxels * h_ * gradient)) continue;
            bandAccessor.setValue(front[i], static_cast<float>(f));  // active: in the band
            // Away from the rim, a voxel next to an input point is on the surface that exists.
            const bool onInputSurface = nearestToFront.count(i) > 0 &&
                                        nearestToFront.distances2[nearestToFront.begin(i)] < onInput2 &&
                                        nearestLoop.distances2[nearestLoop.begin(i)] > nearRim2;
            if (onInputSurface) continue;
            for (const openvdb::Coord& step : steps) {
                const openvdb::Coord c = front[i] + step;
                if (visitedAccessor.isValueOn(c)) continue;
                visitedAccessor.setValueOn(c);
                if (mayGrow(world(c))) next.push_back(c);
            }
        }
        front.swap(next);
    }
    return band;
}

std::vector<Eigen::Vector3d> HoleResampler::zeroCrossings(const openvdb::FloatGrid& band) const {
    std::vector<Eigen::Vector3d> crossings;
    auto accessor = band.getConstAccessor();
    for (auto voxel = band.cbeginValueOn(); voxel; ++voxel) {
        const openvdb::Coord a = voxel.getCoord();
        const float fa = *voxel;
        for (int axis = 0; axis < 3; ++axis) {
            openvdb::Coord b = a;
            b[axis] += 1;
            float fb;
            if (!accessor.probeValue(b, fb)) continue;
            if ((fa < 0) == (fb < 0)) continue;
            const double t = double(fa) / (double(fa) - double(fb));
            crossings.push_back(world(a) + t * (world(b) - world(a)));
        }
    }
    return crossings;
}

std::vector<Eigen::Vector3d> HoleResampler::jitterOntoSurface(const std::vector<Eigen::Vector3d>& crossings) const {
    // The crossings lie on grid lines; a dart throw over lattice-aligned candidates packs
    // differently from one over the continuous surface (a flat patch along the grid would get
    // ~40% more points than a tilted one): jittered, the candidates are continuous.
    std::mt19937_64 jitterRng(deriveSeed(options_.seed, SeedStream::Jitter));
    std::uniform_real_distribution<double> jitter(-0.5 * h_, 0.5 * h_);
    RowMatrixX3f moved(static_cast<Eigen::Index>(crossings.size()), 3);
    for (std::size_t i = 0; i < crossings.size(); ++i) {
        const Eigen::Vector3d offset(jitter(jitterRng), jitter(jitterRng), jitter(jitterRng));
        moved.row(static_cast<Eigen::Index>(i)) = (crossings[i] + offset).cast<float>().transpose();
    }
    std::vector<float> f;
    RowMatrixX3f gradients;
    surface_.evaluate(moved, f, &gradients);
    // |grad f| at the rim is the scale of a real surface (f is a sum of unit-slope local
    // functions times overlapping weights, so it is 10-20 there, not 1).
    const double weakGradient = kWeakGradient * medianNorm(loopGradients_);
    std::vector<Eigen::Vector3d> projected;
    projected.reserve(crossings.size());
    for (std::size_t i = 0; i < crossings.size(); ++i) {
        const Eigen::Vector3d g = gradients.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
        const double g2 = g.squaredNorm();
        if (!(g2 > 0) || g2 < weakGradient * weakGradient) continue;
        const Eigen::Vector3d x =
            moved.row(static_cast<Eigen::Index>(i)).cast<double>().transpose() - (double(f[i]) / g2) * g;
        // A step longer than the jitter means f is far from linear here: keep the crossing.
        projected.push_back((x - crossings[i]).norm() <= h_ ? x : crossings[i]);
    }
    return projected;
}

std::vector<double> HoleResampler::meanDistanceToOthers(const std::vector<PointIndex>& points) const {
    RowMatrixX3f at(static_cast<Eigen::Index>(points.size()), 3);
    for (std::size_t k = 0; k < points.size(); ++k) at.row(static_cast<Eigen::Index>(k)) = inputPoints_.row(points[k]);
    const Neighborhoods others = input_.knn(at, kLocalSpacingNeighbors + 1);  // the point itself among them
    std::vector<double> mean(points.size(), 0.0);
    for (std::size_t k = 0; k < points.size(); ++k) {
        double sum = 0.0;
        int count = 0;
        for (int64_t e = others.begin(k); e < others.end(k) && count < kLocalSpacingNeighbors; ++e) {
            if (others.indices[e] == points[k]) continue;
            sum += std::sqrt(double(others.distances2[e]));
            ++count;
        }
        if (count > 0) mean[k] = sum / count;
    }
    return mean;
}

std::vector<double> HoleResampler::coarsestAround(const Neighborhoods& nearby,
                                                  const std::vector<PointIndex>& sheetOf) const {
    std::vector<PointIndex> near(nearby.indices.begin(), nearby.indices.end());
    std::sort(near.begin(), near.end());
    near.erase(std::unique(near.begin(), near.end()), near.end());
    const std::vector<double> own = meanDistanceToOthers(near);
    const bool haveNormals = inputNormals_.rows() == inputPoints_.rows();
    std::vector<double> coarsest(nearby.size(), 0.0);
    for (std::size_t i = 0; i < nearby.size(); ++i) {
        const PointIndex sheet =
            sheetOf.empty() ? (nearby.count(i) ? nearby.indices[nearby.begin(i)] : -1) : sheetOf[i];
        for (int64_t e = nearby.begin(i); e < nearby.end(i); ++e) {
            const PointIndex j = nearby.indices[e];
            // Only the sheet the point lies on: not the far side of a thin part.
            if (haveNormals && sheet >= 0 && inputNormals_.row(j).dot(inputNormals_.row(sheet)) < 0.0f) continue;
            const auto k = static_cast<std::size_t>(std::lower_bound(near.begin(), near.end(), j) - near.begin());
            coarsest[i] = std::max(coarsest[i], own[k]);
        }
    }
    return coarsest;
}

std::vector<double> HoleResampler::localUnits(const Neighborhoods& nearby) const {
    std::vector<double> unit(nearby.size(), spacing_);
    // The same measure around the loop's points: beside the rim the unit is the hole's spacing.
    const std::vector<double> rim = coarsestAround(input_.knn(loopPoints_, kLocalSpacingReach), region_.loop);
    const double rimMean = rim.empty() ? 0.0 : std::accumulate(rim.begin(), rim.end(), 0.0) / double(rim.size());
    if (!(rimMean > 0.0)) return unit;
    const std::vector<double> around = coarsestAround(nearby, {});
    for (std::size_t i = 0; i < unit.size(); ++i) unit[i] = std::max(spacing_, spacing_ * around[i] / rimMean);
    return unit;
}

std::vector<std::size_t> HoleResampler::farFromInput(const std::vector<Eigen::Vector3d>& crossings,
                                                     Neighborhoods& nearestInput, std::vector<double>& unit) const {
    RowMatrixX3f candidates(static_cast<Eigen::Index>(crossings.size()), 3);
    for (std::size_t i = 0; i < crossings.size(); ++i)
        candidates.row(static_cast<Eigen::Index>(i)) = crossings[i].cast<float>().transpose();
    nearestInput = input_.knn(candidates, kLocalSpacingReach);
    unit = localUnits(nearestInput);
    const bool haveNormals = inputNormals_.rows() == inputPoints_.rows();
    std::vector<std::size_t> far;
    for (std::size_t i = 0; i < crossings.size(); ++i) {
        const double minDistance2 = std::pow(kMinInputDistance * unit[i], 2);
        if (nearestInput.count(i) > 0 && nearestInput.distances2[nearestInput.begin(i)] <= minDistance2) continue;
        if (haveNormals && nearestInput.count(i) > 0) {
            const PointIndex nearest = nearestInput.indices[nearestInput.begin(i)];
            const Eigen::Vector3d offset = crossings[i] - inputPoints_.row(nearest).cast<double>().transpose();
            const double along = std::abs(offset.dot(inputNormals_.row(nearest).cast<double>().transpose()));
            if (along > kHoverCos * offset.norm()) continue;
        }
        far.push_back(i);
    }
    return far;
}

std::vector<std::size_t> HoleResampler::offTheInput(const std::vector<Eigen::Vector3d>& crossings,
                                                    const std::vector<std::size_t>& far,
                                                    const Neighborhoods& nearestInput,
                                                    const std::vector<double>& unit) const {
    if (inputNormals_.rows() != inputPoints_.rows() || far.empty()) return far;
    // The orientation of grad f against the input's normals, from the loop's points.
    double agreement = 0.0;
    for (std::size_t i = 0; i < region_.loop.size(); ++i)
        agreement += loopGradients_.row(static_cast<Eigen::Index>(i)).dot(inputNormals_.row(region_.loop[i]));
    const float sign = agreement < 0 ? -1.0f : 1.0f;
    const RowMatrixX3f points = rowsOf(crossings, far);
    RowMatrixX3f feet = points;
    for (std::size_t i = 0; i < far.size(); ++i) {
        if (nearestInput.count(far[i]) == 0) continue;
        const PointIndex nearest = nearestInput.indices[nearestInput.begin(far[i])];
        const Eigen::RowVector3f n = inputNormals_.row(nearest);
        const auto row = static_cast<Eigen::Index>(i);
        feet.row(row) -= (points.row(row) - inputPoints_.row(nearest)).dot(n) * n;
    }
    const RowMatrixX3f gradients = gradientsAt(surface_, points);
    const Neighborhoods around = input_.knn(feet, 10);
    const Neighborhoods toLoop = loopTree_.knn(points, 1);
    std::vector<uint8_t> layer(far.size(), 0);
    tbb::parallel_for(std::size_t(0), far.size(), [&](std::size_t i) {
        if (nearestInput.count(far[i]) == 0) return;
        const PointIndex nearest = nearestInput.indices[nearestInput.begin(far[i])];
        if (sign * gradients.row(static_cast<Eigen::Index>(i)).dot(inputNormals_.row(nearest)) <= 0.0f) return;
        const Eigen::Vector3d foot = feet.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
        const double fromLoop = std::sqrt(double(toLoop.distances2[toLoop.begin(i)]));
        const double radius = std::min(kLayerRadius * unit[far[i]], fromLoop);
        layer[i] = enclosedByInput(foot, inputPoints_, around, i, radius, kEnclosureGap);
    });
    std::vector<std::size_t> kept;
    for (std::size_t i = 0; i < far.size(); ++i)
        if (!layer[i]) kept.push_back(far[i]);
    return kept;
}

double HoleResampler::inputDensity() const {
    double probeRadius = kDensityRadius * spacing_;
    std::vector<double> clearance(region_.points.size());
    double widest = 0;
    for (std::size_t i = 0; i < region_.points.size(); ++i) {
        const Eigen::Vector2d p = region_.project(inputPoints_.row(region_.points[i]).cast<double>().transpose());
        clearance[i] = insidePolygon(region_.loop2d, p) ? 0.0 : distanceToPolyline(region_.loop2d, p);
        widest = std::max(widest, clearance[i]);
    }
    probeRadius = std::max(spacing_, std::min(probeRadius, 0.9 * widest));
    std::vector<PointIndex> probes;
    for (std::size_t i = 0; i < region_.points.size(); ++i)
        if (clearance[i] >= probeRadius) probes.push_back(region_.points[i]);
    const std::size_t stride = std::max<std::size_t>(1, probes.size() / 128);  // about 128 discs
    RowMatrixX3f probePoints(static_cast<Eigen::Index>((probes.size() + stride - 1) / stride), 3);
    for (std::size_t i = 0, row = 0; i < probes.size(); i += stride, ++row)
        probePoints.row(static_cast<Eigen::Index>(row)) = inputPoints_.row(probes[i]);
    if (probePoints.rows() == 0) return 1.0 / (spacing_ * spacing_);  // a unit grid of spacing |E|
    // The probes are input points, so they fall more often where the input is denser: the mean
    // of their densities weights each place by its density. The harmonic mean weights it by its
    // area (E[1 / density] over points = area / points), the density a fill of that area needs.
    const Neighborhoods counts = input_.radius(probePoints, static_cast<float>(probeRadius));
    double areaPerPoint = 0;  // sum over the probes of disc area / count (each disc holds its probe)
    for (std::size_t b = 0; b < counts.size(); ++b)
        areaPerPoint += M_PI * probeRadius * probeRadius / double(std::max<int64_t>(1, counts.count(b)));
    return double(counts.size()) / areaPerPoint;
}

std::vector<Eigen::Vector3d> HoleResampler::thin(const std::vector<Eigen::Vector3d>& crossings,
                                                 std::vector<std::size_t> candidates, double radius) const {
    DiskGrid disks(radius);
    const RowMatrixX3f holeCandidates = rowsOf(crossings, candidates);
    const Neighborhoods near = input_.radius(holeCandidates, static_cast<float>(radius));
    std::vector<PointIndex> nearInput(near.indices.begin(), near.indices.end());
    std::sort(nearInput.begin(), nearInput.end());
    nearInput.erase(std::unique(nearInput.begin(), nearInput.end()), nearInput.end());
    for (PointIndex index : nearInput) disks.insert(inputPoints_.row(index).cast<double>().transpose());
    std::mt19937_64 rng(options_.seed);
    std::shuffle(candidates.begin(), candidates.end(), rng);
    std::vector<Eigen::Vector3d> kept;
    for (std::size_t i : candidates) {
        if (!disks.free(crossings[i])) continue;
        disks.insert(crossings[i]);
        kept.push_back(crossings[i]);
    }
    return kept;
}

void HoleResampler::project(const std::vector<Eigen::Vector3d>& kept, ResampledPatch& patch) const {
    RowMatrixX3f samples(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t i = 0; i < kept.size(); ++i)
        samples.row(static_cast<Eigen::Index>(i)) = kept[i].cast<float>().transpose();
    std::vector<float> f;
    RowMatrixX3f gradients;
    surface_.evaluate(samples, f, &gradients);
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
        const double g2 = gradients.row(i).squaredNorm();
        if (g2 > 0) samples.row(i) -= (f[static_cast<std::size_t>(i)] / g2) * gradients.row(i);
    }
    surface_.evaluate(samples, f, &gradients);
    RowMatrixX3f normals(samples.rows(), 3);
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
        const float length = gradients.row(i).norm();
        normals.row(i) = length > 0 ? Eigen::RowVector3f(gradients.row(i) / length)
                                    : Eigen::RowVector3f(region_.normal.cast<float>().transpose());
    }
    if (inputNormals_.rows() == inputPoints_.rows() && samples.rows() > 0) {
        const Neighborhoods nearest = input_.knn(samples, 1);
        double agreement = 0;
        for (Eigen::Index i = 0; i < samples.rows(); ++i)
            agreement +=
                normals.row(i).dot(inputNormals_.row(nearest.indices[nearest.begin(static_cast<std::size_t>(i))]));
        if (agreement < 0) normals = -normals;
    }
    patch.points = std::move(samples);
    patch.normals = std::move(normals);
}

}  // namespace

ResampledPatch resampleHole(const MultiLevelRbf& surface, const InfluenceRegion& region, const KdTree& input,
                            const RowMatrixX3f& inputNormals, const ResampleOptions& options,
                            Interrupter* interrupter) {
    initializeOpenVdb();
    ResampledPatch patch;
    if (!(region.spacing > 0) || region.loop2d.size() < 3) return patch;
    const HoleResampler resampler(surface, region, input, inputNormals, options);
    const openvdb::FloatGrid::Ptr band = resampler.growBand(patch.voxels, interrupter);
    const std::vector<Eigen::Vector3d> crossings = resampler.jitterOntoSurface(resampler.zeroCrossings(*band));
    Neighborhoods nearestInput;
    std::vector<double> unit;
    const std::vector<std::size_t> far =
        resampler.offTheInput(crossings, resampler.farFromInput(crossings, nearestInput, unit), nearestInput, unit);
    std::vector<std::size_t> inHole = holeComponent(crossings, far, nearestInput, region, resampler.loopPoints(), input,
                                                    resampler.voxelEdge(), region.spacing, unit);
    patch.crossings = inHole.size();
    patch.density = resampler.inputDensity();
    patch.diskRadius = std::sqrt(options.diskPacking / patch.density);
    resampler.project(resampler.thin(crossings, std::move(inHole), patch.diskRadius), patch);
    return patch;
}

}  // namespace mend
