// Procedural point clouds with known geometry, shared by the unit tests.
#pragma once

#include "mend/types.h"

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace mend::testing {

/// n points on a sphere of `radius` at the origin, nearly uniform (Fibonacci spiral).
inline RowMatrixX3f fibonacciSphere(int n, float radius) {
    RowMatrixX3f points(n, 3);
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n;
        const double r = std::sqrt(1.0 - z * z);
        const double phi = golden * i;
        points.row(i) << float(radius * r * std::cos(phi)), float(radius * r * std::sin(phi)), float(radius * z);
    }
    return points;
}

/// A jittered grid on the plane z = 0: side x side points with the given spacing.
inline RowMatrixX3f jitteredPlane(int side, float spacing, float jitter, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> offset(-jitter, jitter);
    RowMatrixX3f points(side * side, 3);
    for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x)
            points.row(y * side + x) << x * spacing + offset(rng) * spacing, y * spacing + offset(rng) * spacing, 0.0f;
    return points;
}

/// Vertices ('v' lines) of an OBJ file; empty when the file is missing.
inline RowMatrixX3f objVertices(const std::string& path) {
    std::ifstream in(path);
    std::vector<float> values;
    std::string line;
    while (std::getline(in, line)) {
        if (line.size() < 2 || line[0] != 'v' || line[1] != ' ') continue;
        std::istringstream fields(line.substr(2));
        float x, y, z;
        if (fields >> x >> y >> z) values.insert(values.end(), {x, y, z});
    }
    RowMatrixX3f points(static_cast<Eigen::Index>(values.size() / 3), 3);
    for (Eigen::Index i = 0; i < points.rows(); ++i)
        points.row(i) << values[3 * i], values[3 * i + 1], values[3 * i + 2];
    return points;
}

inline const char* kBunnyPath = "/usr/share/glmark2/models/bunny.obj";

}  // namespace mend::testing
