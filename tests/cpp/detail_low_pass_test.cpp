// The low-pass part of a displacement (detail/low_pass.h): what a 5-spacing quadric sees of it,
// and its removal.
#include "mend/detail/low_pass.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mend {
namespace {

constexpr float kSpacing = 0.01f;

/// A flat square grid of n x n points at z = 0 with normals +z, offset along x by `x0`.
void grid(int n, float x0, RowMatrixX3f& points, RowMatrixX3f& normals) {
    points.resize(n * n, 3);
    normals.resize(n * n, 3);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            points.row(i * n + j) << x0 + i * kSpacing, j * kSpacing, 0.0f;
            normals.row(i * n + j) << 0.0f, 0.0f, 1.0f;
        }
}

double meanAbs(const std::vector<float>& values) {
    double sum = 0.0;
    for (const float v : values) sum += std::abs(v);
    return sum / double(values.size());
}

struct Scene {
    RowMatrixX3f points, normals, input, inputNormals;
    Scene() {
        grid(30, 0.0f, points, normals);
        grid(10, 1.0f, input, inputNormals);  // far away: no input point in any window
    }
};

TEST(LowPass, ReproducesAQuadricAndIgnoresRelief) {
    const Scene scene;
    const KdTree tree(scene.points), inputTree(scene.input);
    const LowPassOperator lowPass(scene.points, scene.normals, tree, scene.input, scene.inputNormals, inputTree,
                                  5.0f * kSpacing);
    std::vector<float> quadric(scene.points.rows()), relief(scene.points.rows());
    for (Eigen::Index s = 0; s < scene.points.rows(); ++s) {
        const float x = scene.points(s, 0) / kSpacing, y = scene.points(s, 1) / kSpacing;
        quadric[s] = kSpacing * (0.3f + 0.02f * x - 0.01f * y + 0.001f * x * x + 0.0005f * x * y);
        relief[s] = kSpacing * 0.2f * std::cos(3.14159265f * x) * std::cos(3.14159265f * y);  // 2-spacing checks
    }
    // A quadric is its own low-pass part (exact up to float rounding).
    const std::vector<float> lq = lowPass.apply(quadric);
    double worst = 0.0;
    for (std::size_t s = 0; s < lq.size(); ++s) worst = std::max(worst, double(std::abs(lq[s] - quadric[s])));
    EXPECT_LT(worst, 1e-4 * kSpacing);
    // Relief two spacings across is almost invisible to a 5-spacing quadric.
    EXPECT_LT(meanAbs(lowPass.apply(relief)), 0.1 * meanAbs(relief));
    // The removal takes the quadric's part out and leaves the relief.
    std::vector<float> both(quadric.size());
    for (std::size_t s = 0; s < both.size(); ++s) both[s] = quadric[s] + relief[s];
    lowPass.removeFrom(both, 20.0, 200);
    EXPECT_LT(meanAbs(lowPass.apply(both)), 0.1 * meanAbs(lq));
    double kept = 0.0, size = 0.0;
    for (std::size_t s = 0; s < both.size(); ++s) kept += both[s] * relief[s], size += relief[s] * relief[s];
    EXPECT_GT(kept / size, 0.9);
}

TEST(LowPass, FixedInputPointsCountAsZero) {
    // The new points' windows reach over input points at 0: a constant displacement next to them
    // is seen only in part, and L 1 is below 1 at the points nearest the input.
    Scene scene;
    grid(30, 0.3f, scene.input, scene.inputNormals);  // input from x = 0.3, next to the new points (x <= 0.29)
    const KdTree tree(scene.points), inputTree(scene.input);
    const LowPassOperator lowPass(scene.points, scene.normals, tree, scene.input, scene.inputNormals, inputTree,
                                  5.0f * kSpacing);
    const std::vector<float> ones(scene.points.rows(), 1.0f);
    const std::vector<float> l = lowPass.apply(ones);
    const int n = 30;
    EXPECT_NEAR(l[0 * n + 15], 1.0f, 1e-4);  // far from the input: the constant is seen whole
    EXPECT_LT(l[29 * n + 15], 0.9f);         // one spacing from the input: seen in part
    EXPECT_GT(l[29 * n + 15], 0.2f);
}

}  // namespace
}  // namespace mend
