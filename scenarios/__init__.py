"""The scenario registry (dm_control ``suite`` style).

Built-in scenarios are either Python functions returning a scenario mapping, registered with
``@SUITE.add(name, tags...)``, or TOML files in ``scenarios/files/`` (the same format users write).
``load(name_or_path)`` returns a validated :class:`abs_mj.scenario.Scenario`; ``names(tag)`` lists them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from abs_mj.errors import ScenarioError
from abs_mj.scenario import Scenario

FILES_DIR = Path(__file__).resolve().parent / "files"


class Suite:
    def __init__(self) -> None:
        self._makers: dict[str, tuple[Callable[[], Mapping[str, Any]], tuple[str, ...]]] = {}

    def add(self, name: str, *tags: str) -> Callable[[Callable[[], Mapping[str, Any]]], Callable[[], Mapping[str, Any]]]:
        def deco(fn: Callable[[], Mapping[str, Any]]) -> Callable[[], Mapping[str, Any]]:
            self.register(name, fn, tags)
            return fn
        return deco

    def register(self, name: str, fn: Callable[[], Mapping[str, Any]], tags: tuple[str, ...] = ()) -> None:
        if name in self._makers:
            raise ValueError(f"scenario {name!r} registered twice")
        self._makers[name] = (fn, tuple(tags))

    def names(self, tag: str | None = None) -> list[str]:
        return sorted(n for n, (_, tags) in self._makers.items() if tag is None or tag in tags)

    def tags(self, name: str) -> tuple[str, ...]:
        return self._makers[name][1]

    def load(self, name: str) -> Scenario:
        try:
            fn, tags = self._makers[name]
        except KeyError:
            raise ScenarioError(f"unknown scenario {name!r}; registered: {self.names()} "
                                f"(or give a path to a .toml file)") from None
        data = dict(fn())
        data.setdefault("name", name)
        data["tags"] = sorted(set(data.get("tags", [])) | set(tags))
        return Scenario.from_mapping(data, source=f"scenario {name!r}")


SUITE = Suite()

from abs_mj.scenarios import builtin as _builtin  # noqa: E402,F401  (registers the Python-defined scenarios)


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


def load(name_or_path: str | Path) -> Scenario:
    """A registered scenario by name, or a user's TOML file by path."""
    s = str(name_or_path)
    if s.endswith(".toml") or Path(s).suffix or "/" in s:
        return Scenario.from_file(s)
    return SUITE.load(s)


def names(tag: str | None = None) -> list[str]:
    return SUITE.names(tag)
