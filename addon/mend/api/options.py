"""The options of :func:`mend.detect_holes` and :func:`mend.fill_holes`, as the library declares
them: each option's name, default, valid range, unit and help come from its one declaration in
the C++ option registry (``native/include/mend/options.h``), read at import time.

``scope`` says which calls take an option: ``"detect"`` options are taken by ``detect_holes``
and by ``fill_holes`` (which detects first), ``"fill"`` options by ``fill_holes`` only. A value
of the wrong type or out of range is refused (``ValueError`` naming the option, the value and
the range) before any work.
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import Optional

from .. import _native

__all__ = ["OPTIONS", "Option", "check_options", "option_table"]


@dataclass(frozen=True)
class Option:
    """One user-facing option."""

    name: str  #: keyword of the API, ``--name-with-dashes`` on the command line
    group: str  #: "detect", "fill", "smooth" or "detail"
    scope: str  #: "detect" (detect_holes and fill_holes) or "fill" (fill_holes only)
    kind: str  #: "real", "integer", "flag" or "choice"
    default: object  #: float, int, bool or the choice's name
    minimum: Optional[float]  #: inclusive (None for flags and choices)
    maximum: Optional[float]
    unit: str  #: "spacings" (the mean point spacing) or ""
    help: str
    choices: tuple = ()  #: a choice's names
    default_text: str = ""  #: the default as ``mend --help`` prints it ("0.45", "on", "trilateral")
    range_text: str = ""  #: the valid values as ``mend --help`` prints it ("[0.5, 20] spacings")

    @property
    def detection(self) -> bool:
        """Whether detect_holes takes it (fill_holes takes every option)."""
        return self.scope == "detect"


#: name -> :class:`Option`, in the registry's order (detection first).
OPTIONS = types.MappingProxyType(
    {raw["name"]: Option(**{**raw, "choices": tuple(raw["choices"])}) for raw in _native.options()})


def check_options(options: dict, scope: str = "fill") -> None:
    """Raise ValueError naming the first option of ``options`` that is unknown (for ``scope``),
    of the wrong type or out of range."""
    _native.check_options(dict(options), scope)


def option_table(scope: str = "fill") -> str:
    """The options of ``scope`` as text (for docstrings): name, default, range and help."""
    lines = []
    for option in OPTIONS.values():
        if scope == "detect" and not option.detection:
            continue
        lines.append(f"    {option.name} (default {option.default_text}; {option.range_text}): {option.help}.")
    return "\n".join(lines)
