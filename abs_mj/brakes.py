"""Brake models of abs-mj: pure Python, MuJoCo-free, stepped at the physics step.

Signal path of one wheel (hydraulic actuator, the default)::

    pedal -> Pedal (master cylinder ramp + front/rear proportioning) -> axle inlet pressure
    controller command -> dead time (ring buffer) -> HydraulicModulator valves (Li eq. 16-17)
    wheel-cylinder pressure -> torque 2 p A mu r (Li eq. 18)  [+ RegenerativeBrake, Li eq. 19-20]

Alternative wheel actuators chosen by ``BrakeParams.actuator``: ``"quantised"`` (Mauer 1995: 7
torque levels over 0-1500 N m behind the dead time) and ``"electric_motor"`` (Dash & Subudhi 2012
eq. 17: armature voltage -> current -> torque).

Units: SI everywhere inside (Pa, N m, s, V, A); bar appears only at the edges (``make_brakes``
accepts ``*_bar`` / ``*_ms`` spellings of the ``*_pa`` / ``*_s`` fields). Pressures are gauge
pressures (0 Pa = atmospheric).

Li's calibrated valve law, eq. (17), is written for pressures in **bar** and time in seconds:
``dp/dt = 37.5416 (pm - pw)^0.59`` bar/s while increasing and ``-38.3128 (pw - p0)^0.93`` bar/s
while decreasing. Why bar: with pm = 150 bar the law gives 0 -> 90 % of pm in 0.31 s (100 bar:
0.26 s), next to the ~0.36 s build-up time quoted for passenger-car ABS (REFERENCE.md, Bosch);
read in MPa the same build-up takes 0.12 s, in kPa 2.0 s, in psi 0.93 s and in Pa 35 s. The
model converts to SI: dp/dt [Pa/s] = 1e5 * 37.5416 * ((pm - pw) / 1e5)^0.59.

Because the exponents are below 1 the law is not Lipschitz at pw = pm (or p0), and an explicit
Euler step would overshoot there. Each valve mode is therefore advanced with the exact solution
of eq. (17) over the step (master pressure held over the step): for de/dt = -a e^n,
e(t + dt) = max(0, e^(1-n) - a (1 - n) dt)^(1/(1-n)), so pressure never crosses pm or p0.

Wheel order of a 4-wheel system: 0 front left, 1 front right, 2 rear left, 3 rear right. A
1-wheel system (quarter car) uses the front-axle parameters and the front (unproportioned)
master pressure.

Commands (what a controller sends per wheel, every form accepted by every actuator):
``None`` (no ABS intervention: the wheel follows the driver), ``PressureDemand``,
``TorqueDemand``, ``ValveCommand`` (or a bare ``ValveMode``).

Per-step cost: plain Python floats, no numpy, no objects allocated per step beyond floats;
dead time is a ring buffer preallocated at construction from round(dead_time / dt).

Native fast path (issue 7): for the hydraulic actuator without regen (the full car's default),
``BrakeSystem.step`` hands the pedal target and the encoded commands to the C library of
``abs_mj.native`` (``abs_brakes_step`` in abs_native.c, a line-by-line port of Pedal.step and
HydraulicModulator._step_encoded, bit-identical; tests/test_native_brakes.py), one ctypes call
per step. Without the library (or with ``NATIVE_BRAKES = False``) the Python code below runs;
it is the reference.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from enum import IntEnum
from typing import Any, Union

import numpy as np

from abs_mj.errors import ParameterError

__all__ = [
    "ACTUATORS",
    "AxleBrakeParams",
    "BrakeParams",
    "BrakeSystem",
    "Command",
    "ElectricMotorBrake",
    "ElectricMotorParams",
    "HydraulicModulator",
    "ModulatorParams",
    "Pedal",
    "PedalParams",
    "PressureDemand",
    "QuantisedTorqueActuator",
    "QuantiserParams",
    "RegenParams",
    "RegenerativeBrake",
    "TorqueDemand",
    "ValveCommand",
    "ValveMode",
    "dead_time_steps",
    "default_front_axle",
    "default_rear_axle",
    "make_brakes",
    "proportioned_pressure_pa",
    "wheel_torque_gains",
]

BAR_PA = 1.0e5  # 1 bar in Pa: eq. (17) of Li et al. 2020 is in bar (see module docstring)
_PA_TO_BAR = 1.0e-5
_KGF_M_PER_A_TO_NM_PER_A = 9.80665  # 1 kgf m = 9.80665 N m (Dash Table 1 gives Kt in "m-kg/amp")

ACTUATORS = ("hydraulic", "quantised", "electric_motor")
REGEN_AXLES = ("front", "rear", "all")

# Encoded command kinds stored in the dead-time ring buffers (ints, no objects per step).
_K_DRIVER = 0  # None: no ABS intervention, follow the driver / master cylinder
_K_PRESSURE = 1  # value: wheel pressure demand [Pa]
_K_TORQUE = 2  # value: wheel torque demand [N m]
_K_VALVE = 3  # value: ValveMode as int


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------


def _param_error(owner: str, name: str, message: str) -> ParameterError:
    err = ParameterError(f"{owner}.{name}: {message}")
    err.field = name  # type: ignore[attr-defined]  # lets make_brakes name the spec key
    err.reason = message  # type: ignore[attr-defined]
    return err


def _check_range(
    owner: str,
    name: str,
    value: Any,
    lo: float,
    hi: float,
    unit: str = "",
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Return ``value`` as float or raise ParameterError naming the field and the range."""
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    allowed = f"must be a number in {lb}{lo:g}, {hi:g}{rb}{' ' + unit if unit else ''}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _param_error(owner, name, f"{allowed}, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        raise _param_error(owner, name, f"{allowed}, got {value!r}")
    return v


def _check_int(owner: str, name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise _param_error(owner, name, f"must be an integer in [{lo}, {hi}], got {value!r}")
    return value


def _check_bool(owner: str, name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise _param_error(owner, name, f"must be true or false, got {value!r}")
    return value


def _check_dt(owner: str, dt_s: Any) -> float:
    return _check_range(owner, "dt_s", dt_s, 0.0, 0.05, "s", lo_open=True)


def dead_time_steps(*, dead_time_s: float, dt_s: float) -> int:
    """Number of whole physics steps a command is delayed: round(dead_time_s / dt_s)."""
    return int(round(dead_time_s / dt_s))


# --------------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------------


class ValveMode(IntEnum):
    """State of a wheel's inlet/outlet valve pair (Li eq. 16: k1, k2 on/off)."""

    DECREASE = -1  # inlet closed, outlet open to the reservoir (k1 = 0, k2 = 1)
    HOLD = 0  # both closed (k1 = 0, k2 = 0)
    INCREASE = 1  # inlet open to the master cylinder, outlet closed (k1 = 1, k2 = 0)


@dataclass(frozen=True, slots=True)
class PressureDemand:
    """Wheel-cylinder pressure demand [Pa, gauge]; also usable as a master-pressure pedal target."""

    pressure_pa: float

    def __post_init__(self) -> None:
        _check_range("PressureDemand", "pressure_pa", self.pressure_pa, 0.0, 1.0e9, "Pa")


@dataclass(frozen=True, slots=True)
class TorqueDemand:
    """Wheel brake-torque demand [N m], magnitude (>= 0)."""

    torque_nm: float

    def __post_init__(self) -> None:
        _check_range("TorqueDemand", "torque_nm", self.torque_nm, 0.0, 1.0e6, "N m")


@dataclass(frozen=True, slots=True)
class ValveCommand:
    """Direct valve command for one wheel."""

    mode: ValveMode

    def __post_init__(self) -> None:
        try:
            mode = ValveMode(self.mode)
        except ValueError:
            raise _param_error(
                "ValveCommand", "mode", f"must be one of -1, 0, 1 (ValveMode), got {self.mode!r}"
            ) from None
        object.__setattr__(self, "mode", mode)


Command = Union[PressureDemand, TorqueDemand, ValveCommand, ValveMode, None]


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PedalParams:
    """Master cylinder and front/rear proportioning.

    Defaults for a ~1500 kg mid-size car (recalled figures, (check)):
    - max_pressure_pa 150 bar: a panic stop with a vacuum booster reaches about 100-150 bar. Li's
      eq. (18) with the default front brake gives 24 N m/bar; locking a front wheel on dry asphalt
      (mu 1.17, ~5.9 kN per front wheel at 1 g with load transfer h/L = 0.55/2.7, r = 0.31 m)
      needs ~2.1 kN m, i.e. ~88 bar, so 150 bar keeps the margin a real system has.
    - apply_rate: full pressure in 0.25 s (brief: 0.2-0.4 s; REFERENCE.md build-up ~0.36 s).
    - release_rate: full pressure released in 0.1 s (fast pedal release, (check)).
    - proportioning valve: knee 30 bar, slope 0.3 above it (typical mechanical valve figures,
      (check)); it keeps the rear (38 mm pistons) below its ~55 bar dry-road lock pressure when the
      front locks at ~88 bar. knee_slope = 1 means no valve (rear = rear_ratio * master).
    """

    max_pressure_pa: float = 150.0 * BAR_PA
    apply_rate_pa_per_s: float = 150.0 * BAR_PA / 0.25
    release_rate_pa_per_s: float = 150.0 * BAR_PA / 0.10
    rear_ratio: float = 1.0
    knee_pressure_pa: float = 30.0 * BAR_PA
    knee_slope: float = 0.3

    def __post_init__(self) -> None:
        o = "PedalParams"
        _check_range(o, "max_pressure_pa", self.max_pressure_pa, 10 * BAR_PA, 300 * BAR_PA, "Pa")
        _check_range(o, "apply_rate_pa_per_s", self.apply_rate_pa_per_s, 0.0, 1.0e10, "Pa/s", lo_open=True)
        _check_range(o, "release_rate_pa_per_s", self.release_rate_pa_per_s, 0.0, 1.0e10, "Pa/s", lo_open=True)
        _check_range(o, "rear_ratio", self.rear_ratio, 0.0, 1.0, lo_open=True)
        _check_range(o, "knee_pressure_pa", self.knee_pressure_pa, 0.0, self.max_pressure_pa, "Pa (0 .. max_pressure_pa)")
        _check_range(o, "knee_slope", self.knee_slope, 0.0, 1.0, "(1 = no proportioning valve)", lo_open=True)


@dataclass(frozen=True)
class AxleBrakeParams:
    """Disc brake of one wheel of an axle: Li eq. (18), T = 2 p_w A_w mu_pad r_eff."""

    piston_area_m2: float
    pad_mu: float
    effective_radius_m: float

    def __post_init__(self) -> None:
        o = "AxleBrakeParams"
        _check_range(o, "piston_area_m2", self.piston_area_m2, 0.0, 0.01, "m^2", lo_open=True)
        _check_range(o, "pad_mu", self.pad_mu, 0.0, 1.0, lo_open=True)
        _check_range(o, "effective_radius_m", self.effective_radius_m, 0.0, 0.3, "m", lo_open=True)

    @property
    def torque_gain_nm_per_pa(self) -> float:
        """dT/dp = 2 A_w mu_pad r_eff [N m / Pa]."""
        return 2.0 * self.piston_area_m2 * self.pad_mu * self.effective_radius_m  # Li eq. (18)


def default_front_axle() -> AxleBrakeParams:
    """Front disc of a mid-size car ((check), typical catalogue figures): single-piston floating
    caliper, 57 mm piston (A = 25.5 cm^2), pad mu 0.38, ~312 mm disc -> r_eff 0.125 m.
    Gain 2.42e-4 N m/Pa = 24.2 N m/bar."""
    return AxleBrakeParams(
        piston_area_m2=math.pi * 0.057**2 / 4.0, pad_mu=0.38, effective_radius_m=0.125
    )


def default_rear_axle() -> AxleBrakeParams:
    """Rear disc, smaller than the front ((check)): 38 mm piston (A = 11.3 cm^2), pad mu 0.38,
    ~272 mm disc -> r_eff 0.11 m. Gain 9.5e-5 N m/Pa = 9.5 N m/bar."""
    return AxleBrakeParams(
        piston_area_m2=math.pi * 0.038**2 / 4.0, pad_mu=0.38, effective_radius_m=0.11
    )


@dataclass(frozen=True)
class ModulatorParams:
    """Inlet/outlet valve modulator of one wheel (Li et al. 2020 eq. (16)-(17)).

    increase_coeff / decrease_coeff are Li's calibrated 37.5416 and 38.3128 in bar^(1-n)/s with
    pressures in bar (eq. (17)); exponents 0.59 and 0.93. reservoir_pressure_pa is Li's p0 (gauge).
    demand_band_pa: hold band when tracking a PressureDemand (|p_w - p*| <= band -> HOLD).
    check_valve: the inlet valve's parallel check valve of production ABS units; when the master
    (axle inlet) pressure falls below p_w, fluid returns to the master at the inlet rate of
    eq. (17) with |p_m - p_w| even while the inlet valve is closed.
    """

    increase_coeff: float = 37.5416  # Li eq. (17), bar^0.41/s
    increase_exponent: float = 0.59  # Li eq. (17)
    decrease_coeff: float = 38.3128  # Li eq. (17), bar^0.07/s
    decrease_exponent: float = 0.93  # Li eq. (17)
    reservoir_pressure_pa: float = 0.0
    demand_band_pa: float = 0.5 * BAR_PA
    check_valve: bool = True

    def __post_init__(self) -> None:
        o = "ModulatorParams"
        _check_range(o, "increase_coeff", self.increase_coeff, 0.0, 1.0e4, "bar^(1-n)/s", lo_open=True)
        _check_range(o, "increase_exponent", self.increase_exponent, 0.0, 1.0, lo_open=True, hi_open=True)
        _check_range(o, "decrease_coeff", self.decrease_coeff, 0.0, 1.0e4, "bar^(1-n)/s", lo_open=True)
        _check_range(o, "decrease_exponent", self.decrease_exponent, 0.0, 1.0, lo_open=True, hi_open=True)
        _check_range(o, "reservoir_pressure_pa", self.reservoir_pressure_pa, 0.0, 5 * BAR_PA, "Pa")
        _check_range(o, "demand_band_pa", self.demand_band_pa, 0.0, 10 * BAR_PA, "Pa")
        _check_bool(o, "check_valve", self.check_valve)


@dataclass(frozen=True)
class QuantiserParams:
    """Mauer 1995 quantising actuator: 'The actuator braking torque range ranges from 0 to 1500
    Nm, with five equally spaced intervals in between' and 'seven quantization levels': levels
    0, 250, ..., 1500 N m; a demand goes to the nearest level (ties up)."""

    levels: int = 7  # Mauer 1995, sec. V
    max_torque_nm: float = 1500.0  # Mauer 1995, sec. VI

    def __post_init__(self) -> None:
        _check_int("QuantiserParams", "levels", self.levels, 2, 1024)
        _check_range("QuantiserParams", "max_torque_nm", self.max_torque_nm, 0.0, 1.0e4, "N m", lo_open=True)


@dataclass(frozen=True)
class RegenParams:
    """Regenerative brake, Li et al. 2020 eq. (19): G_r = T_rb / T_rb* = exp(-tau1 s) / (tau2 s + 1).

    dead_time_s = tau1 = 0.02 s (CAN / mechanical lag) and time_constant_s = tau2 = 0.01 s are
    Li's Table 1. max_torque_nm is T_rmax per wheel; Li gives no value: 400 N m at the wheel is an
    assumed mid-size hybrid figure ((check)). axles: which wheels have regen ("front", "rear", "all").
    """

    dead_time_s: float = 0.02  # Li Table 1, tau1
    time_constant_s: float = 0.01  # Li Table 1, tau2
    max_torque_nm: float = 400.0
    axles: str = "front"

    def __post_init__(self) -> None:
        o = "RegenParams"
        _check_range(o, "dead_time_s", self.dead_time_s, 0.0, 0.2, "s")
        _check_range(o, "time_constant_s", self.time_constant_s, 0.0, 1.0, "s", lo_open=True)
        _check_range(o, "max_torque_nm", self.max_torque_nm, 0.0, 1.0e4, "N m")
        if self.axles not in REGEN_AXLES:
            raise _param_error(o, "axles", f"must be one of {', '.join(REGEN_AXLES)}, got {self.axles!r}")


@dataclass(frozen=True)
class ElectricMotorParams:
    """DC motor brake actuator of Dash & Subudhi 2012, eq. (17) and Table 1.

    Eq. (17): V = (L/Km) dT_b/dt + (R/Km) T_b + Kb w_w, with T_b = Km i_a (armature voltage V,
    current i_a, back-emf constant Kb, motor constant Km, armature R and L). Table 1:
    L = 0.0028 H, R = 0.125 ohm, Kb = 2.2 V/(rad/s), Kt = 0.2073 "m-kg/amp". Kt is read as
    kgf m/A -> 2.033 N m/A: in SI an ideal DC motor has Kt = Kb, and 2.03 is within 8 % of 2.2,
    whereas 0.2073 N m/A would be a factor 10 off. Torque limit 2000 N m (Dash sec. V).
    Electrical time constant L/R = 22.4 ms. max_voltage_v is not in Dash: 300 V assumed.
    """

    inductance_h: float = 0.0028  # Dash Table 1
    resistance_ohm: float = 0.125  # Dash Table 1
    back_emf_v_s_per_rad: float = 2.2  # Dash Table 1
    torque_constant_nm_per_a: float = 0.2073 * _KGF_M_PER_A_TO_NM_PER_A  # Dash Table 1 (kgf m/A)
    max_voltage_v: float = 300.0
    max_torque_nm: float = 2000.0  # Dash sec. V

    def __post_init__(self) -> None:
        o = "ElectricMotorParams"
        _check_range(o, "inductance_h", self.inductance_h, 0.0, 1.0, "H", lo_open=True)
        _check_range(o, "resistance_ohm", self.resistance_ohm, 0.0, 100.0, "ohm", lo_open=True)
        _check_range(o, "back_emf_v_s_per_rad", self.back_emf_v_s_per_rad, 0.0, 100.0, "V s/rad")
        _check_range(o, "torque_constant_nm_per_a", self.torque_constant_nm_per_a, 0.0, 100.0, "N m/A", lo_open=True)
        _check_range(o, "max_voltage_v", self.max_voltage_v, 0.0, 1.0e4, "V", lo_open=True)
        _check_range(o, "max_torque_nm", self.max_torque_nm, 0.0, 1.0e4, "N m", lo_open=True)

    @property
    def time_constant_s(self) -> float:
        return self.inductance_h / self.resistance_ohm


@dataclass(frozen=True)
class BrakeParams:
    """Everything a BrakeSystem needs.

    dead_time_s: command transport delay to the wheel actuator (Mauer: 35 ms; REFERENCE.md:
    20-50 ms), allowed 0-100 ms. actuator: "hydraulic" (Li modulator), "quantised" (Mauer) or
    "electric_motor" (Dash). regen: optional RegenerativeBrake blended with the hydraulics (Li).
    """

    pedal: PedalParams = field(default_factory=PedalParams)
    front: AxleBrakeParams = field(default_factory=default_front_axle)
    rear: AxleBrakeParams = field(default_factory=default_rear_axle)
    modulator: ModulatorParams = field(default_factory=ModulatorParams)
    dead_time_s: float = 0.035  # Mauer 1995: "a delay of about 35 ms"
    actuator: str = "hydraulic"
    regen: RegenParams | None = None
    quantiser: QuantiserParams = field(default_factory=QuantiserParams)
    motor: ElectricMotorParams = field(default_factory=ElectricMotorParams)

    def __post_init__(self) -> None:
        o = "BrakeParams"
        for name, cls in (
            ("pedal", PedalParams),
            ("front", AxleBrakeParams),
            ("rear", AxleBrakeParams),
            ("modulator", ModulatorParams),
            ("quantiser", QuantiserParams),
            ("motor", ElectricMotorParams),
        ):
            if not isinstance(getattr(self, name), cls):
                raise _param_error(o, name, f"must be a {cls.__name__}, got {getattr(self, name)!r}")
        _check_range(o, "dead_time_s", self.dead_time_s, 0.0, 0.1, "s")
        if self.actuator not in ACTUATORS:
            raise _param_error(o, "actuator", f"must be one of {', '.join(ACTUATORS)}, got {self.actuator!r}")
        if self.regen is not None:
            if not isinstance(self.regen, RegenParams):
                raise _param_error(o, "regen", f"must be a RegenParams or None, got {self.regen!r}")
            if self.actuator != "hydraulic":
                raise _param_error(
                    o, "regen", f"is only allowed with actuator 'hydraulic' (Li blending), got actuator {self.actuator!r}"
                )


def proportioned_pressure_pa(params: PedalParams, *, master_pressure_pa: float) -> float:
    """Rear-axle inlet pressure for a master pressure: rear_ratio times the knee-point valve output
    (p below the knee, p_knee + slope (p - p_knee) above it)."""
    p = master_pressure_pa
    k = params.knee_pressure_pa
    if p > k:
        p = k + params.knee_slope * (p - k)
    return params.rear_ratio * p


# --------------------------------------------------------------------------------------------
# Pedal / master cylinder
# --------------------------------------------------------------------------------------------


class Pedal:
    """Pedal + master cylinder: a rate-limited ramp of master pressure to the driver's target,
    and the front (= master) and rear (proportioned) axle inlet pressures."""

    __slots__ = ("params", "dt_s", "_max", "_up", "_down", "_ratio", "_knee", "_slope",
                 "master_pressure_pa", "front_pressure_pa", "rear_pressure_pa")

    def __init__(self, *, params: PedalParams | None = None, dt_s: float) -> None:
        self.params = PedalParams() if params is None else params
        if not isinstance(self.params, PedalParams):
            raise ParameterError(f"Pedal.params: must be a PedalParams, got {self.params!r}")
        self.dt_s = _check_dt("Pedal", dt_s)
        p = self.params
        self._max = p.max_pressure_pa
        self._up = p.apply_rate_pa_per_s * self.dt_s
        self._down = p.release_rate_pa_per_s * self.dt_s
        self._ratio = p.rear_ratio
        self._knee = p.knee_pressure_pa
        self._slope = p.knee_slope
        self.reset()

    def reset(self) -> None:
        self.master_pressure_pa = 0.0
        self.front_pressure_pa = 0.0
        self.rear_pressure_pa = 0.0

    def target_pa(self, demand: float | PressureDemand) -> float:
        """The master-cylinder pressure [Pa] a demand asks for: a pedal fraction in [0, 1] times
        the max pressure, or a PressureDemand clipped to the max pressure."""
        if type(demand) is PressureDemand:
            target = demand.pressure_pa
            if target > self._max:
                target = self._max
            return target
        if not 0.0 <= demand <= 1.0:  # also rejects NaN
            raise ParameterError(f"pedal: must be a fraction in [0, 1] or a PressureDemand, got {demand!r}")
        return demand * self._max

    def step(self, *, demand: float | PressureDemand) -> None:
        """demand: pedal fraction in [0, 1] (target = fraction * max pressure) or a
        PressureDemand for the master cylinder (clipped to the max pressure)."""
        target = self.target_pa(demand)
        p = self.master_pressure_pa
        d = target - p
        if d > self._up:
            p += self._up
        elif d < -self._down:
            p -= self._down
        else:
            p = target
        self.master_pressure_pa = p
        self.front_pressure_pa = p
        r = p
        if r > self._knee:
            r = self._knee + self._slope * (r - self._knee)
        self.rear_pressure_pa = self._ratio * r


# --------------------------------------------------------------------------------------------
# Hydraulic modulator (Li eq. 16-18)
# --------------------------------------------------------------------------------------------


class HydraulicModulator:
    """Inlet/outlet valve pair of one wheel (Li et al. 2020 eq. (16)-(17)) with an optional
    command dead time, and the wheel torque of eq. (18).

    step(master_pressure_pa=..., command=...) applies the command sent dead_time earlier
    (commands sent before the first one count as None). Command handling:
    - None: inlet open to the master (the wheel follows the master through the open inlet);
    - ValveCommand / ValveMode: applied directly;
    - PressureDemand: the modulator chooses the mode each step: INCREASE below p* - band (only
      when p_w < p_m), DECREASE above p* + band (or above p0 when p* <= p0), HOLD inside the
      band; a step never passes p*;
    - TorqueDemand: converted to p* = T / torque_gain_nm_per_pa.
    Pressure never rises above the inlet (master) pressure through the inlet and never falls below
    p0. Attributes: pressure_pa, torque_nm, valve_mode.
    """

    __slots__ = (
        "params", "axle", "dt_s", "dead_time_s", "delay_steps", "torque_gain_nm_per_pa",
        "_inv_gain", "_p0", "_band", "_check", "_qi", "_ci", "_ii", "_qd", "_cd", "_id",
        "_kbuf", "_vbuf", "_idx", "pressure_pa", "torque_nm", "valve_mode",
    )

    def __init__(
        self,
        *,
        params: ModulatorParams | None = None,
        axle: AxleBrakeParams | None = None,
        dt_s: float,
        dead_time_s: float = 0.0,
    ) -> None:
        self.params = ModulatorParams() if params is None else params
        self.axle = default_front_axle() if axle is None else axle
        if not isinstance(self.params, ModulatorParams):
            raise ParameterError(f"HydraulicModulator.params: must be a ModulatorParams, got {self.params!r}")
        if not isinstance(self.axle, AxleBrakeParams):
            raise ParameterError(f"HydraulicModulator.axle: must be an AxleBrakeParams, got {self.axle!r}")
        self.dt_s = _check_dt("HydraulicModulator", dt_s)
        self.dead_time_s = _check_range("HydraulicModulator", "dead_time_s", dead_time_s, 0.0, 0.1, "s")
        self.delay_steps = dead_time_steps(dead_time_s=self.dead_time_s, dt_s=self.dt_s)
        p = self.params
        self.torque_gain_nm_per_pa = self.axle.torque_gain_nm_per_pa  # Li eq. (18)
        self._inv_gain = 1.0 / self.torque_gain_nm_per_pa
        self._p0 = p.reservoir_pressure_pa
        self._band = p.demand_band_pa
        self._check = p.check_valve
        # Exact step of Li eq. (17), e' = -a e^n (e in bar): e^(1-n) falls by a (1-n) dt per step.
        self._qi = 1.0 - p.increase_exponent
        self._ci = p.increase_coeff * self._qi * self.dt_s  # Li eq. (17), increasing
        self._ii = 1.0 / self._qi
        self._qd = 1.0 - p.decrease_exponent
        self._cd = p.decrease_coeff * self._qd * self.dt_s  # Li eq. (17), decreasing
        self._id = 1.0 / self._qd
        n = self.delay_steps
        self._kbuf = [_K_DRIVER] * n
        self._vbuf = [0.0] * n
        self.reset()

    def reset(self, *, pressure_pa: float | None = None) -> None:
        """Pressure back to p0 (or ``pressure_pa``), dead-time buffer filled with None."""
        p = self._p0 if pressure_pa is None else _check_range(
            "HydraulicModulator.reset", "pressure_pa", pressure_pa, self._p0, 1.0e9, "Pa")
        self.pressure_pa = p
        self.torque_nm = self.torque_gain_nm_per_pa * p  # Li eq. (18)
        self.valve_mode = ValveMode.INCREASE
        for i in range(self.delay_steps):
            self._kbuf[i] = _K_DRIVER
            self._vbuf[i] = 0.0
        self._idx = 0

    def _toward_inlet(self, p: float, pm: float) -> float:
        """Flow through the inlet (or its check valve) over one step, exact solution of Li eq. (17)
        'increasing': d(pm - pw)/dt = -37.5416 (pm - pw)^0.59 in bar; for pw > pm the same orifice
        law with |pm - pw| returns fluid to the master. Never crosses pm."""
        e = pm - p
        if e > 0.0:
            x = (e * _PA_TO_BAR) ** self._qi - self._ci  # Li eq. (17), integrated over dt
            q = pm - x ** self._ii * BAR_PA if x > 0.0 else pm
            return pm if q <= p else q  # no representable progress: gap below float resolution
        if e < 0.0:
            x = (-e * _PA_TO_BAR) ** self._qi - self._ci  # Li eq. (17), reverse flow
            q = pm + x ** self._ii * BAR_PA if x > 0.0 else pm
            return pm if q >= p else q
        return p

    def _toward_reservoir(self, p: float) -> float:
        """Outlet open over one step, exact solution of Li eq. (17) 'decreasing':
        d(pw - p0)/dt = -38.3128 (pw - p0)^0.93 in bar. Never goes below p0."""
        p0 = self._p0
        e = p - p0
        if e > 0.0:
            x = (e * _PA_TO_BAR) ** self._qd - self._cd  # Li eq. (17), integrated over dt
            q = p0 + x ** self._id * BAR_PA if x > 0.0 else p0
            # With n = 0.93 the tail below one ulp of p lasts up to ~0.03 s: when a step makes no
            # representable progress the remaining gap is below float resolution, so snap to p0.
            return p0 if q >= p else q
        return p0

    def _step_encoded(self, kind: int, value: float, pm: float) -> None:
        n = self.delay_steps
        if n:  # dead time: ring buffer, step-exact delay of n steps
            i = self._idx
            k_out = self._kbuf[i]
            v_out = self._vbuf[i]
            self._kbuf[i] = kind
            self._vbuf[i] = value
            i += 1
            self._idx = 0 if i == n else i
            kind = k_out
            value = v_out
        p = self.pressure_pa
        if kind == _K_DRIVER:
            mode = ValveMode.INCREASE
            p = self._toward_inlet(p, pm)
        elif kind == _K_VALVE:
            if value > 0:
                mode = ValveMode.INCREASE
                p = self._toward_inlet(p, pm)
            elif value < 0:
                mode = ValveMode.DECREASE
                p = self._toward_reservoir(p)
                if self._check and p > pm:
                    p = self._toward_inlet(p, pm)
            else:
                mode = ValveMode.HOLD
                if self._check and p > pm:
                    p = self._toward_inlet(p, pm)
        else:
            target = value if kind == _K_PRESSURE else value * self._inv_gain
            if p < target - self._band and p < pm:
                mode = ValveMode.INCREASE
                p = self._toward_inlet(p, pm)
                if p > target:  # never overshoot the demand within one step
                    p = target
            elif p > target + self._band or (target <= self._p0 < p):  # demand 0 empties fully
                mode = ValveMode.DECREASE
                p = self._toward_reservoir(p)
                if self._check and p > pm:
                    p = self._toward_inlet(p, pm)
                if p < target:  # never undershoot the demand within one step
                    p = target
            else:
                mode = ValveMode.HOLD
                if self._check and p > pm:
                    p = self._toward_inlet(p, pm)
        if p < self._p0:
            p = self._p0
        self.pressure_pa = p
        self.torque_nm = self.torque_gain_nm_per_pa * p  # Li eq. (18): T = 2 p_w A_w mu r
        self.valve_mode = mode

    def step(self, *, master_pressure_pa: float, command: Command) -> None:
        kind, value = _encode(command)
        self._step_encoded(kind, value, master_pressure_pa)


def _encode(command: Command) -> tuple[int, float]:
    if command is None:
        return _K_DRIVER, 0.0
    t = type(command)
    if t is PressureDemand:
        return _K_PRESSURE, command.pressure_pa  # type: ignore[union-attr]
    if t is TorqueDemand:
        return _K_TORQUE, command.torque_nm  # type: ignore[union-attr]
    if t is ValveCommand:
        return _K_VALVE, int(command.mode)  # type: ignore[union-attr]
    if t is ValveMode:
        return _K_VALVE, int(command)  # type: ignore[arg-type]
    raise _bad_command(command)


def _bad_command(command: object) -> ParameterError:
    return ParameterError(
        "command: must be None, PressureDemand, TorqueDemand, ValveCommand or ValveMode, "
        f"got {command!r}"
    )


# --------------------------------------------------------------------------------------------
# Float ring buffer (dead time of torque actuators)
# --------------------------------------------------------------------------------------------


class _FloatDelay:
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
        n = self.steps
        if not n:
            return value
        i = self._idx
        out = self._buf[i]
        self._buf[i] = value
        i += 1
        self._idx = 0 if i == n else i
        return out


# --------------------------------------------------------------------------------------------
# Torque actuators
# --------------------------------------------------------------------------------------------


class QuantisedTorqueActuator:
    """Mauer 1995 quantising actuator: the torque demand, clipped to [0, max], goes to the nearest
    of ``levels`` equally spaced levels (7 levels over 0-1500 N m by default) and reaches the wheel
    dead_time later (Mauer: ~35 ms, 7 samples of 5 ms). Attribute torque_nm."""

    __slots__ = ("params", "dt_s", "dead_time_s", "levels_nm", "_inv_step", "_top", "_delay", "torque_nm")

    def __init__(self, *, params: QuantiserParams | None = None, dt_s: float, dead_time_s: float = 0.035) -> None:
        self.params = QuantiserParams() if params is None else params
        if not isinstance(self.params, QuantiserParams):
            raise ParameterError(f"QuantisedTorqueActuator.params: must be a QuantiserParams, got {self.params!r}")
        self.dt_s = _check_dt("QuantisedTorqueActuator", dt_s)
        self.dead_time_s = _check_range("QuantisedTorqueActuator", "dead_time_s", dead_time_s, 0.0, 0.1, "s")
        n = self.params.levels
        tmax = self.params.max_torque_nm
        self.levels_nm: tuple[float, ...] = tuple(tmax * k / (n - 1) for k in range(n))  # Mauer sec. V-VI
        self._inv_step = (n - 1) / tmax
        self._top = n - 1
        self._delay = _FloatDelay(dead_time_steps(dead_time_s=self.dead_time_s, dt_s=self.dt_s))
        self.reset()

    @property
    def delay_steps(self) -> int:
        return self._delay.steps

    def reset(self) -> None:
        self._delay.reset()
        self.torque_nm = 0.0

    def quantise(self, torque_nm: float) -> float:
        """Nearest level to the demand (no delay)."""
        k = int(torque_nm * self._inv_step + 0.5) if torque_nm > 0.0 else 0
        if k > self._top:
            k = self._top
        return self.levels_nm[k]

    def step(self, *, torque_nm: float) -> None:
        self.torque_nm = self._delay.push(self.quantise(torque_nm))


class RegenerativeBrake:
    """Regenerative brake of Li et al. 2020 eq. (19): T_rb = exp(-tau1 s) / (tau2 s + 1) T_rb*.

    The reference, clipped to [0, max_torque_nm], is delayed by round(tau1 / dt) steps and then
    passes a first-order lag discretised exactly for a reference held over the step:
    T <- T + (1 - exp(-dt / tau2)) (T*_delayed - T). Attribute torque_nm."""

    __slots__ = ("params", "dt_s", "_alpha", "_max", "_delay", "torque_nm")

    def __init__(self, *, params: RegenParams | None = None, dt_s: float) -> None:
        self.params = RegenParams() if params is None else params
        if not isinstance(self.params, RegenParams):
            raise ParameterError(f"RegenerativeBrake.params: must be a RegenParams, got {self.params!r}")
        self.dt_s = _check_dt("RegenerativeBrake", dt_s)
        self._alpha = 1.0 - math.exp(-self.dt_s / self.params.time_constant_s)  # Li eq. (19), tau2
        self._max = self.params.max_torque_nm
        self._delay = _FloatDelay(dead_time_steps(dead_time_s=self.params.dead_time_s, dt_s=self.dt_s))  # tau1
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
    braking magnitude max(0, -T). The current is advanced exactly for V and w held over the step:
    i <- i_ss + (i - i_ss) exp(-dt R / L), i_ss = (V - Kb w) / R.

    step(voltage_v=..., wheel_speed_rad_s=...) drives the armature directly; step_torque(...)
    asks for a brake torque (clipped to [0, max_torque_nm]), delayed by dead_time_s, realised by
    the steady-state voltage V = -R T*/Km + Kb w (clipped to +-max_voltage_v), so the torque
    follows with the electrical time constant L/R (22.4 ms with Dash's values)."""

    __slots__ = ("params", "dt_s", "_a", "_r", "_kb", "_km", "_vmax", "_tmax", "_delay",
                 "current_a", "voltage_v", "motor_torque_nm", "brake_torque_nm")

    def __init__(self, *, params: ElectricMotorParams | None = None, dt_s: float, dead_time_s: float = 0.0) -> None:
        self.params = ElectricMotorParams() if params is None else params
        if not isinstance(self.params, ElectricMotorParams):
            raise ParameterError(f"ElectricMotorBrake.params: must be an ElectricMotorParams, got {self.params!r}")
        self.dt_s = _check_dt("ElectricMotorBrake", dt_s)
        dead = _check_range("ElectricMotorBrake", "dead_time_s", dead_time_s, 0.0, 0.1, "s")
        p = self.params
        self._a = math.exp(-self.dt_s * p.resistance_ohm / p.inductance_h)  # Dash eq. (17), exact ZOH
        self._r = p.resistance_ohm
        self._kb = p.back_emf_v_s_per_rad
        self._km = p.torque_constant_nm_per_a
        self._vmax = p.max_voltage_v
        self._tmax = p.max_torque_nm
        self._delay = _FloatDelay(dead_time_steps(dead_time_s=dead, dt_s=self.dt_s))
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

    def voltage_for_brake_torque_v(self, *, brake_torque_nm: float, wheel_speed_rad_s: float) -> float:
        """Steady state of Dash eq. (17) (dT/dt = 0) for T = -brake_torque_nm, unclipped."""
        return -self._r * brake_torque_nm / self._km + self._kb * wheel_speed_rad_s  # Dash eq. (17)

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


# --------------------------------------------------------------------------------------------
# Brake system
# --------------------------------------------------------------------------------------------


class _View(Sequence):
    """Read-only view of a per-wheel list (no copy)."""

    __slots__ = ("_d",)

    def __init__(self, data: list) -> None:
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


_MODE_OF = (ValveMode.DECREASE, ValveMode.HOLD, ValveMode.INCREASE)  # index: mode + 1


class _ModeView(_View):
    """Read-only view of the native per-wheel valve modes (int32 -1 / 0 / 1) as ValveMode."""

    __slots__ = ()

    def __getitem__(self, i):  # type: ignore[override]
        v = self._d[i]
        if isinstance(i, slice):
            return [_MODE_OF[x + 1] for x in v]
        return _MODE_OF[v + 1]

    def __iter__(self) -> Iterator:
        return (_MODE_OF[x + 1] for x in self._d)


def _front_flags(n_wheels: int) -> tuple[bool, ...]:
    """Which wheels brake with the front axle's parameters (a quarter car's one wheel does)."""
    return tuple(True if n_wheels == 1 else w < 2 for w in range(n_wheels))


def wheel_torque_gains(params: BrakeParams, *, n_wheels: int) -> tuple[float, ...]:
    """Brake torque per wheel-cylinder pressure of each wheel [N m/Pa] (Li eq. (18)): the
    calibration an ABS unit knows (BrakeSystem.torque_gain_nm_per_pa)."""
    return tuple((params.front if f else params.rear).torque_gain_nm_per_pa for f in _front_flags(n_wheels))


#: Use the native brake hydraulics where they apply (tests switch this off to get the reference).
NATIVE_BRAKES = True


def _native_brakes_lib():  # the configured library or None (said once per reason, shared with the plant)
    from abs_mj import native

    lib = native.load()
    if lib is None:
        native.warn_once(native.unavailable_reason() or "unknown reason", stacklevel=3)
    return lib


class BrakeSystem:
    """Master cylinder + proportioning + per-wheel actuator (+ optional regen), stepped at dt_s.

    step(dt_s=..., pedal=..., commands=[...], wheel_speed_rad_s=None): pedal is a fraction in
    [0, 1] or a PressureDemand for the master cylinder; commands has one entry per wheel (None,
    PressureDemand, TorqueDemand, ValveCommand or ValveMode). wheel_speed_rad_s (optional, per
    wheel) only matters for the electric motor's back-emf.

    Outputs (read-only per-wheel sequences): pressure_pa, torque_nm (>= 0, the plant applies the
    sign), valve_mode, hydraulic_torque_nm, regen_torque_nm; floats master_pressure_pa,
    front_pressure_pa, rear_pressure_pa; torque_gain_nm_per_pa per wheel.

    Actuator semantics:
    - hydraulic: each wheel is a HydraulicModulator behind the dead time (see its docstring). With
      regen (Li sec. 3.3 allocator, applied to the command as sent): a TorqueDemand T (or a
      PressureDemand, as T = gain p*) goes to regen alone when T <= T_rmax, else the hydraulics
      track T and regen fills T - T_hb (clipped to [0, T_rmax]); None and valve commands are
      hydraulic only (regen reference 0, as production cars drop regen under ABS).
    - quantised / electric_motor: the command is turned into a torque demand as sent (None ->
      gain * axle master pressure, i.e. brake-by-wire from the pedal; PressureDemand -> gain p*;
      ValveCommand INCREASE -> the driver's torque, DECREASE -> 0, HOLD -> the last demand) and
      reaches the actuator dead_time later. pressure_pa reports the equivalent pressure T / gain;
      valve_mode reports the sign of the torque change (or the valve command).
    """

    def __init__(self, params: BrakeParams | None = None, *, n_wheels: int = 4, dt_s: float) -> None:
        self.params = BrakeParams() if params is None else params
        if not isinstance(self.params, BrakeParams):
            raise ParameterError(f"BrakeSystem.params: must be a BrakeParams, got {self.params!r}")
        if n_wheels not in (1, 4):
            raise ParameterError(f"BrakeSystem.n_wheels: must be 1 or 4, got {n_wheels!r}")
        self.n_wheels = n_wheels
        self.dt_s = _check_dt("BrakeSystem", dt_s)
        p = self.params
        self.delay_steps = dead_time_steps(dead_time_s=p.dead_time_s, dt_s=self.dt_s)
        self._pedal = Pedal(params=p.pedal, dt_s=self.dt_s)
        self._is_front = _front_flags(n_wheels)
        axles = [p.front if f else p.rear for f in self._is_front]
        self.torque_gain_nm_per_pa: tuple[float, ...] = wheel_torque_gains(p, n_wheels=n_wheels)
        self._actuator = p.actuator
        self._mod_list: list[HydraulicModulator] = []
        self._quants: list[QuantisedTorqueActuator] = []
        self._motors: list[ElectricMotorBrake] = []
        self._regens: list[RegenerativeBrake | None] = [None] * n_wheels
        if p.actuator == "hydraulic":
            self._mod_list = [
                HydraulicModulator(params=p.modulator, axle=a, dt_s=self.dt_s, dead_time_s=p.dead_time_s) for a in axles
            ]
            if p.regen is not None:
                for w, front in enumerate(self._is_front):
                    if p.regen.axles == "all" or (p.regen.axles == "front") == front:
                        self._regens[w] = RegenerativeBrake(params=p.regen, dt_s=self.dt_s)
        elif p.actuator == "quantised":
            self._quants = [
                QuantisedTorqueActuator(params=p.quantiser, dt_s=self.dt_s, dead_time_s=p.dead_time_s)
                for _ in range(n_wheels)
            ]
        else:
            self._motors = [
                ElectricMotorBrake(params=p.motor, dt_s=self.dt_s, dead_time_s=p.dead_time_s) for _ in range(n_wheels)
            ]
        self._regen_max = p.regen.max_torque_nm if p.regen is not None else 0.0
        self._pressure = [0.0] * n_wheels
        self._torque = [0.0] * n_wheels
        self._hyd = [0.0] * n_wheels
        self._reg = [0.0] * n_wheels
        self._mode = [ValveMode.INCREASE] * n_wheels
        self._last_demand = [0.0] * n_wheels
        self.pressure_pa: Sequence[float] = _View(self._pressure)
        self.torque_nm: Sequence[float] = _View(self._torque)
        self.hydraulic_torque_nm: Sequence[float] = _View(self._hyd)
        self.regen_torque_nm: Sequence[float] = _View(self._reg)
        self.valve_mode: Sequence[ValveMode] = _View(self._mode)
        self._native: Any = None
        if p.actuator == "hydraulic" and p.regen is None and NATIVE_BRAKES:
            lib = _native_brakes_lib()
            if lib is not None:
                self._setup_native(lib)
        self.reset()

    # -- native fast path (issue 7) ---------------------------------------------------------------
    # For the hydraulic actuator without regen, step() runs Pedal.step and every wheel's
    # HydraulicModulator._step_encoded in C (abs_native.c, abs_brakes_step): one ctypes call per
    # step, bit-identical to the Python code, which stays the reference. The state then lives in
    # a BrakesStruct: pressure_pa, torque_nm, ... are views of its arrays; the Pedal and the
    # HydraulicModulator objects are refreshed from it when master_cylinder / _mods is read.

    def _setup_native(self, lib: Any) -> None:
        import ctypes

        from abs_mj import native

        n = self.n_wheels
        st = native.BrakesStruct()
        st.abi = native.ABI
        st.n_wheels = n
        ped = self._pedal
        st.ped_max, st.ped_up, st.ped_down = ped._max, ped._up, ped._down
        st.ped_ratio, st.ped_knee, st.ped_slope = ped._ratio, ped._knee, ped._slope
        rings = []
        for w, m in enumerate(self._mod_list):
            st.is_front[w] = 1 if self._is_front[w] else 0
            st.delay[w] = m.delay_steps
            st.check[w] = 1 if m._check else 0
            st.gain[w] = m.torque_gain_nm_per_pa
            st.inv_gain[w] = m._inv_gain
            st.p0[w] = m._p0
            st.band[w] = m._band
            st.qi[w], st.ci[w], st.ii[w] = m._qi, m._ci, m._ii
            st.qd[w], st.cd[w], st.id[w] = m._qd, m._cd, m._id
            kb = (ctypes.c_int32 * max(1, m.delay_steps))()
            vb = (ctypes.c_double * max(1, m.delay_steps))()
            st.kbuf[w] = ctypes.addressof(kb)
            st.vbuf[w] = ctypes.addressof(vb)
            rings.append((kb, vb))
        self._native = st
        self._native_rings = rings  # keeps the ring buffers alive
        self._native_addr = ctypes.addressof(st)
        self._native_step = lib.abs_brakes_step
        self._native_reset = lib.abs_brakes_reset
        self._native_step_n = lib.abs_brakes_step_n
        self._cmd_kind = (ctypes.c_int32 * n).from_buffer(st, native.BrakesStruct.cmd_kind.offset)
        self._cmd_value = (ctypes.c_double * n).from_buffer(st, native.BrakesStruct.cmd_value.offset)
        self._cmd_obj: Any = None  # the commands object last encoded (list or tuple)
        self._cmd_snap: Any = None  # a copy of its entries (list)

        def arr(name: str, ct: Any) -> Any:
            return (ct * n).from_buffer(st, getattr(native.BrakesStruct, name).offset)

        self.pressure_pa = _View(arr("pressure", ctypes.c_double))
        self.torque_nm = _View(arr("torque", ctypes.c_double))
        # numpy views of the same C arrays, for callers that copy whole rows (the recorder)
        self._pressure_np = np.frombuffer(self.pressure_pa._d, dtype=np.float64)
        self._torque_np = np.frombuffer(self.torque_nm._d, dtype=np.float64)
        self.hydraulic_torque_nm = _View(arr("hyd", ctypes.c_double))
        self.regen_torque_nm = _View(arr("reg", ctypes.c_double))
        self.valve_mode = _ModeView(arr("mode", ctypes.c_int32))

    def quiet_args(self, pedal: float | PressureDemand) -> tuple[int, float] | None:
        """(address of the C state, master-pressure target) for ``NativePlant.quiet_steps``, which
        repeats ``step`` with this pedal and the commands last given; None on the Python path."""
        if self._native is None:
            return None
        return self._native_addr, self._pedal.target_pa(pedal)

    def pressure_row_pa(self) -> Sequence[float]:
        """The wheel-cylinder pressures [Pa] as an array to copy from (a numpy view of the C state
        on the native path: one row copy instead of one element at a time; do not keep it)."""
        return self._pressure_np if self._native is not None else self._pressure

    def torque_row_nm(self) -> Sequence[float]:
        """The brake torques [N m] as an array to copy from (see :meth:`pressure_row_pa`)."""
        return self._torque_np if self._native is not None else self._torque

    @property
    def is_native(self) -> bool:
        """True when step() runs the native (C) hydraulics, False for the Python reference."""
        return self._native is not None

    def _sync_from_native(self) -> None:
        """Copy the native state into the Pedal and HydraulicModulator objects."""
        st = self._native
        ped = self._pedal
        ped.master_pressure_pa = st.master
        ped.front_pressure_pa = st.front
        ped.rear_pressure_pa = st.rear
        for w, m in enumerate(self._mod_list):
            m.pressure_pa = st.pressure[w]
            m.torque_nm = st.hyd[w]
            m.valve_mode = _MODE_OF[st.mode[w] + 1]
            m._idx = st.idx[w]
            kb, vb = self._native_rings[w]
            for i in range(m.delay_steps):
                m._kbuf[i] = kb[i]
                m._vbuf[i] = vb[i]

    @property
    def master_cylinder(self) -> Pedal:
        if self._native is not None:
            self._sync_from_native()
        return self._pedal

    @property
    def _mods(self) -> list[HydraulicModulator]:
        if self._native is not None:
            self._sync_from_native()
        return self._mod_list

    def _encode_native(self, commands: Sequence[Command], target: float) -> None:
        """Encode commands into the native command buffer. On an invalid entry, step what the
        Python path steps before it raises (the pedal and the wheels before it), then raise."""
        kinds = self._cmd_kind
        vals = self._cmd_value
        for w in range(self.n_wheels):
            c = commands[w]
            if c is None:
                kinds[w] = _K_DRIVER
                vals[w] = 0.0
                continue
            t = type(c)
            if t is PressureDemand:
                kinds[w] = _K_PRESSURE
                vals[w] = c.pressure_pa
            elif t is TorqueDemand:
                kinds[w] = _K_TORQUE
                vals[w] = c.torque_nm
            elif t is ValveCommand:
                kinds[w] = _K_VALVE
                vals[w] = c.mode
            elif t is ValveMode:
                kinds[w] = _K_VALVE
                vals[w] = c
            else:
                self._cmd_obj = None  # the buffer is half new: encode again next step
                self._native_step_n(self._native_addr, target, w)
                raise _bad_command(c)
        t = type(commands)
        if t is list:
            self._cmd_obj = commands
            self._cmd_snap = commands.copy()
        elif t is tuple:
            self._cmd_obj = commands
            self._cmd_snap = None
        else:
            self._cmd_obj = None

    @property
    def master_pressure_pa(self) -> float:
        if self._native is not None:
            return self._native.master
        return self._pedal.master_pressure_pa

    @property
    def front_pressure_pa(self) -> float:
        if self._native is not None:
            return self._native.front
        return self._pedal.front_pressure_pa

    @property
    def rear_pressure_pa(self) -> float:
        if self._native is not None:
            return self._native.rear
        return self._pedal.rear_pressure_pa

    def reset(self) -> None:
        self._pedal.reset()
        for m in self._mod_list:
            m.reset()
        for q in self._quants:
            q.reset()
        for e in self._motors:
            e.reset()
        for r in self._regens:
            if r is not None:
                r.reset()
        mods = self._mod_list
        for w in range(self.n_wheels):
            self._pressure[w] = mods[w].pressure_pa if mods else 0.0
            self._torque[w] = mods[w].torque_nm if mods else 0.0
            self._hyd[w] = self._torque[w] if mods else 0.0
            self._reg[w] = 0.0
            self._mode[w] = ValveMode.INCREASE
            self._last_demand[w] = 0.0
        if self._native is not None:
            self._native_reset(self._native_addr)
            self._cmd_obj = None

    def step(
        self,
        *,
        dt_s: float,
        pedal: float | PressureDemand,
        commands: Sequence[Command],
        wheel_speed_rad_s: Sequence[float] | None = None,
    ) -> None:
        if dt_s != self.dt_s and abs(dt_s - self.dt_s) > 1e-9 * self.dt_s:
            raise ParameterError(f"BrakeSystem.step dt_s: must equal the constructor's dt_s={self.dt_s!r}, got {dt_s!r}")
        n = self.n_wheels
        if len(commands) != n:
            raise ParameterError(f"BrakeSystem.step commands: must have {n} entries (one per wheel), got {len(commands)}")
        ped = self._pedal
        if self._native is not None:
            target = ped.target_pa(pedal)  # Pedal.step's target in Python, the rest in C
            # Commands are encoded only when they change: the same tuple, or the same list holding
            # the same (immutable) entries, identity for identity, needs no new encoding.
            s = self._cmd_snap
            if commands is not self._cmd_obj or (s is not None and not (
                    (commands[0] is s[0] and commands[1] is s[1] and commands[2] is s[2] and commands[3] is s[3])
                    if n == 4 else all(a is b for a, b in zip(commands, s)))):
                self._encode_native(commands, target)
            self._native_step(self._native_addr, target)
            return
        ped.step(demand=pedal)
        pf = ped.front_pressure_pa
        pr = ped.rear_pressure_pa
        is_front = self._is_front
        gains = self.torque_gain_nm_per_pa
        act = self._actuator
        pressure = self._pressure
        torque = self._torque
        modes = self._mode
        for w in range(n):
            c = commands[w]
            # --- encode the command (no allocation) ---
            if c is None:
                kind = _K_DRIVER
                val = 0.0
            else:
                t = type(c)
                if t is PressureDemand:
                    kind = _K_PRESSURE
                    val = c.pressure_pa
                elif t is TorqueDemand:
                    kind = _K_TORQUE
                    val = c.torque_nm
                elif t is ValveCommand:
                    kind = _K_VALVE
                    val = c.mode
                elif t is ValveMode:
                    kind = _K_VALVE
                    val = c
                else:
                    raise _bad_command(c)
            pa = pf if is_front[w] else pr
            if act == "hydraulic":
                m = self._mod_list[w]
                r = self._regens[w]
                if r is None:
                    m._step_encoded(kind, val, pa)
                    th = m.torque_nm
                    tr = 0.0
                else:
                    ref = 0.0
                    if kind == _K_PRESSURE or kind == _K_TORQUE:
                        total = val if kind == _K_TORQUE else val * gains[w]
                        if total <= self._regen_max:  # Li sec. 3.3: regen alone
                            ref = total
                            kind = _K_PRESSURE
                            val = 0.0
                        else:  # Li sec. 3.3: hydraulics track T, regen fills T - T_hb
                            ref = total - m.torque_nm
                            kind = _K_TORQUE
                            val = total
                    m._step_encoded(kind, val, pa)
                    r.step(torque_nm=ref)
                    th = m.torque_nm
                    tr = r.torque_nm
                pressure[w] = m.pressure_pa
                self._hyd[w] = th
                self._reg[w] = tr
                torque[w] = th + tr  # Li eq. (20): T_b = T_rb + T_hb
                modes[w] = m.valve_mode
            else:
                g = gains[w]
                if kind == _K_DRIVER:
                    dem = g * pa
                elif kind == _K_TORQUE:
                    dem = val
                elif kind == _K_PRESSURE:
                    dem = g * val
                elif val > 0:
                    dem = g * pa
                elif val < 0:
                    dem = 0.0
                else:
                    dem = self._last_demand[w]
                self._last_demand[w] = dem
                old = torque[w]
                if act == "quantised":
                    q = self._quants[w]
                    q.step(torque_nm=dem)
                    tq = q.torque_nm
                else:
                    e = self._motors[w]
                    e.step_torque(torque_nm=dem, wheel_speed_rad_s=0.0 if wheel_speed_rad_s is None else wheel_speed_rad_s[w])
                    tq = e.brake_torque_nm
                torque[w] = tq
                self._hyd[w] = 0.0
                self._reg[w] = 0.0
                pressure[w] = tq / g
                if kind == _K_VALVE:
                    modes[w] = val
                elif tq > old:
                    modes[w] = ValveMode.INCREASE
                elif tq < old:
                    modes[w] = ValveMode.DECREASE
                else:
                    modes[w] = ValveMode.HOLD


# --------------------------------------------------------------------------------------------
# make_brakes: build BrakeParams from a TOML-like mapping
# --------------------------------------------------------------------------------------------

_SECTIONS: dict[str, type] = {
    "pedal": PedalParams,
    "front": AxleBrakeParams,
    "rear": AxleBrakeParams,
    "modulator": ModulatorParams,
    "regen": RegenParams,
    "quantiser": QuantiserParams,
    "motor": ElectricMotorParams,
}
_TOP_SCALARS = ("dead_time_s", "actuator")

# Edge spellings: a field "<x>_pa" may be given as "<x>_bar", "<x>_pa_per_s" as "<x>_bar_per_s",
# "<x>_s" as "<x>_ms", "<x>_m2" as "<x>_cm2".
_ALIASES = (("_pa_per_s", "_bar_per_s", BAR_PA), ("_pa", "_bar", BAR_PA), ("_s", "_ms", 1.0e-3), ("_m2", "_cm2", 1.0e-4))


def _spellings(field_names: Sequence[str]) -> dict[str, tuple[str, float]]:
    """Map every accepted spec key to (field name, factor to SI)."""
    out: dict[str, tuple[str, float]] = {}
    for name in field_names:
        out[name] = (name, 1.0)
        for si, edge, factor in _ALIASES:
            if name.endswith(si):
                out[name[: -len(si)] + edge] = (name, factor)
                break
    return out


def _convert_table(
    table: Any, names: Sequence[str], path: str, prefix: str
) -> dict[str, Any]:
    if not isinstance(table, Mapping):
        raise ParameterError(f"{prefix}{path}: must be a table (mapping), got {table!r}")
    spell = _spellings(names)
    kw: dict[str, Any] = {}
    for key, value in table.items():
        if key not in spell:
            raise ParameterError(
                f"{prefix}{path}.{key}: unknown key; allowed keys: {', '.join(sorted(spell))}"
            )
        name, factor = spell[key]
        if name in kw:
            raise ParameterError(f"{prefix}{path}.{key}: '{name}' is given twice (in two units)")
        if factor != 1.0:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"{prefix}{path}.{key}: must be a number, got {value!r}")
            value = value * factor
        kw[name] = value
    return kw


def make_brakes(spec: Mapping[str, Any], *, where: str = "") -> BrakeParams:
    """Build BrakeParams from a TOML-like mapping (e.g. the ``[brakes]`` table of a scenario).

    Keys: ``actuator`` ("hydraulic" | "quantised" | "electric_motor"), ``dead_time_s`` (or
    ``dead_time_ms``), and tables ``pedal``, ``front``, ``rear``, ``modulator``, ``regen``
    (present -> regen on; ``regen = false`` -> off), ``quantiser``, ``motor`` whose keys are the
    fields of the matching *Params class; a ``*_pa`` field may be given in bar as ``*_bar``,
    ``*_pa_per_s`` as ``*_bar_per_s``, ``*_s`` as ``*_ms``, ``*_m2`` as ``*_cm2``. Unknown keys
    and out-of-range values raise ParameterError naming ``where``, the key and the allowed values.
    Missing keys take the defaults; an axle table may give any subset of its fields.
    """
    prefix = f"{where}: " if where else ""
    root = "brakes"
    if not isinstance(spec, Mapping):
        raise ParameterError(f"{prefix}{root}: must be a table (mapping), got {spec!r}")
    allowed_top = sorted(set(_spellings(_TOP_SCALARS)) | set(_SECTIONS))
    for key in spec:
        if key not in allowed_top:
            raise ParameterError(f"{prefix}{root}.{key}: unknown key; allowed keys: {', '.join(allowed_top)}")
    top_table = {k: v for k, v in spec.items() if k not in _SECTIONS}
    kwargs = _convert_table(top_table, _TOP_SCALARS, root, prefix)
    top_keys = _spec_keys(top_table, _TOP_SCALARS)
    for section, cls in _SECTIONS.items():
        if section not in spec:
            continue
        table = spec[section]
        path = f"{root}.{section}"
        if section == "regen" and isinstance(table, bool):
            kwargs["regen"] = RegenParams() if table else None
            continue
        names = [f.name for f in fields(cls)]
        kw = _convert_table(table, names, path, prefix)
        try:
            if cls is AxleBrakeParams:
                base = default_front_axle() if section == "front" else default_rear_axle()
                kwargs[section] = replace(base, **kw)
            else:
                kwargs[section] = cls(**kw)
        except ParameterError as err:
            raise _spec_error(err, prefix, path, _spec_keys(table, names)) from None
    try:
        return BrakeParams(**kwargs)
    except ParameterError as err:
        raise _spec_error(err, prefix, root, top_keys) from None


def _spec_keys(table: Mapping[str, Any], names: Sequence[str]) -> dict[str, str]:
    """field name -> the key the spec used for it."""
    spell = _spellings(names)
    return {spell[key][0]: key for key in table if key in spell}


def _spec_error(err: ParameterError, prefix: str, path: str, keys: Mapping[str, str]) -> ParameterError:
    fname = getattr(err, "field", None)
    if fname is None:
        return ParameterError(f"{prefix}{path}: {err}")
    key = keys.get(fname, fname)
    reason = getattr(err, "reason", str(err))
    where = f"{path}.{key}" if key == fname else f"{path}.{key} (as {fname})"
    new = ParameterError(f"{prefix}{where}: {reason}")
    new.reason = reason  # type: ignore[attr-defined]
    new.field = fname  # type: ignore[attr-defined]
    return new
