"""Reproductions of the seed papers' published results: ``abs-mj reproduce PAPER``.

Each paper module registers one function with ``@reproduction("li2020", title=...)`` that runs our
models and returns rows ``{"case": str, "quantity": str, "ours": float, "theirs": float | None,
"unit": str, "note": str}``, our figure beside the paper's. The functions never hard-code "ours".
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

Row = dict[str, Any]


@dataclass(frozen=True)
class Reproduction:
    key: str
    title: str
    fn: Callable[[], list[Row]]


REPRODUCTIONS: dict[str, Reproduction] = {}


def reproduction(
    key: str, *, title: str
) -> Callable[[Callable[[], list[Row]]], Callable[[], list[Row]]]:
    def deco(fn: Callable[[], list[Row]]) -> Callable[[], list[Row]]:
        if key in REPRODUCTIONS:
            raise ValueError(f"reproduction {key!r} registered twice")
        REPRODUCTIONS[key] = Reproduction(key, title, fn)
        return fn

    return deco


def load_all() -> dict[str, Reproduction]:
    """Import every paper module in this package (each registers itself)."""
    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")
    return REPRODUCTIONS


def format_rows(rows: list[Row]) -> str:
    out = [f"{'case':40s} {'quantity':28s} {'ours':>10s} {'theirs':>10s} {'diff':>8s}  unit  note"]
    for r in rows:
        theirs = r.get("theirs")
        diff = "" if theirs in (None, 0) else f"{(r['ours'] - theirs) / abs(theirs):+.1%}"
        t = "-" if theirs is None else f"{theirs:10.3f}"
        out.append(
            f"{r['case']:40s} {r['quantity']:28s} {r['ours']:10.3f} {t:>10s} {diff:>8s}  "
            f"{r.get('unit', '')}  {r.get('note', '')}"
        )
    return "\n".join(out)
