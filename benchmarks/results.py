"""Regenerate the measured tables of docs/results.md from the commands that print them.

    python benchmarks/results.py              # every generated block (about 4-5 min on 2 cores)
    python benchmarks/results.py --only matrix --only reproduce_li2020
    python benchmarks/results.py --list       # the blocks and their commands

docs/results.md marks each generated block with a pair of HTML comments,
``<!-- BEGIN generated: NAME -->`` and ``<!-- END generated: NAME -->``; the text between them is
replaced by the output of the block's command, everything else in the file is left as written.
The speed table (``abs-mj bench``) and the long sweep are not run here: their commands are given
beside the tables in the file.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results.md"


@dataclass(frozen=True)
class Block:
    name: str
    args: tuple[str, ...]
    """Arguments of ``abs-mj``."""
    fenced: bool = True
    """Show the output as a code block after the command; False: the output is Markdown."""
    workers: int = 1
    """Cores the command uses (the matrix runs its own 2 worker processes)."""


BLOCKS = (
    Block("main_job", ("run", "split_mu_100_abs", "--no-mcap")),
    Block("certify_rule_based", ("certify", "rule_based")),
    Block("certify_msmes_afsmc", ("certify", "msmes_afsmc")),
    Block("certify_msmes_afsmc_paper", ("certify", "msmes_afsmc", "--preset", "paper")),
    Block("reproduce_li2020", ("reproduce", "li2020")),
    Block("reproduce_dash2012", ("reproduce", "dash2012")),
    Block("reproduce_mauer1995", ("reproduce", "mauer1995")),
    Block("reproduce_yi2002", ("reproduce", "yi2002")),
    Block("matrix", ("matrix", "--workers", "2", "--out", "MATRIX_CSV"), fenced=False, workers=2),
)


def _shown(block: Block) -> str:
    """The command as the docs show it (without the generator's own CSV output file)."""
    return " ".join(block.args).replace(" --out MATRIX_CSV", "")


def _run(block: Block, csv_dir: Path) -> str:
    args = [a.replace("MATRIX_CSV", str(csv_dir / "matrix.csv")) for a in block.args]
    t0 = time.perf_counter()
    # certify exits 1 when a check fails: that is a result to show, not an error of the generator
    proc = subprocess.run(
        [sys.executable, "-m", "abs_mj", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    print(
        f"  {block.name}: {time.perf_counter() - t0:.0f} s (exit {proc.returncode})",
        file=sys.stderr,
    )
    if proc.returncode not in (0, 1) or not proc.stdout.strip():
        raise SystemExit(f"results: `abs-mj {' '.join(args)}` failed:\n{proc.stderr}")
    out = proc.stdout.rstrip("\n")
    if block.fenced:
        return f"```\n$ abs-mj {_shown(block)}\n{out}\n```"
    return out


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(
        rf"(<!-- BEGIN generated: {re.escape(name)} -->\n)(?:.*?\n)?"
        rf"(<!-- END generated: {re.escape(name)} -->)",
        re.S,
    )


def _replace(text: str, name: str, body: str) -> str:
    return _pattern(name).sub(lambda m: m.group(1) + body + "\n" + m.group(2), text, count=1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", action="append", metavar="NAME", help="only this block (repeat)")
    ap.add_argument("--list", action="store_true", help="print the blocks and their commands")
    args = ap.parse_args(argv)
    if args.list:
        for b in BLOCKS:
            print(f"{b.name:28s} abs-mj {_shown(b)}")
        return 0
    names = {b.name for b in BLOCKS}
    unknown = set(args.only or ()) - names
    if unknown:
        ap.error(f"unknown block(s) {sorted(unknown)}; known: {sorted(names)}")
    chosen = [b for b in BLOCKS if not args.only or b.name in args.only]
    text = RESULTS.read_text()
    missing = [b.name for b in chosen if not _pattern(b.name).search(text)]
    if missing:  # before any run: the long ones should not be wasted
        raise SystemExit(f"results: no block(s) {missing} in {RESULTS}")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        # the one-core commands two at a time, then those that use both cores on their own
        single = [b for b in chosen if b.workers == 1]
        with ThreadPoolExecutor(max_workers=2) as pool:
            outputs = dict(
                zip([b.name for b in single], pool.map(lambda b: _run(b, Path(tmp)), single))
            )
        for b in chosen:
            if b.workers > 1:
                outputs[b.name] = _run(b, Path(tmp))
    for b in chosen:
        text = _replace(text, b.name, outputs[b.name])
    RESULTS.write_text(text)
    print(
        f"results: {len(chosen)} block(s) of {RESULTS.relative_to(ROOT)} in "
        f"{time.perf_counter() - t0:.0f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
