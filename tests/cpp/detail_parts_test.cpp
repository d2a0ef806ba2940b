// The detail stage's parts: detail texture (eq. 2), patching units, texture grids (eq. 3) and
// the search for the nearest grids (eqs. 4-5).
#include "mend/detail/detail_texture.h"
#include "mend/detail/grid_search.h"
#include "mend/detail/patching_units.h"
#include "mend/detail/texture_grid.h"

#include "detail_scenes.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <numeric>
#include <random>

namespace mend {
namespace {

using testing::HoleScene;
using testing::makeScene;
using testing::randomBumps;

// ---------------------------------------------------------------- detail texture

TEST(DetailTexture, CleanSphereHasNearZeroDetail) {
    // Without the base surface's term the detail of a sphere would be its own curvature term,
    // H E_w[|t|^2] / 2 (the uniform operator: -c = H rho^2 / 4 for a disc of radius rho,
    // about 1e-4 here): the compensated detail stays within 2% of it.
    const float radius = 1.0f;
    const RowMatrixX3f sphere = testing::fibonacciSphere(20000, radius);
    RowMatrixX3f normals = sphere.rowwise().normalized();
    const KdTree tree(sphere);
    const Neighborhoods near = tree.knn(sphere.row(5000), 16, true);
    double meanT2 = 0.0;
    for (int64_t j = 0; j < near.count(0); ++j) meanT2 += near.distances2[static_cast<std::size_t>(j)];
    meanT2 /= near.count(0);
    const double curvatureTerm = meanT2 / (2.0 * radius);
    for (const DetailOperator op : {DetailOperator::Laplacian, DetailOperator::Trilateral}) {
        DetailTextureOptions options;
        options.op = op;
        const DetailTexture texture = computeDetailTexture(sphere, normals, tree, {}, options);
        double worst = 0.0, curvatureMean = 0.0;
        for (std::size_t i = 0; i < texture.detail.size(); ++i) {
            worst = std::max(worst, double(std::abs(texture.detail[i])));
            curvatureMean += texture.meanCurvature[i];
        }
        curvatureMean /= texture.detail.size();
        EXPECT_NEAR(curvatureMean, 1.0 / radius, 0.02);
        EXPECT_LT(worst, 0.02 * curvatureTerm) << "operator " << int(op);
        std::printf("[sphere] op=%d curvature term %.3e, max |detail| %.3e\n", int(op), curvatureTerm, worst);
    }
}

TEST(DetailTexture, PlaneHasZeroDetail) {
    const RowMatrixX3f plane = testing::jitteredPlane(60, 0.01f, 0.2f, 3);
    RowMatrixX3f normals(plane.rows(), 3);
    normals.rowwise() = Eigen::RowVector3f(0, 0, 1);
    const KdTree tree(plane);
    const DetailTexture texture = computeDetailTexture(plane, normals, tree, {});
    for (std::size_t i = 0; i < texture.detail.size(); ++i) {
        ASSERT_NEAR(texture.detail[i], 0.0f, 1e-7f);
        ASSERT_NEAR(texture.relief[i], 0.0f, 1e-7f);
    }
}

TEST(DetailTexture, ThinPlateHasNoReliefFromItsFarSide) {
    // Two flat sheets 1.5 spacings apart facing away from each other (a thin part such as an
    // ear): the far sheet is within the base fit's 160 neighbours, and a quadric fitted to both
    // would lie between them, giving every point a relief of about 0.75 spacings.
    const RowMatrixX3f top = testing::jitteredPlane(60, 0.01f, 0.2f, 3),
                       bottom = testing::jitteredPlane(60, 0.01f, 0.2f, 4);
    RowMatrixX3f plate(top.rows() + bottom.rows(), 3), normals(plate.rows(), 3);
    plate << top, bottom;
    plate.bottomRows(bottom.rows()).col(2).setConstant(-0.015f);
    normals.topRows(top.rows()).rowwise() = Eigen::RowVector3f(0, 0, 1);
    normals.bottomRows(bottom.rows()).rowwise() = Eigen::RowVector3f(0, 0, -1);
    const KdTree tree(plate);
    const DetailTexture texture = computeDetailTexture(plate, normals, tree, {});
    float worst = 0;
    for (float relief : texture.relief) worst = std::max(worst, std::abs(relief));
    EXPECT_LT(worst, 1e-5f);  // 0.1% of a spacing (float rounding of the flat fit)
}

TEST(DetailTexture, BumpHasPositiveDetailAtItsTop) {
    const float h = 0.01f;
    RowMatrixX3f surface = testing::jitteredPlane(61, h, 0.1f, 5);
    const Eigen::Vector2f top(30 * h, 30 * h);
    int topIndex = 0;
    float best = 1e9f;
    for (Eigen::Index i = 0; i < surface.rows(); ++i) {
        const float d2 = (surface.row(i).head<2>().transpose() - top).squaredNorm();
        surface(i, 2) = 1.0f * h * std::exp(-d2 / (2.0f * 2.0f * h * 2.0f * h));
        if (d2 < best) best = d2, topIndex = static_cast<int>(i);
    }
    const KdTree tree(surface);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    for (const DetailOperator op : {DetailOperator::Laplacian, DetailOperator::Trilateral}) {
        DetailTextureOptions options;
        options.op = op;
        const DetailTexture texture = computeDetailTexture(surface, normals, tree, {topIndex}, options);
        // Positive, and a fraction of the height: a wide bump (8 spacings across) is partly
        // absorbed by the neighbourhood mean and by the base quadric (radius ~4.5 spacings).
        EXPECT_GT(texture.detail[0], 0.03f * h) << "a bump must have positive detail, operator " << int(op);
        EXPECT_GT(texture.relief[0], 0.15f * h);
        std::printf("[bump] op=%d top detail %.3f h, relief %.3f h (bump height 1 h)\n", int(op), texture.detail[0] / h,
                    texture.relief[0] / h);
    }
}

TEST(DetailTexture, ValuesDoNotDependOnTheQueryOrderOrBlocks) {
    // 40,000 queries: the texture is computed in blocks of 16,384, and reversing the query order
    // moves every block boundary; each point's value must stay bit for bit (its neighbours and
    // their curvatures are the same).
    const testing::HeightField bumps = randomBumps(0.01f, 2.0f, 1.0f, 5);
    const RowMatrixX3f grid = testing::jitteredPlane(200, 0.01f, 0.15f, 6);
    RowMatrixX3f points = grid;
    for (Eigen::Index i = 0; i < points.rows(); ++i) points(i, 2) = bumps(points(i, 0), points(i, 1));
    const KdTree tree(points);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    std::vector<PointIndex> forward(static_cast<std::size_t>(points.rows()));
    std::iota(forward.begin(), forward.end(), 0);
    const std::vector<PointIndex> backward(forward.rbegin(), forward.rend());
    const DetailTexture a = computeDetailTexture(points, normals, tree, forward);
    const DetailTexture b = computeDetailTexture(points, normals, tree, backward);
    const std::size_t n = forward.size();
    std::size_t nonZero = 0;
    for (std::size_t i = 0; i < n; ++i) {
        ASSERT_EQ(a.detail[i], b.detail[n - 1 - i]) << i;
        ASSERT_EQ(a.relief[i], b.relief[n - 1 - i]) << i;
        nonZero += a.detail[i] != 0.0f ? 1 : 0;
    }
    EXPECT_GT(nonZero, n / 2);  // the bumps give a texture, not zeros
}

TEST(DetailTexture, ValuesDoNotDependOnWhichOtherPointsAreQueried) {
    // The pipeline evaluates the texture once over the union of the holes' regions: a point's
    // value must be the one it has in a query of its own region alone, also at the region's
    // edge, where its neighbours' curvatures (the w_h weight) come from outside the region.
    const testing::HeightField bumps = randomBumps(0.01f, 1.0f, 1.0f, 9);
    RowMatrixX3f points = testing::jitteredPlane(100, 0.01f, 0.15f, 4);
    for (Eigen::Index i = 0; i < points.rows(); ++i) points(i, 2) = bumps(points(i, 0), points(i, 1));
    const KdTree tree(points);
    const RowMatrixX3f normals = computeOrientedNormals(tree);
    std::vector<PointIndex> left, all;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        all.push_back(static_cast<PointIndex>(i));
        if (points(i, 0) < 0.4f) left.push_back(static_cast<PointIndex>(i));
    }
    const DetailTexture a = computeDetailTexture(points, normals, tree, left);
    const DetailTexture b = computeDetailTexture(points, normals, tree, all);
    std::size_t nonZero = 0;
    for (std::size_t i = 0; i < left.size(); ++i) {
        ASSERT_EQ(a.detail[i], b.detail[static_cast<std::size_t>(left[i])]) << "point " << left[i];
        ASSERT_EQ(a.relief[i], b.relief[static_cast<std::size_t>(left[i])]) << "point " << left[i];
        nonZero += a.detail[i] != 0.0f ? 1 : 0;
    }
    EXPECT_GT(nonZero, left.size() / 2);
}

// ---------------------------------------------------------------- patching units

TEST(PatchingUnits, CoverEverySmoothPointWithOverlap) {
    const HoleScene scene = makeScene(randomBumps(0.01f, 0.8f, 1.0f, 1), 80, 0.01f, 0.12f, 2);
    RowMatrixX3f points(static_cast<Eigen::Index>(scene.influence.size()) + scene.smooth.rows(), 3);
    for (std::size_t i = 0; i < scene.influence.size(); ++i)
        points.row(static_cast<Eigen::Index>(i)) = scene.input.row(scene.influence[i]);
    points.bottomRows(scene.smooth.rows()) = scene.smooth;
    const int32_t first = static_cast<int32_t>(scene.influence.size());
    PatchingUnitOptions options;
    const PatchingUnits units = buildPatchingUnits(points, first, scene.spacing, options);
    std::vector<int> cover(static_cast<std::size_t>(points.rows()), 0);
    for (std::size_t u = 0; u < units.size(); ++u) {
        Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
        int clusterSize = 0;
        for (Eigen::Index p = 0; p < points.rows(); ++p)
            if (units.clusterOfPoint[static_cast<std::size_t>(p)] == units.clusterOfUnit[u]) {
                centroid += points.row(p).transpose().cast<double>();
                ++clusterSize;
            }
        centroid /= clusterSize;
        for (Eigen::Index p = 0; p < points.rows(); ++p)
            if (units.clusterOfPoint[static_cast<std::size_t>(p)] == units.clusterOfUnit[u])
                EXPECT_LE((points.row(p).transpose().cast<double>() - centroid).norm(),
                          options.clusterScale * scene.spacing * 1.0001);
        for (int64_t m = units.offsets[u]; m < units.offsets[u + 1]; ++m)
            ++cover[static_cast<std::size_t>(units.members[static_cast<std::size_t>(m)])];
    }
    double meanCover = 0.0;
    for (Eigen::Index s = first; s < points.rows(); ++s) {
        EXPECT_GE(cover[static_cast<std::size_t>(s)], 1) << "smooth point " << s << " in no unit";
        meanCover += cover[static_cast<std::size_t>(s)];
    }
    meanCover /= scene.smooth.rows();
    EXPECT_GT(meanCover, 1.8);  // (s + delta)^2 / s^2 = 2.25 for the defaults
    EXPECT_NEAR(units.grownRadius, 3.0 * scene.spacing, 1e-9);
    std::printf("[units] %d clusters, %zu units, %.2f units per smooth point\n", units.clusterCount, units.size(),
                meanCover);
}

// ---------------------------------------------------------------- texture grid

TEST(TextureGrid, TiltedPlaneReproducesLinearRamp) {
    const float h = 0.01f;
    const RowMatrixX3f flat = testing::jitteredPlane(40, h, 0.15f, 9);
    const Eigen::Matrix3f tilt = Eigen::AngleAxisf(0.6f, Eigen::Vector3f(1, 2, 0).normalized()).toRotationMatrix();
    const RowMatrixX3f plane = flat * tilt.transpose();
    RowMatrixX3f normals(plane.rows(), 3);
    normals.rowwise() = (tilt * Eigen::Vector3f::UnitZ()).transpose();
    const Eigen::Vector3f slope(3.0f, -1.0f, 0.5f);
    std::vector<float> ramp(static_cast<std::size_t>(plane.rows()));
    for (Eigen::Index i = 0; i < plane.rows(); ++i) ramp[static_cast<std::size_t>(i)] = plane.row(i).dot(slope);
    const KdTree tree(plane);
    const int center = 20 * 40 + 20;
    const TextureGrids grids = buildTextureGrids(plane, normals, tree, {center}, 3.0f * h, {ramp.data()});
    ASSERT_EQ(grids.size(), 1u);
    const GridFrame& f = grids.frames[0];
    EXPECT_GT(f.zAxis.dot(normals.row(0).transpose()), 0.999f);
    const int m = grids.resolution;
    double worst = 0.0;
    // Nodes well inside the support circle (the square's outer nodes lie beyond the circle of
    // R_G and take the value of the nearest points inside it).
    for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i) {
            const float nx = -f.radius + i * f.step, ny = -f.radius + j * f.step;
            if (nx * nx + ny * ny > 0.5f * f.radius * f.radius) continue;
            const Eigen::Vector3f node = f.origin + nx * f.xAxis + ny * f.yAxis;
            worst = std::max(worst, double(std::abs(grids.grid(0, 0)[j * m + i] - node.dot(slope))));
        }
    // Relative to the ramp's change over one node step.
    const double perStep = slope.norm() * f.step;
    EXPECT_LT(worst, 0.25 * perStep);
    std::printf("[grid] R_G %.2f h, worst interior node error %.3f of the ramp per node step\n", f.radius / h,
                worst / perStep);
}

// Each node's stencil holds the k nearest usable members (ties by member order) with Gaussian
// weights: the bucketed search must give exactly what a scan of every member gives.
TEST(TextureGrid, StencilIsTheNearestMembersOfEveryNode) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
    for (int trial = 0; trial < 60; ++trial) {
        const int count = 3 + trial * 5;
        std::vector<float> projected(static_cast<std::size_t>(2 * count));
        std::vector<uint8_t> usable(static_cast<std::size_t>(count), 1);
        for (int q = 0; q < count; ++q) {
            // Some on a lattice (exact ties), the rest anywhere in the unit disc.
            float x = unit(rng), y = unit(rng);
            if (q % 4 == 0) x = std::round(x * 3.0f) / 3.0f, y = std::round(y * 3.0f) / 3.0f;
            const float r = std::hypot(x, y);
            if (r > 1.0f) x /= r, y /= r;
            projected[static_cast<std::size_t>(2 * q)] = x, projected[static_cast<std::size_t>(2 * q + 1)] = y;
            if (trial % 3 == 2 && q % 5 == 1) usable[static_cast<std::size_t>(q)] = 0;
        }
        GridFrame frame;
        frame.radius = 0.0f;
        for (int q = 0; q < count; ++q)
            frame.radius = std::max(frame.radius, std::hypot(projected[static_cast<std::size_t>(2 * q)],
                                                             projected[static_cast<std::size_t>(2 * q + 1)]));
        TextureGridOptions options;
        options.resolution = 3 + trial % 6 * 2;
        frame.step = 2.0f * frame.radius / static_cast<float>(options.resolution - 1);
        const uint8_t* mask = trial % 3 == 2 ? usable.data() : nullptr;
        const GridStencil stencil = makeGridStencil(projected.data(), count, frame, options, mask);
        const int m = options.resolution, per = stencil.perNode;
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i) {
                const float tx = -frame.radius + i * frame.step, ty = -frame.radius + j * frame.step;
                std::vector<std::pair<float, int32_t>> all;
                for (int q = 0; q < count; ++q) {
                    if (mask && !mask[q]) continue;
                    const float dx = projected[static_cast<std::size_t>(2 * q)] - tx,
                                dy = projected[static_cast<std::size_t>(2 * q + 1)] - ty;
                    all.push_back({dx * dx + dy * dy, q});
                }
                std::sort(all.begin(), all.end());
                const std::size_t base = static_cast<std::size_t>((j * m + i) * per);
                for (int t = 0; t < per; ++t) {
                    const int32_t expected =
                        t < static_cast<int>(all.size()) ? all[static_cast<std::size_t>(t)].second : -1;
                    ASSERT_EQ(stencil.slots[base + static_cast<std::size_t>(t)], expected)
                        << "trial " << trial << " node " << i << "," << j << " slot " << t;
                }
            }
    }
}

TEST(TextureGrid, ReferenceDirectionOrientsTheFrame) {
    // TextureGridOptions::frameReference: X = the reference projected onto the tangent plane,
    // Y = Z x X; a reference within 60 degrees of the normal leaves the principal axes.
    const float h = 0.01f;
    const RowMatrixX3f plane = testing::jitteredPlane(30, h, 0.15f, 3);
    RowMatrixX3f normals(plane.rows(), 3);
    normals.rowwise() = Eigen::RowVector3f::UnitZ();
    std::vector<int32_t> members(static_cast<std::size_t>(plane.rows()));
    std::iota(members.begin(), members.end(), 0);
    std::vector<float> projected(2 * members.size());
    const Eigen::Vector3f origin = plane.row(15 * 30 + 15).transpose();
    GridFrame pca, along, steep;
    ASSERT_TRUE(
        makeGridFrame(plane, members.data(), plane.rows(), origin, Eigen::Vector3f::UnitZ(), 7, pca, projected.data()));
    const Eigen::Vector3f reference(1.0f, 1.0f, 0.8f);  // 30 degrees out of the plane
    ASSERT_TRUE(makeGridFrame(plane, members.data(), plane.rows(), origin, Eigen::Vector3f::UnitZ(), 7, along,
                              projected.data(), reference));
    const Eigen::Vector3f expected = Eigen::Vector3f(1.0f, 1.0f, 0.0f).normalized();
    EXPECT_GT(along.xAxis.dot(expected), 0.999f);
    EXPECT_GT(along.zAxis.dot(Eigen::Vector3f::UnitZ()), 0.999f);
    EXPECT_GT(along.xAxis.cross(along.yAxis).dot(along.zAxis), 0.999f) << "right-handed";
    EXPECT_LT(std::abs(along.xAxis.dot(along.yAxis)), 1e-5f);
    ASSERT_TRUE(makeGridFrame(plane, members.data(), plane.rows(), origin, Eigen::Vector3f::UnitZ(), 7, steep,
                              projected.data(), Eigen::Vector3f(0.1f, 0.0f, 1.0f)));
    EXPECT_EQ(steep.xAxis, pca.xAxis) << "a reference near the normal keeps the principal axes";
    EXPECT_EQ(steep.yAxis, pca.yAxis);
}

// ---------------------------------------------------------------- grid search

/// Smooth random 7 x 7 grids (sums of a few Gaussians), like detail grids.
std::vector<float> randomGrids(int count, int m, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> pos(0.0f, float(m - 1)), amp(-1.0f, 1.0f);
    std::vector<float> grids(static_cast<std::size_t>(count * m * m), 0.0f);
    for (int g = 0; g < count; ++g)
        for (int b = 0; b < 3; ++b) {
            const float cx = pos(rng), cy = pos(rng), a = amp(rng);
            for (int j = 0; j < m; ++j)
                for (int i = 0; i < m; ++i)
                    grids[static_cast<std::size_t>(g * m * m + j * m + i)] +=
                        a * std::exp(-((i - cx) * (i - cx) + (j - cy) * (j - cy)) / 3.0f);
        }
    return grids;
}

struct SearchFigures {
    double recall = 0, seconds = 0, bruteSeconds = 0;
};

SearchFigures measureSearch(int k) {
    const int m = 7, dims = 49, count = 30000, queries = 300;
    const std::vector<float> grids = randomGrids(count, m, 4);
    const GridIndex index(grids.data(), count, dims);
    std::mt19937 rng(8);
    std::normal_distribution<float> noise(0.0f, 0.1f);
    std::vector<float> query(dims);
    std::vector<int32_t> found(static_cast<std::size_t>(k)), truth(static_cast<std::size_t>(k));
    std::vector<float> d2(static_cast<std::size_t>(k)), t2(static_cast<std::size_t>(k));
    SearchFigures figures;
    int hits = 0;
    for (int q = 0; q < queries; ++q) {
        const int source = (q * 7919) % count;
        for (int d = 0; d < dims; ++d)
            query[static_cast<std::size_t>(d)] = grids[static_cast<std::size_t>(source * dims + d)] + noise(rng);
        auto t0 = std::chrono::steady_clock::now();
        const int n = index.knn(query.data(), k, found.data(), d2.data());
        auto t1 = std::chrono::steady_clock::now();
        bruteForceGridKnn(grids.data(), count, dims, query.data(), k, truth.data(), t2.data());
        auto t2c = std::chrono::steady_clock::now();
        figures.seconds += std::chrono::duration<double>(t1 - t0).count();
        figures.bruteSeconds += std::chrono::duration<double>(t2c - t1).count();
        for (int a = 0; a < k; ++a)
            for (int b = 0; b < n; ++b)
                hits += truth[static_cast<std::size_t>(a)] == found[static_cast<std::size_t>(b)];
    }
    figures.recall = double(hits) / (queries * k);
    return figures;
}

TEST(GridSearch, ExactSearchEqualsBruteForce) {
    const SearchFigures f = measureSearch(8);
    EXPECT_DOUBLE_EQ(f.recall, 1.0);
    std::printf("[search] exact: recall@8 %.3f, %.1f us/query (brute force %.1f us/query), 30k grids x 49\n", f.recall,
                1e6 * f.seconds / 300, 1e6 * f.bruteSeconds / 300);
}

TEST(GridSearch, SeedsChangeNothingEvenOnTies) {
    // Every grid twice (as a grid equal to its 180-degree rotation is in the database): with
    // an odd k the k-th and (k+1)-th distances are equal, where a seeded search must answer
    // as the walk does; with an even k they differ.
    for (const int k : {7, 8}) {
        const int m = 7, dims = 49, distinct = 3000;
        std::vector<float> grids = randomGrids(distinct, m, 5);
        grids.insert(grids.end(), grids.begin(), grids.end());
        const int count = 2 * distinct;
        const GridIndex index(grids.data(), count, dims);
        std::mt19937 rng(9);
        std::normal_distribution<float> noise(0.0f, 0.1f);
        std::uniform_int_distribution<int32_t> anyGrid(0, count - 1);
        std::vector<float> query(dims);
        std::vector<int32_t> plain(k), seeded(k), seeds(k + 1);
        std::vector<float> plainD2(k), seededD2(k);
        for (int q = 0; q < 200; ++q) {
            const int source = (q * 7919) % count;
            for (int d = 0; d < dims; ++d)
                query[static_cast<std::size_t>(d)] = grids[static_cast<std::size_t>(source * dims + d)] + noise(rng);
            const int n = index.knn(query.data(), k, plain.data(), plainD2.data());
            // Seeds: the answer itself on even queries, random grids on odd ones; an invalid id.
            if (q % 2 == 0) std::copy(plain.begin(), plain.end(), seeds.begin());
            else
                for (int32_t& g : seeds) g = anyGrid(rng);
            seeds[static_cast<std::size_t>(k)] = -1;
            const int ns = index.knn(query.data(), k, seeded.data(), seededD2.data(), seeds.data(), k + 1);
            ASSERT_EQ(n, ns);
            for (int t = 0; t < n; ++t) {
                EXPECT_EQ(plain[static_cast<std::size_t>(t)], seeded[static_cast<std::size_t>(t)])
                    << "k " << k << " query " << q;
                EXPECT_EQ(plainD2[static_cast<std::size_t>(t)], seededD2[static_cast<std::size_t>(t)])
                    << "k " << k << " query " << q;
            }
        }
    }
}

}  // namespace
}  // namespace mend
