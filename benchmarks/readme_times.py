"""Every README "Quick start" command run from a fresh clone, with its wall time (issue #14).

Clones the repository's committed ``HEAD`` into a new temporary folder (with ``shared`` beside
it, a symlink to ``<repo>/../shared`` when that exists, as CI has; from a git worktree, the
``shared`` beside the main working tree counts too), runs ``make demo`` there (which creates
``.venv``), then each ``ftnav ...`` line of the first command block after
``## Quick start`` in README.md, one after the other, from inside the clone, as
``.venv/bin/ftnav ...``. Placeholders are substituted, and each substitution is printed and
recorded:

* ``my_world.yaml`` -> a small scenario this script writes into the clone under that name (the
  README's "Scenario format" example, trimmed: no depth sensor, no moving obstacle, no fault);
* ``path/to/barn`` -> ``../shared/data/barn``, with ``--limit 6`` added when the command has no
  ``--limit``;
* everything else (``--seeds 0:5`` included) is run as written.

Each command gets its wall time (``time.monotonic``), its exit status, the last 3 lines of its
output (stdout and stderr merged), ``os.getloadavg()`` before and after, and a timeout of 45
minutes (the whole process group is killed; the command is recorded as ``timeout``). The JSON
(default ``benchmarks/results/readme_times.json``) is rewritten atomically after every command,
so an interrupted run (Ctrl-C, SIGTERM) keeps what finished and records the command in flight as
``interrupted``. At the end a markdown table ``| command | wall time | exit |`` is printed.

    python benchmarks/readme_times.py [--skip-long] [--out FILE] [--keep]

``--skip-long`` skips ``ftnav reproduce paper`` and ``ftnav train drnn`` (minutes each on 2
cores). Needs only the standard library, git, make and (for ``make demo``) PyPI or pip's cache.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DEFAULT_OUT = HERE / "results" / "readme_times.json"
TIMEOUT_S = 45 * 60
TAIL = 3
LONG = (("reproduce", "paper"), ("train", "drnn"))
BARN_LIMIT = "6"

# The README's "Scenario format" example, trimmed (no depth sensor, moving obstacle or fault).
MY_WORLD_YAML = """\
name: my_world
description: README quick-start placeholder world, written by benchmarks/readme_times.py.
robot: {preset: paper}
actuator: {tau_s: 0.0, noise_std_mps: 0.002}
sensors:
  laser: {fov_deg: 200, n_beams: 200, range_max_m: 4.0, noise_std_m: 0.005, n_sectors: 20}
  encoders: {ticks_per_rev: 2578, slip_std: 0.002}
  heading: {noise_std_deg: 0.3}
world:
  bounds: [-1, 4, -2, 2]
  walls_around: true
  obstacles:
    - {type: circle, center: [1.0, 0.0], radius: 0.2}
    - {type: rect, center: [2.0, -0.5], size: [0.3, 0.6], yaw_deg: 20}
    - {type: wall, start: [0, 1.5], end: [3, 1.5]}
start: {x_m: 0, y_m: 0, theta_deg: 0}
goal: {x_m: 3.0, y_m: 0.0}
goal_tolerance_m: 0.1
time_limit_s: 120
physics_dt_s: 0.01
control_dt_s: 0.1
v_max_mps: 0.2
navigator: {name: gap, params: {}}
seed: 0
"""


class Interrupted(Exception):
    pass


def _on_sigterm(signum: int, frame: object) -> None:
    raise Interrupted(f"signal {signum}")


def quick_start_commands(readme: str) -> list[str]:
    """The ``ftnav ...`` lines (comments stripped) of the first ``` block after ## Quick start."""
    lines = readme.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().lower().startswith("## quick start"))
    i = next(j for j in range(start + 1, len(lines)) if lines[j].strip().startswith("```"))
    cmds = []
    for ln in lines[i + 1:]:
        if ln.strip().startswith("```"):
            break
        if ln.startswith("ftnav "):
            cmds.append(" ".join(shlex.split(ln, comments=True)))
    return cmds


def substitute(cmd: str, clone: Path) -> tuple[list[str], list[str]]:
    """argv to run (``.venv/bin/ftnav`` first) and the substitutions made, in words."""
    argv = shlex.split(cmd)
    notes: list[str] = []
    if "my_world.yaml" in argv:
        (clone / "my_world.yaml").write_text(MY_WORLD_YAML)
        notes.append("my_world.yaml: a small scenario written by this script (the README's "
                     "scenario-format example, trimmed)")
    if "path/to/barn" in argv:
        argv = ["../shared/data/barn" if a == "path/to/barn" else a for a in argv]
        notes.append("path/to/barn -> ../shared/data/barn")
        if not any(a == "--limit" or a.startswith("--limit=") for a in argv):
            argv += ["--limit", BARN_LIMIT]
            notes.append(f"--limit {BARN_LIMIT} added")
    argv[0] = ".venv/bin/ftnav"
    return argv, notes


def is_long(cmd: str) -> bool:
    words = cmd.split()
    return any(tuple(words[1:3]) == pair for pair in LONG)


def shared_dir() -> Path:
    """``<repo>/../shared``; from a git worktree, also beside the main working tree."""
    cands = [ROOT.parent / "shared"]
    common = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--path-format=absolute",
                             "--git-common-dir"], capture_output=True, text=True).stdout.strip()
    if common:
        cands.append(Path(common).parent.parent / "shared")
    return next((c for c in cands if c.exists()), cands[0])


def cpu_model() -> str:
    try:
        for ln in Path("/proc/cpuinfo").read_text().splitlines():
            if ln.lower().startswith("model name"):
                return ln.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def loadavg() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def tail(text: str, n: int = TAIL) -> list[str]:
    return [ln.rstrip() for ln in text.splitlines() if ln.strip()][-n:]


def error_line(text: str) -> str | None:
    hits = [ln.strip() for ln in text.splitlines() if re.search(r"error|Error|Traceback", ln)]
    return hits[-1] if hits else None


def run_one(argv: list[str], cwd: Path, env: dict[str, str], log: Path) -> dict[str, object]:
    rec: dict[str, object] = {"load_before": loadavg()}
    t0 = time.monotonic()
    with open(log, "w+b") as fh:
        proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=fh, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)
        status = "ok"
        try:
            rc: int | None = proc.wait(timeout=TIMEOUT_S)
        except (subprocess.TimeoutExpired, Interrupted, KeyboardInterrupt) as exc:
            status = "timeout" if isinstance(exc, subprocess.TimeoutExpired) else "interrupted"
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
            rc = None
            rec["interrupt"] = exc
        wall = time.monotonic() - t0
        fh.seek(0)
        out = fh.read().decode("utf-8", "replace")
    if status == "ok" and rc != 0:
        status = "failed"
    rec.update({"status": status, "exit": rc, "wall_s": round(wall, 1), "load_after": loadavg(),
                "last_lines": tail(out)})
    if status != "ok":
        rec["error_line"] = error_line(out)
    return rec


def fmt_time(s: float) -> str:
    if s < 60:
        return f"{s:.1f} s"
    m, sec = divmod(round(s), 60)
    return f"{m} min {sec:02d} s"


def table(records: list[dict[str, object]]) -> str:
    rows = ["| command | wall time | exit |", "|---|---|---|"]
    for r in records:
        if r["status"] == "skipped":
            wall, ex = "skipped (--skip-long)", "-"
        else:
            wall = fmt_time(float(r["wall_s"]))  # type: ignore[arg-type]
            if r["status"] == "timeout":
                wall = f"> {fmt_time(TIMEOUT_S)} (timeout)"
            elif r["status"] == "interrupted":
                wall = f"> {wall} (interrupted)"
            ex = "-" if r["exit"] is None else str(r["exit"])
        cmd = str(r["command"])
        if r.get("substitutions"):
            cmd += " *"
        rows.append(f"| `{cmd}` | {wall} | {ex} |")
    return "\n".join(rows)


def write_json(path: Path, data: dict[str, object]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    tmp.replace(path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--skip-long", action="store_true",
                    help="skip `ftnav reproduce paper` and `ftnav train drnn`")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"JSON file (default {DEFAULT_OUT})")
    ap.add_argument("--keep", action="store_true", help="keep the clone and the logs (default: delete)")
    a = ap.parse_args()
    out_path = a.out.resolve()
    signal.signal(signal.SIGTERM, _on_sigterm)

    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    base = Path(tempfile.mkdtemp(prefix="ftnav-readme-"))
    clone = base / "main"
    logs = base / "logs"
    logs.mkdir()
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    subprocess.run(["git", "-C", str(clone), "checkout", "--quiet", head], check=True)
    shared = shared_dir()
    if shared.exists():
        (base / "shared").symlink_to(shared.resolve())
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "VIRTUAL_ENV", "PYTHONPATH")}
    env.setdefault("MPLBACKEND", "Agg")
    commands = quick_start_commands((clone / "README.md").read_text())
    py3 = subprocess.run(["python3", "--version"], capture_output=True, text=True).stdout.strip()

    data: dict[str, object] = {
        "issue": 14, "commit": head, "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
        "machine": {"cpu_model": cpu_model(), "cores": os.cpu_count(), "platform": platform.platform(),
                    "python_make_demo": py3, "python_script": platform.python_version()},
        "shared_beside_clone": shared.exists(), "skip_long": a.skip_long,
        "per_command_timeout_s": TIMEOUT_S, "complete": False, "records": [],
    }
    records: list[dict[str, object]] = data["records"]  # type: ignore[assignment]
    print(f"clone of {head[:12]} in {clone}; shared beside it: {shared.exists()}", flush=True)

    todo: list[tuple[str, list[str] | None, list[str]]] = [("make demo", ["make", "demo"], [])]
    interrupted = False
    try:
        for i, (cmd, argv, notes) in enumerate(todo + [(c, None, []) for c in commands]):
            rec: dict[str, object] = {"command": cmd}
            if argv is None:
                if a.skip_long and is_long(cmd):
                    rec.update({"status": "skipped", "exit": None, "wall_s": None})
                    records.append(rec)
                    print(f"[skip] {cmd}", flush=True)
                    write_json(out_path, data)
                    continue
                argv, notes = substitute(cmd, clone)
            rec["argv"] = argv
            rec["substitutions"] = notes
            for n in notes:
                print(f"  substitution: {n}", flush=True)
            print(f"[run ] {shlex.join(argv)}", flush=True)
            res = run_one(argv, clone, env, logs / f"{i:02d}.log")
            exc = res.pop("interrupt", None)
            rec.update(res)
            records.append(rec)
            print(f"[{rec['status']:>4}] exit {rec['exit']}, {rec['wall_s']} s, load "
                  f"{rec['load_before']} -> {rec['load_after']}", flush=True)
            for ln in rec["last_lines"]:  # type: ignore[union-attr]
                print(f"       | {ln}", flush=True)
            write_json(out_path, data)
            if exc is not None and not isinstance(exc, subprocess.TimeoutExpired):
                interrupted = True
                break
    except (Interrupted, KeyboardInterrupt):
        interrupted = True
    data["complete"] = not interrupted
    data["finished_utc"] = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())
    write_json(out_path, data)
    print("\n" + table(records))
    print("\n* placeholders substituted (see `substitutions` in the JSON)")
    if a.keep:
        print(f"clone and logs kept in {base}")
    else:
        shutil.rmtree(base, ignore_errors=True)
    ok = all(r["status"] in ("ok", "skipped") for r in records)
    return 0 if ok and not interrupted else 1


if __name__ == "__main__":
    sys.exit(main())
