"""The centroidal trunk plan and the derived gaits, against references written here: a
rigid body's Newton-Euler, Pinocchio's RNEA and centroidal momentum read independently
(tests/footforce_testing/urdf_reference.py), the URDF's published link lengths."""

import numpy as np
import pinocchio as pin
import pytest

from footforce import dynamics, errors
from footforce.allocation import BatchProblem, get_allocator
from footforce.dynamics import derive
from footforce.dynamics.centroidal import GAP_TOLERANCE, Dynamics, PlanSettings, TrunkPath, plan_trunk
from footforce.dynamics.gait import sample_times, schedule
from footforce.dynamics.planned_walk import planned_arrays
from footforce.dynamics.urdf import resolve_urdf, urdf_robot
from footforce_testing.urdf_reference import UrdfReference

G = 9.81


# ---------------------------------------------------------------------- a rigid body, by hand
class RigidBody:
    """A 12 kg box-like trunk with massless legs: Newton-Euler about its body origin."""

    mass = 12.0
    com = np.array([0.02, 0.005, -0.03])  # body frame [m]
    inertia_com = np.diag([0.05, 0.2, 0.22])  # about the centre of mass, body frame [kg m^2]

    def newton_euler(self, R, p_dd, w, w_d):
        """The contact wrench (force, moment about the body origin), world frame, (N, 6)."""
        m, c = self.mass, np.einsum("nij,j->ni", R, self.com)
        I_c = R @ self.inertia_com @ np.transpose(R, (0, 2, 1))
        a_com = p_dd + np.cross(w_d, c) + np.cross(w, np.cross(w, c))
        force = m * (a_com + [0.0, 0.0, G])
        moment = np.einsum("nij,nj->ni", I_c, w_d) + np.cross(w, np.einsum("nij,nj->ni", I_c, w)) + np.cross(c, force)
        return np.concatenate([force, moment], axis=1)

    def __call__(self, path: TrunkPath) -> Dynamics:
        R = path.orientation
        c = np.einsum("nij,j->ni", R, self.com)
        C = np.array([[[0, -z, y], [z, 0, -x], [-y, x, 0]] for x, y, z in c])
        I_o = R @ self.inertia_com @ np.transpose(R, (0, 2, 1)) + self.mass * (
            np.einsum("ni,ni->n", c, c)[:, None, None] * np.eye(3) - np.einsum("ni,nj->nij", c, c))
        inertia = np.block([[self.mass * np.broadcast_to(np.eye(3), C.shape), -self.mass * C], [self.mass * C, I_o]])
        return Dynamics(self.newton_euler(R, path.acceleration, path.angular_velocity, path.angular_acceleration),
                        inertia, np.concatenate([np.broadcast_to(np.eye(3), C.shape), -C], axis=2))


HIPS = np.array([[0.19, 0.13, 0.0], [0.19, -0.13, 0.0], [-0.19, 0.13, 0.0], [-0.19, -0.13, 0.0]])


def rigid_case(beta, phases, T, v, dt=0.004, h=0.28):
    t = sample_times(T, dt)
    sched = schedule(t, T, beta, phases)
    feet = np.zeros((len(t), 4, 3))
    feet[..., 0] = v * (t[:, None] - sched.stance_time) + HIPS[:, 0] + beta * v * T / 2
    feet[..., 1] = HIPS[:, 1]
    return TrunkPath.level(t, h, v), sched, np.where(sched.stance[..., None], feet, 0.0)


@pytest.fixture(scope="module", params=["trot", "wave"])
def rigid_plan(request):
    body = RigidBody()
    if request.param == "trot":
        nominal, sched, feet = rigid_case(0.5, [0.0, 0.5, 0.5, 0.0], 0.5, 0.3)
    else:
        nominal, sched, feet = rigid_case(0.75, [0.25, 0.75, 0.0, 0.5], 1.0, 0.1)
    settings = PlanSettings(mu=0.5, fz_min=0.02 * body.mass * G)
    return body, nominal, sched, feet, settings, plan_trunk(nominal, nominal.t[-1] + nominal.t[0], sched.stance,
                                                             feet, body.mass, G, body, settings)


def test_rigid_plan_meets_newton_euler(rigid_plan):
    body, nominal, sched, feet, settings, plan = rigid_plan
    assert plan.status == "optimal", plan.reason
    path = plan.path
    wrench = body.newton_euler(path.orientation, path.acceleration, path.angular_velocity, path.angular_acceleration)
    forces = plan.forces
    made = np.concatenate([forces.sum(1), np.cross(feet - path.position[:, None], forces).sum(1)], axis=1)
    assert np.abs(made - wrench).max() <= GAP_TOLERANCE * body.mass * G  # the plan's convergence test
    on = sched.stance
    assert not forces[~on].any()
    fz, tangential = forces[on][:, 2], np.linalg.norm(forces[on][:, :2], axis=1)
    assert fz.min() >= settings.fz_min - 1e-9
    assert np.all(tangential <= settings.mu * fz + 1e-9)  # inside the cone, so inside any pyramid of that mu


def test_rigid_plan_is_a_periodic_c2_spline(rigid_plan):
    _, nominal, _, _, _, plan = rigid_plan
    path, n = plan.path, len(nominal.t)
    T = nominal.t[-1] + nominal.t[0]
    dt = T / n
    advance = np.array([nominal.velocity[0, 0] * T, 0.0, 0.0])
    nxt = np.roll(np.arange(n), -1)
    for x, xd, xdd, shift in ((path.position, path.velocity, path.acceleration, advance),
                              (path.angles, path.angle_rates, path.angle_accelerations, np.zeros(3))):
        x1 = x[nxt] + np.where(nxt[:, None] == 0, shift, 0.0)
        np.testing.assert_allclose(x1, x + dt * xd + dt ** 2 / 6 * (2 * xdd + xdd[nxt]), rtol=0, atol=1e-10)
        np.testing.assert_allclose(xd[nxt], xd + dt / 2 * (xdd + xdd[nxt]), rtol=0, atol=1e-9)
    # the angular velocity is the rotation's rate: R_{k+1} R_k^T = exp(w dt), to second order in dt
    # (a few per cent where the acceleration turns at a contact switch)
    R = path.orientation
    step = R[nxt] @ np.transpose(R, (0, 2, 1))
    w_fd = np.stack([step[:, 2, 1] - step[:, 1, 2], step[:, 0, 2] - step[:, 2, 0], step[:, 1, 0] - step[:, 0, 1]], 1) / (2 * dt)
    w_mid = 0.5 * (path.angular_velocity + path.angular_velocity[nxt])
    assert np.abs(w_fd - w_mid).max() <= 0.02 * np.abs(w_mid).max()
    assert np.median(np.abs(w_fd - w_mid)) <= 1e-3 * np.abs(w_mid).max()
    # the trunk keeps near the nominal path: the plan sways, it does not wander
    assert np.abs(path.position - nominal.position).max() < 0.02
    assert np.abs(path.angles).max() < np.radians(2)


def test_level_trot_is_infeasible_the_plan_is_not():
    """Two diagonal feet cannot hold a level trunk whose centre of mass is off their line."""
    body = RigidBody()
    nominal, sched, feet = rigid_case(0.5, [0.0, 0.5, 0.5, 0.0], 0.5, 0.3)
    level = body(nominal).wrench
    # the moment about the diagonal through two stance feet must vanish for any forces there
    k = 10
    a, b = feet[k][sched.stance[k]]
    axis = (b - a) / np.linalg.norm(b - a)
    arm = a - nominal.position[k]
    assert abs(axis @ (level[k, 3:] - np.cross(arm, level[k, :3]))) > 0.05  # [N m]: no forces make it


def test_infeasible_plan_names_its_instants():
    body = RigidBody()
    nominal, sched, feet = rigid_case(0.5, [0.0, 0.5, 0.5, 0.0], 0.5, 0.3)
    settings = PlanSettings(fz_min=0.6 * body.mass * G)  # two feet, each 0.6 of the weight: no way
    plan = plan_trunk(nominal, 0.5, sched.stance, feet, body.mass, G, body, settings)
    assert plan.status == "infeasible"
    np.testing.assert_array_equal(plan.infeasible, np.arange(len(nominal.t)))
    assert "instants" in plan.reason and "mu = 0.5" in plan.reason


# ---------------------------------------------------------------------- a robot: Go1 trotting
def go1_config(gait):
    base = dynamics.load_config("go1")
    return base.with_overrides({f"gait.{k}": v for k, v in derive.derived_gait(base.robot, gait).items()})


@pytest.fixture(scope="module")
def go1_trot():
    config = go1_config("trot")
    g = config.gait
    t = sample_times(g.cycle_time, g.dt)
    sched = schedule(t, g.cycle_time, g.duty_factor, g.liftoff_phases)
    settings = PlanSettings(mu=0.5, fz_min=0.02 * config.robot.total_mass * G)
    arrays, plan = planned_arrays(config, sched, settings)
    return config, sched, arrays, plan, settings


def reference_state(ref, arrays, k):
    """Pinocchio (q, v, a) at sample k of the planned trunk, written from the brief's formulas."""
    R = arrays["base_orientation"][k]
    q = pin.neutral(ref.model)
    q[:3], q[3:7] = arrays["base_position"][k], pin.Quaternion(R).coeffs()
    q[ref.iq] = arrays["q"][k]
    v, a = np.zeros(ref.model.nv), np.zeros(ref.model.nv)
    v[:3], v[3:6] = R.T @ arrays["base_velocity"][k], R.T @ arrays["base_angular_velocity"][k]
    a[:3] = R.T @ arrays["base_acceleration"][k] - np.cross(v[3:6], v[:3])
    a[3:6] = R.T @ arrays["base_angular_acceleration"][k]
    v[ref.iv], a[ref.iv] = arrays["qd"][k], arrays["qdd"][k]
    return q, v, a


def test_robot_plan_converges(go1_trot):
    _, _, _, plan, _ = go1_trot
    assert plan.status == "optimal", plan.reason
    assert plan.residual <= 1e-6 * 13.1 * G


def test_robot_wrench_is_pinocchio_rnea_and_centroidal_momentum(go1_trot):
    config, sched, arrays, _, _ = go1_trot
    ref = UrdfReference.of(config)
    mass = sum(i.mass for i in ref.model.inertias[1:])
    for k in range(0, len(sched.t), 5):
        q, v, a = reference_state(ref, arrays, k)
        # the state is the planned trunk's: its origin's classical acceleration, world frame
        pin.forwardKinematics(ref.model, ref.data, q, v, a)
        trunk = pin.getClassicalAcceleration(ref.model, ref.data, 1, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(trunk.linear, arrays["base_acceleration"][k], rtol=0, atol=1e-12)
        tau = ref.rnea(q, v, a)
        np.testing.assert_allclose(arrays["wrench"][k], tau[:6], rtol=0, atol=1e-9)
        np.testing.assert_allclose(arrays["free_torques"][k], tau[ref.iv], rtol=0, atol=1e-9)
        # Newton-Euler of the whole robot about its centre of mass: the contact wrench
        # (world) is m (c'' + g) and the centroidal momentum's rate plus c x m(c'' + g)
        pin.computeCentroidalMomentumTimeVariation(ref.model, ref.data, q, v, a)
        pin.centerOfMass(ref.model, ref.data, q, v, a)
        R = arrays["base_orientation"][k]
        force, moment_origin = R @ arrays["wrench"][k, :3], R @ arrays["wrench"][k, 3:]
        c = ref.data.com[0]
        np.testing.assert_allclose(force, mass * (ref.data.acom[0] + [0.0, 0.0, G]), rtol=0, atol=1e-9 * mass * G)
        moment_com = moment_origin - np.cross(c - q[:3], force)
        np.testing.assert_allclose(moment_com, ref.data.dhg.angular, rtol=0, atol=1e-9 * mass * G)


def test_robot_stance_feet_stay_still_in_the_world(go1_trot):
    _, sched, arrays, _, _ = go1_trot
    world = arrays["base_position"][:, None] + np.einsum("nij,nlj->nli", arrays["base_orientation"], arrays["feet"])
    for leg in range(4):
        on = sched.stance[:, leg]
        touchdown = np.round(sched.t[on] - sched.stance_time[on, leg], 9)
        for start in np.unique(touchdown):
            same = world[on, leg][touchdown == start]
            assert np.abs(same - same[0]).max() < 1e-9
        assert np.abs(world[on, leg, 2]).max() < 1e-9  # on the ground


def test_robot_allocation_is_admissible_and_meets_the_equation_of_motion(go1_trot):
    config, sched, arrays, _, settings = go1_trot
    R = arrays["base_orientation"]
    normals = np.broadcast_to(np.transpose(R, (0, 2, 1))[:, None, :, 2], (len(R), 4, 3))  # R^T e_z
    problem = BatchProblem(arrays["feet"], sched.stance, arrays["wrench"], mu=settings.mu, normals=normals)
    result = get_allocator("qp-force").allocate_batch(problem)
    assert result.ok_mask.all()
    ref = UrdfReference.of(config)
    weight = config.robot.total_mass * G
    for k in range(0, len(sched.t), 3):
        q, v, a = reference_state(ref, arrays, k)
        _, J = ref.feet_and_jacobians(q)  # world-aligned, by the full velocity
        forces_world = np.einsum("ij,lj->li", R[k], result.forces[k])
        generalised = sum(J[leg].T @ forces_world[leg] for leg in range(4))
        tau = ref.rnea(q, v, a)
        # the trunk rows need no actuator: the feet make them
        assert np.abs(tau[:6] - generalised[:6]).max() <= 1e-8 * weight


# ---------------------------------------------------------------------- derived gaits
def test_derived_gait_of_go1_is_its_preset():
    robot = dynamics.load_config("go1").robot
    m = derive.measures(robot)
    assert m.leg_length == pytest.approx(2 * 0.213, abs=1e-9)  # the URDF's thigh and calf, 0.213 m each
    g = derive.derived_gait(robot, "trot")
    assert (g["cycle_time"], g["body_speed"], g["step_height"], g["body_height"]) == (0.5, 0.3, 0.06, 0.28)
    assert g["foot_lateral_offset"] == pytest.approx(0.08)
    wave = derive.derived_gait(robot, "wave")
    assert (wave["duty_factor"], wave["cycle_time"], wave["body_speed"], wave["dt"]) == (0.85, 2.0, 0.1, 0.004)
    assert derive.derived_gait(robot, "stand")["body_speed"] == 0.0


def test_derived_gait_scales_by_froude():
    """ANYmal C (leg 0.65 m): the cycle time scales with sqrt(l) and the speed too."""
    robot = urdf_robot(resolve_urdf("anymal_c_simple_description/anymal"),
                               ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"))
    l = derive.measures(robot).leg_length
    g = derive.derived_gait(robot, "trot")
    assert g["cycle_time"] == pytest.approx(2.4 * np.sqrt(l / G), abs=0.05)
    assert g["body_speed"] == pytest.approx(np.sqrt(0.0215 * G * l), abs=0.005)
    assert g["cycle_time"] / g["dt"] >= derive.MIN_SAMPLES


# ---------------------------------------------------------------------- configs from two keys
HYQ = '[robot]\nurdf = "hyq_no_sensors"\nfeet = ["lf_foot", "rf_foot", "lh_foot", "rh_foot"]\n'


def test_two_keys_walk_on_a_derived_gait(tmp_path):
    path = tmp_path / "hyq.toml"
    path.write_text(HYQ)
    with pytest.warns(dynamics.MotorDataWarning, match=r"no motor data .* defaults G = 100"):
        config = dynamics.load_config(path, gait="trot")
    assert config.name == "hyq/trot" and config.plan.method == "centroidal"
    assert {"gait.cycle_time", "gait.body_height", "plan.fz_min"} <= config.derived
    assert config.plan.fz_min == pytest.approx(0.02 * config.robot.total_mass * G)
    trajectory = dynamics.walk(config)
    assert trajectory.plan.status == "optimal"
    assert trajectory.base_orientation.shape == (len(trajectory), 3, 3)
    # an override is the user's; the rest is derived again
    faster = config.with_overrides({"gait.body_speed": 0.2})
    assert faster.gait.body_speed == 0.2 and "gait.body_speed" not in faster.derived
    assert faster.gait.cycle_time == config.gait.cycle_time


def test_named_gaits_exist_for_every_urdf_robot(tmp_path):
    path = tmp_path / "hyq.toml"
    path.write_text(HYQ)
    assert dynamics.config.gait_names(path) == ["bound", "pace", "stand", "trot", "wave"]
    for gait in derive.GAITS:
        config = dynamics.load_config(path, gait=gait)
        rule = derive.GAITS[gait]
        assert config.gait.duty_factor == rule.duty_factor
        np.testing.assert_array_equal(config.gait.liftoff_phases, rule.liftoff_phases)
    with pytest.raises(errors.ConfigError, match="gallop"):
        dynamics.load_config(path, gait="gallop")


def test_base_preset_with_another_urdf_takes_its_file_not_its_motors(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('base = "go1"\n[robot]\nurdf = "hyq_no_sensors"\nfeet = ["lf_foot", "rf_foot", "lh_foot", "rh_foot"]\n')
    with pytest.warns(dynamics.MotorDataWarning):
        config = dynamics.load_config(path)
    assert config.robot.motors.gear_ratios.tolist() == [100.0] * 3  # not Go1's 6.33
    assert config.gait.body_height == derive.derived_gait(config.robot)["body_height"] != 0.28  # derived, not go1's
    assert config.plan.method == "level"  # what go1.toml says
    go1 = dynamics.load_config("go1")
    assert go1.robot.motors.gear_ratios.tolist() == [6.33, 6.33, 9.495]


def test_infeasible_gait_is_a_config_error_naming_the_instants():
    config = dynamics.load_config("go1", {"plan.method": "centroidal", "plan.fz_min": 0.6 * 13.1 * G}, gait="trot")
    # two feet each above 0.6 m g: the trunk can bounce to make it part of the time, not always
    with pytest.raises(errors.ConfigError, match=r"the centroidal trunk plan is infeasible: [1-9]\d* of 125 instants need "
                                                 r"a wrench no stance forces .* first at t = \S+ s with 2 feet down, "
                                                 r"short by \S+ N"):
        dynamics.walk(config)


def test_the_paper_keeps_its_level_plan():
    config = dynamics.load_config("paper", warn_unphysical=False)
    assert config.plan.method == "level"
    trajectory = dynamics.walk(config)
    assert trajectory.plan is None
    np.testing.assert_array_equal(trajectory.base_orientation, np.broadcast_to(np.eye(3), (len(trajectory), 3, 3)))
    assert not trajectory.base_angular_velocity.any() and not trajectory.base_angular_acceleration.any()
    with pytest.raises(errors.ConfigError, match=r"plan\.method = 'centroidal' .* needs wrench\.model = 'floating-base'"):
        dynamics.load_config("paper", {"plan.method": "centroidal"}, warn_unphysical=False)


def test_list_config_marks_the_derived_keys(tmp_path, capsys):
    from footforce.benchmarks.cli import main

    path = tmp_path / "hyq.toml"
    path.write_text(HYQ + "[gait]\nbody_height = 0.5\n")
    assert main(["list", "--config", str(path), "--gait", "trot", "-q"]) == 0
    out = capsys.readouterr().out
    assert "leg length l = 0.6960 m" in out
    assert "gait.body_height = 0.5\n" in out and "gait.cycle_time = 0.6  (derived)" in out


def test_presets_follow_the_rules_but_for_their_stated_overrides():
    """go1: the rules but for stroke_offset 0 (go1.toml says why)."""
    robot = dynamics.load_config("go1").robot
    for gait, overrides in (("wave", {"stroke_offset": 0.0}), ("trot", {"stroke_offset": 0.0}),
                            ("pace", {"stroke_offset": 0.0})):
        config = dynamics.load_config("go1", gait=gait)
        expected = {**derive.derived_gait(robot, gait), **overrides}
        for key, value in expected.items():
            assert np.all(np.asarray(config.values[f"gait.{key}"]) == np.asarray(value)), (gait, key)
        assert {f"gait.{key}" for key in overrides}.isdisjoint(config.derived)
    # no gait named: the wave walk, [gaits.wave] included, under the preset's own name
    default = dynamics.load_config("go1")
    assert default.name == "go1" and default.values == dynamics.load_config("go1", gait="wave").values
