"""3D MuJoCo video: offscreen on the CPU, non-blank frames of the requested size."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import imageio_ffmpeg
import numpy as np
import pytest

from loadshare.errors import LoadshareError
from loadshare.report.render3d import RenderParams, render


def _frames(path: Path) -> tuple[tuple[int, int], list[np.ndarray]]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return (w, h), [np.frombuffer(b, dtype=np.uint8).reshape(h, w, 3) for b in reader]


def test_3d_render_writes_non_blank_frames_of_the_expected_size(frontal_dir: Path) -> None:
    params = RenderParams(width_px=160, height_px=120, fps=2.0)
    out = render(frontal_dir, params=params)
    assert out == frontal_dir / "render.mp4"
    size, frames = _frames(out)
    assert size == (160, 120)
    assert len(frames) == 8  # ⌊3.99 s · 2 fps⌋ + 1
    for f in frames:
        assert f.std() > 10.0  # a black or uniform frame means mj_forward or the GL context failed
        assert len(np.unique(f.reshape(-1, 3) // 32, axis=0)) > 5
    assert not [p for p in frontal_dir.iterdir() if p.name.startswith(".")]


def test_3d_render_from_a_fixed_camera_shows_the_robot_moving(
    frontal_dir: Path, tmp_path: Path
) -> None:
    params = RenderParams(width_px=160, height_px=120, fps=1.0, follow=False)
    _, frames = _frames(render(frontal_dir, params=params, out=tmp_path / "fixed.mp4"))
    # the robot drove 2.2 m toward the box: first and last frames differ over a large area
    changed = np.abs(frames[0].astype(int) - frames[-1].astype(int)).max(axis=2) > 40
    assert changed.mean() > 0.03


def test_3d_replay_puts_the_recorded_state_into_the_model(frontal_run: Any) -> None:
    import mujoco

    from loadshare.report.render3d import Replay

    replay = Replay(frontal_run)
    k = len(frontal_run["t_s"]) - 1
    replay.set_row(k)
    s, d = replay.sim, replay.data
    np.testing.assert_allclose(d.qpos[s.base_qpos], frontal_run["base_pose_odom"][k])
    np.testing.assert_allclose(d.qpos[s.arm_qpos], frontal_run["joint_positions_rad"][k])
    # mj_forward ran: the base body is where the recording says
    np.testing.assert_allclose(
        d.xpos[s.body["base_link"]][:2], frontal_run["base_pose_odom"][k, :2], atol=1e-9
    )
    np.testing.assert_allclose(
        d.mocap_pos[s.mocap_hand], frontal_run["human_hand_position_odom"][k]
    )
    assert mujoco.mj_name2id(replay.model, mujoco.mjtObj.mjOBJ_GEOM, "obstacle/box") >= 0


def test_render_of_a_folder_without_a_run_names_the_folder(tmp_path: Path) -> None:
    with pytest.raises(LoadshareError, match=r"no recording\.npz"):
        render(tmp_path)


def test_render_reports_every_backend_that_failed(frontal_dir: Path) -> None:
    with pytest.raises(LoadshareError, match="nosuchgl"):
        render(
            frontal_dir,
            params=RenderParams(width_px=32, height_px=32, fps=1.0),
            backends=("nosuchgl",),
        )
