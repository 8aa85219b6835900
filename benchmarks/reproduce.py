"""The main job: the paper's Table 3 and Figures 5-10 from one config, with the true lower
bound and the friction-constrained QP variants beside them.

:func:`reproduce` is what ``footforce reproduce`` runs; a notebook calls the same function.
Table 3 is the paper robot's: its values are compared only on a config whose robot is
the ``paper`` preset's (:func:`is_paper_robot`; the gait, wrench and motors may differ).
On another robot (``go1``, a user's URDF or DH leg) the same tables come without them.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from footforce import dynamics
from footforce.allocation import get_allocator
from footforce.dynamics import LEG_NAMES
from footforce.dynamics.config import DH_KEYS
from footforce.benchmarks.energy_bench import result_row
from footforce.benchmarks.defaults import BOUND_COLUMNS, MU, Bounds
from footforce.benchmarks.energy import joint_torques
from footforce.benchmarks.gaits import check_gaits, load_in_gait
from footforce.benchmarks import figures
from footforce.benchmarks.problems import allocate_trajectory
from footforce.benchmarks.reports import Schema, ensure_folder, write_report
from footforce.errors import ConfigError, ProblemError

PAPER_TABLE3_W = {1: 0.0731, 2: 0.1551, 3: 0.0706}  # the paper's Table 3 [W]
APPROACHES = {1: "min-force", 2: "min-torque", 3: "min-power"}
EXTRA_ALLOCATORS = ("min-abs-power", "qp-force", "qp-torque", "qp-power")

TABLE3 = Schema(
    {"approach": "int64", "allocator": "string", "power_W": "float64", "paper_W": "float64", "rel_error": "float64",
     **BOUND_COLUMNS},
    keys=("approach",),
)
COMPARISON = Schema(
    {
        "allocator": "string",
        "approach": "string",
        "mu": "float64",
        **BOUND_COLUMNS,
        "power_W": "float64",
        "paper_W": "float64",
        "rel_error": "float64",
        "above_bound": "float64",
        "solved_share": "float64",
        "ok_share": "float64",
        "error": "string",
        "max_wrench_residual": "float64",
        "outside_pyramid_share": "float64",
        "outside_cone_share": "float64",
        "negative_normal_share": "float64",
    },
    keys=("allocator",),
)
#: per sample and leg: body-frame foot force [N] (zero on a swing leg, ``stance`` false)
FORCES = Schema(
    {"t_s": "float64", "allocator": "string", "leg": "string", "stance": "bool",
     "fx_N": "float64", "fy_N": "float64", "fz_N": "float64"},
    keys=("allocator", "leg", "t_s"),
)
#: per sample, leg and joint (1..3): eq. (10) joint torque [N m] and joint rate [rad/s]
TORQUES = Schema(
    {"t_s": "float64", "allocator": "string", "leg": "string", "joint": "int64", "stance": "bool",
     "tau_Nm": "float64", "thetadot_rad_s": "float64"},
    keys=("allocator", "leg", "joint", "t_s"),
)


def is_paper_robot(config: dynamics.Config) -> bool:
    """True if ``config``'s robot is the ``paper`` preset's, the robot of Table 3: a DH
    robot with the preset's link tables, trunk mass, hip spacing, mounting and knee
    branch (the gait, the wrench and the motors may differ)."""
    paper = dynamics.load_config("paper", warn_unphysical=False).values
    return all(config.values.get(key) == paper[key] for key in DH_KEYS)


def require_paper_robot(config: dynamics.Config) -> None:
    """:class:`~footforce.errors.ConfigError` unless ``config``'s robot is the paper's
    (``reproduce --check`` compares with Table 3, which exists for that robot only)."""
    if not is_paper_robot(config):
        raise ConfigError(f"--check compares with the paper's Table 3, which is the paper robot's; config "
                          f"{config.name!r} has another robot (run it without --check)")


@dataclass
class Reproduction:
    """Everything :func:`reproduce` computed: tables, per-sample forces and torques
    (N, 4, 3) per allocator, and the files it wrote (empty when ``out`` is None).
    ``paper_robot``: whether the tables carry Table 3's values (:func:`is_paper_robot`)."""

    trajectory: dynamics.Trajectory
    table3: pd.DataFrame
    comparison: pd.DataFrame
    forces: dict[str, np.ndarray]
    torques: dict[str, np.ndarray]
    files: list[Path] = field(default_factory=list)
    paper_robot: bool = True

    def summary(self) -> str:
        """The comparison as a printable table (the paper's columns only on its robot)."""
        shown = self.comparison.copy()
        cols = ["approach", "allocator", "power_W", *(["paper_W", "rel_error"] if self.paper_robot else []),
                "above_bound", "outside_pyramid_share", "solved_share"]
        shown = shown[cols].rename(
            columns={"rel_error": "vs paper", "above_bound": "vs LP bound", "outside_pyramid_share": "slip risk",
                     "solved_share": "solved"}
        )
        fmt = {
            "power_W": "{:.4f}".format,
            "paper_W": lambda v: "" if np.isnan(v) else f"{v:.4f}",
            "vs paper": lambda v: "" if np.isnan(v) else f"{v:+.2%}",
            "vs LP bound": lambda v: f"{v:+.1%}",
            "slip risk": lambda v: "" if np.isnan(v) else f"{v:.0%}",
            "solved": "{:.0%}".format,
        }
        r = self.comparison.iloc[0]
        limit = ("the robot's own" if np.isnan(r.torque_limit_Nm) else "none" if np.isinf(r.torque_limit_Nm)
                 else f"{r.torque_limit_Nm:g} N m")
        name = self.trajectory.config.name
        head = (f"Average mechanical power over one cycle, eq. (20) with thetadot ({name}, "
                f"mu = {r.mu:g}, {r.fz_min_N:g} <= fz <= {r.fz_max_N:g} N, torque limit {limit})")
        note = (
            "vs LP bound: above min-abs-power, the per-instant minimum of the same metric within the run's "
            "constraints (friction pyramid at mu, fz bounds, torque limit), an LP; the closed forms (approaches 1-3) "
            "are not held to those constraints and so can sit below it; "
            "slip risk: share of stance samples outside the friction pyramid; "
            "solved: share of samples whose forces meet the equilibrium, admissible (OPTIMAL) or not "
            "(INADMISSIBLE: outside the fz bounds, the friction cone or the torque limit); power is blank "
            "unless all are solved"
        )
        failures = [f"  {r.allocator}: {r.error}" for r in self.comparison.itertuples() if r.error]
        below = [f"approach {r.approach} ({r.allocator}) is {-r.above_bound:.1%} below the LP bound: its forces break "
                 f"the constraints the bound keeps (outside the pyramid on {r.outside_pyramid_share:.0%} of stance "
                 f"samples, pulling (fz < 0) on {r.negative_normal_share:.0%})"
                 for r in self.comparison.itertuples() if r.approach in ("1", "2", "3") and r.above_bound < 0]
        table = shown.to_string(index=False, formatters=fmt, na_rep="")
        paper = [] if self.paper_robot else [f"Table 3 is the paper robot's; {name} shown without it"]
        return "\n".join([head, *paper, table, note, *below,
                          *(["not solved everywhere:", *failures] if failures else [])])


def _tidy_forces(trajectory, name: str, forces: np.ndarray) -> pd.DataFrame:
    """Forces (N, 4, 3) [N] as :data:`FORCES`' columns, sample-major (write_report
    conforms and sorts them)."""
    n, legs = forces.shape[:2]
    return pd.DataFrame(
        {
            "t_s": np.repeat(trajectory.t, legs),
            "allocator": name,
            "leg": np.tile(LEG_NAMES, n),
            "stance": trajectory.stance.ravel(),
            "fx_N": forces[..., 0].ravel(),
            "fy_N": forces[..., 1].ravel(),
            "fz_N": forces[..., 2].ravel(),
        }
    )


def _tidy_torques(trajectory, name: str, tau: np.ndarray) -> pd.DataFrame:
    """Joint torques (N, 4, 3) [N m] as :data:`TORQUES`' columns, sample-major
    (write_report conforms and sorts them)."""
    n = len(trajectory.t)
    return pd.DataFrame(
        {
            "t_s": np.repeat(trajectory.t, 12),
            "allocator": name,
            "leg": np.tile(np.repeat(LEG_NAMES, 3), n),
            "joint": np.tile([1, 2, 3], 4 * n),
            "stance": np.repeat(trajectory.stance, 3, axis=1).ravel(),
            "tau_Nm": tau.ravel(),
            "thetadot_rad_s": trajectory.qd.ravel(),
        }
    )


def reproduce(
    config: str | Path | dynamics.Config = "paper",
    *,
    mu: float = MU,
    out: str | Path | None = None,
    qp_solver: str = "daqp",
    progress: bool = True,
    bounds: Bounds = Bounds(),
    gait: str | None = None,
) -> Reproduction:
    """Run approaches 1-3, the lower bound and the QP variants (at ``mu``) on one gait
    cycle of ``config``, every problem with ``bounds`` (fz bounds, torque limit; recorded
    in table3.csv and comparison.csv); with ``out`` write table3.csv, comparison.csv,
    forces.csv, torques.csv and fig05..fig10 PNGs there. Table 3's values fill
    ``paper_W`` and ``rel_error`` only on the paper's robot (:func:`is_paper_robot`), else
    they are empty (the paper's bounds are the defaults: fz >= 0, no other).

    ``gait``: a named gait of ``config`` (a preset name or TOML path then; one it lacks is
    a ConfigError before any work), the cycle walked :func:`dynamics.load_config`'s
    ``gait=`` and the summary's name ``CONFIG/GAIT``; None: the config as it loads."""
    if gait is not None:
        if isinstance(config, dynamics.Config):
            raise ConfigError(f"gait {gait!r} needs the config as a preset name or TOML path; {config.name!r} is "
                              f"a Config already loaded in its gait")
        check_gaits(config, [gait])
    folder = ensure_folder(out) if out is not None else None
    if not isinstance(bounds, Bounds):
        raise ProblemError(f"bounds must be a footforce.benchmarks.defaults.Bounds, got {bounds!r}")
    names = [*APPROACHES.values(), *EXTRA_ALLOCATORS]
    allocators = {n: get_allocator(n, **({"solver": qp_solver} if n.startswith("qp-") else {})) for n in names}
    config = config if isinstance(config, dynamics.Config) else load_in_gait(config, gait)
    forces, torques, rows = {}, {}, []
    with _side_process(folder is not None) as side:
        if side is not None:  # pyplot imported there while the cycle is walked
            side(figures.prepare)
        trajectory = dynamics.walk(config)
        paper_robot = is_paper_robot(config)
        drawn = None  # figures drawn in the side process while the LP and the QPs run
        for name in tqdm(names, desc="allocators", disable=not progress, leave=False):
            result = allocate_trajectory(trajectory, allocators[name], mu=mu, bounds=bounds)  # closed forms ignore both
            forces[name] = np.asarray(result.forces)
            torques[name] = joint_torques(trajectory, forces[name])
            rows.append(_comparison_row(trajectory, result, name, mu, bounds, paper_robot))
            if side is not None and name == APPROACHES[3]:  # approaches 1-3 done: draw them
                drawn = side(draw_figures, trajectory, *({n: d[n] for n in APPROACHES.values()}
                                                         for d in (forces, torques)), folder)
        comparison, table3 = _tables(rows, names, bounds)
        result = Reproduction(trajectory, table3, comparison, forces, torques, paper_robot=paper_robot)
        if folder is not None:
            result.files += [
                write_report(table3, folder / "table3.csv", TABLE3),
                write_report(comparison, folder / "comparison.csv", COMPARISON),
                write_report(pd.concat([_tidy_forces(trajectory, n, f) for n, f in forces.items()]), folder / "forces.csv", FORCES),
                write_report(pd.concat([_tidy_torques(trajectory, n, t) for n, t in torques.items()]), folder / "torques.csv", TORQUES),
                *drawn.result(),
            ]
    return result


def _comparison_row(trajectory, result, name: str, mu: float, bounds: Bounds, paper_robot: bool) -> dict:
    """One allocator's row of the comparison (``above_bound`` comes with the table)."""
    row = result_row(trajectory, result, mu)  # metrics NaN where an instant failed
    approach = next((a for a, n in APPROACHES.items() if n == name), None)
    paper = PAPER_TABLE3_W.get(approach, np.nan) if paper_robot else np.nan
    return row | {
        "allocator": name,
        "approach": str(approach) if approach else ("bound" if name == "min-abs-power" else "QP"),
        "mu": mu,
        **bounds.columns(),
        "paper_W": paper,
        "rel_error": (row["power_W"] - paper) / paper,
    }


def _tables(rows: list[dict], names: list[str], bounds: Bounds) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The comparison (in ``names``' order, with ``above_bound``) and Table 3 from the rows."""
    comparison = pd.DataFrame(rows)
    bound = comparison.loc[comparison.allocator == "min-abs-power", "power_W"].iloc[0]
    comparison["above_bound"] = comparison["power_W"] / bound - 1.0
    comparison = COMPARISON.conform(comparison).set_index("allocator").loc[names].reset_index()
    table3 = TABLE3.conform(
        pd.DataFrame(
            [
                {"approach": a, "allocator": n, "power_W": r.power_W, "paper_W": r.paper_W, "rel_error": r.rel_error,
                 **bounds.columns()}
                for a, n in APPROACHES.items()
                for r in comparison[comparison.allocator == n].itertuples()
            ]
        )
    )
    return comparison, table3


def draw_figures(trajectory, forces: dict, torques: dict, folder: Path) -> list[Path]:
    """Figures 5-10 in ``folder``: each approach's foot forces and joint torques (N, 4, 3)
    [N, N m] (from ``forces`` and ``torques`` by allocator name) over the cycle, drawn
    on one canvas (:func:`~footforce.benchmarks.figures.plot_legs`)."""
    plots = []
    for approach, name in APPROACHES.items():
        label = f"approach {approach} ({name})"
        plots += [figures.foot_forces(forces[name], f"Feet forces, {label}",
                                      folder / f"fig{4 + approach:02d}_forces_approach{approach}.png"),
                  figures.joint_torques(torques[name], f"Joint torques, {label}",
                                        folder / f"fig{7 + approach:02d}_torques_approach{approach}.png")]
    return figures.plot_legs(trajectory, plots)


@contextmanager
def _side_process(wanted: bool):
    """``run(fn, *args) -> Future``: ``fn`` in one process forked from this one, so the
    figures are drawn while the allocations go on (a second core's work); where fork is
    not available, ``fn`` runs at once. None unless ``wanted`` (nothing to draw). The
    process ignores Ctrl-C (it is forked with SIGINT ignored, :func:`_interrupts_ignored`):
    the terminal sends it to both, and the caller's KeyboardInterrupt is the one to act on."""
    if not wanted:
        yield None
    elif "fork" not in multiprocessing.get_all_start_methods():
        yield _at_once
    else:
        with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
            def submit(fn, *args) -> Future:
                with _interrupts_ignored():  # the process is forked by the first submit
                    return pool.submit(fn, *args)

            yield submit


@contextmanager
def _interrupts_ignored():
    """SIGINT ignored inside the block, in the main thread (elsewhere nothing changes:
    only the main thread may set handlers); a process forked inside keeps ignoring it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _at_once(fn, *args) -> Future:
    """``fn(*args)`` run now, as a finished Future."""
    future = Future()
    future.set_result(fn(*args))
    return future


def check_paper(table3: pd.DataFrame, tolerance: float = 0.02) -> list[str]:
    """What keeps ``table3`` (of the paper's robot: :func:`require_paper_robot`) from
    reproducing the paper: each approach within ``tolerance`` of Table 3 and the ordering
    A3 < A1 < A2. Empty when it does."""
    problems = [
        f"approach {r.approach} ({r.allocator}): {r.power_W:.5f} W is {r.rel_error:+.2%} from the paper's {r.paper_W} W"
        for r in table3.itertuples()
        if not abs(r.rel_error) <= tolerance
    ]
    p = dict(zip(table3.approach, table3.power_W))
    if not p[3] < p[1] < p[2]:
        problems.append(f"ordering A3 < A1 < A2 does not hold: A1 {p[1]:.5f}, A2 {p[2]:.5f}, A3 {p[3]:.5f} W")
    return problems
