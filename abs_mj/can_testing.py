"""Helpers for CAN tests (abs-mj's and users'): a frame bench for nodes on their own, a run
helper that puts the CAN path into a :class:`abs_mj.sim.Simulation`, and the open-bus check.

Imported by tests only (it imports pytest).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import can
import pytest

from abs_mj.can_bridge import dbc
from abs_mj.can_bridge.bus import (
    close_bus,
    new_channel_name,
    open_bus,
    open_buses,
    open_virtual_channels,
)
from abs_mj.can_bridge.config import validate
from abs_mj.can_bridge.dbc import Codec
from abs_mj.can_bridge.nodes import is_release
from abs_mj.can_bridge.path import CanControlPath, make_control_path


@pytest.fixture(autouse=True)
def no_bus_left_open():
    """Every test must leave no bus open and no abs-mj virtual channel registered in python-can."""
    assert open_buses() == [], f"buses already open before the test: {open_buses()}"
    yield
    left = open_buses()
    channels = open_virtual_channels()
    assert left == [], f"buses left open: {left}"
    assert channels == [], f"virtual channels left registered: {channels}"


def scenario_wheels(scenario: Any) -> tuple[str, ...]:
    return dbc.WHEEL_KEYS if scenario.config["vehicle"]["model"] == "car" else ("fl",)


def build_path(
    scenario: Any,
    spec: Mapping[str, Any] | None = None,
    *,
    log_file: str | None = None,
    frame_listeners: Sequence[Any] = (),
    seed: int | None = None,
) -> CanControlPath:
    """The CAN path for a scenario, with its controllers built from the registry."""
    from abs_mj.build import controller_preset, make_controllers
    from abs_mj.tyre_force import TyreParams

    cfg = validate(
        scenario.config.get("can", {}) if spec is None else spec, where=f"{scenario.source}: can"
    )
    wheels = scenario_wheels(scenario)
    ctrls, coord = make_controllers(scenario.config, n_wheels=len(wheels))
    return make_control_path(
        config=cfg,
        controllers=ctrls,
        coordinator=coord,
        wheels=wheels,
        physics_dt_s=scenario.config["sim"]["physics_dt_s"],
        nominal_radius_m=TyreParams(**scenario.config["tyre"]).unloaded_radius_m,
        seed=scenario.config["sim"]["seed"] if seed is None else seed,
        log_file=log_file,
        frame_listeners=frame_listeners,
        preset=controller_preset(scenario.config),
        where=f"{scenario.source}: can",
    )


def run_can(
    scenario: Any, spec: Mapping[str, Any] | None = None, *, audit: bool = False, **kw: Any
) -> tuple[Any, CanControlPath]:
    """Run ``scenario`` with the CAN path; returns (result, path). ``audit``: record every node
    decision and every hydraulic-unit output (``path.hu.audit``, ``node.decisions``)."""
    from abs_mj.sim import Simulation

    path = build_path(scenario, spec, **kw)
    if audit:
        path.audit = True
    sim = Simulation(scenario, control_path=path, observers=[path])
    result = sim.run()
    return result, path


class Bench:
    """A test bench on its own virtual channel: plays the sensor node and the hydraulic unit
    towards a node under test, with genuine frames (own counters) or forged ones."""

    def __init__(self) -> None:
        self.channel = new_channel_name()
        self.config = {"interface": "virtual", "channel": self.channel, "preserve_timestamps": True}
        self.bus = open_bus(self.config, role="bench")
        self.codec = Codec()
        self._other: list[can.BusABC] = []

    def node_bus(self) -> can.BusABC:
        bus = open_bus(self.config, role="node-under-test")
        self._other.append(bus)
        return bus

    def close(self) -> None:
        for b in self._other + [self.bus]:
            close_bus(b)
        self._other = []

    def __enter__(self) -> Bench:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def send(
        self,
        name: str,
        signals: Mapping[str, float],
        t_s: float,
        *,
        repeat_counter: bool = False,
        checksum_offset: int = 0,
        length: int | None = None,
        drop: bool = False,
    ) -> bytes:
        """One genuine frame (or a faulty one: repeated counter, wrong checksum, wrong length, or
        ``drop``: lost on the way, its counter used)."""
        counter = self.codec.next_counter(name, repeat=repeat_counter)
        if drop:
            return b""
        data = self.codec.encode(name, signals, counter=counter, checksum_offset=checksum_offset)
        if length is not None:
            data = (data + bytes(8))[:length]
        self.send_raw(self.codec.frame_id(name), data, t_s)
        return data

    def send_raw(
        self, arbitration_id: int, data: bytes, t_s: float, *, extended: bool = False
    ) -> None:
        self.bus.send(
            can.Message(
                arbitration_id=arbitration_id,
                data=data,
                dlc=len(data),
                is_extended_id=extended,
                timestamp=t_s,
            )
        )

    def wheel_speeds(self, t_s: float, kmh: Mapping[str, float], **kw: Any) -> None:
        """Both wheel-speed frames; a wheel missing from ``kmh`` is sent as SNA."""
        for name, wheels in (
            (dbc.WHEEL_SPEEDS_FRONT, ("fl", "fr")),
            (dbc.WHEEL_SPEEDS_REAR, ("rl", "rr")),
        ):
            sig = {}
            for w in wheels:
                s = dbc.wheel_speed_signal(w)
                sig[s] = kmh[w] if w in kmh else self.codec.sna_value(name, s)
            self.send(name, sig, t_s, **kw)

    def dynamics(self, t_s: float, ax: float, **kw: Any) -> None:
        self.send(dbc.VEHICLE_DYNAMICS, {"ACCEL_X": ax, "ACCEL_Y": 0.0, "YAW_RATE": 0.0}, t_s, **kw)

    def pressure(self, t_s: float, wheel: str, bar: float, master_bar: float) -> None:
        self.send(
            dbc.pressure_message(wheel), {"WHEEL_PRESSURE": bar, "MASTER_PRESSURE": master_bar}, t_s
        )

    def read(self) -> list[can.Message]:
        out = []
        while True:
            msg = self.bus.recv(timeout=0.0)
            if msg is None:
                return out
            out.append(msg)


def assert_never_released_for_missing_data(
    decisions: Sequence[tuple[float, bool, bool, Any]],
) -> None:
    """The safety invariant of a controller node (see :mod:`can_bridge.nodes`): at an instant
    where it did not step its controller on fresh data, or after it fell back, it never sends
    DECREASE; after the fallback it sends DRIVER (None) only."""
    for t, fresh, fallback, cmd in decisions:
        if fallback:
            assert cmd is None, (t, cmd)
        if not fresh or fallback:
            assert not is_release(cmd), (t, fresh, fallback, cmd)


def assert_path_safe(path: CanControlPath) -> None:
    """The safety invariants of a whole run recorded with ``audit``: every node's (above), and at
    the hydraulic unit, at every physics step:

    (a) a wheel that fell back gets None (driver pressure straight through), or with
        ``fallback_scope = "axle"`` a rear wheel the axle's select-low command (on the partner's
        or the same side's front wheel's valid data);
    (b) a command the unit holds because no new frame came (state "stale") or that the node
        repeated on stale data ("held_by_node") is never DECREASE;
    (c) without a coordinator, a DECREASE is applied only where that wheel's controller asked for
        it on fresh data; with a coordinator, a DECREASE that no fresh command asked for (rule_based's
        yaw-moment limiter dumps the high-mu front wheel on a measured pressure difference) must
        come from pressure readings no older than the node's pressure timeout -- never from data
        that went missing.
    """
    for node in path.nodes:
        assert_never_released_for_missing_data(node.decisions)
    assert path.hu is not None and path.hu.audit is not None, "run with audit=True"
    timeout = path.config.controller.pressure_timeout_s
    axle = path.hu._axle_partner()
    for t, state, eff, out, fallback, input_age, _source in path.hu.audit:
        for i, fb in enumerate(fallback):
            if fb:
                # (scope "axle": a rear wheel may follow the axle's select-low command)
                assert out[i] is None or i in axle, (t, i, out)
        for i, c in enumerate(eff):
            if state[i] != "fresh":
                assert not is_release(c), (t, i, state, eff)
        for i, c in enumerate(out):
            if fallback[i] and i in axle:
                continue  # the axle's command: checked by the unit's own rule
            if is_release(c) and not (state[i] == "fresh" and is_release(eff[i])):
                asked = any(state[j] == "fresh" and is_release(eff[j]) for j in range(len(eff)))
                assert path.hu.coordinator is not None and (asked or input_age <= timeout), (
                    t,
                    i,
                    state,
                    eff,
                    out,
                )
