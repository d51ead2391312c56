"""Odom-frame obstacle memory: smoothing, accuracy, clearing, decay, fused scans, unknown space."""

from __future__ import annotations

import math

import numpy as np
import pytest

from loadshare.io_types import ScanInput
from loadshare.obstacles.memory import ObstacleMemory, smooth_ranges
from loadshare.params import FieldParams
from loadshare.synthetic import Box2D, cast_rays_2d

FRONT = np.array([0.393, 0.0, 0.0])
REAR = np.array([-0.393, 0.0, math.pi])
BEAMS = -0.75 * np.pi + np.arange(1081) * 1.5 * np.pi / 1080


def scan(pose: np.ndarray, boxes: list[Box2D], t_s: float, laser: np.ndarray = FRONT, sigma: float = 0.0,
         rng: np.random.Generator | None = None) -> ScanInput:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    origin = pose[:2] + np.array([c * laser[0] - s * laser[1], s * laser[0] + c * laser[1]])
    r = cast_rays_2d(origin, pose[2] + laser[2] + BEAMS, boxes, 10.0)
    if sigma > 0.0 and rng is not None:
        r = np.where(np.isfinite(r), np.clip(r + rng.normal(0.0, sigma, r.size), 0.06, 9.99), r)
    return ScanInput(r, float(BEAMS[0]), float(BEAMS[1] - BEAMS[0]), 0.06, 10.0, t_s)


def test_smoothing_averages_the_noise_of_a_surface_and_keeps_a_depth_edge() -> None:
    rng = np.random.default_rng(0)
    true = np.where(np.arange(400) < 200, 1.0, 2.0)
    noisy = true + rng.normal(0.0, 0.04, true.size)
    out = smooth_ranges(noisy, np.ones(true.size, dtype=bool), 4, 0.12)
    inner = np.r_[10:190, 210:390]
    assert np.std(out[inner] - true[inner]) < 0.04 / 2.5  # ~σ/3 from 9 beams
    assert np.all(np.abs(out[195:200] - 1.0) < 0.1) and np.all(np.abs(out[200:205] - 2.0) < 0.1)
    # invalid beams are returned unchanged and never averaged in
    valid = np.ones(true.size, dtype=bool)
    valid[50] = False
    noisy[50] = np.inf
    out = smooth_ranges(noisy, valid, 4, 0.12)
    assert out[50] == np.inf and np.all(np.isfinite(out[np.r_[0:50, 51:400]]))


def test_a_static_wall_is_remembered_on_its_true_line_despite_four_centimetre_noise() -> None:
    rng = np.random.default_rng(1)
    mem = ObstacleMemory(FieldParams())
    wall = [Box2D((1.55, 0.0), (0.1, 4.0))]  # face at x = 1.5
    pose = np.zeros(3)
    for k in range(40):
        mem.insert_scan(scan(pose, wall, 0.025 * k, sigma=0.04, rng=rng), pose, FRONT)
    pts, conf = mem.points(1.0)
    face = pts[np.abs(pts[:, 1]) < 1.0]
    assert len(face) > 20 and np.all(conf > 0.9)
    assert abs(np.mean(face[:, 0]) - 1.5) < 0.01
    assert np.min(face[:, 0]) > 1.5 - 0.03  # no noise tails left in front of the face


def test_a_cell_seen_through_is_cleared_when_the_obstacle_leaves() -> None:
    mem = ObstacleMemory(FieldParams())
    box = [Box2D((2.0, 0.0), (0.3, 0.3))]
    pose = np.zeros(3)
    for k in range(5):
        mem.insert_scan(scan(pose, box, 0.025 * k), pose, FRONT)
    assert len(mem.points(0.1)[0]) > 0
    for k in range(5, 10):  # the box is gone: the beams now pass through its cells
        mem.insert_scan(scan(pose, [], 0.025 * k), pose, FRONT)
    assert len(mem.points(0.25)[0]) == 0


def test_cells_out_of_view_decay_and_are_forgotten() -> None:
    p = FieldParams(memory_decay_s=2.0, memory_min_confidence=0.1)
    mem = ObstacleMemory(p)
    box = [Box2D((2.0, 0.0), (0.3, 0.3))]
    pose = np.zeros(3)
    for k in range(3):
        mem.insert_scan(scan(pose, box, 0.025 * k), pose, FRONT)
    t_hit = 0.05
    _, conf = mem.points(t_hit + 1.0)
    assert np.allclose(conf, math.exp(-1.0 / p.memory_decay_s))
    assert len(mem.points(t_hit + p.memory_decay_s * math.log(1 / p.memory_min_confidence) - 0.01)[0]) > 0
    assert len(mem.points(t_hit + p.memory_decay_s * math.log(1 / p.memory_min_confidence) + 0.01)[0]) == 0


def test_front_and_rear_scans_are_fused_into_one_memory() -> None:
    mem = ObstacleMemory(FieldParams())
    boxes = [Box2D((2.0, 0.0), (0.3, 0.3)), Box2D((-2.0, 0.5), (0.3, 0.3))]
    pose = np.zeros(3)
    for k in range(3):
        mem.insert_scan(scan(pose, boxes, 0.025 * k, FRONT), pose, FRONT)
        mem.insert_scan(scan(pose, boxes, 0.025 * k, REAR), pose, REAR)
    pts, _ = mem.points(0.1)
    assert np.any(np.hypot(pts[:, 0] - 1.85, pts[:, 1]) < 0.2)  # the front box's near face
    assert np.any(np.hypot(pts[:, 0] + 1.85, pts[:, 1] - 0.5) < 0.2)  # the rear box's near face


def test_one_hit_does_not_mark_a_cell_and_two_do() -> None:
    mem = ObstacleMemory(FieldParams())
    box = [Box2D((2.0, 0.0), (0.3, 0.3))]
    pose = np.zeros(3)
    mem.insert_scan(scan(pose, box, 0.0), pose, FRONT)
    assert len(mem.points(0.0)[0]) == 0
    mem.insert_scan(scan(pose, box, 0.025), pose, FRONT)
    assert len(mem.points(0.025)[0]) > 0


def test_the_human_is_not_marked() -> None:
    mem = ObstacleMemory(FieldParams())
    legs = [Box2D((2.3, 0.11), (0.14, 0.14)), Box2D((2.3, -0.11), (0.14, 0.14))]
    other = [Box2D((2.0, 1.5), (0.3, 0.3))]
    pose = np.zeros(3)
    for k in range(3):
        mem.insert_scan(scan(pose, legs + other, 0.025 * k), pose, FRONT, human_xy_odom=np.array([2.3, 0.0]))
    pts, _ = mem.points(0.1)
    assert len(pts) > 0
    assert np.all(np.hypot(pts[:, 0] - 2.3, pts[:, 1]) > FieldParams().human_mask_radius_m)


def test_never_seen_space_is_unknown_and_caps_the_speed_toward_it() -> None:
    p = FieldParams()
    mem = ObstacleMemory(p)
    pose = np.zeros(3)
    assert mem.speed_cap_mps(pose, np.array([0.5, 0.0, 0.0]), 0.0) == pytest.approx(p.unknown_speed_mps)
    mem.insert_scan(scan(pose, [], 0.0, FRONT), pose, FRONT)
    # ahead was seen free; behind the front LIDAR's 270° the space stays unknown
    assert mem.unknown_fraction(pose, np.array([1.0, 0.0]), 0.0) == 0.0
    assert mem.speed_cap_mps(pose, np.array([0.5, 0.0, 0.0]), 0.0) == pytest.approx(1.1)
    assert mem.unknown_fraction(pose, np.array([-1.0, 0.0]), 0.0) > 0.5
    assert mem.speed_cap_mps(pose, np.array([-0.5, 0.0, 0.0]), 0.0) == pytest.approx(p.unknown_speed_mps)
    # a rear LIDAR sees it: reversing is no longer capped
    mem.insert_scan(scan(pose, [], 0.0, REAR), pose, REAR)
    assert mem.speed_cap_mps(pose, np.array([-0.5, 0.0, 0.0]), 0.0) == pytest.approx(1.1)
    # seen free space becomes unknown again after free_memory_s
    assert mem.speed_cap_mps(pose, np.array([-0.5, 0.0, 0.0]), p.free_memory_s + 0.1) == pytest.approx(
        p.unknown_speed_mps)
    assert mem.speed_cap_mps(pose, np.zeros(3), 0.0) == pytest.approx(1.1)  # no direction, no cap


def test_the_window_rolls_with_the_robot_and_keeps_what_it_still_covers() -> None:
    p = FieldParams(memory_window_m=4.0)
    mem = ObstacleMemory(p)
    box = [Box2D((0.5, 1.2), (0.2, 0.2))]
    pose = np.array([0.0, 0.0, math.pi / 2])
    for _ in range(2):  # a cell counts from its second hit
        mem.insert_scan(scan(pose, box, 0.0), pose, FRONT)
    before, _ = mem.points(0.0)
    assert len(before) > 0
    for x in np.arange(0.1, 1.6, 0.1):  # drive along x: the window (±2 m) moves in whole cells
        mem.points(0.0)
        mem.insert_scan(scan(np.array([x, 0.0, -math.pi / 2]), [], 0.0), np.array([x, 0.0, -math.pi / 2]), FRONT)
    after, _ = mem.points(0.0)
    assert len(after) == len(before) and np.allclose(np.sort(after, axis=0), np.sort(before, axis=0))
    far = np.array([6.0, 0.0, -math.pi / 2])
    mem.insert_scan(scan(far, [], 0.0), far, FRONT)  # 6 m away: the box is out of the window
    assert len(mem.points(0.0)[0]) == 0
