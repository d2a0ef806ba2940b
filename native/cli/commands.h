// Subcommands of build/bin/mend. Each returns the process exit code (ExitCode below).
#pragma once

namespace mend::cli {

/// Exit codes, documented in the README.
enum ExitCode : int {
    kOk = 0,
    kUsage = 2,        ///< bad command line
    kInputError = 3,   ///< unreadable or invalid input file / cloud
    kOutputError = 4,  ///< output could not be written
    kCancelled = 5,    ///< interrupted (SIGINT)
    kHolesFailed = 6,  ///< output written, but some selected holes could not be filled
    kInternal = 70,    ///< unexpected failure (a bug)
};

/// The closing line of each command's --help.
inline constexpr const char* kExitCodesHelp =
    "exit codes: 0 ok, 2 usage, 3 bad input, 4 output not written, 5 interrupted, 6 output written but a hole\n"
    "could not be filled, 70 internal error.\n";

int runInfo(int argc, char** argv);
int runDetect(int argc, char** argv);
int runFill(int argc, char** argv);

}  // namespace mend::cli
