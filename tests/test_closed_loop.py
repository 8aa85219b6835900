"""Closed loop in MuJoCo, one runner and one trunk controller for every robot: the paper
preset walks its wave gait on the friction-constrained allocators, and friction matters;
URDF robots trot and walk, and take a push.

Each 3-cycle run is 12 000 control steps at 1 kHz (MuJoCo at 0.5 ms); runs are shared
between tests through a module-level cache so every (allocator, mu) is simulated once
(plus one repeat for determinism).
"""

import math
from functools import lru_cache

import numpy as np
import pandas as pd
import pytest

from footforce.allocation import get_allocator
from footforce.dynamics.config import LEG_NAMES
from footforce.errors import AllocatorNotFound, ConfigError

pytest.importorskip("mujoco")
from footforce.control.simulation import TIMING_KEYS, SimOptions, SimulationResult, default_gait, simulate  # noqa: E402
from footforce.benchmarks.defaults import Bounds  # noqa: E402
from footforce.control.trunk_controller import TrunkGains  # noqa: E402
from footforce_testing.urdf_configs import anymal_c  # noqa: E402

# simulate reports the paper's link-3 inertia in model_report, never as a warning
pytestmark = [pytest.mark.sim, pytest.mark.slow, pytest.mark.filterwarnings("error::footforce.dynamics.leg.PhysicalConsistencyWarning")]

CYCLES = 3
OPTIONS = {"qp-torque": {"cone": "pyramid"}}


def _run(allocator: str, mu: float, seed: int = 0) -> SimulationResult:
    return simulate("paper", allocator, cycles=CYCLES, mu=mu, seed=seed,
                    allocator_options=OPTIONS.get(allocator), progress=False)


run = lru_cache(maxsize=None)(_run)


@pytest.mark.parametrize("allocator", ["qp-force", "qp-torque", "min-force", "min-torque", "min-power"])
def test_walks_three_cycles(allocator):
    """The paper robot on the trunk controller (gains from its mass and inertia, as every
    robot's): >= 95 % of the planned distance, no fall, the trunk within 5 degrees of level
    (3 cycles, mu = 0.6, seed 0; docs/closed-loop.md), the paper's closed forms too (their
    INADMISSIBLE steps get the stance legs' posture hold)."""
    result = run(allocator, 0.6)
    s = result.summary
    assert not s["fell"], s["failure"]
    assert s["steps"] == CYCLES * 4000
    assert s["distance_m"] >= 0.95 * s["planned_distance_m"], s
    assert s["roll_max_deg"] < 5.0 and s["pitch_max_deg"] < 5.0, s
    assert s["height_error_max_m"] < 0.01, s
    steps = result.steps
    assert len(steps) == s["steps"] and steps["t_s"].is_monotonic_increasing
    assert {"LF_fz_N", "RH_slip_m", "roll_deg", "power_W"} <= set(steps.columns)


def test_same_seed_same_run():
    first, second = run("qp-force", 0.6), _run("qp-force", 0.6)
    a = pd.Series({k: v for k, v in first.summary.items() if k not in TIMING_KEYS})
    b = pd.Series({k: v for k, v in second.summary.items() if k not in TIMING_KEYS})
    assert a.equals(b), pd.concat([a, b], axis=1)[a.ne(b) & ~(a.isna() & b.isna())]  # NaN == NaN here
    pd.testing.assert_frame_equal(first.steps.drop(columns="alloc_us"), second.steps.drop(columns="alloc_us"))


def test_the_posture_hold_is_what_keeps_a_closed_form_up_and_a_qp_never_gets_it():
    """Without the hold (``stance_hold=0``) min-force falls in the first lift-off: the
    gait's zero margin leaves a stance foot unloaded on the support diagonal and the closed
    form asks it to pull. A QP's run is the same with and without the hold, bit for bit."""
    off = TrunkGains(stance_hold=0.0)
    fallen = simulate("paper", "min-force", cycles=1, mu=0.6, trunk_gains=off, progress=False).summary
    assert fallen["fell"] and fallen["fell_at_s"] < 1.0, fallen
    assert not run("min-force", 0.6).summary["fell"]
    held, unheld = (simulate("paper", "qp-force", cycles=1, mu=0.6, trunk_gains=gains, progress=False).steps
                    for gains in (TrunkGains(), off))
    pd.testing.assert_frame_equal(held.drop(columns="alloc_us"), unheld.drop(columns="alloc_us"))


def test_friction_constrained_allocator_walks_where_the_closed_form_slides_and_falls():
    """At mu = 0.3 the friction constraint is what keeps the paper robot up (3 cycles, seed
    0): qp-torque walks (100.3 %, 109 mm of slip), min-torque, the same objective without
    friction or fz >= 0, uses the whole friction cone (measured forces reach mu), slides
    (already while the robot settles on four feet) and falls (docs/closed-loop.md)."""
    mu = 0.3
    free, constrained = run("min-torque", mu), run("qp-torque", mu)
    assert not constrained.summary["fell"], constrained.summary["failure"]
    assert constrained.summary["distance_m"] >= 0.95 * constrained.summary["planned_distance_m"]
    assert free.summary["max_friction_ratio"] >= 0.95 * mu
    slip_free, slip_qp = free.summary["slip_total_m"], constrained.summary["slip_total_m"]
    assert free.summary["fell"] or slip_qp <= slip_free, (
        f"mu = {mu}: qp-torque slipped {slip_qp * 1e3:.2f} mm, min-torque {slip_free * 1e3:.2f} mm"
    )


class Recorder:
    """An allocator that keeps every :class:`~allocation.Allocation` it returns."""

    def __init__(self, allocator):
        self.inner, self.name, self.allocations = allocator, allocator.name, []

    def allocate(self, problem):
        allocation = self.inner.allocate(problem)
        self.allocations.append(allocation)
        return allocation


@lru_cache(maxsize=None)
def recorded(allocator: str, mu: float) -> tuple[SimulationResult, Recorder]:
    """One cycle at ``mu`` with every allocation kept (QPs built as simulate builds them)."""
    options = {"cone": "pyramid", "fallback": "soft"} if allocator.startswith("qp-") else {}
    recorder = Recorder(get_allocator(allocator, **options))
    result = simulate("paper", recorder, cycles=1, mu=mu, progress=False)
    if allocator.startswith("qp-"):  # the closed forms may fall (test above): their commands still count
        assert not result.summary["fell"], result.summary["failure"]
    return result, recorder


def test_friction_constrained_allocator_commands_forces_inside_the_pyramid():
    """What the QP guarantees whatever the slip: at mu = 0.5 every force qp-torque commands
    (settling included, soft fallbacks too) lies in the friction pyramid of the problem's
    mu, while min-torque asks for more friction than the floor has. (The measured forces
    cannot tell: MuJoCo's cone caps both at mu.) Observed, 1 cycle: qp-torque's worst excess
    ~2e-13 N, min-torque's ~0.8 N, with 14.6 N of weight."""
    (result, free), (_, constrained) = recorded("min-torque", 0.5), recorded("qp-torque", 0.5)
    weight = result.config.robot.total_mass * result.config.wrench.gravity

    def worst_excess(recorder) -> float:
        return max(a.friction_violation(cone="pyramid") for a in recorder.allocations)  # [N], at the problem's mu

    assert worst_excess(constrained) <= 1e-9 * weight
    assert worst_excess(free) >= 0.02 * weight


def test_feet_push_the_allocated_forces():
    """MuJoCo's measured ground reactions (mj_contactForce, world axes) follow what the
    allocator commanded through eq. (10): the torque feedforward and the force bookkeeping
    agree with the physics engine. Compared on every step whose planned stance feet all
    touch the floor (allocation of step k against the forces measured at its end), qp-torque
    at mu = 0.5: observed median |fz error| per foot ~0.08 N and median error of the total
    force ~0.09 N per axis (legs' own inertia and the joint PD make the rest), with 14.6 N
    of weight; asserted at 2 % of the weight."""
    result, recorder = recorded("qp-torque", 0.5)
    steps = result.steps
    weight = result.config.robot.total_mass * result.config.wrench.gravity
    allocations = recorder.allocations[-len(steps):]  # the settling ones come first
    measured = steps[[f"{n}_f{a}_N" for n in LEG_NAMES for a in "xyz"]].to_numpy().reshape(-1, 4, 3)
    stance = steps[[f"{n}_stance" for n in LEG_NAMES]].to_numpy(bool)
    contact = steps[[f"{n}_contact" for n in LEG_NAMES]].to_numpy(bool)
    fz_errors, total_errors = [], []
    for k, allocation in enumerate(allocations):
        legs = np.flatnonzero(stance[k])
        if contact[k, legs].all():
            fz_errors.extend(np.abs(measured[k, legs, 2] - allocation.forces[:, 2]))
            total_errors.append(np.abs(measured[k].sum(axis=0) - allocation.forces.sum(axis=0)))
    assert len(total_errors) >= 0.8 * len(steps)
    assert np.median(fz_errors) <= 0.02 * weight
    assert np.all(np.median(total_errors, axis=0) <= 0.02 * weight), np.median(total_errors, axis=0)


def test_write(tmp_path):
    result = run("qp-force", 0.6)
    files = result.write(tmp_path / "sim")
    assert sorted(p.name for p in files) == ["steps.csv", "summary.csv"]
    summary = pd.read_csv(tmp_path / "sim" / "summary.csv")
    assert len(summary) == 1 and summary["allocator"][0] == "qp-force"
    assert math.isclose(summary["distance_m"][0], result.summary["distance_m"], rel_tol=1e-12)
    steps = pd.read_csv(tmp_path / "sim" / "steps.csv")
    assert len(steps) == len(result.steps)


def test_unknown_allocator_is_named():
    with pytest.raises(AllocatorNotFound, match="no-such-allocator"):
        simulate("paper", "no-such-allocator", cycles=1, progress=False)


@pytest.mark.parametrize("mu", [0.0, -0.2, float("nan")])
def test_bad_mu(mu):
    with pytest.raises(ConfigError, match="mu"):
        simulate("paper", "min-force", cycles=1, mu=mu, progress=False)


@pytest.mark.parametrize("cycles", [0, -1, 1.5])
def test_bad_cycles(cycles):
    with pytest.raises(ConfigError, match="cycles"):
        simulate("paper", "min-force", cycles=cycles, progress=False)


def test_bounds_reach_every_problem_and_the_summary():
    """``SimOptions.bounds`` (the CLI's --fz-min/--fz-max/--torque-limit) is on every
    problem the controller poses, every admissible allocation keeps within it, and the
    summary records it. 1 cycle of qp-force, fz >= 0.5 N, |tau| <= 0.45 N m (the trunk
    controller's wrench is often out of the bounded feet's reach at the paper gait's zero
    margin: 23 % of the allocations OPTIMAL, the rest soft fallbacks, observed)."""
    recorder = Recorder(get_allocator("qp-force", cone="pyramid", fallback="soft"))
    bounds = Bounds(fz_min=0.5, torque_limit=0.45)
    result = simulate("paper", recorder, cycles=1, mu=0.6, progress=False, options=SimOptions(bounds=bounds))
    problems = [a.problem for a in recorder.allocations]
    assert all(p.fz_min == 0.5 and p.fz_max == math.inf and np.all(p.torque_limits == 0.45) for p in problems)
    ok = [a for a in recorder.allocations if a.status.ok]
    assert len(ok) > 0.1 * len(recorder.allocations)
    assert min(a.forces[:, 2].min() for a in ok) >= 0.5 - 1e-9
    assert max(np.abs(a.joint_torques()).max() for a in ok) <= 0.45 + 1e-9
    s = result.summary
    assert (s["fz_min_N"], s["fz_max_N"], s["torque_limit_Nm"]) == (0.5, math.inf, 0.45)


# ---------------------------------------------------------------------------- URDF robots

#: cycles per gait: the trot's 0.5 s cycles, the wave's 2 s
URDF_CYCLES = {"trot": 6, "wave": 2}


@pytest.fixture(scope="module")
def urdf_run(tmp_path_factory):
    """Runs of URDF robots, each (robot, gait, allocator, push) simulated once."""
    folder = tmp_path_factory.mktemp("anymal")

    @lru_cache(maxsize=None)
    def run_urdf(robot: str, gait: str, allocator: str = "qp-force", push: float = 0.0) -> SimulationResult:
        config = anymal_c(folder, gait) if robot == "anymal_c" else robot
        return simulate(config, allocator, cycles=URDF_CYCLES[gait], gait=None if robot == "anymal_c" else gait,
                        push=push, progress=False)

    return run_urdf


@pytest.mark.parametrize("gait, allocator", [(gait, allocator) for gait in ("trot", "wave") for allocator in (
    "qp-force", "qp-torque", "qp-power", "qp-joule")] + [("trot", "min-force")])
@pytest.mark.parametrize("robot", ["go1", "a1", "solo12", "anymal_c"])
def test_urdf_robot_walks(urdf_run, robot, gait, allocator):
    """Every shipped URDF robot (go1 13 kg, a1 12 kg, solo12 2.5 kg) and ANYmal C (52 kg, no
    preset) trots and walks on the trunk controller with the default gains and settings, on
    every QP allocator (qp-force is simulate's default), and trots on min-force: >= 90 % of
    the planned distance, no fall, the trunk within 10 degrees of level. (min-force ignores
    friction and pulls where the wave walk's wrench leaves the support triangle: on Go1's
    walk it falls.)"""
    result = urdf_run(robot, gait, allocator)
    s = result.summary
    assert not s["fell"], s["failure"]
    assert s["distance_m"] >= 0.9 * s["planned_distance_m"], s
    assert s["roll_max_deg"] < 10.0 and s["pitch_max_deg"] < 10.0, s
    assert s["steps"] == round(URDF_CYCLES[gait] * result.config.gait.cycle_time / 1e-3)
    assert s["energy_mech_J"] == pytest.approx(result.steps["power_W"].sum() * 1e-3, rel=1e-12)
    weight = result.config.robot.total_mass * result.config.wrench.gravity
    assert s["cost_of_transport"] == pytest.approx(s["energy_mech_J"] / (weight * s["distance_m"]), rel=1e-12)
    assert s["energy_joule_J"] > 0 and s["torque_limit_hits"] == 0


def test_go1_trot_survives_a_push(urdf_run):
    """A 40 N push sideways for 0.1 s in the middle of a go1 trot: it is pushed (the trunk
    moves further in +y than without the push) and recovers (no fall)."""
    pushed, calm = urdf_run("go1", "trot", push=40.0), urdf_run("go1", "trot")
    s = pushed.summary
    assert s["push_N"] == 40.0 and s["push_recovered"] is True, s["failure"]
    assert math.isnan(calm.summary["push_recovered"])
    assert pushed.steps["y_m"].max() > calm.steps["y_m"].max() + 0.01


def test_urdf_feet_push_the_allocated_forces():
    """The allocator's forces reach the floor through eq. (10) with Pinocchio's Jacobians of
    the measured state: go1 trotting 2 cycles on qp-force, every step whose planned stance feet
    all touch, MuJoCo's ground reaction against the allocation of the step before (median
    over steps; the swing legs' dynamics and the stance legs' own inertia make the rest).
    Asserted at 3 % of the weight (128.5 N)."""
    recorder = Recorder(get_allocator("qp-force", equilibrium="soft", fallback="soft"))
    result = simulate("go1", recorder, cycles=2, gait="trot", progress=False)
    assert not result.summary["fell"], result.summary["failure"]
    steps = result.steps
    weight = result.config.robot.total_mass * result.config.wrench.gravity
    allocations = recorder.allocations[-len(steps):]
    measured = steps[[f"{n}_f{a}_N" for n in LEG_NAMES for a in "xyz"]].to_numpy().reshape(-1, 4, 3)
    stance = steps[[f"{n}_stance" for n in LEG_NAMES]].to_numpy(bool)
    contact = steps[[f"{n}_contact" for n in LEG_NAMES]].to_numpy(bool)
    errors = []
    for k, allocation in enumerate(allocations):
        legs = np.flatnonzero(stance[k])
        if contact[k, legs].all():
            errors.append(np.abs(measured[k].sum(axis=0) - allocation.forces.sum(axis=0)))
    assert len(errors) >= 0.7 * len(steps)
    assert np.all(np.median(errors, axis=0) <= 0.03 * weight), np.median(errors, axis=0)


def test_gaits_and_pushes_are_checked():
    assert default_gait("go1") == "trot" and default_gait("paper") is None
    with pytest.raises(ConfigError, match="'gallop'.*'trot'"):
        simulate("go1", "qp-force", cycles=1, gait="gallop", progress=False)
    with pytest.raises(ConfigError, match="push"):
        simulate("go1", "qp-force", cycles=1, push=float("nan"), progress=False)
    with pytest.raises(ConfigError, match="damping_ratio"):
        TrunkGains(damping_ratio=0.0)


def test_sway_path_is_smooth_periodic_and_towards_the_support():
    """The wave walk's trunk sway (TrunkGains.sway): rates and accelerations are the
    derivatives of the offsets (periodic central differences, 1 ms samples), and the mean
    offset while a leg swings points from the centre of mass towards its support triangle's
    centroid (positive projection)."""
    from footforce import dynamics
    from footforce.control.trunk_controller import TrunkController
    from footforce.dynamics.floating_base import Evaluator

    config = dynamics.load_config("a1", gait="wave").with_overrides({"gait.dt": 1e-3}, "a1")
    trajectory = dynamics.walk(config)
    assert not TrunkController(trajectory, TrunkGains()).sway.any()
    offsets, rates, accelerations = TrunkController(trajectory, TrunkGains(sway=0.5)).sway
    dt = trajectory.dt
    np.testing.assert_allclose((np.roll(offsets, -1, 0) - np.roll(offsets, 1, 0)) / (2 * dt), rates, atol=1e-4)
    np.testing.assert_allclose((np.roll(rates, -1, 0) - np.roll(rates, 1, 0)) / (2 * dt), accelerations, atol=1e-2)
    com = Evaluator(config.robot).center_of_mass(trajectory.q)
    for leg in range(4):
        swinging = ~trajectory.stance[:, leg]
        centroid = trajectory.feet[swinging][:, trajectory.stance[swinging][0]].mean(axis=1)[:, :2]
        towards = centroid - com[swinging, :2]
        assert np.mean(np.sum(offsets[swinging, :2] * towards, axis=1)) > 0, leg


def test_cli_gait_and_push(tmp_path):
    """`footforce simulate --config go1` trots unless --gait says otherwise; --push lands in
    the summary."""
    from footforce.benchmarks.cli import main

    assert main(["simulate", "--config", "go1", "--gait", "wave", "--cycles", "1", "--push", "10",
                 "--allocator", "qp-force", "--out", str(tmp_path / "wave"), "-q"]) == 0
    summary = pd.read_csv(tmp_path / "wave" / "summary.csv").iloc[0]
    assert summary["config"] == "go1/wave" and summary["push_N"] == 10.0 and bool(summary["push_recovered"])
    assert main(["simulate", "--config", "go1", "--cycles", "1", "--out", str(tmp_path / "trot"), "-q"]) == 0
    assert pd.read_csv(tmp_path / "trot" / "summary.csv")["config"][0] == "go1/trot"


def test_bench_closed_loop_rows_are_the_summaries_and_resume(tmp_path):
    """`bench closed-loop` on solo12, qp-force, trot and wave, 1 cycle: each row holds the
    summary simulate() gives for the same settings; a second call computes nothing (every
    row cached, the file unchanged). The shortfall (against the controller's wrench):
    positive on the trot (two feet cannot supply its moment about their line), and on the
    wave walk (hard equilibrium, soft fallback) zero at round-off
    on every step whose allocation is OPTIMAL, so only fallbacks contribute."""
    from footforce.benchmarks.closed_loop_bench import CLOSED_LOOP, SUMMARY_COLUMNS, run_closed_loop
    from footforce.benchmarks.reports import CACHED

    table = run_closed_loop(["solo12"], ["qp-force"], ["trot", "wave"], cycles=1, out=tmp_path, progress=False)
    assert list(table["gait"]) == ["trot", "wave"] and not table[CACHED].any() and (table["error"] == "").all()
    for row in table.itertuples(index=False):
        result = simulate("solo12", "qp-force", cycles=1, gait=row.gait, progress=False)
        missing = lambda v: None if pd.isna(v) else v  # noqa: E731 -- NaN (summary) and <NA> (a boolean column) alike
        expected = pd.Series({c: missing(result.summary[c]) for c in SUMMARY_COLUMNS}, dtype=object)
        got = pd.Series({c: missing(getattr(row, c)) for c in SUMMARY_COLUMNS}, dtype=object)
        assert got.equals(expected), pd.concat([got, expected], axis=1)
        shortfall = result.steps[[f"shortfall_{a}_{u}" for a, u in (("fx", "N"), ("fy", "N"), ("fz", "N"))]]
        if row.gait == "wave":
            assert shortfall[result.steps["alloc_ok"]].to_numpy().max() < 1e-9
        else:
            assert row.alloc_fallbacks == 0 and row.shortfall_max_fz_N > 0 and row.shortfall_mean_fz_N > 0
    written = (tmp_path / "closed_loop.csv").read_text()
    again = run_closed_loop(["solo12"], ["qp-force"], ["trot", "wave"], cycles=1, out=tmp_path, progress=False)
    assert again[CACHED].all() and (tmp_path / "closed_loop.csv").read_text() == written
    pd.testing.assert_frame_equal(again.drop(columns=CACHED), table.drop(columns=CACHED))
    assert list(CLOSED_LOOP.keys) == ["config", "gait", "controller", "allocator", "solver", "settings", "mu",
                                      "push_N", "cycles"]
    assert (table["controller"] == "trunk").all()


def test_bench_closed_loop_refuses_a_missing_gait_before_work(tmp_path):
    from footforce.benchmarks.cli import EXIT_INPUT, main

    assert main(["bench", "closed-loop", "--configs", "go1", "paper", "--gaits", "trot", "--out",
                 str(tmp_path / "out"), "-q"]) == EXIT_INPUT
    assert not (tmp_path / "out" / "closed_loop.csv").exists()


def test_problems_get_the_friction_margin():
    """The allocation problems' mu is ``SimOptions.friction_margin`` times the floor's, the
    summary records both; a margin outside (0, 1] is a ConfigError naming it."""
    recorder = Recorder(get_allocator("qp-force", fallback="soft"))
    result = simulate("go1", recorder, cycles=1, mu=0.8, gait="trot", progress=False,
                      options=SimOptions(friction_margin=0.5))
    assert {a.problem.mu for a in recorder.allocations} == {0.4}
    assert (result.summary["mu"], result.summary["mu_allocation"]) == (0.8, 0.4)
    for margin in (0.0, 1.5, True, math.nan):
        with pytest.raises(ConfigError, match="friction_margin"):
            simulate("go1", "qp-force", cycles=1, progress=False, options=SimOptions(friction_margin=margin))


def test_the_robots_own_torque_limits_reach_the_problems():
    """``Bounds(torque_limit="robot")``: every allocation problem of a URDF robot's run
    carries the robot's per-joint limits of its stance legs, read from the URDF (the
    preset's config), and the run walks."""
    from footforce import dynamics

    limits = dynamics.load_config("go1").robot.torque_limits  # (4, 3) [N m]
    recorder = Recorder(get_allocator("qp-force", fallback="soft"))
    result = simulate("go1", recorder, cycles=1, gait="trot", progress=False,
                      options=SimOptions(bounds=Bounds(torque_limit="robot")))
    assert not result.summary["fell"], result.summary["failure"]
    seen = {problem.torque_limits.tobytes() for problem in (a.problem for a in recorder.allocations)}
    pairs = {limits[[0, 3]].tobytes(), limits[[1, 2]].tobytes(), limits.tobytes()}  # trot, settling
    assert seen <= pairs and len(seen) >= 2


def test_load_ramp_unloads_a_foot_before_it_lifts():
    """``SimOptions.load_ramp``: each stance foot's fz_max ramps from 0 to the weight over
    0.2 s after touch-down and before lift-off (per foot: the other feet keep no bound), so
    MuJoCo's measured normal force on a foot in its last 20 ms before lift-off is a fraction
    of what it is without the ramp (go1's wave walk, qp-force, 1 cycle)."""
    def last_loads(load_ramp: float):
        recorder = Recorder(get_allocator("qp-force", fallback="soft"))
        result = simulate("go1", recorder, cycles=1, gait="wave", progress=False,
                          options=SimOptions(load_ramp=load_ramp))
        assert not result.summary["fell"], result.summary["failure"]
        steps = result.steps
        stance = steps[[f"{n}_stance" for n in LEG_NAMES]].to_numpy(bool)
        fz = steps[[f"{n}_fz_N" for n in LEG_NAMES]].to_numpy()
        lifts = stance[:-1] & ~stance[1:]  # the last stance step before each lift-off
        loads = [fz[k - 19:k + 1, leg].mean() for k, leg in zip(*np.nonzero(lifts)) if k >= 19]
        return np.array(loads), recorder, result

    ramped, recorder, result = last_loads(0.2)
    plain, _, _ = last_loads(0.0)
    weight = result.config.robot.total_mass * result.config.wrench.gravity
    assert len(ramped) >= 3 and len(ramped) == len(plain)
    assert ramped.max() < 0.5 * plain.min(), (ramped, plain)
    bounded = [a for a in recorder.allocations if np.ndim(a.problem.fz_max)]
    assert bounded, "no problem with a ramped bound"
    for a in bounded:  # ramped feet between 0 and the weight, the others unbounded
        fz_max = np.asarray(a.problem.fz_max)
        assert np.all((fz_max <= weight + 1e-9) | np.isinf(fz_max)) and np.isfinite(fz_max).any()
        if a.status.ok:
            assert np.all(a.forces[:, 2] <= fz_max + 1e-6 * weight)


def test_reachable_wrench_is_the_allocators_weighted_projection():
    """Two trot feet: the wrench the trunk controller asks of the allocator
    (TrunkController.reachable, metric diag(1, 1, 1, w, w, w)) is the wrench a hard QP
    allocator meets on the whole wrench with ``wrench_weights=(1, 1, 1, w, w, w)``
    (OUT_OF_REACH): qp-force's forces agree to 1e-9 N, and on the reachable wrench the QP
    is OPTIMAL."""
    from footforce import dynamics
    from footforce.allocation import AllocationProblem, Status
    from footforce.control.trunk_controller import TrunkController

    controller = TrunkController(dynamics.walk(dynamics.load_config("go1", gait="trot")), TrunkGains())
    w = controller.gains.moment_weight
    feet = np.array([[0.19, 0.13, -0.28], [-0.19, -0.12, -0.27]])
    wrench = np.array([3.0, -2.0, 120.0, 1.5, 2.0, 0.3])
    reachable = controller.reachable(feet, wrench)
    weighted = get_allocator("qp-force", wrench_weights=(1, 1, 1, w, w, w)).allocate(
        AllocationProblem(feet, wrench))
    asked = get_allocator("qp-force").allocate(AllocationProblem(feet, reachable))
    assert weighted.status is Status.OUT_OF_REACH and asked.status is Status.OPTIMAL, (weighted.reason, asked.reason)
    np.testing.assert_allclose(weighted.forces, asked.forces, atol=1e-9)
    np.testing.assert_allclose(weighted.wrench_error, reachable - wrench, atol=1e-9)


def test_push_recovered_is_the_documented_rule():
    """docs/closed-loop.md: a push counts as survived only with no fall and >= 90 % of the
    planned distance; no push, no verdict (NaN). The summary and bench closed-loop use it."""
    from footforce.control.simulation import PUSH_RECOVERY_SHARE, push_recovered

    assert PUSH_RECOVERY_SHARE == 0.9
    assert math.isnan(push_recovered(0.0, False, 1.0))
    assert push_recovered(40.0, False, 0.9) is True and push_recovered(-40.0, False, 1.2) is True
    assert push_recovered(40.0, False, 0.899) is False and push_recovered(40.0, True, 1.0) is False
