// Smooth completion (multi-level RBF, OpenVDB resampling, several holes) on procedural clouds
// whose true surface, hole and rim are known.
#include "mend/smooth/smooth_completion.h"
#include "mend/smooth/rbf.h"

#include "smooth_scenes.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>

namespace mend {
namespace {

using namespace testing;

TEST(SmoothCompletion, SphereCapIsFilledOnTheSphere) {
    const double angle = 0.4;  // cap of ~470 of 20k points
    const HoledCloud cloud = sphereWithCap(angle);
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    ASSERT_GT(patch.points.rows(), 0);
    double worstRadius = 0, worstNormal = 0, worstTrueNormal = 0;
    const KdTree input(cloud.points);
    const Neighborhoods nearest = input.knn(patch.points, 1);
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const Eigen::Vector3d p = patch.points.row(i).cast<double>().transpose();
        worstRadius = std::max(worstRadius, std::abs(p.norm() - 1.0));
        // No added point outside the hole: inside the cap, up to the rim's own raggedness.
        EXPECT_LT(std::acos(std::clamp(p.z() / p.norm(), -1.0, 1.0)), angle + 0.5 * cloud.spacing);
        // Normals: close to the sphere's everywhere, and across the rim (added points within 2
        // spacings of an input point) close to the nearest input normal: no crease at the seam.
        const Eigen::Vector3d n = patch.normals.row(i).cast<double>().transpose();
        worstTrueNormal = std::max(worstTrueNormal, std::acos(std::clamp(n.dot(p.normalized()), -1.0, 1.0)));
        const Eigen::Vector3d rimNormal = cloud.normals.row(nearest.indices[i]).cast<double>().transpose();
        if (std::sqrt(nearest.distances2[i]) <= 2 * cloud.spacing)
            worstNormal = std::max(worstNormal, std::acos(std::clamp(n.dot(rimNormal), -1.0, 1.0)));
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf(
        "sphere cap: removed %ld, added %ld, region %zu, R %.2f spacings, levels %d, "
        "max |r-1| %.2e, max normal angle: to the sphere's %.2f deg, to the nearest rim normal %.2f deg, "
        "coverage %.4f, density %.3f, min dist %.2f\n",
        long(cloud.removed.rows()), long(patch.points.rows()), stats.regionPoints, stats.offset / stats.spacing,
        stats.rbfLevels, worstRadius, worstTrueNormal * 180 / M_PI, worstNormal * 180 / M_PI, checks.coverage,
        checks.densityRatio, checks.minInputDistance);
    EXPECT_LT(worstRadius, 0.002);  // 0.2% of the radius
    EXPECT_LT(worstTrueNormal * 180 / M_PI, 2.0);
    EXPECT_LT(worstNormal * 180 / M_PI, 10.0);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

/// Mean error of a patch by depth into its hole: at half depth (depth within 0.375-0.625 of the
/// deepest point's) and deep (beyond 0.75 of it); depth and error from the true surface.
struct DepthProfile {
    double half = 0, deep = 0, deepest = 0;
    int halfCount = 0, deepCount = 0;
};

DepthProfile profileByDepth(const ResampledPatch& patch, const std::function<double(const Eigen::Vector3d&)>& depth,
                            const std::function<double(const Eigen::Vector3d&)>& error) {
    DepthProfile out;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i)
        out.deepest = std::max(out.deepest, depth(patch.points.row(i).cast<double>().transpose()));
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const Eigen::Vector3d p = patch.points.row(i).cast<double>().transpose();
        const double t = depth(p) / out.deepest, e = error(p);
        if (t >= 0.375 && t <= 0.625) out.half += e, ++out.halfCount;
        if (t > 0.75) out.deep += e, ++out.deepCount;
    }
    out.half /= std::max(1, out.halfCount);
    out.deep /= std::max(1, out.deepCount);
    return out;
}

TEST(SmoothCompletion, ALargeHoleKeepsItsShapeDeepInside) {
    // Holes several times wider than the finest support (6 spacings; these are 21-37 spacings
    // deep): only the coarse levels reach their middle. On sphere caps and windows round a
    // cylinder the error deep in the hole stays within 1.5x its error at half depth (issue #22
    // item 4), plus 0.02 spacings (the caps' deep error is 0.005: at that level the patch is as
    // exact as its resampling). A torus is no quadric: its patches are reported and held to
    // 1.5 spacings deep (the failure this guards against put large holes 3.6 spacings out);
    // its deep error grows 1.9x on the 0.3 hole (0.14 -> 0.26 spacings), 1.5x on the 0.45 one.
    struct Case {
        const char* name;
        HoledCloud cloud;
        std::function<double(const Eigen::Vector3d&)> depth, error;
    };
    std::vector<Case> cases;
    for (double angle : {0.6, 0.9}) {
        auto depth = [angle](const Eigen::Vector3d& p) {
            return angle - std::acos(std::clamp(p.z() / p.norm(), -1.0, 1.0));
        };
        cases.push_back({angle < 0.7 ? "sphere cap 0.6" : "sphere cap 0.9", sphereWithCap(angle), depth,
                         [](const Eigen::Vector3d& p) { return std::abs(p.norm() - 1.0); }});
    }
    for (double radius : {0.6, 0.9}) {
        // A cylinder of radius 1 along z, length 8, about 40,000 jittered points; a geodesic
        // disc of the given radius cut round (1, 0, 0).
        RowMatrixX3f all(200 * 200, 3), normals(200 * 200, 3);
        std::mt19937 rng(11);
        std::uniform_real_distribution<double> jitter(-0.25, 0.25);
        Eigen::Index row = 0;
        for (int j = 0; j < 200; ++j)
            for (int i = 0; i < 200; ++i) {
                const double a = 2 * M_PI * (i + jitter(rng)) / 200, z = 8.0 * (j + jitter(rng)) / 200 - 4.0;
                all.row(row) << float(std::cos(a)), float(std::sin(a)), float(z);
                normals.row(row++) << float(std::cos(a)), float(std::sin(a)), 0.0f;
            }
        auto depth = [radius](const Eigen::Vector3d& p) {
            return radius - std::hypot(std::atan2(p.y(), p.x()), p.z());
        };
        const HoledCloud cloud = cut(all, normals, depth, Eigen::Vector3d(1, 0, 0), Eigen::Vector3d::UnitX());
        cases.push_back({radius < 0.7 ? "cylinder 0.6" : "cylinder 0.9", cloud, depth,
                         [](const Eigen::Vector3d& p) { return std::abs(std::hypot(p.x(), p.y()) - 1.0); }});
    }
    for (double radius : {0.3, 0.45}) {
        // A torus (R 1, r 0.4), about 60,000 jittered points; a ball of the given radius cut
        // round the outer equator's (1.4, 0, 0): no quadric follows it across the hole.
        const int nu = 400, nv = 150;
        RowMatrixX3f all(nu * nv, 3), normals(nu * nv, 3);
        std::mt19937 rng(13);
        std::uniform_real_distribution<double> jitter(-0.25, 0.25);
        Eigen::Index row = 0;
        for (int j = 0; j < nv; ++j)
            for (int i = 0; i < nu; ++i) {
                const double u = 2 * M_PI * (i + jitter(rng)) / nu, v = 2 * M_PI * (j + jitter(rng)) / nv;
                const Eigen::Vector3d n(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
                const Eigen::Vector3d p = Eigen::Vector3d(std::cos(u), std::sin(u), 0) + 0.4 * n;
                all.row(row) = p.cast<float>().transpose();
                normals.row(row++) = n.cast<float>().transpose();
            }
        const Eigen::Vector3d centre(1.4, 0, 0);
        auto depth = [radius, centre](const Eigen::Vector3d& p) { return radius - (p - centre).norm(); };
        const HoledCloud cloud = cut(all, normals, depth, centre, Eigen::Vector3d::UnitX());
        cases.push_back({radius < 0.4 ? "torus 0.3" : "torus 0.45", cloud, depth, [](const Eigen::Vector3d& p) {
                             return std::abs(std::hypot(std::hypot(p.x(), p.y()) - 1.0, p.z()) - 0.4);
                         }});
    }
    for (const Case& c : cases) {
        HolePatchStats stats;
        const ResampledPatch patch = fill(c.cloud, &stats);
        ASSERT_GT(patch.points.rows(), 0) << c.name;
        const DepthProfile profile = profileByDepth(patch, c.depth, c.error);
        const PatchChecks checks = check(c.cloud, patch);
        std::printf(
            "%s: hole %.1f spacings deep, shape %s, added %ld of %ld; error / spacing at half depth %.3f (%d), "
            "deep %.3f (%d); coverage %.3f\n",
            c.name, profile.deepest / c.cloud.spacing, stats.shape.c_str(), long(patch.points.rows()),
            long(c.cloud.removed.rows()), profile.half / c.cloud.spacing, profile.halfCount,
            profile.deep / c.cloud.spacing, profile.deepCount, checks.coverage);
        if (std::string(c.name).rfind("torus", 0) == 0) EXPECT_LE(profile.deep, 1.5 * c.cloud.spacing) << c.name;
        else EXPECT_LE(profile.deep, 1.5 * profile.half + 0.02 * c.cloud.spacing) << c.name;
        EXPECT_GE(checks.coverage, 0.95) << c.name;
    }
}

TEST(SmoothCompletion, AHoleAcrossADensityChangeGetsTheAreaDensity) {
    // A plane sampled every 1 for x < 0 and every 0.5 for x >= 0 (four times denser), a hole of
    // radius 8 across the change: the truth has the area-weighted mean density (2.5 points per
    // unit area), and so must the fill. The density probes are input points, four in five of them
    // on the dense side: their plain mean density, 3.4, would fill the hole 1.36 times over.
    RowMatrixX3f all(40 * 80 + 80 * 160, 3);
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> jitter(-0.2f, 0.2f);
    Eigen::Index row = 0;
    for (int j = 0; j < 80; ++j)
        for (int i = 0; i < 40; ++i)
            all.row(row++) << -39.5f + float(i) + jitter(rng), -40.0f + float(j) + jitter(rng), 0.0f;
    for (int j = 0; j < 160; ++j)
        for (int i = 0; i < 80; ++i)
            all.row(row++) << 0.25f + 0.5f * (float(i) + jitter(rng)), -40.0f + 0.5f * (float(j) + jitter(rng)), 0.0f;
    const HoledCloud cloud = flatWithRoundHole(all, 8.0);
    const ResampledPatch patch = fill(cloud);
    const PatchChecks checks = check(cloud, patch);
    std::printf("density change: removed %ld, added %ld (%.3f), coverage %.4f\n", long(cloud.removed.rows()),
                long(patch.points.rows()), checks.densityRatio, checks.coverage);
    EXPECT_GE(checks.densityRatio, 0.85);
    EXPECT_LE(checks.densityRatio, 1.15);
    EXPECT_GE(checks.coverage, 0.9);
}

TEST(SmoothCompletion, APatchDoesNotSpreadOverSparseInputBesideTheRim) {
    // A plane sampled every 0.5 within radius 7 and every 2 beyond (a decimated mesh's large
    // triangles next to a dense part), a hole of radius 6: two dense spacings from the rim the
    // input turns sparse. Between its points the zero set runs on over the existing surface;
    // judged at the hole's spacing those crossings are clear of the input and were kept as patch
    // (814 of 1,252 points beyond the rim, over the sparse part), judged at the input's own
    // spacing there they are not (22 of 455 remain, on the step itself, radius 7-8, a gap by the
    // dense side's spacing): at most 5% of the patch.
    std::vector<Eigen::Vector3f> points;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> jitter(-0.1f, 0.1f);
    for (int j = -16; j <= 16; ++j)
        for (int i = -16; i <= 16; ++i) {
            const float x = 0.5f * (float(i) + jitter(rng)), y = 0.5f * (float(j) + jitter(rng));
            if (std::hypot(x, y) < 7.0f) points.emplace_back(x, y, 0.0f);
        }
    for (int j = -20; j <= 20; ++j)
        for (int i = -20; i <= 20; ++i) {
            const float x = 2.0f * (float(i) + jitter(rng)), y = 2.0f * (float(j) + jitter(rng));
            if (std::hypot(x, y) >= 7.0f) points.emplace_back(x, y, 0.0f);
        }
    RowMatrixX3f all(static_cast<Eigen::Index>(points.size()), 3);
    for (std::size_t i = 0; i < points.size(); ++i) all.row(static_cast<Eigen::Index>(i)) = points[i].transpose();
    const HoledCloud cloud = flatWithRoundHole(all, 6.0);
    const ResampledPatch patch = fill(cloud);
    ASSERT_GT(patch.points.rows(), 0);
    int outside = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i)
        outside += std::hypot(patch.points(i, 0), patch.points(i, 1)) > 6.0 + 0.75;  // 1.5 dense spacings
    const PatchChecks checks = check(cloud, patch);
    std::printf("sparse input beside the rim: removed %ld, added %ld, beyond the rim %d, coverage %.4f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), outside, checks.coverage);
    EXPECT_LE(20 * outside, patch.points.rows());
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
}

TEST(SmoothCompletion, PlaneHoleIsFilledFlat) {
    const HoledCloud cloud = fieldWithHole([](double, double) { return 0.0; }, 12, 12);
    const ResampledPatch patch = fill(cloud);
    ASSERT_GT(patch.points.rows(), 0);
    double worstZ = 0, worstNormal = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        worstZ = std::max(worstZ, double(std::abs(patch.points(i, 2))));
        worstNormal = std::max(worstNormal, std::acos(std::clamp(double(patch.normals(i, 2)), -1.0, 1.0)));
        EXPECT_LT(std::hypot(patch.points(i, 0), patch.points(i, 1)), 12.0 + 1.5 * cloud.spacing);  // inside the rim
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf("plane: removed %ld added %ld max |z| %.2e max normal tilt %.3f deg coverage %.4f min dist %.2f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), worstZ, worstNormal * 180 / M_PI,
                checks.coverage, checks.minInputDistance);
    EXPECT_LT(worstZ, 1e-3 * cloud.spacing);
    EXPECT_LT(worstNormal * 180 / M_PI, 0.5);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

TEST(SmoothCompletion, RelievedPlaneGetsApproximatingCoarseLevels) {
    // Ripples of 0.4 spacings over a plane, wavelength 7 spacings, a hole of radius 12: the ring
    // is a quadric plus relief (shape ratio near 1), so the coarser RBF levels approximate and
    // the patch does not carry the rim's ripples into the hole (SmoothCompletionOptions::
    // shapeRegularization). Against interpolating levels: the patch's height above the plane
    // (the relief's mean surface) and its distance to the rippled truth both fall.
    auto ripples = [](double x, double y) { return 0.4 * std::sin(2 * M_PI * x / 7.0) * std::sin(2 * M_PI * y / 7.0); };
    const HoledCloud cloud = fieldWithHole(ripples, 12, 12);
    SmoothCompletionOptions interpolating;
    interpolating.shapeRegularization = 0.0;
    HolePatchStats adaptive, plain;
    const ResampledPatch patch = fill(cloud, &adaptive), reference = fill(cloud, &plain, interpolating);
    ASSERT_GT(patch.points.rows(), 0);
    ASSERT_GT(reference.points.rows(), 0);
    auto measure = [&](const ResampledPatch& p, double& height, double& error) {
        height = error = 0.0;
        for (Eigen::Index i = 0; i < p.points.rows(); ++i) {
            height += std::abs(double(p.points(i, 2)));
            error += std::abs(double(p.points(i, 2)) - ripples(p.points(i, 0), p.points(i, 1)));
        }
        height /= double(p.points.rows()), error /= double(p.points.rows());
    };
    double height, error, plainHeight, plainError;
    measure(patch, height, error);
    measure(reference, plainHeight, plainError);
    std::printf(
        "rippled plane: shape ratio %.2f, coarse regularization %.3f; mean |z| %.3f (interpolating %.3f), "
        "mean error to the ripples %.3f (%.3f) spacings\n",
        adaptive.shapeRatio, adaptive.coarseRegularization, height / cloud.spacing, plainHeight / cloud.spacing,
        error / cloud.spacing, plainError / cloud.spacing);
    EXPECT_LT(adaptive.shapeRatio, 2.0);
    EXPECT_GT(adaptive.coarseRegularization, 0.15);
    EXPECT_EQ(plain.coarseRegularization, 0.0);
    EXPECT_LT(height, 0.8 * plainHeight);
    EXPECT_LT(error, plainError);
    EXPECT_GE(check(cloud, patch).coverage, 0.98);
}

TEST(SmoothCompletion, CurvedCleanShapeKeepsInterpolating) {
    // A clean sphere: the whole ring is no height-field quadric up to a relief it does not
    // have, so the coarse levels keep interpolating and the patch is the same as with the
    // rule off.
    const HoledCloud cloud = sphereWithCap(0.4);
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    SmoothCompletionOptions off;
    off.shapeRegularization = 0.0;
    const ResampledPatch reference = fill(cloud, nullptr, off);
    std::printf("sphere cap: shape ratio %.1f, coarse regularization %.3f\n", stats.shapeRatio,
                stats.coarseRegularization);
    EXPECT_GT(stats.shapeRatio, 3.0);
    EXPECT_EQ(stats.coarseRegularization, 0.0);
    ASSERT_EQ(patch.points.rows(), reference.points.rows());
    EXPECT_TRUE(patch.points == reference.points);
}

TEST(SmoothCompletion, SaddleHoleWithNonPlanarRimFollowsTheSaddle) {
    const double c = 0.02;  // rim height varies by +-2.9 spacings around a hole of radius 12
    auto saddle = [c](double x, double y) { return c * (x * x - y * y); };
    const HoledCloud cloud = fieldWithHole(saddle, 12, 12);
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    ASSERT_GT(patch.points.rows(), 0);
    double worst = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i)
        worst = std::max(worst, std::abs(patch.points(i, 2) - saddle(patch.points(i, 0), patch.points(i, 1))));
    const PatchChecks checks = check(cloud, patch);
    std::printf("saddle: removed %ld added %ld max |z - saddle| %.3e spacings, R %.2f, coverage %.4f, min dist %.2f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), worst / cloud.spacing,
                stats.offset / stats.spacing, checks.coverage, checks.minInputDistance);
    // The rim's normals tilt by up to 25 degrees; quadrics in those tilted frames do not
    // reproduce a saddle exactly: the patch sits ~0.09 spacings low at the centre (3% of the
    // rim's +-2.9 spacings of height).
    EXPECT_LT(worst, 0.15 * cloud.spacing);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

TEST(SmoothCompletion, ElongatedHoleOnACurvedSheet) {
    auto trough = [](double x, double) { return 0.01 * x * x; };
    const HoledCloud cloud = fieldWithHole(trough, 20, 5);
    const ResampledPatch patch = fill(cloud);
    ASSERT_GT(patch.points.rows(), 0);
    double worst = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const double x = patch.points(i, 0), y = patch.points(i, 1);
        worst = std::max(worst, std::abs(patch.points(i, 2) - trough(x, y)));
        EXPECT_LT(std::pow(x / 21.5, 2) + std::pow(y / 6.5, 2), 1.0)
            << "at " << x << " " << y << " " << patch.points(i, 2) << " trough "
            << trough(x, y);  // inside the rim's ellipse
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf("elongated: removed %ld added %ld max |z - trough| %.3e spacings coverage %.4f density %.3f\n",
                long(cloud.removed.rows()), long(patch.points.rows()), worst / cloud.spacing, checks.coverage,
                checks.densityRatio);
    EXPECT_LT(worst, 0.02 * cloud.spacing);
    EXPECT_GE(checks.coverage, 0.98);
    EXPECT_GE(checks.densityRatio, 0.8);
    EXPECT_LE(checks.densityRatio, 1.25);
    EXPECT_GE(checks.minInputDistance, 0.5);
}

TEST(SmoothCompletion, CapOverACutOffThinTipStaysOnTheSurface) {
    const HoledCloud cloud = tongueWithoutItsTip();
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    ASSERT_GT(patch.points.rows(), 0);
    double worst = 0, mean = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const double d = tongueDistance(patch.points.row(i).cast<double>().transpose()) / cloud.spacing;
        worst = std::max(worst, d);
        mean += d / double(patch.points.rows());
    }
    const PatchChecks checks = check(cloud, patch);
    std::printf("tongue tip: region %zu, added %td (removed %td), coverage %.3f, mean %.2f max %.2f spacings\n",
                stats.regionPoints, patch.points.rows(), cloud.removed.rows(), checks.coverage, mean, worst);
    // Measured: mean 0.48, max 3.3 spacings. Without any one of the three measures for thin
    // parts (per-rim-point facing test, one sheet per quadric, no flat zero set) the mean is
    // 1.2-4.1 and the max 5.3-20 spacings: a phantom sheet or a cap through the middle.
    // Coverage is 0.44: the cap closes short of the true tip (issue #5, left open).
    EXPECT_LT(mean, 1.0);
    EXPECT_LT(worst, 4.0);
    EXPECT_GE(checks.minInputDistance, 0.6);
}

TEST(SmoothCompletion, OneQuadricCarriesAQuadricSurfaceAndTheSplineAnyOther) {
    // The tongue's region is an exact ellipsoid: one quadric, which holds it across the missing
    // tip. A smooth swell that no quadric follows (6 spacings high over 40, a hole of radius 18)
    // gets the polyharmonic spline, which continues the ring with the least bending. Measured:
    // 0.23 spacings (0.30 beyond half depth); one quadric and local quadrics on the coarse
    // levels give 0.085 (0.14) on this clean, slowly varying surface, and up to 5x the spline's
    // error on the scans' large holes (docs/decisions.md, "The smooth patch's base").
    HolePatchStats tongue;
    fill(tongueWithoutItsTip(), &tongue);
    EXPECT_EQ(tongue.shape, "quadric");
    EXPECT_LT(tongue.quadricResidual, 0.05);
    auto swell = [](double x, double y) { return 6.0 * std::sin(x / 12.0) * std::cos(y / 15.0); };
    const HoledCloud cloud = fieldWithHole(swell, 18, 18);
    HolePatchStats stats;
    const ResampledPatch patch = fill(cloud, &stats);
    ASSERT_GT(patch.points.rows(), 0);
    double mean = 0, deep = 0, deepCount = 0;
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i) {
        const double x = patch.points(i, 0), y = patch.points(i, 1);
        const double error = std::abs(patch.points(i, 2) - swell(x, y)) / cloud.spacing;
        mean += error / double(patch.points.rows());
        if (std::hypot(x, y) < 9.0) deep += error, deepCount += 1;  // beyond half depth
    }
    deep /= std::max(1.0, deepCount);
    std::printf(
        "swell: shape %s, region %.2f spacings from one quadric; error %.3f spacings, %.3f beyond half depth, "
        "coverage %.3f\n",
        stats.shape.c_str(), stats.quadricResidual, mean, deep, check(cloud, patch).coverage);
    EXPECT_EQ(stats.shape, "spline");
    EXPECT_GT(stats.quadricResidual, 0.5);
    EXPECT_LT(mean, 0.3);
    EXPECT_LT(deep, 1.5 * 0.3);  // within 1.5x the whole patch's bound beyond half depth
    EXPECT_GE(check(cloud, patch).coverage, 0.98);
}

TEST(SmoothCompletion, HoleAcrossACreaseRoundsItWithoutStraySheets) {
    // A convex right-angled edge (the bunny's flat base meeting its body): the floor z = 0
    // (x < 0, facing down) and the wall x = 0 (z > 0, facing +x), with a hole 9 spacings in
    // radius cut across the crease. The patch rounds the corner (a smooth surface cannot
    // hold it): measured 3.3 spacings at most off the L, with or without the hover test,
    // which this clean scene does not need (the bunny's base does: test_completion_quality).
    RowMatrixX3f floor = testing::jitteredPlane(60, 1.0f, 0.25f, 3), wall = testing::jitteredPlane(60, 1.0f, 0.25f, 5);
    std::vector<Eigen::RowVector3f> points, normals;
    for (Eigen::Index i = 0; i < floor.rows(); ++i) {
        const float u = floor(i, 0) - 60.0f, v = floor(i, 1) - 30.0f;  // u in [-60, 0)
        if (u < -0.5f) points.emplace_back(u, v, 0.0f), normals.emplace_back(0.0f, 0.0f, -1.0f);
    }
    for (Eigen::Index i = 0; i < wall.rows(); ++i) {
        const float w = wall(i, 0), v = wall(i, 1) - 30.0f;  // w in [0, 60)
        if (w > 0.5f) points.emplace_back(0.0f, v, w), normals.emplace_back(1.0f, 0.0f, 0.0f);
    }
    RowMatrixX3f all(static_cast<Eigen::Index>(points.size()), 3), allNormals(all.rows(), 3);
    for (std::size_t i = 0; i < points.size(); ++i)
        all.row(Eigen::Index(i)) = points[i], allNormals.row(Eigen::Index(i)) = normals[i];
    const HoledCloud cloud = cut(
        all, allNormals, [](const Eigen::Vector3d& p) { return 9.0 - p.norm(); }, Eigen::Vector3d::Zero(),
        Eigen::Vector3d(1, 0, -1).normalized());
    auto offSurface = [](const Eigen::Vector3d& p) {
        // Distance to the L: the floor for x < 0, the wall for z > 0, the edge line otherwise.
        if (p.x() <= 0 && p.z() <= 0) return -p.z();
        if (p.x() <= 0) return std::min(p.z(), -p.x());
        if (p.z() >= 0) return p.x();
        return std::hypot(p.x(), p.z());
    };
    double worst = 0;
    const ResampledPatch patch = fill(cloud);
    for (Eigen::Index i = 0; i < patch.points.rows(); ++i)
        worst = std::max(worst, offSurface(patch.points.row(i).cast<double>().transpose()));
    std::printf("crease: added %td, farthest %.2f spacings off, coverage %.3f\n", patch.points.rows(),
                worst / cloud.spacing, check(cloud, patch).coverage);
    // A patch that rounds the crease stays within a few spacings of the corner; the flat
    // parts of the hole are covered (the rounded corner's 2-spacing band is not: 0.79).
    EXPECT_LT(worst, 4.0 * cloud.spacing);
    EXPECT_GE(check(cloud, patch).coverage, 0.7);
}

TEST(MultiLevelRbf, InterpolatesItsCentersAndHasTheNormalsSign) {
    const RowMatrixX3f points = testing::fibonacciSphere(3000, 1.0f);
    const RowMatrixX3f normals = points.rowwise().normalized();
    const KdTree tree(points);
    const double spacing = meanSpacing(tree);
    const MultiLevelRbf rbf = MultiLevelRbf::fit(points, normals, spacing);
    ASSERT_GE(rbf.levels(), 2);
    std::vector<float> values;
    RowMatrixX3f gradients;
    rbf.evaluate(points, values, &gradients);
    double worst = 0;
    for (Eigen::Index i = 0; i < points.rows(); ++i)
        worst = std::max(worst, std::abs(double(values[i])) / gradients.row(i).norm());
    std::printf("rbf: %d levels, finest support %.2f spacings, max |f|/|grad f| at centres %.2e spacings\n",
                rbf.levels(), rbf.support(rbf.levels() - 1) / spacing, worst / spacing);
    EXPECT_LT(worst, 1e-3 * spacing);
    // Outside positive, inside negative, gradient along the normal.
    EXPECT_GT(rbf.value(Eigen::Vector3f(0, 0, 1.05f)), 0);
    EXPECT_LT(rbf.value(Eigen::Vector3f(0, 0, 0.95f)), 0);
    for (Eigen::Index i = 0; i < points.rows(); i += 97)
        EXPECT_GT(gradients.row(i).normalized().dot(normals.row(i)), 0.99f);
    // Levels: s_1 = 0.75 L_B, halving; the finest in (s0/2, s0].
    EXPECT_NEAR(rbf.support(0), 0.75 * 2 * std::sqrt(3.0), 0.01);
    for (int level = 1; level < rbf.levels(); ++level)
        EXPECT_NEAR(rbf.support(level), rbf.support(level - 1) / 2, 1e-9);
    const double s0 = RbfOptions{}.finestSupport * spacing;
    EXPECT_LE(rbf.support(rbf.levels() - 1), s0 + 1e-9);
    EXPECT_GT(rbf.support(rbf.levels() - 1), s0 / 2);
}

TEST(SmoothCompletion, OverlappingPatchesOfTwoLoopsAreNotStacked) {
    // The same rim given twice (as two loops whose patches cover the same surface): the
    // union is about one patch's worth of points, and no point of one lies within the
    // Poisson-disk radius of a point of the other (without the check: twice the points). The
    // smaller patch is kept whole and the other fills its gaps; the two differ only by their
    // thinning's seed (per hole id), so which is smaller is chance.
    const HoledCloud cloud = sphereWithCap(0.4);
    const KdTree tree(cloud.points);
    const std::vector<HoleToFill> twice = {{0, cloud.loop, 0.0}, {1, cloud.loop, 0.0}};
    const SmoothCompletion doubled = completeHoles(tree, cloud.normals, twice);
    std::size_t alone[2];
    for (int32_t id = 0; id < 2; ++id)
        alone[id] = completeHoles(tree, cloud.normals, {{id, cloud.loop, 0.0}}).holes[0].added;
    ASSERT_GT(alone[0], 100u);
    const std::size_t kept = alone[0] <= alone[1] ? 0 : 1, other = 1 - kept;
    EXPECT_EQ(doubled.holes[kept].added, alone[kept]);
    // The other patch may only fill the first's dart-throw gaps (measured: 19-21 of ~760 points).
    EXPECT_LT(double(doubled.holes[other].added), 0.05 * double(alone[kept]));
    const Eigen::Index first = static_cast<Eigen::Index>(doubled.holes[0].added);
    const RowMatrixX3f firstPoints = doubled.points.topRows(first);
    const KdTree firstTree(firstPoints);
    const RowMatrixX3f secondPoints = doubled.points.bottomRows(doubled.points.rows() - first);
    const Neighborhoods nearest = firstTree.knn(secondPoints, 1);
    for (float d2 : nearest.distances2) EXPECT_GT(std::sqrt(d2), 0.5 * cloud.spacing);
}

TEST(SmoothCompletion, SeveralHolesInParallelMatchSerial) {
    RowMatrixX3f points, normals;
    heightField([](double x, double y) { return 0.01 * (x * x + y * y); }, points, normals);
    auto depth = [](const Eigen::Vector3d& p) {
        return std::max(6.0 - (p.head<2>() - Eigen::Vector2d(-20, 0)).norm(),
                        8.0 - (p.head<2>() - Eigen::Vector2d(20, 5)).norm());
    };
    // Two holes: trace each rim separately.
    const HoledCloud left = cut(points, normals, depth, Eigen::Vector3d(-20, 0, 0), Eigen::Vector3d::UnitZ());
    std::vector<HoleToFill> holes(2);
    for (int32_t index : left.loop) {
        const bool isLeft = left.points(index, 0) < 0;
        holes[isLeft ? 0 : 1].loop.push_back(index);
    }
    holes[0].id = 3, holes[1].id = 5;
    for (HoleToFill& hole : holes) {
        // Re-sort by angle around its own centre.
        const Eigen::Vector2d center = hole.id == 3 ? Eigen::Vector2d(-20, 0) : Eigen::Vector2d(20, 5);
        std::sort(hole.loop.begin(), hole.loop.end(), [&](int32_t a, int32_t b) {
            return std::atan2(left.points(a, 1) - center.y(), left.points(a, 0) - center.x()) <
                   std::atan2(left.points(b, 1) - center.y(), left.points(b, 0) - center.x());
        });
    }
    const KdTree tree(left.points);
    const SmoothCompletion parallel = completeHoles(tree, left.normals, holes);
    SmoothCompletion serial;
    {
        const tbb::global_control oneThread(tbb::global_control::max_allowed_parallelism, 1);
        serial = completeHoles(tree, left.normals, holes);
    }
    ASSERT_EQ(parallel.points.rows(), serial.points.rows());
    EXPECT_TRUE(parallel.points == serial.points);
    EXPECT_EQ(parallel.holeIds, serial.holeIds);
    ASSERT_EQ(parallel.holes.size(), 2u);
    EXPECT_GT(parallel.holes[0].added, 50u);
    EXPECT_GT(parallel.holes[1].added, 100u);
    EXPECT_EQ(parallel.holeIds.front(), 3);
    EXPECT_EQ(parallel.holeIds.back(), 5);
}

TEST(SmoothCompletion, TimeFollowsTheRegionNotTheCloud) {
    // A ~1,500-point hole in a ~134k-point sphere.
    const int n = 134000;
    const double angle = 2.0 * std::asin(std::sqrt(1500.0 / n));  // cap area fraction (1 - cos)/2 = 1500/n
    const HoledCloud cloud = sphereWithCap(angle, n);
    const KdTree tree(cloud.points);
    const std::clock_t cpuStart = std::clock();
    const auto wallStart = std::chrono::steady_clock::now();
    HolePatchStats stats;
    const ResampledPatch patch = completeHole(tree, cloud.normals, {0, cloud.loop, 0.0}, {}, &stats).patch;
    const double cpu = double(std::clock() - cpuStart) / CLOCKS_PER_SEC;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();
    const PatchChecks checks = check(cloud, patch);
    std::printf(
        "134k sphere: removed %ld, added %ld, region %zu, voxels %zu, region %.3fs rbf %.3fs resample %.3fs, "
        "wall %.3fs, process cpu %.3fs, coverage %.4f density %.3f\n",
        long(cloud.removed.rows()), long(patch.points.rows()), stats.regionPoints, stats.voxels, stats.regionSeconds,
        stats.rbfSeconds, stats.resampleSeconds, wall, cpu, checks.coverage, checks.densityRatio);
    EXPECT_GE(checks.coverage, 0.98);
    // The 1 s target is measured by bench/run.py (fill 134,000); timed asserts flake under load.
}

}  // namespace
}  // namespace mend
