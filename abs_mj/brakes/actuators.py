"""Torque actuators of one wheel: Mauer's quantiser, Li's regenerative brake, Dash's DC motor, and
the float ring buffer that gives them their dead time. Torques in N m, time in s."""

from __future__ import annotations

import math

from abs_mj.brakes.params import (
    ElectricMotorParams,
    QuantiserParams,
    RegenParams,
    check_dt,
    dead_time_steps,
)
from abs_mj.errors import ParameterError
from abs_mj.validation import check_range


class FloatDelay:
    """Step-exact dead time of ``steps`` physics steps for a float signal (a ring buffer
    preallocated at construction, ``initial`` until the first value comes out)."""

    __slots__ = ("steps", "_buf", "_idx", "_initial")

    def __init__(self, steps: int, initial: float = 0.0) -> None:
        self.steps = steps
        self._initial = initial
        self._buf = [initial] * steps
        self._idx = 0

    def reset(self) -> None:
        for i in range(self.steps):
            self._buf[i] = self._initial
        self._idx = 0

    def push(self, value: float) -> float:
        """Put ``value`` in, get the value pushed ``steps`` calls ago."""
        n = self.steps
        if not n:
            return value
        i = self._idx
        out = self._buf[i]
        self._buf[i] = value
        i += 1
        self._idx = 0 if i == n else i
        return out


class QuantisedTorqueActuator:
    """Mauer 1995 quantising actuator: the torque demand [N m], clipped to [0, max], goes to the
    nearest of ``levels`` equally spaced levels (7 levels over 0-1500 N m by default) and reaches
    the wheel dead_time_s later (Mauer: ~35 ms). Attribute torque_nm [N m]."""

    __slots__ = (
        "params",
        "dt_s",
        "dead_time_s",
        "levels_nm",
        "_inv_step",
        "_top",
        "_delay",
        "torque_nm",
    )

    def __init__(
        self, *, params: QuantiserParams | None = None, dt_s: float, dead_time_s: float = 0.035
    ) -> None:
        self.params = QuantiserParams() if params is None else params
        if not isinstance(self.params, QuantiserParams):
            raise ParameterError(
                f"QuantisedTorqueActuator.params: must be a QuantiserParams, got {self.params!r}"
            )
        self.dt_s = check_dt("QuantisedTorqueActuator", dt_s)
        self.dead_time_s = check_range(
            "QuantisedTorqueActuator", "dead_time_s", dead_time_s, 0.0, 0.1, "s"
        )
        n = self.params.levels
        tmax = self.params.max_torque_nm
        # Mauer sec. V-VI: levels 0, tmax / (n - 1), ..., tmax
        self.levels_nm: tuple[float, ...] = tuple(tmax * k / (n - 1) for k in range(n))
        self._inv_step = (n - 1) / tmax
        self._top = n - 1
        self._delay = FloatDelay(dead_time_steps(dead_time_s=self.dead_time_s, dt_s=self.dt_s))
        self.reset()

    @property
    def delay_steps(self) -> int:
        return self._delay.steps

    def reset(self) -> None:
        self._delay.reset()
        self.torque_nm = 0.0

    def quantise(self, torque_nm: float) -> float:
        """Nearest level [N m] to the demand (no delay)."""
        k = int(torque_nm * self._inv_step + 0.5) if torque_nm > 0.0 else 0
        if k > self._top:
            k = self._top
        return self.levels_nm[k]

    def step(self, *, torque_nm: float) -> None:
        self.torque_nm = self._delay.push(self.quantise(torque_nm))


class RegenerativeBrake:
    """Regenerative brake of Li et al. 2020 eq. (19): T_rb = exp(-tau1 s) / (tau2 s + 1) T_rb*.

    The reference [N m], clipped to [0, max_torque_nm], is delayed by round(tau1 / dt) steps and
    then passes a first-order lag discretised exactly for a reference held over the step:
    T <- T + (1 - exp(-dt / tau2)) (T*_delayed - T). Attribute torque_nm [N m]."""

    __slots__ = ("params", "dt_s", "_alpha", "_max", "_delay", "torque_nm")

    def __init__(self, *, params: RegenParams | None = None, dt_s: float) -> None:
        self.params = RegenParams() if params is None else params
        if not isinstance(self.params, RegenParams):
            raise ParameterError(
                f"RegenerativeBrake.params: must be a RegenParams, got {self.params!r}"
            )
        self.dt_s = check_dt("RegenerativeBrake", dt_s)
        self._alpha = 1.0 - math.exp(-self.dt_s / self.params.time_constant_s)  # Li eq. (19), tau2
        self._max = self.params.max_torque_nm
        self._delay = FloatDelay(  # Li eq. (19), tau1
            dead_time_steps(dead_time_s=self.params.dead_time_s, dt_s=self.dt_s)
        )
        self.reset()

    @property
    def delay_steps(self) -> int:
        return self._delay.steps

    def reset(self) -> None:
        self._delay.reset()
        self.torque_nm = 0.0

    def step(self, *, torque_nm: float) -> None:
        ref = torque_nm
        if ref > self._max:
            ref = self._max
        elif not ref > 0.0:
            ref = 0.0
        ref = self._delay.push(ref)  # Li eq. (19): exp(-tau1 s)
        self.torque_nm += self._alpha * (ref - self.torque_nm)  # Li eq. (19): 1 / (tau2 s + 1)


class ElectricMotorBrake:
    """DC-motor brake actuator of Dash & Subudhi 2012, eq. (17):
    V = (L/Km) dT/dt + (R/Km) T + Kb w, i.e. L di/dt = V - R i - Kb w with T = Km i.

    Sign convention of Dash: motor torque T > 0 drives, T < 0 brakes; ``brake_torque_nm`` is the
    braking magnitude max(0, -T) [N m]. The current [A] is advanced exactly for V and w held over
    the step: i <- i_ss + (i - i_ss) exp(-dt R / L), i_ss = (V - Kb w) / R.

    step(voltage_v=..., wheel_speed_rad_s=...) drives the armature directly; step_torque(...)
    asks for a brake torque (clipped to [0, max_torque_nm]), delayed by dead_time_s, realised by
    the steady-state voltage V = -R T*/Km + Kb w (clipped to +-max_voltage_v), so the torque
    follows with the electrical time constant L/R (22.4 ms with Dash's values)."""

    __slots__ = (
        "params",
        "dt_s",
        "_a",
        "_r",
        "_kb",
        "_km",
        "_vmax",
        "_tmax",
        "_delay",
        "current_a",
        "voltage_v",
        "motor_torque_nm",
        "brake_torque_nm",
    )

    def __init__(
        self, *, params: ElectricMotorParams | None = None, dt_s: float, dead_time_s: float = 0.0
    ) -> None:
        self.params = ElectricMotorParams() if params is None else params
        if not isinstance(self.params, ElectricMotorParams):
            raise ParameterError(
                f"ElectricMotorBrake.params: must be an ElectricMotorParams, got {self.params!r}"
            )
        self.dt_s = check_dt("ElectricMotorBrake", dt_s)
        dead = check_range("ElectricMotorBrake", "dead_time_s", dead_time_s, 0.0, 0.1, "s")
        p = self.params
        # Dash eq. (17), exact for V held over the step
        self._a = math.exp(-self.dt_s * p.resistance_ohm / p.inductance_h)
        self._r = p.resistance_ohm
        self._kb = p.back_emf_v_s_per_rad
        self._km = p.torque_constant_nm_per_a
        self._vmax = p.max_voltage_v
        self._tmax = p.max_torque_nm
        self._delay = FloatDelay(dead_time_steps(dead_time_s=dead, dt_s=self.dt_s))
        self.reset()

    @property
    def delay_steps(self) -> int:
        return self._delay.steps

    def reset(self) -> None:
        self._delay.reset()
        self.current_a = 0.0
        self.voltage_v = 0.0
        self.motor_torque_nm = 0.0
        self.brake_torque_nm = 0.0

    def voltage_for_brake_torque_v(
        self, *, brake_torque_nm: float, wheel_speed_rad_s: float
    ) -> float:
        """Steady state of Dash eq. (17) (dT/dt = 0) for T = -brake_torque_nm [V], unclipped."""
        return -self._r * brake_torque_nm / self._km + self._kb * wheel_speed_rad_s

    def step(self, *, voltage_v: float, wheel_speed_rad_s: float) -> None:
        v = voltage_v
        if v > self._vmax:
            v = self._vmax
        elif v < -self._vmax:
            v = -self._vmax
        i_ss = (v - self._kb * wheel_speed_rad_s) / self._r  # Dash eq. (17), steady current
        i = i_ss + (self.current_a - i_ss) * self._a  # Dash eq. (17): L di/dt = V - R i - Kb w
        self.current_a = i
        self.voltage_v = v
        t = self._km * i  # Dash: T_b = Km i_a
        self.motor_torque_nm = t
        self.brake_torque_nm = -t if t < 0.0 else 0.0

    def step_torque(self, *, torque_nm: float, wheel_speed_rad_s: float) -> None:
        ref = torque_nm
        if ref > self._tmax:
            ref = self._tmax
        elif not ref > 0.0:
            ref = 0.0
        ref = self._delay.push(ref)
        v = -self._r * ref / self._km + self._kb * wheel_speed_rad_s  # Dash eq. (17), steady state
        self.step(voltage_v=v, wheel_speed_rad_s=wheel_speed_rad_s)
