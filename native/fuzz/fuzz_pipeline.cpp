// libFuzzer target on the pipeline's entry with tiny clouds: mend::detectHoles and
// mend::fillHoles must return or throw InputError, never crash; a fill keeps the input rows
// first, in order and bit-identical.
//
// Input bytes: byte 0 picks options (k, normals, raw floats or a lattice), then 3 or 6 values
// per point. In lattice mode each coordinate is an int8 step on a 0.1 grid (duplicates,
// collinear and coplanar sets come up often); in raw mode the bytes are float32 (NaN, inf,
// denormals, 1e30 ...). At most 96 points so each run stays in milliseconds.
#include "mend/holes/detect.h"
#include "mend/pipeline.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

void check(bool condition, const char* what) {
    if (!condition) {
        std::fprintf(stderr, "fuzz_pipeline: invariant violated: %s\n", what);
        std::abort();
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const uint8_t mode = data[0];
    const bool raw = mode & 1;
    const bool withNormals = mode & 2;
    const bool fill = mode & 4;
    const int k = 3 + ((mode >> 3) & 7);  // 3 .. 10
    ++data;
    --size;
    const std::size_t valueSize = raw ? sizeof(float) : 1;
    const std::size_t perPoint = (withNormals ? 6 : 3) * valueSize;
    const std::size_t n = std::min<std::size_t>(size / perPoint, 96);

    mend::PointCloud cloud;
    cloud.positions.resize(static_cast<Eigen::Index>(n), 3);
    if (withNormals) cloud.normals.resize(static_cast<Eigen::Index>(n), 3);
    auto value = [&](std::size_t index) -> float {
        if (raw) {
            float v;
            std::memcpy(&v, data + index * sizeof(float), sizeof v);
            return v;
        }
        return static_cast<float>(static_cast<int8_t>(data[index])) * 0.1f;
    };
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t base = i * (withNormals ? 6 : 3);
        for (int c = 0; c < 3; ++c) cloud.positions(static_cast<Eigen::Index>(i), c) = value(base + c);
        if (withNormals)
            for (int c = 0; c < 3; ++c) cloud.normals(static_cast<Eigen::Index>(i), c) = value(base + 3 + c);
    }
    mend::Attribute& label = cloud.addAttribute("label", mend::ScalarType::UInt16, 1);
    for (std::size_t i = 0; i < n; ++i) label.data<uint16_t>()[i] = static_cast<uint16_t>(i);

    try {
        if (!fill) {
            mend::DetectOptions options;
            options.boundary.k = k;
            options.normals.k = k;
            const mend::DetectionResult result = mend::detectHoles(cloud, options);
            check(result.probability.size() == n && result.holeId.size() == n, "one value per point");
            for (float p : result.probability) check(p >= 0.0f && p <= 1.0f, "probability in [0, 1]");
            for (std::size_t i = 0; i < result.loops.size(); ++i)
                check(result.loops[i].id == static_cast<int32_t>(i), "loops[i].id == i");
            for (int32_t id : result.holeId)
                check(id >= -1 && id < static_cast<int32_t>(result.loops.size()), "hole ids name loops");
        } else {
            mend::FillOptions options;
            options.detect.boundary.k = k;
            options.detect.normals.k = k;
            options.select.includeBorders = mode & 64;
            const mend::FillResult result = mend::fillHoles(cloud, options);
            const mend::PointCloud& out = result.cloud;
            check(result.inputPoints == n && out.size() >= n, "every input point is kept");
            check(std::memcmp(out.positions.data(), cloud.positions.data(), n * 3 * sizeof(float)) == 0,
                  "input positions first, in order, bit-identical");
            if (withNormals)
                check(std::memcmp(out.normals.data(), cloud.normals.data(), n * 3 * sizeof(float)) == 0,
                      "input normals bit-identical");
            const mend::Attribute* kept = out.find("label");
            check(kept && std::memcmp(kept->bytes.data(), label.bytes.data(), label.bytes.size()) == 0,
                  "input attributes bit-identical");
            check(out.positions.bottomRows(out.positions.rows() - static_cast<Eigen::Index>(n)).allFinite(),
                  "new points are finite");
            out.validate();
        }
    } catch (const mend::InputError&) {
        // documented refusal (too few points, non-finite coordinates, ...)
    }
    return 0;
}
