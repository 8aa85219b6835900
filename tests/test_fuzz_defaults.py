"""A seeded slice of the fuzzer on the default backends (daqp; the exact cone's default):
every robustly feasible problem solved, every reused allocator answering as a fresh one,
singular legs included (about one problem in five has a stretched leg or one at the
singular test's threshold). The full run is ``footforce.benchmarks.fuzz.run`` over 10^5
problems (docs/allocation.md, "Feasible means solved")."""

import numpy as np

from footforce.allocation import AllocationProblem, get_allocator
from footforce.benchmarks import fuzz
from footforce.errors import ProblemError

SEEDS = range(20000, 20300)


def test_the_slice_has_singular_legs_and_robustly_feasible_problems():
    """What the slice covers: the robust test is not vacuous, nor are the singular kinds."""
    kinds = [fuzz.draw(seed).kind for seed in SEEDS]
    assert sum("-stretched" in k for k in kinds) >= 20
    assert sum("-threshold" in k for k in kinds) >= 15
    drawn = fuzz.draw(next(s for s, k in zip(SEEDS, kinds) if "-stretched" in k and "feasible" in k))
    problem = AllocationProblem(**drawn.arrays)
    assert problem.singular_legs().any()
    np.testing.assert_allclose(problem.equilibrium_matrix() @ drawn.witness.ravel(),
                               problem.wrench, atol=1e-9 * problem.scale)


def test_robust_feasibility_is_judged_on_the_witness_with_a_margin():
    drawn = next(d for d in map(fuzz.draw, SEEDS) if d.witness is not None
                 and len(d.witness) == 4 and "fz_min" not in d.arrays
                 and "torque_limits" not in d.arrays and d.arrays["mu"] is not None)
    problem = AllocationProblem(**drawn.arrays)
    assert fuzz.robustly_feasible(problem, drawn.witness, "cone")
    tight = AllocationProblem(**{**drawn.arrays, "fz_min": drawn.witness[:, 2].min()})
    assert not fuzz.robustly_feasible(tight, drawn.witness, "pyramid")  # at a bound: no margin
    slippery = AllocationProblem(**{**drawn.arrays, "mu": drawn.arrays["mu"] / 2})
    assert not fuzz.robustly_feasible(slippery, drawn.witness, "pyramid")
    assert not fuzz.robustly_feasible(problem, None, "pyramid")


def test_defaults_solve_every_robustly_feasible_problem_and_reuse_equals_fresh():
    rows = fuzz.run(SEEDS, fuzz.default_combinations(), workers=1, timeout=120.0,
                    references=False)
    table = fuzz.summary(rows)
    assert not [r for r in rows if r.get("status") in ("HANG", "CRASH")]
    assert sum(r["robust"] for r in table) >= 2000
    unsolved = [r for r in rows if r.get("robust") and not fuzz.solved(r)]
    assert not unsolved, unsolved[:3]
    unlike = [r for r in rows if fuzz.reused_unlike_fresh(r)]
    assert not unlike, unlike[:3]


def test_a_reused_soft_allocator_answers_as_a_fresh_one_after_a_fuzzed_sequence():
    """The sequences the fuzzer's worker saw before two problems whose reused DAQP answer
    (warm-started) was 2 % and 20 % from a fresh one's, both certified: a soft QP is now
    solved from a cold start."""
    for spec, first, last in (("qp-force:equilibrium=soft", 1000, 1816),
                              ("qp-torque:equilibrium=soft", 2000, 2363)):
        reused = get_allocator(spec)
        for seed in range(first, last + 1):
            try:
                problem = AllocationProblem(**fuzz.draw(seed).arrays)
            except ProblemError:
                continue
            again = reused.allocate(problem)
        fresh = get_allocator(spec).allocate(problem)
        assert again.status is fresh.status
        np.testing.assert_array_equal(again.forces, fresh.forces)


def test_a_tally_in_chunks_adds_up_to_the_summary_of_the_whole_run():
    combos = [("qp-torque", "daqp", "pyramid"), ("qp-power:equilibrium=soft", "daqp", "pyramid")]
    whole = fuzz.summary(fuzz.run(range(30), combos, references=False))
    table, notable = fuzz.tally(range(30), combos, chunk=11, references=False)
    assert [r["problems"] for r in table] == [30, 30]
    for a, b in zip(whole, table):
        assert {k: a[k] for k in fuzz._COUNTS} == {k: b[k] for k in fuzz._COUNTS}
        assert a["solved_share"] == b["solved_share"]
    assert len(notable) == sum(r["unsolved_robust"] + r["warm_unlike_fresh"] for r in table)
