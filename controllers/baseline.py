"""Baselines without ABS logic: the pedal straight through, and a fixed wheel-pressure cap."""

from __future__ import annotations

from dataclasses import dataclass

from abs_mj.controllers.base import register
from abs_mj.interfaces import BrakeCommand, PressureDemand, WheelMeasurement
from abs_mj.validation import check_range


@register(
    "none",
    description="No ABS: the pedal passes straight through (wheels lock on hard braking)",
    paper="baseline",
)
class NoAbs:
    period_s = 0.005

    def reset(self) -> None:
        pass

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        return None


@dataclass(frozen=True)
class FixedPressureParams:
    pressure_bar: float = 40.0
    """Wheel-cylinder pressure cap [bar] (converted to Pa at this edge)."""

    def __post_init__(self) -> None:
        check_range("FixedPressureParams", "pressure_bar", self.pressure_bar, 0.0, 250.0, "bar")


@register(
    "fixed_pressure",
    description="Caps every wheel cylinder at a fixed pressure (no feedback)",
    paper="baseline",
    params=FixedPressureParams,
)
class FixedPressure:
    period_s = 0.005

    def __init__(self, params: FixedPressureParams = FixedPressureParams()) -> None:
        self.params = params
        self._cmd = PressureDemand(pressure_pa=params.pressure_bar * 1e5)

    def reset(self) -> None:
        pass

    def step(self, m: WheelMeasurement) -> BrakeCommand:
        return self._cmd
