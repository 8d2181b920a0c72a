"""Regression baselines: stored metrics of a scenario x controller matrix and their comparison.

The baseline file (``tests/baselines/regression.json``, small and reviewable) holds, per case, the
metrics below and the tolerances they are checked with. It is rewritten only by an explicit
command: ``abs-mj baseline --update`` (or ``python -m abs_mj.regression --update``); the diff of the
file is the review of a physics or controller change.

Cases are tiered: ``quick`` cases run in the default test run; ``full`` cases (the long matrix) run
with ``pytest -m slow``.

A metric that a perturbation far below any physical meaning changes beyond its tolerance is
chaotic (a wheel hovering at the lock threshold, say): ``--update`` measures every case twice,
the second time with the initial speed raised by ``PERTURBATION_KMH``, and marks such metrics
``chaotic`` in the file; the check reports them but does not compare them.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

BASELINE_FILE = Path(__file__).resolve().parent.parent / "tests" / "baselines" / "regression.json"

TOLERANCES: dict[str, dict[str, float]] = {
    # metric: relative and absolute tolerance; a value passes if within either
    "stopping_distance_m": {"rel": 0.01, "abs": 0.05},
    "stopping_time_s": {"rel": 0.01, "abs": 0.01},
    "max_lock_time_s": {"rel": 0.0, "abs": 0.05},
    "max_abs_yaw_rate_dps": {"rel": 0.05, "abs": 0.5},
    "max_heading_deviation_deg": {"rel": 0.05, "abs": 0.5},
    "max_lateral_offset_m": {"rel": 0.05, "abs": 0.05},
}


@dataclass(frozen=True)
class Case:
    scenario: str
    controller: str
    tier: str = "quick"

    @property
    def key(self) -> str:
        return f"{self.scenario}/{self.controller}"


def default_cases() -> list[Case]:
    """The matrix. quick: a handful that covers the plant, the rule-based ABS and a paper
    controller; full: the full-car library x {rule_based, pi_slip, oracle}, straight stops x
    {none, rule_based, pi_slip, oracle}, and every paper scenario with its own controller."""
    from abs_mj import scenarios

    names = set(scenarios.names())
    quick = [
        ("split_mu_100_abs", "rule_based"),
        ("stop_100_dry_asphalt_abs", "rule_based"),
        ("stop_100_dry_asphalt_no_abs", "none"),
        ("quarter_li_defined_road", "none"),
        ("li2020_defined_road", "msmes_afsmc"),
        ("quarter_mauer_rough_ice", "fixed_pressure"),
    ]
    cases = [Case(sc, c, "quick") for sc, c in quick if sc in names]
    seen = {c.key for c in cases}

    def add(sc: str, c: str) -> None:
        case = Case(sc, c, "full")
        if sc in names and case.key not in seen:
            seen.add(case.key)
            cases.append(case)

    for sc in scenarios.names("abs"):
        if sc.startswith("stop_100_") and not any(
            s in sc for s in ("dry_asphalt", "wet_asphalt", "snow", "dry_cobblestone")
        ):
            continue
        for c in ("rule_based", "pi_slip", "oracle"):
            add(sc, c)
    for surface in ("dry_asphalt", "wet_asphalt", "snow", "dry_cobblestone"):
        add(f"stop_100_{surface}_no_abs", "none")
    for paper in ("li2020", "mauer1995", "dash2012", "yi2002"):
        for sc in scenarios.names(paper):
            add(sc, scenarios.load(sc).config["controller"]["name"])
    return cases


PERTURBATION_KMH = 1e-9
"""Raise of the initial speed [km/h] of the chaos screen: a nanometre per second."""


def measure(case: Case, *, perturbed: bool = False) -> dict[str, float]:
    """Run one case and return the regression metrics (``perturbed``: with the initial speed
    raised by PERTURBATION_KMH)."""
    from abs_mj import scenarios
    from abs_mj.sim import Simulation

    sc = scenarios.load(case.scenario).replace(controller={"name": case.controller, "params": {}})
    if perturbed:
        v0 = sc.config["vehicle"]["initial_speed_kmh"]
        sc = sc.replace(vehicle={"initial_speed_kmh": v0 + PERTURBATION_KMH})
    r = Simulation(sc).run()
    if r.error:
        raise RuntimeError(f"{case.key}: run failed: {r.error}")
    m = r.metrics
    return {
        "stopping_distance_m": m["stopping_distance_m"],
        "stopping_time_s": m["stopping_time_s"],
        "max_lock_time_s": max(m["lock_time_above_15kmh_s"].values()),
        "max_abs_yaw_rate_dps": m["max_abs_yaw_rate_dps"],
        "max_heading_deviation_deg": m["max_heading_deviation_deg"],
        "max_lateral_offset_m": m["max_lateral_offset_m"],
    }


def load_baselines(path: Path = BASELINE_FILE) -> dict[str, Any]:
    if not path.exists():
        return {"tolerances": TOLERANCES, "cases": {}}
    return json.loads(path.read_text())


def _outside(a: Any, b: Any, tol: dict[str, float]) -> str | None:
    """Why b is not a within tolerance (None: it is). JSON stores a NaN (the stopping distance
    of a run that did not stop) as null."""
    a = math.nan if a is None else float(a)
    b = math.nan if b is None else float(b)
    if not (math.isfinite(a) and math.isfinite(b)):
        same = (math.isnan(a) and math.isnan(b)) or a == b
        return None if same else f"old {a}, new {b} (one is not finite)"
    allowed = max(tol["abs"], tol["rel"] * abs(a))
    if abs(b - a) > allowed:
        return (
            f"old {a:.4f}, new {b:.4f}, tolerance +-{allowed:.4f} "
            f"(rel {tol['rel']}, abs {tol['abs']})"
        )
    return None


def compare(
    key: str,
    old: dict[str, Any],
    new: dict[str, float],
    tolerances: dict[str, dict[str, float]] = TOLERANCES,
) -> list[str]:
    """Messages for every metric outside its tolerance (empty: the case passes); the metrics the
    baseline marks ``chaotic`` are not compared."""
    problems = []
    chaotic = set(old.get("chaotic", ()))
    for metric, tol in tolerances.items():
        if metric not in old or metric in chaotic:
            continue
        why = _outside(old[metric], new[metric], tol)
        if why is not None:
            problems.append(f"{key}: {metric}: {why}")
    return problems


def chaotic_metrics(
    nominal: dict[str, float],
    perturbed: dict[str, float],
    tolerances: dict[str, dict[str, float]] = TOLERANCES,
) -> list[str]:
    """The metrics that the chaos screen's perturbation moves beyond their tolerance."""
    return sorted(m for m, tol in tolerances.items() if _outside(nominal[m], perturbed[m], tol))


VERSIONED = ("mujoco", "numpy", "scipy", "python-can", "cantools", "mcap")
"""Packages whose version can move a baseline (the solver, the maths, the frames)."""


def versions() -> dict[str, str]:
    """The Python and package versions of this environment, as the baseline file records them."""
    import platform
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def version_differences(recorded: dict[str, str], current: dict[str, str]) -> list[str]:
    """'name: recorded -> current' for every recorded version that differs here."""
    return [
        f"{k}: {v} -> {current.get(k, 'not installed')}"
        for k, v in sorted(recorded.items())
        if current.get(k) != v
    ]


def update(cases: Iterable[Case], path: Path = BASELINE_FILE) -> dict[str, Any]:
    """Re-measure the cases and rewrite the baseline file (the explicit update command)."""
    data = load_baselines(path)
    data["tolerances"] = TOLERANCES
    data["versions"] = versions()
    for case in cases:
        vals = measure(case)
        entry: dict[str, Any] = {
            "tier": case.tier,
            **{k: (round(v, 6) if math.isfinite(v) else None) for k, v in vals.items()},
        }
        chaotic = chaotic_metrics(vals, measure(case, perturbed=True))
        if chaotic:
            entry["chaotic"] = chaotic
        data["cases"][case.key] = entry
    data["cases"] = dict(sorted(data["cases"].items()))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return data


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="abs-mj baseline", description="Regression baselines")
    ap.add_argument(
        "--update",
        action="store_true",
        help="re-measure and rewrite tests/baselines/regression.json",
    )
    ap.add_argument("--tier", choices=("quick", "full", "all"), default="all")
    args = ap.parse_args(argv)
    cases = [c for c in default_cases() if args.tier == "all" or c.tier == args.tier]
    if args.update:
        update(cases)
        print(f"updated {len(cases)} cases in {BASELINE_FILE}")
        return 0
    data = load_baselines()
    differ = version_differences(data.get("versions", {}), versions())
    if differ:
        print(
            f"note: measured with other versions than the baselines ({'; '.join(differ)}); "
            f"the pinned set is in constraints.txt"
        )
    changed: list[str] = []
    missing: list[str] = []
    chaotic: list[str] = []
    for c in cases:
        old = data["cases"].get(c.key)
        if old is None:
            print(f"{c.key}: no baseline (run with --update)")
            missing.append(c.key)
            continue
        problems = compare(c.key, old, measure(c), data.get("tolerances", TOLERANCES))
        skipped = old.get("chaotic", [])
        note = f" (not compared, chaotic: {', '.join(skipped)})" if skipped else ""
        chaotic += [f"{c.key}: {m}" for m in skipped]
        print(f"{c.key}: {'ok' if not problems else 'CHANGED'}{note}")
        for p in problems:
            print("   ", p)
        if problems:
            changed.append(c.key)
    ok = len(cases) - len(changed) - len(missing)
    print(
        f"\nbaseline: {ok} ok, {len(changed)} changed, {len(missing)} without a baseline, "
        f"{len(chaotic)} chaotic metric(s) not compared"
        + (f" (changed: {', '.join(changed)})" if changed else "")
    )
    return 1 if changed or missing else 0


if __name__ == "__main__":
    raise SystemExit(main())
