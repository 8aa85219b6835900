"""What an allocator minimises: one object per objective.

Every objective is a quadratic in the stance feet's forces F_i (body frame [N]),

    J(F) = sum_i  1/2 F_i^T H_i F_i + g_i^T F_i + c_i,     H_i (3, 3) symmetric positive semidefinite,

given per foot by :meth:`Objective.quadratic` from the legs' data (an
:class:`~footforce.allocation.problem.AllocationProblem`, or the gathered legs of many
instants: any lead shape). The closed forms (:mod:`~footforce.allocation.closed_form`)
and the QPs (:mod:`~footforce.allocation.qp_form`) derive everything from it; adding an
objective is adding a class here (and its names to the registry).

- :class:`Force`: ||F||^2 [N^2] (the paper's approach 1);
- :class:`Torque`: ||tau_c||^2 [N^2 m^2], tau_c = J^T R^T F (approach 2);
- :class:`Power`: sum_j (qd_j^2 + eps) tau_c,j^2 [W^2 + ...], the well-posed form of
  approach 3's V = diag(qd)^-1 (equal to it as eps -> 0 wherever all rates are nonzero,
  finite at zero rates);
- :class:`Joule`: sum_j k_j tau_j^2 [W], the motors' copper loss R_j (tau_j / (k_t,j
  G_j))^2 with the full eq.-10 torque tau = free - J^T R^T F (so a linear term) and
  k_j = ``joule_weights`` (1 per joint when the problem has none).

The last three are :class:`JointTorqueObjective`: sum_j w_j (a_j - tau_c,j)^2 with
weights w and an offset a (zero, or the free torques), so H_i = 2 B_i^T diag(w_i) B_i,
g_i = -2 B_i^T (w_i a_i), c_i = w_i . a_i^2 with B_i = J_i^T R_i^T.

**Singular legs.** Where a leg's Jacobian is singular (a stretched knee:
:meth:`~footforce.allocation.legs.LegData.singular_legs`, the project's one test), its
block H_i is singular: a force along the leg's null direction costs no torque. The
minimiser over the equilibrium C F = W is still unique unless some forces move neither
the objective nor the wrench (H d = 0 and C d = 0: e.g. two stretched legs pushing
against each other along the line through both feet); the rule for every allocator,
closed form and QP, is **the least force ||F||^2 among the minimisers** (lexicographic:
the objective first). The closed forms compute it exactly
(:func:`~footforce.allocation.closed_form.min_norm`); the QPs solve it as a documented
tiny regularisation (:mod:`~footforce.allocation.qp_form`). :meth:`Objective.singular`
says where the rule applies.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from footforce.allocation.arrays import as_scalar
from footforce.allocation.legs import LegData
from footforce.errors import ProblemError

_TWICE_IDENTITY = np.eye(3) * 2.0
_TWICE_IDENTITY.flags.writeable = False
_ROOT_TWO_IDENTITY = np.eye(3) * np.sqrt(2.0)
_ROOT_TWO_IDENTITY.flags.writeable = False


class Quadratic(NamedTuple):
    """The per-foot terms of an objective over legs of lead shape ``lead`` (e.g. (n,))."""

    #: lead + (3, 3) Hessian blocks H_i (or one (3, 3) block, the same for every leg)
    hessian: np.ndarray
    #: lead + (3,) linear terms g_i, or None where they are zero
    linear: np.ndarray | None
    #: lead constants c_i (0.0 where they are zero), so that J is the objective's value
    constant: np.ndarray | float

    def value(self, forces: np.ndarray) -> np.ndarray:
        """J(F) over the last lead axis (the feet) for forces lead + (3,) [N]."""
        per_foot = 0.5 * np.einsum("...a,...ab,...b->...", forces, self.hessian, forces)
        if self.linear is not None:
            per_foot = per_foot + np.einsum("...a,...a->...", self.linear, forces)
        return (per_foot + self.constant).sum(axis=-1)


class Objective:
    """An objective: a quadratic over each stance foot's force (see the module)."""

    #: short name; the allocators are ``min-<name>`` and ``qp-<name>``
    name: str = ""
    #: the LegData fields it reads
    needs: tuple[str, ...] = ()
    #: True if H and g depend on the number of feet only (a QP keeps them between calls)
    fixed: bool = False
    #: True if H_i = c I for every leg and g = 0: the minimum-norm forces are the minimiser
    isotropic: bool = False

    def quadratic(self, legs: LegData) -> Quadratic:
        """H_i, g_i, c_i for every leg of ``legs`` (which :meth:`check` has passed)."""
        raise NotImplementedError

    def root(self, legs: LegData) -> tuple[np.ndarray, np.ndarray | None]:
        """(K, h): blocks K_i (lead + (3, 3), or one (3, 3) for every leg) with K_i^T K_i =
        H_i and offsets h_i = K_i^-T g_i (lead + (3,), or None where g is zero), so that
        J(F) = 1/2 ||K F + h||^2 + const: what the closed forms minimise, as a least-squares
        problem that never squares K's condition. An objective that knows its root
        overrides this, which factors :meth:`quadratic`'s Hessian (Cholesky)."""
        quadratic = self.quadratic(legs)
        K = np.linalg.cholesky(quadratic.hessian).swapaxes(-1, -2)
        if quadratic.linear is None:
            return K, None
        return K, np.linalg.solve(K.swapaxes(-1, -2), quadratic.linear[..., None])[..., 0]

    def check(self, legs: LegData, who: str) -> None:
        """:class:`ProblemError` if ``legs`` lacks a field this objective reads (naming
        ``who``, the allocator)."""
        for name in self.needs:
            legs.require(name, who)

    def singular(self, legs: LegData) -> np.ndarray | None:
        """True (lead-shaped bool) where a leg's Hessian block H_i is singular (the legs
        the module's rule for singular legs is about); None where no block can be
        (H_i = 2 I)."""
        return None

    def value(self, legs: LegData, forces: np.ndarray) -> np.ndarray:
        """The objective's value J(F) of forces lead + (3,) [N] (summed over the feet)."""
        return self.quadratic(legs).value(forces)

    def weighted(self, foot_weights: np.ndarray | None) -> Objective:
        """This objective with each foot's terms times its weight k_i > 0 (``foot_weights``
        (n,), an :class:`~footforce.allocation.problem.AllocationProblem`'s): H_i, g_i, c_i
        times k_i; itself where ``foot_weights`` is None."""
        return self if foot_weights is None else FootWeighted(self, foot_weights)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class FootWeighted(Objective):
    """sum_i k_i J_i(F_i): ``base``'s per-foot terms times the weights ``k`` (n,) > 0
    (:meth:`Objective.weighted`); its root is sqrt(k_i) (K_i, h_i). Neither fixed nor
    isotropic: the weights are one instant's data."""

    def __init__(self, base: Objective, k: np.ndarray) -> None:
        self.base, self.k = base, k
        self.name, self.needs = base.name, base.needs

    def quadratic(self, legs: LegData) -> Quadratic:
        hessian, linear, constant = self.base.quadratic(legs)
        k = self.k
        return Quadratic(k[:, None, None] * hessian,
                         None if linear is None else k[:, None] * linear, k * constant)

    def root(self, legs: LegData) -> tuple[np.ndarray, np.ndarray | None]:
        K, h = self.base.root(legs)
        root_k = np.sqrt(self.k)
        return root_k[:, None, None] * K, None if h is None else root_k[:, None] * h

    def check(self, legs: LegData, who: str) -> None:
        self.base.check(legs, who)

    def singular(self, legs: LegData) -> np.ndarray | None:
        return self.base.singular(legs)

    def __repr__(self) -> str:
        return f"FootWeighted({self.base!r}, {self.k.tolist()})"


class Force(Objective):
    """||F||^2 = sum_i F_i^T F_i [N^2]: H_i = 2 I."""

    name = "force"
    fixed = True
    isotropic = True

    def quadratic(self, legs: LegData) -> Quadratic:
        return Quadratic(_TWICE_IDENTITY, None, 0.0)

    def root(self, legs: LegData) -> tuple[np.ndarray, None]:
        return _ROOT_TWO_IDENTITY, None


class JointTorqueObjective(Objective):
    """sum_j w_j (a_j - tau_c,j)^2 over the stance joints, tau_c = B F, B_i = J_i^T R_i^T:
    subclasses give the weights w (lead + (3,)) and the offset a (lead + (3,) or None).
    H_i is singular exactly where B_i is (the weights are > 0): on a singular leg."""

    def singular(self, legs: LegData) -> np.ndarray:
        return legs.singular_legs()

    def weights(self, legs: LegData) -> np.ndarray | float:
        raise NotImplementedError

    def offset(self, legs: LegData) -> np.ndarray | None:
        return None

    def quadratic(self, legs: LegData) -> Quadratic:
        B, w, a = legs.contact_map(), self.weights(legs), self.offset(legs)
        w = np.broadcast_to(w, B.shape[:-1])
        hessian = 2.0 * B.swapaxes(-1, -2) @ (w[..., None] * B)
        if a is None:
            return Quadratic(hessian, None, 0.0)
        linear = -2.0 * (B.swapaxes(-1, -2) @ (w * a)[..., None])[..., 0]
        return Quadratic(hessian, linear, (w * a * a).sum(axis=-1))

    def root(self, legs: LegData) -> tuple[np.ndarray, np.ndarray | None]:
        """K_i = diag(sqrt(2 w_i)) B_i and h_i = -sqrt(2 w_i) a_i: sum_j w_j (a_j -
        tau_c,j)^2 = 1/2 ||K F + h||^2, exactly, without J^-1 (however small the weights)."""
        root_weights = np.sqrt(2.0 * np.asarray(self.weights(legs)))  # one, or lead + (3,)
        B = legs.contact_map()
        K = root_weights * B if root_weights.ndim == 0 else root_weights[..., None] * B
        a = self.offset(legs)
        return K, None if a is None else -root_weights * a

    def value(self, legs: LegData, forces: np.ndarray) -> np.ndarray:
        """sum_j w_j (a_j - tau_c,j)^2 from the torques themselves (not F^T H F, whose
        cancellation loses a small optimum of a stiff weighting)."""
        tau = legs.contact_torques(forces)
        a = self.offset(legs)
        error = tau if a is None else a - tau
        return (np.broadcast_to(self.weights(legs), error.shape) * error * error).sum(axis=(-2, -1))


class Torque(JointTorqueObjective):
    """||tau_c||^2 [N^2 m^2], tau_c = J^T R^T F (the paper's approach 2)."""

    name = "torque"
    needs = ("jacobians",)

    def weights(self, legs: LegData) -> float:
        return 1.0


class Power(JointTorqueObjective):
    """sum_j (qd_j^2 + eps) tau_c,j^2 (the paper's approach 3, well posed at qd = 0);
    ``eps`` > 0 [rad^2/s^2]."""

    name = "power"
    needs = ("jacobians", "joint_rates")

    def __init__(self, eps: float = 1e-8) -> None:
        self.eps = check_eps(eps)

    def weights(self, legs: LegData) -> np.ndarray:
        return legs.joint_rates ** 2 + self.eps

    def __repr__(self) -> str:
        return f"Power(eps={self.eps})"


class Joule(JointTorqueObjective):
    """The motors' copper loss sum_j R_j (tau_j / (k_t,j G_j))^2 [W] with the full
    eq.-10 torque tau = free - J^T R^T F: weights ``joule_weights`` [W/(N m)^2] (1 per
    joint when the problem has none: the sum of squared full joint torques)."""

    name = "joule"
    needs = ("jacobians",)

    def weights(self, legs: LegData) -> np.ndarray | float:
        return 1.0 if legs.joule_weights is None else legs.joule_weights

    def offset(self, legs: LegData) -> np.ndarray:
        return legs.free_torques


def check_eps(eps) -> float:
    """The power weights' floor eps > 0 [rad^2/s^2]; ProblemError naming it otherwise."""
    return as_scalar("eps", eps, above=0.0)


def named_objective(name: str, *, eps: float = 1e-8) -> Objective:
    """The objective called ``name``: "force", "torque", "power" (with floor ``eps``
    [rad^2/s^2]) or "joule". Raises :class:`ProblemError` naming the known ones."""
    makers = {"force": Force, "torque": Torque, "power": lambda: Power(eps), "joule": Joule}
    if name not in makers:
        raise ProblemError(f"objective must be one of {tuple(makers)}, got {name!r}")
    return makers[name]()
