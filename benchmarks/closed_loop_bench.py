"""The closed-loop comparison, for ``footforce bench closed-loop``: configs x gaits x
controllers (x allocators x solvers for the trunk controller) x mu x pushes, each walked by
:func:`~footforce.control.simulation.simulate`, into ``closed_loop.csv`` (docs/reports.md):
one row per (config, gait, controller, allocator, solver, settings, mu, push, cycles) with
the columns of the run's summary that compare allocators. The ``mpc`` controller's rows
(``simulate(controller="mpc")``, the default :class:`~footforce.control.mpc_controller.MPCSettings`)
are one per (config, gait, mu, push): allocator :data:`MPC_ALLOCATOR`, solver its backend.
A report written before the ``controller`` column is read as the trunk controller's.
:func:`largest_pushes` gives the largest push survived per run.

Rows are resumable as in ``energy.csv`` (:mod:`footforce.benchmarks.energy_bench`): rows
already in the report are skipped by key unless ``rerun`` (and returned marked
``cached``); every write is atomic, one per run. A run that cannot start (a
:class:`~footforce.errors.FootforceError`, e.g. a body height the legs cannot reach) is a
row with its ``error``, ``fell`` true and the metrics empty. Allocators are specs
(:mod:`footforce.benchmarks.specs`); :func:`simulate`'s default for the ``qp-*`` ones
(``fallback="soft"``) applies unless the spec sets it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd
from tqdm.auto import tqdm

from footforce.benchmarks.defaults import CLOSED_LOOP_ALLOCATORS, MU
from footforce.benchmarks.reports import (Schema, ensure_folder, key_set, merge_rows, read_existing, read_report,
                                          this_call, write_report)
from footforce.benchmarks.specs import Entry, expand_allocators
from footforce.control.mpc_controller import MPCSettings
from footforce.benchmarks.gaits import OWN_GAIT, check_gaits
from footforce.control.simulation import (WRENCH_AXES, _check_push, check_controller, default_gait, push_recovered,
                                          simulate)
from footforce.errors import ConfigError, FootforceError

#: the summary columns a row keeps (:meth:`~footforce.control.simulation.SimulationResult.summary`), with dtypes
SUMMARY_COLUMNS = {
    "planned_distance_m": "float64", "distance_m": "float64", "distance_ratio": "float64",
    "fell": "bool", "fell_at_s": "float64", "failure": "string", "push_recovered": "boolean",
    "slip_total_m": "float64", "slip_max_per_stance_m": "float64",
    "roll_max_deg": "float64", "pitch_max_deg": "float64",
    "alloc_not_optimal": "int64", "alloc_fallbacks": "int64",
    **{f"shortfall_{stat}_{axis}_{unit}": "float64" for stat in ("max", "mean") for axis, unit in WRENCH_AXES},
    "torque_limit_hits": "int64", "energy_mech_J": "float64", "energy_joule_J": "float64",
    "cost_of_transport": "float64", "steps": "int64",
}
CLOSED_LOOP = Schema(
    {"config": "string", "gait": "string", "controller": "string", "allocator": "string", "solver": "string",
     "settings": "string", "mu": "float64", "push_N": "float64", "cycles": "int64", "error": "string",
     **SUMMARY_COLUMNS},
    keys=("config", "gait", "controller", "allocator", "solver", "settings", "mu", "push_N", "cycles"),
)
#: the ``controller`` of a row without one (a report written before the column)
DEFAULT_CONTROLLER = "trunk"
#: the ``allocator`` of the MPC's rows: the summary's (the MPC's name, its objective ||F||^2)
MPC_ALLOCATOR = "mpc-force"
#: the columns of a report of the release before the ``controller`` and ``push_recovered`` columns
_BEFORE_CONTROLLER = Schema({c: d for c, d in CLOSED_LOOP.columns.items() if c not in ("controller", "push_recovered")},
                            keys=tuple(k for k in CLOSED_LOOP.keys if k != "controller"))


def closed_loop_row(config: str, gait: str, entry: Entry | None, mu: float, push: float, cycles: int) -> dict:
    """The :data:`CLOSED_LOOP` columns of one run (key columns included): the summary's
    values, or a FootforceError that kept it from running as ``error``. ``entry`` None: the
    MPC's run (the robot settling on ``qp-force``)."""
    keys = {"config": config, "gait": gait, **_controller_keys(entry), "mu": mu, "push_N": push, "cycles": cycles}
    run = dict(cycles=cycles, mu=mu, progress=False, gait=None if gait == OWN_GAIT else gait, push=push)
    try:
        if entry is None:
            summary = simulate(config, "qp-force", controller="mpc", **run).summary
        else:
            options = dict(entry.spec.options) | ({"solver": entry.solver} if entry.solver and entry.spec.takes_solver
                                                  else {})
            summary = simulate(config, entry.spec.name, allocator_options=options, **run).summary
    except FootforceError as exc:
        failed = {c: math.nan for c in SUMMARY_COLUMNS} | {"fell": True, "failure": "", "steps": 0,
                                                           "alloc_not_optimal": 0, "alloc_fallbacks": 0,
                                                           "torque_limit_hits": 0}
        return {**keys, "error": f"{type(exc).__name__}: {exc}", **failed}
    return {**keys, "error": "", **{c: summary[c] for c in SUMMARY_COLUMNS}}


def _controller_keys(entry: Entry | None) -> dict:
    """The controller, allocator, solver and settings keys of a trunk-controller entry, or
    of the MPC's run (None)."""
    if entry is None:
        return {"controller": "mpc", "allocator": MPC_ALLOCATOR, "solver": MPCSettings().solver, "settings": "default"}
    return {"controller": "trunk", **entry.keys}


def _read_closed_loop(path: Path | None, rerun: bool) -> tuple[pd.DataFrame, set]:
    """:func:`~footforce.benchmarks.reports.read_existing` of ``closed_loop.csv``; a report
    of the release before the ``controller`` column is the trunk controller's, its
    ``push_recovered`` by the rule (:func:`~footforce.control.simulation.push_recovered`)."""
    if path is None or not path.exists() or "controller" in path.open().readline().strip().split(","):
        return read_existing(path, CLOSED_LOOP, rerun)
    old = read_report(path, _BEFORE_CONTROLLER)
    recovered = [push_recovered(p, f, d) for p, f, d in zip(old.push_N, old.fell, old.distance_ratio)]
    table = CLOSED_LOOP.conform(old.assign(controller=DEFAULT_CONTROLLER, push_recovered=recovered))
    return table, (set() if rerun else key_set(table, CLOSED_LOOP))


def largest_pushes(table: pd.DataFrame) -> pd.DataFrame:
    """Per (config, gait, controller, allocator, solver, settings, mu, cycles) of a
    closed-loop table: ``largest_push_N``, the largest |push| [N] whose run was survived
    (``push_recovered``; NaN where none was), and ``pushes``, how many pushed runs there are."""
    pushed = table[table.push_N != 0]
    survived = pushed.push_recovered.astype("boolean").fillna(False).astype(bool)
    group = [k for k in CLOSED_LOOP.keys if k != "push_N"]
    largest = pushed.push_N.abs().where(survived).groupby([pushed[k] for k in group], dropna=False).max()
    counts = pushed.groupby(group, dropna=False).size()
    return pd.DataFrame({"largest_push_N": largest, "pushes": counts}).reset_index()


def _gaits_of(config: str, gaits: Sequence[str] | None) -> list[str]:
    """The gaits to walk ``config`` in: ``gaits`` (each a named gait of it, else
    ConfigError: :func:`~footforce.benchmarks.gaits.check_gaits`), or its default
    (:func:`~footforce.control.simulation.default_gait`)."""
    if gaits is None:
        return [default_gait(config) or OWN_GAIT]
    return check_gaits(config, gaits)


def run_closed_loop(
    configs: Sequence[str] = ("go1",),
    allocators: Sequence = CLOSED_LOOP_ALLOCATORS,
    gaits: Sequence[str] | None = None,
    cycles: int = 3,
    pushes: Sequence[float] = (0.0,),
    mus: Sequence[float] = (MU,),
    solvers: Sequence[str] | None = None,
    out: str | Path | None = "out/bench",
    rerun: bool = False,
    progress: bool = True,
    controllers: Sequence[str] = (DEFAULT_CONTROLLER,),
) -> pd.DataFrame:
    """Walk every (config, gait, controller, allocator, solver, settings, mu, push) for
    ``cycles`` cycles in MuJoCo; with ``out`` merged into ``out/closed_loop.csv``.
    ``controllers``: ``"trunk"`` (the trunk controller on every allocator) and/or ``"mpc"``
    (the convex MPC, one run per config, gait, mu and push).

    ``configs``: preset names or TOML paths; ``gaits``: named gaits (``[gaits.NAME]``, or
    ``"default"`` for the config's ``[gait]``) every config must have, None: each config's
    own default (trot where it has one); ``pushes`` [N]: lateral pushes for 0.1 s mid-run
    (0: none). An unknown config, gait, allocator, option or solver, or a bad mu, push or
    cycles, raises before anything runs. Returns the rows this call asked for, computed now
    or found in the report, as the :data:`CLOSED_LOOP` table plus the column ``cached``.
    """
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles <= 0:
        raise ConfigError(f"cycles must be a positive integer, got {cycles!r}")
    mus, pushes = [float(m) for m in mus], [float(p) for p in pushes]
    for mu in mus:
        if not (math.isfinite(mu) and mu > 0):
            raise ConfigError(f"mu must be a finite number > 0, got {mu!r}")
    for push in pushes:
        _check_push(push)
    for controller in controllers:
        check_controller(controller)
    entries = (expand_allocators(allocators, solvers) if "trunk" in controllers else []) + \
        ([None] if "mpc" in controllers else [])
    runs = [(str(c), g) for c in configs for g in _gaits_of(str(c), gaits)]
    path = ensure_folder(out) / "closed_loop.csv" if out is not None else None
    existing, done = _read_closed_loop(path, rerun)
    jobs = {CLOSED_LOOP.key_of({"config": c, "gait": g, **_controller_keys(e), "mu": mu, "push_N": p,
                                "cycles": cycles}):
            (c, g, e, mu, p) for c, g in runs for e in entries for mu in mus for p in pushes}
    todo = [job for key, job in jobs.items() if key not in done]
    with tqdm(total=len(todo), desc="bench closed-loop", disable=not progress, leave=False) as bar:
        for config, gait, entry, mu, push in todo:
            bar.set_postfix_str(f"{config}/{gait} {entry.spec.name if entry is not None else MPC_ALLOCATOR}")
            row = closed_loop_row(config, gait, entry, mu, push, cycles)
            existing = merge_rows(existing, pd.DataFrame([row]), CLOSED_LOOP)
            if path is not None:  # one atomic write per run: a crash loses at most one run
                write_report(existing, path, CLOSED_LOOP)
            bar.update(1)
    if path is not None:  # also when every row was there already
        write_report(existing, path, CLOSED_LOOP)
    return this_call(existing, CLOSED_LOOP, jobs, done)


def controller_table(table: pd.DataFrame) -> str:
    """A markdown table of a closed-loop table, one line per run without a push (config,
    gait, controller and allocator): distance share, fall, the largest push survived
    (:func:`largest_pushes`; ">=" where the largest push tried was survived, "none" where
    none was, empty without pushed runs), roll / pitch, slip, Joule loss and cost of
    transport (docs/closed-loop.md, "The convex MPC")."""
    keys = ["config", "gait", "controller", "allocator"]
    table = table.reset_index(drop=True)
    pushes = largest_pushes(table).groupby(keys).largest_push_N.max()
    tried = table[table.push_N != 0].assign(size=table.push_N.abs()).groupby(keys)["size"].max()
    lines = ["| robot | gait | controller | distance | fell | largest push survived | roll / pitch max [deg] "
             "| slip [mm] | Joule loss [J] | cost of transport |", "|---|---|---|---|---|---|---|---|---|---|"]
    for key, r in table[table.push_N == 0].set_index(keys).sort_index().iterrows():
        most = pushes.get(key)
        if key not in tried.index:
            most = ""
        elif pd.isna(most):
            most = "none"
        else:
            most = (">= " if most == tried[key] else "") + f"{most:g} N"
        name = "MPC" if key[2] == "mpc" else f"trunk, {key[3]}"
        lines.append(f"| {key[0]} | {key[1]} | {name} | {r.distance_ratio:.1%} | {'yes' if r.fell else 'no'} | {most} | "
                     f"{r.roll_max_deg:.2f} / {r.pitch_max_deg:.2f} | {r.slip_total_m * 1e3:.1f} | "
                     f"{r.energy_joule_J:.4g} | {r.cost_of_transport:.3f} |")
    return "\n".join(lines)
