"""``footforce reproduce`` now against the version before the speed work, in one run.

Not collected by default (the name is not test_*.py). Run

    python tests/bench_reproduce.py [--rounds 3] [--before 4cdbd23] [--profile]

It exports the ``--before`` commit of this repository (``git archive``) into a temporary
folder laid out as the installed package (``footforce/{allocation,dynamics,benchmarks}``),
then runs ``python -m footforce.benchmarks.cli reproduce --out DIR -q`` on the default
preset with that tree first on ``PYTHONPATH`` and with this checkout: once each untimed
(compiling the export's bytecode, filling the file cache), then alternately, ``--rounds``
pairs (so a change of the machine's load weighs on both). It prints the median wall
times, their ratio and the median of the pairs' ratios (target: now / before <= 1/3), the
CPU time (user + system, the drawing process included) of each, and the load average
before and after. It then compares the outputs: the same files, every number of the
four CSVs (the largest difference per column and per allocator), the figures' sizes and
pixels. ``--profile`` adds a cProfile of one run of this checkout (the 25 functions with
the largest cumulative time).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
COMMAND = [sys.executable, "-m", "footforce.benchmarks.cli", "reproduce", "-q", "--out"]
TABLES = ("table3", "comparison", "forces", "torques")


def export(commit: str, into: Path) -> Path:
    """The package tree of ``commit`` under ``into`` (footforce/ with its three
    subpackages inside, as setuptools' package-dir installs them); returns the folder to
    put on PYTHONPATH."""
    raw = into / "raw"
    raw.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(raw)], input=archive, check=True)
    package = into / "site" / "footforce"
    shutil.copytree(raw / "footforce", package)
    for part in ("allocation", "dynamics", "benchmarks"):
        shutil.copytree(raw / part, package / part)
    return into / "site"


def run(out: Path, pythonpath: Path | None) -> tuple[float, float]:
    """Wall time and CPU time (user + system of the command and the processes it
    waited for) [s] of one ``footforce reproduce`` into ``out`` (a fresh folder)."""
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("PYTHONPATH", None)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([*COMMAND, str(out)], check=True, env=env, cwd=out.parent,
                   stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    now = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (now.ru_utime - used.ru_utime) + (now.ru_stime - used.ru_stime)


def compare(before: Path, now: Path) -> None:
    """Print how the outputs of the two runs differ (files, numbers, figure sizes)."""
    names_before, names_now = sorted(p.name for p in before.iterdir()), sorted(p.name for p in now.iterdir())
    print(f"files: {'the same' if names_before == names_now else 'DIFFER'} ({len(names_now)})")
    for table in TABLES:
        a, b = (pd.read_csv(d / f"{table}.csv", keep_default_na=False,  # empty cells: NaN
                            na_values=["", "nan", "NaN"])
                for d in (before, now))
        same = (before / f"{table}.csv").read_bytes() == (now / f"{table}.csv").read_bytes()
        print(f"{table}.csv: {a.shape[0]} rows, {'bytes equal' if same else 'bytes differ'}")
        if a.shape != b.shape or list(a.columns) != list(b.columns):
            print("  shapes or columns DIFFER")
            continue
        for column in a.columns:
            if a[column].dtype.kind == "f":
                x, y = a[column].to_numpy(), b[column].to_numpy()
                if not np.array_equal(np.isnan(x), np.isnan(y)):
                    print(f"  {column}: NaN in different places")
                    continue
                finite = np.isfinite(x)
                diff = np.abs(x[finite] - y[finite]).max(initial=0.0)
                if diff:
                    print(f"  {column}: max |difference| {diff:.3g}")
            elif not a[column].astype(str).equals(b[column].astype(str)):
                print(f"  {column}: text DIFFERS")
        if "allocator" in a.columns and table in ("forces", "torques"):
            numbers = [c for c in a.columns if c.endswith(("_N", "_Nm"))]
            for name, rows in a.groupby("allocator"):
                diff = np.abs(rows[numbers].to_numpy() - b.loc[rows.index, numbers].to_numpy()).max()
                print(f"    {name:14s} max |difference| {diff:.3g}")
    import matplotlib.image

    for png in sorted(now.glob("*.png")):
        old = before / png.name
        a, b = matplotlib.image.imread(old), matplotlib.image.imread(png)
        pixels = ("pixels equal" if a.shape == b.shape and np.array_equal(a, b) else
                  f"{np.mean(np.any(a != b, axis=-1)):.1%} of pixels differ"
                  if a.shape == b.shape else f"sizes {a.shape} and {b.shape}")
        print(f"{png.name}: {png.stat().st_size} bytes (before {old.stat().st_size}), {pixels}")


def profile(out: Path) -> None:
    """cProfile of one in-process run of this checkout's reproduce into ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    from footforce.benchmarks.reproduce import reproduce
    shutil.rmtree(out, ignore_errors=True)
    profiler = cProfile.Profile()
    profiler.runcall(reproduce, "paper", out=out, progress=False)
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats(25)
    print(text.getvalue())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="4cdbd23", help="the commit to compare with")
    parser.add_argument("--rounds", type=int, default=3, help="timed runs of each version")
    parser.add_argument("--profile", action="store_true", help="also profile this checkout")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="ff_bench_") as tmp:
        tmp = Path(tmp)
        tree = export(args.before, tmp / "before")
        run(tmp / "out_before", tree), run(tmp / "out_now", None)  # bytecode, file cache
        load = os.getloadavg()[0]
        times = {"before": [], "now": []}
        for _ in range(args.rounds):
            times["before"].append(run(tmp / "out_before", tree))
            times["now"].append(run(tmp / "out_now", None))
        (before, before_cpu), (now, now_cpu) = (
            (statistics.median(w for w, _ in times[k]), statistics.median(c for _, c in times[k]))
            for k in ("before", "now"))
        pairs = [n[0] / b[0] for b, n in zip(times["before"], times["now"])]
        print(f"footforce reproduce (paper preset), {args.rounds} runs each, alternately "
              f"(load average {load:.2f} before, {os.getloadavg()[0]:.2f} after)")
        for label, key, wall, cpu in ((f"before ({args.before})", "before", before, before_cpu),
                                      ("now", "now", now, now_cpu)):
            print(f"  {label + ':':17s} {wall:6.2f} s wall, {cpu:6.2f} s CPU   "
                  f"{[round(w, 2) for w, _ in times[key]]}")
        print(f"  now / before:     {now / before:6.3f} wall (pairs' median "
              f"{statistics.median(pairs):.3f}, {[round(r, 3) for r in pairs]}), "
              f"{now_cpu / before_cpu:.3f} CPU   (target <= 0.333)\n")
        compare(tmp / "out_before", tmp / "out_now")
        if args.profile:
            profile(tmp / "out_profile")


if __name__ == "__main__":
    main()
