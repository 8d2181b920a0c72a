"""One wheel's brake as BrakeSystem steps it: the actuator of ``BrakeParams.actuator`` behind one
step interface, built once per wheel by :func:`make_wheel`.

``step(kind, value, inlet_pa, wheel_speed_rad_s)`` takes the command as encoded by
``abs_mj.interfaces.encode_command`` (already sent; the actuators apply the dead time) and the
axle inlet pressure [Pa]; afterwards the attributes pressure_pa [Pa], torque_nm [N m] (>= 0),
hydraulic_torque_nm, regen_torque_nm [N m] and valve_mode hold the wheel's outputs.
"""

from __future__ import annotations

from abs_mj.brakes.actuators import (
    ElectricMotorBrake,
    QuantisedTorqueActuator,
    RegenerativeBrake,
)
from abs_mj.brakes.hydraulics import HydraulicModulator
from abs_mj.brakes.params import BrakeParams
from abs_mj.interfaces import KIND_DRIVER, KIND_PRESSURE, KIND_TORQUE, KIND_VALVE, ValveMode

_MODE_OF = (ValveMode.DECREASE, ValveMode.HOLD, ValveMode.INCREASE)  # index: mode + 1


class WheelBrake:
    """The step interface every wheel actuator has (see the module docstring)."""

    __slots__ = ()
    uses_wheel_speed = False
    """True if ``step`` needs the wheel speed (the motor's back-emf); else it gets 0.0."""

    pressure_pa: float
    torque_nm: float
    hydraulic_torque_nm: float
    regen_torque_nm: float
    valve_mode: ValveMode

    def reset(self) -> None:
        raise NotImplementedError

    def step(self, kind: int, value: float, inlet_pa: float, wheel_speed_rad_s: float) -> None:
        raise NotImplementedError


class HydraulicWheel(WheelBrake):
    """A HydraulicModulator (Li eq. 16-18): its pressure, torque and valve mode are the wheel's."""

    __slots__ = (
        "modulator",
        "pressure_pa",
        "torque_nm",
        "hydraulic_torque_nm",
        "regen_torque_nm",
        "valve_mode",
    )

    def __init__(self, modulator: HydraulicModulator) -> None:
        self.modulator = modulator

    def reset(self) -> None:
        m = self.modulator
        m.reset()
        self.pressure_pa = m.pressure_pa
        self.torque_nm = m.torque_nm
        self.hydraulic_torque_nm = self.torque_nm
        self.regen_torque_nm = 0.0
        self.valve_mode = ValveMode.INCREASE

    def step(self, kind: int, value: float, inlet_pa: float, wheel_speed_rad_s: float) -> None:
        m = self.modulator
        m._step_encoded(kind, value, inlet_pa)
        th = m.torque_nm
        tr = 0.0
        self.pressure_pa = m.pressure_pa
        self.hydraulic_torque_nm = th
        self.regen_torque_nm = tr
        self.torque_nm = th + tr  # Li eq. (20) without regen
        self.valve_mode = m.valve_mode


class RegenHydraulicWheel(HydraulicWheel):
    """A HydraulicModulator blended with a RegenerativeBrake by Li's allocator (sec. 3.3), applied
    to the command as sent: a TorqueDemand T (or a PressureDemand, as T = gain p*) goes to regen
    alone when T <= T_rmax, else the hydraulics track T and regen fills T - T_hb (clipped to
    [0, T_rmax]); None and valve commands are hydraulic only (regen reference 0)."""

    __slots__ = ("regen", "_gain", "_regen_max")

    def __init__(self, modulator: HydraulicModulator, regen: RegenerativeBrake) -> None:
        super().__init__(modulator)
        self.regen = regen
        self._gain = modulator.torque_gain_nm_per_pa
        self._regen_max = regen.params.max_torque_nm

    def reset(self) -> None:
        super().reset()
        self.regen.reset()

    def step(self, kind: int, value: float, inlet_pa: float, wheel_speed_rad_s: float) -> None:
        m = self.modulator
        r = self.regen
        ref = 0.0
        if kind == KIND_PRESSURE or kind == KIND_TORQUE:
            total = value if kind == KIND_TORQUE else value * self._gain
            if total <= self._regen_max:  # Li sec. 3.3: regen alone
                ref = total
                kind = KIND_PRESSURE
                value = 0.0
            else:  # Li sec. 3.3: hydraulics track T, regen fills T - T_hb
                ref = total - m.torque_nm
                kind = KIND_TORQUE
                value = total
        m._step_encoded(kind, value, inlet_pa)
        r.step(torque_nm=ref)
        th = m.torque_nm
        tr = r.torque_nm
        self.pressure_pa = m.pressure_pa
        self.hydraulic_torque_nm = th
        self.regen_torque_nm = tr
        self.torque_nm = th + tr  # Li eq. (20): T_b = T_rb + T_hb
        self.valve_mode = m.valve_mode


class TorqueWheel(WheelBrake):
    """A torque actuator (brake-by-wire): the command becomes a torque demand as sent (None ->
    gain * axle inlet pressure, i.e. the driver's torque; PressureDemand -> gain p*; ValveCommand
    INCREASE -> the driver's torque, DECREASE -> 0, HOLD -> the last demand). pressure_pa reports
    the equivalent pressure T / gain; valve_mode the valve command, else the sign of the torque
    change. Subclasses give ``_actuate(demand, wheel_speed) -> torque``."""

    __slots__ = (
        "gain",
        "_last_demand",
        "pressure_pa",
        "torque_nm",
        "hydraulic_torque_nm",
        "regen_torque_nm",
        "valve_mode",
    )

    def __init__(self, gain_nm_per_pa: float) -> None:
        self.gain = gain_nm_per_pa

    def _reset_actuator(self) -> None:
        raise NotImplementedError

    def _actuate(self, demand_nm: float, wheel_speed_rad_s: float) -> float:
        raise NotImplementedError

    def reset(self) -> None:
        self._reset_actuator()
        self.pressure_pa = 0.0
        self.torque_nm = 0.0
        self.hydraulic_torque_nm = 0.0
        self.regen_torque_nm = 0.0
        self.valve_mode = ValveMode.INCREASE
        self._last_demand = 0.0

    def step(self, kind: int, value: float, inlet_pa: float, wheel_speed_rad_s: float) -> None:
        g = self.gain
        if kind == KIND_DRIVER:
            dem = g * inlet_pa
        elif kind == KIND_TORQUE:
            dem = value
        elif kind == KIND_PRESSURE:
            dem = g * value
        elif value > 0:
            dem = g * inlet_pa
        elif value < 0:
            dem = 0.0
        else:
            dem = self._last_demand
        self._last_demand = dem
        old = self.torque_nm
        tq = self._actuate(dem, wheel_speed_rad_s)
        self.torque_nm = tq
        self.hydraulic_torque_nm = 0.0
        self.regen_torque_nm = 0.0
        self.pressure_pa = tq / g
        if kind == KIND_VALVE:
            self.valve_mode = _MODE_OF[int(value) + 1]
        elif tq > old:
            self.valve_mode = ValveMode.INCREASE
        elif tq < old:
            self.valve_mode = ValveMode.DECREASE
        else:
            self.valve_mode = ValveMode.HOLD


class QuantisedWheel(TorqueWheel):
    """Mauer's quantising actuator (QuantisedTorqueActuator) as a wheel brake."""

    __slots__ = ("actuator",)

    def __init__(self, actuator: QuantisedTorqueActuator, gain_nm_per_pa: float) -> None:
        super().__init__(gain_nm_per_pa)
        self.actuator = actuator

    def _reset_actuator(self) -> None:
        self.actuator.reset()

    def _actuate(self, demand_nm: float, wheel_speed_rad_s: float) -> float:
        q = self.actuator
        q.step(torque_nm=demand_nm)
        return q.torque_nm


class MotorWheel(TorqueWheel):
    """Dash's DC-motor brake (ElectricMotorBrake) as a wheel brake; needs the wheel speed."""

    __slots__ = ("actuator",)
    uses_wheel_speed = True

    def __init__(self, actuator: ElectricMotorBrake, gain_nm_per_pa: float) -> None:
        super().__init__(gain_nm_per_pa)
        self.actuator = actuator

    def _reset_actuator(self) -> None:
        self.actuator.reset()

    def _actuate(self, demand_nm: float, wheel_speed_rad_s: float) -> float:
        e = self.actuator
        e.step_torque(torque_nm=demand_nm, wheel_speed_rad_s=wheel_speed_rad_s)
        return e.brake_torque_nm


def make_wheel(params: BrakeParams, *, front: bool, dt_s: float) -> WheelBrake:
    """The wheel brake of ``params.actuator`` for a front-axle (``front``) or rear-axle wheel."""
    axle = params.front if front else params.rear
    if params.actuator == "hydraulic":
        m = HydraulicModulator(
            params=params.modulator, axle=axle, dt_s=dt_s, dead_time_s=params.dead_time_s
        )
        regen = params.regen
        if regen is not None and (regen.axles == "all" or (regen.axles == "front") == front):
            return RegenHydraulicWheel(m, RegenerativeBrake(params=regen, dt_s=dt_s))
        return HydraulicWheel(m)
    gain = axle.torque_gain_nm_per_pa
    if params.actuator == "quantised":
        q = QuantisedTorqueActuator(
            params=params.quantiser, dt_s=dt_s, dead_time_s=params.dead_time_s
        )
        return QuantisedWheel(q, gain)
    e = ElectricMotorBrake(params=params.motor, dt_s=dt_s, dead_time_s=params.dead_time_s)
    return MotorWheel(e, gain)
