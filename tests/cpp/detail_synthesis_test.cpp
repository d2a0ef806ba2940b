// The detail stage as a whole (paper section 5) on procedural reliefs with known truth: the
// synthesized relief's amplitude, sign, phase and rim continuity.
#include "mend/detail/detail_synthesis.h"

#include "detail_scenes.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace mend {
namespace {

using testing::evaluate;
using testing::Evaluation;
using testing::grooves;
using testing::HeightField;
using testing::HoleScene;
using testing::makeScene;
using testing::randomBumps;
using testing::ripples;
using testing::run;

// ---------------------------------------------------------------- the whole stage

/// The whole stage on one relief, three seeds: the detail ratio averaged over them within
/// [minRatio, 1.25] (the low-pass removal takes the part of the relief a 5-spacing quadric sees,
/// so these flat-patch reliefs keep 0.57-0.75 of it: docs/decisions.md, "Detail amplitude"); per seed the relief's sign
/// (skewness), no step at the rim (within 0.1 |E| of the true surface's own step there) and a non-increasing energy.
void endToEnd(const char* name, const HeightField& height, int expectedSkewSign, double minRatio = 0.6,
              DetailOptions options = {}, double minSkew = 0.3) {
    const HoleScene scene = makeScene(height, 110, 0.01f, 0.2f, 11);
    double meanRatio = 0.0, meanSkew = 0.0;
    const int seeds = 3;
    for (int seed = 1; seed <= seeds; ++seed) {
        options.synthesis.seed = static_cast<uint64_t>(seed);
        const DetailResult result = run(scene, options);
        const Evaluation e = evaluate(scene, result);
        std::printf(
            "[%s seed %d] smooth %lld, units %d, sources %d, iterations %d, energy %.3g -> %.3g, detail ratio %.3f, "
            "skew %.2f (true %.2f), rim step %.3f h (true surface %.3f h), %.0f ms\n",
            name, seed, (long long)scene.smooth.rows(), result.unitCount, result.sourceGridCount, result.iterations,
            result.energy.front(), result.energy.back(), e.detailRatio, e.synthesizedSkew, e.trueSkew, e.rimStep,
            e.trueRimStep, 1e3 * result.timings.total);
        meanRatio += e.detailRatio / seeds;
        EXPECT_GT(e.detailRatio, 0.5 * minRatio) << name << " seed " << seed;
        EXPECT_LT(e.detailRatio, 1.4) << name << " seed " << seed;
        // The skew of one seed moves by up to 0.15 when the patch gains or loses a few points (the
        // grooves' three seeds: 0.36, 0.35, 0.23 with 1205 points, 0.20, 0.45, 0.37 with 1202):
        // each seed must have the truth's sign, their mean the size.
        if (expectedSkewSign != 0) EXPECT_GT(expectedSkewSign * e.synthesizedSkew, 0.0) << name << " seed " << seed;
        meanSkew += expectedSkewSign * e.synthesizedSkew / seeds;
        EXPECT_LT(e.rimStep, e.trueRimStep + 0.1) << name << " seed " << seed;
        for (std::size_t i = 1; i < result.energy.size(); ++i)
            EXPECT_LE(result.energy[i], result.energy[i - 1] * (1.0 + 1e-9));
    }
    std::printf("[%s] mean detail ratio %.3f, mean skew %.2f\n", name, meanRatio, meanSkew);
    EXPECT_GT(meanRatio, minRatio) << name;
    if (expectedSkewSign != 0) EXPECT_GT(meanSkew, minSkew) << name;
    EXPECT_LT(meanRatio, 1.25) << name;
}

// The bumps' region lies more than half a spacing from one quadric, so its smooth patch is the
// polyharmonic spline (MultiLevelRbf): measured mean ratio 0.59 (0.54-0.66 over the seeds),
// 0.65 with one quadric; the benchmark's relief models score better with the spline.
TEST(DetailSynthesis, RandomBumpsKeepTheirAmplitudeAndSign) {
    endToEnd("bumps", randomBumps(0.01f, 1.1f, 1.0f, 7), +1, 0.55);
}
// Dents keep less (the relief channel, height above a 160-neighbour base quadric, keeps ~70% of
// a dense dent field's amplitude before the low-pass removal).
TEST(DetailSynthesis, RandomDentsKeepTheirSign) { endToEnd("dents", randomBumps(0.01f, 1.1f, -1.0f, 8), -1, 0.5); }
TEST(DetailSynthesis, Ripples) { endToEnd("ripples", ripples(0.01f), 0, 0.55); }
// The grooves' skew on the spline patch: -0.23 on one seed (true -0.53), -0.36 on the others.
TEST(DetailSynthesis, Grooves) { endToEnd("grooves", grooves(0.01f), -1, 0.65, {}, 0.2); }

TEST(DetailSynthesis, OneGridOrientationCarriesOrientedReliefInPhase) {
    // Every grid of the hole is oriented along the influence region's principal axis, so that
    // oriented relief continues across the rim in phase: the displacement correlates with the
    // true relief above the smooth patch (each grid's own principal axes, arbitrary for a round
    // neighbourhood, measured 0.16 for ripples on a flat patch; one orientation 0.24-0.28, with
    // the rim loop the detection traces). The grooves are printed, not
    // bounded: over the pipeline's own patch (which already carries them near the rim) they
    // measure 0.04 (docs/decisions.md, DetailSynthesizer frames).
    struct Relief {
        const char* name;
        testing::HeightField height;
    };
    for (const Relief& relief :
         {Relief{"ripples", testing::ripples(0.01f)}, Relief{"grooves", testing::grooves(0.01f)}}) {
        const testing::HoleScene scene = makeScene(relief.height, 110, 0.01f, 0.2f, 11);
        double correlation = 0.0, ratio = 0.0;
        for (int seed = 1; seed <= 3; ++seed) {
            DetailOptions options;
            options.synthesis.seed = static_cast<uint64_t>(seed);
            const testing::Evaluation e = testing::evaluate(scene, testing::run(scene, options));
            correlation += e.phaseCorrelation / 3.0;
            ratio += e.detailRatio / 3.0;
        }
        std::printf("[phase] %s: correlation with the true relief %.3f, detail ratio %.3f\n", relief.name, correlation,
                    ratio);
        if (std::string(relief.name) == "ripples") EXPECT_GT(correlation, 0.2) << relief.name;
        EXPECT_GT(ratio, 0.55) << relief.name;  // after the low-pass removal, as endToEnd
        EXPECT_LT(ratio, 1.25) << relief.name;
    }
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
    // One seed's detail ratio here moves by 0.1 when the smooth patch gains or loses a few of its
    // 1,220 points (the Laplacian's 0.57 -> 0.47 when the resampling's units became local); the
    // smooth patch alone scores 0.07, so 0.4 still tells detail from none.
    for (const DetailResult* r : {&a, &b}) {
        const Evaluation e = evaluate(scene, *r);
        EXPECT_GT(e.detailRatio, 0.4);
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
    const DetailResult a = run(scene);
    const Evaluation ea = evaluate(scene, a);
    std::printf("[uniform ripples] detail ratio %.3f (scale %.2f)\n", ea.detailRatio, a.amplitudeScale);
    EXPECT_GT(a.amplitudeScale, 0.9);
    EXPECT_GT(ea.detailRatio, 0.55);  // after the low-pass removal, as endToEnd
}

TEST(DetailSynthesis, SmallHoleInCalmSurroundingsIsNotRougherThanThem) {
    // Rough far away, calm around a small hole: the sources (the 6000 nearest points) are
    // mostly rough, and the fill must follow the hole's surroundings, not them. The calm disc
    // holds the hole (10 spacings) and its influence ring (about 10 spacings more).
    const float h = 0.01f;
    const HeightField rough = randomBumps(h, 1.1f, 1.0f, 31);
    const Eigen::Vector2f center = Eigen::Vector2f::Constant(0.5f * 109 * h);
    const float calm = 30.0f * h;
    const HeightField field = [rough, center, calm](float x, float y) {
        const float r = (Eigen::Vector2f(x, y) - center).norm() / calm;
        const float t = std::clamp((r - 1.0f) / 0.5f, 0.0f, 1.0f);
        return rough(x, y) * (0.15f + 0.85f * t * t * (3.0f - 2.0f * t));
    };
    const HoleScene scene = makeScene(field, 110, h, 0.1f, 12);
    const DetailResult a = run(scene);
    const Evaluation ea = evaluate(scene, a);
    std::printf("[calm small hole] detail ratio %.3f (scale %.2f)\n", ea.detailRatio, a.amplitudeScale);
    EXPECT_LT(ea.detailRatio, 1.25);
    EXPECT_GT(ea.detailRatio, 0.4);
    EXPECT_LT(a.amplitudeScale, 1.0);
}

TEST(DetailSynthesis, HoleInACalmBandIsAsCalmAsTheBand) {
    // Calm only in a band of 7 spacings around the hole, rough beyond it: the influence ring
    // (about 8 spacings wide) is mostly rough, and the fill must follow the surface right beside
    // the hole, the rim band, not the whole ring.
    const float h = 0.01f, holeRadius = 0.1f;
    const HeightField rough = randomBumps(h, 1.1f, 1.0f, 41);
    const Eigen::Vector2f center = Eigen::Vector2f::Constant(0.5f * 109 * h);
    const float calm = holeRadius + 7.0f * h;
    const HeightField field = [rough, center, calm, h](float x, float y) {
        const float t = std::clamp(((Eigen::Vector2f(x, y) - center).norm() - calm) / (1.5f * h), 0.0f, 1.0f);
        return rough(x, y) * (0.15f + 0.85f * t * t * (3.0f - 2.0f * t));
    };
    const HoleScene scene = makeScene(field, 110, h, holeRadius, 14);
    const DetailResult a = run(scene);
    const Evaluation ea = evaluate(scene, a);
    std::printf("[calm band] detail ratio %.3f (scale %.2f, ring %.3f spacings)\n", ea.detailRatio, a.amplitudeScale,
                a.ringRelief);
    EXPECT_LT(ea.detailRatio, 1.5);
    EXPECT_LT(a.amplitudeScale, 1.0);
}

TEST(DetailSynthesis, SmallHoleTakesNoShapeForRelief) {
    // Undulations 14 spacings long and a hole of radius 4 spacings: over the hole they are
    // shape, which the smooth patch follows, and a 5-spacing window sees them as roughness. The
    // bound's windows are whole on both sides (the patch joined with the input, against the rim
    // band), so they see the same shape and ask for next to no detail, and the fill is not less
    // accurate than the smooth patch.
    const float h = 0.01f, wavelength = 14.0f * h, amplitude = 0.6f * h;
    const HeightField field = [=](float x, float y) {
        return amplitude * std::sin(2.0f * float(M_PI) * x / wavelength) *
               std::sin(2.0f * float(M_PI) * y / wavelength);
    };
    for (unsigned seed : {15u, 16u, 17u}) {
        const HoleScene scene = makeScene(field, 110, h, 4.0f * h, seed);
        const DetailResult a = run(scene);
        double smoothError = 0.0, detailError = 0.0;
        for (Eigen::Index s = 0; s < scene.smooth.rows(); ++s) {
            const float truth = scene.trueHeight[static_cast<std::size_t>(s)];
            smoothError += std::abs(scene.smooth(s, 2) - truth);
            detailError += std::abs(a.displacedPositions(s, 2) - truth);
        }
        smoothError /= double(scene.smooth.rows()), detailError /= double(scene.smooth.rows());
        std::printf("[small hole, long undulations] seed %u: error smooth %.4f, detail %.4f spacings (scale %.2f)\n",
                    seed, smoothError / h, detailError / h, a.amplitudeScale);
        EXPECT_LT(a.amplitudeScale, 0.5) << "seed " << seed;
        EXPECT_LE(detailError, 1.05 * smoothError) << "seed " << seed;
    }
}

TEST(DetailSynthesis, APatchWithNoInsideKeepsItsSmoothShape) {
    // A hole of radius 2.5 spacings in rough relief: every point but one or two of its patch lies
    // within 2 spacings of the input, where the smooth patch is pinned to the rim. It keeps its
    // smooth patch, and says why.
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.1f, 1.0f, 7), 110, 0.01f, 2.5f * 0.01f, 18);
    ASSERT_GT(scene.smooth.rows(), 0);
    const DetailResult a = run(scene);
    EXPECT_EQ(a.amplitudeScale, 0.0);
    EXPECT_NE(a.amplitudeReason.find("no inside"), std::string::npos) << a.amplitudeReason;
    EXPECT_TRUE((a.displacedPositions.array() == scene.smooth.array()).all());
    // A hole of radius 10 spacings in the same relief has an inside, and gets detail.
    const HoleScene large = makeScene(randomBumps(0.01f, 1.1f, 1.0f, 7), 110, 0.01f, 0.1f, 18);
    EXPECT_GT(run(large).amplitudeScale, 0.5);
}

TEST(DetailSynthesis, ASharedInputTextureGivesTheSameFill) {
    // The pipeline computes the input's texture once for all holes (over the union of their
    // detailRegion): given it, a hole's synthesis is bit for bit the one that computes its own.
    const HoleScene scene = makeScene(randomBumps(0.01f, 1.1f, 1.0f, 8), 110, 0.01f, 0.15f, 13);
    const KdTree tree(scene.input);
    const DetailOptions options;
    const std::vector<PointIndex> region = detailRegion(tree, scene.influence, scene.smooth, scene.spacing, options);
    ASSERT_FALSE(region.empty());
    const InputTexture texture = computeInputTexture(scene.input, scene.inputNormals, tree, region, options.texture);
    const DetailResult own = run(scene, options);
    const DetailResult shared = synthesizeDetail(scene.input, scene.inputNormals, tree, scene.influence, scene.smooth,
                                                 scene.smoothNormals, scene.spacing, options, nullptr, &texture);
    ASSERT_GT(own.sourceGridCount, 0);
    EXPECT_EQ(own.sourceGridCount, shared.sourceGridCount);
    ASSERT_EQ(own.displacedPositions.rows(), shared.displacedPositions.rows());
    EXPECT_TRUE((own.displacedPositions.array() == shared.displacedPositions.array()).all());
    EXPECT_GT(own.displacement.size(), 0u);
    // A texture that misses part of the region is refused, not read as zeros.
    std::vector<PointIndex> fewer = region;
    fewer.erase(fewer.begin() + static_cast<std::ptrdiff_t>(region.size() / 2));
    const InputTexture partial = computeInputTexture(scene.input, scene.inputNormals, tree, fewer, options.texture);
    EXPECT_THROW(synthesizeDetail(scene.input, scene.inputNormals, tree, scene.influence, scene.smooth,
                                  scene.smoothNormals, scene.spacing, options, nullptr, &partial),
                 InputError);
}

TEST(DetailSynthesis, LargeCloudSpeed) {
    // 134k input points, a 1,500-point hole.
    const float h = 0.01f;
    const int side = 367;
    const float holeRadius = std::sqrt(1500.0f / float(M_PI)) * h;
    const HoleScene scene = makeScene(randomBumps(h, side * h, 1.0f, 21), side, h, holeRadius, 22);
    const DetailResult result = run(scene);
    const Evaluation e = evaluate(scene, result);
    std::printf(
        "[speed] input %lld, smooth %lld, influence %zu, sources %d, units %d, iterations %d, detail ratio %.3f: "
        "texture %.0f ms, grids %.0f ms, units %.0f ms, synthesis %.0f ms, total %.0f ms\n",
        (long long)scene.input.rows(), (long long)scene.smooth.rows(), scene.influence.size(), result.sourceGridCount,
        result.unitCount, result.iterations, e.detailRatio, 1e3 * result.timings.texture, 1e3 * result.timings.grids,
        1e3 * result.timings.units, 1e3 * result.timings.synthesis, 1e3 * result.timings.total);
    // Speed targets live in bench/run.py, not in timed tests (they flake on a loaded or
    // sanitized build); this test prints the figures and checks the result.
    EXPECT_GT(result.iterations, 0);
}

}  // namespace
}  // namespace mend
