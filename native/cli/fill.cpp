// mend fill: holes of a PLY cloud filled with smooth patches and synthesized detail, written
// with every input property.
#include "commands.h"
#include "common.h"

#include "mend/io/ply.h"
#include "mend/pipeline.h"

#include <cstdio>
#include <exception>
#include <string>

namespace mend::cli {

namespace {

void printFillUsage(std::FILE* out) {
    std::fprintf(out,
                 "usage: mend fill INPUT.ply -o OUTPUT.ply [options]\n\n"
                 "Finds the holes of INPUT and fills them with smooth patches (multi-level RBF over each\n"
                 "hole's influence region, resampled at the scan's density), then moves the new points\n"
                 "along their normals by relief copied from the scan around the hole (detail synthesis).\n"
                 "OUTPUT has every point and property of INPUT unchanged, then the new points, plus\n"
                 "filled (uchar: 1 on new points), hole_id (int: the hole's id on new points and on rim\n"
                 "points, -1 elsewhere) and detail (float: synthesized detail texture on new points, the\n"
                 "scan's detail texture on input points around filled holes, 0 elsewhere unless\n"
                 "--detail-on-every-point). Prints one line per filled hole and the stage timings.\n"
                 "Normals are estimated when INPUT has none.\n\n"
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

void printFilled(const FillResult& result) {
    std::size_t added = 0;
    for (const FilledHole& hole : result.holes) added += hole.patch.added;
    std::printf("spacing %.6g, closure %.2f, %zu loop(s) detected, %zu filled, %zu point(s) added\n", result.spacing,
                result.closure, result.loops.size(), result.holes.size(), added);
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
        const std::string& error = hole.patch.error.empty() ? hole.detail.error : hole.patch.error;
        const double energyDrop = hole.detail.energyStart > 0 ? hole.detail.energyEnd / hole.detail.energyStart : 0.0;
        std::printf("%4d  %-6s  %7zu  %12.6g  %7zu  %7zu  %8.2f  %6d  %5d  %8.3f  %9.3f  %s\n", hole.loop.id,
                    hole.loop.kind(), hole.loop.points.size(), hole.loop.diameter, hole.patch.regionPoints,
                    hole.patch.added, hole.patch.spacing > 0 ? hole.patch.offset / hole.patch.spacing : 0.0,
                    hole.patch.rbfLevels, hole.detail.iterations, energyDrop, hole.detail.meanDisplacement,
                    !error.empty()    ? error.c_str()
                    : hole.detail.ran ? "ok"
                                      : "ok (smooth)");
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
    CommandLine line;
    const int code = parseCommandLine(
        argc, argv, "fill", OptionScope::Fill, printFillUsage,
        [&](int& i) { return parseHoleChoice(argc, argv, i, line.options.select); }, line);
    if (code >= 0) return code;
    const std::string& input = line.input;
    const std::string& output = line.output;
    const FillOptions& options = line.options;
    const bool ascii = line.ascii, quiet = line.quiet;
    if (options.select.minDiameter > options.select.maxDiameter) {
        std::fprintf(stderr, "mend fill: --min-diameter exceeds --max-diameter\n");
        return kUsage;
    }

    ply::PlyData data;
    try {
        data = ply::read(input);
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend fill: %s\n", error.what());
        return kInputError;
    }

    FillResult result;
    try {
        const InterruptGuard guard;
        CommandInterrupter printer("fill", quiet);
        result = fillHoles(data.cloud, options, &printer);
    } catch (const Cancelled&) {
        std::fprintf(stderr, "mend fill: interrupted\n");
        return kCancelled;
    } catch (const InputError& error) {
        std::fprintf(stderr, "mend fill: %s\n", error.what());
        return kInputError;
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend fill: internal error: %s\n", error.what());
        return kInternal;
    }

    printFilled(result);
    if (!quiet) {
        // energy = final / initial texture energy of the detail stage; |d|/|E| = mean displacement.
        std::fprintf(stderr, "mend fill: %-40s %8s\n", "stage", "seconds");
        for (const StageTiming& timing : result.timings)
            std::fprintf(stderr, "mend fill: %-40s %8.3f\n", timing.name.c_str(), timing.seconds);
    }

    try {
        ply::write(output, result.cloud, data.metadata, ascii ? ply::Format::Ascii : data.metadata.format);
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend fill: cannot write %s: %s\n", output.c_str(), error.what());
        return kOutputError;
    }
    return kOk;
}

}  // namespace mend::cli
