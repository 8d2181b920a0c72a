"""Fuzz every CLI input and the CAN nodes; print how many inputs gave a traceback, and where.

    python benchmarks/fuzz_inputs.py                       # everything (a few minutes, one core)
    python benchmarks/fuzz_inputs.py --per-category 5 --frames 5000   # a quick look

Scenario files go through ``abs-mj run FILE --no-mcap``; malformed logs through ``info``,
``replay --check``, ``report --video none`` and ``compare LOG GOOD``; frame and time sequences
into ControllerNode, HydraulicUnitNode and BusView. The generators are tests/fuzz_cases.py
(seeded; the same seed gives the same inputs). Base logs: ``--log`` (default /tmp/h5/main.mcap
and /tmp/h5/can.mcap, made with ``abs-mj run split_mu_100_abs|split_mu_100_can --mcap ...`` when
missing).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import fuzz_cases as fz  # noqa: E402


def _ensure_logs(paths: list[Path]) -> list[Path]:
    made = []
    for p, name in zip(paths, ("split_mu_100_abs", "split_mu_100_can")):
        if not p.exists():
            p.parent.mkdir(parents=True, exist_ok=True)
            code, _, err, exc = fz.call_main(["run", name, "--mcap", str(p)], timeout_s=600)
            if code != 0 or exc is not None:
                raise SystemExit(f"could not make {p}: {exc or err}")
        made.append(p)
    return made


def _take(cases: list, n: int | None) -> list:
    return cases if n is None else cases[:n]


def _print_groups(title: str, groups: dict, total: int) -> None:
    print(f"\n{title}: {total}")
    for (cmd, what, where), g in sorted(groups.items(), key=lambda kv: -kv[1]["n"]):
        cats = ", ".join(f"{c} {n}" for c, n in g["categories"].most_common())
        print(f"  {g['n']:5d}  {cmd:15s} {what}")
        print(f"         at {where or '?'}")
        print(f"         categories: {cats}")
        print(f"         e.g. {g['example']}")


def _print_summary(groups: dict) -> None:
    """Per category: tracebacks, the exception types and the innermost project frames."""
    per: dict[str, dict[str, Counter]] = {}
    for (cmd, what, where), g in groups.items():
        exc = what.split(":", 1)[0]
        frame = where.split(" (raised", 1)[0].split(" -> ")[-1] if where else "?"
        frame = frame.rsplit(":", 1)[0]  # file:function, without the line
        for cat, n in g["categories"].items():
            d = per.setdefault(cat, {"n": Counter(), "exc": Counter(), "at": Counter()})
            d["n"][cmd] += n
            d["exc"][f"{cmd}: {exc}"] += n
            d["at"][frame] += n
    print("\ntracebacks by category (commands, exception types, innermost project frame)")
    for cat, d in sorted(per.items(), key=lambda kv: -sum(kv[1]["n"].values())):
        print(f"  {sum(d['n'].values()):5d}  {cat}")
        print(f"         {', '.join(f'{k} x{n}' for k, n in d['exc'].most_common())}")
        print(f"         at {', '.join(f'{k} x{n}' for k, n in d['at'].most_common())}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--per-category", type=int, default=None, help="at most N inputs per category")
    ap.add_argument("--frames", type=int, default=100_000, help="random frames into the nodes")
    ap.add_argument("--log", action="append", type=Path, help="complete abs-mj log(s) to mutate")
    ap.add_argument("--skip", action="append", default=[], choices=("scenarios", "logs", "frames"))
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    good_logs = _ensure_logs(args.log or [Path("/tmp/h5/main.mcap"), Path("/tmp/h5/can.mcap")])
    tally = fz.Tally()
    seconds: Counter = Counter()

    import warnings

    warnings.simplefilter("ignore")  # the runs' own warnings are no finding here
    if "scenarios" not in args.skip:
        cats = fz.all_scenario_cases(args.seed)
        for cat, cases in cats.items():
            t0 = time.perf_counter()
            for case in _take(cases, args.per_category):
                with tempfile.TemporaryDirectory(prefix="fuzz-sc-") as d:
                    tally.add(case, fz.run_scenario_case(case, Path(d)), Path(d))
            seconds[("scenario", cat)] = time.perf_counter() - t0
            k = ("scenario", cat)
            print(
                f"  scenario {cat:40s} {tally.inputs[k]:5d} inputs {tally.tracebacks[k]:4d} "
                f"tracebacks {seconds[k]:7.1f} s",
                file=sys.stderr,
                flush=True,
            )
    if "logs" not in args.skip:
        cats = fz.log_cases({p.stem: p for p in good_logs}, args.seed)
        for cat, cases in cats.items():
            t0 = time.perf_counter()
            for case in _take(cases, args.per_category):
                with tempfile.TemporaryDirectory(prefix="fuzz-log-") as d:
                    tally.add(case, fz.run_log_case(case, Path(d), good_logs[0]), Path(d))
            seconds[("log", cat)] = time.perf_counter() - t0
            k = ("log", cat)
            print(
                f"  log      {cat:40s} {tally.inputs[k]:5d} inputs {tally.tracebacks[k]:4d} "
                f"tracebacks {seconds[k]:7.1f} s",
                file=sys.stderr,
                flush=True,
            )
    fstats: dict[str, fz.FrameStats] = {}
    if "frames" not in args.skip:
        for cat, fcs in fz.frame_cases(args.frames, args.seed).items():
            st = fstats[cat] = fz.FrameStats()
            t0 = time.perf_counter()
            for fc in fcs:
                fz.run_frame_case(fc, st)
            seconds[("frames", cat)] = time.perf_counter() - t0
            print(
                f"  frames   {cat:40s} {st.frames:7d} frames {st.n_exceptions:6d} exceptions "
                f"{seconds[('frames', cat)]:7.1f} s",
                file=sys.stderr,
                flush=True,
            )

    # -- figures -------------------------------------------------------------------------------
    print(
        f"abs-mj input fuzz, seed {args.seed}"
        + (f", at most {args.per_category} per category" if args.per_category else "")
    )
    print(f"base logs: {', '.join(str(p) for p in good_logs)}")
    for kind in ("scenario", "log"):
        keys = sorted(k for k in tally.inputs if k[0] == kind)
        if not keys:
            continue
        print(
            f"\n{kind} inputs by category (inputs, command runs, tracebacks, other flags, seconds)"
        )
        for k in keys:
            nflag = sum(n for (kd, c, _), n in tally.flags.items() if (kd, c) == k)
            print(
                f"  {k[1]:45s} {tally.inputs[k]:5d} {tally.runs[k]:5d} {tally.tracebacks[k]:5d} "
                f"{nflag:5d} {seconds[k]:7.1f}"
            )
        n_in = sum(tally.inputs[k] for k in keys)
        n_tb = sum(tally.tracebacks[k] for k in keys)
        n_bad = sum(1 for k in keys if tally.tracebacks[k])
        print(
            f"  {'total':45s} {n_in:5d} {sum(tally.runs[k] for k in keys):5d} {n_tb:5d}"
            f"   ({n_bad} of {len(keys)} categories with tracebacks)"
        )
        codes = sorted((cmd, code, n) for (kd, cmd, code), n in tally.codes.items() if kd == kind)
        print("  exit codes: " + ", ".join(f"{cmd} {code}: {n}" for cmd, code, n in codes))
    n_tb = sum(g["n"] for g in tally.groups.values())
    _print_summary(tally.groups)
    _print_groups("tracebacks by (command, exception, where raised)", tally.groups, n_tb)
    print("\nother flags by (command, flag, category): count, example input, message")
    by_flag = sorted(tally.flag_groups.items(), key=lambda kv: (kv[0][1], -kv[1]["n"]))
    for (cmd, flag, cat), g in by_flag:
        print(f"  {g['n']:5d}  {cmd:15s} {flag} [{cat}]")
        print(f"         e.g. {g['example']}")
        if g["message"]:
            print(f"         -> {g['message'][:300]!r}")
    if fstats:
        print(
            "\nframes and time sequences into the nodes "
            "(frames, calls, exceptions, swallowed by feed)"
        )
        tot_f = tot_e = tot_s = 0
        for cat, st in fstats.items():
            sw = sum(st.swallowed.values())
            n_calls = sum(st.calls.values())
            print(f"  {cat:50s} {st.frames:7d} {n_calls:8d} {st.n_exceptions:6d} {sw:6d}")
            tot_f, tot_e, tot_s = tot_f + st.frames, tot_e + st.n_exceptions, tot_s + sw
        print(f"  {'total':50s} {tot_f:7d} {'':8s} {tot_e:6d} {tot_s:6d}")
        print("\n  exceptions by (api, exception, where raised)")
        for cat, st in fstats.items():
            for (api, what), e in sorted(st.exceptions.items(), key=lambda kv: -kv[1]["n"]):
                print(f"  {e['n']:6d}  [{cat}] {api}: {what}")
                print(f"          at {e['where']}")
                print(f"          e.g. {e['example'][:200]}")
        finds = Counter()
        for st in fstats.values():
            finds.update(st.findings)
        if finds:
            print("\n  accepted although unsafe (not exceptions; frames a safe unit must refuse)")
            for k, n in finds.most_common():
                print(f"  {n:6d}  {k}")
    n_sc = sum(n for (kd, _), n in tally.inputs.items() if kd == "scenario")
    n_lg = sum(n for (kd, _), n in tally.inputs.items() if kd == "log")
    tb_sc = sum(n for (kd, _), n in tally.tracebacks.items() if kd == "scenario")
    tb_lg = sum(n for (kd, _), n in tally.tracebacks.items() if kd == "log")
    n_fr = sum(st.frames for st in fstats.values())
    ex_fr = sum(st.n_exceptions for st in fstats.values())
    swallowed = sum(sum(st.swallowed.values()) for st in fstats.values())
    print(
        f"\nTOTAL: {n_sc} scenario files: {tb_sc} tracebacks; {n_lg} malformed logs x 4 "
        f"commands: {tb_lg} tracebacks; {n_fr} frames: {ex_fr} exceptions ({swallowed} swallowed "
        f"by BusView.feed); {sum(tally.flags.values())} other flags; "
        f"{time.perf_counter() - t_start:.0f} s"
    )
    return 1 if (tb_sc or tb_lg or ex_fr) else 0


if __name__ == "__main__":
    raise SystemExit(main())
