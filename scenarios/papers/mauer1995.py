"""Mauer 1995, "A Fuzzy Logic Controller for an ABS Braking System": our runs beside the
published figures. ``abs-mj reproduce mauer1995``.

Published (sec. VI, Figs. 12-17), quarter car from 30 m/s, quantising actuator, 5 ms sampling:

* Fig. 16/17, rough road, ice between 14 m and 26 m: the PI controller stops in 61 m, the fuzzy
  controller in 54 m;
* Fig. 12 (smooth road, ice between 0.5 s and 1.0 s): "wheel slippage is limited to a maximum of
  50 %" on ice;
* Fig. 15: with +-2 % slip noise at the controller input "the control system's performance is
  virtually unaffected".

Scenarios: ``scenarios/files/mauer1995_*.toml`` (Fig. 16 is the Fig. 17 file with the PI, built here). Controllers: ``fuzzy_mauer``; for the PI the
project's ``pi_slip`` (controllers/slip.py) in Mauer's set-up (torque output, 8 % reference), with
our own ``mauer_pi`` (controllers/mauer1995.py, tuned on the smooth road) reported beside it; if
``pi_slip`` is not registered, ``mauer_pi`` takes its place.
Nothing here is hard-coded but the paper's numbers ("theirs").

Slip on ice is Mauer's slip ratio (v - omega R(t)) / v of the recorded signals (v: vehicle speed,
R(t): loaded radius), its maximum while the contact patch is on ice.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from abs_mj import controllers, scenarios
from abs_mj.scenarios.papers import Row, reproduction
from abs_mj.sim import RunResult, Simulation

PAPER_FUZZY_STOP_M = 54.0  # Mauer sec. VI, Fig. 17
PAPER_PI_STOP_M = 61.0  # Mauer sec. VI, Fig. 16
PAPER_ICE_SLIP_MAX = 0.50  # Mauer sec. VI, Fig. 12: "limited to a maximum of 50 %"
PAPER_ICE_T0_S, PAPER_ICE_T1_S = 0.5, 1.0  # Mauer Figs. 12/13: "ice between 0.5 s and 1.0 s"

SMOOTH = "mauer1995_fig12_smooth_ice"
ROUGH_FUZZY = "mauer1995_fig17_rough_ice_fuzzy"
ROUGH_PI = "mauer1995_fig16_rough_ice_pi"
"""Fig. 16: the rough-road scenario of Fig. 17 with the PI controller, built here from that file
(not a registered scenario), so that the two runs differ in the controller only."""
PI_SETUP = {"name": "pi_slip", "params": {"output": "torque", "target_slip": 0.08}}
"""Mauer's comparison PI (sec. VI): the project's pi_slip (controllers/slip.py) in Mauer's set-up:
torque demand to the quantising actuator, reference slip 8 % (the dry optimum of Mauer's tyre)."""
NOISY = "mauer1995_fig15_noisy"

STOP_TOLERANCE = 0.10
"""Relative agreement we call a reproduction of a stopping distance. Why 10 %: Mauer gives no
vehicle or tyre numbers; the one that moves a friction-limited stop most is the dry peak friction,
which his text bounds only loosely (our reading of his Fig. 2 statements gives D = 0.9-1.0 at our
wheel loads, and v^2 / (2 mu g) scales with 1 / mu: 10 %). The road realisation is a second, smaller
source (ISO 8608 class C seeds 1-3 move our PI stop by about +-1 %)."""


MAUER_PI = {"name": "mauer_pi", "params": {}}


def pi_controller_name() -> str:
    """Mauer's PI comparison: the project's ``pi_slip`` if registered (the scenario file's choice),
    else our ``mauer_pi``."""
    return "pi_slip" if "pi_slip" in controllers.REGISTRY else "mauer_pi"


def _scenario(name: str, **over: Mapping[str, Any]):
    if name == ROUGH_PI:
        pi = PI_SETUP if pi_controller_name() == "pi_slip" else MAUER_PI
        sc = scenarios.load(ROUGH_FUZZY)
        sc = sc.replace(
            name=ROUGH_PI,
            description="Mauer 1995 Fig. 16: "
            + sc.description.split(": ", 1)[1]
            .replace("fuzzy ABS (fuzzy_mauer)", f"the PI slip controller ({pi['name']})")
            .replace("Paper: stops in 54 m.", "Paper: stops in 61 m."),
            follows="Mauer 1995, IEEE Trans. Fuzzy Systems 3(4), Fig. 16",
            controller=pi,
        )
    else:
        sc = scenarios.load(name)
    return sc.replace(**over) if over else sc


def run(name: str, **over: Mapping[str, Any]) -> dict[str, Any]:
    """Run a scenario (sections overridden by ``over``) and extract Mauer's figures of merit."""
    sc = _scenario(name, **over)
    result = Simulation(sc).run()
    if result.error:
        raise RuntimeError(f"{name}: {result.error}")
    return summarise(result)


def summarise(result: RunResult) -> dict[str, Any]:
    s = result.signals
    v = s["speed_mps"]
    slip = 1.0 - s["omega_radps"][:, 0] * s["radius_m"][:, 0] / np.maximum(v, 0.1)  # Mauer sec. II
    surf = s["surface"][:, 0]
    ice = surf == 1  # "patches" road: surface 0 is the base (dry), 1 the ice patch
    moving = v > 1.0
    t = s["t_s"]
    out: dict[str, Any] = {
        "stop_m": float(result.metrics["stopping_distance_m"]),
        "stop_s": float(result.metrics["stopping_time_s"]),
        "ice_slip_max": float(slip[ice & moving].max()) if np.any(ice & moving) else float("nan"),
        "dry_slip_max": float(slip[~ice & (v > 5.0)].max()),
        "ice_t0_s": float(t[ice][0]) if np.any(ice) else float("nan"),
        "ice_t1_s": float(t[ice][-1]) if np.any(ice) else float("nan"),
        "fz_min_n": float(s["fz_n"][moving, 0].min()),
        "fz_max_n": float(s["fz_n"][moving, 0].max()),
    }
    return out


def _row(
    case: str, quantity: str, ours: float, theirs: float | None, unit: str, note: str = ""
) -> Row:
    return {
        "case": case,
        "quantity": quantity,
        "ours": ours,
        "theirs": theirs,
        "unit": unit,
        "note": note,
    }


def core_rows() -> list[Row]:
    """The published comparisons: Figs. 12, 15, 16/17."""
    pi = pi_controller_name()
    a = run(SMOOTH)
    b_f = run(ROUGH_FUZZY)
    b_p = run(ROUGH_PI)
    b_m = run(ROUGH_PI, controller=MAUER_PI)
    c = run(NOISY)
    return [
        _row(
            "(b) rough, ice 14-26 m: fuzzy",
            "stopping distance",
            b_f["stop_m"],
            PAPER_FUZZY_STOP_M,
            "m",
            "Fig. 17",
        ),
        _row(
            f"(b) rough, ice 14-26 m: PI ({pi})",
            "stopping distance",
            b_p["stop_m"],
            PAPER_PI_STOP_M,
            "m",
            "Fig. 16",
        ),
        _row(
            "(b) rough: PI (mauer_pi)",
            "stopping distance",
            b_m["stop_m"],
            PAPER_PI_STOP_M,
            "m",
            "our PI, tuned on the smooth road",
        ),
        _row(
            f"(b) PI ({pi}) minus fuzzy",
            "stopping distance",
            b_p["stop_m"] - b_f["stop_m"],
            PAPER_PI_STOP_M - PAPER_FUZZY_STOP_M,
            "m",
            "> 0: fuzzy shorter",
        ),
        _row(
            "(b) rough: fuzzy",
            "max slip on ice",
            b_f["ice_slip_max"],
            PAPER_ICE_SLIP_MAX,
            "-",
            "Fig. 13",
        ),
        _row(f"(b) rough: PI ({pi})", "max slip on ice", b_p["ice_slip_max"], None, "-", "Fig. 16"),
        _row("(b) rough: PI (mauer_pi)", "max slip on ice", b_m["ice_slip_max"], None, "-", ""),
        _row(
            "(b) rough: fuzzy",
            "max slip on dry (v > 5 m/s)",
            b_f["dry_slip_max"],
            0.20,
            "-",
            "Mauer: 'slip variations to 15 and 20 %'",
        ),
        _row(
            "(a) smooth, ice 14-26 m: fuzzy",
            "max slip on ice",
            a["ice_slip_max"],
            PAPER_ICE_SLIP_MAX,
            "-",
            "Fig. 12",
        ),
        _row(
            "(a) smooth: fuzzy",
            "time on ice starts",
            a["ice_t0_s"],
            PAPER_ICE_T0_S,
            "s",
            "ice placed by distance",
        ),
        _row("(a) smooth: fuzzy", "time on ice ends", a["ice_t1_s"], PAPER_ICE_T1_S, "s", ""),
        _row("(a) smooth: fuzzy", "stopping distance", a["stop_m"], None, "m", "not published"),
        _row(
            "(c) rough + 2 % noise: fuzzy",
            "stopping distance",
            c["stop_m"],
            None,
            "m",
            f"Fig. 15 'virtually unaffected'; without noise {b_f['stop_m']:.2f} m",
        ),
        _row(
            "(c) rough + 2 % noise: fuzzy",
            "max slip on ice",
            c["ice_slip_max"],
            PAPER_ICE_SLIP_MAX,
            "-",
            "Fig. 15",
        ),
    ]


def sensitivity_rows() -> list[Row]:
    """Why ours differs: the same comparison with one plant assumption changed at a time."""
    rows: list[Row] = []
    ice_road = {
        "type": "patches",
        "base": "mauer_dry",
        "patches": [{"x0_m": 14.0, "x1_m": 26.0, "surface": "mauer_ice"}],
    }
    cases: list[tuple[str, dict[str, Any]]] = [
        ("servo 22 ms (electric_motor)", {"brakes": {"actuator": "electric_motor"}}),
        (
            "road ISO 8608 class B",
            {
                "road": {
                    "friction": ice_road,
                    "height": {"type": "iso8608", "road_class": "B", "seed": 1, "start_x_m": 2.0},
                }
            },
        ),
        (
            "road class C seed 2",
            {
                "road": {
                    "friction": ice_road,
                    "height": {"type": "iso8608", "road_class": "C", "seed": 2, "start_x_m": 2.0},
                }
            },
        ),
        (
            "dry peak mu 0.9, ice 0.225",
            {
                "surfaces": {
                    "mauer_dry": {
                        "model": "magic_formula",
                        "b": 22.6,
                        "c": 1.9,
                        "d": 0.9,
                        "e": 0.97,
                    },
                    "mauer_ice": {
                        "model": "magic_formula",
                        "b": 90.5,
                        "c": 1.9,
                        "d": 0.225,
                        "e": 0.97,
                    },
                }
            },
        ),
    ]
    for label, over in cases:
        f = run(ROUGH_FUZZY, **over)
        p = run(ROUGH_PI, **over)
        rows.append(
            _row(
                f"sens. {label}: fuzzy",
                "stopping distance",
                f["stop_m"],
                PAPER_FUZZY_STOP_M,
                "m",
                f"ice slip max {f['ice_slip_max']:.2f}",
            )
        )
        rows.append(
            _row(
                f"sens. {label}: PI",
                "stopping distance",
                p["stop_m"],
                PAPER_PI_STOP_M,
                "m",
                f"ice slip max {p['ice_slip_max']:.2f}",
            )
        )
    for seed in (2, 3):
        c = run(
            NOISY,
            controller={
                "name": "fuzzy_mauer",
                "params": {"noise_amplitude": 0.02, "noise_seed": seed},
            },
        )
        rows.append(
            _row(
                f"sens. noise seed {seed}: fuzzy",
                "stopping distance",
                c["stop_m"],
                None,
                "m",
                f"ice slip max {c['ice_slip_max']:.2f}",
            )
        )
    return rows


def pi_tuning_grid(
    kps: tuple[float, ...] = (500.0, 1000.0, 2000.0, 4000.0, 8000.0),
    tis: tuple[float, ...] = (0.01, 0.02, 0.05, 0.1, 0.2),
) -> list[tuple[float, float, float]]:
    """Stopping distance of ``mauer_pi`` on the smooth road of Fig. 12 for each (Kp, Ti): how its
    defaults were chosen (MauerPiParams docstring). Returns [(kp, ti, stop_m), ...]."""
    out = []
    for kp in kps:
        for ti in tis:
            r = run(SMOOTH, controller={"name": "mauer_pi", "params": {"kp_nm": kp, "ti_s": ti}})
            out.append((kp, ti, r["stop_m"]))
    return out


@reproduction("mauer1995", title="Mauer 1995: fuzzy ABS vs PI on Mauer's quarter car (Figs. 12-17)")
def reproduce() -> list[Row]:
    return core_rows() + sensitivity_rows()
