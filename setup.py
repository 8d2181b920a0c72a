"""Build hook of abs-mj: compiles the native force path. Metadata is in pyproject.toml.

``pip install -e .`` (or any pip install / wheel build) compiles ``abs_mj/native/abs_native.c``
with the machine's C compiler into ``abs_mj/native/_abs_native<EXT_SUFFIX>``, a plain shared
library loaded with ctypes (no Python API; it needs neither MuJoCo's headers nor libmujoco).
The extension is optional: without a working compiler the install still succeeds, and the run
warns once and uses the Python plant.

Compiler flags come from ``abs_mj/native/__init__.py`` (``COMPILE_ARGS``): -O2, no -ffast-math,
no FMA contraction, so the C code reproduces the Python reference's floating point bit for bit.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
NATIVE = ROOT / "abs_mj" / "native"


def _native_loader():
    """abs_mj/native/__init__.py as a standalone module (stdlib only; abs_mj itself needs MuJoCo)."""
    spec = importlib.util.spec_from_file_location("_abs_native_loader", NATIVE / "__init__.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_loader = _native_loader()


class BuildNative(build_ext):
    """build_ext with per-compiler flags for the ctypes-loaded C library."""

    def build_extensions(self) -> None:
        ctype = self.compiler.compiler_type
        for ext in self.extensions:
            if ctype == "msvc":
                # /fp:precise is MSVC's default: no reassociation; /fp:contract is off by default
                ext.extra_compile_args = ["/O2", "/fp:precise"]
            else:
                ext.extra_compile_args = list(_loader.COMPILE_ARGS)
                ext.libraries = ["m"]
        super().build_extensions()

    def get_export_symbols(self, ext):
        # the library is not a Python module; nothing to export beyond its own ABS_EXPORT symbols
        return []


source_hash = _loader.source_hash(NATIVE)
ext = Extension(
    "abs_mj.native._abs_native",
    sources=[str(Path("abs_mj") / "native" / "abs_native.c")],
    depends=[str(Path("abs_mj") / "native" / "abs_native.h")],
    include_dirs=[str(Path("abs_mj") / "native")],
    define_macros=[("ABS_SOURCE_HASH", f'"{source_hash}"')],
    optional=True,
)

setup(ext_modules=[ext], cmdclass={"build_ext": BuildNative})
