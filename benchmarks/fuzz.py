"""A fuzzer of the allocators: random and adversarial problems, every allocator x backend
x friction model, each answer against cvxpy + Clarabel, in worker subprocesses.

    footforce fuzz --problems 2000 --workers 1 --out fuzz.csv

(``python -m footforce.benchmarks.fuzz ...``, its name in earlier releases, hands its
arguments to the same command.)

A *problem* is one random instant (1-4 feet; collinear, coincident, planar or general
feet; wrenches of 1e-6 to 1e6 N, feasible by construction or random; mu 0.05-1.5 or
none; fz bounds; torque limits; random, near-singular and stretched Jacobians; zero, tiny
and huge joint rates). Each is solved by every combination (:func:`combinations`) twice:
by a fresh allocator and by one instance kept across the worker's problems (warm), and
by an independent cvxpy + Clarabel formulation in units where the problem is about 1.
Each job runs in a worker process with a per-job timeout: a worker that hangs or
crashes is killed, its job recorded as HANG or CRASH, and a new worker started.

Output: one CSV row per (problem, combination) -- the columns of :data:`COLUMNS` -- and a
summary per allocator/backend/friction model printed and written beside the CSV
(``.summary.csv``): problems, the solved share of the feasible ones, wrong OPTIMALs
(the reference finds none, or the objective worse by more than :data:`GAP_TOL`
relative to the optimum, or to FEAS_TOL^2 of the objective at forces of the problem's
size when the optimum is about 0 (forces within FEAS_TOL of that size); or the forces not admissible to :data:`FEAS_TOL` relative to
their size), warm answers unlike fresh ones, the worst optimality gap and the worst
time.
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

from footforce.allocation import AllocationProblem, available_solvers, get_allocator
from footforce.errors import FootforceError

#: relative objective gap above which an OPTIMAL answer counts as wrong
GAP_TOL = 1e-3
#: admissibility tolerance of an OPTIMAL answer, relative to the forces' size
FEAS_TOL = 1e-5
#: power weights' floor of qp-power (its default)
EPS = 1e-8
COLUMNS = ("problem", "allocator", "solver", "cone", "n_feet", "kind", "reference",
           "status", "warm_status", "objective", "ref_objective", "gap", "warm_gap",
           "violation", "time_s", "wrong", "reason")


def combinations(solvers: list[str] | None = None) -> list[tuple[str, str, str]]:
    """(allocator, solver, cone) triples: the qp-* allocators on every backend under
    both pyramids, the exact cone on the backends with cones (clarabel, qoco),
    min-abs-power under both pyramids."""
    solvers = solvers or available_solvers()
    out = [(f"qp-{o}", s, c) for o in ("force", "torque", "power", "joule")
           for s in solvers for c in ("pyramid", "inner-pyramid")]
    out += [(f"qp-{o}", s, "cone") for s in ("clarabel", "qoco") if s in solvers
            for o in ("force", "torque", "power", "joule")]
    return out + [("min-abs-power", "highs", c) for c in ("pyramid", "inner-pyramid")]


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def random_problem(seed: int) -> tuple[dict, str]:
    """The keyword arrays of an AllocationProblem, and a word for its kind."""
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
    arrays["jacobians"] = J
    if rng.random() < 0.5:
        arrays["rotations"] = np.array([_rotation(rng) for _ in range(n)])
    rates = str(rng.choice(["zero", "tiny", "normal", "huge"], p=[.2, .2, .5, .1]))
    arrays["joint_rates"] = rng.normal(size=(n, 3)) * {
        "zero": 0.0, "tiny": 1e-6, "normal": 1.0, "huge": 1e3}[rates]
    if rng.random() < 0.3:
        arrays["free_torques"] = rng.normal(size=(n, 3)) * magnitude * stretch * 0.1
    if rng.random() < 0.25:
        problem = AllocationProblem(**arrays)
        tau = np.abs(problem.joint_torques(forces))
        arrays["torque_limits"] = tau * rng.uniform(0.7, 3.0, tau.shape)
    kind = f"{n}ft-{geometry}-{'feasible' if feasible else 'random'}-rates:{rates}"
    # per-foot fz bounds from a stream of their own, so the draws above (and every seed's
    # problem without them) stay as they were: each foot's bound scales its own fz
    per_foot = np.random.default_rng([seed, 1])
    bounded = [b for b in ("fz_min", "fz_max") if b in arrays]
    if n > 1 and bounded and per_foot.random() < 0.4:
        for bound in bounded:
            low, high = {"fz_min": (0.0, 1.2), "fz_max": (0.8, 3.0)}[bound]
            arrays[bound] = fz * per_foot.uniform(low, high, n)
        kind += "-per-foot-bounds"
    return arrays, kind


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
    c = max(np.abs(B).max(), 1e-300)
    tau_c = [(B[i] / c) @ G[i] for i in range(n)]  # tau_c / (s c)
    free = problem.free_torques / (s * c)
    if problem.torque_limits is not None:
        cons += [cp.abs(free[i] - tau_c[i]) <= problem.torque_limits[i] / (s * c)
                 for i in range(n)]
    qd = problem.joint_rates
    if allocator == "qp-force":
        cost, unit = cp.sum_squares(G), s * s
    elif allocator == "min-abs-power":
        scale = max(np.abs(qd).max(), 1e-300)
        cost = sum(cp.sum(cp.abs(cp.multiply(qd[i] / scale, free[i] - tau_c[i]))) for i in range(n))
        unit = s * c * scale
    else:
        if allocator == "qp-torque":
            w, offset = np.ones((n, 3)), np.zeros((n, 3))
        elif allocator == "qp-power":
            w, offset = qd ** 2 + EPS, np.zeros((n, 3))
        else:  # qp-joule
            w = np.ones((n, 3)) if problem.joule_weights is None else problem.joule_weights
            offset = free
        wmax = w.max()
        cost = sum(cp.sum_squares(cp.multiply(np.sqrt(w[i] / wmax), offset[i] - tau_c[i]))
                   for i in range(n))
        unit = (s * c) ** 2 * wmax
    prob = cp.Problem(cp.Minimize(cost), cons)
    try:
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    except cp.SolverError:
        return math.nan, unit
    if prob.status in ("infeasible", "infeasible_inaccurate"):
        return None, unit
    return (float(prob.value) * unit if prob.status == "optimal" else math.nan), unit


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
    answer; its warm allocators live as long as the process."""

    def __init__(self, combos):
        self.combos = [tuple(c) for c in combos]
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

    def run(self, seed: int) -> list[dict]:
        arrays, kind = random_problem(seed)
        rows = []
        try:
            problem = AllocationProblem(**arrays)
        except FootforceError as exc:
            return [dict(problem=seed, kind=kind, status=type(exc).__name__, reason=str(exc)[:200])]
        references = {}
        for spec in self.combos:
            name, solver, cone = spec
            row = dict(problem=seed, allocator=name, solver=solver, cone=cone,
                       n_feet=problem.n_feet, kind=kind)
            key = (name, cone)
            if key not in references:
                try:
                    references[key] = reference(problem, name, cone)
                except Exception:  # noqa: BLE001 - a reference that cannot be built
                    references[key] = math.nan, 1.0
            ref, unit = references[key]
            row["reference"] = "infeasible" if ref is None else ("unknown" if math.isnan(ref) else "optimal")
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
            for label, a in (("fresh", fresh), ("warm", warm)):
                if not a.status.ok:
                    continue
                value = objective_value(a, name)
                gap = math.nan if ref is None or math.isnan(ref) else (
                    (value - ref) / max(abs(ref), FEAS_TOL ** 2 * unit))
                row["gap" if label == "fresh" else "warm_gap"] = gap
                v = violation(a, cone)
                if label == "fresh":
                    row["objective"], row["violation"] = value, v
                if ref is None:
                    wrong = wrong or f"{label} OPTIMAL, reference infeasible"
                elif gap > GAP_TOL:
                    wrong = wrong or f"{label} OPTIMAL, gap {gap:.2e}"
                elif v > FEAS_TOL:
                    wrong = wrong or f"{label} OPTIMAL, violation {v:.2e}"
            row["wrong"] = wrong
            rows.append(row)
        return rows


def _worker_main(combos: str) -> None:
    """A worker process (:func:`_start`): ``combos`` as JSON; a seed per line of stdin, its
    rows as one JSON line on stdout."""
    import warnings
    warnings.filterwarnings("ignore")  # the vendors' and cvxpy's: the rows say what failed
    worker = _Worker(json.loads(combos))
    for line in sys.stdin:
        seed = int(line)
        print(json.dumps(worker.run(seed), default=float), flush=True)


@dataclass
class _Slot:
    process: subprocess.Popen
    seed: int | None = None
    started: float = 0.0


def _start(combos) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", "import sys; from footforce.benchmarks.fuzz import _worker_main; _worker_main(sys.argv[1])",
         json.dumps(combos)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1,
        env=dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1"))


def run(seeds, combos, workers: int = 1, timeout: float = 60.0, progress=None):
    """Rows of every problem in ``seeds``, solved in ``workers`` subprocesses; a job
    past ``timeout`` [s] is recorded as HANG (its worker killed), a worker that dies as
    CRASH."""
    pending = list(seeds)[::-1]
    slots = [_Slot(_start(combos)) for _ in range(min(workers, len(pending)))]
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
                slot.process = _start(combos)
            done += 1
            if progress:
                progress(done)
            feed(slot)
    for slot in slots:
        slot.process.stdin.close()
        slot.process.wait()
    return rows


def summary(rows) -> list[dict]:
    """Per allocator/solver/cone: problems, feasible ones (reference optimal), the
    solved share of those, wrong OPTIMALs, warm unlike fresh, hangs or crashes, the
    worst gap and the worst time [s]. A problem whose job hangs, crashes or is refused
    as it is drawn has one row without an allocator: it is counted in the row ``?``."""
    groups = {}
    for row in rows:
        key = (row.get("allocator", "?"), row.get("solver", "?"), row.get("cone", "?"))
        groups.setdefault(key, []).append(row)
    out = []
    for (name, solver, cone), group in sorted(groups.items()):
        feasible = [r for r in group if r.get("reference") == "optimal"]
        solved = [r for r in feasible if r.get("status") == "OPTIMAL"]
        gaps = [r["gap"] for r in group if isinstance(r.get("gap"), float) and math.isfinite(r["gap"])]
        times = [r["time_s"] for r in group if isinstance(r.get("time_s"), float)]
        out.append(dict(
            allocator=name, solver=solver, cone=cone, problems=len(group),
            feasible=len(feasible),
            solved_share=f"{len(solved) / len(feasible):.4f}" if feasible else "",
            wrong_optimal=sum(bool(r.get("wrong")) and r.get("wrong") not in ("HANG", "CRASH")
                              for r in group),
            warm_unlike_fresh=sum(r.get("warm_status") not in (None, r.get("status"))
                                  for r in group),
            hang_or_crash=sum(r.get("status") in ("HANG", "CRASH") for r in group),
            worst_gap=f"{max(gaps):.2e}" if gaps else "",
            worst_time_s=f"{max(times):.4f}" if times else ""))
    return out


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
