// The options a user can set, each declared once: its name, the field of FillOptions it sets,
// its valid range, unit and one line of help (its default is the field's initializer). The
// Python bindings, the API's checks, the CLI's flags and --set, and the Blender add-on's
// properties and panels are all made from this table.
#pragma once

#include "mend/pipeline.h"

#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace mend {

enum class OptionKind {
    Real,     ///< any value in the range
    Integer,  ///< whole numbers in the range
    Flag,     ///< 0 (off) or 1 (on)
    Choice,   ///< the index of one of `choices`
};

/// Which calls read an option: detection options are taken by detectHoles and by the fill
/// (which detects first); fill options by the fill only.
enum class OptionScope { Detect, Fill };

struct OptionSpec {
    std::string name;   ///< snake_case; the CLI spells it --name-with-dashes
    std::string group;  ///< where front ends show it: "detect", "fill", "smooth" or "detail"
    OptionScope scope = OptionScope::Fill;
    OptionKind kind = OptionKind::Real;
    double minimum = 0.0, maximum = 0.0;  ///< valid range, inclusive
    std::string unit;                     ///< "spacings" (the mean point spacing |E|) or empty
    std::string help;                     ///< what it does and when a user would change it
    std::vector<std::string> choices;     ///< Choice: the value names, in index order
    std::function<double(const FillOptions&)> get;
    std::function<void(FillOptions&, double)> set;

    /// The value of a default-constructed FillOptions.
    double defaultValue() const;
    /// A value as text: a number, on/off for a flag, the choice's name.
    std::string format(double value) const;
    /// The range as text, e.g. "[0.5, 20] spacings", "on or off", "trilateral or laplacian".
    std::string describeRange() const;
    /// Empty when `value` is valid for this option, else why not (naming the option, the value
    /// and the range).
    std::string check(double value) const;
};

/// Every user-facing option, in the order front ends list them (detection first).
const std::vector<OptionSpec>& optionRegistry();

/// The option called `name`, or null.
const OptionSpec* findOption(std::string_view name);

/// Sets option `name` after checking it. Throws InputError naming the option, the value and
/// the valid range when the value is out of range (NaN included) or not whole for an integer
/// option, and listing the valid names when the name is unknown.
void setOption(FillOptions& options, std::string_view name, double value);

/// The same from text: a number, on/off/true/false/yes/no/1/0 for a flag, a choice's name.
void setOption(FillOptions& options, std::string_view name, std::string_view text);

/// Throws InputError for the first registry option of `options` that is out of its range, or
/// for values that contradict each other (base_k must exceed detail_k). The fill and hole
/// detection call it before any work; `scope` Detect checks the detection options only.
void validateOptions(const FillOptions& options, OptionScope scope = OptionScope::Fill);

/// validateOptions for the detection options of a detectHoles call.
void validateOptions(const DetectOptions& options);

}  // namespace mend
