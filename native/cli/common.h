// What the subcommands share: Ctrl-C handling, number parsing, and the options of the registry
// (mend/options.h) as command-line flags.
#pragma once

#include "mend/interrupter.h"
#include "mend/io/mesh_file.h"
#include "mend/io/ply.h"
#include "mend/mesh/boundary_loops.h"
#include "mend/options.h"

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace mend::cli {

/// While alive, SIGINT (Ctrl-C) asks the running call to stop: the stages throw Cancelled at
/// their next check. The previous handler is restored on destruction (also on exceptions).
class InterruptGuard {
  public:
    InterruptGuard();
    ~InterruptGuard();
    InterruptGuard(const InterruptGuard&) = delete;
    InterruptGuard& operator=(const InterruptGuard&) = delete;

  private:
    void (*previous_)(int);
};

/// The interrupter the commands give the library: cancels once SIGINT arrived under an
/// InterruptGuard, and prints each stage as it starts on stderr unless quiet.
class CommandInterrupter : public Interrupter {
  public:
    CommandInterrupter(const char* command, bool quiet) : command_(command), quiet_(quiet) {}
    void start(const char* name) override;
    bool wasInterrupted(int percent = -1) override;

  private:
    const char* command_;
    bool quiet_;
};

/// A decimal number ("12", "-0.5", "+3e-4", "inf") into value, the whole text and nothing
/// else (no blanks, no hexadecimal); false when the text is not one.
bool parseNumber(const char* text, double& value);

/// A whole decimal number ("42", "-7"), the whole text and nothing else, into value; false when
/// the text is not one or does not fit in 64 bits.
bool parseInteger(const char* text, int64_t& value);

/// Comma-separated non-negative ids ("0,3,4") appended to ids; false when malformed or empty.
bool parseIds(const std::string& text, std::vector<int32_t>& ids);

/// Reads the input PLY of a command: the reader's warnings go to stderr (even with -q: they say
/// what of the input is not used as the user may expect). Throws what ply::read throws, and
/// Cancelled when Ctrl-C came while reading.
ply::PlyData readInput(const std::string& path, const char* command);

/// Whether a path names an OBJ file (.obj, any case).
bool isObjPath(const std::string& path);

/// The input as a mesh: PLY (its face element, if any, fan-triangulated) or OBJ. A file
/// without faces gives no triangles (a cloud).
io::MeshFile readMeshInput(const std::string& path, const char* command);

/// One line on the input mesh's topology (faces, boundary edges, and each kind of defect found).
void printMeshReport(const MeshReport& report, const char* what);

/// Input vertex properties named like the columns a command writes (`names`) are kept under
/// the first free name `<name>_input`, `<name>_input_2`, ..., in their place, with a note on
/// stderr: Mend's columns never overwrite the user's.
void keepClashingProperties(ply::PlyData& data, const std::vector<std::string>& names, const char* command);

/// The command-line flag of an option: --name-with-dashes.
std::string flagOf(const OptionSpec& spec);

/// Whether argv[i] is an option of the registry within `scope` (`--<flag> VALUE`, a flag alone
/// meaning on, or `--set name=value`), and if so sets it in `options` (i moves past its value).
enum class ParseResult { NotAnOption, Set, Error };
ParseResult parseRegistryOption(int argc, char** argv, int& i, OptionScope scope, FillOptions& options,
                                const char* command);

/// The registry's options of `scope` as usage lines: flag, value, default, range and help.
void printRegistryOptions(std::FILE* out, OptionScope scope);

/// What a subcommand's command line gives: its input, -o output, --ascii, -q and the options.
struct CommandLine {
    std::string input, output;
    FillOptions options;
    bool ascii = false, quiet = false;
};

/// Parses argv (argv[0] the command's name) into `line`: the registry's options of `scope`,
/// -o/--output, --ascii, -q/--quiet, -h/--help and one input; `extra` is offered every other
/// argument first (it takes argv[i] and its values, moving i past them, and prints its own
/// errors). Returns -1 to go on, else the exit code (kOk after --help, kUsage after an error,
/// with the usage printed where it helps).
int parseCommandLine(int argc, char** argv, const char* command, OptionScope scope, void (*usage)(std::FILE*),
                     const std::function<ParseResult(int& i)>& extra, CommandLine& line);

}  // namespace mend::cli
