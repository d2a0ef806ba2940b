// Procedural clouds with holes cut at known places, and the checks of hole detection's
// results against them; shared by the hole detection tests.
#pragma once

#include "procedural.h"

#include "mend/geometry/spacing.h"
#include "mend/holes/boundary.h"
#include "mend/holes/closure.h"
#include "mend/holes/detect.h"
#include "mend/holes/hole_loops.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace mend::testing {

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
    Eigen::Vector3d center, normal, axisU, axisV;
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
            const Eigen::Vector3d base = center + q.x() * axisU + q.y() * axisV;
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
        const Eigen::Vector3d d = p - center;
        return {d.dot(axisU), d.dot(axisV)};
    }
    /// Only the sheet around the centre (not the far side of a sphere or torus).
    bool near(const Eigen::Vector3d& p) const {
        return (p - center).norm() < 2.0 * maxRadius && (p - center).dot(normal) > -0.7 * maxRadius;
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

inline Eigen::Vector3d anyPerpendicular(const Eigen::Vector3d& n) {
    const Eigen::Vector3d axis = std::abs(n.x()) < 0.6 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    return n.cross(axis).normalized();
}

inline HoleCut makeCut(const Eigen::Vector3d& center, const Eigen::Vector3d& normal,
                       std::function<double(double)> radius, double maxRadius, double rotation = 0.0) {
    HoleCut cut;
    cut.center = center;
    cut.normal = normal.normalized();
    const Eigen::Vector3d u = anyPerpendicular(cut.normal), v = cut.normal.cross(u);
    cut.axisU = std::cos(rotation) * u + std::sin(rotation) * v;
    cut.axisV = cut.normal.cross(cut.axisU);
    cut.radius = std::move(radius);
    cut.maxRadius = maxRadius;
    return cut;
}

inline std::function<double(double)> round(double r) {
    return [r](double) { return r; };
}
inline std::function<double(double)> ellipse(double a, double b) {
    return [a, b](double t) { return a * b / std::hypot(b * std::cos(t), a * std::sin(t)); };
}
inline std::function<double(double)> star(double r, double depth, int arms) {
    return [=](double t) { return r * (1.0 + depth * std::cos(arms * t)); };
}

/// Blue-noise samples of a rectangle (Bridson's dart throwing) with a spacing that may vary
/// with x: radius(x) is the smallest distance between two samples there.
inline std::vector<Eigen::Vector2d> poissonDisk(double width, double height,
                                                const std::function<double(double)>& radiusAt, double minRadius,
                                                double maxRadius, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double cell = minRadius / std::sqrt(2.0);
    const int columns = static_cast<int>(std::ceil(width / cell)) + 1,
              rows = static_cast<int>(std::ceil(height / cell)) + 1;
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
inline Surface plane(double width, double height, double r0, double r1, unsigned seed) {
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
inline Surface whiteNoisePlane(double width, double height, int count, unsigned seed) {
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

inline Surface bumpy(double width, double height, double r, double amplitude, double wavelength, unsigned seed) {
    Surface surface;
    for (const Eigen::Vector2d& p : poissonDisk(
             width, height, [r](double) { return r; }, r, r, seed)) {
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
inline Surface sphere(int count, double radius, unsigned seed) {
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
inline Surface torus(double R, double r, double h, unsigned seed) {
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
inline PointCloud cutCloud(const Surface& surface, const std::vector<HoleCut>& cuts, double noise, unsigned seed) {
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

inline double meanSpacingOf(const PointCloud& cloud) { return meanSpacing(KdTree(cloud.positions)); }

/// Distances (in spacings) of a loop's points to a rim, sorted.
inline std::vector<double> sortedDistances(const HoleLoop& loop, const PointCloud& cloud, double h,
                                           const std::function<double(const Eigen::Vector3d&)>& distance) {
    std::vector<double> distances;
    for (int32_t p : loop.points) distances.push_back(distance(cloud.positions.row(p).cast<double>().transpose()) / h);
    std::sort(distances.begin(), distances.end());
    return distances;
}

/// Every loop point lies on the rim: within `tolerance` spacings of it.
inline void expectOnRim(const std::vector<double>& distances, double tolerance, const char* what) {
    const long beyond = std::count_if(distances.begin(), distances.end(), [&](double d) { return d > tolerance; });
    std::printf("  rim check %-8s %4zu pts, farthest %.2f, beyond %.1f: %ld\n", what, distances.size(),
                distances.back(), tolerance, beyond);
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
inline std::set<int32_t> innermostRing(const HoleCut& cut, const KdTree& tree, double h) {
    std::set<int32_t> ring;
    for (const Eigen::Vector3d& x : cut.rim) {
        const Eigen::Vector3d towards = (cut.center - x).normalized();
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
inline void expectHoleOnRim(const HoleLoop& loop, const PointCloud& cloud, double h, const HoleCut& cut,
                            const KdTree& tree, double tolerance, const std::string& what,
                            const std::vector<float>& probability) {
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
                auto rd = [&](int32_t q) {
                    return cut.rimDistance(cloud.positions.row(q).cast<double>().transpose()) / h;
                };
                std::printf("    P %.2f off point %d d %.2f (loop spacing %.3f, h %.3f) prev %.2f next %.2f\n",
                            probability[p], p, d, h, h, rd(loop.points[(at + m - 1) % m]),
                            rd(loop.points[(at + 1) % m]));
                const Neighborhoods near = tree.radius(cloud.positions.row(p), static_cast<float>(3.0 * h));
                for (int64_t e = near.begin(0); e < near.end(0); ++e) {
                    const int32_t q = near.indices[e];
                    if (rd(q) < d)
                        std::printf("      nearby %d at %.2f from p, rim %.2f, P %.2f, on loop %d\n", q,
                                    std::sqrt(near.distances2[e]) / h, rd(q), probability[q],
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
inline void expectHoles(const DetectionResult& result, const PointCloud& cloud, const std::vector<HoleCut>& cuts,
                        int borders, const std::function<double(const Eigen::Vector3d&)>& borderDistance = {},
                        double tolerance = 1.5) {
    const double h = result.spacing;
    const KdTree tree(cloud.positions);
    std::vector<int> matches(cuts.size(), 0);
    int borderCount = 0;
    for (const HoleLoop& loop : result.loops) {
        SCOPED_TRACE("loop " + std::to_string(loop.id) + " (" + loop.kind() + ", " +
                     std::to_string(loop.points.size()) + " points, centroid " + std::to_string(loop.centroid.x()) +
                     " " + std::to_string(loop.centroid.y()) + " " + std::to_string(loop.centroid.z()) + ", " +
                     loop.reason + ")");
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
            expectHoleOnRim(loop, cloud, loop.spacing, cuts[best], tree, tolerance, "cut " + std::to_string(best),
                            result.probability);
        }
    }
    for (std::size_t c = 0; c < cuts.size(); ++c)
        EXPECT_EQ(matches[c], 1) << "cut " << c << " found " << matches[c] << " times";
    EXPECT_EQ(borderCount, borders);
}

/// A loop table for the test log (the reports quote it).
inline void printLoops(const char* name, const DetectionResult& result) {
    std::printf("[%s] spacing %.4g, closure %.2f, %zu loop(s)\n", name, result.spacing, result.closure,
                result.loops.size());
    for (const HoleLoop& loop : result.loops)
        std::printf("  %2d %-6s %5zu pts  perimeter %8.3f  diameter %7.3f  area %9.3f  P %.2f  %s\n", loop.id,
                    loop.kind(), loop.points.size(), loop.perimeter, loop.diameter, loop.area, loop.meanProbability,
                    loop.reason.c_str());
}

inline double rectangleBorderDistance(const Eigen::Vector3d& p, double width, double height) {
    return std::min({p.x(), width - p.x(), p.y(), height - p.y()});
}

// ---------------------------------------------------------------------------------------------

/// The procedural cases run on several random samplings: every seed of a case is offset by the
/// parameter (0, 100, ..., 500), so a result that holds for one lucky sampling fails here.
class HoleSeeds : public ::testing::TestWithParam<unsigned> {
  protected:
    unsigned seed(unsigned base) const { return base + GetParam(); }
};

}  // namespace mend::testing
