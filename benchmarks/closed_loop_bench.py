"""The closed-loop comparison, for ``footforce bench closed-loop``: configs x gaits x
allocators x solvers x mu x pushes, each walked by :func:`~footforce.control.simulation.simulate`,
into ``closed_loop.csv`` (docs/reports.md): one row per (config, gait, allocator, solver,
settings, mu, push, cycles) with the columns of the run's summary that compare allocators.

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
from footforce.benchmarks.reports import Schema, ensure_folder, merge_rows, read_existing, this_call, write_report
from footforce.benchmarks.specs import Entry, expand_allocators
from footforce.control.simulation import WRENCH_AXES, _check_push, default_gait, simulate
from footforce.dynamics.config import gait_names
from footforce.errors import ConfigError, FootforceError

#: the ``gait`` column of a run in the config's own ``[gait]`` (no named gait)
OWN_GAIT = "default"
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
    {"config": "string", "gait": "string", "allocator": "string", "solver": "string", "settings": "string",
     "mu": "float64", "push_N": "float64", "cycles": "int64", "error": "string", **SUMMARY_COLUMNS},
    keys=("config", "gait", "allocator", "solver", "settings", "mu", "push_N", "cycles"),
)


def closed_loop_row(config: str, gait: str, entry: Entry, mu: float, push: float, cycles: int) -> dict:
    """The :data:`CLOSED_LOOP` columns of one run (key columns included): the summary's
    values, or a FootforceError that kept it from running as ``error``."""
    keys = {"config": config, "gait": gait, **entry.keys, "mu": mu, "push_N": push, "cycles": cycles}
    options = dict(entry.spec.options) | ({"solver": entry.solver} if entry.solver and entry.spec.takes_solver else {})
    try:
        summary = simulate(config, entry.spec.name, cycles=cycles, mu=mu, allocator_options=options, progress=False,
                           gait=None if gait == OWN_GAIT else gait, push=push).summary
    except FootforceError as exc:
        failed = {c: math.nan for c in SUMMARY_COLUMNS} | {"fell": True, "failure": "", "steps": 0,
                                                           "alloc_not_optimal": 0, "alloc_fallbacks": 0,
                                                           "torque_limit_hits": 0}
        return {**keys, "error": f"{type(exc).__name__}: {exc}", **failed}
    return {**keys, "error": "", **{c: summary[c] for c in SUMMARY_COLUMNS}}


def _gaits_of(config: str, gaits: Sequence[str] | None) -> list[str]:
    """The gaits to walk ``config`` in: ``gaits`` (each a named gait of it, else
    ConfigError), or its default (:func:`~footforce.control.simulation.default_gait`)."""
    if gaits is None:
        return [default_gait(config) or OWN_GAIT]
    named = gait_names(config)
    for gait in gaits:
        if gait != OWN_GAIT and gait not in named:
            raise ConfigError(f"config {config!r} has no gait {gait!r}; it has {named + [OWN_GAIT]}")
    return list(gaits)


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
) -> pd.DataFrame:
    """Walk every (config, gait, allocator, solver, settings, mu, push) for ``cycles``
    cycles in MuJoCo; with ``out`` merged into ``out/closed_loop.csv``.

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
    entries = expand_allocators(allocators, solvers)
    runs = [(str(c), g) for c in configs for g in _gaits_of(str(c), gaits)]
    path = ensure_folder(out) / "closed_loop.csv" if out is not None else None
    existing, done = read_existing(path, CLOSED_LOOP, rerun)
    jobs = {CLOSED_LOOP.key_of({"config": c, "gait": g, **e.keys, "mu": mu, "push_N": p, "cycles": cycles}):
            (c, g, e, mu, p) for c, g in runs for e in entries for mu in mus for p in pushes}
    todo = [job for key, job in jobs.items() if key not in done]
    with tqdm(total=len(todo), desc="bench closed-loop", disable=not progress, leave=False) as bar:
        for config, gait, entry, mu, push in todo:
            bar.set_postfix_str(f"{config}/{gait} {entry.spec.name}")
            row = closed_loop_row(config, gait, entry, mu, push, cycles)
            existing = merge_rows(existing, pd.DataFrame([row]), CLOSED_LOOP)
            if path is not None:  # one atomic write per run: a crash loses at most one run
                write_report(existing, path, CLOSED_LOOP)
            bar.update(1)
    if path is not None:  # also when every row was there already
        write_report(existing, path, CLOSED_LOOP)
    return this_call(existing, CLOSED_LOOP, jobs, done)
