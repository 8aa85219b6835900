"""The CLI's bad inputs: non-zero exit codes with a one-line message, no traceback."""

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from footforce.benchmarks.cli import EXIT_INPUT, EXIT_OUTPUT, main


def _one_line_error(capsys) -> str:
    """The error message: exactly one line (warnings, each one line too, may precede it)."""
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("footforce: error:")]
    assert len(errors) == 1, err
    return errors[0]


def test_unknown_config(capsys, tmp_path):
    assert main(["--quiet", "reproduce", "--config", "no-such-robot", "--out", str(tmp_path)]) == EXIT_INPUT
    assert "no-such-robot" in _one_line_error(capsys)


def test_bad_config_key(capsys, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('base = "paper"\n[gait]\nstep_hieght = 0.01\n')
    assert main(["--quiet", "reproduce", "--config", str(path), "--out", str(tmp_path)]) == EXIT_INPUT
    assert "step_hieght" in _one_line_error(capsys)


def test_unwritable_out(capsys, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    assert main(["--quiet", "reproduce", "--out", str(blocker / "sub")]) == EXIT_OUTPUT
    assert "a-file" in _one_line_error(capsys)


def test_unknown_solver(capsys, tmp_path):
    assert main(["--quiet", "reproduce", "--solver", "gurobi-nope", "--out", str(tmp_path)]) == EXIT_INPUT
    assert "gurobi-nope" in _one_line_error(capsys)


def test_bad_mu_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--mu", "-1"])
    assert exc.value.code == 2
    assert "-1" in capsys.readouterr().err


def test_simulate_unknown_allocator(capsys, tmp_path):
    assert main(["--quiet", "simulate", "--allocator", "min-fun", "--out", str(tmp_path)]) == EXIT_INPUT
    err = _one_line_error(capsys)
    assert "min-fun" in err and "min-force" in err  # names the known ones


@pytest.mark.parametrize("flag, value", [("--mu", "0"), ("--mu", "-0.3"), ("--cycles", "0"), ("--cycles", "-2")])
def test_simulate_bad_numbers_are_usage_errors(capsys, flag, value):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", flag, value])
    assert exc.value.code == 2
    assert value in capsys.readouterr().err


def test_bench_unknown_allocator(capsys, tmp_path):
    assert main(["--quiet", "bench", "energy", "--allocators", "min-fun", "--out", str(tmp_path)]) == EXIT_INPUT
    assert "min-fun" in _one_line_error(capsys)


@pytest.mark.parametrize("spec, named", [("qp-force:cone", "KEY=VALUE"), ("qp-force:kone=cone", "kone"),
                                         ("qp-force:cone=bogus", "bogus")])
def test_simulate_takes_the_allocator_specs_of_bench(capsys, tmp_path, spec, named):
    """``simulate --allocator`` parses NAME:KEY=VALUE,... as ``bench`` does: the same error
    for a bad spec, and its options reach the allocator (a bad cone value is rejected)."""
    assert main(["--quiet", "bench", "energy", "--allocators", spec, "--out", str(tmp_path / "b")]) == EXIT_INPUT
    bench_error = _one_line_error(capsys)
    assert main(["--quiet", "simulate", "--allocator", spec, "--cycles", "1", "--out", str(tmp_path / "s")]) == EXIT_INPUT
    assert _one_line_error(capsys) == bench_error and named in bench_error


# --------------------------------------------------------------------------- global flags, warnings, progress


ENERGY_ARGS = ["energy", "--allocators", "min-force"]


@pytest.mark.parametrize("where", ["before", "between", "after"])
def test_quiet_anywhere_on_the_line(capsys, tmp_path, where):
    args = {"before": ["-q", "bench", *ENERGY_ARGS], "between": ["bench", "--quiet", *ENERGY_ARGS],
            "after": ["bench", *ENERGY_ARGS, "-q"]}[where]
    assert main([*args, "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    assert main(["bench", *ENERGY_ARGS, "--out", str(tmp_path)]) == 0  # and without it, the table
    assert "min-force" in capsys.readouterr().out


def test_no_progress_bar_off_a_terminal(capsys, tmp_path):
    """pytest's captured stderr is not a terminal: no tqdm carriage returns in it."""
    assert main(["bench", *ENERGY_ARGS, "--out", str(tmp_path), "--rerun"]) == 0
    assert "\r" not in capsys.readouterr().err


def test_each_warning_once_per_run_and_none_with_quiet(capsys, tmp_path):
    """The paper preset's link-3 inertia warns when a config is loaded (here one that then
    fails fast: a body height beyond reach): one line per run, in every run of the
    process, none with -q."""
    tall = tmp_path / "tall.toml"
    tall.write_text('base = "paper"\n[gait]\nbody_height = 0.5\n')
    args = ["reproduce", "--config", str(tall), "--out", str(tmp_path / "out")]
    for _ in range(2):
        assert main(args) == EXIT_INPUT
        lines = capsys.readouterr().err.strip().splitlines()
        assert [line.split(":")[1].strip() for line in lines] == ["PhysicalConsistencyWarning", "error"], lines
    assert main([*args, "-q"]) == EXIT_INPUT
    assert [line for line in capsys.readouterr().err.splitlines() if "Warning" in line] == []


def test_building_the_parser_imports_no_heavy_module():
    """``footforce --help`` stays fast: the parser is argparse and the standard library."""
    code = ("import sys; from footforce.benchmarks.cli import build_parser; build_parser(); "
            "print(' '.join(m for m in ('numpy', 'pandas', 'scipy', 'footforce.allocation', 'footforce.dynamics', "
            "'footforce.benchmarks.specs', 'footforce.benchmarks.energy_bench', 'footforce.benchmarks.timing') "
            "if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == ""


def test_help_states_the_default_bounds(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for flag, default in (("--fz-min", "(default: 0)"), ("--fz-max", "(default: inf, none)"),
                          ("--torque-limit", "(default: none)")):
        assert flag in text and default in text


# --------------------------------------------------------------------------- outputs checked before any work


@pytest.fixture
def blocked(tmp_path):
    """A path below a file: no folder can be created there (whoever runs the tests)."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    return blocker / "sub"


@pytest.mark.parametrize("command", [["bench", *ENERGY_ARGS], ["bench", "timing", "--allocators", "min-force"],
                                     ["sweep", "approach3_fragility"], ["simulate"]])
def test_unwritable_out_is_refused_before_the_work(capsys, blocked, command):
    assert main(["-q", *command, "--out", str(blocked)]) == EXIT_OUTPUT
    assert "a-file" in _one_line_error(capsys)


def test_animation_format_refused_before_simulating(capsys, tmp_path):
    assert main(["-q", "simulate", "--out", str(tmp_path), "--animate", str(tmp_path / "walk.mp4")]) == EXIT_INPUT
    error = _one_line_error(capsys)
    assert ".mp4" in error and ".gif" in error
    assert not (tmp_path / "steps.csv").exists()  # nothing was simulated


def test_unwritable_animation_refused_before_simulating(capsys, tmp_path, blocked):
    assert main(["-q", "simulate", "--out", str(tmp_path), "--animate", str(blocked / "walk.gif")]) == EXIT_OUTPUT
    assert "a-file" in _one_line_error(capsys)
    assert not (tmp_path / "steps.csv").exists()


def test_crossed_fz_bounds_are_refused_before_the_work(capsys, tmp_path):
    out = tmp_path / "never"
    assert main(["-q", "reproduce", "--fz-min", "5", "--fz-max", "2", "--out", str(out)]) == EXIT_INPUT
    error = _one_line_error(capsys)
    assert "fz_min = 5 N" in error and "fz_max = 2 N" in error
    assert not out.exists()


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600)])
def test_reports_get_the_umask_permissions(tmp_path, umask, mode):
    from footforce.benchmarks.reports import write_atomic

    previous = os.umask(umask)
    try:
        path = write_atomic(tmp_path / "r.csv", lambda tmp: Path(tmp).write_text("a\n1\n"))
    finally:
        os.umask(previous)
    assert stat.S_IMODE(path.stat().st_mode) == mode and path.read_text() == "a\n1\n"
    assert [p.name for p in tmp_path.iterdir()] == ["r.csv"]  # no temporary file left


def test_list_shows_options_with_defaults_and_units_and_the_shipped_grids(capsys):
    from footforce.allocation import allocator_options, available_allocators

    assert main(["list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    first_with: dict[str, str] = {}  # each set of options is written out once
    for name in available_allocators():
        options = allocator_options(name)
        key = repr(options)
        if options and key in first_with:  # e.g. qp-torque: the options of qp-force
            assert f"  {name}  (the options of {first_with[key]})" in lines
            continue
        first_with[key] = name
        at = lines.index(f"  {name}" + ("" if options else "  (no options)"))
        shown = [line.strip() for line in lines[at + 1:at + 1 + len(options)]]
        assert [line.split("=")[0] for line in shown] == [o.name for o in options]
    assert "  qp-torque  (the options of qp-force)" in lines
    assert "      eps=1e-08 [rad^2/s^2]: floor" in "\n".join(lines)  # min-power's: default and unit
    grids = lines[next(k for k, line in enumerate(lines) if line.startswith("sweep grids")) + 1:]
    assert [g.split(":")[0].strip() for g in grids] == ["approach3_fragility", "real_robots"]


def test_a_closed_stdout_ends_the_command_quietly():
    """`footforce list | head -1`: the reader goes away, the command stops with the
    shell's SIGPIPE code and no error line (not 'error: [Errno 32] Broken pipe')."""
    import os
    import subprocess
    import sys

    read, write = os.pipe()
    os.close(read)  # nobody reads: the first write fails with EPIPE
    done = subprocess.run([sys.executable, "-m", "footforce.benchmarks.cli", "list"],
                          stdout=write, stderr=subprocess.PIPE, text=True, timeout=60)
    os.close(write)
    assert done.returncode == 141 and done.stderr == ""


@pytest.mark.slow
def test_fuzz_command_and_its_old_module_entry_write_the_same_rows(tmp_path, capsys):
    """``footforce fuzz`` (the fuzzer's options, formerly ``python -m footforce.benchmarks.fuzz``)
    writes one row per (problem, combination) and the summary beside it, the rows those of
    :func:`footforce.benchmarks.fuzz.run` on the same seeds; the old module entry, in a
    subprocess, hands its arguments to the same command and writes the same rows."""
    import csv

    from footforce.benchmarks import fuzz

    out = tmp_path / "f.csv"
    assert main(["fuzz", "--problems", "2", "--seed", "3", "--solvers", "daqp", "--out", str(out)]) == 0
    combos = fuzz.combinations(["daqp"])
    assert f"2 problems x {len(combos)} combinations = {2 * len(combos)} rows" in capsys.readouterr().out
    rows = list(csv.DictReader(open(out)))
    expected = fuzz.run(range(3, 5), combos)
    keys = ("problem", "allocator", "solver", "cone", "status", "reference")
    assert [tuple(r[k] for k in keys) for r in rows] == [tuple(str(r[k]) for k in keys) for r in expected]
    assert len(list(csv.DictReader(open(tmp_path / "f.summary.csv")))) == len(combos)
    old = tmp_path / "g.csv"
    subprocess.run([sys.executable, "-m", "footforce.benchmarks.fuzz", "--problems", "2", "--seed", "3", "--solvers",
                    "daqp", "--out", str(old), "-q"], check=True, capture_output=True)
    assert [tuple(r[k] for k in keys) for r in csv.DictReader(open(old))] == [tuple(r[k] for k in keys) for r in rows]


@pytest.mark.parametrize("flag", ["--problems", "--workers"])
def test_fuzz_counts_must_be_positive(flag, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["fuzz", flag, "0", "--out", str(tmp_path / "f.csv")])
    assert exc.value.code == 2 and "must be > 0" in capsys.readouterr().err


def test_mpc_timing_takes_the_robots_torque_limits(tmp_path):
    """The MPC scenario reads the run's fz bounds alone; --torque-limit robot used to raise."""
    import pandas as pd

    assert main(["-q", "bench", "timing", "--scenarios", "mpc:solo12", "--allocators", "qp-force", "--solvers", "daqp",
                 "--paths", "single", "--instants", "2", "--repeats", "1", "--no-baselines", "--torque-limit", "robot",
                 "--out", str(tmp_path)]) == 0
    rows = pd.read_csv(tmp_path / "timing.csv")
    assert list(rows.scenario) == ["mpc:solo12"] and rows.found_share.iloc[0] == 1.0
