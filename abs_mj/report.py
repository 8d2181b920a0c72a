"""Plots, a text summary and a chase-camera video of one MCAP run log (``abs-mj report RUN.mcap``).

Figures in the style of the ABS papers' result plots, from the logged signals only:

* ``speeds.png``   vehicle speed and circumferential wheel speeds (omega R) against time;
* ``slip.png``     longitudinal slip of each wheel, with the lock threshold and the surfaces' peak slip;
* ``brakes.png``   master and wheel-cylinder pressure, and brake torque;
* ``friction.png`` friction used (sqrt(Fx^2 + Fy^2) / Fz) against slip, one panel per wheel, over the
  mu-slip curves of the scenario's surfaces (``abs_mj.tyre`` models, as the run built them);
* ``path.png``     (full car) the path over the road's friction zones, yaw angle and yaw rate;
* ``summary.txt``  the run's metrics, events and provenance.

Video: frames from the chase camera (``abs_mj.scene``), posed from the log's ``/qpos`` channel (or a
re-simulation when the log has none), encoded as ``chase.mp4`` when an encoder is available
(imageio-ffmpeg's bundled ffmpeg, or ffmpeg on PATH), else ``chase.gif`` (Pillow); a PNG strip of a
few frames (``chase_frames.png``) is written as well. Without an offscreen OpenGL context the video is
skipped with a note saying why.
"""

from __future__ import annotations

import dataclasses
import io
import math
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from abs_mj.errors import RunLogError
from abs_mj.log import RunLog

__all__ = ["Report", "render_video", "summary_text", "write_report"]

WHEEL_COLORS = {"fl": "tab:blue", "fr": "tab:orange", "rl": "tab:green", "rr": "tab:red"}
KMH = 3.6


@dataclasses.dataclass
class Report:
    files: list[Path]
    summary: str
    notes: list[str]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _onset(log: RunLog) -> float | None:
    return next((t for t, n, _ in log.run_events() if n == "brake_onset"), None)


def _stop(log: RunLog) -> float | None:
    return next((t for t, n, _ in log.run_events() if n == "standstill"), None)


def _mark(ax: Any, log: RunLog) -> None:
    for t, label in ((_onset(log), "brake onset"), (_stop(log), "standstill")):
        if t is not None:
            ax.axvline(t, color="0.5", lw=0.8, ls=":")
            ax.annotate(
                label,
                (t, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(2, -10),
                textcoords="offset points",
                fontsize=7,
                color="0.4",
            )


def _title(log: RunLog) -> str:
    info = log.run_info
    return f"{info.get('scenario', '?')}  (controller {info.get('controller', '?')})"


def _parts(log: RunLog) -> Any | None:
    try:
        from abs_mj.sim import build_parts

        return build_parts(log.scenario())
    except Exception:  # a log from another version: plots without the tyre curves
        return None


_PLOTTED = (
    "t_s",
    "speed_mps",
    "omega_radps",
    "radius_m",
    "slip_x",
    "pressure_pa",
    "torque_nm",
    "fz_n",
    "mu_used",
)
"""Signals every report plots (a log without them is not an abs-mj run log)."""
_PLOTTED_CAR = ("x_m", "y_m", "yaw_rad", "yaw_rate_radps")
"""And those of the full car's path plot."""


def _span(
    v: np.ndarray, lo: float = math.inf, hi: float = -math.inf, pad: float = 0.0
) -> tuple[float, float]:
    """(min - pad, max + pad) of the finite values of ``v``, widened to (lo, hi); (0, 1) when
    there are none (NaN rows, e.g. of a diverged run, are not drawn)."""
    f = v[np.isfinite(v)]
    if not len(f):
        return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else (0.0, 1.0)
    return min(lo, float(f.min()) - pad), max(hi, float(f.max()) + pad)


def write_report(
    log: RunLog,
    out_dir: str | Path,
    *,
    video: str = "auto",
    fps: int = 25,
    width: int = 640,
    height: int = 360,
) -> Report:
    """Write the figures, ``summary.txt`` and (``video`` != "none") the chase-camera video."""
    if video not in ("auto", "mp4", "gif", "strip", "none"):
        raise ValueError(f"video must be auto, mp4, gif, strip or none, got {video!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plt = _plt()
    log.check_contents()
    sig = log.signals
    if "t_s" not in sig or len(sig["t_s"]) < 2:
        raise RunLogError(
            log.path, f"too few samples to plot ({len(sig.get('t_s', ()))} on /vehicle, /wheels)"
        )
    wheels = log.wheels
    need = _PLOTTED + (_PLOTTED_CAR if len(wheels) > 1 else ())
    missing = [k for k in need if k not in sig]
    if missing:
        raise RunLogError(
            log.path, f"not an abs-mj run log: signals missing: {', '.join(missing[:6])}"
        )
    files: list[Path] = []
    notes: list[str] = []
    t = sig["t_s"]
    parts = _parts(log)
    scenario_cfg = log.scenario_mapping()
    lock_slip = float(scenario_cfg.get("metrics", {}).get("lock_slip", 0.95))

    # -- speeds --------------------------------------------------------------------------------------
    fig, ax = plt.subplots(figsize=(9, 4.2), dpi=110)
    ax.plot(t, sig["speed_mps"] * KMH, color="k", lw=1.6, label="vehicle")
    circ = sig.get("circ_speed_mps", sig["omega_radps"] * sig["radius_m"])
    for j, w in enumerate(wheels):
        ax.plot(
            t, circ[:, j] * KMH, lw=0.9, color=WHEEL_COLORS.get(w), label=f"wheel {w} (omega R)"
        )
    _mark(ax, log)
    ax.set(
        xlabel="time [s]", ylabel="speed [km/h]", title=f"Vehicle and wheel speeds: {_title(log)}"
    )
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    files.append(_save(fig, out / "speeds.png", plt))

    # -- slip ----------------------------------------------------------------------------------------
    fig, ax = plt.subplots(figsize=(9, 4.2), dpi=110)
    for j, w in enumerate(wheels):
        ax.plot(t, sig["slip_x"][:, j], lw=0.9, color=WHEEL_COLORS.get(w), label=f"{w}")
    ax.axhline(lock_slip, color="k", ls="--", lw=0.8, label=f"lock threshold {lock_slip:g}")
    if parts is not None:
        from abs_mj import tyre

        for name, model in zip(parts.road.friction.surfaces, parts.surfaces):
            s_opt, _ = tyre.peak(model)
            ax.axhline(s_opt, ls=":", lw=0.8, color=_surface_color(name))
            ax.annotate(
                f"peak slip {name.replace('_', ' ')} {s_opt:.2f}",
                (1.0, s_opt),
                xycoords=("axes fraction", "data"),
                xytext=(-3, -9 if s_opt > 0.9 else 2),
                textcoords="offset points",
                fontsize=7,
                color="0.3",
                ha="right",
            )
    _mark(ax, log)
    ax.set(
        xlabel="time [s]",
        ylabel="longitudinal slip [-]",
        title=f"Wheel slip: {_title(log)}",
        ylim=(-0.05, 1.05),
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    files.append(_save(fig, out / "slip.png", plt))

    # -- brakes --------------------------------------------------------------------------------------
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 6), dpi=110, sharex=True)
    if "master_pressure_pa" in sig:
        a1.plot(t, sig["master_pressure_pa"] / 1e5, color="k", ls="--", lw=1.0, label="master")
    for j, w in enumerate(wheels):
        a1.plot(t, sig["pressure_pa"][:, j] / 1e5, lw=0.9, color=WHEEL_COLORS.get(w), label=w)
        a2.plot(t, sig["torque_nm"][:, j], lw=0.9, color=WHEEL_COLORS.get(w), label=w)
    _mark(a1, log)
    _mark(a2, log)
    a1.set(ylabel="pressure [bar]", title=f"Brake pressure and torque: {_title(log)}")
    a2.set(xlabel="time [s]", ylabel="brake torque [N m]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    files.append(_save(fig, out / "brakes.png", plt))

    # -- friction used against the tyre curves ----------------------------------------------------------
    n = len(wheels)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(8 if n > 1 else 6, 3.4 * rows + 0.6),
        dpi=110,
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    onset = _onset(log)
    sel = t >= (onset if onset is not None else t[0])
    moving = sig["speed_mps"] > 0.5  # slip is undefined near standstill
    sel &= moving
    s_grid = np.linspace(0.0, 1.0, 401)
    v0 = float(sig["speed_mps"][sel][0]) if sel.any() else 0.0
    for j, w in enumerate(wheels):
        ax = axes[j // cols][j % cols]
        if parts is not None:
            load = float(np.mean(sig["fz_n"][sel, j])) if sel.any() else 0.0
            for name, model in zip(parts.road.friction.surfaces, parts.surfaces):
                mu0 = np.array([model.mu(s, 0.0, load) for s in s_grid])
                ax.plot(
                    s_grid,
                    mu0,
                    color=_surface_color(name),
                    lw=1.6,
                    label=f"{name.replace('_', ' ')}",
                )
                mu_v = np.array([model.mu(s, v0, load) for s in s_grid])
                if np.max(np.abs(mu_v - mu0)) > 1e-6:
                    ax.plot(
                        s_grid,
                        mu_v,
                        color=_surface_color(name),
                        lw=1.0,
                        ls="--",
                        label=f"{name.replace('_', ' ')} at {v0 * KMH:.0f} km/h",
                    )
        ax.plot(
            sig["slip_x"][sel, j],
            sig["mu_used"][sel, j],
            ".",
            ms=1.5,
            color=WHEEL_COLORS.get(w, "k"),
            alpha=0.5,
            label=f"used, wheel {w}",
        )
        ax.set_title(f"wheel {w}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
        ax.set_xlim(-0.1, 1.02)
    for j in range(n, rows * cols):
        axes[j // cols][j % cols].set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("longitudinal slip [-]")
    for r in axes:
        r[0].set_ylabel("friction used, resultant [-]")
    fig.suptitle(
        f"Friction used against the tyre curves: {_title(log)}\n(from brake onset while moving; "
        f"curves at the wheel's mean load)",
        fontsize=10,
    )
    files.append(_save(fig, out / "friction.png", plt))

    # -- path and yaw (full car) ------------------------------------------------------------------------
    if n > 1:
        fig, (a1, a2, a3) = plt.subplots(
            3, 1, figsize=(8, 8), dpi=110, gridspec_kw={"height_ratios": [1.3, 1, 1]}
        )
        x, y = sig["x_m"], sig["y_m"]
        ylim = _span(y, -2.0, 2.0, 0.5)
        x_lo, x_hi = _span(x)
        if parts is not None:
            pad = 5.0
            try:
                zones = parts.road.friction.zones(
                    x_min_m=x_lo - pad,
                    x_max_m=x_hi + pad,
                    y_min_m=ylim[0],
                    y_max_m=ylim[1],
                )
                names = parts.road.friction.surfaces
                seen = set()
                for x0, x1, y0, y1, idx in zones:
                    nm = names[idx]
                    a1.fill_between(
                        [x0, x1],
                        [y0, y0],
                        [y1, y1],
                        color=_surface_color(nm),
                        alpha=0.25,
                        lw=0,
                        label=None if nm in seen else nm.replace("_", " "),
                    )
                    seen.add(nm)
            except Exception:
                pass
        a1.plot(x, y, color="k", lw=1.4, label="CG path")
        a1.set(xlabel="x [m]", ylabel="y [m] (left)", title=f"Path and yaw: {_title(log)}")
        a1.set_ylim(*ylim)
        a1.set_xlim(x_lo - 1, x_hi + 1)
        a1.legend(fontsize=8, loc="upper left")
        a1.grid(alpha=0.3)
        a2.plot(t, np.degrees(np.unwrap(sig["yaw_rad"]) - sig["yaw_rad"][0]), color="k", lw=1.2)
        a2.set(ylabel="yaw angle [deg]")
        a3.plot(t, np.degrees(sig["yaw_rate_radps"]), color="tab:purple", lw=1.0)
        a3.set(xlabel="time [s]", ylabel="yaw rate [deg/s]")
        for a in (a2, a3):
            _mark(a, log)
            a.grid(alpha=0.3)
        files.append(_save(fig, out / "path.png", plt))

    summary = summary_text(log)
    (out / "summary.txt").write_text(summary + "\n")
    files.append(out / "summary.txt")

    if video != "none":
        vf, vnotes = render_video(log, out, mode=video, fps=fps, width=width, height=height)
        files += vf
        notes += vnotes
    return Report(files=files, summary=summary, notes=notes)


def _surface_color(name: str) -> tuple[float, ...]:
    from abs_mj.scene import surface_rgba

    r, g, b, _ = surface_rgba(name)
    # ice and snow are near white: darken for a line on white paper
    k = 0.75 if r + g + b > 2.2 else 1.0
    return (r * k, g * k, b * k)


def _save(fig: Any, path: Path, plt: Any) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _num(v: Any, fmt: str, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{format(v, fmt)}{unit}"


def summary_text(log: RunLog) -> str:
    info, ver = log.run_info, log.versions
    m = log.metrics or {}
    lines = [
        f"Run report: {log.path}",
        f"scenario           {info.get('scenario', '?')}  (seed {info.get('seed', '?')}, model "
        f"{info.get('vehicle_model', '?')})",
        f"controller         {info.get('controller', '?')}  params {info.get('controller_params', '{}')}",
        f"software           abs-mj {ver.get('abs_mj', '?')}, mujoco {ver.get('mujoco', '?')}, numpy "
        f"{ver.get('numpy', '?')}, python {ver.get('python', '?')}",
        f"log                {'complete' if log.complete else 'INCOMPLETE: ' + str(log.problem)}; "
        f"{log.n_messages} messages, {log.size_bytes / 1e6:.2f} MB",
    ]
    if m:
        lines += [
            f"stopping distance  {_num(m.get('stopping_distance_m'), '.2f', ' m')} in "
            f"{_num(m.get('stopping_time_s'), '.2f', ' s')} from {_num((m.get('initial_speed_mps') or math.nan) * KMH, '.1f', ' km/h')}",
            f"MFDD               {_num(m.get('mfdd_mps2'), '.2f', ' m/s^2')}",
            f"max yaw rate       {_num(m.get('max_abs_yaw_rate_dps'), '.2f', ' deg/s')}",
            f"max lateral offset {_num(m.get('max_lateral_offset_m'), '.3f', ' m')}",
            f"max heading dev.   {_num(m.get('max_heading_deviation_deg'), '.2f', ' deg')}",
            "lock > 15 km/h     "
            + ", ".join(
                f"{k} {_num(v, '.2f', ' s')}"
                for k, v in (m.get("lock_time_above_15kmh_s") or {}).items()
            ),
            f"sim time           {_num(m.get('sim_time_s'), '.3f', ' s')}",
        ]
        err = (log.result or {}).get("error")
        if err:
            lines.append(f"error              {err}")
    else:
        lines.append("metrics            missing (the run did not finish)")
    lines.append("events:")
    for e in log.events:
        wheel = f" {e['wheel']}" if e.get("wheel") else ""
        lines.append(
            f"  {e['t_s']:8.4f} s  {e['name']}{wheel}{': ' + e['detail'] if e.get('detail') else ''}"
        )
    return "\n".join(lines)


# -- video ---------------------------------------------------------------------------------------------------


def _ffmpeg() -> str | None:
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:
        return shutil.which("ffmpeg")


def _states(log: RunLog, fps: int) -> tuple[np.ndarray, np.ndarray, str | None]:
    """(times, qpos rows) to render, from /qpos or by re-simulating."""
    ts, q = log.qpos()
    note = None
    if len(ts) < 2:
        from abs_mj.log import McapLogger, read_run
        from abs_mj.replay import build_simulation

        buf = io.BytesIO()
        with McapLogger(buf, qpos_period_s=1.0 / fps, tf_period_s=1.0) as lg:
            build_simulation(log.scenario(), observers=[lg]).run()
        buf.seek(0)
        ts, q = read_run(buf).qpos()
        note = "the log has no /qpos channel: the frames come from a re-simulation"
    return ts, q, note


def render_video(
    log: RunLog,
    out_dir: Path,
    *,
    mode: str = "auto",
    fps: int = 25,
    width: int = 640,
    height: int = 360,
    strip_frames: int = 6,
) -> tuple[list[Path], list[str]]:
    """Render the chase camera over the run; returns (files written, notes)."""
    import mujoco

    from abs_mj import scene
    from abs_mj.sim import Simulation

    notes: list[str] = []
    sim = Simulation(
        log.scenario()
    )  # builds the model with the road drawn, as the run did (not run)
    model = sim.model
    data = mujoco.MjData(model)
    ts, q, note = _states(log, fps)
    if note:
        notes.append(note)
    if len(ts) == 0:
        return [], notes + ["no states to render"]
    if q.shape[1] != model.nq:
        return [], notes + [
            f"the log's qpos has {q.shape[1]} entries, the model {model.nq}: cannot render"
        ]
    times = np.arange(ts[0], ts[-1] + 1e-9, 1.0 / fps)
    idx = np.clip(np.searchsorted(ts, times - 1e-9), 0, len(ts) - 1)
    # one renderer for all frames (scene.render_frame makes a context per call: fine for one frame)
    _pose(model, data, q[idx[0]])
    img = scene.render_frame(model, data, camera="chase", width=width, height=height)
    if img is None:
        return [], notes + [f"video skipped: no offscreen renderer ({scene.last_render_error()})"]
    make = getattr(scene, "_make_renderer", None)
    renderer = make(model, width, height) if make is not None else None
    frames: list[np.ndarray] = []
    try:
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "chase")
        for k in idx:
            _pose(model, data, q[k])
            if renderer is not None:
                renderer.update_scene(data, camera=cam)
                frames.append(np.array(renderer.render(), dtype=np.uint8, copy=True))
            else:
                f = scene.render_frame(model, data, camera="chase", width=width, height=height)
                if f is None:
                    break
                frames.append(f)
    finally:
        if renderer is not None:
            renderer.close()
    files: list[Path] = []
    # strip of a few frames, with their times
    plt = _plt()
    pick = np.linspace(0, len(frames) - 1, min(strip_frames, len(frames))).round().astype(int)
    cols = 3 if len(pick) > 3 else len(pick)
    rows = math.ceil(len(pick) / cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.2 * cols, 2.15 * rows + 0.4), dpi=110, squeeze=False
    )
    for a in axes.ravel():
        a.axis("off")
    for a, k in zip(axes.ravel(), pick):
        a.imshow(frames[k])
        a.set_title(f"t = {times[k]:.2f} s", fontsize=8)
    fig.suptitle(f"Chase camera: {_title(log)}", fontsize=9)
    files.append(_save(fig, out_dir / "chase_frames.png", plt))
    if mode == "strip":
        return files, notes
    exe = _ffmpeg() if mode in ("auto", "mp4") else None
    if exe is not None:
        path = out_dir / "chase.mp4"
        cmd = [
            exe,
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            f"{width}x{height}",
            "-r",
            str(fps),
            "-i",
            "-",
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
            "-crf",
            "26",
            "-movflags",
            "+faststart",
            str(path),
        ]
        proc = subprocess.run(cmd, input=b"".join(f.tobytes() for f in frames), capture_output=True)
        if proc.returncode == 0:
            files.append(path)
            return files, notes
        notes.append(
            f"ffmpeg failed ({proc.stderr.decode(errors='replace').strip()[:200]}); writing a GIF"
        )
    elif mode == "mp4":
        notes.append(
            "no mp4 encoder (pip install imageio-ffmpeg, or ffmpeg on PATH); writing a GIF"
        )
    try:
        from PIL import Image
    except ImportError:
        notes.append("no GIF writer either (Pillow not installed): only the PNG strip was written")
        return files, notes
    path = out_dir / "chase.gif"
    step = max(1, round(fps / 12))  # a GIF at about 12 fps stays small
    imgs = [
        Image.fromarray(f).convert("P", palette=Image.ADAPTIVE, colors=128) for f in frames[::step]
    ]
    imgs[0].save(
        path, save_all=True, append_images=imgs[1:], duration=int(1000 * step / fps), loop=0
    )
    files.append(path)
    return files, notes


def _pose(model: Any, data: Any, qpos: np.ndarray) -> None:
    import mujoco

    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
