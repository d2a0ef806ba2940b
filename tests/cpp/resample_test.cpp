// resampleHole on its own: the zero set of a known implicit, sampled inside the hole only, at
// the input's density, with normals from the gradient, deterministic for a seed.
#include "mend/smooth/resample.h"
#include "mend/smooth/influence_region.h"
#include "mend/smooth/rbf.h"

#include "smooth_scenes.h"

#include <gtest/gtest.h>

#include <cstdio>

namespace mend {
namespace {

using namespace testing;

/// A unit sphere with its cap z > cos(0.6) cut out, and an implicit fitted to the whole sphere
/// (the true surface in the hole included): what the patch must resample is known.
struct SphereHole {
    HoledCloud cloud;
    MultiLevelRbf truth;
    InfluenceRegion region;
    KdTree tree;

    SphereHole()
        : cloud(sphereWithCap(0.6, 8000)),
          truth(MultiLevelRbf::fit(fibonacciSphere(8000, 1.0f), fibonacciSphere(8000, 1.0f).rowwise().normalized(),
                                   cloud.spacing)),
          region(computeInfluenceRegion(KdTree(cloud.points), cloud.normals, cloud.loop, cloud.spacing)),
          tree(cloud.points) {}
};

const SphereHole& sphereHole() {
    static const SphereHole hole;
    return hole;
}

TEST(Resample, SamplesTheZeroSetInsideTheHoleOnly) {
    const SphereHole& s = sphereHole();
    const ResampledPatch patch = resampleHole(s.truth, s.region, s.tree, s.cloud.normals);
    ASSERT_GT(patch.points.rows(), 0);
    const double h = s.cloud.spacing, capHeight = std::cos(0.6);
    const Neighborhoods nearest = s.tree.knn(patch.points, 1);
    double worstOff = 0.0, closest = 1e9;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const Eigen::Vector3d p = patch.points.row(i).cast<double>().transpose();
        worstOff = std::max(worstOff, std::abs(p.norm() - 1.0));
        closest = std::min(closest, std::sqrt(double(nearest.distances2[static_cast<std::size_t>(i)])));
        EXPECT_GT(p.z(), capHeight - h) << "a sample outside the hole";
        EXPECT_NEAR(patch.normals.row(i).norm(), 1.0f, 1e-5f);
        EXPECT_GT(patch.normals.row(i).cast<double>().dot(p.normalized()), 0.99) << "normal along grad f, outward";
    }
    std::printf(
        "[resample] %td samples for %td removed, %zu voxels, %zu crossings, farthest %.2e off the sphere, "
        "nearest input %.2f spacings\n",
        patch.points.rows(), s.cloud.removed.rows(), patch.voxels, patch.crossings, worstOff, closest / h);
    EXPECT_LT(worstOff, 0.05 * h);        // on f = 0 after the Newton step (f fits the sphere)
    EXPECT_GT(closest, 0.7 * h * 0.999);  // no duplicate of the rim
    EXPECT_GE(patch.crossings, static_cast<std::size_t>(patch.points.rows()));
    // At the input's density: the removed cap held as many points as the patch should.
    EXPECT_NEAR(double(patch.points.rows()) / double(s.cloud.removed.rows()), 1.0, 0.15);
}

TEST(Resample, SeedOrdersTheThinningAndPackingSetsTheDensity) {
    const SphereHole& s = sphereHole();
    ResampleOptions options;
    const ResampledPatch a = resampleHole(s.truth, s.region, s.tree, s.cloud.normals, options);
    const ResampledPatch b = resampleHole(s.truth, s.region, s.tree, s.cloud.normals, options);
    EXPECT_TRUE(a.points == b.points) << "same seed, same samples";
    options.seed = 7;
    const ResampledPatch c = resampleHole(s.truth, s.region, s.tree, s.cloud.normals, options);
    EXPECT_FALSE(a.points.rows() == c.points.rows() && a.points == c.points) << "another seed, other samples";
    EXPECT_NEAR(double(c.points.rows()), double(a.points.rows()), 0.1 * a.points.rows());
    options.diskPacking = 2.0 * ResampleOptions{}.diskPacking;  // disc area doubles: about half the points
    const ResampledPatch sparse = resampleHole(s.truth, s.region, s.tree, s.cloud.normals, options);
    EXPECT_NEAR(double(sparse.points.rows()) / double(a.points.rows()), 0.5, 0.12);
    EXPECT_NEAR(sparse.diskRadius / a.diskRadius, std::sqrt(2.0), 1e-9);
}

/// A flat jittered cloud (spacing 1) with a round hole of radius 12, and an implicit whose zero
/// set is a dish over the hole rising to 0.9 spacings above the input at the rim and staying
/// there beyond it: a fitted surface that runs on past the rim a little off the input.
TEST(Resample, NoSecondLayerOverTheInput) {
    const double radius = 12.0, lift = 0.9;
    RowMatrixX3f all = jitteredPlane(100, 1.0f, 0.25f, 7);
    all.col(0).array() -= 49.5f;
    all.col(1).array() -= 49.5f;
    const HoledCloud cloud = flatWithRoundHole(all, radius);
    auto height = [&](double r) { return lift * std::min(1.0, std::pow(r / radius, 2)); };
    std::vector<Eigen::RowVector3f> dish, dishNormals;
    for (double x = -30; x <= 30; x += 0.5)
        for (double y = -30; y <= 30; y += 0.5) {
            const double r = std::hypot(x, y), slope = r < radius ? 2 * lift * r / (radius * radius) : 0.0;
            dish.emplace_back(float(x), float(y), float(height(r)));
            const Eigen::Vector3d n =
                r > 0 ? Eigen::Vector3d(-slope * x / r, -slope * y / r, 1).normalized() : Eigen::Vector3d::UnitZ();
            dishNormals.push_back(n.cast<float>().transpose());
        }
    RowMatrixX3f dishPoints(static_cast<Eigen::Index>(dish.size()), 3), normals(dishPoints.rows(), 3);
    for (std::size_t i = 0; i < dish.size(); ++i) {
        dishPoints.row(static_cast<Eigen::Index>(i)) = dish[i];
        normals.row(static_cast<Eigen::Index>(i)) = dishNormals[i];
    }
    const MultiLevelRbf surface = MultiLevelRbf::fit(dishPoints, normals, 1.0);
    const KdTree tree(cloud.points);
    const InfluenceRegion region = computeInfluenceRegion(tree, cloud.normals, cloud.loop, cloud.spacing);
    const ResampledPatch patch = resampleHole(surface, region, tree, cloud.normals);
    ASSERT_GT(patch.points.rows(), 0);
    int overInput = 0;
    double widest = 0.0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const double r = std::hypot(patch.points(i, 0), patch.points(i, 1));
        widest = std::max(widest, r);
        // More than a spacing past the rim row (whose points lie up to 1.5 spacings outside the
        // cut): next to the rim a foot's disc would reach back over the hole, so the test leaves
        // that strip alone.
        overInput += r > radius + 2.5;
    }
    std::printf("[resample] dish: %td samples, %d of them over the input, farthest %.1f from the centre\n",
                patch.points.rows(), overInput, widest);
    EXPECT_EQ(overInput, 0);
    // The hole itself is filled: every removed point has a sample within 1.5 spacings.
    const KdTree samples(patch.points);
    const Neighborhoods nearest = samples.knn(cloud.removed, 1);
    int uncovered = 0;
    for (std::size_t i = 0; i < nearest.size(); ++i) uncovered += nearest.distances2[nearest.begin(i)] > 1.5 * 1.5;
    EXPECT_EQ(uncovered, 0);
}

}  // namespace
}  // namespace mend
