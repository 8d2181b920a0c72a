"""The full-car matrix's criterion and table (abs_mj.matrix), on synthetic rows."""

from __future__ import annotations

import math

from abs_mj import matrix


def _row(scenario, controller, *, dist=50.0, lock=0.0, error="", yaw=1.0):
    return {
        "scenario": scenario,
        "controller": controller,
        "stopping_distance_m": dist,
        "max_abs_yaw_rate_dps": yaw,
        "lock_fl_s": lock,
        "lock_fr_s": 0.0,
        "lock_rl_s": 0.0,
        "lock_rr_s": 0.0,
        "error": error,
    }


def test_criterion_flags_locks_failures_and_no_stops_on_homogeneous_surfaces_only():
    rows = [
        _row("stop_100_dry_asphalt_abs", "good"),
        _row("stop_100_snow_abs", "good"),
        _row("mu_jump_high_to_low", "good", lock=0.09),  # not homogeneous: allowed
        _row("stop_100_snow_abs", "locks", lock=0.01),
        _row("stop_100_wet_asphalt_abs", "crawls", dist=math.nan),
        _row("stop_100_dry_asphalt_abs", "fails", error="SimulationError: rolled over"),
        _row("stop_100_snow_abs", "none", lock=17.0),
        _row("stop_100_snow_abs", "fixed_pressure", lock=17.0),
    ]
    assert matrix.locked_on_homogeneous(rows) == ["crawls", "fails", "locks"]


def test_markdown_cells():
    rows = [
        _row("stop_100_dry_asphalt_abs", "a", dist=42.06, lock=0.0, yaw=0.04),
        _row("split_mu_100_abs", "a", dist=math.nan, lock=3.0, yaw=120.0),
        _row("stop_100_dry_asphalt_abs", "b", error="boom"),
    ]
    text = matrix.markdown(rows)
    assert "| `a` | 42.1 / 0.00 / 0.0 | no stop / 3.00 / 120.0 |" in text
    assert "| `b` | error | - |" in text
