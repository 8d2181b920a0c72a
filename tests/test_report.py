"""abs-mj report: PNG figures, the text summary and the chase-camera video of a run log."""

from __future__ import annotations

from pathlib import Path

import pytest

from abs_mj import cli, report, scenarios, scene
from abs_mj.log import McapLogger, read_run
from abs_mj.sim import Simulation

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def split_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("report") / "split.mcap"
    sc = scenarios.load("split_mu_100").replace(sim={"max_time_s": 1.5})
    with McapLogger(path) as lg:
        assert Simulation(sc, observers=[lg]).run().error is None
    return path


def _png_ok(p: Path) -> None:
    data = p.read_bytes()
    assert data[:8] == PNG and len(data) > 10_000, p


def test_report_figures_and_summary(split_log, tmp_path):
    rep = report.write_report(read_run(split_log), tmp_path / "rep", video="none")
    names = {p.name for p in rep.files}
    assert {
        "speeds.png",
        "slip.png",
        "brakes.png",
        "friction.png",
        "path.png",
        "summary.txt",
    } == names
    for p in rep.files:
        if p.suffix == ".png":
            _png_ok(p)
    text = (tmp_path / "rep" / "summary.txt").read_text()
    assert (
        "split_mu_100" in text
        and "max yaw rate" in text
        and "lock_start" in text
        and "brake_onset" in text
    )
    assert "mujoco" in text


def test_report_quarter_car_has_no_path_plot(tmp_path):
    sc = scenarios.load("quarter_li_defined_road").replace(sim={"max_time_s": 0.8})
    path = tmp_path / "q.mcap"
    with McapLogger(path) as lg:
        Simulation(sc, observers=[lg]).run()
    rep = report.write_report(read_run(path), tmp_path / "rep", video="none")
    assert {p.name for p in rep.files} == {
        "speeds.png",
        "slip.png",
        "brakes.png",
        "friction.png",
        "summary.txt",
    }


def test_report_video(split_log, tmp_path, capsys):
    out = tmp_path / "vid"
    assert cli.main(["report", str(split_log), "--out", str(out), "--fps", "10"]) == 0
    printed = capsys.readouterr().out
    if not (out / "chase_frames.png").exists():  # no OpenGL here: a clear note instead
        assert "video skipped: no offscreen renderer" in printed
        pytest.skip(f"no offscreen renderer: {scene.last_render_error()}")
    _png_ok(out / "chase_frames.png")
    video = [p for p in out.iterdir() if p.name in ("chase.mp4", "chase.gif")]
    assert len(video) == 1 and video[0].stat().st_size > 5_000
    if video[0].suffix == ".mp4":
        assert video[0].read_bytes()[4:8] == b"ftyp"


def test_report_without_renderer_says_why(split_log, tmp_path, monkeypatch):
    monkeypatch.setattr(scene, "render_frame", lambda *a, **k: None)
    monkeypatch.setattr(
        scene, "last_render_error", lambda: "no OpenGL context could be created (test)"
    )
    files, notes = report.render_video(read_run(split_log), tmp_path, mode="auto")
    assert files == []
    assert any(
        "video skipped: no offscreen renderer (no OpenGL context could be created (test))" in n
        for n in notes
    )


def test_report_of_a_damaged_or_foreign_log_is_a_clear_error(split_log, tmp_path):
    """NaN positions are left out of the path plot; a log without the plotted signals, or with
    too few samples, is a RunLogError naming the file (never a matplotlib error)."""
    import re

    import fuzz_cases as fz

    from abs_mj.errors import RunLogError

    def no_xy(topic: str, data: bytes) -> bytes:
        if topic != "/vehicle":
            return data
        return re.sub(rb'("[xy]_m":)\s*-?[0-9.eE+-]+', rb"\1null", data)

    nan_xy = tmp_path / "nan_xy.mcap"
    fz._rewrite(split_log, nan_xy, message=no_xy)
    rep = report.write_report(read_run(nan_xy), tmp_path / "rep", video="none")
    assert any(p.name == "path.png" for p in rep.files)

    no_vehicle = tmp_path / "no_vehicle.mcap"
    fz._rewrite(split_log, no_vehicle, message=lambda tp, d: None if tp == "/vehicle" else d)
    with pytest.raises(RunLogError, match=r"no_vehicle.mcap: too few samples to plot \(0"):
        report.write_report(read_run(no_vehicle), tmp_path / "rep2", video="none")
