"""BrakeSystem: master cylinder + proportioning + one wheel brake per wheel, stepped at dt_s.

The pure Python reference. ``make_brake_system`` (abs_mj.brakes.native) returns its native twin
where that applies.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

from abs_mj.brakes.hydraulics import HydraulicModulator, Pedal
from abs_mj.brakes.params import (
    BrakeParams,
    check_dt,
    dead_time_steps,
    front_flags,
    wheel_torque_gains,
)
from abs_mj.brakes.wheels import HydraulicWheel, WheelBrake, make_wheel
from abs_mj.errors import ParameterError
from abs_mj.interfaces import Command, PressureDemand, ValveMode, encode_command


class View(Sequence):
    """Read-only view of a per-wheel list or array (no copy)."""

    __slots__ = ("_d",)

    def __init__(self, data) -> None:
        self._d = data

    def __getitem__(self, i):  # type: ignore[override]
        return self._d[i]

    def __len__(self) -> int:
        return len(self._d)

    def __iter__(self) -> Iterator:
        return iter(self._d)

    def __repr__(self) -> str:
        return repr(list(self))

    def __eq__(self, other: object) -> bool:
        return list(self) == list(other) if isinstance(other, Sequence) else NotImplemented


class BrakeSystem:
    """Master cylinder + proportioning + per-wheel actuator (+ optional regen), stepped at dt_s [s].

    step(dt_s=..., pedal=..., commands=[...], wheel_speed_rad_s=None): pedal is a fraction in
    [0, 1] or a PressureDemand for the master cylinder; commands has one entry per wheel (None,
    PressureDemand, TorqueDemand, ValveCommand or ValveMode). wheel_speed_rad_s [rad/s] (optional,
    per wheel) only matters for the electric motor's back-emf.

    Outputs (read-only per-wheel sequences): pressure_pa [Pa], torque_nm [N m] (>= 0, the plant
    applies the sign), valve_mode, hydraulic_torque_nm, regen_torque_nm; floats master_pressure_pa,
    front_pressure_pa, rear_pressure_pa [Pa]; torque_gain_nm_per_pa [N m/Pa] per wheel.

    Wheel order of 4 wheels: front left, front right, rear left, rear right; a 1-wheel system
    (quarter car) uses the front-axle parameters and the unproportioned master pressure. What
    each actuator does with each command: abs_mj.brakes.wheels.
    """

    def __init__(
        self, params: BrakeParams | None = None, *, n_wheels: int = 4, dt_s: float
    ) -> None:
        self.params = BrakeParams() if params is None else params
        if not isinstance(self.params, BrakeParams):
            raise ParameterError(f"BrakeSystem.params: must be a BrakeParams, got {self.params!r}")
        if n_wheels not in (1, 4):
            raise ParameterError(f"BrakeSystem.n_wheels: must be 1 or 4, got {n_wheels!r}")
        self.n_wheels = n_wheels
        self.dt_s = check_dt("BrakeSystem", dt_s)
        p = self.params
        self.delay_steps = dead_time_steps(dead_time_s=p.dead_time_s, dt_s=self.dt_s)
        self._pedal = Pedal(params=p.pedal, dt_s=self.dt_s)
        self._is_front = front_flags(n_wheels)
        self.torque_gain_nm_per_pa: tuple[float, ...] = wheel_torque_gains(p, n_wheels=n_wheels)
        self._wheels: list[WheelBrake] = [
            make_wheel(p, front=f, dt_s=self.dt_s) for f in self._is_front
        ]
        self._uses_speed = any(w.uses_wheel_speed for w in self._wheels)
        self._mod_list: list[HydraulicModulator] = [
            w.modulator for w in self._wheels if isinstance(w, HydraulicWheel)
        ]
        self._pressure = [0.0] * n_wheels
        self._torque = [0.0] * n_wheels
        self._hyd = [0.0] * n_wheels
        self._reg = [0.0] * n_wheels
        self._mode = [ValveMode.INCREASE] * n_wheels
        self.pressure_pa: Sequence[float] = View(self._pressure)
        self.torque_nm: Sequence[float] = View(self._torque)
        self.hydraulic_torque_nm: Sequence[float] = View(self._hyd)
        self.regen_torque_nm: Sequence[float] = View(self._reg)
        self.valve_mode: Sequence[ValveMode] = View(self._mode)
        BrakeSystem.reset(self)  # a subclass resets its own state once it has set it up

    @property
    def is_native(self) -> bool:
        """True when step() runs the native (C) hydraulics, False for the Python reference."""
        return False

    def quiet_args(self, pedal: float | PressureDemand) -> tuple[int, float] | None:
        """(address of the C state, master-pressure target) for ``NativePlant.quiet_steps``; None
        on the Python path."""
        return None

    def pressure_row_pa(self) -> Sequence[float]:
        """The wheel-cylinder pressures [Pa] as an array to copy from (do not keep it)."""
        return self._pressure

    def torque_row_nm(self) -> Sequence[float]:
        """The brake torques [N m] as an array to copy from (see :meth:`pressure_row_pa`)."""
        return self._torque

    @property
    def master_cylinder(self) -> Pedal:
        return self._pedal

    @property
    def _mods(self) -> list[HydraulicModulator]:
        """The wheels' HydraulicModulators (empty for the torque actuators)."""
        return self._mod_list

    @property
    def master_pressure_pa(self) -> float:
        return self._pedal.master_pressure_pa

    @property
    def front_pressure_pa(self) -> float:
        return self._pedal.front_pressure_pa

    @property
    def rear_pressure_pa(self) -> float:
        return self._pedal.rear_pressure_pa

    def reset(self) -> None:
        self._pedal.reset()
        for w, wheel in enumerate(self._wheels):
            wheel.reset()
            self._pressure[w] = wheel.pressure_pa
            self._torque[w] = wheel.torque_nm
            self._hyd[w] = wheel.hydraulic_torque_nm
            self._reg[w] = wheel.regen_torque_nm
            self._mode[w] = wheel.valve_mode

    def _check_step(self, dt_s: float, commands: Sequence[Command]) -> None:
        if dt_s != self.dt_s and abs(dt_s - self.dt_s) > 1e-9 * self.dt_s:
            raise ParameterError(
                f"BrakeSystem.step dt_s: must equal the constructor's dt_s={self.dt_s!r}, "
                f"got {dt_s!r}"
            )
        n = self.n_wheels
        if len(commands) != n:
            raise ParameterError(
                f"BrakeSystem.step commands: must have {n} entries (one per wheel), "
                f"got {len(commands)}"
            )

    def step(
        self,
        *,
        dt_s: float,
        pedal: float | PressureDemand,
        commands: Sequence[Command],
        wheel_speed_rad_s: Sequence[float] | None = None,
    ) -> None:
        self._check_step(dt_s, commands)
        ped = self._pedal
        ped.step(demand=pedal)
        pf = ped.front_pressure_pa
        pr = ped.rear_pressure_pa
        speeds = wheel_speed_rad_s if self._uses_speed else None
        is_front = self._is_front
        pressure = self._pressure
        torque = self._torque
        hyd = self._hyd
        reg = self._reg
        modes = self._mode
        for w, wheel in enumerate(self._wheels):
            kind, value = encode_command(commands[w])  # raises after the wheels before w stepped
            wheel.step(kind, value, pf if is_front[w] else pr, 0.0 if speeds is None else speeds[w])
            pressure[w] = wheel.pressure_pa
            torque[w] = wheel.torque_nm
            hyd[w] = wheel.hydraulic_torque_nm
            reg[w] = wheel.regen_torque_nm
            modes[w] = wheel.valve_mode
