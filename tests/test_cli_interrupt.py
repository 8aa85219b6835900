"""Ctrl-C on every long command: one line (``footforce: interrupted``), exit 130, and
every row finished before it kept.

Each command runs in its own session and gets SIGINT on its whole process group, as a
terminal's Ctrl-C does (Dask's workers and reproduce's drawing process get it too), once
it has written its first row (or, for the two commands without rows, once it is at
work)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

pytestmark = [pytest.mark.slow]

MUS = [f"{0.3 + 0.02 * k:.2f}" for k in range(40)]  # enough rows that the run is still going when it is stopped


def _interrupt(args: list[str], tmp_path: Path, first: Path | str, wait_s: float = 0.0) -> subprocess.CompletedProcess:
    """Run ``footforce -q ARGS`` in its own session; once ``first`` exists (a path) or the
    process has loaded a library of that name (the command is past its start-up, inside
    its work) and ``wait_s`` more have passed, SIGINT its process group."""
    # SIGINT as a terminal delivers it, whatever pytest's own parent ignores (a shell's
    # background job starts with SIGINT ignored, and Python then installs no handler)
    process = subprocess.Popen([sys.executable, "-m", "footforce.benchmarks.cli", "-q", *args], cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))

    def started() -> bool:
        if isinstance(first, Path):
            return first.exists()
        try:
            return first in Path(f"/proc/{process.pid}/maps").read_text()
        except OSError:
            return False

    deadline = time.monotonic() + 300
    while not started() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(wait_s)
    assert process.poll() is None, f"the command ended before it was interrupted: {process.communicate()}"
    os.killpg(process.pid, signal.SIGINT)
    out, err = process.communicate(timeout=120)
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


def _assert_interrupted(done: subprocess.CompletedProcess) -> None:
    assert done.returncode == 130, done.stderr
    assert done.stderr == "footforce: interrupted\n", done.stderr


@pytest.mark.parametrize("command, report", [
    (["bench", "energy", "--configs", "paper", "--allocators", "min-force", "qp-force", "--mu", *MUS], "energy.csv"),
    (["bench", "timing", "--allocators", "qp-force", "qp-torque", "qp-power", "--solvers", "daqp", "osqp", "clarabel",
      "--scenarios", "random", "--paths", "single", "--no-baselines"], "timing.csv"),
    (["sweep", "approach3_fragility", "--workers", "2", "--no-plot"], "sweep.csv"),
], ids=["bench energy", "bench timing", "sweep"])
def test_ctrl_c_keeps_the_finished_rows(tmp_path, command, report):
    path = tmp_path / "out" / report
    done = _interrupt([*command, "--out", "out"], tmp_path, path)
    _assert_interrupted(done)
    rows = pd.read_csv(path)
    assert len(rows) >= 1 and rows.notna().any(axis=1).all()


@pytest.mark.sim
def test_ctrl_c_keeps_the_finished_closed_loop_runs(tmp_path):
    path = tmp_path / "out" / "closed_loop.csv"
    done = _interrupt(["bench", "closed-loop", "--configs", "go1", "--allocators", "qp-force", "qp-torque",
                       "qp-power", "--cycles", "2", "--out", "out"], tmp_path, path)
    _assert_interrupted(done)
    rows = pd.read_csv(path)
    assert len(rows) >= 1 and rows.distance_m.notna().all()


def test_ctrl_c_on_reproduce_is_one_line(tmp_path):
    done = _interrupt(["reproduce", "--config", "go1", "--out", "out"], tmp_path, tmp_path / "out")  # at work
    _assert_interrupted(done)


@pytest.mark.sim
@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc to see that mujoco is loaded")
def test_ctrl_c_on_simulate_is_one_line_and_keeps_the_steps(tmp_path):
    done = _interrupt(["simulate", "--config", "go1", "--cycles", "40", "--out", "out"], tmp_path, "mujoco", 1.0)
    _assert_interrupted(done)
    import pandas as pd

    summary = pd.read_csv(tmp_path / "out" / "summary.csv").iloc[0]
    steps = pd.read_csv(tmp_path / "out" / "steps.csv")
    assert 0 < len(steps) == summary.steps < 40 * 500  # the steps made before Ctrl-C, not the whole run


def test_ctrl_c_caught_inside_osqp_is_passed_on(monkeypatch):
    """OSQP handles SIGINT itself and returns its OSQP_SIGINT status (printing "Solver
    interrupted"): the backend raises KeyboardInterrupt, as Python would have, instead of
    letting the run go on (a timing run once finished with exit 0 after Ctrl-C)."""
    import numpy as np
    import osqp

    from footforce.allocation import AllocationProblem, get_allocator

    real_solve = osqp.OSQP.solve

    def interrupted(self, *args, **kwargs):
        result = real_solve(self, *args, **kwargs)
        result.info.status_val = osqp.SolverStatus.OSQP_SIGINT
        return result

    monkeypatch.setattr(osqp.OSQP, "solve", interrupted)
    problem = AllocationProblem(np.array([[0.2, 0.1, -0.3], [0.2, -0.1, -0.3], [-0.2, 0.0, -0.3]]),
                                np.array([0.0, 0.0, 30.0, 0.0, 0.0, 0.0]), mu=0.6)
    with pytest.raises(KeyboardInterrupt):
        get_allocator("qp-force", solver="osqp").allocate(problem)
