"""Every command, TOML and Python example in the README and the docs works as written."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from abs_mj import build, cli
from abs_mj.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
DOCS = [
    ROOT / "README.md",
    ROOT / "can_bridge" / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
]


def _blocks(lang: str) -> list[tuple[str, int, str]]:
    """(file, line, body) of every fenced block of ``lang``."""
    out = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, re.S | re.M):
            if m.group(1) == lang:
                out.append(
                    (
                        path.relative_to(ROOT).as_posix(),
                        text[: m.start()].count("\n") + 1,
                        m.group(2),
                    )
                )
    return out


def _commands() -> list[tuple[str, list[str]]]:
    """Every ``abs-mj ...`` command of the bash blocks, continuation lines joined, comments cut."""
    out = []
    for where, line, body in _blocks("bash"):
        joined = re.sub(r"\\\n\s*", " ", body)
        for text in joined.splitlines():
            words = shlex.split(text, comments=True)
            if words[:1] == ["abs-mj"]:
                out.append((f"{where}:{line}", words[1:]))
    return out


COMMANDS = _commands()
SLOW = {"matrix", "certify", "sweep", "baseline", "bench", "reproduce"}
"""Commands that run many simulations: run in the slow tier."""


def test_the_docs_show_commands():
    assert len(COMMANDS) >= 15
    assert {c[1][0] for c in COMMANDS} >= {"run", "list", "info", "replay", "compare", "report"}


@pytest.mark.parametrize(
    ("where", "argv"), COMMANDS, ids=[f"{w} {' '.join(a)}" for w, a in COMMANDS]
)
def test_every_documented_command_parses(where, argv):
    parser = cli.build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
    except SystemExit as exc:
        pytest.fail(f"{where}: abs-mj {' '.join(argv)}: not valid ({exc})")
    assert not extra or args.fn is cli._cmd_bench, (where, extra)


def _run_in(cwd: Path, argv: list[str]) -> int:
    old = os.getcwd()
    os.chdir(cwd)
    try:
        return cli.main(argv)
    finally:
        os.chdir(old)


def _localised(argv: list[str], tmp: Path) -> list[str]:
    """The command as typed in the repository's folder, run in the test's: /tmp paths moved into
    the test's folder, the repository's files given by their full path."""
    out: list[str] = []
    for a in argv:
        writes = bool(out) and out[-1] in ("--out", "--mcap", "--mcap-dir")
        if a.startswith("/tmp/"):
            a = a.replace("/tmp/", f"{tmp}/")
        elif not writes and not a.startswith("-") and "/" in a and (ROOT / a).is_file():
            a = str(ROOT / a)  # an input, read from the repository; outputs stay in tmp
        out.append(a)
    return out


def _committed_outputs() -> dict[str, bytes]:
    """The committed files a documented command could write over (docs, baselines)."""
    names = subprocess.run(
        ["git", "ls-files", "docs", "tests/baselines"], capture_output=True, text=True, cwd=ROOT
    ).stdout.split()
    return {n: (ROOT / n).read_bytes() for n in names if (ROOT / n).is_file()}


def _documented_runs(slow: bool) -> list[tuple[str, list[str]]]:
    return [(w, a) for w, a in COMMANDS if (a[0] in SLOW) == slow and "--update" not in a]


def test_documented_commands_run_in_order(tmp_path, capsys):
    """The README's quick commands, in the order a reader types them (the main job makes the
    log that info, replay, compare and report read). Exit 0, or 1 where the command says a run
    or a check did not pass."""
    before = _committed_outputs()
    for where, argv in _documented_runs(slow=False):
        rc = _run_in(tmp_path, _localised(argv, tmp_path))
        err = capsys.readouterr().err
        assert rc == 0, f"{where}: abs-mj {' '.join(argv)} exited {rc}: {err[-500:]}"
    assert _committed_outputs() == before


@pytest.mark.slow
def test_documented_long_commands_run(tmp_path, capsys):
    before = _committed_outputs()
    assert _run_in(tmp_path, ["run", "split_mu_100_abs"]) == 0
    for where, argv in _documented_runs(slow=True):
        if argv[0] == "bench":
            continue  # the benchmark's own test runs it (tests/test_cli_bench.py)
        rc = _run_in(tmp_path, _localised(argv, tmp_path))
        err = capsys.readouterr().err
        assert rc in (0, 1), f"{where}: abs-mj {' '.join(argv)} exited {rc}: {err[-500:]}"
    assert _committed_outputs() == before


def test_documented_toml_examples_load(tmp_path):
    base = {
        "name": "doc_example",
        "road": {"friction": {"type": "uniform", "surface": "dry_asphalt"}},
    }
    examples = _blocks("toml")
    assert examples
    for where, line, body in examples:
        data = tomllib.loads(body)  # a syntax error fails here, naming nothing: say where
        if "name" not in data:  # a fragment: on top of a minimal scenario
            data = {**base, **data}
        path = tmp_path / "example.toml"
        try:
            build.validate(Scenario.from_mapping(data, source=f"{where}:{line}"))
        except Exception as exc:  # noqa: BLE001  (the message says which example)
            pytest.fail(f"{where}:{line}: the example does not load: {exc}")
        assert not path.exists()


def test_documented_python_examples_run(tmp_path):
    """The README's Python examples: the controller registration runs as a script; the fixture
    example passes as a test of a user's own suite."""
    blocks = [(w, line, b) for w, line, b in _blocks("python") if w == "README.md"]
    assert len(blocks) >= 2
    for where, line, body in blocks:
        if "def test_" in body:
            (tmp_path / "test_user.py").write_text(body)
            out = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "pytest",
                    "-q",
                    "-p",
                    "no:cacheprovider",
                    str(tmp_path / "test_user.py"),
                ],
                capture_output=True,
                text=True,
                cwd=tmp_path,
            )
        else:
            (tmp_path / "example.py").write_text(body)
            out = subprocess.run(
                [sys.executable, str(tmp_path / "example.py")],
                capture_output=True,
                text=True,
                cwd=tmp_path,
            )
        assert out.returncode == 0, f"{where}:{line}: {out.stdout[-800:]}{out.stderr[-800:]}"
