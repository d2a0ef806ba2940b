// Small numeric helpers that several stages share: random streams derived from the one seed a
// user gives, and the smoothstep fade.
#pragma once

#include <cstdint>

namespace mend {

/// The random streams of a fill, each derived from the user's seed by its own odd multiplier
/// (so that no two streams, and no two holes of one stream, share a sequence).
enum class SeedStream : uint64_t {
    Thinning = 0x9E3779B97F4A7C15ull,  ///< the resampling's Poisson-disk order, per hole
    Detail = 0xD1B54A32D192ED03ull,    ///< the detail synthesis's random sources, per hole
    Jitter = 0x5DEECE66Dull,           ///< the resampling's candidate jitter, from a hole's thinning seed
};

/// The seed of `stream` for the hole with id `holeId` (ids from 0; -1 for a stream that is not
/// per hole): seed xor multiplier * (holeId + 1).
inline uint64_t deriveSeed(uint64_t seed, SeedStream stream, int64_t holeId = 0) {
    return seed ^ (static_cast<uint64_t>(stream) * static_cast<uint64_t>(holeId + 1));
}

/// 3t^2 - 2t^3: a fade from 0 at t = 0 to 1 at t = 1 with zero slope at both ends. t must be
/// in [0, 1] (callers clamp).
inline double smoothstep(double t) { return t * t * (3.0 - 2.0 * t); }

}  // namespace mend
