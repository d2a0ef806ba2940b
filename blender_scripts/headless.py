"""What the headless entry points share: where the add-on is, the CLI's exit codes, an
argument parser that raises instead of exiting, and the main() that maps a script's run()
onto a process exit code (blender -b exits 0 otherwise, even after an error)."""

import argparse
import os
import sys
import traceback

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ADDON_DIR = os.environ.get("MEND_ADDON_DIR") or os.path.join(REPO, "addon")

OK, USAGE, INPUT_ERROR, OUTPUT_ERROR, CANCELLED, INTERNAL = 0, 2, 3, 4, 5, 70


class UsageError(Exception):
    pass


class Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def add_addon_to_path():
    if ADDON_DIR not in sys.path:
        sys.path.insert(0, ADDON_DIR)


def main(run):
    """Calls run(arguments after '--') and exits with its code; an unexpected error is a bug:
    its traceback is printed and the exit code is INTERNAL."""
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    try:
        code = run(argv)
    except Exception:  # noqa: BLE001  (a bug: say so, exit non-zero)
        traceback.print_exc()
        code = INTERNAL
    sys.stdout.flush()
    sys.exit(code)
