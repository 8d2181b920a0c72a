"""The controller interface and registry (dm_control-suite style: ``@register(name, ...)``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any

from abs_mj.controllers.coordinator import COORDINATOR_FIELDS, coordinator_params
from abs_mj.errors import ParameterError
from abs_mj.interfaces import BrakeCommand, Controller, Coordinator, WheelMeasurement

__all__ = [
    "PRESETS",
    "REGISTRY",
    "BrakeCommand",
    "Controller",
    "ControllerInfo",
    "Coordinator",
    "WheelMeasurement",
    "make",
    "make_coordinator",
    "register",
    "resolve_preset",
]


@dataclass(frozen=True)
class ControllerInfo:
    name: str
    description: str
    paper: str
    factory: Callable[..., Controller]
    params: type | None
    coordinator: Callable[..., Coordinator] | None = None
    """Vehicle-level combiner, built from ``controller.coordinator`` and the controller's period
    (None: commands pass unchanged)."""
    presets: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Named parameter sets over the dataclass defaults (the paper's values), e.g. ``full_car``:
    the values that make the paper's controller work on this project's hydraulic full car."""


REGISTRY: dict[str, ControllerInfo] = {}

PRESETS = ("paper", "full_car")
"""Parameter presets: ``paper`` is the dataclass defaults (the paper's values, for its quarter car);
``full_car`` is a family's set for the full car (hydraulic brakes, estimated reference speed) where it
registers one, else the paper's values too."""


def resolve_preset(preset: str, *, vehicle_model: str) -> str:
    """The preset a scenario's ``controller.preset`` names: ``auto`` is ``full_car`` on the full car
    and ``paper`` on the quarter cars."""
    if preset == "auto":
        return "full_car" if vehicle_model == "car" else "paper"
    if preset not in PRESETS:
        raise ParameterError(
            f"controller.preset: unknown preset {preset!r}; allowed: {['auto', *PRESETS]}"
        )
    return preset


def register(
    name: str,
    *,
    description: str,
    paper: str,
    params: type | None = None,
    coordinator: Callable[..., Coordinator] | None = None,
    presets: Mapping[str, Mapping[str, Any]] | None = None,
) -> Callable[[Callable[..., Controller]], Callable[..., Controller]]:
    """Class decorator: ``@register("pi", description=..., paper=...)``. ``presets`` maps a preset
    name of PRESETS (not ``paper``: that is the defaults) to parameter overrides."""

    def deco(factory: Callable[..., Controller]) -> Callable[..., Controller]:
        if name in REGISTRY:
            raise ValueError(f"controller {name!r} registered twice")
        for key in presets or {}:
            if key not in PRESETS or key == "paper":
                raise ValueError(f"controller {name!r}: preset {key!r} is not one of {PRESETS[1:]}")
        info = ControllerInfo(
            name, description, paper, factory, params, coordinator, dict(presets or {})
        )
        for key in info.presets:  # a bad preset fails at import, not in the first full-car run
            _params(name, None, f"controller {name!r} preset {key!r}", preset=key, info=info)
        REGISTRY[name] = info
        return factory

    return deco


def _params(
    name: str,
    params: Mapping[str, Any] | None,
    where: str,
    *,
    preset: str = "paper",
    info: ControllerInfo | None = None,
) -> tuple[ControllerInfo, Any]:
    if info is None:
        try:
            info = REGISTRY[name]
        except KeyError:
            raise ParameterError(
                f"{where}.name: unknown controller {name!r}; allowed: {sorted(REGISTRY)}"
            ) from None
    if preset not in PRESETS:
        raise ParameterError(f"{where}.preset: unknown preset {preset!r}; allowed: {list(PRESETS)}")
    given = dict(params or {})
    params = dict(info.presets.get(preset, {}))
    params.update(given)  # the scenario's own values win over the preset's
    if info.params is None:
        if given:
            raise ParameterError(
                f"{where}: controller {name!r} takes no parameters, got {sorted(params)}"
            )
        return info, None
    assert is_dataclass(info.params)
    allowed = {f.name: f for f in fields(info.params)}
    for key, value in params.items():
        if key not in allowed and key in COORDINATOR_FIELDS:
            raise ParameterError(
                f"{where}.params.{key}: a coordinator setting, no longer a "
                f"controller parameter; set controller.coordinator.{key}"
            )
        if key not in allowed:
            raise ParameterError(
                f"{where}.params.{key}: unknown parameter of {name!r}; allowed: {sorted(allowed)}"
            )
        if not isinstance(value, (int, float, bool, str)):
            raise ParameterError(
                f"{where}.params.{key}: must be a number, boolean or string, got {value!r}"
            )
    try:
        return info, info.params(**params)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    except TypeError as exc:
        raise ParameterError(f"{where}.params: {exc}") from None


def make(
    name: str,
    *,
    params: Mapping[str, Any] | None = None,
    preset: str = "paper",
    where: str = "controller",
) -> Controller:
    """Build one controller by registry name; ``params`` override the preset's values, which
    override the parameter dataclass defaults (``paper``: the defaults alone)."""
    info, p = _params(name, params, where, preset=preset)
    return info.factory() if p is None else info.factory(p)


def make_coordinator(
    name: str,
    *,
    params: Mapping[str, Any] | None = None,
    preset: str = "paper",
    coordinator: Mapping[str, Any] | None = None,
    where: str = "controller",
    torque_gain_nm_per_pa: Sequence[float] | None = None,
) -> Coordinator | None:
    """The vehicle-level combiner of a controller family, or None if it has none. ``coordinator``
    is the scenario's ``controller.coordinator`` table (CoordinatorParams fields); the combiner
    runs at the controller's period. ``torque_gain_nm_per_pa`` (per wheel, the brake calibration
    the unit knows) lets it limit torque demands in the pressure domain; without it torque
    demands pass its pressure limits."""
    info, p = _params(name, params, where, preset=preset)
    block = coordinator_params(coordinator, where)
    if info.coordinator is None:
        return None
    kw: dict[str, Any] = {"period_s": 0.005 if p is None else p.period_s}
    if torque_gain_nm_per_pa is not None:
        kw["torque_gain_nm_per_pa"] = tuple(torque_gain_nm_per_pa)
    return info.coordinator(block, **kw)
