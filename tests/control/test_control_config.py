"""Controller parameters: the shipped file is the defaults; bad values name the parameter."""

from __future__ import annotations

import pytest
import yaml

from lander_control.config import (
    AllocationMethod,
    AttitudeReferenceMode,
    ControllerConfig,
    FailurePolicy,
    ReferenceMode,
    config_from_parameter_file,
    load_control_config,
)
from lander_core import files
from lander_core.validate import ConfigError

pytestmark = pytest.mark.pure


def test_shipped_parameter_file_is_the_defaults() -> None:
    cfg = load_control_config("control")
    assert cfg == ControllerConfig()
    assert (cfg.kp_position, cfg.kd_position, cfg.kp_attitude, cfg.kd_attitude) == (3, 5, 3, 5)
    assert cfg.reference_mode is ReferenceMode.KDTREE
    assert cfg.allocation_method is AllocationMethod.SLSQP
    assert cfg.attitude_reference is AttitudeReferenceMode.UPRIGHT  # the paper's
    assert cfg.rate_hz == 60.0


def test_a_left_out_value_is_the_parameter_file_s(tmp_path, monkeypatch) -> None:
    """No second copy of a default in code: edit the file and the dataclass follows."""
    data = yaml.safe_load(files.resolve("control", "nodes").read_text())
    data["/**"]["ros__parameters"].update(kp_position=4.5, reference_mode="time")
    (tmp_path / "nodes").mkdir()
    (tmp_path / "nodes" / "control.yaml").write_text(yaml.safe_dump(data))
    monkeypatch.setenv(files.CONFIG_PATH_ENV, str(tmp_path))
    assert ControllerConfig().kp_position == 4.5
    assert ControllerConfig.from_mapping({"kd_position": 6.0}).reference_mode is ReferenceMode.TIME


def test_direct_construction_is_validated_too() -> None:
    with pytest.raises(ConfigError, match=r"control\.kp_position: must be > 0"):
        ControllerConfig(kp_position=-1.0)
    assert ControllerConfig(on_failure="previous").on_failure is FailurePolicy.PREVIOUS


def test_round_trip_and_choices() -> None:
    cfg = ControllerConfig.from_mapping(
        {
            "reference_mode": "time",
            "allocation_method": "slsqp_fuel",
            "on_failure": "bounded_lsq",
            "rate_hz": 120,
            "kp_position": 4,
        }
    )
    assert cfg.reference_mode is ReferenceMode.TIME
    assert cfg.allocation_method is AllocationMethod.SLSQP_FUEL
    assert cfg.on_failure is FailurePolicy.BOUNDED_LSQ
    assert cfg.period_s == pytest.approx(1 / 120)
    assert ControllerConfig.from_mapping(cfg.to_mapping()) == cfg
    assert set(cfg.to_mapping()) == set(ControllerConfig.keys())


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"kp_position": -1.0}, r"control\.kp_position: must be > 0"),
        ({"kd_attitude": 0}, r"control\.kd_attitude: must be > 0"),
        ({"kp_attitude": "3"}, r"control\.kp_attitude: must be a number"),
        ({"kd_position": float("nan")}, r"control\.kd_position: must be finite"),
        ({"reference_mode": "nearest"}, r"control\.reference_mode: must be one of kdtree, time"),
        ({"allocation_method": "nnls"}, r"control\.allocation_method: must be one of"),
        ({"on_failure": "ignore"}, r"control\.on_failure: must be one of"),
        ({"engine_cutoff": "first_foot"}, r"control\.engine_cutoff: must be one of"),
        ({"reference_interpolate": "yes"}, r"control\.reference_interpolate: must be true"),
        ({"attitude_reference": "tilted"}, r"control\.attitude_reference: must be one of upright"),
        ({"attitude_max_tilt_deg": 85.0}, r"control\.attitude_max_tilt_deg: must be <= 80"),
        ({"attitude_max_rate_deg_s": 0.0}, r"control\.attitude_max_rate_deg_s: must be > 0"),
        ({"attitude_bandwidth_rad_s": -2.0}, r"control\.attitude_bandwidth_rad_s: must be > 0"),
        ({"max_iterations": 0}, r"control\.max_iterations: must be >= 1"),
        ({"max_iterations": 2.5}, r"control\.max_iterations: must be an integer"),
        ({"tolerance": 0.0}, r"control\.tolerance: must be > 0"),
        ({"fuel_weight": 0.0}, r"control\.fuel_weight: must be > 0"),
        ({"balance_weight": -1e-6}, r"control\.balance_weight: must be >= 0"),
        ({"fallback_torque_weight": 0.0}, r"control\.fallback_torque_weight: must be > 0"),
        ({"rate_hz": 0.0}, r"control\.rate_hz: must be > 0"),
        ({"rate_hz": 5000.0}, r"control\.rate_hz: must be <= 1000"),
        ({"stale_state_timeout_s": 0.005}, r"control\.stale_state_timeout_s: must be at least"),
        ({"kp_positon": 3.0}, r"control: unknown key\(s\) kp_positon"),
    ],
)
def test_bad_values_name_the_parameter(params: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        ControllerConfig.from_mapping(params)


def test_parameter_file_layout() -> None:
    data = {"/**": {"ros__parameters": {"kd_position": 6.0}}}
    assert config_from_parameter_file(data, where="x.yaml").kd_position == 6.0
    with pytest.raises(ConfigError, match=r"x\.yaml: /\*\*\.kp_attitude: must be > 0"):
        config_from_parameter_file(
            {"/**": {"ros__parameters": {"kp_attitude": -2}}}, where="x.yaml"
        )
    with pytest.raises(ConfigError, match="no 'ros__parameters' section"):
        config_from_parameter_file({"control": {"kp": 1}}, where="x.yaml")
