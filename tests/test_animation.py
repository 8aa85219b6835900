"""The walk as a GIF: a short closed-loop run, its joint angles logged, drawn as a stick figure."""

import pytest

from dynamics.config import LEG_NAMES
from footforce.errors import ConfigError

pytest.importorskip("mujoco")
from PIL import Image  # noqa: E402

from benchmarks.animation import animate, joint_columns, stick_figure  # noqa: E402
from benchmarks.closed_loop import simulate  # noqa: E402

pytestmark = [pytest.mark.sim, pytest.mark.filterwarnings("error::dynamics.leg.PhysicalConsistencyWarning")]


@pytest.fixture(scope="module")
def result():
    return simulate("paper", "min-force", cycles=1, mu=0.6, progress=False)


def test_steps_log_joint_angles(result):
    columns = [c for name in LEG_NAMES for c in joint_columns(name)]
    assert columns[:3] == ["LF_q1_rad", "LF_q2_rad", "LF_q3_rad"]
    assert set(columns) <= set(result.steps.columns)
    # forward kinematics of the logged angles puts stance feet on the floor (foot centres at z = 0)
    trunk, legs = stick_figure(result.steps.iloc[::100], result.config)
    contact = result.steps.iloc[::100][[f"{n}_contact" for n in LEG_NAMES]].to_numpy(bool)
    assert abs(legs[..., -1, 2][contact]).max() < 2e-3
    assert abs(trunk[..., 2].mean(axis=1) - result.config.gait.body_height).max() < 2e-3


def test_animate_writes_a_gif(result, tmp_path):
    path = animate(result, path=tmp_path / "walk.gif", fps=10, max_frames=6)
    assert path.read_bytes()[:6] == b"GIF89a"
    with Image.open(path) as gif:
        assert gif.n_frames > 1


def test_animate_bad_input(result, tmp_path):
    with pytest.raises(ConfigError, match="config"):
        animate(result.steps, None, tmp_path / "x.gif")
    with pytest.raises(ConfigError, match="joint angles"):
        animate(result.steps.drop(columns="LF_q1_rad"), result.config, tmp_path / "x.gif")
    with pytest.raises(ConfigError, match="fps"):
        animate(result, path=tmp_path / "x.gif", fps=0)


def test_cli_simulate_animate(result, tmp_path, monkeypatch):
    from benchmarks import closed_loop
    from benchmarks.cli import main

    short = closed_loop.SimulationResult(result.steps.iloc[:300], result.summary, result.config)  # 0.3 s: 8 frames
    monkeypatch.setattr(closed_loop, "simulate", lambda *args, **kwargs: short)
    gif = tmp_path / "walk.gif"
    assert main(["--quiet", "simulate", "--cycles", "1", "--out", str(tmp_path), "--animate", str(gif)]) == 0
    assert (tmp_path / "steps.csv").exists() and gif.read_bytes()[:6] == b"GIF89a"
