"""The simulator's fast paths against the implementations they replaced (kept here as references)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from loadshare.io_types import WrenchInput
from loadshare.kinematics import RobotModel
from loadshare.params import LimitsParams, RobotParams
from loadshare.sim.human import LeaderHuman, LeaderSpec
from loadshare.sim.runner import run_scenario
from loadshare.sim.scenario import parse_scenario
from loadshare.sim.sensors import FaultSpec, SensorChannel
from loadshare.sim.simulator import Simulator, _index
from reference.sim_reference import reference_leader_update, reference_poll

Q0 = RobotModel().nominal_arm_configuration()
HOLD = {"model": "force_profile", "segments": [{"kind": "step", "start_s": 0.0}]}
WALLS: list[dict[str, object]] = [
    {"name": "w0", "shape": "wall", "from_m": [-1.0, 1.2], "to_m": [4.0, 1.2]},
    {"name": "b0", "shape": "box", "position_m": [2.5, -1.0], "size_m": [0.4, 0.6, 0.5]},
]


def _sim(obstacles: list[dict[str, object]], seed: int = 0) -> Simulator:
    sc = parse_scenario(
        {
            "description": "test",
            "duration_s": 2.0,
            "human": HOLD,
            "world": {"obstacles": obstacles},
        }
    )
    return Simulator(
        sc,
        RobotParams(),
        LimitsParams(),
        arm_configuration_rad=Q0,
        control_dt_s=0.01,
        rng=np.random.default_rng(seed),
    )


def test_evenly_spaced_addresses_become_a_slice_selecting_the_same_elements() -> None:
    values = np.arange(40.0)
    for addresses in ([3, 4, 5], [6, 8, 10, 12], [7], [2, 5, 6], [5, 4, 3], [1, 1]):
        ix = _index(np.array(addresses, dtype=np.int64))
        assert np.array_equal(values[ix], values[np.array(addresses)])
        assert isinstance(ix, slice) == (addresses in ([3, 4, 5], [6, 8, 10, 12]))


def test_sensor_channel_delivers_like_the_reference_with_random_delays() -> None:
    rng = np.random.default_rng(4)
    for _ in range(200):
        delays = [
            FaultSpec("wrench", "delay", float(a), float(a) + 0.05, delay_s=float(d))
            for a, d in zip(rng.uniform(0, 1, 3), rng.uniform(0.005, 0.08, 3), strict=True)
        ]
        ch: SensorChannel[WrenchInput] = SensorChannel("wrench", delays)
        queue: list[tuple[float, int, int]] = []
        latest: int | None = None
        for k in range(120):
            t = 0.01 * k
            delay = sum(f.delay_s for f in delays if f.active(t))
            ch.push(WrenchInput(np.full(6, float(k)), t), t)
            queue.append((t + delay, k, k))
            t_poll = t + float(rng.uniform(0.0, 0.02))
            queue, msg = reference_poll(queue, t_poll)
            assert ch.poll(t_poll) == (msg is not None)
            latest = msg if msg is not None else latest
            assert ch.latest is not None and ch.latest.wrench_ft[0] == latest
            assert [q[:2] for q in ch._queue] == [q[:2] for q in queue]


def test_wrench_samples_are_the_negated_mujoco_reading_plus_the_same_noise_to_the_bit() -> None:
    sim = _sim([])
    d, s = sim.data, sim.sim
    raw = np.concatenate(
        [
            d.sensordata[s.ft_force_adr : s.ft_force_adr + 3],
            d.sensordata[s.ft_torque_adr : s.ft_torque_adr + 3],
        ]
    )
    rng = np.random.default_rng(11)
    sim.rng = np.random.default_rng(11)
    for _ in range(50):
        expected = -raw + rng.normal(0.0, 1.0, 6) * sim._ft_sigma
        got = sim._sample("wrench", 0.25)
        assert isinstance(got, WrenchInput) and got.stamp_s == 0.25
        assert got.wrench_ft.tobytes() == expected.tobytes()


def test_clearances_are_the_smallest_pairwise_mujoco_distances_while_driving() -> None:
    sim = _sim(WALLS)
    for k in range(60):
        sim.inputs()
        sim.set_commands(np.array([0.6, 0.3 * math.sin(0.1 * k), 0.4]), Q0, np.zeros(6))
        sim.step()
        m, d = sim.model, sim.data
        expected = [
            min(
                [10.0]
                + [
                    mujoco.mj_geomDistance(m, d, int(g), int(o), 10.0, None)
                    for g in geoms
                    for o in sim.obstacles.geom_ids
                ]
            )
            for geoms in (sim.sim.base_geoms, sim.sim.board_geoms)
        ]
        assert sim.clearances_m() == (expected[0], expected[1])


def test_non_finite_or_misshapen_commands_are_a_stop_and_a_hold() -> None:
    sim = _sim([])
    sim.set_commands(np.array([0.3, 0.0, 0.1]), Q0 + 0.1, np.full(6, 0.2))
    sim.set_commands(np.array([np.nan, 0.0, 0.0]), np.full(6, np.inf), np.array([1.0, np.nan]))
    assert np.array_equal(sim._cmd_base, np.zeros(3))
    assert np.array_equal(sim._q_target, Q0 + 0.1)
    assert np.array_equal(sim._qd_cmd, np.zeros(6))
    big = np.array([3.0, 4.0, -9.0])
    sim.set_commands(big, Q0, np.zeros(6))
    assert math.hypot(*sim._cmd_base[:2]) == pytest.approx(LimitsParams().base_speed_mps)
    assert sim._cmd_base[2] == -LimitsParams().base_yaw_rate_radps
    assert big.tolist() == [3.0, 4.0, -9.0]  # clamped in the simulator, not in the caller's array


def test_the_leader_human_computes_what_the_reference_does_to_the_bit() -> None:
    rng = np.random.default_rng(2)
    spec = LeaderSpec(waypoints_m=((2.0, 0.0), (2.0, 3.0), (0.0, 4.0)), force_limit_n=12.0)
    human = LeaderHuman(spec, 30.0)
    human.reset(np.array([0.9, 0.0, 0.8]), np.array([1.0, 0.0, 0.0]))
    end = np.array([0.9, 0.0, 0.8])
    for k in range(400):
        end = end + rng.normal(0.0, 0.005, 3)
        v_end = rng.normal(0.0, 0.3, 3)
        t = 0.01 * k
        force, hand, body, _ = reference_leader_update(human, t, 0.01, end, v_end)
        state = human.update(t, 0.01, end, v_end, np.array([1.0, 0.0, 0.0]), 0.0)
        assert state.force_odom.tobytes() == force.tobytes()
        assert state.hand_position_odom.tobytes() == hand.tobytes()
        assert state.body_position_odom.tobytes() == body.tobytes()
        end = np.array([*state.hand_position_odom[:2], 0.8])  # the board follows the hand
    assert human._next > 0  # it walked past a waypoint


def test_static_obstacle_centres_are_recorded_in_every_row_and_moving_ones_follow_time() -> None:
    base = {
        "description": "record",
        "duration_s": 0.5,
        "human": HOLD,
        "world": {
            "obstacles": [
                *WALLS,
                {
                    "name": "cart",
                    "shape": "box",
                    "position_m": [3.0, 2.5],
                    "size_m": [0.5, 0.5, 0.5],
                    "velocity_mps": [0.0, -0.4],
                },
            ]
        },
    }
    rec = run_scenario(parse_scenario(base), seed=0, record_scans=False).recording
    pos, t = rec["obstacle_positions_odom"], rec["t_s"]
    assert pos.shape == (50, 3, 3) and pos.flags.c_contiguous
    assert np.array_equal(pos[:, 0], np.tile([1.5, 1.2, 0.6], (50, 1)))
    assert np.array_equal(pos[:, 2, 1], 2.5 + t * -0.4)
    static = run_scenario(
        parse_scenario({**base, "world": {"obstacles": WALLS}}), seed=0, record_scans=False
    ).recording["obstacle_positions_odom"]
    assert static.shape == (50, 2, 3)
    assert np.array_equal(static, np.broadcast_to(static[0], static.shape))
    assert np.array_equal(static[0, 1], [2.5, -1.0, 0.25])
