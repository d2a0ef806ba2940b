// Wavefront OBJ reader: one pass over the text, numbers parsed with std::from_chars.
#include "mend/io/obj.h"

#include "mend/io/files.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

namespace mend::obj {

namespace {

struct Corner {
    int64_t vertex = 0;
    int64_t normal = 0;  ///< 0 when the corner names no normal
};

class LineParser {
  public:
    LineParser(const char* begin, const char* end, std::size_t line) : at_(begin), end_(end), line_(line) {}

    [[noreturn]] void fail(const std::string& what) const {
        throw ParseError("OBJ line " + std::to_string(line_) + ": " + what);
    }

    void skipBlanks() {
        while (at_ < end_ && (*at_ == ' ' || *at_ == '\t' || *at_ == '\r')) ++at_;
    }
    bool done() {
        skipBlanks();
        return at_ >= end_;
    }
    /// The next whitespace-separated word (may be empty at the end of the line).
    std::pair<const char*, const char*> word() {
        skipBlanks();
        const char* start = at_;
        while (at_ < end_ && *at_ != ' ' && *at_ != '\t' && *at_ != '\r') ++at_;
        return {start, at_};
    }

    float number(const char* what) {
        auto [begin, end] = word();
        if (begin == end) fail(std::string("missing ") + what);
        if (*begin == '+') ++begin;
        float value = 0;
        auto [stop, error] = std::from_chars(begin, end, value);
        if (error != std::errc() || stop != end)
            fail(std::string("'") + std::string(begin, end) + "' is not a number (" + what + ")");
        return value;
    }

    /// One face corner "v", "v/t", "v//n" or "v/t/n".
    Corner corner(const char* begin, const char* end) {
        Corner result;
        const char* field = begin;
        for (int index = 0; index < 3 && field <= end; ++index) {
            const char* slash = field;
            while (slash < end && *slash != '/') ++slash;
            if (slash > field) {
                int64_t value = 0;
                auto [stop, error] = std::from_chars(field, slash, value);
                if (error != std::errc() || stop != slash || value == 0)
                    fail("bad face index '" + std::string(begin, end) + "'");
                if (index == 0) result.vertex = value;
                if (index == 2) result.normal = value;
            } else if (index == 0) {
                fail("face corner '" + std::string(begin, end) + "' has no vertex index");
            }
            if (slash >= end) break;
            field = slash + 1;
        }
        return result;
    }

  private:
    const char* at_;
    const char* end_;
    std::size_t line_;
};

/// Resolves a 1-based or negative (relative) OBJ index into a 0-based one.
int64_t resolve(int64_t index, std::size_t count, const LineParser& parser, const char* what) {
    const int64_t size = static_cast<int64_t>(count);
    const int64_t resolved = index > 0 ? index - 1 : size + index;
    if (resolved < 0 || resolved >= size)
        parser.fail(std::string(what) + " index " + std::to_string(index) + " is out of range (" +
                    std::to_string(count) + " defined so far)");
    return resolved;
}

}  // namespace

Mesh parse(const char* text, std::size_t size) {
    std::vector<float> positions;
    std::vector<float> fileNormals;
    std::vector<PointIndex> triangles;
    std::vector<std::pair<int32_t, int32_t>> cornerNormals;  // (vertex, normal) per referencing corner
    std::vector<Corner> polygon;

    const char* end = text + size;
    std::size_t lineNumber = 0;
    for (const char* line = text; line < end;) {
        const char* lineEnd = line;
        while (lineEnd < end && *lineEnd != '\n') ++lineEnd;
        ++lineNumber;
        LineParser parser(line, lineEnd, lineNumber);
        line = lineEnd + 1;

        auto [keyBegin, keyEnd] = parser.word();
        const std::string_view keyword(keyBegin, static_cast<std::size_t>(keyEnd - keyBegin));
        if (keyword.empty() || keyword[0] == '#') continue;
        if (keyword == "v") {
            for (const char* axis : {"x", "y", "z"}) positions.push_back(parser.number(axis));
        } else if (keyword == "vn") {
            for (const char* axis : {"normal x", "normal y", "normal z"}) fileNormals.push_back(parser.number(axis));
        } else if (keyword == "f") {
            polygon.clear();
            while (!parser.done()) {
                auto [begin, wordEnd] = parser.word();
                Corner corner = parser.corner(begin, wordEnd);
                corner.vertex = resolve(corner.vertex, positions.size() / 3, parser, "vertex");
                if (corner.normal != 0)
                    corner.normal = resolve(corner.normal, fileNormals.size() / 3, parser, "normal") + 1;
                polygon.push_back(corner);
            }
            if (polygon.size() < 3)
                parser.fail("a face needs at least 3 vertices, got " + std::to_string(polygon.size()));
            if (positions.size() / 3 > static_cast<std::size_t>(std::numeric_limits<PointIndex>::max()))
                parser.fail("too many vertices for 32-bit indices");
            for (std::size_t i = 1; i + 1 < polygon.size(); ++i)
                for (const Corner* corner : {&polygon[0], &polygon[i], &polygon[i + 1]})
                    triangles.push_back(static_cast<PointIndex>(corner->vertex));
            for (const Corner& corner : polygon)
                if (corner.normal != 0)
                    cornerNormals.emplace_back(static_cast<int32_t>(corner.vertex),
                                               static_cast<int32_t>(corner.normal - 1));
        }
        // everything else (vt, o, g, s, usemtl, mtllib, l, p, ...) carries nothing we use
    }

    Mesh mesh;
    const auto count = static_cast<Eigen::Index>(positions.size() / 3);
    mesh.cloud.positions = Eigen::Map<const RowMatrixX3f>(positions.data(), count, 3);
    mesh.triangles = std::move(triangles);

    if (!cornerNormals.empty()) {
        RowMatrixX3f sums = RowMatrixX3f::Zero(count, 3);
        std::vector<uint8_t> covered(static_cast<std::size_t>(count), 0);
        for (const auto& [vertex, normal] : cornerNormals) {
            sums.row(vertex) += Eigen::Map<const Eigen::RowVector3f>(fileNormals.data() + 3 * normal);
            covered[static_cast<std::size_t>(vertex)] = 1;
        }
        if (std::all_of(covered.begin(), covered.end(), [](uint8_t c) { return c != 0; })) {
            for (Eigen::Index row = 0; row < count; ++row) {
                const float length = sums.row(row).norm();
                if (length > 0) sums.row(row) /= length;
            }
            mesh.cloud.normals = std::move(sums);
        }
    } else if (!fileNormals.empty() && fileNormals.size() == positions.size()) {
        mesh.cloud.normals = Eigen::Map<const RowMatrixX3f>(fileNormals.data(), count, 3);
    }
    return mesh;
}

Mesh read(const std::string& path) {
    const io::FileBytes file = io::readFile(path);
    const char* text = reinterpret_cast<const char*>(file.data.get());
    if (file.size >= 4 && std::memcmp(text, "ply", 3) == 0 && (text[3] == '\n' || text[3] == '\r'))
        throw InputError(path + " holds a PLY file (it starts with 'ply'), not OBJ: give it a .ply name");
    try {
        return parse(text, file.size);
    } catch (const ParseError& error) {
        throw ParseError(path + ": " + error.what());
    }
}

}  // namespace mend::obj
