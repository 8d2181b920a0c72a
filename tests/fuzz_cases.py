"""Seeded input generators and runners for the fail-safe fuzz (no traceback for any input).

Three kinds of input, each generated deterministically from a seed (``numpy.random.default_rng``):

* scenario files: the registered scenarios' mappings and the TOML files of scenarios/files,
  mutated (invalid UTF-8, deep nesting, huge integers, non-finite floats, non-table sections,
  unknown keys, wrong types, range edges, odd paths, [can] settings, absurd physics ...), run
  through ``abs-mj run FILE --no-mcap`` in-process;
* run logs: a real log truncated, flipped, zeroed, without footer, foreign MCAPs ..., run through
  ``info``, ``replay --check``, ``report --video none`` and ``compare``;
* frame and time sequences fed to ControllerNode, HydraulicUnitNode and BusView.

A *traceback* is an exception escaping ``abs_mj.cli.main`` or its "internal error" (exit 70); the
runners also flag exit 0 on invalid input, a message naming the file twice and a message longer
than 400 characters. Used by tests/test_fuzz_inputs.py (a sample) and benchmarks/fuzz_inputs.py
(everything, with figures).
"""

from __future__ import annotations

import contextlib
import functools
import gzip
import io
import json
import math
import os
import re
import signal
import struct
import sys
import traceback
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from abs_mj import scenario as scenario_mod

ROOT = Path(__file__).resolve().parents[1]
RUN_MAX_TIME_S = 0.5
"""sim.max_time_s of every generated scenario that does not set it on purpose [s]."""
MAX_MESSAGE_CHARS = 400


# ------------------------------------------------------------------------------------------------
# TOML text
# ------------------------------------------------------------------------------------------------


class Raw(str):
    """TOML text written verbatim (values Python cannot hold or print: > 4300-digit integers,
    1000-deep nesting)."""


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _str(k)


def _str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_value(v: Any) -> str:
    if isinstance(v, Raw):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML for {v!r}")


def toml_dumps(data: Mapping[str, Any]) -> str:
    """Top-level scalars, then one [section] per table (nested tables inline)."""
    lines = [f"{_key(k)} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, Mapping)]
    for k, v in data.items():
        if isinstance(v, Mapping):
            lines.append(f"\n[{_key(k)}]")
            lines.extend(f"{_key(k2)} = {toml_value(v2)}" for k2, v2 in v.items())
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------------
# base scenarios
# ------------------------------------------------------------------------------------------------

FULL_CAN = {
    "enabled": True,
    "pace_realtime": False,
    "log_file": "",
    "fallback_scope": "all",
    "bus": {
        "interface": "virtual",
        "channel": "",
        "bitrate": 500000,
        "python_can_config": False,
        "rx_timeout_s": 0.05,
        "options": {},
    },
    "sensor": {
        "wheel_speed_period_s": 0.01,
        "accel_period_s": 0.01,
        "latency_s": 0.001,
        "wheel_speed_noise_kmh": 0.0,
        "accel_noise_mps2": 0.0,
        "yaw_rate_noise_dps": 0.0,
    },
    "hydraulic_unit": {
        "pressure_period_s": 0.01,
        "status_period_s": 0.02,
        "latency_s": 0.0,
        "command_stale_s": 0.0,
        "command_timeout_s": 0.05,
    },
    "controller": {
        "latency_s": 0.0,
        "stale_after_s": 0.0,
        "wheel_speed_timeout_s": 0.1,
        "accel_timeout_s": 0.1,
        "pressure_timeout_s": 0.1,
        "max_counter_delta": 4,
        "stuck_samples": 8,
        "stuck_min_decel_mps2": 1.0,
        "stuck_min_speed_mps": 1.0,
        "max_wheel_accel_mps2": 1000.0,
        "min_reference_wheels": 2,
    },
    "faults": {
        "messages": [],
        "start_s": 0.0,
        "end_s": 10.0,
        "drop_rate": 0.0,
        "burst_rate": 0.0,
        "burst_frames": 5,
        "checksum_error_rate": 0.0,
        "counter_repeat_rate": 0.0,
    },
}


def _plain(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def _short(m: dict[str, Any]) -> dict[str, Any]:
    m = _plain(m)
    sim = m.get("sim")
    if not isinstance(sim, dict):
        sim = m["sim"] = {}
    sim["max_time_s"] = RUN_MAX_TIME_S
    return m


def base_scenarios() -> list[tuple[str, dict[str, Any]]]:
    """(label, mapping) of every registered scenario (its maker's raw mapping, as a user writes it),
    three of them with every default filled in, and one with every [can] field: all with
    sim.max_time_s = 0.5."""
    import tomllib

    from abs_mj import scenarios

    out: list[tuple[str, dict[str, Any]]] = []
    for path in sorted((ROOT / "scenarios" / "files").glob("*.toml")):
        with path.open("rb") as fh:
            out.append((f"file:{path.stem}", _short(tomllib.load(fh))))
    files = {p.stem for p in (ROOT / "scenarios" / "files").glob("*.toml")}
    for name in scenarios.SUITE.names():
        if name in files:
            continue
        data = dict(scenarios.SUITE._makers[name][0]())
        data.setdefault("name", name)
        out.append((f"suite:{name}", _short(data)))
    for name in ("split_mu_100_can", "stop_100_dry_asphalt_abs", "quarter_li_defined_road"):
        out.append((f"full:{name}", _short(scenarios.SUITE.load(name).to_mapping())))
    full = _short(scenarios.SUITE.load("split_mu_100_can").to_mapping())
    full["can"] = json.loads(json.dumps(FULL_CAN))
    full["name"] = "fuzz_full_can"
    out.append(("full_can", full))
    return out


def leaves(m: Any, prefix: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...], Any]]:
    """(path, value) of every scalar or list in a nested mapping."""
    if isinstance(m, Mapping):
        for k, v in m.items():
            yield from leaves(v, prefix + (k,))
    elif prefix:
        yield prefix, m


def set_path(m: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    d = m
    for k in path[:-1]:
        if not isinstance(d.get(k), dict):
            d[k] = {}
        d = d[k]
    d[path[-1]] = value


def copy_of(m: Mapping[str, Any]) -> dict[str, Any]:
    return json.loads(json.dumps(m, allow_nan=True))


# ------------------------------------------------------------------------------------------------
# cases
# ------------------------------------------------------------------------------------------------


@dataclass
class Case:
    kind: str  # "scenario", "log" or "frames"
    category: str
    label: str  # what was done (short, shown as the example input)
    expect: str  # "reject" (must fail cleanly), "accept" or "either"
    make: Callable[[Path], Any] = field(repr=False)
    """Writes the input under a folder and returns what the runner needs (a path, or a sequence)."""


def _file_case(
    category: str,
    label: str,
    expect: str,
    content: bytes | str | Mapping[str, Any],
    name: str = "s.toml",
) -> Case:
    def make(tmp: Path) -> Path:
        p = tmp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        data = content
        if isinstance(data, Mapping):
            data = toml_dumps(data)
        p.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
        return p

    return Case("scenario", category, label, expect, make)


SCHEMA_RANGES: dict[tuple[str, ...], tuple[float, float]] = {}


def _ranges() -> dict[tuple[str, ...], tuple[float, float]]:
    """(section, field) -> (lo, hi) of the numeric scenario fields whose range the schema states."""
    if SCHEMA_RANGES:
        return SCHEMA_RANGES
    from abs_mj import scenario as sc

    for section, specs in sc.SCHEMA.items():
        for key, spec in specs.items():
            allowed = spec[2]
            if isinstance(allowed, tuple) and len(allowed) == 2 and not isinstance(allowed[0], str):
                SCHEMA_RANGES[(section, key)] = (float(allowed[0]), float(allowed[1]))
    try:
        from abs_mj.can_bridge import config as cc

        for sect, table in (
            ("bus", cc._BUS),
            ("sensor", cc._SENSOR),
            ("hydraulic_unit", cc._HU),
            ("controller", cc._CTRL),
            ("faults", cc._FAULTS),
        ):
            for key, (_, rng) in table.items():
                if isinstance(rng, tuple) and len(rng) == 2 and not isinstance(rng[0], str):
                    SCHEMA_RANGES[("can", sect, key)] = (float(rng[0]), float(rng[1]))
    except (ImportError, AttributeError):  # the CAN schema moved: the generic mutations remain
        pass
    return SCHEMA_RANGES


SECTIONS = scenario_mod.SECTIONS  # every section a scenario file may have
SUBTABLES = (
    ("road", "friction"),
    ("road", "height"),
    ("controller", "params"),
    ("controller", "coordinator"),
    ("can", "bus"),
    ("can", "bus", "options"),
    ("can", "sensor"),
    ("can", "hydraulic_unit"),
    ("can", "controller"),
    ("can", "faults"),
    ("can", "controllers"),
    ("can", "faults", "sensor"),
)
NON_TABLES: tuple[Any, ...] = (-1.0, "x", 3, True, [1, 2], [], "", Raw("1979-05-27"))


def scenario_cases(seed: int = 0) -> dict[str, list[Case]]:
    """Every scenario-file case by category (deterministic for a seed)."""
    rng = np.random.default_rng(seed)
    bases = base_scenarios()
    ranges = _ranges()
    cats: dict[str, list[Case]] = {}

    def add(cat: str, label: str, expect: str, content: Any, name: str = "s.toml") -> None:
        cats.setdefault(cat, []).append(_file_case(cat, label, expect, content, name))

    def pick() -> tuple[str, dict[str, Any]]:
        label, m = bases[int(rng.integers(len(bases)))]
        return label, copy_of(m)

    def pick_leaf(m: dict[str, Any], pred: Callable[[tuple[str, ...], Any], bool]):
        cand = [(p, v) for p, v in leaves(m) if pred(p, v)]
        return cand[int(rng.integers(len(cand)))] if cand else (None, None)

    # -- valid inputs (the harness itself, and that valid files run) ---------------------------
    for i in range(8):
        label, m = bases[(i * 7) % len(bases)]
        add("valid file (baseline)", f"{label} unchanged", "accept", copy_of(m))

    # -- invalid UTF-8 -------------------------------------------------------------------------
    bad = (
        b"\xff",
        b"\xfe\xff",
        b"\xc3\x28",
        b"\xed\xa0\x80",
        b"\xf4\x90\x80\x80",
        b"\x80",
        b"\xe2\x82",
        b"\xc0\xaf",
    )
    for i in range(80):
        label, m = pick()
        text = toml_dumps(m).encode()
        b = bad[i % len(bad)]
        where = i % 4
        if where == 0:  # in a comment
            data = b"# " + b + b"\n" + text
        elif where == 1:  # in a string value
            data = text.replace(b'name = "', b'name = "' + b, 1)
        elif where == 2:  # in a key
            data = text + b"\n[" + b + b"]\n"
        else:  # anywhere
            pos = int(rng.integers(len(text)))
            data = text[:pos] + b + text[pos:]
        add(
            "invalid UTF-8",
            f"{label} with {b!r} ({['comment', 'string', 'key', 'anywhere'][where]})",
            "reject",
            data,
        )
    add("invalid UTF-8", "UTF-16 file with BOM", "reject", toml_dumps(bases[0][1]).encode("utf-16"))

    # -- deep nesting --------------------------------------------------------------------------
    for depth in (100, 1000, 5000):
        for i in range(12):
            label, m = pick()
            how = i % 6
            if how == 0:
                v = Raw("[" * depth + "1" + "]" * depth)
                spot = ("controller", "params", "x")
            elif how == 1:
                v = Raw("{a = " * depth + "1" + "}" * depth)
                spot = ("road", "friction")
            elif how == 2:
                v = Raw("[" * depth + "]" * depth)
                spot = ("tags",)
            elif how == 3:
                v = Raw("{a = " * depth + "1" + "}" * depth)
                spot = ("bogus",)
            elif how == 4:
                v = Raw("[" * depth + "1" + "]" * depth)
                spot = ("can", "bus", "options", "x")
            else:
                text = toml_dumps(m) + "\n[" + ".".join(["road"] + ["a"] * depth) + "]\nx = 1\n"
                add("deep nesting", f"{label} + table header {depth} deep", "reject", text)
                continue
            set_path(m, spot, v)
            add(
                "deep nesting",
                f"{label} {'.'.join(spot)} = {str(v)[:12]}... ({depth} deep)",
                "reject",
                m,
            )

    # -- huge integers -------------------------------------------------------------------------
    for i in range(40):
        label, m = pick()
        digits = int(rng.choice([4301, 5000, 20000, 100000]))
        path, _ = pick_leaf(m, lambda p, v: isinstance(v, (int, float)) and not isinstance(v, bool))
        if path is None or i % 5 == 0:
            path = ("sim", "seed")
        sign = "-" if i % 3 == 0 else ""
        set_path(m, path, Raw(sign + "9" * digits))
        add(
            "integer > 4300 digits",
            f"{label} {'.'.join(path)} = {sign}9...({digits} digits)",
            "reject",
            m,
        )

    # -- non-finite and extreme floats ---------------------------------------------------------
    specials = (math.inf, -math.inf, math.nan, -0.0, 1e308, -1e308, 5e-324, 1.7976931348623157e308)
    for i in range(120):
        label, m = pick()
        path, _ = pick_leaf(m, lambda p, v: isinstance(v, (int, float)) and not isinstance(v, bool))
        if path is None:
            continue
        v = specials[i % len(specials)]
        rng_ = ranges.get(path[-2:]) or ranges.get(path[-3:])
        if not math.isfinite(v) or abs(v) > 1e300:
            expect = "reject"
        elif rng_ is not None:
            expect = "either" if rng_[0] <= v <= rng_[1] else "reject"
        else:
            expect = "either"
        if path[-1] in ("end_s", "start_s") and v == math.inf:
            expect = "either"  # can.faults windows are open-ended on purpose
        set_path(m, path, v)
        add("inf/nan/-0/1e308", f"{label} {'.'.join(path)} = {toml_value(v)}", expect, m)

    # -- sections that are not tables ----------------------------------------------------------
    for section in SECTIONS:
        for v in NON_TABLES:
            label, m = pick()
            m[section] = v
            add("section not a table", f"{label} {section} = {toml_value(v)}", "reject", m)
    for sub in SUBTABLES:
        for v in NON_TABLES[:5]:
            label, m = pick()
            if sub[0] == "can":
                m["can"] = copy_of(FULL_CAN)
            set_path(m, sub, v)
            add("sub-table not a table", f"{label} {'.'.join(sub)} = {toml_value(v)}", "reject", m)
    label, m = pick()
    add(
        "section not a table",
        f"{label} + '[can] = 3' (not TOML)",
        "reject",
        toml_dumps(m) + "\n[can] = 3\n",
    )

    # -- unknown keys --------------------------------------------------------------------------
    spots = [
        ("bogus",),
        ("sim", "bogus"),
        ("vehicle", "max_speed"),
        ("driver", "Pedal"),
        ("tyre", "mu"),
        ("aero", "cd"),
        ("road", "friction", "bogus"),
        ("road", "bogus"),
        ("road", "height", "bogus"),
        ("brakes", "bogus"),
        ("surfaces", "bogus"),
        ("controller", "params", "bogus"),
        ("controller", "coordinator", "bogus"),
        ("can", "bogus"),
        ("can", "sensor", "bogus"),
        ("can", "bus", "bogus"),
        ("can", "faults", "bogus"),
        ("metrics", "bogus"),
        ("can", "hydraulic_unit", "bogus"),
        ("can", "controller", "bogus"),
    ]
    for i in range(80):
        label, m = pick()
        spot = spots[i % len(spots)]
        if spot[0] == "can" and i % 2:
            m["can"] = copy_of(FULL_CAN)
        set_path(m, spot, 1.0 if i % 3 else "x")
        add("unknown key", f"{label} {'.'.join(spot)} = ...", "reject", m)

    # -- wrong types ---------------------------------------------------------------------------
    wrong = {
        bool: ("true", 1, 1.5, [], {}),
        str: (1, 1.5, True, [], {"a": 1}),
        float: ("1.0", True, [1.0], {"v": 1.0}, Raw("1979-05-27T07:32:00Z")),
        int: ("1", True, 1.5, [1], {}),
        list: ("x", 1, {"a": 1}, [{"a": 1}], [[1]]),
    }
    for i in range(220):
        label, m = pick()
        if i % 4 == 0:
            m["can"] = copy_of(FULL_CAN)
        path, v0 = pick_leaf(m, lambda p, v: True)
        if path is None:
            continue
        t = (
            bool
            if isinstance(v0, bool)
            else int
            if isinstance(v0, int)
            else float
            if isinstance(v0, float)
            else str
            if isinstance(v0, str)
            else list
        )
        new = wrong[t][i % 5]
        # an integer where a number is expected is fine; a list of tags given as a list is too
        int_for_float = t is float and isinstance(new, int) and not isinstance(new, bool)
        float_for_int = t is int and isinstance(new, float) and path[-1] != "seed"
        list_for_list = t is list and isinstance(new, list) and path != ("tags",)
        expect = "either" if int_for_float or float_for_int or list_for_list else "reject"
        set_path(m, path, new)
        add(
            "wrong type",
            f"{label} {'.'.join(path)} = {toml_value(new)[:40]} (was {type(v0).__name__})",
            expect,
            m,
        )

    # -- values at, just outside and far outside the ranges -------------------------------------
    items = sorted(ranges.items())
    for i in range(6 * len(items)):
        (path, (lo, hi)) = items[i // 6]
        label, m = pick()
        if path[0] == "can":
            m["can"] = copy_of(FULL_CAN)
        j = i % 6
        scale = max(1.0, abs(lo), abs(hi) if math.isfinite(hi) else 1.0)
        is_int = path[-1] in (
            "seed",
            "max_counter_delta",
            "stuck_samples",
            "min_reference_wheels",
            "burst_frames",
            "bitrate",
        )
        if j == 0:
            v, expect = (lo - 1 if is_int else lo - 1e-6 * scale), "reject"
        elif j == 1:
            if not math.isfinite(hi):
                continue
            v, expect = (hi + 1 if is_int else hi + 1e-6 * scale), "reject"
        elif j == 2:
            v, expect = (lo - 1e6 * scale), "reject"
        elif j == 3:
            if not math.isfinite(hi):
                continue
            v, expect = (hi + 1e6 * scale), "reject"
        elif j == 4:
            v, expect = lo, "either"
        else:
            if not math.isfinite(hi) or path[-1] in ("max_time_s", "settle_s", "hold_after_stop_s"):
                continue  # a valid 600 s run is no fuzz case
            v, expect = hi, "either"
        v = int(v) if is_int else float(v)
        set_path(m, path, v)
        add(
            "range edges",
            f"{label} {'.'.join(path)} = {toml_value(v)} (allowed [{lo}, {hi}])",
            expect,
            m,
        )

    # -- negative times ------------------------------------------------------------------------
    for i in range(60):
        label, m = pick()
        if i % 2:
            m["can"] = copy_of(FULL_CAN)
        path, _ = pick_leaf(
            m,
            lambda p, v: (
                p[-1].endswith("_s") and isinstance(v, (int, float)) and not isinstance(v, bool)
            ),
        )
        if path is None:
            continue
        v = (-1.0, -1e-9, -1e9, -0.5)[i % 4]
        set_path(m, path, v)
        add("negative time", f"{label} {'.'.join(path)} = {v!r}", "reject", m)

    # -- empty and long strings ----------------------------------------------------------------
    for i in range(40):
        label, m = pick()
        if i % 3 == 0:
            m["can"] = copy_of(FULL_CAN)
        path, _ = pick_leaf(m, lambda p, v: isinstance(v, str))
        if path is None:
            continue
        expect = (
            "either"
            if path in (("name",), ("description",), ("follows",))
            or path[-1] in ("log_file", "channel")
            else "reject"
        )
        set_path(m, path, "")
        add("empty string", f'{label} {".".join(path)} = ""', expect, m)
    for i in range(40):
        label, m = pick()
        if i % 3 == 0:
            m["can"] = copy_of(FULL_CAN)
        path, _ = pick_leaf(m, lambda p, v: isinstance(v, str))
        if path is None:
            continue
        n = int(rng.choice([300, 5000, 100_000]))
        s = "".join(chr(int(c)) for c in rng.integers(0x41, 0x5B, size=8)) * (n // 8)
        free_text = path in (("name",), ("description",), ("follows",)) or path[-1] == "channel"
        expect = "either" if free_text else "reject"
        set_path(m, path, s)
        add("very long string", f"{label} {'.'.join(path)} = <{len(s)} chars>", expect, m)

    # -- [can] settings that fail at run start --------------------------------------------------
    log_files = [
        "nofolder/x/can.asc",
        "/nonexistent_dir_fuzz/can.blf",
        "can.xyz",
        "can",
        "x" * 300 + ".asc",
        "/".join(["d" * 200] * 30) + ".asc",
        ".",
        "can.asc/",
        "can.mcap",
        "\x01.asc",
    ]
    for lf in log_files:
        label, m = bases[[b[0] for b in bases].index("file:split_mu_100_can")]
        m = copy_of(m)
        m["can"]["log_file"] = lf
        expect = "either" if lf in ("can.mcap",) else "reject"
        add(
            "[can] log_file",
            f"{label} can.log_file = {lf[:40]!r}{'...' if len(lf) > 40 else ''}",
            expect,
            m,
        )
    buses = [
        {"interface": "socketcan"},
        {"interface": "socketcan", "channel": "vcan0"},
        {"interface": "bogus"},
        {"interface": "pcan"},
        {"interface": "kvaser"},
        {"interface": "udp_multicast"},
        {"interface": "", "python_can_config": True},
        {"interface": "virtual", "options": {"receive_own_messages": True}},
        {"options": {"receive_own_messages": True}},
        {"options": {"fd": True}},
        {"options": {"bitrate": 5}},
        {"options": {"x": 1}},
        {"channel": "vcan0"},
        {"interface": "virtual", "bitrate": 999},
        {"interface": "slcan", "channel": "/dev/null"},
        {"interface": "serial", "channel": "/dev/null"},
        {"interface": "neovi"},
        {"rx_timeout_s": 10.0},
        {"options": {"preserve_timestamps": False}},
        {"interface": "socketcand"},
    ]
    for bus in buses:
        label, m = bases[[b[0] for b in bases].index("file:split_mu_100_can")]
        m = copy_of(m)
        m["can"]["bus"] = bus
        expect = "either" if bus in ({"rx_timeout_s": 10.0}, {"channel": "vcan0"}) else "reject"
        add("[can] bus", f"{label} can.bus = {toml_value(bus)}", expect, m)

    # -- absurd physics ------------------------------------------------------------------------
    absurd = [
        (("tyre", "rolling_resistance"), 250.0),
        (("tyre", "unloaded_radius_m"), 0.01),
        (("tyre", "unloaded_radius_m"), 100.0),
        (("tyre", "rolling_resistance"), 5.0),
        (("tyre", "vertical_stiffness_n_per_m"), 1.0),
        (("tyre", "vertical_stiffness_n_per_m"), 1e15),
        (("tyre", "vertical_damping_ns_per_m"), 1e12),
        (("tyre", "relaxation_long_m"), 1e6),
        (("tyre", "relaxation_long_m"), 1e-12),
        (("tyre", "relaxation_lat_m"), 1e-12),
        (("tyre", "lateral_factor"), 1e6),
        (("tyre", "pneumatic_trail_m"), 50.0),
        (("tyre", "low_speed_mps"), 1e6),
        (("tyre", "low_speed_damping_s_per_m"), 1e9),
        (("tyre", "rolling_resistance_omega_radps"), 1e-12),
        (("aero", "c_aero_kg_per_m"), 1e6),
        (("aero", "c_visc_ns_per_m"), 1e9),
        (("vehicle", "quarter_mass_kg"), 1e-9),
        (("vehicle", "wheel_inertia_kgm2"), 1e-9),
    ]
    for i in range(60):
        path, v = absurd[i % len(absurd)]
        label, m = pick()
        if i >= len(absurd):
            v = v * float(rng.choice([0.1, 10.0]))
        set_path(m, path, v)
        add("absurd physics", f"{label} {'.'.join(path)} = {v!r}", "reject", m)

    # -- TOML syntax ---------------------------------------------------------------------------
    for _ in range(40):
        label, m = pick()
        text = toml_dumps(m)
        cut = int(rng.integers(1, len(text)))
        add("truncated TOML", f"{label} cut at char {cut} of {len(text)}", "either", text[:cut])
    garbage = [
        "= = =",
        "[[",
        "name = ",
        'name = "a"\nname = "b"\n[road]\n',
        "\x00\x00\x00",
        "[vehicle]\n[vehicle]\n",
        "name = 'a'\n[road.friction]\ntype = 'uniform'\n[road]\nfriction = 1\n",
        "a = 1\n" * 2,
        "[a]\nb = 1\n[a.b]\n",
        'name = """unterminated',
        '\ufeffname = "bom"\n',
        'name = "x"\nroad = {friction = {type = "uniform", surface = "dry_asphalt"}}\n'
        'road.friction.type = "ice"\n',
        "x = 1979-13-45",
        "x = 0x",
        "x = 1__0",
        "[x]]\n",
    ]
    for i, g in enumerate(garbage):
        add("TOML syntax", f"garbage {g[:30]!r}", "reject" if i != 10 else "reject", g)

    # -- message quality: giant friction grids, bad patches ------------------------------------
    grid = [
        (
            "checkerboard",
            {
                "type": "checkerboard",
                "a": "dry_asphalt",
                "b": "ice",
                "cell_x_m": 1e-6,
                "cell_y_m": 1e-6,
            },
        ),
        (
            "checkerboard",
            {
                "type": "checkerboard",
                "a": "dry_asphalt",
                "b": "ice",
                "cell_x_m": 0.0,
                "cell_y_m": 1.0,
            },
        ),
        ("patches", {"type": "patches", "base": "dry_asphalt", "patches": "x"}),
        ("patches", {"type": "patches", "base": "dry_asphalt", "patches": [1, 2]}),
        (
            "patches",
            {"type": "patches", "base": "dry_asphalt", "patches": [{"x0_m": 5.0, "x1_m": 1.0}]},
        ),
        (
            "patches",
            {
                "type": "patches",
                "base": "dry_asphalt",
                "patches": [{"x0_m": 0.0, "x1_m": 1.0, "surface": "lava"}],
            },
        ),
        ("mu_jump", {"type": "mu_jump", "before": "ice", "after": "ice", "x_jump_m": -1e308}),
        ("uniform", {"type": "uniform", "surface": "x" * 2000}),
        ("unknown type", {"type": "volcano"}),
        ("split", {"type": "split_mu", "left": "dry_asphalt"}),
    ]
    for _, fr in grid:
        label, m = pick()
        m["road"] = {"friction": fr}
        add("road friction", f"{label} road.friction = {toml_value(fr)[:60]}", "reject", m)
    return cats


def path_cases() -> list[Case]:
    """Paths that are not a readable TOML file."""

    def mk(fn: Callable[[Path], Path]) -> Callable[[Path], Path]:
        return fn

    def directory(t: Path) -> Path:
        p = t / "dir.toml"
        p.mkdir()
        return p

    def loop(t: Path) -> Path:
        a, b = t / "a.toml", t / "b.toml"
        a.symlink_to(b)
        b.symlink_to(a)
        return a

    def dangling(t: Path) -> Path:
        p = t / "dangling.toml"
        p.symlink_to(t / "nowhere.toml")
        return p

    def empty(t: Path) -> Path:
        p = t / "empty.toml"
        p.write_bytes(b"")
        return p

    def comments(t: Path) -> Path:
        p = t / "comments.toml"
        p.write_text("# nothing here\n")
        return p

    def nosuffix(t: Path) -> Path:
        p = t / "scenario.txt"
        p.write_text(
            toml_dumps(
                {
                    "name": "x",
                    "road": {"friction": {"type": "uniform", "surface": "ice"}},
                    "sim": {"max_time_s": 0.5},
                }
            )
        )
        return p

    def binary(t: Path) -> Path:
        p = t / "bin.toml"
        p.write_bytes(bytes(range(256)) * 4)
        return p

    def unicode_name(t: Path) -> Path:
        p = t / "szenario-ä€😀.toml"
        p.write_text("name = 1\n")
        return p

    def in_missing(t: Path) -> Path:
        return t / "missing" / "x.toml"

    def missing(t: Path) -> Path:
        return t / "missing.toml"

    def dir_symlink(t: Path) -> Path:
        p = t / "link.toml"
        p.symlink_to(t)
        return p

    def long_name(t: Path) -> Path:
        return t / ("x" * 300 + ".toml")

    def dev_null(t: Path) -> Path:
        return Path("/dev/null")

    def file_as_dir(t: Path) -> Path:
        f = t / "plain"
        f.write_text("x")
        return f / "x.toml"

    out = []
    for fn, label in (
        (directory, "a directory"),
        (loop, "a symlink loop"),
        (dangling, "a dangling symlink"),
        (empty, "an empty file"),
        (comments, "comments only"),
        (nosuffix, "no .toml suffix"),
        (binary, "binary bytes"),
        (unicode_name, "non-ASCII file name"),
        (in_missing, "in a missing folder"),
        (missing, "a missing file"),
        (dir_symlink, "a symlink to a directory"),
        (long_name, "a 305-char file name"),
        (dev_null, "/dev/null"),
        (file_as_dir, "a file used as a folder"),
    ):
        out.append(
            Case(
                "scenario", "odd paths", label, "reject" if fn is not nosuffix else "either", mk(fn)
            )
        )
    return out


def all_scenario_cases(seed: int = 0) -> dict[str, list[Case]]:
    cats = scenario_cases(seed)
    cats["odd paths"] = path_cases()
    return cats


# ------------------------------------------------------------------------------------------------
# logs
# ------------------------------------------------------------------------------------------------


def _summary_start(data: bytes) -> int | None:
    """Summary start offset from an MCAP footer (opcode 0x02, length 20), or None."""
    off = len(data) - 8 - 29
    if off < 0 or data[off] != 0x02:
        return None
    (start,) = struct.unpack_from("<Q", data, off + 9)
    return start or None


def _write_foreign(
    path: Path,
    *,
    topic: str = "/points",
    schema: str = "other.Point",
    metadata: Mapping[str, Mapping[str, str]] | None = None,
    n: int = 20,
    payload: Callable[[int], bytes] | None = None,
    profile: str = "",
) -> None:
    from mcap.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile=profile, library="fuzz-foreign-writer")
        sid = w.register_schema(schema, "jsonschema", b'{"type": "object"}')
        cid = w.register_channel(topic, "json", sid)
        for i in range(n):
            data = payload(i) if payload else json.dumps({"x": i, "y": -i}).encode()
            w.add_message(
                cid, log_time=i * 10_000_000, data=data, publish_time=i * 10_000_000, sequence=i
            )
        for name, md in (metadata or {}).items():
            w.add_metadata(name, dict(md))
        w.finish()


def _rewrite(
    src: Path,
    dst: Path,
    *,
    meta: Callable[[str, dict[str, str]], dict[str, str] | None] | None = None,
    message: Callable[[str, bytes], bytes | None] | None = None,
    attachments: bool = True,
) -> None:
    """Copy an MCAP record by record with mcap's own Writer, changing metadata or messages."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with src.open("rb") as fi, dst.open("wb") as fo:
        r = make_reader(fi)
        w = Writer(fo)
        h = r.get_header()
        w.start(profile=h.profile, library=h.library)
        schemas: dict[int, int] = {}
        chans: dict[int, int] = {}
        for sch, ch, msg in r.iter_messages(log_time_order=False):
            if sch is not None and sch.id not in schemas:
                schemas[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
            if ch.id not in chans:
                chans[ch.id] = w.register_channel(
                    ch.topic, ch.message_encoding, schemas.get(ch.schema_id, 0), dict(ch.metadata)
                )
            data = msg.data if message is None else message(ch.topic, msg.data)
            if data is None:
                continue
            w.add_message(
                chans[ch.id],
                log_time=msg.log_time,
                data=data,
                publish_time=msg.publish_time,
                sequence=msg.sequence,
            )
        if attachments:
            for a in r.iter_attachments():
                w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for md in r.iter_metadata():
            d = dict(md.metadata) if meta is None else meta(md.name, dict(md.metadata))
            if d is not None:
                w.add_metadata(md.name, d)
        w.finish()


def log_cases(good: Mapping[str, Path], seed: int = 0) -> dict[str, list[Case]]:
    """Malformed logs made from real ones (``good``: label -> path of a complete abs-mj log)."""
    rng = np.random.default_rng(seed)
    cats: dict[str, list[Case]] = {}
    blobs = {k: Path(p).read_bytes() for k, p in good.items()}

    def add(cat: str, label: str, expect: str, fn: Callable[[Path], Path]) -> None:
        cats.setdefault(cat, []).append(Case("log", cat, label, expect, fn))

    def data_case(cat: str, label: str, expect: str, data: bytes, name: str = "log.mcap") -> None:
        def fn(t: Path) -> Path:
            p = t / name
            p.write_bytes(data)
            return p

        add(cat, label, expect, fn)

    for key, data in blobs.items():
        add(
            "valid log (baseline)",
            f"{key} unchanged",
            "accept",
            lambda t, d=data: (t / "log.mcap").write_bytes(d) and t / "log.mcap",
        )
    for key, data in blobs.items():
        n = len(data)
        offsets = sorted(
            {1, 7, 8, 9, 16, 40, 100, n // 2, n - 1, n - 8, n - 9, n - 37, n - 38}
            | {int(x) for x in rng.integers(17, n - 1, size=22)}
        )
        for off in offsets:
            data_case("truncated", f"{key} cut at byte {off} of {n}", "reject", data[:off])
        ss = _summary_start(data)
        data_case("no footer", f"{key} without its last 8 bytes (magic)", "reject", data[:-8])
        data_case("no footer", f"{key} without footer and magic", "reject", data[:-37])
        if ss:
            data_case("no footer", f"{key} without summary, footer and magic", "reject", data[:ss])
            data_case("no footer", f"{key} summary zeroed", "either", data[:ss] + bytes(n - ss))
        for _ in range(16):
            k = int(rng.integers(1, 17))
            pos = int(rng.integers(0, n - k))
            b = bytearray(data)
            for j in range(k):
                b[pos + j] ^= int(rng.integers(1, 256))
            data_case("flipped bytes", f"{key} {k} byte(s) flipped at {pos}", "either", bytes(b))
        for _ in range(10):
            k = int(rng.choice([4, 64, 1024, 16384]))
            pos = int(rng.integers(0, max(1, n - k)))
            data_case(
                "zeroed range",
                f"{key} {k} bytes zeroed at {pos}",
                "either",
                data[:pos] + bytes(min(k, n - pos)) + data[pos + k :],
            )
        # a second copy of the file glued on, and a chunk's bytes duplicated
        data_case("zeroed range", f"{key} twice in one file", "either", data + data)

    first = next(iter(good.values()))

    def dir_fn(t: Path) -> Path:
        p = t / "dir.mcap"
        p.mkdir()
        return p

    add("not a log file", "a directory", "reject", dir_fn)
    add("not a log file", "a missing file", "reject", lambda t: t / "missing.mcap")
    add("not a log file", "in a missing folder", "reject", lambda t: t / "no" / "x.mcap")
    for label, d in (
        ("an empty file", b""),
        ("text", b"hello, this is no log\n" * 50),
        ("a TOML scenario", b'name = "x"\n'),
        ("random bytes", rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()),
        ("MCAP magic only", b"\x89MCAP0\r\n"),
        ("MCAP magic twice", b"\x89MCAP0\r\n" * 2),
        ("magic + garbage", b"\x89MCAP0\r\n" + b"\xff" * 200),
        ("a PNG header", b"\x89PNG\r\n\x1a\n" + bytes(100)),
        ("magic + header record of huge length", b"\x89MCAP0\r\n\x01" + struct.pack("<Q", 2**62)),
        ("gzip of a log", gzip.compress(blobs[next(iter(blobs))][:5000], mtime=0)),
    ):
        data_case("not a log file", label, "reject", d)

    def symloop(t: Path) -> Path:
        a, b = t / "a.mcap", t / "b.mcap"
        a.symlink_to(b)
        b.symlink_to(a)
        return a

    add("not a log file", "a symlink loop", "reject", symloop)

    # written by another tool
    def foreign(name: str, **kw: Any) -> Callable[[Path], Path]:
        def fn(t: Path) -> Path:
            p = t / name
            _write_foreign(p, **kw)
            return p

        return fn

    add("foreign MCAP", "mcap Writer, foreign schema and topic", "reject", foreign("f1.mcap"))
    add("foreign MCAP", "mcap Writer, no messages", "reject", foreign("f2.mcap", n=0))
    add("foreign MCAP", "mcap Writer, ros1 profile", "reject", foreign("f3.mcap", profile="ros1"))
    add(
        "foreign MCAP",
        "foreign JSON on /vehicle",
        "reject",
        foreign("f4.mcap", topic="/vehicle", schema="abs_mj.VehicleState"),
    )
    add(
        "foreign MCAP",
        "foreign JSON on /metrics",
        "reject",
        foreign("f5.mcap", topic="/metrics", schema="abs_mj.RunMetrics", n=1),
    )
    add(
        "foreign MCAP",
        "foreign JSON on /wheels",
        "reject",
        foreign("f6.mcap", topic="/wheels", schema="abs_mj.WheelStates"),
    )
    add(
        "foreign MCAP",
        "non-JSON bytes on /controller",
        "reject",
        foreign(
            "f7.mcap",
            topic="/controller",
            schema="abs_mj.ControlStep",
            payload=lambda i: b"\xff\x00",
        ),
    )
    add(
        "foreign MCAP",
        "JSON arrays on /vehicle",
        "reject",
        foreign(
            "f8.mcap",
            topic="/vehicle",
            schema="abs_mj.VehicleState",
            payload=lambda i: b"[1, 2, 3]",
        ),
    )
    add(
        "foreign MCAP",
        "abs_mj.run metadata, foreign topic",
        "reject",
        foreign("f9.mcap", metadata={"abs_mj.run": {"format_version": "1", "scenario": "x"}}),
    )
    add(
        "foreign MCAP",
        "abs_mj.result metadata, metrics not JSON",
        "reject",
        foreign("f10.mcap", metadata={"abs_mj.result": {"complete": "true", "metrics": "{"}}),
    )

    # an abs-mj log with its metadata or messages tampered with (valid MCAP)
    def tampered(label: str, **kw: Any) -> None:
        def fn(t: Path) -> Path:
            p = t / "tampered.mcap"
            _rewrite(first, p, **kw)
            return p

        add("tampered abs-mj log", label, "either", fn)

    def set_meta(
        name: str, key: str, value: str | None
    ) -> Callable[[str, dict[str, str]], dict[str, str] | None]:
        def f(n: str, d: dict[str, str]) -> dict[str, str] | None:
            if n == name:
                if value is None:
                    d.pop(key, None)
                else:
                    d[key] = value
            return d

        return f

    tampered("rewritten unchanged by mcap's Writer", meta=None)
    tampered("result.metrics not JSON", meta=set_meta("abs_mj.result", "metrics", "{"))
    tampered("result.metrics a list", meta=set_meta("abs_mj.result", "metrics", "[1]"))
    tampered("run.wheels not JSON", meta=set_meta("abs_mj.run", "wheels", "[fl"))
    tampered(
        "run.wheels 7 wheels", meta=set_meta("abs_mj.run", "wheels", json.dumps(list("abcdefg")))
    )
    tampered("run.format_version 99", meta=set_meta("abs_mj.run", "format_version", "99"))
    tampered("run.controller unknown", meta=set_meta("abs_mj.run", "controller", "bogus"))
    tampered("run.physics_dt_s = nan", meta=set_meta("abs_mj.run", "physics_dt_s", "nan"))
    tampered("run.physics_dt_s = x", meta=set_meta("abs_mj.run", "physics_dt_s", "x"))
    tampered(
        "run.controller_params not JSON", meta=set_meta("abs_mj.run", "controller_params", "{")
    )
    tampered("no abs_mj.run metadata", meta=lambda n, d: None if n == "abs_mj.run" else d)
    tampered("no metadata at all", meta=lambda n, d: None)
    tampered("no attachments (no scenario)", attachments=False)
    tampered(
        "/controller messages dropped", message=lambda tp, d: None if tp == "/controller" else d
    )
    tampered("/vehicle messages dropped", message=lambda tp, d: None if tp == "/vehicle" else d)
    tampered("/metrics message not JSON", message=lambda tp, d: b"{" if tp == "/metrics" else d)
    tampered("/wheels messages: {}", message=lambda tp, d: b"{}" if tp == "/wheels" else d)
    tampered(
        "/vehicle values null",
        message=lambda tp, d: (
            re.sub(rb'(":)\s*-?[0-9.eE+-]+', rb"\1null", d) if tp == "/vehicle" else d
        ),
    )
    tampered("every message empty", message=lambda tp, d: b"")
    tampered("only /metrics kept", message=lambda tp, d: d if tp == "/metrics" else None)
    return cats


# ------------------------------------------------------------------------------------------------
# running the CLI in-process
# ------------------------------------------------------------------------------------------------


class CaseTimeout(BaseException):
    """Raised by the alarm (a BaseException, so that ``main`` does not turn it into exit 70)."""


@dataclass
class Outcome:
    command: str
    code: int | None
    stdout: str
    stderr: str
    exc: BaseException | None = None
    where: str = ""  # file:function of the raise (project frame) when it was a traceback
    problems: list[str] = field(default_factory=list)
    """("traceback", ...) or flags: "exit 0 on invalid input", "file named twice", ..."""


def _location(tb_exc: BaseException) -> str:
    frames = traceback.extract_tb(tb_exc.__traceback__)
    proj = [
        f
        for f in frames
        if f.filename.startswith(str(ROOT))
        and "/.venv/" not in f.filename
        and "/tests/" not in f.filename
        and "/benchmarks/" not in f.filename
    ]
    last = frames[-1] if frames else None
    if not proj:
        return f"{last.filename}:{last.name}" if last else "?"
    p = proj[-1]
    where = " -> ".join(
        f"{os.path.relpath(f.filename, ROOT)}:{f.name}:{f.lineno}" for f in proj[-3:]
    )
    if last is not None and last is not p:
        lib = last.filename
        for marker in ("site-packages/", "python3.11/"):
            if marker in lib:
                lib = lib.split(marker, 1)[1]
                break
        where += f" (raised in {lib}:{last.name})"
    return where


def call_main(
    argv: list[str], timeout_s: float = 120.0
) -> tuple[int | None, str, str, BaseException | None]:
    """``abs_mj.cli.main(argv)`` with stdout/stderr captured: (exit code, out, err, the exception
    that escaped, if any)."""
    from abs_mj import cli

    out, err = io.StringIO(), io.StringIO()
    exc: BaseException | None = None
    code: int | None = None

    def alarm(*_: Any) -> None:
        raise CaseTimeout(f"no result after {timeout_s:.0f} s")

    old = signal.signal(signal.SIGALRM, alarm) if timeout_s else None
    if timeout_s:
        signal.setitimer(signal.ITIMER_REAL, timeout_s)
    old_argv = sys.argv
    sys.argv = ["abs-mj", *argv]  # the logger stores argv
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = cli.main(argv)
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    except CaseTimeout as e:
        exc = e
    except BaseException as e:  # noqa: BLE001  (the thing we are looking for)
        exc = e
    finally:
        sys.argv = old_argv
        if timeout_s:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
    return code, out.getvalue(), err.getvalue(), exc


def run_command(
    command: str, argv: list[str], *, expect: str, input_path: Path | None, timeout_s: float = 120.0
) -> Outcome:
    """Run one CLI command and judge its outcome (see the module docstring)."""
    code, out, err, exc = call_main(argv, timeout_s)
    o = Outcome(command, code, out, err, exc)
    if isinstance(exc, CaseTimeout):
        o.problems.append("timeout")
        return o
    if exc is not None or code == 70 or "internal error" in err:
        o.problems.append("traceback")
        if exc is None:  # run it again with --debug to see where it was raised
            _, _, _, exc = call_main(["--debug", *argv], timeout_s)
            o.exc = exc
        if o.exc is not None:
            o.where = _location(o.exc)
        return o
    if code == 0 and expect == "reject":
        o.problems.append("exit 0 on invalid input")
    if code not in (0, 1) and expect == "accept":
        o.problems.append("valid input rejected")
    if code == 1 and command == "run" and expect in ("reject", "accept"):
        m = re.search(r"^error: (\w+(Error|Exception)\w*)", err, re.M)
        if m:
            why = (
                " (valid input)" if expect == "accept" else " (invalid input not rejected at load)"
            )
            o.problems.append(f"run failed: {m.group(1)}{why}")
    msg = "\n".join(line for line in err.splitlines() if line.startswith("abs-mj: error"))
    if msg:
        if input_path is not None:
            s = str(input_path)
            if msg.count(s) >= 2:
                o.problems.append("file named twice")
            elif s not in msg and input_path.name not in msg:
                o.problems.append("message does not name the file")
        if len(msg) > MAX_MESSAGE_CHARS:
            o.problems.append(f"message longer than {MAX_MESSAGE_CHARS} chars")
    return o


def first_line(exc: BaseException | None, tmp: Path | None = None) -> str:
    if exc is None:
        return ""
    text = str(exc).splitlines()[0] if str(exc) else ""
    if tmp is not None:
        text = re.sub(re.escape(str(tmp)) + r"/[^\s:'\"]*", "<file>", text)
    text = re.sub(r"0x[0-9a-fA-F]+", "<hex>", text)
    text = re.sub(
        r"(?<![\w.-])-?\d+(\.\d+)?([eE][+-]?\d+)?(?!\w)", "<n>", text
    )  # one group for every number
    return f"{type(exc).__name__}: {text[:120]}"


def scenario_commands(path: Path) -> list[tuple[str, list[str]]]:
    return [("run", ["run", str(path), "--no-mcap"])]


def log_commands(path: Path, good: Path, out_dir: Path) -> list[tuple[str, list[str]]]:
    return [
        ("info", ["info", str(path)]),
        ("replay --check", ["replay", "--check", str(path)]),
        ("report", ["report", str(path), "--video", "none", "--out", str(out_dir)]),
        ("compare", ["compare", str(path), str(good)]),
    ]


def judge_log(command: str, o: Outcome, case: Case) -> None:
    """Log-specific expectations: ``info`` may exit 0 on a readable foreign file; ``compare``
    must not exit 0 when either log is unreadable."""
    if command == "info" and case.category in ("foreign MCAP", "tampered abs-mj log"):
        if "exit 0 on invalid input" in o.problems:
            o.problems.remove("exit 0 on invalid input")


# ------------------------------------------------------------------------------------------------
# frames into the nodes
# ------------------------------------------------------------------------------------------------


class _Queue:
    """A bus stand-in: ``recv`` pops what ``put`` queued, ``send`` drops (the nodes' own frames)."""

    def __init__(self) -> None:
        self.q: list[Any] = []
        self.sent = 0

    def put(self, msg: Any) -> None:
        self.q.append(msg)

    def recv(self, timeout: float | None = None) -> Any:
        return self.q.pop(0) if self.q else None

    def send(self, msg: Any, timeout: float | None = None) -> None:
        self.sent += 1


@dataclass
class FrameStats:
    frames: int = 0
    calls: Counter = field(default_factory=Counter)
    exceptions: dict[tuple[str, str], dict[str, Any]] = field(default_factory=dict)
    """(api, "Type: first line") -> {"n", "where", "example"}."""
    swallowed: Counter = field(default_factory=Counter)
    """handler_error counts of BusView.feed (exceptions it caught and counted)."""
    findings: Counter = field(default_factory=Counter)
    """Accepted frames that a safe unit must not accept (FD frames taken as classic, FRESH=0
    DECREASE)."""

    def add_exc(self, api: str, exc: BaseException, example: str) -> None:
        key = (api, first_line(exc))
        e = self.exceptions.setdefault(key, {"n": 0, "where": _location(exc), "example": example})
        e["n"] += 1

    @property
    def n_exceptions(self) -> int:
        return sum(e["n"] for e in self.exceptions.values())


def _codec() -> Any:
    from abs_mj.can_bridge.dbc import Codec

    return Codec()


def _random_signals(codec: Any, name: str, rng: np.random.Generator) -> dict[str, float]:
    msg = codec.db.get_message_by_name(name)
    sig = {}
    for s in msg.signals:
        if s.name in ("COUNTER", "CHECKSUM"):
            continue
        lo, hi = float(s.minimum), float(s.maximum)
        if s.scale == 1 and s.offset == 0:
            sig[s.name] = int(rng.integers(int(lo), int(hi) + 1))
        else:
            r = rng.random()
            v = lo if r < 0.1 else hi if r < 0.2 else float(rng.uniform(lo, hi))
            sig[s.name] = round(v / s.scale) * s.scale
            sig[s.name] = min(max(sig[s.name], lo), hi)
    return sig


class FrameSource:
    """Random frames: (arbitration_id, data, extended, remote, error, fd) tuples."""

    def __init__(self, rng: np.random.Generator, mode: str) -> None:
        self.rng = rng
        self.mode = mode
        self.codec = _codec()
        self.names = [m.name for m in self.codec.db.messages]
        self.ids = sorted(self.codec.known_ids())
        self._count: dict[str, int] = {}

    def valid(
        self,
        name: str,
        sig: Mapping[str, float] | None = None,
        *,
        cs: int = 0,
        repeat: bool = False,
    ) -> bytes:
        c = self.codec.next_counter(name, repeat=repeat)
        return self.codec.encode(
            name,
            dict(sig) if sig is not None else _random_signals(self.codec, name, self.rng),
            counter=c,
            checksum_offset=cs,
        )

    def next(self) -> tuple[int, bytes, bool, bool, bool, bool]:
        rng, mode = self.rng, self.mode
        r = rng.random()
        ext = rem = err = fd = False
        if mode == "random":
            if r < 0.4:
                ident = int(self.ids[rng.integers(len(self.ids))])
            elif r < 0.8:
                ident = int(rng.integers(0, 0x800))
            else:
                ident, ext = int(rng.integers(0, 1 << 29)), True
            n = int(rng.choice([0, 1, 5, 6, 7, 8, 8, 8, 9, 12, 16, 20, 24, 32, 48, 64]))
            return ident, rng.integers(0, 256, n, dtype=np.uint8).tobytes(), ext, rem, err, n > 8
        name = self.names[int(rng.integers(len(self.names)))]
        ident = self.codec.frame_id(name)
        if mode == "valid":
            return ident, self.valid(name), ext, rem, err, fd
        if mode == "faulty":
            k = r
            if k < 0.3:
                return ident, self.valid(name, cs=int(rng.integers(1, 256))), ext, rem, err, fd
            if k < 0.6:
                return ident, self.valid(name, repeat=True), ext, rem, err, fd
            if name.startswith("BRAKE_CMD"):  # FRESH = 0 carrying DECREASE (and other odd flags)
                from abs_mj.can_bridge import dbc

                sig = _random_signals(self.codec, name, rng)
                sig.update(CMD_KIND=dbc.KIND_VALVE, VALVE_MODE=dbc.VALVE_DECREASE, FRESH=0)
                return ident, self.valid(name, sig), ext, rem, err, fd
            return ident, self.valid(name)[: int(rng.integers(0, 8))], ext, rem, err, fd
        if mode == "flags":
            data = self.valid(name)
            k = int(rng.integers(4))
            if k == 0:
                rem = True
            elif k == 1:
                err = True
            elif k == 2:
                fd = True  # an FD frame with the DBC length
            else:
                fd = True
                data = data + bytes(int(rng.choice([4, 8, 16, 56])))
            return ident, data, bool(rng.random() < 0.1), rem, err, fd
        raise ValueError(mode)


class Clock:
    """Node times: monotone steps, steps back, jumps, repeats, non-finite values."""

    def __init__(self, rng: np.random.Generator, mode: str) -> None:
        self.rng, self.mode, self.t = rng, mode, 0.0

    def next(self) -> float:
        rng = self.rng
        r = rng.random()
        if self.mode == "monotone" or r < 0.7:
            self.t += float(rng.choice([0.0, 0.0005, 0.0005, 0.001, 0.005, 0.01]))
            return self.t
        if self.mode == "back":
            self.t -= float(rng.choice([0.0005, 0.01, 0.1, 1.0, 100.0]))
        elif self.mode == "jump":
            self.t += float(rng.choice([0.2, 1.0, 100.0, 1e6, 1e12]))
        elif self.mode == "nonfinite":
            return float(rng.choice([math.nan, math.inf, -math.inf, 1e308, -1e308]))
        return self.t


@functools.lru_cache(maxsize=1)
def _controller_names() -> tuple[str, ...]:
    """The registered controllers that can run on a CAN node (the CAN path refuses the ones that
    need plant truth, so a node never holds one)."""
    from abs_mj import controllers

    return tuple(
        n
        for n in sorted(controllers.REGISTRY)
        if not getattr(controllers.make(n), "needs_truth", False)
    )


def _make_ctrl_node(name: str, wheel: str, bus: Any) -> Any:
    from abs_mj import controllers
    from abs_mj.can_bridge.config import ControllerNodeSettings
    from abs_mj.can_bridge.nodes import ControllerNode, Port

    codec = _codec()
    port = Port(codec, bus=bus, name=f"ctrl_{wheel}")
    return ControllerNode(
        bus,
        controllers.make(name),
        wheel=wheel,
        settings=ControllerNodeSettings(),
        codec=codec,
        port=port,
    )


def _make_hu(bus: Any, *, coordinator: bool, torque_gain: bool = True, scope: str = "wheel") -> Any:
    from abs_mj import controllers
    from abs_mj.can_bridge import dbc
    from abs_mj.can_bridge.config import ControllerNodeSettings, HydraulicUnitSettings
    from abs_mj.can_bridge.nodes import HydraulicUnitNode, Port

    coord = None
    if coordinator:
        kw = {"torque_gain_nm_per_pa": (1e-3,) * 4} if torque_gain else {}
        coord = controllers.make_coordinator("rule_based", **kw)
    codec = _codec()
    return HydraulicUnitNode(
        bus=bus,
        wheels=dbc.WHEEL_KEYS,
        port=Port(codec, bus=bus, name="hu"),
        settings=HydraulicUnitSettings(),
        view_settings=ControllerNodeSettings(),
        command_stale_s=[0.0075] * 4,
        coordinator=coord,
        fallback_scope=scope,
        nominal_radius_m=0.316,
    )


def _msg(ident: int, data: bytes, ext: bool, rem: bool, err: bool, fd: bool, t: float) -> Any:
    import can

    return can.Message(
        arbitration_id=ident,
        data=data,
        dlc=len(data),
        is_extended_id=ext,
        is_remote_frame=rem,
        is_error_frame=err,
        is_fd=fd,
        timestamp=t if math.isfinite(t) else 0.0,
        check=False,
    )


def _valid_msg(src: FrameSource, name: str, sig: Mapping[str, float], t: float) -> Any:
    """A well-formed classic frame of DBC message ``name`` with ``sig``, received at ``t``."""
    return _msg(src.codec.frame_id(name), src.valid(name, sig), False, False, False, False, t)


@dataclass
class FrameCase:
    category: str
    label: str
    seed: int
    n_frames: int
    frame_mode: str = "random"  # random, valid, faulty, flags
    clock_mode: str = "monotone"  # monotone, back, jump, nonfinite
    target: str = "all"  # all, hu_coord, bench, known_mixed_rear, known_negative_torque


def frame_cases(total: int = 100_000, seed: int = 0) -> dict[str, list[FrameCase]]:
    """Sequences of frames and times by category; ``total`` frames over the random categories."""
    plan = [
        ("random ids and payloads", "random", "monotone", "all", 0.25),
        ("DBC frames, random signals", "valid", "monotone", "all", 0.2),
        ("bad CRC / repeated counter / FRESH=0 DECREASE", "faulty", "monotone", "all", 0.15),
        ("remote, error and FD frames", "flags", "monotone", "all", 0.1),
        ("clock steps back", "valid", "back", "all", 0.1),
        ("clock jumps", "valid", "jump", "all", 0.1),
        ("non-finite times", "valid", "nonfinite", "all", 0.05),
        ("mixed command kinds at the unit", "valid", "monotone", "hu_coord", 0.05),
    ]
    cats: dict[str, list[FrameCase]] = {}
    per_seq = 1000
    k = 0
    for cat, fm, cm, target, share in plan:
        n = max(1, round(total * share / per_seq))
        for i in range(n):
            cats.setdefault(cat, []).append(
                FrameCase(
                    cat,
                    f"{cat} #{i} (seed {seed * 1000 + k})",
                    seed * 1000 + k,
                    per_seq,
                    fm,
                    cm,
                    target,
                )
            )
            k += 1
    cats["python-can virtual bus (Bench)"] = [
        FrameCase(
            "python-can virtual bus (Bench)",
            "bench",
            seed * 1000 + 999,
            2000,
            "random",
            "monotone",
            "bench",
        )
    ]
    cats["known: rear PressureDemand + TorqueDemand"] = [
        FrameCase(
            "known: rear PressureDemand + TorqueDemand",
            "rl PressureDemand, rr TorqueDemand",
            0,
            8,
            target="known_mixed_rear",
        )
    ]
    cats["known: negative TorqueDemand, clock back"] = [
        FrameCase(
            "known: negative TorqueDemand, clock back",
            "GMA armed at 1.0 s, then t steps back to 0.9 s",
            0,
            40,
            target="known_negative_torque",
        )
    ]
    return cats


def _cmd_sig(
    kind: int,
    *,
    mode: int = 0,
    bar: float = 0.0,
    nm: float = 0.0,
    fresh: int = 1,
    fallback: int = 0,
) -> dict[str, float]:
    return {
        "CMD_KIND": kind,
        "VALVE_MODE": mode,
        "ACTIVE": int(kind != 0),
        "FALLBACK": fallback,
        "FRESH": fresh,
        "PRESSURE_DEMAND": bar,
        "TORQUE_DEMAND": nm,
        "FAULT_CODE": 0,
        "SRC_COUNTER": 0,
    }


def _guard(
    stats: FrameStats, api: str, example: str, fn: Callable[..., Any], *args: Any, **kw: Any
) -> Any:
    stats.calls[api] += 1
    try:
        return fn(*args, **kw)
    except Exception as exc:  # noqa: BLE001  (counted: the nodes must not raise)
        stats.add_exc(api, exc, example)
        return None


def run_frame_case(fc: FrameCase, stats: FrameStats) -> None:
    """Feed one sequence to the nodes, counting every exception (and every swallowed one)."""
    from abs_mj.can_bridge import dbc
    from abs_mj.can_bridge.nodes import is_release

    rng = np.random.default_rng(fc.seed)
    if fc.target == "known_mixed_rear":
        src = FrameSource(rng, "valid")
        hu = _make_hu(_Queue(), coordinator=True)
        cmds = {
            "fl": _cmd_sig(dbc.KIND_VALVE, mode=dbc.VALVE_HOLD),
            "fr": _cmd_sig(dbc.KIND_VALVE, mode=dbc.VALVE_HOLD),
            "rl": _cmd_sig(dbc.KIND_PRESSURE, bar=40.0),
            "rr": _cmd_sig(dbc.KIND_TORQUE, nm=300.0),
        }
        t = 0.0
        for _ in range(2):
            for w, sig in cmds.items():
                name = dbc.command_message(w)
                hu.receive(_valid_msg(src, name, sig, t), t)
                stats.frames += 1
            _guard(stats, "HydraulicUnitNode.update", fc.label, hu.update, t, combine_due=True)
            t += 0.005
        stats.swallowed["HydraulicUnitNode.view"] += hu.view.counters["handler_error"]
        return
    if fc.target == "known_negative_torque":
        src = FrameSource(rng, "valid")
        hu = _make_hu(_Queue(), coordinator=True)
        # armed at 1.0 s (fl 120 bar, fr 0 bar), then the unit's clock steps back to 0.9 s
        times = [1.0 + 0.005 * i for i in range(20)] + [0.9 + 0.005 * i for i in range(20)]
        for t in times:
            for w in dbc.WHEEL_KEYS:
                name = dbc.command_message(w)
                sig = _cmd_sig(dbc.KIND_TORQUE, nm=1500.0 if w == "fl" else 100.0)
                hu.receive(_valid_msg(src, name, sig, t), t)
                pname = dbc.pressure_message(w)
                psig = {"WHEEL_PRESSURE": 120.0 if w == "fl" else 0.0, "MASTER_PRESSURE": 150.0}
                hu.receive(_valid_msg(src, pname, psig, t), t)
                stats.frames += 2
            _guard(stats, "HydraulicUnitNode.update", fc.label, hu.update, t, combine_due=True)
        stats.swallowed["HydraulicUnitNode.view"] += hu.view.counters["handler_error"]
        return
    if fc.target == "bench":
        from abs_mj.can_testing import Bench

        with Bench() as bench:
            node = _make_ctrl_node("rule_based", "fl", bench.node_bus())
            hu = _make_hu(bench.node_bus(), coordinator=True)
            src, clock = FrameSource(rng, "random"), Clock(rng, "monotone")
            for i in range(fc.n_frames):
                ident, data, ext, rem, err, fd = src.next()
                t = clock.next()
                bench.bus.send(_msg(ident, data, ext, rem, err, fd, t))
                stats.frames += 1
                if i % 4 == 0:
                    _guard(stats, "ControllerNode.poll", fc.label, node.poll, t)
                    _guard(stats, "HydraulicUnitNode.poll", fc.label, hu.poll, t)
                    _guard(stats, "ControllerNode.control", fc.label, node.control, t)
                    _guard(
                        stats,
                        "HydraulicUnitNode.update",
                        fc.label,
                        hu.update,
                        t,
                        combine_due=i % 8 == 0,
                    )
                    bench.read()
            stats.swallowed["ControllerNode.view"] += node.view.counters["handler_error"]
            stats.swallowed["HydraulicUnitNode.view"] += hu.view.counters["handler_error"]
        return

    from abs_mj.can_bridge.config import ControllerNodeSettings
    from abs_mj.can_bridge.nodes import BusView

    src, clock = FrameSource(rng, fc.frame_mode), Clock(rng, fc.clock_mode)
    names = _controller_names()
    wheel = dbc.WHEEL_KEYS[int(rng.integers(4))]
    ctrl_name = names[int(rng.integers(len(names)))]
    node = _guard(stats, "ControllerNode()", fc.label, _make_ctrl_node, ctrl_name, wheel, _Queue())
    coord = fc.target == "hu_coord" or rng.random() < 0.5
    hu = _make_hu(
        _Queue(),
        coordinator=coord,
        torque_gain=bool(rng.random() < 0.7),
        scope="all" if rng.random() < 0.5 else "wheel",
    )
    view = BusView(
        src.codec,
        wheels=dbc.WHEEL_KEYS,
        settings=ControllerNodeSettings(),
        listen=frozenset(src.names),
    )
    qview = _Queue()
    label = f"{fc.label}, controller {ctrl_name} on {wheel}, coordinator {coord}"
    for i in range(fc.n_frames):
        if fc.target == "hu_coord":  # every wheel's command kind at random, as valid frames
            w = dbc.WHEEL_KEYS[i % 4]
            name = dbc.command_message(w)
            kind = int(rng.integers(0, 4))
            sig = _cmd_sig(
                kind,
                mode=int(rng.integers(0, 3)),
                bar=float(rng.uniform(0, 200)),
                nm=float(rng.uniform(0, 3000)),
                fresh=int(rng.random() < 0.8),
            )
            ident, data, ext, rem, err, fd = (
                src.codec.frame_id(name),
                src.valid(name, sig),
                False,
                False,
                False,
                False,
            )
            if i % 8 == 0:
                pname = dbc.pressure_message(w)
                psig = _random_signals(src.codec, pname, rng)
                hu.receive(_valid_msg(src, pname, psig, clock.t), clock.t)
        else:
            ident, data, ext, rem, err, fd = src.next()
        t = clock.next()
        m = _msg(ident, data, ext, rem, err, fd, t)
        stats.frames += 1
        ex = f"{label}: frame {i} id 0x{ident:x} len {len(data)} t={t!r}"
        if node is not None:
            _guard(stats, "ControllerNode.receive", ex, node.receive, m, t)
        _guard(stats, "HydraulicUnitNode.receive", ex, hu.receive, m, t)
        acc = _guard(
            stats,
            "BusView.feed",
            ex,
            view.feed,
            ident,
            data,
            t,
            is_extended_id=ext,
            is_remote_frame=rem,
            is_error_frame=err,
            is_fd=fd,
        )
        if acc and fd:
            stats.findings["FD frame accepted as classic (BusView.feed)"] += 1
        qview.put(m)
        if i % 3 == 0:
            _guard(stats, "BusView.drain", ex, view.drain, qview, t)
        if node is not None and i % 2 == 0:
            node.bus.put(_msg(ident, data, ext, rem, err, fd, t))
            _guard(stats, "ControllerNode.poll", ex, node.poll, t)
            _guard(stats, "ControllerNode.control", ex, node.control, t)
        if i % 2 == 1:
            _guard(
                stats,
                "HydraulicUnitNode.update",
                ex,
                hu.update,
                t,
                combine_due=bool(rng.random() < 0.5),
            )
        if i % 50 == 0:
            hu.bus.put(m)
            _guard(stats, "HydraulicUnitNode.poll", ex, hu.poll, t)
    for w in dbc.WHEEL_KEYS:
        st = hu.view.commands[w]
        if (
            st is not None
            and not st.fresh
            and is_release(st.command)
            and is_release(hu.applied[dbc.WHEEL_KEYS.index(w)])
        ):
            stats.findings["FRESH=0 DECREASE applied by the unit at the end of a sequence"] += 1
    if node is not None:
        stats.swallowed["ControllerNode.view"] += node.view.counters["handler_error"]
    stats.swallowed["HydraulicUnitNode.view"] += hu.view.counters["handler_error"]
    stats.swallowed["BusView"] += view.counters["handler_error"]


# ------------------------------------------------------------------------------------------------
# one case through every command
# ------------------------------------------------------------------------------------------------


def run_scenario_case(case: Case, tmp: Path) -> list[Outcome]:
    path = case.make(tmp)
    old = os.getcwd()
    os.chdir(tmp)  # relative [can] log files, MUJOCO_LOG.TXT and runs/ stay in the case's folder
    try:
        return [
            run_command(cmd, argv, expect=case.expect, input_path=path)
            for cmd, argv in scenario_commands(path)
        ]
    finally:
        os.chdir(old)


def run_log_case(case: Case, tmp: Path, good: Path) -> list[Outcome]:
    path = case.make(tmp)
    out = []
    old = os.getcwd()
    os.chdir(tmp)
    try:
        for cmd, argv in log_commands(path, good, tmp / "report"):
            o = run_command(cmd, argv, expect=case.expect, input_path=path)
            judge_log(cmd, o, case)
            out.append(o)
    finally:
        os.chdir(old)
    return out


@dataclass
class Tally:
    """Inputs and problems: counts per category, and per (command, exception, message) with one
    example input each."""

    inputs: Counter = field(default_factory=Counter)
    runs: Counter = field(default_factory=Counter)
    tracebacks: Counter = field(default_factory=Counter)
    flags: Counter = field(default_factory=Counter)
    groups: dict[tuple[str, str, str], dict[str, Any]] = field(default_factory=dict)
    flag_groups: dict[tuple[str, str, str], dict[str, Any]] = field(default_factory=dict)
    codes: Counter = field(default_factory=Counter)

    def add(self, case: Case, outcomes: list[Outcome], tmp: Path) -> None:
        self.inputs[(case.kind, case.category)] += 1
        for o in outcomes:
            self.runs[(case.kind, case.category)] += 1
            self.codes[(case.kind, o.command, o.code)] += 1
            for p in o.problems:
                if p == "traceback":
                    self.tracebacks[(case.kind, case.category)] += 1
                    key = (
                        o.command,
                        first_line(o.exc, tmp)
                        if o.exc is not None
                        else o.stderr.strip().splitlines()[0][:140],
                        o.where,
                    )
                    g = self.groups.setdefault(
                        key,
                        {
                            "n": 0,
                            "example": f"[{case.category}] {case.label}",
                            "categories": Counter(),
                        },
                    )
                    g["n"] += 1
                    g["categories"][case.category] += 1
                else:
                    self.flags[(case.kind, case.category, p)] += 1
                    err = o.stderr.strip().replace(str(tmp), "<tmp>")
                    key = (o.command, p, case.category)
                    g = self.flag_groups.setdefault(
                        key, {"n": 0, "example": case.label, "message": err[:300]}
                    )
                    g["n"] += 1

    def category_tracebacks(self, kind: str, category: str) -> int:
        return self.tracebacks[(kind, category)]


def spread(cases: list, n: int | None) -> list:
    """n cases spread evenly over a category (its first, its last and between); all of them when
    n is None."""
    if n is None or n >= len(cases):
        return list(cases)
    idx = sorted({round(i * (len(cases) - 1) / max(1, n - 1)) for i in range(n)})
    return [cases[i] for i in idx]
