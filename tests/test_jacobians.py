"""The project's one singular-leg test (footforce.jacobians), used by allocation and dynamics."""

import numpy as np
import pytest

from footforce.jacobians import (SINGULAR_JACOBIAN_RTOL, determinant_ratios, determinants,
                                 first_singular, singular_jacobians)


def test_determinants_are_numpys():
    J = np.random.default_rng(0).normal(size=(5, 4, 3, 3))
    np.testing.assert_allclose(determinants(J), np.linalg.det(J), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("scale", [1e-6, 1e-3, 1.0, 1e4])
def test_the_test_is_scale_free(scale):
    """Orthogonal columns of any lengths are regular; a column in the others' span is not,
    whatever the leg's size [m/rad]."""
    short_link = np.diag([1.0, 1e-4, 1.0]) * scale
    stretched = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1e-11]]) * scale
    assert determinant_ratios(short_link) == pytest.approx(1.0)
    assert not singular_jacobians(short_link) and singular_jacobians(stretched)


def test_the_threshold_is_the_determinant_ratio():
    J = np.array([np.diag([1.0, 1.0, 1.0]), np.eye(3)])
    J[..., 2] = 1.0  # third column (1, 1, 1): det 1, column norms 1, 1, sqrt 3
    assert determinant_ratios(J) == pytest.approx(1 / np.sqrt(3))
    nearly = np.eye(3)
    nearly[:, 2] = [1.0, 0.0, 3 * SINGULAR_JACOBIAN_RTOL]
    assert not singular_jacobians(nearly)
    nearly[2, 2] = 0.5 * SINGULAR_JACOBIAN_RTOL
    assert singular_jacobians(nearly)


def test_zero_columns_and_nans_are_singular_and_the_first_is_named():
    J = np.tile(np.eye(3), (2, 3, 1, 1))
    J[1, 0, :, 1] = 0.0
    J[1, 2, 0, 0] = np.nan
    assert singular_jacobians(J).tolist() == [[False] * 3, [True, False, True]]
    where, conditioning = first_singular(J)
    assert where == "(1, 0)" and conditioning.startswith("det J = 0.000e+00, 0.000e+00 of its column-norm")
    assert first_singular(J, mask=np.array([[True] * 3, [False, True, False]])) is None


def test_allocation_and_dynamics_share_it():
    from footforce.allocation import legs
    from footforce.dynamics import trajectory

    assert legs.singular_jacobians is singular_jacobians
    assert trajectory.first_singular is first_singular
