#include "bench_cases.h"

#include "mend/curvature.h"
#include "mend/normals.h"
#include "mend/spacing.h"

#include <cmath>
#include <random>

namespace mend::bench {

RowMatrixX3f bumpySphere(long n, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::vector<Eigen::Vector3d> centres(60);
    for (auto& centre : centres) centre = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
    RowMatrixX3f points(n, 3);
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (long i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z), phi = golden * i;
        const Eigen::Vector3d direction(r * std::cos(phi), r * std::sin(phi), z);
        double radius = 1.0;
        for (const auto& centre : centres) radius += 0.02 * std::exp(-(direction - centre).squaredNorm() / 0.01);
        points.row(i) = (direction * radius).cast<float>().transpose();
    }
    return points;
}

namespace {

std::string runGeometry(long n, int, StageTimer& timer) {
    const RowMatrixX3f points = bumpySphere(n);
    timer.reset();
    const KdTree tree(points);
    timer.stage("kdtree");
    const Neighborhoods knn = tree.knnSelf(16);
    timer.stage("knn16");
    const double spacing = meanSpacing(knn);
    timer.stage("spacing");
    RowMatrixX3f normals = estimateNormals(points, knn);
    timer.stage("normals");
    orientNormals(points, knn, normals, NormalOptions{}.orientK);
    timer.stage("orient");
    const std::vector<float> curvature = meanCurvature(points, normals, knn);
    timer.stage("curvature");
    return "\"spacing\": " + std::to_string(spacing) + ", \"knn_entries\": " + std::to_string(knn.indices.size());
}

}  // namespace

const std::vector<Case>& cases() {
    static const std::vector<Case> all = {
        {"geometry", runGeometry},
    };
    return all;
}

}  // namespace mend::bench
