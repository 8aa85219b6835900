"""Module paths that moved: the old path stays importable for one release as an alias.

An alias module is three lines: its docstring names the new home, and
``__getattr__, __dir__ = alias(__name__, NEW)`` makes every name of ``NEW`` readable from it
(``from OLD import name`` included), each read with a :class:`DeprecationWarning` naming
``NEW``. ``NEW`` is imported by name on first use, not at the alias's import: an alias in a
lower layer (``footforce.dynamics.mujoco_model``, now in :mod:`footforce.control`) is a
redirect for old callers, not a dependency of its layer (tests/test_layering.py knows the
aliases, :data:`MOVED`).
"""

from __future__ import annotations

import importlib
import warnings

#: old module -> its new home; each old one an alias module until the next release
MOVED = {
    "footforce.benchmarks.closed_loop": "footforce.control.simulation",
    "footforce.benchmarks.trunk_controller": "footforce.control.trunk_controller",
    "footforce.benchmarks.animation": "footforce.control.animation",
    "footforce.dynamics.mujoco_model": "footforce.control.mujoco_model",
    "footforce.dynamics.mjcf_urdf": "footforce.control.mujoco_model",
}


def alias(old: str, new: str):
    """The module ``__getattr__`` and ``__dir__`` of the alias module ``old`` of ``new``."""

    def __getattr__(name: str):
        if name.startswith("__"):  # module protocol lookups (__path__, __all__ ...): not forwarded
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(new), name)
        warnings.warn(f"{old} has moved to {new}: import {name} from there ({old} goes in the next release)",
                      DeprecationWarning, stacklevel=2)
        return value

    def __dir__() -> list[str]:
        return sorted(n for n in vars(importlib.import_module(new)) if not n.startswith("__"))

    return __getattr__, __dir__
