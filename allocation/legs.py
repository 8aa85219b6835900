"""What a problem knows of its legs, shared by one instant and a whole trajectory.

:class:`LegData` holds everything an allocator may use besides the feet and the wrench:
the legs' Jacobians and mounting rotations, joint rates, the joint torques that do not
depend on contact forces, the contact model (friction coefficients, contact normals, the
friction model), the normal-force bounds, the joint-torque limits and the motors' Joule
weights. :class:`~.problem.AllocationProblem`
(lead shape ``(n,)``, the stance feet) and :class:`~.batch.BatchProblem` (lead ``(N, L)``,
instants by legs) are both LegData, validated by the same code.

Also which legs are singular (:meth:`LegData.singular_legs`, by the project's one test,
:func:`footforce.jacobians.singular_jacobians`), and saving a problem to
an ``.npz`` file and loading it back (:meth:`LegData.save`, :meth:`LegData.load`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np

from footforce.allocation import replay
from footforce.allocation.arrays import as_array, as_scalar, read_only
from footforce.allocation.constraints import check_cone
from footforce.errors import ProblemError
from footforce.jacobians import determinants, singular_jacobians

#: a contact normal's norm may differ from 1 by this much (it is then normalised)
UNIT_NORMAL_TOL = 1e-6
#: a rotation R may miss R^T R = I (largest entry of the difference) and det R = +1 by this
ROTATION_TOL = 1e-6


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (broadcast), without np.cross's axis shuffling."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _unit_normals(normals, lead: tuple[int, ...]) -> np.ndarray:
    """``normals`` (lead + (3,), or a trailing part of it) as read-only unit vectors of
    lead + (3,); ProblemError naming the first whose norm is not within
    ``UNIT_NORMAL_TOL`` of 1."""
    if np.ndim(normals) == 0:
        raise ProblemError(f"normals must be 3-vectors (shape {lead + (3,)}), got {normals!r}")
    array = as_array("normals", normals, lead + (3,), broadcast=True)
    norms = np.sqrt((array * array).sum(axis=-1))
    bad = ~(np.abs(norms - 1.0) <= UNIT_NORMAL_TOL)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        name = where if len(where) > 1 else where[0]
        raise ProblemError(f"normals must be unit vectors: normal {name} "
                           f"{array[where].tolist()} has norm {norms[where]:.6g}")
    return read_only(array / norms[..., None])


def _rotations(rotations, lead: tuple[int, ...]) -> np.ndarray:
    """``rotations`` as read-only lead + (3, 3) arrays (a trajectory may give one per leg,
    broadcast), each a proper rotation: R^T R = I and det R = +1 to ``ROTATION_TOL``.
    ProblemError naming the first that is not (scaled, rank-deficient, a reflection)."""
    array = as_array("rotations", rotations, lead + (3, 3), broadcast=len(lead) > 1)
    error = np.abs(array.swapaxes(-1, -2) @ array - np.eye(3)).max(axis=(-2, -1))
    det = determinants(array)
    bad = ~((error <= ROTATION_TOL) & (np.abs(det - 1.0) <= ROTATION_TOL))
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        what = ("a reflection" if error[where] <= ROTATION_TOL else
                f"not orthonormal (R^T R differs from I by up to {error[where]:.3g})")
        raise ProblemError(
            f"rotations must be rotations (R^T R = I, det R = +1): rotation of foot "
            f"{where if len(where) > 1 else where[0]} {array[where].tolist()} is {what}, "
            f"det R = {det[where]:.6g}")
    return array


def check_scalars(mu, fz_min, fz_max) -> tuple[float | None, float, float]:
    """The friction coefficient (> 0 or None) and the normal-force bounds [N]
    (0 <= fz_min <= fz_max, fz_max may be inf) as Python floats, validated."""
    mu = as_scalar("mu", mu, above=0.0, allow_none=True)
    fz_min = as_scalar("fz_min", fz_min, at_least=0.0)
    fz_max = as_scalar("fz_max", fz_max, allow_inf=True)
    if fz_min > fz_max:
        raise ProblemError(f"fz_min = {fz_min} is above fz_max = {fz_max}")
    return mu, fz_min, fz_max


def check_bounds(fz_min, fz_max, lead: tuple[int, ...]
                 ) -> tuple[float | np.ndarray, float | np.ndarray]:
    """The normal-force bounds [N], each a scalar or one per foot (lead shape, or a
    trailing part of it, broadcast), validated: 0 <= fz_min <= fz_max on every foot,
    fz_max may be inf. A scalar comes back a Python float (both scalars: as
    :func:`check_scalars`), a per-foot bound a read-only float64 array of ``lead``.
    :class:`ProblemError` names the value, or the foot and both of its bounds."""
    if is_scalar(fz_min) and is_scalar(fz_max):
        return check_scalars(None, fz_min, fz_max)[1:]
    low = (as_scalar("fz_min", fz_min, at_least=0.0) if is_scalar(fz_min) else
           as_array("fz_min", fz_min, lead, broadcast=True, at_least=0.0))
    high = (as_scalar("fz_max", fz_max, allow_inf=True) if is_scalar(fz_max) else
            as_array("fz_max", fz_max, lead, broadcast=True, allow_inf=True))
    above = np.broadcast_to(np.greater(low, high), lead)
    if above.any():
        where = tuple(int(i) for i in np.argwhere(above)[0])
        low_at, high_at = np.broadcast_to(low, lead)[where], np.broadcast_to(high, lead)[where]
        foot = f"foot {where[0]}" if len(where) == 1 else f"(instant, foot) {where}"
        raise ProblemError(f"fz_min = {low_at:g} N is above fz_max = {high_at:g} N "
                           f"on {foot}")
    return low, high


def is_scalar(value) -> bool:
    """Whether ``value`` is given as one number (0-d), not one per foot; a ragged
    sequence counts as per foot (its validation names it)."""
    if type(value) is float or value is None:  # the common cases, without numpy's call
        return True
    try:
        return np.ndim(value) == 0
    except ValueError:  # an inhomogeneous sequence
        return False


@dataclass(frozen=True, eq=False, kw_only=True)
class LegData:
    """The legs' data and the constraints, over a lead shape of legs (SI units).

    With lead ``(n,)`` for one instant's stance feet, ``(N, L)`` for a trajectory:

    Parameters
    ----------
    jacobians : lead + (3, 3) leg-frame foot Jacobians J_i [m/rad], or None (force-only).
    rotations : lead + (3, 3) leg -> body rotations R_i (a trajectory may give one per
        leg, (L, 3, 3)): proper rotations, R^T R = I and det R = +1 to ``ROTATION_TOL``
        (no scaling, no reflection); identity when omitted (and jacobians are given).
    joint_rates : lead + (3,) stance joint rates theta-dot [rad/s], or None.
    free_torques : lead + (3,) eq.-10 joint torques without contact forces [N m]; zeros
        when omitted.
    mu : friction coefficient > 0 of every stance foot: a scalar, or one per foot (lead
        shape: (n,) for one instant; (L,) per leg or (N, L) for a trajectory); None for
        no friction constraint.
    normals : lead + (3,) unit contact normals n_i in the problem frame (a trajectory may
        give one per leg, (L, 3), or one for all, (3,)); None: +z of the problem frame for
        every foot. Norms within ``UNIT_NORMAL_TOL`` of 1 are normalised. The friction
        model's tangent directions follow from them
        (:func:`~footforce.allocation.constraints.contact_frames`).
    cone : the friction model, "pyramid" | "inner-pyramid" | "cone" (see
        :mod:`~footforce.allocation.constraints`), or None: then the allocator's own
        (the ``qp-*`` allocators' and ``min-abs-power``'s ``cone=`` option; the closed
        forms, which hold none, are graded against the exact cone). A problem's cone wins
        over an allocator's option.
    fz_min, fz_max : bounds on each normal force F_i . n_i [N] (fz with the default
        normals), 0 <= fz_min <= fz_max on every foot (fz_max may be inf: no bound). Each
        a scalar (stored as a float), or one per foot like mu (lead shape: (n,) for one
        instant; (L,) per leg or (N, L) for a trajectory; stored as a read-only array):
        e.g. one foot's bound ramped while the others keep theirs.
        The scalars may be Python or numpy numbers or 0-d arrays (stored as floats); the
        arrays anything ``np.array`` takes (nested lists, other dtypes).
    torque_limits : |tau| bound on the full joint torque per leg, scalar, (3,) or
        (legs, 3) [N m], >= 0 (inf: no bound); None for no limit. Needs ``jacobians``.
    joule_weights : R_j / (k_t,j G_j)^2 per stance joint [W/(N m)^2], > 0: winding
        resistance R [ohm] over the squared torque constant k_t [N m/A] times gear ratio G,
        so that R_j (tau_j / (k_t,j G_j))^2 is joint j's copper loss [W]. Scalar, (3,),
        (legs, 3) or lead + (3,); None weighs every joint 1 (read by the Joule objective).
    """

    jacobians: np.ndarray | None = None
    rotations: np.ndarray | None = None
    joint_rates: np.ndarray | None = None
    free_torques: np.ndarray | None = None
    mu: float | np.ndarray | None = None
    fz_min: float | np.ndarray = 0.0
    fz_max: float | np.ndarray = math.inf
    torque_limits: np.ndarray | None = None
    joule_weights: np.ndarray | None = None
    normals: np.ndarray | None = None
    cone: str | None = None

    #: what this type is called in messages ("problem", "batch")
    _kind = "problem"

    def _validate_legs(self, lead: tuple[int, ...]) -> None:
        """Validate the fields for ``lead`` and set them back read-only, defaults filled.
        Raises :class:`ProblemError` naming the value."""
        put = object.__setattr__
        mu = self.mu
        if is_scalar(mu):
            put(self, "mu", as_scalar("mu", mu, above=0.0, allow_none=True))
        else:
            put(self, "mu", as_array("mu", mu, lead, broadcast=True, above=0.0))
        for name, value in zip(("fz_min", "fz_max"),
                               check_bounds(self.fz_min, self.fz_max, lead)):
            put(self, name, value)
        if self.normals is not None:
            put(self, "normals", _unit_normals(self.normals, lead))
        if self.cone is not None:
            put(self, "cone", check_cone(self.cone))
        for name, tail in (("jacobians", (3, 3)), ("joint_rates", (3,)), ("free_torques", (3,))):
            if getattr(self, name) is not None:
                put(self, name, as_array(name, getattr(self, name), lead + tail))
        if self.rotations is not None:  # a trajectory may give one rotation per leg
            put(self, "rotations", _rotations(self.rotations, lead))
        elif self.jacobians is not None:
            put(self, "rotations", np.broadcast_to(np.eye(3), lead + (3, 3)))
        if self.free_torques is None:
            put(self, "free_torques", read_only(np.zeros(lead + (3,))))
        if self.torque_limits is not None:
            if self.jacobians is None:
                raise ProblemError("torque_limits need jacobians (tau = free - J^T R^T F)")
            put(self, "torque_limits", read_only(as_array(
                "torque_limits", self.torque_limits, lead[-1:] + (3,), broadcast=True,
                at_least=0.0, allow_inf=True)))
        if self.joule_weights is not None:
            put(self, "joule_weights", as_array("joule_weights", self.joule_weights,
                                                lead + (3,), broadcast=True, above=0.0))

    @classmethod
    def _trusted(cls, **values) -> LegData:
        """An instance of ``cls`` from values already validated (read-only float64 arrays
        of the right shapes): no second check. Fields not given are None."""
        data = object.__new__(cls)
        attributes = data.__dict__  # frozen: written past __setattr__, all at once
        attributes.update(_unset_fields(cls))
        attributes.update(values)
        return data

    def take(self, cells) -> LegData:
        """The legs' arrays at ``cells`` (an index into the lead axes, e.g. ``(instants[:,
        None], legs)``), the scalars and torque limits as they are, as plain LegData."""
        def pick(array):  # None and scalars (mu, the fz bounds) as they are
            return array[cells] if isinstance(array, np.ndarray) else array

        return LegData._trusted(
            jacobians=pick(self.jacobians), rotations=pick(self.rotations),
            joint_rates=pick(self.joint_rates), free_torques=pick(self.free_torques),
            mu=pick(self.mu), fz_min=pick(self.fz_min), fz_max=pick(self.fz_max),
            torque_limits=self.torque_limits,
            joule_weights=pick(self.joule_weights), normals=pick(self.normals),
            cone=self.cone)

    def save(self, path) -> None:
        """Write every field to the ``.npz`` file ``path`` (numpy adds the suffix when the
        name has none); None fields are left out, so :meth:`load` gives them back as
        None. A failed allocation's problem saved this way can be replayed anywhere."""
        replay.save(self, path)

    @classmethod
    def load(cls, path):
        """The problem :meth:`save` wrote to ``path``, validated again; ProblemError if the
        file holds another type or unknown fields."""
        return replay.load(cls, path)

    def require(self, name: str, who: str) -> np.ndarray:
        """The field ``name``; :class:`ProblemError` saying ``who`` needs it if it is None."""
        value = getattr(self, name)
        if value is None:
            raise ProblemError(f"{who} needs {name}; the {self._kind} has none")
        return value

    def require_joint_rates(self) -> np.ndarray:
        """The joint rates [rad/s]; :class:`ProblemError` if they are missing."""
        return self.require("joint_rates", "this allocation")

    def singular_legs(self) -> np.ndarray:
        """True (lead-shaped bool) where a leg Jacobian is singular
        (:func:`footforce.jacobians.singular_jacobians`): where a torque objective's
        Hessian block is singular and the allocators apply their rule for such legs
        (:mod:`~footforce.allocation.objectives`). :class:`ProblemError` without
        jacobians."""
        return singular_jacobians(self.require("jacobians", "this allocation"))

    def contact_map(self) -> np.ndarray:
        """Blocks B_i = J_i^T R_i^T (lead + (3, 3)) with tau_c,i = B_i F_i."""
        return contact_maps(self.require("jacobians", "this allocation"), self.rotations)

    def contact_torques(self, forces: np.ndarray) -> np.ndarray:
        """tau_c = J^T R^T F (lead + (3,)) [N m] of forces F (lead + (3,)) [N]."""
        return (self.contact_map() @ forces[..., None])[..., 0]

    def joint_torques(self, forces: np.ndarray) -> np.ndarray:
        """Full joint torques tau = free - tau_c (lead + (3,)) [N m] of forces F [N]
        (eq. 10); :class:`ProblemError` without jacobians."""
        self.require("jacobians", "computing joint torques")
        return self.free_torques - self.contact_torques(forces)


def contact_maps(jacobians: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """B = J^T R^T (lead + (3, 3)) of leg Jacobians and foot rotations (lead + (3, 3)):
    tau_c = B F, F in the problem frame."""
    return jacobians.swapaxes(-1, -2) @ rotations.swapaxes(-1, -2)


@functools.cache
def _unset_fields(cls: type) -> dict[str, None]:
    """The dataclass ``cls``'s constructor fields, each None (once per class)."""
    return dict.fromkeys(f.name for f in fields(cls) if f.init)
