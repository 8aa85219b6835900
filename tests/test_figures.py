"""Figures drawn together on one canvas (plot_legs) are the figures drawn one by one:
the same pixels, whatever was drawn before them."""

import matplotlib
import numpy as np
import pytest

from footforce import dynamics
from footforce.allocation import get_allocator
from footforce.benchmarks import figures
from footforce.benchmarks.problems import batch_problem


@pytest.fixture(scope="module")
def walk():
    """The paper's cycle with min-torque forces (N, 4, 3) [N] and their joint torques."""
    trajectory = dynamics.walk(dynamics.load_config("paper", warn_unphysical=False))
    result = get_allocator("min-torque").allocate_batch(batch_problem(trajectory))
    return trajectory, result.forces, result.joint_torques()


def test_figures_on_one_canvas_are_the_figures_alone(walk, tmp_path):
    matplotlib.use("Agg")
    trajectory, forces, torques = walk
    plots = [figures.foot_forces(forces, "forces", tmp_path / "together_forces.png"),
             figures.joint_torques(torques, "torques", tmp_path / "together_torques.png"),
             figures.foot_forces(3.0 * forces[::-1], "forces, other limits",
                                 tmp_path / "together_scaled.png")]
    assert figures.plot_legs(trajectory, plots) == [p.path for p in plots]
    alone = [figures.plot_foot_forces(trajectory, forces, "forces", tmp_path / "a.png"),
             figures.plot_joint_torques(trajectory, torques, "torques", tmp_path / "b.png"),
             figures.plot_foot_forces(trajectory, 3.0 * forces[::-1], "forces, other limits",
                                      tmp_path / "c.png")]
    for plot, path in zip(plots, alone):
        together, single = (matplotlib.image.imread(p) for p in (plot.path, path))
        assert together.shape == single.shape == (990, 880, 4)
        np.testing.assert_array_equal(together, single)
    first, second = (matplotlib.image.imread(p.path) for p in (plots[0], plots[2]))
    assert not np.array_equal(first, second)  # the comparison can tell figures apart
