// PLY header parsing: "ply", format, comment, obj_info, element and property lines up to
// end_header.
#include "ply_header.h"

#include "ply_values.h"

#include <charconv>
#include <cstring>
#include <optional>
#include <unordered_set>

namespace mend::ply::detail {
namespace {

[[noreturn]] void headerError(std::size_t line, const std::string& what) {
    throw ParseError("PLY header, line " + std::to_string(line) + ": " + what);
}

std::vector<std::string> splitWords(const std::string& line) {
    std::vector<std::string> words;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
        std::size_t start = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
}

/// The text after a keyword and its separating blank ("comment  two spaces" keeps one).
std::string restAfterKeyword(const std::string& line, std::size_t keywordLength) {
    std::size_t start = line.find_first_not_of(" \t");
    start = (start == std::string::npos ? line.size() : start) + keywordLength;
    if (start < line.size() && (line[start] == ' ' || line[start] == '\t')) ++start;
    return start < line.size() ? line.substr(start) : std::string();
}

ScalarType headerType(const std::string& word, std::size_t line) {
    auto type = parseScalarType(word);
    if (!type) headerError(line, "unknown property type " + quoted(word));
    return *type;
}

/// "element <name> <count>", a name not declared before (`declared`: the names so far).
HeaderElement parseElementLine(const std::vector<std::string>& words, std::size_t lineNumber,
                               std::unordered_set<std::string>& declared) {
    if (words.size() != 3) headerError(lineNumber, "expected 'element <name> <count>'");
    HeaderElement element;
    element.name = words[1];
    const std::string& count = words[2];
    if (!count.empty() && count[0] == '-')
        headerError(lineNumber, "element " + quoted(element.name) + " has a negative count");
    auto [end, error] = std::from_chars(count.data(), count.data() + count.size(), element.count);
    if (error == std::errc::result_out_of_range)
        headerError(lineNumber, "element " + quoted(element.name) + " count " + count + " is too large");
    if (error != std::errc() || end != count.data() + count.size())
        headerError(lineNumber, "element " + quoted(element.name) + " count " + quoted(count) + " is not a number");
    if (!declared.insert(element.name).second)
        headerError(lineNumber, "element " + quoted(element.name) + " is declared twice");
    return element;
}

/// "property <type> <name>" or "property list <count type> <item type> <name>".
Property parsePropertyLine(const std::vector<std::string>& words, std::size_t lineNumber) {
    Property property;
    if (words.size() >= 2 && words[1] == "list") {
        if (words.size() != 5) headerError(lineNumber, "expected 'property list <count type> <item type> <name>'");
        property.isList = true;
        property.countType = headerType(words[2], lineNumber);
        if (!isInteger(property.countType))
            headerError(lineNumber, "list count type must be an integer type, not " + words[2]);
        property.type = headerType(words[3], lineNumber);
        property.name = words[4];
    } else {
        if (words.size() != 3) headerError(lineNumber, "expected 'property <type> <name>'");
        property.type = headerType(words[1], lineNumber);
        property.name = words[2];
    }
    return property;
}

}  // namespace

Header parseHeader(const uint8_t* data, std::size_t size) {
    Header header;
    std::size_t pos = 0;
    std::size_t lineNumber = 0;
    bool sawFormat = false;
    auto nextLine = [&](std::string& line) {
        if (pos >= size) return false;
        const void* newline = std::memchr(data + pos, '\n', size - pos);
        std::size_t end = newline ? static_cast<const uint8_t*>(newline) - data : size;
        line.assign(reinterpret_cast<const char*>(data + pos), end - pos);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        pos = newline ? end + 1 : size;
        ++lineNumber;
        return true;
    };

    // Names seen so far (of elements, and of the last element's properties): the duplicate
    // checks stay linear in the header's length.
    std::unordered_set<std::string> elementNames, propertyNames;
    std::string line;
    if (!nextLine(line) || line != "ply") throw ParseError("not a PLY file: the first line must be 'ply'");
    while (true) {
        if (!nextLine(line)) headerError(lineNumber, "the header has no end_header line");
        const std::vector<std::string> words = splitWords(line);
        if (words.empty()) continue;
        const std::string& keyword = words[0];
        if (keyword == "end_header") {
            if (!sawFormat) headerError(lineNumber, "no format line before end_header");
            break;
        } else if (keyword == "format") {
            if (words.size() != 3) headerError(lineNumber, "expected 'format <encoding> 1.0'");
            auto format = parseFormat(words[1]);
            if (!format) headerError(lineNumber, "unknown format " + quoted(words[1]));
            header.format = *format;
            sawFormat = true;
        } else if (keyword == "comment") {
            header.comments.push_back(restAfterKeyword(line, 7));
        } else if (keyword == "obj_info") {
            header.objInfo.push_back(restAfterKeyword(line, 8));
        } else if (keyword == "element") {
            header.elements.push_back(parseElementLine(words, lineNumber, elementNames));
            if (!propertyNames.empty()) propertyNames = {};  // clear() would cost its bucket count
        } else if (keyword == "property") {
            if (header.elements.empty()) headerError(lineNumber, "property before any element");
            HeaderElement& element = header.elements.back();
            Property property = parsePropertyLine(words, lineNumber);
            if (!propertyNames.insert(property.name).second)
                headerError(lineNumber,
                            "property " + quoted(property.name) + " appears twice in element " + quoted(element.name));
            element.properties.push_back(std::move(property));
        } else {
            headerError(lineNumber, "unknown keyword " + quoted(keyword));
        }
    }
    header.dataOffset = pos;
    header.lines = lineNumber;
    return header;
}

}  // namespace mend::ply::detail
