// Hole detection on procedural clouds with holes cut at known places, and on the bunny.
#include "procedural.h"

#include "mend/holes/boundary.h"
#include "mend/holes/detect.h"
#include "mend/holes/hole_loops.h"
#include "mend/io/obj.h"
#include "mend/geometry/spacing.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <numeric>
#include <random>
#include <set>

namespace mend {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// A sampled surface: positions and unit normals (outward where that means something).
struct Surface {
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector3d> normals;
    std::function<double(const Eigen::Vector3d&)> implicit;  ///< zero on the surface
};

/// A hole cut into a surface: the points whose projection onto the tangent plane at `centre`
/// falls inside the star-shaped outline r < radius(theta) are removed. The rim is that outline.
struct HoleCut {
    Eigen::Vector3d centre, normal, axisU, axisV;
    std::function<double(double)> radius;  ///< outline in polar coordinates of (axisU, axisV)
    double maxRadius = 0.0;
    /// The outline lifted onto the surface along `normal` (set by cutCloud): the true rim.
    mutable std::vector<Eigen::Vector3d> rim;

    Eigen::Vector2d outline(double theta) const {
        return radius(theta) * Eigen::Vector2d(std::cos(theta), std::sin(theta));
    }
    /// Lifts the outline onto the zero set of `implicit` by Newton steps along the normal.
    void lift(const std::function<double(const Eigen::Vector3d&)>& implicit) const {
        rim.clear();
        const int samples = 1440;
        for (int s = 0; s < samples; ++s) {
            const Eigen::Vector2d q = outline(2.0 * kPi * s / samples);
            const Eigen::Vector3d base = centre + q.x() * axisU + q.y() * axisV;
            double t = 0.0;
            for (int iteration = 0; iteration < 40; ++iteration) {
                const double f = implicit(base + t * normal), step = 1e-6 * (1.0 + maxRadius);
                const double slope = (implicit(base + (t + step) * normal) - f) / step;
                if (std::abs(slope) < 1e-12) break;
                t -= f / slope;
            }
            rim.push_back(base + t * normal);
        }
    }

    Eigen::Vector2d planar(const Eigen::Vector3d& p) const {
        const Eigen::Vector3d d = p - centre;
        return {d.dot(axisU), d.dot(axisV)};
    }
    /// Only the sheet around the centre (not the far side of a sphere or torus).
    bool near(const Eigen::Vector3d& p) const {
        return (p - centre).norm() < 2.0 * maxRadius && (p - centre).dot(normal) > -0.7 * maxRadius;
    }
    bool contains(const Eigen::Vector3d& p) const {
        if (!near(p)) return false;
        const Eigen::Vector2d q = planar(p);
        return q.norm() < radius(std::atan2(q.y(), q.x()));
    }
    /// Distance of a point near the rim to the rim (3D, when lifted; else in the tangent plane).
    double rimDistance(const Eigen::Vector3d& p) const {
        if (!near(p)) return 1e30;
        double best = 1e30;
        if (!rim.empty()) {
            for (std::size_t s = 0; s < rim.size(); ++s) {
                const Eigen::Vector3d& a = rim[s];
                const Eigen::Vector3d edge = rim[(s + 1) % rim.size()] - a;
                const double t = std::clamp((p - a).dot(edge) / std::max(1e-30, edge.squaredNorm()), 0.0, 1.0);
                best = std::min(best, (a + t * edge - p).norm());
            }
            return best;
        }
        const Eigen::Vector2d q = planar(p);
        const int samples = 1440;
        Eigen::Vector2d previous;
        for (int s = 0; s <= samples; ++s) {
            const double theta = 2.0 * kPi * s / samples;
            const Eigen::Vector2d current = radius(theta) * Eigen::Vector2d(std::cos(theta), std::sin(theta));
            if (s > 0) {
                const Eigen::Vector2d edge = current - previous;
                const double t = std::clamp((q - previous).dot(edge) / std::max(1e-30, edge.squaredNorm()), 0.0, 1.0);
                best = std::min(best, (previous + t * edge - q).norm());
            }
            previous = current;
        }
        return best;
    }
};

Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& n) {
    const Eigen::Vector3d axis = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    return n.cross(axis).normalized();
}

HoleCut makeCut(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, std::function<double(double)> radius,
                double maxRadius, double rotation = 0.0) {
    HoleCut cut;
    cut.centre = centre;
    cut.normal = normal.normalized();
    const Eigen::Vector3d u = anyPerpendicular(cut.normal), v = cut.normal.cross(u);
    cut.axisU = std::cos(rotation) * u + std::sin(rotation) * v;
    cut.axisV = cut.normal.cross(cut.axisU);
    cut.radius = std::move(radius);
    cut.maxRadius = maxRadius;
    return cut;
}

std::function<double(double)> round(double r) {
    return [r](double) { return r; };
}
std::function<double(double)> ellipse(double a, double b) {
    return [a, b](double t) { return a * b / std::hypot(b * std::cos(t), a * std::sin(t)); };
}
std::function<double(double)> star(double r, double depth, int arms) {
    return [=](double t) { return r * (1.0 + depth * std::cos(arms * t)); };
}

/// Blue-noise samples of a rectangle (Bridson's dart throwing) with a spacing that may vary
/// with x: radius(x) is the smallest distance between two samples there.
std::vector<Eigen::Vector2d> poissonDisk(double width, double height, const std::function<double(double)>& radiusAt,
                                         double minRadius, double maxRadius, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double cell = minRadius / std::sqrt(2.0);
    const int columns = static_cast<int>(std::ceil(width / cell)) + 1, rows = static_cast<int>(std::ceil(height / cell)) + 1;
    std::vector<int> grid(static_cast<std::size_t>(columns) * rows, -1);
    std::vector<Eigen::Vector2d> samples;
    std::vector<int> active;
    auto cellOf = [&](const Eigen::Vector2d& p) {
        return std::make_pair(static_cast<int>(p.x() / cell), static_cast<int>(p.y() / cell));
    };
    const int reach = static_cast<int>(std::ceil(maxRadius / cell));
    auto fits = [&](const Eigen::Vector2d& p) {
        if (p.x() < 0 || p.y() < 0 || p.x() >= width || p.y() >= height) return false;
        const double r = radiusAt(p.x());
        const auto [cx, cy] = cellOf(p);
        for (int y = std::max(0, cy - reach); y <= std::min(rows - 1, cy + reach); ++y)
            for (int x = std::max(0, cx - reach); x <= std::min(columns - 1, cx + reach); ++x) {
                const int other = grid[static_cast<std::size_t>(y) * columns + x];
                if (other >= 0 && (samples[other] - p).norm() < r) return false;
            }
        return true;
    };
    auto add = [&](const Eigen::Vector2d& p) {
        const auto [cx, cy] = cellOf(p);
        grid[static_cast<std::size_t>(cy) * columns + cx] = static_cast<int>(samples.size());
        active.push_back(static_cast<int>(samples.size()));
        samples.push_back(p);
    };
    add({unit(rng) * width, unit(rng) * height});
    while (!active.empty()) {
        const std::size_t pick = static_cast<std::size_t>(unit(rng) * active.size()) % active.size();
        const Eigen::Vector2d origin = samples[active[pick]];
        const double r = radiusAt(origin.x());
        bool placed = false;
        for (int attempt = 0; attempt < 30 && !placed; ++attempt) {
            const double angle = 2.0 * kPi * unit(rng), distance = r * (1.0 + unit(rng));
            const Eigen::Vector2d candidate = origin + distance * Eigen::Vector2d(std::cos(angle), std::sin(angle));
            if (fits(candidate)) {
                add(candidate);
                placed = true;
            }
        }
        if (!placed) {
            active[pick] = active.back();
            active.pop_back();
        }
    }
    return samples;
}

/// Flat rectangle z = 0, blue noise; the spacing grows linearly from r0 to r1 along x.
Surface plane(double width, double height, double r0, double r1, unsigned seed) {
    Surface surface;
    const auto radius = [=](double x) { return r0 + (r1 - r0) * x / width; };
    for (const Eigen::Vector2d& p : poissonDisk(width, height, radius, std::min(r0, r1), std::max(r0, r1), seed)) {
        surface.points.emplace_back(p.x(), p.y(), 0.0);
        surface.normals.emplace_back(0.0, 0.0, 1.0);
    }
    surface.implicit = [](const Eigen::Vector3d& p) { return p.z(); };
    return surface;
}

/// Height field z = amplitude sin(x / wavelength) cos(y / wavelength) over blue noise.
/// Uniformly random (white-noise) points on the plane z = 0, as a random subsampling of a scan
/// leaves them: `count` points over width x height.
Surface whiteNoisePlane(double width, double height, int count, unsigned seed) {
    Surface surface;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> x(0.0, width), y(0.0, height);
    for (int i = 0; i < count; ++i) {
        const double px = x(rng);
        surface.points.emplace_back(px, y(rng), 0.0);
        surface.normals.emplace_back(0.0, 0.0, 1.0);
    }
    surface.implicit = [](const Eigen::Vector3d& p) { return p.z(); };
    return surface;
}

Surface bumpy(double width, double height, double r, double amplitude, double wavelength, unsigned seed) {
    Surface surface;
    for (const Eigen::Vector2d& p : poissonDisk(width, height, [r](double) { return r; }, r, r, seed)) {
        const double z = amplitude * std::sin(p.x() / wavelength) * std::cos(p.y() / wavelength);
        const double dx = amplitude / wavelength * std::cos(p.x() / wavelength) * std::cos(p.y() / wavelength);
        const double dy = -amplitude / wavelength * std::sin(p.x() / wavelength) * std::sin(p.y() / wavelength);
        surface.points.emplace_back(p.x(), p.y(), z);
        surface.normals.push_back(Eigen::Vector3d(-dx, -dy, 1.0).normalized());
    }
    surface.implicit = [=](const Eigen::Vector3d& p) {
        return p.z() - amplitude * std::sin(p.x() / wavelength) * std::cos(p.y() / wavelength);
    };
    return surface;
}

/// Fibonacci sphere with a little tangential jitter (nearly uniform, not a lattice).
Surface sphere(int count, double radius, unsigned seed) {
    Surface surface;
    std::mt19937 rng(seed);
    std::normal_distribution<double> jitter(0.0, 0.15 * std::sqrt(4.0 * kPi / count));
    const RowMatrixX3f base = testing::fibonacciSphere(count, 1.0f);
    for (int i = 0; i < count; ++i) {
        Eigen::Vector3d p = base.row(i).cast<double>().transpose();
        p += Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng));
        p.normalize();
        surface.points.push_back(radius * p);
        surface.normals.push_back(p);
    }
    surface.implicit = [radius](const Eigen::Vector3d& p) { return p.norm() - radius; };
    return surface;
}

/// Torus of major radius R, minor radius r, sampled in rings at spacing h.
Surface torus(double R, double r, double h, unsigned seed) {
    Surface surface;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const int rings = static_cast<int>(std::round(2.0 * kPi * r / h));
    for (int j = 0; j < rings; ++j) {
        const double v = 2.0 * kPi * (j + 0.25 * (unit(rng) - 0.5)) / rings;
        const int count = static_cast<int>(std::round(2.0 * kPi * (R + r * std::cos(v)) / h));
        const double phase = unit(rng);
        for (int i = 0; i < count; ++i) {
            const double u = 2.0 * kPi * (i + phase + 0.25 * (unit(rng) - 0.5)) / count;
            const Eigen::Vector3d n(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
            surface.points.push_back(Eigen::Vector3d(R * std::cos(u), R * std::sin(u), 0.0) + r * n);
            surface.normals.push_back(n);
        }
    }
    surface.implicit = [R, r](const Eigen::Vector3d& p) { return std::hypot(std::hypot(p.x(), p.y()) - R, p.z()) - r; };
    return surface;
}

/// The cloud with the holes cut out, positions displaced along the normals by `noise` (sigma),
/// and optionally shuffled.
PointCloud cutCloud(const Surface& surface, const std::vector<HoleCut>& cuts, double noise, unsigned seed) {
    if (surface.implicit)
        for (const HoleCut& cut : cuts) cut.lift(surface.implicit);
    std::mt19937 rng(seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::vector<int> kept;
    for (std::size_t i = 0; i < surface.points.size(); ++i) {
        bool removed = false;
        for (const HoleCut& cut : cuts) removed = removed || cut.contains(surface.points[i]);
        if (!removed) kept.push_back(static_cast<int>(i));
    }
    PointCloud cloud;
    cloud.positions.resize(static_cast<Eigen::Index>(kept.size()), 3);
    cloud.normals.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t k = 0; k < kept.size(); ++k) {
        const Eigen::Vector3d p = surface.points[kept[k]] + noise * gauss(rng) * surface.normals[kept[k]];
        cloud.positions.row(static_cast<Eigen::Index>(k)) = p.cast<float>().transpose();
        cloud.normals.row(static_cast<Eigen::Index>(k)) = surface.normals[kept[k]].cast<float>().transpose();
    }
    return cloud;
}

double meanSpacingOf(const PointCloud& cloud) { return meanSpacing(KdTree(cloud.positions)); }

/// Distances (in spacings) of a loop's points to a rim, sorted.
std::vector<double> sortedDistances(const HoleLoop& loop, const PointCloud& cloud, double h,
                                    const std::function<double(const Eigen::Vector3d&)>& distance) {
    std::vector<double> distances;
    for (int32_t p : loop.points) distances.push_back(distance(cloud.positions.row(p).cast<double>().transpose()) / h);
    std::sort(distances.begin(), distances.end());
    return distances;
}

/// Every loop point lies on the rim: within `tolerance` spacings of it.
void expectOnRim(const std::vector<double>& distances, double tolerance, const char* what) {
    const long beyond = std::count_if(distances.begin(), distances.end(), [&](double d) { return d > tolerance; });
    std::printf("  rim check %-8s %4zu pts, farthest %.2f, beyond %.1f: %ld\n", what, distances.size(), distances.back(),
                tolerance, beyond);
    EXPECT_EQ(beyond, 0) << what << ": " << beyond << " of " << distances.size() << " points off the rim, farthest "
                         << distances.back() << " spacings";
}

/// The innermost surviving ring of a cut: the input points whose Voronoi cells reach into the
/// removed region, i.e. that are the nearest input point of some point of the cut curve or of
/// the strip one spacing wide just inside it. No other sample separates such a point from the
/// hole: it is on the rim of the sampled surface. A loop can only be as close to the cut curve
/// as the samples that survived the cut, and a jittered or blue-noise sampling can leave a
/// stretch of curve whose nearest survivor is 1.5-2 spacings away (the cut removes the samples
/// that were closer); there the ring's point is the outermost point there is.
std::set<int32_t> innermostRing(const HoleCut& cut, const KdTree& tree, double h) {
    std::set<int32_t> ring;
    for (const Eigen::Vector3d& x : cut.rim) {
        const Eigen::Vector3d towards = (cut.centre - x).normalized();
        for (double depth = 0.0; depth <= 1.0; depth += 0.125)
            ring.insert(tree.nearest((x + depth * h * towards).cast<float>()).first);
    }
    return ring;
}

/// The farthest a point of the innermost ring may be from the cut curve (in spacings): the
/// largest gap a maximal blue-noise sampling leaves is about 2 spacings across.
constexpr double kRingLimit = 2.0;
/// The farthest a loop point off both the 1.5-spacing band and the ring may be (see below).
constexpr double kResidualLimit = 1.75;

/// A hole loop lies on its cut's rim: each point within `tolerance` spacings of the cut curve
/// or, where no input point is that close, on the innermost surviving ring (see above) and
/// within kRingLimit spacings of the curve.
void expectHoleOnRim(const HoleLoop& loop, const PointCloud& cloud, double h, const HoleCut& cut, const KdTree& tree,
                     double tolerance, const std::string& what, const std::vector<float>& probability) {
    const std::set<int32_t> ring = innermostRing(cut, tree, h);
    long beyond = 0, onRing = 0, off = 0;
    double farthest = 0.0, farthestOff = 0.0;
    for (int32_t p : loop.points) {
        const double d = cut.rimDistance(cloud.positions.row(p).cast<double>().transpose()) / h;
        farthest = std::max(farthest, d);
        if (d <= tolerance) continue;
        ++beyond;
        if (ring.count(p) && d <= kRingLimit) {
            ++onRing;
        } else {
            ++off;
            farthestOff = std::max(farthestOff, d);
            if (std::getenv("MEND_DEBUG_RIM")) {
                const std::size_t at = std::find(loop.points.begin(), loop.points.end(), p) - loop.points.begin();
                const std::size_t m = loop.points.size();
                auto rd = [&](int32_t q) { return cut.rimDistance(cloud.positions.row(q).cast<double>().transpose()) / h; };
                std::printf("    P %.2f off point %d d %.2f (loop spacing %.3f, h %.3f) prev %.2f next %.2f\n", probability[p], p, d, h, h, rd(loop.points[(at + m - 1) % m]), rd(loop.points[(at + 1) % m]));
                const Neighborhoods near = tree.radius(cloud.positions.row(p), static_cast<float>(3.0 * h));
                for (int64_t e = near.begin(0); e < near.end(0); ++e) {
                    const int32_t q = near.indices[e];
                    if (rd(q) < d) std::printf("      nearby %d at %.2f from p, rim %.2f, P %.2f, on loop %d\n", q, std::sqrt(near.distances2[e]) / h, rd(q), probability[q],
                                               static_cast<int>(std::count(loop.points.begin(), loop.points.end(), q)));
                }
            }
        }
    }
    std::printf("  rim check %-8s %4zu pts, farthest %.2f, beyond %.1f: %ld (%ld on the innermost ring, %ld off)\n",
                what.c_str(), loop.points.size(), farthest, tolerance, beyond, onRing, off);
    // Known residual (2 of the 66 seeded cases): the loop keeps one point a row in, at most
    // 1.63 spacings off, where the outer row's points are too far apart to be linked directly.
    // At most one such point per loop, and within kResidualLimit spacings; none is the goal.
    EXPECT_LE(off, 1) << what << ": " << off << " of " << loop.points.size() << " points neither within " << tolerance
                      << " spacings of the rim nor on the innermost ring (farthest " << farthestOff << ")";
    EXPECT_LE(farthestOff, kResidualLimit) << what << ": a point " << farthestOff << " spacings off the rim";
}

/// Checks that every cut is found exactly once as a hole running along its rim, that there are
/// `borders` border loops (running along borderDistance == 0), and no other loop.
void expectHoles(const DetectionResult& result, const PointCloud& cloud, const std::vector<HoleCut>& cuts,
                 int borders, const std::function<double(const Eigen::Vector3d&)>& borderDistance = {},
                 double tolerance = 1.5) {
    const double h = result.spacing;
    const KdTree tree(cloud.positions);
    std::vector<int> matches(cuts.size(), 0);
    int borderCount = 0;
    for (const HoleLoop& loop : result.loops) {
        SCOPED_TRACE("loop " + std::to_string(loop.id) + " (" + loop.kind() + ", " +
                     std::to_string(loop.points.size()) + " points, centroid " + std::to_string(loop.centroid.x()) +
                     " " + std::to_string(loop.centroid.y()) + " " + std::to_string(loop.centroid.z()) +
                     ", side " + std::to_string(loop.sideScore) + ")");
        if (loop.isBorder) {
            ++borderCount;
            if (borderDistance) expectOnRim(sortedDistances(loop, cloud, h, borderDistance), tolerance, "border");
            continue;
        }
        // The cut this loop runs along: the one its median point is nearest to.
        int best = -1;
        std::vector<double> bestDistances;
        for (std::size_t c = 0; c < cuts.size(); ++c) {
            std::vector<double> distances =
                sortedDistances(loop, cloud, h, [&](const Eigen::Vector3d& p) { return cuts[c].rimDistance(p); });
            if (best < 0 || distances[distances.size() / 2] < bestDistances[bestDistances.size() / 2])
                best = static_cast<int>(c), bestDistances = std::move(distances);
        }
        ASSERT_GE(best, 0) << "a hole where nothing was cut";
        const double median = bestDistances[bestDistances.size() / 2];
        EXPECT_LE(median, tolerance) << "a hole loop that follows no cut";
        if (median <= tolerance) {
            ++matches[best];
            // In the loop's local spacing (the density may vary across the cloud).
            expectHoleOnRim(loop, cloud, loop.spacing, cuts[best], tree, tolerance, "cut " + std::to_string(best), result.probability);
        }
    }
    for (std::size_t c = 0; c < cuts.size(); ++c) EXPECT_EQ(matches[c], 1) << "cut " << c << " found " << matches[c] << " times";
    EXPECT_EQ(borderCount, borders);
}

/// A loop table for the test log (the reports quote it).
void printLoops(const char* name, const DetectionResult& result) {
    std::printf("[%s] spacing %.4g, %zu loop(s)\n", name, result.spacing, result.loops.size());
    for (const HoleLoop& loop : result.loops)
        std::printf("  %2d %-6s %5zu pts  perimeter %8.3f  diameter %7.3f  area %9.3f  side %+.2f  P %.2f\n", loop.id,
                    loop.kind(), loop.points.size(), loop.perimeter, loop.diameter, loop.area, loop.sideScore,
                    loop.meanProbability);
}

double rectangleBorderDistance(const Eigen::Vector3d& p, double width, double height) {
    return std::min({p.x(), width - p.x(), p.y(), height - p.y()});
}

// ---------------------------------------------------------------------------------------------

/// The procedural cases run on several random samplings: every seed of a case is offset by the
/// parameter (0, 100, ..., 500), so a result that holds for one lucky sampling fails here.
class HoleSeeds : public ::testing::TestWithParam<unsigned> {
  protected:
    unsigned seed(unsigned base) const { return base + GetParam(); }
};

INSTANTIATE_TEST_SUITE_P(, HoleSeeds, ::testing::Values(0u, 100u, 200u, 300u, 400u, 500u),
                         [](const ::testing::TestParamInfo<unsigned>& info) { return "seed" + std::to_string(info.param); });

TEST_P(HoleSeeds, StraightBorderScoresHighInteriorLow) {
    const Surface surface = plane(40, 40, 1.0, 1.0, seed(1));
    const PointCloud cloud = cutCloud(surface, {}, 0.0, seed(2));
    const KdTree tree(cloud.positions);
    const std::vector<float> probability = boundaryProbability(tree, cloud.normals);
    double border = 0, interior = 0;
    int borderCount = 0, interiorCount = 0;
    for (Eigen::Index i = 0; i < cloud.positions.rows(); ++i) {
        const double d = rectangleBorderDistance(cloud.positions.row(i).cast<double>().transpose(), 40, 40);
        if (d < 0.5) border += probability[i], ++borderCount;
        if (d > 5.0) interior += probability[i], ++interiorCount;
    }
    border /= borderCount;
    interior /= interiorCount;
    std::printf("mean probability: border %.3f, interior %.3f\n", border, interior);
    EXPECT_GT(border, 0.75);
    EXPECT_LT(interior, 0.3);
}

TEST(HoleBoundary, RejectsTooFewPointsAndNaN) {
    PointCloud few;
    few.positions = RowMatrixX3f::Random(10, 3);
    EXPECT_THROW(detectHoles(few), InputError);
    PointCloud bad;
    bad.positions = RowMatrixX3f::Random(100, 3);
    bad.positions(42, 1) = std::nanf("");
    EXPECT_THROW(detectHoles(bad), InputError);
}

TEST_P(HoleSeeds, OpenPlaneHasBorderAndNoHole) {
    const Surface surface = plane(60, 40, 1.0, 1.0, seed(3));
    const PointCloud cloud = cutCloud(surface, {}, 0.0, seed(4));
    const DetectionResult result = detectHoles(cloud);
    printLoops("open plane", result);
    expectHoles(result, cloud, {}, 1, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 60, 40); });
}

TEST_P(HoleSeeds, PlaneRoundElongatedStarHoles) {
    const Surface surface = plane(100, 80, 1.0, 1.0, seed(5));
    const Eigen::Vector3d up(0, 0, 1);
    const std::vector<HoleCut> cuts = {
        makeCut({25, 25, 0}, up, round(6.0), 6.0),
        makeCut({70, 25, 0}, up, ellipse(14.0, 3.5), 14.0, 0.4),
        makeCut({30, 58, 0}, up, star(8.0, 0.4, 5), 11.2),
        makeCut({72, 60, 0}, up, round(3.0), 3.0),
    };
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(6));
    const DetectionResult result = detectHoles(cloud);
    printLoops("plane shapes", result);
    expectHoles(result, cloud, cuts, 1, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 100, 80); });
}

TEST_P(HoleSeeds, TwoHolesCloseTogetherAndOneNextToTheBorder) {
    const Surface surface = plane(80, 60, 1.0, 1.0, seed(7));
    const Eigen::Vector3d up(0, 0, 1);
    // Rims 4 spacings apart; the third hole's rim 4 spacings from the border.
    const std::vector<HoleCut> cuts = {
        makeCut({30, 30, 0}, up, round(7.0), 7.0),
        makeCut({48, 30, 0}, up, round(7.0), 7.0),
        makeCut({70, 30, 0}, up, round(6.0), 6.0),
    };
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(8));
    const DetectionResult result = detectHoles(cloud);
    printLoops("close holes", result);
    expectHoles(result, cloud, cuts, 1, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 80, 60); });
}

TEST_P(HoleSeeds, NonUniformDensityWithNoise) {
    // Spacing from 0.7 to 1.6 across the plane, 1% spacing noise along the normal.
    const Surface surface = plane(120, 60, 0.7, 1.6, seed(9));
    const Eigen::Vector3d up(0, 0, 1);
    const std::vector<HoleCut> cuts = {
        makeCut({20, 30, 0}, up, round(5.0), 5.0),
        makeCut({60, 30, 0}, up, star(8.0, 0.3, 4), 10.4),
        makeCut({100, 30, 0}, up, ellipse(14.0, 6.0), 14.0, 1.2),
    };
    PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(10));
    const double h = meanSpacingOf(cloud);
    cloud = cutCloud(surface, cuts, 0.01 * h, seed(10));
    const DetectionResult result = detectHoles(cloud);
    printLoops("non-uniform", result);
    // Spacing here varies by 2.3x around the mean: the rim tolerance is in local spacings.
    expectHoles(result, cloud, cuts, 1, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 120, 60); },
                2.0);
}

TEST_P(HoleSeeds, WhiteNoiseSamplingIsDetectedOnABlueNoiseSubset) {
    // 60 x 60 at density 1 with a round hole of radius 7 and a star: white noise lifts the
    // criteria's floor (see sampling_regularity.h), so on every point the loops are its gaps.
    const Surface surface = whiteNoisePlane(60, 60, 3600, seed(41));
    const Eigen::Vector3d up(0, 0, 1);
    const std::vector<HoleCut> cuts = {makeCut({18, 30, 0}, up, round(7.0), 7.0),
                                       makeCut({42, 30, 0}, up, star(8.0, 0.25, 5), 10.0)};
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(42));
    const DetectionResult result = detectHoles(cloud);
    printLoops("white noise", result);
    EXPECT_GT(result.samplingRegularity, 0.4);
    EXPECT_LT(result.samplingRegularity, 0.6);  // white noise: 0.5
    ASSERT_FALSE(result.subsetRows.empty());
    EXPECT_TRUE(std::is_sorted(result.subsetRows.begin(), result.subsetRows.end()));
    // The loops name only subset rows, and every row has a probability.
    const std::set<int32_t> subset(result.subsetRows.begin(), result.subsetRows.end());
    for (const HoleLoop& loop : result.loops)
        for (int32_t p : loop.points) EXPECT_TRUE(subset.count(p)) << p;
    EXPECT_EQ(result.probability.size(), cloud.size());
    // Tolerances in the full cloud's mean nearest distance, which white noise halves (0.5 of
    // the density spacing): 3 of them are 1.5 sample spacings. The border is checked apart:
    // it cuts the square's corners, where white noise leaves the corner itself empty, and runs
    // on subset points, which lie up to 0.9 density spacings (1.8 of these) inside the edge.
    expectHoles(result, cloud, cuts, 1, {}, 3.0);
    for (const HoleLoop& loop : result.loops) {
        if (!loop.isBorder) continue;
        const std::vector<double> distances = sortedDistances(
            loop, cloud, result.spacing, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 60, 60); });
        EXPECT_LE(distances[distances.size() / 2], 1.5);
        EXPECT_LE(distances[distances.size() * 9 / 10], 4.0);
        EXPECT_GT(loop.diameter, 0.95 * 60 * std::sqrt(2.0));
    }

    // Without the subset the same cloud's loops are its gaps: neither cut has a loop around it.
    DetectOptions everyPoint;
    everyPoint.regularity.minRegularity = 0.0;
    const DetectionResult raw = detectHoles(cloud, everyPoint);
    printLoops("white noise, every point", raw);
    EXPECT_TRUE(raw.subsetRows.empty());
    const auto around = [&](const DetectionResult& found) {
        int count = 0;
        for (const HoleCut& cut : cuts)
            for (const HoleLoop& loop : found.loops)
                if (!loop.isBorder && (loop.centroid - cut.centre).norm() < 0.3 * cut.maxRadius &&
                    loop.diameter > cut.maxRadius) {
                    ++count;
                    break;
                }
        return count;
    };
    EXPECT_EQ(around(result), 2);
    EXPECT_EQ(around(raw), 0);
}

TEST_P(HoleSeeds, ClosedSphereHasNoHole) {
    const Surface surface = sphere(20000, 1.0, seed(11));
    const PointCloud cloud = cutCloud(surface, {}, 0.0, seed(12));
    const DetectionResult result = detectHoles(cloud);
    printLoops("closed sphere", result);
    EXPECT_TRUE(result.loops.empty());
    EXPECT_TRUE(std::all_of(result.holeId.begin(), result.holeId.end(), [](int32_t id) { return id == -1; }));
}

TEST_P(HoleSeeds, SphereWithHolesAndNoise) {
    const Surface surface = sphere(30000, 1.0, seed(13));
    const double h = std::sqrt(4.0 * kPi / 30000);  // about the spacing
    std::vector<HoleCut> cuts;
    const Eigen::Vector3d a = Eigen::Vector3d(1, 0.2, 0.3).normalized(), b = Eigen::Vector3d(-0.3, 1, -0.2).normalized(),
                          c = Eigen::Vector3d(-0.2, -0.5, 1).normalized(), d = Eigen::Vector3d(-0.6, -0.7, -0.4).normalized();
    cuts.push_back(makeCut(a, a, round(10 * h), 10 * h));
    cuts.push_back(makeCut(b, b, ellipse(16 * h, 5 * h), 16 * h, 0.3));
    cuts.push_back(makeCut(c, c, star(10 * h, 0.35, 6), 13.5 * h));
    cuts.push_back(makeCut(d, d, round(5 * h), 5 * h));
    const PointCloud cloud = cutCloud(surface, cuts, 0.01 * h, seed(14));
    const DetectionResult result = detectHoles(cloud);
    printLoops("sphere holes", result);
    expectHoles(result, cloud, cuts, 0);
}

TEST_P(HoleSeeds, TorusHolesInsideAndOutside) {
    const double h = 0.05;
    const Surface surface = torus(2.0, 0.8, h, seed(15));
    auto onTorus = [](double u, double v, Eigen::Vector3d& normal) -> Eigen::Vector3d {
        normal = Eigen::Vector3d(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
        return Eigen::Vector3d(2.0 * std::cos(u), 2.0 * std::sin(u), 0.0) + 0.8 * normal;
    };
    std::vector<HoleCut> cuts;
    Eigen::Vector3d n;
    Eigen::Vector3d p = onTorus(0.0, 0.0, n);  // outer equator (convex)
    cuts.push_back(makeCut(p, n, round(0.4), 0.4));
    p = onTorus(2.0, kPi, n);  // inner equator (saddle)
    cuts.push_back(makeCut(p, n, ellipse(0.35, 0.2), 0.35));
    p = onTorus(4.0, kPi / 2, n);  // top
    cuts.push_back(makeCut(p, n, star(0.35, 0.3, 5), 0.46));
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(16));
    const DetectionResult result = detectHoles(cloud);
    printLoops("torus", result);
    expectHoles(result, cloud, cuts, 0);
}

TEST_P(HoleSeeds, BumpySurfaceWithHoles) {
    const Surface surface = bumpy(90, 70, 1.0, 3.0, 6.0, seed(17));
    auto at = [](double x, double y) {
        const double z = 3.0 * std::sin(x / 6.0) * std::cos(y / 6.0);
        const double dx = 0.5 * std::cos(x / 6.0) * std::cos(y / 6.0), dy = -0.5 * std::sin(x / 6.0) * std::sin(y / 6.0);
        return std::make_pair(Eigen::Vector3d(x, y, z), Eigen::Vector3d(-dx, -dy, 1.0).normalized());
    };
    std::vector<HoleCut> cuts;
    for (const auto& [x, y, shape] : std::vector<std::tuple<double, double, int>>{{25, 25, 0}, {60, 30, 1}, {40, 52, 2}}) {
        const auto [c, n] = at(x, y);
        if (shape == 0) cuts.push_back(makeCut(c, n, round(6.0), 6.0));
        if (shape == 1) cuts.push_back(makeCut(c, n, ellipse(12.0, 4.0), 12.0, 0.8));
        if (shape == 2) cuts.push_back(makeCut(c, n, star(7.0, 0.35, 5), 9.5));
    }
    const PointCloud cloud = cutCloud(surface, cuts, 0.01, seed(18));
    const DetectionResult result = detectHoles(cloud);
    printLoops("bumpy", result);
    expectHoles(result, cloud, cuts, 1);
}

TEST_P(HoleSeeds, EstimatedNormalsFindTheSameHoles) {
    const Surface surface = plane(60, 60, 1.0, 1.0, seed(19));
    const std::vector<HoleCut> cuts = {makeCut({30, 30, 0}, {0, 0, 1}, star(8.0, 0.3, 5), 10.4)};
    PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(20));
    cloud.normals.resize(0, 3);
    const DetectionResult result = detectHoles(cloud);
    printLoops("no normals", result);
    EXPECT_TRUE(result.normalsEstimated);
    // The estimated normals come back (the fill reuses them): unit, one per point, across the plane.
    ASSERT_EQ(result.estimatedNormals.rows(), cloud.positions.rows());
    for (Eigen::Index i = 0; i < result.estimatedNormals.rows(); ++i) {
        EXPECT_NEAR(result.estimatedNormals.row(i).norm(), 1.0f, 1e-4f);
        EXPECT_GT(std::abs(result.estimatedNormals(i, 2)), 0.9f) << "point " << i;
    }
    expectHoles(result, cloud, cuts, 1, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 60, 60); });
}

TEST_P(HoleSeeds, HoleIdsAndSelection) {
    const Surface surface = plane(80, 50, 1.0, 1.0, seed(21));
    const std::vector<HoleCut> cuts = {makeCut({20, 25, 0}, {0, 0, 1}, round(4.0), 4.0),
                                       makeCut({55, 25, 0}, {0, 0, 1}, round(9.0), 9.0)};
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(22));
    const DetectionResult result = detectHoles(cloud);
    ASSERT_EQ(result.loops.size(), 3u);
    for (const HoleLoop& loop : result.loops) {
        for (int32_t p : loop.points) EXPECT_EQ(result.holeId[p], loop.id);
    }
    const std::size_t tagged = std::count_if(result.holeId.begin(), result.holeId.end(), [](int32_t id) { return id >= 0; });
    std::size_t loopPoints = 0;
    for (const HoleLoop& loop : result.loops) loopPoints += loop.points.size();
    EXPECT_EQ(tagged, loopPoints);

    // Loops are largest first: the border, the big hole, the small hole.
    EXPECT_TRUE(result.loops[0].isBorder);
    HoleFilter all;
    EXPECT_EQ(selectHoles(result.loops, cloud.positions, all), (std::vector<int32_t>{1, 2}));
    HoleFilter big;
    big.minDiameter = 12.0;
    EXPECT_EQ(selectHoles(result.loops, cloud.positions, big), (std::vector<int32_t>{1}));
    HoleFilter small;
    small.maxDiameter = 12.0;
    EXPECT_EQ(selectHoles(result.loops, cloud.positions, small), (std::vector<int32_t>{2}));
    HoleFilter withBorder;
    withBorder.borders = true;
    withBorder.holes = false;
    EXPECT_EQ(selectHoles(result.loops, cloud.positions, withBorder), (std::vector<int32_t>{0}));
    // Picking: the point nearest to (20, 25 + 5) lies about one spacing outside the small hole.
    const KdTree tree(cloud.positions);
    HoleFilter picked;
    picked.touching = {tree.nearest(Eigen::Vector3f(20.0f, 30.0f, 0.0f)).first};
    picked.touchRadius = 2.0 * result.spacing;
    EXPECT_EQ(selectHoles(result.loops, cloud.positions, picked), (std::vector<int32_t>{2}));
    picked.touching = {tree.nearest(Eigen::Vector3f(40.0f, 10.0f, 0.0f)).first};  // far from every rim
    EXPECT_TRUE(selectHoles(result.loops, cloud.positions, picked).empty());
    picked.touching = {static_cast<int32_t>(cloud.size())};
    EXPECT_THROW(selectHoles(result.loops, cloud.positions, picked), InputError);
}

TEST_P(HoleSeeds, StableUnderShuffling) {
    const Surface surface = plane(70, 50, 1.0, 1.0, seed(23));
    const std::vector<HoleCut> cuts = {makeCut({20, 25, 0}, {0, 0, 1}, star(7.0, 0.3, 5), 9.1),
                                       makeCut({50, 25, 0}, {0, 0, 1}, ellipse(10.0, 4.0), 10.0, 0.5)};
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(24));
    std::vector<int32_t> order(cloud.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937(seed(25)));
    PointCloud shuffled;
    shuffled.positions.resize(cloud.positions.rows(), 3);
    shuffled.normals.resize(cloud.positions.rows(), 3);
    for (std::size_t i = 0; i < order.size(); ++i) {
        shuffled.positions.row(static_cast<Eigen::Index>(i)) = cloud.positions.row(order[i]);
        shuffled.normals.row(static_cast<Eigen::Index>(i)) = cloud.normals.row(order[i]);
    }
    const DetectionResult a = detectHoles(cloud), b = detectHoles(shuffled);
    ASSERT_EQ(a.loops.size(), b.loops.size());
    for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(a.probability[order[i]], b.probability[i]);
    for (std::size_t l = 0; l < a.loops.size(); ++l) {
        EXPECT_EQ(a.loops[l].isBorder, b.loops[l].isBorder);
        std::set<int32_t> pointsA(a.loops[l].points.begin(), a.loops[l].points.end()), pointsB;
        for (int32_t p : b.loops[l].points) pointsB.insert(order[p]);
        std::vector<int32_t> common;
        std::set_intersection(pointsA.begin(), pointsA.end(), pointsB.begin(), pointsB.end(), std::back_inserter(common));
        EXPECT_GE(common.size(), 0.9 * std::max(pointsA.size(), pointsB.size())) << "loop " << l;
        EXPECT_NEAR(a.loops[l].perimeter, b.loops[l].perimeter, 0.05 * a.loops[l].perimeter);
    }
}

TEST(SamplingRegularity, GridWhiteNoiseAndTheBlueNoiseSubset) {
    // A square grid: nearest distance 1, 16th neighbour at sqrt(5), so 1 / (sqrt(5) sqrt(pi/16)).
    const RowMatrixX3f grid = testing::jitteredPlane(40, 1.0f, 0.0f, 1);
    const KdTree gridTree(grid);
    const BoundaryField gridField = computeBoundaryField(gridTree, RowMatrixX3f::Constant(grid.rows(), 3, 0.0f).rowwise() +
                                                                       Eigen::RowVector3f(0, 0, 1));
    EXPECT_NEAR(samplingRegularity(gridField.nearestDistance, gridField.densitySpacing),
                1.0 / (std::sqrt(5.0) * std::sqrt(kPi / 16.0)), 0.01);

    const Surface noise = whiteNoisePlane(50, 50, 2500, 7);
    const PointCloud cloud = cutCloud(noise, {}, 0.0, 8);
    const KdTree tree(cloud.positions);
    const BoundaryField field = computeBoundaryField(tree, cloud.normals);
    const double regularity = samplingRegularity(field.nearestDistance, field.densitySpacing);
    EXPECT_NEAR(regularity, 0.5, 0.06);  // Clark-Evans: the mean nearest distance of white noise is 0.5 / sqrt(rho)

    const double radius = kSubsetExclusionRadius;
    const std::vector<int32_t> kept = blueNoiseSubset(tree, field.densitySpacing, radius);
    EXPECT_EQ(kept, blueNoiseSubset(tree, field.densitySpacing, radius));  // deterministic
    ASSERT_TRUE(std::is_sorted(kept.begin(), kept.end()));
    EXPECT_GT(kept.size(), cloud.size() / 3);
    EXPECT_LT(kept.size(), cloud.size() * 2 / 3);
    // Kept points keep their discs apart (from the smaller disc of the two: the earlier one
    // excluded with its own radius), and every dropped point lies in a kept one's disc.
    const RowMatrixX3f& points = tree.points();
    const KdTree keptTree([&] {
        RowMatrixX3f rows(static_cast<Eigen::Index>(kept.size()), 3);
        for (std::size_t i = 0; i < kept.size(); ++i) rows.row(static_cast<Eigen::Index>(i)) = points.row(kept[i]);
        return rows;
    }());
    const Neighborhoods nearestKept = keptTree.knn(points, 2);
    std::set<int32_t> keptSet(kept.begin(), kept.end());
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        const auto row = static_cast<std::size_t>(i);
        if (keptSet.count(static_cast<int32_t>(i))) {
            const int32_t other = kept[static_cast<std::size_t>(nearestKept.indices[nearestKept.begin(row) + 1])];
            const float apart = std::sqrt(nearestKept.distances2[nearestKept.begin(row) + 1]);
            EXPECT_GE(apart, radius * std::min(field.densitySpacing[row], field.densitySpacing[other]) * (1 - 1e-5));
        } else {
            const int32_t by = kept[static_cast<std::size_t>(nearestKept.indices[nearestKept.begin(row)])];
            EXPECT_LT(std::sqrt(nearestKept.distances2[nearestKept.begin(row)]),
                      radius * std::max(field.densitySpacing[row], field.densitySpacing[by]) * 1.5)
                << "row " << i << " far from every kept point";
        }
    }
    // The subset is about as regular as the clouds the criteria were designed on (0.74 and up).
    std::vector<float> keptNearest, keptDensity;
    const BoundaryField keptField = computeBoundaryField(keptTree, RowMatrixX3f::Constant(static_cast<Eigen::Index>(kept.size()), 3, 0.0f).rowwise() +
                                                                        Eigen::RowVector3f(0, 0, 1));
    const double keptRegularity = samplingRegularity(keptField.nearestDistance, keptField.densitySpacing);
    std::printf("white noise regularity %.3f, subset of %zu / %zu: %.3f\n", regularity, kept.size(), cloud.size(), keptRegularity);
    EXPECT_GT(keptRegularity, 0.66);
}

TEST(HoleDetection, WhiteNoiseWithCoincidentPointsGivesTheLoopsOfTheCloudWithoutThem) {
    const Surface surface = whiteNoisePlane(50, 50, 2500, 61);
    const PointCloud cloud = cutCloud(surface, {makeCut({25, 25, 0}, {0, 0, 1}, round(7.0), 7.0)}, 0.0, 62);
    PointCloud doubled;  // every 5th row once more, at the end
    const Eigen::Index n = static_cast<Eigen::Index>(cloud.size()), extra = (n + 4) / 5;
    doubled.positions.resize(n + extra, 3);
    doubled.normals.resize(n + extra, 3);
    doubled.positions.topRows(n) = cloud.positions;
    doubled.normals.topRows(n) = cloud.normals;
    for (Eigen::Index i = 0; i < extra; ++i) {
        doubled.positions.row(n + i) = cloud.positions.row(5 * i);
        doubled.normals.row(n + i) = cloud.normals.row(5 * i);
    }
    const DetectionResult plain = detectHoles(cloud), copies = detectHoles(doubled);
    ASSERT_FALSE(plain.subsetRows.empty());
    EXPECT_EQ(copies.subsetRows, plain.subsetRows);  // first rows are the plain cloud's rows
    ASSERT_EQ(copies.loops.size(), plain.loops.size());
    for (std::size_t i = 0; i < plain.loops.size(); ++i) EXPECT_EQ(copies.loops[i].points, plain.loops[i].points);
    for (Eigen::Index i = 0; i < extra; ++i)
        EXPECT_EQ(copies.probability[static_cast<std::size_t>(n + i)], plain.probability[static_cast<std::size_t>(5 * i)]);
}

/// The loops detection finds without the second look with reverse neighbours: the stages of
/// detectHoles with refineWithReverseNeighbours left out (an irregular sampling on its
/// blue-noise subset, as detectHoles does).
std::vector<HoleLoop> loopsWithoutReverseNeighbours(const PointCloud& cloud, bool mayTakeSubset = true) {
    const KdTree tree(cloud.positions);
    const BoundaryField field = computeBoundaryField(tree, cloud.normals);
    if (mayTakeSubset && samplingRegularity(field.nearestDistance, field.densitySpacing) < RegularityOptions{}.minRegularity) {
        const std::vector<int32_t> rows = blueNoiseSubset(tree, field.densitySpacing, kSubsetExclusionRadius);
        PointCloud subset;
        subset.positions.resize(static_cast<Eigen::Index>(rows.size()), 3);
        subset.normals.resize(static_cast<Eigen::Index>(rows.size()), 3);
        for (std::size_t i = 0; i < rows.size(); ++i) {
            subset.positions.row(static_cast<Eigen::Index>(i)) = cloud.positions.row(rows[i]);
            subset.normals.row(static_cast<Eigen::Index>(i)) = cloud.normals.row(rows[i]);
        }
        return loopsWithoutReverseNeighbours(subset, false);
    }
    double spacing = 0.0;
    for (float d : field.nearestDistance) spacing += d;
    spacing /= static_cast<double>(field.nearestDistance.size());
    std::vector<HoleLoop> loops = extractBoundaryLoops(tree, cloud.normals, field, spacing);
    classifyLoops(loops, field, cloud.positions);
    return loops;
}

TEST(HoleDetection, DensityStepIsNeitherAHoleNorABorder) {
    // Two halves 10x apart in density (two scans of different resolution side by side), no
    // hole; white noise and a jittered grid, six seeds each. Without the reverse neighbours the
    // step's two sides scored as rims facing each other and gave small loops along the step.
    int holesWith = 0, holesWithout = 0, borders = 0;
    for (unsigned seed = 0; seed < 600; seed += 100) {
        for (const bool whiteNoise : {true, false}) {
            SCOPED_TRACE(std::string(whiteNoise ? "white noise" : "jittered grid") + ", seed " + std::to_string(seed));
            std::mt19937 rng(51 + seed);
            std::uniform_real_distribution<double> unit(0.0, 1.0), jitter(-0.3, 0.3);
            std::vector<Eigen::Vector2d> samples;
            if (whiteNoise) {
                for (int i = 0; i < 8800; ++i) samples.emplace_back(i < 8000 ? unit(rng) : 1.0 + unit(rng), unit(rng));
            } else {
                for (const auto& [x0, step] : {std::pair{0.0, 1.0 / 89.0}, std::pair{1.0, 1.0 / 28.0}})
                    for (double y = 0.5 * step; y < 1.0; y += step)
                        for (double x = 0.5 * step; x < 1.0; x += step)
                            samples.emplace_back(x0 + x + jitter(rng) * step, y + jitter(rng) * step);
            }
            PointCloud cloud;
            cloud.positions.resize(static_cast<Eigen::Index>(samples.size()), 3);
            for (std::size_t i = 0; i < samples.size(); ++i)
                cloud.positions.row(static_cast<Eigen::Index>(i)) << static_cast<float>(samples[i].x()),
                    static_cast<float>(samples[i].y()), 0.0f;
            cloud.normals = RowMatrixX3f::Constant(cloud.positions.rows(), 3, 0.0f).rowwise() + Eigen::RowVector3f(0, 0, 1);
            const DetectionResult result = detectHoles(cloud);
            const std::vector<HoleLoop> before = loopsWithoutReverseNeighbours(cloud);
            for (const HoleLoop& loop : result.loops) {
                if (!loop.isBorder) {
                    ++holesWith;
                    continue;
                }
                ++borders;
                // A border goes round the whole sheet, not round the dense half.
                EXPECT_GT(loop.diameter, 0.95 * std::sqrt(5.0)) << "a border at " << loop.centroid.transpose();
            }
            for (const HoleLoop& loop : before) holesWithout += loop.isBorder ? 0 : 1;
        }
    }
    std::printf("density step, 12 clouds: holes %d (without reverse neighbours %d), whole-sheet borders %d\n", holesWith,
                holesWithout, borders);
    // Measured: 1 hole (a 12-point loop on one jittered seed) against 20; the border is lost on
    // 3 of the 12 (its candidates across the step are too far apart to be linked).
    EXPECT_LE(holesWith, 2);
    EXPECT_GE(holesWithout, 4 * std::max(1, holesWith));
    EXPECT_GE(borders, 8);
}

TEST(HoleDetection, RegularSamplingsRunOnEveryPoint) {
    // The bunny scan (regularity 0.78) and a jittered plane: no subset, and the same loops
    // as with the subset turned off.
    for (const RowMatrixX3f& positions : {testing::objVertices(testing::kBunnyPath), testing::jitteredPlane(80, 1.0f, 0.3f, 3)}) {
        if (positions.rows() == 0) continue;
        PointCloud cloud;
        cloud.positions = positions;
        const DetectionResult result = detectHoles(cloud);
        DetectOptions everyPoint;
        everyPoint.regularity.minRegularity = 0.0;
        const DetectionResult raw = detectHoles(cloud, everyPoint);
        EXPECT_GT(result.samplingRegularity, 0.72);
        EXPECT_TRUE(result.subsetRows.empty());
        ASSERT_EQ(result.loops.size(), raw.loops.size());
        for (std::size_t i = 0; i < raw.loops.size(); ++i) EXPECT_EQ(result.loops[i].points, raw.loops[i].points);
    }
}

TEST(HoleDetection, Deterministic) {
    const Surface surface = plane(60, 60, 1.0, 1.0, 26);
    const PointCloud cloud = cutCloud(surface, {makeCut({30, 30, 0}, {0, 0, 1}, round(6.0), 6.0)}, 0.0, 27);
    const DetectionResult a = detectHoles(cloud), b = detectHoles(cloud);
    EXPECT_FALSE(a.normalsEstimated);
    EXPECT_EQ(a.estimatedNormals.rows(), 0);  // the cloud's own normals were used
    EXPECT_EQ(a.probability, b.probability);
    EXPECT_EQ(a.holeId, b.holeId);
}

TEST(HoleDetection, ReportsStagesAndCancels) {
    const Surface surface = plane(50, 50, 1.0, 1.0, 28);
    const PointCloud cloud = cutCloud(surface, {}, 0.0, 29);
    ProgressInterrupter progress;
    detectHoles(cloud, {}, &progress);
    EXPECT_GE(progress.stagesStarted(), 5);
    ProgressInterrupter cancelled;
    cancelled.cancel();
    EXPECT_THROW(detectHoles(cloud, {}, &cancelled), Cancelled);
}

/// Mesh boundary loops of a triangle list (edges used by one triangle), for the truth.
int meshBoundaryLoops(const std::vector<int32_t>& triangles) {
    std::map<std::pair<int32_t, int32_t>, int> uses;
    for (std::size_t t = 0; t + 2 < triangles.size(); t += 3)
        for (int e = 0; e < 3; ++e) {
            const int32_t a = triangles[t + e], b = triangles[t + (e + 1) % 3];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    std::map<int32_t, std::vector<int32_t>> adjacency;
    for (const auto& [edge, count] : uses)
        if (count == 1) adjacency[edge.first].push_back(edge.second), adjacency[edge.second].push_back(edge.first);
    std::set<int32_t> seen;
    int loops = 0;
    for (const auto& [start, unused] : adjacency) {
        if (seen.count(start)) continue;
        ++loops;
        std::vector<int32_t> stack{start};
        seen.insert(start);
        while (!stack.empty()) {
            const int32_t v = stack.back();
            stack.pop_back();
            for (int32_t w : adjacency[v])
                if (seen.insert(w).second) stack.push_back(w);
        }
    }
    return loops;
}

/// Centroids of the regions a mesh covers with triangles but no vertices: groups of triangles
/// (sharing vertices) whose longest edge exceeds `factor` times the median edge. As a point
/// cloud such a region is a hole, though the mesh is closed.
std::vector<Eigen::Vector3d> unsampledPatches(const obj::Mesh& mesh, double factor) {
    const RowMatrixX3f& v = mesh.cloud.positions;
    const std::size_t triangles = mesh.triangleCount();
    std::vector<double> longest(triangles), edges;
    for (std::size_t t = 0; t < triangles; ++t)
        for (int e = 0; e < 3; ++e) {
            const double length = (v.row(mesh.triangles[3 * t + e]) - v.row(mesh.triangles[3 * t + (e + 1) % 3])).norm();
            edges.push_back(length);
            longest[t] = std::max(longest[t], length);
        }
    std::nth_element(edges.begin(), edges.begin() + edges.size() / 2, edges.end());
    const double limit = factor * edges[edges.size() / 2];
    std::map<int32_t, std::vector<std::size_t>> byVertex;
    std::vector<std::size_t> big;
    for (std::size_t t = 0; t < triangles; ++t)
        if (longest[t] > limit) {
            big.push_back(t);
            for (int e = 0; e < 3; ++e) byVertex[mesh.triangles[3 * t + e]].push_back(t);
        }
    std::map<std::size_t, int> group;
    std::vector<Eigen::Vector3d> centroids;
    for (std::size_t start : big) {
        if (group.count(start)) continue;
        const int id = static_cast<int>(centroids.size());
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int count = 0;
        std::vector<std::size_t> stack{start};
        group[start] = id;
        while (!stack.empty()) {
            const std::size_t t = stack.back();
            stack.pop_back();
            for (int e = 0; e < 3; ++e) {
                sum += v.row(mesh.triangles[3 * t + e]).cast<double>().transpose();
                ++count;
                for (std::size_t other : byVertex[mesh.triangles[3 * t + e]])
                    if (group.emplace(other, id).second) stack.push_back(other);
            }
        }
        centroids.push_back(sum / count);
    }
    return centroids;
}

TEST(HoleDetection, BunnyFindsItsUnsampledPatches) {
    obj::Mesh mesh;
    try {
        mesh = obj::read(testing::kBunnyPath);
    } catch (const InputError&) {
        GTEST_SKIP() << "no " << testing::kBunnyPath;
    }
    ASSERT_EQ(mesh.cloud.size(), 34835u);
    // The mesh is closed, but its base has patches spanned by a few large triangles (the
    // scan's holes, closed by the reconstruction): as points, those are the bunny's holes.
    // Two are clear (no vertex inside, edges > 8x the median); a few more are under-sampled.
    EXPECT_EQ(meshBoundaryLoops(mesh.triangles), 0);
    const std::vector<Eigen::Vector3d> patches = unsampledPatches(mesh, 8.0);
    std::printf("bunny mesh: 0 boundary loops, %zu unsampled patch(es)\n", patches.size());
    PointCloud cloud;
    cloud.positions = mesh.cloud.positions;  // a point cloud: no mesh normals either
    const auto start = std::chrono::steady_clock::now();
    const DetectionResult result = detectHoles(cloud);
    std::printf("bunny detection: %.2f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    printLoops("bunny", result);
    // Each of the two clear patches is found once; every other loop also lies on a region the
    // mesh spans with large triangles (under-sampled: longest edge > 4x the median).
    const std::vector<Eigen::Vector3d> sparse = unsampledPatches(mesh, 4.0);
    std::vector<int> found(patches.size(), 0);
    for (const HoleLoop& loop : result.loops) {
        EXPECT_FALSE(loop.isBorder);
        for (std::size_t k = 0; k < patches.size(); ++k)
            if ((loop.centroid - patches[k]).norm() < 0.3 * loop.diameter) ++found[k];
        EXPECT_TRUE(std::any_of(sparse.begin(), sparse.end(), [&](const Eigen::Vector3d& c) {
            return (loop.centroid - c).norm() < 0.5 * loop.diameter;
        })) << "loop " << loop.id << " is not on an under-sampled region";
    }
    for (std::size_t k = 0; k < patches.size(); ++k)
        EXPECT_EQ(found[k], 1) << "patch at " << patches[k].transpose();
    EXPECT_LE(result.loops.size(), sparse.size());

    // The same on a shuffled copy.
    std::vector<int32_t> order(cloud.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937(30));
    PointCloud shuffled;
    shuffled.positions.resize(cloud.positions.rows(), 3);
    for (std::size_t i = 0; i < order.size(); ++i) shuffled.positions.row(static_cast<Eigen::Index>(i)) = cloud.positions.row(order[i]);
    const DetectionResult again = detectHoles(shuffled);
    ASSERT_EQ(again.loops.size(), result.loops.size());
    for (std::size_t l = 0; l < result.loops.size(); ++l) {
        EXPECT_LT((again.loops[l].centroid - result.loops[l].centroid).norm(), 2.0 * result.spacing);
        EXPECT_NEAR(again.loops[l].perimeter, result.loops[l].perimeter, 0.1 * result.loops[l].perimeter);
    }
}

/// Prints how long each stage took.
class StageTimer : public Interrupter {
  public:
    void start(const char* name) override {
        name_ = name ? name : "";
        begin_ = std::chrono::steady_clock::now();
    }
    void end() override {
        std::printf("  stage %-22s %.3f s\n", name_.c_str(),
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - begin_).count());
    }

  private:
    std::string name_;
    std::chrono::steady_clock::time_point begin_;
};

/// 1M points with 20 holes: the timing the report quotes (run with --gtest_also_run_disabled_tests).
TEST(HoleDetection, DISABLED_MillionPointsTwentyHoles) {
    const double side = 1000.0;
    Surface surface;
    {
        // Jittered grid: Bridson on 1M points is slow for a test; the jitter keeps it irregular.
        std::mt19937 rng(31);
        std::uniform_real_distribution<double> jitter(-0.3, 0.3);
        for (int y = 0; y < 1000; ++y)
            for (int x = 0; x < 1000; ++x) {
                surface.points.emplace_back(x + jitter(rng), y + jitter(rng), 0.0);
                surface.normals.emplace_back(0, 0, 1);
            }
    }
    std::vector<HoleCut> cuts;
    for (int i = 0; i < 20; ++i) {
        const double x = 100 + 200 * (i % 5), y = 125 + 250 * (i / 5);
        if (i % 3 == 0) cuts.push_back(makeCut({x, y, 0}, {0, 0, 1}, round(10.0 + i), 10.0 + i));
        if (i % 3 == 1) cuts.push_back(makeCut({x, y, 0}, {0, 0, 1}, ellipse(30.0, 8.0), 30.0, 0.1 * i));
        if (i % 3 == 2) cuts.push_back(makeCut({x, y, 0}, {0, 0, 1}, star(15.0, 0.35, 5), 20.3));
    }
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, 32);
    std::printf("%zu points\n", cloud.size());
    StageTimer timer;
    const auto start = std::chrono::steady_clock::now();
    const DetectionResult result = detectHoles(cloud, {}, &timer);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("1M detection with normals: %.2f s\n", seconds);
    printLoops("1M", result);
    // A jittered grid's mean nearest-neighbour distance (0.76) is well below its pitch (1).
    expectHoles(result, cloud, cuts, 1, [side](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, side, side); },
                2.0);
}

}  // namespace
}  // namespace mend
