"""Yi, Alvarez, Horowitz 2002 (seed 004): the pieces of ``yi_adaptive`` and the paper's claims.

Unit tests: the regressor (9), the PAA (10), the Lemma 4 sign projection and conditions, the peak
slip (11)-(12), the pressure law (14) and the brake-gain law (18).  Reproduction (closed loop, rigid
quarter car from 30 m/s on the Table I road, ``scenarios/files/yi2002_*.toml``): underestimation
with Lemma 4 signs, overshoot with wrong signs (Fig. 9(b)), the 0.45 cap, stopping distances, and
convergence under persistent excitation.

Tolerances: the claims of Theorems 1-2 are inequalities, asserted with no slack (our margins are
0.009 in mu and 0.025 in slip, well above the 0.0016 by which even the best eq. (8) fit misplaces the
peak friction of the eq. (7) road, the only error the theory does not cover).  Runs are shared
through ``scenarios.papers.yi2002.run_case`` (cached).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_mj import controllers, tyre
from abs_mj.controllers.base import WheelMeasurement
from abs_mj.controllers.yi2002 import (
    YiAdaptive,
    YiAdaptiveParams,
    YiIdealPeakSlip,
    lemma4_conditions,
    lemma4_project,
    paa_step,
    predict,
    pressure_law,
    regressor,
)
from abs_mj.errors import ParameterError
from abs_mj.scenarios.papers import yi2002 as rep

TABLE_I = tyre.YI_TABLE_I_THETA
ROAD = tyre.YiBurckhardt(
    c1=1.09429, c2=15.85996, c3=0.44261, c4=0.01
)  # scenarios/files/yi2002_*.toml
DEFAULT_GAINS = YiAdaptiveParams().gains


@pytest.fixture(scope="module")
def theta_road():
    return rep.road_theta(ROAD)


# ------------------------------------------------------------------------------------------------
# Unit tests
# ------------------------------------------------------------------------------------------------


def test_regressor_is_eq9():
    lam, v = 0.2, 10.0
    assert regressor(lam, v) == pytest.approx(
        (1.0, -lam, lam * math.log(lam), math.log(lam), -v), abs=1e-15
    )
    model = tyre.YiLogLinear.from_theta(TABLE_I)
    for lam in (0.01, 0.1, 0.233, 0.45):
        for v in (0.0, 15.0, 30.0):
            # ln mu = U Theta (Yi (9)) against eq. (8) evaluated directly
            assert predict(TABLE_I, lam, v) == pytest.approx(math.log(model.mu(lam, v)), abs=1e-12)
    with pytest.raises(ParameterError):
        regressor(0.0, 10.0)


def test_paa_step_euler_limit_zoh_exactness_and_appendix_signs():
    th = [3.0, 3.5, 2.8, 1.0, 0.012]
    g = (1.0, 2.0, 3.0, 5.0, 1e-4)
    lam, v, mu = 0.1, 20.0, 0.7
    u = regressor(lam, v)
    y_err = math.log(mu) - sum(a * b for a, b in zip(u, th))
    # small step: the explicit Euler step of (10), dt Gamma U^T y_tilde
    new, e = paa_step(th, g, slip=lam, speed_mps=v, mu=mu, dt_s=1e-7)
    assert e == pytest.approx(y_err, rel=1e-12)
    for i in range(5):
        assert new[i] - th[i] == pytest.approx(1e-7 * g[i] * u[i] * y_err, rel=1e-5)
    # any step: exact solution with U held, the error decays as exp(-q dt), never overshoots
    q = sum(gi * ui * ui for gi, ui in zip(g, u))
    for dt in (1e-3, 0.1, 10.0):
        new, _ = paa_step(th, g, slip=lam, speed_mps=v, mu=mu, dt_s=dt)
        after = math.log(mu) - sum(a * b for a, b in zip(u, new))
        assert after == pytest.approx(y_err * math.exp(-q * dt), abs=1e-12)
    # Yi's component-wise listing (proof of Lemma 4) is the law of the errors Theta - Theta_hat:
    # p1~' = -g1 y~, p2~' = g2 lambda y~, p3~' = -g3 lambda ln lambda y~, p4~' = -g4 ln lambda y~,
    # p5~' = g5 v y~.  With y~ > 0 (estimate too low) every error but p1~ grows:
    assert y_err > 0
    dt = 1e-6
    new, _ = paa_step(th, g, slip=lam, speed_mps=v, mu=mu, dt_s=dt)
    d_err = [-(a - b) / dt for a, b in zip(new, th)]  # rate of Theta - Theta_hat
    listing = [
        -g[0] * y_err,
        g[1] * lam * y_err,
        -g[2] * lam * math.log(lam) * y_err,
        -g[3] * math.log(lam) * y_err,
        g[4] * v * y_err,
    ]
    assert d_err == pytest.approx(listing, rel=1e-4)
    assert d_err[0] < 0 and all(x > 0 for x in d_err[1:])
    with pytest.raises(ParameterError):
        paa_step(th, g, slip=lam, speed_mps=v, mu=0.0, dt_s=1e-3)


def test_lemma4_sign_projection():
    bound = TABLE_I
    wrong = [3.5, 3.0, 2.0, 1.2, 0.005]  # every component on the wrong side of Lemma 4
    p = lemma4_project(wrong, bound)
    assert p == [bound[0], bound[1], bound[2], bound[3], bound[4]]
    good = [3.0, 3.5, 2.9, 1.0, 0.012]  # Theta - Theta_hat = (+, -, -, +, -): unchanged
    assert lemma4_project(good, bound) == good
    assert lemma4_project(p, bound) == p  # idempotent
    assert lemma4_project(wrong, bound, include_p4=False)[3] == 1.2
    e = [b - t for b, t in zip(bound, lemma4_project(wrong, bound))]
    assert e[0] >= 0 and e[1] <= 0 and e[2] <= 0 and e[3] >= 0 and e[4] <= 0


def test_lemma4_conditions_of_the_scenarios(theta_road):
    lm = tyre.peak(ROAD)[0]
    kw = dict(initial_slip=0.002, speed_mps=30.0, slip_peak=lm)
    c = lemma4_conditions(theta_road, YiAdaptiveParams().theta0, DEFAULT_GAINS, **kw)
    assert (
        c["signs"]
        and c["ratio"]
        and c["gamma4"]
        and c["lemma4"]
        and c["gamma32"]
        and c["lemma3_gains"]
    )
    assert c["p4_case"] == 1.0
    assert c["theorem2"]  # (38) holds at the start
    assert c["gamma4_min"] < 0.1 < DEFAULT_GAINS[3]
    wrong = YiAdaptiveParams(ln_p1_0=3.6).theta0  # yi2002_wrong_signs
    assert not lemma4_conditions(theta_road, wrong, DEFAULT_GAINS, **kw)["signs"]
    allw = (3.401, 3.278, 2.747, 1.107, 0.008)  # yi2002_all_wrong_signs
    c = lemma4_conditions(theta_road, allw, DEFAULT_GAINS, **kw)
    assert not c["signs"] and not c["lemma4"] and c["p4_case"] == 2.0


def test_peak_slip_from_theta_eq11_12(theta_road):
    model = tyre.YiLogLinear.from_theta(TABLE_I)
    lm, mum = tyre.yi_peak(TABLE_I)
    _, _, p3, p4, p5 = TABLE_I
    p2 = TABLE_I[1]
    assert p3 * lm * (math.log(lm) + 1.0) - (p2 * lm - p4) == pytest.approx(
        0.0, abs=1e-9
    )  # eq. (12)
    s_num, mu_num = tyre.peak(model, method="numeric")
    assert lm == pytest.approx(s_num, abs=1e-6) and mum == pytest.approx(mu_num, rel=1e-9)
    for v in (
        0.0,
        30.0,
    ):  # eq. (11): the peak slip does not move with speed, the peak scales e^(-p5 v)
        lv, mv = tyre.yi_peak(TABLE_I, speed_mps=v)
        assert lv == pytest.approx(lm, abs=1e-12)
        assert (
            mv
            == pytest.approx(model.mu(lm, v), rel=1e-12)
            == pytest.approx(mum * math.exp(-p5 * v))
        )
    # no maximum below the cap -> the cap, footnote 4 (0.45)
    assert tyre.yi_peak((0.0, -1.0, 0.0, 1.0, 0.0))[0] == tyre.YI_SLIP_LIMIT
    # the road's eq. (8) fit puts the peak where eq. (7) has it (model error of (8))
    s_true, mu_true = tyre.peak(ROAD)
    s_fit, mu_fit = tyre.yi_peak(theta_road)
    assert abs(s_fit - s_true) < 0.001 and abs(mu_fit - mu_true) < 0.002


def test_pressure_law_gives_s_tilde_dot_eq_minus_xi_s_tilde():
    # quarter car of the scenarios: R 0.3, I 1, N 3924, d = C_a / m
    r, inertia, n, d, g, kb = 0.3, 1.0, 3924.0, 2.475e-4, 9.81, 9e-4
    a, e = r * r * n / inertia, r / inertia
    mu, v, lam_m, xi = 0.7, 25.0, 0.2, 10.0
    vdot = -g * mu - d * v * v  # (5)
    for s in (1.0, 5.0, 6.5):
        st = s - lam_m * v
        pb, _ = pressure_law(
            mb=1.0 / kb,
            mu=mu,
            speed_mps=v,
            s_tilde=st,
            slip_peak=lam_m,
            accel_mps2=vdot,
            a=a,
            b=0.0,
            c=g,
            d=d,
            e=e,
            xi=xi,
        )
        sdot = -(a + g) * mu - d * v * v + e * kb * pb  # (6), b = 0
        assert sdot - lam_m * vdot == pytest.approx(-xi * st, abs=1e-9)  # (13)-(15) with M_b exact


def _meas(*, v: float, slip: float, accel: float, t: float = 0.0) -> WheelMeasurement:
    return WheelMeasurement(
        t_s=t,
        wheel="fl",
        wheel_speed_radps=v * (1.0 - slip) / 0.3,
        wheel_radius_m=0.3157,
        reference_speed_mps=v,
        longitudinal_accel_mps2=accel,
        master_pressure_pa=150e5,
        vehicle_speed_mps=v,
    )


def test_brake_gain_law_sign_eq18():
    """Slip above the target (s_tilde > 0): less pressure per unit demand, M_b_hat falls (K_b_hat rises)."""
    for slip, falls in ((0.4, True), (0.05, False)):
        c = YiAdaptive(YiAdaptiveParams(gamma1=0, gamma2=0, gamma3=0, gamma4=0, gamma5=0))
        mb0 = c.mb
        cmd = c.step(_meas(v=25.0, slip=slip, accel=-7.0))
        assert cmd.pressure_pa > 0
        assert (c.mb < mb0) == falls and c.mb != mb0
        assert (c.s_tilde > 0) == falls


def test_registered_and_validated():
    assert {"yi_adaptive", "yi_ideal_peak_slip"} <= set(controllers.REGISTRY)
    assert controllers.REGISTRY["yi_adaptive"].params is YiAdaptiveParams
    assert YiIdealPeakSlip.needs_truth and not getattr(YiAdaptive, "needs_truth", False)
    c = controllers.make("yi_adaptive", params={"accel_source": "speed"})
    assert c.period_s == 0.001 and c.internals()["slip_peak_est"] == pytest.approx(0.2041, abs=1e-3)
    for bad in (
        {"accel_source": "gps"},
        {"gamma4": -1.0},
        {"slip_limit": 0.0},
        {"sign_projection": 1},
    ):
        with pytest.raises(ParameterError):
            controllers.make("yi_adaptive", params=bad)


# ------------------------------------------------------------------------------------------------
# Reproduction (closed loop)
# ------------------------------------------------------------------------------------------------


def test_lemma4_signs_underestimate_peak_slip_and_friction_whole_stop():
    """Theorems 1-2: with Lemma 4 signs, lambda_m_hat <= lambda_m and mu_m_hat <= mu_m(v) at every
    control instant of the stop; Lemma 3: the error signs are kept; Fig. 8: K_b_hat converges."""
    run = rep.run_case("yi2002_underestimation")
    assert run.result.error is None and run.result.metrics["stopped"]
    e = rep.estimate_errors(run)
    assert e["max_slip_over"] <= 0.0, e
    assert e["max_mu_over"] <= 0.0, e
    assert e["lemma4_signs_kept"] == 1.0
    # brake gain: from 1.0 to the true 0.9 N m/kPa; 1 % is the tolerance (it ends 0.1 % off)
    assert e["final_kb_nm_per_pa"] == pytest.approx(rep.KB_TRUE_NM_PER_PA, rel=0.01)
    # no excitation in the stop: the estimate is conservative and stays so (Yi on Fig. 8)
    assert e["final_slip_peak_est"] < e["slip_peak_true"] - 0.02


@pytest.mark.parametrize(
    "delta",
    [
        (-0.05, 0.05, 0.05, -0.0105, 0.001),  # half the default margins
        (-0.25, 0.25, 0.25, -0.0525, 0.005),  # 2.5 times
        (-0.15, 0.06, 0.25, 0.006, 0.003),  # p4~(0) < 0: case 2 of Lemma 4
    ],
)
def test_lemma4_underestimation_for_other_initial_estimates(theta_road, delta):
    t0 = [a + b for a, b in zip(theta_road, delta)]
    c = lemma4_conditions(
        theta_road,
        t0,
        DEFAULT_GAINS,
        initial_slip=0.002,
        speed_mps=30.0,
        slip_peak=tyre.peak(ROAD)[0],
    )
    assert c["lemma4"]
    run = rep.run_case(
        "yi2002_underestimation", params=dict(zip(("ln_p1_0", "p2_0", "p3_0", "p4_0", "p5_0"), t0))
    )
    e = rep.estimate_errors(run)
    assert e["max_slip_over"] <= 0.0 and e["max_mu_over"] <= 0.0, e


def test_same_on_an_exact_eq8_road(theta_road):
    """The plant's eq. (7) is not the estimator's eq. (8): on an exact eq. (8) road the result is
    the same, so the model mismatch is not what keeps the estimates low."""
    run = rep.run_case(
        "yi2002_underestimation",
        surfaces={"yi_table_i": {"model": "yi_loglinear", "theta": list(theta_road)}},
    )
    e = rep.estimate_errors(run, theta_true=theta_road)
    base = rep.estimate_errors(rep.run_case("yi2002_underestimation"))
    assert e["max_slip_over"] <= 0.0 and e["max_mu_over"] <= 0.0 and e["lemma4_signs_kept"] == 1.0
    assert abs(e["final_slip_peak_est"] - base["final_slip_peak_est"]) < 0.005


def test_wrong_signs_overshoot_fig9b_and_the_cap_keeps_the_stop():
    good = rep.run_case("yi2002_underestimation")
    wrong = rep.run_case("yi2002_wrong_signs")
    ew = rep.estimate_errors(wrong)
    assert ew["max_slip_over"] > 0.0  # Fig. 9(b): no underestimation of lambda_m (ours: +0.115)
    assert ew["max_mu_over"] > 0.0
    allw = rep.run_case("yi2002_all_wrong_signs")
    ea = rep.estimate_errors(allw)
    assert ea["final_slip_peak_est"] == pytest.approx(tyre.YI_SLIP_LIMIT)  # footnote 4
    for r in (wrong, allw):  # Yi: "the emergency braking maneuver was accomplished in both cases"
        m = r.result.metrics
        assert (
            r.result.error is None
            and m["stopped"]
            and max(m["lock_time_above_15kmh_s"].values()) == 0.0
        )
    # Yi: a bad lambda_m estimate lengthens the stop -- only when it runs far past the peak here
    assert (
        allw.result.metrics["stopping_distance_m"]
        > good.result.metrics["stopping_distance_m"] + 1.0
    )


def test_sign_projection_restores_underestimation(theta_road):
    """Our optional projection (not in the paper) with the road's Theta as bound, on the wrong-sign
    start of Fig. 9(b): the peak slip is underestimated again (Theorem 1) and the peak-friction
    overshoot falls from +0.173 to +0.0001.  The projection puts p1~ on the boundary 0, where
    Theorem 2's (38) does not hold, so Theorem 2 does not promise <= 0; the residual is within the
    0.0016 by which eq. (8) itself misplaces this road's peak friction (computed here)."""
    bound = dict(zip(("bound_ln_p1", "bound_p2", "bound_p3", "bound_p4", "bound_p5"), theta_road))
    run = rep.run_case("yi2002_wrong_signs", params={"sign_projection": True, **bound})
    e = rep.estimate_errors(run)
    model_error = abs(tyre.yi_peak(theta_road)[1] - tyre.peak(ROAD)[1])
    assert e["max_slip_over"] <= 0.0
    assert e["max_mu_over"] <= model_error


def test_stopping_distance_vs_ideal_and_locked():
    d = {
        n: rep.run_case(f"yi2002_{n}").result.metrics["stopping_distance_m"]
        for n in ("ideal", "underestimation", "locked")
    }
    # the ideal peak-slip law is a bound; Yi: "close to minimal braking distance" -- we read "close"
    # as within 5 % (ours: +3.1 %, the cost of the conservative peak slip 0.178 vs 0.231)
    assert d["ideal"] <= d["underestimation"] <= 1.05 * d["ideal"]
    assert d["underestimation"] < 0.8 * d["locked"]


def test_pe_open_loop_paa_converges():
    """Abstract: with persistent excitation the identified map converges.  The PAA alone on an exact
    eq. (8) road: V = Theta~^T Gamma^-1 Theta~ never increases (exact for the held-regressor step)
    and the map error falls ~9x in 1000 s; the parameters themselves converge far slower."""
    pe = rep.pe_open_loop()
    v = pe["lyapunov"]
    assert all(b <= a * (1.0 + 1e-12) for a, b in zip(v, v[1:]))
    assert v[-1] < 0.3 * v[0]
    assert pe["map_error"] < 0.15 * pe["initial_map_error"]
    assert abs(pe["peak"][0] - pe["peak_true"][0]) < 0.005


def test_why_no_convergence_within_a_stop():
    """The information the stop gives the PAA: eigenvalues of Gamma^1/2 E[U^T U] Gamma^1/2 over the
    adapting samples.  Only the level at the operating slip is fast; the slowest direction has a
    time constant > 1e4 s, against a 4 s stop, with or without our +-0.05 dither."""
    g = np.sqrt(np.array(DEFAULT_GAINS))
    for name in ("yi2002_underestimation", "yi2002_excitation"):
        run = rep.run_case(name)
        u = np.array(
            [regressor(d["slip"], d["speed_mps"]) for d in run.samples if d["adapting"] > 0]
        )
        w = np.linalg.eigvalsh((g[:, None] * (u.T @ u / len(u))) * g[None, :])
        assert 1.0 / w[0] > 1e4 * run.result.metrics["stopping_time_s"]
        assert 1.0 / w[-1] < 0.1


@pytest.mark.xfail(
    strict=True,
    reason="Not reproduced: the paper's convergence under persistent excitation "
    "does not happen within one emergency stop (PAA time constants 1e2-1e5 s, see above)",
)
def test_closed_loop_estimate_converges_with_excitation():
    e = rep.estimate_errors(rep.run_case("yi2002_excitation"))
    assert abs(e["final_slip_peak_est"] - e["slip_peak_true"]) < 0.01


def test_reproduction_rows():
    rows = rep.reproduce()
    assert rows and all(math.isfinite(r["ours"]) for r in rows)
    by = {(r["case"], r["quantity"]): r for r in rows}
    case = "Lemma 4 signs (Fig. 5-8, 9a)"
    assert by[(case, "max(lambda_m_hat - lambda_m)")]["ours"] <= 0.0
    assert by[(case, "max(mu_m_hat - mu_m(v))")]["ours"] <= 0.0
