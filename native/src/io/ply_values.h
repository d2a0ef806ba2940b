// What the PLY reader and writer share: typed dispatch over the column types, byte order,
// value conversion. Private to native/src/io.
#pragma once

#include "mend/io/ply.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

namespace mend::ply::detail {

template <typename T>
struct Tag {
    using type = T;
};

/// Calls f(Tag<T>{}) with the C++ type of a ScalarType, so loops are compiled per type.
template <typename F>
decltype(auto) dispatch(ScalarType type, F&& f) {
    switch (type) {
        case ScalarType::Int8: return f(Tag<int8_t>{});
        case ScalarType::UInt8: return f(Tag<uint8_t>{});
        case ScalarType::Int16: return f(Tag<int16_t>{});
        case ScalarType::UInt16: return f(Tag<uint16_t>{});
        case ScalarType::Int32: return f(Tag<int32_t>{});
        case ScalarType::UInt32: return f(Tag<uint32_t>{});
        case ScalarType::Float32: return f(Tag<float>{});
        case ScalarType::Float64: break;
    }
    return f(Tag<double>{});
}

inline bool isInteger(ScalarType type) { return type != ScalarType::Float32 && type != ScalarType::Float64; }

constexpr bool kNativeLittleEndian =
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    false;
#else
    true;
#endif

template <typename T>
inline T load(const uint8_t* at) {
    T value;
    std::memcpy(&value, at, sizeof(T));
    return value;
}

template <std::size_t N>
inline void copyBytes(const uint8_t* from, uint8_t* to, bool swap) {
    if (!swap) {
        std::memcpy(to, from, N);
        return;
    }
    for (std::size_t i = 0; i < N; ++i) to[i] = from[N - 1 - i];
}

inline void copyBytes(const uint8_t* from, uint8_t* to, std::size_t size, bool swap) {
    switch (size) {
        case 1: *to = *from; break;
        case 2: copyBytes<2>(from, to, swap); break;
        case 4: copyBytes<4>(from, to, swap); break;
        default: copyBytes<8>(from, to, swap); break;
    }
}

/// Converts between column types: integers are rounded and clamped, NaN becomes 0.
template <typename To, typename From>
inline To convertValue(From value) {
    if constexpr (std::is_same_v<To, From>) {
        return value;
    } else if constexpr (std::is_floating_point_v<To>) {
        return static_cast<To>(value);
    } else {
        const double v = static_cast<double>(value);
        if (std::isnan(v)) return To(0);
        const double low = static_cast<double>(std::numeric_limits<To>::lowest());
        const double high = static_cast<double>(std::numeric_limits<To>::max());
        return static_cast<To>(std::clamp(std::nearbyint(v), low, high));
    }
}

inline std::string quoted(const std::string& text) { return "'" + text + "'"; }

}  // namespace mend::ply::detail
