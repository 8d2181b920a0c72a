"""Independent reference for plant proof (4): the rigid quarter car integrated by scipy.

The same continuous equations as the MuJoCo quarter car (``models/quarter_car_rigid.xml`` with the
per-wheel force law of ``abs_mj.tyre_force``), written out again here and integrated with
``scipy.integrate.solve_ivp`` at tight tolerances. Nothing of ``abs_mj.plant`` or ``abs_mj.sim`` is
used: only the pure friction-law functions (``abs_mj.tyre`` curves, ``slip_limit``,
``SurfaceConstants``, ``rolling_resistance_moment``, ``drag_force``), which *are* the equations.

States: x [m], v [m/s] (travel of the whole quarter car, mass m = body + wheel), omega [rad/s]
(wheel spin), u [m] (longitudinal contact-patch deflection). Flat road, no suspension, so the tyre
load is constant, Fz = m g (the MuJoCo car's heave on the tyre spring changes Fz by < 0.01 %):

    dx/dt     = v
    m dv/dt   = Fx - D(|v|) sign(v)                                   (aero drag, ``drag_force``)
    J domega/dt = -R Fx + M_rr(omega) - T(t) sign(omega)             (rolling resistance, brake)
    du/dt     = (v - omega R) - max(|v|, |omega R|, V_low) / sigma_x * u   (Pacejka 2012, 7.2)
    Fx        = -mu(s) Fz  [ - c(|v|) (v - omega R), capped at mu_peak Fz, when |v| < V_low ]
    s         = u / sigma_x,  |s| <= slip_limit(|v|)            (c = (1 - |v|/V_low) k_d Fz)

Two non-smooth parts are treated as a hybrid system with solve_ivp events, not smoothed:

* Dry (Coulomb) brake friction. While omega != 0 the brake gives -T sign(omega). When omega
  reaches 0 and the rest of the wheel torque tau = -R Fx + M_rr(0) satisfies |tau| <= T(t), the
  wheel sticks: a locked mode with omega = 0 held, left when |tau| rises above T(t). This is what
  MuJoCo's frictionloss constraint on the spin joint does (up to its softness).
* The slip limit. The plant clips the stored deflection to |u| <= slip_limit(|v|) sigma_x after
  each step; in continuous time that is a sweeping process: u follows its ODE inside the bound and
  is carried by the bound (du/dt = d(bound)/dt) while the ODE points outwards. A clamped mode with
  events for entering and leaving it.

The brake torque T(t) is an *input*: the MuJoCo run's recorded brake torque (the output of the
brake hydraulics, which the wheel does not feed back into without a controller), interpolated.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from abs_mj.tyre import FrictionModel
from abs_mj.tyre_force import (
    AeroParams,
    SurfaceConstants,
    TyreParams,
    drag_force,
    rolling_resistance_moment,
    slip_limit,
)

#: Li, Du, Li 2020 Table 1 (and ``models/quarter_car_rigid.xml``): travelling mass m = 400 kg
#: (body 399 kg + wheel 1 kg), wheel inertia J = 1 kg m^2; g as in the model's <option>.
LI_MASS_KG = 400.0
LI_WHEEL_INERTIA_KGM2 = 1.0
GRAVITY_MPS2 = 9.81

#: Hysteresis of the slip-limit mode switches [m/s of deflection rate]: u leaves the bound only
#: when the free ODE points inwards by more than this (an exact 0, e.g. a locked wheel at speed
#: whose u has relaxed to sigma_x, would otherwise switch modes forever). Its effect on u is of
#: order 1e-9 m.
RATE_TOL_MPS = 1e-9


@dataclass(frozen=True)
class QuarterCar:
    """Parameters of the rigid quarter car and its tyre on one uniform surface."""

    surface: FrictionModel
    radius_m: float
    """R: the loaded rolling radius (constant: flat road, constant load)."""
    tyre: TyreParams = field(default_factory=TyreParams)
    aero: AeroParams = field(default_factory=AeroParams)
    mass_kg: float = LI_MASS_KG
    wheel_inertia_kgm2: float = LI_WHEEL_INERTIA_KGM2
    gravity_mps2: float = GRAVITY_MPS2

    @property
    def load_n(self) -> float:
        return self.mass_kg * self.gravity_mps2


class TorqueInput:
    """Brake torque T(t) [N m] from samples, linearly interpolated (held constant outside).

    ``shift_s`` moves the time base: T(t) = interp(t + shift_s). MuJoCo applies each sample as a
    zero-order hold over the physics step that starts at its time stamp; a ZOH leads the linear
    interpolation of its samples by half a step on average, so ``shift_s = dt / 2`` reconstructs
    the torque it applied (a 0.25 ms shift at dt = 0.5 ms: ~7 mm of stopping distance at 30 m/s).
    """

    def __init__(
        self, t_s: Sequence[float], torque_nm: Sequence[float], *, shift_s: float = 0.0
    ) -> None:
        t: list[float] = []
        T: list[float] = []
        for ti, Ti in zip(t_s, torque_nm):
            ti, Ti = float(ti), float(Ti)
            if t and ti <= t[-1]:
                if ti < t[-1]:
                    raise ValueError("torque sample times must not decrease")
                T[-1] = Ti  # a repeated time stamp (the run's first two log rows): keep the later
                continue
            t.append(ti)
            T.append(Ti)
        self.t = t
        self.T = T
        self.shift = float(shift_s)

    def __call__(self, t: float) -> float:
        t = t + self.shift
        ts = self.t
        if t <= ts[0]:
            return self.T[0]
        if t >= ts[-1]:
            return self.T[-1]
        j = bisect.bisect_right(ts, t)
        t0, t1 = ts[j - 1], ts[j]
        f = (t - t0) / (t1 - t0)
        return self.T[j - 1] + f * (self.T[j] - self.T[j - 1])


@dataclass
class Segment:
    t0: float
    t1: float
    locked: bool
    clamp: int
    sol: object  # scipy OdeSolution


@dataclass
class ReferenceResult:
    """The hybrid trajectory: solver points, mode switches and a dense evaluation ``state(t)``."""

    t: np.ndarray
    y: np.ndarray  # (4, n): x, v, omega, u
    segments: list[Segment]
    events: list[tuple[float, str]]
    t_stop: float | None

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """(4,) or (4, n) state at time(s) t (clamped to the integrated span)."""
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.array([s.t0 for s in self.segments])
        out = np.empty((4, len(ts)))
        lo, hi = self.segments[0].t0, self.segments[-1].t1
        tc = np.clip(ts, lo, hi)
        idx = np.clip(np.searchsorted(starts, tc, side="right") - 1, 0, len(self.segments) - 1)
        for k in np.unique(idx):
            sel = idx == k
            seg = self.segments[k]
            out[:, sel] = seg.sol(np.clip(tc[sel], seg.t0, seg.t1))
        return out[:, 0] if np.ndim(t) == 0 else out

    def x(self, t: float | np.ndarray) -> np.ndarray:
        return self.state(t)[0]

    def v(self, t: float | np.ndarray) -> np.ndarray:
        return self.state(t)[1]


class _Equations:
    """The right-hand sides, mode by mode, and the event functions."""

    def __init__(self, car: QuarterCar, torque: TorqueInput) -> None:
        p = car.tyre
        self.car = car
        self.p = p
        self.T = torque
        self.sc = SurfaceConstants.of(car.surface)
        self.model = car.surface
        self.R = car.radius_m
        self.m = car.mass_kg
        self.J = car.wheel_inertia_kgm2
        self.fz = car.load_n
        self.sigma = p.relaxation_long_m
        self.v_low = p.low_speed_mps

    # -- the force law in continuous time ----------------------------------------------------
    def bound(self, v: float) -> float:
        """Largest |u| [m] the slip limit allows at ground speed |v|."""
        return slip_limit(self.p, self.sc, speed_mps=abs(v)) * self.sigma

    def bound_rate(self, v: float, dv: float) -> float:
        """d bound / dt [m/s] when v changes at dv: slip_limit is linear in |v| between V_low and
        2 V_low and flat elsewhere; at a kink the one-sided slope the speed is moving into."""
        speed = abs(v)
        speed_rate = math.copysign(1.0, v) * dv
        lo, hi = self.v_low, 2.0 * self.v_low
        inside = (lo < speed <= hi) if speed_rate < 0.0 else (lo <= speed < hi)
        if not inside:
            return 0.0
        return (1.0 - self.sc.linear_slip) / self.v_low * self.sigma * speed_rate

    def fx(self, v: float, omega: float, u: float) -> float:
        """Longitudinal tyre force on the wheel [N] (u already within the bound)."""
        speed = abs(v)
        fz = self.fz
        s = u / self.sigma
        mu = math.copysign(self.model.mu(abs(s), speed, fz), s) if s != 0.0 else 0.0
        f = -mu * fz
        if speed < self.v_low:
            c = (1.0 - speed / self.v_low) * self.p.low_speed_damping_s_per_m * fz
            f -= c * (v - omega * self.R)
            cap = self.sc.mu_peak * fz
            if abs(f) > cap:
                f = math.copysign(cap, f)
        return f

    def u_free_rate(self, v: float, omega: float, u: float) -> float:
        """The relaxation ODE du/dt = (v - omega R) - max(|v|, |omega R|, V_low) / sigma_x u."""
        wr = omega * self.R
        v_den = max(abs(v), abs(wr), self.v_low)
        return (v - wr) - v_den / self.sigma * u

    def rest_torque(self, v: float, omega: float, u: float) -> float:
        """Wheel torque other than the brake [N m]: -R Fx + M_rr(omega)."""
        return -self.R * self.fx(v, omega, u) + rolling_resistance_moment(
            self.p, load_n=self.fz, omega_radps=omega, radius_m=self.R
        )

    def outward_rate(
        self, t: float, y: np.ndarray, locked: bool, clamp: int, spin_sign: float
    ) -> float:
        """How fast the free deflection ODE would push u out of the bound at u = clamp * bound
        [m/s], relative to the bound's own motion (> 0: u is carried by the bound)."""
        v, omega = y[1], (0.0 if locked else y[2])
        yc = [y[0], v, omega, clamp * self.bound(v)]
        dv = self.rhs(t, yc, locked, clamp, spin_sign)[1]
        return clamp * self.u_free_rate(v, omega, yc[3]) - clamp * clamp * self.bound_rate(v, dv)

    def u_eff(self, v: float, u: float, clamp: int) -> float:
        b = self.bound(v)
        if clamp:
            return clamp * b
        return max(-b, min(b, u))

    # -- right-hand side ------------------------------------------------------------------------
    def rhs(
        self, t: float, y: np.ndarray, locked: bool, clamp: int, spin_sign: float
    ) -> list[float]:
        x, v, omega, u = y
        if locked:
            omega = 0.0
        ue = self.u_eff(v, u, clamp)
        f = self.fx(v, omega, ue)
        drag = drag_force(self.car.aero, speed_mps=abs(v))
        dv = (f - math.copysign(drag, v)) / self.m
        if locked:
            domega = 0.0
        else:
            s = math.copysign(1.0, omega) if omega != 0.0 else spin_sign
            domega = (self.rest_torque(v, omega, ue) - self.T(t) * s) / self.J
        if clamp:
            du = clamp * self.bound_rate(v, dv)
        else:
            du = self.u_free_rate(v, omega, ue)
        return [v, dv, domega, du]


def simulate(
    car: QuarterCar,
    torque: TorqueInput,
    *,
    x0_m: float,
    v0_mps: float,
    omega0_radps: float,
    u0_m: float = 0.0,
    t0_s: float = 0.0,
    t_end_s: float = 30.0,
    stop_speed_mps: float = 0.05,
    method: str = "LSODA",
    rtol: float = 1e-8,
    atol: Sequence[float] = (1e-9, 1e-9, 1e-7, 1e-11),
    max_step_s: float = 1e-3,
    max_segments: int = 10_000,
) -> ReferenceResult:
    """Integrate the hybrid quarter car from the given state until |v| < stop_speed (or t_end).

    LSODA by default: below V_low the low-speed damping makes the wheel mode stiff (R^2 c / J ~
    1000 1/s), where RK45 needs minutes; LSODA, Radau and RK45 agree to micrometres on distance.
    """
    eq = _Equations(car, torque)
    t = t0_s
    y = np.array([x0_m, v0_mps, omega0_radps, u0_m], dtype=float)
    locked = False
    clamp = 0
    segments: list[Segment] = []
    events: list[tuple[float, str]] = []
    ts: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    t_stop = None

    for _ in range(max_segments):
        v, omega, u = y[1], y[2], y[3]
        if locked:
            spin_sign = 0.0
        elif omega != 0.0:
            spin_sign = math.copysign(1.0, omega)
        else:  # just unlocked: the wheel starts to turn the way the rest torque pushes it
            tau = eq.rest_torque(v, 0.0, eq.u_eff(v, u, clamp))
            spin_sign = math.copysign(1.0, tau)

        def ev_stop(t, y):
            return abs(y[1]) - stop_speed_mps

        ev_stop.terminal, ev_stop.direction = True, -1

        def ev_spin_zero(t, y):  # omega reaches 0 (from the side it is turning)
            return spin_sign * y[2]  # noqa: B023  (used within this iteration)

        ev_spin_zero.terminal, ev_spin_zero.direction = True, -1

        def ev_unlock(t, y):  # the rest of the wheel torque exceeds the brake's holding torque
            ue = eq.u_eff(y[1], y[3], clamp)  # noqa: B023
            return abs(eq.rest_torque(y[1], 0.0, ue)) - torque(t)

        ev_unlock.terminal, ev_unlock.direction = True, 1

        def ev_clamp(t, y):  # the deflection reaches the slip limit
            return abs(y[3]) - eq.bound(y[1])

        ev_clamp.terminal, ev_clamp.direction = True, 1

        def ev_unclamp(t, y):  # the free ODE points back inside faster than the bound moves
            return eq.outward_rate(t, y, locked, clamp, spin_sign) + RATE_TOL_MPS  # noqa: B023

        ev_unclamp.terminal, ev_unclamp.direction = True, -1

        evs = [ev_stop, ev_unlock if locked else ev_spin_zero, ev_unclamp if clamp else ev_clamp]
        names = ["stop", "unlock" if locked else "spin_zero", "unclamp" if clamp else "clamp"]

        def f(t, y, _l=locked, _c=clamp, _s=spin_sign):
            return eq.rhs(t, y, _l, _c, _s)

        sol = solve_ivp(
            f,
            (t, t_end_s),
            y,
            method=method,
            rtol=rtol,
            atol=np.asarray(atol),
            max_step=max_step_s,
            events=evs,
            dense_output=True,
        )
        if sol.status < 0:
            raise RuntimeError(f"reference integration failed at t = {t}: {sol.message}")
        segments.append(Segment(t0=t, t1=float(sol.t[-1]), locked=locked, clamp=clamp, sol=sol.sol))
        ts.append(sol.t)
        ys.append(sol.y)
        if sol.status == 0:
            break
        fired = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        t_ev, i_ev = min(fired)
        y = np.array(sol.y_events[i_ev][0], dtype=float)
        t = float(t_ev)
        name = names[i_ev]
        events.append((t, name))
        if name == "stop":
            t_stop = t
            break
        if name == "spin_zero":
            y[2] = 0.0
            tau = eq.rest_torque(y[1], 0.0, eq.u_eff(y[1], y[3], clamp))
            if abs(tau) <= torque(t):
                locked = True
                events[-1] = (t, "lock")
            # else the wheel turns through zero (the brake cannot hold it): stay in the spin mode
        elif name == "unlock":
            locked = False
        elif name == "clamp":
            c = 1 if y[3] > 0.0 else -1
            y[3] = c * eq.bound(y[1])
            if eq.outward_rate(t, y, locked, c, spin_sign) > -RATE_TOL_MPS:
                clamp = c
            # else a graze: u touched the bound while already turning back; stay free
        elif name == "unclamp":
            y[3] = clamp * eq.bound(y[1])
            clamp = 0
    else:
        raise RuntimeError(f"reference integration: more than {max_segments} mode switches")

    return ReferenceResult(
        t=np.concatenate(ts),
        y=np.concatenate(ys, axis=1),
        segments=segments,
        events=events,
        t_stop=t_stop,
    )
