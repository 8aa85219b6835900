"""The problem builders of footforce.control against problems built by hand.

References, each written here without the builders' code: the Go1's MuJoCo model (the
project's MJCF of example-robot-data's URDF, as examples/balance_in_mujoco.py loads it) read with MuJoCo's own functions
(``mj_jacSite`` over the full 3 x nv Jacobian and the legs' columns found by joint name,
``qfrc_bias``, ``subtree_com``); the same URDF read by Pinocchio straight from the file;
and MuJoCo's inverse dynamics (``mj_inverse`` with the feet's forces applied by
``mj_applyFT``) for the torques written back. Agreement is round-off (~1e-13); asserted
at 1e-9 relative to each array's scale.
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from footforce import dynamics
from footforce.allocation import AllocationProblem, get_allocator
from footforce.control import (MujocoProblemBuilder, PinocchioProblemBuilder,
                               problem_from_mujoco, problem_from_pinocchio)
from footforce.errors import ModelError, ProblemError

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")
pytestmark = pytest.mark.sim

FEET = ("FL_foot", "FR_foot", "RL_foot", "RR_foot")
LEGS = ("FL", "FR", "RL", "RR")
JOINTS = [[f"{leg}_{part}_joint" for part in ("hip", "thigh", "calf")] for leg in LEGS]
STAND = np.array([0.0, 0.8, -1.6])  # [rad] hip, thigh, calf: feet under the hips


EXAMPLE = Path(__file__).parents[1] / "examples" / "balance_in_mujoco.py"


@pytest.fixture(scope="module")
def example():
    """examples/balance_in_mujoco.py as a module: its ``go1_model()`` is the one place the
    tests name the project's URDF -> MJCF builder."""
    spec = importlib.util.spec_from_file_location("balance_in_mujoco", EXAMPLE)
    module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def go1(example):
    model = example.go1_model()
    urdf = dynamics.load_config("go1").robot.path
    pin_model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    return model, pin_model


def _close(actual, expected, rtol=1e-9):
    np.testing.assert_allclose(actual, expected, rtol=0,
                               atol=rtol * max(1.0, float(np.abs(expected).max())))


def _state(model, seed, tilt=0.3):
    """MjData at a random state: the trunk turned (roll, pitch up to ``tilt`` rad, any
    yaw) at 0.3 m, the legs near a stand, every velocity random."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    rotation = Rotation.from_euler("xyz", [*rng.uniform(-tilt, tilt, 2), rng.uniform(-np.pi, np.pi)])
    data.qpos[:3] = [rng.uniform(-1, 1), rng.uniform(-1, 1), 0.3]
    data.qpos[3:7] = rotation.as_quat(scalar_first=True)
    for leg in JOINTS:
        for name, angle in zip(leg, STAND + rng.uniform(-0.2, 0.2, 3)):
            data.qpos[model.joint(name).qposadr[0]] = angle
    data.qvel[:] = rng.normal(0.0, 0.5, model.nv)
    mujoco.mj_forward(model, data)
    return data


def _by_hand(model, data, stance, origin, frame, mu=0.6):
    """The problem written from MuJoCo's raw arrays, the trunk-frame way with the
    rotations doing the turning (jacobians in world axes, rotations world -> trunk)."""
    legs = np.flatnonzero(stance)
    R = data.xmat[1].reshape(3, 3)
    o = data.subtree_com[1] if origin == "com" else data.xpos[1]
    turn = R if frame == "trunk" else np.eye(3)  # problem axes in world axes
    dofs = np.array([[model.joint(name).dofadr[0] for name in JOINTS[i]] for i in legs])
    jacobians = []
    for i in legs:
        full = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, full, None, model.site(FEET[i]).id)
        jacobians.append(full[:, dofs[len(jacobians)]])
    feet = (data.site_xpos[[model.site(FEET[i]).id for i in legs]] - o) @ turn
    weight = -model.body_subtreemass[1] * model.opt.gravity
    wrench = np.r_[weight, np.cross(data.subtree_com[1] - o, weight)]
    wrench = np.r_[turn.T @ wrench[:3], turn.T @ wrench[3:]]
    limits = np.array([[model.actuator(name).ctrlrange[1] for name in JOINTS[i]] for i in legs])
    return AllocationProblem(
        feet, wrench, jacobians=np.array(jacobians), rotations=np.broadcast_to(turn.T, (len(legs), 3, 3)),
        joint_rates=data.qvel[dofs], free_torques=data.qfrc_bias[dofs] - data.qfrc_passive[dofs],
        mu=mu, torque_limits=limits,
        normals=np.broadcast_to(turn.T @ [0.0, 0.0, 1.0], (len(legs), 3)) if frame == "trunk" else None)


def _same_problem(built, hand):
    for name in ("feet", "wrench", "joint_rates", "free_torques", "torque_limits"):
        _close(getattr(built, name), getattr(hand, name))
    _close(built.contact_map(), hand.contact_map())  # J^T R^T: the frames' one product
    assert built.mu == hand.mu
    if hand.normals is None:
        assert built.normals is None
    else:
        _close(built.normals, hand.normals)


@pytest.mark.parametrize("origin", ["com", "trunk"])
@pytest.mark.parametrize("frame", ["world", "trunk"])
@pytest.mark.parametrize("stance", [(1, 1, 1, 1), (1, 0, 1, 1)])
def test_mujoco_builder_equals_the_problem_by_hand(go1, origin, frame, stance):
    model, _ = go1
    builder = MujocoProblemBuilder(model, FEET, origin=origin, frame=frame, mu=0.6)
    for seed in range(3):  # the first tick builds, the next ones update
        data = _state(model, seed)
        _same_problem(builder.problem(data, stance), _by_hand(model, data, np.array(stance, bool), origin, frame))


def test_one_shot_function_and_the_builder_agree(go1):
    model, _ = go1
    data = _state(model, 4)
    once = problem_from_mujoco(model, data, FEET, [1, 1, 1, 1], origin="trunk", frame="trunk", mu=0.5)
    _same_problem(once, _by_hand(model, data, np.ones(4, bool), "trunk", "trunk", mu=0.5))


def test_frames_and_origins_give_the_same_forces_and_torques(go1):
    """The same physics in every frame: min-force (rotation- and origin-equivariant) gives
    F_world = R F_trunk, and every frame the same joint torques."""
    model, _ = go1
    data = _state(model, 5)
    R = data.xmat[1].reshape(3, 3)
    allocator = get_allocator("min-force")
    results = {}
    for origin in ("com", "trunk"):
        for frame in ("world", "trunk"):
            builder = MujocoProblemBuilder(model, FEET, origin=origin, frame=frame)
            allocation = allocator.allocate(builder.problem(data, [1, 1, 1, 1]))
            forces = allocation.forces @ R.T if frame == "trunk" else allocation.forces
            results[origin, frame] = forces, builder.joint_torques(allocation)
    reference = results["com", "world"]
    for forces, torques in results.values():
        _close(forces, reference[0])
        _close(torques, reference[1])


def test_torques_written_back_reproduce_mujocos_inverse_dynamics(example):
    """tau = free - J^T F written back as ctrl: MuJoCo's actuator forces equal the leg
    rows of mj_inverse at zero acceleration with the feet pushed by F (mj_applyFT), and
    the swing leg gets the torques given for it."""
    model = example.go1_model()
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = _state(model, 6, tilt=0.2)
    data.qvel[:] *= 0.2
    mujoco.mj_forward(model, data)
    builder = MujocoProblemBuilder(model, FEET, frame="trunk", mu=0.6)
    stance = np.array([1, 1, 0, 1], bool)
    allocation = get_allocator("qp-force").allocate(builder.problem(data, stance))
    assert allocation.status.ok
    swing = np.full((4, 3), 0.5)
    data.ctrl[:] = builder.ctrl(allocation, swing)
    mujoco.mj_forward(model, data)
    actuated = data.qfrc_actuator.copy()

    R = data.xmat[1].reshape(3, 3)
    pushed = np.zeros(model.nv)
    for force, leg in zip(allocation.forces, np.flatnonzero(stance)):
        site = model.site(FEET[leg])
        mujoco.mj_applyFT(model, data, R @ force, np.zeros(3), data.site_xpos[site.id],
                          site.bodyid[0], pushed)
    data.qacc[:] = 0.0
    mujoco.mj_inverse(model, data)
    needed = data.qfrc_inverse - pushed  # the joints' torques for qacc = 0 under those forces
    for leg in range(4):
        dofs = [model.joint(name).dofadr[0] for name in JOINTS[leg]]
        expected = needed[dofs] if stance[leg] else swing[leg]
        _close(actuated[dofs], expected)
    _close(builder.qfrc(allocation, swing)[6:], actuated[6:])


def _pinocchio_state(model, data):
    """Pinocchio's (q, v) of a MuJoCo free-joint state (quaternion order, trunk-axes
    linear velocity), legs by joint name."""
    _, ref = model
    mj, _ = model
    q, v = np.zeros(ref.nq), np.zeros(ref.nv)
    q[:3] = data.qpos[:3]
    q[3:7] = np.r_[data.qpos[4:7], data.qpos[3]]
    R = data.xmat[1].reshape(3, 3)
    v[:3] = R.T @ data.qvel[:3]
    v[3:6] = data.qvel[3:6]
    for name in np.ravel(JOINTS):
        joint = ref.joints[ref.getJointId(name)]
        q[joint.idx_q] = data.qpos[mj.joint(name).qposadr[0]]
        v[joint.idx_v] = data.qvel[mj.joint(name).dofadr[0]]
    return q, v


@pytest.mark.parametrize("origin", ["com", "trunk"])
@pytest.mark.parametrize("frame", ["world", "trunk"])
def test_pinocchio_and_mujoco_builders_agree(go1, origin, frame):
    model, ref = go1
    mj_builder = MujocoProblemBuilder(model, FEET, origin=origin, frame=frame, mu=0.6)
    pin_builder = PinocchioProblemBuilder(ref, FEET, origin=origin, frame=frame, mu=0.6)
    ref_data = ref.createData()
    for seed, stance in zip(range(3), [(1, 1, 1, 1), (0, 1, 1, 1), (1, 1, 1, 1)]):
        data = _state(model, 10 + seed)
        q, v = _pinocchio_state(go1, data)
        _same_problem(pin_builder.problem(ref_data, q, v, stance), mj_builder.problem(data, stance))
    allocation = get_allocator("qp-torque").allocate(pin_builder.problem(ref_data, q, v, stance))
    tau = pin_builder.tau(allocation)
    expected = pin.rnea(ref, ref_data, q, v, np.r_[-np.cross(v[3:6], v[:3]), np.zeros(ref.nv - 3)])
    for force, leg in zip(allocation.forces, np.flatnonzero(stance)):  # minus J^T F, F in world axes
        frame_id = ref.getFrameId(FEET[leg])
        J = pin.computeFrameJacobian(ref, ref_data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        world = ref_data.oMi[1].rotation @ force if frame == "trunk" else force
        expected = expected - J.T @ world
    legs = pin_builder.dofs.ravel()
    _close(tau[legs], expected[legs])
    once = problem_from_pinocchio(ref, ref_data, q, v, FEET, stance, origin=origin, frame=frame, mu=0.6)
    _same_problem(once, mj_builder.problem(data, stance))


@pytest.mark.parametrize("kind", ["geom", "body"])
def test_feet_as_geoms_or_bodies(go1, kind):
    """Feet named as geoms (the calves' collision cylinders) or bodies (the calves): their
    points and mj_jacGeom / mj_jacBody's columns of the same legs."""
    model, _ = go1
    names = [f"{leg}_calf_collision0" if kind == "geom" else f"{leg}_calf_joint_body" for leg in LEGS]
    data = _state(model, 12)
    problem = MujocoProblemBuilder(model, names).problem(data, [1] * 4)
    jacobian = {"geom": mujoco.mj_jacGeom, "body": mujoco.mj_jacBody}[kind]
    for i, name in enumerate(names):
        index = getattr(model, kind)(name).id
        full = np.zeros((3, model.nv))
        jacobian(model, data, full, None, index)
        dofs = [model.joint(joint).dofadr[0] for joint in JOINTS[i]]
        _close(problem.jacobians[i], full[:, dofs])
        point = data.geom_xpos[index] if kind == "geom" else data.xpos[index]
        _close(problem.feet[i], point - data.subtree_com[1])


@pytest.mark.parametrize("frame", ["world", "trunk"])
def test_a_sloped_ground_normal_is_carried_into_the_problem_frame(go1, frame):
    model, _ = go1
    slope = np.array([np.sin(0.2), 0.0, np.cos(0.2)])
    per_foot = np.array([slope, slope, [0.0, 0.0, 1.0], slope])
    builder = MujocoProblemBuilder(model, FEET, frame=frame, mu=0.6, normal=per_foot)
    for seed, stance in ((13, (1, 1, 1, 1)), (14, (1, 0, 1, 1)), (15, (1, 1, 1, 1))):
        data = _state(model, seed)
        R = data.xmat[1].reshape(3, 3)
        expected = per_foot[np.flatnonzero(stance)] @ (R if frame == "trunk" else np.eye(3))
        _close(builder.problem(data, stance).normals, expected)


def test_pinocchio_torque_limits_are_the_urdf_efforts(go1):
    _, ref = go1
    builder = PinocchioProblemBuilder(ref, FEET)
    _close(builder.torque_limits, np.tile([23.7, 23.7, 35.55], (4, 1)))
    assert PinocchioProblemBuilder(ref, FEET, torque_limits=None).torque_limits is None


def test_stance_sets_keep_their_own_problems(go1):
    """Three feet after four after three: each problem is its own stance set's, the
    swing foot left out (the template of one set never leaks into another)."""
    model, _ = go1
    builder = MujocoProblemBuilder(model, FEET, mu=0.6)
    for stance in [(1, 1, 1, 0), (1, 1, 1, 1), (0, 1, 1, 1), (1, 1, 1, 0)]:
        data = _state(model, sum(stance) * 7 + stance[0])
        _same_problem(builder.problem(data, stance), _by_hand(model, data, np.array(stance, bool), "com", "world"))


def test_wrench_given_is_kept(go1):
    model, _ = go1
    builder = MujocoProblemBuilder(model, FEET)
    wrench = np.array([1.0, -2.0, 120.0, 0.3, -0.2, 0.1])
    np.testing.assert_array_equal(builder.problem(_state(model, 1), [1] * 4, wrench).wrench, wrench)
    np.testing.assert_array_equal(builder.problem(_state(model, 2), [1] * 4, wrench).wrench, wrench)


def test_bad_inputs_are_typed_errors(go1):
    model, ref = go1
    with pytest.raises(ModelError, match="'nofoot' is no site, geom or body"):
        MujocoProblemBuilder(model, ("FL_foot", "FR_foot", "RL_foot", "nofoot"))
    with pytest.raises(ModelError, match="'RR_thigh_joint_body'.*exactly three"):
        MujocoProblemBuilder(model, ("FL_calf_joint_body", "FR_calf_joint_body",
                                     "RL_calf_joint_body", "RR_thigh_joint_body"))
    with pytest.raises(ModelError, match="different kinds"):
        MujocoProblemBuilder(model, ("FL_foot", "FR_foot", "RL_foot", "RR_calf_joint_body"))
    with pytest.raises(ModelError, match="no frame"):
        PinocchioProblemBuilder(ref, ("FL_foot", "FR_foot", "RL_foot", "nofoot"))
    with pytest.raises(ProblemError, match="origin must be one of"):
        MujocoProblemBuilder(model, FEET, origin="hip")
    with pytest.raises(ProblemError, match="frame must be one of"):
        MujocoProblemBuilder(model, FEET, frame="body")
    builder = MujocoProblemBuilder(model, FEET, mu=0.6)
    data = _state(model, 3)
    with pytest.raises(ProblemError, match="stance must be 4 flags"):
        builder.problem(data, [1, 1, 1])
    with pytest.raises(ProblemError, match="wrench has shape"):
        builder.problem(data, [1] * 4, np.zeros(5))
    with pytest.raises(ProblemError, match="1 stance feet cannot supply"):
        builder.problem(data, [1, 0, 0, 0])
    builder.problem(data, [1] * 4)
    data.qvel[model.joint("FR_thigh_joint").dofadr[0]] = np.nan  # a broken state estimate
    with pytest.raises(ProblemError, match=r"joint_rates is not finite at index \(1, 1\)"):
        builder.problem(data, [1] * 4)


def test_torques_need_the_builders_last_problem(go1):
    model, _ = go1
    builder = MujocoProblemBuilder(model, FEET)
    data = _state(model, 8)
    allocator = get_allocator("min-force")
    first = allocator.allocate(builder.problem(data, [1] * 4))
    builder.problem(data, [1, 1, 0, 1])
    with pytest.raises(ProblemError, match="not of the problem this builder built last"):
        builder.ctrl(first)


def test_balance_example_stands_pushed_and_on_three_feet(example):
    """examples/balance_in_mujoco.py at half its length: the trunk stays near its height
    and level through the push and the lift, the lifted foot is off the ground, and every
    allocation is OPTIMAL."""
    summary = example.run("qp-force", scale=0.5, verbose=False)
    assert summary["ticks"] == 1500
    assert 0.28 < summary["height_min_m"] and summary["height_max_m"] < 0.31
    assert summary["tilt_max_deg"] < 3.0
    assert summary["lifted_foot_min_m"] > 0.03  # foot centres stand at z = 0
    assert summary["not_optimal"] == 0


def test_previous_forces_belong_to_their_tick_only(go1):
    model, _ = go1
    builder = MujocoProblemBuilder(model, FEET, mu=0.6)
    data = _state(model, 9)
    previous = np.full((4, 3), 2.0)
    assert builder.problem(data, [1] * 4, previous_forces=previous).previous_forces.tolist() == previous.tolist()
    assert builder.problem(data, [1] * 4).previous_forces is None
    first = builder.problem(data, [1, 1, 0, 1], previous_forces=previous[:3])
    np.testing.assert_array_equal(first.previous_forces, previous[:3])
    assert builder.problem(data, [1, 1, 0, 1]).previous_forces is None
