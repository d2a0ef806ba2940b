// mend fill: holes of a PLY cloud filled with smooth patches and synthesized detail, written
// with every input property.
#include "commands.h"
#include "common.h"

#include "mend/io/ply.h"
#include "mend/mesh_fill.h"
#include "mend/pipeline.h"

#include <cstdio>
#include <exception>
#include <new>
#include <string>

namespace mend::cli {

namespace {

void printFillUsage(std::FILE* out) {
    std::fprintf(out,
                 "usage: mend fill INPUT.ply -o OUTPUT.ply [options]\n"
                 "       mend fill MESH.obj|MESH.ply -o FILLED.obj|FILLED.ply [options]\n\n"
                 "Finds the holes of INPUT and fills them with smooth patches (multi-level RBF over each\n"
                 "hole's influence region, resampled at the scan's density), then moves the new points\n"
                 "along their normals by relief copied from the scan around the hole (detail synthesis).\n"
                 "OUTPUT has every point and property of INPUT unchanged, then the new points, plus\n"
                 "filled (uchar: 1 on new points), hole_id (int: the hole's id on new points and on rim\n"
                 "points, -1 elsewhere) and detail (float: synthesized detail texture on new points, the\n"
                 "scan's detail texture on input points around filled holes, 0 elsewhere unless\n"
                 "--detail-on-every-point). Prints one line per filled hole and the stage timings.\n"
                 "Normals are estimated when INPUT has none.\n"
                 "A mesh (OBJ with faces, PLY with a face element; faces making a surface, at most half\n"
                 "the edges in one face) has its holes taken from its boundary\n"
                 "edges, and each filled hole's new points are stitched to the hole's edges with new\n"
                 "triangles: OUTPUT (same format as INPUT) has every vertex, face and property of INPUT\n"
                 "as they came, then the new vertices and faces.\n\n"
                 "  -o, --output PATH      output PLY (required)\n"
                 "  --holes ID,ID,...      fill only these loop ids (as 'mend detect' lists them)\n"
                 "  --min-diameter X       fill only holes at least X wide (scene units)\n"
                 "  --max-diameter X       fill only holes at most X wide (scene units)\n"
                 "  --ascii                write ascii PLY (default: the input's format)\n"
                 "  -q, --quiet            no progress lines\n"
                 "  -h, --help             this text\n");
    printRegistryOptions(out, OptionScope::Fill);
    std::fprintf(out, "\n%s", kExitCodesHelp);
}

void printStitched(const MeshFillResult& result) {
    printMeshReport(result.input, "input mesh");
    std::size_t vertices = 0, triangles = 0;
    for (const StitchedHole& hole : result.stitched) vertices += hole.vertices, triangles += hole.triangles;
    std::printf("stitched: %zu vertices, %zu triangles added\n", vertices, triangles);
    if (!result.stitched.empty())
        std::printf("%4s  %8s  %9s  %7s  %9s  %12s  %5s  %8s  %s\n", "id", "vertices", "triangles", "dropped",
                    "min angle", "median angle", "open", "crossing", "status");
    for (const StitchedHole& hole : result.stitched)
        std::printf("%4d  %8zu  %9zu  %7zu  %9.1f  %12.1f  %5zu  %8zu  %s\n", hole.id, hole.vertices, hole.triangles,
                    hole.dropped, hole.angles.minAngle, hole.angles.medianAngle, hole.openEdges, hole.crossing,
                    hole.error.empty() ? "ok" : hole.error.c_str());
    printMeshReport(result.output, "filled mesh");
}

void printFilled(const FillResult& result) {
    std::size_t added = 0, failed = 0;
    for (const FilledHole& hole : result.holes) {
        added += hole.patch.added;
        failed += hole.patch.error.empty() ? 0 : 1;
    }
    std::printf("spacing %.6g, closure %.2f, %zu loop(s) detected, %zu filled, %zu failed, %zu point(s) added\n",
                result.spacing, result.closure, result.loops.size(), result.holes.size() - failed, failed, added);
    if (result.subsetPoints > 0)
        std::printf("irregular sampling (regularity %.2f): detected on a blue-noise subset of %zu of %zu points\n",
                    result.samplingRegularity, result.subsetPoints, result.inputPoints);
    for (const auto& [id, why] : result.leftOpen) {
        const HoleLoop& loop = result.loops[static_cast<std::size_t>(id)];
        std::printf("left open: loop %d (%zu points, diameter %.6g): %s\n", id, loop.points.size(), loop.diameter,
                    why.c_str());
    }
    if (result.holes.empty()) return;
    std::printf("%4s  %-6s  %7s  %12s  %7s  %7s  %8s  %6s  %5s  %8s  %9s  %s\n", "id", "kind", "rim", "diameter",
                "region", "added", "R/|E|", "levels", "iters", "energy", "|d|/|E|", "status");
    for (const FilledHole& hole : result.holes) {
        const std::string status = !hole.patch.error.empty()    ? "FAILED: " + hole.patch.error
                                   : !hole.detail.error.empty() ? hole.detail.error
                                   : hole.detail.ran            ? "ok"
                                                                : "ok (smooth)";
        const double energyDrop = hole.detail.energyStart > 0 ? hole.detail.energyEnd / hole.detail.energyStart : 0.0;
        std::printf("%4d  %-6s  %7zu  %12.6g  %7zu  %7zu  %8.2f  %6d  %5d  %8.3f  %9.3f  %s\n", hole.loop.id,
                    hole.loop.kind(), hole.loop.points.size(), hole.loop.diameter, hole.patch.regionPoints,
                    hole.patch.added, hole.patch.spacing > 0 ? hole.patch.offset / hole.patch.spacing : 0.0,
                    hole.patch.rbfLevels, hole.detail.iterations, energyDrop, hole.detail.meanDisplacement,
                    status.c_str());
    }
    // How each smooth patch carries the shape across its hole.
    for (const FilledHole& hole : result.holes)
        if (!hole.patch.shapeReason.empty())
            std::printf("shape of hole %d: %s\n", hole.loop.id, hole.patch.shapeReason.c_str());
    // The detail amplitude each hole got and why (relief measured, or none), and any fallback.
    for (const FilledHole& hole : result.holes) {
        if (!hole.detail.ran) continue;
        std::printf("detail of hole %d: %s\n", hole.loop.id, hole.detail.amplitude.c_str());
        if (!hole.detail.fallback.empty())
            std::printf("detail of hole %d fell back to the smooth patch: %s\n", hole.loop.id,
                        hole.detail.fallback.c_str());
    }
}

/// The fill's own arguments: --holes, --min-diameter, --max-diameter.
ParseResult parseHoleChoice(int argc, char** argv, int& i, HoleSelection& select) {
    const std::string argument = argv[i];
    if (argument != "--holes" && argument != "--min-diameter" && argument != "--max-diameter")
        return ParseResult::NotAnOption;
    if (i + 1 >= argc) {
        std::fprintf(stderr, "mend fill: %s needs a value\n", argument.c_str());
        return ParseResult::Error;
    }
    const char* text = argv[++i];
    if (argument == "--holes") {
        if (parseIds(text, select.ids)) return ParseResult::Set;
        std::fprintf(stderr, "mend fill: --holes expects ids like 0,3,4, got '%s'\n", text);
        return ParseResult::Error;
    }
    double number = 0;
    if (!parseNumber(text, number) || !(number >= 0)) {
        std::fprintf(stderr, "mend fill: %s expects a non-negative number, got '%s'\n", argument.c_str(), text);
        return ParseResult::Error;
    }
    (argument == "--min-diameter" ? select.minDiameter : select.maxDiameter) = number;
    return ParseResult::Set;
}

}  // namespace

int runFill(int argc, char** argv) {
    const InterruptGuard guard;  // from the start: Ctrl-C while reading is exit 5 too
    CommandLine line;
    bool byId = false, bySize = false;
    const int code = parseCommandLine(
        argc, argv, "fill", OptionScope::Fill, printFillUsage,
        [&](int& i) {
            const std::string argument = argv[i];
            const ParseResult parsed = parseHoleChoice(argc, argv, i, line.options.select);
            if (parsed == ParseResult::Set) (argument == "--holes" ? byId : bySize) = true;
            return parsed;
        },
        line);
    if (code >= 0) return code;
    const std::string& input = line.input;
    const std::string& output = line.output;
    const bool ascii = line.ascii, quiet = line.quiet;
    if (byId && bySize) {
        std::fprintf(stderr,
                     "mend fill: --holes picks holes by id; it cannot be combined with --min-diameter or "
                     "--max-diameter\n");
        return kUsage;
    }
    if (line.options.select.minDiameter > line.options.select.maxDiameter) {
        std::fprintf(stderr, "mend fill: --min-diameter exceeds --max-diameter\n");
        return kUsage;
    }

    io::MeshFile mesh;
    ply::PlyData& data = mesh.ply;
    FillResult result;
    MeshFillResult meshResult;
    bool isMesh = false;
    try {
        io::checkWritable(output);
        mesh = readMeshInput(input, "fill");
        isMesh = !mesh.triangles.empty();
        if (isMesh && !isSurfaceMesh(meshBoundary(data.cloud.positions, mesh.triangles).report)) {
            // A soup of faces: its vertices are filled as a cloud (PLY keeps the faces as they are).
            if (mesh.obj) throw InputError(input + ": its faces do not make a surface (most edges are in one face)");
            std::fprintf(stderr,
                         "mend fill: the faces of %s do not make a surface: its vertices are filled as a cloud\n",
                         input.c_str());
            isMesh = false;
        }
        if (mesh.obj && !isMesh) throw InputError(input + " has no faces: give a point cloud as PLY");
        if (isMesh && isObjPath(output) != mesh.obj) {
            std::fprintf(stderr, "mend fill: a mesh is written in its own format: %s for %s\n",
                         mesh.obj ? "OBJ" : "PLY", input.c_str());
            return kUsage;
        }
        keepClashingProperties(data, {"filled", "hole_id", "detail"}, "fill");
        CommandInterrupter printer("fill", quiet);
        if (isMesh) {
            meshResult = fillMeshHoles(data.cloud, mesh.triangles, line.options, &printer);
            result = meshResult.fill;
        } else {
            result = fillHoles(data.cloud, line.options, &printer);
        }
    } catch (const ply::WriteError& error) {
        std::fprintf(stderr, "mend fill: %s\n", error.what());
        return kOutputError;
    } catch (const Cancelled&) {
        std::fprintf(stderr, "mend fill: interrupted\n");
        return kCancelled;
    } catch (const InputError& error) {
        std::fprintf(stderr, "mend fill: %s\n", error.what());
        return kInputError;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "mend fill: out of memory\n");
        return kInputError;
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend fill: internal error: %s\n", error.what());
        return kInternal;
    }

    // The file first, then the talk: a closed stdout (| head) must never cost the result.
    try {
        const ply::Format format = ascii ? ply::Format::Ascii : data.metadata.format;
        if (isMesh)
            io::writeMeshFile(output, mesh, result.cloud, meshResult.triangles, meshResult.triangleSource, format);
        else ply::write(output, result.cloud, data.metadata, format);
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend fill: %s\n", error.what());
        return kOutputError;
    }
    for (const std::string& warning : result.warnings)
        std::fprintf(stderr, "mend fill: warning: %s\n", warning.c_str());
    printFilled(result);
    if (isMesh) printStitched(meshResult);
    if (!quiet) {
        // energy = final / initial texture energy of the detail stage; |d|/|E| = mean displacement.
        std::fprintf(stderr, "mend fill: %-40s %8s\n", "stage", "seconds");
        for (const StageTiming& timing : result.timings)
            std::fprintf(stderr, "mend fill: %-40s %8.3f\n", timing.name.c_str(), timing.seconds);
    }
    std::size_t failed = 0;
    for (const FilledHole& hole : result.holes)
        if (!hole.patch.error.empty()) {
            ++failed;
            std::fprintf(stderr, "mend fill: hole %d was not filled: %s\n", hole.loop.id, hole.patch.error.c_str());
        }
    if (failed == 0) return kOk;
    std::fprintf(stderr, "mend fill: %zu of %zu hole(s) could not be filled (%s written with the others)\n", failed,
                 result.holes.size(), output.c_str());
    return kHolesFailed;
}

}  // namespace mend::cli
