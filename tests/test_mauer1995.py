"""Mauer 1995 (seed 002): the fuzzy ABS controller ``fuzzy_mauer``, our PI ``mauer_pi``, and the
reproduction of the published comparison (scenarios/papers/mauer1995.py).

Unit tests: membership classes, the appendix rules, centroid, decision FSM (9-sample rule and
blockage), 7-level quantisation, slip prediction, measurement noise. Reproduction: stopping
distances on the rough road with ice 14-26 m beside Mauer's 54 m (fuzzy) and 61 m (PI), slip on
ice, timing of the ice patch. ``python -m pytest -q -s tests/test_mauer1995.py`` prints the table.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_mj import controllers
from abs_mj.brakes import QuantisedTorqueActuator
from abs_mj.controllers.base import WheelMeasurement
from abs_mj.controllers.mauer1995 import (
    CENTRES,
    CLASSES,
    RULES,
    DecisionLogic,
    FuzzyMauer,
    FuzzyMauerParams,
    FuzzyRuleBase,
    MauerPi,
    MauerPiParams,
    RoadState,
    SlipPredictor,
    centroid,
    membership,
    quantise_torque,
)
from abs_mj.errors import ParameterError
from abs_mj.interfaces import TorqueDemand
from abs_mj.scenarios.papers import format_rows
from abs_mj.scenarios.papers import mauer1995 as repro

# ---------------------------------------------------------------------------------------------
# Membership classes (sec. IV, Fig. 6)
# ---------------------------------------------------------------------------------------------


def test_six_sinusoidal_classes():
    assert CLASSES == ("ZERO", "ZS", "SMALL", "MEDIUM", "LARGE", "VLARGE")
    assert [CENTRES[c] for c in CLASSES] == [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    for c in CLASSES:
        assert membership(CENTRES[c], c) == 1.0
    # raised cosine of half-width 2: 0.5 (1 + cos(pi d / 2))
    assert membership(1.0, "ZS") == pytest.approx(0.5)
    assert membership(2.5, "ZS") == pytest.approx(0.5 * (1 + math.cos(math.pi * 0.25)))
    assert membership(4.0, "ZS") == 0.0 and membership(7.9, "SMALL") == 0.0
    # shoulders: ZERO below the range, VLARGE above it (slip above 10 %)
    assert membership(-3.0, "ZERO") == 1.0 and membership(15.0, "VLARGE") == 1.0
    assert membership(15.0, "LARGE") == 0.0 and membership(-1.0, "ZS") == 0.0


def test_classes_partition_the_universe():
    for x in np.linspace(-1.0, 12.0, 131):
        total = sum(membership(float(x), c) for c in CLASSES)
        assert total == pytest.approx(1.0, abs=1e-12), x


# ---------------------------------------------------------------------------------------------
# The rules (appendix)
# ---------------------------------------------------------------------------------------------

APPENDIX = {
    # name: (state, {(variable, class, negated)}, consequent) -- read off the appendix text
    "DRY1": ("DRY", {("GLPRED", "VLARGE", True)}, "LARGE"),
    "DRY2": ("DRY", {("GLISS", "LARGE", False), ("COUPLE", "LARGE", False)}, "MEDIUM"),
    "DRY3": (
        "DRY",
        {("GLISS", "SMALL", False), ("COUPLE", "LARGE", False), ("GLPRED", "VLARGE", True)},
        "LARGE",
    ),
    "DRY4": (
        "DRY",
        {("GLISS", "MEDIUM", False), ("GLPRED", "VLARGE", True), ("COUPLE", "LARGE", False)},
        "LARGE",
    ),
    "ICE7": ("ICE", {("GLISS", "ZS", False), ("COUPLE", "ZS", False)}, "ZS"),
    "ICE5": ("ICE", {("GLISS", "ZERO", False)}, "SMALL"),
    "ICE8": ("ICE", {("GLISS", "SMALL", False)}, "ZERO"),
    "BLOCKAGE": (None, {("GLISS", "VLARGE", False), ("GLPRED", "VLARGE", False)}, "ZERO"),
    "WET10": ("WET", {("GLISS", "ZS", False), ("GLPRED", "LARGE", True)}, "SMALL"),
    "WET11": ("WET", {("GLISS", "SMALL", False)}, "ZS"),
    "WET12": ("WET", {("GLISS", "ZERO", False), ("GLPRED", "LARGE", True)}, "SMALL"),
}


def test_the_eleven_appendix_rules():
    assert len(RULES) == 11
    assert [r.name for r in RULES] == list(APPENDIX)
    for r in RULES:
        state, ants, cons = APPENDIX[r.name]
        assert (r.state.name if r.state is not None else None) == state, r.name
        assert set(r.antecedents) == ants, r.name
        assert r.consequent == cons, r.name


def _out(gliss, glpred, couple, state):
    return FuzzyRuleBase().evaluate(gliss=gliss, glpred=glpred, couple=couple, state=state)


def test_only_the_active_state_rules_fire():
    fb = FuzzyRuleBase()
    fb.evaluate(gliss=0.0, glpred=0.0, couple=0.0, state=RoadState.DRY)
    assert {n for n, a in fb.strengths.items() if a > 0} == {"DRY1"}
    fb.evaluate(gliss=0.0, glpred=0.0, couple=0.0, state=RoadState.ICE)
    assert {n for n, a in fb.strengths.items() if a > 0} == {"ICE5"}
    fb.evaluate(gliss=0.0, glpred=0.0, couple=0.0, state=RoadState.WET)
    assert {n for n, a in fb.strengths.items() if a > 0} == {"WET12"}
    # the blockage rule names no state: it fires in every state
    fb.evaluate(gliss=12.0, glpred=12.0, couple=8.0, state=RoadState.WET)
    assert fb.strengths["BLOCKAGE"] == 1.0
    # in the blockage state nothing else can fire: no belief, no torque
    assert _out(3.0, 3.0, 8.0, RoadState.BLOCKAGE) == 0.0


def test_control_surfaces_match_the_papers_descriptions():
    D, I, W = RoadState.DRY, RoadState.ICE, RoadState.WET  # noqa: E741  (the paper's letters)
    # Fig. 7/8: maximum at low slip; "dips to 7.5" where DRY2 joins near 8 % slip at high torque;
    # "above 10 % slippage the controller output is zero" (0.59 of 10 quantises to 0 N m); large
    # predicted slip "reduces the output signal further to below three"
    assert _out(0.0, 0.0, 8.33, D) == pytest.approx(8.0)
    assert 6.8 < _out(8.0, 8.0, 8.33, D) < 7.6
    assert _out(11.0, 11.0, 8.33, D) < 0.6
    assert _out(5.0, 10.0, 8.33, D) < 3.0
    # Fig. 9: "increasing the fuzzy output to a value up to four as the slip ratio decreases"
    assert _out(0.0, 0.0, 2.0, I) == pytest.approx(4.0)
    assert (
        max(_out(g, g, c, I) for g in np.linspace(0, 10, 41) for c in (0, 1, 2, 3, 5, 8))
        <= 4.0 + 1e-9
    )
    # "reductions to 10 % of maximum torque as the slip ratio increases to 4 % or above"
    assert all(_out(g, g, 2.0, I) <= 1.0 for g in np.linspace(4.0, 15.0, 23))
    # the flat region (slip 2-5 %, torque 0-3): a torque "appropriate for ice", around one
    region = [_out(g, g, c, I) for g in np.linspace(2.0, 5.0, 7) for c in (1.0, 2.0, 3.0)]
    assert 0.5 < min(region) and max(region) <= 2.0 + 1e-9
    # Fig. 10: wet rules "an essentially proportional controller": falling with slip
    wet = [_out(g, g, 3.33, W) for g in (0.0, 2.0, 3.0, 4.0, 6.0)]
    assert wet == sorted(wet, reverse=True) and wet[0] == pytest.approx(4.0) and wet[-1] == 0.0


# ---------------------------------------------------------------------------------------------
# Centroid (Mamdani min, max, centre of area)
# ---------------------------------------------------------------------------------------------


def test_centroid():
    for c in ("ZS", "SMALL", "MEDIUM", "LARGE"):
        assert centroid([(c, 1.0)]) == pytest.approx(CENTRES[c], abs=1e-9)
        assert centroid([(c, 0.3)]) == pytest.approx(
            CENTRES[c], abs=1e-9
        )  # clipping keeps symmetry
    # the ZERO half-class on 0..10: 1 - 4 / pi^2 analytically (grid of 0.01: within 0.005)
    assert centroid([("ZERO", 1.0)]) == pytest.approx(1.0 - 4.0 / math.pi**2, abs=0.005)
    assert centroid([("MEDIUM", 1.0), ("LARGE", 1.0)]) == pytest.approx(7.0)
    # a weaker rule pulls less
    assert 7.0 < centroid([("MEDIUM", 0.3), ("LARGE", 1.0)]) < 8.0
    assert centroid([]) == 0.0 and centroid([("LARGE", 0.0)]) == 0.0


# ---------------------------------------------------------------------------------------------
# Decision logic (sec. III, Fig. 5)
# ---------------------------------------------------------------------------------------------


def _logic(state=RoadState.DRY) -> DecisionLogic:
    return DecisionLogic(initial_state=state)


def test_blockage_is_detected_at_the_state_limit():
    for state, limit in ((RoadState.DRY, 0.14), (RoadState.WET, 0.10), (RoadState.ICE, 0.08)):
        lg = _logic(state)
        assert lg.step(slip=limit - 0.001, slip_pred=0.5, couple=8.0) == state
        assert (
            lg.step(slip=limit + 0.001, slip_pred=limit + 0.001, couple=8.0) == RoadState.BLOCKAGE
        )
    # a wheel already recovering (prediction below the limit) is not declared blocked again
    lg = _logic(RoadState.ICE)
    assert lg.step(slip=0.12, slip_pred=0.03, couple=0.0) == RoadState.ICE


def test_blockage_ends_in_ice_when_the_prediction_recovers():
    lg = _logic()
    lg.step(slip=0.30, slip_pred=0.40, couple=8.0)
    assert lg.state == RoadState.BLOCKAGE
    for _ in range(50):  # stays as long as the predicted slip is high, whatever the torque
        assert lg.step(slip=0.20, slip_pred=0.05, couple=0.0) == RoadState.BLOCKAGE
    assert lg.step(slip=0.15, slip_pred=0.039, couple=0.0) == RoadState.ICE


def test_road_change_needs_more_than_nine_samples_out_of_band():
    lg = _logic(RoadState.ICE)
    for k in range(9):  # nine out-of-band samples are not enough ("more than nine")
        assert lg.step(slip=0.005, slip_pred=0.005, couple=3.33, applied=3.33) == RoadState.ICE
        assert lg.count == k + 1
    assert lg.step(slip=0.005, slip_pred=0.005, couple=3.33, applied=3.33) == RoadState.DRY
    assert lg.transitions == 1


def test_one_sample_in_band_restarts_the_count():
    lg = _logic(RoadState.ICE)
    for _ in range(8):
        lg.step(slip=0.005, slip_pred=0.005, couple=3.33, applied=3.33)
    lg.step(slip=0.05, slip_pred=0.05, couple=3.33, applied=3.33)  # slip back in the ice band
    assert lg.count == 0
    for _ in range(9):
        lg.step(slip=0.005, slip_pred=0.005, couple=3.33, applied=3.33)
    assert lg.state == RoadState.ICE
    # low torque (applied or commanded) is no test of the road
    lg = _logic(RoadState.ICE)
    for _ in range(30):
        assert lg.step(slip=0.0, slip_pred=0.0, couple=1.67, applied=1.67) == RoadState.ICE
    for _ in range(30):
        assert lg.step(slip=0.0, slip_pred=0.0, couple=3.33, applied=1.67) == RoadState.ICE


def test_ice_to_wet_and_wet_to_dry():
    lg = _logic(RoadState.ICE)
    for _ in range(10):
        lg.step(slip=0.03, slip_pred=0.03, couple=3.33, applied=3.33)
    assert lg.state == RoadState.WET
    for _ in range(10):  # 3 % at a moderate torque is wet, not dry
        lg.step(slip=0.03, slip_pred=0.03, couple=3.33, applied=3.33)
    assert lg.state == RoadState.WET
    for _ in range(10):
        lg.step(slip=0.01, slip_pred=0.01, couple=3.33, applied=3.33)
    assert lg.state == RoadState.DRY


def test_dry_leaves_only_through_blockage():
    lg = _logic(RoadState.DRY)
    for slip in np.linspace(0.0, 0.139, 200):
        assert (
            lg.step(slip=float(slip), slip_pred=float(slip), couple=8.33, applied=8.33)
            == RoadState.DRY
        )


# ---------------------------------------------------------------------------------------------
# Output quantisation (sec. V-VI) and slip prediction (sec. III)
# ---------------------------------------------------------------------------------------------


def test_seven_level_quantisation():
    levels = sorted({quantise_torque(float(t)) for t in np.linspace(-100.0, 2500.0, 2601)})
    assert levels == [0.0, 250.0, 500.0, 750.0, 1000.0, 1250.0, 1500.0]
    assert quantise_torque(124.9) == 0.0 and quantise_torque(125.0) == 250.0  # nearest, ties up
    assert quantise_torque(1374.0) == 1250.0 and quantise_torque(1e6) == 1500.0
    assert quantise_torque(-5.0) == 0.0 and quantise_torque(float("nan")) == 0.0
    # the fuzzy output scale: LARGE = 8 of 10 -> 1200 N m -> 1250 N m; SMALL = 4 -> 600 -> 500
    assert (
        quantise_torque(8.0 / 10.0 * 1500.0) == 1250.0
        and quantise_torque(4.0 / 10.0 * 1500.0) == 500.0
    )
    # the same rule as the project's quantising actuator, so it passes our levels unchanged
    act = QuantisedTorqueActuator(dt_s=0.0005)
    for t in np.linspace(0.0, 1600.0, 161):
        assert act.quantise(float(t)) == quantise_torque(float(t))


def test_slip_prediction():
    # average of the past nine samples; derivative of the average; 7-sample horizon (35 ms / 5 ms)
    p = SlipPredictor(horizon_samples=7.0)
    for _ in range(20):
        assert p.update(0.05) == pytest.approx(0.05)
    p = SlipPredictor(horizon_samples=7.0)
    r = 0.01
    for k in range(20):
        pred = p.update(k * r)
    lam = 19 * r
    assert p.average == pytest.approx(lam - 4 * r)  # the 9-sample mean lags four samples
    assert p.slope == pytest.approx(r)
    assert pred == pytest.approx(lam + 3 * r)  # the prediction leads the average by 7 samples
    # least-squares variant: exact for a ramp
    q = SlipPredictor(method="least_squares", window=5, horizon_samples=7.0)
    for k in range(10):
        pred = q.update(k * r)
    assert pred == pytest.approx(9 * r + 7 * r)
    # start of braking: the average uses what it has
    s = SlipPredictor()
    s.update(0.02)
    s.update(0.04)
    assert s.average == pytest.approx(0.03)
    with pytest.raises(ParameterError):
        SlipPredictor(method="spline")


def test_prediction_recovers_before_the_slip_does():
    """Mauer sec. III: the predictor lets the controller act several samples before recovery."""
    p = SlipPredictor(horizon_samples=7.0)
    slips = [0.5] * 12 + [0.5 - 0.04 * k for k in range(1, 13)]  # a stalled wheel spinning back up
    first_pred = first_slip = None
    for k, s in enumerate(slips):
        pred = p.update(s)
        if first_pred is None and pred < 0.04:
            first_pred = k
        if first_slip is None and p.average < 0.04:
            first_slip = k
    assert first_pred is not None and (first_slip is None or first_pred + 3 <= first_slip)


# ---------------------------------------------------------------------------------------------
# The controller object: measurement path, noise, registry
# ---------------------------------------------------------------------------------------------


def _meas(t: float, v: float, omega: float, torque_pa: float = 0.0) -> WheelMeasurement:
    return WheelMeasurement(
        t_s=t,
        wheel="fl",
        wheel_speed_radps=omega,
        wheel_radius_m=0.30,
        reference_speed_mps=v,
        longitudinal_accel_mps2=-9.0,
        master_pressure_pa=150e5,
        vehicle_speed_mps=v,
        wheel_pressure_pa=torque_pa,
    )


def test_registered_with_the_papers_defaults():
    info = controllers.REGISTRY["fuzzy_mauer"]
    assert "Mauer 1995" in info.paper and info.params is FuzzyMauerParams
    p = FuzzyMauerParams()
    assert (
        p.period_s,
        p.max_torque_nm,
        p.levels,
        p.average_samples,
        p.transition_samples,
        p.prediction_horizon_s,
        p.blockage_slip_dry,
        p.slip_input_max,
    ) == (0.005, 1500.0, 7, 9, 9, 0.035, 0.14, 0.15)
    assert "mauer_pi" in controllers.REGISTRY
    c = controllers.make("fuzzy_mauer", params={"noise_amplitude": 0.02, "noise_seed": 4})
    assert isinstance(c, FuzzyMauer) and c.period_s == 0.005
    with pytest.raises(ParameterError):
        FuzzyMauerParams(gliss_signal="median")
    with pytest.raises(ParameterError):
        FuzzyMauerParams(initial_state="snow")
    with pytest.raises(ParameterError):
        MauerPiParams(ti_s=0.0)


def test_fuzzy_commands_seven_levels_and_starts_on_the_dry_rules():
    c = FuzzyMauer()
    c.reset()
    outs = set()
    cmd = c.step(_meas(0.0, 30.0, 100.0))
    assert isinstance(cmd, TorqueDemand) and cmd.torque_nm == 1250.0  # DRY1: LARGE at zero slip
    for k in range(1, 400):
        slip = 0.3 * (1 + math.sin(k / 7.0)) / 2
        cmd = c.step(
            _meas(k * 0.005, 30.0, 100.0 * (1 - slip), torque_pa=cmd.torque_nm / 24.2 * 1e5)
        )
        outs.add(cmd.torque_nm)
        assert set(c.internals()) >= {"road_state", "slip_pred", "fuzzy_out", "torque_cmd_nm"}
    assert outs <= {0.0, 250.0, 500.0, 750.0, 1000.0, 1250.0, 1500.0}
    assert c.step(_meas(3.0, 0.5, 1.0)) is None  # below the switch-off speed: driver brakes through


def test_measurement_noise_is_seeded_and_bounded():
    def noise(seed: int, amp: float = 0.02) -> list[float]:
        c = FuzzyMauer(FuzzyMauerParams(noise_amplitude=amp, noise_seed=seed))
        c.reset()
        out = []
        for k in range(300):
            c.step(_meas(k * 0.005, 30.0, 100.0 * 0.97))
            i = c.internals()
            out.append(i["slip_measured"] - i["slip_true"])
        return out

    a, b = noise(1), noise(1)
    assert a == b  # deterministic
    assert a != noise(2)
    assert max(abs(x) for x in a) <= 0.02 and max(abs(x) for x in a) > 0.018  # "up to +-2 %"
    assert abs(float(np.mean(a))) < 0.003  # zero mean
    assert noise(1, amp=0.0) == [0.0] * 300
    c = FuzzyMauer(FuzzyMauerParams(noise_amplitude=0.02, noise_seed=1))
    c.reset()
    first = [c.step(_meas(k * 0.005, 30.0, 97.0)) for k in range(50)]
    c.reset()  # reset restarts the noise sequence
    assert [c.step(_meas(k * 0.005, 30.0, 97.0)) for k in range(50)] == first


def test_mauer_pi_law():
    c = MauerPi(MauerPiParams(kp_nm=4000.0, ti_s=0.1, adapt_radius=False))
    c.reset()
    cmd = c.step(
        _meas(0.0, 30.0, 100.0 * (1 - 0.08))
    )  # at the reference: the integrator's full torque
    assert cmd.torque_nm == pytest.approx(1500.0)
    cmd = c.step(_meas(0.005, 30.0, 100.0 * (1 - 0.18)))  # 10 % too much slip
    assert cmd.torque_nm == pytest.approx(1500.0 - 4000.0 * 0.005 / 0.1 * 0.1 - 4000.0 * 0.1)
    for k in range(200):
        cmd = c.step(
            _meas(0.01 + k * 0.005, 30.0, 10.0)
        )  # locked: output and integrator clamp at 0
    assert cmd.torque_nm == 0.0 and c.integral_nm == 0.0


# ---------------------------------------------------------------------------------------------
# The reproduction (Figs. 12, 15, 16/17)
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs() -> dict[str, dict]:
    return {
        "a": repro.run(repro.SMOOTH),
        "b_fuzzy": repro.run(repro.ROUGH_FUZZY),
        "b_pi": repro.run(repro.ROUGH_PI),
        "b_mauer_pi": repro.run(repro.ROUGH_PI, controller=repro.MAUER_PI),
        "c": repro.run(repro.NOISY),
    }


def test_print_table(runs):
    r = runs
    rows = [
        {
            "case": "(b) fuzzy_mauer, rough, ice 14-26 m",
            "quantity": "stopping distance",
            "ours": r["b_fuzzy"]["stop_m"],
            "theirs": repro.PAPER_FUZZY_STOP_M,
            "unit": "m",
            "note": "Fig. 17",
        },
        {
            "case": f"(b) PI ({repro.pi_controller_name()})",
            "quantity": "stopping distance",
            "ours": r["b_pi"]["stop_m"],
            "theirs": repro.PAPER_PI_STOP_M,
            "unit": "m",
            "note": "Fig. 16",
        },
        {
            "case": "(b) PI (mauer_pi)",
            "quantity": "stopping distance",
            "ours": r["b_mauer_pi"]["stop_m"],
            "theirs": repro.PAPER_PI_STOP_M,
            "unit": "m",
            "note": "ours, smooth-road tuned",
        },
        {
            "case": "(a) fuzzy_mauer, smooth",
            "quantity": "max slip on ice",
            "ours": r["a"]["ice_slip_max"],
            "theirs": repro.PAPER_ICE_SLIP_MAX,
            "unit": "-",
            "note": "Fig. 12",
        },
        {
            "case": "(b) fuzzy_mauer, rough",
            "quantity": "max slip on ice",
            "ours": r["b_fuzzy"]["ice_slip_max"],
            "theirs": repro.PAPER_ICE_SLIP_MAX,
            "unit": "-",
            "note": "Fig. 13",
        },
        {
            "case": "(c) fuzzy_mauer, rough + 2 % noise",
            "quantity": "stopping distance",
            "ours": r["c"]["stop_m"],
            "theirs": None,
            "unit": "m",
            "note": "Fig. 15",
        },
    ]
    print("\n" + format_rows(rows))
    for v in r.values():
        assert math.isfinite(v["stop_m"])


def test_fuzzy_limits_slip_on_ice_to_50_percent(runs):
    """Mauer sec. VI (Fig. 12): "Wheel slippage is limited to a maximum of 50 %" on ice."""
    assert runs["a"]["ice_slip_max"] <= repro.PAPER_ICE_SLIP_MAX
    assert runs["b_fuzzy"]["ice_slip_max"] <= repro.PAPER_ICE_SLIP_MAX
    # and it does so better than the PI, which runs the wheel into lock on ice
    assert runs["b_fuzzy"]["ice_slip_max"] < runs["b_pi"]["ice_slip_max"]


def test_ice_patch_spans_half_a_second_to_one_second(runs):
    """Figs. 12/13 "ice between 0.5 s and 1.0 s" and Figs. 16/17 "ice between 14 and 26 m" are the
    same road: with ice placed at 14-26 m the fuzzy-braked car is on it from ~0.5 s to ~1.0 s
    (tolerance 0.05 s, a tenth of the segment, for times read off a figure axis)."""
    assert runs["a"]["ice_t0_s"] == pytest.approx(repro.PAPER_ICE_T0_S, abs=0.05)
    assert runs["a"]["ice_t1_s"] == pytest.approx(repro.PAPER_ICE_T1_S, abs=0.05)


def test_pi_stopping_distance_agrees_with_fig16(runs):
    """pi_slip in Mauer's set-up within STOP_TOLERANCE (10 %, see scenarios/papers/mauer1995.py)
    of Mauer's 61 m (64.2 m measured after the plant's load-transfer mass fix)."""
    ours = runs["b_pi"]["stop_m"]
    assert abs(ours - repro.PAPER_PI_STOP_M) <= repro.STOP_TOLERANCE * repro.PAPER_PI_STOP_M, ours


@pytest.mark.xfail(
    strict=True,
    reason=(
        "NOT REPRODUCED since the plant fix of Mauer's load transfer (the transferred load's mass is now "
        "decelerated too, so the quarter car cannot brake above mu g) and the wheel now running in one "
        "ISO 8608 track (not the mean of two): our smooth-road-tuned mauer_pi stops in 70.0 m vs 61 m "
        "(+15 %; before the fix 57 m). pi_slip, the registered PI, is within 10 % (64.2 m)."
    ),
)
def test_mauer_pi_stopping_distance_agrees_with_fig16(runs):
    ours = runs["b_mauer_pi"]["stop_m"]
    assert abs(ours - repro.PAPER_PI_STOP_M) <= repro.STOP_TOLERANCE * repro.PAPER_PI_STOP_M, ours


@pytest.mark.xfail(
    strict=True,
    reason=(
        "NOT REPRODUCED: fuzzy_mauer stops in ~86 m on the rough road vs Mauer's 54 m (+59 %; 71 m before "
        "the load-transfer mass fix and the one-track road). "
        "Why (scenarios/papers/mauer1995.py sensitivity rows): the 'quantised' actuator steps the "
        "torque instantly, so each 0 <-> 1250 N m step throws the measured slip by 5-10 % and the "
        "rough road's load dips trip blockage -> ice-state probing cycles (with a 22 ms first-order "
        "servo, Mauer's 'servoamplifier and brake modeled as continuous elements': 61 m); the rule "
        "base caps the output at LARGE = 1250 N m; on class B roads: 57 m; below ~6 m/s the measured "
        "slip is dominated by the wheel carrier's fore-aft oscillation and the ice state never ends."
    ),
)
def test_fuzzy_stopping_distance_agrees_with_fig17(runs):
    ours = runs["b_fuzzy"]["stop_m"]
    assert abs(ours - repro.PAPER_FUZZY_STOP_M) <= repro.STOP_TOLERANCE * repro.PAPER_FUZZY_STOP_M


@pytest.mark.xfail(
    strict=True,
    reason=(
        "NOT REPRODUCED: Mauer's PI stops 7 m longer than his fuzzy controller (61 vs 54 m); here the PI "
        "(pi_slip in Mauer's set-up: 64 m; our mauer_pi: 70 m) stops ~15-20 m shorter than fuzzy_mauer "
        "(86 m). It holds in no sensitivity case (servo, class B road, dry peak 0.9); only PI tunings "
        "more cautious than ours (Kp <= 1000 N m, Ti >= 0.1 s: 68-85 m on the smooth road) would lose."
    ),
)
def test_fuzzy_stops_shorter_than_pi(runs):
    assert runs["b_fuzzy"]["stop_m"] < runs["b_pi"]["stop_m"]


def test_mauer_pi_defaults_are_the_smooth_road_best():
    """mauer_pi's Kp, Ti: the shortest smooth-road stop of the grid; here its four neighbours."""
    p = MauerPiParams()
    grid = repro.pi_tuning_grid(kps=(p.kp_nm / 2, p.kp_nm, p.kp_nm * 2), tis=(p.ti_s,))
    grid += repro.pi_tuning_grid(kps=(p.kp_nm,), tis=(p.ti_s / 2, p.ti_s * 2))
    best = min(grid, key=lambda g: g[2])
    assert (best[0], best[1]) == (p.kp_nm, p.ti_s), grid
