// mend fill: holes of a PLY cloud filled with smooth patches and synthesized detail, written
// with every input property.
#include "commands.h"
#include "common.h"

#include "mend/pipeline.h"
#include "mend/io/ply.h"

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
    std::fprintf(out, "\nexit codes: 0 ok, 2 usage, 3 bad input, 4 output not written, 5 interrupted.\n");
}

void printFilled(const FillResult& result) {
    std::size_t added = 0;
    for (const FilledHole& hole : result.holes) added += hole.patch.added;
    std::printf("spacing %.6g, %zu loop(s) detected, %zu filled, %zu point(s) added\n", result.spacing,
                result.loops.size(), result.holes.size(), added);
    if (result.subsetPoints > 0)
        std::printf("irregular sampling (regularity %.2f): detected on a blue-noise subset of %zu of %zu points\n",
                    result.samplingRegularity, result.subsetPoints, result.inputPoints);
    if (result.holes.empty()) return;
    std::printf("%4s  %-6s  %7s  %12s  %7s  %7s  %8s  %6s  %5s  %8s  %9s  %s\n", "id", "kind", "rim", "diameter", "region",
                "added", "R/|E|", "levels", "iters", "energy", "|d|/|E|", "status");
    for (const FilledHole& hole : result.holes) {
        const std::string& error = hole.patch.error.empty() ? hole.detail.error : hole.patch.error;
        const double energyDrop = hole.detail.energyStart > 0 ? hole.detail.energyEnd / hole.detail.energyStart : 0.0;
        std::printf("%4d  %-6s  %7zu  %12.6g  %7zu  %7zu  %8.2f  %6d  %5d  %8.3f  %9.3f  %s\n", hole.loop.id, hole.loop.kind(),
                    hole.loop.points.size(), hole.loop.diameter, hole.patch.regionPoints, hole.patch.added,
                    hole.patch.spacing > 0 ? hole.patch.offset / hole.patch.spacing : 0.0, hole.patch.rbfLevels,
                    hole.detail.iterations, energyDrop, hole.detail.meanDisplacement,
                    !error.empty() ? error.c_str() : hole.detail.ran ? "ok" : "ok (smooth)");
    }
}

}  // namespace

int runFill(int argc, char** argv) {
    std::string input, output;
    FillOptions options;
    bool ascii = false, quiet = false;
    for (int i = 1; i < argc; ++i) {
        const std::string argument = argv[i];
        const ParseResult parsed = parseRegistryOption(argc, argv, i, OptionScope::Fill, options, "fill");
        if (parsed == ParseResult::Error) return kUsage;
        if (parsed == ParseResult::Set) continue;
        auto value = [&](const char* what) -> const char* {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "mend fill: %s needs %s\n", argument.c_str(), what);
                return nullptr;
            }
            return argv[++i];
        };
        if (argument == "--help" || argument == "-h") {
            printFillUsage(stdout);
            return kOk;
        } else if (argument == "-o" || argument == "--output") {
            const char* path = value("a path");
            if (!path) return kUsage;
            output = path;
        } else if (argument == "--holes") {
            const char* list = value("a list of ids");
            if (!list) return kUsage;
            if (!parseIds(list, options.select.ids)) {
                std::fprintf(stderr, "mend fill: --holes expects ids like 0,3,4, got '%s'\n", list);
                return kUsage;
            }
        } else if (argument == "--min-diameter" || argument == "--max-diameter") {
            const char* text = value("a length");
            double number = 0;
            if (!text) return kUsage;
            if (!parseNumber(text, number) || !(number >= 0)) {
                std::fprintf(stderr, "mend fill: %s expects a non-negative number, got '%s'\n", argument.c_str(), text);
                return kUsage;
            }
            (argument == "--min-diameter" ? options.select.minDiameter : options.select.maxDiameter) = number;
        } else if (argument == "--ascii") {
            ascii = true;
        } else if (argument == "-q" || argument == "--quiet") {
            quiet = true;
        } else if (!argument.empty() && argument[0] == '-') {
            std::fprintf(stderr, "mend fill: unknown option '%s'\n\n", argument.c_str());
            printFillUsage(stderr);
            return kUsage;
        } else if (input.empty()) {
            input = argument;
        } else {
            std::fprintf(stderr, "mend fill: expected one input, got '%s' and '%s'\n", input.c_str(), argument.c_str());
            return kUsage;
        }
    }
    if (input.empty() || output.empty()) {
        std::fprintf(stderr, "mend fill: %s\n\n", input.empty() ? "no input file" : "no output file (-o)");
        printFillUsage(stderr);
        return kUsage;
    }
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
