"""Admissibility: do forces that meet the equilibrium also keep the problem's constraints?

The one grade of allocators whose answer is not already checked against the constraints
(the closed forms, which ignore them): normal forces F . n within each foot's [fz_min,
fz_max], tangential forces within the friction model (when the problem has mu; the
problem's ``cone``, the exact cone where it has none), both in each foot's contact frame
(the problem's normals), full joint torques within the torque limits (when it has
them), each to ``ADMISSIBLE_RTOL`` x ``problem.scale`` --
the tolerance of :meth:`~footforce.allocation.result.Allocation.is_feasible`. An OPTIMAL
answer that fails becomes INADMISSIBLE, with the worst violation and its foot as reason.
The QP and LP allocators check their answer against their own rows (the same
constraints, at the backend's tolerance) and never return a failing one as OPTIMAL.

One instant and a whole batch go through the same vectorised grade, so their statuses
agree.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from footforce.allocation.batch import BatchProblem, all_stance
from footforce.allocation.constraints import check_cone, contact_components, edge_mu
from footforce.allocation.problem import AllocationProblem

#: a violation above this times max(1, ||W||_inf) makes forces inadmissible
ADMISSIBLE_RTOL = 1e-6

# the violation kinds, in the order of the grade's excess list
_FZ_LOW, _FZ_HIGH, _FRICTION, _TORQUE = 0, 1, 2, 3


def violation(problem: AllocationProblem, forces: np.ndarray, cone: str | None = None) -> str:
    """"" if forces (n, 3) [N] are admissible for ``problem``, else the reason: the worst
    violation, naming the foot (its index in ``problem.feet``). ``cone``: the friction
    model graded ("cone", "pyramid" or "inner-pyramid"); None: the problem's, or the
    exact cone where it has none."""
    cone = check_cone(cone or problem.cone or "cone")
    rows = _grade(problem, forces[None], all_stance(problem.n_feet), np.array([problem.scale]),
                  cone)
    return _describe(problem, cone, *rows[0]) if rows else ""


def violations(batch: BatchProblem, forces: np.ndarray, cone: str | None = None,
               scale: np.ndarray | None = None) -> dict[int, str]:
    """{instant: reason} for the instants of ``batch`` whose forces (N, L, 3) [N] are not
    admissible, as :func:`violation` (feet named by leg index). ``scale``: the instants'
    max(1, ||W||_inf) (N,) where the caller has them already."""
    cone = check_cone(cone or batch.cone or "cone")
    if scale is None:
        scale = np.maximum(1.0, np.abs(batch.wrench).max(axis=-1))
    rows = _grade(batch, forces, batch.stance, scale, cone)
    return {row[0]: _describe(batch, cone, *row) for row in rows}


def _grade(problem, forces: np.ndarray, stance: np.ndarray, scale: np.ndarray,
           cone: str) -> list[tuple]:
    """Rows (k, kind, leg, joint, count, n, excess, mu, low, high, f1, f2, fn) for the
    instants k of forces (N, L, 3) [N] whose worst violation over their n stance legs,
    ``excess`` [N or N m], is above ``ADMISSIBLE_RTOL`` x ``scale`` (N,), max(1,
    ||W_k||_inf): its kind, leg, joint, the leg's mu, its normal-force bounds [N] (fz_min,
    fz_max: scalars or per leg) and contact components (F . t1, F . t2, F . n), and how
    many legs are above the tolerance. ``problem``: an AllocationProblem (forces with a leading axis of one
    instant) or a BatchProblem."""
    local = contact_components(problem, forces)
    fz = local[..., 2]
    excess = [problem.fz_min - fz, fz - problem.fz_max]  # by kind, each (N, L)
    mu = np.nan if problem.mu is None else problem.mu  # one, or per leg (broadcast on use)
    if problem.mu is not None:
        tangential = (np.hypot(local[..., 0], local[..., 1]) if cone == "cone" else
                      np.maximum(np.abs(local[..., 0]), np.abs(local[..., 1])))
        excess.append(tangential - edge_mu(mu, cone) * fz)
    if problem.torque_limits is not None:
        over = (np.abs(problem.joint_torques(forces.reshape(problem.free_torques.shape)))
                - problem.torque_limits).reshape(forces.shape)
        excess += [np.full(fz.shape, -math.inf)] * (_TORQUE - len(excess)) + [over.max(axis=-1)]
    worst = np.where(stance, functools.reduce(np.maximum, excess), -math.inf)  # (N, L)
    tolerance = ADMISSIBLE_RTOL * scale
    count = (worst > tolerance[:, None]).sum(axis=-1)
    bad = np.flatnonzero(count)
    if not len(bad):
        return []
    leg = worst[bad].argmax(axis=-1)
    cells = (bad, leg)
    kind = np.argmax([e[cells] for e in excess], axis=0)
    joint = over[cells].argmax(axis=-1) if problem.torque_limits is not None else 0 * leg
    def at_cells(value):  # a scalar or per-leg value at the rows' legs
        return np.broadcast_to(value, fz.shape)[cells].tolist()

    return [(k, kind_, leg_, joint_, count_, n, excess_, mu_, low, high, *force) for
            k, kind_, leg_, joint_, count_, n, excess_, mu_, low, high, force in zip(
                bad.tolist(), kind.tolist(), leg.tolist(), joint.tolist(),
                count[bad].tolist(), stance[bad].sum(axis=-1).tolist(),
                worst[cells].tolist(), at_cells(mu), at_cells(problem.fz_min),
                at_cells(problem.fz_max), local[cells].tolist())]


def _describe(problem, cone, k, kind, leg, joint, count, n, excess, mu, low, high,
              f1, f2, fn) -> str:
    """The reason of a grade's row: the worst violation ``excess``, of ``kind`` at
    ``leg`` and ``joint`` by the force of contact components (f1, f2, fn) [N] (fx, fy, fz
    with the default normals; F . t1, F . t2, F . n with the problem's), the leg's mu
    and normal-force bounds ``low``, ``high`` [N], and how many of the n feet break a
    constraint."""
    x, y, z = ("fx", "fy", "fz") if problem.normals is None else ("F.t1", "F.t2", "F.n")
    if kind == _FZ_LOW:
        what = (f"{z} = {fn:.4g} N on foot {leg} is below fz_min = {low:g} N"
                + (" (the foot pulls on the ground)" if fn < 0 else ""))
    elif kind == _FZ_HIGH:
        what = f"{z} = {fn:.4g} N on foot {leg} is above fz_max = {high:g} N"
    elif kind == _FRICTION and cone == "cone":
        what = (f"||({x}, {y})|| = {math.hypot(f1, f2):.4g} N on foot {leg} is above mu {z} = "
                f"{mu * fn:.4g} N (friction cone, mu = {mu:g})")
    elif kind == _FRICTION:
        mu = edge_mu(mu, cone)
        axis, value = (x, f1) if abs(f1) >= abs(f2) else (y, f2)
        what = (f"|{axis}| = {abs(value):.4g} N on foot {leg} is above mu {z} = {mu * fn:.4g} N "
                f"(friction {cone}, edge mu = {mu:.4g})")
    else:
        limit = float(problem.torque_limits[leg, joint])
        what = (f"|tau_{joint + 1}| = {limit + excess:.4g} N m on foot {leg} is beyond its "
                f"limit {limit:g} N m")
    return f"{what}; {count} of {n} feet break a constraint"
