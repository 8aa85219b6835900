"""Energy metrics of allocators over one gait cycle, for ``footforce bench energy`` and
the sweeps: configs (x named gaits) x allocators x solvers x mu -> ``energy.csv``
(docs/reports.md; one row per entry, as in qpbenchmark), one row per (config, allocator,
solver, settings, mu, bounds), the metrics of :mod:`footforce.benchmarks.energy`; a config
walked in a named gait is the ``config`` ``LABEL/GAIT`` (:mod:`footforce.benchmarks.gaits`).

Every problem gets the run's :class:`~footforce.benchmarks.defaults.Bounds`, recorded in
each row as ``fz_min_N``, ``fz_max_N``, ``torque_limit_Nm`` (key columns: another bound is
another row; ``torque_limit="robot"``: each robot's own per-joint limits, an empty
``torque_limit_Nm``), and each robot's own Joule weights (``min-joule``, ``qp-joule``); the
Joule-loss column uses each robot's own motors. Failures are rows (``found`` false, ``error`` says why), never a lost run;
rows already in a report are skipped by key unless ``rerun`` (and returned marked
``cached``); every write is atomic, one per finished row (an interrupted run keeps them). Allocators are given as specs
(:mod:`footforce.benchmarks.specs`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from footforce import dynamics
from footforce.allocation.problem import check_scalars
from footforce.benchmarks.defaults import BOUND_COLUMNS, ENERGY_ALLOCATORS, MU, Bounds
from footforce.benchmarks.energy import energy_report
from footforce.benchmarks.gaits import check_gaits, gait_label, load_in_gait
from footforce.benchmarks.problems import allocate_trajectory, wrench_residuals
from footforce.benchmarks.reports import (Schema, describe_failures, ensure_folder, merge_rows, read_existing,
                                          this_call, write_report)
from footforce.benchmarks.specs import Entry, expand_allocators
from footforce.errors import ConfigError, FootforceError, ProblemError

#: the energy metrics of :meth:`benchmarks.energy.EnergyReport.as_row`, with their dtypes
METRIC_COLUMNS = {
    "power_W": "float64",
    "positive_power_W": "float64",
    "joule_power_W": "float64",
    "cost_of_transport": "float64",
    "peak_force_N": "float64",
    "peak_normal_force_N": "float64",
    "peak_tangential_force_N": "float64",
    "peak_torque_j1_Nm": "float64",
    "peak_torque_j2_Nm": "float64",
    "peak_torque_j3_Nm": "float64",
    "outside_pyramid_share": "float64",
    "outside_cone_share": "float64",
    "negative_normal_share": "float64",
}
#: outcome columns of an energy row: every instant OPTIMAL?, why not, share OPTIMAL,
#: worst ||C F - W||_inf over the cycle [N or N m]
#: found / solved_share: every / the share of instants solved (OPTIMAL or INADMISSIBLE);
#: ok_share: the share OPTIMAL (solved and admissible)
OUTCOME_COLUMNS = {"found": "bool", "error": "string", "solved_share": "float64", "ok_share": "float64",
                   "max_wrench_residual": "float64"}

ENERGY = Schema(
    {"config": "string", "allocator": "string", "solver": "string", "settings": "string", "mu": "float64",
     **BOUND_COLUMNS, **OUTCOME_COLUMNS, **METRIC_COLUMNS},
    keys=("config", "allocator", "solver", "settings", "mu", *BOUND_COLUMNS),
)


def energy_row(trajectory, allocator, mu: float | None, bounds: Bounds = Bounds()) -> dict:
    """Outcome and energy metrics of ``allocator`` over one cycle of ``trajectory``, every
    instant's problem with friction ``mu`` and ``bounds``.

    The metrics are NaN when an instant failed without a fallback (its forces are zeros,
    so a cycle average would mean nothing); ``found`` is true only if every instant is
    solved (OPTIMAL, or INADMISSIBLE: the equilibrium met, a constraint broken -- the
    violation shares say how often). A :class:`FootforceError` from the allocator (e.g. a singular leg Jacobian)
    is the row's ``error``.
    """
    try:
        result = allocate_trajectory(trajectory, allocator, mu=mu, bounds=bounds)
    except FootforceError as exc:
        return failed_energy_row(f"{type(exc).__name__}: {exc}")
    return result_row(trajectory, result, mu)


def result_row(trajectory, result, mu: float | None) -> dict:
    """Outcome and energy metrics of a :class:`~allocation.BatchAllocation` over
    ``trajectory`` (the rules of :func:`energy_row`)."""
    nan_metrics = dict.fromkeys(METRIC_COLUMNS, math.nan)
    solved = result.solved_mask  # OPTIMAL or INADMISSIBLE: the metrics mean something
    forces = np.asarray(result.forces)
    usable = all(s.solved or s.is_fallback for s in result.status)
    metrics = energy_report(trajectory, forces, mu=mu).as_row() if usable else nan_metrics
    return {
        "found": bool(solved.all()),
        "error": describe_failures(result.status, result.reason, trajectory.t),
        "solved_share": float(solved.mean()),
        "ok_share": float(result.ok_mask.mean()),
        "max_wrench_residual": float(wrench_residuals(trajectory, forces).max()),
        **{k: metrics[k] for k in METRIC_COLUMNS},
    }


def failed_energy_row(error: str) -> dict:
    """Outcome and metric columns of a row whose allocation could not run."""
    return {"found": False, "error": error, "solved_share": 0.0, "ok_share": 0.0, "max_wrench_residual": math.nan,
            **dict.fromkeys(METRIC_COLUMNS, math.nan)}


def energy_rows(config: dynamics.Config, jobs: Iterable[tuple[Entry, float]], overrides: dict | None = None,
                bounds: Bounds = Bounds()) -> Iterator[dict]:
    """``config`` (with ``overrides``) walked once, then one row per (entry, mu) of
    ``jobs``, yielded as it is computed: the entry's key columns, ``mu`` and
    :func:`energy_row` (with ``bounds``). A FootforceError from the overrides or the walk
    (a bad value) is every row's error."""
    try:
        trajectory, error = dynamics.walk(config.with_overrides(overrides) if overrides else config), ""
    except FootforceError as exc:
        trajectory, error = None, f"{type(exc).__name__}: {exc}"
    for entry, mu in jobs:
        yield {**entry.keys, "mu": mu,
               **(failed_energy_row(error) if trajectory is None else energy_row(trajectory, entry.build(), mu, bounds))}


def run_energy(
    configs: Sequence = ("paper",),
    allocators: Sequence = ENERGY_ALLOCATORS,
    mus: Sequence[float] = (MU,),
    solvers: Sequence[str] | None = None,
    out: str | Path | None = "out/bench",
    rerun: bool = False,
    progress: bool = True,
    *,
    bounds: Bounds = Bounds(),
    gaits: Sequence[str] | None = None,
) -> pd.DataFrame:
    """Energy metrics of every (config, gait, allocator, solver, settings, mu) over one
    gait cycle, every problem with ``bounds``; with ``out`` merged into ``out/energy.csv``.

    ``configs``: preset names, TOML paths or :class:`dynamics.Config` objects (their
    ``config`` column is the name given, or ``Config.name``). ``gaits``: named gaits
    every config (a name or path then) must have, each walked: the ``config`` column is
    ``LABEL/GAIT`` (LABEL the name given), as ``Config.name`` is for ``load_config(...,
    gait=GAIT)``; ``"default"`` is the config as it loads without one (``LABEL``); None:
    each config as it loads. A config that loads but cannot walk (e.g. a body height
    beyond the leg's reach) gives failed rows; an unknown config, gait, allocator, option
    or solver raises before anything runs. Rows already in the report are skipped unless
    ``rerun``. Returns the rows this call asked for, computed now or found in the report,
    as the :data:`ENERGY` table plus the column :data:`CACHED` (True: found in the
    report, not computed).
    """
    mus = [float(m) for m in mus]
    for mu in mus:
        check_scalars(mu, 0.0, math.inf)  # mu > 0, finite
    if not isinstance(bounds, Bounds):
        raise ProblemError(f"bounds must be a footforce.benchmarks.defaults.Bounds, got {bounds!r}")
    entries = expand_allocators(allocators, solvers)
    loaded = _load_configs(configs, gaits)
    path = ensure_folder(out) / "energy.csv" if out is not None else None
    existing, done = read_existing(path, ENERGY, rerun)
    key = {label: {(entry, mu): ENERGY.key_of({"config": label, **entry.keys, "mu": mu, **bounds.columns()})
                   for entry in entries for mu in mus} for label, _ in loaded}
    todo = {label: [job for job, k in key[label].items() if k not in done] for label in key}
    bar = tqdm(total=sum(map(len, todo.values())), desc="bench energy", disable=not progress, leave=False)
    for label, config in loaded:
        bar.set_postfix_str(label)
        for row in energy_rows(config, todo[label], bounds=bounds):
            existing = merge_rows(existing, pd.DataFrame([{"config": label, **bounds.columns(), **row}]), ENERGY)
            if path is not None:  # one atomic write per row: an interrupted run keeps every finished row
                write_report(existing, path, ENERGY)
            bar.update()
    bar.close()
    if path is not None:  # also when every row was there already
        write_report(existing, path, ENERGY)
    return this_call(existing, ENERGY, (k for mine in key.values() for k in mine.values()), done)


def _load_configs(configs: Sequence, gaits: Sequence[str] | None) -> list[tuple[str, dynamics.Config]]:
    """(``config`` column, config) of every config in every gait of ``gaits`` (None: as
    it loads), every gait checked (:func:`~footforce.benchmarks.gaits.check_gaits`) before
    any robot is built; a :class:`dynamics.Config` object cannot take a gait (ConfigError)."""
    if gaits is None:
        return [(c.name, c) if isinstance(c, dynamics.Config)
                else (str(c), dynamics.load_config(c, warn_unphysical=False)) for c in configs]
    for c in configs:
        if isinstance(c, dynamics.Config):
            raise ConfigError(f"gaits {list(gaits)} need each config as a preset name or TOML path; "
                              f"{c.name!r} is a Config already loaded in its gait")
        check_gaits(c, gaits)
    return [(gait_label(str(c), g), load_in_gait(c, g, warn_unphysical=False)) for c in configs
            for g in dict.fromkeys(gaits)]
