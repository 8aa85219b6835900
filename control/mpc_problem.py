"""The convex MPC's horizon as validated data: what :class:`~footforce.control.mpc.ConvexMPC`
solves, and what a failing solve saves for a replay.

A :class:`HorizonProblem` holds one solve's inputs -- the measured trunk state, the
reference over the horizon, the stance schedule, the feet relative to the centre of mass,
the trunk's mass and inertia, the step -- and the contact model of every (step, foot)
cell as a :class:`~footforce.allocation.legs.LegData` of lead shape (N, L), the same
fields and rules as a :class:`~footforce.allocation.batch.BatchProblem`'s (per-foot and
per-step mu and fz bounds, unit normals, the friction model, optionally the legs'
Jacobians for a torque or Joule-loss force term). ``save(path)`` writes it to an ``.npz``
file of plain arrays and ``HorizonProblem.load(path)`` builds it again, validated
(:mod:`footforce.allocation.replay`).

State (12,): roll, pitch, yaw [rad] (Z-Y-X Euler angles of the trunk), the centre of
mass p [m] (world), the angular velocity omega [rad/s] (world axes), the centre of mass's
velocity v [m/s] (world). Gravity, the model's 13th state, is ``gravity`` [m/s^2], not a
part of ``state``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from footforce.allocation.arrays import as_array, as_scalar
from footforce.allocation.legs import LegData
from footforce.errors import ProblemError

#: an inertia's asymmetry |I - I^T| may be this much of its largest entry
SYMMETRY_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class HorizonProblem(LegData):
    """One convex-MPC solve over N steps of ``dt`` and L legs (SI units, world axes).

    Parameters
    ----------
    state : (12,) the measured state x_0 (module docstring for the layout).
    reference : (N, 12) the reference states x_ref,1 ... x_ref,N at the ends of the
        steps, the same layout; its yaw is the one the dynamics of steps 1..N-1 are
        linearised about (step 0's: the measured yaw), and it is compared with the
        predicted yaw as it is: give it unwrapped next to the measured one (no 2 pi
        jumps).
    schedule : (N, L) bool, True where foot i is on the ground during step k (its force
        then acts over the whole step; a swing foot's force is zero).
    feet : (N, L, 3) foot positions relative to the centre of mass during step k, world
        axes [m] (swing feet's are not read, but must be finite).
    mass : the trunk's mass m > 0 [kg] (the robot's whole mass for a single rigid body).
    inertia : (3, 3) its inertia about the centre of mass, body axes [kg m^2],
        symmetric positive definite.
    dt : the step [s], > 0.
    gravity : keyword-only, g >= 0 [m/s^2] (default 9.81), along -z of the world.
    jacobians, rotations, joint_rates, free_torques, mu, fz_min, fz_max, torque_limits,
    joule_weights, normals, cone : keyword-only, per (step, foot) cell as in
        :class:`~footforce.allocation.batch.BatchProblem` with lead shape (N, L) (its
        "instant" is a step here): mu and each fz bound a scalar, (L,) per foot or (N, L)
        per step and foot; normals (3,), (L, 3) or (N, L, 3) in world axes (default +z);
        rotations leg -> world (the horizon's frame: the forces are in world axes); the
        friction model "pyramid", "inner-pyramid" or "cone" (None: the controller's).

    Raises
    ------
    ProblemError
        Naming the value: a shape, a non-finite entry, a non-bool schedule, mass or dt
        not > 0, an inertia that is not symmetric positive definite, and whatever a
        BatchProblem refuses in the contact model.
    """

    state: np.ndarray
    reference: np.ndarray
    schedule: np.ndarray
    feet: np.ndarray
    mass: float
    inertia: np.ndarray
    dt: float
    gravity: float = field(default=9.81, kw_only=True)

    _kind = "horizon"

    def __post_init__(self) -> None:
        put = object.__setattr__
        schedule = np.array(self.schedule)
        if schedule.ndim != 2 or schedule.dtype != bool or schedule.shape[0] < 1:
            raise ProblemError(f"schedule must be a bool array of shape (N, L) with N >= 1 "
                               f"steps, got {schedule.dtype} {schedule.shape}")
        schedule.flags.writeable = False
        N, L = schedule.shape
        put(self, "schedule", schedule)
        put(self, "state", as_array("state", self.state, (12,)))
        put(self, "reference", as_array("reference", self.reference, (N, 12)))
        put(self, "feet", as_array("feet", self.feet, (N, L, 3)))
        put(self, "mass", as_scalar("mass", self.mass, above=0.0))
        put(self, "dt", as_scalar("dt", self.dt, above=0.0))
        put(self, "gravity", as_scalar("gravity", self.gravity, at_least=0.0))
        put(self, "inertia", check_inertia(self.inertia))
        self._validate_legs((N, L))

    @property
    def horizon(self) -> int:
        """N, the number of steps."""
        return self.schedule.shape[0]

    @property
    def n_legs(self) -> int:
        """L, the number of legs."""
        return self.schedule.shape[1]


def check_inertia(value) -> np.ndarray:
    """``value`` as a read-only (3, 3) symmetric positive definite inertia [kg m^2];
    ProblemError naming it otherwise."""
    inertia = as_array("inertia", value, (3, 3))
    scale = np.abs(inertia).max()
    if np.abs(inertia - inertia.T).max() > SYMMETRY_RTOL * scale:
        raise ProblemError(f"inertia must be symmetric, got {inertia.tolist()}")
    eigenvalues = np.linalg.eigvalsh(inertia)
    if not eigenvalues[0] > 0.0:
        raise ProblemError(f"inertia must be positive definite, got {inertia.tolist()} "
                           f"(eigenvalues {eigenvalues.tolist()})")
    return inertia
