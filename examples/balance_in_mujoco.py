"""A Go1 balancing in plain MuJoCo: a PD wrench of its own, the builders, an allocator.

The controller knows nothing of footforce's gait engine. Every 1 ms it asks for a body
wrench (a PD law on the trunk's position and attitude plus the weight, about the centre
of mass, world axes), turns the MuJoCo state into an allocation problem with
:class:`footforce.control.MujocoProblemBuilder` (feet, leg Jacobians, joint rates, bias
torques, the actuators' limits), allocates it, and writes the stance legs' joint torques
back as ``data.ctrl``; a lifted leg is held by a joint PD of its own. The schedule:
stand, a 40 N sideways push for 0.1 s, the centre of mass shifted over the triangle of
the three other feet, then the rear-right foot lifted and held up (three-foot stance).

Run:  python examples/balance_in_mujoco.py [--allocator qp-torque] [--scale 0.5]
(``--scale`` shortens every phase; the test runs it at 0.5.)
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from footforce.allocation import get_allocator
from footforce.control import MujocoProblemBuilder
from footforce.dynamics import load_config
from footforce.control.mujoco_model import build_urdf_mjcf

FEET = ("FL_foot", "FR_foot", "RL_foot", "RR_foot")
LIFTED = 3  # RR
STAND = np.array([0.0, 0.8, -1.6])  # [rad] hip, thigh, calf of every leg
RAISED = np.array([0.0, 0.5, -1.9])  # [rad] the lifted leg's posture (foot ~5 cm up)
HEIGHT = 0.30  # [m] the trunk's height to hold
PUSH = np.array([0.0, 40.0, 0.0])  # [N] on the trunk, sideways
CONTROL_DT = 1e-3  # [s] 1 kHz
#: phase starts [s] at scale 1: push on, push off, weight shift, lift-off, end
SCHEDULE = {"push": 0.5, "push_end": 0.6, "shift": 1.2, "lift": 1.8, "end": 3.0}


@dataclass
class Gains:
    """The trunk's PD law: position [1/s^2, 1/s] (times the mass), attitude [N m/rad,
    N m s/rad]; the lifted leg's joint PD [N m/rad, N m s/rad]."""

    kp: float = 400.0
    kd: float = 40.0
    kr: float = 150.0
    dr: float = 8.0
    joint_kp: float = 60.0
    joint_kd: float = 2.0


def go1_model() -> mujoco.MjModel:
    """The Go1 of example-robot-data as an MJCF (footforce's URDF -> MJCF builder)."""
    return mujoco.MjModel.from_xml_string(build_urdf_mjcf(load_config("go1")).xml)


def stand(model: mujoco.MjModel) -> mujoco.MjData:
    """The robot standing: legs at STAND, the trunk at HEIGHT, feet on the floor."""
    data = mujoco.MjData(model)
    for leg in ("FL", "FR", "RL", "RR"):
        for part, angle in zip(("hip", "thigh", "calf"), STAND):
            data.qpos[model.joint(f"{leg}_{part}_joint").qposadr[0]] = angle
    data.qpos[2] = HEIGHT
    mujoco.mj_forward(model, data)
    feet_z = min(data.site(name).xpos[2] for name in FEET)
    data.qpos[2] -= feet_z  # foot centres at z = 0: the spheres touch the floor
    mujoco.mj_forward(model, data)
    return data


def pd_wrench(model, data, target: np.ndarray, attitude: np.ndarray, gains: Gains) -> np.ndarray:
    """The wrench (6,) [N, N m] on the whole robot, world axes, about its centre of mass:
    its weight carried, a PD on the trunk's position towards ``target`` and on its
    rotation towards ``attitude`` (3, 3)."""
    mass = model.body_subtreemass[1]
    R = data.xmat[1].reshape(3, 3)
    force = mass * (gains.kp * (target - data.subtree_com[1]) - gains.kd * data.qvel[:3]
                    - model.opt.gravity)
    error = attitude @ R.T  # the rotation still to make, world axes
    axis = 0.5 * np.array([error[2, 1] - error[1, 2], error[0, 2] - error[2, 0],
                           error[1, 0] - error[0, 1]])
    moment = gains.kr * axis - gains.dr * (R @ data.qvel[3:6])  # qvel[3:6]: trunk axes
    return np.concatenate([force, moment])


class Balance:
    """The robot, its controller and the schedule: :meth:`inputs` gives a tick's stance
    and wrench, :meth:`apply` writes an allocation's torques (and the lifted leg's PD)
    and steps the simulation by one control period. ``frame``: the problem frame's
    axes ("world" or "trunk"; the wrench is turned into it)."""

    def __init__(self, scale: float = 1.0, gains: Gains | None = None, frame: str = "world"):
        self.gains = gains or Gains()
        self.model = model = go1_model()
        self.data = data = stand(model)
        self.frame = frame
        self.builder = MujocoProblemBuilder(model, FEET, origin="com", frame=frame, mu=0.5,
                                            fz_min=1.0, fz_max=300.0)
        self.schedule = {name: start * scale for name, start in SCHEDULE.items()}
        self.ticks = round(self.schedule["end"] / CONTROL_DT)
        self.substeps = max(1, round(CONTROL_DT / model.opt.timestep))
        self.home = data.subtree_com[1].copy()
        self.attitude = data.xmat[1].reshape(3, 3).copy()
        down = [data.site(FEET[i]).xpos[:2] for i in range(4) if i != LIFTED]
        self.shift = np.r_[np.mean(down, axis=0) - self.home[:2], 0.0]  # [m]
        self.lifted_dofs = self.builder.dofs[LIFTED]
        self.lifted_q = [model.joint(name).qposadr[0] for name in self.builder.joint_names[LIFTED]]

    def lifting(self, t: float) -> bool:
        return t >= self.schedule["lift"]

    def inputs(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The stance flags (4,) and the wrench (6,) [N, N m] at time ``t`` [s], and the
        push applied to the trunk."""
        schedule, data = self.schedule, self.data
        stance = np.ones(4, bool)
        stance[LIFTED] = not self.lifting(t)
        # the centre of mass moved smoothly over the centroid of the three feet that stay
        # down, during the shift phase
        ramp = np.clip((t - schedule["shift"]) / (schedule["lift"] - schedule["shift"]), 0.0, 1.0)
        target = self.home + (3 - 2 * ramp) * ramp**2 * self.shift
        data.xfrc_applied[1, :3] = PUSH if schedule["push"] <= t < schedule["push_end"] else 0.0
        wrench = pd_wrench(self.model, data, target, self.attitude, self.gains)
        if self.frame == "trunk":  # world -> trunk axes
            wrench = (wrench.reshape(2, 3) @ data.xmat[1].reshape(3, 3)).ravel()
        return stance, wrench

    def apply(self, allocation, t: float) -> None:
        """Write the stance legs' torques of ``allocation`` and the lifted leg's joint PD
        (to RAISED, its bias torques fed forward) as ``data.ctrl``; step one period."""
        data, gains, dofs = self.data, self.gains, self.lifted_dofs
        swing = np.zeros((4, 3))
        if self.lifting(t):
            swing[LIFTED] = (gains.joint_kp * (RAISED - data.qpos[self.lifted_q])
                             - gains.joint_kd * data.qvel[dofs] + data.qfrc_bias[dofs])
        data.ctrl[:] = self.builder.ctrl(allocation, swing)
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, data)


def run(allocator_spec: str = "qp-force", scale: float = 1.0, verbose: bool = True) -> dict:
    """Balance through the schedule (every phase times ``scale``); returns what happened:
    the trunk's lowest and highest height [m], its largest tilt [deg], the lifted foot's
    lowest height over the last 40 % of the lift [m], the ticks not OPTIMAL, the median
    build and allocate times [us]."""
    balance = Balance(scale)
    data, builder, schedule = balance.data, balance.builder, balance.schedule
    allocator = get_allocator(allocator_spec)
    heights, tilts, foot_up, not_ok, build_us, allocate_us = [], [], [], 0, [], []
    for tick in range(balance.ticks):
        t = tick * CONTROL_DT
        stance, wrench = balance.inputs(t)
        start = time.perf_counter()
        problem = builder.problem(data, stance, wrench)
        built = time.perf_counter()
        allocation = allocator.allocate(problem)
        build_us.append((built - start) * 1e6)
        allocate_us.append((time.perf_counter() - built) * 1e6)
        not_ok += not allocation.status.ok
        balance.apply(allocation, t)

        R = data.xmat[1].reshape(3, 3)
        heights.append(data.xpos[1, 2])
        tilts.append(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))
        if t >= schedule["lift"] + 0.6 * (schedule["end"] - schedule["lift"]):
            foot_up.append(data.site(FEET[LIFTED]).xpos[2])
    summary = {"height_min_m": min(heights), "height_max_m": max(heights),
               "tilt_max_deg": max(tilts), "lifted_foot_min_m": min(foot_up),
               "not_optimal": not_ok, "ticks": balance.ticks,
               "build_median_us": float(np.median(build_us)),
               "allocate_median_us": float(np.median(allocate_us))}
    if verbose:
        print(f"{balance.ticks} ticks at 1 kHz with {allocator.name}: trunk height "
              f"{summary['height_min_m']:.3f}..{summary['height_max_m']:.3f} m, tilt <= "
              f"{summary['tilt_max_deg']:.2f} deg, lifted foot >= "
              f"{summary['lifted_foot_min_m'] * 100:.1f} cm, not-optimal ticks {not_ok}, "
              f"median build {summary['build_median_us']:.1f} us, allocate "
              f"{summary['allocate_median_us']:.1f} us")
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--allocator", default="qp-force", help="allocator spec (default qp-force)")
    parser.add_argument("--scale", type=float, default=1.0, help="every phase's length times this")
    args = parser.parse_args()
    run(args.allocator, args.scale)


if __name__ == "__main__":
    main()
