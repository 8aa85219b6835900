"""The trunk plans' table of docs/planning.md ("Numbers"), for the presets and the URDF
robots described by their two [robot] keys alone. Not collected by default (bench_*.py);
run it by name (minutes: one centroidal plan per robot and gait, and its level twin):

    pytest tests/bench_plans.py -s

or print the table alone with ``footforce bench plans``. Times are
reported, never asserted; what is asserted is what the plan promises: every instant
OPTIMAL for qp-force at the plan's mu, and the floating-base equation of motion met by
the allocated forces to 1e-8 of the weight.
"""

from __future__ import annotations

import pytest

from footforce.benchmarks.plans import GAITS, PRESETS, URDF_ROBOTS, plans_table


@pytest.fixture(scope="module")
def table():
    rows = plans_table(PRESETS + tuple(URDF_ROBOTS), GAITS)
    print()
    print(rows.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    return rows


def test_every_plan_is_admissible_and_meets_the_equation_of_motion(table):
    assert (table["status"] == "optimal").all(), table.loc[table["status"] != "optimal", ["robot", "gait", "status"]]
    assert (table["ok_share"] == 1.0).all()
    assert (table["eom_residual_per_weight"] <= 1e-8).all()


def test_the_level_trot_is_never_admissible(table):
    """Two diagonal feet cannot make the moment a level trunk needs: the reason for the plan."""
    assert (table.loc[table["gait"] == "trot", "level_ok_share"] == 0.0).all()
