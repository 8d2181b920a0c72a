"""Li, Du, Li 2020 (MSMES-AFSMC): the pieces of controllers/li2020.py and the Table 3 reproduction.

Run with ``-s`` to see our distances beside the paper's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from abs_mj import controllers
from abs_mj.brakes import BrakeSystem, make_brakes
from abs_mj.controllers import li2020 as li
from abs_mj.errors import ParameterError
from abs_mj.interfaces import TorqueDemand
from abs_mj.scenarios.papers import format_rows, load_all
from abs_mj.scenarios.papers import li2020 as repro
from abs_mj.tyre import Rational, peak, surface

DT = 0.005


# ------------------------------------------------------------------------------------------------
# Fuzzy pieces
# ------------------------------------------------------------------------------------------------


def test_memberships_shape():
    """Five Gaussians exp(-((s - c_i) / (pi/24))^2), c = 0, +-pi/12, +-pi/6 (Li sec. 3.2)."""
    c = li.AFSMC_CENTRES
    assert len(c) == 5 and c == tuple(sorted(c))
    assert c[2] == 0.0 and math.isclose(c[3], math.pi / 12) and math.isclose(c[4], math.pi / 6)
    for i, ci in enumerate(c):
        w = li.memberships(ci)
        assert w[i] == pytest.approx(1.0)  # each set peaks at 1 at its own centre
        assert max(w) == w[i]
        # one width away from the centre the set is down to 1/e
        assert li.memberships(ci + li.AFSMC_WIDTH)[i] == pytest.approx(math.exp(-1.0))
    # symmetric about s = 0
    for s in (0.05, 0.2, 0.4):
        assert li.memberships(s) == pytest.approx(tuple(reversed(li.memberships(-s))))
    # the raw strengths do not sum to 1 (they are normalised by eq. (50)) ...
    assert sum(li.memberships(math.pi / 24)) != pytest.approx(1.0, abs=1e-3)
    # ... the regressive vector xi does, everywhere, also far outside the universe
    for s in np.linspace(-3.0, 3.0, 61):
        xi = li.normalised_weights(li.memberships(float(s)), s=float(s))
        assert sum(xi) == pytest.approx(1.0) and min(xi) >= 0.0
    assert li.normalised_weights(li.memberships(50.0), s=50.0) == (0, 0, 0, 0, 1.0)
    assert li.normalised_weights(li.memberships(-50.0), s=-50.0) == (1.0, 0, 0, 0, 0)


def test_centre_of_gravity_defuzzification():
    """u = sum w_i theta_i / sum w_i (48) equals theta^T xi (49)-(50)."""
    theta = (-500.0, 0.0, 400.0, 900.0, 1500.0)
    for s in (-0.6, -0.13, 0.0, 0.07, 0.3, 0.9):
        w = li.memberships(s)
        u = li.centre_of_gravity(w, theta)
        xi = li.normalised_weights(w, s=s)
        assert u == pytest.approx(sum(t * x for t, x in zip(theta, xi)))
        assert min(theta) <= u <= max(theta)
    # at a centre the output is that rule's consequent, up to the neighbours' exp(-4) = 1.8 % weight
    assert li.centre_of_gravity(li.memberships(0.0), theta) == pytest.approx(400.0, rel=0.01)
    assert li.centre_of_gravity(li.memberships(math.pi / 6), (1, 1, 1, 1, 1)) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        li.centre_of_gravity((0.0,) * 5, theta)


def test_psi_positive_increasing():
    """Psi (41) is positive, beta/2 at e = 0, grows with |e| towards beta."""
    a, b = 100.0, 20.0
    assert li.psi(0.0, alpha=a, beta=b) == pytest.approx(b / 2)
    vals = [li.psi(e, alpha=a, beta=b) for e in (0.0, 0.005, 0.01, 0.03, 0.1, 0.4)]
    assert all(x < y for x, y in zip(vals, vals[1:]))
    assert vals[-1] == pytest.approx(b, rel=1e-6)
    assert li.psi(-0.03, alpha=a, beta=b) == li.psi(0.03, alpha=a, beta=b)


# ------------------------------------------------------------------------------------------------
# AFSMC adaptive laws
# ------------------------------------------------------------------------------------------------


def test_adaptive_law_signs():
    """(61) theta_dot = eta1 s xi, (62) u_rb = E sgn(s), (63) E_dot = eta2 |s|: slip below the
    reference (s > 0) raises the torque, above it (s < 0) lowers it; E_hat only grows."""
    p = li.CosrAfsmcParams(warm_start=False)
    up = li.Afsmc(p)
    torques, thetas = [], []
    for _ in range(40):
        torques.append(up.update(slip_ref=0.2, slip=0.05, dt=DT))
        thetas.append(list(up.theta))
    assert up.s > 0 and torques[-1] > torques[20] > torques[0] == 0.0
    # s > 0 and xi >= 0: no consequent ever decreases (the output may dip for a sample when s moves
    # onto a set that has not learnt yet: the map is learnt rule by rule)
    assert all(b >= a for t0, t1 in zip(thetas, thetas[1:]) for a, b in zip(t0, t1))
    assert up.e_hat > 0 and 0 < up.u_rb <= up.e_hat  # u_rb uses E_hat before this sample's update
    dn = li.Afsmc(li.CosrAfsmcParams())  # warm start: theta(0) ~ 480 N m at s = 0
    u0 = dn.update(slip_ref=0.2, slip=0.2, dt=DT)
    e_hats = []
    for _ in range(40):
        dn.update(slip_ref=0.2, slip=0.5, dt=DT)
        e_hats.append(dn.e_hat)
    assert dn.s < 0 and dn.u < u0 and -dn.e_hat <= dn.u_rb < 0
    assert all(x < y for x, y in zip(e_hats, e_hats[1:]))
    # one step of (61) by hand
    a = li.Afsmc(li.CosrAfsmcParams(warm_start=False))
    a.update(slip_ref=0.3, slip=0.1, dt=DT)
    xi = li.normalised_weights(li.memberships(a.s), s=a.s)
    assert a.theta == pytest.approx([800.0 * a.s * x * DT for x in xi])


def test_warm_start_is_the_ideal_controller_at_the_rule_centres():
    """theta_i(0) = G_n^-1 (-F_n + Psi(c_i) c_i), eq. (10)-(11), (51), Li's m, J, R, g."""
    p = li.AfsmcParams()
    th = li.initial_consequents(p)
    hold = 0.4 * (1.0 * 9.8 * 0.8 / 0.3 + 0.3 * 400.0 * 9.8)  # mu_n (J g (1 - lambda) / R + R m g)
    assert th[2] == pytest.approx(hold)
    assert th[4] - th[2] == pytest.approx(
        1.0 * 30.0 / 0.3 * li.psi(math.pi / 6, alpha=100, beta=20) * math.pi / 6
    )
    assert list(th) == sorted(th)
    assert li.initial_consequents(li.AfsmcParams(warm_start=False)) == (0.0,) * 5


# ------------------------------------------------------------------------------------------------
# MSMES switching indicators on synthetic inputs
# ------------------------------------------------------------------------------------------------


def _feed(seeker, mus):
    refs = []
    for mu in mus:
        refs.append(seeker.update(mu=mu, dt=DT))
    return refs


def test_msmes_stops_at_a_flat_peak():
    """mu flat (at the peak): e = mu - g falls at rho = 0.5 < 1 (indicator 1) and crosses a whole
    relay interval Y in 0.2 s > 0.1 s (indicator 2): the seeking stops and the slip is held."""
    sk = li.Msmes(li.MsmesAfsmcParams())
    refs = _feed(sk, [0.5] * int(0.6 / DT))
    assert not sk.seeking and sk.stops == 1
    i_stop = next(
        i for i in range(len(refs)) if refs[i] == refs[-1] and all(r == refs[-1] for r in refs[i:])
    )
    assert 0.25 <= i_stop * DT <= 0.35  # second relay switch: 0.1 s to the first, 0.2 s more
    assert abs(sk.e_dot) < 1.0


def test_msmes_keeps_seeking_on_a_steep_rise_and_while_sliding():
    # mu rising at 3 /s (the approach on a steep curve): |e_dot| = 2.5 > 1, indicator 1 never holds
    sk = li.Msmes(li.MsmesAfsmcParams())
    _feed(sk, [0.1 + 3.0 * DT * k for k in range(int(0.3 / DT))])
    assert sk.seeking and sk.stops == 0
    # mu rising at exactly rho (ideal sliding: e constant, e_dot = 0): indicator 1 holds, but e never
    # crosses a relay interval, so Li's indicator 2 ("int e_dot dt = Y, t > 0.1 s") does not fire ...
    ramp = [0.1 + 0.5 * DT * k for k in range(int(0.5 / DT))]
    sk = li.Msmes(li.MsmesAfsmcParams())
    _feed(sk, ramp)
    assert sk.seeking and sk.quiet_s > 0.4
    # ... while the literal timer reading stops after 0.1 s
    sk = li.Msmes(li.MsmesAfsmcParams(stop_rule="timer"))
    refs = _feed(sk, ramp)
    assert not sk.seeking
    assert refs[-1] == pytest.approx(refs[0] + 0.1 * 1.0, abs=2 * DT)  # moved at k = 1 for ~0.1 s


def test_msmes_restart_on_road_change():
    """Indicator 3: after the stop, |e_dot| > 10 restarts the seeking; a smaller jump does not."""
    sk = li.Msmes(li.MsmesAfsmcParams())
    _feed(sk, [0.38] * int(0.6 / DT))
    assert not sk.seeking
    _feed(sk, [0.38 + 0.02])  # e_dot = 0.02 / 5 ms - 0.5 = 3.5
    assert not sk.seeking and sk.restarts == 0
    _feed(sk, [0.5])  # e_dot = 0.1 / 5 ms - 0.5 = 19.5 > 10: the road changed
    assert sk.seeking and sk.restarts == 1 and sk.k_eff == 1.0


def test_esa_finds_the_peak_of_a_static_map():
    """Li Fig. 14 without the slip loop (mu = mu(lambda_d)): the classic ESA climbs the defined
    road and oscillates about its optimum 0.4 by about +-k Y / (2 rho) = +-0.1; the MSMES stops
    inside that band and holds."""
    road = Rational(mu_peak=0.6, slip_peak=0.4)
    esa = li.SlidingModeEsa(li.EsaAfsmcParams())
    ms = li.Msmes(li.MsmesAfsmcParams())
    e_refs, m_refs = [], []
    for _ in range(int(3.0 / DT)):
        e_refs.append(esa.update(mu=road.mu(esa.slip_ref), dt=DT))
        m_refs.append(ms.update(mu=road.mu(ms.slip_ref), dt=DT))
    late = np.array(e_refs[int(1.0 / DT) :])
    assert (
        abs(late.mean() - 0.4) < 0.03 and late.max() - late.min() > 0.1
    )  # ESA: oscillates about 0.4
    assert ms.stops == 1 and abs(m_refs[-1] - 0.4) <= 0.1 + 1e-9  # MSMES: stopped, in the band
    assert len(set(m_refs[-int(1.0 / DT) :])) == 1  # ... and no oscillation after the stop


def test_registered_with_the_papers_values():
    for name in ("msmes_afsmc", "esa_afsmc", "cosr_afsmc"):
        info = controllers.REGISTRY[name]
        assert "Li" in info.paper and info.params is not None
    p = li.MsmesAfsmcParams()
    assert (p.eta1, p.eta2, p.k, p.y, p.stop_edot, p.stop_time_s, p.restart_edot) == (
        800,
        200,
        1,
        0.1,
        1,
        0.1,
        10,
    )
    assert p.wheel_radius_m == 0.3 and li.CosrAfsmcParams().slip_ref == 0.2
    c = controllers.make("msmes_afsmc")
    assert c.period_s == 0.005
    with pytest.raises(ParameterError):
        controllers.make("msmes_afsmc", params={"stop_rule": "sometimes"})
    with pytest.raises(ParameterError):
        controllers.make("cosr_afsmc", params={"decel_source": "gps"})


def test_li_allocation_of_the_brake_system():
    """Li sec. 3.3 as BrakeSystem implements it: T <= T_rmax -> regen alone; T > T_rmax -> the
    hydraulics track T and regen fills T - T_hb. Switching back to regen alone drops the
    hydraulics to 0, and while they drain the total exceeds the demand (the paper's rule taken
    literally: T_rb* = T, not T - T_hb)."""
    bp = make_brakes(
        {
            "dead_time_ms": 0.0,
            "pedal": {"apply_rate_bar_per_s": 15000.0},
            "regen": {"dead_time_s": 0.02, "time_constant_s": 0.01, "max_torque_nm": 200.0},
        }
    )
    b = BrakeSystem(bp, n_wheels=1, dt_s=0.0005)

    def hold(torque, seconds):
        for _ in range(int(round(seconds / 0.0005))):
            b.step(dt_s=0.0005, pedal=1.0, commands=[TorqueDemand(torque)])
        return b.hydraulic_torque_nm[0], b.regen_torque_nm[0], b.torque_nm[0]

    th, tr, tot = hold(150.0, 0.2)
    assert th == 0.0 and tr == pytest.approx(150.0, abs=0.1)
    th, tr, tot = hold(600.0, 0.2)
    assert (
        th == pytest.approx(600.0, abs=15.0)
        and tot == pytest.approx(600.0, abs=1.0)
        and 0 <= tr <= 200
    )
    th, tr, tot = hold(150.0, 0.03)
    assert tot > 1.5 * 150.0  # draining hydraulics + regen already at T


# ------------------------------------------------------------------------------------------------
# Table 3 reproduction
# ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs():
    return repro.run_all()


@pytest.fixture(scope="module")
def rows(runs):
    r = repro.rows_from(runs)
    print()
    print(format_rows(r))
    return r


def _d(runs, case, ctrl):
    return runs[(case, ctrl)].distance_m


def test_reproduction_is_registered():
    assert "li2020" in load_all()


# Tolerance on Table 3 distances: 5 %. Li's own distances exceed the steady-state distance
# v0^2 / (2 mu(lambda) g) of the slip they track by 0.6 % (COSR, defined road: 96.22 vs 95.66 m)
# to 4.4 % (COSR, wet cobble: 127.6 vs 122.2 m): that spread is the transient (torque build-up,
# seeking time) which depends on what the paper does not give (initial adaptive parameters,
# initial reference, T_rmax, controller period, the hydraulic master pressure). A distance outside
# +-5 % would mean a different steady friction level, i.e. a different plant or controller.
TOLERANCE = 0.05


def test_table3_distances_within_tolerance(rows, runs):
    for case, theirs in repro.TABLE3.items():
        for ctrl, value in theirs.items():
            ours = _d(runs, case, ctrl)
            assert abs(ours - value) / value <= TOLERANCE, (
                f"{case} {ctrl}: ours {ours:.2f} m vs Li {value} m"
            )


def test_defined_road_qualitative(rows, runs):
    """Li's main claim: on the defined road (optimum 0.4, far from 0.2) MSMES-AFSMC stops clearly
    shorter than COSR-AFSMC, and not longer than locked wheels."""
    ms = _d(runs, "li2020_defined_road", "msmes_afsmc")
    cosr = _d(runs, "li2020_defined_road", "cosr_afsmc")
    locked = _d(runs, "li2020_defined_road", "none")
    assert ms < 0.9 * cosr  # Li: 13.2 % shorter
    assert ms <= locked and cosr <= locked
    # ideal bounds: v0^2 / (2 g mu) at the peak (0.6) and at slip 0.2 (0.48), g = 9.81 (the plant's)
    assert ms >= 30.0**2 / (2 * 9.81 * 0.6)
    assert cosr == pytest.approx(30.0**2 / (2 * 9.81 * 0.48), rel=0.02)
    esa = _d(runs, "li2020_defined_road", "esa_afsmc")
    assert esa < 0.9 * cosr


def test_msmes_holds_slip_near_the_optimum(runs):
    """Defined road: the MSMES stops seeking once and holds the slip within the ESA's limit-cycle
    band about the optimum 0.4 (+-k Y / (2 rho) = +-0.1), where mu is within 5 % of mu* = 0.6."""
    run = runs[("li2020_defined_road", "msmes_afsmc")]
    ref, slip = repro.settled_slip(run)
    assert abs(ref - 0.4) <= 0.1 and abs(slip - ref) < 0.02
    assert Rational(mu_peak=0.6, slip_peak=0.4).mu(slip) >= 0.95 * 0.6
    assert run.internals["stops"][-1] >= 1
    # after the stop the reference does not move (no ESA oscillation)
    seeking = run.internals["seeking"]
    i = int(np.argmax(seeking == 0.0))
    later = run.internals["slip_ref"][i:]
    assert np.ptp(later) == 0.0


def test_changing_road_qualitative(runs):
    """Changing road: MSMES-AFSMC shorter than COSR-AFSMC, by less than on the defined road (Li:
    3.4 % vs 13.2 %); after the change to the defined road the reference rises above 0.3."""
    ms = _d(runs, "li2020_changing_road", "msmes_afsmc")
    cosr = _d(runs, "li2020_changing_road", "cosr_afsmc")
    imp = (cosr - ms) / cosr
    imp_defined = 1 - _d(runs, "li2020_defined_road", "msmes_afsmc") / _d(
        runs, "li2020_defined_road", "cosr_afsmc"
    )
    assert 0.0 < imp < imp_defined
    run = runs[("li2020_changing_road", "msmes_afsmc")]
    after = run.internals["slip_ref"][run.t_s > 4.8]
    assert after.size and after.min() > 0.3


def test_wet_cobble_msmes_close_to_cosr(runs):
    """Li: the wet-cobble optimum is close to 0.2, so the two distances are close (2.5 % apart)."""
    ms = _d(runs, "li2020_wet_cobble", "msmes_afsmc")
    cosr = _d(runs, "li2020_wet_cobble", "cosr_afsmc")
    assert abs(ms - cosr) / cosr < 0.03


@pytest.mark.xfail(
    strict=True,
    reason=(
        "Not reproduced: on wet cobble our MSMES-AFSMC stops ~1.7 % LONGER than COSR-AFSMC (Li: 2.5 % "
        "shorter). Eq. (7) with Li's Table 2 constants peaks at slip 0.14 with mu 0.380, and mu(0.2) = "
        "0.376: tracking the true peak can gain at most 1.1 % over COSR in steady state, less than Li's "
        "2.5 %. Our COSR is within 0.7 % of its steady-state distance (Li's is 4.4 % above it), and the "
        "seeking costs more than the 1.1 % it can win (the ESA limit cycle spans +-0.1 slip; the MSMES "
        "stops at an edge of it, ~0.1 below the peak)."
    ),
)
def test_wet_cobble_msmes_shorter_than_cosr(runs):
    assert _d(runs, "li2020_wet_cobble", "msmes_afsmc") < _d(
        runs, "li2020_wet_cobble", "cosr_afsmc"
    )


def test_wet_cobble_peak_facts():
    """What bounds the wet-cobble improvement (used in the xfail reason above)."""
    wc = surface("wet_cobblestone")
    s_opt, mu_max = peak(wc)
    assert s_opt == pytest.approx(0.14, abs=0.005) and mu_max == pytest.approx(0.380, abs=0.001)
    assert wc.mu(0.2) / mu_max > 0.985


def test_regen_limit_straddled_by_the_demand_spikes_the_torque():
    """With the project's default T_rmax = 400 N m the wet-cobble demand (~450 N m) crosses T_rmax
    and sec. 3.3 switches between 'regen alone' and 'hydraulics + regen': the total torque then
    overshoots the demand by several hundred N m (regen 20 ms late, hydraulics draining); with
    T_rmax = 200 N m (the scenario files) it stays blended."""
    out = {}
    for tmax in (200.0, 400.0):
        run = repro.run_case(
            "li2020_wet_cobble",
            "esa_afsmc",
            brakes={"regen": {"dead_time_s": 0.02, "time_constant_s": 0.01, "max_torque_nm": tmax}},
        )
        sig = run.result.signals
        torque = np.interp(run.t_s, sig["t_s"], sig["torque_nm"][:, 0])
        speed = np.interp(run.t_s, sig["t_s"], sig["speed_mps"])
        m = (run.t_s > 0.3) & (speed > 2.0)
        out[tmax] = (
            float(np.sqrt(np.mean((torque - run.internals["u_nm"])[m] ** 2))),
            run.distance_m,
        )
    print(
        f"\nwet cobble ESA-AFSMC, rms(total torque - demand): T_rmax 200: {out[200.0][0]:.0f} N m "
        f"({out[200.0][1]:.1f} m), T_rmax 400: {out[400.0][0]:.0f} N m ({out[400.0][1]:.1f} m)"
    )
    assert out[400.0][0] > 3 * out[200.0][0]
