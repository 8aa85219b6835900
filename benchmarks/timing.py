"""Runtimes of allocators on a scenario's problems, for ``footforce bench timing``.

- :func:`make_scenario`: the problem sets (instants of a robot's walk -- the paper
  preset's, Go1's, any config's --, random 4-foot problems, an infeasible set), one by
  one and as one :class:`BatchProblem`;
- :func:`run_timing`: allocators x installed solvers on them -> ``timing.csv``, runtime
  median / p95 [us], found share, residual, violations; in the same run the
  :mod:`~footforce.benchmarks.baselines` a user would compare against (a raw
  ``daqp.solve`` on ``qp-force``'s own QP, and the same QP as a parametrised cvxpy
  Problem solved by Clarabel) and each row's median relative to both; and each row
  against its own reference, sampled alternately with it (:data:`REFERENCES`);
- :func:`target_lines`: the speed targets (docs/performance.md), one line per row that has one;
- the convex MPC's row (scenario ``mpc:CONFIG``, :func:`mpc_row`): its solve time per call
  on horizons of the config's planned walk.

Every problem gets the run's :class:`~footforce.benchmarks.defaults.Bounds`, recorded in
each row (key columns). Failures are rows (``found`` false, ``error`` says why); rows
already in the report are skipped by key unless ``rerun`` (and returned marked
``cached``); every write is atomic, one per finished row (an interrupted run keeps them).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from footforce import dynamics
from footforce.allocation import AllocationProblem, BatchProblem, available_allocators, available_solvers
from footforce.allocation.problem import check_scalars
from footforce.allocation.result import Allocation
from footforce.benchmarks.baselines import BASELINES, raw_daqp
from footforce.benchmarks.defaults import BOUND_COLUMNS, MU, TIMING_SCENARIOS, Bounds
from footforce.benchmarks.gaits import check_gaits, gait_label, load_in_gait
from footforce.benchmarks.problems import batch_problem, problem_options
from footforce.benchmarks.reports import (Schema, describe_failures, ensure_folder, merge_rows, read_existing,
                                          this_call, write_report)
from footforce.benchmarks.specs import DEFAULT_SETTINGS, expand_allocators
from footforce.errors import FootforceError, ProblemError

#: the scenarios drawn at random from the paper cycle's postures (any other name: a config's walk)
RANDOM_SCENARIOS = ("random", "infeasible")

#: what a row is timed against, alternately, in the same passes (the ``reference``
#: column): -> (the speed target for median_vs_reference, what the reference is)
REFERENCES = {
    "raw-daqp-same-qp": (2.0, "a raw daqp.solve of the same QP"),  # single rows with a build_qp
    "solver=clarabel": (0.1, "the same allocator on clarabel"),  # exact-cone rows on another backend
    "path=single": (1.5, "allocate() one by one"),  # batched rows, per instant
}

TIMING = Schema(
    {
        "scenario": "string",  # a config's walk (paper, go1, ...) | random | infeasible
        "allocator": "string",  # or a baseline: raw-daqp | cvxpy-clarabel
        "solver": "string",
        "settings": "string",
        "path": "string",  # single: allocate() per problem; batched: allocate_batch() / N
        **BOUND_COLUMNS,  # the problems' fz bounds [N] and torque limit [N m] (inf: none)
        "n_problems": "int64",
        "stance_feet": "int64",  # largest number of stance feet in the scenario's problems
        "runtime_median_us": "float64",
        "runtime_p95_us": "float64",
        "runtime_min_us": "float64",
        "found": "bool",  # every problem solved (OPTIMAL or INADMISSIBLE)
        "found_share": "float64",
        "max_wrench_residual": "float64",  # over the solved problems [N or N m]
        "max_friction_violation_N": "float64",  # of the row's own friction model (cone setting)
        "max_cone_violation_N": "float64",  # of the exact cone ||(fx, fy)|| <= mu fz
        "median_vs_raw_daqp": "float64",  # runtime_median_us / raw-daqp's, same scenario
        "median_vs_cvxpy": "float64",  # runtime_median_us / cvxpy-clarabel's, same scenario
        "reference": "string",  # a key of REFERENCES, or "" (none)
        "reference_median_us": "float64",  # the reference's median, sampled alternately with the row's
        "median_vs_reference": "float64",  # runtime_median_us / reference_median_us
        "error": "string",
    },
    keys=("scenario", "allocator", "solver", "settings", "path", *BOUND_COLUMNS),
)


# --------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class Scenario:
    """A set of allocation problems to time: one by one, and as one :class:`BatchProblem`."""

    name: str
    problems: list[AllocationProblem]
    batch: BatchProblem


def scenario_config(name: str) -> str:
    """The config a scenario's problems come from: ``name`` itself (a preset or a TOML
    file), the paper preset for the :data:`RANDOM_SCENARIOS`."""
    return "paper" if name in RANDOM_SCENARIOS else name


def is_config_scenario(name: str) -> bool:
    """Whether scenario ``name`` is a config's walk (not random, infeasible or ``mpc:CONFIG``):
    the scenarios a ``gait`` applies to."""
    return name not in RANDOM_SCENARIOS and not name.startswith(MPC_PREFIX)


def scenario_gait(name: str, gait: str | None) -> str | None:
    """The gait scenario ``name`` walks when the run asks for ``gait``: it, on a config's
    walk (:func:`is_config_scenario`); None (the config as it loads) on the others."""
    return gait if is_config_scenario(name) else None


def scenario_label(name: str, gait: str | None = None) -> str:
    """The ``scenario`` column of scenario ``name`` in a run with ``gait``: ``NAME/GAIT`` on
    a config's walk in a named gait (:func:`~footforce.benchmarks.gaits.gait_label`), else
    ``name``."""
    return gait_label(name, scenario_gait(name, gait))


def scenario_trajectory(name: str, gait: str | None = None):
    """The walk a scenario's problems come from, :func:`scenario_config`'s in
    :func:`scenario_gait` (ConfigError naming a bad one)."""
    return dynamics.walk(load_in_gait(scenario_config(name), scenario_gait(name, gait), warn_unphysical=False))


def make_scenario(name: str, n: int = 100, *, mu: float = MU, seed: int = 0, trajectory=None,
                  bounds: Bounds = Bounds()) -> Scenario:
    """The problems of a timing scenario, with friction coefficient ``mu`` and ``bounds``
    (a torque limit ``"robot"``: the walking robot's own, none on the paper's robot).

    - a config name (``paper``, ``go1``, ... or a TOML file): ``n`` instants evenly spread
      over its gait cycle (the paper's: three stance feet each), in cycle order so that
      warm starts act as in a controller; the batched path is timed on the whole cycle
      (e.g. 2000 samples at the paper preset's dt);
    - ``random``: ``n`` seeded 4-foot problems: each leg in a posture drawn from its
      stance phase of the paper cycle (Jacobians, rates and free torques with it), the
      weight scaled by U(0.8, 1.2), a horizontal force up to 0.3 mu of it and the
      resultant through a point near the feet's centroid -- friction-feasible;
    - ``infeasible``: the ``random`` problems with a horizontal force of 2 mu times the
      normal force: no allocation respects friction (a forced failure of every
      friction-constrained allocator; the closed forms, which ignore friction, solve it).

    ``trajectory``: :func:`scenario_trajectory` (name)'s, if already walked.
    """
    if n < 1:
        raise ProblemError(f"a scenario needs at least one problem, got n = {n}")
    trajectory = trajectory if trajectory is not None else scenario_trajectory(name)
    options = problem_options(trajectory, bounds)
    if name not in RANDOM_SCENARIOS:
        idx = np.unique(np.linspace(0, len(trajectory.t) - 1, n).round().astype(int))
        batch = batch_problem(trajectory, mu=mu, **options)  # the batched path: the whole cycle
        return Scenario(name, [batch.instant(int(k)) for k in idx], batch)
    rng = np.random.default_rng(seed)
    legs = np.arange(4)
    picks = np.stack([rng.choice(np.flatnonzero(trajectory.stance[:, leg]), size=n) for leg in legs], axis=1)
    feet = trajectory.feet[picks, legs]  # (n, 4, 3)
    weight = trajectory.wrench[0, 2] * rng.uniform(0.8, 1.2, size=n)
    share = 2.0 if name == "infeasible" else rng.uniform(0.0, 0.3, size=n)
    angle = rng.uniform(0, 2 * np.pi, size=n)
    force = np.stack([share * mu * weight * np.cos(angle), share * mu * weight * np.sin(angle), weight], axis=1)
    centroid = feet.mean(axis=1)
    point = centroid + np.concatenate([rng.uniform(-0.01, 0.01, size=(n, 2)), np.zeros((n, 1))], axis=1)
    wrench = np.concatenate([force, np.cross(point, force)], axis=1)
    batch = BatchProblem(feet, np.ones((n, 4), dtype=bool), wrench, jacobians=trajectory.jacobians[picks, legs],
                         rotations=trajectory.rotations, joint_rates=trajectory.qd[picks, legs],
                         free_torques=trajectory.free_torques[picks, legs], mu=mu, **options)
    return Scenario(name, batch.instants(), batch)


# --------------------------------------------------------------------------- the harness

#: a batched row's passes stop after this much timing [s] (at least one pass)
BATCH_BUDGET_S = 1.0
#: the ``path`` of a row: one ``allocate()`` per problem, or ``allocate_batch()`` per instant
PATHS = ("single", "batched")


@dataclass
class _Outcome:
    """Per-problem timings [us] and the first pass's allocations (or failure reasons)."""

    times_us: np.ndarray
    allocations: list  # Allocation, or None where the call raised
    reasons: list[str]


@dataclass
class _Arm:
    """One callable timed in a row's passes: the row's own, or its reference's.
    ``own_clock``: its time is the one the call measured around the solve itself
    (``Allocation.solve_time``): for the baselines, so that only the vendor call counts,
    not our grading wrapper."""

    call: Callable
    own_clock: bool = False


def _warm_up(allocator, problem: AllocationProblem) -> None:
    """One untimed call (first-call work: QP templates, lazy imports), then
    ``reset()``, so that no warm start is left behind."""
    try:
        allocator.allocate(problem)
    except FootforceError:  # the timed calls record it
        pass
    allocator.reset()


def _time_calls(arms: Sequence[_Arm], problems, repeats: int) -> list[_Outcome]:
    """Time each arm's ``call(problem)`` on each problem in order, ``repeats`` passes,
    alternately (problem k by every arm, then problem k + 1), so that a change of the
    machine's load weighs on every arm alike; a problem's time [us] is its fastest pass
    (noise on shared cores only ever adds time)."""
    times = np.empty((len(arms), repeats, len(problems)))
    allocations = [[None] * len(problems) for _ in arms]
    reasons = [[""] * len(problems) for _ in arms]
    clock = time.perf_counter_ns
    for r in range(repeats):
        for k, problem in enumerate(problems):
            for a, arm in enumerate(arms):
                start = clock()
                try:
                    result = arm.call(problem)
                except FootforceError as exc:  # bad input for this allocator (e.g. singular J)
                    result = exc
                elapsed_ns = clock() - start
                failed = isinstance(result, FootforceError)
                times[a, r, k] = result.solve_time * 1e6 if arm.own_clock and not failed else elapsed_ns / 1e3
                if r == 0:
                    if failed:
                        reasons[a][k] = f"{type(result).__name__}: {result}"
                    else:
                        allocations[a][k], reasons[a][k] = result, result.reason
    return [_Outcome(times[a].min(axis=0), allocations[a], reasons[a]) for a in range(len(arms))]


def _grade(outcome: _Outcome, cone: str) -> dict:
    """A timing row's runtime and outcome columns; violations of ``cone`` [N] over the
    solved problems (OPTIMAL or INADMISSIBLE: a closed form solves, and may violate)."""
    found = [a is not None and a.status.solved for a in outcome.allocations]
    good = [a for a, f in zip(outcome.allocations, found) if f]
    t = outcome.times_us
    return {
        "n_problems": len(outcome.allocations),
        "runtime_median_us": float(np.median(t)),
        "runtime_p95_us": float(np.percentile(t, 95)),
        "runtime_min_us": float(t.min()),
        "found": bool(all(found)),
        "found_share": float(np.mean(found)),
        "max_wrench_residual": max((a.wrench_residual() for a in good), default=math.nan),
        "max_friction_violation_N": max((a.friction_violation(cone=cone) for a in good), default=math.nan),
        "max_cone_violation_N": max((a.friction_violation(cone="cone") for a in good), default=math.nan),
        "error": describe_failures([a.status if a is not None else None for a in outcome.allocations],
                                    outcome.reasons),
    }


def _time_batched(allocator, single, batch: BatchProblem, passes: int) -> tuple[_Outcome, np.ndarray]:
    """The batched path: up to ``passes`` calls of ``allocate_batch`` (no new one after
    :data:`BATCH_BUDGET_S` of timing), each's time / N [us], after one untimed call
    (first-call work: templates, lazy imports); each alternated with a pass of
    ``single.allocate()`` over the same instants one by one (built beforehand), its time /
    N [us] the second value. The last call's forces as one :class:`Allocation` per
    instant, for :func:`_grade`."""
    n = len(batch)
    instants = batch.instants()
    allocator.allocate_batch(batch)
    _warm_up(single, instants[0])
    batched, one_by_one = [], []
    clock, spent_ns = time.perf_counter_ns, 0
    while len(batched) < passes and (not batched or spent_ns < BATCH_BUDGET_S * 1e9):
        start = clock()
        result = allocator.allocate_batch(batch)
        middle = clock()
        for problem in instants:
            try:
                single.allocate(problem)
            except FootforceError:  # the batched call's statuses are graded, not these
                pass
        end = clock()
        batched.append((middle - start) / 1e3 / n)
        one_by_one.append((end - middle) / 1e3 / n)
        spent_ns += end - start
    allocations = [Allocation(instants[k], result.forces[k, batch.stance[k]], result.status[k], result.solver,
                              result.solve_time[k], result.reason[k]) for k in range(n)]
    return _Outcome(np.array(batched), allocations, list(result.reason)), np.array(one_by_one)


def _own_qp(allocator, problem: AllocationProblem) -> bool:
    """Whether ``allocator`` builds its QP for ``problem`` as plain matrices (a
    ``build_qp`` giving a ``qpsolvers.Problem``: a polyhedral friction model)."""
    build_qp = getattr(allocator, "build_qp", None)
    if build_qp is None:
        return False
    try:
        qp = build_qp(problem)
    except FootforceError:
        return False
    import qpsolvers  # imported by build_qp already

    return isinstance(qp, qpsolvers.Problem)


def _time_single(entry, problems, repeats: int) -> tuple[dict, str, float]:
    """A single-path row: ``entry``'s allocator, one ``allocate()`` per problem, sampled
    alternately with its reference: the same allocator on clarabel for the exact cone on
    another backend (when clarabel is installed), else a raw ``daqp.solve`` of its own QP
    where it builds one (``build_qp``). Returns the graded columns, the reference's name
    ("" for none) and its median [us]."""
    allocator = entry.build()
    _warm_up(allocator, problems[0])
    arms, reference = [_Arm(allocator.allocate)], ""
    if (entry.spec.cone == "cone" and entry.spec.takes_solver and entry.solver_label != "clarabel"
            and "clarabel" in available_solvers()):
        clarabel = entry.spec.build("clarabel")
        _warm_up(clarabel, problems[0])
        arms.append(_Arm(clarabel.allocate))
        reference = "solver=clarabel"
    elif _own_qp(allocator, problems[0]):
        call, prepare = raw_daqp(allocator)
        prepare(problems)
        arms.append(_Arm(call, own_clock=True))
        reference = "raw-daqp-same-qp"
    outcomes = _time_calls(arms, problems, repeats)
    graded = _grade(outcomes[0], entry.spec.cone)
    return graded, reference, float(np.median(outcomes[1].times_us)) if reference else math.nan


def _add_ratios(table: pd.DataFrame) -> pd.DataFrame:
    """runtime_median_us relative to the baselines on the same problems (scenario and
    bounds; NaN where absent)."""
    table = table.copy()
    same = ["scenario", *BOUND_COLUMNS]
    for column, baseline in (("median_vs_raw_daqp", "raw-daqp"), ("median_vs_cvxpy", "cvxpy-clarabel")):
        base = table.loc[table.allocator == baseline, [*same, "runtime_median_us"]].rename(
            columns={"runtime_median_us": "base"})
        table[column] = table["runtime_median_us"] / table[same].merge(base, on=same, how="left")["base"].to_numpy()
    return table


def run_timing(
    allocators: Sequence | None = None,
    solvers: Sequence[str] | None = None,
    out: str | Path | None = "out/bench",
    *,
    scenarios: Sequence[str] = TIMING_SCENARIOS,
    instants: int = 100,
    mu: float = MU,
    seed: int = 0,
    repeats: int = 3,
    baselines: bool = True,
    paths: Sequence[str] = PATHS,
    rerun: bool = False,
    progress: bool = True,
    bounds: Bounds = Bounds(),
    gait: str | None = None,
) -> pd.DataFrame:
    """Time every (allocator, solver, settings) on each scenario's problems (see
    :func:`make_scenario`: a config's walk, ``random`` or ``infeasible``; each problem
    with ``bounds``); with ``out`` merged into ``out/timing.csv``. Returns the rows this
    call asked for as the :data:`TIMING` table plus the column :data:`CACHED`, as
    :func:`run_energy` does. ``gait``: a named gait every config scenario walks (each must
    have it, else ConfigError before any timing), scenario ``CONFIG/GAIT``
    (:func:`scenario_label`); ``random``, ``infeasible`` and ``mpc:CONFIG`` keep theirs.

    ``allocators`` default to every registered one, ``solvers`` (for ``qp-*``) to every
    installed backend. Each problem is timed as one ``allocate`` call, in order (warm
    starts act as in a controller), the fastest of ``repeats`` passes, after one untimed
    call (first-call work out of the timings), alternately with the row's reference
    (:data:`REFERENCES`: a raw ``daqp.solve`` of the allocator's own QP, or for the exact
    cone the same allocator on clarabel). Each allocator also gets a row with ``path =
    batched``: ``allocate_batch`` over the scenario's batch, per instant, up to ``max(10,
    3 repeats)`` calls (fewer past :data:`BATCH_BUDGET_S`), each alternated with the
    same instants through ``allocate()`` one by one (``paths``: which of the two rows
    to time; the batched ones take most of a run's time). ``baselines`` adds ``raw-daqp``
    (only the ``daqp.solve`` call is timed; the matrices are built beforehand) and
    ``cvxpy-clarabel`` (``Problem.solve`` with the parameters set; compiled once before
    timing) on the same problems, torque limits included, and the ratio columns divide
    each row's median by theirs. A bad scenario (an unknown config) raises ConfigError
    before anything runs.
    """
    if repeats < 1 or instants < 1:
        raise ProblemError(f"repeats and instants must be >= 1, got {repeats} and {instants}")
    if not paths or any(kind not in PATHS for kind in paths):
        raise ProblemError(f"paths must be some of {PATHS}, got {list(paths)}")
    check_scalars(float(mu), 0.0, math.inf)  # mu > 0, finite
    if not isinstance(bounds, Bounds):
        raise ProblemError(f"bounds must be a footforce.benchmarks.defaults.Bounds, got {bounds!r}")
    entries = expand_allocators(allocators or available_allocators(), solvers, default_solvers=available_solvers())
    if gait is not None:
        for name in filter(is_config_scenario, scenarios):
            check_gaits(name, [gait])
    path = ensure_folder(out) / "timing.csv" if out is not None else None
    existing, done = read_existing(path, TIMING, rerun)

    jobs, asked = {}, []  # scenario -> [(key columns, Entry or baseline name)]; every key asked for
    for scenario in scenarios:
        label = scenario_label(scenario, gait)
        if scenario.startswith(MPC_PREFIX):  # the MPC's one row (mpc_row)
            keys = {"scenario": label, "allocator": "mpc-force", "solver": "daqp", "settings": "cone=pyramid",
                    "path": "single", **bounds.columns()}
            asked.append(TIMING.key_of(keys))
            jobs[scenario] = [(keys, None)] if TIMING.key_of(keys) not in done else []
            continue
        mine = []
        for entry in entries:
            mine += [({"scenario": label, **entry.keys, "path": kind, **bounds.columns()}, entry)
                     for kind in PATHS if kind in paths]
        if baselines:
            mine += [({"scenario": label, "allocator": name, "solver": solver, "settings": "cone=pyramid",
                       "path": "single", **bounds.columns()}, name) for name, (solver, _) in BASELINES.items()]
        asked += [TIMING.key_of(keys) for keys, _ in mine]
        jobs[scenario] = [(keys, what) for keys, what in mine if TIMING.key_of(keys) not in done]

    walks = {}  # (config, gait) -> its walk, each once; every scenario's config checked before any timing
    for name in scenarios:
        walk = (scenario_config(name), scenario_gait(name, gait))
        if jobs[name] and name.startswith(MPC_PREFIX):
            walks[name] = mpc_horizons(name, instants, mu, bounds)
        elif jobs[name] and walk not in walks:
            walks[walk] = scenario_trajectory(name, gait)
    bar = tqdm(total=sum(map(len, jobs.values())), desc="bench timing", disable=not progress, leave=False)
    for scenario_name, mine in jobs.items():
        if not mine:
            continue
        if scenario_name.startswith(MPC_PREFIX):
            existing = merge_rows(existing, pd.DataFrame([{**mine[0][0], **mpc_row(walks[scenario_name], repeats)}]),
                                  TIMING)
            bar.update()
            continue
        trajectory = walks[scenario_config(scenario_name), scenario_gait(scenario_name, gait)]
        scenario = make_scenario(scenario_name, instants, mu=mu, seed=seed, trajectory=trajectory, bounds=bounds)
        stance_feet = max(p.n_feet for p in scenario.problems)
        for keys, what in mine:
            bar.set_postfix_str(" ".join(str(keys[k]) for k in ("scenario", "allocator", "solver", "settings", "path")))
            reference, reference_us = "", math.nan
            if what in BASELINES:
                call, prepare = BASELINES[what][1]()
                prepare(scenario.problems)
                graded = _grade(_time_calls([_Arm(call, own_clock=True)], scenario.problems, repeats)[0], "pyramid")
            elif keys["path"] == "batched":
                outcome, single_us = _time_batched(what.build(), what.build(), scenario.batch, max(10, 3 * repeats))
                graded = _grade(outcome, what.spec.cone)
                reference, reference_us = "path=single", float(np.median(single_us))
            else:
                graded, reference, reference_us = _time_single(what, scenario.problems, repeats)
            row = {**keys, "stance_feet": stance_feet, "median_vs_raw_daqp": math.nan, "median_vs_cvxpy": math.nan,
                   "reference": reference, "reference_median_us": reference_us,
                   "median_vs_reference": graded["runtime_median_us"] / reference_us,
                   **graded}  # the baselines' ratios: _add_ratios, over the whole table
            existing = _add_ratios(merge_rows(existing, pd.DataFrame([row]), TIMING))
            if path is not None:  # one atomic write per row: an interrupted run keeps every finished row
                write_report(existing, path, TIMING)
            bar.update()
    bar.close()
    if path is not None:  # also when every row was there already
        write_report(existing, path, TIMING)
    return this_call(TIMING.conform(existing), TIMING, asked, done)


# --------------------------------------------------------------------------- the MPC

#: a scenario ``mpc:CONFIG``: the convex MPC's solves on CONFIG's planned walk
MPC_PREFIX = "mpc:"


def mpc_horizons(scenario: str, n: int, mu: float = MU, bounds: Bounds = Bounds()):
    """The MPC controller of ``simulate(controller="mpc")`` for the config of ``scenario``
    (``mpc:CONFIG``, in the gait ``footforce simulate`` walks: trot where it has one; the
    problems' mu 0.7 x ``mu``, the fz bounds of ``bounds``) and ``n`` horizons of its
    planned walk (:meth:`~footforce.control.mpc_controller.MPCController.planned_horizon`),
    one MPC step apart from the start of its second cycle (past the start-up ramp)."""
    from footforce.control.mpc_controller import MPCController, MPCSettings
    from footforce.control.simulation import SimOptions, default_gait
    from footforce.control.trunk_controller import TrunkController, TrunkGains

    config = scenario[len(MPC_PREFIX):]
    trajectory = dynamics.walk(dynamics.load_config(config, warn_unphysical=False, gait=default_gait(config)))
    controller = MPCController(TrunkController(trajectory, TrunkGains()), MPCSettings(),
                               mu=SimOptions().friction_margin * mu, fz_min=float(bounds.fz_min),
                               fz_max=float(bounds.fz_max), dt_control=trajectory.dt)
    start = trajectory.cycle_time
    return controller, [controller.planned_horizon(start + k * controller.mpc.dt) for k in range(n)]


def mpc_row(case, repeats: int) -> dict:
    """The timing columns of the MPC's ``solve`` on the horizons of ``case``
    (:func:`mpc_horizons`), in order (each warm-started from the last, as in the closed
    loop), each horizon's time its fastest of ``repeats`` passes (``MPCResult.solve_time``:
    validation, the condensed QP, the certified solve, the prediction) [us]."""
    controller, horizons = case
    mpc = controller.mpc
    times = np.empty((repeats, len(horizons)))
    statuses = []
    for r in range(repeats):
        mpc.reset()
        results = [mpc.solve(*horizon) for horizon in horizons]
        times[r] = [result.solve_time * 1e6 for result in results]
        statuses = statuses or [result.status for result in results]
    t = times.min(axis=0)
    found = [status.ok for status in statuses]
    return {"n_problems": len(horizons), "stance_feet": int(max(h[2][0].sum() for h in horizons)),
            "runtime_median_us": float(np.median(t)), "runtime_p95_us": float(np.percentile(t, 95)),
            "runtime_min_us": float(t.min()), "found": bool(all(found)), "found_share": float(np.mean(found)),
            "max_wrench_residual": math.nan, "max_friction_violation_N": math.nan,
            "max_cone_violation_N": math.nan, "median_vs_raw_daqp": math.nan, "median_vs_cvxpy": math.nan,
            "reference": "", "reference_median_us": math.nan, "median_vs_reference": math.nan,
            "error": describe_failures(statuses, [""] * len(statuses))}


# --------------------------------------------------------------------------- summaries


def timing_headline(table: pd.DataFrame, scenario: str = "random") -> str:
    """One line: qp-force/daqp (pyramid) against the baselines on ``scenario``."""
    rows = table[(table.scenario == scenario) & (table.allocator == "qp-force") & (table.solver == "daqp")
                 & (table.settings == DEFAULT_SETTINGS) & (table.path == "single")]
    if rows.empty or rows.median_vs_raw_daqp.isna().all():
        return ""
    r = rows.iloc[0]
    return (f"{scenario}: qp-force/daqp median {r.runtime_median_us:.1f} us = {r.median_vs_raw_daqp:.2f} x raw daqp.solve, "
            f"1/{1 / r.median_vs_cvxpy:.0f} of cvxpy+clarabel")


def _bounds_label(row) -> str:
    """The row's torque limit in words ("" for none)."""
    limit = row.torque_limit_Nm
    if limit == math.inf:
        return ""
    return ", torque limits: the robot's own" if math.isnan(limit) else f", |tau| <= {limit:g} N m"


def target_lines(table: pd.DataFrame) -> list[str]:
    """One line per row against its reference where a speed target is set
    (:data:`REFERENCES`): the single and batched rows of the QP allocators on daqp (its
    single rows against a raw daqp.solve of the same QP), every exact-cone row against
    clarabel; e.g. "go1: qp-force/daqp, torque limits: the robot's own: 5.99x a raw
    daqp.solve of the same QP (35.1 us against 5.9 us; target <= 2)", and how many
    problems were solved where not all were."""
    lines = []
    for r in table.itertuples(index=False):
        if not r.reference or not math.isfinite(r.median_vs_reference):
            continue
        if r.reference != "solver=clarabel" and r.solver != "daqp":
            continue
        target, what = REFERENCES[r.reference]
        settings = "" if r.settings == DEFAULT_SETTINGS else f":{r.settings}"
        path = " allocate_batch per instant" if r.path == "batched" else ""
        found = "" if r.found else f"; only {r.found_share:.0%} of the problems solved"
        lines.append(f"{r.scenario}: {r.allocator}{settings}/{r.solver}{path}{_bounds_label(r)}: "
                     f"{r.median_vs_reference:.2f}x {what} ({r.runtime_median_us:.1f} us against "
                     f"{r.reference_median_us:.1f} us; target <= {target:g}{found})")
    return lines
