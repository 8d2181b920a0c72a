"""The full-car controller x scenario table: every registered controller on all four
wheels of the full car, on straight-line, mu-jump and split-mu stops.

``abs-mj matrix`` prints it (Markdown); ``--out`` also writes the rows as CSV. Runs go through
``abs_mj.sweep`` (parallel, rows in a fixed order, identical to a serial run).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

SCENARIOS = (
    "stop_100_dry_asphalt_abs",
    "stop_100_wet_asphalt_abs",
    "stop_100_snow_abs",
    "mu_jump_high_to_low",
    "mu_jump_low_to_high",
    "split_mu_100_abs",
)
HOMOGENEOUS = ("stop_100_dry_asphalt_abs", "stop_100_wet_asphalt_abs", "stop_100_snow_abs")


def controllers_for_matrix() -> list[str]:
    from abs_mj import controllers

    # yi_ideal_peak_slip and oracle need plant truth (reference bounds), kept as bounds
    return sorted(controllers.REGISTRY)


def run_matrix(
    *,
    workers: int = 2,
    scenarios: Sequence[str] = SCENARIOS,
    controllers: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
    from abs_mj import sweep

    ctrls = list(controllers) if controllers else controllers_for_matrix()
    runs = sweep.grid(scenarios=list(scenarios), controllers=ctrls)
    return sweep.run_sweep(runs, workers=workers, progress=sweep.text_progress())


def _lock(row: dict[str, Any]) -> float:
    vals = [v for k, v in row.items() if k.startswith("lock_") and k.endswith("_s")]
    return max(vals) if vals else math.nan


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    """One line per controller; per scenario: stopping distance [m] / longest total lock above
    15 km/h of any wheel [s] / max |yaw rate| [deg/s]."""
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    ctrls = list(dict.fromkeys(r["controller"] for r in rows))
    by = {(r["scenario"], r["controller"]): r for r in rows}
    head = (
        "| controller | "
        + " | ".join(s.replace("stop_100_", "").replace("_abs", "") for s in scen)
        + " |"
    )
    out = [head, "|---|" + "---|" * len(scen)]
    for c in ctrls:
        cells = []
        for s in scen:
            r = by.get((s, c))
            if r is None:
                cells.append("-")
            elif r.get("error"):
                cells.append("error")
            else:
                d = r.get("stopping_distance_m", math.nan)
                dist = "no stop" if not (isinstance(d, float) and math.isfinite(d)) else f"{d:.1f}"
                cells.append(
                    f"{dist} / {_lock(r):.2f} / {r.get('max_abs_yaw_rate_dps', math.nan):.1f}"
                )
        out.append(f"| `{c}` | " + " | ".join(cells) + " |")
    return "\n".join(out)


NO_ABS = ("none", "fixed_pressure")
"""Baselines without anti-lock control: they lock by design (the locked-wheel reference)."""


def locked_on_homogeneous(rows: Sequence[dict[str, Any]], *, limit_s: float = 0.0) -> list[str]:
    """ABS controllers (not the NO_ABS baselines) that lock a wheel above 15 km/h (total time >
    limit) on a homogeneous surface, or whose run there failed or did not stop (the matrix's pass criterion)."""
    bad = set()
    for r in rows:
        if r["scenario"] not in HOMOGENEOUS or r["controller"] in NO_ABS:
            continue
        d = r.get("stopping_distance_m", math.nan)
        if r.get("error") or not (isinstance(d, float) and math.isfinite(d)) or _lock(r) > limit_s:
            bad.add(r["controller"])
    return sorted(bad)
