"""The MuJoCo model generated from a config: it loads, and its leg dynamics are eq. (10).

Reference: our Lagrange-Euler ``LegModel.inverse_dynamics`` (eq. 10 without contact
force) with the *same* inertials as the MuJoCo model (the paper's link-3 tensor replaced
by the nearest physical one on both sides), against MuJoCo's recursive Newton-Euler
``mj_inverse`` with the trunk welded to the world. Observed agreement: ~1e-16 N m
(round-off), asserted at 1e-9 N m.
"""

import warnings

import numpy as np
import pytest

from footforce import dynamics
from footforce.dynamics.leg import PhysicalConsistencyWarning
from footforce.control.mujoco_model import FOOT_GEOMS, JOINT_NAMES, build_mjcf, build_model, load_model, physical_model, sim_inertials
from footforce.dynamics.config import LEG_NAMES
from footforce.errors import ConfigError
from footforce_testing.urdf_configs import anymal_c

mujoco = pytest.importorskip("mujoco")
pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def config():
    return dynamics.load_config("paper", warn_unphysical=False)


def _load(config, **options):
    return load_model(config, warn_unphysical=False, **options)


def test_paper_mjcf_loads_free_floating(config):
    model = _load(config, mu=0.6)
    assert model.nq == 7 + 12 and model.nv == 6 + 12 and model.nu == 12
    assert [model.joint(n).name for n in JOINT_NAMES] == list(JOINT_NAMES)
    assert model.body("trunk").mass[0] == pytest.approx(config.robot.trunk_mass)
    total = model.body_subtreemass[model.body("trunk").id]
    assert total == pytest.approx(config.robot.total_mass, rel=1e-12)
    for name in FOOT_GEOMS:
        assert model.geom(name).friction[0] == 0.6 and model.geom(name).condim[0] == 3
    assert model.geom("floor").friction[0] == 0.6
    assert np.all(model.actuator_ctrllimited == 0)


def test_unphysical_link_inertia_is_reported(config):
    with pytest.warns(PhysicalConsistencyWarning, match="joint LF_q3.*nearest physical"):
        build_mjcf(config)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PhysicalConsistencyWarning)
        built = build_model(config, warn_unphysical=False)
    assert [line.split(":")[0] for line in built.report] == [f"body of joint {leg}_q3" for leg in LEG_NAMES]
    report = sim_inertials(config.robot.leg)
    assert report.substituted == (2,)
    assert all(np.linalg.eigvalsh(I)[0] > 0 for I in report.com_inertias)
    np.testing.assert_array_equal(report.com_inertias[:2], config.robot.leg.com_inertias[:2])


@pytest.mark.parametrize("bad", [0.0, -0.3, float("nan")])
def test_bad_mu_is_a_config_error(config, bad):
    with pytest.raises(ConfigError, match="mu"):
        build_mjcf(config, mu=bad)


def test_foot_and_hip_positions_match_forward_kinematics(config):
    model = _load(config, weld_trunk=True)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    robot = config.robot
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, (4, 3))
        data.qpos[:] = q.ravel()
        mujoco.mj_kinematics(model, data)
        trunk = data.body("trunk").xpos
        ours = np.einsum("lij,lj->li", robot.rotations, robot.leg.forward_kinematics(q)) + robot.hips
        for i, name in enumerate(FOOT_GEOMS):
            np.testing.assert_allclose(data.site(name).xpos - trunk, ours[i], atol=1e-12)


def test_welded_leg_inverse_dynamics_equals_eq10(config):
    model = _load(config, weld_trunk=True)
    for field in ("dof_armature", "dof_damping", "dof_frictionloss"):
        assert np.all(getattr(model, field) == 0.0), field
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    leg = sim_inertials(config.robot.leg).leg  # our eq. 10 with the model's inertials
    gravity_leg = np.einsum("lji,j->li", config.robot.rotations, [0.0, 0.0, -config.wrench.gravity])
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, (4, 3))
        qd = rng.normal(0.0, 2.0, (4, 3))
        qdd = rng.normal(0.0, 20.0, (4, 3))
        data.qpos[:], data.qvel[:], data.qacc[:] = q.ravel(), qd.ravel(), qdd.ravel()
        mujoco.mj_inverse(model, data)
        ours = leg.inverse_dynamics(q, qd, qdd, gravity=gravity_leg)
        worst = max(worst, float(np.abs(data.qfrc_inverse - ours.ravel()).max()))
    assert worst < 1e-9, f"max |tau_mujoco - tau_eq10| = {worst:.3g} N m"


def test_mass_matrix_matches(config):
    model = _load(config, weld_trunk=True)
    data = mujoco.MjData(model)
    leg = sim_inertials(config.robot.leg).leg
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (4, 3))
    data.qpos[:] = q.ravel()
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # recent MuJoCo: (model, data, dst)
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)  # older MuJoCo: (model, dst, qM)
    ours = leg.mass_matrix(q)
    for i in range(4):
        np.testing.assert_allclose(M[3 * i:3 * i + 3, 3 * i:3 * i + 3], ours[i], rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------- URDF robots
@pytest.fixture(scope="module", params=["paper", "go1", "a1", "solo12", "anymal_c"])
def urdf_model(request, tmp_path_factory):
    """Every robot's MuJoCo model, from the one builder (the URDF robots through its old name)."""
    from footforce.control.mujoco_model import load_urdf_model

    if request.param == "anymal_c":
        config = anymal_c(tmp_path_factory.mktemp("anymal"))
    else:
        config = dynamics.load_config(request.param, warn_unphysical=False)
    model, built = load_urdf_model(config, 0.6, timestep=5e-4, impratio=10.0, contact_timeconst=4e-3,
                                   warn_unphysical=False)
    return config, model, built


def _reference(config):
    """Pinocchio read straight from the URDF file (no footforce model), free-flyer root; the
    paper's robot, which has no file, by its own Pinocchio model with the physical inertias
    MuJoCo gets (its link 3 is not physical; eq. (10) checks its legs independently above)."""
    import pinocchio as pin

    if config.robot.path is None:
        model = physical_model(config.robot.model)[0]
    else:
        model = pin.buildModelFromUrdf(str(config.robot.path), pin.JointModelFreeFlyer())
    model.gravity.linear = np.array([0.0, 0.0, -config.wrench.gravity])
    return pin, model, model.createData()


def test_urdf_model_has_the_robot(urdf_model):
    config, model, built = urdf_model
    robot = config.robot
    assert model.nq == 7 + 12 and model.nv == 6 + 12 and model.nu == 12
    assert model.body_subtreemass[1] == pytest.approx(robot.total_mass, rel=1e-12)
    for name, limit in zip(robot.joint_names.ravel(), robot.torque_limits.ravel()):
        if np.isfinite(limit):  # the URDFs' effort limits
            assert model.actuator(name).ctrlrange[1] == pytest.approx(limit)
        else:  # the paper's robot has none
            assert not model.actuator(name).ctrllimited[0]
    for foot in robot.feet:
        assert model.geom(foot).size[0] == built.foot_radius
    assert model.geom("floor").pos[2] == -built.foot_radius


def test_urdf_model_dynamics_equal_pinocchio(urdf_model):
    """MuJoCo's mass matrix and bias forces (qfrc_bias) equal Pinocchio's CRBA and NLE of
    the same URDF at random states, with the free-joint conventions converted: MuJoCo's
    qvel[:3] is the world-axes velocity of the trunk origin (Pinocchio's v[:3] trunk axes),
    so v_pin = T v_mj with T = diag(R^T, I, I), M_mj = T^T M T and
    b_mj = T^T (nle + M dT/dt v_mj), dT/dt v_mj = (-omega x v_local, 0). Legs matched by
    joint name. Observed ~1e-13; asserted at 1e-8 (relative to the largest entry)."""
    from scipy.spatial.transform import Rotation

    config, model, _ = urdf_model
    pin, ref, ref_data = _reference(config)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    names = [ref.names[j] for j in range(2, ref.njoints)]
    mj_q = np.array([model.joint(n).qposadr[0] for n in names])
    mj_v = np.array([model.joint(n).dofadr[0] for n in names])
    pin_q = np.array([ref.joints[ref.getJointId(n)].idx_q for n in names])
    pin_v = np.array([ref.joints[ref.getJointId(n)].idx_v for n in names])
    rng = np.random.default_rng(3)
    for _ in range(10):
        R = Rotation.random(random_state=rng)
        qpos, qvel = np.zeros(model.nq), rng.normal(0.0, 1.0, model.nv)
        qpos[:3] = rng.normal(0.0, 1.0, 3)
        qpos[3:7] = R.as_quat(scalar_first=True)
        qpos[mj_q] = rng.uniform(-1.5, 1.5, len(names))
        data.qpos[:], data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, data)
        M_mj = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M_mj)
        q = np.zeros(ref.nq)
        q[:3], q[3:7], q[pin_q] = qpos[:3], R.as_quat(), qpos[mj_q]
        T = np.eye(ref.nv)
        T[:3, :3] = R.as_matrix().T
        v = np.zeros(ref.nv)
        v[:6] = T[:6, :6] @ qvel[:6]
        v[pin_v] = qvel[mj_v]
        M = pin.crba(ref, ref_data, q)
        M = np.triu(M) + np.triu(M, 1).T
        Tdot_v = np.zeros(ref.nv)
        Tdot_v[:3] = -np.cross(v[3:6], v[:3])
        bias = T.T @ (pin.nonLinearEffects(ref, ref_data, q, v) + M @ Tdot_v)
        M_ref = T.T @ M @ T
        order = np.r_[0:6, mj_v]  # MuJoCo dofs in the reference's order
        ref_order = np.r_[0:6, pin_v]
        scale = np.abs(M_ref).max()
        np.testing.assert_allclose(M_mj[np.ix_(order, order)], M_ref[np.ix_(ref_order, ref_order)], rtol=0, atol=1e-8 * scale)
        np.testing.assert_allclose(data.qfrc_bias[order], bias[ref_order], rtol=0, atol=1e-8 * max(1.0, np.abs(bias).max()))


def test_urdf_foot_sites_are_the_foot_frames(urdf_model):
    config, model, _ = urdf_model
    pin, ref, ref_data = _reference(config)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(4)
    names = [ref.names[j] for j in range(2, ref.njoints)]
    angles = rng.uniform(-1.0, 1.0, len(names))
    for name, angle in zip(names, angles):
        data.qpos[model.joint(name).qposadr[0]] = angle
    data.qpos[3] = 1.0
    mujoco.mj_kinematics(model, data)
    q = pin.neutral(ref)
    q[2] = model.body(1).pos[2]
    for name, angle in zip(names, angles):
        q[ref.joints[ref.getJointId(name)].idx_q] = angle
    pin.framesForwardKinematics(ref, ref_data, q)
    for foot in config.robot.feet:
        np.testing.assert_allclose(data.site(foot).xpos, ref_data.oMf[ref.getFrameId(foot)].translation, atol=1e-12)
