"""The run recorder derives wheel_slip and mu_used once at the end of a run; what observers read
row by row during the run (Recorder.row) is the same, bit for bit."""

from __future__ import annotations

import numpy as np

from abs_mj import scenarios
from abs_mj.sim import Simulation


class RowTap:
    def start(self, sim):
        self.rows = []

    def sample(self, sim, recorder, i):
        self.rows.append({k: recorder.row(k, i).copy() for k in ("wheel_slip", "mu_used", "fx_n")})

    def event(self, sim, t_s, name, detail):
        pass

    def finish(self, sim, result):
        pass


def test_rows_read_during_the_run_equal_the_finished_columns():
    sc = scenarios.load("split_mu_100_abs").replace(sim={"max_time_s": 1.5})
    tap = RowTap()
    r = Simulation(sc, observers=[tap]).run()
    assert len(tap.rows) == len(r.signals["t_s"])
    for key in ("wheel_slip", "mu_used", "fx_n"):
        during = np.array([row[key] for row in tap.rows])
        assert np.array_equal(during, r.signals[key]), key
    # and they are the definitions: slip from the wheel speeds, friction used from the forces
    s = r.signals
    v = s["wheel_speed_mps"]
    ok = v > 0.5
    assert np.allclose(
        s["wheel_slip"][ok],
        1.0 - (s["omega_radps"] * s["radius_m"])[ok] / v[ok],
        rtol=0,
        atol=1e-15,
    )
    assert np.all(s["wheel_slip"][~ok] == 0.0)
    loaded = s["fz_n"] > 0
    assert np.allclose(
        s["mu_used"][loaded], np.hypot(s["fx_n"], s["fy_n"])[loaded] / s["fz_n"][loaded], rtol=1e-15
    )
    assert 0.5 < s["mu_used"].max() < 1.3  # dry side of split mu, peak 1.17


class TwinRecorder:
    """Records every log instant a second time through the recorder's plain per-array path."""

    def start(self, sim):
        from abs_mj.sim import _Recorder

        self.twin = _Recorder(
            n_wheels=len(sim.wheels), capacity=100_000
        )  # no plant: per-array copies

    def sample(self, sim, recorder, i):
        self.block_path = recorder._block is not None
        self.twin.record(sim, float(sim.data.time))

    def event(self, sim, t_s, name, detail):
        pass

    def finish(self, sim, result):
        self.signals = self.twin.finish()


def test_block_copy_of_the_native_plant_equals_the_per_array_copies():
    """The recorder copies NativePlant's per-wheel block in one go; the plain path copies each
    attribute. Same rows, bit for bit (the fast path checked against the plain one)."""
    sc = scenarios.load("split_mu_100_abs").replace(sim={"max_time_s": 1.0})
    twin = TwinRecorder()
    sim = Simulation(sc, observers=[twin])
    from abs_mj.native_plant import is_native

    r = sim.run()
    if not is_native(sim.plant):
        import pytest

        pytest.skip("native plant not built: only the plain path runs")
    assert twin.block_path
    for key, col in r.signals.items():
        assert np.array_equal(col, twin.signals[key], equal_nan=True), key
