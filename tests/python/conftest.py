"""Puts the add-on folder on sys.path so that ``import mend`` finds the package as it is."""

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "addon"))
