import io

from ftnav.cli import main
from ftnav.progress import Progress, format_duration


def test_progress_off_a_terminal_prints_lines_with_an_eta():
    buf = io.StringIO()
    with Progress(50, "work", unit="job", stream=buf) as p:  # StringIO is not a terminal
        for _ in range(50):
            p.update()
    lines = buf.getvalue().splitlines()
    assert lines[0] == "ftnav: work: 0/50 job"
    assert any("ETA" in line and "%" in line for line in lines[1:-1])
    assert lines[-1].startswith("ftnav: work: 50/50 job done in ")
    assert len(lines) <= 2 + 11  # about one line per 10 %, not one per unit


def test_progress_resumes_from_initial():
    buf = io.StringIO()
    p = Progress(10, "batch", unit="run", initial=7, stream=buf)
    p.update(3)
    p.close()
    p.close()  # closing twice prints once
    lines = buf.getvalue().splitlines()
    assert lines[0] == "ftnav: batch: 7/10 run" and lines[-1].startswith("ftnav: batch: 10/10 run done")
    assert sum("done" in line for line in lines) == 1


def test_format_duration():
    assert format_duration(0.25) == "0.2 s" or format_duration(0.25) == "0.3 s"
    assert format_duration(59) == "59 s" and format_duration(61) == "1 min 01 s"


def test_run_reports_progress_on_stderr_when_not_a_terminal(capsys):
    assert main(["run", "default", "--seed", "0"]) == 0
    cap = capsys.readouterr()
    assert "ftnav: default: 0/" in cap.err and " step done in " in cap.err
    assert "ftnav:" not in cap.out  # the metrics table stays clean on stdout
    assert main(["run", "default", "--seed", "0", "--no-progress"]) == 0
    assert "ftnav: default" not in capsys.readouterr().err
