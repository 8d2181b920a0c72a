"""The controller interface and registry (dm_control-suite style: ``@register(name, ...)``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Protocol

from abs_mj.brakes import PressureDemand, TorqueDemand, ValveCommand
from abs_mj.errors import ParameterError

BrakeCommand = PressureDemand | TorqueDemand | ValveCommand | None
"""What a controller returns: a pressure or torque demand, a valve mode, or None (no intervention:
the wheel cylinder follows the master cylinder)."""


@dataclass(frozen=True)
class WheelMeasurement:
    """What a real ABS unit knows about one wheel at a control instant (SI units)."""

    t_s: float
    wheel: str
    """"fl", "fr", "rl" or "rr"."""
    wheel_speed_radps: float
    """Measured wheel angular speed [rad/s]."""
    wheel_radius_m: float
    """Nominal rolling radius the unit is calibrated with [m]."""
    reference_speed_mps: float
    """Vehicle-level reference speed estimate [m/s]."""
    longitudinal_accel_mps2: float
    """Longitudinal acceleration from the accelerometer [m/s^2], negative when braking."""
    master_pressure_pa: float
    """Driver's master-cylinder pressure [Pa]."""
    vehicle_speed_mps: float | None = None
    """Measured vehicle speed [m/s], only where a paper assumes it is known."""
    wheel_pressure_pa: float = 0.0
    """Measured wheel-cylinder pressure [Pa] (pressure sensor of the hydraulic unit)."""
    true_optimal_slip: float | None = None
    """Slip at the friction peak of the surface under this wheel: given only to controllers whose
    class sets ``needs_truth = True`` (the oracle reference bound), never to real controllers."""


class Controller(Protocol):
    period_s: float
    """Sample period [s]; the run loop steps the controller every round(period_s / dt) physics steps."""

    def reset(self) -> None: ...

    def step(self, m: WheelMeasurement) -> BrakeCommand: ...


@dataclass(frozen=True)
class ControllerInfo:
    name: str
    description: str
    paper: str
    factory: Callable[..., Controller]
    params: type | None
    coordinator: Callable[..., "Coordinator"] | None = None
    """Vehicle-level combiner built with the same params object (None: commands pass unchanged)."""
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
        raise ParameterError(f"controller.preset: unknown preset {preset!r}; allowed: {['auto', *PRESETS]}")
    return preset


class Coordinator(Protocol):
    """Vehicle-level logic between the per-wheel controllers and the hydraulic unit (e.g. rear-axle
    select-low, yaw-moment build-up delay). Optional: a controller class may name one in its
    ``coordinator`` attribute; the run loop then passes the four commands through it."""

    def reset(self) -> None: ...

    def combine(self, measurements: "list[WheelMeasurement]", commands: "list[BrakeCommand]"
                ) -> "list[BrakeCommand]": ...


def register(name: str, *, description: str, paper: str, params: type | None = None,
             coordinator: Callable[..., "Coordinator"] | None = None,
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
        info = ControllerInfo(name, description, paper, factory, params, coordinator, dict(presets or {}))
        for key in info.presets:  # a bad preset fails at import, not in the first full-car run
            _params(name, None, f"controller {name!r} preset {key!r}", preset=key, info=info)
        REGISTRY[name] = info
        return factory

    return deco


def _params(name: str, params: Mapping[str, Any] | None, where: str, *, preset: str = "paper",
            info: ControllerInfo | None = None) -> tuple[ControllerInfo, Any]:
    if info is None:
        try:
            info = REGISTRY[name]
        except KeyError:
            raise ParameterError(f"{where}.name: unknown controller {name!r}; allowed: {sorted(REGISTRY)}") from None
    if preset not in PRESETS:
        raise ParameterError(f"{where}.preset: unknown preset {preset!r}; allowed: {list(PRESETS)}")
    given = dict(params or {})
    params = dict(info.presets.get(preset, {}))
    params.update(given)  # the scenario's own values win over the preset's
    if info.params is None:
        if given:
            raise ParameterError(f"{where}: controller {name!r} takes no parameters, got {sorted(params)}")
        return info, None
    assert is_dataclass(info.params)
    allowed = {f.name: f for f in fields(info.params)}
    for key, value in params.items():
        if key not in allowed:
            raise ParameterError(f"{where}.params.{key}: unknown parameter of {name!r}; allowed: {sorted(allowed)}")
        if not isinstance(value, (int, float, bool, str)):
            raise ParameterError(f"{where}.params.{key}: must be a number, boolean or string, got {value!r}")
    try:
        return info, info.params(**params)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    except TypeError as exc:
        raise ParameterError(f"{where}.params: {exc}") from None


def make(name: str, *, params: Mapping[str, Any] | None = None, preset: str = "paper",
         where: str = "controller") -> Controller:
    """Build one controller by registry name; ``params`` override the preset's values, which
    override the parameter dataclass defaults (``paper``: the defaults alone)."""
    info, p = _params(name, params, where, preset=preset)
    return info.factory() if p is None else info.factory(p)


def make_coordinator(name: str, *, params: Mapping[str, Any] | None = None, preset: str = "paper",
                     where: str = "controller", torque_gain_nm_per_pa: Sequence[float] | None = None,
                     ) -> "Coordinator | None":
    """The vehicle-level combiner of a controller family, or None if it has none.
    ``torque_gain_nm_per_pa`` (per wheel, the brake calibration the unit knows) lets it limit
    torque demands in the pressure domain; without it torque demands pass its pressure limits."""
    info, p = _params(name, params, where, preset=preset)
    if info.coordinator is None:
        return None
    kw = {} if torque_gain_nm_per_pa is None else {"torque_gain_nm_per_pa": tuple(torque_gain_nm_per_pa)}
    return info.coordinator(**kw) if p is None else info.coordinator(p, **kw)
