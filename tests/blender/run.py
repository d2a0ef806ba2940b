"""Run the Blender tests, in Blender or in a Python that has Blender as a module (bpy from PyPI):

    blender -b --factory-startup --python-exit-code 1 -P tests/blender/run.py -- [pytest args]
    build/bpy-4.5.18/bin/python tests/blender/run.py [pytest args]

Puts <repo>/addon (the ``mend`` package) on sys.path, and Debian's dist-packages (pytest) when
this Python has no pytest of its own (Debian's Blender), runs pytest on tests/blender with the
arguments (after ``--`` in Blender) and exits with pytest's status.
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

sys.path.insert(0, os.path.join(REPO, "addon"))
try:
    import pytest
except ImportError:
    sys.path.append("/usr/lib/python3/dist-packages")
    import pytest

if "--" in sys.argv:
    args = sys.argv[sys.argv.index("--") + 1:]
else:
    import bpy  # noqa: F401  (the bpy module: arguments follow the script)

    args = sys.argv[1:] if not bpy.app.binary_path else []
# Keep pytest's cache and rootdir inside the repository whatever the working directory is.
sys.exit(pytest.main([HERE, "-p", "no:cacheprovider", f"--rootdir={REPO}", *args]))
