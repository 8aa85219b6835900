"""The convex MPC in the closed loop (control/mpc_controller.py, ``simulate(controller="mpc")``),
in ``footforce bench closed-loop --controllers`` and in ``footforce bench timing``'s
``mpc:CONFIG`` scenario."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from footforce import dynamics

pytest.importorskip("mujoco")
from footforce.benchmarks import closed_loop_bench  # noqa: E402
from footforce.benchmarks.closed_loop_bench import (CLOSED_LOOP, MPC_ALLOCATOR, controller_table, largest_pushes,  # noqa: E402
                                                    run_closed_loop)
from footforce.benchmarks.reports import CACHED  # noqa: E402
from footforce.control import simulation  # noqa: E402
from footforce.control.mpc_controller import MPCController, MPCSettings, composite_rigid_body  # noqa: E402
from footforce.control.mujoco_model import physical_model  # noqa: E402
from footforce.control.trunk_controller import TrunkController, TrunkGains  # noqa: E402
from footforce.dynamics.urdf import pinocchio  # noqa: E402
from footforce.errors import ConfigError  # noqa: E402

pytestmark = pytest.mark.sim


def _controller(config: str = "solo12", gait: str = "trot") -> MPCController:
    trajectory = dynamics.walk(dynamics.load_config(config, warn_unphysical=False, gait=gait))
    return MPCController(TrunkController(trajectory, TrunkGains()), MPCSettings(), mu=0.42, dt_control=trajectory.dt)


def test_composite_rigid_body_is_crba_about_the_centre_of_mass():
    """Mass, inertia about the centre of mass and its offset against Pinocchio's joint-space
    mass matrix (the locked robot's inertia about the trunk origin) moved by the parallel-axis
    theorem, and centerOfMass; at a posture with the trunk elsewhere and tilted (the function
    puts it at the origin, level)."""
    pin = pinocchio()
    trajectory = dynamics.walk(dynamics.load_config("go1", warn_unphysical=False, gait="trot"))
    trunk = TrunkController(trajectory, TrunkGains())
    model = physical_model(trunk.model)[0]
    q = trunk.evaluator.configuration(trajectory.q[7])
    mass, inertia, com = composite_rigid_body(model, np.r_[[0.3, -0.2, 0.5], [0.1, 0.2, 0.0, np.sqrt(0.95)], q[7:]])
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    c = pin.centerOfMass(model, model.createData(), q)
    about_com = M[3:6, 3:6] - M[0, 0] * (c @ c * np.eye(3) - np.outer(c, c))
    assert mass == pytest.approx(M[0, 0], rel=1e-12)
    np.testing.assert_allclose(com, c, atol=1e-12)
    np.testing.assert_allclose(inertia, about_com, rtol=1e-9, atol=1e-12)


def test_stance_torques_are_eq_10():
    """tau = free - J^T F on the stance legs, the free torques on the swing legs, against a
    loop over the legs."""
    rng = np.random.default_rng(3)
    free, J, F = rng.normal(size=(4, 3)), rng.normal(size=(4, 3, 3)), rng.normal(size=(4, 3))
    stance = np.array([True, False, False, True])
    tau = MPCController.joint_torques(free, J, F, stance)
    for leg in range(4):
        expected = free[leg] - J[leg].T @ F[leg] if stance[leg] else free[leg]
        np.testing.assert_allclose(tau[leg], expected, rtol=1e-12, atol=1e-12)


def test_planned_horizon_follows_the_plan():
    """From the planned state the horizon's state is the plan's (level, the centre of mass
    moving at the planned speed), its reference moves on at the planned speed (to one plan
    sample), step 0's stance is the plan's of the instant and its stance feet are the planned
    feet (the trunk where the plan puts it) relative to the centre of mass at step 0's middle."""
    ctl = _controller()
    traj, dt = ctl.traj, ctl.mpc.dt
    speed = traj.config.gait.body_speed
    t = traj.cycle_time + 3 * dt
    state, reference, schedule, feet = ctl.planned_horizon(t)
    i = ctl.sample(t)
    np.testing.assert_allclose(state[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(state[9], speed, rtol=0.2)
    np.testing.assert_allclose(reference[:, 9:12], np.broadcast_to([speed, 0.0, 0.0], (ctl.mpc.steps, 3)), atol=1e-9)
    np.testing.assert_allclose(np.diff(reference[:, 3]), speed * dt, atol=1.01 * speed * traj.dt)
    np.testing.assert_allclose(reference[:, 4:6], np.broadcast_to(reference[0, 4:6], (ctl.mpc.steps, 2)), atol=1e-12)
    stance = traj.stance[i]
    assert (schedule[0] == stance).all()
    trunk = traj.base_position[i] + np.array([speed * traj.cycle_time, 0.0, 0.0])
    middle = state[3:6] + 0.5 * speed * dt * np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(feet[0, stance] + middle, trunk + traj.feet[i, stance], atol=speed * traj.dt + 1e-6)


def test_simulate_refuses_an_unknown_controller():
    with pytest.raises(ConfigError, match="controller must be one of"):
        simulation.simulate("solo12", cycles=1, controller="pid", progress=False)
    with pytest.raises(ConfigError, match="MPCSettings.every"):
        MPCSettings(every=0)
    with pytest.raises(ConfigError, match="SimOptions.mpc"):
        simulation.simulate("solo12", cycles=1, controller="mpc", progress=False,
                            options=simulation.SimOptions(mpc={"steps": 5}))


@pytest.mark.slow
def test_mpc_trots_solo12():
    """`simulate(controller="mpc")`: Solo12 trots 3 cycles on the MPC, >= 95 % of the planned
    distance, no fall, within 5 degrees of level; the MPC solves at its rate (one solve every
    `every` steps or at a contact switch: about one per dt_mpc), its solve times in the log
    only on the steps that solved, its plans OPTIMAL (no fallback); the summary names it."""
    result = simulation.simulate("solo12", cycles=3, gait="trot", controller="mpc", progress=False)
    s = result.summary
    assert not s["fell"], s["failure"]
    assert s["distance_ratio"] >= 0.95 and s["roll_max_deg"] < 5 and s["pitch_max_deg"] < 5
    assert (s["controller"], s["allocator"]) == ("mpc", MPC_ALLOCATOR)
    assert s["alloc_fallbacks"] == 0 and s["alloc_not_optimal"] == 0
    solved = result.steps["alloc_us"].notna()
    dt_mpc = MPCSettings().dt or min(result.config.gait.cycle_time / 16, 0.05)
    assert solved.sum() == pytest.approx(len(result.steps) * s["dt_control_s"] / dt_mpc, rel=0.2)
    assert math.isclose(s["alloc_median_us"], result.steps["alloc_us"][solved].median())
    assert result.steps[[c for c in result.steps if c.startswith("shortfall_")]].isna().all().all()


def _fake_simulate(calls):
    def fake(config, allocator="qp-force", cycles=3, mu=0.6, allocator_options=None, progress=True, *, gait=None,
             push=0.0, controller="trunk", **_):
        calls.append((config, gait, allocator, controller, push))
        summary = {c: 0.0 for c in closed_loop_bench.SUMMARY_COLUMNS}
        summary |= {"fell": False, "failure": "", "push_recovered": push <= 50 if push else math.nan,
                    "steps": 10, "alloc_not_optimal": 0, "alloc_fallbacks": 0, "torque_limit_hits": 0,
                    "distance_ratio": 1.0 if controller == "trunk" else 0.5}
        return type("Result", (), {"summary": summary})()
    return fake


def test_bench_controller_column_and_old_reports(tmp_path, monkeypatch):
    """`run_closed_loop(controllers=...)`: trunk rows per allocator, one mpc row per (config,
    gait, push), each from simulate() with that controller; a report written before the
    controller column is read as the trunk controller's (rows cached, not run again) and
    written back with it."""
    calls = []
    monkeypatch.setattr(closed_loop_bench, "simulate", _fake_simulate(calls))
    table = run_closed_loop(["solo12"], ["qp-force"], ["trot"], cycles=1, pushes=[0.0, 40.0], out=tmp_path,
                            progress=False, controllers=["trunk", "mpc"])
    assert sorted(calls) == sorted([("solo12", "trot", "qp-force", "trunk", 0.0), ("solo12", "trot", "qp-force", "trunk", 40.0),
                                    ("solo12", "trot", "qp-force", "mpc", 0.0), ("solo12", "trot", "qp-force", "mpc", 40.0)])
    assert sorted(zip(table.controller, table.allocator, table.push_N)) == [
        ("mpc", MPC_ALLOCATOR, 0.0), ("mpc", MPC_ALLOCATOR, 40.0), ("trunk", "qp-force", 0.0), ("trunk", "qp-force", 40.0)]
    assert (table.loc[table.controller == "mpc", "distance_ratio"] == 0.5).all()
    # the same report as the release before wrote it (neither controller nor push_recovered),
    # the MPC's rows left out: the trunk's rows, push_recovered by its rule
    path = tmp_path / "closed_loop.csv"
    old = pd.read_csv(path, keep_default_na=False)
    old[old.controller == "trunk"].drop(columns=["controller", "push_recovered"]).to_csv(path, index=False)
    calls.clear()
    again = run_closed_loop(["solo12"], ["qp-force"], ["trot"], cycles=1, pushes=[0.0, 40.0], out=tmp_path,
                            progress=False)
    assert calls == [] and again[CACHED].all() and (again.controller == "trunk").all() and len(again) == 2
    recovered = again.set_index("push_N").push_recovered
    assert pd.isna(recovered[0.0]) and recovered[40.0] == True  # noqa: E712 (a pandas boolean)
    assert "controller" in path.read_text().splitlines()[0].split(",")
    with pytest.raises(ConfigError, match="controller must be one of"):
        run_closed_loop(["solo12"], ["qp-force"], ["trot"], cycles=1, out=None, controllers=["pid"])


def test_largest_pushes():
    """The largest |push| survived per run, NaN where none was; the docs' table marks it
    ">=" where the largest push tried was survived, "none" where no push was."""
    rows = []
    for controller, survived in (("trunk", {10: True, 20: True, 40: False}), ("mpc", {10: False, 20: False, 40: False})):
        for push, ok in survived.items():
            rows.append({k: "x" for k in CLOSED_LOOP.columns if CLOSED_LOOP.columns[k] == "string"}
                        | {"controller": controller, "mu": 0.6, "cycles": 3, "push_N": float(push), "push_recovered": ok})
        rows.append(rows[-1] | {"push_N": 0.0, "push_recovered": np.nan})
    out = largest_pushes(pd.DataFrame(rows)).set_index("controller")
    assert out.loc["trunk", "largest_push_N"] == 20.0 and math.isnan(out.loc["mpc", "largest_push_N"])
    assert (out["pushes"] == 3).all()
    rows[2]["push_recovered"] = True  # trunk survives its largest push, 40 N
    for row in rows:
        row |= {k: 1.0 for k in ("distance_ratio", "roll_max_deg", "pitch_max_deg", "slip_total_m", "energy_joule_J",
                                 "cost_of_transport")} | {"fell": False}
    lines = controller_table(pd.DataFrame(rows)).splitlines()
    assert len(lines) == 4 and "| MPC | 100.0% | no | none |" in lines[2] and "| >= 40 N |" in lines[3]


def test_cli_controller_options(tmp_path, monkeypatch):
    """`simulate --controller mpc` and `bench closed-loop --controllers trunk mpc` reach
    simulate() and run_closed_loop(); the CLI's list of controllers is the simulation's."""
    from footforce.benchmarks import cli

    assert cli.CONTROLLERS == simulation.CONTROLLERS
    seen = {}

    def fake_run(*args, **kwargs):
        seen.update(kwargs)
        return CLOSED_LOOP.empty().assign(cached=pd.Series(dtype=bool))

    monkeypatch.setattr(closed_loop_bench, "run_closed_loop", fake_run)
    assert cli.main(["-q", "bench", "closed-loop", "--controllers", "trunk", "mpc", "--out", str(tmp_path)]) == 0
    assert seen["controllers"] == ["trunk", "mpc"]
    with pytest.raises(SystemExit):
        cli.main(["simulate", "--controller", "pid"])

    def fake_simulate(*args, **kwargs):
        seen["controller"] = kwargs["controller"]
        raise ConfigError("stop here")

    monkeypatch.setattr(simulation, "simulate", fake_simulate)
    assert cli.main(["-q", "simulate", "--config", "solo12", "--controller", "mpc", "--out", str(tmp_path)]) != 0
    assert seen["controller"] == "mpc"


@pytest.mark.slow
def test_timing_mpc_row(tmp_path):
    """`bench timing --scenarios mpc:solo12`: one mpc-force row, every solve OPTIMAL, its
    median between its minimum and its p95, beside an allocator's rows in the same report."""
    from footforce.benchmarks.timing import run_timing

    table = run_timing(["qp-force"], ["daqp"], tmp_path, scenarios=["mpc:solo12"], instants=8, repeats=1,
                       baselines=False, paths=["single"], progress=False)
    assert len(table) == 1
    row = table.iloc[0]
    assert (row.scenario, row.allocator, row.solver, row.n_problems) == ("mpc:solo12", "mpc-force", "daqp", 8)
    assert row.found and row.error == "" and row.stance_feet == 2
    assert (tmp_path / "timing.csv").exists()
