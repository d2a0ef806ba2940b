#include "mend/holes/closure.h"

#include "mend/smooth/influence_region.h"  // insidePolygon

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>

namespace mend {
namespace {

// Probe points (each gives one sum of two winding numbers): the median of 256 is within a few
// hundredths of the median over every point on the corpus' models.
constexpr std::size_t kClosureProbes = 256;
// Points that carry the winding number's sum: above this a regular stride of them, each
// standing for the area of the points it skips. 60,000 keeps the far field within 0.01.
constexpr std::size_t kClosureSources = 60000;
// Probe offset from the surface, in local density spacings: far enough that the point's own
// neighbourhood is seen as a surface, not as single points.
constexpr double kProbeOffset = 2.0;
constexpr double kFourPi = 4.0 * 3.14159265358979323846;
// loopFullness: cells of the inside grid at most, and the radius (in spacings) a covering point
// marks around its projection (half a hexagonal sampling's cell diagonal and a little more).
constexpr std::size_t kFullnessCells = 2000;
constexpr double kCoverRadius = 0.75;
constexpr double kCoverDepth = 3.0;

/// Distance from a 2D point to the closed polygon's edges.
double edgeDistance(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& x) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
        const Eigen::Vector2d& a = polygon[j];
        const Eigen::Vector2d ab = polygon[i] - a;
        const double t = std::clamp((x - a).dot(ab) / std::max(1e-300, ab.squaredNorm()), 0.0, 1.0);
        best = std::min(best, (a + t * ab - x).norm());
    }
    return best;
}

std::string formatted(const char* format, double value) {
    char text[96];
    std::snprintf(text, sizeof(text), format, value);
    return text;
}

/// Removes the holes the cloud covers (fullness above kFullLoop); renumbers the others.
void dropCoveredLoops(std::vector<HoleLoop>& loops) {
    loops.erase(std::remove_if(loops.begin(), loops.end(),
                               [](const HoleLoop& loop) { return !loop.isBorder && loop.fullness > kFullLoop; }),
                loops.end());
    for (std::size_t i = 0; i < loops.size(); ++i) loops[i].id = static_cast<int32_t>(i);
}

}  // namespace

double surfaceClosure(const KdTree& tree, const RowMatrixX3f& normals, const std::vector<float>& densitySpacing,
                      Interrupter* interrupter) {
    const RowMatrixX3f& points = tree.points();
    const std::size_t n = tree.size();
    if (normals.rows() != points.rows() || densitySpacing.size() != n)
        throw InputError("surface closure: normals or spacings do not match the cloud");
    if (n == 0) return 0.0;
    StageScope stage(interrupter, "surface closure");

    const std::size_t stride = (n + kClosureSources - 1) / kClosureSources;
    std::vector<PointIndex> sources;
    for (std::size_t i = 0; i < n; i += stride) sources.push_back(static_cast<PointIndex>(i));
    auto windingAt = [&](const Eigen::Vector3d& q) {
        double sum = 0.0;
        for (PointIndex s : sources) {
            const Eigen::Vector3d d = points.row(s).cast<double>().transpose() - q;
            const double r2 = d.squaredNorm();
            if (!(r2 > 0.0)) continue;
            const double area = static_cast<double>(densitySpacing[static_cast<std::size_t>(s)]) *
                                densitySpacing[static_cast<std::size_t>(s)];
            sum += area * normals.row(s).cast<double>().dot(d.transpose()) / (r2 * std::sqrt(r2));
        }
        return static_cast<double>(stride) * sum / kFourPi;
    };

    const std::size_t probes = std::min(n, kClosureProbes);
    std::vector<double> sums(probes, 0.0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, probes, 8), [&](const auto& range) {
        for (std::size_t j = range.begin(); j < range.end(); ++j) {
            const std::size_t i = j * n / probes;
            const Eigen::Vector3d p = points.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
            const Eigen::Vector3d nrm = normals.row(static_cast<Eigen::Index>(i)).cast<double>().transpose();
            const double h = kProbeOffset * densitySpacing[i];
            sums[j] = windingAt(p - h * nrm) + windingAt(p + h * nrm);
        }
    });
    throwIfInterrupted(interrupter, 100);
    std::nth_element(sums.begin(), sums.begin() + static_cast<std::ptrdiff_t>(probes / 2), sums.end());
    return sums[probes / 2];
}

double loopFullness(const HoleLoop& loop, const KdTree& tree, const RowMatrixX3f& normals,
                    const std::vector<float>& densitySpacing) {
    const RowMatrixX3f& points = tree.points();
    const double s = loop.spacing;
    if (loop.points.size() < 3 || !(loop.area > 0.0) || !(s > 0.0)) return 0.0;
    const Eigen::Vector3d n = loop.normal;
    const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector2d> polygon;
    Eigen::Vector2d low(1e300, 1e300), high(-1e300, -1e300);
    for (PointIndex p : loop.points) {
        const Eigen::Vector3d d = points.row(p).cast<double>().transpose() - loop.centroid;
        polygon.emplace_back(d.dot(u), d.dot(v));
        low = low.cwiseMin(polygon.back());
        high = high.cwiseMax(polygon.back());
        up += normals.row(p).cast<double>().transpose();
    }
    const Eigen::Vector2d extent = high - low;
    const double step = std::max(s, std::sqrt(extent.x() * extent.y() / static_cast<double>(kFullnessCells)));
    const int nx = std::max(1, static_cast<int>(std::ceil(extent.x() / step)));
    const int ny = std::max(1, static_cast<int>(std::ceil(extent.y() / step)));
    std::vector<int8_t> cell(static_cast<std::size_t>(nx) * ny, -1);  // -1 outside, 0 inside, 1 covered
    std::size_t inside = 0;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const Eigen::Vector2d centre = low + step * Eigen::Vector2d(i + 0.5, j + 0.5);
            if (insidePolygon(polygon, centre) && edgeDistance(polygon, centre) >= s)
                cell[static_cast<std::size_t>(j) * nx + i] = 0, ++inside;
        }
    if (inside < 4) return 0.0;

    const double depth = std::min(0.5 * loop.diameter, kCoverDepth * s);
    if (up.dot(n) < 0.0) up = -n;
    else up = n;
    const Neighborhoods near =
        tree.radius(loop.centroid.cast<float>().transpose(), static_cast<float>(0.5 * loop.diameter + 2.0 * s));
    std::size_t covered = 0;
    for (int64_t e = near.begin(0); e < near.end(0); ++e) {
        const PointIndex q = near.indices[e];
        const Eigen::Vector3d d = points.row(q).cast<double>().transpose() - loop.centroid;
        if (std::abs(d.dot(n)) > depth || normals.row(q).cast<double>().dot(up) <= 0.0) continue;
        const Eigen::Vector2d x(d.dot(u), d.dot(v));
        const double cover = std::max(kCoverRadius * densitySpacing[static_cast<std::size_t>(q)], 0.71 * step);
        const int reach = static_cast<int>(std::ceil(cover / step));
        const int ci = static_cast<int>(std::floor((x.x() - low.x()) / step));
        const int cj = static_cast<int>(std::floor((x.y() - low.y()) / step));
        for (int j = std::max(0, cj - reach); j <= std::min(ny - 1, cj + reach); ++j)
            for (int i = std::max(0, ci - reach); i <= std::min(nx - 1, ci + reach); ++i) {
                int8_t& c = cell[static_cast<std::size_t>(j) * nx + i];
                if (c != 0 || (low + step * Eigen::Vector2d(i + 0.5, j + 0.5) - x).norm() > cover) continue;
                c = 1;
                ++covered;
            }
    }
    return static_cast<double>(covered) / static_cast<double>(inside);
}

void classifyLoops(std::vector<HoleLoop>& loops, double closure) {
    const std::string value = formatted("%.2f", closure);
    if (std::abs(closure) >= kClosedSurface) {
        for (HoleLoop& loop : loops) {
            loop.isBorder = false;
            loop.reason = "the surface closes around it (closure " + value + ")";
        }
        dropCoveredLoops(loops);
        return;
    }
    std::size_t outer = 0;
    for (std::size_t i = 1; i < loops.size(); ++i)
        if (loops[i].perimeter > loops[outer].perimeter) outer = i;
    for (std::size_t i = 0; i < loops.size(); ++i) {
        loops[i].isBorder = i == outer;
        loops[i].reason = i == outer ? "the open surface's longest loop (closure " + value + ")"
                                     : "a loop inside the open surface's border (closure " + value + ")";
    }
    dropCoveredLoops(loops);
}

}  // namespace mend
