"""make_brakes: a scenario's ``[brakes]`` table (TOML-like mapping) -> BrakeParams, with the edge
spellings ``*_bar``, ``*_bar_per_s``, ``*_ms`` and ``*_cm2`` of the SI fields."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import fields, replace
from typing import Any

from abs_mj.brakes.params import (
    BAR_PA,
    AxleBrakeParams,
    BrakeParams,
    ElectricMotorParams,
    ModulatorParams,
    PedalParams,
    QuantiserParams,
    RegenParams,
    default_front_axle,
    default_rear_axle,
)
from abs_mj.errors import ParameterError

_SECTIONS: dict[str, type] = {
    "pedal": PedalParams,
    "front": AxleBrakeParams,
    "rear": AxleBrakeParams,
    "modulator": ModulatorParams,
    "regen": RegenParams,
    "quantiser": QuantiserParams,
    "motor": ElectricMotorParams,
}
_TOP_SCALARS = ("dead_time_s", "actuator")

# Edge spellings: a field "<x>_pa" may be given as "<x>_bar", "<x>_pa_per_s" as "<x>_bar_per_s",
# "<x>_s" as "<x>_ms", "<x>_m2" as "<x>_cm2".
_ALIASES = (
    ("_pa_per_s", "_bar_per_s", BAR_PA),
    ("_pa", "_bar", BAR_PA),
    ("_s", "_ms", 1.0e-3),
    ("_m2", "_cm2", 1.0e-4),
)


def _spellings(field_names: Sequence[str]) -> dict[str, tuple[str, float]]:
    """Map every accepted spec key to (field name, factor to SI)."""
    out: dict[str, tuple[str, float]] = {}
    for name in field_names:
        out[name] = (name, 1.0)
        for si, edge, factor in _ALIASES:
            if name.endswith(si):
                out[name[: -len(si)] + edge] = (name, factor)
                break
    return out


def _convert_table(table: Any, names: Sequence[str], path: str, prefix: str) -> dict[str, Any]:
    if not isinstance(table, Mapping):
        raise ParameterError(f"{prefix}{path}: must be a table (mapping), got {table!r}")
    spell = _spellings(names)
    kw: dict[str, Any] = {}
    for key, value in table.items():
        if key not in spell:
            raise ParameterError(
                f"{prefix}{path}.{key}: unknown key; allowed keys: {', '.join(sorted(spell))}"
            )
        name, factor = spell[key]
        if name in kw:
            raise ParameterError(f"{prefix}{path}.{key}: '{name}' is given twice (in two units)")
        if factor != 1.0:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"{prefix}{path}.{key}: must be a number, got {value!r}")
            value = value * factor
        kw[name] = value
    return kw


def make_brakes(spec: Mapping[str, Any], *, where: str = "") -> BrakeParams:
    """Build BrakeParams from a TOML-like mapping (e.g. the ``[brakes]`` table of a scenario).

    Keys: ``actuator`` ("hydraulic" | "quantised" | "electric_motor"), ``dead_time_s`` (or
    ``dead_time_ms``), and tables ``pedal``, ``front``, ``rear``, ``modulator``, ``regen``
    (present -> regen on; ``regen = false`` -> off), ``quantiser``, ``motor`` whose keys are the
    fields of the matching *Params class; a ``*_pa`` field may be given in bar as ``*_bar``,
    ``*_pa_per_s`` as ``*_bar_per_s``, ``*_s`` as ``*_ms``, ``*_m2`` as ``*_cm2``. Unknown keys
    and out-of-range values raise ParameterError naming ``where``, the key and the allowed values.
    Missing keys take the defaults; an axle table may give any subset of its fields.
    """
    prefix = f"{where}: " if where else ""
    root = "brakes"
    if not isinstance(spec, Mapping):
        raise ParameterError(f"{prefix}{root}: must be a table (mapping), got {spec!r}")
    allowed_top = sorted(set(_spellings(_TOP_SCALARS)) | set(_SECTIONS))
    for key in spec:
        if key not in allowed_top:
            raise ParameterError(
                f"{prefix}{root}.{key}: unknown key; allowed keys: {', '.join(allowed_top)}"
            )
    top_table = {k: v for k, v in spec.items() if k not in _SECTIONS}
    kwargs = _convert_table(top_table, _TOP_SCALARS, root, prefix)
    top_keys = _spec_keys(top_table, _TOP_SCALARS)
    for section, cls in _SECTIONS.items():
        if section not in spec:
            continue
        table = spec[section]
        path = f"{root}.{section}"
        if section == "regen" and isinstance(table, bool):
            kwargs["regen"] = RegenParams() if table else None
            continue
        names = [f.name for f in fields(cls)]
        kw = _convert_table(table, names, path, prefix)
        try:
            if cls is AxleBrakeParams:
                base = default_front_axle() if section == "front" else default_rear_axle()
                kwargs[section] = replace(base, **kw)
            else:
                kwargs[section] = cls(**kw)
        except ParameterError as err:
            raise _spec_error(err, prefix, path, _spec_keys(table, names)) from None
    try:
        return BrakeParams(**kwargs)
    except ParameterError as err:
        raise _spec_error(err, prefix, root, top_keys) from None


def _spec_keys(table: Mapping[str, Any], names: Sequence[str]) -> dict[str, str]:
    """field name -> the key the spec used for it."""
    spell = _spellings(names)
    return {spell[key][0]: key for key in table if key in spell}


def _spec_error(
    err: ParameterError, prefix: str, path: str, keys: Mapping[str, str]
) -> ParameterError:
    fname = getattr(err, "field", None)
    if fname is None:
        return ParameterError(f"{prefix}{path}: {err}")
    key = keys.get(fname, fname)
    reason = getattr(err, "reason", str(err))
    where = f"{path}.{key}" if key == fname else f"{path}.{key} (as {fname})"
    new = ParameterError(f"{prefix}{where}: {reason}")
    new.reason = reason  # type: ignore[attr-defined]
    new.field = fname  # type: ignore[attr-defined]
    return new
