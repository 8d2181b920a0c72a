"""The JSON text of log messages: ``dumps``, the templates of messages of a fixed shape, sim time
in MCAP nanoseconds, and the WheelMeasurement codec.

A template is the text ``dumps`` writes for a shape, with ``%r`` in place of each leaf
(:data:`_HOLE`) and ``%s`` in place of each raw leaf (:data:`_RAW`, filled with JSON text the
caller has written). For Python floats, ints and None, ``%r`` writes what json writes
(``float.__repr__``, ``int.__repr__``; None -> "None", replaced by "null" afterwards), so a filled
template is ``dumps``' text as long as no float is NaN or infinite; those show as "nan" / "inf"
(the template's own text holds neither), and such a message is encoded by ``dumps`` instead.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from abs_mj.interfaces import WheelMeasurement

__all__ = ["decode_measurement", "dumps", "encode_measurement"]


def ns(t_s: float) -> int:
    """Sim seconds -> integer nanoseconds (MCAP times); clamped at 0 (MCAP times are unsigned)."""
    return max(0, int(round(t_s * 1e9)))


def stamp(t_ns: int) -> dict[str, int]:
    """A Foxglove time of integer nanoseconds."""
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _clean(x: Any) -> Any:
    """Non-finite floats -> None (JSON null), numpy scalars -> Python, recursively."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, np.generic):
        return _clean(x.item())
    return x


_dumps = json.JSONEncoder(separators=(",", ":"), allow_nan=True).encode


def dumps(obj: Any) -> bytes:
    """Compact JSON; NaN and infinities become null (JSON has neither)."""
    s = _dumps(obj)
    if "NaN" in s or "Infinity" in s:
        s = json.dumps(_clean(obj), separators=(",", ":"), allow_nan=False)
    return s.encode()


_HOLE = "\x00"  # a leaf in a shape passed to _json_template, filled with %r
_RAW = "\x01"  # a leaf filled with %s: JSON text the caller has written
_HOLE_JSON = '"\\u0000"'  # ... as json writes them
_RAW_JSON = '"\\u0001"'
# exact types only: not bool, numpy scalars, enums
_LEAF_TYPES = frozenset((float, int, type(None)))


def _count(shape: Any, leaf: str) -> int:
    if isinstance(shape, dict):
        return sum(_count(v, leaf) for v in shape.values())
    if isinstance(shape, (list, tuple)):
        return sum(_count(v, leaf) for v in shape)
    return shape == leaf


def _count_holes(shape: Any) -> int:
    """Number of _HOLE leaves in a shape (nested dicts, lists, tuples and scalars)."""
    return _count(shape, _HOLE)


def _json_template(shape: Any) -> str | None:
    """%-format string of dumps(shape) with %r for each _HOLE leaf and %s for each _RAW leaf (in
    dumps' order), or None where the text could not be checked after filling (it already holds
    "nan", "inf" or "None", or a key that encodes like a hole)."""
    text = _dumps(shape)
    if (
        "nan" in text
        or "inf" in text
        or "None" in text
        or text.count(_HOLE_JSON) != _count_holes(shape)
        or text.count(_RAW_JSON) != _count(shape, _RAW)
    ):
        return None
    return text.replace("%", "%%").replace(_HOLE_JSON, "%r").replace(_RAW_JSON, "%s")


def _plain(v: Any) -> Any:
    # json writes a float subclass (numpy.float64) as float.__repr__ does: as the plain float
    return float.__float__(v) if isinstance(v, float) else v


def _fill(template: str, values: tuple) -> str | None:
    """The template (of _HOLE leaves only) filled with values (floats, ints, None), as dumps would
    write it; None if a value is of another type or not finite (write the message with dumps)."""
    if not _LEAF_TYPES.issuperset(map(type, values)):
        values = tuple([v if type(v) in _LEAF_TYPES else _plain(v) for v in values])
        if not _LEAF_TYPES.issuperset(map(type, values)):
            return None
    text = template % values
    if "nan" in text or "inf" in text:
        return None
    return text.replace("None", "null") if "None" in text else text


MEASUREMENT_FIELDS: tuple[tuple[str, bool], ...] = tuple(
    (f.name, "None" in str(f.type)) for f in dataclasses.fields(WheelMeasurement)
)
"""(name, optional) of each WheelMeasurement field, in declaration order."""


def encode_measurement(m: Any) -> dict[str, Any]:
    """A WheelMeasurement as a JSON-able mapping (NaN -> null, None -> null)."""
    return {name: getattr(m, name) for name, _ in MEASUREMENT_FIELDS if name != "wheel"}


def decode_measurement(d: Mapping[str, Any], wheel: str) -> WheelMeasurement:
    """Inverse of encode_measurement: null is None for optional fields and NaN for the others."""
    kw: dict[str, Any] = {"wheel": wheel}
    for name, optional in MEASUREMENT_FIELDS:
        if name == "wheel" or name not in d:
            continue
        v = d[name]
        kw[name] = (None if optional else math.nan) if v is None else v
    return WheelMeasurement(**kw)
