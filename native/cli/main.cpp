// build/bin/mend: the command-line front end (no Blender needed).
#include "commands.h"

#include "mend/interrupter.h"
#include "mend/types.h"

#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>

namespace {

struct Command {
    const char* name;
    const char* summary;
    int (*run)(int, char**);
};

const Command kCommands[] = {
    {"info", "print points, properties, bounding box and spacing of a PLY file", mend::cli::runInfo},
    {"detect", "find hole boundaries; write boundary_probability and hole_id", mend::cli::runDetect},
    {"fill", "fill holes with a smooth patch and synthesized detail", mend::cli::runFill},
};

void printUsage(std::FILE* out) {
    std::fprintf(out,
                 "usage: mend <command> [options]\n\n"
                 "Mend fills holes of scanned point clouds with detail copied from the scan.\n\n"
                 "commands:\n");
    for (const Command& command : kCommands) std::fprintf(out, "  %-8s %s\n", command.name, command.summary);
    std::fprintf(out, "\n'mend <command> --help' describes a command's options.\n");
}

}  // namespace

int main(int argc, char** argv) {
    // A closed stdout (mend fill ... | head -1) makes printing fail with EPIPE instead of
    // killing the process, so the output file is always finished and the exit code is ours.
    std::signal(SIGPIPE, SIG_IGN);
    if (argc < 2) {
        printUsage(stderr);
        return mend::cli::kUsage;
    }
    const std::string name = argv[1];
    if (name == "--help" || name == "-h" || name == "help") {
        printUsage(stdout);
        return mend::cli::kOk;
    }
    if (name == "--version") {
        std::printf("mend 0.1.0\n");
        return mend::cli::kOk;
    }
    for (const Command& command : kCommands) {
        if (name != command.name) continue;
        // Last line of defence: whatever a command lets escape becomes a documented exit code
        // and a message, never std::terminate (an abort and a core dump).
        try {
            return command.run(argc - 1, argv + 1);
        } catch (const mend::Cancelled&) {
            std::fprintf(stderr, "mend %s: interrupted\n", command.name);
            return mend::cli::kCancelled;
        } catch (const mend::InputError& error) {
            std::fprintf(stderr, "mend %s: %s\n", command.name, error.what());
            return mend::cli::kInputError;
        } catch (const std::bad_alloc&) {
            std::fprintf(stderr, "mend %s: out of memory\n", command.name);
            return mend::cli::kInputError;
        } catch (const std::exception& error) {
            std::fprintf(stderr, "mend %s: internal error: %s\n", command.name, error.what());
            return mend::cli::kInternal;
        } catch (...) {
            std::fprintf(stderr, "mend %s: internal error: unknown exception\n", command.name);
            return mend::cli::kInternal;
        }
    }
    std::fprintf(stderr, "mend: unknown command '%s'\n\n", name.c_str());
    printUsage(stderr);
    return mend::cli::kUsage;
}
