"""A whole trajectory as one problem: L legs, N instants, a stance mask per instant.

:class:`BatchProblem` is validated once, vectorised; ``instant(k)`` gives the
:class:`~allocation.problem.AllocationProblem` over the stance feet of instant k.
:class:`BatchAllocation` holds the forces of every leg at every instant (zero for swing
legs), with per-instant statuses.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from footforce.allocation.arrays import as_array, read_only
from footforce.allocation.legs import LegData, contact_maps
from footforce.allocation.problem import (AllocationProblem, equilibrium_matrices, require_batch,
                                         wrench_residuals)
from footforce.allocation.result import Allocation
from footforce.errors import ProblemError
from footforce.jacobians import singular_jacobians


@dataclass(frozen=True, eq=False)
class BatchProblem(LegData):
    """N instants of an L-legged robot (arrays over all legs; ``stance`` selects).

    Parameters
    ----------
    feet : (N, L, 3) foot positions, body frame [m].
    stance : (N, L) bool, True where a foot is on the ground.
    wrench : (N, 6) body wrench per instant [N, N m].
    jacobians, rotations, joint_rates, free_torques, mu, fz_min, fz_max, torque_limits,
    joule_weights, normals, cone : keyword-only, as in :class:`AllocationProblem` with
        lead shape ``(N, L)`` (see :class:`~footforce.allocation.legs.LegData`):
        rotations per leg (L, 3, 3) or per instant; mu and each fz bound [N] a scalar,
        per leg (L,) or per instant and leg (N, L); normals (3,), (L, 3) or (N, L, 3)
        (default +z); the cone the same for all instants; torque limits scalar, (3,) or
        (L, 3); Joule weights scalar, (3,), (L, 3) or (N, L, 3).

    Raises :class:`ProblemError` naming the value (and the instant, where one is at fault).
    """

    feet: np.ndarray
    stance: np.ndarray
    wrench: np.ndarray
    _groups: list = field(init=False, repr=False)

    _kind = "batch"

    def __post_init__(self) -> None:
        put = object.__setattr__
        feet = as_array("feet", self.feet, (None, None, 3))
        N, L, _ = feet.shape
        stance = np.array(self.stance)
        if stance.shape != (N, L) or stance.dtype != bool:
            raise ProblemError(
                f"stance must be a bool array of shape {(N, L)}, got {stance.dtype} "
                f"{stance.shape}")
        stance.flags.writeable = False
        wrench = as_array("wrench", self.wrench, (N, 6))
        lonely = (stance.sum(axis=1) < 2) & wrench.any(axis=1)
        if lonely.any():
            k = int(np.argmax(lonely))
            raise ProblemError(
                f"instant {k}: {int(stance[k].sum())} stance feet cannot supply the "
                f"nonzero wrench {wrench[k].tolist()}")
        put(self, "feet", feet)
        put(self, "stance", stance)
        put(self, "wrench", wrench)
        self._validate_legs((N, L))
        counts = stance.sum(axis=1)
        order = np.argsort(~stance, axis=1, kind="stable")  # stance legs first, in leg order
        groups = []
        for n in np.unique(counts):
            instants = np.flatnonzero(counts == n)
            groups.append((int(n), instants, order[instants, :n]))
        put(self, "_groups", groups)

    def __len__(self) -> int:
        return self.feet.shape[0]

    @property
    def n_legs(self) -> int:
        """Number of legs L."""
        return self.feet.shape[1]

    def stance_groups(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """[(n, instants (Ng,), legs (Ng, n)), ...]: the instants with n stance feet and,
        per instant, its stance legs in leg order (for gathering ``array[instants[:, None],
        legs]``)."""
        return self._groups

    def instant(self, k: int) -> AllocationProblem:
        """The :class:`AllocationProblem` of instant ``k`` over its stance feet."""
        s = self.stance[k]

        def pick(array):
            return None if array is None else read_only(array[k, s])

        def per_foot(value):  # mu, the fz bounds: a scalar (or None) as it is
            return read_only(value[k, s]) if isinstance(value, np.ndarray) else value

        return AllocationProblem._trusted(
            feet=pick(self.feet), wrench=self.wrench[k], jacobians=pick(self.jacobians),
            rotations=pick(self.rotations), joint_rates=pick(self.joint_rates),
            free_torques=pick(self.free_torques), mu=per_foot(self.mu),
            fz_min=per_foot(self.fz_min), fz_max=per_foot(self.fz_max),
            joule_weights=pick(self.joule_weights),
            torque_limits=None if self.torque_limits is None else read_only(self.torque_limits[s]),
            normals=pick(self.normals), cone=self.cone)

    def instants(self) -> list[AllocationProblem]:
        """The problems of every instant in order, equal to ``[instant(k) for k in
        range(len(batch))]`` (the same values), gathered once per stance group (one
        fancy index per array instead of one per instant), with their equilibrium matrices C
        and what a problem computes on first use -- its contact map B and which legs are
        singular -- computed once per group too."""
        problems: list = [None] * len(self)
        put = object.__setattr__
        for n, instants, legs in self._groups:
            cells = (instants[:, None], legs)

            def gather(array, cells=cells):  # None and scalars as they are
                return read_only(array[cells]) if isinstance(array, np.ndarray) else array

            feet, jacobians, rotations = (gather(self.feet), gather(self.jacobians),
                                          gather(self.rotations))
            rates, free, weights = (gather(self.joint_rates), gather(self.free_torques),
                                    gather(self.joule_weights))
            normals = gather(self.normals)
            C = read_only(equilibrium_matrices(feet))
            maps = None if jacobians is None else read_only(
                contact_maps(jacobians, rotations))
            singular = None if jacobians is None else read_only(singular_jacobians(jacobians))
            mu, fz_min, fz_max = gather(self.mu), gather(self.fz_min), gather(self.fz_max)
            limits = (None if self.torque_limits is None
                      else read_only(self.torque_limits[legs]))

            def at(array, j):
                return None if array is None else array[j]

            # scalars (or None) as they are; per-foot values per instant (no call per value)
            each_mu, each_min, each_max = (isinstance(v, np.ndarray) for v in (mu, fz_min, fz_max))
            for j, k in enumerate(instants.tolist()):
                problems[k] = AllocationProblem._trusted(
                    C[j], feet=feet[j], wrench=self.wrench[k], jacobians=at(jacobians, j),
                    rotations=at(rotations, j), joint_rates=at(rates, j),
                    free_torques=at(free, j), mu=mu[j] if each_mu else mu,
                    fz_min=fz_min[j] if each_min else fz_min,
                    fz_max=fz_max[j] if each_max else fz_max, joule_weights=at(weights, j),
                    torque_limits=at(limits, j), normals=at(normals, j), cone=self.cone)
                if maps is not None:  # the caches AllocationProblem fills on first use
                    put(problems[k], "_B", maps[j])
                    put(problems[k], "_singular", singular[j])
        return problems


@dataclass(frozen=True, eq=False)
class BatchAllocation:
    """Allocations of a :class:`BatchProblem`.

    Attributes
    ----------
    batch : the problem.
    forces : (N, L, 3) body-frame foot forces [N], zero for swing legs.
    status : (N,) object array of :class:`Status`.
    solve_time : (N,) wall time per instant [s] (a vectorised solve's time is shared
        equally among its instants).
    reason : list of N strings, "" where the status is OPTIMAL.
    solver : backend name, or None for closed forms.
    """

    batch: BatchProblem
    forces: np.ndarray
    status: np.ndarray
    solve_time: np.ndarray
    reason: list[str]
    solver: str | None = None

    @classmethod
    def from_allocations(cls, batch: BatchProblem, allocations: list[Allocation]
                         ) -> BatchAllocation:
        """Scatter per-instant allocations (over stance feet) into (N, L, 3) arrays."""
        N, L = batch.stance.shape
        forces = np.zeros((N, L, 3))
        for k, allocation in enumerate(allocations):
            forces[k, batch.stance[k]] = allocation.forces
        return cls(batch, forces,
                   np.array([a.status for a in allocations], dtype=object),
                   np.array([a.solve_time for a in allocations]),
                   [a.reason for a in allocations],
                   allocations[0].solver if allocations else None)

    @property
    def contact_torques(self) -> np.ndarray | None:
        """(N, L, 3) tau_c = J^T R^T F [N m] (zero for swing legs), or None without
        jacobians; computed from the batch on access."""
        if self.batch.jacobians is None:
            return None
        return self.batch.contact_torques(self.forces)

    @property
    def ok_mask(self) -> np.ndarray:
        """(N,) bool, True where the status is OPTIMAL (solved, forces admissible)."""
        return np.array([s.ok for s in self.status], dtype=bool)

    @property
    def solved_mask(self) -> np.ndarray:
        """(N,) bool, True where the status is OPTIMAL or INADMISSIBLE (the equilibrium
        met, the constraints maybe not)."""
        return np.array([s.solved for s in self.status], dtype=bool)

    def wrench_residual(self) -> np.ndarray:
        """(N,) ||C F - W||_inf per instant [N or N m] (swing feet carry zero force)."""
        return wrench_residuals(self.batch.feet, self.forces, self.batch.wrench)

    def joint_torques(self) -> np.ndarray:
        """(N, L, 3) full joint torques free - tau_c of every leg [N m] (eq. 10)."""
        return self.batch.joint_torques(self.forces)

    def power(self) -> np.ndarray:
        """(N,) the paper's eq. (20) per instant: sum_j |tau_j qd_j| over every joint of
        every leg, swing legs included (their torque is the free torque: they carry no
        force) [W]; its mean over a cycle is the reports' ``power_W``."""
        if self.batch.joint_rates is None:
            raise ProblemError("power needs joint_rates; the batch has none")
        return np.abs(self.joint_torques() * self.batch.joint_rates).sum(axis=(1, 2))


@functools.cache
def all_stance(n: int) -> np.ndarray:
    """A read-only (1, n) stance mask of n feet all on the ground (one per n, reused)."""
    stance = np.ones((1, n), dtype=bool)
    stance.flags.writeable = False
    return stance


def allocate_sequentially(allocator, batch: BatchProblem, chain_previous: bool = False
                          ) -> BatchAllocation:
    """Solve the instants of ``batch`` one after the other with ``allocator``, so each
    solve warm-starts from the previous instant's: the same allocations as
    ``allocator.allocate(batch.instant(k))`` for k in order. With ``chain_previous``
    (an allocator that reads ``previous_forces``, e.g. a QP's ``smoothing``) instant k's
    problem has as ``previous_forces`` the forces allocated at instant k - 1 on its
    stance legs (zero on a leg that was in swing; none at instant 0)."""
    require_batch(batch, allocator.name)
    allocate = allocator.allocate
    problems = batch.instants()
    if not chain_previous:
        return BatchAllocation.from_allocations(batch, [allocate(p) for p in problems])
    allocations, previous = [], None
    for k, problem in enumerate(problems):
        stance = batch.stance[k]
        if previous is not None:
            problem = with_previous_forces(problem, previous[stance])
        allocations.append(allocate(problem))
        previous = np.zeros((batch.n_legs, 3))
        previous[stance] = allocations[-1].forces
    return BatchAllocation.from_allocations(batch, allocations)


def with_previous_forces(problem: AllocationProblem, forces: np.ndarray) -> AllocationProblem:
    """``problem`` with ``previous_forces`` = ``forces`` (n, 3) [N], finite forces an
    allocation returned (not validated again); the caches it has built are kept."""
    copy = object.__new__(AllocationProblem)
    copy.__dict__.update(problem.__dict__)
    copy.__dict__["previous_forces"] = read_only(forces)
    return copy
