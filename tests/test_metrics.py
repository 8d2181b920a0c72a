"""Run metrics on synthetic signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from abs_mj.metrics import compute_metrics


def _signals(*, v0=25.0, a=8.0, dt=0.001, lock=None):
    t = np.arange(0.0, v0 / a + 0.5, dt)
    v = np.maximum(v0 - a * t, 0.0)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    n = len(t)
    sig = {
        "t_s": t,
        "x_m": x,
        "y_m": np.zeros(n),
        "speed_mps": v,
        "yaw_rad": np.zeros(n),
        "yaw_rate_radps": np.zeros(n),
        "steering_wheel_deg": np.zeros(n),
        "wheel_slip": np.zeros((n, 2)),
    }
    if lock is not None:
        sig["wheel_slip"][(t >= lock[0]) & (t < lock[1]), 0] = 1.0
    return sig


def test_constant_deceleration():
    sig = _signals()
    stop = 25.0 / 8.0
    m = compute_metrics(
        signals=sig,
        wheels=("fl", "fr"),
        events=[(0.0, "brake_onset", ""), (stop, "standstill", "")],
        lock_slip=0.95,
        lock_min_speed_mps=15 / 3.6,
        nominal_speed_mps=26.0,
    )
    assert m["stopping_distance_m"] == pytest.approx(25.0**2 / 16.0, rel=1e-3)
    assert m["mfdd_mps2"] == pytest.approx(8.0, rel=1e-3)  # ECE: (vb^2 - ve^2) / (2 (se - sb))
    assert m["stopping_distance_corrected_m"] == pytest.approx(
        26.0**2 / 16.0, rel=1e-3
    )  # ISO 21994
    assert m["lock_time_above_15kmh_s"] == {"fl": 0.0, "fr": 0.0}


def test_lock_time_counts_only_above_15_kmh():
    sig = _signals(lock=(1.0, 3.5))  # v < 15 km/h after (25 - 4.17) / 8 = 2.60 s
    m = compute_metrics(
        signals=sig,
        wheels=("fl", "fr"),
        events=[(0.0, "brake_onset", ""), (3.125, "standstill", "")],
        lock_slip=0.95,
        lock_min_speed_mps=15 / 3.6,
    )
    assert m["lock_time_above_15kmh_s"]["fl"] == pytest.approx(2.604 - 1.0, abs=0.003)
    assert m["lock_time_above_15kmh_s"]["fr"] == 0.0
