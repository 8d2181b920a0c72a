"""The plant proofs, each against something independent of the simulation.

(1) coast-down against the closed-form solution of m_eff dv/dt = -(f_r m g + c v^2);
(2) locked wheels against v0^2 / (2 mu_locked g);
(3) energy balance: mechanical energy lost (MuJoCo's own kinetic + potential energy, plus the tyre
    spring) against the integrated dissipation of every force element;
static loads against m g, and load transfer under steady braking against m a h / L.
Proof (4) is tests/test_proof_quarter_car.py, proof (5) the ISO 8608 PSD test in tests/test_road.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_mj import scenarios, tyre
from abs_mj.sim import Simulation
from tests.conftest import run_scenario

G = 9.81


def test_static_corner_loads_sum_to_mg():
    r = run_scenario(driver={"pedal": 0.0}, sim={"max_time_s": 0.2})
    total = sum(r.static_loads_n)
    mg = r.total_mass_kg * G
    print(
        f"static corner loads {[round(f, 1) for f in r.static_loads_n]} N, sum {total:.1f} N, m g {mg:.1f} N"
    )
    assert abs(total - mg) / mg < 0.005
    # the 58/42 split designed into car.xml (CG 1.134 m behind the front axle of a 2.70 m wheelbase)
    front = (r.static_loads_n[0] + r.static_loads_n[1]) / total
    assert front == pytest.approx(1.566 / 2.70, abs=0.01)
    assert r.static_loads_n[0] == pytest.approx(r.static_loads_n[1], rel=1e-9)  # symmetric car


def test_coast_down_matches_closed_form():
    r = run_scenario(driver={"pedal": 0.0, "brake_onset_s": 0.0}, sim={"max_time_s": 8.0})
    s = r.signals
    t, v = s["t_s"] - s["t_s"][0], s["speed_mps"]
    m = r.total_mass_kg
    radius = s["radius_m"][len(t) // 2]
    m_eff = m + float(np.sum(1.0 / radius**2))  # + sum J / R^2, J = 1 kg m^2 per wheel (car.xml)
    a = 0.010 * G * m / m_eff  # rolling resistance f_r = 0.010 (TyreParams)
    b = 0.5 * 1.2 * 0.30 * 2.2 / m_eff  # c_aero = rho Cd A / 2 (AeroParams)
    va = math.sqrt(a / b) * np.tan(np.arctan(v[0] * math.sqrt(b / a)) - math.sqrt(a * b) * t)
    lost_sim, lost_an = v[0] - v[-1], v[0] - va[-1]
    print(
        f"coast-down over {t[-1]:.1f} s: speed lost {lost_sim:.4f} m/s, closed form {lost_an:.4f} m/s"
    )
    assert abs(lost_sim - lost_an) / lost_an < 0.01
    assert np.max(np.abs(v - va)) < 0.01
    assert np.max(np.abs(s["slip_x"][len(t) // 10 :])) < 0.002  # free rolling: slip near zero


def test_coast_down_without_drag_falls_by_rolling_resistance_only():
    r = run_scenario(
        driver={"pedal": 0.0, "brake_onset_s": 0.0},
        aero={"c_aero_kg_per_m": 0.0},
        sim={"max_time_s": 5.0},
    )
    s = r.signals
    t, v = s["t_s"] - s["t_s"][0], s["speed_mps"]
    radius = s["radius_m"][len(t) // 2]
    m_eff = r.total_mass_kg + float(np.sum(1.0 / radius**2))
    decel = -np.polyfit(t, v, 1)[0]
    expected = 0.010 * G * r.total_mass_kg / m_eff
    print(f"deceleration {decel:.5f} m/s^2, f_r g m / m_eff = {expected:.5f} m/s^2")
    assert decel == pytest.approx(expected, rel=0.01)


LOCKED = {
    "tyre": {"rolling_resistance": 0.0},
    "aero": {"c_aero_kg_per_m": 0.0},
    # brakes at once: no dead time, pressure step, no proportioning valve, so every wheel locks
    "brakes": {
        "dead_time_s": 0.0,
        "pedal": {"apply_rate_bar_per_s": 1e4, "max_pressure_bar": 300, "knee_slope": 1.0},
    },
    "driver": {"brake_onset_s": 0.1},
    "sim": {"friction_speed_term": False, "friction_load_term": False, "max_time_s": 40.0},
}


@pytest.mark.parametrize("surface", ["dry_asphalt", "wet_asphalt", "snow"])
def test_locked_wheel_stopping_distance(surface):
    r = run_scenario(road={"friction": {"type": "uniform", "surface": surface}}, **LOCKED)
    m = r.metrics
    mu = tyre.mu_locked(tyre.surface(surface))
    expected = m["initial_speed_mps"] ** 2 / (2.0 * mu * G)
    print(
        f"{surface}: locked-wheel stop {m['stopping_distance_m']:.2f} m, v0^2/(2 mu g) = {expected:.2f} m"
    )
    assert m["stopped"]
    assert all(t > 0.8 * m["stopping_time_s"] for t in m["lock_time_above_15kmh_s"].values())
    assert abs(m["stopping_distance_m"] - expected) / expected < 0.03


def test_energy_balance_of_a_dry_stop():
    r = Simulation(
        scenarios.load("stop_100_dry_asphalt_no_abs").replace(sim={"energy_accounting": True})
    ).run()
    assert r.error is None
    e = r.energy_j
    lost = e["mechanical_lost"]
    dissipated = sum(v for k, v in e.items() if k != "mechanical_lost")
    print({k: round(float(v), 1) for k, v in e.items()})
    print(
        f"mechanical energy lost {lost:.0f} J, dissipated {dissipated:.0f} J, "
        f"difference {(dissipated - lost) / lost:+.4%}"
    )
    assert (
        lost > 0.9 * 0.5 * r.total_mass_kg * (100 / 3.6) ** 2
    )  # almost all kinetic energy is gone
    assert abs(dissipated - lost) / lost < 0.01
    for key in ("tyre_slip", "brakes", "dampers", "rolling_resistance", "aero"):
        assert e[key] > 0.0, key


def test_front_axle_load_gain_under_steady_braking():
    r = Simulation(scenarios.load("stop_100_dry_asphalt_fixed_40bar")).run()
    s = r.signals
    v = s["speed_mps"]
    window = (v < 22.0) & (v > 12.0)  # after the pitch transient, before the stop
    decel = -np.polyfit(s["t_s"][window], v[window], 1)[0]
    fz = s["fz_n"][window]
    gain = float(np.mean(fz[:, 0] + fz[:, 1])) - (r.static_loads_n[0] + r.static_loads_n[1])
    expected = r.total_mass_kg * decel * 0.55 / 2.70  # m a h / L with car.xml's h and L
    print(
        f"deceleration {decel:.3f} m/s^2: front axle load gain {gain:.0f} N, m a h / L = {expected:.0f} N "
        f"({gain / expected - 1:+.1%})"
    )
    assert decel > 3.0
    assert abs(gain - expected) / expected < 0.10
    # and the rear axle loses what the front gains (no load appears from nowhere)
    rear = float(np.mean(fz[:, 2] + fz[:, 3])) - (r.static_loads_n[2] + r.static_loads_n[3])
    assert rear == pytest.approx(-gain, rel=0.02)


def test_stop_to_standstill_is_stable_and_wheels_hold():
    r = run_scenario(controller={"name": "none"}, sim={"hold_after_stop_s": 4.0})
    s = r.signals
    m = r.metrics
    t, t_stop = s["t_s"], m["stopping_time_s"] + 0.2  # brake onset at 0.2 s
    peaks, spans = [], []
    for k in range(4):
        sel = (t > t_stop + k) & (t <= t_stop + k + 1)
        peaks.append(float(np.max(s["speed_mps"][sel])))
        spans.append(float(np.ptp(s["x_m"][sel])))
    print(
        f"rest creep {m['rest_creep_m'] * 1000:.1f} mm; peak speed per second after the stop {peaks}"
    )
    # the body rocks back after a hard stop (pitch rebound, tyre and K_L compliance), then rests:
    # each second the motion shrinks (damped, no jitter), and it does not creep away
    assert m["rest_creep_m"] < 0.10
    assert all(b < a / 3.0 for a, b in zip(peaks, peaks[1:]))
    assert peaks[-1] < 0.001 and spans[-1] < 0.0005
    # no slip value ever blew up on the way to rest
    assert np.all(np.abs(s["slip_x"]) <= 1.0 + 1e-12)
