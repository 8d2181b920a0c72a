"""Truncated, killed, interrupted and corrupt MCAP run logs: what is left is readable, and the
reader says clearly what is wrong."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from abs_mj import cli, replay, scenarios
from abs_mj.log import (
    CorruptLogError,
    LogFileError,
    McapCanReader,
    McapLogger,
    TruncatedLogError,
    read_run,
)
from abs_mj.sim import Simulation

ROOT = Path(__file__).resolve().parents[1]
SHORT_TOML = """\
name = "short_quarter"
description = "a short quarter-car stop for the logging tests"
[vehicle]
model = "quarter_rigid"
initial_speed_kmh = 60.0
[road.friction]
type = "uniform"
surface = "dry_asphalt"
[sim]
max_time_s = 1.0
"""


@pytest.fixture(scope="module")
def full_log(tmp_path_factory):
    """A complete log with many small chunks."""
    path = tmp_path_factory.mktemp("trunc") / "full.mcap"
    sc = scenarios.load("quarter_li_defined_road").replace(sim={"max_time_s": 1.5})
    with McapLogger(path, chunk_size=16 * 1024) as lg:
        result = Simulation(sc, observers=[lg]).run()
    assert result.error is None
    log = read_run(path)
    assert log.complete and log.chunks >= 8
    return path, log


def _cut(src: Path, dst: Path, n: int) -> Path:
    dst.write_bytes(src.read_bytes()[:n])
    return dst


def test_truncated_inside_a_chunk(full_log, tmp_path):
    path, full = full_log
    size = path.stat().st_size
    cut = _cut(path, tmp_path / "cut.mcap", int(size * 0.55))
    with pytest.raises(TruncatedLogError) as info:
        read_run(cut)
    msg = str(info.value)
    assert (
        str(cut) in msg
        and "inside a record" in msg
        and "still readable" in msg
        and "complete chunk" in msg
    )
    part = info.value.partial
    assert part is not None and not part.complete and part.truncated
    n_full = len(full.topic("/vehicle"))
    n_part = len(part.topic("/vehicle"))
    assert 0 < n_part < n_full
    # what was read is exactly the start of the full log (whole chunks only)
    assert part.topic("/vehicle") == full.topic("/vehicle")[:n_part]
    assert part.metrics is None and "scenario.json" in part.attachments
    again = read_run(cut, allow_truncated=True)
    assert again.problem and again.topic("/vehicle") == part.topic("/vehicle")
    assert len(again.signals["t_s"]) == min(n_part, len(part.topic("/wheels")))


def test_footer_cut_off(full_log, tmp_path):
    path, full = full_log
    size = path.stat().st_size
    cut = _cut(path, tmp_path / "nofooter.mcap", size - 20)
    with pytest.raises(TruncatedLogError) as info:
        read_run(cut)
    part = info.value.partial
    # all data is there; only the end of the file is missing
    assert part.topic("/vehicle") == full.topic("/vehicle") and part.metrics is not None


def test_killed_run_leaves_a_readable_file(tmp_path):
    """SIGKILL in the middle of a run: no finish(), no Python clean-up at all."""
    out = tmp_path / "killed.mcap"
    script = textwrap.dedent(f"""
        import os, signal
        from abs_mj import scenarios
        from abs_mj.log import McapLogger
        from abs_mj.sim import Simulation
        class Killer:
            def start(self, sim): pass
            def sample(self, sim, rec, i):
                if rec.s["t_s"][i] >= 0.77:
                    os.kill(os.getpid(), signal.SIGKILL)
            def event(self, *a): pass
            def finish(self, *a): pass
        sc = scenarios.load("quarter_li_defined_road").replace(sim={{"max_time_s": 2.0}})
        Simulation(sc, observers=[McapLogger({str(out)!r}, chunk_size=32 * 1024), Killer()]).run()
    """)
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    r = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == -signal.SIGKILL, r.stderr
    with pytest.raises(TruncatedLogError) as info:
        read_run(out)
    assert "never finished" in str(info.value) and str(out) in str(info.value)
    part = info.value.partial
    t = part.signals["t_s"]
    assert len(t) > 100 and 0.5 < t[-1] <= 0.7705  # up to the last complete chunk before the kill
    # the partial log still replays open loop
    res = replay.check(part)
    assert res.ok and res.steps > 50 and any("incomplete" in n for n in res.notes)


def _chunk_indexes(path: Path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return make_reader(f).get_summary().chunk_indexes


def test_damaged_chunk_is_skipped_and_reported(full_log, tmp_path):
    path, full = full_log
    data = bytearray(path.read_bytes())
    ci = _chunk_indexes(path)[3]
    i = ci.chunk_start_offset + ci.chunk_length // 2  # inside the compressed records of chunk 3
    data[i : i + 16] = bytes((b ^ 0x5A) for b in data[i : i + 16])
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(CorruptLogError) as info:
        read_run(bad)
    msg = str(info.value)
    assert (
        str(bad) in msg
        and "damaged and was skipped" in msg
        and f"chunk at byte {ci.chunk_start_offset}" in msg
    )
    part = info.value.partial
    assert part.corrupt and not part.complete
    veh_full, veh = full.topic("/vehicle"), part.topic("/vehicle")
    assert 0 < len(veh) < len(veh_full)
    assert veh[-1] == veh_full[-1]  # the chunks after the damaged one are still read
    assert all(m in veh_full for m in veh[::50])


def test_damaged_index_and_summary_are_reported(full_log, tmp_path):
    path, full = full_log
    data = path.read_bytes()
    ci = _chunk_indexes(path)[2]
    # the message indexes follow the chunk: damage the first one's entries
    j = ci.chunk_start_offset + ci.chunk_length + 1 + 8 + 2 + 4
    bad = bytearray(data)
    bad[j : j + 4] = b"\xff\xff\xff\x7f"
    (tmp_path / "index.mcap").write_bytes(bytes(bad))
    with pytest.raises(CorruptLogError, match="message index"):
        read_run(tmp_path / "index.mcap")
    # the summary (what Foxglove seeks with) is CRC-protected
    bad = bytearray(data)
    bad[-200] ^= 0xFF
    (tmp_path / "summary.mcap").write_bytes(bytes(bad))
    with pytest.raises(CorruptLogError) as info:
        read_run(tmp_path / "summary.mcap")
    assert info.value.partial.topic("/vehicle") == full.topic("/vehicle")


def test_not_an_mcap_file(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all" * 10)
    with pytest.raises(CorruptLogError) as info:
        read_run(junk)
    assert str(junk) in str(info.value)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(CorruptLogError, match="empty file"):
        read_run(empty)
    with pytest.raises(LogFileError, match="no such file"):
        read_run(tmp_path / "missing.mcap")


def test_python_can_reader_reports_truncation(tmp_path):
    import can

    from abs_mj.log import McapCanWriter

    out = tmp_path / "bus.mcap"
    w = McapCanWriter(str(out), chunk_size=2048)
    for i in range(400):
        w.on_message_received(
            can.Message(
                timestamp=0.001 * i,
                arbitration_id=0x100,
                data=bytes([i % 256] * 8),
                is_extended_id=False,
            )
        )
    w.stop()
    cut = _cut(out, tmp_path / "cut.mcap", int(out.stat().st_size * 0.6))
    got = []
    with pytest.raises(TruncatedLogError, match=str(cut)):
        for m in McapCanReader(str(cut)):
            got.append(m)
    assert 0 < len(got) < 400 and [m.data[0] for m in got] == [i % 256 for i in range(len(got))]


def test_interrupted_cli_run_finishes_the_file(tmp_path, monkeypatch, capsys):
    toml = tmp_path / "short.toml"
    toml.write_text(SHORT_TOML)
    original = replay.build_simulation

    class CtrlC:
        def start(self, sim):
            pass

        def sample(self, sim, rec, i):
            if rec.s["t_s"][i] >= 0.4:
                raise KeyboardInterrupt

        def event(self, *a):
            pass

        def finish(self, *a):
            pass

    monkeypatch.setattr(
        replay,
        "build_simulation",
        lambda sc, observers=(): original(sc, observers=[*observers, CtrlC()]),
    )
    out = tmp_path / "int.mcap"
    assert cli.main(["run", str(toml), "--mcap", str(out)]) == 130
    assert "interrupted" in capsys.readouterr().err
    log = read_run(out)  # a complete, valid file
    # the run loop finishes its observers before re-raising the interrupt: the metrics of the part
    # that ran are in the file, marked with the error "interrupted"
    assert log.complete and log.metrics is not None
    assert log.events[-1]["name"] == "interrupted"
    assert log.metadata["abs_mj.result"]["error"] == "interrupted"
    assert 0.35 < log.signals["t_s"][-1] < 0.45
    assert json.loads(log.attachments["scenario.json"])["name"] == "short_quarter"


# -- MCAP files that are not (or no longer) abs-mj run logs ---------------------------------------


def _foreign(path: Path, **kw) -> Path:
    import fuzz_cases as fz

    fz._write_foreign(path, **kw)
    return path


def _tampered(src: Path, dst: Path, **kw) -> Path:
    import fuzz_cases as fz

    fz._rewrite(src, dst, **kw)
    return dst


def test_foreign_mcap_is_not_a_run_log(full_log, tmp_path, capsys):
    from abs_mj.errors import RunLogError

    path = _foreign(tmp_path / "other.mcap")
    log = read_run(path)
    with pytest.raises(RunLogError) as exc:
        log.check_contents()
    assert str(exc.value) == (
        f"{path}: not an abs-mj run log: no abs_mj.run metadata (written by another tool? "
        f"topics: '/points')"
    )
    good = str(full_log[0])
    report = ["report", str(path), "--video", "none", "--out", str(tmp_path / "r")]
    for argv in (["compare", str(path), good], report):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert "not an abs-mj run log" in err and err.count(str(path)) == 1


@pytest.mark.parametrize(
    "kw, needle",
    [
        (
            {"message": lambda tp, d: b"{}" if tp == "/wheels" else d},
            "/wheels[0] damaged: no table",
        ),
        (
            {"meta": lambda n, d: {**d, "wheels": "[fl"} if n == "abs_mj.run" else d},
            "abs_mj.run.wheels damaged: not JSON",
        ),
        (
            {"meta": lambda n, d: {**d, "wheels": json.dumps(list("abcdefg"))}},
            "abs_mj.run.wheels damaged: expected 1 to 4 distinct wheel names",
        ),
        (
            {"message": lambda tp, d: b'{"t_s": null}' if tp == "/vehicle" else d},
            "/vehicle damaged: t_s is not finite and increasing",
        ),
        (
            {"message": lambda tp, d: b'{"error": null}' if tp == "/metrics" else d},
            "/metrics damaged: no metrics table",
        ),
    ],
)
def test_tampered_logs_name_the_topic_or_field(full_log, tmp_path, kw, needle):
    from abs_mj.errors import RunLogError

    log = read_run(_tampered(full_log[0], tmp_path / "t.mcap", **kw))
    with pytest.raises(RunLogError) as exc:
        log.check_contents()
    msg = str(exc.value)
    assert msg.startswith(f"{log.path}: ") and needle in msg and len(msg) < 400, msg


def test_compare_exit_codes(full_log, tmp_path, capsys):
    path, _ = full_log
    assert cli.main(["compare", str(path), str(path)]) == 0
    assert "identical" in capsys.readouterr().out
    cut = _cut(path, tmp_path / "cut.mcap", path.stat().st_size // 2)
    assert cli.main(["compare", str(cut), str(path)]) == 2
    err = capsys.readouterr().err
    assert str(cut) in err and "--allow-truncated" in err and len(err) < 400, err
    assert cli.main(["compare", str(cut), str(path), "--allow-truncated"]) == 1
    assert cli.main(["compare", str(tmp_path), str(path)]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_error_messages_say_what_is_left_in_counts(full_log, tmp_path):
    path, _ = full_log
    cut = _cut(path, tmp_path / "cut.mcap", path.stat().st_size * 2 // 3)
    with pytest.raises(TruncatedLogError) as exc:
        read_run(cut)
    msg = str(exc.value)
    assert "complete chunk(s)" in msg and "messages" in msg and "metadata [" not in msg
    assert len(msg) < 400, msg
