"""pytest fixtures for users' own regression suites (registered as a pytest plugin by abs-mj).

In a team's test file, with abs-mj installed::

    def test_our_abs_on_split_mu(abs_run):
        r = abs_run("split_mu_100_abs", controller="our_abs")
        assert r.metrics["stopping_distance_m"] < 62.0
        assert max(r.metrics["lock_time_above_15kmh_s"].values()) < 0.1

Fixtures:
* ``abs_scenario(name_or_path, **sections)``: a validated Scenario, sections overriding fields
  (``vehicle={"initial_speed_kmh": 80}``);
* ``abs_run(name_or_path, *, controller=None, params=None, **sections)``: runs it and returns the
  RunResult (fails the test with the run's error if the run failed);
* ``abs_car``: the loaded full-car MuJoCo model (``mujoco.MjModel``) for model-level checks.
"""

from __future__ import annotations

from typing import Any

import pytest


def _scenario(name_or_path: Any, **sections: Any):
    from abs_mj import scenarios

    sc = scenarios.load(name_or_path)
    return sc.replace(**sections) if sections else sc


@pytest.fixture
def abs_scenario():
    return _scenario


@pytest.fixture
def abs_run():
    from abs_mj.sim import Simulation

    def run(
        name_or_path: Any,
        *,
        controller: str | None = None,
        params: dict[str, Any] | None = None,
        **sections: Any,
    ):
        if controller is not None:
            sections["controller"] = {"name": controller, "params": dict(params or {})}
        result = Simulation(_scenario(name_or_path, **sections)).run()
        if result.error:
            pytest.fail(f"run of {name_or_path!r} failed: {result.error}")
        return result

    return run


@pytest.fixture
def abs_car():
    import mujoco

    from abs_mj.plant import model_path

    return mujoco.MjModel.from_xml_path(str(model_path("car")))
