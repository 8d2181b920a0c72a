"""The one small exception tree of abs-mj.

Every error subclasses a built-in as well, so callers that only know Python's
own exceptions still catch them (``except ValueError`` catches a bad scenario).
"""

from __future__ import annotations

from typing import Any


class AbsMjError(Exception):
    """Base class of every error raised on purpose by abs-mj."""


class ScenarioError(AbsMjError, ValueError):
    """A scenario (registry entry or user file) is invalid.

    The message names the file (or registry name), the field and the allowed values.
    """


class ParameterError(AbsMjError, ValueError):
    """A model parameter (tyre, road, brake, vehicle) is out of its allowed range."""


class ModelError(AbsMjError, RuntimeError):
    """The MuJoCo model is missing a named element or cannot be loaded."""


class SimulationError(AbsMjError, RuntimeError):
    """The simulation diverged (non-finite state) or was driven outside its valid range."""


class LogFileError(AbsMjError, ValueError):
    """An MCAP run log cannot be read completely. ``partial`` holds what could be read (a RunLog
    or None)."""

    def __init__(self, path: str, problem: str, partial: Any = None) -> None:
        self.path = path
        self.problem = problem
        self.partial = partial
        readable = partial.describe() if partial is not None else "nothing"
        hint = (
            "; read it anyway with --allow-truncated, or rewrite it whole with "
            "`abs-mj recover LOG FIXED.mcap`"
            if partial is not None and partial.n_messages
            else ""
        )
        super().__init__(f"{path}: {problem}; still readable: {readable}{hint}")


class TruncatedLogError(LogFileError):
    """The file ends early (crash, kill or copy cut short): no footer, or a record cut off."""


class CorruptLogError(LogFileError):
    """The file holds damaged data (bad magic, CRC mismatch, undecodable record or message)."""


class UsageError(AbsMjError, ValueError):
    """A command was given arguments that cannot work together (the message says which)."""


class RunLogError(LogFileError):
    """The file reads as MCAP but is not (or no longer) an abs-mj run log: metadata, a topic or a
    field the commands need is missing or damaged. The message is ``<file>: <problem>``."""

    def __init__(self, path: str, problem: str) -> None:
        super().__init__(path, problem)
        self.args = (f"{path}: {problem}",)


class ReplayError(AbsMjError, ValueError):
    """A log cannot be replayed (no scenario, no control steps, unknown controller...)."""


class NativeUnsupported(AbsMjError, RuntimeError):
    """The road or a friction model is of a kind the native (C) plant does not implement; the
    run uses the Python plant instead."""


def check_fields(obj: object, *, section: str, positive: tuple[str, ...] | bool = ()) -> None:
    """Every field of a dataclass of numbers must be a finite number >= 0; the fields named in
    ``positive`` (or all, with ``positive=True``) must be > 0. Raises ParameterError naming
    ``section.field`` and the allowed range."""
    import math
    from dataclasses import fields

    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if (
            not isinstance(value, (int, float))
            or isinstance(value, bool)
            or not math.isfinite(value)
        ):
            raise ParameterError(f"{section}.{f.name}: must be a finite number, got {value!r}")
        if (positive is True or f.name in (positive or ())) and value <= 0.0:
            raise ParameterError(f"{section}.{f.name}: must be > 0, got {value!r}")
        if value < 0.0:
            raise ParameterError(f"{section}.{f.name}: must be >= 0, got {value!r}")
