"""The plug-in example: an allocator driven by a controller that never uses our gait engine."""

import re
import runpy
from pathlib import Path

EXAMPLE = Path(__file__).parents[1] / "examples" / "custom_controller.py"


def test_custom_controller_balances_every_tick(capsys):
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    out = capsys.readouterr().out
    residual = float(re.search(r"worst wrench residual ([0-9.e+-]+)", out).group(1))
    assert residual < 1e-6
    assert "not-ok ticks 0" in out
    assert "qp-torque: OPTIMAL" in out
