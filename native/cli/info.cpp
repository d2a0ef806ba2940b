// mend info: what is in a PLY or OBJ file (points, properties, elements, bounds, spacing).
#include "commands.h"

#include "mend/geometry/neighbors.h"
#include "mend/geometry/spacing.h"
#include "mend/io/obj.h"
#include "mend/io/ply.h"
#include "mend/pipeline.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <exception>
#include <string>

namespace mend::cli {

namespace {

void printInfoUsage(std::FILE* out) {
    std::fprintf(out,
                 "usage: mend info FILE.ply|FILE.obj\n\n"
                 "Prints the point count, file format, vertex properties with their types, other\n"
                 "elements, bounding box, whether normals are present and the mean point spacing.\n");
}

bool endsWithObj(std::string path) {
    std::transform(path.begin(), path.end(), path.begin(), [](unsigned char c) { return std::tolower(c); });
    return path.size() >= 4 && path.compare(path.size() - 4, 4, ".obj") == 0;
}

void printGeometry(const PointCloud& cloud) {
    std::printf("normals: %s\n", cloud.hasNormals() ? "yes" : "no");
    if (cloud.size() == 0) return;
    const Eigen::RowVector3f low = cloud.positions.colwise().minCoeff();
    const Eigen::RowVector3f high = cloud.positions.colwise().maxCoeff();
    std::printf("bounding box min: %.9g %.9g %.9g\n", low.x(), low.y(), low.z());
    std::printf("bounding box max: %.9g %.9g %.9g\n", high.x(), high.y(), high.z());
    std::printf("bounding box diagonal: %.9g\n", static_cast<double>((high - low).norm()));
    if (!cloud.positions.allFinite()) {
        std::printf("mean spacing: n/a (non-finite coordinates)\n");
        return;
    }
    // Measured in the computing frame: raw float coordinates of 1e-30 or 1e30 would underflow
    // or overflow the squared distances.
    const ComputingFrame frame = computingFrame(cloud.positions);
    std::printf("mean spacing: %.9g\n", meanSpacing(KdTree(frame.toFrame(cloud.positions))) * frame.scale);
}

}  // namespace

int runInfo(int argc, char** argv) {
    std::string path;
    for (int i = 1; i < argc; ++i) {
        const std::string argument = argv[i];
        if (argument == "--help" || argument == "-h") {
            printInfoUsage(stdout);
            return kOk;
        }
        if (!argument.empty() && argument[0] == '-') {
            std::fprintf(stderr, "mend info: unknown option '%s'\n\n", argument.c_str());
            printInfoUsage(stderr);
            return kUsage;
        }
        if (!path.empty()) {
            std::fprintf(stderr, "mend info: expected one file, got '%s' and '%s'\n", path.c_str(), argument.c_str());
            return kUsage;
        }
        path = argument;
    }
    if (path.empty()) {
        printInfoUsage(stderr);
        return kUsage;
    }

    try {
        if (endsWithObj(path)) {
            const obj::Mesh mesh = obj::read(path);
            std::printf("file: %s\n", path.c_str());
            std::printf("format: Wavefront OBJ\n");
            std::printf("points: %zu\n", mesh.cloud.size());
            std::printf("triangles: %zu\n", mesh.triangleCount());
            printGeometry(mesh.cloud);
            return kOk;
        }
        const ply::PlyData data = ply::read(path);
        const ply::Metadata& metadata = data.metadata;
        std::printf("file: %s\n", path.c_str());
        std::printf("format: PLY %s\n", ply::formatName(metadata.format));
        std::printf("points: %zu\n", data.cloud.size());
        for (const std::string& comment : metadata.comments) std::printf("comment: %s\n", comment.c_str());
        for (const std::string& info : metadata.objInfo) std::printf("obj_info: %s\n", info.c_str());
        std::printf("vertex properties:\n");
        for (const ply::Property& property : metadata.vertexLayout) {
            if (property.isList)
                std::printf("  %-20s list of %s (count %s)\n", property.name.c_str(), scalarName(property.type),
                            scalarName(property.countType));
            else std::printf("  %-20s %s\n", property.name.c_str(), scalarName(property.type));
        }
        if (!metadata.otherElements.empty()) {
            std::printf("other elements:\n");
            for (const ply::Element& element : metadata.otherElements) {
                std::string properties;
                for (const ply::Property& property : element.properties)
                    properties += (properties.empty() ? "" : ", ") + property.name;
                std::printf("  %-20s %zu (%s)\n", element.name.c_str(), element.count, properties.c_str());
            }
        }
        for (const std::string& warning : data.warnings) std::printf("warning: %s\n", warning.c_str());
        printGeometry(data.cloud);
        return kOk;
    } catch (const InputError& error) {
        std::fflush(stdout);
        std::fprintf(stderr, "mend info: %s\n", error.what());
        return kInputError;
    } catch (const std::bad_alloc&) {
        std::fflush(stdout);
        std::fprintf(stderr, "mend info: out of memory reading %s\n", path.c_str());
        return kInputError;
    } catch (const std::exception& error) {
        std::fflush(stdout);
        std::fprintf(stderr, "mend info: internal error: %s\n", error.what());
        return kInternal;
    }
}

}  // namespace mend::cli
