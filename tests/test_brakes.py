"""Tests of abs_mj.brakes (pure Python brake models)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from abs_mj.brakes import (
    AxleBrakeParams,
    BrakeParams,
    BrakeSystem,
    ElectricMotorBrake,
    ElectricMotorParams,
    HydraulicModulator,
    ModulatorParams,
    Pedal,
    PedalParams,
    PressureDemand,
    QuantisedTorqueActuator,
    QuantiserParams,
    RegenerativeBrake,
    RegenParams,
    TorqueDemand,
    ValveCommand,
    ValveMode,
    dead_time_steps,
    default_front_axle,
    default_rear_axle,
    make_brakes,
    proportioned_pressure_pa,
)
from abs_mj.errors import ParameterError

DT = 0.0005
BAR = 1e5
INC = ValveCommand(ValveMode.INCREASE)
HOLD = ValveCommand(ValveMode.HOLD)
DEC = ValveCommand(ValveMode.DECREASE)

# Li 2020 eq. (17) in bar and seconds
A_INC, N_INC = 37.5416, 0.59
A_DEC, N_DEC = 38.3128, 0.93


def _t90_closed_form(pm_bar: float) -> float:
    # d(pm - p)/dt = -a (pm - p)^n  ->  e^(1-n) falls linearly at a (1 - n)
    q = 1.0 - N_INC
    return (pm_bar**q - (0.1 * pm_bar) ** q) / (A_INC * q)


def _t90_ivp(pm_bar: float) -> float:
    def rhs(t, y):
        return [A_INC * max(pm_bar - y[0], 0.0) ** N_INC]

    def hit(t, y):
        return y[0] - 0.9 * pm_bar

    hit.terminal = True
    sol = solve_ivp(rhs, (0.0, 5.0), [0.0], events=hit, rtol=1e-10, atol=1e-10, max_step=1e-3)
    return float(sol.t_events[0][0])


def _modulator(**kw) -> HydraulicModulator:
    return HydraulicModulator(dt_s=DT, **kw)


def _build_up_time(pm_pa: float) -> float:
    m = _modulator()
    k = 0
    while m.pressure_pa < 0.9 * pm_pa:
        m.step(master_pressure_pa=pm_pa, command=INC)
        k += 1
        assert k < 10_000
    return k * DT


# ------------------------------------------------------------------ hydraulic modulator


@pytest.mark.parametrize("pm_bar", [150.0, 100.0, 50.0])
def test_build_up_time_matches_li_eq17(pm_bar):
    t_model = _build_up_time(pm_bar * BAR)
    t_closed = _t90_closed_form(pm_bar)
    t_ivp = _t90_ivp(pm_bar)
    assert t_ivp == pytest.approx(t_closed, rel=1e-3)  # independent check of the closed form
    assert t_model == pytest.approx(t_ivp, rel=0.01)
    assert abs(t_model - t_ivp) <= DT + 1e-12  # first sample past the crossing


def test_build_up_time_is_passenger_car_like():
    # Bosch figure (docs/reference.md): about 0.36 s; Li's law read in bar gives 0.31 s at 150 bar.
    t = _build_up_time(150 * BAR)
    assert 0.25 < t < 0.45
    assert t == pytest.approx(0.310, abs=0.002)


def test_increase_trajectory_matches_ivp_at_every_sample():
    pm_bar = 120.0
    m = _modulator()
    n = 800
    ours = []
    for _ in range(n):
        m.step(master_pressure_pa=pm_bar * BAR, command=INC)
        ours.append(m.pressure_pa / BAR)
    t_eval = DT * np.arange(1, n + 1)
    sol = solve_ivp(
        lambda t, y: [A_INC * max(pm_bar - y[0], 0.0) ** N_INC],
        (0.0, t_eval[-1]),
        [0.0],
        t_eval=t_eval,
        rtol=1e-10,
        atol=1e-9,
        max_step=2e-4,
    )
    assert np.max(np.abs(np.array(ours) - sol.y[0])) < 0.01  # bar


def test_hold_holds_exactly():
    m = _modulator()
    for _ in range(200):
        m.step(master_pressure_pa=100 * BAR, command=INC)
    p = m.pressure_pa
    assert 10 * BAR < p < 100 * BAR
    for _ in range(5000):
        m.step(master_pressure_pa=100 * BAR, command=HOLD)
        assert m.pressure_pa == p
        assert m.valve_mode is ValveMode.HOLD


@pytest.mark.parametrize("p0_bar", [0.0, 2.0])
def test_decrease_reaches_p0_and_never_below(p0_bar):
    p0 = p0_bar * BAR
    m = _modulator(params=ModulatorParams(reservoir_pressure_pa=p0))
    m.reset(pressure_pa=100 * BAR)
    prev = m.pressure_pa
    k = 0
    while m.pressure_pa > p0:
        m.step(master_pressure_pa=150 * BAR, command=DEC)
        assert p0 <= m.pressure_pa <= prev
        prev = m.pressure_pa
        k += 1
        assert k < 10_000
    # closed form of Li eq. (17) decreasing: finite time (e0^(1-n)) / (a (1-n)); with p0 > 0 the
    # last ulp of p is snapped (the n = 0.93 tail below float resolution lasts up to ~0.03 s)
    q = 1.0 - N_DEC
    t_closed = (100.0 - p0_bar) ** q / (A_DEC * q)
    tol = DT + 1e-12 if p0 == 0.0 else 0.04
    assert k * DT == pytest.approx(t_closed, abs=tol)
    for _ in range(100):
        m.step(master_pressure_pa=150 * BAR, command=DEC)
        assert m.pressure_pa == p0
    assert m.torque_nm == pytest.approx(m.torque_gain_nm_per_pa * p0)


def test_pressure_demand_tracked_without_overshoot():
    m = _modulator()
    band = m.params.demand_band_pa
    pm = 150 * BAR
    target = 60 * BAR
    for _ in range(2000):
        m.step(master_pressure_pa=pm, command=PressureDemand(target))
        assert m.pressure_pa <= target
    assert abs(m.pressure_pa - target) <= band
    assert m.valve_mode is ValveMode.HOLD
    target2 = 20 * BAR
    for _ in range(2000):
        m.step(master_pressure_pa=pm, command=PressureDemand(target2))
        assert m.pressure_pa >= target2
    assert abs(m.pressure_pa - target2) <= band
    # demand above the master pressure: follows master, never above it
    for _ in range(4000):
        m.step(master_pressure_pa=80 * BAR, command=PressureDemand(120 * BAR))
        assert m.pressure_pa <= 80 * BAR
    assert m.pressure_pa == pytest.approx(80 * BAR, abs=0.01 * BAR)


def test_pressure_demand_modes_follow_error_sign():
    m = _modulator()
    m.step(master_pressure_pa=100 * BAR, command=PressureDemand(50 * BAR))
    assert m.valve_mode is ValveMode.INCREASE
    m.reset(pressure_pa=80 * BAR)
    m.step(master_pressure_pa=100 * BAR, command=PressureDemand(50 * BAR))
    assert m.valve_mode is ValveMode.DECREASE
    m.reset(pressure_pa=50.2 * BAR)
    m.step(master_pressure_pa=100 * BAR, command=PressureDemand(50 * BAR))
    assert m.valve_mode is ValveMode.HOLD
    assert m.pressure_pa == 50.2 * BAR


def test_torque_demand_converted_through_gain():
    m = _modulator()
    t_star = 1200.0
    for _ in range(3000):
        m.step(master_pressure_pa=150 * BAR, command=TorqueDemand(t_star))
        assert m.torque_nm <= t_star + 1e-9
    assert m.pressure_pa == pytest.approx(
        t_star / m.torque_gain_nm_per_pa, abs=m.params.demand_band_pa
    )


def test_none_follows_master_never_above():
    # the master ramps up; with None (inlet open) the wheel follows, never above master
    ped = Pedal(dt_s=DT)
    m = _modulator()
    for _k in range(2000):
        ped.step(demand=1.0)
        m.step(master_pressure_pa=ped.front_pressure_pa, command=None)
        assert m.pressure_pa <= ped.front_pressure_pa
        assert m.valve_mode is ValveMode.INCREASE
    assert m.pressure_pa == pytest.approx(ped.params.max_pressure_pa, rel=1e-6)


def test_check_valve_returns_fluid_when_master_released():
    m = _modulator()
    m.reset(pressure_pa=100 * BAR)
    for _ in range(2000):
        m.step(master_pressure_pa=0.0, command=HOLD)
    assert m.pressure_pa == 0.0
    m2 = _modulator(params=ModulatorParams(check_valve=False))
    m2.reset(pressure_pa=100 * BAR)
    for _ in range(2000):
        m2.step(master_pressure_pa=0.0, command=HOLD)
    assert m2.pressure_pa == 100 * BAR


def test_torque_is_2_p_a_mu_r():
    axle = AxleBrakeParams(piston_area_m2=2.0e-3, pad_mu=0.4, effective_radius_m=0.12)
    assert axle.torque_gain_nm_per_pa == pytest.approx(2 * 2.0e-3 * 0.4 * 0.12)
    m = _modulator(axle=axle)
    m.reset(pressure_pa=70 * BAR)
    m.step(master_pressure_pa=100 * BAR, command=HOLD)
    assert m.torque_nm == pytest.approx(2 * 70 * BAR * 2.0e-3 * 0.4 * 0.12)
    # defaults: front discs bigger than rear
    assert default_front_axle().torque_gain_nm_per_pa > default_rear_axle().torque_gain_nm_per_pa


# ------------------------------------------------------------------ dead time


@pytest.mark.parametrize(
    "dead_s,dt_s", [(0.035, 0.0005), (0.02, 0.001), (0.0337, 0.001), (0.0, 0.0005), (0.1, 0.002)]
)
def test_dead_time_delays_by_exact_steps(dead_s, dt_s):
    n = round(dead_s / dt_s)
    assert dead_time_steps(dead_time_s=dead_s, dt_s=dt_s) == n
    m = HydraulicModulator(dt_s=dt_s, dead_time_s=dead_s)
    assert m.delay_steps == n
    m.reset(pressure_pa=80 * BAR)
    for _ in range(n + 5):  # flush the buffer with HOLD
        m.step(master_pressure_pa=100 * BAR, command=HOLD)
    p = m.pressure_pa
    history = []
    for _k in range(n + 5):
        m.step(master_pressure_pa=100 * BAR, command=DEC)
        history.append(m.pressure_pa)
    # the first n steps still apply HOLD, step n applies the first DECREASE
    assert all(h == p for h in history[:n])
    assert history[n] < p


def test_brake_system_dead_time_and_initial_none():
    dt = 0.0005
    bs = BrakeSystem(BrakeParams(dead_time_s=0.035), n_wheels=4, dt_s=dt)
    n = bs.delay_steps
    assert n == 70
    # None (no intervention) during the first dead time: the wheels follow the master at once;
    # the HOLD sent at step 0 arrives at step n and freezes the pressure from then on
    hist = []
    for _ in range(300):
        bs.step(dt_s=dt, pedal=1.0, commands=[HOLD] * 4)
        hist.append((bs.pressure_pa[0], bs.valve_mode[0]))
    assert all(
        hist[k][1] is ValveMode.INCREASE and hist[k][0] > (hist[k - 1][0] if k else 0.0)
        for k in range(n)
    )
    assert all(h == (hist[n - 1][0], ValveMode.HOLD) for h in hist[n:])
    p = list(bs.pressure_pa)
    assert p[0] > 1 * BAR
    cmds = [DEC, HOLD, HOLD, HOLD]
    for _k in range(n):
        bs.step(dt_s=dt, pedal=1.0, commands=cmds)
        assert bs.pressure_pa[0] == p[0]
    bs.step(dt_s=dt, pedal=1.0, commands=cmds)
    assert bs.pressure_pa[0] < p[0]
    assert bs.valve_mode[0] is ValveMode.DECREASE
    assert bs.pressure_pa[1] == p[1]


# ------------------------------------------------------------------ pedal / proportioning


def test_pedal_ramp_and_proportioning():
    pp = PedalParams()
    ped = Pedal(params=pp, dt_s=DT)
    steps_full = math.ceil(pp.max_pressure_pa / (pp.apply_rate_pa_per_s * DT) - 1e-9)
    for _ in range(steps_full - 1):
        ped.step(demand=1.0)
    assert ped.master_pressure_pa < pp.max_pressure_pa
    ped.step(demand=1.0)
    assert ped.master_pressure_pa == pytest.approx(pp.max_pressure_pa)
    assert steps_full * DT == pytest.approx(0.25, abs=DT)
    # knee point: rear = knee + slope (p - knee) above the knee
    pm = pp.max_pressure_pa
    assert ped.rear_pressure_pa == pytest.approx(
        pp.knee_pressure_pa + pp.knee_slope * (pm - pp.knee_pressure_pa)
    )
    assert proportioned_pressure_pa(pp, master_pressure_pa=20 * BAR) == pytest.approx(20 * BAR)
    p2 = PedalParams(rear_ratio=0.8, knee_slope=1.0)
    assert proportioned_pressure_pa(p2, master_pressure_pa=100 * BAR) == pytest.approx(80 * BAR)
    # master pressure target form
    ped.reset()
    for _ in range(2000):
        ped.step(demand=PressureDemand(40 * BAR))
    assert ped.master_pressure_pa == pytest.approx(40 * BAR)
    with pytest.raises(ParameterError, match="pedal"):
        ped.step(demand=1.5)
    with pytest.raises(ParameterError, match="pedal"):
        ped.step(demand=float("nan"))


def test_brake_system_rear_wheels_get_proportioned_pressure():
    bs = BrakeSystem(BrakeParams(dead_time_s=0.0), n_wheels=4, dt_s=DT)
    for _ in range(4000):
        bs.step(dt_s=DT, pedal=0.6, commands=[None] * 4)
        for w in range(4):
            inlet = bs.front_pressure_pa if w < 2 else bs.rear_pressure_pa
            assert bs.pressure_pa[w] <= inlet + 1e-6
            assert bs.torque_nm[w] >= 0.0
    pm = 0.6 * bs.params.pedal.max_pressure_pa
    pr = proportioned_pressure_pa(bs.params.pedal, master_pressure_pa=pm)
    assert bs.master_pressure_pa == pytest.approx(pm)
    assert bs.pressure_pa[0] == pytest.approx(pm, rel=1e-6)
    assert bs.pressure_pa[3] == pytest.approx(pr, rel=1e-6)
    assert pr < pm
    for w in range(4):
        assert bs.torque_nm[w] == pytest.approx(bs.torque_gain_nm_per_pa[w] * bs.pressure_pa[w])


def test_pressure_never_exceeds_master_under_increase():
    bs = BrakeSystem(n_wheels=4, dt_s=DT)
    for k in range(3000):
        pedal = 1.0 if k < 1500 else 0.3
        bs.step(
            dt_s=DT, pedal=pedal, commands=[INC, PressureDemand(200 * BAR), TorqueDemand(1e5), None]
        )
        if k < 1500:  # rising master: strictly through the inlet
            assert bs.pressure_pa[0] <= bs.front_pressure_pa
            assert bs.pressure_pa[1] <= bs.front_pressure_pa
            assert bs.pressure_pa[2] <= bs.rear_pressure_pa
            assert bs.pressure_pa[3] <= bs.rear_pressure_pa
    # after the driver eased off, the wheels came back down to the (lower) master
    assert bs.pressure_pa[0] == pytest.approx(bs.front_pressure_pa, rel=1e-6)


# ------------------------------------------------------------------ torque actuators


def test_quantiser_has_exactly_seven_levels():
    q = QuantisedTorqueActuator(dt_s=DT, dead_time_s=0.0)
    seen = set()
    for t in np.linspace(0.0, 2500.0, 5001):
        q.step(torque_nm=float(t))
        seen.add(q.torque_nm)
    assert sorted(seen) == [0.0, 250.0, 500.0, 750.0, 1000.0, 1250.0, 1500.0]
    assert q.quantise(124.9) == 0.0
    assert q.quantise(125.0) == 250.0
    assert q.quantise(1e9) == 1500.0
    q5 = QuantisedTorqueActuator(
        params=QuantiserParams(levels=5, max_torque_nm=1000.0), dt_s=DT, dead_time_s=0.0
    )
    assert q5.levels_nm == (0.0, 250.0, 500.0, 750.0, 1000.0)


def test_quantiser_dead_time_mauer():
    dt = 0.005  # Mauer: 5 ms sampling, 35 ms = 7 samples
    q = QuantisedTorqueActuator(dt_s=dt)
    assert q.delay_steps == 7
    out = []
    for _ in range(10):
        q.step(torque_nm=900.0)
        out.append(q.torque_nm)
    assert out[:7] == [0.0] * 7
    assert out[7:] == [1000.0] * 3


def test_regen_first_order_with_dead_time_matches_analytic():
    rp = RegenParams()  # Li Table 1: tau1 = 0.02 s, tau2 = 0.01 s
    r = RegenerativeBrake(params=rp, dt_s=DT)
    n = r.delay_steps
    assert n == 40
    ref = 300.0
    for k in range(400):
        r.step(torque_nm=ref)
        t = (k + 1) * DT
        expected = (
            0.0
            if t < rp.dead_time_s
            else ref * (1.0 - math.exp(-(t - rp.dead_time_s) / rp.time_constant_s))
        )
        assert r.torque_nm == pytest.approx(expected, abs=1e-9)
    # torque limit
    r.reset()
    for _ in range(2000):
        r.step(torque_nm=5000.0)
    assert r.torque_nm == pytest.approx(rp.max_torque_nm)


def test_brake_system_regen_blending_li_allocator():
    p = BrakeParams(regen=RegenParams(max_torque_nm=400.0), dead_time_s=0.035)
    bs = BrakeSystem(p, n_wheels=1, dt_s=DT)
    # below T_rmax: regen alone
    for _ in range(1000):
        bs.step(dt_s=DT, pedal=1.0, commands=[TorqueDemand(300.0)])
    assert bs.regen_torque_nm[0] == pytest.approx(300.0, rel=1e-6)
    assert bs.hydraulic_torque_nm[0] == 0.0
    assert bs.torque_nm[0] == pytest.approx(300.0, rel=1e-6)
    # above T_rmax: hydraulics track T, regen fills the gap; total reaches T faster than hydraulics
    bs.reset()
    hyd_only = BrakeSystem(BrakeParams(dead_time_s=0.035), n_wheels=1, dt_s=DT)
    demand = TorqueDemand(2000.0)
    k_blend = k_hyd = None
    for k in range(3000):
        bs.step(dt_s=DT, pedal=1.0, commands=[demand])
        hyd_only.step(dt_s=DT, pedal=1.0, commands=[demand])
        assert bs.regen_torque_nm[0] <= 400.0 + 1e-9
        assert bs.torque_nm[0] == pytest.approx(bs.hydraulic_torque_nm[0] + bs.regen_torque_nm[0])
        if k_blend is None and bs.torque_nm[0] >= 0.9 * 2000.0:
            k_blend = k
        if k_hyd is None and hyd_only.torque_nm[0] >= 0.9 * 2000.0:
            k_hyd = k
    assert k_blend is not None and k_hyd is not None and k_blend < k_hyd
    band_torque = p.modulator.demand_band_pa * bs.torque_gain_nm_per_pa[0]
    assert bs.torque_nm[0] == pytest.approx(2000.0, abs=band_torque + 1e-6)


def test_electric_motor_obeys_dash_eq17():
    mp = ElectricMotorParams()
    e = ElectricMotorBrake(params=mp, dt_s=DT)
    assert mp.time_constant_s == pytest.approx(0.0028 / 0.125)
    omega = 60.0
    v = e.voltage_for_brake_torque_v(brake_torque_nm=1000.0, wheel_speed_rad_s=omega)
    prev_t = e.motor_torque_nm
    for _k in range(2000):
        e.step(voltage_v=v, wheel_speed_rad_s=omega)
        t = e.motor_torque_nm
        # eq. (17): V = (L/Km) dT/dt + (R/Km) T + Kb w, midpoint residual over the step
        dTdt = (t - prev_t) / DT
        t_mid = 0.5 * (t + prev_t)
        resid = (
            mp.inductance_h / mp.torque_constant_nm_per_a * dTdt
            + mp.resistance_ohm / mp.torque_constant_nm_per_a * t_mid
            + mp.back_emf_v_s_per_rad * omega
            - v
        )
        assert abs(resid) < 1e-3 * abs(v) + 1e-6
        prev_t = t
    assert e.brake_torque_nm == pytest.approx(1000.0, rel=1e-6)
    # first-order response of the torque path: 63 % after L/R
    e2 = ElectricMotorBrake(params=mp, dt_s=DT)
    tau_steps = round(mp.time_constant_s / DT)
    for _ in range(tau_steps):
        e2.step_torque(torque_nm=1000.0, wheel_speed_rad_s=omega)
    assert e2.brake_torque_nm == pytest.approx(
        1000.0 * (1 - math.exp(-tau_steps * DT / mp.time_constant_s)), rel=1e-9
    )


def test_brake_system_accepts_all_command_forms_for_every_actuator():
    for act in ("hydraulic", "quantised", "electric_motor"):
        bs = BrakeSystem(BrakeParams(actuator=act), n_wheels=4, dt_s=DT)
        for _ in range(2000):
            bs.step(
                dt_s=DT,
                pedal=0.8,
                commands=[TorqueDemand(700.0), PressureDemand(40 * BAR), None, ValveMode.HOLD],
                wheel_speed_rad_s=[50.0] * 4,
            )
            assert all(t >= 0.0 for t in bs.torque_nm)
        g = bs.torque_gain_nm_per_pa
        pr = proportioned_pressure_pa(
            bs.params.pedal, master_pressure_pa=0.8 * bs.params.pedal.max_pressure_pa
        )
        if act == "quantised":
            assert bs.torque_nm[0] == 750.0
            assert bs.torque_nm[1] == 250.0 * round(g[1] * 40 * BAR / 250.0)
        else:
            assert bs.torque_nm[0] == pytest.approx(700.0, abs=15.0)
            assert bs.torque_nm[1] == pytest.approx(g[1] * 40 * BAR, abs=15.0)
            assert bs.torque_nm[2] == pytest.approx(g[2] * pr, rel=1e-3)
        for _ in range(2000):
            bs.step(dt_s=DT, pedal=0.8, commands=[DEC, DEC, DEC, DEC], wheel_speed_rad_s=[50.0] * 4)
        assert list(bs.torque_nm) == pytest.approx([0.0] * 4, abs=1e-6)


def test_quantised_brake_system_uses_dead_time():
    dt = 0.005
    bs = BrakeSystem(BrakeParams(actuator="quantised", dead_time_s=0.035), n_wheels=1, dt_s=dt)
    out = []
    for _ in range(10):
        bs.step(dt_s=dt, pedal=0.0, commands=[TorqueDemand(1400.0)])
        out.append(bs.torque_nm[0])
    assert out == [0.0] * 7 + [1500.0] * 3


# ------------------------------------------------------------------ system behaviour


def test_deterministic_and_reset():
    def run(bs):
        out = []
        for k in range(600):
            cmds = [
                ValveMode((k // 50) % 3 - 1),
                PressureDemand(30 * BAR),
                None,
                TorqueDemand(200.0 + k),
            ]
            bs.step(dt_s=DT, pedal=min(1.0, k / 300), commands=cmds)
            out.append(tuple(bs.pressure_pa) + tuple(bs.torque_nm))
        return out

    bs = BrakeSystem(dt_s=DT)
    a = run(bs)
    bs.reset()
    b = run(bs)
    c = run(BrakeSystem(dt_s=DT))
    assert a == b == c


def test_outputs_are_read_only_and_step_validates():
    bs = BrakeSystem(dt_s=DT)
    with pytest.raises(TypeError):
        bs.torque_nm[0] = 5.0  # type: ignore[index]
    with pytest.raises(ParameterError, match="dt_s"):
        bs.step(dt_s=0.001, pedal=0.0, commands=[None] * 4)
    with pytest.raises(ParameterError, match="4 entries"):
        bs.step(dt_s=DT, pedal=0.0, commands=[None] * 3)
    with pytest.raises(ParameterError, match="command"):
        bs.step(dt_s=DT, pedal=0.0, commands=[None, None, None, 3.0])  # type: ignore[list-item]
    with pytest.raises(ParameterError, match="n_wheels"):
        BrakeSystem(n_wheels=2, dt_s=DT)


def test_step_is_cheap():
    bs = BrakeSystem(BrakeParams(regen=RegenParams()), n_wheels=4, dt_s=DT)
    cmds = [PressureDemand(50 * BAR), TorqueDemand(800.0), INC, None]
    for _ in range(200):
        bs.step(dt_s=DT, pedal=1.0, commands=cmds)
    n = 5000
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            bs.step(dt_s=DT, pedal=1.0, commands=cmds)
        best = min(best, (time.perf_counter() - t0) / n)
    assert best < 30e-6  # measured ~3 us on the project machine; generous for slow CI


# ------------------------------------------------------------------ parameters and spec


@pytest.mark.parametrize(
    "factory,field",
    [
        (lambda: PedalParams(max_pressure_pa=-1.0), "max_pressure_pa"),
        (lambda: PedalParams(knee_slope=1.5), "knee_slope"),
        (lambda: PedalParams(knee_pressure_pa=200 * BAR), "knee_pressure_pa"),
        (
            lambda: AxleBrakeParams(piston_area_m2=0.0, pad_mu=0.4, effective_radius_m=0.1),
            "piston_area_m2",
        ),
        (
            lambda: AxleBrakeParams(
                piston_area_m2=1e-3, pad_mu=float("nan"), effective_radius_m=0.1
            ),
            "pad_mu",
        ),
        (lambda: ModulatorParams(increase_exponent=1.0), "increase_exponent"),
        (lambda: ModulatorParams(check_valve=1), "check_valve"),  # type: ignore[arg-type]
        (lambda: QuantiserParams(levels=1), "levels"),
        (lambda: RegenParams(axles="middle"), "axles"),
        (lambda: RegenParams(time_constant_s=0.0), "time_constant_s"),
        (lambda: ElectricMotorParams(inductance_h=-1.0), "inductance_h"),
        (lambda: BrakeParams(dead_time_s=0.2), "dead_time_s"),
        (lambda: BrakeParams(actuator="pneumatic"), "actuator"),
        (lambda: BrakeParams(actuator="quantised", regen=RegenParams()), "regen"),
        (lambda: HydraulicModulator(dt_s=0.0), "dt_s"),
        (lambda: HydraulicModulator(dt_s=DT, dead_time_s=0.5), "dead_time_s"),
        (lambda: PressureDemand(-1.0), "pressure_pa"),
        (lambda: TorqueDemand(float("inf")), "torque_nm"),
        (lambda: ValveCommand(2), "mode"),  # type: ignore[arg-type]
    ],
)
def test_bad_params_name_the_field(factory, field):
    with pytest.raises(ParameterError, match=field):
        factory()


def test_bad_param_message_gives_allowed_range():
    with pytest.raises(
        ParameterError,
        match=r"BrakeParams\.dead_time_s: must be a number in \[0, 0\.1\] s, got 0\.2",
    ):
        BrakeParams(dead_time_s=0.2)


def test_make_brakes_builds_params_with_edge_units():
    spec = {
        "actuator": "hydraulic",
        "dead_time_ms": 20,
        "pedal": {
            "max_pressure_bar": 120,
            "apply_rate_bar_per_s": 400,
            "knee_pressure_bar": 25,
            "knee_slope": 0.4,
        },
        "front": {"effective_radius_m": 0.13},
        "rear": {"piston_area_cm2": 10.0},
        "modulator": {"demand_band_bar": 1.0, "reservoir_pressure_pa": 0.0},
        "regen": {"max_torque_nm": 300.0, "dead_time_ms": 20, "axles": "all"},
    }
    p = make_brakes(spec, where="scenarios/x.toml")
    assert p.dead_time_s == pytest.approx(0.020)
    assert p.pedal.max_pressure_pa == pytest.approx(120 * BAR)
    assert p.pedal.apply_rate_pa_per_s == pytest.approx(400 * BAR)
    assert p.pedal.knee_pressure_pa == pytest.approx(25 * BAR)
    assert p.front.effective_radius_m == 0.13
    assert p.front.pad_mu == default_front_axle().pad_mu
    assert p.rear.piston_area_m2 == pytest.approx(10e-4)
    assert p.modulator.demand_band_pa == pytest.approx(1 * BAR)
    assert (
        p.regen is not None
        and p.regen.axles == "all"
        and p.regen.dead_time_s == pytest.approx(0.02)
    )
    assert make_brakes({}) == BrakeParams()
    assert make_brakes({"regen": False}).regen is None
    bs = BrakeSystem(p, n_wheels=4, dt_s=DT)
    assert bs.delay_steps == 40


@pytest.mark.parametrize(
    "spec,pattern",
    [
        ({"colour": "red"}, r"x\.toml: brakes\.colour: unknown key; allowed keys: .*actuator"),
        (
            {"pedal": {"max_presure_bar": 100}},
            r"brakes\.pedal\.max_presure_bar: unknown key; allowed keys: .*max_pressure_bar",
        ),
        (
            {"pedal": {"max_pressure_bar": 1000}},
            r"brakes\.pedal\.max_pressure_bar \(as max_pressure_pa\): must be a number in \[1e\+06, 3e\+07\] Pa",
        ),
        ({"actuator": "pneumatic"}, r"brakes\.actuator: .*hydraulic, quantised, electric_motor"),
        (
            {"dead_time_ms": 500},
            r"brakes\.dead_time_ms \(as dead_time_s\): must be a number in \[0, 0\.1\] s",
        ),
        ({"front": {"pad_mu": "high"}}, r"brakes\.front\.pad_mu: .*got 'high'"),
        (
            {"pedal": {"max_pressure_bar": 100, "max_pressure_pa": 1e7}},
            r"brakes\.pedal\.max_pressure_pa: .*twice",
        ),
        ({"pedal": 3}, r"brakes\.pedal: must be a table"),
        (
            {"quantiser": {"levels": 7.5}},
            r"^x\.toml: brakes\.quantiser\.levels: must be an integer in \[2, 1024\], got 7\.5$",
        ),
        (
            {"actuator": "electric_motor", "regen": {}},
            r"brakes\.regen: .*only allowed with actuator 'hydraulic'",
        ),
    ],
)
def test_make_brakes_rejects_bad_spec(spec, pattern):
    with pytest.raises(ParameterError, match=pattern):
        make_brakes(spec, where="x.toml")
