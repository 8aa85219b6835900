"""A fine schedule's trunk plan on its knots (dynamics.centroidal ``knots``, ``spline_path``):
the knots keep every contact switch with the fewest samples the limit allows (against a
brute-force search), the fine path is the planner's spline (scipy's periodic cubic spline
through the knots, finite differences of the fine samples), a plan within the limit is the
plan of every sample bit for bit, and HyQ's 1 ms wave walk plans on its 520 knots, every
sample OPTIMAL."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from footforce import dynamics, errors
from footforce.allocation import get_allocator
from footforce.benchmarks.plans import ALLOCATOR, ok_share, robot_config
from footforce.benchmarks.problems import batch_problem
from footforce.dynamics.centroidal import (GAP_TOLERANCE, PLAN_MAX_SAMPLES, Dynamics, PlanSettings, TrunkPath,
                                           contact_wrench, knots, plan_trunk, spline_path)
from footforce.dynamics.gait import Schedule, sample_times, schedule
from footforce.dynamics.planned_walk import PlannedState

G = 9.81
WAVE, TROT = [0.25, 0.75, 0.0, 0.5], [0.0, 0.5, 0.5, 0.0]


def stance_of(beta, phases, n, T=2.6):
    return schedule(sample_times(T, T / n), T, beta, phases).stance


# ---------------------------------------------------------------------- the knots
@pytest.mark.parametrize("beta, phases", [(0.75, WAVE), (0.85, WAVE), (0.5, TROT), (1.0, [0.0] * 4)])
@pytest.mark.parametrize("n", [100, 650, PLAN_MAX_SAMPLES])
def test_a_schedule_within_the_limit_is_planned_on_every_sample(beta, phases, n):
    np.testing.assert_array_equal(knots(stance_of(beta, phases, n)), np.arange(n))


def switch_free(stance, m, first):
    """Do the cells of m samples starting at sample ``first`` each hold one contact state?"""
    cells = np.roll(stance, -first, axis=0).reshape(-1, m, 4)
    return bool((cells == cells[:, :1]).all())


@pytest.mark.parametrize("beta, phases, n, limit, stride", [
    (0.75, WAVE, 2600, 1000, 5),  # HyQ's wave walk at 1 ms: switches 650 samples apart, 4 would split a cell
    (0.85, WAVE, 2600, 1000, 5),  # switches 390 and 260 samples apart
    (0.75, WAVE, 2600, 400, 10),
    (0.75, WAVE, 2000, 1000, 2),  # Go1's wave walk at 1 ms
    (0.75, WAVE, 2400, 600, 4),
    (0.5, TROT, 500, 125, 5),  # Go1's trot at 1 ms: 4 would split the cell of the switch at sample 250
    (0.75, WAVE, 2600, 3, 650),  # no stride leaves 3 knots: the coarsest that keeps the switches
    (0.75, [0.2503, 0.75, 0.0, 0.5], 2600, 1000, 1),  # LF's switches a sample later: every sample
])
def test_knots_keep_every_switch_with_the_fewest_samples(beta, phases, n, limit, stride):
    stance = stance_of(beta, phases, n)
    chosen = knots(stance, limit)
    assert len(chosen) == n // stride
    np.testing.assert_array_equal(np.diff(chosen), stride)
    # every sample has its cell's knot's contacts, the knot in the middle of its cell
    first = chosen[0] - (stride - 1) // 2
    assert switch_free(stance, stride, first)
    # no smaller stride within the limit, at any offset, keeps every switch
    for m in range(1, stride):
        if n % m == 0 and n // m <= limit:
            assert not any(switch_free(stance, m, r) for r in range(m))


# ---------------------------------------------------------------------- the spline, on a point mass
class PointMass:
    """A 10 kg point at the body origin with a rotational inertia of its own (world axes):
    the contact wrench is m (p'' + g), I w'."""

    mass = 10.0
    inertia = np.diag([0.1, 0.3, 0.35])

    def __call__(self, path: TrunkPath) -> Dynamics:
        n = len(path.t)
        wrench = np.concatenate([self.mass * (path.acceleration + [0.0, 0.0, G]),
                                 path.angular_acceleration @ self.inertia.T], axis=1)
        K = np.zeros((n, 6, 6))
        K[:, :3, :3], K[:, 3:, 3:] = self.mass * np.eye(3), self.inertia
        C = np.zeros((n, 3, 6))
        C[:, :, :3] = np.eye(3)
        return Dynamics(wrench, K, C)


def trot_on_knots(T=0.5, v=0.3, dt=0.001, limit=125, h=0.3):
    """A point mass trotting on 1 ms samples, planned on their knots: (fine schedule, knots, plan)."""
    t = sample_times(T, dt)
    fine = schedule(t, T, 0.5, TROT)
    chosen = knots(fine.stance, limit)
    hips = np.array([[0.2, 0.12], [0.2, -0.12], [-0.2, 0.12], [-0.2, -0.12]])
    feet = np.zeros((len(chosen), 4, 3))
    feet[..., 0] = v * (t[chosen, None] - fine.stance_time[chosen]) + hips[:, 0] + 0.5 * v * T / 2
    feet[..., 1] = hips[:, 1]
    on = fine.stance[chosen]
    body = PointMass()
    plan = plan_trunk(TrunkPath.level(t[chosen], h, v), T, on, np.where(on[..., None], feet, 0.0), body.mass, G, body,
                      PlanSettings(mu=0.5, fz_min=0.02 * body.mass * G))
    return fine, chosen, plan


@pytest.fixture(scope="module")
def point_mass_trot():
    fine, chosen, plan = trot_on_knots()
    T, v = 0.5, 0.3
    advance = np.array([v * T, 0.0, 0.0])
    return fine, chosen, plan, spline_path(plan.path, T, advance, fine.t), T, advance


FIELDS = ("position", "velocity", "acceleration", "angles", "angle_rates", "angle_accelerations")


def test_the_fine_path_is_the_plan_at_the_knots(point_mass_trot):
    fine, chosen, plan, path, _, _ = point_mass_trot
    assert plan.status == "optimal", plan.reason
    assert len(chosen) == 100 and chosen[0] == 2  # cells of 5 samples from the lift-off at t = 0
    np.testing.assert_array_equal(path.t, fine.t)
    for name in FIELDS:
        np.testing.assert_allclose(getattr(path, name)[chosen], getattr(plan.path, name), rtol=0, atol=1e-12)


def test_the_fine_path_is_scipys_periodic_spline_through_the_knots(point_mass_trot):
    fine, chosen, plan, path, T, advance = point_mass_trot
    closed = np.append(plan.path.t, plan.path.t[0] + T)
    for x, xd, xdd, shift in ((path.position, path.velocity, path.acceleration, advance),
                              (path.angles, path.angle_rates, path.angle_accelerations, np.zeros(3))):
        knot_values = x[chosen] - np.outer(plan.path.t, shift) / T  # periodic once the advance is taken out
        spline = CubicSpline(closed, np.vstack([knot_values, knot_values[0]]), bc_type="periodic")
        scale = np.abs(x - np.outer(fine.t, shift) / T).max()
        np.testing.assert_allclose(x, spline(fine.t) + np.outer(fine.t, shift) / T, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(xd, spline(fine.t, 1) + shift / T, rtol=0, atol=1e-8 * np.abs(xd).max())
        np.testing.assert_allclose(xdd, spline(fine.t, 2), rtol=0, atol=1e-7 * np.abs(xdd).max())


def test_the_fine_rates_are_the_fine_positions_differences(point_mass_trot):
    fine, _, _, path, T, advance = point_mass_trot
    dt = T / len(fine.t)
    for x, xd, xdd, shift in ((path.position, path.velocity, path.acceleration, advance),
                              (path.angles, path.angle_rates, path.angle_accelerations, np.zeros(3))):
        around = np.vstack([x[-1] - shift, x, x[0] + shift])  # a cycle on, the trunk is the advance further
        rates = (around[2:] - around[:-2]) / (2 * dt)
        # central differences of a cubic: x' + dt^2/6 x''' (x''' the spline's jerk, from its accelerations)
        jerk = np.abs(np.diff(np.vstack([xdd, xdd[:1]]), axis=0)).max() / dt
        np.testing.assert_allclose(rates, xd, rtol=0, atol=dt ** 2 / 6 * jerk * 1.01 + 1e-12)
        around = np.vstack([xd[-1], xd, xd[0]])
        np.testing.assert_allclose((around[2:] - around[:-2]) / (2 * dt), xdd, rtol=0, atol=1e-9 + jerk * dt / 2)


# ---------------------------------------------------------------------- a robot
def test_a_plan_within_the_limit_is_the_plan_of_every_sample(tmp_path):
    config = robot_config("go1-urdf", "trot", tmp_path)  # 125 samples
    trajectory = dynamics.walk(config)
    g = config.gait
    sched = schedule(sample_times(g.cycle_time, g.dt), g.cycle_time, g.duty_factor, g.liftoff_phases)
    state = PlannedState(config, sched)  # the plan of every sample, as it was before the knots
    reference = plan_trunk(TrunkPath.level(sched.t, g.body_height, g.body_speed), g.cycle_time, sched.stance,
                           state.footholds, config.robot.total_mass, config.wrench.gravity, state.dynamics, config.plan)
    plan = trajectory.plan
    np.testing.assert_array_equal(plan.knots, np.arange(125))
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(plan.path, name), getattr(reference.path, name))
    np.testing.assert_array_equal(plan.forces, reference.forces)
    np.testing.assert_array_equal(trajectory.base_angular_acceleration, reference.path.angular_acceleration)
    np.testing.assert_array_equal(trajectory.q, state.legs(reference.path)[0])


def check_robot_plan(config, trajectory, n_knots):
    """The trajectory at its plan's knots is the plan of the subsampled schedule (planned here
    afresh), and the planned forces make its RNEA wrench there."""
    g, plan = config.gait, trajectory.plan
    assert plan.status == "optimal", plan.reason
    assert len(plan.knots) == n_knots and len(trajectory) == g.n_samples
    fine = schedule(sample_times(g.cycle_time, g.dt), g.cycle_time, g.duty_factor, g.liftoff_phases)
    k = plan.knots
    coarse = Schedule(fine.t[k], fine.stance[k], fine.stance_time[k], fine.swing_time[k])
    state = PlannedState(config, coarse)
    reference = plan_trunk(TrunkPath.level(coarse.t, g.body_height, g.body_speed), g.cycle_time, coarse.stance,
                           state.footholds, config.robot.total_mass, config.wrench.gravity, state.dynamics, config.plan)
    for ours, theirs in ((trajectory.base_position, reference.path.position),
                         (trajectory.base_velocity, reference.path.velocity),
                         (trajectory.base_acceleration, reference.path.acceleration),
                         (trajectory.base_angular_velocity, reference.path.angular_velocity),
                         (trajectory.base_angular_acceleration, reference.path.angular_acceleration)):
        np.testing.assert_allclose(ours[k], theirs, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(plan.forces, reference.forces)
    R = trajectory.base_orientation[k]
    wrench = np.concatenate([np.einsum("nij,nj->ni", R, trajectory.wrench[k, :3]),
                             np.einsum("nij,nj->ni", R, trajectory.wrench[k, 3:])], axis=1)
    made = contact_wrench(plan.forces, state.footholds, trajectory.base_position[k])
    weight = config.robot.total_mass * config.wrench.gravity
    assert np.abs(wrench - made).max() <= max(10 * GAP_TOLERANCE * weight, 1e-6 * weight)


def ok_mask(trajectory, mu):
    """Where ``qp-force`` at ``mu`` is OPTIMAL on the trajectory's problems (the plans table's allocator)."""
    return get_allocator(ALLOCATOR).allocate_batch(batch_problem(trajectory, mu=mu)).ok_mask


def test_a_fine_trot_is_planned_on_its_knots(tmp_path):
    config = robot_config("go1-urdf", "trot", tmp_path).with_overrides({"gait.dt": 0.001, "plan.max_samples": 125},
                                                                       "go1-urdf/trot")
    trajectory = dynamics.walk(config)
    check_robot_plan(config, trajectory, 100)
    ok = ok_mask(trajectory, config.plan.mu)
    assert ok[trajectory.plan.knots].all()
    # two feet down: the moment about their line must vanish exactly, and between the knots
    # nothing makes it (24 % of the samples: the knots and a few beside them, docs/planning.md)
    assert 0.2 <= ok.mean() <= 0.3


@pytest.mark.slow
def test_hyq_wave_walk_plans_at_1_ms(tmp_path):
    config = robot_config("hyq", "wave", tmp_path).with_overrides({"gait.dt": 0.001}, "hyq/wave")
    trajectory = dynamics.walk(config)  # 2600 samples on 520 knots (on every sample: 48 s)
    check_robot_plan(config, trajectory, 520)
    ok = ok_mask(trajectory, config.plan.mu)
    assert ok[trajectory.plan.knots].all()
    assert ok.all()  # every one of the 2600 samples (docs/planning.md, "Fine schedules")
    assert ok_share(trajectory, config.plan.mu)[0] == ok.mean()  # the table's column


@pytest.mark.parametrize("value", [0, 2.5, -10])
def test_max_samples_must_be_a_whole_number_from_one(tmp_path, value):
    config = robot_config("go1-urdf", "trot", tmp_path)
    with pytest.raises(errors.ConfigError, match=rf"plan\.max_samples must be a whole number >= 1, got {value}"):
        config.with_overrides({"plan.max_samples": value})
