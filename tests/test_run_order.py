"""A run's result depends on its scenario and seed only, not on what ran before it in the process
(the settled-pose cache is keyed by everything that shapes the pose)."""

from __future__ import annotations

import numpy as np

from abs_mj import scenarios
from abs_mj import sim as sim_mod
from abs_mj.sim import Simulation


def _run(name: str):
    sc = scenarios.load(name).replace(sim={"max_time_s": 1.0})
    return Simulation(sc).run()


def test_result_does_not_depend_on_the_previous_run():
    sim_mod._settle_cache.clear()
    alone = _run("stop_100_snow_abs")
    sim_mod._settle_cache.clear()
    _run("stop_100_dry_asphalt_abs")  # settles the same car on another surface first
    after = _run("stop_100_snow_abs")

    def comparable(metrics):
        return repr({k: v for k, v in metrics.items() if k != "wall_time_s"})  # repr: nan == nan

    assert comparable(alone.metrics) == comparable(after.metrics)
    for key, col in alone.signals.items():
        assert np.array_equal(col, after.signals[key], equal_nan=True), key
