// mend detect: hole boundaries of a PLY cloud, written back as per-point attributes.
#include "commands.h"

#include "mend/holes/detect.h"
#include "mend/io/ply.h"

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

namespace mend::cli {

namespace {

volatile std::sig_atomic_t gInterrupted = 0;

void onInterrupt(int) { gInterrupted = 1; }

/// Cancels the detection when SIGINT arrives (Ctrl-C): the stages stop at their next check.
class SignalInterrupter : public Interrupter {
  public:
    bool wasInterrupted(int = -1) override { return gInterrupted != 0; }
};

void printDetectUsage(std::FILE* out) {
    const DetectOptions defaults;
    std::fprintf(out,
                 "usage: mend detect INPUT.ply -o OUTPUT.ply [options]\n\n"
                 "Finds the holes (and the outer border of an open scan) and writes OUTPUT with every\n"
                 "property of INPUT plus boundary_probability (float, 0-1) and hole_id (int: the loop id on\n"
                 "the loop's points, -1 elsewhere). Prints one line per loop. Normals are estimated\n"
                 "when INPUT has none. Lengths are in units of the local point spacing.\n\n"
                 "options:\n"
                 "  -o, --output PATH      output PLY (required)\n"
                 "  --threshold T          boundary probability of a candidate (default %.2f)\n"
                 "  --min-points N         drop loops with fewer points (default %d)\n"
                 "  --min-perimeter S      drop loops shorter than S spacings (default %.1f)\n"
                 "  --k K                  neighbours per point (default %d)\n"
                 "  --link-radius S        link candidates closer than S spacings (default %.1f)\n"
                 "  --min-regularity R     below this sampling regularity (white-noise-like points)\n"
                 "                         detect on a blue-noise subset; 0 turns it off (default %.2f)\n"
                 "  --ascii                write ascii PLY (default: the input's format)\n"
                 "  -q, --quiet            no loop table\n"
                 "  -h, --help             this text\n\n"
                 "exit codes: 0 ok, 2 usage, 3 bad input, 4 output not written, 5 interrupted.\n",
                 defaults.loops.threshold, defaults.loops.minPoints, defaults.loops.minPerimeter,
                 defaults.boundary.k, defaults.loops.linkRadius, defaults.regularity.minRegularity);
}

/// Parses a number argument; false (with a message) when it is missing or malformed.
bool parseNumber(int argc, char** argv, int& i, double& value) {
    const std::string option = argv[i];
    if (i + 1 >= argc) {
        std::fprintf(stderr, "mend detect: %s needs a value\n", option.c_str());
        return false;
    }
    const char* text = argv[++i];
    char* end = nullptr;
    value = std::strtod(text, &end);
    if (end == text || *end != '\0') {
        std::fprintf(stderr, "mend detect: %s expects a number, got '%s'\n", option.c_str(), text);
        return false;
    }
    return true;
}

/// Adds (or replaces, when an attribute of that name has another type) a scalar column.
Attribute& freshAttribute(PointCloud& cloud, const std::string& name, ScalarType type) {
    if (const Attribute* existing = cloud.find(name); existing && (existing->type != type || existing->components != 1))
        cloud.removeAttribute(name);
    return cloud.addAttribute(name, type, 1);
}

void printLoops(const DetectionResult& result) {
    int holes = 0, borders = 0;
    for (const HoleLoop& loop : result.loops) (loop.isBorder ? borders : holes)++;
    std::printf("spacing %.6g, %d hole(s), %d border(s)%s\n", result.spacing, holes, borders,
                result.normalsEstimated ? " (normals estimated)" : "");
    if (result.loops.empty()) return;
    std::printf("%4s  %-6s  %7s  %12s  %12s  %12s\n", "id", "kind", "points", "perimeter", "diameter", "area");
    for (const HoleLoop& loop : result.loops)
        std::printf("%4d  %-6s  %7zu  %12.6g  %12.6g  %12.6g\n", loop.id, loop.kind(), loop.points.size(), loop.perimeter,
                    loop.diameter, loop.area);
}

}  // namespace

int runDetect(int argc, char** argv) {
    std::string input, output;
    DetectOptions options;
    bool ascii = false, quiet = false;
    for (int i = 1; i < argc; ++i) {
        const std::string argument = argv[i];
        double value = 0.0;
        if (argument == "--help" || argument == "-h") {
            printDetectUsage(stdout);
            return kOk;
        } else if (argument == "-o" || argument == "--output") {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "mend detect: %s needs a path\n", argument.c_str());
                return kUsage;
            }
            output = argv[++i];
        } else if (argument == "--threshold") {
            if (!parseNumber(argc, argv, i, value)) return kUsage;
            if (!(value >= 0.0 && value <= 1.0)) {
                std::fprintf(stderr, "mend detect: --threshold must be in [0, 1]\n");
                return kUsage;
            }
            options.loops.threshold = value;
        } else if (argument == "--min-points") {
            if (!parseNumber(argc, argv, i, value)) return kUsage;
            if (!(value >= 0.0)) {
                std::fprintf(stderr, "mend detect: --min-points must be non-negative\n");
                return kUsage;
            }
            options.loops.minPoints = static_cast<int>(value);
        } else if (argument == "--min-perimeter") {
            if (!parseNumber(argc, argv, i, value)) return kUsage;
            options.loops.minPerimeter = value;
        } else if (argument == "--k") {
            if (!parseNumber(argc, argv, i, value)) return kUsage;
            if (!(value >= 3.0 && value <= 256.0)) {
                std::fprintf(stderr, "mend detect: --k must be in [3, 256]\n");
                return kUsage;
            }
            options.boundary.k = static_cast<int>(value);
        } else if (argument == "--link-radius") {
            if (!parseNumber(argc, argv, i, value)) return kUsage;
            if (!(value > 0.0)) {
                std::fprintf(stderr, "mend detect: --link-radius must be positive\n");
                return kUsage;
            }
            options.loops.linkRadius = value;
        } else if (argument == "--min-regularity") {
            if (!parseNumber(argc, argv, i, value)) return kUsage;
            if (!(value >= 0.0)) {
                std::fprintf(stderr, "mend detect: --min-regularity must be non-negative\n");
                return kUsage;
            }
            options.regularity.minRegularity = value;
        } else if (argument == "--ascii") {
            ascii = true;
        } else if (argument == "-q" || argument == "--quiet") {
            quiet = true;
        } else if (!argument.empty() && argument[0] == '-') {
            std::fprintf(stderr, "mend detect: unknown option '%s'\n\n", argument.c_str());
            printDetectUsage(stderr);
            return kUsage;
        } else if (input.empty()) {
            input = argument;
        } else {
            std::fprintf(stderr, "mend detect: expected one input, got '%s' and '%s'\n", input.c_str(), argument.c_str());
            return kUsage;
        }
    }
    if (input.empty() || output.empty()) {
        std::fprintf(stderr, "mend detect: %s\n\n", input.empty() ? "no input file" : "no output file (-o)");
        printDetectUsage(stderr);
        return kUsage;
    }

    ply::PlyData data;
    DetectionResult result;
    try {
        data = ply::read(input);
        if (data.cloud.size() == 0) throw InputError(input + " has no points");
        gInterrupted = 0;
        auto previous = std::signal(SIGINT, onInterrupt);
        SignalInterrupter interrupter;
        try {
            result = detectHoles(data.cloud, options, &interrupter);
        } catch (...) {
            std::signal(SIGINT, previous);
            throw;
        }
        std::signal(SIGINT, previous);

        Attribute& probability = freshAttribute(data.cloud, "boundary_probability", ScalarType::Float32);
        std::copy(result.probability.begin(), result.probability.end(), probability.data<float>());
        Attribute& holeId = freshAttribute(data.cloud, "hole_id", ScalarType::Int32);
        std::copy(result.holeId.begin(), result.holeId.end(), holeId.data<int32_t>());
    } catch (const Cancelled&) {
        std::fprintf(stderr, "mend detect: interrupted\n");
        return kCancelled;
    } catch (const InputError& error) {
        std::fflush(stdout);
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
        ply::write(output, data);
    } catch (const std::exception& error) {
        std::fprintf(stderr, "mend detect: cannot write %s: %s\n", output.c_str(), error.what());
        return kOutputError;
    }
    // Said even with -q: the loops then name only the subset's points.
    if (!result.subsetRows.empty())
        std::printf("irregular sampling (regularity %.2f): detected on a blue-noise subset of %zu of %zu points\n",
                    result.samplingRegularity, result.subsetRows.size(), result.probability.size());
    if (!quiet) printLoops(result);
    return kOk;
}

}  // namespace mend::cli
