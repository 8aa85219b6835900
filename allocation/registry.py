"""Allocators by name: ``get_allocator(name, **options)``, ``available_allocators()``.

Each factory takes exactly the options its allocator understands (keyword-only), so an
unknown option is a TypeError naming it.
"""

from __future__ import annotations

from allocation.closed_form import ClosedFormAllocator
from allocation.lp import MinAbsPowerAllocator
from allocation.protocol import Allocator
from allocation.qp import QPAllocator
from footforce.errors import AllocatorNotFound


def _min_force() -> Allocator:
    return ClosedFormAllocator("force")


def _min_torque() -> Allocator:
    return ClosedFormAllocator("torque")


def _min_power(*, eps: float = 1e-8) -> Allocator:
    return ClosedFormAllocator("power", eps=eps)


def _qp(objective: str):
    def factory(*, solver: str | None = None, cone: str = "pyramid",
                equilibrium: str = "hard", eps: float = 1e-8, wrench_weight: float = 1e6,
                fallback: str | None = None) -> Allocator:
        return QPAllocator(objective, solver=solver, cone=cone, equilibrium=equilibrium,
                           eps=eps, wrench_weight=wrench_weight, fallback=fallback)

    factory.__name__ = f"qp_{objective}"
    factory.__qualname__ = f"qp-{objective}"
    return factory


def _min_abs_power(*, cone: str = "pyramid") -> Allocator:
    return MinAbsPowerAllocator(cone=cone)


_FACTORIES = {
    "min-force": _min_force,
    "min-torque": _min_torque,
    "min-power": _min_power,
    "qp-force": _qp("force"),
    "qp-torque": _qp("torque"),
    "qp-power": _qp("power"),
    "min-abs-power": _min_abs_power,
}


def available_allocators() -> list[str]:
    """Sorted allocator names."""
    return sorted(_FACTORIES)


def get_allocator(name: str, **options) -> Allocator:
    """A new allocator instance (own warm-start state) registered as ``name``.

    Raises :class:`AllocatorNotFound` listing the known names; a TypeError naming an
    option the allocator does not take; ProblemError for a bad option value;
    SolverNotFound for an unknown or uninstalled ``solver``.
    """
    try:
        factory = _FACTORIES[name]
    except (KeyError, TypeError):
        raise AllocatorNotFound(
            f"no allocator named {name!r}; known: {', '.join(available_allocators())}"
        ) from None
    try:
        return factory(**options)
    except TypeError as exc:
        raise TypeError(f"allocator {name!r} got an unexpected option: {exc}. "
                        f"It takes: {_option_names(factory) or 'no options'}") from None


def _option_names(factory) -> str:
    return ", ".join(factory.__kwdefaults__ or {})
