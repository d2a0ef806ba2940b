"""Fill the holes of a PLY point cloud headless, through the Mend add-on:

    blender -b [--factory-startup] --python blender_scripts/fill.py -- INPUT.ply OUTPUT.ply [options]

Imports INPUT (mend.read_ply, every vertex property kept), detects the holes, fills them and
exports OUTPUT (mend.write_ply): the input rows first, unchanged, then the new points; the
results are the columns boundary_probability, hole_id, filled, detail (the names ``mend
fill`` writes) and normals (nx ny nz). It runs the add-on's own operators (in
background mode they run synchronously), so it is the Blender code path minus the UI.

Finds the ``mend`` package in <repo>/addon from this file's location (no installation needed);
the environment variable MEND_ADDON_DIR points it at another copy.

Options (the CLI's ``mend fill`` ones: every option of mend.OPTIONS as --name-with-dashes,
e.g. --detail off, --operator laplacian, --seed 7, --include-borders, and --set NAME=VALUE):
  --holes IDS             comma-separated loop ids to fill (default: every hole within the bounds)
  --min-diameter D        do not fill smaller loops (scene units)
  --max-diameter D        do not fill larger loops
  --ascii                 write an ASCII PLY (default: binary little-endian)
  --forward AXIS, --up AXIS  the file's axes, for import and export (default Y and Z: as is)
  -q, --quiet             no loop table

Exit codes (as the CLI): 0 ok, 2 usage, 3 bad input or failed fill, 4 output not written,
5 cancelled, 70 unexpected error.
"""

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from headless import (  # noqa: E402  (the scripts' shared boilerplate, beside them)
    CANCELLED, INPUT_ERROR, OK, OUTPUT_ERROR, USAGE, Parser, UsageError, add_addon_to_path, main,
)


AXES = ("X", "Y", "Z", "-X", "-Y", "-Z")


def _flag(option) -> str:
    return "--" + option.name.replace("_", "-")


def make_parser(options):
    """The script's argument parser; ``options`` is mend.OPTIONS (each becomes
    --name-with-dashes, its help the CLI's: default, valid values and the option's help)."""
    parser = Parser(prog="blender -b --python blender_scripts/fill.py --", description="Fill the holes of a PLY cloud")
    parser.add_argument("input")
    parser.add_argument("output")
    parser.add_argument("--holes", help="comma-separated loop ids")
    parser.add_argument("--min-diameter", type=float)
    parser.add_argument("--max-diameter", type=float)
    for option in options.values():
        text = f"default {option.default_text}; {option.range_text}. {option.help}"
        if option.kind == "flag":
            parser.add_argument(_flag(option), dest=option.name, nargs="?", const="on", choices=("on", "off"),
                                help=text)
        elif option.kind == "choice":
            parser.add_argument(_flag(option), dest=option.name, choices=option.choices, help=text)
        else:
            parser.add_argument(_flag(option), dest=option.name, help=text)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--ascii", action="store_true")
    parser.add_argument("--forward", default="Y", choices=AXES, help="the file's forward axis (default Y)")
    parser.add_argument("--up", default="Z", choices=AXES, help="the file's up axis (default Z)")
    parser.add_argument("-q", "--quiet", action="store_true")
    return parser


def parse(argv, options):
    """The command line; ``options`` is mend.OPTIONS."""
    args = make_parser(options).parse_args(argv)
    if args.holes is not None:
        try:
            args.holes = sorted({int(part) for part in args.holes.split(",") if part.strip()})
        except ValueError:
            raise UsageError(f"--holes expects comma-separated integers, got {args.holes!r}") from None
    if args.forward.lstrip("-") == args.up.lstrip("-"):
        raise UsageError(f"--forward {args.forward} and --up {args.up} must be different axes")
    for name in ("min_diameter", "max_diameter"):
        value = getattr(args, name)
        if value is not None and not value >= 0:
            raise UsageError(f"--{name.replace('_', '-')} must be non-negative")
    args.values = {}
    for option in options.values():
        if getattr(args, option.name) is not None:
            args.values[option.name] = _value(option, getattr(args, option.name))
    for item in args.set:
        name, sep, text = item.partition("=")
        if not sep or name not in options:
            raise UsageError(f"--set {item!r}: no option {name!r}")
        args.values[name] = _value(options[name], text)
    return args


def _value(option, text):
    """A command-line value as the option's type, checked against its range (UsageError)."""
    import mend

    if option.kind == "flag":
        value = text.lower() in ("1", "true", "on", "yes")
    elif option.kind == "choice":
        value = text
    else:
        try:
            value = int(text) if option.kind == "integer" else float(text)
        except ValueError:
            raise UsageError(f"{_flag(option)} expects a number, got {text!r}") from None
    try:
        mend.check_options({option.name: value})
    except ValueError as error:
        raise UsageError(str(error)) from None
    return value


def enable_addon():
    add_addon_to_path()
    import bpy

    import mend

    if not hasattr(bpy.types, "MEND_OT_fill_holes"):
        mend.register()
    return mend


def apply_settings(settings, args):
    """Command-line options -> Object.mend."""
    if args.min_diameter is not None:
        settings.min_diameter = args.min_diameter
    if args.max_diameter is not None:
        settings.max_diameter = args.max_diameter
    for name, value in args.values.items():
        setattr(settings, name, value)


def print_loops(settings):
    print(f"{'id':>4}  {'kind':<6}  {'points':>7}  {'perimeter':>12}  {'diameter':>12}  {'area':>12}  fill")
    for record in settings.loops:
        print(f"{record.loop_id:>4}  {record.kind.lower():<6}  {record.points:>7}  {record.perimeter:>12.6g}  "
              f"{record.diameter:>12.6g}  {record.area:>12.6g}  {'yes' if record.fill else 'no'}")


def _message(error) -> str:
    text = str(error).strip()
    return text[len("Error: "):] if text.startswith("Error: ") else text


def run(argv) -> int:
    add_addon_to_path()
    import mend

    try:
        args = parse(argv, mend.OPTIONS)
    except UsageError as error:
        print(f"mend fill.py: {error}", file=sys.stderr)
        return USAGE
    started = time.perf_counter()
    enable_addon()
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    enable_addon()  # read_factory_settings unregisters add-ons enabled by scripts
    if not os.path.isfile(args.input):
        print(f"mend fill.py: no such file: {args.input}", file=sys.stderr)
        return INPUT_ERROR
    try:
        bpy.ops.mend.import_ply(filepath=os.path.abspath(args.input), axis_forward=args.forward, axis_up=args.up)
    except RuntimeError as error:
        print(f"mend fill.py: {_message(error)}", file=sys.stderr)
        return INPUT_ERROR
    obj = bpy.context.view_layer.objects.active
    settings = obj.mend
    apply_settings(settings, args)
    count = len(obj.data.vertices)

    try:
        if bpy.ops.mend.detect_holes() != {"FINISHED"}:
            return CANCELLED
        if not args.quiet:
            print(obj.mend.last_report)
            print_loops(settings)
        if args.holes is not None:
            known = {record.loop_id for record in settings.loops}
            missing = [i for i in args.holes if i not in known]
            if missing:
                print(f"mend fill.py: no loop with id {', '.join(map(str, missing))}", file=sys.stderr)
                return INPUT_ERROR
            for record in settings.loops:
                record.fill = record.loop_id in args.holes
            settings.hole_choice = "CHECKED"
        else:
            settings.hole_choice = "ALL"
        if bpy.ops.mend.fill_holes() != {"FINISHED"}:
            return CANCELLED
        print(obj.mend.last_report)
    except RuntimeError as error:  # an operator reported an error
        print(f"mend fill.py: {_message(error)}", file=sys.stderr)
        return INPUT_ERROR

    try:
        output = os.path.abspath(args.output)
        bpy.ops.mend.export_ply(filepath=output, file_format="ASCII" if args.ascii else "BINARY",
                                axis_forward=args.forward, axis_up=args.up)
    except RuntimeError as error:
        print(f"mend fill.py: {_message(error)}", file=sys.stderr)
        return OUTPUT_ERROR
    total = len(obj.data.vertices)
    print(f"mend fill.py: {count:,} input + {total - count:,} new points -> {args.output} "
          f"({time.perf_counter() - started:.2f} s)")
    return OK


if __name__ == "__main__":  # as Blender runs --python scripts; tests import make_parser
    main(run)
