"""The trunk's motion over one periodic gait cycle, planned against the whole robot's
floating-base (centroidal) dynamics so that the stance feet can make the wrench it needs.

A function of arrays (docs/planning.md, "Centroidal plan"): the samples, the contact
schedule, the footholds in the world, the robot's mass, and a callable that evaluates the
robot's exact dynamics along a trunk path (the contact wrench its motion needs, its centre
of mass and composite inertia; :mod:`footforce.dynamics.planned_walk` gives one through
Pinocchio). :func:`plan_trunk` solves a short sequence of QPs, each the problem linearised
about the previous path, the exact dynamics' gap to the linear model held fixed, until the
path stops changing: at the fixed point the plan meets the exact dynamics.

The trunk's path is a C2 cubic spline through the samples (its acceleration linear between
them), periodic but for the cycle's advance; its orientation is ZYX Euler angles
e = (roll, pitch, yaw), R = Rz(yaw) Ry(pitch) Rx(roll), world from body.

A schedule finer than :data:`PLAN_MAX_SAMPLES` (``simulate`` plans at its 1 ms control
period) is planned on its :func:`knots`, every m-th sample, and the plan's spline evaluated
at every sample (:func:`spline_path`): between the knots the stance forces are not planned.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Callable, NamedTuple

import numpy as np
import scipy.sparse as sp

from footforce.errors import ConfigError

#: the world's up axis
UP = np.array([0.0, 0.0, 1.0])
#: the friction polygon: an octagon inside the cone of radius mu (so inside every friction
#: pyramid of that mu, however its edges turn about the normal), four directions in the plane
OCTAGON = np.array([[np.cos(a), np.sin(a), 0.0] for a in np.arange(4) * np.pi / 4])
INRADIUS = np.cos(np.pi / 8)
#: the forces' regularisation, per (|F| / (m g))^2 and sample: picks one force split
#: among the many that make a wrench, too small to move the trunk's path
FORCE_REGULARISATION = 1e-6
#: the exact penalty on the dynamics' slack, per |slack| / (m g) and sample: a plan
#: with slack left has instants no admissible force can carry
SLACK_PENALTY = 1e5
#: slack above this share of m g (N, or N m per m of leg) marks an instant infeasible
SLACK_TOLERANCE = 1e-6
#: the most samples (knots) per cycle the QPs solve for, ``[plan] max_samples``'s default: a
#: finer schedule is planned on every m-th sample (:func:`knots`). Above every derived
#: gait's samples (750 at most in docs/planning.md), below the 2600 of HyQ's 1 ms wave walk
#: (48 s to plan on every sample, 3.8 s on its 520 knots: docs/planning.md, "Fine schedules")
PLAN_MAX_SAMPLES = 1000
#: the linearisations have converged when the exact wrench at the new path is within this
#: share of m g of the forces' wrench there (or the path moved less than the tolerance)
GAP_TOLERANCE = 1e-8


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x, (..., 3, 3): skew(a) @ b = a x b."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def rotation(angles: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), world from body, (..., 3, 3) for (..., 3) [rad]."""
    (cr, cp, cy), (sr, sp_, sy) = np.moveaxis(np.cos(angles), -1, 0), np.moveaxis(np.sin(angles), -1, 0)
    return np.stack([
        np.stack([cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr], -1),
        np.stack([sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr], -1),
        np.stack([-sp_, cp * sr, cp * cr], -1),
    ], -2)


def rate_matrix(angles: np.ndarray) -> np.ndarray:
    """E(e), (..., 3, 3): the world angular velocity w = E(e) e' of ZYX Euler angles."""
    _, p, y = np.moveaxis(angles, -1, 0)
    cp, sp_, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    zero, one = np.zeros_like(p), np.ones_like(p)
    return np.stack([np.stack([cy * cp, -sy, zero], -1), np.stack([sy * cp, cy, zero], -1),
                     np.stack([-sp_, zero, one], -1)], -2)


def angular_motion(angles, rates, accelerations) -> tuple[np.ndarray, np.ndarray]:
    """World angular velocity w = E e' [rad/s] and acceleration w' = E e'' + E' e' [rad/s^2]."""
    _, p, y = np.moveaxis(angles, -1, 0)
    _, pd, yd = np.moveaxis(rates, -1, 0)
    cp, sp_, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    zero = np.zeros_like(p)
    E = rate_matrix(angles)
    E_dot = np.stack([np.stack([-sy * yd * cp - cy * sp_ * pd, -cy * yd, zero], -1),
                      np.stack([cy * yd * cp - sy * sp_ * pd, -sy * yd, zero], -1),
                      np.stack([-cp * pd, zero, zero], -1)], -2)
    w = np.einsum("...ij,...j->...i", E, rates)
    return w, np.einsum("...ij,...j->...i", E, accelerations) + np.einsum("...ij,...j->...i", E_dot, rates)


@dataclass(frozen=True, eq=False)
class TrunkPath:
    """The trunk (body origin) at N samples ``t``, world frame: ``position``, ``velocity``,
    ``acceleration`` (N, 3) [m, m/s, m/s^2]; ZYX Euler ``angles``, ``angle_rates``,
    ``angle_accelerations`` (N, 3) [rad, rad/s, rad/s^2]."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    angles: np.ndarray
    angle_rates: np.ndarray
    angle_accelerations: np.ndarray

    @classmethod
    def level(cls, t: np.ndarray, height: float, speed: float) -> "TrunkPath":
        """Level, at ``height`` [m], moving at ``speed`` [m/s] along x from x = 0 at t = 0."""
        n = len(t)
        position = np.zeros((n, 3))
        position[:, 0], position[:, 2] = speed * t, height
        zero = np.zeros((n, 3))
        return cls(t, position, np.tile([speed, 0.0, 0.0], (n, 1)), zero, zero, zero, zero)

    @cached_property
    def orientation(self) -> np.ndarray:
        """R world from body, (N, 3, 3)."""
        return rotation(self.angles)

    @cached_property
    def _angular(self) -> tuple[np.ndarray, np.ndarray]:
        return angular_motion(self.angles, self.angle_rates, self.angle_accelerations)

    @property
    def angular_velocity(self) -> np.ndarray:
        """w, world frame, (N, 3) [rad/s]."""
        return self._angular[0]

    @property
    def angular_acceleration(self) -> np.ndarray:
        """w', world frame, (N, 3) [rad/s^2]."""
        return self._angular[1]

    def drift(self, cycle_time: float) -> np.ndarray:
        """How far the trunk advances in one cycle, (3,) [m]: the mean velocity times T."""
        return self.velocity.mean(axis=0) * cycle_time


class Dynamics(NamedTuple):
    """The robot's exact dynamics along a :class:`TrunkPath`, world frame, per sample, the
    stance feet held where they are: ``wrench`` (N, 6) the contact wrench the motion needs
    (force [N], moment about the body origin [N m]); ``inertia`` (N, 6, 6) its derivative
    by the trunk's acceleration (p'', w') [kg, kg m, kg m^2] (for a rigid robot its spatial
    inertia about the body origin; with legs, the legs' joints moving to keep the feet
    still); ``com_jacobian`` (N, 3, 6) the centre of mass's derivative by the trunk's
    position and rotation (p, theta) [-, m]."""

    wrench: np.ndarray
    inertia: np.ndarray
    com_jacobian: np.ndarray


#: ``[plan] method``: today's level trunk, or the trunk planned here
PLAN_METHODS = ("level", "centroidal")


@dataclass(frozen=True)
class PlanSettings:
    """How the trunk is planned (config ``[plan]``): ``method`` one of :data:`PLAN_METHODS`;
    for ``"centroidal"``, ``mu`` the friction the feet may use [-]; ``fz_min`` / ``fz_max``
    each stance foot's vertical force bounds [N]; weights of the squared deviations from the
    nominal path, per sample: ``position_weight`` [1/m^2], ``orientation_weight``
    [1/rad^2], ``acceleration_weight`` [s^4/m^2], ``angular_acceleration_weight``
    [s^4/rad^2]; ``solver`` a qpsolvers backend; the linearisations stop when the path moves
    less than ``tolerance`` [m, rad], or after ``max_iterations``; a schedule of more than
    ``max_samples`` samples per cycle is planned on its :func:`knots`."""

    method: str = "centroidal"
    mu: float = 0.5
    fz_min: float = 0.0
    fz_max: float = np.inf
    position_weight: float = 1e4
    orientation_weight: float = 1e3
    acceleration_weight: float = 1.0
    angular_acceleration_weight: float = 0.1
    solver: str = "clarabel"
    max_iterations: int = 60
    tolerance: float = 1e-9
    max_samples: int = PLAN_MAX_SAMPLES

    def __post_init__(self):
        if self.method not in PLAN_METHODS:
            raise ConfigError(f"plan.method = {self.method!r} is not one of {list(PLAN_METHODS)}")
        if not self.mu > 0:
            raise ConfigError(f"plan.mu must be > 0, got {self.mu}")
        if not 0 <= self.fz_min < self.fz_max:
            raise ConfigError(f"plan.fz_min and plan.fz_max must satisfy 0 <= fz_min < fz_max, got "
                              f"{self.fz_min} and {self.fz_max} N")
        if not (self.max_samples >= 1 and float(self.max_samples).is_integer()):
            raise ConfigError(f"plan.max_samples must be a whole number >= 1, got {self.max_samples}")
        for key in ("position_weight", "orientation_weight", "acceleration_weight", "angular_acceleration_weight"):
            if not getattr(self, key) >= 0:
                raise ConfigError(f"plan.{key} must be >= 0, got {getattr(self, key)}")


@dataclass(frozen=True, eq=False)
class TrunkPlan:
    """What :func:`plan_trunk` found: ``path`` the trunk at N samples; ``knots`` (K,) the
    samples of ``path`` the QP solved for (all of them, K = N, but for a schedule of more
    than ``max_samples``, :func:`knots`); ``forces`` (K, 4, 3) world-frame stance forces at
    the knots that make the linearised wrench (zero for swing feet) [N]; ``status``
    ``"optimal"``, ``"infeasible"`` (``infeasible`` lists the samples no admissible force
    can carry, ``reason`` says why) or ``"not-converged"``; ``iterations``; ``residual``
    max |wrench - contact wrench of ``forces`` - slack| over the knots at the last path
    [N, N m]."""

    path: TrunkPath
    knots: np.ndarray
    forces: np.ndarray
    status: str
    iterations: int
    residual: float
    infeasible: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    reason: str = ""


def contact_wrench(forces: np.ndarray, footholds: np.ndarray, position: np.ndarray) -> np.ndarray:
    """The wrench (N, 6) of world forces (N, 4, 3) at world feet (N, 4, 3) about ``position``
    (N, 3): their sum and their moment [N, N m]."""
    return np.concatenate([forces.sum(axis=1), np.cross(footholds - position[:, None], forces).sum(axis=1)], axis=1)


def knots(stance: np.ndarray, limit: int = PLAN_MAX_SAMPLES) -> np.ndarray:
    """The samples (K,) of a cycle's N (``stance`` (N, 4) bool) the trunk plan solves for:
    every m-th, m the smallest divisor of N that leaves at most ``limit`` knots and puts
    every contact switch between two cells of m samples, so that every sample has the
    contacts of its cell's knot (the middle sample of the cell). Where no m leaves ``limit``
    knots, the largest such m (every sample where only m = 1 keeps the switches); every
    sample where N <= ``limit``."""
    n = len(stance)
    switches = np.flatnonzero((stance != np.roll(stance, 1, axis=0)).any(axis=1))  # between s - 1 and s
    common = int(np.gcd.reduce(np.append(switches - switches[0], n))) if len(switches) else n
    strides = [m for m in range(1, common + 1) if common % m == 0]
    m = next((m for m in strides if n // m <= limit), strides[-1])
    first = (int(switches[0]) if len(switches) else 0) + (m - 1) // 2
    return first % m + m * np.arange(n // m)


def spline_path(knots: TrunkPath, cycle_time: float, advance: np.ndarray, t: np.ndarray) -> TrunkPath:
    """The trunk at times ``t`` [s] on the spline the planner puts through ``knots`` (equally
    spaced over the cycle of ``cycle_time`` [s]): per interval the cubic from its first
    knot's value, rate and acceleration, the acceleration linear to the next knot's,
    periodic but for the cycle's ``advance`` (3,) [m] of the position. At a knot's own time
    it is that knot."""
    n = len(knots.t)
    h = cycle_time / n
    wraps = np.floor((t - knots.t[0]) / cycle_time)  # whole cycles before the first knot's
    local = t - wraps * cycle_time
    j = np.searchsorted(knots.t, local, side="right") - 1
    s = (local - knots.t[j])[:, None]
    j1 = (j + 1) % n

    def cubic(x, xd, xdd):
        jerk = (xdd[j1] - xdd[j]) / h
        return (x[j] + s * xd[j] + s ** 2 / 2 * xdd[j] + s ** 3 / 6 * jerk, xd[j] + s * xdd[j] + s ** 2 / 2 * jerk,
                xdd[j] + s * jerk)

    p, pd, pdd = cubic(knots.position, knots.velocity, knots.acceleration)
    return TrunkPath(t, p + wraps[:, None] * advance, pd, pdd, *cubic(knots.angles, knots.angle_rates,
                                                                       knots.angle_accelerations))


# state layout per sample: p, p', p'', e, e', e''
P, PD, PDD, E, ED, EDD = (slice(3 * i, 3 * i + 3) for i in range(6))
STATE = 18


def _collocation(n: int, dt: float, drift: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Rows A x = b making p (and e) a periodic C2 cubic spline through the samples:
    x_{k+1} = x_k + dt x'_k + dt^2/6 (2 x''_k + x''_{k+1}), x'_{k+1} = x'_k + dt/2 (x''_k + x''_{k+1})."""
    rows, cols, vals, b = [], [], [], []
    r = 0
    for k in range(n):
        k1 = (k + 1) % n
        for x, xd, xdd, moves in ((P, PD, PDD, True), (E, ED, EDD, False)):
            for axis in range(3):
                xi = lambda s, kk: STATE * kk + s.start + axis  # noqa: E731
                rows += [r] * 5
                cols += [xi(x, k1), xi(x, k), xi(xd, k), xi(xdd, k), xi(xdd, k1)]
                vals += [1.0, -1.0, -dt, -dt ** 2 / 3, -dt ** 2 / 6]
                b.append(-drift[axis] if (moves and k1 == 0) else 0.0)  # x_N = x_0 + drift
                rows += [r + 1] * 4
                cols += [xi(xd, k1), xi(xd, k), xi(xdd, k), xi(xdd, k1)]
                vals += [1.0, -1.0, -dt / 2, -dt / 2]
                b.append(0.0)
                r += 2
    return sp.csr_matrix((vals, (rows, cols)), shape=(r, STATE * n)), np.array(b)


def plan_trunk(nominal: TrunkPath, cycle_time: float, stance: np.ndarray, footholds: np.ndarray, mass: float,
               gravity: float, dynamics: Callable[[TrunkPath], Dynamics], settings: PlanSettings = PlanSettings()
               ) -> TrunkPlan:
    """The periodic trunk path nearest ``nominal`` (weighted, :class:`PlanSettings`) whose
    exact ``dynamics`` the stance feet (``stance`` (N, 4) bool, at world ``footholds``
    (N, 4, 3) [m]) can supply with forces inside the friction octagon of ``settings.mu`` and
    within the fz bounds; ``mass`` [kg] and ``gravity`` [m/s^2] scale the cost and the
    slack. docs/planning.md gives the QP. Where one linearisation has no solution, the
    dynamics get a slack with an exact penalty from then on: slack left at the fixed point
    marks the instants no admissible force can carry (status ``"infeasible"``)."""
    import qpsolvers

    if settings.solver not in qpsolvers.available_solvers:
        raise ConfigError(f"plan.solver = {settings.solver!r} is not an installed qpsolvers backend; installed: "
                          f"{sorted(qpsolvers.available_solvers)}")
    qp = _PlanQP(nominal, cycle_time, stance, footholds, mass, gravity, settings)
    path, exact = nominal, dynamics(nominal)
    forces, slack = np.zeros((len(nominal.t), 4, 3)), np.zeros((len(nominal.t), 6))
    with_slack, converged, iterations, short = False, False, 0, None
    limit = SLACK_TOLERANCE * mass * gravity
    for iterations in range(1, settings.max_iterations + 1):
        x = None if with_slack else qp.solve(path, exact, slack=False)
        if x is None:
            with_slack = True
            x = qp.solve(path, exact, slack=True)
        if x is None:
            raise ConfigError(f"the trunk plan's QP ({settings.solver}) found no solution at linearisation {iterations}, "
                              f"even with slack on the dynamics")
        new, forces, slack = qp.unpack(x, with_slack)
        step = max(np.abs(new.position - path.position).max(), np.abs(new.angles - path.angles).max())
        path, exact = new, dynamics(new)
        residual = float(np.abs(exact.wrench - contact_wrench(forces, footholds, path.position) - slack).max())
        if step < settings.tolerance or residual < GAP_TOLERANCE * mass * gravity:
            converged = True
            break
        # with slack, the same instants short twice running: infeasible there (iterating on
        # would move the trunk to wherever the linear model errs in its favour)
        now = np.flatnonzero(np.abs(slack).max(axis=1) > limit)
        if len(now) and short is not None and np.array_equal(now, short):
            break
        short = now if with_slack else None
    bad = np.flatnonzero(np.abs(slack).max(axis=1) > limit)
    s = settings
    if len(bad):
        status = "infeasible"
        reason = (f"{len(bad)} of {len(path.t)} instants need a wrench no stance forces inside the friction "
                  f"octagon (mu = {s.mu}) with {s.fz_min:g} N <= fz <= {s.fz_max:g} N can make, however the trunk "
                  f"moves: first at t = {path.t[bad[0]]:.4g} s with {int(stance[bad[0]].sum())} feet down, short by "
                  f"{np.abs(slack[bad[0]]).max():.3g} N or N m")
    elif not converged:
        status, reason = "not-converged", f"the trunk path still moved by {step:.3g} after {iterations} linearisations"
    else:
        status, reason = "optimal", ""
    return TrunkPlan(path, np.arange(len(path.t)), forces, status, iterations, residual, bad, reason)


class _PlanQP:
    """The QP of one linearisation (docs/planning.md): its fixed parts built once."""

    def __init__(self, nominal, cycle_time, stance, footholds, mass, gravity, settings: PlanSettings):
        self.nominal, self.footholds, self.mass, self.gravity, self.settings = nominal, footholds, mass, gravity, settings
        n = self.n = len(nominal.t)
        self.contacts = np.argwhere(stance)  # (n_c, 2): sample, leg
        self.n_state, self.n_force = STATE * n, 3 * len(self.contacts)
        self.A_col, self.b_col = _collocation(n, cycle_time / n, nominal.drift(cycle_time))
        weight, s = mass * gravity, settings
        n_var = self.n_state + self.n_force
        diag, target = np.full(n_var, 1e-12), np.zeros(n_var)  # the rates: only through the spline
        for block, w, goal in ((P, s.position_weight, nominal.position), (E, s.orientation_weight, nominal.angles),
                               (PDD, s.acceleration_weight, nominal.acceleration),
                               (EDD, s.angular_acceleration_weight, nominal.angle_accelerations)):
            idx = (STATE * np.arange(n)[:, None] + np.arange(block.start, block.stop)).ravel()
            diag[idx], target[idx] = 2 * w / n, goal.ravel()
        diag[self.n_state:] = 2 * FORCE_REGULARISATION / (n * weight ** 2)
        self.diag, self.linear = diag, -diag * target
        # the friction octagon and the fz bounds, G x <= h
        rows, cols, vals, h = [], [], [], []
        r = 0
        for j in range(len(self.contacts)):
            fx = self.n_state + 3 * j
            for d in OCTAGON:
                for sign in (1.0, -1.0):
                    rows += [r, r, r]
                    cols += [fx, fx + 1, fx + 2]
                    vals += [sign * d[0], sign * d[1], -s.mu * INRADIUS]
                    h.append(0.0)
                    r += 1
            rows.append(r), cols.append(fx + 2), vals.append(-1.0), h.append(-s.fz_min)
            r += 1
            if np.isfinite(s.fz_max):
                rows.append(r), cols.append(fx + 2), vals.append(1.0), h.append(s.fz_max)
                r += 1
        self.G, self.h = sp.csr_matrix((vals, (rows, cols)), shape=(r, n_var)), np.array(h)

    def solve(self, path: TrunkPath, exact: Dynamics, *, slack: bool) -> np.ndarray | None:
        """The QP's solution linearised about ``path``, or None where it has none."""
        import qpsolvers

        n, n_var = self.n, self.n_state + self.n_force
        A_dyn, b_dyn = _dynamics_rows(path, exact, self.contacts, self.footholds, self.mass, self.gravity, n_var,
                                      self.n_state)
        A_col = sp.hstack([self.A_col, sp.csr_matrix((self.A_col.shape[0], self.n_force))])
        P_cost, q, G, h = sp.diags(self.diag), self.linear, self.G, self.h
        if slack:  # A_dyn x + s_plus - s_minus = b, s >= 0, penalised linearly
            n_slack = 12 * n
            eye = sp.identity(6 * n, format="csr")
            A_dyn = sp.hstack([A_dyn, eye, -eye])
            A_col = sp.hstack([A_col, sp.csr_matrix((A_col.shape[0], n_slack))])
            P_cost = sp.diags(np.concatenate([self.diag, np.zeros(n_slack)]))
            q = np.concatenate([q, np.full(n_slack, SLACK_PENALTY / (n * self.mass * self.gravity))])
            G = sp.vstack([sp.hstack([G, sp.csr_matrix((G.shape[0], n_slack))]),
                           sp.hstack([sp.csr_matrix((n_slack, n_var)), -sp.identity(n_slack)])])
            h = np.concatenate([h, np.zeros(n_slack)])
        A = sp.vstack([A_col, A_dyn]).tocsc()
        problem = qpsolvers.Problem(P_cost.tocsc(), q, G.tocsc(), h, A, np.concatenate([self.b_col, b_dyn]))
        with warnings.catch_warnings():  # an infeasible linearisation is an outcome: the slack takes it
            warnings.simplefilter("ignore")
            solution = qpsolvers.solve_problem(problem, solver=self.settings.solver)
        return solution.x if solution.found and solution.x is not None else None

    def unpack(self, x: np.ndarray, slack: bool) -> tuple[TrunkPath, np.ndarray, np.ndarray]:
        """The path, the forces (N, 4, 3) [N] and the dynamics' slack (N, 6) in a solution."""
        n, n_var = self.n, self.n_state + self.n_force
        z = x[: self.n_state].reshape(n, 6, 3)
        forces = np.zeros((n, 4, 3))
        forces[self.contacts[:, 0], self.contacts[:, 1]] = x[self.n_state: n_var].reshape(-1, 3)
        gap = (x[n_var: n_var + 6 * n] - x[n_var + 6 * n:]).reshape(n, 6) if slack else np.zeros((n, 6))
        return TrunkPath(self.nominal.t, *(z[:, i] for i in range(6))), forces, gap


def _dynamics_rows(path: TrunkPath, exact: Dynamics, contacts, footholds, mass, gravity, n_var, force0):
    """The 6 rows per sample of the dynamics linearised about ``path`` (docs/planning.md,
    "Centroidal plan"): the forces' contact wrench, linearised in p, plus ``coef`` times the
    state equals the exact wrench plus ``coef`` times the previous state."""
    n = len(path.t)
    Ebar = rate_matrix(path.angles)
    g_bar = skew(path.acceleration + gravity * UP)
    C = exact.com_jacobian
    coef = np.zeros((n, 6, STATE))  # per sample: 6 rows, the state's 18 columns
    coef[:, :, PDD] = -exact.inertia[:, :, :3]
    coef[:, :, EDD] = -exact.inertia[:, :, 3:] @ Ebar
    coef[:, 3:, P] = skew(exact.wrench[:, :3]) + mass * g_bar @ (C[:, :, :3] - np.eye(3))
    coef[:, 3:, E] = mass * g_bar @ C[:, :, 3:] @ Ebar
    x_bar = np.concatenate([path.position, path.velocity, path.acceleration, path.angles, path.angle_rates,
                            path.angle_accelerations], axis=1)
    # the rows are: contact wrench (linearised about p_bar) + coef x = the exact wrench + coef x_bar
    b = exact.wrench + np.einsum("nij,nj->ni", coef, x_bar)
    rows, cols, vals = [], [], []
    r_idx = (6 * np.arange(n)[:, None, None] + np.arange(6)[None, :, None] + np.zeros((1, 1, STATE), int)).ravel()
    c_idx = (STATE * np.arange(n)[:, None, None] + np.zeros((1, 6, 1), int) + np.arange(STATE)[None, None, :]).ravel()
    keep = coef.ravel() != 0
    rows.append(r_idx[keep]), cols.append(c_idx[keep]), vals.append(coef.ravel()[keep])
    # forces: identity in the force rows, [f - p_bar]x in the moment rows
    j = np.arange(len(contacts))
    k = contacts[:, 0]
    arm = skew(footholds[contacts[:, 0], contacts[:, 1]] - path.position[k])  # (n_c, 3, 3)
    for axis in range(3):
        rows.append(6 * k + axis), cols.append(force0 + 3 * j + axis), vals.append(np.ones(len(j)))
    for row in range(3):
        for axis in range(3):
            rows.append(6 * k + 3 + row), cols.append(force0 + 3 * j + axis), vals.append(arm[:, row, axis])
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(6 * n, n_var))
    return A, b.ravel()
