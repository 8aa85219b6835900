"""docs/planning.md's tables come back from the commands named above them: the commands
are there, and (slow) a cheap slice of each table -- the trots of two robots and one bound,
seconds each -- is recomputed with :func:`footforce.benchmarks.plans.plan_row` and compared
to the digits shown (the plan's wall time aside; the equation-of-motion residual, a solver's
round-off, against the 1e-8 of the weight the table promises)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parents[1] / "docs" / "planning.md"
HEADER = "| robot | gait | mass [kg] |"
COMMANDS = ["footforce bench plans ",
            "footforce bench plans go1-urdf a1-urdf solo12-urdf\nanymal_c hyq --gaits pace bound stand"]


def tables() -> list[tuple[str, dict[tuple[str, str], list[str]]]]:
    """Each table of the page: the text above it, and its rows by (robot, gait)."""
    lines = PAGE.read_text(encoding="utf-8").splitlines()
    out, above = [], []
    k = 0
    while k < len(lines):
        if lines[k].startswith(HEADER):
            rows = {}
            k += 2
            while k < len(lines) and lines[k].startswith("|"):
                cells = [c.strip() for c in lines[k].strip("|").split("|")]
                rows[(cells[0], cells[1])] = cells
                k += 1
            out.append(("\n".join(above[-12:]), rows))
        else:
            above.append(lines[k])
            k += 1
    return out


def test_each_table_names_its_command():
    found = tables()
    assert len(found) == len(COMMANDS)
    for (text, _), command in zip(found, COMMANDS):
        assert command in text


def shown(row: dict) -> list[str]:
    """A :func:`plan_row` as the page prints it (plan time and residual aside)."""
    pct = lambda x: f"{100 * x:.1f} %"  # noqa: E731
    return [row["robot"], row["gait"], f"{row['mass_kg']:.2f}", str(row["samples"]), str(row["linearisations"]),
            pct(row["ok_share"]), pct(row["level_ok_share"]), f"{row['sway_y_mm']:.1f}", f"{row['heave_z_mm']:.2f}",
            f"{row['surge_mm']:.1f}", f"{row['roll_deg']:.3f}", f"{row['pitch_deg']:.3f}", f"{row['yaw_deg']:.3f}"]


@pytest.mark.slow
@pytest.mark.parametrize("table, robot, gait", [(0, "go1", "trot"), (0, "anymal_c", "trot"), (1, "go1-urdf", "bound")])
def test_a_slice_of_each_table_comes_back(tmp_path, table, robot, gait):
    from footforce.benchmarks.plans import plan_row, robot_config

    cells = tables()[table][1][(robot, gait)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # anymal_c has no motor data: said once, not measured here
        row = plan_row(robot_config(robot, gait, tmp_path))
    page = cells[:5] + cells[6:8] + cells[9:]  # without the plan's time and the residual
    assert shown(row) == page
    assert row["eom_residual_per_weight"] <= 1e-8 and float(cells[8]) <= 1e-8
