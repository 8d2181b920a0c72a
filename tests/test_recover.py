"""abs-mj recover: what a truncated or damaged log still holds becomes a complete file, and the
account of what was lost is right."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader

from abs_mj import cli, scenarios
from abs_mj.errors import LogFileError, UsageError
from abs_mj.log import McapLogger, read_run, recover
from abs_mj.sim import Simulation


@pytest.fixture(scope="module")
def full_log(tmp_path_factory) -> Path:
    """A complete log with many small chunks."""
    path = tmp_path_factory.mktemp("recover") / "full.mcap"
    sc = scenarios.load("quarter_li_defined_road").replace(sim={"max_time_s": 1.5})
    with McapLogger(path, chunk_size=16 * 1024) as lg:
        assert Simulation(sc, observers=[lg]).run().error is None
    assert read_run(path).chunks >= 8
    return path


def _messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    with path.open("rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            out[channel.topic].append((message.log_time, message.data))
    return out


def test_a_complete_log_comes_back_whole(full_log, tmp_path):
    rec = recover(full_log, tmp_path / "same.mcap")
    assert rec.had_footer and rec.chunks_damaged == 0 and rec.read_to == rec.size
    assert "nothing was lost" in rec.text()
    assert _messages(tmp_path / "same.mcap") == _messages(full_log)
    assert read_run(tmp_path / "same.mcap").complete


@pytest.mark.parametrize("fraction", [0.2, 0.55, 0.9])
def test_a_truncated_log_keeps_every_whole_chunk(full_log, tmp_path, fraction):
    data = full_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    rec = recover(cut, tmp_path / "fixed.mcap")
    fixed = read_run(tmp_path / "fixed.mcap")  # a complete file: no allow_truncated needed
    assert fixed.complete
    kept, whole = _messages(tmp_path / "fixed.mcap"), _messages(full_log)
    assert 0 < sum(map(len, kept.values())) < sum(map(len, whole.values()))
    for topic, msgs in kept.items():
        assert msgs == whole[topic][: len(msgs)], topic  # a prefix of the original, byte for byte
    assert sum(rec.messages.values()) == sum(map(len, kept.values()))
    assert not rec.had_footer and 0 < rec.read_to < rec.size
    text = rec.text()
    assert (
        f"the last {rec.size - rec.read_to} of {len(cut.read_bytes())} bytes could not be read"
        in text
    )
    assert "/metrics" in text  # the run's result was in the lost tail


def test_a_damaged_chunk_is_dropped_and_counted(full_log, tmp_path):
    data = bytearray(full_log.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)  # zeroes inside a compressed chunk
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    rec = recover(bad, tmp_path / "fixed.mcap")
    assert rec.chunks_damaged >= 1 or rec.read_to < rec.size
    assert read_run(tmp_path / "fixed.mcap").complete


def test_not_an_mcap_file_and_the_same_path_are_clear_errors(tmp_path, full_log):
    junk = tmp_path / "junk.mcap"
    junk.write_text("hello")
    with pytest.raises(LogFileError, match="not an MCAP file"):
        recover(junk, tmp_path / "out.mcap")
    assert not (tmp_path / "out.mcap").exists()
    with pytest.raises(UsageError, match="another file"):
        recover(full_log, full_log)


def test_the_command(full_log, tmp_path, capsys):
    data = full_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    assert cli.main(["recover", str(cut), str(tmp_path / "fixed.mcap")]) == 0
    out = capsys.readouterr().out
    assert "recovered" in out and "lost:" in out
    assert cli.main(["recover", str(tmp_path / "nope.mcap"), str(tmp_path / "x.mcap")]) == 2
    assert "nope.mcap" in capsys.readouterr().err
