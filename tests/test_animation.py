"""The walk as a GIF: a short closed-loop run, its joint angles logged, drawn as a stick figure."""

import os
import stat

import numpy as np
import pytest

from footforce.dynamics.config import LEG_NAMES
from footforce.control.mujoco_model import load_model
from footforce.errors import ConfigError

mujoco = pytest.importorskip("mujoco")
from PIL import Image  # noqa: E402

from footforce.control.animation import animate, joint_columns, stick_figure  # noqa: E402
from footforce.benchmarks.reports import ReportError  # noqa: E402
from footforce.control.simulation import simulate  # noqa: E402

pytestmark = [pytest.mark.sim, pytest.mark.slow, pytest.mark.filterwarnings("error::footforce.dynamics.leg.PhysicalConsistencyWarning")]


@pytest.fixture(scope="module")
def result():
    return simulate("paper", "qp-force", cycles=1, mu=0.6, progress=False)


def test_steps_log_joint_angles(result):
    columns = [c for name in LEG_NAMES for c in joint_columns(name)]
    assert columns[:3] == ["LF_q1_rad", "LF_q2_rad", "LF_q3_rad"]
    assert set(columns) <= set(result.steps.columns)
    # forward kinematics of the logged angles puts stance feet on the floor (foot centres at z = 0)
    trunk, legs = stick_figure(result.steps.iloc[::100], result.config)
    contact = result.steps.iloc[::100][[f"{n}_contact" for n in LEG_NAMES]].to_numpy(bool)
    assert abs(legs[..., -1, 2][contact]).max() < 2e-3
    assert abs(trunk[..., 2].mean(axis=1) - result.config.gait.body_height).max() < 2e-3


def test_stick_figure_is_mujocos_pose(result):
    """Reference: the logged pose set in the MuJoCo model (trunk orientation by MuJoCo's own
    Euler conversion, intrinsic z-y-x) and MuJoCo's forward kinematics: the stick figure's
    hip, joint-2, knee and foot points are the link bodies' origins and the foot site, its
    trunk corners those of the trunk box. Observed agreement ~1e-16 m."""
    steps = result.steps.iloc[::250]
    trunk, legs = stick_figure(steps, result.config)
    model = load_model(result.config, warn_unphysical=False)
    data = mujoco.MjData(model)
    box = model.geom("trunk_collision0")  # the trunk box, the paper robot's collision shape
    corners = np.array([[(c >> k & 1) * 2 - 1 for k in range(3)] for c in range(8)]) * box.size  # (8, 3)
    for k, (_, row) in enumerate(steps.iterrows()):
        data.qpos[:3] = row[["x_m", "y_m", "z_m"]].to_numpy(float)
        mujoco.mju_euler2Quat(data.qpos[3:7], np.radians(row[["yaw_deg", "pitch_deg", "roll_deg"]].to_numpy(float)), "zyx")
        data.qpos[7:] = row[[c for n in LEG_NAMES for c in joint_columns(n)]].to_numpy(float)
        mujoco.mj_kinematics(model, data)
        for leg, name in enumerate(LEG_NAMES):
            chain = [data.body(f"{name}_q{j}_body").xpos for j in (1, 2, 3)] + [data.site(f"{name}_foot").xpos]
            np.testing.assert_allclose(legs[k, leg], chain, rtol=0, atol=1e-12)
        xpos, xmat = data.geom("trunk_collision0").xpos, data.geom("trunk_collision0").xmat.reshape(3, 3)
        np.testing.assert_allclose(trunk[k], xpos + corners @ xmat.T, rtol=0, atol=1e-12)


def test_animate_writes_a_gif(result, tmp_path):
    umask = os.umask(0o022)
    try:
        path = animate(result, path=tmp_path / "walk.gif", fps=10, max_frames=6)
    finally:
        os.umask(umask)
    assert path.read_bytes()[:6] == b"GIF89a"
    assert stat.S_IMODE(path.stat().st_mode) == 0o644 and [p.name for p in tmp_path.iterdir()] == ["walk.gif"]
    with Image.open(path) as gif:
        assert gif.n_frames == 6  # max_frames of a 4 s run at 10 fps (41 frames)


def test_animation_output_checked_before_drawing(result, tmp_path):
    with pytest.raises(ConfigError, match=r"\.mp4 is not supported; supported: \.gif"):
        animate(result, path=tmp_path / "walk.mp4")
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.raises(ReportError, match="a-file"):
        animate(result, path=blocker / "walk.gif")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_animate_bad_input(result, tmp_path):
    with pytest.raises(ConfigError, match="config"):
        animate(result.steps, None, tmp_path / "x.gif")
    with pytest.raises(ConfigError, match="joint angles"):
        animate(result.steps.drop(columns="LF_q1_rad"), result.config, tmp_path / "x.gif")
    with pytest.raises(ConfigError, match="fps"):
        animate(result, path=tmp_path / "x.gif", fps=0)


def test_cli_simulate_animate(result, tmp_path, monkeypatch):
    from footforce.control import simulation as closed_loop
    from footforce.benchmarks.cli import main

    short = closed_loop.SimulationResult(result.steps.iloc[:300], result.summary, result.config)  # 0.3 s: 8 frames
    monkeypatch.setattr(closed_loop, "simulate", lambda *args, **kwargs: short)
    gif = tmp_path / "walk.gif"
    assert main(["--quiet", "simulate", "--cycles", "1", "--out", str(tmp_path), "--animate", str(gif)]) == 0
    assert (tmp_path / "steps.csv").exists() and gif.read_bytes()[:6] == b"GIF89a"
