"""Gait schedule and trajectories of ``dynamics.walk``.

References: the stance foot path written out from docs/conventions.md (not read from the
code under test), against Pinocchio's foot position, velocity and acceleration of the sampled stance
q, q̇, q̈, and (for the swing end conditions) its inverse kinematics differentiated
numerically in time; numpy's own polynomial routines for the swing polynomial; finite
differences of the sampled trajectory.
"""

from __future__ import annotations

import numpy as np
import numpy.polynomial.polynomial as npoly
import pinocchio as pin
import pytest
from footforce_testing.pinocchio_leg import build as build_pinocchio

from footforce import dynamics
from footforce.dynamics import swing
from footforce.dynamics import trajectory as trajectory_module


def paper(**overrides) -> dynamics.Config:
    return dynamics.load_config("paper", overrides, warn_unphysical=False)


TROT = {"gait.duty_factor": 0.5, "gait.liftoff_phases": [0.0, 0.5, 0.5, 0.0]}
CONFIGS = {
    "paper": {},
    "paper-match": {"gait.swing_end_rates": "match"},
    "trot": TROT,
    "trot-match": {**TROT, "gait.swing_end_rates": "match"},
}


@pytest.fixture(scope="module", params=list(CONFIGS))
def case(request):
    config = paper(**CONFIGS[request.param])
    return config, dynamics.walk(config)


# --------------------------------------------------------------------------- the reference path
def stance_time(config, t):
    """Time since touch-down [s] per leg (N, 4), NaN in swing: from docs/conventions.md,
    "Gait schedule" (leg i lifts off at φ_i T, swings (1-β) T, stands β T)."""
    g = config.gait
    since_liftoff = np.mod(np.asarray(t)[:, None] - np.asarray(g.liftoff_phases) * g.cycle_time, g.cycle_time)
    ts = since_liftoff - (1.0 - g.duty_factor) * g.cycle_time
    return np.where(ts >= 0.0, ts, np.nan)


def hip_positions(config):
    """Body-frame hips (4, 3) [m] at (±Lx/2, ±Ly/2, 0), front +, left +, LF RF LH RH (docs/conventions.md, "Frames")."""
    return np.r_[config.robot.hip_spacing, 0.0] / 2 * np.array([[1, 1, 0], [1, -1, 0], [-1, 1, 0], [-1, -1, 0]])


def stance_foot_body(config, ts):
    """Body-frame stance foot (..., 4, 3) at stance time ts (..., 4): x = hip_x + x_off + S/2 - v ts,
    y = hip_y ± R0 outward, z = -h. Valid (extended) outside [0, βT] too."""
    g = config.gait
    stroke = g.duty_factor * g.body_speed * g.cycle_time
    hips = hip_positions(config)
    sides = np.array([1.0, -1.0, 1.0, -1.0])
    x = hips[:, 0] + g.stroke_offset + stroke / 2 - g.body_speed * ts
    y = np.broadcast_to(hips[:, 1] + sides * g.foot_lateral_offset, x.shape)
    return np.stack([x, y, np.full(x.shape, -g.body_height)], axis=-1)


def leg_rotations():
    """Leg->body: Rz(+90°) left legs, Rz(-90°) right legs (docs/conventions.md, "Frames")."""
    rz = lambda s: np.array([[0.0, -s, 0.0], [s, 0.0, 0.0], [0.0, 0.0, 1.0]])  # noqa: E731
    return np.array([rz(1.0), rz(-1.0), rz(1.0), rz(-1.0)])


def stance_foot_leg(config, ts):
    """The stance foot of :func:`stance_foot_body` in each leg frame {0} (..., 4, 3) [m]."""
    return np.einsum("lji,...lj->...li", leg_rotations(), stance_foot_body(config, ts) - hip_positions(config))


def stance_ik(config, ts):
    """q (..., 4, 3) of the stance path at stance time ts (..., 4)."""
    return config.robot.leg.inverse_kinematics(stance_foot_leg(config, ts), config.robot.knee)


def time_derivatives(f, x, h):
    """First and second derivatives of f at x by fourth-order central differences."""
    f_m2, f_m1, f_0, f_p1, f_p2 = (f(x + k * h) for k in (-2, -1, 0, 1, 2))
    d1 = (8.0 * (f_p1 - f_m1) - (f_p2 - f_m2)) / (12.0 * h)
    d2 = (-f_p2 + 16.0 * f_p1 - 30.0 * f_0 + 16.0 * f_m1 - f_m2) / (12.0 * h**2)
    return d1, d2


# --------------------------------------------------------------------------- stance
def test_stance_joint_motion_keeps_the_foot_on_the_planned_path(case):
    """q, q̇, q̈ of every stance sample by Pinocchio's kinematics (no IK involved): the foot
    stands at the planned point, moves at ṗ = Rᵢᵀ(-v, 0, 0) and does not accelerate (the
    leg-frame path is a straight line at constant speed); the knee is on the configured
    branch (θ3 < 0 "up")."""
    config, traj = case
    ts = stance_time(config, traj.t)
    mask = ~np.isnan(ts)
    np.testing.assert_array_equal(mask, traj.stance)
    planned = stance_foot_leg(config, np.where(mask, ts, 0.0))
    velocity = np.einsum("lji,j->li", leg_rotations(), [-config.gait.body_speed, 0.0, 0.0])  # (4, 3) [m/s]
    ref = build_pinocchio(config.robot.leg)
    frame, aligned = ref.foot_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    err = np.zeros(3)  # position [m], velocity [m/s], acceleration [m/s^2]
    for n, l in zip(*np.nonzero(mask)):
        pin.forwardKinematics(ref.model, ref.data, traj.q[n, l], traj.qd[n, l], traj.qdd[n, l])
        pin.updateFramePlacements(ref.model, ref.data)
        got = (
            ref.data.oMf[frame].translation - planned[n, l],
            pin.getFrameVelocity(ref.model, ref.data, frame, aligned).linear - velocity[l],
            pin.getFrameClassicalAcceleration(ref.model, ref.data, frame, aligned).linear,
        )
        err = np.maximum(err, [np.abs(e).max() for e in got])
    print(
        f"\n  stance foot by Pinocchio vs the planned path: |p| {err[0]:.1e} m, |v| {err[1]:.1e} m/s, "
        f"|a| {err[2]:.1e} m/s^2 (|qdd| max {np.abs(traj.qdd[mask]).max():.2f} rad/s^2)"
    )
    assert err[0] < 1e-14 and err[1] < 1e-14 and err[2] < 1e-12
    assert np.all(np.sign(traj.q[..., 2][mask]) == (-1 if config.robot.knee == "up" else 1))


def test_stance_rates_against_differences_of_sampled_q():
    """A second, coarser reference: central differences of the trajectory's own q samples."""
    traj = dynamics.walk(paper(**{"gait.dt": 0.0005}))
    dt = traj.dt
    inner = traj.stance[:-2] & traj.stance[1:-1] & traj.stance[2:]
    qd_fd = (traj.q[2:] - traj.q[:-2]) / (2 * dt)
    qdd_fd = (traj.q[2:] - 2 * traj.q[1:-1] + traj.q[:-2]) / dt**2
    err_qd = np.abs(traj.qd[1:-1] - qd_fd)[inner].max()
    err_qdd = np.abs(traj.qdd[1:-1] - qdd_fd)[inner].max()
    print(f"\n  stance vs differences of sampled q (dt = 0.5 ms): |qd| {err_qd:.1e}, |qdd| {err_qdd:.1e}")
    assert err_qd < 1e-6
    assert err_qdd < 1e-3


def test_stance_feet_move_at_minus_v_in_the_body_frame(case):
    config, traj = case
    g = config.gait
    both = traj.stance & np.roll(traj.stance, -1, axis=0)  # n and n+1 (cyclic) both in stance
    velocity = (np.roll(traj.feet, -1, axis=0) - traj.feet) / traj.dt
    v = velocity[both]
    print(f"\n  stance foot velocity error {np.abs(v - [-g.body_speed, 0, 0]).max():.1e} m/s")
    np.testing.assert_allclose(v, np.broadcast_to([-g.body_speed, 0.0, 0.0], v.shape), rtol=0, atol=1e-10)
    # and they stand where docs/conventions.md ("Stance foot path") puts them
    expected = stance_foot_body(config, np.where(traj.stance, stance_time(config, traj.t), 0.0))
    np.testing.assert_allclose(traj.feet[traj.stance], expected[traj.stance], rtol=0, atol=1e-14)
    np.testing.assert_allclose(traj.feet[traj.stance][:, 2], -g.body_height, atol=1e-15)


def test_paper_gait_has_exactly_three_feet_down_and_stance_lasts_beta_T():
    config = paper()
    traj = dynamics.walk(config)
    g = config.gait
    assert len(traj) == round(g.cycle_time / g.dt) == 2000
    np.testing.assert_allclose(traj.t, (np.arange(2000) + 0.5) * 0.002, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(traj.stance.sum(axis=1), 3)
    for leg in range(4):
        column = traj.stance[:, leg]
        touchdowns = np.flatnonzero(column & ~np.roll(column, 1))
        assert len(touchdowns) == 1, f"leg {leg} must touch down once per cycle"
        assert column.sum() * g.dt == pytest.approx(g.duty_factor * g.cycle_time, abs=1e-12)
        # lift-off at φ T (the sample just before is the last in stance), order LH -> LF -> RH -> RF
        liftoff_sample = np.flatnonzero(column & ~np.roll(column, -1))[0] + 1
        assert liftoff_sample % len(traj) == round(g.liftoff_phases[leg] * g.cycle_time / g.dt)


def test_trot_has_two_feet_down_in_diagonal_pairs():
    config = paper(**TROT)
    traj = dynamics.walk(config)
    s = traj.stance
    np.testing.assert_array_equal(s.sum(axis=1), 2)
    np.testing.assert_array_equal(s[:, 0], s[:, 3])  # LF with RH
    np.testing.assert_array_equal(s[:, 1], s[:, 2])  # RF with LH
    np.testing.assert_array_equal(s[:, 0], ~s[:, 1])
    np.testing.assert_array_equal(s.sum(axis=0), len(traj) // 2)


def test_duty_factor_one_keeps_all_feet_down():
    traj = dynamics.walk(paper(**{"gait.duty_factor": 1.0}))
    assert traj.stance.all()


# --------------------------------------------------------------------------- swing polynomial
def _poly_conditions(coefficients, duration):
    """θ, θ̇, θ̈ of a polynomial in s = τ/Ts at s = 0, 1/2, 1 by numpy's polynomial routines."""
    c = np.moveaxis(np.asarray(coefficients), -1, 0)  # numpy wants the power axis first
    at = lambda cc, s: npoly.polyval(s, cc)  # noqa: E731
    d1, d2 = npoly.polyder(c, 1, axis=0) / duration, npoly.polyder(c, 2, axis=0) / duration**2
    return {
        "q0": at(c, 0.0), "qd0": at(d1, 0.0), "qdd0": at(d2, 0.0), "qmid": at(c, 0.5),
        "q1": at(c, 1.0), "qd1": at(d1, 1.0), "qdd1": at(d2, 1.0),
    }  # fmt: skip


def test_swing_polynomial_meets_seven_random_conditions():
    rng = np.random.default_rng(30)
    for duration in (0.01, 0.25, 1.0, 40.0):
        values = rng.normal(size=(7, 5, 3))
        coefficients = swing.swing_coefficients(*values, duration)
        assert coefficients.shape == (5, 3, swing.DEGREE + 1) == (5, 3, 7)
        got = _poly_conditions(coefficients, duration)
        # compared in the polynomial's own units (θ, θ̇ Ts, θ̈ Ts²): the solve is exact to
        # round-off there, whatever the duration
        scale = dict(q0=1, qd0=duration, qdd0=duration**2, qmid=1, q1=1, qd1=duration, qdd1=duration**2)
        worst = max(np.abs(values[0]).max(), duration * np.abs(values).max(), duration**2 * np.abs(values).max())
        for name, want in zip(("q0", "qd0", "qdd0", "qmid", "q1", "qd1", "qdd1"), values):
            np.testing.assert_allclose(got[name] * scale[name], want * scale[name], rtol=0, atol=1e-12 * worst, err_msg=name)
        # evaluate() against numpy's polyval and derivatives at random times
        tau = rng.uniform(0, duration, (5, 3))
        c = np.moveaxis(coefficients, -1, 0)
        s = tau / duration
        expected = (
            npoly.polyval(s, c, tensor=False),
            npoly.polyval(s, npoly.polyder(c, 1), tensor=False) / duration,
            npoly.polyval(s, npoly.polyder(c, 2), tensor=False) / duration**2,
        )
        for got_k, want_k in zip(swing.evaluate(coefficients, tau, duration), expected):
            np.testing.assert_allclose(got_k, want_k, rtol=0, atol=1e-13 * np.abs(want_k).max())


def test_swing_of_walk_meets_its_seven_conditions(case):
    """The walk's swing polynomials: θ at lift-off / touch-down = IK of the stance path ends,
    mid-swing foot (by FK) = midpoint of the two raised by the step height, and θ̇, θ̈ at
    both ends 0 ("zero") or the stance path's (by differences of its IK, "match")."""
    config, traj = case
    g, leg = config.gait, config.robot.leg
    duration = (1.0 - g.duty_factor) * g.cycle_time
    coefficients = trajectory_module.swing_coefficients(config)  # (4, 3, 7)
    got = _poly_conditions(coefficients, duration)
    end_ts = {"lift-off": np.full(4, g.duty_factor * g.cycle_time), "touch-down": np.zeros(4)}
    for (key_q, key_qd, key_qdd), which in ((("q0", "qd0", "qdd0"), "lift-off"), (("q1", "qd1", "qdd1"), "touch-down")):
        ts = end_ts[which]
        np.testing.assert_allclose(got[key_q], stance_ik(config, ts), atol=1e-12, err_msg=which)
        qd, qdd = time_derivatives(lambda s: stance_ik(config, s), ts, 1e-3)
        if g.swing_end_rates == "zero":
            qd, qdd = 0 * qd, 0 * qdd
        np.testing.assert_allclose(got[key_qd], qd, atol=1e-9, err_msg=which)
        np.testing.assert_allclose(got[key_qdd], qdd, atol=1e-6, err_msg=which)
    feet_lo = leg.forward_kinematics(got["q0"])
    feet_td = leg.forward_kinematics(got["q1"])
    np.testing.assert_allclose(
        leg.forward_kinematics(got["qmid"]), (feet_lo + feet_td) / 2 + [0.0, 0.0, g.step_height], atol=1e-14
    )
    assert np.all(got["qmid"][:, 2] < 0)  # mid-swing posture on the configured (up) branch
    # the sampled swing legs are this polynomial, at τ = time since lift-off
    since = np.mod(traj.t[:, None] - np.asarray(g.liftoff_phases) * g.cycle_time, g.cycle_time)
    s = since / duration
    for l in range(4):
        rows = ~traj.stance[:, l]
        c = coefficients[l].T  # (7, 3)
        np.testing.assert_allclose(traj.q[rows, l], npoly.polyval(s[rows, l], c).T, atol=1e-12)
        np.testing.assert_allclose(traj.qd[rows, l], npoly.polyval(s[rows, l], npoly.polyder(c)).T / duration, atol=1e-10)


def _switch_jumps(traj):
    """Across every contact switch (sample n -> n+1, leg l): the jump of q and q̇ beyond
    what the trapezoid rule of q̇ and q̈ explains, normalised by dt; the jump of q̇; and the
    jump of q̈ relative to the largest sample-to-sample change of q̈ away from switches."""
    nxt = lambda a: np.roll(a, -1, axis=0)  # noqa: E731
    switch = traj.stance != nxt(traj.stance)
    n, l = np.nonzero(switch)
    m = (n + 1) % len(traj)
    dt = traj.dt
    q_gap = (traj.q[m, l] - traj.q[n, l]) / dt - (traj.qd[m, l] + traj.qd[n, l]) / 2
    qd_gap = (traj.qd[m, l] - traj.qd[n, l]) / dt - (traj.qdd[m, l] + traj.qdd[n, l]) / 2
    qdd_step = np.abs(nxt(traj.qdd) - traj.qdd)[~switch].max()
    qdd_jump = np.abs(traj.qdd[m, l] - traj.qdd[n, l]).max()
    return np.abs(q_gap).max(), np.abs(qd_gap).max(), np.abs(traj.qd[n, l] - traj.qd[m, l]).max(), qdd_jump / qdd_step


def test_match_end_rates_are_continuous_across_contact_switches():
    """``swing_end_rates = "match"``: no jump in q, q̇ or q̈ at lift-off or touch-down; with
    "zero" q stays continuous but q̇ jumps (this is what the check detects)."""
    match = dynamics.walk(paper(**{"gait.swing_end_rates": "match", "gait.dt": 0.0005}))
    zero = dynamics.walk(paper(**{"gait.dt": 0.0005}))
    q_gap, qd_gap, _, qdd_ratio = _switch_jumps(match)
    zq_gap, zqd_gap, zqd_jump, _ = _switch_jumps(zero)
    print(
        f"\n  match: q gap {q_gap:.1e} rad/s, qd gap {qd_gap:.1e} rad/s^2, qdd jump / largest qdd step "
        f"{qdd_ratio:.2f}; zero: qd gap {zqd_gap:.1e} rad/s^2, qd jump {zqd_jump:.2f} rad/s"
    )
    assert q_gap < 1e-5 and qd_gap < 1e-1 and qdd_ratio <= 1.0
    assert zq_gap < 1e-5  # q is continuous with "zero" as well
    assert zqd_jump > 0.1 and zqd_gap > 1e3 * qd_gap  # ... but q̇ is not


# --------------------------------------------------------------------------- derived arrays
def test_trajectory_jacobians_and_free_torques_match_pinocchio():
    """``jacobians`` and ``free_torques`` (eq. 10 without F, gravity Rᵢᵀ(0, 0, -g) in each
    leg frame) of the paper trajectory, every 10th sample, against Pinocchio."""
    config = paper()
    traj = dynamics.walk(config)
    R, hips = leg_rotations(), hip_positions(config)
    np.testing.assert_array_equal(traj.rotations, R)
    refs = [build_pinocchio(config.robot.leg, gravity=R[l].T @ [0.0, 0.0, -9.81]) for l in range(4)]
    worst = 0.0
    for n in range(0, len(traj), 10):
        for l in range(4):
            q, qd, qdd = traj.q[n, l], traj.qd[n, l], traj.qdd[n, l]
            np.testing.assert_allclose(traj.jacobians[n, l], refs[l].foot_jacobian(q), atol=1e-15)
            worst = max(worst, np.abs(traj.free_torques[n, l] - refs[l].rnea(q, qd, qdd)).max())
            np.testing.assert_allclose(traj.feet[n, l], R[l] @ refs[l].foot_position(q) + hips[l], atol=1e-15)
    print(f"\n  free torques vs Pinocchio along the paper gait: {worst:.1e} N m")
    assert worst < 1e-12


def test_wrench_total_weight_at_origin():
    config = paper()
    traj = dynamics.walk(config)
    m = 0.297 + 4 * (0.152 + 0.040 + 0.106)
    assert config.robot.total_mass == pytest.approx(m) == pytest.approx(1.489)
    np.testing.assert_allclose(traj.wrench, np.broadcast_to([0, 0, m * 9.81, 0, 0, 0], traj.wrench.shape), atol=1e-12)


def test_wrench_moments_about_the_centre_of_gravity():
    """``moment_about = "cog"``: M = r_cog × F with r_cog from link COMs by Pinocchio's FK."""
    config = paper(**{"wrench.moment_about": "cog"})
    traj = dynamics.walk(config)
    leg, R, hips = config.robot.leg, leg_rotations(), hip_positions(config)
    mass = config.robot.trunk_mass + 4 * leg.link_masses.sum()  # trunk COM at the origin
    ref = build_pinocchio(leg)
    for n in range(0, len(traj), 97):
        weighted = np.zeros(3)
        for l in range(4):
            pin.forwardKinematics(ref.model, ref.data, traj.q[n, l])
            for j in range(3):
                com_leg = ref.data.oMi[j + 1].act(ref.model.inertias[j + 1].lever)
                weighted += leg.link_masses[j] * (R[l] @ com_leg + hips[l])
        r_cog = weighted / mass
        F = np.array([0.0, 0.0, mass * 9.81])
        np.testing.assert_allclose(traj.wrench[n], np.r_[F, np.cross(r_cog, F)], atol=1e-12)
    assert np.abs(traj.wrench[:, 3:]).max() > 1e-3  # the legs' motion moves the COG
