"""A dependency that does not import is one line naming it and its install command."""

import sys

import pytest

from footforce._optional import require
from footforce.allocation import get_allocator, solvers
from footforce.benchmarks.cli import main
from footforce.control.mujoco_model import import_mujoco
from footforce.errors import MissingDependency, SolverNotFound


def test_require_returns_the_module_or_names_it_and_its_install_command():
    assert require("json", "a job") is sys.modules["json"]
    with pytest.raises(MissingDependency) as info:
        require("footforce_no_such_module", "the job", "footforce-no-such-package")
    assert str(info.value) == ("the job needs the Python module 'footforce_no_such_module', which does not import; "
                               "install it with `pip install footforce-no-such-package`")
    assert isinstance(info.value, ImportError)


def test_mujoco_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` raises ImportError
    with pytest.raises(MissingDependency, match=r"simulation needs the Python module 'mujoco'.*`pip install mujoco`$"):
        import_mujoco()


def test_dask_missing_stops_the_sweep_before_it_writes(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    grid = tmp_path / "g.toml"
    grid.write_text('allocators = ["min-force"]\n[grid]\n"gait.step_height" = [0.006]\n')
    assert main(["--quiet", "sweep", str(grid), "--out", str(tmp_path / "out")]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'dask.distributed'" in err and '`pip install "dask[distributed]"`' in err
    assert not (tmp_path / "out").exists()


def test_a_shipped_backend_that_does_not_import(monkeypatch):
    monkeypatch.setattr(solvers, "_installed", {})  # forget which backends imported
    monkeypatch.setattr(solvers, "_missing", {})
    monkeypatch.delitem(sys.modules, "footforce.allocation.solvers.quadprog_", raising=False)
    monkeypatch.setitem(sys.modules, "quadprog", None)
    with pytest.raises(SolverNotFound) as info:
        get_allocator("qp-force", solver="quadprog")
    assert str(info.value) == ("QP solver 'quadprog' needs the Python module 'quadprog', which does not import; "
                               "install it with `pip install quadprog`")
