"""Parameter dataclasses: thesis defaults, validation naming the field, YAML round trip."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from loadshare.errors import ParameterError
from loadshare.params import (
    AdmittanceParams,
    ControllerParams,
    CostmapParams,
    from_dict,
    load_params,
    save_params,
    to_dict,
)


def test_defaults_are_the_thesis_values() -> None:
    adm = AdmittanceParams()
    assert adm.mass_ee == (1, 1, 1, 1, 1, 1)  # (6.7)
    assert adm.damping_ee == (8, 8, 8, 20, 20, 8)  # (6.8)
    assert adm.mass_base == (0.1, 0.1, 10, 10, 10, 0.1)  # (6.9)
    assert adm.damping_base == (20, 10, 0, 0, 0, 4)  # (6.10)
    assert adm.damping_coupling == (0, 0, 0, 0, 0, 0)  # (6.11)
    assert adm.stiffness == (150, 150, 500, 500, 500, 100)  # (6.12)
    assert adm.eq_position_arm_base_m == (-1.0, 0.0, 0.5)  # (6.6)
    cm = CostmapParams()
    assert (cm.width_m, cm.height_m, cm.resolution_m) == (3.0, 3.0, 0.03)  # Table 6.2
    assert (cm.cost_scaling_factor, cm.inflation_radius_m) == (10.0, 2.0)
    assert ControllerParams().rate_hz == 100.0


@pytest.mark.parametrize(
    ("data", "field", "fragment"),
    [
        ({"admittance": {"mass_ee": [1, 1, 1, 1, 0, 1]}}, "admittance.mass_ee", "> 0"),
        ({"admittance": {"stiffness": [1, 2, 3]}}, "admittance.stiffness", "exactly 6"),
        (
            {"admittance": {"damping_ee": [8, 8, 8, 20, 20, float("nan")]}},
            "admittance.damping_ee",
            "finite",
        ),
        ({"admittance": {"mass_e": [1]}}, "admittance.mass_e", "unknown key"),
        ({"obstacle": {"model": "potential"}}, "obstacle.model", "'thesis', 'field'"),
        ({"costmap": {"resolution_m": -0.03}}, "costmap.resolution_m", "must be"),
        ({"rate_hz": 0.0}, "rate_hz", "must be"),
        (
            {"limits": {"joint_lower_rad": [7, 0, 0, 0, 0, 0]}},
            "limits.joint_lower_rad",
            "< joint_upper_rad",
        ),
        ({"nonsense": 1}, "nonsense", "allowed keys"),
    ],
)
def test_invalid_params_are_rejected_with_the_field_name(
    data: dict, field: str, fragment: str
) -> None:
    with pytest.raises(ParameterError) as info:
        from_dict(ControllerParams, data)
    assert info.value.field == field
    message = str(info.value)
    assert message.startswith(field + " = ")
    assert fragment in message
    assert "\n" not in message


def test_zero_stiffness_never_silently_removes_damping() -> None:
    with pytest.raises(ParameterError, match="damping_ee"):
        AdmittanceParams(stiffness=(0.0,) * 6, damping_ee=(0.0,) * 6)
    params = AdmittanceParams(stiffness=(0.0,) * 6)
    assert params.damping_ee == (8, 8, 8, 20, 20, 8)


def test_quaternion_is_normalised_and_non_unit_rejected() -> None:
    with pytest.raises(ParameterError, match="unit quaternion"):
        AdmittanceParams(eq_quat_base_xyzw=(0.0, 0.0, 0.0, 2.0))
    q = AdmittanceParams(eq_quat_base_xyzw=(0.0, 0.0, 0.70710678, 0.70710678)).eq_quat_base_xyzw
    assert math.isclose(sum(v * v for v in q), 1.0, rel_tol=1e-12)


def test_yaml_round_trip_preserves_every_value(tmp_path: Path) -> None:
    params = from_dict(
        ControllerParams,
        {"admittance": {"stiffness": [1, 2, 3, 4, 5, 6]}, "obstacle": {"k_obs": 0.5}},
    )
    path = tmp_path / "p.yaml"
    save_params(params, path)
    assert load_params(path) == params
    assert yaml.safe_load(path.read_text())["admittance"]["stiffness"] == [1, 2, 3, 4, 5, 6]
    assert not list(tmp_path.glob(".*.tmp"))


def test_partial_yaml_keeps_the_thesis_defaults(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("obstacle:\n  k_obs: 0.2\n")
    params = load_params(path)
    assert params.obstacle.k_obs == 0.2
    assert to_dict(params)["admittance"] == to_dict(ControllerParams())["admittance"]


def test_unreadable_or_malformed_file_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="params file"):
        load_params(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("admittance: [unclosed\n")
    with pytest.raises(ParameterError, match="valid YAML"):
        load_params(bad)
