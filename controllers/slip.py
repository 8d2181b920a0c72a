"""Slip-tracking controllers: a discrete PI (Mauer 1995's comparison controller), a plain
constant-slip bang-bang tracker, and the oracle reference bound.

All three regulate the longitudinal slip lambda = (v_ref - omega R) / v_ref of their wheel to a
target. They stay out of the way (command None: the driver's pressure) until the wheel shows
incipient lock, and hand the wheel back to the driver below ``off_speed_mps``.

The PI works on the speed-scaled slip error e_v = v_ref (lambda - lambda*) = v_w* - v_w [m/s]
rather than on lambda: the wheel's slip dynamics scale with 1 / v_ref, so gains on e_v give one
loop gain across the stop (gain scheduling by speed, Kiencke & Nielsen 2005 sec. 8). How the
default gains were found: docs/tuning.md, "Slip controllers".

Pure Python; no MuJoCo, no CAN (docs/architecture.md). SI units, bar only in parameter names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from abs_mj.controllers.base import register
from abs_mj.controllers.coordinator import AbsCoordinator, periods
from abs_mj.controllers.estimator import G_MPS2, RollingRadiusAdaptation
from abs_mj.errors import ParameterError
from abs_mj.interfaces import (
    BrakeCommand,
    PressureDemand,
    TorqueDemand,
    ValveCommand,
    ValveMode,
    WheelMeasurement,
)
from abs_mj.validation import check_bool, check_choice, check_range

__all__ = [
    "ConstantSlip",
    "ConstantSlipParams",
    "OracleParams",
    "OracleSlip",
    "PiSlip",
    "PiSlipParams",
]

BAR_PA = 1.0e5
OUTPUTS = ("pressure", "torque")
_INCREASE = ValveCommand(ValveMode.INCREASE)
_HOLD = ValveCommand(ValveMode.HOLD)
_DECREASE = ValveCommand(ValveMode.DECREASE)


def _check_ranges(obj: object, ranges: dict[str, tuple[float, float]]) -> None:
    owner = type(obj).__name__
    for name, (lo, hi) in ranges.items():
        check_range(owner, name, getattr(obj, name), lo, hi)


class _SlipSensing:
    """Shared front end: wheel circumferential speed (with rolling-radius adaptation), slip against
    the chosen reference, filtered peripheral acceleration, and the engage / switch-off logic."""

    def __init__(
        self,
        *,
        period_s: float,
        adapt_radius: bool,
        engage_slip: float,
        engage_decel_mps2: float,
        off_speed_mps: float,
        use_true_speed: bool = False,
        accel_filter_s: float = 0.008,
    ) -> None:
        self.period_s = period_s
        self.engage_slip = engage_slip
        self.engage_decel = engage_decel_mps2
        self.off_speed = off_speed_mps
        self.use_true_speed = use_true_speed
        self._alpha = 1.0 if accel_filter_s <= 0.0 else 1.0 - math.exp(-period_s / accel_filter_s)
        self.radius = RollingRadiusAdaptation(enabled=adapt_radius)
        self.reset()

    @classmethod
    def of(cls, params: Any) -> _SlipSensing:
        """The front end configured from a params dataclass with the shared sensing fields."""
        return cls(
            period_s=params.period_s,
            adapt_radius=params.adapt_radius,
            engage_slip=params.engage_slip,
            engage_decel_mps2=params.engage_decel_mps2,
            off_speed_mps=params.off_speed_mps,
        )

    def reset(self) -> None:
        self.active = False
        self.off = False
        self.slip = 0.0
        self.v_ref = 0.0
        self.wheel_accel_mps2 = 0.0
        self._v_prev: float | None = None
        self._t_prev = 0.0
        self.radius.reset()

    def sense(self, m: WheelMeasurement) -> bool:
        """Update slip and acceleration; return True while the controller should act."""
        v_ref = m.reference_speed_mps
        if self.use_true_speed and m.vehicle_speed_mps is not None:
            v_ref = m.vehicle_speed_mps
        self.radius.observe(
            reference_speed_mps=v_ref,
            wheel_speed_radps=m.wheel_speed_radps,
            nominal_radius_m=m.wheel_radius_m,
            wheel_pressure_pa=m.wheel_pressure_pa,
        )
        v_w = m.wheel_speed_radps * self.radius.radius_m(m.wheel_radius_m)
        if self._v_prev is not None and m.t_s > self._t_prev:
            a_raw = (v_w - self._v_prev) / (m.t_s - self._t_prev)
            self.wheel_accel_mps2 += self._alpha * (a_raw - self.wheel_accel_mps2)
        self._v_prev, self._t_prev = v_w, m.t_s
        self.v_ref = v_ref
        self.v_wheel = v_w
        self.slip = (v_ref - v_w) / v_ref if v_ref > 0.1 else 0.0
        if self.off:
            return False
        if v_ref < self.off_speed:
            self.off = True  # near standstill the driver brakes through (latched until reset)
            self.active = False
            return False
        if not self.active and (
            self.slip > self.engage_slip or self.wheel_accel_mps2 < -self.engage_decel
        ):
            self.active = True
        return self.active


# ---------------------------------------------------------------------------------------------
# PI slip controller (Mauer 1995's comparison)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PiSlipParams:
    """Discrete PI slip controller. Gains act on the speed-scaled slip error [m/s] (module
    docstring) and are given in bar for the front axle."""

    period_s: float = 0.005
    """Sample period [s]. Mauer 1995: 'Sampling Time = 5 ms'."""
    target_slip: float = 0.12
    """lambda* [-]: one fixed target for every road, left of most peaks (dry asphalt 0.17, wet
    0.13, snow 0.06) with room for the regulation error behind the dead time."""
    min_error_speed_mps: float = 0.0
    """The slip error is scaled by max(v_ref, this) [m/s]; 0: the paper's e_v = v_ref (lambda -
    lambda*) at every speed. A floor keeps that speed's gains on the slip below it."""
    kp_bar_per_mps: float = 3.0
    """Proportional gain [bar per m/s of slip-speed error], front axle."""
    ti_s: float = 0.03
    """Integral time [s] (Ki = Kp / Ti): on the stable branch only the integral moves the slip."""
    rear_gain_factor: float = 2.5
    """Gain multiplier for rear wheels [-] (pressure output only): the rear brake gives 2.5 times
    less torque per bar (9.5 against 24.2 N m/bar)."""
    output: str = "pressure"
    """"pressure" (PressureDemand, hydraulic unit) or "torque" (TorqueDemand: Mauer's quantising
    torque actuator, electric brakes)."""
    torque_per_bar_nm: float = 24.2
    """Torque output only: N m per bar used to convert the bar gains into N m gains (front disc of
    brakes.default_front_axle). In torque units the loop gain is the same on every axle."""
    max_torque_nm: float = 1500.0
    """Torque output only: upper limit [N m] (Mauer 1995: actuator range 0-1500 N m)."""
    windup_margin_bar: float = 20.0
    """Anti-windup: the demand may lead the measured wheel pressure by at most this much [bar]
    (pressure output), about what the inlet valve adds in one dead time (Li eq. (17))."""
    engage_slip: float = 0.06
    """Start controlling when the slip exceeds this [-] (half the target: the pedal apply runs on
    through the dead time after the decision)."""
    engage_decel_mps2: float = 1.6 * G_MPS2
    """... or when the wheel decelerates faster than this [m/s^2] (the -a threshold of the
    rule-based cycle)."""
    off_speed_mps: float = 2.5
    """Below this reference speed [m/s] the driver brakes through."""
    adapt_radius: bool = True
    """Learn the rolling radius from the first free-rolling samples."""

    def __post_init__(self) -> None:
        _check_ranges(
            self,
            {
                "period_s": (1e-4, 0.05),
                "target_slip": (0.01, 0.9),
                "kp_bar_per_mps": (0.0, 1e3),
                "min_error_speed_mps": (0.0, 100.0),
                "ti_s": (1e-3, 100.0),
                "rear_gain_factor": (0.01, 100.0),
                "torque_per_bar_nm": (0.1, 1e3),
                "max_torque_nm": (1.0, 1e5),
                "windup_margin_bar": (0.0, 250.0),
                "engage_slip": (0.0, 1.0),
                "engage_decel_mps2": (0.0, 1e3),
                "off_speed_mps": (0.0, 20.0),
            },
        )
        check_bool("PiSlipParams", "adapt_radius", self.adapt_radius)
        check_choice("PiSlipParams", "output", self.output, OUTPUTS)


class _Pid:
    """Positional PID in the output unit with clamping anti-windup (back-calculation to the
    limit) and derivative on the measurement, low-passed."""

    def __init__(
        self, *, kp: float, ki: float, kd: float, period_s: float, d_filter_s: float
    ) -> None:
        self.kp, self.ki, self.kd, self.T = kp, ki, kd, period_s
        self._beta = 1.0 if d_filter_s <= 0.0 else 1.0 - math.exp(-period_s / d_filter_s)
        self.reset(0.0)

    def reset(self, u0: float) -> None:
        self.integral = u0
        self._y_prev: float | None = None
        self._d = 0.0
        self.u = u0

    def step(self, *, error: float, measurement: float, lo: float, hi: float) -> float:
        # error > 0: too much slip -> less brake; the output falls with the error
        if self._y_prev is not None and self.kd:
            self._d += self._beta * ((measurement - self._y_prev) / self.T - self._d)
        self._y_prev = measurement
        self.integral -= self.ki * self.T * error
        u = self.integral - self.kp * error - self.kd * self._d
        if u > hi or u < lo:
            # back-calculate the integrator so the output sits exactly at the limit (no windup)
            lim = hi if u > hi else lo
            self.integral += lim - u
            u = lim
        self.u = u
        return u


class PiSlip:
    """Discrete PI slip controller with anti-windup (Mauer 1995 compares his fuzzy controller
    with a PI controller at 5 ms sampling and 35 ms actuator delay). Returns PressureDemand (or
    TorqueDemand with ``output="torque"``), None until engaged and below ``off_speed_mps``.
    Introspection: ``slip``, ``active``, ``demand`` (last output, Pa or N m)."""

    def __init__(self, params: PiSlipParams = PiSlipParams()) -> None:
        if not isinstance(params, PiSlipParams):
            raise ParameterError(f"PiSlip.params: must be a PiSlipParams, got {params!r}")
        self.params = params
        self.period_s = params.period_s
        self._sense = _SlipSensing.of(params)
        self._pid: _Pid | None = None
        self.reset()

    def reset(self) -> None:
        self._sense.reset()
        self._pid = None
        self.demand = 0.0

    @property
    def slip(self) -> float:
        return self._sense.slip

    @property
    def active(self) -> bool:
        return self._sense.active

    def _make_pid(self, m: WheelMeasurement) -> _Pid:
        p = self.params
        if p.output == "torque":
            scale = p.torque_per_bar_nm  # N m per bar: one loop gain on every axle
            u0 = m.wheel_pressure_pa / BAR_PA * p.torque_per_bar_nm
        else:
            scale = BAR_PA * (p.rear_gain_factor if m.wheel.startswith("r") else 1.0)
            u0 = m.wheel_pressure_pa  # bumpless: start from the pressure the wheel has now
        kp = p.kp_bar_per_mps * scale
        pid = _Pid(kp=kp, ki=kp / p.ti_s, kd=0.0, period_s=p.period_s, d_filter_s=0.0)
        pid.reset(u0)
        return pid

    def internals(self) -> dict[str, float]:
        return {
            "slip": self._sense.slip,
            "active": float(self._sense.active),
            "demand": self.demand,
        }

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        p = self.params
        if not self._sense.sense(m):
            return None
        if self._pid is None:
            self._pid = self._make_pid(m)
        s = self._sense
        error = max(s.v_ref, p.min_error_speed_mps) * (s.slip - p.target_slip)  # = v_w* - v_w [m/s]
        if p.output == "torque":
            u = self._pid.step(error=error, measurement=s.v_wheel, lo=0.0, hi=p.max_torque_nm)
            self.demand = u
            return TorqueDemand(torque_nm=u)
        hi = min(m.master_pressure_pa, m.wheel_pressure_pa + p.windup_margin_bar * BAR_PA)
        u = self._pid.step(error=error, measurement=s.v_wheel, lo=0.0, hi=max(hi, 0.0))
        self.demand = u
        return PressureDemand(pressure_pa=u)


PI_SLIP_FULL_CAR = {
    # The estimated reference and the loaded front radius make the front slip read low.
    "target_slip": 0.10,
    # Below 10 m/s the gains act on 10 m/s x slip error: a wheel past the peak at low speed has a
    # fast unstable pole that e_v = v_ref (lambda - lambda*) would give too little action against.
    "min_error_speed_mps": 10.0,
}
"""pi_slip's full-car preset (the paper values stay the defaults, for Mauer's quarter car)."""

register(
    "pi_slip",
    description="Discrete PI slip controller (speed-scaled error, anti-windup), pressure or torque demand",
    paper="Mauer 1995 (PI comparison controller, 5 ms sampling, 35 ms delay)",
    params=PiSlipParams,
    coordinator=AbsCoordinator,
    presets={"full_car": PI_SLIP_FULL_CAR},
)(PiSlip)


# ---------------------------------------------------------------------------------------------
# Constant-slip bang-bang tracker
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ConstantSlipParams:
    """Three-level valve tracker of a fixed slip: decrease above target + band, increase below
    target - band, hold in between."""

    period_s: float = 0.005
    """Sample period [s] (Mauer 1995: 5 ms)."""
    target_slip: float = 0.12
    """lambda* [-], as PiSlipParams.target_slip."""
    band: float = 0.03
    """Half-width of the hold band [-] (narrower bands only make the valves chatter behind the
    dead time)."""
    engage_slip: float = 0.06
    """Start controlling above this slip [-]."""
    engage_decel_mps2: float = 1.6 * G_MPS2
    """... or above this wheel deceleration [m/s^2]."""
    off_speed_mps: float = 2.5
    """Below this reference speed [m/s] the driver brakes through."""
    adapt_radius: bool = True
    """Learn the rolling radius from the first free-rolling samples."""
    increase_pulse_s: float = 0.005
    """Pulsed valves: length of one increase pulse [s] (only with ``increase_hold_s`` > 0)."""
    increase_hold_s: float = 0.0
    """Pulsed valves: hold after each increase pulse [s]; 0: the inlet stays open (plain bang-bang)."""
    decrease_pulse_s: float = 0.005
    """Pulsed valves: length of one decrease pulse [s] (only with ``decrease_hold_s`` > 0)."""
    decrease_hold_s: float = 0.0
    """Pulsed valves: hold after each decrease pulse [s]; 0: the outlet stays open (plain bang-bang)."""
    deep_slip: float = 1.0
    """Above this slip [-] the decrease is continuous even when pulsed (1: never): far past the
    peak every bar left in the cylinder slows the recovery (as RuleBasedParams.deep_slip)."""

    def __post_init__(self) -> None:
        _check_ranges(
            self,
            {
                "period_s": (1e-4, 0.05),
                "target_slip": (0.01, 0.9),
                "band": (0.0, 0.5),
                "engage_slip": (0.0, 1.0),
                "engage_decel_mps2": (0.0, 1e3),
                "off_speed_mps": (0.0, 20.0),
                "increase_pulse_s": (0.0, 0.5),
                "increase_hold_s": (0.0, 0.5),
                "decrease_pulse_s": (0.0, 0.5),
                "decrease_hold_s": (0.0, 0.5),
                "deep_slip": (0.0, 1.0),
            },
        )
        check_bool("ConstantSlipParams", "adapt_radius", self.adapt_radius)


class ConstantSlip:
    """Bang-bang slip tracker with a hold band, returning ValveCommands (None until engaged).
    With ``increase_hold_s`` / ``decrease_hold_s`` > 0 the valve opens in pulses (open for the
    pulse, then hold) while the slip stays outside the band, each train starting with a pulse."""

    def __init__(self, params: ConstantSlipParams = ConstantSlipParams()) -> None:
        if not isinstance(params, ConstantSlipParams):
            raise ParameterError(
                f"ConstantSlip.params: must be a ConstantSlipParams, got {params!r}"
            )
        self.params = params
        self.period_s = params.period_s
        self._sense = _SlipSensing.of(params)
        p = params
        self._trains = {
            +1: (
                max(1, periods(p.increase_pulse_s, p.period_s)),
                periods(p.increase_hold_s, p.period_s),
            ),
            -1: (
                max(1, periods(p.decrease_pulse_s, p.period_s)),
                periods(p.decrease_hold_s, p.period_s),
            ),
        }
        self.reset()

    def reset(self) -> None:
        self._sense.reset()
        self._region = 0  # +1 increasing, -1 decreasing, 0 holding in the band
        self._k = 0  # control periods into the current pulse train

    @property
    def slip(self) -> float:
        return self._sense.slip

    def internals(self) -> dict[str, float]:
        return {"slip": self._sense.slip, "active": float(self._sense.active)}

    def _pulse(self, region: int, open_cmd: ValveCommand) -> ValveCommand:
        if region != self._region:
            self._region, self._k = region, 0
        n_open, n_hold = self._trains[region]
        k, self._k = self._k, (self._k + 1) % (n_open + n_hold)
        return open_cmd if k < n_open else _HOLD

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        if not self._sense.sense(m):
            return None
        p = self.params
        lam = self._sense.slip
        if lam > p.target_slip + p.band:
            if lam > p.deep_slip:
                self._region = -1
                self._k = 0
                return _DECREASE
            return self._pulse(-1, _DECREASE)
        if lam < p.target_slip - p.band:
            return self._pulse(+1, _INCREASE)
        self._region = 0
        return _HOLD


CONSTANT_SLIP_FULL_CAR = {
    # As PI_SLIP_FULL_CAR: the estimated reference makes the measured front slip read low.
    "target_slip": 0.10,
    # Full-rate valves behind the dead time make a limit cycle far wider than the band, so the
    # valves open in pulses and hold while the dead time passes (as rule_based's cycle):
    # a 10 ms outlet pulse, then a 35 ms hold;
    "decrease_pulse_s": 0.010,
    "decrease_hold_s": 0.035,
    # a 5 ms inlet pulse per 35 ms (duty 1/7);
    "increase_pulse_s": 0.005,
    "increase_hold_s": 0.030,
    # far past the peak the outlet stays open (as RuleBasedParams.deep_slip).
    "deep_slip": 0.30,
}
"""constant_slip's full-car preset (its defaults stay the plain full-rate bang-bang)."""

register(
    "constant_slip",
    description="Bang-bang constant-slip tracker with a hold band (valve commands)",
    paper="baseline",
    params=ConstantSlipParams,
    coordinator=AbsCoordinator,
    presets={"full_car": CONSTANT_SLIP_FULL_CAR},
)(ConstantSlip)


# ---------------------------------------------------------------------------------------------
# Oracle: the reference bound
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OracleParams:
    """PID holding the true optimal slip of the surface under the wheel, against the true speed."""

    period_s: float = 0.005
    """Sample period [s]."""
    max_target_slip: float = 0.45
    """Cap on the target [-]: ice's Burckhardt curve has its 'peak' at slip 1 (a locked wheel);
    Yi, Alvarez, Horowitz 2002 cap their peak-slip estimate at 0.45 too (docs/reference.md)."""
    target_fraction: float = 0.75
    """The target is ``target_fraction * optimal slip + target_offset`` [-]: left of the peak in
    proportion, where a PID behind the dead time holds the wheel steadily."""
    target_offset: float = 0.0
    """Added to the scaled optimal slip [-] (negative: further left of the peak)."""
    kp_bar_per_mps: float = 3.0
    """Proportional gain [bar per m/s], front axle (rear x ``rear_gain_factor``); as PiSlipParams."""
    ti_s: float = 0.03
    """Integral time [s]; as PiSlipParams."""
    td_s: float = 0.0
    """Derivative time [s] on the wheel speed (0: off)."""
    d_filter_s: float = 0.01
    """Low-pass of the derivative [s]."""
    rear_gain_factor: float = 2.5
    """As PiSlipParams.rear_gain_factor."""
    windup_margin_bar: float = 20.0
    """As PiSlipParams.windup_margin_bar."""
    engage_slip: float = 0.5
    """Engage when the slip exceeds this fraction of the target [-] ..."""
    engage_decel_mps2: float = 1.6 * G_MPS2
    """... or when the wheel decelerates faster than this [m/s^2] (as PiSlipParams)."""
    off_speed_mps: float = 2.5
    """Below this speed [m/s] the driver brakes through (as the real controllers)."""

    def __post_init__(self) -> None:
        _check_ranges(
            self,
            {
                "period_s": (1e-4, 0.05),
                "max_target_slip": (0.01, 1.0),
                "target_offset": (-0.5, 0.5),
                "target_fraction": (0.1, 1.5),
                "kp_bar_per_mps": (0.0, 1e3),
                "ti_s": (1e-3, 100.0),
                "td_s": (0.0, 1.0),
                "d_filter_s": (0.0, 1.0),
                "rear_gain_factor": (0.01, 100.0),
                "windup_margin_bar": (0.0, 250.0),
                "engage_slip": (0.0, 1.0),
                "engage_decel_mps2": (0.0, 1e3),
                "off_speed_mps": (0.0, 20.0),
            },
        )


class OracleSlip:
    """Reference bound: holds ``m.true_optimal_slip`` (supplied by the run loop only to controllers
    with ``needs_truth``) against the true vehicle speed ``m.vehicle_speed_mps`` with a PID.
    Nothing a real ABS could know; it tells how far from the surface's best the others are."""

    needs_truth = True

    def __init__(self, params: OracleParams = OracleParams()) -> None:
        if not isinstance(params, OracleParams):
            raise ParameterError(f"OracleSlip.params: must be an OracleParams, got {params!r}")
        self.params = params
        self.period_s = params.period_s
        self._sense = _SlipSensing(
            period_s=params.period_s,
            adapt_radius=True,
            engage_slip=1.0,
            engage_decel_mps2=params.engage_decel_mps2,
            off_speed_mps=params.off_speed_mps,
            use_true_speed=True,
        )
        self.reset()

    def reset(self) -> None:
        self._sense.reset()
        self._pid: _Pid | None = None
        self.target = float("nan")
        self.demand = 0.0

    @property
    def slip(self) -> float:
        return self._sense.slip

    def internals(self) -> dict[str, float]:
        return {"slip": self._sense.slip, "target": self.target, "demand": self.demand}

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        p = self.params
        if m.true_optimal_slip is None:
            raise ParameterError(
                "oracle: the run loop did not supply true_optimal_slip (needs_truth)"
            )
        target = min(
            p.max_target_slip, max(0.0, p.target_fraction * m.true_optimal_slip + p.target_offset)
        )
        self.target = target
        s = self._sense
        s.engage_slip = p.engage_slip * target
        if not s.sense(m):
            return None
        if self._pid is None:
            scale = BAR_PA * (p.rear_gain_factor if m.wheel.startswith("r") else 1.0)
            kp = p.kp_bar_per_mps * scale
            self._pid = _Pid(
                kp=kp, ki=kp / p.ti_s, kd=kp * p.td_s, period_s=p.period_s, d_filter_s=p.d_filter_s
            )
            self._pid.reset(m.wheel_pressure_pa)
        error = s.v_ref * (s.slip - target)
        # derivative on -v_w: a wheel slowing down (slip rising) must lower the output
        hi = min(m.master_pressure_pa, m.wheel_pressure_pa + p.windup_margin_bar * BAR_PA)
        u = self._pid.step(error=error, measurement=-s.v_wheel, lo=0.0, hi=max(hi, 0.0))
        self.demand = u
        return PressureDemand(pressure_pa=u)


register(
    "oracle",
    description="Reference: PID on 0.75 x the true optimal slip against the true speed (needs truth); "
    "a practical bound, not a strict one (on snow, controllers that sit right of the flat "
    "peak stop shorter)",
    paper="reference bound (not realisable)",
    params=OracleParams,
    coordinator=AbsCoordinator,
)(OracleSlip)
