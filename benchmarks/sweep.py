"""``footforce sweep GRID.toml``: a Cartesian grid over config keys, mu and allocators, run
on Dask distributed, one CSV row per (case, allocator, solver).

A grid file::

    description = "what the grid asks"      # optional
    config      = "paper"                   # preset or TOML file the cases start from (a
                                            # relative path is read beside the grid file), or
                                            # a list of them: ["paper", "go1", "a1", "solo12"]
    allocators  = ["min-force", "min-torque", "min-power"]   # NAME or NAME:KEY=VALUE,...
    gait        = "trot"                    # a named gait every config has, or a list of them
                                            # (optional; the config column is then CONFIG/GAIT)
    solver      = "daqp"                    # backend of the qp-* allocators (optional)
    mu          = [0.6]                     # friction coefficient(s) (default 0.6; or in [grid])

    [grid]                                  # every combination of these is one case
    "gait.foot_lateral_offset" = [0.13, 0.153, 0.17]
    "robot.trunk_mass"         = [0.297, 0.6]

A grid key is any config key (``dynamics.known_keys()``) or ``mu``; with several configs (or gaits)
every case runs on each of them (the ``[grid]`` table may then be left out: one case per
config and mu), and a key must suit every config (``robot.link_lengths`` is the DH
robot's, not a URDF robot's: a ConfigError naming the case). ``gait`` walks every config
in that named gait (``[gaits.NAME]``, a URDF robot's derived ones; ``"default"``: the
config as it loads), or in each of a list; the ``config`` column is then ``CONFIG/GAIT``,
as :attr:`dynamics.Config.name` (:mod:`footforce.benchmarks.gaits`). The gait is the
grid's, not a command-line flag's, as every other input of the experiment is: the file
alone says what its ``sweep.csv`` holds. The grid is validated whole before the first
case runs: every key, every config's gaits, every allocator spec and solver, every mu
(> 0), and every case's config, built from the base with the case's values
(:meth:`dynamics.Config.with_overrides` checks each value's type and range); the first
bad one is a :class:`~footforce.errors.ConfigError` naming the key, the value and the
case. What only the walk can find (e.g. a body height beyond the leg's reach) makes that
case's rows carry the error, and the rest of the sweep goes on;
:attr:`SweepResult.failed` counts such rows.

Each case (one config: walk once, then every allocator on it) is one Dask task. Rows
already in ``OUT/sweep.csv`` are skipped by key, so an interrupted sweep resumes where it
stopped; results are merged into the CSV atomically every few seconds as they arrive.
Columns: ``config``, one per grid key (named by the key, SI units as in the config
files; list values as JSON text), ``mu``, ``allocator``, ``solver`` (the keys), then the
energy rows of ``footforce bench energy`` and ``case_time_s``.
"""

from __future__ import annotations

import difflib
import itertools
import json
import math
import signal
import time
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from footforce import dynamics
from footforce._optional import require
from footforce.benchmarks.energy_bench import METRIC_COLUMNS, OUTCOME_COLUMNS, energy_rows, failed_energy_row
from footforce.benchmarks.gaits import check_gaits, gait_label, load_in_gait
from footforce.benchmarks.reports import Schema, ensure_folder, merge_rows, read_existing, write_atomic, write_report
from footforce.benchmarks.specs import Entry, expand_allocators
from footforce.errors import ConfigError

GRID_KEYS = ("description", "config", "gait", "allocators", "solver", "mu", "grid")
DEFAULT_ALLOCATORS = ("min-force", "min-torque", "min-power")
DEFAULT_MU = 0.6  # friction coefficient of the QPs and of the friction-share columns
GRIDS_DIR = Path(__file__).parent / "grids"
WRITE_EVERY_S = 5.0


@dataclass(frozen=True)
class Grid:
    """A validated sweep grid (see the module docstring); :func:`load_grid` reads one."""

    name: str
    configs: tuple[str, ...]  # presets or TOML files the cases start from (the ``config`` column)
    axes: dict[str, list]  # config key -> values (in file order)
    mus: list[float]
    allocators: tuple[str, ...]
    solver: str | None = None
    description: str = ""
    folder: Path | None = None  # the grid file's folder: a relative TOML config is read from there
    gaits: tuple[str, ...] = ()  # named gaits every config walks (the grid's ``gait``); none: as each loads

    def config_path(self, name: str) -> str:
        """Where a config of :attr:`configs` is read from: a relative ``.toml`` path beside
        the grid file (as a config's relative ``base`` is beside that config), else ``name``
        (a preset, or an absolute path)."""
        if self.folder is not None and name.endswith(".toml") and not Path(name).expanduser().is_absolute():
            return str(self.folder / name)
        return name

    @cached_property
    def entries(self) -> list[Entry]:
        """The (allocator, solver, settings) combinations each case runs, validated
        (:func:`benchmarks.specs.expand_allocators`; ``solver`` for the ``qp-*`` ones)."""
        return expand_allocators(self.allocators, [self.solver] if self.solver else None)

    @cached_property
    def bases(self) -> dict[str, dynamics.Config]:
        """The configs the cases start from, by their ``config`` column: the name as given,
        ``NAME/GAIT`` in each of :attr:`gaits` (their leg's unphysical inertia not warned
        of). Every config's gaits are checked before the first robot is built."""
        for name in self.configs if self.gaits else ():
            try:
                check_gaits(self.config_path(name), self.gaits)
            except ConfigError as exc:
                raise ConfigError(f"grid {self.name!r}: {exc}") from None
        return {gait_label(name, gait): load_in_gait(self.config_path(name), gait, warn_unphysical=False)
                for name in self.configs for gait in self.gaits or (None,)}

    @property
    def base(self) -> dynamics.Config:
        """The first of :attr:`bases` (the only one of a one-config grid without gaits)."""
        return next(iter(self.bases.values()))

    @cached_property
    def cases(self) -> tuple[Case, ...]:
        """Every case of the Cartesian product (configs x grid values x mu), in grid order,
        its config built (and so validated) now; ConfigError naming the grid, the case and
        the bad key and value."""
        keys = list(self.axes)
        cases = []
        for label, base in self.bases.items():
            for values in itertools.product(*(self.axes[k] for k in keys)):
                overrides = dict(zip(keys, values))
                try:
                    config = base.with_overrides(overrides) if overrides else base
                except ConfigError as exc:
                    case = ", ".join([f"config = {json.dumps(label)}"] * (len(self.bases) > 1)
                                     + [f"{k} = {json.dumps(v)}" for k, v in overrides.items()])
                    raise ConfigError(f"grid {self.name!r}, case {case}: {exc}") from None
                cases += [Case(label, overrides, mu, config) for mu in self.mus]
        return tuple(cases)

    def schema(self) -> Schema:
        """The report schema: keys config, the grid keys, mu, allocator, solver, settings."""
        axes = {key: _axis_dtype(values) for key, values in self.axes.items()}
        keys = ("config", *axes, "mu", "allocator", "solver", "settings")
        columns = {"config": "string", **axes, "mu": "float64", "allocator": "string", "solver": "string",
                   "settings": "string",
                   **OUTCOME_COLUMNS, **METRIC_COLUMNS, "case_time_s": "float64"}
        return Schema(columns, keys)

    def key_values(self, case: Case) -> dict:
        """The key columns of a case (list values as JSON text)."""
        row = {"config": case.label}
        for key, value in case.overrides.items():
            row[key] = _encode(value, _axis_dtype(self.axes[key]))
        row["mu"] = float(case.mu)
        return row


@dataclass(frozen=True)
class Case:
    """One point of a grid: the config it starts from, its config values, its friction
    coefficient, and that config with those values."""

    label: str  # the base config's name as the grid gives it, /GAIT in a named gait (the ``config`` column)
    overrides: dict  # config key -> value
    mu: float
    config: dynamics.Config


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _axis_dtype(values: list) -> str:
    return "float64" if all(_is_number(v) for v in values) else "string"


def _encode(value, dtype: str):
    if dtype == "float64":
        return float(value)
    return value if isinstance(value, str) else json.dumps(value)


def parse_grid(data: dict, name: str = "grid", folder: str | Path | None = None) -> Grid:
    """A :class:`Grid` from a parsed TOML table, validated whole (the module docstring):
    ConfigError naming any bad key, value or case; AllocatorNotFound / SolverNotFound /
    ProblemError for an allocator, solver or option that does not exist. ``folder``: where
    a relative TOML config is read from (the grid file's folder; None: the current one)."""
    unknown = [k for k in data if k not in GRID_KEYS]
    if unknown:
        raise ConfigError(f"unknown key {unknown[0]!r} in grid {name!r}; a grid file may have {list(GRID_KEYS)}")
    configs = data.get("config", "paper")
    configs = configs if isinstance(configs, list) else [configs]
    if not configs or not all(isinstance(c, str) and c for c in configs):
        raise ConfigError(f"config in grid {name!r} must be a preset name or TOML path, or a list of them, "
                          f"got {data.get('config')!r}")
    if len(set(configs)) < len(configs):
        raise ConfigError(f"config in grid {name!r} repeats a config: {configs!r}")
    gaits = data.get("gait", [])
    gaits = gaits if isinstance(gaits, list) else [gaits]
    if not all(isinstance(g, str) and g for g in gaits) or len(set(gaits)) < len(gaits) or ("gait" in data and not gaits):
        raise ConfigError(f"gait in grid {name!r} must be a named gait or a list of different ones, "
                          f"got {data.get('gait')!r}")
    grid = data.get("grid", {})
    if not isinstance(grid, dict) or not (grid or len(configs) * max(1, len(gaits)) > 1):
        raise ConfigError(f"grid {name!r} needs a [grid] table of 'section.key' = [values, ...] "
                          f"(or a list of several configs or gaits)")
    known = set(dynamics.known_keys())
    axes, mus = {}, data.get("mu", [DEFAULT_MU])
    for key, values in grid.items():
        if isinstance(values, dict):  # [grid.gait] step_height = [...] reads as a sub-table
            raise ConfigError(f"grid key {key!r} in {name!r} is a table; quote dotted keys: \"{key}.<name>\" = [...]")
        if key != "mu" and key not in known:
            raise ConfigError(f"unknown grid key {key!r} in {name!r}; known: mu, {', '.join(sorted(known))}")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"grid key {key!r} in {name!r} must be a non-empty list of values, got {values!r}")
        texts = [json.dumps(v) for v in values]
        if len(set(texts)) < len(texts):
            raise ConfigError(f"grid key {key!r} in {name!r} repeats a value: {values!r}")
        if key == "mu":
            if "mu" in data:
                raise ConfigError(f"grid {name!r} gives mu both at the top and in [grid]; keep one")
            mus = values
        else:
            axes[key] = values
    mus = mus if isinstance(mus, list) else [mus]
    for mu in mus:
        if not (_is_number(mu) and math.isfinite(mu) and mu > 0):
            raise ConfigError(f"mu in grid {name!r} must be positive numbers, got {mu!r}")
    allocators = data.get("allocators", list(DEFAULT_ALLOCATORS))
    if isinstance(allocators, str):
        allocators = [allocators]
    if not allocators or not all(isinstance(a, str) for a in allocators):
        raise ConfigError(f"allocators in grid {name!r} must be a list of names, got {allocators!r}")
    solver = data.get("solver")
    if solver is not None and not isinstance(solver, str):
        raise ConfigError(f"solver in grid {name!r} must be a solver name, got {solver!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"description in grid {name!r} must be text, got {description!r}")
    grid = Grid(name, tuple(configs), axes, mus, tuple(allocators), solver, description,
                Path(folder) if folder is not None else None, tuple(gaits))
    grid.entries  # noqa: B018 -- an unknown allocator, option or solver fails now, not in some case
    grid.cases  # noqa: B018 -- the base config and every case's values too
    return grid


def shipped_grids() -> list[str]:
    """The names of the grids in :data:`GRIDS_DIR` (``footforce sweep NAME``)."""
    return sorted(p.stem for p in GRIDS_DIR.glob("*.toml"))


def load_grid(path: str | Path) -> Grid:
    """Read and validate a grid TOML file (a bare name is looked up in benchmarks/grids);
    a relative TOML config in it is read beside the file. ConfigError for a file that
    does not exist, naming the shipped grids closest to it."""
    path = Path(path)
    if not path.exists() and (GRIDS_DIR / path.with_suffix(".toml").name).exists():
        path = GRIDS_DIR / path.with_suffix(".toml").name
    if not path.exists():
        close = difflib.get_close_matches(path.stem, shipped_grids(), n=3, cutoff=0.6)
        hint = f"did you mean {' or '.join(close)}? " if close else ""
        raise ConfigError(f"no grid file {str(path)!r} and no shipped grid {path.stem!r}; {hint}"
                          f"shipped grids: {', '.join(shipped_grids())}")
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"grid {str(path)!r} is not valid TOML: {exc}") from exc
    except OSError as exc:
        raise ConfigError(f"cannot read grid {str(path)!r}: {exc.strerror}") from exc
    return parse_grid(data, path.stem, path.parent)


# --------------------------------------------------------------------------- one case


def run_case(config: dynamics.Config, mu: float, entries: list) -> list[dict]:
    """The rows of one case, :func:`benchmarks.energy_bench.energy_rows` of its ``config`` (a
    walk that fails is every row's error), with ``case_time_s`` [s]. Runs on a Dask
    worker; the config travels with the task, so workers need no access to the grid's
    files."""
    start = time.perf_counter()
    rows = list(energy_rows(config, [(entry, mu) for entry in entries]))
    elapsed = time.perf_counter() - start
    return [{**row, "case_time_s": elapsed} for row in rows]


def failed_row(error: str) -> dict:
    """Outcome and metric columns of a case that did not run."""
    return {**failed_energy_row(error), "case_time_s": math.nan}


# --------------------------------------------------------------------------- the sweep


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the whole report, and this run's counts."""

    table: pd.DataFrame
    path: Path
    computed: int  # rows computed by this run
    skipped: int  # rows already in the report
    elapsed_s: float
    files: list[Path] = field(default_factory=list)

    @property
    def failed_rows(self) -> pd.DataFrame:
        """The report's rows without a result: an ``error`` and no ``power_W`` (the walk
        or the allocator raised, the task died, or an instant failed with no fallback).
        Rows of earlier runs count too: they are part of the report."""
        table = self.table
        return table[(table.error != "") & table.power_W.isna()]

    @property
    def failed(self) -> int:
        """How many rows of the report have no result (:attr:`failed_rows`); the CLI
        exits 4 when this is not 0."""
        return len(self.failed_rows)

    def summary(self, numerator: str = "min-power", denominator: str = "min-force") -> str:
        lines = [f"{self.computed} rows computed, {self.skipped} already in {self.path} "
                 f"({self.elapsed_s:.1f} s); {self.failed} rows without a result"]
        if self.failed:
            first = self.failed_rows.iloc[0]
            keys = self.table.columns[: list(self.table.columns).index("found")]  # the key columns
            lines.append("first: " + ", ".join(f"{k} = {first[k]}" for k in keys) + f": {first.error}")
        ratio = power_ratio(self.table, numerator, denominator)
        if ratio is not None and ratio.notna().any():
            r = ratio.dropna()
            lines.append(f"{numerator}/{denominator} power ratio: {r.min():.3f} .. {r.max():.3f}; "
                         f"{numerator} is the lower in {int((r < 1).sum())} of {len(r)} cases")
        return "\n".join(lines)


def dask_setup(worker) -> None:
    """Run by each local-cluster worker as it starts (a Dask preload): the worker ignores
    SIGINT. A Ctrl-C at the terminal reaches every process of the command; the command
    stops the workers itself and says so in one line, where each worker would otherwise
    print its own KeyboardInterrupt traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def dask_client(distributed, workers: int, scheduler: str | None):
    """``with dask_client(...) as (client, cluster)``: a Dask client (``distributed``: the
    :mod:`dask.distributed` module) on ``scheduler`` if given (``cluster`` None), else on a
    new LocalCluster of ``workers`` single-threaded processes that ignore Ctrl-C
    (:func:`dask_setup`) and log only what is critical (a task's error comes back as its
    rows' error; a worker's complaint that the scheduler went first, when a run is
    stopped, is noise); both closed on exit. ConfigError when the scheduler cannot be
    reached."""
    import logging

    if scheduler:
        try:
            client, cluster = distributed.Client(scheduler, timeout="10s"), None
        except OSError as exc:
            raise ConfigError(f"cannot connect to the Dask scheduler {scheduler!r}: {exc}") from exc
    else:
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           dashboard_address=None, silence_logs=logging.CRITICAL,
                                           preload=[__name__])  # dask_setup: Ctrl-C is the command's
        client = distributed.Client(cluster)
    try:
        yield client, cluster
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    grid: str | Path | Grid,
    out: str | Path = "out/sweep",
    *,
    workers: int = 2,
    scheduler: str | None = None,
    rerun: bool = False,
    progress: bool = True,
    plot: bool = True,
) -> SweepResult:
    """Run every case of ``grid`` not yet in ``out/sweep.csv`` (all of them if
    ``rerun``) on Dask, merging rows into the CSV as they arrive; with ``plot`` also
    write ``out/ratio_A3_A1.png`` when the grid has min-power and min-force.

    The grid is validated whole (:func:`parse_grid`) and dask imported before anything is
    written. A case whose walk fails, or whose task raises something unexpected on the
    worker, is kept as rows with the error; :attr:`SweepResult.failed` counts them.
    """
    start = time.perf_counter()
    grid = grid if isinstance(grid, Grid) else load_grid(grid)
    if workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    distributed = require("dask.distributed", "footforce sweep", '"dask[distributed]"')
    schema = grid.schema()
    path = ensure_folder(out) / "sweep.csv"
    existing, done = read_existing(path, schema, rerun)

    tasks, skipped = [], 0  # (case, its key columns, entries to run)
    for case in grid.cases:
        keys = grid.key_values(case)
        todo = [e for e in grid.entries if schema.key_of({**keys, **e.keys}) not in done]
        skipped += len(grid.entries) - len(todo)
        if todo:
            tasks.append((case, keys, todo))

    computed = 0
    if tasks:
        pending: list[dict] = []
        last_write = time.perf_counter()
        with dask_client(distributed, workers, scheduler) as (client, _):
            try:
                futures = {
                    client.submit(run_case, case.config, case.mu, todo, pure=False): (keys, todo)
                    for case, keys, todo in tasks
                }
                bar = tqdm(total=len(futures), desc=f"sweep {grid.name}", unit="case", disable=not progress)
                for future in distributed.as_completed(futures):
                    keys, todo = futures.pop(future)
                    try:
                        rows = future.result()
                    except Exception as exc:  # noqa: BLE001 -- a worker-side bug is a row, not a lost sweep
                        rows = [{**e.keys, **failed_row(f"{type(exc).__name__}: {exc}")} for e in todo]
                    pending += [{**keys, **row} for row in rows]
                    computed += len(rows)
                    bar.update()
                    if time.perf_counter() - last_write > WRITE_EVERY_S:
                        existing = merge_rows(existing, pd.DataFrame(pending), schema)
                        write_report(existing, path, schema)
                        pending, last_write = [], time.perf_counter()
                bar.close()
            finally:  # also on Ctrl-C: keep what arrived
                if pending:
                    existing = merge_rows(existing, pd.DataFrame(pending), schema)
                write_report(existing, path, schema)
    elif not path.exists():
        write_report(existing, path, schema)
    result = SweepResult(existing, path, computed, skipped, time.perf_counter() - start, [path])
    if plot and {"min-power", "min-force"} <= set(existing.allocator) and (grid.axes or len(grid.mus) > 1):
        result.files.append(plot_power_ratio(existing, grid, path.parent / "ratio_A3_A1.png", base=grid.base.values))
    return result


# --------------------------------------------------------------------------- the plot


def power_ratio(table: pd.DataFrame, numerator: str = "min-power", denominator: str = "min-force") -> pd.Series | None:
    """power_W of ``numerator`` / ``denominator`` per case (indexed by the case keys), or
    None if the table lacks either."""
    if not {numerator, denominator} <= set(table.allocator):
        return None
    case_keys = [c for c in table.columns[: list(table.columns).index("allocator")]]
    powers = table.pivot_table(index=case_keys, columns="allocator", values="power_W", dropna=False, aggfunc="first")
    return powers[numerator] / powers[denominator]


def plot_power_ratio(table: pd.DataFrame, grid: Grid, path: str | Path, *, base: dict | None = None,
                     numerator: str = "min-power", denominator: str = "min-force") -> Path:
    """One panel per numeric grid key: the power ratio ``numerator``/``denominator``
    (approach 3 / approach 1 by default) against the key's value, one thin line per
    combination of the other keys (and config), the line through the first base config's
    values ``base`` (the ``paper`` preset) in bold; ratio 1 dashed: above it, approach 3 is not the most
    efficient. Writes a PNG atomically and returns its path."""
    import matplotlib.pyplot as plt  # the backend is the caller's (the CLI sets Agg)
    import matplotlib.ticker

    ratio = power_ratio(table, numerator, denominator).rename("ratio").reset_index()
    axes_keys = [k for k in grid.axes if _axis_dtype(grid.axes[k]) == "float64"]
    if len(grid.mus) > 1:
        axes_keys.append("mu")
    fig, panels = plt.subplots(1, max(1, len(axes_keys)), figsize=(4.2 * max(1, len(axes_keys)), 3.8),
                               sharey=True, constrained_layout=True, squeeze=False)
    for ax, key in zip(panels[0], axes_keys):
        others = [k for k in axes_keys if k != key]
        for (label, *values), group in ratio.groupby(["config", *others], dropna=False):  # a line never joins configs
            group = group.sort_values(key)
            at_base = base is not None and label == next(iter(grid.bases)) and all(
                np.isclose(v, base.get(k, np.nan)) for k, v in zip(others, values) if k != "mu")
            ax.plot(group[key], group["ratio"], color="C3" if at_base else "0.6", lw=2.2 if at_base else 0.7,
                    alpha=1.0 if at_base else 0.6, marker="o" if at_base else None, ms=4,
                    label="others at base config" if at_base else None, zorder=3 if at_base else 2)
            if len(grid.bases) > 1:  # which robot (and gait) each line is
                ax.annotate(label, (group[key].iloc[-1], group["ratio"].iloc[-1]), fontsize=7,
                            xytext=(3, 0), textcoords="offset points", va="center")
        if base is not None and key in base and _is_number(base[key]):
            ax.axvline(base[key], color="C0", lw=0.8, ls=":", label=f"base: {base[key]:g}")
        ax.axhline(1.0, color="k", lw=0.9, ls="--")
        ax.set_xlabel(key)
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(5))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    panels[0][0].set_ylabel(f"power {numerator} / {denominator}")
    r = ratio["ratio"].dropna()
    fig.suptitle(f"{grid.name}: approach 3 / approach 1 average power;\nbelow 1 in {int((r < 1).sum())} of {len(r)} cases",
                 fontsize=10)
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return Path(path)
