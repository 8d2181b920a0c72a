"""Tests of abs_mj.tyre: pure tyre friction models (no MuJoCo)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from abs_mj import tyre
from abs_mj.errors import ParameterError
from abs_mj.tyre import (
    LI_DEFINED_ROAD,
    MF_SURFACES,
    MODELS,
    SURFACES,
    YI_TABLE_I_THETA,
    Burckhardt,
    MagicFormula,
    Rational,
    YiBurckhardt,
    YiLogLinear,
    combined_mu,
    fit_yi_loglinear,
    initial_slope,
    make_model,
    model_from_config,
    mu_locked,
    peak,
    surface,
    yi_peak,
)

# docs/reference.md, tyre-road friction table: s_opt, mu_max, mu(s=1), two decimals.
REFERENCE_TABLE = {
    "dry_asphalt": (1.2801, 23.99, 0.52, 0.17, 1.17, 0.76),
    "wet_asphalt": (0.857, 33.822, 0.347, 0.13, 0.80, 0.51),
    "dry_concrete": (1.1973, 25.168, 0.5373, 0.16, 1.09, 0.66),
    "dry_cobblestone": (1.3713, 6.4565, 0.6691, 0.40, 1.00, 0.70),
    "wet_cobblestone": (0.4004, 33.708, 0.1204, 0.14, 0.38, 0.28),
    "snow": (0.1946, 94.129, 0.0646, 0.06, 0.19, 0.13),
    "ice": (0.05, 306.39, 0.0, None, 0.05, 0.05),
}
HALF_CENT = 0.005 + 1e-9  # "reproduced to its stated 2 decimals"

ALL_MODELS = [
    *SURFACES.values(),
    YiBurckhardt(1.2801, 23.99, 0.52, c4=0.02),
    LI_DEFINED_ROAD,
    Rational(mu_peak=0.9, slip_peak=0.15),
    MagicFormula(),
    *MF_SURFACES.values(),
    YiLogLinear.from_theta(YI_TABLE_I_THETA),
]


def _ids(models):
    return [m.name for m in models]


# ---------------------------------------------------------------------------- surfaces


def test_surface_keys_exact():
    assert set(SURFACES) == set(REFERENCE_TABLE)


@pytest.mark.parametrize("name", sorted(REFERENCE_TABLE))
def test_reference_table_reproduced(name):
    c1, c2, c3, s_opt, mu_max, mu1 = REFERENCE_TABLE[name]
    m = SURFACES[name]
    assert (m.c1, m.c2, m.c3, m.c4, m.c5) == (c1, c2, c3, 0.0, 0.0)
    s_pk, mu_pk = peak(m)
    if s_opt is None:  # ice: C3 = 0, curve rises monotonically, peak at slip 1
        assert s_pk == 1.0
    else:
        assert abs(s_pk - s_opt) <= HALF_CENT
    assert abs(mu_pk - mu_max) <= HALF_CENT
    assert abs(mu_locked(m) - mu1) <= HALF_CENT


def test_li_wet_cobble_peak_mu():
    # Li 2020: peak mu of cobble wet is 0.38 (its stated slip 0.18 disagrees with eq. (7)).
    assert peak(SURFACES["wet_cobblestone"])[1] == pytest.approx(0.38, abs=0.005)


@pytest.mark.parametrize("name", [n for n in sorted(SURFACES) if n != "ice"])
def test_analytic_peak_equals_numeric_argmax(name):
    m = SURFACES[name]
    s_a, mu_a = peak(m)
    s_n, mu_n = peak(m, method="numeric")
    assert s_a == pytest.approx(math.log(m.c1 * m.c2 / m.c3) / m.c2, rel=1e-12)
    assert s_n == pytest.approx(s_a, abs=1e-6)
    assert mu_n == pytest.approx(mu_a, abs=1e-12)
    # and no grid point beats it
    assert max(m.mu(i / 10000) for i in range(10001)) <= mu_a + 1e-12


def test_surface_function_adds_terms_and_rejects_unknown():
    m = surface("wet_asphalt", c4=0.03, c5=0.001)
    assert (m.c1, m.c4, m.c5) == (0.857, 0.03, 0.001)
    with pytest.raises(ParameterError) as e:
        surface("mud")
    assert "mud" in str(e.value) and "dry_asphalt" in str(e.value) and "ice" in str(e.value)


# ---------------------------------------------------------------------------- Burckhardt terms


def test_burckhardt_formula_value():
    m = SURFACES["dry_asphalt"]
    s = 0.1
    assert m.mu(s) == pytest.approx(1.2801 * (1 - math.exp(-23.99 * s)) - 0.52 * s, rel=1e-15)


def test_slip_above_one_evaluated_at_one_and_zero_at_zero():
    for m in ALL_MODELS:
        assert m.mu(1.7) == m.mu(1.0)
        assert m.mu(0.0) == 0.0
        assert m.mu(-0.1) == m.mu(0.1)


def test_speed_term_lowers_mu_and_c4_zero_has_no_effect():
    base = SURFACES["wet_asphalt"]
    fast = surface("wet_asphalt", c4=0.03)
    for s in (0.05, 0.13, 0.5, 1.0):
        assert base.mu(s, 40.0) == base.mu(s, 0.0)  # C4 = 0: speed has no effect
        assert fast.mu(s, 0.0) == base.mu(s)
        assert fast.mu(s, 10.0) > fast.mu(s, 20.0) > fast.mu(s, 40.0)
        assert fast.mu(s, 20.0) == pytest.approx(base.mu(s) * math.exp(-0.03 * s * 20.0), rel=1e-14)
    # with a speed term the peak is found numerically and moves to lower slip
    s0, mu0 = peak(fast, speed_mps=0.0)
    s30, mu30 = peak(fast, speed_mps=30.0)
    assert mu30 < mu0 and s30 < s0
    assert max(fast.mu(i / 10000, 30.0) for i in range(10001)) <= mu30 + 1e-12


def test_load_term():
    base = SURFACES["dry_asphalt"]
    loaded = surface("dry_asphalt", c5=0.0015)
    assert loaded.mu(0.2, 0.0, 0.0) == base.mu(0.2)
    assert loaded.mu(0.2, 0.0, 4000.0) == pytest.approx(
        base.mu(0.2) * (1 - 0.0015 * 16.0), rel=1e-14
    )
    assert loaded.mu(0.2, 0.0, 8000.0) < loaded.mu(0.2, 0.0, 4000.0) < base.mu(0.2, 0.0, 4000.0)
    # the load term scales the curve: same peak slip, lower peak
    assert peak(loaded, load_n=6000.0)[0] == pytest.approx(peak(base)[0], abs=1e-12)
    assert peak(loaded, load_n=6000.0)[1] < peak(base)[1]
    # clipped at zero for an absurd load, never negative
    assert loaded.mu(0.2, 0.0, 1e6) == 0.0
    assert initial_slope(loaded, load_n=4000.0) == pytest.approx(
        (1.2801 * 23.99 - 0.52) * (1 - 0.0015 * 16.0), rel=1e-14
    )


def test_yi_burckhardt_speed_factor_keeps_peak_slip():
    m = YiBurckhardt(1.2801, 23.99, 0.52, c4=0.02)
    b = SURFACES["dry_asphalt"]
    assert m.mu(0.3, 25.0) == pytest.approx(b.mu(0.3) * math.exp(-0.02 * 25.0), rel=1e-14)
    s0, mu0 = peak(m, speed_mps=0.0)
    s30, mu30 = peak(m, speed_mps=30.0)
    assert s30 == s0 == pytest.approx(0.17, abs=0.005)
    assert mu30 == pytest.approx(mu0 * math.exp(-0.6), rel=1e-12)
    assert peak(m, speed_mps=30.0, method="numeric")[0] == pytest.approx(s0, abs=1e-6)


# ---------------------------------------------------------------------------- rational


@pytest.mark.parametrize("mu_p,s_p", [(0.6, 0.4), (1.0, 0.1), (0.3, 0.25)])
def test_rational_peaks_exactly(mu_p, s_p):
    m = Rational(mu_peak=mu_p, slip_peak=s_p)
    assert m.mu(s_p) == pytest.approx(mu_p, rel=1e-15)
    assert peak(m) == (s_p, mu_p)
    s_n, mu_n = peak(m, method="numeric")
    assert s_n == pytest.approx(s_p, abs=1e-6) and mu_n == pytest.approx(mu_p, rel=1e-12)
    assert m.mu(0.5 * s_p) < mu_p and m.mu(min(1.0, 1.5 * s_p)) < mu_p
    assert initial_slope(m) == pytest.approx(2 * mu_p / s_p)


def test_li_defined_road():
    assert (LI_DEFINED_ROAD.mu_peak, LI_DEFINED_ROAD.slip_peak) == (0.6, 0.4)
    assert LI_DEFINED_ROAD.mu(1.0) == pytest.approx(2 * 0.6 * 0.4 / (0.16 + 1.0))


# ---------------------------------------------------------------------------- magic formula


def test_magic_formula_peak_near_d_and_slope():
    mf = MagicFormula()
    s_pk, mu_pk = peak(mf)
    assert mu_pk == pytest.approx(mf.d, abs=1e-6)
    assert 0.05 < s_pk < 0.3
    assert initial_slope(mf) == pytest.approx(10 * 1.9 * 1.0)
    h = 1e-7
    assert mf.mu(h) / h == pytest.approx(initial_slope(mf), rel=1e-4)
    # lateral curve in slip angle: peak D_y, a few degrees of slip angle
    s_lat = max(range(1, 1001), key=lambda i: mf.mu_lateral(i / 1000)) / 1000
    assert mf.mu_lateral(s_lat) == pytest.approx(mf.d_y, abs=1e-3)
    assert math.radians(4) < math.asin(s_lat) < math.radians(15)


@pytest.mark.parametrize("name", sorted(MF_SURFACES))
def test_magic_formula_surface_presets_peak_at_d(name):
    mf = MagicFormula.for_surface(name)
    assert peak(mf)[1] == pytest.approx(mf.d, abs=1e-6)
    assert mf.d_y == mf.d
    assert all(mf.mu(i / 100) >= 0 and mf.mu_lateral(i / 100) >= 0 for i in range(101))


def test_magic_formula_variant_order():
    mus = [
        peak(MagicFormula.for_surface(n))[1] for n in ("dry_asphalt", "wet_asphalt", "snow", "ice")
    ]
    assert mus == sorted(mus, reverse=True)
    with pytest.raises(ParameterError, match="allowed"):
        MagicFormula.for_surface("gravel")


# ---------------------------------------------------------------------------- combined slip


@pytest.mark.parametrize("model", ALL_MODELS, ids=_ids(ALL_MODELS))
def test_pure_longitudinal_equals_mu(model):
    for sx in (0.01, 0.1, 0.17, 0.5, 1.0):
        mx, my = combined_mu(model, slip_x=sx, slip_y=0.0, speed_mps=20.0, load_n=4000.0)
        assert mx == pytest.approx(model.mu(sx, 20.0, 4000.0), rel=1e-14)
        assert my == 0.0
        mx, my = combined_mu(model, slip_x=-sx, slip_y=0.0, speed_mps=20.0, load_n=4000.0)
        assert mx == pytest.approx(-model.mu(sx, 20.0, 4000.0), rel=1e-14)


@pytest.mark.parametrize("model", ALL_MODELS, ids=_ids(ALL_MODELS))
def test_pure_lateral_equals_lateral_curve(model):
    for sy in (0.02, 0.1, 0.5):
        mx, my = combined_mu(model, slip_x=0.0, slip_y=-sy)
        assert mx == 0.0
        assert my == pytest.approx(-model.mu_lateral(sy), rel=1e-14)


@pytest.mark.parametrize("model", ALL_MODELS, ids=_ids(ALL_MODELS))
def test_locked_wheel_force_opposes_sliding(model):
    for deg in (0.0, 10.0, 45.0, 90.0, 135.0, -30.0, -170.0):
        th = math.radians(deg)
        sx, sy = math.cos(th), math.sin(th)  # locked wheel: (v_x, v_y) / V
        mx, my = combined_mu(model, slip_x=sx, slip_y=sy, speed_mps=15.0, load_n=3500.0)
        mag = math.hypot(mx, my)
        # collinear with (slip_x, slip_y) and pointing the same way (plant applies -mu Fz)
        assert mx * sy - my * sx == pytest.approx(0.0, abs=1e-12)
        assert mx * sx + my * sy > 0.0
        if not isinstance(model, MagicFormula):
            assert mag == pytest.approx(model.mu(1.0, 15.0, 3500.0), rel=1e-12)
        else:  # ellipse between the locked longitudinal and lateral values
            lo = min(model.mu(1.0), model.mu_lateral(1.0))
            hi = max(model.mu(1.0), model.mu_lateral(1.0))
            assert lo - 1e-12 <= mag <= hi + 1e-12


@pytest.mark.parametrize("model", ALL_MODELS, ids=_ids(ALL_MODELS))
def test_zero_slip_no_nan(model):
    assert combined_mu(model, slip_x=0.0, slip_y=0.0, speed_mps=0.0, load_n=0.0) == (0.0, 0.0)
    mx, my = combined_mu(model, slip_x=1e-300, slip_y=-1e-300)
    assert math.isfinite(mx) and math.isfinite(my)
    assert mx >= 0.0 and my <= 0.0


@pytest.mark.parametrize("model", ALL_MODELS, ids=_ids(ALL_MODELS))
def test_lateral_force_falls_with_longitudinal_slip(model):
    sy = 0.05
    mys = [combined_mu(model, slip_x=i / 100, slip_y=sy)[1] for i in range(0, 101)]
    assert all(b <= a + 1e-12 for a, b in zip(mys, mys[1:]))
    # a locked wheel keeps much less than half of its side force
    assert mys[-1] < 0.5 * mys[0]


def test_lateral_factor_scales_only_mu_y():
    m = SURFACES["dry_asphalt"]
    mx1, my1 = combined_mu(m, slip_x=0.1, slip_y=0.05)
    mx2, my2 = combined_mu(m, slip_x=0.1, slip_y=0.05, lateral_factor=0.8)
    assert mx2 == mx1 and my2 == pytest.approx(0.8 * my1)
    s = math.hypot(0.1, 0.05)
    assert mx1 == pytest.approx(m.mu(s) * 0.1 / s)


def test_combined_mf_blend_between_similarity_and_ellipse():
    mf = MagicFormula()
    for sx, sy in ((0.08, 0.06), (0.3, 0.2), (0.02, 0.1), (0.6, 0.7)):
        mx, my = combined_mu(mf, slip_x=sx, slip_y=sy)
        s = math.hypot(sx, sy)
        a, b = mf.mu(s), mf.mu_lateral(s)
        # both end points lie on the ellipse with semi-axes a, b; the blend on its chord
        q = (mx / a) ** 2 + (my / b) ** 2
        assert 0.9 < q <= 1.0 + 1e-12
        w = s * s
        assert mx == pytest.approx(
            (1 - w) * a * sx / s + w * sx / math.hypot(sx / a, sy / b), rel=1e-12
        )


ANISOTROPIC_MF = MagicFormula(
    b=15.0, c=1.6, d=1.1, e=0.5, b_y=6.0, c_y=1.2, d_y=0.8, e_y=0.0, name="aniso"
)


@pytest.mark.parametrize("model", [*MF_SURFACES.values(), ANISOTROPIC_MF], ids=lambda m: m.name)
def test_mf_side_force_falls_for_all_lateral_slips(model):
    for sy in (0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.4, 0.7):
        mys = [combined_mu(model, slip_x=i / 500, slip_y=sy)[1] for i in range(0, 501)]
        assert all(b <= a + 1e-12 for a, b in zip(mys, mys[1:])), sy
        mxs = [combined_mu(model, slip_x=sy, slip_y=i / 500)[0] for i in range(0, 501)]
        assert all(b <= a + 1e-12 for a, b in zip(mxs, mxs[1:])), sy


# ---------------------------------------------------------------------------- Yi 2002


def test_yi_loglinear_eq8_and_theta_roundtrip():
    th = (3.9, 3.0, 4.5, 1.1, 0.01)
    m = YiLogLinear.from_theta(th)
    assert m.theta == pytest.approx(th, rel=1e-14)
    s, v = 0.2, 20.0
    expected = math.exp(3.9) * math.exp(-3.0 * s) * s ** (4.5 * s + 1.1) * math.exp(-0.01 * v)
    assert m.mu(s, v) == pytest.approx(expected, rel=1e-13)
    # eq. (9): ln mu = U theta, U = [1, -s, s ln s, ln s, -v]
    u = (1.0, -s, s * math.log(s), math.log(s), -v)
    assert math.log(m.mu(s, v)) == pytest.approx(sum(a * b for a, b in zip(u, th)), rel=1e-13)


def test_yi_fit_dry_asphalt_error_and_peak():
    true = SURFACES["dry_asphalt"]
    fit = fit_yi_loglinear(true)  # slip 0.01 .. 0.30
    err = max(abs(fit.mu(i / 1000) - true.mu(i / 1000)) for i in range(0, 301))
    assert err < 0.006  # stated accuracy on [0, 0.3]: about 0.005 (mu near 1.2)
    s_m, mu_m = fit.peak_slip()
    s_true, mu_true = peak(true)
    assert abs(s_m - s_true) < 0.01
    assert abs(mu_m - mu_true) < 0.01
    # eq. (12) holds at the estimate
    _, p2, p3, p4, _ = fit.theta
    assert p3 * s_m * (math.log(s_m) + 1) == pytest.approx(p2 * s_m - p4, abs=1e-9)
    # and it is the argmax of the fitted curve itself below the 0.45 limit (beyond it the
    # approximation rises again, which is why Yi caps the estimate)
    grid = [0.45 * i / 45000 for i in range(1, 45001)]
    assert s_m == pytest.approx(max(grid, key=fit.mu), abs=2e-5)


@pytest.mark.parametrize("name", ["wet_asphalt", "dry_concrete", "wet_cobblestone", "snow"])
def test_yi_fit_other_surfaces_peak_slip(name):
    true = SURFACES[name]
    s_m, _ = fit_yi_loglinear(true, slip_max=0.3).peak_slip()
    assert abs(s_m - peak(true)[0]) < 0.02


def test_yi_fit_recovers_speed_parameter():
    true = YiBurckhardt(1.2801, 23.99, 0.52, c4=0.02)
    fixed = fit_yi_loglinear(true)  # one speed: p5 taken from C4
    both = fit_yi_loglinear(true, speeds_mps=(5.0, 15.0, 30.0))  # p5 fitted
    assert fixed.p5 == 0.02
    assert both.p5 == pytest.approx(0.02, abs=1e-9)
    assert both.mu(0.15, 25.0) == pytest.approx(true.mu(0.15, 25.0), abs=0.006)


def test_yi_peak_limit_and_table_i():
    s_m, mu_m = yi_peak(YI_TABLE_I_THETA)
    assert 0.2 < s_m < 0.3 and 0.9 < mu_m < 1.05
    # a curve rising all the way gets the 0.45 limit of Yi's footnote 4
    rising = (0.0, 0.0, 0.0, 1.0, 0.0)  # mu = s
    assert yi_peak(rising) == pytest.approx((0.45, 0.45))
    assert yi_peak(rising, slip_limit=0.3)[0] == 0.3
    # a peak beyond the limit is capped too
    late = fit_yi_loglinear(Rational(mu_peak=0.8, slip_peak=0.7), slip_max=0.9)
    assert late.peak_slip(slip_limit=1.0)[0] > 0.6
    assert late.peak_slip()[0] == tyre.YI_SLIP_LIMIT
    # 4-element theta = p5 of 0; speed lowers mu_m via exp(-p5 v)
    assert yi_peak(YI_TABLE_I_THETA[:4]) == pytest.approx(yi_peak(YI_TABLE_I_THETA))
    assert yi_peak(YI_TABLE_I_THETA, speed_mps=20.0)[1] == pytest.approx(mu_m * math.exp(-0.2))


def test_yi_peak_bad_theta():
    with pytest.raises(ParameterError, match="theta"):
        yi_peak((1.0, 2.0, 3.0))
    with pytest.raises(ParameterError, match=r"theta\[1\]"):
        yi_peak((1.0, float("nan"), 3.0, 1.0))
    with pytest.raises(ParameterError, match="slip_limit"):
        yi_peak(YI_TABLE_I_THETA, slip_limit=1.5)


# ---------------------------------------------------------------------------- helpers


def test_initial_slope_matches_finite_difference():
    for m in [*SURFACES.values(), YiBurckhardt(0.857, 33.822, 0.347, c4=0.03), LI_DEFINED_ROAD]:
        h = 1e-7
        assert initial_slope(m, speed_mps=10.0) == pytest.approx(m.mu(h, 10.0) / h, rel=1e-4)
    assert initial_slope(SURFACES["dry_asphalt"]) == pytest.approx(1.2801 * 23.99 - 0.52)


def test_mu_locked():
    assert mu_locked(SURFACES["snow"]) == SURFACES["snow"].mu(1.0)
    assert mu_locked(surface("dry_asphalt", c4=0.02), speed_mps=30.0) == pytest.approx(
        SURFACES["dry_asphalt"].mu(1.0) * math.exp(-0.6)
    )


def test_models_are_frozen():
    m = SURFACES["dry_asphalt"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.c1 = 2.0  # type: ignore[misc]


# ---------------------------------------------------------------------------- registry


def test_make_model_examples():
    m = make_model("burckhardt", surface="wet_asphalt")
    assert m == SURFACES["wet_asphalt"]
    m = model_from_config({"model": "burckhardt", "surface": "wet_asphalt", "c4": 0.03})
    assert isinstance(m, Burckhardt) and m.c4 == 0.03 and m.c1 == 0.857
    r = make_model("rational", mu_peak=0.6, slip_peak=0.4)
    assert r == Rational(0.6, 0.4)
    mf = make_model("magic_formula")
    assert mf == MagicFormula()
    mfw = make_model("magic_formula", surface="wet_asphalt", d=0.7)
    assert mfw.d == 0.7 and mfw.b == 12.0
    yb = make_model("yi_burckhardt", surface="dry_asphalt", c4=0.02)
    assert isinstance(yb, YiBurckhardt) and (yb.c1, yb.c4) == (1.2801, 0.02)
    yl = make_model("yi_loglinear", surface="dry_asphalt")
    assert yl.peak_slip()[0] == pytest.approx(0.17, abs=0.01)
    yt = make_model("yi_loglinear", theta=list(YI_TABLE_I_THETA))
    assert yt.theta == pytest.approx(YI_TABLE_I_THETA)
    b = make_model("burckhardt", c1=1, c2=20, c3=0.5)  # TOML ints accepted as floats
    assert isinstance(b.c1, float)
    assert set(MODELS) == {
        "burckhardt",
        "yi_burckhardt",
        "yi_loglinear",
        "rational",
        "magic_formula",
    }


@pytest.mark.parametrize(
    "kind,params,words",
    [
        ("pacejka96", {}, ["pacejka96", "burckhardt", "magic_formula"]),
        (
            "rational",
            {"mu_peak": 0.6, "slip_peak": 0.4, "stiffness": 3},
            ["stiffness", "mu_peak", "slip_peak"],
        ),
        ("rational", {"mu_peak": "0.6", "slip_peak": 0.4}, ["mu_peak", "real number"]),
        ("rational", {"mu_peak": True, "slip_peak": 0.4}, ["mu_peak"]),
        ("rational", {"mu_peak": 0.6}, ["slip_peak"]),
        ("rational", {"mu_peak": 0.6, "slip_peak": 1.5}, ["slip_peak", "<= 1"]),
        ("burckhardt", {"surface": "mud"}, ["mud", "wet_cobblestone"]),
        ("burckhardt", {"surface": "snow", "c4": -0.1}, ["c4", "0 <= c4 <= 1"]),
        ("burckhardt", {"surface": "snow", "c5": "x"}, ["c5"]),
        ("burckhardt", {"c1": 1.0, "c2": 20.0}, ["c3", "surface"]),
        ("burckhardt", {"c1": 1.0, "c2": 20.0, "c3": 2.0}, ["c3", "mu(1) >= 0"]),
        ("burckhardt", {"c1": float("nan"), "c2": 20.0, "c3": 0.1}, ["c1"]),
        ("burckhardt", {"c1": -1.0, "c2": 20.0, "c3": 0.1}, ["c1", "0 < c1"]),
        ("burckhardt", {"surface": "snow", "name": ""}, ["name"]),
        ("magic_formula", {"c": 0.0}, ["c", "0 < c <= 3"]),
        ("magic_formula", {"e": 1.5}, ["e", "e <= 1"]),
        ("magic_formula", {"c": 2.9, "e": 0.0, "b": 20.0}, ["c", "negative"]),
        ("magic_formula", {"surface": "gravel"}, ["gravel", "dry_asphalt"]),
        ("yi_loglinear", {"p1": 50.0, "p2": 3.0, "p3": 4.0, "p4": -1.0}, ["p4", "0 < p4"]),
        ("yi_loglinear", {"theta": [1.0, 2.0]}, ["theta", "4 or 5"]),
        ("yi_loglinear", {"theta": [3.9, 3.0, 4.5, 1.1], "p2": 1.0}, ["p2", "theta"]),
        ("yi_burckhardt", {"surface": "snow", "c5": 0.001}, ["c5", "c4"]),
    ],
)
def test_bad_parameters_raise_with_field_name(kind, params, words):
    with pytest.raises(ParameterError) as e:
        make_model(kind, **params)
    msg = str(e.value)
    for w in words:
        assert w in msg, (w, msg)
    assert isinstance(e.value, ValueError)


def test_model_from_config_needs_model_key():
    with pytest.raises(ParameterError, match="model"):
        model_from_config({"surface": "snow"})


def test_fit_bad_range():
    with pytest.raises(ParameterError, match="slip_min"):
        fit_yi_loglinear(SURFACES["dry_asphalt"], slip_min=0.0)
    with pytest.raises(ParameterError, match="n_points"):
        fit_yi_loglinear(SURFACES["dry_asphalt"], n_points=3)
