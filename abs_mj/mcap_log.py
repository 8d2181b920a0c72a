"""MCAP run logs: one file per run, readable by Foxglove, the ``mcap`` library and python-can.

:class:`McapLogger` is a :class:`abs_mj.sim.RunObserver`: pass it to ``Simulation(scenario,
observers=[logger])`` (the CLI's ``abs-mj run`` does, by default). It taps the run and never steers
it. Every message is JSON with a declared JSON Schema (so Foxglove plots every numeric field as
``/topic.field`` with no set-up) and carries the simulation time as its log and publish time, in
integer nanoseconds. Several signals share one message per tick.

Channels (topic -> schema name; see :data:`TOPICS`)::

    /vehicle              abs_mj.VehicleState     every log period: position, velocity, attitude,
                                                  yaw rate, accelerations, master pressure
    /wheels               abs_mj.WheelStates      every log period, one object per wheel ("fl", ...):
                                                  speeds, slips, slip angle, friction used, Fx Fy Fz,
                                                  pressure, torque, valve mode, lock flag, surface
    /tf                   foxglove.FrameTransform world -> chassis (the car's pose)
    /tf/wheels            foxglove.FrameTransforms world -> wheel_fl, ... (wheel poses, with spin)
    /scene                foxglove.SceneUpdate    once: boxes and cylinders of the car, frame-locked
                                                  to the transforms, and the road's friction zones
    /controller           abs_mj.ControlStep      every control instant: what each controller saw
                                                  (its WheelMeasurement) and the command that went
                                                  to the hydraulic unit (for open-loop replay)
    /controller/internals abs_mj.ControllerInternals  every control instant, from
                                                  ``control.internals()`` (schema from the first)
    /can                  abs_mj.CanFrame         raw CAN frames (id, data, sim time, direction),
                                                  when the control path has ``frame_listeners``
    /events               abs_mj.Event            brake onset, standstill, errors, faults,
                                                  fallbacks (from the run) and lock start / end
                                                  (derived here, ``derived: true``)
    /log                  foxglove.Log            the same events for Foxglove's Log panel
    /metrics              abs_mj.RunMetrics       once, at the end: the run's metrics and energy
    /qpos                 abs_mj.QPos             MuJoCo qpos every ``qpos_period_s`` (compact:
                                                  enough to render frames of the run afterwards)

Metadata records ``abs_mj.run`` (scenario name, seed, wheels, periods, control path),
``abs_mj.versions`` (abs-mj, mujoco, numpy, python, mcap, python-can, platform) and, at the end,
``abs_mj.result``; attachments ``scenario.json`` (``Scenario.to_mapping()``, re-loadable with
``Scenario.from_mapping``) and ``model.xml`` (the vehicle's MJCF file). The log alone is enough to
rerun the scenario (``abs-mj replay RUN.mcap --rerun``).

Crash safety: the writer is chunked (:data:`DEFAULT_CHUNK_SIZE` bytes of messages a chunk, zstd) and
writes straight to the operating system (no user-space buffer), so a run that crashes or is killed
leaves a file readable up to its last complete chunk. :func:`read_run` reads files sequentially and
raises :class:`TruncatedLogError` / :class:`CorruptLogError` (naming the file, what is wrong and
what could still be read, with the readable part in ``exc.partial``) unless ``allow_truncated``.

python-can: :class:`McapCanWriter` and :class:`McapCanReader` are a ``can.io`` writer and reader for
``.mcap`` files (CAN frames on ``/can``, schema ``abs_mj.CanFrame``), to be registered as the
``can.io.message_writer`` / ``can.io.message_reader`` entry points, so ``can.Logger("x.mcap")``,
``can.LogReader("x.mcap")``, ``python -m can.logger`` and ``python -m can.player`` handle them.
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import hashlib
import io
import json
import math
import operator
import os
import platform
import struct
import sys
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from struct import error as struct_error
from typing import IO, Any

import can
import can.io.generic
import mcap
import mujoco
import numpy as np
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.data_stream import RecordBuilder
from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          MessageIndex, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.stream_reader import StreamReader, get_chunk_data_stream
from mcap.writer import CompressionType

import abs_mj
from abs_mj.errors import AbsMjError

__all__ = [
    "CorruptLogError", "DEFAULT_CHUNK_SIZE", "LogFileError", "McapCanReader", "McapCanWriter", "McapLogger",
    "RunLog", "TOPICS", "TruncatedLogError", "decode_command", "decode_measurement", "encode_command",
    "encode_measurement", "read_run", "software_versions",
]

FORMAT_VERSION = "1"
DEFAULT_CHUNK_SIZE = 256 * 1024
"""Uncompressed bytes of messages per chunk: about 0.1 s of a full-car run at the default 1 ms log
period, so a crash loses at most that much."""
ZSTD_LEVEL = 1
"""zstd level of the chunks. Measured on full-car run logs, level 1 compresses about 35 % faster than
zstandard's default level 3 (which mcap's Writer uses) and its chunks come out about 10 % smaller;
every reader decodes any level."""

# -- schemas -------------------------------------------------------------------------------------------

NUM = {"type": "number"}
INT = {"type": "integer"}
STR = {"type": "string"}
BOOL = {"type": "boolean"}


def _obj(props: Mapping[str, Any], *, title: str | None = None, description: str | None = None,
         required: Sequence[str] | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {"type": "object", "properties": dict(props)}
    if title:
        out["title"] = title
    if description:
        out["description"] = description
    if required is not None:
        out["required"] = list(required)
    return out


def _arr(items: Mapping[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": dict(items)}


# Foxglove's well-known schemas, fields as Foxglove defines them (foxglove-sdk schemas/jsonschema).
TIME = _obj({"sec": {"type": "integer", "minimum": 0},
             "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}, title="time")
DURATION = _obj({"sec": INT, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}, title="duration")
VECTOR3 = _obj({"x": NUM, "y": NUM, "z": NUM}, title="foxglove.Vector3", required=("x", "y", "z"))
QUATERNION = _obj({"x": NUM, "y": NUM, "z": NUM, "w": NUM}, title="foxglove.Quaternion",
                  required=("x", "y", "z", "w"))
COLOR = _obj({"r": NUM, "g": NUM, "b": NUM, "a": NUM}, title="foxglove.Color", required=("r", "g", "b", "a"))
POSE = _obj({"position": VECTOR3, "orientation": QUATERNION}, title="foxglove.Pose",
            required=("position", "orientation"))
FRAME_TRANSFORM = _obj(
    {"timestamp": TIME, "parent_frame_id": STR, "child_frame_id": STR, "translation": VECTOR3,
     "rotation": QUATERNION},
    title="foxglove.FrameTransform", description="A transform between two reference frames in 3D space",
    required=("timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"))
FRAME_TRANSFORMS = _obj({"transforms": _arr(FRAME_TRANSFORM)}, title="foxglove.FrameTransforms",
                        description="An array of FrameTransform messages", required=("transforms",))
LOG_LEVELS = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}
LOG = _obj(
    {"timestamp": TIME,
     "level": {"title": "foxglove.LogLevel", "oneOf": [
         {"title": t, "const": c} for t, c in
         (("UNKNOWN", 0), ("DEBUG", 1), ("INFO", 2), ("WARNING", 3), ("ERROR", 4), ("FATAL", 5))]},
     "message": STR, "name": STR, "file": STR, "line": {"type": "integer", "minimum": 0}},
    title="foxglove.Log", description="A log message",
    required=("timestamp", "level", "message", "name", "file", "line"))
CUBE = _obj({"pose": POSE, "size": VECTOR3, "color": COLOR}, title="foxglove.CubePrimitive",
            required=("pose", "size", "color"))
CYLINDER = _obj({"pose": POSE, "size": VECTOR3, "bottom_scale": NUM, "top_scale": NUM, "color": COLOR},
                title="foxglove.CylinderPrimitive", required=("pose", "size", "bottom_scale", "top_scale", "color"))
SPHERE = _obj({"pose": POSE, "size": VECTOR3, "color": COLOR}, title="foxglove.SpherePrimitive",
              required=("pose", "size", "color"))
KEY_VALUE = _obj({"key": STR, "value": STR}, title="foxglove.KeyValuePair", required=("key", "value"))
SCENE_ENTITY = _obj(
    {"timestamp": TIME, "frame_id": STR, "id": STR, "lifetime": DURATION, "frame_locked": BOOL,
     "metadata": _arr(KEY_VALUE), "cubes": _arr(CUBE), "cylinders": _arr(CYLINDER), "spheres": _arr(SPHERE)},
    title="foxglove.SceneEntity", required=("timestamp", "frame_id", "id", "lifetime", "frame_locked"))
SCENE_UPDATE = _obj({"deletions": _arr(_obj({"timestamp": TIME, "type": INT, "id": STR})),
                     "entities": _arr(SCENE_ENTITY)},
                    title="foxglove.SceneUpdate", description="An update to the entities displayed in a 3D scene",
                    required=("deletions", "entities"))

VEHICLE_FIELDS: dict[str, str] = {
    "t_s": "sim time of the state [s]",
    "x_m": "CG position x (world) [m]", "y_m": "CG position y (world, left) [m]", "z_m": "CG height [m]",
    "vx_mps": "CG velocity x (world) [m/s]", "vy_mps": "CG velocity y (world) [m/s]",
    "speed_mps": "ground speed [m/s]",
    "yaw_rad": "yaw [rad]", "pitch_rad": "pitch [rad]", "roll_rad": "roll [rad]",
    "yaw_rate_radps": "yaw rate [rad/s]",
    "ax_mps2": "longitudinal acceleration in the body heading [m/s^2]",
    "steering_wheel_deg": "steering-wheel angle [deg]",
    "ay_mps2": "lateral acceleration in the body frame [m/s^2]",
    "master_pressure_pa": "master-cylinder pressure [Pa]",
}
RECORDER_WHEEL_FIELDS = ("omega_radps", "wheel_speed_mps", "radius_m", "slip_x", "slip_y", "fx_n", "fy_n",
                         "fz_n", "mu_used", "pressure_pa", "torque_nm", "surface")
WHEEL_FIELDS: dict[str, tuple[dict[str, Any], str]] = {
    "omega_radps": (NUM, "wheel spin speed [rad/s]"),
    "circ_speed_mps": (NUM, "circumferential speed omega * rolling radius [m/s]"),
    "wheel_speed_mps": (NUM, "ground speed of the wheel centre [m/s]"),
    "radius_m": (NUM, "loaded rolling radius [m]"),
    "slip_x": (NUM, "longitudinal slip [-] (1 = locked)"),
    "slip_y": (NUM, "lateral slip [-]"),
    "slip_angle_rad": (NUM, "slip angle atan(slip_y) [rad]"),
    "mu_used": (NUM, "friction used sqrt(Fx^2 + Fy^2) / Fz [-]"),
    "fx_n": (NUM, "longitudinal tyre force [N]"), "fy_n": (NUM, "lateral tyre force [N]"),
    "fz_n": (NUM, "vertical tyre force [N]"),
    "pressure_pa": (NUM, "wheel-cylinder pressure [Pa]"), "torque_nm": (NUM, "brake torque [N m]"),
    "valve_mode": (INT, "hydraulic valve mode: -1 decrease, 0 hold, 1 increase"),
    "locked": (INT, "1 while slip_x > metrics.lock_slip above metrics.lock_min_speed_kmh"),
    "surface": (INT, "index of the road surface under the wheel (road.friction.surfaces)"),
}
COMMAND_KINDS = ("driver", "pressure", "torque", "valve")  # codes 0..3, as abs_mj.brakes encodes them
MEASUREMENT_FIELDS: tuple[tuple[str, bool], ...] = ()  # (name, optional) of WheelMeasurement, set below


def _recorder_fields() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(scalar, per-wheel) signal names the run loop records (abs_mj.sim._Recorder)."""
    from abs_mj import sim
    rec = getattr(sim, "_Recorder", None)
    return (tuple(getattr(rec, "SCALARS", ())), tuple(getattr(rec, "WHEEL", ())))


def _vehicle_keys() -> list[str]:
    return list(_recorder_fields()[0]) + ["ay_mps2", "master_pressure_pa"]


def _wheel_keys() -> list[str]:
    """WHEEL_FIELDS, then any per-wheel signal the recorder has that WHEEL_FIELDS does not know."""
    return list(WHEEL_FIELDS) + [k for k in _recorder_fields()[1] if k not in WHEEL_FIELDS]


def _vehicle_schema() -> dict[str, Any]:
    return _obj({k: {**NUM, "description": VEHICLE_FIELDS.get(k, "recorded signal")} for k in _vehicle_keys()},
                title="abs_mj.VehicleState", description="Vehicle state at one log instant (SI units)")


def _wheel_schema() -> dict[str, Any]:
    return _obj({k: {**WHEEL_FIELDS.get(k, (NUM, "recorded signal"))[0],
                     "description": WHEEL_FIELDS.get(k, (NUM, "recorded signal"))[1]} for k in _wheel_keys()})


def _wheels_schema(wheels: Sequence[str]) -> dict[str, Any]:
    props: dict[str, Any] = {"t_s": {**NUM, "description": "sim time of the state [s]"}}
    props.update({w: _wheel_schema() for w in wheels})
    return _obj(props, title="abs_mj.WheelStates", description="Per-wheel state at one log instant")


def _control_schema(wheels: Sequence[str]) -> dict[str, Any]:
    per = {name: ({**NUM} if not opt else {"type": ["number", "null"]}) for name, opt in _measurement_fields()
           if name != "wheel"}
    per.update(stepped=INT, due=INT, command=STR, command_kind=INT, command_value=NUM)
    props: dict[str, Any] = {"t_s": NUM}
    props.update({w: _obj(per) for w in wheels})
    return _obj(props, title="abs_mj.ControlStep",
                description="One control instant: each wheel's WheelMeasurement (absent where its controller "
                            "was not stepped: stepped 0), whether it was due, and the command sent to the hydraulic unit (command_kind: 0 driver, "
                            "1 pressure [Pa], 2 torque [N m], 3 valve mode)")


CAN_FRAME = _obj(
    {"t_s": {**NUM, "description": "time stamp [s]"}, "arbitration_id": INT, "is_extended_id": BOOL,
     "dlc": INT, "data": _arr({"type": "integer", "minimum": 0, "maximum": 255}), "data_hex": STR,
     "direction": STR, "channel": STR, "is_remote_frame": BOOL, "is_error_frame": BOOL, "is_fd": BOOL,
     "bitrate_switch": BOOL, "error_state_indicator": BOOL},
    title="abs_mj.CanFrame", description="One raw CAN frame", required=("t_s", "arbitration_id", "data"))
EVENT = _obj({"t_s": NUM, "name": STR, "detail": STR, "wheel": STR, "derived": BOOL},
             title="abs_mj.Event", description="A run event (derived: added by the logger, not the run)")
QPOS = _obj({"t_s": NUM, "qpos": _arr(NUM)}, title="abs_mj.QPos", description="MuJoCo generalised positions")
METRICS = _obj({"metrics": {"type": "object"}, "energy_j": {"type": "object"}, "error": {"type": ["string", "null"]},
                "events": {"type": "array"}},
               title="abs_mj.RunMetrics", description="The run's metrics at its end")

TOPICS: dict[str, str] = {
    "/vehicle": "abs_mj.VehicleState",
    "/wheels": "abs_mj.WheelStates",
    "/tf": "foxglove.FrameTransform",
    "/tf/wheels": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/controller": "abs_mj.ControlStep",
    "/controller/internals": "abs_mj.ControllerInternals",
    "/can": "abs_mj.CanFrame",
    "/events": "abs_mj.Event",
    "/log": "foxglove.Log",
    "/metrics": "abs_mj.RunMetrics",
    "/qpos": "abs_mj.QPos",
}


# -- errors ----------------------------------------------------------------------------------------------

class LogFileError(AbsMjError, ValueError):
    """An MCAP run log cannot be read completely. ``partial`` holds what could be read (a RunLog or None)."""

    def __init__(self, path: str, problem: str, partial: "RunLog | None" = None) -> None:
        self.path = path
        self.problem = problem
        self.partial = partial
        readable = partial.describe() if partial is not None else "nothing"
        hint = "; read_run(..., allow_truncated=True) returns it" if partial is not None and partial.n_messages else ""
        super().__init__(f"{path}: {problem}; still readable: {readable}{hint}")


class TruncatedLogError(LogFileError):
    """The file ends early (crash, kill or copy cut short): no footer, or a record cut off."""


class CorruptLogError(LogFileError):
    """The file holds damaged data (bad magic, CRC mismatch, undecodable record or message)."""


# -- small helpers -----------------------------------------------------------------------------------------

def _ns(t_s: float) -> int:
    """Sim seconds -> integer nanoseconds (MCAP times); clamped at 0 (MCAP times are unsigned)."""
    return max(0, int(round(t_s * 1e9)))


def _stamp(ns: int) -> dict[str, int]:
    sec, nsec = divmod(ns, 1_000_000_000)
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


# Fast path for messages of a fixed shape: a %-format string of the text dumps writes, with %r in place
# of each leaf. For Python floats, ints and None, %r writes what json writes (float.__repr__,
# int.__repr__; None -> "None", replaced by "null" afterwards), so the filled template is dumps' text as
# long as no float is NaN or infinite; those show as "nan" / "inf" in the text (the template's own text
# holds neither), and such a message is encoded by dumps instead. tests/test_mcap_speed.py checks it.
_HOLE = "\x00"  # a leaf in a shape passed to _json_template
_HOLE_JSON = '"\\u0000"'  # ... as json writes it
_LEAF_TYPES = frozenset((float, int, type(None)))  # exact types only: not bool, numpy scalars, enums


def _count_holes(shape: Any) -> int:
    """Number of _HOLE leaves in a shape (nested dicts, lists, tuples and scalars)."""
    if isinstance(shape, dict):
        return sum(_count_holes(v) for v in shape.values())
    if isinstance(shape, (list, tuple)):
        return sum(_count_holes(v) for v in shape)
    return shape == _HOLE


def _json_template(shape: Any) -> str | None:
    """%-format string of dumps(shape) with %r for each _HOLE leaf (in dumps' order), or None where the
    text could not be checked after filling (it already holds "nan", "inf" or "None", or a key that
    encodes like a hole)."""
    text = _dumps(shape)
    if "nan" in text or "inf" in text or "None" in text or text.count(_HOLE_JSON) != _count_holes(shape):
        return None
    return text.replace("%", "%%").replace(_HOLE_JSON, "%r")


def _plain(v: Any) -> Any:
    # json writes a float subclass (numpy.float64) as float.__repr__ does: as the plain float it holds
    return float.__float__(v) if isinstance(v, float) else v


def _fill(template: str, values: tuple) -> str | None:
    """The template filled with values (floats, ints, None), as dumps would write it; None if a value is
    of another type or not finite (write the message with dumps then)."""
    if not _LEAF_TYPES.issuperset(map(type, values)):
        values = tuple([v if type(v) in _LEAF_TYPES else _plain(v) for v in values])
        if not _LEAF_TYPES.issuperset(map(type, values)):
            return None
    text = template % values
    if "nan" in text or "inf" in text:
        return None
    return text.replace("None", "null") if "None" in text else text


def software_versions() -> dict[str, str]:
    import numpy
    return {"abs_mj": abs_mj.__version__, "mujoco": mujoco.__version__, "numpy": numpy.__version__,
            "python": platform.python_version(), "mcap": getattr(mcap, "__version__", "?"),
            "python_can": can.__version__, "platform": platform.platform(), "machine": platform.machine()}


def _measurement_fields() -> tuple[tuple[str, bool], ...]:
    global MEASUREMENT_FIELDS
    if not MEASUREMENT_FIELDS:
        from abs_mj.controllers.base import WheelMeasurement
        MEASUREMENT_FIELDS = tuple((f.name, "None" in str(f.type)) for f in dataclasses.fields(WheelMeasurement))
    return MEASUREMENT_FIELDS


def encode_measurement(m: Any) -> dict[str, Any]:
    """A WheelMeasurement as a JSON-able mapping (NaN -> null, None -> null)."""
    return {name: getattr(m, name) for name, _ in _measurement_fields() if name != "wheel"}


def decode_measurement(d: Mapping[str, Any], wheel: str) -> Any:
    """Inverse of encode_measurement: null is None for optional fields and NaN for the others."""
    from abs_mj.controllers.base import WheelMeasurement
    kw: dict[str, Any] = {"wheel": wheel}
    for name, optional in _measurement_fields():
        if name == "wheel" or name not in d:
            continue
        v = d[name]
        kw[name] = (None if optional else math.nan) if v is None else v
    return WheelMeasurement(**kw)


@functools.cache
def _command_classes() -> tuple[type, type, type, type]:
    from abs_mj.brakes import PressureDemand, TorqueDemand, ValveCommand, ValveMode
    return PressureDemand, TorqueDemand, ValveCommand, ValveMode


def encode_command(c: Any) -> tuple[int, float]:
    """(kind code, value): 0 driver (None), 1 pressure [Pa], 2 torque [N m], 3 valve mode (int)."""
    if c is None:
        return 0, 0.0
    PressureDemand, TorqueDemand, ValveCommand, ValveMode = _command_classes()  # once: 4 calls a step
    t = type(c)
    if t is PressureDemand:
        return 1, c.pressure_pa
    if t is TorqueDemand:
        return 2, c.torque_nm
    if t is ValveCommand:
        return 3, float(int(c.mode))
    if isinstance(c, ValveMode):
        return 3, float(int(c))
    raise TypeError(f"cannot log brake command {c!r}")


def decode_command(kind: int, value: float) -> Any:
    from abs_mj.brakes import PressureDemand, TorqueDemand, ValveCommand, ValveMode
    if kind == 0:
        return None
    if kind == 1:
        return PressureDemand(pressure_pa=value)
    if kind == 2:
        return TorqueDemand(torque_nm=value)
    if kind == 3:
        return ValveCommand(ValveMode(int(value)))
    raise ValueError(f"unknown command kind {kind!r}")


class _DirectFile:
    """Write-through binary file for the MCAP writer: no user-space buffer, so every chunk the writer
    finishes is in the operating system's hands at once (it survives a crash or kill of the process).
    Not a RawIOBase on purpose: mcap's Writer would wrap one in a BufferedWriter."""

    def __init__(self, path: str | os.PathLike) -> None:
        self._f = open(path, "wb", buffering=0)
        self._pos = 0

    def write(self, b: bytes) -> int:
        view = memoryview(b)
        while view:
            n = self._f.write(view)
            view = view[n:]
        self._pos += len(b)
        return len(b)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._f.close()

    @property
    def closed(self) -> bool:
        return self._f.closed


_MCAP_MAGIC = b"\x89MCAP0\r\n"
_MESSAGE_HEAD = struct.Struct("<BQHIQQ").pack  # opcode, record length, channel, sequence, log time, publish time
_OP_MESSAGE = int(Opcode.MESSAGE)


class _ChunkedWriter:
    """A chunked MCAP writer producing the bytes ``mcap.writer.Writer`` produces for the same calls
    (its defaults: every index, schemas and channels repeated in the summary, statistics, summary
    offsets, summary CRC, no data-section CRC), with a cheap message path.

    mcap's ``Writer.add_message`` costs about 4 us a message (a Message dataclass, a dozen small calls,
    nine struct.pack's into a BytesIO): as much as building most payloads. Here a message is one
    struct.pack appended to a bytearray and a chunk's message index of a channel one struct.pack.
    Rare records (schemas, channels, metadata, attachments, chunks, the summary) are written with
    mcap's own record classes. The zstd level is a parameter (mcap's Writer uses zstandard's default,
    3). tests/test_mcap_speed.py checks the output byte for byte against mcap's Writer.
    """

    def __init__(self, stream: Any, *, chunk_size: int, compression: CompressionType, zstd_level: int = 3) -> None:
        if isinstance(stream, io.RawIOBase):  # as mcap's Writer does
            stream = io.BufferedWriter(stream)
        self._stream = stream
        self._chunk_size = chunk_size
        if compression == CompressionType.ZSTD:
            import zstandard
            self._compression, self._compress = "zstd", zstandard.ZstdCompressor(level=zstd_level).compress
        elif compression == CompressionType.LZ4:
            import lz4.frame
            self._compression, self._compress = "lz4", lz4.frame.compress
        else:
            self._compression, self._compress = "", None
        self._rb = RecordBuilder()  # records outside chunks, written out at once
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        # statistics, brought up to date chunk by chunk
        self._counts: dict[int, int] = {}  # messages per channel, in order of each channel's first
        self._n_messages = self._n_chunks = self._n_attachments = self._n_metadata = 0
        self._t_start = self._t_end = 0
        # the open chunk: its records, and per channel [log time, offset, log time, offset, ...] of its
        # messages (the message index; the chunk's times and counts are taken from it when it is full)
        self._chunk = bytearray()
        self._index: dict[int, list[int]] = {}

    # -- records outside chunks ----------------------------------------------------------------------
    def _flush(self) -> None:
        data = self._rb.end()
        if data:
            self._stream.write(data)

    def start(self, profile: str = "", library: str = "") -> None:
        self._stream.write(_MCAP_MAGIC)
        Header(profile, library).write(self._rb)
        self._flush()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset = self._stream.tell()
        self._n_metadata += 1
        Metadata(name=name, metadata=data).write(self._rb)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=self._rb.count, name=name))
        self._flush()

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str, data: bytes) -> None:
        offset = self._stream.tell()
        self._n_attachments += 1
        Attachment(create_time=create_time, log_time=log_time, name=name, media_type=media_type,
                   data=data).write(self._rb)
        self._attachment_indexes.append(AttachmentIndex(
            offset=offset, length=self._rb.count, create_time=create_time, log_time=log_time,
            data_size=len(data), name=name, media_type=media_type))
        self._flush()

    # -- records inside chunks -----------------------------------------------------------------------
    def _to_chunk(self, record: Any) -> None:
        rb = RecordBuilder()
        record.write(rb)
        self._chunk += rb.end()
        if len(self._chunk) > self._chunk_size:
            self._finish_chunk()

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        self._schemas[sid] = schema = Schema(id=sid, data=data, encoding=encoding, name=name)
        self._to_chunk(schema)
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        cid = len(self._channels) + 1
        self._channels[cid] = channel = Channel(id=cid, topic=topic, message_encoding=message_encoding,
                                                schema_id=schema_id, metadata=dict(metadata or {}))
        self._to_chunk(channel)
        return cid

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index += (log_time, len(chunk))
        chunk += _MESSAGE_HEAD(_OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time, publish_time)
        chunk += data
        if len(chunk) > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        """The open chunk, compressed, then its message indexes (one per channel)."""
        if not self._index:  # no messages (mcap's Writer writes no chunk then either)
            return
        t0 = min(min(rec[0::2]) for rec in self._index.values())
        t1 = max(max(rec[0::2]) for rec in self._index.values())
        self._t_start = min(t0, self._t_start) if self._n_messages else t0
        self._t_end = max(t1, self._t_end)
        for cid, rec in self._index.items():
            self._counts[cid] = self._counts.get(cid, 0) + len(rec) // 2
            self._n_messages += len(rec) // 2
        self._n_chunks += 1
        data = self._chunk  # not copied: a new bytearray takes the next chunk
        packed = self._compress(data) if self._compress is not None else data
        chunk = Chunk(compression=self._compression, data=packed, message_start_time=t0, message_end_time=t1,
                      uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data))
        start = self._stream.tell()
        chunk.write(self._rb)
        length = self._rb.count
        self._flush()
        at = start + length
        offsets: dict[int, int] = {}
        parts = []
        for cid, rec in self._index.items():
            offsets[cid] = at
            n = len(rec)
            parts.append(struct.pack(f"<BQHI{n}Q", Opcode.MESSAGE_INDEX, 6 + 8 * n, cid, 8 * n, *rec))
            at += 15 + 8 * n
        indexes = b"".join(parts)
        self._stream.write(indexes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=start, chunk_length=length,
            message_index_offsets=offsets, message_index_length=len(indexes), compression=self._compression,
            compressed_size=len(packed), uncompressed_size=len(data)))
        self._chunk = bytearray()
        self._index = {}

    # -- the end ---------------------------------------------------------------------------------------
    def finish(self) -> None:
        """Data End, the summary (as mcap's Writer orders it) and the footer; the stream stays open."""
        self._finish_chunk()
        DataEnd(0).write(self._rb)
        self._flush()
        summary_start = self._stream.tell()
        sb = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: Iterable[Any]) -> None:
            begin = sb.count
            for r in records:
                r.write(sb)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=sb.count - begin))

        stats = Statistics(attachment_count=self._n_attachments, channel_count=len(self._channels),
                           channel_message_counts=self._counts, chunk_count=self._n_chunks,
                           message_count=self._n_messages, metadata_count=self._n_metadata,
                           message_start_time=self._t_start, message_end_time=self._t_end,
                           schema_count=len(self._schemas))
        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, self._attachment_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offset_start = summary_start + sb.count
        for o in offsets:
            o.write(sb)
        summary = sb.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start if summary else 0, offset_start),
                         zlib.crc32(summary))
        self._stream.write(summary)
        Footer(summary_start=summary_start if summary else 0, summary_offset_start=offset_start,
               summary_crc=crc).write(self._rb)
        self._flush()
        self._stream.write(_MCAP_MAGIC)


class _JsonMcap:
    """An MCAP writer of JSON messages with JSON-Schema channels."""

    def __init__(self, out: str | os.PathLike | IO[bytes], *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "zstd", library: str | None = None) -> None:
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in comp:
            raise ValueError(f"compression must be one of {sorted(comp)}, got {compression!r}")
        if isinstance(out, (str, os.PathLike)):
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            self.stream: Any = _DirectFile(out)
            self._own = True
            self.name = str(out)
        else:
            self.stream = out
            self._own = False
            self.name = getattr(out, "name", "<stream>")
        self.writer = _ChunkedWriter(self.stream, chunk_size=chunk_size, compression=comp[compression],
                                     zstd_level=ZSTD_LEVEL)
        self.writer.start(profile="", library=library or f"abs-mj {abs_mj.__version__}")
        self._schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.seq = 0
        self.closed = False

    def channel(self, topic: str, schema_name: str, schema: Mapping[str, Any],
                metadata: Mapping[str, str] | None = None) -> int:
        sid = self._schemas.get(schema_name)
        if sid is None:
            sid = self.writer.register_schema(name=schema_name, encoding="jsonschema",
                                              data=json.dumps(schema).encode())
            self._schemas[schema_name] = sid
        cid = self.writer.register_channel(topic=topic, message_encoding="json", schema_id=sid,
                                           metadata=dict(metadata or {}))
        self.channels[topic] = cid
        return cid

    def write(self, cid: int, t_ns: int, obj: Any) -> None:
        self.write_raw(cid, t_ns, dumps(obj))

    def write_raw(self, cid: int, t_ns: int, data: bytes) -> None:
        """One message; its sequence number orders messages across topics (file order)."""
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        self.writer.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns, data=data, sequence=self.seq)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.writer.finish()
        finally:
            if self._own:
                self.stream.close()


# -- the run logger ------------------------------------------------------------------------------------------

_GEOM_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_GEOM_CYL = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_GEOM_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_GEOM_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_GEOM_ELLIPSOID = int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)


def _pose(pos: Sequence[float], quat_wxyz: Sequence[float]) -> dict[str, Any]:
    return {"position": {"x": float(pos[0]), "y": float(pos[1]), "z": float(pos[2])},
            "orientation": {"x": float(quat_wxyz[1]), "y": float(quat_wxyz[2]), "z": float(quat_wxyz[3]),
                            "w": float(quat_wxyz[0])}}


_BYTE_TEXT = [str(b) for b in range(256)]  # a CAN data byte as JSON (half the cost of str(b))


class McapLogger:
    """Logs one run to an MCAP file (a :class:`abs_mj.sim.RunObserver`).

    ``out`` is a path (parent folders are made) or a writable binary stream (e.g. ``io.BytesIO``).
    ``tf_period_s`` and ``qpos_period_s`` thin the pose and qpos channels (0: every log period);
    ``every`` = n logs /vehicle and /wheels on every n-th recorded row only (lock events still use
    every row).
    Use as a context manager, or call :meth:`close` (with a reason) if the run is interrupted before
    ``finish``: the file is then finished properly with an ``interrupted`` event and no metrics.
    """

    def __init__(self, out: str | os.PathLike | IO[bytes], *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "zstd", tf_period_s: float = 0.01, qpos_period_s: float = 0.01,
                 every: int = 1, argv: Sequence[str] | None = None) -> None:
        if not isinstance(every, int) or every < 1:
            raise ValueError(f"every must be a positive integer, got {every!r}")
        self.every = every
        self.out = out
        self.path = str(out) if isinstance(out, (str, os.PathLike)) else None
        self.chunk_size = chunk_size
        self.compression = compression
        self.tf_period_s = float(tf_period_s)
        self.qpos_period_s = float(qpos_period_s)
        self.argv = list(argv) if argv is not None else None
        self._mc: _JsonMcap | None = None
        self._finished = False
        self._detach: list[Callable[[], None]] = []
        self.messages = 0
        self.bytes_written = 0

    # -- context manager ---------------------------------------------------------------------------
    def __enter__(self) -> "McapLogger":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if not self._finished:
            reason = "interrupted" if exc_type in (None, KeyboardInterrupt) else f"{exc_type.__name__}: {exc}"
            self.close(reason=reason)
        return False

    # -- RunObserver -------------------------------------------------------------------------------
    def start(self, sim: Any) -> None:
        mc = self._mc = _JsonMcap(self.out, chunk_size=self.chunk_size, compression=self.compression)
        sc = sim.scenario
        cfg = sc.config
        self.wheels = tuple(sim.wheels)
        self._dt = float(sim.model.opt.timestep)
        self._lock_slip = float(cfg["metrics"]["lock_slip"])
        self._lock_speed = float(cfg["metrics"]["lock_min_speed_kmh"]) / 3.6
        self._locked = [False] * len(self.wheels)
        self._veh_tmpl: str | None = None
        self._next_tf = 0.0
        self._next_qpos = 0.0
        self._last_t = 0.0
        self._acc = np.zeros(6)
        self._chassis = sim.plant.chassis
        self._wheel_bodies = [w.body for w in sim.plant.wheels]
        self._tf_bodies = np.array([self._chassis] + self._wheel_bodies, dtype=int)
        self._tf_frames = ["chassis"] + [f"wheel_{name}" for name in self.wheels]
        holes = (_HOLE,) * 9
        self._tf_tmpl = _json_template(self._transform(self._tf_frames[0], holes))
        self._tfw_tmpl = _json_template({"transforms": [self._transform(f, holes) for f in self._tf_frames[1:]]})
        # metadata and attachments first: the log alone is enough to rerun it
        model_file = _model_file(sc)
        model_xml = model_file.read_bytes() if model_file.is_file() else b""
        ctrl = cfg["controller"]
        run_meta = {
            "format_version": FORMAT_VERSION, "scenario": sc.name, "source": sc.source,
            "seed": str(cfg["sim"]["seed"]), "controller": ctrl["name"],
            "controller_params": json.dumps(ctrl["params"], sort_keys=True),
            "vehicle_model": cfg["vehicle"]["model"], "model_file": model_file.name,
            "model_sha256": hashlib.sha256(model_xml).hexdigest(),
            "wheels": json.dumps(list(self.wheels)), "physics_dt_s": repr(self._dt),
            "log_period_s": repr(float(cfg["sim"]["log_period_s"])),
            "tf_period_s": repr(self.tf_period_s), "row_stride": str(self.every), "qpos_period_s": repr(self.qpos_period_s),
            "control_path": type(sim.control).__name__,
            "controller_classes": json.dumps([type(c).__name__ for c in sim.controllers]),
            "coordinator": type(sim.coordinator).__name__ if getattr(sim, "coordinator", None) is not None else "",
            "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "argv": json.dumps(self.argv if self.argv is not None else sys.argv),
        }
        mc.writer.add_metadata("abs_mj.run", run_meta)
        mc.writer.add_metadata("abs_mj.versions", software_versions())
        mc.writer.add_attachment(create_time=0, log_time=0, name="scenario.json", media_type="application/json",
                                 data=json.dumps(_clean(sc.to_mapping()), indent=1, sort_keys=True).encode())
        if model_xml:
            mc.writer.add_attachment(create_time=0, log_time=0, name="model.xml", media_type="application/xml",
                                     data=model_xml)
        w = self.wheels
        self._c_vehicle = mc.channel("/vehicle", "abs_mj.VehicleState", _vehicle_schema())
        self._c_wheels = mc.channel("/wheels", "abs_mj.WheelStates", _wheels_schema(w))
        self._c_tf = mc.channel("/tf", "foxglove.FrameTransform", FRAME_TRANSFORM)
        self._c_tfw = mc.channel("/tf/wheels", "foxglove.FrameTransforms", FRAME_TRANSFORMS)
        self._c_scene = mc.channel("/scene", "foxglove.SceneUpdate", SCENE_UPDATE)
        self._c_control = mc.channel("/controller", "abs_mj.ControlStep", _control_schema(w))
        self._c_events = mc.channel("/events", "abs_mj.Event", EVENT)
        self._c_log = mc.channel("/log", "foxglove.Log", LOG)
        self._c_qpos = mc.channel("/qpos", "abs_mj.QPos", QPOS,
                                  metadata={"nq": str(sim.model.nq)})
        self._c_internals: int | None = None
        names = [n for n, _ in _measurement_fields() if n != "wheel"]
        # a WheelMeasurement's logged fields as a tuple, in one call
        self._measurement_values = (operator.attrgetter(*names) if len(names) > 1
                                    else lambda m: tuple(getattr(m, n) for n in names))
        self._control_templates: dict[tuple, str | None] = {}
        self._internals_plans: dict[tuple[str, ...], tuple[str | None, Callable]] = {}
        self._c_can: int | None = None
        mc.write(self._c_scene, 0, self._scene(sim))
        # taps on the control path
        control = sim.control
        listeners = getattr(control, "step_listeners", None)
        if isinstance(listeners, list):
            fn = self._on_control_step
            listeners.append(fn)
            self._detach.append(lambda: listeners.remove(fn) if fn in listeners else None)
        self._internals = getattr(control, "internals", None)
        self._path_events = bool(getattr(control, "nodes", None)) or getattr(control, "hu", None) is not None
        self._seen_path_events: dict[int, int] = {}
        self._seen_path_lists: dict[int, int] = {}
        self._dir_json: dict[str, str] = {}
        frames = getattr(control, "frame_listeners", None)
        if isinstance(frames, list):
            self._c_can = mc.channel("/can", "abs_mj.CanFrame", CAN_FRAME)
            fn2 = self._on_frame
            frames.append(fn2)
            self._detach.append(lambda: frames.remove(fn2) if fn2 in frames else None)

    def _templates(self, recorder: Any) -> None:
        """%-format templates of the /vehicle and /wheels messages: about a third cheaper than building
        dicts and json-encoding them (float repr, which both use, is the round-trip exact form)."""
        scal = [k for k in _vehicle_keys()[:-2] if k in recorder.s]
        self._veh_keys = scal + ["ay_mps2", "master_pressure_pa"]
        self._extra = [k for k in _wheel_keys() if k not in WHEEL_FIELDS and k in recorder.w]
        self._wheel_keys = list(WHEEL_FIELDS) + self._extra
        keys = list(self._veh_keys) + self._wheel_keys + list(self.wheels)
        assert not any("nan" in k or "inf" in k for k in keys)  # the NaN check below looks for them
        self._veh_tmpl = "{" + ",".join(f'"{k}":%r' for k in self._veh_keys) + "}"
        per = ",".join(f'"{k}":' + ("%d" if WHEEL_FIELDS.get(k, (NUM,))[0] is INT else "%r")
                       for k in self._wheel_keys)
        self._whl_tmpl = '{"t_s":%r,' + ",".join(f'"{w}":{{{per}}}' for w in self.wheels) + "}"
        self._scalars = [recorder.s[k] for k in scal]
        self._cols = [recorder.w[k] for k in ("omega_radps", "wheel_speed_mps", "radius_m", "slip_y",
                                              "fx_n", "fy_n", "fz_n", "pressure_pa", "torque_nm", "surface")]
        self._extra_cols = [recorder.w[k] for k in self._extra]
        derived = getattr(recorder, "DERIVED", ())
        self._extra_derived = [k for k in self._extra if k in derived]  # filled at the run's end

    def _put(self, cid: int, ns: int, template: str | None, values: tuple, obj: Callable[[], Any]) -> None:
        """One message from its template (see _json_template), or obj() through dumps where the template
        cannot write it."""
        text = _fill(template, values) if template is not None else None
        if text is None:
            self._mc.write(cid, ns, obj())
        else:
            self._mc.write_raw(cid, ns, text.encode())

    def _emit(self, cid: int, ns: int, text: str, obj: Callable[[], Any]) -> None:
        if "nan" in text or "inf" in text:  # JSON has no NaN: re-encode with nulls
            self._mc.write(cid, ns, obj())
        else:
            self._mc.write_raw(cid, ns, text.encode())

    def sample(self, sim: Any, recorder: Any, i: int) -> None:
        if self._veh_tmpl is None:
            self._templates(recorder)
        s = recorder.s
        t = float(s["t_s"][i])
        self._last_t = t
        speed = float(s["speed_mps"][i])
        slip_row = recorder.w["slip_x"][i].tolist()
        lock_slip, lock_speed = self._lock_slip, self._lock_speed
        locks = [sx > lock_slip and speed > lock_speed for sx in slip_row]
        if locks != self._locked:
            for j, name in enumerate(self.wheels):
                if locks[j] != self._locked[j]:
                    self._write_event(t, "lock_start" if locks[j] else "lock_end",
                                      f"slip {slip_row[j]:.3f} at {speed * 3.6:.1f} km/h", wheel=name, derived=True)
            self._locked = locks
        if i % self.every:
            return
        ns = _ns(t)
        d = sim.data
        # lateral acceleration in the body frame (the recorder has the longitudinal one only)
        acc = self._acc
        c = self._chassis
        mujoco.mj_objectAcceleration(sim.model, d, mujoco.mjtObj.mjOBJ_BODY, c, acc, 0)
        a, xm = acc.tolist(), d.xmat[c].tolist()  # Python floats: the same IEEE products and sums, cheaper
        vals = [float(v[i]) for v in self._scalars]
        vals.append(a[3] * xm[1] + a[4] * xm[4] + a[5] * xm[7])
        vals.append(float(sim.brakes.master_pressure_pa))
        vt = tuple(vals)
        self._emit(self._c_vehicle, ns, self._veh_tmpl % vt, lambda: dict(zip(self._veh_keys, vt)))
        sx = slip_row  # read for the lock flags above
        omega, wspd, radius, sy, fx, fy, fz, pres, torq, surf = [c_[i].tolist() for c_ in self._cols]
        mu = recorder.row("mu_used", i).tolist()  # the recorder derives its column at the end of the run
        extra = [recorder.row(k, i).tolist() if k in self._extra_derived else c_[i].tolist()
                 for k, c_ in zip(self._extra, self._extra_cols)]
        valve = list(map(int, sim.brakes.valve_mode))  # one pass over the (native) view, not one call a wheel
        wvals: list[Any] = [t]
        atan = math.atan
        for j in range(len(self.wheels)):
            wvals += (omega[j], omega[j] * radius[j], wspd[j], radius[j], sx[j], sy[j], atan(sy[j]), mu[j], fx[j],
                      fy[j], fz[j], pres[j], torq[j], valve[j], int(locks[j]), int(surf[j]))
            if extra:
                wvals += [e[j] for e in extra]
        wt = tuple(wvals)
        self._emit(self._c_wheels, ns, self._whl_tmpl % wt, lambda: self._wheels_obj(wt))
        n = 2
        if t >= self._next_tf - 1e-12:
            self._next_tf = t + self.tf_period_s
            self._write_tf(d, ns)
            n += 2
        if t >= self._next_qpos - 1e-12:
            self._next_qpos = t + self.qpos_period_s
            self._write_qpos(t, ns, d.qpos.tolist())
            n += 1
        self.messages += n
        if self._path_events:
            self._poll_path_events(sim)

    def _write_tf(self, d: Any, ns: int) -> None:
        """/tf (world -> chassis) and /tf/wheels (world -> wheel_fl, ...) at one instant."""
        sec, nsec = divmod(ns, 1_000_000_000)
        # (sec, nsec, x, y, z, qx, qy, qz, qw) of the chassis, then of each wheel
        rows = [(sec, nsec, p[0], p[1], p[2], q[1], q[2], q[3], q[0])
                for p, q in zip(d.xpos[self._tf_bodies].tolist(), d.xquat[self._tf_bodies].tolist())]
        self._put(self._c_tf, ns, self._tf_tmpl, rows[0], lambda: self._transform(self._tf_frames[0], rows[0]))
        self._put(self._c_tfw, ns, self._tfw_tmpl, tuple(v for r in rows[1:] for v in r),
                  lambda: {"transforms": [self._transform(f, r) for f, r in zip(self._tf_frames[1:], rows[1:])]})

    def _write_qpos(self, t: float, ns: int, qpos: list[float]) -> None:
        self._emit(self._c_qpos, ns, '{"t_s":%r,"qpos":[%s]}' % (t, ",".join(map(repr, qpos))),
                   lambda: {"t_s": t, "qpos": qpos})

    @staticmethod
    def _transform(frame: str, row: tuple) -> dict[str, Any]:
        return {"timestamp": {"sec": row[0], "nsec": row[1]}, "parent_frame_id": "world", "child_frame_id": frame,
                "translation": {"x": row[2], "y": row[3], "z": row[4]},
                "rotation": {"x": row[5], "y": row[6], "z": row[7], "w": row[8]}}

    def _poll_path_events(self, sim: Any) -> None:
        """Faults, fallbacks and degradations the control path's nodes record (the CAN bridge keeps
        them in ``nodes[i].events`` and ``hu.events``: dicts with t_s, node, wheel, kind, fault...)."""
        control = sim.control
        lists = [getattr(n, "events", None) for n in getattr(control, "nodes", ()) or ()]
        hu = getattr(control, "hu", None)
        if hu is not None:
            lists.append(getattr(hu, "events", None))
        for k, ev in enumerate(lists):
            if not isinstance(ev, list):
                continue
            seen = self._seen_path_events.get(k, 0)
            if id(ev) != self._seen_path_lists.get(k):
                self._seen_path_lists[k] = id(ev)
                seen = 0
            for e in (ev[seen:] if len(ev) > seen else ()):  # mostly nothing new: no copy then
                if not isinstance(e, Mapping):
                    continue
                what = e.get("fault") or ""
                detail = f"{e.get('node', '')}: {what}" + (f" ({e['detail']})" if e.get("detail") else "")
                self._write_event(float(e.get("t_s", self._last_t)), str(e.get("kind", "event")), detail,
                                  wheel=str(e.get("wheel") or ""), derived=True)
            self._seen_path_events[k] = len(ev)

    def _wheels_obj(self, wt: tuple) -> dict[str, Any]:
        out: dict[str, Any] = {"t_s": wt[0]}
        k = len(self._wheel_keys)
        for j, w in enumerate(self.wheels):
            out[w] = dict(zip(self._wheel_keys, wt[1 + j * k: 1 + (j + 1) * k]))
        return out

    def event(self, sim: Any, t_s: float, name: str, detail: str) -> None:
        self._write_event(t_s, name, detail)

    def finish(self, sim: Any, result: Any) -> None:
        if self._mc is None or self._finished:
            return
        if self._path_events:
            self._poll_path_events(sim)
        mc = self._mc
        ns = _ns(max(self._last_t, max((e[0] for e in result.events), default=0.0)))
        metrics = {k: v for k, v in result.metrics.items()}
        body = {"metrics": metrics, "energy_j": dict(result.energy_j), "error": result.error,
                "events": [{"t_s": t, "name": n, "detail": d} for t, n, d in result.events],
                "static_loads_n": list(result.static_loads_n), "total_mass_kg": result.total_mass_kg}
        # registered now, with a schema that declares every field the metrics have
        body = _clean(body)
        schema = _schema_of(body, title="abs_mj.RunMetrics")
        schema["description"] = METRICS["description"]
        mc.write(mc.channel("/metrics", "abs_mj.RunMetrics", schema), ns, body)
        mc.writer.add_metadata("abs_mj.result", {
            "complete": "true", "error": result.error or "", "metrics": dumps(metrics).decode(),
            "energy_j": dumps(dict(result.energy_j)).decode(), "messages": str(self.messages + 1)})
        self._close()

    # -- interruption ------------------------------------------------------------------------------
    def close(self, reason: str | None = None) -> None:
        """Finish the file now (idempotent). With a reason, an ``interrupted`` event records it."""
        if self._mc is None or self._finished:
            self._finished = True
            return
        if reason:
            self._write_event(self._last_t, "interrupted", reason)
            self._mc.writer.add_metadata("abs_mj.result", {"complete": "false", "error": reason,
                                                           "messages": str(self.messages)})
        self._close()

    def _close(self) -> None:
        self._finished = True
        for fn in self._detach:
            fn()
        self._detach.clear()
        mc = self._mc
        mc.close()
        self.bytes_written = mc.stream.tell() if hasattr(mc.stream, "tell") else 0

    # -- taps --------------------------------------------------------------------------------------
    def _write_event(self, t_s: float, name: str, detail: str, *, wheel: str = "", derived: bool = False) -> None:
        ns = _ns(t_s)
        mc = self._mc
        mc.write(self._c_events, ns, {"t_s": t_s, "name": name, "detail": detail, "wheel": wheel,
                                      "derived": derived})
        low = name.lower()
        level = "error" if ("error" in low or "fault" in low) else \
            "warning" if ("fallback" in low or "degraded" in low or "interrupt" in low or low == "max_time"
                          or low == "lock_start") \
            else "info"
        text = f"{name} {wheel}".strip() + (f": {detail}" if detail else "")
        mc.write(self._c_log, ns, {"timestamp": _stamp(ns), "level": LOG_LEVELS[level], "message": text,
                                   "name": "abs_mj", "file": "", "line": 0})
        self.messages += 2

    def _on_control_step(self, t_s: float, measurements: Sequence[Any], commands: Sequence[Any],
                         due: Sequence[bool]) -> None:
        ns = _ns(t_s)
        # the message's shape (wheel key, command kind, measured) and its leaves, for its template
        shape = []
        values: list[Any] = [t_s]
        get = self._measurement_values
        for w, m, c, u in zip(self.wheels, measurements, commands, due):
            kind, value = encode_command(c)
            u = int(bool(u))
            if m is None:
                shape.append((w, kind, False))
                values += (0, u, value)
            else:
                shape.append((m.wheel, kind, True))
                values += get(m)
                values += (u, u, value)
        key = tuple(shape)
        template = self._control_templates.get(key, False)
        if template is False:
            template = self._control_templates[key] = self._control_template(key)
        mc = self._mc
        self._put(self._c_control, ns, template, tuple(values),
                  lambda: self._control_message(t_s, measurements, commands, due))
        self.messages += 1
        if self._internals is not None:
            flat = self._internals()
            if flat:
                if self._c_internals is None:
                    nested = {"t_s": t_s, **self._nest(flat)}
                    self._c_internals = mc.channel("/controller/internals", "abs_mj.ControllerInternals",
                                                   _schema_of(nested, title="abs_mj.ControllerInternals"))
                    mc.write(self._c_internals, ns, nested)
                else:
                    keys = tuple(flat)
                    plan = self._internals_plans.get(keys)
                    if plan is None:
                        plan = self._internals_plans[keys] = self._internals_plan(keys)
                    template, leaves = plan
                    self._put(self._c_internals, ns, template, (t_s, *leaves(flat)),
                              lambda: {"t_s": t_s, **self._nest(flat)})
                self.messages += 1

    def _control_message(self, t_s: float, measurements: Sequence[Any], commands: Sequence[Any],
                         due: Sequence[bool]) -> dict[str, Any]:
        """The /controller message as a mapping (the reference its templates reproduce)."""
        msg: dict[str, Any] = {"t_s": t_s}
        for w, m, c, u in zip(self.wheels, measurements, commands, due):
            kind, value = encode_command(c)
            # m is None where the control path did not step this wheel's controller (CAN: stale data,
            # fallback, or not due)
            row = encode_measurement(m) if m is not None else {}
            row["stepped"] = int(m is not None and bool(u))
            row["due"] = int(bool(u))
            row["command"] = COMMAND_KINDS[kind]
            row["command_kind"] = kind
            row["command_value"] = value
            msg[m.wheel if m is not None else w] = row
        return msg

    def _control_template(self, shape: tuple[tuple[Any, int, bool], ...]) -> str | None:
        """Template of /controller messages of one shape, its leaves in the order _on_control_step lists
        them: t_s, then per wheel the measurement's fields (if measured), stepped, due, command_value."""
        msg: dict[Any, Any] = {"t_s": _HOLE}
        fields = [name for name, _ in _measurement_fields() if name != "wheel"]
        n_values = 1
        for key, kind, measured in shape:
            row = dict.fromkeys(fields, _HOLE) if measured else {}
            row.update(stepped=_HOLE, due=_HOLE, command=COMMAND_KINDS[kind], command_kind=kind, command_value=_HOLE)
            msg[key] = row
            n_values += (len(fields) if measured else 0) + 3
        if _count_holes(msg) != n_values:  # keys merged (two wheels with one key, or "t_s"): no template
            return None
        return _json_template(msg)

    def _internals_plan(self, keys: tuple[str, ...]) -> tuple[str | None, Callable[[Mapping[str, Any]], tuple]]:
        """(template, leaves) for /controller/internals messages whose flat keys are ``keys``:
        leaves(flat) lists the values in the order of the nested message's leaves."""
        order: list[str] = []

        def walk(node: Mapping[str, Any]) -> None:
            for v in node.values():
                if isinstance(v, dict):
                    walk(v)
                else:
                    order.append(v)

        walk(self._nest({k: k for k in keys}))  # the nested message with each leaf's flat key
        leaves = operator.itemgetter(*order) if len(order) > 1 else (lambda flat: tuple(flat[k] for k in order))
        if "t_s" in keys or not order:  # the nested message's own t_s would replace the step's
            return None, leaves
        return _json_template({"t_s": _HOLE, **self._nest(dict.fromkeys(keys, _HOLE))}), leaves

    def _nest(self, flat: Mapping[str, float]) -> dict[str, Any]:
        """{"0.slip": x, "reference_speed_mps": v} -> {"fl": {"slip": x}, "reference_speed_mps": v}."""
        out: dict[str, Any] = {}
        for key, value in flat.items():
            head, dot, rest = key.partition(".")
            if dot:
                if head.isdigit() and int(head) < len(self.wheels):
                    head = self.wheels[int(head)]
                out.setdefault(head, {})[rest] = value
            else:
                out[key] = value
        return out

    _FRAME = ('{"t_s":%r,"arbitration_id":%d,"is_extended_id":%s,"dlc":%d,"data":[%s],"data_hex":"%s",'
              '"direction":%s,"channel":"sim"}')

    def _on_frame(self, t_s: float, arbitration_id: int, data: bytes, direction: str) -> None:
        data = bytes(data)
        t_s = float(t_s)
        ident = int(arbitration_id)
        d = self._dir_json.get(direction)
        if d is None:
            d = self._dir_json[direction] = json.dumps(str(direction))
        text = self._FRAME % (t_s, ident, "true" if ident > 0x7FF else "false", len(data),
                              ",".join(map(_BYTE_TEXT.__getitem__, data)), data.hex(), d)
        if math.isfinite(t_s):
            self._mc.write_raw(self._c_can, _ns(t_s), text.encode())
        else:  # a frame without a usable time stamp: keep it, at time 0, with t_s null
            self._mc.write(self._c_can, 0, {"t_s": None, "arbitration_id": ident, "dlc": len(data),
                                            "data": list(data), "data_hex": data.hex(), "direction": str(direction),
                                            "channel": "sim"})
        self.messages += 1

    # -- the 3D scene ------------------------------------------------------------------------------
    def _scene(self, sim: Any) -> dict[str, Any]:
        m = sim.model
        stamp = _stamp(0)
        frames = {self._chassis: "chassis"}
        frames.update({b: f"wheel_{k}" for k, b in zip(self.wheels, self._wheel_bodies)})
        frames[0] = "world"
        entities: dict[str, dict[str, Any]] = {}
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            frame = frames.get(b)
            if frame is None:
                continue
            rgba = m.geom_rgba[g]
            if rgba[3] <= 0.0:
                continue
            typ = int(m.geom_type[g])
            size = m.geom_size[g]
            pose = _pose(m.geom_pos[g], m.geom_quat[g])
            color = {"r": float(rgba[0]), "g": float(rgba[1]), "b": float(rgba[2]), "a": float(rgba[3])}
            ent = entities.setdefault(frame, {"timestamp": stamp, "frame_id": frame, "id": frame,
                                              "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": frame != "world",
                                              "metadata": [], "cubes": [], "cylinders": [], "spheres": []})
            if typ == _GEOM_BOX:
                ent["cubes"].append({"pose": pose, "size": {"x": 2 * float(size[0]), "y": 2 * float(size[1]),
                                                            "z": 2 * float(size[2])}, "color": color})
            elif typ in (_GEOM_CYL, _GEOM_CAPSULE):
                r, h = float(size[0]), float(size[1])
                if typ == _GEOM_CAPSULE:
                    h += r
                ent["cylinders"].append({"pose": pose, "size": {"x": 2 * r, "y": 2 * r, "z": 2 * h},
                                         "bottom_scale": 1.0, "top_scale": 1.0, "color": color})
            elif typ in (_GEOM_SPHERE, _GEOM_ELLIPSOID):
                sz = [float(size[0])] * 3 if typ == _GEOM_SPHERE else [float(v) for v in size]
                ent["spheres"].append({"pose": pose, "size": {"x": 2 * sz[0], "y": 2 * sz[1], "z": 2 * sz[2]},
                                       "color": color})
        return {"deletions": [], "entities": list(entities.values())}


def _model_file(scenario: Any) -> Path:
    from abs_mj.plant import model_path
    return Path(model_path(scenario.config["vehicle"]["model"]))


def _schema_of(value: Any, *, title: str | None = None) -> dict[str, Any]:
    """A JSON Schema describing an example value (numbers, strings, booleans, nested objects)."""
    if isinstance(value, Mapping):
        return _obj({str(k): _schema_of(v) for k, v in value.items()}, title=title)
    if isinstance(value, bool):
        return dict(BOOL)
    if isinstance(value, int):
        return dict(INT)
    if isinstance(value, float):
        return {"type": ["number", "null"]}
    if isinstance(value, str):
        return dict(STR)
    if isinstance(value, (list, tuple)):
        return _arr(_schema_of(value[0]) if value else {})
    if value is None:
        return {"type": ["number", "string", "null"]}
    return {}


# -- reading -------------------------------------------------------------------------------------------------

class _ShortRead(Exception):
    def __init__(self, pos: int, wanted: int, got: int) -> None:
        self.pos, self.wanted, self.got = pos, wanted, got
        super().__init__(f"wanted {wanted} bytes at byte {pos}, got {got}")


class _StrictReader:
    """File wrapper for mcap's StreamReader that raises on a short read (mcap's own reader would parse
    a record cut off by truncation from the bytes that are there) and tracks the position."""

    def __init__(self, f: IO[bytes]) -> None:
        self._f = f
        self.pos = 0

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        if n is not None and n >= 0 and len(data) != n:
            raise _ShortRead(self.pos, n, len(data))
        self.pos += len(data)
        return data


@dataclasses.dataclass
class RunLog:
    """What one MCAP run log holds, decoded. ``messages[topic]`` is a list of (log_time_ns, message)."""

    path: str
    header: Header | None = None
    metadata: dict[str, dict[str, str]] = dataclasses.field(default_factory=dict)
    attachments: dict[str, bytes] = dataclasses.field(default_factory=dict)
    messages: dict[str, list[tuple[int, Any]]] = dataclasses.field(default_factory=dict)
    schemas: dict[str, str] = dataclasses.field(default_factory=dict)
    """topic -> schema name."""
    sequence: dict[str, list[int]] = dataclasses.field(default_factory=dict)
    """topic -> the messages' sequence numbers (the writer's order across topics)."""
    schema_data: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)
    """schema name -> JSON Schema."""
    chunks: int = 0
    complete: bool = False
    """The file has its Data End, summary and Footer (the writer was finished)."""
    problem: str | None = None
    size_bytes: int = 0
    corrupt: bool = False
    """Damaged data was found (as opposed to a file that merely ends early)."""
    _signals: dict[str, np.ndarray] | None = dataclasses.field(default=None, repr=False)

    # -- overview ----------------------------------------------------------------------------------
    @property
    def n_messages(self) -> int:
        return sum(len(v) for v in self.messages.values())

    @property
    def truncated(self) -> bool:
        return not self.complete

    def time_range_s(self) -> tuple[float, float] | None:
        times = [t for v in self.messages.values() for t, _ in v[:1]] + [v[-1][0] for v in self.messages.values() if v]
        return (min(times) / 1e9, max(times) / 1e9) if times else None

    def describe(self) -> str:
        rng = self.time_range_s()
        span = f", sim time {rng[0]:.3f}..{rng[1]:.3f} s" if rng else ""
        parts = [f"{self.chunks} complete chunk(s), {self.n_messages} messages on {len(self.messages)} topic(s){span}"]
        parts.append(f"metadata {sorted(self.metadata) or 'none'}")
        parts.append(f"attachments {sorted(self.attachments) or 'none'}")
        parts.append("metrics: " + ("yes" if self.metrics is not None else "missing"))
        return "; ".join(parts)

    # -- run information ---------------------------------------------------------------------------
    @property
    def run_info(self) -> dict[str, str]:
        return self.metadata.get("abs_mj.run", {})

    @property
    def versions(self) -> dict[str, str]:
        return self.metadata.get("abs_mj.versions", {})

    @property
    def wheels(self) -> tuple[str, ...]:
        if "wheels" in self.run_info:
            return tuple(json.loads(self.run_info["wheels"]))
        first = self.messages.get("/wheels")
        return tuple(k for k in first[0][1] if k != "t_s") if first else ()

    def scenario_mapping(self) -> dict[str, Any]:
        if "scenario.json" not in self.attachments:
            raise LogFileError(self.path, "no scenario.json attachment: this log cannot be rerun", self)
        return json.loads(self.attachments["scenario.json"])

    def scenario(self) -> Any:
        """The run's scenario rebuilt from the stored mapping (validated again)."""
        from abs_mj.scenario import Scenario
        return Scenario.from_mapping(self.scenario_mapping(), source=f"{self.path}: scenario.json")

    def topic(self, name: str) -> list[Any]:
        return [m for _, m in self.messages.get(name, [])]

    @property
    def events(self) -> list[dict[str, Any]]:
        return self.topic("/events")

    def run_events(self) -> list[tuple[float, str, str]]:
        """The run's own events (not the logger's derived ones) as RunResult.events has them."""
        return [(e["t_s"], e["name"], e["detail"]) for e in self.events if not e.get("derived")]

    @property
    def result(self) -> dict[str, Any] | None:
        v = self.topic("/metrics")
        return v[-1] if v else None

    @property
    def metrics(self) -> dict[str, Any] | None:
        r = self.result
        return r["metrics"] if r is not None else None

    @property
    def control_steps(self) -> list[dict[str, Any]]:
        return self.topic("/controller")

    @property
    def can_frames(self) -> list[dict[str, Any]]:
        return self.topic("/can")

    def qpos(self) -> tuple[np.ndarray, np.ndarray]:
        rows = self.topic("/qpos")
        return (np.array([r["t_s"] for r in rows]),
                np.array([r["qpos"] for r in rows], dtype=float).reshape(len(rows), -1))

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """Signals as RunResult.signals has them (scalars (n,), per-wheel (n, n_wheels) in wheel order),
        plus the logged extras (ay_mps2, master_pressure_pa, circ_speed_mps, slip_angle_rad,
        valve_mode, locked)."""
        if self._signals is None:
            veh = self.topic("/vehicle")
            whl = self.topic("/wheels")
            n = min(len(veh), len(whl))
            out: dict[str, np.ndarray] = {}
            if veh:
                for k in veh[0]:
                    out[k] = np.array([_f(r.get(k)) for r in veh[:n]], dtype=float)
            wheels = self.wheels
            if whl and wheels:
                for k in whl[0][wheels[0]]:
                    out[k] = np.array([[_f(r[w].get(k)) for w in wheels] for r in whl[:n]],
                                      dtype=float).reshape(n, len(wheels))
            self._signals = out
        return self._signals


def _f(v: Any) -> float:
    return math.nan if v is None else float(v)


def read_run(path: str | os.PathLike | IO[bytes], *, allow_truncated: bool = False,
             topics: Sequence[str] | None = None) -> RunLog:
    """Read an MCAP run log sequentially (it needs no summary, so a truncated file reads too).

    Raises :class:`TruncatedLogError` when the file ends early and :class:`CorruptLogError` when it
    holds damaged data, each naming the file, what is wrong and what could still be read (in
    ``exc.partial``); with ``allow_truncated=True`` the readable part is returned instead, with
    ``log.complete`` False and ``log.problem`` saying why. ``topics`` limits which messages are
    decoded (all by default).
    """
    if isinstance(path, (str, os.PathLike)):
        name = str(path)
        try:
            f: IO[bytes] = open(path, "rb")
        except FileNotFoundError:
            raise LogFileError(name, "no such file") from None
        own = True
    else:
        f, name, own = path, getattr(path, "name", "<stream>"), False
    try:
        return _read(f, name, allow_truncated=allow_truncated, topics=set(topics) if topics else None)
    finally:
        if own:
            f.close()


def _chunk_records(chunk: Chunk) -> list[tuple[int, Any]]:
    """(offset in the uncompressed chunk, record) of the schemas, channels and messages of a chunk;
    raises on a CRC mismatch or a record that runs past the chunk's end."""
    stream, length = get_chunk_data_stream(chunk, validate_crc=True)
    out: list[tuple[int, Any]] = []
    while stream.count < length:
        off = stream.count
        opcode = stream.read1()
        n = stream.read8()
        if stream.count + n > length:
            raise ValueError(f"record of {n} bytes at offset {off} runs past the chunk's end ({length} bytes)")
        if opcode == Opcode.MESSAGE:
            out.append((off, Message.read(stream, n)))
        elif opcode == Opcode.CHANNEL:
            out.append((off, Channel.read(stream)))
        elif opcode == Opcode.SCHEMA:
            out.append((off, Schema.read(stream)))
        else:
            stream.read(n)
    return out


def _read(f: IO[bytes], name: str, *, allow_truncated: bool, topics: set[str] | None) -> RunLog:
    try:
        size = os.fstat(f.fileno()).st_size
    except (AttributeError, OSError, io.UnsupportedOperation):
        pos = f.tell()
        f.seek(0, io.SEEK_END)
        size = f.tell() - pos
        f.seek(pos)
    log = RunLog(path=name, size_bytes=size)
    if size < 8:
        raise CorruptLogError(name, f"{'empty file' if size == 0 else f'only {size} bytes'}: not an MCAP file")
    src = _StrictReader(f)
    reader = StreamReader(src, skip_magic=False, emit_chunks=True, validate_crcs=True,
                          record_size_limit=max(size, 1024))
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    problems: list[str] = []
    corrupt = False
    last_good = 0
    stats: Statistics | None = None
    footer: Footer | None = None
    saw_data_end = False
    index: dict[int, list[tuple[int, int]]] = {}  # channel -> (log time, offset) of the last chunk's messages
    chunk_at = 0

    def take(rec: Any) -> None:
        nonlocal stats, saw_data_end
        if isinstance(rec, Message):
            ch = channels.get(rec.channel_id)
            if ch is None:
                raise ValueError(f"message on unknown channel id {rec.channel_id}")
            if topics is not None and ch.topic not in topics:
                return
            log.messages.setdefault(ch.topic, []).append((rec.log_time, json.loads(rec.data)))
            log.sequence.setdefault(ch.topic, []).append(rec.sequence)
        elif isinstance(rec, Schema):
            schemas[rec.id] = rec
            if rec.encoding == "jsonschema" and rec.data:
                try:
                    log.schema_data[rec.name] = json.loads(rec.data)
                except ValueError:
                    pass
        elif isinstance(rec, Channel):
            channels[rec.id] = rec
            sch = schemas.get(rec.schema_id)
            log.schemas[rec.topic] = sch.name if sch is not None else ""
            log.messages.setdefault(rec.topic, [])
        elif isinstance(rec, Metadata):
            log.metadata[rec.name] = dict(rec.metadata)
        elif isinstance(rec, Attachment):
            log.attachments[rec.name] = bytes(rec.data)
        elif isinstance(rec, Header):
            log.header = rec
        elif isinstance(rec, Statistics):
            stats = rec
        elif isinstance(rec, DataEnd):
            saw_data_end = True

    try:
        for rec in reader.records:
            if isinstance(rec, Chunk):
                before = {k: len(v) for k, v in log.messages.items()}
                chunk_at = last_good
                index = {}
                try:
                    for off, r in _chunk_records(rec):
                        take(r)
                        if isinstance(r, Message):
                            index.setdefault(r.channel_id, []).append((r.log_time, off))
                except Exception as exc:  # CRC mismatch, bad compression, bad JSON: skip this chunk
                    corrupt = True
                    index = {}
                    for k, v in log.messages.items():  # drop what the bad chunk had added
                        del v[before.get(k, 0):]
                        del log.sequence.setdefault(k, [])[before.get(k, 0):]
                    problems.append(f"chunk at byte {chunk_at} ({rec.message_start_time / 1e9:.3f}.."
                                    f"{rec.message_end_time / 1e9:.3f} s) is damaged and was skipped: "
                                    f"{type(exc).__name__}: {exc}")
                else:
                    log.chunks += 1
            elif isinstance(rec, MessageIndex):
                want = sorted(index.get(rec.channel_id, []))
                if index and sorted(rec.records) != want:
                    corrupt = True
                    problems.append(f"the message index of channel {rec.channel_id} after the chunk at byte "
                                    f"{chunk_at} does not match the chunk's messages (damaged index; the "
                                    f"messages themselves are intact)")
            else:
                if isinstance(rec, Footer):
                    footer = rec
                take(rec)
            last_good = src.pos
            if isinstance(rec, Footer):
                log.complete = True
    except _ShortRead as exc:
        if exc.got == 0 and exc.pos == last_good:
            if saw_data_end:
                problems.append(f"file ends at byte {exc.pos} inside the summary section (no footer)")
            else:
                problems.append(f"file ends at byte {exc.pos} after the last complete record, without "
                                f"Data End and Footer: the writer was never finished (crash, kill or copy "
                                f"cut short)")
        else:
            problems.append(f"file ends at byte {size} inside a record that starts at byte {last_good} "
                            f"(truncated: crash, kill or copy cut short)")
    except (McapError, ValueError, struct_error) as exc:
        corrupt = True
        problems.append(f"damaged data after byte {last_good}: {type(exc).__name__}: {exc}")
    if log.complete and stats is not None and not corrupt:
        counts = {topic: len(v) for topic, v in log.messages.items()}
        if topics is None and stats.message_count != sum(counts.values()):
            corrupt = True
            problems.append(f"the summary counts {stats.message_count} messages, the data section holds "
                            f"{sum(counts.values())}")
    if log.complete and log.header is None:
        corrupt = True
        problems.append("no header record")
    if log.complete and footer is not None and footer.summary_crc and footer.summary_start:
        try:
            here = f.tell()
            f.seek(footer.summary_start)
            summary = f.read(size - 8 - 4 - footer.summary_start)
            f.seek(here)
        except (OSError, ValueError, io.UnsupportedOperation):
            summary = None
        if summary is not None and zlib.crc32(summary) != footer.summary_crc:
            corrupt = True
            problems.append(f"the summary section (byte {footer.summary_start} on) fails its CRC: the index a "
                            f"seeking reader (Foxglove) uses is damaged; the data section read fine")
    if problems:
        log.complete = log.complete and not corrupt
        log.corrupt = corrupt
        log.problem = "; ".join(problems)
        if not allow_truncated:
            cls = CorruptLogError if corrupt else TruncatedLogError
            raise cls(name, log.problem, log)
    return log


# -- python-can writer and reader ----------------------------------------------------------------------------

CAN_TOPIC = "/can"


class McapCanWriter(can.io.generic.BinaryIOMessageWriter):
    """python-can ``MessageWriter`` for ``.mcap`` files: each frame a JSON message (schema
    ``abs_mj.CanFrame``) on ``/can``, log time = the frame's timestamp in ns.

    ``can.Logger("x.mcap")`` returns one once the ``can.io.message_writer`` entry point ``.mcap`` is
    registered. Keyword arguments: ``topic``, ``compression`` ("zstd", "lz4", "none"), ``chunk_size``.
    """

    def __init__(self, file: Any, *, topic: str = CAN_TOPIC, compression: str = "zstd",
                 chunk_size: int = DEFAULT_CHUNK_SIZE, append: bool = False, **kwargs: Any) -> None:
        if append:
            raise ValueError("McapCanWriter cannot append to an existing MCAP file")
        self._mc = _JsonMcap(file, chunk_size=chunk_size, compression=compression,
                             library=f"abs-mj {abs_mj.__version__} McapCanWriter (python-can {can.__version__})")
        self.file = self._mc.stream
        self._cid = self._mc.channel(topic, "abs_mj.CanFrame", CAN_FRAME, metadata={"source": "python-can"})
        self._mc.writer.add_metadata("abs_mj.versions", software_versions())

    def on_message_received(self, msg: can.Message) -> None:
        data = bytes(msg.data)
        ns = _ns(msg.timestamp)
        self._mc.write(self._cid, ns, {
            "t_s": msg.timestamp, "arbitration_id": msg.arbitration_id, "is_extended_id": msg.is_extended_id,
            "dlc": msg.dlc, "data": list(data), "data_hex": data.hex(), "direction": "rx" if msg.is_rx else "tx",
            "channel": "" if msg.channel is None else str(msg.channel), "is_remote_frame": msg.is_remote_frame,
            "is_error_frame": msg.is_error_frame, "is_fd": msg.is_fd, "bitrate_switch": msg.bitrate_switch,
            "error_state_indicator": msg.error_state_indicator})

    def file_size(self) -> int:
        return self._mc.stream.tell()

    def stop(self) -> None:
        self._mc.close()


class McapCanReader(can.io.generic.MessageReader):
    """python-can ``MessageReader`` for ``.mcap`` files: yields every message whose schema is
    ``abs_mj.CanFrame`` (a run log's ``/can`` or a McapCanWriter file) as a ``can.Message``.

    A truncated or damaged file yields the frames that could be read and then raises the
    :class:`LogFileError` saying what is wrong (``allow_truncated=True`` only warns).
    """

    def __init__(self, file: Any, *, topics: Sequence[str] | None = None, allow_truncated: bool = False,
                 **kwargs: Any) -> None:
        self._file = file
        self._topics = topics
        self._allow = allow_truncated

    def __iter__(self) -> Iterator[can.Message]:
        try:
            log = read_run(self._file, allow_truncated=True)
        except LogFileError:
            raise
        for topic, rows in log.messages.items():
            if log.schemas.get(topic) != "abs_mj.CanFrame" or (self._topics and topic not in self._topics):
                continue
            for _, d in rows:
                direction = d.get("direction", "rx")
                yield can.Message(timestamp=d["t_s"], arbitration_id=d["arbitration_id"],
                                  is_extended_id=d.get("is_extended_id", d["arbitration_id"] > 0x7FF),
                                  dlc=d.get("dlc", len(d["data"])), data=bytes(d["data"]),
                                  channel=d.get("channel") or None, is_rx=direction != "tx",
                                  is_remote_frame=d.get("is_remote_frame", False),
                                  is_error_frame=d.get("is_error_frame", False), is_fd=d.get("is_fd", False),
                                  bitrate_switch=d.get("bitrate_switch", False),
                                  error_state_indicator=d.get("error_state_indicator", False))
        if log.problem:
            name = str(self._file) if isinstance(self._file, (str, os.PathLike)) else log.path
            if self._allow:
                import warnings
                warnings.warn(f"{name}: {log.problem}", stacklevel=2)
            else:
                cls = CorruptLogError if log.corrupt else TruncatedLogError
                raise cls(name, log.problem, log)

    def stop(self) -> None:
        pass
