// libFuzzer target on the PLY reader (and the OBJ reader, on the same bytes): mend::ply::parse must either return a
// valid cloud or throw ParseError (an InputError) -- never crash, hang, leak or allocate more than the input can hold.
// A parsed cloud is re-encoded in all three formats and parsed back: the binary round trips
// must give the same positions bit for bit, ascii the same values (NaN payloads aside).
//
// Build: cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DMEND_BUILD_FUZZERS=ON
// Run:   build-fuzz/bin/fuzz_ply -max_total_time=30 CORPUS_DIR     (scripts/fuzz.sh does both)
#include "mend/io/obj.h"
#include "mend/io/ply.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

void check(bool condition, const char* what) {
    if (!condition) {
        std::fprintf(stderr, "fuzz_ply: invariant violated: %s\n", what);
        std::abort();
    }
}

bool sameFloat(float a, float b, bool exact) {
    if (exact) return std::memcmp(&a, &b, sizeof a) == 0;
    if (std::isnan(a)) return std::isnan(b);
    return a == b;
}

void roundTrip(const mend::ply::PlyData& data, mend::ply::Format format) {
    std::vector<uint8_t> bytes;
    try {
        bytes = mend::ply::encode(data.cloud, data.metadata, format);
    } catch (const mend::InputError&) {
        return;  // an invalid cloud is refused with a message: fine
    }
    mend::ply::PlyData back;
    try {
        back = mend::ply::parse(bytes.data(), bytes.size());
    } catch (const mend::InputError& error) {
        std::fprintf(stderr, "fuzz_ply: cannot read back what encode wrote (%s): %s\n", mend::ply::formatName(format),
                     error.what());
        std::abort();
    }
    check(back.cloud.size() == data.cloud.size(), "round trip keeps the point count");
    check(back.cloud.hasNormals() == data.cloud.hasNormals(), "round trip keeps the normals");
    const bool exact = format != mend::ply::Format::Ascii;
    for (Eigen::Index i = 0; i < data.cloud.positions.rows(); ++i)
        for (int c = 0; c < 3; ++c)
            check(sameFloat(back.cloud.positions(i, c), data.cloud.positions(i, c), exact),
                  "round trip keeps every position");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    // The OBJ reader gets the same bytes (it shares the text-number paths and costs little).
    try {
        const mend::obj::Mesh mesh = mend::obj::parse(reinterpret_cast<const char*>(data), size);
        for (int32_t index : mesh.triangles)
            check(index >= 0 && static_cast<std::size_t>(index) < mesh.cloud.size(), "OBJ triangle indices in range");
        mesh.cloud.validate();
    } catch (const mend::InputError&) {}
    mend::ply::PlyData parsed;
    try {
        parsed = mend::ply::parse(data, size);
    } catch (const mend::InputError&) {
        return 0;  // a clear error: the expected outcome for most inputs
    }
    parsed.cloud.validate();  // throws (and so crashes the fuzzer) when the invariant is broken
    // Round trips are the expensive part; keep them to small clouds so the fuzzer stays fast.
    if (parsed.cloud.size() <= 4096) {
        roundTrip(parsed, mend::ply::Format::BinaryLittleEndian);
        roundTrip(parsed, mend::ply::Format::BinaryBigEndian);
        roundTrip(parsed, mend::ply::Format::Ascii);
    }
    return 0;
}
