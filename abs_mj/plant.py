"""The MuJoCo adapter: measures each wheel, asks the pure tyre and road models for forces, applies them.

MuJoCo's contact is disabled in every abs-mj model; the tyres are ours. The adapter is installed as
MuJoCo's control callback (``mujoco.set_mjcb_control``), which MuJoCo calls inside ``mj_step`` after
positions and velocities are known and before accelerations are computed, so forces written to
``xfrc_applied`` act in the same step. Brake torque is set as the spin joint's dry friction
(``dof_frictionloss``) before the step, so MuJoCo's constraint solver makes a held wheel stick and
never lets a brake spin a wheel backwards.

MuJoCo callbacks are global to the process: one ``Plant`` may be installed at a time (``installed()``
context manager); an attempt to install a second raises.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from abs_mj import models
from abs_mj.errors import ModelError, SimulationError
from abs_mj.road import Road
from abs_mj.tyre import FrictionModel
from abs_mj.tyre_force import (
    AeroParams,
    SurfaceConstants,
    TyreParams,
    drag_force,
    horizontal_forces,
    rolling_resistance_moment,
    slip_step,
    vertical_force,
)

WHEEL_KEYS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
MODELS_DIR = Path(models.__file__).resolve().parent
MODEL_FILES = {
    "car": "car.xml",
    "quarter_rigid": "quarter_car_rigid.xml",
    "quarter_mauer": "quarter_car_mauer.xml",
}

_active_plant: Plant | None = None


def model_path(name: str) -> Path:
    """Path of a built-in model by name (``car``, ``quarter_rigid``, ``quarter_mauer``)."""
    try:
        return MODELS_DIR / MODEL_FILES[name]
    except KeyError:
        raise ModelError(
            f"vehicle.model: unknown model {name!r}; allowed: {sorted(MODEL_FILES)}"
        ) from None


@dataclass(frozen=True)
class WheelIds:
    key: str
    body: int
    spin_dof: int
    spin_qpos: int
    axle: str  # "front" or "rear"


def _find(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, *, required: bool = True) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0 and required:
        raise ModelError(f"model has no {obj.name.removeprefix('mjOBJ_').lower()} named {name!r}")
    return i


class Plant:
    """Tyre, road and resistance forces for one MuJoCo model and data.

    ``surfaces[i]`` is the friction model of ``road.friction.surfaces[i]``. The brake torque of wheel
    i [N m, >= 0] is taken from ``brake_torque_nm[i]`` before every step (see ``apply_brakes``).
    Per-wheel outputs of the last evaluation are plain lists (``fz_n``, ``fx_n``, ``fy_n``,
    ``slip_x``, ``slip_y``, ``omega_radps``, ``radius_m``, ``surface``) for logging.
    """

    WHEEL_BLOCK_FIELDS: tuple[str, ...] = ()
    """Names of the per-wheel arrays kept as rows of one block (``wheel_block``); none here."""

    def __init__(
        self,
        *,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        road: Road,
        surfaces: Sequence[FrictionModel],
        tyre: TyreParams,
        aero: AeroParams,
        load_transfer_h_over_l: float = 0.0,
    ) -> None:
        if len(surfaces) != len(road.friction.surfaces):
            raise ModelError("one friction model is needed per road surface")
        self.model = model
        self.data = data
        self.road = road
        self.tyre = tyre
        self.aero = aero
        self.surface_consts = [SurfaceConstants.of(s) for s in surfaces]
        self.load_transfer_h_over_l = float(load_transfer_h_over_l)
        self.total_mass_kg = float(sum(model.body_mass))
        self.chassis = _find(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        wheels = []
        for key in WHEEL_KEYS:
            body = _find(model, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{key}", required=False)
            if body < 0:
                continue
            jnt = _find(model, mujoco.mjtObj.mjOBJ_JOINT, f"spin_{key}")
            wheels.append(
                WheelIds(
                    key=key,
                    body=body,
                    spin_dof=int(model.jnt_dofadr[jnt]),
                    spin_qpos=int(model.jnt_qposadr[jnt]),
                    axle="front" if key[0] == "f" else "rear",
                )
            )
        if not wheels:
            raise ModelError("model has no body named wheel_fl/fr/rl/rr")
        self.wheels: tuple[WheelIds, ...] = tuple(wheels)
        n = len(wheels)
        self.brake_torque_nm = [0.0] * n
        self.u_m = [0.0] * n
        self.w_m = [0.0] * n
        self.fz_n = [0.0] * n
        self.fx_n = [0.0] * n
        self.fy_n = [0.0] * n
        self.slip_x = [0.0] * n
        self.slip_y = [0.0] * n
        self.omega_radps = [0.0] * n
        self.radius_m = [tyre.unloaded_radius_m] * n
        self.wheel_speed_mps = [0.0] * n  # ground speed of each wheel centre
        self.surface = [0] * n
        self.penetration_m = [0.0] * n
        # Energy dissipated by our force elements [J], accumulated only in armed steps.
        self.energy = {
            "tyre_slip": 0.0,
            "tyre_vertical_damping": 0.0,
            "rolling_resistance": 0.0,
            "aero": 0.0,
            "load_transfer": 0.0,
        }
        self.tyre_spring_energy_j = 0.0
        self.eval_time_s = 0.0  # sim time of the state the outputs were computed from
        self._armed = False
        self._vel = np.zeros(6)
        self._dt = float(model.opt.timestep)

    def optimal_slip(self, i: int) -> float:
        """Slip at the friction peak of the surface under wheel i (for the oracle reference only).

        A curve that keeps rising to slip 1 (ice: C3 = 0) has its 'peak' at lock; the oracle then
        gets the smallest slip reaching 99 % of the maximum, the slip a controller should hold.
        """
        from abs_mj.tyre import peak

        model = self.surface_consts[self.surface[i]].model
        v, fz = float(self.wheel_speed_mps[i]), float(self.fz_n[i])
        s_peak, mu_peak = peak(model, speed_mps=v, load_n=fz)
        if s_peak < 0.999:
            return s_peak
        lo, hi = 0.0, 1.0  # mu rises monotonically here: bisection for mu(s) = 0.99 mu_peak
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if model.mu(mid, v, fz) < 0.99 * mu_peak else (lo, mid)
        return hi

    # -- installation ---------------------------------------------------------------------------
    @contextlib.contextmanager
    def installed(self) -> Iterator[Plant]:
        """Install this plant as MuJoCo's control callback for the duration of the block."""
        global _active_plant
        if _active_plant is not None:
            raise SimulationError(
                "another Plant is already installed; MuJoCo callbacks are process-global"
            )
        _active_plant = self
        mujoco.set_mjcb_control(self._callback)
        try:
            yield self
        finally:
            mujoco.set_mjcb_control(None)
            _active_plant = None

    def step(self) -> None:
        """One physics step with tyre-state integration (the callback advances u, w)."""
        m = self.model
        for i, wh in enumerate(self.wheels):
            m.dof_frictionloss[wh.spin_dof] = self.brake_torque_nm[i]
        self._armed = True
        try:
            mujoco.mj_step(m, self.data)
        finally:
            self._armed = False

    def quiet_steps(self, brake_addr: int, target_pa: float, n: int) -> int:
        """Steps taken in one native call: none for the Python plant (the run loop steps it)."""
        return 0

    def forward(self) -> None:
        """Recompute forces for the current state without advancing any tyre state."""
        mujoco.mj_forward(self.model, self.data)

    def reset_state(self) -> None:
        """Zero the tyre deflections, brake torques and energy accumulators (start of a run)."""
        for i, wh in enumerate(self.wheels):
            self.u_m[i] = 0.0
            self.w_m[i] = 0.0
            self.brake_torque_nm[i] = 0.0
            self.model.dof_frictionloss[wh.spin_dof] = 0.0
        for key in self.energy:
            self.energy[key] = 0.0
        self.error = None

    # -- the callback -----------------------------------------------------------------------------
    def _callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        try:
            self._apply(m, d)
        except Exception as exc:  # an exception inside a MuJoCo callback would be lost; keep it
            self.error = exc
            d.xfrc_applied[:] = 0.0

    error: Exception | None = None

    def _apply(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        p = self.tyre
        road_h = self.road.height
        road_f = self.road.friction
        armed = self._armed
        dt = self._dt
        t = d.time
        self.eval_time_s = t
        vel = self._vel
        r0 = p.unloaded_radius_m
        xfrc = d.xfrc_applied
        energy = self.energy
        spring_e = 0.0
        total_fx = 0.0
        for i, wh in enumerate(self.wheels):
            b = wh.body
            px, py, pz = d.xpos[b]
            xm = d.xmat[b]
            ax, ay, az = xm[1], xm[4], xm[7]  # wheel axle (body y axis) in world
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
            wx, wy, wz, vxw, vyw, vzw = vel
            h = road_h.height_m(x_m=px, y_m=py)
            hx, hy = road_h.slope(x_m=px, y_m=py)
            inv = 1.0 / math.sqrt(hx * hx + hy * hy + 1.0)
            nx, ny, nz = -hx * inv, -hy * inv, inv
            dist = (pz - h) * nz  # distance from wheel centre to the road's tangent plane
            pen = r0 - dist
            pen_rate = -(vzw - hx * vxw - hy * vyw) * nz
            # heading e_x = axle x normal; lateral e_y = normal x heading (left)
            ex, ey, ez = ay * nz - az * ny, az * nx - ax * nz, ax * ny - ay * nx
            inv = 1.0 / math.sqrt(ex * ex + ey * ey + ez * ez)
            ex, ey, ez = ex * inv, ey * inv, ez * inv
            lx, ly, lz = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex
            vx = vxw * ex + vyw * ey + vzw * ez
            vy = vxw * lx + vyw * ly + vzw * lz
            omega = wx * lx + wy * ly + wz * lz
            radius = dist if dist < r0 else r0
            fz = vertical_force(p, penetration_m=pen, penetration_rate_mps=pen_rate)
            cx, cy, cz = px - dist * nx, py - dist * ny, pz - dist * nz  # contact point
            k = road_f.surface_index(x_m=cx, y_m=cy, t_s=t)
            sc = self.surface_consts[k]
            u, w = self.u_m[i], self.w_m[i]
            if armed:
                u, w = slip_step(
                    p,
                    vx_mps=vx,
                    vy_mps=vy,
                    omega_radps=omega,
                    radius_m=radius,
                    u_m=u,
                    w_m=w,
                    dt_s=dt,
                )
            fx, fy, sx, sy, u, w = horizontal_forces(
                p,
                sc,
                vx_mps=vx,
                vy_mps=vy,
                omega_radps=omega,
                radius_m=radius,
                load_n=fz,
                u_m=u,
                w_m=w,
            )
            my = rolling_resistance_moment(p, load_n=fz, omega_radps=omega, radius_m=radius)
            mz = -p.pneumatic_trail_m * fy
            fwx = fx * ex + fy * lx + fz * nx
            fwy = fx * ey + fy * ly + fz * ny
            fwz = fx * ez + fy * lz + fz * nz
            rx, ry, rz = cx - px, cy - py, cz - pz  # wheel CoM is at its centre
            row = xfrc[b]
            row[0] = fwx
            row[1] = fwy
            row[2] = fwz
            row[3] = ry * fwz - rz * fwy + my * lx + mz * nx
            row[4] = rz * fwx - rx * fwz + my * ly + mz * ny
            row[5] = rx * fwy - ry * fwx + my * lz + mz * nz
            if armed:
                # velocity of the wheel's material point at the contact patch: v + omega x r
                vpx = vxw + wy * rz - wz * ry
                vpy = vyw + wz * rx - wx * rz
                vpz = vzw + wx * ry - wy * rx
                vsx = vpx * ex + vpy * ey + vpz * ez
                vsy = vpx * lx + vpy * ly + vpz * lz
                energy["tyre_slip"] -= (fx * vsx + fy * vsy) * dt
                if fz > 0.0:
                    fz_spring = min(fz, p.vertical_stiffness_n_per_m * pen)
                    energy["tyre_vertical_damping"] += (fz - fz_spring) * pen_rate * dt
                energy["rolling_resistance"] -= my * omega * dt
                energy["tyre_slip"] -= mz * (wx * nx + wy * ny + wz * nz) * dt
            if pen > 0.0:
                spring_e += 0.5 * p.vertical_stiffness_n_per_m * pen * pen
            self.u_m[i] = u
            self.w_m[i] = w
            self.fz_n[i] = fz
            self.fx_n[i] = fx
            self.fy_n[i] = fy
            self.slip_x[i] = sx
            self.slip_y[i] = sy
            self.omega_radps[i] = omega
            self.radius_m[i] = radius
            self.wheel_speed_mps[i] = math.hypot(vx, vy)
            self.surface[i] = k
            self.penetration_m[i] = pen
            total_fx += fx
        self.tyre_spring_energy_j = spring_e
        # Body forces: aerodynamic drag at the chassis CoM and Mauer's load transfer F_B h / L.
        c = self.chassis
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, c, vel, 0)
        vxw, vyw, vzw = vel[3], vel[4], vel[5]
        speed = math.hypot(vxw, vyw)
        row = xfrc[c]
        row[:] = 0.0
        if speed > 1e-9:
            fd = drag_force(self.aero, speed_mps=speed)
            row[0] = -fd * vxw / speed
            row[1] = -fd * vyw / speed
            if armed:
                energy["aero"] += fd * speed * dt
        if self.load_transfer_h_over_l:
            # Mauer Fig. 1: braking force F_B adds F_B h / L of vertical load at the front (down on
            # M), and the mass that load stands for, dM = |F_B| h / (L g), is decelerated too (Mauer
            # modifies M_L): the extra horizontal force -dM F_B / (M + dM) keeps the deceleration
            # within mu g.
            fzl = total_fx * self.load_transfer_h_over_l
            dm = -fzl / 9.81
            fxl = -dm * total_fx / (self.total_mass_kg + dm) if dm > 0.0 else 0.0
            row[0] += fxl
            row[2] += fzl
            if armed:
                energy["load_transfer"] -= (fzl * vzw + fxl * vxw) * dt


def assert_finite(d: mujoco.MjData, *, where: str) -> None:
    """Raise SimulationError if the MuJoCo state has diverged."""
    # one reduction each: a NaN or inf anywhere makes the sum non-finite
    if not (math.isfinite(float(d.qpos.sum())) and math.isfinite(float(d.qvel.sum()))):
        raise SimulationError(
            f"{where}: the simulation diverged (non-finite state) at t = {d.time:.4f} s"
        )
