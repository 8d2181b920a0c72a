"""Run metrics, computed from recorded signals only (so they can be recomputed from a log)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

KMH = 1.0 / 3.6


def mfdd_mps2(
    *, t_s: np.ndarray, speed_mps: np.ndarray, distance_m: np.ndarray, v0_mps: float
) -> float:
    """Mean fully developed deceleration [m/s^2], UN ECE R13-H Annex 3 / R13 Annex 4:
    d_m = (v_b^2 - v_e^2) / (25.92 (s_e - s_b)) with v in km/h, s in m, v_b = 0.8 v0, v_e = 0.1 v0.
    Equivalent in SI: (v_b^2 - v_e^2) / (2 (s_e - s_b)). Crossings are linearly interpolated.
    """
    vb, ve = 0.8 * v0_mps, 0.1 * v0_mps
    sb = _distance_at_speed(speed_mps, distance_m, vb)
    se = _distance_at_speed(speed_mps, distance_m, ve)
    if sb is None or se is None or se <= sb:
        return float("nan")
    return (vb * vb - ve * ve) / (2.0 * (se - sb))


def _distance_at_speed(speed: np.ndarray, dist: np.ndarray, v: float) -> float | None:
    """Distance at the first time speed falls to v (linear interpolation)."""
    below = np.nonzero(speed <= v)[0]
    if len(below) == 0:
        return None
    j = int(below[0])
    if j == 0:
        return float(dist[0])
    s0, s1 = speed[j - 1], speed[j]
    f = (s0 - v) / (s0 - s1) if s0 != s1 else 0.0
    return float(dist[j - 1] + f * (dist[j] - dist[j - 1]))


def compute_metrics(
    *,
    signals: dict[str, np.ndarray],
    wheels: Sequence[str],
    events: Sequence[tuple[float, str, str]],
    lock_slip: float,
    lock_min_speed_mps: float,
    nominal_speed_mps: float | None = None,
) -> dict[str, Any]:
    """The run's summary figures. Distances are path lengths of the CG from brake onset."""
    t = signals["t_s"]
    onset_t = next((e[0] for e in events if e[1] == "brake_onset"), None)
    stop_t = next((e[0] for e in events if e[1] == "standstill"), None)
    out: dict[str, Any] = {"sim_time_s": float(t[-1]) if len(t) else 0.0}
    nan = float("nan")
    i0 = int(np.searchsorted(t, onset_t - 1e-12)) if onset_t is not None else len(t)
    if len(t) - i0 < 2:
        out.update(
            stopping_distance_m=nan,
            stopping_time_s=nan,
            mfdd_mps2=nan,
            max_abs_yaw_rate_dps=nan,
            max_lateral_offset_m=nan,
            max_heading_deviation_deg=nan,
            lock_time_above_15kmh_s={k: 0.0 for k in wheels},
            stopped=False,
        )
        return out
    i0 = int(np.searchsorted(t, onset_t - 1e-12))
    seg = slice(i0, None)
    x, y = signals["x_m"][seg], signals["y_m"][seg]
    step = np.hypot(np.diff(x), np.diff(y))
    dist = np.concatenate([[0.0], np.cumsum(step)])
    speed = signals["speed_mps"][seg]
    tt = t[seg]
    v0 = float(speed[0])
    if stop_t is not None:
        i_stop = int(np.searchsorted(tt, stop_t - 1e-12))
        i_stop = min(i_stop, len(tt) - 1)
        # ISO 21994 / ECE: distance from brake onset to the point where the car first comes to
        # rest; the rocking back of the body after the stop is reported as rest_creep_m.
        out["stopping_distance_m"] = float(dist[i_stop])
        if nominal_speed_mps and v0 > 0.0:
            # ISO 21994: the distance corrected to the nominal initial speed, s (v_nom / v_i)^2
            out["stopping_distance_corrected_m"] = (
                float(dist[i_stop]) * (nominal_speed_mps / v0) ** 2
            )
        out["stopping_time_s"] = float(stop_t - onset_t)
        out["rest_creep_m"] = float(math.hypot(x[-1] - x[i_stop], y[-1] - y[i_stop]))
        out["stopped"] = True
    else:
        out["stopping_distance_m"] = nan
        out["stopping_time_s"] = nan
        out["rest_creep_m"] = nan
        out["stopped"] = False
    out["travel_m"] = float(dist[-1])
    out["initial_speed_mps"] = v0
    out["mfdd_mps2"] = mfdd_mps2(t_s=tt, speed_mps=speed, distance_m=dist, v0_mps=v0)
    out["max_abs_yaw_rate_dps"] = float(np.max(np.abs(np.degrees(signals["yaw_rate_radps"][seg]))))
    # lateral offset from the initial straight line, heading relative to the initial heading
    yaw = np.unwrap(signals["yaw_rad"][seg])
    h0 = yaw[0]
    lateral = -(x - x[0]) * math.sin(h0) + (y - y[0]) * math.cos(h0)
    out["max_lateral_offset_m"] = float(np.max(np.abs(lateral)))
    out["max_heading_deviation_deg"] = float(np.max(np.abs(np.degrees(yaw - h0))))
    sw = signals["steering_wheel_deg"][seg] - signals["steering_wheel_deg"][i0]
    out["max_steering_correction_deg"] = float(np.max(np.abs(sw)))
    first = tt <= tt[0] + 2.0
    out["max_steering_correction_first_2s_deg"] = float(np.max(np.abs(sw[first])))
    # lock: slip above lock_slip while the vehicle is above lock_min_speed
    slip = signals["wheel_slip"][seg]
    fast = speed > lock_min_speed_mps
    dts = np.diff(tt, append=tt[-1])
    out["lock_time_above_15kmh_s"] = {
        k: float(np.sum(dts[(slip[:, j] > lock_slip) & fast])) for j, k in enumerate(wheels)
    }
    return out
