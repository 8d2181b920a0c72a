"""Dash & Subudhi 2012 adaptive SMC (controllers/dash2012.py) and its reproduction
(scenarios/papers/dash2012.py, scenarios/files/dash2012_*.toml).

Unit tests close the controller around the paper's own slip model (eq. (9)-(16), (25)-(27)); the
reproduction tests run the MuJoCo quarter car. ``python -m pytest -q -s tests/test_dash2012.py``
prints the table ours vs theirs.
"""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np
import pytest

from abs_mj import controllers
from abs_mj.controllers.base import WheelMeasurement
from abs_mj.controllers.dash2012 import (
    DashModel,
    SmcCore,
    SmcDash,
    SmcDashParams,
    adapt_theta,
    b_bounds,
    control_law,
    gain_k,
    sat,
    sliding_surface_35,
    sliding_surface_36,
    slip_ratio,
)
from abs_mj.errors import ParameterError
from abs_mj.interfaces import TorqueDemand
from abs_mj.scenarios.papers import dash2012 as repro
from abs_mj.scenarios.papers import format_rows

TABLE1 = SmcDashParams()  # Dash Table 1 values


# ------------------------------------------------------------------------------------------------
# The pieces, one equation at a time
# ------------------------------------------------------------------------------------------------


def test_sat_is_the_boundary_layer_of_eq_33():
    assert sat(0.0) == 0.0
    for y in (0.3, -0.7, 1.0, -1.0):
        assert sat(y) == y  # inside |s/phi| <= 1: linear
    for y in (1.0001, 5.0, 1e9):
        assert sat(y) == 1.0 and sat(-y) == -1.0  # outside: sgn
    ys = np.linspace(-3, 3, 601)
    vals = np.array([sat(y) for y in ys])
    assert (
        np.all(np.diff(vals) >= 0) and np.max(np.abs(np.diff(vals))) <= 0.01 + 1e-12
    )  # monotone, continuous
    assert all(sat(-y) == -sat(y) for y in ys)  # odd


def test_sliding_surfaces_35_and_36():
    lam_d = -0.2
    assert sliding_surface_35(-0.25, lam_d) == pytest.approx(-0.05)
    assert sliding_surface_35(lam_d, lam_d) == 0.0
    # (36) = (35) + k_i * int(lambda - lambda_d)
    assert sliding_surface_36(-0.25, lam_d, 0.0) == pytest.approx(sliding_surface_35(-0.25, lam_d))
    assert sliding_surface_36(-0.25, lam_d, 0.03) == pytest.approx(-0.02)
    assert sliding_surface_36(-0.25, lam_d, 0.03, integral_gain=2.0) == pytest.approx(0.01)
    # the controller's integral is int_0^t (lambda - lambda_d) dt
    core = SmcCore(SmcDashParams(surface=36))
    x1 = 80.0
    for _ in range(100):
        core.update(x1=x1, x2=0.75 * x1, dt=0.001)  # lambda = -0.25 held for 0.1 s
    assert core.integral == pytest.approx(-0.05 * 0.1, rel=1e-9)
    assert core.s == pytest.approx(-0.05 + core.integral - (-0.05 * 0.001), rel=1e-6)


def test_slip_ratio_eq_18_sign():
    assert slip_ratio(100.0, 80.0) == pytest.approx(-0.2)  # braking: negative (Dash sec. II)
    assert slip_ratio(100.0, 100.0) == 0.0


def _plant_rates(
    mdl: DashModel, theta: float, x1: float, x2: float, tb: float, b_scale: float = 1.0
) -> tuple[float, float]:
    """Dash eq. (9)-(12): x1_dot = f1 + c1 mu, x2_dot = f2 + c2 mu + b_scale c3 T_b, mu from (6)."""
    mu = theta * mdl.mu_shape(slip_ratio(x1, x2))
    return mdl.f1(x1) + mdl.c1 * mu, mdl.f2(x2) + mdl.c2 * mu + b_scale * mdl.c3 * tb


def test_slip_dynamics_25_to_27_follow_from_9_to_16():
    """lambda_dot = f_a + theta h + b u of (25)-(27) equals d/dt (x2 - x1)/x1 from (9)-(12)."""
    mdl = SmcDashParams(wheel_viscous_c=0.3).model()
    rng = random.Random(3)
    for _ in range(200):
        x1 = rng.uniform(5.0, 90.0)
        x2 = x1 * rng.uniform(0.2, 1.0)
        theta = rng.uniform(0.1, 1.2)
        tb = rng.uniform(-2000.0, 500.0)
        d1, d2 = _plant_rates(mdl, theta, x1, x2, tb)
        lam = slip_ratio(x1, x2)
        direct = (d2 - (1.0 + lam) * d1) / x1  # (19)
        assert mdl.lambda_dot(lam, x1, x2, theta, tb) == pytest.approx(direct, rel=1e-12, abs=1e-12)


def test_model_coefficients_eq_16():
    mdl = TABLE1.model()
    assert mdl.c1 == pytest.approx(4 * 3560.0 / (1400.0 * 0.31))  # n_w F_N / (m r_w)
    assert mdl.c2 == pytest.approx(-0.31 * 3560.0 / 0.65)  # -r_w F_N / J
    assert mdl.c3 == pytest.approx(1 / 0.65)
    # braking: h > 0 (more friction spins the wheel up, lambda rises towards 0)
    assert mdl.h(-0.2, 80.0) > 0.0
    assert mdl.mu_shape(-0.2) == pytest.approx(-1.0)  # lambda_p = 0.2: mu = -mu_p at the peak


def test_b_hat_and_beta_eq_41_43():
    b_hat, beta = b_bounds(2.0, 0.2)
    assert b_hat == pytest.approx(2.0 * math.sqrt(0.8 * 1.2))
    assert beta == pytest.approx(math.sqrt(1.2 / 0.8))
    for b in np.linspace(1.6, 2.4, 9):  # (42): beta^-1 <= b_hat / b <= beta over [b_min, b_max]
        assert 1 / beta - 1e-12 <= b_hat / b <= beta + 1e-12


def test_gain_45_gives_the_sliding_condition_44():
    """Outside the boundary layer, with c1, c2, c3, c_v and c off by up to +-20 % and theta_hat = theta,
    K of (45) makes s s_dot <= -eta |s| (eq. (44)) for both surfaces."""
    p0 = SmcDashParams(wheel_viscous_c=0.5, phi=1e-9)
    rng = random.Random(7)
    for surface in (35, 36):
        p = dataclasses.replace(p0, surface=surface)
        nom = p.model()
        d = p.uncertainty
        for _ in range(500):
            # c1, c2, c3 and the two resistance terms f1, f2 each off by up to +-20 %, independently
            k1, k2, k3, k4, k5 = (rng.uniform(1 - d, 1 + d) for _ in range(5))
            c1, c2, c3 = nom.c1 * k1, nom.c2 * k2, nom.c3 * k3
            x1 = rng.uniform(10.0, 90.0)
            x2 = x1 * rng.uniform(0.3, 0.99)
            theta = rng.uniform(0.05, p.theta_max)
            core = SmcCore(p)
            core.theta = theta
            core.integral = rng.uniform(-0.05, 0.05)
            core.update(x1=x1, x2=x2, dt=0.0, adapt=False)
            if abs(core.s) < 1e-6:
                continue
            u = core.u  # unclipped law (32); T_b = x1 u
            lam = core.lam
            shape = nom.mu_shape(lam)
            f1 = nom.f1(x1) * k4
            f2 = nom.f2(x2) * k5
            fa = (f2 - (1 + lam) * f1) / x1
            h = (c2 - (1 + lam) * c1) * shape / x1
            s_dot = fa + theta * h + c3 * u  # (25) with the true coefficients
            if surface == 36:
                s_dot += p.integral_gain * (lam - core.lam_d)  # (48)
            assert core.s * s_dot <= -p.eta * abs(core.s) + 1e-9


def test_adaptation_sign_eq_47_and_projection():
    # s > 0 (slip smaller than wanted: the wheel spins up more than the model says) -> more friction
    assert adapt_theta(0.5, h_hat=20.0, s=0.01, gamma=0.5, dt=0.001, lo=0.05, hi=1.2) > 0.5
    assert adapt_theta(0.5, h_hat=20.0, s=-0.01, gamma=0.5, dt=0.001, lo=0.05, hi=1.2) < 0.5
    assert adapt_theta(
        0.5, h_hat=20.0, s=0.01, gamma=0.5, dt=0.001, lo=0.05, hi=1.2
    ) == pytest.approx(0.5 + 0.001 * 20.0 * 0.01 / 0.5)
    assert adapt_theta(1.19, h_hat=1e3, s=1.0, gamma=0.5, dt=1.0, lo=0.05, hi=1.2) == 1.2
    assert adapt_theta(0.06, h_hat=1e3, s=-1.0, gamma=0.5, dt=1.0, lo=0.05, hi=1.2) == 0.05


def test_control_law_eq_32():
    assert control_law(b_hat=2.0, u_hat=4.0, k=6.0, s=0.01, phi=0.05) == pytest.approx(
        (4.0 - 6.0 * 0.2) / 2.0
    )
    assert control_law(b_hat=2.0, u_hat=4.0, k=6.0, s=1.0, phi=0.05) == pytest.approx(
        (4.0 - 6.0) / 2.0
    )
    assert gain_k(
        beta=1.2, fa_bound=1.0, h_bound=2.0, theta_max=1.0, eta=0.5, u_hat=-10.0
    ) == pytest.approx(1.2 * (1.0 + 2.0 + 0.5) + 0.2 * 10.0)


# ------------------------------------------------------------------------------------------------
# Closed loop on the paper's own model (no actuator lag): tracking and mu_p convergence
# ------------------------------------------------------------------------------------------------


def _synthetic(
    p: SmcDashParams,
    *,
    mu_p,
    t_end: float,
    b_scale: float = 1.0,
    v0: float = 25.0,
    dt: float = 1e-4,
):
    """Dash's model (9)-(12) as the plant (the controller's nominal values, the input gain b = c3
    optionally scaled), controller at its period with zero-order hold. mu_p may be a function of
    time. Returns arrays t, lam, theta."""
    plant = p.model()
    core = SmcCore(p)
    x1 = v0 / plant.r
    x2 = x1
    n_ctrl = int(round(p.period_s / dt))
    tb = 0.0
    out = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        if k % n_ctrl == 0:
            tb = core.update(x1=x1, x2=x2, dt=p.period_s)
            out.append((t, core.lam, core.theta))
        mp = mu_p(t) if callable(mu_p) else mu_p
        d1, d2 = _plant_rates(plant, mp, x1, x2, tb, b_scale)
        x1 += dt * d1
        x2 = max(0.0, x2 + dt * d2)
    return np.array(out).T


@pytest.mark.parametrize("surface", [35, 36])
def test_synthetic_plant_tracks_and_mu_p_converges(surface):
    p = SmcDashParams(surface=surface, theta0=0.3)
    t, lam, theta = _synthetic(p, mu_p=0.7, t_end=2.0)
    err = np.abs(lam + 0.2)
    if surface == 35:
        assert np.max(err[t > 1.0]) < 1e-3
    else:  # (36)'s integral forgets the reaching transient with its own time constant 1 / k_i = 1 s
        e1, e2 = err[np.searchsorted(t, 1.0)], err[-1]
        assert e2 < 2.5e-3 and e2 < 0.5 * e1
    # equilibrium of (47): s = 0 -> f_a + theta h = (b / b_hat) (f_a + theta_hat h)
    nom = p.model()
    b_hat, _ = b_bounds(nom.c3, p.uncertainty)
    x1 = 25.0 / nom.r  # f_a is tiny (drag only); evaluate it at the start speed for the bound
    fa, h = nom.fa(-0.2, x1, 0.8 * x1), nom.h(-0.2, x1)
    expected = 0.7 * b_hat / nom.c3 + (b_hat / nom.c3 - 1.0) * fa / h
    assert theta[-1] == pytest.approx(expected, rel=5e-3)
    # with the plant's b equal to b_hat the estimate converges to the true mu_p itself
    t2, lam2, theta2 = _synthetic(p, mu_p=0.7, t_end=2.0, b_scale=b_hat / nom.c3)
    assert theta2[-1] == pytest.approx(0.7, rel=2e-3)


def test_synthetic_adaptation_follows_a_road_change():
    p = SmcDashParams(surface=36)
    t, lam, theta = _synthetic(p, mu_p=lambda t: 0.8 if t < 1.0 else 0.3, t_end=2.5)
    before = theta[np.searchsorted(t, 0.99)]
    after = theta[-1]
    assert before > 0.7 and after < 0.35  # down with the road (sign of (47))
    assert np.all(np.diff(theta[(t > 1.0) & (t < 1.3)]) <= 1e-12)  # monotone descent after the drop
    assert np.max(np.abs(lam[t > 2.0] + 0.2)) < 2e-3


# ------------------------------------------------------------------------------------------------
# The registered controller
# ------------------------------------------------------------------------------------------------


def test_registered_with_paper_defaults_and_validation():
    info = controllers.REGISTRY["smc_dash"]
    assert info.params is SmcDashParams and "Dash" in info.paper
    p = SmcDashParams()
    assert (p.vehicle_mass_kg, p.wheel_inertia_kg_m2, p.wheel_radius_m, p.n_wheels) == (
        1400.0,
        0.65,
        0.31,
        4.0,
    )
    assert (p.lambda_d, p.max_torque_nm, p.uncertainty, p.surface) == (0.2, 2000.0, 0.2, 36)
    assert controllers.make("smc_dash", params={"surface": 35}).params.surface == 35
    with pytest.raises(ParameterError):
        controllers.make("smc_dash", params={"surface": 37})
    with pytest.raises(ParameterError):
        controllers.make("smc_dash", params={"phi": 0.0})


def test_step_returns_a_bounded_torque_demand_and_hands_over_near_standstill():
    c = SmcDash()
    c.reset()

    def meas(v, omega):
        return WheelMeasurement(
            t_s=0.0,
            wheel="fl",
            wheel_speed_radps=omega,
            wheel_radius_m=0.3257,
            reference_speed_mps=v,
            longitudinal_accel_mps2=0.0,
            master_pressure_pa=0.0,
            vehicle_speed_mps=v,
        )

    cmd = c.step(meas(25.0, 25.0 / 0.31))  # free rolling: slip 0 < 0.2 -> brake
    assert isinstance(cmd, TorqueDemand) and 0.0 < cmd.torque_nm <= 2000.0
    cmd = c.step(meas(25.0, 0.0))  # locked wheel: release (T_b > 0 is not realisable -> 0)
    assert isinstance(cmd, TorqueDemand) and cmd.torque_nm == 0.0
    internals = c.internals()
    for key in ("s", "mu_p_hat", "k", "u_hat", "tb_nm", "slip"):
        assert key in internals and math.isfinite(internals[key])
    assert c.step(meas(0.5, 1.0)) is None and c.internals()["frozen"] == 1.0


# ------------------------------------------------------------------------------------------------
# Reproduction on the MuJoCo quarter car
# ------------------------------------------------------------------------------------------------
#
# Tolerances. Dash gives no numbers for tracking; "tracks the desired slip ratio (0.2) excellently"
# is read off Fig. 7, whose slip axis spans 0.8 over the plot: a plotted line is about 0.5 % of that
# (0.004). So "tracks" = steady RMS error below 0.004, and settling into +-0.02 (10 % of lambda_d,
# 2.5 % of the axis) within 0.3 s (a tenth of the 3 s plot). "Avoids locking": no lock above
# 15 km/h and peak slip below 0.35 (well clear of Fig. 7's -0.8 floor).


@pytest.fixture(scope="module")
def defaults():
    return {S: repro.run_case(S) for S in (35, 36)}


@pytest.mark.parametrize("surface", [35, 36])
def test_slip_tracks_lambda_d(defaults, surface):
    r = defaults[surface]
    m = r.metrics
    assert r.error is None
    assert m["settling_time_s"] < 0.3
    assert m["steady_rms_error"] < 0.004
    assert m["steady_rms_s"] < 0.004  # "the sliding variable converges to zero" (sec. V)
    assert (
        m["lock_time_above_15kmh_s"] == 0.0 and m["peak_slip"] < 0.35
    )  # "the controller avoids locking"


@pytest.mark.parametrize("surface", [35, 36])
def test_mu_p_estimate_converges(defaults, surface):
    """'estimation error convergence' (sec. VI): theta_hat settles where s = 0 needs it, mu_p b_hat / b
    (the plant's b equals the nominal c3 here; b_hat = 0.98 c3 by (41)-(43))."""
    r = defaults[surface]
    assert r.metrics["mu_p_estimate"] == pytest.approx(r.mu_peak * repro.b_ratio(), abs=0.004)


@pytest.mark.parametrize("surface", [35, 36])
def test_stop_is_near_the_friction_limit(defaults, surface):
    """Not in the paper (no distance given); printed beside it. Holding the peak slip should stop
    within 2.5 % of peak friction all the way: the ~0.1 s reaching phase at about half the
    deceleration costs ~1.7 %."""
    m = defaults[surface].metrics
    assert m["ideal_stop_m"] < m["stopping_distance_m"] < 1.025 * m["ideal_stop_m"]


@pytest.mark.xfail(
    strict=True,
    reason="not reproduced: at equal parameters surface (36) chatters as much as "
    "(35) or more (HF torque ratio 1.57 at the defaults, 1.07 with phi = 0.01); see "
    "test_why_the_integral_surface_chatters_less_only_without_adaptation",
)
def test_paper_claim_surface_36_chatters_less_than_35(defaults):
    """Dash sec. V-VI: the torque and voltage of surface (36) chatter less than those of (35)."""
    thin = {S: repro.run_case(S, phi=repro.THIN_PHI) for S in (35, 36)}
    assert (
        thin[35].metrics["hf_torque_rms_nm"] > 50.0
    )  # the thin layer does chatter (the figures' regime)
    for res in (defaults, thin):
        assert res[36].metrics["hf_torque_rms_nm"] < res[35].metrics["hf_torque_rms_nm"]
        assert res[36].metrics["hf_voltage_rms_v"] < res[35].metrics["hf_voltage_rms_v"]


def test_chattering_is_set_by_the_layer_not_the_surface(defaults):
    """What we find instead: both surfaces are chatter-free at phi = 0.05 (HF torque < 1 N m on a
    ~500 N m command) and both chatter at phi = 0.01 (the layer's gain K/phi ~ 10^3 /s against the
    motor's L/R = 22 ms lag), within 15 % of each other."""
    for S in (35, 36):
        assert defaults[S].metrics["hf_torque_rms_nm"] < 1.0
    thin = {S: repro.run_case(S, phi=repro.THIN_PHI) for S in (35, 36)}
    a, b = thin[35].metrics["hf_torque_rms_nm"], thin[36].metrics["hf_torque_rms_nm"]
    assert a > 100.0 and b > 100.0
    assert abs(b / a - 1.0) < 0.15


def test_why_the_integral_surface_chatters_less_only_without_adaptation():
    """Kachroo & Tomizuka's argument (Dash ref. [11]): with a boundary layer, (35) keeps a steady
    error proportional to phi, which (36)'s integral removes; so (35) must thin its layer to match
    (36)'s accuracy, and chatters first. Dash's adaptive mu_p (47) is itself an integral of s, which
    removes (35)'s steady error too: with the adaptation on, the advantage vanishes (above)."""
    fixed36 = repro.run_case(36, **repro.NO_ADAPT).metrics
    fixed35 = repro.run_case(35, **repro.NO_ADAPT).metrics
    adaptive35 = repro.run_case(35).metrics
    assert fixed35["steady_mean_abs_error"] > 3.0 * fixed36["steady_mean_abs_error"]
    assert adaptive35["steady_mean_abs_error"] < 0.5 * fixed36["steady_mean_abs_error"]
    thinned = [
        repro.run_case(35, phi=phi, **repro.NO_ADAPT).metrics for phi in repro.NO_ADAPT_THIN_PHIS
    ]
    for m in thinned:  # no layer width gives (35) (36)'s accuracy ...
        assert m["steady_mean_abs_error"] > fixed36["steady_mean_abs_error"]
    assert (
        thinned[-1]["hf_torque_rms_nm"] > 50.0 > 1.0 > fixed36["hf_torque_rms_nm"]
    )  # ... before it chatters


def test_reproduction_table():
    rows = repro.reproduce()
    print("\n" + format_rows(rows))  # captured; `abs-mj reproduce dash2012` prints the same table
    assert all(r["theirs"] in (None, repro.PAPER_RECOVERY_S) for r in rows)
    recovery = [r for r in rows if r["quantity"] == "near-lock recovery time"]
    assert len(recovery) == 2 and all(
        math.isnan(r["ours"]) for r in recovery
    )  # not reproduced: never near lock
