"""Yi, Alvarez, Horowitz 2002: underestimation of the peak friction and peak slip, reproduced.

The paper (docs/reference.md, "Seed papers") reports no tables of results, only figures of one
emergency stop (Figs. 5-8) and of the estimated friction curve with right and wrong initial
conditions (Fig. 9), and the claim of Theorems 1-2: with the initial parameter errors signed as in Lemma 4, the estimates of the peak
slip and the peak friction stay at or below the true values; with persistent excitation they
converge.  The rows below put our figures beside those claims ("theirs" is the bound the paper
states, or None where it gives no number; the note says what the paper shows).

Helpers shared with ``tests/test_yi2002.py``: :func:`run_case` (one closed-loop stop with the
controller's internals at every control instant, cached), :func:`estimate_errors`,
:func:`road_theta` (the true eq. (8) parameters of the road) and :func:`pe_open_loop` (the PAA on
its own under persistent excitation).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from abs_mj import scenarios, tyre
from abs_mj.controllers.yi2002 import paa_step, predict
from abs_mj.scenarios.papers import Row, reproduction
from abs_mj.sim import RunResult, Simulation

KB_TRUE_NM_PER_PA = 9.0e-4
"""The scenarios' brake gain (Table I K_b = 0.9 read as N m/kPa; ``[brakes.front]``)."""

ROAD_FIT_SLIP_RANGE = (0.01, 0.45)
"""Slip range of the eq. (8) fit that defines the road's true Theta (Yi fits and uses (8) on
[0, lambda_m] and caps the estimate at 0.45)."""


@dataclass(frozen=True)
class YiRun:
    name: str
    result: RunResult
    samples: tuple[dict[str, float], ...]
    """Controller internals at every control instant, with ``t_s``, ``mu_peak_true``."""
    surface: tyre.FrictionModel
    slip_peak_true: float


def road_theta(surface: tyre.FrictionModel) -> tuple[float, ...]:
    """The true Theta of a road: least-squares fit of eq. (8) to its curve over slip 0.01-0.45."""
    lo, hi = ROAD_FIT_SLIP_RANGE
    return tyre.fit_yi_loglinear(surface, slip_min=lo, slip_max=hi).theta


@functools.cache
def _run_cached(name: str, changes_json: str) -> YiRun:
    sc = scenarios.load(name)
    ch = json.loads(changes_json)
    changes: dict[str, Any] = {}
    if ch["params"]:
        cp = dict(sc.config["controller"]["params"])
        cp.update(ch["params"])
        changes["controller"] = {"params": cp}
    if ch["surfaces"]:
        changes["surfaces"] = ch["surfaces"]
    if changes:
        sc = sc.replace(**changes)
    sim = Simulation(sc)
    samples: list[dict[str, float]] = []
    get = getattr(sim.controllers[0], "internals", None)

    def listen(t_s: float, meas: Any, cmds: Any, due: Any) -> None:
        if get is not None:
            d = get()
            d["t_s"] = t_s
            samples.append(d)

    sim.control.step_listeners.append(listen)
    result = sim.run()
    surface = sim.plant.surface_consts[0].model
    for d in samples:
        d["mu_peak_true"] = tyre.peak(surface, speed_mps=d.get("speed_mps", 0.0))[1]
    return YiRun(
        name=name,
        result=result,
        samples=tuple(samples),
        surface=surface,
        slip_peak_true=tyre.peak(surface)[0],
    )


def run_case(
    name: str,
    params: dict[str, Any] | None = None,
    surfaces: dict[str, dict[str, Any]] | None = None,
) -> YiRun:
    """One stop of a registered scenario, optionally with controller params / surfaces changed
    (cached: the tests and the reproduction share the runs)."""
    return _run_cached(
        name, json.dumps({"params": params or {}, "surfaces": surfaces or {}}, sort_keys=True)
    )


def estimate_errors(run: YiRun, *, theta_true: tuple[float, ...] | None = None) -> dict[str, float]:
    """Over-estimation of the peak slip and peak friction over the whole stop (every control
    instant with the car moving), final values, and whether Theta - Theta_hat kept Lemma 4's signs."""
    moving = [
        d
        for d in run.samples
        if d["speed_mps"] > run.result.scenario.config["sim"]["stop_speed_mps"]
    ]
    adapting = [d for d in moving if d["speed_mps"] >= 2.0]
    out = {
        "max_slip_over": max(d["slip_peak_est"] - run.slip_peak_true for d in moving),
        "max_mu_over": max(d["mu_peak_est"] - d["mu_peak_true"] for d in moving),
        "final_slip_peak_est": adapting[-1]["slip_peak_est"],
        "final_mu_peak_est": adapting[-1]["mu_peak_est"],
        "final_mu_peak_true": adapting[-1]["mu_peak_true"],
        "final_kb_nm_per_pa": adapting[-1]["kb_est_nm_per_pa"],
        "max_slip_measured": max(d["slip"] for d in adapting),
        "slip_peak_true": run.slip_peak_true,
    }
    th = theta_true if theta_true is not None else road_theta(run.surface)
    keys = ("theta1_ln_p1", "theta2_p2", "theta3_p3", "theta4_p4", "theta5_p5")
    signs = True
    for d in moving:
        e = [th[i] - d[k] for i, k in enumerate(keys)]
        signs = signs and e[0] > 0 and e[1] < 0 and e[2] < 0 and e[4] < 0
    out["lemma4_signs_kept"] = float(signs)
    return out


def pe_open_loop(
    *,
    theta_true: tuple[float, ...] = tyre.YI_TABLE_I_THETA,
    theta0: tuple[float, ...] = (3.0, 3.5, 2.8, 1.0, 0.012),
    gains: tuple[float, ...] = (1.0, 1.0, 1.0, 5.0, 1e-4),
    duration_s: float = 1000.0,
    dt_s: float = 0.02,
) -> dict[str, Any]:
    """Yi's PAA (10) alone, fed the exact eq. (8) friction of ``theta_true`` along a persistently
    exciting path (slip 0.01-0.45 at 0.37 Hz, speed 5-30 m/s at 0.11 Hz).  Returns the Lyapunov
    function V = Theta_tilde^T Gamma^-1 Theta_tilde at every 10 s, the final map error
    max |mu_hat - mu| over the excited set, and the peak estimates."""
    model = tyre.YiLogLinear.from_theta(theta_true)
    th = list(theta0)
    v_hist: list[float] = []
    n = int(round(duration_s / dt_s))
    every = max(1, int(round(10.0 / dt_s)))
    for k in range(n + 1):
        t = k * dt_s
        lam = 0.01 + 0.44 * (0.5 - 0.5 * math.cos(2.0 * math.pi * 0.37 * t))
        v = 17.5 + 12.5 * math.sin(2.0 * math.pi * 0.11 * t)
        if k % every == 0:
            v_hist.append(sum((a - b) ** 2 / g for a, b, g in zip(theta_true, th, gains)))
        if k < n:
            th, _ = paa_step(th, gains, slip=lam, speed_mps=v, mu=model.mu(lam, v), dt_s=dt_s)
    grid = [(0.02 + 0.43 * i / 40, 5.0 + 25.0 * j / 5) for i in range(41) for j in range(6)]

    def map_error(theta: Sequence[float]) -> float:
        return max(abs(math.exp(predict(theta, s, v)) - model.mu(s, v)) for s, v in grid)

    v_mid = 17.5
    return {
        "theta": tuple(th),
        "lyapunov": v_hist,
        "map_error": map_error(th),
        "initial_map_error": map_error(theta0),
        "peak": tyre.yi_peak(th, speed_mps=v_mid),
        "peak_true": tyre.yi_peak(theta_true, speed_mps=v_mid),
    }


def utilisation(run: YiRun) -> float:
    """Mean of mu_used / mu_peak(v) over the stop above 2 m/s (1 = always at the peak)."""
    s = run.result.signals
    v = s["speed_mps"]
    sel = v > 2.0
    mm = np.array([tyre.peak(run.surface, speed_mps=x)[1] for x in v[sel]])
    return float(np.mean(s["mu_used"][sel, 0] / mm))


@reproduction(
    "yi2002",
    title="Yi, Alvarez, Horowitz 2002: adaptive emergency braking, underestimation of "
    "peak friction and peak slip (quarter car, Table I road)",
)
def reproduce() -> list[Row]:
    rows: list[Row] = []
    good = run_case("yi2002_underestimation")
    wrong = run_case("yi2002_wrong_signs")
    allw = run_case("yi2002_all_wrong_signs")
    dither = run_case("yi2002_excitation")
    ideal = run_case("yi2002_ideal")
    locked = run_case("yi2002_locked")
    eg, ew, ea, ed = (estimate_errors(r) for r in (good, wrong, allw, dither))
    case = "Lemma 4 signs (Fig. 5-8, 9a)"
    rows += [
        {
            "case": case,
            "quantity": "max(lambda_m_hat - lambda_m)",
            "ours": eg["max_slip_over"],
            "theirs": 0.0,
            "unit": "-",
            "note": "Theorem 1: <= 0 for the whole stop",
        },
        {
            "case": case,
            "quantity": "max(mu_m_hat - mu_m(v))",
            "ours": eg["max_mu_over"],
            "theirs": 0.0,
            "unit": "-",
            "note": "Theorem 2: <= 0 for the whole stop",
        },
        {
            "case": case,
            "quantity": "Lemma 4 error signs kept",
            "ours": eg["lemma4_signs_kept"],
            "theirs": 1.0,
            "unit": "bool",
            "note": "Lemma 3: the region is invariant",
        },
        {
            "case": case,
            "quantity": "final lambda_m_hat",
            "ours": eg["final_slip_peak_est"],
            "theirs": None,
            "unit": "-",
            "note": f"true {eg['slip_peak_true']:.4f}; no PE in the stop (Yi on Fig. 8)",
        },
        {
            "case": case,
            "quantity": "final K_b_hat",
            "ours": eg["final_kb_nm_per_pa"] * 1e3,
            "theirs": 0.9,
            "unit": "N m/kPa",
            "note": "Table I true K_b 0.9 (units read as N m/kPa); start 1.0",
        },
        {
            "case": case,
            "quantity": "max measured slip (v > 2 m/s)",
            "ours": eg["max_slip_measured"],
            "theirs": None,
            "unit": "-",
            "note": "Fig. 7 slip axis tops at 0.25",
        },
        {
            "case": case,
            "quantity": "stopping time",
            "ours": good.result.metrics["stopping_time_s"],
            "theirs": None,
            "unit": "s",
            "note": "Figs. 5-7 time axes end at 4 s (v0 about 30 m/s)",
        },
        {
            "case": case,
            "quantity": "max brake torque",
            "ours": float(np.max(good.result.signals["torque_nm"])),
            "theirs": None,
            "unit": "N m",
            "note": "Fig. 6 axis tops at 1500 N m (paper's vehicle unknown)",
        },
    ]
    case = "p1~(0) < 0 (Fig. 9b)"
    rows += [
        {
            "case": case,
            "quantity": "max(lambda_m_hat - lambda_m)",
            "ours": ew["max_slip_over"],
            "theirs": None,
            "unit": "-",
            "note": "Fig. 9(b): > 0, no underestimation of lambda_m",
        },
        {
            "case": case,
            "quantity": "max(mu_m_hat - mu_m(v))",
            "ours": ew["max_mu_over"],
            "theirs": None,
            "unit": "-",
            "note": "> 0 (from the start: p1~(0) < 0)",
        },
    ]
    case = "all signs wrong"
    rows += [
        {
            "case": case,
            "quantity": "final lambda_m_hat",
            "ours": ea["final_slip_peak_est"],
            "theirs": 0.45,
            "unit": "-",
            "note": "footnote 4 cap; Yi: the stop is still accomplished",
        },
        {
            "case": case,
            "quantity": "stopped without lock",
            "ours": float(
                allw.result.metrics["stopped"]
                and max(allw.result.metrics["lock_time_above_15kmh_s"].values()) == 0.0
            ),
            "theirs": 1.0,
            "unit": "bool",
            "note": "Yi sec. VI",
        },
    ]
    case = "stopping distance from 30 m/s"
    for label, r, note in (
        ("ideal peak slip", ideal, "reference bound (not in paper)"),
        ("yi_adaptive, Lemma 4", good, "Yi: 'close to minimal braking distance'"),
        ("yi_adaptive, p1~ < 0", wrong, "Yi: bad lambda_m estimate -> longer"),
        ("yi_adaptive, all wrong", allw, "Yi: bad lambda_m estimate -> longer"),
        ("locked wheel", locked, "no ABS"),
    ):
        rows.append(
            {
                "case": case,
                "quantity": label,
                "ours": r.result.metrics["stopping_distance_m"],
                "theirs": None,
                "unit": "m",
                "note": f"{note}; friction use {utilisation(r):.3f}",
            }
        )
    pe = pe_open_loop()
    case = "PAA alone, persistent excitation"
    rows += [
        {
            "case": case,
            "quantity": "map error after 1000 s",
            "ours": pe["map_error"],
            "theirs": 0.0,
            "unit": "-",
            "note": f"converges (abstract); start {pe['initial_map_error']:.3f}",
        },
        {
            "case": case,
            "quantity": "peak slip error after 1000 s",
            "ours": pe["peak"][0] - pe["peak_true"][0],
            "theirs": 0.0,
            "unit": "-",
            "note": "parameters themselves converge far slower (weak directions)",
        },
    ]
    case = "closed loop, +-0.05 slip dither"
    rows += [
        {
            "case": case,
            "quantity": "final lambda_m_hat - lambda_m",
            "ours": ed["final_slip_peak_est"] - ed["slip_peak_true"],
            "theirs": 0.0,
            "unit": "-",
            "note": "NOT reproduced: no convergence within one 4 s stop",
        },
        {
            "case": case,
            "quantity": "max(mu_m_hat - mu_m(v))",
            "ours": ed["max_mu_over"],
            "theirs": None,
            "unit": "-",
            "note": "dither (ours) breaks the underestimation",
        },
    ]
    return rows
