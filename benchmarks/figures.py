"""Figures: the paper's Figures 5-10 analogues (feet forces and joint torques over one
cycle, one figure per approach): :func:`plot_foot_forces` and :func:`plot_joint_torques`
write a PNG and return its path, :func:`plot_legs` draws several figures described by
:func:`foot_forces` and :func:`joint_torques` and returns their paths. The backend is the caller's choice (the CLI sets Agg; a notebook keeps its
inline backend). The per-leg figures have fixed margins (no layout engine: one draw per
figure), and several drawn together share one canvas (:func:`plot_legs`); pyplot is
imported by the first figure, or by :func:`prepare` (a quarter of a second that
``reproduce`` spends in its drawing process while it walks the cycle)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from footforce.benchmarks.reports import write_atomic
from footforce.dynamics import LEG_NAMES


def prepare() -> None:
    """Import pyplot (a quarter of a second): a drawing process's first work, done while
    what it will draw is still being computed."""
    import matplotlib.pyplot  # noqa: F401


def _shade_stance(ax, t: np.ndarray, stance: np.ndarray) -> None:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], stance.astype(int), [0]])))
    for start, stop in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[start], t[stop - 1], color="0.92", zorder=0, lw=0)


class LegPlot(NamedTuple):
    """One per-leg figure: ``values`` (N, 4, 3) over the cycle, one line per component
    (``labels``), the y axis' ``ylabel`` with its unit, the ``title``, the PNG's ``path``."""

    values: np.ndarray
    labels: tuple[str, ...]
    ylabel: str
    title: str
    path: Path


def foot_forces(forces: np.ndarray, title: str, path: str | Path) -> LegPlot:
    """The figure of body-frame ground reaction forces (N, 4, 3) [N] per leg."""
    return LegPlot(forces, ("$f_x$", "$f_y$", "$f_z$"), "force [N]", title, Path(path))


def joint_torques(torques: np.ndarray, title: str, path: str | Path) -> LegPlot:
    """The figure of eq. (10) joint torques (N, 4, 3) [N m] per leg."""
    return LegPlot(torques, (r"$\tau_1$", r"$\tau_2$", r"$\tau_3$"), "torque [N m]", title,
                   Path(path))


def plot_legs(trajectory, plots: Iterable[LegPlot]) -> list[Path]:
    """Write each of ``plots`` over ``trajectory``'s cycle (one panel per leg, its stance
    shaded) and return their paths. The figures share one canvas: its axes, ticks and
    shading are made once, and each figure's lines, labels and legend replace the last
    one's (the same pixels as a figure of its own, at a fraction of the work)."""
    import matplotlib.pyplot as plt

    # not sharex: every panel spans the same t anyway, and shared axes would measure
    # each other's tick labels on every draw; the upper panels' x labels hidden instead
    fig, axes = plt.subplots(4, 1, figsize=(8, 9))
    fig.subplots_adjust(left=0.11, right=0.985, bottom=0.055, top=0.965, hspace=0.08)
    for leg, ax in enumerate(axes):
        _shade_stance(ax, trajectory.t, trajectory.stance[:, leg])
        ax.grid(alpha=0.3)
        ax.tick_params(labelbottom=leg == len(axes) - 1)
    axes[-1].set_xlabel("time [s]")
    paths = []
    try:
        for plot in plots:
            lines = []
            for leg, ax in enumerate(axes):
                ax.set_prop_cycle(None)  # each figure's lines in the first colours
                for c, label in enumerate(plot.labels):
                    lines += ax.plot(trajectory.t, plot.values[:, leg, c], label=label, lw=1.2)
                ax.set_ylabel(f"{LEG_NAMES[leg]}\n{plot.ylabel}")
            legend = axes[0].legend(ncol=len(plot.labels), loc="upper right", fontsize=8)
            axes[0].set_title(f"{plot.title}  (grey: stance)")
            write_atomic(plot.path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
            paths.append(plot.path)
            for artist in [*lines, legend]:
                artist.remove()
            for ax in axes:  # the data limits of the shading alone, for the next lines
                ax.relim()
    finally:
        plt.close(fig)
    return paths


def plot_foot_forces(trajectory, forces: np.ndarray, title: str, path: str | Path) -> Path:
    """Body-frame ground reaction forces (N, 4, 3) [N] per leg over one cycle."""
    return plot_legs(trajectory, [foot_forces(forces, title, path)])[0]


def plot_joint_torques(trajectory, torques: np.ndarray, title: str, path: str | Path) -> Path:
    """Eq. (10) joint torques (N, 4, 3) [N m] per leg over one cycle."""
    return plot_legs(trajectory, [joint_torques(torques, title, path)])[0]
