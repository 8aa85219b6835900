"""Allocation problems from a MuJoCo or a Pinocchio model, and their torques written back.

A controller that already has a robot model gives the builder the model, the four foot
sites / geoms / bodies (MuJoCo) or frames (Pinocchio), which feet are in stance and the
wrench it wants, and gets an :class:`~footforce.allocation.AllocationProblem` in the
frame it chose; the allocation's joint torques go back in the model's own order
(MuJoCo's actuators, Pinocchio's dofs). The builder owns every frame, so a rotation
cannot be applied twice (docs/controllers.md has the table of frames).

The problem frame has its origin at the whole robot's centre of mass (``origin="com"``)
or at the trunk's origin (``"trunk"``) and the world's axes (``frame="world"``) or the
trunk's (``"trunk"``). In it:

- ``feet`` [m]: the foot points (site, geom or body origins; Pinocchio frame origins);
- ``jacobians`` [m/rad]: each stance foot's translational Jacobian over its own leg's
  three joints -- the dofs on the kinematic path from the foot up to the trunk, in that
  order (trunk to foot) -- in the problem frame's axes; ``rotations`` are identities
  (the leg frame is the problem frame);
- ``joint_rates`` [rad/s]: those joints' velocities;
- ``free_torques`` [N m]: the torques those joints need with no contact force at zero
  acceleration (MuJoCo's ``qfrc_bias - qfrc_passive``; Pinocchio's RNEA with the trunk
  origin's world acceleration zero, the same state);
- ``torque_limits`` [N m]: the actuators' ranges (MuJoCo: ``ctrlrange`` times the gear,
  ``forcerange``, the joint's ``actuatorfrcrange``, the smallest that applies;
  Pinocchio: the model's effort limits), or the ones given;
- ``normals``: the ground's normal (world +z unless given) in the problem frame: the
  default (None) in the world frame, R^T n in the trunk frame (new every tick);
- ``wrench`` [N, N m]: the one given, in the problem frame about its origin, or by
  default the whole robot's weight carried: -m g and its moment (c - o) x (-m g).

Each stance set gets its problem built once with every check; the next ticks' numbers
go through :meth:`AllocationProblem.update`, which checks them cheaply.

Layer: uses :mod:`footforce.allocation`; MuJoCo and Pinocchio are imported by the
builders' constructors (each builder takes its library's model and data objects).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footforce.allocation import Allocation, AllocationProblem
from footforce.allocation.qp import check_choice
from footforce.errors import ModelError, ProblemError

__all__ = ["FRAMES", "ORIGINS", "MujocoProblemBuilder", "PinocchioProblemBuilder",
           "problem_from_mujoco", "problem_from_pinocchio"]

#: where the problem frame's origin is: the robot's centre of mass, the trunk's origin
ORIGINS = ("com", "trunk")
#: whose axes the problem frame has
FRAMES = ("world", "trunk")
#: the ground's normal in world axes by default (level ground)
UP = (0.0, 0.0, 1.0)


def _per_leg(name: str, value, legs: int, tail: tuple = ()):
    """``value`` as given (None, a scalar) or as a float array of (legs,) + tail, for
    selecting the stance legs' rows; ProblemError naming a wrong shape."""
    if value is None or np.ndim(value) == len(tail):
        return value
    array = np.array(value, dtype=float)
    if array.shape != (legs,) + tail:
        raise ProblemError(f"{name} has shape {array.shape}: give one value for every "
                           f"foot, {(legs,) + tail}, or one for all, {tail or 'a scalar'}")
    return array


class _Builder:
    """What both builders share: the options, one problem per stance set (built with
    every check, then updated), the problem's numbers from world-frame ones, and the
    allocation's torques per leg."""

    def __init__(self, feet: tuple[str, ...], torque_limits: np.ndarray | None, *,
                 origin: str, frame: str, mu, fz_min, fz_max, cone, normal, joule_weights):
        legs = len(feet)
        self.feet = tuple(feet)
        check_choice("origin", origin, ORIGINS)
        check_choice("frame", frame, FRAMES)
        self.origin, self.frame = origin, frame
        self.torque_limits = torque_limits
        self._mu = _per_leg("mu", mu, legs)
        self._fz = (_per_leg("fz_min", fz_min, legs), _per_leg("fz_max", fz_max, legs))
        self._cone = cone
        self._joule = _per_leg("joule_weights", joule_weights, legs, (3,))
        normal = np.array(normal, dtype=float)
        if normal.shape not in ((3,), (legs, 3)):
            raise ProblemError(f"normal has shape {normal.shape}: give the ground's world "
                               f"normal (3,) or one per foot ({legs}, 3)")
        self._normal = normal  # world axes
        self._level = normal.shape == (3,) and bool((normal == UP).all())
        self._sets: dict[bytes, _Stance] = {}
        self._last: tuple[AllocationProblem, np.ndarray] | None = None

    # ------------------------------------------------------------------ problems
    def _stance(self, stance) -> _Stance:
        """The stance set of ``stance`` (legs,) flags, its indices made on first use;
        ProblemError naming a wrong shape."""
        flags = np.asarray(stance, dtype=bool)
        if flags.shape != (len(self.feet),):
            raise ProblemError(f"stance must be {len(self.feet)} flags, one per foot "
                               f"{list(self.feet)}, got shape {flags.shape}")
        entry = self._sets.get(flags.tobytes())
        if entry is None:
            legs = np.flatnonzero(flags)
            normals = np.broadcast_to(self._normal, (len(self.feet), 3))[legs]
            entry = self._sets[flags.tobytes()] = _Stance(legs, legs.tolist(), self.dofs[legs],
                                                          normals, *self._indices(legs))
        return entry

    def _indices(self, legs: np.ndarray) -> tuple:
        """What a builder reads for the stance legs ``legs``, made once per stance set."""
        return ()

    def _assemble(self, entry: _Stance, wrench, feet_world: np.ndarray,
                  jacobians_world: np.ndarray, joint_rates: np.ndarray,
                  free_torques: np.ndarray, trunk_rotation: np.ndarray,
                  trunk_position: np.ndarray, com: np.ndarray, mass: float,
                  gravity: np.ndarray, previous_forces) -> AllocationProblem:
        """The problem of the stance set ``entry`` from world-frame numbers of its legs:
        feet (n, 3) [m], Jacobians (n, 3, 3), joint rates and free torques (n, 3), the
        trunk's rotation (trunk -> world) and position, the centre of mass [m], the mass
        [kg] and gravity (3,) [m/s^2]."""
        origin = com if self.origin == "com" else trunk_position
        feet = feet_world - origin
        jacobians = jacobians_world
        R = trunk_rotation
        in_trunk = self.frame == "trunk"
        if in_trunk:  # world -> trunk axes: v_b = R^T v_w
            feet = feet @ R
            jacobians = np.matmul(R.T, jacobians_world)
        if wrench is None:  # the weight carried: -m g about the origin
            wrench = _weight_wrench(mass, gravity, com - origin if self.origin == "trunk"
                                    else None)
            if in_trunk:
                wrench = (wrench.reshape(2, 3) @ R).ravel()
        numbers = {"jacobians": jacobians, "joint_rates": joint_rates,
                   "free_torques": free_torques}
        template = entry.problem
        if in_trunk or (template is None and not self._level):  # (world normals are fixed)
            normals = entry.normals  # world axes, (n, 3)
            numbers["normals"] = normals @ R if in_trunk else normals
        if template is None:  # the stance set's first problem: every check, no F_prev
            stance = entry.legs
            template = entry.problem = AllocationProblem(
                feet, wrench, mu=_pick(self._mu, stance), fz_min=_pick(self._fz[0], stance),
                fz_max=_pick(self._fz[1], stance), cone=self._cone,
                torque_limits=None if self.torque_limits is None else self.torque_limits[stance],
                joule_weights=_pick(self._joule, stance), **numbers)
            numbers = {}
        if previous_forces is not None:
            numbers["previous_forces"] = previous_forces
        problem = template.update(feet, wrench, **numbers) if numbers else template
        self._last = (problem, entry.legs)
        return problem

    # ------------------------------------------------------------------ torques back
    def joint_torques(self, allocation: Allocation, swing=None) -> np.ndarray:
        """The legs' joint torques (legs, 3) [N m], feet in the order given, joints trunk
        to foot: the stance legs' eq.-10 torques of ``allocation`` (free - J^T F), the
        others' ``swing`` (legs, 3) (zero if None). ``allocation`` must be of the problem
        this builder built last (ProblemError otherwise: its legs would be guessed)."""
        if self._last is None or allocation.problem is not self._last[0]:
            raise ProblemError("this allocation is not of the problem this builder built "
                               "last: build, allocate, then write the torques back")
        legs = len(self.feet)
        torques = np.zeros((legs, 3)) if swing is None else np.array(swing, dtype=float)
        if torques.shape != (legs, 3):
            raise ProblemError(f"swing has shape {torques.shape}, expected ({legs}, 3)")
        torques[self._last[1]] = allocation.joint_torques()
        return torques


@dataclass(eq=False)
class _Stance:
    """One stance set: its legs' indices (as an array and a list), their dofs (n, 3), the
    ground's normals under them, what the builder reads for them, and its first problem
    (the template of the next ones, which :meth:`AllocationProblem.update` makes)."""

    legs: np.ndarray
    leg_list: list[int]
    dofs: np.ndarray
    normals: np.ndarray  # (n, 3): the ground's normals under its feet, world axes
    blocks: np.ndarray | None = None  # MuJoCo: the Jacobian blocks' flat indices
    points: np.ndarray | None = None  # MuJoCo: the feet's ids
    problem: AllocationProblem | None = None


def _weight_wrench(mass: float, gravity: np.ndarray, lever: np.ndarray | None) -> np.ndarray:
    """(-m g, lever x (-m g)) (6,) in world axes [N, N m]: the weight carried and its
    moment about the origin o, ``lever`` = c - o [m] (None: o is the centre of mass c)."""
    fx, fy, fz = (-mass * gravity).tolist()
    if lever is None:
        return np.array([fx, fy, fz, 0.0, 0.0, 0.0])
    x, y, z = lever.tolist()
    return np.array([fx, fy, fz, y * fz - z * fy, z * fx - x * fz, x * fy - y * fx])


def _pick(value, stance: np.ndarray):
    """A per-leg array's stance rows; a scalar or None as it is."""
    return value[stance] if isinstance(value, np.ndarray) else value


# ---------------------------------------------------------------------------- MuJoCo
#: MuJoCo's object kinds a foot may be, in the order a name is looked up
_FOOT_KINDS = ("site", "geom", "body")


class MujocoProblemBuilder(_Builder):
    """Allocation problems from a ``mujoco.MjModel`` and its ``MjData``.

    Parameters
    ----------
    model : the ``mujoco.MjModel``.
    feet : the feet's names, each a site, geom or body (looked up in that order; all of
        one kind), e.g. the Go1's ``("FL_foot", "FR_foot", "RL_foot", "RR_foot")``.
    origin, frame : the problem frame (module docstring): "com" | "trunk", "world" |
        "trunk".
    trunk : the trunk body's name; None: the root body of the feet (the one on the
        world). Each leg is the dofs between it and its foot: exactly three hinge or
        slide joints (ModelError otherwise).
    mu, fz_min, fz_max : the contact model, a scalar or one per foot.
    cone : the problem's friction model, or None (the allocator's).
    torque_limits : "model" (the actuators' bounds, inf on a joint without one; None if
        no leg joint has one), None (no limit), or |tau| bounds (3,) / (legs, 3) [N m].
    normal : the ground's unit normal in world axes, (3,) or one per foot (legs, 3).
    joule_weights : per joint [W/(N m)^2], scalar, (3,) or (legs, 3), or None.

    :meth:`problem` reads ``data`` as it is: call it after ``mj_forward`` or ``mj_step``
    (whose kinematics and bias forces are those of the step's start).
    """

    def __init__(self, model, feet, *, origin: str = "com", frame: str = "world",
                 trunk: str | None = None, mu=None, fz_min=0.0, fz_max=np.inf,
                 cone: str | None = None, torque_limits="model", normal=UP,
                 joule_weights=None) -> None:
        import mujoco

        self.model = model
        kind, ids = _mujoco_feet(mujoco, model, feet)
        self._points = {"site": "site_xpos", "geom": "geom_xpos", "body": "xpos"}[kind]
        self._jacobian = {"site": mujoco.mj_jacSite, "geom": mujoco.mj_jacGeom,
                          "body": mujoco.mj_jacBody}[kind]
        self._ids_array, self._ids = ids, ids.tolist()
        bodies = ids if kind == "body" else (model.site_bodyid if kind == "site"
                                             else model.geom_bodyid)[ids]
        self.trunk = _mujoco_trunk(mujoco, model, feet, bodies, trunk)
        joints = np.array([_mujoco_leg(mujoco, model, foot, body, self.trunk)
                           for foot, body in zip(feet, bodies)])
        #: the legs' dof addresses (legs, 3), trunk to foot
        self.dofs = model.jnt_dofadr[joints]
        self.joint_names = [[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
                             for j in leg] for leg in joints]
        self._actuators, limits = _mujoco_actuators(mujoco, model, joints, self.joint_names)
        super().__init__(tuple(feet), _limits(torque_limits, limits, len(feet)),
                         origin=origin, frame=frame, mu=mu, fz_min=fz_min, fz_max=fz_max,
                         cone=cone, normal=normal, joule_weights=joule_weights)
        self._mass = float(model.body_subtreemass[self.trunk])
        self._data, self._views = None, ()
        nv = model.nv
        self._buffer = np.zeros((len(feet), 3, nv))  # each foot's 3 x nv Jacobian
        self._rows = list(self._buffer)  # its views, one per foot
        legs = np.arange(len(feet))[:, None, None]
        rows = np.arange(3)[None, :, None]
        #: flat indices of each leg's (3, 3) block in the buffer
        self._blocks = (legs * 3 + rows) * nv + self.dofs[:, None, :]

    def problem(self, data, stance, wrench=None, *, previous_forces=None) -> AllocationProblem:
        """The problem of ``stance`` (legs,) flags at ``data``'s state; ``wrench`` (6,)
        [N, N m] in the problem frame about its origin, or None (the weight carried);
        ``previous_forces`` (n, 3) [N] for a QP's smoothing term, or None."""
        entry = self._stance(stance)
        views = self._views if data is self._data else self._bind(data)
        points, qvel, bias, passive, rotation, position, com = views
        model, jacobian, rows, ids = self.model, self._jacobian, self._rows, self._ids
        for leg in entry.leg_list:
            jacobian(model, data, rows[leg], None, ids[leg])
        dofs = entry.dofs
        return self._assemble(
            entry, wrench, points[entry.points], self._buffer.take(entry.blocks), qvel.take(dofs),
            (bias - passive).take(dofs), rotation, position, com, self._mass,
            model.opt.gravity, previous_forces)

    def _indices(self, legs: np.ndarray) -> tuple:
        return self._blocks[legs], self._ids_array[legs]

    def _bind(self, data) -> tuple:
        """Views of ``data``'s arrays the builder reads (MjData's arrays stay where they
        are), kept for the next call with the same ``data``."""
        trunk = self.trunk
        self._data = data
        self._views = (getattr(data, self._points), data.qvel, data.qfrc_bias,
                       data.qfrc_passive, data.xmat[trunk].reshape(3, 3), data.xpos[trunk],
                       data.subtree_com[trunk])
        return self._views

    def ctrl(self, allocation: Allocation, swing=None) -> np.ndarray:
        """``data.ctrl`` (nu,) for :meth:`joint_torques`: each leg joint's torque over its
        actuator's gear, zero for actuators on no leg. ModelError if a leg joint has no
        actuator (it cannot be commanded)."""
        if (self._actuators < 0).any():
            leg, joint = np.argwhere(self._actuators < 0)[0]
            raise ModelError(f"joint {self.joint_names[leg][joint]!r} of foot "
                             f"{self.feet[leg]!r} has no actuator to write its torque to")
        ctrl = np.zeros(self.model.nu)
        ids = self._actuators.ravel()
        ctrl[ids] = self.joint_torques(allocation, swing).ravel() / self.model.actuator_gear[ids, 0]
        return ctrl

    def qfrc(self, allocation: Allocation, swing=None) -> np.ndarray:
        """The generalized forces (nv,) [N m] of :meth:`joint_torques` at the legs' dofs,
        zero elsewhere (e.g. for ``data.qfrc_applied``)."""
        qfrc = np.zeros(self.model.nv)
        qfrc[self.dofs.ravel()] = self.joint_torques(allocation, swing).ravel()
        return qfrc


def _mujoco_feet(mujoco, model, feet) -> tuple[str, np.ndarray]:
    """The kind of the feet ("site", "geom", "body") and their ids; ModelError naming a
    name that is none of them, or feet of different kinds."""
    kinds, ids = [], []
    for name in feet:
        for kind in _FOOT_KINDS:
            found = mujoco.mj_name2id(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"),
                                      str(name))
            if found >= 0:
                kinds.append(kind)
                ids.append(found)
                break
        else:
            raise ModelError(f"foot {name!r} is no site, geom or body of the model")
    if len(set(kinds)) > 1:
        raise ModelError(f"the feet are of different kinds {dict(zip(feet, kinds))}: name "
                         "four sites, four geoms or four bodies")
    return kinds[0], np.array(ids)


def _mujoco_trunk(mujoco, model, feet, bodies: np.ndarray, trunk: str | None) -> int:
    """The trunk body's id: ``trunk``'s, else the feet's common root body."""
    if trunk is not None:
        found = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, str(trunk))
        if found < 0:
            raise ModelError(f"trunk {trunk!r} is no body of the model")
        return found
    roots = set(model.body_rootid[bodies].tolist())
    if len(roots) != 1:
        raise ModelError(f"the feet {list(feet)} hang from different root bodies; name the "
                         "trunk body (trunk=...)")
    return roots.pop()


def _mujoco_leg(mujoco, model, foot: str, body: int, trunk: int) -> list[int]:
    """The joint ids of the leg of ``foot`` (on ``body``): every joint on the bodies from
    ``trunk`` (exclusive) down to ``body``, trunk to foot; ModelError unless they are
    exactly three hinges or slides."""
    chain, start = [], body
    while body != trunk:
        if body == 0:
            raise ModelError(f"foot {foot!r} does not hang from the trunk body "
                             f"{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, trunk)!r}")
        first, count = model.body_jntadr[body], model.body_jntnum[body]
        chain[:0] = range(first, first + count)
        body = model.body_parentid[body]
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in chain]
    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    if len(chain) != 3 or any(model.jnt_type[j] not in one_dof for j in chain):
        raise ModelError(f"the leg of foot {foot!r} (body {start}) has the joints {names}: "
                         "a leg needs exactly three hinge or slide joints between the trunk "
                         "and the foot")
    return chain


def _mujoco_actuators(mujoco, model, joints: np.ndarray, names) -> tuple[np.ndarray, np.ndarray]:
    """Each leg joint's actuator id (legs, 3) (-1: none) and its torque bound [N m] (inf:
    none): the smallest of |ctrlrange| x |gear|, |forcerange| and the joint's
    |actuatorfrcrange| that are limited. ModelError for a joint with two actuators."""
    actuators = np.full(joints.shape, -1)
    limits = np.full(joints.shape, np.inf)
    on_joint = model.actuator_trntype == int(mujoco.mjtTrn.mjTRN_JOINT)
    for index in np.ndindex(joints.shape):
        joint = joints[index]
        found = np.flatnonzero(on_joint & (model.actuator_trnid[:, 0] == joint))
        if len(found) > 1:
            raise ModelError(f"joint {names[index[0]][index[1]]!r} has {len(found)} "
                             "actuators: give torque_limits, and write the torques yourself")
        bounds = []
        if len(found):
            a = actuators[index] = found[0]
            if model.actuator_ctrllimited[a]:
                bounds.append(np.abs(model.actuator_ctrlrange[a]).min() * abs(model.actuator_gear[a, 0]))
            if model.actuator_forcelimited[a]:
                bounds.append(np.abs(model.actuator_forcerange[a]).min())
        if model.jnt_actfrclimited[joint]:
            bounds.append(np.abs(model.jnt_actfrcrange[joint]).min())
        limits[index] = min(bounds, default=np.inf)
    return actuators, limits


def _limits(option, model_limits: np.ndarray, legs: int) -> np.ndarray | None:
    """The torque limits (legs, 3) [N m] of the ``torque_limits`` option: "model" (None
    where the model bounds no joint), None, or |tau| bounds broadcast to (legs, 3)."""
    if isinstance(option, str):
        check_choice("torque_limits", option, ("model",))
        return None if np.isinf(model_limits).all() else model_limits
    if option is None:
        return None
    array = np.array(option, dtype=float)
    try:
        return np.broadcast_to(array, (legs, 3)).copy()
    except ValueError:
        raise ProblemError(f"torque_limits has shape {array.shape}, expected (3,) or "
                           f"({legs}, 3) [N m]") from None


def problem_from_mujoco(model, data, feet, stance, wrench=None, **options) -> AllocationProblem:
    """One problem at ``data``'s state: ``MujocoProblemBuilder(model, feet,
    **options).problem(data, stance, wrench)``. A controller keeps the builder instead
    (its next problems are cheaper, and it writes the torques back)."""
    return MujocoProblemBuilder(model, feet, **options).problem(data, stance, wrench)


# ---------------------------------------------------------------------------- Pinocchio
class PinocchioProblemBuilder(_Builder):
    """Allocation problems from a Pinocchio ``model`` (with a free-flyer root joint, the
    trunk) and its ``data`` at a state (q, v) in Pinocchio's conventions.

    ``feet``: the foot frames' names; each leg is the joints from the root joint
    (exclusive) to the frame's parent joint, exactly three of one dof (ModelError
    otherwise). ``torque_limits="model"`` reads the model's effort limits. The other
    options are :class:`MujocoProblemBuilder`'s (the trunk is the root joint's body).
    """

    def __init__(self, model, feet, *, origin: str = "com", frame: str = "world", mu=None,
                 fz_min=0.0, fz_max=np.inf, cone: str | None = None, torque_limits="model",
                 normal=UP, joule_weights=None) -> None:
        import pinocchio

        self._pin, self.model = pinocchio, model
        self._frames = []
        joints = []
        for name in feet:
            if not model.existFrame(str(name)):
                raise ModelError(f"foot {name!r} is no frame of the model")
            frame_id = model.getFrameId(str(name))
            self._frames.append(frame_id)
            joints.append(_pinocchio_leg(model, str(name), model.frames[frame_id].parentJoint))
        #: the legs' velocity indices (legs, 3), trunk to foot
        self.dofs = np.array([[model.joints[j].idx_v for j in leg] for leg in joints])
        self.joint_names = [[model.names[j] for j in leg] for leg in joints]
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ModelError("the model needs a free-flyer root joint (the trunk): build it "
                             "with pinocchio.JointModelFreeFlyer()")
        limits = np.array(model.effortLimit, dtype=float)[self.dofs]
        limits[~(limits > 0)] = np.inf  # 0 or NaN: no limit given
        super().__init__(tuple(feet), _limits(torque_limits, limits, len(feet)),
                         origin=origin, frame=frame, mu=mu, fz_min=fz_min, fz_max=fz_max,
                         cone=cone, normal=normal, joule_weights=joule_weights)
        self._mass = float(pinocchio.computeTotalMass(model))

    def problem(self, data, q, v, stance, wrench=None, *,
                previous_forces=None) -> AllocationProblem:
        """The problem of ``stance`` (legs,) flags at the state (q, v) (computes the
        kinematics, the frame Jacobians, the centre of mass and the RNEA into ``data``);
        ``wrench`` and ``previous_forces`` as :meth:`MujocoProblemBuilder.problem`."""
        pin, model = self._pin, self.model
        entry = self._stance(stance)
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        a = np.zeros(model.nv)  # the trunk origin's world acceleration zero (MuJoCo's qacc = 0)
        a[:3] = -np.cross(v[3:6], v[:3])
        bias = pin.rnea(model, data, q, v, a)
        com = np.array(pin.centerOfMass(model, data, q))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        jacobians = np.array([pin.getFrameJacobian(model, data, self._frames[leg], world)[:3, self.dofs[leg]]
                              for leg in entry.leg_list]).reshape(-1, 3, 3)
        feet = np.array([data.oMf[self._frames[leg]].translation
                         for leg in entry.leg_list]).reshape(-1, 3)
        trunk = data.oMi[1]
        dofs = entry.dofs
        return self._assemble(entry, wrench, feet, jacobians, v[dofs], bias[dofs],
                              np.array(trunk.rotation), np.array(trunk.translation), com,
                              self._mass, np.array(model.gravity.linear), previous_forces)

    def tau(self, allocation: Allocation, swing=None) -> np.ndarray:
        """The joint torques (nv,) [N m] of :meth:`joint_torques` at the legs' velocity
        indices, zero elsewhere (the free flyer's six)."""
        tau = np.zeros(self.model.nv)
        tau[self.dofs.ravel()] = self.joint_torques(allocation, swing).ravel()
        return tau


def _pinocchio_leg(model, foot: str, joint: int) -> list[int]:
    """The joints of the leg of ``foot`` (its frame's parent ``joint``): from the root
    joint (exclusive) down, trunk to foot; ModelError unless three of one dof."""
    chain = []
    while model.parents[joint] != 0:  # the root joint hangs from the universe
        chain.insert(0, joint)
        joint = model.parents[joint]
    names = [model.names[j] for j in chain]
    if len(chain) != 3 or any(model.joints[j].nv != 1 for j in chain):
        raise ModelError(f"the leg of foot {foot!r} has the joints {names}: a leg needs "
                         "exactly three one-dof joints between the root joint and the foot")
    return chain


def problem_from_pinocchio(model, data, q, v, feet, stance, wrench=None,
                           **options) -> AllocationProblem:
    """One problem at the state (q, v): ``PinocchioProblemBuilder(model, feet,
    **options).problem(data, q, v, stance, wrench)``."""
    return PinocchioProblemBuilder(model, feet, **options).problem(data, q, v, stance, wrench)
