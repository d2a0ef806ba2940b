// mend._native.options: the option registry (mend/options.h) as Python data, and the one
// conversion of Python option values that detect_holes and fill_holes share.
#include "bindings.h"

namespace mend::python {

namespace {

const char* kindName(OptionKind kind) {
    switch (kind) {
        case OptionKind::Integer: return "integer";
        case OptionKind::Flag: return "flag";
        case OptionKind::Choice: return "choice";
        case OptionKind::Real: break;
    }
    return "real";
}

/// A value in its Python type: float, int, bool or the choice's name.
py::object pythonValue(const OptionSpec& spec, double value) {
    switch (spec.kind) {
        case OptionKind::Integer: return py::int_(static_cast<long long>(value));
        case OptionKind::Flag: return py::bool_(value != 0.0);
        case OptionKind::Choice: return py::str(spec.format(value));
        case OptionKind::Real: break;
    }
    return py::float_(value);
}

py::dict describe(const OptionSpec& spec) {
    py::dict out;
    out["name"] = spec.name;
    out["group"] = spec.group;
    out["scope"] = spec.scope == OptionScope::Detect ? "detect" : "fill";
    out["kind"] = kindName(spec.kind);
    out["default"] = pythonValue(spec, spec.defaultValue());
    const bool ranged = spec.kind == OptionKind::Real || spec.kind == OptionKind::Integer;
    out["minimum"] = ranged ? pythonValue(spec, spec.minimum) : py::none();
    out["maximum"] = ranged ? pythonValue(spec, spec.maximum) : py::none();
    out["unit"] = spec.unit;
    out["help"] = spec.help;
    out["choices"] = spec.choices;
    // The texts `mend --help` prints, so that every front end shows the same ones.
    out["default_text"] = spec.format(spec.defaultValue());
    out["range_text"] = spec.describeRange();
    return out;
}

/// One Python value into the option (InputError for a wrong type or a value out of range).
void setFromPython(FillOptions& options, const OptionSpec& spec, const py::handle& value) {
    if (spec.kind == OptionKind::Choice) {
        if (!py::isinstance<py::str>(value))
            throw InputError(spec.name + " must be " + spec.describeRange() + ", got " + std::string(py::repr(value)));
        return setOption(options, spec.name, std::string_view(value.cast<std::string>()));
    }
    if (spec.kind == OptionKind::Flag && !py::hasattr(value, "__float__"))
        throw InputError(spec.name + " must be on or off (True or False), got " + std::string(py::repr(value)));
    if (py::isinstance<py::str>(value) || !py::hasattr(value, "__float__"))
        throw InputError(spec.name + " expects a number (" + spec.describeRange() + "), got " +
                         std::string(py::repr(value)));
    double number = 0.0;
    try {
        number = py::float_(py::reinterpret_borrow<py::object>(value)).cast<double>();
    } catch (const py::error_already_set&) {  // an int too large for a double
        number = std::numeric_limits<double>::infinity();
    }
    setOption(options, spec.name, number);
}

}  // namespace

FillOptions optionsFrom(const py::dict& values, OptionScope scope) {
    FillOptions options;
    for (const auto& [key, value] : values) {
        const std::string name = py::str(key);
        const OptionSpec* spec = findOption(name);
        if (!spec) {
            std::string names;
            for (const OptionSpec& other : optionRegistry())
                if (scope == OptionScope::Fill || other.scope == OptionScope::Detect)
                    names += (names.empty() ? "" : ", ") + other.name;
            throw InputError("unknown option '" + name + "'; the options are " + names);
        }
        if (scope == OptionScope::Detect && spec->scope != OptionScope::Detect)
            throw InputError("'" + name + "' is an option of the fill, not of hole detection");
        setFromPython(options, *spec, value);
    }
    return options;
}

void bind_options(py::module_& module) {
    module.def(
        "options",
        [] {
            py::list out;
            for (const OptionSpec& spec : optionRegistry()) out.append(describe(spec));
            return out;
        },
        "Every user-facing option: dicts with name, group, scope ('detect': taken by detect_holes and "
        "fill_holes; 'fill': by fill_holes), kind (real, integer, flag, choice), default, minimum, maximum, unit, "
        "help and choices.");
    module.def(
        "check_options",
        [](const py::dict& values, const std::string& scope) {
            if (scope != "detect" && scope != "fill") throw InputError("scope must be 'detect' or 'fill'");
            validateOptions(optionsFrom(values, scope == "detect" ? OptionScope::Detect : OptionScope::Fill),
                            scope == "detect" ? OptionScope::Detect : OptionScope::Fill);
        },
        py::arg("options"), py::arg("scope") = "fill",
        "Raises InputError (a ValueError) naming the first option that is unknown, of the wrong type or out of "
        "range; returns None when every one is valid.");
}

}  // namespace mend::python
