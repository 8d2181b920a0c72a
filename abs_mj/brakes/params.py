"""Brake parameters (SI units: Pa, N m, s, V, A; pressures are gauge) and their defaults.

Where the default figures come from: docs/brakes.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from abs_mj.validation import check_bool, check_int, check_range, param_error, shown

BAR_PA = 1.0e5  # 1 bar in Pa: Li et al. 2020 eq. (17) is written in bar
PA_TO_BAR = 1.0e-5
_KGF_M_PER_A_TO_NM_PER_A = 9.80665  # 1 kgf m = 9.80665 N m (Dash Table 1 gives Kt in "m-kg/amp")

ACTUATORS = ("hydraulic", "quantised", "electric_motor")
REGEN_AXLES = ("front", "rear", "all")


def check_dt(owner: str, dt_s: object) -> float:
    """The physics step [s], in (0, 0.05]."""
    return check_range(owner, "dt_s", dt_s, 0.0, 0.05, "s", lo_open=True)


def dead_time_steps(*, dead_time_s: float, dt_s: float) -> int:
    """Number of whole physics steps a command is delayed: round(dead_time_s / dt_s)."""
    return int(round(dead_time_s / dt_s))


@dataclass(frozen=True)
class PedalParams:
    """Master cylinder and front/rear proportioning valve.

    max_pressure_pa: full-pedal master pressure [Pa] (150 bar); apply / release rates [Pa/s]
    (full pressure in 0.25 s / 0.1 s); rear axle inlet = rear_ratio * (p below knee_pressure_pa,
    knee + knee_slope (p - knee) above it); knee_slope = 1 means no valve.
    """

    max_pressure_pa: float = 150.0 * BAR_PA
    apply_rate_pa_per_s: float = 150.0 * BAR_PA / 0.25
    release_rate_pa_per_s: float = 150.0 * BAR_PA / 0.10
    rear_ratio: float = 1.0
    knee_pressure_pa: float = 30.0 * BAR_PA
    knee_slope: float = 0.3

    def __post_init__(self) -> None:
        o = "PedalParams"
        check_range(o, "max_pressure_pa", self.max_pressure_pa, 10 * BAR_PA, 300 * BAR_PA, "Pa")
        check_range(
            o, "apply_rate_pa_per_s", self.apply_rate_pa_per_s, 0.0, 1.0e10, "Pa/s", lo_open=True
        )
        check_range(
            o,
            "release_rate_pa_per_s",
            self.release_rate_pa_per_s,
            0.0,
            1.0e10,
            "Pa/s",
            lo_open=True,
        )
        check_range(o, "rear_ratio", self.rear_ratio, 0.0, 1.0, lo_open=True)
        check_range(
            o,
            "knee_pressure_pa",
            self.knee_pressure_pa,
            0.0,
            self.max_pressure_pa,
            "Pa (0 .. max_pressure_pa)",
        )
        check_range(
            o, "knee_slope", self.knee_slope, 0.0, 1.0, "(1 = no proportioning valve)", lo_open=True
        )


@dataclass(frozen=True)
class AxleBrakeParams:
    """Disc brake of one wheel of an axle: Li eq. (18), T = 2 p_w A_w mu_pad r_eff."""

    piston_area_m2: float
    pad_mu: float
    effective_radius_m: float

    def __post_init__(self) -> None:
        o = "AxleBrakeParams"
        check_range(o, "piston_area_m2", self.piston_area_m2, 0.0, 0.01, "m^2", lo_open=True)
        check_range(o, "pad_mu", self.pad_mu, 0.0, 1.0, lo_open=True)
        check_range(o, "effective_radius_m", self.effective_radius_m, 0.0, 0.3, "m", lo_open=True)

    @property
    def torque_gain_nm_per_pa(self) -> float:
        """dT/dp = 2 A_w mu_pad r_eff [N m / Pa]."""
        return 2.0 * self.piston_area_m2 * self.pad_mu * self.effective_radius_m  # Li eq. (18)


def default_front_axle() -> AxleBrakeParams:
    """Front disc of a mid-size car: 57 mm piston, pad mu 0.38, r_eff 0.125 m (24.2 N m/bar)."""
    return AxleBrakeParams(
        piston_area_m2=math.pi * 0.057**2 / 4.0, pad_mu=0.38, effective_radius_m=0.125
    )


def default_rear_axle() -> AxleBrakeParams:
    """Rear disc: 38 mm piston, pad mu 0.38, r_eff 0.11 m (9.5 N m/bar)."""
    return AxleBrakeParams(
        piston_area_m2=math.pi * 0.038**2 / 4.0, pad_mu=0.38, effective_radius_m=0.11
    )


@dataclass(frozen=True)
class ModulatorParams:
    """Inlet/outlet valve modulator of one wheel (Li et al. 2020 eq. (16)-(17)).

    increase_coeff / decrease_coeff [bar^(1-n)/s] and the exponents are eq. (17) with pressures in
    bar; reservoir_pressure_pa is Li's p0 [Pa, gauge]. demand_band_pa [Pa]: hold band around a
    PressureDemand. check_valve: the inlet's parallel check valve returns fluid to the master at
    the inlet rate of eq. (17) whenever p_w exceeds the inlet pressure, even with the inlet closed.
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
        check_range(
            o, "increase_coeff", self.increase_coeff, 0.0, 1.0e4, "bar^(1-n)/s", lo_open=True
        )
        check_range(
            o, "increase_exponent", self.increase_exponent, 0.0, 1.0, lo_open=True, hi_open=True
        )
        check_range(
            o, "decrease_coeff", self.decrease_coeff, 0.0, 1.0e4, "bar^(1-n)/s", lo_open=True
        )
        check_range(
            o, "decrease_exponent", self.decrease_exponent, 0.0, 1.0, lo_open=True, hi_open=True
        )
        check_range(o, "reservoir_pressure_pa", self.reservoir_pressure_pa, 0.0, 5 * BAR_PA, "Pa")
        check_range(o, "demand_band_pa", self.demand_band_pa, 0.0, 10 * BAR_PA, "Pa")
        check_bool(o, "check_valve", self.check_valve)


@dataclass(frozen=True)
class QuantiserParams:
    """Mauer 1995 quantising actuator (sec. V-VI): ``levels`` equally spaced torque levels over
    0..max_torque_nm [N m] (7 levels, 0, 250, ..., 1500 N m); a demand goes to the nearest level
    (ties up)."""

    levels: int = 7  # Mauer 1995, sec. V
    max_torque_nm: float = 1500.0  # Mauer 1995, sec. VI

    def __post_init__(self) -> None:
        check_int("QuantiserParams", "levels", self.levels, 2, 1024)
        check_range(
            "QuantiserParams", "max_torque_nm", self.max_torque_nm, 0.0, 1.0e4, "N m", lo_open=True
        )


@dataclass(frozen=True)
class RegenParams:
    """Regenerative brake, Li et al. 2020 eq. (19): T_rb / T_rb* = exp(-tau1 s) / (tau2 s + 1).

    dead_time_s = tau1 [s] and time_constant_s = tau2 [s] (Li Table 1); max_torque_nm: T_rmax per
    wheel [N m] (not in Li: an assumed figure); axles: "front", "rear" or "all".
    """

    dead_time_s: float = 0.02  # Li Table 1, tau1
    time_constant_s: float = 0.01  # Li Table 1, tau2
    max_torque_nm: float = 400.0
    axles: str = "front"

    def __post_init__(self) -> None:
        o = "RegenParams"
        check_range(o, "dead_time_s", self.dead_time_s, 0.0, 0.2, "s")
        check_range(o, "time_constant_s", self.time_constant_s, 0.0, 1.0, "s", lo_open=True)
        check_range(o, "max_torque_nm", self.max_torque_nm, 0.0, 1.0e4, "N m")
        if self.axles not in REGEN_AXLES:
            raise param_error(
                o, "axles", f"must be one of {', '.join(REGEN_AXLES)}, got {self.axles!r}"
            )


@dataclass(frozen=True)
class ElectricMotorParams:
    """DC motor brake actuator of Dash & Subudhi 2012, eq. (17) and Table 1.

    Eq. (17): V = (L/Km) dT_b/dt + (R/Km) T_b + Kb w_w with T_b = Km i_a. Table 1: L [H], R [ohm],
    Kb [V s/rad], Kt 0.2073 "m-kg/amp" read as kgf m/A (2.033 N m/A; docs/brakes.md says why).
    max_torque_nm 2000 N m (Dash sec. V); max_voltage_v [V] is not in Dash (300 V assumed).
    """

    inductance_h: float = 0.0028  # Dash Table 1
    resistance_ohm: float = 0.125  # Dash Table 1
    back_emf_v_s_per_rad: float = 2.2  # Dash Table 1
    torque_constant_nm_per_a: float = 0.2073 * _KGF_M_PER_A_TO_NM_PER_A  # Dash Table 1 (kgf m/A)
    max_voltage_v: float = 300.0
    max_torque_nm: float = 2000.0  # Dash sec. V

    def __post_init__(self) -> None:
        o = "ElectricMotorParams"
        check_range(o, "inductance_h", self.inductance_h, 0.0, 1.0, "H", lo_open=True)
        check_range(o, "resistance_ohm", self.resistance_ohm, 0.0, 100.0, "ohm", lo_open=True)
        check_range(o, "back_emf_v_s_per_rad", self.back_emf_v_s_per_rad, 0.0, 100.0, "V s/rad")
        check_range(
            o,
            "torque_constant_nm_per_a",
            self.torque_constant_nm_per_a,
            0.0,
            100.0,
            "N m/A",
            lo_open=True,
        )
        check_range(o, "max_voltage_v", self.max_voltage_v, 0.0, 1.0e4, "V", lo_open=True)
        check_range(o, "max_torque_nm", self.max_torque_nm, 0.0, 1.0e4, "N m", lo_open=True)

    @property
    def time_constant_s(self) -> float:
        """Electrical time constant L / R [s]."""
        return self.inductance_h / self.resistance_ohm


@dataclass(frozen=True)
class BrakeParams:
    """Everything a BrakeSystem needs.

    dead_time_s: command transport delay to the wheel actuator [s], 0-0.1 (Mauer: 35 ms).
    actuator: "hydraulic" (Li modulator), "quantised" (Mauer) or "electric_motor" (Dash).
    regen: optional RegenerativeBrake blended with the hydraulics (Li), hydraulic actuator only.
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
                raise param_error(o, name, f"must be a {cls.__name__}, got {getattr(self, name)!r}")
        check_range(o, "dead_time_s", self.dead_time_s, 0.0, 0.1, "s")
        if self.actuator not in ACTUATORS:
            raise param_error(
                o, "actuator", f"must be one of {', '.join(ACTUATORS)}, got {shown(self.actuator)}"
            )
        if self.regen is not None:
            if not isinstance(self.regen, RegenParams):
                raise param_error(o, "regen", f"must be a RegenParams or None, got {self.regen!r}")
            if self.actuator != "hydraulic":
                raise param_error(
                    o,
                    "regen",
                    "is only allowed with actuator 'hydraulic' (Li blending), "
                    f"got actuator {self.actuator!r}",
                )


def front_flags(n_wheels: int) -> tuple[bool, ...]:
    """Which wheels brake with the front axle's parameters (a quarter car's one wheel does).
    Wheel order of 4 wheels: front left, front right, rear left, rear right."""
    return tuple(True if n_wheels == 1 else w < 2 for w in range(n_wheels))


def wheel_torque_gains(params: BrakeParams, *, n_wheels: int) -> tuple[float, ...]:
    """Brake torque per wheel-cylinder pressure of each wheel [N m/Pa] (Li eq. (18)): the
    calibration an ABS unit knows (BrakeSystem.torque_gain_nm_per_pa)."""
    return tuple(
        (params.front if f else params.rear).torque_gain_nm_per_pa for f in front_flags(n_wheels)
    )
