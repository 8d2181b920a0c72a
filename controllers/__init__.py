"""Per-wheel ABS controllers: plain objects that see measurements and return brake commands.

They know nothing of MuJoCo or CAN (docs/architecture.md). Every controller is registered by name
in ``REGISTRY`` with a one-line description and the paper it comes from; ``make(name, **params)``
builds one per wheel, ``make_coordinator`` the vehicle-level coordinator of its family.
"""

from __future__ import annotations

# Importing the families registers them.
from abs_mj.controllers import baseline as _baseline  # noqa: F401
from abs_mj.controllers import dash2012 as _dash2012  # noqa: F401
from abs_mj.controllers import estimator as _estimator  # noqa: F401
from abs_mj.controllers import li2020 as _li2020  # noqa: F401
from abs_mj.controllers import mauer1995 as _mauer1995  # noqa: F401
from abs_mj.controllers import rule_based as _rule_based  # noqa: F401
from abs_mj.controllers import slip as _slip  # noqa: F401
from abs_mj.controllers import yi2002 as _yi2002  # noqa: F401
from abs_mj.controllers.base import (
    PRESETS,
    REGISTRY,
    BrakeCommand,
    Controller,
    ControllerInfo,
    Coordinator,
    WheelMeasurement,
    make,
    make_coordinator,
    register,
    resolve_preset,
)
from abs_mj.controllers.coordinator import AbsCoordinator, CoordinatorParams, coordinator_params

__all__ = [
    "PRESETS",
    "REGISTRY",
    "AbsCoordinator",
    "BrakeCommand",
    "Controller",
    "ControllerInfo",
    "Coordinator",
    "CoordinatorParams",
    "WheelMeasurement",
    "coordinator_params",
    "make",
    "make_coordinator",
    "register",
    "resolve_preset",
]
