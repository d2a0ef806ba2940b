#include "mend/smooth/resample.h"

#include "mend/geometry/principal_axes.h"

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

/// Median |grad f| over the given points (0 for none).
double medianGradient(const MultiLevelRbf& surface, const RowMatrixX3f& points) {
    if (points.rows() == 0) return 0.0;
    std::vector<float> values;
    RowMatrixX3f gradients;
    surface.evaluate(points, values, &gradients);
    std::vector<double> lengths(static_cast<std::size_t>(points.rows()));
    for (Eigen::Index i = 0; i < points.rows(); ++i) lengths[static_cast<std::size_t>(i)] = gradients.row(i).norm();
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    return lengths[lengths.size() / 2];
}

/// The crossings that fill the hole: of the crossings far from the input (`far`), the
/// connected pieces of the zero set (links shorter than linkVoxels voxels) that reach the rim.
/// Near the input the zero set runs through the input surface, whose crossings are not far,
/// so the rim ring separates the hole's piece from everything outside it. Small islands in the
/// gaps of a sparse input sampling near the rim are connected too; they are kept only when they
/// lie over the loop's projection or are clearly apart from the input (islandClearance).
std::vector<std::size_t> holeComponent(const std::vector<Eigen::Vector3d>& crossings, const std::vector<std::size_t>& far,
                                       const Neighborhoods& nearestInput, const InfluenceRegion& region,
                                       const RowMatrixX3f& loopPoints, const KdTree& input, double h,
                                       double spacing, const ResampleOptions& options) {
    const RowMatrixX3f& inputPoints = input.points();
    if (far.empty()) return {};
    RowMatrixX3f farPoints(static_cast<Eigen::Index>(far.size()), 3);
    for (std::size_t i = 0; i < far.size(); ++i) farPoints.row(static_cast<Eigen::Index>(i)) = crossings[far[i]].cast<float>().transpose();
    const KdTree farTree(farPoints);
    const Neighborhoods links = farTree.radius(farPoints, static_cast<float>(options.linkVoxels * h));
    std::vector<int32_t> parent(far.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto findRoot = [&](int32_t a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    };
    for (std::size_t i = 0; i < far.size(); ++i)
        for (int64_t e = links.begin(i); e < links.end(i); ++e) {
            const int32_t a = findRoot(static_cast<int32_t>(i)), b = findRoot(links.indices[e]);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);  // smaller root wins: deterministic
        }
    // Pieces that reach the rim: a crossing within rimTouch of a loop point.
    const Neighborhoods touching = farTree.radius(loopPoints, static_cast<float>(options.rimTouch * spacing));
    std::vector<uint8_t> reachesRim(far.size(), 0);
    for (int32_t index : touching.indices) reachesRim[findRoot(index)] = 1;
    auto project = [&](const Eigen::Vector3d& x) {
        const Eigen::Vector3d d = x - region.origin;
        return Eigen::Vector2d(d.dot(region.axisU), d.dot(region.axisV));
    };
    const double clearance2 = std::pow(options.islandClearance * spacing, 2);
    // Clear of the input: kept. Nearer: kept over the loop's projection unless the input
    // encloses it (tested in one batched query).
    std::vector<uint8_t> keep(far.size(), 0);
    std::vector<std::size_t> toTest;
    for (std::size_t i = 0; i < far.size(); ++i) {
        if (!reachesRim[findRoot(static_cast<int32_t>(i))]) continue;
        const std::size_t c = far[i];
        const bool clear = nearestInput.count(c) == 0 || nearestInput.distances2[nearestInput.begin(c)] > clearance2;
        if (clear) keep[i] = 1;
        else if (insidePolygon(region.loop2d, project(crossings[c]))) toTest.push_back(i);
    }
    RowMatrixX3f tested(static_cast<Eigen::Index>(toTest.size()), 3);
    for (std::size_t t = 0; t < toTest.size(); ++t)
        tested.row(static_cast<Eigen::Index>(t)) = crossings[far[toTest[t]]].cast<float>().transpose();
    const Neighborhoods around = input.knn(tested, 10);
    tbb::parallel_for(std::size_t(0), toTest.size(), [&](std::size_t t) {
        keep[toTest[t]] = !enclosedByInput(crossings[far[toTest[t]]], inputPoints, around, t,
                                           options.enclosureRadius * spacing, options.enclosureGap);
    });
    std::vector<std::size_t> kept;
    for (std::size_t i = 0; i < far.size(); ++i)
        if (keep[i]) kept.push_back(far[i]);
    return kept;
}

}  // namespace

ResampledPatch resampleHole(const MultiLevelRbf& surface, const InfluenceRegion& region, const KdTree& input,
                            const RowMatrixX3f& inputNormals, const ResampleOptions& options,
                            Interrupter* interrupter) {
    initializeOpenVdb();
    ResampledPatch patch;
    const double spacing = region.spacing;
    if (!(spacing > 0) || region.loop2d.size() < 3) return patch;
    const double h = options.voxelSize * spacing;
    const RowMatrixX3f& inputPoints = input.points();

    auto project = [&](const Eigen::Vector3d& x) {
        const Eigen::Vector3d d = x - region.origin;
        return Eigen::Vector2d(d.dot(region.axisU), d.dot(region.axisV));
    };
    auto world = [&](const openvdb::Coord& c) { return Eigen::Vector3d(c.x() * h, c.y() * h, c.z() * h); };
    // The band grows over the hole and a rim strip a few voxels wide (enough to reach in from
    // the rim's voxels); farther out the zero set is not needed.
    const double rimStrip = 3.0 * h + options.bandVoxels * h;
    // The patch spans the hole like a cap at most as high as the hole is wide: the band does not
    // follow other sheets of f = 0 (the far side of the object seen through the hole, or the
    // zero set wandering where the RBF has no data) beyond that height above the plane.
    double loopHeight = 0, holeRadius = 0;
    for (std::size_t i = 0; i < region.loop.size(); ++i) {
        const Eigen::Vector3d d = inputPoints.row(region.loop[i]).cast<double>().transpose() - region.origin;
        loopHeight = std::max(loopHeight, std::abs(d.dot(region.normal)));
        holeRadius = std::max(holeRadius, region.loop2d[i].norm());
    }
    const double heightLimit = loopHeight + options.capHeight * holeRadius + rimStrip;
    // Growth is bounded by a ball around the loop, not by the loop's projection: on a strongly
    // curved hole (a cut over an ear or a crease) much of the missing surface projects outside
    // the loop's plane polygon. Which crossings belong to the hole is decided afterwards by
    // connectivity (see below).
    double loopReach = 0;
    for (int32_t index : region.loop)
        loopReach = std::max(loopReach, (inputPoints.row(index).cast<double>().transpose() - region.origin).norm());
    const double ballRadius2 = std::pow(options.growthReach * loopReach + rimStrip, 2);
    auto mayGrow = [&](const Eigen::Vector3d& x) {
        if (std::abs((x - region.origin).dot(region.normal)) > heightLimit) return false;
        return (x - region.origin).squaredNorm() <= ballRadius2;
    };

    // Narrow band: f on a sparse grid, grown front by front from the rim's voxels.
    openvdb::FloatGrid::Ptr values = openvdb::FloatGrid::create(0.0f);
    values->setTransform(openvdb::math::Transform::createLinearTransform(h));
    openvdb::MaskGrid visited;
    auto valueAccessor = values->getAccessor();
    auto visitedAccessor = visited.getAccessor();
    std::vector<openvdb::Coord> front;
    for (int32_t index : region.loop) {
        const Eigen::Vector3f p = inputPoints.row(index).transpose();
        const openvdb::Coord base(static_cast<int>(std::lround(p.x() / h)), static_cast<int>(std::lround(p.y() / h)),
                                  static_cast<int>(std::lround(p.z() / h)));
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    const openvdb::Coord c = base.offsetBy(dx, dy, dz);
                    if (visitedAccessor.isValueOn(c)) continue;
                    visitedAccessor.setValueOn(c);
                    front.push_back(c);
                }
    }
    const openvdb::Coord steps[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    std::vector<float> frontValues;
    RowMatrixX3f frontGradients;
    // The band does not spread over the input surface: away from the rim, a voxel next to an
    // input point is on the surface that exists, whose crossings are dropped anyway.
    RowMatrixX3f loopPoints(static_cast<Eigen::Index>(region.loop.size()), 3);
    for (std::size_t i = 0; i < region.loop.size(); ++i)
        loopPoints.row(static_cast<Eigen::Index>(i)) = inputPoints.row(region.loop[i]);
    const KdTree loopTree(loopPoints);
    const float onInput2 = static_cast<float>(std::pow(options.stopNearInput * spacing, 2));
    const float nearRim2 = static_cast<float>(std::pow(options.rimStrip * spacing, 2));
    while (!front.empty() && patch.voxels < options.maxVoxels) {
        throwIfInterrupted(interrupter);
        RowMatrixX3f positions(static_cast<Eigen::Index>(front.size()), 3);
        for (std::size_t i = 0; i < front.size(); ++i)
            positions.row(static_cast<Eigen::Index>(i)) = world(front[i]).cast<float>().transpose();
        surface.evaluate(positions, frontValues, &frontGradients);
        const Neighborhoods nearestToFront = input.knn(positions, 1);
        const Neighborhoods nearestLoop = loopTree.knn(positions, 1);
        patch.voxels += front.size();
        std::vector<openvdb::Coord> next;
        for (std::size_t i = 0; i < front.size(); ++i) {
            const double f = frontValues[i];
            const double gradient = frontGradients.row(static_cast<Eigen::Index>(i)).norm();
            if (!(std::abs(f) <= options.bandVoxels * h * gradient)) continue;
            valueAccessor.setValue(front[i], static_cast<float>(f));  // active: in the band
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

    // Zero crossings on the edges between band voxels, kept inside the projected loop.
    std::vector<Eigen::Vector3d> crossings;
    for (auto voxel = values->cbeginValueOn(); voxel; ++voxel) {
        const openvdb::Coord a = voxel.getCoord();
        const float fa = *voxel;
        for (int axis = 0; axis < 3; ++axis) {
            openvdb::Coord b = a;
            b[axis] += 1;
            float fb;
            if (!valueAccessor.probeValue(b, fb)) continue;
            if ((fa < 0) == (fb < 0)) continue;
            const double t = double(fa) / (double(fa) - double(fb));
            crossings.push_back(world(a) + t * (world(b) - world(a)));
        }
    }
    // The crossings lie on grid lines; a dart throw over lattice-aligned candidates packs
    // differently from one over the continuous surface (a flat patch along the grid would get
    // ~40% more points than a tilted one). Jittering each candidate within its voxel and
    // projecting it back onto f = 0 (one Newton step) makes the candidates continuous.
    {
        std::mt19937_64 jitterRng(options.seed ^ 0x5DEECE66Dull);
        std::uniform_real_distribution<double> jitter(-0.5 * h, 0.5 * h);
        RowMatrixX3f moved(static_cast<Eigen::Index>(crossings.size()), 3);
        for (std::size_t i = 0; i < crossings.size(); ++i) {
            const Eigen::Vector3d offset(jitter(jitterRng), jitter(jitterRng), jitter(jitterRng));
            moved.row(static_cast<Eigen::Index>(i)) = (crossings[i] + offset).cast<float>().transpose();
        }
        std::vector<float> f;
        RowMatrixX3f gradients;
        surface.evaluate(moved, f, &gradients);
        // |grad f| at the rim is the scale of a real surface (f is a sum of unit-slope local
        // functions times overlapping weights, so it is 10-20 there, not 1). Where the
        // interpolant only passes through zero between the supports of its levels, far from the
        // data, it is flat: such a zero set is not a surface (a phantom sheet beside a thin part).
        const double weakGradient = options.weakGradient * medianGradient(surface, loopPoints);
        std::vector<Eigen::Vector3d> projected;
        projected.reserve(crossings.size());
        for (std::size_t i = 0; i < crossings.size(); ++i) {
            const Eigen::Vector3d g = gradients.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
            const double g2 = g.squaredNorm();
            if (!(g2 > 0) || g2 < weakGradient * weakGradient) continue;
            const Eigen::Vector3d x = moved.row(static_cast<Eigen::Index>(i)).cast<double>().transpose() - (double(f[i]) / g2) * g;
            // A step longer than the jitter means f is far from linear here: keep the crossing.
            projected.push_back((x - crossings[i]).norm() <= h ? x : crossings[i]);
        }
        crossings.swap(projected);
    }

    // Away from the input points: not a duplicate of the rim.
    RowMatrixX3f candidates(static_cast<Eigen::Index>(crossings.size()), 3);
    for (std::size_t i = 0; i < crossings.size(); ++i)
        candidates.row(static_cast<Eigen::Index>(i)) = crossings[i].cast<float>().transpose();
    const Neighborhoods nearestInput = input.knn(candidates, 1);
    const double minDistance2 = std::pow(options.minInputDistance * spacing, 2);
    std::vector<std::size_t> far;
    // A hole's surface continues the rim sideways; a crossing whose offset from its nearest
    // input point runs along that point's normal hovers over surface that exists.
    const bool haveNormals = inputNormals.rows() == inputPoints.rows();
    for (std::size_t i = 0; i < crossings.size(); ++i) {
        if (nearestInput.count(i) > 0 && nearestInput.distances2[nearestInput.begin(i)] <= minDistance2) continue;
        if (haveNormals && nearestInput.count(i) > 0) {
            const int32_t nearest = nearestInput.indices[nearestInput.begin(i)];
            const Eigen::Vector3d offset = crossings[i] - inputPoints.row(nearest).cast<double>().transpose();
            const double along = std::abs(offset.dot(inputNormals.row(nearest).cast<double>().transpose()));
            if (along > options.hoverCos * offset.norm()) continue;
        }
        far.push_back(i);
    }
    std::vector<std::size_t> inHole =
        holeComponent(crossings, far, nearestInput, region, loopPoints, input, h, spacing, options);
    patch.crossings = inHole.size();

    // Input density near the rim: points per area in discs that stay clear of the hole.
    double probeRadius = options.densityRadius * spacing;
    std::vector<double> clearance(region.points.size());
    double widest = 0;
    for (std::size_t i = 0; i < region.points.size(); ++i) {
        const Eigen::Vector2d p = project(inputPoints.row(region.points[i]).cast<double>().transpose());
        clearance[i] = insidePolygon(region.loop2d, p) ? 0.0 : distanceToPolyline(region.loop2d, p);
        widest = std::max(widest, clearance[i]);
    }
    probeRadius = std::max(spacing, std::min(probeRadius, 0.9 * widest));
    std::vector<int32_t> probes;
    for (std::size_t i = 0; i < region.points.size(); ++i)
        if (clearance[i] >= probeRadius) probes.push_back(region.points[i]);
    const std::size_t stride = std::max<std::size_t>(1, probes.size() / 128);
    RowMatrixX3f probePoints(static_cast<Eigen::Index>((probes.size() + stride - 1) / stride), 3);
    for (std::size_t i = 0, row = 0; i < probes.size(); i += stride, ++row)
        probePoints.row(static_cast<Eigen::Index>(row)) = inputPoints.row(probes[i]);
    double density = 1.0 / (spacing * spacing);  // fallback: a unit grid of spacing |E|
    if (probePoints.rows() > 0) {
        const Neighborhoods counts = input.radius(probePoints, static_cast<float>(probeRadius));
        density = double(counts.indices.size()) / double(probePoints.rows()) / (M_PI * probeRadius * probeRadius);
    }
    patch.density = density;
    const double diskRadius = std::sqrt(options.diskPacking / density);
    patch.diskRadius = diskRadius;

    // Poisson-disk thinning in a seeded random order; input points near the hole are pre-placed.
    DiskGrid disks(diskRadius);
    {
        RowMatrixX3f holeCandidates(static_cast<Eigen::Index>(inHole.size()), 3);
        for (std::size_t i = 0; i < inHole.size(); ++i)
            holeCandidates.row(static_cast<Eigen::Index>(i)) = candidates.row(static_cast<Eigen::Index>(inHole[i]));
        const Neighborhoods near = input.radius(holeCandidates, static_cast<float>(diskRadius));
        std::vector<int32_t> nearInput(near.indices.begin(), near.indices.end());
        std::sort(nearInput.begin(), nearInput.end());
        nearInput.erase(std::unique(nearInput.begin(), nearInput.end()), nearInput.end());
        for (int32_t index : nearInput) disks.insert(inputPoints.row(index).cast<double>().transpose());
    }
    std::mt19937_64 rng(options.seed);
    std::shuffle(inHole.begin(), inHole.end(), rng);
    std::vector<Eigen::Vector3d> kept;
    for (std::size_t i : inHole) {
        if (!disks.free(crossings[i])) continue;
        disks.insert(crossings[i]);
        kept.push_back(crossings[i]);
    }

    // One Newton step onto f = 0, then normals from grad f.
    RowMatrixX3f samples(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t i = 0; i < kept.size(); ++i) samples.row(static_cast<Eigen::Index>(i)) = kept[i].cast<float>().transpose();
    std::vector<float> f;
    RowMatrixX3f gradients;
    surface.evaluate(samples, f, &gradients);
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
        const double g2 = gradients.row(i).squaredNorm();
        if (g2 > 0) samples.row(i) -= (f[static_cast<std::size_t>(i)] / g2) * gradients.row(i);
    }
    surface.evaluate(samples, f, &gradients);
    RowMatrixX3f normals(samples.rows(), 3);
    for (Eigen::Index i = 0; i < samples.rows(); ++i) {
        const float length = gradients.row(i).norm();
        normals.row(i) = length > 0 ? Eigen::RowVector3f(gradients.row(i) / length) : Eigen::RowVector3f(region.normal.cast<float>().transpose());
    }
    if (inputNormals.rows() == inputPoints.rows() && samples.rows() > 0) {
        const Neighborhoods nearest = input.knn(samples, 1);
        double agreement = 0;
        for (Eigen::Index i = 0; i < samples.rows(); ++i)
            agreement += normals.row(i).dot(inputNormals.row(nearest.indices[nearest.begin(static_cast<std::size_t>(i))]));
        if (agreement < 0) normals = -normals;
    }
    patch.points = std::move(samples);
    patch.normals = std::move(normals);
    return patch;
}

}  // namespace mend
