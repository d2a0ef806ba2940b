// Boundary loops on procedural clouds with holes cut at known places: every cut found once,
// as a hole running along its rim, and the borders of open sheets; over six samplings each.
#include "hole_scenes.h"

#include <gtest/gtest.h>

#include <numeric>

namespace mend {
namespace {

using namespace testing;

INSTANTIATE_TEST_SUITE_P(, HoleSeeds, ::testing::Values(0u, 100u, 200u, 300u, 400u, 500u),
                         [](const ::testing::TestParamInfo<unsigned>& info) {
                             return "seed" + std::to_string(info.param);
                         });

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

/// Round holes (centre x, radius) along the middle of an 80 x 60 blue-noise plane: each found
/// once as a hole running along its rim, the plane's edge its one border.
void expectRoundHolesAcrossAPlane(const std::vector<std::pair<double, double>>& holes, unsigned surfaceSeed,
                                  unsigned cutSeed, const char* name) {
    const Surface surface = plane(80, 60, 1.0, 1.0, surfaceSeed);
    std::vector<HoleCut> cuts;
    for (const auto& [x, r] : holes) cuts.push_back(makeCut({x, 30, 0}, Eigen::Vector3d(0, 0, 1), round(r), r));
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, cutSeed);
    const DetectionResult result = detectHoles(cloud);
    printLoops(name, result);
    expectHoles(result, cloud, cuts, 1, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 80, 60); });
}

TEST_P(HoleSeeds, TwoHolesCloseTogetherAndOneNextToTheBorder) {
    // Rims 4 spacings apart; the third hole's rim 4 spacings from the border.
    expectRoundHolesAcrossAPlane({{30, 7.0}, {48, 7.0}, {70, 6.0}}, seed(7), seed(8), "close holes");
}

TEST_P(HoleSeeds, TwoHolesEitherSideOfAThreeSpacingStrip) {
    // Rims 3 spacings apart: the second rim's candidates lie within the 2 spacings around the
    // first loop that leave the band with it, but face the other way, so they stay (when they
    // left, the second hole was lost on 3 of these 6 samplings).
    expectRoundHolesAcrossAPlane({{30, 7.0}, {47, 7.0}}, seed(11), seed(12), "strip");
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
    expectHoles(
        result, cloud, cuts, 1, [](const Eigen::Vector3d& p) { return rectangleBorderDistance(p, 120, 60); }, 2.0);
}

TEST_P(HoleSeeds, HoleAcrossADensityStepIsOneLoop) {
    // The spacing steps from 1 to 3 at x = 40 (9x fewer points per area beyond it), and a round
    // hole of radius 8 straddles the step: its rim is one loop, from dense rim points to sparse
    // ones, and the step itself is no loop (links between the two sides are 3.5 times the
    // geometric mean of their spacings; the perimeter gate is in the coarsest spacing on a loop).
    Surface surface;
    for (const auto& [x0, r] : {std::pair{0.0, 1.0}, std::pair{40.0, 3.0}})
        for (const Eigen::Vector2d& p : poissonDisk(
                 40, 60, [r = r](double) { return r; }, r, r, seed(31))) {
            surface.points.emplace_back(x0 + p.x(), p.y(), 0.0);
            surface.normals.emplace_back(0.0, 0.0, 1.0);
        }
    surface.implicit = [](const Eigen::Vector3d& p) { return p.z(); };
    const std::vector<HoleCut> cuts = {makeCut({40, 30, 0}, Eigen::Vector3d(0, 0, 1), round(8.0), 8.0)};
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(32));
    const DetectionResult result = detectHoles(cloud);
    printLoops("density step", result);
    int holes = 0, borders = 0;
    for (const HoleLoop& loop : result.loops) {
        if (loop.isBorder) {
            ++borders;
            EXPECT_GT(loop.diameter, 0.95 * std::hypot(80.0, 60.0)) << "the border goes round the whole sheet";
            continue;
        }
        ++holes;
        // The mean of its points leans to the dense side: within one sparse spacing of the centre.
        EXPECT_LT((loop.centroid - Eigen::Vector3d(40, 30, 0)).norm(), 3.0);
        // Every loop point on the rim's outer row: within 1.5 of its side's spacings of the circle.
        for (PointIndex p : loop.points) {
            const Eigen::Vector3d x = cloud.positions.row(p).cast<double>().transpose();
            const double local = x.x() < 40.0 ? 1.0 : 3.0;
            EXPECT_LT(std::abs((x - Eigen::Vector3d(40, 30, 0)).norm() - 8.0), 1.5 * local) << x.transpose();
        }
    }
    EXPECT_EQ(holes, 1);
    EXPECT_EQ(borders, 1);
}

TEST_P(HoleSeeds, WhiteNoiseSamplingIsDetectedOnABlueNoiseSubset) {
    // 60 x 60 at density 1 with a round hole of radius 7 and a star: white noise lifts the
    // criteria's floor (see sampling_regularity.h), so on every point the loops are its gaps.
    const Surface surface = whiteNoisePlane(60, 60, 3600, seed(41));
    const Eigen::Vector3d up(0, 0, 1);
    const std::vector<HoleCut> cuts = {makeCut({18, 30, 0}, up, round(7.0), 7.0),
                                       makeCut({42, 30, 0}, up, star(8.0, 0.25, 5), 10.0)};
    const PointCloud cloud = cutCloud(surface, cuts, 0.0, seed(42));
    // The subset is what is tested: loops of fewer than 10 points, which the default admits for
    // coarse clouds, are left out (on one seed in six the subset's own gaps give a 4-point loop).
    DetectOptions sized;
    sized.loops.minPoints = 10;
    const DetectionResult result = detectHoles(cloud, sized);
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

    // Without the subset the same cloud's loops are mostly its gaps: at most one cut has a loop
    // around it (seed 400: one, through links between rim stretches of different spacings).
    DetectOptions everyPoint = sized;
    everyPoint.regularity.minRegularity = 0.0;
    const DetectionResult raw = detectHoles(cloud, everyPoint);
    printLoops("white noise, every point", raw);
    EXPECT_TRUE(raw.subsetRows.empty());
    const auto around = [&](const DetectionResult& found) {
        int count = 0;
        for (const HoleCut& cut : cuts)
            for (const HoleLoop& loop : found.loops)
                if (!loop.isBorder && (loop.centroid - cut.center).norm() < 0.3 * cut.maxRadius &&
                    loop.diameter > cut.maxRadius) {
                    ++count;
                    break;
                }
        return count;
    };
    EXPECT_EQ(around(result), 2);
    EXPECT_LE(around(raw), 1) << "the subset is what finds both";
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
    const Eigen::Vector3d a = Eigen::Vector3d(1, 0.2, 0.3).normalized(),
                          b = Eigen::Vector3d(-0.3, 1, -0.2).normalized(),
                          c = Eigen::Vector3d(-0.2, -0.5, 1).normalized(),
                          d = Eigen::Vector3d(-0.6, -0.7, -0.4).normalized();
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
        const double dx = 0.5 * std::cos(x / 6.0) * std::cos(y / 6.0),
                     dy = -0.5 * std::sin(x / 6.0) * std::sin(y / 6.0);
        return std::make_pair(Eigen::Vector3d(x, y, z), Eigen::Vector3d(-dx, -dy, 1.0).normalized());
    };
    std::vector<HoleCut> cuts;
    for (const auto& [x, y, shape] :
         std::vector<std::tuple<double, double, int>>{{25, 25, 0}, {60, 30, 1}, {40, 52, 2}}) {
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
    const std::size_t tagged =
        std::count_if(result.holeId.begin(), result.holeId.end(), [](int32_t id) { return id >= 0; });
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
        std::set_intersection(pointsA.begin(), pointsA.end(), pointsB.begin(), pointsB.end(),
                              std::back_inserter(common));
        EXPECT_GE(common.size(), 0.9 * std::max(pointsA.size(), pointsB.size())) << "loop " << l;
        EXPECT_NEAR(a.loops[l].perimeter, b.loops[l].perimeter, 0.05 * a.loops[l].perimeter);
    }
}

// ---------------------------------------------------------------------------------------------
// extractBoundaryLoops on fields made by hand: the loop stage alone, without the criteria.

/// A jittered 40 x 40 sheet (spacing 1) with round holes cut out, and a boundary field that
/// marks exactly the points within 1.2 of each rim (probability `rim`) and of the sheet's edge,
/// with inward directions pointing away from the missing surface.
struct MarkedSheet {
    PointCloud cloud;
    BoundaryField field;
    double spacing = 0.0;
};

MarkedSheet markedSheet(const std::vector<std::pair<Eigen::Vector2d, double>>& holes, float rim = 1.0f,
                        float edge = 1.0f) {
    MarkedSheet sheet;
    const RowMatrixX3f grid = jitteredPlane(40, 1.0f, 0.2f, 17);
    std::vector<Eigen::Index> kept;
    for (Eigen::Index i = 0; i < grid.rows(); ++i) {
        const Eigen::Vector2d p = grid.row(i).head<2>().cast<double>().transpose();
        bool inside = false;
        for (const auto& [center, radius] : holes) inside |= (p - center).norm() < radius;
        if (!inside) kept.push_back(i);
    }
    PointCloud& cloud = sheet.cloud;
    cloud.positions.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t r = 0; r < kept.size(); ++r) cloud.positions.row(static_cast<Eigen::Index>(r)) = grid.row(kept[r]);
    cloud.normals = RowMatrixX3f::Constant(cloud.positions.rows(), 3, 0.0f).rowwise() + Eigen::RowVector3f(0, 0, 1);
    const KdTree tree(cloud.positions);
    const std::size_t n = cloud.size();
    sheet.field.probability.assign(n, 0.0f);
    sheet.field.nearestDistance.assign(n, 0.0f);
    sheet.field.densitySpacing.assign(n, 1.0f);
    const Neighborhoods nearest = tree.knnSelf(1);
    std::vector<std::pair<PointIndex, Eigen::Vector2d>> marked;  // inward directions, by point
    for (std::size_t i = 0; i < n; ++i) {
        sheet.field.nearestDistance[i] = std::sqrt(nearest.distances2[static_cast<std::size_t>(nearest.begin(i))]);
        sheet.spacing += sheet.field.nearestDistance[i] / double(n);
        const Eigen::Vector2d p =
            cloud.positions.row(static_cast<Eigen::Index>(i)).head<2>().cast<double>().transpose();
        Eigen::Vector2d inward = Eigen::Vector2d::Zero();
        for (const auto& [center, radius] : holes)
            if ((p - center).norm() < radius + 1.2) {
                sheet.field.probability[i] = rim;
                inward = (p - center).normalized();  // into the surface
            }
        const double toEdge = std::min({p.x(), 39.0 - p.x(), p.y(), 39.0 - p.y()});
        if (toEdge < 1.0) {
            sheet.field.probability[i] = edge;
            inward = (Eigen::Vector2d(19.5, 19.5) - p).normalized();
        }
        if (inward != Eigen::Vector2d::Zero()) marked.emplace_back(static_cast<PointIndex>(i), inward);
    }
    // The hand-made directions replace the measured ones (as the second look's do).
    SparseDirections& given = sheet.field.remeasuredInward;
    given.points.resize(marked.size());
    given.directions.resize(static_cast<Eigen::Index>(marked.size()), 3);
    for (std::size_t e = 0; e < marked.size(); ++e) {
        given.points[e] = marked[e].first;
        given.directions.row(static_cast<Eigen::Index>(e)) << float(marked[e].second.x()), float(marked[e].second.y()),
            0.0f;
    }
    return sheet;
}

std::vector<HoleLoop> loopsOf(const MarkedSheet& sheet, const LoopOptions& options = {}) {
    const KdTree tree(sheet.cloud.positions);
    std::vector<HoleLoop> loops = extractBoundaryLoops(tree, sheet.cloud.normals, sheet.field, sheet.spacing, options);
    classifyLoops(loops, 0.0);  // a plane sheet: an open surface (closure 0)
    return loops;
}

TEST(BoundaryLoops, ALoopTheCloudCoversIsPassedOverAndTheOthersStay) {
    // The covered test (detection gives it loopFullness on a closed surface) is asked of every
    // loop that passes the noise checks; a loop it calls covered is not returned, and the other
    // loops of the same band are.
    const Eigen::Vector2d center(14.0, 20.0), other(28.0, 18.0);
    const MarkedSheet sheet = markedSheet({{center, 6.0}, {other, 4.0}});
    const KdTree tree(sheet.cloud.positions);
    int asked = 0;
    const std::function<bool(HoleLoop&)> covered = [&](HoleLoop& loop) {
        ++asked;
        EXPECT_GT(loop.area, 0.0);
        EXPECT_GT(loop.spacing, 0.0);
        return (loop.centroid.head<2>() - center).norm() < 2.0;
    };
    const std::vector<HoleLoop> loops =
        extractBoundaryLoops(tree, sheet.cloud.normals, sheet.field, sheet.spacing, {}, nullptr, covered);
    EXPECT_GE(asked, 3) << "the edge and both holes";
    ASSERT_EQ(loops.size(), 2u);
    for (const HoleLoop& loop : loops) EXPECT_GT((loop.centroid.head<2>() - center).norm(), 2.0);
    EXPECT_LT((loops[1].centroid.head<2>() - other).norm(), 1.0);
}

TEST(BoundaryLoops, MarkedRimsBecomeClosedOrderedLoops) {
    const Eigen::Vector2d center(14.0, 20.0), other(28.0, 18.0);
    const MarkedSheet sheet = markedSheet({{center, 6.0}, {other, 4.0}});
    const std::vector<HoleLoop> loops = loopsOf(sheet);
    ASSERT_EQ(loops.size(), 3u);
    EXPECT_TRUE(loops[0].isBorder) << "the sheet's edge is the longest loop and comes first";
    for (std::size_t i = 0; i < loops.size(); ++i) EXPECT_EQ(loops[i].id, static_cast<int32_t>(i));
    for (std::size_t i = 1; i < loops.size(); ++i) EXPECT_GE(loops[i - 1].perimeter, loops[i].perimeter);
    for (const HoleLoop& loop : loops) {
        // Every loop point is marked, and consecutive points (the closing pair too) are linked.
        const std::size_t m = loop.points.size();
        for (std::size_t i = 0; i < m; ++i) {
            EXPECT_GT(sheet.field.probability[static_cast<std::size_t>(loop.points[i])], 0.5f);
            const double step =
                (sheet.cloud.positions.row(loop.points[i]) - sheet.cloud.positions.row(loop.points[(i + 1) % m]))
                    .norm();
            EXPECT_LE(step, LoopOptions{}.linkRadius * 1.5 * sheet.spacing) << "loop " << loop.id << " point " << i;
        }
        if (loop.isBorder) continue;
        const Eigen::Vector2d c = loop.centroid.head<2>();
        const bool first = (c - center).norm() < 1.0;
        EXPECT_TRUE(first || (c - other).norm() < 1.0) << "a hole loop away from both holes";
        const double radius = first ? 6.0 : 4.0;
        // The outermost row of the band: the loop runs just outside the cut circle.
        EXPECT_NEAR(loop.perimeter, 2.0 * M_PI * (radius + 0.5), 0.25 * 2.0 * M_PI * radius);
    }
    EXPECT_EQ(std::count_if(loops.begin(), loops.end(), [](const HoleLoop& l) { return !l.isBorder; }), 2);
}

TEST(BoundaryLoops, ThresholdAndSizeFilterTheCandidates) {
    const MarkedSheet weak = markedSheet({{Eigen::Vector2d(20.0, 20.0), 6.0}}, 0.35f, 0.35f);
    EXPECT_TRUE(loopsOf(weak).empty()) << "bridges (0.3 <= P < threshold) never seed a loop";
    LoopOptions lower;
    lower.threshold = 0.3;
    EXPECT_EQ(loopsOf(weak, lower).size(), 2u);
    const MarkedSheet small = markedSheet({{Eigen::Vector2d(20.0, 20.0), 1.2}});
    const std::vector<HoleLoop> loops = loopsOf(small);
    ASSERT_EQ(loops.size(), 2u) << "the border and the small hole";
    LoopOptions strict;
    // Above the number of candidates around the small hole: a bound just above its loop can let a
    // retrace along the band's inner row pass (the dent filter keeps at least minPoints).
    int candidates = 0;
    for (Eigen::Index i = 0; i < small.cloud.positions.rows(); ++i)
        if (small.field.probability[static_cast<std::size_t>(i)] > 0.0f &&
            (small.cloud.positions.row(i).head<2>().cast<double>() - Eigen::RowVector2d(20.0, 20.0)).norm() < 3.0)
            ++candidates;
    strict.minPoints = candidates + 1;
    const std::vector<HoleLoop> filtered = loopsOf(small, strict);
    ASSERT_EQ(filtered.size(), 1u);
    EXPECT_TRUE(filtered[0].isBorder);
}

}  // namespace
}  // namespace mend
