"""`make test` as a newcomer runs it: fresh clones, no ``CI`` variable, a busy machine.

For each of ``--runs`` rounds this clones the repository's committed ``HEAD`` into a new
folder, starts ``--load`` busy CPU processes beside it (another job on the laptop), runs
``make test`` there with ``CI`` removed from the environment and ``--durations`` on, and records
the exit status, the wall time, pytest's closing line and the slowest tests. Every round builds
its own ``.venv`` (pip's download cache is shared, as on a user's machine after the first
install). With ``--with-shared`` the clone gets ``../shared`` beside it (a symlink), as CI has;
without, the shared-data tests skip, as in a user's clone.

    python benchmarks/fresh_clone_tests.py --runs 3 --load 1 --with-shared

prints one line per round and the ten slowest tests with their share of the per-test timeout,
and writes ``benchmarks/results/fresh_clone_tests.json``. Exit status 1 if any round failed.
Needs only the standard library, git and make.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
DURATION = re.compile(r"^\s*([0-9.]+)s (call|setup|teardown)\s+(\S+)")
CLOSING = re.compile(r"^=*\s*(.*\b(passed|failed)\b.*?)\s*=*$")


def _timeout_s() -> float:
    text = (ROOT / "pyproject.toml").read_text()
    m = re.search(r"^timeout\s*=\s*([0-9.]+)", text, re.M)
    return float(m.group(1)) if m else float("nan")


def _burners(n: int) -> list[subprocess.Popen[bytes]]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def one_round(k: int, load: int, with_shared: bool, keep: bool) -> dict[str, object]:
    base = Path(tempfile.mkdtemp(prefix=f"ftnav-fresh-{k}-"))
    clone = base / "main"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    if with_shared and (ROOT.parent / "shared").exists():
        (base / "shared").symlink_to((ROOT.parent / "shared").resolve())
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "VIRTUAL_ENV", "PYTHONPATH")}
    env["PYTEST_ADDOPTS"] = "--durations=10 --durations-min=1"
    burners = _burners(load)
    t0 = time.monotonic()
    try:
        proc = subprocess.run(["make", "test"], cwd=clone, env=env, capture_output=True, text=True)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    wall = time.monotonic() - t0
    out = proc.stdout + proc.stderr
    (RESULTS / f"fresh_clone_round{k}.log").write_text(out)
    closing = ""
    slow = []
    for line in out.splitlines():
        m = CLOSING.match(line.strip())
        if m and ("passed" in line or "failed" in line) and " in " in line:
            closing = m.group(1)
        d = DURATION.match(line)
        if d:
            slow.append({"seconds": float(d.group(1)), "phase": d.group(2), "test": d.group(3)})
    if not keep:
        shutil.rmtree(base, ignore_errors=True)
    return {"round": k, "exit": proc.returncode, "wall_s": round(wall, 1), "closing": closing,
            "slowest": slow[:10], "folder": str(base) if keep else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="fresh clones, one after the other (default 3)")
    ap.add_argument("--load", type=int, default=1, help="busy CPU processes during each run (default 1)")
    ap.add_argument("--with-shared", action="store_true", help="put ../shared beside each clone, as CI has")
    ap.add_argument("--keep", action="store_true", help="keep the clones (default: delete them)")
    a = ap.parse_args()
    RESULTS.mkdir(exist_ok=True)
    timeout = _timeout_s()
    rounds = []
    for k in range(1, a.runs + 1):
        r = one_round(k, a.load, a.with_shared, a.keep)
        rounds.append(r)
        print(f"round {k}: exit {r['exit']}, {r['wall_s']} s, {r['closing'] or 'no pytest closing line'}",
              flush=True)
    worst: dict[str, float] = {}
    for r in rounds:
        for s in r["slowest"]:  # type: ignore[union-attr]
            key = f"{s['test']} ({s['phase']})"
            worst[key] = max(worst.get(key, 0.0), s["seconds"])
    top = sorted(worst.items(), key=lambda kv: -kv[1])[:10]
    print(f"\nten slowest tests over the rounds (per-test timeout {timeout:g} s):")
    for name, sec in top:
        print(f"  {sec:7.1f} s  {sec / timeout:5.0%} of the timeout  {name}")
    result = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "python": platform.python_version()},
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "load_processes": a.load,
        "with_shared": a.with_shared, "per_test_timeout_s": timeout, "rounds": rounds,
        "slowest_overall": [{"test": n, "seconds": s} for n, s in top],
        "all_green": all(r["exit"] == 0 for r in rounds),
    }
    tmp = RESULTS / "fresh_clone_tests.json.tmp"
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    tmp.replace(RESULTS / "fresh_clone_tests.json")
    return 0 if result["all_green"] else 1


if __name__ == "__main__":
    sys.exit(main())
