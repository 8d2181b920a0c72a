"""Sweeps: the grid, the table, and the same rows from serial, process-pool and Dask runs."""

from __future__ import annotations

import math

import pytest

from abs_mj import sweep
from abs_mj.errors import ScenarioError

RUNS = sweep.grid(
    scenarios=["quarter_li_defined_road"],
    controllers=["none", "fixed_pressure"],
    params={"vehicle.initial_speed_kmh": [40.0, 60.0]},
)


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


def test_grid_is_the_cartesian_product():
    assert len(RUNS) == 4
    assert {(r.controller, r.overrides["vehicle.initial_speed_kmh"]) for r in RUNS} == {
        ("none", 40.0),
        ("none", 60.0),
        ("fixed_pressure", 40.0),
        ("fixed_pressure", 60.0),
    }


def test_serial_and_parallel_sweeps_give_identical_rows(tmp_path):
    serial = sweep.run_sweep(RUNS, workers=1)
    pool = sweep.run_sweep(RUNS, workers=2)
    assert _strip(serial) == _strip(pool)
    assert all(r["error"] == "" for r in serial)
    # faster from 40 than from 60 km/h, and a physics-bounded distance (Li's road: mu_locked 0.41)
    d = {
        (r["controller"], r["param:vehicle.initial_speed_kmh"]): r["stopping_distance_m"]
        for r in serial
    }
    assert d[("none", 40.0)] < d[("none", 60.0)]
    assert d[("none", 60.0)] == pytest.approx((60 / 3.6) ** 2 / (2 * 9.81 * 0.4138), rel=0.05)
    out = sweep.write_table(serial, tmp_path / "sweep.csv")
    back = sweep.read_table(out)
    assert [r["stopping_distance_m"] for r in back] == pytest.approx(
        [r["stopping_distance_m"] for r in serial]
    )
    png = sweep.plot_table(back, x="param:vehicle.initial_speed_kmh", path=tmp_path / "sweep.png")
    assert png.stat().st_size > 1000


def test_dask_local_cluster_gives_the_serial_rows():
    pytest.importorskip("dask.distributed")
    runs = RUNS[:2]
    serial = sweep.run_sweep(runs, workers=1)
    dask_rows = sweep.run_sweep(runs, workers=2, backend="dask")
    assert _strip(serial) == _strip(dask_rows)


def test_a_bad_run_is_a_row_with_its_error_not_a_dead_sweep():
    rows = sweep.run_sweep(
        [sweep.Run("quarter_li_defined_road", overrides={"vehicle.initial_speed_kmh": -5})]
    )
    assert "vehicle" in rows[0]["error"] and "initial_speed_kmh" in rows[0]["error"]
    assert math.isnan(rows[0].get("stopping_distance_m", float("nan")))


def test_parse_param_and_backend_errors():
    assert sweep.parse_param("vehicle.initial_speed_kmh=50,100") == (
        "vehicle.initial_speed_kmh",
        [50, 100],
    )
    with pytest.raises(ScenarioError, match="FIELD=V1"):
        sweep.parse_param("nonsense")
    with pytest.raises(ScenarioError, match="allowed"):
        sweep.run_sweep(RUNS[:1], backend="slurm")
