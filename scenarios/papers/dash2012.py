"""Dash & Subudhi 2012: adaptive sliding-mode slip control with surface (35) vs (36).

Source: docs/reference.md, "Seed papers".

What the paper publishes (sec. V, Fig. 5-8, Table 1): m = 1400 kg, J = 0.65 kg m^2, r = 0.31 m,
n_w = 4, 90 km/h (wheel 89.2 km/h), torque limit 2000 N m, desired slip 0.2 "tracked excellently
for a slippery road", the controller "avoids locking", the sliding variable converges to zero, the
wheel is pulled back from the verge of locking "at 2.3 seconds", and surface (36) gives "less
chattering" of the torque (Fig. 6) and the required voltage (Fig. 8) than (35). The figures survive
only as axis ticks: no curve values, no stopping distance or time. So most rows below have
``theirs = None`` and the paper's claim in the note; the tests (tests/test_dash2012.py) assert the
qualitative claims.

Our runs: scenarios/files/dash2012_surface35.toml / dash2012_surface36.toml (rigid quarter car,
400 kg and J = 1 kg m^2 fixed by models/quarter_car_rigid.xml, r = 0.31 m, Dash's DC-motor brake,
rational road mu_p = 0.4 at slip 0.2; see the files for every choice).

Measures (computed from the controller's own signals, sampled every control period, 1 ms):

* sliding phase: t >= 0.5 s after brake onset and vehicle speed >= 3 m/s (the reaching transient
  and the last metres, where slip is ill-conditioned, excluded);
* settling time: first instant after which |lambda - lambda_d| <= 0.02 (10 % of lambda_d) holds
  for the rest of the controlled stop (v >= 3 m/s);
* chattering: RMS of the high-frequency part of the torque command T_b (T_b minus its centred
  50 ms moving average, i.e. content above ~10 Hz: the slip loop's own motion - reaching,
  adaptation, the vehicle's deceleration - is slower than 5 Hz, the chattering limit cycles we see
  are 25-40 Hz); the same for the "required voltage" of Dash eq. (17) computed from the command
  (Fig. 8); and the number of sign changes of s per second;
* stopping distance / time: the run's metrics (brake onset to standstill).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from abs_mj.scenarios.papers import Row, reproduction

LAMBDA_D = 0.2
T_SLIDE_S = 0.5
V_MIN_MPS = 3.0
SETTLE_BAND = 0.02
HF_WINDOW_S = 0.05  # moving-average length of the high-pass [s]
G = 9.81
PAPER_RECOVERY_S = (
    2.3  # Dash sec. V: "the wheel speed suddenly is increases by the controller at 2.3 seconds"
)


def hf_rms(x: np.ndarray, n: int = 50) -> float:
    """RMS of x minus its centred n-sample moving average (edges of n samples dropped)."""
    x = np.asarray(x, dtype=float)
    if len(x) <= 2 * n:
        return float("nan")
    lp = np.convolve(x, np.ones(n) / n, mode="same")
    d = (x - lp)[n:-n]
    return float(np.sqrt(np.mean(d * d)))


def required_voltage(
    tb_nm: np.ndarray, omega_radps: np.ndarray, dt_s: float, motor: Any
) -> np.ndarray:
    """Dash eq. (17): V = (L / Km) dT_b/dt + (R / Km) T_b + Kb omega_w, T_b in the paper's sign
    (negative braking), from the torque command."""
    dtdt = np.gradient(tb_nm, dt_s)
    km = motor.torque_constant_nm_per_a
    return (
        motor.inductance_h / km * dtdt
        + motor.resistance_ohm / km * tb_nm
        + motor.back_emf_v_s_per_rad * omega_radps
    )


@dataclass(frozen=True)
class CaseResult:
    surface: int
    overrides: tuple[tuple[str, Any], ...]
    trace: dict[str, np.ndarray]
    """Per control instant while the controller is active: t_s, v_mps, omega_radps, lam, s,
    theta, tb_nm (paper's sign, clipped command), k."""
    metrics: dict[str, float]
    run_metrics: dict[str, Any]
    mu_peak: float
    error: str | None


def _ideal_stop_m(*, v0: float, mu: float, mass: float, c_aero: float) -> float:
    """Distance with mu_peak all the way plus quadratic drag: m/(2c) ln(1 + c v0^2 / (m mu g))."""
    if c_aero <= 0.0:
        return v0 * v0 / (2.0 * mu * G)
    return mass / (2.0 * c_aero) * math.log1p(c_aero * v0 * v0 / (mass * mu * G))


@functools.cache
def _run_cached(surface: int, overrides: tuple[tuple[str, Any], ...]) -> CaseResult:
    from abs_mj import scenarios, tyre
    from abs_mj.sim import Simulation, build_parts

    sc = scenarios.load(f"dash2012_surface{surface}")
    if overrides:
        params = dict(sc.config["controller"]["params"])
        params.update(dict(overrides))
        sc = sc.replace(controller={"name": sc.config["controller"]["name"], "params": params})
    parts = build_parts(sc)
    sim = Simulation(sc)
    rows: list[tuple[float, ...]] = []

    def listen(t_s: float, meas: list, out: list, due: list) -> None:
        c = sim.controllers[0]
        if due[0] and not c.frozen:
            core = c.core
            rows.append(
                (
                    t_s,
                    meas[0].vehicle_speed_mps,
                    meas[0].wheel_speed_radps,
                    core.lam,
                    core.s,
                    core.theta,
                    core.tb,
                    core.k,
                )
            )

    sim.control.step_listeners.append(listen)
    result = sim.run()
    a = np.array(rows)
    keys = ("t_s", "v_mps", "omega_radps", "lam", "s", "theta", "tb_nm", "k")
    trace = {k: a[:, i] for i, k in enumerate(keys)}
    dt = float(sim.controllers[0].period_s)
    mu_peak = float(tyre.peak(parts.surfaces[0])[1])
    lam_d = -float(sim.controllers[0].params.lambda_d)
    t, v, lam, s, tb = trace["t_s"], trace["v_mps"], trace["lam"], trace["s"], trace["tb_nm"]
    active = v >= V_MIN_MPS
    slide = active & (t >= T_SLIDE_S)
    err = lam - lam_d
    outside = np.nonzero(active & (np.abs(err) > SETTLE_BAND))[0]
    settle = (
        float(t[outside[-1] + 1])
        if len(outside) and outside[-1] + 1 < len(t)
        else (0.0 if not len(outside) else float("nan"))
    )
    slip = -lam
    ia = np.nonzero(active)[0]
    peak_i = ia[np.argmax(slip[ia])]
    recovery = float("nan")
    if slip[peak_i] > 0.5:  # near lock: when did the controller pull the wheel back into the band?
        back = np.nonzero((np.arange(len(t)) > peak_i) & active & (np.abs(err) <= SETTLE_BAND))[0]
        recovery = float(t[back[0]]) if len(back) else float("nan")
    ss = slide
    span = float(t[ss][-1] - t[ss][0]) if ss.sum() > 1 else float("nan")
    volt = required_voltage(tb, trace["omega_radps"], dt, parts.brake_params.motor)
    n_hf = max(2, int(round(HF_WINDOW_S / dt)))
    theta_end = float(trace["theta"][ia[-1]])
    m = result.metrics
    metrics = {
        "settling_time_s": settle,
        "steady_rms_error": float(np.sqrt(np.mean(err[ss] ** 2))),
        "steady_mean_abs_error": float(np.mean(np.abs(err[ss]))),
        "steady_rms_s": float(np.sqrt(np.mean(s[ss] ** 2))),
        "peak_slip": float(slip[peak_i]),
        "peak_slip_time_s": float(t[peak_i]),
        "recovery_time_s": recovery,
        "mu_p_estimate": theta_end,
        "hf_torque_rms_nm": hf_rms(tb[ss], n_hf),
        "hf_voltage_rms_v": hf_rms(volt[ss], n_hf),
        "s_sign_changes_per_s": float(np.sum(np.diff(np.sign(s[ss])) != 0) / span),
        "positive_torque_fraction": float(np.mean(tb[ss] > 0.0)),
        "stopping_distance_m": float(m["stopping_distance_m"]),
        "stopping_time_s": float(m["stopping_time_s"]),
        "lock_time_above_15kmh_s": float(sum(m["lock_time_above_15kmh_s"].values())),
        "ideal_stop_m": _ideal_stop_m(
            v0=float(m["initial_speed_mps"]),
            mu=mu_peak,
            mass=float(result.total_mass_kg),
            c_aero=float(parts.aero.c_aero_kg_per_m),
        ),
    }
    return CaseResult(
        surface=surface,
        overrides=overrides,
        trace=trace,
        metrics=metrics,
        run_metrics=dict(m),
        mu_peak=mu_peak,
        error=result.error,
    )


def run_case(surface: int, **overrides: Any) -> CaseResult:
    """Run dash2012_surface{surface} with controller parameter overrides (cached per process)."""
    return _run_cached(int(surface), tuple(sorted(overrides.items())))


def b_ratio(params: Any = None) -> float:
    """b_hat / b for the controller's nominal b (= c3): (1 - delta^2)^(1/2) (Dash (41)-(43)); the
    adaptation settles at mu_p * b_hat / b when the plant's b equals the nominal one."""
    from abs_mj.controllers.dash2012 import SmcDashParams, b_bounds

    p = params or SmcDashParams()
    b_hat, _ = b_bounds(1.0, p.uncertainty)
    return b_hat


THIN_PHI = 0.01
NO_ADAPT = {"gamma": 1e6}  # theta_hat frozen at theta0 = 0.5 (true mu_p 0.4: 25 % high)
NO_ADAPT_THIN_PHIS = (0.02, 0.015, 0.012)
DASH_TABLE1 = {"vehicle_mass_kg": 1400.0, "normal_load_n": 3560.0, "wheel_inertia_kg_m2": 0.65}


@reproduction(
    "dash2012", title="Dash & Subudhi 2012: adaptive SMC slip control, sliding surface (35) vs (36)"
)
def reproduce() -> list[Row]:
    rows: list[Row] = []
    res = {S: run_case(S) for S in (35, 36)}
    for S, r in res.items():
        m = r.metrics
        case = f"surface ({S}), defaults"
        rows += [
            {
                "case": case,
                "quantity": "settling time (|e| <= 0.02)",
                "ours": m["settling_time_s"],
                "theirs": None,
                "unit": "s",
                "note": "Fig. 7: tracks 0.2 'excellently'",
            },
            {
                "case": case,
                "quantity": "steady slip RMS error",
                "ours": 100.0 * m["steady_rms_error"],
                "theirs": None,
                "unit": "% slip",
                "note": f"t >= {T_SLIDE_S} s, v >= {V_MIN_MPS} m/s",
            },
            {
                "case": case,
                "quantity": "peak slip",
                "ours": m["peak_slip"],
                "theirs": None,
                "unit": "-",
                "note": f"at {m['peak_slip_time_s']:.3f} s; Fig. 7 slip axis spans 0..-0.8",
            },
            {
                "case": case,
                "quantity": "near-lock recovery time",
                "ours": m["recovery_time_s"],
                "theirs": PAPER_RECOVERY_S,
                "unit": "s",
                "note": "sec. V; nan: our slip never exceeded 0.5",
            },
            {
                "case": case,
                "quantity": "mu_p estimate at 3 m/s",
                "ours": m["mu_p_estimate"],
                "theirs": None,
                "unit": "-",
                "note": f"true {r.mu_peak:.3f}; equilibrium mu_p b_hat/b = {r.mu_peak * b_ratio():.3f}",
            },
            {
                "case": case,
                "quantity": "HF torque RMS (chattering)",
                "ours": m["hf_torque_rms_nm"],
                "theirs": None,
                "unit": "N m",
                "note": "Fig. 6",
            },
            {
                "case": case,
                "quantity": "HF required voltage RMS",
                "ours": m["hf_voltage_rms_v"],
                "theirs": None,
                "unit": "V",
                "note": "Fig. 8, eq. (17) from the command",
            },
            {
                "case": case,
                "quantity": "sign changes of s",
                "ours": m["s_sign_changes_per_s"],
                "theirs": None,
                "unit": "1/s",
                "note": "",
            },
            {
                "case": case,
                "quantity": "stopping distance",
                "ours": m["stopping_distance_m"],
                "theirs": None,
                "unit": "m",
                "note": f"not in the paper; peak mu all the way: {m['ideal_stop_m']:.2f} m",
            },
            {
                "case": case,
                "quantity": "stopping time",
                "ours": m["stopping_time_s"],
                "theirs": None,
                "unit": "s",
                "note": "not in the paper (its plots span 0-3 s)",
            },
        ]
    ratio = res[36].metrics["hf_torque_rms_nm"] / res[35].metrics["hf_torque_rms_nm"]
    rows.append(
        {
            "case": "(36) / (35), defaults",
            "quantity": "HF torque RMS ratio",
            "ours": ratio,
            "theirs": None,
            "unit": "-",
            "note": "paper: (36) chatters less, i.e. < 1 (no number)",
        }
    )
    thin = {S: run_case(S, phi=THIN_PHI) for S in (35, 36)}
    for S, r in thin.items():
        rows.append(
            {
                "case": f"surface ({S}), phi = {THIN_PHI}",
                "quantity": "HF torque RMS (chattering)",
                "ours": r.metrics["hf_torque_rms_nm"],
                "theirs": None,
                "unit": "N m",
                "note": f"steady RMS slip error {100 * r.metrics['steady_rms_error']:.2f} %",
            }
        )
    rows.append(
        {
            "case": f"(36) / (35), phi = {THIN_PHI}",
            "quantity": "HF torque RMS ratio",
            "ours": thin[36].metrics["hf_torque_rms_nm"] / thin[35].metrics["hf_torque_rms_nm"],
            "theirs": None,
            "unit": "-",
            "note": "paper: < 1",
        }
    )
    fixed = {S: run_case(S, **NO_ADAPT) for S in (35, 36)}
    for S, r in fixed.items():
        rows.append(
            {
                "case": f"surface ({S}), no adaptation",
                "quantity": "steady mean |slip error|",
                "ours": 100.0 * r.metrics["steady_mean_abs_error"],
                "theirs": None,
                "unit": "% slip",
                "note": f"mu_p_hat fixed 0.5 vs 0.4; HF torque {r.metrics['hf_torque_rms_nm']:.2f} N m",
            }
        )
    for phi in NO_ADAPT_THIN_PHIS:  # can (35) reach (36)'s accuracy by thinning its layer?
        r = run_case(35, phi=phi, **NO_ADAPT)
        rows.append(
            {
                "case": f"surface (35), no adaptation, phi = {phi}",
                "quantity": "steady mean |slip error|",
                "ours": 100.0 * r.metrics["steady_mean_abs_error"],
                "theirs": None,
                "unit": "% slip",
                "note": f"HF torque {r.metrics['hf_torque_rms_nm']:.2f} N m",
            }
        )
    r = run_case(36, **DASH_TABLE1)
    rows.append(
        {
            "case": "surface (36), Table 1 model in controller",
            "quantity": "steady slip RMS error",
            "ours": 100.0 * r.metrics["steady_rms_error"],
            "theirs": None,
            "unit": "% slip",
            "note": f"plant 400 kg / J 1.0; mu_p estimate {r.metrics['mu_p_estimate']:.3f}",
        }
    )
    return rows
