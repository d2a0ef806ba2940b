// Benchmark cases of mend_bench. A case builds its input (untimed), then times its stages.
#pragma once

#include "mend/types.h"

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace mend::bench {

struct StageTimer {
    std::chrono::steady_clock::time_point last = std::chrono::steady_clock::now();
    std::vector<std::pair<std::string, double>> stages;
    /// Restarts the clock without recording (after building the input).
    void reset() { last = std::chrono::steady_clock::now(); }
    /// Records the time since the last stage (or reset) under `name`.
    void stage(const std::string& name);
    double total() const;
};

struct Case {
    const char* name;
    /// Returns extra JSON members ("key": value, ...) or an empty string.
    std::string (*run)(long points, int holes, StageTimer& timer);
};

const std::vector<Case>& cases();

/// A closed bumpy sphere of n points (radial bumps of 2% of the radius) on a Fibonacci
/// spiral, or, with whiteNoise, at uniformly random directions (as a random subsampling of a
/// scan leaves its points).
RowMatrixX3f bumpySphere(long n, unsigned seed = 1, bool whiteNoise = false);

/// A bumpy sphere of about n points with `holes` round holes of mixed size cut out (angular
/// radii spread over [0.03, 0.12] rad, centres at least 0.3 rad apart), with analytic
/// normals of the underlying sphere. Deterministic. whiteNoise as for bumpySphere.
struct HoledCloud {
    RowMatrixX3f positions;
    RowMatrixX3f normals;
    long removed = 0;
};
HoledCloud holedSphere(long n, int holes, unsigned seed = 1, bool whiteNoise = false);

double peakMemoryMiB();

}  // namespace mend::bench
