"""The ``footforce`` command: a thin argparse layer over functions a notebook can call.

Exit codes scripts can rely on: 0 success; 2 bad input (unknown config, gait, key, allocator,
solver, bad value, unsupported output format; also argparse usage errors); 3 an output
folder or file that cannot be written; 4 the job ran but its check failed (``reproduce
--check`` off the paper, ``simulate`` fell, ``sweep`` rows without a result); 1 anything
unexpected (another project error in one line; any other exception with its traceback,
which is a bug to report); 130 interrupted (Ctrl-C: the one line ``footforce: interrupted``;
the resumable reports keep every finished row); 141 the reader closed standard output
(``| head``). A run that fails removes the output folders it created and left empty.

Building the parser imports only the standard library and
:mod:`footforce.benchmarks.defaults`; each command imports the modules it runs when it
runs, so ``footforce --help`` stays fast. Every output path is checked before a command
starts its work. Global flags (``-q``) go anywhere on the line; each warning is printed
once per run, in one line (none with ``-q``); progress bars only on a terminal. An
allocator given as ``MODULE:ATTRIBUTE`` is imported from the installed packages, from
``PYTHONPATH`` or from the current folder (searched last).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings
from pathlib import Path

from footforce.benchmarks.defaults import CLOSED_LOOP_ALLOCATORS, ENERGY_ALLOCATORS, MU, ROBOT_TORQUE_LIMITS, SCENARIOS, TIMING_SCENARIOS, Bounds
from footforce.errors import AllocatorNotFound, ConfigError, FootforceError, ProblemError, SolverNotFound

#: footforce.control.simulation.CONTROLLERS, written out: importing the closed loop (MuJoCo) slows every command
CONTROLLERS = ("trunk", "mpc")

EXIT_OK, EXIT_UNEXPECTED, EXIT_INPUT, EXIT_OUTPUT, EXIT_CHECK = 0, 1, 2, 3, 4


def _number(kind: type, noun: str, *, allow_zero: bool = False, allow_inf: bool = False):
    """An argparse ``type=``: ``kind(text)`` if it is > 0 (>= 0 with ``allow_zero``) and
    finite (or inf with ``allow_inf``), else a usage error."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {noun}, got {text!r}") from None
        if not (value >= 0 if allow_zero else value > 0):
            raise argparse.ArgumentTypeError(f"must be {'>= 0' if allow_zero else '> 0'}, got {text}")
        if not (allow_inf or math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"must be finite, got {text}")
        return value

    return parse


_positive_float = _number(float, "a number")
_positive_int = _number(int, "an integer")


def _share(text: str) -> float:
    """An argparse ``type=``: a number in [0, 1] (``--sway``)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1] (a share of the way), got {text}")
    return value


def _check_solver(name: str) -> None:
    """SolverNotFound unless ``name`` is a QP backend footforce can use (its message names
    the closest names, or how to install one of qpsolvers' backends), before any work."""
    from footforce.allocation.solvers import make_backend

    make_backend(name)


# --------------------------------------------------------------------------- shared flags


def _global_flags(parser: argparse.ArgumentParser, default) -> None:
    """The flags every level of the command takes. Subcommands get ``default =
    SUPPRESS``, so a flag given before the subcommand is not reset by it."""
    parser.add_argument("-q", "--quiet", action="store_true", default=default,
                        help="no progress bars, tables or warnings (anywhere on the line)")


def _command(subparsers, name: str, **kwargs) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(name, **kwargs)
    _global_flags(parser, argparse.SUPPRESS)
    return parser


def _out_flag(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument("--out", type=Path, default=Path(default), metavar="DIR",
                        help=f"output folder, created with any missing parent folders; checked before the work "
                             f"starts, removed again if the run fails before writing into it (default: {default})")


def _torque_limit(robot_limits: bool):
    """``--torque-limit``'s type: a number [N m] > 0, ``none``, and with ``robot_limits``
    also ``robot`` (each joint's own limit: ``config.robot.torque_limits``)."""
    def parse(text: str):
        if text == "none":
            return None
        if robot_limits and text == ROBOT_TORQUE_LIMITS:
            return ROBOT_TORQUE_LIMITS
        try:
            return _positive_float(text)
        except argparse.ArgumentTypeError as exc:
            words = f"a number > 0 [N m], none or {ROBOT_TORQUE_LIMITS}" if robot_limits else "a number > 0 [N m] or none"
            raise argparse.ArgumentTypeError(f"must be {words}, got {text!r}") from exc

    return parse


def _bound_flags(parser: argparse.ArgumentParser, *, robot_limits: bool = False) -> None:
    """``--fz-min``, ``--fz-max``, ``--torque-limit``: the :class:`Bounds` of every problem
    (``robot_limits``: ``--torque-limit robot`` takes each robot's own limits)."""
    d = Bounds()
    parser.add_argument("--fz-min", type=_number(float, "a number", allow_zero=True), default=d.fz_min, metavar="N",
                        help=f"lower bound on each stance foot's normal force [N] (default: {d.fz_min:g})")
    parser.add_argument("--fz-max", type=_number(float, "a number", allow_inf=True), default=d.fz_max, metavar="N",
                        help=f"upper bound on each stance foot's normal force [N] (default: {d.fz_max:g}, none)")
    robot = (f"; {ROBOT_TORQUE_LIMITS}: each joint's own limit, the robot's (a URDF's effort limits; "
             f"none on the paper's robot)") if robot_limits else ""
    parser.add_argument("--torque-limit", type=_torque_limit(robot_limits), default=d.torque_limit,
                        metavar="NM" + (f"|{ROBOT_TORQUE_LIMITS}" if robot_limits else ""),
                        help=f"bound on |tau| of every joint [N m], one number for all joints{robot} (default: none)")


def _bounds(args) -> Bounds:
    return Bounds(args.fz_min, args.fz_max, args.torque_limit)


def _progress(args) -> bool:
    """Progress bars only on a terminal: in a log, tqdm's carriage returns are noise."""
    return not args.quiet and sys.stderr.isatty()


def _check_out(folder: Path) -> None:
    """Raise unless ``folder`` can be written; remember the folders the run will create
    for it (:func:`_remove_empty`)."""
    from footforce.benchmarks.reports import check_writable

    check_writable(folder)
    missing = folder.absolute()
    while not missing.exists():
        _CREATED.append(missing)
        missing = missing.parent


#: output folders (and parents) that did not exist when the run checked them, deepest first
_CREATED: list[Path] = []


def _remove_empty() -> None:
    """Remove the folders of :data:`_CREATED` that a failed run left empty."""
    for folder in _CREATED:
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    _CREATED.clear()


def _print_table(table, columns: list[str]) -> None:
    import pandas as pd

    with pd.option_context("display.width", 200, "display.max_rows", 500, "display.max_columns", 50):
        print(table[columns].to_string(index=False, float_format=lambda v: f"{v:.4g}"))


# --------------------------------------------------------------------------- commands


def _cmd_reproduce(args) -> int:
    bounds = _bounds(args)
    _check_out(args.out)
    from footforce import dynamics
    from footforce.benchmarks.gaits import check_gaits
    from footforce.benchmarks.reproduce import check_paper, reproduce, require_paper_robot

    if args.gait is not None:  # a gait the config lacks: refused before the work
        check_gaits(args.config, [args.gait])
    if args.check:  # Table 3 is the paper robot's: on another one --check is bad input, refused before the work
        require_paper_robot(dynamics.load_config(args.config, warn_unphysical=False))  # and before any warning
    result = reproduce(args.config, mu=args.mu, out=args.out, qp_solver=args.solver, progress=_progress(args),
                       bounds=bounds, gait=args.gait)
    if not args.quiet:
        print(result.summary())
        print(f"wrote {len(result.files)} files to {args.out}")
    if args.check:
        problems = check_paper(result.table3)
        for line in problems:
            print(f"footforce: check failed: {line}", file=sys.stderr)
        if not problems and not args.quiet:
            print("check passed: every approach within 2 % of the paper's Table 3, and A3 < A1 < A2")
        return EXIT_CHECK if problems else EXIT_OK
    return EXIT_OK


def _cmd_list(args) -> int:
    import tomllib

    from footforce import dynamics
    from footforce.allocation import allocator_options, available_allocators, available_solvers
    from footforce.benchmarks.sweep import GRIDS_DIR

    if args.config is not None:  # one config in full, what was derived marked
        from footforce.dynamics.derive import config_lines

        print("\n".join(config_lines(dynamics.load_config(args.config, gait=args.gait))))
        return EXIT_OK
    print("presets:    " + " ".join(dynamics.available_presets()))
    print("solvers:    " + " ".join(available_solvers()))
    print("allocators (NAME:KEY=VALUE,...; each option with its default [unit]; "
          "your own as MODULE:ATTRIBUTE:KEY=VALUE,...):")
    listed: list[tuple[list, str]] = []  # (options, the first allocator listed with them)
    for name in available_allocators():
        options = allocator_options(name)
        same = next((first for shown, first in listed if options and shown == options), None)
        if same:
            print(f"  {name}  (the options of {same})")
            continue
        listed.append((options, name))
        print(f"  {name}" + ("" if options else "  (no options)"))
        for o in options:
            unit = f" [{o.unit}]" if o.unit else ""
            print(f"      {o.name}={o.default}{unit}: {o.description}")
    print(f"sweep grids (`footforce sweep NAME`, in {GRIDS_DIR}):")
    for grid in sorted(GRIDS_DIR.glob("*.toml")):
        with grid.open("rb") as fh:
            description = tomllib.load(fh).get("description", "")
        print(f"  {grid.stem}" + (f": {description}" if description else ""))
    return EXIT_OK


def _cmd_energy(args) -> int:
    bounds = _bounds(args)
    _check_out(args.out)
    from footforce.benchmarks.energy_bench import run_energy
    from footforce.benchmarks.reports import CACHED

    table = run_energy(args.configs, args.allocators, args.mu, args.solvers, args.out, rerun=args.rerun,
                       progress=_progress(args), bounds=bounds, gaits=args.gaits)
    if not args.quiet:
        _print_table(table, ["config", "allocator", "solver", "settings", "mu", "found", "power_W", "ok_share",
                             "outside_pyramid_share", CACHED])
        _print_written(table, args.out / "energy.csv", f", {int((~table.found).sum())} not found")
    return EXIT_OK


def _print_written(table, path: Path, extra: str = "") -> None:
    """The line after a resumable report is written: rows computed and cached, ``extra``."""
    from footforce.benchmarks.reports import CACHED

    cached = int(table[CACHED].sum())
    print(f"wrote {path}: {len(table) - cached} rows computed, {cached} cached (--rerun recomputes them){extra}")


def _cmd_timing(args) -> int:
    bounds = _bounds(args)
    _check_out(args.out)
    from footforce.benchmarks.reports import CACHED
    from footforce.benchmarks.timing import run_timing, scenario_label, target_lines, timing_headline

    table = run_timing(args.allocators, args.solvers, args.out, scenarios=args.scenarios, instants=args.instants,
                       mu=args.mu, seed=args.seed, repeats=args.repeats, baselines=not args.no_baselines,
                       paths=args.paths, rerun=args.rerun, progress=_progress(args), bounds=bounds, gait=args.gait)
    if not args.quiet:
        _print_table(table, ["scenario", "allocator", "solver", "settings", "path", "runtime_median_us",
                             "runtime_p95_us", "found_share", "median_vs_raw_daqp", "median_vs_cvxpy", "reference",
                             "median_vs_reference", CACHED])
        for scenario in args.scenarios:
            line = timing_headline(table, scenario_label(scenario, args.gait))
            if line:
                print(line)
        for line in target_lines(table):
            print(line)
        _print_written(table, args.out / "timing.csv")
    return EXIT_OK


def _cmd_closed_loop(args) -> int:
    _check_out(args.out)
    from footforce.benchmarks.closed_loop_bench import run_closed_loop
    from footforce.benchmarks.reports import CACHED

    table = run_closed_loop(args.configs, args.allocators, args.gaits, cycles=args.cycles, pushes=args.push,
                            mus=args.mu, solvers=args.solvers, out=args.out, rerun=args.rerun,
                            progress=_progress(args), controllers=args.controllers)
    if not args.quiet:
        _print_table(table, ["config", "gait", "controller", "allocator", "solver", "settings", "push_N", "distance_ratio", "fell",
                             "slip_total_m", "alloc_fallbacks", "shortfall_max_fz_N", "energy_joule_J",
                             "cost_of_transport", CACHED])
        _print_written(table, args.out / "closed_loop.csv", f", {int(table.fell.sum())} fell or did not run")
        for line in _ramp_notes({(r.config, r.gait, r.cycles) for r in table.itertuples()}):
            print(line)
    return EXIT_OK


def _ramp_notes(runs) -> list[str]:
    """A line per (config, gait, cycles) whose run is too short for its
    ``distance_ratio`` to measure the walk: the trunk controller's reference starts from
    rest and reaches the planned speed only after ``TrunkGains.start_ramp``, while the
    planned distance is at full speed from the start; in a run shorter than three times the
    ramp the ramp is most of what the ratio measures."""
    from footforce.benchmarks.gaits import load_in_gait
    from footforce.control.trunk_controller import TrunkGains

    ramp, lines = TrunkGains().start_ramp, []
    for config, gait, cycles in sorted(runs):
        loaded = load_in_gait(config, gait, warn_unphysical=False)
        cycle = loaded.gait.cycle_time
        if cycles * cycle < 3 * ramp:
            enough = math.ceil(3 * ramp / cycle - 1e-9)
            lines.append(f"note: {loaded.name}, {cycles} cycles ({cycles * cycle:g} s): the trunk reference starts "
                         f"from rest and reaches the planned speed only after {ramp:g} s (TrunkGains.start_ramp), "
                         f"while the planned distance is at full speed throughout; so short a run's distance ratio "
                         f"is mostly the ramp's: walk {enough} cycles or more to measure the walk")
    return lines


def _cmd_sweep(args) -> int:
    _check_out(args.out)
    from footforce.benchmarks.sweep import run_sweep

    result = run_sweep(args.grid, args.out, workers=args.workers or 2, scheduler=args.scheduler, rerun=args.rerun,
                       progress=_progress(args), plot=not args.no_plot)
    if not args.quiet:
        print(result.summary())
        for path in result.files:
            print(f"wrote {path}")
    return EXIT_CHECK if result.failed else EXIT_OK


def _cmd_simulate(args) -> int:
    bounds = _bounds(args)
    _check_out(args.out)
    if args.animate is not None:
        from footforce.control.animation import check_output

        check_output(args.animate)
    from footforce.control import simulation
    from footforce.control.trunk_controller import TrunkGains

    gait = args.gait if args.gait is not None else simulation.default_gait(args.config)
    options = simulation.SimOptions(bounds=bounds, load_ramp=args.load_ramp)
    result = simulation.simulate(args.config, args.allocator, cycles=args.cycles, mu=args.mu, seed=args.seed,
                                 progress=_progress(args), options=options, gait=gait, push=args.push,
                                 trunk_gains=TrunkGains(sway=args.sway) if args.sway else None,
                                 controller=args.controller)
    files = result.write(args.out)
    if result.interrupted:  # Ctrl-C: the steps made so far are written, then the one line and exit 130
        raise KeyboardInterrupt
    if args.animate is not None:
        from footforce.control.animation import animate

        files.append(animate(result, path=args.animate, renderer=args.renderer))
    if not args.quiet:
        print(result)
        print(f"wrote {', '.join(str(f) for f in files)}")
        for line in _ramp_notes({(args.config, gait, args.cycles)}):
            print(line)
    return EXIT_CHECK if result.summary["fell"] else EXIT_OK


def _two_key_robots(args) -> tuple[tuple[str, ...], dict]:
    """``bench plans``/``bench follow``: the robots asked for (each known, else ConfigError)
    and the ``--set`` overrides."""
    from footforce.benchmarks.plans import PRESETS, URDF_ROBOTS, parse_overrides

    known = PRESETS + tuple(URDF_ROBOTS)
    unknown = [robot for robot in args.robots if robot not in known]
    if unknown:
        raise ConfigError(f"unknown robots {unknown}; known: {list(known)}")
    return tuple(args.robots), parse_overrides(args.set)


def _print_frame(table) -> None:
    import pandas as pd

    with pd.option_context("display.width", 200, "display.max_columns", 30, "display.max_colwidth", 120):
        print(table.to_string(index=False, float_format=lambda x: f"{x:.4g}"))


def _cmd_plans(args) -> int:
    from footforce.benchmarks.plans import PRESETS, URDF_ROBOTS, plans_table

    robots, overrides = _two_key_robots(args)
    _print_frame(plans_table(robots or PRESETS + tuple(URDF_ROBOTS), tuple(args.gaits), overrides))
    return EXIT_OK


def _cmd_follow(args) -> int:
    from footforce.benchmarks.follow import PUSH_SHARE, follow_table
    from footforce.benchmarks.plans import URDF_ROBOTS

    robots, overrides = _two_key_robots(args)
    share = PUSH_SHARE if args.push_share is None else args.push_share
    _print_frame(follow_table(robots or tuple(URDF_ROBOTS), tuple(args.gaits), share, overrides))
    return EXIT_OK


def _cmd_fuzz(args) -> int:
    import time

    from footforce.benchmarks.fuzz import fuzz

    out = Path(args.out)
    _check_out(out.parent)  # before the work, as every command's output
    out.parent.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()

    def progress(k: int) -> None:
        if k % 100 == 0 and not args.quiet:
            print(f"{k} problems, {time.monotonic() - start:.0f} s", file=sys.stderr)

    rows, table = fuzz(args.problems, args.seed, args.workers, args.timeout,
                       [s for s in args.solvers.split(",") if s] or None, args.out, progress)
    if not args.quiet:
        combos = len({(r["allocator"], r["solver"], r["cone"]) for r in rows})
        print(f"{args.problems} problems x {combos} combinations = {len(rows)} rows "
              f"in {time.monotonic() - start:.0f} s; wrote {args.out}")
        keys = list(table[0])
        print("  ".join(keys))
        for row in table:
            print("  ".join(str(row[k]) for k in keys))
    return EXIT_OK


# --------------------------------------------------------------------------- the parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="footforce",
        description="Optimal foot-force distribution for legged robots: reproduce the paper, benchmark allocators, "
                    "sweep, simulate.",
    )
    _global_flags(parser, False)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    spec_help = ("NAME[:KEY=VALUE,...] (e.g. qp-force:cone=cone; options and defaults: `footforce list`) "
                 "or MODULE:ATTRIBUTE[:KEY=VALUE,...] for a class or factory of your own")

    rep = _command(sub, "reproduce", help="the paper's Table 3 and Figures 5-10 (the main job)")
    rep.add_argument("--config", default="paper", help="preset name or TOML file (default: paper)")
    rep.add_argument("--gait", default=None, metavar="NAME",
                     help="a named gait of the config ([gaits.NAME]; a URDF robot's stand wave trot pace bound), "
                          "the tables named CONFIG/NAME (default: the config as it loads)")
    _out_flag(rep, "out/reproduce")
    rep.add_argument("--mu", type=_positive_float, default=MU, help=f"friction coefficient for the QP rows (default: {MU:g})")
    rep.add_argument("--solver", default="daqp", help="QP backend for the qp-* rows (default: daqp)")
    _bound_flags(rep, robot_limits=True)
    rep.add_argument("--check", action="store_true",
                     help="exit 4 unless each approach is within 2%% of Table 3 and A3 < A1 < A2 "
                          "(the paper's robot only: on another one, exit 2)")
    rep.set_defaults(func=_cmd_reproduce)

    lst = _command(sub, "list", help="presets, allocators with their options, installed solvers, shipped sweep grids")
    lst.add_argument("--config", help="print this preset or TOML file's every key instead, the derived ones marked")
    lst.add_argument("--gait", help="with --config: one of its named gaits (stand, wave, trot, pace, bound, ...)")
    lst.set_defaults(func=_cmd_list)

    bench = _command(sub, "bench", help="energy, timing and closed-loop benchmarks of the allocators (CSV reports)")
    bench_sub = bench.add_subparsers(dest="bench_command", required=True, metavar="BENCH")
    solvers_help = "QP backends for the qp-* allocators; not with a spec's solver= (default: {})"

    energy = _command(bench_sub, "energy", help="energy metrics of allocators x configs x mu over one gait cycle")
    energy.add_argument("--configs", nargs="+", default=["paper"], metavar="CONFIG",
                        help="presets or TOML files (default: paper)")
    energy.add_argument("--allocators", nargs="+", default=list(ENERGY_ALLOCATORS), metavar="ALLOCATOR",
                        help=f"allocators, each {spec_help} (default: {' '.join(ENERGY_ALLOCATORS)})")
    energy.add_argument("--gaits", nargs="+", default=None, metavar="GAIT",
                        help="named gaits every config has ([gaits.NAME]; a URDF robot's stand wave trot pace "
                             "bound), each config walked in each: config column CONFIG/GAIT; default for the "
                             "config as it loads (default: each config as it loads)")
    energy.add_argument("--mu", nargs="+", type=_positive_float, default=[MU], help=f"friction coefficients (default: {MU:g})")
    energy.add_argument("--solvers", nargs="+", default=None, metavar="SOLVER", help=solvers_help.format("daqp"))
    _bound_flags(energy, robot_limits=True)
    _out_flag(energy, "out/bench")
    energy.add_argument("--rerun", action="store_true", help="recompute rows already in energy.csv")
    energy.set_defaults(func=_cmd_energy)

    timing = _command(bench_sub, "timing", help="runtimes of allocators x solvers against raw-daqp, cvxpy and each "
                                                "row's own reference (its QP on raw daqp, clarabel, one by one)")
    timing.add_argument("--allocators", nargs="+", default=None, metavar="ALLOCATOR",
                        help=f"allocators, each {spec_help} (default: all registered)")
    timing.add_argument("--solvers", nargs="+", default=None, metavar="SOLVER", help=solvers_help.format("all installed"))
    timing.add_argument("--scenarios", nargs="+", default=list(TIMING_SCENARIOS), metavar="SCENARIO",
                        help=f"problem sets: {' '.join(SCENARIOS)}, or any config (a preset, e.g. go1, or a TOML "
                             f"file): instants of its walk (default: {' '.join(TIMING_SCENARIOS)})")
    timing.add_argument("--gait", default=None, metavar="NAME",
                        help="the config scenarios walk this named gait of each ([gaits.NAME]; a URDF robot's "
                             "stand wave trot pace bound), scenario CONFIG/NAME; random, infeasible and mpc:CONFIG "
                             "keep theirs (default: each config as it loads)")
    timing.add_argument("--instants", type=_positive_int, default=100, help="problems per scenario (default: 100)")
    timing.add_argument("--repeats", type=_positive_int, default=3, help="passes; each problem keeps its fastest (default: 3)")
    timing.add_argument("--mu", type=_positive_float, default=MU, help=f"friction coefficient (default: {MU:g})")
    timing.add_argument("--seed", type=int, default=0, help="seed of the random problems (default: 0)")
    _bound_flags(timing, robot_limits=True)
    timing.add_argument("--paths", nargs="+", choices=("single", "batched"), default=["single", "batched"],
                        help="single: one allocate() per problem; batched: allocate_batch() per instant, against "
                             "allocate() one by one (most of a run's time) (default: single batched)")
    timing.add_argument("--no-baselines", action="store_true",
                        help="skip the raw-daqp and cvxpy-clarabel rows (each row's own reference is still timed)")
    _out_flag(timing, "out/bench")
    timing.add_argument("--rerun", action="store_true", help="recompute rows already in timing.csv")
    timing.set_defaults(func=_cmd_timing)

    loop = _command(bench_sub, "closed-loop", help="allocators x robots x gaits walked in MuJoCo (simulate's summary)")
    loop.add_argument("--configs", nargs="+", default=["go1"], metavar="CONFIG",
                      help="presets or TOML files (default: go1)")
    loop.add_argument("--allocators", nargs="+", default=list(CLOSED_LOOP_ALLOCATORS), metavar="ALLOCATOR",
                      help=f"allocators, each {spec_help} (default: {' '.join(CLOSED_LOOP_ALLOCATORS)})")
    loop.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=["trunk"],
                      help="trunk: the trunk controller on every allocator; mpc: the convex MPC, one run per robot, "
                           "gait, mu and push (default: trunk)")
    loop.add_argument("--gaits", nargs="+", default=None, metavar="GAIT",
                      help="named gaits every config has ([gaits.NAME], e.g. trot wave; default for the config's "
                           "own [gait]) (default: trot where a config has one, else its [gait])")
    loop.add_argument("--cycles", type=_positive_int, default=3, help="gait cycles per run (default: 3)")
    loop.add_argument("--push", nargs="+", type=float, default=[0.0], metavar="FORCE",
                      help="lateral pushes [N] for 0.1 s mid-run, one run each (default: 0, none)")
    loop.add_argument("--mu", nargs="+", type=_positive_float, default=[MU], help=f"floor friction (default: {MU:g})")
    loop.add_argument("--solvers", nargs="+", default=None, metavar="SOLVER", help=solvers_help.format("daqp"))
    _out_flag(loop, "out/bench")
    loop.add_argument("--rerun", action="store_true", help="recompute rows already in closed_loop.csv")
    loop.set_defaults(func=_cmd_closed_loop)

    for name, helps in (("plans", "the trunk plans' table (docs/planning.md, \"Numbers\"): each robot x gait on the "
                                  "centroidal plan against the level one"),
                        ("follow", "two-key robots walking their derived gaits in MuJoCo, unpushed and pushed "
                                   "(docs/planning.md, \"In closed loop\")")):
        table = _command(bench_sub, name, help=helps)
        table.add_argument("robots", nargs="*", metavar="ROBOT",
                           help="presets (go1 a1 solo12) or two-key robots of benchmarks/plans.py URDF_ROBOTS "
                                "(default: every one" + (" of the two-key robots)" if name == "follow" else ")"))
        table.add_argument("--gaits", nargs="+", default=["wave", "trot"], metavar="GAIT",
                           help="named gaits (default: wave trot)")
        table.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE",
                           help="config keys on every robot, VALUE as in a TOML file (strings quoted)")
        if name == "follow":
            table.add_argument("--push-share", type=_number(float, "a number", allow_zero=True), default=None,
                               metavar="SHARE", help="the push, a share of the robot's weight m g (default: "
                                                     "benchmarks/follow.py PUSH_SHARE, half)")
        table.set_defaults(func=_cmd_plans if name == "plans" else _cmd_follow)

    sweep = _command(sub, "sweep", help="a Cartesian grid over config keys, mu and allocators, on Dask")
    sweep.add_argument("grid", help="grid TOML file (or the name of a shipped one: `footforce list`)")
    _out_flag(sweep, "out/sweep")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--workers", type=_positive_int, default=None, help="processes of the local cluster (default: 2)")
    sweep.add_argument("--rerun", action="store_true", help="recompute rows already in sweep.csv")
    sweep.add_argument("--no-plot", action="store_true", help="skip the A3/A1 ratio figure")
    sweep.set_defaults(func=_cmd_sweep)

    fuzz = _command(sub, "fuzz", help="random and adversarial problems through every allocator x backend x friction "
                                      "model, against cvxpy + Clarabel, in worker subprocesses")
    fuzz.add_argument("--problems", type=_positive_int, default=1000, help="random problems (default: 1000)")
    fuzz.add_argument("--seed", type=int, default=0, help="first problem's seed (default: 0)")
    fuzz.add_argument("--workers", type=_positive_int, default=1, help="worker processes (default: 1)")
    fuzz.add_argument("--timeout", type=float, default=60.0, help="per problem [s] (default: 60)")
    fuzz.add_argument("--solvers", default="", help="comma-separated (default: all installed)")
    fuzz.add_argument("--out", default="fuzz.csv", help="CSV of every allocation; the summary beside it, "
                                                         "NAME.summary.csv (default: fuzz.csv)")
    fuzz.set_defaults(func=_cmd_fuzz)

    sim = _command(sub, "simulate", help="walk the robot in MuJoCo on any allocator")
    sim.add_argument("--config", default="paper", help="preset name or TOML file (default: paper)")
    sim.add_argument("--allocator", default="qp-force", help=f"allocator, {spec_help} (default: qp-force; min-force, the paper's approach 1, ignores friction)")
    sim.add_argument("--controller", choices=CONTROLLERS, default="trunk",
                     help="trunk: the trunk controller's wrench split by --allocator; mpc: the convex MPC "
                          "(docs/closed-loop.md; the robot settles on --allocator) (default: trunk)")
    sim.add_argument("--cycles", type=_positive_int, default=3, help="gait cycles to walk (default: 3)")
    sim.add_argument("--mu", type=_positive_float, default=MU, help=f"floor friction coefficient (default: {MU:g})")
    sim.add_argument("--seed", type=int, default=0, help="seed of the initial trunk perturbation (default: 0)")
    sim.add_argument("--gait", default=None, metavar="NAME",
                     help="a named gait of the config ([gaits.NAME], e.g. trot, wave; default: trot where the "
                          "config has one, else its [gait])")
    sim.add_argument("--push", type=float, default=0.0, metavar="FORCE",
                     help="lateral push [N] (+y; negative: -y) on the trunk for 0.1 s from the middle of the run; "
                          "the summary says whether the robot recovered (default: 0, none)")
    sim.add_argument("--load-ramp", type=_number(float, "a number", allow_zero=True), default=0.0, metavar="S",
                     help="ramp each stance foot's normal-force bound over S seconds after touch-down and before "
                          "lift-off (walks; default: 0, off)")
    sim.add_argument("--sway", type=_share, default=0.0, metavar="SHARE",
                     help="a URDF robot's trunk sways this share of the way towards each coming support "
                          "polygon's centroid (0..1; default: 0, off)")
    _bound_flags(sim)
    _out_flag(sim, "out/simulate")
    sim.add_argument("--animate", type=Path, default=None, metavar="PATH.gif",
                     help="also write a GIF of the walk (matplotlib stick figure, side and top views); "
                          "GIF is the one format; its folder must exist (only --out folders are created)")
    sim.add_argument("--renderer", choices=("stick", "mujoco"), default="stick",
                     help="GIF renderer: stick figure (default) or MuJoCo's offscreen renderer "
                          "(needs a display, or MUJOCO_GL=egl or osmesa; else one line says so and the stick "
                          "figure is drawn)")
    sim.set_defaults(func=_cmd_simulate)
    return parser


# --------------------------------------------------------------------------- running


class _OncePerRun:
    """``warnings.showwarning`` for one run: each (category, message) printed once, in
    one line (e.g. the paper's link-3 inertia); nothing when ``quiet``. Filters that turn
    a warning into an error still do."""

    def __init__(self, quiet: bool):
        self.quiet, self.seen = quiet, set()

    def __call__(self, message, category, filename, lineno, file=None, line=None) -> None:
        key = (category, str(message))
        if self.quiet or key in self.seen:
            return
        self.seen.add(key)
        print(f"footforce: {category.__name__}: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures are written to files, never shown
    if os.getcwd() not in sys.path:  # MODULE:ATTRIBUTE specs find modules here too (after the installed ones)
        sys.path.append(os.getcwd())
    args = build_parser().parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("always", append=True)  # past the registries of earlier runs; _OncePerRun dedupes
        warnings.showwarning = _OncePerRun(args.quiet)
        return _run(args)


def _run(args) -> int:
    """Run the chosen subcommand; the project's errors become one line and an exit code,
    and output folders the run created but left empty are removed when it fails."""
    code = EXIT_UNEXPECTED
    try:
        code = _run_command(args)
    finally:
        if code != EXIT_OK:
            _remove_empty()
        _CREATED.clear()
    return code


def _headless() -> bool:
    """True where MuJoCo's offscreen renderer has no OpenGL to use: no display and no
    ``MUJOCO_GL`` (egl, osmesa) chosen."""
    return not (os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _check_before(args) -> None:
    """What every command checks before its work: each QP solver named
    (:func:`_check_solver`), the folder of ``--animate`` (it must exist: only ``--out``
    folders are created); and ``--renderer mujoco`` where there is no OpenGL becomes
    the stick figure, said in one line."""
    solvers = getattr(args, "solvers", None) or []
    if isinstance(solvers, str):  # fuzz takes them comma-separated
        solvers = [s for s in solvers.split(",") if s]
    for name in ([args.solver] if getattr(args, "solver", None) else []) + list(solvers):
        _check_solver(name)
    animate = getattr(args, "animate", None)
    if animate is None:
        return
    from footforce.benchmarks.reports import ReportError, check_writable

    check_writable(animate, folder=False)  # a file in the way, an unwritable folder: said as such
    if not animate.parent.is_dir():
        raise ReportError(f"folder {str(animate.parent)!r} of --animate {str(animate)!r} does not exist; create "
                          f"it first (the command creates only --out folders)")
    if args.renderer == "mujoco" and _headless():
        if not args.quiet:
            print("footforce: --renderer mujoco needs a display or MUJOCO_GL=egl (or osmesa); drawing the "
                  "stick figure instead", file=sys.stderr)
        args.renderer = "stick"


def _run_command(args) -> int:
    """``args.func(args)`` after :func:`_check_before`, its expected errors as one line
    and an exit code."""
    try:
        _check_before(args)
        return args.func(args)
    except (ConfigError, AllocatorNotFound, SolverNotFound, ProblemError) as exc:
        print(f"footforce: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # the reader closed stdout (`footforce list | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # the shell's code for a process ended by SIGPIPE
    except OSError as exc:  # includes benchmarks.reports.ReportError
        print(f"footforce: error: {exc}", file=sys.stderr)
        return EXIT_OUTPUT
    except FootforceError as exc:
        print(f"footforce: error: {exc}", file=sys.stderr)
        return EXIT_UNEXPECTED
    except KeyboardInterrupt:
        print("footforce: interrupted", file=sys.stderr)
        return 130
    except ImportError as exc:  # Ctrl-C inside a compiled module's start-up (highspy says "initialization failed")
        if not _interrupted(exc):
            raise
        print("footforce: interrupted", file=sys.stderr)
        return 130


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` was caused by a KeyboardInterrupt (anywhere down its chain)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


if __name__ == "__main__":
    sys.exit(main())
