// Constrained texture optimization (paper 5.4): the optimizer's steps on small problems with
// a known answer, and the synthesis as the detail stage runs it.
#include "mend/detail/texture_synthesis.h"
#include "mend/detail/patching_units.h"
#include "mend/detail/texture_grid.h"

#include "detail_scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <numeric>

namespace mend {
namespace {

using testing::evaluate;
using testing::Evaluation;
using testing::HoleScene;
using testing::makeScene;
using testing::randomBumps;
using testing::run;

/// One channel over a hole: the constrained ring (its values known) and the smooth points,
/// their patching units, and source grids of `field` (one value per input point) far from the
/// hole, all oriented along x.
struct Problem {
    RowMatrixX3f positions, normals;
    std::vector<uint8_t> constrained;
    std::vector<float> known;
    PatchingUnits units;
    TextureGrids sources;
    std::size_t ring = 0;
};

Problem makeProblem(const HoleScene& scene, const std::vector<float>& field) {
    Problem problem;
    problem.ring = scene.influence.size();
    const std::size_t count = problem.ring + static_cast<std::size_t>(scene.smooth.rows());
    problem.positions.resize(static_cast<Eigen::Index>(count), 3);
    problem.normals.resize(static_cast<Eigen::Index>(count), 3);
    problem.constrained.assign(count, 0);
    problem.known.assign(count, 0.0f);
    for (std::size_t c = 0; c < problem.ring; ++c) {
        problem.positions.row(static_cast<Eigen::Index>(c)) = scene.input.row(scene.influence[c]);
        problem.normals.row(static_cast<Eigen::Index>(c)) = scene.inputNormals.row(scene.influence[c]);
        problem.constrained[c] = 1;
        problem.known[c] = field[static_cast<std::size_t>(scene.influence[c])];
    }
    problem.positions.bottomRows(scene.smooth.rows()) = scene.smooth;
    problem.normals.bottomRows(scene.smooth.rows()) = scene.smoothNormals;
    problem.units = buildPatchingUnits(problem.positions, static_cast<int32_t>(problem.ring), scene.spacing);
    std::vector<int32_t> centers;
    for (Eigen::Index i = 0; i < scene.input.rows(); i += 7)
        if ((scene.input.row(i).head<2>().transpose() - scene.center).norm() > scene.holeRadius + 10.0f * scene.spacing)
            centers.push_back(static_cast<int32_t>(i));
    TextureGridOptions grid;
    grid.frameReference = Eigen::Vector3f::UnitX();
    const KdTree tree(scene.input);
    problem.sources =
        buildTextureGrids(scene.input, scene.inputNormals, tree, centers, 3.0f * scene.spacing, {field.data()}, grid);
    return problem;
}

/// The scene's heights as the one channel.
std::vector<float> heights(const HoleScene& scene) {
    std::vector<float> z(static_cast<std::size_t>(scene.input.rows()));
    for (Eigen::Index i = 0; i < scene.input.rows(); ++i) z[static_cast<std::size_t>(i)] = scene.input(i, 2);
    return z;
}

TextureOptimizer optimizerOf(const Problem& p, const TextureSynthesisOptions& options = {}) {
    return TextureOptimizer(p.positions, p.normals, p.units, p.constrained, p.known, p.sources, options);
}

const HoleScene& bumpsScene() {
    static const HoleScene scene = makeScene(randomBumps(0.01f, 0.8f, 1.0f, 5), 80, 0.01f, 0.12f, 6);
    return scene;
}

TEST(TextureOptimizer, EStepIsTheWeightedMeanOfTheSamplesAndTheKnownValue) {
    // Every source grid holds the same value v: the samples covering a point are all v, so an
    // unconstrained point becomes v, and a constrained one with known value u becomes
    // (W v + lambda u) / (W + lambda) with W its summed sample weights: between u and v.
    const HoleScene& scene = bumpsScene();
    const float v = 0.25f;
    const Problem p = makeProblem(scene, std::vector<float>(static_cast<std::size_t>(scene.input.rows()), v));
    ASSERT_GT(p.sources.size(), 100u);
    TextureOptimizer optimizer = optimizerOf(p);
    optimizer.initialise();
    const std::vector<float>& x = optimizer.values();
    std::vector<int> covered(x.size(), 0);
    for (std::size_t u = 0; u < p.units.size(); ++u)
        if (optimizer.matches()[u] >= 0)
            for (int64_t m = p.units.offsets[u]; m < p.units.offsets[u + 1]; ++m)
                covered[static_cast<std::size_t>(p.units.members[m])] = 1;
    int checked = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        if (!covered[i]) continue;
        ++checked;
        if (!p.constrained[i]) {
            EXPECT_NEAR(x[i], v, 1e-6f) << "point " << i;
        } else {
            const float lo = std::min(v, p.known[i]), hi = std::max(v, p.known[i]);
            EXPECT_GE(x[i], lo - 1e-6f);
            EXPECT_LE(x[i], hi + 1e-6f);
        }
    }
    EXPECT_GT(checked, 500);
}

TEST(TextureOptimizer, ConstrainedPointsFollowTheirKnownValuesByLambda) {
    const HoleScene& scene = bumpsScene();
    const Problem p = makeProblem(scene, heights(scene));
    auto misfit = [&](double lambda) {
        TextureSynthesisOptions options;
        options.constraintWeight = lambda;
        TextureOptimizer optimizer = optimizerOf(p, options);
        optimizer.initialise();
        double sum = 0.0;
        for (std::size_t c = 0; c < p.ring; ++c) sum += std::abs(optimizer.values()[c] - p.known[c]);
        return sum / double(p.ring);
    };
    // A point's samples weigh about 100 (IRLS weights of well-matched units): lambda 1e6
    // leaves it a ten-thousandth of its way to them.
    const double loose = misfit(0.0), tight = misfit(1e6);
    std::printf("[constraint] mean |x - x^c| on the ring: lambda 0 %.3g, lambda 1e6 %.3g\n", loose, tight);
    EXPECT_LT(tight, 0.01 * loose);
    EXPECT_GT(loose, 0.0);
}

TEST(TextureOptimizer, StepsNeverRaiseTheEnergyAndConverge) {
    const HoleScene& scene = bumpsScene();
    const Problem p = makeProblem(scene, heights(scene));
    TextureOptimizer optimizer = optimizerOf(p);
    optimizer.initialise();
    double energy = optimizer.energy();
    int changed = 1, iterations = 0;
    for (; iterations < 50 && changed > 0; ++iterations) {
        changed = optimizer.mStep();
        optimizer.reweight();
        optimizer.eStep();
        const double next = optimizer.energy();
        EXPECT_LE(next, energy * (1.0 + 1e-9)) << "iteration " << iterations;
        energy = next;
    }
    std::printf("[optimizer] %zu units, %zu sources: converged in %d iterations\n", p.units.size(), p.sources.size(),
                iterations);
    EXPECT_EQ(changed, 0) << "the matches still change after 50 iterations";
}

TEST(TextureOptimizer, TheSeedPicksTheStartOfUnitsWithoutKnownPoints) {
    const HoleScene& scene = bumpsScene();
    Problem p = makeProblem(scene, heights(scene));
    std::fill(p.constrained.begin(), p.constrained.end(), 0);  // nothing known: every start is random
    auto starts = [&](uint64_t seed) {
        TextureSynthesisOptions options;
        options.seed = seed;
        TextureOptimizer optimizer = optimizerOf(p, options);
        optimizer.initialise();
        return optimizer.matches();
    };
    EXPECT_EQ(starts(3), starts(3));
    EXPECT_NE(starts(3), starts(4));
}

TEST(TextureOptimizer, OutputMapsDeepPointsOntoTheSourcesDistribution) {
    // The output's histogram matching fades in from the constrained points over at most half
    // the hole's depth: deeper, each unconstrained value is the sources' quantile of its rank
    // among the blended values, whatever the optimization gave.
    const HoleScene& scene = bumpsScene();
    const Problem p = makeProblem(scene, heights(scene));
    TextureOptimizer optimizer = optimizerOf(p);
    optimizer.initialise();
    const TextureSynthesisResult result = optimizer.output();
    std::vector<int32_t> free;
    for (std::size_t i = 0; i < p.constrained.size(); ++i)
        if (!p.constrained[i]) free.push_back(static_cast<int32_t>(i));
    std::vector<int32_t> order(free.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
        const float va = result.matchedValues[static_cast<std::size_t>(free[static_cast<std::size_t>(a)])];
        const float vb = result.matchedValues[static_cast<std::size_t>(free[static_cast<std::size_t>(b)])];
        return va < vb || (va == vb && a < b);
    });
    std::vector<float> reference(p.sources.values.begin(), p.sources.values.end());
    std::sort(reference.begin(), reference.end());
    // v + (target - v) is target up to the rounding of v.
    float scale = 0.0f;
    for (float v : result.matchedValues) scale = std::max(scale, std::abs(v));
    RowMatrixX3f ring = p.positions.topRows(static_cast<Eigen::Index>(p.ring));
    const KdTree ringTree(ring);
    std::vector<double> depth(free.size());
    for (std::size_t i = 0; i < free.size(); ++i)
        depth[i] = std::sqrt(ringTree.nearest(p.positions.row(free[i]).transpose()).second);
    const double holeDepth = *std::max_element(depth.begin(), depth.end());
    int deep = 0;
    for (std::size_t r = 0; r < order.size(); ++r) {
        const std::size_t i = static_cast<std::size_t>(order[r]);
        if (depth[i] < 0.51 * holeDepth) continue;
        ++deep;
        const double at = (double(r) + 0.5) / double(order.size()) * double(reference.size() - 1);
        const std::size_t lo = static_cast<std::size_t>(at), hi = std::min(lo + 1, reference.size() - 1);
        const float target = static_cast<float>(reference[lo] + (at - double(lo)) * (reference[hi] - reference[lo]));
        EXPECT_NEAR(result.values[static_cast<std::size_t>(free[i])], target, 1e-6f * scale) << "point " << free[i];
    }
    EXPECT_GT(deep, 20);
}

TEST(TextureSynthesis, EnergyFallsAndSeedsAreReproducible) {
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.0f, 1.0f, 3), 100, 0.01f, 0.15f, 4);
    const DetailResult a = run(scene), b = run(scene);
    ASSERT_GE(a.energy.size(), 2u);
    for (std::size_t i = 1; i < a.energy.size(); ++i)
        EXPECT_LE(a.energy[i], a.energy[i - 1] * (1.0 + 1e-9)) << "iteration " << i;
    EXPECT_LT(a.energy.back(), a.energy.front());
    EXPECT_EQ(a.displacement, b.displacement) << "same seed, same output";
    DetailOptions other;
    other.synthesis.seed = 99;
    const DetailResult c = run(scene, other);
    EXPECT_NE(a.displacement, c.displacement) << "another seed, another output";
    std::printf("[synthesis] %d iterations, energy %.4g -> %.4g\n", a.iterations, a.energy.front(), a.energy.back());
}

TEST(TextureSynthesis, CoarseToFineStartsFromTheCoarsePass) {
    // DetailOptions::coarseClusterScale (default 5): a synthesis with units of s = 5 starts the
    // one with s = 2 (its values give the first matches). Another output than one pass,
    // reproducible, energy still non-increasing, relief kept.
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.0f, 1.0f, 3), 100, 0.01f, 0.15f, 4);
    DetailOptions coarseToFine, onePass;
    ASSERT_GT(coarseToFine.coarseClusterScale, 0.0);
    onePass.coarseClusterScale = 0.0;
    const DetailResult single = run(scene, onePass), a = run(scene, coarseToFine), b = run(scene, coarseToFine);
    EXPECT_EQ(a.displacement, b.displacement) << "same seed, same output";
    EXPECT_NE(a.displacement, single.displacement) << "the coarse pass changes the start";
    for (std::size_t i = 1; i < a.energy.size(); ++i)
        EXPECT_LE(a.energy[i], a.energy[i - 1] * (1.0 + 1e-9)) << "iteration " << i;
    const Evaluation e = evaluate(scene, a);
    EXPECT_GT(e.detailRatio, 0.4);  // after the low-pass removal (docs/decisions.md, "Detail amplitude")
    EXPECT_LT(e.detailRatio, 1.4);
    std::printf(
        "[coarse to fine] detail ratio %.3f (one pass %.3f), %d iterations, %.0f ms (one pass %.0f ms; texture %.0f / "
        "%.0f, "
        "grids %.0f / %.0f, units %.0f / %.0f, synthesis %.0f / %.0f)\n",
        e.detailRatio, evaluate(scene, single).detailRatio, a.iterations, 1e3 * a.timings.total,
        1e3 * single.timings.total, 1e3 * a.timings.texture, 1e3 * single.timings.texture, 1e3 * a.timings.grids,
        1e3 * single.timings.grids, 1e3 * a.timings.units, 1e3 * single.timings.units, 1e3 * a.timings.synthesis,
        1e3 * single.timings.synthesis);
}

}  // namespace
}  // namespace mend
