// The PLY header: elements, their properties and the data's start. Private to native/src/io.
#pragma once

#include "mend/io/ply.h"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace mend::ply::detail {

struct HeaderElement {
    std::string name;
    uint64_t count = 0;
    std::vector<Property> properties;
};

struct Header {
    Format format = Format::Ascii;
    std::vector<std::string> comments;
    std::vector<std::string> objInfo;
    std::vector<HeaderElement> elements;
    std::size_t dataOffset = 0;  ///< first byte after end_header's newline
    std::size_t lines = 0;       ///< header lines (ascii data starts on line lines + 1)
};

/// Parses the header at the start of `data`. Throws ParseError, naming the line, for anything
/// that is not a valid PLY 1.0 header.
Header parseHeader(const uint8_t* data, std::size_t size);

}  // namespace mend::ply::detail
