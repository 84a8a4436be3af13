"""Plausibility checks of the text log readers (CARMEN, BreezySLAM): values no real log has are
a one-line error naming file, line and field; what real logs do have (a last line cut by a
killed logger, time stamps stepping back a little) loads with a warning naming the line."""

import subprocess
import sys
from pathlib import Path

import pytest

from ftnav.io.robotlog import MAX_TIME_BACKSTEP_S, LogFormatError, read_breezyslam, read_carmen

ODOM = "ODOM 0.0 0.0 0.0 0.0 0.0 0.0 1.1 host 1.1\n"


def flaser(t: str = "1.0", x: str = "0.0", th: str = "0.0", rng: str = "1.5", n: int = 5) -> str:
    return f"FLASER {n} {rng} " + "1.5 " * (n - 1) + f"{x} 0.0 {th} 0.0 0.0 0.0 {t} host {t}\n"


def row(t_us: str = "1000", left: str = "0", rng: str = "1500", extra: int = 1) -> str:
    return " ".join([t_us, "0", left, "0"] + ["0"] * 20 + [rng] + ["1500"] * 681 + ["0"] * extra) + "\n"


def _carmen(tmp_path: Path, text: str):
    p = tmp_path / "a.log"
    p.write_text(text)
    return read_carmen(p)


def _breezy(tmp_path: Path, text: str):
    p = tmp_path / "a.dat"
    p.write_text(text)
    return read_breezyslam(p)


@pytest.mark.parametrize("line, where", [
    (flaser(rng="nan"), "line 2: FLASER: field 2: not a finite number"),
    (flaser(rng="inf"), "line 2: FLASER: field 2: not a finite number"),
    (flaser(rng="9" * 5000), "line 2: FLASER: field 2: not a finite number"),
    (flaser(rng="1e20"), "line 2: FLASER: field 2: range 1e+20 m is over"),
    (flaser(x="1e308"), "line 2: FLASER: field 7 (pose x): 1e+308 m is beyond"),
    (flaser(th="1e5"), "line 2: FLASER: field 9 (pose theta)"),
    (flaser(t="-5.0"), "line 2: FLASER: field 13 (time stamp): -5 s is outside"),
    (flaser(t="1e300"), "line 2: FLASER: field 13 (time stamp)"),
    (flaser(t="0.5"), "line 2: FLASER: field 13 (time stamp): 0.5 s is 9.5 s before an earlier scan's 10 s"),
    ("ODOM 1e9 0.0 0.0 0.0 0.0 0.0 1.1 host 1.1\n", "line 2: ODOM: field 1 (odometry x)"),
    ("TRUEPOS 0.0 nan 0.0 0.0 0.0 0.0 1.1 host 1.1\n", "line 2: TRUEPOS: field 2: not a finite number"),
])
def test_carmen_nonsense_is_one_line_naming_line_and_field(tmp_path, line, where):
    with pytest.raises(LogFormatError) as e:
        _carmen(tmp_path, flaser(t="10.0") + line + flaser(t="11.0"))
    msg = str(e.value)
    assert msg.startswith(str(tmp_path / "a.log") + ": ") and "\n" not in msg
    assert where in msg, msg


@pytest.mark.parametrize("text, where", [
    (row(t_us="-1000"), "line 1: scan: field 0 (time stamp): -0.001 s is outside"),
    (row(t_us="1" + "0" * 18), "line 1: scan: field 0 (time stamp)"),
    (row(t_us="9" * 30), "line 1: field 0 (time stamp, us): an integer of 30 digits"),
    (row(left="1" + "0" * 18), "line 1: field 2 (left encoder ticks): 1000000000000000000 is beyond"),
    (row(rng="-5"), "line 1: field 24 (range, mm): -5 is outside"),
    (row(rng="99999999"), "line 1: field 24 (range, mm): 99999999 is outside"),
    (row(rng="nan"), "line 1: field 24 (range, mm): cannot read 'nan'"),
    (row(extra=5000), "line 1: expected 706 to 722 fields, got 5706"),
    (row(t_us="100000000") + row(t_us="90000000"), "line 2: scan: field 0 (time stamp): 90 s is 10 s before"),
])
def test_breezyslam_nonsense_is_one_line_naming_line_and_field(tmp_path, text, where):
    with pytest.raises(LogFormatError) as e:
        _breezy(tmp_path, text)
    msg = str(e.value)
    assert msg.startswith(str(tmp_path / "a.dat") + ": ") and "\n" not in msg
    assert where in msg, msg


def test_lenient_mode_skips_the_nonsense_line(tmp_path):
    p = tmp_path / "a.log"
    p.write_text(flaser(t="1.0") + flaser(x="1e308", t="2.0") + flaser(t="3.0"))
    log = read_carmen(p, strict=False)
    assert log.t_s.tolist() == [1.0, 3.0] and log.n_bad_lines == 1


@pytest.mark.parametrize("reader", ["carmen", "breezyslam"])
def test_a_cut_last_line_is_dropped_with_a_warning(tmp_path, reader):
    whole = (flaser(t="1.0") + ODOM + flaser(t="2.0")) if reader == "carmen" else (row("1000") + row("2000"))
    cut = whole[:-9]  # the last line loses its end and its newline
    log = _carmen(tmp_path, cut) if reader == "carmen" else _breezy(tmp_path, cut)
    assert log.n_scans == 1
    (w,) = log.warnings
    assert w.startswith(str(tmp_path)) and ": line " in w and "no newline" in w
    # the same file with its newline is whole: both scans, no warning
    log = _carmen(tmp_path, whole) if reader == "carmen" else _breezy(tmp_path, whole)
    assert log.n_scans == 2 and log.warnings == ()


def test_only_a_cut_line_is_an_error_that_says_so(tmp_path):
    with pytest.raises(LogFormatError, match="line 1, the last, has no newline"):
        _carmen(tmp_path, flaser()[:-1])


def test_small_steps_back_in_time_load_with_one_warning(tmp_path):
    back = MAX_TIME_BACKSTEP_S / 2
    log = _carmen(tmp_path, flaser(t="10.0") + flaser(t=str(10.0 - back)) + flaser(t="9.9") + flaser(t="12.0"))
    assert log.t_s.tolist() == [10.0, 10.0 - back, 9.9, 12.0]  # kept in file order
    (w,) = log.warnings
    assert ": line 2: scan time stamps step back 2 time(s), by at most 2.5 s" in w
    # the limit is against the latest time so far, not the previous scan
    with pytest.raises(LogFormatError, match="line 3"):
        _carmen(tmp_path, flaser(t="10.0") + flaser(t="7.0") + flaser(t="4.0"))


def test_cli_prints_the_warning_and_exits_0(tmp_path):
    p = tmp_path / "a.log"
    p.write_text((flaser(t="1.0") + flaser(t="2.0"))[:-5])
    r = subprocess.run([sys.executable, "-m", "ftnav.cli", "logs", "info", "--no-progress", str(p)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert f"ftnav: warning: {p}: line 2: the last line has no newline" in r.stderr


def test_other_line_readers_keep_an_unterminated_last_line(tmp_path):
    from ftnav.logs.trajectory import read_relations

    p = tmp_path / "r.relations"
    p.write_text("1.0 2.0 0.5 0 0 0 0 0.1\n2.0 3.0 0.5 0 0 0 0 0.2")  # no newline at the end
    assert read_relations(p).shape == (2, 5)
