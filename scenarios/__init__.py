"""The scenario registry (dm_control ``suite`` style).

Built-in scenarios are either Python functions returning a scenario mapping, registered with
``@SUITE.add(name, tags...)``, or TOML files in ``scenarios/files/`` (the same format users write).
``load(name_or_path)`` returns a validated :class:`abs_mj.scenario.Scenario`; ``names(tag)`` lists them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from abs_mj.scenario import Scenario
from abs_mj.scenarios import builtin as _builtin  # noqa: F401  (registers the Python-defined ones)
from abs_mj.scenarios.registry import SUITE, Suite

__all__ = ["FILES_DIR", "SUITE", "Suite", "load", "names"]

FILES_DIR = Path(__file__).resolve().parent / "files"


def _register_files() -> None:
    import tomllib

    for path in sorted(FILES_DIR.glob("*.toml")):

        def maker(path: Path = path) -> Mapping[str, Any]:
            with path.open("rb") as fh:
                return tomllib.load(fh)

        with path.open("rb") as fh:
            tags = tuple(tomllib.load(fh).get("tags", ()))
        SUITE.register(path.stem, maker, tags)


_register_files()


def load(name_or_path: str | Path, *, validate: bool = True) -> Scenario:
    """A registered scenario by name, or a user's TOML file by path. With ``validate`` its parts
    are built once, so that every error names the file and field before a run starts."""
    s = str(name_or_path)
    if s.endswith(".toml") or Path(s).suffix or "/" in s:
        scenario = Scenario.from_file(s)
    else:
        scenario = SUITE.load(s)
    if validate:
        from abs_mj import build  # the registry is data; building is needed only to validate

        build.validate(scenario)
    return scenario


def names(tag: str | None = None) -> list[str]:
    return SUITE.names(tag)
