"""A fuzzer of the allocators: random and adversarial problems, every allocator x backend
x friction model, each answer against cvxpy + Clarabel, in worker subprocesses.

    footforce fuzz --problems 2000 --workers 1 --out fuzz.csv

(``python -m footforce.benchmarks.fuzz ...``, its name in earlier releases, hands its
arguments to the same command.)

A *problem* is one random instant (1-4 feet; collinear, coincident, planar or general
feet; wrenches of 1e-6 to 1e6 N, feasible by construction or random; mu 0.05-1.5 or
none; fz bounds; torque limits; random, near-singular and stretched Jacobians -- legs
exactly singular (a stretched knee: one column a multiple of another) and legs around
the singular test's threshold among them; zero, tiny and huge joint rates). Each is
solved by every combination (:func:`combinations`: hard and soft equilibrium) twice: by
a fresh allocator and by one instance kept across the worker's problems (reused, "warm"),
and by an independent cvxpy + Clarabel formulation in units where the problem is about 1
(hard equilibrium only; ``run(..., references=False)`` skips it).

A problem feasible by construction has a *witness*: the forces its wrench was made
from. It is **robustly feasible** under a friction model (:func:`robustly_feasible`)
where the witness meets every constraint with a relative margin :data:`ROBUST_MARGIN`:
fz_min <= (1 - margin) fz_i and fz_i (1 + margin) <= fz_max, the tangential force
within (1 - margin) of the model's bound, every joint torque within (1 - margin) of its
limit. Such a problem must be solved (OPTIMAL; a soft equilibrium's certified answer
may also be OUT_OF_REACH), whatever the reference says. Each job runs in a worker
process with a per-job timeout: a worker that hangs or crashes is killed, its job
recorded as HANG or CRASH, and a new worker started.

Output: one CSV row per (problem, combination) -- the columns of :data:`COLUMNS` -- and a
summary per allocator/backend/friction model printed and written beside the CSV
(``.summary.csv``): problems, the feasible ones (the reference's optimum) and the robustly
feasible ones (the witness), the solved share of the feasible ones, the unsolved
feasible and unsolved robustly feasible ones, wrong OPTIMALs (the reference finds none,
or the objective worse by more than :data:`GAP_TOL` relative to the optimum, or to
FEAS_TOL^2 of the objective at forces of the problem's size when the optimum is about 0
(forces within FEAS_TOL of that size); or the forces not admissible to :data:`FEAS_TOL`
relative to their size), reused answers unlike fresh ones (another status, or objectives
more than :data:`REUSE_TOL` apart relative to the same unit), the worst optimality gap
and the worst time.
"""

from __future__ import annotations

import csv
import json
import math
import os
import select
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from footforce.allocation import AllocationProblem, Status, available_solvers, get_allocator
from footforce.allocation.solvers import exact_cone_solver
from footforce.errors import FootforceError

#: relative objective gap above which an OPTIMAL answer counts as wrong
GAP_TOL = 1e-3
#: admissibility tolerance of an OPTIMAL answer, relative to the forces' size
FEAS_TOL = 1e-5
#: power weights' floor of qp-power (its default)
EPS = 1e-8
#: relative margin of a witness inside every constraint for a robustly feasible problem
ROBUST_MARGIN = 1e-3
#: a reused allocator's objective may differ from a fresh one's by this, relative
REUSE_TOL = 1e-4
#: the soft equilibrium's spec suffix (the allocator's own defaults otherwise)
SOFT = ":equilibrium=soft"
COLUMNS = ("problem", "allocator", "solver", "cone", "n_feet", "kind", "reference",
           "robust", "status", "warm_status", "objective", "warm_objective", "ref_objective",
           "gap", "warm_gap", "warm_difference", "violation", "time_s", "wrong", "reason")
OBJECTIVES = ("force", "torque", "power", "joule")


def combinations(solvers: list[str] | None = None) -> list[tuple[str, str, str]]:
    """(allocator, solver, cone) triples: the qp-* allocators on every backend under
    both pyramids, the exact cone on the backends with cones (clarabel, qoco),
    min-abs-power under both pyramids; and the soft equilibrium (``qp-*`` + :data:`SOFT`)
    of every objective on every backend under the pyramid, and under the exact cone on
    clarabel and qoco."""
    solvers = solvers or available_solvers()
    cones = [s for s in ("clarabel", "qoco") if s in solvers]
    out = [(f"qp-{o}", s, c) for o in OBJECTIVES
           for s in solvers for c in ("pyramid", "inner-pyramid")]
    out += [(f"qp-{o}", s, "cone") for s in cones for o in OBJECTIVES]
    out += [("min-abs-power", "highs", c) for c in ("pyramid", "inner-pyramid")]
    out += [(f"qp-{o}{SOFT}", s, "pyramid") for o in OBJECTIVES for s in solvers]
    return out + [(f"qp-{o}{SOFT}", s, "cone") for s in cones for o in OBJECTIVES]


def default_combinations() -> list[tuple[str, str, str]]:
    """The default backends' combinations: every qp-* objective on daqp (hard: both
    pyramids; soft: the pyramid) and on the exact cone's default (hard and soft), the
    slice whose robustly feasible problems must all be solved."""
    cone = exact_cone_solver()
    out = [(f"qp-{o}", "daqp", c) for o in OBJECTIVES for c in ("pyramid", "inner-pyramid")]
    out += [(f"qp-{o}", cone, "cone") for o in OBJECTIVES]
    return out + [(f"qp-{o}{SOFT}", s, c) for o in OBJECTIVES
                  for s, c in (("daqp", "pyramid"), (cone, "cone"))]


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


@dataclass
class Draw:
    """One fuzzed problem: the keyword arrays of an AllocationProblem, a word for its
    kind, and the witness (n, 3) [N] its wrench was made from (None for a random
    wrench)."""

    arrays: dict
    kind: str
    witness: np.ndarray | None


def draw(seed: int) -> Draw:
    """The problem of ``seed`` (:class:`Draw`), the same every time."""
    rng = np.random.default_rng(seed)
    n = int(rng.choice([1, 2, 3, 4, 4, 4]))
    geometry = str(rng.choice(["general", "planar", "collinear", "coincident"], p=[.55, .25, .1, .1]))
    feet = rng.uniform(-0.3, 0.3, (n, 3))
    feet[:, 2] = -0.13 if geometry == "planar" else rng.uniform(-0.45, 0.1, n)
    if geometry == "collinear" and n > 1:
        feet = feet[0] + np.outer(np.linspace(0, 1, n), feet[-1] - feet[0])
    if geometry == "coincident" and n > 1:
        feet[1] = feet[0]
    magnitude = 10.0 ** rng.uniform(-6, 6)
    mu = None if rng.random() < 0.15 else float(rng.uniform(0.05, 1.5))
    # forces inside the inner pyramid (feasible for every friction model) when kind is
    # "feasible"; a random wrench otherwise
    fz = magnitude * rng.uniform(0.2, 1.0, n)
    tangential = rng.uniform(-0.7, 0.7, (n, 2)) * (mu or 1.0) * fz[:, None]
    forces = np.column_stack([tangential, fz])
    feasible = rng.random() < 0.7
    C = AllocationProblem(feet, np.zeros(6)).equilibrium_matrix() if n > 1 else None
    wrench = C @ forces.ravel() if n > 1 and feasible else (
        magnitude * rng.normal(size=6) if n > 1 else np.zeros(6))
    arrays = dict(feet=feet, wrench=wrench, mu=mu)
    if rng.random() < 0.25:
        arrays["fz_min"] = float(fz.min() * rng.uniform(0.0, 1.2))
    if rng.random() < 0.25:
        arrays["fz_max"] = float(fz.max() * rng.uniform(0.8, 3.0))
    stretch = 10.0 ** rng.uniform(-3, 1)
    J = rng.normal(scale=0.1, size=(n, 3, 3)) * stretch
    if rng.random() < 0.15:  # near-singular legs
        U, S, Vt = np.linalg.svd(J)
        S[:, -1] = S[:, 0] * 10.0 ** rng.uniform(-9, -3)
        J = U @ (S[..., None] * Vt)
    legs = _singular_legs(np.random.default_rng([seed, 2]), J)
    arrays["jacobians"] = J
    if rng.random() < 0.5:
        arrays["rotations"] = np.array([_rotation(rng) for _ in range(n)])
    rates = str(rng.choice(["zero", "tiny", "normal", "huge"], p=[.2, .2, .5, .1]))
    arrays["joint_rates"] = rng.normal(size=(n, 3)) * {
        "zero": 0.0, "tiny": 1e-6, "normal": 1.0, "huge": 1e3}[rates]
    if rng.random() < 0.3:
        arrays["free_torques"] = rng.normal(size=(n, 3)) * magnitude * stretch * 0.1
    if rng.random() < 0.25:
        rotations = arrays.get("rotations", np.eye(3))  # tau = free - J^T R^T F (eq. 10)
        tau = np.abs(arrays.get("free_torques", 0.0) - np.einsum(
            "nba,ncb,nc->na", J, np.broadcast_to(rotations, J.shape), forces))
        arrays["torque_limits"] = tau * rng.uniform(0.7, 3.0, tau.shape)
    kind = f"{n}ft-{geometry}-{'feasible' if feasible else 'random'}-rates:{rates}{legs}"
    # per-foot fz bounds from a stream of their own, so the draws above (and every seed's
    # problem without them) stay as they were: each foot's bound scales its own fz
    per_foot = np.random.default_rng([seed, 1])
    bounded = [b for b in ("fz_min", "fz_max") if b in arrays]
    if n > 1 and bounded and per_foot.random() < 0.4:
        for bound in bounded:
            low, high = {"fz_min": (0.0, 1.2), "fz_max": (0.8, 3.0)}[bound]
            arrays[bound] = fz * per_foot.uniform(low, high, n)
        kind += "-per-foot-bounds"
    witness = forces if feasible and n > 1 else (np.zeros((n, 3)) if n < 2 else None)
    return Draw(arrays, kind, witness)


def _singular_legs(rng, J: np.ndarray) -> str:
    """Make some legs of ``J`` (n, 3, 3) singular in place, from a stream of their own
    (every other seed's problem stays as it was): in 1 of 8 problems one leg or all are
    stretched (a column an exact multiple of another: det J = 0 up to rounding), in 1 of
    10 one leg's smallest singular value is 1e-13 to 1e-8 of its largest (around the
    singular test's 1e-9); the kind's suffix ("" for neither)."""
    draw = rng.random()
    n = len(J)
    if draw < 0.125:
        legs = range(n) if rng.random() < 0.3 else [int(rng.integers(n))]
        for i in legs:
            a, b = rng.choice(3, size=2, replace=False)
            J[i, :, b] = J[i, :, a] * rng.choice([0.5, 1.0, 2.0])
        return "-stretched"
    if draw < 0.225:
        i = int(rng.integers(n))
        U, S, Vt = np.linalg.svd(J[i])
        S[-1] = S[0] * 10.0 ** rng.uniform(-13, -8)
        J[i] = U @ (S[:, None] * Vt)
        return "-threshold"
    return ""


def robustly_feasible(problem: AllocationProblem, witness: np.ndarray | None,
                      cone: str, margin: float = ROBUST_MARGIN) -> bool:
    """Whether ``witness`` (the forces the wrench was made from; None: none) meets every
    constraint of ``problem`` under the friction model ``cone`` with the relative
    ``margin`` (see the module): then the problem is feasible with room to spare."""
    if witness is None:
        return False
    fz = witness[:, 2]
    ok = (np.broadcast_to(problem.fz_min, fz.shape) <= (1 - margin) * fz).all() and (
        fz * (1 + margin) <= np.broadcast_to(problem.fz_max, fz.shape)).all()
    if problem.mu is not None and len(fz):
        bound = (1 - margin) * np.broadcast_to(problem.mu, fz.shape) * fz
        tangential = witness[:, :2]
        if cone == "cone":
            ok &= bool((np.hypot(tangential[:, 0], tangential[:, 1]) <= bound).all())
        else:
            ok &= bool((np.abs(tangential) <= (bound / math.sqrt(2) if cone == "inner-pyramid"
                                               else bound)[:, None]).all())
    if problem.torque_limits is not None and len(fz):
        ok &= bool((np.abs(problem.joint_torques(witness))
                    <= (1 - margin) * problem.torque_limits).all())
    return bool(ok)


def reference(problem: AllocationProblem, allocator: str, cone: str
              ) -> tuple[float | None, float]:
    """cvxpy + Clarabel's optimal objective [the allocator's units] (None if it finds
    the problem infeasible, NaN if it fails) and the objective's unit: solved with
    forces in units of the problem's force scale s and the objective divided by its
    value at forces of size s."""
    import cvxpy as cp
    n = problem.n_feet
    s = force_scale(problem)
    G = cp.Variable((n, 3))  # F = s G
    cons = [problem.equilibrium_matrix() @ cp.reshape(G, 3 * n, order="C") == problem.wrench / s,
            G[:, 2] >= np.broadcast_to(problem.fz_min, (n,)) / s]  # a scalar or one per foot
    fz_max = np.broadcast_to(problem.fz_max, (n,))
    capped = np.flatnonzero(np.isfinite(fz_max))
    if len(capped):
        cons.append(G[capped, 2] <= fz_max[capped] / s)
    if problem.mu is not None:
        if cone == "cone":
            cons += [cp.norm(G[i, :2]) <= problem.mu * G[i, 2] for i in range(n)]
        else:
            mu = problem.mu / math.sqrt(2) if cone == "inner-pyramid" else problem.mu
            cons += [cp.abs(G[:, 0]) <= mu * G[:, 2], cp.abs(G[:, 1]) <= mu * G[:, 2]]
    B = problem.contact_map()
    c = _torque_unit(problem)
    tau_c = [(B[i] / c) @ G[i] for i in range(n)]  # tau_c / (s c)
    free = problem.free_torques / (s * c)
    if problem.torque_limits is not None:
        cons += [cp.abs(free[i] - tau_c[i]) <= problem.torque_limits[i] / (s * c)
                 for i in range(n)]
    qd = problem.joint_rates
    unit = objective_unit(problem, allocator)
    if allocator == "qp-force":
        cost = cp.sum_squares(G)
    elif allocator == "min-abs-power":
        scale = max(np.abs(qd).max(), 1e-300)
        cost = sum(cp.sum(cp.abs(cp.multiply(qd[i] / scale, free[i] - tau_c[i]))) for i in range(n))
    else:
        w = _joint_weights(problem, allocator)
        offset = free if allocator == "qp-joule" else np.zeros((n, 3))
        wmax = w.max()
        cost = sum(cp.sum_squares(cp.multiply(np.sqrt(w[i] / wmax), offset[i] - tau_c[i]))
                   for i in range(n))
    prob = cp.Problem(cp.Minimize(cost), cons)
    try:
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    except cp.SolverError:
        return math.nan, unit
    if prob.status in ("infeasible", "infeasible_inaccurate"):
        return None, unit
    return (float(prob.value) * unit if prob.status == "optimal" else math.nan), unit


def _torque_unit(problem: AllocationProblem) -> float:
    """The contact map's largest |entry| [m] (at least 1e-300)."""
    return max(float(np.abs(problem.contact_map()).max()), 1e-300)


def _joint_weights(problem: AllocationProblem, allocator: str) -> np.ndarray:
    """The per-joint weights (n, 3) of qp-torque, qp-power or qp-joule's objective."""
    n = problem.n_feet
    if allocator == "qp-power":
        return problem.joint_rates ** 2 + EPS
    if allocator == "qp-joule" and problem.joule_weights is not None:
        return np.broadcast_to(problem.joule_weights, (n, 3))
    return np.ones((n, 3))


def objective_unit(problem: AllocationProblem, allocator: str) -> float:
    """The allocator's objective at forces of the problem's size (:func:`force_scale`)
    [its units]: what gaps and reused-vs-fresh differences near a zero optimum are
    relative to."""
    s = force_scale(problem)
    if allocator == "qp-force":
        return s * s
    c = _torque_unit(problem)
    if allocator == "min-abs-power":
        return s * c * max(float(np.abs(problem.joint_rates).max()), 1e-300)
    return (s * c) ** 2 * float(_joint_weights(problem, allocator).max())


def objective_value(allocation, allocator: str) -> float:
    """The allocator's objective of its forces."""
    if allocator == "min-abs-power":
        return allocation.stance_power()
    p = allocation.problem
    if allocator == "qp-force":
        return float((allocation.forces ** 2).sum())
    tau_c = allocation.contact_torques
    if allocator == "qp-torque":
        return float((tau_c ** 2).sum())
    if allocator == "qp-power":
        return float(((p.joint_rates ** 2 + EPS) * tau_c ** 2).sum())
    w = 1.0 if p.joule_weights is None else p.joule_weights
    return float((w * allocation.joint_torques() ** 2).sum())


def force_scale(problem: AllocationProblem) -> float:
    """The problem's force scale [N]: the largest of |W|_inf, fz_min and the force
    |free torques| / |J| that the Joule loss pulls towards (1 if all are 0)."""
    s = max(float(np.abs(problem.wrench).max()), float(np.max(problem.fz_min)),
            float(np.abs(problem.free_torques).max() / max(np.abs(problem.jacobians).max(), 1e-300)))
    return s if 0 < s < math.inf else 1.0


def violation(allocation, cone: str) -> float:
    """The forces' worst constraint violation relative to their size or, if larger,
    the problem's force scale."""
    size = max(float(np.abs(allocation.forces).max()), force_scale(allocation.problem))
    worst = max(allocation.wrench_residual(), allocation.friction_violation(cone=cone),
                allocation.unilateral_violation())
    if allocation.problem.torque_limits is not None:
        tau = np.abs(allocation.joint_torques()).max()
        worst = max(worst, allocation.torque_violation() / max(tau, 1e-300) * size)
    return worst / size


class _Worker:
    """The worker side: solves jobs (problem seeds) read from stdin, one JSON line each
    answer; its reused allocators live as long as the process. ``references``: whether
    to solve cvxpy's reference of each problem."""

    def __init__(self, combos, references: bool = True):
        self.combos = [tuple(c) for c in combos]
        self.references = references
        self.warm = {}

    def allocate(self, spec, problem, warm):
        name, solver, cone = spec
        options = {"cone": cone} if name == "min-abs-power" else {"solver": solver, "cone": cone}
        allocator = self.warm.get(spec) if warm else None
        if allocator is None:
            allocator = get_allocator(name, **options)
            if warm:
                self.warm[spec] = allocator
        return allocator.allocate(problem)

    def reference(self, problem, name, cone, cache):
        """cvxpy's optimum and the objective's unit for the base allocator ``name`` of a
        hard combination (cached per problem); (NaN, unit) where skipped."""
        if not self.references or name.endswith(SOFT):
            return math.nan, objective_unit(problem, name.removesuffix(SOFT))
        if (name, cone) not in cache:
            try:
                cache[name, cone] = reference(problem, name, cone)
            except Exception:  # noqa: BLE001 - a reference that cannot be built
                cache[name, cone] = math.nan, objective_unit(problem, name)
        return cache[name, cone]

    def run(self, seed: int) -> list[dict]:
        drawn = draw(seed)
        kind = drawn.kind
        rows = []
        try:
            problem = AllocationProblem(**drawn.arrays)
        except FootforceError as exc:
            return [dict(problem=seed, kind=kind, status=type(exc).__name__, reason=str(exc)[:200])]
        references = {}
        for spec in self.combos:
            name, solver, cone = spec
            soft = name.endswith(SOFT)
            base = name.removesuffix(SOFT)
            row = dict(problem=seed, allocator=name, solver=solver, cone=cone,
                       n_feet=problem.n_feet, kind=kind,
                       robust=robustly_feasible(problem, drawn.witness, cone))
            ref, unit = self.reference(problem, name, cone, references)
            if ref is None:
                row["reference"] = "infeasible"
            elif math.isnan(ref):
                row["reference"] = "unknown" if self.references and not soft else "skipped"
            else:
                row["reference"] = "optimal"
            row["ref_objective"] = ref
            try:
                fresh = self.allocate(spec, problem, warm=False)
                warm = self.allocate(spec, problem, warm=True)
            except FootforceError as exc:
                row.update(status=type(exc).__name__, reason=str(exc)[:200])
                rows.append(row)
                continue
            row.update(status=fresh.status.name, warm_status=warm.status.name,
                       time_s=fresh.solve_time, reason=fresh.reason[:200])
            wrong = ""
            answered = (Status.OPTIMAL, Status.OUT_OF_REACH) if soft else (Status.OPTIMAL,)
            values = {}
            for label, a in (("fresh", fresh), ("warm", warm)):
                if a.status not in answered:
                    continue
                value = values[label] = objective_value(a, base)
                row["objective" if label == "fresh" else "warm_objective"] = value
                if soft or not a.status.ok:
                    continue
                gap = math.nan if ref is None or math.isnan(ref) else (
                    (value - ref) / max(abs(ref), FEAS_TOL ** 2 * unit))
                row["gap" if label == "fresh" else "warm_gap"] = gap
                v = violation(a, cone)
                if label == "fresh":
                    row["violation"] = v
                if ref is None:
                    wrong = wrong or f"{label} OPTIMAL, reference infeasible"
                elif gap > GAP_TOL:
                    wrong = wrong or f"{label} OPTIMAL, gap {gap:.2e}"
                elif v > FEAS_TOL:
                    wrong = wrong or f"{label} OPTIMAL, violation {v:.2e}"
            if len(values) == 2:
                row["warm_difference"] = abs(values["warm"] - values["fresh"]) / max(
                    abs(values["fresh"]), FEAS_TOL ** 2 * unit)
            row["wrong"] = wrong
            rows.append(row)
        return rows


def _worker_main(job: str) -> None:
    """A worker process (:func:`_start`): ``job`` as JSON, {"combos": [...], "references":
    bool}; a seed per line of stdin, its rows as one JSON line on stdout."""
    import warnings
    warnings.filterwarnings("ignore")  # the vendors' and cvxpy's: the rows say what failed
    job = json.loads(job)
    answers = os.fdopen(os.dup(1), "w")  # the rows' pipe: stdout as it was
    os.dup2(2, 1)  # what vendors print (OSQP's polish note, from C) goes to stderr
    worker = _Worker(job["combos"], job["references"])
    for line in sys.stdin:
        seed = int(line)
        print(json.dumps(worker.run(seed), default=float), file=answers, flush=True)


@dataclass
class _Slot:
    process: subprocess.Popen
    seed: int | None = None
    started: float = 0.0


def _start(combos, references: bool = True) -> subprocess.Popen:
    job = json.dumps({"combos": combos, "references": references})
    return subprocess.Popen(
        [sys.executable, "-c", "import sys; from footforce.benchmarks.fuzz import _worker_main; _worker_main(sys.argv[1])",
         job],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1,
        stderr=subprocess.DEVNULL,  # what vendors print (OSQP's polish notes): the rows say what failed
        env=dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1"))


def run(seeds, combos, workers: int = 1, timeout: float = 60.0, progress=None,
        references: bool = True):
    """Rows of every problem in ``seeds``, solved in ``workers`` subprocesses; a job
    past ``timeout`` [s] is recorded as HANG (its worker killed), a worker that dies as
    CRASH. ``references=False`` skips cvxpy (about 0.2 s per problem): robust
    feasibility and reused-vs-fresh are still judged, the gaps are not."""
    pending = list(seeds)[::-1]
    slots = [_Slot(_start(combos, references)) for _ in range(min(workers, len(pending)))]
    rows, done = [], 0

    def feed(slot):
        if pending:
            slot.seed, slot.started = pending.pop(), time.monotonic()
            slot.process.stdin.write(f"{slot.seed}\n")
            slot.process.stdin.flush()
        else:
            slot.seed = None

    for slot in slots:
        feed(slot)
    while any(s.seed is not None for s in slots):
        busy = [s for s in slots if s.seed is not None]
        ready, _, _ = select.select([s.process.stdout for s in busy], [], [], 0.5)
        for slot in busy:
            overran = time.monotonic() - slot.started > timeout  # an answer past it is a HANG too
            line = slot.process.stdout.readline() if slot.process.stdout in ready and not overran else None
            failed = None
            if overran:
                failed = "HANG"
            elif line:
                rows += json.loads(line)
            elif line == "":
                failed = "CRASH"
            else:
                continue
            if failed:
                slot.process.kill()
                slot.process.wait()
                rows.append(dict(problem=slot.seed, status=failed, wrong=failed,
                                 reason=f"worker {failed.lower()} (timeout {timeout:g} s)"))
                slot.process = _start(combos, references)
            done += 1
            if progress:
                progress(done)
            feed(slot)
    for slot in slots:
        slot.process.stdin.close()
        slot.process.wait()
    return rows


def solved(row: dict) -> bool:
    """Whether a row's fresh allocation answered: OPTIMAL, or for a soft equilibrium
    also OUT_OF_REACH (its certified soft optimum, the wrench traded off)."""
    answered = ("OPTIMAL", "OUT_OF_REACH") if str(row.get("allocator", "")).endswith(SOFT) \
        else ("OPTIMAL",)
    return row.get("status") in answered


def reused_unlike_fresh(row: dict) -> bool:
    """Whether the reused allocator's answer differs from the fresh one's: another
    status, or objectives more than :data:`REUSE_TOL` apart (relative)."""
    difference = row.get("warm_difference")
    return row.get("warm_status") not in (None, row.get("status")) or (
        isinstance(difference, float) and not difference <= REUSE_TOL)


def summary(rows) -> list[dict]:
    """Per allocator/solver/cone: problems, feasible ones (reference optimal), robustly
    feasible ones (:func:`robustly_feasible`), the solved share of the feasible ones
    (:func:`solved`), the unsolved feasible ones (feasible or robustly feasible) and the
    unsolved robustly feasible ones, wrong OPTIMALs, reused unlike fresh
    (:func:`reused_unlike_fresh`), hangs or crashes, the worst gap and the worst time [s].
    A problem whose job hangs, crashes or is refused as it is drawn has one row without
    an allocator: it is counted in the row ``?``."""
    groups = {}
    for row in rows:
        key = (row.get("allocator", "?"), row.get("solver", "?"), row.get("cone", "?"))
        groups.setdefault(key, []).append(row)
    out = []
    for (name, solver, cone), group in sorted(groups.items()):
        feasible = [r for r in group if r.get("reference") == "optimal"]
        answered = [r for r in feasible if solved(r)]
        unsolved = [r for r in group if (r.get("reference") == "optimal" or r.get("robust"))
                    and not solved(r)]
        gaps = [r["gap"] for r in group if isinstance(r.get("gap"), float) and math.isfinite(r["gap"])]
        times = [r["time_s"] for r in group if isinstance(r.get("time_s"), float)]
        out.append(dict(
            allocator=name, solver=solver, cone=cone, problems=len(group),
            feasible=len(feasible), robust=sum(bool(r.get("robust")) for r in group),
            solved_share=f"{len(answered) / len(feasible):.4f}" if feasible else "",
            unsolved_feasible=len(unsolved),
            unsolved_robust=sum(bool(r.get("robust")) for r in unsolved),
            wrong_optimal=sum(bool(r.get("wrong")) and r.get("wrong") not in ("HANG", "CRASH")
                              for r in group),
            warm_unlike_fresh=sum(reused_unlike_fresh(r) for r in group),
            hang_or_crash=sum(r.get("status") in ("HANG", "CRASH") for r in group),
            worst_gap=f"{max(gaps):.2e}" if gaps else "",
            worst_time_s=f"{max(times):.4f}" if times else ""))
    return out


#: the summary's columns that add up over chunks of a run (the rest: shares, maxima)
_COUNTS = ("problems", "feasible", "robust", "unsolved_feasible", "unsolved_robust",
           "wrong_optimal", "warm_unlike_fresh", "hang_or_crash")


def tally(seeds, combos, workers: int = 1, chunk: int = 2000, timeout: float = 60.0,
          references: bool = True, progress=None) -> tuple[list[dict], list[dict]]:
    """:func:`summary` of a run too long to keep its rows: ``seeds`` solved in chunks of
    ``chunk`` problems (each by :func:`run`), the chunks' summaries added up. Returns
    the table and the notable rows (unsolved feasible or robustly feasible, wrong
    OPTIMAL, reused unlike fresh, hang or crash) to replay. ``progress(done, table)``
    is called after each chunk."""
    seeds = list(seeds)
    totals: dict[tuple, dict] = {}
    notable = []
    for start in range(0, len(seeds), chunk):
        rows = run(seeds[start:start + chunk], combos, workers, timeout, references=references)
        notable += [r for r in rows if r.get("wrong") or reused_unlike_fresh(r) or (
            (r.get("robust") or r.get("reference") == "optimal") and not solved(r))]
        for row in summary(rows):
            key = (row["allocator"], row["solver"], row["cone"])
            solved_here = round(float(row["solved_share"] or 0) * row["feasible"])
            if key not in totals:
                totals[key] = dict(row, **dict.fromkeys(_COUNTS, 0), solved=0,
                                   worst_gap="", worst_time_s="")
            total = totals[key]
            for name in _COUNTS:
                total[name] += row[name]
            total["solved"] += solved_here
            for name in ("worst_gap", "worst_time_s"):
                if row[name] and (not total[name] or float(row[name]) > float(total[name])):
                    total[name] = row[name]
        if progress:
            progress(min(start + chunk, len(seeds)), list(totals.values()))
    table = []
    for key in sorted(totals):
        total = totals[key]
        solved_count = total.pop("solved")
        total["solved_share"] = (f"{solved_count / total['feasible']:.4f}" if total["feasible"]
                                 else "")
        table.append(total)
    return table, notable


def format_table(table: list[dict]) -> str:
    """A summary table as aligned text, one line per row after the header."""
    keys = list(table[0])
    widths = [max(len(k), *(len(str(r[k])) for r in table)) for k in keys]
    lines = ["  ".join(k.ljust(w) for k, w in zip(keys, widths))]
    lines += ["  ".join(str(r[k]).ljust(w) for k, w in zip(keys, widths)) for r in table]
    return "\n".join(lines)


def _write(path, rows, columns):
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def fuzz(problems: int = 1000, seed: int = 0, workers: int = 1, timeout: float = 60.0,
         solvers: list[str] | None = None, out: str = "fuzz.csv", progress=None) -> tuple[list[dict], list[dict]]:
    """``problems`` problems from seed ``seed`` through every combination of ``solvers``
    (None: every installed one) in ``workers`` subprocesses (``timeout`` [s] per problem):
    the rows written to ``out`` (:data:`COLUMNS`) and the :func:`summary` beside it
    (``.summary.csv``); returns (rows, summary). ``progress(k)`` is called after each
    problem. What ``footforce fuzz`` runs."""
    combos = combinations(solvers or None)
    rows = run(range(seed, seed + problems), combos, workers, timeout, progress=progress)
    _write(out, rows, COLUMNS)
    table = summary(rows)
    _write(out.removesuffix(".csv") + ".summary.csv", table, list(table[0]))
    return rows, table


if __name__ == "__main__":  # the name of earlier releases: the same as `footforce fuzz ...`
    import importlib

    sys.exit(importlib.import_module("footforce.benchmarks.cli").main(["fuzz", *sys.argv[1:]]))
