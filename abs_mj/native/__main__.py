"""``python -m abs_mj.native [build]``: status of the native force path, or build it in place."""

from __future__ import annotations

import sys

from abs_mj import native


def main(argv: list[str]) -> int:
    if argv[:1] == ["build"]:
        native.build_in_place()
    elif argv:
        print("usage: python -m abs_mj.native [build]", file=sys.stderr)
        return 2
    lib = native.load()
    if lib is None:
        print(f"native force path: unavailable: {native.unavailable_reason()}")
        return 1
    print(
        f"native force path: available ({native.library_path()}, ABI {native.ABI}, "
        f"sources {lib.abs_source_hash().decode()})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
