"""AllocationProblem.update (a control tick's new numbers) against the constructor, and
the QP cache's rewritten contact rows against fresh allocators.

Reference: the same problem built by the constructor (every check) and solved by a new
allocator instance (no cache): update's problems must hold the same arrays and give the
same forces (1e-9 N), its checks the constructor's ProblemErrors.
"""

import math

import numpy as np
import pytest

from footforce.allocation import AllocationProblem, get_allocator
from footforce.errors import ProblemError
from conftest import leg_jacobian, random_instant

FIELDS = ("feet", "wrench", "jacobians", "rotations", "joint_rates", "free_torques", "normals",
          "previous_forces")


def _tick(rng, n, tilt=0.0):
    """New numbers of one tick over n feet; normals tilted by up to ``tilt`` [rad]."""
    arrays = random_instant(rng, n)
    angles = rng.uniform(-tilt, tilt, (n, 2))
    normals = np.column_stack([np.sin(angles[:, 0]), np.sin(angles[:, 1]), np.ones(n)])
    return {"feet": arrays["feet"], "wrench": arrays["wrench"], "jacobians": arrays["jacobians"],
            "rotations": arrays["rotations"], "joint_rates": arrays["joint_rates"],
            "free_torques": rng.normal(0.0, 0.1, (n, 3)),
            "normals": normals / np.linalg.norm(normals, axis=1, keepdims=True),
            "previous_forces": rng.normal(0.0, 1.0, (n, 3))}


FIXED = {"mu": 0.6, "fz_min": 0.5, "fz_max": 40.0, "torque_limits": [3.0, 3.0, 2.5],
         "joule_weights": [1.0, 2.0, 3.0], "foot_weights": None}


def _fresh(numbers, **fixed):
    return AllocationProblem(numbers["feet"], numbers["wrench"],
                             **{k: v for k, v in numbers.items() if k not in ("feet", "wrench")},
                             **{**FIXED, **fixed})


def test_update_equals_the_constructor():
    rng = np.random.default_rng(1)
    template = _fresh(_tick(rng, 4, 0.2))
    for _ in range(5):
        numbers = _tick(rng, 4, 0.2)
        updated = template.update(numbers["feet"], numbers["wrench"],
                                  **{k: numbers[k] for k in FIELDS[2:]})
        fresh = _fresh(numbers)
        for name in FIELDS + ("mu", "fz_min", "fz_max", "torque_limits", "joule_weights"):
            np.testing.assert_allclose(getattr(updated, name), getattr(fresh, name), rtol=0, atol=1e-15)
        for name in FIELDS:
            assert not getattr(updated, name).flags.writeable
        np.testing.assert_array_equal(updated.equilibrium_matrix(), fresh.equilibrium_matrix())
        np.testing.assert_allclose(updated.contact_map(), fresh.contact_map(), rtol=0, atol=1e-15)
        assert updated.scale == fresh.scale and updated.structure == fresh.structure
        template = updated


def test_update_keeps_what_it_is_not_given_and_copies_what_it_is():
    rng = np.random.default_rng(2)
    numbers = _tick(rng, 3)
    template = _fresh(numbers)
    feet = numbers["feet"] + 0.01
    updated = template.update(feet, numbers["wrench"])
    for name in FIELDS[2:]:
        assert getattr(updated, name) is getattr(template, name)
    assert updated.structure is template.structure  # the QP cache's fast path
    feet[0, 0] = 99.0  # the caller's buffer, reused for the next tick
    assert updated.feet[0, 0] != 99.0
    np.testing.assert_array_equal(template.feet, numbers["feet"])  # the template unchanged
    lists = template.update(feet.tolist(), list(numbers["wrench"]))  # other types: checked the slow way
    np.testing.assert_array_equal(lists.feet, feet)


def test_update_gives_the_constructors_errors():
    rng = np.random.default_rng(3)
    numbers = _tick(rng, 4)
    template = _fresh(numbers)
    feet, wrench = numbers["feet"], numbers["wrench"]
    bad = numbers["joint_rates"].copy()
    bad[2, 1] = np.nan
    with pytest.raises(ProblemError, match=r"joint_rates is not finite at index \(2, 1\)"):
        template.update(feet, wrench, joint_rates=bad)
    bad[2, 1] = 2e15
    with pytest.raises(ProblemError, match=r"joint_rates is beyond the bound .* at index \(2, 1\)"):
        template.update(feet, wrench, joint_rates=bad)
    with pytest.raises(ProblemError, match=r"feet has shape \(3, 3\), expected \(4, 3\)"):
        template.update(feet[:3], wrench)
    with pytest.raises(ProblemError, match="wrench is not a numeric array"):
        template.update(feet, ["a"] * 6)
    normals = numbers["normals"].copy()
    normals[1] *= 1.1
    with pytest.raises(ProblemError, match="normal 1 .* has norm 1.1"):
        template.update(feet, wrench, normals=normals)
    rotations = numbers["rotations"].copy()
    rotations[3] = -rotations[3]
    with pytest.raises(ProblemError, match="rotation of foot 3 .* is a reflection"):
        template.update(feet, wrench, rotations=rotations)
    with pytest.raises(ProblemError, match="mu is fixed by the problem"):
        template.update(feet, wrench, mu=0.5)
    with pytest.raises(ProblemError, match="changes jacobians, which this problem has none"):
        AllocationProblem(feet, wrench).update(feet, wrench, jacobians=numbers["jacobians"])
    one = AllocationProblem(feet[:1], np.zeros(6))
    with pytest.raises(ProblemError, match="1 stance feet cannot supply"):
        one.update(feet[:1], wrench)
    near = np.full((4, 3), 9e14)  # within the bound, though the sum of squares is not
    np.testing.assert_array_equal(template.update(near, wrench).feet, near)


def test_update_with_a_singular_leg_is_answered_as_the_constructor_s_problem():
    """A stretched leg is valid input (the torque objectives' rule for singular legs,
    docs/allocation.md): the updated problem is answered as the same problem built anew."""
    rng = np.random.default_rng(4)
    numbers = _tick(rng, 4)
    template = _fresh(numbers)
    allocator = get_allocator("qp-torque")
    assert allocator.allocate(template).status.solved
    singular = numbers["jacobians"].copy()
    singular[2] = leg_jacobian([0.1, 0.0, 0.0])  # stretched: singular
    updated = allocator.allocate(template.update(numbers["feet"], numbers["wrench"], jacobians=singular))
    fresh = get_allocator("qp-torque").allocate(_fresh(numbers | {"jacobians": singular}))
    assert updated.status == fresh.status and updated.status.solved
    np.testing.assert_allclose(updated.forces, fresh.forces, rtol=0, atol=1e-9)


@pytest.mark.parametrize("spec", ["qp-force", "qp-torque", "qp-force:cone=inner-pyramid",
                                  "qp-force:equilibrium=soft", "qp-force:cone=cone,solver=daqp",
                                  "qp-force:cone=cone,solver=clarabel", "min-force"])
def test_cached_qp_with_new_normals_every_tick_equals_fresh_allocators(spec):
    """One allocator over ticks whose normals change every tick (tilted, level, one for
    every foot, per-foot mu, three feet and four), against a new allocator per problem:
    the rows the cache rewrote leave nothing stale."""
    rng = np.random.default_rng(5)
    cached = get_allocator(spec)
    templates = {}
    for tick in range(24):
        n = 4 if tick % 3 else 3
        numbers = _tick(rng, n, tilt=0.0 if tick % 5 == 0 else 0.25)
        if tick % 4 == 1 or tick % 6 == 2:  # one ground normal under every foot (a trunk frame's)
            numbers["normals"] = np.broadcast_to(numbers["normals"][0], (n, 3)).copy()
        numbers["wrench"] = np.array([0.5, -0.3, 14.6, 0.05, -0.1, 0.02])
        mu = 0.6 if tick % 2 else np.linspace(0.5, 0.8, n)
        fresh = _fresh(numbers, mu=mu, torque_limits=None, fz_max=math.inf, joule_weights=None)
        key = (n, tick % 2)
        if key not in templates:
            templates[key] = fresh
        problem = templates[key].update(numbers["feet"], numbers["wrench"], **{
            k: numbers[k] for k in FIELDS[2:]})
        mine, reference = cached.allocate(problem), get_allocator(spec).allocate(fresh)
        assert mine.status is reference.status
        np.testing.assert_allclose(mine.forces, reference.forces, rtol=0, atol=1e-9)


def test_float_arrays_of_the_right_shapes_take_the_one_product_check(monkeypatch):
    """The hot path does not fall back to the field-by-field checks (which would cost the
    constructor's time) for float64 arrays of the problem's shapes."""
    import footforce.allocation.problem as module

    rng = np.random.default_rng(6)
    numbers = _tick(rng, 4, 0.2)
    template = _fresh(numbers)

    def refuse(*args, **kwargs):
        raise AssertionError("as_array called on the hot path")

    monkeypatch.setattr(module, "as_array", refuse)
    updated = template.update(numbers["feet"], numbers["wrench"], **{k: numbers[k] for k in FIELDS[2:]})
    np.testing.assert_array_equal(updated.jacobians, numbers["jacobians"])


def test_one_normals_contact_frame_is_the_vectorised_ones_to_the_bit():
    from footforce.allocation.constraints import contact_frames

    rng = np.random.default_rng(7)
    normals = rng.normal(size=(50, 3))
    normals[:4] = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 1e-7, 0.0], [0.0, 0.0, 1.0]]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    frames = contact_frames(normals)
    for normal, frame in zip(normals, frames):
        np.testing.assert_array_equal(contact_frames(normal), frame)
