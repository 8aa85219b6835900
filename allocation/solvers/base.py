"""The one QP form every backend solves, the one signature a backend has, and the
checked solve every allocator calls (:func:`solve_certified`).

    minimise    1/2 x^T P x + q^T x
    subject to  l <= A x <= u          (the first ``n_eq`` rows are equalities, l == u)
                S_k x in SOC(3)        (optional: ||(S_k x)[1:]|| <= (S_k x)[0])

``l``/``u`` may hold -inf/+inf. The two-sided row form is DAQP's and OSQP's native one,
so the hot path (DAQP) needs no conversion; backends with one-sided forms use
:func:`one_sided`.

Every solve is bounded: each backend sets its vendor's iteration limit (``max_iter``) and,
where the vendor has one, the wall-time limit :data:`TIME_LIMIT`; past either it returns
MAX_ITER with a reason naming the limit. Each backend's module states its limits. A
qpsolvers backend without known limits is not offered (``make_backend`` refuses it).

OPTIMAL means optimal: every backend solves the QP in normalised units
(:func:`normalise`: the answer does not depend on units or scale) and returns its
multipliers; :func:`certify` checks primal feasibility, stationarity and complementarity
against the QP before an answer is called OPTIMAL (an answer that fails is
SOLVER_ERROR or INACCURATE), and a warm-started backend's failure is retried cold.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from footforce.allocation.result import Status

#: a row's largest entry below this counts as this (an all-zero row keeps its bounds)
TINY = 1e-300
_ZERO, _ONE = np.zeros(1), np.ones(1)
#: wall-time limit of one backend solve [s], for the vendors that have one. A backstop:
#: the iteration limits bind first on every problem fuzzed (the slowest bounded solve
#: seen took about 0.2 s), so answers do not depend on the machine's load.
TIME_LIMIT = 0.5


@dataclass(slots=True)
class QP:
    """QP data (dense float64 arrays); allocators reuse the buffers between calls.

    The constructor copies the arrays into two blocks that :func:`certify` reads whole:
    ``stacked`` (m + k + 1, m) holds P, A and q as its rows (``P``, ``A``, ``q`` are
    views of it) and ``bounds`` (2, k) holds l and u (``l``, ``u`` are its rows), so one
    write sets both sides and one product gives P x + A^T y + q.
    """

    P: np.ndarray  # (m, m) symmetric positive definite
    q: np.ndarray  # (m,)
    A: np.ndarray  # (k, m)
    l: np.ndarray  # (k,)
    u: np.ndarray  # (k,)
    n_eq: int
    soc: np.ndarray | None = None  # (n_cones, 3, m)
    #: True if P and q are the same in every build of this QP (backends may skip them)
    fixed_objective: bool = False
    #: part of the wrench outside the span of the feet [N or N m] (fewer than three feet:
    #: the equality rows are the independent ones; > 0 means they have no solution)
    wrench_gap: float = 0.0
    #: the unit of x: x_scale x is the problem's x (1.0 unless the QP is normalised)
    x_scale: float = 1.0
    stacked: np.ndarray = field(init=False, repr=False)  # (m + k + 1, m): P, A, q
    bounds: np.ndarray = field(init=False, repr=False)  # (2, k): l, u

    def __post_init__(self) -> None:
        m = len(self.P)
        self.stacked = np.vstack((self.P, np.reshape(self.A, (-1, m)), self.q), dtype=float)
        self.P, self.A, self.q = self.stacked[:m], self.stacked[m:-1], self.stacked[-1]
        self.bounds = np.array((self.l, self.u), dtype=float)
        self.l, self.u = self.bounds


class BackendResult(NamedTuple):
    """A backend's raw answer: x is None unless the vendor returned a primal vector.

    ``y`` (k,) and ``z`` (n_cones, 3) are the vendor's multipliers in one convention,
    P x + q + A^T y - sum_k S_k^T z_k = 0: y_i > 0 where row i's upper side is active,
    < 0 where its lower side is, free on equality rows; z_k in SOC(3). None where the
    vendor gives none (then :func:`certify` estimates them from the active rows).
    """

    x: np.ndarray | None
    status: Status
    reason: str = ""
    y: np.ndarray | None = None
    z: np.ndarray | None = None


class Backend(Protocol):
    """A QP backend. Instances are stateful: they warm-start from their previous solve
    where the vendor supports it, and ``reset()`` forgets that state."""

    #: registry name, e.g. "daqp"
    name: str
    #: primal feasibility the backend reaches, relative to ``AllocationProblem.scale``
    tolerance: float
    #: True if it accepts ``QP.soc`` (second-order cones)
    supports_soc: bool
    #: True if it warm-starts from its previous solve (a failure is then retried cold)
    warm_starts: bool
    #: the vendor's iteration limit it sets (None: the vendor has none; see the module)
    max_iter: int | None
    #: the wall-time limit it sets [s] (None: the vendor has none)
    time_limit: float | None

    def solve(self, qp: QP) -> BackendResult:
        """Solve ``qp`` within the limits; never raises for an infeasible or failed
        solve, never runs past ``time_limit`` or ``max_iter``."""

    def reset(self) -> None:
        """Drop warm-start state."""

    # Optional: ``solve_again(qp) -> BackendResult``, the retry's solve after a failed
    # or uncertified one (after ``reset()``) where the vendor has a more robust mode
    # than its fast one (DAQP: proximal-point iterations); without it the retry is
    # ``solve`` from a cold start.


def past_limit(backend: Backend, kind: str) -> BackendResult:
    """MAX_ITER: ``backend`` stopped at its ``kind`` limit, "iterations" (``max_iter``)
    or "time" (``time_limit``), the reason naming the limit."""
    limit = (f"time limit ({backend.time_limit:g} s)" if kind == "time" else
             f"iteration limit ({backend.max_iter} iterations)")
    return BackendResult(None, Status.MAX_ITER, f"{backend.name}: stopped at its {limit}")


def one_sided(qp: QP) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rewrite ``qp``'s rows as equalities ``A_eq x = b_eq`` and ``G x <= h``.

    Infinite sides are dropped: a row with finite u gives ``A x <= u``, one with finite
    l gives ``-A x <= -l``.
    """
    A_in, l_in, u_in = qp.A[qp.n_eq:], qp.l[qp.n_eq:], qp.u[qp.n_eq:]
    upper, lower = np.isfinite(u_in), np.isfinite(l_in)
    G = np.vstack([A_in[upper], -A_in[lower]])
    h = np.concatenate([u_in[upper], -l_in[lower]])
    return qp.A[:qp.n_eq], qp.l[:qp.n_eq], G, h


def two_sided(qp: QP, y_eq: np.ndarray, z_in: np.ndarray) -> np.ndarray:
    """The row multipliers y (k,) of ``qp`` from those of :func:`one_sided`'s form
    (``y_eq`` on A_eq x = b_eq, ``z_in`` >= 0 on G x <= h, P x + q + A_eq^T y_eq +
    G^T z_in = 0)."""
    y = np.zeros(qp.l.size)
    y[:qp.n_eq] = y_eq
    inner = y[qp.n_eq:]  # a view
    upper = np.isfinite(qp.u[qp.n_eq:])
    n_upper = int(upper.sum())
    inner[upper] += z_in[:n_upper]
    inner[np.isfinite(qp.l[qp.n_eq:])] -= z_in[n_upper:]
    return y


def row_norms(rows: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The largest |entry| of each row of ``rows`` (..., k, m), at least 1e-300 (an
    all-zero row keeps its bounds): what :func:`normalise` divides each row by; written
    into ``out`` (..., k) if given."""
    norms = np.abs(rows).max(axis=-1, out=out)
    return np.maximum(norms, TINY, out=norms)


def normalised_cones(S: np.ndarray) -> np.ndarray:
    """Cone matrices ``S`` (n, 3, m), each divided by its largest |entry| (a second-order
    cone is invariant under positive scaling): how a normalised QP holds them."""
    return S / row_norms(S.reshape(len(S), -1))[:, None, None]


def reach(bounds: np.ndarray) -> float:
    """The largest distance from x = 0 the rows' sides (2, k) impose (0 if x = 0 meets
    all of them): a side that excludes 0 (a nonzero wrench, fz_min > 0, a torque band
    without 0) asks for this much."""
    flat = np.concatenate((bounds[0], -bounds[1], _ZERO))
    return float(flat[flat.argmax()])


def unit_of_x(s: float) -> float:
    """``s``, the unit of x a normalised QP asks for (the larger of its rows' :func:`reach`
    and the linear term's |q|_inf / d), or 1 where that is 0 (x = 0 meets every row and
    q = 0: any unit will do)."""
    return s if 0.0 < s < np.inf else 1.0


def normalise(qp: QP) -> QP:
    """``qp`` in units where its data are about 1, with the same minimiser up to the
    scale ``x_scale`` (x = x_scale x').

    Each row (with its bounds) is divided by its largest entry and each cone's matrix
    S_k by its own (a cone is invariant under positive scaling); x = s x' with s the
    rows' :func:`reach` or, if larger, the linear term's |q|_inf / d; the objective is
    divided by d s^2 with d = max diag P, so P' = P / d and q' = q / (d s). So backends
    with absolute tolerances see the same problem whatever the units, the wrench's size
    (1e-8 N or 1e6 N) or how still the joints are (qp-power's P ~ eps at rest), and the
    optimality check of :func:`certify` is relative to the problem's own scale.
    :class:`~footforce.allocation.qp_form.QPForm` builds its QPs normalised this way in
    its own buffers; this is the same for any QP.
    """
    inverse = 1.0 / row_norms(qp.A)
    bounds = qp.bounds * inverse
    d = qp.P.diagonal().max()
    s = unit_of_x(max(reach(bounds), np.abs(qp.q).max(initial=0.0) / d))
    bounds /= s
    soc = None if qp.soc is None else normalised_cones(qp.soc)
    return QP(P=qp.P / d, q=qp.q / (d * s), A=qp.A * inverse[:, None], l=bounds[0],
              u=bounds[1], n_eq=qp.n_eq, soc=soc, fixed_objective=qp.fixed_objective,
              wrench_gap=qp.wrench_gap, x_scale=float(s) * qp.x_scale)


def add_equality_penalty(P: np.ndarray, q: np.ndarray, qp: QP) -> None:
    """Add the equality rows' own penalty 1/2 ||E x - b||^2 (E x = b the first ``n_eq``
    rows of ``qp``) to the objective (P, q), in place: zero wherever E x = b holds, so the
    minimiser and the multipliers' meaning are those of ``qp``, and P + E^T E is positive
    definite wherever the minimiser is unique on E x = b (a singular leg, still joints)."""
    E = qp.A[:qp.n_eq]
    P += E.T @ E
    q -= E.T @ qp.l[:qp.n_eq]


def certify(qp: QP, result: BackendResult, tolerance: float) -> BackendResult:
    """``result`` if its answer is optimal for ``qp`` (normalised: :func:`normalise`),
    else the failure.

    Checked, each to ``tolerance``: primal feasibility (the rows' and cones' worst
    violation; past it SOLVER_ERROR, "violates a constraint"), stationarity
    ||P x + q + A^T y - sum S_k^T z_k||_2, and complementarity with dual feasibility,
    sum_i |y_i| min(|s_i|, 1) with s_i the slack of the side y_i's sign names (u_i - a_i
    x for y_i > 0, a_i x - l_i for y_i < 0) (+ |z_k . S_k x| and the z_k's distance
    outside SOC(3)): a multiplier on a side that is inactive or infinite counts, so this
    bounds the duality gap. Past either, INACCURATE. Without the vendor's multipliers
    they are estimated by least squares over the active rows.

    A few whole-array operations (one product A x, one [x, y, 1] (P; A; q), both sides
    of every row at once), so that an exact active-set backend's answer, stationary by
    construction, is checked too at little cost.
    """
    if result.status is not Status.OPTIMAL:
        return result
    x = result.x
    rows = qp.A.dot(x)
    lower = rows - qp.l  # >= 0 when feasible
    upper = qp.u - rows  # >= 0 when feasible
    nearest = np.minimum(lower, upper)
    primal = -nearest[nearest.argmin()] if len(nearest) else -np.inf  # a NaN propagates
    if qp.soc is not None:
        s = qp.soc @ x
        primal = max(primal, np.max(np.hypot(s[:, 1], s[:, 2]) - s[:, 0]))
    if not primal <= tolerance:  # also catches NaN / inf in x
        return BackendResult(None, Status.SOLVER_ERROR, (
            f"backend reported optimal, but its answer violates a constraint by "
            f"{primal:.3e} (tolerance {tolerance:.1e}, relative to the QP's scale)"))
    y, z = result.y, result.z
    if y is None:
        y, z = _estimated_duals(qp, x, lower, upper, tolerance)
    gradient = np.concatenate((x, y, _ONE)).dot(qp.stacked)
    side = np.where(y > 0.0, upper, lower)  # the slack of the side y names
    np.abs(side, out=side)
    gap = np.abs(y).dot(np.minimum(side, 1.0, out=side))
    if qp.soc is not None:
        gradient -= np.einsum("kij,ki->j", qp.soc, z)
        gap += abs(np.einsum("ki,ki->", z, s))
        gap += max(0.0, np.max(np.hypot(z[:, 1], z[:, 2]) - z[:, 0]))
    stationarity = gradient.dot(gradient) ** 0.5
    if not (stationarity <= tolerance and gap <= tolerance):
        return BackendResult(None, Status.INACCURATE, (
            f"backend reported optimal, but its answer fails the optimality check: "
            f"stationarity {stationarity:.1e}, complementarity {gap:.1e} (tolerance "
            f"{tolerance:.1e}, relative to the QP's scale)"))
    return result


def _estimated_duals(qp: QP, x: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                     tolerance: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Least-squares multipliers over the active rows (equalities included; ``lower`` =
    a x - l, ``upper`` = u - a x) and, with cones, over the cones at their boundary (z_k
    along the boundary's normal)."""
    active = np.minimum(np.abs(upper), np.abs(lower)) <= tolerance
    columns = [qp.A[active].T]
    normals = None
    if qp.soc is not None:
        s = qp.soc @ x
        radius = np.hypot(s[:, 1], s[:, 2])
        normals = np.stack([radius, -s[:, 1], -s[:, 2]], axis=1)  # in SOC, dual to s
        normals[radius - s[:, 0] < -tolerance] = 0.0  # interior cones: z_k = 0
        columns.append(-np.einsum("kij,ki->jk", qp.soc, normals))
    M = np.hstack(columns)
    weights = np.linalg.lstsq(M, -(qp.P @ x + qp.q), rcond=None)[0]
    y = np.zeros(qp.l.size)
    y[active] = weights[:int(active.sum())]
    z = None if normals is None else normals * weights[int(active.sum()):, None]
    return y, z


def solve_certified(backend: Backend, qp: QP) -> BackendResult:
    """Solve ``qp`` -- normalised (:func:`normalise`, or built so by
    :class:`~footforce.allocation.qp_form.QPForm`) -- with ``backend`` and
    :func:`certify` the answer at the backend's tolerance; a failed or uncertified
    solve of a warm-starting backend is retried once from a cold start (``reset()``):
    an active set or iterate left by another problem is what most often leads a
    backend astray, and a fresh allocator must answer as a warm one does; a backend
    with a more robust mode retries in it (``solve_again``: DAQP's proximal
    iterations). ``x`` comes
    back in the problem's units (times ``qp.x_scale``; multipliers stay in the
    normalised ones)."""
    result = certify(qp, backend.solve(qp), backend.tolerance)
    again = getattr(backend, "solve_again", None)
    if result.status is not Status.OPTIMAL and (backend.warm_starts or again):
        backend.reset()
        result = certify(qp, (again or backend.solve)(qp), backend.tolerance)
        if result.status is not Status.OPTIMAL:
            backend.reset()
    if result.status is Status.OPTIMAL:
        return BackendResult(result.x * qp.x_scale, result.status, "", result.y, result.z)
    return result
