"""Mauer 1995, "A Fuzzy Logic Controller for an ABS Braking System", IEEE Trans. Fuzzy Systems 3(4),
381-388 (seed 002): the fuzzy ABS controller with discrete road-condition identification
(``fuzzy_mauer``) and the discrete PI slip controller Mauer compares it with (``mauer_pi``).

The seed text was extracted from a PDF; the figures (Figs. 5-10: state diagram, membership classes,
control surfaces) did not survive, so parts of the controller are rebuilt from the prose. Every
piece below says which part of the paper it implements and how sure we are:

  [sure]   stated in the paper's text in so many words;
  [likely] the paper's words leave one natural reading, which we took;
  [ours]   the paper gives no value or form; our choice, with the reason.

Signal path of ``fuzzy_mauer`` per 5 ms sample (Mauer Fig. 11 "closed-loop ABS braking control")::

    omega, v_ref -> slip lambda (+ optional seeded noise, Fig. 14/15)
      -> SlipPredictor: 9-sample average, numerical derivative, predicted slip (sec. III)
      -> DecisionLogic: FSM dry / wet / ice / blockage (Fig. 5, sec. III)
      -> FuzzyRuleBase: 11 rules of the appendix, six sinusoidal classes, Mamdani min + centroid
         (sec. IV, Fig. 6, appendix)
      -> 7-level quantised torque 0-1500 N m (sec. V-VI) -> TorqueDemand
      -> fed back as the COUPLE input one sample later (sec. IV "a delay of one sampling period")

Universes (sec. IV, Fig. 6). "Each crisp variable is defined in terms of six fuzzy classes ranging
from 'zero' to 'very large'... Each membership function is defined as a sinusoid"; the appendix names
them ZERO, ZS, SMALL, MEDIUM, LARGE, VLARGE [sure]. "Braking torque input and fuzzy controller output
both are scaled so that they have a range from zero to 10, where 10 represents the maximum available
braking torque" [sure]. The class shapes of Fig. 6 are lost: we use six raised-cosine classes with
centres 0, 2, 4, 6, 8, 10 on the 0-10 universe and half-width 2 (each pair of neighbours sums to 1),
the end classes held at 1 outside the range [likely: Fig. 6's axis "class range 0 .1 ... 1" and
"sinusoid"]. The slip variables GLISS / GLPRED are read in per cent on the same 0-10 universe, i.e.
class range 1.0 = 10 % slip [likely, from the control surfaces, not from a stated scale]: it is the
one scaling under which the paper's descriptions of Figs. 7-10 all come out of the appendix rules:

  * dry, Fig. 7/8: "above 10 % slippage the controller output is zero" (GLISS and GLPRED VLARGE
    leave only the blockage rule: centroid of ZERO 0.59 of 10, quantised to 0 N m); the output
    "dips to 7.5" where DRY2 (MEDIUM) joins DRY1 (LARGE) near 8 % slip at high torque (ours:
    7.0-7.5); "large predicted slip ratio values reduce the output signal further to below three"
    (no dry rule fires with GLPRED VLARGE: 0);
  * ice, Fig. 9: "increasing the fuzzy output to a value up to four as the slip ratio decreases"
    (ICE rule GLISS ZERO -> SMALL = 4); "reductions to 10 % of maximum torque as the slip ratio
    increases to 4 % or above" (ZERO, centroid 0.59); "a flat region bounded by slip 2-5 % and
    torque 0-3 in which the output signal is slightly above one" (ours: from ZS = 2 at 2 % slip
    down to 0.6-0.7 at 4-5 %; flatter in Mauer's figure than here);
  * the paper's dry optimum "approximately 8 %" is the LARGE class and ice's "2 %" the ZS class.
  * The rule base can never ask for more than LARGE: the fuzzy output tops out at 8 of 10, i.e.
    1200 N m, quantised to 1250 N m. The 1500 N m level is never used.

The paper also says "the range of input values for control is zero to 15 %" [sure]; we clip slip
inputs to [0, 15 %], which changes nothing beyond 10 % where VLARGE is already 1.

GLISS is the 9-sample average slip, not the newest sample [likely]: sec. IV introduces the average
"to smooth out the inherently noisy slip ratio signal", and with +-2 % noise (Fig. 15) Mauer sees
"virtually unaffected" performance and a single 0.02 s excursion on ice, which a rule base fed the
raw noisy slip (ZERO vs SMALL on ice is 0 vs 4 % slip) would not give. ``gliss_signal =
"measured"`` switches to the newest sample.

Everything here is pure Python (no MuJoCo, no CAN): the controller sees only WheelMeasurement.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from abs_mj.controllers.base import register
from abs_mj.controllers.coordinator import AbsCoordinator
from abs_mj.controllers.estimator import RollingRadiusAdaptation
from abs_mj.errors import ParameterError
from abs_mj.interfaces import BrakeCommand, TorqueDemand, WheelMeasurement
from abs_mj.validation import check_bool, check_choice, check_int, check_range

__all__ = [
    "CLASSES",
    "DecisionLogic",
    "FuzzyMauer",
    "FuzzyMauerParams",
    "FuzzyRuleBase",
    "MauerPi",
    "MauerPiParams",
    "RULES",
    "RoadState",
    "SlipPredictor",
    "centroid",
    "membership",
    "quantise_torque",
]

# --------------------------------------------------------------------------------------------
# Membership classes (sec. IV, Fig. 6)
# --------------------------------------------------------------------------------------------

CLASSES: tuple[str, ...] = ("ZERO", "ZS", "SMALL", "MEDIUM", "LARGE", "VLARGE")
"""The six classes of the appendix, from 'zero' to 'very large' [sure: names; order likely]."""
UNIVERSE_MAX = 10.0
_BAR_PA = 1.0e5
"""Every fuzzy variable lives on 0..10 (sec. IV) [sure for torque and output; likely for slip]."""
_SPACING = UNIVERSE_MAX / (len(CLASSES) - 1)  # 2.0: class centres 0, 2, ..., 10 [likely]
CENTRES: dict[str, float] = {c: i * _SPACING for i, c in enumerate(CLASSES)}


def membership(x: float, cls: str) -> float:
    """Degree of membership of ``x`` (0..10 universe) in class ``cls``.

    Sinusoidal (raised-cosine) class: 0.5 (1 + cos(pi (x - c) / w)) for |x - c| <= w, w = 2 (the
    class spacing), 0 outside; ZERO stays 1 below 0, VLARGE stays 1 above 10 (shoulders).
    Sec. IV / Fig. 6: "each membership function is defined as a sinusoid" [sure]; centres, width
    and shoulders [likely].
    """
    c = CENTRES[cls]
    if cls == "ZERO" and x <= c:
        return 1.0
    if cls == "VLARGE" and x >= c:
        return 1.0
    d = abs(x - c)
    if d >= _SPACING:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * d / _SPACING))


# Output universe sampled for the centroid (resolution 0.01 of the 0..10 range).
_GRID = np.linspace(0.0, UNIVERSE_MAX, 1001)
_CLASS_ON_GRID: dict[str, np.ndarray] = {
    c: np.array([membership(float(x), c) for x in _GRID]) for c in CLASSES
}


def centroid(clipped: list[tuple[str, float]]) -> float:
    """Mamdani defuzzification: each rule's consequent class clipped at its firing strength (min),
    aggregated by max, centre of area on 0..10. ``clipped`` = [(class, strength), ...].

    Sec. IV: "The output of each rule is the minimum of the belief in the membership of each
    function. Output defuzzification is performed by computing the centroid of all minima according
    to Mamdami's method" [sure: min, centroid; max-aggregation likely]. When no rule fires (e.g. the
    blockage state with the slip back below VLARGE) the output is 0 [ours: no belief, no torque].
    """
    agg = None
    for cls, alpha in clipped:
        if alpha <= 0.0:
            continue
        part = np.minimum(_CLASS_ON_GRID[cls], alpha)
        agg = part if agg is None else np.maximum(agg, part)
    if agg is None:
        return 0.0
    area = float(agg.sum())
    if area <= 0.0:
        return 0.0
    return float((agg * _GRID).sum() / area)


# --------------------------------------------------------------------------------------------
# Road condition identification (sec. III, Fig. 5)
# --------------------------------------------------------------------------------------------


class RoadState(IntEnum):
    """Decision logic output states: "dry, wet, ice, and blockage... Only one condition can be true
    at a time" (sec. III) [sure]."""

    DRY = 0
    WET = 1
    ICE = 2
    BLOCKAGE = 3


# --------------------------------------------------------------------------------------------
# The 11 rules (appendix)
# --------------------------------------------------------------------------------------------

# An antecedent is (variable, class, negated); variables: GLISS (slip), GLPRED (predicted slip),
# COUPLE (torque command fed back), or a road state (crisp 0/1 decision-logic output).
Antecedent = tuple[str, str, bool]


@dataclass(frozen=True)
class Rule:
    name: str
    state: RoadState | None
    """Road-state condition ("DRY IS TRUE"), None for the blockage rule (it names no state)."""
    antecedents: tuple[Antecedent, ...]
    consequent: str
    """Class of DGL, the braking-torque output."""


def _a(var: str, cls: str, neg: bool = False) -> Antecedent:
    return (var, cls, neg)


RULES: tuple[Rule, ...] = (
    # Appendix, rules 1-4 (dry) [sure, read off the appendix text]
    Rule("DRY1", RoadState.DRY, (_a("GLPRED", "VLARGE", True),), "LARGE"),
    Rule("DRY2", RoadState.DRY, (_a("GLISS", "LARGE"), _a("COUPLE", "LARGE")), "MEDIUM"),
    Rule(
        "DRY3",
        RoadState.DRY,
        (_a("GLISS", "SMALL"), _a("COUPLE", "LARGE"), _a("GLPRED", "VLARGE", True)),
        "LARGE",
    ),
    Rule(
        "DRY4",
        RoadState.DRY,
        (_a("GLISS", "MEDIUM"), _a("GLPRED", "VLARGE", True), _a("COUPLE", "LARGE")),
        "LARGE",
    ),
    # Appendix, ice rules. The extracted text lists three ice rules, headed "ICE7", "ICES" (ICE5 or
    # ICE6) and "ICE8"; the text of sec. IV says "four on ice, two on wet", the appendix lists
    # three ice and three wet rules (WET10-12). We implement the 11 rules the appendix lists, in
    # its order [sure for the content of each rule; the missing fourth ice rule is lost].
    Rule("ICE7", RoadState.ICE, (_a("GLISS", "ZS"), _a("COUPLE", "ZS")), "ZS"),
    Rule("ICE5", RoadState.ICE, (_a("GLISS", "ZERO"),), "SMALL"),
    Rule("ICE8", RoadState.ICE, (_a("GLISS", "SMALL"),), "ZERO"),
    # Appendix rule 8/9, blockage: names no road state, so it is evaluated in every state [likely];
    # in the BLOCKAGE state it is the only rule that can fire, so the output there is 0.
    Rule("BLOCKAGE", None, (_a("GLISS", "VLARGE"), _a("GLPRED", "VLARGE")), "ZERO"),
    # Appendix, wet rules [sure]
    Rule("WET10", RoadState.WET, (_a("GLISS", "ZS"), _a("GLPRED", "LARGE", True)), "SMALL"),
    Rule("WET11", RoadState.WET, (_a("GLISS", "SMALL"),), "ZS"),
    Rule("WET12", RoadState.WET, (_a("GLISS", "ZERO"), _a("GLPRED", "LARGE", True)), "SMALL"),
)


class FuzzyRuleBase:
    """The fuzzy logic element of Mauer sec. IV: the 11 appendix rules evaluated with min (AND),
    1 - mu (NOT), crisp road-state conditions, and Mamdani centroid defuzzification."""

    def __init__(self, rules: tuple[Rule, ...] = RULES) -> None:
        self.rules = rules
        self.strengths: dict[str, float] = {r.name: 0.0 for r in rules}

    def evaluate(self, *, gliss: float, glpred: float, couple: float, state: RoadState) -> float:
        """Crisp output DGL on 0..10 for slip ``gliss`` and predicted slip ``glpred`` (both in per
        cent, 0..15), fed-back torque ``couple`` (0..10) and the decision-logic state."""
        values = {"GLISS": gliss, "GLPRED": glpred, "COUPLE": couple}
        clipped: list[tuple[str, float]] = []
        for r in self.rules:
            alpha = 1.0 if (r.state is None or r.state == state) else 0.0
            for var, cls, neg in r.antecedents:
                if alpha <= 0.0:
                    break
                mu = membership(values[var], cls)
                alpha = min(alpha, 1.0 - mu if neg else mu)
            self.strengths[r.name] = alpha
            clipped.append((r.consequent, alpha))
        return centroid(clipped)


# --------------------------------------------------------------------------------------------
# Slip averaging and prediction (sec. III)
# --------------------------------------------------------------------------------------------


class SlipPredictor:
    """9-sample average and predicted slip (sec. III "Slip Ratio Prediction", sec. IV Fig. 4).

    "The braking system induces a delay of about 35 ms, or seven sampling periods at the selected
    rate of five ms. A predicted slip ratio is computed from the numerical derivative of recent
    measurement samples and made available to the fuzzy logic controller and to the decision
    logic" [sure]; "the average slip ratio was chosen as the arithmetic mean of the past nine
    samples. The averaging over nine samples smooths out the inherently noisy slip ratio signal,
    without causing undue delays in the event of road condition changes" [sure]; the predictor
    "can partially compensate" the delay and makes the controller "issue an appropriately small
    braking torque command signal several sampling periods before the actual recovery from tire
    stall" [sure].

    The form of the derivative is not given [ours]. Two are offered:

    * ``"average_difference"`` (default): the derivative of the 9-sample average, b = avg_k -
      avg_(k-1) = (lambda_k - lambda_(k-9)) / 9 per sample, and lambda_p = avg_k + b horizon
      (a sustained ramp r is predicted as lambda_k + r (horizon - 4): the average lags 4 samples);
    * ``"least_squares"``: slope b of a least-squares line through the last ``window`` samples,
      extrapolated ``horizon`` samples past the newest: lambda_p = mean + b ((window - 1) / 2 +
      horizon).

    The default does not cycle on the smooth road of Fig. 12, where the least-squares slope does
    (docs/tuning.md, "mauer1995").
    With fewer samples than the window (start of braking) the average uses what it has.
    """

    def __init__(
        self,
        *,
        average_samples: int = 9,
        window: int = 9,
        horizon_samples: float = 7.0,
        method: str = "average_difference",
    ) -> None:
        if method not in ("average_difference", "least_squares"):
            raise ParameterError(
                f"SlipPredictor.method: must be 'average_difference' or 'least_squares', got {method!r}"
            )
        self.average_samples = average_samples
        self.window = window
        self.horizon_samples = horizon_samples
        self.method = method
        self._buf: deque[float] = deque(maxlen=max(average_samples, window))
        self.average = 0.0
        self.slope = 0.0
        self.predicted = 0.0

    def reset(self) -> None:
        self._buf.clear()
        self.average = 0.0
        self.slope = 0.0
        self.predicted = 0.0

    def update(self, slip: float) -> float:
        """Add one sample; return the predicted slip (also kept in ``predicted``)."""
        buf = self._buf
        buf.append(slip)
        n_avg = min(len(buf), self.average_samples)
        prev_avg = self.average if len(buf) > 1 else slip
        self.average = sum(list(buf)[-n_avg:]) / n_avg
        if self.method == "average_difference":
            self.slope = self.average - prev_avg
            self.predicted = self.average + self.slope * self.horizon_samples
            return self.predicted
        w = list(buf)[-self.window :]
        n = len(w)
        if n < 2:
            self.slope = 0.0
            self.predicted = slip
            return slip
        xm = (n - 1) / 2.0
        ym = sum(w) / n
        sxx = sum((i - xm) ** 2 for i in range(n))
        sxy = sum((i - xm) * (y - ym) for i, y in enumerate(w))
        self.slope = sxy / sxx
        self.predicted = ym + self.slope * (xm + self.horizon_samples)
        return self.predicted


class DecisionLogic:
    """The discrete road-condition identifier (finite state machine) of Mauer sec. III / Fig. 5.

    What the paper says [sure]: the logic "compares the braking torque with the detected slip
    ratio. If the current slip ratio differs widely from the estimate, based on the current
    assumption on road conditions and braking torque, or if wheel blockage is detected, a new
    output state is selected"; "wheel blockage is defined as a slip ratio exceeding a preset limit
    not encountered during normal operation (14 % on dry roads, less on wet and icy roads)"; "a
    transition from one state to another occurs only if wheel blockage occurs or if the slip ratio
    has had its values out of the preselected threshold levels for more than nine sampling
    periods"; the identifier "cannot detect gradual changes of road condition such as a transition
    from dry to wet"; on ice "the only available means to test for a possible change of road
    condition is to apply a higher braking torque periodically and to observe the resulting
    slippage. The excess braking torque induces wheel blockage on ice, but not on wet or dry
    roads"; "the decision logic identifies a dry road as having a low slip ratio in the presence
    of a moderate torque"; on entering ice "the decision logic recognizes the onset of blockage at
    once" and "the actuator applies a low braking torque before the slip ratio has returned to
    zero" (the predicted slip ends the blockage state).

    The diagram itself (Fig. 5) is lost; our transitions [ours, built from the sentences above].
    "The slip" below is the 9-sample average (what the averaging is for, per sec. IV) and "the
    predicted slip" the SlipPredictor output:

    * any road state -> BLOCKAGE when both slip and predicted slip exceed the state's blockage
      limit (dry 14 % [sure], wet 10 %, ice 8 % [ours: "less on wet and icy roads"; 8 % keeps
      ice's 2-5 % working slip plus Mauer's +-2 % noise clear of it]). Requiring the prediction as
      well keeps a wheel that is already recovering from being declared blocked again. The fuzzy
      rules act sooner than this state change: with the predicted slip VLARGE no dry rule fires
      and the output is 0 (Fig. 8), which is the immediate reaction Mauer describes;
    * BLOCKAGE -> ICE when the predicted slip falls below ``recovery_slip`` (4 %) [ours]: after a
      blockage the lowest-friction assumption is the safe one (Mauer: a low torque is applied
      before the slip has returned to zero), and the ice rules' periodic torque probe (up to
      SMALL = 4 at low slip, Fig. 9) then finds out whether the road is better;
    * ICE -> DRY / WET, WET -> DRY: the "threshold levels" of a state are the slip band its rules
      expect at the torque being applied. A sample is *out of band* when the torque commanded now
      and the torque reaching the wheel now (the command of one dead time ago, which the logic
      knows) are both at least ``moderate_torque`` (3 of 10: the 500 N m level or above) while
      slip and predicted slip stay below the state's "too low for this road" limit (ICE:
      ``wet_slip_max`` 4 %; WET: ``dry_slip_max`` 2 %). After more than ``transition_samples`` (9)
      consecutive out-of-band samples the state changes: from ICE to DRY if the slip is below
      ``dry_slip_max``, else to WET; from WET to DRY;
    * DRY leaves only through BLOCKAGE (the dry rules run at high torque; a slip too high for dry is
      a blockage).
    """

    def __init__(
        self,
        *,
        blockage_slip: tuple[float, float, float] = (0.14, 0.10, 0.08),
        recovery_slip: float = 0.04,
        moderate_torque: float = 3.0,
        dry_slip_max: float = 0.02,
        wet_slip_max: float = 0.04,
        transition_samples: int = 9,
        initial_state: RoadState = RoadState.DRY,
    ) -> None:
        self.blockage_slip = blockage_slip
        self.recovery_slip = recovery_slip
        self.moderate_torque = moderate_torque
        self.dry_slip_max = dry_slip_max
        self.wet_slip_max = wet_slip_max
        self.transition_samples = transition_samples
        self.initial_state = RoadState(initial_state)
        self.reset()

    def reset(self) -> None:
        self.state = self.initial_state
        self.count = 0
        """Consecutive samples out of the current state's threshold band."""
        self.transitions = 0

    def _set(self, state: RoadState) -> None:
        if state != self.state:
            self.transitions += 1
        self.state = state
        self.count = 0

    def step(
        self, *, slip: float, slip_pred: float, couple: float, applied: float | None = None
    ) -> RoadState:
        """One sample.

        slip: the slip the logic judges (fuzzy_mauer passes the 9-sample average) [-];
        slip_pred: the predicted slip [-]; couple: the torque command fed back (0..10);
        applied: the torque now reaching the wheel, i.e. the command of one dead time ago (0..10),
        which the logic compares with the slip it sees (defaults to ``couple``).
        """
        if applied is None:
            applied = couple
        s = self.state
        if s == RoadState.BLOCKAGE:
            if slip_pred < self.recovery_slip:
                self._set(RoadState.ICE)
            return self.state
        if slip > self.blockage_slip[int(s)] and slip_pred > self.blockage_slip[int(s)]:
            self._set(RoadState.BLOCKAGE)
            return self.state
        if s == RoadState.DRY:
            self.count = 0
            return s
        limit = self.wet_slip_max if s == RoadState.ICE else self.dry_slip_max
        if min(applied, couple) >= self.moderate_torque and slip < limit and slip_pred < limit:
            self.count += 1
        else:
            self.count = 0
        if self.count > self.transition_samples:
            if s == RoadState.ICE and slip >= self.dry_slip_max:
                self._set(RoadState.WET)
            else:
                self._set(RoadState.DRY)
        return self.state


# --------------------------------------------------------------------------------------------
# Output quantisation (sec. V-VI)
# --------------------------------------------------------------------------------------------


def quantise_torque(torque_nm: float, *, max_torque_nm: float = 1500.0, levels: int = 7) -> float:
    """Nearest of ``levels`` equally spaced levels over [0, max] (ties up), the demand clipped first.

    Sec. V: "seven quantization levels have been used"; sec. VI: "the actuator braking torque range
    ranges from 0 to 1500 Nm, with five equally spaced intervals in between" [sure]: 0, 250, ...,
    1500 N m. Same rule as abs_mj.brakes.QuantisedTorqueActuator, so the actuator passes our levels
    unchanged.
    """
    if not torque_nm > 0.0:
        return 0.0
    step = max_torque_nm / (levels - 1)
    k = int(torque_nm / step + 0.5)
    return min(k, levels - 1) * step


# --------------------------------------------------------------------------------------------
# The measurement path shared by both controllers
# --------------------------------------------------------------------------------------------


class _SlipSensor:
    """Slip ratio from wheel speed and reference speed (Mauer sec. II: (v - omega R) / v), with the
    rolling radius learnt while the wheel rolls free [ours: the unit is calibrated with the unloaded
    radius, the loaded tyre rolls ~6 % smaller, which would read as -6 % slip] and Mauer's optional
    additive zero-mean noise (sec. VI, Fig. 14: "a zero mean random noise sequence was added to the
    slip ratio signal at the digital controller input... amplitudes reach values up to +-2 %
    slippage" [sure]; uniform on [-a, a] [ours: the distribution is not given]). The noise is
    seeded by (noise_seed, wheel) and so deterministic."""

    def __init__(self, *, noise_amplitude: float, noise_seed: int, adapt_radius: bool) -> None:
        self.noise_amplitude = noise_amplitude
        self.noise_seed = noise_seed
        self._radius = RollingRadiusAdaptation(enabled=adapt_radius)
        self.reset()

    def reset(self) -> None:
        self._radius.reset()
        self._rng: random.Random | None = None
        self.true_slip = 0.0
        self.noise = 0.0

    def slip(self, m: WheelMeasurement) -> float:
        self._radius.observe(
            reference_speed_mps=m.reference_speed_mps,
            wheel_speed_radps=m.wheel_speed_radps,
            nominal_radius_m=m.wheel_radius_m,
            wheel_pressure_pa=m.wheel_pressure_pa,
        )
        v = m.reference_speed_mps
        vw = m.wheel_speed_radps * self._radius.radius_m(m.wheel_radius_m)
        lam = (v - vw) / v if v > 0.1 else 0.0
        self.true_slip = lam
        if self.noise_amplitude > 0.0:
            if self._rng is None:
                self._rng = random.Random(f"mauer1995:{self.noise_seed}:{m.wheel}")
            self.noise = self._rng.uniform(-self.noise_amplitude, self.noise_amplitude)
            lam += self.noise
        return lam


# --------------------------------------------------------------------------------------------
# fuzzy_mauer
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FuzzyMauerParams:
    """Parameters of ``fuzzy_mauer``; defaults are Mauer's values where he gives them."""

    period_s: float = 0.005
    """Sample period [s]. Sec. II/VI: "sampling rate of approximately 5 ms" [sure]."""
    max_torque_nm: float = 1500.0
    """Torque at fuzzy output 10 and top quantiser level [N m]. Sec. VI: 0-1500 N m [sure]."""
    levels: int = 7
    """Quantisation levels of the output. Sec. V: seven [sure]."""
    slip_full_scale: float = 0.10
    """Slip at the top of the 0..10 class range (VLARGE centre) [-]. [likely]: see module docstring."""
    slip_input_max: float = 0.15
    """Slip inputs are clipped to [0, this]. Sec. IV: "the range of input values for control is zero
    to 15 %" [sure]."""
    average_samples: int = 9
    """Samples in the average slip. Sec. IV: "the arithmetic mean of the past nine samples" [sure]."""
    transition_samples: int = 9
    """A state change needs more than this many samples out of threshold. Sec. III [sure]."""
    prediction_horizon_s: float = 0.035
    """How far ahead slip is predicted [s]. Sec. III: the ~35 ms (7 samples) delay it bridges [sure]."""
    prediction_window: int = 9
    """Samples of the least-squares derivative (``prediction_method = "least_squares"`` only) [ours]."""
    prediction_method: str = "average_difference"
    """Numerical derivative: "average_difference" (difference of successive 9-sample averages,
    extrapolated from the average) or "least_squares" (slope of the last ``prediction_window``
    samples, extrapolated from the window centre) [ours; see SlipPredictor]."""
    gliss_signal: str = "average"
    """Slip fed to the rules (GLISS) and judged by the decision logic: "average" (9-sample mean)
    or "measured" (the newest sample) [likely "average"; see module docstring]."""
    blockage_slip_dry: float = 0.14
    """Blockage limit in the dry state [-]. Sec. III: 14 % [sure]."""
    blockage_slip_wet: float = 0.10
    """Blockage limit in the wet state [-]. Sec. III "less on wet and icy roads" [ours: 10 %]."""
    blockage_slip_ice: float = 0.08
    """Blockage limit in the ice state [-]. Sec. III "less on wet and icy roads" [ours: 8 %]."""
    recovery_slip: float = 0.04
    """Blockage ends when the predicted slip falls below this [-] [ours; see DecisionLogic]."""
    moderate_torque: float = 3.0
    """'Moderate torque' of the road identification, on the 0..10 scale [ours: the 500 N m level]."""
    dry_slip_max: float = 0.02
    """Slip below which a moderate torque means a dry road [-] [ours]."""
    wet_slip_max: float = 0.04
    """Slip below which a moderate torque cannot be ice [-] [ours]."""
    initial_state: str = "dry"
    """Road state assumed at brake onset: dry, wet or ice [ours: braking starts on the dry rules,
    as in Mauer's Figs. 4 and 12]."""
    off_speed_mps: float = 1.0
    """Below this reference speed the unit stops controlling and the driver brakes through [ours;
    slip is undefined at standstill]."""
    adapt_radius: bool = True
    """Learn the rolling radius from the first free-rolling samples [ours]."""
    noise_amplitude: float = 0.0
    """Amplitude of the uniform slip-measurement noise added at the controller input [-]; Mauer's
    Fig. 14/15 test uses 0.02 [sure]. 0 = off."""
    noise_seed: int = 0
    """Seed of the measurement noise (with the wheel name): runs are deterministic."""
    rear_max_torque_nm: float = 0.0
    """Torque at fuzzy output 10 on a rear wheel [N m]; 0 = ``max_torque_nm`` (Mauer's single wheel).
    Sec. IV: "10 represents the maximum available braking torque", which on a car differs by axle."""
    engage_slip: float = 0.0
    """Full car: the unit leaves the wheel to the driver (command None) until its slip first exceeds
    this [-], as production units do; 0 = in control from the first sample (Mauer's runs)."""
    dry_torque_scale: float = 1.0
    """Factor on the torque at fuzzy output 10 (front and rear) while the decision logic says DRY.
    Sec. IV: "10 represents the maximum available braking torque"; what is available depends on the
    road the logic has identified [ours]. 1 = one scale for every road (Mauer's runs)."""
    wet_torque_scale: float = 1.0
    """As ``dry_torque_scale`` in the WET state."""
    ice_torque_scale: float = 1.0
    """As ``dry_torque_scale`` in the ICE and BLOCKAGE states (blockage ends in ICE)."""

    def __post_init__(self) -> None:
        o = "FuzzyMauerParams"
        check_range(o, "period_s", self.period_s, 1e-4, 0.1)
        check_range(o, "max_torque_nm", self.max_torque_nm, 1.0, 1e5)
        check_int(o, "levels", self.levels, 2, 1024)
        check_range(o, "slip_full_scale", self.slip_full_scale, 0.01, 1.0)
        check_range(o, "slip_input_max", self.slip_input_max, self.slip_full_scale, 1.0)
        check_int(o, "average_samples", self.average_samples, 1, 1000)
        check_int(o, "transition_samples", self.transition_samples, 0, 1000)
        check_range(o, "prediction_horizon_s", self.prediction_horizon_s, 0.0, 1.0)
        check_int(o, "prediction_window", self.prediction_window, 2, 1000)
        check_choice(
            o, "prediction_method", self.prediction_method, ("least_squares", "average_difference")
        )
        check_choice(o, "gliss_signal", self.gliss_signal, ("average", "measured"))
        for nm in (
            "blockage_slip_dry",
            "blockage_slip_wet",
            "blockage_slip_ice",
            "recovery_slip",
            "dry_slip_max",
            "wet_slip_max",
        ):
            check_range(o, nm, getattr(self, nm), 0.0, 1.0)
        check_range(o, "moderate_torque", self.moderate_torque, 0.0, UNIVERSE_MAX)
        check_choice(o, "initial_state", self.initial_state, ("dry", "wet", "ice"))
        check_range(o, "off_speed_mps", self.off_speed_mps, 0.0, 50.0)
        check_range(o, "noise_amplitude", self.noise_amplitude, 0.0, 0.5)
        check_int(o, "noise_seed", self.noise_seed, 0, 2**63 - 1)
        check_range(o, "rear_max_torque_nm", self.rear_max_torque_nm, 0.0, 1e5)
        check_range(o, "engage_slip", self.engage_slip, 0.0, 1.0)
        for nm in ("dry_torque_scale", "wet_torque_scale", "ice_torque_scale"):
            check_range(o, nm, getattr(self, nm), 0.01, 100.0)
        check_bool(o, "adapt_radius", self.adapt_radius)


FUZZY_MAUER_FULL_CAR: dict[str, object] = {
    # Every slip value doubled: this project's tyres peak about twice as far out as Mauer's, and
    # the full car's measured slip swings with the wheel carrier's compliance.
    "slip_full_scale": 0.20,
    "slip_input_max": 0.30,
    "blockage_slip_dry": 0.28,  # 2 x Mauer's 14 %
    "blockage_slip_wet": 0.20,  # 2 x our 10 %
    "blockage_slip_ice": 0.16,  # 2 x our 8 %
    "recovery_slip": 0.08,  # 2 x 4 %
    "dry_slip_max": 0.04,  # 2 x 2 %
    "wet_slip_max": 0.08,  # 2 x 4 %
    # A rear wheel has about a third of a front wheel's load, so about a third of its torque.
    "rear_max_torque_nm": 500.0,
    # Hand the wheel to the unit only once it slips (production practice): then GMA sees the
    # low-mu wheel enter control first.
    "engage_slip": 0.04,
    # Much less torque is available on the road the logic has identified as ice/snow.
    "ice_torque_scale": 0.75,
}
"""``fuzzy_mauer``'s ``full_car`` preset (why each value: docs/tuning.md, "mauer1995")."""


@register(
    "fuzzy_mauer",
    description="Mauer's fuzzy ABS: road-condition FSM (dry/wet/ice/blockage), 11 Mamdani rules, "
    "slip prediction over the 35 ms delay, 7-level torque output",
    paper="Mauer 1995, IEEE Trans. Fuzzy Systems 3(4) (seed 002)",
    params=FuzzyMauerParams,
    coordinator=AbsCoordinator,
    presets={"full_car": FUZZY_MAUER_FULL_CAR},
)
class FuzzyMauer:
    """Per-wheel fuzzy ABS controller of Mauer 1995 (sec. III-V, appendix). Returns TorqueDemand on
    Mauer's 7 levels; meant for ``[brakes] actuator = "quantised"``."""

    def __init__(self, params: FuzzyMauerParams = FuzzyMauerParams()) -> None:
        p = params
        self.params = p
        self.period_s = p.period_s
        self._sensor = _SlipSensor(
            noise_amplitude=p.noise_amplitude, noise_seed=p.noise_seed, adapt_radius=p.adapt_radius
        )
        self.predictor = SlipPredictor(
            average_samples=p.average_samples,
            window=p.prediction_window,
            horizon_samples=p.prediction_horizon_s / p.period_s,
            method=p.prediction_method,
        )
        self.logic = DecisionLogic(
            blockage_slip=(p.blockage_slip_dry, p.blockage_slip_wet, p.blockage_slip_ice),
            recovery_slip=p.recovery_slip,
            moderate_torque=p.moderate_torque,
            dry_slip_max=p.dry_slip_max,
            wet_slip_max=p.wet_slip_max,
            transition_samples=p.transition_samples,
            initial_state=RoadState[p.initial_state.upper()],
        )
        self.rules = FuzzyRuleBase()
        self._pct = UNIVERSE_MAX / p.slip_full_scale  # slip [-] -> 0..10 universe
        self._state_scale = (
            p.dry_torque_scale,
            p.wet_torque_scale,
            p.ice_torque_scale,
            p.ice_torque_scale,
        )
        self.reset()

    def reset(self) -> None:
        self._sensor.reset()
        self.predictor.reset()
        self.logic.reset()
        self.couple = 0.0
        """Torque command of the previous sample on 0..10 (sec. IV: one-sample delay) [sure]."""
        self.slip = 0.0
        self.fuzzy_out = 0.0
        self.torque_cmd_nm = 0.0
        self.full_scale_nm = self.params.max_torque_nm
        self.active = 1.0
        self.engaged = self.params.engage_slip <= 0.0
        self._history: deque[float] = deque(
            maxlen=max(1, int(round(self.params.prediction_horizon_s / self.params.period_s)))
        )

    def _universe(self, slip: float) -> float:
        s = min(max(slip, 0.0), self.params.slip_input_max)
        return s * self._pct

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        p = self.params
        lam = self._sensor.slip(m)
        self.slip = lam
        pred = self.predictor.update(lam)
        if m.reference_speed_mps < p.off_speed_mps:
            self.active = 0.0
            return None
        if not self.engaged:
            if lam <= p.engage_slip:
                return None
            self.engaged = True
        avg = self.predictor.average
        gliss = avg if p.gliss_signal == "average" else lam
        applied = self._history[0] if len(self._history) == self._history.maxlen else 0.0
        state = self.logic.step(slip=gliss, slip_pred=pred, couple=self.couple, applied=applied)
        out = self.rules.evaluate(
            gliss=self._universe(gliss),
            glpred=self._universe(pred),
            couple=self.couple,
            state=state,
        )
        self.fuzzy_out = out
        full = (
            p.rear_max_torque_nm
            if (p.rear_max_torque_nm > 0.0 and m.wheel.startswith("r"))
            else p.max_torque_nm
        )
        full *= self._state_scale[int(state)]
        self.full_scale_nm = full
        tq = quantise_torque(out / UNIVERSE_MAX * full, max_torque_nm=full, levels=p.levels)
        self.torque_cmd_nm = tq
        self.couple = tq / full * UNIVERSE_MAX
        self._history.append(self.couple)
        return TorqueDemand(torque_nm=tq)

    def internals(self) -> dict[str, float]:
        return {
            "road_state": float(self.logic.state),
            "slip_measured": self.slip,
            "slip_true": self._sensor.true_slip,
            "slip_avg": self.predictor.average,
            "slip_pred": self.predictor.predicted,
            "fuzzy_out": self.fuzzy_out,
            "torque_cmd_nm": self.torque_cmd_nm,
            "out_of_band_count": float(self.logic.count),
            "torque_applied_nm": (
                self._history[0] if len(self._history) == self._history.maxlen else 0.0
            )
            / UNIVERSE_MAX
            * self.params.max_torque_nm,
            "active": self.active,
        }


# --------------------------------------------------------------------------------------------
# mauer_pi: the comparison controller of sec. VI
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MauerPiParams:
    """Discrete PI slip controller of Mauer sec. VI "Comparison with linear control".

    Mauer gives no numbers: "Gain and integrating time constant of the PI controller were selected
    such that excessive output signal oscillations were avoided, while preserving rapid controller
    response to changes of road condition" [sure]; the plant is the same quarter car with the
    quantising actuator [sure]. Ours: reference slip 8 % (the dry-road optimum of Mauer's tyre,
    sec. II [likely]); Kp and Ti are the shortest stop of a 5 x 5 grid on the smooth road of
    Fig. 12 (``scenarios.papers.mauer1995.pi_tuning_grid``; docs/tuning.md). The integrator starts
    at the full torque (bumpless take-over) and is held inside [0, max] (anti-windup by clamping);
    the output is continuous, the actuator quantises it.
    """

    period_s: float = 0.005
    """Sample period [s]: Mauer's 5 ms [sure]."""
    slip_ref: float = 0.08
    """Reference slip [-] [likely]: Mauer's dry optimum of 8 %."""
    kp_nm: float = 4000.0
    """Proportional gain [N m per unit slip] [ours: grid, see above]."""
    ti_s: float = 0.1
    """Integral time [s] [ours: grid, see above]."""
    max_torque_nm: float = 1500.0
    """Output range [0, max] [N m]: Mauer's actuator range [sure]."""
    off_speed_mps: float = 1.0
    """Below this reference speed the driver brakes through [ours, as fuzzy_mauer]."""
    adapt_radius: bool = True
    noise_amplitude: float = 0.0
    """Slip-measurement noise amplitude, as fuzzy_mauer [-]."""
    noise_seed: int = 0
    engage_slip: float = 0.0
    """Full car: the unit leaves the wheel to the driver (command None) until its slip first exceeds
    this [-], as production units do; 0 = in control from the first sample (Mauer's runs)."""
    front_torque_per_bar_nm: float = 0.0
    """Brake calibration the unit knows for a front wheel [N m per bar of wheel-cylinder pressure]
    (Li eq. (18), brakes.default_front_axle: 24.2). With it the controller reads the torque now in
    the wheel from the pressure sensor and keeps its integral (and output) within
    ``windup_margin_bar`` of it (anti-windup behind the hydraulics' dead time and rate limits);
    0 = unknown (Mauer's torque actuator, no pressure sensor): plain clamping to [0, max]."""
    rear_torque_per_bar_nm: float = 0.0
    """As ``front_torque_per_bar_nm`` for a rear wheel (brakes.default_rear_axle: 9.5)."""
    windup_margin_bar: float = 20.0
    """How far the demand may lead the measured wheel pressure [bar] (with a calibration only)."""

    def __post_init__(self) -> None:
        o = "MauerPiParams"
        check_range(o, "period_s", self.period_s, 1e-4, 0.1)
        check_range(o, "slip_ref", self.slip_ref, 0.0, 1.0)
        check_range(o, "kp_nm", self.kp_nm, 0.0, 1e7)
        check_range(o, "ti_s", self.ti_s, 1e-4, 100.0)
        check_range(o, "max_torque_nm", self.max_torque_nm, 1.0, 1e5)
        check_range(o, "off_speed_mps", self.off_speed_mps, 0.0, 50.0)
        check_range(o, "noise_amplitude", self.noise_amplitude, 0.0, 0.5)
        check_int(o, "noise_seed", self.noise_seed, 0, 2**63 - 1)
        check_range(o, "engage_slip", self.engage_slip, 0.0, 1.0)
        check_range(o, "front_torque_per_bar_nm", self.front_torque_per_bar_nm, 0.0, 1e4)
        check_range(o, "rear_torque_per_bar_nm", self.rear_torque_per_bar_nm, 0.0, 1e4)
        check_range(o, "windup_margin_bar", self.windup_margin_bar, 0.0, 1e3)
        check_bool(o, "adapt_radius", self.adapt_radius)


MAUER_PI_FULL_CAR: dict[str, object] = {
    "kp_nm": 1000.0,  # Mauer's 4000 puts the crossover where the dead time costs 96 deg of phase
    "max_torque_nm": 3630.0,  # the front brake's 150 bar x 24.2 N m/bar, not Mauer's 1500 N m
    # The unit knows its brake calibration (Li eq. (18)) and reads the wheel-cylinder pressure:
    # the integral may lead the torque now in the wheel by only windup_margin_bar.
    "front_torque_per_bar_nm": 24.2,
    "rear_torque_per_bar_nm": 9.5,
    "engage_slip": 0.04,  # hand the wheel over once it slips: half the 8 % reference
    "off_speed_mps": 2.5,  # a fixed gain on slip speeds the loop up as 1 / v
}
"""``mauer_pi``'s ``full_car`` preset (why each value: docs/tuning.md, "mauer1995")."""


@register(
    "mauer_pi",
    description="Mauer's comparison: discrete PI on slip (reference 8 %), torque output 0-1500 N m",
    paper="Mauer 1995, IEEE Trans. Fuzzy Systems 3(4), sec. VI (seed 002)",
    params=MauerPiParams,
    coordinator=AbsCoordinator,
    presets={"full_car": MAUER_PI_FULL_CAR},
)
class MauerPi:
    """T = Kp (e + (1/Ti) sum e dt), e = slip_ref - slip, clamped to [0, max] with the integral
    clamped too (anti-windup)."""

    def __init__(self, params: MauerPiParams = MauerPiParams()) -> None:
        self.params = params
        self.period_s = params.period_s
        self._sensor = _SlipSensor(
            noise_amplitude=params.noise_amplitude,
            noise_seed=params.noise_seed,
            adapt_radius=params.adapt_radius,
        )
        self.reset()

    def reset(self) -> None:
        self._sensor.reset()
        self.integral_nm = self.params.max_torque_nm
        self.slip = 0.0
        self.torque_cmd_nm = 0.0
        self.engaged = self.params.engage_slip <= 0.0

    def _upper_nm(self, m: WheelMeasurement) -> float:
        """Upper limit of integral and output: the actuator range, and with a brake calibration the
        torque now in the wheel (k p_w) plus the windup margin."""
        p = self.params
        k = p.rear_torque_per_bar_nm if m.wheel.startswith("r") else p.front_torque_per_bar_nm
        if k <= 0.0:
            return p.max_torque_nm
        return min(p.max_torque_nm, k * (m.wheel_pressure_pa / _BAR_PA + p.windup_margin_bar))

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        p = self.params
        lam = self._sensor.slip(m)
        self.slip = lam
        if m.reference_speed_mps < p.off_speed_mps:
            return None
        if not self.engaged:
            if lam <= p.engage_slip:
                return None
            self.engaged = True
        hi = self._upper_nm(m)
        e = p.slip_ref - lam
        integ = self.integral_nm + p.kp_nm * p.period_s / p.ti_s * e
        integ = min(max(integ, 0.0), hi)
        self.integral_nm = integ
        tq = min(max(p.kp_nm * e + integ, 0.0), hi)
        self.torque_cmd_nm = tq
        return TorqueDemand(torque_nm=tq)

    def internals(self) -> dict[str, float]:
        return {
            "slip_measured": self.slip,
            "slip_true": self._sensor.true_slip,
            "integral_nm": self.integral_nm,
            "torque_cmd_nm": self.torque_cmd_nm,
        }
