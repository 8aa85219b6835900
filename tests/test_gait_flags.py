"""A named gait on every command that walks: ``bench energy --gaits``, ``reproduce --gait``,
``bench timing --gait`` and a sweep grid's ``gait``. Each command's numbers in the gait are
those of ``load_config(config, gait=NAME)`` computed here directly (the energy rows, the
timing scenario's problems, the sweep's cases); a gait the config lacks is one line and
exit 2 before any robot is built; without the flag nothing changes.

The robot is Go1 on the centroidal plan (``base = "go1"``, ``[plan] method = "centroidal"``),
whose trot (125 samples) every allocator solves; the preset's level trunk solves no trot
instant (docs/planning.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from footforce import dynamics
from footforce.allocation import get_allocator
from footforce.benchmarks.cli import EXIT_INPUT, EXIT_OK, main
from footforce.benchmarks.defaults import MU, Bounds
from footforce.benchmarks.energy_bench import METRIC_COLUMNS, energy_row
from footforce.errors import ConfigError

ALLOCATOR = "min-power"
BOUNDS = Bounds(torque_limit="robot")


@pytest.fixture(scope="module")
def go1c(tmp_path_factory):
    """Go1 on the centroidal plan, a TOML file."""
    path = tmp_path_factory.mktemp("configs") / "go1c.toml"
    path.write_text('base = "go1"\n[plan]\nmethod = "centroidal"\n')
    return str(path)


@pytest.fixture(scope="module")
def trot(go1c):
    """Its trot, walked directly."""
    return dynamics.walk(dynamics.load_config(go1c, gait="trot"))


@pytest.fixture
def no_robot_built(monkeypatch):
    """Any load_config (the step that builds a robot) fails the test: what must be refused
    before any work."""
    def refuse(*args, **kwargs):
        raise AssertionError(f"load_config{args} called before the gait was checked")

    monkeypatch.setattr(dynamics, "load_config", refuse)


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


# --------------------------------------------------------------------------- bench energy


def test_bench_energy_gaits_rows_are_the_gaits_walks(go1c, trot, tmp_path):
    out = tmp_path / "bench"
    argv = ["-q", "bench", "energy", "--configs", go1c, "--gaits", "trot", "--allocators", ALLOCATOR,
            "--torque-limit", "robot", "--out", str(out)]
    assert main(argv) == EXIT_OK
    table = pd.read_csv(out / "energy.csv")
    assert table.config.tolist() == [f"{go1c}/trot"]  # LABEL/GAIT, as Config.name is go1c/trot
    direct = energy_row(trot, get_allocator(ALLOCATOR), MU, BOUNDS)
    assert direct["found"] and table.found.item()
    for column in METRIC_COLUMNS:
        assert table[column].item() == pytest.approx(direct[column], rel=1e-12, abs=0.0, nan_ok=True), column
    assert direct["peak_normal_force_N"] > 0.5 * trot.config.robot.total_mass * 9.81  # two feet carry it: a trot

    before = (out / "energy.csv").read_bytes()
    assert main(argv) == EXIT_OK  # resumed: the row is found, nothing recomputed or rewritten
    assert (out / "energy.csv").read_bytes() == before


def test_bench_energy_without_gaits_is_unchanged_and_default_is_the_config_as_it_loads(tmp_path):
    from footforce.benchmarks.energy_bench import run_energy

    plain = run_energy(["go1"], ["min-force"], out=None, progress=False, bounds=BOUNDS)
    both = run_energy(["go1"], ["min-force"], out=None, progress=False, bounds=BOUNDS, gaits=["default", "trot"])
    assert plain.config.tolist() == ["go1"] and both.config.tolist() == ["go1", "go1/trot"]
    direct = energy_row(dynamics.walk(dynamics.load_config("go1")), get_allocator("min-force"), MU, BOUNDS)
    assert plain.power_W.item() == direct["power_W"] == both.power_W.iloc[0]
    assert math.isnan(both.power_W.iloc[1])  # the preset's level trunk: no trot instant solved


def test_bench_energy_unknown_gait_is_one_line_before_any_work(tmp_path, capsys, no_robot_built):
    out = tmp_path / "bench"
    argv = ["bench", "energy", "--configs", "go1", "paper", "--gaits", "trot", "--out", str(out)]
    assert main(argv) == EXIT_INPUT
    err = one_line_error(capsys)
    assert "'paper'" in err and "'trot'" in err and "['default']" in err, err
    assert not out.exists()


def test_run_energy_refuses_a_loaded_config_with_gaits():
    from footforce.benchmarks.energy_bench import run_energy

    with pytest.raises(ConfigError, match="preset name or TOML path"):
        run_energy([dynamics.load_config("go1")], ["min-force"], out=None, progress=False, gaits=["trot"])


# --------------------------------------------------------------------------- reproduce


def test_reproduce_gait_is_the_gaits_walk(go1c, trot, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--config", go1c, "--gait", "trot", "--torque-limit", "robot", "--out", str(out)]) == EXIT_OK
    assert "(go1c/trot, mu = 0.6" in capsys.readouterr().out
    comparison = pd.read_csv(out / "comparison.csv").set_index("allocator")
    for name in ("min-force", "min-power"):
        direct = energy_row(trot, get_allocator(name), MU, BOUNDS)
        assert comparison.loc[name, "power_W"] == pytest.approx(direct["power_W"], rel=1e-12), name
    forces = pd.read_csv(out / "forces.csv")
    assert forces.t_s.nunique() == len(trot.t)  # the trot's 125 samples, not the wave walk's 500


def test_reproduce_without_gait_walks_the_config_as_it_loads(monkeypatch, tmp_path):
    from footforce.benchmarks import reproduce as module

    walked = []
    monkeypatch.setattr(module.dynamics, "walk", lambda config: walked.append(config) or _stop())
    with pytest.raises(_Stop):
        module.reproduce("go1", out=None, progress=False)
    assert walked[0].name == "go1" and walked[0].values == dynamics.load_config("go1").values


def test_reproduce_unknown_gait_is_one_line_before_any_work(tmp_path, capsys, no_robot_built):
    out = tmp_path / "rep"
    assert main(["reproduce", "--config", "paper", "--gait", "trot", "--out", str(out)]) == EXIT_INPUT
    err = one_line_error(capsys)
    assert "'paper'" in err and "'trot'" in err and "['default']" in err, err
    assert not out.exists()


class _Stop(Exception):
    pass


def _stop():
    raise _Stop


# --------------------------------------------------------------------------- bench timing


def test_bench_timing_gait_applies_to_the_config_scenarios(go1c, trot, tmp_path):
    from footforce.benchmarks.timing import make_scenario

    out = tmp_path / "bench"
    assert main(["-q", "bench", "timing", "--scenarios", go1c, "random", "--gait", "trot", "--allocators", "min-force",
                 "--paths", "single", "--no-baselines", "--instants", "6", "--repeats", "1", "--out", str(out)]) == EXIT_OK
    table = pd.read_csv(out / "timing.csv").set_index("scenario")
    assert sorted(table.index) == sorted([f"{go1c}/trot", "random"])  # random keeps its own (the paper's postures)
    row = table.loc[f"{go1c}/trot"]
    problems = make_scenario(go1c, 6, mu=MU, trajectory=trot).problems
    allocator = get_allocator("min-force")
    answers = [allocator.allocate(p) for p in problems]
    assert row.n_problems == len(problems) and row.stance_feet == max(p.n_feet for p in problems) == 2
    assert row.max_friction_violation_N == pytest.approx(max(a.friction_violation(cone="pyramid") for a in answers),
                                                         rel=1e-9)
    assert row.max_wrench_residual == pytest.approx(max(a.wrench_residual() for a in answers), rel=1e-6, abs=1e-9)


def test_bench_timing_without_gait_keeps_the_scenario_names(tmp_path):
    from footforce.benchmarks.timing import run_timing, scenario_label

    table = run_timing(["min-force"], out=None, scenarios=["go1"], instants=4, repeats=1, baselines=False,
                       paths=["single"], progress=False)
    assert table.scenario.tolist() == ["go1"] and table.stance_feet.item() >= 3  # the wave walk
    assert scenario_label("go1") == "go1" and scenario_label("random", "trot") == "random"
    assert scenario_label("mpc:go1", "trot") == "mpc:go1" and scenario_label("go1", "trot") == "go1/trot"


def test_bench_timing_unknown_gait_is_one_line_before_any_work(tmp_path, capsys, no_robot_built):
    out = tmp_path / "bench"
    assert main(["bench", "timing", "--scenarios", "go1", "paper", "--gait", "trot", "--out", str(out)]) == EXIT_INPUT
    err = one_line_error(capsys)
    assert "'paper'" in err and "'trot'" in err, err
    assert not out.exists()


# --------------------------------------------------------------------------- sweep


def test_sweep_grid_gait_cases_are_the_gaits_configs(go1c, trot, tmp_path):
    from footforce.benchmarks.sweep import load_grid, run_case

    grid_file = tmp_path / "trot.toml"
    grid_file.write_text(f'config = ["{go1c}", "go1"]\ngait = ["trot", "default"]\nallocators = ["{ALLOCATOR}"]\n')
    grid = load_grid(grid_file)
    labels = [case.label for case in grid.cases]
    assert labels == [f"{go1c}/trot", go1c, "go1/trot", "go1"]
    case = grid.cases[0]
    assert case.config.name == "go1c/trot" and case.config.values == trot.config.values
    assert grid.cases[3].config.values == dynamics.load_config("go1").values  # default: as it loads
    row = run_case(case.config, case.mu, grid.entries)[0]
    direct = energy_row(trot, get_allocator(ALLOCATOR), 0.6)
    np.testing.assert_allclose([row[c] for c in METRIC_COLUMNS], [direct[c] for c in METRIC_COLUMNS], rtol=1e-12)
    assert grid.key_values(case)["config"] == f"{go1c}/trot"


def test_sweep_grid_without_gait_is_unchanged(tmp_path):
    from footforce.benchmarks.sweep import load_grid

    grid_file = tmp_path / "plain.toml"
    grid_file.write_text('config = ["go1", "solo12"]\nallocators = ["min-force"]\n')
    grid = load_grid(grid_file)
    assert grid.gaits == () and [c.label for c in grid.cases] == ["go1", "solo12"]
    assert grid.cases[0].config.name == "go1" and grid.cases[0].config.values == dynamics.load_config("go1").values


@pytest.mark.parametrize("text, words", [
    ('config = ["go1", "paper"]\ngait = "trot"\n', ["'paper'", "'trot'", "['default']", "grid 'bad'"]),
    ('config = ["go1", "a1"]\ngait = 3\n', ["gait in grid 'bad'", "3"]),
    ('config = ["go1", "a1"]\ngait = ["trot", "trot"]\n', ["gait in grid 'bad'", "different"]),
])
def test_sweep_bad_gait_is_one_line_before_any_work(tmp_path, capsys, no_robot_built, text, words):
    grid_file = tmp_path / "bad.toml"
    grid_file.write_text(text)
    out = tmp_path / "out"
    assert main(["sweep", str(grid_file), "--out", str(out), "--workers", "1"]) == EXIT_INPUT
    err = one_line_error(capsys)
    assert all(word in err for word in words), err
    assert not out.exists()


@pytest.mark.slow
def test_sweep_command_with_a_grid_gait_writes_the_gaits_rows(go1c, trot, tmp_path):
    grid_file = tmp_path / "trot.toml"
    grid_file.write_text(f'config = "{go1c}"\ngait = "trot"\nallocators = ["{ALLOCATOR}"]\n[grid]\nmu = [0.6]\n')
    out = tmp_path / "out"
    assert main(["-q", "sweep", str(grid_file), "--out", str(out), "--workers", "1", "--no-plot"]) == EXIT_OK
    table = pd.read_csv(out / "sweep.csv")
    assert table.config.tolist() == [f"{go1c}/trot"]
    direct = energy_row(trot, get_allocator(ALLOCATOR), 0.6)
    assert table.power_W.item() == pytest.approx(direct["power_W"], rel=1e-12)


# --------------------------------------------------------------------------- docs/planning.md, "Energy on the plans"

PLANNING = Path(__file__).resolve().parents[1] / "docs" / "planning.md"
ENERGY_ON_PLANS = ("footforce bench energy --configs go1_centroidal.toml a1_centroidal.toml solo12_centroidal.toml "
                   "anymal_c-urdf.toml --gaits wave trot --allocators min-force min-torque min-power qp-force qp-power "
                   "qp-joule min-abs-power --torque-limit robot")
ON_PLANS_COLUMNS = ["min-force", "min-torque", "min-power", "qp-force", "qp-power", "qp-joule", "min-abs-power"]


def energy_on_plans() -> tuple[str, dict[tuple[str, str], list[str]]]:
    """The section's text and its table's rows by (robot, gait)."""
    text = PLANNING.read_text(encoding="utf-8").split("\n## Energy on the plans\n", 1)[1]
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if line.startswith("| ") and cells[1] in ("trot", "wave"):
            rows[cells[0], cells[1]] = cells
    return text, rows


def on_plans_cells(rows: pd.DataFrame) -> list[str]:
    """One robot and gait's rows of energy.csv (by allocator) as the table prints them:
    four significant digits, in brackets how far a closed form is above the bound, A3 / A1
    to four decimals, A3's OPTIMAL share, the largest joint torque of A3 and qp-power."""
    def number(v):
        return "—" if math.isnan(v) else f"{v:.4g}"

    bound = rows.loc["min-abs-power", "power_W"]
    cells = []
    for name in ON_PLANS_COLUMNS:
        power = rows.loc[name, "power_W"]
        above = 100 * (power / bound - 1)
        closed_form = name.startswith("min-") and name != "min-abs-power" and not math.isnan(above)
        cells.append(number(power) + (f" ({above:+.2g} %)" if abs(above) < 100 else f" ({above:+.0f} %)")
                     * closed_form)
    peak = rows[["peak_torque_j1_Nm", "peak_torque_j2_Nm", "peak_torque_j3_Nm"]].max(axis=1)
    return cells + [f"{rows.loc['min-power', 'power_W'] / rows.loc['min-force', 'power_W']:.4f}",
                    f"{100 * rows.loc['min-power', 'ok_share']:.0f} %",
                    f"{number(peak['min-power'])} / {number(peak['qp-power'])}"]


def test_energy_on_plans_names_its_command_and_files():
    text, rows = energy_on_plans()
    assert ENERGY_ON_PLANS in text
    assert 'base = "go1"\n[plan]\nmethod = "centroidal"\n' in text
    assert '[robot]\nurdf = "anymal_c_simple_description/anymal"\nfeet = ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]\n' in text
    assert sorted(rows) == sorted((r, g) for r in ("go1", "a1", "solo12", "anymal_c") for g in ("trot", "wave"))


@pytest.mark.slow
def test_energy_on_plans_go1_rows_come_back(tmp_path, monkeypatch):
    """Go1's two rows of the table, from the command's own arguments on its file alone."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "go1_centroidal.toml").write_text('base = "go1"\n[plan]\nmethod = "centroidal"\n')
    args = ENERGY_ON_PLANS.split()[1:]
    configs = args.index("--configs")
    args[configs + 1:args.index("--gaits")] = ["go1_centroidal.toml"]
    assert main(["-q", *args, "--out", "out"]) == EXIT_OK
    table = pd.read_csv(tmp_path / "out" / "energy.csv")
    _, shown = energy_on_plans()
    for gait in ("trot", "wave"):
        rows = table[table.config == f"go1_centroidal.toml/{gait}"].set_index("allocator")
        assert on_plans_cells(rows) == shown["go1", gait][2:], gait
