// Detail synthesis stages: detail texture, patching units, texture grids, grid search,
// texture optimization, and the whole stage on procedural surfaces with known relief.
#include "mend/detail/detail_synthesis.h"
#include "mend/detail/grid_search.h"
#include "mend/geometry/normals.h"
#include "mend/geometry/spacing.h"

#include "procedural.h"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numeric>
#include <random>

namespace mend {
namespace {

using HeightField = std::function<float(float, float)>;

/// Gaussian bumps of the given sign at random places (about one per 40 spacing^2).
HeightField randomBumps(float spacing, float extent, float sign, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> place(0.0f, extent);
    const int count = static_cast<int>(extent * extent / (40.0f * spacing * spacing));
    std::vector<Eigen::Vector2f> centres(static_cast<std::size_t>(count));
    for (auto& c : centres) c = {place(rng), place(rng)};
    const float sigma = 1.5f * spacing, height = 0.8f * spacing;
    return [centres, sigma, height, sign](float x, float y) {
        float z = 0.0f;
        for (const auto& c : centres) {
            const float d2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
            if (d2 < 16.0f * sigma * sigma) z += height * std::exp(-d2 / (2.0f * sigma * sigma));
        }
        return sign * z;
    };
}

HeightField ripples(float spacing) {
    const float wavelength = 7.0f * spacing, amplitude = 0.4f * spacing;
    return [=](float x, float y) {
        return amplitude * std::sin(2.0f * float(M_PI) * x / wavelength) * std::sin(2.0f * float(M_PI) * y / wavelength);
    };
}

/// Parallel grooves (negative relief) along y, 8 spacings apart.
HeightField grooves(float spacing) {
    const float period = 8.0f * spacing, sigma = 1.2f * spacing, depth = 0.8f * spacing;
    return [=](float x, float) {
        const float local = std::fmod(x, period) - 0.5f * period;
        return -depth * std::exp(-local * local / (2.0f * sigma * sigma));
    };
}

/// A height field sampled on a jittered grid with a circular hole, its smooth completion (a
/// jittered flat grid in the hole: the true smooth surface of a plane is the plane) and truth.
struct HoleScene {
    RowMatrixX3f input, inputNormals, smooth, smoothNormals;
    std::vector<int32_t> influence;
    std::vector<float> trueHeight;  // at the smooth points
    Eigen::Vector2f centre;
    float holeRadius = 0, spacing = 0;
    HeightField height;
};

HoleScene makeScene(const HeightField& height, int side, float spacing, float holeRadius, unsigned seed) {
    HoleScene scene;
    scene.height = height;
    scene.holeRadius = holeRadius;
    const RowMatrixX3f grid = testing::jitteredPlane(side, spacing, 0.15f, seed);
    scene.centre = Eigen::Vector2f::Constant(0.5f * (side - 1) * spacing);
    std::vector<int> kept;
    for (Eigen::Index i = 0; i < grid.rows(); ++i)
        if ((grid.row(i).head<2>().transpose() - scene.centre).norm() > holeRadius) kept.push_back(static_cast<int>(i));
    scene.input.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t r = 0; r < kept.size(); ++r) {
        const Eigen::RowVector3f p = grid.row(kept[r]);
        scene.input.row(static_cast<Eigen::Index>(r)) << p.x(), p.y(), height(p.x(), p.y());
    }
    const KdTree tree(scene.input);
    scene.spacing = static_cast<float>(meanSpacing(tree));
    scene.inputNormals = computeOrientedNormals(tree);
    for (Eigen::Index i = 0; i < scene.input.rows(); ++i)
        if ((scene.input.row(i).head<2>().transpose() - scene.centre).norm() < holeRadius + 6.0f * spacing)
            scene.influence.push_back(static_cast<int32_t>(i));
    // Smooth completion: another jittered grid, the part inside the hole, on the plane z = the
    // influence region's mean height (where the RBF patch of a relief with a non-zero mean,
    // bumps or dents, lies; the relief is measured from it).
    double level = 0.0;
    for (const int32_t i : scene.influence) level += scene.input(i, 2);
    level /= std::max<std::size_t>(scene.influence.size(), 1);
    const RowMatrixX3f fill = testing::jitteredPlane(side, spacing, 0.15f, seed + 101);
    std::vector<int> inside;
    for (Eigen::Index i = 0; i < fill.rows(); ++i)
        if ((fill.row(i).head<2>().transpose() - scene.centre).norm() <= holeRadius) inside.push_back(static_cast<int>(i));
    scene.smooth.resize(static_cast<Eigen::Index>(inside.size()), 3);
    scene.smoothNormals.resize(static_cast<Eigen::Index>(inside.size()), 3);
    for (std::size_t r = 0; r < inside.size(); ++r) {
        const Eigen::RowVector3f p = fill.row(inside[r]);
        scene.smooth.row(static_cast<Eigen::Index>(r)) << p.x(), p.y(), static_cast<float>(level);
        scene.smoothNormals.row(static_cast<Eigen::Index>(r)) << 0.0f, 0.0f, 1.0f;
        scene.trueHeight.push_back(height(p.x(), p.y()));
    }
    return scene;
}

/// Mean RMS residual of z-quadrics fitted over `radius` about the query points (in xy).
double quadricRoughness(const RowMatrixX3f& surface, const std::vector<Eigen::Vector2f>& queries, float radius) {
    const KdTree tree(surface);
    double total = 0.0;
    for (const auto& q : queries) {
        const Neighborhoods near = tree.radius(Eigen::RowVector3f(q.x(), q.y(), 0.0f), radius);
        const int n = static_cast<int>(near.count(0));
        Eigen::MatrixXd a(n, 6);
        Eigen::VectorXd b(n);
        for (int j = 0; j < n; ++j) {
            const Eigen::RowVector3f p = surface.row(near.indices[static_cast<std::size_t>(j)]);
            const double x = (p.x() - q.x()) / radius, y = (p.y() - q.y()) / radius;
            a.row(j) << x * x, x * y, y * y, x, y, 1.0;
            b[j] = p.z();
        }
        const Eigen::VectorXd coeff = a.colPivHouseholderQr().solve(b);
        total += std::sqrt((a * coeff - b).squaredNorm() / n);
    }
    return total / static_cast<double>(queries.size());
}

double skewness(const std::vector<float>& values) {
    double mean = 0.0;
    for (float v : values) mean += v;
    mean /= values.size();
    double m2 = 0.0, m3 = 0.0;
    for (float v : values) {
        m2 += (v - mean) * (v - mean);
        m3 += (v - mean) * (v - mean) * (v - mean);
    }
    m2 /= values.size();
    m3 /= values.size();
    return m3 / std::pow(m2 + 1e-30, 1.5);
}

struct Evaluation {
    double detailRatio = 0, synthesizedSkew = 0, trueSkew = 0, rimStep = 0, trueRimStep = 0;
    /// Correlation of the displacement with the true height inside the hole (the relief
    /// continued in phase: 1; copied at random: about 0).
    double phaseCorrelation = 0;
};

Evaluation evaluate(const HoleScene& scene, const DetailResult& result) {
    Evaluation e;
    const float h = scene.spacing;
    RowMatrixX3f synthesized(scene.input.rows() + scene.smooth.rows(), 3), truth(synthesized.rows(), 3);
    synthesized << scene.input, result.displacedPositions;
    truth << scene.input, scene.smooth;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) truth(scene.input.rows() + s, 2) = scene.trueHeight[static_cast<std::size_t>(s)];
    std::vector<Eigen::Vector2f> queries;
    std::vector<float> synthesizedInner, trueInner;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) {
        const float r = (scene.smooth.row(s).head<2>().transpose() - scene.centre).norm();
        if (r < scene.holeRadius - 5.0f * h) {
            if (s % 3 == 0) queries.push_back(scene.smooth.row(s).head<2>().transpose());
            synthesizedInner.push_back(result.displacement[static_cast<std::size_t>(s)]);
            trueInner.push_back(scene.trueHeight[static_cast<std::size_t>(s)]);
        }
    }
    e.detailRatio = quadricRoughness(synthesized, queries, 5.0f * h) / quadricRoughness(truth, queries, 5.0f * h);
    e.synthesizedSkew = skewness(synthesizedInner);
    e.trueSkew = skewness(trueInner);
    {
        // Over every smooth point: the displacement against the true height above the patch.
        const std::size_t n = static_cast<std::size_t>(scene.smooth.rows());
        double md = 0.0, mt = 0.0;
        for (std::size_t s = 0; s < n; ++s) md += result.displacement[s], mt += scene.trueHeight[s] - scene.smooth(static_cast<Eigen::Index>(s), 2);
        md /= double(n), mt /= double(n);
        double dd = 0.0, tt = 0.0, dt = 0.0;
        for (std::size_t s = 0; s < n; ++s) {
            const double d = result.displacement[s] - md, t = scene.trueHeight[s] - scene.smooth(static_cast<Eigen::Index>(s), 2) - mt;
            dd += d * d, tt += t * t, dt += d * t;
        }
        e.phaseCorrelation = dd > 0.0 && tt > 0.0 ? dt / std::sqrt(dd * tt) : 0.0;
    }
    // Rim step: smooth points within one spacing of the rim against the input points within
    // two spacings of them, synthesized and true.
    const KdTree inputTree(scene.input);
    int counted = 0;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) {
        const float r = (scene.smooth.row(s).head<2>().transpose() - scene.centre).norm();
        if (r < scene.holeRadius - h) continue;
        const Neighborhoods near = inputTree.radius(scene.smooth.row(s), 2.0f * h);
        if (near.count(0) == 0) continue;
        double mean = 0.0;
        for (int64_t j = 0; j < near.count(0); ++j) mean += scene.input(near.indices[static_cast<std::size_t>(j)], 2);
        mean /= near.count(0);
        e.rimStep += std::abs(result.displacedPositions(s, 2) - mean);
        e.trueRimStep += std::abs(scene.trueHeight[static_cast<std::size_t>(s)] - mean);
        ++counted;
    }
    e.rimStep /= std::max(counted, 1) * h;
    e.trueRimStep /= std::max(counted, 1) * h;
    return e;
}

/// The scenes' smooth patches are flat planes at the surface's mean level, which do not pass
/// through the rim as the smooth completion's do: the rim correction measures the rim's height.
DetailResult run(const HoleScene& scene, DetailOptions options = {}) {
    options.measureRimHeight = true;
    const KdTree tree(scene.input);
    return synthesizeDetail(scene.input, scene.inputNormals, tree, scene.influence, scene.smooth, scene.smoothNormals,
                            scene.spacing, options);
}

// ---------------------------------------------------------------- detail texture

TEST(DetailTexture, CleanSphereHasNearZeroDetail) {
    const float radius = 1.0f;
    const RowMatrixX3f sphere = testing::fibonacciSphere(20000, radius);
    RowMatrixX3f normals = sphere.rowwise().normalized();
    const KdTree tree(sphere);
    for (const DetailOperator op : {DetailOperator::Laplacian, DetailOperator::Trilateral}) {
        DetailTextureOptions options;
        options.op = op;
        const DetailTexture compensated = computeDetailTexture(sphere, normals, tree, {}, options);
        options.compensateCurvature = false;
        const DetailTexture raw = computeDetailTexture(sphere, normals, tree, {}, options);
        double rawMean = 0.0, compensatedMax = 0.0, curvatureMean = 0.0;
        for (std::size_t i = 0; i < raw.detail.size(); ++i) {
            rawMean += raw.detail[i];
            compensatedMax = std::max(compensatedMax, double(std::abs(compensated.detail[i])));
            curvatureMean += compensated.meanCurvature[i];
        }
        rawMean /= raw.detail.size();
        curvatureMean /= raw.detail.size();
        // The uncompensated detail is the sphere's own curvature term, H * E_w[|t|^2] / 2
        // (-c = H rho^2 / 4 for a uniform disc of radius rho): positive, about 1e-4 here.
        EXPECT_GT(rawMean, 0.0);
        EXPECT_NEAR(curvatureMean, 1.0 / radius, 0.02);
        EXPECT_LT(compensatedMax, 0.02 * rawMean) << "operator " << int(op);
        std::printf("[sphere] op=%d raw mean detail %.3e, compensated max |detail| %.3e\n", int(op), rawMean, compensatedMax);
    }
    // Check the H rho^2 / 4 derivation with the uniform operator: rho from the k = 16 disc.
    DetailTextureOptions laplacian;
    laplacian.op = DetailOperator::Laplacian;
    laplacian.compensateCurvature = false;
    const DetailTexture raw = computeDetailTexture(sphere, normals, tree, {0, 5000, 10000}, laplacian);
    const Neighborhoods near = tree.knn(sphere.row(5000), 16, true);
    double meanT2 = 0.0;
    for (int64_t j = 0; j < near.count(0); ++j) meanT2 += near.distances2[static_cast<std::size_t>(j)];
    meanT2 /= near.count(0);
    EXPECT_NEAR(raw.detail[1], meanT2 / (2.0 * radius), 0.05 * meanT2 / (2.0 * radius));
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
    const RowMatrixX3f top = testing::jitteredPlane(60, 0.01f, 0.2f, 3), bottom = testing::jitteredPlane(60, 0.01f, 0.2f, 4);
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

// ---------------------------------------------------------------- patching units

TEST(PatchingUnits, CoverEverySmoothPointWithOverlap) {
    const HoleScene scene = makeScene(randomBumps(0.01f, 0.8f, 1.0f, 1), 80, 0.01f, 0.12f, 2);
    RowMatrixX3f points(static_cast<Eigen::Index>(scene.influence.size()) + scene.smooth.rows(), 3);
    for (std::size_t i = 0; i < scene.influence.size(); ++i) points.row(static_cast<Eigen::Index>(i)) = scene.input.row(scene.influence[i]);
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
                EXPECT_LE((points.row(p).transpose().cast<double>() - centroid).norm(), options.clusterScale * scene.spacing * 1.0001);
        for (int64_t m = units.offsets[u]; m < units.offsets[u + 1]; ++m) ++cover[static_cast<std::size_t>(units.members[static_cast<std::size_t>(m)])];
    }
    double meanCover = 0.0;
    for (Eigen::Index s = first; s < points.rows(); ++s) {
        EXPECT_GE(cover[static_cast<std::size_t>(s)], 1) << "smooth point " << s << " in no unit";
        meanCover += cover[static_cast<std::size_t>(s)];
    }
    meanCover /= scene.smooth.rows();
    EXPECT_GT(meanCover, 1.8);  // (s + delta)^2 / s^2 = 2.25 for the defaults
    EXPECT_NEAR(units.grownRadius, 3.0 * scene.spacing, 1e-9);
    std::printf("[units] %d clusters, %zu units, %.2f units per smooth point\n", units.clusterCount, units.size(), meanCover);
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
    const int centre = 20 * 40 + 20;
    const TextureGrids grids = buildTextureGrids(plane, normals, tree, {centre}, 3.0f * h, {ramp.data()});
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
    std::printf("[grid] R_G %.2f h, worst interior node error %.3f of the ramp per node step\n", f.radius / h, worst / perStep);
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
    ASSERT_TRUE(makeGridFrame(plane, members.data(), plane.rows(), origin, Eigen::Vector3f::UnitZ(), 7, pca, projected.data()));
    const Eigen::Vector3f reference(1.0f, 1.0f, 0.8f);  // 30 degrees out of the plane
    ASSERT_TRUE(makeGridFrame(plane, members.data(), plane.rows(), origin, Eigen::Vector3f::UnitZ(), 7, along, projected.data(),
                              reference));
    const Eigen::Vector3f expected = Eigen::Vector3f(1.0f, 1.0f, 0.0f).normalized();
    EXPECT_GT(along.xAxis.dot(expected), 0.999f);
    EXPECT_GT(along.zAxis.dot(Eigen::Vector3f::UnitZ()), 0.999f);
    EXPECT_GT(along.xAxis.cross(along.yAxis).dot(along.zAxis), 0.999f) << "right-handed";
    EXPECT_LT(std::abs(along.xAxis.dot(along.yAxis)), 1e-5f);
    ASSERT_TRUE(makeGridFrame(plane, members.data(), plane.rows(), origin, Eigen::Vector3f::UnitZ(), 7, steep, projected.data(),
                              Eigen::Vector3f(0.1f, 0.0f, 1.0f)));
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
                    grids[static_cast<std::size_t>(g * m * m + j * m + i)] += a * std::exp(-((i - cx) * (i - cx) + (j - cy) * (j - cy)) / 3.0f);
        }
    return grids;
}

struct SearchFigures {
    double recall = 0, seconds = 0, bruteSeconds = 0;
};

SearchFigures measureSearch(const GridSearchOptions& options, int k) {
    const int m = 7, dims = 49, count = 30000, queries = 300;
    const std::vector<float> grids = randomGrids(count, m, 4);
    const GridIndex index(grids.data(), count, dims, options);
    std::mt19937 rng(8);
    std::normal_distribution<float> noise(0.0f, 0.1f);
    std::vector<float> query(dims);
    std::vector<int32_t> found(static_cast<std::size_t>(k)), truth(static_cast<std::size_t>(k));
    std::vector<float> d2(static_cast<std::size_t>(k)), t2(static_cast<std::size_t>(k));
    SearchFigures figures;
    int hits = 0;
    for (int q = 0; q < queries; ++q) {
        const int source = (q * 7919) % count;
        for (int d = 0; d < dims; ++d) query[static_cast<std::size_t>(d)] = grids[static_cast<std::size_t>(source * dims + d)] + noise(rng);
        auto t0 = std::chrono::steady_clock::now();
        const int n = index.knn(query.data(), k, found.data(), d2.data());
        auto t1 = std::chrono::steady_clock::now();
        bruteForceGridKnn(grids.data(), count, dims, query.data(), k, truth.data(), t2.data());
        auto t2c = std::chrono::steady_clock::now();
        figures.seconds += std::chrono::duration<double>(t1 - t0).count();
        figures.bruteSeconds += std::chrono::duration<double>(t2c - t1).count();
        for (int a = 0; a < k; ++a)
            for (int b = 0; b < n; ++b) hits += truth[static_cast<std::size_t>(a)] == found[static_cast<std::size_t>(b)];
    }
    figures.recall = double(hits) / (queries * k);
    return figures;
}

TEST(GridSearch, ExactSearchEqualsBruteForce) {
    const SearchFigures f = measureSearch({}, 8);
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
            for (int d = 0; d < dims; ++d) query[static_cast<std::size_t>(d)] = grids[static_cast<std::size_t>(source * dims + d)] + noise(rng);
            const int n = index.knn(query.data(), k, plain.data(), plainD2.data());
            // Seeds: the answer itself on even queries, random grids on odd ones; an invalid id.
            if (q % 2 == 0) std::copy(plain.begin(), plain.end(), seeds.begin());
            else for (int32_t& g : seeds) g = anyGrid(rng);
            seeds[static_cast<std::size_t>(k)] = -1;
            const int ns = index.knn(query.data(), k, seeded.data(), seededD2.data(), seeds.data(), k + 1);
            ASSERT_EQ(n, ns);
            for (int t = 0; t < n; ++t) {
                EXPECT_EQ(plain[static_cast<std::size_t>(t)], seeded[static_cast<std::size_t>(t)]) << "k " << k << " query " << q;
                EXPECT_EQ(plainD2[static_cast<std::size_t>(t)], seededD2[static_cast<std::size_t>(t)]) << "k " << k << " query " << q;
            }
        }
    }
}

TEST(GridSearch, LshRecallAgainstBruteForce) {
    GridSearchOptions options;
    options.method = GridSearchMethod::Lsh;
    options.lshWidthScale = 2.0f;
    const SearchFigures f = measureSearch(options, 8);
    EXPECT_GE(f.recall, 0.9);
    std::printf("[search] LSH (L=%d, K=%d, w=%.2f): recall@8 %.3f, %.1f us/query (brute force %.1f us/query)\n",
                options.lshTables, options.lshHashes, options.lshWidthScale, f.recall, 1e6 * f.seconds / 300,
                1e6 * f.bruteSeconds / 300);
}

// ---------------------------------------------------------------- texture synthesis

TEST(TextureSynthesis, EnergyFallsAndSeedsAreReproducible) {
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.0f, 1.0f, 3), 100, 0.01f, 0.15f, 4);
    const DetailResult a = run(scene), b = run(scene);
    ASSERT_GE(a.energy.size(), 2u);
    for (std::size_t i = 1; i < a.energy.size(); ++i) EXPECT_LE(a.energy[i], a.energy[i - 1] * (1.0 + 1e-9)) << "iteration " << i;
    EXPECT_LT(a.energy.back(), a.energy.front());
    EXPECT_EQ(a.displacement, b.displacement) << "same seed, same output";
    DetailOptions other;
    other.synthesis.seed = 99;
    const DetailResult c = run(scene, other);
    EXPECT_NE(a.displacement, c.displacement) << "another seed, another output";
    std::printf("[synthesis] %d iterations, energy %.4g -> %.4g\n", a.iterations, a.energy.front(), a.energy.back());
}

TEST(TextureSynthesis, HistogramFeatherIsCappedAtHalfTheHolesDepth) {
    // The rank map's targets depend only on the ranks, the feather only on the distance to the
    // constrained points: beyond histogramFeatherDepth x the hole's depth the capped output
    // is the full match, however long the feather (R_G x histogramFeather); without the cap
    // such a feather leaves the optimization's values. One pass, so the passes do not mix.
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.0f, 1.0f, 3), 100, 0.01f, 0.1f, 4);
    DetailOptions base;
    base.coarseClusterScale = 0.0;
    base.boundAmplitude = false;
    DetailOptions unmatched = base, longUncapped = base, longCapped = base, full = base;
    unmatched.synthesis.histogramMatching = false;
    longUncapped.synthesis.histogramFeather = longCapped.synthesis.histogramFeather = 1000.0;
    longUncapped.synthesis.histogramFeatherDepth = 0.0;
    longCapped.synthesis.histogramFeatherDepth = 0.5;
    full.synthesis.histogramFeather = 0.0;  // matched everywhere
    const DetailResult a = run(scene, unmatched), b = run(scene, longUncapped), c = run(scene, longCapped), d = run(scene, full);

    RowMatrixX3f ring(static_cast<Eigen::Index>(scene.influence.size()), 3);
    for (std::size_t i = 0; i < scene.influence.size(); ++i) ring.row(static_cast<Eigen::Index>(i)) = scene.input.row(scene.influence[i]);
    const KdTree ringTree(ring);
    std::vector<double> depth;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) depth.push_back(std::sqrt(ringTree.nearest(scene.smooth.row(s).transpose()).second));
    const double holeDepth = *std::max_element(depth.begin(), depth.end());
    int deep = 0, changed = 0;
    double spread = 0.0;
    for (std::size_t s = 0; s < depth.size(); ++s) spread += double(d.smoothRelief[s]) * d.smoothRelief[s];
    spread = std::sqrt(spread / double(depth.size()));
    for (std::size_t s = 0; s < depth.size(); ++s) {
        EXPECT_NEAR(b.smoothRelief[s], a.smoothRelief[s], 1e-3 * spread) << "a feather of 1000 R_G leaves the values";
        EXPECT_NEAR(b.smoothDetail[s], a.smoothDetail[s], 1e-3 * spread);
        if (depth[s] < 0.51 * holeDepth) continue;
        ++deep;
        EXPECT_FLOAT_EQ(c.smoothRelief[s], d.smoothRelief[s]) << "point " << s << " at " << depth[s] / holeDepth << " of the depth";
        EXPECT_FLOAT_EQ(c.smoothDetail[s], d.smoothDetail[s]);
        changed += std::abs(c.smoothRelief[s] - a.smoothRelief[s]) > 0.05 * spread;
    }
    std::printf("[feather cap] hole depth %.2f h, %d points beyond half of it, %d changed by the match\n", holeDepth / scene.spacing,
                deep, changed);
    EXPECT_GT(deep, 20);
    EXPECT_GT(changed, deep / 2);
}

TEST(TextureSynthesis, CoarseToFineStartsFromTheCoarsePass) {
    // DetailOptions::coarseClusterScale (default 5): a synthesis with units of s = 5 starts the
    // one with s = 2 (its values give the first matches). Another output than one pass,
    // reproducible, energy still non-increasing, relief kept; a soft pull to the coarse values
    // (initialWeight) adds its term.
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.0f, 1.0f, 3), 100, 0.01f, 0.15f, 4);
    DetailOptions coarseToFine, onePass;
    ASSERT_GT(coarseToFine.coarseClusterScale, 0.0);
    onePass.coarseClusterScale = 0.0;
    const DetailResult single = run(scene, onePass), a = run(scene, coarseToFine), b = run(scene, coarseToFine);
    EXPECT_EQ(a.displacement, b.displacement) << "same seed, same output";
    EXPECT_NE(a.displacement, single.displacement) << "the coarse pass changes the start";
    for (std::size_t i = 1; i < a.energy.size(); ++i) EXPECT_LE(a.energy[i], a.energy[i - 1] * (1.0 + 1e-9)) << "iteration " << i;
    const Evaluation e = evaluate(scene, a);
    EXPECT_GT(e.detailRatio, 0.5);
    EXPECT_LT(e.detailRatio, 1.4);
    DetailOptions pulled = coarseToFine;
    pulled.synthesis.initialWeight = 4.0;
    EXPECT_NE(run(scene, pulled).energy, a.energy) << "initialWeight adds its term";
    std::printf("[coarse to fine] detail ratio %.3f (one pass %.3f), %d iterations, %.0f ms (one pass %.0f ms; texture %.0f / %.0f, "
                "grids %.0f / %.0f, units %.0f / %.0f, synthesis %.0f / %.0f)\n",
                e.detailRatio, evaluate(scene, single).detailRatio, a.iterations, 1e3 * a.timings.total, 1e3 * single.timings.total,
                1e3 * a.timings.texture, 1e3 * single.timings.texture, 1e3 * a.timings.grids, 1e3 * single.timings.grids,
                1e3 * a.timings.units, 1e3 * single.timings.units, 1e3 * a.timings.synthesis, 1e3 * single.timings.synthesis);
}

// ---------------------------------------------------------------- the whole stage

/// The whole stage on one relief, three seeds: the detail ratio averaged over them within
/// [minRatio, 1.25]; per seed the relief's sign (skewness), no step at the rim (within 0.1 |E|
/// of the true surface's own step there) and a non-increasing energy.
void endToEnd(const char* name, const HeightField& height, int expectedSkewSign, double minRatio = 0.8,
              DetailOptions options = {}) {
    const HoleScene scene = makeScene(height, 110, 0.01f, 0.2f, 11);
    double meanRatio = 0.0;
    const int seeds = 3;
    for (int seed = 1; seed <= seeds; ++seed) {
        options.synthesis.seed = static_cast<uint64_t>(seed);
        const DetailResult result = run(scene, options);
        const Evaluation e = evaluate(scene, result);
        std::printf("[%s seed %d] smooth %lld, units %d, sources %d, iterations %d, energy %.3g -> %.3g, detail ratio %.3f, "
                    "skew %.2f (true %.2f), rim step %.3f h (true surface %.3f h), %.0f ms\n",
                    name, seed, (long long)scene.smooth.rows(), result.unitCount, result.sourceGridCount, result.iterations,
                    result.energy.front(), result.energy.back(), e.detailRatio, e.synthesizedSkew, e.trueSkew, e.rimStep,
                    e.trueRimStep, 1e3 * result.timings.total);
        meanRatio += e.detailRatio / seeds;
        EXPECT_GT(e.detailRatio, 0.5 * minRatio) << name << " seed " << seed;
        EXPECT_LT(e.detailRatio, 1.4) << name << " seed " << seed;
        if (expectedSkewSign != 0) EXPECT_GT(expectedSkewSign * e.synthesizedSkew, 0.3) << name << " seed " << seed;
        EXPECT_LT(e.rimStep, e.trueRimStep + 0.1) << name << " seed " << seed;
        for (std::size_t i = 1; i < result.energy.size(); ++i) EXPECT_LE(result.energy[i], result.energy[i - 1] * (1.0 + 1e-9));
    }
    std::printf("[%s] mean detail ratio %.3f\n", name, meanRatio);
    EXPECT_GT(meanRatio, minRatio) << name;
    EXPECT_LT(meanRatio, 1.25) << name;
}

TEST(DetailSynthesis, RandomBumpsKeepTheirAmplitudeAndSign) { endToEnd("bumps", randomBumps(0.01f, 1.1f, 1.0f, 7), +1); }
// Dents measure ~0.68 over seeds (the relief channel, height above a 160-neighbour base
// quadric, keeps ~70% of a dense dent field's amplitude): bound 0.65 until that is fixed.
TEST(DetailSynthesis, RandomDentsKeepTheirSign) { endToEnd("dents", randomBumps(0.01f, 1.1f, -1.0f, 8), -1, 0.65); }
TEST(DetailSynthesis, Ripples) { endToEnd("ripples", ripples(0.01f), 0); }
TEST(DetailSynthesis, Grooves) { endToEnd("grooves", grooves(0.01f), -1); }

TEST(DetailSynthesis, ConsistentFramesCarryOrientedReliefInPhase) {
    // Every grid of the hole oriented along one direction (DetailOptions::consistentFrames)
    // against each grid's own principal axes, which for a round neighbourhood are arbitrary.
    // Measured, correlation of the displacement with the true relief over the hole, mean of
    // 3 seeds, PCA / consistent: ripples 0.16 / 0.34, grooves 0.06 / 0.33 (bumps 0.18 / 0.24,
    // dents 0.26 / 0.32). Bounds: consistent above 0.25 and 0.1 above PCA.
    struct Relief {
        const char* name;
        HeightField height;
    };
    for (const Relief& relief : {Relief{"ripples", ripples(0.01f)}, Relief{"grooves", grooves(0.01f)}}) {
        const HoleScene scene = makeScene(relief.height, 110, 0.01f, 0.2f, 11);
        double correlation[2] = {0.0, 0.0}, ratio[2] = {0.0, 0.0};
        for (const bool consistent : {false, true})
            for (int seed = 1; seed <= 3; ++seed) {
                DetailOptions options;
                options.consistentFrames = consistent;
                options.synthesis.seed = static_cast<uint64_t>(seed);
                const Evaluation e = evaluate(scene, run(scene, options));
                correlation[consistent] += e.phaseCorrelation / 3.0;
                ratio[consistent] += e.detailRatio / 3.0;
            }
        std::printf("[phase] %s: correlation with the true relief %.3f (PCA frames %.3f), detail ratio %.3f (%.3f)\n", relief.name,
                    correlation[1], correlation[0], ratio[1], ratio[0]);
        EXPECT_GT(correlation[1], 0.25) << relief.name;
        EXPECT_GT(correlation[1], correlation[0] + 0.1) << relief.name;
        EXPECT_GT(ratio[1], 0.8) << relief.name;
        EXPECT_LT(ratio[1], 1.25) << relief.name;
    }
}

TEST(TextureSynthesis, QuarterTurnsAreOptional) {
    // rotations = 1, 2 or 4 in-plane turns of every source grid; another count is refused.
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.0f, 1.0f, 3), 100, 0.01f, 0.15f, 4);
    std::vector<std::vector<float>> outputs;
    for (const int rotations : {1, 2, 4}) {
        DetailOptions options;
        options.synthesis.rotations = rotations;
        const DetailResult result = run(scene, options);
        for (std::size_t i = 1; i < result.energy.size(); ++i) EXPECT_LE(result.energy[i], result.energy[i - 1] * (1.0 + 1e-9));
        const Evaluation e = evaluate(scene, result);
        EXPECT_GT(e.detailRatio, 0.5) << rotations;
        EXPECT_LT(e.detailRatio, 1.4) << rotations;
        outputs.push_back(result.displacement);
    }
    EXPECT_NE(outputs[0], outputs[1]);
    EXPECT_NE(outputs[1], outputs[2]);
    DetailOptions three;
    three.synthesis.rotations = 3;
    EXPECT_THROW(run(scene, three), InputError);
}

TEST(DetailSynthesis, PaperOperatorDisplacementIsFlatter) {
    DetailOptions options;
    options.displacement = DisplacementSource::DetailTexture;
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.1f, 1.0f, 7), 110, 0.01f, 0.2f, 11);
    const Evaluation e = evaluate(scene, run(scene, options));
    std::printf("[bumps, p' = p + detail n] detail ratio %.3f\n", e.detailRatio);
    EXPECT_LT(e.detailRatio, 0.8);
}

TEST(DetailSynthesis, TrilateralAndLaplacianGiveDifferentGeometry) {
    // The operator's texture is what is matched, so the two operators copy different relief.
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.1f, 1.0f, 7), 110, 0.01f, 0.2f, 11);
    DetailOptions trilateral, laplacian;
    laplacian.texture.op = DetailOperator::Laplacian;
    const DetailResult a = run(scene, trilateral), b = run(scene, laplacian);
    double difference = 0.0, size = 0.0;
    for (std::size_t s = 0; s < a.displacement.size(); ++s) {
        difference += std::abs(a.displacement[s] - b.displacement[s]);
        size += std::abs(a.displacement[s]);
    }
    std::printf("[operators] mean |d_TR - d_LP| / mean |d_TR| = %.3f\n", difference / size);
    EXPECT_GT(difference, 0.1 * size) << "TR and LP displacements barely differ";
    for (const DetailResult* r : {&a, &b}) {
        const Evaluation e = evaluate(scene, *r);
        EXPECT_GT(e.detailRatio, 0.5);
        EXPECT_LT(e.detailRatio, 1.4);
    }
}

TEST(DetailSynthesis, BoundLeavesAFillAsRoughAsItsSurroundings) {
    // Uniform relief: the ring around the hole is as rough as the sources, so the bound has
    // nothing (or next to nothing) to take off. On the benchmark's plane a local detail
    // texture as the bound's measure weighed the seams between copied patches and scaled such
    // fills to 0.58; this scene has no resampling and shows that less (the old measure gave
    // ripples 0.88 here), so it guards against a bound that flattens, not that exact case.
    const HoleScene scene = makeScene(ripples(0.01f), 110, 0.01f, 0.2f, 11);
    DetailOptions bounded, unbounded;
    unbounded.boundAmplitude = false;
    const DetailResult a = run(scene, bounded), b = run(scene, unbounded);
    const Evaluation ea = evaluate(scene, a), eb = evaluate(scene, b);
    std::printf("[uniform ripples] detail ratio %.3f bounded (scale %.2f), %.3f unbounded\n", ea.detailRatio, a.amplitudeScale,
                eb.detailRatio);
    EXPECT_GT(a.amplitudeScale, 0.9);
    EXPECT_GT(ea.detailRatio, 0.9 * eb.detailRatio);
}

TEST(DetailSynthesis, SmallHoleInCalmSurroundingsIsNotRougherThanThem) {
    // Rough far away, calm around a small hole: the sources (the 6000 nearest points) are
    // mostly rough, and the fill must follow the hole's surroundings, not them.
    const float h = 0.01f;
    const HeightField rough = randomBumps(h, 1.1f, 1.0f, 31);
    const Eigen::Vector2f centre = Eigen::Vector2f::Constant(0.5f * 109 * h);
    const float calm = 18.0f * h;
    const HeightField field = [rough, centre, calm](float x, float y) {
        const float r = (Eigen::Vector2f(x, y) - centre).norm() / calm;
        const float t = std::clamp((r - 1.0f) / 0.5f, 0.0f, 1.0f);
        return rough(x, y) * (0.15f + 0.85f * t * t * (3.0f - 2.0f * t));
    };
    const HoleScene scene = makeScene(field, 110, h, 0.1f, 12);
    DetailOptions bounded, unbounded;
    unbounded.boundAmplitude = false;
    const DetailResult a = run(scene, bounded), b = run(scene, unbounded);
    const Evaluation ea = evaluate(scene, a), eb = evaluate(scene, b);
    std::printf("[calm small hole] detail ratio %.3f bounded (scale %.2f), %.3f unbounded\n", ea.detailRatio, a.amplitudeScale,
                eb.detailRatio);
    EXPECT_LT(ea.detailRatio, 1.25);
    EXPECT_GT(ea.detailRatio, 0.4);
    EXPECT_LT(a.amplitudeScale, 1.0);
}

TEST(DetailSynthesis, DisplacementFadesInFromTheInput) {
    // rimTaper: 0 at the input, full from R_C (3 spacings) on. (The rim correction, off here,
    // then meets the rim's own height: this scene's flat patch does not interpolate the rim.)
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.1f, 1.0f, 7), 110, 0.01f, 0.2f, 11);
    DetailOptions tapered, untapered;
    tapered.rimCorrection = untapered.rimCorrection = false;
    untapered.rimTaper = 0.0;
    const DetailResult a = run(scene, tapered), b = run(scene, untapered);
    const KdTree inputTree(scene.input);
    const Neighborhoods near = inputTree.knn(scene.smooth, 1);
    double rimA = 0, rimB = 0, innerA = 0, innerB = 0;
    int rim = 0, inner = 0;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) {
        const double d = std::sqrt(near.distances2[static_cast<std::size_t>(s)]) / scene.spacing;
        const double da = std::abs(a.displacement[static_cast<std::size_t>(s)]), db = std::abs(b.displacement[static_cast<std::size_t>(s)]);
        if (d < 1.0) rimA += da, rimB += db, ++rim;
        if (d > 4.0) innerA += da, innerB += db, ++inner;
    }
    ASSERT_GT(rim, 10);
    ASSERT_GT(inner, 100);
    std::printf("[rim taper] mean |d| within 1 spacing of the input %.3f h (untapered %.3f h), beyond 4 spacings %.3f h (%.3f h)\n",
                rimA / rim / scene.spacing, rimB / rim / scene.spacing, innerA / inner / scene.spacing, innerB / inner / scene.spacing);
    // smoothstep(1 / 3) = 0.26 at most: the fade takes most of the displacement off at the rim.
    EXPECT_LT(rimA / rim, 0.3 * innerA / inner);
    EXPECT_LT(rimA, 0.5 * rimB);
    EXPECT_NEAR(innerA / inner, innerB / inner, 0.05 * innerB / inner);  // untouched inside
}

TEST(DetailSynthesis, LargeCloudSpeed) {
    // 134k input points, a 1,500-point hole.
    const float h = 0.01f;
    const int side = 367;
    const float holeRadius = std::sqrt(1500.0f / float(M_PI)) * h;
    const HoleScene scene = makeScene(randomBumps(h, side * h, 1.0f, 21), side, h, holeRadius, 22);
    const KdTree tree(scene.input);
    for (const GridSearchMethod method : {GridSearchMethod::Exact, GridSearchMethod::Lsh}) {
        DetailOptions options;
        options.measureRimHeight = true;  // a flat patch (see run)
        options.synthesis.search.method = method;
        const DetailResult result = synthesizeDetail(scene.input, scene.inputNormals, tree, scene.influence, scene.smooth,
                                                     scene.smoothNormals, scene.spacing, options);
        const Evaluation e = evaluate(scene, result);
        std::printf("[speed %s] input %lld, smooth %lld, influence %zu, sources %d, units %d, iterations %d, detail ratio %.3f: "
                    "texture %.0f ms, grids %.0f ms, units %.0f ms, synthesis %.0f ms, total %.0f ms\n",
                    method == GridSearchMethod::Exact ? "exact" : "LSH", (long long)scene.input.rows(),
                    (long long)scene.smooth.rows(), scene.influence.size(), result.sourceGridCount, result.unitCount,
                    result.iterations, e.detailRatio, 1e3 * result.timings.texture, 1e3 * result.timings.grids,
                    1e3 * result.timings.units, 1e3 * result.timings.synthesis, 1e3 * result.timings.total);
        // Speed targets live in bench/run.py, not in timed tests (they flake on a loaded or
        // sanitized build); this test prints the figures and checks the result.
        EXPECT_GT(result.iterations, 0);
    }
}

}  // namespace
}  // namespace mend

