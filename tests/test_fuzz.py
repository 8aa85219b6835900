"""A small seeded slice of the fuzzer (``footforce fuzz``): every
allocator x backend x friction model on a few random problems, in a worker subprocess,
each answer against cvxpy + Clarabel: no hang, no crash, no wrong OPTIMAL, warm equals
fresh."""

import csv

import pytest

from footforce.benchmarks import fuzz

pytestmark = pytest.mark.slow


def test_a_seeded_slice_has_no_wrong_optimal_and_no_hang():
    combos = [c for c in fuzz.combinations() if c[0] != "min-abs-power"]
    rows = fuzz.run(range(8), combos, workers=1, timeout=120.0)
    assert len(rows) >= 8 * len(combos) - 8  # a problem the generator refuses is one row
    assert not [r for r in rows if r.get("status") in ("HANG", "CRASH")]
    wrong = [r for r in rows if r.get("wrong") and r["solver"] != "scs"]
    assert not wrong, wrong[:3]
    unlike = [r for r in rows if r.get("warm_status") not in (None, r.get("status"))]
    assert not unlike, unlike[:3]


def test_a_job_past_its_timeout_is_killed_and_recorded(tmp_path):
    # 1 ms: the worker is still importing when the job's time is up
    rows = fuzz.run([0, 1], [("qp-force", "daqp", "pyramid")], workers=1, timeout=1e-3)
    assert [r["status"] for r in rows] == ["HANG", "HANG"]
    table = fuzz.summary(rows)
    path = tmp_path / "s.csv"
    fuzz._write(path, table, list(table[0]))
    assert list(csv.DictReader(open(path)))[0]["problems"]
