// Procedural reliefs with a hole, completed smooth as the pipeline does it, and the measures
// the detail tests judge a synthesis by. Shared by the detail stage's tests.
#pragma once

#include "mend/detail/detail_synthesis.h"
#include "mend/geometry/normals.h"
#include "mend/geometry/spacing.h"
#include "mend/holes/detect.h"
#include "mend/smooth/smooth_completion.h"

#include "procedural.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>
#include <vector>

namespace mend::testing {

using HeightField = std::function<float(float, float)>;

/// Gaussian bumps of the given sign at random places (about one per 40 spacing^2).
inline HeightField randomBumps(float spacing, float extent, float sign, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> place(0.0f, extent);
    const int count = static_cast<int>(extent * extent / (40.0f * spacing * spacing));
    std::vector<Eigen::Vector2f> centers(static_cast<std::size_t>(count));
    for (auto& c : centers) c = {place(rng), place(rng)};
    const float sigma = 1.5f * spacing, height = 0.8f * spacing;
    return [centers, sigma, height, sign](float x, float y) {
        float z = 0.0f;
        for (const auto& c : centers) {
            const float d2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
            if (d2 < 16.0f * sigma * sigma) z += height * std::exp(-d2 / (2.0f * sigma * sigma));
        }
        return sign * z;
    };
}

inline HeightField ripples(float spacing) {
    const float wavelength = 7.0f * spacing, amplitude = 0.4f * spacing;
    return [=](float x, float y) {
        return amplitude * std::sin(2.0f * float(M_PI) * x / wavelength) *
               std::sin(2.0f * float(M_PI) * y / wavelength);
    };
}

/// Parallel grooves (negative relief) along y, 8 spacings apart.
inline HeightField grooves(float spacing) {
    const float period = 8.0f * spacing, sigma = 1.2f * spacing, depth = 0.8f * spacing;
    return [=](float x, float) {
        const float local = std::fmod(x, period) - 0.5f * period;
        return -depth * std::exp(-local * local / (2.0f * sigma * sigma));
    };
}

/// A height field sampled on a jittered grid with a circular hole, the hole's smooth completion
/// (as the pipeline makes it: detection's loop, then completeHole) and the truth.
struct HoleScene {
    RowMatrixX3f input, inputNormals, smooth, smoothNormals;
    std::vector<int32_t> influence;  // the hole's influence region: the constrained points
    std::vector<float> trueHeight;   // at the smooth points
    Eigen::Vector2f center;
    float holeRadius = 0, spacing = 0;
    HeightField height;
};

/// The smooth completion of the scene's hole: the loop detection finds nearest the centre, its
/// influence region and smooth patch, and the true height under every new point.
inline void completeScene(HoleScene& scene) {
    PointCloud cloud;
    cloud.positions = scene.input;
    cloud.normals = scene.inputNormals;
    const DetectionResult detection = detectHoles(cloud);
    const HoleLoop* hole = nullptr;
    for (const HoleLoop& loop : detection.loops) {
        const float offCenter = (loop.centroid.head<2>().cast<float>() - scene.center).norm();
        if (!loop.isBorder && offCenter < scene.holeRadius &&
            (!hole || offCenter < (hole->centroid.head<2>().cast<float>() - scene.center).norm()))
            hole = &loop;
    }
    if (!hole) throw std::runtime_error("the scene's hole was not detected");
    const KdTree tree(scene.input);
    const HoleCompletion completion = completeHole(tree, scene.inputNormals, {hole->id, hole->points, hole->spacing});
    scene.influence = completion.region.points;
    scene.smooth = completion.patch.points;
    scene.smoothNormals = completion.patch.normals;
    scene.trueHeight.clear();
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s)
        scene.trueHeight.push_back(scene.height(scene.smooth(s, 0), scene.smooth(s, 1)));
}

inline HoleScene makeScene(const HeightField& height, int side, float spacing, float holeRadius, unsigned seed) {
    HoleScene scene;
    scene.height = height;
    scene.holeRadius = holeRadius;
    const RowMatrixX3f grid = testing::jitteredPlane(side, spacing, 0.15f, seed);
    scene.center = Eigen::Vector2f::Constant(0.5f * (side - 1) * spacing);
    std::vector<int> kept;
    for (Eigen::Index i = 0; i < grid.rows(); ++i)
        if ((grid.row(i).head<2>().transpose() - scene.center).norm() > holeRadius) kept.push_back(static_cast<int>(i));
    scene.input.resize(static_cast<Eigen::Index>(kept.size()), 3);
    for (std::size_t r = 0; r < kept.size(); ++r) {
        const Eigen::RowVector3f p = grid.row(kept[r]);
        scene.input.row(static_cast<Eigen::Index>(r)) << p.x(), p.y(), height(p.x(), p.y());
    }
    const KdTree tree(scene.input);
    scene.spacing = static_cast<float>(meanSpacing(tree));
    scene.inputNormals = computeOrientedNormals(tree);
    completeScene(scene);
    return scene;
}

/// Mean RMS residual of z-quadrics fitted over `radius` about the query points (in xy).
inline double quadricRoughness(const RowMatrixX3f& surface, const std::vector<Eigen::Vector2f>& queries, float radius) {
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

inline double skewness(const std::vector<float>& values) {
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

inline Evaluation evaluate(const HoleScene& scene, const DetailResult& result) {
    Evaluation e;
    const float h = scene.spacing;
    RowMatrixX3f synthesized(scene.input.rows() + scene.smooth.rows(), 3), truth(synthesized.rows(), 3);
    synthesized << scene.input, result.displacedPositions;
    truth << scene.input, scene.smooth;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s)
        truth(scene.input.rows() + s, 2) = scene.trueHeight[static_cast<std::size_t>(s)];
    std::vector<Eigen::Vector2f> queries;
    std::vector<float> synthesizedInner, trueInner;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) {
        const float r = (scene.smooth.row(s).head<2>().transpose() - scene.center).norm();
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
        for (std::size_t s = 0; s < n; ++s)
            md += result.displacement[s], mt += scene.trueHeight[s] - scene.smooth(static_cast<Eigen::Index>(s), 2);
        md /= double(n), mt /= double(n);
        double dd = 0.0, tt = 0.0, dt = 0.0;
        for (std::size_t s = 0; s < n; ++s) {
            const double d = result.displacement[s] - md,
                         t = scene.trueHeight[s] - scene.smooth(static_cast<Eigen::Index>(s), 2) - mt;
            dd += d * d, tt += t * t, dt += d * t;
        }
        e.phaseCorrelation = dd > 0.0 && tt > 0.0 ? dt / std::sqrt(dd * tt) : 0.0;
    }
    // Rim step: smooth points within one spacing of the rim against the input points within
    // two spacings of them, synthesized and true.
    const KdTree inputTree(scene.input);
    int counted = 0;
    for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) {
        const float r = (scene.smooth.row(s).head<2>().transpose() - scene.center).norm();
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

inline DetailResult run(const HoleScene& scene, const DetailOptions& options = {}) {
    const KdTree tree(scene.input);
    return synthesizeDetail(scene.input, scene.inputNormals, tree, scene.influence, scene.smooth, scene.smoothNormals,
                            scene.spacing, options);
}

}  // namespace mend::testing
