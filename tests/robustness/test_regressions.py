"""Replays every kept hostile input (``tests/robustness/regressions/<reader>/``): each must end
in a typed one-line error naming its file (or load as a valid result), never a traceback."""

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _readers import READERS, REGRESSIONS, check_reader  # noqa: E402

CASES = sorted(p for d in REGRESSIONS.iterdir() if d.is_dir() and d.name in READERS
               for p in d.iterdir() if not p.name.startswith("."))


def test_there_are_regressions_for_every_reader():
    assert {p.parent.name for p in CASES} == set(READERS)


@pytest.mark.parametrize("case", CASES, ids=[f"{p.parent.name}/{p.name}" for p in CASES])
def test_regression_replays_cleanly(tmp_path, case):
    # copy first: a reader must not depend on where the file lives, and the copy keeps the
    # checked-in file untouched
    dst = tmp_path / case.name
    if case.is_dir():
        shutil.copytree(case, dst)
    else:
        shutil.copy(case, dst)
    out = check_reader(case.parent.name, dst)
    expect_ok = case.name.startswith("ok_")
    assert (out is not None) == expect_ok, (case, out)
