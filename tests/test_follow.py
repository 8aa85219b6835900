"""docs/planning.md's closed-loop table of the two-key robots comes back from
``python -m footforce.benchmarks.follow`` (named above it): a cheap row, Solo-12's trot from
its two ``[robot]`` keys, recomputed and compared to the digits shown; and the module
command's arguments."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pytest

from footforce.benchmarks.follow import PUSH_SHARE, follow_row, main
from footforce.benchmarks.plans import GAITS, module_arguments, robot_config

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
    assert f"python -m footforce.benchmarks.follow --push-share {PUSH_SHARE:g}" in above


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


def test_module_arguments():
    assert module_arguments([]) == ((), GAITS, {}, {})
    robots, gaits, overrides, extra = module_arguments(
        ["hyq", "go1", "--gaits", "trot", "--set", "gait.dt=0.001", 'plan.solver="osqp"', "--push-share", "0.2"],
        ("--push-share",))
    assert (robots, gaits, overrides, extra) == (("hyq", "go1"), ("trot",), {"gait.dt": 0.001, "plan.solver": "osqp"},
                                                 {"--push-share": ["0.2"]})
    with pytest.raises(SystemExit, match=r"unknown robots \['nope'\]"):
        module_arguments(["nope"])
    with pytest.raises(SystemExit, match=r"--set takes KEY=VALUE"):
        module_arguments(["--set", "gait.dt=oops"])


@pytest.mark.parametrize("share", ["x", "-1", "inf"])
def test_a_bad_push_share_is_named(share):
    with pytest.raises(SystemExit, match=rf"--push-share takes one number >= 0, got '{share}'"):
        main(["go1", "--push-share", share])
