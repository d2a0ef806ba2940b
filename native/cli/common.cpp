#include "common.h"

#include "commands.h"

#include <csignal>
#include <cstdint>
#include <cstdlib>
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
    char* end = nullptr;
    value = std::strtod(text, &end);
    return end != text && *end == '\0';
}

bool parseIds(const std::string& text, std::vector<int32_t>& ids) {
    std::stringstream stream(text);
    std::string item;
    while (std::getline(stream, item, ',')) {
        char* end = nullptr;
        const long id = std::strtol(item.c_str(), &end, 10);
        if (item.empty() || *end != '\0' || id < 0 || id > INT32_MAX) return false;
        ids.push_back(static_cast<int32_t>(id));
    }
    return !ids.empty();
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
        setOption(options, name, std::string_view(value));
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
