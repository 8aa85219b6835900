"""A whole gait from a robot's model: the ``[gait]`` keys a URDF robot leaves out, by rule.

A config with only ``[robot] urdf`` and ``feet`` walks: every ``[gait]`` key it does not
give comes from :func:`derived_gait`, from three numbers read off the Pinocchio model
(docs/planning.md, "Derived gaits"):

- the **leg length** l [m]: the two distal segments of a leg summed (first to second joint
  is the hip's abduction offset, not length), ``|joint2 -> joint3| + |joint3 -> foot|``,
  the mean over the four legs;
- the **lateral offset** of the foot from its leg's first joint at the URDF's zero posture
  [m], the mean over the legs (how far out the legs hang when straight);
- the **centre of mass** at the zero posture, body frame [m].

and the gait's dimensionless numbers (:data:`GAITS`): the duty factor and lift-off phases,
the cycle time in units of the pendulum time sqrt(l/g), the Froude number Fr = v^2/(g l)
(robots of one shape walking at one Froude number are dynamically similar), and the step
height in units of l. The rules:

- ``body_height`` h = 2/3 l below the hips, to 1 cm (legs bent to about 100 deg at the knee),
  where every foot can follow its stroke and swing there within its joint limits; else the
  nearest height in 1 cm steps (higher first) where it can with 5 % to spare
  (:func:`reachable_height`; HyQ's thighs cannot at 2/3 l);
- ``foot_lateral_offset`` R0 = the zero posture's lateral offset, at least l / 10, to 0.01 mm;
- ``stroke_offset`` x_off = the centre of mass's x ahead of the hips' centre, to 1 cm (the
  stroke centred under the centre of mass);
- ``cycle_time`` T = tau sqrt(l/g), to 0.1 s; ``body_speed`` v = sqrt(Fr g l), to 0.01 m/s
  (0 for ``stand``); ``step_height`` = its share of l, to 1 cm, at least 1 cm;
- ``dt`` = 4 ms, halved until a cycle has at least :data:`MIN_SAMPLES` samples;
- ``swing_end_rates`` = "zero".

The constants were fitted so that the Unitree Go1 (l = 0.426 m) gets the values its preset
was hand-tuned to; every key stays overridable in the config file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footforce.dynamics import swing
from footforce.dynamics.floating_base import Evaluator
from footforce.dynamics.robot import Robot, pinocchio
from footforce.errors import UnreachableError


@dataclass(frozen=True)
class GaitRule:
    """A gait's dimensionless numbers: ``duty_factor`` [-], ``liftoff_phases`` (LF RF LH
    RH, fractions of the cycle), ``tau`` the cycle time in units of sqrt(l/g) [-],
    ``froude`` v^2/(g l) [-], ``step`` the step height in units of l [-]."""

    duty_factor: float
    liftoff_phases: tuple[float, float, float, float]
    tau: float
    froude: float
    step: float


#: the named gaits every four-legged robot has (``load_config(..., gait=NAME)``)
GAITS: dict[str, GaitRule] = {
    # the paper's wave walk, LH -> LF -> RH -> RF, with four feet down for 0.1 of the cycle
    # before each lift-off: at the paper's 3/4 the centre of mass crosses the support
    # diagonal at every switch, with no margin, and the closed loop falls at the first
    # lift-off (docs/planning.md, "Derived gaits")
    "wave": GaitRule(0.85, (0.25, 0.75, 0.0, 0.5), tau=9.6, froude=0.0024, step=0.07),
    # diagonal pairs LF+RH, RF+LH
    "trot": GaitRule(0.5, (0.0, 0.5, 0.5, 0.0), tau=2.4, froude=0.0215, step=0.14),
    # lateral pairs LF+LH, RF+RH
    "pace": GaitRule(0.5, (0.0, 0.5, 0.0, 0.5), tau=2.4, froude=0.0215, step=0.14),
    # front pair, then hind pair (no flight phase)
    "bound": GaitRule(0.5, (0.0, 0.0, 0.5, 0.5), tau=2.4, froude=0.0215, step=0.14),
    # all four feet down, the trunk still (one wave cycle long)
    "stand": GaitRule(1.0, (0.0, 0.0, 0.0, 0.0), tau=9.6, froude=0.0, step=0.0),
}
#: the gait of a config that names none
DEFAULT_GAIT = "wave"
#: body height below the hips, in leg lengths
HEIGHT_SHARE = 2.0 / 3.0
#: the least lateral foot offset, in leg lengths
MIN_LATERAL_SHARE = 0.1
#: the sample spacing to start from [s], and the fewest samples a cycle may have
DT, MIN_SAMPLES = 0.004, 100
#: how far from the rule's body height a reachable one is searched for, in leg lengths
HEIGHT_SEARCH = 0.3
#: the share of the stroke and of the body height a reachable height keeps to spare
REACH_MARGIN = 0.05
#: points of the swing :func:`_reaches` checks
SWING_POINTS = 9
#: the directions of the margin around each point: fore and aft, up and down
CORNERS = np.array([[sx, 0.0, sz] for sx in (-1, 1) for sz in (-1, 1)])


@dataclass(frozen=True)
class Measures:
    """What the rules read off a model: ``leg_length`` l [m], ``lateral_offset`` [m],
    ``com`` (3,) the centre of mass at the zero posture, body frame [m], ``hip_center``
    (3,) the mean of the legs' first joints, body frame [m], ``mass`` [kg]."""

    leg_length: float
    lateral_offset: float
    com: np.ndarray
    hip_center: np.ndarray
    mass: float


def measures(robot: Robot) -> Measures:
    """The model's :class:`Measures` (Pinocchio, zero posture, trunk level at the origin)."""
    pin = pinocchio()
    model = robot.model
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    com = np.array(pin.centerOfMass(model, data, q))
    lengths, laterals = [], []
    for leg, joints in enumerate(robot.leg_joints):
        foot = data.oMf[robot.foot_frames[leg]].translation
        knee, second = data.oMi[joints[2]].translation, data.oMi[joints[1]].translation
        lengths.append(np.linalg.norm(knee - second) + np.linalg.norm(foot - knee))
        laterals.append(abs(foot[1] - robot.hips[leg, 1]))
    return Measures(float(np.mean(lengths)), float(np.mean(laterals)), com, robot.hips.mean(axis=0),
                    robot.total_mass)


def _round(value: float, step: float) -> float:
    return round(round(value / step) * step, 10)


def rule_height(m: Measures) -> float:
    """The body height rule's own value [m]: 2/3 l below the hips, to 1 cm (before
    :func:`reachable_height` checks it against the joint limits)."""
    return _round(HEIGHT_SHARE * m.leg_length - m.hip_center[2], 0.01)


def derived_gait(robot: Robot, gait: str = DEFAULT_GAIT, gravity: float = 9.81) -> dict[str, object]:
    """Every ``[gait]`` key of gait ``gait`` (one of :data:`GAITS`) for ``robot``, by the
    module's rules; ``gravity`` [m/s^2] sets the pendulum time and the Froude speed."""
    rule = GAITS[gait]
    m = measures(robot)
    l = m.leg_length
    cycle_time = max(_round(rule.tau * math.sqrt(l / gravity), 0.1), 0.1)
    dt = DT
    while cycle_time / dt < MIN_SAMPLES - 1e-9:
        dt /= 2
    values = {
        "duty_factor": rule.duty_factor,
        "cycle_time": cycle_time,
        "liftoff_phases": list(rule.liftoff_phases),
        "body_height": rule_height(m),
        "body_speed": _round(math.sqrt(rule.froude * gravity * l), 0.01),
        "foot_lateral_offset": _round(max(m.lateral_offset, MIN_LATERAL_SHARE * l), 1e-5),
        "stroke_offset": _round(m.com[0] - m.hip_center[0], 0.01),
        "step_height": max(_round(rule.step * l, 0.01), 0.01) if rule.step else 0.0,
        "swing_end_rates": "zero",
        "dt": dt,
    }
    values["body_height"] = reachable_height(robot, values, l)
    return values


def _reaches(evaluator: Evaluator, values: dict, height: float, margin: float = REACH_MARGIN) -> bool:
    """Can every foot follow its path of one cycle within its joint limits, the trunk level
    at ``height`` [m] above the feet and moving at the gait's speed: the ends of its stroke
    and :data:`SWING_POINTS` points of its swing (body frame), with ``margin`` to spare (the
    trunk that share of the height higher and lower, the stroke that much longer: a planned
    trunk heaves, surges and tilts)?"""
    robot = evaluator.robot
    v, beta, period = values["body_speed"], values["duty_factor"], values["cycle_time"]
    stroke = v * beta * period  # [m] the foot's travel back along the body in stance
    spare = margin * np.array([stroke, 0.0, height])
    s = np.linspace(0.0, (1.0 - beta) * period, SWING_POINTS)
    path = np.zeros((SWING_POINTS, 3))
    if beta < 1.0:
        zero, travel = np.zeros(3), np.array([v * period, 0.0, 0.0])
        coefficients = swing.swing_coefficients(zero, zero, zero, travel / 2 + [0.0, 0.0, values["step_height"]],
                                                travel, zero, zero, (1.0 - beta) * period)
        path = swing.evaluate(coefficients, s[:, None], (1.0 - beta) * period)[0]
        path[:, 0] -= v * s  # the trunk moves on meanwhile
    for leg in range(4):
        lift_off = np.array([robot.hips[leg, 0] + values["stroke_offset"] - stroke / 2,
                             robot.hips[leg, 1] + robot.sides[leg] * values["foot_lateral_offset"], -height])
        points = np.vstack([lift_off + path, lift_off + [stroke, 0.0, 0.0]])
        targets = (points[:, None, :] + CORNERS[None] * spare).reshape(-1, 3) if margin else points
        try:
            evaluator.inverse_kinematics(leg, targets)
        except UnreachableError:
            return False
    return True


def reachable_height(robot: Robot, values: dict, leg_length: float) -> float:
    """``values``' body height [m] where every foot can follow its path there
    (:func:`_reaches` with no margin), else the nearest in 1 cm steps (higher first) where
    it can with :data:`REACH_MARGIN`, within :data:`HEIGHT_SEARCH` leg lengths; the rule's
    own where none is (the walk then says which foot cannot follow)."""
    rule = values["body_height"]
    if robot.closed_form_ik is not None:
        return rule
    evaluator = Evaluator(robot)
    if _reaches(evaluator, values, rule, margin=0.0):
        return rule
    for k in range(1, int(HEIGHT_SEARCH * leg_length / 0.01) + 1):
        for height in (_round(rule + 0.01 * k, 0.01), _round(rule - 0.01 * k, 0.01)):
            if height > 0 and _reaches(evaluator, values, height):
                return height
    return rule


def describe(robot: Robot, gait: str = DEFAULT_GAIT, gravity: float = 9.81) -> list[str]:
    """Lines saying what the rules read off ``robot`` and what they chose for ``gait``."""
    m = measures(robot)
    values = derived_gait(robot, gait, gravity)
    rule = GAITS[gait]
    pendulum = math.sqrt(m.leg_length / gravity)
    by_rule = rule_height(m)
    height = (f"2/3 l = {values['body_height']} m" if values["body_height"] == by_rule else
              f"{values['body_height']} m (2/3 l = {by_rule} m: a foot cannot follow its path within its joint limits)")
    return [
        f"model: leg length l = {m.leg_length:.4f} m, feet {m.lateral_offset:.4f} m out of the hips at the zero posture, "
        f"centre of mass x = {m.com[0] - m.hip_center[0]:+.4f} m from the hips' centre, mass {m.mass:.3f} kg",
        f"gait {gait!r}: duty factor {rule.duty_factor}, lift-off phases {list(rule.liftoff_phases)}; "
        f"T = {rule.tau} sqrt(l/g) = {rule.tau * pendulum:.4f} s -> {values['cycle_time']} s, "
        f"v = sqrt({rule.froude} g l) = {math.sqrt(rule.froude * gravity * m.leg_length):.4f} m/s -> {values['body_speed']} m/s",
        f"  body_height = {height}, foot_lateral_offset = {values['foot_lateral_offset']:.5g} m, "
        f"stroke_offset = {values['stroke_offset']} m, step_height = {rule.step} l -> {values['step_height']} m, "
        f"dt = {values['dt']} s ({round(values['cycle_time'] / values['dt'])} samples)",
    ]


def config_lines(config) -> list[str]:
    """What a :class:`~dynamics.config.Config` holds, one ``section.key = value`` a line, the
    keys derived from the model marked, after what the rules read off a URDF robot's model
    (``footforce list --config FILE``)."""
    lines = [f"config {config.name!r}: {config.robot.total_mass:.3f} kg"]
    if config.robot.path is not None:  # a URDF robot (the rules are for URDF robots; the DH robot gives its gait)
        lines += ["  " + line for line in describe(config.robot, config.gait_name, config.wrench.gravity)]
    sections = ("robot", "gait", "wrench", "plan")
    for key, value in sorted(config.values.items(), key=lambda item: sections.index(item[0].split(".")[0])):
        lines.append(f"  {key} = {value!r}" + ("  (derived)" if key in config.derived else ""))
    return lines
