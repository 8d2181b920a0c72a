"""The brake path under faults: the figures of can_bridge/README.md's fault reactions. A script.

    python benchmarks/faults.py [--case NAME ...]

Cases (rule_based ABS on four CAN controller nodes):

* ``pressure_all``: every BRAKE_PRESSURE_* frame lost from 0.3 s (split mu): distance, stopped,
  speed at the end, longest time every wheel is below 1 bar while braking;
* ``pressure_front_split`` / ``pressure_front_dry``: one front wheel's pressure frames lost from
  0.3 s (fl, then fr), on split mu and on a dry 100 km/h stop, against the healthy CAN stop;
* ``stale_demand``: the hydraulic unit alone (command_timeout_s = 2 s, the longest allowed), one
  PressureDemand of 0 bar then no command frame, master 150 bar: how long the wheel's command
  stays below the driver's;
* ``stuck_rl``: rl's wheel-speed sensor stuck from 1.0 s (fallback_scope "axle", the default, and
  "wheel"): distance, the longest time below 1 bar of each wheel after the fault, peak yaw.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

BAR = 1.0e5
DRY = "stop_100_dry_asphalt_abs"
SPLIT = "split_mu_100_can"
PRESSURE = ["BRAKE_PRESSURE_FL", "BRAKE_PRESSURE_FR", "BRAKE_PRESSURE_RL", "BRAKE_PRESSURE_RR"]


def scenario(name: str):
    from abs_mj import scenarios

    sc = scenarios.load(name)
    if name == DRY:
        sc = sc.replace(can={"enabled": True})
    return sc


def run(name: str, can: dict | None = None):
    """(result, path) of a CAN run of ``name`` with ``can`` as its [can] section."""
    from abs_mj.can_testing import run_can

    sc = scenario(name)
    spec = {"enabled": True, **(can or {})}
    return run_can(sc, spec)


def longest_below(t: np.ndarray, mask: np.ndarray) -> float:
    """The longest run of True in ``mask`` [s] (samples at times ``t``)."""
    best, start = 0.0, None
    for k, m in enumerate(mask):
        if m and start is None:
            start = t[k]
        elif not m and start is not None:
            best, start = max(best, t[k] - start), None
    if start is not None:
        best = max(best, t[-1] - start)
    return float(best)


def summary(result, *, after_s: float = 0.6, wheels=(0, 1, 2, 3)) -> dict:
    """Figures of one run; "below 1 bar" counts from ``after_s`` (past the pedal ramp of the
    0.2 s brake onset) while the car moves."""
    s, m = result.signals, result.metrics
    t = np.asarray(s["t_s"])
    p = np.asarray(s["pressure_pa"])
    braking = (t >= after_s) & (np.asarray(s["speed_mps"]) > 0.5)
    below = {i: longest_below(t, braking & (p[:, i] < BAR)) for i in wheels}
    all_below = longest_below(t, braking & np.all(p < BAR, axis=1))
    can = m.get("can", {})
    return {
        "distance_m": m["stopping_distance_m"],
        "stopped": bool(m["stopped"]),
        "end_speed_mps": float(np.asarray(s["speed_mps"])[-1]),
        "below_1bar_s": below,
        "all_below_1bar_s": all_below,
        "yaw_max_deg": float(np.degrees(np.max(np.abs(np.asarray(s["yaw_rad"]))))),
        "lamp": can.get("warning_lamp"),
        "fault_codes": can.get("faults_detected", {}).get("hu", {}).get("fault_codes"),
    }


def show(label: str, d: dict, base: dict | None = None) -> None:
    rel = f" ({d['distance_m'] / base['distance_m']:.3f} x healthy)" if base else ""
    below = ", ".join(f"{k}: {v:.2f}" for k, v in d["below_1bar_s"].items())
    print(
        f"{label}: {d['distance_m']:.2f} m{rel}, stopped {d['stopped']}, end speed "
        f"{d['end_speed_mps']:.2f} m/s, longest below 1 bar [s] {below}, all four "
        f"{d['all_below_1bar_s']:.2f} s, peak yaw {d['yaw_max_deg']:.1f} deg, lamp {d['lamp']}, "
        f"codes {d['fault_codes']}"
    )


def case_pressure_all() -> None:
    base = summary(run(SPLIT)[0])
    lost = {"faults": {"messages": PRESSURE, "drop_rate": 1.0, "start_s": 0.3}}
    show("split mu, healthy CAN", base)
    show("split mu, every BRAKE_PRESSURE frame lost from 0.3 s", summary(run(SPLIT, lost)[0]), base)


def _front_lost(name: str) -> None:
    base = summary(run(name)[0])
    show(f"{name}, healthy CAN", base)
    for w in ("fl", "fr"):
        lost = {"faults": {"messages": [f"BRAKE_PRESSURE_{w.upper()}"], "drop_rate": 1.0}}
        lost["faults"]["start_s"] = 0.3
        d = summary(run(name, lost)[0])
        show(f"{name}, {w}'s BRAKE_PRESSURE frames lost from 0.3 s", d, base)


def case_pressure_front_split() -> None:
    _front_lost(SPLIT)


def case_pressure_front_dry() -> None:
    _front_lost(DRY)


def case_stale_demand() -> None:
    from abs_mj.can_bridge import dbc
    from abs_mj.can_bridge.config import validate
    from abs_mj.can_bridge.dbc import Codec
    from abs_mj.can_bridge.nodes import HydraulicUnitNode, Port
    from abs_mj.interfaces import PressureDemand

    cfg = validate({"hydraulic_unit": {"command_timeout_s": 2.0}})
    codec = Codec()
    hu = HydraulicUnitNode(
        bus=None,
        wheels=dbc.WHEEL_KEYS,
        port=Port(codec, bus=None, wire=_NoWire()),
        settings=cfg.hydraulic_unit,
        view_settings=cfg.controller,
        command_stale_s=[0.0075] * 4,
        coordinator=None,
        fallback_scope="wheel",
        nominal_radius_m=0.316,
    )
    src = Codec()

    def feed(name: str, sig: dict, t: float) -> None:
        hu.view.feed(src.frame_id(name), src.encode(name, sig, counter=src.next_counter(name)), t)

    cmd = {
        "CMD_KIND": dbc.KIND_PRESSURE,
        "VALVE_MODE": 0,
        "ACTIVE": 1,
        "FALLBACK": 0,
        "FRESH": 1,
        "PRESSURE_DEMAND": 0.0,
        "TORQUE_DEMAND": 0.0,
        "FAULT_CODE": 0,
        "SRC_COUNTER": 0,
    }
    dt, below, t = 0.001, 0.0, 0.0
    for w in dbc.WHEEL_KEYS:
        feed(dbc.command_message(w), cmd, 0.0)
    while t < 2.5:
        for w in dbc.WHEEL_KEYS:
            sig = {"WHEEL_PRESSURE": 150.0, "MASTER_PRESSURE": 150.0}
            feed(dbc.pressure_message(w), sig, t)
        hu.update(t, combine_due=True)
        c = hu.applied[0]
        low = c is not None and not (isinstance(c, PressureDemand) and c.pressure_pa >= 150 * BAR)
        low = low and getattr(c, "mode", None) != 1  # INCREASE lets the driver's pressure in
        below += dt if low else 0.0
        t += dt
    print(
        f"stale PressureDemand 0 bar against 150 bar (command_timeout_s 2 s): the unit's command "
        f"is below the driver's for {below:.3f} s; applied at the end {hu.applied[0]!r}, lamp "
        f"{hu.warning_lamp}, code {hu.report()['fault_codes']['fl']}"
    )


class _NoWire:
    def schedule(self, *a, **k) -> None:
        pass


def case_stuck_rl() -> None:
    base = summary(run(SPLIT)[0], after_s=1.0)
    show("split mu, healthy CAN", base)
    stuck = {"sensor": {"rl": {"mode": "stuck", "start_s": 1.0}}}
    from abs_mj.errors import ScenarioError

    for scope in ("axle", "wheel"):
        spec = {"fallback_scope": scope, "faults": stuck}
        try:
            d = summary(run(SPLIT, spec)[0], after_s=1.0)
        except ScenarioError as exc:  # (a checkout from before the scope existed)
            print(f"fallback_scope {scope}: {exc}")
            continue
        show(f"split mu, rl sensor stuck from 1.0 s, fallback_scope {scope}", d, base)


CASES = {
    "pressure_all": case_pressure_all,
    "pressure_front_split": case_pressure_front_split,
    "pressure_front_dry": case_pressure_front_dry,
    "stale_demand": case_stale_demand,
    "stuck_rl": case_stuck_rl,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", action="append", choices=sorted(CASES))
    args = ap.parse_args(argv)
    for name in args.case or list(CASES):
        CASES[name]()
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
