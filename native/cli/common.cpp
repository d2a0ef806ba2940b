#include "common.h"

#include "commands.h"

#include <cctype>
#include <charconv>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

namespace mend::cli {

namespace {

volatile std::sig_atomic_t gInterrupted = 0;

void onInterrupt(int) { gInterrupted = 1; }

/// Width of the flag column of the usage text.
constexpr int kFlagColumn = 30;

/// The value a flag takes in the usage text: "on|off", "NAME|NAME", "N" or "X".
std::string valueHint(const OptionSpec& spec) {
    switch (spec.kind) {
        case OptionKind::Flag: return "[on|off]";
        case OptionKind::Choice: {
            std::string names;
            for (const std::string& choice : spec.choices) names += (names.empty() ? "" : "|") + choice;
            return names;
        }
        case OptionKind::Integer: return "N";
        case OptionKind::Real: break;
    }
    return "X";
}

ply::Property* findLayout(ply::Metadata& metadata, const std::string& name) {
    for (ply::Property& property : metadata.vertexLayout)
        if (property.name == name && !property.isList) return &property;
    return nullptr;
}

bool isFlagWord(const char* text) {
    const std::string word = text;
    return word == "on" || word == "off" || word == "true" || word == "false" || word == "yes" || word == "no";
}

}  // namespace

InterruptGuard::InterruptGuard() {
    gInterrupted = 0;
    previous_ = std::signal(SIGINT, onInterrupt);
}

InterruptGuard::~InterruptGuard() { std::signal(SIGINT, previous_); }

void CommandInterrupter::start(const char* name) {
    if (name && !quiet_) std::fprintf(stderr, "mend %s: %s...\n", command_, name);
}

bool CommandInterrupter::wasInterrupted(int) { return gInterrupted != 0; }

bool parseNumber(const char* text, double& value) {
    const char* begin = text[0] == '+' && text[1] != '-' ? text + 1 : text;
    const char* end = begin + std::strlen(begin);
    const auto [stop, error] = std::from_chars(begin, end, value);
    if (error == std::errc::result_out_of_range) {
        // from_chars leaves value unset on overflow and underflow: strtod rounds them (to +-inf
        // or to a tiny or zero value), which the ranges then judge.
        value = std::strtod(begin, nullptr);
        return stop == end;
    }
    return begin != end && error == std::errc() && stop == end;
}

bool parseInteger(const char* text, int64_t& value) {
    const char* begin = text[0] == '+' && text[1] != '-' ? text + 1 : text;
    const char* end = begin + std::strlen(begin);
    const auto [stop, error] = std::from_chars(begin, end, value);
    return begin != end && error == std::errc() && stop == end;
}

bool parseIds(const std::string& text, std::vector<int32_t>& ids) {
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ',')) {
        int64_t id = 0;
        if (!parseInteger(item.c_str(), id) || id < 0 || id > INT32_MAX) return false;
        ids.push_back(static_cast<int32_t>(id));
    }
    return !ids.empty();
}

ply::PlyData readInput(const std::string& path, const char* command) {
    ply::PlyData data;
    try {
        data = ply::read(path);
    } catch (const std::exception&) {
        if (gInterrupted) throw Cancelled();  // Ctrl-C cut a pipe short: that is the cause
        throw;
    }
    if (gInterrupted) throw Cancelled();
    for (const std::string& warning : data.warnings)
        std::fprintf(stderr, "mend %s: warning: %s\n", command, warning.c_str());
    return data;
}

bool isObjPath(const std::string& path) {
    if (path.size() < 4) return false;
    std::string tail = path.substr(path.size() - 4);
    for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return tail == ".obj";
}

io::MeshFile readMeshInput(const std::string& path, const char* command) {
    io::MeshFile mesh;
    if (isObjPath(path)) {
        mesh = io::readMeshFile(path);
        if (gInterrupted) throw Cancelled();
        return mesh;
    }
    mesh.ply = readInput(path, command);
    io::plyTriangles(mesh.ply, mesh.triangles, mesh.faceOf);
    return mesh;
}

void printMeshReport(const MeshReport& report, const char* what) {
    std::printf("%s: %zu triangles, %zu edges, %zu boundary edges", what, report.triangles, report.edges,
                report.boundaryEdges);
    const std::pair<const char*, std::size_t> defects[] = {
        {"non-manifold edges", report.nonManifoldEdges},
        {"non-manifold vertices", report.nonManifoldVertices},
        {"inconsistently oriented edges", report.inconsistentEdges},
        {"degenerate triangles (left out)", report.degenerateTriangles},
        {"duplicate triangles (left out)", report.duplicateTriangles},
        {"vertices at the position of another (welded)", report.weldedVertices},
        {"open boundary chains (not holes)", report.openChains},
        {"boundary chains closed along a non-manifold seam", report.chainsClosedAlongSeams}};
    for (const auto& [name, count] : defects)
        if (count > 0) std::printf(", %zu %s", count, name);
    std::printf("\n");
}

void keepClashingProperties(ply::PlyData& data, const std::vector<std::string>& names, const char* command) {
    for (const std::string& name : names) {
        Attribute* attribute = data.cloud.find(name);
        if (!attribute) continue;
        std::string kept = name + "_input";
        for (int n = 2; data.cloud.find(kept) || findLayout(data.metadata, kept); ++n)
            kept = name + "_input_" + std::to_string(n);
        attribute->name = kept;
        if (ply::Property* property = findLayout(data.metadata, name)) property->name = kept;
        std::fprintf(stderr, "mend %s: the input's property '%s' is kept as '%s' (Mend writes its own '%s')\n", command,
                     name.c_str(), kept.c_str(), name.c_str());
    }
}

std::string flagOf(const OptionSpec& spec) {
    std::string flag = "--" + spec.name;
    for (char& c : flag)
        if (c == '_') c = '-';
    return flag;
}

ParseResult parseRegistryOption(int argc, char** argv, int& i, OptionScope scope, FillOptions& options,
                                const char* command) {
    const std::string argument = argv[i];
    std::string name, value;
    bool haveValue = false;
    if (argument == "--set") {
        const std::string assignment = i + 1 < argc ? argv[i + 1] : "";
        const std::size_t equals = assignment.find('=');
        if (equals == std::string::npos || equals == 0) {
            std::fprintf(stderr, "mend %s: --set expects NAME=VALUE, got '%s'\n", command, assignment.c_str());
            return ParseResult::Error;
        }
        ++i;
        name = assignment.substr(0, equals);
        value = assignment.substr(equals + 1);
        haveValue = true;
    } else {
        const OptionSpec* match = nullptr;
        for (const OptionSpec& spec : optionRegistry())
            if (flagOf(spec) == argument) match = &spec;
        if (!match) return ParseResult::NotAnOption;
        name = match->name;
        if (match->kind == OptionKind::Flag) {
            haveValue = true;  // a flag alone means on
            value = i + 1 < argc && isFlagWord(argv[i + 1]) ? argv[++i] : "on";
        } else if (i + 1 < argc) {
            value = argv[++i];
            haveValue = true;
        }
    }
    const OptionSpec* spec = findOption(name);
    if (spec && scope == OptionScope::Detect && spec->scope != OptionScope::Detect) spec = nullptr;
    if (!spec) {
        std::fprintf(stderr, "mend %s: no option '%s' (see mend %s --help)\n", command, name.c_str(), command);
        return ParseResult::Error;
    }
    if (!haveValue) {
        std::fprintf(stderr, "mend %s: %s needs a value (%s)\n", command, argument.c_str(),
                     spec->describeRange().c_str());
        return ParseResult::Error;
    }
    try {
        if (spec->kind == OptionKind::Integer || spec->kind == OptionKind::Real) {
            // Exact parsing here (strtod would take " -1", "0x10" or a wrapped 2^64).
            double number = 0;
            int64_t whole = 0;
            const bool parsed = spec->kind == OptionKind::Integer ? parseInteger(value.c_str(), whole)
                                                                  : parseNumber(value.c_str(), number);
            if (!parsed)
                throw InputError(spec->name + " expects " +
                                 (spec->kind == OptionKind::Integer ? "a whole number" : "a number") + " (" +
                                 spec->describeRange() + "), got '" + value + "'");
            if (spec->kind == OptionKind::Integer) number = static_cast<double>(whole);
            setOption(options, name, number);
        } else {
            setOption(options, name, std::string_view(value));
        }
    } catch (const InputError& error) {
        std::fprintf(stderr, "mend %s: %s\n", command, error.what());
        return ParseResult::Error;
    }
    return ParseResult::Set;
}

void printRegistryOptions(std::FILE* out, OptionScope scope) {
    std::string group;
    for (const OptionSpec& spec : optionRegistry()) {
        if (scope == OptionScope::Detect && spec.scope != OptionScope::Detect) continue;
        if (spec.group != group) {
            group = spec.group;
            std::fprintf(out, "\n%s options:\n", group.c_str());
        }
        const std::string flag = flagOf(spec) + " " + valueHint(spec);
        std::fprintf(out, "  %-*s default %s; %s\n      %s\n", kFlagColumn, flag.c_str(),
                     spec.format(spec.defaultValue()).c_str(), spec.describeRange().c_str(), spec.help.c_str());
    }
    std::fprintf(out, "\n  %-*s sets any option above by its name\n", kFlagColumn, "--set NAME=VALUE");
}

int parseCommandLine(int argc, char** argv, const char* command, OptionScope scope, void (*usage)(std::FILE*),
                     const std::function<ParseResult(int& i)>& extra, CommandLine& line) {
    for (int i = 1; i < argc; ++i) {
        const std::string argument = argv[i];
        ParseResult parsed = parseRegistryOption(argc, argv, i, scope, line.options, command);
        if (parsed == ParseResult::NotAnOption && extra) parsed = extra(i);
        if (parsed == ParseResult::Error) return kUsage;
        if (parsed == ParseResult::Set) continue;
        if (argument == "--help" || argument == "-h") {
            usage(stdout);
            return kOk;
        } else if (argument == "-o" || argument == "--output") {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "mend %s: %s needs a path\n", command, argument.c_str());
                return kUsage;
            }
            line.output = argv[++i];
        } else if (argument == "--ascii") {
            line.ascii = true;
        } else if (argument == "-q" || argument == "--quiet") {
            line.quiet = true;
        } else if (!argument.empty() && argument[0] == '-') {
            std::fprintf(stderr, "mend %s: unknown option '%s'\n\n", command, argument.c_str());
            usage(stderr);
            return kUsage;
        } else if (line.input.empty()) {
            line.input = argument;
        } else {
            std::fprintf(stderr, "mend %s: expected one input, got '%s' and '%s'\n", command, line.input.c_str(),
                         argument.c_str());
            return kUsage;
        }
    }
    if (line.input.empty() || line.output.empty()) {
        std::fprintf(stderr, "mend %s: %s\n\n", command, line.input.empty() ? "no input file" : "no output file (-o)");
        usage(stderr);
        return kUsage;
    }
    return -1;
}

}  // namespace mend::cli
