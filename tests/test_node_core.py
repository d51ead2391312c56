"""The ROS-agnostic adapter core shared by the ROS 1 and ROS 2 nodes, and the ROS 2 parameter map.

No ROS here: the core is driven with converted inputs, as the nodes' subscribers hand them over.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from loadshare.controller import Controller
from loadshare.errors import LoadshareError, ParameterError
from loadshare.io_types import JointStateInput, OdometryInput, StatusCode, WrenchInput
from loadshare.ros.config import NodeConfig, load_node_config
from loadshare.ros.node_core import ControllerCore, node_setup
from loadshare.ros2.env import default_config_path
from loadshare.ros2.parameters import (
    admittance_with,
    config_from_parameters,
    parameter_specs,
)
from loadshare.sim.scenario import load_scenario
from loadshare.synthetic import Box2D, SyntheticBench


@pytest.fixture(scope="module")
def config() -> NodeConfig:
    return load_node_config(default_config_path())


def _feed(core: ControllerCore, bench: SyntheticBench) -> None:
    inputs = bench.inputs()
    core.put_wrench(inputs.wrench)
    core.inputs.odometry.put(inputs.odometry)
    core.put_joints(inputs.joints.stamp_s, lambda: inputs.joints)
    assert inputs.scan is not None
    core.put_scan(core.inputs.scan, inputs.scan.stamp_s, lambda: inputs.scan)


def _bench(core: ControllerCore) -> SyntheticBench:
    rm = core.controller.robot_model
    bench = SyntheticBench(model=rm, payload=core.controller.params.wrench)
    bench.q_arm = rm.nominal_arm_configuration()
    return bench


def test_the_core_commands_what_the_controller_commands_on_the_same_inputs(config: NodeConfig) -> None:
    core = ControllerCore(config)
    reference = Controller(config.controller)
    bench = _bench(core)
    reading = bench.wrench_reading()
    core.tare_requests.request(reading)
    reference.tare(reading, bench.q_arm)
    bench.wrench_human_grasp = np.array([25.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    dt = config.controller.dt_s
    for _ in range(20):
        _feed(core, bench)
        c = core.step(bench.t_s)
        ref = reference.step(bench.inputs(), dt)
        assert not c.stop and c.status.code == StatusCode.OK
        np.testing.assert_allclose(c.twist_base, ref.twist_base, atol=1e-12)
        np.testing.assert_allclose(c.joint_velocities_radps, ref.joint_velocities_radps, atol=1e-12)
        report = core.report(c)
        assert report.values["cmd_vx_mps"] == pytest.approx(float(c.twist_base[0]))
        bench.apply(c.twist_base, c.joint_velocities_radps, dt)
    assert c.twist_base[0] > 0.0  # a forward pull moves the base forward
    core.controller.close()
    reference.close()


def test_a_node_that_never_publishes_the_costmap_does_not_keep_it_and_commands_the_same(
    config: NodeConfig,
) -> None:
    assert config.controller.obstacle.model == "field" and config.ros.costmap_rate_hz > 0
    quiet = dataclasses.replace(config, ros=dataclasses.replace(config.ros, costmap_rate_hz=0.0))
    shown, hidden = ControllerCore(config), ControllerCore(quiet)
    benches = [_bench(shown), _bench(hidden)]
    for bench in benches:
        bench.boxes = [Box2D((1.2, 0.0), (0.3, 0.3))]
        bench.wrench_human_grasp = np.array([15.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    try:
        for _ in range(40):
            cycles = []
            for core, bench in zip((shown, hidden), benches, strict=True):
                _feed(core, bench)
                cycles.append(core.step(bench.t_s))
                bench.apply(cycles[-1].twist_base, cycles[-1].joint_velocities_radps, core.period_s)
            a, b = cycles
            np.testing.assert_array_equal(a.twist_base, b.twist_base)
            np.testing.assert_array_equal(a.joint_velocities_radps, b.joint_velocities_radps)
            np.testing.assert_array_equal(a.commands.signals.wrench_obs, b.commands.signals.wrench_obs)
        assert np.abs(a.commands.signals.wrench_obs).max() > 0.0  # the box was seen and pushed
        assert shown.controller.costmap.published.any()
        assert not hidden.controller.costmap.published.any()
        assert hidden.report(b).costmap is None
    finally:
        shown.controller.close()
        hidden.controller.close()


def test_the_status_comes_at_its_rate_and_in_every_cycle_it_changes(config: NodeConfig) -> None:
    fast = dataclasses.replace(
        config,
        controller=dataclasses.replace(config.controller, rate_hz=500.0),
        ros=dataclasses.replace(config.ros, diagnostics_rate_hz=2.0),
    )
    core = ControllerCore(fast)
    assert core.status_every == 5  # 100 Hz of a 500 Hz loop
    bench = _bench(core)
    reading = bench.wrench_reading()
    core.tare_requests.request(reading)
    published, codes, diagnostics = [], [], []
    try:
        for k in range(60):
            if k == 12:
                core.enable(False)
            if k == 14:
                core.enable(True)
            _feed(core, bench)
            c = core.step(bench.t_s)
            r = core.report(c)
            codes.append(c.status.code)
            diagnostics.append(r.publish_diagnostics)
            if r.publish_status:
                published.append(k)
                assert r.values["t_s"] == c.t_s and "overruns" in r.values
            else:
                assert r.values == {}
            bench.apply(c.twist_base, c.joint_velocities_radps, core.period_s)
    finally:
        core.controller.close()
    changed = [k for k in range(1, 60) if codes[k] != codes[k - 1]]
    assert 12 in changed  # disabled at 12
    # every change and every /diagnostics cycle is published; between them every 5th cycle
    assert set(changed) <= set(published) and 0 in published
    assert {k for k in range(60) if diagnostics[k]} <= set(published)
    assert all(1 <= b - a <= 5 for a, b in itertools.pairwise(published))
    steady = [k for k in published if k > max(changed) + 5 and not diagnostics[k]]
    assert steady and all((b - a) == 5 for a, b in itertools.pairwise(steady))
    every = ControllerCore(dataclasses.replace(fast, ros=dataclasses.replace(fast.ros, status_rate_hz=0)))
    assert every.status_every == 1
    every.controller.close()


def test_a_missing_input_stops_and_holds_the_arm_where_it_was_measured(config: NodeConfig) -> None:
    core = ControllerCore(config)
    c = core.step(0.0)  # nothing received yet
    assert c.stop and c.status.code == StatusCode.STALE_INPUT
    assert c.joint_positions_target_rad is None  # no measurement: no trajectory point at all
    q = np.linspace(-0.5, 0.5, 6)
    core.inputs.joints.put(JointStateInput(q, np.zeros(6), 0.005))
    core.inputs.odometry.put(OdometryInput(np.zeros(3), np.zeros(3), 0.005))
    c = core.step(0.01)  # still no wrench
    assert c.stop and "wrench" in c.status.inputs
    np.testing.assert_array_equal(c.twist_base, np.zeros(3))
    np.testing.assert_array_equal(c.joint_velocities_radps, np.zeros(6))
    assert c.joint_positions_target_rad is not None
    np.testing.assert_array_equal(c.joint_positions_target_rad, q)
    core.controller.close()


def test_a_failing_controller_step_is_a_stop_naming_the_error(config: NodeConfig) -> None:
    core = ControllerCore(config)

    def broken(*_args: object) -> None:
        raise RuntimeError("kernel exploded")

    core.controller.step = broken  # type: ignore[method-assign]
    core.put_wrench(WrenchInput(np.zeros(6), 0.0))
    c = core.step(0.0)
    assert c.stop and c.status.code == StatusCode.INVALID_INPUT
    assert "kernel exploded" in c.status.message and not c.enabled
    np.testing.assert_array_equal(c.twist_base, np.zeros(3))
    core.controller.close()


def test_every_node_yaml_key_round_trips_through_the_declared_parameters(config: NodeConfig) -> None:
    specs = parameter_specs(config)
    names = [s.name for s in specs]
    assert len(names) == len(set(names))
    assert "ros.topics.cmd_vel" in names and "watchdog.wrench_timeout_s" in names
    assert config_from_parameters(config, {s.name: s.value for s in specs}) == config
    dynamic = {s.name: s for s in specs if s.dynamic}
    assert len(dynamic) == 37  # six gains x six axes, and admittance_ramp_s (their blend time)
    assert "admittance_ramp_s" in dynamic
    lo, hi = dynamic["admittance.damping_base.x"].bounds or (None, None)
    assert lo == 0.0 and hi is not None and hi > config.controller.admittance.damping_base[0]
    changed = config_from_parameters(config, {"admittance.damping_base.x": 30.0, "rate_hz": 50.0})
    assert changed.controller.admittance.damping_base[0] == 30.0
    assert changed.controller.rate_hz == 50.0


def test_only_admittance_gains_change_at_run_time_and_bad_sets_name_the_field(config: NodeConfig) -> None:
    adm = config.controller.admittance
    new = admittance_with(adm, {"admittance.stiffness.rz": 80.0, "admittance.mass_base.x": 0.2})
    assert new.stiffness[5] == 80.0 and new.mass_base[0] == 0.2
    assert dataclasses.replace(new, stiffness=adm.stiffness, mass_base=adm.mass_base) == adm
    with pytest.raises(ParameterError, match="read-only"):
        admittance_with(adm, {"rate_hz": 50.0})
    with pytest.raises(ParameterError, match="damping_ee"):
        admittance_with(adm, {"admittance.stiffness.x": 0.0, "admittance.damping_ee.x": 0.0})


def test_inputs_in_the_wrong_frame_or_without_a_rotation_are_invalid_naming_the_frame(
    config: NodeConfig,
) -> None:
    core = ControllerCore(config)
    core.put_wrench(WrenchInput(np.zeros(6), 0.0), "tool0")
    core.put_odometry(OdometryInput(np.zeros(3), np.zeros(3), 0.0), "odom", "base_link", (0, 0, 0, 0))
    inputs, faults, _ = core.inputs.gather(0.01)
    messages = {f.input: f.message for f in faults}
    assert "'tool0'" in messages["wrench"] and "'ft_sensor'" in messages["wrench"]
    assert "unit quaternion" in messages["odometry"]
    assert np.all(np.isnan(inputs.wrench.wrench_ft))  # the controller then faults on it
    core.put_odometry(OdometryInput(np.zeros(3), np.zeros(3), 0.02), "map", "base_link", (0, 0, 0, 1))
    _, faults, _ = core.inputs.gather(0.03)
    assert "'map'" in {f.input: f.message for f in faults}["odometry"]
    core.controller.close()


def test_a_saturated_tare_reading_is_refused_when_asked(config: NodeConfig) -> None:
    core = ControllerCore(config)
    core.put_wrench(WrenchInput(np.array([1e4, 0, 0, 0, 0, 0], dtype=float), 0.0))
    ok, message = core.tare()
    assert not ok and "tare refused" in message
    core.put_wrench(WrenchInput(np.array([1.0, 0, 0, 0, 0, 0], dtype=float), 0.01))
    core.tare_requests.window_s = 0.001  # only the last reading
    ok, message = core.tare()
    assert ok and "mean of 1" in message
    core.controller.close()


def test_both_nodes_start_from_the_yaml_with_the_scenario_overrides_and_a_controller_of_it() -> None:
    path = default_config_path()
    config, controller = node_setup(path, "")
    try:
        assert config == load_node_config(path) and controller.params == config.controller
    finally:
        controller.close()
    config, controller = node_setup(path, "corner")  # pins the thesis' obstacle model, no safety layer
    try:
        base = load_node_config(path)
        assert config.ros == base.ros
        assert config.controller == load_scenario("corner").controller_params(base.controller)
        assert config.controller.obstacle.model == "thesis" and not config.controller.safety.enabled
        assert controller.params == config.controller
    finally:
        controller.close()
    with pytest.raises(LoadshareError, match="scenario"):
        node_setup(path, "no_such_scenario")
