"""The scenario suite: names, tags and makers of the registered scenarios."""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from typing import Any

from abs_mj.errors import ScenarioError
from abs_mj.scenario import Scenario


class Suite:
    def __init__(self) -> None:
        self._makers: dict[str, tuple[Callable[[], Mapping[str, Any]], tuple[str, ...]]] = {}

    def add(
        self, name: str, *tags: str
    ) -> Callable[[Callable[[], Mapping[str, Any]]], Callable[[], Mapping[str, Any]]]:
        def deco(fn: Callable[[], Mapping[str, Any]]) -> Callable[[], Mapping[str, Any]]:
            self.register(name, fn, tags)
            return fn

        return deco

    def register(
        self, name: str, fn: Callable[[], Mapping[str, Any]], tags: tuple[str, ...] = ()
    ) -> None:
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
            close = difflib.get_close_matches(name, self.names(), n=5, cutoff=0.5)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise ScenarioError(
                f"unknown scenario {name!r}; {hint}`abs-mj list` shows all "
                f"{len(self._makers)} (or give a path to a .toml file)"
            ) from None
        data = dict(fn())
        data.setdefault("name", name)
        data["tags"] = sorted(set(data.get("tags", [])) | set(tags))
        return Scenario.from_mapping(data, source=f"scenario {name!r}")


SUITE = Suite()
