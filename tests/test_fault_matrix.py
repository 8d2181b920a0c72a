"""The fault matrix: every bus and sensor fault on a split-mu and a dry 100 km/h stop over CAN.

Each case is a ``[can.faults]`` section on ``split_mu_100_can`` or on ``stop_100_dry_asphalt_abs``
with ``can = {enabled = true}`` (the default ``[can]`` otherwise: ``fallback_scope = "axle"``).
For every run:

* the car stops (speed < 0.5 m/s before the run's max time);
* a single-point fault (one sensor, one wheel's frames, one kind of corruption) stops within
  1.15 x the healthy CAN stop;
* no wheel is kept below the driver's pressure for want of data for longer than the detection
  window: at every update of the hydraulic unit (``path.hu.audit``) a command that does not let
  the driver's pressure in (anything but None, INCREASE or a demand at the master pressure) on a
  wheel whose own command is not fresh lasts at most the window (the stale-hold limit, or the
  wheel-speed timeout for a node repeating its command, plus a few control periods); ABS on valid
  data -- a fresh command, the coordinator on measured or estimated pressures, a failed rear wheel
  following its partner (scope "axle") -- may hold or dump as long as it needs;
* the safety invariants of :func:`abs_mj.can_testing.assert_path_safe`;
* lamp and fault codes: the lamp is on exactly when a fault was detected, and the codes named are
  those of the fault injected.

The default tier runs a representative subset (~1 min on one core); ``-m slow`` runs the whole
grid (2 scenarios x every fault).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from abs_mj import scenarios
from abs_mj.can_bridge import dbc
from abs_mj.can_bridge.nodes import is_increase
from abs_mj.can_testing import assert_path_safe, no_bus_left_open, run_can  # noqa: F401
from abs_mj.interfaces import PressureDemand

SPLIT = "split_mu_100_can"
DRY = "stop_100_dry_asphalt_abs"
T0 = 1.0  # fault onset [s]: the ABS is cycling on every wheel
CMD = [dbc.command_message(w) for w in dbc.WHEEL_KEYS]
PRESSURE = [dbc.pressure_message(w) for w in dbc.WHEEL_KEYS]
ANY = None  # lamp: either (random faults that may or may not last long enough to be detected)

WS_CODES = {"WHEEL_SPEED_TIMEOUT", "WHEEL_SPEED_COUNTER", "WHEEL_SPEED_CHECKSUM"}
RANDOM_CODES = WS_CODES | {
    "PRESSURE_TIMEOUT",
    "COMMAND_TIMEOUT",
    "BUS_SILENCE",
    "REFERENCE_SPEED",
    "PARTNER_FALLBACK",
    "WHEEL_SPEED_LENGTH",
}


@dataclass(frozen=True)
class Case:
    name: str
    faults: dict
    codes: dict = field(default_factory=dict)
    """wheel -> the fault codes allowed there (the HU's report); wheels not named: NONE."""
    single: bool = True
    """A single-point fault: within 1.15 x the healthy stop."""
    lamp: bool | None = True
    others: frozenset = frozenset()
    """Codes allowed on the wheels not named in ``codes`` (besides NONE)."""


def _wheels(codes, wheels=dbc.WHEEL_KEYS):
    return {w: frozenset(codes) for w in wheels}


CASES: list[Case] = [Case("healthy", {}, lamp=False)]
for w in dbc.WHEEL_KEYS:
    CASES.append(
        Case(
            f"stuck_{w}",
            {"sensor": {w: {"mode": "stuck", "start_s": T0}}},
            {w: {"WHEEL_SPEED_STUCK"}},
        )
    )
    CASES.append(
        Case(
            f"dead_{w}", {"sensor": {w: {"mode": "dead", "start_s": T0}}}, {w: {"WHEEL_SPEED_SNA"}}
        )
    )
CASES += [
    Case(
        "ws_front_lost",
        {"messages": [dbc.WHEEL_SPEEDS_FRONT], "drop_rate": 1.0, "start_s": T0},
        _wheels({"WHEEL_SPEED_TIMEOUT", "WHEEL_SPEED_COUNTER"}, ("fl", "fr")),
        single=False,  # two wheels' data (one frame carries an axle)
    ),
    Case(
        "ws_rear_lost",
        {"messages": [dbc.WHEEL_SPEEDS_REAR], "drop_rate": 1.0, "start_s": T0},
        _wheels({"WHEEL_SPEED_TIMEOUT", "WHEEL_SPEED_COUNTER"}, ("rl", "rr")),
        single=False,
    ),
    Case(
        "pressure_all_lost",
        {"messages": PRESSURE, "drop_rate": 1.0, "start_s": 0.3},
        _wheels({"PRESSURE_TIMEOUT"}),
        single=False,
    ),
    Case(
        "pressure_fl_lost",
        {"messages": [PRESSURE[0]], "drop_rate": 1.0, "start_s": 0.3},
        {"fl": {"PRESSURE_TIMEOUT"}},
    ),
    Case(
        "pressure_fr_lost",
        {"messages": [PRESSURE[1]], "drop_rate": 1.0, "start_s": 0.3},
        {"fr": {"PRESSURE_TIMEOUT"}},
    ),
    Case(
        "command_fl_lost",
        {"messages": [CMD[0]], "drop_rate": 1.0, "start_s": T0},
        {"fl": {"COMMAND_TIMEOUT"}},
    ),
    Case(
        "command_rr_lost",
        {"messages": [CMD[3]], "drop_rate": 1.0, "start_s": T0},
        {"rr": {"COMMAND_TIMEOUT"}},
    ),
    Case(
        "drop_10", {"drop_rate": 0.1, "start_s": T0}, {}, lamp=ANY, others=frozenset(RANDOM_CODES)
    ),
    Case(
        "drop_50",
        {"drop_rate": 0.5, "start_s": T0},
        {},
        single=False,
        lamp=ANY,
        others=frozenset(RANDOM_CODES),
    ),
    Case(
        "drop_100",
        {"drop_rate": 1.0, "start_s": T0},
        _wheels({"BUS_SILENCE", "COMMAND_TIMEOUT"}),
        single=False,
    ),
    Case(
        "crc_front",
        {"messages": [dbc.WHEEL_SPEEDS_FRONT], "checksum_error_rate": 1.0, "start_s": T0},
        _wheels({"WHEEL_SPEED_CHECKSUM"}, ("fl", "fr")),
        single=False,
    ),
    Case(
        "crc_10",
        {"checksum_error_rate": 0.1, "start_s": T0},
        {},
        lamp=ANY,
        others=frozenset(RANDOM_CODES),
    ),
    Case(
        "counter_repeat_rear",
        {"messages": [dbc.WHEEL_SPEEDS_REAR], "counter_repeat_rate": 1.0, "start_s": T0},
        _wheels({"WHEEL_SPEED_COUNTER"}, ("rl", "rr")),
        single=False,
    ),
    Case(
        "counter_repeat_10",
        {"counter_repeat_rate": 0.1, "start_s": T0},
        {},
        lamp=ANY,
        others=frozenset(RANDOM_CODES),
    ),
    Case("clock_back_20ms", {"clock_steps": [[T0, -0.02]]}, {}, lamp=False),
    Case("clock_back_500ms", {"clock_steps": [[T0, -0.5]]}, {}, lamp=False),
    Case("clock_forward_20ms", {"clock_steps": [[T0, 0.02]]}, {}, lamp=False),
    Case(
        "clock_forward_500ms",
        {"clock_steps": [[T0, 0.5]]},
        _wheels({"BUS_SILENCE", "COMMAND_TIMEOUT", "WHEEL_SPEED_TIMEOUT"}),
        single=False,  # every node sees every frame as 0.5 s old: conventional braking
    ),
]
for onset in (0.1, 0.3, 1.0, 2.0):
    CASES.append(
        Case(
            f"silence_{onset:g}s",
            {"silence": [[onset, 1e6]]},
            _wheels({"BUS_SILENCE", "COMMAND_TIMEOUT"}),
            single=False,
        )
    )

BY_NAME = {c.name: c for c in CASES}
QUICK = {
    SPLIT: ["healthy", "stuck_rl", "pressure_all_lost", "command_fl_lost", "silence_1s"],
    DRY: ["dead_fr", "pressure_fl_lost", "clock_back_500ms"],
}


MAX_TIME_S = 30.0
"""Conventional braking of all four wheels from 100 km/h on split mu (a bus silent from before
the ABS's first cycle) locks them and spins the car; the plant's spinning car slides for ~22 s."""


def scenario(name: str):
    sc = scenarios.load(name).replace(sim={"max_time_s": MAX_TIME_S})
    return sc.replace(can={"enabled": True}) if name == DRY else sc


_HEALTHY: dict[str, float] = {}


def healthy_distance(name: str) -> float:
    if name not in _HEALTHY:
        r, _ = run_can(scenario(name), {"enabled": True})
        _HEALTHY[name] = r.metrics["stopping_distance_m"]
    return _HEALTHY[name]


def lets_driver_in(cmd, master_pa: float) -> bool:
    """A command under which the wheel's pressure rises to the driver's (None, INCREASE, a demand
    at least the master pressure)."""
    if cmd is None or is_increase(cmd):
        return True
    return isinstance(cmd, PressureDemand) and cmd.pressure_pa >= master_pa


def missing_data_holds(path) -> dict[str, float]:
    """Per wheel: the longest time [s] its applied command kept the driver's pressure out while
    the wheel had no fresh command of its own (and was not following its partner, scope axle)."""
    hu = path.hu
    axle = hu._axle_partner()
    master = max(hu.view.master_pa.values()) or 150e5
    longest = dict.fromkeys(hu.wheels, 0.0)
    since: dict[str, float | None] = dict.fromkeys(hu.wheels, None)
    for t, state, _eff, out, fallback, _age, _src in hu.audit:
        for i, w in enumerate(hu.wheels):
            partner = fallback[i] and axle.get(i) is not None and out[i] == out[axle[i]]
            bad = state[i] != "fresh" and not partner and not lets_driver_in(out[i], master)
            if bad:
                if since[w] is None:
                    since[w] = t
                longest[w] = max(longest[w], t - since[w])
            else:
                since[w] = None
    return longest


def window_s(path) -> float:
    """The detection window: the longest a wheel may be held on missing data, plus 4 control
    periods of the unit (frame in flight, stale test, combine instant)."""
    cfg = path.config
    hold = min(cfg.hydraulic_unit.stale_hold_max_s, cfg.hydraulic_unit.command_timeout_s)
    return max(hold, cfg.controller.wheel_speed_timeout_s) + 4 * 0.005


def check(name: str, case: Case) -> dict:
    """Run one case and assert everything the module docstring lists; returns the figures."""
    sc = scenario(name)
    result, path = run_can(sc, {"enabled": True, "faults": case.faults}, audit=True)
    assert result.error is None, result.error
    m, rep = result.metrics, result.metrics["can"]
    speed = np.asarray(result.signals["speed_mps"])
    t = np.asarray(result.signals["t_s"])
    figures = {
        "distance_m": m["stopping_distance_m"],
        "stopped": bool(m["stopped"]),
        "lamp": rep["warning_lamp"],
        "codes": rep["faults_detected"]["hu"]["fault_codes"],
    }
    assert m["stopped"] and speed[-1] < 0.5 and t[-1] < sc.config["sim"]["max_time_s"], figures
    if case.single:
        base = healthy_distance(name)
        figures["ratio"] = m["stopping_distance_m"] / base
        assert m["stopping_distance_m"] <= 1.15 * base, figures
    assert_path_safe(path)
    holds = missing_data_holds(path)
    figures["longest_hold_s"] = max(holds.values())
    assert max(holds.values()) <= window_s(path) + 1e-9, (holds, figures)
    codes = figures["codes"]
    for w, code in codes.items():
        allowed = case.codes.get(w, case.others) | {"NONE"}
        assert code in allowed, (w, code, figures)
    for w, expected in case.codes.items():
        assert codes[w] in expected, (w, codes[w], figures)
    detected = any(c != "NONE" for c in codes.values())
    if case.lamp is not None:
        assert rep["warning_lamp"] is case.lamp, figures
    # the lamp names a fault, and every fault detected lights it
    assert rep["warning_lamp"] is detected, figures
    return figures


@pytest.mark.parametrize(
    "name, case",
    [pytest.param(n, BY_NAME[c], id=f"{n}:{c}") for n, cs in QUICK.items() for c in cs],
)
def test_fault_matrix_quick(name, case):
    check(name, case)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, case", [pytest.param(n, c, id=f"{n}:{c.name}") for n in (SPLIT, DRY) for c in CASES]
)
def test_fault_matrix_full(name, case):
    check(name, case)
