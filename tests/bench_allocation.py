"""Allocation speed: pytest-benchmark cases, and a script that prints the ratios.

Not collected by default (the name is not test_*.py). Run either

    pytest tests/bench_allocation.py --benchmark-only
    python tests/bench_allocation.py            # medians and ratios, one run

Targets: the exact cone (``cone="cone"``) on qoco (the SOCP) or daqp (tangent planes)
>= 10x faster than on clarabel (the SOCP); qp-force / pyramid / 4 feet / daqp
``allocate()`` within 2x of a raw ``daqp.solve`` on the same matrices and >= 100x faster
than the same problem as a parametrised cvxpy problem solved by Clarabel; closed forms
batched over a 2000-sample 4-leg trajectory with 3 stance feet <= 5 us per instant
(numpy, graded included); one closed-form ``allocate()`` <= 25 us (each allocator's time
printed with its ratio to the raw daqp.solve sampled alternately with it).
"""

from __future__ import annotations

import math
import statistics
import time

import cvxpy as cp
import daqp
import numpy as np
import pytest

from footforce.allocation import (AllocationProblem, BatchProblem, available_solvers,
                                  get_allocator)
from footforce.benchmarks.baselines import daqp_form
from conftest import leg_jacobian, rz

FEET = np.array([[0.177, 0.203, -0.13], [0.177, -0.203, -0.13],
                 [-0.177, 0.203, -0.13], [-0.177, -0.203, -0.13]])
WRENCH = np.array([0.8, -0.3, 14.6, 0.05, -0.12, 0.02])
MU = 0.6


def four_foot_problem(rng=None):
    """A 4-foot instant with Jacobians and rates (random bent-knee angles)."""
    rng = rng or np.random.default_rng(0)
    J = np.array([leg_jacobian([rng.uniform(-0.3, 0.3), -0.6, -1.2]) for _ in range(4)])
    R = np.array([rz(math.pi / 2 if y > 0 else -math.pi / 2) for y in FEET[:, 1]])
    return AllocationProblem(FEET, WRENCH, jacobians=J, rotations=R,
                             joint_rates=rng.uniform(-1, 1, (4, 3)), mu=MU)


def trajectory(N=2000):
    """A 2000-sample 4-leg trajectory, always 3 stance feet, feet sliding back."""
    rng = np.random.default_rng(1)
    t = (np.arange(N) + 0.5) / N
    feet = np.repeat(FEET[None], N, axis=0)
    feet[..., 0] += 0.075 - 0.15 * ((t[:, None] * 4 + np.arange(4) / 4) % 1.0)
    stance = np.ones((N, 4), bool)
    stance[np.arange(N), (np.arange(N) * 4 // N)] = False
    q = np.stack([rng.uniform(-0.3, 0.3, (N, 4)), np.full((N, 4), -0.6),
                  np.full((N, 4), -1.2)], axis=-1)
    J = np.array([[leg_jacobian(q[k, i]) for i in range(4)] for k in range(N)])
    R = np.array([rz(math.pi / 2 if y > 0 else -math.pi / 2) for y in FEET[:, 1]])
    wrench = np.tile([0, 0, 14.6, 0, 0, 0.0], (N, 1))
    return BatchProblem(feet, stance, wrench, jacobians=J, rotations=R,
                        joint_rates=rng.uniform(-1, 1, (N, 4, 3)))


def slipping_problem():
    """The 4-foot problem with a diagonal push and a moment, mu = 0.25: every QP
    objective's pyramid answer leaves the exact cone on some foot (by 0.14-0.17 N)."""
    problem = four_foot_problem()
    return AllocationProblem(problem.feet, [1.2, 1.2, 14.6, 0.8, 0.8, 0.1],
                             jacobians=problem.jacobians, rotations=problem.rotations,
                             joint_rates=problem.joint_rates, mu=0.25)


def cvxpy_qp_force():
    """qp-force / pyramid as a parametrised (DPP) cvxpy problem: C and W parameters."""
    C, W = cp.Parameter((6, 12)), cp.Parameter(6)
    F = cp.Variable((4, 3))
    f = cp.reshape(F, 12, order="C")
    cons = [C @ f == W, F[:, 2] >= 0, cp.abs(F[:, 0]) <= MU * F[:, 2],
            cp.abs(F[:, 1]) <= MU * F[:, 2]]
    problem = cp.Problem(cp.Minimize(cp.sum_squares(f)), cons)
    C.value = AllocationProblem(FEET, WRENCH).equilibrium_matrix()
    W.value = WRENCH
    return problem


def median_time(fn, repeat=2000, warmup=50) -> float:
    """Median wall time of ``fn()`` [s]."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def paired_median_times(fn_a, fn_b, repeat=5000, warmup=50) -> tuple[float, float]:
    """Median wall times of ``fn_a()`` and ``fn_b()`` [s], sampled alternately so that a
    change of the machine's load weighs on both alike (their ratio is the number)."""
    for _ in range(warmup):
        fn_a()
        fn_b()
    a, b = [], []
    for _ in range(repeat):
        start = time.perf_counter()
        fn_a()
        middle = time.perf_counter()
        fn_b()
        a.append(middle - start)
        b.append(time.perf_counter() - middle)
    return statistics.median(a), statistics.median(b)


def raw_daqp(allocator, problem):
    """A raw ``daqp.solve`` of the QP ``allocator.allocate(problem)`` hands to DAQP: its
    ``build_qp`` (one-sided rows, a two-sided bound as two; allocate() solves it
    two-sided and normalised), as the timing harness's baseline takes it."""
    arguments = daqp_form(allocator.build_qp(problem))
    return lambda: daqp.solve(*arguments)


def versus_raw(allocator, problem):
    """(allocate, raw daqp.solve) callables on the very same matrices."""
    allocator.allocate(problem)
    return (lambda: allocator.allocate(problem)), raw_daqp(allocator, problem)


def hot_path():
    """(allocate, raw daqp.solve) of qp-force / pyramid / 4 feet / daqp."""
    return versus_raw(get_allocator("qp-force", solver="daqp", cone="pyramid"),
                      AllocationProblem(FEET, WRENCH, mu=MU))


def go1_walk():
    """Go1's walk (the preset's own gait) as a batch with mu = 0.6 and Go1's own torque
    limits (its URDF's effort limits)."""
    from footforce.benchmarks.problems import batch_problem
    from footforce.dynamics import load_config, walk
    config = load_config("go1")
    return batch_problem(walk(config), mu=MU, torque_limits=config.robot.torque_limits)


# ---- pytest-benchmark cases ---------------------------------------------------------

def test_qp_force_daqp_allocate(benchmark):
    allocate, _ = hot_path()
    benchmark(allocate)


def test_raw_daqp_solve(benchmark):
    _, raw = hot_path()
    benchmark(raw)


def test_cvxpy_clarabel_parametrised(benchmark):
    problem = cvxpy_qp_force()
    benchmark(lambda: problem.solve(solver=cp.CLARABEL))


@pytest.mark.parametrize("name", ["min-force", "min-torque", "min-power", "min-joule"])
def test_closed_form_batched(benchmark, name):
    batch = trajectory()
    allocator = get_allocator(name)
    benchmark(lambda: allocator.allocate_batch(batch))


@pytest.mark.parametrize("solver", available_solvers())
@pytest.mark.parametrize("name", ["qp-force", "qp-torque", "qp-power", "qp-joule"])
def test_qp_allocate(benchmark, name, solver):
    problem = four_foot_problem()
    allocator = get_allocator(name, solver=solver)
    benchmark(lambda: allocator.allocate(problem))


# ---- script -------------------------------------------------------------------------

def main() -> None:
    allocate, raw = hot_path()
    cvx = cvxpy_qp_force()
    t_alloc, t_raw = paired_median_times(allocate, raw)
    t_cvx = median_time(lambda: cvx.solve(solver=cp.CLARABEL), 200, 5)
    print("qp-force / pyramid / 4 feet (same run, medians)")
    print(f"  allocate() daqp        {t_alloc * 1e6:9.2f} us")
    print(f"  raw daqp.solve         {t_raw * 1e6:9.2f} us")
    print(f"  cvxpy + Clarabel (DPP) {t_cvx * 1e6:9.2f} us")
    print(f"  allocate / raw daqp    {t_alloc / t_raw:9.2f}   (target <= 2)")
    print(f"  cvxpy / allocate       {t_cvx / t_alloc:9.1f}   (target >= 100)")
    problem = four_foot_problem()
    print("\nmedian allocate() on a 4-foot problem [us]")
    names = ["qp-force", "qp-torque", "qp-power", "qp-joule"]
    print("  " + "solver".ljust(10) + "".join(n.rjust(11) for n in names))
    for solver in available_solvers():
        cells = []
        for name in names:
            allocator = get_allocator(name, solver=solver)
            cells.append(median_time(lambda: allocator.allocate(problem), 200, 5) * 1e6)
        print("  " + solver.ljust(10) + "".join(f"{c:11.1f}" for c in cells))
    print("\none allocate() on the 4-foot problem, each sampled alternately with the raw "
          "daqp.solve [us]")
    for name, options in [("qp-force", {"cone": "cone"}), ("min-force", {}),
                          ("min-torque", {}), ("min-power", {}), ("min-joule", {}),
                          ("min-abs-power", {})]:
        allocator = get_allocator(name, **options)
        t, t_raw = paired_median_times(lambda: allocator.allocate(problem), raw, 1000, 20)
        target = "   (target <= 25 us)" if name.startswith("min-") and name != "min-abs-power" else ""
        print(f"  {name + (':cone=cone' if options else ''):18s} {t * 1e6:8.1f}   "
              f"raw daqp {t_raw * 1e6:5.1f}   ratio {t / t_raw:6.2f}{target}")
    print("\nexact cone (cone='cone'): the SOCP on qoco and the tangent planes on daqp, "
          "each sampled alternately with the SOCP on clarabel, same problems (target <= "
          "0.1); dF = |F - F_clarabel|_inf / |F_clarabel|_inf")
    slipping = slipping_problem()
    for name in names:
        for label, case in [("4-foot problem", problem),
                            ("friction binding", slipping)]:
            socp = get_allocator(name, solver="clarabel", cone="cone")
            reference = socp.allocate(case).forces
            cells = []
            for solver in [s for s in ("qoco", "daqp") if s in available_solvers()]:
                exact = get_allocator(name, solver=solver, cone="cone")
                t, t_socp = paired_median_times(lambda: exact.allocate(case),
                                                lambda: socp.allocate(case), 300, 10)
                gap = np.abs(exact.allocate(case).forces - reference).max()
                cells.append(f"{solver} {t * 1e6:6.1f} us / {t_socp * 1e6:6.1f} us = "
                             f"{t / t_socp:5.3f} (dF {gap / np.abs(reference).max():.0e})")
            print(f"  {name:9s} {label:16s} " + "   ".join(cells))
    print("\nQP allocate() / raw daqp.solve on the same matrices, sampled alternately "
          "(target <= 2)")
    go1 = go1_walk()
    instant = go1.instant(len(go1) // 3)
    cases = [(name, "4-foot problem", problem) for name in names]
    cases += [(name, f"go1 walk, torque-limited, {instant.n_feet} feet", instant)
              for name in ["qp-force", "qp-torque", "qp-joule"]]
    for name, label, case in cases:
        allocate, raw_case = versus_raw(get_allocator(name, solver="daqp"), case)
        t, t_raw = paired_median_times(allocate, raw_case, 2000, 50)
        print(f"  {name:9s} {label:34s} {t * 1e6:7.2f} us   raw {t_raw * 1e6:6.2f} us   "
              f"ratio {t / t_raw:5.2f}")
    print(f"\nQP allocate_batch over go1's walk ({len(go1)} instants, torque-limited) per "
          "instant / allocate() of the same instants one by one (target <= 1.5)")
    problems = [go1.instant(k) for k in range(len(go1))]
    for name in ["qp-force", "qp-torque", "qp-joule"]:
        allocator = get_allocator(name, solver="daqp")
        batched, single = paired_median_times(
            lambda: allocator.allocate_batch(go1),
            lambda: [allocator.allocate(p) for p in problems], 15, 2)
        print(f"  {name:9s} batch {batched / len(go1) * 1e6:7.2f} us   one by one "
              f"{single / len(go1) * 1e6:7.2f} us   ratio {batched / single:5.2f}")
    batch = trajectory()
    print(f"\nclosed forms batched, {len(batch)} instants, 3 stance feet [us / instant]")
    for name in ["min-force", "min-torque", "min-power", "min-joule"]:
        allocator = get_allocator(name)
        t = median_time(lambda: allocator.allocate_batch(batch), 30, 3)
        print(f"  {name:11s} {t / len(batch) * 1e6:6.2f}   (target <= 5)")


if __name__ == "__main__":
    main()
