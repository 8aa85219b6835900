"""Do robots from two ``[robot]`` keys walk their derived gaits in MuJoCo? (docs/planning.md,
"In closed loop").

Per (robot, gait), robots of :data:`~footforce.benchmarks.plans.URDF_ROBOTS` and the presets,
on their default plan (a two-key robot: the centroidal trunk), with ``qp-force`` on the
trunk controller (:func:`footforce.control.simulate`, its defaults: 1 kHz, friction 0.6,
seed 0): the distance walked and whether it fell, unpushed and under a sideways push of
``push_share`` of the robot's weight for 0.1 s in the middle of the run (taken when it walks
on to >= 90 % of the planned distance without a fall); for a wave walk also where the same
walk at the paper's duty factor 3/4 falls. Trots run 6 cycles, walks 3, so that the push
comes well after the trunk reference's 0.5 s start ramp (docs/closed-loop.md, "Pushes").

    footforce bench follow [ROBOT ...] [--gaits wave trot ...] [--set KEY=VALUE ...] [--push-share 0.5]
"""

from __future__ import annotations

from pathlib import Path
from tempfile import TemporaryDirectory

import pandas as pd

from footforce import dynamics
from footforce.benchmarks.plans import ALLOCATOR, GAITS, URDF_ROBOTS, robot_config
from footforce.control import simulate

#: the push, as a share of the robot's weight m g
PUSH_SHARE = 0.5
#: gait cycles per run: a trot's are short
CYCLES = {"trot": 6}
DEFAULT_CYCLES = 3
#: the paper's duty factor, which the derived wave walk does not use
PAPER_DUTY_FACTOR = 0.75


def follow_row(config: dynamics.Config, push_share: float = PUSH_SHARE) -> dict:
    """One row of the table for ``config`` (module docstring)."""
    gait = config.name.split("/")[-1]
    cycles = CYCLES.get(gait, DEFAULT_CYCLES)
    push = push_share * config.robot.total_mass * config.wrench.gravity
    free, pushed = (simulate(config, ALLOCATOR, cycles=cycles, push=p, progress=False).summary for p in (0.0, push))
    row = {"robot": config.name.split("/")[0], "gait": gait, "mass_kg": config.robot.total_mass,
           "duty_factor": config.gait.duty_factor, "cycles": cycles,
           "distance_ratio": free["distance_ratio"], "fell_at_s": free["fell_at_s"],
           "push_N": push, "pushed_distance_ratio": pushed["distance_ratio"], "push_recovered": pushed["push_recovered"]}
    if gait == "wave":
        paper = config.with_overrides({"gait.duty_factor": PAPER_DUTY_FACTOR}, config.name)
        row["fell_at_s_at_3/4"] = simulate(paper, ALLOCATOR, cycles=cycles, progress=False).summary["fell_at_s"]
    return row


def follow_table(robots=tuple(URDF_ROBOTS), gaits=GAITS, push_share: float = PUSH_SHARE,
                 overrides: dict | None = None) -> pd.DataFrame:
    """:func:`follow_row` for every robot and gait (``overrides`` on each config)."""
    with TemporaryDirectory() as folder:
        configs = [robot_config(robot, gait, Path(folder)) for robot in robots for gait in gaits]
        return pd.DataFrame([follow_row(c.with_overrides(overrides, c.name) if overrides else c, push_share)
                             for c in configs])
