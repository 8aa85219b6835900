"""The contact model's rows over the stacked forces x = F = (F_1, ..., F_n) [N], shared by
the QP and LP allocators and the grades.

Each stance foot i has a unit contact normal n_i (the problem's ``normals``; +z of the
problem frame when it has none) and a tangent basis t1_i, t2_i: the problem frame's x
projected onto the contact plane, t1 = normalize(x - (x . n) n) (y instead where x is
parallel to n), and t2 = n x t1 -- so with the default normal (t1, t2, n) = (x, y, z). A
force's contact components are (F . t1, F . t2, F . n): the normal-force bounds bound
F . n, the friction models bound (F . t1, F . t2) by mu_i F . n:

- ``"pyramid"``: |F . t1|, |F . t2| <= mu F . n (its square section circumscribes the
  cone's circle: up to sqrt(2) mu F . n of tangential force along a diagonal);
- ``"inner-pyramid"``: the same with mu / sqrt(2) (inscribed in the cone: never slips);
- ``"cone"``: ||(F . t1, F . t2)|| <= mu F . n (the exact Coulomb cone, a second-order
  cone).

Rows of the default model (normals +z, one mu) are cached per (n, mu, cone).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from footforce.allocation.arrays import read_only
from footforce.errors import ProblemError

CONES = ("pyramid", "inner-pyramid", "cone")
#: the friction models a linear program or a QP without cones can hold
POLYHEDRAL = ("pyramid", "inner-pyramid")
#: |x - (x . n) n| below this: x is parallel to the normal, and y gives t1 instead
PARALLEL_TOL = 1e-6

#: (4, 2) signs of the pyramid's four faces over (t1, t2): +t1, -t1, +t2, -t2
_FACES = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
_FACES.flags.writeable = False


def check_cone(cone: str, allowed: tuple[str, ...] = CONES) -> str:
    """Return ``cone`` if it is one of ``allowed``, else raise ProblemError naming it."""
    if cone not in allowed:
        raise ProblemError(f"cone must be one of {allowed}, got {cone!r}")
    return str(cone)


def edge_mu(mu, cone: str):
    """The pyramid's edge coefficient (scalar or array, as ``mu``): mu ("pyramid",
    circumscribing the cone's circle) or mu / sqrt(2) ("inner-pyramid", inscribed in it)."""
    return mu / np.sqrt(2.0) if cone == "inner-pyramid" else mu


def contact_frames(normals: np.ndarray) -> np.ndarray:
    """Rows (t1, t2, n) (..., 3, 3) of the contact frames of unit ``normals`` (..., 3):
    t1 = normalize(x - (x . n) n), or from y where x is parallel to n; t2 = n x t1.

    Written out: |x - (x . n) n| = |n x x| = sqrt(n_y^2 + n_z^2) and t2 = (n x x) / that
    (with y: sqrt(n_x^2 + n_z^2), n x y), a few products even for one foot."""
    if normals.ndim == 1:  # one normal (a trunk frame's ground): the same in Python floats
        return _contact_frame(*normals.tolist())
    frames = np.empty(normals.shape[:-1] + (3, 3))
    x, y, z = normals[..., 0], normals[..., 1], normals[..., 2]
    np.multiply(normals, -x[..., None], out=frames[..., 0, :])  # x - (x . n) n
    frames[..., 0, 0] += 1.0
    frames[..., 1, 0] = 0.0  # n x x = (0, n_z, -n_y)
    frames[..., 1, 1] = z
    np.negative(y, out=frames[..., 1, 2])
    frames[..., 2, :] = normals
    norm = np.sqrt(y * y + z * z)
    parallel = norm < PARALLEL_TOL
    if parallel.any():  # from y there: y - (y . n) n and n x y = (-n_z, 0, n_x)
        n = normals[parallel]
        t1 = -n[..., 1:2] * n
        t1[..., 1] += 1.0
        frames[parallel, 0] = t1
        frames[parallel, 1] = np.stack([-n[..., 2], np.zeros(len(n)), n[..., 0]], axis=-1)
        norm[parallel] = np.sqrt(n[..., 0] ** 2 + n[..., 2] ** 2)
    frames[..., :2, :] /= norm[..., None, None]
    return frames


def _contact_frame(x: float, y: float, z: float) -> np.ndarray:
    """:func:`contact_frames` of the one normal (x, y, z), the same products in the same
    order on Python floats (cheaper than numpy's calls for one foot)."""
    norm = math.sqrt(y * y + z * z)
    if norm < PARALLEL_TOL:  # from y: y - (y . n) n and n x y = (-n_z, 0, n_x)
        norm = math.sqrt(x * x + z * z)
        t1, t2 = (-y * x, -y * y + 1.0, -y * z), (-z, 0.0, x)
    else:
        t1, t2 = (x * -x + 1.0, y * -x, z * -x), (0.0, z, -y)
    return np.array([[v / norm for v in t1], [v / norm for v in t2], [x, y, z]])


def contact_components(legs, forces: np.ndarray) -> np.ndarray:
    """(F . t1, F . t2, F . n) (lead + (3,)) [N] of forces lead + (3,) [N] in the contact
    frames of ``legs`` (a problem or batch): the forces themselves with the default
    normals (+z)."""
    if legs.normals is None:
        return forces
    return (contact_frames(legs.normals) @ forces[..., None])[..., 0]


def normal_rows(problem) -> np.ndarray:
    """(n, 3n) rows N with (N F)_i = F_i . n_i, the normal forces of ``problem``'s feet."""
    if problem.normals is None:
        return _default_rows(problem.n_feet, 1.0, "normal")
    return _block_rows(problem.normals[:, None, :])


def pyramid_rows(problem, cone: str) -> np.ndarray:
    """(4n, 3n) rows G with G F <= 0 <=> |F_i . t1_i|, |F_i . t2_i| <= mu_e,i F_i . n_i
    for ``problem`` (which has a mu), mu_e = ``edge_mu(mu, cone)``, ``cone`` "pyramid" or
    "inner-pyramid"."""
    if problem.normals is None and isinstance(problem.mu, float):
        return _default_rows(problem.n_feet, problem.mu, cone)
    return _block_rows(pyramid_blocks(problem, cone))


def pyramid_blocks(problem, cone: str) -> np.ndarray:
    """Foot i's four rows of :func:`pyramid_rows` over F_i: blocks (n, 4, 3)."""
    if isinstance(problem.mu, float):
        faces = pyramid_faces(problem.mu, cone)
    else:
        faces = np.zeros((problem.n_feet, 4, 3))
        faces[..., :2] = _FACES
        faces[..., 2] = -edge_mu(problem.mu, cone)[:, None]
    return faces @ _frames(problem)  # the face (s1, s2, -mu_e) over (t1, t2, n)


@lru_cache(maxsize=64)
def pyramid_faces(mu: float, cone: str) -> np.ndarray:
    """The pyramid's faces (4, 3) over a foot's contact components (t1, t2, n) for one
    ``mu``: rows (s1, s2, -mu_e), so ``faces @ frame`` are the foot's pyramid rows."""
    faces = np.zeros((4, 3))
    faces[:, :2] = _FACES
    faces[:, 2] = -edge_mu(mu, cone)
    return read_only(faces)


def cone_matrices(problem) -> np.ndarray:
    """(n, 3, 3n) matrices S_i with S_i F = (mu_i F_i . n_i, F_i . t1_i, F_i . t2_i) in
    SOC(3): the exact cone of ``problem`` (which has a mu)."""
    n = problem.n_feet
    if problem.normals is None and isinstance(problem.mu, float):
        return _default_rows(n, problem.mu, "cone")
    frames = _frames(problem)
    mu = np.broadcast_to(problem.mu, (n,))
    blocks = np.stack([mu[:, None] * frames[:, 2], frames[:, 0], frames[:, 1]], axis=1)
    return read_only(_block_rows(blocks).reshape(n, 3, 3 * n))


def _frames(problem) -> np.ndarray:
    """The contact frames (n, 3, 3) of ``problem``'s feet (identities without normals)."""
    if problem.normals is None:
        return np.broadcast_to(np.eye(3), (problem.n_feet, 3, 3))
    return contact_frames(problem.normals)


def _block_rows(blocks: np.ndarray) -> np.ndarray:
    """The (k n, 3n) rows of per-foot blocks (n, k, 3): foot i's k rows act on F_i."""
    n, k, _ = blocks.shape
    rows = np.zeros((n, k, n, 3))
    rows[np.arange(n), :, np.arange(n), :] = blocks
    return read_only(rows.reshape(n * k, 3 * n))


@lru_cache(maxsize=64)
def _default_rows(n: int, mu: float, kind: str) -> np.ndarray:
    """Rows of the default contact model (normals +z, one ``mu``) for n feet: ``kind``
    "normal" (:func:`normal_rows`), "pyramid" / "inner-pyramid" (:func:`pyramid_rows`) or
    "cone" (:func:`cone_matrices`)."""
    frames = np.broadcast_to(np.eye(3), (n, 3, 3))
    if kind == "normal":
        return _block_rows(frames[:, 2:])
    if kind == "cone":
        blocks = np.stack([mu * frames[:, 2], frames[:, 0], frames[:, 1]], axis=1)
        return read_only(_block_rows(blocks).reshape(n, 3, 3 * n))
    return _block_rows(_FACES @ frames[:, :2] - edge_mu(mu, kind) * frames[:, None, 2])


@lru_cache(maxsize=64)
def block_diagonal_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices (n, 3, 3) of the 3x3 diagonal blocks of a (3n, 3n) matrix:
    ``M[rows, cols] = blocks`` writes blocks (n, 3, 3) in place."""
    i, a, b = np.ogrid[:n, :3, :3]
    rows = np.broadcast_to(3 * i + a, (n, 3, 3))
    cols = np.broadcast_to(3 * i + b, (n, 3, 3))
    return read_only(rows.copy()), read_only(cols.copy())


def diagonal_blocks(matrix: np.ndarray, k: int = 3) -> np.ndarray:
    """A writable view (n, k, 3) of the k x 3 diagonal blocks of ``matrix`` (k n, 3n), a
    view itself: block i is ``matrix[k i:k i+k, 3i:3i+3]`` (foot i's k rows over F_i),
    so ``diagonal_blocks(M)[:] = blocks`` writes them in place without a fancy index."""
    rows, cols = matrix.strides
    return np.lib.stride_tricks.as_strided(matrix, (matrix.shape[1] // 3, k, 3),
                                           (k * rows + 3 * cols, rows, cols), writeable=True)


def torque_bounds(problem, out: np.ndarray | None = None) -> np.ndarray:
    """Bounds (2, 3n), lower and upper, on tau_c = B F from |free - tau_c| <= limit
    [N m]; written into ``out`` (2, 3n) if given."""
    free, limits = problem.free_torques.ravel(), problem.torque_limits.ravel()
    out = np.empty((2, free.size)) if out is None else out
    np.subtract(free, limits, out=out[0])
    np.add(free, limits, out=out[1])
    return out
