"""The trunk plans' table (docs/planning.md, "Numbers"): for each robot and gait, how the
centroidal plan does against the level one.

Per (robot, gait), on the centroidal plan: the samples and the knots the plan solved for
(docs/planning.md, "Fine schedules"), the plan's status and linearisations, the time to
plan one cycle, the share of instants where ``qp-force`` at the plan's mu is ``OPTIMAL`` on the centroidal plan
and on the level plan of the same gait, the worst floating-base equation-of-motion residual
of the trunk rows with the allocated forces at the planned state (Pinocchio's RNEA, read
here from the URDF on its own) as a share of the weight, and the trunk's sway (lateral and
vertical peak-to-peak, the largest fore-aft lag behind the nominal path) and tilt (largest
roll, pitch, yaw).

    footforce bench plans [ROBOT ...] [--gaits wave trot ...] [--set KEY=VALUE ...]

(``python -m footforce.benchmarks.plans ...``, the last release's name, runs the same.)

``--set`` gives config keys over the named gaits', e.g. ``gait.dt=0.001`` (``simulate``'s
control period) and ``plan.max_samples=100000`` (the plan on every sample, not its knots).
"""

from __future__ import annotations

import sys
import time
import tomllib
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
import pandas as pd

from footforce import dynamics
from footforce.allocation import get_allocator
from footforce.benchmarks.problems import batch_problem
from footforce.dynamics.robot import pinocchio
from footforce.errors import ConfigError

#: robots described by the two [robot] keys alone (example-robot-data names), beside the presets;
#: ``*-urdf``: a preset's robot so, its gaits all derived (the wave walk at 3/4)
UNITREE_FEET = ["FL_foot", "FR_foot", "RL_foot", "RR_foot"]
URDF_ROBOTS = {
    "go1-urdf": ("go1", UNITREE_FEET),
    "a1-urdf": ("a1", UNITREE_FEET),
    "solo12-urdf": ("solo12", ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]),
    "anymal_c": ("anymal_c_simple_description/anymal", ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]),
    "anymal_b": ("anymal_b_simple_description/anymal", ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]),
    "hyq": ("hyq_no_sensors", ["lf_foot", "rf_foot", "lh_foot", "rh_foot"]),
    "go2": ("go2", UNITREE_FEET),
    "b1": ("b1", UNITREE_FEET),
    "laikago": ("laikago", UNITREE_FEET),
    "b1-z1": ("b1-z1", UNITREE_FEET),  # B1 with a Z1 arm: the arm's joints locked (dynamics/urdf.py)
}
PRESETS = ("go1", "a1", "solo12")
GAITS = ("wave", "trot")
ALLOCATOR = "qp-force"


def robot_config(robot: str, gait: str, folder: Path) -> dynamics.Config:
    """A preset by name, or a URDF robot of :data:`URDF_ROBOTS` from a file holding its two
    ``[robot]`` keys alone (written to ``folder``), with its named gait ``gait``."""
    if robot in PRESETS:
        return dynamics.load_config(robot, gait=gait)
    urdf, feet = URDF_ROBOTS[robot]
    path = Path(folder) / f"{robot}.toml"
    path.write_text(f'[robot]\nurdf = "{urdf}"\nfeet = {feet!r}\n'.replace("'", '"'))
    return dynamics.load_config(path, gait=gait)


def ok_share(trajectory, mu: float) -> tuple[float, np.ndarray]:
    """The share of instants ``qp-force`` at ``mu`` solves OPTIMAL, and its forces (N, 4, 3) [N]."""
    result = get_allocator(ALLOCATOR).allocate_batch(batch_problem(trajectory, mu=mu))
    return float(result.ok_mask.mean()), result.forces


def equation_of_motion_residual(trajectory, forces: np.ndarray) -> float:
    """max_k |rnea(q, v, a)[:6] - sum_i J_i^T F_i [:6]| over the cycle [N, N m], Pinocchio
    read from the URDF here, the trunk where ``trajectory`` plans it."""
    pin = pinocchio()
    robot = trajectory.config.robot
    model = pin.buildModelFromUrdf(str(robot.path), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, -trajectory.config.wrench.gravity])
    data = model.createData()
    joints = [[model.joints[model.getJointId(str(name))] for name in leg] for leg in robot.joint_names]
    iq = np.array([[j.idx_q for j in leg] for leg in joints])
    iv = np.array([[j.idx_v for j in leg] for leg in joints])
    frames = [model.getFrameId(name) for name in robot.feet]
    worst = 0.0
    for k in range(len(trajectory)):
        R = trajectory.base_orientation[k]
        q = pin.neutral(model)
        q[:3], q[3:7], q[iq] = trajectory.base_position[k], pin.Quaternion(R).coeffs(), trajectory.q[k]
        v, a = np.zeros(model.nv), np.zeros(model.nv)
        v[:3], v[3:6] = R.T @ trajectory.base_velocity[k], R.T @ trajectory.base_angular_velocity[k]
        a[:3] = R.T @ trajectory.base_acceleration[k] - np.cross(v[3:6], v[:3])
        a[3:6] = R.T @ trajectory.base_angular_acceleration[k]
        v[iv], a[iv] = trajectory.qd[k], trajectory.qdd[k]
        tau = pin.rnea(model, data, q, v, a)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        made = sum(pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:3].T @ (R @ forces[k, leg])
                   for leg, f in enumerate(frames))
        worst = max(worst, float(np.abs(tau[:6] - made[:6]).max()))
    return worst


def plan_row(config: dynamics.Config, overrides: dict | None = None) -> dict:
    """One row of the table for ``config`` on the centroidal plan (``[plan]`` as it gives,
    ``method = "centroidal"`` where it says "level", as the presets do), with the config
    keys ``overrides`` on top."""
    config = config.with_overrides({"plan.method": "centroidal", **(overrides or {})}, config.name)
    start = time.perf_counter()
    trajectory = dynamics.walk(config)
    seconds = time.perf_counter() - start
    mu = config.plan.mu
    share, forces = ok_share(trajectory, mu)
    level = dynamics.walk(config.with_overrides({"plan.method": "level"}))
    weight = config.robot.total_mass * config.wrench.gravity
    g, p = config.gait, trajectory.base_position
    angles = np.degrees(np.abs(trajectory.plan.path.angles).max(axis=0))
    return {
        "robot": config.name.split("/")[0], "gait": config.name.split("/")[-1], "mass_kg": config.robot.total_mass,
        "samples": len(trajectory), "knots": len(trajectory.plan.knots), "status": trajectory.plan.status,
        "linearisations": trajectory.plan.iterations,
        "plan_s": seconds, "mu": mu, "ok_share": share, "level_ok_share": ok_share(level, mu)[0],
        "eom_residual_per_weight": equation_of_motion_residual(trajectory, forces) / weight,
        "sway_y_mm": 1e3 * np.ptp(p[:, 1]), "heave_z_mm": 1e3 * np.ptp(p[:, 2]),
        "surge_mm": 1e3 * np.abs(p[:, 0] - g.body_speed * trajectory.t).max(),
        "roll_deg": angles[0], "pitch_deg": angles[1], "yaw_deg": angles[2],
    }


def plans_table(robots=PRESETS + tuple(URDF_ROBOTS), gaits=GAITS, overrides: dict | None = None) -> pd.DataFrame:
    """:func:`plan_row` for every robot and gait (``overrides`` on each); a gait that cannot
    be planned is a row with its error."""
    rows = []
    with TemporaryDirectory() as folder:
        for robot in robots:
            for gait in gaits:
                try:
                    rows.append(plan_row(robot_config(robot, gait, Path(folder)), overrides))
                except ConfigError as exc:
                    rows.append({"robot": robot, "gait": gait, "status": f"error: {exc}"})
    return pd.DataFrame(rows)


def parse_overrides(pairs) -> dict:
    """``KEY=VALUE`` texts as config overrides, each VALUE read as in a TOML file (a string
    quoted); a bad pair is a ConfigError naming it."""
    overrides = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        try:
            overrides[key] = tomllib.loads(f"value = {value}")["value"]
        except tomllib.TOMLDecodeError:
            raise ConfigError(f"--set takes KEY=VALUE, VALUE as in a TOML file (strings quoted), got {pair!r}") from None
    return overrides


if __name__ == "__main__":  # the name of the last release: the same as `footforce bench plans ...`
    import importlib

    sys.exit(importlib.import_module("footforce.benchmarks.cli").main(["bench", "plans", *sys.argv[1:]]))
