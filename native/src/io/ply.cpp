// PLY format names (the reader is ply_read.cpp, the writer ply_write.cpp).
#include "mend/io/ply.h"

namespace mend::ply {

const char* formatName(Format format) {
    switch (format) {
        case Format::Ascii: return "ascii";
        case Format::BinaryLittleEndian: return "binary_little_endian";
        case Format::BinaryBigEndian: return "binary_big_endian";
    }
    return "unknown";
}

std::optional<Format> parseFormat(const std::string& name) {
    if (name == "ascii") return Format::Ascii;
    if (name == "binary_little_endian") return Format::BinaryLittleEndian;
    if (name == "binary_big_endian") return Format::BinaryBigEndian;
    return std::nullopt;
}

}  // namespace mend::ply
