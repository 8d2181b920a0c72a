"""Sweeps: scenarios x controllers x parameter grids, run in parallel, written as a table.

A sweep is a list of *runs*; each run is (scenario name or file, controller name, overrides), where
overrides map dotted scenario fields to values, e.g. ``{"vehicle.initial_speed_kmh": 80,
"controller.params.pressure_bar": 30}``. ``grid(...)`` expands the cartesian product.

Back ends (one simulation per worker process: MuJoCo callbacks and virtual CAN channels are per
process):
* ``local`` (default): ``concurrent.futures.ProcessPoolExecutor`` with ``workers`` processes;
* ``dask``: a Dask distributed ``Client`` at ``scheduler`` (an address), or an embedded
  ``LocalCluster(n_workers=workers, threads_per_worker=1, processes=True)`` when no address is given.
Rows come back in the order of the runs whatever finishes first, so a parallel sweep's table is
identical to the serial one.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from abs_mj.errors import ScenarioError

METRIC_COLUMNS = (
    "stopping_distance_m",
    "stopping_time_s",
    "mfdd_mps2",
    "max_abs_yaw_rate_dps",
    "max_lateral_offset_m",
    "max_heading_deviation_deg",
    "max_steering_correction_deg",
    "sim_time_s",
    "wall_time_s",
)


@dataclass(frozen=True)
class Run:
    scenario: str
    controller: str | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)

    def label(self) -> str:
        parts = [self.scenario, self.controller or "-"]
        parts += [f"{k}={v}" for k, v in sorted(self.overrides.items())]
        return " ".join(parts)


def grid(
    *,
    scenarios: Sequence[str],
    controllers: Sequence[str | None] = (None,),
    params: Mapping[str, Sequence[Any]] | None = None,
) -> list[Run]:
    """Cartesian product of scenarios, controllers and every parameter's values."""
    params = dict(params or {})
    keys = sorted(params)
    out = []
    for sc, ctrl in itertools.product(scenarios, controllers):
        for values in itertools.product(*(params[k] for k in keys)):
            out.append(Run(scenario=sc, controller=ctrl, overrides=dict(zip(keys, values))))
    return out


def _apply_overrides(
    data: dict[str, Any], overrides: Mapping[str, Any], *, where: str
) -> dict[str, Any]:
    for dotted, value in overrides.items():
        keys = dotted.split(".")
        node = data
        for k in keys[:-1]:
            nxt = node.get(k)
            if nxt is None:
                nxt = node[k] = {}
            if not isinstance(nxt, dict):
                raise ScenarioError(f"{where}: override {dotted!r}: {k!r} is not a table")
            node = nxt
        node[keys[-1]] = value
    return data


def build_scenario(run: Run):
    """The validated Scenario of one sweep run."""
    from abs_mj import scenarios as registry
    from abs_mj.scenario import Scenario

    base = registry.load(run.scenario)
    data = base.to_mapping()
    data = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in data.items()}
    if run.controller is not None:
        data["controller"] = {"name": run.controller, "params": {}}
    data["controller"] = dict(data.get("controller", {}))
    data["controller"]["params"] = dict(data["controller"].get("params", {}))
    data = _apply_overrides(data, run.overrides, where=f"sweep run {run.label()!r}")
    return Scenario.from_mapping(data, source=f"{base.source} [{run.label()}]")


def run_one(run: Run, mcap_dir: str | None = None) -> dict[str, Any]:
    """Run one sweep entry in this process and return its table row (never raises)."""
    from abs_mj.sim import Simulation

    row: dict[str, Any] = {
        "scenario": run.scenario,
        "controller": run.controller or "",
        **{f"param:{k}": v for k, v in sorted(run.overrides.items())},
    }
    try:
        sc = build_scenario(run)
        row["controller"] = sc.config["controller"]["name"]
        observers = []
        if mcap_dir is not None:
            try:
                from abs_mj.log import McapLogger
            except ImportError:
                McapLogger = None  # type: ignore[assignment]
            if McapLogger is not None:
                safe = "".join(c if c.isalnum() or c in "-_=." else "_" for c in run.label())
                observers.append(McapLogger(Path(mcap_dir) / f"{safe}.mcap"))
        result = Simulation(sc, observers=observers).run()
        m = result.metrics
        for key in METRIC_COLUMNS:
            row[key] = m.get(key, float("nan"))
        locks = m.get("lock_time_above_15kmh_s", {})
        for w, value in locks.items():
            row[f"lock_{w}_s"] = value
        row["error"] = result.error or ""
    except Exception as exc:  # a bad run is a row with its error, not a dead sweep
        row["error"] = f"{type(exc).__name__}: {exc}"
    return row


def run_sweep(
    runs: Sequence[Run],
    *,
    workers: int = 1,
    backend: str = "local",
    scheduler: str | None = None,
    mcap_dir: str | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every entry; rows in the order of ``runs``."""
    if backend not in ("local", "dask"):
        raise ScenarioError(
            f"sweep backend: {backend!r} is not allowed; allowed: ['local', 'dask']"
        )
    if mcap_dir is not None:
        Path(mcap_dir).mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any] | None] = [None] * len(runs)
    done = 0

    def report(i: int, row: dict[str, Any]) -> None:
        nonlocal done
        rows[i] = row
        done += 1
        if progress is not None:
            progress(done, len(runs), row)

    if backend == "local" and workers <= 1:
        for i, r in enumerate(runs):
            report(i, run_one(r, mcap_dir))
    elif backend == "local":
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futs = {pool.submit(run_one, r, mcap_dir): i for i, r in enumerate(runs)}
            for fut in as_completed(futs):
                report(futs[fut], fut.result())
    else:
        try:
            from dask.distributed import Client, LocalCluster
            from dask.distributed import as_completed as dask_completed
        except ImportError:
            raise ScenarioError(
                "sweep backend 'dask' needs dask[distributed]: pip install 'abs-mj[dask]'"
            ) from None
        cluster = None
        if scheduler:
            try:
                client = Client(scheduler, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise ScenarioError(
                    f"--scheduler: no Dask scheduler answers at {scheduler!r} "
                    f"within 10 s ({type(exc).__name__}: {exc})"
                ) from None
        else:
            cluster = LocalCluster(
                n_workers=max(1, workers),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            client = Client(cluster)
        try:
            futs = client.map(run_one, list(runs), [mcap_dir] * len(runs), pure=False)
            index = {f.key: i for i, f in enumerate(futs)}
            for fut in dask_completed(futs):
                report(index[fut.key], fut.result())
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    return [r for r in rows if r is not None]


def write_table(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write rows as CSV (or JSON lines for a .jsonl path); columns are the union, in first-seen order."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".jsonl":
        with path.open("w") as fh:
            for r in rows:
                fh.write(
                    json.dumps(
                        {
                            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                            for k, v in r.items()
                        },
                        sort_keys=True,
                    )
                    + "\n"
                )
        return path
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return path


def read_table(path: str | Path) -> list[dict[str, Any]]:
    with Path(path).open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k, v in r.items():
            try:
                r[k] = float(v)
            except (TypeError, ValueError):
                pass
    return rows


def plot_table(
    rows: Sequence[Mapping[str, Any]],
    *,
    x: str,
    y: str = "stopping_distance_m",
    group: str = "controller",
    path: str | Path,
) -> Path:
    """A line per group of y against x (e.g. stopping distance vs a friction ratio per controller)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    groups: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        try:
            groups.setdefault(str(r[group]), []).append((float(r[x]), float(r[y])))
        except (KeyError, TypeError, ValueError):
            continue
    for name, pts in sorted(groups.items()):
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=name)
    ax.set_xlabel(x.removeprefix("param:"))
    ax.set_ylabel(y)
    ax.grid(True, alpha=0.3)
    ax.legend(title=group)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def text_progress(stream=sys.stderr) -> Callable[[int, int, dict[str, Any]], None]:
    """A one-line progress bar for terminals (no dependency)."""

    def show(done: int, total: int, row: dict[str, Any]) -> None:
        width = 30
        filled = int(width * done / max(total, 1))
        err = " ERROR" if row.get("error") else ""
        stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total}{err}   ")
        if done == total:
            stream.write("\n")
        stream.flush()

    return show


def parse_param(text: str) -> tuple[str, list[Any]]:
    """``vehicle.initial_speed_kmh=50,80,100`` -> ("vehicle.initial_speed_kmh", [50.0, 80.0, 100.0])."""
    if "=" not in text:
        raise ScenarioError(
            f"sweep --param {text!r}: expected FIELD=V1,V2,... (e.g. vehicle.initial_speed_kmh=50,100)"
        )
    key, values = text.split("=", 1)
    out: list[Any] = []
    for v in values.split(","):
        v = v.strip()
        try:
            out.append(int(v) if v.lstrip("-").isdigit() else float(v))
        except ValueError:
            out.append({"true": True, "false": False}.get(v.lower(), v))
    return key.strip(), out


def runs_from_args(
    *, scenarios: Iterable[str], controllers: Iterable[str], params: Iterable[str]
) -> list[Run]:
    grid_params = dict(parse_param(p) for p in params)
    ctrls: list[str | None] = list(controllers) or [None]
    return grid(scenarios=list(scenarios), controllers=ctrls, params=grid_params)
