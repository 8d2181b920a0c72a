"""``abs-mj bench`` passes the benchmark's own options through, in order (README's command)."""

from __future__ import annotations

import pytest

from abs_mj import cli


def test_bench_options_pass_through_in_order(monkeypatch):
    seen = []
    monkeypatch.setattr(cli, "_cmd_bench", lambda args: seen.append(args.rest) or 0)
    assert cli.main(["bench", "--seconds", "2", "--repeat", "3"]) == 0
    assert cli.main(["bench"]) == 0
    assert seen == [["--seconds", "2", "--repeat", "3"], []]


def test_other_commands_still_refuse_unknown_options(capsys):
    with pytest.raises(SystemExit):
        cli.main(["list", "--seconds", "2"])
    assert "unrecognized arguments: --seconds 2" in capsys.readouterr().err
