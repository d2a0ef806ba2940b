#include "mend/options.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <type_traits>

namespace mend {
namespace {

constexpr const char* kSpacings = "spacings";

/// A field's value as a double (enums by their index).
template <class T>
double toDouble(T value) {
    if constexpr (std::is_enum_v<T>) return static_cast<double>(static_cast<int>(value));
    else return static_cast<double>(value);
}

/// A checked double back into a field's type (enums from their index).
template <class T>
T fromDouble(double value) {
    if constexpr (std::is_enum_v<T>) return static_cast<T>(static_cast<int>(value));
    else if constexpr (std::is_same_v<T, bool>) return value != 0.0;
    else return static_cast<T>(value);
}

/// An entry whose field is reached by `access`, a generic lambda returning a reference to the
/// field of a (const or mutable) FillOptions.
template <class Access>
OptionSpec entry(std::string name, std::string group, OptionScope scope, OptionKind kind, double minimum,
                 double maximum, std::string unit, std::string help, Access access) {
    OptionSpec spec;
    spec.name = std::move(name);
    spec.group = std::move(group);
    spec.scope = scope;
    spec.kind = kind;
    spec.minimum = minimum;
    spec.maximum = maximum;
    spec.unit = std::move(unit);
    spec.help = std::move(help);
    spec.get = [access](const FillOptions& options) { return toDouble(access(options)); };
    spec.set = [access](FillOptions& options, double value) {
        auto& field = access(options);
        field = fromDouble<std::remove_reference_t<decltype(field)>>(value);
    };
    return spec;
}

template <class Access>
OptionSpec detect(std::string name, OptionKind kind, double minimum, double maximum, std::string unit, std::string help,
                  Access access) {
    return entry(std::move(name), "detect", OptionScope::Detect, kind, minimum, maximum, std::move(unit),
                 std::move(help), access);
}

template <class Access>
OptionSpec fill(std::string name, std::string group, OptionKind kind, double minimum, double maximum, std::string unit,
                std::string help, Access access) {
    return entry(std::move(name), std::move(group), OptionScope::Fill, kind, minimum, maximum, std::move(unit),
                 std::move(help), access);
}

using K = OptionKind;

std::vector<OptionSpec> detectionOptions() {
    return {
        detect(
            "threshold", K::Real, 0.0, 1.0, "",
            "Boundary probability from which a point is a rim candidate: raise it when a noisy scan shows false "
            "holes, lower it when a rim is found in pieces",
            [](auto& o) -> auto& { return o.detect.loops.threshold; }),
        detect(
            "boundary_k", K::Integer, 3, 64, "",
            "Neighbours per point for the boundary criteria: more for noisy or unevenly sampled scans (slower), "
            "fewer to find narrower holes",
            [](auto& o) -> auto& { return o.detect.boundary.k; }),
        detect(
            "link_radius", K::Real, 0.5, 10.0, kSpacings,
            "Rim candidates closer than this are linked into one loop: raise it when a sparse rim comes out in pieces",
            [](auto& o) -> auto& { return o.detect.loops.linkRadius; }),
        detect(
            "min_points", K::Integer, 0, 1000000, "",
            "Loops with fewer points are dropped as noise: raise it to ignore small holes",
            [](auto& o) -> auto& { return o.detect.loops.minPoints; }),
        detect(
            "min_perimeter", K::Real, 0.0, 1e6, kSpacings,
            "Loops shorter than this (in the coarsest spacing along the loop) are dropped as noise: raise it to "
            "ignore small holes",
            [](auto& o) -> auto& { return o.detect.loops.minPerimeter; }),
        detect(
            "normal_k", K::Integer, 3, 128, "",
            "Neighbours per normal when the cloud has none (PCA plane fit): more smooths noise, fewer keeps thin "
            "features",
            [](auto& o) -> auto& { return o.detect.normals.k; }),
        detect(
            "min_regularity", K::Real, 0.0, 2.0, "",
            "Below this sampling regularity (white-noise points, such as a random subsample of a scan) detection "
            "runs on a blue-noise subset of the points; 0 turns that off",
            [](auto& o) -> auto& { return o.detect.regularity.minRegularity; }),
    };
}

std::vector<OptionSpec> fillOptions() {
    std::vector<OptionSpec> options = {
        fill(
            "detail", "fill", K::Flag, 0, 1, "",
            "Synthesize surface detail on the smooth patches, copied from the scan around each hole (off: smooth "
            "patches only, faster)",
            [](auto& o) -> auto& { return o.detail; }),
        fill(
            "operator", "fill", K::Choice, 0, 1, "",
            "Detail texture operator (paper eq. 2): trilateral keeps features, laplacian (the plain neighbourhood "
            "mean) is faster and blurs them",
            [](auto& o) -> auto& { return o.detailStage.texture.op; }),
        fill(
            "seed", "fill", K::Integer, 0, 2147483647, "",
            "Seed of every random choice: the same seed gives the same output",
            [](auto& o) -> auto& { return o.seed; }),
        fill(
            "include_borders", "fill", K::Flag, 0, 1, "",
            "Also fill the outer border of an open scan (detection tells it from a hole; it is not filled otherwise)",
            [](auto& o) -> auto& { return o.select.includeBorders; }),
        fill(
            "detail_on_every_point", "fill", K::Flag, 0, 1, "",
            "Write the scan's detail texture on every input point, for viewing (one operator evaluation per point; "
            "no point moves)",
            [](auto& o) -> auto& { return o.detailOnEveryPoint; }),
        fill(
            "attribute_k", "fill", K::Integer, 1, 64, "",
            "New points take the mean float attributes of this many nearest scan points (other attributes, such as "
            "colours and labels, the nearest one's)",
            [](auto& o) -> auto& { return o.attributeK; }),
    };
    for (OptionSpec& spec : options)
        if (spec.name == "operator") spec.choices = {"trilateral", "laplacian"};  // DetailOperator's order
    return options;
}

std::vector<OptionSpec> smoothOptions() {
    return {
        fill(
            "base_offset", "smooth", K::Real, 1.0, 50.0, kSpacings,
            "Width of the ring of scan around a hole that the smooth patch is fitted to: wider for a hole across a "
            "bend, narrower to keep unrelated surface out of the fit",
            [](auto& o) -> auto& { return o.smooth.influence.baseOffset; }),
        fill(
            "finest_support", "smooth", K::Real, 2.0, 30.0, kSpacings,
            "Largest support radius of the finest RBF level (the levels halve from the region's size down to it): "
            "larger gives fewer levels, a smoother patch that follows the rim's relief less",
            [](auto& o) -> auto& { return o.smooth.rbf.finestSupport; }),
        fill(
            "shape_regularization", "smooth", K::Real, 0.0, 10.0, "",
            "How much the coarse RBF levels smooth over the rim's relief where the ring is a simple shape plus relief: "
            "larger gives a calmer patch, 0 interpolates the ring exactly",
            [](auto& o) -> auto& { return o.smooth.shapeRegularization; }),
        fill(
            "voxel_size", "smooth", K::Real, 0.1, 2.0, kSpacings,
            "Voxel edge of the grid the patch is resampled on: smaller follows a strongly curved patch more closely, "
            "at a cubic cost in time and memory",
            [](auto& o) -> auto& { return o.smooth.resample.voxelSize; }),
        fill(
            "disk_packing", "smooth", K::Real, 0.1, 2.0, "",
            "Density of the new points: 0.55 reproduces the scan's density, larger gives fewer points, smaller more",
            [](auto& o) -> auto& { return o.smooth.resample.diskPacking; }),
    };
}

std::vector<OptionSpec> detailOptions() {
    return {
        fill(
            "detail_k", "detail", K::Integer, 4, 64, "",
            "Neighbours of the detail texture (paper eq. 2): the scale of the relief that is copied",
            [](auto& o) -> auto& { return o.detailStage.texture.k; }),
        fill(
            "base_k", "detail", K::Integer, 20, 2000, "",
            "Neighbours of the smooth base surface the relief is measured against (more than detail_k): more keeps "
            "larger relief, fewer follows the shape",
            [](auto& o) -> auto& { return o.detailStage.texture.baseK; }),
        fill(
            "cluster_scale", "detail", K::Real, 1.0, 8.0, kSpacings,
            "Radius of the patching units (paper s, 1.7-4): larger units copy larger pieces of relief and blend more",
            [](auto& o) -> auto& { return o.detailStage.units.clusterScale; }),
        fill(
            "coarse_cluster_scale", "detail", K::Real, 0.0, 20.0, kSpacings,
            "Radius of the units of a first, coarse synthesis that starts the fine one and carries the rim's relief "
            "farther into the hole; 0: one pass (faster)",
            [](auto& o) -> auto& { return o.detailStage.coarseClusterScale; }),
        fill(
            "grid_resolution", "detail", K::Integer, 3, 15, "",
            "Nodes per side of a texture grid (paper M, 5 or 7): fewer is coarser and faster",
            [](auto& o) -> auto& { return o.detailStage.grid.resolution; }),
        fill(
            "constraint_weight", "detail", K::Real, 0.0, 1000.0, "",
            "Pull of the known points around the hole in the texture optimization (paper lambda): larger ties the "
            "fill closer to the rim's own texture",
            [](auto& o) -> auto& { return o.detailStage.synthesis.constraintWeight; }),
        fill(
            "detail_iterations", "detail", K::Integer, 0, 1000, "",
            "Iteration cap of the texture optimization (it also stops when no match changes): fewer is faster",
            [](auto& o) -> auto& { return o.detailStage.synthesis.maxIterations; }),
        fill(
            "max_source_grids", "detail", K::Integer, 16, 100000, "",
            "Source texture grids are taken among this many scan points nearest the hole: more gives the synthesis "
            "more to choose from, at a linear cost",
            [](auto& o) -> auto& { return o.detailStage.maxSourceGrids; }),
        fill(
            "max_amplitude_gain", "detail", K::Real, 1.0, 10.0, "",
            "How far a fill calmer than the surface around its hole may be raised towards that surface's roughness "
            "(1: the fill is only ever scaled down)",
            [](auto& o) -> auto& { return o.detailStage.maxAmplitudeGain; }),
    };
}

std::vector<OptionSpec> makeRegistry() {
    std::vector<OptionSpec> registry;
    for (auto group : {detectionOptions, fillOptions, smoothOptions, detailOptions}) {
        std::vector<OptionSpec> options = group();
        registry.insert(registry.end(), std::make_move_iterator(options.begin()),
                        std::make_move_iterator(options.end()));
    }
    return registry;
}

std::string number(double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%.10g", value);
    return text;
}

std::string lower(std::string_view text) {
    std::string out(text);
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
}

const OptionSpec& requireOption(std::string_view name) {
    if (const OptionSpec* spec = findOption(name)) return *spec;
    std::string names;
    for (const OptionSpec& spec : optionRegistry()) names += (names.empty() ? "" : ", ") + spec.name;
    throw InputError("unknown option '" + std::string(name) + "'; the options are " + names);
}

}  // namespace

double OptionSpec::defaultValue() const { return get(FillOptions{}); }

std::string OptionSpec::format(double value) const {
    if (kind == OptionKind::Flag) return value == 0.0 ? "off" : value == 1.0 ? "on" : number(value);
    if (kind == OptionKind::Choice && value >= 0.0 && value < double(choices.size()) && value == std::floor(value))
        return choices[static_cast<std::size_t>(value)];
    return number(value);
}

std::string OptionSpec::describeRange() const {
    if (kind == OptionKind::Flag) return "on or off";
    if (kind == OptionKind::Choice) {
        std::string text;
        for (std::size_t i = 0; i < choices.size(); ++i)
            text += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
        return text;
    }
    std::string text = "[" + number(minimum) + ", " + number(maximum) + "]";
    if (kind == OptionKind::Integer) text = "a whole number in " + text;
    return unit.empty() ? text : text + " " + unit;
}

std::string OptionSpec::check(double value) const {
    const bool whole = value == std::floor(value);
    const bool inRange = value >= minimum && value <= maximum;  // false for NaN
    if (inRange && (kind == OptionKind::Real || whole)) return {};
    return name + " must be " + describeRange() + ", got " + format(value);
}

const std::vector<OptionSpec>& optionRegistry() {
    static const std::vector<OptionSpec> registry = makeRegistry();
    return registry;
}

const OptionSpec* findOption(std::string_view name) {
    for (const OptionSpec& spec : optionRegistry())
        if (spec.name == name) return &spec;
    return nullptr;
}

void setOption(FillOptions& options, std::string_view name, double value) {
    const OptionSpec& spec = requireOption(name);
    const std::string problem = spec.check(value);
    if (!problem.empty()) throw InputError(problem);
    spec.set(options, value);
}

void setOption(FillOptions& options, std::string_view name, std::string_view text) {
    const OptionSpec& spec = requireOption(name);
    const std::string word = lower(text);
    if (spec.kind == OptionKind::Flag) {
        if (word == "on" || word == "true" || word == "yes" || word == "1") return spec.set(options, 1.0);
        if (word == "off" || word == "false" || word == "no" || word == "0") return spec.set(options, 0.0);
        throw InputError(spec.name + " must be on or off, got '" + std::string(text) + "'");
    }
    if (spec.kind == OptionKind::Choice) {
        for (std::size_t i = 0; i < spec.choices.size(); ++i)
            if (word == spec.choices[i]) return spec.set(options, double(i));
        throw InputError(spec.name + " must be " + spec.describeRange() + ", got '" + std::string(text) + "'");
    }
    const std::string copy(text);
    char* end = nullptr;
    const double value = std::strtod(copy.c_str(), &end);
    if (copy.empty() || end == copy.c_str() || *end != '\0')
        throw InputError(spec.name + " expects a number (" + spec.describeRange() + "), got '" + copy + "'");
    setOption(options, name, value);
}

void validateOptions(const FillOptions& options, OptionScope scope) {
    for (const OptionSpec& spec : optionRegistry()) {
        if (scope == OptionScope::Detect && spec.scope != OptionScope::Detect) continue;
        const std::string problem = spec.check(spec.get(options));
        if (!problem.empty()) throw InputError(problem);
    }
    if (scope == OptionScope::Fill && !(options.detailStage.texture.baseK > options.detailStage.texture.k))
        throw InputError("base_k must exceed detail_k, got " + std::to_string(options.detailStage.texture.baseK) +
                         " and " + std::to_string(options.detailStage.texture.k));
}

void validateOptions(const DetectOptions& options) {
    FillOptions fill;
    fill.detect = options;
    validateOptions(fill, OptionScope::Detect);
}

}  // namespace mend
