"""No input gives a traceback: a fixed-seed sample of the fuzz in benchmarks/fuzz_inputs.py.

One case per input category (scenario files through ``abs-mj run``, malformed logs through
``info``, ``replay --check``, ``report`` and ``compare``, frame and time sequences into the CAN
nodes). The categories that fail today are strict xfails: when a fix lands, the XPASS says to
remove the marker. The whole fuzz, with figures: ``python benchmarks/fuzz_inputs.py``.
"""

from __future__ import annotations

import fuzz_cases as fz
import pytest

SEED = 0
SCENARIOS_PER_CATEGORY = 12  # ~240 files
LOGS_PER_CATEGORY = 4  # ~30 logs, 4 commands each
FRAMES = 20_000

# category -> why it fails today (exception, where raised); empty: every category passes
XFAIL: dict[tuple[str, str], str] = {}


def _param(kind: str, category: str) -> pytest.param:
    reason = XFAIL.get((kind, category))
    marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
    return pytest.param(category, id=f"{kind}:{category}", marks=marks)


SCENARIO_CATEGORIES = list(fz.all_scenario_cases(SEED))
LOG_CATEGORIES = [
    "valid log (baseline)",
    "truncated",
    "no footer",
    "flipped bytes",
    "zeroed range",
    "not a log file",
    "foreign MCAP",
    "tampered abs-mj log",
]
FRAME_CATEGORIES = list(fz.frame_cases(FRAMES, SEED))


@pytest.fixture(scope="module")
def scenario_cases():
    return fz.all_scenario_cases(SEED)


def _report(tally: fz.Tally) -> str:
    return "\n".join(
        f"{g['n']} x {cmd}: {what} at {where or '?'} (e.g. {g['example']})"
        for (cmd, what, where), g in tally.groups.items()
    )


@pytest.mark.parametrize("category", [_param("scenario", c) for c in SCENARIO_CATEGORIES])
def test_scenario_files_give_no_traceback(category, scenario_cases, tmp_path):
    tally = fz.Tally()
    for i, case in enumerate(fz.spread(scenario_cases[category], SCENARIOS_PER_CATEGORY)):
        d = tmp_path / str(i)
        d.mkdir()
        tally.add(case, fz.run_scenario_case(case, d), d)
    assert not tally.groups, _report(tally)


@pytest.fixture(scope="module")
def short_logs(tmp_path_factory):
    """Two complete logs of 0.3 s (split mu, direct and over CAN) to mutate."""
    from abs_mj import scenarios

    d = tmp_path_factory.mktemp("fuzz-logs")
    out = {}
    for name in ("split_mu_100_abs", "split_mu_100_can"):
        m = scenarios.SUITE.load(name).to_mapping()
        m["sim"]["max_time_s"] = 0.3
        src = d / f"{name}.toml"
        src.write_text(fz.toml_dumps(m))
        log = d / f"{name}.mcap"
        code, _, err, exc = fz.call_main(["run", str(src), "--mcap", str(log)])
        assert code == 0 and exc is None, err
        out[name] = log
    return out


@pytest.mark.parametrize("category", [_param("log", c) for c in LOG_CATEGORIES])
def test_malformed_logs_give_no_traceback(category, short_logs, tmp_path):
    cases = fz.log_cases(short_logs, SEED)[category]
    good = next(iter(short_logs.values()))
    tally = fz.Tally()
    for i, case in enumerate(fz.spread(cases, LOGS_PER_CATEGORY)):
        d = tmp_path / str(i)
        d.mkdir()
        tally.add(case, fz.run_log_case(case, d, good), d)
    assert not tally.groups, _report(tally)


@pytest.mark.parametrize("category", [_param("frames", c) for c in FRAME_CATEGORIES])
def test_frames_and_times_raise_nothing_in_the_nodes(category):
    st = fz.FrameStats()
    for fc in fz.frame_cases(FRAMES, SEED)[category]:
        fz.run_frame_case(fc, st)
    assert st.frames > 0
    problems = [
        f"{e['n']} x {api}: {what} at {e['where']} (e.g. {e['example'][:120]})"
        for (api, what), e in st.exceptions.items()
    ]
    problems += [f"{n} exception(s) swallowed by {k}.feed" for k, n in st.swallowed.items() if n]
    assert not problems, "\n".join(problems)
