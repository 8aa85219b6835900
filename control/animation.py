"""A GIF of a closed-loop walk: a matplotlib stick figure from the logged joint angles.

:func:`animate` takes a :class:`~footforce.control.simulation.SimulationResult` (or its ``steps``
DataFrame) and draws, per frame, a side view (x-z) and a top view (x-y) of the robot:

- the trunk box spanning the legs' first joints (``Lx x Ly``, the paper robot's hip
  spacing) by :data:`footforce.control.mujoco_model.TRUNK_THICKNESS` (the paper robot's
  MuJoCo trunk box), placed by the logged trunk pose ``x_m .. yaw_deg``;
- each leg as its three joints' origins and its foot frame (hip -> joint 2 -> knee ->
  foot), Pinocchio's forward kinematics of the robot's model at the logged joint angles
  ``L_q1_rad .. L_q3_rad``;
- feet in contact with the floor (measured, ``L_contact``) as filled dots, swing feet as
  open circles.

World frame as in the simulation: foot centres on the ground at z = 0, the trunk origin
at body height h. Frames are sampled from the steps at ``fps / speed`` per simulated
second (at most ``max_frames``, evenly spread) and written with
:class:`matplotlib.animation.PillowWriter` (pillow ships with matplotlib), atomically
like the reports. Only matplotlib and numpy are needed; MuJoCo is not (the figure is
drawn from the log, not re-simulated). GIF is the one format (:data:`FORMATS`): a video
would need ffmpeg, which is not a Python package; :func:`check_output` refuses any other
suffix, and an unwritable path, before anything is drawn.

``renderer="mujoco"`` instead replays the logged pose (trunk and joint angles) in the
MuJoCo model of the config and films it with MuJoCo's offscreen renderer
(:class:`mujoco.Renderer`, a camera following the trunk). That needs an OpenGL context
without a display: set ``MUJOCO_GL=egl`` (or ``osmesa``) *before* mujoco is first imported.
Where it fails (no GL), :func:`animate` warns and draws the stick figure instead.

Drawing uses a bare :class:`matplotlib.figure.Figure` (no pyplot), so it neither changes
the backend nor leaves figures open in a notebook.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from footforce.dynamics.config import LEG_NAMES, Config
from footforce.control.mujoco_model import TRUNK_THICKNESS
from footforce.dynamics.robot import Robot, pinocchio
from footforce.errors import ConfigError
from footforce.files import check_writable, write_atomic

RENDERERS = ("stick", "mujoco")
#: the file formats :func:`animate` writes, by suffix
FORMATS = (".gif",)
LEG_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")  # LF RF LH RH
#: the MuJoCo camera's distance [m] for a robot of CAMERA_BODY_HEIGHT [m] (the paper's), in proportion above it
CAMERA_DISTANCE, CAMERA_BODY_HEIGHT = 0.8, 0.13
POSE_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "roll_deg", "pitch_deg", "yaw_deg")
#: The box's 12 edges as pairs of corner indices (corners: bit 0 x, bit 1 y, bit 2 z).
_BOX_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]


def joint_columns(leg: str) -> list[str]:
    """The steps columns of one leg's joint angles, e.g. ``["LF_q1_rad", ...]``."""
    return [f"{leg}_q{j}_rad" for j in (1, 2, 3)]


def _trunk_rotations(steps: pd.DataFrame) -> Rotation:
    """World<-trunk rotations Rz(yaw) Ry(pitch) Rx(roll) of the logged ``roll_deg``,
    ``pitch_deg``, ``yaw_deg`` [deg], one per row of ``steps``."""
    return Rotation.from_euler("ZYX", steps[["yaw_deg", "pitch_deg", "roll_deg"]].to_numpy(float), degrees=True)


def with_time_in_seconds(steps: pd.DataFrame) -> pd.DataFrame:
    """``steps`` with its time column named ``t_s`` (a steps.csv written before the column
    had its unit calls it ``t``)."""
    return steps.rename(columns={"t": "t_s"}) if "t" in steps and "t_s" not in steps else steps


def stick_figure(steps: pd.DataFrame, config: Config, trunk_thickness: float = TRUNK_THICKNESS):
    """World points of the stick figure for every row of ``steps``.

    Returns ``(trunk, legs)``: trunk box corners (T, 8, 3) and leg chains hip, joint 2,
    knee, foot (T, 4, 4, 3) [m], world frame of the simulation.
    """
    steps = with_time_in_seconds(steps)
    missing = [c for c in POSE_COLUMNS + tuple(c for n in LEG_NAMES for c in joint_columns(n)) if c not in steps]
    if missing:
        raise ConfigError(
            f"steps lack the columns {missing[:4]}{' ...' if len(missing) > 4 else ''}: "
            "animate needs a SimulationResult (or its steps) with joint angles"
        )
    robot = config.robot
    pos = steps[["x_m", "y_m", "z_m"]].to_numpy(float)
    R = _trunk_rotations(steps).as_matrix()
    q = np.stack([steps[joint_columns(n)].to_numpy(float) for n in LEG_NAMES], axis=1)  # (T, 4, 3)
    chain_body = _leg_chains(robot, q)
    lx, ly = 2 * np.abs(robot.hips[:, :2]).max(axis=0)  # the box the legs' first joints span
    legs = np.einsum("tij,tlkj->tlki", R, chain_body) + pos[:, None, None, :]
    half = np.array([lx, ly, float(trunk_thickness)]) / 2
    corners = np.array([[(c >> k & 1) * 2 - 1 for k in range(3)] for c in range(8)]) * half  # (8, 3)
    trunk = np.einsum("tij,cj->tci", R, corners) + pos[:, None, :]
    return trunk, legs


def _leg_chains(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Body-frame points (T, 4, 4, 3) [m] of the robot's legs: the origins of each leg's
    three joints and its foot frame, for leg angles ``q`` (T, 4, 3), through Pinocchio."""
    pin = pinocchio()
    model = robot.model
    data = model.createData()
    out = np.zeros(q.shape[:2] + (4, 3))
    configuration = pin.neutral(model)
    for t, angles in enumerate(q):
        configuration[robot.q_index] = angles
        pin.framesForwardKinematics(model, data, configuration)
        for leg, (joints, frame) in enumerate(zip(robot.leg_joints, robot.foot_frames)):
            out[t, leg, :3] = [data.oMi[j].translation for j in joints]
            out[t, leg, 3] = data.oMf[frame].translation
    return out


def check_output(path: str | Path) -> Path:
    """``path`` if :func:`animate` can write it: ConfigError for a suffix not in
    :data:`FORMATS` (naming them), :class:`~footforce.benchmarks.reports.ReportError` for a
    path that cannot be written (e.g. below a file). Creates nothing."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ConfigError(f"cannot write an animation as {str(path)!r}: the format {path.suffix or '(no suffix)'} "
                          f"is not supported; supported: {', '.join(FORMATS)}")
    return check_writable(path, folder=False)


def _frame_rows(t: np.ndarray, fps: float, speed: float, max_frames: int | None) -> np.ndarray:
    """Row indices of the frames: one per 1/fps of playback, i.e. speed/fps simulated s."""
    duration = float(t[-1] - t[0]) if len(t) else 0.0
    n = max(1, int(math.floor(duration * fps / speed)) + 1)
    if max_frames is not None:
        n = min(n, max_frames)
    times = np.linspace(t[0], t[-1], n) if n > 1 else t[:1]
    return np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))


def animate(
    result_or_steps: Any,
    config: Config | str | None = None,
    path: str | Path = "walk.gif",
    fps: float = 25,
    *,
    speed: float = 1.0,
    max_frames: int | None = None,
    dpi: int = 80,
    title: str | None = None,
    renderer: str = "stick",
    size: tuple[int, int] = (640, 360),
) -> Path:
    """Write a stick-figure GIF of a closed-loop walk to ``path``; returns the path.

    Parameters
    ----------
    result_or_steps : a :class:`~footforce.control.simulation.SimulationResult` or its ``steps``
        DataFrame (with the joint-angle columns ``LF_q1_rad`` ...).
    config : the run's config (a Config or a preset name / TOML path); default the
        result's own (required with a bare DataFrame).
    path : the GIF to write (parent folders are created; :func:`check_output`).
    fps : frames per second of the GIF.
    speed : playback speed, simulated seconds per second of GIF (2 = twice as fast).
    max_frames : at most this many frames (evenly spread over the run); None = all.
    dpi : resolution of the frames.
    title : a title line (default: allocator and mu of a result).
    renderer : "stick" (matplotlib) or "mujoco" (offscreen renderer, falls back to the
        stick figure with a warning where no OpenGL context can be made).
    size : (width, height) in pixels of the MuJoCo frames (at most 960 x 540).

    Raises :class:`~footforce.errors.ConfigError` for missing columns, an empty run, an
    unsupported format or a bad ``fps``/``speed``/``max_frames``/``renderer``;
    :class:`~footforce.benchmarks.reports.ReportError` for a path that cannot be written.
    """
    path = check_output(path)
    steps = getattr(result_or_steps, "steps", result_or_steps)
    if not isinstance(steps, pd.DataFrame):
        raise ConfigError(f"animate needs a SimulationResult or its steps DataFrame, got {type(result_or_steps).__name__}")
    if config is None:
        config = getattr(result_or_steps, "config", None)
        if config is None:
            raise ConfigError("animate needs the config of the run when given a bare steps DataFrame")
    if not isinstance(config, Config):
        from footforce import dynamics

        config = dynamics.load_config(config)
    for name, value in (("fps", fps), ("speed", speed)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ConfigError(f"{name} must be a number > 0, got {value!r}")
    if max_frames is not None and (isinstance(max_frames, bool) or not isinstance(max_frames, (int, np.integer)) or max_frames < 1):
        raise ConfigError(f"max_frames must be a positive integer or None, got {max_frames!r}")
    if len(steps) == 0:
        raise ConfigError("animate: the run has no steps")
    if renderer not in RENDERERS:
        raise ConfigError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
    summary = getattr(result_or_steps, "summary", None)
    if title is None and summary:
        title = f"{summary.get('allocator', '')} at mu = {summary.get('mu', float('nan')):g}"

    steps = with_time_in_seconds(steps)
    t = steps["t_s"].to_numpy(float)
    rows = _frame_rows(t, float(fps), float(speed), max_frames)
    sub = steps.iloc[rows]
    if renderer == "mujoco":
        mu = float(summary.get("mu", 0.6)) if summary else 0.6
        try:
            return write_atomic(path, lambda tmp: _render_mujoco(sub, config, Path(tmp), fps, mu, size))
        except Exception as exc:  # no GL context (no display, no EGL/OSMesa): draw instead
            warnings.warn(f"MuJoCo's offscreen renderer failed ({type(exc).__name__}: {exc}); "
                          "drawing the stick figure instead", RuntimeWarning, stacklevel=2)
    return write_atomic(path, lambda tmp: _draw_stick(sub, config, Path(tmp), fps, dpi, title))


def _draw_stick(sub: pd.DataFrame, config: Config, path: Path, fps: float, dpi: int, title: str | None) -> Path:
    from matplotlib.animation import PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    trunk, legs = stick_figure(sub, config)
    contact = sub[[f"{n}_contact" for n in LEG_NAMES]].to_numpy(bool)

    # fixed limits over the whole walk, equal aspect in both views
    every = np.concatenate([trunk.reshape(-1, 3), legs.reshape(-1, 3)])
    lo, hi = every.min(axis=0), every.max(axis=0)
    pad = 0.03
    xlim = (lo[0] - pad, hi[0] + pad)
    ylim = (lo[1] - pad, hi[1] + pad)
    zlim = (min(lo[2], 0.0) - 0.01, hi[2] + pad)
    width = xlim[1] - xlim[0]
    fig_w = 8.0
    heights = [zlim[1] - zlim[0], ylim[1] - ylim[0]]
    fig_h = 0.85 * fig_w * sum(heights) / width + 1.2
    fig = Figure(figsize=(fig_w, fig_h), dpi=dpi)  # fixed margins: no layout engine, no redraw for it
    FigureCanvasAgg(fig)
    ax_side, ax_top = fig.subplots(2, 1, gridspec_kw={"height_ratios": heights, "hspace": 0.6 / fig_h * 2}, sharex=True)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.55 / fig_h, top=1 - 0.4 / fig_h)
    views = ((ax_side, 2, zlim, "z [m]", "side"), (ax_top, 1, ylim, "y [m]", "top"))
    artists = []
    for ax, axis, lim, label, view in views:
        ax.set_xlim(*xlim)
        ax.set_ylim(*lim)
        ax.set_aspect("equal")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if view == "side":
            ax.axhline(0.0, color="0.4", lw=1)  # foot centres on the floor
        box = [ax.plot([], [], color="0.2", lw=1.2)[0] for _ in _BOX_EDGES]
        chains = [ax.plot([], [], "-", color=c, lw=2, marker="o", ms=2.5, label=n)[0] for n, c in zip(LEG_NAMES, LEG_COLORS)]
        feet = [ax.plot([], [], "o", ms=7, mec=c, mfc=c)[0] for c in LEG_COLORS]
        artists.append((axis, box, chains, feet))
    ax_top.set_xlabel("x [m]")
    ax_top.legend(loc="upper left", ncol=4, fontsize=7, framealpha=0.7)
    text = ax_side.set_title("")

    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for k in range(len(sub)):
            for axis, box, chains, feet in artists:
                for line, (a, b) in zip(box, _BOX_EDGES):
                    line.set_data(trunk[k, [a, b], 0], trunk[k, [a, b], axis])
                for leg, (chain, foot) in enumerate(zip(chains, feet)):
                    chain.set_data(legs[k, leg, :, 0], legs[k, leg, :, axis])
                    foot.set_data(legs[k, leg, -1:, 0], legs[k, leg, -1:, axis])
                    foot.set_markerfacecolor(LEG_COLORS[leg] if contact[k, leg] else "none")
            stance = " ".join(n for n, c in zip(LEG_NAMES, contact[k]) if c)
            text.set_text(f"{title + ' - ' if title else ''}t = {sub['t_s'].iloc[k]:.2f} s, feet on the floor: {stance or '-'}")
            writer.grab_frame()
    return path


def _render_mujoco(sub: pd.DataFrame, config: Config, path: Path, fps: float, mu: float, size: tuple[int, int]) -> Path:
    """Replay the logged poses in the MuJoCo model and film them (raises where GL fails)."""
    from PIL import Image

    from footforce.control.mujoco_model import import_mujoco, load_model

    mujoco = import_mujoco()
    model = load_model(config, mu, warn_unphysical=False)
    names = config.robot.joint_names.ravel()
    joints = np.array([model.joint(str(n)).qposadr[0] for n in names])  # logged order -> qpos
    data = mujoco.MjData(model)
    width, height = (int(v) for v in size)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    # framed by the robot's size: 0.8 m for the paper robot's 0.13 m body height, as far again per as much more
    distance = CAMERA_DISTANCE * max(1.0, config.gait.body_height / CAMERA_BODY_HEIGHT)
    camera.distance, camera.azimuth, camera.elevation = distance, 125.0, -22.0
    pose = sub[["x_m", "y_m", "z_m"]].to_numpy(float)
    quats = _trunk_rotations(sub).as_quat(scalar_first=True)  # MuJoCo's order w, x, y, z
    q = sub[[c for n in LEG_NAMES for c in joint_columns(n)]].to_numpy(float)
    images = []
    with mujoco.Renderer(model, height, width) as gl:
        for k in range(len(sub)):
            data.qpos[:3], data.qpos[3:7], data.qpos[joints] = pose[k], quats[k], q[k]
            mujoco.mj_forward(model, data)
            camera.lookat[:] = [pose[k, 0], pose[k, 1], 0.5 * pose[k, 2]]
            gl.update_scene(data, camera)
            images.append(Image.fromarray(gl.render()))
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)), loop=0)
    return path
