"""A user's allocator everywhere: ``register_allocator``, ``MODULE:ATTRIBUTE`` specs, and
examples/my_allocator.py (the docs' example, docs/custom-allocator.md) through ``bench
energy``, ``bench timing``, ``simulate`` and a Dask sweep, its numbers checked against
min-torque, cvxpy and the energy metrics computed from its own forces."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from footforce import dynamics
from footforce.allocation import (allocator_options, available_allocators, get_allocator, parse_spec,
                                  register_allocator, registry)
from footforce.benchmarks.cli import EXIT_INPUT, EXIT_OK, main
from footforce.benchmarks.energy import energy_report
from footforce.benchmarks.problems import batch_problem
from footforce.errors import AllocatorNotFound, MissingDependency, ProblemError

ROOT = Path(__file__).resolve().parents[1]
SPEC = "examples.my_allocator:DampedMinTorque"
DAMPING = 1e-3  # [m^2]: between min-torque (0) and min-force (large)


@pytest.fixture
def from_root(monkeypatch):
    """Run as ``footforce`` from the repository root: the example importable as
    ``examples.my_allocator``; sys.path and the registry put back afterwards."""
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "path", [*sys.path, str(ROOT)])
    monkeypatch.setattr(registry, "_FACTORIES", dict(registry._FACTORIES))


@pytest.fixture(scope="module")
def trajectory():
    return dynamics.walk(dynamics.load_config("paper", warn_unphysical=False))


def damped(damping: float = 0.0):
    """The example allocator by its spec (needs ``from_root``)."""
    return get_allocator(f"{SPEC}:damping={damping}")


def cycle_power(trajectory, allocator, mu=0.6) -> float:
    """The cycle's power from the allocator's own forces, by benchmarks.energy."""
    forces = allocator.allocate_batch(batch_problem(trajectory, mu=mu)).forces
    return energy_report(trajectory, forces, mu=mu).power_W


# --------------------------------------------------------------------------- the spec grammar


@pytest.mark.parametrize("text, expected", [
    ("examples.my_allocator:DampedMinTorque", ("examples.my_allocator:DampedMinTorque", {})),
    (" pkg.mod : Cls : damping = 0.5 , x=true", ("pkg.mod:Cls", {"damping": 0.5, "x": True})),
    ("mod:Cls:", ("mod:Cls", {})),
    ("qp-force:cone=cone", ("qp-force", {"cone": "cone"})),  # a registered name: '=' after the ':'
    ("x:a=1", ("x", {"a": 1})),  # x could be a module, but a=1 is no attribute
])
def test_specs_tell_modules_from_names(text, expected):
    assert parse_spec(text) == expected


def test_options_after_one_colon_are_an_error_with_a_hint():
    with pytest.raises(ProblemError, match=r"'mod:Cls,damping=1'.*second ':'"):
        parse_spec("mod:Cls,damping=1")
    with pytest.raises(ProblemError, match=r"'qp-force:cone'.*KEY=VALUE") as exc:
        parse_spec("qp-force:cone")
    assert "second" not in str(exc.value)  # no module in sight: no hint


def test_import_failures_name_the_spec(tmp_path, monkeypatch):
    (tmp_path / "needs_missing.py").write_text("import footforce_no_such_package\n")
    (tmp_path / "not_one.py").write_text("class Plain:\n    pass\n\ndef needs(*, gain):\n    return gain\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    cases = [
        ("footforce_no_such_module:Thing", AllocatorNotFound, r"'footforce_no_such_module:Thing'.*no module"),
        ("not_one:Missing", AllocatorNotFound, r"'not_one:Missing'.*no attribute 'Missing'"),
        ("math:pi", ProblemError, r"'math:pi'.*not callable"),
        ("not_one:needs", ProblemError, r"'not_one:needs'.*'gain' has no default"),
        ("not_one:Plain", ProblemError, r"'not_one:Plain' built a Plain without allocate, allocate_batch, reset"),
        ("needs_missing:X", MissingDependency, r"'needs_missing:X'.*imports 'footforce_no_such_package'"),
    ]
    for spec, error, match in cases:
        with pytest.raises(error, match=match):
            get_allocator(spec)


# --------------------------------------------------------------------------- register_allocator


def test_register_a_class_and_a_factory(from_root):
    from examples.my_allocator import DampedMinTorque

    register_allocator("damped", DampedMinTorque)
    assert "damped" in available_allocators()
    assert [(o.name, o.default, o.unit) for o in allocator_options("damped")] == [("damping", 0.0, "m^2")]
    assert get_allocator("damped:damping=0.25").damping == 0.25

    def stiff(*, damping: float = 1.0, **ignored):  # a factory; no OPTION_DOCS: options without units
        return DampedMinTorque(damping)

    with pytest.raises(ValueError, match="'damped' is registered already.*replace=True"):
        register_allocator("damped", stiff)
    register_allocator("damped", stiff, replace=True)
    assert [(o.name, o.default, o.unit, o.description) for o in allocator_options("damped")] == [("damping", 1.0, "", "")]
    assert get_allocator("damped").damping == 1.0


@pytest.mark.parametrize("name, factory, error, match", [
    ("my:alloc", dict, ValueError, "no ':'"),
    ("", dict, ValueError, "got ''"),
    ("ok-name", 3, TypeError, "'ok-name': 3 is not a class or factory"),
    ("ok-name", lambda gain: gain, TypeError, "'gain' has no default"),
])
def test_bad_registrations(from_root, name, factory, error, match):
    with pytest.raises(error, match=match):
        register_allocator(name, factory)
    assert name not in available_allocators()


# --------------------------------------------------------------------------- the example's numbers


def test_example_is_min_torque_at_zero_damping_and_cvxpy_in_between(from_root, trajectory):
    cp = pytest.importorskip("cvxpy")
    batch = batch_problem(trajectory, mu=0.6)
    np.testing.assert_allclose(damped(0.0).allocate_batch(batch).forces,
                               get_allocator("min-torque").allocate_batch(batch).forces, rtol=0, atol=1e-9)
    np.testing.assert_allclose(damped(1e6).allocate_batch(batch).forces,  # damping dominates: min-force
                               get_allocator("min-force").allocate_batch(batch).forces, rtol=0, atol=1e-4)
    for k in (0, 700, 1500):
        problem = batch.instant(k)
        x = cp.Variable(3 * problem.n_feet)
        torques = cp.hstack([b @ x[3 * i:3 * i + 3] for i, b in enumerate(problem.contact_map())])
        cp.Problem(cp.Minimize(cp.sum_squares(torques) + DAMPING * cp.sum_squares(x)),
                   [problem.equilibrium_matrix() @ x == problem.wrench]).solve(solver=cp.CLARABEL)
        np.testing.assert_allclose(damped(DAMPING).allocate(problem).forces, x.value.reshape(-1, 3), atol=1e-5)


def test_the_docs_page_shows_the_example_as_it_is():
    page = (ROOT / "docs" / "custom-allocator.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", page, re.S)
    assert (ROOT / "examples" / "my_allocator.py").read_text(encoding="utf-8") in blocks
    assert SPEC in page


def test_the_docs_page_registration_snippet_runs(from_root):
    page = (ROOT / "docs" / "custom-allocator.md").read_text(encoding="utf-8")
    snippet = next(b for b in re.findall(r"```python\n(.*?)```", page, re.S) if "register_allocator(" in b)
    namespace: dict = {}
    exec(snippet, namespace)  # noqa: S102 -- the documentation's own code
    assert namespace["allocator"].damping == 0.001
    assert "damped-min-torque" in available_allocators()


# --------------------------------------------------------------------------- the commands


def test_bench_energy_and_timing_take_the_example(from_root, tmp_path, trajectory):
    out = tmp_path / "bench"
    specs = [SPEC, f"{SPEC}:damping={DAMPING}", "min-torque"]
    assert main(["-q", "bench", "energy", "--allocators", *specs, "--out", str(out)]) == EXIT_OK
    rows = pd.read_csv(out / "energy.csv", keep_default_na=False).set_index(["allocator", "settings"])
    assert rows.found.all() and set(rows.solver) == {"none"}
    default, tuned = rows.loc[(SPEC, "default")], rows.loc[(SPEC, f"damping={DAMPING}")]
    assert default.power_W == pytest.approx(rows.loc[("min-torque", "default")].power_W, rel=1e-9)
    assert tuned.power_W == pytest.approx(cycle_power(trajectory, damped(DAMPING)), rel=1e-12)
    assert tuned.power_W != pytest.approx(default.power_W, rel=1e-3)  # the damping does something

    assert main(["-q", "bench", "timing", "--allocators", f"{SPEC}:damping={DAMPING}", "--scenarios", "random",
                 "--instants", "5", "--repeats", "1", "--no-baselines", "--out", str(out)]) == EXIT_OK
    timing = pd.read_csv(out / "timing.csv")
    assert sorted(timing.path) == ["batched", "single"] and (timing.allocator == SPEC).all() and timing.found.all()


def test_the_command_finds_modules_in_the_current_folder(tmp_path):
    """As the ``footforce`` script runs (no current folder on sys.path: ``python -I``)."""
    code = ("import sys; from footforce.benchmarks.cli import main; "
            f"sys.exit(main(['-q', 'bench', 'timing', '--allocators', '{SPEC}', '--scenarios', 'random', "
            f"'--instants', '2', '--repeats', '1', '--no-baselines', '--out', {str(tmp_path)!r}]))")
    subprocess.run([sys.executable, "-I", "-c", code], cwd=ROOT, check=True, capture_output=True, text=True)
    assert set(pd.read_csv(tmp_path / "timing.csv").allocator) == {SPEC}


def test_a_bad_spec_is_a_one_line_input_error(from_root, tmp_path, capsys):
    assert main(["-q", "bench", "energy", "--allocators", "examples.my_allocator:Nope",
                 "--out", str(tmp_path)]) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'examples.my_allocator:Nope'" in err and "no attribute 'Nope'" in err
    assert main(["-q", "simulate", "--allocator", "footforce_no_such_module:X", "--cycles", "1",
                 "--out", str(tmp_path)]) == EXIT_INPUT
    assert main(["-q", "simulate", "--allocator", "math:pi", "--out", str(tmp_path)]) == EXIT_INPUT


@pytest.mark.slow
@pytest.mark.sim
def test_simulate_runs_the_example_as_its_registered_twin(from_root, tmp_path):
    """The example allocator in the closed loop gives min-torque's run: the same forces, to
    round-off, over the first 0.2 s (a closed loop amplifies round-off: the distances of the
    walked cycle agree to 3e-4), its INADMISSIBLE steps, min-torque's, getting the same stance
    posture hold (docs/closed-loop.md)."""
    summaries = {}
    for spec in (SPEC, "min-torque"):
        assert main(["-q", "simulate", "--allocator", spec, "--cycles", "1", "--out", str(tmp_path / spec)]) == EXIT_OK
        summaries[spec] = pd.read_csv(tmp_path / spec / "summary.csv").iloc[0]
    mine, reference = summaries[SPEC], summaries["min-torque"]
    assert mine.allocator == SPEC and not mine.fell and not reference.fell
    assert mine.distance_ratio == pytest.approx(reference.distance_ratio, rel=1e-3)
    steps = [pd.read_csv(tmp_path / spec / "steps.csv").iloc[:200] for spec in (SPEC, "min-torque")]
    forces = [c for c in steps[0].columns if c.endswith(("_fx_N", "_fy_N", "_fz_N"))]
    np.testing.assert_allclose(steps[0][forces].to_numpy(), steps[1][forces].to_numpy(), rtol=1e-6, atol=1e-6)


@pytest.mark.slow
def test_a_sweep_runs_the_example_on_dask_workers(from_root, tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text(f'allocators = ["{SPEC}:damping={DAMPING}"]\n[grid]\n"robot.trunk_mass" = [0.297, 0.6]\n')
    assert main(["-q", "sweep", str(grid), "--out", str(tmp_path / "sweep"), "--workers", "2", "--no-plot"]) == EXIT_OK
    rows = pd.read_csv(tmp_path / "sweep" / "sweep.csv", keep_default_na=False)
    assert len(rows) == 2 and (rows.allocator == SPEC).all() and (rows.error == "").all()
    base = dynamics.load_config("paper", warn_unphysical=False)
    for _, row in rows.iterrows():
        walked = dynamics.walk(base.with_overrides({"robot.trunk_mass": row["robot.trunk_mass"]}))
        assert row.power_W == pytest.approx(cycle_power(walked, damped(DAMPING)), rel=1e-12)
