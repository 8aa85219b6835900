"""Convex-MPC speed: the solve time per call of a 10-step horizon on the default backend
(daqp), beside qp-force's ``allocate()`` on one instant (4 feet, pyramid, daqp) as the
baseline, the two sampled alternately in one run.

Not collected by default (the name is not test_*.py). Run either

    pytest tests/bench_mpc.py --benchmark-only
    python tests/bench_mpc.py [--calls 2000]    # median and p99 per call, and the ratio

"ratio" is the MPC's median over the baseline's; "cpu" the MPC's process time per call
(what a loaded machine's wall time hides); "cold" the same horizons solved without the
warm start. Target: <= 1 ms median per MPC solve (validation, the condensed QP, the
certified daqp solve, the prediction). The horizons are a trot (a 0.5 s cycle, dt = 1/16
of it), each call one step on from the last (the warm start's case), the state jittered
per call: "free" at mu = 0.6 going straight on (no constraint binds), "binding" at mu =
0.3 with fz <= 70 N and a reference 1 m/s sideways from rest (the share of stance cells
where friction binds is printed), and "cone", the same under the exact friction cone (on
its default backend, qoco).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from footforce.allocation import AllocationProblem, get_allocator
from footforce.control import ConvexMPC

MASS = 12.0
INERTIA = np.diag([0.05, 0.2, 0.22])
HIPS = np.array([[0.19, 0.11, -0.3], [0.19, -0.11, -0.3], [-0.19, 0.11, -0.3],
                 [-0.19, -0.11, -0.3]])
CYCLE = 0.5
STEPS = 10
SCENARIOS = {"free": dict(mu=0.6, fz_max=150.0, vy=0.0),
             "binding": dict(mu=0.3, fz_max=70.0, vy=1.0),
             "cone": dict(mu=0.3, fz_max=70.0, vy=1.0, cone="cone")}
#: the baseline: one instant's allocation (bench_allocation.py's)
FEET = np.array([[0.177, 0.203, -0.13], [0.177, -0.203, -0.13],
                 [-0.177, 0.203, -0.13], [-0.177, -0.203, -0.13]])
WRENCH = np.array([0.8, -0.3, 14.6, 0.05, -0.12, 0.02])


def horizons(count: int, vy: float, seed: int = 0):
    """``count`` trot horizons (state, reference, schedule, feet), each one step on."""
    rng = np.random.default_rng(seed)
    mpc_dt = CYCLE / 16
    phases = (np.arange(count + STEPS)[:, None] + np.array([0, 8, 8, 0])) % 16 < 8
    out = []
    for call in range(count):
        state = np.zeros(12)
        state[5], state[9] = 0.3, 0.5  # the reference asks for vy from rest sideways
        state += rng.normal(0.0, 0.01, 12)
        reference = np.zeros((STEPS, 12))
        reference[:, 3] = state[3] + 0.5 * mpc_dt * np.arange(1, STEPS + 1)
        reference[:, 4] = state[4] + vy * mpc_dt * np.arange(1, STEPS + 1)
        reference[:, 5] = 0.3
        reference[:, 6:9] = 0.0
        reference[:, 9], reference[:, 10], reference[:, 11] = 0.5, vy, 0.0
        feet = np.broadcast_to(HIPS, (STEPS, 4, 3)).copy()
        out.append((state, reference, phases[call:call + STEPS], feet))
    return out


def controller(scenario: str) -> ConvexMPC:
    options = SCENARIOS[scenario]
    return ConvexMPC(MASS, INERTIA, steps=STEPS, cycle_time=CYCLE, mu=options["mu"],
                     fz_max=options["fz_max"], cone=options.get("cone", "pyramid"))


def test_mpc_solve(benchmark):
    mpc, cases = controller("binding"), horizons(64, SCENARIOS["binding"]["vy"])
    calls = iter(range(10 ** 9))
    benchmark(lambda: mpc.solve(*cases[next(calls) % len(cases)]))


def test_allocate_baseline(benchmark):
    allocator = get_allocator("qp-force", solver="daqp")
    benchmark(allocator.allocate, AllocationProblem(FEET, WRENCH, mu=0.6))


def measure(scenario: str, calls: int) -> dict:
    """Per-call times [us] of the MPC (warm: each solve from the last plan), of the same
    horizons solved cold (a second controller reset before each solve) and of the
    baseline, sampled alternately."""
    mpc, cases = controller(scenario), horizons(calls, SCENARIOS[scenario]["vy"])
    cold = controller(scenario)
    allocator = get_allocator("qp-force", solver="daqp")
    problem = AllocationProblem(FEET, WRENCH, mu=0.6)
    mpc_times, cpu_times, cold_times, base_times = [], [], [], []
    statuses, binding = set(), []
    for case in cases:
        start, cpu = time.perf_counter(), time.process_time()
        result = mpc.solve(*case)
        mpc_times.append(time.perf_counter() - start)
        cpu_times.append(time.process_time() - cpu)
        cold.reset()
        start = time.perf_counter()
        cold.solve(*case)
        cold_times.append(time.perf_counter() - start)
        start = time.perf_counter()
        allocator.allocate(problem)
        base_times.append(time.perf_counter() - start)
        statuses.add(result.status.name)
        plan, stance = result.plan, case[2]
        tangential = (np.hypot(plan[..., 0], plan[..., 1]) if "cone" in SCENARIOS[scenario]
                      else np.abs(plan[..., :2]).max(axis=-1))
        mu = SCENARIOS[scenario]["mu"]
        binding.append(np.mean(tangential[stance] >= mu * plan[..., 2][stance] - 1e-6))
    return dict(mpc=np.array(mpc_times) * 1e6, cpu=np.array(cpu_times) * 1e6,
                cold=np.array(cold_times) * 1e6,
                base=np.array(base_times) * 1e6,
                statuses=statuses, binding=float(np.mean(binding)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=2000)
    calls = parser.parse_args().calls
    print(f"{calls} calls each, {STEPS}-step horizon, dt = {CYCLE / 16:g} s, daqp (cone: "
          "qoco); "
          "baseline: qp-force allocate(), 4 feet, one instant")
    print(f"{'scenario':<9} {'mpc median':>11} {'mpc p99':>9} {'cpu median':>11} "
          f"{'cold median':>12} "
          f"{'base median':>12} {'base p99':>9} {'ratio':>7} {'binding':>8}  statuses")
    for scenario in SCENARIOS:
        times = measure(scenario, calls)
        mpc, base = times["mpc"], times["base"]
        print(f"{scenario:<9} {statistics.median(mpc):9.0f}us {np.percentile(mpc, 99):7.0f}us "
              f"{statistics.median(times['cpu']):9.0f}us "
              f"{statistics.median(times['cold']):10.0f}us {statistics.median(base):10.0f}us "
              f"{np.percentile(base, 99):7.0f}us "
              f"{statistics.median(mpc) / statistics.median(base):6.1f}x "
              f"{times['binding']:7.0%}  "
              f"{','.join(sorted(times['statuses']))}")
    print("target: MPC median <= 1000 us")


if __name__ == "__main__":
    main()
