"""Foot-force allocation: distribute a body wrench over the stance feet.

Build an :class:`AllocationProblem` (plain arrays or numpy scalars, validated), pick an
allocator by name or spec and solve::

    from footforce.allocation import AllocationProblem, get_allocator
    problem = AllocationProblem(feet, wrench, mu=0.6)
    allocation = get_allocator("qp-force:cone=cone").allocate(problem)
    allocation.status.ok, allocation.forces, allocation.wrench_residual()

``status.ok`` means OPTIMAL: the allocator's objective and the equilibrium met, and the
forces admissible -- fz within [fz_min, fz_max] (no pulling on the ground by default),
inside the friction model and the torque limits. INADMISSIBLE (not ``ok``): the
equilibrium met but a constraint broken, the forces returned with the worst violation as
``reason`` (the closed forms, which ignore the constraints, are graded against the exact
friction cone); ``status.solved`` is true for both. Failures (INFEASIBLE, SOLVER_ERROR,
OUT_OF_REACH, ...) and fallbacks are never ``ok``.

Allocators: the paper's closed forms ``min-force``, ``min-torque``, ``min-power`` and the
motors' least Joule loss ``min-joule``; the constrained QPs ``qp-force``, ``qp-torque``,
``qp-power``, ``qp-joule``; the LP ``min-abs-power``. Each ``min-``/``qp-`` pair minimises
one objective object (:mod:`footforce.allocation.objectives`).
``allocator_options(name)`` lists each one's options (defaults, units); ``parse_spec``
reads the ``NAME:KEY=VALUE,...`` specs the command line takes (and
``MODULE:ATTRIBUTE:KEY=VALUE,...`` for a class or factory of one's own);
``register_allocator(name, factory)`` adds one under a name; ``controller_allocator()``
is ``qp-force`` with the settings recommended in a control loop (``fallback="soft"``:
admissible forces on an infeasible tick, not zeros). A :class:`BatchProblem`
holds a whole trajectory; ``allocate_batch`` solves it (vectorised for the closed forms,
with the statuses of ``allocate``). This package knows nothing of
:mod:`footforce.dynamics`.
"""

from footforce.allocation.batch import BatchAllocation, BatchProblem
from footforce.allocation.problem import AllocationProblem
from footforce.allocation.protocol import Allocator
from footforce.allocation.registry import (
    CONTROLLER_OPTIONS,
    AllocatorOption,
    allocator_options,
    available_allocators,
    controller_allocator,
    get_allocator,
    parse_spec,
    register_allocator,
)
from footforce.allocation.result import Allocation, Status

__all__ = [
    "Allocation",
    "AllocationProblem",
    "Allocator",
    "AllocatorOption",
    "BatchAllocation",
    "BatchProblem",
    "CONTROLLER_OPTIONS",
    "Status",
    "allocator_options",
    "available_allocators",
    "available_solvers",
    "controller_allocator",
    "get_allocator",
    "parse_spec",
    "register_allocator",
]


def __getattr__(name: str):
    """``available_solvers`` imported on first use: the QP backends' packages take a tenth
    of a second to import, which a closed-form user should not pay."""
    if name == "available_solvers":
        from footforce.allocation.solvers import available_solvers
        return available_solvers
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
