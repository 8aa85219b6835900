"""docs/planning.md's closed-loop table of the two-key robots comes back from
``footforce bench follow`` (named above it): a
cheap row, Solo-12's trot from its two ``[robot]`` keys, recomputed and compared to the
digits shown; and the commands' arguments."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

from footforce.benchmarks.cli import EXIT_INPUT
from footforce.benchmarks.cli import main as cli
from footforce.benchmarks.follow import PUSH_SHARE, follow_row
from footforce.benchmarks.plans import parse_overrides, robot_config
from footforce.errors import ConfigError

PAGE = Path(__file__).resolve().parents[1] / "docs" / "planning.md"
HEADER = "| robot (mass) | gait | cycles | distance |"


def rows() -> tuple[str, dict[tuple[str, str], list[str]]]:
    """The text above the table, and its rows by (robot, gait)."""
    lines = PAGE.read_text(encoding="utf-8").splitlines()
    at = next(k for k, line in enumerate(lines) if line.startswith(HEADER))
    table = {}
    for line in lines[at + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        table[(cells[0].split(" (")[0], cells[1])] = cells
    return "\n".join(lines[max(0, at - 15):at]), table


def test_the_table_names_its_command_and_its_push():
    above, _ = rows()
    assert f"footforce bench follow --push-share {PUSH_SHARE:g}" in above


@pytest.mark.slow
@pytest.mark.sim
def test_a_row_comes_back(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no motor data: said once, not measured here
        row = follow_row(robot_config("solo12-urdf", "trot", tmp_path))
    cells = rows()[1][("solo12-urdf", "trot")]
    taken = "taken" if row["push_recovered"] else "not taken"
    assert math.isnan(row["fell_at_s"])
    assert cells[1:6] == ["trot", str(row["cycles"]), f"{100 * row['distance_ratio']:.1f} %", f"{row['push_N']:.1f}",
                          f"{100 * row['pushed_distance_ratio']:.1f} %, {taken}"]
    assert cells[0] == f"solo12-urdf ({row['mass_kg']:.1f} kg)"


def test_parse_overrides_reads_toml_values():
    assert parse_overrides(["gait.dt=0.001", 'plan.solver="osqp"', "gait.liftoff_phases=[0, 0.5, 0.5, 0]"]) == {
        "gait.dt": 0.001, "plan.solver": "osqp", "gait.liftoff_phases": [0, 0.5, 0.5, 0]}
    with pytest.raises(ConfigError, match=r"--set takes KEY=VALUE, .* got 'gait.dt=oops'"):
        parse_overrides(["gait.dt=oops"])


@pytest.mark.parametrize("argv, words", [
    (["bench", "follow", "nope"], "unknown robots ['nope']"),
    (["bench", "plans", "go1", "--set", "gait.dt=oops"], "--set takes KEY=VALUE"),
])
def test_bad_input_is_one_line_and_exit_2(argv, words, capsys):
    assert cli(["-q", *argv]) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err


@pytest.mark.parametrize("share", ["x", "-1", "inf"])
def test_a_bad_push_share_is_a_usage_error(share):
    with pytest.raises(SystemExit) as exc:
        cli(["bench", "follow", "go1", "--push-share", share])
    assert exc.value.code == 2
