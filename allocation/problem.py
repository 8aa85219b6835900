"""The allocation problem of one instant, as validated data.

An :class:`AllocationProblem` holds the stance feet of one instant and everything an
allocator may use: the body wrench W the feet must supply, the legs' Jacobians and
mounting rotations, joint rates, the joint torques that do not depend on contact forces,
the contact model (per-foot friction coefficient and contact normal, the friction model)
and the constraints (normal-force bounds, joint-torque limits). It is built once and
solved by any allocator, so closed forms and QPs are compared on the very same instance;
``problem.save(path)`` writes it to an ``.npz`` file and ``AllocationProblem.load(path)``
gives it back, so a failing instance can be replayed.

Conventions (docs/conventions.md): body frame x forward, y left, z up; ``F_i`` is the ground
reaction force *on* foot i in body-frame components [N]; W = (Fx, Fy, Fz, Mx, My, Mz)
[N, N m] with moments about the body origin; equilibrium C F = W (eq. 11) with
C = [I ... I; [r_1]x ... [r_n]x]. Contact torques tau_c,i = J_i^T R_i^T F_i [N m] and
full joint torques tau_i = free_i - tau_c,i (eq. 10).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from footforce.allocation.arrays import as_array, read_only
from footforce.allocation.legs import LegData, check_scalars, cross
from footforce.errors import ProblemError

__all__ = ["AllocationProblem", "QPStructure", "check_scalars", "cross",
           "equilibrium_matrices", "read_only", "require_batch", "require_problem",
           "wrench_residuals"]


def wrench_residuals(feet: np.ndarray, forces: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """||C F - W||_inf per instant for feet and forces (N, n, 3), wrench (N, 6):
    (sum F_i, sum r_i x F_i) against W, without building C."""
    supplied = np.concatenate([forces.sum(axis=-2), cross(feet, forces).sum(axis=-2)], axis=-1)
    return np.abs(supplied - wrench).max(axis=-1)


#: singular values of C below this times the largest are dependent equilibrium
#: directions (one or two feet, collinear or coincident feet)
RANK_RTOL = 1e-9


def equilibrium_matrices(feet: np.ndarray) -> np.ndarray:
    """C = [I ... I; [r_1]x ... [r_n]x] for feet ``(..., n, 3)`` [m] -> ``(..., 6, 3n)``.

    C is affine in the feet: one product with a cached map."""
    *lead, n, _ = feet.shape
    linear, constant = _equilibrium_map(n)
    return (feet.reshape(*lead, 3 * n) @ linear + constant).reshape(*lead, 6, 3 * n)


@functools.cache
def _equilibrium_map(n: int) -> tuple[np.ndarray, np.ndarray]:
    """(K, c) with C.ravel() = r.ravel() @ K + c for n feet: c holds the identity blocks,
    K the skew blocks, ([r_i]x)_ab = sum_c e_acb r_ic (e the Levi-Civita symbol)."""
    levi_civita = np.zeros((3, 3, 3))
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        levi_civita[a, b, c], levi_civita[a, c, b] = 1.0, -1.0
    K = np.zeros((n, 3, 6, n, 3))  # (foot i, coordinate c) -> (row, foot i, column b)
    for i in range(n):
        K[i, :, 3:, i, :] = levi_civita.transpose(1, 0, 2)  # [c, a, b] = e_acb
    constant = np.zeros((6, n, 3))
    for k in range(3):
        constant[k, :, k] = 1.0
    return read_only(K.reshape(3 * n, 18 * n)), read_only(constant.ravel())


class QPStructure(NamedTuple):
    """What fixes a QP allocator's rows other than C, W and the torque rows: a cached QP's
    friction and normal-force rows are rewritten only when this (or the friction model)
    changes."""

    n_feet: int
    #: the friction coefficient, its per-foot values, or None
    mu: float | tuple[float, ...] | None
    #: the normals' bytes, or None for the default (+z)
    normals: bytes | None
    #: the normal-force bounds [N], or their per-foot values (so a change rewrites the rows)
    fz_min: float | tuple[float, ...]
    fz_max: float | tuple[float, ...]
    has_torque_limits: bool


@dataclass(frozen=True, eq=False)
class AllocationProblem(LegData):
    """Foot-force allocation at one instant over ``n`` stance feet (all in SI units).

    Parameters
    ----------
    feet : (n, 3) stance-foot positions r_i in the body frame [m].
    wrench : (6,) body wrench W = (Fx, Fy, Fz, Mx, My, Mz) the feet must supply
        [N, N m], moments about the body origin.
    jacobians, rotations, joint_rates, free_torques, mu, fz_min, fz_max, torque_limits,
    joule_weights, normals, cone : keyword-only, per stance foot (lead shape ``(n,)``):
        mu and each fz bound [N] a scalar or (n,), normals (n, 3) unit vectors (default
        +z), cone "pyramid" | "inner-pyramid" | "cone" | None; see
        :class:`~footforce.allocation.legs.LegData` for shapes, units and defaults.
    foot_weights : keyword-only, (n,) > 0, each stance foot's weight k_i: the objective's
        terms of foot i (its Hessian block and linear term) times k_i. None: all 1. An
        allocator that cannot honour them refuses the problem (:func:`require_problem`).
    previous_forces : keyword-only, (n, 3) [N], the forces F_prev of the stance feet at
        the previous instant, read by a QP allocator's ``smoothing`` term beta/2
        ||F - F_prev||^2; None: no smoothing term (e.g. a controller's first tick).

    Both belong to one instant (a :class:`~footforce.allocation.batch.BatchProblem` has
    neither).

    Raises
    ------
    ProblemError
        On a shape mismatch, a non-finite value, mu <= 0, a normal that is not a unit
        vector, an unknown cone, fz_min > fz_max (on a foot), a negative
        torque limit, a Joule weight <= 0, a foot weight <= 0, or fewer than 2 feet with a nonzero wrench.
        The message names the value. With 0 or 1 foot and a zero wrench the problem is
        valid (zero forces).
    """

    feet: np.ndarray
    wrench: np.ndarray
    foot_weights: np.ndarray | None = field(default=None, kw_only=True)
    previous_forces: np.ndarray | None = field(default=None, kw_only=True)
    _C: np.ndarray = field(init=False, repr=False)
    _B: np.ndarray | None = field(init=False, repr=False)
    _scale: float = field(init=False, repr=False)
    _structure: QPStructure = field(init=False, repr=False)
    _singular: np.ndarray | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        put = object.__setattr__
        feet = as_array("feet", self.feet, (None, 3))
        n = feet.shape[0]
        wrench = as_array("wrench", self.wrench, (6,))
        if n < 2 and wrench.any():
            raise ProblemError(
                f"{n} stance feet cannot supply the nonzero wrench {wrench.tolist()}"
            )
        put(self, "feet", feet)
        put(self, "wrench", wrench)
        self._validate_legs((n,))
        self._validate_instant(n)
        self._derive()

    def _validate_instant(self, n: int) -> None:
        """``foot_weights`` (n,) > 0 and ``previous_forces`` (n, 3) [N] as read-only
        arrays; ProblemError naming the value."""
        if self.foot_weights is not None:
            object.__setattr__(self, "foot_weights", as_array(
                "foot_weights", self.foot_weights, (n,), above=0.0))
        if self.previous_forces is not None:
            object.__setattr__(self, "previous_forces", as_array(
                "previous_forces", self.previous_forces, (n, 3)))

    @classmethod
    def _trusted(cls, equilibrium: np.ndarray | None = None, **values) -> AllocationProblem:
        """An instance from arrays a :class:`~allocation.BatchProblem` has already
        validated (read-only float64 slices of the right shapes): no second check;
        ``equilibrium``: its C, read-only, if already built (a batch builds them per
        stance group)."""
        problem = super()._trusted(**values)
        problem._derive(equilibrium)
        return problem

    def _derive(self, equilibrium: np.ndarray | None = None) -> None:
        """C (``equilibrium`` if given), the tolerance scale and the structure key, built
        once (B on first use: force objectives never need it)."""
        put = object.__setattr__
        put(self, "_C", read_only(equilibrium_matrices(self.feet)) if equilibrium is None
            else equilibrium)
        put(self, "_B", None)
        put(self, "_singular", None)
        put(self, "_scale", max(1.0, *map(abs, self.wrench.tolist())))
        mu, normals, low, high = self.mu, self.normals, self.fz_min, self.fz_max
        put(self, "_structure", QPStructure(  # per-foot values as tuples (inline: hot path)
            self.feet.shape[0], mu if mu is None or type(mu) is float else tuple(mu.tolist()),
            None if normals is None else normals.tobytes(),
            low if type(low) is float else tuple(low.tolist()),
            high if type(high) is float else tuple(high.tolist()), self.torque_limits is not None))

    @property
    def n_feet(self) -> int:
        """Number of stance feet n."""
        return self.feet.shape[0]

    @property
    def scale(self) -> float:
        """max(1, ||W||_inf) [N or N m]: tolerances are relative to this."""
        return self._scale

    @property
    def structure(self) -> QPStructure:
        """The :class:`QPStructure` of this problem (feet, mu, normals, fz bounds, whether it
        has torque limits)."""
        return self._structure

    def equilibrium_matrix(self) -> np.ndarray:
        """C (6, 3n) of eq. 11, read-only (built once at construction)."""
        return self._C

    def contact_map(self) -> np.ndarray:
        """Blocks B_i = J_i^T R_i^T (n, 3, 3) with tau_c,i = B_i F_i, read-only (built on
        first use)."""
        if self._B is None:
            object.__setattr__(self, "_B", read_only(super().contact_map()))
        return self._B

    def singular_legs(self) -> np.ndarray:
        """True (n,) where a stance leg's Jacobian is singular (tested once per problem;
        :meth:`LegData.singular_legs`), read-only."""
        if self._singular is None:
            object.__setattr__(self, "_singular", read_only(super().singular_legs()))
        return self._singular

    def wrench_residual(self, forces: np.ndarray) -> float:
        """||C F - W||_inf [N or N m] of forces F (n, 3) or stacked (3n,) [N]."""
        return float(np.abs(self._C @ forces.ravel() - self.wrench).max())


def require_problem(value, who: str, *, foot_weights: bool = False) -> None:
    """:class:`ProblemError` unless ``value`` is an :class:`AllocationProblem`: the check
    at the top of every allocator's ``allocate`` (``who``: the allocator's name), so
    None, a dict of arrays or a BatchProblem is named, not an AttributeError deep inside.
    An allocator of one's own calls it the same way (:class:`~.protocol.Allocator`).

    A problem with ``foot_weights`` is refused too, naming the field, unless the caller
    honours them (``foot_weights=True``): no allocator ignores them silently."""
    if not isinstance(value, AllocationProblem):
        hint = ("; a BatchProblem goes to allocate_batch()" if _is_batch(value) else
                "; build one with AllocationProblem(feet, wrench, ...)")
        raise ProblemError(f"{who}.allocate() takes an AllocationProblem, got "
                           f"{_what(value)}{hint}")
    if value.foot_weights is not None and not foot_weights:
        raise ProblemError(f"{who} does not honour foot_weights; the problem has "
                           f"{value.foot_weights.tolist()} (give None, or use a qp-* allocator or "
                           "a closed-form min-* one: min-force, min-torque, min-power, min-joule)")


def require_batch(value, who: str) -> None:
    """:class:`ProblemError` unless ``value`` is a
    :class:`~footforce.allocation.batch.BatchProblem`: the check at the top of every
    allocator's ``allocate_batch`` (``who``: the allocator's name)."""
    if not _is_batch(value):
        hint = ("; one instant goes to allocate()" if isinstance(value, AllocationProblem)
                else "; build one with BatchProblem(feet, stance, wrench, ...)")
        raise ProblemError(f"{who}.allocate_batch() takes a BatchProblem, got "
                           f"{_what(value)}{hint}")


def _is_batch(value) -> bool:
    """Whether ``value`` is a BatchProblem (the LegData of kind "batch": batch.py imports
    this module, so not by isinstance)."""
    return isinstance(value, LegData) and value._kind == "batch"


def _what(value) -> str:
    """"None", or the value's type ("dict", "BatchProblem")."""
    return "None" if value is None else type(value).__name__
