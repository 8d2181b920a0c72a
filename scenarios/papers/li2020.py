"""Li, Du, Li 2020, Table 3: braking distances of MSMES-AFSMC and COSR-AFSMC on Li's quarter car.

Runs the three Table 3 road cases (scenario files ``li2020_wet_cobble``, ``li2020_defined_road``,
``li2020_changing_road``: v0 = 30 m/s, m = 400 kg, J = 1 kg m^2, R = 0.3 m) with ``msmes_afsmc``
and ``cosr_afsmc`` (controllers/li2020.py), and puts our distances beside the paper's. Extra rows:
the improvement of MSMES over COSR, the classic ESA (``esa_afsmc``, no published distance),
locked wheels on the defined road, and where the MSMES ends up on the defined road (the curve's
optimum is 0.4; Li Fig. 14 shows the MSMES settling there).

Distances are from brake onset (t = 0, as in Li) to standstill (sim.stop_speed_mps = 0.05 m/s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from abs_mj import scenarios
from abs_mj.scenarios.papers import Row, reproduction
from abs_mj.sim import RunResult, Simulation

#: Li 2020 Table 3 [m] (and sec. 4 text, Fig. 16-18).
TABLE3: dict[str, dict[str, float]] = {
    "li2020_wet_cobble": {"msmes_afsmc": 124.4, "cosr_afsmc": 127.6},
    "li2020_defined_road": {"msmes_afsmc": 83.54, "cosr_afsmc": 96.22},
    "li2020_changing_road": {"msmes_afsmc": 115.6, "cosr_afsmc": 119.7},
}
#: Li 2020 Table 3 "Improvement" row [%].
IMPROVEMENT: dict[str, float] = {
    "li2020_wet_cobble": 2.5,
    "li2020_defined_road": 13.2,
    "li2020_changing_road": 3.4,
}
CASE_LABEL = {
    "li2020_wet_cobble": "cobble wet",
    "li2020_defined_road": "defined road (eq. 65)",
    "li2020_changing_road": "changing road (4 s wet cobble)",
}
DEFINED_ROAD_OPTIMUM = 0.4  # Li eq. (65) with lambda* = 0.4


@dataclass
class CaseRun:
    """One run: the result and what the controller logged at every control instant."""

    scenario: str
    controller: str
    result: RunResult
    t_s: np.ndarray
    internals: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def distance_m(self) -> float:
        return float(self.result.metrics["stopping_distance_m"])


def run_case(
    scenario: str, controller: str, params: dict[str, Any] | None = None, **sections: dict[str, Any]
) -> CaseRun:
    """Run a Li scenario with ``controller`` (the scenario's controller params are kept, e.g.
    ``decel_source``, and ``params`` override them; ``sections`` override scenario sections)."""
    sc = scenarios.load(scenario)
    p = dict(sc.config["controller"]["params"])
    p.update(params or {})
    if controller == "none":
        p = {}
    sc = sc.replace(controller={"name": controller, "params": p}, **sections)
    sim = Simulation(sc)
    times: list[float] = []
    logs: list[dict[str, float]] = []

    def listen(t_s: float, meas: Any, out: Any, due: list[bool]) -> None:
        if due[0]:
            times.append(t_s)
            logs.append(sim.control.internals())

    sim.control.step_listeners.append(listen)
    result = sim.run()
    if result.error:
        raise RuntimeError(f"{scenario} with {controller}: {result.error}")
    keys = logs[0].keys() if logs else ()
    internals = {k.split(".", 1)[-1]: np.array([row.get(k, np.nan) for row in logs]) for k in keys}
    return CaseRun(
        scenario=scenario,
        controller=controller,
        result=result,
        t_s=np.array(times),
        internals=internals,
    )


def run_all() -> dict[tuple[str, str], CaseRun]:
    """The Table 3 runs plus the extras used by the rows (and by tests/test_li2020.py)."""
    runs: dict[tuple[str, str], CaseRun] = {}
    for case in TABLE3:
        for ctrl in ("msmes_afsmc", "cosr_afsmc"):
            runs[(case, ctrl)] = run_case(case, ctrl)
    runs[("li2020_defined_road", "esa_afsmc")] = run_case("li2020_defined_road", "esa_afsmc")
    runs[("li2020_defined_road", "none")] = run_case("li2020_defined_road", "none")
    return runs


def settled_slip(run: CaseRun) -> tuple[float, float]:
    """(final reference slip, mean measured slip over the controlled part after 2 s) of a run."""
    ref = float(run.internals["slip_ref"][-1])
    sig = run.result.signals
    m = (sig["t_s"] > 2.0) & (sig["speed_mps"] > 3.0)
    return ref, float(np.mean(sig["slip_x"][m, 0]))


def rows_from(runs: dict[tuple[str, str], CaseRun]) -> list[Row]:
    rows: list[Row] = []
    for case, theirs in TABLE3.items():
        label = CASE_LABEL[case]
        d = {c: runs[(case, c)].distance_m for c in theirs}
        for ctrl, value in theirs.items():
            rows.append(
                {
                    "case": label,
                    "quantity": f"braking distance {ctrl.split('_')[0].upper()}-AFSMC",
                    "ours": d[ctrl],
                    "theirs": value,
                    "unit": "m",
                    "note": "Table 3",
                }
            )
        imp = 100.0 * (d["cosr_afsmc"] - d["msmes_afsmc"]) / d["cosr_afsmc"]
        rows.append(
            {
                "case": label,
                "quantity": "improvement MSMES vs COSR",
                "ours": imp,
                "theirs": IMPROVEMENT[case],
                "unit": "%",
                "note": "Table 3",
            }
        )
    esa = runs[("li2020_defined_road", "esa_afsmc")]
    rows.append(
        {
            "case": CASE_LABEL["li2020_defined_road"],
            "quantity": "braking distance ESA-AFSMC",
            "ours": esa.distance_m,
            "theirs": None,
            "unit": "m",
            "note": "Fig. 14 seeker, no distance given",
        }
    )
    locked = runs[("li2020_defined_road", "none")]
    rows.append(
        {
            "case": CASE_LABEL["li2020_defined_road"],
            "quantity": "braking distance, no ABS",
            "ours": locked.distance_m,
            "theirs": None,
            "unit": "m",
            "note": "full pedal, wheel locks",
        }
    )
    ref, slip = settled_slip(runs[("li2020_defined_road", "msmes_afsmc")])
    rows.append(
        {
            "case": CASE_LABEL["li2020_defined_road"],
            "quantity": "MSMES final slip reference",
            "ours": ref,
            "theirs": DEFINED_ROAD_OPTIMUM,
            "unit": "-",
            "note": "Fig. 14: settles at 0.4",
        }
    )
    rows.append(
        {
            "case": CASE_LABEL["li2020_defined_road"],
            "quantity": "MSMES mean slip after 2 s",
            "ours": slip,
            "theirs": DEFINED_ROAD_OPTIMUM,
            "unit": "-",
            "note": "curve optimum 0.4",
        }
    )
    return rows


@reproduction(
    "li2020",
    title="Li, Du, Li 2020 Table 3: braking distances of MSMES-AFSMC vs COSR-AFSMC, "
    "quarter car from 30 m/s",
)
def li2020() -> list[Row]:
    return rows_from(run_all())
