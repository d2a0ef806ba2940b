"""Every front end shows each option as the C++ registry declares it: the same name, default,
valid values and help in the compiled module (mend._native.options()), the Python API
(mend.OPTIONS, the docstrings of detect_holes and fill_holes), the command line
(`mend detect --help`, `mend fill --help`) and the headless Blender script
(blender_scripts/fill.py). The add-on's properties are checked against the same registry
inside Blender (tests/blender/test_operators.py::test_the_properties_are_the_registry).

The CLI is $MEND_CLI when set, else <repo>/build/bin/mend; its tests skip when it is missing.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import mend

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("MEND_CLI", REPO / "build" / "bin" / "mend"))
needs_cli = pytest.mark.skipif(not CLI.exists(), reason=f"{CLI} not built")


def _flag(name):
    return "--" + name.replace("_", "-")


def _registry(scope):
    return [raw for raw in mend._native.options() if scope == "fill" or raw["scope"] == "detect"]


def _cli_options(command):
    """The registry part of `mend COMMAND --help`: flag -> (default, valid values, help)."""
    run = subprocess.run([str(CLI), command, "--help"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    shown = {}
    for line, following in zip(lines, lines[1:]):
        match = re.match(r"^  (--[a-z-]+) .*?\s+default (.+?); (.+)$", line)
        if match:
            assert match.group(1) not in shown, f"{match.group(1)} listed twice"
            shown[match.group(1)] = (match.group(2), match.group(3), following.strip())
    return shown


def test_the_api_reads_the_compiled_registry():
    raw = mend._native.options()
    assert [option.name for option in mend.OPTIONS.values()] == [entry["name"] for entry in raw]
    for entry in raw:
        option = mend.OPTIONS[entry["name"]]
        assert (option.default, option.minimum, option.maximum, option.unit, option.help) == (
            entry["default"], entry["minimum"], entry["maximum"], entry["unit"], entry["help"])
        assert (option.default_text, option.range_text) == (entry["default_text"], entry["range_text"])
        if option.kind in ("real", "integer"):
            assert option.minimum <= option.default <= option.maximum, option.name
            assert option.range_text.endswith(option.unit)
        if option.kind == "choice":
            assert option.default in option.choices and option.default_text == option.default


@pytest.mark.parametrize("function, scope", [(mend.detect_holes, "detect"), (mend.fill_holes, "fill")])
def test_the_docstrings_show_the_registry(function, scope):
    for entry in _registry(scope):
        line = f"{entry['name']} (default {entry['default_text']}; {entry['range_text']}): {entry['help']}."
        assert line in function.__doc__, entry["name"]
    if scope == "detect":
        for entry in mend._native.options():
            if entry["scope"] == "fill":
                assert f"    {entry['name']} (" not in function.__doc__, entry["name"]


@needs_cli
@pytest.mark.parametrize("command", ["detect", "fill"])
def test_the_command_line_shows_the_registry(command):
    shown = _cli_options(command)
    expected = {_flag(entry["name"]): (entry["default_text"], entry["range_text"], entry["help"])
                for entry in _registry(command)}
    assert shown == expected


@needs_cli
def test_the_command_line_refuses_what_the_registry_refuses(tmp_path):
    # One refusal per kind of value, through --flag and through --set: the option's name, the
    # value and the valid values, before the input is even read.
    missing = tmp_path / "absent.ply"
    for arguments, message in (
            (["--voxel-size", "nan"], "voxel_size must be [0.1, 2] spacings, got nan"),
            (["--set", "detail_k=1000000000"], "detail_k must be a whole number in [4, 64], got 1000000000"),
            (["--operator", "sobel"], "operator must be trilateral or laplacian, got 'sobel'"),
            (["--set", "seed=-1"], "seed must be a whole number in [0, 2147483647], got -1")):
        run = subprocess.run([str(CLI), "fill", str(missing), "-o", str(tmp_path / "out.ply"), *arguments],
                             capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and message in run.stderr, (arguments, run.stderr)


def test_the_blender_script_shows_the_registry():
    # blender_scripts/fill.py builds its parser from mend.OPTIONS; it is imported here without
    # Blender (the script runs only as __main__).
    sys.path.insert(0, str(REPO / "blender_scripts"))
    try:
        import fill as script
    finally:
        sys.path.remove(str(REPO / "blender_scripts"))
    actions = {action.option_strings[0]: action for action in script.make_parser(mend.OPTIONS)._actions
               if action.option_strings}
    for entry in mend._native.options():
        action = actions[_flag(entry["name"])]
        assert action.dest == entry["name"]
        assert action.help == f"default {entry['default_text']}; {entry['range_text']}. {entry['help']}"
        if entry["kind"] == "choice":
            assert tuple(action.choices) == tuple(entry["choices"])


def _fill_the_corpus_sphere(tmp_path, *flags):
    """The bad-input corpus's sphere with a hole, filled by `mend fill -q` with these flags:
    (the case, the finished process)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bad_input_corpus as corpus  # noqa: PLC0415

    case = corpus.sphere_with_hole()
    source = tmp_path / "in.ply"
    corpus.write_cloud_ply(source, case)
    run = subprocess.run([str(CLI), "fill", str(source), "-o", str(tmp_path / "out.ply"), "-q", *flags],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return case, run


@needs_cli
def test_the_command_line_says_how_each_patch_carries_the_shape(tmp_path):
    # `mend fill` prints, per filled hole, whether one quadric or the polyharmonic spline carries
    # the shape across it and the region's distance to one quadric, as the API's shape_reason.
    case, run = _fill_the_corpus_sphere(tmp_path, "--detail", "off")
    lines = [line for line in run.stdout.splitlines() if line.startswith("shape of hole")]
    result = mend.fill_holes(case["positions"], case["normals"], detail=False)
    assert result.holes and len(lines) == len(result.holes), run.stdout
    for hole in result.holes:
        assert hole["shape"] in ("quadric", "spline", "local"), hole["shape"]
        assert f"shape of hole {hole['id']}: {hole['shape_reason']}" in lines, run.stdout
    # A sphere is a quadric: its hole is continued with one (the region within 0.5 spacings of it).
    assert all(hole["shape"] == "quadric" and 0 <= hole["quadric_residual"] <= 0.5 for hole in result.holes)


@needs_cli
def test_the_command_line_says_each_holes_detail_amplitude_and_why(tmp_path):
    # `mend fill` prints, per hole with detail, the amplitude chosen and why (relief measured, or
    # none), as the API's detail_amplitude gives it for the same cloud.
    case, run = _fill_the_corpus_sphere(tmp_path)
    lines = [line for line in run.stdout.splitlines() if line.startswith("detail of hole")]
    result = mend.fill_holes(case["positions"], case["normals"])
    detailed = [hole for hole in result.holes if hole["detail"]]
    assert detailed and len(lines) == len(detailed), run.stdout
    for hole in detailed:
        assert hole["detail_amplitude"].startswith(("relief measured", "none:")), hole["detail_amplitude"]
        assert f"detail of hole {hole['id']}: {hole['detail_amplitude']}" in lines, run.stdout
