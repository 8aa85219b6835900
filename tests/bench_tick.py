"""The control tick: building the next problem and allocating it, in a real 1 kHz loop.

Not collected by pytest (the name is not test_*.py). Run

    python tests/bench_tick.py            # the full schedule, 3000 ticks per frame
    python tests/bench_tick.py --scale 0.5

The loop is examples/balance_in_mujoco.py's (the Go1 in MuJoCo: stand, a 40 N push,
weight shift, a foot lifted), driven by qp-force; every tick the builder
(:class:`footforce.control.MujocoProblemBuilder`) makes one problem from the MuJoCo
state, and each allocator below allocates that same problem (in turn, the order
rotated every tick; only qp-force's torques are applied). Per allocator, medians over
the ticks [us]: ``build`` (the builder's call: MuJoCo read, problem made),
``allocate``, ``both`` (their sum per tick) and ``both / allocate``; ``construct`` is the
same problem built by the constructor from its arrays (every check, what a hand-written
glue pays at the least), ``update`` the problem part of the build alone (its numbers
through :meth:`AllocationProblem.update`), with ``(update + allocate) / allocate``.
Run in the world frame (default normals, fixed) and in the trunk frame (the normals,
R^T z, new every tick); ``trunk / world`` compares each allocator's ``both``.

Targets: ``both / allocate`` <= 1.3; ``trunk / world`` <= 1.2.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

from footforce.allocation import AllocationProblem, get_allocator

ALLOCATORS = ("qp-force", "qp-torque", "min-force", "qp-force:equilibrium=soft")
DRIVER = "qp-force"  # its torques are applied: it balances the robot through the schedule


def _example():
    path = Path(__file__).parents[1] / "examples" / "balance_in_mujoco.py"
    spec = importlib.util.spec_from_file_location("balance_in_mujoco", path)
    module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _construct(problem: AllocationProblem) -> AllocationProblem:
    """``problem`` again through the constructor (every field checked)."""
    return AllocationProblem(
        problem.feet, problem.wrench, jacobians=problem.jacobians, joint_rates=problem.joint_rates,
        free_torques=problem.free_torques, mu=problem.mu, fz_min=problem.fz_min,
        fz_max=problem.fz_max, torque_limits=problem.torque_limits, normals=problem.normals)


def _update(problem: AllocationProblem, frame: str) -> AllocationProblem:
    """``problem``'s numbers through :meth:`AllocationProblem.update` (the problem part
    of the builder's call, without reading MuJoCo), as the builder passes them."""
    normals = {"normals": problem.normals} if frame == "trunk" else {}
    return problem.update(problem.feet, problem.wrench, jacobians=problem.jacobians,
                          joint_rates=problem.joint_rates, free_torques=problem.free_torques,
                          **normals)


def measure(frame: str, scale: float) -> dict[str, dict[str, float]]:
    """Medians [us] per allocator of one run of the loop in ``frame``."""
    example = _example()
    balance = example.Balance(scale, frame=frame)
    builder, data = balance.builder, balance.data
    allocators = {spec: get_allocator(spec) for spec in ALLOCATORS}
    build, construct, update = [], [], []
    allocate = {spec: [] for spec in ALLOCATORS}
    not_ok = dict.fromkeys(ALLOCATORS, 0)
    order = list(ALLOCATORS)
    for tick in range(balance.ticks):
        t = tick * example.CONTROL_DT
        stance, wrench = balance.inputs(t)
        start = time.perf_counter()
        problem = builder.problem(data, stance, wrench)
        build.append(time.perf_counter() - start)
        start = time.perf_counter()
        _construct(problem)
        construct.append(time.perf_counter() - start)
        start = time.perf_counter()
        _update(problem, frame)
        update.append(time.perf_counter() - start)
        results = {}
        order.append(order.pop(0))
        for spec in order:
            start = time.perf_counter()
            results[spec] = allocators[spec].allocate(problem)
            allocate[spec].append(time.perf_counter() - start)
            not_ok[spec] += not results[spec].status.ok
        balance.apply(results[DRIVER], t)
    build, update = np.array(build) * 1e6, np.array(update) * 1e6
    table = {}
    for spec in ALLOCATORS:
        alone = np.array(allocate[spec]) * 1e6
        table[spec] = {"build": float(np.median(build)), "construct": float(np.median(construct) * 1e6),
                       "update": float(np.median(update)), "allocate": float(np.median(alone)),
                       "both": float(np.median(build + alone)),
                       "update_both": float(np.median(update + alone)),
                       "not_ok": not_ok[spec], "ticks": balance.ticks}
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0, help="the schedule's length times this")
    args = parser.parse_args()
    tables = {frame: measure(frame, args.scale) for frame in ("world", "trunk")}
    print("| frame | allocator | build | construct | update | allocate | both | both / allocate "
          "| (update + allocate) / allocate | trunk / world | not OPTIMAL |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for frame, table in tables.items():
        for spec, row in table.items():
            versus = row["both"] / tables["world"][spec]["both"]
            print(f"| {frame} | {spec} | {row['build']:.1f} | {row['construct']:.1f} | "
                  f"{row['update']:.1f} | {row['allocate']:.1f} | {row['both']:.1f} | "
                  f"{row['both'] / row['allocate']:.2f} | {row['update_both'] / row['allocate']:.2f} | "
                  f"{f'{versus:.2f}' if frame == 'trunk' else '-'} | {row['not_ok']} |")
    print(f"medians over {tables['world'][ALLOCATORS[0]]['ticks']} ticks per frame [us]; "
          "targets both / allocate <= 1.3, trunk / world <= 1.2")


if __name__ == "__main__":
    main()
