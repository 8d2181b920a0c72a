"""The native twin of the hydraulic brakes, and the factory that chooses it.

For the hydraulic actuator without regen (the full car's default), ``NativeBrakeSystem.step``
hands the pedal target and the encoded commands to ``abs_brakes_step`` of ``abs_mj.native`` (a
line-by-line port of Pedal.step and HydraulicModulator._step_encoded in abs_native.c), one ctypes
call per step, bit-identical to the Python BrakeSystem, which stays the reference
(tests/test_native_brakes.py). ``make_brake_system`` returns it where it applies and the library
is there, else the Python BrakeSystem, as ``NativePlant`` falls back to ``Plant``.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from abs_mj import native
from abs_mj.brakes.hydraulics import HydraulicModulator, Pedal
from abs_mj.brakes.params import BrakeParams, check_dt
from abs_mj.brakes.system import BrakeSystem, View
from abs_mj.errors import ParameterError
from abs_mj.interfaces import Command, PressureDemand, ValveMode, encode_command

#: Use the native brake hydraulics where they apply (tests switch this off to get the reference).
NATIVE_BRAKES = True

_MODE_OF = (ValveMode.DECREASE, ValveMode.HOLD, ValveMode.INCREASE)  # index: mode + 1


class _ModeView(View):
    """Read-only view of the native per-wheel valve modes (int32 -1 / 0 / 1) as ValveMode."""

    __slots__ = ()

    def __getitem__(self, i):  # type: ignore[override]
        v = self._d[i]
        if isinstance(i, slice):
            return [_MODE_OF[x + 1] for x in v]
        return _MODE_OF[v + 1]

    def __iter__(self) -> Iterator:
        return (_MODE_OF[x + 1] for x in self._d)


def native_brakes_lib() -> Any:
    """The configured native library, or None (said once per reason, shared with the plant)."""
    lib = native.load()
    if lib is None:
        native.warn_once(native.unavailable_reason() or "unknown reason", stacklevel=3)
    return lib


def native_applies(params: Any, *, n_wheels: int, dt_s: Any) -> bool:
    """True if the native twin can run these brakes: valid arguments, the hydraulic actuator and
    no regen."""
    if not (
        isinstance(params, BrakeParams)
        and params.actuator == "hydraulic"
        and params.regen is None
        and n_wheels in (1, 4)
    ):
        return False
    try:
        check_dt("BrakeSystem", dt_s)
    except ParameterError:
        return False
    return True


def make_brake_system(
    params: BrakeParams | None = None, *, n_wheels: int = 4, dt_s: float
) -> BrakeSystem:
    """A NativeBrakeSystem where it applies (``native_applies``, ``NATIVE_BRAKES``) and the
    library loads, else the Python BrakeSystem; both take the same arguments and give the same
    results bit for bit."""
    p = BrakeParams() if params is None else params
    if NATIVE_BRAKES and native_applies(p, n_wheels=n_wheels, dt_s=dt_s):
        lib = native_brakes_lib()
        if lib is not None:
            return NativeBrakeSystem(p, n_wheels=n_wheels, dt_s=dt_s, lib=lib)
    return BrakeSystem(p, n_wheels=n_wheels, dt_s=dt_s)


class NativeBrakeSystem(BrakeSystem):
    """BrakeSystem (hydraulic, no regen) with Pedal.step and the wheels' modulators in C.

    The state lives in a ``native.BrakesStruct``: pressure_pa, torque_nm, ... are views of its
    arrays; the Pedal and HydraulicModulator objects are refreshed from it when master_cylinder
    or _mods is read. ``lib``: the loaded library (``native.load()`` if None).
    """

    def __init__(
        self,
        params: BrakeParams | None = None,
        *,
        n_wheels: int = 4,
        dt_s: float,
        lib: Any = None,
    ) -> None:
        super().__init__(params, n_wheels=n_wheels, dt_s=dt_s)
        p = self.params
        if p.actuator != "hydraulic" or p.regen is not None:
            raise ParameterError(
                "NativeBrakeSystem.params: the native twin runs the hydraulic actuator without "
                f"regen, got actuator {p.actuator!r}, regen {p.regen!r}"
            )
        if lib is None:
            lib = native.load()
            if lib is None:
                raise ParameterError(
                    f"NativeBrakeSystem: native library unavailable: {native.unavailable_reason()}"
                )
        n = self.n_wheels
        st = native.BrakesStruct()
        st.abi = native.ABI
        st.n_wheels = n
        ped = self._pedal
        st.ped_max, st.ped_up, st.ped_down = ped._max, ped._up, ped._down
        st.ped_ratio, st.ped_knee, st.ped_slope = ped._ratio, ped._knee, ped._slope
        rings = []
        for w, m in enumerate(self._mod_list):
            st.is_front[w] = 1 if self._is_front[w] else 0
            st.delay[w] = m.delay_steps
            st.check[w] = 1 if m._check else 0
            st.gain[w] = m.torque_gain_nm_per_pa
            st.inv_gain[w] = m._inv_gain
            st.p0[w] = m._p0
            st.band[w] = m._band
            st.qi[w], st.ci[w], st.ii[w] = m._qi, m._ci, m._ii
            st.qd[w], st.cd[w], st.id[w] = m._qd, m._cd, m._id
            kb = (ctypes.c_int32 * max(1, m.delay_steps))()
            vb = (ctypes.c_double * max(1, m.delay_steps))()
            st.kbuf[w] = ctypes.addressof(kb)
            st.vbuf[w] = ctypes.addressof(vb)
            rings.append((kb, vb))
        self._native = st
        self._native_rings = rings  # keeps the ring buffers alive
        self._native_addr = ctypes.addressof(st)
        self._native_step = lib.abs_brakes_step
        self._native_reset = lib.abs_brakes_reset
        self._native_step_n = lib.abs_brakes_step_n
        self._cmd_kind = (ctypes.c_int32 * n).from_buffer(st, native.BrakesStruct.cmd_kind.offset)
        self._cmd_value = (ctypes.c_double * n).from_buffer(
            st, native.BrakesStruct.cmd_value.offset
        )
        self._cmd_obj: Any = None  # the commands object last encoded (list or tuple)
        self._cmd_snap: Any = None  # a copy of its entries (list)

        def arr(name: str, ct: Any) -> Any:
            return (ct * n).from_buffer(st, getattr(native.BrakesStruct, name).offset)

        self.pressure_pa = View(arr("pressure", ctypes.c_double))
        self.torque_nm = View(arr("torque", ctypes.c_double))
        # numpy views of the same C arrays, for callers that copy whole rows (the recorder)
        self._pressure_np = np.frombuffer(self.pressure_pa._d, dtype=np.float64)
        self._torque_np = np.frombuffer(self.torque_nm._d, dtype=np.float64)
        self.hydraulic_torque_nm = View(arr("hyd", ctypes.c_double))
        self.regen_torque_nm = View(arr("reg", ctypes.c_double))
        self.valve_mode = _ModeView(arr("mode", ctypes.c_int32))
        self.reset()

    @property
    def is_native(self) -> bool:
        return True

    def quiet_args(self, pedal: float | PressureDemand) -> tuple[int, float] | None:
        """(address of the C state, master-pressure target) for ``NativePlant.quiet_steps``, which
        repeats ``step`` with this pedal and the commands last given."""
        return self._native_addr, self._pedal.target_pa(pedal)

    def pressure_row_pa(self) -> Sequence[float]:
        """A numpy view of the C state's pressures [Pa]: one row copy instead of one element at a
        time (do not keep it)."""
        return self._pressure_np

    def torque_row_nm(self) -> Sequence[float]:
        return self._torque_np

    def _sync_from_native(self) -> None:
        """Copy the native state into the Pedal and HydraulicModulator objects."""
        st = self._native
        ped = self._pedal
        ped.master_pressure_pa = st.master
        ped.front_pressure_pa = st.front
        ped.rear_pressure_pa = st.rear
        for w, m in enumerate(self._mod_list):
            m.pressure_pa = st.pressure[w]
            m.torque_nm = st.hyd[w]
            m.valve_mode = _MODE_OF[st.mode[w] + 1]
            m._idx = st.idx[w]
            kb, vb = self._native_rings[w]
            for i in range(m.delay_steps):
                m._kbuf[i] = kb[i]
                m._vbuf[i] = vb[i]

    @property
    def master_cylinder(self) -> Pedal:
        self._sync_from_native()
        return self._pedal

    @property
    def _mods(self) -> list[HydraulicModulator]:
        self._sync_from_native()
        return self._mod_list

    @property
    def master_pressure_pa(self) -> float:
        return self._native.master

    @property
    def front_pressure_pa(self) -> float:
        return self._native.front

    @property
    def rear_pressure_pa(self) -> float:
        return self._native.rear

    def reset(self) -> None:
        super().reset()
        self._native_reset(self._native_addr)
        self._cmd_obj = None

    def _encode(self, commands: Sequence[Command], target: float) -> None:
        """Encode commands into the native command buffer. On an invalid entry, step what the
        Python path steps before it raises (the pedal and the wheels before it), then raise."""
        kinds = self._cmd_kind
        vals = self._cmd_value
        for w in range(self.n_wheels):
            try:
                kinds[w], vals[w] = encode_command(commands[w])
            except ParameterError:
                self._cmd_obj = None  # the buffer is half new: encode again next step
                self._native_step_n(self._native_addr, target, w)
                raise
        t = type(commands)
        if t is list:
            self._cmd_obj = commands
            self._cmd_snap = commands.copy()
        elif t is tuple:
            self._cmd_obj = commands
            self._cmd_snap = None
        else:
            self._cmd_obj = None

    def step(
        self,
        *,
        dt_s: float,
        pedal: float | PressureDemand,
        commands: Sequence[Command],
        wheel_speed_rad_s: Sequence[float] | None = None,
    ) -> None:
        self._check_step(dt_s, commands)
        target = self._pedal.target_pa(pedal)  # Pedal.step's target in Python, the rest in C
        # Commands are encoded only when they change: the same tuple, or the same list holding
        # the same (immutable) entries, identity for identity, needs no new encoding.
        s = self._cmd_snap
        if commands is not self._cmd_obj or (
            s is not None
            and not (
                (
                    commands[0] is s[0]
                    and commands[1] is s[1]
                    and commands[2] is s[2]
                    and commands[3] is s[3]
                )
                if self.n_wheels == 4
                else all(a is b for a, b in zip(commands, s))
            )
        ):
            self._encode(commands, target)
        self._native_step(self._native_addr, target)
