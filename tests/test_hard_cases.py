"""The hard cases of issue 9 that fit in CI time (benchmarks/hard.py, the cases marked ci).

Each test runs its case through the benchmark's own runner and verdict, so the test and the
report cannot disagree.  What holds today is asserted:
- most cases come out as issue 9 requires (right, or the required clear stop);
- ``STOPS_TODAY``: a steady state exists but the run stops with a one-line message; the test
  holds it to a clear stop (or better), never a silent wrong answer;
- ``WRONG_TODAY``: wrong (or a false alarm) today, marked xfail(strict): fixing the package
  makes the test pass, and strict makes that visible so the mark is removed.
"""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import hard  # noqa: E402

STOPS_TODAY = {}

WRONG_TODAY = {}

CI_CASES = [case for case in hard.CASES if case.ci]


def marks(case):
    if case.name in WRONG_TODAY:
        return [pytest.mark.xfail(strict=True, reason=WRONG_TODAY[case.name])]
    return []


def test_every_listed_case_exists():
    names = {case.name for case in CI_CASES}
    assert set(STOPS_TODAY) <= names and set(WRONG_TODAY) <= names


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name, marks=marks(c)) for c in CI_CASES])
def test_hard_case(case, tmp_path):
    verdict, required, measured = hard.verdict_of(case, hard.run_case(case, tmp_path))
    if case.name in STOPS_TODAY:
        assert verdict in ("stopped", "right"), measured
    else:
        assert required, f"{verdict}: {measured}"
