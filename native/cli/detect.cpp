// mend detect: hole boundaries of a PLY cloud, written back as per-point attributes.
#include "commands.h"
#include "common.h"

#include "mend/holes/closure.h"
#include "mend/holes/detect.h"
#include "mend/io/ply.h"
#include "mend/mesh_fill.h"
#include "mend/pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

namespace mend::cli {

namespace {

void printDetectUsage(std::FILE* out) {
    std::fprintf(out,
                 "usage: mend detect INPUT.ply -o OUTPUT.ply [options]\n\n"
                 "Finds the holes (and the outer border of an open scan) and writes OUTPUT with every\n"
                 "property of INPUT plus boundary_probability (float, 0-1) and hole_id (int: the loop id on\n"
                 "the loop's points, -1 elsewhere). Prints one line per loop. Normals are estimated\n"
                 "when INPUT has none. Lengths are in units of the mean point spacing.\n"
                 "A mesh (OBJ with faces, PLY with a face element; faces making a surface, at most half\n"
                 "the edges in one face) has its loops taken from its boundary\n"
                 "edges (boundary_probability 1 on them); its topology is reported. OUTPUT is PLY (an OBJ\n"
                 "input gives a PLY of its vertices).\n\n"
                 "  -o, --output PATH      output PLY (required)\n"
                 "  --ascii                write ascii PLY (default: the input's format)\n"
                 "  -q, --quiet            no loop table\n"
                 "  -h, --help             this text\n");
    printRegistryOptions(out, OptionScope::Detect);
    std::fprintf(out, "\n%s", kExitCodesHelp);
}

void printLoops(const DetectionResult& result) {
    int holes = 0, borders = 0;
    for (const HoleLoop& loop : result.loops) (loop.isBorder ? borders : holes)++;
    std::printf("spacing %.6g, closure %.2f (%s), %d hole(s), %d border(s)%s\n", result.spacing, result.closure,
                std::abs(result.closure) >= kClosedSurface ? "closed surface" : "open surface", holes, borders,
                result.normalsEstimated ? " (normals estimated)" : "");
    if (result.loops.empty()) return;
    std::printf("%4s  %-6s  %7s  %12s  %12s  %12s  %s\n", "id", "kind", "points", "perimeter", "diameter", "area",
                "why");
    for (const HoleLoop& loop : result.loops)
        std::printf("%4d  %-6s  %7zu  %12.6g  %12.6g  %12.6g  %s\n", loop.id, loop.kind(), loop.points.size(),
                    loop.perimeter, loop.diameter, loop.area, loop.reason.c_str());
}

}  // namespace

int runDetect(int argc, char** argv) {
    CommandLine line;  // its options' detection part
    const int code = parseCommandLine(argc, argv, "detect", OptionScope::Detect, printDetectUsage, nullptr, line);
    if (code >= 0) return code;
    const std::string& input = line.input;
    const std::string& output = line.output;
    const FillOptions& options = line.options;
    const bool ascii = line.ascii, quiet = line.quiet;

    const InterruptGuard guard;  // from the start: Ctrl-C while reading is exit 5 too
    if (isObjPath(output)) {
        std::fprintf(stderr, "mend detect: the output is PLY (per-point attributes), not %s\n", output.c_str());
        return kUsage;
    }
    io::MeshFile mesh;
    ply::PlyData& data = mesh.ply;
    DetectionResult result;
    MeshReport report;
    bool isMesh = false;
    try {
        io::checkWritable(output);
        mesh = readMeshInput(input, "detect");
        if (data.cloud.size() == 0) throw InputError(input + " has no points");
        keepClashingProperties(data, {"boundary_probability", "hole_id"}, "detect");
        CommandInterrupter interrupter("detect", true);
        isMesh = !mesh.triangles.empty() && isSurfaceMesh(meshBoundary(data.cloud.positions, mesh.triangles).report);
        if (isMesh) {
            MeshDetection found = detectMeshHoles(data.cloud, mesh.triangles, options.detect, &interrupter);
            result = std::move(found.detection);
            report = found.boundary.report;
        } else {
            result = detectHolesScaleFree(data.cloud, options.detect, &interrupter);
        }
        Attribute& probability = data.cloud.scalarAttribute("boundary_probability", ScalarType::Float32);
        std::copy(result.probability.begin(), result.probability.end(), probability.data<float>());
        Attribute& holeId = data.cloud.scalarAttribute("hole_id", ScalarType::Int32);
        std::copy(result.holeId.begin(), result.holeId.end(), holeId.data<int32_t>());
    } catch (const ply::WriteError& error) {
        std::fprintf(stderr, "mend detect: %s\n", error.what());
        return kOutputError;
    } catch (const Cancelled&) {
        std::fprintf(stderr, "mend detect: interrupted\n");
        return kCancelled;
    } catch (const InputError& error) {
        std::fprintf(stderr, "mend detect: %s\n", error.what());
        return kInputError;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "mend detect: out of memory\n");
        return kInputError;
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend detect: internal error: %s\n", error.what());
        return kInternal;
    }

    try {
        if (ascii) data.metadata.format = ply::Format::Ascii;
        if (mesh.obj) ply::write(output, data.cloud, ascii ? ply::Format::Ascii : ply::Format::BinaryLittleEndian);
        else ply::write(output, data);
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend detect: %s\n", error.what());
        return kOutputError;
    }
    // Said even with -q: the loops then name only the subset's points.
    if (!result.subsetRows.empty())
        std::printf("irregular sampling (regularity %.2f): detected on a blue-noise subset of %zu of %zu points\n",
                    result.samplingRegularity, result.subsetRows.size(), result.probability.size());
    if (!quiet && isMesh) printMeshReport(report, "mesh");
    if (!quiet) printLoops(result);
    return kOk;
}

}  // namespace mend::cli
