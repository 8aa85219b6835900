"""QP backends: one small module per vendor, one :class:`Backend` signature.

The seven backends footforce depends on (``pip install .`` from the clone installs them)
are called through their own APIs -- DAQP, OSQP, ProxQP, quadprog, Clarabel, QOCO, HiGHS
(highspy, for its model status) -- because qpsolvers' generic wrapper costs more than
these small solves. Other qpsolvers backends are offered only where footforce knows
their iteration and time limits (:data:`~.qpsolvers_.LIMITS`: scs):
every backend runs bounded (see :mod:`~.base`), and one that could not be bounded is not
offered.
"""

from __future__ import annotations

import importlib

from footforce._optional import missing_message
from footforce.allocation.solvers.base import (QP, Backend, BackendResult, one_sided,
                                               solve_certified)
from footforce.errors import SolverNotFound

#: name -> (module, class) of the directly wrapped backends
_DIRECT = {
    "clarabel": ("footforce.allocation.solvers.clarabel_", "ClarabelBackend"),
    "daqp": ("footforce.allocation.solvers.daqp_", "DaqpBackend"),
    "highs": ("footforce.allocation.solvers.highs_", "HighsBackend"),
    "osqp": ("footforce.allocation.solvers.osqp_", "OsqpBackend"),
    "proxqp": ("footforce.allocation.solvers.proxsuite_", "ProxsuiteBackend"),
    "qoco": ("footforce.allocation.solvers.qoco_", "QocoBackend"),
    "quadprog": ("footforce.allocation.solvers.quadprog_", "QuadprogBackend"),
}
ALIASES = {"proxsuite": "proxqp"}
_installed: dict[str, type | None] = {}
_missing: dict[str, str] = {}  # backend name -> the vendor module that did not import


def _direct_class(name: str) -> type | None:
    """The backend class, or None if its vendor package does not import."""
    if name not in _installed:
        module, cls = _DIRECT[name]
        try:
            _installed[name] = getattr(importlib.import_module(module), cls)
        except ImportError as exc:
            _installed[name], _missing[name] = None, exc.name or name
    return _installed[name]


def _bounded_qpsolvers() -> set[str]:
    """Installed qpsolvers backends, not wrapped directly, whose limits are known
    (qpsolvers, which imports every backend it finds, only now: a third of a second)."""
    import qpsolvers

    from footforce.allocation.solvers.qpsolvers_ import LIMITS
    return set(qpsolvers.available_solvers) & set(LIMITS) - set(_DIRECT)


def available_solvers() -> list[str]:
    """Sorted names of the installed backends an allocator accepts as ``solver=``."""
    direct = {name for name in _DIRECT if _direct_class(name) is not None}
    return sorted(direct | _bounded_qpsolvers())


def exact_cone_solver() -> str:
    """The default backend of the exact friction cone: ``qoco`` where it is installed
    (its wheels cover x86-64 and Apple silicon, not Linux on ARM), else ``clarabel``."""
    return "qoco" if _direct_class("qoco") is not None else "clarabel"


def make_backend(name: str) -> Backend:
    """A new backend instance (with its own warm-start state) for ``name``.

    Raises :class:`SolverNotFound` listing the installed backends and how to get more,
    or, for an installed qpsolvers backend without known limits, saying so.
    """
    key = ALIASES.get(name, name)
    if key in _DIRECT and _direct_class(key) is not None:
        return _direct_class(key)()
    if key in _bounded_qpsolvers():
        from footforce.allocation.solvers.qpsolvers_ import QpsolversBackend
        return QpsolversBackend(key)
    installed = ", ".join(available_solvers())
    if key in _missing:
        raise SolverNotFound(missing_message(_missing[key], f"QP solver {name!r}"))
    import qpsolvers
    if key in qpsolvers.available_solvers:
        raise SolverNotFound(
            f"QP solver {name!r} is installed but not offered: footforce knows no "
            f"iteration or time limit for it, so a stalled solve could hang; bounded "
            f"backends: {installed}")
    extras = _qpsolvers_extras()
    if key in extras:
        raise SolverNotFound(
            f"QP solver {name!r} is not installed; installed: {installed}; it is a qpsolvers backend: "
            f"`pip install qpsolvers[{key}]`")
    import difflib

    close = difflib.get_close_matches(key, sorted(set(available_solvers()) | set(extras)), n=3, cutoff=0.6)
    hint = f" (did you mean {' or '.join(close)}?)" if close else ""
    raise SolverNotFound(f"QP solver {name!r} is unknown{hint}; installed: {installed}")


def _qpsolvers_extras() -> list[str]:
    """The backends qpsolvers offers as extras (its ``Provides-Extra``: ``pip install
    qpsolvers[NAME]``), its groups of several (``open-source-solvers``) left out."""
    from importlib.metadata import PackageNotFoundError, metadata

    try:
        return [e for e in metadata("qpsolvers").get_all("Provides-Extra") or [] if "-" not in e]
    except PackageNotFoundError:
        return []


__all__ = ["QP", "Backend", "BackendResult", "available_solvers", "exact_cone_solver",
           "make_backend", "one_sided", "solve_certified"]
