"""The shape of the code base: imports run one way, controllers know nothing of MuJoCo, CAN or
the run loop, and what is installed is one package, abs_mj."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from abs_mj import graph

ROOT = Path(__file__).resolve().parents[1]
G = graph.graph(ROOT)


def _external_imports(path: Path) -> set[str]:
    """Top-level names of every import in a file, also those inside functions."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


def test_the_graph_sees_every_module():
    files = [p for folder in ("abs_mj", *graph.SUBPACKAGES) for p in (ROOT / folder).rglob("*.py")]
    assert len(G) == len(files) > 50
    assert "abs_mj.controllers.base" in G and "abs_mj.can_bridge.nodes" in G
    assert "abs_mj.interfaces" in G["abs_mj.control"]


def test_no_import_cycle():
    assert graph.cycles(G) == []


def test_cycles_are_found():
    assert graph.cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_imports_run_down_the_layers():
    assert graph.upward(G) == []


def test_every_module_has_a_layer():
    assert [m for m in G if graph.layer_of(m) is None] == []


@pytest.mark.parametrize("folder", ["controllers"])
def test_controllers_import_no_mujoco_can_or_run_loop(folder):
    for path in sorted((ROOT / folder).rglob("*.py")):
        assert not _external_imports(path) & {"mujoco", "can", "cantools", "mcap"}, path
    allowed = {
        "abs_mj",
        "abs_mj.errors",
        "abs_mj.validation",
        "abs_mj.interfaces",
        "abs_mj.signals",
        "abs_mj.tyre",
        "abs_mj.tyre_force",
    }
    for module, deps in G.items():
        if module.startswith("abs_mj.controllers"):
            bad = {d for d in deps if not d.startswith("abs_mj.controllers") and d not in allowed}
            assert not bad, (module, bad)


def test_no_code_imports_the_folders_by_their_repository_names():
    bare = set(graph.SUBPACKAGES)
    for folder in ("abs_mj", *graph.SUBPACKAGES, "tests", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            assert not _external_imports(path) & bare, path


def test_module_graph_command_prints_and_checks():
    out = subprocess.run(
        [sys.executable, "-m", "abs_mj.graph", "--check"], capture_output=True, text=True, cwd=ROOT
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 cycle(s), 0 import(s) up the layers" in out.stdout
    assert "abs_mj.sim:" in out.stdout


def test_a_built_wheel_has_one_top_level_package(tmp_path):
    """pip builds the wheel as a user's install would (compiling the native library), from a copy
    of the tracked files, so that the build leaves nothing in the checkout."""
    files = subprocess.run(
        ["git", "ls-files"], capture_output=True, text=True, cwd=ROOT, check=True
    )
    src = tmp_path / "src"
    for name in files.stdout.splitlines():
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    out = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(src)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    (wheel,) = tmp_path.glob("abs_mj-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top == {"abs_mj"}, top
    in_wheel = {
        n[:-3].replace("/", ".").removesuffix(".__init__") for n in names if n.endswith(".py")
    }
    assert set(G) - in_wheel == set(), "modules missing from the wheel"
    for must in (
        "abs_mj/controllers/base.py",
        "abs_mj/can_bridge/abs_mj.dbc",
        "abs_mj/models/car.xml",
        "abs_mj/scenarios/files/split_mu_100_abs.toml",
        "abs_mj/native/abs_native.c",
    ):
        assert must in names, must
