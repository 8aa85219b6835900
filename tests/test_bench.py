"""bench energy / bench timing: documented columns and dtypes, failures as rows, resume."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.linalg import block_diag

from footforce.benchmarks.energy_bench import ENERGY, METRIC_COLUMNS, run_energy
from footforce.benchmarks.cli import EXIT_INPUT, main
from footforce.benchmarks.defaults import Bounds
from footforce.benchmarks.energy import energy_report
from footforce.benchmarks.reports import read_report
from footforce.benchmarks.timing import TIMING, run_timing, target_lines
from footforce.errors import ProblemError


def _check_schema(path, schema):
    raw = pd.read_csv(path)
    assert list(raw.columns) == list(schema.columns)
    table = read_report(path, schema)  # conforms: raises if a column cannot take its dtype
    assert {c: str(t) for c, t in table.dtypes.items()} == schema.columns
    keys = list(schema.keys)
    assert not table.duplicated(keys).any()
    assert table[keys].equals(table[keys].sort_values(keys).reset_index(drop=True))
    return table


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_energy_metric_columns_follow_energy_report():
    from footforce import dynamics
    from footforce.benchmarks.problems import allocate_trajectory

    trajectory = dynamics.walk(dynamics.load_config("paper"))
    row = energy_report(trajectory, allocate_trajectory(trajectory, "min-force").forces, mu=0.6).as_row()
    assert set(row) == set(METRIC_COLUMNS)


def test_energy_report_rows_failures_and_rerun(tmp_path):
    unreachable = tmp_path / "tall.toml"
    unreachable.write_text('base = "paper"\n[gait]\nbody_height = 0.5\n')
    configs = ["paper", str(unreachable)]
    run_energy(configs, ["min-force", "qp-force"], [0.6], ["daqp"], tmp_path, progress=False)
    table = _check_schema(tmp_path / "energy.csv", ENERGY)
    assert len(table) == 4
    paper = table[table.config == "paper"].set_index("allocator")
    assert paper.found.all() and (paper.ok_share == 1.0).all()
    assert paper.loc["min-force", "power_W"] == pytest.approx(0.0731, rel=0.02)
    assert paper.loc["min-force", "solver"] == "none" and paper.loc["qp-force", "solver"] == "daqp"
    tall = table[table.config == str(unreachable)]
    assert (~tall.found).all() and tall.power_W.isna().all()
    assert tall.error.str.contains("body_height").all()

    # resume: an existing row is kept as is; --rerun recomputes it
    edited = table.copy()
    edited.loc[edited.config == "paper", "power_W"] = -1.0
    edited.to_csv(tmp_path / "energy.csv", index=False)
    kept = run_energy(["paper"], ["min-force"], [0.6], None, tmp_path, progress=False)
    assert len(kept) == 1 and kept.power_W.item() == -1.0 and kept.cached.item()  # this call's row only
    assert len(read_report(tmp_path / "energy.csv", ENERGY)) == 4  # the report keeps the others
    redone = run_energy(["paper"], ["min-force"], [0.6], None, tmp_path, rerun=True, progress=False)
    assert len(redone) == 1 and not redone.cached.item()
    assert redone.power_W.item() == pytest.approx(0.0731, rel=0.02)


def test_timing_report_with_baselines_and_forced_failure(tmp_path):
    returned = run_timing(["min-force", "qp-force"], ["daqp"], tmp_path, scenarios=["random", "infeasible"], instants=8,
                          repeats=1, progress=False)
    table = _check_schema(tmp_path / "timing.csv", TIMING)
    assert len(returned) == len(table) and not returned.cached.any()
    rows = {(r.scenario, r.allocator, r.path): r for r in table.itertuples()}
    expected = {(s, a, p) for s in ("random", "infeasible") for a, p in
                [("min-force", "single"), ("min-force", "batched"), ("qp-force", "single"), ("qp-force", "batched"),
                 ("raw-daqp", "single"), ("cvxpy-clarabel", "single")]}
    assert set(rows) == expected
    for key in [k for k in expected if k[0] == "random"]:
        r = rows[key]
        assert r.found and r.found_share == 1.0 and r.n_problems == 8 and r.stance_feet == 4
        assert 0 < r.runtime_median_us <= r.runtime_p95_us
        assert r.max_wrench_residual < 1e-6 and r.max_friction_violation_N < 1e-6
    # each ratio is the row's median over its scenario's baseline median, in the same run
    for (scenario, _, _), r in rows.items():
        for column, baseline in (("median_vs_raw_daqp", "raw-daqp"), ("median_vs_cvxpy", "cvxpy-clarabel")):
            base = rows[(scenario, baseline, "single")].runtime_median_us
            assert getattr(r, column) == pytest.approx(r.runtime_median_us / base, rel=1e-12)
    assert rows[("random", "raw-daqp", "single")].median_vs_raw_daqp == 1.0
    assert rows[("random", "qp-force", "single")].median_vs_cvxpy < 1.0  # cvxpy is slower
    lines = target_lines(table)  # qp-force on daqp, single and batched, in both scenarios
    assert len(lines) == 4 and sum(line.endswith("only 0% of the problems solved)") for line in lines) == 2
    # each row's own reference, timed alternately with it: the same QP on raw daqp, one by one for batches
    for (scenario, allocator, path), r in rows.items():
        reference = {("qp-force", "single"): "raw-daqp-same-qp", ("qp-force", "batched"): "path=single",
                     ("min-force", "batched"): "path=single"}.get((allocator, path), "")
        assert r.reference == reference, (scenario, allocator, path)
        if reference:
            assert r.reference_median_us > 0
            assert r.median_vs_reference == pytest.approx(r.runtime_median_us / r.reference_median_us, rel=1e-12)
        else:
            assert math.isnan(r.reference_median_us) and math.isnan(r.median_vs_reference)
    # the forced failure: friction cannot hold a horizontal force of 2 mu fz
    for allocator in ("qp-force", "raw-daqp", "cvxpy-clarabel"):
        r = rows[("infeasible", allocator, "single")]
        assert not r.found and r.found_share == 0.0 and "infeasible" in r.error
        assert math.isnan(r.max_wrench_residual)
    closed = rows[("infeasible", "min-force", "single")]  # ignores friction: solves, violates
    assert closed.found and closed.max_cone_violation_N > 1.0


def test_cli_bench_timing_and_bad_allocator(tmp_path, capsys):
    assert main(["--quiet", "bench", "timing", "--allocators", "min-power", "--scenarios", "paper",
                 "--instants", "5", "--repeats", "1", "--no-baselines", "--out", str(tmp_path)]) == 0
    assert len(read_report(tmp_path / "timing.csv", TIMING)) == 2  # single + batched
    assert main(["--quiet", "bench", "timing", "--allocators", "min-torque", "--scenarios", "random", "--paths", "single",
                 "--instants", "5", "--repeats", "1", "--no-baselines", "--out", str(tmp_path)]) == 0
    table = read_report(tmp_path / "timing.csv", TIMING)
    assert list(table[table.allocator == "min-torque"].path) == ["single"]
    with pytest.raises(ProblemError, match="sideways"):
        run_timing(["min-force"], paths=["sideways"], out=None, progress=False)
    assert main(["--quiet", "bench", "energy", "--allocators", "qp-forse", "--out", str(tmp_path)]) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "qp-forse" in err and "Traceback" not in err


def _pyramid_qp_by_hand(problem):
    """``qp-force`` with the friction pyramid as plain matrices in DAQP's form, written out
    apart from :mod:`footforce.allocation`: min 1/2 ||F||^2 s.t. C F = W, fz_min <= fz <=
    fz_max, |fx|, |fy| <= mu fz and, with torque limits, |free_i - J_i^T R_i^T F_i| <=
    limit_i joint by joint."""
    n = problem.n_feet
    normal = np.zeros((n, 3 * n))
    normal[np.arange(n), 3 * np.arange(n) + 2] = 1.0
    pyramid = np.zeros((4 * n, 3 * n))
    for i in range(n):
        for j, (axis, sign) in enumerate(((0, 1), (0, -1), (1, 1), (1, -1))):
            pyramid[4 * i + j, 3 * i + axis], pyramid[4 * i + j, 3 * i + 2] = sign, -problem.mu
    rows = [problem.equilibrium_matrix(), normal, pyramid]
    upper = [problem.wrench, np.full(n, problem.fz_max), np.zeros(4 * n)]
    lower = [problem.wrench, np.full(n, problem.fz_min), np.full(4 * n, -np.inf)]
    if problem.torque_limits is not None:
        torque = np.zeros((3 * n, 3 * n))  # tau_c = blockdiag(J_i^T R_i^T) F
        for i in range(n):
            torque[3 * i:3 * i + 3, 3 * i:3 * i + 3] = problem.jacobians[i].T @ problem.rotations[i].T
        free, limit = problem.free_torques.ravel(), problem.torque_limits.ravel()
        rows.append(torque)
        upper.append(free + limit)
        lower.append(free - limit)
    A = np.vstack(rows)
    sense = np.zeros(len(A), dtype=np.int32)
    sense[:6] = 5  # equality rows
    return np.eye(3 * n), np.zeros(3 * n), A, np.concatenate(upper), np.concatenate(lower), sense


def _binding(problems, allocator, key: str, share: float, unbounded=None):
    """``problems`` with the bound ``key`` (mu, or torque_limits on the most loaded joint)
    at ``share`` of what the answers of ``unbounded`` (default ``allocator``) need
    without it, each checked to move ``allocator``'s answer by > 1e-3 N."""
    import dataclasses

    unbounded = unbounded or allocator
    bound = []
    for problem in problems:
        free = unbounded.allocate(dataclasses.replace(problem, **{key: None})).forces
        if key == "mu":
            value = share * (np.abs(free[:, :2]).max(axis=1) / free[:, 2]).max()  # max(|fx|, |fy|) / fz
        else:
            tau = np.abs(problem.free_torques - np.einsum("nij,nj->ni", problem.contact_map(), free))
            value = 2 * tau + 1.0  # [N m]: the most loaded joint alone at share of its torque
            value[np.unravel_index(tau.argmax(), tau.shape)] = share * tau.max()
        problem = dataclasses.replace(problem, **{key: value})
        allocation = allocator.allocate(problem)
        assert allocation.status.ok and np.abs(allocation.forces - free).max() > 1e-3, key  # the bound binds
        bound.append(problem)
    return bound


def test_baselines_and_qp_force_solve_the_same_qp():
    """The raw-daqp baseline (qp-force's build_qp on a bare daqp.solve), the cvxpy model
    (written out apart from :mod:`footforce.allocation`) and ``qp-force`` solve one
    strictly convex QP: the same forces, with friction binding on random problems (mu
    just below what the unbounded forces need) and the torque limit binding on Go1's
    walk; and on the first, the same as the QP written out by hand on daqp."""
    import daqp

    from footforce.allocation import get_allocator
    from footforce.benchmarks.baselines import BASELINES
    from footforce.benchmarks.timing import make_scenario

    allocator = get_allocator("qp-force", solver="daqp")
    slipping = _binding(make_scenario("random", 6, mu=0.6, seed=1).problems, allocator, "mu", 0.99,
                        get_allocator("min-force"))
    for problem in slipping:
        x, _, exitflag, _ = daqp.solve(*_pyramid_qp_by_hand(problem))
        assert exitflag == 1
        np.testing.assert_allclose(x.reshape(-1, 3), allocator.allocate(problem).forces, rtol=0, atol=1e-9)
    import dataclasses

    # Go1's planned trunk tilts (the problems' normals R^T e_z); the QP by hand has them along +z
    go1 = [dataclasses.replace(problem, normals=None) for problem in make_scenario("go1", 6, mu=0.6).problems]
    limited = _binding(go1, allocator, "torque_limits", 0.95)
    for problem in limited:  # the torque limit binding, against the same QP written by hand
        x, _, exitflag, _ = daqp.solve(*_pyramid_qp_by_hand(problem))
        assert exitflag == 1
        np.testing.assert_allclose(x.reshape(-1, 3), allocator.allocate(problem).forces, rtol=0, atol=1e-9)
    problems = slipping + limited
    expected = [allocator.allocate(problem).forces for problem in problems]
    tolerance_N = {"raw-daqp": 1e-9, "cvxpy-clarabel": 1e-3}  # Clarabel's default accuracy: ~1e-4 N here
    for name, (_, factory) in BASELINES.items():
        call, prepare = factory()
        prepare(problems)
        for problem, forces in zip(problems, expected):
            np.testing.assert_allclose(call(problem).forces, forces, rtol=0, atol=tolerance_N[name], err_msg=name)


@pytest.mark.parametrize("name", ["qp-torque", "qp-joule"])
def test_raw_daqp_of_an_allocators_own_qp_gives_its_forces(name):
    """A row's reference: a bare daqp.solve of the allocator's own build_qp gives the
    forces allocate() gives, within 1e-9 N, with Go1's torque limit binding."""
    from footforce.allocation import get_allocator
    from footforce.benchmarks.baselines import raw_daqp
    from footforce.benchmarks.timing import make_scenario

    allocator = get_allocator(name, solver="daqp")
    problems = _binding(make_scenario("go1", 6, mu=0.6).problems, allocator, "torque_limits", 0.95)
    call, prepare = raw_daqp(allocator)
    prepare(problems)
    for problem in problems:
        np.testing.assert_allclose(call(problem).forces, allocator.allocate(problem).forces, rtol=0, atol=1e-9)


def test_timing_go1_torque_limited_against_every_reference(tmp_path):
    """The issue's targets in one report: on Go1's walk with its own torque limits, each
    QP row on daqp against a raw daqp.solve of its own QP, each batched row against the
    same allocator one by one, the exact cone on daqp against clarabel; the baselines
    carry the torque limits (their forces: above)."""
    from footforce import dynamics
    from footforce.benchmarks.timing import make_scenario

    limits = dynamics.load_config("go1").robot.torque_limits
    problem = make_scenario("go1", 3, bounds=Bounds(torque_limit="robot")).problems[0]
    np.testing.assert_array_equal(problem.torque_limits, limits[:problem.n_feet])  # 3 or 4 stance legs, same limits
    table = run_timing(["qp-force", "qp-torque", "qp-force:cone=cone"], ["daqp", "clarabel"], tmp_path,
                       scenarios=["go1"], instants=6, repeats=1, progress=False,
                       bounds=Bounds(torque_limit="robot"))
    assert table.torque_limit_Nm.isna().all() and table.found.all(), table.error.tolist()
    rows = {(r.allocator, r.solver, r.settings, r.path): r for r in table.itertuples()}
    expected = {("qp-force", "daqp", "default", "single"): "raw-daqp-same-qp",
                ("qp-torque", "daqp", "default", "single"): "raw-daqp-same-qp",
                ("qp-force", "clarabel", "default", "single"): "raw-daqp-same-qp",
                ("qp-torque", "clarabel", "default", "single"): "raw-daqp-same-qp",
                ("qp-force", "daqp", "cone=cone", "single"): "solver=clarabel",
                ("qp-force", "clarabel", "cone=cone", "single"): "",
                ("raw-daqp", "daqp", "cone=pyramid", "single"): "",
                ("cvxpy-clarabel", "clarabel", "cone=pyramid", "single"): ""}
    expected |= {(a, s, c, "batched"): "path=single" for a, s, c, p in expected if p == "single" and a.startswith("qp")}
    assert {k: r.reference for k, r in rows.items()} == expected
    for r in rows.values():
        assert math.isfinite(r.median_vs_raw_daqp) and math.isfinite(r.median_vs_cvxpy)
        assert r.max_cone_violation_N < 1e-6 if r.settings == "cone=cone" else r.max_friction_violation_N < 1e-6
        if r.reference:
            assert r.median_vs_reference == pytest.approx(r.runtime_median_us / r.reference_median_us, rel=1e-12)
    lines = target_lines(table)
    assert len(lines) == 6  # the 3 rows on daqp (pyramid, pyramid, exact cone) and their batched rows; none on clarabel
    single = rows[("qp-force", "daqp", "default", "single")]
    assert (f"go1: qp-force/daqp, torque limits: the robot's own: {single.median_vs_reference:.2f}x a raw "
            f"daqp.solve of the same QP ({single.runtime_median_us:.1f} us against "
            f"{single.reference_median_us:.1f} us; target <= 2)") in lines
    assert any(line.startswith("go1: qp-force:cone=cone/daqp, torque limits: the robot's own: ")
               and "x the same allocator on clarabel" in line for line in lines)
    assert any(line.startswith("go1: qp-torque/daqp allocate_batch per instant, ") and "x allocate() one by one" in line
               for line in lines)


def _printed_rows(out: str) -> list[list[str]]:
    """The rows of a table ``bench`` printed (header first), split on whitespace."""
    lines = out.strip().splitlines()
    return [line.split() for line in lines if not line.startswith("wrote ")]


def test_cli_energy_prints_this_runs_rows_and_marks_cached_ones(tmp_path, capsys):
    out = str(tmp_path)
    assert main(["bench", "energy", "--allocators", "min-force", "--out", out]) == 0
    capsys.readouterr()
    assert main(["bench", "energy", "--allocators", "min-power", "min-force", "--out", out]) == 0
    printed = capsys.readouterr().out
    header, *rows = _printed_rows(printed)
    assert header[-1] == "cached"
    assert {r[1]: r[-1] for r in rows} == {"min-force": "True", "min-power": "False"}  # 2 asked, not the report's 2
    assert "1 rows computed, 1 cached" in printed
    # a third allocator in the report is not printed when not asked for
    assert main(["bench", "energy", "--allocators", "min-torque", "--out", out]) == 0
    header, *rows = _printed_rows(capsys.readouterr().out)
    assert [r[1] for r in rows] == ["min-torque"] and len(read_report(tmp_path / "energy.csv", ENERGY)) == 3


def test_bounds_are_keys_and_reach_the_problems(tmp_path, capsys):
    """``--fz-max 4`` on a robot of 14.6 N that stands on three feet: no allocation within
    the bound exists (3 x 4 N < 14.6 N), so qp-force fails where the default row solves;
    both rows stay in the report, told apart by the bound columns."""
    out = str(tmp_path)
    assert main(["-q", "bench", "energy", "--allocators", "qp-force", "--out", out]) == 0
    assert main(["-q", "bench", "energy", "--allocators", "qp-force", "--fz-max", "4", "--fz-min", "0.5",
                 "--torque-limit", "2", "--out", out]) == 0
    table = read_report(tmp_path / "energy.csv", ENERGY).set_index("fz_max_N")
    assert sorted(table.index) == [4.0, math.inf]
    default, bounded = table.loc[math.inf], table.loc[4.0]
    assert default.found and default.fz_min_N == 0.0 and default.torque_limit_Nm == math.inf
    assert default.peak_normal_force_N > 4.0  # the bound would bind
    assert not bounded.found and bounded.ok_share == 0.0 and "infeasible" in bounded.error.lower()
    assert bounded.fz_min_N == 0.5 and bounded.torque_limit_Nm == 2.0


def _input_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_a_spec_solver_with_solvers_is_an_error_naming_both(tmp_path, capsys):
    assert main(["-q", "bench", "energy", "--allocators", "qp-force:solver=clarabel", "--solvers", "daqp",
                 "--out", str(tmp_path)]) == EXIT_INPUT
    err = _input_error(capsys)
    assert "solver=clarabel" in err and "daqp" in err
    assert not (tmp_path / "energy.csv").exists()  # refused before anything ran


def test_cli_bench_timing_torque_limited_prints_the_targets(tmp_path, capsys):
    args = ["bench", "timing", "--allocators", "qp-force", "--solvers", "daqp", "--scenarios", "go1",
            "--instants", "4", "--repeats", "1", "--torque-limit", "10", "--out", str(tmp_path)]
    assert main([*args, "--no-baselines"]) == 0
    table = read_report(tmp_path / "timing.csv", TIMING)
    assert list(table.allocator) == ["qp-force"] * 2 and list(table.reference) == ["path=single", "raw-daqp-same-qp"]
    assert list(table.torque_limit_Nm) == [10.0] * 2 and list(table.fz_max_N) == [math.inf] * 2
    out = capsys.readouterr().out
    assert "go1: qp-force/daqp, |tau| <= 10 N m: " in out and "x a raw daqp.solve of the same QP" in out
    assert main([*args, "-q"]) == 0  # the baselines take the torque limit too
    table = read_report(tmp_path / "timing.csv", TIMING).set_index("allocator")
    assert table.loc[["raw-daqp", "cvxpy-clarabel"], "found"].all()
    assert math.isfinite(table.loc["raw-daqp", "median_vs_cvxpy"])
    assert main(["-q", "bench", "timing", "--scenarios", "go2", "--out", str(tmp_path)]) == EXIT_INPUT
    assert "go2" in _input_error(capsys)


def test_a_default_option_is_the_default_row():
    """``cone=pyramid`` is qp-force's default: one entry with settings "default", not two
    rows for one computation; a non-default option is a row of its own."""
    from footforce.benchmarks.specs import expand_allocators

    entries = expand_allocators(["qp-force", "qp-force:cone=pyramid", "qp-force:wrench_weight=1000000",
                                 "qp-force:cone=inner-pyramid"], ["daqp"])
    assert [e.keys["settings"] for e in entries] == ["default", "cone=inner-pyramid"]


def test_a_repeated_option_is_an_error(tmp_path, capsys):
    assert main(["-q", "bench", "energy", "--allocators", "qp-force:cone=cone,cone=pyramid",
                 "--out", str(tmp_path)]) == EXIT_INPUT
    err = _input_error(capsys)
    assert "'cone'" in err and "twice" in err


# --------------------------------------------------------------------------- real robots: own motors and limits


def _grasp(feet):
    """C (6, 3n) of stance feet (n, 3) [m]: force sum, then moments about the body origin."""
    skew = [np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]]) for x, y, z in feet]
    return np.vstack([np.hstack([np.eye(3)] * len(feet)), np.hstack(skew)])


def _independent_forces(trajectory, weights=None):
    """Per instant, the equilibrium-only forces minimising ||F||^2 (weights None: min-force)
    or the Joule loss sum w (free - J^T R^T F)^2 (weights (4, 3): min-joule), by a KKT
    solve written here, not footforce.allocation's."""
    forces = np.zeros(trajectory.q.shape)
    for k, stance in enumerate(trajectory.stance):
        legs = np.flatnonzero(stance)
        C = _grasp(trajectory.feet[k, legs])
        if weights is None:
            H, g = np.eye(3 * len(legs)), np.zeros(3 * len(legs))
        else:
            B = block_diag(*(trajectory.jacobians[k, i].T @ trajectory.rotations[i].T for i in legs))
            w, free = weights[legs].ravel(), trajectory.free_torques[k, legs].ravel()
            H, g = B.T @ (w[:, None] * B), B.T @ (w * free)  # d/dF of 1/2 sum w (free - B F)^2 = H F - g
        n = H.shape[0]
        kkt = np.block([[H, C.T], [C, np.zeros((6, 6))]])
        forces[k, legs] = np.linalg.solve(kkt, np.r_[g, trajectory.wrench[k]])[:n].reshape(-1, 3)
    return forces


def _independent_metrics(trajectory, forces, motors):
    """(power [W], Joule loss [W]) of body-frame ``forces``: tau = free - J^T R^T F, power
    (1/T) sum |tau qd| dt, loss (1/T) sum R (tau / (k_t G))^2 dt with motors (G, k_t, R)."""
    contact = np.einsum("nlji,lkj,nlk->nli", trajectory.jacobians, trajectory.rotations, forces)
    tau = trajectory.free_torques - contact
    G, kt, R = motors
    share = trajectory.dt / trajectory.cycle_time
    return np.abs(tau * trajectory.qd).sum() * share, (R * (tau / (kt * G)) ** 2).sum() * share


def test_energy_rows_of_real_robots_use_their_own_motors_and_limits(tmp_path, capsys):
    """bench energy on the paper's robot and the three URDF presets, with each robot's own
    torque limits: every row solved; min-force's power and Joule loss, and min-joule's
    loss, against forces and motor constants computed here (KKT solves, the preset
    files' R, k_t, G); the rows keyed with an empty torque limit (cached on a rerun)."""
    from footforce_testing.presets import preset_motors

    from footforce import dynamics

    robots = ["paper", "go1", "a1", "solo12"]
    args = ["-q", "bench", "energy", "--configs", *robots, "--allocators", "min-force", "min-joule", "qp-joule",
            "--torque-limit", "robot", "--out", str(tmp_path)]
    assert main(args) == 0
    table = read_report(tmp_path / "energy.csv", ENERGY)
    assert len(table) == 12 and table.found.all() and table.torque_limit_Nm.isna().all()
    assert (table.max_wrench_residual < 1e-6).all()
    rows = table.set_index(["config", "allocator"])
    for name in robots:
        trajectory = dynamics.walk(dynamics.load_config(name, warn_unphysical=False))
        motors = preset_motors(name)
        G, kt, R = motors
        power, joule = _independent_metrics(trajectory, _independent_forces(trajectory), motors)
        assert rows.loc[(name, "min-force"), "power_W"] == pytest.approx(power, rel=1e-9), name
        assert rows.loc[(name, "min-force"), "joule_power_W"] == pytest.approx(joule, rel=1e-9), name
        weights = np.broadcast_to(R / (kt * G) ** 2, (4, 3))
        _, least = _independent_metrics(trajectory, _independent_forces(trajectory, weights), motors)
        assert rows.loc[(name, "min-joule"), "joule_power_W"] == pytest.approx(least, rel=1e-9), name
        assert rows.loc[(name, "qp-joule"), "ok_share"] == 1.0  # friction and limits kept
        assert rows.loc[(name, "qp-joule"), "joule_power_W"] >= least * (1 - 1e-9)  # constrained: no lower
    capsys.readouterr()
    assert main(args[1:]) == 0
    assert "0 rows computed, 12 cached" in capsys.readouterr().out  # an empty key cell matches itself


def test_robot_torque_limits_bind(tmp_path):
    """A Go1 whose knees may give 10.5 N m (the URDF's effort limits, edited; min-force needs
    11.9): with ``torque_limit="robot"`` qp-force and min-abs-power keep every knee within
    10.5 N m, min-force breaks it (not admissible); without limits qp-force needs more."""
    from footforce.benchmarks.defaults import Bounds
    from footforce.dynamics.urdf import resolve_urdf

    text = Path(resolve_urdf("go1")).read_text()
    assert text.count('effort="35.55"') == 4
    (tmp_path / "go1_weak.urdf").write_text(text.replace('effort="35.55"', 'effort="10.5"'))
    config = tmp_path / "go1_weak.toml"
    config.write_text('base = "go1"\n[robot]\nurdf = "go1_weak.urdf"\n')
    allocators = ["min-force", "qp-force", "min-abs-power"]
    limited = run_energy([str(config)], allocators, out=None, progress=False,
                         bounds=Bounds(torque_limit="robot")).set_index("allocator")
    free = run_energy([str(config)], ["qp-force"], out=None, progress=False).set_index("allocator")
    for name in ("qp-force", "min-abs-power"):
        assert limited.loc[name, "found"] and limited.loc[name, "ok_share"] == 1.0, limited.loc[name, "error"]
        assert limited.loc[name, "peak_torque_j3_Nm"] <= 10.5 + 1e-6
    assert limited.loc["min-force", "peak_torque_j3_Nm"] > 11 and limited.loc["min-force", "ok_share"] < 1.0
    assert free.loc["qp-force", "peak_torque_j3_Nm"] > 11


@pytest.mark.parametrize("command, value, words", [
    (["bench", "energy"], "0", "none or robot, got '0'"),
    (["bench", "energy"], "urdf", "none or robot, got 'urdf'"),
    (["bench", "timing"], "0", "none or robot, got '0'"),  # a config's walk takes its robot's limits
    (["simulate"], "robot", "a number > 0 [N m] or none, got 'robot'"),
])
def test_torque_limit_values(capsys, command, value, words):
    with pytest.raises(SystemExit) as exc:
        main([*command, "--torque-limit", value])
    assert exc.value.code == EXIT_INPUT
    assert words in capsys.readouterr().err


def test_bounds_for_a_robot():
    from footforce.benchmarks.defaults import Bounds

    robot = Bounds(torque_limit="robot")
    assert math.isnan(robot.columns()["torque_limit_Nm"])
    limits = np.full((4, 3), 5.0)
    assert robot.problem_options(robot_limits=limits)["torque_limits"] is limits
    with pytest.raises(ProblemError, match="torque_limit = 'robot' needs the robot's limits"):
        robot.problem_options()
    with pytest.raises(ProblemError, match="torque_limit must be a number > 0 .*'urdf'"):
        Bounds(torque_limit="urdf")
