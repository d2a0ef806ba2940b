"""Run the Blender tests: blender -b --factory-startup --python-exit-code 1 -P tests/blender/run.py -- [pytest args]

Puts <repo>/addon (the ``mend`` package) and Debian's dist-packages (pytest) on sys.path, runs
pytest on tests/blender with the arguments after ``--`` and exits with pytest's status.
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

for path in (os.path.join(REPO, "addon"), "/usr/lib/python3/dist-packages"):
    if os.path.isdir(path) and path not in sys.path:
        sys.path.insert(0 if path.endswith("addon") else len(sys.path), path)

import pytest  # noqa: E402

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
# Keep pytest's cache and rootdir inside the repository whatever the working directory is.
sys.exit(pytest.main([HERE, "-p", "no:cacheprovider", f"--rootdir={REPO}", *args]))
