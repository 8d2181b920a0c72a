"""The command line's contract: one message and an exit code that says what happened, never a
traceback (unless --debug), and no command that destroys files it did not write."""

from __future__ import annotations

import subprocess
import sys

import pytest

from abs_mj import __version__, cli


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"abs-mj {__version__}"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "split_mu_10_abs"], "did you mean split_mu_100_abs"),
        (["run", "split_mu_100_abs", "--controller", ""], "--controller: empty name"),
        (
            ["run", "split_mu_100_abs", "--controller", "bogus", "--no-mcap"],
            "unknown controller 'bogus'",
        ),
        (["matrix", "--controller", "bogus"], "--controller: unknown controller 'bogus'"),
        (["info", "."], ": is a directory, not an MCAP run log"),
        (["recover", "nope.mcap", "out.mcap"], "nope.mcap: No such file or directory"),
    ],
)
def test_bad_input_is_one_message_and_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("abs-mj: error: ") and message in err and "Traceback" not in err
    assert err.count("\n") == 1


def test_an_unexpected_error_is_exit_70_and_debug_shows_it(monkeypatch, capsys):
    def boom(args):
        raise KeyError("a bug")

    monkeypatch.setattr(cli, "_cmd_list", boom)
    assert cli.main(["list"]) == 70
    err = capsys.readouterr().err
    assert "internal error: KeyError" in err and "--debug" in err
    with pytest.raises(KeyError):
        cli.main(["--debug", "list"])


def test_interrupt_is_exit_130(monkeypatch, capsys):
    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_cmd_list", interrupted)
    assert cli.main(["list"]) == 130
    assert capsys.readouterr().err.strip() == "abs-mj: interrupted"


def test_report_does_not_write_into_a_folder_of_other_files(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    assert cli.main(["run", "quarter_li_defined_road", "--mcap", str(log)]) == 0
    kept = tmp_path / "docs"
    kept.mkdir()
    (kept / "notes.txt").write_text("mine")
    assert cli.main(["report", str(log), "--out", str(kept), "--video", "none"]) == 2
    assert "did not write" in capsys.readouterr().err
    assert sorted(p.name for p in kept.iterdir()) == ["notes.txt"]
    out = tmp_path / "report"
    assert cli.main(["report", str(log), "--out", str(out), "--video", "none"]) == 0
    assert cli.main(["report", str(log), "--out", str(out), "--video", "none"]) == 0  # its own
    assert cli.main(["report", str(log), "--out", str(kept), "--video", "none", "--force"]) == 0
    assert (kept / "notes.txt").read_text() == "mine"


def test_the_module_runs_as_the_command():
    out = subprocess.run(
        [sys.executable, "-m", "abs_mj", "--version"], capture_output=True, text=True
    )
    assert out.returncode == 0 and out.stdout.strip() == f"abs-mj {__version__}"


def test_bench_help_lists_the_benchmarks_options(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["bench", "--help"])
    out = capsys.readouterr().out
    assert exc.value.code == 0
    assert out.startswith("usage: abs-mj bench") and "--seconds" in out and "--repeat" in out
