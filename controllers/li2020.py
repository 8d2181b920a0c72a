"""Li, Du, Li 2020: MSMES-AFSMC slip control for ABS, and the paper's two comparisons.

W. Li, H. Du, W. Li, "A modified extreme seeking-based adaptive fuzzy sliding mode control scheme for
vehicle anti-lock braking", Int. J. Vehicle Autonomous Systems 15(1), 2020, pp. 1-25
(seed /work/shared/seeds/000_2783c49513fae9fb.txt; text extracted from the PDF, equations garbled).

Three controllers, registered separately:

* ``msmes_afsmc`` - the paper's scheme: the Modified Sliding-Mode Extremum Seeking (MSMES, sec. 3.1,
  eq. (21)-(37) + switching indicators 1-3) searches the slip of the friction peak from the measured
  friction coefficient; the Adaptive Fuzzy Sliding Mode Controller (AFSMC, sec. 3.2, eq. (38)-(64))
  makes the wheel slip track it and outputs the total brake torque; the brake system splits it
  between regenerative and hydraulic brakes (sec. 3.3, done by ``abs_mj.brakes.BrakeSystem`` for a
  ``TorqueDemand`` when the scenario has ``[brakes] regen``).
* ``esa_afsmc`` - the classic sliding-mode extremum seeking of Fig. 4 (no switching condition: it
  never stops seeking) with the same AFSMC (Fig. 14-15 comparison).
* ``cosr_afsmc`` - constant optimal slip ratio 0.2 with the same AFSMC (Table 3 comparison).

What the controllers see (WheelMeasurement): the wheel speed, the vehicle speed (Li sec. 3.2:
"the wheel speed and vehicle velocity are measurable"; ``vehicle_speed_mps``) and the longitudinal
acceleration (Li sec. 3.1: the friction coefficient "can be obtained from the vehicle linear
acceleration ... measurable via an accelerometer": from eq. (2) and (4), mu = -a / g).

Equation reconstruction (the extracted text lost Greek letters, fractions, hats and dots; how sure
we are is said per line where the equation is used; summary):

* (6)  lambda = (v - omega R) / v.  Certain (standard, and the garble "v - ... / v" fits).
* (9)-(11) lambda_dot = F_p + G_p u, F_p = -(mu / v) (g (1 - lambda) + R^2 m g / J),
  G_p = R / (J v), u = T_b.  Rebuilt from (1)-(6) (J omega_dot = -T_b + R F_x, m v_dot = -F_x,
  F_x = mu m g); sure of the structure, G_p > 0 is all the controller relies on.
* (21) e = mu(lambda) - g(t), g_dot = rho;  (23) lambda_dot = k sign(sin(pi e / Y)).  Sure: the
  classic sliding-mode extremum seeking (Drakunov et al. 1995, Haskara et al. 2000) and
  (22) e_dot = (dmu/dlambda) lambda_dot - rho, (24) |dmu/dlambda| > rho / k match it.
  Y = 0.1 and k = 1 are stated in the text (sec. 3.1).  rho is not legible anywhere; we take
  rho = 0.5 (see ``EsaAfsmcParams.rho``; unsure).
* Indicators (sec. 3.1): 1 |e_dot| < 1; 2 indicator 1 has held for more than 0.1 s -> stop seeking
  (k = 0); 3 |e_dot| > 10 -> restart seeking (k = 1).  Sure of the words; indicator 2 is
  implemented as Li argues it (e crosses a whole relay interval Y with |e_dot| < 1, which takes
  more than 0.1 s), see ``Msmes``; the literal timer is ``stop_rule = "timer"``.
* (38) e = lambda_d - lambda; (40) s = e + int_0^t Psi(lambda_d, lambda) e dtau;
  (41) Psi = beta / (1 + exp(-alpha |lambda_d - lambda|)).  (40) sure; (41) reconstructed from a
  fraction whose numerator is lost and the text "Psi is a positive number ... when the tracking
  error e is small, Psi is a small value; when e is big, Psi is a big value": a positive function
  increasing in |e| with 1 + e^(-...) in the denominator.  Moderately sure of the form; alpha =
  100 and beta = 20 are our mapping of Table 1's unnamed rows (unsure, see ``AfsmcParams``).
* Memberships (sec. 3.2): Gaussians exp(-((s - c_i) / (pi / 24))^2) with centres
  c = -pi/6, -pi/12, 0, pi/12, pi/6 (the "/6", "/12", "/24" survive; pi is lost).  Fairly sure
  (the same five sets as Lin & Hsu 2003's SLF-SMC, which the AFSMC builds on).
* (48)-(50) centre of gravity: u = sum w_i theta_i / sum w_i = theta^T xi, xi_i = w_i / sum w_i.
  Sure.
* (55) u_sf = u_fz + u_rb; (54) u_fz = theta_hat^T xi; (61) theta_hat_dot = eta1 s xi;
  (62) u_rb = E_hat sgn(s); (63) E_hat_dot = eta2 |s|.  Signs rebuilt from the Lyapunov function
  (59)-(60) (V_dot = G_p theta_tilde^T (s xi - theta_hat_dot / eta1) + G_p s (eps - u_rb)
  - G_p E_tilde E_hat_dot / eta2 needs exactly these to give (64) V_dot = G_p (s eps - E |s|) <= 0).
  Sure.  eta1 = 800, eta2 = 200 (Table 1).  Units: slip as a fraction, torque in N m (the
  memberships span +-pi/6 = +-0.52, the range of slip errors, which fixes the slip unit).

Not in the paper (our choices, each a parameter, defaults justified where they are defined):

* the initial rule consequents theta(0) (``warm_start``: the ideal controller (51) at the rule
  centres on a nominal road; with theta(0) = 0 the adaptation needs 1-2 s to build the torque);
* E_hat(0) = 0; the seeking's initial reference slip (0.1) and e(0) = 0.05 (0 < e(0) < 2Y as
  the proof of sec. 3.1 assumes); bounds of the reference slip; a torque limit;
* near standstill (v < ``min_speed_mps``) the wheel goes back to the driver (command None);
* the wheel radius R = 0.3 m is Li's Table 1 value, used instead of ``m.wheel_radius_m`` (this
  plant reports the *unloaded* radius there, 0.3157 m for Li's car, which would bias the slip by
  -5 %);
* mu comes from the accelerometer by default (Li); ``decel_source = "speed"`` differentiates the
  measured vehicle speed instead (the quarter-car models have no accelerometer sensor, so the
  plant reports 0 acceleration there; the Li scenario files use "speed").

On the full car (preset ``full_car``, picked by ``controller.preset = "auto"``) three switches,
off in the paper preset, adapt the AFSMC to a brake with dead time and pressure limits:
``anti_windup``, ``speed_scaled_error`` and ``unscaled_release``. The vehicle-level coordinator
(rear select-low, yaw-moment build-up delay capping the high-mu front torque demand) runs on the
four commands (``controller.coordinator``; nothing on a quarter car). Why each full-car value:
docs/tuning.md, "li2020".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from abs_mj.controllers.base import register
from abs_mj.controllers.coordinator import AbsCoordinator
from abs_mj.interfaces import BrakeCommand, TorqueDemand, WheelMeasurement
from abs_mj.validation import check_bool, check_choice, check_range

__all__ = [
    "AFSMC_CENTRES",
    "AFSMC_WIDTH",
    "Afsmc",
    "AfsmcParams",
    "CosrAfsmc",
    "CosrAfsmcParams",
    "EsaAfsmc",
    "EsaAfsmcParams",
    "G_MPS2",
    "Msmes",
    "MsmesAfsmc",
    "MsmesAfsmcParams",
    "SlidingModeEsa",
    "centre_of_gravity",
    "initial_consequents",
    "memberships",
    "normalised_weights",
    "psi",
]

PAPER = "Li, Du, Li 2020 (Int. J. Vehicle Autonomous Systems 15(1)), MSMES-AFSMC"

DECEL_SOURCES = ("accelerometer", "speed")
STOP_RULES = ("interval", "timer")

G_MPS2 = 9.8
"""Li Table 1: g = 9.8 m/s^2 (used to turn the measured deceleration into mu)."""

AFSMC_CENTRES: tuple[float, ...] = (
    -math.pi / 6.0,
    -math.pi / 12.0,
    0.0,
    math.pi / 12.0,
    math.pi / 6.0,
)
"""Centres of the five Gaussian sets of the sliding variable s (Li sec. 3.2, after eq. (47))."""
AFSMC_WIDTH = math.pi / 24.0
"""Width of the Gaussian sets: mu_i(s) = exp(-((s - c_i) / (pi/24))^2) (Li sec. 3.2)."""


# ------------------------------------------------------------------------------------------------
# Fuzzy pieces (pure functions)
# ------------------------------------------------------------------------------------------------


def memberships(
    s: float, centres: tuple[float, ...] = AFSMC_CENTRES, width: float = AFSMC_WIDTH
) -> tuple[float, ...]:
    """Firing strengths of the five rules "if s is s_i then u is theta_i" (Li sec. 3.2):
    mu_i(s) = exp(-((s - c_i) / width)^2), c = (-pi/6, -pi/12, 0, pi/12, pi/6), width pi/24.
    (Reconstructed: the "/6", "/12", "/24" and the square survive in the text; fairly sure.)"""
    return tuple(math.exp(-(((s - c) / width) ** 2)) for c in centres)


def normalised_weights(
    w: tuple[float, ...], centres: tuple[float, ...] = AFSMC_CENTRES, s: float | None = None
) -> tuple[float, ...]:
    """Regressive vector xi_i = w_i / sum_j w_j (Li eq. (50); sure).

    Far outside the universe (|s| >> pi/6) every w_i underflows to 0; the normalised vector is
    then the limit of (50), all weight on the outermost set on the side of s (needs ``s``)."""
    total = sum(w)
    if total > 1e-300:
        return tuple(x / total for x in w)
    n = len(w)
    out = [0.0] * n
    out[-1 if (s is not None and s > 0.0) else 0] = 1.0
    return tuple(out)


def centre_of_gravity(w: tuple[float, ...], theta: tuple[float, ...] | list[float]) -> float:
    """Centre-of-gravity defuzzification with singleton consequents (Li eq. (48)):
    u = sum_i w_i theta_i / sum_i w_i  (= theta^T xi, eq. (49)-(50); sure)."""
    total = sum(w)
    if total <= 0.0:
        raise ValueError("centre_of_gravity: all rule weights are zero")
    return sum(wi * ti for wi, ti in zip(w, theta)) / total


def psi(e: float, *, alpha: float, beta: float) -> float:
    """Nonlinear integral gain of the sliding surface (Li eq. (41), reconstructed):
    Psi(lambda_d, lambda) = beta / (1 + exp(-alpha |lambda_d - lambda|)), between beta/2 (e = 0) and
    beta (|e| large): positive, small for a small error and big for a big one (Li's text after
    eq. (52)).  Form moderately sure (see the module docstring)."""
    return beta / (1.0 + math.exp(-alpha * abs(e)))


def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


# ------------------------------------------------------------------------------------------------
# Parameters
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AfsmcParams:
    """The AFSMC slip tracker (Li sec. 3.2) and what all three controllers share.

    Li's Table 1 rows (symbols lost in the extracted text) and how we map them:
    "k, integral coefficient, 1" -> ``k``; "time constant, 20" -> ``beta`` (the rate of the sliding
    dynamics e_dot = -Psi e, eq. (52), is between beta/2 and beta; 1/beta is a time constant);
    "eta1 800", "eta2 200" -> ``eta1`` / ``eta2``; "tau1 0.02 s", "tau2 0.01 s" -> the regenerative
    brake (scenario ``[brakes] regen``); "cost function weighting factors 1, 0" -> ``w1`` (the w2
    term is not described); the three "constant number" rows 0.1, 1, 100 -> Y = 0.1 (stated in
    the text), rho and alpha = 100 (see ``EsaAfsmcParams.rho`` for why rho is not 1 here).
    Fairly unsure of beta and alpha; sure of eta1, eta2, k, Y.
    """

    period_s: float = 0.005
    """Control period [s] (the project's 5 ms ABS loop; the paper gives none)."""
    wheel_radius_m: float = 0.3
    """R [m], Li Table 1 "effective wheel radius", used in the slip (6)."""
    eta1: float = 800.0
    """eta1, adaptive parameter coefficient of (61), Li Table 1."""
    eta2: float = 200.0
    """eta2, adaptive error bound coefficient of (63), Li Table 1."""
    alpha: float = 100.0
    """alpha of (41) [1/slip], Table 1's "constant number 100": Psi rises from beta/2 at e = 0 to
    0.99 beta at |e| = 0.05 (with 0.1 or 1 Psi would not change with e, against Li's text)."""
    beta: float = 20.0
    """beta of (41) [1/s], Table 1's "time constant 20" (our reading, see the class docstring)."""
    warm_start: bool = True
    """Initial consequents theta_i(0) = the ideal controller (51) at the rule centres (s = e = c_i,
    lambda_d_dot = 0) on a nominal road: theta_i(0) = G_n^-1 (-F_n + Psi(c_i) c_i), with F_n, G_n
    of eq. (10)-(11) at mu = init_mu, v = init_speed_mps, lambda = init_slip and Li's m, J, R, g.
    The paper gives no initial values; False starts from theta = 0."""
    init_mu: float = 0.4
    """Nominal friction coefficient of the warm start (a mid road: wet cobble peaks at 0.38, Li's
    defined road at 0.6)."""
    init_speed_mps: float = 30.0
    """Nominal speed of the warm start [m/s] (Li's initial speed)."""
    init_slip: float = 0.2
    """Nominal slip of the warm start [-]."""
    mass_kg: float = 400.0
    """m of the nominal model (Li Table 1), used only by the warm start."""
    inertia_kgm2: float = 1.0
    """J of the nominal model (Li Table 1), used only by the warm start."""
    max_torque_nm: float = 5000.0
    """Clip of the torque demand [N m] (the paper has none; the brake saturates anyway)."""
    decel_source: str = "accelerometer"
    """Where the vehicle acceleration for mu = -a / g comes from: "accelerometer" (Li sec. 3.1,
    ``m.longitudinal_accel_mps2``) or "speed" (difference quotient of the measured vehicle speed
    over one period; Li sec. 3.2 assumes the vehicle velocity measurable too)."""
    min_speed_mps: float = 1.0
    """Below this vehicle speed the slip (6) is ill-defined: the controller hands the wheel back to
    the driver (command None, as production ABS does near standstill); our choice, the paper
    does not say."""
    anti_windup: bool = False
    """Conditional integration of (40) and (61) (not in the paper, whose brake follows the demand):
    the integral int Psi e is frozen while s lies beyond the outermost rule centre (|s| >= pi/6,
    where the fuzzy output (48) is flat) and the error would push it further out, and both the
    integral and the adaptation (61), (63) are frozen while the torque demand is clipped (at 0 or
    ``max_torque_nm``) and they would push it further into the clip. Off by default (Li)."""
    speed_scaled_error: bool = False
    """Track the speed-scaled slip error e = (v / v_n) (lambda_d - lambda), v_n = ``init_speed_mps``
    (not in the paper): gives the fuzzy map the speed dependence 1 / G_p ~ v of the ideal
    controller (51), which fixed rule consequents lack. Off by default (Li's (38))."""
    unscaled_release: bool = False
    """With ``speed_scaled_error``: scale only a positive error (slip below the reference, torque
    building) and leave e = lambda_d - lambda < 0 as Li's (38) (not in the paper): past the
    reference the wheel diverges at R^2 |dF_x/dlambda| / (J v), and the torque cut per unit slip
    that stops it does not shrink with v. Off by default."""

    def __post_init__(self) -> None:
        o = type(self).__name__
        check_range(o, "period_s", self.period_s, 0.0, 0.1, lo_open=True)
        check_range(o, "wheel_radius_m", self.wheel_radius_m, 0.05, 1.0)
        check_range(o, "eta1", self.eta1, 0.0, 1e9)
        check_range(o, "eta2", self.eta2, 0.0, 1e9)
        check_range(o, "alpha", self.alpha, 0.0, 1e6)
        check_range(o, "beta", self.beta, 0.0, 1e6)
        check_bool(o, "warm_start", self.warm_start)
        check_range(o, "init_mu", self.init_mu, 0.0, 3.0)
        check_range(o, "init_speed_mps", self.init_speed_mps, 0.0, 100.0, lo_open=True)
        check_range(o, "init_slip", self.init_slip, 0.0, 1.0)
        check_range(o, "mass_kg", self.mass_kg, 0.0, 1e5, lo_open=True)
        check_range(o, "inertia_kgm2", self.inertia_kgm2, 0.0, 100.0, lo_open=True)
        check_range(o, "max_torque_nm", self.max_torque_nm, 0.0, 1e5, lo_open=True)
        check_range(o, "min_speed_mps", self.min_speed_mps, 0.0, 30.0)
        for name in ("anti_windup", "speed_scaled_error", "unscaled_release"):
            check_bool(o, name, getattr(self, name))
        check_choice(o, "decel_source", self.decel_source, DECEL_SOURCES)


def initial_consequents(p: AfsmcParams) -> tuple[float, ...]:
    """theta(0) of the five rules (see ``AfsmcParams.warm_start``): the ideal controller (51),
    u* = G_p^-1 (-F_p + lambda_d_dot + Psi e), evaluated at e = s = c_i with lambda_d_dot = 0 on
    the nominal model (10)-(11): -F_n / G_n = mu_n (J g (1 - lambda_n) / R + R m g) and
    1 / G_n = J v_n / R.  Zeros without the warm start."""
    if not p.warm_start:
        return tuple(0.0 for _ in AFSMC_CENTRES)
    r, j = p.wheel_radius_m, p.inertia_kgm2
    hold = p.init_mu * (
        j * G_MPS2 * (1.0 - p.init_slip) / r + r * p.mass_kg * G_MPS2
    )  # -F_n / G_n, eq. (10)-(11)
    inv_g = j * p.init_speed_mps / r  # 1 / G_n, eq. (11)
    return tuple(
        hold + inv_g * psi(c, alpha=p.alpha, beta=p.beta) * c for c in AFSMC_CENTRES
    )  # eq. (51)


@dataclass(frozen=True)
class CosrAfsmcParams(AfsmcParams):
    """COSR-AFSMC: constant optimal slip ratio (Li sec. 4: "the optimal slip ratio is treated as a
    constant number 0.2")."""

    slip_ref: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range(type(self).__name__, "slip_ref", self.slip_ref, 0.0, 1.0)


@dataclass(frozen=True)
class EsaAfsmcParams(AfsmcParams):
    """Classic sliding-mode extremum seeking (Li Fig. 4, eq. (21)-(23)) + AFSMC."""

    k: float = 1.0
    """k of (23) [1/s]: rate of the reference slip. Li sec. 3.1 "we make Y = 0.1 and k = 1"; Table 1
    "integral coefficient 1"."""
    y: float = 0.1
    """Y of (23): spacing of the sliding surfaces of e. Li sec. 3.1: Y = 0.1."""
    rho: float = 0.5
    """rho = dg/dt of (21)-(22) [1/s]: the rate at which the sought friction rises while sliding.
    Illegible in the paper. Near the peak e_dot ~ -rho (37), so indicator 1 (|e_dot| < 1) needs
    rho < 1, and the sliding condition (24) |dmu/dlambda| > rho / k must hold on the rising part
    of both roads; rho = 1 puts |e_dot| exactly on the threshold at the peak (unsure; see
    docs/tuning.md)."""
    slip_ref0: float = 0.1
    """Initial reference slip of the seeking (not given by the paper)."""
    e0: float = 0.05
    """Initial e = mu - g (g(0) = mu(0) - e0); the proof of sec. 3.1 assumes 0 < e(0) < 2Y."""
    slip_ref_min: float = 0.02
    slip_ref_max: float = 0.95
    """Bounds of the reference slip (the paper has none; they only keep a runaway seeking finite)."""
    w1: float = 1.0
    """Cost-function weight of mu (Li Table 1 "cost function weighting factor" 1)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        o = type(self).__name__
        check_range(o, "k", self.k, 0.0, 100.0)
        check_range(o, "y", self.y, 0.0, 10.0, lo_open=True)
        check_range(o, "rho", self.rho, 0.0, 100.0)
        check_range(o, "slip_ref_min", self.slip_ref_min, 0.0, 1.0)
        check_range(o, "slip_ref_max", self.slip_ref_max, self.slip_ref_min, 1.0)
        check_range(o, "slip_ref0", self.slip_ref0, self.slip_ref_min, self.slip_ref_max)
        check_range(o, "e0", self.e0, -10.0, 10.0)
        check_range(o, "w1", self.w1, 0.0, 100.0, lo_open=True)


@dataclass(frozen=True)
class MsmesAfsmcParams(EsaAfsmcParams):
    """MSMES (Li sec. 3.1, indicators 1-3) + AFSMC."""

    stop_edot: float = 1.0
    """Indicator 1: |e_dot| below this [1/s] (Li: "less than 1")."""
    stop_time_s: float = 0.1
    """Indicator 2: indicator 1 held for longer than this [s] (Li: "longer than 0.1 s")."""
    restart_edot: float = 10.0
    """Indicator 3: |e_dot| above this [1/s] restarts the seeking (Li: "bigger than 10")."""
    stop_rule: str = "interval"
    """How indicator 2 is read: "interval" (default) or "timer" (literal); see ``Msmes``."""

    def __post_init__(self) -> None:
        super().__post_init__()
        o = type(self).__name__
        check_range(o, "stop_edot", self.stop_edot, 0.0, 1e6)
        check_range(o, "stop_time_s", self.stop_time_s, 0.0, 100.0)
        check_range(o, "restart_edot", self.restart_edot, self.stop_edot, 1e6)
        check_choice(o, "stop_rule", self.stop_rule, STOP_RULES)


# ------------------------------------------------------------------------------------------------
# The AFSMC slip tracker (Li sec. 3.2)
# ------------------------------------------------------------------------------------------------


class Afsmc:
    """Adaptive fuzzy sliding-mode slip tracker; ``update(slip_ref, slip, dt)`` returns the total
    brake torque demand u_sf [N m] (Li eq. (55)), clipped to [0, max_torque_nm]."""

    def __init__(self, params: AfsmcParams) -> None:
        self.p = params
        self.reset()

    def reset(self) -> None:
        self.theta = list(initial_consequents(self.p))
        self.e_hat = 0.0  # E_hat(0): not given by the paper
        self.integral = 0.0
        self.s = 0.0
        self.e = 0.0
        self.psi = 0.0
        self.u_fz = 0.0
        self.u_rb = 0.0
        self.u = 0.0
        self._clip = 0

    def update(
        self,
        *,
        slip_ref: float,
        slip: float,
        dt: float,
        adapt: bool = True,
        speed_mps: float | None = None,
    ) -> float:
        p = self.p
        e = slip_ref - slip  # Li eq. (38): e = lambda_d - lambda (sure)
        if p.speed_scaled_error and speed_mps is not None and not (p.unscaled_release and e < 0.0):
            e *= (
                speed_mps / p.init_speed_mps
            )  # ours: (51)'s 1 / G_p ~ v (see AfsmcParams.speed_scaled_error)
        ps = psi(e, alpha=p.alpha, beta=p.beta)  # Li eq. (41), reconstructed (moderately sure)
        clip = self._clip if p.anti_windup else 0  # ours: -1 / +1 while the last output was clipped
        if adapt:
            inc = ps * e * dt  # Li eq. (40): integral term int_0^t Psi e dtau (sure)
            if (
                p.anti_windup
            ):  # ours: no integration past the fuzzy universe or into a clipped output
                edge = AFSMC_CENTRES[-1]
                s_next = e + self.integral + inc
                if (inc > 0.0 and (s_next > edge or clip > 0)) or (
                    inc < 0.0 and (s_next < -edge or clip < 0)
                ):
                    inc = 0.0
            self.integral += inc
        s = e + self.integral  # Li eq. (40): s = e + int Psi e (sure)
        w = memberships(s)  # Li sec. 3.2: five Gaussian sets (fairly sure)
        xi = normalised_weights(w, s=s)  # Li eq. (50) (sure)
        u_fz = sum(
            t * x for t, x in zip(self.theta, xi)
        )  # Li eq. (48)-(49), (54): theta^T xi (sure)
        u_rb = self.e_hat * _sign(
            s
        )  # Li eq. (62): u_rb = E_hat sgn(s) (sign rebuilt from (60); sure)
        u = u_fz + u_rb  # Li eq. (55): u_sf = u_fz + u_rb (sure)
        if adapt and not (
            clip * s > 0.0
        ):  # ours (anti_windup): no adaptation into a clipped output
            for i, x in enumerate(xi):
                self.theta[i] += (
                    p.eta1 * s * x * dt
                )  # Li eq. (61): theta_hat_dot = eta1 s xi (sure)
            self.e_hat += p.eta2 * abs(s) * dt  # Li eq. (63): E_hat_dot = eta2 |s| (sure)
        self._clip = -1 if u < 0.0 else (1 if u > p.max_torque_nm else 0)
        self.e, self.psi, self.s = e, ps, s
        self.u_fz, self.u_rb = u_fz, u_rb
        self.u = min(max(u, 0.0), p.max_torque_nm)
        return self.u


# ------------------------------------------------------------------------------------------------
# Extremum seeking (Li sec. 3.1)
# ------------------------------------------------------------------------------------------------


class SlidingModeEsa:
    """Classic sliding-mode extremum seeking, Li Fig. 4 and eq. (21)-(23):
    e = J - g(t), g_dot = rho, lambda_d_dot = k sign(sin(pi e / Y)), J = w1 mu."""

    def __init__(self, params: EsaAfsmcParams) -> None:
        self.p = params
        self.reset()

    def reset(self) -> None:
        self.slip_ref = self.p.slip_ref0
        self.g: float | None = None
        self.e = 0.0
        self.e_dot = 0.0
        self.seeking = True
        self.k_eff = self.p.k
        self.relay = 0.0
        self.relay_switched = False

    def _advance(self, cost: float, dt: float) -> None:
        p = self.p
        if self.g is None:  # first sample: place e(0) = e0 (the proof assumes 0 < e(0) < 2Y)
            self.g = cost - p.e0
            e_prev = p.e0
        else:
            self.g += (
                p.rho * dt
            )  # Li eq. (21)-(22): g_dot = rho (sure of the form; rho = 1 inferred)
            e_prev = self.e
        e = cost - self.g  # Li eq. (21): e = J - g(t) (sure)
        self.e_dot = (e - e_prev) / dt  # e_dot (22)/(37), measured by finite difference
        self.e = e
        relay = _sign(math.sin(math.pi * e / p.y))  # Li eq. (23): sign(sin(pi e / Y)) (sure)
        self.relay_switched = self.relay != 0.0 and relay != self.relay
        self.relay = relay

    def _integrate(self, dt: float) -> None:
        p = self.p
        rate = self.k_eff * self.relay  # Li eq. (23): lambda_d_dot = k sign(sin(pi e / Y)) (sure)
        self.slip_ref = min(max(self.slip_ref + rate * dt, p.slip_ref_min), p.slip_ref_max)

    def update(self, *, mu: float, dt: float) -> float:
        self._advance(self.p.w1 * mu, dt)
        self._integrate(dt)
        return self.slip_ref


class Msmes(SlidingModeEsa):
    """Li's modified sliding-mode extremum seeking (sec. 3.1, Fig. 10): the ESA plus the switching
    condition (indicators 1-3). While seeking is stopped k = 0 and the reference slip is held.

    Indicator 1: |e_dot| < stop_edot (Li: "the amplitude of e_dot is less than 1").
    Indicator 2 (Li: "the time for the amplitude of e_dot to be less than 1 is longer than 0.1 s"),
    two readings, chosen by ``stop_rule``:

    * ``"interval"`` (default): Li's own argument for the indicator is "when e changes more than Y,
      e_dot changes from k dmu/dlambda - rho to -k dmu/dlambda - rho ...  int e_dot dt = Y,
      t > 0.1 s": near the peak e crosses a whole relay interval (from one switch of
      sign(sin(pi e / Y)) to the next, |Delta e| = Y) with |e_dot| < 1, which takes longer than
      Y / 1 = 0.1 s; while the seeking still slides towards the peak, e stays on one surface and the
      relay chatters (by eq. (37) e_dot then jumps by 2 k dmu/dlambda at every switch). So the
      seeking stops at the relay switch that ends an interval which e crossed completely, with
      indicator 1 holding all the way, in more than stop_time_s.
    * ``"timer"``: the literal wording: indicator 1 has held continuously for stop_time_s on the
      measured e_dot. On this plant the measured e_dot (mu through the slip loop) is too smooth to
      show the relay chatter, so this stops the seeking during the approach (kept for comparison).

    Indicator 3: |e_dot| > restart_edot restarts the seeking (Li: road change signal, "bigger than 10").
    """

    def reset(self) -> None:
        super().reset()
        self.quiet_s = 0.0
        self.stops = 0
        self.restarts = 0
        self._iv_e0: float | None = None  # e at the start of the current relay interval
        self._iv_t = 0.0  # time spent in the current relay interval [s]
        self._iv_quiet = False  # indicator 1 has held throughout the current interval

    def indicators(
        self, e_dot: float, dt: float, *, e: float | None = None, relay_switched: bool = False
    ) -> None:
        """Advance the switching condition by one sample (Li sec. 3.1, indicators 1-3).

        ``e``: the seeking error after this sample; ``relay_switched``: sign(sin(pi e / Y)) changed
        at this sample (both only used by the "interval" rule)."""
        p = self.p
        quiet = abs(e_dot) < p.stop_edot  # indicator 1 (sure)
        self.quiet_s = self.quiet_s + dt if quiet else 0.0
        stop = False
        if p.stop_rule == "timer":
            stop = self.quiet_s > p.stop_time_s  # indicators 1 and 2, literal wording
        else:
            if relay_switched:
                if (
                    self._iv_e0 is not None
                    and e is not None
                    and self._iv_quiet
                    and abs(e - self._iv_e0) >= 0.5 * p.y
                    and self._iv_t > p.stop_time_s
                ):
                    stop = True  # e crossed a whole interval slowly: Li's "int e_dot dt = Y, t > 0.1 s"
                self._iv_e0 = e
                self._iv_t = 0.0
                self._iv_quiet = quiet
            else:
                self._iv_t += dt
                self._iv_quiet = self._iv_quiet and quiet
        if self.seeking:
            if stop:  # indicators 1 and 2 together: the peak is reached, stop seeking (sure)
                self.seeking = False
                self.k_eff = 0.0
                self.stops += 1
        elif abs(e_dot) > p.restart_edot:  # indicator 3: road change, restart seeking (sure)
            self.seeking = True
            self.k_eff = p.k
            self.quiet_s = 0.0
            self._iv_e0 = None
            self.restarts += 1

    def update(self, *, mu: float, dt: float) -> float:
        self._advance(self.p.w1 * mu, dt)
        self.indicators(self.e_dot, dt, e=self.e, relay_switched=self.relay_switched)
        self._integrate(dt)
        return self.slip_ref


# ------------------------------------------------------------------------------------------------
# The three registered controllers
# ------------------------------------------------------------------------------------------------

# Full-car presets (``controller.preset = "full_car"``): the paper's values are for Li's quarter
# car with an ideal valve; the full car has four wheels, a 35 ms dead time, a pedal ramp and a
# rear proportioning valve. Why each value: docs/tuning.md, "li2020".
AFSMC_FULL_CAR: dict[str, object] = {
    "mass_kg": 375.0,  # the mass one wheel of the full car carries (warm start only)
    "eta1": 2400.0,  # the front wheel needs ~3 times Li's torque: 3 x 800 reaches it in Li's time
    "beta": 10.0,  # half Li's sliding rate: the dead time costs less phase at the crossover
    "eta2": 0.0,  # the relay (62) behind the dead time is a limit cycle that (63) only grows
    "anti_windup": True,  # the brake cannot follow the demand
    "speed_scaled_error": True,  # (51)'s 1 / G_p = J v / R, which fixed consequents lack
    "unscaled_release": True,  # past the reference the cut needed does not shrink with v
}
ESA_FULL_CAR: dict[str, object] = {
    **AFSMC_FULL_CAR,
    # The reference must move slower than the slip loop; rho / k = 0.5 stays as Li's (24).
    "k": 0.2,
    "rho": 0.1,
    # The search range holds every peak of the project's surfaces (slip 0.06-0.17).
    "slip_ref_min": 0.05,
    "slip_ref_max": 0.2,
}
COSR_FULL_CAR: dict[str, object] = {
    **AFSMC_FULL_CAR,
    # Li's 0.2 is past the peak of every surface here; 0.12 is pi_slip's fixed target.
    "slip_ref": 0.12,
}


class _LiBase:
    """Slip + mu from the measurement, the reference from ``_reference``, torque from the AFSMC."""

    def __init__(self, params: AfsmcParams) -> None:
        self.params = params
        self.period_s = params.period_s
        self.afsmc = Afsmc(params)
        self.reset()

    def reset(self) -> None:
        self.afsmc.reset()
        self.slip = 0.0
        self.mu = 0.0
        self.slip_ref = self._initial_ref()
        self.handed_back = False
        self._v_prev: float | None = None

    def _initial_ref(self) -> float:
        raise NotImplementedError

    def _reference(self, mu: float, dt: float) -> float:
        raise NotImplementedError

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        p = self.params
        dt = self.period_s
        v = m.vehicle_speed_mps if m.vehicle_speed_mps is not None else m.reference_speed_mps
        if p.decel_source == "speed":
            accel = 0.0 if self._v_prev is None else (v - self._v_prev) / dt
            self._v_prev = v
        else:
            accel = m.longitudinal_accel_mps2
        if v < p.min_speed_mps:
            # near standstill the slip (6) is undefined: back to the driver (our choice, not the paper's)
            self.handed_back = True
            return None
        self.slip = (v - m.wheel_speed_radps * p.wheel_radius_m) / v  # Li eq. (6) (sure)
        self.mu = max(0.0, -accel / G_MPS2)  # Li eq. (2), (4): mu = -v_dot / g (sure)
        self.slip_ref = self._reference(self.mu, dt)
        u = self.afsmc.update(slip_ref=self.slip_ref, slip=self.slip, dt=dt, speed_mps=v)
        return TorqueDemand(u)

    def internals(self) -> dict[str, float]:
        a = self.afsmc
        out = {
            "slip": self.slip,
            "slip_ref": self.slip_ref,
            "mu_est": self.mu,
            "s": a.s,
            "e": a.e,
            "psi": a.psi,
            "u_fz_nm": a.u_fz,
            "u_rb_nm": a.u_rb,
            "u_nm": a.u,
            "e_hat_nm": a.e_hat,
        }
        for i, t in enumerate(a.theta):
            out[f"theta{i + 1}_nm"] = t
        return out


@register(
    "cosr_afsmc",
    description="Li 2020 comparison: AFSMC tracking a constant slip 0.2 (COSR), torque demand",
    paper=PAPER,
    params=CosrAfsmcParams,
    coordinator=AbsCoordinator,
    presets={"full_car": COSR_FULL_CAR},
)
class CosrAfsmc(_LiBase):
    def __init__(self, params: CosrAfsmcParams = CosrAfsmcParams()) -> None:
        super().__init__(params)

    def _initial_ref(self) -> float:
        return self.params.slip_ref

    def _reference(self, mu: float, dt: float) -> float:
        return self.params.slip_ref


@register(
    "esa_afsmc",
    description="Li 2020 comparison: classic sliding-mode extremum seeking (Fig. 4) + AFSMC",
    paper=PAPER,
    params=EsaAfsmcParams,
    coordinator=AbsCoordinator,
    presets={"full_car": ESA_FULL_CAR},
)
class EsaAfsmc(_LiBase):
    def __init__(self, params: EsaAfsmcParams = EsaAfsmcParams()) -> None:
        self.seeker = self._make_seeker(params)
        super().__init__(params)

    def _make_seeker(self, params: EsaAfsmcParams) -> SlidingModeEsa:
        return SlidingModeEsa(params)

    def reset(self) -> None:
        self.seeker.reset()
        super().reset()

    def _initial_ref(self) -> float:
        return self.seeker.slip_ref

    def _reference(self, mu: float, dt: float) -> float:
        return self.seeker.update(mu=mu, dt=dt)

    def internals(self) -> dict[str, float]:
        out = super().internals()
        sk = self.seeker
        out.update(es_e=sk.e, es_e_dot=sk.e_dot, es_g=sk.g or 0.0, seeking=float(sk.seeking))
        return out


@register(
    "msmes_afsmc",
    description="Li 2020: modified sliding-mode extremum seeking (indicators 1-3) + AFSMC, "
    "torque demand (regen/hydraulic split by the brake system)",
    paper=PAPER,
    params=MsmesAfsmcParams,
    coordinator=AbsCoordinator,
    presets={"full_car": ESA_FULL_CAR},
)
class MsmesAfsmc(EsaAfsmc):
    def __init__(self, params: MsmesAfsmcParams = MsmesAfsmcParams()) -> None:
        super().__init__(params)

    def _make_seeker(self, params: EsaAfsmcParams) -> SlidingModeEsa:
        assert isinstance(params, MsmesAfsmcParams)
        return Msmes(params)

    def internals(self) -> dict[str, float]:
        out = super().internals()
        sk = self.seeker
        assert isinstance(sk, Msmes)
        out.update(quiet_s=sk.quiet_s, stops=float(sk.stops), restarts=float(sk.restarts))
        return out
