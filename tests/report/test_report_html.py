"""HTML reports open in headless Chromium: all images loaded, no console error, nothing external."""

from __future__ import annotations

import io
import re
import shutil
from pathlib import Path
from typing import Any

import pytest
from PIL import Image

from loadshare.errors import InputError
from loadshare.report.animate import AnimationParams, animate
from loadshare.report.html import report

EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["'](?!data:|#)([^"']+)["']""", re.IGNORECASE)


def _small_animation(run_dir: Path) -> None:
    animate(
        run_dir,
        params=AnimationParams(fps=5.0, width_px=160, height_px=120, gif_fps=5.0, gif_width_px=160),
    )


def test_run_report_renders_in_chromium_with_all_images_and_no_console_error(
    browser: Any, frontal_dir: Path, tmp_path: Path
) -> None:
    _small_animation(frontal_dir)
    page = report(frontal_dir)
    assert page == frontal_dir / "report.html"
    check = browser.check(page)
    shot = tmp_path / "report.png"
    shot.write_bytes(check.screenshot_png)
    assert check.title == "loadshare run: synthetic_frontal"
    assert len(check.images) == 4  # velocity, costmap, trajectory, animation
    for im in check.images:
        assert im["complete"] and im["naturalWidth"] > 0 and im["naturalHeight"] > 0, im
    assert check.images[-1]["src"].startswith("data:image/gif")
    assert (check.images[-1]["naturalWidth"], check.images[-1]["naturalHeight"]) == (160, 120)
    assert check.errors == []
    # the embedded topdown.mp4 decodes in the browser: 160×120, 4 s at 5 fps
    assert len(check.videos) == 1
    video = check.videos[0]
    assert video["error"] is None and video["readyState"] >= 1
    assert (video["videoWidth"], video["videoHeight"]) == (160, 120)
    assert video["duration"] == pytest.approx(4.0, abs=0.25)
    with Image.open(io.BytesIO(check.screenshot_png)) as im:
        assert im.width == 1200 and im.height > 900  # the full page, taller than the window
        assert len(im.getcolors(maxcolors=1 << 20) or []) > 50  # not a blank page


def test_report_embeds_everything_and_references_nothing_external(frontal_dir: Path) -> None:
    _small_animation(frontal_dir)
    text = report(frontal_dir).read_text()
    assert EXTERNAL.findall(text) == []
    assert "<script" not in text
    assert text.count("data:image/png;base64,") == 3
    assert text.count("data:video/mp4;base64,") == 1  # topdown.mp4 (no render.mp4 in this folder)
    assert "min_clearance_m" in text and "0.12" in text


def test_comparison_report_has_one_row_per_run_and_loads_in_chromium(
    browser: Any, frontal_dir: Path, tmp_path: Path
) -> None:
    compare = tmp_path / "compare"
    for name in ("thesis", "field"):
        shutil.copytree(frontal_dir, compare / name)
    page = report(compare)
    text = page.read_text()
    table = text[text.index('<table class="comparison">') : text.index("</table>")]
    assert table.count("<tr>") == 3  # header + two runs
    assert "<th>field</th>" in table and "<th>thesis</th>" in table
    check = browser.check(page)
    (tmp_path / "compare.png").write_bytes(check.screenshot_png)
    assert len(check.images) == 2 + 2 * 3  # overview (paths, speeds) + three figures per run
    assert all(im["complete"] and im["naturalWidth"] > 0 for im in check.images)
    assert check.errors == []


def test_the_browser_check_catches_a_broken_image_and_a_console_error(
    browser: Any, tmp_path: Path
) -> None:
    page = tmp_path / "broken.html"
    page.write_text(
        '<html><body><img src="data:image/png;base64,AAAA"><script>console.error("x")</script>'
        "</body></html>"
    )
    check = browser.check(page)
    assert check.images[0]["naturalWidth"] == 0
    assert [e["text"] for e in check.errors if e["text"] == "x"] == ["x"]


def test_report_of_a_folder_without_runs_says_so(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"no recording\.npz and no run folders"):
        report(tmp_path)
