"""A classic rule-based ABS as production units work: the Bosch control cycle, plus a vehicle-level
coordinator with rear-axle select-low and a yaw-moment build-up delay (GMA) for split mu.

Per wheel (``RuleBasedAbs``), from the wheel's circumferential speed v_w = omega R and its
derivative a_w (the "peripheral wheel acceleration"), and the slip lambda = 1 - v_w / v_ref against
the vehicle reference speed. The phases are those of the Bosch high-mu control cycle (Bosch,
"Automotive Handbook", ABS chapter, "ABS control cycle for high coefficients of friction";
REFERENCE.md "Classic Bosch ABS cycle")::

    phase 1  OFF          the driver builds pressure (command None) until a_w < -a
    phase 2  HOLD_DECEL   a_w < -a: hold; -a alone may be passed in the stable part of the
                          mu-slip curve, so pressure is not reduced yet (back to 1 if a_w
                          recovers before lambda_1)
    phase 3  DUMP         lambda > lambda_1: reduce, in pulses of ``dump_pulse_s`` each followed
                          by a hold of ``dump_wait_s`` (DUMP_WAIT) until a_w > -a again;
                          continuously while lambda > ``deep_slip``
    phase 4  HOLD_RECOVER hold while the wheel spins back up; on low mu, if +a is not reached
                          within ``recover_hold_s`` and the slip is still high, dump again
    phase 5  BUILD_FAST   a_w > +A (high mu: the wheel is strongly re-accelerated): increase
    phase 6  HOLD_ACCEL   +a < a_w < +A: hold
    phase 7  BUILD_STEP   a_w < +a: the wheel is back in the stable range, slightly under-braked:
                          stepped (pulsed) increase until a_w < -a
    phase 8  DUMP         from phase 7, a_w < -a (with lambda > ``decel_slip_gate``) or
                          lambda > lambda_1: reduce at once, without the phase-2 hold

Two departures from the handbook's picture, both forced by the 35 ms actuator dead time of this
plant (Mauer 1995; production valves act within a few ms): the reduction is pulsed, because a
reduction held "until a_w > -a" behind 35 ms empties the cylinder; and in phase 7 a lone -a at
low slip only holds, because each re-apply pulse of a few bar briefly decelerates the wheel past
-a on the stable branch.

The stepped re-apply of the first cycle is faster than that of the later cycles (REFERENCE.md: the
stepped rise is about 5-10 times slower than the first rise on high mu): in the first cycle the
pressure must climb back from the first, deep dump; later cycles start close to the lock level.
Below ``off_speed_mps`` the unit switches off and the driver brakes through (production ABS stops
controlling near standstill, where a short lock costs no steerability).

Vehicle level (``AbsCoordinator``, registered as this controller's ``coordinator``):

* rear-axle select-low: both rear wheels get the command of the rear wheel that wants less
  pressure, so the rear keeps its side force on split mu (Bosch Automotive Handbook, ABS for
  passenger cars; e.g. Saab 9-5 ESP service description: "the rear brake pressure is distributed
  evenly and determined by the wheel with least grip");
* yaw-moment build-up delay (German "Giermomentaufbauverzoegerung", GMA): when the first control
  cycle shows split mu (one front wheel in control at a much lower pressure than the other), the
  high-mu front wheel's pressure may exceed the low-mu wheel's only by a margin that grows at a
  limited rate, reached in pulses (increase / hold) rather than at the full valve rate; the yaw
  moment thus builds slowly enough for a driver to counter-steer. The coordinator also serves the
  slip controllers (``controllers.slip``), whose pressure demands it caps instead.

Controllers here know nothing of MuJoCo or CAN (ARCHITECTURE.md). SI units throughout; bar and g
only in parameter names that say so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import IntEnum

from abs_mj.brakes import PressureDemand, TorqueDemand, ValveCommand, ValveMode
from abs_mj.errors import ParameterError
from abs_mj.controllers.base import BrakeCommand, WheelMeasurement, register
from abs_mj.controllers.estimator import G_MPS2, RollingRadiusAdaptation

__all__ = ["COORDINATOR_FIELDS", "AbsCoordinator", "Phase", "RuleBasedAbs", "RuleBasedParams"]

BAR_PA = 1.0e5

INCREASE = ValveCommand(ValveMode.INCREASE)
HOLD = ValveCommand(ValveMode.HOLD)
DECREASE = ValveCommand(ValveMode.DECREASE)


class Phase(IntEnum):
    """Phase of the Bosch control cycle (numbers are the handbook's phase numbers)."""

    OFF = 1
    HOLD_DECEL = 2
    DUMP = 3
    HOLD_RECOVER = 4
    BUILD_FAST = 5
    HOLD_ACCEL = 6
    BUILD_STEP = 7
    STANDSTILL = 9
    """Below the switch-off speed: the driver brakes through until ``reset()``."""
    DUMP_WAIT = 10
    """Inside phase 3: hold after a dump pulse while the actuator dead time passes, then decide
    whether another pulse is needed (stepped reduction)."""


_COMMAND = {
    Phase.HOLD_DECEL: HOLD,
    Phase.DUMP_WAIT: HOLD,
    Phase.HOLD_RECOVER: HOLD,
    Phase.BUILD_FAST: INCREASE,
    Phase.HOLD_ACCEL: HOLD,
}


@dataclass(frozen=True)
class RuleBasedParams:
    """Calibration of the Bosch-style cycle and of the coordinator. Accelerations are wheel
    *circumferential* accelerations d(omega R)/dt [m/s^2]; thresholds are magnitudes."""

    period_s: float = 0.005
    """Control period [s]. Mauer 1995: 5 ms sampling; REFERENCE.md: ABS loop 5-10 ms."""
    decel_threshold_mps2: float = 1.6 * G_MPS2
    """-a [m/s^2]: wheel deceleration that starts the hold. REFERENCE.md: about 1.5-2 g. Must
    exceed the car's own deceleration on dry asphalt (~1.1-1.2 g) or every firm stop would trigger."""
    accel_threshold_mps2: float = 1.0 * G_MPS2
    """+a [m/s^2]: wheel re-acceleration that ends the recovery hold. REFERENCE.md: about +1 g."""
    accel_high_threshold_mps2: float = 8.0 * G_MPS2
    """+A [m/s^2]: strong re-acceleration (high mu) that triggers the fast re-apply. REFERENCE.md:
    about 5-10 g. Measured on this car after a dump: 10-30 g on dry and wet asphalt, 1-2 g on ice.
    It must also exceed what a low-mu tyre gives a wheel whose cylinder the deep-slip dump has
    emptied, mu Fz r^2 / J: on snow (peak 0.19) measured up to 6.9 g at 0.4 bar. With the former
    6 g, snow passed +A in a third of its cycles; the full-rate re-apply then ran on through the
    35 ms dead time to ~34 bar against a lock pressure of ~9 bar, and below 40 km/h every such
    cycle locked the front wheels (0.87 s in all from 100 km/h). 8 g: no fast re-apply on snow,
    dry asphalt +0.4 % (42.0 -> 42.1 m), wet asphalt -1.6 % (57.7 -> 56.8 m), and R13-H
    z_AL rises on both surfaces (snow 0.151 -> 0.153, wet asphalt 0.676 -> 0.714)."""
    slip_threshold: float = 0.12
    """lambda_1 [-]: slip switching threshold that starts the pressure dump. Below the friction
    peak of dry asphalt (0.17) and close to that of wet asphalt (0.13, REFERENCE.md), so the dump
    starts when the wheel leaves the stable branch on common roads; the dead time (35 ms) carries
    the slip past the peak anyway."""
    decel_slip_gate: float = 0.08
    """-a in the later cycles (phase 8) dumps at once only above this slip [-]; below it, it only
    holds (as in phase 2). A deceleration spike at low slip is a pressure pulse on the stable
    branch, not a wheel running into lock: with this car one bar of pressure step is ~7 m/s^2 of
    peripheral deceleration (24 N m/bar, J = 1 kg m^2, r = 0.3 m) until the tyre force catches up,
    so every stepped-increase pulse of 2-5 bar crosses -a briefly."""
    deep_slip: float = 0.30
    """Slip [-] above which the wheel is far past the friction peak (REFERENCE.md: peaks at
    0.06-0.17 on every surface but dry cobblestone, 0.40, which lambda_1 does not suit either):
    the dump is continuous instead of pulsed while the wheel is
    not re-accelerating past +a, and a recovery on low mu that keeps the slip this deep for
    ``recover_hold_s`` gets another dump even though the wheel re-accelerates slowly. On ice the
    tyre can spin a wheel up at only ~1-2 g, so every bar left in the cylinder slows the recovery;
    after a high-to-low mu jump the pressure must fall by 90 % at once."""
    accel_filter_s: float = 0.008
    """Time constant of the low-pass on the differentiated wheel speed [s]: smooths the 5 ms
    difference quotient (tyre and axle ripple) while keeping the -a detection within ~2 samples."""
    dump_pulse_s: float = 0.010
    """Length of one pressure-reduction pulse [s]. The outlet rate of Li eq. (17) is nearly
    proportional to pressure (exponent 0.93: d ln p/dt ~ -27..-31 1/s), so 10 ms remove ~25 % of
    the pressure at any level -- about the overshoot of the lock pressure that the dead time
    lets through on a 600 bar/s pedal apply."""
    dump_wait_s: float = 0.035
    """Hold after each dump pulse before deciding on another [s]: the actuator dead time (Mauer
    1995: ~35 ms; brakes.BrakeParams.dead_time_s), so the decision sees the pulse's effect. A
    continuous dump until the wheel re-accelerates would, behind the dead time, empty the
    cylinder (measured: 103 -> 28 bar on dry asphalt)."""
    recover_hold_s: float = 0.04
    """Phase 4 on low mu [s]: if +a is not reached within this time and the slip is still above
    lambda_1, dump again (Bosch low-mu cycle: reduction in steps until the wheel re-accelerates)."""
    first_step_increase_s: float = 0.005
    """Phase 7, first cycle: length of each pressure-increase pulse [s] (one control period)."""
    first_step_hold_s: float = 0.010
    """Phase 7, first cycle: hold between pulses [s] (duty 1/3 of the full valve rate: the
    pressure must climb back from the first dump to the lock level of a not yet known surface)."""
    step_increase_s: float = 0.005
    """Phase 7, later cycles: increase pulse [s] (one control period, the shortest possible)."""
    step_hold_s: float = 0.030
    """Phase 7, later cycles: hold between pulses [s]. Duty 5/35 = 1/7 of the full valve rate,
    inside REFERENCE.md's '5-10 times slower than the first rise on high mu'."""
    off_speed_mps: float = 2.5
    """Below this reference speed [m/s] (9 km/h) the unit stops controlling and the driver brakes
    through; production ABS switches off near standstill."""
    adapt_radius: bool = True
    """Learn the wheel's rolling radius from the first free-rolling samples
    (:class:`controllers.estimator.RollingRadiusAdaptation`)."""
    # -- coordinator -------------------------------------------------------------------------
    select_low_rear: bool = True
    """Rear axle select-low: both rear wheels get the command of the one wanting less pressure."""
    yaw_moment_delay: bool = True
    """GMA on the front axle: slow the high-mu front wheel's pressure rise on split mu."""
    gma_detect_dp_bar: float = 10.0
    """GMA split-mu detection: pressure difference [bar] between the front wheels when one of them
    is in control (10 bar is ~0.8 kN of brake force at 24 N m/bar: more than a uniform road's
    wheel-to-wheel scatter, far less than dry/ice, where the ice wheel locks at ~3 bar)."""
    gma_detect_ratio: float = 0.5
    """GMA split-mu detection: the low wheel's pressure must also be below this fraction of the
    high wheel's [-] (a uniform road gives ratios near 1 at the first cycle)."""
    gma_detect_window_s: float = 0.3
    """GMA split-mu detection only within this time after the first front wheel enters control
    [s]: split mu shows in the first cycle, while later out-of-phase cycles on a uniform road may
    briefly differ by tens of bar and must not arm it."""
    gma_initial_dp_bar: float = 0.0
    """GMA: pressure difference [bar] between the front wheels allowed at the moment split mu is
    detected; 0: the high-mu wheel is first brought down to the low-mu wheel's pressure."""
    gma_dp_rate_bar_per_s: float = 30.0
    """GMA: growth rate of the allowed front pressure difference [bar/s]. The high-mu front wheel
    of this car needs ~85 bar on dry asphalt, so it reaches full pressure ~2.8 s after split mu is
    detected. Production GMA deliberately builds the high-mu brake force slower than physically
    possible to give the driver time to counter-steer, longer in saloons than in sports cars
    (bs-wiki.de "Giermomentenabschwaechung"; Bosch Automotive Handbook, GMA (check)). Calibrated on
    this car, which is nearly neutral-steer (measured understeer gradient ~0.5 deg/g), on
    split_mu_100 from 100 km/h. Fixed steering: 60 / 45 / 30 / 20 bar/s give a peak heading
    deviation of 102 / 23 / 11 / 7 deg; without GMA the car spins (186 deg). With the lane_keep
    driver (0.15 s lag) 30 bar/s needs 30 deg of steering in the first 2 s and 79 deg in all
    (UN ECE R13-H: <= 120 / 240 deg), heading 4.6 deg; without GMA that driver loses the car
    (389 deg)."""
    gma_max_dp_bar: float = 250.0
    """GMA: cap of the front pressure difference [bar] (250: no cap beyond the build-up rate)."""
    gma_band_bar: float = 5.0
    """GMA: hysteresis above the allowed difference before the high-mu wheel dumps [bar] (a
    5 ms dump at 30-80 bar removes ~4-11 bar, Li eq. (17), so the band is about one dump step)."""
    gma_pulse_increase_s: float = 0.005
    """GMA: increase pulse of the high-mu front wheel [s]."""
    gma_pulse_hold_s: float = 0.020
    """GMA: hold between the pulses [s]; with the 35 ms dead time, pulses keep the overshoot of the
    allowed difference to one pulse (a few bar) where an open inlet would add ~20 bar."""

    def __post_init__(self) -> None:
        o = "RuleBasedParams"
        ranges = {
            "period_s": (1e-4, 0.05), "decel_threshold_mps2": (1.0, 100.0),
            "accel_threshold_mps2": (0.0, 100.0), "accel_high_threshold_mps2": (0.0, 500.0),
            "slip_threshold": (0.01, 0.9), "decel_slip_gate": (0.0, 0.9), "deep_slip": (0.0, 1.0),
            "accel_filter_s": (0.0, 0.1), "dump_pulse_s": (0.0, 0.5), "dump_wait_s": (0.0, 0.5),
            "recover_hold_s": (0.0, 1.0), "first_step_increase_s": (0.0, 0.2), "first_step_hold_s": (0.0, 0.5),
            "step_increase_s": (0.0, 0.2), "step_hold_s": (0.0, 0.5), "off_speed_mps": (0.0, 20.0),
            "gma_detect_dp_bar": (0.0, 250.0), "gma_detect_ratio": (0.0, 1.0), "gma_detect_window_s": (0.0, 10.0),
            "gma_initial_dp_bar": (0.0, 250.0), "gma_dp_rate_bar_per_s": (0.0, 1e4), "gma_max_dp_bar": (0.0, 250.0),
            "gma_band_bar": (0.0, 50.0), "gma_pulse_increase_s": (0.0, 0.2), "gma_pulse_hold_s": (0.0, 0.5),
        }
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ranges:
                lo, hi = ranges[f.name]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and lo <= v <= hi):
                    raise ParameterError(f"{o}.{f.name}: must be a number in [{lo:g}, {hi:g}], got {v!r}")
            elif not isinstance(v, bool):
                raise ParameterError(f"{o}.{f.name}: must be true or false, got {v!r}")
        if self.accel_high_threshold_mps2 < self.accel_threshold_mps2:
            raise ParameterError(f"{o}.accel_high_threshold_mps2: +A must be >= +a "
                                 f"({self.accel_threshold_mps2!r}), got {self.accel_high_threshold_mps2!r}")


COORDINATOR_FIELDS = ("period_s", "select_low_rear", "yaw_moment_delay", "gma_detect_dp_bar", "gma_detect_ratio",
                      "gma_detect_window_s", "gma_initial_dp_bar",
                      "gma_dp_rate_bar_per_s", "gma_max_dp_bar", "gma_band_bar", "gma_pulse_increase_s",
                      "gma_pulse_hold_s")
"""Fields of RuleBasedParams the coordinator reads; other controller families' params may carry
some of them to configure the same coordinator (e.g. ``PiSlipParams.select_low_rear``)."""


def _periods(duration_s: float, period_s: float) -> int:
    """A duration as a whole number of control periods (at least 1 for a positive duration)."""
    if duration_s <= 0.0:
        return 0
    return max(1, int(round(duration_s / period_s)))


class _Pulser:
    """Pulse train of INCREASE for n_inc periods, then HOLD for n_hold periods, repeating."""

    __slots__ = ("n_inc", "n_hold", "k")

    def __init__(self, n_inc: int, n_hold: int) -> None:
        self.n_inc, self.n_hold, self.k = n_inc, n_hold, 0

    def restart(self, n_inc: int, n_hold: int) -> None:
        self.n_inc, self.n_hold, self.k = n_inc, n_hold, 0

    def next(self) -> ValveCommand:
        n = self.n_inc + self.n_hold
        if n == 0:
            return INCREASE
        cmd = INCREASE if self.k < self.n_inc else HOLD
        self.k = (self.k + 1) % n
        return cmd


class RuleBasedAbs:
    """Bosch-style ABS cycle for one wheel (see the module docstring). Returns ``ValveCommand``s,
    or None while not in control (before the first threshold, and below ``off_speed_mps``).

    Introspection (for logs and tests): ``phase``, ``cycle`` (control cycles begun, i.e. dumps
    started from a building or holding phase), ``slip``, ``wheel_accel_mps2`` (filtered
    peripheral acceleration [m/s^2]).
    """

    def __init__(self, params: RuleBasedParams = RuleBasedParams()) -> None:
        if not isinstance(params, RuleBasedParams):
            raise ParameterError(f"RuleBasedAbs.params: must be a RuleBasedParams, got {params!r}")
        self.params = params
        self.period_s = params.period_s
        p = params
        self._n_recover = _periods(p.recover_hold_s, p.period_s)
        self._n_dump = max(1, _periods(p.dump_pulse_s, p.period_s))
        self._n_wait = _periods(p.dump_wait_s, p.period_s)
        self._first = (_periods(p.first_step_increase_s, p.period_s), _periods(p.first_step_hold_s, p.period_s))
        self._later = (_periods(p.step_increase_s, p.period_s), _periods(p.step_hold_s, p.period_s))
        self._alpha = 1.0 if p.accel_filter_s <= 0.0 else 1.0 - math.exp(-p.period_s / p.accel_filter_s)
        self._radius = RollingRadiusAdaptation(enabled=p.adapt_radius)
        self._pulser = _Pulser(*self._first)
        self.reset()

    def reset(self) -> None:
        self.phase = Phase.OFF
        self.cycle = 0
        self.slip = 0.0
        self.wheel_accel_mps2 = 0.0
        self._v_prev: float | None = None
        self._t_prev = 0.0
        self._k_phase = 0  # control periods spent in the current phase
        self._seen_plus_a = False
        self._radius.reset()

    def internals(self) -> dict[str, float]:
        """Named numbers for logs: Bosch phase number, cycle count, slip [-], wheel accel [m/s^2]."""
        return {"phase": float(self.phase), "cycle": float(self.cycle), "slip": self.slip,
                "wheel_accel_mps2": self.wheel_accel_mps2}

    def _enter(self, phase: Phase) -> None:
        if phase == Phase.DUMP and self.phase not in (Phase.DUMP_WAIT, Phase.HOLD_RECOVER):
            self.cycle += 1  # a new control cycle (not one more pulse of the same reduction)
        elif phase == Phase.BUILD_STEP:
            self._pulser.restart(*(self._first if self.cycle <= 1 else self._later))
        elif phase == Phase.HOLD_RECOVER:
            self._seen_plus_a = False
        self.phase = phase
        self._k_phase = 0

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        p = self.params
        self._radius.observe(reference_speed_mps=m.reference_speed_mps, wheel_speed_radps=m.wheel_speed_radps,
                             nominal_radius_m=m.wheel_radius_m, wheel_pressure_pa=m.wheel_pressure_pa)
        v_w = m.wheel_speed_radps * self._radius.radius_m(m.wheel_radius_m)
        v_ref = m.reference_speed_mps
        # Peripheral acceleration: difference quotient over the sample, then a first-order low-pass.
        if self._v_prev is None:
            a_raw = 0.0
        else:
            dt = m.t_s - self._t_prev
            a_raw = (v_w - self._v_prev) / dt if dt > 0.0 else self.wheel_accel_mps2
        self._v_prev, self._t_prev = v_w, m.t_s
        a = self.wheel_accel_mps2 = self.wheel_accel_mps2 + self._alpha * (a_raw - self.wheel_accel_mps2)
        lam = self.slip = (v_ref - v_w) / v_ref if v_ref > 0.1 else 0.0

        if self.phase == Phase.STANDSTILL:
            return None
        if v_ref < p.off_speed_mps:
            self.phase = Phase.STANDSTILL
            return None
        minus_a, plus_a, plus_big_a = -p.decel_threshold_mps2, p.accel_threshold_mps2, p.accel_high_threshold_mps2
        lam1, gate, deep = p.slip_threshold, p.decel_slip_gate, p.deep_slip
        ph = self.phase
        self._k_phase += 1
        k = self._k_phase
        if ph == Phase.OFF:
            if lam > lam1:
                self._enter(Phase.DUMP)
            elif a < minus_a:
                self._enter(Phase.HOLD_DECEL)
        elif ph == Phase.HOLD_DECEL:
            if lam > lam1:
                self._enter(Phase.DUMP)
            elif a > minus_a:
                # -a passed on the stable branch (the slip never reached lambda_1): build on, at
                # the driver's full rate before the first dump, in steps after it.
                self._enter(Phase.OFF if self.cycle == 0 else Phase.BUILD_STEP)
        elif ph == Phase.DUMP:
            if k >= self._n_dump and not (lam > deep and a < plus_a):
                self._enter(Phase.DUMP_WAIT)  # pulse done (deep slip: keep dumping until +a)
        elif ph == Phase.DUMP_WAIT:
            if lam > deep and a < plus_a:
                self._enter(Phase.DUMP)  # far past the peak and not recovering: dump on
            elif a > minus_a:
                self._enter(Phase.HOLD_RECOVER)  # phase 3 ends: the deceleration is back above -a
            elif k >= self._n_wait:
                self._enter(Phase.DUMP)  # the pulse has acted and the wheel still runs into lock
        elif ph == Phase.HOLD_RECOVER:
            if a > plus_big_a:
                self._enter(Phase.BUILD_FAST)
            elif a > plus_a:
                self._seen_plus_a = True
            elif self._seen_plus_a:
                self._enter(Phase.BUILD_STEP)  # +a reached and left again: stable, under-braked
            elif a < minus_a and lam > gate:
                self._enter(Phase.DUMP)  # decelerating again without having recovered
            elif k >= self._n_recover:
                # Low mu: no re-acceleration past +a in time. Still slipping: reduce further.
                self._enter(Phase.DUMP if lam > lam1 else Phase.BUILD_STEP)
            if self.phase == Phase.HOLD_RECOVER and k >= self._n_recover and lam > deep:
                self._enter(Phase.DUMP)  # low mu: re-accelerating, but too slowly to leave deep slip
        elif ph == Phase.BUILD_FAST:
            if a < plus_big_a:
                self._enter(Phase.HOLD_ACCEL)
        elif ph == Phase.HOLD_ACCEL:
            if a < plus_a:
                self._enter(Phase.BUILD_STEP)
        elif ph == Phase.BUILD_STEP:
            if lam > lam1 or (a < minus_a and lam > gate):
                self._enter(Phase.DUMP)  # phase 8: reduce at once
            elif a < minus_a:
                self._enter(Phase.HOLD_DECEL)  # a pulse's deceleration spike: hold, then decide
        ph = self.phase
        if ph == Phase.OFF:
            return None
        if ph == Phase.DUMP:
            return DECREASE
        if ph == Phase.BUILD_STEP:
            return self._pulser.next()
        return _COMMAND[ph]


def _valve_rank(cmd: BrakeCommand) -> int | None:
    """How much pressure a command lets in: DECREASE -1 < HOLD 0 < INCREASE 1 <= None (driver,
    inlet open: 2). None for demands that are not valve commands."""
    if cmd is None:
        return 2
    if isinstance(cmd, ValveCommand):
        return int(cmd.mode)
    if isinstance(cmd, ValveMode):
        return int(cmd)
    return None


def _lower(a: BrakeCommand, b: BrakeCommand) -> BrakeCommand:
    """The command of the two that wants less pressure (select-low)."""
    if a is None:
        return b  # None lets the driver's full pressure in: anything else is at most as much
    if b is None:
        return a
    ra, rb = _valve_rank(a), _valve_rank(b)
    if ra is not None and rb is not None:
        return a if ra <= rb else b
    if isinstance(a, PressureDemand) and isinstance(b, PressureDemand):
        return a if a.pressure_pa <= b.pressure_pa else b
    if isinstance(a, TorqueDemand) and isinstance(b, TorqueDemand):
        return a if a.torque_nm <= b.torque_nm else b
    # A valve command against a demand: a hold or dump wins (it stops the rise at once), an
    # increase loses to the demand (which at most lets the pressure rise to its value).
    valve, demand = (a, b) if ra is not None else (b, a)
    return valve if _valve_rank(valve) <= 0 else demand


class AbsCoordinator:
    """Vehicle-level logic of the ABS: rear select-low and front yaw-moment build-up delay (GMA).
    Wheel order fl, fr, rl, rr; with fewer than four wheels the commands pass through.

    Split-mu detection (GMA arms once per stop): within ``gma_detect_window_s`` of the first front
    wheel entering control (its first command other than None), a front wheel l that is in
    control while its pressure is more than ``gma_detect_dp_bar`` below the other front wheel h,
    and below ``gma_detect_ratio`` times it, marks a split-mu stop at time t_d. On split mu the
    low-mu wheel locks at a few bar while the high-mu wheel's pressure is still rising, so both
    tests pass at once; on a uniform road both front wheels enter control near the same pressure
    and GMA never arms (a slightly asymmetric car must not lose its braking to GMA).

    Once armed, the difference p_h - p_l may be at most
    ``allowed = min(gma_max_dp, gma_initial_dp + gma_dp_rate (t - t_d))``. Valve commands and None
    of h: above ``allowed + gma_band`` h dumps (the dead time lets the pedal apply run ~20 bar past
    the detection), between ``allowed`` and that h holds, below ``allowed`` an increase becomes
    pulsed increase / hold. A PressureDemand of h is capped at p_l + allowed. A hold or dump of
    h's own controller always passes: the coordinator only ever lowers pressure.

    A TorqueDemand of h is capped at ``torque_gain_nm_per_pa[h] (p_l + allowed)`` when the unit is
    given its brake calibration (torque per wheel-cylinder pressure, Li eq. (18)); without it
    torque demands pass GMA unchanged (select-low still applies).

    ``params`` is a RuleBasedParams or any params object carrying some of COORDINATOR_FIELDS; the
    fields it lacks take RuleBasedParams' defaults (select-low and GMA on).
    """

    def __init__(self, params: object = RuleBasedParams(), *,
                 torque_gain_nm_per_pa: "tuple[float, ...] | None" = None) -> None:
        self.torque_gain_nm_per_pa = torque_gain_nm_per_pa
        # Any controller family's params may configure it: the coordinator fields it has
        # (select_low_rear, yaw_moment_delay, gma_*, period_s) override RuleBasedParams' defaults.
        if not isinstance(params, RuleBasedParams):
            params = RuleBasedParams(**{f: getattr(params, f) for f in COORDINATOR_FIELDS if hasattr(params, f)})
        self.params = params
        self._pulsers = [_Pulser(_periods(params.gma_pulse_increase_s, params.period_s),
                                 _periods(params.gma_pulse_hold_s, params.period_s)) for _ in range(2)]
        self.reset()

    def reset(self) -> None:
        self.control_since_s: list[float | None] = [None, None]
        """Time each front wheel's controller first intervened [s] (None: not yet in control)."""
        self.split_mu_since_s: float | None = None
        """Time GMA armed (split mu detected) [s]; None on a uniform road."""
        self.high_mu_wheel: int | None = None
        """Index (0 fl, 1 fr) of the front wheel GMA limits, once armed."""
        self.gma_active = [False, False]
        """Whether GMA changed each front wheel's command at the last instant (for logs and tests)."""
        self._was_limited = False

    def internals(self) -> dict[str, float]:
        return {"gma_armed": float(self.split_mu_since_s is not None),
                "gma_fl": float(self.gma_active[0]), "gma_fr": float(self.gma_active[1])}

    def _detect(self, t: float, measurements: list[WheelMeasurement]) -> None:
        p = self.params
        starts = [x for x in self.control_since_s if x is not None]
        if self.split_mu_since_s is not None or not starts or t - min(starts) > p.gma_detect_window_s:
            return
        for h, l in ((0, 1), (1, 0)):
            p_h, p_l = measurements[h].wheel_pressure_pa, measurements[l].wheel_pressure_pa
            if (self.control_since_s[l] is not None and p_h - p_l > p.gma_detect_dp_bar * BAR_PA
                    and p_l < p.gma_detect_ratio * p_h):
                self.split_mu_since_s, self.high_mu_wheel = t, h
                return

    def combine(self, measurements: list[WheelMeasurement], commands: list[BrakeCommand]) -> list[BrakeCommand]:
        if len(commands) != 4:
            return commands
        p = self.params
        out = list(commands)
        self.gma_active = [False, False]
        if p.yaw_moment_delay:
            t = measurements[0].t_s
            for i in (0, 1):
                if self.control_since_s[i] is None and out[i] is not None:
                    self.control_since_s[i] = t
            self._detect(t, measurements)
            if self.split_mu_since_s is not None:
                self._limit(t, measurements, out)
        if p.select_low_rear:
            low = _lower(out[2], out[3])
            out[2] = out[3] = low
        return out

    def _limit(self, t: float, measurements: list[WheelMeasurement], out: list[BrakeCommand]) -> None:
        p = self.params
        h = self.high_mu_wheel
        assert h is not None and self.split_mu_since_s is not None
        l = 1 - h
        p_h, p_l = measurements[h].wheel_pressure_pa, measurements[l].wheel_pressure_pa
        allowed = min(p.gma_max_dp_bar,
                      p.gma_initial_dp_bar + p.gma_dp_rate_bar_per_s * (t - self.split_mu_since_s)) * BAR_PA
        cmd = out[h]
        rank = _valve_rank(cmd)
        if rank is None:
            # A demand controller: cap its demand instead of switching valves.
            cap = p_l + allowed
            if isinstance(cmd, PressureDemand) and cmd.pressure_pa > cap:
                out[h] = PressureDemand(pressure_pa=cap)
                self.gma_active[h] = True
            elif isinstance(cmd, TorqueDemand) and self.torque_gain_nm_per_pa is not None:
                cap_nm = self.torque_gain_nm_per_pa[h] * cap  # Li eq. (18): T = k p
                if cmd.torque_nm > cap_nm:
                    out[h] = TorqueDemand(torque_nm=cap_nm)
                    self.gma_active[h] = True
            return
        if rank < 0:
            self._was_limited = False
            return  # h's own controller dumps anyway
        dp = p_h - p_l
        if dp > allowed + p.gma_band_bar * BAR_PA:
            out[h] = DECREASE
        elif dp >= allowed:
            out[h] = HOLD
        elif rank > 0:
            if not self._was_limited:
                self._pulsers[h].k = 0  # start the pulse train with an increase
            out[h] = self._pulsers[h].next()
        else:
            self._was_limited = False
            return  # h holds on its own and is below the allowance
        self.gma_active[h] = True
        self._was_limited = True


register("rule_based",
         description="Bosch-style rule-based ABS cycle (-a, +a, +A, lambda_1; hold / dump / stepped re-apply) "
                     "with rear select-low and front yaw-moment build-up delay",
         paper="Bosch Automotive Handbook, ABS control cycle; REFERENCE.md 'Classic Bosch ABS cycle'",
         params=RuleBasedParams, coordinator=AbsCoordinator)(RuleBasedAbs)
