"""The MJCF models: names, the car's dimensions as documented, and steering against kinematics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from abs_mj.plant import MODEL_FILES, model_path
from tests.conftest import run_scenario


@pytest.mark.parametrize("name", sorted(MODEL_FILES))
def test_every_element_is_named(name):
    m = mujoco.MjModel.from_xml_path(str(model_path(name)))
    kinds = [
        (mujoco.mjtObj.mjOBJ_BODY, m.nbody, 1),
        (mujoco.mjtObj.mjOBJ_JOINT, m.njnt, 0),
        (mujoco.mjtObj.mjOBJ_SITE, m.nsite, 0),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu, 0),
        (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom, 0),
    ]
    for obj, count, first in kinds:
        for i in range(first, count):
            assert mujoco.mj_id2name(m, obj, i), f"{name}: unnamed {obj.name} {i}"
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT, "MuJoCo contact must be off"


def test_car_dimensions_are_those_documented():
    m = mujoco.MjModel.from_xml_path(str(model_path("car")))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert sum(m.body_mass) == pytest.approx(1500.0)
    pos = {
        k: d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{k}")]
        for k in ("fl", "fr", "rl", "rr")
    }
    assert pos["fl"][0] - pos["rl"][0] == pytest.approx(2.70)  # wheelbase
    assert pos["fl"][1] - pos["fr"][1] == pytest.approx(1.55)  # track
    chassis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chassis")
    cg = d.subtree_com[chassis]
    assert cg[0] == pytest.approx(0.0, abs=1e-3)  # a = 1.134 m behind the front axle
    assert cg[2] == pytest.approx(0.55, abs=0.01)  # CG height (design pose)
    for k in ("fl", "fr", "rl", "rr"):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"spin_{k}")
        b = m.jnt_bodyid[j]
        assert m.body_inertia[b][1] == pytest.approx(1.0)  # wheel + rotor spin inertia


def test_steering_follows_kinematics_at_low_speed():
    """At 15 km/h a fixed road-wheel angle delta gives yaw rate v delta / L (Ackermann, no slip)."""
    delta_deg = 3.0
    ratio = 16.0
    r = run_scenario(
        vehicle={"initial_speed_kmh": 15.0},
        driver={"pedal": 0.0, "brake_onset_s": 0.0, "steering_wheel_angle_deg": delta_deg * ratio},
        sim={"max_time_s": 4.0},
    )
    s = r.signals
    late = s["t_s"] > 3.0
    yaw_rate = float(np.mean(s["yaw_rate_radps"][late]))
    v = float(np.mean(s["speed_mps"][late]))
    expected = v * math.radians(delta_deg) / 2.70
    print(
        f"yaw rate {math.degrees(yaw_rate):.3f} deg/s, kinematic {math.degrees(expected):.3f} deg/s"
    )
    assert yaw_rate == pytest.approx(expected, rel=0.05)


def test_quarter_car_mass_and_inertia_overrides():
    from abs_mj import scenarios
    from abs_mj.errors import ScenarioError
    from abs_mj.sim import Simulation

    sc = scenarios.load("quarter_li_defined_road").replace(
        vehicle={"quarter_mass_kg": 350.0, "wheel_inertia_kgm2": 0.65}
    )
    sim = Simulation(sc)
    assert sum(sim.model.body_mass) == pytest.approx(350.0)
    wheel = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "wheel_fl")
    assert sim.model.body_inertia[wheel][1] == pytest.approx(0.65)
    r = sim.run()
    assert sum(r.static_loads_n) == pytest.approx(350.0 * 9.81, rel=0.005)
    with pytest.raises(ScenarioError, match="quarter_rigid only|apply to model 'quarter_rigid'"):
        Simulation(scenarios.load("split_mu_100").replace(vehicle={"quarter_mass_kg": 300.0}))
