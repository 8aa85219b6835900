"""The exact friction cone on a backend without cones: polyhedral refinement.

The QP is solved over the friction pyramid, which contains the exact cone; for each foot
whose answer leaves the cone, the cone's tangent plane at the violation -- the linear
row t . f_t <= mu f_n, t the unit direction of the answer's tangential force, valid for
the whole cone -- is added, and the QP solved again, warm-started (the rows are written
into spare rows of one QP of fixed shape, so an active-set backend keeps its workspace
and active set). Every polyhedron stays outside the cone, so an answer that satisfies
the cone to the backend's tolerance is the cone's optimum. Each round's answer is
certified (:func:`~.base.solve_certified`) as any QP's; after :data:`ROUNDS` rounds of
cuts without reaching the cone, MAX_ITER with the worst foot named.
"""

from __future__ import annotations

import numpy as np

from footforce.allocation.result import Status
from footforce.allocation.solvers.base import (QP, Backend, BackendResult, certify,
                                               row_norms, solve_certified)

#: rounds of tangent planes (at most one per foot per round) before MAX_ITER
ROUNDS = 8
#: largest excess over a cone (normalised) from which the active set is polished
POLISH_FROM = 1e-2
#: Newton steps of the polish (at most)
NEWTON_STEPS = 5
#: KKT residual (normalised) at which the polish's Newton iteration has settled
SETTLED = 1e-12


class ConeRefinement:
    """Solves polyhedral QPs under exact cones with one ``backend``; keeps one QP with
    ``ROUNDS x n`` spare rows per shape of QP (reused: a backend must not keep it)."""

    def __init__(self, backend: Backend) -> None:
        self.backend = backend
        self._extended: dict[tuple, QP] = {}

    def solve(self, qp: QP, cones: np.ndarray) -> BackendResult:
        """Minimise ``qp`` (normalised, its friction rows the pyramid) subject also to
        ``cones`` (n, 3, m): ||(S_i x)[1:]|| <= (S_i x)[0], each S_i divided by its
        largest entry. x comes back in the problem's units, as from
        :func:`~.base.solve_certified`."""
        n, k = len(cones), len(qp.A)
        extended = self._extend(qp, n)
        tolerance, used = self.backend.tolerance, k
        feet, norms = [], []  # per cut row: its foot, what it was divided by
        for round_ in range(ROUNDS + 1):
            result = solve_certified(self.backend, extended)
            if result.status is not Status.OPTIMAL:
                return result
            x = result.x / qp.x_scale
            s = cones @ x  # (n, 3): (mu f_n, f_t1, f_t2), normalised
            radius = np.hypot(s[:, 1], s[:, 2])
            excess = radius - s[:, 0]
            over = np.flatnonzero(excess > tolerance)
            if round_ and excess.max() <= POLISH_FROM:  # the exact optimum, this active set
                polished = _polish(qp, cones, x, result.y, k, np.array(feet),
                                   np.array(norms), tolerance)
                if polished is not None:
                    return polished
            if not len(over):
                return result
            if round_ == ROUNDS:
                break
            S, d = cones[over], s[over, 1:] / radius[over, None]
            cuts = d[:, 0, None] * S[:, 1] + d[:, 1, None] * S[:, 2] - S[:, 0]
            rows = slice(used, used + len(over))
            cut_norms = row_norms(cuts)
            extended.A[rows] = cuts / cut_norms[:, None]
            extended.u[rows] = 0.0
            used += len(over)
            feet.extend(over)
            norms.extend(cut_norms)
        worst = int(excess.argmax())
        return BackendResult(None, Status.MAX_ITER, (
            f"{self.backend.name}: the exact cone not reached in {ROUNDS} rounds of tangent "
            f"planes: foot {worst} leaves it by {excess[worst]:.1e} (tolerance "
            f"{tolerance:.1e}, relative to the QP's scale)"))

    def _extend(self, qp: QP, n: int) -> QP:
        """``qp`` with ROUNDS x n spare rows (zero, unbounded) after its own."""
        k, m = qp.A.shape
        key = (m, k, qp.n_eq)
        extended = self._extended.get(key)
        spare = ROUNDS * n
        if extended is None:
            extended = self._extended[key] = QP(
                P=qp.P, q=qp.q, A=np.vstack((qp.A, np.zeros((spare, m)))),
                l=np.r_[qp.l, np.full(spare, -np.inf)], u=np.r_[qp.u, np.full(spare, np.inf)],
                n_eq=qp.n_eq)
        else:
            extended.stacked[:m + k] = qp.stacked[:-1]
            extended.stacked[m + k:-1] = 0.0
            extended.q[:] = qp.q
            extended.bounds[:, :k] = qp.bounds
            extended.u[k:] = np.inf
        extended.fixed_objective, extended.wrench_gap = qp.fixed_objective, qp.wrench_gap
        extended.x_scale = qp.x_scale
        return extended


def _polish(qp: QP, cones: np.ndarray, x: np.ndarray, y: np.ndarray, k: int,
            feet: np.ndarray, norms: np.ndarray, tolerance: float) -> BackendResult | None:
    """The optimum under the exact cones by Newton's method on the KKT equations of the
    active set of the polyhedral answer ``x`` (multipliers ``y`` over ``qp``'s k rows
    and the cut rows of ``feet``, divided by ``norms``): the rows with y != 0 held as
    equalities, the cones of the feet with an active cut at their boundary, with
    multiplier lam_i >= 0 on g_i(x) = ||T_i x|| - N_i x = 0 (S_i = (N_i; T_i)). The
    answer, certified against ``qp`` with the cones (:func:`~.base.certify`: z_i =
    lam_i (1, -d_i), d_i the unit tangential direction), or None if it fails (the
    refinement goes on).

    The unknowns v = (x, y_a, lam) in one vector: g_i's Hessian H_i has x in its null
    space (g_i is homogeneous of degree 1) and its gradient G_i has G_i x = g_i(x), so
    the KKT residual is K v + (q, -b_a, 0) with K the Newton matrix itself. Newton stops
    where that residual is below :data:`SETTLED` and gives up as soon as the active set
    shows wrong (a multiplier of a held inequality or a cone changes sign, or a step
    grows: no quadratic convergence), so a wrong guess costs one step, not
    :data:`NEWTON_STEPS`."""
    cut_y = y[k:k + len(feet)]
    active = cut_y > 0.0
    if not active.any():
        return None
    weights = np.bincount(feet[active], cut_y[active] / norms[active], minlength=len(cones))
    on_cone = np.flatnonzero(weights > 0.0)
    held = y[:k] != 0.0
    held[:qp.n_eq] = True
    A_a, y_a = qp.A[held], y[:k][held]
    m, a, c = len(x), len(y_a), len(on_cone)
    sign = np.sign(y_a)
    sign[:qp.n_eq] = 0.0  # equality rows: any sign
    N, T = cones[on_cone, 0], cones[on_cone, 1:]  # (c, m), (c, 2, m)
    TtT = (T.transpose(0, 2, 1) @ T).reshape(c, m * m)
    K = np.zeros((m + a + c,) * 2)
    K[:m, m:m + a], K[m:m + a, :m] = A_a.T, A_a
    constant = np.concatenate((qp.q, -np.where(y_a > 0.0, qp.u[held], qp.l[held]), np.zeros(c)))
    v = np.concatenate((x, y_a, weights[on_cone]))
    x, y_a, lam = v[:m], v[m:m + a], v[m + a:]  # views
    previous = np.inf
    for _ in range(NEWTON_STEPS + 1):
        t = T.dot(x)
        r = np.hypot(t[:, 0], t[:, 1])
        if not (r > 0.0).all():
            return None
        Td = (t[:, None, :] @ T)[:, 0] / r[:, None]  # T_i^T d_i
        G = Td - N  # the cones' gradients
        w = lam / r
        K[:m, :m] = qp.P + (w @ TtT).reshape(m, m) - (Td.T * w) @ Td
        K[:m, m + a:], K[m + a:, :m] = G.T, G
        residual = K.dot(v) + constant
        if np.abs(residual).max() <= SETTLED:
            break
        try:
            step = np.linalg.solve(K, residual)
        except np.linalg.LinAlgError:
            return None
        size = np.abs(step).max()
        v -= step
        if not size < previous or (lam < 0.0).any() or (sign * y_a < 0.0).any():
            return None
        previous = size
    else:
        return None
    y_full = np.zeros(k)
    y_full[held] = y_a
    z = np.zeros((len(cones), 3))
    z[on_cone, 0] = lam
    z[on_cone, 1:] = -lam[:, None] * t / r[:, None]
    qp.soc = cones
    try:
        result = certify(qp, BackendResult(x, Status.OPTIMAL, "", y_full, z), tolerance)
    finally:
        qp.soc = None
    if result.status is not Status.OPTIMAL:
        return None
    return BackendResult(x * qp.x_scale, Status.OPTIMAL, "", y_full, z)
