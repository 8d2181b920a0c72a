"""Brake models of abs-mj: pure Python, MuJoCo-free, stepped at the physics step (SI units; bar
and ms only in ``make_brakes`` spellings). Signal path of one wheel (hydraulic actuator)::

    pedal -> Pedal (master cylinder ramp + front/rear proportioning) -> axle inlet pressure
    controller command -> dead time -> HydraulicModulator valves (Li 2020 eq. 16-17)
    wheel-cylinder pressure -> torque 2 p A mu r (Li eq. 18)  [+ RegenerativeBrake, eq. 19-20]

Other wheel actuators (``BrakeParams.actuator``): ``"quantised"`` (Mauer 1995) and
``"electric_motor"`` (Dash & Subudhi 2012 eq. 17). The modules: ``params`` (parameters and
defaults), ``hydraulics``, ``actuators``, ``wheels`` (one step interface per wheel), ``system``
(BrakeSystem, the Python reference), ``native`` (its C twin and ``make_brake_system``), ``spec``
(``make_brakes``). The models, units and the valve law in bar: docs/brakes.md.
"""

from abs_mj.brakes.actuators import ElectricMotorBrake, QuantisedTorqueActuator, RegenerativeBrake
from abs_mj.brakes.hydraulics import HydraulicModulator, Pedal, proportioned_pressure_pa
from abs_mj.brakes.native import NativeBrakeSystem, make_brake_system
from abs_mj.brakes.params import (
    ACTUATORS,
    BAR_PA,
    REGEN_AXLES,
    AxleBrakeParams,
    BrakeParams,
    ElectricMotorParams,
    ModulatorParams,
    PedalParams,
    QuantiserParams,
    RegenParams,
    dead_time_steps,
    default_front_axle,
    default_rear_axle,
    wheel_torque_gains,
)
from abs_mj.brakes.spec import make_brakes
from abs_mj.brakes.system import BrakeSystem
from abs_mj.interfaces import (
    KIND_DRIVER,
    KIND_PRESSURE,
    KIND_TORQUE,
    KIND_VALVE,
    Command,
    PressureDemand,
    TorqueDemand,
    ValveCommand,
    ValveMode,
    bad_command,
    encode_command,
)

__all__ = [
    "ACTUATORS",
    "BAR_PA",
    "KIND_DRIVER",
    "KIND_PRESSURE",
    "KIND_TORQUE",
    "KIND_VALVE",
    "REGEN_AXLES",
    "AxleBrakeParams",
    "BrakeParams",
    "BrakeSystem",
    "Command",
    "ElectricMotorBrake",
    "ElectricMotorParams",
    "HydraulicModulator",
    "ModulatorParams",
    "NativeBrakeSystem",
    "Pedal",
    "PedalParams",
    "PressureDemand",
    "QuantisedTorqueActuator",
    "QuantiserParams",
    "RegenParams",
    "RegenerativeBrake",
    "TorqueDemand",
    "ValveCommand",
    "ValveMode",
    "bad_command",
    "dead_time_steps",
    "default_front_axle",
    "default_rear_axle",
    "encode_command",
    "make_brake_system",
    "make_brakes",
    "proportioned_pressure_pa",
    "wheel_torque_gains",
]
