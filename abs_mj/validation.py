"""The one set of parameter checks: each returns the value or raises ParameterError naming
``owner.name``, the allowed values and what it got."""

from __future__ import annotations

import math
from typing import Any

from abs_mj.errors import ParameterError


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters: a message quotes what it got, not a file."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 15]}... ({len(text)} chars)"


def param_error(owner: str, name: str, message: str) -> ParameterError:
    """A ParameterError for ``owner.name`` that also carries the bare field and reason, so a caller
    that knows the file and section (a scenario's ``[brakes]``) can name them instead."""
    err = ParameterError(f"{owner}.{name}: {message}")
    err.field = name  # type: ignore[attr-defined]
    err.reason = message  # type: ignore[attr-defined]
    return err


def check_range(
    owner: str,
    name: str,
    value: Any,
    lo: float,
    hi: float,
    unit: str = "",
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """``value`` as a float in [lo, hi] (open ends with ``lo_open`` / ``hi_open``)."""
    lb = "(" if lo_open else "["
    rb = ")" if hi_open else "]"
    allowed = f"must be a number in {lb}{lo:g}, {hi:g}{rb}{' ' + unit if unit else ''}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise param_error(owner, name, f"{allowed}, got {shown(value)}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        raise param_error(owner, name, f"{allowed}, got {shown(value)}")
    return v


def check_int(owner: str, name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as an int in [lo, hi] (a bool is not an int here)."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise param_error(owner, name, f"must be an integer in [{lo}, {hi}], got {shown(value)}")
    return value


def check_bool(owner: str, name: str, value: Any) -> bool:
    """``value``, which must be True or False."""
    if not isinstance(value, bool):
        raise param_error(owner, name, f"must be true or false, got {shown(value)}")
    return value


def check_choice(owner: str, name: str, value: Any, allowed: tuple[str, ...]) -> str:
    """``value``, which must be one of ``allowed``."""
    if value not in allowed:
        raise param_error(owner, name, f"must be one of {list(allowed)}, got {shown(value)}")
    return value
