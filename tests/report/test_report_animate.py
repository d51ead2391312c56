"""Top-down animation: frame count and size, and the pixels show the scene where it is."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import imageio_ffmpeg
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from loadshare.errors import ParameterError
from loadshare.report.animate import AnimationParams, TopDownRenderer, animate, frame_rows
from loadshare.report.plots import COLOR_OBSTACLE

SMALL = AnimationParams(fps=10.0, width_px=320, height_px=240, gif_fps=5.0, gif_width_px=160)
OBSTACLE_RGB = np.array(to_rgb(COLOR_OBSTACLE)) * 255.0


def _mp4_frames(path: Path) -> tuple[dict[str, Any], list[np.ndarray]]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(b, dtype=np.uint8).reshape(h, w, 3) for b in reader]
    return meta, frames


def _is_obstacle(rgb: np.ndarray, tol: float = 30.0) -> bool:
    return bool(np.abs(rgb.astype(float) - OBSTACLE_RGB).max() < tol)


def test_frame_i_shows_the_row_nearest_t0_plus_i_over_fps(frontal_run: Any) -> None:
    rows = frame_rows(frontal_run, fps=10.0)
    t = frontal_run["t_s"]
    assert len(rows) == int(np.floor((t[-1] - t[0]) * 10.0)) + 1 == 40
    np.testing.assert_allclose(t[rows], np.arange(40) / 10.0, atol=0.005 + 1e-12)
    assert len(frame_rows(frontal_run, fps=10.0, speed=2.0)) == 20


def test_animation_has_the_expected_number_of_frames_and_size(
    tmp_path: Path, frontal_dir: Path
) -> None:
    paths = animate(frontal_dir, params=SMALL)
    assert paths == {"mp4": frontal_dir / "topdown.mp4", "gif": frontal_dir / "topdown.gif"}
    meta, frames = _mp4_frames(paths["mp4"])
    assert tuple(meta["size"]) == (320, 240)
    assert meta["fps"] == pytest.approx(10.0)
    assert len(frames) == 40
    with Image.open(paths["gif"]) as gif:
        assert gif.size == (160, 120)
        assert gif.n_frames == 20  # every second frame
        assert gif.info["duration"] == 200
    assert sorted(p.name for p in frontal_dir.iterdir() if p.name.startswith(".")) == []


@pytest.mark.parametrize("follow", [True, False])
def test_frame_at_closest_approach_shows_the_obstacle_where_it_is(
    tmp_path: Path, frontal_run: Any, follow: bool
) -> None:
    # move the box off the centre line (+0.25 m in y) so that a mirrored frame would miss it
    meta = copy.deepcopy(dict(frontal_run.meta))
    meta["obstacles"][0]["center_m"][1] = 0.25
    arrays = dict(frontal_run.arrays)
    arrays["obstacle_positions_odom"] = arrays["obstacle_positions_odom"].copy()
    arrays["obstacle_positions_odom"][:, 0, 1] = 0.25
    run = dataclasses.replace(frontal_run, arrays=arrays, meta=meta)
    params = AnimationParams(fps=10.0, width_px=320, height_px=240, follow=follow, view_width_m=6.0)
    animate(run, gif=False, params=params, out_dir=tmp_path)
    _, frames = _mp4_frames(tmp_path / "topdown.mp4")
    rows = frame_rows(frontal_run, params.fps)
    k_close = int(np.argmin(frontal_run["clearance_m"]))
    i = int(np.argmin(np.abs(rows - k_close)))
    frame = frames[i]
    ob = run.meta["obstacles"][0]
    (cx, cy), (hx, hy, _) = ob["center_m"], ob["half_extents_m"]
    # the view box in closed form: following, centred on the base; else the whole scene
    pose = frontal_run["base_pose_odom"][rows[i]]
    renderer = TopDownRenderer(run, params)
    x0, x1, y0, y1 = renderer.view_box(int(rows[i]))
    if follow:
        assert (x0 + x1) / 2 == pytest.approx(pose[0]) and x1 - x0 == pytest.approx(6.0)
        assert (y1 - y0) == pytest.approx(6.0 * 240 / 320)

    def pixel(x: float, y: float) -> np.ndarray:
        col = int((x - x0) / (x1 - x0) * 320)
        row = int((y1 - y) / (y1 - y0) * 240)
        return frame[row, col]

    for fx, fy in ((0.0, 0.0), (0.5, 0.5), (-0.5, 0.5), (0.5, -0.5), (-0.5, -0.5)):
        assert _is_obstacle(pixel(cx + fx * hx, cy + fy * hy)), (fx, fy)
    # just outside the box on either side along y: not obstacle-coloured
    assert not _is_obstacle(pixel(cx, cy + hy + 0.15))
    assert not _is_obstacle(pixel(cx, cy - hy - 0.15))
    # the base footprint (dark grey) covers the base centre
    assert (
        frame[int((y1 - pose[1]) / (y1 - y0) * 240), int((pose[0] - x0) / (x1 - x0) * 320)].max()
        < 140
    )


def test_odd_frame_sizes_are_rejected_with_the_field_name() -> None:
    with pytest.raises(ParameterError, match="width_px"):
        AnimationParams(width_px=321)
