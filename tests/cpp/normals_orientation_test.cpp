// Issue #23: given normals are checked for a consistent orientation; inconsistent ones are
// re-oriented for the computation (the caller's array is never changed).
#include "mend/geometry/normals.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace mend {
namespace {

/// A Fibonacci sphere of radius 1 and its outward normals.
void sphere(int n, RowMatrixX3f& points, RowMatrixX3f& normals) {
    points.resize(n, 3);
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z);
        const double phi = M_PI * (1.0 + std::sqrt(5.0)) * i;
        points.row(i) << float(r * std::cos(phi)), float(r * std::sin(phi)), float(z);
    }
    normals = points;
}

TEST(NormalsOrientation, ContradictedFractionMeasuresTheFlippedShare) {
    RowMatrixX3f points, normals;
    sphere(4000, points, normals);
    const KdTree tree(points);
    const Neighborhoods neighbors = tree.knnSelf(10);
    EXPECT_EQ(contradictedFraction(normals, neighbors), 0.0);
    std::mt19937 random(7);
    for (double share : {0.02, 0.1, 0.3}) {
        RowMatrixX3f flipped = normals;
        std::bernoulli_distribution flip(share);
        for (Eigen::Index i = 0; i < flipped.rows(); ++i)
            if (flip(random)) flipped.row(i) *= -1.0f;
        EXPECT_NEAR(contradictedFraction(flipped, neighbors), share, 0.02 + 0.25 * share) << share;
    }
}

TEST(NormalsOrientation, TheSampledCheckMeasuresWhatTheFullOneDoes) {
    // Below kOrientationSample points every row is checked: the same figure as the full check;
    // above, a sample of about 65k rows measures the flipped share within 0.003 of the full one
    // (binomial standard error about 0.001 at 10%).
    std::mt19937 random(9);
    for (int n : {4000, 400000}) {
        RowMatrixX3f points, normals;
        sphere(n, points, normals);
        std::bernoulli_distribution flip(0.1);
        for (Eigen::Index i = 0; i < normals.rows(); ++i)
            if (flip(random)) normals.row(i) *= -1.0f;
        const KdTree tree(points);
        const double full = contradictedFraction(normals, tree.knnSelf(10));
        const double sampled = sampledContradictedFraction(tree, normals, 10);
        if (n < static_cast<int>(kOrientationSample)) EXPECT_EQ(sampled, full) << n;
        else EXPECT_NEAR(sampled, full, 0.003) << n;
        EXPECT_GT(full, 0.05) << n;
    }
}

TEST(NormalsOrientation, ConsistentNormalsAreUsedAsGiven) {
    RowMatrixX3f points, normals;
    sphere(3000, points, normals);
    const KdTree tree(points);
    NormalsCheck check;
    const RowMatrixX3f used = normalsForComputation(tree, normals, {}, nullptr, nullptr, &check).get();
    EXPECT_FALSE(check.reoriented);
    EXPECT_EQ(check.contradicted, 0.0);
    EXPECT_TRUE(used.isApprox(normals));
}

TEST(NormalsOrientation, RandomSignsAreReorientedWithTheMajoritySign) {
    RowMatrixX3f points, normals;
    sphere(3000, points, normals);
    RowMatrixX3f given = normals;
    std::mt19937 random(3);
    std::bernoulli_distribution flip(0.4);  // most still point outwards
    for (Eigen::Index i = 0; i < given.rows(); ++i)
        if (flip(random)) given.row(i) *= -1.0f;
    const RowMatrixX3f before = given;
    const KdTree tree(points);
    NormalsCheck check;
    const RowMatrixX3f used = normalsForComputation(tree, given, {}, nullptr, nullptr, &check).get();
    EXPECT_TRUE(check.reoriented);
    EXPECT_GT(check.contradicted, 0.2);
    EXPECT_TRUE(given == before) << "the caller's normals changed";
    int outward = 0;
    for (Eigen::Index i = 0; i < used.rows(); ++i) outward += used.row(i).dot(normals.row(i)) > 0.9f;
    EXPECT_EQ(outward, used.rows());
}

}  // namespace
}  // namespace mend
