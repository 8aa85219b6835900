"""Robots from URDFs through the gait engine, checked against Pinocchio read independently
(tests/footforce_testing/urdf_reference.py): feet, Jacobians, rates, wrench and free torques
at the planned states, and the floating-base equation of motion with allocated forces."""

import numpy as np
import pytest

from footforce import dynamics
from footforce.allocation import AllocationProblem, Status, get_allocator
from footforce import errors as dynamics_errors
from footforce_testing.urdf_reference import UrdfReference

GAIT = """
[gait]
duty_factor = 0.85
cycle_time = {T}
liftoff_phases = [0.25, 0.75, 0.0, 0.5]
body_height = {h}
body_speed = {v}
foot_lateral_offset = {R0}
stroke_offset = {xo}
step_height = {hs}
swing_end_rates = "zero"
dt = {dt}
[wrench]
weight = "total"
moment_about = "origin"
gravity = 9.81
[plan]
method = "level"
"""
#: four-legged URDFs example-robot-data ships that are no preset, described by the two keys
OTHERS = {
    "anymal_c": ('urdf = "anymal_c_simple_description/anymal"\nfeet = ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]',
                 dict(T=2.0, h=0.5, v=0.1, R0=0.2, hs=0.04, xo=0.0, dt=0.008)),
    "hyq": ('urdf = "hyq_no_sensors"\nfeet = ["lf_foot", "rf_foot", "lh_foot", "rh_foot"]',
            dict(T=2.0, h=0.6, v=0.1, R0=0.05, hs=0.04, xo=0.0, dt=0.008)),
}
PRESETS = ["go1", "a1", "solo12"]


def other_config(tmp_path_factory, name):
    robot, gait = OTHERS[name]
    path = tmp_path_factory.mktemp(name) / f"{name}.toml"
    path.write_text(f"[robot]\n{robot}\n" + GAIT.format(**gait))
    return dynamics.load_config(path)


@pytest.fixture(scope="module", params=PRESETS + list(OTHERS))
def walked(request, tmp_path_factory):
    name = request.param
    if name in PRESETS:
        config = dynamics.load_config(name, {"plan.method": "level"})  # this file checks the level trunk
    else:
        config = other_config(tmp_path_factory, name)
    return dynamics.walk(config), UrdfReference.of(config)


def samples(trajectory, step=7):
    return range(0, len(trajectory), step)


def test_arrays_and_names(walked):
    traj, _ = walked
    n = len(traj)
    assert traj.q.shape == traj.qd.shape == traj.qdd.shape == traj.feet.shape == traj.free_torques.shape == (n, 4, 3)
    assert traj.jacobians.shape == (n, 4, 3, 3) and traj.wrench.shape == (n, 6) and traj.stance.shape == (n, 4)
    np.testing.assert_array_equal(traj.rotations, np.broadcast_to(np.eye(3), (4, 3, 3)))
    for name in ("base_position", "base_velocity", "base_acceleration"):
        assert getattr(traj, name).shape == (n, 3)
    np.testing.assert_allclose(traj.base_position[:, 2], traj.config.gait.body_height)
    assert traj.config.robot.joint_names.shape == (4, 3)
    assert traj.config.wrench.model == "floating-base"


def test_feet_and_jacobians_against_pinocchio(walked):
    traj, ref = walked
    for k in samples(traj):
        q, _, _ = ref.state(traj, k)
        feet, jac = ref.feet_and_jacobians(q)
        np.testing.assert_allclose(traj.feet[k], feet, rtol=0, atol=1e-12)
        for leg in range(4):
            np.testing.assert_allclose(traj.jacobians[k, leg], jac[leg][:, ref.iv[leg]], rtol=0, atol=1e-12)
            others = np.delete(jac[leg][:, 6:], ref.iv[leg] - 6, axis=1)
            assert not others.any()  # a foot moves with its own leg's joints only


def test_stance_feet_on_the_ground_where_planned(walked):
    """IK to 1e-10 m: a stance foot sits at its leg's first joint + the stance offset, at
    z = -h; in the world it does not move; J q̇ = (-v, 0, 0) and its acceleration is zero."""
    traj, ref = walked
    config = traj.config
    g, hips = config.gait, config.robot.hips
    sched = dynamics.schedule(traj.t, g.cycle_time, g.duty_factor, g.liftoff_phases)
    on = traj.stance
    x = hips[None, :, 0] + g.stroke_offset + g.stroke / 2 - g.body_speed * sched.stance_time
    np.testing.assert_allclose(traj.feet[..., 0][on], x[on], rtol=0, atol=1e-10)
    np.testing.assert_allclose(traj.feet[..., 1][on], (hips[:, 1] + config.robot.sides * g.foot_lateral_offset)[None].repeat(len(traj), 0)[on], rtol=0, atol=1e-10)
    np.testing.assert_allclose(traj.feet[..., 2][on], -g.body_height, rtol=0, atol=1e-10)
    velocity = np.einsum("nlij,nlj->nli", traj.jacobians, traj.qd)
    np.testing.assert_allclose(velocity[on], np.tile([-g.body_speed, 0, 0], (on.sum(), 1)), rtol=0, atol=1e-9)
    for k in samples(traj):
        acc = ref.foot_accelerations(*ref.state(traj, k))
        np.testing.assert_allclose(acc[on[k]], 0.0, rtol=0, atol=1e-8)  # world: the foot stands still


def test_wrench_and_free_torques_are_the_rnea_rows(walked):
    traj, ref = walked
    for k in samples(traj):
        tau = ref.rnea(*ref.state(traj, k))
        scale = np.abs(tau).max()
        np.testing.assert_allclose(traj.wrench[k], tau[:6], rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(traj.free_torques[k], tau[ref.iv], rtol=0, atol=1e-11 * scale)


def test_joint_paths_are_continuous_and_rates_consistent(walked):
    """No jump anywhere (the swing polynomial starts and ends on the stance postures), and
    central differences of q match qd to their truncation error away from contact switches."""
    traj, _ = walked
    dt, qd_max = traj.dt, np.abs(traj.qd).max()
    steps = np.abs(np.diff(traj.q, axis=0, append=traj.q[:1]))
    assert steps.max() < 1.5 * qd_max * dt
    switch = traj.stance != np.roll(traj.stance, 1, axis=0)
    near = switch | np.roll(switch, -1, axis=0) | np.roll(switch, 1, axis=0)
    fd = (np.roll(traj.q, -1, axis=0) - np.roll(traj.q, 1, axis=0)) / (2 * dt)
    assert np.abs(fd - traj.qd)[~near].max() < 1e-2 * qd_max  # O(dt^2) truncation, dt <= 8 ms


@pytest.mark.parametrize("allocator", ["min-torque", "qp-force"])
def test_floating_base_equation_of_motion_with_allocated_forces(walked, allocator):
    """rnea(q, v, a) = S^T tau + sum_i J_i^T F_i with the allocated forces, tau = free - J^T F."""
    traj, ref = walked
    if allocator == "qp-force" and traj.config.name not in PRESETS:
        pytest.skip("the test gaits of ANYmal-C and HyQ are not admissible at every sample (no friction-feasible forces)")
    allocate = get_allocator(allocator).allocate
    config = traj.config
    worst = 0.0
    for k in samples(traj, 3):
        idx = np.flatnonzero(traj.stance[k])
        problem = AllocationProblem(traj.feet[k, idx], traj.wrench[k], jacobians=traj.jacobians[k, idx],
                                    rotations=traj.rotations[idx], joint_rates=traj.qd[k, idx],
                                    free_torques=traj.free_torques[k, idx], mu=1.0,
                                    torque_limits=config.robot.torque_limits[idx],
                                    joule_weights=config.robot.joule_weights[idx])
        allocation = allocate(problem)
        # qp-force meets every constraint; min-torque (a closed form) meets the equilibrium
        assert allocation.status in ((Status.OPTIMAL,) if allocator == "qp-force" else (Status.OPTIMAL, Status.INADMISSIBLE)), allocation.reason
        forces = np.zeros((4, 3))
        forces[idx] = allocation.forces
        tau_legs = traj.free_torques[k] - np.einsum("lji,lj->li", traj.jacobians[k], forces)
        q, v, a = ref.state(traj, k)
        lhs = ref.rnea(q, v, a)
        _, jac = ref.feet_and_jacobians(q)
        rhs = np.einsum("lji,lj->i", jac, forces)
        rhs[ref.iv] += tau_legs
        worst = max(worst, np.abs(lhs - rhs).max() / np.abs(lhs).max())
    assert worst <= 1e-8


def test_limits_and_motors_from_the_urdf_and_preset(walked):
    traj, ref = walked
    robot = traj.config.robot
    np.testing.assert_array_equal(robot.torque_limits, ref.model.effortLimit[ref.iv])
    m = robot.motors
    np.testing.assert_allclose(robot.joule_weights[2], m.winding_resistances / (m.torque_constants * m.gear_ratios) ** 2)
    assert robot.total_mass == pytest.approx(sum(i.mass for i in ref.model.inertias))


def test_go1_values():
    robot = dynamics.load_config("go1").robot
    assert robot.joint_names[1].tolist() == ["FR_hip_joint", "FR_thigh_joint", "FR_calf_joint"]
    assert robot.torque_limits[0].tolist() == [23.7, 23.7, 35.55]
    np.testing.assert_allclose(robot.joule_weights[0], 0.15 / (0.09 * np.array([6.33, 6.33, 9.495])) ** 2)
    assert robot.total_mass == pytest.approx(13.100529)


def test_static_wrench_on_a_urdf_robot_is_the_weight():
    config = dynamics.load_config("solo12", {"wrench.model": "static"})
    traj = dynamics.walk(config)
    expected = np.zeros(6)
    expected[2] = config.robot.total_mass * 9.81
    np.testing.assert_allclose(traj.wrench, np.broadcast_to(expected, traj.wrench.shape), rtol=0, atol=1e-12)
    cog = dynamics.walk(dynamics.load_config("solo12", {"wrench.model": "static", "wrench.moment_about": "cog"}))
    assert np.abs(cog.wrench[:, 3:5]).max() > 0 and not cog.wrench[:, 5].any()


def test_dh_robot_keeps_its_arrays_and_gains_the_planned_base():
    config = dynamics.load_config("paper", warn_unphysical=False)
    traj = dynamics.walk(config)
    assert config.wrench.model == "static"
    assert config.robot.joint_names[0].tolist() == ["LF_q1", "LF_q2", "LF_q3"]
    assert np.all(np.isinf(config.robot.torque_limits))
    np.testing.assert_allclose(traj.base_position[:, 0], 0.05 * traj.t)
    np.testing.assert_allclose(traj.base_velocity, np.tile([0.05, 0.0, 0.0], (len(traj), 1)))
    assert not traj.base_acceleration.any()


# ---------------------------------------------------------------------- bad input, one line each
def go1_file(tmp_path, robot="", gait=None):
    path = tmp_path / "robot.toml"
    path.write_text(f'base = "go1"\n[robot]\n{robot}\n' + ("[gait]\n" + gait if gait else ""))
    return path


@pytest.mark.parametrize("robot, message", [
    ('urdf = "missing/robot.urdf"', r"robot\.urdf = '.*missing/robot\.urdf': no such file"),
    ('urdf = "go11"', r"robot\.urdf = 'go11' is neither a \.urdf file nor a robot example-robot-data ships; closest: \[.*'go1'"),
    ('feet = ["FL_foot", "FR_foot", "RL_foot", "RR_fot"]', r"frame 'RR_fot' \(RH\) is not in go1\.urdf; closest frames: \['RR_foot'"),
    ('urdf = "anymal"', r"robot\.urdf = 'anymal' is ambiguous: example-robot-data ships 2 robots of that name; give "
                        r"one of \['anymal_b_simple_description/anymal', 'anymal_c_simple_description/anymal'\]$"),
    # another robot's naming: the frames sharing a word, and the legs' end frames
    ('feet = ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]', r"frame 'LF_FOOT' \(LF\) is not in go1\.urdf; closest frames: "
     r"\[('\w\w_foot', ){3}'\w\w_foot', .*\]; the frames at the end of each leg: \['FL_foot', 'FR_foot', 'RL_foot', 'RR_foot'\]$"),
    ('feet = ["toe", "FR_foot", "RL_foot", "RR_foot"]', r"frame 'toe' \(LF\) is not in go1\.urdf; the frames at the end of each "
     r"leg: \['FL_foot', 'FR_foot', 'RL_foot', 'RR_foot'\]$"),
    ('feet = ["FL_thigh", "FR_foot", "RL_foot", "RR_foot"]', r"the leg of 'FL_thigh' has 2 actuated joints \['FL_hip_joint', 'FL_thigh_joint'\], not 3"),
    ('feet = ["FR_foot", "FL_foot", "RL_foot", "RR_foot"]', r"'FR_foot' is given as LF but its leg starts at .*LF RF LH RH order"),
    ('link_lengths = [0.1, 0.1, 0.1]', r"robot\.link_lengths does not go with robot\.urdf/robot\.feet"),
    ('feet = ["FL_foot"]', r"robot\.feet must be a list of 4 names"),
])
def test_bad_robot_keys(tmp_path, robot, message):
    with pytest.raises(dynamics_errors.ConfigError, match=message) as info:
        dynamics.load_config(go1_file(tmp_path, robot))
    assert "\n" not in str(info.value)


def test_unparsable_urdf(tmp_path):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(dynamics_errors.ConfigError, match=r"broken\.urdf'?: Pinocchio cannot parse it") as info:
        dynamics.load_config(go1_file(tmp_path, 'urdf = "broken.urdf"'))
    assert "\n" not in str(info.value)


def test_a_stance_foot_out_of_reach_names_the_foot():
    config = dynamics.load_config("go1", {"gait.body_height": 0.5})
    with pytest.raises(dynamics_errors.ConfigError, match=r"the 'FL_foot' foot cannot follow its stance path.*body_height = 0\.5 m.*"
                                                          r"the LF foot 'FL_foot' cannot reach \[.*\] m \(body frame\)"):
        dynamics.walk(config)


def test_the_paper_robot_has_a_floating_base_wrench_too():
    """One robot type: the DH robot's floating-base wrench is Newton's law for its centre of
    mass, F = m (c'' + g e_z), c from the paper leg's own forward kinematics (not Pinocchio)
    and c'' by central differences along the cycle (checked away from the contact switches)."""
    config = dynamics.load_config("paper", {"wrench.model": "floating-base", "gait.dt": 0.001}, warn_unphysical=False)
    traj = dynamics.walk(config)
    robot, leg = config.robot, config.robot.leg
    frames = leg.frames(traj.q)[..., 1:, :, :]  # (N, 4, 3 links, 4, 4) leg frame
    com_leg = np.einsum("nljab,jb->nlja", frames[..., :3, :3], leg.link_coms) + frames[..., :3, 3]
    com_body = np.einsum("lab,nljb->nlja", robot.rotations, com_leg) + robot.hips[None, :, None, :]
    c = np.einsum("nlja,j->na", com_body, leg.link_masses) / robot.total_mass  # trunk COM at the origin
    dt = config.gait.dt
    c_dd = (np.roll(c, -1, axis=0) - 2 * c + np.roll(c, 1, axis=0)) / dt**2  # periodic cycle
    switch = np.any(traj.stance != np.roll(traj.stance, 1, axis=0), axis=1)
    away = ~np.any([np.roll(switch, k) for k in range(-5, 6)], axis=0)  # 5 ms either side, around the cycle
    expected = robot.total_mass * (c_dd + [0.0, 0.0, config.wrench.gravity])
    np.testing.assert_allclose(traj.wrench[away, :3], expected[away], rtol=0, atol=1e-4 * robot.total_mass * 9.81)
    assert np.abs(traj.wrench[:, 2] - robot.total_mass * 9.81).max() > 1e-3  # the legs' motion is in it


def test_floating_base_needs_the_plain_wrench():
    with pytest.raises(dynamics_errors.ConfigError, match=r"wrench\.moment_about = 'cog' applies to wrench\.model = 'static' only"):
        dynamics.load_config("go1", {"wrench.moment_about": "cog"})


def test_missing_pinocchio_and_robot_data(monkeypatch):
    import importlib.metadata
    import sys

    monkeypatch.setitem(sys.modules, "pinocchio", None)  # `import pinocchio` raises ImportError
    with pytest.raises(dynamics_errors.MissingDependency, match=r"'pinocchio', which does not import; install it with `pip install pin`$"):
        dynamics.load_config("go1")
    monkeypatch.undo()

    def absent(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", absent)
    with pytest.raises(dynamics_errors.MissingDependency, match=r"install it with `pip install example-robot-data`$"):
        dynamics.load_config("go1")
