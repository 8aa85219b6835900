"""The allocation problem of one instant, as validated data.

An :class:`AllocationProblem` holds the stance feet of one instant and everything an
allocator may use: the body wrench W the feet must supply, the legs' Jacobians and
mounting rotations, joint rates, the joint torques that do not depend on contact forces,
the contact model (per-foot friction coefficient and contact normal, the friction model)
and the constraints (normal-force bounds, joint-torque limits). It is built once and
solved by any allocator, so closed forms and QPs are compared on the very same instance;
``problem.save(path)`` writes it to an ``.npz`` file and ``AllocationProblem.load(path)``
gives it back, so a failing instance can be replayed. ``problem.update(feet, wrench,
...)`` makes the next control tick's problem from new numbers, checked cheaply (what the
controller's problem builder calls every tick).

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

from footforce.allocation.arrays import MAX_MAGNITUDE, as_array, read_only
from footforce.allocation.legs import (UNIT_NORMAL_TOL, LegData, _rotations, _unit_normals,
                                      check_scalars, cross)
from footforce.errors import ProblemError

__all__ = ["AllocationProblem", "QPStructure", "check_scalars", "cross", "dependent_rows",
           "equilibrium_matrices", "reachable_part", "read_only", "require_batch",
           "require_problem", "wrench_residuals"]


def wrench_residuals(feet: np.ndarray, forces: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """||C F - W||_inf per instant for feet and forces (N, n, 3), wrench (N, 6):
    (sum F_i, sum r_i x F_i) against W, without building C."""
    supplied = np.concatenate([forces.sum(axis=-2), cross(feet, forces).sum(axis=-2)], axis=-1)
    return np.abs(supplied - wrench).max(axis=-1)


#: singular values of C below this times the largest are dependent equilibrium
#: directions (one or two feet, collinear or coincident feet)
RANK_RTOL = 1e-9


def dependent_rows(C: np.ndarray) -> bool:
    """True if the six rows of C (6, 3n) are linearly dependent (fewer than three,
    collinear or coincident feet): its smallest singular value not above ``RANK_RTOL``
    times its largest."""
    singular_values = np.linalg.svd(C, compute_uv=False)
    return len(singular_values) < 6 or bool(singular_values[-1] <= RANK_RTOL * singular_values[0])


def reachable_part(C: np.ndarray, W: np.ndarray, root_weights: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(R, W - P W): the independent rows R (r, 6) of the equilibrium C F = W and the
    part of the wrench they leave out (6,) [N, N m], in the metric diag(S), S =
    ``root_weights``^2 the wrench weights (Fx, Fy, Fz, Mx, My, Mz).

    With diag(S)^(1/2) C = U Sigma V^T and U_r its numerical range (the singular values
    above ``RANK_RTOL`` times the largest), R = U_r^T diag(S)^(1/2): R C F = R W holds
    exactly where C F = P W, W's projection onto C's range in the metric diag(S) (the
    least-squares wrench: (C F - W)^T diag(S) (C F - W) least); the part left out is 0
    where W is in the feet's reach."""
    U, singular_values, _ = np.linalg.svd(root_weights[:, None] * C)
    span = U[:, :int((singular_values > RANK_RTOL * singular_values[0]).sum())]
    weighted = root_weights * W
    return span.T * root_weights, (weighted - span @ (span.T @ weighted)) / root_weights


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

    def update(self, feet: np.ndarray, wrench: np.ndarray, **numbers) -> AllocationProblem:
        """A new problem over as many feet as this one, with new numbers: ``feet``,
        ``wrench`` and, keyword-only, any of ``jacobians``, ``rotations``,
        ``joint_rates``, ``free_torques``, ``normals`` and ``previous_forces`` (the
        fields that change from one control tick to the next); every other field --
        mu, the fz bounds, the cone, torque limits, Joule and foot weights -- and each
        array not given is this problem's. This problem is unchanged.

        The same checks as the constructor, made cheap for the hot path: a float64
        array of the field's shape is copied and checked with one reduction (finite,
        within ``MAX_MAGNITUDE``); normals are checked to be unit vectors and
        rotations to be rotations as on construction; anything else (lists, other
        shapes or dtypes, a failed check) takes the constructor's path, so a bad value
        is the same :class:`ProblemError` naming it. The QP cache sees the same
        :class:`QPStructure` object while mu, the normals and the bounds are unchanged.
        """
        n = self.feet.shape[0]
        for name in numbers:
            if name not in _UPDATABLE:
                raise ProblemError(f"update() takes new feet, wrench and {sorted(_UPDATABLE)}; "
                                   f"{name} is fixed by the problem (build a new one)")
            if getattr(self, name) is None and name not in ("normals", "previous_forces"):
                raise ProblemError(f"update() changes {name}, which this problem has "
                                   "none of (build a new one)")
        checked = _checked_arrays(("feet", "wrench", *numbers),
                                  (feet, wrench, *numbers.values()), _update_shapes(n))
        wrench = checked["wrench"]
        if n < 2 and wrench.any():
            raise ProblemError(
                f"{n} stance feet cannot supply the nonzero wrench {wrench.tolist()}")
        if "normals" in checked:
            checked["normals"] = _fast_unit_normals(checked["normals"])
        if "rotations" in checked:
            checked["rotations"] = _rotations(checked["rotations"], (n,))
        problem = object.__new__(type(self))
        attributes = problem.__dict__  # frozen: written past __setattr__
        attributes.update(self.__dict__)
        attributes.update(checked)
        attributes["_C"] = read_only(equilibrium_matrices(checked["feet"]))
        attributes["_scale"] = max(1.0, *map(abs, wrench.tolist()))
        if "jacobians" in numbers or "rotations" in numbers:  # what was derived from them goes
            attributes["_B"], attributes["_singular"] = None, None
        if "normals" in numbers:
            old = self._structure
            attributes["_structure"] = QPStructure(old.n_feet, old.mu, checked["normals"].tobytes(),
                                                   old.fz_min, old.fz_max, old.has_torque_limits)
        return problem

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


#: the fields :meth:`AllocationProblem.update` changes -> their shape after the feet's (n,)
_UPDATABLE = {"jacobians": (3, 3), "rotations": (3, 3), "joint_rates": (3,),
              "free_torques": (3,), "normals": (3,), "previous_forces": (3,)}
#: MAX_MAGNITUDE squared: a sum of squares at most this has every entry within the bound
_MAX_SQUARED = MAX_MAGNITUDE * MAX_MAGNITUDE
_FLOAT = np.dtype(np.float64)
#: the squared norms of normals within UNIT_NORMAL_TOL of 1
_UNIT_LOW, _UNIT_HIGH = (1.0 - UNIT_NORMAL_TOL) ** 2, (1.0 + UNIT_NORMAL_TOL) ** 2


@functools.cache
def _update_shapes(n: int) -> dict[str, tuple[int, ...]]:
    """The shape of every field :meth:`AllocationProblem.update` takes, for n feet."""
    return {"feet": (n, 3), "wrench": (6,), **{name: (n,) + tail
                                              for name, tail in _UPDATABLE.items()}}


def _checked_arrays(names: tuple[str, ...], values: tuple, shapes: dict
                    ) -> dict[str, np.ndarray]:
    """``values`` (by ``names``) as read-only float64 arrays of their ``shapes``, copied
    into one block: float64 arrays of their shapes are checked together with one product
    (a sum of squares within ``MAX_MAGNITUDE`` squared has every entry finite and within
    the bound; NaN and inf fail the comparison); anything else, or a failed check, goes
    through :func:`as_array` field by field, which names the bad value (or passes entries
    close to the bound that the sum overstated)."""
    for name, value in zip(names, values):
        if (type(value) is not np.ndarray or value.dtype is not _FLOAT
                or value.shape != shapes[name]):
            break
    else:
        block = np.concatenate(values, axis=None)
        if block @ block <= _MAX_SQUARED:
            block.flags.writeable = False
            checked, start = {}, 0
            for name, value in zip(names, values):
                end = start + value.size
                checked[name] = block[start:end].reshape(value.shape)
                start = end
            return checked
    return {name: as_array(name, value, shapes[name]) for name, value in zip(names, values)}


def _fast_unit_normals(normals: np.ndarray) -> np.ndarray:
    """Checked (n, 3) ``normals`` normalised, as the constructor's check: each norm within
    ``UNIT_NORMAL_TOL`` of 1 (the constructor's message if one is not)."""
    squares = (normals * normals).sum(axis=-1)  # as the constructor's, to the last bit
    values = squares.tolist()  # a few feet: Python's min and max beat two reductions
    if not (_UNIT_LOW <= min(values, default=1.0) and max(values, default=1.0) <= _UNIT_HIGH):
        _unit_normals(normals, normals.shape[:1])  # raises, naming the normal
    return read_only(normals / np.sqrt(squares)[:, None])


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
