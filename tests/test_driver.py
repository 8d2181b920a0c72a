"""The lane-keeping driver: it must hold the lane better than a fixed steering wheel."""

from __future__ import annotations

import math

import pytest

from abs_mj.driver import LaneKeepingDriver, LaneKeepParams
from abs_mj.errors import ParameterError
from tests.conftest import run_scenario

SPLIT = {
    "road": {"friction": {"type": "split_mu", "left": "dry_asphalt", "right": "snow"}},
    "controller": {"name": "fixed_pressure", "params": {"pressure_bar": 20.0}},
    "vehicle": {"initial_speed_kmh": 80.0},
}


def test_lane_keeping_beats_fixed_steering_on_split_mu():
    fixed = run_scenario(**SPLIT).metrics
    kept = run_scenario(**SPLIT, driver={"steering": "lane_keep"}).metrics
    print(
        f"lateral offset fixed {fixed['max_lateral_offset_m']:.2f} m, lane_keep {kept['max_lateral_offset_m']:.2f} m; "
        f"steering correction {kept['max_steering_correction_deg']:.1f} deg "
        f"({kept['max_steering_correction_first_2s_deg']:.1f} in the first 2 s)"
    )
    assert fixed["max_lateral_offset_m"] > 0.3  # the uneven brake forces pull the car off line
    assert kept["max_lateral_offset_m"] < 0.5 * fixed["max_lateral_offset_m"]
    assert kept["max_heading_deviation_deg"] < fixed["max_heading_deviation_deg"]
    assert 0.0 < kept["max_steering_correction_deg"] < 540.0
    assert fixed["max_steering_correction_deg"] == 0.0


def test_driver_steers_towards_the_lane_and_respects_its_rate_limit():
    d = LaneKeepingDriver(LaneKeepParams(max_rate_dps=100.0), wheelbase_m=2.7, steering_ratio=16.0)
    d.reset(y0_m=0.0, yaw0_rad=0.0)
    a = d.update(t_s=0.0, x_m=0.0, y_m=1.0, yaw_rad=0.0, speed_mps=20.0)  # car left of the lane
    assert a < 0.0  # steer right
    assert abs(a) <= math.radians(100.0) * 0.01 + 1e-12
    b = d.update(t_s=0.01, x_m=0.2, y_m=1.0, yaw_rad=0.0, speed_mps=20.0)
    assert b < a


def test_bad_driver_params():
    with pytest.raises(ParameterError, match="driver.lag_s"):
        LaneKeepParams(lag_s=0.0)
