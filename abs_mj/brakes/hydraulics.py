"""Hydraulic brakes: pedal and master cylinder, front/rear proportioning, and the inlet/outlet
valve modulator of one wheel (Li et al. 2020 eq. (16)-(18)). Pressures in Pa (gauge), time in s.

The valve law, eq. (17), is Li's calibration in bar; docs/brakes.md says why bar and how it is
stepped exactly.
"""

from __future__ import annotations

from abs_mj.brakes.params import (
    BAR_PA,
    PA_TO_BAR,
    AxleBrakeParams,
    ModulatorParams,
    PedalParams,
    check_dt,
    dead_time_steps,
    default_front_axle,
)
from abs_mj.errors import ParameterError
from abs_mj.interfaces import (
    KIND_DRIVER,
    KIND_PRESSURE,
    KIND_VALVE,
    Command,
    PressureDemand,
    ValveMode,
    encode_command,
)
from abs_mj.validation import check_range


def proportioned_pressure_pa(params: PedalParams, *, master_pressure_pa: float) -> float:
    """Rear-axle inlet pressure [Pa] for a master pressure: rear_ratio times the knee-point valve
    output (p below the knee, p_knee + slope (p - p_knee) above it)."""
    p = master_pressure_pa
    k = params.knee_pressure_pa
    if p > k:
        p = k + params.knee_slope * (p - k)
    return params.rear_ratio * p


class Pedal:
    """Pedal + master cylinder: a rate-limited ramp of master pressure [Pa] to the driver's target,
    and the front (= master) and rear (proportioned) axle inlet pressures [Pa]."""

    __slots__ = (
        "params",
        "dt_s",
        "_max",
        "_up",
        "_down",
        "_ratio",
        "_knee",
        "_slope",
        "master_pressure_pa",
        "front_pressure_pa",
        "rear_pressure_pa",
    )

    def __init__(self, *, params: PedalParams | None = None, dt_s: float) -> None:
        self.params = PedalParams() if params is None else params
        if not isinstance(self.params, PedalParams):
            raise ParameterError(f"Pedal.params: must be a PedalParams, got {self.params!r}")
        self.dt_s = check_dt("Pedal", dt_s)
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
            raise ParameterError(
                f"pedal: must be a fraction in [0, 1] or a PressureDemand, got {demand!r}"
            )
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


class HydraulicModulator:
    """Inlet/outlet valve pair of one wheel (Li et al. 2020 eq. (16)-(17)) behind an optional
    command dead time [s], and the wheel torque of eq. (18).

    step(master_pressure_pa=..., command=...) applies the command sent dead_time earlier
    (commands sent before the first one count as None). Command handling:
    - None: inlet open to the master (the wheel follows the master through the open inlet);
    - ValveCommand / ValveMode: applied directly;
    - PressureDemand: INCREASE below p* - band (only when p_w < p_m), DECREASE above p* + band
      (or above p0 when p* <= p0), HOLD inside the band; a step never passes p*;
    - TorqueDemand: converted to p* = T / torque_gain_nm_per_pa.
    Pressure never rises above the inlet (master) pressure through the inlet and never falls below
    p0. Attributes: pressure_pa [Pa], torque_nm [N m], valve_mode.
    """

    __slots__ = (
        "params",
        "axle",
        "dt_s",
        "dead_time_s",
        "delay_steps",
        "torque_gain_nm_per_pa",
        "_inv_gain",
        "_p0",
        "_band",
        "_check",
        "_qi",
        "_ci",
        "_ii",
        "_qd",
        "_cd",
        "_id",
        "_kbuf",
        "_vbuf",
        "_idx",
        "pressure_pa",
        "torque_nm",
        "valve_mode",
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
            raise ParameterError(
                f"HydraulicModulator.params: must be a ModulatorParams, got {self.params!r}"
            )
        if not isinstance(self.axle, AxleBrakeParams):
            raise ParameterError(
                f"HydraulicModulator.axle: must be an AxleBrakeParams, got {self.axle!r}"
            )
        self.dt_s = check_dt("HydraulicModulator", dt_s)
        self.dead_time_s = check_range(
            "HydraulicModulator", "dead_time_s", dead_time_s, 0.0, 0.1, "s"
        )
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
        self._kbuf = [KIND_DRIVER] * n
        self._vbuf = [0.0] * n
        self.reset()

    def reset(self, *, pressure_pa: float | None = None) -> None:
        """Pressure back to p0 (or ``pressure_pa``), dead-time buffer filled with None."""
        p = (
            self._p0
            if pressure_pa is None
            else check_range(
                "HydraulicModulator.reset", "pressure_pa", pressure_pa, self._p0, 1.0e9, "Pa"
            )
        )
        self.pressure_pa = p
        self.torque_nm = self.torque_gain_nm_per_pa * p  # Li eq. (18)
        self.valve_mode = ValveMode.INCREASE
        for i in range(self.delay_steps):
            self._kbuf[i] = KIND_DRIVER
            self._vbuf[i] = 0.0
        self._idx = 0

    def _toward_inlet(self, p: float, pm: float) -> float:
        """Flow through the inlet (or its check valve) over one step, exact solution of Li eq. (17)
        'increasing': d(pm - pw)/dt = -37.5416 (pm - pw)^0.59 in bar; for pw > pm the same orifice
        law with |pm - pw| returns fluid to the master. Never crosses pm."""
        e = pm - p
        if e > 0.0:
            x = (e * PA_TO_BAR) ** self._qi - self._ci  # Li eq. (17), integrated over dt
            q = pm - x**self._ii * BAR_PA if x > 0.0 else pm
            return pm if q <= p else q  # no representable progress: gap below float resolution
        if e < 0.0:
            x = (-e * PA_TO_BAR) ** self._qi - self._ci  # Li eq. (17), reverse flow
            q = pm + x**self._ii * BAR_PA if x > 0.0 else pm
            return pm if q >= p else q
        return p

    def _toward_reservoir(self, p: float) -> float:
        """Outlet open over one step, exact solution of Li eq. (17) 'decreasing':
        d(pw - p0)/dt = -38.3128 (pw - p0)^0.93 in bar. Never goes below p0."""
        p0 = self._p0
        e = p - p0
        if e > 0.0:
            x = (e * PA_TO_BAR) ** self._qd - self._cd  # Li eq. (17), integrated over dt
            q = p0 + x**self._id * BAR_PA if x > 0.0 else p0
            # The tail below one ulp of p can last many steps: a step without representable
            # progress means the gap is below float resolution, so snap to p0.
            return p0 if q >= p else q
        return p0

    def _step_encoded(self, kind: int, value: float, pm: float) -> None:
        """One step with an encoded command (``abs_mj.interfaces.encode_command``) and the inlet
        pressure pm [Pa]; the native twin (abs_native.c) ports this line by line."""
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
        if kind == KIND_DRIVER:
            mode = ValveMode.INCREASE
            p = self._toward_inlet(p, pm)
        elif kind == KIND_VALVE:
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
            target = value if kind == KIND_PRESSURE else value * self._inv_gain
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
        kind, value = encode_command(command)
        self._step_encoded(kind, value, master_pressure_pa)
