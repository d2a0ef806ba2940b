// Neighbourhoods, spacing, normals and curvature on shapes with known answers.
#include "procedural.h"

#include "mend/geometry/curvature.h"
#include "mend/geometry/normals.h"
#include "mend/geometry/point_map.h"
#include "mend/geometry/principal_axes.h"
#include "mend/geometry/spacing.h"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <numeric>
#include <random>
#include <set>

namespace mend {
namespace {

using testing::fibonacciSphere;
using testing::jitteredPlane;

constexpr double kDegree = M_PI / 180.0;

TEST(KdTree, KnnMatchesBruteForce) {
    const RowMatrixX3f points = jitteredPlane(30, 1.0f, 0.3f, 7);
    const KdTree tree(points);
    const Neighborhoods found = tree.knnSelf(8);
    ASSERT_EQ(found.size(), std::size_t(900));
    for (int i = 0; i < 900; i += 37) {
        std::vector<std::pair<float, int>> all;
        for (int j = 0; j < 900; ++j)
            if (j != i) all.push_back({(points.row(i) - points.row(j)).squaredNorm(), j});
        std::sort(all.begin(), all.end());
        ASSERT_EQ(found.count(i), 8);
        for (int m = 0; m < 8; ++m) {
            EXPECT_NEAR(found.distances2[found.begin(i) + m], all[m].first, 1e-5f);
        }
    }
}

TEST(KdTree, RadiusMatchesBruteForceAndIsSorted) {
    const RowMatrixX3f points = jitteredPlane(25, 1.0f, 0.4f, 3);
    const KdTree tree(points);
    const Neighborhoods found = tree.radius(points, 2.5f);
    for (int i = 0; i < 625; i += 13) {
        std::set<int> expected;
        for (int j = 0; j < 625; ++j)
            if ((points.row(i) - points.row(j)).norm() <= 2.5f) expected.insert(j);
        std::set<int> got(found.indices.begin() + found.begin(i), found.indices.begin() + found.end(i));
        EXPECT_EQ(got, expected) << "query " << i;
        EXPECT_TRUE(std::is_sorted(found.distances2.begin() + found.begin(i), found.distances2.begin() + found.end(i)));
    }
}

TEST(KdTree, SmallTreesAndEmptyQueries) {
    RowMatrixX3f two(2, 3);
    two << 0, 0, 0, 1, 0, 0;
    const KdTree tree(two);
    const Neighborhoods found = tree.knnSelf(5);  // only one other point exists
    EXPECT_EQ(found.count(0), 1);
    EXPECT_EQ(found.indices[0], 1);
    const KdTree empty(RowMatrixX3f(0, 3));
    EXPECT_EQ(empty.knn(two, 3).count(1), 0);
    EXPECT_EQ(empty.radius(two, 1.0f).count(0), 0);
    EXPECT_EQ(empty.nearest(Eigen::Vector3f::Zero()).first, -1);
}

TEST(KdTree, ScaledByAPowerOfTwoSearchesLikeATreeBuiltOverTheScaledPoints) {
    const RowMatrixX3f points = jitteredPlane(40, 0.37f, 0.4f, 11);
    for (const float factor : {0.125f, 1.0f, 1024.0f}) {
        KdTree scaled = KdTree::owning(RowMatrixX3f(points));
        scaled.scaleBy(factor);
        const RowMatrixX3f expected = points * factor;
        ASSERT_TRUE(scaled.points().cwiseEqual(expected).all()) << factor;
        const KdTree built(expected);
        // Queries off the points too: the split values steer every descent.
        RowMatrixX3f queries = expected;
        queries.col(2).array() += 0.3f * factor;
        for (const auto& [a, b] :
             {std::pair{scaled.knn(queries, 7), built.knn(queries, 7)},
              std::pair{scaled.radius(queries, 0.9f * factor), built.radius(queries, 0.9f * factor)}}) {
            EXPECT_EQ(a.offsets, b.offsets) << factor;
            EXPECT_EQ(a.indices, b.indices) << factor;
            EXPECT_EQ(a.distances2, b.distances2) << factor;
        }
    }
    KdTree tree(points);
    EXPECT_THROW(tree.scaleBy(3.0f), InputError);
    EXPECT_THROW(tree.scaleBy(-2.0f), InputError);
    EXPECT_THROW(tree.scaleBy(0.0f), InputError);
}

// From 512 neighbours on, knn sorts a ball instead of inserting: its nearest 511 must be what
// the insertion gives for 511, ties in the same order (a lattice has many equal distances).
TEST(KdTree, LargeKnnAgreesWithTheInsertionSearchTiesIncluded) {
    RowMatrixX3f lattice(40 * 40 * 4, 3);
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j)
            for (int l = 0; l < 4; ++l) lattice.row((i * 40 + j) * 4 + l) << float(i), float(j), 0.5f * float(l);
    for (const RowMatrixX3f& points : {jitteredPlane(80, 1.0f, 0.4f, 9), RowMatrixX3f(lattice)}) {
        const KdTree tree(points);
        RowMatrixX3f queries = points.topRows(40);
        queries.bottomRows(20).array() += 0.25f;  // off the points too
        queries(39, 2) += 30.0f;                  // and far off the surface (as a hole's centroid)
        for (const int k : {512, 2000}) {
            const Neighborhoods large = tree.knn(queries, k), small = tree.knn(queries, 511);
            for (std::size_t q = 0; q < 40; ++q) {
                ASSERT_EQ(large.count(q), k);
                for (int j = 0; j < 511; ++j) {
                    ASSERT_EQ(large.indices[large.begin(q) + j], small.indices[small.begin(q) + j]) << q << " " << j;
                    ASSERT_EQ(large.distances2[large.begin(q) + j], small.distances2[small.begin(q) + j]);
                }
                EXPECT_TRUE(
                    std::is_sorted(large.distances2.begin() + large.begin(q), large.distances2.begin() + large.end(q)));
            }
        }
        const Neighborhoods all = tree.knn(queries.topRows(1), static_cast<int>(points.rows()) + 5);
        EXPECT_EQ(all.count(0), points.rows());
    }
}

TEST(KdTree, OwningTakesThePointsOverWithoutACopy) {
    RowMatrixX3f points = jitteredPlane(10, 1.0f, 0.2f, 2);
    const RowMatrixX3f copy = points;
    const float* data = points.data();
    const KdTree tree = KdTree::owning(std::move(points));
    EXPECT_EQ(tree.points().data(), data);
    EXPECT_TRUE(tree.points().cwiseEqual(copy).all());
}

TEST(PointMap, TableAndHashFindTheSameEntries) {
    // The same list over a cloud small enough for the direct table and one large enough for
    // the hash: every listed point finds its (last) entry, every other point -1.
    std::mt19937 random(11);
    std::vector<PointIndex> points;
    for (int e = 0; e < 3000; ++e) points.push_back(static_cast<PointIndex>(random() % 20000));
    points.push_back(points[17]);  // listed twice: its last entry
    std::vector<int32_t> expected(1000000, -1);
    for (std::size_t e = 0; e < points.size(); ++e) expected[static_cast<std::size_t>(points[e])] = int32_t(e);
    for (const std::size_t cloud : {std::size_t(20000), std::size_t(1000000)}) {
        const PointMap map(points, cloud);
        EXPECT_EQ(map.size(), points.size());
        for (std::size_t p = 0; p < cloud; ++p)
            ASSERT_EQ(map.find(static_cast<PointIndex>(p)), expected[p]) << "point " << p << " of " << cloud;
    }
    EXPECT_EQ(PointMap({}, 10).find(3), -1);
    EXPECT_THROW(PointMap({5, 10}, 10), InputError);
    EXPECT_THROW(PointMap({-1}, 10), InputError);
}

TEST(PrincipalAxes, TiltedEllipseGivesItsNormalAxesAndSpreads) {
    // An ellipse of semi-axes 3 and 1 in a tilted plane, shifted off the origin: the axes come
    // out in ascending order of spread, the normal first.
    const Eigen::Vector3d center(1.0, -2.0, 0.5);
    const Eigen::Vector3d major = Eigen::Vector3d(1.0, 1.0, 0.0).normalized();
    const Eigen::Vector3d normal = Eigen::Vector3d(-1.0, 1.0, 1.0).normalized();
    const Eigen::Vector3d minor = normal.cross(major);
    const int n = 360;
    RowMatrixX3f points(n, 3);
    std::vector<int32_t> members(n);
    for (int i = 0; i < n; ++i) {
        const double t = 2.0 * M_PI * i / n;
        points.row(i) = (center + 3.0 * std::cos(t) * major + std::sin(t) * minor).cast<float>().transpose();
        members[i] = i;
    }
    const PrincipalAxes pca = principalAxes(points, members.data(), members.size());
    EXPECT_LT((pca.mean - center).norm(), 1e-5);
    EXPECT_GT(std::abs(pca.axes.col(0).dot(normal)), 1.0 - 1e-9);
    EXPECT_GT(std::abs(pca.axes.col(2).dot(major)), 1.0 - 1e-9);
    EXPECT_GT(std::abs(pca.axes.col(1).dot(minor)), 1.0 - 1e-9);
    // sum of cos^2 over a full turn is n / 2: spreads 9 n / 2 and n / 2 (float positions)
    EXPECT_NEAR(pca.spreads(2), 9.0 * n / 2.0, 1e-3 * n);
    EXPECT_NEAR(pca.spreads(1), n / 2.0, 1e-3 * n);
    EXPECT_NEAR(pca.spreads(0), 0.0, 1e-6 * n);
    // members pick rows: every other row is the same ellipse
    std::vector<int32_t> half;
    for (int i = 0; i < n; i += 2) half.push_back(i);
    const PrincipalAxes some = principalAxes(points, half.data(), half.size());
    EXPECT_GT(std::abs(some.axes.col(0).dot(normal)), 1.0 - 1e-9);
    EXPECT_NEAR(some.spreads(2), 9.0 * n / 4.0, 1e-3 * n);
    // the double-precision overload gives the same frame as the indexed one
    std::vector<Eigen::Vector3d> doubles(n);
    for (int i = 0; i < n; ++i) doubles[i] = points.row(i).transpose().cast<double>();
    const PrincipalAxes same = principalAxes(doubles.data(), doubles.size());
    EXPECT_EQ(same.mean, pca.mean);
    EXPECT_EQ(same.axes, pca.axes);
    EXPECT_EQ(same.spreads, pca.spreads);
}

TEST(PrincipalAxes, NoMembersGiveTheDefaults) {
    const RowMatrixX3f points = RowMatrixX3f::Ones(4, 3);
    const PrincipalAxes pca = principalAxes(points, nullptr, 0);
    EXPECT_EQ(pca.mean, Eigen::Vector3d::Zero());
    EXPECT_EQ(pca.axes, Eigen::Matrix3d::Identity());
}

TEST(Spacing, RegularGridSpacingIsTheGridStep) {
    const RowMatrixX3f points = jitteredPlane(40, 0.25f, 0.0f, 1);
    EXPECT_NEAR(meanSpacing(KdTree(points)), 0.25, 1e-6);
    EXPECT_EQ(meanSpacing(KdTree(points.topRows(1))), 0.0);
}

TEST(Normals, PlaneNormalsAreVertical) {
    const RowMatrixX3f points = jitteredPlane(50, 1.0f, 0.3f, 11);
    const KdTree tree(points);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
        ASSERT_NEAR(normals.row(i).norm(), 1.0f, 1e-5f);
        ASSERT_GT(normals(i, 2), std::cos(0.5 * kDegree)) << "point " << i;  // consistent and +z
    }
}

TEST(Normals, SphereNormalsWithinOneDegreeAndOutward) {
    const float radius = 2.0f;
    const RowMatrixX3f points = fibonacciSphere(20000, radius);
    const KdTree tree(points);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    double worst = 0.0;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        const Eigen::Vector3f truth = points.row(i).normalized();
        const double cosine = std::clamp<double>(normals.row(i).dot(truth), -1.0, 1.0);
        ASSERT_GT(cosine, 0.0) << "normal " << i << " points inward";
        worst = std::max(worst, std::acos(cosine));
    }
    EXPECT_LT(worst, 1.0 * kDegree);
}

TEST(Normals, GivenOrientationIsRepairedAfterRandomFlips) {
    const RowMatrixX3f points = fibonacciSphere(5000, 1.0f);
    const KdTree tree(points);
    RowMatrixX3f normals = estimateNormals(tree);
    std::mt19937 rng(5);
    for (Eigen::Index i = 0; i < normals.rows(); ++i)
        if (rng() & 1) normals.row(i) *= -1.0f;
    orientNormals(tree, normals);
    for (Eigen::Index i = 0; i < points.rows(); ++i) ASSERT_GT(normals.row(i).dot(points.row(i)), 0.0f);
}

TEST(Normals, NoisySphereStaysOutwardAndClose) {
    const float radius = 1.0f;
    RowMatrixX3f points = fibonacciSphere(20000, radius);
    const double spacing = meanSpacing(KdTree(points));
    std::mt19937 rng(9);
    std::normal_distribution<float> noise(0.0f, float(0.05 * spacing));  // 5% of the spacing
    for (Eigen::Index i = 0; i < points.rows(); ++i) points.row(i) *= 1.0f + noise(rng) / radius;
    const KdTree tree(points);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    double sum = 0.0;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        const double cosine = std::clamp<double>(normals.row(i).dot(points.row(i).normalized()), -1.0, 1.0);
        ASSERT_GT(cosine, 0.0);
        sum += std::acos(cosine);
    }
    EXPECT_LT(sum / points.rows(), 2.0 * kDegree);
}

TEST(Normals, NonUniformDensity) {
    // Dense cap (z > 0.5) ten times denser than the rest of the sphere.
    const RowMatrixX3f sparse = fibonacciSphere(4000, 1.0f);
    const RowMatrixX3f dense = fibonacciSphere(40000, 1.0f);
    std::vector<Eigen::Vector3f> kept;
    for (Eigen::Index i = 0; i < sparse.rows(); ++i)
        if (sparse(i, 2) <= 0.5f) kept.push_back(sparse.row(i));
    for (Eigen::Index i = 0; i < dense.rows(); ++i)
        if (dense(i, 2) > 0.5f) kept.push_back(dense.row(i));
    RowMatrixX3f points(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t i = 0; i < kept.size(); ++i) points.row(static_cast<Eigen::Index>(i)) = kept[i];
    const RowMatrixX3f normals = computeOrientedNormals(KdTree(points));
    double worst = 0.0;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        const double cosine = std::clamp<double>(normals.row(i).dot(points.row(i).normalized()), -1.0, 1.0);
        ASSERT_GT(cosine, 0.0);
        worst = std::max(worst, std::acos(cosine));
    }
    EXPECT_LT(worst, 5.0 * kDegree);  // the density step itself biases the fits a little
}

TEST(Curvature, SphereMeanCurvatureWithinFivePercent) {
    const float radius = 2.0f;
    const RowMatrixX3f points = fibonacciSphere(20000, radius);
    const KdTree tree(points);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    const std::vector<float> curvature = meanCurvature(tree, normals);
    for (std::size_t i = 0; i < curvature.size(); ++i)
        ASSERT_NEAR(curvature[i], 1.0f / radius, 0.05f / radius) << "point " << i;
}

TEST(Curvature, FlippedNormalsFlipTheSignAndPlaneIsFlat) {
    const RowMatrixX3f points = fibonacciSphere(5000, 1.0f);
    const KdTree tree(points);
    const RowMatrixX3f inward = -computeOrientedNormals(tree);
    const std::vector<float> curvature = meanCurvature(tree, inward);
    const double mean = std::accumulate(curvature.begin(), curvature.end(), 0.0) / curvature.size();
    EXPECT_NEAR(mean, -1.0, 0.05);

    const RowMatrixX3f plane = jitteredPlane(40, 1.0f, 0.3f, 2);
    const KdTree planeTree(plane);
    const std::vector<float> flat = meanCurvature(planeTree, computeOrientedNormals(planeTree));
    for (float value : flat) ASSERT_NEAR(value, 0.0f, 1e-4f);
}

TEST(Curvature, CylinderHasHalfTheInverseRadius) {
    // Mean curvature of a cylinder is 1/(2r): checks the mixed-term formula, not just spheres.
    const float radius = 1.5f;
    RowMatrixX3f points(200 * 120, 3);
    for (int a = 0; a < 200; ++a)
        for (int h = 0; h < 120; ++h) {
            const double angle = 2.0 * M_PI * a / 200.0;
            points.row(a * 120 + h) << float(radius * std::cos(angle)), float(radius * std::sin(angle)), h * 0.047f;
        }
    const KdTree tree(points);
    RowMatrixX3f normals(points.rows(), 3);
    for (Eigen::Index i = 0; i < points.rows(); ++i)
        normals.row(i) << points(i, 0) / radius, points(i, 1) / radius, 0.0f;
    const std::vector<float> curvature = meanCurvature(tree, normals);
    for (int a = 0; a < 200; a += 7) {
        const int i = a * 120 + 60;  // away from the open ends
        EXPECT_NEAR(curvature[i], 0.5f / radius, 0.05f * 0.5f / radius);
    }
}

TEST(Normals, BunnyNormalsAreConsistentWithItsMesh) {
    const RowMatrixX3f points = testing::objVertices(testing::kBunnyPath);
    if (points.rows() == 0) GTEST_SKIP() << "glmark2-data is not installed";
    ASSERT_EQ(points.rows(), 34835);
    const KdTree tree(points);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    // Outward on a closed surface: normals point away from the centroid for most points.
    const Eigen::RowVector3f centroid = points.colwise().mean();
    int outward = 0;
    for (Eigen::Index i = 0; i < points.rows(); ++i)
        if (normals.row(i).dot(points.row(i) - centroid) > 0) ++outward;
    EXPECT_GT(outward, 0.85 * points.rows());
    const double spacing = meanSpacing(tree);
    EXPECT_GT(spacing, 0.0);
    const std::vector<float> curvature = meanCurvature(tree, normals);
    for (float value : curvature) ASSERT_TRUE(std::isfinite(value));
}

}  // namespace
}  // namespace mend
