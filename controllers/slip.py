"""Slip-tracking controllers: a discrete PI (Mauer 1995's comparison controller), a plain
constant-slip bang-bang tracker, and the oracle reference bound.

All three regulate the longitudinal slip lambda = (v_ref - omega R) / v_ref of their wheel to a
target. They stay out of the way (command None: the driver's pressure) until the wheel shows
incipient lock, and hand the wheel back to the driver below ``off_speed_mps`` as production units
do near standstill.

Why the PI works on the *speed-scaled* slip error e_v = v_ref (lambda - lambda*) = v_w* - v_w
[m/s] rather than on lambda itself: the wheel's slip dynamics scale with 1 / v_ref (a torque step
moves the wheel's circumferential speed at a rate independent of v_ref, so it moves the slip
v_ref times slower at high speed), so fixed gains on lambda would be sluggish at 100 km/h and
unstable near standstill. Gains on e_v give one loop gain across the stop (gain scheduling by
speed, as in Kiencke & Nielsen 2005 sec. 8 (check)).

Loop gain (default tuning). The plant gain changes by two orders of magnitude along the
mu-slip curve. At the friction peak the tyre force no longer changes with slip and the wheel is
an integrator from brake torque to circumferential speed: 1 bar on the front brake (24.2 N m/bar,
brakes.default_front_axle) changes d(omega R)/dt by 24.2 r / J = 7.3 m/s^2 (r 0.3 m, J 1 kg m^2,
models/car.xml); a 10 rad/s crossover behind the 35 ms dead time (Mauer 1995) would ask for
Kp = 1.4 bar per m/s. Past the peak the wheel is unstable (dry asphalt at slip 0.3: a pole near
10 rad/s), so Kp is doubled to 3. On the stable branch, by contrast, the tyre holds the wheel within
milliseconds and a bar moves the slip speed by only ~0.01 m/s at 25 m/s, so there the integral
action does the work: Ti = 0.03 s. The peak-only design (Kp 1.4, Ti 0.4 s) left the front wheels at
slip 0.04 for the whole dry stop (51.9 m, no better than locked wheels); the default stops in
39.7 m. The rear brake has 9.5 N m/bar, 2.5 times less, so its gains are 2.5 times larger
(``rear_gain_factor``).

Pure Python; no MuJoCo, no CAN (ARCHITECTURE.md). SI units, bar only in parameter names.
"""

from __future__ import annotations

from typing import Any

import math
from dataclasses import dataclass, fields

from abs_mj.brakes import PressureDemand, TorqueDemand, ValveCommand, ValveMode
from abs_mj.errors import ParameterError
from abs_mj.controllers.base import BrakeCommand, WheelMeasurement, register
from abs_mj.controllers.estimator import G_MPS2, RollingRadiusAdaptation
from abs_mj.controllers.rule_based import AbsCoordinator, _periods

__all__ = ["ConstantSlip", "ConstantSlipParams", "OracleParams", "OracleSlip", "PiSlip", "PiSlipParams"]

BAR_PA = 1.0e5
OUTPUTS = ("pressure", "torque")
_INCREASE = ValveCommand(ValveMode.INCREASE)
_HOLD = ValveCommand(ValveMode.HOLD)
_DECREASE = ValveCommand(ValveMode.DECREASE)


def _check_fields(obj: object, ranges: dict[str, tuple[float, float]]) -> None:
    owner = type(obj).__name__
    for f in fields(obj):  # type: ignore[arg-type]
        v = getattr(obj, f.name)
        if f.name in ranges:
            lo, hi = ranges[f.name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(f"{owner}.{f.name}: must be a number in [{lo:g}, {hi:g}], got {v!r}")
        elif f.type in (bool, "bool"):
            if not isinstance(v, bool):
                raise ParameterError(f"{owner}.{f.name}: must be true or false, got {v!r}")


class _SlipSensing:
    """Shared front end: wheel circumferential speed (with rolling-radius adaptation), slip against
    the chosen reference, filtered peripheral acceleration, and the engage / switch-off logic."""

    def __init__(self, *, period_s: float, adapt_radius: bool, engage_slip: float, engage_decel_mps2: float,
                 off_speed_mps: float, use_true_speed: bool = False, accel_filter_s: float = 0.008) -> None:
        self.period_s = period_s
        self.engage_slip = engage_slip
        self.engage_decel = engage_decel_mps2
        self.off_speed = off_speed_mps
        self.use_true_speed = use_true_speed
        self._alpha = 1.0 if accel_filter_s <= 0.0 else 1.0 - math.exp(-period_s / accel_filter_s)
        self.radius = RollingRadiusAdaptation(enabled=adapt_radius)
        self.reset()

    @classmethod
    def of(cls, params: Any) -> "_SlipSensing":
        """The front end configured from a params dataclass with the shared sensing fields."""
        return cls(period_s=params.period_s, adapt_radius=params.adapt_radius, engage_slip=params.engage_slip,
                   engage_decel_mps2=params.engage_decel_mps2, off_speed_mps=params.off_speed_mps)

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
        self.radius.observe(reference_speed_mps=v_ref, wheel_speed_radps=m.wheel_speed_radps,
                            nominal_radius_m=m.wheel_radius_m, wheel_pressure_pa=m.wheel_pressure_pa)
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
        if not self.active and (self.slip > self.engage_slip or self.wheel_accel_mps2 < -self.engage_decel):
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
    """lambda* [-]. A fixed target must serve every road (REFERENCE.md peaks: dry asphalt 0.17,
    wet 0.13, concrete 0.16, snow 0.06, wet cobble 0.14) and must leave room for the regulation
    error behind a 35 ms dead time, which ends up *past* the peak where a wheel is unstable and
    loses side force. At 0.12 the Burckhardt curves give 97.9 % of peak friction on dry asphalt,
    98.6 % on concrete, 98.3 % on snow and >= 99.7 % on wet asphalt and wet cobble (0.15 gains
    2 % on dry but sits on the far side of the wet and snow peaks); only dry cobblestone (peak
    0.40) loses more (66 %). The measured slip of this plant reads ~0.02 low on the loaded front
    wheels (rolling radius, see RollingRadiusAdaptation), so 0.12 holds them near 0.14. Mauer's fuzzy rules aim at
    7.5-10 % on his dry curve."""
    min_error_speed_mps: float = 0.0
    """The slip error is scaled by max(v_ref, this) [m/s]; 0: the paper's e_v = v_ref (lambda - lambda*)
    at every speed. With e_v the PI's authority over a wheel running into lock shrinks with speed
    (a locked wheel at v gives e_v = v), while the pressure drop that recovers a wheel past the peak
    does not, and the wheel's unstable pole past the peak grows as 1 / v. A floor keeps the gains
    of that speed on the slip below it (full-car preset)."""
    kp_bar_per_mps: float = 3.0
    """Proportional gain [bar per m/s of slip-speed error] (module docstring: ~2x the 1.4 that a
    10 rad/s crossover at the friction peak asks for, because past the peak the wheel is unstable
    with a pole near 10 rad/s that the loop must outrun)."""
    ti_s: float = 0.03
    """Integral time [s] (Ki = Kp / Ti = 100 bar/s per m/s). On the stable branch the wheel follows
    the pressure within milliseconds with a small gain (~0.01 m/s per bar at 25 m/s), so only the
    integral action moves the slip there; Ti = 0.4 s (the peak-only design) left the wheel at slip
    0.04 for the whole stop (measured: 51.9 m on dry asphalt, vs 39.7 m with 0.03 s)."""
    rear_gain_factor: float = 2.5
    """Gain multiplier for rear wheels: front 24.2 N m/bar over rear 9.5 N m/bar (abs_mj.brakes
    default axles) makes the rear loop 2.5 times weaker at equal gains (pressure output only)."""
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
    (pressure output). Behind the 35 ms dead time the wheel pressure lags every demand, and at the
    rear the proportioning valve caps the inlet at ~66 bar; tracking the measured pressure keeps
    the integrator from running up a demand the hydraulics cannot follow. 20 bar is about what the
    inlet valve adds in one dead time at 60-100 bar (Li eq. (17): ~500 bar/s)."""
    engage_slip: float = 0.06
    """Start controlling when the slip exceeds this [-] (half the target: the 35 ms dead time lets
    a 600 bar/s pedal apply add ~20 bar after the decision)."""
    engage_decel_mps2: float = 1.6 * G_MPS2
    """... or when the wheel decelerates faster than this [m/s^2] (the -a threshold of the
    rule-based cycle, REFERENCE.md 1.5-2 g)."""
    off_speed_mps: float = 2.5
    """Below this reference speed [m/s] the driver brakes through."""
    adapt_radius: bool = True
    """Learn the rolling radius from the first free-rolling samples."""
    select_low_rear: bool = True
    """Vehicle level (controllers.rule_based.AbsCoordinator): rear-axle select-low on the demands."""
    yaw_moment_delay: bool = True
    """Vehicle level: cap the high-mu front wheel's demand on split mu (GMA, rule_based defaults)."""

    def __post_init__(self) -> None:
        _check_fields(self, {"period_s": (1e-4, 0.05), "target_slip": (0.01, 0.9), "kp_bar_per_mps": (0.0, 1e3),
                             "min_error_speed_mps": (0.0, 100.0),
                             "ti_s": (1e-3, 100.0), "rear_gain_factor": (0.01, 100.0),
                             "torque_per_bar_nm": (0.1, 1e3), "max_torque_nm": (1.0, 1e5),
                             "windup_margin_bar": (0.0, 250.0), "engage_slip": (0.0, 1.0),
                             "engage_decel_mps2": (0.0, 1e3), "off_speed_mps": (0.0, 20.0)})
        if self.output not in OUTPUTS:
            raise ParameterError(f"PiSlipParams.output: must be one of {', '.join(OUTPUTS)}, got {self.output!r}")


class _Pid:
    """Positional PID in the output unit with clamping anti-windup (back-calculation to the
    limit) and derivative on the measurement, low-passed."""

    def __init__(self, *, kp: float, ki: float, kd: float, period_s: float, d_filter_s: float) -> None:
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
        return {"slip": self._sense.slip, "active": float(self._sense.active), "demand": self.demand}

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
    # The full car measures slip against the estimated reference (controllers.estimator), which
    # follows the fastest wheel -- itself a braked wheel slipping 3-8 % -- and drifts low while all
    # four wheels slip (measured on dry asphalt from 100 and 80 km/h: v_ref 0.3-0.7 m/s under the
    # true speed below 15 m/s); the loaded front radius adds ~0.02. The front slip thus reads
    # 0.03-0.09 low, and at 0.12 the true slip ran to 0.19-0.23 at 25 km/h, past the dry peak (0.17),
    # where the wheel locked (0.04 s). 0.10 holds the true slip at ~0.13-0.17, the dry and wet peaks.
    "target_slip": 0.10,
    # Below 10 m/s the gains act on 10 m/s x slip error instead of v_ref x slip error: a front wheel
    # past the dry peak at 7 m/s has an unstable pole of ~30 rad/s (r^2 Fz |dmu/dlambda| / (J v)),
    # at the limit of what a loop behind the 35 ms dead time can catch, and e_v = v_ref (lambda -
    # lambda*) would give it only ~18 bar of proportional action at full lock. Measured: with the
    # floor the front slip stays <= 0.45 above 15 km/h on dry, wet and snow from 80, 100 and 120
    # km/h (without: 0.73 and full lock); 15 m/s over-gains the loop on snow (wheel locks).
    "min_error_speed_mps": 10.0,
}
"""pi_slip's full-car preset (the paper values stay the defaults, for Mauer's quarter car)."""

register("pi_slip",
         description="Discrete PI slip controller (speed-scaled error, anti-windup), pressure or torque demand",
         paper="Mauer 1995 (PI comparison controller, 5 ms sampling, 35 ms delay)", params=PiSlipParams,
         coordinator=AbsCoordinator, presets={"full_car": PI_SLIP_FULL_CAR})(PiSlip)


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
    """Half-width of the hold band [-]. Narrower bands make the valves chatter behind the 35 ms
    dead time without holding the slip any closer."""
    engage_slip: float = 0.06
    """Start controlling above this slip [-]."""
    engage_decel_mps2: float = 1.6 * G_MPS2
    """... or above this wheel deceleration [m/s^2]."""
    off_speed_mps: float = 2.5
    """Below this reference speed [m/s] the driver brakes through."""
    adapt_radius: bool = True
    """Learn the rolling radius from the first free-rolling samples."""
    select_low_rear: bool = True
    """Vehicle level (controllers.rule_based.AbsCoordinator): rear-axle select-low on the valve commands."""
    yaw_moment_delay: bool = True
    """Vehicle level: GMA on the high-mu front wheel on split mu (rule_based defaults)."""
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
        _check_fields(self, {"period_s": (1e-4, 0.05), "target_slip": (0.01, 0.9), "band": (0.0, 0.5),
                             "engage_slip": (0.0, 1.0), "engage_decel_mps2": (0.0, 1e3),
                             "off_speed_mps": (0.0, 20.0), "increase_pulse_s": (0.0, 0.5),
                             "increase_hold_s": (0.0, 0.5), "decrease_pulse_s": (0.0, 0.5),
                             "decrease_hold_s": (0.0, 0.5), "deep_slip": (0.0, 1.0)})


class ConstantSlip:
    """Bang-bang slip tracker with a hold band, returning ValveCommands (None until engaged).
    With ``increase_hold_s`` / ``decrease_hold_s`` > 0 the valve opens in pulses (open for the
    pulse, then hold) while the slip stays outside the band, each train starting with a pulse."""

    def __init__(self, params: ConstantSlipParams = ConstantSlipParams()) -> None:
        if not isinstance(params, ConstantSlipParams):
            raise ParameterError(f"ConstantSlip.params: must be a ConstantSlipParams, got {params!r}")
        self.params = params
        self.period_s = params.period_s
        self._sense = _SlipSensing.of(params)
        p = params
        self._trains = {+1: (max(1, _periods(p.increase_pulse_s, p.period_s)), _periods(p.increase_hold_s, p.period_s)),
                        -1: (max(1, _periods(p.decrease_pulse_s, p.period_s)), _periods(p.decrease_hold_s, p.period_s))}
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
    # As PI_SLIP_FULL_CAR: the estimated reference makes the measured front slip read 0.03-0.09 low.
    "target_slip": 0.10,
    # Full-rate valves behind the 35 ms dead time (brakes.BrakeParams.dead_time_s) make a limit
    # cycle far wider than the band: measured on dry asphalt 20 <-> 100 bar and slip 0 <-> 0.33
    # (51.3 m, no better than locked wheels, 52.4 m), on snow 0 <-> 34 bar against a lock pressure of
    # ~9 bar (front wheels locked 2.0 s). The valves therefore open in pulses and hold while the
    # dead time passes, as RuleBasedParams' stepped reduction and re-apply: a 10 ms outlet pulse
    # removes ~25 % of the pressure (Li eq. (17), d ln p / dt ~ -30 1/s), then a 35 ms hold (the dead
    # time) lets the decision see it;
    "decrease_pulse_s": 0.010,
    "decrease_hold_s": 0.035,
    # a 5 ms inlet pulse per 35 ms (duty 1/7, RuleBasedParams.step_hold_s) keeps the overshoot past
    # the lock pressure that the dead time lets through to a few bar even on snow (1/4 duty let the
    # snow front slip swing to 0.65);
    "increase_pulse_s": 0.005,
    "increase_hold_s": 0.030,
    # far past the peak (RuleBasedParams.deep_slip) the outlet stays open: after a high-to-low mu
    # jump the pressure must fall by ~90 % at once.
    "deep_slip": 0.30,
}
"""constant_slip's full-car preset (its defaults stay the plain full-rate bang-bang)."""

register("constant_slip", description="Bang-bang constant-slip tracker with a hold band (valve commands)",
         paper="baseline", params=ConstantSlipParams, coordinator=AbsCoordinator,
         presets={"full_car": CONSTANT_SLIP_FULL_CAR})(ConstantSlip)


# ---------------------------------------------------------------------------------------------
# Oracle: the reference bound
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OracleParams:
    """PID holding the true optimal slip of the surface under the wheel, against the true speed."""

    period_s: float = 0.005
    """Sample period [s]."""
    max_target_slip: float = 0.45
    """Cap on the target [-]. Ice (Burckhardt C3 = 0) rises monotonically, so its 'peak' is at slip
    1, a locked wheel; the cap keeps the wheel rolling (Yi, Alvarez, Horowitz 2002 cap their
    peak-slip estimate at 0.45, REFERENCE.md). It is above every other surface's peak (cobblestone
    0.40)."""
    target_fraction: float = 0.75
    """The target is ``target_fraction * optimal slip + target_offset`` [-]: left of the peak in
    proportion. At the peak the wheel is marginally stable and past it unstable; behind the 35 ms
    dead time a PID holds it steadily only on the stable side, where the curve is flat: mu at
    0.75 of the peak slip is 98.6 / 98.8 / 99.4 % of the peak on dry asphalt / wet asphalt / snow.
    A fixed offset of -0.04 (the earlier default) was as good on dry (39.58 m) but aimed at slip
    0.02 on snow, 86 % of its peak (peak slip 0.06): measured from 100 km/h on the full car,
    fraction 0.75 stops in 39.6 / 53.3 / 215.4 m on dry / wet / snow, the -0.04 offset in
    39.6 / 53.2 / 223.8 m. (0.7: 39.7 / 53.2 / 213.7 m; 0.8: 39.6 / 53.7 / 217.3 m.)"""
    target_offset: float = 0.0
    """Added to the scaled optimal slip [-] (negative: further left of the peak). On dry asphalt
    from 100 km/h, offsets -0.05 / -0.04 / -0.03 / -0.02 from the full peak slip stop in
    39.70 / 39.58 / 39.78 / 41.18 m; at -0.02 the front slip swings by +-0.17."""
    kp_bar_per_mps: float = 3.0
    """Proportional gain [bar per m/s], front axle (rear x ``rear_gain_factor``); as PiSlipParams."""
    ti_s: float = 0.03
    """Integral time [s]; as PiSlipParams."""
    td_s: float = 0.0
    """Derivative time [s] on the wheel speed. 0: with 5 and 10 ms the dry-asphalt stop got no
    shorter (measured 39.66 vs 39.58 m), the derivative of a 5 ms difference quotient mostly
    feeds the wheel-carrier ripple back into the pressure."""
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
    select_low_rear: bool = True
    """Vehicle level: rear-axle select-low, as PiSlipParams (the bound keeps the same rules)."""
    yaw_moment_delay: bool = True
    """Vehicle level: GMA cap of the high-mu front demand, as PiSlipParams."""

    def __post_init__(self) -> None:
        _check_fields(self, {"period_s": (1e-4, 0.05), "max_target_slip": (0.01, 1.0), "target_offset": (-0.5, 0.5),
                             "target_fraction": (0.1, 1.5),
                             "kp_bar_per_mps": (0.0, 1e3), "ti_s": (1e-3, 100.0), "td_s": (0.0, 1.0),
                             "d_filter_s": (0.0, 1.0), "rear_gain_factor": (0.01, 100.0),
                             "windup_margin_bar": (0.0, 250.0), "engage_slip": (0.0, 1.0),
                             "engage_decel_mps2": (0.0, 1e3), "off_speed_mps": (0.0, 20.0)})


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
        self._sense = _SlipSensing(period_s=params.period_s, adapt_radius=True, engage_slip=1.0,
                                   engage_decel_mps2=params.engage_decel_mps2,
                                   off_speed_mps=params.off_speed_mps, use_true_speed=True)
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
            raise ParameterError("oracle: the run loop did not supply true_optimal_slip (needs_truth)")
        target = min(p.max_target_slip, max(0.0, p.target_fraction * m.true_optimal_slip + p.target_offset))
        self.target = target
        s = self._sense
        s.engage_slip = p.engage_slip * target
        if not s.sense(m):
            return None
        if self._pid is None:
            scale = BAR_PA * (p.rear_gain_factor if m.wheel.startswith("r") else 1.0)
            kp = p.kp_bar_per_mps * scale
            self._pid = _Pid(kp=kp, ki=kp / p.ti_s, kd=kp * p.td_s, period_s=p.period_s, d_filter_s=p.d_filter_s)
            self._pid.reset(m.wheel_pressure_pa)
        error = s.v_ref * (s.slip - target)
        # derivative on -v_w: a wheel slowing down (slip rising) must lower the output
        hi = min(m.master_pressure_pa, m.wheel_pressure_pa + p.windup_margin_bar * BAR_PA)
        u = self._pid.step(error=error, measurement=-s.v_wheel, lo=0.0, hi=max(hi, 0.0))
        self.demand = u
        return PressureDemand(pressure_pa=u)


register("oracle", description="Reference: PID on 0.75 x the true optimal slip against the true speed (needs truth); "
                                "a practical bound, not a strict one (on snow, controllers that sit right of the flat "
                                "peak stop shorter)",
         paper="reference bound (not realisable)", params=OracleParams, coordinator=AbsCoordinator)(OracleSlip)
