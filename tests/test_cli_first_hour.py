"""A new user's first hour: each hint the command gives says the true thing, a failed run
leaves no folder behind, and the outputs that were easy to misread say what they are.
Each test is the reproducer of what a user ran into."""

import math
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from footforce.benchmarks.cli import EXIT_INPUT, EXIT_OK, EXIT_OUTPUT, main
from footforce.benchmarks.reproduce import reproduce


def _error(capsys) -> str:
    """The run's stderr: one line, an error, no traceback."""
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith("footforce: error: "), err
    return err


# --------------------------------------------------------------------------- hints


def test_a_misspelt_solver_gets_the_close_name_not_a_made_up_extra(capsys, tmp_path):
    assert main(["bench", "energy", "--solvers", "daqpp", "--out", str(tmp_path / "out")]) == EXIT_INPUT
    err = _error(capsys)
    assert "'daqpp'" in err and "did you mean daqp?" in err
    assert "pip install" not in err  # qpsolvers has no extra daqpp
    assert not (tmp_path / "out").exists()


def test_a_real_qpsolvers_backend_keeps_its_install_hint(capsys):
    from importlib.metadata import metadata

    assert "piqp" in metadata("qpsolvers").get_all("Provides-Extra")  # the hint below is true
    assert main(["bench", "energy", "--solvers", "piqp"]) == EXIT_INPUT
    assert "`pip install qpsolvers[piqp]`" in _error(capsys)


def test_reproduce_says_nothing_of_the_robot_before_a_bad_solver(capsys, tmp_path):
    assert main(["reproduce", "--solver", "daqpp", "--out", str(tmp_path / "out")]) == EXIT_INPUT
    err = _error(capsys)  # one line: no PhysicalConsistencyWarning of the paper's link 3 first
    assert "daqpp" in err
    assert not (tmp_path / "out").exists()


def test_reproduce_check_on_another_robot_is_refused_before_any_warning(capsys, tmp_path):
    heavy = tmp_path / "heavy.toml"  # the paper's leg (its link-3 inertia warns) on a heavier trunk
    heavy.write_text('base = "paper"\n[robot]\ntrunk_mass = 0.9\n')
    assert main(["reproduce", "--check", "--config", str(heavy), "--out", str(tmp_path / "out")]) == EXIT_INPUT
    assert "--check compares with the paper's Table 3" in _error(capsys)  # one line: no warning before it


def test_a_misspelt_shipped_grid_gets_its_close_name(capsys):
    assert main(["sweep", "approach3_fragilty"]) == EXIT_INPUT
    err = _error(capsys)
    assert "did you mean approach3_fragility?" in err and "No such file" not in err
    assert "shipped grids: approach3_fragility, real_robots" in err


def test_a_relative_config_in_a_grid_is_read_beside_the_grid(tmp_path, monkeypatch):
    from footforce.benchmarks.sweep import load_grid

    grids = tmp_path / "grids"
    grids.mkdir()
    (grids / "heavy.toml").write_text('base = "paper"\n[robot]\ntrunk_mass = 0.9\n')
    (grids / "g.toml").write_text('config = "heavy.toml"\nallocators = ["min-force"]\n[grid]\nmu = [0.5, 0.6]\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # no heavy.toml here
    grid = load_grid(Path("..") / "grids" / "g.toml")
    assert grid.base.values["robot.trunk_mass"] == 0.9
    assert grid.configs == ("heavy.toml",)  # the config column keeps the name the grid gives


def test_sway_out_of_range_names_the_flag(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--config", "go1", "--sway", "2"])
    assert exc.value.code == EXIT_INPUT
    err = capsys.readouterr().err
    assert "argument --sway: must be in [0, 1]" in err and "TrunkGains" not in err


def test_animate_into_a_missing_folder_is_refused_not_created(capsys, tmp_path):
    out, gif = tmp_path / "out", tmp_path / "gifs" / "walk.gif"
    assert main(["-q", "simulate", "--out", str(out), "--animate", str(gif)]) == EXIT_OUTPUT
    err = _error(capsys)
    assert "gifs" in err and "does not exist" in err
    assert not gif.parent.exists() and not out.exists()


def test_a_failed_run_leaves_no_empty_output_folder(capsys, tmp_path):
    out = tmp_path / "new" / "bench"
    assert main(["-q", "bench", "timing", "--scenarios", "no-such-robot", "--out", str(out)]) == EXIT_INPUT
    assert "no-such-robot" in _error(capsys)
    assert not (tmp_path / "new").exists()  # the folder and the parent the run created: removed


def test_a_failed_run_keeps_a_folder_that_was_there(capsys, tmp_path):
    assert main(["-q", "bench", "timing", "--scenarios", "no-such-robot", "--out", str(tmp_path)]) == EXIT_INPUT
    capsys.readouterr()
    assert tmp_path.is_dir()


def test_the_out_help_says_parents_are_created(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "energy", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    assert "created with any missing parent folders" in help_text


@pytest.mark.slow
@pytest.mark.sim
def test_mujoco_renderer_without_a_display_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    done = subprocess.run([sys.executable, "-m", "footforce.benchmarks.cli", "simulate", "--cycles", "1",
                           "--out", str(tmp_path / "out"), "--animate", str(tmp_path / "walk.gif"),
                           "--renderer", "mujoco"], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == EXIT_OK, done.stderr
    lines = [line for line in done.stderr.splitlines() if "PhysicalConsistencyWarning" not in line]
    assert lines == ["footforce: --renderer mujoco needs a display or MUJOCO_GL=egl (or osmesa); drawing the "
                     "stick figure instead"]
    assert (tmp_path / "walk.gif").read_bytes()[:6] == b"GIF89a"


# --------------------------------------------------------------------------- outputs read as they are


@pytest.mark.slow
def test_reproduce_check_says_when_it_passes(capsys, tmp_path):
    assert main(["reproduce", "--check", "--out", str(tmp_path)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "check passed: every approach within 2 % of the paper's Table 3, and A3 < A1 < A2" in out


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::footforce.dynamics.leg.PhysicalConsistencyWarning")  # the paper's link 3
def test_a_closed_form_below_the_lp_bound_is_explained():
    result = reproduce(mu=0.1, progress=False)
    row = result.comparison.set_index("allocator").loc["min-power"]
    bound = result.comparison.set_index("allocator").loc["min-abs-power", "power_W"]
    assert row.power_W < bound  # the closed form ignores the friction the bound keeps
    summary = result.summary()
    assert "vs LP bound" in summary.splitlines()[1]
    assert "within the run's constraints" in summary and "can sit below it" in summary
    below = [line for line in summary.splitlines() if "below the LP bound" in line]
    assert below == [f"approach 3 (min-power) is {1 - row.power_W / bound:.1%} below the LP bound: its forces "
                     f"break the constraints the bound keeps (outside the pyramid on {row.outside_pyramid_share:.0%} "
                     f"of stance samples, pulling (fz < 0) on {row.negative_normal_share:.0%})"]
    assert math.isclose(row.outside_pyramid_share, 1 / 3, abs_tol=0.02)


@pytest.mark.slow
@pytest.mark.sim
def test_a_one_cycle_run_says_its_distance_is_the_start_ramps(capsys, tmp_path):
    assert main(["bench", "closed-loop", "--configs", "go1", "--allocators", "qp-force", "--cycles", "1",
                 "--out", str(tmp_path)]) == EXIT_OK
    out = capsys.readouterr().out
    ratio = pd.read_csv(tmp_path / "closed_loop.csv").distance_ratio.iloc[0]
    assert ratio < 0.6  # the ramp: 0.5 s of a 0.5 s run
    notes = [line for line in out.splitlines() if line.startswith("note:")]
    assert notes == ["note: go1/trot, 1 cycles (0.5 s): the trunk reference starts from rest and reaches the planned "
                     "speed only after 0.5 s (TrunkGains.start_ramp), while the planned distance is at full speed "
                     "throughout; so short a run's distance ratio is mostly the ramp's: walk 3 cycles or more to "
                     "measure the walk"]
