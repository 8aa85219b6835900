"""Every table of numbers in README.md and docs/ comes back from the command named beside it.

- Each markdown table of these pages is listed here: a table of measured numbers with the
  command (or script) that prints them, which must be written in the lines above it; a
  table that measures time on the machine that ran it (docs/performance.md, README's
  speed table) with its command too, and exempt from the digit checks; the rest are
  tables of inputs, names or columns (no command makes them).
- The slow tests rerun a cheap slice of the measured tables -- the whole command where it
  takes seconds, one row of it (the same command, fewer runs) where the whole takes
  many minutes -- and compare to the digits shown: they say the docs come back from the
  code, not that the code is right (other tests check it against references). The MPC
  table (docs/closed-loop.md) has no slice here: a row is minutes of MPC; its commands are
  checked to be written above it.

docs/allocation.md, docs/mpc.md, docs/controllers.md and docs/planning.md are checked by
their own authors' tests.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ["README.md", "docs/closed-loop.md", "docs/conventions.md", "docs/custom-allocator.md", "docs/index.md",
         "docs/paper-preset.md", "docs/performance.md", "docs/reports.md"]

ENERGY_COMMAND = "footforce bench energy --configs paper go1 a1 solo12 --torque-limit robot"
CLOSED_LOOP_COMMAND = ("footforce bench closed-loop --configs go1 a1 solo12 anymal_c.toml --gaits trot wave "
                       "--allocators min-force qp-force qp-torque qp-power qp-joule --cycles 3")
PUSH_TROT_COMMAND = ("footforce bench closed-loop --configs go1 a1 solo12 --gaits trot --allocators qp-force "
                     "--push 0 20 40 60 80 120 160 --cycles 6")
PUSH_WAVE_COMMAND = ("footforce bench closed-loop --configs go1 a1 solo12 --gaits wave --allocators qp-force "
                     "--push 0 2 5 10 20 40 60 80 120 --cycles 3")
PAPER_COMMANDS = ["footforce bench closed-loop --configs paper --allocators min-force min-torque min-power qp-force "
                  "qp-torque qp-power qp-joule --cycles 3",
                  "footforce bench closed-loop --configs paper --allocators min-torque qp-torque --mu 0.3 --cycles 3"]
MPC_COMMAND = ("footforce bench closed-loop --configs go1 a1 solo12 --gaits trot wave --controllers trunk mpc "
               "--allocators qp-force qp-joule --cycles 3 --out out/bench-mpc")
MPC_TIMING_COMMAND = ("OPENBLAS_NUM_THREADS=1 footforce bench timing --scenarios go1 mpc:go1 a1 mpc:a1 solo12 mpc:solo12 "
                      "--allocators qp-force qp-joule --solvers daqp --paths single --instants 200 --no-baselines "
                      "--out out/bench-mpc-timing")
SWITCH_COMMAND = "footforce simulate --config CONFIG --gait wave --allocator qp-force [--load-ramp 0.2] [--sway 0.5]"

#: (page, the table's header row's first cells) -> the commands that make its numbers,
#: each written in the lines above the table
MEASURED = {
    ("README.md", "| robot | A1 `min-force` |"): [ENERGY_COMMAND],
    ("docs/closed-loop.md", "| robot | gait | allocator | distance |"): [CLOSED_LOOP_COMMAND],
    ("docs/closed-loop.md", "| robot | trot (6 cycles) |"): [PUSH_TROT_COMMAND, PUSH_WAVE_COMMAND],
    ("docs/closed-loop.md", "| robot | neither |"): [SWITCH_COMMAND],
    ("docs/closed-loop.md", "| allocator | mu | distance |"): PAPER_COMMANDS,
    ("docs/closed-loop.md", "| robot | gait | controller | distance |"): [MPC_COMMAND],
}
#: tables of times on the machine that ran them: -> the commands or scripts named above them
TIMED = {
    ("docs/closed-loop.md", "| scenario | allocator | calls |"): [MPC_TIMING_COMMAND],
    ("README.md", "| call | time |"): ["python tests/bench_allocation.py", "footforce bench timing"],
    ("docs/performance.md", "| target | measured |"): ["footforce bench timing"],
    ("docs/performance.md", "| run (alternately, medians) |"): ["python tests/bench_reproduce.py"],
    ("docs/performance.md", "| part | before (4cdbd23) |"): ["python -m cProfile -s cumtime -m footforce.benchmarks.cli reproduce"],
    ("docs/performance.md", "| spec | numpy alone |"): ["python tests/bench_startup.py"],
    ("docs/performance.md", "| allocate() | time [us] |"): ["python tests/bench_allocation.py"],
    ("docs/performance.md", "| objective | qoco / clarabel, in the cone |"): ["python tests/bench_allocation.py"],
    ("docs/performance.md", "| walk | qp-force |"): ["python tests/bench_allocation.py", "footforce bench timing"],
    ("docs/performance.md", "| cases | workers |"): ["python tests/bench_scaling.py"],
    ("docs/performance.md", "| dt [ms] | samples per cycle |"): ["python tests/bench_scaling.py"],
}
#: tables of inputs, names and columns: no command makes them (the paper preset's
#: values are checked against the preset below)
NOT_MEASURED = {
    ("README.md", "| command | what it does |"), ("README.md", "| package (folder) |"),
    ("README.md", "| allocator | minimises |"), ("docs/conventions.md", "| index | name |"),
    ("docs/custom-allocator.md", "| spec | means |"), ("docs/index.md", "| page | what it holds |"),
    ("docs/paper-preset.md", "| key | value | source in the paper |"), ("docs/paper-preset.md", "| key | value | kind |"),
    ("docs/paper-preset.md", "| key | type | unit | meaning |"), ("docs/reports.md", "| column | dtype | unit | meaning |"),
}
#: how far above a table its command may be written [lines]
NEAR = 30


def tables(page: str) -> list[tuple[int, str, list[str]]]:
    """(line index, header row, body rows) of each markdown table of ``page`` outside code fences."""
    lines = (ROOT / page).read_text(encoding="utf-8").splitlines()
    found, fenced, k = [], False, 0
    while k < len(lines):
        if lines[k].startswith("```"):
            fenced = not fenced
        elif not fenced and lines[k].startswith("|") and k + 1 < len(lines) and re.match(r"^\|[-| :]+\|$", lines[k + 1]):
            end = k + 2
            while end < len(lines) and lines[end].startswith("|"):
                end += 1
            found.append((k, lines[k], lines[k + 2:end]))
            k = end
            continue
        k += 1
    return found


def kind_of(page: str, header: str):
    """The registry entry whose header prefix ``header`` starts with."""
    for registry in (MEASURED, TIMED):
        for (p, prefix), commands in registry.items():
            if p == page and header.startswith(prefix):
                return registry, commands
    if any(p == page and header.startswith(prefix) for p, prefix in NOT_MEASURED):
        return NOT_MEASURED, []
    return None, []


@pytest.mark.parametrize("page", PAGES)
def test_every_table_of_numbers_names_its_command(page):
    lines = (ROOT / page).read_text(encoding="utf-8").splitlines()
    problems = []
    for k, header, _ in tables(page):
        registry, commands = kind_of(page, header)
        if registry is None:
            problems.append(f"{page}:{k + 1}: a table this test does not know: {header[:80]}")
            continue
        above = " ".join(" ".join(lines[max(0, k - NEAR):k]).replace("\\", " ").split())
        problems += [f"{page}:{k + 1}: {command!r} is not written above the table" for command in commands
                     if " ".join(command.split()) not in above]
    assert not problems, "\n".join(problems)


def test_the_registry_has_no_stale_entry():
    headers = {(page, header) for page in PAGES for _, header, _ in tables(page)}
    for page, prefix in [*MEASURED, *TIMED, *NOT_MEASURED]:
        assert any(p == page and h.startswith(prefix) for p, h in headers), f"no table {prefix!r} in {page}"


def test_the_timed_pages_say_they_are_timed_here():
    text = " ".join((ROOT / "docs" / "performance.md").read_text(encoding="utf-8").split())
    assert "measured on the development machine" in text and "exempt from the digit check" in text


# --------------------------------------------------------------------------- the digits


def as_shown(value: float, text: str) -> str:
    """``value`` written as ``text`` writes its number: as many decimals, or as many
    significant digits in e-notation."""
    text = text.strip().rstrip("%").strip()
    if "e" in text:
        mantissa = text.split("e")[0]
        return f"{value:.{len(mantissa.replace('.', '').lstrip('-'))}g}"
    decimals = len(text.split(".")[1]) if "." in text else 0
    return f"{value:.{decimals}f}"


def cells(row: str) -> list[str]:
    return [c.strip() for c in row.strip().strip("|").split("|")]


def table(page: str, prefix: str, key: int = 1) -> dict[str, list[str]]:
    """The body of the table of ``page`` whose header starts with ``prefix``: each row's
    cells, by its first ``key`` cells joined with ' / '."""
    (_, _, body), = [t for t in tables(page) if t[1].startswith(prefix)]
    return {" / ".join(cells(r)[:key]): cells(r) for r in body}


def test_as_shown():
    assert as_shown(0.07319, "0.0732") == "0.0732"
    assert as_shown(20732.4, "2.073e+04") == "2.073e+04"
    assert as_shown(1.0111, "101.1%") != "101.1"  # the caller scales shares


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::footforce.dynamics.leg.PhysicalConsistencyWarning")  # the paper's link 3
def test_the_quick_start_block_is_what_reproduce_prints():
    from footforce.benchmarks.reproduce import reproduce

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"^```\n(Average mechanical power over one cycle.*?)^```", readme, flags=re.M | re.S).group(1)
    printed = reproduce("paper", progress=False).summary().splitlines()
    assert block.splitlines() == printed[:len(block.splitlines())]


@pytest.mark.slow
def test_the_real_robots_table_is_what_bench_energy_prints():
    from footforce.benchmarks.defaults import Bounds
    from footforce.benchmarks.energy_bench import run_energy

    columns = ["min-force", "min-torque", "min-power", "qp-power", "min-joule", "min-abs-power"]
    rows = run_energy(["paper", "go1", "a1", "solo12"], columns, out=None, progress=False,
                      bounds=Bounds(torque_limit="robot"))
    power = rows.pivot(index="config", columns="allocator", values="power_W")
    shown = {r[0].split(" (")[0]: r for r in table("README.md", "| robot | A1 `min-force` |").values()}
    assert sorted(shown) == ["a1", "go1", "paper", "solo12"]
    for robot, row in shown.items():
        bound = power.loc[robot, "min-abs-power"]
        for allocator, cell in zip(columns, row[1:7]):
            number, _, above = cell.partition(" (")
            assert as_shown(power.loc[robot, allocator], number) == number, (robot, allocator, cell)
            if above:  # "(+4.7 %)": above the bound
                text = above.rstrip(")").replace(" %", "").lstrip("+")
                assert as_shown(100 * (power.loc[robot, allocator] / bound - 1), text) == text, (robot, allocator, cell)
        ratio = power.loc[robot, "min-power"] / power.loc[robot, "min-force"]
        assert as_shown(ratio, row[7]) == row[7], (robot, "A3 / A1", row[7])


def closed_loop_rows(tmp_path, configs, gait, cycles, pushes=("0",), allocators=("qp-force",)):
    """``footforce bench closed-loop`` on the given slice, its closed_loop.csv."""
    import pandas as pd

    from footforce.benchmarks.cli import main

    assert main(["-q", "bench", "closed-loop", "--configs", *configs, "--gaits", gait, "--allocators", *allocators,
                 "--push", *pushes, "--cycles", str(cycles), "--out", str(tmp_path)]) == 0
    return pd.read_csv(tmp_path / "closed_loop.csv")


@pytest.mark.slow
@pytest.mark.sim
def test_a_row_of_the_closed_loop_table_comes_back(tmp_path):
    r = closed_loop_rows(tmp_path, ["go1"], "trot", 3).iloc[0]
    row = table("docs/closed-loop.md", "| robot | gait | allocator | distance |", key=3)["go1 / trot / qp-force"]
    computed = [f"{r.distance_ratio:.1%}", f"{1e3 * r.slip_total_m:.1f} / {1e3 * r.slip_max_per_stance_m:.1f}",
                f"{r.roll_max_deg:.2f} / {r.pitch_max_deg:.2f}", f"{r.alloc_not_optimal} / {r.alloc_fallbacks}",
                f"{r.torque_limit_hits}", as_shown(r.energy_joule_J, row[8]), f"{r.cost_of_transport:.3f}"]
    assert computed == row[3:]


@pytest.mark.slow
@pytest.mark.sim
def test_the_paper_robots_min_force_row_comes_back(tmp_path):
    """The closed form on the paper robot's wave walk (it walks on the stance posture hold)."""
    r = closed_loop_rows(tmp_path, ["paper"], "default", 3, allocators=("min-force",)).iloc[0]
    row = table("docs/closed-loop.md", "| allocator | mu | distance |", key=2)["min-force / 0.6"]
    computed = [f"{r.distance_ratio:.1%}", f"{1e3 * r.slip_total_m:.1f} / {1e3 * r.slip_max_per_stance_m:.1f}",
                f"{r.roll_max_deg:.2f} / {r.pitch_max_deg:.2f}", f"{r.alloc_not_optimal} / {r.alloc_fallbacks}",
                f"{r.energy_joule_J:.4g}", f"{r.cost_of_transport:.3g}"]
    assert computed == row[2:]


@pytest.mark.slow
@pytest.mark.sim
def test_the_go1_trot_of_the_push_table_comes_back(tmp_path):
    rows = closed_loop_rows(tmp_path, ["go1"], "trot", 6, pushes=("120", "160")).set_index("push_N")
    cell = table("docs/closed-loop.md", "| robot | trot (6 cycles) |")["go1 (13 kg)"]
    kept, fell = rows.loc[120.0], rows.loc[160.0]
    assert not kept.fell and kept.distance_ratio >= 0.9 and fell.fell
    assert cell[1] == f"120 N ({100 * kept.distance_ratio:.1f} %), fell at 160 N"


@pytest.mark.slow
@pytest.mark.sim
def test_a_cell_of_the_contact_switch_table_comes_back(tmp_path):
    import pandas as pd

    from footforce.benchmarks.cli import main

    assert main(["-q", "simulate", "--config", "go1", "--gait", "wave", "--allocator", "qp-force", "--load-ramp", "0.2",
                 "--out", str(tmp_path)]) == 0
    s = pd.read_csv(tmp_path / "summary.csv").iloc[0]
    cell = table("docs/closed-loop.md", "| robot | neither |")["go1"][2]
    assert cell == f"{int(s.alloc_fallbacks)}, {1e3 * s.slip_total_m:.1f} mm"


@pytest.mark.filterwarnings("ignore::footforce.dynamics.leg.PhysicalConsistencyWarning")  # the paper's link 3
def test_the_paper_presets_tables_are_the_preset():
    from footforce import dynamics

    config = dynamics.load_config("paper")
    v, robot = config.values, config.robot
    rows = {c[0]: c[1] for c in table("docs/paper-preset.md", "| key | value | source in the paper |").values()}
    assert rows["`robot.link_lengths` a1, a2, a3"] == ", ".join(f"{x:.3f}" for x in v["robot.link_lengths"]) + " m"
    assert rows["`robot.link_masses`"] == ", ".join(f"{x:.3f}" for x in v["robot.link_masses"]) + " kg"
    assert rows["`gait.duty_factor` β"] == f"{v['gait.duty_factor']:g}"
    assert rows["`gait.cycle_time` T"] == f"{v['gait.cycle_time']:g} s"
    assert rows["`gait.body_height` h"] == f"{v['gait.body_height']:g} m"
    assert rows["`gait.body_speed` v"] == f"{v['gait.body_speed']:g} m/s"
    chosen = {c[0]: c[1] for c in table("docs/paper-preset.md", "| key | value | kind |").values()}
    assert chosen["`robot.trunk_mass`"] == (
        f"{v['robot.trunk_mass']:g} kg (with four {robot.leg.mass:.3f} kg legs, m = {robot.total_mass:.3f} kg "
        f"and m g = {robot.total_mass * config.wrench.gravity:.3f} N)")
    assert chosen["`robot.hip_spacing` Lx, Ly"] == ", ".join(f"{x:g}" for x in v["robot.hip_spacing"]) + " m"
    assert chosen["`gait.foot_lateral_offset` R0"] == f"{v['gait.foot_lateral_offset']:g} m"
    assert chosen["`gait.step_height` hs"] == f"{v['gait.step_height']:g} m"
    assert chosen["`gait.dt`"].startswith(f"{v['gait.dt']:g} s ({round(v['gait.cycle_time'] / v['gait.dt'])} samples")


@pytest.mark.slow
def test_the_fragility_numbers_are_what_the_shipped_sweep_prints(tmp_path):
    from footforce.benchmarks.sweep import power_ratio, run_sweep

    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    claim = re.search(r"`footforce sweep approach3_fragility`: .*? A3 beats A1 in (\d+) of (\d+) cases "
                      r"\(A3/A1 from ([\d.]+) to ([\d.]+)\)", readme)
    assert claim, "README's fragility sentence moved"
    ratio = power_ratio(run_sweep("approach3_fragility", tmp_path, workers=2, progress=False, plot=False).table)
    assert [str(int((ratio < 1).sum())), str(len(ratio)), as_shown(ratio.min(), claim.group(3)),
            as_shown(ratio.max(), claim.group(4))] == list(claim.groups())
