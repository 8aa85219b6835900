"""The module paths that moved keep working for one release: every name read from an old
path is the new home's own object, with a DeprecationWarning naming the new home."""

import importlib
import warnings

import pytest

from footforce._moved import MOVED

#: a name each old path is read for (old module -> names), the ones callers used
NAMES = {
    "footforce.benchmarks.closed_loop": ["simulate", "SimOptions", "SimulationResult", "default_gait", "TIMING_KEYS",
                                         "Gains"],
    "footforce.benchmarks.trunk_controller": ["TrunkController", "TrunkGains"],
    "footforce.benchmarks.animation": ["animate", "stick_figure", "joint_columns", "check_output"],
    "footforce.dynamics.mujoco_model": ["build_mjcf", "load_model", "sim_inertials", "import_mujoco", "FOOT_RADIUS"],
    "footforce.dynamics.mjcf_urdf": ["build_urdf_mjcf", "load_urdf_model", "to_pinocchio", "foot_radius"],
}


def test_every_moved_module_is_tested():
    assert set(NAMES) == set(MOVED)


@pytest.mark.parametrize("old, name", [(old, name) for old, names in NAMES.items() for name in names])
def test_old_path_reads_the_new_homes_name_with_a_warning(old, name):
    new = importlib.import_module(MOVED[old])
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=rf"{old} has moved to {MOVED[old]}: import {name} from there"):
        value = getattr(module, name)
    assert value is getattr(new, name)


def test_from_import_works_and_unknown_names_fail():
    with pytest.warns(DeprecationWarning, match="footforce.control.simulation"):
        from footforce.benchmarks.closed_loop import simulate
    from footforce.control.simulation import simulate as new

    assert simulate is new
    module = importlib.import_module("footforce.dynamics.mujoco_model")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(AttributeError, match="no_such_name"):
            module.no_such_name  # noqa: B018
    assert "build_mjcf" in dir(module)


def test_the_dh_controllers_gains_are_a_deprecated_name_that_tunes_nothing():
    from footforce.control.simulation import Gains

    with pytest.warns(DeprecationWarning, match="TrunkGains"):
        gains = Gains(kp_pos=(1.0, 1.0, 1.0))
    assert gains.kp_pos == (1.0, 1.0, 1.0)


def test_the_control_package_names_its_controllers_and_closed_loop():
    """``footforce.control.NAME`` for every name it lists: the object of the module that
    defines it (the closed loop's names imported on first use)."""
    import importlib

    import footforce.control as control

    for name in control.__all__:
        value = getattr(control, name)
        assert getattr(importlib.import_module(value.__module__), name) is value, name
    with pytest.raises(AttributeError, match="no_such_name"):
        control.no_such_name
