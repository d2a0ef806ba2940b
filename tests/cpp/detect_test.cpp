// Hole detection as a whole: bad input, irregular samplings, coincident points, density
// steps, determinism, progress, and the bunny scan.
#include "hole_scenes.h"

#include "mend/holes/closure.h"
#include "mend/io/obj.h"

#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <numeric>
#include <random>

namespace mend {
namespace {

using namespace testing;

TEST(HoleBoundary, RejectsTooFewPointsAndNaN) {
    PointCloud few;
    few.positions = RowMatrixX3f::Random(10, 3);
    EXPECT_THROW(detectHoles(few), InputError);
    PointCloud bad;
    bad.positions = RowMatrixX3f::Random(100, 3);
    bad.positions(42, 1) = std::nanf("");
    EXPECT_THROW(detectHoles(bad), InputError);
}

TEST(SamplingRegularity, IsTheRatioOfTheMediansNthElementGives) {
    // The medians are selected without a copy of the 10M-entry columns; they must be the element
    // nth_element puts at size / 2, exactly, for any sizes, ties and signs.
    std::mt19937 random(3);
    for (const std::size_t n : {1, 2, 3, 4, 17, 1000, 65537}) {
        std::vector<float> nearest(n), density(n);
        std::uniform_real_distribution<float> uniform(-1.0f, 4.0f);
        for (std::size_t i = 0; i < n; ++i) {
            nearest[i] = std::round(uniform(random) * 8.0f) / 8.0f;  // many ties, zeros, negatives
            density[i] = 0.5f + std::abs(uniform(random));
        }
        auto nth = [](std::vector<float> v) {
            std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
            return double(v[v.size() / 2]);
        };
        EXPECT_EQ(samplingRegularity(nearest, density), nth(nearest) / nth(density)) << n;
    }
}

TEST(SamplingRegularity, GridWhiteNoiseAndTheBlueNoiseSubset) {
    // A square grid: nearest distance 1, 16th neighbour at sqrt(5), so 1 / (sqrt(5) sqrt(pi/16)).
    const RowMatrixX3f grid = testing::jitteredPlane(40, 1.0f, 0.0f, 1);
    const KdTree gridTree(grid);
    const BoundaryField gridField = computeBoundaryField(
        gridTree, RowMatrixX3f::Constant(grid.rows(), 3, 0.0f).rowwise() + Eigen::RowVector3f(0, 0, 1));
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
    const BoundaryField keptField = computeBoundaryField(
        keptTree, RowMatrixX3f::Constant(static_cast<Eigen::Index>(kept.size()), 3, 0.0f).rowwise() +
                      Eigen::RowVector3f(0, 0, 1));
    const double keptRegularity = samplingRegularity(keptField.nearestDistance, keptField.densitySpacing);
    std::printf("white noise regularity %.3f, subset of %zu / %zu: %.3f\n", regularity, kept.size(), cloud.size(),
                keptRegularity);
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
        EXPECT_EQ(copies.probability[static_cast<std::size_t>(n + i)],
                  plain.probability[static_cast<std::size_t>(5 * i)]);
}

/// The loops detection finds without the second look with reverse neighbours: the stages of
/// detectHoles with refineWithReverseNeighbors left out (an irregular sampling on its
/// blue-noise subset, as detectHoles does).
std::vector<HoleLoop> loopsWithoutReverseNeighbors(const PointCloud& cloud, bool mayTakeSubset = true) {
    const KdTree tree(cloud.positions);
    const BoundaryField field = computeBoundaryField(tree, cloud.normals);
    if (mayTakeSubset &&
        samplingRegularity(field.nearestDistance, field.densitySpacing) < RegularityOptions{}.minRegularity) {
        const std::vector<int32_t> rows = blueNoiseSubset(tree, field.densitySpacing, kSubsetExclusionRadius);
        PointCloud subset;
        subset.positions.resize(static_cast<Eigen::Index>(rows.size()), 3);
        subset.normals.resize(static_cast<Eigen::Index>(rows.size()), 3);
        for (std::size_t i = 0; i < rows.size(); ++i) {
            subset.positions.row(static_cast<Eigen::Index>(i)) = cloud.positions.row(rows[i]);
            subset.normals.row(static_cast<Eigen::Index>(i)) = cloud.normals.row(rows[i]);
        }
        return loopsWithoutReverseNeighbors(subset, false);
    }
    double spacing = 0.0;
    for (float d : field.nearestDistance) spacing += d;
    spacing /= static_cast<double>(field.nearestDistance.size());
    std::vector<HoleLoop> loops = extractBoundaryLoops(tree, cloud.normals, field, spacing);
    classifyLoops(loops, surfaceClosure(tree, cloud.normals, field.densitySpacing));
    return loops;
}

TEST(HoleBoundary, InwardDirectionsPointIntoTheSurfaceAndKeepTheSecondLooks) {
    // The field holds no direction per point: inwardDirections measures them again for the
    // points asked (the loops' candidates). Round a round hole they point away from it; a
    // direction the second look replaced is returned as it is.
    const HoleCut cut = makeCut({20, 20, 0}, {0, 0, 1}, round(4.0), 4.0);
    const PointCloud cloud = cutCloud(plane(40, 40, 0.5, 0.5, 5), {cut}, 0.0, 9);
    const KdTree tree(cloud.positions);
    BoundaryField field = computeBoundaryField(tree, cloud.normals);
    std::vector<PointIndex> rim;
    for (Eigen::Index i = 0; i < cloud.positions.rows(); ++i) {
        const Eigen::Vector2d p = cloud.positions.row(i).head<2>().cast<double>().transpose();
        if ((p - Eigen::Vector2d(20, 20)).norm() < 4.0 + 0.5) rim.push_back(static_cast<PointIndex>(i));
    }
    ASSERT_GT(rim.size(), 30u);
    const RowMatrixX3f inward = inwardDirections(tree, cloud.normals, field, rim);
    std::size_t outward = 0;
    for (std::size_t r = 0; r < rim.size(); ++r) {
        const Eigen::Vector3f radial =
            (cloud.positions.row(rim[r]) - Eigen::RowVector3f(20, 20, 0)).transpose().normalized();
        EXPECT_NEAR(inward.row(static_cast<Eigen::Index>(r)).norm(), 1.0f, 1e-5f);
        outward += inward.row(static_cast<Eigen::Index>(r)).dot(radial.transpose()) > 0.8f;
    }
    EXPECT_GE(outward, rim.size() * 95 / 100) << outward << " of " << rim.size();
    // Measured again, bit for bit the same; a replaced direction comes back as it was set.
    EXPECT_EQ(inwardDirections(tree, cloud.normals, field, rim), inward);
    field.remeasuredInward.points = {rim[3]};
    field.remeasuredInward.directions = Eigen::RowVector3f(0.6f, 0.8f, 0.0f);
    const RowMatrixX3f replaced = inwardDirections(tree, cloud.normals, field, rim);
    EXPECT_EQ(replaced.row(3), Eigen::RowVector3f(0.6f, 0.8f, 0.0f));
    EXPECT_EQ(replaced.row(4), inward.row(4));
}

/// Two parallel blue-noise sheets of spacing 0.5, `gap` apart (the top facing +z, the bottom
/// -z: both sides of a thin part), with a hole of radius 4 cut in the top sheet only; and the
/// boundary probability of its points with the given normals.
struct ThinPart {
    PointCloud cloud;
    std::vector<float> probability;
    std::vector<PointIndex> rim, interior;  ///< top sheet: within 0.5 of the cut; far from every edge
};

ThinPart thinPartWithAHoleOnOneSide(double gap) {
    ThinPart part;
    const HoleCut cut = makeCut({20, 20, 0}, {0, 0, 1}, round(4.0), 4.0);
    const PointCloud top = cutCloud(plane(40, 40, 0.5, 0.5, 5), {cut}, 0.0, 9);
    const PointCloud bottom = cutCloud(plane(40, 40, 0.5, 0.5, 6), {}, 0.0, 9);
    const Eigen::Index n = top.positions.rows(), m = bottom.positions.rows();
    part.cloud.positions.resize(n + m, 3);
    part.cloud.normals.resize(n + m, 3);
    part.cloud.positions << top.positions, bottom.positions;
    part.cloud.positions.bottomRows(m).col(2).array() -= static_cast<float>(gap);
    part.cloud.normals << top.normals, -bottom.normals;
    const KdTree tree(part.cloud.positions);
    part.probability = boundaryProbability(tree, part.cloud.normals);
    for (Eigen::Index i = 0; i < n; ++i) {
        const Eigen::Vector2d p = top.positions.row(i).head<2>().cast<double>().transpose();
        const double fromCut = (p - Eigen::Vector2d(20, 20)).norm() - 4.0;
        const double fromBorder = std::min({p.x(), p.y(), 40 - p.x(), 40 - p.y()});
        if (fromCut < 0.5) part.rim.push_back(static_cast<PointIndex>(i));
        if (fromCut > 3.0 && fromBorder > 3.0) part.interior.push_back(static_cast<PointIndex>(i));
    }
    return part;
}

float medianOf(const std::vector<float>& all, const std::vector<PointIndex>& which) {
    std::vector<float> values;
    for (PointIndex i : which) values.push_back(all[static_cast<std::size_t>(i)]);
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return values[values.size() / 2];
}

TEST(HoleBoundary, ARimOnOneSideOfAThinPartScoresAsARim) {
    // The bottom sheet 1.2 spacings below: about half of a rim point's 16 neighbours are on it,
    // and they fill the rim's gap in the tangent plane (the median rim point scored 0.2 with
    // them). Measured on the top sheet's own points the rim scores as on a single sheet, and
    // the sheet's inside stays low.
    const ThinPart single = thinPartWithAHoleOnOneSide(1000.0);  // the bottom sheet out of reach
    const ThinPart thin = thinPartWithAHoleOnOneSide(0.6);
    ASSERT_GT(thin.rim.size(), 30u);
    ASSERT_GT(thin.interior.size(), 1000u);
    const float alone = medianOf(single.probability, single.rim), beside = medianOf(thin.probability, thin.rim);
    std::size_t high = 0;
    for (PointIndex i : thin.interior) high += thin.probability[static_cast<std::size_t>(i)] >= 0.45f;
    std::printf("rim median P: one sheet %.2f, thin part %.2f; inside >= 0.45: %zu of %zu\n", alone, beside, high,
                thin.interior.size());
    EXPECT_GE(beside, 0.8f * alone);
    EXPECT_GE(beside, 0.6f);
    EXPECT_LE(high * 100, thin.interior.size());  // under 1% of the inside
}

TEST(HoleBoundary, TheOtherFaceOfASharpEdgeStillCounts) {
    // Two faces meeting at an edge along y, 100 degrees between their normals (an 80-degree
    // wedge): near the edge each face's neighbours include the other face's. They are the
    // surface going on, not a far sheet: the edge scores as it did without the far-sheet rule
    // (median 0.50; taken for a far sheet, as at any normal angle over 90 degrees, 0.85).
    std::vector<Eigen::Vector3d> points, normals;
    const double angle = 80.0 * kPi / 180.0;  // the wedge
    const Eigen::Vector3d along(-std::cos(angle), 0, -std::sin(angle)),
        faceNormal(std::sin(angle), 0, -std::cos(angle));
    for (const Eigen::Vector2d& q : poissonDisk(
             20, 20, [](double) { return 0.5; }, 0.5, 0.5, 21)) {
        points.emplace_back(-q.x(), q.y(), 0.0);  // face A, x <= 0, normal +z
        normals.emplace_back(0, 0, 1);
    }
    for (const Eigen::Vector2d& q : poissonDisk(
             20, 20, [](double) { return 0.5; }, 0.5, 0.5, 22)) {
        points.push_back(q.x() * along + Eigen::Vector3d(0, q.y(), 0));  // face B, folded under A
        normals.push_back(faceNormal);
    }
    PointCloud cloud;
    cloud.positions.resize(static_cast<Eigen::Index>(points.size()), 3);
    cloud.normals.resize(cloud.positions.rows(), 3);
    for (std::size_t i = 0; i < points.size(); ++i) {
        cloud.positions.row(static_cast<Eigen::Index>(i)) = points[i].cast<float>().transpose();
        cloud.normals.row(static_cast<Eigen::Index>(i)) = normals[i].cast<float>().transpose();
    }
    const KdTree tree(cloud.positions);
    const std::vector<float> probability = boundaryProbability(tree, cloud.normals);
    std::vector<PointIndex> edge;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (points[i].x() > -0.5 && points[i].z() > -0.5 && points[i].y() > 3 && points[i].y() < 17)
            edge.push_back(static_cast<PointIndex>(i));
    ASSERT_GT(edge.size(), 40u);
    std::printf("sharp edge: median P %.2f over %zu points\n", medianOf(probability, edge), edge.size());
    EXPECT_LT(medianOf(probability, edge), 0.6f);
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
            cloud.normals =
                RowMatrixX3f::Constant(cloud.positions.rows(), 3, 0.0f).rowwise() + Eigen::RowVector3f(0, 0, 1);
            const DetectionResult result = detectHoles(cloud);
            const std::vector<HoleLoop> before = loopsWithoutReverseNeighbors(cloud);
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
    std::printf("density step, 12 clouds: holes %d (without reverse neighbours %d), whole-sheet borders %d\n",
                holesWith, holesWithout, borders);
    // A small loop on the step in at most half of the clouds (the price of admitting 4-point
    // loops and rims through bridges, which coarse clouds need), against about four per cloud
    // without the reverse neighbours.
    EXPECT_LE(holesWith, 6);
    EXPECT_GE(holesWithout, 4 * std::max(1, holesWith));
    EXPECT_GE(borders, 8);
}

TEST(HoleDetection, RegularSamplingsRunOnEveryPoint) {
    // The bunny scan (regularity 0.78) and a jittered plane: no subset, and the same loops
    // as with the subset turned off.
    for (const RowMatrixX3f& positions :
         {testing::objVertices(testing::kBunnyPath), testing::jitteredPlane(80, 1.0f, 0.3f, 3)}) {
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
            const double length =
                (v.row(mesh.triangles[3 * t + e]) - v.row(mesh.triangles[3 * t + (e + 1) % 3])).norm();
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
    std::printf("bunny detection: %.2f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    printLoops("bunny", result);
    // Each of the two clear patches is found once; every other loop also lies on a region the
    // mesh spans with large triangles (under-sampled: longest edge > 4x the median).
    const std::vector<Eigen::Vector3d> sparse = unsampledPatches(mesh, 4.0);
    std::vector<int> found(patches.size(), 0);
    // Loops of a few points (up to 8, admitted for coarse clouds) may also mark a gap of the
    // sampling that the mesh's edges do not show as under-sampled.
    std::size_t large = 0;
    for (const HoleLoop& loop : result.loops) {
        EXPECT_FALSE(loop.isBorder);
        for (std::size_t k = 0; k < patches.size(); ++k)
            if ((loop.centroid - patches[k]).norm() < 0.3 * loop.diameter) ++found[k];
        if (loop.points.size() <= 8) continue;
        ++large;
        EXPECT_TRUE(
            std::any_of(sparse.begin(), sparse.end(),
                        [&](const Eigen::Vector3d& c) { return (loop.centroid - c).norm() < 0.5 * loop.diameter; }))
            << "loop " << loop.id << " is not on an under-sampled region";
    }
    for (std::size_t k = 0; k < patches.size(); ++k) EXPECT_EQ(found[k], 1) << "patch at " << patches[k].transpose();
    EXPECT_LE(large, sparse.size());

    // The same on a shuffled copy.
    std::vector<int32_t> order(cloud.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937(30));
    PointCloud shuffled;
    shuffled.positions.resize(cloud.positions.rows(), 3);
    for (std::size_t i = 0; i < order.size(); ++i)
        shuffled.positions.row(static_cast<Eigen::Index>(i)) = cloud.positions.row(order[i]);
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
    expectHoles(
        result, cloud, cuts, 1, [side](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, side, side); },
        2.0);
}

}  // namespace
}  // namespace mend
